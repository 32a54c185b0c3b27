"""NFW κ and γ against an independent line-of-sight and area quadrature of the 3D density."""

import numpy as np
import pytest
from scipy import integrate

from bayeswl._numba import numpy_reference
from bayeswl.cosmology import LensGeometry
from bayeswl.profiles import get_profile
from bayeswl.profiles import nfw as nfw_mod
from bayeswl.profiles.nfw import nfw_scales

RTOL = 1e-6
M200, Z_LENS, Z_SRC = 8e14, 0.6, 1.0


def _reference_kappa_gamma_t(theta, geo, c200):
    """κ(θ) and γ_t(θ) from ρ(r) = ρ_c δ_c / [x (1 + x)²] by numerical quadrature only."""
    r200 = geo.r200(M200)
    r_s = r200 / c200
    delta_c = (200 / 3) * c200**3 / (np.log1p(c200) - c200 / (1 + c200))
    rho_s = geo.rho_crit * delta_c
    sig_cr = geo.sigma_crit(Z_SRC)
    arcsec_to_mpc = 1.0 / geo.mpc_to_arcsec

    def sigma(R):  # M_sun / Mpc^2, 2 ∫_0^∞ ρ(√(R² + l²)) dl, l = R sinh(t)
        def integrand(t):
            r = R * np.cosh(t)
            x = r / r_s
            return rho_s / (x * (1 + x) ** 2) * R * np.cosh(t)

        return 2 * integrate.quad(integrand, 0, 40, epsabs=0, epsrel=1e-12, limit=400)[0]

    R = theta * arcsec_to_mpc
    kappa = sigma(R) / sig_cr
    # mean inside R: (2/R²) ∫_0^R Σ(R') R' dR', with R' = R e^{-s} to resolve the centre
    inner = integrate.quad(
        lambda s: sigma(R * np.exp(-s)) * (R * np.exp(-s)) ** 2,
        0,
        40,
        epsabs=0,
        epsrel=1e-11,
        limit=400,
    )[0]
    kbar = 2 * inner / R**2 / sig_cr
    return kappa, kbar - kappa


@pytest.fixture(scope="module")
def geo():
    return LensGeometry(Z_LENS)


def test_nfw_against_quadrature(geo):
    c200 = float(geo.concentration(M200))
    theta_s, _ = nfw_scales(M200, c200, geo)
    thetas = np.array(
        [
            1.0,
            3.0,
            10.0,
            30.0,
            100.0,
            300.0,
            theta_s * (1 - 1e-7),
            theta_s,
            theta_s * (1 + 2e-3),
            theta_s * 1.0101,
        ]
    )
    prof = get_profile("nfw")
    beta = geo.beta(Z_SRC)
    kappa, gamma = prof.kappa_gamma(
        thetas, np.zeros_like(thetas), beta, geo, {"x": 0.0, "y": 0.0, "m200": M200, "c200": c200}
    )
    for i, th in enumerate(thetas):
        k_ref, gt_ref = _reference_kappa_gamma_t(th, geo, c200)
        assert kappa[0, i] == pytest.approx(k_ref, rel=RTOL), th
        # on the +x axis γ = −γ_t (φ = 0)
        assert -gamma[0, i].real == pytest.approx(gt_ref, rel=RTOL), th
        assert abs(gamma[0, i].imag) < 1e-12


def test_shear_rotates_as_spin_two(geo):
    prof = get_profile("nfw")
    p = {"x": 3.0, "y": -2.0, "m200": M200, "c200": 4.0}
    ang = np.deg2rad(np.arange(0, 360, 30.0))
    x, y = 3.0 + 40 * np.cos(ang), -2.0 + 40 * np.sin(ang)
    _, g = prof.kappa_gamma(x, y, 1.0, geo, p)
    gt = -(g[0].real * np.cos(2 * ang) + g[0].imag * np.sin(2 * ang))
    gx = -g[0].real * np.sin(2 * ang) + g[0].imag * np.cos(2 * ang)
    assert np.allclose(gt, gt[0], rtol=1e-12)
    assert np.allclose(gx, 0, atol=1e-14)


def test_batch_axis_equals_loop(geo):
    prof = get_profile("nfw")
    rng = np.random.default_rng(7)
    x, y = rng.uniform(-100, 100, (2, 50))
    params = {
        "x": rng.normal(0, 5, 6),
        "y": rng.normal(0, 5, 6),
        "m200": rng.uniform(1e14, 1e15, 6),
        "c200": rng.uniform(2, 8, 6),
    }
    kb, gb = prof.kappa_gamma(x, y, 0.4, geo, params)
    assert kb.shape == gb.shape == (6, 50)
    for k in range(6):
        one = {n: v[k] for n, v in params.items()}
        k1, g1 = prof.kappa_gamma(x, y, 0.4, geo, one)
        assert np.array_equal(k1[0], kb[k]) and np.array_equal(g1[0], gb[k])


def test_compiled_and_numpy_paths_agree(geo):
    x = np.concatenate([np.geomspace(1e-7, 50, 2000), 1 + np.linspace(-0.02, 0.02, 401)])
    f_c, h_c = nfw_mod.nfw_f_h(x)
    with numpy_reference():
        f_n, h_n = nfw_mod.nfw_f_h(x)
    assert np.allclose(f_c, f_n, rtol=1e-12, atol=0)
    assert np.allclose(h_c, h_n, rtol=1e-11, atol=0)


def test_continuity_through_x_equal_one():
    # the series band edges and x = 1 itself: f is smooth, so second differences are tiny
    for edge in (1 - 1e-2, 1.0, 1 + 1e-2):
        x = edge + np.array([-2e-6, -1e-6, 0.0, 1e-6, 2e-6])
        f = nfw_mod.nfw_f(x)
        assert abs(f[1] - 2 * f[2] + f[3]) < 1e-10
        assert abs((f[3] - f[1]) / 2e-6 - (f[4] - f[0]) / 4e-6) < 1e-5
    assert nfw_mod.nfw_f(np.array([1.0]))[0] == pytest.approx(1 / 3, rel=1e-15)
    assert nfw_mod.nfw_h(np.array([1.0]))[0] == pytest.approx(1 + np.log(0.5), rel=1e-15)


def test_zero_mass_and_centre_are_finite(geo):
    prof = get_profile("nfw")
    k, g = prof.kappa_gamma(
        np.array([0.0, 1.0]),
        np.array([0.0, 0.0]),
        0.3,
        geo,
        {"x": [0.0, 0.0], "y": [0.0, 0.0], "m200": [0.0, 1e15], "c200": [4.0, 4.0]},
    )
    assert np.all(np.isfinite(k)) and np.all(np.isfinite(g))
    assert np.all(k[0] == 0) and np.all(g[0] == 0)
