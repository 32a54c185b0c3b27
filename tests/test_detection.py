"""Detection significance (ln Z of the no-lens model) and the shear-profile sanity checks."""

import numpy as np
import pytest

from bayeswl.config import field_from_dict, model_from_dict
from bayeswl.fit import fit_catalogue
from bayeswl.lensing import epsilon_to_chi
from bayeswl.likelihood import build_likelihood
from bayeswl.model import ModelSpace
from bayeswl.shear_profile import sanity_warnings, shear_profile
from bayeswl.simulate import simulate

FIELD = {
    "name": "sis_field",
    "seed": 11,
    "z_lens": 0.3,
    "halos": {"h": {"profile": "sis", "x": 3.0, "y": -2.0, "m200": 1e15}},
    "galaxies": {"density": 80, "field_size": 200},
}
MODEL = {
    "name": "sis_fit",
    "z_lens": 0.3,
    "halos": {
        "h": {
            "profile": "sis",
            "x": "uniform(-60, 60)",
            "y": "uniform(-60, 60)",
            "m200": "uniform(1e14, 3e15)",
        }
    },  # fmt: skip
    "sampler": {"nlive": 60, "queue_size": 20, "seed": 2},
}


@pytest.fixture(scope="module")
def table():
    return simulate(field_from_dict(FIELD), 0)


def test_no_lens_evidence_is_the_likelihood_of_a_massless_lens(table):
    """ln Z(no lens) from κ = γ = 0 equals ln L of the same model with a negligible mass,
    computed through the profile code (a second path); for both likelihood forms."""
    for form in ("exact", "option7"):
        tiny = {**MODEL, "likelihood": {"form": form},
                "halos": {"h": {"profile": "sis", "x": "fixed(0)", "y": "fixed(0)",
                                "m200": "uniform(1.0, 2.0)"}}}  # fmt: skip
        space = ModelSpace(model_from_dict(tiny, source="m"))
        lk = build_likelihood(space, table)
        assert lk.no_lens_logl() == pytest.approx(float(lk(np.array([1.0]))), abs=1e-6)


def test_shear_profile_of_round_sources_is_the_reduced_shear(table):
    """With round sources (σ_int = 0) every observed ε is g itself: binned ⟨ε_t⟩ equals the
    binned model g_t to rounding, and ⟨ε_×⟩ = 0 (CONVENTIONS' signs: a lens gives g_t > 0)."""
    f = {**FIELD, "galaxies": {**FIELD["galaxies"], "sigma_int": 0.0}}
    t = simulate(field_from_dict(f), 0)
    g = np.asarray(t["g1"]) + 1j * np.asarray(t["g2"])
    chi = np.asarray(t["e1"]) + 1j * np.asarray(t["e2"])
    weak = np.abs(g) < 1  # inside the Einstein radius the observed ε is 1/g* (strong regime)
    assert weak.mean() > 0.95
    x, y = np.asarray(t["x"])[weak], np.asarray(t["y"])[weak]
    prof = shear_profile(x, y, chi[weak], (3.0, -2.0), model_g=g[weak])
    assert len(prof["bins"]) >= 4
    for b in prof["bins"]:
        assert b["g_t"] == pytest.approx(b["model_g_t"], rel=1e-9, abs=1e-12)
        assert b["g_t"] > 0 and abs(b["g_x"]) < 1e-12
    assert np.allclose(epsilon_to_chi(g[weak]), chi[weak])  # χ of a round source is χ(g)


def test_shear_profile_leaves_out_shapes_outside_the_unit_circle(table):
    """A noisy χ with |χ| ≥ 1 (kept for the fit by ``unmeasurable: keep``) has no ε: the
    profile of a catalogue with three of them appended equals the profile without them, bin for
    bin (no NaN bin), and counts them."""
    x, y = np.asarray(table["x"]), np.asarray(table["y"])
    chi = np.asarray(table["e1"]) + 1j * np.asarray(table["e2"])
    g = np.asarray(table["g1"]) + 1j * np.asarray(table["g2"])
    ref = shear_profile(x, y, chi, (0.0, 0.0), model_g=g, r_max=150.0)
    far = np.array([40.0, -60.0, 90.0])
    bad = np.array([1.2, 1.05j, -0.7 - 0.9j])
    got = shear_profile(np.r_[x, far], np.r_[y, far], np.r_[chi, bad], (0.0, 0.0),
                        model_g=np.r_[g, bad], r_max=150.0)  # fmt: skip
    assert ref["n_outside"] == 0 and got["n_outside"] == 3
    assert got["bins"] == ref["bins"] and got["chi2_t"] == ref["chi2_t"]


