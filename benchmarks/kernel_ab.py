"""Interleaved A/B timing of the fused likelihood kernel: strict IEEE vs the shipped fastmath
flags (contract, reassoc, arcp, nsz), on the baseline 2-halo model, K = 256 points, 30 rounds.

    .venv/bin/python benchmarks/kernel_ab.py

Interleaving the two in one process makes the ratio robust to this machine's noisy neighbours.
"""

from __future__ import annotations

import time
from pathlib import Path

import numba
import numpy as np

from bayeswl import likelihood as lk
from bayeswl.config import load_field, load_model
from bayeswl.model import ModelSpace
from bayeswl.profiles import _nfw_kernel as kernel
from bayeswl.simulate import simulate

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    cat = simulate(load_field(REPO / "runs/fields/baseline.yaml"), 0)
    space = ModelSpace(load_model(REPO / "models/nfw_main_sub.yaml"))
    like = lk.build_likelihood(space, cat)
    theta = np.ascontiguousarray(
        space.transform(np.random.default_rng(2).uniform(size=(256, space.ndim)))
    )
    strict = numba.njit(fastmath=False)(kernel._make_kernel(exact=False))
    out = np.empty(len(theta))
    args = (
        theta,
        like.fixed,
        like.spec,
        like.consts,
        like.x,
        like.y,
        like._e1,
        like._e2,
        like._beta,
        like._inv_s2,
        kernel.tables(),
        out,
    )
    variants = {"strict IEEE": strict, "shipped (fastmath subset)": kernel.nfw_family_loglike}
    for fn in variants.values():
        fn(*args)
    times: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(30):
        for name, fn in variants.items():
            t0 = time.perf_counter()
            fn(*args)
            times[name].append((time.perf_counter() - t0) / len(theta))
    pairs = like.x.size * len(space.config.halos)
    med = {k: float(np.median(v)) for k, v in times.items()}
    for k, v in med.items():
        print(f"{k:>26}: {1e6 * v:6.2f} us/point  {1e9 * v / pairs:5.2f} ns/pair")
    print(f"ratio strict / shipped: {med['strict IEEE'] / med['shipped (fastmath subset)']:.2f}")


if __name__ == "__main__":
    main()
