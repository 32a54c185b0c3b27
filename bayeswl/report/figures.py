"""Figures in the style of the paper (matplotlib, Agg backend, PNG)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..cosmology import LensGeometry  # noqa: E402
from ..lensing import halos_from_truth, reduced_shear, total_kappa_gamma  # noqa: E402


def shear_whiskers(
    truth: dict,
    geometry: LensGeometry,
    *,
    field_size: float = 200.0,
    z_source: float = 1.0,
    n_grid: int = 25,
    out: str | Path,
    title: str = "",
) -> Path:
    """The reduced-shear whisker map of the paper's Fig. 1: sticks of length ∝ |g| at arg(g)/2."""
    halos = halos_from_truth(truth)
    half = field_size / 2.0
    ax1 = np.linspace(-half, half, n_grid)
    gx, gy = np.meshgrid(ax1, ax1)
    kappa, gamma = total_kappa_gamma(
        halos, gx.ravel(), gy.ravel(), float(geometry.beta(z_source)), geometry
    )
    g = reduced_shear(kappa[0], gamma[0])
    amp, ang = np.abs(g), 0.5 * np.angle(g)
    scale = 0.8 * (ax1[1] - ax1[0]) / max(np.percentile(amp, 95), 1e-12)
    fig, ax = plt.subplots(figsize=(6.2, 6))
    ax.quiver(
        gx.ravel(),
        gy.ravel(),
        amp * np.cos(ang),
        amp * np.sin(ang),
        angles="xy",
        scale_units="xy",
        scale=1.0 / scale,
        headwidth=0,
        headlength=0,
        headaxislength=0,
        pivot="middle",
        width=0.004,
        color="k",
    )
    for name, s in truth.items():
        ax.plot(
            s["x"],
            s["y"],
            "o",
            mfc="none",
            ms=14,
            mew=1.5,
            label=f"{name}: {s['profile']} M200={s['m200']:.2g}",
        )
    ref = 0.1
    ax.plot(
        [-half * 0.95, -half * 0.95 + ref * scale], [-half * 1.08] * 2, "k-", lw=2, clip_on=False
    )
    ax.text(-half * 0.95 + ref * scale + 3, -half * 1.08, f"|g| = {ref}", va="center", fontsize=8)
    ax.set(
        xlim=(-half * 1.05, half * 1.05),
        ylim=(-half * 1.05, half * 1.05),
        aspect="equal",
        xlabel="x [arcsec] (west →)",
        ylabel="y [arcsec] (north ↑)",
        title=title or f"reduced shear, z_lens={geometry.z_lens}, z_s={z_source}",
    )
    ax.legend(loc="upper right", fontsize=7)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out


_EST_STYLE = {
    "ml": ("o", "C0"),
    "ml_polished": ("D", "C4"),
    "map": ("s", "C1"),
    "mean": ("^", "C2"),
    "median": ("v", "C3"),
}


def _save(fig, out: Path) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return out


