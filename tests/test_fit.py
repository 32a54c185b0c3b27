"""Fitting: analytic evidences, noise-free and noisy baselines, Bayes factors, resume, results."""

import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
import yaml
from scipy import stats

from bayeswl.config import load_model, model_from_dict
from bayeswl.errors import BayeswlInputError
from bayeswl.fit import corrected_evidence, fit_catalogue
from bayeswl.likelihood import PriorTransform, build_likelihood
from bayeswl.model import ModelSpace
from bayeswl.priors import Circle, LogUniform, Uniform, uniform_star_probability
from bayeswl.results import load_result
from bayeswl.sampling import run_nested
from bayeswl.simulate import simulate

from .conftest import REPO

EVIDENCE_SIGMAS = 3.0  # |ln Z − analytic| < 3 logzerr


class GaussianLogL:
    """A normalised Gaussian likelihood over the free parameters (analytic evidence)."""

    def __init__(self, mu, sigma):
        self.mu, self.sigma = np.asarray(mu, float), np.asarray(sigma, float)

    def batch(self, v):
        z = (np.atleast_2d(v) - self.mu) / self.sigma
        return -0.5 * np.sum(z**2, 1) - np.sum(np.log(np.sqrt(2 * np.pi) * self.sigma))

    def __call__(self, v):
        return float(self.batch(v)[0])


def _two_mass_model(statement: bool):
    halos = {
        "main": {
            "profile": "nfw",
            "x": "fixed(0)",
            "y": "fixed(0)",
            "m200": "uniform(1, 11)",
            "c200": "fixed(4)",
        },
        "sub1": {
            "profile": "nfw",
            "x": "fixed(0)",
            "y": "fixed(49)",
            "m200": "uniform(1, 11)",
            "c200": "fixed(4)",
        },
    }
    return model_from_dict(
        {"halos": halos, "statements": ["main.m200 > sub1.m200"] if statement else []}
    )


SETTINGS = {"nlive": 300, "sample": "rwalk", "walks": 20, "dlogz": 0.01, "seed": 3}


@pytest.mark.parametrize("queue_size", [1, 20], ids=["dynesty-rwalk", "batched-rwalk"])
@pytest.mark.parametrize("statement", [False, True])
def test_evidence_uniform_prior_gaussian_likelihood(statement, queue_size):
    space = ModelSpace(_two_mass_model(statement))
    like = GaussianLogL([7.0, 4.0], [0.4, 0.4])  # 5.3σ from the line main = sub
    settings = {**SETTINGS, "queue_size": queue_size}
    run = run_nested(like, PriorTransform(space), space.ndim, settings, progress=False)
    ev = corrected_evidence(run.logz, run.logzerr, space)
    analytic = -np.log(10.0 * 10.0) - (np.log(0.5) if statement else 0.0)
    assert abs(ev["logz"] - analytic) < EVIDENCE_SIGMAS * ev["logzerr"]


def test_statement_prior_volume_is_analytic():
    a, b = Uniform(0.5e14, 49e14), Uniform(0.5e13, 49e13)
    # P(A > B): only A < 4.9e14 can lose; direct numerical integral as the independent check
    grid = np.linspace(b.lo, b.hi, 200001)
    p_num = np.trapezoid(1 - a.cdf(grid), grid) / (b.hi - b.lo)
    assert uniform_star_probability(a, [(b, True)]) == pytest.approx(p_num, rel=1e-8)
    assert uniform_star_probability(b, [(a, False)]) == pytest.approx(p_num, rel=1e-8)
    space = ModelSpace(load_model(REPO / "models/nfw_main_sub.yaml"))
    log_v, err = space.log_prior_volume()
    assert err == 0 and log_v == pytest.approx(np.log(p_num), rel=1e-8)
    # two statements on one mass (Fig. 6): P(A > B1 and A > B2) = E_A[F_B(A)²], exactly
    two = ModelSpace(load_model(REPO / "models/nfw_main_two_subs.yaml"))
    lv2, err2 = two.log_prior_volume()
    ga = np.linspace(a.lo, a.hi, 400001)
    exact2 = np.trapezoid(b.cdf(ga) ** 2, ga) / (a.hi - a.lo)
    assert err2 == 0 and np.exp(lv2) == pytest.approx(exact2, rel=1e-8)
    # three i.i.d. uniforms: A the largest with probability 1/3; between A < B and A > C, 1/6
    u = Uniform(0.0, 1.0)
    assert uniform_star_probability(u, [(u, True), (u, True)]) == pytest.approx(1 / 3, abs=1e-14)
    assert uniform_star_probability(u, [(u, False), (u, True)]) == pytest.approx(1 / 6, abs=1e-14)


