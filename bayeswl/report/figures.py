"""Figures in the style of the paper (matplotlib, Agg backend, PNG)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..cosmology import LensGeometry  # noqa: E402
from ..lensing import Halo, reduced_shear, total_kappa_gamma  # noqa: E402
from ..profiles import get_profile  # noqa: E402


def shear_whiskers(
    truth: dict,
    geometry: LensGeometry,
    *,
    field_size: float = 200.0,
    z_source: float = 1.0,
    n_grid: int = 25,
    out: str | Path,
    title: str = "",
) -> Path:
    """The reduced-shear whisker map of the paper's Fig. 1: sticks of length ∝ |g| at arg(g)/2."""
    halos = [
        Halo(get_profile(s["profile"]), {k: v for k, v in s.items() if k != "profile"})
        for s in truth.values()
    ]
    half = field_size / 2.0
    ax1 = np.linspace(-half, half, n_grid)
    gx, gy = np.meshgrid(ax1, ax1)
    kappa, gamma = total_kappa_gamma(
        halos, gx.ravel(), gy.ravel(), float(geometry.beta(z_source)), geometry
    )
    g = reduced_shear(kappa[0], gamma[0])
    amp, ang = np.abs(g), 0.5 * np.angle(g)
    scale = 0.8 * (ax1[1] - ax1[0]) / max(np.percentile(amp, 95), 1e-12)
    fig, ax = plt.subplots(figsize=(6.2, 6))
    ax.quiver(
        gx.ravel(),
        gy.ravel(),
        amp * np.cos(ang),
        amp * np.sin(ang),
        angles="xy",
        scale_units="xy",
        scale=1.0 / scale,
        headwidth=0,
        headlength=0,
        headaxislength=0,
        pivot="middle",
        width=0.004,
        color="k",
    )
    for name, s in truth.items():
        ax.plot(
            s["x"],
            s["y"],
            "o",
            mfc="none",
            ms=14,
            mew=1.5,
            label=f"{name}: {s['profile']} M200={s['m200']:.2g}",
        )
    ref = 0.1
    ax.plot(
        [-half * 0.95, -half * 0.95 + ref * scale], [-half * 1.08] * 2, "k-", lw=2, clip_on=False
    )
    ax.text(-half * 0.95 + ref * scale + 3, -half * 1.08, f"|g| = {ref}", va="center", fontsize=8)
    ax.set(
        xlim=(-half * 1.05, half * 1.05),
        ylim=(-half * 1.05, half * 1.05),
        aspect="equal",
        xlabel="x [arcsec] (west →)",
        ylabel="y [arcsec] (north ↑)",
        title=title or f"reduced shear, z_lens={geometry.z_lens}, z_s={z_source}",
    )
    ax.legend(loc="upper right", fontsize=7)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out
