"""``bayeswl bench``: speed figures with ratios to a baseline measured in the same run.

* physics: reduced shear of two NFW halos at 889 galaxies for K = 1, 64, 1024 parameter sets,
  batched (compiled kernel) vs a plain per-point numpy evaluation; κ, γ of every profile with a
  compiled kernel against its numpy path, and against NFW's kernel.
* likelihood: ln L per parameter point (baseline 2-halo model): the exact form vs option 7
  (interleaved, ratio), batched vs one point at a time vs the numpy path.
* models: every shipped model fitted three times, in rounds (median CPU-s, µs per point, ratios to
  NFW + NFW).
* fit: the baseline 2-halo NFW fit at the shipped settings, median CPU time over 5 seeds,
  ncall, the share of time spent in the likelihood, and the ratios to the same fit with
  dynesty's point-by-point random walk and with the numpy likelihood.
* batch: fits per hour of a shrunk study with 1 and 2 workers (their ratio), then a sample of
  every study of the paper run on 2 workers and scaled to its grid: hours for the whole grid.
* startup: CPU-s of fresh processes against a bare ``python -c pass`` run beside them:
  ``bayeswl --help``, ``import bayeswl.fit``, and a fit's start-up (imports, reading the
  catalogue, building the likelihood, loading the compiled kernels at its first batch), with
  the in-process split of the last, the marginal cost of each heavy dependency, and the floor
  (numpy, numba, dynesty, astropy.units and h5py imported together).

Timings are medians of repeats; no number here is asserted by a test.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from .shipped import shipped


def call_time(fn, repeats: int, statistic=np.median) -> float:
    """``statistic`` (median, or min for the least-disturbed run) of ``repeats`` wall-clock
    timings of ``fn()`` [s]; the caller warms ``fn`` up first where compilation matters."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(statistic(times))


def _baseline():
    from .config import load_field, load_model
    from .likelihood import build_likelihood
    from .model import ModelSpace
    from .simulate import simulate

    cat = simulate(load_field(shipped("runs/fields/baseline.yaml")), 0)
    model = load_model(shipped("models/nfw_main_sub.yaml"))
    space = ModelSpace(model)
    return cat, model, space, build_likelihood(space, cat)


def bench_physics(quick: bool) -> dict:
    from ._numba import numpy_reference
    from .lensing import reduced_shear, total_kappa_gamma

    cat, _, space, like = _baseline()
    x, y = np.asarray(cat["x"]), np.asarray(cat["y"])
    beta = float(space.geometry.beta(1.0))
    rng = np.random.default_rng(0)
    out = {"n_galaxies": int(x.size), "n_halos": 2, "rows": []}
    for k in (1, 64, 1024):
        theta = space.transform(rng.uniform(size=(k, space.ndim)))
        halos = space.halos(theta)

        def batched(halos=halos):
            kap, gam = total_kappa_gamma(halos, x, y, beta, space.geometry)
            return reduced_shear(kap, gam)

        singles = [space.halos(theta[i : i + 1]) for i in range(k)]

        def per_point(singles=singles):
            with numpy_reference():
                for h in singles:
                    kap, gam = total_kappa_gamma(h, x, y, beta, space.geometry)
                    reduced_shear(kap, gam)

        batched()
        reps = 3 if quick else (7 if k < 1024 else 3)
        t_b = call_time(batched, reps)
        t_p = call_time(per_point, 1 if k == 1024 else reps)
        pairs = k * x.size * 2
        out["rows"].append(
            {
                "K": k,
                "us_per_set": 1e6 * t_b / k,
                "ns_per_pair": 1e9 * t_b / pairs,
                "reference_us_per_set": 1e6 * t_p / k,
                "speedup_vs_reference": t_p / t_b,
            }
        )
    # the compiled path the sampler uses (profile kernels, then g, de-lensing, ln L)
    theta = space.transform(rng.uniform(size=(1024, space.ndim)))
    like.batch(theta[:2])
    t_f = call_time(lambda: like.batch(theta), 3)
    out["fused_kernel_K1024"] = {
        "us_per_set": 1e6 * t_f / 1024,
        "ns_per_pair": 1e9 * t_f / (1024 * x.size * 2),
    }
    out["profile_kernels_K256"] = bench_profile_kernels(x, y, space.geometry, quick)
    return out


