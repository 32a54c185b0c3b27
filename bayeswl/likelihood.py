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
shapes in one compiled loop (:mod:`bayeswl.shape_kernels`). The compiled path is used whenever
every profile has a kernel. What a catalogue gives them (β, σ, noise, convention) is read by
:mod:`bayeswl.likelihood_inputs`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import get_args

import numpy as np

from . import epsilon_density, epsilon_selection, noise
from ._numba import use_compiled
from .catalogue import DroppedRowsWarning
from .config import LikelihoodSpec
from .errors import BayeswlInputError
from .lensing import (
    chi_to_epsilon,
    delens_log_jacobian,
    total_kappa_gamma,
    transform_components,
)
from .likelihood_inputs import catalogue_ellipticity, shape_errors, source_lensing
from .model import ModelSpace
from .regions import excluded
from .shape_kernels import (
    galaxy_loglike_epsilon,
    galaxy_loglike_exact,
    galaxy_loglike_noisy,
    galaxy_loglike_option7,
    shape_loglike_epsilon,
    shape_loglike_exact,
    shape_loglike_noisy,
    shape_loglike_option7,
)

#: the likelihood forms a model may ask for (``likelihood.form``), as the model file's schema
#: lists them; checked again here for likelihoods built in Python with an explicit ``form``
FORMS = get_args(LikelihoodSpec.model_fields["form"].annotation)

#: A point of a noisy exact form (χ convolved, or ε) whose ln L, taken with the lower-order
#: rule next to critical curves (``SCREEN_CODE`` of bayeswl.noise, bayeswl.epsilon_density), is
#: more than this below ln L of no lens keeps that value; every other point is taken at full
#: order. Such a point is at least ~100 nats below any posterior mass (ln L_max ≥ ln L_no-lens
#: − a few nats wherever the prior allows a lens as light as the data say), and the lower rule
#: moves a galaxy's ln p by ≲ 0.2 (χ) or ≲ 1 (ε), so neither the posterior nor ln Z changes;
#: prior draws of massive halos, with tens of galaxies near a critical curve, cost ~6× less
#: (docs/calibration.md, "Screened points").
SCREEN_MARGIN = 100.0

#: Parameter points evaluated at once at most: a whole walk queue (40 chains) in one call.
CHUNK = 64
#: ... and fewer for large catalogues: chunk × N galaxies ≤ this (each of the κ, γ₁, γ₂ arrays of
#: a chunk then takes ≤ 16 MiB; the numpy path's temporaries several times that)
CHUNK_ELEMENTS = 1 << 21


