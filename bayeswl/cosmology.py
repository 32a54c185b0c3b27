"""Lens geometry on top of astropy: distances, Σ_crit, D_ls/D_s, r200c and c(M).

Units: distances in Mpc, masses in M_sun (no h), densities in M_sun/Mpc^3, surface densities in
M_sun/Mpc^2, angles in arcsec. Masses are M200c (CONVENTIONS).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import astropy.cosmology as apc
import astropy.units as u
import numpy as np
from astropy.constants import G, c

from ._numba import njit
from .errors import BayeswlInputError

ARCSEC_PER_RAD = float((1 * u.rad).to(u.arcsec).value)
#: c^2 / (4 pi G) in M_sun / Mpc
_C2_4PIG = float((c**2 / (4 * np.pi * G)).to(u.Msun / u.Mpc).value)
#: G in Mpc (km/s)^2 / M_sun, for velocity dispersions
_G_KMS = float(G.to(u.Mpc * u.km**2 / u.s**2 / u.Msun).value)
_C_KMS = float(c.to(u.km / u.s).value)

DEFAULT_COSMOLOGY = {"name": "FlatLambdaCDM", "H0": 70.0, "Om0": 0.3, "Tcmb0": 0.0}


def make_cosmology(spec: str | dict | None = None) -> apc.FLRW:
    """An astropy cosmology from a name (``"Planck18"``) or a dict of a class name and parameters.

    ``None`` gives the default of CONVENTIONS: ``FlatLambdaCDM(H0=70, Om0=0.3, Tcmb0=0)``.
    """
    if spec is None:
        spec = DEFAULT_COSMOLOGY
    if isinstance(spec, dict):
        try:
            key = tuple(sorted(spec.items()))
            hash(key)
        except TypeError:  # a list-valued parameter (e.g. m_nu), odd keys: built (or refused)
            return _make_cosmology(spec)
        return _cosmology_from_items(key)
    return _make_cosmology(spec)


@lru_cache(maxsize=64)
def _cosmology_from_items(items: tuple) -> apc.FLRW:
    """One instance per parameter set: building an astropy cosmology costs ~10 ms (its
    critical density goes through unit composition), several times per batch task, and the
    instances are immutable, so sharing them is safe."""
    return _make_cosmology(dict(items))


#: physical ranges of the parameters a cosmology mapping may set (open at 0 for H0)
_RANGES = {"H0": (0.0, 200.0), "Om0": (0.0, 1.0), "Ode0": (0.0, 2.0), "Ob0": (0.0, 1.0),
           "Tcmb0": (0.0, 10.0)}  # fmt: skip


def _make_cosmology(spec: str | dict) -> apc.FLRW:
    if not isinstance(spec, str | dict):
        raise BayeswlInputError(
            "expected a name (Planck18) or a mapping {name, H0, Om0, ...}",
            key="cosmology",
            value=spec,
        )
    if isinstance(spec, dict):
        for k, v in spec.items():
            if not isinstance(k, str):
                raise BayeswlInputError("parameter names are strings", key="cosmology", value=k)
            if k in _RANGES:
                lo, hi = _RANGES[k]
                ok = isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v)
                if not ok or not (lo < v <= hi if k == "H0" else lo <= v <= hi):
                    raise BayeswlInputError(
                        f"must be a number in {'(' if k == 'H0' else '['}{lo:g}, {hi:g}]",
                        key=f"cosmology.{k}",
                        value=v,
                    )
    if isinstance(spec, str):
        if spec in apc.realizations.available:
            return getattr(apc, spec)
        raise BayeswlInputError(
            f"unknown cosmology; known: {', '.join(apc.realizations.available)}",
            key="cosmology",
            value=spec,
        )
    spec = dict(spec)
    name = spec.pop("name", "FlatLambdaCDM")
    cls = getattr(apc, name, None)
    if not (isinstance(cls, type) and issubclass(cls, apc.FLRW)):
        raise BayeswlInputError("unknown astropy cosmology class", key="cosmology.name", value=name)
    try:
        return cls(**spec)
    except (TypeError, ValueError, u.UnitsError) as exc:
        raise BayeswlInputError(
            f"bad cosmology parameters: {exc}", key="cosmology", value=spec
        ) from None


def maccio08_concentration(m200: np.ndarray | float, h: float) -> np.ndarray:
    """Macciò, Dutton & van den Bosch (2008): log10 c = 0.830 - 0.098 log10(M h / 1e12 M_sun).

    Applied to M200c [M_sun], giving c200 = r200c / r_s (CONVENTIONS).
    """
    m = np.asarray(m200, dtype=float)
    return 10.0 ** (0.830 - 0.098 * np.log10(np.maximum(m, 1e-300) * h / 1e12))


@njit
def r200_from(m200, rho_crit):
    """r200c [Mpc] of an M200c halo [M_sun] for ρ_c [M_sun/Mpc³]: M = 200 ρ_c (4π/3) r³.
    Plain arithmetic, compiled (when numba is there) for scalars and arrays alike, so numpy
    callers and the compiled kernels share it."""
    return np.cbrt(3.0 * m200 / (4.0 * np.pi * 200.0 * rho_crit))


@njit
def einstein_radius_from(m200, rho_crit):
    """SIS Einstein radius [arcsec] for β = 1 of an M200c > 0 halo: θE = 4π σ²/c² with
    σ² = G M200 / (2 r200) (CONVENTIONS). Plain arithmetic, as :func:`r200_from`."""
    sigma2 = _G_KMS * m200 / (2.0 * r200_from(m200, rho_crit))
    return 4.0 * np.pi * sigma2 / (_C_KMS * _C_KMS) * ARCSEC_PER_RAD


@dataclass(frozen=True)
class LensGeometry:
    """Everything about the lens plane that profiles need, for a lens at ``z_lens``.

    Profiles compute κ and γ for a source at infinite distance scaled by ``beta = D_ls/D_s``
    (per galaxy), so one geometry serves every source redshift.
    """

    z_lens: float
    cosmology: apc.FLRW = field(default_factory=make_cosmology)

    @cached_property
    def d_l(self) -> float:
        """Angular-diameter distance to the lens [Mpc]."""
        return float(self.cosmology.angular_diameter_distance(self.z_lens).to_value(u.Mpc))

    @cached_property
    def rho_crit(self) -> float:
        """Critical density at the lens redshift [M_sun / Mpc^3]."""
        return float(self.cosmology.critical_density(self.z_lens).to_value(u.Msun / u.Mpc**3))

    @cached_property
    def sigma_crit_inf(self) -> float:
        """Σ_crit for a source at infinity, c²/(4πG D_l) [M_sun / Mpc^2]; Σ_crit = this / β."""
        return _C2_4PIG / self.d_l

    @property
    def h(self) -> float:
        return float(self.cosmology.H0.to_value(u.km / u.s / u.Mpc)) / 100.0

    @property
    def mpc_to_arcsec(self) -> float:
        """Arcsec subtended by 1 Mpc (proper) at the lens."""
        return ARCSEC_PER_RAD / self.d_l

    def beta(self, z_source: np.ndarray | float) -> np.ndarray:
        """Lensing efficiency D_ls/D_s; zero for sources at or in front of the lens."""
        zs = np.atleast_1d(np.asarray(z_source, dtype=float))
        out = np.zeros_like(zs)
        behind = zs > self.z_lens
        if np.any(behind):
            d_s = self.cosmology.angular_diameter_distance(zs[behind]).to_value(u.Mpc)
            d_ls = self.cosmology.angular_diameter_distance(self.z_lens, zs[behind]).to_value(u.Mpc)
            out[behind] = d_ls / d_s
        return out if np.ndim(z_source) else out[0]

    def sigma_crit(self, z_source: np.ndarray | float) -> np.ndarray:
        """Σ_crit = c² D_s / (4πG D_l D_ls) [M_sun / Mpc^2]; inf for unlensed sources."""
        b = np.asarray(self.beta(z_source))
        with np.errstate(divide="ignore"):
            return self.sigma_crit_inf / b

    def r200(self, m200: np.ndarray | float) -> np.ndarray:
        """r200c [Mpc] of an M200c halo [M_sun]: M = 200 ρ_c (4π/3) r³."""
        return r200_from(np.asarray(m200, dtype=float), self.rho_crit)

    def sigma_v(self, m200: np.ndarray | float) -> np.ndarray:
        """Velocity dispersion [km/s] of the SIS of this M200: M200 = 2 σ² r200 / G."""
        m = np.asarray(m200, dtype=float)
        r = self.r200(m)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.sqrt(np.where(m > 0, _G_KMS * m / (2.0 * np.where(r > 0, r, 1.0)), 0.0))

    def einstein_radius_inf(self, m200: np.ndarray | float) -> np.ndarray:
        """SIS Einstein radius [arcsec] for β = 1: θE = 4π (σ/c)²; multiply by β = D_ls/D_s."""
        m = np.asarray(m200, dtype=float)
        good = m > 0
        return np.where(good, einstein_radius_from(np.where(good, m, 1.0), self.rho_crit), 0.0)

    def concentration(self, m200: np.ndarray | float) -> np.ndarray:
        """The Macciò 2008 c200 for this cosmology's h."""
        return maccio08_concentration(m200, self.h)
