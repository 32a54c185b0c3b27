"""Why does a simulation-based calibration fail? Two checks that take the nested sampler out.

    .venv/bin/python benchmarks/sbc_diagnostics.py conditional RUN [--realisations N] [--params P,Q]
    .venv/bin/python benchmarks/sbc_diagnostics.py mcmc RUN DIR [--steps 4000]
    .venv/bin/python benchmarks/sbc_diagnostics.py wilks RUN [--realisations N] [--source-plane]
    .venv/bin/python benchmarks/sbc_diagnostics.py pair RUN A,B [--realisations N] [--dynesty]

``conditional`` is sampler-free: for each realisation of a calibration run file (truths drawn
from the model's prior) it computes the posterior of one parameter with every other parameter at
its truth, on a grid in that parameter's unit-cube coordinate (refined once about the posterior
mass), and prints the coverage of its central 50/68/95% intervals and the KS p of the truths'
ranks. The conditional posterior is calibrated for the conditional prior whatever the other
parameters are, so a failure here means the likelihood is not the density the simulator draws
from (or the prior not the truths' distribution); a pass with a failing SBC points at the
posterior computation. Only parameters with a one-dimensional prior can be conditioned on this
way (not a circle's x or y).

``wilks`` is sampler-free too: for each realisation it maximises ln L locally from the truth,
within the prior's support (Nelder–Mead in parameters scaled by 1″, 10% of the mass, 0.5 in
concentration), and prints the
distribution of 2[ln L(max) − ln L(truth)], which for a likelihood that is the simulator's
density follows χ²_D (mean D; the share beyond χ²_D's 99.9% point 0.1%). ``--source-plane``
fits the same catalogues with the old noise treatment (σ_n in quadrature with σ_int in the
source plane, galaxies with |e| ≥ 1 left out), for a before/after in one run.

``pair`` is sampler-free as well, one step further than ``conditional``: the posterior of two
parameters A and B with every other at its truth, on a grid in their unit-cube coordinates
(300 × 300 over the square, then 600 × 600 over the box that holds its mass: a 400 × 400 grid
over the square was off by 0.27 in PIT on the thin M–c ridge of a 2×10¹⁴ M☉ halo),
and the coverage of each one's marginal over the other (the M–c degeneracy of a
halo: ``main.m200,main.c200``). ``--dynesty`` fits the same two-parameter problem (the others
fixed at the truth in the model) with the run's own sampler settings, so grid and sampler are
compared on the same catalogues: a grid that passes where the sampler fails puts the fault in
the sampler; ``--sampler '{sample: unif, nlive: 500}'`` replaces settings of the model's.

``mcmc`` re-samples the posterior of every finished fit of a run directory with a stretch-move
ensemble (64 walkers, ``--steps`` steps, the first fifth dropped; ``fit_settings.stretch_mcmc``)
started from 64 draws of the fit's own weighted samples, and prints, per parameter, the
coverage of the nested-sampling posterior and of the MCMC one side by side, the median and 10%
quantile of σ_NS/σ_MCMC, and a mixing check (the two halves of the chain, difference of means in
σ). The chain starts in the nested sampler's answer, so it corrects a posterior that is too
narrow or displaced within its mode, not modes the nested sampler never found.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fit_settings import stretch_mcmc, unit_cube_logp  # noqa: E402

from bayeswl.analysis.calibration import pit, sbc_summary  # noqa: E402
from bayeswl.batch.runspec import RunSpec, load_run  # noqa: E402
from bayeswl.batch.store import RunStore  # noqa: E402
from bayeswl.batch.tasks import make_tasks, pin_threads, task_payload  # noqa: E402
from bayeswl.config import field_from_dict  # noqa: E402
from bayeswl.fit import truth_vector  # noqa: E402
from bayeswl.likelihood import PriorTransform, build_likelihood  # noqa: E402
from bayeswl.model import ModelSpace  # noqa: E402
from bayeswl.priors import Circle, Fixed  # noqa: E402
from bayeswl.results import load_result  # noqa: E402
from bayeswl.simulate import simulate  # noqa: E402

GRID = 4001


def task_catalogue(run: RunSpec, realisation: int):
    """The task of one realisation (the run's first configuration and model) and its catalogue,
    simulated again from the task's seeds."""
    task = next(t for t in make_tasks(run) if t.realisation == realisation)
    payload = task_payload(run, task)
    return task, simulate(field_from_dict(payload["field"], source=run.source), realisation)


def task_problem(run: RunSpec, realisation: int):
    """The task of one realisation (the run's first configuration and model): its space,
    likelihood, truth vector and key."""
    task, table = task_catalogue(run, realisation)
    space = ModelSpace(run.model_config(task.model, table.meta["truth"]))
    like = build_likelihood(space, table)
    return space, like, truth_vector(space.names, table.meta["truth"]), task.key


def coverage_line(name: str, pits: np.ndarray) -> str:
    """Coverage at 50/68/95% with the pull in binomial σ, and the KS p of the ranks."""
    s = sbc_summary(pits)
    cells = [f"{s[f'coverage_{lv}']['fraction']:.3f} ({s[f'coverage_{lv}']['pull']:+.1f})"
             for lv in (50, 68, 95)]  # fmt: skip
    return f"{name:18s} " + "  ".join(cells) + f"  KS p {s['ks_uniform_p']:.3f}"


def _conditional_pit(space, like, truth: np.ndarray, j: int) -> float:
    """Rank of the truth in p(θ_j | data, θ_-j = truth), on a grid in the unit-cube coordinate
    of θ_j (prior density 1 there), refined once to where the mass is."""
    lo, hi = 0.0, 1.0
    for _ in range(2):
        u = np.linspace(lo, hi, GRID)[1:-1] if lo == 0.0 else np.linspace(lo, hi, GRID)
        cube = np.full((u.size, space.ndim), 0.5)
        cube[:, j] = u
        theta = np.repeat(truth[None], u.size, axis=0)
        theta[:, j] = space.transform(cube)[:, j]
        logl = like.batch(theta)
        w = np.exp(logl - logl.max())
        w /= w.sum()
        c = np.cumsum(w)
        i0 = max(int(np.searchsorted(c, 1e-12)) - 2, 0)
        i1 = min(int(np.searchsorted(c, 1 - 1e-12)) + 2, u.size - 1)
        lo, hi = u[i0], u[i1]
    return float(np.sum(w[theta[:, j] < truth[j]]))


def conditional_pits(
    run_path: str, realisations: int | None = None, params: list[str] | None = None
) -> dict[str, np.ndarray]:
    """Conditional-posterior ranks of the truth, per parameter with a one-dimensional prior
    (all of them unless ``params``), over the first ``realisations`` of a calibration run."""
    run = load_run(run_path)
    n = realisations or run.realisations
    space = ModelSpace(run.model_config(make_tasks(run)[0].model, {}))
    one_d = [f"{h.name}.{p}" for h in space.config.halos for p, prior in h.priors.items()
             if not isinstance(prior, Circle | Fixed)]  # fmt: skip
    names = params or [p for p in space.names if p in one_d]
    bad = [p for p in names if p not in one_d]
    if bad:
        raise SystemExit(f"{run_path}: no one-dimensional prior for {', '.join(bad)}")
    pits: dict[str, list[float]] = {p: [] for p in names}
    for k in range(n):
        sp, like, truth, _ = task_problem(run, k)
        for p in names:
            pits[p].append(_conditional_pit(sp, like, truth, sp.names.index(p)))
    return {p: np.array(v) for p, v in pits.items()}


PAIR_GRID = 600


def _pair_one(job: tuple[str, int, list[str], bool, dict]) -> dict:
    pin_threads()
    run_path, k, pair, with_dynesty, sampler = job
    space, like, truth, _ = task_problem(load_run(run_path), k)
    cols = [space.names.index(p) for p in pair]
    lo, hi = np.zeros(2), np.ones(2)
    for size in (PAIR_GRID // 2, PAIR_GRID):  # the whole square, then the box of its mass
        ga, gb = (lo[i] + (np.arange(size) + 0.5) / size * (hi[i] - lo[i]) for i in (0, 1))
        ua, ub = (a.ravel() for a in np.meshgrid(ga, gb, indexing="ij"))
        cube = np.full((ua.size, space.ndim), 0.5)
        cube[:, cols[0]], cube[:, cols[1]] = ua, ub
        vals = space.transform(cube)
        theta = np.repeat(truth[None], ua.size, axis=0)
        theta[:, cols] = vals[:, cols]
        logl = like.batch(theta)
        w = np.exp(logl - logl.max())
        w /= w.sum()
        mass = w > 1e-9 * w.max()
        for i, u in enumerate((ua, ub)):
            step = (hi[i] - lo[i]) / size
            lo[i], hi[i] = max(u[mass].min() - 2 * step, 0.0), min(u[mass].max() + 2 * step, 1.0)
    out = {"grid": np.array([pit(theta[:, [c]], w, truth[[c]])[0] for c in cols]),
           "truth": truth[cols]}  # fmt: skip
    if with_dynesty:
        out["dynesty"] = _pair_dynesty(run_path, k, pair, sampler)
    return out


def _pair_dynesty(run_path: str, k: int, pair: list[str], sampler: dict) -> np.ndarray:
    """PITs of the pair from the run's sampler on the model with every other parameter fixed at
    the truth of realisation k."""
    from bayeswl.config import model_from_dict
    from bayeswl.fit import fit_catalogue

    run = load_run(run_path)
    task, table = task_catalogue(run, k)
    d = run.model_dict(task.model, table.meta["truth"])
    t = table.meta["truth"]
    for hname, h in d["halos"].items():
        for par in list(h):
            if par == "position" and not {f"{hname}.x", f"{hname}.y"} & set(pair):
                del h["position"]
                h["x"], h["y"] = float(t[hname]["x"]), float(t[hname]["y"])
            elif (
                par not in ("profile", "position")
                and par in t[hname]
                and (f"{hname}.{par}" not in pair)
            ):
                h[par] = float(t[hname][par])
    d["statements"] = []
    d["sampler"] = {**d.get("sampler", {}), **sampler}
    model = model_from_dict(d, source=f"{run_path} [pair {','.join(pair)}]")
    res = fit_catalogue(table, model, seed=task.sampler_seed, progress=False)
    return pit(res.samples["params"], res.weights(), res.truth)


def pair(
    run_path: str, names: list[str], realisations: int | None, with_dynesty: bool, sampler: dict
) -> None:
    run = load_run(run_path)
    n = realisations or run.realisations
    jobs = [(run_path, k, names, with_dynesty, sampler) for k in range(n)]
    with ProcessPoolExecutor(2) as pool:
        rows = list(pool.map(_pair_one, jobs))
    print(f"== {run_path}: {n} realisations, the posterior of {', '.join(names)} with every other "
          "parameter at its truth; 50/68/95% (pull), KS p")  # fmt: skip
    for how in ("grid", "dynesty") if with_dynesty else ("grid",):
        stack = np.array([r[how] for r in rows])
        for j, p in enumerate(names):
            print(coverage_line(f"{p} {how}", stack[:, j]))
    if with_dynesty:
        d = np.array([r["dynesty"] - r["grid"] for r in rows])
        a = np.abs(d)
        cells = [
            f"{p} {np.median(a[:, j]):.4f} (max {a[:, j].max():.3f})" for j, p in enumerate(names)
        ]
        print("dynesty − grid PIT per realisation: median |Δ| " + ", ".join(cells))
        for k in np.argsort(-a.max(axis=1))[:5]:
            r = rows[k]
            print(f"  r{k:04d} truth {r['truth']}: PIT grid {np.round(r['grid'], 3)}, "
                  f"dynesty {np.round(r['dynesty'], 3)}")  # fmt: skip


def conditional(run_path: str, realisations: int | None, params: list[str] | None) -> None:
    pits = conditional_pits(run_path, realisations, params)
    n = len(next(iter(pits.values())))
    print(f"== {run_path}: conditional posteriors of {n} realisations; 50/68/95% (pull), KS p")
    for p, v in pits.items():
        print(coverage_line(p, v))


def _mcmc_one(job: tuple[str, str, int, int]):
    run_path, out_dir, k, steps = job
    pin_threads()
    space, like, truth, key = task_problem(load_run(run_path), k)
    res = load_result(RunStore(Path(out_dir)).result_path(key))
    transform = PriorTransform(space)
    logp = unit_cube_logp(like, transform)
    rng = np.random.default_rng(1000 + k)
    w = res.weights()
    start = res.samples["u"][rng.choice(len(w), 64, p=w)]
    chain = stretch_mcmc(logp, start, steps, rng)[steps // 5 :]
    draws = transform.batch(chain.reshape(-1, chain.shape[-1]))
    half = len(draws) // 2
    sd_mc = draws.std(0)
    return {
        "pit_ns": pit(res.samples["params"], w, truth),
        "pit_mc": pit(draws, np.full(len(draws), 1.0 / len(draws)), truth),
        "sd_ratio": res.estimates["std"] / sd_mc,
        "mix": np.abs(draws[:half].mean(0) - draws[half:].mean(0)) / sd_mc,
        "names": res.param_names,
    }


def mcmc(run_path: str, out_dir: str, steps: int) -> None:
    run = load_run(run_path)
    done = set(RunStore(Path(out_dir)).done_keys())
    reals = [t.realisation for t in make_tasks(run) if t.key in done]
    with ProcessPoolExecutor(2) as ex:
        rows = list(ex.map(_mcmc_one, [(run_path, out_dir, k, steps) for k in reals]))
    names = rows[0]["names"]
    stack = {f: np.array([r[f] for r in rows]) for f in ("pit_ns", "pit_mc", "sd_ratio", "mix")}
    print(f"== {out_dir}: {len(rows)} fits, MCMC 64 x {steps}; 50/68/95% (pull), KS p")
    for j, p in enumerate(names):
        print(coverage_line(f"{p} NS", stack["pit_ns"][:, j]))
        print(coverage_line(f"{p} MCMC", stack["pit_mc"][:, j]) +
              f"  σ_NS/σ_MCMC median {np.median(stack['sd_ratio'][:, j]):.3f}, 10% "
              f"{np.quantile(stack['sd_ratio'][:, j], 0.1):.3f}; halves differ "
              f"{np.median(stack['mix'][:, j]):.2f}σ")  # fmt: skip


def _scales(space, truth: np.ndarray) -> np.ndarray:
    out = []
    for name, t in zip(space.names, truth, strict=True):
        par = name.split(".")[-1]
        out.append(1.0 if par in ("x", "y") else 0.1 * abs(t) if par.startswith("m") else 0.5)
    return np.array(out)


def _wilks_one(job: tuple[str, int, bool]) -> float:
    from scipy.optimize import minimize

    pin_threads()
    run_path, k, source_plane = job
    space, like, truth, _ = task_problem(load_run(run_path), k)
    if source_plane:  # the old treatment: σ_n added to σ_int in the source plane
        keep = np.abs(like.e) < 1
        sig = float(np.hypot(like.sigma, np.max(like.sigma_noise)))
        like = type(like)(space, like.x[keep], like.y[keep], like.e[keep],
                          np.broadcast_to(like.beta, like.x.shape)[keep], sig)  # fmt: skip
    scale = _scales(space, truth)
    at_truth = like(truth)

    def f(z):  # within the prior's support: weakly constrained parameters (a sub-halo's c200)
        theta = truth + z * scale  # otherwise wander far outside it, where Wilks says nothing
        if not np.isfinite(space.log_prior(theta[None, :])[0]):
            return 1e300
        v = like(theta)
        return -v if np.isfinite(v) else 1e300

    z = np.zeros(truth.size)
    for _ in range(2):  # a restart from the first optimum
        simplex = np.vstack([z, z + 0.5 * np.eye(truth.size)])
        res = minimize(f, z, method="Nelder-Mead", options={
            "initial_simplex": simplex, "xatol": 1e-4, "fatol": 1e-7,
            "maxfev": 2000 * truth.size, "adaptive": True})  # fmt: skip
        z = res.x
    return float(2.0 * (-res.fun - at_truth))


def wilks(run_path: str, realisations: int | None, source_plane: bool) -> None:
    from scipy import stats

    run = load_run(run_path)
    n = realisations or run.realisations
    dim = ModelSpace(run.model_config(make_tasks(run)[0].model, {})).ndim
    with ProcessPoolExecutor(2) as pool:
        gaps = np.array(list(pool.map(_wilks_one, [(run_path, k, source_plane) for k in range(n)])))
    q999 = stats.chi2(dim).ppf(0.999)
    mean_err = np.sqrt(2 * dim / n)
    form = "source-plane noise (old)" if source_plane else "the fitted likelihood"
    print(f"== {run_path}: {n} realisations, {form}; 2[lnL(max) - lnL(truth)] vs chi2_{dim}")
    print(
        f"mean {gaps.mean():.2f} (chi2: {dim} +- {mean_err:.2f}), median {np.median(gaps):.2f}, "
        f"max {gaps.max():.1f}, beyond the 99.9% point {np.mean(gaps > q999):.3f} "
        f"({int(np.sum(gaps > q999))}), KS p {stats.kstest(gaps, stats.chi2(dim).cdf).pvalue:.3f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("conditional")
    c.add_argument("run")
    c.add_argument("--realisations", type=int)
    c.add_argument("--params", type=lambda s: s.split(","))
    m = sub.add_parser("mcmc")
    m.add_argument("run")
    m.add_argument("dir")
    m.add_argument("--steps", type=int, default=4000)
    pr = sub.add_parser("pair")
    pr.add_argument("run")
    pr.add_argument("pair", type=lambda s: s.split(","))
    pr.add_argument("--realisations", type=int)
    pr.add_argument("--dynesty", action="store_true")
    pr.add_argument("--sampler", type=yaml.safe_load, default={},
                    help="sampler settings over the model's (YAML)")  # fmt: skip
    w = sub.add_parser("wilks")
    w.add_argument("run")
    w.add_argument("--realisations", type=int)
    w.add_argument("--source-plane", action="store_true")
    a = ap.parse_args()
    if a.cmd == "conditional":
        conditional(a.run, a.realisations, a.params)
    elif a.cmd == "pair":
        pair(a.run, a.pair, a.realisations, a.dynesty, a.sampler)
    elif a.cmd == "wilks":
        wilks(a.run, a.realisations, a.source_plane)
    else:
        mcmc(a.run, a.dir, a.steps)


if __name__ == "__main__":
    main()
