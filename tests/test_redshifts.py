"""Redshifts as surveys give them (issue 25, item 3): photo-z PDFs and populations n(z),
marginalised per galaxy by Gauss nodes in β."""

import copy
import math

import numpy as np
import pytest

from bayeswl import likelihood as lk
from bayeswl import noise, redshifts
from bayeswl.config import field_from_dict, load_field, model_from_dict, read_yaml
from bayeswl.cosmology import LensGeometry, make_cosmology
from bayeswl.errors import BayeswlInputError
from bayeswl.fit import truth_vector
from bayeswl.lensing import total_kappa_gamma
from bayeswl.model import ModelSpace
from bayeswl.shipped import shipped
from bayeswl.simulate import simulate

GEO = LensGeometry(0.6, make_cosmology(None))


def _pdfs():
    zg = redshifts.grid()
    prior = redshifts.population_density(zg, "smail", 1.0)
    pdf = redshifts.galaxy_pdfs(zg, np.array([0.3, 0.62, 1.0, 2.5]), None, 0.05, prior)
    return zg, np.vstack([pdf, prior[None] / np.trapezoid(prior, zg)])


@pytest.mark.parametrize("k", [1, 2, 3, 5])
def test_beta_nodes_integrate_polynomials_exactly(k):
    zg, pdf = _pdfs()
    nodes, w = redshifts.beta_nodes(GEO, zg, pdf, k)
    assert np.allclose(w.sum(axis=1), 1.0, atol=1e-12)
    assert np.all((nodes >= 0) & (nodes <= GEO.beta(6.0)))
    beta = GEO.beta(zg)
    for d in range(2 * k):
        want = np.trapezoid(pdf * beta**d, zg, axis=1) / np.trapezoid(pdf, zg, axis=1)
        assert np.allclose(np.sum(w * nodes**d, axis=1), want, rtol=1e-9, atol=1e-13)


def test_photo_z_pdf_is_normalised_and_centred():
    zg = redshifts.grid()
    pdf = redshifts.galaxy_pdfs(zg, np.array([1.2]), np.array([0.002]), 0.0, np.ones_like(zg))
    assert abs(np.trapezoid(pdf[0], zg) - 1) < 1e-12
    assert abs(np.trapezoid(pdf[0] * zg, zg) - 1.2) < 1e-6


def _field(**redshift):
    f = load_field(shipped("runs/fields/baseline.yaml"))
    d = copy.deepcopy(f.raw)
    d["galaxies"]["redshift"] = {"kind": "smail", "z_med": 1.0, **redshift}
    d["contaminants"] = {"pixel_noise": 0.05, "noise_form": "gaussian", "unmeasurable": "keep"}
    return field_from_dict(d, source="pz-field")


def _space(**likelihood):
    md = read_yaml(shipped("models/nfw_main_sub.yaml"))
    return ModelSpace(model_from_dict({**md, "likelihood": likelihood}, source="pz-model"))


def test_simulated_photo_z_scatter():
    t = simulate(_field(photo_z_error=0.05), 0)
    rel = (np.asarray(t["z"]) - np.asarray(t["z_true"])) / (1 + np.asarray(t["z_true"]))
    assert abs(np.std(rel) / 0.05 - 1) < 4 / math.sqrt(2 * rel.size)
    assert abs(np.mean(rel)) < 4 * 0.05 / math.sqrt(rel.size)


@pytest.mark.parametrize("noisy", [False, True])
def test_one_node_at_the_true_beta_is_the_point_redshift_likelihood(noisy):
    t = simulate(_field(), 1)
    if not noisy:
        t.remove_column("sigma_e")
        t = t[np.abs(np.asarray(t["e1"]) + 1j * np.asarray(t["e2"])) < 1]
    space = _space(z_source="per_galaxy")
    point = lk.build_likelihood(space, t)
    beta = GEO.beta(np.asarray(t["z"], float))[:, None]
    for compiled in (True, False):
        cls = lk.CompiledLikelihood if compiled else lk.ShearLikelihood
        mix = cls(space, point.x, point.y, point.e, beta, point.sigma, None,
                  point.sigma_noise, "chi", np.ones_like(beta))  # fmt: skip
        theta = space.transform(np.random.default_rng(2).uniform(size=(12, space.ndim)))
        a, b = mix.batch(theta), point.batch(theta)
        ok = np.isfinite(b)
        assert np.array_equal(np.isfinite(a), ok)
        assert np.max(np.abs(a[ok] - b[ok])) < 1e-7 * np.max(np.abs(b[ok]))


def assert_mixture_on_both_paths(space, point, nodes, w, ellipticity, theta, want):
    """The likelihood of ``point``'s galaxies with β nodes (N, K) and weights w, compiled and
    numpy, equals ``want`` at θ to 1e-6 relative."""
    for compiled in (True, False):
        cls = lk.CompiledLikelihood if compiled else lk.ShearLikelihood
        mix = cls(space, point.x, point.y, point.e, nodes, point.sigma, None,
                  point.sigma_noise, ellipticity, w)  # fmt: skip
        assert abs(float(mix.batch(theta)[0]) - want) < 1e-6 * abs(want)


