"""The acceptance of a calibration run (bayeswl.analysis.calibration.sbc_verdict and
variance_ratio) on synthetic posteriors whose calibration is known by construction: Gaussian
posteriors N(μ, s²) with μ = θ + s z, exactly calibrated when the reported width is s."""

import numpy as np
from scipy import stats

from bayeswl.analysis.calibration import sbc_verdict, variance_ratio


def _synthetic(n_fits, n_params, width_factor, seed):
    """PITs and (mean, reported σ, truth) of fits whose posteriors report ``width_factor`` × the
    true width s (1: calibrated; < 1: too narrow in every parameter)."""
    rng = np.random.default_rng(seed)
    theta = rng.standard_normal((n_fits, n_params))
    s = rng.uniform(0.5, 2.0, size=(n_fits, n_params))
    mu = theta + s * rng.standard_normal((n_fits, n_params))
    reported = width_factor * s
    pits = stats.norm.cdf((theta - mu) / reported)
    return pits, mu, reported, theta


def test_variance_ratio_of_calibrated_and_narrow_posteriors():
    _, mu, sd, th = _synthetic(4000, 1, 1.0, 1)
    r = variance_ratio(mu[:, 0], sd[:, 0], th[:, 0])
    assert abs(r["ratio"] - 1.0) < 3 * r["error"] and r["error"] < 0.05
    _, mu, sd, th = _synthetic(4000, 1, 0.8, 2)
    r = variance_ratio(mu[:, 0], sd[:, 0], th[:, 0])
    assert abs(r["ratio"] - 0.64) < 3 * r["error"]  # (0.8 s)² / s²


def test_calibrated_posteriors_pass():
    pits, mu, sd, th = _synthetic(400, 4, 1.0, 3)
    names = ["main.x", "main.y", "main.m200", "main.c200"]
    ratios = {n: variance_ratio(mu[:, i], sd[:, i], th[:, i]) for i, n in enumerate(names[:2])}
    v = sbc_verdict({n: pits[:, i] for i, n in enumerate(names)}, ratios)
    assert v["passes"], v["failures"]


def test_a_little_too_narrow_everywhere_fails_on_the_mean_coverage():
    """5% too narrow in each of 8 parameters: single 68% coverages sit ~1.7σ low (some pass
    one by one), the mean over parameters is ~5σ low (its error bootstrapped over fits) and
    fails; with the binomial error of n = fits it would be ~2σ, as low as one coverage."""
    pits, mu, sd, th = _synthetic(1000, 8, 0.95, 4)
    names = [f"p{i}" for i in range(8)]
    v = sbc_verdict({n: pits[:, i] for i, n in enumerate(names)}, {})
    assert not v["passes"]
    assert any(f.startswith("mean 68% coverage") for f in v["failures"])
    assert v["mean_coverage"]["68"]["pull"] < -3.5
    alone = {f.split()[0] for f in v["failures"] if not f.startswith("mean")}
    assert len(alone) < 8  # not every parameter fails alone: the mean catches them all
