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
            table = Table.read(path, format="hdf5", path=HDF5_PATH)
        elif fmt == "fits":
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                table = Table.read(path, hdu=1)
                with fits.open(path) as hdul:
                    if "META" in hdul:
                        table.meta = yaml.safe_load(hdul["META"].data["yaml"][0])
        else:
            table = Table.read(path, format=fmt)
    except Exception as exc:  # astropy raises many types for a file it cannot parse
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BayeswlInputError(
            f"cannot read catalogue ({fmt}): {first}", source=str(path)
        ) from None
    validate_catalogue(table, source=str(path))
    return table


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
        if c.ndim != 1 or c.dtype.kind not in "biuf":
            raise BayeswlInputError(
                f"expected one number per galaxy, got {c.dtype} of shape {c.shape}",
                source=source,
                key=col,
            )
        bad = ~np.isfinite(np.asarray(c, dtype=float))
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
    truth = table.meta.get("truth")
    if truth is not None and not (
        isinstance(truth, dict)
        and all(isinstance(v, dict) and "profile" in v for v in truth.values())
    ):
        raise BayeswlInputError(
            "expected a mapping halo → {profile, parameters}",
            source=source,
            key="meta.truth",
            value=str(truth)[:60],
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
