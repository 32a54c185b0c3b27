"""A survey-format catalogue of a known cluster, made by bayeswl's own simulator.

The paper's baseline cluster (NFW 8×10¹⁴ M☉ at the centre, NFW 8×10¹³ M☉ 49″ north) is
simulated and written as a survey would publish it: RA/Dec in degrees about a sky centre, and
shapes that carry the survey's calibration, ``E_i = (1 + m) ⟨R_ii⟩ e_i + C_i`` (a
metacalibration-like response per galaxy with weighted mean ⟨R⟩ ≈ 0.7, a multiplicative bias
m = −0.015 given as one number, an additive bias per galaxy), with inverse-variance weights.
A column-map file that undoes all of it (:func:`bayeswl.realdata.sky.calibrate_shapes`) and the
truth in RA/Dec are written beside it. ``docs/survey.md`` takes it from file to report.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from astropy.coordinates import SkyCoord
from astropy.table import Table

from ..config import load_field
from ..shipped import shipped
from ..simulate import simulate
from .sky import tangent_to_sky

CENTRE_DEG = (150.1, 2.2)
M_BIAS = -0.015
SIGMA_INT = 0.3


def make_survey_example(out: Path, *, seed: int = 2026, realisation: int = 0) -> Path:
    """Write ``survey.fits``, ``columns.yaml`` and ``truth.yaml`` under ``out``; return the
    column-map file. Deterministic in ``seed`` and ``realisation``."""
    out.mkdir(parents=True, exist_ok=True)
    field = load_field(shipped("runs/fields/baseline.yaml"))
    table = simulate(field, realisation, seed=seed)
    rng = np.random.default_rng([seed, realisation, 7])
    n = len(table)
    centre = SkyCoord(*CENTRE_DEG, unit="deg")
    ra, dec = tangent_to_sky(table["x"], table["y"], centre)
    r11 = np.clip(rng.normal(0.70, 0.08, n), 0.3, None)
    r22 = np.clip(rng.normal(0.70, 0.08, n), 0.3, None)
    c1 = rng.normal(1.0e-3, 5.0e-4, n)
    c2 = rng.normal(-5.0e-4, 5.0e-4, n)
    r11_mean, r22_mean = float(np.mean(r11)), float(np.mean(r22))  # equal weights below
    response = (1.0 + M_BIAS) * (r11_mean + r22_mean) / 2.0
    weight = np.full(n, 1.0 / (response * SIGMA_INT) ** 2)
    e1 = (1.0 + M_BIAS) * r11_mean * np.asarray(table["e1"], float) + c1
    e2 = (1.0 + M_BIAS) * r22_mean * np.asarray(table["e2"], float) + c2
    Table(
        {
            "RA": ra,
            "DEC": dec,
            "E_1": e1,
            "E_2": e2,
            "R11": r11,
            "R22": r22,
            "C1": c1,
            "C2": c2,
            "WEIGHT": weight,
            "Z_PHOT": np.asarray(table["z"], float),
        }  # fmt: skip
    ).write(out / "survey.fits", overwrite=True)
    columns = {
        "columns": {
            "ra": "RA",
            "dec": "DEC",
            "e1": "E_1",
            "e2": "E_2",
            "weight": "WEIGHT",
            "z": "Z_PHOT",
            "R11": "R11",
            "R22": "R22",
            "c1": "C1",
            "c2": "C2",
            "m": M_BIAS,
        },  # fmt: skip
        "centre": {"ra": CENTRE_DEG[0], "dec": CENTRE_DEG[1]},
        "field_size": "200 arcsec",
    }
    path = out / "columns.yaml"
    path.write_text(
        "# Column map of survey.fits (made by `bayeswl make-survey-example`): shapes carry\n"
        "# per-galaxy responses R11/R22, an additive bias C1/C2 and m = -0.015 (docs/survey.md)\n"
        + yaml.safe_dump(columns, sort_keys=False)
    )
    truth = {}
    for name, h in table.meta["truth"].items():
        hra, hdec = tangent_to_sky([h["x"]], [h["y"]], centre)
        truth[name] = {"ra": float(hra[0]), "dec": float(hdec[0]), "m200": float(h["m200"]),
                       "x": float(h["x"]), "y": float(h["y"])}  # fmt: skip
    (out / "truth.yaml").write_text(
        f"# The simulated truth of survey.fits (seed {seed}, realisation {realisation}); "
        "x west, y north [arcsec] about the centre\n" + yaml.safe_dump(truth, sort_keys=False)
    )
    return path
