"""Analysis: bias fits on synthetic δ(m), the forecast closed form, offsets, a rendered report."""

import json
import math

import numpy as np
import pytest

from bayeswl.analysis.bias import combine_configs, fit_bias_models, mean_and_error
from bayeswl.analysis.calibration import coverage
from bayeswl.analysis.forecast import clusters_needed, error_in_mean
from bayeswl.analysis.offsets import halo_offsets, radial_tangential, radial_unit_vectors

from .conftest import REPO

MASSES = np.arange(1.0, 8.01, 0.5)  # 1e14 M_sun


def _synthetic(a, b, err, seed):
    rng = np.random.default_rng(seed)
    e = np.full(MASSES.size, err)
    return a + b * (MASSES - MASSES.mean()) + rng.normal(0, e), e


def test_constant_bias_recovered_and_preferred():
    n_ok = 0
    for seed in range(20):
        y, e = _synthetic(0.27, 0.0, 0.14, seed)
        f = fit_bias_models(MASSES, y, e)
        assert abs(f["constant"]["a"] - 0.27) < 4 * f["constant"]["a_err"]
        n_ok += f["preferred"] == "constant"
    assert n_ok >= 18  # Occam's razor prefers the constant for (nearly) every noise draw


def test_slope_recovered_and_preferred():
    y, e = _synthetic(0.3, 0.4, 0.1, 3)
    f = fit_bias_models(MASSES, y, e)
    lin = f["linear"]
    assert abs(lin["b"] - 0.4) < 3 * lin["b_err"]
    assert abs(lin["a"] - (0.3 + 0.4 * (lin["pivot"] - MASSES.mean()))) < 3 * lin["a_err"]
    assert f["preferred"] == "linear" and f["p_value_slope"] < 1e-6
    # the weighted constant fit is the inverse-variance mean, with the textbook error
    assert f["constant"]["a"] == pytest.approx(np.mean(y))
    assert f["constant"]["a_err"] == pytest.approx(0.1 / math.sqrt(MASSES.size))


def test_combination_over_configurations():
    m, e, n = mean_and_error([1.0, 2.0, 3.0, 4.0])
    assert (m, n) == (2.5, 4) and e == pytest.approx(np.std([1, 2, 3, 4], ddof=1) / 2)
    c = combine_configs([1.0, 3.0], [1.0, 0.5])
    assert c["plain"] == 2.0 and c["plain_err"] == pytest.approx(math.sqrt(1.25) / 2)
    assert c["weighted"] == pytest.approx((1 * 1 + 3 * 4) / 5)
    assert c["weighted_err"] == pytest.approx(1 / math.sqrt(5))


def test_forecast_closed_form():
    n = np.arange(1, 201)
    sigma = 3.0
    assert np.allclose(error_in_mean(sigma, n), math.sqrt(9 + 0.49) / np.sqrt(n))
    # 3σ detection of 2″: N ≥ 9 (σ² + 0.7²) / 4
    assert clusters_needed(sigma, 2.0) == math.ceil(9 * 9.49 / 4)
    assert error_in_mean(sigma, clusters_needed(sigma, 2.0)) <= 2.0 / 3
    assert error_in_mean(sigma, clusters_needed(sigma, 2.0) - 1) > 2.0 / 3


def test_weighted_mean_std_is_numpys_weighted_moments():
    """The one weighted-moment helper (estimates, offsets, bulleticity, benchmarks) against
    numpy's own weighted average and covariance, for 1-D and 2-D samples."""
    from bayeswl.estimators import normalised_weights, weighted_mean_std

    rng = np.random.default_rng(5)
    x = rng.normal(size=(500, 3)) * [1.0, 20.0, 1e14] + [0.0, 5.0, 3e14]
    w = normalised_weights(rng.normal(size=500))
    mean, std = weighted_mean_std(x, w)
    assert mean == pytest.approx(np.average(x, axis=0, weights=w), rel=1e-12)
    var = np.diag(np.cov(x, rowvar=False, aweights=w, bias=True))
    assert std == pytest.approx(np.sqrt(var), rel=1e-10)
    m1, s1 = weighted_mean_std(x[:, 1], w)
    assert (m1, s1) == pytest.approx((mean[1], std[1]), rel=1e-12)
    assert weighted_mean_std(np.full(4, 2.5), np.full(4, 0.25))[1] == 0.0  # no sqrt of -0


