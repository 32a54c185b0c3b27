"""The paper side by side (docs/reproduction.md): a study's numbers (those of
:func:`bayeswl.analysis.study_numbers.analyse`) reduced to what Harvey et al. (2013) quote, for
the same study run under several likelihood forms, as Markdown tables.

Every offset is in arcsec, radial (away from the main halo; for the main halo, along the line to
the sub-halo) and tangential, as the report's δ (docs/conventions.md); errors are the standard
error of the mean over realisations (1σ).
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

from .bias import mean_and_error
from .study_numbers import DETECTION_LN_B, analyse, collect, evidence_is_right

DIRECTIONS = ("radial", "tangential")


def study_rows(run_dir: str | Path) -> list[dict]:
    """The finished tasks of a run directory, as the report reads them."""
    from ..batch.store import RunStore

    return collect(RunStore(Path(run_dir)))


def study_analysis(run_dir: str | Path, rows: list[dict] | None = None) -> dict:
    """The report's analysis of a run directory (no figures, nothing written), of ``rows``
    (some of its tasks) if given."""
    return analyse(study_rows(run_dir) if rows is None else rows, Path(run_dir))


def common_cells(runs: dict[str, list[dict]]) -> dict[str, list[dict]]:
    """Each run's rows restricted to the (configuration, mass) cells every run has, so that
    columns side by side average the same cells."""
    cells = None
    for rows in runs.values():
        have = {(r["config"], r["mass"]) for r in rows}
        cells = have if cells is None else cells & have
    return {k: [r for r in rows if (r["config"], r["mass"]) in cells] for k, rows in runs.items()}


def _pm(value: float, err: float, digits: int = 2) -> str:
    if value is None or not math.isfinite(value):
        return "—"
    if err is None or not math.isfinite(err):
        return f"{value:+.{digits}f}"
    return f"{value:+.{digits}f} ± {err:.{digits}f}"


def _number(v) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:.2f}"


def _x_label(analysis: dict, x) -> str:
    return f"{float(x) / 1e14:g}e14" if analysis["x_axis"] == "mass" else str(x)


def figure_summary(analysis: dict, *, estimator: str = "ml") -> dict:
    """Per halo and direction: δ per x value (the configurations combined, as the paper
    averages them), the bias over every fit, the scatter of one fit's estimate, the constant-
    vs-linear fit in mass where there are ≥ 3 masses, and the posterior's 68%/95% coverage of
    the true position; the clusters a 3σ bulleticity detection needs (the sub-halo's ML radial
    scatter with 0.7″ of cosmic shear in quadrature)."""
    out: dict = {"x_axis": analysis["x_axis"], "halos": {}, "n_fits": analysis["n_tasks"]}
    for h in analysis["halos"]:
        per_dir = {}
        for d in DIRECTIONS:
            rows = analysis["delta"][h][estimator][d]
            est = analysis["estimators"][h][estimator][d]
            fit = (analysis.get("bias_fits") or {}).get(h, {}).get(estimator, {}).get(d, {})
            cov = analysis["calibration"][h][d]
            per_dir[d] = {
                "per_x": {
                    _x_label(analysis, p["x"]): (p["weighted"], p["weighted_err"], p["n"])
                    for p in rows
                },
                "per_cell": {
                    f"{c} @ {_x_label(analysis, p['x'])}": (v["mean"], v["err"], v["n"])
                    for p in rows
                    for c, v in sorted(p["per_config"].items())
                },
                "bias": (est["bias"], est["bias_err"], est["n"]),
                "scatter": est["scatter"],
                "fit": fit if "constant" in fit else None,
                "coverage": {k: cov[k] for k in ("68", "95")},
            }
        out["halos"][h] = per_dir
    if analysis.get("profile_comparison"):
        out["comparisons"] = comparison_summary(analysis)
    fc = analysis.get("forecast") or {}
    if fc.get("per_x"):
        out["forecast"] = {
            _x_label(analysis, p["x"]): (p["sigma_single"], p["clusters_for_3sigma"])
            for p in fc["per_x"]
        }
    return out


def comparison_summary(analysis: dict) -> dict:
    """The evidence comparisons of a study fitted with several models (the report's
    ``profile_comparison``: the primary model A against each other model B), per truth cell
    (configuration, its true main-halo profile family, x value): the number of catalogues, the
    fraction in which the evidence is right (a profile comparison: it prefers the true
    profile's family; a sub-halo against none: ln B > 0, the sub-halo favoured) with its
    binomial 1σ error, the mean ln B = ln Z(A) − ln Z(B) with its standard error over
    catalogues, and the fraction with ln B > ``DETECTION_LN_B`` (2.5)."""
    out = {}
    for other, c in analysis["profile_comparison"].items():
        cells: dict[str, list[tuple[float, bool]]] = defaultdict(list)
        for p in c["pairs"]:
            x = p["mass"] if analysis["x_axis"] == "mass" else None
            label = f"{p['config']} ({p['true_family']} truth)"
            label += "" if x is None else f" @ {_x_label(analysis, x)}"
            cells[label].append((p["ln_B"], evidence_is_right(p, c["kind"])))
        per_cell = {}
        for label, v in sorted(cells.items()):
            n, lnb = len(v), [b for b, _ in v]
            mean, err, _ = mean_and_error(lnb)
            f = sum(ok for _, ok in v) / n
            per_cell[label] = {
                "n": n,
                "right": [f, math.sqrt(f * (1 - f) / n)],
                "mean_ln_B": [mean, err],
                "above_threshold": sum(b > DETECTION_LN_B for b in lnb) / n,
            }
        out[other] = {"A": c["A"], "B": other, "kind": c["kind"], "cells": per_cell}
    return out


def _comparison_tables(summaries: dict[str, dict]) -> list[str]:
    labels = list(summaries)
    first = summaries[labels[0]]["comparisons"]
    lines: list[str] = []
    for other, c in first.items():
        right = "true profile preferred" if c["kind"] == "profile" else "sub-halo favoured"
        lines += [f"**{c['A']} vs {other}** (fractions of catalogues, 1σ errors)", ""]
        lines += _head(
            "truth",
            [f"{right}, {lab}" for lab in labels]
            + [f"mean ln B, {lab}" for lab in labels]
            + [f"ln B > {DETECTION_LN_B:g}, {lab}" for lab in labels],
        )
        for cell in c["cells"]:
            per = [summaries[lab]["comparisons"].get(other, {}).get("cells", {}).get(cell)
                   for lab in labels]  # fmt: skip
            lines.append(
                _row(
                    cell,
                    [
                        f"{v['right'][0]:.2f} ± {v['right'][1]:.2f} [{v['n']}]" if v else "—"
                        for v in per
                    ]  # fmt: skip
                    + [_pm(*v["mean_ln_B"]) if v else "—" for v in per]
                    + [f"{v['above_threshold']:.2f}" if v else "—" for v in per],
                )
            )
        lines.append("")
    return lines


def _coverage_text(c: dict) -> str:
    if not c.get("n"):
        return "—"
    return f"{c['fraction']:.2f} ± {c['error']:.2f} ({c['n']})"


def _fit_text(fit: dict | None) -> str:
    if fit is None:
        return "—"
    c = fit["constant"]
    return f"{_pm(c['a'], c['a_err'])} ({fit['preferred']}; {fit['ln_B_constant_vs_linear']:+.1f})"


def _forecast_text(f) -> str:
    if f is None:
        return "—"
    return f"σ {f[0]:.2f}″: " + ", ".join(f"{n} at {z}" for z, n in f[1].items())


def _row(label: str, cells) -> str:
    return f"| {label} | " + " | ".join(cells) + " |"


def _head(first: str, labels) -> list[str]:
    return [_row(first, labels), "|---|" + "---|" * len(labels)]


def markdown_tables(summaries: dict[str, dict], *, halos: list[str] | None = None) -> str:
    """One table of δ per x value and direction for each halo, a column per labelled summary
    (e.g. ``{"exact": ..., "option 7": ...}``), for a sub-halo also per cell (configuration and
    x value), then the bias over every fit, the scatter, the constant-vs-linear fit, the
    coverage and the forecast."""
    labels = list(summaries)
    first = summaries[labels[0]]
    lines: list[str] = []
    for h in halos or list(first["halos"]):
        per = [summaries[lab]["halos"][h] for lab in labels]
        lines += [f"**{h}** (ML, arcsec; fits per cell in brackets)", ""]
        lines += _head(first["x_axis"], [f"δ_{d[0]} {lab}" for d in DIRECTIONS for lab in labels])
        for x in first["halos"][h]["radial"]["per_x"]:
            cells = []
            for d in DIRECTIONS:
                for p in per:
                    v = p[d]["per_x"].get(x)
                    cells.append("—" if v is None else f"{_pm(v[0], v[1])} [{v[2]}]")
            lines.append(_row(x, cells))
        if h != "main" and first["x_axis"] == "mass" and len(per[0]["radial"]["per_cell"]) > 1:
            lines += [""] + _head(
                "configuration @ " + first["x_axis"],
                [f"δ_{d[0]} {lab}" for d in DIRECTIONS for lab in labels],
            )
            for c in first["halos"][h]["radial"]["per_cell"]:
                cells = []
                for d in DIRECTIONS:
                    for p in per:
                        v = p[d]["per_cell"].get(c)
                        cells.append("—" if v is None else _pm(v[0], v[1]))
                lines.append(_row(c, cells))
        lines += [""] + _head("over every fit", labels)
        for d in DIRECTIONS:
            lines.append(
                _row(
                    f"δ_{d[0]} (all fits)",
                    [f"{_pm(*p[d]['bias'][:2])} [{p[d]['bias'][2]}]" for p in per],
                )
            )
            lines.append(_row(f"scatter of one fit, {d}", [_number(p[d]["scatter"]) for p in per]))
            lines.append(
                _row(
                    f"constant fit in mass, {d} (preferred; ln B const − lin)",
                    [_fit_text(p[d]["fit"]) for p in per],
                )
            )
            for k in ("68", "95"):
                lines.append(
                    _row(
                        f"posterior {k}% coverage, {d}",
                        [_coverage_text(p[d]["coverage"][k]) for p in per],
                    )
                )
        lines.append("")
    if all("forecast" in s for s in summaries.values()):
        lines += _head("clusters for a 3σ detection (sub-halo ML radial scatter ⊕ 0.7″)", labels)
        for x in first["forecast"]:
            lines.append(
                _row(x, [_forecast_text(summaries[lab]["forecast"].get(x)) for lab in labels])
            )
        lines.append("")
    if all("comparisons" in s for s in summaries.values()):
        lines += _comparison_tables(summaries)
    return "\n".join(lines)
