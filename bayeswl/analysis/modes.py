"""How many modes a weighted posterior marginal has, and their weights.

A nested sampler that keeps one of several modes gives a posterior too narrow by the distance
between them; the summary, the report and the reference comparison count the modes of every
marginal so that a user sees them (and a comparison sees a mode lost).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import find_peaks
from scipy.stats import gaussian_kde

from ..estimators import weighted_quantile

#: a mode is a peak of the smoothed marginal holding at least this share of the weight
MODE_MIN_WEIGHT = 0.03
#: ... and whose density falls by at least this fraction of its height before the next peak
#: (its prominence), so the KDE's noise on a broad mode is not a mode
MODE_MIN_DIP = 0.3
#: KDE bandwidth as a fraction of Scott's rule: small enough to split modes 2σ apart
MODE_BANDWIDTH = 0.5
#: at most this many points enter the KDE (a weighted subsample of larger posteriors)
MODE_POINTS = 20_000
GRID = 512


def _basins(dens: np.ndarray, peaks: np.ndarray) -> list[float]:
    """Weight between the density minima that separate consecutive peaks."""
    cuts = [0] + [p + int(np.argmin(dens[p:q])) for p, q in zip(peaks[:-1], peaks[1:], strict=True)]
    cuts.append(dens.size)
    return [float(dens[a:b].sum()) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]


def count_modes(x: np.ndarray, w: np.ndarray, *, seed: int = 0) -> tuple[int, list[float]]:
    """Modes of a weighted 1-D marginal: (how many, their weights, largest first, summing to 1).

    The marginal is smoothed by a weighted Gaussian KDE at :data:`MODE_BANDWIDTH` × Scott's
    bandwidth for the weights' effective sample size, on a grid; a mode is a peak whose
    prominence is at least :data:`MODE_MIN_DIP` of its height and whose basin (down to the
    minima on either side) holds at least :data:`MODE_MIN_WEIGHT`; smaller basins join their
    neighbours.
    """
    keep = w > 0
    x, w = x[keep], w[keep] / w[keep].sum()
    if np.ptp(x) == 0:
        return 1, [1.0]
    n_eff = 1.0 / np.sum(w**2)
    if x.size > MODE_POINTS:  # a weighted subsample (the KDE's cost grows as n × grid)
        pick = np.random.default_rng(seed).choice(x.size, size=MODE_POINTS, p=w)
        x, w = x[pick], np.full(MODE_POINTS, 1.0 / MODE_POINTS)
    # Scott's factor for the effective sample size, not for the number of (weighted) points:
    # a nested-sampling run's few heavy points would otherwise each make a peak
    kde = gaussian_kde(x, bw_method=MODE_BANDWIDTH * min(n_eff, x.size) ** -0.2, weights=w)
    # the grid spans the posterior's mass, not its samples' range: a nested-sampling run keeps
    # dead points far out in the prior at negligible weight, and a grid stretched over them is
    # coarser than the bandwidth (aliasing makes peaks)
    bw = float(np.sqrt(kde.covariance[0, 0]))
    lo, hi = weighted_quantile(x, w, np.array([1e-4, 1.0 - 1e-4]))
    dens = kde(np.linspace(lo - 3 * bw, hi + 3 * bw, GRID))
    dens /= dens.sum()
    padded = np.r_[0.0, dens, 0.0]
    peaks, props = find_peaks(padded, prominence=0.0)
    peaks = peaks[props["prominences"] >= MODE_MIN_DIP * padded[peaks]] - 1
    if peaks.size <= 1:
        return 1, [1.0]
    while peaks.size > 1:
        weights = _basins(dens, peaks)
        i = int(np.argmin(weights))
        if weights[i] >= MODE_MIN_WEIGHT:
            break
        peaks = np.delete(peaks, i)
    if peaks.size <= 1:
        return 1, [1.0]
    return int(peaks.size), sorted(weights, reverse=True)


def posterior_modes(names: list[str], samples: np.ndarray, weights: np.ndarray) -> dict:
    """{name: {"n": modes, "weights": [largest first]}} for each parameter's marginal."""
    out = {}
    for j, name in enumerate(names):
        n, w = count_modes(samples[:, j], weights)
        out[name] = {"n": n, "weights": w}
    return out
