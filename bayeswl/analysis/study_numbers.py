"""From a run directory to the paper's numbers: one table of tasks, then every statistic.

:func:`collect` reads each result file once into a light row (no samples kept);
:func:`analyse` returns a plain dict (the content of ``report.json``).
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from ..batch.store import RunStore, split_task_key
from ..estimators import ESTIMATORS
from ..profiles import get_profile
from ..results import load_result
from .bias import combine_configs, fit_bias_models, mean_and_error
from .calibration import (
    coverage,
    mean_squared_z,
    pit,
    position_variance_ratios,
    sbc_summary,
    sbc_verdict,
)
from .evidence import bayes_factor
from .forecast import BULLETICITY, clusters_needed, error_in_mean
from .offsets import DIRECTIONS, posterior_offsets
from .study_dataset import study_dataset

#: ln B above which a sub-halo counts as detected ("moderate" on the Jeffreys scale).
DETECTION_LN_B = 2.5


def _family(profile: str | None) -> str | None:
    return None if profile is None else get_profile(profile).family


def collect(store) -> list[dict]:
    rows = []
    for key in store.done_keys():
        res = load_result(store.result_path(key))
        config, mass_label, model, real = split_task_key(key)
        truth = res.truth_fields()
        model_cfg = res.model_fields()
        rows.append(
            {
                "key": key,
                "config": config,
                "mass": float(res.provenance.get("main_mass", math.nan)),
                "model": model,
                "realisation": int(real[1:]),
                "logz": res.logz,
                "logzerr": res.logzerr,
                "truth": truth,
                "halo_mass": {
                    h: float(v[get_profile(v["profile"]).mass_param]) for h, v in truth.items()
                },
                "halos": posterior_offsets(res),
                "model_main_profile": next(iter((model_cfg.get("halos") or {}).values()), {}).get(
                    "profile"
                ),
                "n_model_halos": len(model_cfg.get("halos") or {}),
                "pit": dict(
                    zip(
                        res.param_names,
                        map(float, pit(res.samples["params"], res.weights(), res.truth)),
                        strict=True,
                    )
                ),  # fmt: skip
                "moments": {
                    name: (float(m), float(sd))
                    for name, m, sd in zip(
                        res.param_names, res.estimates["mean"], res.estimates["std"], strict=True
                    )
                },
                "truth_vector": dict(zip(res.param_names, map(float, res.truth), strict=True)),
                "calibration_run": bool(res.provenance.get("calibration_run", False)),
                "ncall": int(res.attrs["ncall"]),
                "runtime_s": float(res.attrs["runtime_s"]),
                # absent from result files written before bayeswl recorded it
                "polish_converged": (
                    bool(res.attrs["polish_converged"]) if "polish_converged" in res.attrs else None
                ),
            }
        )
    return rows


def polish_summary(rows: list[dict], listed: int = 10) -> dict:
    """How many fits' ML polish converged (every start within its tolerances and budget),
    among the fits whose result file records it; the first ``listed`` keys that did not."""
    known = [r for r in rows if r.get("polish_converged") is not None]
    failed = sorted(r["key"] for r in known if not r["polish_converged"])
    return {
        "recorded": len(known),
        "converged": len(known) - len(failed),
        "not_recorded": len(rows) - len(known),
        "not_converged_keys": failed[:listed],
    }


def primary_model(rows: list[dict], store_root: Path, run_config: dict | None = None) -> str:
    """The first model of the run file (the one whose positions are studied); ``run_config``:
    the run file's mapping if the caller has read it (else read from ``store_root``)."""
    models = sorted({r["model"] for r in rows})
    cfg = RunStore(store_root).run_config() if run_config is None else run_config
    listed = cfg.get("models") or []
    for m in listed if isinstance(listed, list) else []:
        stem = Path(str(m)).stem
        if stem in models:
            return stem
    return max(
        models,
        key=lambda m: (max(r["n_model_halos"] for r in rows if r["model"] == m), -models.index(m)),
    )


