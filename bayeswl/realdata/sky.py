"""Real shear catalogues on the sky: column maps, calibration, tangent-plane projection.

A catalogue in FITS, ECSV or CSV (anything ``astropy.table.Table.read`` reads) is mapped to
bayeswl's columns by a column map, calibrated (survey multiplicative bias m, additive c1/c2,
metacalibration responses R11/R22, see :func:`calibrate_shapes`), converted to CONVENTIONS'
χ-type ellipticity with the sign of e2 as declared, projected about the cluster centre with
astropy (``SkyOffsetFrame``; x = −Δlon (west), y = Δlat (north), arcsec), and cleaned: rows with
non-finite values, |e| ≥ 1 or outside the field are dropped and counted in a warning, never
silently.
"""

from __future__ import annotations

import copy
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import astropy.units as u
import numpy as np
from astropy.coordinates import SkyCoord
from astropy.table import Table
from pydantic import BaseModel, ConfigDict

from ..catalogue import DroppedRowsWarning  # noqa: F401  (re-exported)
from ..config import pydantic_validate
from ..errors import BayeswlInputError
from ..lensing import chi_to_epsilon, epsilon_to_chi  # noqa: F401  (re-exported)
from ..skyproj import (  # noqa: F401  (re-exported)
    estimated_sky_positions,
    sky_to_tangent,
    tangent_to_sky,
)
from ..units import is_plain_number, to_value


