"""Which dynesty settings fit the baseline fast enough without changing the answer.

References, computed first in the same run:

* evidence: a high-precision nested-sampling run (nlive 2000, batched rwalk, 50 walks);
* posterior: an independent affine-invariant ensemble MCMC (Goodman & Weare 2010 stretch move,
  64 walkers) on the same unit-cube posterior, started from that run's posterior and thinned
  by nothing; its own error is estimated from 20 batch means and printed.

Then each candidate setting runs for 5 seeds (the baseline noisy 2-halo NFW fit of
``models/nfw_main_sub.yaml`` on realisation 0 of ``runs/fields/baseline.yaml``) and the script
prints per candidate: median CPU seconds, median ncall, the evidence offset in combined errors,
and for the four position parameters the shift of the posterior mean in reference σ and the
change of the posterior standard deviation — as the mean over seeds (the bias of the setting)
and the worst seed (bias plus one run's nested-sampling noise).

    .venv/bin/python benchmarks/fit_settings.py [--json OUT.json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from bayeswl.config import load_field, load_model
from bayeswl.estimators import weighted_mean_std
from bayeswl.fit import corrected_evidence, sampler_settings
from bayeswl.likelihood import PriorTransform, build_likelihood
from bayeswl.model import ModelSpace
from bayeswl.sampling import run_nested
from bayeswl.simulate import simulate

REPO = Path(__file__).resolve().parents[1]
POSITIONS = ("main.x", "main.y", "sub1.x", "sub1.y")
STATIC = {"method": "static"}
RW = {"sample": "rwalk", "facc": 0.5}  # dynesty's defaults for rwalk
CANDIDATES = [
    {**STATIC, **RW, "nlive": 250, "walks": 10, "queue_size": 1},  # the previous default
    {**STATIC, **RW, "nlive": 250, "walks": 10, "queue_size": 25},
    {**STATIC, **RW, "nlive": 250, "walks": 25, "queue_size": 25},
    {**STATIC, **RW, "nlive": 250, "walks": 25, "queue_size": 25, "facc": 0.3},
    {**STATIC, **RW, "nlive": 300, "walks": 25, "queue_size": 30, "facc": 0.3},
    {**STATIC, **RW, "nlive": 200, "walks": 40, "queue_size": 20, "facc": 0.3},  # shipped
    {**STATIC, **RW, "nlive": 250, "walks": 40, "queue_size": 25},
    {**STATIC, **RW, "nlive": 400, "walks": 15, "queue_size": 40},
    {"method": "dynamic", **RW, "nlive": 200, "walks": 30, "queue_size": 20, "facc": 0.3,
     "maxbatch": 1, "pfrac": 1.0},
    {"method": "dynamic", **RW, "nlive": 250, "walks": 20, "queue_size": 25, "maxbatch": 2,
     "pfrac": 1.0},
    {"method": "dynamic", **RW, "nlive": 150, "walks": 40, "queue_size": 15, "facc": 0.3,
     "maxbatch": 2, "pfrac": 1.0},
]  # fmt: skip


def _fit(space, like, settings, idx):
    t0 = time.process_time()
    run = run_nested(like, PriorTransform(space), space.ndim, settings, progress=False)
    cpu = time.process_time() - t0
    mean, sd = weighted_mean_std(run.samples[:, idx], run.weights())
    ev = corrected_evidence(run.logz, run.logzerr, space)
    return {"cpu_s": cpu, "ncall": run.ncall, "logz": ev["logz"], "logzerr": ev["logzerr"],
            "mean": mean, "sd": sd, "run": run}  # fmt: skip


def stretch_mcmc(logp, start: np.ndarray, nsteps: int, rng: np.random.Generator) -> np.ndarray:
    """Goodman & Weare stretch-move ensemble (a = 2), vectorised over each half of the walkers.

    ``logp`` maps (K, D) to (K,); returns the chain, shape (nsteps, walkers, D).
    """
    x = start.copy()
    lp = logp(x)
    nw, d = x.shape
    half = nw // 2
    chain = np.empty((nsteps, nw, d))
    for t in range(nsteps):
        for a, b in ((slice(0, half), slice(half, nw)), (slice(half, nw), slice(0, half))):
            z = (rng.random(half) * (np.sqrt(2.0) - np.sqrt(0.5)) + np.sqrt(0.5)) ** 2
            other = x[b][rng.integers(0, nw - half, half)]
            y = other + z[:, None] * (x[a] - other)
            ly = logp(y)
            accept = np.log(rng.random(half)) < (d - 1) * np.log(z) + ly - lp[a]
            xa, lpa = x[a], lp[a]  # views
            xa[accept] = y[accept]
            lpa[accept] = ly[accept]
        chain[t] = x
    return chain


def unit_cube_logp(like, transform):
    """ln posterior on the unit cube (K, D) → (K,): ln L of the transformed points inside it
    (the prior is uniform there), −∞ outside; the target of :func:`stretch_mcmc`."""

    def logp(u):
        out = np.full(len(u), -np.inf)
        ok = np.all((u > 0) & (u < 1), axis=1)
        if ok.any():
            out[ok] = like.batch(transform.batch(u[ok]))
        return out

    return logp


def mcmc_reference(space, like, transform, run, idx, nsteps: int, seed: int = 7):
    """Posterior mean and σ of the positions from :func:`stretch_mcmc`, with batch-mean errors."""
    logp = unit_cube_logp(like, transform)
    rng = np.random.default_rng(seed)
    start = run.samples_u[rng.choice(len(run.logwt), 64, p=run.weights())]
    t0 = time.process_time()
    chain = stretch_mcmc(logp, start, nsteps, rng)[nsteps // 10 :]
    cpu = time.process_time() - t0
    v = transform.batch(chain.reshape(-1, chain.shape[-1]))[:, idx].reshape(*chain.shape[:2], -1)
    flat = v.reshape(-1, v.shape[-1])
    mean, sd = flat.mean(0), flat.std(0)
    batches = np.array_split(v, 20)
    err_mean = np.std([b.reshape(-1, len(idx)).mean(0) for b in batches], axis=0) / np.sqrt(20)
    err_sd = np.std([b.reshape(-1, len(idx)).std(0) for b in batches], axis=0) / np.sqrt(20)
    return {"mean": mean, "sd": sd, "err_mean_over_sd": err_mean / sd,
            "err_sd_rel": err_sd / sd, "cpu_s": cpu, "steps": nsteps}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json")
    ap.add_argument("--quick", action="store_true", help="smoke run: 2 seeds, smaller references")
    a = ap.parse_args()
    cat = simulate(load_field(REPO / "runs/fields/baseline.yaml"), 0)
    model = load_model(REPO / "models/nfw_main_sub.yaml")
    space = ModelSpace(model)
    like = build_likelihood(space, cat)
    transform = PriorTransform(space)
    idx = [space.names.index(n) for n in POSITIONS]
    base = sampler_settings(model).model_dump()
    ref_set = {**base, "method": "static", "nlive": 500 if a.quick else 2000, "walks": 50,
               "queue_size": 50, "seed": 99}  # fmt: skip
    ref = _fit(space, like, ref_set, idx)
    print(f"evidence reference nlive {ref_set['nlive']}: ln Z = {ref['logz']:.3f} ± "
          f"{ref['logzerr']:.3f}, {ref['cpu_s']:.1f} CPU-s, ncall {ref['ncall']}")  # fmt: skip
    mc = mcmc_reference(space, like, transform, ref["run"], idx, 10000 if a.quick else 30000)
    print(f"posterior reference: stretch-move MCMC, 64 walkers × {mc['steps']} steps, "
          f"{mc['cpu_s']:.0f} CPU-s; its errors: mean {np.max(mc['err_mean_over_sd']):.3f} σ, "
          f"σ {100 * np.max(mc['err_sd_rel']):.1f}%")  # fmt: skip
    print("  NS reference vs MCMC: Δmean/σ", np.round((ref["mean"] - mc["mean"]) / mc["sd"], 3),
          "Δσ/σ", np.round(ref["sd"] / mc["sd"] - 1, 3))  # fmt: skip
    rows = []
    seeds = range(2 if a.quick else 5)
    for cand in CANDIDATES:
        runs = [_fit(space, like, {**base, **cand, "seed": s}, idx) for s in seeds]
        dz = [(r["logz"] - ref["logz"]) / np.hypot(r["logzerr"], ref["logzerr"]) for r in runs]
        dmean = np.array([(r["mean"] - mc["mean"]) / mc["sd"] for r in runs])
        dsd = np.array([r["sd"] / mc["sd"] - 1 for r in runs])
        row = {
            **cand,
            "cpu_s_median": float(np.median([r["cpu_s"] for r in runs])),
            "ncall_median": float(np.median([r["ncall"] for r in runs])),
            "logz_mean": float(np.mean([r["logz"] for r in runs])),
            "logzerr_mean": float(np.mean([r["logzerr"] for r in runs])),
            "dlogz_over_err_max": float(np.max(np.abs(dz))),
            "dmean_over_sigma_bias": float(np.max(np.abs(dmean.mean(0)))),
            "dmean_over_sigma_max": float(np.max(np.abs(dmean))),
            "dwidth_bias": float(np.max(np.abs(dsd.mean(0)))),
            "dwidth_max": float(np.max(np.abs(dsd))),
        }
        rows.append(row)
        label = " ".join(f"{k} {v}" for k, v in cand.items())
        print(
            f"{label}: {row['cpu_s_median']:.2f} CPU-s, ncall {row['ncall_median']:.0f}, "
            f"ln Z {row['logz_mean']:.2f} ± {row['logzerr_mean']:.2f} "
            f"(max |Δ|/err {row['dlogz_over_err_max']:.1f}); positions: mean shift "
            f"{row['dmean_over_sigma_bias']:.2f}σ averaged over seeds, "
            f"{row['dmean_over_sigma_max']:.2f}σ worst; width {100 * row['dwidth_bias']:.0f}% "
            f"averaged, {100 * row['dwidth_max']:.0f}% worst",
            flush=True,
        )
    if a.json:
        keep = ("cpu_s", "ncall", "logz", "logzerr")
        Path(a.json).write_text(json.dumps({
            "evidence_reference": {k: ref[k] for k in keep},
            "posterior_reference": {k: np.asarray(v).tolist() for k, v in mc.items()},
            "candidates": rows}, indent=1))  # fmt: skip


if __name__ == "__main__":
    main()
