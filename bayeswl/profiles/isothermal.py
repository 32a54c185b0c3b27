"""Singular isothermal sphere and ellipsoid (Kormann, Schneider & Bartelmann 1994).

The halo of mass M200c has σ_v² = G M200 / (2 r200c) and Einstein radius θE = 4π (σ_v/c)² β.
SIE: κ = θE / (2 √(q x′² + y′²/q)), x′ along the major axis, q = √((1 − ε)/(1 + ε)) for the
χ-type ellipticity ε of the density contours; θE is the circularised Einstein radius. The shear of
every isothermal lens is γ = −κ e^{2iφ}, φ the position angle of the galaxy about the centre.
"""

from __future__ import annotations

import numpy as np

from .._numba import njit
from ..cosmology import einstein_radius_from
from .base import (
    R_MIN_ARCSEC,
    HaloProfile,
    batch_params,
    offsets,
    register,
    rotate,
)

#: floor of the elliptical radius √(q x′² + y′²/q) [arcsec]
ELLIPTICAL_R_MIN = 1e-4


@njit
def axis_ratio_of(e):
    """q = b/a of contours with χ-type ellipticity ε = (a² − b²)/(a² + b²) (plain arithmetic)."""
    return np.sqrt((1.0 - e) / (1.0 + e))


def axis_ratio(ellipticity: np.ndarray) -> np.ndarray:
    """q = b/a of contours with χ-type ellipticity ε (arrays or scalars)."""
    return axis_ratio_of(np.asarray(ellipticity, dtype=float))


def _isothermal(x, y, beta, geometry, x0, y0, m200, eps, angle):
    dx, dy, r = offsets(x, y, x0, y0)
    xp, yp = rotate(dx, dy, angle)
    q = axis_ratio(eps)
    theta_e = geometry.einstein_radius_inf(m200)
    denom = np.maximum(np.sqrt(q * xp**2 + yp**2 / q), ELLIPTICAL_R_MIN)
    kappa = theta_e / (2.0 * denom) * beta
    return kappa, -kappa * (dx + 1j * dy) ** 2 / r**2


@njit(fast=True)
def isothermal_kernel(pp, consts, x, y, aux, kappa, g1, g2):  # pragma: no cover - compiled
    """Adds κ, γ (β = 1) of SIS or SIE halos; ``pp`` rows: x, y, m200[, ellipticity, angle]."""
    rmin2 = R_MIN_ARCSEC * R_MIN_ARCSEC
    elliptical = pp.shape[1] > 3
    for k in range(pp.shape[0]):
        x0, y0, m200 = pp[k, 0], pp[k, 1], pp[k, 2]
        if not m200 > 0.0:
            continue
        half_te = 0.5 * einstein_radius_from(m200, consts[0])
        q = axis_ratio_of(pp[k, 3]) if elliptical else 1.0
        t = pp[k, 4] * (np.pi / 180.0) if elliptical else 0.0
        ca, sa = np.cos(t), np.sin(t)
        for i in range(x.size):
            dx = x[i] - x0
            dy = y[i] - y0
            xp = dx * ca + dy * sa
            yp = -dx * sa + dy * ca
            kk = half_te / max(np.sqrt(q * xp * xp + yp * yp / q), ELLIPTICAL_R_MIN)
            r2 = max(dx * dx + dy * dy, rmin2)
            kappa[k, i] += kk
            g1[k, i] -= kk * (dx * dx - dy * dy) / r2
            g2[k, i] -= kk * 2.0 * dx * dy / r2


def _constants(geometry) -> np.ndarray:
    """ρ_c [M_sun/Mpc³]: what the kernel reads of the lens geometry (θE from M200)."""
    return np.array([geometry.rho_crit])


@register
class SIS(HaloProfile):
    """Singular isothermal sphere of mass M200c."""

    name = "sis"
    family = "isothermal"
    params = ("x", "y", "m200")
    example = {"x": 3.0, "y": -2.0, "m200": 8e14}
    units = {"x": "arcsec", "y": "arcsec", "m200": "solMass"}
    bounds = {"x": (-np.inf, np.inf), "y": (-np.inf, np.inf), "m200": (0.0, np.inf)}

    def kappa_gamma(self, x, y, beta, geometry, params):
        x0, y0, m200 = batch_params(params, self.params)
        return _isothermal(x, y, beta, geometry, x0, y0, m200, 0.0, 0.0)

    kernel = staticmethod(isothermal_kernel)

    def kernel_constants(self, geometry):
        return _constants(geometry)

    def potential(self, x, y, beta, geometry, params):
        """Lensing potential ψ = θE θ [arcsec²], shape (K, N)."""
        x0, y0, m200 = batch_params(params, self.params)
        _, _, r = offsets(x, y, x0, y0)
        return geometry.einstein_radius_inf(m200) * r * beta


@register
class SIE(HaloProfile):
    """Singular isothermal ellipsoid of mass M200c, density ellipticity ε at ``angle`` deg."""

    name = "sie"
    family = "isothermal"
    params = ("x", "y", "m200", "ellipticity", "angle")
    example = {"x": 3.0, "y": -2.0, "m200": 8e14, "ellipticity": 0.2, "angle": 30.0}
    units = {"x": "arcsec", "y": "arcsec", "m200": "solMass", "ellipticity": "", "angle": "deg"}
    bounds = {
        "x": (-np.inf, np.inf),
        "y": (-np.inf, np.inf),
        "m200": (0.0, np.inf),
        "ellipticity": (0.0, 1.0),
        "angle": (-360.0, 360.0),
    }
    periods = {"angle": 180.0}  # an ellipse turned by 180 deg is the same ellipse

    def kappa_gamma(self, x, y, beta, geometry, params):
        x0, y0, m200, eps, angle = batch_params(params, self.params)
        return _isothermal(x, y, beta, geometry, x0, y0, m200, eps, angle)

    kernel = staticmethod(isothermal_kernel)

    def kernel_constants(self, geometry):
        return _constants(geometry)
