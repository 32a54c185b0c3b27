"""Position bias δ(m) over realisations and configurations, and constant vs linear fits.

δ(m) = ⟨⟨r_meas − r_true⟩_realisations⟩_configurations (CONVENTIONS): for each configuration
the mean over realisations with its error in the mean, then over configurations both the plain
mean (error √(Σ σ_c²)/n_c) and the inverse-variance weighted mean (error 1/√(Σ 1/σ_c²)).

Bias models, fitted by weighted least squares to δ(m) with its errors:
* constant δ = a;  * linear δ = a + b (m − m̄).
Each is also a linear-Gaussian model with Gaussian priors a ~ N(0, PRIOR_A²) [arcsec] and
b ~ N(0, (PRIOR_A / Δm)²) (the slope may move δ by about PRIOR_A across the mass range Δm), whose
evidence is exact: y ~ N(0, N + F P Fᵀ).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

PRIOR_A = 2.0  # arcsec
#: fewest realisations behind every configuration's error for an inverse-variance weighted
#: mean: an error from n values is itself uncertain by ~1/√(2(n − 1)) (50% at n = 3), and
#: weights 1/σ² from such errors favour the configurations whose scatter came out small.
MIN_REALISATIONS_FOR_WEIGHTS = 10


def mean_and_error(values) -> tuple[float, float, int]:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    n = v.size
    if n == 0:
        return math.nan, math.nan, 0
    err = float(v.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    return float(v.mean()), err, n


def combine_configs(means, errors, counts=None) -> dict:
    """Plain and inverse-variance weighted mean over configurations, and whether the
    configurations agree.

    ``counts``: realisations behind each configuration's mean. The weighted mean is used only
    when every configuration rests on at least :data:`MIN_REALISATIONS_FOR_WEIGHTS`; otherwise
    ``weighted`` repeats the plain mean and ``weighting`` says so. Agreement: χ² of the
    configuration means about their weighted mean with n_c − 1 degrees of freedom and its
    p-value (``agreement_p``; None with one configuration or without errors).
    """
    m = np.asarray(means, float)
    e = np.asarray(errors, float)
    n = np.full(m.shape, np.inf) if counts is None else np.asarray(counts, float)
    good = np.isfinite(m)
    m, e, n = m[good], e[good], n[good]
    out = {
        "plain": float(m.mean()) if m.size else math.nan,
        "plain_err": float(np.sqrt(np.sum(e**2)) / m.size) if m.size else math.nan,
        "agreement_chi2": None,
        "agreement_dof": None,
        "agreement_p": None,
    }
    ok = np.isfinite(e) & (e > 0)
    if ok.any():
        w = 1.0 / e[ok] ** 2
        mw = float(np.sum(w * m[ok]) / w.sum())
    if ok.sum() > 1:
        chi2 = float(np.sum(w * (m[ok] - mw) ** 2))
        dof = int(ok.sum() - 1)
        out.update(
            agreement_chi2=chi2, agreement_dof=dof, agreement_p=float(stats.chi2.sf(chi2, dof))
        )
    if ok.any() and ok.all() and np.all(n >= MIN_REALISATIONS_FOR_WEIGHTS):
        out["weighted"] = mw
        out["weighted_err"] = float(1.0 / math.sqrt(w.sum()))
        out["weighting"] = "inverse variance"
    else:
        out["weighted"], out["weighted_err"] = out["plain"], out["plain_err"]
        out["weighting"] = (
            f"plain (fewer than {MIN_REALISATIONS_FOR_WEIGHTS} realisations per configuration)"
            if ok.any() else "plain (no errors)"
        )  # fmt: skip
    return out


def _wls(design: np.ndarray, y: np.ndarray, err: np.ndarray):
    w = 1.0 / err**2
    a = design.T @ (design * w[:, None])
    cov = np.linalg.inv(a)
    beta = cov @ (design.T @ (w * y))
    chi2 = float(np.sum(w * (y - design @ beta) ** 2))
    return beta, cov, chi2


def _log_evidence(design: np.ndarray, y: np.ndarray, err: np.ndarray, prior_sd) -> float:
    c = np.diag(err**2) + design @ np.diag(np.asarray(prior_sd) ** 2) @ design.T
    return float(stats.multivariate_normal(np.zeros(y.size), c).logpdf(y))


def fit_bias_models(m, delta, err) -> dict:
    """Constant and linear fits of δ(m) ± err; which is preferred and how strongly."""
    m, y, e = (np.asarray(a, float) for a in (m, delta, err))
    good = np.isfinite(y) & np.isfinite(e) & (e > 0)
    m, y, e = m[good], y[good], e[good]
    n = y.size
    if n < 3:
        return {"n_points": int(n), "note": "fewer than 3 points: no fit"}
    mbar = float(np.average(m, weights=1 / e**2))
    d0 = np.ones((n, 1))
    d1 = np.column_stack([np.ones(n), m - mbar])
    b0, c0, chi0 = _wls(d0, y, e)
    b1, c1, chi1 = _wls(d1, y, e)
    span = float(m.max() - m.min()) or 1.0
    lz0 = _log_evidence(d0, y, e, [PRIOR_A])
    lz1 = _log_evidence(d1, y, e, [PRIOR_A, PRIOR_A / span])
    dchi = chi0 - chi1
    return {
        "n_points": int(n),
        "constant": {
            "a": float(b0[0]),
            "a_err": float(math.sqrt(c0[0, 0])),
            "chi2": chi0,
            "dof": n - 1,
            "reduced_chi2": chi0 / (n - 1),
            "log_evidence": lz0,
        },
        "linear": {
            "a": float(b1[0]),
            "a_err": float(math.sqrt(c1[0, 0])),
            "b": float(b1[1]),
            "b_err": float(math.sqrt(c1[1, 1])),
            "pivot": mbar,
            "chi2": chi1,
            "dof": n - 2,
            "reduced_chi2": chi1 / (n - 2) if n > 2 else math.nan,
            "log_evidence": lz1,
        },
        "delta_chi2": dchi,
        "p_value_slope": float(stats.chi2.sf(max(dchi, 0.0), 1)),
        "ln_B_constant_vs_linear": lz0 - lz1,
        "preferred": "constant" if lz0 >= lz1 else "linear",
        "priors": {"a_sd_arcsec": PRIOR_A, "b_sd_arcsec_per_unit": PRIOR_A / span},
    }
