"""Could another dynesty sampler reach the shipped posterior with fewer likelihood calls?

The setting shipped before (batched rwalk, 40 walks, nlive 200) spent ~146,000 likelihood calls
on the baseline fit. This script runs the alternatives that need fewer walk steps per new live
point, on the same catalogue (realisation 0 of ``runs/fields/baseline.yaml``, model
``models/nfw_main_sub.yaml``), against the same two references as ``fit_settings.py`` (a
nested-sampling run with nlive 1000 and 50 walks; a stretch-move MCMC started from it,
15,000 steps of 64 walkers), 4 sampler seeds each:

* rwalk (batched) with 40 walks, and the shipped setting (25 walks since this comparison and
  the calibration runs of docs/calibration.md);
* dynesty's random-direction slice sampler ``rslice`` with 3 and 5 slices (dynesty's own,
  point by point: only its calls and its answer matter here, not its CPU time);
* with ``--unif``: dynesty's uniform sampling in the multi-ellipsoid bound (seed 0 only;
  ~12 CPU-minutes).

Per setting it prints the median calls and CPU-s, and for the four position parameters the
posterior-mean shift in MCMC σ (averaged over seeds, and the worst seed) and the width
change (per parameter averaged over seeds, and the worst seed).

    .venv/bin/python benchmarks/sampler_alternatives.py [--unif]
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fit_settings import POSITIONS, REPO, _fit, mcmc_reference  # noqa: E402

from bayeswl.config import load_field, load_model  # noqa: E402
from bayeswl.fit import sampler_settings  # noqa: E402
from bayeswl.likelihood import PriorTransform, build_likelihood  # noqa: E402
from bayeswl.model import ModelSpace  # noqa: E402
from bayeswl.simulate import simulate  # noqa: E402

CANDIDATES = [
    {"walks": 40},  # shipped before
    {},  # shipped
    {"sample": "rslice", "slices": 3, "queue_size": 1},
    {"sample": "rslice", "slices": 5, "queue_size": 1},
]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--unif", action="store_true", help="also uniform sampling (slow)")
    a = ap.parse_args()
    warnings.simplefilter("ignore", UserWarning)  # dynesty's bootstrap warnings under unif
    cat = simulate(load_field(REPO / "runs/fields/baseline.yaml"), 0)
    model = load_model(REPO / "models/nfw_main_sub.yaml")
    space = ModelSpace(model)
    like = build_likelihood(space, cat)
    idx = [space.names.index(n) for n in POSITIONS]
    base = sampler_settings(model).model_dump()
    ref = _fit(space, like, {**base, "nlive": 1000, "walks": 50, "queue_size": 50, "seed": 99}, idx)
    mc = mcmc_reference(space, like, PriorTransform(space), ref["run"], idx, 15000)
    err_mean, err_sd = mc["err_mean_over_sd"].max(), 100 * mc["err_sd_rel"].max()
    print(f"reference ln Z {ref['logz']:.3f} ± {ref['logzerr']:.3f}; MCMC errors: mean "
          f"{err_mean:.3f} σ, σ {err_sd:.1f}%")  # fmt: skip
    runs = [(c, range(4)) for c in CANDIDATES]
    if a.unif:
        runs.append(({"sample": "unif", "queue_size": 1}, range(1)))
    for cand, seeds in runs:
        rs = [_fit(space, like, {**base, **cand, "seed": s}, idx) for s in seeds]
        dm = np.array([(r["mean"] - mc["mean"]) / mc["sd"] for r in rs])
        ds = np.array([r["sd"] / mc["sd"] - 1 for r in rs])
        print(
            f"{cand or 'shipped'}: ncall {np.median([r['ncall'] for r in rs]):.0f}, "
            f"{np.median([r['cpu_s'] for r in rs]):.1f} CPU-s; mean shift "
            f"{np.abs(dm.mean(0)).max():.2f}σ averaged, {np.abs(dm).max():.2f}σ worst; width "
            f"{np.round(100 * ds.mean(0), 1)}% averaged, {100 * np.abs(ds).max():.0f}% worst; "
            f"ln Z {np.round([r['logz'] for r in rs], 2)}",
            flush=True,
        )


if __name__ == "__main__":
    main()
