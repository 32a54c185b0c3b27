"""Source redshifts as surveys give them: per-galaxy photo-z PDFs and population n(z).

The lensing of a source at z scales with β(z) = D_ls/D_s (0 in front of the lens): κ = β κ_∞,
γ = β γ_∞. A galaxy whose redshift is known only as a PDF p(z | data) has the density

    p(e | θ) = ∫ p(e | θ, z) p(z | data) dz = E[p(e | θ, β)] over its distribution of β,

taken by Gauss quadrature in β (:func:`beta_nodes`, ``likelihood.z_nodes`` nodes per galaxy,
3 by default): the likelihood evaluates each galaxy at its K nodes and mixes them with their
weights (κ_∞, γ_∞ are computed once; the shape densities K times). The nodes' error against the
whole grid (``ShearLikelihood.redshift_marginal``) is measured by
``benchmarks/sbc_diagnostics.py photoz`` and stated in docs/survey.md. (The second-order
shortcut g ≈ ⟨β⟩γ_∞/(1 − ⟨β²⟩κ_∞/⟨β⟩) of Seitz & Schneider 1997 was measured first and
rejected: near the core of a 10¹⁴–10¹⁵ M☉ halo it was off by up to 10 in ln L.)

PDFs per galaxy (:func:`galaxy_pdfs`): a catalogue's own ``z_pdf`` (rows on the grid
``meta["z_pdf_grid"]``), or p(z | z_phot) ∝ n(z) N(z_phot; z, s(z)) with s the catalogue's
``z_err`` or ``photo_z_error`` (1 + z), and n(z) the model's population (:class:`NzSpec`; flat
if none). A population alone (no per-galaxy z) gives every galaxy the nodes of n(z).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy import special

from .cosmology import LensGeometry

if TYPE_CHECKING:
    from scipy import stats

#: p(z) ∝ z² exp[−(z/z*)^1.5] is a generalised gamma with a = 2, c = 1.5; its median is
#: 1.412 z* (CONVENTIONS: the paper's "1.1412" is a typo). Its CDF is P(a, (z/z*)^c), so the
#: median is P⁻¹(a, 1/2)^(1/c) (scipy.stats is imported only where a distribution is drawn
#: from: it is ~1/4 of a fit's start-up).
SMAIL_A, SMAIL_C = 2.0, 1.5
SMAIL_MEDIAN_OVER_ZSTAR = float(special.gammaincinv(SMAIL_A, 0.5) ** (1.0 / SMAIL_C))

#: the redshift grid of PDFs built here: 0 to Z_MAX in N_GRID steps (trapezoidal moments)
Z_MAX = 6.0
N_GRID = 1201


def smail_distribution(z_med: float) -> stats.rv_continuous:
    """The frozen scipy distribution of p(z) ∝ z² exp[−(z/z*)^1.5] with median ``z_med``."""
    from scipy import stats

    return stats.gengamma(SMAIL_A, SMAIL_C, scale=z_med / SMAIL_MEDIAN_OVER_ZSTAR)


def grid() -> np.ndarray:
    return np.linspace(0.0, Z_MAX, N_GRID)


def population_density(z: np.ndarray, kind: str, z_med: float) -> np.ndarray:
    """n(z) on ``z`` (unnormalised): ``smail`` p(z) ∝ z² exp[−(z/z*)^1.5] of median z_med
    (the simulator's, :func:`smail_distribution`), or ``flat``."""
    if kind == "flat":
        return np.ones_like(z)
    return smail_distribution(z_med).pdf(z)


def galaxy_pdfs(
    z_grid: np.ndarray,
    z_phot: np.ndarray,
    sigma: np.ndarray | None,
    relative_error: float,
    n_z: np.ndarray,
) -> np.ndarray:
    """p(z | z_phot) ∝ n(z) N(z_phot; z, s(z)) per galaxy, (N, M) on ``z_grid`` (rows sum to 1
    under the trapezoidal rule): s = ``sigma`` per galaxy where given, else
    ``relative_error`` (1 + z)."""
    zp = np.asarray(z_phot, dtype=float)[:, None]
    if sigma is not None:
        s = np.asarray(sigma, dtype=float)[:, None]
    else:
        s = relative_error * (1.0 + z_grid)[None, :]
    pdf = n_z[None, :] * np.exp(-0.5 * ((zp - z_grid[None, :]) / s) ** 2) / s
    return pdf / np.trapezoid(pdf, z_grid, axis=1)[:, None]


def beta_nodes(
    geometry: LensGeometry, z_grid: np.ndarray, pdf: np.ndarray, n_nodes: int
) -> tuple[np.ndarray, np.ndarray]:
    """Gauss quadrature in β for each galaxy: nodes (N, K) and weights (N, K, summing to 1)
    of the distribution of β(z) under each row of ``pdf`` (N, M) on ``z_grid``, exact for
    polynomials in β up to degree 2K − 1. ``n_nodes`` = 1 gives ⟨β⟩.

    The Jacobi matrix of the discretised measure (the grid, trapezoidal weights; an atom at
    β = 0 for the probability in front of the lens) by the Stieltjes procedure, its
    eigen-decomposition by Golub & Welsch (1969). A measure with fewer than K support points
    gets nodes of zero weight.
    """
    beta = geometry.beta(z_grid)[None, :]
    w = pdf * np.gradient(z_grid)[None, :]
    w = w / np.sum(w, axis=1, keepdims=True)
    n = pdf.shape[0]
    a = np.zeros((n, n_nodes))
    b = np.zeros((n, n_nodes))
    p_prev, p = np.zeros_like(w), np.ones_like(w)
    norm_prev = np.ones(n)
    tiny = 1e-300
    for k in range(n_nodes):
        norm = np.sum(w * p * p, axis=1)
        ok = norm > 1e-28 * norm_prev
        a[:, k] = np.where(ok, np.sum(w * beta * p * p, axis=1) / np.maximum(norm, tiny), 0.0)
        if k > 0:
            b[:, k] = np.where(ok, norm / np.maximum(norm_prev, tiny), 0.0)
        p_prev, p = p, (beta - a[:, k : k + 1]) * p - b[:, k : k + 1] * p_prev
        scale = np.sqrt(np.maximum(norm, tiny))[:, None]  # keep the polynomials O(1)
        p, p_prev = p / scale, p_prev / scale
        norm_prev = np.where(ok, norm / np.maximum(norm, tiny), 1.0)
    jac = np.zeros((n, n_nodes, n_nodes))
    idx = np.arange(n_nodes)
    jac[:, idx, idx] = a
    off = np.sqrt(b[:, 1:])
    jac[:, idx[:-1], idx[1:]] = off
    jac[:, idx[1:], idx[:-1]] = off
    nodes, vecs = np.linalg.eigh(jac)
    return np.clip(nodes, 0.0, None), vecs[:, 0, :] ** 2
