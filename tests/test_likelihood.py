"""The likelihood: fused compiled kernel vs the numpy reference, tables, and the numba fallback."""

import os
import subprocess
import sys

import numpy as np
import pytest

from bayeswl import likelihood as lk
from bayeswl.config import load_field, load_model
from bayeswl.model import ModelSpace
from bayeswl.profiles import _nfw_kernel as kernel
from bayeswl.profiles.nfw import nfw_f, nfw_h
from bayeswl.simulate import simulate

from .conftest import REPO

EXACT_RTOL = 1e-10  # compiled exact forms vs numpy
TABLE_RTOL = 1e-9  # interpolation tables of f and 4h/X²
G_TOL = 1e-6  # allowed error of |g| from the tables


@pytest.fixture(scope="module")
def catalogue():
    f = load_field(REPO / "runs/fields/baseline.yaml")
    return simulate(f, 0)


def _pair(name, catalogue):
    space = ModelSpace(load_model(REPO / f"models/{name}.yaml"))
    fused = lk.build_likelihood(space, catalogue)
    ref = lk.ShearLikelihood(space, fused.x, fused.y, fused.e, fused.beta, fused.sigma)
    return space, fused, ref


@pytest.mark.parametrize("name", ["nfw_main_sub", "enfw_main_sub", "nfw_main_two_subs", "nfw_main"])
def test_fused_equals_reference(name, catalogue):
    space, fused, ref = _pair(name, catalogue)
    assert isinstance(fused, lk.FusedNFWLikelihood)
    theta = space.transform(np.random.default_rng(5).uniform(size=(300, space.ndim)))
    theta[0] = theta[1]
    theta[0, :2] = [float(catalogue["x"][0]), float(catalogue["y"][0])]  # centre on a galaxy
    b = ref.batch(theta)
    a = fused.batch(theta)
    exact = lk._fused(ref, exact=True).batch(theta)
    assert np.array_equal(np.isfinite(a), np.isfinite(b))  # statements give −inf alike
    ok = np.isfinite(b)
    assert ok.sum() > 250
    assert np.max(np.abs(exact[ok] / b[ok] - 1)) < EXACT_RTOL
    assert np.max(np.abs(a[ok] / b[ok] - 1)) < 1e-9
    assert fused(theta[3]) == a[3]


def test_tables_error_bound():
    t = kernel.tables()
    q = np.exp(np.random.default_rng(1).uniform(np.log(2.0**-40), np.log(2.0**24), 30000))
    vals = np.array([kernel.f_hb_table(v, t) for v in q])
    x = np.sqrt(q)
    assert np.max(np.abs(vals[:, 0] / nfw_f(x) - 1)) < TABLE_RTOL
    assert np.max(np.abs(vals[:, 1] / (4 * nfw_h(x) / q) - 1)) < TABLE_RTOL
    # outside the tabulated range the exact forms take over
    for v in (2.0**-45, 2.0**30):
        f, hb = kernel.f_hb_table(v, t)
        assert f == pytest.approx(nfw_f(np.sqrt(v)), rel=1e-12)


def test_reduced_shear_error_from_tables(catalogue):
    """|g| of the baseline halos from the fused kernel's tables vs the numpy profile path."""
    from bayeswl.lensing import reduced_shear, total_kappa_gamma

    space, fused, _ = _pair("nfw_main_sub", catalogue)
    theta = space.transform(np.random.default_rng(2).uniform(size=(50, space.ndim)))
    vals = space.values(theta)
    geo = space.geometry
    t = kernel.tables()
    for k in range(5):
        kap, gam = total_kappa_gamma(
            space.halos(theta[k : k + 1]), fused.x, fused.y, fused.beta, geo
        )
        g_ref = reduced_shear(kap[0], gam[0])
        # the same through the tabulated radial functions
        from bayeswl.profiles.nfw import nfw_scales

        k_tab = np.zeros_like(fused.x)
        g_tab = np.zeros_like(fused.x, dtype=complex)
        for h in ("main", "sub1"):
            ts, ks = nfw_scales(vals[f"{h}.m200"][k], vals[f"{h}.c200"][k], geo)
            dx, dy = fused.x - vals[f"{h}.x"][k], fused.y - vals[f"{h}.y"][k]
            r2 = dx * dx + dy * dy
            fh = np.array([kernel.f_hb_table(v, t) for v in r2 / ts**2])
            k_tab += 2 * ks * fh[:, 0] * fused.beta
            g_tab += -ks * (fh[:, 1] - 2 * fh[:, 0]) * fused.beta * (dx + 1j * dy) ** 2 / r2
        g_t = g_tab / (1 - k_tab)
        assert np.max(np.abs(np.abs(g_t) - np.abs(g_ref)) / np.maximum(np.abs(g_ref), 1e-3)) < G_TOL


