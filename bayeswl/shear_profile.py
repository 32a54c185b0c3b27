"""Tangential and cross shear profiles about a centre, and the sanity checks a weak-lensing user
runs first: is there a lensing signal at all, and is it tangential?

Shapes are converted to ε (:func:`bayeswl.lensing.chi_to_epsilon`), whose mean over isotropic
sources is the reduced shear g for |g| < 1, so a bin's mean ε_t estimates ⟨g_t⟩ with error
σ(ε_t)/√n; the fitted model's prediction is the mean of its g_t over the same galaxies. Signs
and angles follow CONVENTIONS (:func:`bayeswl.lensing.tangential_cross`): a lens makes g_t > 0,
g_× = 0 on average.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from .lensing import (
    chi_to_epsilon,
    delens_shape,
    reduced_shear,
    tangential_cross,
)

#: a χ² to zero whose chance probability is below this (3σ) counts as a signal
SIGNAL_P = 2.7e-3


def shear_profile(
    x: np.ndarray,
    y: np.ndarray,
    chi: np.ndarray,
    centre: tuple[float, float],
    *,
    n_bins: int = 8,
    r_min: float = 5.0,
    r_max: float | None = None,
    model_g: np.ndarray | None = None,
    model_g_draws: np.ndarray | None = None,
) -> dict:
    """Binned ⟨g_t⟩ and ⟨g_×⟩ of complex χ shapes at (x, y) [arcsec] about ``centre``, in
    ``n_bins`` logarithmic radial bins from ``r_min`` to ``r_max`` (default: the farthest
    galaxy), with errors, the χ² of each to zero and its chance probability; with ``model_g``
    (complex reduced shear per galaxy) also the model's binned ⟨g_t⟩, and with
    ``model_g_draws`` (S, N) (the model at S posterior draws) its central 68% band.

    A χ with |χ| ≥ 1 (a noisy shape a catalogue with ``unmeasurable: keep`` holds: the fit
    convolves it with its noise) has no ε and is left out of the bins; ``n_outside`` counts them.
    """
    x0, y0 = centre
    chi = np.asarray(chi, dtype=complex)
    inside = np.abs(chi) < 1.0
    n_outside = int(np.sum(~inside))
    if n_outside:
        x, y, chi = x[inside], y[inside], chi[inside]
        model_g = None if model_g is None else model_g[inside]
        model_g_draws = None if model_g_draws is None else model_g_draws[:, inside]
    r = np.hypot(x - x0, y - y0)
    r_max = float(r.max()) if r_max is None else r_max
    edges = np.geomspace(max(r_min, 1e-3), max(r_max, r_min * 1.01), n_bins + 1)
    et, ex = tangential_cross(chi_to_epsilon(chi), x, y, x0, y0)
    idx = np.digitize(r, edges) - 1
    rows = []
    for b in range(n_bins):
        sel = idx == b
        n = int(sel.sum())
        if n < 2:
            continue
        row = {
            "r_lo": float(edges[b]),
            "r_hi": float(edges[b + 1]),
            "r_mean": float(r[sel].mean()),
            "n": n,
            "g_t": float(et[sel].mean()),
            "g_t_err": float(et[sel].std(ddof=1) / np.sqrt(n)),
            "g_x": float(ex[sel].mean()),
            "g_x_err": float(ex[sel].std(ddof=1) / np.sqrt(n)),
        }
        if model_g is not None:
            mt, _ = tangential_cross(model_g[sel], x[sel], y[sel], x0, y0)
            row["model_g_t"] = float(mt.mean())
        if model_g_draws is not None:
            dt, _ = tangential_cross(model_g_draws[:, sel], x[sel], y[sel], x0, y0)
            lo, hi = np.percentile(dt.mean(axis=1), [16, 84])
            row["model_g_t_68"] = [float(lo), float(hi)]
        rows.append(row)
    out = {"centre": [float(x0), float(y0)], "bins": rows, "n_outside": n_outside}
    for comp in ("t", "x"):
        chi2 = float(sum((b[f"g_{comp}"] / b[f"g_{comp}_err"]) ** 2 for b in rows))
        out[f"chi2_{comp}"] = chi2
        out[f"p_{comp}"] = float(stats.chi2.sf(chi2, len(rows))) if rows else 1.0
    w = np.array([1.0 / b["g_t_err"] ** 2 for b in rows]) if rows else np.zeros(0)
    gt = np.array([b["g_t"] for b in rows])
    out["g_t_mean"] = float(np.sum(w * gt) / w.sum()) if rows else 0.0
    out["g_t_mean_err"] = float(1.0 / np.sqrt(w.sum())) if rows else np.inf
    out["dof"] = len(rows)
    return out


def model_lensing(loglike, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """κ and γ, (K, N), of the fit's model at K parameter points for the galaxies it used."""
    with np.errstate(all="ignore"):
        kappa, gamma = loglike.lensing(np.atleast_2d(points))
    return np.atleast_2d(kappa), np.atleast_2d(gamma)