def bench_profile_kernels(x: np.ndarray, y: np.ndarray, geometry, quick: bool) -> dict:
    """κ and γ of every registered profile with a compiled kernel at 256 parameter sets near its
    ``example`` (what its kernel needs fixed at the example's value), at the galaxies ``x``,
    ``y``: the kernel against the profile's numpy ``kappa_gamma``, interleaved, and each
    kernel's cost relative to NFW's."""
    from ._numba import use_compiled
    from .profiles import available_profiles, get_profile

    if not use_compiled():
        return {}
    rng = np.random.default_rng(2)
    rows: dict = {}
    reps = 3 if quick else 7
    for name in available_profiles():
        prof = get_profile(name)
        if type(prof).kernel is None:
            continue
        params = {p: np.full(256, v) for p, v in prof.example.items()}
        params["x"] = params["x"] + rng.normal(0.0, 5.0, 256)
        params[prof.mass_param] = params[prof.mass_param] * rng.uniform(0.3, 3.0, 256)
        pp = np.ascontiguousarray(np.column_stack([params[p] for p in prof.params]))
        consts = prof.kernel_constants(geometry)
        aux = prof.kernel_aux({p: prof.example[p] for p in prof.kernel_fixed})
        out = np.zeros((3, 256, x.size))

        def compiled(prof=prof, pp=pp, consts=consts, aux=aux, out=out):
            type(prof).kernel(pp, consts, x, y, aux, out[0], out[1], out[2])

        def numpy_path(prof=prof, params=params):
            prof.kappa_gamma(x, y, 1.0, geometry, params)

        compiled()
        numpy_path()
        t_c, t_n = [], []
        for _ in range(reps):
            t_c.append(call_time(compiled, 1))
            t_n.append(call_time(numpy_path, 1))
        t_c, t_n = float(np.median(t_c)), float(np.median(t_n))
        rows[name] = {"ns_per_pair_kernel": 1e9 * t_c / (256 * x.size),
                      "ns_per_pair_numpy": 1e9 * t_n / (256 * x.size),
                      "speedup_kernel_vs_numpy": t_n / t_c}  # fmt: skip
    ref = rows.get("nfw")
    for r in rows.values():
        r["kernel_ratio_vs_nfw"] = (
            r["ns_per_pair_kernel"] / ref["ns_per_pair_kernel"] if ref else float("nan")
        )
    return rows


