"""Every registered profile through one contract: its compiled kernel against its numpy
``kappa_gamma``, and κ, γ against finite differences of its potential where it has one.

A new profile passes this file by setting ``example`` and implementing the methods; nothing here
names a profile.
"""

import numpy as np
import pytest

from bayeswl._numba import use_compiled
from bayeswl.cosmology import LensGeometry, make_cosmology
from bayeswl.errors import BayeswlInputError
from bayeswl.profiles import available_profiles, get_profile

GEO = LensGeometry(0.6, make_cosmology(None))
KERNEL_RTOL = 1e-8  # tables of the NFW radial functions (1e-9) and summation order
FD_TOL = 1e-4  # 4th-order central differences with h = 1e-2 arcsec


def _grid():
    rng = np.random.default_rng(11)
    x = rng.uniform(-100, 100, 600)
    y = rng.uniform(-100, 100, 600)
    return np.concatenate([x, [3.0, 3.0 + 1e-6]]), np.concatenate([y, [-2.0, -2.0]])


def _points(prof, k=7):
    """k parameter sets around the profile's example (masses ×0.3–3, centres moved; what its
    kernel needs fixed at the example's value)."""
    rng = np.random.default_rng(len(prof.name))
    out = {}
    for p, v in prof.example.items():
        if p in prof.kernel_fixed:
            out[p] = np.full(k, v)
        elif p in ("x", "y"):
            out[p] = v + rng.normal(0, 5, k)
        elif p == prof.mass_param:
            out[p] = v * np.exp(rng.uniform(np.log(0.3), np.log(3), k))
        elif p == "angle":
            out[p] = rng.uniform(-180, 180, k)
        else:
            out[p] = v * rng.uniform(0.5, 1.5, k)
    return out


def _kernel(prof, params, x, y, kap, g1, g2):
    pp = np.column_stack([np.broadcast_to(params[p], kap.shape[:1]) for p in prof.params])
    consts = prof.kernel_constants(GEO)
    aux = prof.kernel_aux({p: prof.example[p] for p in prof.kernel_fixed})
    type(prof).kernel(np.ascontiguousarray(pp), consts, x, y, aux, kap, g1, g2)


@pytest.mark.parametrize("name", available_profiles())
def test_profile_declares_the_interface(name):
    prof = get_profile(name)
    assert set(prof.example) == set(prof.params) == set(prof.units) == set(prof.bounds)
    assert prof.mass_param in prof.params
    assert isinstance(prof.family, str) and prof.family
    prof.check(prof.example)


@pytest.mark.parametrize("name", available_profiles())
def test_compiled_kernel_equals_numpy(name):
    prof = get_profile(name)
    if type(prof).kernel is None or not use_compiled():
        pytest.skip(f"{name} has no compiled kernel")
    x, y = _grid()
    params = _points(prof)
    kap_ref, gam_ref = prof.kappa_gamma(x, y, 1.0, GEO, params)
    k = len(params["x"])
    kap, g1, g2 = np.full((k, x.size), 0.25), np.zeros((k, x.size)), np.zeros((k, x.size))
    _kernel(prof, params, x, y, kap, g1, g2)
    scale = np.abs(kap_ref) + np.abs(gam_ref)
    assert np.max(np.abs(kap - 0.25 - kap_ref) / scale) < KERNEL_RTOL  # it adds, not sets
    assert np.max(np.abs(g1 + 1j * g2 - gam_ref) / scale) < KERNEL_RTOL
    # a massless halo adds nothing
    params[prof.mass_param] = np.zeros(k)
    kap[:] = 0.0
    _kernel(prof, params, x, y, kap, g1, g2)
    assert not kap.any()


@pytest.mark.parametrize("name", available_profiles())
def test_kappa_gamma_from_potential(name):
    prof = get_profile(name)
    if not hasattr(prof, "potential"):
        pytest.skip(f"{name} has no potential")
    x, y = _grid()
    far = np.hypot(x - 3.0, y + 2.0) > 8.0  # away from the centres of the sets
    x, y = x[far][:200], y[far][:200]
    params = {p: np.array([v]) for p, v in prof.example.items()}
    h = 1e-2

    def psi(dx, dy):
        return prof.potential(x + dx, y + dy, 1.0, GEO, params)[0]

    def d2(ax):
        e = np.array([h, 0.0]) if ax == 0 else np.array([0.0, h])
        return (
            -psi(*(2 * e)) + 16 * psi(*e) - 30 * psi(0, 0) + 16 * psi(*(-e)) - psi(*(-2 * e))
        ) / (12 * h * h)

    pxx, pyy = d2(0), d2(1)
    pxy = (psi(h, h) - psi(h, -h) - psi(-h, h) + psi(-h, -h)) / (4 * h * h)
    kap, gam = prof.kappa_gamma(x, y, 1.0, GEO, params)
    scale = np.abs(kap[0]) + np.abs(gam[0])
    assert np.max(np.abs(0.5 * (pxx + pyy) - kap[0]) / scale) < FD_TOL
    assert np.max(np.abs(0.5 * (pxx - pyy) + 1j * pxy - gam[0]) / scale) < FD_TOL


