"""Why does a simulation-based calibration fail? Two checks that take the nested sampler out.

    .venv/bin/python benchmarks/sbc_diagnostics.py conditional RUN [--realisations N] [--params P,Q]
    .venv/bin/python benchmarks/sbc_diagnostics.py mcmc RUN DIR [--steps 4000]
    .venv/bin/python benchmarks/sbc_diagnostics.py wilks RUN [--realisations N] [--source-plane]
    .venv/bin/python benchmarks/sbc_diagnostics.py pair RUN A,B [--realisations N] [--dynesty]
    .venv/bin/python benchmarks/sbc_diagnostics.py importance RUN DIR [--draws 20000] [--save F]
    .venv/bin/python benchmarks/sbc_diagnostics.py missed RUN DIR
    .venv/bin/python benchmarks/sbc_diagnostics.py photoz RUN [--realisations N]
    .venv/bin/python benchmarks/sbc_diagnostics.py information RUN [--draws 100000]
    .venv/bin/python benchmarks/sbc_diagnostics.py prior RUN DIR [--realisations N]
    .venv/bin/python benchmarks/sbc_diagnostics.py refit RUN DIR --sampler '{walks: 100}'
        [--every 10] [--realisations N]
    .venv/bin/python benchmarks/sbc_diagnostics.py split DIR --by std:main.x [--bins 5]
    .venv/bin/python benchmarks/sbc_diagnostics.py null DIR [--sims 2000]

``conditional`` is sampler-free: for each realisation of a calibration run file (truths drawn
from the model's prior) it computes the posterior of one parameter with every other parameter at
its truth, on a grid in that parameter's unit-cube coordinate (refined once about the posterior
mass), and prints the coverage of its central 50/68/95% intervals and the KS p of the truths'
ranks. The conditional posterior is calibrated for the conditional prior whatever the other
parameters are, so a failure here means the likelihood is not the density the simulator draws
from (or the prior not the truths' distribution); a pass with a failing SBC points at the
posterior computation. Only parameters with a one-dimensional prior can be conditioned on this
way (not a circle's x or y).

``split`` reads a calibration run's results only: the coverage and E[(mean − truth)²/var] of
every parameter in quantile bins of a statistic of the data, ``std:P`` (P's posterior σ) or
``mean:P`` (its posterior mean), by :func:`bayeswl.analysis.calibration.split_by_statistic`.
Calibrated posteriors cover their truths in every bin of any such statistic; a shortfall
confined to one bin locates it, one spread evenly over the bins is global.

``null`` reads a calibration run's results only: how often posteriors that *are* calibrated,
in a run of this size with these parameters' dependence, fail the coverage criteria of
:func:`bayeswl.analysis.calibration.sbc_verdict` by chance, and how unusual the run's own
count of coverages beyond −2σ and its parameter-mean 95% pull are under that null
(:func:`bayeswl.analysis.calibration.null_rates`).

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

``importance`` re-weights every finished fit of a run directory to the exact posterior of its
catalogue by importance sampling (:func:`bayeswl.analysis.reference.importance_reference`: a
defensive mixture of Student-t kernels, 1.5× Scott's width, about 2000 points resampled from the
fit, and 10% uniform draws on the unit cube; 20 000 draws, PSIS-smoothed weights). Where the
Pareto k is below 0.7 the re-weighted posterior is exact within the proposal's reach (which is
wider and heavier-tailed than the fit), so it corrects a fit that is too narrow within its modes
or has lost a ridge's tail, but not a mode neither reaches. It prints the SBC of the fits and of
the re-weighted posteriors side by side with the acceptance verdict of each
(:func:`bayeswl.analysis.calibration.sbc_verdict`), and per parameter σ(fit)/σ(IS) and the KS
distance over the fits with reliable weights. Cost: ~5 s per fit (most of it the proposal's
density at 20 000 × 2000 kernel pairs).

``missed`` looks for regions of high likelihood that a fit never reached: per fit, ln L
maximised locally from the truth (as ``wilks`` does) against the largest ln L among the fit's
samples. A fit's largest ln L lies a few tenths below the maximum (its samples are the
posterior's; in 8 dimensions ~0.5 below); a gap of several units is a region the fit has no
sample of (a mode, or a spike of a galaxy on a critical curve).

``photoz`` checks the redshift marginalisation of a run whose model fits photometric (or
population) redshifts: the few Gauss nodes in β per galaxy of :mod:`bayeswl.redshifts`, which
the likelihood uses, against the marginalisation over a 200-point z grid
(``ShearLikelihood.redshift_marginal``), at the truth and at the nodes' local maximum.

``information`` is the information equality galaxy by galaxy (sampler-free, and without the
catalogue: :mod:`bayeswl.analysis.information`): for a source at given κ and |g| (outside, next
to and inside a critical curve), shapes drawn by the run's simulator and scored by its
likelihood; E[s²]/E[−H] per lens direction is 1 and the mean score 0 for a likelihood that is
the simulator's density, and > 1 where the posterior it gives is too narrow (< 1, too wide).

``prior`` sets every finished fit's coverage beside the coverage its prior would give on the
same truths (:func:`bayeswl.analysis.calibration.prior_control`): a parameter the data barely
constrain (a sub-halo's concentration) has PITs close to the truths' prior CDFs, so a shortfall
in its coverage that the prior shares belongs to the draw of truths; the paired difference has
mean 0 for calibrated posteriors and a much smaller error than the binomial one there.

``refit`` fits every ``--every``-th finished realisation of a run again (the same catalogue and
sampler seed) with other sampler settings, and prints per parameter the paired ratio of
posterior σ (new / stored, mean ± error over the fits), the 95% coverage and E[err²/var] of
both on the subset, and the parameter-mean 68% and 95% coverage of both: a strided subset is an
unbiased SBC sample, so this measures what more sampler effort does to the run's posteriors on
the same catalogues at a fraction of a new run's cost.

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
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fit_settings import stretch_mcmc, unit_cube_logp  # noqa: E402

from bayeswl.analysis.calibration import (  # noqa: E402
    null_rates,
    pit,
    position_variance_ratios,
    prior_control,
    sbc_summary,
    sbc_verdict,
    split_by_statistic,
)
from bayeswl.batch.runspec import RunSpec, load_run  # noqa: E402
from bayeswl.batch.store import RunStore  # noqa: E402
from bayeswl.batch.tasks import make_tasks, pin_threads, task_payload  # noqa: E402
from bayeswl.batch.tasks import task_catalogue as simulated_catalogue  # noqa: E402
from bayeswl.config import field_from_dict  # noqa: E402
from bayeswl.estimators import weighted_mean_std  # noqa: E402
from bayeswl.fit import truth_vector  # noqa: E402
from bayeswl.likelihood import PriorTransform, build_likelihood  # noqa: E402
from bayeswl.model import ModelSpace  # noqa: E402
from bayeswl.priors import Circle, Fixed  # noqa: E402
from bayeswl.results import load_result  # noqa: E402

GRID = 4001
#: seed of the importance-sampling references (with the realisation: one stream each)
IMPORTANCE_SEED = 20261217
#: Pareto k below which an importance-sampled estimate is reliable (Vehtari et al. 2024)
KHAT_RELIABLE = 0.7


def task_catalogue(run: RunSpec, realisation: int):
    """The task of one realisation (the run's first configuration and model) and its catalogue,
    simulated again from the task's seeds; a realisation beyond the run file's count is drawn
    as a longer run would draw it (each realisation's seeds depend on its index only)."""
    if realisation >= run.realisations:
        run = run.shrink(realisations=realisation + 1)
    task = next(t for t in make_tasks(run) if t.realisation == realisation)
    payload = task_payload(run, task)
    field = field_from_dict(payload["field"], source=run.source)
    return task, simulated_catalogue(field, realisation)


def task_problem(run: RunSpec, realisation: int):
    """The task of one realisation (the run's first configuration and model): its space,
    likelihood, truth vector and key."""
    task, table = task_catalogue(run, realisation)
    space = ModelSpace(run.model_config(task.model, table.meta["truth"]))
    like = build_likelihood(space, table)
    return space, like, truth_vector(space.names, table.meta["truth"]), task.key


def finished_tasks(run: RunSpec, out_dir: str) -> list:
    """Tasks of the run's first model with a result in ``out_dir`` (a run resumed with
    ``--realisations N`` needs ``run.shrink(realisations=N)`` to list all of them)."""
    tasks = make_tasks(run)
    done = set(RunStore(Path(out_dir)).done_keys())
    return [t for t in tasks if t.key in done and t.model == tasks[0].model]


def finished_realisations(run_path: str, out_dir: str) -> list[int]:
    """Realisations of the run's first configuration and model with a result in ``out_dir``."""
    return [t.realisation for t in finished_tasks(load_run(run_path), out_dir)]


def fit_with_sampler(run_path: str, table, task, model: dict, sampler: dict, label: str):
    """Fit ``table`` with the model mapping ``model`` under ``sampler`` settings over its own
    and the task's sampler seed (the stored fit's, so ``{}`` repeats it bit for bit)."""
    from bayeswl.config import model_from_dict
    from bayeswl.fit import fit_catalogue

    model = {**model, "sampler": {**model.get("sampler", {}), **sampler}}
    config = model_from_dict(model, source=f"{run_path} [{label}]")
    return fit_catalogue(table, config, seed=task.sampler_seed, progress=False)


def fit_problem(run_path: str, out_dir: str, k: int):
    """:func:`task_problem` of realisation k and its finished fit: space, likelihood, truth
    vector and the result."""
    space, like, truth, key = task_problem(load_run(run_path), k)
    return space, like, truth, load_result(RunStore(Path(out_dir)).result_path(key))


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
    with ProcessPoolExecutor(2) as pool:
        rows = list(pool.map(_conditional_one, [(run_path, k, names) for k in range(n)]))
    return {p: np.array([r[j] for r in rows]) for j, p in enumerate(names)}


def _conditional_one(job: tuple[str, int, list[str]]) -> list[float]:
    pin_threads()
    run_path, k, names = job
    sp, like, truth, _ = task_problem(load_run(run_path), k)
    return [_conditional_pit(sp, like, truth, sp.names.index(p)) for p in names]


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
    res = fit_with_sampler(run_path, table, task, d, sampler, f"pair {','.join(pair)}")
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
    space, like, truth, res = fit_problem(run_path, out_dir, k)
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
    reals = finished_realisations(run_path, out_dir)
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


def _importance_one(job: tuple[str, str, int, int]) -> dict:
    from bayeswl.analysis.reference import compare_to_reference, importance_reference

    run_path, out_dir, k, draws = job
    pin_threads()
    space, like, truth, res = fit_problem(run_path, out_dir, k)
    transform = PriorTransform(space)
    w = res.weights()
    rng = np.random.default_rng([IMPORTANCE_SEED, k])
    ref = importance_reference(unit_cube_logp(like, transform), res.samples["u"], w, rng,
                               n_draws=draws)  # fmt: skip
    keep = np.isfinite(ref.log_weights)
    params, rw = transform.batch(ref.u[keep]), ref.weights[keep]
    cmp = compare_to_reference(res.param_names, res.samples["params"], w, params, rw)
    mean, sd = weighted_mean_std(params, rw)
    return {
        "realisation": k, "names": res.param_names, "truth": truth,
        "pit_ns": pit(res.samples["params"], w, truth), "pit_is": pit(params, rw, truth),
        "mean_ns": res.estimates["mean"], "sd_ns": res.estimates["std"],
        "mean_is": mean, "sd_is": sd,
        "sigma_ratio": np.array([cmp[n]["sigma_ratio"] for n in res.param_names]),
        "ks": np.array([cmp[n]["ks"] for n in res.param_names]),
        "ks_chance": cmp[res.param_names[0]]["ks_chance"],
        "khat": ref.khat, "ess": ref.ess,
        "dlogz": (ref.log_z - float(res.attrs.get("log_prior_volume", 0.0))) - res.logz,
    }  # fmt: skip


def _verdict_lines(rows: list[dict], how: str) -> list[str]:
    names = rows[0]["names"]
    pits = {n: np.array([r[f"pit_{how}"][j] for r in rows]) for j, n in enumerate(names)}
    ratios = position_variance_ratios(names, [r[f"mean_{how}"] for r in rows],
                                      [r[f"sd_{how}"] for r in rows],
                                      [r["truth"] for r in rows])  # fmt: skip
    v = sbc_verdict(pits, ratios)
    out = [coverage_line(f"{n} {how.upper()}", u) for n, u in pits.items()]
    out.append(f"{how.upper()} mean coverage over parameters: " + ", ".join(
        f"{lv}% {c['fraction']:.3f} ± {c['error']:.3f} ({c['pull']:+.1f})"
        for lv, c in v["mean_coverage"].items()))  # fmt: skip
    out.append(f"{how.upper()} E[var]/E[err²]: " + ", ".join(
        f"{n} {r['ratio']:.2f} ± {r['error']:.2f}" for n, r in ratios.items()))  # fmt: skip
    verdict = "PASS" if v["passes"] else "FAIL: " + "; ".join(v["failures"])
    out.append(f"{how.upper()} verdict: {verdict}")
    return out


def importance(run_path: str, out_dir: str, draws: int, save: str | None) -> None:
    """Each finished fit of a calibration run re-weighted to its exact posterior by importance
    sampling from a widened proposal built from the fit (:func:`importance_reference`); the SBC
    of the fits and of the re-weighted posteriors side by side, and per parameter σ(fit)/σ(IS)."""
    reals = finished_realisations(run_path, out_dir)
    with ProcessPoolExecutor(2) as ex:
        rows = list(ex.map(_importance_one, [(run_path, out_dir, k, draws) for k in reals]))
    names = rows[0]["names"]
    khat = np.array([r["khat"] for r in rows])
    good = [r for r in rows if r["khat"] < KHAT_RELIABLE]
    print(f"== {out_dir}: {len(rows)} fits re-weighted by importance sampling ({draws} draws "
          f"each, seed {IMPORTANCE_SEED}); Pareto k < {KHAT_RELIABLE} in {len(good)}, median k "
          f"{np.median(khat):.2f}, max {khat.max():.2f}; median ESS "
          f"{np.median([r['ess'] for r in rows]):.0f}; ln Z(IS) − ln Z(fit) median "
          f"{np.median([r['dlogz'] for r in rows]):+.3f} (10–90% "
          f"{np.quantile([r['dlogz'] for r in rows], 0.1):+.3f} … "
          f"{np.quantile([r['dlogz'] for r in rows], 0.9):+.3f})")  # fmt: skip
    for how in ("ns", "is"):
        print("\n".join(_verdict_lines(rows, how)))
    sr = np.array([r["sigma_ratio"] for r in good])
    ks = np.array([r["ks"] for r in good])
    print(f"σ(fit)/σ(IS) over the {len(good)} fits with reliable weights: median (10–90%), "
          f"median KS (chance {np.median([r['ks_chance'] for r in good]):.3f})")  # fmt: skip
    for j, n in enumerate(names):
        print(f"  {n:12s} {np.median(sr[:, j]):.3f} ({np.quantile(sr[:, j], 0.1):.3f}–"
              f"{np.quantile(sr[:, j], 0.9):.3f})  KS {np.median(ks[:, j]):.3f}")  # fmt: skip
    if save:
        Path(save).write_text(json.dumps(
            [{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()}
             for r in rows], indent=1))  # fmt: skip


def _scales(space, truth: np.ndarray) -> np.ndarray:
    out = []
    for name, t in zip(space.names, truth, strict=True):
        par = name.split(".")[-1]
        out.append(1.0 if par in ("x", "y") else 0.1 * abs(t) if par.startswith("m") else 0.5)
    return np.array(out)


def local_max(space, like, start: np.ndarray) -> tuple[float, np.ndarray]:
    """ln L maximised locally from ``start`` within the prior's support (Nelder–Mead in
    parameters scaled by :func:`_scales`, restarted once from its first optimum)."""
    from scipy.optimize import minimize

    scale = _scales(space, start)

    def f(z):  # within the prior's support: weakly constrained parameters (a sub-halo's c200)
        theta = start + z * scale  # otherwise wander far outside it, where Wilks says nothing
        if not np.isfinite(space.log_prior(theta[None, :])[0]):
            return 1e300
        v = like(theta)
        return -v if np.isfinite(v) else 1e300

    z = np.zeros(start.size)
    for _ in range(2):  # a restart from the first optimum
        simplex = np.vstack([z, z + 0.5 * np.eye(start.size)])
        res = minimize(f, z, method="Nelder-Mead", options={
            "initial_simplex": simplex, "xatol": 1e-4, "fatol": 1e-7,
            "maxfev": 2000 * start.size, "adaptive": True})  # fmt: skip
        z = res.x
    return float(-res.fun), start + z * scale


def _wilks_one(job: tuple[str, int, bool]) -> float:
    pin_threads()
    run_path, k, source_plane = job
    space, like, truth, _ = task_problem(load_run(run_path), k)
    if source_plane:  # the old treatment: σ_n added to σ_int in the source plane
        keep = np.abs(like.e) < 1
        sig = float(np.hypot(like.sigma, np.max(like.sigma_noise)))
        like = type(like)(space, like.x[keep], like.y[keep], like.e[keep],
                          np.broadcast_to(like.beta, like.x.shape)[keep], sig)  # fmt: skip
    return float(2.0 * (local_max(space, like, truth)[0] - like(truth)))


def _missed_one(job: tuple[str, str, int]) -> dict:
    pin_threads()
    run_path, out_dir, k = job
    space, like, truth, res = fit_problem(run_path, out_dir, k)
    best, at = local_max(space, like, truth)
    logl = res.samples["logl"]
    return {
        "realisation": k, "gap": best - float(np.max(logl)), "at": at,
        "fit_best": res.samples["params"][int(np.argmax(logl))], "sd": res.estimates["std"],
        "pit": pit(res.samples["params"], res.weights(), truth), "names": res.param_names,
    }  # fmt: skip


def missed(run_path: str, out_dir: str) -> None:
    """Regions of high likelihood that a run's fits never reached: per fit, ln L maximised
    locally from the truth against the largest ln L the sampler found. A sampler that explores
    its posterior has met a point as good as any near the truth (its live set ends at the
    maximum); a gap > 1 is a region of the posterior the fit has no sample of."""
    reals = finished_realisations(run_path, out_dir)
    with ProcessPoolExecutor(2) as ex:
        rows = list(ex.map(_missed_one, [(run_path, out_dir, k) for k in reals]))
    gap = np.array([r["gap"] for r in rows])
    names = rows[0]["names"]
    p = np.array([r["pit"] for r in rows])
    out95 = np.any((p < 0.025) | (p > 0.975), axis=1)
    print(f"== {out_dir}: {len(rows)} fits; ln L maximised from the truth − the fit's largest ln L")
    print(f"gap > 0.5 in {np.sum(gap > 0.5)}, > 1 in {np.sum(gap > 1)}, > 3 in {np.sum(gap > 3)}; "
          f"median {np.median(gap):+.2f}, max {gap.max():+.2f}")  # fmt: skip
    for lab, sel in (("gap > 1", gap > 1), ("gap <= 1", gap <= 1)):
        if sel.any():
            print(f"  {lab}: {sel.sum()} fits, a truth outside some 95% interval in "
                  f"{out95[sel].mean():.2f} of them")  # fmt: skip
    for i in np.argsort(-gap)[:8]:
        r = rows[i]
        moved = np.abs(r["at"] - r["fit_best"]) / r["sd"]
        far = int(np.argmax(moved))
        print(f"  r{r['realisation']:04d} gap {r['gap']:+.2f}; largest move {names[far]} "
              f"({moved[far]:.1f} posterior σ): fit's best {r['fit_best'][far]:.4g}, optimum "
              f"near the truth {r['at'][far]:.4g}")  # fmt: skip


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


def _photoz_one(job: tuple[str, int]) -> dict:
    from bayeswl import redshifts

    pin_threads()
    run_path, k = job
    run = load_run(run_path)
    task, table = task_catalogue(run, k)
    space = ModelSpace(run.model_config(task.model, table.meta["truth"]))
    like = build_likelihood(space, table)
    spec = space.config.likelihood
    z_grid = np.linspace(0.005, 4.0, 200)
    prior = redshifts.population_density(z_grid, spec.n_z.kind, spec.n_z.z_med)
    if spec.z_source == "population":
        pdf = np.repeat(prior[None, :], like.x.size, axis=0)
    else:
        if len(table) != like.x.size:
            raise SystemExit(f"r{k:04d}: the fit left galaxies out; photoz needs all")
        sigma = np.asarray(table["z_err"], float) if "z_err" in table.colnames else None
        pdf = redshifts.galaxy_pdfs(z_grid, np.asarray(table["z"], float), sigma,
                                    spec.photo_z_error, prior)  # fmt: skip
    truth = truth_vector(space.names, table.meta["truth"])
    best = local_max(space, like, truth)[1]
    pts = np.vstack([truth, best])
    approx, exact = like.batch(pts), like.redshift_marginal(pts, z_grid, pdf)
    return {"realisation": k, "approx": approx, "exact": exact, "dim": space.ndim}


def photoz(run_path: str, realisations: int | None) -> None:
    """The Gauss nodes in β of a run's redshift marginalisation against the whole z grid,
    sampler-free: per realisation, ln L of both at the truth and at the approximate likelihood's
    local maximum from the truth. Δ = ln L(approx) − ln L(exact); what a posterior feels is the
    change of Δ between the two points (a constant offset cancels)."""
    run = load_run(run_path)
    n = realisations or run.realisations
    with ProcessPoolExecutor(2) as pool:
        rows = list(pool.map(_photoz_one, [(run_path, k) for k in range(n)]))
    d = np.array([r["approx"] - r["exact"] for r in rows])
    ratio = np.array([r["exact"][1] - r["exact"][0] for r in rows])
    ratio_a = np.array([r["approx"][1] - r["approx"][0] for r in rows])
    dd = d[:, 1] - d[:, 0]
    print(f"== {run_path}: {n} realisations; Δ = ln L(beta nodes) − ln L(whole z grid)")
    print(f"Δ at the truth: mean {d[:, 0].mean():+.3f}, sd {d[:, 0].std():.3f}, "
          f"max |Δ| {np.abs(d[:, 0]).max():.3f}")  # fmt: skip
    print(f"Δ(max) − Δ(truth): mean {dd.mean():+.3f}, sd {dd.std():.3f}, "
          f"max |.| {np.abs(dd).max():.3f}")  # fmt: skip
    print(f"2[ln L(max) − ln L(truth)]: exact mean {2 * ratio.mean():.2f}, approximation "
          f"{2 * ratio_a.mean():.2f} (chi2_{rows[0]['dim']} mean {rows[0]['dim']}; the maximum "
          "is the approximation's)")  # fmt: skip


#: (κ, |g|) cells of ``information``: outside, next to and inside a critical curve, off the
#: boundaries of the likelihood's rules (|g| 0.6 and 0.8, where ln p jumps slightly)
INFO_CELLS = ((0.1, 0.05), (0.3, 0.3), (0.5, 0.65), (0.5, 0.82), (0.5, 0.9), (0.5, 0.94),
              (0.5, 0.96), (0.5, 0.97), (0.5, 1.03), (0.5, 1.1), (0.5, 1.3),
              (0.7, 2.0))  # fmt: skip


def _information_one(job: tuple[str, float, float, int, int]) -> tuple:
    from bayeswl.analysis.information import information_check

    pin_threads()
    run_path, kappa, gabs, draws, seed = job
    run = load_run(run_path)
    task, table = task_catalogue(run, 0)  # the likelihood's σ_int and σ_n as a fit sees them
    space = ModelSpace(run.model_config(task.model, table.meta["truth"]))
    like = build_likelihood(space, table)
    field = field_from_dict(task_payload(run, task)["field"], source=run.source)
    sn = float(np.median(np.broadcast_to(like.sigma_noise, like.x.shape)))
    r = information_check(space, kappa, gabs * (1 - kappa) * np.exp(0.7j), field.galaxies,
                          field.contaminants, sigma_int=float(like.sigma), sigma_noise=sn,
                          draws=draws, seed=seed)  # fmt: skip
    return kappa, gabs, r


def information(run_path: str, draws: int) -> None:
    """The information equality of a run's likelihood against its simulator, sampler-free and
    galaxy by galaxy (:func:`bayeswl.analysis.information.information_check`): at each cell of
    :data:`INFO_CELLS`, ``draws`` shapes drawn by the run's field (its σ_int, convention, bias,
    noise) and fitted with its model's σ_int and σ_n (the median of the first catalogue's).
    Per direction (lens strength, shear angle): E[s²]/E[−H] (1 for the simulator's density;
    > 1 a posterior too narrow, < 1 too wide) and the mean score in standard errors (0)."""
    jobs = [(run_path, k, g, draws, 100 + i) for i, (k, g) in enumerate(INFO_CELLS)]
    with ProcessPoolExecutor(2) as pool:
        rows = list(pool.map(_information_one, jobs))
    print(f"== {run_path}: information equality per galaxy, {draws} draws per cell")
    print(f"{'kappa':>6s} {'|g|':>5s} {'kept':>6s}   strength: E[s²]/E[−H] (E[s² + H] in se), "
          "mean score (se)   angle: the same")  # fmt: skip
    for kappa, gabs, r in rows:
        z, x = r.score / r.score_se, r.excess / r.excess_se
        print(f"{kappa:6.2f} {gabs:5.2f} {r.kept:6.3f}   {r.ratio[0]:7.3f} ({x[0]:+5.1f}) "
              f"{z[0]:+6.1f}       {r.ratio[1]:7.3f} ({x[1]:+5.1f}) {z[1]:+6.1f}")  # fmt: skip


def prior(run_path: str, out_dir: str, realisations: int | None) -> None:
    run = load_run(run_path)
    if realisations:  # a run resumed with --realisations N holds more than its file's count
        run = run.shrink(realisations=realisations)
    space = ModelSpace(run.model_config(make_tasks(run)[0].model, {}))
    store = RunStore(Path(out_dir))
    rows = []
    for t in finished_tasks(run, out_dir):
        res = load_result(store.result_path(t.key))
        rows.append((pit(res.samples["params"], res.weights(), res.truth), res.truth))
    u = np.array([r[0] for r in rows])
    cdf = space.prior_cdf(np.array([r[1] for r in rows]))
    print(
        f"== {out_dir}: {len(rows)} fits; coverage of the posterior | of the prior on the same "
        "truths | difference ± paired error (pull; binomial σ); corr(PIT, prior CDF)"
    )
    for name, u0 in cdf.items():
        c = prior_control(u[:, space.names.index(name)], u0)
        cells = []
        for lv in (50, 68, 95):
            x = c[f"coverage_{lv}"]
            cells.append(f"{lv}%: {x['posterior']:.3f} | {x['prior']:.3f} | "
                         f"{x['difference']:+.3f} ± {x['error']:.3f} ({x['pull']:+.1f}; "
                         f"{x['binomial_error']:.3f})")  # fmt: skip
        print(f"{name:12s} corr {c['correlation']:.2f}  " + "   ".join(cells))


def _refit_one(job: tuple[str, int, int, dict]) -> dict:
    pin_threads()
    run_path, n_real, k, sampler = job
    run = load_run(run_path).shrink(realisations=n_real)
    task, table = task_catalogue(run, k)
    model = run.model_dict(task.model, table.meta["truth"])
    res = fit_with_sampler(run_path, table, task, model, sampler, "refit")
    return {"pit": pit(res.samples["params"], res.weights(), res.truth),
            "mean": res.estimates["mean"], "std": res.estimates["std"]}  # fmt: skip


def refit(run_path: str, out_dir: str, sampler: dict, every: int, realisations: int | None):
    run = load_run(run_path)
    n_real = realisations or run.realisations
    run = run.shrink(realisations=n_real)
    chosen = finished_tasks(run, out_dir)[::every]
    store = RunStore(Path(out_dir))
    stored = [load_result(store.result_path(t.key)) for t in chosen]
    with ProcessPoolExecutor(2) as pool:
        new = list(pool.map(_refit_one, [(run_path, n_real, t.realisation, sampler)
                                         for t in chosen]))  # fmt: skip
    names = stored[0].param_names
    truth = np.array([r.truth for r in stored])
    sides = {
        "stored": (np.array([pit(r.samples["params"], r.weights(), r.truth) for r in stored]),
                   np.array([r.estimates["mean"] for r in stored]),
                   np.array([r.estimates["std"] for r in stored])),
        "refit": tuple(np.array([r[k] for r in new]) for k in ("pit", "mean", "std")),
    }  # fmt: skip
    print(
        f"== {out_dir}: {len(chosen)} fits (every {every}th) refitted with {sampler}; per "
        "parameter σ(refit)/σ(stored) mean ± error, 95% coverage and E[err²/var], stored → refit"
    )
    inside = {h: (u >= 0.025) & (u <= 0.975) for h, (u, _, _) in sides.items()}
    for j, n in enumerate(names):
        ratio = sides["refit"][2][:, j] / sides["stored"][2][:, j]
        z2 = {
            h: np.mean(((m[:, j] - truth[:, j]) / sd[:, j]) ** 2) for h, (_, m, sd) in sides.items()
        }
        err = ratio.std(ddof=1) / np.sqrt(len(ratio))
        print(f"  {n:12s} σ ratio {ratio.mean():.3f} ± {err:.3f}"
              f"   95% {inside['stored'][:, j].mean():.3f} → {inside['refit'][:, j].mean():.3f}"
              f"   E[err²/var] {z2['stored']:.2f} → {z2['refit']:.2f}")  # fmt: skip
    c68 = {h: ((u >= 0.16) & (u <= 0.84)).mean() for h, (u, _, _) in sides.items()}
    print(
        f"  mean over parameters: 68% {c68['stored']:.3f} → {c68['refit']:.3f}, 95% "
        f"{inside['stored'].mean():.3f} → {inside['refit'].mean():.3f}"
    )


def _finished_results(out_dir: str) -> list:
    """Every finished fit of a run directory, in task-key order."""
    store = RunStore(Path(out_dir))
    return [load_result(store.result_path(k)) for k in sorted(store.done_keys())]


def split(out_dir: str, by: str, bins: int) -> None:
    results = _finished_results(out_dir)
    names = results[0].param_names
    kind, _, param = by.partition(":")
    if kind not in ("std", "mean") or param not in names:
        raise SystemExit(f"--by takes std:P or mean:P with P one of {', '.join(names)}; got {by}")
    means = np.array([r.estimates["mean"] for r in results])
    sds = np.array([r.estimates["std"] for r in results])
    truths = np.array([r.truth for r in results])
    pits = np.array([pit(r.samples["params"], r.weights(), r.truth) for r in results])
    stat = (sds if kind == "std" else means)[:, names.index(param)]
    rows = split_by_statistic(pits, means, sds, truths, stat, bins=bins)
    print(f"== {out_dir}: {len(results)} fits in {bins} bins of the posterior {kind} of {param}")
    print("per parameter: 95% coverage / E[(mean - truth)^2/var] ± its error")
    print(f"{'bin':>22s} {'n':>5s} {'mean 68%':>8s} {'mean 95%':>8s}  " + "  ".join(
        f"{n:>17s}" for n in names))  # fmt: skip
    for r in rows:
        cells = [f"{c['fraction']:.3f}/{z['value']:.2f}±{z['error']:.2f}"
                 for c, z in zip(r["coverage_95"], r["z2"], strict=True)]  # fmt: skip
        head = (f"{r['lo']:10.4g}–{r['hi']:<10.4g} {r['n']:5d} {r['mean_coverage_68']:8.3f} "
                f"{r['mean_coverage_95']:8.3f}  ")  # fmt: skip
        print(head + "  ".join(f"{c:>17s}" for c in cells))


def null(out_dir: str, sims: int) -> None:
    results = _finished_results(out_dir)
    pits = np.array([pit(r.samples["params"], r.weights(), r.truth) for r in results])
    r = null_rates(pits, sims=sims, seed=20261224)
    print(f"== {out_dir}: {r['fits']} fits, {r['parameters']} parameters; {sims} calibrated "
          "runs of that size drawn with the run's own PIT correlation")  # fmt: skip
    print(f"  chance a calibrated run fails: a coverage beyond 2σ "
          f"{r['p_fail_every_coverage']:.3f}"
          f", a parameter-mean coverage {r['p_fail_mean_coverage']:.3f}, either "
          f"{r['p_fail_either']:.3f}")  # fmt: skip
    print(
        f"  coverages beyond −2σ: {r['observed_below']} in this run, {r['expected_below']:.2f} "
        f"expected; as many or more in {r['p_as_many_below']:.3f} of calibrated runs"
    )
    print(
        f"  coverages beyond +2σ: {r['observed_above']} in this run, {r['expected_above']:.2f} "
        f"expected; as many or more in {r['p_as_many_above']:.3f} of calibrated runs"
    )
    print(
        f"  parameter-mean 95% pull {r['observed_mean_95_pull']:+.2f}: as low or lower in "
        f"{r['p_mean_95_as_low']:.3f} of calibrated runs"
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
    im = sub.add_parser("importance")
    im.add_argument("run")
    im.add_argument("dir")
    im.add_argument("--draws", type=int, default=20_000)
    im.add_argument("--save", help="per-fit numbers as JSON")
    ms = sub.add_parser("missed")
    ms.add_argument("run")
    ms.add_argument("dir")
    pz = sub.add_parser("photoz")
    pz.add_argument("run")
    pz.add_argument("--realisations", type=int)
    inf = sub.add_parser("information")
    inf.add_argument("run")
    inf.add_argument("--draws", type=int, default=100_000)
    po = sub.add_parser("prior")
    po.add_argument("run")
    po.add_argument("dir")
    po.add_argument("--realisations", type=int)
    rf = sub.add_parser("refit")
    rf.add_argument("run")
    rf.add_argument("dir")
    rf.add_argument("--sampler", type=yaml.safe_load, required=True,
                    help="sampler settings over the model's (YAML)")  # fmt: skip
    rf.add_argument("--every", type=int, default=10)
    rf.add_argument("--realisations", type=int)
    sp = sub.add_parser("split")
    sp.add_argument("dir")
    sp.add_argument("--by", required=True, help="std:P or mean:P, P a parameter")
    sp.add_argument("--bins", type=int, default=5)
    nu = sub.add_parser("null")
    nu.add_argument("dir")
    nu.add_argument("--sims", type=int, default=2000)
    w = sub.add_parser("wilks")
    w.add_argument("run")
    w.add_argument("--realisations", type=int)
    w.add_argument("--source-plane", action="store_true")
    a = ap.parse_args()
    if a.cmd == "conditional":
        conditional(a.run, a.realisations, a.params)
    elif a.cmd == "pair":
        pair(a.run, a.pair, a.realisations, a.dynesty, a.sampler)
    elif a.cmd == "importance":
        importance(a.run, a.dir, a.draws, a.save)
    elif a.cmd == "missed":
        missed(a.run, a.dir)
    elif a.cmd == "photoz":
        photoz(a.run, a.realisations)
    elif a.cmd == "information":
        information(a.run, a.draws)
    elif a.cmd == "prior":
        prior(a.run, a.dir, a.realisations)
    elif a.cmd == "refit":
        refit(a.run, a.dir, a.sampler, a.every, a.realisations)
    elif a.cmd == "split":
        split(a.dir, a.by, a.bins)
    elif a.cmd == "null":
        null(a.dir, a.sims)
    elif a.cmd == "wilks":
        wilks(a.run, a.realisations, a.source_plane)
    else:
        mcmc(a.run, a.dir, a.steps)


if __name__ == "__main__":
    main()