def fitted_profile(
    loglike, theta: np.ndarray, centre: tuple[float, float], draws: np.ndarray | None = None,
    **kw,
) -> dict:  # fmt: skip
    """:func:`shear_profile` of the galaxies a fit used (its selection, its χ), with the
    prediction of the model at ``theta`` (e.g. the ML point) and, given posterior ``draws``
    (S, D), its 68% band."""

    def model_g(points: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            return reduced_shear(*model_lensing(loglike, points))

    g = model_g(theta)[0]
    band = None if draws is None or len(draws) == 0 else model_g(draws)
    out = shear_profile(loglike.x, loglike.y, loglike.e, centre, model_g=g,
                        model_g_draws=band, **kw)  # fmt: skip
    out["quadrupole"] = tangential_quadrupole(loglike.x, loglike.y, loglike.e, centre, g)
    return out


def tangential_quadrupole(
    x: np.ndarray,
    y: np.ndarray,
    chi: np.ndarray,
    centre: tuple[float, float],
    model_g: np.ndarray,
    *,
    r_min: float = 5.0,
) -> dict:
    """The angular quadrupole of the residual tangential shear about ``centre`` that a circular
    model leaves where the halo is elliptical: a least-squares fit of
    ε_t − g_t,model = g_t,model · A cos 2(φ − φ₀) over the galaxies of the weak regime
    (|g_model| < 1, |χ| < 1, r > ``r_min`` arcsec), φ counter-clockwise from +x. The tangential
    shear of an elliptical halo is largest along its major axis, so φ₀ estimates the major axis'
    angle [deg, in (−90, 90]] and A its relative strength; χ² of (A cos 2φ₀, A sin 2φ₀) against
    zero (2 degrees of freedom, the residuals' own scatter as noise) and its chance probability.
    """
    x0, y0 = centre
    chi = np.asarray(chi, dtype=complex)
    model_g = np.asarray(model_g, dtype=complex)
    r = np.hypot(x - x0, y - y0)
    use = (np.abs(chi) < 1.0) & (np.abs(model_g) < 1.0) & (r > r_min)
    x, y = x[use], y[use]
    rt, rx = tangential_cross(chi_to_epsilon(chi[use]) - model_g[use], x, y, x0, y0)
    mt, _ = tangential_cross(model_g[use], x, y, x0, y0)
    phi = np.arctan2(y - y0, x - x0)
    design = np.column_stack([mt * np.cos(2 * phi), mt * np.sin(2 * phi)])
    noise2 = float(np.var(np.concatenate([rt, rx]))) if rt.size else 0.0
    fisher = design.T @ design
    if rt.size < 3 or noise2 <= 0 or np.linalg.det(fisher) <= 0:
        return {"amplitude": 0.0, "angle": 0.0, "chi2": 0.0, "p": 1.0, "n": int(rt.size)}
    a, b = np.linalg.solve(fisher, design.T @ rt)
    chi2 = float(np.array([a, b]) @ fisher @ np.array([a, b]) / noise2)
    return {"amplitude": float(np.hypot(a, b)), "angle": float(0.5 * np.degrees(np.arctan2(b, a))),
            "chi2": chi2, "p": float(stats.chi2.sf(chi2, 2)), "n": int(rt.size)}  # fmt: skip


def main_centre(loglike, theta: np.ndarray) -> tuple[float, float]:
    """Position [arcsec] of the model's first halo at ``theta`` (free or fixed)."""
    vals = loglike.space.values(np.atleast_2d(theta))
    name = loglike.space.config.halos[0].name
    return float(np.ravel(vals[f"{name}.x"])[0]), float(np.ravel(vals[f"{name}.y"])[0])


def shape_scatter(loglike, theta: np.ndarray | None = None) -> dict:
    """The galaxies' shape scatter per component (robust: 1.4826 × median absolute deviation
    of χ), de-lensed by the model at ``theta`` (the ML point) so that the lens's own signal does
    not count, against what the likelihood assumes, √(σ² + σ_n²) (median over galaxies)."""
    e = np.asarray(loglike.e, dtype=complex)
    if theta is not None:
        kappa, gamma = model_lensing(loglike, theta)
        with np.errstate(all="ignore"):
            src = delens_shape(e, gamma[0], 1.0 - kappa[0])
        e = np.where(np.isfinite(src), src, e)
    convention = getattr(loglike, "ellipticity", "chi")
    if convention == "epsilon":  # σ_int and σ_n are in ε: compare like with like
        e = chi_to_epsilon(e)
    e = np.concatenate([e.real, e.imag])
    rms = 1.4826 * float(np.median(np.abs(e - np.median(e))))
    sig = np.broadcast_to(np.asarray(loglike.sigma, float), loglike.x.shape)
    sn = np.broadcast_to(np.asarray(loglike.sigma_noise, float), loglike.x.shape)
    return {"observed": rms, "assumed": float(np.median(np.hypot(sig, sn))),
            "convention": convention}  # fmt: skip


def _as(scatter: dict) -> str:
    return "ε" if scatter.get("convention") == "epsilon" else "χ"


#: observed / assumed scatter outside this range names a likely convention mix-up
SCATTER_RANGE = (0.7, 1.4)
#: shapes that scatter by less than this per component (after de-lensing) are idealised data —
#: a noise-free simulation, whose small assumed σ (the paper's 0.01) regularises the fit — not a
#: convention mix-up: real galaxies scatter by 0.2–0.3 per component, and ε read as χ halves that
IDEALISED_SCATTER = 0.05


def sanity_warnings(
    profile: dict, ln_b_vs_no_lens: float | None = None, scatter: dict | None = None
) -> list[str]:
    """What a weak-lensing user would check, as sentences (empty when all is well)."""
    out = []
    if scatter is not None and scatter["assumed"] > 0 and scatter["observed"] >= IDEALISED_SCATTER:
        ratio = scatter["observed"] / scatter["assumed"]
        if ratio < SCATTER_RANGE[0]:
            out.append(
                f"the shapes scatter by {scatter['observed']:.3f} per component (as "
                f"{_as(scatter)}), much less "
                f"than the {scatter['assumed']:.3f} the likelihood assumes: ε-type shapes "
                "((a−b)/(a+b)) read as χ? then set ellipticity: epsilon in the column map "
                "(read as χ they give too low a mass), or lower sigma_int"
            )
        elif ratio > SCATTER_RANGE[1]:
            out.append(
                f"the shapes scatter by {scatter['observed']:.3f} per component (as "
                f"{_as(scatter)}), much more "
                f"than the {scatter['assumed']:.3f} the likelihood assumes: χ-type shapes read "
                "as ε, or sigma_int (or the shape errors) too small?"
            )
    if ln_b_vs_no_lens is not None and ln_b_vs_no_lens < 0:
        out.append(
            f"the model is less probable than no lens at all (ln B = {ln_b_vs_no_lens:.1f}): "
            "no lensing signal found; check the sign of e2, the shape convention (ellipticity: "
            "epsilon or chi) and the column map"
        )
    t_signal = profile["p_t"] < SIGNAL_P
    if profile["g_t_mean"] < -3.0 * profile["g_t_mean_err"]:
        out.append(
            f"the tangential shear about the fitted centre is negative (⟨g_t⟩ = "
            f"{profile['g_t_mean']:.3f} ± {profile['g_t_mean_err']:.3f}): shapes aligned "
            "radially; both shape components of the wrong sign, or shapes rotated by 90°?"
        )
    if profile["p_x"] < SIGNAL_P and profile["chi2_x"] > profile["chi2_t"]:
        out.append(
            f"the cross shear carries more signal than the tangential one (χ²_× = "
            f"{profile['chi2_x']:.1f}, χ²_t = {profile['chi2_t']:.1f} for {profile['dof']} "
            "bins): shapes rotated by 45°, or the sign of one component wrong?"
        )
    elif profile["p_x"] < SIGNAL_P:
        out.append(
            f"the cross shear about the fitted centre is not zero (χ²_× = "
            f"{profile['chi2_x']:.1f} for {profile['dof']} bins, p = {profile['p_x']:.1g}"
            + (")" if t_signal else "; and no tangential signal)")
        )
    quad = profile.get("quadrupole")
    if quad is not None and quad["p"] < SIGNAL_P:
        out.append(
            f"the tangential shear about the fitted centre varies with angle as the model does "
            f"not (residual ∝ cos 2(φ − {quad['angle']:.0f}°) at {quad['amplitude']:.2f} of the "
            f"model's g_t, χ² = {quad['chi2']:.1f} for 2, p = {quad['p']:.1g}): the main halo "
            f"looks elliptical with its major axis near {quad['angle']:.0f}° from +x (or a halo "
            "the model lacks lies that way); a circular model then pulls the other halos' "
            "positions (docs/reproduction.md, Fig. 4): fit an elliptical main halo "
            "(models/enfw_main_sub.yaml) and compare the evidence"
        )
    return out
