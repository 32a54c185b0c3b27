"""The sampler alone, calibrated against a posterior known in closed form.

    .venv/bin/python benchmarks/sampler_sbc.py [--fits 400] [--sampler '{walks: 100}'] [--seed 1]

Each fit is an 8-parameter problem with the shape of the NFW + NFW fits of the paper's range
(issue 26): a Gaussian prior N(0, 1) per parameter (the unit cube mapped by the normal
quantile), a truth drawn from it, one datum y ~ N(truth, Σ), and the Gaussian likelihood of y.
Σ has the widths of the real fits relative to their priors (positions 0.03–0.1, masses and
concentrations 0.15–0.5) and a correlation of −0.9 within each halo's mass–concentration pair,
so the information (~20 nats) and the degeneracy are those of a real fit. The posterior is
Gaussian with precision Σ⁻¹ + 1 and mean (Σ⁻¹ + 1)⁻¹ Σ⁻¹ y, so every fit's posterior is known
exactly, and no likelihood, simulator or prior transform of bayeswl is involved: what the SBC
finds is the sampler's own.

Printed, with the shipped NFW + NFW sampler settings (``--sampler`` replaces some, as the
model's ``sampler:`` would): per parameter the 68%/95% coverage of the truth by the sampled
posterior, E[(mean − truth)²/var] (1 for calibrated posteriors), and the ratio of the sampled
σ to the exact σ fit by fit (its mean: the sampler's bias in width; its rms: its noise); then
the mean over parameters of the 68% and 95% coverage and the acceptance verdict of
docs/calibration.md. A random error ε in one fit's width lowers coverage even when the width
is right on average (a scale mixture of Gaussians has heavier tails): ≈ −0.44 var(ε) at 95%,
−0.24 var(ε) at 68%, and E[err²/var] ≈ 1 + 3 var(ε) beyond the bias's own share.
"""

from __future__ import annotations

import argparse
import json
import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import yaml
from scipy.special import ndtri

from bayeswl.analysis.calibration import pit, sbc_verdict, variance_ratio
from bayeswl.realdata.clusters import calibrated_sampler
from bayeswl.sampling import run_nested

NAMES = ["main.x", "main.y", "main.m200", "main.c200", "sub1.x", "sub1.y", "sub1.m200",
         "sub1.c200"]  # fmt: skip
#: likelihood widths in prior σ: the main halo's position, then mass and concentration, the
#: sub-halo's likewise (the posterior σ of the real fits relative to their prior's spread)
WIDTHS = np.array([0.03, 0.03, 0.15, 0.3, 0.1, 0.1, 0.35, 0.5])
RHO_MC = -0.9


def covariance() -> np.ndarray:
    c = np.diag(WIDTHS**2)
    for i, j in ((2, 3), (6, 7)):
        c[i, j] = c[j, i] = RHO_MC * WIDTHS[i] * WIDTHS[j]
    return c


class GaussianPrior:
    """N(0, 1) per parameter from the unit cube."""

    def __call__(self, u: np.ndarray) -> np.ndarray:
        return ndtri(np.asarray(u))

    batch = __call__  # ndtri maps one point and a batch alike


class GaussianDatum:
    """ln L of one datum y ~ N(θ, Σ), batched over parameter points."""

    def __init__(self, y: np.ndarray, precision: np.ndarray):
        self.y, self.precision = y, precision

    def batch(self, theta: np.ndarray) -> np.ndarray:
        d = np.atleast_2d(theta) - self.y
        return -0.5 * np.einsum("ki,ij,kj->k", d, self.precision, d)

    def __call__(self, theta: np.ndarray) -> float:
        return float(self.batch(theta)[0])


