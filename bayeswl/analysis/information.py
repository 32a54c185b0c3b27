"""The information equality per galaxy: is a likelihood the density its simulator draws from?

For a density p(e | θ) that is the distribution of the data, the score s = ∂ ln p/∂θ has mean 0
and E[s²] = E[−∂² ln p/∂θ²] (the Fisher information, two ways). Otherwise the estimate scatters
by E[s²]/E[−H]² while the posterior's variance is 1/E[−H] (the sandwich): a score that varies
more than the curvature says (E[s²]/E[−H] > 1) gives posteriors too narrow by that ratio, less
(< 1) too wide; a score with a mean gives biased ones. This module checks both for one source
at a given total κ and γ (β applied), with shapes drawn by the simulator's own chain
(:func:`bayeswl.simulate.observed_shapes`) and ln p from the likelihood's per-galaxy terms
(:meth:`bayeswl.likelihood.ShearLikelihood.galaxy_terms`, less its selection), along two
directions of the lens:

* ``amplitude``: κ → λκ, γ → λγ at λ = 1 (how a halo's mass moves a galaxy's lensing);
* ``angle``: γ → γ e^{2iφ} at φ = 0, radians (how a halo's position turns its shear).

A catalogue-level version of the check is dominated by the few galaxies next to a critical
curve (one at |g| = 0.94 carries the amplitude information of ~10⁵ at |g| = 0.06), so it is
done here per (κ, γ) cell with many draws instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import ContaminantSpec, GalaxySpec
from ..lensing import epsilon_to_chi
from ..likelihood import ShearLikelihood
from ..simulate import observed_shapes, realisation_rngs

#: the two lens directions, in the order of :attr:`InformationCheck.names`
DIRECTIONS = ("amplitude", "angle")


@dataclass(frozen=True)
class InformationCheck:
    """Per direction (:data:`DIRECTIONS`): mean score and its standard error, E[s²], E[−H],
    and the mean of s² + H (0 for the simulator's density) with its standard error; ``kept``
    the fraction of draws with a density (an ε shape with |ε_obs| ≥ 1 has none)."""

    score: np.ndarray
    score_se: np.ndarray
    fisher_score: np.ndarray
    fisher_curvature: np.ndarray
    excess: np.ndarray
    excess_se: np.ndarray
    kept: float
    names: tuple[str, ...] = DIRECTIONS

    @property
    def ratio(self) -> np.ndarray:
        """E[s²] / E[−H]: 1 for the simulator's density; the factor by which the scatter of the
        estimates exceeds the posterior's variance (> 1: posteriors too narrow)."""
        return self.fisher_score / self.fisher_curvature


def difference_step(kappa: float, gamma: complex) -> float:
    """The default difference step of :func:`information_check`: 1e-4, or a hundredth of the
    lens-strength distance to the critical curve |g| = 1 where that is smaller. With
    g(λ) = λγ/(1 − λκ), d ln|g|/dλ = 1/(1 − κ), so that distance is |ln|g|| |1 − κ|; near the
    curve the shapes' density changes over it, and a step of 1e-4 at |g| = 0.999 already
    breaks the second difference (measured: E[s²]/E[−H] 0.975 at step 1e-4, 1.003 at 1e-5)."""
    g = abs(complex(gamma) / (1.0 - kappa)) if kappa != 1.0 else np.inf
    distance = abs(np.log(g)) * abs(1.0 - kappa) if np.isfinite(g) and g > 0 else np.inf
    return float(min(1e-4, 0.01 * distance))


def information_check(
    space,
    kappa: float,
    gamma: complex,
    galaxies: GalaxySpec,
    contaminants: ContaminantSpec,
    *,
    sigma_int: float,
    sigma_noise: float = 0.0,
    draws: int = 200_000,
    seed: int = 0,
    step: float | None = None,
) -> InformationCheck:
    """The information equality of the exact likelihood for one source at total κ and γ.

    ``galaxies`` and ``contaminants`` are the simulator's (its σ_int, convention, bias and
    noise; a shape bias breaks the equality, as it should); ``sigma_int`` and ``sigma_noise``
    (per component, in the field's convention) the likelihood's. ``space`` is any model space
    (the likelihood's error messages name its file; its parameters are not used). Derivatives by
    central differences of step ``step`` in λ and φ; by default :func:`difference_step`, which
    keeps the step well inside the distance to the critical curve."""
    if step is None:
        step = difference_step(kappa, gamma)
    rng = realisation_rngs(seed, 0)
    k = np.full(draws, float(kappa))
    g = np.full(draws, complex(gamma))
    _, _, e_obs = observed_shapes(rng, k, g, galaxies, contaminants)
    epsilon = galaxies.ellipticity == "epsilon"
    keep = np.abs(e_obs) < 1 if epsilon else np.ones(draws, bool)
    chi = epsilon_to_chi(e_obs[keep]) if epsilon else e_obs
    n = chi.size
    like = ShearLikelihood(space, np.zeros(n), np.zeros(n), chi, 1.0, sigma_int, form="exact",
                           sigma_noise=sigma_noise,
                           ellipticity="epsilon" if epsilon else "chi")  # fmt: skip
    h = np.array([-step, 0.0, step])[:, None]
    ones = np.ones((1, n))
    points = {
        "amplitude": ((1.0 + h) * kappa * ones, (1.0 + h) * gamma * ones),
        "angle": (kappa * ones + 0 * h, gamma * np.exp(2j * h) * ones),
    }
    out = {f: [] for f in ("score", "score_se", "fs", "fc", "ex", "ex_se")}
    for name in DIRECTIONS:
        with np.errstate(all="ignore"):
            f = like.galaxy_terms(*points[name])
            sel = like.log_selection(*points[name])
        if sel is not None:
            f = f - sel
        s = (f[2] - f[0]) / (2 * step)
        hess = (f[2] - 2 * f[1] + f[0]) / step**2
        d = s * s + hess
        out["score"].append(s.mean())
        out["score_se"].append(s.std(ddof=1) / np.sqrt(n))
        out["fs"].append(np.mean(s * s))
        out["fc"].append(-hess.mean())
        out["ex"].append(d.mean())
        out["ex_se"].append(d.std(ddof=1) / np.sqrt(n))
    a = {key: np.array(v) for key, v in out.items()}
    return InformationCheck(a["score"], a["score_se"], a["fs"], a["fc"], a["ex"], a["ex_se"],
                            kept=n / draws)  # fmt: skip
