"""The README's main job on the embedded defaults: simulate → fit → compare → study → report.

Uses the shipped ``runs/fields/baseline.yaml`` and ``models/``; writes everything under ``out``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from .catalogue import write_catalogue
from .config import load_field, load_model
from .cosmology import LensGeometry, make_cosmology
from .fit import fit_catalogue
from .shipped import shipped
from .simulate import simulate
from .summary import compare, format_compare, format_summary, summarise


def run_demo(out: Path, *, fast: bool = False, workers: int | None = None) -> int:
    """Run the demo; ``fast`` lowers nlive and shrinks the study (used by the tests)."""
    t0 = time.time()
    out.mkdir(parents=True, exist_ok=True)
    field = load_field(shipped("runs/fields/baseline.yaml"))
    cat = simulate(field, 0)
    cat_path = write_catalogue(cat, out / "baseline_r0.h5")
    print(f"[1/6] simulated {len(cat)} galaxies of field '{field.name}' → {cat_path}")

    from .report.figures import shear_whiskers

    geo = LensGeometry(field.z_lens, make_cosmology(field.cosmology))
    png = shear_whiskers(
        cat.meta["truth"],
        geo,
        out=out / "baseline_shear.png",
        title="baseline: reduced shear at z_s = 1 (paper Fig. 1)",
    )
    print(f"[2/6] whisker map → {png}")

    nlive = 60 if fast else None
    results = {}
    for name in ("nfw_main_sub", "nfw_main"):
        model = load_model(shipped(f"models/{name}.yaml"))
        res = fit_catalogue(
            cat,
            model,
            out=out / f"fit_{name}.h5",
            catalogue_path=cat_path,
            nlive=nlive,
            progress=False,
        )
        results[name] = res
        print(
            f"[3/6] fitted {name}: ln Z = {res.logz:.2f} ± {res.logzerr:.2f} "
            f"({res.attrs['ncall']} calls, {res.attrs['runtime_s']:.1f} CPU-s)"
        )
    summary = summarise(results["nfw_main_sub"])
    (out / "summary_nfw_main_sub.json").write_text(json.dumps(summary, indent=2))
    print("[4/6] summary of the NFW + NFW fit:\n" + format_summary(summary))
    cmp = {"pairs": [compare(results["nfw_main_sub"], results["nfw_main"])]}
    (out / "compare.json").write_text(json.dumps(cmp, indent=2))
    print("[5/6] sub-halo vs none: " + format_compare(cmp))

    from .batch.driver import run_batch
    from .batch.runspec import load_run
    from .report.render import build_report

    run = load_run(shipped("runs/demo_study.yaml"))
    if fast:
        run = run.shrink(realisations=1, masses=[4.0e14, 8.0e14])
    study = run_batch(run, out / "study", workers=workers, progress=None)
    paths = build_report(out / "study", out / "report")
    print(
        f"[6/6] small study ({study['done']} fits: {', '.join(run.configs)} x "
        f"{len(run.masses)} masses x {run.realisations} realisations x {len(run.models)} "
        f"models) → report {paths['html']}"
    )
    print(f"done in {time.time() - t0:.0f} s; open {paths['html']} (or {paths['md']})")
    return 0
