"""Real clusters: a cluster file, priors from X-ray peaks, fits through the batch machinery.

A cluster file (YAML) lists clusters, each with its catalogue, column map, centre, lens redshift
and the X-ray (or optical) peaks of the main halo and every sub-halo in RA/Dec. The model of each
cluster is generated from its peaks with the priors of the paper's Table 1 (Gaussian σ = 30″ on
the main peak, flat 25″ circles on the sub-halo peaks, flat masses and concentrations,
M_main > M_sub) and can be overridden (``model_overrides``, deep-merged). Its sampler settings
are those calibrated for the shipped NFW model with as many halos (:func:`calibrated_sampler`).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import yaml
from astropy.coordinates import SkyCoord
from astropy.table import Table
from pydantic import AfterValidator, Field

from ..config import (
    Seed,
    deep_merge,
    fit_queue_to_live_set,
    model_from_dict,
    pydantic_validate,
    read_yaml,
)
from ..config.common import Strict
from ..errors import BayeswlInputError
from ..fileio import safe_name
from ..shipped import shipped
from ..units import to_value
from .sky import (
    ColumnMap,
    SkyFrame,
    parse_centre,
    parse_column_map,
    read_sky_catalogue,
    sky_to_tangent,
)

DEFAULT_PRIORS = {
    "profile": "nfw",
    "main": {"m200": "uniform(0.5e14, 49e14)", "c200": "uniform(1, 10)", "position_sigma": 30.0},
    "sub": {"m200": "uniform(0.5e13, 49e13)", "c200": "uniform(1, 10)", "position_radius": 25.0},
    "statements": True,
    "likelihood": {"sigma_int": 0.3, "sigma_shape": 0.0, "z_source": 1.0},
}
#: the shipped NFW model whose calibrated sampler a cluster with this many halos takes (more
#: halos take the last; docs/realdata.md)
_CALIBRATED_MODEL = {1: "nfw_main", 2: "nfw_main_sub", 3: "nfw_main_two_subs"}


def _has_main(peaks: dict) -> dict:
    if "main" not in peaks:
        raise ValueError("peaks need at least 'main' (and sub1, sub2, ...)")
    return peaks


class ClusterEntry(Strict):
    """One cluster of a cluster file as written (defaults merged in); RA/Dec as
    ``{ra: deg, dec: deg}``, ``z_lens`` and ``field_size`` as numbers or quantities."""

    name: str
    catalogue: str
    columns: dict[str, Any] | None = None
    centre: dict[str, Any]
    z_lens: Any = 0.6
    peaks: Annotated[dict[str, Any], AfterValidator(_has_main)]
    field_size: Any = None
    model: dict[str, Any] | None = None
    model_overrides: dict[str, Any] | None = None
    seed: Seed | None = None


class FrameFile(Strict):
    """A column-map file (``bayeswl fit --columns``): the column map, and optionally the
    centre (``{ra: deg, dec: deg}`` or ``"RA,DEC"``), the field side and the lens redshift;
    each value is checked by the helper that the cluster file's entries use."""

    columns: dict[str, Any] | None = None
    centre: Any = None
    field_size: Any = None
    z_lens: Any = None


class ClusterFile(Strict):
    """A cluster file: ``defaults`` (any cluster key, and ``model`` priors) and ``clusters``."""

    name: str | None = None
    defaults: dict[str, Any] | None = None
    clusters: Annotated[list[Any], Field(min_length=1)]


