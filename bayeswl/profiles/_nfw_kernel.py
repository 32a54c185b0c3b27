"""Compiled NFW radial functions f(X) and h(X) in one pass (numba), with a numpy fallback.

The closed forms and series are those of :mod:`bayeswl.profiles.nfw`; each element takes only the
branch it needs (one arccosh or arccos, one sqrt, one log) instead of numpy's evaluate-both-and-
select. If numba cannot be imported, :data:`HAVE_NUMBA` is False and callers use numpy.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

try:
    import numba
except Exception:  # pragma: no cover - exercised by the fallback test via monkeypatching
    numba = None
    warnings.warn(
        "numba unavailable: bayeswl falls back to the (slower) numpy NFW path",
        RuntimeWarning,
        stacklevel=2,
    )

HAVE_NUMBA = numba is not None

_BAND = 1e-2
_F = (1.0, -2.0 / 3.0, 7.0 / 15.0, -12.0 / 35.0, 83.0 / 315.0, -146.0 / 693.0)
_f = (1.0 / 3.0, -2.0 / 5.0, 13.0 / 35.0, -20.0 / 63.0, 61.0 / 231.0)


def _f_h_scalar(x):  # pragma: no cover - compiled
    t = x - 1.0
    if abs(t) < _BAND:
        F = _F[0] + t * (_F[1] + t * (_F[2] + t * (_F[3] + t * (_F[4] + t * _F[5]))))
        f = _f[0] + t * (_f[1] + t * (_f[2] + t * (_f[3] + t * _f[4])))
    elif x < 1.0:
        s = math.sqrt(1.0 - x * x)
        F = math.acosh(1.0 / x) / s
        f = (1.0 - F) / (x * x - 1.0)
    else:
        s = math.sqrt(x * x - 1.0)
        F = math.acos(1.0 / x) / s
        f = (1.0 - F) / (x * x - 1.0)
    return f, F + math.log(0.5 * x)


if HAVE_NUMBA:
    _scalar = numba.njit(cache=True, fastmath=False)(_f_h_scalar)

    @numba.njit(cache=True)
    def _f_h_flat(x, f, h):  # pragma: no cover - compiled
        for i in range(x.size):
            f[i], h[i] = _scalar(x[i])


def nfw_f_h_compiled(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """f(X) and h(X) for any array of X > 0 (numba)."""
    xa = np.ascontiguousarray(x, dtype=np.float64)
    f = np.empty_like(xa)
    h = np.empty_like(xa)
    _f_h_flat(xa.reshape(-1), f.reshape(-1), h.reshape(-1))
    return f, h
