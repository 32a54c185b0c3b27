"""The maximum-likelihood point: the best samples of a run polished by a local optimiser.

The paper's ML estimate is the peak of the likelihood surface; the best of a few thousand
nested-sampling points only lies near it (its scatter over realisations adds sampling noise to
the estimator's). :func:`polish_maximum` starts Nelder–Mead from the ``n_start`` best distinct
samples in the unit cube (so the search stays inside the prior's support, statements give
−∞ there as everywhere) and returns the best point found. The search runs in coordinates
whitened by the posterior covariance of the samples (unit-cube offsets in units of the
posterior's own spread), with a first simplex of one posterior σ along each whitened axis:
the default simplex (5% of each coordinate) is 10-100x wider than a weak-lensing posterior in
the cube, and its tolerances then stand for no fixed share of σ. Measured on the baseline
model (8 realisations): the same maxima (ln L within 1e-5, or higher) with about half the
likelihood calls. Deterministic: no random numbers. Knows likelihoods and transforms as
callables only, nothing of samplers or files.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from .estimators import unwrapped_about

#: a stand-in for −ln L = +∞ that Nelder–Mead can compare
_WORST = 1e300


@dataclass(frozen=True)
class Polished:
    theta: np.ndarray  # (D,) physical parameters
    logl: float
    logl_start: float  # the best sample's ln L
    nfev: int
    converged: bool  # every start met the tolerances within its budget


def polish_maximum(
    loglike: Callable[[np.ndarray], np.ndarray],
    transform: Callable[[np.ndarray], np.ndarray],
    samples_u: np.ndarray,
    logl: np.ndarray,
    weights: np.ndarray,
    *,
    n_start: int = 3,
    maxfev: int | None = None,
    xatol: float = 1e-3,
    fatol: float = 1e-6,
    periodic: Sequence[int] = (),
) -> Polished:
    """Maximise ``loglike(transform(u))`` over u ∈ [0, 1]^D from the best samples.

    ``loglike`` and ``transform`` are batched: (K, D) → (K,) and (K, D) → (K, D); ``weights``
    are the samples' normalised posterior weights (for the whitening). Convergence: the simplex
    within ``xatol`` posterior σ and its ln L values within ``fatol``; ``maxfev`` calls per start
    at most (default 1000 D: Nelder–Mead's calls grow ~D², and a fixed 3,000 stopped 12-parameter
    fits 0.01-0.5 short of their maximum in ln L, positions up to 2.4σ off; 1000 D reached the
    maximum that 30,000 calls per start find, to the last digit, in the three Fig. 6 fits tried).
    ``periodic``: unit-cube coordinates that wrap (u = 0 and 1 the same point, as the sampler
    treats them): the search steps over the seam, and the whitening measures their spread about
    the best sample, so a posterior on the seam does not look a whole period wide.
    """
    starts = _best_distinct(samples_u, logl, n_start)
    d = samples_u.shape[1]
    maxfev = 1000 * d if maxfev is None else maxfev
    wrap = np.asarray(periodic, dtype=int)
    scale = _whitening(_unwrapped_about(samples_u, starts[0], wrap), weights)
    nfev = 0
    converged = True

    def point(z, u0):
        u = u0 + scale @ z
        if wrap.size:
            u[wrap] = np.mod(u[wrap], 1.0)
        return u

    def objective(z, u0):
        u = point(z, u0)
        if not (u.min() >= 0.0 and u.max() <= 1.0):  # outside the cube (or NaN)
            return _WORST
        v = loglike(transform(u[None, :]))[0]
        return -v if np.isfinite(v) else _WORST

    simplex = np.vstack([np.zeros(d), np.eye(d)])
    best_u, best = starts[0], -float(np.nanmax(logl))
    for u0 in starts:
        r = minimize(
            objective,
            np.zeros(d),
            args=(u0,),
            method="Nelder-Mead",
            options={"maxfev": maxfev, "xatol": xatol, "fatol": fatol,
                     "initial_simplex": simplex, "adaptive": True},
        )  # fmt: skip
        nfev += int(r.nfev)
        converged &= bool(r.success)
        if r.fun < best:
            best_u, best = point(r.x, u0), float(r.fun)
    theta = transform(best_u[None, :])[0]
    return Polished(
        theta=theta,
        logl=-best,
        logl_start=float(np.nanmax(logl)),
        nfev=nfev,
        converged=converged,
    )


def _best_distinct(samples_u: np.ndarray, logl: np.ndarray, n: int) -> list[np.ndarray]:
    """The ``n`` samples of highest ln L with distinct coordinates, best first."""
    starts: list[np.ndarray] = []
    for i in np.argsort(-logl, kind="stable"):
        if not any(np.array_equal(samples_u[i], s) for s in starts):
            starts.append(samples_u[i])
        if len(starts) == n:
            break
    return starts


def _unwrapped_about(samples_u: np.ndarray, centre: np.ndarray, wrap: np.ndarray) -> np.ndarray:
    """The samples with their periodic coordinates ``wrap`` moved by whole periods to within ½
    of ``centre``'s (the others as they are)."""
    if not wrap.size:
        return samples_u
    out = samples_u.copy()
    out[:, wrap] = unwrapped_about(samples_u[:, wrap], centre[wrap], 1.0)
    return out


def _whitening(samples_u: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """A (D, D) factor L of the samples' weighted covariance, C = L Lᵀ (its diagonal's square
    root where C is singular), so that u = u₀ + L z measures z in posterior σ."""
    cov = np.atleast_2d(np.cov(samples_u, rowvar=False, aweights=weights, bias=True))  # D = 1: 0-d
    try:
        return np.linalg.cholesky(cov + 1e-15 * np.eye(len(cov)))
    except np.linalg.LinAlgError:
        return np.diag(np.sqrt(np.maximum(np.diag(cov), 1e-15)))
