"""The profile interface and the registry by name.

A profile is a stateless class: its parameter names, their units and default bounds are class
attributes, and :meth:`HaloProfile.kappa_gamma` evaluates κ and the complex shear γ for a batch
of K parameter sets at N positions at once, returning arrays of shape (K, N).

Conventions (``docs/conventions.md``): positions in arcsec on the tangent plane (x right, y up),
position angles in degrees counter-clockwise from +x, masses M200c in M_sun, ellipticities χ-type.
κ and γ are for a source at infinite distance scaled by β = D_ls/D_s per galaxy.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from typing import ClassVar

import numpy as np

from ..cosmology import LensGeometry
from ..errors import BayeswlInputError

#: Positions closer than this to a halo centre [arcsec] are moved out to it, so that singular
#: profiles (SIS/SIE κ ∝ 1/θ) stay finite when a trial centre lands on a galaxy.
R_MIN_ARCSEC = 1e-4
#: the polar grid of :meth:`HaloProfile.sample_projected`: radii and angles
_MEMBER_RADII, _MEMBER_ANGLES = 400, 72

_REGISTRY: dict[str, type[HaloProfile]] = {}
_NO_AUX = np.empty(0)


class HaloProfile(ABC):
    """One parametric halo profile."""

    #: Registry name used in YAML (``profile: nfw``).
    name: ClassVar[str]
    #: Parameter names in the order the sampler sees them.
    params: ClassVar[tuple[str, ...]]
    #: Unit of each parameter, as an astropy unit string ("" = dimensionless).
    units: ClassVar[dict[str, str]]
    #: Physical bounds (inclusive lower, exclusive upper) each parameter must respect.
    bounds: ClassVar[dict[str, tuple[float, float]]]
    #: Typical parameter values (a cluster-scale halo off the origin): docs and the contract test
    #: that every registered profile passes (tests/test_profile_contract.py).
    example: ClassVar[dict[str, float]]
    #: The profile family compared by Bayes factors ("nfw" for NFW and PE-NFW, ...).
    family: ClassVar[str]
    #: The parameter that sets the halo's mass (M200c, M_sun): mass ratios, c(M), reports.
    mass_param: ClassVar[str] = "m200"
    #: The parameter a concentration–mass rule may set instead of a value or prior
    #: (``c200: maccio08`` in YAML), or None for a profile without a concentration (SIS, SIE).
    concentration_param: ClassVar[str | None] = None
    #: The rules it accepts, by YAML name: ``rule(mass [M_sun], h)`` → concentration, where h is
    #: H0 / (100 km/s/Mpc) of the cosmology.
    concentration_rules: ClassVar[Mapping[str, Callable]] = {}
    #: The compiled kernel, or None (then models with this profile use the numpy likelihood):
    #: ``kernel(pp, consts, x, y, aux, kappa, g1, g2)`` *adds* κ and γ for β = 1 of K parameter
    #: sets at N galaxies to the (K, N) arrays ``kappa``, ``g1``, ``g2``. ``pp`` (K, P) holds
    #: the parameters in :attr:`params` order, ``consts`` is :meth:`kernel_constants`, ``aux``
    #: :meth:`kernel_aux`. It derives scales with the same plain-arithmetic helpers as the numpy
    #: path (e.g. ``nfw_scale_values``). Wrap it in staticmethod.
    kernel: ClassVar[Callable | None] = None
    #: Parameters the kernel needs the model to fix, because :meth:`kernel_aux` is built for
    #: their values (a tabulated profile's shape: Einasto's α); a model that leaves one of
    #: them free runs the numpy likelihood.
    kernel_fixed: ClassVar[tuple[str, ...]] = ()
    #: Parameters on which κ and γ depend periodically, name → period in the parameter's unit
    #: (an ellipse's position angle: 180 deg). A uniform prior over a whole number of periods
    #: makes that unit-cube coordinate periodic for the sampler (``ModelSpace.periodic_columns``).
    periods: ClassVar[Mapping[str, float]] = {}

    def compiled_for(self, fixed: Mapping[str, float]) -> bool:
        """Whether :attr:`kernel` serves a model that fixes this halo's parameters to
        ``fixed`` (name → value)."""
        return type(self).kernel is not None and all(p in fixed for p in self.kernel_fixed)

    @classmethod
    def concentration_rule(cls, raw: object) -> str | None:
        """The rule a YAML value of :attr:`concentration_param` names, or None (a number or
        a prior)."""
        return raw if isinstance(raw, str) and raw in cls.concentration_rules else None

    @classmethod
    def concentration(cls, rule: str, mass: np.ndarray | float, h: float) -> np.ndarray:
        """The concentration that rule ``rule`` gives a halo of ``mass`` [M_sun]."""
        return np.asarray(cls.concentration_rules[rule](mass, h))

    @abstractmethod
    def kappa_gamma(
        self,
        x: np.ndarray,
        y: np.ndarray,
        beta: np.ndarray | float,
        geometry: LensGeometry,
        params: Mapping[str, np.ndarray | float],
    ) -> tuple[np.ndarray, np.ndarray]:
        """κ (real) and γ = γ1 + iγ2 (complex), shape (K, N), for K parameter sets.

        ``x``, ``y``: galaxy positions [arcsec], shape (N,). ``beta``: D_ls/D_s, scalar or (N,).
        ``params``: a mapping with one array of shape (K,) (or a scalar) per name in
        :attr:`params`.
        """

    def sample_projected(
        self,
        rng: np.random.Generator,
        n: int,
        params: Mapping[str, float],
        geometry: LensGeometry,
        r_max: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``n`` offsets (dx, dy) [arcsec] from the halo's centre drawn in proportion to its
        projected mass (κ) within ``r_max`` of it: where cluster members sit if they trace the
        halo's mass. ``params``: one value per name in :attr:`params`.

        This default works for any κ, elliptical ones included: cells of a polar grid about
        the centre (radii log-spaced from :data:`R_MIN_ARCSEC`, equal angles) drawn with
        probability κ × area at their area midpoints, then a point uniform in area within each
        drawn cell; a profile with a closed-form enclosed mass overrides it (NFW)."""
        x0, y0 = float(params["x"]), float(params["y"])
        r_edge = np.concatenate([[0.0], np.geomspace(R_MIN_ARCSEC, r_max, _MEMBER_RADII)])
        phi_edge = np.linspace(0.0, 2.0 * np.pi, _MEMBER_ANGLES + 1)
        r2_lo, r2_hi = r_edge[:-1] ** 2, r_edge[1:] ** 2
        rc = np.sqrt(0.5 * (r2_lo + r2_hi))[:, None]
        pc = 0.5 * (phi_edge[:-1] + phi_edge[1:])[None, :]
        kappa, _ = self.kappa_gamma(
            (x0 + rc * np.cos(pc)).ravel(), (y0 + rc * np.sin(pc)).ravel(), 1.0, geometry, params
        )
        area = 0.5 * (r2_hi - r2_lo)[:, None] * np.diff(phi_edge)[None, :]
        w = np.clip(kappa.reshape(area.shape), 0.0, None) * area
        cell = rng.choice(w.size, size=n, p=(w / w.sum()).ravel())
        i, j = np.divmod(cell, _MEMBER_ANGLES)
        r = np.sqrt(r2_lo[i] + rng.uniform(size=n) * (r2_hi[i] - r2_lo[i]))
        t = phi_edge[j] + rng.uniform(size=n) * (phi_edge[j + 1] - phi_edge[j])
        return r * np.cos(t), r * np.sin(t)

    def kernel_constants(self, geometry: LensGeometry) -> np.ndarray:
        """What :attr:`kernel` reads of the lens geometry (ρ_c, Σ_crit,∞, ...), float64 (C,);
        computed once per likelihood."""
        return _NO_AUX

    def kernel_aux(self, fixed: Mapping[str, float]) -> np.ndarray:
        """A read-only array the kernel needs besides ``pp`` (tables), for a model that fixes
        this halo's parameters to ``fixed`` (name → value; :attr:`kernel_fixed` among them);
        empty by default."""
        return _NO_AUX

    @classmethod
    def check(
        cls, values: dict[str, float], *, source: str | None = None, prefix: str = ""
    ) -> None:
        """Raise :class:`BayeswlInputError` if a value is outside the profile's bounds."""
        for p in cls.params:
            if p not in values:
                continue
            lo, hi = cls.bounds[p]
            v = values[p]
            if not (lo <= v < hi):
                raise BayeswlInputError(
                    f"must lie in [{lo:g}, {hi:g}) {cls.units[p]}".rstrip(),
                    source=source,
                    key=f"{prefix}{p}",
                    value=v,
                )


