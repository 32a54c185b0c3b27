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


def prior_control(pits: np.ndarray, prior_cdfs: np.ndarray) -> dict:
    """The coverage of a parameter's posterior intervals beside that of its prior's, on the
    same truths: ``pits`` (n,) the truths' posterior CDFs, ``prior_cdfs`` (n,) their prior CDFs.

    A truth drawn from the prior has a uniform prior CDF u₀, as its PIT u is uniform for a
    calibrated posterior, so both coverages have expectation p. Where the data say little of a
    parameter (a sub-halo's concentration) u follows u₀, and u's coverage inherits the truth
    sample's own luck: a shortfall both share is the draw of truths, not the posterior. The
    per-fit difference of the two coverage indicators has mean 0 for a calibrated posterior and,
    where u and u₀ agree, a far smaller error than the binomial one: ``pull`` is its mean over its
    standard error (0 where the two never differ). Per level of :data:`LEVELS`."""
    u, u0 = np.asarray(pits, float), np.asarray(prior_cdfs, float)
    ok = np.isfinite(u) & np.isfinite(u0)
    u, u0 = u[ok], u0[ok]
    n = u.size
    out: dict = {"n": n, "correlation": float(np.corrcoef(u, u0)[0, 1]) if n > 2 else math.nan}
    for p in LEVELS:
        lo, hi = central_quantiles(p)
        a = ((u >= lo) & (u <= hi)).astype(float)
        b = ((u0 >= lo) & (u0 <= hi)).astype(float)
        d = a - b
        err = float(d.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
        mean = float(d.mean()) if n else math.nan
        pull = mean / err if err > 0 else (0.0 if mean == 0 else math.nan)
        out[f"coverage_{round(100 * p)}"] = {
            "posterior": float(a.mean()) if n else math.nan,
            "prior": float(b.mean()) if n else math.nan,
            "difference": mean,
            "error": err,
            "pull": pull,
            "binomial_error": math.sqrt(p * (1 - p) / n) if n else math.nan,
        }
    return out


#: the acceptance of a calibration (issues 25 and 26): every coverage within this many binomial
#: σ, the mean coverage over parameters too, and E[var]/E[err²] of positions within the band
PULL_LIMIT = 2.0
VARIANCE_RATIO_BAND = (0.85, 1.15)


def variance_ratio(means: np.ndarray, sds: np.ndarray, truths: np.ndarray) -> dict:
    """E[posterior variance] / E[(posterior mean − truth)²] over fits, with its 1σ error by the
    delta method (1 for calibrated posteriors; < 1: too narrow)."""
    v = np.asarray(sds, float) ** 2
    e2 = (np.asarray(means, float) - np.asarray(truths, float)) ** 2
    ok = np.isfinite(v) & np.isfinite(e2)
    v, e2 = v[ok], e2[ok]
    n = v.size
    if n < 2:
        return {"ratio": math.nan, "error": math.nan, "n": n}
    mv, me = v.mean(), e2.mean()
    r = mv / me
    cov = np.cov(v, e2)
    var = r**2 * (cov[0, 0] / mv**2 + cov[1, 1] / me**2 - 2 * cov[0, 1] / (mv * me)) / n
    return {"ratio": float(r), "error": float(math.sqrt(max(var, 0.0))), "n": n}


def mean_squared_z(means: np.ndarray, sds: np.ndarray, truths: np.ndarray) -> dict:
    """E[(posterior mean − truth)² / posterior variance] over fits, with its standard error.

    For truths drawn from the prior and calibrated posteriors it is 1 exactly, whatever the
    posteriors' shape: for each catalogue the posterior expectation of (θ − mean)² is the
    posterior variance. It is the fit-by-fit form of :func:`variance_ratio` (which weights the
    fits by their variance, so that a few low-mass halos with wide posteriors dominate it);
    > 1 means posteriors too narrow."""
    v = np.asarray(sds, float) ** 2
    e2 = (np.asarray(means, float) - np.asarray(truths, float)) ** 2
    ok = np.isfinite(v) & np.isfinite(e2) & (v > 0)
    z2 = e2[ok] / v[ok]
    n = z2.size
    if n < 2:
        return {"value": math.nan, "error": math.nan, "n": n}
    return {"value": float(z2.mean()), "error": float(z2.std(ddof=1) / math.sqrt(n)), "n": n}


def seed_noise_factor(means: np.ndarray, sds: np.ndarray) -> dict:
    """The value of :func:`mean_squared_z` that a sampler's run-to-run noise alone gives.

    ``means`` and ``sds`` are posterior means and σ of the same catalogues fitted with S ≥ 3
    sampler seeds each, shape (catalogues, S, D). A sampler right on average but noisy (mean
    off the exact one by η, E[η²] = j² var; variance off by a factor 1 + ε, E[ε] = 0) gives a
    fit (η² + var)/(var(1 + ε)) in expectation over the truth, ≈ (1 + j²)(1 + E[ε²]) > 1. With
    the leave-one-out moments of the other seeds standing in for the exact posterior's, each fit
    gives r_s = [(μ_s − μ̄_−s)² (S − 1)/S + v̄_−s] / v_s (the factor removes μ̄_−s's own noise;
    v̄_−s is independent of v_s), unbiased for that expectation. Returned per parameter (arrays
    of D): ``F`` (the mean of r over seeds and catalogues) and ``F_error`` (its error over
    catalogues), ``j`` (the rms scatter of the mean in posterior σ) and ``sigma_scatter`` (the
    rms relative scatter of σ). A sampler too narrow on every seed is not seen here."""
    means, sds = np.asarray(means, float), np.asarray(sds, float)
    n_cat, n_seeds = means.shape[:2]
    if n_seeds < 3 or n_cat < 2:
        raise ValueError(f"need >= 2 catalogues and >= 3 seeds each, got {means.shape[:2]}")
    v = sds**2
    loo_mean = (means.sum(axis=1, keepdims=True) - means) / (n_seeds - 1)
    loo_var = (v.sum(axis=1, keepdims=True) - v) / (n_seeds - 1)
    r = ((means - loo_mean) ** 2 * (n_seeds - 1) / n_seeds + loo_var) / v
    per_catalogue = r.mean(axis=1)
    j2 = means.var(axis=1, ddof=1) / v.mean(axis=1)
    cv2 = sds.var(axis=1, ddof=1) / sds.mean(axis=1) ** 2
    return {
        "F": per_catalogue.mean(axis=0),
        "F_error": per_catalogue.std(axis=0, ddof=1) / math.sqrt(n_cat),
        "j": np.sqrt(j2.mean(axis=0)),
        "sigma_scatter": np.sqrt(cv2.mean(axis=0)),
    }


def split_by_statistic(
    pits: np.ndarray,
    means: np.ndarray,
    sds: np.ndarray,
    truths: np.ndarray,
    statistic: np.ndarray,
    *,
    bins: int = 5,
) -> list[dict]:
    """Coverage and :func:`mean_squared_z` of every parameter in quantile bins of a statistic of
    the data (one number per fit: a posterior σ, an estimated mass, a count of galaxies).

    Calibrated posteriors cover their truths conditionally on any function of the data (for
    each catalogue P(θ* in its interval | data) is the level), so every bin must pass on its
    own; a shortfall confined to one bin locates its cause, one spread evenly over the bins is
    global. The statistic must not use the truth (coverage conditional on the truth is not
    guaranteed). ``pits``, ``means``, ``sds``, ``truths`` are (fits, D); each bin gives its
    range, n, per parameter the 68% and 95% :func:`coverage` and E[z²], and the mean over
    parameters of the 68% and 95% coverage."""
    pits, means, sds, truths = (np.asarray(a, float) for a in (pits, means, sds, truths))
    statistic = np.asarray(statistic, float)
    edges = np.quantile(statistic, np.linspace(0.0, 1.0, bins + 1))
    which = np.clip(np.searchsorted(edges, statistic, side="right") - 1, 0, bins - 1)
    inside = {}
    for p in CREDIBLE_LEVELS:
        lo, hi = central_quantiles(p)
        inside[round(100 * p)] = (pits >= lo) & (pits <= hi)
    out = []
    for b in range(bins):
        sel = which == b
        row = {"lo": float(edges[b]), "hi": float(edges[b + 1]), "n": int(sel.sum())}
        for level, flags in inside.items():
            row[f"coverage_{level}"] = [coverage(col) for col in flags[sel].T]
            row[f"mean_coverage_{level}"] = float(flags[sel].mean()) if sel.any() else math.nan
        row["z2"] = [
            mean_squared_z(means[sel, j], sds[sel, j], truths[sel, j]) for j in range(pits.shape[1])
        ]
        out.append(row)
    return out


def null_rates(pits: np.ndarray, *, sims: int = 2000, seed: int = 0) -> dict:
    """How often calibrated posteriors fail the coverage criteria of :func:`sbc_verdict`, for a
    run of this size and with its parameters' dependence.

    ``pits`` (fits, D). Calibrated PITs are uniform per parameter; within a fit they are
    dependent (a mass and its concentration). The null keeps that dependence as a Gaussian
    copula with the correlation of the run's own normal scores Φ⁻¹(u) and draws ``sims`` runs
    of the same size from it. Returned: the chance that some coverage at :data:`LEVELS` lies
    beyond :data:`PULL_LIMIT` σ (criterion 1), that a parameter-mean 68% or 95% coverage does
    (criterion 2, its error the standard error over fits that :func:`sbc_verdict` bootstraps),
    that either does; the mean number of coverages beyond −PULL_LIMIT σ and the share of null
    runs with at least as many as ``pits`` has (``observed_below``), the same beyond
    +PULL_LIMIT σ (over-coverage, ``observed_above``); and the share of null runs as low for
    the parameter-mean 95% pull (``p_mean_95_as_low``)."""
    u = np.asarray(pits, float)
    u = u[np.all(np.isfinite(u), axis=1)]
    n, d = u.shape
    z = stats.norm.ppf(np.clip(u, 0.5 / n, 1.0 - 0.5 / n))
    corr = np.corrcoef(z, rowvar=False) if d > 1 else np.ones((1, 1))
    chol = np.linalg.cholesky(corr + 1e-12 * np.eye(d))
    obs = _coverage_pulls(u[None])
    rng = np.random.default_rng(seed)
    pulls, means = [], []
    for start in range(0, sims, 100):
        k = min(100, sims - start)
        sim = stats.norm.cdf(rng.standard_normal((k, n, d)) @ chol.T)
        pc, pm = _coverage_pulls(sim)
        pulls.append(pc)
        means.append(pm)
    pc, pm = np.concatenate(pulls), np.concatenate(means)
    fail1 = np.any(np.abs(pc) > PULL_LIMIT, axis=(1, 2))
    fail2 = ~np.all(np.abs(pm) <= PULL_LIMIT, axis=1)  # as sbc_verdict: a NaN pull fails
    below = np.sum(pc < -PULL_LIMIT, axis=(1, 2))
    above = np.sum(pc > PULL_LIMIT, axis=(1, 2))
    observed_below = int(np.sum(obs[0] < -PULL_LIMIT))
    observed_above = int(np.sum(obs[0] > PULL_LIMIT))
    return {
        "fits": n,
        "parameters": d,
        "sims": sims,
        "p_fail_every_coverage": float(fail1.mean()),
        "p_fail_mean_coverage": float(fail2.mean()),
        "p_fail_either": float((fail1 | fail2).mean()),
        "expected_below": float(below.mean()),
        "observed_below": observed_below,
        "p_as_many_below": float(np.mean(below >= observed_below)),
        "expected_above": float(above.mean()),
        "observed_above": observed_above,
        "p_as_many_above": float(np.mean(above >= observed_above)),
        "observed_mean_95_pull": float(obs[1][0, 1]),
        "p_mean_95_as_low": float(np.mean(pm[:, 1] <= obs[1][0, 1])),
    }


def _coverage_pulls(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For runs of PITs ``u`` (runs, fits, D): the binomial pull of every coverage at
    :data:`LEVELS` (runs, levels, D), and of the parameter-mean 68% and 95% coverage (runs, 2),
    as :func:`sbc_verdict` computes them (the mean's error: its standard error over fits)."""
    n = u.shape[1]
    per, mean = [], []
    for p in LEVELS:
        lo, hi = central_quantiles(p)
        inside = (u >= lo) & (u <= hi)
        per.append((inside.mean(axis=1) - p) / math.sqrt(p * (1 - p) / n))
        if p in CREDIBLE_LEVELS:
            per_fit = inside.mean(axis=2)  # (runs, fits)
            err = per_fit.std(axis=1, ddof=1) / math.sqrt(n)
            with np.errstate(divide="ignore", invalid="ignore"):  # no error: NaN, a failure
                mean.append(np.where(err > 0, (per_fit.mean(axis=1) - p) / err, np.nan))
    return np.stack(per, axis=1), np.stack(mean, axis=1)


def position_variance_ratios(
    names: list[str], means: np.ndarray, sds: np.ndarray, truths: np.ndarray
) -> dict[str, dict]:
    """:func:`variance_ratio` of every position parameter (``<halo>.x``, ``<halo>.y``), the ones
    :func:`sbc_verdict` holds to its band; ``means``, ``sds``, ``truths`` are (fits, D) in the
    order of ``names``."""
    means, sds, truths = (np.asarray(a, float) for a in (means, sds, truths))
    return {
        n: variance_ratio(means[:, j], sds[:, j], truths[:, j])
        for j, n in enumerate(names)
        if n.rsplit(".", 1)[-1] in ("x", "y")
    }


def sbc_verdict(pits: dict[str, np.ndarray], ratios: dict[str, dict]) -> dict:
    """Whether a calibration run passes: every coverage at :data:`LEVELS` within
    :data:`PULL_LIMIT` binomial σ; the mean over parameters of the 68% and of the 95% coverage
    within it too, its error bootstrapped over fits (a posterior a little too narrow in every
    parameter fails here though each coverage alone passes); and the variance ratio of
    every position parameter (``ratios``, :func:`variance_ratio`) within
    :data:`VARIANCE_RATIO_BAND`. Returns the failures, one line each, and ``passes``."""
    fails = []
    summaries = {name: sbc_summary(u) for name, u in pits.items()}
    for name, s in summaries.items():
        for p in LEVELS:
            c = s.get(f"coverage_{round(100 * p)}")
            if c and abs(c["pull"]) > PULL_LIMIT:
                fails.append(f"{name} {round(100 * p)}% coverage {c['fraction']:.3f} "
                             f"({c['pull']:+.1f} sigma)")  # fmt: skip
    mean_cov = {}
    u = np.column_stack([np.asarray(v, float) for v in pits.values()]) if pits else None
    if u is not None:
        u = u[np.all(np.isfinite(u), axis=1)]
    for p in CREDIBLE_LEVELS:
        if u is None or len(u) < 2:
            continue
        lo_q, hi_q = central_quantiles(p)
        inside = ((u >= lo_q) & (u <= hi_q)).astype(float)  # (fits, parameters)
        m = float(inside.mean())
        # the error of the mean over parameters: a bootstrap over fits, which keeps the
        # correlation of the parameters within a fit (a binomial error with n = fits, as for
        # one coverage, could never fail when every single coverage passes)
        rng = np.random.default_rng(20261217)
        boot = inside[rng.integers(0, len(u), size=(2000, len(u)))].mean(axis=(1, 2))
        err = float(boot.std(ddof=1))
        pull = (m - p) / err if err > 0 else math.nan
        mean_cov[f"{round(100 * p)}"] = {"fraction": m, "error": err, "pull": pull, "n": len(u),
                                         "pull_binomial_n_fits":
                                             (m - p) / math.sqrt(p * (1 - p) / len(u))}  # fmt: skip
        if not abs(pull) <= PULL_LIMIT:
            fails.append(f"mean {round(100 * p)}% coverage over parameters {m:.3f} "
                         f"({pull:+.1f} sigma)")  # fmt: skip
    lo, hi = VARIANCE_RATIO_BAND
    for name, r in ratios.items():
        if not lo <= r["ratio"] <= hi:
            fails.append(f"{name} E[var]/E[err^2] {r['ratio']:.2f} +- {r['error']:.2f} "
                         f"outside {lo}-{hi}")  # fmt: skip
    return {"passes": not fails, "failures": fails, "mean_coverage": mean_cov,
            "variance_ratios": ratios}  # fmt: skip