def bench_likelihood(quick: bool) -> dict:
    """ln L per point of the baseline 2-halo model: compiled exact form (shipped), compiled
    option 7 (interleaved with it, for the ratio), one point at a time, and the numpy path."""
    from . import likelihood as lk
    from ._numba import numpy_reference

    _, _, space, like = _baseline()
    opt7 = lk.CompiledLikelihood(space, like.x, like.y, like.e, like.beta, like.sigma, "option7")
    ref = lk.ShearLikelihood(space, like.x, like.y, like.e, like.beta, like.sigma)
    rng = np.random.default_rng(1)
    theta = space.transform(rng.uniform(size=(1024, space.ndim)))
    like.batch(theta[:4])
    opt7.batch(theta[:4])
    reps = 5 if quick else 15
    t_exact, t_opt7 = [], []
    for _ in range(reps):  # interleaved: the ratio is robust to noisy neighbours
        t_exact.append(call_time(lambda: like.batch(theta), 1) / len(theta))
        t_opt7.append(call_time(lambda: opt7.batch(theta), 1) / len(theta))
    t_batch, t_o7 = float(np.median(t_exact)), float(np.median(t_opt7))
    t_single = call_time(lambda: [like(t) for t in theta[:256]], 3) / 256
    with numpy_reference():
        t_numpy = call_time(lambda: [ref(t) for t in theta[:256]], 1 if quick else 3) / 256
        t_numpy_batch = call_time(lambda: ref.batch(theta), 1 if quick else 3) / len(theta)
    pairs = like.e.size * len(space.config.halos)
    return {
        "path": f"{type(like).__name__} ({like.form})",
        "K": len(theta),
        "us_per_point_batched": 1e6 * t_batch,
        "us_per_point_option7_batched": 1e6 * t_o7,
        "ratio_exact_vs_option7": t_batch / t_o7,
        "us_per_point_single": 1e6 * t_single,
        "ns_per_pair_batched": 1e9 * t_batch / pairs,
        "us_per_point_numpy_reference_single": 1e6 * t_numpy,
        "us_per_point_numpy_reference_batched": 1e6 * t_numpy_batch,
        "speedup_batched_vs_numpy_batched": t_numpy_batch / t_batch,
        "speedup_single_vs_numpy_single": t_numpy / t_single,
        **bench_noisy_likelihood(space, like, theta, reps),
    }


def bench_noisy_likelihood(space, like, theta, reps: int) -> dict:
    """The exact form convolved with image-plane noise σ_n = 0.05 (bayeswl.noise) on the same
    catalogue, interleaved with the noise-free exact form: at prior draws (the start of a fit,
    where many galaxies lie near critical curves) and at the truth (a fit's end)."""
    from . import likelihood as lk
    from .fit import truth_vector

    noisy = lk.CompiledLikelihood(space, like.x, like.y, like.e, like.beta, 0.3, None, 0.05)
    truth = truth_vector(space.names, _baseline()[0].meta["truth"])
    near = np.repeat(truth[None, :], len(theta), axis=0)
    out = {}
    for name, pts in (("prior_draws", theta), ("truth", near)):
        noisy.batch(pts[:4])
        t_n, t_e = [], []
        for _ in range(reps):
            t_n.append(call_time(lambda pts=pts: noisy.batch(pts), 1) / len(pts))
            t_e.append(call_time(lambda pts=pts: like.batch(pts), 1) / len(pts))
        out[f"us_per_point_noisy_{name}"] = 1e6 * float(np.median(t_n))
        out[f"ratio_noisy_vs_exact_{name}"] = float(np.median(t_n) / np.median(t_e))
    return out


