"""Slow statistical checks (``pytest -m slow``): calibration and bias over many realisations.

Not in the default suite: each needs tens of fits. Run them before a release or after changing
the likelihood, the priors or the sampler settings.
"""

import math

import numpy as np
import pytest

from .conftest import REPO

pytestmark = pytest.mark.slow

N_REAL = 40


@pytest.fixture(scope="module")
def baseline_study(tmp_path_factory):
    """40 noisy baseline realisations fitted with the shipped model and settings."""
    from bayeswl.analysis.study_numbers import analyse, collect
    from bayeswl.batch.driver import run_batch
    from bayeswl.batch.runspec import load_run
    from bayeswl.batch.store import RunStore

    d = tmp_path_factory.mktemp("slow")
    (d / "run.yaml").write_text(f"""
name: slow_baseline
seed: 77
field: {REPO}/runs/fields/baseline.yaml
configs: {{circular: {{}}}}
masses: [8.0e14]
realisations: {N_REAL}
models: [{REPO}/models/nfw_main_sub.yaml]
""")
    run_batch(load_run(d / "run.yaml"), d / "out", progress=False)
    return analyse(collect(RunStore(d / "out")), d / "out")


def test_credible_intervals_are_calibrated(baseline_study):
    """Truth inside the 68% (95%) interval of each position component in 68% (95%) of
    realisations, within 3 binomial standard deviations."""
    for halo in ("main", "sub1"):
        for comp in ("radial", "tangential"):
            c = baseline_study["calibration"][halo][comp]
            for level, p in (("68", 0.68), ("95", 0.95)):
                tol = 3 * math.sqrt(p * (1 - p) / N_REAL)
                assert abs(c[level]["fraction"] - p) < tol, (halo, comp, level, c[level])


def test_no_position_bias_with_intrinsic_shapes_only(baseline_study):
    """The paper's Fig. 3: no significant bias of the ML positions (|δ| < 3 errors)."""
    for halo in ("main", "sub1"):
        for comp in ("radial", "tangential"):
            s = baseline_study["estimators"][halo]["ml"][comp]
            assert abs(s["bias"]) < 3 * s["bias_err"], (halo, comp, s)
    assert np.isfinite(baseline_study["estimators"]["sub1"]["ml"]["radial"]["scatter"])


N_SBC = 40


@pytest.fixture(scope="module")
def sbc_study(tmp_path_factory):
    """A small simulation-based calibration: an SIS whose position and mass are drawn from the
    fitted prior in each of 40 realisations (the calibration machinery of the batch layer)."""
    from bayeswl.analysis.study_numbers import analyse, collect
    from bayeswl.batch.driver import run_batch
    from bayeswl.batch.runspec import load_run
    from bayeswl.batch.store import RunStore

    d = tmp_path_factory.mktemp("sbc")
    (d / "model.yaml").write_text("""
name: sis_sbc
halos:
  h: {profile: sis, x: gaussian(0, 3), y: gaussian(0, 3), m200: uniform(3e14, 1.5e15)}
sampler: {nlive: 150, seed: 1}
""")
    (d / "run.yaml").write_text(f"""
name: slow_sbc
seed: 91
field: {REPO}/runs/fields/baseline.yaml
field_overrides: {{galaxies: {{density: 40}}}}
calibration: {{truths: prior}}
configs: {{sis: {{}}}}
realisations: {N_SBC}
models: [{d}/model.yaml]
""")
    run_batch(load_run(d / "run.yaml"), d / "out", progress=False)
    return analyse(collect(RunStore(d / "out")), d / "out")["sbc"]


def test_simulation_based_calibration(sbc_study):
    """Posterior CDF at the truth uniform (KS p > 0.001) and 50/68/95% coverage within 3
    binomial standard deviations, for every parameter of the exact-likelihood fit."""
    assert sbc_study["prior_draws"]
    for name, s in sbc_study["parameters"].items():
        assert s["n"] == N_SBC
        assert s["ks_uniform_p"] > 1e-3, (name, s)
        for level in ("coverage_50", "coverage_68", "coverage_95"):
            assert abs(s[level]["pull"]) < 3, (name, level, s[level])


