"""Interleaved A/B timing of the compiled likelihood: the exact form against option 7 (same
profile kernels, same points), on the baseline 2-halo model, K = 256 points, 30 rounds.

    .venv/bin/python benchmarks/kernel_ab.py

Interleaving the two in one process makes the ratio robust to this machine's noisy neighbours.
Target (calibration issue): exact ≤ 1.3 × option 7 per point.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bayeswl import likelihood as lk
from bayeswl.bench import call_time
from bayeswl.config import load_field, load_model
from bayeswl.model import ModelSpace
from bayeswl.simulate import simulate

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    cat = simulate(load_field(REPO / "runs/fields/baseline.yaml"), 0)
    space = ModelSpace(load_model(REPO / "models/nfw_main_sub.yaml"))
    base = lk.build_likelihood(space, cat)
    theta = np.ascontiguousarray(
        space.transform(np.random.default_rng(2).uniform(size=(256, space.ndim)))
    )
    variants = {
        form: lk.CompiledLikelihood(space, base.x, base.y, base.e, base.beta, base.sigma, form)
        for form in ("option7", "exact")
    }
    for like in variants.values():
        like.batch(theta)
    times: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(30):
        for name, like in variants.items():
            times[name].append(call_time(lambda like=like: like.batch(theta), 1) / len(theta))
    pairs = base.x.size * len(space.config.halos)
    med = {k: float(np.median(v)) for k, v in times.items()}
    for k, v in med.items():
        print(f"{k:>8}: {1e6 * v:6.2f} us/point  {1e9 * v / pairs:5.2f} ns/pair")
    print(f"ratio exact / option7: {med['exact'] / med['option7']:.2f}")


if __name__ == "__main__":
    main()
