"""Declarative priors, their unit-cube transforms, and statements between parameters.

A prior is written in YAML as ``gaussian(mu, sigma)``, ``uniform(lo, hi)``,
``log_uniform(lo, hi)``, ``fixed(value)`` or, for a halo's ``position``, ``circle(x0, y0, radius)``
(uniform inside a disc). Every prior is a normalised density on its support. All transforms are
vectorised: an array of unit-cube points of shape (K, d) maps to (K, d).

Statements (``main.m200 > sub1.m200``) truncate the joint prior. The sampler sees ln L = −∞ where a
statement fails, so the evidence it returns is ∫_allowed L π = V Z, V the prior mass of the allowed
region; :meth:`bayeswl.model.ModelSpace.log_prior_volume` (exact where possible, else Monte
Carlo) gives ln V, and the fit reports ln Z = ln Z_sampler − ln V, the evidence under the
renormalised prior.
"""

from __future__ import annotations

import itertools
import operator
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy import special

from ._numba import njit
from .errors import BayeswlInputError

_CALL = re.compile(r"^\s*([a-z_]+)\s*\(\s*(.*?)\s*\)\s*$")


@dataclass(frozen=True)
class Prior:
    """Base class: a prior on ``ndim`` consecutive parameters.

    One-dimensional priors define ``ppf(u, *args)`` (vectorised, used by the model space to
    transform all priors of a class in one call) and ``args``; ``transform`` follows from them.
    """

    ndim: ClassVar[int] = 1

    def transform(self, u: np.ndarray) -> np.ndarray:  # (K, ndim) -> (K, ndim)
        return self.ppf(u, *self.args)

    def log_density(self, v: np.ndarray) -> np.ndarray:  # (K, ndim) -> (K,)
        raise NotImplementedError

    def contains(self, v: np.ndarray) -> np.ndarray:
        return np.isfinite(self.log_density(np.atleast_2d(v)))

    @property
    def bounds(self) -> tuple[float, float]:
        return (-np.inf, np.inf)


@dataclass(frozen=True)
class Gaussian(Prior):
    mu: float
    sigma: float

    def __post_init__(self):
        if not self.sigma > 0:
            raise ValueError(f"sigma must be > 0, got {self.sigma}")

    @staticmethod
    def ppf(u, mu, sigma):
        return mu + sigma * special.ndtri(u)

    @property
    def args(self):
        return (self.mu, self.sigma)

    def log_density(self, v):
        from scipy import stats  # not at import: scipy.stats is ~1/4 of a fit's start-up

        return stats.norm.logpdf(v[:, 0], self.mu, self.sigma)

    def cdf(self, v):
        return special.ndtr((np.asarray(v) - self.mu) / self.sigma)


@dataclass(frozen=True)
class Uniform(Prior):
    lo: float
    hi: float

    def __post_init__(self):
        if not self.lo < self.hi:
            raise ValueError(f"needs lo < hi, got lo={self.lo:g}, hi={self.hi:g}")

    @staticmethod
    def ppf(u, lo, hi):
        return lo + (hi - lo) * u

    @property
    def args(self):
        return (self.lo, self.hi)

    def log_density(self, v):
        inside = (v[:, 0] >= self.lo) & (v[:, 0] <= self.hi)
        return np.where(inside, -np.log(self.hi - self.lo), -np.inf)

    def cdf(self, v):
        return np.clip((np.asarray(v) - self.lo) / (self.hi - self.lo), 0.0, 1.0)

    @property
    def bounds(self):
        return (self.lo, self.hi)


@dataclass(frozen=True)
class LogUniform(Uniform):
    """Uniform in ln of the parameter between lo > 0 and hi."""

    def __post_init__(self):
        if not 0 < self.lo < self.hi:
            raise ValueError(f"needs 0 < lo < hi, got lo={self.lo:g}, hi={self.hi:g}")

    @staticmethod
    def ppf(u, lo, hi):
        return lo * (hi / lo) ** u

    def log_density(self, v):
        from scipy import stats  # lazily, as Gaussian.log_density

        return stats.loguniform.logpdf(v[:, 0], self.lo, self.hi)

    def cdf(self, v):
        from scipy import stats

        return stats.loguniform.cdf(np.asarray(v), self.lo, self.hi)


