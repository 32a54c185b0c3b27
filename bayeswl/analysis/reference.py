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

import numpy as np

from ..estimators import weighted_mean_std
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
