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