def test_other_profiles_use_numpy_path(catalogue):
    space = ModelSpace(load_model(REPO / "models/sie_main_sub.yaml"))
    assert type(lk.build_likelihood(space, catalogue)) is lk.ShearLikelihood


def test_switch_off_fused(catalogue, monkeypatch):
    monkeypatch.setattr(lk, "USE_FUSED", False)
    space = ModelSpace(load_model(REPO / "models/nfw_main_sub.yaml"))
    assert type(lk.build_likelihood(space, catalogue)) is lk.ShearLikelihood


def test_falls_back_without_numba(tmp_path):
    code = (
        "import sys, warnings\n"
        "sys.modules['numba'] = None\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always')\n"
        "    import bayeswl.likelihood as lk\n"
        "from bayeswl.profiles import _nfw_kernel as k\n"
        "assert not k.HAVE_NUMBA and not lk.USE_FUSED\n"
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
    f = load_field(REPO / "runs/fields/baseline.yaml")
    space = ModelSpace(load_model(REPO / "models/nfw_main_sub.yaml"))
    here = lk.build_likelihood(space, simulate(f, 0))
    assert value == pytest.approx(here(space.transform(np.full((1, 8), 0.4))[0]), rel=1e-9)


def test_vectorised_prior_transform_equals_per_prior():
    for name in ("nfw_main_sub", "nfw_main_two_subs", "enfw_main_sub", "sie_main_sub"):
        space = ModelSpace(load_model(REPO / f"models/{name}.yaml"))
        u = np.random.default_rng(3).uniform(size=(20, space.ndim))
        v = space.transform(u)
        for b in space._blocks:
            if b.cols:
                cols = list(b.cols)
                assert np.array_equal(v[:, cols], b.prior.transform(u[:, cols]))


def test_compiled_kernel_is_reused_from_numba_cache(tmp_path):
    """A second process loads the fused kernel from numba's cache instead of recompiling it
    (the cache key must not depend on per-process ids, e.g. of a captured numba function)."""
    code = (
        "import numpy as np\n"
        "from bayeswl.config import load_field, load_model\n"
        "from bayeswl.likelihood import build_likelihood\n"
        "from bayeswl.model import ModelSpace\n"
        "from bayeswl.profiles import _nfw_kernel as k\n"
        "from bayeswl.simulate import simulate\n"
        f"cat = simulate(load_field('{REPO}/runs/fields/baseline.yaml'), 0)\n"
        f"space = ModelSpace(load_model('{REPO}/models/nfw_main_sub.yaml'))\n"
        "build_likelihood(space, cat).batch(space.transform(np.full((2, 8), 0.4)))\n"
        "s = k.nfw_family_loglike.stats\n"
        "print(sum(s.cache_hits.values()), sum(s.cache_misses.values()))\n"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    counts = []
    for _ in range(2):
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
        assert r.returncode == 0, r.stderr
        counts.append(tuple(int(c) for c in r.stdout.split()))
    assert counts[0] == (0, 1)  # compiled and written to the empty cache
    assert counts[1] == (1, 0)  # loaded
