"""SIS analytic; SIE and pseudo-elliptical NFW against independent numerical references."""

import astropy.units as u
import numpy as np
import pytest
from astropy.constants import G, c
from scipy import integrate

from bayeswl.cosmology import LensGeometry
from bayeswl.profiles import get_profile
from bayeswl.profiles.isothermal import axis_ratio

GEO = LensGeometry(0.6)
BETA = float(GEO.beta(1.0))
FD_TOL = 0.01  # 1%, as the core issue asks of the elliptical references


def test_sis_analytic():
    m200 = 8e14
    r200 = GEO.r200(m200) * u.Mpc
    sigma2 = (G * m200 * u.Msun / (2 * r200)).to(u.km**2 / u.s**2)
    theta_e = (4 * np.pi * sigma2 / c**2).decompose().value * BETA * u.rad.to(u.arcsec)
    theta = np.array([2.0, 10.0, 49.0, 150.0])
    phi = np.deg2rad([0.0, 30.0, 100.0, 250.0])
    k, g = get_profile("sis").kappa_gamma(
        theta * np.cos(phi), theta * np.sin(phi), BETA, GEO, {"x": 0.0, "y": 0.0, "m200": m200}
    )
    assert np.allclose(k[0], theta_e / (2 * theta), rtol=1e-12)
    assert np.allclose(g[0], -theta_e / (2 * theta) * np.exp(2j * phi), rtol=1e-12)


def _sie_deflection_reference(x, y, theta_e, q):
    """SIE deflection by Keeton (2001, eqs. 26-29) 1D integrals of κ(ξ²), ξ² = x² + y²/q²."""

    def kappa_xi2(xi2):  # our κ = θE / (2 √(q x² + y²/q)) = θE / (2 √q ξ)
        return theta_e / (2 * np.sqrt(q) * np.sqrt(xi2))

    def j(n):
        def f(t):  # u = t², du = 2t dt removes the u^{-1/2} endpoint singularity
            uu = t * t
            d = 1 - (1 - q * q) * uu
            xi2 = uu * (x * x + y * y / d)
            return 2 * t * kappa_xi2(xi2) / d ** (n + 0.5)

        return integrate.quad(f, 0, 1, epsabs=0, epsrel=1e-11, limit=200)[0]

    return q * x * j(0), q * y * j(1)


@pytest.mark.parametrize("eps,angle", [(0.2, 0.0), (0.2, 45.0), (0.35, 120.0)])
def test_sie_against_keeton_integrals(eps, angle):
    q = float(axis_ratio(eps))
    m200 = 5e14
    theta_e = float(GEO.einstein_radius_inf(m200)) * BETA
    prof = get_profile("sie")
    par = {"x": 0.0, "y": 0.0, "m200": m200, "ellipticity": eps, "angle": angle}
    pts = [(30.0, 10.0), (-12.0, 40.0), (55.0, -70.0), (-20.0, -15.0)]
    t = np.deg2rad(angle)
    h = 1e-3
    for px, py in pts:
        # reference in the frame of the major axis, then rotated back
        xp, yp = px * np.cos(t) + py * np.sin(t), -px * np.sin(t) + py * np.cos(t)
        axp, ayp = _sie_deflection_reference(xp + h, yp, theta_e, q)
        axm, aym = _sie_deflection_reference(xp - h, yp, theta_e, q)
        bxp, byp = _sie_deflection_reference(xp, yp + h, theta_e, q)
        bxm, bym = _sie_deflection_reference(xp, yp - h, theta_e, q)
        dax_dx, day_dy = (axp - axm) / (2 * h), (byp - bym) / (2 * h)
        dax_dy = (bxp - bxm) / (2 * h)
        k_ref = 0.5 * (dax_dx + day_dy)
        g_ref = (0.5 * (dax_dx - day_dy) + 1j * dax_dy) * np.exp(2j * t)
        k, g = prof.kappa_gamma(np.array([px]), np.array([py]), BETA, GEO, par)
        assert k[0, 0] == pytest.approx(k_ref, rel=FD_TOL)
        assert abs(g[0, 0] - g_ref) < FD_TOL * abs(g_ref)


def test_sie_axis_ratio_convention():
    assert axis_ratio(0.2) == pytest.approx(0.8165, abs=1e-4)
    q = axis_ratio(0.3)
    assert (1 - q**2) / (1 + q**2) == pytest.approx(0.3, rel=1e-12)


@pytest.mark.parametrize("eps,angle", [(0.0, 0.0), (0.2, 0.0), (0.2, 45.0), (0.2, 90.0)])
def test_pe_nfw_against_potential_finite_differences(eps, angle):
    prof = get_profile("pe_nfw")
    par = {"x": 2.0, "y": -3.0, "m200": 8e14, "c200": 3.6, "ellipticity": eps, "angle": angle}
    rng = np.random.default_rng(11)
    x, y = rng.uniform(-90, 90, (2, 12))
    h = 1e-2 * np.hypot(x - 2.0, y + 3.0)  # step ∝ distance: one point lies 0.07" from the centre

    def psi(dx, dy):
        return prof.potential(x + dx, y + dy, BETA, GEO, par)[0]

    pxx = (psi(h, 0) - 2 * psi(0, 0) + psi(-h, 0)) / h**2
    pyy = (psi(0, h) - 2 * psi(0, 0) + psi(0, -h)) / h**2
    pxy = (psi(h, h) - psi(h, -h) - psi(-h, h) + psi(-h, -h)) / (4 * h * h)
    k_ref, g_ref = 0.5 * (pxx + pyy), 0.5 * (pxx - pyy) + 1j * pxy
    k, g = prof.kappa_gamma(x, y, BETA, GEO, par)
    assert np.allclose(k[0], k_ref, rtol=FD_TOL)
    assert np.all(np.abs(g[0] - g_ref) < FD_TOL * np.abs(g_ref))


def test_pe_nfw_reduces_to_nfw():
    common = {"x": 1.0, "y": 2.0, "m200": 3e14, "c200": 5.0}
    x, y = np.random.default_rng(3).uniform(-100, 100, (2, 40))
    k0, g0 = get_profile("nfw").kappa_gamma(x, y, BETA, GEO, common)
    k1, g1 = get_profile("pe_nfw").kappa_gamma(
        x, y, BETA, GEO, {**common, "ellipticity": 0.0, "angle": 33.0}
    )
    assert np.allclose(k0, k1, rtol=1e-12) and np.allclose(g0, g1, rtol=1e-11)


def test_pe_nfw_major_axis_is_along_angle():
    # at equal distance, the convergence is larger along the major axis than across it
    prof = get_profile("pe_nfw")
    par = {"x": 0.0, "y": 0.0, "m200": 8e14, "c200": 3.6, "ellipticity": 0.2, "angle": 90.0}
    k, _ = prof.kappa_gamma(np.array([0.0, 40.0]), np.array([40.0, 0.0]), BETA, GEO, par)
    assert k[0, 0] > k[0, 1]


def test_unknown_profile_is_one_line_error():
    from bayeswl.errors import BayeswlInputError

    with pytest.raises(BayeswlInputError, match="unknown profile.*'hernquist'"):
        get_profile("hernquist")
