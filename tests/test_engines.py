"""The samplers against an evidence and a posterior known in closed form, and the second engine
(nautilus) through the same result file as dynesty."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bayeswl.estimators import normalised_weights, weighted_mean_std
from bayeswl.sampling import run_nested
from bayeswl.sampling.nautilus_engine import run_nautilus

SIGMA = 0.04
CENTRE = np.array([0.5, 0.35])


class GaussianBump:
    """ln L = −|u − c|²/(2σ²) on the unit square (prior: uniform): Z = 2πσ² to 1e-50, the
    posterior N(c, σ²) in each coordinate."""

    def batch(self, u):
        u = np.atleast_2d(u)
        return -0.5 * np.sum((u - CENTRE) ** 2, axis=1) / SIGMA**2

    def __call__(self, u):
        return float(self.batch(u)[0])


class Identity:
    def batch(self, u):
        return np.atleast_2d(u)

    def __call__(self, u):
        return np.asarray(u)


LOGZ = math.log(2 * math.pi * SIGMA**2)


@pytest.mark.parametrize(
    "engine, settings",
    [
        (run_nested, {"nlive": 300, "sample": "unif", "dlogz": 0.05, "seed": 3}),
        (run_nested, {"nlive": 300, "dlogz": 0.05, "seed": 3}),
        (run_nautilus, {"engine": "nautilus", "nlive": 300, "n_networks": 1, "n_eff": 3000,
                        "seed": 3}),
    ],
)  # fmt: skip
def test_engines_find_the_closed_form_evidence_and_posterior(engine, settings):
    run = engine(GaussianBump(), Identity(), 2, settings, progress=False)
    w = normalised_weights(run.logwt)
    mean, sd = weighted_mean_std(run.samples, w)
    n_eff = 1.0 / np.sum(w**2)
    # ln Z within 4 of its own error estimate (and 0.15 at most); the moments within 4 of their
    # sampling errors with n_eff draws
    assert abs(run.logz - LOGZ) < min(4 * max(run.logzerr, 0.02), 0.15), (run.logz, run.logzerr)
    assert np.all(np.abs(mean - CENTRE) < 4 * SIGMA / np.sqrt(n_eff))
    assert np.all(np.abs(sd / SIGMA - 1) < 4 / np.sqrt(2 * n_eff) + 0.02)
    assert np.isclose(np.logaddexp.reduce(run.logwt), run.logz)
    assert np.allclose(run.samples, run.samples_u)


def test_nautilus_fit_goes_through_the_same_result_file(tmp_path):
    from bayeswl.config import load_field, model_from_dict
    from bayeswl.fit import fit_catalogue
    from bayeswl.results import load_result
    from bayeswl.simulate import simulate

    from .conftest import REPO

    table = simulate(load_field(REPO / "runs/fields/baseline.yaml"), 0)
    d = {
        "name": "nfw_nautilus",
        "z_lens": 0.6,
        "halos": {"main": {"profile": "nfw", "x": "gaussian(0, 30)", "y": "gaussian(0, 30)",
                           "m200": "uniform(0.5e14, 49e14)", "c200": 4.0}},
        "sampler": {"engine": "nautilus", "nlive": 100, "n_networks": 1, "n_eff": 300, "seed": 2},
    }  # fmt: skip
    model = model_from_dict(d, source="nautilus.yaml")
    res = fit_catalogue(table, model, out=tmp_path / "fit.h5", progress=False)
    back = load_result(tmp_path / "fit.h5")
    assert back.provenance["sampler_engine"].startswith("nautilus ")
    assert back.attrs["method"] == "nautilus" and np.isfinite(back.attrs["logz"])
    assert np.array_equal(back.samples["params"], res.samples["params"])
    # the main halo at (0, 0), M = 8e14 (the baseline's truth) within 4 posterior sigma
    mean, sd = back.estimates["mean"], back.estimates["std"]
    assert np.all(np.abs(mean - back.truth) < 4 * sd), (mean, sd, back.truth)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fit.h5"]  # the checkpoint is gone


def test_modes_are_counted_with_their_weights():
    from bayeswl.analysis.modes import count_modes

    rng = np.random.default_rng(5)
    one = rng.normal(0, 1, 40_000)
    flat = rng.uniform(-3, 3, 40_000)
    two = np.where(rng.random(40_000) < 0.7, rng.normal(-3, 1, 40_000), rng.normal(4, 1, 40_000))
    w = np.full(40_000, 1 / 40_000)
    assert count_modes(one, w)[0] == 1 and count_modes(flat, w)[0] == 1
    n, weights = count_modes(two, w)
    # 7 sigma apart: the basins split at the density minimum, ~0.0 of either mode crosses it
    assert n == 2 and abs(weights[0] - 0.7) < 0.02 and abs(sum(weights) - 1) < 1e-9
    # the same mixture given as weights on a flat sample
    x = rng.uniform(-8, 9, 200_000)
    pdf = 0.7 * np.exp(-0.5 * (x + 3) ** 2) + 0.3 * np.exp(-0.5 * (x - 4) ** 2)
    n, weights = count_modes(x, pdf / pdf.sum())
    assert n == 2 and abs(weights[0] - 0.7) < 0.03


def test_an_unreadable_nautilus_checkpoint_is_one_line(tmp_path):
    from bayeswl.errors import BayeswlInputError

    ckpt = tmp_path / "fit.h5.ckpt.h5"
    ckpt.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 64)  # a signature, then nothing readable
    settings = {"engine": "nautilus", "nlive": 100, "n_networks": 1, "n_eff": 200}
    with pytest.raises(BayeswlInputError, match=r"fit.h5.ckpt.h5: checkpoint unreadable .*"
                       r"rerun without --resume"):  # fmt: skip
        run_nautilus(GaussianBump(), Identity(), 2, settings, checkpoint_file=ckpt, resume=True)
