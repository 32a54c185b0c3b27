"""Einasto halo: a profile without closed-form lensing, through :class:`RadialTable`.

ρ(r) = ρ₋₂ exp(−(2/α)[(r/r₋₂)^α − 1]) (Einasto 1965; Navarro et al. 2004), with r₋₂ = r200c/c200
the radius where the logarithmic slope is −2 (NFW's r_s) and ρ₋₂ fixed by the mass within
r200c: M200c = 4π ρ₋₂ r₋₂³ I(c), I(c) = (e^{2/α}/α)(α/2)^{3/α} γ(3/α, (2/α)c^α) (γ the lower
incomplete gamma function). With X = R/r₋₂ the projected density is Σ = ρ₋₂ r₋₂ s(X),

    s(X) = 2 ∫₀^∞ exp(−(2/α)[(X² + ζ²)^{α/2} − 1]) dζ,

computed by Gauss–Legendre quadrature in ln ζ and tabulated once per α (cached per process):
κ = κ_s s(X), γ_t = κ_s (s̄ − s), κ_s = ρ₋₂ r₋₂ / Σ_crit,∞ (β = 1). α ≈ 0.17–0.2 for cluster
halos (Gao et al. 2008). Each distinct α costs a table (~0.6 CPU-s), so α is best fixed
(``alpha: 0.18``); a model that fixes it runs the compiled kernel (:func:`einasto_kernel`,
which reads the table and a spline of ln I(ln c) for that α), one with a free α the numpy
likelihood.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .._numba import njit
from ..cosmology import LensGeometry, r200_from
from .base import (
    R_MIN_ARCSEC,
    HaloProfile,
    batch_params,
    offsets,
    register,
    scale_constants,
    tangential_to_complex,
)
from .radial_table import RadialTable, pack_spline, spline_value, table_values

#: Gauss–Legendre panels and nodes per panel of the line-of-sight integral in ln ζ
_PANELS, _PANEL_NODES = 64, 16
#: the integral runs from ζ = 1e-12 to where the exponent has fallen by 80 (e^-80)
_ZETA_MIN, _TAIL = 1e-12, 80.0
#: the compiled kernel's spline of ln I(c): nodes uniform in ln c over c200's bounds
_LN_C_NODES, _C_RANGE = 2001, (1e-3, 1e3)


def einasto_surface_density(x: np.ndarray, alpha: float) -> np.ndarray:
    """s(X) = Σ / (ρ₋₂ r₋₂) of an Einasto profile of shape ``alpha`` at X = R/r₋₂ > 0."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    zeta_max = (1.0 + 0.5 * alpha * _TAIL + np.max(x) ** alpha) ** (1.0 / alpha)
    edges = np.linspace(np.log(_ZETA_MIN), np.log(zeta_max), _PANELS + 1)
    t, w = np.polynomial.legendre.leggauss(_PANEL_NODES)
    half = 0.5 * np.diff(edges)[:, None]
    v = (0.5 * (edges[:-1] + edges[1:])[:, None] + half * t[None, :]).ravel()
    wv = (half * w[None, :]).ravel()
    zeta = np.exp(v)
    out = np.empty(x.shape)
    for i in range(0, x.size, 512):  # (512, nodes) at a time
        xi = x[i : i + 512, None]
        r_alpha = (xi * xi + zeta[None, :] ** 2) ** (0.5 * alpha)
        f0 = np.exp(-(2.0 / alpha) * (xi[:, 0] ** alpha - 1.0))  # ∫₀^ζ_min, integrand flat
        f = np.exp(-(2.0 / alpha) * (r_alpha - 1.0))
        out[i : i + 512] = 2.0 * (f0 * _ZETA_MIN + (f * zeta[None, :]) @ wv)
    return out


