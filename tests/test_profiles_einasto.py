"""The Einasto profile and the generic radial table it rests on, against independent quadrature
(scipy.integrate.quad of the 3-D density along the line of sight and over the disc) and the
closed-form masses (the incomplete and complete gamma functions)."""

import numpy as np
import pytest
from scipy import integrate, special

from bayeswl._numba import numpy_reference, use_compiled
from bayeswl.config import field_from_dict, model_from_dict
from bayeswl.cosmology import LensGeometry, make_cosmology
from bayeswl.likelihood import CompiledLikelihood, build_likelihood
from bayeswl.model import ModelSpace
from bayeswl.profiles import get_profile
from bayeswl.profiles.einasto import einasto_kernel_aux, einasto_scales, einasto_table
from bayeswl.profiles.radial_table import RadialTable, spline_value
from bayeswl.simulate import simulate


def _rho(r, alpha):
    return np.exp(-(2.0 / alpha) * (r**alpha - 1.0))


def _sigma_quad(x, alpha):
    return 2.0 * integrate.quad(lambda z: _rho(np.hypot(x, z), alpha), 0, np.inf, limit=500,
                                epsabs=0, epsrel=1e-12)[0]  # fmt: skip


@pytest.mark.parametrize("alpha", [0.12, 0.18, 0.5, 0.95])
def test_einasto_table_is_the_line_of_sight_integral(alpha):
    """s(X) = 2∫ρ dz and s̄(X) = (2/X²)∫ s X dX of the table equal direct quadrature; the
    projected mass out to the table's edge is the total mass 4π (e^{2/α}/α)(α/2)^{3/α} Γ(3/α)."""
    tab = einasto_table(alpha)
    xs = np.array([1e-3, 0.1, 0.7, 1.0, 4.0, 30.0])
    s, mean = tab(xs)
    ref = np.array([_sigma_quad(x, alpha) for x in xs])
    assert np.allclose(s, ref, rtol=1e-10, atol=0)
    for x, m in zip(xs[1:5], mean[1:5], strict=True):
        enclosed = integrate.quad(lambda u: _sigma_quad(u, alpha) * u, 0, x, epsrel=1e-11)[0]
        assert m == pytest.approx(2.0 * enclosed / x**2, rel=1e-8)
    # the cylinder out to the table's edge R: the sphere (incomplete gamma) plus the shells
    # beyond R, each r² ρ(r) dr contributing its fraction 1 − √(1 − R²/r²) inside the cylinder
    a3 = 3 / alpha
    big_r = tab.x_max
    scale = 4 * np.pi * (np.exp(2 / alpha) / alpha) * (alpha / 2) ** a3 * special.gamma(a3)
    cylinder = scale * special.gammainc(a3, (2 / alpha) * big_r**alpha) + integrate.quad(
        lambda r: 4 * np.pi * r * r * _rho(r, alpha) * (1 - np.sqrt(1 - (big_r / r) ** 2)),
        big_r, np.inf, epsrel=1e-10)[0]  # fmt: skip
    assert 2 * np.pi * tab.enclosed_max == pytest.approx(cylinder, rel=1e-9)
    assert cylinder == pytest.approx(scale, rel=2e-5)  # the total mass, but for α's far tail


def test_einasto_normalisation_puts_m200_inside_r200():
    """ρ₋₂ from the profile's scales integrates (4π r² ρ) to M200c within r200c = c r₋₂."""
    geo = LensGeometry(0.3, make_cosmology(None))
    m200, c200, alpha = 8e14, 4.0, 0.18
    theta_s, kappa_s = einasto_scales(m200, c200, alpha, geo)
    r_s = float(theta_s) / geo.mpc_to_arcsec
    rho_s = float(kappa_s) * geo.sigma_crit_inf / r_s
    mass = integrate.quad(lambda r: 4 * np.pi * r * r * rho_s * _rho(r / r_s, alpha), 0,
                          c200 * r_s, epsrel=1e-12)[0]  # fmt: skip
    assert mass == pytest.approx(m200, rel=1e-10)
    assert c200 * r_s == pytest.approx(float(geo.r200(m200)), rel=1e-12)


