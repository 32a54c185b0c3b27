"""How far one fit's posterior moves when only the sampler's seed changes, on a run's catalogues.

    .venv/bin/python benchmarks/sampler_noise.py RUN [--catalogues 12] [--seeds 8] [--workers 1]
        [--sampler '{walks: 100}'] [--json OUT]

The fit-by-fit calibration statistic E[(mean − truth)²/var] (``mean_squared_z``) is 1 for
exact posteriors, and a sampler right on average but noisy from run to run raises it: that is
an unbiased sampler looking narrow. This measures the share on the catalogues of a run file:
each of the first ``--catalogues`` realisations (the run's first configuration and model,
simulated again from the task's seeds) is fitted ``--seeds`` times with sampler seeds
task seed + s (s = 0 is the batch's own fit, bit for bit), and
:func:`bayeswl.analysis.calibration.seed_noise_factor` gives per parameter F, the value of the
statistic that a posterior exact up to this sampler's run-to-run noise gives (a calibration
run's fit-by-fit value divided by F is the narrowness beyond the noise), with j (the rms
scatter of the posterior mean, in posterior σ) and the rms relative scatter of σ. A sampler too
narrow on every seed is not seen here: the reference posteriors (``reference_posteriors.py``)
and paired runs (``paired_posteriors.py``) measure that.
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sbc_diagnostics import task_catalogue  # noqa: E402

from bayeswl.analysis.calibration import seed_noise_factor  # noqa: E402
from bayeswl.batch.runspec import load_run  # noqa: E402
from bayeswl.batch.tasks import pin_threads  # noqa: E402
from bayeswl.config import model_from_dict  # noqa: E402
from bayeswl.fit import fit_catalogue  # noqa: E402


def _fits_of_one(job: tuple[str, int, int, dict]) -> dict:
    """Posterior means and σ of realisation k fitted with ``seeds`` sampler seeds."""
    pin_threads()
    run_path, k, seeds, sampler = job
    run = load_run(run_path)
    task, table = task_catalogue(run, k)
    d = run.model_dict(task.model, table.meta["truth"])
    d["sampler"] = {**d.get("sampler", {}), **sampler}
    config = model_from_dict(d, source=f"{run_path} [sampler noise]")
    means, sds = [], []
    for s in range(seeds):
        res = fit_catalogue(table, config, seed=task.sampler_seed + s, progress=False)
        means.append(res.estimates["mean"])
        sds.append(res.estimates["std"])
        names = list(res.param_names)
    return {"k": k, "names": names, "mean": np.array(means), "std": np.array(sds)}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run")
    ap.add_argument("--catalogues", type=int, default=12)
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--sampler", default="{}", help="YAML mapping replacing the model's settings")
    ap.add_argument("--json", help="write the per-fit means and σ and the factors here")
    a = ap.parse_args(argv)
    if a.seeds < 3:
        raise SystemExit("--seeds must be at least 3 (leave-one-out over the others)")
    sampler = yaml.safe_load(a.sampler) or {}
    jobs = [(a.run, k, a.seeds, sampler) for k in range(a.catalogues)]
    with ProcessPoolExecutor(a.workers) as pool:
        rows = list(pool.map(_fits_of_one, jobs))
    names = rows[0]["names"]
    f = seed_noise_factor(np.array([r["mean"] for r in rows]), np.array([r["std"] for r in rows]))
    print(f"== {a.run}: {a.catalogues} catalogues x {a.seeds} sampler seeds, sampler "
          f"{sampler or 'as the model ships'}")  # fmt: skip
    print("parameter | mean's scatter j (σ) | σ's scatter | F = E[err²/var] of noise alone")
    for i, p in enumerate(names):
        print(f"{p} | {f['j'][i]:.3f} | {f['sigma_scatter'][i]:.3f} | "
              f"{f['F'][i]:.3f} ± {f['F_error'][i]:.3f}")  # fmt: skip
    if a.json:
        out = {"run": a.run, "catalogues": a.catalogues, "seeds": a.seeds, "sampler": sampler,
               "names": names, **{key: val.tolist() for key, val in f.items()},
               "fits": [{"k": r["k"], "mean": r["mean"].tolist(), "std": r["std"].tolist()}
                        for r in rows]}  # fmt: skip
        Path(a.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