@pytest.fixture(scope="module")
def fits(table):
    out = {}
    e1, e2 = np.asarray(table["e1"]), np.asarray(table["e2"])
    for name, (a, b) in {"right": (e1, e2), "e2 sign": (e1, -e2), "rotated 45": (-e2, e1)}.items():
        t = table.copy()
        t["e1"], t["e2"] = a, b
        out[name] = fit_catalogue(t, model_from_dict(MODEL, source="m"), progress=False)
    return out


def test_a_lens_is_detected_and_wrong_shapes_are_named(fits):
    right = fits["right"]
    assert right.attrs["ln_b_vs_no_lens"] > 10
    assert right.attrs["ln_b_vs_no_lens"] == pytest.approx(right.logz - right.attrs["logz_no_lens"])
    import json

    assert json.loads(right.attrs["warnings_json"]) == []
    prof = json.loads(right.attrs["shear_profile_json"])
    assert prof["p_x"] > 1e-3 and prof["p_t"] < 1e-6  # flat cross shear, a tangential signal
    for name in ("e2 sign", "rotated 45"):
        res = fits[name]
        assert res.attrs["ln_b_vs_no_lens"] < 0, name
        warnings = json.loads(res.attrs["warnings_json"])
        assert any("less probable than no lens" in w and "sign of e2" in w for w in warnings)


def test_radial_and_cross_shear_warnings():
    prof = {"p_t": 1e-9, "p_x": 0.5, "chi2_t": 80.0, "chi2_x": 7.0, "dof": 8,
            "g_t_mean": -0.04, "g_t_mean_err": 0.005}  # fmt: skip
    assert any("negative" in w and "90°" in w for w in sanity_warnings(prof, 3.0))
    prof.update(p_x=1e-8, chi2_x=90.0, g_t_mean=0.001)
    assert any("cross shear carries more signal" in w for w in sanity_warnings(prof, 3.0))
    prof.update(p_x=0.5, chi2_x=7.0, g_t_mean=0.03)
    assert sanity_warnings(prof, 3.0) == []


def test_galaxies_without_a_usable_z_are_left_out_only_where_z_is_used(table):
    import warnings

    from bayeswl.catalogue import DroppedRowsWarning

    t = table.copy()
    t["z"] = np.full(len(t), 1.0)
    t["z"][:4] = np.nan
    for z_source, n in (("per_galaxy", len(t) - 4), (1.0, len(t))):
        model = model_from_dict({**MODEL, "likelihood": {"z_source": z_source}}, source="m")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            lk = build_likelihood(ModelSpace(model), t)
        assert lk.x.size == n
        said = [str(w.message) for w in caught if issubclass(w.category, DroppedRowsWarning)]
        assert said == ([f"<catalogue>: 4 of {len(t)} galaxies without a usable z left out "
                         "(likelihood.z_source: per_galaxy)"] if n < len(t) else [])  # fmt: skip


def test_shapes_of_the_wrong_convention_are_named(table):
    """ε-type shapes read as χ scatter about half as much as σ_int says (ε ≈ χ/2), even after
    de-lensing by what the fit finds: the fit names the likely cause."""
    import json

    from bayeswl.lensing import chi_to_epsilon
    from bayeswl.shear_profile import shape_scatter

    space = ModelSpace(model_from_dict(MODEL, source="m"))
    truth = {"h.x": 3.0, "h.y": -2.0, "h.m200": 1e15}
    theta = np.array([truth[n] for n in space.names])
    right = shape_scatter(build_likelihood(space, table), theta)
    assert 0.9 < right["observed"] / right["assumed"] < 1.2
    t = table.copy()
    eps = chi_to_epsilon(np.asarray(t["e1"]) + 1j * np.asarray(t["e2"]))
    t["e1"], t["e2"] = eps.real, eps.imag
    res = fit_catalogue(t, model_from_dict(MODEL, source="m"), progress=False)
    said = json.loads(res.attrs["warnings_json"])
    assert len(said) == 1 and "set ellipticity: epsilon" in said[0], said


