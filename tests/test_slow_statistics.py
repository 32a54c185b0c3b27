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
    from bayeswl.analysis.study import analyse, collect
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
