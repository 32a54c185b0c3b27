"""Figures in the style of the paper (matplotlib, Agg backend): each as PNG and as PDF beside it.

Masses on axes are in 10¹⁴ M☉, positions in arcsec on the tangent plane (x west, y north).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..cosmology import LensGeometry  # noqa: E402
from ..estimators import CREDIBLE_LEVELS, weighted_quantile  # noqa: E402
from ..lensing import halos_from_truth, reduced_shear, total_kappa_gamma  # noqa: E402
from ..profiles import get_profile  # noqa: E402

CORNER_LEVELS = CREDIBLE_LEVELS


def shear_whiskers(
    truth: dict,
    geometry: LensGeometry,
    *,
    field_size: float = 200.0,
    z_source: float = 1.0,
    n_grid: int = 25,
    out: str | Path,
    title: str = "",
    result=None,
) -> Path:
    """The reduced-shear whisker map of the paper's Fig. 1: sticks of length ∝ |g| at arg(g)/2;
    with ``result`` (a fit), its posterior-mean positions with 68% intervals are marked."""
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
    _whiskers(ax, gx.ravel(), gy.ravel(), amp, ang, scale)
    for name, s in truth.items():
        mass = s[get_profile(s["profile"]).mass_param]  # the profile's own mass parameter
        ax.plot(
            s["x"],
            s["y"],
            "o",
            mfc="none",
            ms=14,
            mew=1.5,
            label=f"{name}: {s['profile']} M200 = {mass / 1e14:.3g}×10¹⁴ M☉",
        )
    _mark_fit(ax, result)
    _finish_whisker_map(
        fig, ax, half, scale, "|g|",
        title or f"reduced shear, z_lens={geometry.z_lens}, z_s={z_source}",
    )  # fmt: skip
    return _save(fig, out)


def _whiskers(ax, x, y, amp, ang, scale: float) -> None:
    ax.quiver(x, y, amp * np.cos(ang), amp * np.sin(ang), angles="xy", scale_units="xy",
              scale=1.0 / scale, headwidth=0, headlength=0, headaxislength=0, pivot="middle",
              width=0.004, color="k")  # fmt: skip


def _finish_whisker_map(fig, ax, half: float, scale: float, what: str, title: str) -> None:
    """Limits, labels, and the scale bar and legend outside the data (right of the map)."""
    ref = 0.1
    x0 = half * 1.12
    ax.plot([x0, x0 + ref * scale], [-half] * 2, "k-", lw=2, clip_on=False)
    ax.text(x0, -half * 0.93, f"{what} = {ref}", va="bottom", fontsize=8, clip_on=False)
    ax.set_xlim(-half * 1.05, half * 1.05)
    ax.set_ylim(-half * 1.05, half * 1.05)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    if hasattr(ax, "coords"):  # WCSAxes: RA/Dec labels on the sky
        ax.coords[0].set_axislabel("RA (ICRS)")
        ax.coords[1].set_axislabel("Dec (ICRS)")
    else:
        ax.set_xlabel("x [arcsec] (west →)")
        ax.set_ylabel("y [arcsec] (north ↑)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, borderaxespad=0.0)


def _tangent_wcs(ra: float, dec: float):
    """A TAN WCS whose pixel coordinates are bayeswl's (x west, y north) in arcsec: pixel
    (0, 0) at the tangent point, RA growing to the left as on the sky."""
    from astropy.wcs import WCS

    w = WCS(naxis=2)
    w.wcs.ctype = ["RA---TAN", "DEC--TAN"]
    w.wcs.crval = [ra, dec]
    w.wcs.crpix = [1.0, 1.0]  # FITS pixels are 1-based: matplotlib's pixel 0
    w.wcs.cdelt = [-1.0 / 3600.0, 1.0 / 3600.0]
    return w


def _mark_fit(ax, result) -> None:
    """Posterior-mean halo positions of a fit with their central 68% intervals."""
    if result is None:
        return
    from ..results import position_halos

    names = result.param_names
    for i, h in enumerate(position_halos(names)):
        jx, jy = names.index(f"{h}.x"), names.index(f"{h}.y")
        mx, my = result.estimates["mean"][jx], result.estimates["mean"][jy]
        (x0, x1), (y0, y1) = result.estimates["ci68"][jx], result.estimates["ci68"][jy]
        ax.errorbar(mx, my, xerr=[[mx - x0], [x1 - mx]], yerr=[[my - y0], [y1 - my]], fmt="+",
                    color=f"C{i + 3}", ms=10, mew=1.5, capsize=3,
                    label=f"{h}: posterior mean, 68%")  # fmt: skip


#: galaxies per cell the observed-shape map aims at (its cells grow for sparse catalogues)
GALAXIES_PER_CELL = 25


def observed_shear_map(
    table, *, out: str | Path, n_grid: int | None = None, result=None, title: str = ""
) -> Path:
    """Whiskers of the mean observed shape ⟨χ⟩/2 (≈ g for χ-type shapes) in square cells, for a
    catalogue without a known truth (a survey field); with ``result``, its fitted positions.

    ``n_grid`` cells a side (default: about :data:`GALAXIES_PER_CELL` galaxies a cell, 4 to
    16); axes in RA/Dec (a TAN WCS about the tangent point) for a survey catalogue."""
    x, y = np.asarray(table["x"], float), np.asarray(table["y"], float)
    if n_grid is None:
        n_grid = int(np.clip(np.sqrt(len(x) / GALAXIES_PER_CELL), 4, 16))
    e = np.asarray(table["e1"], float) + 1j * np.asarray(table["e2"], float)
    half = float(max(np.max(np.abs(x)), np.max(np.abs(y))))
    edges = np.linspace(-half, half, n_grid + 1)
    ix = np.clip(np.searchsorted(edges, x) - 1, 0, n_grid - 1)
    iy = np.clip(np.searchsorted(edges, y) - 1, 0, n_grid - 1)
    cell = iy * n_grid + ix
    count = np.bincount(cell, minlength=n_grid * n_grid)
    mean_e = (np.bincount(cell, e.real, n_grid * n_grid)
              + 1j * np.bincount(cell, e.imag, n_grid * n_grid)) / np.maximum(count, 1)  # fmt: skip
    centres = 0.5 * (edges[1:] + edges[:-1])
    gx, gy = np.meshgrid(centres, centres)
    g = np.where(count > 0, mean_e / 2.0, 0.0)
    amp, ang = np.abs(g), 0.5 * np.angle(g)
    scale = 0.8 * (edges[1] - edges[0]) / max(np.percentile(amp, 95), 1e-12)
    fig = plt.figure(figsize=(7.4, 6))
    if "centre_ra" in table.meta and "centre_dec" in table.meta:
        wcs = _tangent_wcs(float(table.meta["centre_ra"]), float(table.meta["centre_dec"]))
        ax = fig.add_subplot(projection=wcs)
    else:
        ax = fig.add_subplot()
    _whiskers(ax, gx.ravel(), gy.ravel(), amp, ang, scale)
    _mark_fit(ax, result)
    cell = edges[1] - edges[0]
    _finish_whisker_map(
        fig, ax, half, scale, "<χ>/2",
        f"{title}: mean observed shape in {n_grid}×{n_grid} cells of {cell:.0f}″ "
        f"({len(x)} galaxies, ~{len(x) / n_grid**2:.0f} a cell)",
    )  # fmt: skip
    return _save(fig, out)


_EST_STYLE = {
    "ml": ("o", "C0"),
    "ml_polished": ("D", "C4"),
    "map": ("s", "C1"),
    "mean": ("^", "C2"),
    "median": ("v", "C3"),
}


def _save(fig, out: Path) -> Path:
    """Save ``fig`` as ``out`` (PNG) and as a PDF beside it (vector, for a paper)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    fig.savefig(out.with_suffix(".pdf"), bbox_inches="tight")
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
            cfgs = sorted({c for p in t for c in p["per_config"]})
            for k, c in enumerate(cfgs):  # each configuration, faint, spread about the point
                off = dx + (k - (len(cfgs) - 1) / 2) * abs(dx) * 0.25
                cy = [p["per_config"].get(c, {}).get("mean", np.nan) for p in t]
                ce = [p["per_config"].get(c, {}).get("err", np.nan) for p in t]
                ax.errorbar(x + off, cy, yerr=ce, fmt=mk, color=col, ms=2.5, alpha=0.35,
                            elinewidth=0.6, capsize=0)  # fmt: skip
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