def test_noise_free_shapes_fitted_with_a_small_sigma_are_not_called_a_convention_mix_up():
    """Round sources (σ_int = 0, the paper's noise-free test) de-lensed by the truth scatter by
    nothing, against the 0.01 the fit assumes (ratio ≈ 0): that is idealised data, not ε read as
    χ (which gives ≈ 0.5 at a real galaxy scatter), so no scatter warning; ε read as χ at
    σ_int = 0.3 still gets one."""
    from bayeswl.shear_profile import IDEALISED_SCATTER, shape_scatter

    f = {**FIELD, "galaxies": {**FIELD["galaxies"], "sigma_int": 0.0}}
    t = simulate(field_from_dict(f), 0)
    model = {**MODEL, "likelihood": {"sigma_int": 0.01}}
    space = ModelSpace(model_from_dict(model, source="m"))
    lk = build_likelihood(space, t)
    theta = np.array([{"h.x": 3.0, "h.y": -2.0, "h.m200": 1e15}[n] for n in space.names])
    scatter = shape_scatter(lk, theta)
    assert scatter["observed"] < 1e-6 and scatter["assumed"] == pytest.approx(0.01)
    prof = shear_profile(lk.x, lk.y, lk.e, (3.0, -2.0))
    assert not [w for w in sanity_warnings(prof, 50.0, scatter) if "scatter" in w]
    halved = {"observed": 0.5 * 0.3, "assumed": 0.3, "convention": "chi"}
    assert halved["observed"] >= IDEALISED_SCATTER
    assert [w for w in sanity_warnings(prof, 50.0, halved) if "set ellipticity: epsilon" in w]


@pytest.mark.parametrize("angle", [30.0, 120.0, -45.0])
def test_a_circular_model_of_an_elliptical_halo_leaves_a_quadrupole_along_its_major_axis(angle):
    """Round sources lensed by a PE-NFW (ε 0.2) and compared with the circular NFW of the same
    mass: the residual tangential shear peaks along the major axis (`angle`, mod 180°); the
    circular halo's own shear leaves nothing; with σ_int 0.3 the warning names the axis."""
    from bayeswl.shear_profile import SIGNAL_P, tangential_quadrupole

    base = {"name": "f", "seed": 5, "z_lens": 0.6,
            "galaxies": {"density": 80, "field_size": 200, "sigma_int": 0.0}}  # fmt: skip
    circ = {"main": {"profile": "nfw", "x": 0, "y": 0, "m200": 8e14, "c200": 4.0}}
    ell = {"main": {**circ["main"], "profile": "pe_nfw", "ellipticity": 0.2, "angle": angle}}

    def shapes(halos, sigma_int=0.0):
        f = {**base, "halos": halos, "galaxies": {**base["galaxies"], "sigma_int": sigma_int}}
        t = simulate(field_from_dict(f), 0)
        col = {c: np.asarray(t[c]) for c in ("x", "y", "e1", "e2", "g1", "g2")}
        return col["x"], col["y"], col["e1"] + 1j * col["e2"], col["g1"] + 1j * col["g2"]

    x, y, chi_c, g_c = shapes(circ)
    xe, ye, chi_e, _ = shapes(ell)
    assert np.array_equal(x, xe) and np.array_equal(y, ye)  # the same galaxies
    assert tangential_quadrupole(x, y, chi_c, (0.0, 0.0), g_c)["amplitude"] < 1e-12
    q = tangential_quadrupole(x, y, chi_e, (0.0, 0.0), g_c)
    assert abs((q["angle"] - angle + 90.0) % 180.0 - 90.0) < 3.0, q
    assert q["p"] < 1e-100
    x, y, chi_n, _ = shapes(ell, 0.3)
    prof = shear_profile(x, y, chi_n, (0.0, 0.0), model_g=g_c)
    prof["quadrupole"] = q_n = tangential_quadrupole(x, y, chi_n, (0.0, 0.0), g_c)
    assert q_n["p"] < SIGNAL_P
    said = [w for w in sanity_warnings(prof, 50.0) if "looks elliptical" in w]
    assert len(said) == 1 and f"near {q_n['angle']:.0f}°" in said[0]
    x, y, chi_n, _ = shapes(circ, 0.3)
    prof = shear_profile(x, y, chi_n, (0.0, 0.0), model_g=g_c)
    prof["quadrupole"] = tangential_quadrupole(x, y, chi_n, (0.0, 0.0), g_c)
    assert not [w for w in sanity_warnings(prof, 50.0) if "looks elliptical" in w]