def test_a_periodic_angle_is_summarised_about_its_circular_mean():
    """Draws of a von Mises angle of period 180° centred at 2° (σ ≈ 5°) in [0, 180): with the
    column declared periodic the mean is the circular mean (2° within its error), the σ and
    the 95% interval those of the distribution (scipy's von Mises: σ, 2.5% and 97.5% points,
    the interval reaching below 0°), the median and the ML point in [0, 180); undeclared, the
    mean falls near 90° (what the linear summary gives); other columns are untouched."""
    from scipy import stats

    from bayeswl.estimators import estimates

    kappa = 1.0 / np.deg2rad(2 * 5.0) ** 2  # σ of the doubled angle 10°
    vm = stats.vonmises(kappa=kappa, loc=np.deg2rad(4.0))  # the doubled angle, radians
    rng = np.random.default_rng(8)
    angle = np.mod(np.rad2deg(vm.rvs(size=40_000, random_state=rng)) / 2, 180.0)
    other = rng.normal(3.0, 1.0, angle.size)
    samples = np.column_stack([other, angle])
    logwt = np.zeros(angle.size)
    logl = -0.5 * ((np.mod(angle - 2 + 90, 180) - 90) / 5) ** 2
    circ = estimates(samples, logwt, logl, np.zeros(angle.size), {1: (0.0, 180.0)})
    lin = estimates(samples, logwt, logl, np.zeros(angle.size))
    sd = np.rad2deg(vm.std()) / 2
    assert circ["mean"][1] == pytest.approx(2.0, abs=4 * sd / np.sqrt(angle.size))
    assert circ["std"][1] == pytest.approx(sd, rel=0.02)
    lo, hi = np.rad2deg(vm.ppf([0.025, 0.975])) / 2
    assert circ["ci95"][1] == pytest.approx([lo, hi], abs=0.3)
    assert circ["ci95"][1][0] < 0.0
    assert 0.0 <= circ["median"][1] < 180.0 and 0.0 <= circ["ml"][1] < 180.0
    assert 60.0 < lin["mean"][1] < 120.0
    for key in ("mean", "std", "median", "ml", "map"):
        assert circ[key][0] == lin[key][0]
    assert np.array_equal(circ["ci95"][0], lin["ci95"][0])


def test_arviz_summarises_a_periodic_angle_about_its_circular_mean():
    """The same von Mises angle on the 0°/180° seam as a result file's posterior: arviz's own
    summary of ``to_arviz`` gives the circular mean (2° within its error) and scipy's σ when
    the result declares the angle periodic, and the linear mean near 90° of a file that
    does not (written before ``periodic_json``); the other column is the same either way."""
    import arviz as az
    from scipy import stats

    from bayeswl.results import FitResult

    kappa = 1.0 / np.deg2rad(2 * 5.0) ** 2
    vm = stats.vonmises(kappa=kappa, loc=np.deg2rad(4.0))
    rng = np.random.default_rng(9)
    angle = np.mod(np.rad2deg(vm.rvs(size=20_000, random_state=rng)) / 2, 180.0)
    params = np.column_stack([rng.normal(3.0, 1.0, angle.size), angle])
    n = angle.size

    def result(attrs):
        samples = {"params": params, "logwt": np.zeros(n), "logl": np.zeros(n)}
        return FitResult(attrs={"logz": 0.0, "logzerr": 0.1, **attrs},
                         param_names=["main.x", "main.angle"], samples=samples,
                         estimates={}, truth=np.array([3.0, 2.0]))  # fmt: skip

    circ = result({"periodic_json": json.dumps({"main.angle": [0.0, 180.0]})})
    assert circ.periodic_ranges() == {"main.angle": (0.0, 180.0)}
    s_circ = az.summary(circ.to_arviz(seed=0), kind="stats")
    s_lin = az.summary(result({}).to_arviz(seed=0), kind="stats")
    sd = np.rad2deg(vm.std()) / 2
    assert float(s_circ.loc["main.angle", "mean"]) == pytest.approx(2.0, abs=4 * sd / np.sqrt(n))
    assert float(s_circ.loc["main.angle", "sd"]) == pytest.approx(sd, rel=0.03)
    assert 60.0 < float(s_lin.loc["main.angle", "mean"]) < 120.0
    assert float(s_circ.loc["main.x", "mean"]) == float(s_lin.loc["main.x", "mean"])


