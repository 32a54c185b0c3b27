"""Spherical NFW halo: Wright & Brainerd (2000) convergence and shear, exact at all radii.

With X = θ/θ_s, θ_s = r_s/D_l, r_s = r200c/c200 and κ_s = δ_c ρ_c r_s / Σ_crit:

* κ(X) = 2 κ_s f(X),         f(X) = (1 − F(X)) / (X² − 1)
* κ̄(<X) = 4 κ_s h(X) / X²,   h(X) = F(X) + ln(X/2)
* γ_t = κ̄ − κ

with F(X) = arccosh(1/X)/√(1−X²) (X < 1), 1 (X = 1), arccos(1/X)/√(X²−1) (X > 1), and
δ_c = (200/3) c³ / [ln(1+c) − c/(1+c)]. Near X = 1, f and F use Taylor series (|X−1| < 1e-2,
error < 1e-11) to avoid the 0/0 of the closed forms, and h a small-X series below X = 1e-2.
"""

from __future__ import annotations

import numpy as np

from .._numba import njit, use_compiled
from ..cosmology import LensGeometry, maccio08_concentration, r200_from
from . import _nfw_radial as radial
from ._nfw_radial import nfw_F, nfw_f, nfw_h  # noqa: F401  (the radial functions, re-exported)
from .base import (
    R_MIN_ARCSEC,
    HaloProfile,
    batch_params,
    offsets,
    register,
    scale_constants,
    tangential_to_complex,
)