class ColumnMap(BaseModel):
    """Which catalogue column holds what, and the conventions of its shapes."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    ra: str = "ra"
    dec: str = "dec"
    e1: str = "e1"
    e2: str = "e2"
    sigma_e: str | None = None  # per-component measurement noise (exact form: convolved)
    weight: str | None = None  # inverse total variance 1/σ² (instead of sigma_e)
    z: str | None = None  # photometric or spectroscopic redshift
    member: str | None = None  # boolean cluster-member flag
    ellipticity: Literal["chi", "epsilon"] = "chi"  # χ = (a²−b²)/(a²+b²), ε = (a−b)/(a+b)
    e2_sign: Literal[1, -1] = 1  # −1 for catalogues whose e2 has the opposite sign
    format: str | None = None  # astropy format name, if the suffix does not tell
    #: values that mean "no value" in any mapped column (KiDS Z_B = -99, ...): read as missing
    missing: tuple[float, ...] = ()
    # survey calibration: a column name, or one number for the whole catalogue
    m: str | float | None = None  # multiplicative bias, e_obs = (1 + m) e + c
    c1: str | float | None = None  # additive bias, subtracted per galaxy
    c2: str | float | None = None
    R11: str | float | None = None  # metacalibration responses (DES), e_obs,i = R_ii e_i + c_i
    R22: str | float | None = None


COLUMN_MAP_KEYS = tuple(ColumnMap.model_fields)
CALIBRATION_KEYS = ("m", "c1", "c2", "R11", "R22")


def parse_column_map(data, *, source: str, key: str = "columns") -> ColumnMap:
    """A :class:`ColumnMap` from a YAML mapping; an unknown key or a bad value is one line that
    names the key (an unknown key also lists the allowed ones)."""
    return pydantic_validate(ColumnMap, data, source=source, prefix=key)


def calibrate_shapes(
    e: np.ndarray,
    *,
    m: np.ndarray | float | None = None,
    c1: np.ndarray | float | None = None,
    c2: np.ndarray | float | None = None,
    R11: np.ndarray | float | None = None,
    R22: np.ndarray | float | None = None,
    weights: np.ndarray | None = None,
) -> tuple[np.ndarray, float, dict[str, float]]:
    """Survey-calibrated complex shapes, in the catalogue's own convention and sign.

    The catalogue's shapes are taken as ``e_obs,i = (1 + m) R_ii e_i + c_i``. The additive
    bias is subtracted per galaxy; the multiplicative bias and the responses are applied as
    their (weighted) means over the catalogue, ``e_i = (e_obs,i − c_i) / ((1 + ⟨m⟩) ⟨R_ii⟩)``,
    as KiDS, HSC and DES prescribe for ensemble shear estimates (a per-galaxy m or R is noisy;
    dividing by it would bias). Returns the calibrated shapes, the factor
    ``(1 + ⟨m⟩)(⟨R11⟩ + ⟨R22⟩)/2`` by which per-galaxy shape errors are divided, and the means
    applied (for provenance).
    """

    def mean(v) -> float:
        v = np.broadcast_to(np.asarray(v, dtype=float), e.shape)
        ok = np.isfinite(v)
        w = np.ones(e.shape) if weights is None else np.asarray(weights, dtype=float)
        ok &= np.isfinite(w)
        return float(np.sum(w[ok] * v[ok]) / np.sum(w[ok]))

    info: dict[str, float] = {}
    out = np.asarray(e, dtype=complex)
    if c1 is not None or c2 is not None:
        out = out - (np.asarray(0.0 if c1 is None else c1, dtype=float)
                     + 1j * np.asarray(0.0 if c2 is None else c2, dtype=float))  # fmt: skip
        info["c1_mean"] = mean(0.0 if c1 is None else c1)
        info["c2_mean"] = mean(0.0 if c2 is None else c2)
    one_plus_m = 1.0
    if m is not None:
        info["m_mean"] = mean(m)
        one_plus_m = 1.0 + info["m_mean"]
    r11 = r22 = 1.0
    if R11 is not None or R22 is not None:
        r11 = info["R11_mean"] = mean(1.0 if R11 is None else R11)
        r22 = info["R22_mean"] = mean(1.0 if R22 is None else R22)
    for name, v in (("1 + <m>", one_plus_m), ("<R11>", r11), ("<R22>", r22)):
        if not (np.isfinite(v) and v > 0):
            raise BayeswlInputError(
                f"calibration gives {name} = {v:.4g}, which must be positive",
                key="columns.m" if name == "1 + <m>" else f"columns.{name[1:-1]}",
                value=v,
            )
    out = (out.real / (one_plus_m * r11)) + 1j * (out.imag / (one_plus_m * r22))
    return out, one_plus_m * (r11 + r22) / 2.0, info


def read_sky_catalogue(
    path, columns: ColumnMap, centre: SkyCoord, *, field_size: float | None = None
) -> Table:
    """A bayeswl catalogue (x, y, e1, e2 and optional sigma_e/sigma_total, z, member).

    ``field_size`` [arcsec]: keep only galaxies inside the square of that side about the centre.
    """
    src = str(path)
    raw, needed, cols = _mapped_columns(path, columns)
    weights = cols.get("weight")
    with np.errstate(invalid="ignore"):  # NaN rows are counted below, not warned about
        e, response, calibration, e_ok = _calibrated_chi(cols, columns, src)
        x, y = sky_to_tangent(cols["ra"], cols["dec"], centre)
        out = Table({"x": x, "y": y, "e1": e.real, "e2": e.imag})
        if "sigma_e" in cols:
            out["sigma_e"] = cols["sigma_e"] / response
        if weights is not None:
            positive = weights > 0
            out["sigma_total"] = np.where(positive, 1.0 / np.sqrt(np.where(positive, weights, 1.0)),
                                          np.nan) / response  # fmt: skip
        bad_z = np.zeros(len(out), bool)
        if "z" in cols:
            z = cols["z"]
            bad_z = ~(np.isfinite(z) & (z >= 0))
            out["z"] = np.where(bad_z, np.nan, z)  # left out only by a fit that uses z
        if "member" in needed:
            out["member"] = _member_flags(raw[needed["member"]], source=src, key=needed["member"])
        usable = _row_checks(cols, x, y, e_ok, field_size)
    keep, causes = _usable_rows(usable, src, columns.ellipticity)
    n_bad_z = int((keep & bad_z).sum())
    if n_bad_z:
        warnings.warn(
            f"{src}: {n_bad_z} rows without a usable z (non-finite or < 0): a fit with "
            "z_source: per_galaxy leaves them out",
            DroppedRowsWarning,
            stacklevel=2,
        )
    out = out[keep]
    out.meta.update(
        {
            "source": src,
            "centre_ra": float(centre.ra.deg),
            "centre_dec": float(centre.dec.deg),
            "dropped": causes,
            "bad_z": n_bad_z,
            "column_map": columns.model_dump(exclude_none=True),
            "ellipticity": columns.ellipticity,  # of sigma_e / sigma_total and the fit's σ_int
            "calibration": calibration,
        }
    )
    if len(out) == 0:
        raise BayeswlInputError("no usable galaxies left after cleaning", source=src)
    return out


def _calibrated_chi(
    cols: dict, columns: ColumnMap, src: str
) -> tuple[np.ndarray, float, dict[str, float], np.ndarray]:
    """The catalogue's shapes calibrated (c, m, R) and in χ with bayeswl's e2 sign; the mean
    response; the calibration summary; and |e| < 1 in the catalogue's own convention."""

    def value(name):  # a calibration column, or one number, or absent
        v = getattr(columns, name)
        return cols[name] if isinstance(v, str) else v

    try:
        e, response, calibration = calibrate_shapes(
            cols["e1"] + 1j * cols["e2"],
            weights=cols.get("weight"),
            **{k: value(k) for k in CALIBRATION_KEYS},
        )
    except BayeswlInputError as exc:
        raise BayeswlInputError(exc.message, source=src, key=exc.key, value=exc.value) from None
    # |e| < 1 in the catalogue's own convention: an ε of 1.3 would become a χ of 0.97
    e_ok = np.abs(e) < 1.0
    e = e.real + 1j * columns.e2_sign * e.imag
    if columns.ellipticity == "epsilon":
        e = epsilon_to_chi(e)
    return e, response, calibration, e_ok


