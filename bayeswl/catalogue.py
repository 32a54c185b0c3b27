"""The shear catalogue: an astropy Table with CONVENTIONS' columns, in HDF5 or FITS.

Columns (per galaxy): ``x, y`` [arcsec], ``z``, observed χ ellipticity ``e1, e2``, intrinsic
``e1_int, e2_int``, the true ``kappa, g1, g2`` at the galaxy for its own redshift, and ``member``.
Field metadata (``Table.meta``): ``field``, ``seed``, ``realisation``, ``z_lens``, ``truth``
(every halo's profile and parameters), ``config_yaml`` and ``bayeswl_version``.

HDF5 files hold the table at the path ``catalogue`` (``Table.read(path)`` finds it); FITS files
hold it in the first extension with the metadata YAML in an extension ``META``. Writes go to a
temporary file that is renamed into place, so a crash never leaves a half-written catalogue.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import astropy.units as u
import numpy as np
import yaml
from astropy.io import fits
from astropy.table import Table

from .errors import SEED_MAX, BayeswlInputError
from .fileio import (  # noqa: F401  (file_sha256: re-exported)
    atomic_path,
    check_expanded_size,
    file_sha256,
)

COLUMNS = ("x", "y", "z", "e1", "e2", "e1_int", "e2_int", "kappa", "g1", "g2", "member")
REQUIRED_FOR_FIT = ("x", "y", "e1", "e2")
HDF5_PATH = "catalogue"
SKY_COLUMN_NAMES = ("ra", "dec", "alpha_j2000", "delta_j2000", "raj2000", "dej2000", "ra_deg")


def write_catalogue(table: Table, path: str | Path) -> Path:
    """Write ``table`` to ``path`` (.h5/.hdf5 or .fits/.fit) atomically."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".h5", ".hdf5", ".fits", ".fit"):
        raise BayeswlInputError(
            "unknown catalogue format; use .h5 or .fits", key="--out", value=str(path)
        )
    size = 65536 + sum(table[c].nbytes for c in table.colnames)
    with atomic_path(path, size=size) as tmp:
        if suffix in (".h5", ".hdf5"):
            table.write(tmp, format="hdf5", path=HDF5_PATH, serialize_meta=True, overwrite=True)
        elif suffix in (".fits", ".fit"):
            data = Table(table, copy=True)
            data.meta = {}
            hdus = fits.HDUList([fits.PrimaryHDU(), fits.table_to_hdu(data)])
            meta = yaml.safe_dump(plain(dict(table.meta)), sort_keys=False)
            hdus.append(fits.BinTableHDU(Table({"yaml": [meta]}), name="META"))
            hdus.writeto(tmp, overwrite=True)
    return path


_ASCII = {".csv": "ascii.csv", ".ecsv": "ascii.ecsv"}


def _sniff(path: Path) -> str:
    """The catalogue's format from its first bytes (a suffix can lie), else from the suffix."""
    with open(path, "rb") as fh:
        head = fh.read(8)
    if head.startswith(b"\x89HDF"):
        return "hdf5"
    if head.startswith(b"SIMPLE"):
        return "fits"
    fmt = _ASCII.get(path.suffix.lower())
    if fmt is None:
        raise BayeswlInputError(
            "unknown catalogue format: HDF5, FITS, CSV (.csv) or ECSV (.ecsv)", source=str(path)
        )
    return fmt


class DroppedRowsWarning(UserWarning):
    """Rows of a catalogue were left out (NaN, |e| >= 1, outside the field, no usable z)."""


