"""Singular isothermal sphere and ellipsoid (Kormann, Schneider & Bartelmann 1994).

The halo of mass M200c has σ_v² = G M200 / (2 r200c) and Einstein radius θE = 4π (σ_v/c)² β.
SIE: κ = θE / (2 √(q x′² + y′²/q)), x′ along the major axis, q = √((1 − ε)/(1 + ε)) for the
χ-type ellipticity ε of the density contours; θE is the circularised Einstein radius. The shear of
every isothermal lens is γ = −κ e^{2iφ}, φ the position angle of the galaxy about the centre.
"""

from __future__ import annotations

import numpy as np

from .base import HaloProfile, batch_params, offsets, register, rotate


def axis_ratio(ellipticity: np.ndarray) -> np.ndarray:
    """q = b/a of contours with χ-type ellipticity ε = (a² − b²)/(a² + b²)."""
    e = np.asarray(ellipticity, dtype=float)
    return np.sqrt((1.0 - e) / (1.0 + e))


def _isothermal(x, y, beta, geometry, x0, y0, m200, eps, angle):
    dx, dy, r = offsets(x, y, x0, y0)
    xp, yp = rotate(dx, dy, angle)
    q = axis_ratio(eps)
    theta_e = geometry.einstein_radius_inf(m200)
    denom = np.maximum(np.sqrt(q * xp**2 + yp**2 / q), 1e-4)
    kappa = theta_e / (2.0 * denom) * beta
    return kappa, -kappa * (dx + 1j * dy) ** 2 / r**2


@register
class SIS(HaloProfile):
    """Singular isothermal sphere of mass M200c."""

    name = "sis"
    params = ("x", "y", "m200")
    units = {"x": "arcsec", "y": "arcsec", "m200": "solMass"}
    bounds = {"x": (-np.inf, np.inf), "y": (-np.inf, np.inf), "m200": (0.0, np.inf)}

    def kappa_gamma(self, x, y, beta, geometry, params):
        x0, y0, m200 = batch_params(params, self.params)
        return _isothermal(x, y, beta, geometry, x0, y0, m200, 0.0, 0.0)


@register
class SIE(HaloProfile):
    """Singular isothermal ellipsoid of mass M200c, density ellipticity ε at ``angle`` deg."""

    name = "sie"
    params = ("x", "y", "m200", "ellipticity", "angle")
    units = {"x": "arcsec", "y": "arcsec", "m200": "solMass", "ellipticity": "", "angle": "deg"}
    bounds = {
        "x": (-np.inf, np.inf),
        "y": (-np.inf, np.inf),
        "m200": (0.0, np.inf),
        "ellipticity": (0.0, 1.0),
        "angle": (-360.0, 360.0),
    }

    def kappa_gamma(self, x, y, beta, geometry, params):
        x0, y0, m200, eps, angle = batch_params(params, self.params)
        return _isothermal(x, y, beta, geometry, x0, y0, m200, eps, angle)
