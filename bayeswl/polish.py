"""The maximum-likelihood point: the best samples of a run polished by a local optimiser.

The paper's ML estimate is the peak of the likelihood surface; the best of a few thousand
nested-sampling points only lies near it (its scatter over realisations adds sampling noise to
the estimator's). :func:`polish_maximum` starts Nelder–Mead from the ``n_start`` best distinct
samples in the unit cube (so the search stays inside the prior's support, statements give
−∞ there as everywhere) and returns the best point found. Deterministic: no random numbers.
Knows likelihoods and transforms as callables only, nothing of samplers or files.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

#: a stand-in for −ln L = +∞ that Nelder–Mead can compare
_WORST = 1e300


@dataclass(frozen=True)
class Polished:
    theta: np.ndarray  # (D,) physical parameters
    logl: float
    logl_start: float  # the best sample's ln L
    nfev: int


def polish_maximum(
    loglike: Callable[[np.ndarray], np.ndarray],
    transform: Callable[[np.ndarray], np.ndarray],
    samples_u: np.ndarray,
    logl: np.ndarray,
    *,
    n_start: int = 3,
    maxfev: int = 3000,
) -> Polished:
    """Maximise ``loglike(transform(u))`` over u ∈ [0, 1]^D from the best samples.

    ``loglike`` and ``transform`` are batched: (K, D) → (K,) and (K, D) → (K, D).
    """
    order = np.argsort(-logl, kind="stable")
    starts = []
    for i in order:
        if not any(np.array_equal(samples_u[i], s) for s in starts):
            starts.append(samples_u[i])
        if len(starts) == n_start:
            break
    d = samples_u.shape[1]
    nfev = 0

    def objective(u):
        v = loglike(transform(np.clip(u, 0.0, 1.0)[None, :]))[0]
        return -v if np.isfinite(v) else _WORST

    best_u, best = starts[0], -float(logl[order[0]])
    for u0 in starts:
        r = minimize(
            objective,
            u0,
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * d,
            options={"maxfev": maxfev, "xatol": 1e-7, "fatol": 1e-6},
        )
        nfev += int(r.nfev)
        if r.fun < best:
            best_u, best = np.clip(r.x, 0.0, 1.0), float(r.fun)
    theta = transform(best_u[None, :])[0]
    return Polished(theta=theta, logl=-best, logl_start=float(logl[order[0]]), nfev=nfev)