@dataclass(frozen=True)
class Fixed(Prior):
    value: float
    ndim: ClassVar[int] = 0

    def transform(self, u):
        return np.empty((u.shape[0], 0))

    def log_density(self, v):
        return np.zeros(v.shape[0])

    @property
    def bounds(self):
        return (self.value, self.value)


@njit
def concentric_disc(u, x0, y0, radius):
    """(K, 2) unit-square points → the disc of ``radius`` about (x0, y0): the concentric map.

    numpy array code, compiled as it stands where numba is there (one call costs ~2 µs instead
    of ~20 µs of numpy calls on the sampler's ~20-point batches; the same numbers bit for bit).
    """
    a = 2.0 * u[:, 0] - 1.0
    b = 2.0 * u[:, 1] - 1.0
    outer_a = np.abs(a) > np.abs(b)
    r = np.where(outer_a, a, b)  # |r| >= the other coordinate, so r = 0 only at the centre
    t = np.where(outer_a, b, a) / np.where(r == 0.0, 1.0, r)
    phi = np.where(outer_a, (np.pi / 4) * t, np.pi / 2 - (np.pi / 4) * t)
    r = r * radius
    out = np.empty((u.shape[0], 2))
    out[:, 0] = x0 + r * np.cos(phi)
    out[:, 1] = y0 + r * np.sin(phi)
    return out


#: the largest circle prior [arcsec] (a few degrees: its area must stay a float)
MAX_RADIUS = 1e5


@dataclass(frozen=True)
class Circle(Prior):
    """Uniform inside the disc of ``radius`` about (x0, y0): a joint prior on (x, y)."""

    x0: float
    y0: float
    radius: float
    ndim: ClassVar[int] = 2

    def __post_init__(self):
        if not 0 < self.radius <= MAX_RADIUS:
            raise ValueError(f"radius must be in (0, {MAX_RADIUS:g}] arcsec, got {self.radius}")

    def transform(self, u):
        """Shirley & Chiu (1997) concentric map of the unit square onto the disc.

        It preserves area (uniform in the square -> uniform in the disc) and maps the square's
        centre to the disc's centre, so a posterior blob near (x0, y0) stays a compact blob in the
        unit cube. The polar map (r = R sqrt(u0), phi = 2 pi u1) would spread such a blob into a
        slab across all phi, cut by the phi = 0 seam, where random-walk proposals mix badly.
        """
        return concentric_disc(np.asarray(u, dtype=float), self.x0, self.y0, self.radius)

    def log_density(self, v):
        inside = np.hypot(v[:, 0] - self.x0, v[:, 1] - self.y0) <= self.radius
        return np.where(inside, -np.log(np.pi * self.radius**2), -np.inf)


_KINDS: dict[str, tuple[type[Prior], int]] = {
    "gaussian": (Gaussian, 2),
    "normal": (Gaussian, 2),
    "uniform": (Uniform, 2),
    "log_uniform": (LogUniform, 2),
    "fixed": (Fixed, 1),
    "circle": (Circle, 3),
}


def prior_text(prior: Prior) -> str | float:
    """The YAML form of ``prior`` (the inverse of :func:`parse_prior`): a fixed value is its
    number, every other prior its call, e.g. ``"uniform(5e+13, 4.9e+15)"``."""
    if isinstance(prior, Fixed):
        return float(prior.value)
    kind = next(name for name, (cls, _) in _KINDS.items() if cls is type(prior))
    args = (prior.x0, prior.y0, prior.radius) if isinstance(prior, Circle) else prior.args
    return f"{kind}({', '.join(repr(float(a)) for a in args)})"


