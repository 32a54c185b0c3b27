"""Calibration: coverage of credible intervals and simulation-based calibration (SBC).

For a fit whose truth θ* is known, the posterior CDF at the truth (the probability integral
transform, PIT, u = P(θ < θ* | data), from the importance-weighted samples) is uniform on [0, 1]
over realisations whose truths are drawn from the prior the fit uses (Talts et al. 2018): that is
SBC. Its rank histogram is flat, and the central p interval covers the truth (u within
[(1 − p)/2, (1 + p)/2]) in a fraction p of realisations, within binomial errors.

With a fixed truth and priors centred on it (the paper's studies) coverage is only a check of
the likelihood-dominated parameters: prior-dominated ones over-cover there (CONVENTIONS).
"""

from __future__ import annotations

import math

import numpy as np
from astropy.stats import binom_conf_interval
from scipy import stats

from ..estimators import CREDIBLE_LEVELS, central_quantiles

#: the central credible levels whose coverage SBC reports: 50% and the report's two
LEVELS = (0.50, *CREDIBLE_LEVELS)
#: bins of the rank histograms
RANK_BINS = 10


def coverage(flags) -> dict:
    """Fraction of True in ``flags`` with its 1σ (68.27%) Wilson binomial interval; ``error``
    is half its width (0/n and n/n get a non-zero error)."""
    flags = [bool(f) for f in flags]
    n = len(flags)
    if n == 0:
        return {"fraction": math.nan, "error": math.nan, "lower": math.nan, "upper": math.nan,
                "n": 0}  # fmt: skip
    k = sum(flags)
    lo, hi = binom_conf_interval(k, n, confidence_level=0.682689, interval="wilson")
    return {"fraction": k / n, "error": float(hi - lo) / 2, "lower": float(lo),
            "upper": float(hi), "n": n}  # fmt: skip


def pit(samples: np.ndarray, weights: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Posterior CDF at the truth per parameter, (D,): Σ w [θ < θ*] + ½ Σ w [θ = θ*]."""
    below = samples < truth[None, :]
    tie = samples == truth[None, :]
    return weights @ below + 0.5 * (weights @ tie)


def sbc_summary(pits: np.ndarray) -> dict:
    """Rank histogram, coverage at :data:`LEVELS` and uniformity tests of PIT values (n,)."""
    u = np.asarray(pits, dtype=float)
    u = u[np.isfinite(u)]
    n = u.size
    if n == 0:
        return {"n": 0}
    counts = np.histogram(u, bins=RANK_BINS, range=(0.0, 1.0))[0]
    out = {
        "n": n,
        "rank_counts": counts.tolist(),
        "chi2_uniform_p": float(stats.chisquare(counts).pvalue) if n >= 5 * RANK_BINS else None,
        "ks_uniform_p": float(stats.kstest(u, "uniform").pvalue),
        "mean_pit": float(u.mean()),
    }
    for p in LEVELS:
        lo, hi = central_quantiles(p)
        cov = coverage((u >= lo) & (u <= hi))
        cov["nominal"] = p
        cov["pull"] = (cov["fraction"] - p) / math.sqrt(p * (1 - p) / n)
        out[f"coverage_{round(100 * p)}"] = cov
    return out
