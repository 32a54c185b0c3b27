"""The likelihood of observed shapes, batched over parameter points: two forms.

For each point every observed χ ellipticity is de-lensed with the model's κ and γ (the exact
inverse of :mod:`bayeswl.lensing`), giving χ_s with |χ_s|² = c_s, and per galaxy

* ``option7`` (Lenstool's, the paper's): the source-plane density of the de-lensed shape,
  ln L_i = −c_s/(2σ²) − ln(2πσ²) (two components). Not the probability of the *observed* shape:
  it omits the Jacobian of the de-lensing map, and its posteriors are too wide (CONVENTIONS).
* ``exact`` (the default): p(χ_obs) = p_s(χ_s) |det ∂χ_s/∂χ_obs|, with p_s the 2-D Gaussian of σ
  per component truncated to |χ_s| < 1 (normalisation 1 − exp(−1/(2σ²))) and the Jacobian of
  :func:`bayeswl.lensing.delens_log_jacobian`, valid for |g| < 1 and |g| > 1. On the critical
  curve (|g| = 1) p = 0 and ln L = −∞; near it ln L is finite and small (no spikes, no NaN).

Both keep every normalising constant, so ln Z is the evidence of the data and compares across
models. A point that violates a statement gets ln L = −∞ (the truncation, see
:mod:`bayeswl.priors`); any non-finite value is −∞, never NaN or +∞.

Two paths compute the same numbers: :class:`ShearLikelihood` with the profiles' numpy
``kappa_gamma`` (the reference), and :class:`CompiledLikelihood`, which lets every profile of the
model add its κ and γ through its own compiled kernel (``HaloProfile.kernel``) and reduces the
shapes in one compiled loop. The compiled path is used whenever every profile has a kernel.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import epsilon_density, epsilon_selection, noise
from ._numba import HAVE_NUMBA, njit
from .catalogue import DroppedRowsWarning
from .errors import BayeswlInputError
from .lensing import (
    chi_to_epsilon,
    delens_log_jacobian,
    jacobian_b2,
    jacobian_numerator,
    lensing_determinant,
    total_kappa_gamma,
    transform_components,
)
from .model import ModelSpace
from .regions import excluded

#: the likelihood forms a model may ask for (``likelihood.form``)
FORMS = ("exact", "option7")

#: Use the compiled kernels when every profile has one (tests switch it off for the reference).
USE_COMPILED = HAVE_NUMBA

#: Parameter points evaluated at once at most: a whole walk queue (40 chains) in one call.
CHUNK = 64
#: ... and fewer for large catalogues: chunk × N galaxies ≤ this (each of the κ, γ₁, γ₂ arrays of
#: a chunk then takes ≤ 16 MiB; the numpy path's temporaries several times that)
CHUNK_ELEMENTS = 1 << 21


def chunk_size(n_galaxies: int) -> int:
    """Points per chunk for a catalogue of ``n_galaxies``: :data:`CHUNK`, or fewer so that a
    chunk holds at most :data:`CHUNK_ELEMENTS` galaxy-points (at least one point)."""
    return max(1, min(CHUNK, CHUNK_ELEMENTS // max(n_galaxies, 1)))


_delens_c = njit(transform_components, inline=True)
_det_c = njit(lensing_determinant, inline=True)
_b2_c = njit(jacobian_b2, inline=True)
_numerator_c = njit(jacobian_numerator, inline=True)

#: galaxies whose Jacobian factors are multiplied before one logarithm is taken: short enough
#: that the product of BLOCK ordinary factors stays far inside the float range (a weak-lensing
#: factor is ~1/(1 + s)² ∈ [1/4, 1], so 32 of them ≥ 5e-20), long enough that the logarithm
#: and the block's horizontal sums are paid rarely (16 → 32: 66 → 56 µs for 20 points); the
#: block loop has no branch, so LLVM vectorises it
BLOCK = 32
#: a block's product outside (1/BIG, BIG) (under- or overflow, a zero on the critical curve, a
#: NaN) is recomputed galaxy by galaxy in logarithms: no logarithm is taken of a product that
#: lost its value (only a running product that dips below 1e-308 and climbs back above 1e-290
#: within one block could lose digits: a factor < 1e-290, a galaxy ~1e-97 from a critical curve)
BIG = 1e290


def log_normalisation(sigma: np.ndarray, e: np.ndarray, form: str) -> float:
    """Σ over galaxies of the constant terms of ln L (σ per component, scalar or (N,)).

    option7: −ln(2πσ²) per galaxy. exact: also −ln(1 − e^{−1/(2σ²)}) (the truncation of p_s at
    |χ_s| = 1) and the data term 2 ln(1 + s) of the Jacobian, s = √(1 − |χ_obs|²).
    """
    s2 = np.broadcast_to(np.asarray(sigma, dtype=float) ** 2, e.shape)
    out = -float(np.sum(np.log(2.0 * np.pi * s2)))
    if form == "exact":
        out -= float(np.sum(np.log(-np.expm1(-0.5 / s2))))
        out += float(np.sum(2.0 * np.log1p(np.sqrt(1.0 - np.abs(e) ** 2))))
    return out


@dataclass
class ShearLikelihood:
    """ln L(θ) for a catalogue; ``__call__`` takes one point (D,), :meth:`batch` takes (K, D).

    ``form`` is ``"exact"`` or ``"option7"`` (default: the model's ``likelihood.form``).
    ``sigma`` is the source-plane σ per component (option 7: σ_int and any noise in
    quadrature, as Lenstool; exact: σ_int). ``sigma_noise`` is the image-plane measurement
    noise σ_n per component (scalar or (N,)): the exact form convolves with it
    (:mod:`bayeswl.noise`) wherever it is > 0; option 7 ignores it. ``ellipticity`` is the
    convention of the catalogue's shapes and of σ and σ_n: ``"chi"``, or ``"epsilon"`` (the
    exact form only: ``e`` still holds the χ of the observed shapes, the density is that of the
    observed ε, with the intrinsic Gaussian and the noise in ε, :mod:`bayeswl.epsilon_density`).
    """

    space: ModelSpace
    x: np.ndarray
    y: np.ndarray
    e: np.ndarray  # complex observed χ ellipticities
    beta: np.ndarray | float
    sigma: np.ndarray | float  # per component, scalar or per galaxy (N,)
    form: str | None = None
    sigma_noise: np.ndarray | float = 0.0
    ellipticity: str = "chi"
    #: (N, K) weights of K β nodes per galaxy (``beta`` then (N, K)): each galaxy's density is
    #: the mixture Σ_k w_ik p(e_i | β_ik), its redshift marginalised (bayeswl.redshifts)
    beta_weights: np.ndarray | None = None
    log_norm: float = field(init=False)

    def __post_init__(self):
        if self.form is None:
            self.form = self.space.config.likelihood.form
        if self.form not in FORMS:
            raise BayeswlInputError(
                f"unknown likelihood form; known: {', '.join(FORMS)}",
                source=self.space.config.source,
                key="likelihood.form",
                value=self.form,
            )
        self.e = np.asarray(self.e, dtype=complex)
        self._e1 = np.ascontiguousarray(self.e.real)
        self._e2 = np.ascontiguousarray(self.e.imag)
        self._root = np.sqrt(np.maximum(1.0 - np.abs(self.e) ** 2, 0.0))
        self._ec = self.e
        if self.beta_weights is None:
            self._beta = np.broadcast_to(np.asarray(self.beta, dtype=float), self.x.shape).copy()
            self._beta_mean = self.beta
        sig = np.broadcast_to(np.asarray(self.sigma, dtype=float), self.x.shape)
        self._inv_s2 = 1.0 / sig**2
        sn = np.broadcast_to(np.asarray(self.sigma_noise, dtype=float), self.x.shape)
        self.noisy = self.form == "exact" and bool(np.any(sn > 0))
        self.epsilon = self.ellipticity == "epsilon"
        self._sel_table = None  # the selection of noisy ε shapes (set below where one applies)
        if self.epsilon:
            if self.form != "exact" or np.ndim(self.sigma) != 0:
                raise BayeswlInputError(
                    "an epsilon-type catalogue is fitted with the exact form and one sigma_int "
                    "(option 7 is Lenstool's chi likelihood)",
                    source=self.space.config.source,
                    key="likelihood.form",
                    value=f"{self.form}, sigma of shape {np.shape(self.sigma)}",
                )
            eps = chi_to_epsilon(self.e)
            self._e1, self._e2 = np.ascontiguousarray(eps.real), np.ascontiguousarray(eps.imag)
            self._eps = eps
            self._sn = np.ascontiguousarray(sn)
            self.log_norm = 0.0  # every galaxy's density is whole (its constants included)
            if np.any(sn > 0):  # noisy ε shapes are kept only inside the unit circle
                self._sel_table, self._sel_row, self._sel_frac = epsilon_selection.selection_rows(
                    float(self.sigma), sn
                )
        elif self.noisy:
            if np.ndim(self.sigma) != 0:
                raise BayeswlInputError(
                    "the noise-convolved exact form takes one sigma_int, not per-galaxy sigma",
                    source=self.space.config.source,
                    key="likelihood.sigma_int",
                    value=str(np.shape(self.sigma)),
                )
            self._sn = np.ascontiguousarray(sn)
            si = float(self.sigma)
            self._log_trunc = noise.log_truncation(si)
            self.log_norm = -self.x.size * (math.log(2.0 * math.pi * si * si) + self._log_trunc)
        else:
            self.log_norm = log_normalisation(self.sigma, self.e, self.form)
        self._gal = None
        if self.beta_weights is not None:
            self._expand_to_nodes()
        self._step = chunk_size(self._e1.size)

    def _expand_to_nodes(self) -> None:
        """Every per-galaxy array becomes one entry per (galaxy, β node); the constants of
        ``log_norm`` are per galaxy (the mixture's weights sum to 1)."""
        nodes = np.asarray(self.beta, dtype=float)
        w = np.asarray(self.beta_weights, dtype=float)
        if nodes.shape != w.shape or nodes.shape[:1] != self.x.shape:
            raise ValueError(f"beta {nodes.shape} and beta_weights {w.shape} must be (N, K)")
        gal = np.repeat(np.arange(self.x.size), nodes.shape[1])
        with np.errstate(divide="ignore"):
            self._logw = np.log(w / np.sum(w, axis=1, keepdims=True))
        self._beta = np.ascontiguousarray(nodes.ravel())
        self._beta_mean = np.sum(w * nodes, axis=1) / np.sum(w, axis=1)
        for name in ("_e1", "_e2", "_root", "_inv_s2", "_sn", "_eps", "_ec", "_sel_row",
                     "_sel_frac"):  # fmt: skip
            if hasattr(self, name):
                setattr(self, name, np.ascontiguousarray(getattr(self, name)[gal]))
        self._gal = gal

    def _mixture_sum(self, terms: np.ndarray) -> np.ndarray:
        """Σ_i ln Σ_k w_ik e^{terms_ik}, (K_points,), of per-entry terms (K_points, N·K)."""
        t = terms.reshape(terms.shape[0], *self._logw.shape) + self._logw[None]
        t = np.where(np.isfinite(t), t, -np.inf)
        top = np.max(t, axis=2, keepdims=True)
        safe = np.where(np.isfinite(top), top, 0.0)
        with np.errstate(divide="ignore"):
            lse = np.log(np.sum(np.exp(t - safe), axis=2)) + safe[..., 0]
        return np.sum(lse, axis=1)

    def log_selection(self, kappa: np.ndarray, gamma: np.ndarray) -> np.ndarray | None:
        """ln P(|ε_obs| < 1 | g) per entry (K, entries) at total κ and γ (β in): the factor by
        which a noisy ε catalogue's densities are divided, its shapes being those inside the
        unit circle (:mod:`bayeswl.epsilon_selection`); None where none applies (χ shapes, or
        no noise)."""
        if self._sel_table is None:
            return None
        with np.errstate(divide="ignore", invalid="ignore"):
            gabs = np.ascontiguousarray(np.abs(gamma) / np.abs(1.0 - kappa), dtype=float)
        return epsilon_selection.log_selection(np.atleast_2d(gabs), self._sel_table,
                                               self._sel_row, self._sel_frac)  # fmt: skip

    def _total(self, terms: np.ndarray, kappa: np.ndarray, gamma: np.ndarray) -> np.ndarray:
        """ln L (K,) less ``log_norm`` from per-entry terms (K, entries) at per-entry κ, γ (β
        in): the sum over galaxies (of the mixture over β nodes where the redshift is
        marginalised), less the selection of noisy ε shapes (mixed the same way)."""
        reduce = self._mixture_sum if self._gal is not None else (lambda v: np.sum(v, axis=1))
        out = reduce(terms)
        sel = self.log_selection(kappa, gamma)
        return out if sel is None else out - reduce(sel)

    @property
    def n_components(self) -> int:
        return 2 * self.e.size

    def galaxy_terms(self, kappa: np.ndarray, gamma: np.ndarray) -> np.ndarray:
        """The point-dependent terms of each galaxy's ln p, (K, N), for total κ and γ (K, N)
        (β in); ln L = Σ_i of them + ``log_norm``."""
        om = 1.0 - kappa
        if self.epsilon:  # every galaxy's density is whole
            return epsilon_density.log_density(self._eps, gamma, om, float(self.sigma), self._sn)
        if self.noisy:  # log_norm holds the constants of every galaxy's density
            dens = noise.log_density(self._ec, gamma, om, float(self.sigma), self._sn)
            return dens - self.log_norm / self.x.size
        g1, g2 = gamma.real, gamma.imag
        n1, n2, den = transform_components(self._e1, self._e2, g1, g2, om, -1.0)
        s1, s2 = n1 / den, n2 / den
        out = -0.5 * (s1 * s1 + s2 * s2) * self._inv_s2
        if self.form == "exact":
            with np.errstate(divide="ignore", invalid="ignore"):
                out = out + delens_log_jacobian(self._e1, self._e2, self._root, g1, g2, om, den)
        return out

    def redshift_marginal(self, theta: np.ndarray, z_grid: np.ndarray, pdf: np.ndarray):
        """ln L at points θ (K, D) with each galaxy's redshift marginalised over its PDF on the
        whole grid (``pdf`` (N, M) on ``z_grid``, trapezoidal weights, M nodes per galaxy):
        the reference for the few Gauss nodes a fit uses (bayeswl.redshifts)."""
        from dataclasses import replace

        w = pdf * np.gradient(z_grid)[None, :]
        nodes = np.broadcast_to(self.space.geometry.beta(z_grid), w.shape)
        return replace(self, beta=nodes, beta_weights=w).batch(theta)

    def no_lens_logl(self) -> float:
        """ln L of the same galaxies with no lens (κ = γ = 0 everywhere): the no-lens model has
        no parameters, so this is its evidence ln Z exactly (same form, σ, noise, selection)."""
        zero = np.zeros((1, self._e1.size))  # one entry per galaxy, or per (galaxy, β node)
        with np.errstate(all="ignore"):
            terms = self.galaxy_terms(zero, zero.astype(complex))
            return float(self._total(terms, zero, zero.astype(complex))[0] + self.log_norm)

    def lensing(self, t: np.ndarray, values: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
        """κ and γ, (K, N), of the model at K points (K, D) for the galaxies used, as the
        likelihood sees them (β applied: a galaxy's ⟨β⟩ where its redshift is marginalised;
        numpy)."""
        return total_kappa_gamma(self.space.halos(t, values=values), self.x, self.y,
                                 self._beta_mean, self.space.geometry)  # fmt: skip

    def _chunk(self, t: np.ndarray, vals: dict[str, np.ndarray]) -> np.ndarray:
        with np.errstate(all="ignore"):  # non-finite values become -inf in batch()
            if self._gal is None:
                kappa, gamma = self.lensing(t, vals)
            else:
                kappa, gamma = total_kappa_gamma(self.space.halos(t, values=vals), self.x,
                                                 self.y, 1.0, self.space.geometry)  # fmt: skip
                kappa, gamma = kappa[:, self._gal] * self._beta, gamma[:, self._gal] * self._beta
            return self._total(self.galaxy_terms(kappa, gamma), kappa, gamma) + self.log_norm

    def batch(self, theta: np.ndarray) -> np.ndarray:
        """ln L for K points (K, D) → (K,), in chunks of :func:`chunk_size` points."""
        theta = np.ascontiguousarray(np.atleast_2d(theta), dtype=np.float64)
        step = self._step
        if theta.shape[0] <= step:  # one chunk (a walk step, a polish call): no copying out
            return self._finite_allowed(theta)
        out = np.empty(theta.shape[0])
        for i in range(0, theta.shape[0], step):
            out[i : i + step] = self._finite_allowed(theta[i : i + step])
        return out

    def _finite_allowed(self, t: np.ndarray) -> np.ndarray:
        """ln L of one chunk, −∞ where it is not finite or a statement fails."""
        vals = self.space.values(t)
        logl = self._chunk(t, vals)
        ok = self.space.allowed(t, values=vals) & np.isfinite(logl)
        return np.where(ok, logl, -np.inf)

    def __call__(self, theta: np.ndarray) -> float:
        return float(self.batch(np.asarray(theta)[None, :])[0])


@njit(inline=True)
def _jacobian_parts(e1, e2, root, g1, g2, om, den):
    """The de-lensing Jacobian's numerator and denominator for one galaxy (lensing.py's forms):
    ln|det ∂χ_s/∂χ| = ln(numerator) − ln(denominator) + a data constant."""
    det = _det_c(g1, g2, om)
    bb = _b2_c(e1, e2, root, g1, g2, om, det > 0.0)
    return _numerator_c(root, det, den), den * bb * bb


@njit
def _block_log_jacobian(e1, e2, root, beta, kappa, g1, g2, start, stop):
    """Σ ln|det ∂χ_s/∂χ| over galaxies start..stop−1 of one point, one logarithm each."""
    tot = 0.0
    for i in range(start, stop):
        b = beta[i]
        om = 1.0 - b * kappa[i]
        gg1 = b * g1[i]
        gg2 = b * g2[i]
        den = _delens_c(e1[i], e2[i], gg1, gg2, om, -1.0)[2]
        num, den4 = _jacobian_parts(e1[i], e2[i], root[i], gg1, gg2, om, den)
        if not num > 0.0:
            return -math.inf
        tot += math.log(num) - math.log(den4)
    return tot


def _make_shape_kernel(exact: bool):
    """The compiled reduction over galaxies of :meth:`ShearLikelihood.galaxy_terms`.

    ``exact`` is a closure constant, so numba compiles the branch away (a run-time flag in the
    inner loop stops inlining and costs a factor 2.5). The closure holds only that bool: a
    captured numba function would enter numba's cache key with a per-process id, so the cache
    would never hit and every process would recompile; the formulas are module globals.
    Galaxies are taken in blocks of :data:`BLOCK`: within a block the χ² terms are summed and
    the Jacobian ratios multiplied without a branch (vectorised), then one logarithm per block.
    """

    def shape_loglike(kappa, g1, g2, e1, e2, root, beta, inv_s2, log_norm, out):
        n = e1.size
        step = BLOCK if exact else max(n, 1)  # option 7 needs no blocks: one loop
        for k in range(kappa.shape[0]):
            chi2 = 0.0
            logj = 0.0
            for blk in range((n + step - 1) // step):
                # unsigned bounds: numba then adds no negative-index wrap-around to i, whose
                # select made LLVM load every array through gathers (2-3x slower)
                start = np.uint64(blk * step)
                stop = np.uint64(min(blk * step + step, n))
                prod = 1.0
                for i in range(start, stop):
                    b = beta[i]
                    om = 1.0 - b * kappa[k, i]
                    gg1 = b * g1[k, i]
                    gg2 = b * g2[k, i]
                    n1, n2, den = _delens_c(e1[i], e2[i], gg1, gg2, om, -1.0)
                    chi2 += inv_s2[i] * ((n1 * n1 + n2 * n2) / (den * den))
                    if exact:
                        num, den4 = _jacobian_parts(e1[i], e2[i], root[i], gg1, gg2, om, den)
                        prod *= num / den4
                if exact:
                    if 1.0 / BIG < prod < BIG:
                        logj += math.log(prod)
                    else:
                        logj += _block_log_jacobian(
                            e1, e2, root, beta, kappa[k], g1[k], g2[k], start, stop
                        )
            val = log_norm - 0.5 * chi2 + logj
            out[k] = val if math.isfinite(val) else -math.inf

    return shape_loglike


shape_loglike_option7 = njit(_make_shape_kernel(False), fast=True)
shape_loglike_exact = njit(_make_shape_kernel(True), fast=True)

#: the Gauss–Hermite rules of :mod:`bayeswl.noise`, flat for the compiled kernel
_GH_T = np.concatenate(noise.GH_NODES)
_GH_LOGW = np.concatenate(noise.GH_LOGW)
_GH_START = np.array([0, *np.cumsum(noise.ORDERS)[:-1]], dtype=np.int64)
_GH_N = np.array(noise.ORDERS, dtype=np.int64)
_GL_T = np.asarray(noise.GL_NODES)
_GL_W = np.asarray(noise.GL_WEIGHTS)
_GL_PHI_T = np.asarray(noise.GL_PHI_NODES)
_GL_PHI_W = np.asarray(noise.GL_PHI_WEIGHTS)


@njit(inline=True)
def _online_lse(top, acc, v):
    """One step of a running log-sum-exp: (top, acc) with Σ e^v = acc e^top."""
    if v > top:
        return v, acc * math.exp(top - v) + 1.0
    return top, acc + math.exp(v - top)


@njit(inline=True)
def _lse_value(top, acc):
    return top + math.log(acc) if top > -0.5 * noise.OUTSIDE else -math.inf


@njit(inline=True)
def _quadrature_log_density(e1, e2, g1, g2, a, sigma_int2, sigma_n2, log_trunc, code, trig):
    """One galaxy's ln p by :func:`bayeswl.noise.quadrature_log_density`'s rule ``code``
    (``trig`` a (2, EDGE_ORDER_PHI) scratch array for the edge rule)."""
    si = math.sqrt(sigma_int2)
    inv_si = 0.5 / sigma_int2
    inv_sn = 0.5 / sigma_n2
    if code >= 4:  # near a critical curve: two proposals continuous in g, balanced
        sn = math.sqrt(sigma_n2)
        start = _GH_START[code - 3]
        stop = start + _GH_N[code - 3]
        top, acc = -math.inf, 0.0
        for image in (False, True):
            for p in range(start, stop):
                for q in range(start, stop):
                    v = (
                        _GH_LOGW[p]
                        + _GH_LOGW[q]
                        + noise.mis_node(_GH_T[p], _GH_T[q], e1, e2, g1, g2, a, si, sn, image)
                    )
                    top, acc = _online_lse(top, acc, v)
        return _lse_value(top, acc) + noise.mis_log_constant(log_trunc)
    if code == 3:  # the edge rule, in the image plane: a sum of products, one exp a node
        r_lo, r_hi, phi0, dphi = noise.edge_box(e1, e2, math.sqrt(sigma_n2))
        hr = 0.5 * (r_hi - r_lo)
        c0, s0 = math.cos(phi0), math.sin(phi0)
        for j in range(noise.EDGE_ORDER_PHI):  # cos, sin of φ0 + Δφ t_j by angle addition
            cd, sd = math.cos(dphi * _GL_PHI_T[j]), math.sin(dphi * _GL_PHI_T[j])
            trig[0, j] = c0 * cd - s0 * sd
            trig[1, j] = s0 * cd + c0 * sd
        ref = noise.edge_node_exponent(r_lo + hr, c0, s0, e1, e2, g1, g2, a, inv_si, inv_sn)[1]
        acc = 0.0
        for i in range(noise.EDGE_ORDER):
            rho = r_lo + hr * (_GL_T[i] + 1.0)
            radial = _GL_W[i] * math.exp(noise.edge_radial_log_factor(rho))
            part = 0.0
            for j in range(noise.EDGE_ORDER_PHI):
                log_detm, expo = noise.edge_node_exponent(
                    rho, trig[0, j], trig[1, j], e1, e2, g1, g2, a, inv_si, inv_sn
                )
                part += _GL_PHI_W[j] * math.exp(log_detm + expo - ref)
            acc += radial * part
        if not acc > 0.0:
            return -math.inf
        const = noise.edge_log_constant(sigma_int2, sigma_n2, log_trunc)
        return math.log(acc * hr * dphi) + ref + const
    s1, s2, m11, m12, m21, m22 = noise.delens_matrix(e1, e2, g1, g2, a)
    mu1, mu2, l11, l21, l22 = noise.proposal(s1, s2, m11, m12, m21, m22, sigma_int2, sigma_n2)
    out = _gauss_hermite(
        e1, e2, g1, g2, a, mu1, mu2, l11, l21, l22, sigma_int2, sigma_n2, log_trunc, code
    )
    if out == -math.inf:  # every node outside the unit disk: the source prior as proposal
        out = _gauss_hermite(
            e1, e2, g1, g2, a, 0.0, 0.0, si, 0.0, si, sigma_int2, sigma_n2, log_trunc, code
        )
    return out


@njit(inline=True)
def _gauss_hermite(e1, e2, g1, g2, a, mu1, mu2, l11, l21, l22, sigma_int2, sigma_n2, log_trunc,
                   which):  # fmt: skip
    start = _GH_START[which - 1]
    stop = start + _GH_N[which - 1]
    inv_si = 0.5 / sigma_int2
    inv_sn = 0.5 / sigma_n2
    top, acc = -math.inf, 0.0
    for p in range(start, stop):
        for q in range(start, stop):
            v = _GH_LOGW[p] + _GH_LOGW[q] + noise.node_log_integrand(
                _GH_T[p], _GH_T[q], e1, e2, g1, g2, a, mu1, mu2, l11, l21, l22, inv_si, inv_sn
            )  # fmt: skip
            top, acc = _online_lse(top, acc, v)
    return _lse_value(top, acc) + noise.log_constant(l11, l22, sigma_int2, sigma_n2, log_trunc)


@njit(inline=True)
def _noisy_galaxy(e1, e2, b, kappa, g1, g2, sn, sigma_int2):
    """One galaxy's closed-form parts (:func:`bayeswl.noise.analytic_parts`) and method."""
    a = 1.0 - b * kappa
    gg1 = b * g1
    gg2 = b * g2
    s1, s2, m11, m12, m21, m22 = noise.delens_matrix(e1, e2, gg1, gg2, a)
    ratio, add = noise.analytic_parts(
        s1, s2, m11, m12, m21, m22, gg1, gg2, a, sigma_int2, sn * sn
    )  # fmt: skip
    closed = noise.closed_form_applies(
        (gg1 * gg1 + gg2 * gg2) / (a * a), sn, e1 * e1 + e2 * e2, s1 * s1 + s2 * s2
    )
    return ratio, add, closed, a, gg1, gg2, s1, s2


@njit(fast=True)
def shape_loglike_noisy(kappa, g1, g2, e1, e2, beta, sn, sigma_int2, log_trunc, log_norm, out):
    """The exact form with image-plane noise (:func:`bayeswl.noise.log_density`, ``sn`` σ_n per
    galaxy) for the K points of κ, γ (K, N): ``log_norm`` plus Σ_i of ln p_i less its constant
    −ln(2πσ_int²) − ``log_trunc``. Galaxies in blocks of :data:`BLOCK`, as the noise-free
    kernel: the closed form's ratios multiplied without a branch, one logarithm per block; the
    few galaxies that need quadrature are taken in a second pass over their block."""
    n = e1.size
    const = -math.log(2.0 * math.pi * sigma_int2) - log_trunc
    closed_in_block = np.empty(BLOCK, dtype=np.bool_)
    trig = np.empty((2, noise.EDGE_ORDER_PHI))
    for k in range(kappa.shape[0]):
        tot = 0.0
        for blk in range((n + BLOCK - 1) // BLOCK):
            start = np.uint64(blk * BLOCK)
            stop = np.uint64(min(blk * BLOCK + BLOCK, n))
            prod = 1.0
            nquad = 0
            for i in range(start, stop):
                ratio, add, closed, a, gg1, gg2, s1, s2 = _noisy_galaxy(
                    e1[i], e2[i], beta[i], kappa[k, i], g1[k, i], g2[k, i], sn[i], sigma_int2
                )  # fmt: skip
                prod *= ratio if closed else 1.0
                tot += add if closed else 0.0
                nquad += 0 if closed else 1
                closed_in_block[i - start] = closed
            if 1.0 / BIG < prod < BIG:
                tot += 0.5 * math.log(prod)
                prod = 1.0
            if nquad == 0 and prod == 1.0:
                continue
            for i in range(start, stop):  # quadrature, or logarithms galaxy by galaxy
                if closed_in_block[i - start] and prod == 1.0:
                    continue
                ratio, add, closed, a, gg1, gg2, s1, s2 = _noisy_galaxy(
                    e1[i], e2[i], beta[i], kappa[k, i], g1[k, i], g2[k, i], sn[i], sigma_int2
                )  # fmt: skip
                if not closed:
                    which = noise.method(
                        (gg1 * gg1 + gg2 * gg2) / (a * a), sn[i], e1[i] * e1[i] + e2[i] * e2[i],
                        s1 * s1 + s2 * s2,
                    )  # fmt: skip
                    tot += _quadrature_log_density(
                        e1[i], e2[i], gg1, gg2, a, sigma_int2, sn[i] * sn[i], log_trunc, which,
                        trig,
                    ) - const  # fmt: skip
                elif prod != 1.0:
                    tot += 0.5 * math.log(ratio)
        val = log_norm + tot
        out[k] = val if math.isfinite(val) else -math.inf


_EPS_GH_T = np.concatenate(epsilon_density.GH_NODES)
_EPS_GH_LOGW = np.concatenate(epsilon_density.GH_LOGW)
_EPS_GH_START = np.array([0, *np.cumsum(epsilon_density.ORDERS)[:-1]], dtype=np.int64)
_EPS_GH_N = np.array(epsilon_density.ORDERS, dtype=np.int64)


@njit(inline=True)
def _epsilon_rule(e1, e2, g1, g2, a, mu1, mu2, v, sigma_int2, sigma_n2, code):
    start = _EPS_GH_START[code - 1]
    stop = start + _EPS_GH_N[code - 1]
    sv = math.sqrt(2.0 * v)
    inv_si = 0.5 / sigma_int2
    inv_sn = 0.5 / sigma_n2
    top, acc = -math.inf, 0.0
    for p in range(start, stop):
        for q in range(start, stop):
            val = _EPS_GH_LOGW[p] + _EPS_GH_LOGW[q] + epsilon_density.node_log_integrand(
                _EPS_GH_T[p], _EPS_GH_T[q], e1, e2, g1, g2, a, mu1, mu2, sv, inv_si, inv_sn
            )  # fmt: skip
            top, acc = _online_lse(top, acc, val)
    return _lse_value(top, acc) + epsilon_density.quadrature_constant(v, sigma_int2, sigma_n2)


@njit(inline=True)
def _epsilon_galaxy(e1, e2, b, kappa, g1, g2, sn, sigma_int2):
    """One galaxy's ln p of its ε shape: the closed form or Gauss–Hermite as
    :func:`bayeswl.epsilon_density.method` says."""
    a = 1.0 - b * kappa
    gg1 = b * g1
    gg2 = b * g2
    sn2 = sn * sn
    code = epsilon_density.method(gg1, gg2, a, sn)
    if code == 0:
        return epsilon_density.closed_form(e1, e2, gg1, gg2, a, sigma_int2, sn2)
    mu1, mu2, v = epsilon_density.proposal(e1, e2, gg1, gg2, a, sigma_int2, sn2)
    val = _epsilon_rule(e1, e2, gg1, gg2, a, mu1, mu2, v, sigma_int2, sn2, code)
    if val == -math.inf:  # every node outside the unit disk: the source prior as proposal
        val = _epsilon_rule(e1, e2, gg1, gg2, a, 0.0, 0.0, sigma_int2, sigma_int2, sn2, code)
    return val


@njit(fast=True)
def shape_loglike_epsilon(kappa, g1, g2, e1, e2, beta, sn, sigma_int2, out):
    """The exact form for ε shapes (``e1``, ``e2`` the observed ε, ``sn`` σ_n per galaxy in ε)
    at the K points of κ, γ (K, N): Σ_i ln p_i of :func:`bayeswl.epsilon_density.log_density`,
    the closed form or Gauss–Hermite per galaxy as its ``method`` says."""
    for k in range(kappa.shape[0]):
        tot = 0.0
        for i in range(e1.size):
            tot += _epsilon_galaxy(
                e1[i], e2[i], beta[i], kappa[k, i], g1[k, i], g2[k, i], sn[i], sigma_int2
            )
        out[k] = tot if math.isfinite(tot) else -math.inf


def _make_galaxy_kernel(exact: bool):
    """Per-entry terms of :meth:`ShearLikelihood.galaxy_terms` (χ, no noise), compiled:
    out[k, i] for point k and entry i (a closure constant as :func:`_make_shape_kernel`)."""

    def galaxy_loglike(kappa, g1, g2, e1, e2, root, beta, inv_s2, out):
        for k in range(kappa.shape[0]):
            for i in range(e1.size):
                b = beta[i]
                om = 1.0 - b * kappa[k, i]
                gg1 = b * g1[k, i]
                gg2 = b * g2[k, i]
                n1, n2, den = _delens_c(e1[i], e2[i], gg1, gg2, om, -1.0)
                val = -0.5 * inv_s2[i] * ((n1 * n1 + n2 * n2) / (den * den))
                if exact:
                    num, den4 = _jacobian_parts(e1[i], e2[i], root[i], gg1, gg2, om, den)
                    val = val + math.log(num) - math.log(den4) if num > 0.0 else -math.inf
                out[k, i] = val

    return galaxy_loglike


galaxy_loglike_option7 = njit(_make_galaxy_kernel(False), fast=True)
galaxy_loglike_exact = njit(_make_galaxy_kernel(True), fast=True)


@njit(fast=True)
def galaxy_loglike_noisy(kappa, g1, g2, e1, e2, beta, sn, sigma_int2, log_trunc, out):
    """Per-entry terms of the noise-convolved χ density (those of :func:`shape_loglike_noisy`,
    galaxy by galaxy)."""
    const = -math.log(2.0 * math.pi * sigma_int2) - log_trunc
    trig = np.empty((2, noise.EDGE_ORDER_PHI))
    for k in range(kappa.shape[0]):
        for i in range(e1.size):
            ratio, add, closed, a, gg1, gg2, s1, s2 = _noisy_galaxy(
                e1[i], e2[i], beta[i], kappa[k, i], g1[k, i], g2[k, i], sn[i], sigma_int2
            )  # fmt: skip
            if closed:
                out[k, i] = 0.5 * math.log(ratio) + add
            else:
                which = noise.method(
                    (gg1 * gg1 + gg2 * gg2) / (a * a), sn[i], e1[i] * e1[i] + e2[i] * e2[i],
                    s1 * s1 + s2 * s2,
                )  # fmt: skip
                out[k, i] = _quadrature_log_density(
                    e1[i], e2[i], gg1, gg2, a, sigma_int2, sn[i] * sn[i], log_trunc, which, trig
                ) - const  # fmt: skip


@njit(fast=True)
def galaxy_loglike_epsilon(kappa, g1, g2, e1, e2, beta, sn, sigma_int2, out):
    """Per-entry ln p of ε shapes (those of :func:`shape_loglike_epsilon`, galaxy by galaxy)."""
    for k in range(kappa.shape[0]):
        for i in range(e1.size):
            out[k, i] = _epsilon_galaxy(
                e1[i], e2[i], beta[i], kappa[k, i], g1[k, i], g2[k, i], sn[i], sigma_int2
            )


@dataclass
class CompiledLikelihood(ShearLikelihood):
    """The same ln L, with each profile's compiled kernel and a compiled shape reduction."""

    def __post_init__(self):
        super().__post_init__()
        profiles = self.space.profiles
        self._halos = []
        for h, p in zip(self.space.config.halos, profiles, strict=True):
            keys = [f"{h.name}.{name}" for name in p.params]
            self._halos.append(
                (
                    type(p).kernel,
                    keys,
                    self.space.free_columns(keys),
                    p.kernel_constants(self.space.geometry),
                    p.kernel_aux(),
                )
            )
        self._reduce = shape_loglike_exact if self.form == "exact" else shape_loglike_option7

    def _chunk(self, t: np.ndarray, vals: dict[str, np.ndarray]) -> np.ndarray:
        kappa, g1, g2 = np.zeros((3, t.shape[0], self.x.size))
        for kern, keys, cols, consts, aux in self._halos:
            # the halo's parameters in its profile's order
            pp = t[:, cols] if cols is not None else np.column_stack([vals[k] for k in keys])
            kern(pp, consts, self.x, self.y, aux, kappa, g1, g2)
        if self._gal is not None:
            return self._mixture_chunk(kappa, g1, g2)
        out = np.empty(t.shape[0])
        if self.epsilon:
            shape_loglike_epsilon(
                kappa, g1, g2, self._e1, self._e2, self._beta, self._sn,
                float(self.sigma) ** 2, out,
            )  # fmt: skip
            sel = self.log_selection(kappa * self._beta, (g1 + 1j * g2) * self._beta)
            return out if sel is None else out - np.sum(sel, axis=1)
        if self.noisy:
            shape_loglike_noisy(
                kappa, g1, g2, self._e1, self._e2, self._beta, self._sn,
                float(self.sigma) ** 2, self._log_trunc, self.log_norm, out,
            )  # fmt: skip
            return out
        self._reduce(
            kappa, g1, g2, self._e1, self._e2, self._root, self._beta, self._inv_s2,
            self.log_norm, out,
        )  # fmt: skip
        return out

    def _mixture_chunk(self, kappa, g1, g2) -> np.ndarray:
        """ln L of a chunk whose galaxies' redshifts are marginalised over β nodes: κ, γ at
        β = 1 (K, N) spread to the (galaxy, node) entries, each entry's terms by a compiled
        per-entry kernel, the mixture over nodes in numpy."""
        gal = self._gal
        kappa, g1, g2 = kappa[:, gal], g1[:, gal], g2[:, gal]
        terms = np.empty(kappa.shape)
        if self.epsilon:
            galaxy_loglike_epsilon(kappa, g1, g2, self._e1, self._e2, self._beta, self._sn,
                                   float(self.sigma) ** 2, terms)  # fmt: skip
        elif self.noisy:
            galaxy_loglike_noisy(kappa, g1, g2, self._e1, self._e2, self._beta, self._sn,
                                 float(self.sigma) ** 2, self._log_trunc, terms)  # fmt: skip
        else:
            kern = galaxy_loglike_exact if self.form == "exact" else galaxy_loglike_option7
            kern(kappa, g1, g2, self._e1, self._e2, self._root, self._beta, self._inv_s2, terms)
        b = self._beta
        return self._total(terms, kappa * b, (g1 + 1j * g2) * b) + self.log_norm


def compiled_available(space: ModelSpace) -> bool:
    """Whether every profile of the model has a compiled kernel (and numba is there)."""
    return USE_COMPILED and all(type(p).kernel is not None for p in space.profiles)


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
    if spec.exclude_regions:
        xy = (np.asarray(table[c], dtype=float) for c in ("x", "y"))
        inside = excluded(spec.regions, *xy)
        use &= ~inside
        if not use.any():
            raise BayeswlInputError(
                f"the excluded regions leave no galaxy ({int(inside.sum())} inside them)",
                source=space.config.source,
                key="likelihood.exclude_regions",
                value=", ".join(spec.exclude_regions),
            )
    uses_z = spec.z_source == "per_galaxy" or (
        spec.z_source == "photometric" and "z_pdf" not in table.colnames
    )
    if uses_z and "z" in table.colnames:
        no_z = ~np.isfinite(np.asarray(table["z"], dtype=float)) & use
        if no_z.any():
            warnings.warn(
                f"{source}: {int(no_z.sum())} of {int(use.sum())} galaxies without a usable z "
                f"left out (likelihood.z_source: {spec.z_source})",
                DroppedRowsWarning,
                stacklevel=2,
            )
            use &= ~no_z
            if not use.any():
                raise BayeswlInputError("no galaxy has a usable z", source=source, key="z")
    x = np.ascontiguousarray(np.asarray(table["x"], dtype=float)[use])
    y = np.ascontiguousarray(np.asarray(table["y"], dtype=float)[use])
    e = (np.asarray(table["e1"], dtype=float) + 1j * np.asarray(table["e2"], dtype=float))[use]
    beta, beta_weights = source_lensing(spec, table, use, space.geometry, source=source)
    ellipticity = catalogue_ellipticity(table, source=source)
    sigma, noise_sigma = shape_errors(spec, table, use, source=source)
    if spec.form == "exact" and ellipticity == "chi":
        out = (np.abs(e) >= 1.0) & (np.broadcast_to(noise_sigma, e.shape) == 0)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise BayeswlInputError(
                f"{int(out.sum())} shapes with |e| >= 1 and no measurement noise (first: row "
                f"{i}); the exact likelihood gives them probability 0 (give sigma_shape or a "
                "sigma_e column: with noise they keep their probability)",
                source=source,
                key="e1, e2",
                value=f"{e[i].real:.4g}, {e[i].imag:.4g}",
            )
    cls = CompiledLikelihood if compiled_available(space) else ShearLikelihood
    return cls(space, x, y, e, beta, sigma, None, noise_sigma, ellipticity, beta_weights)


def source_lensing(spec, table, use: np.ndarray, geometry, *, source: str):
    """(β, node weights) of the galaxies a fit uses, for ``likelihood.z_source``: one z (a
    float β, None); ``per_galaxy`` β(z_i), None; ``photometric`` ``z_nodes`` Gauss nodes in β
    (N, K) of each galaxy's PDF and their weights; ``population`` those of n(z) for every
    galaxy (:mod:`bayeswl.redshifts`)."""
    from . import redshifts
    from .config import NzSpec

    mode = spec.z_source
    if not isinstance(mode, str):
        return float(geometry.beta(float(mode))), None
    n = int(use.sum())
    if mode == "population":
        zg = redshifts.grid()
        nz = redshifts.population_density(zg, spec.n_z.kind, spec.n_z.z_med)[None, :]
        nodes, w = redshifts.beta_nodes(geometry, zg, nz, spec.z_nodes)
        shape = (n, spec.z_nodes)
        return np.broadcast_to(nodes, shape).copy(), np.broadcast_to(w, shape).copy()
    if mode == "photometric" and "z_pdf" in table.colnames:
        zg = np.asarray(table.meta.get("z_pdf_grid", []), dtype=float)
        pdf = np.asarray(table["z_pdf"], dtype=float)[use]
        if pdf.ndim != 2 or zg.shape != pdf.shape[1:] or not np.all(np.diff(zg) > 0):
            raise BayeswlInputError(
                "a z_pdf column needs meta z_pdf_grid: increasing redshifts, one per PDF entry",
                source=source, key="meta.z_pdf_grid", value=f"{zg.size} values for {pdf.shape}",
            )  # fmt: skip
        if not (np.all(np.isfinite(pdf)) and np.all(pdf >= 0)
                and np.all(np.trapezoid(pdf, zg, axis=1) > 0)):  # fmt: skip
            raise BayeswlInputError("photo-z PDFs must be finite, >= 0 and not all 0",
                                    source=source, key="z_pdf")  # fmt: skip
        nodes, w = redshifts.beta_nodes(geometry, zg, pdf, spec.z_nodes)
        return _behind(nodes, geometry, source), w
    if "z" not in table.colnames:
        raise BayeswlInputError(
            "per-galaxy redshifts asked for but the catalogue has no z",
            source=source,
            key="likelihood.z_source",
            value=mode,
        )
    z = np.asarray(table["z"], dtype=float)[use]
    if mode == "per_galaxy":
        return _behind(geometry.beta(z), geometry, source), None
    sigma = None
    if "z_err" in table.colnames:
        sigma = np.asarray(table["z_err"], dtype=float)[use]
        bad = ~(np.isfinite(sigma) & (sigma > 0))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise BayeswlInputError(f"{int(bad.sum())} photo-z errors not finite and > 0 "
                                    f"(first: row {i})", source=source, key="z_err",
                                    value=float(sigma[i]))  # fmt: skip
    elif not spec.photo_z_error > 0:
        raise BayeswlInputError(
            "photometric redshifts need their errors: a z_err column, or photo_z_error",
            source=source,
            key="likelihood.photo_z_error",
            value=spec.photo_z_error,
        )
    zg = redshifts.grid()
    nz = spec.n_z or NzSpec(kind="flat")
    prior = redshifts.population_density(zg, nz.kind, nz.z_med)
    pdf = redshifts.galaxy_pdfs(zg, z, sigma, spec.photo_z_error, prior)
    nodes, w = redshifts.beta_nodes(geometry, zg, pdf, spec.z_nodes)
    return _behind(nodes, geometry, source), w


def _behind(beta: np.ndarray, geometry, source: str) -> np.ndarray:
    if not np.any(beta > 0):
        raise BayeswlInputError(
            f"no galaxy lies behind the lens (z_lens = {geometry.z_lens:g})", source=source, key="z"
        )
    return beta


def catalogue_ellipticity(table, *, source: str) -> str:
    """The shape convention of a catalogue (``meta["ellipticity"]``: ``"chi"``, the default, or
    ``"epsilon"``): its e1, e2 are χ either way; its σ columns and a fit's σ_int are in this
    convention."""
    conv = table.meta.get("ellipticity", "chi")
    if conv not in ("chi", "epsilon"):
        raise BayeswlInputError("unknown shape convention; known: chi, epsilon", source=source,
                                key="meta.ellipticity", value=str(conv))  # fmt: skip
    return str(conv)


def shape_errors(spec, table, use: np.ndarray, *, source: str):
    """(σ, σ_n) of :class:`ShearLikelihood` for a model's likelihood settings and a catalogue.

    option 7: σ = √(σ_int² + σ_n²) in the source plane (Lenstool), σ_n unused; a
    ``sigma_total`` column (from survey weights) is that σ. exact: σ = σ_int, and σ_n the
    image-plane noise: the model's ``sigma_shape`` or, where the catalogue has one (and
    ``use_shape_errors``), its per-galaxy ``sigma_e``, or from ``sigma_total`` the noise part
    √(σ_total² − σ_int²) (:func:`noise_from_total`: weights w = 1/(σ_n² + σ_int²), as lensfit,
    HSC and DES define them). Columns per component, in the catalogue's shape convention.
    """
    noise_sigma: np.ndarray | float = spec.sigma_shape
    sigma: np.ndarray | float = spec.sigma if spec.form == "option7" else spec.sigma_int
    col = shape_error_column(spec, table)
    if col is not None:
        s = np.asarray(table[col], dtype=float)[use]
        bad = ~(np.isfinite(s) & ((s > 0) if col == "sigma_total" else (s >= 0)))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise BayeswlInputError(
                f"{int(bad.sum())} per-galaxy shape errors not finite and "
                f"{'> 0' if col == 'sigma_total' else '>= 0'} (first: row {i})",
                source=source,
                key=col,
                value=float(s[i]),
            )
        if col == "sigma_total" and spec.form == "option7":
            sigma, noise_sigma = s, 0.0
        elif col == "sigma_total":
            noise_sigma = noise_from_total(s, spec.sigma_int, source=source)
        elif spec.form == "option7":
            sigma = np.hypot(spec.sigma_int, s)
        else:
            noise_sigma = s
    return sigma, noise_sigma


#: σ_total below σ_int by less than this fraction is σ_int (rounding in 1/√w), silently
TOTAL_TOLERANCE = 1e-9


def noise_from_total(total: np.ndarray, sigma_int: float, *, source: str) -> np.ndarray:
    """σ_n = √(σ_total² − σ_int²) per galaxy: the measurement-noise part of a total per-
    component σ (a survey weight 1/σ_total²). A σ_total below σ_int (the weights were made with
    a smaller σ_int than the fit's) is taken as no noise, with one warning line."""
    low = total < sigma_int * (1.0 - TOTAL_TOLERANCE)
    if low.any():
        warnings.warn(
            f"{source}: {int(low.sum())} of {total.size} galaxies have 1/sqrt(weight) below "
            f"likelihood.sigma_int = {sigma_int:g} (smallest {float(total.min()):.4g}): taken as "
            "no measurement noise; is sigma_int the one the survey's weights were made with?",
            stacklevel=3,
        )
    return np.sqrt(np.maximum(total * total - sigma_int * sigma_int, 0.0))


def shape_error_column(spec, table) -> str | None:
    """The catalogue column that gives per-galaxy shape errors to a fit (``sigma_total``, which
    replaces σ_int, before ``sigma_e``), or None where the model's σ_int and sigma_shape are
    all there is (no such column, or ``use_shape_errors: false``)."""
    if not spec.use_shape_errors:
        return None
    return next((c for c in ("sigma_total", "sigma_e") if c in table.colnames), None)
