"""The acceptance of a calibration run (bayeswl.analysis.calibration.sbc_verdict and
variance_ratio) on synthetic posteriors whose calibration is known by construction: Gaussian
posteriors N(μ, s²) with μ = θ + s z, exactly calibrated when the reported width is s."""

import numpy as np
from scipy import stats

from bayeswl.analysis.calibration import (
    mean_squared_z,
    null_rates,
    prior_control,
    sbc_summary,
    sbc_verdict,
    seed_noise_factor,
    split_by_statistic,
    variance_ratio,
)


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


def _weak_data(n_fits, width_factor, seed, noise=10.0):
    """A conjugate pair where the data say little: θ ~ N(0, 1), one datum y ~ N(θ, noise²); the
    exact posterior is N(m, v) with v = 1/(1 + 1/noise²), m = v y / noise². Returns the truths'
    PITs under the posterior reported with ``width_factor`` × √v, and their prior CDFs."""
    rng = np.random.default_rng(seed)
    theta = rng.standard_normal(n_fits)
    y = theta + noise * rng.standard_normal(n_fits)
    v = 1.0 / (1.0 + 1.0 / noise**2)
    pits = stats.norm.cdf((theta - v * y / noise**2) / (width_factor * np.sqrt(v)))
    return pits, stats.norm.cdf(theta)


def test_prior_control_of_a_prior_dominated_parameter():
    """The paired difference of posterior and prior coverage on the same truths: exactly 0 when
    the posterior is the prior, within its error for the exact posterior, and its error far
    below the binomial one where the data say little (posterior σ 0.995 × the prior's), so that
    a posterior 10% too narrow fails it at a size where the plain coverage cannot tell."""
    u0 = np.random.default_rng(7).uniform(size=300)
    same = prior_control(u0, u0)
    assert all(same[f"coverage_{lv}"]["difference"] == 0.0 for lv in (50, 68, 95))
    u, u0 = _weak_data(4000, 1.0, 8)
    c = prior_control(u, u0)
    for lv in (50, 68, 95):
        x = c[f"coverage_{lv}"]
        assert abs(x["pull"]) < 3 and x["error"] < 0.6 * x["binomial_error"]
    u, u0 = _weak_data(300, 0.9, 10)
    c = prior_control(u, u0)["coverage_68"]
    assert c["pull"] < -3  # the paired test sees it ...
    assert abs(c["posterior"] - 0.68) < 2 * c["binomial_error"]  # ... the coverage alone not


def test_mean_squared_z_is_one_for_calibrated_posteriors_of_any_width():
    """E[(mean − truth)²/var] is 1 for calibrated posteriors whatever their widths (here σ
    spread over a factor 100 across fits, where E[var]/E[err²] is dominated by the widest), and
    1/f² for posteriors reported f × too narrow; its error is far below the ratio's."""
    rng = np.random.default_rng(12)
    n = 2000
    s = np.exp(rng.uniform(np.log(0.1), np.log(10.0), n))
    theta = rng.standard_normal(n)
    mu = theta + s * rng.standard_normal(n)
    z = mean_squared_z(mu, s, theta)
    r = variance_ratio(mu, s, theta)
    assert abs(z["value"] - 1.0) < 3 * z["error"] and z["error"] < 0.5 * r["error"]
    z = mean_squared_z(mu, 0.8 * s, theta)
    assert abs(z["value"] - 1 / 0.64) < 3 * z["error"]


def test_seed_noise_factor_is_what_noise_alone_does_to_mean_squared_z():
    """Fits of exact posteriors N(μ, σ²) disturbed only by a sampler's noise: the mean off by
    j σ z and the variance by a factor e^{2δw − 2δ²} (z, w standard normal; right on average).
    The fit-by-fit statistic of an SBC then has the analytic expectation
    (1 + j²) E[e^{−2δw + 2δ²}] = (1 + j²) e^{4δ²}; the factor,
    estimated from the seeds alone (no truth), gives it, and so does mean_squared_z of the same
    fits against truths drawn from the exact posteriors. Without noise it is 1 exactly."""
    rng = np.random.default_rng(31)
    n_cat, n_seeds, j, delta = 4000, 5, 0.3, 0.1
    sigma = np.exp(rng.uniform(np.log(0.1), np.log(10.0), (n_cat, 1, 2)))
    mu = rng.standard_normal((n_cat, 1, 2))
    means = mu + j * sigma * rng.standard_normal((n_cat, n_seeds, 2))
    sds = sigma * np.exp(delta * rng.standard_normal((n_cat, n_seeds, 2)) - delta**2)
    f = seed_noise_factor(means, sds)
    want = (1 + j**2) * np.exp(4 * delta**2)
    assert np.all(np.abs(f["F"] - want) < 3 * f["F_error"]) and np.all(f["F_error"] < 0.01)
    assert np.allclose(f["j"], j, rtol=0.05) and np.allclose(f["sigma_scatter"], delta, rtol=0.1)
    theta = mu[:, 0] + sigma[:, 0] * rng.standard_normal((n_cat, 2))
    for d in range(2):
        z = mean_squared_z(means[:, 0, d], sds[:, 0, d], theta[:, d])
        assert abs(z["value"] - want) < 3 * z["error"]
    exact = seed_noise_factor(np.repeat(mu, 3, axis=1), np.repeat(sigma, 3, axis=1))
    assert np.all(exact["F"] == 1.0) and np.all(exact["j"] < 1e-12)