@dataclass
class Cluster:
    name: str
    catalogue: Path
    columns: ColumnMap
    centre: SkyCoord
    z_lens: float
    peaks: dict[str, SkyCoord]
    field_size: float | None
    priors: dict
    model_overrides: dict
    seed: int
    source: str = ""  # the cluster file, for error messages

    def peak_positions(self) -> dict[str, tuple[float, float]]:
        """Tangent-plane positions [arcsec] of the peaks about the cluster centre."""
        out = {}
        for name, c in self.peaks.items():
            x, y = sky_to_tangent([c.ra.deg], [c.dec.deg], self.centre)
            out[name] = (float(x[0]), float(y[0]))
        return out

    def model_dict(self) -> dict:
        """The generated model mapping (Table 1 priors about the peaks), overrides applied."""
        pr = self.priors
        pos = self.peak_positions()
        halos = {}
        for name, (px, py) in pos.items():
            if name == "main":
                s = pr["main"]["position_sigma"]
                halos[name] = {
                    "profile": pr["profile"],
                    "x": f"gaussian({px!r}, {s!r})",
                    "y": f"gaussian({py!r}, {s!r})",
                    "m200": pr["main"]["m200"],
                    "c200": pr["main"]["c200"],
                }
            else:
                r = pr["sub"]["position_radius"]
                halos[name] = {
                    "profile": pr["profile"],
                    "position": f"circle({px!r}, {py!r}, {r!r})",
                    "m200": pr["sub"]["m200"],
                    "c200": pr["sub"]["c200"],
                }
        asked = pr.get("sampler") or {}
        d = {
            "name": f"{self.name}_model",
            "z_lens": self.z_lens,
            "halos": halos,
            "statements": [f"main.m200 > {h}.m200" for h in halos if h != "main"]
            if pr.get("statements", True)
            else [],
            "likelihood": dict(pr["likelihood"]),
            # a value that is not a mapping is left for the model's validation (one error line)
            "sampler": deep_merge(calibrated_sampler(len(halos)), asked)
            if isinstance(asked, dict)
            else asked,
        }
        d = deep_merge(d, self.model_overrides)
        over = self.model_overrides.get("sampler")
        wanted = {k: v for a in (asked, over) if isinstance(a, dict) for k, v in a.items()}
        if isinstance(d.get("sampler"), dict):
            fit_queue_to_live_set(d["sampler"], wanted)
        return d

    def model(self):
        d = self.model_dict()
        return model_from_dict(
            d,
            source=f"{self.source} [cluster {self.name}]".lstrip(),
            text=yaml.safe_dump(d, sort_keys=False),
        )

    def read_catalogue(self) -> Table:
        table = read_sky_catalogue(
            self.catalogue, self.columns, self.centre, field_size=self.field_size
        )
        table.meta["cluster"] = self.name
        table.meta["z_lens"] = self.z_lens
        return table


def calibrated_sampler(n_halos: int) -> dict:
    """The sampler section (without its seed) of the shipped NFW model with ``n_halos`` halos,
    whose settings simulation-based calibration checked (docs/calibration.md): a real cluster's
    fit takes them unless its file says otherwise."""
    name = _CALIBRATED_MODEL[min(max(n_halos, 1), max(_CALIBRATED_MODEL))]
    sampler = dict(read_yaml(shipped(f"models/{name}.yaml"))["sampler"])
    sampler.pop("seed", None)  # a cluster's seed is its own
    return sampler


def _sky(value, *, source: str, key: str) -> SkyCoord:
    """A position of a cluster file: strictly ``{ra: deg, dec: deg}`` (:func:`parse_centre`)."""
    if not isinstance(value, dict) or not {"ra", "dec"} <= set(value):
        raise BayeswlInputError("expected {ra: deg, dec: deg}", source=source, key=key, value=value)
    return parse_centre(value, source=source, key=key)


