"""Image-plane measurement noise in the exact likelihood (bayeswl.noise): the convolved density
against brute-force integration over the source plane, its normalisation over observed shapes
(|χ_obs| ≥ 1 included), its noise-free limit, the compiled kernel against the numpy path, and
the simulator's Gaussian noise and kept unmeasurable galaxies."""

import math

import numpy as np
import pytest
import yaml

from bayeswl import likelihood as lk
from bayeswl import noise
from bayeswl.config import field_from_dict, load_model
from bayeswl.errors import BayeswlInputError
from bayeswl.lensing import delens_log_jacobian, lens_shape, total_kappa_gamma, transform_components
from bayeswl.model import ModelSpace
from bayeswl.simulate import simulate

from .conftest import REPO, assert_screening

SIGMA_INT = 0.3
#: |Δ ln p| per galaxy against brute force: |g| ≤ 0.45, 0.6–0.75, and next to a critical
#: curve (0.8 ≲ |g| ≲ 1.5), as the module's docstring states
WEAK_TOL = 3e-3
STRONG_TOL = 0.03
CRITICAL_TOL = 0.3


def brute_force_log_density(e_obs, g, sigma_n, sigma_int=SIGMA_INT, n=800):
    """ln ∫_{|χ_s|<1} p_s(χ_s) N₂(χ_obs − L(χ_s); σ_n) d²χ_s on a polar grid of the whole source
    disk (Gauss–Legendre in r, periodic in φ): independent of the module's proposal and rules."""
    u, w = np.polynomial.legendre.leggauss(n)
    r, wr = (u + 1) / 2, w / 2
    phi = (np.arange(2 * n) + 0.5) * np.pi / n
    es = r[:, None] * np.exp(1j * phi[None, :])
    weight = wr[:, None] * r[:, None] * (np.pi / n)
    trunc = -math.expm1(-0.5 / sigma_int**2)
    ps = np.exp(-(np.abs(es) ** 2) / (2 * sigma_int**2)) / (2 * np.pi * sigma_int**2 * trunc)
    resid = np.abs(e_obs - lens_shape(es, g)) ** 2
    pn = np.exp(-resid / (2 * sigma_n**2)) / (2 * np.pi * sigma_n**2)
    return math.log(np.sum(weight * ps * pn))