def scale_constants(geometry: LensGeometry) -> np.ndarray:
    """ρ_c [M_sun/Mpc³], Σ_crit,∞ [M_sun/Mpc²] and arcsec per Mpc at the lens: the ``consts``
    that kernels of halos with a scale radius (NFW, PE-NFW, Einasto) read, in this order."""
    return np.array([geometry.rho_crit, geometry.sigma_crit_inf, geometry.mpc_to_arcsec])


def register(cls: type[HaloProfile]) -> type[HaloProfile]:
    """Class decorator: make a profile available by its :attr:`~HaloProfile.name`."""
    _REGISTRY[cls.name] = cls
    return cls


def get_profile(name: str) -> HaloProfile:
    """An instance of the profile registered as ``name``."""
    try:
        return _REGISTRY[name]()
    except KeyError:
        raise BayeswlInputError(
            f"unknown profile; registered: {', '.join(sorted(_REGISTRY))}",
            key="profile",
            value=name,
        ) from None


def available_profiles() -> list[str]:
    return sorted(_REGISTRY)


def parameter_units() -> dict[str, str]:
    """The astropy unit string of every parameter name of the registered profiles."""
    return {p: u for cls in _REGISTRY.values() for p, u in cls.units.items()}


def batch_params(params: dict[str, np.ndarray | float], names: tuple[str, ...]) -> list[np.ndarray]:
    """Parameter arrays as column vectors of shape (K, 1), broadcastable against (N,)."""
    return [np.asarray(params[n], dtype=float).reshape(-1, 1) for n in names]


def offsets(x: np.ndarray, y: np.ndarray, x0: np.ndarray, y0: np.ndarray):
    """dx, dy (K, N) and the radius clipped at :data:`R_MIN_ARCSEC`."""
    dx = np.asarray(x)[None, :] - x0
    dy = np.asarray(y)[None, :] - y0
    r = np.maximum(np.hypot(dx, dy), R_MIN_ARCSEC)
    return dx, dy, r


def rotate(dx: np.ndarray, dy: np.ndarray, angle_deg: np.ndarray):
    """Coordinates along (x') and across (y') an axis at ``angle_deg`` from +x."""
    t = np.deg2rad(angle_deg)
    ct, st = np.cos(t), np.sin(t)
    return dx * ct + dy * st, -dx * st + dy * ct


def tangential_to_complex(
    gamma_t: np.ndarray, dx: np.ndarray, dy: np.ndarray, r: np.ndarray
) -> np.ndarray:
    """γ = −γ_t e^{2iφ} for a circularly symmetric lens, φ the position angle of the galaxy."""
    e2phi = (dx + 1j * dy) ** 2 / r**2
    return -gamma_t * e2phi
