"""Lensing of any circular profile from its dimensionless surface density alone.

A circular lens of projected density Σ(R) = Σ_s s(X), X = R/r_s, has

* κ(X) = κ_s s(X),
* κ̄(<X) = κ_s s̄(X),  s̄(X) = (2/X²) ∫₀^X s(X′) X′ dX′,
* γ_t = κ̄ − κ,

with κ_s = Σ_s/Σ_crit. :class:`RadialTable` tabulates ln s and ln s̄ on a uniform grid in ln X
and interpolates them with cubic splines (relative error ~1e-10 at the default 4001 nodes over
10 decades, tested), so a new profile only supplies a vectorised s(X): the Einasto profile is
the worked example (:mod:`bayeswl.profiles.einasto`, docs/profiles.md). The integral below the
first node assumes s ∝ X^(−a) there, a from the first two nodes (a core, a = 0, or a cusp,
0 < a < 2); beyond the last node the mass is taken as converged (s̄ ∝ X⁻², s = 0).

Compiled kernels read the same splines from one float64 array (:meth:`RadialTable.packed`,
:func:`pack_spline`) through :func:`table_values` and :func:`spline_value`, so a tabulated
profile gets a kernel without a table format of its own (Einasto's, again).

Nothing here knows a halo, a cosmology or a likelihood.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .._numba import njit


class RadialTable:
    """s(X) and s̄(X) of a circular profile, tabulated once from ``surface_density``
    (a vectorised s(X) for X > 0) on ``nodes`` points log-spaced from ``x_min`` to ``x_max``."""

    def __init__(
        self,
        surface_density: Callable[[np.ndarray], np.ndarray],
        *,
        x_min: float = 1e-6,
        x_max: float = 1e4,
        nodes: int = 4001,
    ) -> None:
        from scipy.interpolate import CubicSpline  # only where a tabulated profile is used

        lx = np.linspace(np.log(x_min), np.log(x_max), nodes)
        x = np.exp(lx)
        s = np.asarray(surface_density(x), dtype=float)
        if s.shape != x.shape or not np.all(np.isfinite(s) & (s > 0)):
            raise ValueError("surface_density must be finite and positive at every node")
        slope = -(np.log(s[1]) - np.log(s[0])) / (lx[1] - lx[0])
        if not slope < 2.0:
            raise ValueError(f"surface density too steep at X = {x_min:g} (s ∝ X^-{slope:.2f})")
        # ∫₀^X s X′ dX′ = (inner part) + ∫ s X′² d ln X′, the latter exact for its cubic spline
        integrand = CubicSpline(lx, s * x * x)
        enclosed = s[0] * x_min**2 / (2.0 - slope) + integrand.antiderivative()(lx)
        mean = 2.0 * enclosed / (x * x)
        self.x_min, self.x_max = float(x_min), float(x_max)
        self._ln_s = CubicSpline(lx, np.log(s))
        self._ln_mean = CubicSpline(lx, np.log(mean))
        #: ∫₀^x_max s X dX: the projected mass in units of Σ_s r_s² / (2π)
        self.enclosed_max = float(enclosed[-1])

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """s(X) and s̄(X) at ``x`` (any shape, X > 0)."""
        x = np.asarray(x, dtype=float)
        lx = np.log(np.clip(x, self.x_min, self.x_max))
        s = np.exp(self._ln_s(lx))
        mean = np.exp(self._ln_mean(lx))
        beyond = x > self.x_max
        if np.any(beyond):
            s = np.where(beyond, 0.0, s)
            mean = np.where(beyond, 2.0 * self.enclosed_max / np.maximum(x, self.x_max) ** 2, mean)
        return s, mean

    def packed(self) -> np.ndarray:
        """The table as one float64 array for :func:`table_values`: x_min, x_max, the enclosed
        mass at x_max, the length of the packed ln s spline, then both packed splines."""
        ln_s = pack_spline(self._ln_s)  # the same breakpoints as ln s̄: one search for both
        head = [self.x_min, self.x_max, self.enclosed_max, float(ln_s.size)]
        return np.concatenate([head, ln_s, pack_spline(self._ln_mean)])


def pack_spline(spline) -> np.ndarray:
    """A scipy cubic spline (``CubicSpline``, a ``PPoly`` of order 4) as one float64 array:
    its number of breakpoints n, the n breakpoints, then the four coefficients of each of its
    n − 1 pieces together (highest power first); what :func:`spline_value` reads."""
    x, c = np.asarray(spline.x, dtype=float), np.asarray(spline.c, dtype=float)
    if c.shape != (4, x.size - 1):
        raise ValueError(f"expected a cubic spline, got coefficients of shape {c.shape}")
    return np.concatenate([[float(x.size)], x, c.T.ravel()])


@njit(inline=True)
def spline_piece(packed, start, t):
    """The piece i of the spline packed at ``packed[start:]`` (:func:`pack_spline`) that holds
    ``t`` (the end pieces beyond the breakpoints), and t's offset from its breakpoint.
    Breakpoints nearly uniform: i is found by division, then moved by a step for rounding."""
    n = int(packed[start])
    x0 = packed[start + 1]
    i = int((t - x0) / (packed[start + n] - x0) * (n - 1)) if t > x0 else 0
    i = min(i, n - 2)
    while i > 0 and t < packed[start + 1 + i]:
        i -= 1
    while i < n - 2 and t >= packed[start + 2 + i]:
        i += 1
    return i, t - packed[start + 1 + i]


@njit(inline=True)
def piece_value(packed, start, i, d):
    """Piece ``i`` of the spline packed at ``packed[start:]`` at offset ``d``."""
    c = start + 1 + int(packed[start]) + 4 * i
    return ((packed[c] * d + packed[c + 1]) * d + packed[c + 2]) * d + packed[c + 3]


@njit(inline=True)
def spline_value(packed, start, t):
    """The spline packed at ``packed[start:]`` (:func:`pack_spline`) at ``t``, its end pieces
    extrapolated as scipy's are."""
    i, d = spline_piece(packed, start, t)
    return piece_value(packed, start, i, d)


@njit(inline=True)
def table_values(packed, start, x):
    """s(X) and s̄(X) of the table packed at ``packed[start:]`` (:meth:`RadialTable.packed`)
    at one X > 0, as :meth:`RadialTable.__call__` gives them."""
    x_min, x_max = packed[start], packed[start + 1]
    if x > x_max:
        return 0.0, 2.0 * packed[start + 2] / (x * x)
    first = start + 4
    second = first + int(packed[start + 3])
    i, d = spline_piece(packed, first, math.log(min(max(x, x_min), x_max)))  # both splines'
    return math.exp(piece_value(packed, first, i, d)), math.exp(piece_value(packed, second, i, d))
