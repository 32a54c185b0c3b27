"""The information equality per galaxy (bayeswl.analysis.information) and the selection of noisy
ε shapes by |ε_obs| < 1 (bayeswl.epsilon_selection): a likelihood that is the density its
simulator draws from has a score of mean 0 whose variance is minus the mean curvature."""

import numpy as np
import pytest

from bayeswl import epsilon_selection as es
from bayeswl.analysis.information import information_check
from bayeswl.config import ContaminantSpec, GalaxySpec
from bayeswl.simulate import observed_shapes, realisation_rngs

CHI = GalaxySpec(sigma_int=0.3)
NO_NOISE = ContaminantSpec()
EPS = GalaxySpec(sigma_int=0.26, ellipticity="epsilon")
NOISE = ContaminantSpec(pixel_noise=0.05, noise_form="gaussian")


def _assert_equality(r, tol):
    """Mean score 0 and E[s² + H] = 0 within 4.5 standard errors, where those errors resolve a
    relative curvature error of ``tol`` (a test that can fail)."""
    assert np.all(np.abs(r.score) < 4.5 * r.score_se)
    assert np.all(np.abs(r.excess) < 4.5 * r.excess_se)
    assert np.all(r.excess_se / r.fisher_curvature < tol / 4.5)


@pytest.mark.parametrize(("kappa", "gabs"), [(0.3, 0.2), (0.5, 0.47), (0.6, 0.5)])
def test_noise_free_chi_density_is_the_simulators(kappa, gabs):
    """Outside, next to and inside a critical curve (|g| 0.29, 0.94, 1.25): the exact χ
    density's score has mean 0 and E[s²] = E[−H] in the lens strength and the shear angle."""
    r = information_check(None, kappa, gabs * np.exp(0.7j), CHI, NO_NOISE, sigma_int=0.3,
                          draws=100_000, seed=3)  # fmt: skip
    _assert_equality(r, 0.03)


def test_next_to_a_critical_curve_the_default_step_resolves_the_density():
    """At |g| = 0.9995 (a galaxy 5e-4 from an isothermal halo's Einstein ring) the χ density is
    still the simulator's, seen with the default step (a hundredth of the distance to the
    curve); a fixed step of 1e-4, a fifth of that distance, breaks the second difference and
    the check reads a false failure (ratio ~0.9)."""
    kappa, gabs = 0.3, 0.9995
    gamma = gabs * (1 - kappa) * np.exp(0.7j)
    r = information_check(None, kappa, gamma, CHI, NO_NOISE, sigma_int=0.3, draws=100_000,
                          seed=7)  # fmt: skip
    _assert_equality(r, 0.03)
    coarse = information_check(None, kappa, gamma, CHI, NO_NOISE, sigma_int=0.3,
                               draws=100_000, seed=7, step=1e-4)  # fmt: skip
    assert np.all(coarse.ratio < 0.95)


def test_the_check_fails_a_wrong_likelihood():
    """A likelihood whose σ_int (0.3) is not the simulator's (0.26) claims more curvature than
    its score varies by: E[s²]/E[−H] ≈ (0.26/0.3)² in the lens strength, far from 1."""
    sim = GalaxySpec(sigma_int=0.26)
    r = information_check(None, 0.3, 0.2 * np.exp(0.7j), sim, NO_NOISE, sigma_int=0.3,
                          draws=100_000, seed=4)  # fmt: skip
    assert r.ratio[0] < 0.85
    assert abs(r.excess[0]) > 10 * r.excess_se[0]


def test_selection_probability_is_the_kept_fraction():
    """S(|g|) by quadrature against the share of the simulator's noisy ε shapes inside the
    unit circle (binomial error), on both sides of the critical curve."""
    n = 200_000
    for gabs, seed in ((0.5, 1), (0.94, 2), (1.1, 3)):
        rng = realisation_rngs(seed, 0)
        g = np.full(n, gabs * np.exp(0.3j))
        _, _, e = observed_shapes(rng, np.zeros(n), g, EPS, NOISE)
        kept = np.mean(np.abs(e) < 1)
        s = float(es.selection_probability(np.array([gabs]), 0.26, 0.05)[0])
        assert abs(s - kept) < 4 * np.sqrt(kept * (1 - kept) / n) + 1e-4


