"""Bulleticity: the offset between each sub-halo's gas peak and its lensing (dark-matter) centre.

b = x_gas − x_DM, decomposed about the cluster centre into b_r (along ê_r, from the centre to the
sub-halo's gas peak) and b_t (ê_r turned +90°). With this sign, gas trailing an infalling
sub-halo (or pushed out by buoyancy, Massey, Kitching & Nagai 2011) gives ⟨b_r⟩ > 0, the paper's
expected signal; ⟨b_t⟩ = 0 is the systematics check. Each cluster's error is the posterior
standard deviation of its b component with the cosmic-shear scatter 0.7″ added in quadrature;
the stack is the inverse-variance weighted mean (and, for comparison, the plain mean with its
empirical error in the mean).
"""

from __future__ import annotations

import json
import math

import astropy.units as u
import numpy as np

from ..cosmology import make_cosmology
from ..estimators import weighted_mean_std
from .forecast import COSMIC_SHEAR_SCATTER
from .offsets import radial_tangential


def measure(res) -> list[dict]:
    """Every sub-halo's b_r, b_t [arcsec and kpc] of one cluster fit (ML and posterior mean)."""
    prov = res.provenance
    peaks = json.loads(prov["peaks_json"])
    z_lens = float(prov["z_lens"])
    kpc_per_arcsec = (
        float(make_cosmology(None).kpc_proper_per_arcmin(z_lens).to_value(u.kpc / u.arcmin)) / 60.0
    )
    w = res.weights()
    p = res.samples["params"]
    out = []
    for halo, (gx, gy) in peaks.items():
        if halo == "main" or f"{halo}.x" not in res.param_names:
            continue
        d = math.hypot(gx, gy)
        e_r = np.array([gx / d, gy / d]) if d > 0 else np.array([1.0, 0.0])
        jx, jy = res.param_names.index(f"{halo}.x"), res.param_names.index(f"{halo}.y")
        br_s, bt_s = radial_tangential(gx - p[:, jx], gy - p[:, jy], e_r)
        row = {
            "cluster": prov.get("cluster"),
            "halo": halo,
            "gas_x": gx,
            "gas_y": gy,
            "distance_arcsec": d,
            "kpc_per_arcsec": kpc_per_arcsec,
        }
        for kind in ("ml", "mean"):
            bx = gx - res.estimates[kind][jx]
            by = gy - res.estimates[kind][jy]
            br, bt = radial_tangential(bx, by, e_r)
            row[kind] = {
                "b_r": float(br),
                "b_t": float(bt),
                "b_r_kpc": float(br) * kpc_per_arcsec,
                "b_t_kpc": float(bt) * kpc_per_arcsec,
            }
        for name, s in (("b_r", br_s), ("b_t", bt_s)):
            row[f"sigma_{name}"] = float(weighted_mean_std(s, w)[1])
        out.append(row)
    return out


def stack(rows: list[dict], *, estimator: str = "ml", cosmic: float = COSMIC_SHEAR_SCATTER) -> dict:
    """⟨b_r⟩ and ⟨b_t⟩ over sub-halos: weighted (posterior σ ⊕ cosmic shear) and plain."""
    out = {"estimator": estimator, "n": len(rows), "cosmic_shear_arcsec": cosmic}
    for comp in ("b_r", "b_t"):
        v = np.array([r[estimator][comp] for r in rows])
        s = np.hypot([r[f"sigma_{comp}"] for r in rows], cosmic)
        w = 1.0 / s**2
        mean = float(np.sum(w * v) / w.sum())
        err = float(1.0 / math.sqrt(w.sum()))
        plain_err = float(v.std(ddof=1) / math.sqrt(v.size)) if v.size > 1 else math.nan
        chi2 = float(np.sum(w * (v - mean) ** 2))
        out[comp] = {
            "weighted": mean,
            "weighted_err": err,
            "significance": mean / err,
            "plain": float(v.mean()),
            "plain_err": plain_err,
            "chi2_about_mean": chi2,
            "dof": int(v.size - 1),
        }
    kpc = np.mean([r["kpc_per_arcsec"] for r in rows]) if rows else math.nan
    out["kpc_per_arcsec_mean"] = float(kpc)
    return out
