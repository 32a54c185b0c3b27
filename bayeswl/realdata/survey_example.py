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

from ..config import SurveySpec, load_field
from ..shipped import shipped
from ..simulate import simulate
from .sky import tangent_to_sky
from .survey_format import to_survey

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
    spec = SurveySpec(m=M_BIAS, response=0.70, response_scatter=0.08, c_mean=(1.0e-3, -5.0e-4),
                      c_scatter=5.0e-4, centre=CENTRE_DEG)  # fmt: skip
    survey, columns = to_survey(table, spec, rng, sigma_int=SIGMA_INT)
    survey.write(out / "survey.fits", overwrite=True)
    columns["field_size"] = "200 arcsec"
    centre = SkyCoord(*CENTRE_DEG, unit="deg")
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
