"""Where a nested-sampling run stops: the cost and the answer at several ``dlogz``.

    .venv/bin/python benchmarks/stopping_rule.py [--seeds N] [--dlogz 0.1 0.5 ...] [MODEL ...]

Each shipped model (default: every one in ``models/``) is fitted to realisation 0 of
``runs/fields/baseline.yaml`` at its shipped settings with every ``dlogz`` (the first is the
reference), for seeds 0..N-1.
The sampler's path does not depend on ``dlogz`` until it stops, so a run at a larger value is
the first part of the reference run with the live points added where it stopped, and the
differences printed are those of the stop alone: iterations and likelihood calls as ratios to
the reference (same seed, same process), ln Z minus the reference's (with the reference's
error), the largest shift of a posterior mean in the reference's posterior σ, and the range of
the ratios of posterior σ.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from bayeswl.config import load_field, load_model
from bayeswl.estimators import weighted_mean_std
from bayeswl.fit import sampler_settings
from bayeswl.likelihood import PriorTransform, build_likelihood
from bayeswl.model import ModelSpace
from bayeswl.sampling import run_nested
from bayeswl.simulate import simulate

REPO = Path(__file__).resolve().parents[1]
MODELS = sorted(p.stem for p in (REPO / "models").glob("*.yaml"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="*", default=MODELS)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--dlogz", type=float, nargs="+", default=[0.1, 0.5])
    args = ap.parse_args()
    cat = simulate(load_field(REPO / "runs/fields/baseline.yaml"), 0)
    for name in args.models:
        model = load_model(REPO / "models" / f"{name}.yaml")
        space = ModelSpace(model)
        like = build_likelihood(space, cat)
        for seed in range(args.seeds):
            ref = None
            for dlogz in args.dlogz:
                settings = {**sampler_settings(model).model_dump(), "seed": seed, "dlogz": dlogz}
                t0 = time.process_time()
                run = run_nested(like, PriorTransform(space), space.ndim, settings, progress=False)
                cpu = time.process_time() - t0
                mean, sd = weighted_mean_std(run.samples, run.weights())
                if ref is None:
                    ref = (run, mean, sd)
                r, m0, s0 = ref
                print(
                    f"{name} seed {seed} dlogz {dlogz:g}: iterations {run.niter / r.niter:.3f}, "
                    f"calls {run.ncall / r.ncall:.3f} ({run.ncall}), CPU {cpu:.2f} s, "
                    f"ln Z {run.logz - r.logz:+.4f} (error {r.logzerr:.3f}), "
                    f"mean shift <= {np.max(np.abs(mean - m0) / s0):.3f} sigma, "
                    f"sigma ratio {np.min(sd / s0):.3f}-{np.max(sd / s0):.3f}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