def test_statement_prior_volume_monte_carlo_fallback():
    """a > b > c > d shares no parameter among its statements: Monte Carlo, within its error of
    the analytic 1/4! (a > b > c is a star about b: exact, 1/3!)."""
    halos = {
        name: {"profile": "nfw", "x": "fixed(0)", "y": "fixed(0)", "m200": "uniform(1e14, 2e14)",
               "c200": "fixed(4)"}
        for name in "abcd"
    }  # fmt: skip
    chain = ["a.m200 > b.m200", "b.m200 > c.m200", "c.m200 > d.m200"]
    four = ModelSpace(model_from_dict({"halos": halos, "statements": chain}))
    log_v, err = four.log_prior_volume()
    assert 0 < err < 0.02
    assert abs(log_v - np.log(1 / 24)) < 4 * err
    three = ModelSpace(model_from_dict({"halos": halos, "statements": chain[:2]}))
    assert three.log_prior_volume() == (pytest.approx(np.log(1 / 6), abs=1e-14), 0.0)
    star = model_from_dict({"halos": halos, "statements": ["b.m200 < a.m200", "a.m200 > c.m200"]})
    assert ModelSpace(star).log_prior_volume() == (pytest.approx(np.log(1 / 3), abs=1e-14), 0.0)


def test_circle_prior_is_uniform_in_disc_and_normalised():
    c = Circle(0.0, 49.0, 25.0)
    u = np.random.default_rng(5).uniform(size=(40000, 2))
    v = c.transform(u)
    r2 = ((v[:, 0]) ** 2 + (v[:, 1] - 49) ** 2) / 25.0**2
    assert stats.kstest(r2, "uniform").pvalue > 0.01
    phi = np.arctan2(v[:, 1] - 49, v[:, 0])
    assert stats.kstest(phi, "uniform", args=(-np.pi, 2 * np.pi)).pvalue > 0.01
    assert np.allclose(c.log_density(v), -np.log(np.pi * 625.0))
    # the concentric map: centre to centre, edges to the rim, and no seam (Lipschitz)
    assert np.allclose(c.transform(np.array([[0.5, 0.5]])), [[0.0, 49.0]])
    edge = c.transform(np.array([[1.0, 0.3], [0.0, 0.9], [0.2, 1.0], [0.7, 0.0]]))
    assert np.allclose(np.hypot(edge[:, 0], edge[:, 1] - 49), 25.0)
    du = 1e-6 * np.random.default_rng(6).normal(size=u.shape)
    step = np.hypot(*(c.transform(np.clip(u + du, 0, 1)) - v).T) / np.hypot(*du.T)
    assert step.max() < 4 * 25.0
    model = model_from_dict(
        {
            "halos": {
                "main": {"profile": "sis", "position": "circle(0, 49, 25)", "m200": "fixed(1e14)"}
            }
        }
    )
    space = ModelSpace(model)
    run = run_nested(
        GaussianLogL([3.0, 50.0], [2.0, 2.0]), PriorTransform(space), 2, SETTINGS, progress=False
    )
    assert abs(run.logz + np.log(np.pi * 625.0)) < EVIDENCE_SIGMAS * run.logzerr


@pytest.fixture(scope="module")
def noisefree_fit(tmp_path_factory):
    from bayeswl.config import load_field

    cat = simulate(load_field(REPO / "runs/fields/baseline_noisefree.yaml"), 0)
    model = load_model(REPO / "models/nfw_main_sub_noisefree.yaml")
    out = tmp_path_factory.mktemp("nf") / "fit.h5"
    return fit_catalogue(cat, model, out=out, nlive=50, progress=False)


def test_noise_free_baseline_ml(noisefree_fit):
    r = noisefree_fit
    for halo in ("main", "sub1"):
        for ax in ("x", "y"):
            n = f"{halo}.{ax}"
            assert abs(r.estimate(n, "ml") - r.truth[r.param_names.index(n)]) < 0.5
        n = f"{halo}.m200"
        assert r.estimate(n, "ml") == pytest.approx(r.truth[r.param_names.index(n)], rel=0.05)


