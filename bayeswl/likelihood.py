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

from . import noise
from ._numba import HAVE_NUMBA, njit
from .catalogue import DroppedRowsWarning
from .errors import BayeswlInputError
from .lensing import (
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
    (:mod:`bayeswl.noise`) wherever it is > 0; option 7 ignores it.
    """

    space: ModelSpace
    x: np.ndarray
    y: np.ndarray
    e: np.ndarray  # complex observed χ ellipticities
    beta: np.ndarray | float
    sigma: np.ndarray | float  # per component, scalar or per galaxy (N,)
    form: str | None = None
    sigma_noise: np.ndarray | float = 0.0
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
        self._beta = np.broadcast_to(np.asarray(self.beta, dtype=float), self.x.shape).copy()
        sig = np.broadcast_to(np.asarray(self.sigma, dtype=float), self.x.shape)
        self._inv_s2 = 1.0 / sig**2
        sn = np.broadcast_to(np.asarray(self.sigma_noise, dtype=float), self.x.shape)
        self.noisy = self.form == "exact" and bool(np.any(sn > 0))
        if self.noisy:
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
        self._step = chunk_size(self.x.size)

    @property
    def n_components(self) -> int:
        return 2 * self.e.size

    def shape_terms(self, kappa: np.ndarray, gamma: np.ndarray) -> np.ndarray:
        """Σ_i of the point-dependent terms of ln L, (K,), for total κ and γ (K, N) (β in)."""
        om = 1.0 - kappa
        if self.noisy:  # log_norm holds the constants of every galaxy's density
            sigma_int = float(self.sigma)
            dens = noise.log_density(self.e, gamma, om, sigma_int, self._sn)
            return np.sum(dens, axis=1) - self.log_norm
        g1, g2 = gamma.real, gamma.imag
        n1, n2, den = transform_components(self._e1, self._e2, g1, g2, om, -1.0)
        s1, s2 = n1 / den, n2 / den
        chi_s2 = s1 * s1 + s2 * s2
        out = -0.5 * np.sum(chi_s2 * self._inv_s2, axis=1)
        if self.form == "exact":
            with np.errstate(divide="ignore", invalid="ignore"):
                lj = delens_log_jacobian(self._e1, self._e2, self._root, g1, g2, om, den)
            out += np.sum(lj, axis=1)
        return out

    def no_lens_logl(self) -> float:
        """ln L of the same galaxies with no lens (κ = γ = 0 everywhere): the no-lens model has
        no parameters, so this is its evidence ln Z exactly (same form, σ, noise, selection)."""
        zero = np.zeros((1, self.x.size))
        with np.errstate(all="ignore"):
            return float(self.shape_terms(zero, zero.astype(complex))[0]
                         + self.log_norm)  # fmt: skip

    def _chunk(self, t: np.ndarray, vals: dict[str, np.ndarray]) -> np.ndarray:
        with np.errstate(all="ignore"):  # non-finite values become -inf in batch()
            kappa, gamma = total_kappa_gamma(
                self.space.halos(t, values=vals), self.x, self.y, self.beta, self.space.geometry
            )
            return self.shape_terms(kappa, gamma) + self.log_norm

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
    """The compiled reduction over galaxies of :meth:`ShearLikelihood.shape_terms`.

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
    if code == 4:  # near a critical curve: two proposals continuous in g, balanced
        sn = math.sqrt(sigma_n2)
        start = _GH_START[1]
        stop = start + _GH_N[1]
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
        out = np.empty(t.shape[0])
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
    if spec.z_source == "per_galaxy" and "z" in table.colnames:
        no_z = ~np.isfinite(np.asarray(table["z"], dtype=float)) & use
        if no_z.any():
            warnings.warn(
                f"{source}: {int(no_z.sum())} of {int(use.sum())} galaxies without a usable z "
                "left out (likelihood.z_source: per_galaxy)",
                DroppedRowsWarning,
                stacklevel=2,
            )
            use &= ~no_z
            if not use.any():
                raise BayeswlInputError("no galaxy has a usable z", source=source, key="z")
    x = np.ascontiguousarray(np.asarray(table["x"], dtype=float)[use])
    y = np.ascontiguousarray(np.asarray(table["y"], dtype=float)[use])
    e = (np.asarray(table["e1"], dtype=float) + 1j * np.asarray(table["e2"], dtype=float))[use]
    if spec.z_source == "per_galaxy":
        if "z" not in table.colnames:
            raise BayeswlInputError(
                "per-galaxy redshifts asked for but the catalogue has no z",
                source=source,
                key="likelihood.z_source",
                value="per_galaxy",
            )
        beta = space.geometry.beta(np.asarray(table["z"], dtype=float)[use])
        if not np.any(beta > 0):
            raise BayeswlInputError(
                f"no galaxy lies behind the lens (z_lens = {space.config.z_lens:g})",
                source=source,
                key="z",
            )
    else:
        beta = float(space.geometry.beta(float(spec.z_source)))
    sigma, noise_sigma = shape_errors(spec, table, use, source=source)
    if spec.form == "exact":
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
    return cls(space, x, y, e, beta, sigma, None, noise_sigma)


def shape_errors(spec, table, use: np.ndarray, *, source: str):
    """(σ, σ_n) of :class:`ShearLikelihood` for a model's likelihood settings and a catalogue.

    option 7: σ = √(σ_int² + σ_n²) in the source plane (Lenstool), σ_n unused. exact: σ =
    σ_int, and σ_n the image-plane noise: the model's ``sigma_shape`` or, where the catalogue
    has one (and ``use_shape_errors``), its per-galaxy ``sigma_e``. A ``sigma_total`` column is
    a total source-plane σ in both forms (no convolution). Columns per component, χ units.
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
        if col == "sigma_total":
            sigma, noise_sigma = s, 0.0
        elif spec.form == "option7":
            sigma = np.hypot(spec.sigma_int, s)
        else:
            noise_sigma = s
    return sigma, noise_sigma


def shape_error_column(spec, table) -> str | None:
    """The catalogue column that gives per-galaxy shape errors to a fit (``sigma_total``, which
    replaces σ_int, before ``sigma_e``), or None where the model's σ_int and sigma_shape are
    all there is (no such column, or ``use_shape_errors: false``)."""
    if not spec.use_shape_errors:
        return None
    return next((c for c in ("sigma_total", "sigma_e") if c in table.colnames), None)
