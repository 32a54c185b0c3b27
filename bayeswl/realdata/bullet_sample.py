"""A simulated sample of clusters on the sky with a known gas–dark-matter offset.

Each cluster: an NFW main halo (gas peak = dark-matter centre = the cluster centre) and one NFW
sub-halo whose gas peak sits at a random angle 40″–70″ from the centre, with its dark matter
displaced by ``offset`` arcsec *towards* the cluster centre (so b = gas − DM has b_r = +offset,
b_t = 0). The catalogues are written as FITS tables in RA/Dec (columns RA, DEC, E1, E2 in
CONVENTIONS' χ convention) with a cluster file for ``bayeswl bulleticity``.
"""

from __future__ import annotations

from pathlib import Path

import astropy.units as u
import numpy as np
import yaml
from astropy.coordinates import SkyCoord
from astropy.table import Table

from ..config import field_from_dict
from ..shipped import shipped
from ..simulate import simulate
from .sky import tangent_to_sky


def _one_cluster(
    rng: np.random.Generator, name: str, base: dict, out: Path, *, offset: float,
    main_mass: float, sub_mass: tuple[float, float],
) -> dict:  # fmt: skip
    """Draw one cluster (its sky centre, the gas peak 40–70″ from the main halo, the dark matter
    ``offset`` ″ behind it towards the main halo, the sub-halo mass), simulate its catalogue,
    write it as ``out/NAME.fits`` (RA, DEC, E1, E2) and return its cluster-file entry with the
    true dark-matter position under ``truth``."""
    centre = SkyCoord(
        rng.uniform(0, 360) * u.deg, np.rad2deg(np.arcsin(rng.uniform(-0.9, 0.9))) * u.deg
    )
    ang = rng.uniform(0, 2 * np.pi)
    dist = rng.uniform(40, 70)
    gas = dist * np.array([np.cos(ang), np.sin(ang)])
    dm = gas - offset * gas / dist
    f = dict(base, name=name, seed=int(rng.integers(2**31)))
    f["halos"] = {
        "main": {"profile": "nfw", "x": 0.0, "y": 0.0, "m200": main_mass,
                 "concentration": "maccio08"},
        "sub1": {"profile": "nfw", "x": float(dm[0]), "y": float(dm[1]),
                 "m200": float(rng.uniform(*sub_mass)), "concentration": "maccio08"},
    }  # fmt: skip
    table = simulate(field_from_dict(f, source=name), 0)
    ra, dec = tangent_to_sky(table["x"], table["y"], centre)
    cat = Table({"RA": ra, "DEC": dec, "E1": np.asarray(table["e1"], np.float32),
                 "E2": np.asarray(table["e2"], np.float32)})  # fmt: skip
    cat.write(out / f"{name}.fits", overwrite=True)
    gra, gdec = tangent_to_sky([gas[0]], [gas[1]], centre)
    return {
        "name": name,
        "catalogue": f"{name}.fits",
        "centre": {"ra": float(centre.ra.deg), "dec": float(centre.dec.deg)},
        "peaks": {
            "main": {"ra": float(centre.ra.deg), "dec": float(centre.dec.deg)},
            "sub1": {"ra": float(gra[0]), "dec": float(gdec[0])},
        },
        "truth": {"sub1_dm_x": float(dm[0]), "sub1_dm_y": float(dm[1])},
    }


def _cluster_file_text(clusters: list[dict], *, offset: float, seed: int, nlive: int) -> str:
    """``clusters.yaml``: a header with the true dark-matter positions, then the cluster file
    (the truths left out of its entries)."""
    doc = {
        "name": "simulated_bullet_sample",
        "defaults": {
            "z_lens": 0.6,
            "field_size": 200,
            "columns": {"ra": "RA", "dec": "DEC", "e1": "E1", "e2": "E2"},
            "model": {"sampler": {"nlive": nlive}},
        },
        "clusters": [{k: v for k, v in c.items() if k != "truth"} for c in clusters],
    }
    header = (
        f'# {len(clusters)} simulated clusters with a {offset}" radial gas - dark-matter offset '
        f"(b_r = +{offset}, b_t = 0);\n# written by bayeswl.realdata.bullet_sample.make_sample"
        f"(seed={seed}). True DM positions (arcsec about each centre):\n"
    )
    header += "".join(
        f"#   {c['name']}: ({c['truth']['sub1_dm_x']:.3f}, {c['truth']['sub1_dm_y']:.3f})\n"
        for c in clusters
    )
    return header + yaml.safe_dump(doc, sort_keys=False)


def make_sample(
    out: Path,
    *,
    n: int = 30,
    offset: float = 2.0,
    seed: int = 2013,
    main_mass: float = 8e14,
    sub_mass: tuple[float, float] = (1.5e14, 3e14),
    nlive: int = 100,
) -> Path:
    """Write ``n`` catalogues and ``clusters.yaml`` under ``out``; return the cluster file."""
    rng = np.random.default_rng(seed)
    out.mkdir(parents=True, exist_ok=True)
    base = yaml.safe_load(shipped("runs/fields/baseline.yaml").read_text())
    clusters = [
        _one_cluster(
            rng, f"sim{i:02d}", base, out, offset=offset, main_mass=main_mass, sub_mass=sub_mass
        )  # fmt: skip
        for i in range(n)
    ]
    path = out / "clusters.yaml"
    path.write_text(_cluster_file_text(clusters, offset=offset, seed=seed, nlive=nlive))
    return path
