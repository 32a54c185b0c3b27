"""The source-plane χ² likelihood of Lenstool's option 7, batched over parameter points.

For each point, every observed χ ellipticity is de-lensed with the model's κ and γ (the exact
inverse transform of :mod:`bayeswl.lensing`), and

    χ² = Σ_i Σ_j e_s,ij² / σ²,   σ² = σ_int² + σ_shape²,
    ln L = −χ²/2 − N_c ln(2πσ²)/2,   N_c = 2 N (two components per galaxy).

The normalisation is kept so that evidences of different models compare. A point that violates a
statement of the model gets ln L = −∞ (the truncation, see :mod:`bayeswl.priors`). The result is
always finite or −∞: profiles clip radii at ``R_MIN_ARCSEC``, massless halos lens nothing, the
de-lensing never divides by 1 − κ, and any residual non-finite value (a shape exactly on the
caustic of the transform) is mapped to −∞ rather than passed to the sampler as NaN.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass

import numpy as np

from .config import MACCIO08
from .lensing import delens_shape, total_kappa_gamma
from .model import ModelSpace
from .priors import Fixed
from .profiles import R_MIN_ARCSEC
from .profiles import _nfw_kernel as kernel

#: Use the fused numba kernel for all-NFW/PE-NFW models (tests switch it off for the reference).
USE_FUSED = kernel.HAVE_NUMBA
_FUSED_PROFILES = {"nfw": kernel.NFW_CODE, "pe_nfw": kernel.PE_NFW_CODE}
_KERNEL_PARAMS = ("x", "y", "m200", "c200", "ellipticity", "angle")

_OPS = {">": operator.gt, ">=": operator.ge, "<": operator.lt, "<=": operator.le}

#: Parameter points evaluated at once in :meth:`ShearLikelihood.batch` (memory ∝ chunk × N).
CHUNK = 64


@dataclass
class ShearLikelihood:
    """ln L(θ) for a catalogue; ``__call__`` takes one point (D,), :meth:`batch` takes (K, D)."""

    space: ModelSpace
    x: np.ndarray
    y: np.ndarray
    e: np.ndarray  # complex observed χ ellipticities
    beta: np.ndarray | float
    sigma: np.ndarray | float  # per component, scalar or per galaxy (N,)

    @property
    def n_components(self) -> int:
        return 2 * self.e.size

    @property
    def log_norm(self) -> float:
        s2 = np.broadcast_to(np.asarray(self.sigma, dtype=float) ** 2, self.e.shape)
        return -float(np.sum(np.log(2.0 * np.pi * s2)))  # two components per galaxy

    def chi2(self, theta: np.ndarray) -> np.ndarray:
        """χ² of the de-lensed shapes, shape (K,), for points (K, D)."""
        theta = np.atleast_2d(theta)
        kappa, gamma = total_kappa_gamma(
            self.space.halos(theta), self.x, self.y, self.beta, self.space.geometry
        )
        e_s = delens_shape(self.e[None, :], gamma, 1.0 - kappa)
        return np.sum((e_s.real**2 + e_s.imag**2) / np.asarray(self.sigma) ** 2, axis=1)

    def batch(self, theta: np.ndarray) -> np.ndarray:
        """ln L for K points (K, D) → (K,), in chunks of :data:`CHUNK`."""
        theta = np.atleast_2d(theta)
        out = np.empty(theta.shape[0])
        for i in range(0, theta.shape[0], CHUNK):
            t = theta[i : i + CHUNK]
            logl = -0.5 * self.chi2(t) + self.log_norm
            logl = np.where(np.isfinite(logl), logl, -np.inf)
            out[i : i + CHUNK] = np.where(self.space.allowed(t), logl, -np.inf)
        return out

    def __call__(self, theta: np.ndarray) -> float:
        return float(self.batch(np.asarray(theta)[None, :])[0])


@dataclass
class FusedNFWLikelihood(ShearLikelihood):
    """The same ln L for models of NFW and pseudo-elliptical NFW halos, in one compiled loop.

    Points are evaluated by :func:`bayeswl.profiles._nfw_kernel.nfw_family_loglike`; the radial
    functions come from interpolation tables (relative error < 1e-9) unless ``exact``.
    """

    spec: np.ndarray = None
    fixed: np.ndarray = None
    consts: np.ndarray = None
    statement_cols: tuple = ()
    exact: bool = False

    def batch(self, theta: np.ndarray) -> np.ndarray:
        theta = np.ascontiguousarray(np.atleast_2d(theta), dtype=np.float64)
        out = np.empty(theta.shape[0])
        fn = kernel.nfw_family_loglike_exact if self.exact else kernel.nfw_family_loglike
        fn(
            theta,
            self.fixed,
            self.spec,
            self.consts,
            self.x,
            self.y,
            self._e1,
            self._e2,
            self._beta,
            self._inv_s2,
            kernel.tables(),
            out,
        )
        for left, op, right in self.statement_cols:
            out[~_OPS[op](theta[:, left], theta[:, right])] = -np.inf
        return out

    def __post_init__(self):
        self._e1 = np.ascontiguousarray(self.e.real)
        self._e2 = np.ascontiguousarray(self.e.imag)
        self._beta = np.broadcast_to(np.asarray(self.beta, dtype=float), self.x.shape).copy()
        sig = np.broadcast_to(np.asarray(self.sigma, dtype=float), self.x.shape)
        self._inv_s2 = 1.0 / sig**2


def _fused(base: ShearLikelihood, *, exact: bool = False) -> FusedNFWLikelihood | None:
    """The fused form of ``base``, or None when the model has other profiles or statements on
    parameters that are not sampled."""
    space = base.space
    cfg = space.config
    if not all(h.profile in _FUSED_PROFILES for h in cfg.halos):
        return None
    fixed: list[float] = []
    spec = []
    for h in cfg.halos:
        row = [_FUSED_PROFILES[h.profile]]
        for p in _KERNEL_PARAMS:
            name = f"{h.name}.{p}"
            prior = space.prior_of(name)
            if name in space.names:
                row.append(space.names.index(name))
            elif p == "c200" and h.concentration_rule == MACCIO08:
                row.append(kernel.DERIVED_MACCIO)
            elif isinstance(prior, Fixed):
                fixed.append(prior.value)
                row.append(-(2 + len(fixed) - 1))
            else:  # ellipticity and angle of a spherical NFW
                fixed.append(0.0)
                row.append(-(2 + len(fixed) - 1))
        spec.append(row)
    cols = []
    for st in cfg.statements:
        if st.left not in space.names or st.right not in space.names:
            return None
        cols.append((space.names.index(st.left), st.op, space.names.index(st.right)))
    geo = space.geometry
    consts = np.array(
        [
            geo.rho_crit,
            geo.sigma_crit_inf,
            geo.mpc_to_arcsec,
            geo.h,
            base.log_norm,
            R_MIN_ARCSEC**2,
        ]
    )
    return FusedNFWLikelihood(
        space,
        base.x,
        base.y,
        base.e,
        base.beta,
        base.sigma,
        spec=np.array(spec, dtype=np.int64),
        fixed=np.array(fixed + [0.0]),
        consts=consts,
        statement_cols=tuple(cols),
        exact=exact,
    )


@dataclass
class PriorTransform:
    """Picklable unit-cube transform of one point, for the sampler."""

    space: ModelSpace

    def __call__(self, u: np.ndarray) -> np.ndarray:
        return self.space.transform(np.asarray(u)[None, :])[0]

    def batch(self, u: np.ndarray) -> np.ndarray:
        return self.space.transform(u)


def build_likelihood(space: ModelSpace, table, *, source: str = "<catalogue>") -> ShearLikelihood:
    """The likelihood of ``space`` for a catalogue table, following the model's settings."""
    spec = space.config.likelihood
    use = np.ones(len(table), dtype=bool)
    if spec.exclude_members and "member" in table.colnames:
        use &= ~np.asarray(table["member"], dtype=bool)
    x = np.asarray(table["x"], dtype=float)[use]
    y = np.asarray(table["y"], dtype=float)[use]
    e = (np.asarray(table["e1"], dtype=float) + 1j * np.asarray(table["e2"], dtype=float))[use]
    if spec.z_source == "per_galaxy":
        if "z" not in table.colnames:
            from .errors import BayeswlInputError

            raise BayeswlInputError(
                "per-galaxy redshifts asked for but the catalogue has no z",
                source=source,
                key="likelihood.z_source",
                value="per_galaxy",
            )
        beta = space.geometry.beta(np.asarray(table["z"], dtype=float)[use])
    else:
        beta = float(space.geometry.beta(float(spec.z_source)))
    sigma: np.ndarray | float = spec.sigma
    if spec.use_shape_errors and "sigma_total" in table.colnames:
        sigma = np.asarray(table["sigma_total"], dtype=float)[use]
    elif spec.use_shape_errors and "sigma_e" in table.colnames:
        sigma = np.hypot(spec.sigma_int, np.asarray(table["sigma_e"], dtype=float)[use])
    base = ShearLikelihood(space, x, y, e, beta, sigma)
    fused = _fused(base) if USE_FUSED else None
    return fused or base
