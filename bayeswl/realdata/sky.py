"""Real shear catalogues on the sky: column maps, shape conventions, tangent-plane projection.

A catalogue in FITS, ECSV or CSV (anything ``astropy.table.Table.read`` reads) is mapped to
bayeswl's columns by a column map, converted to CONVENTIONS' χ-type ellipticity with the sign of
e2 as declared, projected about the cluster centre with astropy (``SkyOffsetFrame``; x = −Δlon
(west), y = Δlat (north), arcsec), and cleaned: rows with non-finite values, |e| ≥ 1 or outside
the field are dropped and counted in a warning, never silently.
"""

from __future__ import annotations

import warnings
from typing import Literal

import astropy.units as u
import numpy as np
from astropy.coordinates import SkyCoord
from astropy.table import Table
from pydantic import BaseModel, ConfigDict

from ..errors import BayeswlInputError


class ColumnMap(BaseModel):
    """Which catalogue column holds what, and the conventions of its shapes."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    ra: str = "ra"
    dec: str = "dec"
    e1: str = "e1"
    e2: str = "e2"
    sigma_e: str | None = None  # per-component shape-measurement error (added to σ_int)
    weight: str | None = None  # inverse total variance 1/σ² (instead of sigma_e)
    z: str | None = None  # photometric or spectroscopic redshift
    member: str | None = None  # boolean cluster-member flag
    ellipticity: Literal["chi", "epsilon"] = "chi"  # χ = (a²−b²)/(a²+b²), ε = (a−b)/(a+b)
    e2_sign: Literal[1, -1] = 1  # −1 for catalogues whose e2 has the opposite sign
    format: str | None = None  # astropy format name, if the suffix does not tell


class DroppedRowsWarning(UserWarning):
    """Rows of a real catalogue were dropped (NaN, |e| ≥ 1, outside the field)."""


def epsilon_to_chi(eps: np.ndarray) -> np.ndarray:
    """χ = 2ε / (1 + |ε|²) for complex ε-type (a−b)/(a+b) ellipticities."""
    return 2.0 * eps / (1.0 + np.abs(eps) ** 2)


def chi_to_epsilon(chi: np.ndarray) -> np.ndarray:
    """The inverse: ε = χ / (1 + √(1 − |χ|²))."""
    return chi / (1.0 + np.sqrt(1.0 - np.abs(chi) ** 2))


def sky_to_tangent(ra, dec, centre: SkyCoord) -> tuple[np.ndarray, np.ndarray]:
    """Tangent-plane x (west), y (north) [arcsec] of (ra, dec) [deg] about ``centre``."""
    c = SkyCoord(np.asarray(ra, dtype=float) * u.deg, np.asarray(dec, dtype=float) * u.deg)
    off = c.transform_to(centre.skyoffset_frame())
    return -off.lon.to_value(u.arcsec), off.lat.to_value(u.arcsec)


def tangent_to_sky(x, y, centre: SkyCoord) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`sky_to_tangent`: (ra, dec) [deg] of tangent-plane (x, y) [arcsec]."""
    frame = centre.skyoffset_frame()
    off = SkyCoord(
        lon=-np.asarray(x, dtype=float) * u.arcsec,
        lat=np.asarray(y, dtype=float) * u.arcsec,
        frame=frame,
    )
    icrs = off.transform_to("icrs")
    return icrs.ra.to_value(u.deg), icrs.dec.to_value(u.deg)


def read_sky_catalogue(
    path, columns: ColumnMap, centre: SkyCoord, *, field_size: float | None = None
) -> Table:
    """A bayeswl catalogue (x, y, e1, e2 and optional sigma_e/sigma_total, z, member).

    ``field_size`` [arcsec]: keep only galaxies inside the square of that side about the centre.
    """
    src = str(path)
    try:
        raw = Table.read(path, format=columns.format) if columns.format else Table.read(path)
    except (OSError, ValueError) as exc:
        raise BayeswlInputError(f"cannot read catalogue: {exc}", source=src) from None
    needed = {"ra": columns.ra, "dec": columns.dec, "e1": columns.e1, "e2": columns.e2}
    for opt in ("sigma_e", "weight", "z", "member"):
        if getattr(columns, opt):
            needed[opt] = getattr(columns, opt)
    for key, col in needed.items():
        if col not in raw.colnames:
            raise BayeswlInputError(
                f"column map names a missing column (has {', '.join(raw.colnames)})",
                source=src,
                key=f"columns.{key}",
                value=col,
            )

    def col(name):
        c = raw[needed[name]]
        return np.asarray(c.filled(np.nan) if hasattr(c, "filled") else c, dtype=float)

    e = col("e1") + 1j * columns.e2_sign * col("e2")
    if columns.ellipticity == "epsilon":
        e = epsilon_to_chi(e)
    x, y = sky_to_tangent(col("ra"), col("dec"), centre)
    out = Table({"x": x, "y": y, "e1": e.real, "e2": e.imag})
    if "sigma_e" in needed:
        out["sigma_e"] = col("sigma_e")
    if "weight" in needed:
        with np.errstate(divide="ignore", invalid="ignore"):
            out["sigma_total"] = 1.0 / np.sqrt(col("weight"))
    if "z" in needed:
        out["z"] = col("z")
    if "member" in needed:
        out["member"] = np.asarray(raw[needed["member"]], dtype=bool)
    numeric = [c for c in out.colnames if c != "member"]
    finite = np.all([np.isfinite(np.asarray(out[c], float)) for c in numeric], axis=0)
    if "sigma_total" in out.colnames:
        finite &= np.asarray(out["sigma_total"], float) > 0  # a zero weight is unusable
    e_ok = np.hypot(out["e1"], out["e2"]) < 1.0
    inside = np.ones(len(out), bool)
    if field_size is not None:
        inside = (np.abs(out["x"]) <= field_size / 2) & (np.abs(out["y"]) <= field_size / 2)
    keep = finite & e_ok & inside
    n_nan, n_e, n_out = (
        int((~finite).sum()),
        int((finite & ~e_ok).sum()),
        int((finite & e_ok & ~inside).sum()),
    )
    if n_nan or n_e or n_out:
        warnings.warn(
            f"{src}: dropped {n_nan + n_e + n_out} of {len(out)} rows "
            f"({n_nan} non-finite, {n_e} with |e| >= 1, {n_out} outside the field)",
            DroppedRowsWarning,
            stacklevel=2,
        )
    out = out[keep]
    out.meta.update(
        {
            "source": src,
            "centre_ra": float(centre.ra.deg),
            "centre_dec": float(centre.dec.deg),
            "dropped": {"non_finite": n_nan, "e_ge_1": n_e, "outside": n_out},
        }
    )
    if len(out) == 0:
        raise BayeswlInputError("no usable galaxies left after cleaning", source=src)
    return out
