"""The likelihood: both forms against independent per-galaxy computations, the exact form's
Jacobian and normalisation, the critical curve, compiled vs numpy paths, the numba fallback."""

import os
import subprocess
import sys

import numpy as np
import pytest
from astropy.table import Table

from bayeswl import likelihood as lk
from bayeswl import shape_kernels
from bayeswl._numba import numpy_reference, use_compiled
from bayeswl.config import load_field, load_model, model_from_dict
from bayeswl.errors import BayeswlInputError
from bayeswl.lensing import (
    delens_log_jacobian,
    delens_shape,
    lens_shape,
    total_kappa_gamma,
    transform_components,
)
from bayeswl.model import ModelSpace
from bayeswl.profiles import _nfw_radial as radial
from bayeswl.profiles.nfw import nfw_f, nfw_h
from bayeswl.simulate import simulate

from .conftest import REPO

TABLE_RTOL = 1e-9  # interpolation tables of f and 4h/X²
OPTION7_RTOL = 1e-9  # compiled (tables) vs numpy ln L
EXACT_ATOL = 1e-4  # exact form, added to OPTION7_RTOL: tables' κ error / det A near critical
EXACT_ATOL_FAR = 1e-6  # ... where no galaxy is within |det A| < 0.01 of a critical curve (+1e-10)
FD_JAC_TOL = 1e-6  # analytic ln|det ∂χ_s/∂χ| vs central differences (h = 1e-6)
MODELS = [p.stem for p in sorted((REPO / "models").glob("*.yaml"))]


@pytest.fixture(scope="module")
def catalogue():
    return simulate(load_field(REPO / "runs/fields/baseline.yaml"), 0)


def _space(name, form=None):
    model = load_model(REPO / f"models/{name}.yaml")
    if form is not None:
        model = model.model_copy(
            update={"likelihood": model.likelihood.model_copy(update={"form": form})}
        )
    return ModelSpace(model)


def fd_log_jacobian(e, g, h=1e-6):
    """ln|det ∂χ_s/∂χ| of the χ inverse (g-form) by central differences, per galaxy."""
    cols = []
    for d in (h, 1j * h):
        diff = (delens_shape(e + d, g) - delens_shape(e - d, g)) / (2 * h)
        cols.append(diff)
    return np.log(np.abs(cols[0].real * cols[1].imag - cols[0].imag * cols[1].real))


def _shapes(n, rng, rmax=0.95):
    r = rmax * np.sqrt(rng.uniform(size=n))
    return r * np.exp(2j * np.pi * rng.uniform(size=n))


@pytest.mark.parametrize("gabs", [0.3, 0.9, 1.1, 2.5])
def test_jacobian_against_finite_differences(gabs):
    rng = np.random.default_rng(int(gabs * 10))
    e = _shapes(400, rng, 0.9)
    g = gabs * np.exp(1j * rng.uniform(0, 2 * np.pi, e.size))
    root = np.sqrt(1 - np.abs(e) ** 2)
    den = transform_components(e.real, e.imag, g.real, g.imag, 1.0, -1.0)[2]
    analytic = delens_log_jacobian(e.real, e.imag, root, g.real, g.imag, 1.0, den)
    analytic += 2 * np.log1p(root)
    assert np.max(np.abs(analytic - fd_log_jacobian(e, g))) < FD_JAC_TOL
    # γ and 1 − κ separately (multiplied through) give the same as the g-form
    om = 0.37
    gam = om * g
    den = transform_components(e.real, e.imag, gam.real, gam.imag, om, -1.0)[2]
    again = delens_log_jacobian(e.real, e.imag, root, gam.real, gam.imag, om, den)
    again += 2 * np.log1p(root)
    assert np.max(np.abs(again - analytic)) < 1e-9