def test_result_file_readable_with_h5py_alone(noisefree_fit):
    path = noisefree_fit.path
    with h5py.File(path, "r") as f:
        assert f.attrs["complete"] and f.attrs["format"] == "bayeswl-result"
        names = [n.decode() for n in f["param_names"][()]]
        assert names[:2] == ["main.x", "main.y"]
        assert f["samples/params"].shape[1] == len(names)
        for key in ("logl", "logwt", "logvol"):
            assert f[f"samples/{key}"].shape[0] == f["samples/params"].shape[0]
        prov = f["provenance"].attrs
        assert "nfw_main_sub_noisefree" in prov["model_yaml"]
        assert json.loads(prov["truth_json"])["sub1"]["y"] == 49.0
        assert {"bayeswl_version", "dynesty_version", "numpy_version"} <= set(prov)
    assert not list(path.parent.glob(".*.tmp")) and not list(path.parent.glob("*.ckpt"))


def test_model_stored_as_data_rebuilds_the_fitted_model(noisefree_fit):
    """The provenance holds the model as data (``model_json``) beside its YAML text; the data
    rebuild the same validated model, every default included, without reading YAML."""
    from bayeswl.config import load_model, model_from_dict

    fitted = load_model(REPO / "models" / "nfw_main_sub_noisefree.yaml")
    stored = noisefree_fit.model_fields()
    assert stored == json.loads(json.dumps(fitted.to_dict()))
    rebuilt = model_from_dict(stored, source="model_json")
    assert rebuilt.to_dict() == fitted.to_dict()
    assert rebuilt.free_parameters() == noisefree_fit.param_names


def test_arviz_conversion(noisefree_fit):
    import arviz as az

    dt = noisefree_fit.to_arviz(seed=1)
    post = dt["posterior"]
    assert "sub1.y" in post.data_vars
    assert post["sub1.y"].dims == ("chain", "draw")
    assert post.sizes["draw"] == round(noisefree_fit.effective_sample_size())
    assert json.loads(dt.attrs["truth_json"])["sub1.y"] == 49.0
    s = az.summary(dt, kind="stats")  # arviz's defaults, no sample_dims needed
    w = noisefree_fit.weights()
    j = noisefree_fit.param_names.index("sub1.y")
    wmean = w @ noisefree_fit.samples["params"][:, j]
    sd = noisefree_fit.estimates["std"][j]
    assert abs(float(s.loc["sub1.y", "mean"]) - wmean) < 0.5 * sd
    assert "lnL" in dt["sample_stats"].data_vars


def test_incomplete_result_rejected(tmp_path, noisefree_fit):
    bad = tmp_path / "bad.h5"
    with h5py.File(bad, "w") as f:
        f.attrs["format"] = "bayeswl-result"
        f.attrs["complete"] = False
    with pytest.raises(BayeswlInputError, match="incomplete"):
        load_result(bad)


def test_noisy_baseline_truth_in_95(make_field):
    cat = simulate(make_field(), 2)
    model = load_model(REPO / "models/nfw_main_sub.yaml")
    r = fit_catalogue(cat, model, nlive=60, progress=False)
    for n in ("main.x", "main.y", "sub1.x", "sub1.y"):
        j = r.param_names.index(n)
        lo, hi = r.estimates["ci95"][j]
        assert lo <= r.truth[j] <= hi, n


def _ln_b(cat, nlive=60):
    a = fit_catalogue(
        cat, load_model(REPO / "models/nfw_main_sub.yaml"), nlive=nlive, progress=False
    )
    b = fit_catalogue(
        cat,
        load_model(REPO / "models/nfw_main.yaml"),
        nlive=nlive,
        progress=False,
        check_truth=False,
    )
    return a.logz - b.logz


def test_bayes_factor_detects_strong_sub_halo(make_field):
    f = make_field(
        halos__sub1={"profile": "nfw", "x": 0, "y": 49, "m200": 2.5e14, "concentration": "maccio08"}
    )
    assert _ln_b(simulate(f, 0)) > 5


def test_bayes_factor_without_sub_halo(make_field):
    f = make_field(halos__sub1=None)
    assert _ln_b(simulate(f, 0)) < 2