def read_catalogue(path: str | Path, sky=None) -> Table:
    """Read a catalogue (HDF5 or FITS as :func:`write_catalogue` writes them, or CSV/ECSV with
    the same columns) and check that it can be fitted; every problem is one line.

    ``sky`` (a :class:`bayeswl.realdata.sky.SkyFrame`): the file is a survey catalogue in
    RA/Dec, read through its column map, calibrated and projected about its centre; the
    centre stays in ``meta`` (``centre_ra``, ``centre_dec`` [deg]).
    """
    path = Path(path)
    if not path.is_file():
        raise BayeswlInputError("no such catalogue file", source=str(path))
    if sky is not None:
        table = sky.read(path)
        validate_catalogue(table, source=str(path))
        return table
    fmt = _sniff(path)
    try:
        if fmt == "hdf5":
            _refuse_virtual(path)
            table = Table.read(path, format="hdf5", path=HDF5_PATH)
        elif fmt == "fits":
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                with fits.open(path) as hdul:
                    tables = [(i, h.name) for i, h in enumerate(hdul)
                              if isinstance(h, fits.BinTableHDU | fits.TableHDU)
                              and h.name != "META"]  # fmt: skip
                    if len(tables) > 1:
                        raise BayeswlInputError(
                            "several tables (" + ", ".join(f"HDU {i} {n!r}" for i, n in tables)
                            + "); write the one to fit to a file of its own",
                            source=str(path),
                        )  # fmt: skip
                    table = Table.read(hdul, hdu=tables[0][0] if tables else 1)
                    if "META" in hdul:
                        meta = yaml.safe_load(hdul["META"].data["yaml"][0])
                        check_expanded_size(meta, source=f"{path} [META]")
                        table.meta = meta
        else:
            table = Table.read(path, format=fmt)
    except BayeswlInputError:
        raise
    except Exception as exc:  # astropy raises many types for a file it cannot parse
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BayeswlInputError(
            f"cannot read catalogue ({fmt}): {first}", source=str(path)
        ) from None
    check_expanded_size(dict(table.meta), source=f"{path} [meta]")
    honour_units(table, source=str(path))
    validate_catalogue(table, source=str(path))
    return table


def _refuse_virtual(path: Path) -> None:
    """A virtual HDF5 dataset whose source file is missing reads as zeros: refused."""
    import h5py

    with h5py.File(path, "r") as f:
        node = f.get(HDF5_PATH)
        if isinstance(node, h5py.Dataset) and node.is_virtual:
            raise BayeswlInputError(
                "a virtual dataset (its data live in other files); write the catalogue itself",
                source=str(path),
                key=HDF5_PATH,
            )


#: the unit each column is read in; a column with another unit is converted (an angle to
#: arcsec) or refused (a unit of another kind)
COLUMN_UNITS = {"x": u.arcsec, "y": u.arcsec, "e1": u.one, "e2": u.one, "sigma_e": u.one,
                "sigma_total": u.one, "z": u.one}  # fmt: skip


def honour_units(table: Table, *, source: str) -> None:
    """Columns with a unit are converted to :data:`COLUMN_UNITS` (x in arcmin or deg becomes
    arcsec); a unit that cannot be converted is a one-line error."""
    for col, unit in COLUMN_UNITS.items():
        if col not in table.colnames or table[col].unit is None:
            continue
        have = table[col].unit
        try:
            factor = have.to(unit)
        except u.UnitConversionError:
            raise BayeswlInputError(
                f"unit {have} cannot be read as {unit or 'dimensionless'}", source=source, key=col
            ) from None
        if factor != 1.0:
            table[col] = np.asarray(table[col], dtype=float) * factor
        table[col].unit = None if unit is u.one else unit