@pytest.mark.parametrize("g", [0.0, 0.25 + 0.1j, -0.6j, 0.8, 1.3 - 0.2j, 3.0 + 1.0j])
@pytest.mark.parametrize("sigma", [0.3, 0.15])
def test_exact_density_is_normalised_over_observed_shapes(g, sigma):
    """∫ p(χ_obs | g) d²χ_obs = 1 over the unit disk, on either side of the critical curve: the
    density with its truncation constant and Jacobian is a proper probability of the data."""
    nu, nphi = 600, 720
    u, wu = np.polynomial.legendre.leggauss(nu)
    t = (u + 1) * np.pi / 4  # r = sin t, so s = cos t and the 1/s of the Jacobian cancels
    wt = wu * np.pi / 4
    phi = (np.arange(nphi) + 0.5) * 2 * np.pi / nphi
    r = np.sin(t)[:, None]
    e = (r * np.exp(1j * phi[None, :])).ravel()
    w = np.broadcast_to(wt * np.sin(t) * np.cos(t) * (2 * np.pi / nphi), (nphi, nu)).T.ravel()
    es = delens_shape(e, g)
    root = np.cos(t)[:, None].repeat(nphi, axis=1).ravel()
    s2 = sigma**2
    log_ps = -(np.abs(es) ** 2) / (2 * s2) - np.log(2 * np.pi * s2) - np.log(-np.expm1(-0.5 / s2))
    den = transform_components(e.real, e.imag, np.real(g), np.imag(g), 1.0, -1.0)[2]
    lj = delens_log_jacobian(e.real, e.imag, root, np.real(g), np.imag(g), 1.0, den)
    lj += 2 * np.log1p(root)
    assert np.sum(w * np.exp(log_ps + lj)) == pytest.approx(1.0, abs=2e-3)


def _independent_loglike(like, theta, form):
    """ln L by the CONVENTIONS formulas per galaxy: de-lens with complex g, χ² per component,
    and for the exact form a finite-difference Jacobian and the truncated-Gaussian norm."""
    kap, gam = total_kappa_gamma(
        like.space.halos(theta[None, :]), like.x, like.y, like.beta, like.space.geometry
    )
    g = gam[0] / (1 - kap[0])
    es = delens_shape(like.e, g)
    s2 = np.broadcast_to(np.asarray(like.sigma, float) ** 2, like.e.shape)
    out = np.sum(-(np.abs(es) ** 2) / (2 * s2) - np.log(2 * np.pi * s2))
    if form == "exact":
        out += np.sum(-np.log(-np.expm1(-0.5 / s2)) + fd_log_jacobian(like.e, g))
    return out


@pytest.mark.parametrize("form", ["option7", "exact"])
def test_both_forms_equal_an_independent_computation(form, catalogue):
    space = _space("nfw_main_sub", form)
    like = lk.build_likelihood(space, catalogue)
    assert like.form == form
    rng = np.random.default_rng(4)
    checked = 0
    for theta in space.transform(rng.uniform(0.3, 0.7, size=(8, space.ndim))):
        kap, gam = total_kappa_gamma(
            space.halos(theta[None, :]), like.x, like.y, like.beta, space.geometry
        )
        if np.min(np.abs((1 - kap) ** 2 - np.abs(gam) ** 2)) < 1e-3:
            continue  # the finite differences lose accuracy next to a critical curve
        assert like(theta) == pytest.approx(_independent_loglike(like, theta, form), abs=1e-5)
        checked += 1
    assert checked >= 4


