"""The sections of a study report, each a function of (analysis, report dict, figures, arviz
summary) returning (kind, payload) blocks that :mod:`.writers` turns into pages; the arviz tables
and the settings table that the single-fit report shares."""

from __future__ import annotations

import json
import math
from pathlib import Path

from .. import __version__
from ..analysis.bias import MIN_REALISATIONS_FOR_WEIGHTS
from ..analysis.study_numbers import DETECTION_LN_B, DIRECTIONS
from ..estimators import CREDIBLE_LEVELS, ESTIMATORS

CORNER_CAPTION = (
    "Corner plot of the posterior (weighted samples): 68% and 95% highest-density regions, "
    "truth in red, masses in 10¹⁴ M☉."
)
#: the same, for a fit without a known truth (real data)
CORNER_CAPTION_NO_TRUTH = (
    "Corner plot of the posterior (weighted samples): 68% and 95% highest-density regions, "
    "dashed lines at the 16/50/84% quantiles, masses in 10¹⁴ M☉."
)


def _fmt(v, nd=2, sign=True):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if not isinstance(v, float):
        return str(v)
    return f"{v:+.{nd}f}" if sign else f"{v:.{nd}f}"


def _pm(v, e, nd=2):
    return f"{_fmt(v, nd)} ± {_fmt(e, nd, sign=False)}"


def _xlabel(a, x):
    """A grid value as the tables show it: masses in 10¹⁴ M☉ (the column says so)."""
    return f"{x / 1e14:.3g}" if a["x_axis"] == "mass" else str(x)


def _xhead(a) -> str:
    return "main M200 [10¹⁴ M☉]" if a["x_axis"] == "mass" else a["x_axis"]


def arviz_summaries(res) -> list[tuple[float, object]]:
    """arviz's summary of a fit at each credible level of bayeswl (central intervals)."""
    import arviz as az

    dt = res.to_arviz(seed=0)
    return [(p, az.summary(dt, kind="stats", ci_prob=p, ci_kind="eti")) for p in CREDIBLE_LEVELS]


def arviz_table_blocks(summaries) -> list[tuple]:
    """One report table per arviz summary of :func:`arviz_summaries`."""
    return [
        (
            "table",
            (
                f"arviz summary, central {round(p * 100)}% intervals (equal-weight resample "
                "of the size of the effective sample; physical units)",
                ["parameter", *s.columns],
                [[idx, *(f"{v:.4g}" for v in s.loc[idx])] for idx in s.index],
            ),
        )  # fmt: skip
        for p, s in summaries
    ]


def settings_rows(results: list, extra: list[tuple[str, str]] = ()) -> list[tuple[str, str]]:
    """What fits rest on, as (setting, value) rows: likelihood form and settings, sampler
    settings, seeds, catalogue, and the versions of bayeswl and of the libraries it used
    (``results``: one FitResult per model, or one)."""
    import arviz
    import astropy
    import scipy

    rows: list[tuple[str, str]] = list(extra)
    for res in results:
        name = res.attrs.get("model_name", "")
        model = res.model_fields()
        like = model.get("likelihood") or {}
        sampler = json.loads(res.provenance.get("sampler_json", "{}") or "{}")
        rows.append((f"{name}: likelihood", f"form {res.attrs.get('likelihood_form', '?')}, " +
                     ", ".join(f"{k} {v}" for k, v in like.items()
                               if k != "form" and v not in (None, [], ()))))  # fmt: skip
        keys = ("method", "nlive", "bound", "sample", "walks", "slices", "dlogz", "seed")
        used = ", ".join(f"{k} {sampler[k]}" for k in keys if sampler.get(k) is not None)
        rows.append((f"{name}: sampler (dynesty)", used))
    first = results[0]
    prov = first.provenance
    if prov.get("catalogue_path"):
        rows.append(("catalogue", f"{prov['catalogue_path']} (sha256 "
                     f"{str(prov.get('catalogue_sha256', ''))[:12]}…)"))  # fmt: skip
    rows.append(("versions (fit)", f"bayeswl {prov.get('bayeswl_version')}, dynesty "
                 f"{prov.get('dynesty_version')}, numpy {prov.get('numpy_version')}"))  # fmt: skip
    rows.append(("versions (report)", f"bayeswl {__version__}, arviz {arviz.__version__}, "
                 f"astropy {astropy.__version__}, scipy {scipy.__version__}"))  # fmt: skip
    return rows


