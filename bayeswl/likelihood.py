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
from dataclasses import dataclass, field

import numpy as np

from ._numba import HAVE_NUMBA, njit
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
    """

    space: ModelSpace
    x: np.ndarray
    y: np.ndarray
    e: np.ndarray  # complex observed χ ellipticities
    beta: np.ndarray | float
    sigma: np.ndarray | float  # per component, scalar or per galaxy (N,)
    form: str | None = None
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
        self.log_norm = log_normalisation(self.sigma, self.e, self.form)
        self._step = chunk_size(self.x.size)

    @property
    def n_components(self) -> int:
        return 2 * self.e.size

    def shape_terms(self, kappa: np.ndarray, gamma: np.ndarray) -> np.ndarray:
        """Σ_i of the point-dependent terms of ln L, (K,), for total κ and γ (K, N) (β in)."""
        om = 1.0 - kappa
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
    x = np.ascontiguousarray(np.asarray(table["x"], dtype=float)[use])
    y = np.ascontiguousarray(np.asarray(table["y"], dtype=float)[use])
    e = (np.asarray(table["e1"], dtype=float) + 1j * np.asarray(table["e2"], dtype=float))[use]
    if spec.form == "exact" and np.any(np.abs(e) >= 1.0):
        i = int(np.flatnonzero(np.abs(e) >= 1.0)[0])
        raise BayeswlInputError(
            f"{int(np.sum(np.abs(e) >= 1.0))} shapes with |e| >= 1 (first: row {i}); the exact "
            "likelihood needs |e| < 1",
            source=source,
            key="e1, e2",
            value=f"{e[i].real:.4g}, {e[i].imag:.4g}",
        )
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
    sigma: np.ndarray | float = spec.sigma
    for col in ("sigma_total", "sigma_e") if spec.use_shape_errors else ():
        if col in table.colnames:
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
            sigma = s if col == "sigma_total" else np.hypot(spec.sigma_int, s)
            break
    cls = CompiledLikelihood if compiled_available(space) else ShearLikelihood
    return cls(space, x, y, e, beta, sigma)