def test_prior_excluding_truth_is_an_error(make_field):
    cat = simulate(
        make_field(
            halos__sub1={
                "profile": "nfw",
                "x": 30,
                "y": 80,
                "m200": 8e13,
                "concentration": "maccio08",
            }
        ),
        0,
    )
    with pytest.raises(BayeswlInputError, match=r"halos\.sub1\.position: the prior excludes"):
        fit_catalogue(cat, load_model(REPO / "models/nfw_main_sub.yaml"), nlive=20)


def test_likelihood_never_nan_or_plus_inf(make_field):
    cat = simulate(make_field(), 0)
    model = load_model(REPO / "models/sie_main_sub.yaml")
    space = ModelSpace(model)
    like = build_likelihood(space, cat)
    x0, y0 = float(cat["x"][0]), float(cat["y"][0])
    pts = np.array(
        [
            [x0, y0, 8e14, 0.2, 10.0, 0.0, 49.0, 8e13],  # SIE centre exactly on a galaxy
            [0.0, 0.0, 4.9e15, 0.49, 0.0, 0.0, 49.0, 4.9e14],  # huge mass: κ > 1 region
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 49.0, 0.0],  # massless
        ]
    )
    ll = like.batch(pts)
    assert not np.any(np.isnan(ll)) and not np.any(ll == np.inf)
    nfw_space = ModelSpace(load_model(REPO / "models/nfw_main_sub.yaml"))
    nfw_like = build_likelihood(nfw_space, cat)
    ll2 = nfw_like.batch(
        np.array(
            [
                [x0, y0, 4.9e15, 10.0, x0, y0 + 1e-9, 4.8e15, 10.0],
                [0.0, 0.0, 0.0, 1.0, 0.0, 49.0, 0.0, 1.0],
            ]
        )
    )
    assert not np.any(np.isnan(ll2)) and not np.any(ll2 == np.inf)


def test_same_seed_same_posterior(make_field):
    cat = simulate(make_field(galaxies__field_size=100), 0)
    model = load_model(REPO / "models/nfw_main.yaml")
    a = fit_catalogue(cat, model, nlive=30, seed=4, progress=False, check_truth=False)
    b = fit_catalogue(cat, model, nlive=30, seed=4, progress=False, check_truth=False)
    assert np.array_equal(a.samples["params"], b.samples["params"]) and a.logz == b.logz
    c = fit_catalogue(cat, model, nlive=30, seed=5, progress=False, check_truth=False)
    assert not np.array_equal(a.samples["params"], c.samples["params"])


