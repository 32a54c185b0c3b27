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
from .render import (
    CORNER_CAPTION,
    arviz_summaries,
    arviz_table_blocks,
    html_page,
    markdown_page,
    settings_rows,
)


def build_fit_report(result_path: Path, out: Path) -> dict[str, Path]:
    """Write the report of the fit in ``result_path`` under ``out``; return the three files."""
    res = load_result(result_path)
    out.mkdir(parents=True, exist_ok=True)
    figures.corner_figure(res, out / "corner.png")
    summaries = arviz_summaries(res)
    report = {
        "result": str(result_path),
        "model": res.attrs.get("model_name"),
        "logz": res.logz,
        "logzerr": res.logzerr,
        "settings": dict(settings_rows([res])),
        "parameters": _parameter_table(res),
        "sky": _sky_rows(res),
        "arviz_summary": {f"{int(p * 100)}": json.loads(s.to_json()) for p, s in summaries},
        "figures": {"corner": "corner.png"},
    }
    report = plain(report, nonfinite_to_none=True)
    (out / "report.json").write_text(json.dumps(report, indent=1))
    blocks = _blocks(res, report, summaries)
    (out / "report.md").write_text(markdown_page(blocks))
    (out / "report.html").write_text(html_page(blocks))
    return {"md": out / "report.md", "html": out / "report.html", "json": out / "report.json"}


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
    return [
        {
            "halo": h,
            "estimator": k,
            "ra_deg": float(res.sky["ra"][i][j]),
            "dec_deg": float(res.sky["dec"][i][j]),
        }  # fmt: skip
        for i, h in enumerate(res.sky["halos"])
        for j, k in enumerate(res.sky["estimators"])
        if k in ("ml", "mean", "median")
    ]


def _modes_cell(m: dict) -> str:
    """'1', or '2 (0.71, 0.29)': the modes of the marginal and their weights."""
    if m["n"] == 1:
        return "1"
    return f"{m['n']} (" + ", ".join(f"{w:.2f}" for w in m["weights"]) + ")"


def _g(v) -> str:
    return "–" if v is None else f"{v:.4g}"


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
        c = res.sky
        b.append(("h2", "Positions on the sky"))
        b.append(
            (
                "table",
                (
                    f"halo positions (ICRS, degrees), tangent point ({c['centre_ra']:.6f}, "
                    f"{c['centre_dec']:+.6f}); survey calibration applied: "
                    f"{c.get('calibration_json') or '{}'}",
                    ["halo", "estimator", "RA [deg]", "Dec [deg]"],
                    [
                        [r["halo"], r["estimator"], f"{r['ra_deg']:.6f}", f"{r['dec_deg']:+.6f}"]
                        for r in report["sky"]
                    ],  # fmt: skip
                ),
            )
        )
    b.append(("h2", "Posterior"))
    b.append(("img", ("corner.png", CORNER_CAPTION)))
    b += arviz_table_blocks(summaries)
    return b