def validate_catalogue(table: Table, *, source: str) -> None:
    """Raise a one-line error for an empty catalogue, missing, non-numeric or multi-dimensional
    columns, non-finite values, |e| >= 1, or truth metadata that is not halo → parameters."""
    for col in REQUIRED_FOR_FIT:
        if col not in table.colnames:
            sky = [c for c in table.colnames if c.lower() in SKY_COLUMN_NAMES]
            hint = (
                f"; it has sky columns ({', '.join(sky)}): read it as a survey catalogue with "
                "--columns MAP.yaml [--centre RA,DEC] (docs/survey.md)"
                if sky
                else ""
            )
            raise BayeswlInputError(f"missing column{hint}", source=source, key=col)
    if len(table) == 0:
        raise BayeswlInputError("empty catalogue (no galaxies)", source=source)
    for col in (*REQUIRED_FOR_FIT, *(c for c in ("z", "sigma_e", "sigma_total")
                                     if c in table.colnames)):  # fmt: skip
        c = table[col]
        if c.ndim != 1 or c.dtype.kind not in "iuf":  # not booleans either
            raise BayeswlInputError(
                f"expected one number per galaxy, got {c.dtype} of shape {c.shape}",
                source=source,
                key=col,
            )
        mask = np.ma.getmaskarray(c) if hasattr(c, "mask") else None
        if mask is not None and mask.any():
            raise BayeswlInputError(
                f"{mask.sum()} empty cell(s), first at row {int(np.flatnonzero(mask)[0])}",
                source=source,
                key=col,
            )
        bad = ~np.isfinite(np.asarray(c, dtype=float))
        if col == "z":  # NaN: no usable z; only a fit that uses z leaves the galaxy out
            bad &= ~np.isnan(np.asarray(c, dtype=float))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise BayeswlInputError(
                f"{bad.sum()} non-finite value(s), first at row {i}",
                source=source,
                key=col,
                value=float(c[i]),
            )
    e = np.hypot(np.asarray(table["e1"], float), np.asarray(table["e2"], float))
    # noise can push a measured shape out of the unit disk: such a row is kept where the
    # catalogue gives its measurement error (the exact likelihood convolves with it)
    out = e >= 1
    if "sigma_e" in table.colnames:
        out &= ~(np.asarray(table["sigma_e"], float) > 0)
    if np.any(out):
        i = int(np.flatnonzero(out)[0])
        raise BayeswlInputError(
            f"{out.sum()} shape(s) with |e| >= 1 and no sigma_e > 0, first at row {i}",
            source=source,
            key="e1,e2",
            value=float(e[i]),
        )
    if "member" in table.colnames:
        m = table["member"]
        ok = m.dtype.kind == "b" or (m.dtype.kind in "iu" and np.isin(np.asarray(m), (0, 1)).all())
        if m.ndim != 1 or not ok:
            raise BayeswlInputError(
                f"expected true/false (or 0/1) per galaxy, got {m.dtype}", source=source,
                key="member", value=str(m[0]) if len(m) else None,
            )  # fmt: skip
    _check_meta(table.meta, source=source)


def _check_meta(meta, *, source: str) -> None:
    """The metadata a fit reads: seed and realisation integers a result can store, z_lens a
    number, truth a mapping halo → {profile, x, y, parameters as finite numbers}."""
    for key in ("seed", "realisation"):
        v = meta.get(key)
        if v is not None and (not isinstance(v, int | np.integer) or isinstance(v, bool)
                              or not -1 <= int(v) <= SEED_MAX):  # fmt: skip
            raise BayeswlInputError(f"expected an integer from -1 to {SEED_MAX}", source=source,
                                    key=f"meta.{key}", value=v)  # fmt: skip
    z = meta.get("z_lens")
    if z is not None and not _finite_number(z):
        raise BayeswlInputError("expected a redshift", source=source, key="meta.z_lens", value=z)
    truth = meta.get("truth")
    if truth is None:
        return
    if not isinstance(truth, dict) or not all(
        isinstance(v, dict) and isinstance(v.get("profile"), str) for v in truth.values()
    ):
        raise BayeswlInputError("expected a mapping halo → {profile, parameters}",
                                source=source, key="meta.truth", value=str(truth)[:60])  # fmt: skip
    for name, halo in truth.items():
        for k in ("x", "y"):
            if k not in halo:
                raise BayeswlInputError("missing key", source=source, key=f"meta.truth.{name}.{k}")
        for k, v in halo.items():
            if k != "profile" and not _finite_number(v):
                raise BayeswlInputError("expected a finite number", source=source,
                                        key=f"meta.truth.{name}.{k}", value=v)  # fmt: skip


def _finite_number(v) -> bool:
    return (isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool)
            and bool(np.isfinite(v)))  # fmt: skip


def plain(obj, *, nonfinite_to_none: bool = False):
    """Nested data as YAML/JSON-safe builtins (numpy scalars → Python numbers, string keys);
    with ``nonfinite_to_none``, NaN and ±inf become None (JSON has no NaN)."""
    if isinstance(obj, dict):
        return {str(k): plain(v, nonfinite_to_none=nonfinite_to_none) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [plain(v, nonfinite_to_none=nonfinite_to_none) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if nonfinite_to_none and isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj
