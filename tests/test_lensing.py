"""The χ-type lensing transform: exact inverse, Jacobian mapping of ellipses, responsivity."""

import numpy as np
import pytest

from bayeswl.lensing import delens_shape, lens_shape, reduced_shear, tangential_cross


def _random_shapes(rng, n, emax=0.999):
    r = emax * np.sqrt(rng.uniform(size=n))
    return r * np.exp(2j * np.pi * rng.uniform(size=n))


def test_inverse_of_forward_is_identity():
    """|g| up to 2 and |e| < 1. Within 0.05 of the critical curve |g| = 1 the forward map
    squeezes every shape towards |e_I| = 1, so double rounding of e_I alone costs up to ~1e-5
    there (an ill-conditioning of the problem, not of the formula); that band is checked at 1e-9.
    """
    rng = np.random.default_rng(1)
    e = _random_shapes(rng, 50000)
    g_abs = 2.0 * np.sqrt(rng.uniform(size=e.size))
    g = g_abs * np.exp(2j * np.pi * rng.uniform(size=e.size))
    err = np.abs(delens_shape(lens_shape(e, g), g) - e)
    near = np.abs(g_abs - 1) < 0.05
    assert np.max(err[~near]) < 1e-12
    assert np.max(err[near & (np.abs(g_abs - 1) > 0.02)]) < 1e-9
    # the (γ, 1 − κ) form agrees with the g form
    kappa = rng.uniform(-0.5, 0.9, e.size)
    gamma = g * (1 - kappa)
    assert np.max(np.abs(lens_shape(e, gamma, 1 - kappa) - lens_shape(e, g))) < 1e-12


def _chi_of_quadrupole(q):
    return (q[..., 0, 0] - q[..., 1, 1] + 2j * q[..., 0, 1]) / (q[..., 0, 0] + q[..., 1, 1])


def test_equals_mapping_of_an_ellipse_through_the_jacobian():
    rng = np.random.default_rng(2)
    n = 500
    e_s = _random_shapes(rng, n, 0.95)
    kappa = rng.uniform(-0.3, 0.8, n)
    gamma = rng.uniform(0, 0.7, n) * np.exp(2j * np.pi * rng.uniform(size=n))
    # source quadrupole with χ = e_s and unit trace: Q = ½ [[1 + χ1, χ2], [χ2, 1 − χ1]]
    qs = 0.5 * np.array([[1 + e_s.real, e_s.imag], [e_s.imag, 1 - e_s.real]]).transpose(2, 0, 1)
    a = np.array(
        [[1 - kappa - gamma.real, -gamma.imag], [-gamma.imag, 1 - kappa + gamma.real]]
    ).transpose(2, 0, 1)
    ainv = np.linalg.inv(a)
    qi = ainv @ qs @ np.swapaxes(ainv, 1, 2)
    expected = _chi_of_quadrupole(qi)
    g = reduced_shear(kappa, gamma)
    assert np.max(np.abs(lens_shape(e_s, g) - expected)) < 1e-12


def test_weak_limit_responsivity():
    rng = np.random.default_rng(3)
    n = 1_000_000
    e = 0.3 * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
    e = e[np.abs(e) < 1]
    g = 0.02 + 0.01j
    # odd part in g removes the sample noise of ⟨e_s⟩ (even in g)
    mean_odd = 0.5 * (lens_shape(e, g).mean() - lens_shape(e, -g).mean())
    expected = 2 * g * (1 - np.mean(np.abs(e) ** 2) / 2)
    assert abs(mean_odd - expected) < 0.01 * abs(expected)


def test_critical_curve_is_finite():
    e = np.array([0.3 + 0.1j, -0.2j])
    out = delens_shape(e, np.array([0.4 + 0.0j, 0.1j]), np.array([0.0, 0.0]))
    assert np.all(np.isfinite(out))


def test_tangential_cross_conventions():
    # a purely tangential shear pattern γ = −γt e^{2iφ} has γ× = 0 and the given γt
    phi = np.linspace(0, 2 * np.pi, 13)
    gamma = -0.1 * np.exp(2j * phi)
    gt, gx = tangential_cross(gamma, np.cos(phi), np.sin(phi))
    assert np.allclose(gt, 0.1) and np.allclose(gx, 0, atol=1e-15)


@pytest.mark.parametrize("g", [0.5 + 0.5j, 1.5 - 0.3j])
def test_strong_shear_round_trip(g):
    e = np.array([0.0, 0.5, -0.4 + 0.3j])
    assert np.allclose(delens_shape(lens_shape(e, g), g), e, atol=1e-13)
