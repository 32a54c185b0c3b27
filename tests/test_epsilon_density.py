"""ε-type shapes end to end (issue 25, item 2): the Möbius lensing map, the exact density of
observed ε with and without image-plane noise, the simulator in ε, survey weights."""

import math
import warnings

import numpy as np
import pytest

from bayeswl import epsilon_density as ed
from bayeswl import likelihood as lk
from bayeswl import likelihood_inputs
from bayeswl._numba import numpy_reference
from bayeswl.config import field_from_dict, load_field, model_from_dict, read_yaml
from bayeswl.errors import BayeswlInputError
from bayeswl.lensing import (
    chi_to_epsilon,
    delens_epsilon,
    epsilon_to_chi,
    lens_epsilon,
    lens_shape,
)
from bayeswl.model import ModelSpace
from bayeswl.shipped import shipped
from bayeswl.simulate import simulate

from .conftest import assert_screening

SI = 0.26


def _random_shapes(rng, n, scale=0.5):
    e = scale * (rng.uniform(-1, 1, n) + 1j * rng.uniform(-1, 1, n))
    return e[np.abs(e) < 0.95]


@pytest.mark.parametrize("gabs", [0.3, 1.7])
def test_moebius_map_is_the_chi_map(gabs):
    """lens_epsilon / delens_epsilon (Möbius, written in ε) against the χ map of lensing.py
    through ε ↔ χ, on both sides of the critical curve, and against the compiled-form map."""
    rng = np.random.default_rng(1)
    x = _random_shapes(rng, 400)
    g = gabs * np.exp(1j * rng.uniform(0, 2 * np.pi, x.size))
    via_chi = chi_to_epsilon(lens_shape(epsilon_to_chi(x), g))
    assert np.max(np.abs(lens_epsilon(x, g) - via_chi)) < 1e-13
    assert np.max(np.abs(delens_epsilon(lens_epsilon(x, g), g) - x)) < 1e-12
    a = rng.uniform(0.3, 1.5, x.size)  # γ and 1 − κ multiplied through
    y1, y2 = ed.lens_map(x.real, x.imag, (g * a).real, (g * a).imag, a)
    assert np.max(np.abs(y1 + 1j * y2 - lens_epsilon(x, g))) < 1e-13
    s1, s2 = ed.delens_map(y1, y2, (g * a).real, (g * a).imag, a)
    assert np.max(np.abs(s1 + 1j * s2 - x)) < 1e-12


def test_mean_lensed_epsilon_is_the_reduced_shear():
    """Seitz & Schneider (1997): for isotropic sources and |g| < 1, ⟨ε⟩ = g exactly."""
    rng = np.random.default_rng(2)
    e = SI * (rng.standard_normal(400_000) + 1j * rng.standard_normal(400_000))
    e = e[np.abs(e) < 1]
    g = 0.21 - 0.13j
    mean = np.mean(lens_epsilon(e, g))
    err = np.std(lens_epsilon(e, g).real) / math.sqrt(e.size)
    assert abs(mean - g) < 4 * err


@pytest.mark.parametrize("gabs", [0.2, 0.7, 1.4, 3.0])
def test_noise_free_density_against_finite_difference_jacobian(gabs):
    rng = np.random.default_rng(3)
    eps = _random_shapes(rng, 50, 0.6)
    g = gabs * np.exp(1j * rng.uniform(0, 2 * np.pi, eps.size))
    a = rng.uniform(0.5, 1.5, eps.size)
    h = 1e-6
    dx = (delens_epsilon(eps + h, g) - delens_epsilon(eps - h, g)) / (2 * h)
    dy = (delens_epsilon(eps + 1j * h, g) - delens_epsilon(eps - 1j * h, g)) / (2 * h)
    jac = np.abs(dx.real * dy.imag - dx.imag * dy.real)
    src = delens_epsilon(eps, g)
    want = (np.log(jac) - np.abs(src) ** 2 / (2 * SI**2) - math.log(2 * math.pi * SI**2)
            - math.log(-math.expm1(-0.5 / SI**2)))  # fmt: skip
    got = ed.log_density(eps, g * a, a, SI, 0.0)
    assert np.max(np.abs(got - want)) < 1e-7


@pytest.mark.parametrize("gabs", [0.35, 1.6])
def test_noise_free_density_is_normalised(gabs):
    """∫ p(ε_obs) d²ε_obs over the unit disk = 1 (the map is a bijection of the disk on both
    sides of the critical curve), by Gauss–Legendre in polar coordinates."""
    r, wr = np.polynomial.legendre.leggauss(400)
    phi, wp = np.polynomial.legendre.leggauss(400)
    r, wr = 0.5 * (r + 1), 0.5 * wr
    phi, wp = math.pi * (phi + 1), math.pi * wp
    rr, pp = np.meshgrid(r, phi, indexing="ij")
    eps = rr * np.exp(1j * pp)
    p = np.exp(ed.log_density(eps, gabs * np.exp(0.4j), 1.0, SI, 0.0))
    total = float(np.sum(p * rr * np.outer(wr, wp)))
    assert abs(total - 1.0) < 2e-4


def _brute_force(eps, g, sigma_n, n=1201, width=7.0):
    """∫ p_I(y) N₂(ε_obs − y; σ_n) d²y on a fine grid (p_I the noise-free image density)."""
    t = np.linspace(-width * sigma_n, width * sigma_n, n)
    y = (eps.real + t)[:, None] + 1j * (eps.imag + t)[None, :]
    p_img = np.where(np.abs(y) < 1, np.exp(ed.log_density(np.where(np.abs(y) < 1, y, 0), g,
                                                          1.0, SI, 0.0)), 0.0)  # fmt: skip
    kern = np.exp(-(np.abs(eps - y) ** 2) / (2 * sigma_n**2)) / (2 * math.pi * sigma_n**2)
    return math.log(float(np.sum(p_img * kern)) * (t[1] - t[0]) ** 2)


@pytest.mark.parametrize(("gabs", "sigma_n", "tol"),
                         [(0.05, 0.1, 2e-3), (0.3, 0.05, 2e-3), (0.45, 0.1, 4e-3),
                          (0.75, 0.1, 6e-3), (2.0, 0.05, 6e-3)])  # fmt: skip
def test_noise_convolved_density_against_brute_force(gabs, sigma_n, tol):
    rng = np.random.default_rng(4)
    for _ in range(6):
        g = gabs * np.exp(1j * rng.uniform(0, 2 * np.pi))
        src = SI * (rng.standard_normal() + 1j * rng.standard_normal())
        obs = lens_epsilon(src, g) + sigma_n * (rng.standard_normal() + 1j * rng.standard_normal())
        if abs(src) > 0.9 or abs(obs) > 0.97:
            continue
        got = float(ed.log_density(obs, g, 1.0, SI, sigma_n))
        assert abs(got - _brute_force(obs, g, sigma_n)) < tol


def _epsilon_field(**contaminants):
    f = load_field(shipped("runs/fields/baseline.yaml"))
    d = dict(f.raw)
    d["galaxies"] = {**d.get("galaxies", {}), "ellipticity": "epsilon", "sigma_int": SI}
    d["contaminants"] = contaminants
    return field_from_dict(d, source="eps-field")


def _epsilon_model():
    m = model_from_dict(
        {**read_yaml(shipped("models/nfw_main_sub.yaml")),
         "likelihood": {"sigma_int": SI}}, source="eps-model")  # fmt: skip
    return ModelSpace(m)


def test_simulated_epsilon_catalogue_is_lensed_in_epsilon():
    table = simulate(_epsilon_field(pixel_noise=0.0), 0)
    assert table.meta["ellipticity"] == "epsilon"
    e_int = chi_to_epsilon(np.asarray(table["e1_int"]) + 1j * np.asarray(table["e2_int"]))
    e_obs = chi_to_epsilon(np.asarray(table["e1"]) + 1j * np.asarray(table["e2"]))
    g = np.asarray(table["g1"]) + 1j * np.asarray(table["g2"])
    assert np.max(np.abs(lens_epsilon(e_int, g) - e_obs)) < 1e-12
    # the intrinsic ε are N(0, σ_int) per component (truncation at |ε| = 1 is negligible)
    comps = np.concatenate([e_int.real, e_int.imag])
    assert abs(np.std(comps) / SI - 1) < 4 / math.sqrt(2 * comps.size)


