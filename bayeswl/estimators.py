"""Point and interval estimates from weighted posterior samples (pure numpy).

Estimators of CONVENTIONS: maximum likelihood (the kept sample of highest ln L), maximum
posterior (highest ln L + ln π), posterior mean, median, standard deviation, and central 68% and
95% credible intervals, all from the nested-sampling importance weights.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

ESTIMATORS = ("ml", "ml_polished", "map", "mean", "median")
#: the credible levels of every interval bayeswl reports (ci68, ci95, coverage, arviz tables)
CREDIBLE_LEVELS = (0.68, 0.95)


def central_quantiles(level: float) -> list[float]:
    """The quantiles [(1 − p)/2, (1 + p)/2] of the central interval of credibility p."""
    return [(1.0 - level) / 2.0, (1.0 + level) / 2.0]


def normalised_weights(logwt: np.ndarray) -> np.ndarray:
    """Importance weights from ln weights, summing to 1 (computed without overflow)."""
    w = np.exp(logwt - np.max(logwt))
    return w / w.sum()


def weighted_mean_std(x: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation of samples ``x`` ((n,) or (n, D)) under normalised weights
    ``w`` (n,), over the samples (the std of the weighted distribution, no bias correction)."""
    mean = w @ x
    return mean, np.sqrt(np.maximum(w @ (x - mean) ** 2, 0.0))


def weighted_quantile(x: np.ndarray, w: np.ndarray, q: np.ndarray | float) -> np.ndarray:
    """Quantiles ``q`` of samples ``x`` (n,) with weights ``w`` (interpolated weighted CDF)."""
    order = np.argsort(x)
    xs, ws = x[order], w[order]
    cdf = np.cumsum(ws) - 0.5 * ws
    cdf /= ws.sum()
    return np.interp(q, cdf, xs)


def unwrapped_about(x: np.ndarray, centre, period: float) -> np.ndarray:
    """``x`` moved by whole periods to within half a ``period`` of ``centre``."""
    return centre + np.mod(x - centre + 0.5 * period, period) - 0.5 * period


def circular_unwrap(
    x: np.ndarray, w: np.ndarray, lo: float, period: float
) -> tuple[float, np.ndarray]:
    """The weighted circular mean of ``x`` (a quantity of ``period``, e.g. an ellipse's angle of
    period 180°), in [lo, lo + period), and ``x`` moved by whole periods to within half a period
    of it (so that a posterior across the seam lo ≡ lo + period is one piece)."""
    phase = 2.0 * np.pi * (x - lo) / period
    centre = np.arctan2(w @ np.sin(phase), w @ np.cos(phase))
    mean = lo + period * np.mod(centre / (2.0 * np.pi), 1.0)
    return float(mean), unwrapped_about(x, mean, period)


def estimates(
    samples: np.ndarray,
    logwt: np.ndarray,
    logl: np.ndarray,
    log_prior: np.ndarray,
    periods: Mapping[int, tuple[float, float]] | None = None,
) -> dict[str, np.ndarray]:
    """All estimates per parameter: keys ml, map, mean, median, std (D,), ci68, ci95 (D, 2).

    ``periods``: column → (lo, period) of periodic parameters (``ModelSpace.periodic_ranges``).
    Their mean is the circular mean (in [lo, lo + period)); std, median and intervals are those
    of the samples unwrapped about it (:func:`circular_unwrap`), so an interval may reach half a
    period beyond the prior's range (an angle's [170°, 195°] is 170° … 15°); the median is
    wrapped back into the range.
    """
    w = normalised_weights(logwt)
    if periods:
        samples = samples.copy()
        centres = {}
        for j, (lo, period) in periods.items():
            centres[j], samples[:, j] = circular_unwrap(samples[:, j], w, lo, period)
    mean, std = weighted_mean_std(samples, w)
    d = samples.shape[1]
    med = np.array([weighted_quantile(samples[:, j], w, 0.5) for j in range(d)])
    ci68 = np.array(
        [weighted_quantile(samples[:, j], w, central_quantiles(0.68)) for j in range(d)]
    ).reshape(d, 2)
    ci95 = np.array(
        [weighted_quantile(samples[:, j], w, central_quantiles(0.95)) for j in range(d)]
    ).reshape(d, 2)
    post = np.where(np.isfinite(log_prior), logl + log_prior, -np.inf)
    ml, mp = samples[int(np.argmax(logl))].copy(), samples[int(np.argmax(post))].copy()
    for j, (lo, period) in (periods or {}).items():
        mean[j] = centres[j]
        med[j], ml[j], mp[j] = (lo + np.mod(v - lo, period) for v in (med[j], ml[j], mp[j]))
    return {
        "ml": ml,
        "map": mp,
        "mean": mean,
        "median": med,
        "std": std,
        "ci68": ci68,
        "ci95": ci95,
    }


def equal_weight_indices(logwt: np.ndarray, seed: int, n: int | None = None) -> np.ndarray:
    """Indices of an equal-weight resample (systematic resampling, seeded), length n."""
    w = normalised_weights(logwt)
    return systematic_indices(w, len(w) if n is None else n, np.random.default_rng(seed))


def systematic_indices(w: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """n indices of a systematic resample of normalised weights ``w`` (one uniform draw)."""
    positions = (rng.random() + np.arange(n)) / n
    idx = np.searchsorted(np.cumsum(w), positions)
    return np.minimum(idx, len(w) - 1)