@pytest.mark.parametrize("form", ["option7", "exact"])
@pytest.mark.parametrize("name", MODELS)
def test_compiled_equals_numpy(name, form, catalogue):
    space = _space(name, form)
    fast = lk.build_likelihood(space, catalogue)
    assert isinstance(fast, lk.CompiledLikelihood)  # every shipped profile has a kernel
    ref = lk.ShearLikelihood(space, fast.x, fast.y, fast.e, fast.beta, fast.sigma)
    assert ref.form == fast.form == form
    theta = space.transform(np.random.default_rng(5).uniform(size=(200, space.ndim)))
    theta[0] = theta[1]
    theta[0, :2] = [float(catalogue["x"][0]), float(catalogue["y"][0])]  # centre on a galaxy
    a, b = fast.batch(theta), ref.batch(theta)
    assert np.array_equal(np.isfinite(a), np.isfinite(b))  # statements give −inf alike
    assert not np.isnan(a).any() and not np.isposinf(a).any()
    ok = np.isfinite(b)
    assert ok.sum() > 100
    if form == "option7":
        assert np.max(np.abs(a[ok] / b[ok] - 1)) < OPTION7_RTOL
    else:
        assert np.all(np.abs(a[ok] - b[ok]) < EXACT_ATOL + OPTION7_RTOL * np.abs(b[ok]))
        kap, gam = total_kappa_gamma(space.halos(theta), fast.x, fast.y, fast.beta, space.geometry)
        far = ok & (np.min(np.abs((1 - kap) ** 2 - np.abs(gam) ** 2), axis=1) > 0.01)
        assert far.sum() > 20
        assert np.all(np.abs(a[far] - b[far]) < EXACT_ATOL_FAR + 1e-10 * np.abs(b[far]))
    assert fast(theta[3]) == a[3]


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "numpy"])
def test_chunks_change_no_value(catalogue, monkeypatch, compiled):
    """ln L of a point does not depend on the chunk it is evaluated in: 70 points in chunks of
    3 (a small galaxy-point budget) equal those points one at a time, to the bit."""
    space = _space("nfw_main_sub", "exact")

    def build():  # a likelihood fixes its chunk size when it is built
        like = lk.build_likelihood(space, catalogue)
        if compiled:
            return like
        return lk.ShearLikelihood(space, like.x, like.y, like.e, like.beta, like.sigma)

    like = build()
    theta = space.transform(np.random.default_rng(8).uniform(size=(70, space.ndim)))
    whole = like.batch(theta)  # one chunk of CHUNK = 64 and one of 6
    monkeypatch.setattr(lk, "CHUNK_ELEMENTS", 3 * like.x.size)
    assert lk.chunk_size(like.x.size) == 3 and lk.chunk_size(10 * lk.CHUNK_ELEMENTS) == 1
    assert np.array_equal(build().batch(theta), whole)
    assert np.array_equal(np.array([like(t) for t in theta]), whole)


def _sis_model(form):
    return ModelSpace(
        model_from_dict(
            {
                "name": "sis",
                "halos": {
                    "h": {
                        "profile": "sis",
                        "x": "uniform(-5, 5)",
                        "y": "fixed(0)",
                        "m200": "fixed(8e14)",
                    }
                },  # fmt: skip
                "likelihood": {"form": form},
            }
        )
    )


def test_exact_form_at_and_near_the_critical_curve():
    """A galaxy on the critical curve has probability 0 (ln L = −∞); next to it, on either side,
    ln L is finite and falls towards the curve (no spike, no NaN), in both paths."""
    space = _sis_model("exact")
    theta_e = float(space.geometry.einstein_radius_inf(8e14) * space.geometry.beta(1.0))
    # SIS: κ = |γ| = θE/(2θ), det A = 1 − θE/θ, so the critical curve is θ = θE
    tab = Table({"x": [theta_e, 40.0], "y": [0.0, 10.0], "e1": [0.2, -0.1], "e2": [0.1, 0.3]})
    like = lk.build_likelihood(space, tab)
    steps = np.concatenate([-np.logspace(-1, -12, 12), np.logspace(-12, -1, 12)])
    for cls in (lk.ShearLikelihood, type(like)):
        vals = cls(space, like.x, like.y, like.e, like.beta, like.sigma).batch(steps[:, None])
        assert np.isfinite(vals).all()
        assert np.all(np.diff(vals[:12]) < 0) and np.all(np.diff(vals[12:]) > 0)
    # exactly on it (|g| = 1, det A = 0): −∞ from the formula and from the compiled reduction
    e = np.array([0.2 + 0.1j, -0.3j])
    root = np.sqrt(1 - np.abs(e) ** 2)
    den = transform_components(e.real, e.imag, 1.0, 0.0, 1.0, -1.0)[2]
    assert np.all(delens_log_jacobian(e.real, e.imag, root, 1.0, 0.0, 1.0, den) == -np.inf)
    if use_compiled():
        out = np.empty(1)
        ones, zeros = np.ones((1, 2)), np.zeros((1, 2))
        shape_kernels.shape_loglike_exact(
            zeros, ones, zeros, e.real.copy(), e.imag.copy(), root, np.ones(2), np.ones(2), 0.0,
            out,
        )  # fmt: skip
        assert out[0] == -np.inf


