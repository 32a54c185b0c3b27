"""Do two sampler settings give the same posteriors? A paired comparison on shared catalogues.

    .venv/bin/python benchmarks/paired_posteriors.py RUN_A RUN_B

RUN_A and RUN_B are run directories of the same run file and run seed (so realisation k fits the
same truth and catalogue in both) that differ in the sampler only, each with one model. Tasks
are paired by catalogue (configuration, mass, realisation), not by model name: a copy of a model
under another name gets another sampler seed on the same catalogues, so comparing a setting with
itself under two names measures the run-to-run noise of the sampler that any two runs share.
For every catalogue fitted in both and every parameter it compares the posteriors (the result
files' ``estimates/mean`` and ``estimates/std``): the ratio of posterior σ (B / A) and the shift
of the posterior mean in A's σ. Averaged over tasks, these measure a setting's bias far more
sharply than coverage does: with ~8% sampling noise in one fit's σ, 200 paired fits resolve a
width change of ~0.6%, where the 68% coverage of 200 fits moves by only 0.015 (its error 0.033)
for a posterior 3% too narrow. Printed per parameter: mean ± error of the σ ratio, mean ± error
and rms of the mean shift, and the median likelihood calls of each run.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from bayeswl.batch.store import RunStore, catalogue_key_of
from bayeswl.results import load_result


def _by_catalogue(store: RunStore, where: Path) -> dict[str, str]:
    """Finished task keys (config/mass/model/rNNNN) by their catalogue (the key less the model)."""
    out: dict[str, str] = {}
    for key in store.done_keys():
        cat = catalogue_key_of(key)
        if cat in out:
            raise SystemExit(f"{where}: more than one model fits catalogue {cat}; pair one model")
        out[cat] = key
    return out


def paired(dir_a: Path, dir_b: Path) -> dict:
    """Per-parameter σ ratios and mean shifts over the catalogues fitted in both directories."""
    a, b = RunStore(dir_a), RunStore(dir_b)
    ka, kb = _by_catalogue(a, dir_a), _by_catalogue(b, dir_b)
    cats = sorted(set(ka) & set(kb))
    if not cats:
        raise SystemExit(f"no catalogue fitted in both {dir_a} and {dir_b}")
    ratio, shift, calls = [], [], {"a": [], "b": []}
    names = None
    for c in cats:
        ra, rb = load_result(a.result_path(ka[c])), load_result(b.result_path(kb[c]))
        names = ra.param_names
        ma, sa = ra.estimates["mean"], ra.estimates["std"]
        mb, sb = rb.estimates["mean"], rb.estimates["std"]
        ratio.append(sb / sa)
        shift.append((mb - ma) / sa)
        calls["a"].append(int(ra.attrs["ncall"]))
        calls["b"].append(int(rb.attrs["ncall"]))
    ratio, shift = np.array(ratio), np.array(shift)
    n = len(cats)
    return {
        "n": n,
        "ncall_median": {k: float(np.median(v)) for k, v in calls.items()},
        "parameters": {
            p: {
                "width_ratio": float(ratio[:, j].mean()),
                "width_ratio_err": float(ratio[:, j].std(ddof=1) / math.sqrt(n)),
                "mean_shift": float(shift[:, j].mean()),
                "mean_shift_err": float(shift[:, j].std(ddof=1) / math.sqrt(n)),
                "mean_shift_rms": float(np.sqrt(np.mean(shift[:, j] ** 2))),
            }
            for j, p in enumerate(names)
        },
    }


def main(argv: list[str]) -> None:
    if len(argv) != 2:
        raise SystemExit(__doc__)
    r = paired(Path(argv[0]), Path(argv[1]))
    nc = r["ncall_median"]
    print(f"{r['n']} paired fits; median likelihood calls A {nc['a']:.0f}, B {nc['b']:.0f} "
          f"(B/A {nc['b'] / nc['a']:.3f})")  # fmt: skip
    print("| parameter | σ_B / σ_A | mean shift (σ_A) | rms shift (σ_A) |")
    print("| --- | --- | --- | --- |")
    for p, s in r["parameters"].items():
        print(f"| {p} | {s['width_ratio']:.3f} ± {s['width_ratio_err']:.3f} | "
              f"{s['mean_shift']:+.3f} ± {s['mean_shift_err']:.3f} | "
              f"{s['mean_shift_rms']:.3f} |")  # fmt: skip


if __name__ == "__main__":
    main(sys.argv[1:])
