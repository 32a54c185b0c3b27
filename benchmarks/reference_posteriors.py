"""Reference posteriors for the worst fits of a calibration run, and the run compared with them.

    .venv/bin/python benchmarks/reference_posteriors.py fit RUN RUNDIR REFDIR [--n 30]
        [--nlive 1000] [--workers 2] [--engine nautilus|unif]
    .venv/bin/python benchmarks/reference_posteriors.py compare RUN RUNDIR REFDIR

``fit`` ranks the finished fits of RUNDIR (a ``bayeswl batch`` directory of the calibration run
file RUN) by how far the truth lies in its posterior's tails (the largest |PIT − ½| over the
parameters), and re-fits the ``--n`` worst catalogues (the same catalogue, simulated again from
its seeds) with a reference sampler whose correctness does not rest on a chain's mixing:
``--engine nautilus`` (default: importance sampling under neural-network bounds, every
evaluation kept with its weight; ``--nlive`` live points, 10 000 effective samples) or
``--engine unif``: dynesty ``sample: unif`` (uniform in the bootstrapped multi-ellipsoid bound,
batched: :class:`bayeswl.sampling.BatchedUniformBound`) with dlogz 0.1. unif is exact given its
bound, but on the multimodal posteriors of low-mass main halos the bootstrapped bound grows so
much that its efficiency falls to 1e-4 (>27 million likelihood calls for one fit), so nautilus
is the practical reference there. Each reference result goes to REFDIR/rNNNN.h5 (a fit result
like any other). ``compare`` prints, per parameter, the median and the 10-90% range over the
reference catalogues of σ(run)/σ(reference), the median KS distance against the distance
expected by chance, the mean shift in reference σ, the catalogues whose number of modes differs,
and the coverage of the truth in both (for catalogues chosen as the worst, the reference's is
the check: a calibrated posterior puts the truth of a fit chosen for its tails less far out).
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sbc_diagnostics import task_catalogue  # noqa: E402

from bayeswl.analysis.calibration import pit  # noqa: E402
from bayeswl.analysis.reference import compare_to_reference  # noqa: E402
from bayeswl.batch.runspec import deep_merge, load_run  # noqa: E402
from bayeswl.batch.store import RunStore  # noqa: E402
from bayeswl.batch.tasks import make_tasks, pin_threads  # noqa: E402
from bayeswl.config import model_from_dict  # noqa: E402
from bayeswl.results import load_result  # noqa: E402

#: the reference samplers: dynesty's uniform sampling in the bootstrapped bound, or nautilus
REFERENCE_SAMPLERS = {
    "unif": {"sample": "unif", "dlogz": 0.1},
    "nautilus": {"engine": "nautilus", "n_eff": 10_000, "n_networks": 4},
}


def finished(run_path: str, run_dir: str) -> list[tuple[int, Path]]:
    """(realisation, result path) of every finished fit of the run's first model."""
    run = load_run(run_path)
    store = RunStore(Path(run_dir))
    model = next(iter(run.models))
    out = []
    for t in make_tasks(run):
        if t.model == model and store.result_path(t.key).exists():
            out.append((t.realisation, store.result_path(t.key)))
    return out


def worst(run_path: str, run_dir: str, n: int) -> list[int]:
    """The n realisations whose truth is furthest in its posterior's tails."""
    scores = []
    for k, path in finished(run_path, run_dir):
        r = load_result(path)
        p = pit(r.samples["params"], r.weights(), r.truth)
        scores.append((float(np.nanmax(np.abs(p - 0.5))), k))
    return [k for _, k in sorted(scores, reverse=True)[:n]]


def _fit_one(job: tuple[str, int, int, str, str]) -> str:
    from bayeswl.fit import fit_catalogue

    run_path, k, nlive, ref_dir, engine = job
    pin_threads()
    run = load_run(run_path)
    task, table = task_catalogue(run, k)
    d = deep_merge(
        run.model_dict(task.model, table.meta["truth"]),
        {"sampler": {**REFERENCE_SAMPLERS[engine], "nlive": nlive}},
    )
    model = model_from_dict(d, source=f"{run_path} [reference]")
    out = Path(ref_dir) / f"r{k:04d}.h5"
    res = fit_catalogue(table, model, out=out, seed=task.sampler_seed, progress=False)
    return f"r{k:04d}: ncall {res.attrs['ncall']}, {res.attrs['runtime_s']:.0f} s CPU"


