"""numba, when it can be imported, and the one decorator every compiled kernel uses.

Compiled kernels are plain Python functions of scalars and arrays; :func:`njit` compiles them
with numba's on-disk cache (a second process loads them instead of recompiling) or returns them
unchanged when numba is missing, in which case bayeswl uses its numpy paths and says so once.

numba keys a cached kernel by the stamp of the file that defines it, but a kernel freezes what
it inlines from other modules (noise.py's quadrature rules in shape_kernels.py's kernels, say):
changing only those would load a stale kernel. At import, :func:`clear_stale_kernel_cache`
therefore compares a hash of every kernel module and of the package modules they import with
the one stored beside the cache, and removes the package's cached kernels when it differs.
"""

from __future__ import annotations

import hashlib
import os
import re
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

try:
    import numba
except Exception:  # pragma: no cover - exercised by the fallback test (numba hidden)
    numba = None
    warnings.warn(
        "numba unavailable: bayeswl falls back to its (slower) numpy likelihood",
        RuntimeWarning,
        stacklevel=2,
    )

HAVE_NUMBA = numba is not None
_compiled = HAVE_NUMBA


def use_compiled() -> bool:
    """Whether the compiled kernels are used: numba is there and no :func:`numpy_reference`
    block is open. Every layer that has a compiled and a numpy path asks this one switch."""
    return _compiled


@contextmanager
def numpy_reference() -> Iterator[None]:
    """Within the block every layer takes its numpy path (likelihoods built there are the
    numpy :class:`~bayeswl.likelihood.ShearLikelihood`, NFW's f and h the numpy formulas): the
    reference the compiled kernels are tested against, and the bench's baseline."""
    global _compiled
    old, _compiled = _compiled, False
    try:
        yield
    finally:
        _compiled = old


#: where the fingerprint of the kernel sources is kept, beside numba's in-tree cache files
STAMP_NAME = "numba_kernels.sha256"
_RELATIVE_IMPORT = re.compile(r"^\s*from\s+(\.+)([\w.]*)\s+import\s+(.+)$", re.MULTILINE)


def _imported_modules(path: Path, root: Path) -> set[Path]:
    """Package modules that ``path`` imports relatively (``from .x import y`` and
    ``from . import x``), as files under ``root``."""
    out = set()
    for dots, name, what in _RELATIVE_IMPORT.findall(path.read_text(encoding="utf-8")):
        base = path.parent
        for _ in range(len(dots) - 1):
            base = base.parent
        stems = [name] if name else [w.strip(" ()") for w in what.split(",")]
        for stem in stems:
            target = base.joinpath(*stem.split("."))
            for cand in (target.with_suffix(".py"), target / "__init__.py"):
                if cand.is_file() and root in cand.parents:
                    out.add(cand)
    return out


def kernel_fingerprint(root: Path) -> str:
    """sha256 over the text of every module under ``root`` that compiles kernels (imports
    ``_numba``) and of the package modules those import (what a kernel can inline)."""
    kernels = {p for p in root.rglob("*.py") if "_numba import" in p.read_text(encoding="utf-8")}
    files = set(kernels)
    for p in kernels:
        files |= _imported_modules(p, root)
    h = hashlib.sha256()
    for p in sorted(files):
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def clear_stale_kernel_cache(root: Path) -> bool:
    """Remove numba's cached kernels (``__pycache__/*.nbi``, ``*.nbc``) under ``root`` when
    :func:`kernel_fingerprint` differs from the one stored with them, and store the new one.
    Returns whether it removed anything. A read-only install (numba then caches in the user's
    directory, keyed by the installed files' stamps, which a reinstall renews) is left alone."""
    stamp = root / "__pycache__" / STAMP_NAME
    try:
        fp = kernel_fingerprint(root)
        if stamp.is_file() and stamp.read_text() == fp:
            return False
        stale = [p for p in root.rglob("__pycache__/*") if p.suffix in (".nbi", ".nbc")]
        for p in stale:
            p.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(fp)
        tmp.replace(stamp)
        return bool(stale)
    except OSError:
        return False


if HAVE_NUMBA:
    clear_stale_kernel_cache(Path(__file__).resolve().parent)

#: Reassociation and FMA contraction let LLVM vectorise sums over galaxies (with numpy's error
#: model, below: numba's default checks every division for zero, a branch that stops
#: vectorisation); no nnan/ninf, so the guards that map non-finite values to −∞ stay in force.
FASTMATH = {"contract", "reassoc", "arcp", "nsz"}


def njit(fn=None, *, fast: bool = False, inline: bool = False):
    """``numba.njit(cache=True, error_model="numpy")`` (with :data:`FASTMATH` if ``fast``), or
    ``fn`` itself.

    ``error_model="numpy"``: a division by zero gives ±inf or NaN, as in the numpy path, instead
    of a zero check and a raise in every iteration. ``inline``: numba inlines the function into
    its callers at its own IR level, where the inlined code takes the caller's fastmath flags
    (measured on the shape reduction's helpers: 5.6 → 5.0 µs per point).
    """

    def wrap(f):
        if not HAVE_NUMBA:
            return f
        return numba.njit(
            cache=True,
            fastmath=FASTMATH if fast else False,
            error_model="numpy",
            inline="always" if inline else "never",
        )(f)

    return wrap(fn) if fn is not None else wrap
