"""Which dynesty settings fit the baseline fast enough without changing the answer.

Runs a high-precision reference (nlive 2000, rwalk, 20 walks) of the baseline noisy 2-halo NFW
fit, then each candidate setting for 5 seeds, and prints per candidate: median CPU seconds,
median ncall, the evidence offset from the reference in units of the combined error, and the
largest shift of a position's posterior mean (in reference σ) and change of its width.

    .venv/bin/python benchmarks/fit_settings.py [--json OUT.json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from bayeswl.config import load_field, load_model
from bayeswl.fit import corrected_evidence, sampler_settings
from bayeswl.likelihood import PriorTransform, build_likelihood
from bayeswl.model import ModelSpace
from bayeswl.sampling import run_nested
from bayeswl.simulate import simulate

REPO = Path(__file__).resolve().parents[1]
POSITIONS = ("main.x", "main.y", "sub1.x", "sub1.y")
CANDIDATES = [
    {"nlive": 250, "sample": "rwalk", "walks": 10},
    {"nlive": 150, "sample": "rwalk", "walks": 10},
    {"nlive": 250, "sample": "rwalk", "walks": 5},
    {"nlive": 150, "sample": "rwalk", "walks": 15},
    {"nlive": 100, "sample": "rwalk", "walks": 20},
]


def _fit(space, like, settings):
    t0 = time.process_time()
    run = run_nested(like, PriorTransform(space), space.ndim, settings, progress=False)
    cpu = time.process_time() - t0
    w = run.weights()
    idx = [space.names.index(n) for n in POSITIONS]
    mean = w @ run.samples[:, idx]
    sd = np.sqrt(w @ (run.samples[:, idx] - mean) ** 2)
    ev = corrected_evidence(run.logz, run.logzerr, space)
    return {
        "cpu_s": cpu,
        "ncall": run.ncall,
        "logz": ev["logz"],
        "logzerr": ev["logzerr"],
        "mean": mean,
        "sd": sd,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json")
    ap.add_argument("--quick", action="store_true", help="2 seeds, reference nlive 1000")
    a = ap.parse_args()
    cat = simulate(load_field(REPO / "runs/fields/baseline.yaml"), 0)
    model = load_model(REPO / "models/nfw_main_sub.yaml")
    space = ModelSpace(model)
    like = build_likelihood(space, cat)
    base = sampler_settings(model)
    ref_set = {**base, "nlive": 1000 if a.quick else 2000, "walks": 20, "seed": 99}
    ref = _fit(space, like, ref_set)
    print(
        f"reference nlive {ref_set['nlive']}: ln Z = {ref['logz']:.3f} ± {ref['logzerr']:.3f}, "
        f"{ref['cpu_s']:.1f} CPU-s, ncall {ref['ncall']}"
    )
    rows = []
    seeds = range(2 if a.quick else 5)
    for cand in CANDIDATES:
        runs = [_fit(space, like, {**base, **cand, "seed": s}) for s in seeds]
        dz = [(r["logz"] - ref["logz"]) / np.hypot(r["logzerr"], ref["logzerr"]) for r in runs]
        dmean = max(float(np.max(np.abs(r["mean"] - ref["mean"]) / ref["sd"])) for r in runs)
        dwidth = max(float(np.max(np.abs(r["sd"] / ref["sd"] - 1))) for r in runs)
        row = {
            **cand,
            "cpu_s_median": float(np.median([r["cpu_s"] for r in runs])),
            "ncall_median": float(np.median([r["ncall"] for r in runs])),
            "logz_mean": float(np.mean([r["logz"] for r in runs])),
            "logzerr_mean": float(np.mean([r["logzerr"] for r in runs])),
            "dlogz_over_err_max": float(np.max(np.abs(dz))),
            "dmean_over_sigma_max": dmean,
            "dwidth_max": dwidth,
        }
        rows.append(row)
        print(
            f"nlive {cand['nlive']:>4} {cand['sample']} walks {cand['walks']:>2}: "
            f"{row['cpu_s_median']:5.2f} CPU-s (median), ncall {row['ncall_median']:>7.0f}, "
            f"ln Z {row['logz_mean']:.2f} ± {row['logzerr_mean']:.2f}, "
            f"max |ΔlnZ|/err {row['dlogz_over_err_max']:.1f}, "
            f"max |Δmean|/σ {dmean:.2f}, max |Δwidth| {100 * dwidth:.0f}%"
        )
    if a.json:
        Path(a.json).write_text(
            json.dumps(
                {
                    "reference": {
                        k: v for k, v in ref.items() if k in ("cpu_s", "ncall", "logz", "logzerr")
                    },
                    "candidates": rows,
                },
                indent=1,
            )
        )


if __name__ == "__main__":
    main()