def fit(
    run_path: str, run_dir: str, ref_dir: str, n: int, nlive: int, workers: int, engine: str
) -> None:
    Path(ref_dir).mkdir(parents=True, exist_ok=True)
    todo = [k for k in worst(run_path, run_dir, n) if not (Path(ref_dir) / f"r{k:04d}.h5").exists()]
    jobs = [(run_path, k, nlive, ref_dir, engine) for k in todo]
    with ProcessPoolExecutor(workers) as pool:
        for line in pool.map(_fit_one, jobs):
            print(line, flush=True)


def compare(run_path: str, run_dir: str, ref_dir: str) -> None:
    paths = dict(finished(run_path, run_dir))
    rows, pits_run, pits_ref, engines = [], [], [], {}
    names = None
    for ref_path in sorted(Path(ref_dir).glob("r[0-9][0-9][0-9][0-9].h5")):
        k = int(ref_path.stem[1:])
        run_res, ref = load_result(paths[k]), load_result(ref_path)
        engines[k] = f"{ref.provenance.get('sampler_engine', '?')}, nlive " + str(
            json.loads(ref.provenance["sampler_json"])["nlive"]
        )
        names = run_res.param_names
        rows.append(
            (k, compare_to_reference(names, run_res.samples["params"], run_res.weights(),
                                     ref.samples["params"], ref.weights()))
        )  # fmt: skip
        pits_run.append(pit(run_res.samples["params"], run_res.weights(), run_res.truth))
        pits_ref.append(pit(ref.samples["params"], ref.weights(), ref.truth))
    if not rows:
        raise SystemExit(f"{ref_dir}: no reference results")
    pr, pf = np.array(pits_run), np.array(pits_ref)
    print(f"== {run_dir} against {len(rows)} reference posteriors ({ref_dir})")
    print(f"{'parameter':14s} {'sigma ratio: median [10%, 90%]':32s} {'KS (chance)':14s} "
          f"{'shift':>6s} {'modes differ':>12s}  {'95% covered: run / ref':>22s}")  # fmt: skip
    for j, name in enumerate(names):
        s = np.array([r[name]["sigma_ratio"] for _, r in rows])
        ks = np.array([r[name]["ks"] for _, r in rows])
        chance = np.array([r[name]["ks_chance"] for _, r in rows])
        shift = np.array([r[name]["mean_shift"] for _, r in rows])
        differ = [k for k, r in rows if r[name]["modes"] != r[name]["ref_modes"]]
        cov_run = np.mean(np.abs(pr[:, j] - 0.5) < 0.475)
        cov_ref = np.mean(np.abs(pf[:, j] - 0.5) < 0.475)
        q10, q50, q90 = np.quantile(s, [0.1, 0.5, 0.9])
        print(f"{name:14s} {q50:6.3f} [{q10:5.3f}, {q90:5.3f}]{'':14s} "
              f"{np.median(ks):.3f} ({np.median(chance):.3f}) {np.median(np.abs(shift)):6.2f} "
              f"{len(differ):12d}  {cov_run:10.3f} / {cov_ref:.3f}")  # fmt: skip
    print("per catalogue, sigma ratio (modes run/ref where they differ):")
    for k, r in rows:
        cells = [f"{r[n]['sigma_ratio']:.2f}" + (f"({r[n]['modes']}/{r[n]['ref_modes']})"
                 if r[n]["modes"] != r[n]["ref_modes"] else "") for n in names]  # fmt: skip
        print(f"  r{k:04d} " + " ".join(cells) + f"  [{engines[k]}]")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fit")
    c = sub.add_parser("compare")
    for p in (f, c):
        p.add_argument("run")
        p.add_argument("run_dir")
        p.add_argument("ref_dir")
    f.add_argument("--n", type=int, default=30)
    f.add_argument("--nlive", type=int, default=1000)
    f.add_argument("--workers", type=int, default=2)
    f.add_argument("--engine", choices=sorted(REFERENCE_SAMPLERS), default="nautilus")
    a = ap.parse_args(argv)
    if a.cmd == "fit":
        fit(a.run, a.run_dir, a.ref_dir, a.n, a.nlive, a.workers, a.engine)
    else:
        compare(a.run, a.run_dir, a.ref_dir)


if __name__ == "__main__":
    main()
