"""The numbers of docs/calibration.md from finished run directories.

    .venv/bin/python benchmarks/calibration_summary.py out/cal/fig3_exact out/cal/fig3_option7 ...

For each directory: coverage of the central 68/95% intervals of the positions (radial,
tangential) with 1σ Wilson errors and the pull from nominal, the mean posterior σ against the
scatter of the posterior means, the ML / polished-ML scatter, SBC rank statistics when the
truths were prior draws, and Bayes-factor fractions of profile comparisons.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from bayeswl.analysis.study_numbers import analyse, collect
from bayeswl.batch.store import RunStore
from bayeswl.results import load_result


def _pull(c: dict, p: float) -> float:
    return (c["fraction"] - p) / math.sqrt(p * (1 - p) / c["n"])


def widths(store: RunStore, model: str) -> dict:
    rows = {}
    res = [load_result(store.result_path(k)) for k in store.done_keys() if f"/{model}/" in k]
    for p in ("main.x", "main.y", "sub1.x", "sub1.y"):
        if p not in res[0].param_names:
            continue
        j = res[0].param_names.index(p)
        m = np.array([r.estimates["mean"][j] - r.truth[j] for r in res])
        s = np.array([r.estimates["std"][j] for r in res])
        scatter = float(np.std(m, ddof=1))
        rows[p] = {"mean_sigma": float(s.mean()), "scatter": scatter,
                   "scatter_err": scatter / math.sqrt(2 * (len(m) - 1))}  # fmt: skip
    rows["cpu_s_median"] = float(np.median([r.attrs["runtime_s"] for r in res]))
    rows["n"] = len(res)
    return rows


def main(dirs: list[str]) -> None:
    for d in dirs:
        store = RunStore(Path(d))
        a = analyse(collect(store), Path(d))
        prim = a["primary_model"]
        w = widths(store, prim)
        print(f"== {d}: {w['n']} fits of {prim}, median {w['cpu_s_median']:.1f} CPU-s per fit")
        for h, comps in a["calibration"].items():
            for comp, c in comps.items():
                cells = [
                    f"{lv}%: {c[lv]['fraction']:.3f} ± {c[lv]['error']:.3f} "
                    f"(pull {_pull(c[lv], p):+.1f})"
                    for lv, p in (("68", 0.68), ("95", 0.95))
                ]
                print(f"   {h:5s} {comp:10s} " + "  ".join(cells))
        for p, r in w.items():
            if isinstance(r, dict):
                print(f"   {p}: mean posterior σ {r['mean_sigma']:.3f}″, scatter of means "
                      f"{r['scatter']:.3f} ± {r['scatter_err']:.3f}″, ratio "
                      f"{r['mean_sigma'] / r['scatter']:.2f}")  # fmt: skip
        for h, est in a["estimators"].items():
            for comp in ("radial", "tangential"):
                s0, s1 = est["ml"][comp]["scatter"], est["ml_polished"][comp]["scatter"]
                print(
                    f"   ML scatter {h} {comp}: sampled {s0:.3f}″, polished {s1:.3f}″ "
                    f"({100 * (s1 / s0 - 1):+.1f}%)"
                )
        sbc = a["sbc"]
        if sbc["prior_draws"]:
            for name, s in sbc["parameters"].items():
                cov = "  ".join(f"{k[-2:]}%: {s[k]['fraction']:.3f}±{s[k]['error']:.3f} "
                                f"({s[k]['pull']:+.1f})"
                                for k in ("coverage_50", "coverage_68", "coverage_95"))  # fmt: skip
                print(
                    f"   SBC {name:10s} n={s['n']}  {cov}  KS p={s['ks_uniform_p']:.3f}  "
                    f"chi2 p={s['chi2_uniform_p']}"
                )
        verdict = sbc.get("verdict")
        if sbc["prior_draws"] and verdict:
            for lv, c in verdict["mean_coverage"].items():
                print(f"   SBC mean {lv}% coverage over parameters {c['fraction']:.3f} ± "
                      f"{c['error']:.3f} (pull {c['pull']:+.1f}; binomial n = fits "
                      f"{c['pull_binomial_n_fits']:+.1f})")  # fmt: skip
            for name, r in verdict["variance_ratios"].items():
                z = sbc["mean_squared_z"][name]
                print(f"   SBC {name:10s} E[var]/E[err^2] {r['ratio']:.3f} ± {r['error']:.3f}; "
                      f"fit by fit E[err^2/var] {z['value']:.3f} ± {z['error']:.3f}")  # fmt: skip
            print("   SBC verdict: " + ("PASS" if verdict["passes"] else
                                       "FAIL: " + "; ".join(verdict["failures"])))  # fmt: skip
        for other, c in a["profile_comparison"].items():
            line = (f"   ln B({c['A']} vs {other}) [{c['kind']}]: n={c['n']}, "
                    f"mean {c['mean_ln_B']:+.2f}")  # fmt: skip
            for fam, f in (c.get("by_true_family") or {}).items():
                line += (f"; {fam} truth: {f['fraction_preferring_true_profile']:.2f} prefer the "
                         f"true profile (n={f['n']}, mean ln B {f['mean_ln_B']:+.2f})")  # fmt: skip
            for x in c["by_x"]:
                line += f"; detection rate (ln B > 2.5) {x['detection_rate']:.2f}"
            print(line)


if __name__ == "__main__":
    main(sys.argv[1:])
