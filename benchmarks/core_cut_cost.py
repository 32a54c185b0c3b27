"""What leaving out the strong-lensing core costs in precision (docs/yaml.md, "Leaving out the
core").

    .venv/bin/python benchmarks/core_cut_cost.py [--realisations 4] [--radii 10,20,40]

Fits the shipped NFW + NFW model (models/nfw_main_sub.yaml) to realisations 0..N-1 of the
paper's baseline field (runs/fields/baseline.yaml), sampler seed k + 1 for realisation k,
without a cut and with ``likelihood.exclude_regions: [circle(0, 0, r_min)]`` about the main
halo's true centre, and prints the mean posterior σ of the positions and the main mass, and
its ratio to the uncut fit's.
"""

from __future__ import annotations

import argparse
import copy
from pathlib import Path

import numpy as np

from bayeswl.config import load_field, model_from_dict, read_yaml
from bayeswl.fit import fit_catalogue
from bayeswl.simulate import simulate

REPO = Path(__file__).resolve().parents[1]
SHOWN = ["main.x", "main.y", "main.m200", "sub1.x", "sub1.y"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realisations", type=int, default=4)
    ap.add_argument("--radii", default="10,20,40")
    a = ap.parse_args()
    field = load_field(REPO / "runs/fields/baseline.yaml")
    base = read_yaml(REPO / "models/nfw_main_sub.yaml")
    sigma = {}
    for r_min in [0.0] + [float(r) for r in a.radii.split(",")]:
        d = copy.deepcopy(base)
        if r_min:
            d["likelihood"]["exclude_regions"] = [f"circle(0, 0, {r_min})"]
        model = model_from_dict(d, source=f"core cut {r_min}")
        sds, left = [], []
        for k in range(a.realisations):
            table = simulate(field, k)
            res = fit_catalogue(table, model, seed=k + 1, progress=False)
            cols = [res.param_names.index(p) for p in SHOWN]
            sds.append(res.estimates["std"][cols])
            left.append(len(table) - res.attrs["n_galaxies"])
        sigma[r_min] = np.mean(sds, axis=0)
        ratio = sigma[r_min] / sigma[0.0]
        rows = zip(SHOWN, sigma[r_min], ratio, strict=True)
        cells = [f"{p} {s:.4g} ({q:.2f}×)" for p, s, q in rows]
        print(f"r_min {r_min:5.1f}″: {np.mean(left):6.1f} galaxies left out; mean σ "
              + ", ".join(cells), flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
