"""The tables and figures of docs/reproduction.md from finished batch runs.

    python benchmarks/reproduction_tables.py FIGURE LABEL=RUN_DIR [LABEL=RUN_DIR ...]
        [--json docs/data/reproduction.json] [--figures docs/figures/reproduction]
        [--comparisons-only]

prints FIGURE's Markdown tables (one column per labelled run, e.g. ``exact=out/fig4_exact
"option 7"=out/fig4_opt7``, each restricted to the cells every run has), stores its numbers
under FIGURE in the JSON file (the data the document's tables are made from, read by
tests/test_reproduction.py) and draws each run's δ figure (the report's, ML) as
FIGURE_LABEL.png. A run fitted with several models (the profile comparison) also gets the
tables of its evidence comparisons (``analysis.reproduction.comparison_summary``);
``--comparisons-only`` keeps only those.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from bayeswl.analysis.reproduction import (
    common_cells,
    figure_summary,
    markdown_tables,
    study_analysis,
    study_rows,
)


def _finite(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("figure")
    ap.add_argument("runs", nargs="+", help="LABEL=RUN_DIR")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--figures", type=Path, default=None)
    ap.add_argument("--comparisons-only", action="store_true",
                    help="only the evidence comparisons, not the offsets")  # fmt: skip
    args = ap.parse_args()
    dirs = dict(item.split("=", 1) for item in args.runs)
    rows = common_cells({label: study_rows(d) for label, d in dirs.items()})
    summaries, analyses = {}, {}
    for label, run_dir in dirs.items():
        analyses[label] = study_analysis(run_dir, rows[label])
        summaries[label] = figure_summary(analyses[label])
        summaries[label]["run_dir"] = run_dir
        if args.comparisons_only:
            summaries[label]["halos"] = {}
            summaries[label].pop("forecast", None)
    print(markdown_tables(summaries))
    if args.json is not None:
        data = json.loads(args.json.read_text()) if args.json.exists() else {}
        data[args.figure] = _finite(summaries)
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(data, indent=1) + "\n")
    if args.figures is not None:
        from bayeswl.report.figures import delta_figure

        args.figures.mkdir(parents=True, exist_ok=True)
        for label, a in analyses.items():
            tag = label.replace(" ", "")
            delta_figure(a, args.figures / f"{args.figure}_{tag}.png")


if __name__ == "__main__":
    main()