@pytest.mark.parametrize("name", available_profiles())
def test_declared_periods_are_periods_of_the_lens(name):
    """A parameter the profile declares periodic (:attr:`HaloProfile.periods`) gives the same κ
    and γ one period on, and not half a period on (so the period is the smallest one)."""
    prof = get_profile(name)
    if not prof.periods:
        pytest.skip(f"{name} declares no periodic parameter")
    x, y = _grid()
    params = _points(prof)
    kap, gam = prof.kappa_gamma(x, y, 1.0, GEO, params)
    scale = np.abs(kap) + np.abs(gam)
    for p, period in prof.periods.items():
        for shift, same in ((period, True), (-2 * period, True), (period / 2, False)):
            moved = {**params, p: params[p] + shift}
            kap2, gam2 = prof.kappa_gamma(x, y, 1.0, GEO, moved)
            gap = np.max(np.abs(gam2 - gam) / scale)
            assert (gap < 1e-10) == same, (p, shift, gap)
            assert np.max(np.abs(kap2 - kap) / scale) < 1e-10 or not same


def test_a_concentration_rule_is_the_profiles_own(monkeypatch):
    """A profile's concentration–mass rule lives in the profile class alone: a profile with a
    rule of its own (c = 3 + M/10¹⁵ M☉, any h) gives that concentration to a model's derived
    parameter and to a field's truth, through config and model code that name no rule; a
    profile without a concentration parameter cannot take one."""
    from bayeswl.config import field_from_dict, model_from_dict
    from bayeswl.model import ModelSpace
    from bayeswl.profiles import base, nfw

    class RuleNFW(nfw.NFW):
        name = "rule_nfw"
        concentration_rules = {"linear": lambda m, h: 3.0 + np.asarray(m) / 1e15}

    monkeypatch.setitem(base._REGISTRY, "rule_nfw", RuleNFW)
    halo = {"profile": "rule_nfw", "x": "fixed(0)", "y": "fixed(0)",
            "m200": "uniform(1e14, 9e14)", "c200": "linear"}  # fmt: skip
    space = ModelSpace(model_from_dict({"name": "m", "z_lens": 0.3, "halos": {"h": halo}},
                                       source="m"))  # fmt: skip
    assert space.names == ["h.m200"]
    v = space.values(np.array([[2e14], [6e14]]))
    assert np.allclose(v["h.c200"], [3.2, 3.6], rtol=1e-15)
    assert space.config.to_dict()["halos"]["h"]["c200"] == "linear"
    field = {"name": "f", "seed": 1, "z_lens": 0.3,
             "halos": {"h": {"profile": "rule_nfw", "x": 0, "y": 0, "m200": 5e14,
                             "concentration": "linear"}},
             "galaxies": {"density": 1, "field_size": 60}}  # fmt: skip
    assert field_from_dict(field, source="f").truth()["h"]["c200"] == pytest.approx(3.5)
    with pytest.raises(BayeswlInputError, match="c200"):
        model_from_dict({"name": "m", "z_lens": 0.3,
                         "halos": {"h": {"profile": "sis", "x": 0, "y": 0, "m200": 1e14,
                                         "c200": "maccio08"}}}, source="m")  # fmt: skip


@pytest.mark.parametrize("name", available_profiles())
def test_members_follow_the_projected_mass(name):
    """Members drawn by ``sample_projected`` (a profile's own rule, or the polar-grid default)
    sit where an independent Cartesian integration of the profile's κ puts its mass: the
    fractions within r_max/8, r_max/4 and r_max/2 and the quadrupole ⟨cos 2φ⟩, ⟨sin 2φ⟩
    (the orientation of an elliptical halo) within 4 standard errors of 40,000 draws."""
    prof = get_profile(name)
    params = dict(prof.example)
    r_max = 60.0
    dx, dy = prof.sample_projected(np.random.default_rng(5), 40_000, params, GEO, r_max)
    r, phi = np.hypot(dx, dy), np.arctan2(dy, dx)
    assert np.all(r <= r_max * (1 + 1e-12))
    # pixels of 0.1″ (no pixel centre on the cusp at r = 0), weights κ × area inside r_max
    side = (np.arange(1200) + 0.5) * 0.1 - 60.0
    gx, gy = np.meshgrid(side, side)
    inside = np.hypot(gx, gy) < r_max
    gx, gy = gx[inside], gy[inside]
    kappa, _ = prof.kappa_gamma(gx + params["x"], gy + params["y"], 1.0, GEO, params)
    w = kappa[0] / kappa[0].sum()
    gr, gphi = np.hypot(gx, gy), np.arctan2(gy, gx)
    for frac in (1 / 8, 1 / 4, 1 / 2):
        p = np.sum(w[gr < frac * r_max])
        se = np.sqrt(p * (1 - p) / r.size)
        assert np.mean(r < frac * r_max) == pytest.approx(p, abs=4 * se + 2e-3), frac
    for f in (np.cos, np.sin):
        expect = np.sum(w * f(2 * gphi))
        assert np.mean(f(2 * phi)) == pytest.approx(expect, abs=4 * np.sqrt(0.5 / r.size))


def test_members_of_an_sis_are_uniform_in_radius():
    """κ ∝ 1/r: the projected mass within r grows as r, so radii drawn by the polar-grid
    default are uniform on [0, r_max] (KS)."""
    from scipy import stats

    prof = get_profile("sis")
    dx, dy = prof.sample_projected(np.random.default_rng(2), 20_000, prof.example, GEO, 50.0)
    assert stats.kstest(np.hypot(dx, dy) / 50.0, "uniform").pvalue > 1e-3