def test_radial_table_of_a_closed_form_profile():
    """Profiles with closed-form lensing through the generic table: a Gaussian disc,
    s = e^{−X²/2}, s̄ = 2(1 − e^{−X²/2})/X² (to 1e-8 out to where ln s is −450); a cusp
    s = X^{-1} (s̄ = 2/X), integrated from below the first node."""
    tab = RadialTable(lambda x: np.exp(-0.5 * x * x), x_max=30.0)
    x = np.geomspace(1e-4, 30.0, 200)
    s, mean = tab(x)
    assert np.allclose(s, np.exp(-0.5 * x * x), rtol=1e-8, atol=0)
    assert np.allclose(mean, -2.0 * np.expm1(-0.5 * x * x) / x**2, rtol=1e-8)
    s, mean = RadialTable(lambda x: 1.0 / x, x_max=10.0)(x[x < 10.0])
    assert np.allclose(mean, 2.0 / x[x < 10.0], rtol=1e-9)
    with pytest.raises(ValueError, match="too steep"):
        RadialTable(lambda x: x**-2.5)


def test_an_einasto_cluster_is_simulated_and_fitted_through_the_registry():
    """Nothing outside profiles/ knows the profile: a field and a model name it, the simulated
    shapes follow its shear, and ln L at the truth beats no lens and a halo 20″ off."""
    prof = get_profile("einasto")
    assert prof.params == ("x", "y", "m200", "c200", "alpha")
    halo = {"profile": "einasto", "x": 0.0, "y": 0.0, "m200": 6e14, "c200": 4.0, "alpha": 0.18}
    field = {"name": "ein", "seed": 3, "z_lens": 0.3, "halos": {"main": halo},
             "galaxies": {"density": 60, "field_size": 200}}  # fmt: skip
    table = simulate(field_from_dict(field, source="f"), 0)
    fitted = {"profile": "einasto", "x": "uniform(-40, 40)", "y": "fixed(0)",
              "m200": "uniform(1e14, 2e15)", "c200": 4.0, "alpha": 0.18}  # fmt: skip
    model = {"name": "ein", "z_lens": 0.3, "halos": {"main": fitted}}
    space = ModelSpace(model_from_dict(model, source="m"))
    lk = build_likelihood(space, table)
    truth, off = lk.batch(np.array([[0.0, 6e14], [20.0, 6e14]]))
    assert truth - lk.no_lens_logl() > 20 and truth - off > 5


def test_the_compiled_kernels_mass_integral_is_scipys_incomplete_gamma():
    """The kernel's spline of ln I(ln c) against scipy's incomplete gamma over c200's bounds,
    for the shapes of cluster halos and the ends of α's range."""
    rng = np.random.default_rng(4)
    c = np.exp(rng.uniform(np.log(1e-3), np.log(1e3), 400))
    for alpha in (0.05, 0.18, 0.95):
        aux = einasto_kernel_aux(alpha)
        got = np.exp([spline_value(aux, 2, v) for v in np.log(c)])
        a3 = 3 / alpha
        ref = ((np.exp(2 / alpha) / alpha) * (alpha / 2) ** a3 * special.gamma(a3)
               * special.gammainc(a3, (2 / alpha) * c**alpha))  # fmt: skip
        assert np.allclose(got, ref, rtol=1e-10, atol=0)


@pytest.mark.skipif(not use_compiled(), reason="numba missing")
def test_a_model_that_fixes_alpha_runs_the_compiled_likelihood_a_free_alpha_numpy():
    """ln L of an Einasto model through its compiled kernel equals the numpy likelihood's; a
    model with α free has no table for the kernel and runs the numpy likelihood."""
    halo = {"profile": "einasto", "x": 0.0, "y": 0.0, "m200": 6e14, "c200": 4.0, "alpha": 0.18}
    field = {"name": "ein", "seed": 5, "z_lens": 0.3, "halos": {"main": halo},
             "galaxies": {"density": 60, "field_size": 200}}  # fmt: skip
    table = simulate(field_from_dict(field, source="f"), 0)

    def space(alpha):
        fitted = {"profile": "einasto", "x": "uniform(-40, 40)", "y": "uniform(-40, 40)",
                  "m200": "uniform(1e14, 2e15)", "c200": "uniform(1, 10)",
                  "alpha": alpha}  # fmt: skip
        model = {"name": "ein", "z_lens": 0.3, "halos": {"main": fitted}}
        return ModelSpace(model_from_dict(model, source="m"))

    fixed = space(0.18)
    lk = build_likelihood(fixed, table)
    assert isinstance(lk, CompiledLikelihood)
    with numpy_reference():
        ref = build_likelihood(fixed, table)
    assert not isinstance(ref, CompiledLikelihood)
    pts = fixed.transform(np.random.default_rng(6).uniform(size=(40, fixed.ndim)))
    assert np.allclose(lk.batch(pts), ref.batch(pts), rtol=1e-9, atol=1e-7)
    assert not isinstance(build_likelihood(space("uniform(0.15, 0.2)"), table), CompiledLikelihood)