def report_blocks(a, report, figs, summ) -> list[tuple]:
    """The report as (kind, payload) blocks, one section function after another."""
    return [blk for section in SECTIONS for blk in section(a, report, figs, summ)]


def _intro_section(a, report, figs, summ) -> list[tuple]:
    """Title and what the report rests on."""
    st = report["status"]
    return [
        ("h1", f"bayeswl report: {Path(report['run_dir']).name}"),
        (
            "p",
            f"{st['done']}/{st['total']} tasks done, {st['failed']} failed. "
            f"Models: {', '.join(a['models'])}; positions from "
            f"{a['primary_model']}. Configurations: {', '.join(a['configs'])}. "
            f"Median {a['ncall_median']:.0f} likelihood calls and "
            f"{a['cpu_s_median']:.1f} CPU-s per fit. {_polish_sentence(a['polish'])}",
        ),
    ]


def _polish_sentence(pol: dict) -> str:
    """One sentence on the ML polish's convergence (analysis ``polish``)."""
    if not pol["recorded"]:
        return "The result files do not record whether the ML polish converged."
    s = f"The ML polish converged in {pol['converged']} of {pol['recorded']} fits"
    if pol["not_recorded"]:
        s += f" ({pol['not_recorded']} older result files do not record it)"
    failed = pol["not_converged_keys"]
    if pol["converged"] < pol["recorded"]:
        more = pol["recorded"] - pol["converged"] - len(failed)
        s += "; not in " + ", ".join(failed) + (f" and {more} more" if more else "")
        s += " (their ml_polished estimate may be short of the maximum)"
    return s + "."


def _settings_section(a, report, figs, summ) -> list[tuple]:
    """Sampler and likelihood settings, realisations, seeds, versions."""
    return [
        ("h2", "Settings"),
        (
            "table",
            (
                "what the numbers below rest on",
                ["setting", "value"],
                [list(r) for r in report["settings"]],
            ),
        ),  # fmt: skip
    ]


def _p(v) -> str:
    return "–" if v is None else f"{v:.3f}"


def _delta_section(a, report, figs, summ) -> list[tuple]:
    """Position bias δ per halo: per configuration first, then combined, with its figures."""
    b: list[tuple] = [("h2", "Position bias δ (maximum likelihood)")]
    b.append(
        (
            "p",
            "Per configuration: the mean of r_meas − r_true over realisations and its error in "
            "the mean, radial (positive away from the cluster) and tangential. Combined: δ = "
            "⟨per-configuration means⟩, plain and inverse-variance weighted (weights only where "
            f"every configuration rests on ≥ {MIN_REALISATIONS_FOR_WEIGHTS} realisations, "
            "otherwise the plain mean); 'agree p': the χ² test that the configurations share "
            "one δ.",
        )
    )
    b += _disagreement_warning(a)
    for h in a["halos"]:
        b += _delta_tables(a, h)
    b.append(
        (
            "img",
            (
                "delta_ml.png",
                "δ against mass (or configuration), as the paper's Figs 3-9; small markers: "
                "each configuration; dashed: the constant-bias fit and its 1σ band.",
            ),
        )
    )
    b.append(("img", ("delta_mean.png", "The same with the posterior-mean estimator.")))
    return b


def _disagreement_warning(a) -> list[tuple]:
    """A warning paragraph where configurations disagree beyond 3σ in δ (none otherwise)."""
    b: list[tuple] = []
    dis = a.get("disagreeing_configurations") or []
    if dis:
        parts = []
        for d in dis:
            cfgs = ", ".join(f"{c} {_pm(v['mean'], v['err'])}″" for c, v in d["per_config"].items())
            where = f"{_xhead(a)} = {_xlabel(a, d['x'])}"
            parts.append(f"{d['halo']} {d['direction']} at {where} (p = {d['p']:.1e}: {cfgs})")
        b.append(
            (
                "p",
                "WARNING: the configurations disagree beyond 3σ, so the combined δ "
                "hides a configuration-dependent bias: " + "; ".join(parts) + ".",
            )
        )
    return b