def nfw_f_h(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """f(X) and h(X) together: compiled where :func:`bayeswl._numba.use_compiled`, else numpy."""
    if use_compiled():
        return radial.f_h_compiled(x)
    return nfw_f(x), nfw_h(x)


def nfw_potential_dimless(x: np.ndarray) -> np.ndarray:
    """g(X) with ψ = 4 κ_s θ_s² g(X): [ln²(X/2) − arccosh²(1/X)]/2 (X<1), + arccos² (X≥1)."""
    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore"):
        inner = -(np.arccosh(1.0 / np.minimum(x, 1.0)) ** 2)
        outer = np.arccos(1.0 / np.maximum(x, 1.0)) ** 2
    return 0.5 * (np.log(x / 2.0) ** 2 + np.where(x < 1.0, inner, outer))


def nfw_scale_values(m200, c200, rho_crit, sigma_crit_inf, mpc_to_arcsec):
    """θ_s [arcsec] and κ_s (β = 1) of NFW halos with M200c > 0 and c200 > 0: r_s = r200/c,
    δ_c = (200/3) c³/[ln(1 + c) − c/(1 + c)], κ_s = δ_c ρ_c r_s / Σ_crit,∞. Plain arithmetic,
    shared by the numpy path and the compiled kernels."""
    r_s = r200_from(m200, rho_crit) / c200
    delta_c = (200.0 / 3.0) * c200**3 / (np.log1p(c200) - c200 / (1.0 + c200))
    return r_s * mpc_to_arcsec, delta_c * rho_crit * r_s / sigma_crit_inf


def nfw_scales(m200: np.ndarray, c200: np.ndarray, geometry: LensGeometry):
    """θ_s [arcsec] and κ_s (β = 1) of NFW halos; massless or c ≤ 0 halos get κ_s = 0."""
    m200 = np.asarray(m200, dtype=float)
    c200 = np.asarray(c200, dtype=float)
    good = (m200 > 0) & (c200 > 0)
    theta_s, kappa_s = nfw_scale_values(
        np.where(good, m200, 1.0), np.where(good, c200, 1.0), *scale_constants(geometry)
    )
    return theta_s, np.where(good, kappa_s, 0.0)


_scale_values_c = njit(nfw_scale_values)


@njit
def halo_row_scales(pp, k, consts):
    """x0, y0, κ_s and 1/θ_s² of row k of an NFW-type kernel's ``pp`` (κ_s = 0: massless)."""
    m200, c200 = pp[k, 2], pp[k, 3]
    if not (m200 > 0.0 and c200 > 0.0):
        return pp[k, 0], pp[k, 1], 0.0, 1.0
    theta_s, ks = _scale_values_c(m200, c200, consts[0], consts[1], consts[2])
    return pp[k, 0], pp[k, 1], ks, 1.0 / (theta_s * theta_s)


@njit(fast=True)
def nfw_kernel(pp, consts, x, y, tables, kappa, g1, g2):  # pragma: no cover - compiled
    """Adds κ, γ (β = 1) of spherical NFW halos; ``pp`` rows: x, y, m200, c200.

    Per row three loops over galaxies, the first and last vectorised: X² of every galaxy, the
    table lookup of f and 4h/X² (:func:`~bayeswl.profiles._nfw_radial.f_hb_many`), the sums.
    """
    rmin2 = R_MIN_ARCSEC * R_MIN_ARCSEC
    n = x.size
    q, qbits, f, hb = radial.lookup_buffers(n)
    for k in range(pp.shape[0]):
        x0, y0, ks, inv_ts2 = halo_row_scales(pp, k, consts)
        if ks == 0.0:
            continue
        for i in range(n):
            dx = x[i] - x0
            dy = y[i] - y0
            q[i] = max(dx * dx + dy * dy, rmin2) * inv_ts2
        radial.f_hb_many(q, qbits, tables, f, hb)
        for i in range(n):
            dx = x[i] - x0
            dy = y[i] - y0
            r2 = max(dx * dx + dy * dy, rmin2)
            gt = ks * (hb[i] - 2.0 * f[i]) / r2
            kappa[k, i] += 2.0 * ks * f[i]
            g1[k, i] -= gt * (dx * dx - dy * dy)
            g2[k, i] -= gt * 2.0 * dx * dy


@register
class NFW(HaloProfile):
    """Spherical Navarro–Frenk–White halo of mass M200c and concentration c200."""

    name = "nfw"
    family = "nfw"
    params = ("x", "y", "m200", "c200")
    concentration_param = "c200"
    concentration_rules = {"maccio08": maccio08_concentration}
    example = {"x": 3.0, "y": -2.0, "m200": 8e14, "c200": 4.0}
    units = {"x": "arcsec", "y": "arcsec", "m200": "solMass", "c200": ""}
    bounds = {
        "x": (-np.inf, np.inf),
        "y": (-np.inf, np.inf),
        "m200": (0.0, np.inf),
        "c200": (1e-3, 1e3),
    }

    def kappa_gamma(self, x, y, beta, geometry, params):
        x0, y0, m200, c200 = batch_params(params, self.params)
        theta_s, kappa_s = nfw_scales(m200, c200, geometry)
        dx, dy, r = offsets(x, y, x0, y0)
        X = r / theta_s
        f, h = nfw_f_h(X)
        kappa = 2.0 * kappa_s * f * beta
        gamma_t = kappa_s * (4.0 * h / X**2 - 2.0 * f) * beta
        return kappa, tangential_to_complex(gamma_t, dx, dy, r)

    kernel = staticmethod(nfw_kernel)

    def sample_projected(self, rng, n, params, geometry, r_max):
        """Radii by inverting the projected mass within X = r/θ_s, ∝ h(X) (h(0) = 0), on a
        log grid out to ``r_max``; angles uniform. c200 absent: Macciò et al. (2008)."""
        m200 = params["m200"]
        c200 = params.get("c200", float(geometry.concentration(m200)))
        theta_s, _ = nfw_scales(m200, c200, geometry)
        grid = np.concatenate([[0.0], np.geomspace(1e-6, r_max / theta_s, 4000)])
        cdf = np.concatenate([[0.0], nfw_h(grid[1:])])
        cdf /= cdf[-1]
        r = theta_s * np.interp(rng.uniform(size=n), cdf, grid)
        t = rng.uniform(0.0, 2.0 * np.pi, n)
        return r * np.cos(t), r * np.sin(t)

    def kernel_constants(self, geometry):
        return scale_constants(geometry)

    def kernel_aux(self, fixed):
        return radial.tables()

    def potential(self, x, y, beta, geometry, params):
        """Lensing potential ψ [arcsec²], shape (K, N)."""
        x0, y0, m200, c200 = batch_params(params, self.params)
        theta_s, kappa_s = nfw_scales(m200, c200, geometry)
        _, _, r = offsets(x, y, x0, y0)
        return 4.0 * kappa_s * theta_s**2 * nfw_potential_dimless(r / theta_s) * beta
