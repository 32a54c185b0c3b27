"""The report of ``bayeswl bulleticity``: ``bulleticity.json``, ``.md`` and ``.png`` (and PDF).

b = x_gas − x_DM about the cluster centre, in arcsec (b_r > 0: gas farther out than the dark
matter; b_t the tangential component, zero in expectation: the systematics check); errors are
the posterior σ with the 0.7″ cosmic-shear offset in quadrature
(:mod:`bayeswl.analysis.bulleticity`).
"""

from __future__ import annotations

import json
from pathlib import Path

from . import figures


def write_bulleticity_report(result: dict, out: Path) -> dict[str, Path]:
    """Write ``result`` (of :func:`bayeswl.realdata.fit_clusters.fit_clusters`) under ``out``;
    return the Markdown and JSON files."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "bulleticity.json").write_text(json.dumps(result, indent=1))
    (out / "bulleticity.md").write_text("\n".join(_markdown(result)))
    ml_stack = result["stack"].get("ml", {})
    figures.bulleticity_figure(result["subhalos"], ml_stack, out / "bulleticity.png")
    return {"md": out / "bulleticity.md", "json": out / "bulleticity.json"}


def _markdown(result: dict) -> list[str]:
    rows = result["subhalos"]
    lines = [
        "# Bulleticity",
        "",
        f"{result['fits']['done']}/{result['fits']['total']} clusters fitted, "
        f"{len(rows)} sub-halos. b = x_gas − x_DM about the cluster centre (b_r > 0: gas "
        "farther out than the dark matter); errors: posterior σ ⊕ 0.7″ cosmic shear.",
        "",
    ]
    for est, s in result["stack"].items():
        r, t = s["b_r"], s["b_t"]
        kpc = s["kpc_per_arcsec_mean"]
        lines += [
            f"**{est.upper()}**: ⟨b_r⟩ = {r['weighted']:+.2f} ± {r['weighted_err']:.2f}″ "
            f"({r['weighted'] * kpc:+.1f} ± {r['weighted_err'] * kpc:.1f} kpc, "
            f"{r['significance']:.1f}σ); ⟨b_t⟩ = {t['weighted']:+.2f} ± "
            f"{t['weighted_err']:.2f}″ ({t['significance']:+.1f}σ, the systematics check); "
            f"plain means {r['plain']:+.2f} ± {r['plain_err']:.2f}″ and "
            f"{t['plain']:+.2f} ± {t['plain_err']:.2f}″.",
            "",
        ]
    lines += [
        "| cluster | halo | distance [″] | b_r ML [″] | b_t ML [″] | σ(b_r) [″] | b_r ML [kpc] |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {r['cluster']} | {r['halo']} | {r['distance_arcsec']:.1f} | "
        f"{r['ml']['b_r']:+.2f} | {r['ml']['b_t']:+.2f} | {r['sigma_b_r']:.2f} | "
        f"{r['ml']['b_r_kpc']:+.1f} |"
        for r in rows
    ]
    lines += ["", "![b_r and b_t of every sub-halo](bulleticity.png)", ""]
    return lines