def parse_prior(
    text: object, *, key: str = "", source: str | None = None, scale: float = 1.0
) -> Prior:
    """A prior from its YAML form, e.g. ``"uniform(0.5e14, 49e14)"``; a bare number is fixed.

    ``scale`` multiplies every argument (a unit conversion of the whole prior).
    """
    if isinstance(text, int | float) and not isinstance(text, bool):
        return Fixed(float(text) * scale)
    if isinstance(text, str) and re.search(r"\bra\s*=", text):
        raise BayeswlInputError(
            "a prior at RA/Dec is converted about a survey catalogue's centre: fit a catalogue "
            "read with --columns",
            source=source,
            key=key,
            value=text,
        )
    if not isinstance(text, str) or not (m := _CALL.match(text)):
        raise BayeswlInputError(
            "expected a prior such as gaussian(mu, sigma), uniform(lo, hi), "
            "log_uniform(lo, hi), fixed(v) or circle(x0, y0, r)",
            source=source,
            key=key,
            value=text,
        )
    kind, argtext = m.group(1), m.group(2)
    if kind not in _KINDS:
        raise BayeswlInputError(
            f"unknown prior; known: {', '.join(sorted(_KINDS))}", source=source, key=key, value=text
        )
    cls, nargs = _KINDS[kind]
    try:
        args = [float(a) * scale for a in argtext.split(",")] if argtext else []
    except ValueError:
        raise BayeswlInputError(
            "prior arguments must be numbers", source=source, key=key, value=text
        ) from None
    if len(args) != nargs:
        raise BayeswlInputError(
            f"{kind} takes {nargs} argument(s), got {len(args)}", source=source, key=key, value=text
        )
    if not all(np.isfinite(args)):
        raise BayeswlInputError(
            "prior arguments must be finite", source=source, key=key, value=text
        )
    try:
        return cls(*args)
    except ValueError as exc:
        raise BayeswlInputError(str(exc), source=source, key=key, value=text) from None


_OPS = {">": operator.gt, ">=": operator.ge, "<": operator.lt, "<=": operator.le}
_STATEMENT = re.compile(r"^\s*([\w.]+)\s*(>=|<=|>|<)\s*([\w.]+)\s*$")


@dataclass(frozen=True)
class Statement:
    """``left OP right`` between two named parameters, e.g. ``main.m200 > sub1.m200``."""

    left: str
    op: str
    right: str

    @classmethod
    def parse(cls, text: str, *, source: str | None = None, key: str = "statements"):
        m = _STATEMENT.match(text) if isinstance(text, str) else None
        if not m:
            raise BayeswlInputError(
                "expected 'halo.param OP halo.param' with OP in > >= < <=",
                source=source,
                key=key,
                value=text,
            )
        return cls(m.group(1), m.group(2), m.group(3))

    def holds(self, values: dict[str, np.ndarray]) -> np.ndarray:
        return _OPS[self.op](np.asarray(values[self.left]), np.asarray(values[self.right]))

    def __str__(self) -> str:
        return f"{self.left} {self.op} {self.right}"


def uniform_star_probability(a: Uniform, others: Sequence[tuple[Uniform, bool]]) -> float:
    """The probability that A > B_i (flag True) or A < B_i (flag False) holds for every i, for
    independent uniform A, B_1 … B_n (``>=`` and ``<=`` alike: ties have probability 0).

    P = ∫ f_A(t) Π_i P_i(t) dt with P_i = F_Bi (A > B_i) or 1 − F_Bi (A < B_i). Between the ends
    of the supports every F_Bi is linear, so the integrand is a polynomial of degree n there and
    Gauss–Legendre with n//2 + 1 nodes per piece integrates it exactly (to rounding).
    """
    edges = sorted({a.lo, a.hi, *(min(max(e, a.lo), a.hi) for b, _ in others for e in b.bounds)})
    nodes, weights = np.polynomial.legendre.leggauss(len(others) // 2 + 1)
    total = 0.0
    for lo, hi in itertools.pairwise(edges):
        t = 0.5 * (lo + hi) + 0.5 * (hi - lo) * nodes
        p = np.ones_like(t)
        for b, greater in others:
            p *= b.cdf(t) if greater else 1.0 - b.cdf(t)
        total += 0.5 * (hi - lo) * float(weights @ p)
    return total / (a.hi - a.lo)
