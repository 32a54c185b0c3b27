"""``bayeswl report RESULT.h5 --out DIR``: the report of one fit (a survey field, a cluster).

Sections: what the fit rests on (catalogue, likelihood, sampler settings, seeds, versions), the
evidence, every parameter's estimates and credible intervals in display units (masses in
10¹⁴ M☉), the halo positions on the sky when the catalogue was one, a corner plot, and the arviz
summary. Written as report.md, report.html and report.json, figures as PNG and PDF.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..analysis.modes import posterior_modes
from ..catalogue import plain
from ..results import FitResult, load_result
from . import figures
from .sections import (
    CORNER_CAPTION,
    CORNER_CAPTION_NO_TRUTH,
    arviz_summaries,
    arviz_table_blocks,
    settings_rows,
)
from .writers import html_page, markdown_page


def build_fit_report(result_path: Path, out: Path) -> dict[str, Path]:
    """Write the report of the fit in ``result_path`` under ``out``; return the three files."""
    res = load_result(result_path)
    out.mkdir(parents=True, exist_ok=True)
    figures.corner_figure(res, out / "corner.png")
    figs = {"corner": "corner.png"}
    profile = json.loads(res.attrs.get("shear_profile_json") or "null")
    if profile and profile["bins"]:
        figures.shear_profile_figure(profile, out / "shear_profile.png")
        figs["shear_profile"] = "shear_profile.png"
    summaries = arviz_summaries(res)
    report = {
        "result": str(result_path),
        "model": res.attrs.get("model_name"),
        "logz": res.logz,
        "logzerr": res.logzerr,
        "vs_no_lens": _detection(res),
        "warnings": json.loads(res.attrs.get("warnings_json") or "[]"),
        "settings": dict(settings_rows([res], _data_rows(res))),
        "parameters": _parameter_table(res),
        "sky": _sky_rows(res),
        "shear_profile": profile,
        "arviz_summary": {f"{int(p * 100)}": json.loads(s.to_json()) for p, s in summaries},
        "figures": figs,
    }
    report = plain(report, nonfinite_to_none=True)
    (out / "report.json").write_text(json.dumps(report, indent=1))
    blocks = _blocks(res, report, summaries)
    (out / "report.md").write_text(markdown_page(blocks))
    (out / "report.html").write_text(html_page(blocks))
    return {"md": out / "report.md", "html": out / "report.html", "json": out / "report.json"}


def _detection(res: FitResult) -> dict | None:
    if "ln_b_vs_no_lens" not in res.attrs:
        return None
    from ..analysis.evidence import wording

    ln_b = float(res.attrs["ln_b_vs_no_lens"])
    return {"ln_b": ln_b, "logz_no_lens": float(res.attrs["logz_no_lens"]), **wording(ln_b)}


def _data_rows(res: FitResult) -> list[tuple[str, str]]:
    """Settings that changed a number, from the data side: the lens redshift and where it came
    from, the shape convention and e2 sign, the shape errors used, calibration, dropped rows."""
    data = json.loads(res.provenance.get("data_json") or "{}")
    model = res.model_fields()
    rows = [("lens redshift z_lens", f"{model.get('z_lens')} (from "
             f"{data.get('z_lens_source') or 'the model file'})")]  # fmt: skip
    cmap = data.get("column_map")
    if cmap:
        conv = cmap.get("ellipticity", "chi")
        rows.append(("shapes", f"{conv} in the catalogue (fitted in {conv}: σ_int and the "
                     f"errors in {conv}), e2 sign {cmap.get('e2_sign', 1):+d}, columns e1 = "
                     f"{cmap.get('e1')}, e2 = {cmap.get('e2')}"))  # fmt: skip
    used = res.attrs.get("shape_errors")
    if used:
        like = model.get("likelihood") or {}
        rows.append(("shape errors", {
            "sigma_total": "per-galaxy σ_total = 1/√w from the weights"
            + (f" ({cmap['weight']})" if cmap and cmap.get("weight") else "")
            + f": measurement noise √(σ_total² − σ_int²) with σ_int = {like.get('sigma_int')} "
            "(exact form; option 7: σ_total replaces σ_int)",
            "sigma_e": f"per-galaxy σ_e (measurement noise) with σ_int = {like.get('sigma_int')}",
            "model": f"σ_int = {like.get('sigma_int')}, sigma_shape = {like.get('sigma_shape')}",
        }.get(used, used)))  # fmt: skip
    if data.get("calibration"):
        rows.append(("survey calibration", ", ".join(f"{k} {v:.4g}" for k, v in
                                                     data["calibration"].items())))  # fmt: skip
    dropped = data.get("dropped") or {}
    if dropped or data.get("bad_z") or data.get("n_unmeasurable"):
        parts = [f"{n} {k.replace('_', ' ')}" for k, n in dropped.items() if n]
        if data.get("bad_z"):
            parts.append(f"{data['bad_z']} without a usable z")
        if data.get("n_unmeasurable"):
            parts.append(f"{data['n_unmeasurable']} unmeasurable (|e| >= 1, simulated)")
        rows.append(("rows left out", ", ".join(parts) or "none"))
    return rows


def _parameter_table(res: FitResult) -> list[dict]:
    rows = []
    modes = posterior_modes(res.param_names, res.samples["params"], res.weights())
    for j, name in enumerate(res.param_names):
        scale, label = figures.display_scale(name)
        e = res.estimates
        rows.append(
            {
                "parameter": label,
                "ml": float(e["ml"][j]) / scale,
                "mean": float(e["mean"][j]) / scale,
                "std": float(e["std"][j]) / scale,
                "median": float(e["median"][j]) / scale,
                "ci68": [float(v) / scale for v in e["ci68"][j]],
                "ci95": [float(v) / scale for v in e["ci95"][j]],
                "truth": float(res.truth[j]) / scale if np.isfinite(res.truth[j]) else None,
                "modes": modes[name],
            }
        )
    return rows


def _sky_rows(res: FitResult) -> list[dict]:
    if res.sky is None:
        return []
    std = dict(zip(res.param_names, res.estimates["std"], strict=True))
    ellipse = {h: error_ellipse(res, h) for h in res.sky["halos"]}
    return [
        {
            "halo": h,
            "estimator": k,
            "ra_deg": float(res.sky["ra"][i][j]),
            "dec_deg": float(res.sky["dec"][i][j]),
            # the posterior σ of x (west) and y (north) [arcsec]: the error of RA cos Dec, Dec
            "sigma_west_arcsec": float(std[f"{h}.x"]),
            "sigma_north_arcsec": float(std[f"{h}.y"]),
            "ellipse_68": ellipse[h],
        }  # fmt: skip
        for i, h in enumerate(res.sky["halos"])
        for j, k in enumerate(res.sky["estimators"])
        if k in ("ml", "mean", "median")
    ]


def error_ellipse(res: FitResult, halo: str) -> dict:
    """The 1σ error ellipse of a halo's position from the weighted posterior covariance of
    (x west, y north): semi-axes [arcsec] and the position angle of the major axis, east of
    north [deg] (the astronomers' convention)."""
    names = res.param_names
    xy = res.samples["params"][:, [names.index(f"{halo}.x"), names.index(f"{halo}.y")]]
    vals, vecs = np.linalg.eigh(np.cov(xy.T, aweights=res.weights()))
    east, north = -vecs[0, 1], vecs[1, 1]  # the major axis; x is west
    pa = float(np.degrees(np.arctan2(east, north)) % 180.0)
    return {"a_arcsec": float(np.sqrt(vals[1])), "b_arcsec": float(np.sqrt(max(vals[0], 0.0))),
            "pa_deg": pa}  # fmt: skip


def _modes_cell(m: dict) -> str:
    """'1', or '2 (0.71, 0.29)': the modes of the marginal and their weights."""
    if m["n"] == 1:
        return "1"
    return f"{m['n']} (" + ", ".join(f"{w:.2f}" for w in m["weights"]) + ")"


def _g(v) -> str:
    return "–" if v is None else f"{v:.4g}"


def _detection_blocks(report: dict) -> list[tuple]:
    d = report.get("vs_no_lens")
    out = []
    if d:
        who = "the model" if d["favours"] == "A" else "no lens at all"
        out.append(("p", f"Detection: against the no-lens model (ln Z = {d['logz_no_lens']:.2f}) "
                         f"ln B = {d['ln_b']:+.2f}, {d['kass_raftery']} evidence for {who} "
                         "(Kass & Raftery)."))  # fmt: skip
    for w in report.get("warnings") or []:
        out.append(("p", f"**Warning:** {w}."))
    return out


def _sky_blocks(res: FitResult, report: dict) -> list[tuple]:
    """The halos' estimated positions on the sky (a catalogue read with its RA/Dec)."""
    c = res.sky
    return [
        ("h2", "Positions on the sky"),
        (
            "table",
            (
                f"halo positions (ICRS, degrees), tangent point ({c['centre_ra']:.6f}, "
                f"{c['centre_dec']:+.6f}); survey calibration applied: "
                f"{c.get('calibration_json') or '{}'}",
                [
                    "halo",
                    "estimator",
                    "RA [deg]",
                    "Dec [deg]",
                    "σ west, north [″]",
                    "1σ ellipse a, b [″], PA [° E of N]",
                ],  # fmt: skip
                [
                    [
                        r["halo"],
                        r["estimator"],
                        f"{r['ra_deg']:.6f}",
                        f"{r['dec_deg']:+.6f}",
                        f"{r['sigma_west_arcsec']:.2f}, {r['sigma_north_arcsec']:.2f}",
                        f"{r['ellipse_68']['a_arcsec']:.2f}, {r['ellipse_68']['b_arcsec']:.2f}"
                        f", {r['ellipse_68']['pa_deg']:.0f}",
                    ]
                    for r in report["sky"]
                ],  # fmt: skip
            ),
        ),
    ]


def _shear_profile_blocks(report: dict) -> list[tuple]:
    """The shear profile about the first halo and its caption."""
    p = report["shear_profile"]
    caption = (
        "Tangential and cross reduced shear of the fitted galaxies (ε) in radial bins about "
        "the first halo at the ML point, 1σ errors, the model's tangential shear at the ML "
        "point and its 68% band over 40 posterior draws. "
        f"χ² to zero: tangential {p['chi2_t']:.1f}, cross {p['chi2_x']:.1f} for {p['dof']} "
        f"bins (p = {p['p_x']:.2g}: a lens makes no cross shear)."
    )
    return [("h2", "Shear profile"), ("img", ("shear_profile.png", caption))]


def _blocks(res: FitResult, report: dict, summaries) -> list[tuple]:
    b: list[tuple] = [
        ("h1", f"bayeswl fit report: {Path(report['result']).name}"),
        (
            "p",
            f"Model {report['model']} fitted to {res.attrs.get('n_galaxies')} galaxies: "
            f"ln Z = {res.logz:.2f} ± {res.logzerr:.2f} (information "
            f"{float(res.attrs['information']):.2f} nats, {int(res.attrs['ncall'])} likelihood "
            f"calls).",
        ),
        *_detection_blocks(report),
        ("h2", "Settings"),
        (
            "table",
            (
                "what this fit rests on",
                ["setting", "value"],
                [[k, v] for k, v in report["settings"].items()],
            ),
        ),  # fmt: skip
        ("h2", "Parameters"),
        (
            "table",
            (
                "estimates and central credible intervals (masses in 10¹⁴ M☉)",
                ["parameter", "ML", "mean ± std", "median", "68%", "95%", "truth", "modes"],
                [
                    [
                        r["parameter"],
                        _g(r["ml"]),
                        f"{_g(r['mean'])} ± {_g(r['std'])}",
                        _g(r["median"]),
                        f"[{_g(r['ci68'][0])}, {_g(r['ci68'][1])}]",
                        f"[{_g(r['ci95'][0])}, {_g(r['ci95'][1])}]",
                        _g(r["truth"]),
                        _modes_cell(r["modes"]),
                    ]
                    for r in report["parameters"]
                ],  # fmt: skip
            ),
        ),
    ]
    if report["sky"]:
        b += _sky_blocks(res, report)
    if "shear_profile" in report["figures"]:
        b += _shear_profile_blocks(report)
    b.append(("h2", "Posterior"))
    has_truth = bool(np.isfinite(res.truth).any())
    b.append(("img", ("corner.png", CORNER_CAPTION if has_truth else CORNER_CAPTION_NO_TRUTH)))
    b += arviz_table_blocks(summaries)
    return b
