"""The selection of noisy ε shapes by |ε_obs| < 1, which the likelihood divides out.

An ε-type shape (a − b)/(a + b) e^{2iθ} has |ε| < 1 for every ellipse, so a catalogue holds no
observed shape on or outside the unit circle, while Gaussian measurement noise added to the
image-plane ε (the noise model of :mod:`bayeswl.epsilon_density` and of the simulator) puts
some there. The catalogue's shapes are then drawn from the noise-convolved density conditional
on |ε_obs| < 1:

    p(ε_obs | g, kept) = p(ε_obs | g) / S(|g|),   S(|g|) = ∫ p_s(ε_s) P_in(|L_g(ε_s)|) d²ε_s,

with p_s the intrinsic truncated Gaussian in ε, L_g the Möbius lensing map by the reduced shear
g and P_in(r) = P(|r + n| < 1) for n ~ N₂(0, σ_n²) (a non-central χ² of 2 degrees of freedom).
S depends on |g| only (the sources are isotropic) and falls from ~1 far from a critical curve
to ~0.5 on it (σ_int 0.26, σ_n 0.05: 0.9996 at |g| = 0.29, 0.963 at 0.86, 0.837 at 0.94, 0.49 at
1): without this factor the score of the lens strength of a galaxy at |g| = 0.94 has a mean
77 standard errors from zero (``bayeswl.analysis.information``). The factor is tabulated per
σ_n in t = |g|/(1 + |g|); per-galaxy σ_n between tabulated values
are interpolated linearly between rows; in t the table is a Catmull–Rom cubic, whose
curvature a posterior's width feels (linear interpolation has none).
"""

from __future__ import annotations

import functools

import numpy as np

from ._numba import njit
from .epsilon_density import lens_map

#: nodes of the table in t = |g| / (1 + |g|) ∈ [0, 1]
T_NODES = 2049
#: Gauss–Legendre nodes in |ε_s| and equally spaced angles of the source-plane rule
RADIAL, ANGULAR = 64, 64
#: distinct σ_n values tabulated exactly; more than this: ROWS rows evenly spaced in σ_n
DISTINCT, ROWS = 4, 12


def inside_probability(r: np.ndarray, sigma_n: float) -> np.ndarray:
    """P(|ε + n| < 1) for |ε| = r and n ~ N₂(0, σ_n² I) (1 inside the disk where σ_n = 0)."""
    r = np.asarray(r, dtype=float)
    if sigma_n <= 0:
        return (r < 1.0).astype(float)
    from scipy import stats  # not at import: only noisy ε catalogues build the table

    return stats.ncx2.cdf(1.0 / sigma_n**2, 2, r * r / sigma_n**2)


def selection_probability(gabs: np.ndarray, sigma_int: float, sigma_n: float) -> np.ndarray:
    """S(|g|) = P(|ε_obs| < 1 | g) for isotropic sources of σ_int per component in ε (truncated
    to the unit disk) and Gaussian noise σ_n per component in the image-plane ε; |g| of either
    side of the critical curve."""
    x, w = np.polynomial.legendre.leggauss(RADIAL)
    rho, w_rho = 0.5 * (x + 1.0), 0.5 * w
    phi = (np.arange(ANGULAR) + 0.5) * (2.0 * np.pi / ANGULAR)
    s1 = (rho[:, None] * np.cos(phi)[None, :]).ravel()
    s2 = (rho[:, None] * np.sin(phi)[None, :]).ravel()
    weight = np.repeat(w_rho * rho * np.exp(-0.5 * rho**2 / sigma_int**2), ANGULAR)
    weight /= weight.sum()
    # P_in on a fine grid of |ε_img| < 1 (the images of the disk stay in it)
    r_grid = np.linspace(0.0, 1.0, 4001)
    p_grid = inside_probability(r_grid, sigma_n)
    g = np.atleast_1d(np.asarray(gabs, dtype=float)).ravel()
    out = np.empty(g.size)
    with np.errstate(divide="ignore", invalid="ignore"):
        for i in range(0, g.size, 64):  # 64 values of |g| × the rule's nodes at a time
            gi = g[i : i + 64, None]
            y1, y2 = lens_map(s1[None, :], s2[None, :], gi, 0.0 * gi, 1.0)
            r = np.minimum(np.hypot(y1, y2), 1.0)
            out[i : i + 64] = np.interp(r, r_grid, p_grid) @ weight
    return out.reshape(np.shape(gabs))


@functools.lru_cache(maxsize=32)
def log_selection_row(sigma_int: float, sigma_n: float) -> np.ndarray:
    """ln S on the T_NODES nodes of t = |g|/(1 + |g|) (the last node, |g| = ∞, repeats the one
    before it). Cached: one table per (σ_int, σ_n) and process."""
    t = np.linspace(0.0, 1.0, T_NODES)
    gabs = t[:-1] / (1.0 - t[:-1])
    row = np.log(np.maximum(selection_probability(gabs, sigma_int, sigma_n), 1e-300))
    return np.append(row, row[-1])


@functools.lru_cache(maxsize=32)
def _rows(sigma_int: float, nodes: tuple[float, ...]) -> np.ndarray:
    return np.array([log_selection_row(sigma_int, s) for s in nodes])


def selection_rows(sigma_int: float, sigma_n: np.ndarray):
    """The table for a catalogue's per-galaxy σ_n (N,): (rows (R, T_NODES), each galaxy's lower
    row (N,), its weight on the row above (N,))."""
    sn = np.asarray(sigma_n, dtype=float)
    distinct = np.unique(sn)
    if distinct.size <= DISTINCT:
        nodes = distinct
        row = np.searchsorted(nodes, sn)
        frac = np.zeros(sn.shape)
    else:
        nodes = np.linspace(distinct[0], distinct[-1], ROWS)
        pos = (sn - nodes[0]) / (nodes[1] - nodes[0])
        row = np.minimum(np.floor(pos).astype(int), ROWS - 2)
        frac = pos - row
    table = _rows(float(sigma_int), tuple(float(v) for v in nodes))
    return np.vstack([table, table[-1:]]), row, frac  # a last row repeated: row + 1 exists


@njit(inline=True)
def _cubic(tab, r, i, f, last):
    """Catmull–Rom cubic through row r of the table at node i + f (C¹: the selection's
    curvature, which a posterior's width feels, is kept; linear interpolation loses it)."""
    p0 = tab[r, max(i - 1, 0)]
    p1 = tab[r, i]
    p2 = tab[r, i + 1]
    p3 = tab[r, min(i + 2, last + 1)]
    return p1 + 0.5 * f * (p2 - p0 + f * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3
                                          + f * (3.0 * (p1 - p2) + p3 - p0)))  # fmt: skip


@njit
def log_selection(gabs, table, row, frac):
    """ln S(|g|) of entries at |g| (K, N) with their rows and weights (N,) of
    :func:`selection_rows`: a cubic in t = |g|/(1 + |g|), linear between the two rows."""
    out = np.empty(gabs.shape)
    last = table.shape[1] - 2
    for k in range(gabs.shape[0]):
        for n in range(gabs.shape[1]):
            g = gabs[k, n]
            pos = (g / (1.0 + g) if g < 1e300 else 1.0) * (last + 1)
            i = min(int(pos), last) if pos >= 0.0 else 0
            f = pos - i
            r = row[n]
            lo = _cubic(table, r, i, f, last)
            hi = _cubic(table, r + 1, i, f, last)
            out[k, n] = lo * (1.0 - frac[n]) + hi * frac[n]
    return out