def bayes_factor_figure(comparison: dict, xvar: str, out: Path, *, threshold: float) -> Path:
    """ln B per catalogue; dashed: ±``threshold``, the report's detection level."""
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
    for level in (threshold, -threshold):
        ax.axhline(level, color="0.4", lw=0.8, ls="--")
    ax.text(1.0, threshold, f" ln B = ±{threshold:g}", transform=ax.get_yaxis_transform(),
            fontsize=7, va="center", color="0.3")  # fmt: skip
    ax.set_xlabel("main M200 [10¹⁴ M☉]" if xvar == "mass" else "configuration")
    ax.set_ylabel("ln Bayes factor")
    ax.legend(fontsize=7)
    return _save(fig, out)


def forecast_figure(forecast: dict, xvar: str, out: Path) -> Path:
    """Fig. 10: error in the mean against the number of clusters, with the bulleticity lines."""
    fig, ax = plt.subplots(figsize=(6, 4.2))
    n = np.asarray(forecast["N"])
    for i, p in enumerate(forecast["per_x"]):
        lab = f"{p['x'] / 1e14:.3g}×10¹⁴ M☉" if xvar == "mass" else str(p["x"])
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


def display_scale(name: str) -> tuple[float, str]:
    """Divisor and axis label of a parameter ``halo.param``: masses in 10¹⁴ M☉, positions in
    arcsec, angles in degrees (units from the profiles' own tables)."""
    from ..profiles import parameter_units

    unit = parameter_units().get(name.split(".")[-1], "")
    if unit == "solMass":
        return 1e14, f"{name} [10¹⁴ M☉]"
    return 1.0, f"{name} [{unit}]" if unit else name