def test_radial_tangential_conventions():
    truth = {"main": {"x": 0.0, "y": 0.0}, "sub1": {"x": 0.0, "y": 49.0}}
    er = radial_unit_vectors(truth)
    assert np.allclose(er["sub1"], [0, 1]) and np.allclose(er["main"], [0, 1])
    # sub-halo measured 1″ further north (away) and 2″ west (x: −2 is +t for ê_t = (−1, 0))
    off = halo_offsets(
        {"ml": {"sub1.x": -2.0, "sub1.y": 50.0, "main.x": 0.0, "main.y": -1.0}}, truth
    )
    assert off["sub1"]["ml"] == {"radial": 1.0, "tangential": 2.0}
    assert off["main"]["ml"]["radial"] == -1.0  # towards the south: away from the sub-halo
    r, t = radial_tangential(1.0, 0.0, np.array([1.0, 0.0]))
    assert (r, t) == (1.0, 0.0)


def test_coverage_binomial():
    """The 1σ Wilson score interval: centre (k + z²/2)/(n + z²), half-width
    z √(k(n − k)/n + z²/4)/(n + z²) with z = 1; non-zero at 0/n and n/n."""
    for k, n in ((68, 100), (0, 40), (40, 40)):
        c = coverage([True] * k + [False] * (n - k))
        half = math.sqrt(k * (n - k) / n + 0.25) / (n + 1)
        assert c["fraction"] == k / n and c["n"] == n
        assert c["error"] == pytest.approx(half, rel=1e-5)
        assert (c["lower"] + c["upper"]) / 2 == pytest.approx((k + 0.5) / (n + 1), rel=1e-5)


TINY = f"""
name: tiny_report
seed: 21
field: {REPO}/runs/fields/baseline.yaml
field_overrides:
  galaxies: {{field_size: 120}}
configs: {{circular: {{}}}}
masses: [3.0e14, 5.5e14, 8.0e14]
mass_ratio: 0.3
realisations: 2
models: [{REPO}/models/nfw_main_sub.yaml, {REPO}/models/nfw_main.yaml]
sampler: {{nlive: 20, walks: 25}}  # rendering, not calibration: the cheap walk
"""


@pytest.fixture(scope="module")
def tiny_report(tmp_path_factory):
    from bayeswl.batch.driver import run_batch
    from bayeswl.batch.runspec import load_run
    from bayeswl.report.render import build_report

    d = tmp_path_factory.mktemp("rep")
    (d / "run.yaml").write_text(TINY)
    run_batch(load_run(d / "run.yaml"), d / "out", workers=1, progress=False)
    paths = build_report(d / "out", d / "report")
    return d / "report", paths


def test_report_renders_with_valid_pngs(tiny_report):
    import matplotlib.image as mpimg

    out, paths = tiny_report
    rep = json.loads(paths["json"].read_text())
    assert set(rep["figures"]) >= {
        "delta_ml",
        "delta_mean",
        "estimators",
        "posterior_positions",
        "corner",
        "bayes_factors",
        "forecast",
    }
    for name in rep["figures"].values():
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        img = mpimg.imread(out / name)
        assert img.shape[0] > 100 and img.shape[1] > 100
        assert (
            f"({name})" in paths["md"].read_text() and f"src='{name}'" in paths["html"].read_text()
        )


