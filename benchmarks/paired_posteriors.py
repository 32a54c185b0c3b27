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
and rms of the mean shift, the 95% coverage of each run and their paired difference, and the
median likelihood calls of each run; then the mean over parameters of the 68% and 95%
coverages of each run with the paired difference B − A (its error from the fit-by-fit
differences: the truths' own draw, shared by both runs, cancels in it, so a change of a point
in coverage is resolved by ~1400 fits where each run's own binomial error is 0.002–0.005).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from bayeswl.analysis.calibration import pit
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
    pits = {"a": [], "b": []}
    names = None
    for c in cats:
        ra, rb = load_result(a.result_path(ka[c])), load_result(b.result_path(kb[c]))
        names = ra.param_names
        for side, r in (("a", ra), ("b", rb)):
            pits[side].append(pit(r.samples["params"], r.weights(), r.truth))
        ma, sa = ra.estimates["mean"], ra.estimates["std"]
        mb, sb = rb.estimates["mean"], rb.estimates["std"]
        ratio.append(sb / sa)
        shift.append((mb - ma) / sa)
        calls["a"].append(int(ra.attrs["ncall"]))
        calls["b"].append(int(rb.attrs["ncall"]))
    ratio, shift = np.array(ratio), np.array(shift)
    n = len(cats)
    inside = {
        level: {k: np.abs(np.array(u) - 0.5) <= level / 2 for k, u in pits.items()}
        for level in (0.68, 0.95)
    }

    def paired_mean(x: np.ndarray, y: np.ndarray) -> dict:
        """Coverages of A and B (x, y: fits × …, 0/1) and B − A with its paired error."""
        d = y.astype(float) - x.astype(float)
        return {"a": float(x.mean()), "b": float(y.mean()), "diff": float(d.mean()),
                "diff_err": float(d.std(ddof=1) / math.sqrt(n))}  # fmt: skip

    return {
        "n": n,
        "mean_coverage": {
            f"{round(100 * level)}": paired_mean(c["a"].mean(axis=1), c["b"].mean(axis=1))
            for level, c in inside.items()
        },
        "ncall_median": {k: float(np.median(v)) for k, v in calls.items()},
        "parameters": {
            p: {
                "width_ratio": float(ratio[:, j].mean()),
                "width_ratio_err": float(ratio[:, j].std(ddof=1) / math.sqrt(n)),
                "mean_shift": float(shift[:, j].mean()),
                "mean_shift_err": float(shift[:, j].std(ddof=1) / math.sqrt(n)),
                "mean_shift_rms": float(np.sqrt(np.mean(shift[:, j] ** 2))),
                "coverage_95": paired_mean(inside[0.95]["a"][:, j], inside[0.95]["b"][:, j]),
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
    print("| parameter | σ_B / σ_A | mean shift (σ_A) | rms shift (σ_A) | 95%: A, B, B − A |")
    print("| --- | --- | --- | --- | --- |")
    for p, s in r["parameters"].items():
        c = s["coverage_95"]
        print(f"| {p} | {s['width_ratio']:.3f} ± {s['width_ratio_err']:.3f} | "
              f"{s['mean_shift']:+.3f} ± {s['mean_shift_err']:.3f} | "
              f"{s['mean_shift_rms']:.3f} | {c['a']:.3f}, {c['b']:.3f}, "
              f"{c['diff']:+.3f} ± {c['diff_err']:.3f} |")  # fmt: skip
    for level, c in r["mean_coverage"].items():
        print(f"mean over parameters, {level}%: A {c['a']:.3f}, B {c['b']:.3f}, "
              f"B − A {c['diff']:+.4f} ± {c['diff_err']:.4f}")  # fmt: skip


if __name__ == "__main__":
    main(sys.argv[1:])