def _delta_tables(a, h: str) -> list[tuple]:
    """Halo ``h``'s δ tables: per configuration, then combined over configurations."""
    b: list[tuple] = []
    rad, tan = a["delta"][h]["ml"]["radial"], a["delta"][h]["ml"]["tangential"]
    rows = [
        [_xlabel(a, p["x"]), c, v["n"], _pm(v["mean"], v["err"]),
         _pm(t["per_config"][c]["mean"], t["per_config"][c]["err"])]
        for p, t in zip(rad, tan, strict=True)
        for c, v in p["per_config"].items()
    ]  # fmt: skip
    b.append(
        (
            "table",
            (
                f"{h}: per configuration [arcsec]",
                [_xhead(a), "configuration", "n", "radial", "tangential"],
                rows,
            ),
        )
    )
    rows = [
        [_xlabel(a, p["x"]), p["n"], _pm(p["plain"], p["plain_err"]),
         _pm(p["weighted"], p["weighted_err"]), _pm(t["weighted"], t["weighted_err"]),
         p["weighting"], f"{_p(p['agreement_p'])} / {_p(t['agreement_p'])}"]
        for p, t in zip(rad, tan, strict=True)
    ]  # fmt: skip
    b.append(
        (
            "table",
            (
                f"{h}: combined over configurations [arcsec]",
                [_xhead(a), "n", "radial (plain)", "radial (combined)",
                 "tangential (combined)", "weighting", "agree p (rad / tan)"],
                rows,
            ),
        )
    )  # fmt: skip
    return b


def _bias_fit_section(a, report, figs, summ) -> list[tuple]:
    """Constant vs mass-dependent bias fits, with their evidences."""
    b: list[tuple] = []
    if "bias_fits" in a:
        b.append(("h2", "Constant vs mass-dependent bias"))
        rows = []
        for h in a["halos"]:
            for d in DIRECTIONS:
                f = a["bias_fits"][h]["ml"][d]
                if "constant" not in f:
                    continue
                rows.append(
                    [
                        h,
                        d,
                        f"{_fmt(f['constant']['a'])} ± {f['constant']['a_err']:.2f}",
                        f"{f['constant']['reduced_chi2']:.2f}",
                        f"{_fmt(f['linear']['b'], 3)} ± {f['linear']['b_err']:.3f}",
                        f"{f['linear']['reduced_chi2']:.2f}",
                        f"{f['delta_chi2']:.2f} (p={f['p_value_slope']:.2f})",
                        f"{f['ln_B_constant_vs_linear']:+.2f}",
                        f["preferred"],
                    ]
                )
        b.append(
            (
                "table",
                (
                    "weighted fits δ = a and δ = a + b (m − m̄), m in 10¹⁴ M☉; "
                    "ln B from Gaussian priors a ~ N(0, 2″²), b ~ N(0, (2″/Δm)²)",
                    [
                        "halo",
                        "direction",
                        "a (constant) [″]",
                        "χ²_red",
                        "b [″/10¹⁴ M☉]",
                        "χ²_red (linear)",
                        "Δχ²",
                        "ln B (const/lin)",
                        "preferred",
                    ],
                    rows,
                ),
            )
        )
    return b


def _estimator_section(a, report, figs, summ) -> list[tuple]:
    """Bias and scatter of every estimator."""
    b: list[tuple] = []
    b.append(("h2", "Estimators"))
    rows = []
    for h in a["halos"]:
        for e in ESTIMATORS:
            r, t = (a["estimators"][h][e][d] for d in DIRECTIONS)
            rows.append(
                [
                    h,
                    e,
                    _pm(r["bias"], r["bias_err"]),
                    _fmt(r["scatter"], sign=False),
                    _pm(t["bias"], t["bias_err"]),
                    _fmt(t["scatter"], sign=False),
                ]
            )
    b.append(
        (
            "table",
            (
                "bias and scatter of each estimator over every task [arcsec]",
                [
                    "halo",
                    "estimator",
                    "radial bias",
                    "radial scatter",
                    "tangential bias",
                    "tangential scatter",
                ],
                rows,
            ),
        )
    )
    b.append(("img", ("estimators.png", "Bias of the ML, MAP, mean and median estimators.")))
    return b


