"""Radial and tangential position offsets about the main halo's true centre (CONVENTIONS).

For a sub-halo, ê_r points from the main halo's true centre to the sub-halo's true position
(positive = away from the cluster); for the main halo, ê_r points to the first sub-halo. ê_t is
ê_r turned 90° counter-clockwise.
"""

from __future__ import annotations

import numpy as np

#: the two components of an offset, in the order every table and array uses
DIRECTIONS = ("radial", "tangential")


def main_halo_name(truth: dict) -> str:
    return "main" if "main" in truth else next(iter(truth))


def radial_unit_vectors(truth: dict) -> dict[str, np.ndarray]:
    """ê_r for every halo of ``truth`` (a mapping halo → {x, y, ...}), as 2-vectors."""
    main = main_halo_name(truth)
    m = np.array([truth[main]["x"], truth[main]["y"]], dtype=float)
    others = [h for h in truth if h != main]
    out = {}
    for h in truth:
        target = h if h != main else (others[0] if others else None)
        if target is None:
            out[h] = np.array([1.0, 0.0])
            continue
        d = np.array([truth[target]["x"], truth[target]["y"]], dtype=float) - m
        n = np.hypot(*d)
        out[h] = d / n if n > 0 else np.array([1.0, 0.0])
    return out


def radial_tangential(dx: np.ndarray, dy: np.ndarray, e_r: np.ndarray):
    """Components of the offset (dx, dy) along ê_r and ê_t = ê_r rotated +90°."""
    e_t = np.array([-e_r[1], e_r[0]])
    return dx * e_r[0] + dy * e_r[1], dx * e_t[0] + dy * e_t[1]


def halo_offsets(estimates: dict[str, dict[str, float]], truth: dict) -> dict:
    """``{halo: {estimator: {radial, tangential}}}`` [arcsec] for halos with x, y estimates.

    ``estimates``: ``{estimator: {"halo.param": value}}``.
    """
    e_r = radial_unit_vectors(truth)
    out: dict = {}
    for halo, er in e_r.items():
        for kind, vals in estimates.items():
            if f"{halo}.x" not in vals or f"{halo}.y" not in vals:
                continue
            dx = vals[f"{halo}.x"] - truth[halo]["x"]
            dy = vals[f"{halo}.y"] - truth[halo]["y"]
            r, t = radial_tangential(dx, dy, er)
            out.setdefault(halo, {})[kind] = {"radial": float(r), "tangential": float(t)}
    return out


def posterior_offsets(res) -> dict:
    """Per halo of a result with a known truth: every estimator's (radial, tangential) offset,
    the posterior std of each component, and whether the truth lies inside the central 68% and
    95% credible intervals of each component (weighted nested samples)."""
    from ..estimators import ESTIMATORS, central_quantiles, weighted_mean_std, weighted_quantile

    truth = res.truth_fields()
    if not truth:
        return {}
    e_r = radial_unit_vectors(truth)
    w = res.weights()
    params = res.samples["params"]
    out = {}
    for halo, er in e_r.items():
        try:
            jx, jy = res.param_names.index(f"{halo}.x"), res.param_names.index(f"{halo}.y")
        except ValueError:
            continue
        dx = params[:, jx] - truth[halo]["x"]
        dy = params[:, jy] - truth[halo]["y"]
        r, t = radial_tangential(dx, dy, er)
        entry = {"estimates": {}, "std": {}, "in68": {}, "in95": {}}
        for kind in ESTIMATORS:
            ex = res.estimates[kind][jx] - truth[halo]["x"]
            ey = res.estimates[kind][jy] - truth[halo]["y"]
            er_, et_ = radial_tangential(ex, ey, er)
            entry["estimates"][kind] = {"radial": float(er_), "tangential": float(et_)}
        for name, comp in (("radial", r), ("tangential", t)):
            entry["std"][name] = float(weighted_mean_std(comp, w)[1])
            lo68, hi68, lo95, hi95 = weighted_quantile(
                comp, w, [*central_quantiles(0.68), *central_quantiles(0.95)]
            )
            entry["in68"][name] = bool(lo68 <= 0.0 <= hi68)
            entry["in95"][name] = bool(lo95 <= 0.0 <= hi95)
        out[halo] = entry
    return out
