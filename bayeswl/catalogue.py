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

import numpy as np
import yaml
from astropy.io import fits
from astropy.table import Table

from .errors import BayeswlInputError
from .fileio import atomic_path, file_sha256  # noqa: F401  (file_sha256: re-exported)

COLUMNS = ("x", "y", "z", "e1", "e2", "e1_int", "e2_int", "kappa", "g1", "g2", "member")
REQUIRED_FOR_FIT = ("x", "y", "e1", "e2")
HDF5_PATH = "catalogue"


def write_catalogue(table: Table, path: str | Path) -> Path:
    """Write ``table`` to ``path`` (.h5/.hdf5 or .fits/.fit) atomically."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".h5", ".hdf5", ".fits", ".fit"):
        raise BayeswlInputError(
            "unknown catalogue format; use .h5 or .fits", key="--out", value=str(path)
        )
    with atomic_path(path) as tmp:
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


def read_catalogue(path: str | Path) -> Table:
    """Read a catalogue written by :func:`write_catalogue` and check it can be fitted."""
    path = Path(path)
    if not path.exists():
        raise BayeswlInputError("no such catalogue file", source=str(path))
    suffix = path.suffix.lower()
    try:
        if suffix in (".h5", ".hdf5"):
            table = Table.read(path, format="hdf5", path=HDF5_PATH)
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                table = Table.read(path, hdu=1)
                with fits.open(path) as hdul:
                    if "META" in hdul:
                        table.meta = yaml.safe_load(hdul["META"].data["yaml"][0])
    except (OSError, KeyError, ValueError) as exc:
        raise BayeswlInputError(f"cannot read catalogue: {exc}", source=str(path)) from None
    validate_catalogue(table, source=str(path))
    return table


def validate_catalogue(table: Table, *, source: str) -> None:
    """Raise a one-line error for an empty catalogue, missing columns or non-finite values."""
    for col in REQUIRED_FOR_FIT:
        if col not in table.colnames:
            raise BayeswlInputError("missing column", source=source, key=col)
    if len(table) == 0:
        raise BayeswlInputError("empty catalogue (no galaxies)", source=source)
    for col in (*REQUIRED_FOR_FIT, *(c for c in ("z",) if c in table.colnames)):
        bad = ~np.isfinite(np.asarray(table[col], dtype=float))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise BayeswlInputError(
                f"{bad.sum()} non-finite value(s), first at row {i}",
                source=source,
                key=col,
                value=float(table[col][i]),
            )
    e = np.hypot(np.asarray(table["e1"], float), np.asarray(table["e2"], float))
    if np.any(e >= 1):
        i = int(np.flatnonzero(e >= 1)[0])
        raise BayeswlInputError(
            f"{(e >= 1).sum()} shape(s) with |e| >= 1, first at row {i}",
            source=source,
            key="e1,e2",
            value=float(e[i]),
        )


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