def one_fit(job: tuple[int, int, dict]) -> dict:
    seed, k, sampler = job
    rng = np.random.default_rng([seed, k])
    cov = covariance()
    prec_l = np.linalg.inv(cov)
    truth = rng.standard_normal(len(NAMES))
    y = rng.multivariate_normal(truth, cov)
    post_cov = np.linalg.inv(prec_l + np.eye(len(NAMES)))
    post_mean = post_cov @ prec_l @ y
    settings = {**calibrated_sampler(2), **sampler, "seed": int(rng.integers(2**31))}
    run = run_nested(GaussianDatum(y, prec_l), GaussianPrior(), len(NAMES), settings,
                     progress=False)  # fmt: skip
    w = run.weights()
    mean = w @ run.samples
    sd = np.sqrt(w @ (run.samples - mean) ** 2)
    return {
        "pit": pit(run.samples, w, truth),
        "mean": mean,
        "sd": sd,
        "truth": truth,
        "sd_ratio": sd / np.sqrt(np.diag(post_cov)),
        "shift": (mean - post_mean) / np.sqrt(np.diag(post_cov)),
        "ncall": run.ncall,
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fits", type=int, default=400)
    ap.add_argument("--sampler", default="{}", help="YAML mapping replacing shipped settings")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", default=None, help="also write the numbers to this file")
    a = ap.parse_args(argv)
    sampler = yaml.safe_load(a.sampler) or {}
    with ProcessPoolExecutor(a.workers) as pool:
        rows = list(pool.map(one_fit, [(a.seed, k, sampler) for k in range(a.fits)]))
    pits = np.array([r["pit"] for r in rows])
    ratio = np.array([r["sd_ratio"] for r in rows])
    shift = np.array([r["shift"] for r in rows])
    means, sds = np.array([r["mean"] for r in rows]), np.array([r["sd"] for r in rows])
    truths = np.array([r["truth"] for r in rows])
    n = len(rows)
    inside68 = np.abs(pits - 0.5) <= 0.34
    inside95 = np.abs(pits - 0.5) <= 0.475
    print(f"== {n} fits, seed {a.seed}, sampler {sampler or 'shipped'}; median calls "
          f"{np.median([r['ncall'] for r in rows]):.0f}")  # fmt: skip
    print("| parameter | 68% | 95% | E[err²/var] | σ/σ_exact: mean | rms | mean shift (σ) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    out = {"fits": n, "seed": a.seed, "sampler": sampler, "parameters": {}}
    for j, name in enumerate(NAMES):
        c68, c95 = float(inside68[:, j].mean()), float(inside95[:, j].mean())
        z2 = ((means[:, j] - truths[:, j]) / sds[:, j]) ** 2
        r = ratio[:, j]
        row = {
            "c68": c68,
            "c95": c95,
            "z2": float(z2.mean()),
            "z2_err": float(z2.std(ddof=1) / math.sqrt(n)),
            "sd_ratio": float(r.mean()),
            "sd_ratio_err": float(r.std(ddof=1) / math.sqrt(n)),
            "sd_ratio_rms": float(r.std(ddof=1)),
            "shift": float(shift[:, j].mean()),
        }
        out["parameters"][name] = row
        print(f"| {name} | {c68:.3f} | {c95:.3f} | {row['z2']:.3f} ± {row['z2_err']:.3f} | "
              f"{row['sd_ratio']:.4f} ± {row['sd_ratio_err']:.4f} | {row['sd_ratio_rms']:.3f} | "
              f"{row['shift']:+.3f} |")  # fmt: skip
    m68, m95 = inside68.mean(axis=1), inside95.mean(axis=1)
    out["mean_68"], out["mean_95"] = float(m68.mean()), float(m95.mean())
    out["mean_68_err"] = float(m68.std(ddof=1) / math.sqrt(n))
    out["mean_95_err"] = float(m95.std(ddof=1) / math.sqrt(n))
    var_eps = float(np.mean((ratio - 1) ** 2))
    out["predicted_from_width"] = {
        "bias": float(ratio.mean() - 1),
        "var_eps": var_eps,
        "c68": 0.68 + 0.484 * float(ratio.mean() - 1) - 0.24 * var_eps,
        "c95": 0.95 + 0.229 * float(ratio.mean() - 1) - 0.44 * var_eps,
    }
    print(f"mean over parameters: 68% {out['mean_68']:.4f} ± {out['mean_68_err']:.4f}, "
          f"95% {out['mean_95']:.4f} ± {out['mean_95_err']:.4f}; from the widths alone "
          f"(bias {out['predicted_from_width']['bias']:+.4f}, var ε {var_eps:.4f}): "
          f"68% {out['predicted_from_width']['c68']:.4f}, "
          f"95% {out['predicted_from_width']['c95']:.4f}")  # fmt: skip
    ratios = {nm: variance_ratio(means[:, j], sds[:, j], truths[:, j])
              for j, nm in enumerate(NAMES) if nm.endswith((".x", ".y"))}  # fmt: skip
    verdict = sbc_verdict({nm: pits[:, j] for j, nm in enumerate(NAMES)}, ratios)
    out["verdict"] = verdict
    print("verdict:", "passes" if verdict["passes"] else "fails", *verdict["failures"],
          sep="\n  ")  # fmt: skip
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=2, default=float)


if __name__ == "__main__":
    main()
