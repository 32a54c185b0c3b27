"""Evidences of real shear data checked against a brute-force integral, for both likelihood
forms, and the polished maximum-likelihood point against the grid's maximum."""

import numpy as np
import pytest
from scipy.special import logsumexp

from bayeswl.config import field_from_dict, model_from_dict
from bayeswl.fit import fit_catalogue
from bayeswl.likelihood import build_likelihood
from bayeswl.model import ModelSpace
from bayeswl.simulate import simulate

EVIDENCE_SIGMAS = 3.0  # |ln Z − brute force| < 3 logzerr (+ the grid's own error, < 1e-3)
HALF = 4.0  # the position prior: uniform in ±HALF arcsec on each axis


def _field():
    return field_from_dict(
        {
            "name": "sis_field",
            "seed": 4,
            "z_lens": 0.6,
            "halos": {"h": {"profile": "sis", "x": 0.7, "y": -0.4, "m200": 8e14}},
            "galaxies": {
                "density": 30,
                "field_size": 150,
                "sigma_int": 0.3,
                "redshift": {"kind": "fixed", "z": 1.0},
            },  # fmt: skip
        }
    )


def _model(form):
    return model_from_dict(
        {
            "name": "sis_xy",
            "halos": {
                "h": {
                    "profile": "sis",
                    "x": f"uniform({-HALF}, {HALF})",
                    "y": f"uniform({-HALF}, {HALF})",
                    "m200": "fixed(8e14)",
                }
            },  # fmt: skip
            "likelihood": {"form": form},
            "sampler": {"nlive": 300, "seed": 3},
        }
    )


@pytest.mark.parametrize("form", ["exact", "option7"])
def test_evidence_equals_a_brute_force_integral(form):
    cat = simulate(_field(), 0)
    model = _model(form)
    space = ModelSpace(model)
    like = build_likelihood(space, cat)
    # the 2-D integral of L × π on a grid fine against the posterior width (~0.3″)
    n = 401
    g = np.linspace(-HALF, HALF, n)
    xx, yy = np.meshgrid(g, g, indexing="ij")
    logl = like.batch(np.column_stack([xx.ravel(), yy.ravel()])).reshape(n, n)
    w = np.full(n, 1.0)
    w[0] = w[-1] = 0.5  # trapezoid
    dx = g[1] - g[0]
    brute = logsumexp(logl + np.log(w[:, None] * w[None, :] * dx * dx)) - np.log((2 * HALF) ** 2)
    res = fit_catalogue(cat, model, progress=False)
    assert abs(res.logz - brute) < EVIDENCE_SIGMAS * res.logzerr + 1e-3
    # the polished ML is the grid's maximum (or better), within the prior
    i, j = np.unravel_index(np.argmax(logl), logl.shape)
    k = [res.param_names.index("h.x"), res.param_names.index("h.y")]
    assert res.attrs["logl_max_polished"] >= logl[i, j] - 1e-3
    assert res.attrs["logl_max_polished"] >= res.attrs["logl_max_sampled"]
    assert np.all(np.abs(res.estimates["ml_polished"][k] - [g[i], g[j]]) < 2 * dx)


def test_polish_finds_the_analytic_maximum_of_a_narrow_correlated_gaussian():
    """ln L a 4-D Gaussian in the unit cube, σ ~ 1e-3 with correlation 0.95 (a weak-lensing
    posterior's size in the cube): from posterior samples, the polish lands on the analytic peak
    to 1e-3 σ and its ln L to 1e-6 of the maximum."""
    from bayeswl.polish import polish_maximum

    rng = np.random.default_rng(8)
    mu = np.array([0.31, 0.52, 0.77, 0.45])
    sd = np.array([1e-3, 3e-3, 2e-3, 5e-4])
    corr = np.full((4, 4), 0.95) + 0.05 * np.eye(4)
    cov = corr * np.outer(sd, sd)
    prec = np.linalg.inv(cov)

    def loglike(u):
        d = u - mu
        return -0.5 * np.einsum("ki,ij,kj->k", d, prec, d)

    samples = rng.multivariate_normal(mu, cov, size=400)
    w = np.full(len(samples), 1.0 / len(samples))
    res = polish_maximum(loglike, lambda u: u, samples, loglike(samples), w)
    assert res.logl > -1e-6 and res.logl >= res.logl_start
    assert res.converged
    short = polish_maximum(loglike, lambda u: u, samples, loglike(samples), w, maxfev=20)
    assert not short.converged and short.nfev <= 3 * 20 + 3
    z = np.linalg.solve(np.linalg.cholesky(cov), res.theta - mu)
    assert np.all(np.abs(z) < 1e-3)
