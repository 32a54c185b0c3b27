"""A simulated catalogue written as a survey publishes it, and read back as a user reads one.

:func:`to_survey` turns a bayeswl catalogue (x, y [arcsec], χ e1, e2, and the convention of
its shapes in ``meta["ellipticity"]``) into a survey table: RA/Dec in degrees about a centre,
shapes in the catalogue's own convention (ε for a field drawn in ε) that carry the survey's
calibration, ``E_i = (1 + m) R_ii e_i + c_i`` (per-galaxy responses and additive biases, one m),
and lensfit-like weights w = 1/[((1 + m) R̄)² (σ_n² + σ_int²)], σ_n the catalogue's sigma_e
(0 without one). :func:`survey_round_trip` writes that table to FITS and reads it back through
:func:`bayeswl.realdata.sky.read_sky_catalogue` with the column map that undoes it: what a fit
of a survey catalogue sees, so that a calibration run covers the whole survey path.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np
from astropy.coordinates import SkyCoord
from astropy.table import Table

from ..config import SurveySpec
from ..lensing import chi_to_epsilon
from .sky import parse_column_map, read_sky_catalogue, tangent_to_sky


def to_survey(
    table: Table, spec: SurveySpec, rng: np.random.Generator, *, sigma_int: float
) -> tuple[Table, dict]:
    """(survey table, column-map mapping) of a bayeswl catalogue; ``sigma_int`` is the intrinsic
    σ per component in the catalogue's convention that the weights include."""
    n = len(table)
    centre = SkyCoord(*spec.centre, unit="deg")
    ra, dec = tangent_to_sky(table["x"], table["y"], centre)
    r11 = np.clip(rng.normal(spec.response, spec.response_scatter, n), 0.3 * spec.response, None)
    r22 = np.clip(rng.normal(spec.response, spec.response_scatter, n), 0.3 * spec.response, None)
    c1 = rng.normal(spec.c_mean[0], spec.c_scatter, n)
    c2 = rng.normal(spec.c_mean[1], spec.c_scatter, n)
    r11_mean, r22_mean = float(np.mean(r11)), float(np.mean(r22))  # equal weights below
    response = (1.0 + spec.m) * (r11_mean + r22_mean) / 2.0
    sigma_n = np.asarray(table["sigma_e"], float) if "sigma_e" in table.colnames else 0.0
    weight = np.broadcast_to(1.0 / (response * np.hypot(sigma_n, sigma_int)) ** 2, (n,))
    convention = table.meta.get("ellipticity", "chi")
    e = np.asarray(table["e1"], float) + 1j * np.asarray(table["e2"], float)
    if convention == "epsilon":
        e = chi_to_epsilon(e)
    out = Table(
        {
            "RA": ra,
            "DEC": dec,
            "E_1": (1.0 + spec.m) * r11_mean * e.real + c1,
            "E_2": (1.0 + spec.m) * r22_mean * e.imag + c2,
            "R11": r11,
            "R22": r22,
            "C1": c1,
            "C2": c2,
            "WEIGHT": np.array(weight),
            "Z_PHOT": np.asarray(table["z"], float),
        }  # fmt: skip
    )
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
            "m": float(spec.m),
            **({"ellipticity": "epsilon"} if convention == "epsilon" else {}),
        },  # fmt: skip
        "centre": {"ra": float(spec.centre[0]), "dec": float(spec.centre[1])},
    }
    return out, columns


def survey_round_trip(
    table: Table, spec: SurveySpec, *, sigma_int: float, seed: int, realisation: int
) -> Table:
    """The catalogue as a fit of its survey file sees it: :func:`to_survey` (deterministic in
    ``seed`` and ``realisation``), written to a temporary FITS file and read back through its
    column map. The simulation's metadata (truth, seed, field, z_lens) is carried over; the
    reader's own metadata (calibration applied, rows dropped) is kept beside it."""
    rng = np.random.default_rng([seed, realisation, 7])
    survey, columns = to_survey(table, spec, rng, sigma_int=sigma_int)
    cmap = parse_column_map(columns["columns"], source="<simulated survey>")
    centre = SkyCoord(*spec.centre, unit="deg")
    with tempfile.TemporaryDirectory(prefix="bayeswl-survey-") as tmp:
        path = Path(tmp) / "survey.fits"
        survey.write(path)
        with warnings.catch_warnings():  # rows dropped are counted in meta["dropped"]
            warnings.simplefilter("ignore")
            out = read_sky_catalogue(path, cmap, centre)
    reader_meta = dict(out.meta)
    out.meta = {**table.meta, **reader_meta, "source": f"survey of {table.meta.get('field')}"}
    return out
