"""A posterior against a reference posterior of the same catalogue and model.

The reference is a run whose correctness does not rest on a chain's mixing (dynesty's
``sample: unif`` with a large live set, :class:`bayeswl.sampling.BatchedUniformBound`); any
other run of the same problem is compared with it per parameter:

* ``sigma_ratio``: σ(run) / σ(reference), weighted standard deviations;
* ``ks``: the Kolmogorov–Smirnov distance between the two weighted marginals (0 = equal; the
  distance two independent samples of the same distribution reach by chance is ~1.36/√n_eff);
* ``modes``: the number of modes of each weighted marginal (:func:`count_modes`), the run's and
  the reference's.

Samples are (n, D) arrays in physical units, weights normalised (they sum to 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..estimators import systematic_indices, weighted_mean_std
from .modes import count_modes


def weighted_ks(a: np.ndarray, wa: np.ndarray, b: np.ndarray, wb: np.ndarray) -> float:
    """Largest difference of the weighted empirical CDFs of two 1-D samples."""
    grid = np.concatenate([a, b])
    order = np.argsort(grid, kind="stable")
    grid = grid[order]
    ca = np.cumsum(np.concatenate([wa, np.zeros(b.size)])[order])
    cb = np.cumsum(np.concatenate([np.zeros(a.size), wb])[order])
    last = np.r_[grid[1:] != grid[:-1], True]  # compare where every tie has been added
    return float(np.max(np.abs(ca[last] - cb[last])))


def effective_size(w: np.ndarray) -> float:
    """Kish's effective sample size of normalised weights, 1 / Σw²."""
    return float(1.0 / np.sum(np.square(w)))


def compare_to_reference(
    names: list[str],
    samples: np.ndarray,
    weights: np.ndarray,
    ref_samples: np.ndarray,
    ref_weights: np.ndarray,
) -> dict[str, dict[str, float]]:
    """Per parameter: sigma_ratio, ks, ks_chance (1.36/√n_eff of the two samples), modes
    and ref_modes (:func:`count_modes`), mean_shift (difference of means in reference σ)."""
    mean, sd = weighted_mean_std(samples, weights)
    rmean, rsd = weighted_mean_std(ref_samples, ref_weights)
    n1, n2 = effective_size(weights), effective_size(ref_weights)
    chance = 1.36 * np.sqrt((n1 + n2) / (n1 * n2))
    out = {}
    for j, name in enumerate(names):
        out[name] = {
            "sigma_ratio": float(sd[j] / rsd[j]) if rsd[j] > 0 else float("nan"),
            "mean_shift": float((mean[j] - rmean[j]) / rsd[j]) if rsd[j] > 0 else float("nan"),
            "ks": weighted_ks(samples[:, j], weights, ref_samples[:, j], ref_weights),
            "ks_chance": float(chance),
            "modes": count_modes(samples[:, j], weights)[0],
            "ref_modes": count_modes(ref_samples[:, j], ref_weights)[0],
        }
    return out


@dataclass
class ImportanceReference:
    """An importance-sampled posterior on the unit cube (see :func:`importance_reference`).

    ``u`` (n, D) are the draws, ``log_weights`` their Pareto-smoothed, normalised ln weights
    (−∞ where the target is zero), ``khat`` the Pareto shape of the raw weights' tail (the
    estimate is reliable below 0.7, Vehtari et al. 2024), ``ess`` Kish's effective sample size
    and ``log_z`` ln ∫ L du over the cube (the prior is uniform there)."""

    u: np.ndarray
    log_weights: np.ndarray
    khat: float
    ess: float
    log_z: float

    @property
    def weights(self) -> np.ndarray:
        return np.exp(self.log_weights)


def importance_reference(
    log_target,
    u: np.ndarray,
    weights: np.ndarray,
    rng: np.random.Generator,
    *,
    n_draws: int = 20_000,
    n_centres: int = 2_000,
    dof: float = 3.0,
    widen: float = 1.5,
    defensive: float = 0.1,
) -> ImportanceReference:
    """Importance sampling of ``log_target`` (ln of an unnormalised density on the unit cube,
    (K, D) → (K,), −∞ where it vanishes) from a proposal built out of another posterior of the
    same problem (``u``, ``weights``: e.g. a nested-sampling run's unit-cube samples).

    The proposal is a defensive mixture: with probability ``defensive`` uniform on the cube, else
    a kernel density of ``n_centres`` points resampled from the given posterior, with Student-t
    kernels (``dof``) whose scale matrix is ``widen`` × Scott's factor (for Kish's effective
    size of ``weights``) times the posterior's covariance. Its tails are heavier and its kernels
    wider than the posterior it was built from, so where that posterior is too narrow or has
    lost the tail of a curved ridge, the weights restore them; the estimate is exact as
    n_draws → ∞ wherever the proposal covers the target (the uniform part covers the whole
    cube). Modes that neither the given posterior nor the uniform draws reach stay missing,
    and ``khat`` above 0.7 says that the draws do not pin the estimate. Weights are smoothed by
    PSIS (arviz-stats)."""
    from arviz_stats.base.array import array_stats
    from scipy.special import gammaln, logsumexp

    u = np.asarray(u, float)
    w = np.asarray(weights, float) / np.sum(weights)
    n, d = u.shape
    centres = u[systematic_indices(w, n_centres, rng)]
    mean = w @ u
    cov = (u - mean).T @ ((u - mean) * w[:, None])
    h2 = widen**2 * effective_size(w) ** (-2.0 / (d + 4))
    chol = np.linalg.cholesky(h2 * cov + 1e-12 * np.eye(d))
    # draws: the uniform share, then t-kernels about resampled centres
    n_uni = rng.binomial(n_draws, defensive)
    z = rng.standard_normal((n_draws - n_uni, d)) @ chol.T
    g = rng.chisquare(dof, n_draws - n_uni) / dof
    pick = rng.integers(0, n_centres, n_draws - n_uni)
    draws = np.vstack([rng.random((n_uni, d)), centres[pick] + z / np.sqrt(g)[:, None]])
    inv = np.linalg.inv(chol)
    log_norm = (gammaln((dof + d) / 2) - gammaln(dof / 2) - 0.5 * d * np.log(dof * np.pi)
                - np.sum(np.log(np.diag(chol))))  # fmt: skip
    log_q = np.empty(n_draws)
    for s in range(0, n_draws, 256):
        delta = (draws[s : s + 256, None, :] - centres[None, :, :]) @ inv.T
        m2 = np.einsum("kcd,kcd->kc", delta, delta)
        kern = log_norm - 0.5 * (dof + d) * np.log1p(m2 / dof)
        log_q[s : s + 256] = np.logaddexp(
            np.log1p(-defensive) + logsumexp(kern, axis=1) - np.log(n_centres), np.log(defensive)
        )
    inside = np.all((draws > 0) & (draws < 1), axis=1)
    log_t = np.full(n_draws, -np.inf)
    if inside.any():
        log_t[inside] = log_target(draws[inside])
    raw = log_t - log_q
    ok = np.isfinite(raw)
    lw = np.full(n_draws, -np.inf)
    # psislw smooths the weights 1/exp(ary) (it is written for leave-one-out): pass −ln w
    smoothed, khat = array_stats.psislw(-raw[ok])
    lw[ok] = smoothed - logsumexp(smoothed)
    log_z = float(logsumexp(raw[ok]) - np.log(n_draws)) if ok.any() else -np.inf
    return ImportanceReference(draws, lw, float(khat), effective_size(np.exp(lw[ok])), log_z)
