"""Where the compiled noise-convolved likelihood spends its time, on a run's own catalogues.

    .venv/bin/python benchmarks/noisy_kernel_cost.py [RUN] [--catalogues 8] [--points 64]

For each of the first ``--catalogues`` realisations of RUN (default: acceptance (a) of the
realistic-likelihood issue, runs/sbc_nfw_noise_pz_paper_range_walks100.yaml), at ``--points``
points scattered by 1e-3 (relative) about the truth — where a fit spends most of its calls —
it prints the compiled ln L's cost per point with the noise convolved and without it (the same
galaxies, the noise-free exact form: the baseline of the issue's 2× target, measured
interleaved in the same process), and which rule of :func:`bayeswl.noise.method` the galaxies
take at the truth with each rule's cost per galaxy (every galaxy of the rule, replicated to
2 000, through :func:`bayeswl.shape_kernels.shape_loglike_noisy`). Minimum of 5 repeats.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sbc_diagnostics import task_problem  # noqa: E402

from bayeswl import likelihood as lk  # noqa: E402
from bayeswl import noise  # noqa: E402
from bayeswl.batch.runspec import load_run  # noqa: E402
from bayeswl.bench import call_time  # noqa: E402
from bayeswl.shape_kernels import shape_loglike_noisy  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
RULES = ("closed form", "GH order 4", "GH order 8", "edge", "critical, order 8",
         "critical, order 32")  # fmt: skip


def _best(fn, repeats: int = 5) -> float:
    fn()
    return call_time(fn, repeats, min)


def rule_codes(like, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each galaxy's rule at the truth, with its κ, γ (β applied) there."""
    kappa, gamma = like.lensing(truth[None, :])
    sn = np.broadcast_to(like.sigma_noise, like.e.shape)
    return noise.rule_codes(like.e, gamma[0], 1.0 - kappa[0], sn), kappa[0], gamma[0]


def per_galaxy_cost(like, kappa, gamma, pick: np.ndarray, n: int = 2000) -> float:
    """µs per galaxy of the compiled kernel over the galaxies ``pick``, replicated to n."""
    idx = np.resize(pick, n)
    row = lambda v: np.ascontiguousarray(v[idx][None, :])  # noqa: E731
    sn = np.broadcast_to(like.sigma_noise, like.e.shape)
    args = (row(kappa), row(gamma.real), row(gamma.imag), np.ascontiguousarray(like.e.real[idx]),
            np.ascontiguousarray(like.e.imag[idx]), np.ones(n), np.ascontiguousarray(sn[idx]),
            float(like.sigma) ** 2, like._log_trunc, 0.0, -math.inf, np.empty(1))  # fmt: skip
    return 1e6 * _best(lambda: shape_loglike_noisy(*args)) / n


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = REPO / "runs/sbc_nfw_noise_pz_paper_range_walks100.yaml"
    ap.add_argument("run", nargs="?", default=str(default))
    ap.add_argument("--catalogues", type=int, default=8)
    ap.add_argument("--points", type=int, default=64)
    args = ap.parse_args(argv)
    run = load_run(args.run)
    counts = np.zeros(len(RULES))
    picks: dict[int, list] = {c: [] for c in range(len(RULES))}
    ratios, noisy_us = [], []
    rng = np.random.default_rng(1)
    for k in range(args.catalogues):
        space, like, truth, _ = task_problem(run, k)
        if not like.noisy or like.epsilon or like.beta_weights is not None:
            sys.exit(f"{args.run}: not a noisy χ catalogue with one β per galaxy")
        free = lk.CompiledLikelihood(space, like.x, like.y, like.e, like.beta, like.sigma, "exact")
        pts = truth[None, :] * (1.0 + 1e-3 * rng.normal(size=(args.points, truth.size)))
        t_noisy = _best(lambda like=like, pts=pts: like.batch(pts)) / args.points
        t_free = _best(lambda free=free, pts=pts: free.batch(pts)) / args.points
        code, kappa, gamma = rule_codes(like, truth)
        counts += np.bincount(code, minlength=len(RULES))
        for c in range(len(RULES)):
            picks[c].append((like, kappa, gamma, np.flatnonzero(code == c)))
        ratios.append(t_noisy / t_free)
        noisy_us.append(1e6 * t_noisy)
        print(f"realisation {k}: {like.e.size} galaxies, noisy {1e6 * t_noisy:.0f} µs/point, "
              f"noise-free {1e6 * t_free:.1f} µs/point, ratio {t_noisy / t_free:.1f}")  # fmt: skip
    print(f"median noisy {np.median(noisy_us):.0f} µs/point; ratio to the noise-free exact form: "
          f"median {np.median(ratios):.1f}, range {min(ratios):.1f}-{max(ratios):.1f}")  # fmt: skip
    print("rule                 galaxies/catalogue  µs/galaxy  µs/point (share)")
    costs = []
    for c in range(len(RULES)):
        sets = [p for p in picks[c] if p[3].size]
        us = float(np.mean([per_galaxy_cost(*p) for p in sets])) if sets else 0.0
        costs.append(us * counts[c] / args.catalogues)
    for c, name in enumerate(RULES):
        per = counts[c] / args.catalogues
        share = costs[c] / sum(costs)
        unit = costs[c] / per if per else 0.0
        print(f"{name:20s} {per:18.1f} {unit:10.3f} {costs[c]:8.1f} ({share:.0%})")


if __name__ == "__main__":
    main()
