"""The NFW radial functions f(X) and h(X) for compiled kernels: scalar exact forms and tables.

* :func:`f_h_scalar`: f and h for one X > 0, the closed forms of :mod:`bayeswl.profiles.nfw`
  with the same series (the coefficients live here, once, and the numpy functions use them).
* Interpolation tables of f and hb = 4h/X² in q = X², one cubic per cell, 64 cells per octave
  of q, built from the numpy reference functions; :func:`f_hb_many` reads the cell off the
  IEEE-754 exponent and mantissa bits of q (no logarithm per galaxy) and falls back to the
  exact forms outside 2^-40 < q < 2^24. Relative error < 1e-9 (tested), far below the 1e-6
  of |g| allowed.

Used by the NFW and pseudo-elliptical NFW kernels; nothing here knows a halo or a likelihood.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .._numba import HAVE_NUMBA, njit

#: |X − 1| below which f and F use their Taylor series about X = 1 (error < 1e-11)
SERIES_BAND = 1e-2
#: below this X, h(X) uses its small-X series (the two terms of F + ln(X/2) cancel)
SMALL_X = 1e-2
#: Taylor coefficients of F(X) and f(X) in t = X − 1
F_SERIES = (1.0, -2.0 / 3.0, 7.0 / 15.0, -12.0 / 35.0, 83.0 / 315.0, -146.0 / 693.0)
f_SERIES = (1.0 / 3.0, -2.0 / 5.0, 13.0 / 35.0, -20.0 / 63.0, 61.0 / 231.0)

#: table layout: octaves of q = X² from 2^E_MIN to 2^E_MAX, CELLS cells per octave
E_MIN, E_MAX, CELLS = -40, 24, 64
N_OCT = E_MAX - E_MIN
_FRAC_BITS = 52 - int(np.log2(CELLS))  # mantissa bits below the cell index


def horner(t, coeffs):
    """Σ coeffs[i] tᵢ, for a scalar or an array ``t`` (numba and numpy alike)."""
    out = t * 0.0
    for i in range(len(coeffs) - 1, -1, -1):
        out = out * t + coeffs[i]
    return out


def h_small_series(x):
    """h(X) for X ≪ 1: X²(L/2 − 1/4) + X⁴(3L/8 − 7/32) + X⁶(5L/16 − 37/192), L = ln(2/X)."""
    big_l = np.log(2.0 / x)
    x2 = x * x
    return x2 * (
        big_l / 2.0
        - 0.25
        + x2 * (3.0 * big_l / 8.0 - 7.0 / 32.0 + x2 * (5.0 * big_l / 16.0 - 37.0 / 192.0))
    )


_horner = njit(horner)
_h_small = njit(h_small_series)


@njit
def f_h_scalar(x):
    """f(X) and h(X) for one X > 0."""
    t = x - 1.0
    if abs(t) < SERIES_BAND:
        F = _horner(t, F_SERIES)
        f = _horner(t, f_SERIES)
    elif x < 1.0:
        F = math.acosh(1.0 / x) / math.sqrt(1.0 - x * x)
        f = (1.0 - F) / (x * x - 1.0)
    else:
        F = math.acos(1.0 / x) / math.sqrt(x * x - 1.0)
        f = (1.0 - F) / (x * x - 1.0)
    if x < SMALL_X:
        return f, _h_small(x)
    return f, F + math.log(0.5 * x)


if HAVE_NUMBA:

    @njit
    def _f_h_flat(x, f, h):  # pragma: no cover - compiled
        for i in range(x.size):
            f[i], h[i] = f_h_scalar(x[i])


def f_h_compiled(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """f(X) and h(X) for any array of X > 0 (numba)."""
    xa = np.ascontiguousarray(x, dtype=np.float64)
    f = np.empty_like(xa)
    h = np.empty_like(xa)
    _f_h_flat(xa.reshape(-1), f.reshape(-1), h.reshape(-1))
    return f, h


def nfw_F(x: np.ndarray) -> np.ndarray:
    """F(X) of the module docstring (dimensionless), analytic through X = 1."""
    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        inner = np.arccosh(1.0 / np.minimum(x, 1.0)) / np.sqrt(1.0 - np.minimum(x, 1.0) ** 2)
        outer = np.arccos(1.0 / np.maximum(x, 1.0)) / np.sqrt(np.maximum(x, 1.0) ** 2 - 1.0)
        out = np.where(x < 1.0, inner, outer)
    t = x - 1.0
    return np.where(np.abs(t) < SERIES_BAND, horner(t, F_SERIES), out)


def nfw_f(x: np.ndarray) -> np.ndarray:
    """f(X) = Σ(X) / (2 κ_s Σ_crit): the dimensionless NFW surface density."""
    x = np.asarray(x, dtype=float)
    t = x - 1.0
    near = np.abs(t) < SERIES_BAND
    with np.errstate(invalid="ignore", divide="ignore"):
        closed = (1.0 - nfw_F(x)) / (x * x - 1.0)
    return np.where(near, horner(t, f_SERIES), closed)


def nfw_h(x: np.ndarray) -> np.ndarray:
    """h(X) = F(X) + ln(X/2): the dimensionless projected mass, κ̄ = 4 κ_s h / X².

    For X < 1e-2 the two terms cancel (h ≈ X² ln(2/X)/2), so the series
    :func:`~bayeswl.profiles._nfw_radial.h_small_series` is used (relative error < 1e-12).
    """
    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        series = h_small_series(x)
    return np.where(x < SMALL_X, series, nfw_F(x) + np.log(x / 2.0))


def build_tables() -> np.ndarray:
    """Cubic coefficients, shape (2, N_OCT, CELLS, 4): [f, hb] × octave × cell × power of t."""
    tnodes = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0])
    vand_inv = np.linalg.inv(np.vander(tnodes, 4, increasing=True))
    e = np.arange(E_MIN, E_MAX)[:, None, None]
    cell = np.arange(CELLS)[None, :, None]
    m = 0.5 + (cell + tnodes[None, None, :]) / (2.0 * CELLS)
    q = np.ldexp(m, e)
    x = np.sqrt(q)
    out = np.empty((2, N_OCT, CELLS, 4))
    out[0] = nfw_f(x) @ vand_inv.T
    out[1] = (4.0 * nfw_h(x) / q) @ vand_inv.T
    return out


@functools.cache
def tables() -> np.ndarray:
    """The interpolation tables, built once per process (about 10 ms)."""
    return build_tables()


@njit
def lookup_buffers(n):
    """Scratch arrays of a kernel for :func:`f_hb_many` at n galaxies: q, its int64 view, f, hb."""
    q = np.empty(n)
    return q, q.view(np.int64), np.empty(n), np.empty(n)


@njit(inline=True)
def _octave(bits):
    """The table octave of q from its IEEE-754 bits (< 0 or >= N_OCT: outside the tables)."""
    return ((bits >> 52) & 0x7FF) - 1022 - E_MIN


@njit(fast=True)
def f_hb_many(q, qbits, tables, f, hb):  # pragma: no cover - compiled
    """f[i] and hb[i] = 4h/X² at q[i] = X² from the tables (exact forms outside their range).

    ``qbits`` is an int64 view of ``q``: exponent → octave, top mantissa bits → cell, the rest
    → position t in the cell. This is frexp without the call (3 ns instead of 8 per lookup).
    The table loop has no branch (the octave is clamped; it runs scalar all the same: LLVM
    cannot rule out that the stores to f and hb alias the table); it counts the values outside
    the tables' range, which a second pass, taken only then, recomputes from the exact forms.
    """
    outside = 0
    for i in range(q.size):
        b = qbits[i]
        octave = _octave(b)
        outside += (octave < 0) | (octave >= N_OCT)
        o = min(max(octave, 0), N_OCT - 1)
        j = (b >> _FRAC_BITS) & (CELLS - 1)
        t = (b & ((1 << _FRAC_BITS) - 1)) * (1.0 / (1 << _FRAC_BITS))
        f[i] = tables[0, o, j, 0] + t * (
            tables[0, o, j, 1] + t * (tables[0, o, j, 2] + t * tables[0, o, j, 3])
        )
        hb[i] = tables[1, o, j, 0] + t * (
            tables[1, o, j, 1] + t * (tables[1, o, j, 2] + t * tables[1, o, j, 3])
        )
    if outside == 0:
        return
    for i in range(q.size):
        o = _octave(qbits[i])
        if o < 0 or o >= N_OCT:
            fi, h = f_h_scalar(math.sqrt(q[i]))
            f[i] = fi
            hb[i] = 4.0 * h / q[i]


@njit
def f_hb_table(q, tables):
    """f and hb at one q from :func:`f_hb_many` (tests, tools)."""
    qa = np.array([q])
    f = np.empty(1)
    hb = np.empty(1)
    f_hb_many(qa, qa.view(np.int64), tables, f, hb)
    return f[0], hb[0]