def test_split_by_a_data_statistic_locates_a_local_narrowness():
    """Posteriors 0.8× too narrow in one parameter, only in the fifth of fits with the smallest
    reported σ: split into quintiles of that σ (a statistic of the data), that bin shows the
    analytic E[z²] = 1/0.8² and 95% coverage 2Φ(1.96 × 0.8) − 1 = 0.883, every other bin and
    parameter E[z²] = 1 and 0.95, within 3σ (binomial at the expected coverage)."""
    pits, mu, sd, th = _synthetic(5000, 2, 1.0, 21)
    local = sd[:, 0] < np.quantile(sd[:, 0], 0.2)
    sd_reported = sd.copy()
    sd_reported[local, 0] *= 0.8
    pits[local, 0] = stats.norm.cdf((th[local, 0] - mu[local, 0]) / sd_reported[local, 0])
    rows = split_by_statistic(pits, mu, sd_reported, th, sd_reported[:, 0], bins=5)
    assert [r["n"] for r in rows] == [1000] * 5
    for b, row in enumerate(rows):
        for j in range(2):
            narrow = b == 0 and j == 0
            z2, c95 = row["z2"][j], row["coverage_95"][j]
            assert abs(z2["value"] - (1 / 0.64 if narrow else 1.0)) < 3 * z2["error"]
            expected = 2 * stats.norm.cdf(1.959964 * 0.8) - 1 if narrow else 0.95
            binomial = np.sqrt(expected * (1 - expected) / row["n"])
            assert abs(c95["fraction"] - expected) < 3 * binomial


def _exact_fail_rate(n: int) -> float:
    """P(some coverage of one calibrated parameter at 50/68/95% lies beyond 2σ) with n fits,
    exactly: the truth's PIT falls in the central 50%, the 50–68% band, the 68–95% band or
    outside with probabilities 0.50, 0.18, 0.27, 0.05, a multinomial; the coverages are its
    cumulative counts."""
    probs = np.array([0.50, 0.18, 0.27, 0.05])
    total = 0.0
    for a in range(n + 1):
        for b in range(n + 1 - a):
            for c in range(n + 1 - a - b):
                counts = np.array([a, b, c, n - a - b - c])
                covered = np.cumsum(counts)[:3]
                pulls = [(k / n - p) / np.sqrt(p * (1 - p) / n)
                         for k, p in zip(covered, (0.50, 0.68, 0.95), strict=True)]  # fmt: skip
                if max(abs(x) for x in pulls) > 2.0:
                    total += stats.multinomial.pmf(counts, n, probs)
    return total


def test_null_rates_of_the_coverage_criterion_match_the_exact_multinomial():
    """A calibrated parameter fails criterion (1) by chance as often as the multinomial of its
    truths' intervals says; two identical parameters as often as one; two independent ones
    1 − (1 − q)² as often."""
    n = 40
    q = _exact_fail_rate(n)
    rng = np.random.default_rng(5)
    one = null_rates(rng.uniform(size=(n, 1)), sims=20000, seed=1)
    err = np.sqrt(q * (1 - q) / 20000)
    assert abs(one["p_fail_every_coverage"] - q) < 4 * err, (one, q)
    u = rng.uniform(size=(n, 1))
    same = null_rates(np.hstack([u, u]), sims=20000, seed=2)
    assert abs(same["p_fail_every_coverage"] - q) < 4 * err
    indep = null_rates(rng.uniform(size=(4000, 2)), sims=400, seed=3)
    # a larger run's rate: each coverage's pull is then nearly normal
    q_big = null_rates(rng.uniform(size=(4000, 1)), sims=400, seed=4)["p_fail_every_coverage"]
    expect = 1 - (1 - q_big) ** 2
    assert abs(indep["p_fail_every_coverage"] - expect) < 4 * np.sqrt(2 * expect / 400)


def test_null_rates_reads_a_run_as_sbc_verdict_does():
    """The run's own numbers in null_rates (cells beyond ±2σ, the parameter-mean 95% pull) are
    the ones sbc_summary and sbc_verdict give for the same PITs (the verdict's error of the
    mean is a bootstrap, null_rates' the standard error it estimates)."""
    pits, _, _, _ = _synthetic(1400, 8, 0.9, seed=11)
    r = null_rates(pits, sims=50, seed=0)
    pulls = [
        sbc_summary(pits[:, j])[f"coverage_{lv}"]["pull"] for j in range(8) for lv in (50, 68, 95)
    ]
    assert r["observed_below"] == sum(p < -2.0 for p in pulls) > 0
    assert r["observed_above"] == sum(p > 2.0 for p in pulls)
    verdict = sbc_verdict({f"p{j}": pits[:, j] for j in range(8)}, {})
    assert abs(r["observed_mean_95_pull"] / verdict["mean_coverage"]["95"]["pull"] - 1) < 0.05