def chunk_size(n_galaxies: int) -> int:
    """Points per chunk for a catalogue of ``n_galaxies``: :data:`CHUNK`, or fewer so that a
    chunk holds at most :data:`CHUNK_ELEMENTS` galaxy-points (at least one point)."""
    return max(1, min(CHUNK, CHUNK_ELEMENTS // max(n_galaxies, 1)))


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
    #: ln L below which a noisy point keeps its screened value (−∞: no screening)
    screen_logl: float = field(init=False)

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
        self.screen_logl = -math.inf
        if self.noisy:
            self.screen_logl = self.no_lens_logl() - SCREEN_MARGIN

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

    def galaxy_terms(
        self, kappa: np.ndarray, gamma: np.ndarray, *, screened: bool = False
    ) -> np.ndarray:
        """The point-dependent terms of each galaxy's ln p, (K, N), for total κ and γ (K, N)
        (β in); ln L = Σ_i of them + ``log_norm``. ``screened``: noisy galaxies next to a
        critical curve take the lower-order rule (:data:`SCREEN_MARGIN`)."""
        om = 1.0 - kappa
        if self.epsilon:  # every galaxy's density is whole
            top = epsilon_density.SCREEN_CODE if screened else epsilon_density.TOP_CODE
            return epsilon_density.log_density(self._eps, gamma, om, float(self.sigma), self._sn,
                                               max_code=top)  # fmt: skip
        if self.noisy:  # log_norm holds the constants of every galaxy's density
            top = noise.SCREEN_CODE if screened else noise.TOP_CODE
            dens = noise.log_density(self._ec, gamma, om, float(self.sigma), self._sn,
                                     max_code=top)  # fmt: skip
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
            screened = self.screen_logl > -math.inf
            terms = self.galaxy_terms(kappa, gamma, screened=screened)
            logl = self._total(terms, kappa, gamma) + self.log_norm
            redo = np.flatnonzero(logl > self.screen_logl) if screened else []
            if len(redo):  # (points where no rule was lowered get the same value again)
                k, g = kappa[redo], gamma[redo]
                logl[redo] = self._total(self.galaxy_terms(k, g), k, g) + self.log_norm
            return logl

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
                    p.kernel_aux(self.space.fixed_values(h.name)),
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
            sel = self.log_selection(kappa * self._beta, (g1 + 1j * g2) * self._beta)
            offset = np.zeros(t.shape[0]) if sel is None else -np.sum(sel, axis=1)
            si2 = float(self.sigma) ** 2
            shape_loglike_epsilon(kappa, g1, g2, self._e1, self._e2, self._beta, self._sn, si2,
                                  offset, self.screen_logl, out)  # fmt: skip
            return out
        if self.noisy:
            shape_loglike_noisy(
                kappa, g1, g2, self._e1, self._e2, self._beta, self._sn,
                float(self.sigma) ** 2, self._log_trunc, self.log_norm, self.screen_logl, out,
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
        if self.epsilon or self.noisy:
            return self._screened_mixture(kappa, g1, g2)
        terms = np.empty(kappa.shape)
        kern = galaxy_loglike_exact if self.form == "exact" else galaxy_loglike_option7
        kern(kappa, g1, g2, self._e1, self._e2, self._root, self._beta, self._inv_s2, terms)
        b = self._beta
        return self._total(terms, kappa * b, (g1 + 1j * g2) * b) + self.log_norm

    def _screened_mixture(self, kappa, g1, g2) -> np.ndarray:
        """The mixture's ln L of noisy entries: first with the lower-order rule next to
        critical curves, then at full order the points above :attr:`screen_logl` whose rule
        was lowered (one pass at full order where nothing is screened)."""
        rules = epsilon_density if self.epsilon else noise
        screened = self.screen_logl > -math.inf
        reduced = np.zeros(kappa.shape[0], dtype=np.int64)
        code = rules.SCREEN_CODE if screened else rules.TOP_CODE
        logl = self._mixture_points(kappa, g1, g2, code, reduced)
        if not screened:
            return logl
        redo = np.flatnonzero((reduced > 0) & (logl > self.screen_logl))
        if redo.size:
            sub = (np.ascontiguousarray(v[redo]) for v in (kappa, g1, g2))
            logl[redo] = self._mixture_points(*sub, rules.TOP_CODE, np.zeros(redo.size, np.int64))
        return logl

    def _mixture_points(self, kappa, g1, g2, max_code, reduced) -> np.ndarray:
        terms = np.empty(kappa.shape)
        b, si2 = self._beta, float(self.sigma) ** 2
        if self.epsilon:
            galaxy_loglike_epsilon(kappa, g1, g2, self._e1, self._e2, b, self._sn, si2,
                                   max_code, reduced, terms)  # fmt: skip
        else:
            galaxy_loglike_noisy(kappa, g1, g2, self._e1, self._e2, b, self._sn, si2,
                                 self._log_trunc, max_code, reduced, terms)  # fmt: skip
        return self._total(terms, kappa * b, (g1 + 1j * g2) * b) + self.log_norm


def compiled_available(space: ModelSpace) -> bool:
    """Whether every profile of the model has a compiled kernel that serves it (the model fixes
    what :attr:`~bayeswl.profiles.base.HaloProfile.kernel_fixed` names) and compiled kernels
    are in use (numba is there, outside :func:`bayeswl._numba.numpy_reference`)."""
    return use_compiled() and all(
        p.compiled_for(space.fixed_values(h.name))
        for h, p in zip(space.config.halos, space.profiles, strict=True)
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