def test_compiled_epsilon_kernel_equals_the_numpy_path():
    table = simulate(_epsilon_field(pixel_noise=0.08, noise_form="gaussian"), 1)
    space = _epsilon_model()
    rng = np.random.default_rng(5)
    theta = space.transform(rng.uniform(size=(24, space.ndim)))
    fast = lk.build_likelihood(space, table)
    assert isinstance(fast, lk.CompiledLikelihood) and fast.epsilon
    with numpy_reference():
        slow = lk.build_likelihood(space, table)
    a, b = fast.batch(theta), slow.batch(theta)
    ok = np.isfinite(b)
    assert ok.sum() > 10 and np.array_equal(np.isfinite(a), ok)
    assert np.max(np.abs(a[ok] - b[ok]) / np.abs(b[ok])) < 1e-8


def test_screened_epsilon_points_keep_the_full_order_rule_where_it_matters():
    """ε shapes with noise: prior draws far below no lens take order 8 next to critical curves
    (≤ 1 in ln p a lowered galaxy, the bound measured against orders 32/64 in
    epsilon_density.py); every other point equals the full-order likelihood to the bit."""
    table = simulate(_epsilon_field(pixel_noise=0.08, noise_form="gaussian"), 1)
    space = _epsilon_model()
    theta = space.transform(np.random.default_rng(8).uniform(size=(48, space.ndim)))
    truth = table.meta["truth"]
    theta = np.vstack([theta, [truth[n.split(".")[0]][n.split(".")[1]] for n in space.names]])
    fast = lk.build_likelihood(space, table)
    with numpy_reference():
        slow = lk.build_likelihood(space, table)
    kap, gam = fast.lensing(theta)
    with np.errstate(all="ignore"):
        codes = ed.method(gam.real, gam.imag, 1 - kap, fast._sn[None, :])
    lowered = np.sum(codes > ed.SCREEN_CODE, axis=1)
    for like in (fast, slow):
        assert_screening(like, theta, lowered, 1.0)


def test_weights_give_the_noise_part_of_a_total_sigma():
    total = np.array([0.26, 0.26 * (1 + 1e-12), 0.3, 0.5])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sn = likelihood_inputs.noise_from_total(total, SI, source="cat")
    assert np.allclose(sn, np.sqrt(np.maximum(total**2 - SI**2, 0)), rtol=1e-12, atol=1e-7)
    with pytest.warns(UserWarning, match="below likelihood.sigma_int = 0.26"):
        assert likelihood_inputs.noise_from_total(np.array([0.2, 0.3]), SI, source="cat")[0] == 0.0


def test_survey_round_trip_of_an_epsilon_catalogue():
    from bayeswl.config import SurveySpec
    from bayeswl.realdata.survey_format import survey_round_trip

    table = simulate(_epsilon_field(pixel_noise=0.05, noise_form="gaussian"), 2)
    spec = SurveySpec(m=-0.02, response=0.9, response_scatter=0.05, c_scatter=1e-3)
    back = survey_round_trip(table, spec, sigma_int=SI, seed=7, realisation=2)
    assert back.meta["ellipticity"] == "epsilon" and back.meta["truth"] == table.meta["truth"]
    assert len(back) == len(table)
    e0 = np.asarray(table["e1"]) + 1j * np.asarray(table["e2"])
    e1 = np.asarray(back["e1"]) + 1j * np.asarray(back["e2"])
    assert np.max(np.abs(e1 - e0)) < 1e-12
    assert np.max(np.abs(back["x"] - table["x"])) < 1e-6
    assert np.allclose(back["sigma_total"], math.hypot(0.05, SI), rtol=1e-12)
    like = lk.build_likelihood(_epsilon_model(), back)
    assert like.epsilon and np.allclose(like.sigma_noise, 0.05, rtol=1e-9)


def test_epsilon_configuration_errors():
    with pytest.raises(BayeswlInputError, match="contaminants.unmeasurable"):
        _epsilon_field(pixel_noise=0.05, noise_form="gaussian", unmeasurable="keep")
    table = simulate(_epsilon_field(), 0)
    m = model_from_dict(
        {**read_yaml(shipped("models/nfw_main_sub.yaml")),
         "likelihood": {"form": "option7"}}, source="m7")  # fmt: skip
    with pytest.raises(BayeswlInputError, match="epsilon-type catalogue"):
        lk.build_likelihood(ModelSpace(m), table)