def credible_levels(density: np.ndarray, probabilities=CORNER_LEVELS) -> list[float]:
    """Density thresholds enclosing ``probabilities`` of the mass of a binned density (highest
    density first): the contour levels of the 68% and 95% highest-posterior-density regions."""
    flat = np.sort(np.asarray(density, float).ravel())[::-1]
    cum = np.cumsum(flat) / flat.sum()
    return [float(flat[min(np.searchsorted(cum, p), flat.size - 1)]) for p in probabilities]


def _corner_range(d: np.ndarray, w: np.ndarray, t: float) -> tuple[float, float]:
    """A corner panel's axis range: the central 99.6% of the weighted samples, widened to keep
    the truth (where known) in view, however far out."""
    lo, hi = weighted_quantile(d, w, [0.002, 0.998])
    if np.isfinite(t):
        pad = 0.05 * (max(hi, t) - min(lo, t))
        lo, hi = min(lo, t - pad), max(hi, t + pad)
    return float(lo), float(hi)


def _corner_marginal(ax, d: np.ndarray, w: np.ndarray, bins: int, rng, t: float) -> None:
    """A diagonal panel: the weighted histogram, its 16/50/84% quantiles dashed, the truth."""
    ax.hist(d, bins=bins, range=rng, weights=w, histtype="step", color="k")
    for q in weighted_quantile(d, w, [0.16, 0.5, 0.84]):
        ax.axvline(q, color="0.4", ls="--", lw=0.8)
    ax.set_yticks([])
    if np.isfinite(t):
        ax.axvline(t, color="C3", lw=1)


def _corner_pair(ax, data, w: np.ndarray, bins: int, ranges, truth) -> None:
    """A panel below the diagonal: the 68% and 95% highest-density regions of the pair
    ``data`` = (horizontal, vertical), its 2-D histogram smoothed by one bin; the truth."""
    from scipy.ndimage import gaussian_filter

    (dx, dy), (tx, ty) = data, truth
    h, xe, ye = np.histogram2d(dx, dy, bins=bins, weights=w, range=list(ranges))
    h = gaussian_filter(h, 1.0)
    levels = sorted(set(credible_levels(h)))
    if len(levels) == 2 and levels[0] < levels[1] < h.max():
        xc, yc = 0.5 * (xe[1:] + xe[:-1]), 0.5 * (ye[1:] + ye[:-1])
        ax.contourf(xc, yc, h.T, levels=[*levels, h.max()], colors=["C0"], alpha=0.25)
        ax.contour(xc, yc, h.T, levels=levels, colors=["C0"], linewidths=[0.8, 1.2])
    if np.isfinite(tx):
        ax.axvline(tx, color="C3", lw=1)
    if np.isfinite(ty):
        ax.axhline(ty, color="C3", lw=1)
    if np.isfinite(tx) and np.isfinite(ty):
        ax.plot(tx, ty, "s", color="C3", ms=3)
    ax.set_ylim(ranges[1])


