"""``bayeswl report DIR --out REPORT_DIR``: figures, report.md, report.html and report.json.

The sections of the report are :mod:`.sections`; the pages are written by :mod:`.writers`.
"""

from __future__ import annotations

import json
from pathlib import Path

from .. import __version__
from ..analysis.study_dataset import study_dataset, write_study
from ..analysis.study_numbers import DETECTION_LN_B, analyse, collect
from ..batch.store import RunStore
from ..catalogue import plain
from ..errors import BayeswlInputError
from ..results import load_result
from . import figures
from .sections import arviz_summaries, report_blocks, settings_rows
from .writers import html_page, markdown_page

SCHEMA_PATH = Path(__file__).with_name("report.schema.json")


def build_report(run_dir: Path, out: Path) -> dict[str, Path]:
    store = RunStore(run_dir)
    if not (run_dir / "run.yaml").exists():
        raise BayeswlInputError("not a bayeswl run directory", source=str(run_dir))
    rows = collect(store)
    if not rows:
        raise BayeswlInputError("no finished task to report on yet", source=str(run_dir))
    run_text = store.run_text()  # the manifest read once for the text, the mapping, the model
    run_cfg = store.run_config(run_text)
    dataset = study_dataset(rows, run_yaml=run_text)
    a = analyse(rows, run_dir, dataset=dataset, run_config=run_cfg)
    status = store.status()
    out.mkdir(parents=True, exist_ok=True)
    figs = {}
    figs["delta_ml"] = figures.delta_figure(a, out / "delta_ml.png", estimator="ml")
    figs["delta_mean"] = figures.delta_figure(a, out / "delta_mean.png", estimator="mean")
    figs["estimators"] = figures.estimator_figure(a, out / "estimators.png")
    first = next(r for r in rows if r["model"] == a["primary_model"])
    first_res = load_result(store.result_path(first["key"]))
    figs["posterior_positions"] = figures.posterior_positions_figure(
        first_res, out / "posterior_positions.png"
    )
    figs["corner"] = figures.corner_figure(first_res, out / "corner.png")
    if a["sbc"]["parameters"]:
        figs["sbc_ranks"] = figures.rank_histogram_figure(a["sbc"], out / "sbc_ranks.png")
    if a["profile_comparison"]:
        figs["bayes_factors"] = figures.bayes_factor_figure(
            a["profile_comparison"],
            a["x_axis"],
            out / "bayes_factors.png",
            threshold=DETECTION_LN_B,
        )
    if a["forecast"].get("per_x"):
        figs["forecast"] = figures.forecast_figure(a["forecast"], a["x_axis"], out / "forecast.png")

    summ = arviz_summaries(first_res)
    per_model = [load_result(store.result_path(next(r for r in rows if r["model"] == m)["key"]))
                 for m in a["models"]]  # fmt: skip
    n_real = sorted({n for n in a["realisations_per_cell"].values()})
    study = [
        ("run", f"{run_cfg.get('name', run_dir.name)}, run seed {run_cfg.get('seed')}"),
        ("realisations", f"{', '.join(map(str, n_real))} per configuration and mass "
         f"({len(a['configs'])} configurations × {len(a['x_values'])} {a['x_axis']} values)"),
    ]  # fmt: skip
    write_study(dataset, out / "study.nc")
    report = {
        "bayeswl_version": __version__,
        "run_dir": str(run_dir),
        "status": {k: v for k, v in status.items() if k != "failed_keys"},
        "analysis": a,
        "first_fit": {
            "key": first["key"],
            "arviz_summary": json.loads(summ[0][1].to_json()),
            "arviz_summary_95": json.loads(summ[1][1].to_json()),
        },
        "settings": settings_rows(per_model, study),
        "figures": {k: v.name for k, v in figs.items()},
        "dataset": "study.nc",
    }
    report = plain(report, nonfinite_to_none=True)
    (out / "report.json").write_text(json.dumps(report, indent=1))
    blocks = report_blocks(a, report, figs, summ)
    (out / "report.md").write_text(markdown_page(blocks))
    (out / "report.html").write_text(html_page(blocks))
    return {"md": out / "report.md", "html": out / "report.html", "json": out / "report.json"}