def _row_checks(
    cols: dict, x: np.ndarray, y: np.ndarray, e_ok: np.ndarray, field_size: float | None
) -> dict[str, np.ndarray]:
    """Per cause of a drop, in the order they are counted, True where a row passes: finite
    position, shape, σ and weight; a weight > 0; ``e_ok`` (|e| < 1); inside the square of side
    ``field_size`` [arcsec] about the centre."""
    finite = np.isfinite(x) & np.isfinite(y) & np.isfinite(cols["e1"]) & np.isfinite(cols["e2"])
    if "sigma_e" in cols:
        finite &= np.isfinite(cols["sigma_e"])
    weight_ok = np.ones(len(x), bool)
    weights = cols.get("weight")
    if weights is not None:
        finite &= np.isfinite(weights)
        weight_ok = ~(weights <= 0)  # a zero weight is unusable
    inside = np.ones(len(x), bool)
    if field_size is not None:
        inside = (np.abs(x) <= field_size / 2) & (np.abs(y) <= field_size / 2)
    return {"non_finite": finite, "weight_le_0": weight_ok, "e_ge_1": e_ok, "outside": inside}


def _mapped_columns(path, columns: ColumnMap) -> tuple[Table, dict, dict]:
    """The raw table, the column each mapped key names, and every mapped column but the
    member flag as floats (masked and declared-missing entries NaN); a missing column or an
    undeclared sentinel (-99, ...) is one error line."""
    src = str(path)
    try:
        raw = Table.read(path, format=columns.format) if columns.format else Table.read(path)
    except (OSError, ValueError) as exc:
        raise BayeswlInputError(f"cannot read catalogue: {exc}", source=src) from None
    needed = {"ra": columns.ra, "dec": columns.dec, "e1": columns.e1, "e2": columns.e2}
    for opt in ("sigma_e", "weight", "z", "member", *CALIBRATION_KEYS):
        if isinstance(getattr(columns, opt), str):
            needed[opt] = getattr(columns, opt)
    for key, col in needed.items():
        if col not in raw.colnames:
            raise BayeswlInputError(
                f"column map names a missing column (has {', '.join(raw.colnames)})",
                source=src,
                key=f"columns.{key}",
                value=col,
            )

    def read(name):
        c = raw[needed[name]]
        v = np.asarray(c.filled(np.nan) if hasattr(c, "filled") else c, dtype=float)
        if columns.missing:
            v = np.where(np.isin(v, columns.missing), np.nan, v)
        return v

    cols = {key: read(key) for key in needed if key != "member"}  # each column read once
    for key, v in cols.items():
        hits = np.isin(v, _SENTINELS)
        if hits.any():
            value = float(v[hits][0])
            raise BayeswlInputError(
                f"{int(hits.sum())} rows hold {value:g}, a missing-value sentinel? Declare it "
                f"(columns.missing: [{value:g}]) so those rows count as missing, or remove them",
                source=src,
                key=f"columns.{key}",
                value=needed[key],
            )
    return raw, needed, cols


def _usable_rows(usable: dict[str, np.ndarray], src: str, ellipticity: str):
    """The rows every test of ``usable`` (cause → row passes) passes, and how many rows each
    cause dropped first (in that order); a warning per cause that dropped any."""
    causes = {}
    left = np.ones(len(next(iter(usable.values()))), bool)
    for cause, ok in usable.items():
        causes[cause] = int((left & ~ok).sum())
        left &= ok
    words = {
        "non_finite": "a non-finite position, shape or error",
        "weight_le_0": "weight <= 0",
        "e_ge_1": f"|e| >= 1 (as {ellipticity})",
        "outside": "outside the field",
    }
    for cause, n in causes.items():
        if n:
            warnings.warn(f"{src}: dropped {n} of {len(left)} rows: {words[cause]}",
                          DroppedRowsWarning, stacklevel=3)  # fmt: skip
    return left, causes