def test_interrupted_fit_resumes(tmp_path, make_field):
    from bayeswl.catalogue import write_catalogue

    cat_path = write_catalogue(simulate(make_field(), 0), tmp_path / "cat.h5")
    model = yaml.safe_load((REPO / "models/nfw_main_sub.yaml").read_text())
    model["sampler"].update(checkpoint_every=1.0, walks=25)  # resume, not calibration
    model_path = tmp_path / "m.yaml"
    model_path.write_text(yaml.safe_dump(model))
    out = tmp_path / "fit.h5"
    cmd = [
        sys.executable,
        "-m",
        "bayeswl.cli",
        "fit",
        str(cat_path),
        "--model",
        str(model_path),
        "--out",
        str(out),
        "--nlive",
        "240",
        "--quiet",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt = tmp_path / "fit.h5.ckpt"
    deadline = time.time() + 120
    while not ckpt.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.1)
    time.sleep(0.3)
    assert proc.poll() is None, "fit finished before it could be interrupted"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert ckpt.exists() and not out.exists()
    r = subprocess.run([*cmd, "--resume"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    res = load_result(out)
    assert np.isfinite(res.logz) and res.attrs["niter"] > 0
    assert json.loads(res.provenance["sampler_json"])["nlive"] == 240
    assert not ckpt.exists()
    j = res.param_names.index("sub1.y")
    assert abs(res.estimates["mean"][j] - 49) < 5 * res.estimates["std"][j]


def test_results_doc_matches_schema():
    from bayeswl.results import schema_markdown

    assert schema_markdown() in (REPO / "docs/results.md").read_text()


def test_dynamic_sampling_evidence():
    space = ModelSpace(_two_mass_model(False))
    like = GaussianLogL([7.0, 4.0], [0.4, 0.4])
    settings = {**SETTINGS, "method": "dynamic", "nlive": 150}
    run = run_nested(like, PriorTransform(space), space.ndim, settings, progress=False)
    assert run.method == "dynamic"
    assert abs(run.logz + np.log(100.0)) < EVIDENCE_SIGMAS * run.logzerr


def test_batched_random_walk_posterior_matches_analytic_gaussian():
    """Lockstep batched rwalk: posterior mean and σ of a Gaussian likelihood in a flat prior."""
    space = ModelSpace(_two_mass_model(False))
    like = GaussianLogL([7.0, 4.0], [0.4, 0.25])
    settings = {**SETTINGS, "nlive": 400, "queue_size": 40, "walks": 25, "dlogz": 0.1}
    seen = []
    like.batch = lambda v, _f=like.batch: seen.append(np.atleast_2d(v).shape[0]) or _f(v)
    run = run_nested(like, PriorTransform(space), space.ndim, settings, progress=False)
    # the walks evaluate the caller's likelihood object (dynesty's deep copy shares it); dynesty
    # counts neither the initial live points nor the proposals left in the queue at the stop
    leftover = settings["queue_size"] * settings["walks"]
    assert run.ncall <= sum(seen) <= run.ncall + settings["nlive"] + leftover
    w = run.weights()
    mean = w @ run.samples
    sd = np.sqrt(w @ (run.samples - mean) ** 2)
    assert np.all(np.abs(mean - like.mu) < 0.15 * like.sigma)
    assert np.all(np.abs(sd / like.sigma - 1) < 0.12)
    again = run_nested(like, PriorTransform(space), space.ndim, settings, progress=False)
    assert np.array_equal(again.samples, run.samples) and again.logz == run.logz


def test_batched_unit_cube_phase_draws_uniformly_above_the_threshold():
    """The batched unit-cube phase returns points uniform in {ln L > ln L*} and counts every
    evaluation: for ln L = −r²/2 about the cube's centre and ln L* = −R²/2, r²/R² of the
    accepted points is uniform on [0, 1] (2-D), and the share of candidates inside is πR²."""
    from dynesty.utils import get_seed_sequence

    from bayeswl.sampling import BatchedUnitCube

    evaluated = []

    class Disc:
        @staticmethod
        def batch(v):
            evaluated.append(-0.5 * np.sum((v - 0.5) ** 2, axis=1))
            return evaluated[-1]

    class Identity:
        @staticmethod
        def batch(u):
            return u

    radius = 0.3
    sampler = BatchedUnitCube(ndim=2, loglike=Disc(), transform=Identity())
    rng = np.random.default_rng(11)
    got = []
    for _ in range(50):
        seeds = get_seed_sequence(rng, 40)
        got += sampler.prepare_sampler(
            loglstar=-0.5 * radius**2, points=[None] * 40, axes=[None] * 40, seeds=seeds
        )
    u = np.array([r.u for r in got])
    r2 = np.sum((u - 0.5) ** 2, axis=1) / radius**2
    assert len(got) == 2000 and np.all(r2 < 1)
    assert stats.kstest(r2, "uniform").pvalue > 0.01
    values = np.concatenate(evaluated)
    assert sum(r.ncalls for r in got) == len(values)
    # the candidates are uniform in the cube: the share inside the disc is its area
    inside = np.mean(values > -0.5 * radius**2)
    assert inside == pytest.approx(np.pi * radius**2, abs=4 * np.sqrt(0.2 / len(values)))


def test_dynamic_posterior_batches_keep_evidence():
    space = ModelSpace(_two_mass_model(True))
    like = GaussianLogL([7.0, 4.0], [0.4, 0.4])
    settings = {**SETTINGS, "method": "dynamic", "nlive": 150, "queue_size": 15,
                "maxbatch": 2, "pfrac": 1.0}  # fmt: skip
    run = run_nested(like, PriorTransform(space), space.ndim, settings, progress=False)
    ev = corrected_evidence(run.logz, run.logzerr, space)
    assert abs(ev["logz"] + np.log(100.0) - np.log(2.0)) < EVIDENCE_SIGMAS * ev["logzerr"]
    # the batches add posterior samples: more effective samples than one nlive-150 run gives
    w = run.weights()
    assert 1.0 / np.sum(w**2) > 1.5 * 150


def test_dynesty_fast_paths_equal_dynestys_and_are_installed_only_during_a_run():
    """bayeswl's scalar ln w, ln Z, H update against dynesty's own (logsumexp) function, at
    nlive 20-2000 shrinkage steps and values from a real run's range; its lazy seed spawn
    against dynesty's eager one (the same seeds, the same state of the generator after);
    dynesty still calls both by those names (else the patch would silently do nothing) and
    gets its own back."""
    import dynesty.sampler
    import dynesty.utils

    from bayeswl.sampling.dynesty_patches import (
        FAST_PATHS,
        get_seed_sequence,
        installed,
        progress_integration,
    )

    rng = np.random.default_rng(3)
    for _ in range(500):
        nlive = int(rng.integers(20, 2000))
        dlogvol = np.log((nlive + 1.0) / nlive)
        logvol = -rng.uniform(0, 60)
        l0 = rng.uniform(-2000, 100)
        args = (l0, l0 + rng.exponential(1.0), l0 + rng.uniform(-5, 5), logvol, dlogvol,
                rng.uniform(0, 40))  # fmt: skip
        ours = progress_integration(*args)
        theirs = dynesty.utils.progress_integration(*args)
        assert ours == pytest.approx(theirs, rel=1e-12, abs=1e-9)
    for n in (1, 2, 20, 37):
        r1, r2 = np.random.default_rng(n), np.random.default_rng(n)
        theirs, ours = dynesty.utils.get_seed_sequence(r1, n), get_seed_sequence(r2, n)
        assert len(ours) == n and r1.integers(2**62) == r2.integers(2**62)
        for i in [*range(n), -1]:
            np.testing.assert_array_equal(ours[i].generate_state(8), theirs[i].generate_state(8))
        assert [a.spawn_key for a in ours] == [b.spawn_key for b in theirs]
        assert [a.spawn_key for a in ours[1:3]] == [b.spawn_key for b in theirs[1:3]]
        with pytest.raises(IndexError):
            ours[n]
    for name in FAST_PATHS:
        assert getattr(dynesty.sampler, name) is getattr(dynesty.utils, name)
    with installed():
        assert dynesty.sampler.progress_integration is progress_integration
        assert dynesty.sampler.get_seed_sequence is get_seed_sequence
    for name in FAST_PATHS:
        assert getattr(dynesty.sampler, name) is getattr(dynesty.utils, name)


def test_patches_are_installed_only_for_the_dynesty_versions_they_were_checked_against(
    monkeypatch,
):
    """A dynesty outside :data:`bayeswl.sampling.dynesty_patches.TESTED` (a release after the
    pin, an unparsable version) runs its own code: nothing is replaced during the block."""
    import dynesty.sampler

    import bayeswl.sampling.dynesty_patches as patches

    assert patches.dynesty_is_tested("3.2.0") and patches.dynesty_is_tested("3.0.1")
    assert not patches.dynesty_is_tested("3.3.0") and not patches.dynesty_is_tested("2.1.4")
    assert not patches.dynesty_is_tested("dev")
    assert patches.dynesty_is_tested()  # the installed one (pyproject pins the same range)
    monkeypatch.setattr(patches, "dynesty_is_tested", lambda *a: False)
    own_fill = dynesty.sampler.Sampler._fill_queue
    with patches.installed():
        assert dynesty.sampler.Sampler._fill_queue is own_fill
        for name in patches.FAST_PATHS:
            assert getattr(dynesty.sampler, name) is getattr(dynesty.utils, name)


@pytest.mark.parametrize("periodic", [(), (0,)], ids=["walls", "periodic"])
def test_queue_starts_drawn_at_once_are_dynestys(monkeypatch, periodic):
    """The start points and ellipsoids of a proposal queue drawn in one pass
    (:func:`bayeswl.sampling.dynesty_patches.draw_starts`) are the ones dynesty's
    ``propose_live`` draws point by point: a two-peak fit (a multi-ellipsoid bound of several
    ellipsoids, bare or in dynesty's periodic bound) gives the same run to the bit with dynesty
    proposing every queue itself; a queue that falls back leaves the generator where it was;
    dynesty's method is back after the run."""
    import dynesty.sampler

    import bayeswl.sampling.dynesty_patches as patches

    class TwoPeaks:
        @staticmethod
        def batch(v):
            v = np.atleast_2d(v)
            a = -0.5 * np.sum(((v - [3.0, 3.0]) / 0.3) ** 2, axis=1)
            b = -0.5 * np.sum(((v - [8.0, 6.0]) / 0.3) ** 2, axis=1)
            return np.logaddexp(a, b)

    space = ModelSpace(_two_mass_model(False))
    settings = {**SETTINGS, "nlive": 200, "queue_size": 20, "dlogz": 0.5, "bound": "multi"}
    used, ells = [], []
    draw = patches.draw_starts

    def counted(sampler, loglstar):
        starts = draw(sampler, loglstar)
        used.append(starts is not None)
        if starts is not None:
            ells.append(len(getattr(sampler.bound, "bound", sampler.bound).ells))
            # forcing the fallback after the draws leaves rstate as it was
            before = sampler.rstate.bit_generator.state
            monkeypatch.setattr(patches, "_CONTAINS_MARGIN", 2.0)
            assert draw(sampler, loglstar) is None
            monkeypatch.setattr(patches, "_CONTAINS_MARGIN", 1e-9)
            assert sampler.rstate.bit_generator.state == before
        return starts

    monkeypatch.setattr(patches, "draw_starts", counted)
    fast = run_nested(
        TwoPeaks(), PriorTransform(space), space.ndim, settings, progress=False, periodic=periodic
    )
    assert sum(used) > 10 and max(ells) >= 2
    assert dynesty.sampler.Sampler._fill_queue is patches._DYNESTY_FILL_QUEUE
    monkeypatch.setattr(patches, "draw_starts", lambda sampler, loglstar: None)
    own = run_nested(
        TwoPeaks(), PriorTransform(space), space.ndim, settings, progress=False, periodic=periodic
    )
    assert np.array_equal(fast.samples_u, own.samples_u) and np.array_equal(fast.logl, own.logl)
    assert fast.ncall == own.ncall and fast.logz == own.logz


def test_prior_cdf_inverts_the_prior_transform():
    """ModelSpace.prior_cdf at transformed unit-cube points returns those points' coordinates
    for every one-dimensional prior (Gaussian, uniform, log-uniform), and leaves out a circle's
    x and y, whose prior is joint."""
    space = ModelSpace(load_model(REPO / "models/nfw_main_sub.yaml"))
    u = np.random.default_rng(4).uniform(size=(50, space.ndim))
    cdf = space.prior_cdf(space.transform(u))
    assert set(cdf) == {"main.x", "main.y", "main.m200", "main.c200", "sub1.m200", "sub1.c200"}
    for name, c in cdf.items():
        assert np.allclose(c, u[:, space.names.index(name)], atol=1e-12)
    lu = LogUniform(1e13, 1e15)
    assert np.allclose(lu.cdf(lu.ppf(np.array([0.1, 0.7]), 1e13, 1e15)), [0.1, 0.7])


def test_periodic_columns_are_full_turns_of_a_declared_period():
    """An ellipse's angle with a uniform prior over a whole number of half turns wraps; over part
    of one, or under another prior, it does not; circular halos have none."""
    base = load_model(REPO / "models/sie_main_sub.yaml").to_dict()
    assert ModelSpace(load_model(REPO / "models/sie_main_sub.yaml")).periodic_columns() == [4]
    for angle, wraps in (("uniform(-90, 270)", True), ("uniform(0, 90)", False),
                         ("log_uniform(1, 181)", False), ("uniform(0, 179.9)", False)):  # fmt: skip
        d = json.loads(json.dumps(base))
        d["halos"]["main"]["angle"] = angle
        assert ModelSpace(model_from_dict(d)).periodic_columns() == ([4] if wraps else []), angle
    assert ModelSpace(load_model(REPO / "models/nfw_main_sub.yaml")).periodic_columns() == []


def test_a_fit_records_its_periodic_parameters_for_readers(make_field, noisefree_fit):
    """The result names the periodic columns the sampler wrapped (so that ``to_arviz`` can
    summarise them circularly): the SIE's angle over its whole half turn, none for NFWs."""
    cat = simulate(make_field(), 0)
    res = fit_catalogue(cat, load_model(REPO / "models/sie_main_sub.yaml"), nlive=20,
                        progress=False, check_truth=False)  # fmt: skip
    assert res.periodic_ranges() == {"main.angle": (0.0, 180.0)}
    assert noisefree_fit.periodic_ranges() == {}


class SeamMode:
    """ln L = κ (cos 2πu₀ − 1) − (u₁ − ½)²/(2·0.05²) on the unit cube (identity transform): a von
    Mises mode on the seam u₀ = 0 ≡ 1 of a periodic coordinate. ln Z = ln(I₀(κ) e^{−κ}) +
    ln(√(2π)·0.05) (the Gaussian is well inside the cube)."""

    kappa, sigma = 40.0, 0.05

    def batch(self, v):
        v = np.atleast_2d(v)
        return (
            self.kappa * (np.cos(2 * np.pi * v[:, 0]) - 1)
            - 0.5 * ((v[:, 1] - 0.5) / self.sigma) ** 2
        )

    def __call__(self, v):
        return float(self.batch(v)[0])

    @staticmethod
    def transform():
        class Identity:
            @staticmethod
            def batch(u):
                return np.atleast_2d(u)

            def __call__(self, u):
                return np.asarray(u, dtype=float)

        return Identity()

    @property
    def logz(self) -> float:
        from scipy.special import i0e

        return float(np.log(i0e(self.kappa)) + np.log(np.sqrt(2 * np.pi) * self.sigma))


@pytest.mark.parametrize("sample", ["rwalk", "unif", "nautilus"])
def test_a_periodic_coordinate_keeps_a_mode_on_its_seam_whole(sample):
    """With ``periodic=[0]`` the batched samplers and nautilus bound and walk across u₀ = 0 ≡ 1:
    ln Z within 3 logzerr of the closed form, half the posterior on each side of the seam and
    the wrapped coordinate's σ the von Mises one, each within 3.5σ of its sampling error from
    the weights' effective sample size. (Without ``periodic``, walks cannot cross the seam and
    the two halves' shares drift apart: 0.563 / 0.437 at this seed's rwalk, 4.4σ.)"""
    like = SeamMode()
    settings = {"nlive": 300, "sample": sample, "walks": 25, "queue_size": 30, "dlogz": 0.05,
                "seed": 5}  # fmt: skip
    if sample == "nautilus":
        from bayeswl.sampling.nautilus_engine import run_nautilus

        settings = {"engine": "nautilus", "nlive": 300, "n_eff": 1500, "seed": 1}
        run = run_nautilus(like, like.transform(), 2, settings, progress=False, periodic=[0])
    else:
        run = run_nested(like, like.transform(), 2, settings, progress=False, periodic=[0])
    assert abs(run.logz - like.logz) < EVIDENCE_SIGMAS * run.logzerr
    w = run.weights()
    ess = 1.0 / np.sum(w * w)
    u0 = run.samples[:, 0]
    assert np.all((u0 >= 0) & (u0 < 1))
    assert abs(w[u0 < 0.5].sum() - 0.5) < 3.5 * np.sqrt(0.25 / ess)
    wrapped = np.mod(u0 + 0.5, 1.0) - 0.5
    sd_vm = stats.vonmises(kappa=like.kappa, scale=1 / (2 * np.pi)).std()
    assert abs(np.sqrt(w @ wrapped**2) / sd_vm - 1) < 3.5 * np.sqrt(1 / (2 * ess))


def test_the_ml_polish_steps_over_a_periodic_seam():
    """A maximum just past the seam (u₀ = 0.002) from samples whose best lie on the other side
    (u₀ ≈ 0.997): with the coordinate periodic the polish reaches the maximum (ln L = 0 there,
    u₀ = 0.002 to 1e-5); treated as a wall it cannot."""
    from bayeswl.polish import polish_maximum

    centre = np.array([0.002, 0.5])

    def loglike(v):
        d = np.mod(v[:, 0] - centre[0] + 0.5, 1.0) - 0.5
        return -0.5 * (d / 0.01) ** 2 - 0.5 * ((v[:, 1] - centre[1]) / 0.05) ** 2

    rng = np.random.default_rng(9)
    u = np.column_stack([np.mod(centre[0] + rng.normal(0, 0.01, 400), 1.0),
                         centre[1] + rng.normal(0, 0.05, 400)])  # fmt: skip
    u = u[loglike(u) < -0.5]  # the best samples are the three below the seam
    u[:3] = [[0.998, 0.5], [0.997, 0.5], [0.996, 0.5]]
    logl = loglike(u)
    weights = np.full(len(u), 1.0 / len(u))
    wrapped = polish_maximum(loglike, lambda x: x, u, logl, weights, periodic=[0])
    assert wrapped.logl > -1e-6
    assert abs(np.mod(wrapped.theta[0] - centre[0] + 0.5, 1.0) - 0.5) < 1e-5
    walled = polish_maximum(loglike, lambda x: x, u, logl, weights)
    assert walled.logl < -0.01