def corner_figure(
    res, out: Path, *, var_names: list[str] | None = None, bins: int | None = None
) -> Path:
    """Corner plot of one fit from its weighted samples: marginal histograms on the diagonal,
    68% and 95% highest-density contours below it (2-D histograms smoothed by a Gaussian of
    one bin, as corner.py does), the truth (where known) as lines, masses in 10¹⁴ M☉.

    ``bins`` per axis (default: √ESS / 2 of the weights, 12 to 40, so contours of a few hundred
    effective samples stay whole instead of breaking into speckles)."""
    names = var_names or list(res.param_names)
    idx = [res.param_names.index(n) for n in names]
    w = res.weights()
    if bins is None:
        ess = 1.0 / float(np.sum(w**2)) if np.sum(w) > 0 else 1.0
        bins = int(np.clip(np.sqrt(ess) / 2.0, 12, 40))
    scales = [display_scale(n) for n in names]
    data = [res.samples["params"][:, j] / scales[k][0] for k, j in enumerate(idx)]
    truth = [res.truth[j] / scales[k][0] for k, j in enumerate(idx)]
    ranges = [_corner_range(d, w, t) for d, t in zip(data, truth, strict=True)]
    n = len(names)
    fig, axes = plt.subplots(n, n, figsize=(1.9 * n + 1, 1.9 * n + 1), squeeze=False)
    for i in range(n):
        for k in range(n):
            ax = axes[i, k]
            if k > i:
                ax.axis("off")
                continue
            if i == k:
                _corner_marginal(ax, data[i], w, bins, ranges[i], truth[i])
            else:
                _corner_pair(ax, (data[k], data[i]), w, bins, (ranges[k], ranges[i]),
                             (truth[k], truth[i]))  # fmt: skip
            ax.set_xlim(ranges[k])
            ax.tick_params(labelsize=6)
            if i == n - 1:
                ax.set_xlabel(scales[k][1], fontsize=7)
            else:
                ax.set_xticklabels([])
            if k == 0 and i > 0:
                ax.set_ylabel(scales[i][1], fontsize=7)
            elif k > 0:
                ax.set_yticklabels([])
    fig.subplots_adjust(top=0.95, hspace=0.08, wspace=0.08)
    has_truth = any(np.isfinite(t) for t in truth)
    fig.suptitle(
        f"{res.attrs.get('model_name', '')}: 68% and 95% credible regions; "
        + ("truth in red; " if has_truth else "")
        + "dashed: 16/50/84% quantiles",
        fontsize=9,
    )
    return _save(fig, out)


def shear_profile_figure(profile: dict, out: Path, *, title: str = "") -> Path:
    """⟨g_t⟩ and ⟨g_×⟩ in radial bins about the profile's centre, with their errors, and the
    fitted model's ⟨g_t⟩ over the same galaxies (:mod:`bayeswl.shear_profile`)."""
    bins = profile["bins"]
    r = np.array([b["r_mean"] for b in bins])
    fig, ax = plt.subplots(figsize=(5.2, 3.6), constrained_layout=True)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.errorbar(r, [b["g_t"] for b in bins], [b["g_t_err"] for b in bins], fmt="o", color="C0",
                ms=4, capsize=2, label=r"$\langle g_t \rangle$ (tangential)")  # fmt: skip
    gx, gx_err = [b["g_x"] for b in bins], [b["g_x_err"] for b in bins]
    ax.errorbar(r * 1.03, gx, gx_err, fmt="s", color="C1", ms=3, capsize=2,
                label=r"$\langle g_\times \rangle$ (cross)")  # fmt: skip
    if bins and "model_g_t_68" in bins[0]:
        lo, hi = zip(*(b["model_g_t_68"] for b in bins), strict=True)
        ax.fill_between(r, lo, hi, color="0.8", lw=0, label="model, 68% of the posterior")
    if bins and "model_g_t" in bins[0]:
        ax.plot(r, [b["model_g_t"] for b in bins], "-", color="k", lw=1.2,
                label="model at the ML point")  # fmt: skip
    ax.set_xscale("log")
    ax.set_xlabel("distance from the centre [arcsec]")
    ax.set_ylabel("reduced shear")
    x0, y0 = profile["centre"]
    ax.set_title(title or f"shear profile about ({x0:+.1f}, {y0:+.1f})″", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return _save(fig, out)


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


def bulleticity_figure(rows: list[dict], ml_stack: dict, out: Path) -> Path:
    """b_r and b_t [arcsec] (ML) of every sub-halo with their errors, and the stacked
    inverse-variance means' 1σ bands (``ml_stack``: :func:`bayeswl.analysis.bulleticity.stack`)."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for j, comp in enumerate(("b_r", "b_t") if rows else ()):
        y = [r["ml"][comp] for r in rows]
        e = [r[f"sigma_{comp}"] for r in rows]
        ax.errorbar(range(len(rows)), y, yerr=e, fmt="os"[j], ms=3, capsize=2, color=f"C{j}",
                    alpha=0.7, label=comp)  # fmt: skip
        s = ml_stack[comp]
        ax.axhspan(s["weighted"] - s["weighted_err"], s["weighted"] + s["weighted_err"],
                   color=f"C{j}", alpha=0.2)  # fmt: skip
    ax.axhline(0, color="k", lw=0.8)
    ax.set(xlabel="sub-halo", ylabel="b = gas − DM [arcsec]")
    if rows:
        ax.legend()
    return _save(fig, out)