def _x_axis(rows):
    masses = sorted({r["mass"] for r in rows})
    return ("mass", masses) if len(masses) > 1 else ("config", sorted({r["config"] for r in rows}))


def delta_table(ds, model, halo, estimator, direction, xvar) -> list[dict]:
    """δ per x value from the study dataset: per configuration the mean ± error over
    realisations, then combined over configurations (:func:`combine_configs`)."""
    if halo not in ds.halo.values:
        return []
    da = ds.offset.sel(model=model, halo=halo, estimator=estimator, direction=direction)
    hm = ds.halo_mass.sel(model=model, halo=halo)
    out = []
    for x in ds[xvar].values:
        sub = da.sel({xvar: x})
        per_cfg = {}
        for c in sub.config.values if "config" in sub.dims else [x]:
            vals = (sub.sel(config=c) if "config" in sub.dims else sub).values.ravel()
            m, e, n = mean_and_error(vals)
            if n:
                per_cfg[str(c)] = (m, e, n)
        if not per_cfg:
            continue
        comb = combine_configs(*zip(*per_cfg.values(), strict=True))
        out.append(
            {
                "x": x.item() if hasattr(x, "item") else x,
                "halo_mass": float(np.nanmean(hm.sel({xvar: x}).values)),
                "n": int(sum(n for _, _, n in per_cfg.values())),
                "per_config": {
                    c: {"mean": m, "err": e, "n": n} for c, (m, e, n) in per_cfg.items()
                },
                **comb,
            }
        )
    return out


def analyse(
    rows: list[dict], store_root: Path, *, dataset=None, run_config: dict | None = None
) -> dict:
    """Every statistic of the report from the task rows; ``dataset``: the rows' study dataset
    (:func:`study_dataset`), ``run_config``: the run file's mapping, if the caller has them."""
    if not rows:
        return {"n_tasks": 0}
    prim = primary_model(rows, store_root, run_config)
    prow = [r for r in rows if r["model"] == prim]
    xvar, xs = _x_axis(prow)
    halos = sorted({h for r in prow for h in r["halos"]}, key=lambda h: (h != "main", h))
    out: dict = {
        "n_tasks": len(rows),
        "primary_model": prim,
        "x_axis": xvar,
        "x_values": xs,
        "models": sorted({r["model"] for r in rows}),
        "configs": sorted({r["config"] for r in rows}),
        "halos": halos,
        "ncall_median": float(np.median([r["ncall"] for r in rows])),
        "cpu_s_median": float(np.median([r["runtime_s"] for r in rows])),
        "realisations_per_cell": _cell_counts(prow, xvar),
        "polish": polish_summary(rows),
    }
    ds = study_dataset(rows) if dataset is None else dataset
    out["delta"] = {
        h: {e: {d: delta_table(ds, prim, h, e, d, xvar) for d in DIRECTIONS} for e in ESTIMATORS}
        for h in halos
    }
    out["disagreeing_configurations"] = disagreeing_configurations(out["delta"], halos)
    if xvar == "mass":
        fits = {}
        for h in halos:
            fits[h] = {}
            for e in ESTIMATORS:
                fits[h][e] = {}
                for d in DIRECTIONS:
                    t = out["delta"][h][e][d]
                    fits[h][e][d] = fit_bias_models(
                        [p["halo_mass"] / 1e14 for p in t],
                        [p["weighted"] for p in t],
                        [p["weighted_err"] for p in t],
                    )
        out["bias_fits"] = fits
        out["bias_fits_mass_unit"] = "1e14 M_sun (the halo's own M200)"
    out["estimators"] = {
        h: {e: {d: _bias_scatter(prow, h, e, d) for d in DIRECTIONS} for e in ESTIMATORS}
        for h in halos
    }
    out["calibration"] = {
        h: {
            d: {
                "68": coverage(r["halos"][h]["in68"][d] for r in prow if h in r["halos"]),
                "95": coverage(r["halos"][h]["in95"][d] for r in prow if h in r["halos"]),
            }
            for d in DIRECTIONS
        }
        for h in halos
    }
    out["sbc"] = _sbc(prow)
    out["profile_comparison"] = _profile_comparison(rows, prim, xvar)
    out["forecast"] = _forecast(prow, halos, xvar)
    return out