def test_report_json_validates_against_schema(tiny_report):
    import jsonschema

    from bayeswl.report.render import SCHEMA_PATH

    _, paths = tiny_report
    rep = json.loads(paths["json"].read_text())
    jsonschema.validate(rep, json.loads(SCHEMA_PATH.read_text()))
    a = rep["analysis"]
    assert a["n_tasks"] == 12 and a["x_axis"] == "mass" and a["primary_model"] == "nfw_main_sub"
    assert a["profile_comparison"]["nfw_main"]["kind"] == "sub-halo vs none"
    assert len(a["delta"]["sub1"]["ml"]["radial"]) == 3
    # the report's δ is the plain mean of the per-task offsets (one configuration here)
    assert "bias_fits" in a and a["bias_fits"]["sub1"]["ml"]["radial"]["n_points"] == 3


def test_report_counts_polish_convergence_from_result_files(tiny_report):
    import h5py

    from bayeswl.analysis.study_numbers import polish_summary
    from bayeswl.report.sections import _polish_sentence

    out, paths = tiny_report
    flags = []
    for f in sorted((out.parent / "out" / "results").rglob("*.h5")):
        with h5py.File(f, "r") as h:
            flags.append(bool(h.attrs["polish_converged"]))
    pol = json.loads(paths["json"].read_text())["analysis"]["polish"]
    assert len(flags) == 12 and pol["recorded"] == 12 and pol["not_recorded"] == 0
    assert pol["converged"] == sum(flags)
    assert f"converged in {sum(flags)} of 12 fits" in paths["md"].read_text()
    # a file that predates the flag, and two fits that did not converge
    rows = [{"key": "c/m/a/r1", "polish_converged": True}, {"key": "c/m/a/r2"},
            {"key": "c/m/a/r3", "polish_converged": False},
            {"key": "c/m/a/r0", "polish_converged": False}]  # fmt: skip
    pol = polish_summary(rows, listed=1)
    assert pol == {"recorded": 3, "converged": 1, "not_recorded": 1,
                   "not_converged_keys": ["c/m/a/r0"]}  # fmt: skip
    sentence = _polish_sentence(pol)
    assert "converged in 1 of 3 fits (1 older" in sentence
    assert "not in c/m/a/r0 and 1 more" in sentence


def test_compare_run_directory(tiny_report):
    from bayeswl.summary import compare_paths

    out, _ = tiny_report
    c = compare_paths([str(out.parent / "out")], models=["nfw_main_sub", "nfw_main"])
    assert c["n"] == 6 and all("ln_B" in p for p in c["pairs"])


def test_study_dataset_matches_the_result_files(tiny_report):
    """study.nc: every task's offsets as the result files give them, computed here directly."""
    import xarray as xr

    from bayeswl.batch.store import RunStore
    from bayeswl.results import load_result

    out, paths = tiny_report
    rep = json.loads(paths["json"].read_text())
    ds = xr.open_datatree(out / rep["dataset"], engine="h5netcdf").to_dataset()
    store = RunStore(out.parent / "out")
    keys = store.done_keys()
    assert int(np.isfinite(ds.logz).sum()) == len(keys) == 12
    for key in keys:
        config, _, model, real = key.split("/")
        res = load_result(store.result_path(key))
        truth = res.truth_fields()
        if "sub1.x" not in res.param_names:
            continue
        # ê_r of the sub-halo: from the main halo's true centre to the sub-halo's
        d = np.array(
            [truth["sub1"]["x"] - truth["main"]["x"], truth["sub1"]["y"] - truth["main"]["y"]]
        )
        er = d / np.hypot(*d)
        dx = res.estimate("sub1.x", "ml") - truth["sub1"]["x"]
        dy = res.estimate("sub1.y", "ml") - truth["sub1"]["y"]
        mass = float(res.provenance["main_mass"])
        got = ds.offset.sel(config=config, mass=mass, model=model, realisation=int(real[1:]),
                            halo="sub1", estimator="ml")  # fmt: skip
        assert float(got.sel(direction="radial")) == pytest.approx(
            dx * er[0] + dy * er[1], abs=1e-9
        )
        assert float(got.sel(direction="tangential")) == pytest.approx(
            -dx * er[1] + dy * er[0], abs=1e-9
        )
        assert float(ds.logz.sel(config=config, mass=mass, model=model,
                                 realisation=int(real[1:]))) == pytest.approx(res.logz)  # fmt: skip


