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