def delta_figure(analysis: dict, out: Path, *, estimator: str = "ml") -> Path:
    """δ against mass (or configuration), one panel per halo, radial and tangential (Figs 3-9)."""
    halos = analysis["halos"]
    xvar = analysis["x_axis"]
    fig, axes = plt.subplots(1, len(halos), figsize=(5.2 * len(halos), 4), squeeze=False)
    for ax, h in zip(axes[0], halos, strict=True):
        for d, (mk, col, shift) in {
            "radial": ("o", "C0", -0.15),
            "tangential": ("s", "C3", 0.15),
        }.items():
            t = analysis["delta"][h][estimator][d]
            if xvar == "mass":
                x = np.array([p["halo_mass"] for p in t]) / 1e14
                dx = shift * (x[1] - x[0] if len(x) > 1 else 1) * 0.5
            else:
                x = np.arange(len(t), dtype=float)
                dx = shift
            y = np.array([p["weighted"] for p in t])
            e = np.array([p["weighted_err"] for p in t])
            ax.errorbar(x + dx, y, yerr=e, fmt=mk, color=col, ms=4, capsize=2, label=f"δ {d}")
            fit = (analysis.get("bias_fits") or {}).get(h, {}).get(estimator, {}).get(d)
            if fit and "constant" in fit:
                a, ae = fit["constant"]["a"], fit["constant"]["a_err"]
                ax.axhspan(a - ae, a + ae, color=col, alpha=0.12)
                ax.axhline(a, color=col, lw=1, ls="--")
        ax.axhline(0, color="k", lw=0.8, ls=":")
        if xvar == "mass":
            ax.set_xlabel(f"{h} M200 [10¹⁴ M☉]")
        else:
            ax.set_xticks(np.arange(len(analysis["x_values"])))
            ax.set_xticklabels(analysis["x_values"], rotation=45, ha="right", fontsize=8)
        ax.set_ylabel(f"δ {h} [arcsec] ({estimator.upper()})")
        ax.set_title(f"{h} halo")
        ax.legend(fontsize=8)
    return _save(fig, out)


def estimator_figure(analysis: dict, out: Path) -> Path:
    halos = analysis["halos"]
    fig, axes = plt.subplots(1, len(halos), figsize=(5 * len(halos), 3.6), squeeze=False)
    for ax, h in zip(axes[0], halos, strict=True):
        for i, (e, (mk, col)) in enumerate(_EST_STYLE.items()):
            for j, d in enumerate(("radial", "tangential")):
                s = analysis["estimators"][h][e][d]
                ax.errorbar(
                    j + (i - 1.5) * 0.15,
                    s["bias"],
                    yerr=s["bias_err"],
                    fmt=mk,
                    color=col,
                    label=e if j == 0 else None,
                    capsize=2,
                )
        ax.axhline(0, color="k", lw=0.8, ls=":")
        ax.set_xticks([0, 1])
        ax.set_xticklabels(["radial", "tangential"])
        ax.set_ylabel("mean offset [arcsec]")
        ax.set_title(f"{h}: bias of each estimator")
        ax.legend(fontsize=8)
    return _save(fig, out)


def posterior_positions_figure(res, out: Path) -> Path:
    """Fig. 2: radial and tangential position posteriors, ML solid, truth dotted."""
    from ..analysis.offsets import radial_tangential, radial_unit_vectors
    from ..estimators import weighted_quantile

    truth = res.truth_fields()
    e_r = radial_unit_vectors(truth)
    halos = [h for h in e_r if f"{h}.x" in res.param_names]
    w = res.weights()
    p = res.samples["params"]
    fig, axes = plt.subplots(len(halos), 2, figsize=(8, 3 * len(halos)), squeeze=False)
    for row, h in zip(axes, halos, strict=True):
        jx, jy = res.param_names.index(f"{h}.x"), res.param_names.index(f"{h}.y")
        r, t = radial_tangential(p[:, jx] - truth[h]["x"], p[:, jy] - truth[h]["y"], e_r[h])
        ml = int(np.argmax(res.samples["logl"]))
        for ax, comp, name in ((row[0], r, "radial"), (row[1], t, "tangential")):
            lo, hi = weighted_quantile(comp, w, [0.001, 0.999])
            ax.hist(comp, bins=40, range=(lo, hi), weights=w, color="0.6")
            ax.axvline(comp[ml], color="k", lw=1.5, label="max. likelihood")
            ax.axvline(0.0, color="k", ls=":", lw=1.5, label="truth")
            ax.set_xlabel(f"{h} {name} position − truth [arcsec]")
            ax.legend(fontsize=7)
    return _save(fig, out)