def _cell_counts(rows, xvar) -> dict[str, int]:
    """Finished realisations of the primary model per (configuration, x value)."""
    counts: dict[str, int] = defaultdict(int)
    for r in rows:
        counts[f"{r['config']} @ {r['mass'] if xvar == 'mass' else r['config']}"] += 1
    return dict(counts)


def disagreeing_configurations(delta: dict, halos, threshold_p: float = 0.0027) -> list[dict]:
    """Cells where the configurations disagree beyond ~3σ (agreement p < ``threshold_p``), with
    each configuration's mean and error, for the report's warning."""
    out = []
    for h in halos:
        for d in DIRECTIONS:
            for p in delta[h]["ml"][d]:
                if p.get("agreement_p") is not None and p["agreement_p"] < threshold_p:
                    out.append({"halo": h, "direction": d, "x": p["x"], "p": p["agreement_p"],
                                "per_config": p["per_config"]})  # fmt: skip
    return out


def _sbc(rows) -> dict:
    """PIT rank histograms and coverage per sampled parameter of the primary model.

    ``prior_draws`` says whether every truth was drawn from the fitted prior (a calibration run:
    SBC proper) or fixed by the study (coverage then over-states for prior-dominated parameters).
    """
    names = list(rows[0]["pit"]) if rows else []
    pits = {n: np.array([r["pit"].get(n, math.nan) for r in rows]) for n in names}
    means, sds, truths = (
        np.array([[r["moments"][n][0] for n in names] for r in rows]),
        np.array([[r["moments"][n][1] for n in names] for r in rows]),
        np.array([[r["truth_vector"][n] for n in names] for r in rows]),
    )
    ratios = position_variance_ratios(names, means, sds, truths)
    return {
        "prior_draws": bool(rows) and all(r["calibration_run"] for r in rows),
        "parameters": {n: sbc_summary(u) for n, u in pits.items()},
        "mean_squared_z": {
            n: mean_squared_z(means[:, j], sds[:, j], truths[:, j]) for j, n in enumerate(names)
        }
        if rows
        else {},  # fmt: skip
        "verdict": sbc_verdict(pits, ratios) if rows else None,
    }


def _bias_scatter(rows, halo, estimator, direction) -> dict:
    v = np.array(
        [r["halos"][halo]["estimates"][estimator][direction] for r in rows if halo in r["halos"]]
    )
    m, e, n = mean_and_error(v)
    return {
        "bias": m,
        "bias_err": e,
        "scatter": float(v.std(ddof=1)) if n > 1 else math.nan,
        "rms": float(np.sqrt(np.mean(v**2))) if n else math.nan,
        "n": n,
    }


def evidence_is_right(pair: dict, kind: str) -> bool:
    """Whether one catalogue's ln B = ln Z(A) − ln Z(B) points the right way: for a profile
    comparison it prefers the true profile's family, for a sub-halo against none it favours
    the sub-halo (ln B > 0)."""
    if kind == "profile":
        return (pair["ln_B"] > 0) == (pair["true_family"] == pair["family_A"])
    return pair["ln_B"] > 0


def _profile_comparison(rows, prim, xvar) -> dict:
    """Per model B other than ``prim`` (A): ln B = ln Z(A) − ln Z(B) on every catalogue both
    fitted, what kind of comparison it is, how often the evidence points the right way, and
    ln B by mass (``xvar`` "mass") or configuration."""
    by_cat: dict = defaultdict(dict)
    for r in rows:
        by_cat[(r["config"], r["mass"], r["realisation"])][r["model"]] = r
    out = {}
    for other in sorted({r["model"] for r in rows} - {prim}):
        pairs = _evidence_pairs(by_cat, prim, other)
        if pairs:
            out[other] = _comparison_entry(pairs, prim, other, xvar)
    return out