def _draws(gabs, sigma_n, count, seed):
    """(e_obs, g) pairs: a source from p_s lensed by |g| = gabs in a random direction, plus
    Gaussian noise (the simulator's), |e_obs| ≥ 1 allowed."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        g = gabs * np.exp(1j * rng.uniform(0, 2 * np.pi))
        es = SIGMA_INT * complex(*rng.standard_normal(2))
        if abs(es) >= 1:
            continue
        out.append((lens_shape(es, g) + sigma_n * complex(*rng.standard_normal(2)), g))
    return out


def test_delens_matrix_determinant_is_the_exact_forms_jacobian():
    rng = np.random.default_rng(1)
    e = 0.9 * np.sqrt(rng.uniform(size=200)) * np.exp(2j * np.pi * rng.uniform(size=200))
    for gabs in (0.2, 0.7, 1.4):
        g = gabs * np.exp(1j * rng.uniform(0, 2 * np.pi, e.size))
        om = 0.6
        gam = om * g
        s1, s2, m11, m12, m21, m22 = noise.delens_matrix(e.real, e.imag, gam.real, gam.imag, om)
        root = np.sqrt(1 - np.abs(e) ** 2)
        den = transform_components(e.real, e.imag, gam.real, gam.imag, om, -1.0)[2]
        lj = delens_log_jacobian(e.real, e.imag, root, gam.real, gam.imag, om, den)
        assert np.allclose(np.log(np.abs(m11 * m22 - m12 * m21)), lj + 2 * np.log1p(root),
                           atol=1e-9)  # fmt: skip
        # and the de-lensed shape lenses back to the observed one
        back = lens_shape(s1 + 1j * s2, gam, om)
        assert np.allclose(back, e, atol=1e-12)


@pytest.mark.parametrize("sigma_n", [0.035, 0.07])
@pytest.mark.parametrize(
    ("gabs", "tol"), [(0.0, WEAK_TOL), (0.03, WEAK_TOL), (0.1, WEAK_TOL), (0.25, WEAK_TOL),
                      (0.45, WEAK_TOL), (0.6, STRONG_TOL), (0.75, STRONG_TOL),
                      (0.9, CRITICAL_TOL), (1.05, CRITICAL_TOL), (1.5, CRITICAL_TOL)],
)  # fmt: skip
def test_convolved_density_equals_brute_force_integration(gabs, tol, sigma_n):
    """Every method the module chooses (closed form, order-4 and order-8 quadrature, the edge
    rule, the near-critical rule) against the brute-force integral: |Δ ln p| ≤ 3e-3 for
    |g| ≤ 0.45 (nearly all galaxies), ≤ 0.03 at 0.6–0.75, ≤ 0.3 next to a critical curve."""
    draws = _draws(gabs, sigma_n, 6, seed=int(1000 * gabs + 1e4 * sigma_n))
    for e_obs, g in draws:
        om = 0.8  # γ and 1 − κ separately: only g = γ/(1 − κ) may matter
        got = float(noise.log_density(e_obs, om * g, om, SIGMA_INT, sigma_n))
        assert got == pytest.approx(brute_force_log_density(e_obs, g, sigma_n), abs=tol)


def test_shapes_pushed_out_of_the_unit_disk_keep_their_probability():
    """|χ_obs| ≥ 1 (noise on a shape near the edge): finite, and equal to the brute force."""
    for e_obs, g in [(1.03 + 0.0j, 0.1 + 0.05j), (0.2 - 1.02j, 0.02j), (-0.75 - 0.72j, 0.3)]:
        got = float(noise.log_density(e_obs, g, 1.0, SIGMA_INT, 0.05))
        assert np.isfinite(got)
        assert got == pytest.approx(brute_force_log_density(e_obs, g, 0.05), abs=5e-3)


def test_density_is_continuous_in_g_next_to_a_critical_curve():
    """A change of g of 1e-9 changes ln p by < 1e-5 for shapes next to a critical curve (a
    proposal that follows the de-lensed shape once jumped by 257 there)."""
    rng = np.random.default_rng(9)
    for gabs in (0.85, 0.99, 1.0002, 1.01, 1.2):
        for e_obs, g in _draws(gabs, 0.05, 4, seed=int(1e4 * gabs)):
            a = noise.log_density(e_obs, g, 1.0, SIGMA_INT, 0.05)
            b = noise.log_density(e_obs, g * (1 + 1e-9 * rng.uniform()), 1.0, SIGMA_INT, 0.05)
            assert np.isfinite(a) and abs(float(a - b)) < 1e-5


@pytest.mark.parametrize("g", [0.0, 0.2 + 0.1j, -0.5j, 1.3 + 0.4j])
def test_convolved_density_is_normalised_over_all_observed_shapes(g):
    """∫ p(χ_obs) d²χ_obs = 1 over the plane (the noise reaches beyond |χ_obs| = 1): a proper
    probability of the data, on either side of a critical curve."""
    sigma_n = 0.05
    nr, nphi = 500, 720
    u, wu = np.polynomial.legendre.leggauss(nr)
    rmax = 1 + 8 * sigma_n
    r, wr = (u + 1) * rmax / 2, wu * rmax / 2
    phi = (np.arange(nphi) + 0.5) * 2 * np.pi / nphi
    e = (r[:, None] * np.exp(1j * phi[None, :])).ravel()
    w = (wr[:, None] * r[:, None] * np.full((1, nphi), 2 * np.pi / nphi)).ravel()
    dens = np.exp(noise.log_density(e, g, 1.0, SIGMA_INT, sigma_n))
    tol = 3e-3 if abs(g) < 0.5 else 0.1  # near-critical quadrature is documented as rough
    assert np.sum(w * dens) == pytest.approx(1.0, abs=tol)


def test_noise_free_limit_is_the_exact_form():
    """σ_n = 0 gives |det M| p_s(χ_s*), the noise-free exact density; a tiny σ_n is close."""
    rng = np.random.default_rng(2)
    e = 0.8 * np.sqrt(rng.uniform(size=300)) * np.exp(2j * np.pi * rng.uniform(size=300))
    g = 0.3 * np.exp(2j * np.pi * rng.uniform(size=300))
    root = np.sqrt(1 - np.abs(e) ** 2)
    n1, n2, den = transform_components(e.real, e.imag, g.real, g.imag, 1.0, -1.0)
    s2 = (n1**2 + n2**2) / den**2
    ref = (
        -s2 / (2 * SIGMA_INT**2) - np.log(2 * np.pi * SIGMA_INT**2)
        - np.log(-np.expm1(-0.5 / SIGMA_INT**2))
        + delens_log_jacobian(e.real, e.imag, root, g.real, g.imag, 1.0, den) + 2 * np.log1p(root)
    )  # fmt: skip
    assert np.allclose(noise.log_density(e, g, 1.0, SIGMA_INT, 0.0), ref, atol=1e-10)
    assert np.allclose(noise.log_density(e, g, 1.0, SIGMA_INT, 1e-4), ref, atol=1e-5)


def _noisy_field(pixel_noise=0.05, **contaminants):
    raw = yaml.safe_load((REPO / "runs/fields/baseline.yaml").read_text())
    raw["contaminants"].update(pixel_noise=pixel_noise, noise_form="gaussian", **contaminants)
    raw["galaxies"]["redshift"] = {"kind": "smail", "z_med": 1.0}
    return field_from_dict(raw, source="noisy.yaml")


@pytest.fixture(scope="module")
def noisy_catalogue():
    return simulate(_noisy_field(unmeasurable="keep"), 0)


def test_simulator_writes_gaussian_noise_and_keeps_unmeasurable_galaxies(noisy_catalogue):
    cat = noisy_catalogue
    assert np.all(cat["sigma_e"] == 0.05)
    assert cat.meta["n_unmeasurable"] == 0 and len(cat) == 889
    # the noise is the observed minus the lensed intrinsic shape: N(0, 0.05) per component
    g = cat["g1"] + 1j * cat["g2"]
    resid = (cat["e1"] + 1j * cat["e2"]) - lens_shape(cat["e1_int"] + 1j * cat["e2_int"], g)
    assert np.std(resid.real) == pytest.approx(0.05, rel=0.1)
    assert np.std(resid.imag) == pytest.approx(0.05, rel=0.1)
    dropped = simulate(_noisy_field(), 0)  # the default drops |e| >= 1, as a catalogue would
    assert len(dropped) + dropped.meta["n_unmeasurable"] == 889
    assert np.all(np.hypot(dropped["e1"], dropped["e2"]) < 1)
    again = simulate(_noisy_field(unmeasurable="keep"), 0)
    assert np.array_equal(np.asarray(again["e1"]), np.asarray(cat["e1"]))


def test_keeping_unmeasurable_galaxies_needs_gaussian_noise():
    raw = yaml.safe_load((REPO / "runs/fields/baseline.yaml").read_text())
    raw["contaminants"].update(pixel_noise=0.05, unmeasurable="keep")
    with pytest.raises(BayeswlInputError, match="noise_form: gaussian"):
        field_from_dict(raw, source="f.yaml")


def test_catalogue_noise_enters_the_exact_form_as_a_convolution(noisy_catalogue):
    space = ModelSpace(load_model(REPO / "models/nfw_main_sub.yaml"))
    like = lk.build_likelihood(space, noisy_catalogue)
    assert like.noisy and like.sigma == 0.3 and np.all(like.sigma_noise == 0.05)
    assert np.any(np.abs(like.e) >= 1)  # kept: the convolved density is finite there
    opt7 = lk.build_likelihood(
        ModelSpace(space.config.model_copy(update={"likelihood": space.config.likelihood.model_copy(
            update={"form": "option7"})})), noisy_catalogue,
    )  # fmt: skip
    assert not opt7.noisy and np.allclose(opt7.sigma, np.hypot(0.3, 0.05))


def test_shapes_outside_the_disk_without_noise_are_refused(noisy_catalogue):
    t = noisy_catalogue.copy()
    t["sigma_e"] = 0.0
    space = ModelSpace(load_model(REPO / "models/nfw_main_sub.yaml"))
    with pytest.raises(BayeswlInputError, match="no measurement noise"):
        lk.build_likelihood(space, t)


def test_noisy_compiled_equals_numpy(noisy_catalogue):
    """The compiled kernel (blocks, closed form, quadrature) against the numpy reference at
    prior draws (many strongly lensed galaxies) and near the truth, with per-galaxy β."""
    space = ModelSpace(load_model(REPO / "models/nfw_main_sub.yaml"))
    spec = space.config.likelihood.model_copy(update={"z_source": "per_galaxy"})
    space = ModelSpace(space.config.model_copy(update={"likelihood": spec}))
    fast = lk.build_likelihood(space, noisy_catalogue)
    if not isinstance(fast, lk.CompiledLikelihood):
        pytest.skip("numba unavailable")
    ref = lk.ShearLikelihood(space, fast.x, fast.y, fast.e, fast.beta, fast.sigma, None,
                             fast.sigma_noise)  # fmt: skip
    theta = space.transform(np.random.default_rng(5).uniform(size=(40, space.ndim)))
    a, b = fast.batch(theta), ref.batch(theta)
    assert np.array_equal(np.isfinite(a), np.isfinite(b)) and np.isfinite(b).sum() > 20
    ok = np.isfinite(b)
    # tables' κ differ from numpy's by ~1e-10, amplified next to critical curves
    assert np.max(np.abs(a[ok] - b[ok])) < 1e-4
    kap, gam = total_kappa_gamma(space.halos(theta), fast.x, fast.y, fast.beta, space.geometry)
    far = ok & (np.max(np.abs(gam / (1 - kap)), axis=1) < 0.8)
    assert far.sum() >= 3
    assert np.max(np.abs(a[far] - b[far])) < 1e-6


# The edge rule's compiled φ nodes come from angle addition (one ulp from numpy's cos/sin of
# the node angle); within 5% of |g| = 1 |det M| of the image shape is so steep (a pole on the
# unit circle) that the ulp moves ln p by up to ~1e-10. The rule never takes |g| ≥ 0.8.
@pytest.mark.parametrize("code, tol_critical", [(3, 1e-8), (4, 1e-12), (5, 1e-12)])
def test_compiled_quadrature_rules_equal_numpy_per_galaxy(code, tol_critical):
    """The compiled edge and near-critical rules (a linear-space sum about a reference node,
    falling back to logarithms out of range) against the numpy rules (a log-sum-exp over every
    node), one galaxy at a time over strong lensing (0.5 ≤ |g| ≤ 2, a lensed or counter-image
    κ), observed shapes inside and outside the unit disk and σ_n 0.02–0.2: to 1e-12 but within
    5% of |g| = 1 (``tol_critical`` there)."""
    from bayeswl import shape_kernels as sk

    rng = np.random.default_rng(3)
    si2 = SIGMA_INT**2
    log_trunc = noise.log_truncation(SIGMA_INT)
    trig = np.empty((2, noise.EDGE_ORDER_PHI))
    n = 300
    g = rng.uniform(0.5, 2.0, n) * np.exp(1j * rng.uniform(0, 2 * np.pi, n))
    a = rng.uniform(0.05, 1.0, n)
    e_obs = rng.uniform(0.0, 1.3, n) * np.exp(1j * rng.uniform(0, 2 * np.pi, n))
    sn2 = rng.uniform(0.02, 0.2, n) ** 2
    finite = 0
    for i in range(n):
        args = (e_obs[i].real, e_obs[i].imag, g[i].real * a[i], g[i].imag * a[i], a[i], si2,
                sn2[i], log_trunc, code)  # fmt: skip
        ref = float(noise.quadrature_log_density(*(np.array([v]) for v in args[:5]), *args[5:])[0])
        got = sk._quadrature_log_density(*args, trig)
        assert np.isfinite(got) == np.isfinite(ref)
        if np.isfinite(ref):
            finite += 1
            near = abs(abs(g[i]) - 1.0) < 0.05
            assert got == pytest.approx(ref, abs=tol_critical if near else 1e-12)
    assert finite > n // 2


def test_screened_points_lie_far_below_and_keep_the_full_order_rule_elsewhere(noisy_catalogue):
    """Prior draws whose ln L, with the lower-order rule next to critical curves, is more than
    SCREEN_MARGIN below no lens keep that value, within CRITICAL_TOL a lowered galaxy of the
    full-order value; every other point, the truth included, equals the full-order likelihood
    to the bit (compiled and numpy)."""
    space = ModelSpace(load_model(REPO / "models/nfw_main_sub.yaml"))
    theta = space.transform(np.random.default_rng(11).uniform(size=(48, space.ndim)))
    truth = noisy_catalogue.meta["truth"]
    theta = np.vstack([theta, [truth[n.split(".")[0]][n.split(".")[1]] for n in space.names]])
    like = lk.build_likelihood(space, noisy_catalogue)
    ref = lk.ShearLikelihood(space, like.x, like.y, like.e, like.beta, like.sigma, None,
                             like.sigma_noise)  # fmt: skip
    kap, gam = like.lensing(theta)
    codes = noise.rule_codes(like.e[None, :], gam, 1 - kap, like._sn[None, :])
    lowered = np.sum(codes > noise.SCREEN_CODE, axis=1)
    for lik in (like, ref):
        assert_screening(lik, theta, lowered, CRITICAL_TOL)