@pytest.mark.skipif(not use_compiled(), reason="compiled path only")
def test_exact_reduction_blocks_that_underflow_fall_back_to_logarithms():
    """Galaxies at |g| = 1 − 1e-15, just outside the critical curve, each have a Jacobian
    factor ~1e-44, so a block of them underflows the running product; the kernel must then
    take logarithms galaxy by galaxy and agree with the numpy per-galaxy sum of ln L."""
    rng = np.random.default_rng(3)
    n = 3 * shape_kernels.BLOCK + 5
    e = 0.3 * rng.uniform(-1, 1, n) + 0.3j * rng.uniform(-1, 1, n)
    e1, e2 = e.real.copy(), e.imag.copy()
    root = np.sqrt(1 - np.abs(e) ** 2)
    g1 = np.full((2, n), 1.0 - 1e-15)
    g1[1] = rng.uniform(-0.1, 0.1, n)  # an ordinary point beside it: the fast path
    g2 = np.zeros((2, n))
    kappa = np.zeros((2, n))
    inv_s2 = np.full(n, 1 / 0.3**2)
    out = np.empty(2)
    shape_kernels.shape_loglike_exact(kappa, g1, g2, e1, e2, root, np.ones(n), inv_s2, 0.0, out)
    n1, n2, den = transform_components(e1, e2, g1, g2, 1.0, -1.0)
    expected = -0.5 * np.sum(inv_s2 * (n1**2 + n2**2) / den**2, axis=1) + np.sum(
        delens_log_jacobian(e1, e2, root, g1, g2, 1.0, den), axis=1
    )
    assert np.all(np.isfinite(expected)) and expected[0] < expected[1] - 1000
    np.testing.assert_allclose(out, expected, rtol=1e-12)


def test_exact_form_refuses_shapes_outside_the_unit_disk():
    space = _sis_model("exact")
    tab = Table({"x": [10.0, 20.0], "y": [0.0, 5.0], "e1": [0.2, 0.9], "e2": [0.1, 0.5]})
    with pytest.raises(BayeswlInputError, match=r"cat\.h5: e1, e2: 1 shapes with \|e\| >= 1"):
        lk.build_likelihood(space, tab, source="cat.h5")
    lk.build_likelihood(_sis_model("option7"), tab)  # option 7 takes them, as Lenstool does


def test_unknown_form_is_one_line_error():
    with pytest.raises(BayeswlInputError, match="likelihood.form.*'lenstool'"):
        model_from_dict(
            {
                "halos": {
                    "h": {
                        "profile": "sis",
                        "x": "fixed(0)",
                        "y": "fixed(0)",
                        "m200": "uniform(1e14, 1e15)",
                    }
                },  # fmt: skip
                "likelihood": {"form": "lenstool"},
            },
            source="m.yaml",
        )


def test_tables_error_bound():
    t = radial.tables()
    q = np.exp(np.random.default_rng(1).uniform(np.log(2.0**-40), np.log(2.0**24), 30000))
    vals = np.array([radial.f_hb_table(v, t) for v in q])
    x = np.sqrt(q)
    assert np.max(np.abs(vals[:, 0] / nfw_f(x) - 1)) < TABLE_RTOL
    assert np.max(np.abs(vals[:, 1] / (4 * nfw_h(x) / q) - 1)) < TABLE_RTOL
    # outside the tabulated range the exact forms take over
    for v in (2.0**-45, 2.0**30):
        f, hb = radial.f_hb_table(v, t)
        assert f == pytest.approx(nfw_f(np.sqrt(v)), rel=1e-12)


def test_switch_off_compiled(catalogue):
    space = _space("nfw_main_sub")
    with numpy_reference():
        assert type(lk.build_likelihood(space, catalogue)) is lk.ShearLikelihood
    assert type(lk.build_likelihood(space, catalogue)) is lk.CompiledLikelihood


def test_simulated_shapes_round_trip_through_the_likelihood_transform(catalogue):
    """The likelihood de-lenses with the simulator's own (true) shear back to e_int."""
    e_obs = np.asarray(catalogue["e1"]) + 1j * np.asarray(catalogue["e2"])
    g = np.asarray(catalogue["g1"]) + 1j * np.asarray(catalogue["g2"])
    e_int = np.asarray(catalogue["e1_int"]) + 1j * np.asarray(catalogue["e2_int"])
    lensed = lens_shape(e_int, g)
    assert np.max(np.abs(delens_shape(lensed, g) - e_int)) < 1e-9
    assert np.median(np.abs(e_obs - lensed)) < 0.05  # only bias and pixel noise in between