def einasto_mass_integral(c: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """I(c) = ∫₀^c x² exp(−(2/α)(x^α − 1)) dx, so that M(<c r₋₂) = 4π ρ₋₂ r₋₂³ I(c)."""
    from scipy.special import gamma, gammainc

    c, alpha = np.asarray(c, dtype=float), np.asarray(alpha, dtype=float)
    s = 3.0 / alpha
    return (
        (np.exp(2.0 / alpha) / alpha)
        * (alpha / 2.0) ** s
        * gamma(s)
        * gammainc(s, (2.0 / alpha) * c**alpha)
    )


@functools.lru_cache(maxsize=32)
def einasto_table(alpha: float) -> RadialTable:
    """The lensing table of shape ``alpha`` (one per α and process). It ends at X = 10⁴ or
    where the density has fallen by e⁻⁶⁰⁰ (α ≳ 0.55), whichever is nearer: beyond, s(X)
    underflows and the table takes the mass as converged."""
    x_max = min(1e4, (1.0 + 300.0 * alpha) ** (1.0 / alpha))
    return RadialTable(lambda x: einasto_surface_density(x, alpha), x_max=x_max)


def einasto_scale_values(m200, c200, mass_integral, rho_crit, sigma_crit_inf, mpc_to_arcsec):
    """θ₋₂ [arcsec] and κ_s (β = 1) of Einasto halos with M200c > 0 and c200 > 0, given
    ``mass_integral`` I(c200): r₋₂ = r200/c, ρ₋₂ = M200/(4π r₋₂³ I), κ_s = ρ₋₂ r₋₂ / Σ_crit,∞.
    Plain arithmetic, shared by the numpy path (I from scipy) and the kernel (I from its
    spline)."""
    r_s = r200_from(m200, rho_crit) / c200
    rho_s = m200 / (4.0 * np.pi * r_s**3 * mass_integral)
    return r_s * mpc_to_arcsec, rho_s * r_s / sigma_crit_inf


_scale_values_c = njit(einasto_scale_values)


def einasto_scales(m200, c200, alpha, geometry: LensGeometry):
    """θ₋₂ [arcsec] and κ_s = ρ₋₂ r₋₂ / Σ_crit,∞ of Einasto halos (massless: κ_s = 0)."""
    m200, c200, alpha = (np.asarray(a, dtype=float) for a in (m200, c200, alpha))
    good = (m200 > 0) & (c200 > 0)
    m, c = np.where(good, m200, 1.0), np.where(good, c200, 1.0)
    theta_s, kappa_s = einasto_scale_values(
        m, c, einasto_mass_integral(c, alpha), *scale_constants(geometry)
    )
    return theta_s, np.where(good, kappa_s, 0.0)


@functools.lru_cache(maxsize=32)
def einasto_kernel_aux(alpha: float) -> np.ndarray:
    """What :func:`einasto_kernel` reads for shape ``alpha``: α, the length of the packed
    spline of ln I over ln c (c200's bounds, error ~1e-11), that spline, then the lensing table
    (:meth:`RadialTable.packed`). Read-only, one per α and process."""
    from scipy.interpolate import CubicSpline

    ln_c = np.linspace(np.log(_C_RANGE[0]), np.log(_C_RANGE[1]), _LN_C_NODES)
    ln_i = pack_spline(CubicSpline(ln_c, np.log(einasto_mass_integral(np.exp(ln_c), alpha))))
    aux = np.concatenate([[alpha, float(ln_i.size)], ln_i, einasto_table(alpha).packed()])
    aux.flags.writeable = False
    return aux


@njit(fast=True)
def einasto_kernel(pp, consts, x, y, aux, kappa, g1, g2):  # pragma: no cover - compiled
    """Adds κ, γ (β = 1) of spherical Einasto halos of the shape α that ``aux``
    (:func:`einasto_kernel_aux`) was built for; ``pp`` rows: x, y, m200, c200, α. ``consts``:
    :func:`~bayeswl.profiles.base.scale_constants`. The scales by :func:`einasto_scale_values`,
    with I(c) from the spline."""
    rmin2 = R_MIN_ARCSEC * R_MIN_ARCSEC
    table = 2 + int(aux[1])
    for k in range(pp.shape[0]):
        if pp[k, 4] != aux[0]:
            raise ValueError("einasto kernel: a row's alpha differs from its table's")
        m200, c200 = pp[k, 2], pp[k, 3]
        if not (m200 > 0.0 and c200 > 0.0):
            continue
        lc = math.log(min(max(c200, _C_RANGE[0]), _C_RANGE[1]))
        theta_s, ks = _scale_values_c(m200, c200, math.exp(spline_value(aux, 2, lc)),
                                      consts[0], consts[1], consts[2])  # fmt: skip
        inv_ts = 1.0 / theta_s
        for i in range(x.size):
            dx = x[i] - pp[k, 0]
            dy = y[i] - pp[k, 1]
            r2 = max(dx * dx + dy * dy, rmin2)
            s, mean = table_values(aux, table, math.sqrt(r2) * inv_ts)
            gt = ks * (mean - s) / r2
            kappa[k, i] += ks * s
            g1[k, i] -= gt * (dx * dx - dy * dy)
            g2[k, i] -= gt * 2.0 * dx * dy


@register
class Einasto(HaloProfile):
    """Spherical Einasto halo of mass M200c, concentration c200 = r200c/r₋₂ and shape α."""

    name = "einasto"
    family = "einasto"
    params = ("x", "y", "m200", "c200", "alpha")
    concentration_param = "c200"
    example = {"x": 3.0, "y": -2.0, "m200": 8e14, "c200": 4.0, "alpha": 0.18}
    units = {"x": "arcsec", "y": "arcsec", "m200": "solMass", "c200": "", "alpha": ""}
    bounds = {
        "x": (-np.inf, np.inf),
        "y": (-np.inf, np.inf),
        "m200": (0.0, np.inf),
        "c200": _C_RANGE,
        "alpha": (0.05, 1.0),
    }

    def kappa_gamma(self, x, y, beta, geometry, params):
        x0, y0, m200, c200, alpha = batch_params(params, self.params)
        theta_s, kappa_s = einasto_scales(m200, c200, alpha, geometry)
        dx, dy, r = offsets(x, y, x0, y0)
        X = r / theta_s
        alpha = np.broadcast_to(alpha, (X.shape[0], 1))
        s, mean = np.empty(X.shape), np.empty(X.shape)
        for a in np.unique(alpha):  # one table per distinct shape
            rows = alpha[:, 0] == a
            s[rows], mean[rows] = einasto_table(float(a))(X[rows])
        kappa = kappa_s * s * beta
        gamma_t = kappa_s * (mean - s) * beta
        return kappa, tangential_to_complex(gamma_t, dx, dy, r)

    kernel = staticmethod(einasto_kernel)
    kernel_fixed = ("alpha",)

    def kernel_constants(self, geometry):
        return scale_constants(geometry)

    def kernel_aux(self, fixed):
        return einasto_kernel_aux(float(fixed["alpha"]))