def load_clusters(path: str | Path) -> tuple[list[Cluster], str]:
    """The clusters of a cluster file (:class:`ClusterFile`) and its text."""
    path = Path(path)
    src = str(path)
    data = pydantic_validate(ClusterFile, read_yaml(path), source=src, prefix="")
    defaults = data.defaults or {}
    out = []
    for i, raw in enumerate(data.clusters):
        key = f"clusters[{i}]"
        if not isinstance(raw, dict):
            raise BayeswlInputError("expected a mapping", source=src, key=key, value=raw)
        merged = deep_merge({k: v for k, v in defaults.items() if k != "model"}, raw)
        c = pydantic_validate(ClusterEntry, merged, source=src, prefix=key)
        priors = deep_merge(DEFAULT_PRIORS, deep_merge(defaults.get("model") or {}, c.model or {}))
        cat = Path(c.catalogue)
        cl = Cluster(
            name=safe_name(c.name, source=src, key=f"{key}.name"),
            catalogue=cat if cat.is_absolute() else path.parent / cat,
            columns=parse_column_map(c.columns, source=src, key=f"{key}.columns"),
            centre=_sky(c.centre, source=src, key=f"{key}.centre"),
            z_lens=lens_redshift(c.z_lens, source=src, key=f"{key}.z_lens"),
            peaks={n: _sky(v, source=src, key=f"{key}.peaks.{n}") for n, v in c.peaks.items()},
            field_size=field_size(c.field_size, source=src, key=f"{key}.field_size"),
            priors=priors,
            model_overrides=copy.deepcopy(c.model_overrides or {}),
            seed=i if c.seed is None else c.seed,
            source=src,
        )
        cl.model()  # validate the generated model now
        out.append(cl)
    names = [c.name for c in out]
    if len(set(names)) != len(names):
        raise BayeswlInputError("cluster names must be unique", source=src, key="clusters")
    return out, path.read_text()


def lens_redshift(raw: object, *, source: str, key: str) -> float:
    """A cluster's redshift, in (0, 10)."""
    z = to_value(raw, "", key=key, source=source)
    if not 0 < z < 10:
        raise BayeswlInputError("must lie in (0, 10)", source=source, key=key, value=raw)
    return z


def field_size(raw: object, *, source: str, key: str) -> float | None:
    """A catalogue's field side [arcsec] (a number or a quantity such as ``3 arcmin``), or
    None (the catalogue's extent)."""
    if raw is None:
        return None
    size = to_value(raw, "arcsec", key=key, source=source)
    if not size > 0:
        raise BayeswlInputError("must be positive", source=source, key=key, value=raw)
    return size


def load_sky_frame(
    path: str | Path,
    *,
    catalogue: str | Path | None = None,
    cluster: str | None = None,
    centre: str | None = None,
) -> SkyFrame:
    """The :class:`SkyFrame` of a column-map file or of one cluster of a cluster file.

    A column-map file holds ``columns`` (the column map), and optionally ``centre``,
    ``field_size`` and ``z_lens`` (the cluster's redshift: it replaces the model's). A cluster
    file (``clusters: [...]``) gives the cluster named ``cluster``, or the one whose catalogue
    is ``catalogue``. ``centre`` (command line) overrides the file's.
    """
    src = str(path)
    data = read_yaml(path)
    if "clusters" in data:
        clusters, _ = load_clusters(path)
        if cluster is not None:
            chosen = [c for c in clusters if c.name == cluster]
        elif catalogue is not None:
            want = Path(catalogue).resolve()
            chosen = [c for c in clusters if Path(c.catalogue).resolve() == want]
        else:
            chosen = clusters if len(clusters) == 1 else []
        if len(chosen) != 1:
            raise BayeswlInputError(
                f"name one cluster with --cluster (has {', '.join(c.name for c in clusters)})",
                source=src,
                key="clusters",
                value=cluster,
            )
        c = chosen[0]
        where = parse_centre(centre) if centre else c.centre
        return SkyFrame(c.columns, where, c.field_size, c.z_lens, f"{src} [cluster {c.name}]")
    frame = pydantic_validate(FrameFile, data, source=src, prefix="")
    columns = parse_column_map(frame.columns, source=src)
    if centre is not None:
        where = parse_centre(centre)
    elif frame.centre is not None:
        where = parse_centre(frame.centre, source=src, key="centre")
    else:
        raise BayeswlInputError(
            "a sky catalogue needs a centre: give centre: {ra, dec} here or --centre RA,DEC",
            source=src,
            key="centre",
        )
    size = field_size(frame.field_size, source=src, key="field_size")
    z_lens = frame.z_lens
    if z_lens is not None:
        z_lens = lens_redshift(z_lens, source=src, key="z_lens")
    return SkyFrame(columns, where, size, z_lens, src)