def _evidence_pairs(by_cat: dict, prim: str, other: str) -> list[dict]:
    """ln B of ``prim`` over ``other`` per catalogue (config, mass, realisation) fitted by both,
    with the true and the fitted profile families and halo counts."""
    pairs = []
    for (config, mass, real), models in sorted(by_cat.items()):
        if prim not in models or other not in models:
            continue
        a, b = models[prim], models[other]
        lnb, err = bayes_factor(a["logz"], a["logzerr"], b["logz"], b["logzerr"])
        pairs.append(
            {
                "config": config,
                "mass": mass,
                "realisation": real,
                "ln_B": lnb,
                "ln_B_err": err,
                "true_family": _family(next(iter(a["truth"].values()))["profile"]),
                "family_A": _family(a["model_main_profile"]),
                "family_B": _family(b["model_main_profile"]),
                "halos_A": a["n_model_halos"],
                "halos_B": b["n_model_halos"],
                "halos_true": len(a["truth"]),
            }
        )
    return pairs


def _comparison_entry(pairs: list[dict], prim: str, other: str, xvar: str) -> dict:
    """The summary of one comparison's ``pairs`` (see :func:`_profile_comparison`)."""
    lnb = np.array([p["ln_B"] for p in pairs])
    kind = (
        "sub-halo vs none"
        if pairs[0]["halos_A"] > pairs[0]["halos_B"]
        else "profile"
        if pairs[0]["family_A"] != pairs[0]["family_B"]
        else "other"
    )
    entry = {
        "A": prim,
        "B": other,
        "kind": kind,
        "n": len(pairs),
        "mean_ln_B": float(lnb.mean()),
        "fraction_favouring_A": float((lnb > 0).mean()),
        "pairs": pairs,
    }
    if kind == "profile":
        right = [evidence_is_right(p, kind) for p in pairs]
        entry["fraction_preferring_true_profile"] = float(np.mean(right))
        entry["by_true_family"] = {
            fam: {
                "n": len(sel),
                "fraction_preferring_true_profile": float(np.mean(sel)),
                "mean_ln_B": float(np.mean([p["ln_B"] for p in pairs if p["true_family"] == fam])),
            }
            for fam in sorted({p["true_family"] for p in pairs})
            for sel in [[ok for ok, p in zip(right, pairs, strict=True) if p["true_family"] == fam]]
        }
    groups: dict = defaultdict(list)
    for p in pairs:
        groups[p["mass"] if xvar == "mass" else p["config"]].append(p["ln_B"])
    entry["by_x"] = [
        {
            "x": x,
            "mean_ln_B": float(np.mean(v)),
            "n": len(v),
            "detection_rate": float(np.mean(np.array(v) > DETECTION_LN_B)),
        }
        for x, v in sorted(groups.items())
    ]
    entry["detection_threshold_ln_B"] = DETECTION_LN_B
    return entry


def _forecast(rows, halos, xvar) -> dict:
    subs = [h for h in halos if h != "main"]
    if not subs:
        return {}
    sub = subs[0]
    groups: dict = defaultdict(list)
    for r in rows:
        if sub in r["halos"]:
            groups[r["mass"] if xvar == "mass" else r["config"]].append(
                r["halos"][sub]["estimates"]["ml"]["radial"]
            )
    n_grid = np.arange(1, 201)
    per_x = []
    for x, v in sorted(groups.items()):
        v = np.asarray(v)
        if v.size < 2:
            continue
        sigma = float(v.std(ddof=1))
        per_x.append(
            {
                "x": x,
                "sigma_single": sigma,
                "n_realisations": int(v.size),
                "clusters_for_3sigma": {
                    k: clusters_needed(sigma, b) for k, b in BULLETICITY.items()
                },
                "error_in_mean_N": [float(e) for e in error_in_mean(sigma, n_grid)],
            }
        )
    return {
        "halo": sub,
        "estimator": "ml",
        "direction": "radial",
        "cosmic_shear_arcsec": 0.7,
        "bulleticity_arcsec": BULLETICITY,
        "N": [int(n) for n in n_grid],
        "per_x": per_x,
    }