def test_selection_table_interpolates_the_quadrature():
    """The tabulated ln S (cubic in |g|/(1 + |g|)) against the quadrature off the nodes, and a
    catalogue with several σ_n interpolated between rows."""
    g = np.array([0.05, 0.33, 0.8, 0.93, 0.99, 1.04, 1.3, 4.0])
    exact = np.log(es.selection_probability(g, 0.26, 0.05))
    table, row, frac = es.selection_rows(0.26, np.full(g.size, 0.05))
    got = es.log_selection(g[None, :], table, row, frac)[0]
    assert np.max(np.abs(got - exact)) < 2e-4
    sn = np.linspace(0.03, 0.08, 9)
    table, row, frac = es.selection_rows(0.26, sn)
    got = es.log_selection(np.full((1, sn.size), 0.9), table, row, frac)[0]
    exact = np.log([es.selection_probability(np.array([0.9]), 0.26, s)[0] for s in sn])
    assert np.max(np.abs(got - exact)) < 2e-3


@pytest.mark.parametrize(("kappa", "gabs"), [(0.3, 0.2), (0.5, 0.43)])
def test_noisy_epsilon_density_with_its_selection(kappa, gabs):
    """Noisy ε shapes (σ_n 0.05) kept inside the unit circle, at |g| 0.29 and 0.86 (where 3.7%
    of the shapes fall outside): with the selection divided out the score has mean 0 (without
    it, 16 standard errors from 0 at |g| = 0.86 in 10⁵ draws, ≈ 9 expected in the 3×10⁴
    drawn here) and E[s²] = E[−H]."""
    r = information_check(None, kappa, gabs * np.exp(0.7j), EPS, NOISE, sigma_int=0.26,
                          sigma_noise=0.05, draws=30_000, seed=5)  # fmt: skip
    _assert_equality(r, 0.25)


def test_epsilon_likelihood_divides_by_the_mixed_selection():
    """A noisy ε catalogue whose redshifts are two β nodes: each galaxy's ln p is
    ln Σ_k w_k p(ε | β_k) − ln Σ_k w_k S(|g(β_k)|) (the selection acts after the redshift is
    drawn), summed by hand from epsilon_density.log_density and the quadrature of S; compiled
    and numpy paths agree."""
    from bayeswl import epsilon_density as ed
    from bayeswl import likelihood as lk
    from bayeswl.fit import truth_vector
    from bayeswl.lensing import chi_to_epsilon, total_kappa_gamma
    from bayeswl.simulate import simulate

    from .test_epsilon_density import _epsilon_field, _epsilon_model
    from .test_redshifts import assert_mixture_on_both_paths

    t = simulate(_epsilon_field(pixel_noise=0.05, noise_form="gaussian"), 3)
    space = _epsilon_model()
    point = lk.build_likelihood(space, t)
    rng = np.random.default_rng(8)
    nodes = np.column_stack([rng.uniform(0.3, 0.6, len(t)), rng.uniform(0.6, 0.9, len(t))])
    w = np.column_stack([np.full(len(t), 0.4), np.full(len(t), 0.6)])
    theta = truth_vector(space.names, t.meta["truth"])[None]
    k1, g1 = total_kappa_gamma(space.halos(theta), point.x, point.y, 1.0, space.geometry)
    eps = chi_to_epsilon(point.e)
    dens = [ed.log_density(eps, b * g1[0], 1 - b * k1[0], 0.26, 0.05) for b in nodes.T]
    sel = [es.selection_probability(np.abs(b * g1[0] / (1 - b * k1[0])), 0.26, 0.05)
           for b in nodes.T]  # fmt: skip
    want = float(np.sum(np.logaddexp(np.log(0.4) + dens[0], np.log(0.6) + dens[1])
                        - np.log(0.4 * sel[0] + 0.6 * sel[1])))  # fmt: skip
    assert_mixture_on_both_paths(space, point, nodes, w, "epsilon", theta, want)
