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


def transform_components(e1, e2, g1, g2, one_minus_kappa, sign):
    """Numerator (n1, n2) and real denominator of the χ lensing map (``sign`` +1) or its
    inverse (``sign`` −1), multiplied through by (1 − κ)²: the shape is (n1 + i n2)/den.

    Plain arithmetic on scalars or arrays, so the numpy path and the compiled kernels run the
    same formula: with a = 1 − κ and γ² = G1 + iG2,
    n = a² e + 2 sign a γ + γ² e*,  den = a² + |γ|² + 2 sign a Re(γ e*).
    """
    a = one_minus_kappa
    big1 = g1 * g1 - g2 * g2
    big2 = 2.0 * g1 * g2
    n1 = a * a * e1 + sign * 2.0 * a * g1 + (big1 * e1 + big2 * e2)
    n2 = a * a * e2 + sign * 2.0 * a * g2 + (big2 * e1 - big1 * e2)
    den = a * a + g1 * g1 + g2 * g2 + sign * 2.0 * a * (g1 * e1 + g2 * e2)
    return n1, n2, den


def lensing_determinant(g1, g2, one_minus_kappa):
    """det A = (1 − κ)² − |γ|² of the lens mapping: > 0 outside the critical curve (|g| < 1)."""
    return one_minus_kappa * one_minus_kappa - (g1 * g1 + g2 * g2)


def jacobian_b2(e1, e2, root, g1, g2, one_minus_kappa, outside):
    """|B|² of the de-lensing Jacobian (below) on one side of the critical curve.

    ``outside`` (|g| < 1): B = a(1 + s) − γ*χ; inside (|g| > 1): B = aχ − γ(1 + s), with
    a = 1 − κ and ``root`` s = √(1 − |χ|²) of the observed shape.
    """
    a = one_minus_kappa
    if outside:
        br = a * (1.0 + root) - (g1 * e1 + g2 * e2)
        bi = g1 * e2 - g2 * e1
    else:
        br = a * e1 - (1.0 + root) * g1
        bi = a * e2 - (1.0 + root) * g2
    return br * br + bi * bi


def jacobian_numerator(root, det, den):
    """|det A|³ (1 + s_s)², with s_s = √(1 − |χ_s|²) = s |det A| / den exactly (no cancellation,
    though |χ_s| → 1 quadratically at the critical curve); ``den`` of :func:`transform_components`.
    """
    ad = np.abs(det)
    one_s = 1.0 + root * ad / den
    return ad * ad * ad * one_s * one_s


def delens_log_jacobian(e1, e2, root, g1, g2, one_minus_kappa, den):
    """ln|det ∂χ_s/∂χ| of the χ de-lensing map at observed shapes (arrays), less a data constant.

    ``root`` = s = √(1 − |χ|²) of the observed shape, ``den`` the de-lensing denominator of
    :func:`transform_components`. With ε = χ/(1 + s) the map is χ → ε → Möbius → ε_s → χ_s; for
    |g| < 1, ε_s = (ε − g)/(1 − g*ε), for |g| > 1, ε_s = (1 − g ε*)/(ε* − g*) (anti-holomorphic),
    and |dε_s/dε|² = (1 − |g|²)²/|1 − g*ε|⁴ or (|g|² − 1)²/|ε − g|⁴. The radial map ε → χ has
    ln det = D(|ε|²) = ln[4(1 − x)/(1 + x)³] = ln s + 2 ln(1 + s). Multiplied through by
    a = 1 − κ (det A = a² − |γ|²) and with s_s = s |det A|/den:

        ln|det ∂χ_s/∂χ| = 3 ln|det A| − ln den + 2 ln(1 + s_s) − 4 ln|B| + 2 ln(1 + s)

    with B of :func:`jacobian_b2`. The last term depends on the data only and is left to the
    caller. The result is −∞ on the critical curve (det A = 0), finite elsewhere for |χ| < 1
    except at a = γ = 0 (0/0: callers map non-finite ln L to −∞). The compiled kernel multiplies
    :func:`jacobian_numerator` and den |B|⁴ over galaxies from the same pieces.
    """
    det = lensing_determinant(g1, g2, one_minus_kappa)
    bb = np.where(
        det > 0.0,
        jacobian_b2(e1, e2, root, g1, g2, one_minus_kappa, True),
        jacobian_b2(e1, e2, root, g1, g2, one_minus_kappa, False),
    )
    return np.log(jacobian_numerator(root, det, den)) - np.log(den) - 2.0 * np.log(bb)


def _transform(e: np.ndarray, gamma: np.ndarray, one_minus_kappa, sign: float) -> np.ndarray:
    e, gamma = np.asarray(e), np.asarray(gamma)
    n1, n2, den = transform_components(
        e.real, e.imag, gamma.real, gamma.imag, one_minus_kappa, sign
    )
    return (n1 + 1j * n2) / den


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


def epsilon_to_chi(eps: np.ndarray) -> np.ndarray:
    """χ = 2ε / (1 + |ε|²) for complex ε-type (a−b)/(a+b) ellipticities."""
    return 2.0 * eps / (1.0 + np.abs(eps) ** 2)


def chi_to_epsilon(chi: np.ndarray) -> np.ndarray:
    """The inverse: ε = χ / (1 + √(1 − |χ|²)). For |g| < 1, ⟨ε⟩ = g over isotropic sources
    (Seitz & Schneider 1997), so ε is the reduced-shear estimator of a profile."""
    return chi / (1.0 + np.sqrt(1.0 - np.abs(chi) ** 2))


def lens_epsilon(eps_source: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Image-plane ε-type ellipticity of a source of ε ellipticity ``eps_source`` under the
    reduced shear ``g`` (Seitz & Schneider 1997): the Möbius map (ε_s + g)/(1 + g*ε_s) for
    |g| < 1, (1 + g ε_s*)/(ε_s* + g*) for |g| > 1. The same map as :func:`lens_shape` in χ,
    written independently (tests compare the two)."""
    eps, g = np.asarray(eps_source, dtype=complex), np.asarray(g, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        weak = (eps + g) / (1.0 + np.conj(g) * eps)
        strong = (1.0 + g * np.conj(eps)) / (np.conj(eps) + np.conj(g))
    return np.where(np.abs(g) < 1.0, weak, strong)


def delens_epsilon(eps_image: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Exact inverse of :func:`lens_epsilon`: (ε − g)/(1 − g*ε) for |g| < 1,
    (1 − g ε*)/(ε* − g*) for |g| > 1."""
    eps, g = np.asarray(eps_image, dtype=complex), np.asarray(g, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        weak = (eps - g) / (1.0 - np.conj(g) * eps)
        strong = (1.0 - g * np.conj(eps)) / (np.conj(eps) - np.conj(g))
    return np.where(np.abs(g) < 1.0, weak, strong)


def tangential_cross(
    gamma: np.ndarray, x: np.ndarray, y: np.ndarray, x0: float = 0.0, y0: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """γ_t = −(γ1 cos2φ + γ2 sin2φ), γ_× = −γ1 sin2φ + γ2 cos2φ about (x0, y0)."""
    phi = np.arctan2(np.asarray(y) - y0, np.asarray(x) - x0)
    c2, s2 = np.cos(2 * phi), np.sin(2 * phi)
    g1, g2 = np.real(gamma), np.imag(gamma)
    return -(g1 * c2 + g2 * s2), -g1 * s2 + g2 * c2
