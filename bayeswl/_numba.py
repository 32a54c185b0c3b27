"""numba, when it can be imported, and the one decorator every compiled kernel uses.

Compiled kernels are plain Python functions of scalars and arrays; :func:`njit` compiles them
with numba's on-disk cache (a second process loads them instead of recompiling) or returns them
unchanged when numba is missing, in which case bayeswl uses its numpy paths and says so once.
"""

from __future__ import annotations

import warnings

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