def test_report_per_configuration_and_weighting(tiny_report):
    """Per-configuration δ = the mean over realisations; with 2 realisations (< 10) the
    combined δ is the plain mean, not an inverse-variance one; settings and PDFs are there."""
    import xarray as xr

    out, paths = tiny_report
    rep = json.loads(paths["json"].read_text())
    ds = xr.open_datatree(out / "study.nc", engine="h5netcdf").to_dataset()
    for p in rep["analysis"]["delta"]["sub1"]["ml"]["radial"]:
        vals = ds.offset.sel(mass=p["x"], model="nfw_main_sub", halo="sub1", estimator="ml",
                             direction="radial").values.ravel()  # fmt: skip
        assert p["per_config"]["circular"]["mean"] == pytest.approx(np.nanmean(vals), abs=1e-12)
        assert p["per_config"]["circular"]["err"] == pytest.approx(
            np.nanstd(vals, ddof=1) / np.sqrt(2)
        )
        assert p["weighting"].startswith("plain") and p["weighted"] == p["plain"]
    settings = dict(rep["settings"])
    assert "form exact" in settings["nfw_main_sub: likelihood"]
    assert "nlive 20" in settings["nfw_main_sub: sampler (dynesty)"]
    assert "2 per configuration and mass" in settings["realisations"]
    assert "Settings" in paths["md"].read_text()
    for name in rep["figures"].values():
        assert (out / name).with_suffix(".pdf").read_bytes()[:5] == b"%PDF-"


def test_combine_configs_weights_and_agreement():
    from scipy import stats

    from bayeswl.analysis.bias import MIN_REALISATIONS_FOR_WEIGHTS, combine_configs

    m, e = [0.0, 1.0, 5.0], [0.5, 0.5, 1.0]
    c = combine_configs(m, e, [MIN_REALISATIONS_FOR_WEIGHTS] * 3)
    w = 1 / np.array(e) ** 2
    mw = np.sum(w * m) / w.sum()
    assert c["weighted"] == pytest.approx(mw) and c["weighting"] == "inverse variance"
    chi2 = float(np.sum(w * (np.array(m) - mw) ** 2))
    assert c["agreement_chi2"] == pytest.approx(chi2) and c["agreement_dof"] == 2
    assert c["agreement_p"] == pytest.approx(stats.chi2.sf(chi2, 2))
    few = combine_configs(m, e, [3, 30, 30])
    assert few["weighted"] == few["plain"] == pytest.approx(2.0)
    assert few["weighted_err"] == pytest.approx(np.sqrt(0.25 + 0.25 + 1.0) / 3)


def test_report_warns_when_configurations_disagree():
    """A configuration 6σ off the others (chi2 ≈ 27 for 3 dof, p ≈ 6e-6) is named in a warning;
    configurations that agree within their errors are not."""
    from bayeswl.analysis.study_numbers import disagreeing_configurations
    from bayeswl.report.sections import _delta_section

    def cell(x, means):
        per = {f"cfg{i}": {"mean": m, "err": 0.5, "n": 30} for i, m in enumerate(means)}
        comb = combine_configs(means, [0.5] * len(means), [30] * len(means))
        return {"x": x, "halo_mass": 8e13, "n": 120, "per_config": per, **comb}

    bad, good = cell(8e14, [0.0, 0.1, -0.1, 3.0]), cell(4e14, [0.0, 0.3, -0.2, 0.4])
    assert bad["agreement_p"] < 1e-4 and good["agreement_p"] > 0.3
    delta = {"sub1": {"ml": {"radial": [good, bad], "tangential": [good, good]}}}
    flagged = disagreeing_configurations(delta, ["sub1"])
    assert [(f["direction"], f["x"]) for f in flagged] == [("radial", 8e14)]
    a = {"halos": ["sub1"], "x_axis": "mass", "delta": delta, "disagreeing_configurations": flagged}
    text = " ".join(str(p) for _, p in _delta_section(a, {}, {}, None))
    assert "WARNING: the configurations disagree" in text and "cfg3 +3.00 ± 0.50" in text