def _calibration_section(a, report, figs, summ) -> list[tuple]:
    """Coverage of the 68/95% intervals of the positions."""
    b: list[tuple] = []
    b.append(("h2", "Calibration"))
    rows = [
        [
            h,
            d,
            f"{c['68']['fraction']:.2f} ± {c['68']['error']:.2f}",
            f"{c['95']['fraction']:.2f} ± {c['95']['error']:.2f}",
            c["68"]["n"],
        ]
        for h in a["halos"]
        for d, c in a["calibration"][h].items()
    ]
    b.append(
        (
            "table",
            (
                "fraction of realisations whose truth lies inside the central 68% and 95% "
                "credible intervals (nominal 0.68 and 0.95)",
                ["halo", "component", "68%", "95%", "n"],
                rows,
            ),
        )
    )
    return b


def _comparison_section(a, report, figs, summ) -> list[tuple]:
    """Bayes factors: profile comparison, sub-halo detection."""
    b: list[tuple] = []
    if a["profile_comparison"]:
        b.append(("h2", "Model comparison"))
        rows = []
        for name, c in a["profile_comparison"].items():
            extra = c.get("fraction_preferring_true_profile")
            rows.append(
                [
                    f"{c['A']} vs {name}",
                    c["kind"],
                    c["n"],
                    f"{c['mean_ln_B']:+.2f}",
                    f"{c['fraction_favouring_A']:.2f}",
                    "–" if extra is None else f"{extra:.2f}",
                ]
            )
        b.append(
            (
                "table",
                (
                    "per-catalogue Bayes factors",
                    [
                        "comparison",
                        "kind",
                        "catalogues",
                        "mean ln B",
                        "fraction favouring A",
                        "fraction preferring true profile",
                    ],
                    rows,
                ),
            )
        )
        for c in a["profile_comparison"].values():
            if c["kind"] == "sub-halo vs none":
                rows = [
                    [
                        _xlabel(a, p["x"]),
                        p["n"],
                        f"{p['mean_ln_B']:+.2f}",
                        f"{p['detection_rate']:.2f}",
                    ]
                    for p in c["by_x"]
                ]
                b.append(
                    (
                        "table",
                        (
                            f"sub-halo detection rate (ln B > "
                            f"{c['detection_threshold_ln_B']}) against {a['x_axis']}",
                            [_xhead(a), "n", "mean ln B", "detection rate"],
                            rows,
                        ),
                    )
                )
        b.append(
            (
                "img",
                (
                    "bayes_factors.png",
                    f"ln B per catalogue against mass; dashed: "
                    f"ln B = ±{DETECTION_LN_B:g}, the detection level.",
                ),
            )
        )
    return b


def _forecast_section(a, report, figs, summ) -> list[tuple]:
    """The sample-size forecast for a bulleticity detection."""
    b: list[tuple] = []
    if a["forecast"].get("per_x"):
        f = a["forecast"]
        b.append(("h2", "How many clusters a bulleticity detection needs"))
        rows = [
            [
                _xlabel(a, p["x"]),
                f"{p['sigma_single']:.2f}",
                p["clusters_for_3sigma"]["z=0.6"],
                p["clusters_for_3sigma"]["z=0.3"],
            ]
            for p in f["per_x"]
        ]
        b.append(
            (
                "table",
                (
                    f"N for a 3σ detection: σ = scatter of the {f['halo']} ML radial "
                    "offset, 0.7″ cosmic-shear scatter added in quadrature",
                    [_xhead(a), "σ single [″]", "N (2″, z=0.6)", "N (3.5″, z=0.3)"],
                    rows,
                ),
            )
        )
        b.append(("img", ("forecast.png", "Error in the mean against N (the paper's Fig. 10).")))
    return b