def test_falls_back_without_numba(tmp_path):
    code = (
        "import sys, warnings\n"
        "sys.modules['numba'] = None\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always')\n"
        "    import bayeswl.likelihood as lk\n"
        "from bayeswl import _numba\n"
        "assert not _numba.HAVE_NUMBA and not _numba.use_compiled()\n"
        "assert any('numba unavailable' in str(x.message) for x in w)\n"
        "import numpy as np\n"
        "from bayeswl.config import load_field, load_model\n"
        "from bayeswl.model import ModelSpace\n"
        "from bayeswl.simulate import simulate\n"
        f"cat = simulate(load_field('{REPO}/runs/fields/baseline.yaml'), 0)\n"
        f"space = ModelSpace(load_model('{REPO}/models/nfw_main_sub.yaml'))\n"
        "like = lk.build_likelihood(space, cat)\n"
        "assert type(like) is lk.ShearLikelihood\n"
        "print(repr(like(space.transform(np.full((1, 8), 0.4))[0])))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    value = float(r.stdout.strip())
    space = _space("nfw_main_sub")
    here = lk.build_likelihood(space, simulate(load_field(REPO / "runs/fields/baseline.yaml"), 0))
    assert value == pytest.approx(here(space.transform(np.full((1, 8), 0.4))[0]), abs=1e-6)


def test_vectorised_prior_transform_equals_per_prior():
    for name in MODELS:
        space = _space(name)
        u = np.random.default_rng(3).uniform(size=(20, space.ndim))
        v = space.transform(u)
        for b in space._blocks:
            if b.cols:
                cols = list(b.cols)
                assert np.array_equal(v[:, cols], b.prior.transform(u[:, cols]))


def test_compiled_kernels_are_reused_from_numba_cache(tmp_path):
    """A second process loads the kernels from numba's cache instead of recompiling them (the
    cache key must not depend on per-process ids, e.g. of a captured numba function)."""
    code = (
        "import numpy as np\n"
        "from bayeswl.config import load_field, load_model\n"
        "from bayeswl import likelihood as lk, shape_kernels\n"
        "from bayeswl.model import ModelSpace\n"
        "from bayeswl.profiles import nfw\n"
        "from bayeswl.simulate import simulate\n"
        f"cat = simulate(load_field('{REPO}/runs/fields/baseline.yaml'), 0)\n"
        f"space = ModelSpace(load_model('{REPO}/models/nfw_main_sub.yaml'))\n"
        "lk.build_likelihood(space, cat).batch(space.transform(np.full((2, 8), 0.4)))\n"
        "s = [shape_kernels.shape_loglike_exact.stats, nfw.nfw_kernel.stats]\n"
        "print(sum(sum(x.cache_hits.values()) for x in s),"
        " sum(sum(x.cache_misses.values()) for x in s))\n"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    counts = []
    for _ in range(2):
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
        assert r.returncode == 0, r.stderr
        counts.append(tuple(int(c) for c in r.stdout.split()))
    assert counts[0] == (0, 2)  # compiled and written to the empty cache
    assert counts[1] == (2, 0)  # loaded


def test_free_columns_are_what_values_returns_and_none_for_fixed_or_derived():
    """The compiled path reads a halo's parameters straight from the point's columns only where
    :meth:`ModelSpace.values` would return those columns unchanged."""
    space = ModelSpace(
        model_from_dict(
            {
                "name": "mix",
                "halos": {
                    "main": {
                        "profile": "nfw",
                        "x": "uniform(-5, 5)",
                        "y": "fixed(1)",
                        "m200": "uniform(1e14, 1e15)",
                        "c200": "maccio08",
                    },
                    "sub1": {
                        "profile": "nfw",
                        "position": "circle(0, 49, 25)",
                        "m200": "uniform(1e13, 1e14)",
                        "c200": "uniform(1, 10)",
                    },
                },  # fmt: skip
            }
        )
    )
    theta = space.transform(np.random.default_rng(5).random((7, space.ndim)))
    vals = space.values(theta)
    sub = ["sub1.x", "sub1.y", "sub1.m200", "sub1.c200"]
    cols = space.free_columns(sub)
    assert np.array_equal(theta[:, cols], np.column_stack([vals[k] for k in sub]))
    assert space.free_columns(["main.x", "main.m200"]) is not None
    assert space.free_columns(["main.x", "main.y"]) is None  # fixed
    assert space.free_columns(["main.m200", "main.c200"]) is None  # derived from the mass