@pytest.mark.parametrize(
    "run_file",
    [
        "sbc_nfw_main_sub.yaml",
        "sbc_enfw_main_sub.yaml",
        "sbc_nfw_main_two_subs.yaml",
        "sbc_sie_main_sub.yaml",
    ],
)
def test_likelihood_is_the_simulators_density(run_file):
    """Sampler-free: the posterior of each one-dimensional-prior parameter with all others at
    their (prior-drawn) truths, on a grid, ranks the truth uniformly (KS p > 0.001) and its
    50/68/95% intervals cover within 3 binomial σ, over 40 realisations of the calibration run
    (most of them strong-lensing clusters): the likelihood is the density the simulator draws
    the shapes from, for the NFW, PE-NFW, SIE and SIS profiles of the four models."""
    import sys

    from bayeswl.analysis.calibration import sbc_summary

    sys.path.insert(0, str(REPO / "benchmarks"))
    from sbc_diagnostics import conditional_pits

    for name, p in conditional_pits(str(REPO / "runs" / run_file), 40).items():
        s = sbc_summary(p)
        assert s["ks_uniform_p"] > 1e-3, (run_file, name, s)
        for level in ("coverage_50", "coverage_68", "coverage_95"):
            assert abs(s[level]["pull"]) < 3, (run_file, name, level, s[level])


def test_noisy_likelihood_ratio_against_the_noise_free_control():
    """Sampler-free, on realistic catalogues (runs/sbc_nfw_noise_pz_paper_range.yaml: noise 0.05,
    Smail p(z), |e| >= 1 kept): over its first 16 realisations 2[ln L(max) − ln L(truth)] of the
    noise-convolved likelihood has a mean within 2.5 of its noise-free control on the same
    truths (docs/history/calibration-log.md, 60 realisations: 9.72 against 9.61; the old
    source-plane treatment 13.52), and no catalogue beyond χ²₈'s 99.9% point (26.1)."""
    import sys

    from scipy import stats

    sys.path.insert(0, str(REPO / "benchmarks"))
    from sbc_diagnostics import _wilks_one

    noisy = str(REPO / "runs/sbc_nfw_noise_pz_paper_range.yaml")
    control = str(REPO / "runs/sbc_nfw_paper_range.yaml")
    new = np.array([_wilks_one((noisy, k, False)) for k in range(16)])
    ref = np.array([_wilks_one((control, k, False)) for k in range(16)])
    assert new.max() < stats.chi2(8).ppf(0.999)
    assert new.mean() < ref.mean() + 2.5, (new.mean(), ref.mean())


def test_shipped_posteriors_agree_with_their_importance_sampled_reference(tmp_path):
    """The shipped NFW + NFW settings on the paper's mass range (runs/sbc_nfw_paper_range.yaml,
    its first 8 realisations): re-weighted by importance sampling from a widened, heavy-tailed
    proposal (benchmarks/sbc_diagnostics.py importance), each fit with reliable weights (Pareto
    k < 0.7) has σ(fit)/σ(reference) within 0.8–1.25 in every parameter, and the median over
    fits and parameters within 0.95–1.05 (docs/history/calibration-log.md, 550 fits: median
    0.99–1.01 per parameter, 10–90% 0.91–1.10)."""
    import sys

    from bayeswl.batch.driver import run_batch
    from bayeswl.batch.runspec import load_run

    sys.path.insert(0, str(REPO / "benchmarks"))
    from sbc_diagnostics import _importance_one

    run_file = str(REPO / "runs/sbc_nfw_paper_range.yaml")
    run_batch(load_run(run_file).shrink(realisations=8), tmp_path, progress=False)
    rows = [_importance_one((run_file, str(tmp_path), k, 20_000)) for k in range(8)]
    good = [r for r in rows if r["khat"] < 0.7]
    assert len(good) >= 5, [r["khat"] for r in rows]
    ratios = np.array([r["sigma_ratio"] for r in good])
    assert np.all((ratios > 0.8) & (ratios < 1.25)), ratios
    assert 0.95 < np.median(ratios) < 1.05, np.median(ratios)


def test_shipped_sampler_recovers_a_closed_form_posterior():
    """The sampler alone (benchmarks/sampler_sbc.py): 24 fits of the 8-parameter Gaussian
    problem shaped like the paper-range NFW + NFW fits, whose posterior is known in closed
    form. With the shipped settings the sampled σ is the exact σ within 1.5% on average in
    every parameter (300 fits, seed 1: 0.995–0.998, rms 2.3% a fit; docs/calibration.md) and
    the posterior means are the exact ones within 0.1 σ."""
    import sys

    sys.path.insert(0, str(REPO / "benchmarks"))
    from sampler_sbc import one_fit

    rows = [one_fit((11, k, {})) for k in range(24)]
    ratio = np.array([r["sd_ratio"] for r in rows])
    shift = np.array([r["shift"] for r in rows])
    assert np.all(np.abs(ratio.mean(axis=0) - 1) < 0.015)
    assert np.all(np.abs(shift.mean(axis=0)) < 0.1)