def bayes_factor_figure(comparison: dict, xvar: str, out: Path) -> Path:
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, (name, c) in enumerate(comparison.items()):
        labels = sorted({p["mass"] if xvar == "mass" else p["config"] for p in c["pairs"]})
        pos = {lab: k for k, lab in enumerate(labels)}
        x = np.array(
            [(p["mass"] / 1e14) if xvar == "mass" else pos[p["config"]] for p in c["pairs"]],
            dtype=float,
        )
        y = np.array([p["ln_B"] for p in c["pairs"]])
        ax.errorbar(
            x + 0.05 * i,
            y,
            yerr=[p["ln_B_err"] for p in c["pairs"]],
            fmt="o",
            ms=3,
            color=f"C{i}",
            label=f"ln B({c['A']} vs {name})",
        )
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("main M200 [10¹⁴ M☉]" if xvar == "mass" else "configuration")
    ax.set_ylabel("ln Bayes factor")
    ax.legend(fontsize=7)
    return _save(fig, out)


def forecast_figure(forecast: dict, xvar: str, out: Path) -> Path:
    """Fig. 10: error in the mean against the number of clusters, with the bulleticity lines."""
    fig, ax = plt.subplots(figsize=(6, 4.2))
    n = np.asarray(forecast["N"])
    for i, p in enumerate(forecast["per_x"]):
        lab = f"{p['x'] / 1e14:.3g}e14 M☉" if xvar == "mass" else str(p["x"])
        ax.plot(
            n,
            p["error_in_mean_N"],
            color=plt.cm.viridis(i / max(len(forecast["per_x"]), 2)),
            lw=1.2,
            label=f"{lab} (σ={p['sigma_single']:.1f}″)",
        )
    for (z, b), ls in zip(forecast["bulleticity_arcsec"].items(), ("--", "-."), strict=True):
        ax.axhline(b / 3, color="k", ls=ls, lw=1, label=f"{b}″ bulleticity ({z}) / 3")
    ax.set(
        xscale="log",
        yscale="log",
        xlabel="number of clusters N",
        ylabel="error in the mean radial offset [arcsec]",
        title="sample size for a 3σ bulleticity detection",
    )
    ax.legend(fontsize=6, ncol=2)
    return _save(fig, out)


def pair_figure(res, out: Path, *, var_names: list[str] | None = None) -> Path:
    """arviz-plots pair plot of the positions of one fit."""
    import arviz_plots as azp

    dt = res.to_arviz(seed=0)
    names = var_names or [n for n in res.param_names if n.endswith((".x", ".y"))]
    pm = azp.plot_pair(dt, var_names=names, backend="matplotlib")
    pm.savefig(out)
    plt.close("all")
    return Path(out)


def rank_histogram_figure(sbc: dict, out: Path) -> Path:
    """SBC rank (PIT) histograms, one panel per parameter, with the 95% band of a flat one."""
    from scipy import stats

    params = {n: s for n, s in sbc["parameters"].items() if s.get("n")}
    ncol = min(4, max(1, len(params)))
    nrow = max(1, -(-len(params) // ncol))
    fig, axes = plt.subplots(
        nrow, ncol, figsize=(3.2 * ncol, 2.4 * nrow), squeeze=False, constrained_layout=True
    )
    for ax, (name, s) in zip(axes.ravel(), params.items(), strict=False):
        counts = np.asarray(s["rank_counts"])
        nb = counts.size
        edges = np.linspace(0, 1, nb + 1)
        lo, hi = stats.binom.ppf([0.025, 0.975], s["n"], 1.0 / nb)
        ax.axhspan(lo, hi, color="0.85", lw=0)
        ax.axhline(s["n"] / nb, color="0.5", lw=0.8)
        ax.bar(edges[:-1], counts, width=1.0 / nb, align="edge", color="C0", edgecolor="k", lw=0.4)
        ax.set_title(name, fontsize=8)
        ax.set_xlim(0, 1)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(params) :]:
        ax.axis("off")
    fig.supxlabel("posterior CDF at the truth (PIT)", fontsize=8)
    return _save(fig, out)