def _one_fit_section(a, report, figs, summ) -> list[tuple]:
    """One fit in detail: posterior figures and the arviz summary."""
    b: list[tuple] = []
    b.append(("h2", f"One fit: {report['first_fit']['key']}"))
    b.append(
        (
            "img",
            (
                "posterior_positions.png",
                "Radial and tangential position posteriors; ML "
                "solid, truth dotted (the paper's Fig. 2).",
            ),
        )
    )
    b.append(("img", ("corner.png", CORNER_CAPTION)))
    return b + arviz_table_blocks(summ)


def _sbc_section(a, report, figs, summ) -> list[tuple]:
    """Simulation-based calibration: coverage at 50/68/95% and rank uniformity per parameter."""
    sbc = a["sbc"]
    if not sbc["parameters"]:
        return []
    if sbc["prior_draws"]:
        note = (
            "Every truth was drawn from the fitted prior (simulation-based calibration): the "
            "PIT of a calibrated posterior is uniform and each central interval covers its "
            "nominal fraction, within the binomial errors shown (1σ Wilson)."
        )
    else:
        note = (
            "The truths are fixed by the study and the priors centred on them, so this is not "
            "simulation-based calibration: prior-dominated parameters (concentrations, masses "
            "of undetected halos) over-cover by construction; read it for the well-measured "
            "positions only."
        )
    rows = []
    for name, s in sbc["parameters"].items():
        if not s.get("n"):
            continue
        cells = [
            f"{s[k]['fraction']:.2f} ± {s[k]['error']:.2f}"
            for k in ("coverage_50", "coverage_68", "coverage_95")
        ]
        p = s["chi2_uniform_p"]
        rows.append([name, s["n"], *cells, f"{s['ks_uniform_p']:.3f}",
                     "—" if p is None else f"{p:.3f}"])  # fmt: skip
    return [
        ("h2", "Simulation-based calibration (rank statistics)"),
        ("p", note),
        (
            "table",
            (
                "coverage of the central 50/68/95% credible intervals and uniformity of the "
                "posterior CDF at the truth (KS and χ² p-values of the rank histogram)",
                ["parameter", "n", "50%", "68%", "95%", "KS p", "χ² p"],
                rows,
            ),
        ),
        ("img", ("sbc_ranks.png", "Rank (PIT) histograms; grey: 95% band of a flat histogram.")),
        *_sbc_verdict_blocks(sbc),
    ]


def _sbc_verdict_blocks(sbc) -> list[tuple]:
    """The acceptance of a calibration run (bayeswl.analysis.calibration.sbc_verdict): the mean
    coverage over parameters, the position variance ratios, pass or the failures."""
    v = sbc.get("verdict")
    if not sbc["prior_draws"] or not v:
        return []
    rows = [[f"mean {lv}% coverage over parameters", f"{c['fraction']:.3f} ± {c['error']:.3f}",
             f"{c['pull']:+.1f}σ"] for lv, c in v["mean_coverage"].items()]  # fmt: skip
    rows += [[f"{n}: E[posterior variance] / E[(mean − truth)²]",
              f"{r['ratio']:.3f} ± {r['error']:.3f}", "0.85–1.15"]
             for n, r in v["variance_ratios"].items()]  # fmt: skip
    verdict = "passes" if v["passes"] else "fails: " + "; ".join(v["failures"])
    return [
        ("table", ("the calibration criteria (docs/calibration.md): every coverage and the mean "
                   "over parameters within 2σ (the mean's error bootstrapped over fits), "
                   "position variance ratios within 0.85–1.15",
                   ["criterion", "value", "pull or band"], rows)),
        ("p", f"This calibration run {verdict}."),
    ]  # fmt: skip


#: the report, section by section: each a function of (analysis, report dict, figures, arviz
#: summary) returning (kind, payload) blocks: h, p, table (header, rows), img (name, caption)
SECTIONS = (
    _intro_section,
    _settings_section,
    _delta_section,
    _bias_fit_section,
    _estimator_section,
    _calibration_section,
    _sbc_section,
    _comparison_section,
    _forecast_section,
    _one_fit_section,
)