def bench_models(quick: bool, repeats: int = 3) -> dict:
    """Every shipped model fitted to the baseline catalogue (its own sampler settings, seed 0):
    CPU-s per fit, µs per likelihood point, ratios to NFW + NFW.

    Each model is fitted ``repeats`` times (once when ``quick``), in rounds over all the models,
    so that a machine changing speed during the run slows every model alike; the same seed gives
    the same fit each time, so only the timing varies, and the median CPU-s is reported (one
    fit per model scattered its ratios by ±20% on this shared machine).
    """
    from .config import load_model, queue_for_live_set
    from .fit import sampler_settings
    from .likelihood import PriorTransform, build_likelihood
    from .model import ModelSpace
    from .sampling import run_nested

    cat, _, _, _ = _baseline()
    fits = []
    for path in sorted(shipped("models").glob("*.yaml")):
        model = load_model(path)
        space = ModelSpace(model)
        like = build_likelihood(space, cat)
        settings = {**sampler_settings(model).model_dump(), "seed": 0}
        if quick:
            settings["nlive"] = max(50, settings["nlive"] // 4)
            settings["queue_size"] = queue_for_live_set(settings["queue_size"], settings["nlive"])
        like.batch(space.transform(np.full((2, space.ndim), 0.5)))  # load the kernels
        fits.append((model.name, space, like, settings))
    rows: dict = {}
    for _ in range(1 if quick else repeats):
        for name, space, like, settings in fits:
            counting = _CountingLike(like)
            c0 = time.process_time()
            run_nested(counting, PriorTransform(space), space.ndim, settings, progress=False)
            cpu = time.process_time() - c0
            r = rows.setdefault(name, {"path": type(like).__name__, "ndim": space.ndim,
                                       "cpu_s_each": [], "us_per_point_each": []})  # fmt: skip
            r["cpu_s_each"].append(cpu)
            r["us_per_point_each"].append(1e6 * counting.seconds / max(counting.calls, 1))
            r["points"] = counting.calls
    for r in rows.values():
        r["cpu_s"] = float(np.median(r["cpu_s_each"]))
        r["us_per_point"] = float(np.median(r["us_per_point_each"]))
    ref = rows.get("nfw_main_sub")
    for r in rows.values():
        r["cpu_ratio_vs_nfw_main_sub"] = r["cpu_s"] / ref["cpu_s"] if ref else float("nan")
        r["points_ratio_vs_nfw_main_sub"] = r["points"] / ref["points"] if ref else float("nan")
    return rows


class _CountingLike:
    """Wraps a likelihood to time the share of a fit spent inside it."""

    def __init__(self, like):
        self.like, self.seconds, self.calls = like, 0.0, 0

    def __call__(self, v):
        t0 = time.perf_counter()
        r = self.like(v)
        self.seconds += time.perf_counter() - t0
        self.calls += 1
        return r

    def batch(self, v):
        t0 = time.perf_counter()
        r = self.like.batch(v)
        self.seconds += time.perf_counter() - t0
        self.calls += len(v)
        return r


def bench_fit(quick: bool) -> dict:
    """The baseline fit at the shipped settings (models/nfw_main_sub.yaml), seeds 0-4.

    Baselines in the same run, one seed each: the same sampler settings with dynesty's own
    point-by-point random walk (queue_size 1), and, unless ``quick``, with the numpy likelihood.
    """
    from .fit import sampler_settings
    from .likelihood import PriorTransform, ShearLikelihood
    from .sampling import run_nested

    _, model, space, like = _baseline()
    shipped = sampler_settings(model).model_dump()
    if quick:
        shipped["nlive"] = max(50, shipped["nlive"] // 2)

    def one(likelihood, settings):
        counting = _CountingLike(likelihood)
        c0 = time.process_time()
        run = run_nested(counting, PriorTransform(space), space.ndim, settings, progress=False)
        cpu = time.process_time() - c0
        return {"cpu_s": cpu, "ncall": run.ncall, "logz": run.logz, "logzerr": run.logzerr,
                "likelihood_s": counting.seconds, "points": counting.calls}  # fmt: skip

    like.batch(space.transform(np.full((2, space.ndim), 0.5)))  # load the compiled kernel
    runs = [one(like, {**shipped, "seed": s}) for s in range(2 if quick else 5)]
    med = float(np.median([r["cpu_s"] for r in runs]))
    lik_share = float(np.median([r["likelihood_s"] / r["cpu_s"] for r in runs]))
    out = {
        "settings": {
            k: shipped[k]
            for k in ("method", "nlive", "sample", "walks", "queue_size", "facc", "dlogz")
        },  # fmt: skip
        "seeds": len(runs),
        "cpu_s_median": med,
        "cpu_s_per_seed": [r["cpu_s"] for r in runs],
        "ncall_median": float(np.median([r["ncall"] for r in runs])),
        "logz_per_seed": [r["logz"] for r in runs],
        "logzerr_median": float(np.median([r["logzerr"] for r in runs])),
        "likelihood_share": lik_share,
        "outside_likelihood_share": 1.0 - lik_share,
        "us_per_point_total": 1e6 * med / float(np.median([r["points"] for r in runs])),
    }
    point_by_point = one(like, {**shipped, "seed": 0, "queue_size": 1})
    out["dynesty_rwalk_point_by_point"] = point_by_point
    out["ratio_point_by_point_vs_batched"] = point_by_point["cpu_s"] / runs[0]["cpu_s"]
    if not quick:
        numpy_like = ShearLikelihood(space, like.x, like.y, like.e, like.beta, like.sigma)
        ref = one(numpy_like, {**shipped, "seed": 0})
        out["numpy_likelihood"] = ref
        out["ratio_numpy_vs_shipped"] = ref["cpu_s"] / runs[0]["cpu_s"]
    import resource

    out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out


PAPER_STUDIES = (
    "fig2_noisefree", "fig3_intrinsic", "fig4_shape_bias", "fig5_redshifts", "fig6_two_subs",
    "fig7_sie", "fig8_distance", "fig8_mass_ratio", "fig9_members", "profile_comparison",
)  # fmt: skip


def _timed_tasks(run, tasks, workers: int) -> tuple[float, list[float]]:
    """Wall seconds to run ``tasks`` of ``run`` on ``workers`` processes, and each fit's
    sampler CPU-s (a fresh temporary run directory, nothing kept)."""
    import tempfile

    from .batch.driver import run_tasks
    from .batch.store import RunStore
    from .batch.tasks import execute, task_payload
    from .results import load_result

    by_key = {t.key: t for t in tasks}
    with tempfile.TemporaryDirectory() as d:
        store = RunStore(Path(d))
        store.open(run.text, run.source, inputs=run.effective_inputs())
        t0 = time.perf_counter()
        run_tasks(store, list(by_key), execute, lambda k: task_payload(run, by_key[k]),
                  workers=workers, progress=False)  # fmt: skip
        wall = time.perf_counter() - t0
        cpu = [
            float(load_result(store.result_path(k)).attrs["runtime_s"]) for k in store.done_keys()
        ]
    return wall, cpu


def bench_batch(quick: bool) -> dict:
    """Throughput of the batch machinery: 1 vs 2 workers on the shrunk Fig. 3 study, then a
    measured sample of every study of the paper (its run file's tasks, strided across models,
    configurations, masses and realisations) on 2 workers, scaled to the study's full grid.

    A batch pays its workers' start-up (spawn, imports, loading the compiled kernels) once; a
    6-task sample pays it as often as a 6,000-task grid does. It is measured here as the wall
    time of the first 2 tasks on 2 workers less one pair of tasks at the 2-worker run's steady
    rate (and likewise for one worker, which gives the scaling with start-up taken out: that of
    a batch long enough for start-up not to count), and each study's grid hours are given with
    it taken out (``grid_hours_2_workers``, the grid run as one batch per study) and in
    (``..._raw``, the sample's own rate).
    """
    from .batch.runspec import load_run
    from .batch.tasks import make_tasks

    run = load_run(shipped("runs/bench_batch.yaml"))
    tasks = make_tasks(run)[: 6 if quick else None]
    out: dict = {}
    for workers in (1, 2):
        wall, cpu = _timed_tasks(run, tasks, workers)
        out[f"workers_{workers}"] = {"tasks": len(cpu), "wall_s": wall,
                                     "fits_per_hour": 3600 * len(cpu) / wall}  # fmt: skip
    out["scaling_2_vs_1"] = out["workers_2"]["fits_per_hour"] / out["workers_1"]["fits_per_hour"]
    first_pair, _ = _timed_tasks(run, tasks[:2], 2)
    pair = (out["workers_2"]["wall_s"] - first_pair) / (len(tasks) / 2 - 1)
    startup = max(first_pair - pair, 0.0)
    out["startup_s"] = startup
    # the same for one worker: its first task less one task at its steady rate; the scaling
    # of an arbitrarily long batch is the ratio of the two steady rates
    first_one, _ = _timed_tasks(run, tasks[:1], 1)
    one = (out["workers_1"]["wall_s"] - first_one) / (len(tasks) - 1)
    startup_1 = max(first_one - one, 0.0)
    out["startup_1_worker_s"] = startup_1
    out["scaling_2_vs_1_startup_out"] = (out["workers_1"]["wall_s"] - startup_1) / max(
        out["workers_2"]["wall_s"] - startup, 1e-9
    )
    per_sample = 2 if quick else 6
    total_h = raw_h = 0.0
    for name in PAPER_STUDIES:
        study = load_run(shipped(f"runs/{name}.yaml"))
        all_tasks = make_tasks(study)
        stride = max(1, len(all_tasks) // per_sample)
        sample = all_tasks[::stride][:per_sample]
        wall, cpu = _timed_tasks(study, sample, 2)
        rate = 3600 * len(cpu) / max(wall - startup, 1e-9)
        hours = len(all_tasks) / rate
        raw = len(all_tasks) * wall / (3600 * len(cpu))
        total_h += hours
        raw_h += raw
        out[f"study_{name}"] = {"grid_tasks": len(all_tasks), "sampled": len(cpu),
                                "cpu_s_per_fit": float(np.mean(cpu)), "wall_s": wall,
                                "fits_per_hour": rate, "grid_hours_2_workers": hours,
                                "grid_hours_2_workers_raw": raw}  # fmt: skip
    out["paper_grid_hours_2_workers"] = total_h
    out["paper_grid_hours_2_workers_raw"] = raw_h
    out["cpu_count"] = os.cpu_count()
    return out


#: a fit's start-up as ``bayeswl fit`` does it, up to the sampler's first batch; prints its
#: phases' CPU-s as JSON (process_time, so the interpreter's own start is not in "imports")
_STARTUP_CHILD = """
import json, sys, time
t0 = time.process_time()
import numpy as np
from bayeswl.catalogue import read_catalogue
from bayeswl.config import load_model
from bayeswl.fit import fit_catalogue  # noqa: F401  (the CLI's import)
from bayeswl.likelihood import build_likelihood
from bayeswl.model import ModelSpace
t1 = time.process_time()
table = read_catalogue(sys.argv[1])
t2 = time.process_time()
space = ModelSpace(load_model(sys.argv[2]))
like = build_likelihood(space, table)
t3 = time.process_time()
u = np.random.default_rng(0).uniform(size=(64, space.ndim))
like.batch(space.transform(u))  # loads the compiled prior transform and likelihood kernels
t4 = time.process_time()
like.batch(space.transform(u))
t5 = time.process_time()
print(json.dumps({"imports": t1 - t0, "catalogue": t2 - t1, "model_and_likelihood": t3 - t2,
                  "kernel_loading": (t4 - t3) - (t5 - t4)}))
"""

#: heavy dependencies of a fit, each imported alone: its CPU-s above ``python -c pass``
_DEPENDENCIES = (
    "numpy", "numba", "scipy.special", "scipy.stats", "astropy.units", "astropy.table",
    "astropy.cosmology", "h5py", "pydantic", "dynesty",
)  # fmt: skip


#: the libraries no fit can start without, imported together: the floor of a fit's start-up
_FLOOR = ("numpy", "numba", "dynesty", "astropy.units", "h5py")


def _child_cpu(args: list[str]) -> tuple[float, str]:
    """CPU-s (user + system) of one child process, and what it printed."""
    import resource
    import subprocess

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, out


def bench_startup(quick: bool) -> dict:
    """Start-up CPU-s of fresh processes, medians of interleaved repeats, ratios to ``python -c
    pass``; the fit's start-up on the baseline catalogue and model (issue 28's front door)."""
    import sys
    import tempfile

    from .catalogue import write_catalogue
    from .config import load_field
    from .simulate import simulate

    py = sys.executable
    reps = 3 if quick else 7
    with tempfile.TemporaryDirectory() as tmp:
        cat = Path(tmp) / "baseline.fits"
        write_catalogue(simulate(load_field(shipped("runs/fields/baseline.yaml")), 0), cat)
        model = str(shipped("models/nfw_main_sub.yaml"))
        commands = {
            "python_pass": [py, "-c", "pass"],
            "help": [py, "-c", "import sys; from bayeswl.cli import main; sys.argv[0] = 'bayeswl'; "
                     "main(['--help'])"],
            "import_fit": [py, "-c", "import bayeswl.fit"],
            # what a fit cannot run without (kernels, sampler, result file, units): the floor
            "import_floor": [py, "-c", f"import {', '.join(_FLOOR)}"],
            "fit_startup": [py, "-c", _STARTUP_CHILD, str(cat), model],
        }  # fmt: skip
        commands.update({f"import {m}": [py, "-c", f"import {m}"] for m in _DEPENDENCIES})
        _child_cpu(commands["fit_startup"])  # kernels compiled into the cache, not timed
        cpu: dict[str, list[float]] = {k: [] for k in commands}
        phases = []
        for _ in range(reps):  # interleaved: the ratios are robust to noisy neighbours
            for k, args in commands.items():
                t, out = _child_cpu(args)
                cpu[k].append(t)
                if k == "fit_startup":
                    phases.append(json.loads(out))
    med = {k: float(np.median(v)) for k, v in cpu.items()}
    base = med["python_pass"]
    return {
        "repeats": reps,
        "cpu_s_python_pass": base,
        **{f"cpu_s_{k}": med[k] for k in ("help", "import_floor", "import_fit", "fit_startup")},
        **{f"ratio_{k}_vs_pass": med[k] / base for k in ("help", "import_fit", "fit_startup")},
        "fit_startup_phases_cpu_s": {
            k: float(np.median([p[k] for p in phases])) for k in phases[0]
        },
        "dependency_cpu_s_above_pass": {m: med[f"import {m}"] - base for m in _DEPENDENCIES},
    }


BENCHES = {
    "physics": bench_physics,
    "likelihood": bench_likelihood,
    "fit": bench_fit,
    "models": bench_models,
    "batch": bench_batch,
    "startup": bench_startup,
}


def _print(name: str, res: dict) -> None:
    print(f"== {name}")
    if name == "physics":
        print(f"   {res['n_galaxies']} galaxies x {res['n_halos']} NFW halos")
        for r in res["rows"]:
            print(
                f"   K={r['K']:>5}: {r['us_per_set']:9.1f} us/set {r['ns_per_pair']:7.1f} ns/pair"
                f"   reference {r['reference_us_per_set']:9.1f} us/set"
                f"   ratio {r['speedup_vs_reference']:.2f}x"
            )
        f = res["fused_kernel_K1024"]
        print(
            f"   compiled ln L (profile kernels, g, de-lensing, exact form), K=1024: "
            f"{f['us_per_set']:.1f} us/set {f['ns_per_pair']:.1f} ns/pair"
        )
        for prof, r in res["profile_kernels_K256"].items():
            print(
                f"   {prof:>8} kernel {r['ns_per_pair_kernel']:6.1f} ns/pair"
                f"   numpy {r['ns_per_pair_numpy']:6.1f} ns/pair"
                f"   ratio {r['speedup_kernel_vs_numpy']:.2f}x   vs NFW's kernel"
                f" {r['kernel_ratio_vs_nfw']:.2f}x"
            )
        return
    for k, v in res.items():
        if isinstance(v, dict):
            print(
                f"   {k}: "
                + ", ".join(
                    f"{a}={b:.4g}" if isinstance(b, float) else f"{a}={b}" for a, b in v.items()
                )
            )
        else:
            print(f"   {k}: {v:.4g}" if isinstance(v, float) else f"   {k}: {v}")


def run_bench(which: str, *, as_json: bool = False, quick: bool = False) -> int:
    names = list(BENCHES) if which == "all" else [which]
    results = {}
    for n in names:
        results[n] = BENCHES[n](quick)
        if not as_json:
            _print(n, results[n])
    if as_json:
        print(json.dumps(results, indent=2))
    return 0
