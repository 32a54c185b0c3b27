"""Summaries of result files and Bayes-factor comparisons, as dicts and text."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .analysis.evidence import bayes_factor, wording
from .analysis.modes import posterior_modes
from .analysis.offsets import halo_offsets
from .estimators import ESTIMATORS
from .results import FitResult, load_result


def summarise(res: FitResult) -> dict:
    """``logz``, ``logzerr``, ``ncall``, ``params`` → {name: {ml, map, mean, median, std, truth,
    ci68, ci95, modes: {n, weights}}} (:func:`~bayeswl.analysis.modes.count_modes`),
    ``offsets`` → {halo: {estimator: {radial, tangential}}} [arcsec]."""
    modes = posterior_modes(res.param_names, res.samples["params"], res.weights())
    params = {}
    for j, n in enumerate(res.param_names):
        entry = {k: float(res.estimates[k][j]) for k in (*ESTIMATORS, "std")}
        t = float(res.truth[j])
        entry["truth"] = None if math.isnan(t) else t
        entry["ci68"] = [float(v) for v in res.estimates["ci68"][j]]
        entry["ci95"] = [float(v) for v in res.estimates["ci95"][j]]
        entry["modes"] = modes[n]
        params[n] = entry
    truth = res.truth_fields()
    est = {
        k: dict(zip(res.param_names, map(float, res.estimates[k]), strict=True)) for k in ESTIMATORS
    }
    offsets = halo_offsets(est, truth) if truth else {}
    sky = {}
    if res.sky is not None:
        sky = {
            "centre": {"ra": float(res.sky["centre_ra"]), "dec": float(res.sky["centre_dec"])},
            "halos": {
                h: {
                    k: {"ra": float(res.sky["ra"][i][j]), "dec": float(res.sky["dec"][i][j])}
                    for j, k in enumerate(res.sky["estimators"])
                }
                for i, h in enumerate(res.sky["halos"])
            },
        }
    ln_b = res.attrs.get("ln_b_vs_no_lens")
    detection = None
    if ln_b is not None:
        detection = {"ln_b": float(ln_b), "logz_no_lens": float(res.attrs["logz_no_lens"]),
                     **wording(float(ln_b))}  # fmt: skip
    return {
        "model": res.attrs.get("model_name"),
        "logz": res.logz,
        "logzerr": res.logzerr,
        "vs_no_lens": detection,
        "warnings": json.loads(res.attrs.get("warnings_json", "[]")),
        "ncall": int(res.attrs["ncall"]),
        "information": float(res.attrs["information"]),
        "params": params,
        "offsets": offsets,
        "sky": sky,
    }


def format_summary(s: dict) -> str:
    lines = [
        f"model {s['model']}: ln Z = {s['logz']:.3f} ± {s['logzerr']:.3f}  "
        f"(H = {s['information']:.2f} nats, ncall {s['ncall']})",
        f"{'parameter':<12}{'ML':>12}{'MAP':>12}{'mean':>12}{'median':>12}{'std':>11}{'truth':>12}",
    ]
    d = s.get("vs_no_lens")
    if d:
        who = "the model" if d["favours"] == "A" else "no lens"
        lines.insert(1, f"vs no lens (ln Z {d['logz_no_lens']:.3f}): ln B = {d['ln_b']:+.2f}, "
                        f"{d['kass_raftery']} for {who} (Kass & Raftery)")  # fmt: skip
    for n, e in s["params"].items():
        t = "" if e["truth"] is None else f"{e['truth']:.4g}"
        lines.append(
            f"{n:<12}{e['ml']:>12.4g}{e['map']:>12.4g}{e['mean']:>12.4g}"
            f"{e['median']:>12.4g}{e['std']:>11.3g}{t:>12}"
        )
    for n, e in s["params"].items():
        m = e.get("modes") or {"n": 1}
        if m["n"] > 1:
            shares = ", ".join(f"{w:.2f}" for w in m["weights"])
            lines.append(f"{n}: {m['n']} modes in its marginal (weights {shares}): the mean and "
                         "std describe them together")  # fmt: skip
    for halo, by in s["offsets"].items():
        parts = ", ".join(
            f"{k} ({v['radial']:+.2f}, {v['tangential']:+.2f})" for k, v in by.items()
        )
        lines.append(f"offset of {halo} (radial, tangential) [arcsec]: {parts}")
    if s.get("sky"):
        c = s["sky"]["centre"]
        lines.append(f"positions on the sky (RA, Dec) [deg], tangent point ({c['ra']:.6f}, "
                     f"{c['dec']:+.6f}):")  # fmt: skip
        for halo, by in s["sky"]["halos"].items():
            parts = ", ".join(f"{k} ({v['ra']:.6f}, {v['dec']:+.6f})" for k, v in by.items()
                              if k in ("ml", "mean"))  # fmt: skip
            lines.append(f"  {halo}: {parts}")
    lines += [f"warning: {w}" for w in s.get("warnings") or []]
    return "\n".join(lines)


def compare(a: FitResult, b: FitResult) -> dict:
    """ln B of A over B; refused (one line) when the two fits saw different galaxies or used
    different likelihood forms, where a ratio of evidences means nothing."""
    from .errors import BayeswlInputError

    for attr, what in (("catalogue_data_sha256", "different catalogues"),
                       ("likelihood_form", "different likelihood forms")):  # fmt: skip
        va, vb = a.attrs.get(attr), b.attrs.get(attr)
        if va is not None and vb is not None and va != vb:
            raise BayeswlInputError(
                f"the two fits used {what}: no Bayes factor between them",
                source=f"{getattr(a, 'path', '')} vs {getattr(b, 'path', '')}",
                key=attr,
            )
    ln_b, err = bayes_factor(a.logz, a.logzerr, b.logz, b.logzerr)
    return {
        "A": a.attrs.get("model_name"),
        "B": b.attrs.get("model_name"),
        "logz_A": a.logz,
        "logz_B": b.logz,
        "ln_B": ln_b,
        "ln_B_err": err,
        **wording(ln_b),
    }


def compare_paths(paths: list[str], *, models: list[str] | None = None) -> dict:
    """Two result files, or a run directory and two model names (one row per catalogue)."""
    if len(paths) == 2 and not models:
        return {"pairs": [compare(load_result(paths[0]), load_result(paths[1]))]}
    from .batch.store import RunStore
    from .errors import BayeswlInputError

    if len(paths) != 1 or not models:
        raise BayeswlInputError(
            "give two result files, or one run directory with --models A B",
            key="compare",
            value=paths,
        )
    store = RunStore(Path(paths[0]))
    pairs = []
    for cat_key, by_model in store.results_by_catalogue().items():
        if models[0] in by_model and models[1] in by_model:
            row = compare(load_result(by_model[models[0]]), load_result(by_model[models[1]]))
            row["catalogue"] = cat_key
            pairs.append(row)
    lnb = np.array([p["ln_B"] for p in pairs])
    return {
        "pairs": pairs,
        "n": len(pairs),
        "mean_ln_B": float(lnb.mean()) if len(lnb) else None,
        "fraction_favouring_A": float((lnb > 0).mean()) if len(lnb) else None,
    }


def format_compare(c: dict) -> str:
    lines = []
    for p in c["pairs"]:
        tag = f"[{p['catalogue']}] " if "catalogue" in p else ""
        fav = p["A"] if p["favours"] == "A" else p["B"]
        lines.append(
            f"{tag}ln B({p['A']} vs {p['B']}) = {p['ln_B']:+.2f} ± {p['ln_B_err']:.2f}: "
            f"{p['kass_raftery']} (Kass-Raftery), {p['jeffreys']} (Jeffreys) for {fav}"
        )
    if c.get("n"):
        lines.append(
            f"{c['n']} catalogues, mean ln B = {c['mean_ln_B']:+.2f}, "
            f"fraction favouring A = {c['fraction_favouring_A']:.2f}"
        )
    return "\n".join(lines)
