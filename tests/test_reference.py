"""The reference-posterior tools: the comparison of two posteriors and the importance-sampled
reference, against targets whose moments and evidence are known in closed form."""

import numpy as np
import pytest
from scipy import stats

from bayeswl.analysis.reference import compare_to_reference, importance_reference, weighted_ks

MU = np.array([0.45, 0.6])
SD = np.array([0.04, 0.015])
RHO = 0.85
COV = np.array([[SD[0] ** 2, RHO * SD[0] * SD[1]], [RHO * SD[0] * SD[1], SD[1] ** 2]])
#: ln ∫ exp(-½ dᵀ C⁻¹ d) du over the cube (the Gaussian lies well inside it)
LOG_Z = float(np.log(2 * np.pi * np.sqrt(np.linalg.det(COV))))


def _log_target(u: np.ndarray) -> np.ndarray:
    d = u - MU
    return -0.5 * np.einsum("ki,ij,kj->k", d, np.linalg.inv(COV), d)


def _moments(ref):
    w = ref.weights
    mean = w @ ref.u
    return mean, np.sqrt(w @ (ref.u - mean) ** 2), np.sum(w * (ref.u[:, 0] - mean[0])
                                                       * (ref.u[:, 1] - mean[1]))  # fmt: skip


@pytest.mark.parametrize("shrink", [0.6, 1.0, 1.3])
def test_importance_reference_restores_a_posterior_too_narrow_or_too_wide(shrink):
    """Built from a sample whose σ is 0.6×, 1× or 1.3× the target's, the re-weighted posterior
    has the target's mean, σ and correlation, and ln Z is the closed form's."""
    rng = np.random.default_rng(3)
    start = rng.multivariate_normal(MU, shrink**2 * COV, 4000)
    ref = importance_reference(_log_target, start, np.full(4000, 1 / 4000), rng, n_draws=40_000)
    mean, sd, c12 = _moments(ref)
    assert ref.khat < 0.7
    assert ref.ess > 5_000
    # errors of a weighted mean / σ with ESS > 5000: ~1.4% of σ and ~1% in σ
    np.testing.assert_allclose((mean - MU) / SD, 0.0, atol=0.06)
    np.testing.assert_allclose(sd / SD, 1.0, atol=0.04)
    assert c12 / (sd[0] * sd[1]) == pytest.approx(RHO, abs=0.02)
    assert ref.log_z == pytest.approx(LOG_Z, abs=0.03)


def test_importance_reference_flags_a_mode_its_proposal_never_saw():
    """Two equal narrow modes, the proposal built from one: the weights cannot be trusted and
    the Pareto k says so (the defensive uniform share finds the second mode only rarely)."""
    other = np.array([0.2, 0.25])

    def two_modes(u):
        return np.logaddexp(_log_target(u), _log_target(u - other + MU))

    rng = np.random.default_rng(5)
    start = rng.multivariate_normal(MU, COV, 4000)
    ref = importance_reference(two_modes, start, np.full(4000, 1 / 4000), rng, n_draws=20_000)
    assert ref.khat > 0.7


def test_weighted_ks_is_scipys_for_equal_weights_and_the_comparison_sees_a_narrow_posterior():
    rng = np.random.default_rng(8)
    a, b = rng.normal(0, 1, 3000), rng.normal(0.1, 1, 2000)
    ks = weighted_ks(a, np.full(3000, 1 / 3000), b, np.full(2000, 1 / 2000))
    assert ks == pytest.approx(stats.ks_2samp(a, b).statistic, abs=1e-12)
    narrow = rng.normal(0, 0.9, (20_000, 1))  # σ of the ratio's estimate ~0.006
    ref = rng.normal(0, 1.0, (20_000, 1))
    w = np.full(20_000, 1 / 20_000)
    out = compare_to_reference(["x"], narrow, w, ref, w)["x"]
    assert out["sigma_ratio"] == pytest.approx(0.9, abs=0.03)
    assert out["ks"] < 0.06
