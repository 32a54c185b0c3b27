"""A fitted halo model as a parameter space: names, the unit-cube transform, halos from points.

Built from a :class:`~bayeswl.config.ModelConfig`. Points are arrays of shape (K, D) over the D
free parameters (``halo.param`` names in :attr:`ModelSpace.names`); everything here is vectorised
over K. This layer knows profiles and priors, nothing about samplers or files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .config import ModelConfig
from .cosmology import LensGeometry, make_cosmology
from .errors import BayeswlInputError
from .lensing import Halo
from .priors import Circle, Fixed, Prior, Uniform, uniform_star_probability
from .profiles import get_profile


@dataclass(frozen=True)
class _Block:
    """A prior acting on the columns ``cols`` of a point, producing ``targets``."""

    prior: Prior
    cols: tuple[int, ...]
    targets: tuple[str, ...]


def _columns(cols) -> slice | np.ndarray:
    """Column indices as a slice where they are consecutive (a view, cheaper than a gather)."""
    idx = np.fromiter(cols, dtype=int)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


@dataclass
class ModelSpace:
    config: ModelConfig
    names: list[str] = field(init=False)
    _blocks: list[_Block] = field(init=False, repr=False)
    _groups: list = field(init=False, repr=False)
    _joint: list = field(init=False, repr=False)
    _free: list = field(init=False, repr=False)
    _fixed: list = field(init=False, repr=False)
    _derived: list = field(init=False, repr=False)

    def __post_init__(self):
        names, blocks = [], []
        for h in self.config.halos:
            for pname, prior in h.priors.items():
                if isinstance(prior, Circle):
                    targets = (f"{h.name}.x", f"{h.name}.y")
                elif isinstance(prior, Fixed):
                    blocks.append(_Block(prior, (), (f"{h.name}.{pname}",)))
                    continue
                else:
                    targets = (f"{h.name}.{pname}",)
                cols = tuple(range(len(names), len(names) + len(targets)))
                names += list(targets)
                blocks.append(_Block(prior, cols, targets))
        self.names = names
        self._blocks = blocks
        # one vectorised call per 1-D prior class (a few numpy ops whatever D is); joint
        # priors (circles) are applied block by block
        groups: dict[type, list[_Block]] = {}
        for b in blocks:
            if len(b.cols) == 1:
                groups.setdefault(type(b.prior), []).append(b)
        self._groups = [
            (
                cls,
                _columns(b.cols[0] for b in bs),
                [np.array(a) for a in zip(*(b.prior.args for b in bs), strict=True)],
            )
            for cls, bs in groups.items()
        ]
        self._joint = [
            (b.prior, slice(b.cols[0], b.cols[-1] + 1)) for b in blocks if len(b.cols) > 1
        ]
        # what values() returns, precomputed: (name, column) of free parameters, (name, value)
        # of fixed ones, (concentration, mass, profile class, rule) of concentrations that a
        # rule of the profile derives from the mass
        self._free = [
            (t, c) for b in blocks if b.cols for c, t in zip(b.cols, b.targets, strict=True)
        ]
        self._fixed = [(b.targets[0], b.prior.value) for b in blocks if not b.cols]
        self._derived = []
        for h in self.config.halos:
            if h.concentration_rule:
                p = get_profile(h.profile)
                conc, mass = f"{h.name}.{p.concentration_param}", f"{h.name}.{p.mass_param}"
                self._derived.append((conc, mass, p, h.concentration_rule))

    @property
    def ndim(self) -> int:
        return len(self.names)

    def prior_cdf(self, v: np.ndarray) -> dict[str, np.ndarray]:
        """The prior CDF at points v (K, D) of every free parameter with a one-dimensional
        prior (not a circle's x and y), (K,) each: for truths drawn from the prior, uniform."""
        v = np.atleast_2d(v)
        return {
            b.targets[0]: np.asarray(b.prior.cdf(v[:, b.cols[0]]), dtype=float)
            for b in self._blocks
            if len(b.cols) == 1 and hasattr(b.prior, "cdf")
        }

    @cached_property
    def geometry(self) -> LensGeometry:
        return LensGeometry(self.config.z_lens, make_cosmology(self.config.cosmology))

    def transform(self, u: np.ndarray) -> np.ndarray:
        """Unit cube (K, D) → parameters (K, D)."""
        u = np.atleast_2d(u)
        v = np.empty_like(u, dtype=float)
        for cls, cols, args in self._groups:
            v[:, cols] = cls.ppf(u[:, cols], *args)
        for prior, cols in self._joint:
            v[:, cols] = prior.transform(u[:, cols])
        return v

    def log_prior(self, v: np.ndarray) -> np.ndarray:
        """ln π(v) of the untruncated product prior, shape (K,)."""
        v = np.atleast_2d(v)
        out = np.zeros(v.shape[0])
        for b in self._blocks:
            if b.cols:
                out += b.prior.log_density(v[:, list(b.cols)])
        return out

    def values(self, v: np.ndarray) -> dict[str, np.ndarray]:
        """Every parameter ``halo.param`` (free, fixed and derived) as (K,) arrays."""
        v = np.atleast_2d(v)
        k = v.shape[0]
        out: dict[str, np.ndarray] = {t: v[:, c] for t, c in self._free}
        for t, value in self._fixed:
            out[t] = np.full(k, value)
        for conc, mass, prof, rule in self._derived:
            out[conc] = prof.concentration(rule, out[mass], self.geometry.h)
        return out

    def fixed_values(self, halo: str) -> dict[str, float]:
        """The fixed parameters of halo ``halo`` (its name in the model): parameter → value."""
        prefix = f"{halo}."
        return {t[len(prefix) :]: float(v) for t, v in self._fixed if t.startswith(prefix)}

    def periodic_columns(self) -> list[int]:
        """The columns of :meth:`periodic_ranges`."""
        return list(self.periodic_ranges())

    def periodic_ranges(self) -> dict[int, tuple[float, float]]:
        """The columns whose unit-cube coordinate is periodic: a parameter on which its
        profile's κ and γ depend periodically (:attr:`HaloProfile.periods`) with a plain uniform
        prior spanning a whole number of periods, so that u → 0 and u → 1 are the same lens
        (``angle: uniform(0, 180)`` of an SIE or PE-NFW). The sampler then wraps that coordinate
        instead of treating u = 0 and 1 as walls. Column → (the prior's lower end, the
        period)."""
        cols = {}
        for h, prof in zip(self.config.halos, self.profiles, strict=True):
            for pname, period in prof.periods.items():
                prior = h.priors.get(pname)
                if type(prior) is not Uniform:
                    continue
                turns = (prior.hi - prior.lo) / period
                if round(turns) >= 1 and abs(turns - round(turns)) < 1e-9:
                    cols[self.names.index(f"{h.name}.{pname}")] = (prior.lo, period)
        return cols

    def free_columns(self, keys: list[str]) -> np.ndarray | None:
        """The columns of a point that :meth:`values` returns for ``keys`` unchanged, or None
        when any of them is fixed or derived (then only :meth:`values` has it)."""
        derived = {d[0] for d in self._derived}
        if any(k not in self.names or k in derived for k in keys):
            return None
        return np.array([self.names.index(k) for k in keys])

    def halos(self, v: np.ndarray, *, values: dict[str, np.ndarray] | None = None) -> list[Halo]:
        """The model's halos at points ``v`` (or at already computed :meth:`values`)."""
        vals = self.values(v) if values is None else values
        return [
            Halo(prof, {p: vals[f"{h.name}.{p}"] for p in prof.params})
            for h, prof in zip(self.config.halos, self.profiles, strict=True)
        ]

    @cached_property
    def profiles(self) -> list:
        """One profile instance per halo of the model, in order."""
        return [get_profile(h.profile) for h in self.config.halos]

    def allowed(self, v: np.ndarray, *, values: dict[str, np.ndarray] | None = None) -> np.ndarray:
        """Boolean (K,): every statement holds."""
        v = np.atleast_2d(v)
        ok = np.ones(v.shape[0], dtype=bool)
        if self.config.statements:
            vals = self.values(v) if values is None else values
            for st in self.config.statements:
                ok &= st.holds(vals)
        return ok

    def prior_of(self, name: str) -> Prior | None:
        for b in self._blocks:
            if name in b.targets:
                return b.prior
        return None

    def log_prior_volume(self, n_mc: int = 400_000, seed: int = 12345) -> tuple[float, float]:
        """ln V and its 1σ error: the prior mass where every statement holds.

        Exact (error 0) when the statements compare one parameter with others, each appearing
        once, all with plain uniform priors (``main.m200 > sub1.m200``, ``main.m200 > sub2.m200``:
        :func:`~bayeswl.priors.uniform_star_probability`); otherwise Monte Carlo with ``n_mc``
        prior draws at a fixed seed (error from the binomial variance).
        """
        if not self.config.statements:
            return 0.0, 0.0
        star = self._uniform_star()
        if star is not None:
            frac, err = uniform_star_probability(*star), 0.0
        else:
            rng = np.random.default_rng(seed)
            frac = float(self.allowed(self.transform(rng.uniform(size=(n_mc, self.ndim)))).mean())
            err = float(np.sqrt((1 - frac) / (frac * n_mc))) if frac > 0 else 0.0
        if frac == 0.0:
            raise BayeswlInputError(
                "the statements exclude the whole prior",
                source=self.config.source,
                key="statements",
            )
        return float(np.log(frac)), err

    def _uniform_star(self) -> tuple[Uniform, list[tuple[Uniform, bool]]] | None:
        """The statements as (prior of A, [(prior of B_i, A > B_i?)]) when they all compare one
        parameter A with distinct others B_i, every one a free parameter with a plain uniform
        prior (so independent); None otherwise."""
        statements = self.config.statements
        shared = set.intersection(*({st.left, st.right} for st in statements))
        for centre in sorted(shared):
            others = [
                (st.right, st.op in (">", ">="))
                if st.left == centre
                else (st.left, st.op in ("<", "<="))
                for st in statements
            ]
            names = [centre] + [name for name, _ in others]
            priors = [self.prior_of(name) for name in names]
            if len(set(names)) == len(names) and all(type(p) is Uniform for p in priors):
                return priors[0], [(p, g) for p, (_, g) in zip(priors[1:], others, strict=True)]
        return None

    def check_truth(self, truth: dict[str, dict]) -> None:
        """Raise if a true value (from a simulated catalogue) lies outside its prior's support."""
        for name in self.names:
            halo, param = name.split(".")
            if halo not in truth or param not in truth[halo]:
                continue
            prior = self.prior_of(name)
            if isinstance(prior, Circle):
                pt = np.array([[truth[halo]["x"], truth[halo]["y"]]])
                key = f"halos.{halo}.position"
                shown = (truth[halo]["x"], truth[halo]["y"])
            else:
                pt = np.array([[truth[halo][param]]])
                key = f"halos.{halo}.{param}"
                shown = truth[halo][param]
            if not bool(prior.contains(pt)[0]):
                raise BayeswlInputError(
                    "the prior excludes the true value",
                    source=self.config.source,
                    key=key,
                    value=shown,
                )