def test_two_node_mixture_against_per_galaxy_densities():
    """Each galaxy's density is w₁ p(e | β₁) + w₂ p(e | β₂): against noise.log_density of the
    two single-β lensing fields, summed by hand; compiled and numpy paths agree."""
    t = simulate(_field(), 2)
    space = _space(z_source="per_galaxy")
    point = lk.build_likelihood(space, t)
    rng = np.random.default_rng(3)
    nodes = np.column_stack([rng.uniform(0.05, 0.3, len(t)), rng.uniform(0.3, 0.6, len(t))])
    w = np.column_stack([np.full(len(t), 0.3), np.full(len(t), 0.7)])
    theta = truth_vector(space.names, t.meta["truth"])[None]
    k1, g1 = total_kappa_gamma(space.halos(theta), point.x, point.y, 1.0, space.geometry)
    dens = [noise.log_density(point.e, b * g1[0], 1 - b * k1[0], 0.3, point.sigma_noise)
            for b in nodes.T]  # fmt: skip
    want = float(np.sum(np.logaddexp(np.log(0.3) + dens[0], np.log(0.7) + dens[1])))
    assert_mixture_on_both_paths(space, point, nodes, w, "chi", theta, want)


def test_photometric_nodes_converge_to_the_whole_grid():
    """More nodes, closer to the marginalisation over the whole z grid, at the truth of a
    2×10¹⁴ M☉ cluster (weak lensing everywhere but the core)."""
    f = _field(photo_z_error=0.05)
    d = copy.deepcopy(f.raw)
    d["halos"]["main"]["m200"] = 2e14
    t = simulate(field_from_dict(d, source="pz-2e14"), 4)
    zg = np.linspace(0.005, 4.0, 200)
    prior = redshifts.population_density(zg, "smail", 1.0)
    pdf = redshifts.galaxy_pdfs(zg, np.asarray(t["z"], float), None, 0.05, prior)
    errors = []
    for k in (1, 3, 6):
        space = _space(z_source="photometric", photo_z_error=0.05,
                       n_z={"kind": "smail", "z_med": 1.0}, z_nodes=k)  # fmt: skip
        like = lk.build_likelihood(space, t)
        theta = truth_vector(space.names, t.meta["truth"])[None]
        errors.append(abs(float(like.batch(theta)[0] - like.redshift_marginal(theta, zg, pdf)[0])))
    assert errors[2] < errors[0] and errors[2] < 0.1


def test_redshift_inputs_from_the_catalogue():
    t = simulate(_field(photo_z_error=0.05), 5)
    zg = np.linspace(0.0, 4.0, 81)
    t["z_err"] = 0.05 * (1 + np.asarray(t["z"]))
    space = _space(z_source="photometric", z_nodes=2)
    like = lk.build_likelihood(space, t)
    assert like.beta.shape == (len(t), 2)
    # a z_pdf column on its grid, as a survey gives it, replaces z
    t.meta["z_pdf_grid"] = zg.tolist()
    t["z_pdf"] = np.exp(-0.5 * ((zg[None] - np.asarray(t["z"])[:, None]) / 0.1) ** 2)
    like = lk.build_likelihood(space, t)
    mean_beta = np.sum(like.beta * like.beta_weights, axis=1)
    assert np.all(mean_beta >= 0) and mean_beta.max() > 0.3
    t.meta["z_pdf_grid"] = zg[:-1].tolist()
    with pytest.raises(BayeswlInputError, match="z_pdf_grid"):
        lk.build_likelihood(space, t)
    t.remove_columns(["z_pdf", "z_err"])
    with pytest.raises(BayeswlInputError, match="photo_z_error"):
        lk.build_likelihood(space, t)
    pop = lk.build_likelihood(_space(z_source="population", n_z={"z_med": 1.0}), t)
    assert np.allclose(pop.beta, pop.beta[0]) and pop.beta.shape == (len(t), 3)
    with pytest.raises(BayeswlInputError, match="likelihood.n_z"):
        _space(z_source="population")


def test_a_photometric_fit_runs_end_to_end(tmp_path):
    """A fit with marginalised redshifts: no points (the sampler's empty batches), the no-lens
    evidence (independent of β, so equal to the point-z one), the checkpoint fingerprint and
    the result file."""
    from bayeswl.fit import fit_catalogue
    from bayeswl.results import load_result

    f = _field(photo_z_error=0.05)
    d = copy.deepcopy(f.raw)
    d["galaxies"]["density"] = 20
    d["halos"] = {"main": {"profile": "nfw", "x": 0, "y": 0, "m200": 6e14, "c200": 4}}
    t = simulate(field_from_dict(d, source="pz-small"), 0)
    md = {
        "name": "nfw_pz",
        "halos": {"main": {"profile": "nfw", "x": "gaussian(0, 30)", "y": "gaussian(0, 30)",
                           "m200": "uniform(1e14, 2e15)", "c200": 4}},
        "likelihood": {"z_source": "photometric", "photo_z_error": 0.05,
                       "n_z": {"kind": "smail", "z_med": 1.0}},
        "sampler": {"nlive": 40, "queue_size": 10},
    }  # fmt: skip
    model = model_from_dict(md, source="pz-model")
    like = lk.build_likelihood(ModelSpace(model), t)
    assert like.batch(np.empty((0, 3))).shape == (0,)
    point = lk.build_likelihood(
        ModelSpace(model_from_dict({**md, "likelihood": {"z_source": "per_galaxy"}}, source="p")),
        t,
    )
    assert abs(like.no_lens_logl() - point.no_lens_logl()) < 1e-9 * abs(point.no_lens_logl())
    fit_catalogue(t, model, out=tmp_path / "fit.h5", seed=3, progress=False)
    back = load_result(tmp_path / "fit.h5")
    assert np.isfinite(back.attrs["logz"]) and back.attrs["ln_b_vs_no_lens"] > 10
    assert back.attrs["logz_no_lens"] == pytest.approx(like.no_lens_logl(), rel=1e-12)
    x = back.estimate("main.x", "mean")
    assert abs(x) < 5 * back.estimates["std"][back.param_names.index("main.x")] + 1.0
