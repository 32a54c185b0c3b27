"""Pseudo-elliptical NFW (Golse & Kneib 2002), as Lenstool and the paper use.

The potential is that of the spherical NFW evaluated at the elliptical radius
``r_ε² = (1 − ε) x′² + (1 + ε) y′²`` (x′ along the major axis, at ``angle`` degrees from +x), ε the
χ-type ellipticity of the *potential*. With ψ′(r) = r κ̄(r) and ψ″(r) = 2κ(r) − κ̄(r) of the
spherical halo, the chain rule gives, for A = 1 − ε and B = 1 + ε,

* ψ_x′x′ = 2κ A²x′²/r² + κ̄ (A − 2A²x′²/r²)
* ψ_y′y′ = 2κ B²y′²/r² + κ̄ (B − 2B²y′²/r²)
* ψ_x′y′ = 2(κ − κ̄) A B x′ y′ / r²

and κ = (ψ_x′x′ + ψ_y′y′)/2, γ′ = (ψ_x′x′ − ψ_y′y′)/2 + i ψ_x′y′, rotated back by e^{2i·angle}.
The surface density is more elliptical than the potential (``docs/profiles.md``).
"""

from __future__ import annotations

import numpy as np

from .._numba import njit
from ..cosmology import maccio08_concentration
from . import _nfw_radial as radial
from .base import HaloProfile, batch_params, offsets, register, rotate, scale_constants
from .nfw import halo_row_scales, nfw_f_h, nfw_potential_dimless, nfw_scales

#: floor of r_ε² [arcsec²] (a galaxy on the centre)
R2_MIN = 1e-8


@njit(fast=True)
def pe_nfw_kernel(pp, consts, x, y, tables, kappa, g1, g2):  # pragma: no cover - compiled
    """Adds κ, γ (β = 1); ``pp`` rows: x, y, m200, c200, ellipticity, angle [deg].

    Three loops over galaxies per row, as :func:`~bayeswl.profiles.nfw.nfw_kernel`.
    """
    n = x.size
    q, qbits, f, hb = radial.lookup_buffers(n)
    for k in range(pp.shape[0]):
        x0, y0, ks, inv_ts2 = halo_row_scales(pp, k, consts)
        if ks == 0.0:
            continue
        a, b = 1.0 - pp[k, 4], 1.0 + pp[k, 4]
        t = pp[k, 5] * (np.pi / 180.0)
        ca, sa, c2, s2 = np.cos(t), np.sin(t), np.cos(2.0 * t), np.sin(2.0 * t)
        for i in range(n):
            dx = x[i] - x0
            dy = y[i] - y0
            xp = dx * ca + dy * sa
            yp = -dx * sa + dy * ca
            q[i] = max(a * xp * xp + b * yp * yp, R2_MIN) * inv_ts2
        radial.f_hb_many(q, qbits, tables, f, hb)
        for i in range(n):
            dx = x[i] - x0
            dy = y[i] - y0
            xp = dx * ca + dy * sa
            yp = -dx * sa + dy * ca
            r2 = max(a * xp * xp + b * yp * yp, R2_MIN)
            kk = 2.0 * ks * f[i]
            kb = ks * hb[i]
            ax2 = a * a * xp * xp / r2
            by2 = b * b * yp * yp / r2
            axy = a * b * xp * yp / r2
            pxx = 2.0 * kk * ax2 + kb * (a - 2.0 * ax2)
            pyy = 2.0 * kk * by2 + kb * (b - 2.0 * by2)
            pxy = 2.0 * (kk - kb) * axy
            kappa[k, i] += 0.5 * (pxx + pyy)
            gr1 = 0.5 * (pxx - pyy)
            g1[k, i] += gr1 * c2 - pxy * s2
            g2[k, i] += gr1 * s2 + pxy * c2


@register
class PseudoEllipticalNFW(HaloProfile):
    """NFW with an elliptical potential of ellipticity ``ellipticity`` at ``angle`` degrees."""

    name = "pe_nfw"
    family = "nfw"
    params = ("x", "y", "m200", "c200", "ellipticity", "angle")
    concentration_param = "c200"
    concentration_rules = {"maccio08": maccio08_concentration}
    example = {"x": 3.0, "y": -2.0, "m200": 8e14, "c200": 4.0, "ellipticity": 0.2, "angle": 30.0}
    units = {
        "x": "arcsec",
        "y": "arcsec",
        "m200": "solMass",
        "c200": "",
        "ellipticity": "",
        "angle": "deg",
    }
    bounds = {
        "x": (-np.inf, np.inf),
        "y": (-np.inf, np.inf),
        "m200": (0.0, np.inf),
        "c200": (1e-3, 1e3),
        "ellipticity": (0.0, 1.0),
        "angle": (-360.0, 360.0),
    }
    periods = {"angle": 180.0}  # an ellipse turned by 180 deg is the same ellipse

    def kappa_gamma(self, x, y, beta, geometry, params):
        x0, y0, m200, c200, eps, angle = batch_params(params, self.params)
        theta_s, kappa_s = nfw_scales(m200, c200, geometry)
        dx, dy, _ = offsets(x, y, x0, y0)
        xp, yp = rotate(dx, dy, angle)
        a, b = 1.0 - eps, 1.0 + eps
        r2 = np.maximum(a * xp**2 + b * yp**2, R2_MIN)
        X = np.sqrt(r2) / theta_s
        f, h = nfw_f_h(X)
        k = 2.0 * kappa_s * f
        kbar = 4.0 * kappa_s * h / X**2
        ax2, by2, axy = a * a * xp**2 / r2, b * b * yp**2 / r2, a * b * xp * yp / r2
        psi_xx = 2.0 * k * ax2 + kbar * (a - 2.0 * ax2)
        psi_yy = 2.0 * k * by2 + kbar * (b - 2.0 * by2)
        psi_xy = 2.0 * (k - kbar) * axy
        kappa = 0.5 * (psi_xx + psi_yy) * beta
        gamma_rot = (0.5 * (psi_xx - psi_yy) + 1j * psi_xy) * beta
        return kappa, gamma_rot * np.exp(2j * np.deg2rad(angle))

    kernel = staticmethod(pe_nfw_kernel)

    def kernel_constants(self, geometry):
        return scale_constants(geometry)

    def kernel_aux(self, fixed):
        return radial.tables()

    def potential(self, x, y, beta, geometry, params):
        """Lensing potential ψ [arcsec²], shape (K, N)."""
        x0, y0, m200, c200, eps, angle = batch_params(params, self.params)
        theta_s, kappa_s = nfw_scales(m200, c200, geometry)
        dx, dy, _ = offsets(x, y, x0, y0)
        xp, yp = rotate(dx, dy, angle)
        r = np.sqrt(np.maximum((1.0 - eps) * xp**2 + (1.0 + eps) * yp**2, R2_MIN))
        return 4.0 * kappa_s * theta_s**2 * nfw_potential_dimless(r / theta_s) * beta