#: values surveys use for "no value" (refused unless declared in ``columns.missing``)
_SENTINELS = (-99.0, -999.0, -9999.0)


def _member_flags(column, *, source: str, key: str) -> np.ndarray:
    """A member column as booleans: bool, 0/1 integers, or the strings true/false/yes/no/1/0."""
    v = np.asarray(column)
    if v.dtype.kind == "b":
        return v.astype(bool)
    if v.dtype.kind in "iu" and np.isin(v, (0, 1)).all():
        return v.astype(bool)
    if v.dtype.kind in "US":
        words = np.char.lower(np.char.strip(v.astype(str)))
        yes, no = (
            np.isin(words, ("true", "yes", "1", "t", "y")),
            np.isin(words, ("false", "no", "0", "f", "n")),
        )
        if (yes | no).all():
            return yes
    raise BayeswlInputError(
        "a member column must be true/false (or 0/1, yes/no)",
        source=source,
        key=f"columns.member ({key})",
        value=str(v[:1]),
    )


@dataclass(frozen=True)
class SkyFrame:
    """How to read a sky catalogue: its column map, the centre of the tangent plane, and the
    side of the square field kept about it [arcsec] (None: keep every galaxy)."""

    columns: ColumnMap
    centre: SkyCoord
    field_size: float | None = None
    #: the cluster's redshift, given with the data (column-map or cluster file)
    z_lens: float | None = None
    source: str = ""

    def read(self, path: str | Path) -> Table:
        table = read_sky_catalogue(path, self.columns, self.centre, field_size=self.field_size)
        if self.z_lens is not None:
            table.meta["z_lens"] = self.z_lens
            table.meta["z_lens_source"] = self.source
        return table


def parse_centre(value, *, source: str = "command line", key: str = "--centre") -> SkyCoord:
    """A sky position from ``{ra: deg, dec: deg}``, ``"RA,DEC"`` in degrees, or any string
    astropy's ``SkyCoord`` reads with its units (``"10h00m24s +2d12m00s"``)."""
    try:
        if isinstance(value, dict) and {"ra", "dec"} <= set(value):
            return SkyCoord(float(value["ra"]) * u.deg, float(value["dec"]) * u.deg)
        if isinstance(value, str):
            parts = value.replace(",", " ").split()
            if len(parts) == 2 and all(is_plain_number(p) for p in parts):
                return SkyCoord(float(parts[0]) * u.deg, float(parts[1]) * u.deg)
            return SkyCoord(value)
    except (TypeError, ValueError):
        pass
    raise BayeswlInputError(
        "expected a sky position: {ra: deg, dec: deg}, 'RA,DEC' in degrees or '10h00m24s +2d12m'",
        source=source,
        key=key,
        value=value,
    )


_SKY_CIRCLE = re.compile(
    r"^\s*circle\(\s*ra\s*=\s*([^,]+),\s*dec\s*=\s*([^,]+),\s*r\s*=\s*([^)]+)\)\s*$"
)


def resolve_sky_priors(model: dict, centre: SkyCoord, *, source: str) -> dict:
    """A model mapping whose ``position: circle(ra=RA, dec=DEC, r=R)`` priors (RA, Dec in
    degrees, R with its unit, arcsec if none) are rewritten as ``circle(x0, y0, R)`` in the
    tangent plane about ``centre`` (x west, y north, arcsec), for fits of survey catalogues."""
    out = copy.deepcopy(model)
    for name, halo in (out.get("halos") or {}).items():
        raw = halo.get("position") if isinstance(halo, dict) else None
        m = _SKY_CIRCLE.match(raw) if isinstance(raw, str) else None
        if not m:
            continue
        key = f"halos.{name}.position"
        try:
            ra, dec = float(m.group(1)), float(m.group(2))
        except ValueError:
            raise BayeswlInputError("ra and dec must be numbers [deg]", source=source, key=key,
                                    value=raw) from None  # fmt: skip
        r = to_value(m.group(3).strip(), "arcsec", key=key, source=source)
        x, y = sky_to_tangent([ra], [dec], centre)
        halo["position"] = f"circle({float(x[0])!r}, {float(y[0])!r}, {float(r)!r})"
    return out
