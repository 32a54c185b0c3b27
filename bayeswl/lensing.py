"""Superposition of halos, reduced shear, and the χ-type lensing of galaxy shapes.

Ellipticities are χ-type (distortions), e = (a² − b²)/(a² + b²) e^{2iθ} (CONVENTIONS). With the
reduced shear g = γ / (1 − κ):

* lensing:   e_I = (e_s + 2g + g² e_s*) / (1 + |g|² + 2 Re(g e_s*))
* de-lensing: e_s = (e_I − 2g + g² e_I*) / (1 + |g|² − 2 Re(g e_I*))

both valid for any g, |g| > 1 included. The functions below take γ and 1 − κ separately and
multiply through by (1 − κ)², so that nothing divides by 1 − κ: the critical curve (κ = 1) gives a
finite answer, and the g-form is recovered with ``one_minus_kappa = 1``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from .cosmology import LensGeometry
from .profiles import HaloProfile, get_profile


@dataclass(frozen=True)
class Halo:
    """A profile with its parameters (scalars or (K,) arrays), e.g. for one halo of a model."""

    profile: HaloProfile
    params: Mapping[str, np.ndarray | float]


def halos_from_truth(truth: Mapping[str, Mapping]) -> list[Halo]:
    """Halos from a truth mapping ``{name: {profile, param: value, ...}}`` (catalogue metadata)."""
    return [
        Halo(get_profile(spec["profile"]), {k: v for k, v in spec.items() if k != "profile"})
        for spec in truth.values()
    ]


def total_kappa_gamma(
    halos: Iterable[Halo],
    x: np.ndarray,
    y: np.ndarray,
    beta: np.ndarray | float,
    geometry: LensGeometry,
):
    """Σκ_i and Σγ_i of several halos, shape (K, N) (K = 1 for scalar parameters)."""
    kappa = 0.0
    gamma = 0.0
    for h in halos:
        k, g = h.profile.kappa_gamma(x, y, beta, geometry, h.params)
        kappa = kappa + k
        gamma = gamma + g
    return np.asarray(kappa, dtype=float), np.asarray(gamma, dtype=complex)


def reduced_shear(kappa: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """g = γ / (1 − κ)."""
    return gamma / (1.0 - kappa)


def _transform(e: np.ndarray, gamma: np.ndarray, one_minus_kappa, sign: float) -> np.ndarray:
    a = one_minus_kappa
    num = a * a * e + sign * 2.0 * a * gamma + gamma * gamma * np.conj(e)
    den = a * a + np.abs(gamma) ** 2 + sign * 2.0 * a * np.real(gamma * np.conj(e))
    return num / den


def lens_shape(
    e_source: np.ndarray, gamma: np.ndarray, one_minus_kappa: np.ndarray | float = 1.0
) -> np.ndarray:
    """Image-plane χ ellipticity of a source of χ ellipticity ``e_source``.

    Pass ``gamma = g`` (and the default ``one_minus_kappa = 1``) for the reduced-shear form, or
    γ and 1 − κ for the equivalent form that stays finite at κ = 1.
    """
    return _transform(e_source, gamma, one_minus_kappa, +1.0)


def delens_shape(
    e_image: np.ndarray, gamma: np.ndarray, one_minus_kappa: np.ndarray | float = 1.0
) -> np.ndarray:
    """Exact inverse of :func:`lens_shape`: the source χ ellipticity of an observed shape."""
    return _transform(e_image, gamma, one_minus_kappa, -1.0)


def tangential_cross(
    gamma: np.ndarray, x: np.ndarray, y: np.ndarray, x0: float = 0.0, y0: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """γ_t = −(γ1 cos2φ + γ2 sin2φ), γ_× = −γ1 sin2φ + γ2 cos2φ about (x0, y0)."""
    phi = np.arctan2(np.asarray(y) - y0, np.asarray(x) - x0)
    c2, s2 = np.cos(2 * phi), np.sin(2 * phi)
    g1, g2 = np.real(gamma), np.imag(gamma)
    return -(g1 * c2 + g2 * s2), -g1 * s2 + g2 * c2
