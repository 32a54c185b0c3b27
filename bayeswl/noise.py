"""Image-plane measurement noise in the exact likelihood (CONVENTIONS, "Measurement noise").

An observed χ shape is the lensed shape plus Gaussian noise of σ_n per component,
χ_obs = L(χ_s) + n, so its density is the convolution

    p(χ_obs | θ) = ∫_{|χ_s|<1} p_s(χ_s) N₂(χ_obs − L(χ_s); σ_n) d²χ_s,

with p_s the Gaussian of σ_int per component truncated to the unit disk and L the χ lensing map
of the model's κ and γ at the galaxy (:func:`bayeswl.lensing.transform_components`). The integral
is taken over the *source* plane: there the integrand has no Jacobian and no singularity, on a
critical curve or off it, and it is finite for |χ_obs| ≥ 1 (noise can push a shape out of the
unit disk; such a galaxy keeps its probability).

Most galaxies take a closed form. With χ_s* = L⁻¹(χ_obs) and M = ∂χ_s/∂χ_obs there, the χ map
is a ratio of affine functions, so exactly L(χ_s* + δ) = χ_obs + M⁻¹δ/(1 + c̃·δ): in the
image-plane residual u, δ = M u/(1 − c·u) with c = Mᵀ∇d/d (d the map's denominator at χ_s*), and

    p = |det M| ∫ N₂(u; σ_n) p_s(χ_s* + M u/(1 − c·u)) (1 − c·u)⁻³ d²u.

At c = 0 this is the *linearised* density |det M| N₂(χ_s*; 0, σ_int² I + σ_n² M Mᵀ) (σ_n = 0: the
noise-free exact form); :func:`analytic_parts` adds the first order in c (|c| ≈ 2|g|), the
expectation of 3 c·u − (c·u)(χ_s* + Mu)·Mu/σ_int² under the Gaussian in u of the linearised
integrand. Its error is second order in |g| σ_n.

Where that is not small the integral is taken by quadrature (:func:`method` chooses):
Gauss–Hermite in the source plane under the Gaussian proposal that is the product of the source
prior and the back-mapped noise, of mean σ_int² C⁻¹ χ_s* and covariance σ_int² I − σ_int⁴ C⁻¹
(C = σ_int² I + σ_n² M Mᵀ); near the unit circle (|χ_obs| or |χ_s*| within a few σ_n of 1,
where p_s is cut), Gauss–Legendre over a polar box about χ_obs in ε coordinates of the image
plane, where the integrand is smooth up to the circle; near a critical curve (|g| ≥ 0.8),
multiple importance sampling of two proposals that do not depend on the de-lensed shape.
Measured against brute-force integration (tests/test_noise.py,
docs/history/calibration-log.md): |Δ ln p| ≤ 3e-3 per galaxy for |g| ≤ 0.45, ≲ 0.03 up to
|g| = 0.75, and ≲ 0.2 (typically 0.03) next to a critical curve, where few galaxies lie.

Everything here is plain arithmetic on scalars or arrays, so that the numpy path
(:func:`log_density`) and the compiled kernel (:mod:`bayeswl.likelihood`) share the formulas.
"""

from __future__ import annotations

import math

import numpy as np

from ._numba import njit
from .lensing import transform_components

_lens_map = njit(transform_components, inline=True)

#: Gauss–Hermite orders per axis of the product-proposal quadrature (methods 1 and 2), and of
#: the near-critical rule's proposals (method 4: ORDERS[1]; method 5, |g| within 0.8–1.25:
#: ORDERS[2]; at |g| = 0.94 and 1.10 order 8 gave E[s²]/E[−H] of the lens strength 1.055 and
#: 1.072, order 16 1.05 and 1.08, order 32 0.997 and 1.000: bayeswl.analysis.information)
ORDERS = (4, 8, 32)
#: |g| σ_n below which the closed form is used (its error ≲ 2e-3), and below which order 4
#: suffices; |g|² below which the closed form may be used, and above which (a critical curve
#: near) the two estimates continuous in g are taken (method 4)
U_ANALYTIC = 0.008
U_ORDER4 = 0.016
G2_CLOSED = 0.25
G2_CRITICAL = 0.64
#: the highest rule :func:`method` assigns, and the rule that stands in for it at a screened
#: parameter point (bayeswl.likelihood.SCREEN_MARGIN): order ORDERS[1] instead of ORDERS[2]
#: next to a critical curve, |Δ ln p| ≲ 0.2 per galaxy there (docs/calibration.md)
TOP_CODE = 5
SCREEN_CODE = 4
#: a galaxy within these many σ_n of the unit circle, in χ_obs or χ_s*, takes the edge rule
EDGE_SIGMAS_OBS = 2.5
EDGE_SIGMAS_SOURCE = 3.0
GH_NODES = tuple(np.polynomial.hermite.hermgauss(n)[0] for n in ORDERS)
GH_LOGW = tuple(np.log(np.polynomial.hermite.hermgauss(n)[1]) for n in ORDERS)
#: the edge rule: Gauss–Legendre of these orders in ρ and in φ, over this many σ_n
EDGE_ORDER = 12
EDGE_ORDER_PHI = 12
EDGE_WIDTHS = 5.0
GL_NODES, GL_WEIGHTS = np.polynomial.legendre.leggauss(EDGE_ORDER)
GL_PHI_NODES, GL_PHI_WEIGHTS = np.polynomial.legendre.leggauss(EDGE_ORDER_PHI)
LOG_2PI = math.log(2.0 * math.pi)
SQRT2 = math.sqrt(2.0)
#: subtracted from a node's ln integrand outside the unit disk (a select without a branch, and
#: no inf·0); sums whose largest term is below −OUTSIDE/2 are −∞
OUTSIDE = 1e300


@njit(inline=True)
def _edge(sigma_n, e_abs2, s_abs2):
    eo = 1.0 - EDGE_SIGMAS_OBS * sigma_n
    es = 1.0 - EDGE_SIGMAS_SOURCE * sigma_n
    return (e_abs2 >= eo * eo) | (s_abs2 >= es * es)


@njit(inline=True)
def closed_form_applies(gabs2, sigma_n, e_abs2, s_abs2) -> bool:
    """Whether :func:`method` is 0 for one galaxy (scalars; the compiled kernel's first pass,
    where short-circuit tests keep the loop fast): the same thresholds."""
    u2 = gabs2 * sigma_n * sigma_n
    eo = 1.0 - EDGE_SIGMAS_OBS * sigma_n
    es = 1.0 - EDGE_SIGMAS_SOURCE * sigma_n
    return not sigma_n > 0.0 or (
        u2 < U_ANALYTIC * U_ANALYTIC and gabs2 < G2_CLOSED and e_abs2 < eo * eo and s_abs2 < es * es
    )


@njit(inline=True)
def method(gabs2, sigma_n, e_abs2, s_abs2):
    """How a galaxy's density is evaluated, for |g|², noise σ_n, |χ_obs|² and |χ_s*|² (arrays
    or scalars): 0 the closed form; 1, 2 product-proposal Gauss–Hermite of order ORDERS[0],
    ORDERS[1]; 3 the edge rule (near the unit circle, and instead of order 8 where |χ_obs| >
    10 σ_n); 4 near a critical curve (|g| ≥ 0.8), 5 where also |g| < 1.25 (the same rule of
    a higher order). σ_n = 0 is always 0 (the exact noise-free form); NaN (a = 0) takes 4."""
    u2 = gabs2 * sigma_n * sigma_n
    crit = (gabs2 < G2_CRITICAL) == False  # noqa: E712 (numpy arrays and numba scalars alike)
    edge = _edge(sigma_n, e_abs2, s_abs2)
    closed = (u2 < U_ANALYTIC * U_ANALYTIC) & (gabs2 < G2_CLOSED) & (edge == False)  # noqa: E712
    order8 = (u2 < U_ORDER4 * U_ORDER4) == False  # noqa: E712
    # the edge rule is more accurate than order 8 wherever its box leaves out the origin
    box = order8 & (e_abs2 > (2.0 * EDGE_WIDTHS * sigma_n) ** 2)
    code = 1 + order8 * 1
    code = code + ((edge | box) * 1) * (3 - code)
    code = code + (crit * 1) * (4 - code)
    code = code + (crit & (gabs2 * G2_CRITICAL < 1.0)) * 1
    return (sigma_n > 0.0) * (closed == False) * code  # noqa: E712


def rule_codes(e, gamma, one_minus_kappa, sigma_n) -> np.ndarray:
    """Each galaxy's :func:`method` code (numpy; arrays broadcast), for the complex observed χ
    ``e``, complex γ (β applied), 1 − κ and the noise σ per component."""
    e, gamma = np.asarray(e, complex), np.asarray(gamma, complex)
    a = np.asarray(one_minus_kappa, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        s1, s2, *_ = delens_matrix(e.real, e.imag, gamma.real, gamma.imag, a)
        return method(np.abs(gamma / a) ** 2, sigma_n, np.abs(e) ** 2, s1 * s1 + s2 * s2)


@njit(inline=True)
def delens_matrix(e1, e2, g1, g2, one_minus_kappa):
    """The de-lensed χ_s* = L⁻¹(χ_obs) and the Jacobian M = ∂χ_s/∂χ_obs there, as
    (s1, s2, m11, m12, m21, m22), for γ and a = 1 − κ multiplied through as in
    :func:`bayeswl.lensing.transform_components` (the ratio n/den does not change).

    With n = a²χ − 2aγ + γ²χ* and den = a² + |γ|² − 2a Re(γχ*), n is affine in (χ, χ*) and den
    in (χ₁, χ₂), so ∂χ_s/∂χ_k = (∂n/∂χ_k − χ_s ∂den/∂χ_k)/den. ln|det M| equals
    :func:`bayeswl.lensing.delens_log_jacobian` plus its data term (tested).
    """
    a = one_minus_kappa
    n1, n2, den = _lens_map(e1, e2, g1, g2, a, -1.0)
    s1 = n1 / den
    s2 = n2 / den
    big1 = g1 * g1 - g2 * g2
    big2 = 2.0 * g1 * g2
    aa = a * a
    m11 = (aa + big1 + 2.0 * a * g1 * s1) / den
    m12 = (big2 + 2.0 * a * g2 * s1) / den
    m21 = (big2 + 2.0 * a * g1 * s2) / den
    m22 = (aa - big1 + 2.0 * a * g2 * s2) / den
    return s1, s2, m11, m12, m21, m22


@njit(inline=True)
def proposal(s1, s2, m11, m12, m21, m22, sigma_int2, sigma_n2):
    """Mean (μ1, μ2) and Cholesky factor (l11, l21, l22) of the product of the source prior
    N(0, σ_int² I) and the back-mapped noise N(χ_s*, σ_n² M Mᵀ)."""
    c11 = sigma_int2 + sigma_n2 * (m11 * m11 + m12 * m12)
    c22 = sigma_int2 + sigma_n2 * (m21 * m21 + m22 * m22)
    c12 = sigma_n2 * (m11 * m21 + m12 * m22)
    det = c11 * c22 - c12 * c12
    i11 = c22 / det
    i22 = c11 / det
    i12 = -c12 / det
    mu1 = sigma_int2 * (i11 * s1 + i12 * s2)
    mu2 = sigma_int2 * (i12 * s1 + i22 * s2)
    s4 = sigma_int2 * sigma_int2
    p11 = sigma_int2 - s4 * i11
    p22 = sigma_int2 - s4 * i22
    p12 = -s4 * i12
    l11 = np.sqrt(p11)
    l21 = p12 / l11
    l22 = np.sqrt(np.maximum(p22 - l21 * l21, 0.0))
    return mu1, mu2, l11, l21, l22


@njit(inline=True)
def analytic_parts(s1, s2, m11, m12, m21, m22, g1, g2, a, sigma_int2, sigma_n2):
    """The closed form as (ratio, add): ln p = ½ ln(ratio) + add − ln(2πσ_int²) − ln(1 −
    e^{−1/(2σ_int²)}), with ratio = (det M)² σ_int⁴/det C (1 at no lensing and no noise) and
    add = −½ χ_s*ᵀC⁻¹χ_s* + the first-order term in c (module docstring)."""
    si2, sn2 = sigma_int2, sigma_n2
    c11 = si2 + sn2 * (m11 * m11 + m12 * m12)
    c22 = si2 + sn2 * (m21 * m21 + m22 * m22)
    c12 = sn2 * (m11 * m21 + m12 * m22)
    detc = c11 * c22 - c12 * c12
    quad = (c22 * s1 * s1 - 2.0 * c12 * s1 * s2 + c11 * s2 * s2) / detc
    detm = m11 * m22 - m12 * m21
    # the Gaussian in u: covariance S = σ_n² H⁻¹, H = I + (σ_n²/σ_int²) MᵀM; mean −S Mᵀχ_s*/σ_int²
    big11 = m11 * m11 + m21 * m21
    big22 = m12 * m12 + m22 * m22
    big12 = m11 * m12 + m21 * m22
    r = sn2 / si2
    h11 = 1.0 + r * big11
    h22 = 1.0 + r * big22
    h12 = r * big12
    dh = h11 * h22 - h12 * h12
    v11 = sn2 * h22 / dh
    v22 = sn2 * h11 / dh
    v12 = -sn2 * h12 / dh
    b1 = m11 * s1 + m21 * s2
    b2 = m12 * s1 + m22 * s2
    mu1 = -(v11 * b1 + v12 * b2) / si2
    mu2 = -(v12 * b1 + v22 * b2) / si2
    # c = Mᵀ ∇d / d at χ_s*, d = a² + |γ|² + 2a Re(γ χ_s*) the lensing map's denominator
    dstar = a * a + g1 * g1 + g2 * g2 + 2.0 * a * (g1 * s1 + g2 * s2)
    c1 = 2.0 * a * (m11 * g1 + m21 * g2) / dstar
    c2 = 2.0 * a * (m12 * g1 + m22 * g2) / dstar
    cm = c1 * mu1 + c2 * mu2
    sc1 = v11 * c1 + v12 * c2
    sc2 = v12 * c1 + v22 * c2
    gm1 = big11 * mu1 + big12 * mu2
    gm2 = big12 * mu1 + big22 * mu2
    e_bc = b1 * sc1 + b2 * sc2 + (b1 * mu1 + b2 * mu2) * cm  # E[(b·u)(c·u)]
    tr_gs = big11 * v11 + 2.0 * big12 * v12 + big22 * v22
    e_gc = tr_gs * cm + 2.0 * (sc1 * gm1 + sc2 * gm2) + (mu1 * gm1 + mu2 * gm2) * cm
    first = 3.0 * cm - (e_bc + e_gc) / si2
    return detm * detm * si2 * si2 / detc, first - 0.5 * quad


@njit(inline=True)
def node_log_integrand(t1, t2, e1, e2, g1, g2, a, mu1, mu2, l11, l21, l22, inv_2si2, inv_2sn2):
    """ln of the integrand over the proposal at the Gauss–Hermite node (t1, t2), less the
    constants of :func:`log_constant`: −|χ_s|²/(2σ_int²) − |χ_obs − L(χ_s)|²/(2σ_n²) + t1² + t2²
    (−∞ outside the unit disk, where p_s is 0)."""
    x1 = mu1 + SQRT2 * l11 * t1
    x2 = mu2 + SQRT2 * (l21 * t1 + l22 * t2)
    r2 = x1 * x1 + x2 * x2
    n1, n2, den = _lens_map(x1, x2, g1, g2, a, 1.0)
    d1 = e1 - n1 / den
    d2 = e2 - n2 / den
    val = t1 * t1 + t2 * t2 - r2 * inv_2si2 - (d1 * d1 + d2 * d2) * inv_2sn2
    return val - OUTSIDE * (r2 >= 1.0)


@njit(inline=True)
def log_constant(l11, l22, sigma_int2, sigma_n2, log_trunc):
    """The node-independent part of ln p: ln(2 l11 l22) of the change of variables, the two
    Gaussians' 1/(2πσ²) and the truncation constant ``log_trunc`` = ln(1 − e^{−1/(2σ_int²)})."""
    return (
        math.log(2.0) + np.log(l11 * l22) - 2.0 * LOG_2PI - np.log(sigma_int2 * sigma_n2)
        - log_trunc
    )  # fmt: skip


def log_truncation(sigma_int: float) -> float:
    """ln of the mass of N(0, σ_int² I) inside the unit disk, 1 − e^{−1/(2σ_int²)}."""
    return math.log(-math.expm1(-0.5 / sigma_int**2))


@njit(inline=True)
def edge_box(e1, e2, sigma_n):
    """The polar box of the edge rule about χ_obs, in the image plane: (ρ_lo, ρ_hi, φ0, Δφ),
    radii as ε = χ/(1 + √(1 − |χ|²)) within EDGE_WIDTHS σ_n of min(|χ_obs|, 1) and inside the
    unit disk, φ within φ0 ± Δφ."""
    rad = np.sqrt(e1 * e1 + e2 * e2)
    inside = np.minimum(rad, 1.0)
    span = EDGE_WIDTHS * sigma_n
    r_hi = np.minimum(1.0, inside + span)
    r_lo = np.maximum(0.0, inside - span)
    dphi = np.minimum(math.pi, span / np.maximum(inside, 1e-3))
    rho_lo = r_lo / (1.0 + np.sqrt(1.0 - r_lo * r_lo))
    rho_hi = r_hi / (1.0 + np.sqrt(1.0 - r_hi * r_hi))
    return rho_lo, rho_hi, np.arctan2(e2, e1), dphi


@njit(inline=True)
def edge_radial_log_factor(rho):
    """ln[ρ |∂χ/∂ε|] = ln[4ρ(1 − ρ²)/(1 + ρ²)³] of the edge rule's polar ε coordinates."""
    q = 1.0 + rho * rho
    return np.log(4.0 * rho * (1.0 - rho * rho) / (q * q * q))


@njit(inline=True)
def edge_node_exponent(rho, cos_phi, sin_phi, e1, e2, g1, g2, a, inv_2si2, inv_2sn2):
    """(|det M(y)|, −|χ_s|²/(2σ_int²) − |χ_obs − y|²/(2σ_n²)) at the image shape y = χ(ε),
    ε = ρ e^{iφ}: with :func:`edge_radial_log_factor`, ln|det M| + the exponent is the ln of
    the edge rule's integrand p_I(y) N₂(χ_obs − y; σ_n) ρ |∂χ/∂ε| less
    :func:`edge_log_constant` (the compiled rule multiplies by |det M| instead of adding its
    logarithm: one logarithm fewer a node)."""
    r = 2.0 * rho / (1.0 + rho * rho)
    y1 = r * cos_phi
    y2 = r * sin_phi
    s1, s2, m11, m12, m21, m22 = delens_matrix(y1, y2, g1, g2, a)
    d1 = e1 - y1
    d2 = e2 - y2
    expo = -(s1 * s1 + s2 * s2) * inv_2si2 - (d1 * d1 + d2 * d2) * inv_2sn2
    return np.abs(m11 * m22 - m12 * m21), expo


def edge_node_log_integrand(rho, phi, e1, e2, g1, g2, a, inv_2si2, inv_2sn2):
    """ln[p_I(y) N₂(χ_obs − y; σ_n) ρ |∂χ/∂ε|] (less :func:`edge_log_constant`) at the image
    shape y = χ(ε), ε = ρ e^{iφ}, with p_I = p_s(L⁻¹y)|det M| the noise-free density of images
    (numpy). The edge rule integrates over the image plane in ε, where p_I |∂χ/∂ε| is smooth
    up to the unit circle (|∂χ/∂ε| = 4(1 − ρ²)/(1 + ρ²)³); in χ it has a square-root edge that
    a rule in χ resolves badly at |g| ≳ 0.4."""
    abs_detm, expo = edge_node_exponent(
        rho, np.cos(phi), np.sin(phi), e1, e2, g1, g2, a, inv_2si2, inv_2sn2
    )
    return edge_radial_log_factor(rho) + np.log(abs_detm) + expo


@njit(inline=True)
def _logaddexp(u, v):
    top = np.maximum(u, v)
    return top + np.log1p(np.exp(-np.abs(u - v)))


@njit(inline=True)
def mis_node(t1, t2, e1, e2, g1, g2, a, sigma_int, sigma_n, image):
    """One node of the near-critical rule (method 4), less :func:`mis_log_constant`: multiple
    importance sampling with the balance heuristic over two proposals that do not depend on the
    de-lensed shape (so the estimate is continuous in g): the source prior N(0, σ_int² I)
    (``image`` False: χ_s = √2 σ_int t) and the noise in the image plane pulled back through
    the lens (``image`` True: y = χ_obs + √2 σ_n t, χ_s = L⁻¹(y)), whose density in χ_s is
    q₂ = N₂(χ_obs − L(χ_s); σ_n)/|det M(L(χ_s))|. The node's value is ln[f/(q₁ + q₂)] less
    constants, f = q₁ n the integrand (each proposal's e^{−t²} is the rule's weight function);
    −OUTSIDE where χ_s or y leaves the unit disk."""
    log_q1, log_n, abs_detm, out = mis_node_parts(t1, t2, e1, e2, g1, g2, a, sigma_int, sigma_n,
                                                  image)  # fmt: skip
    return mis_node_log_value(log_q1, log_n, abs_detm) - OUTSIDE * out


@njit(inline=True)
def mis_node_log_value(log_q1, log_n, abs_detm):
    """ln[f/(q₁ + q₂)] of one near-critical node from :func:`mis_node_parts`, f = q₁ n and
    q₂ = n/|det M|, in logarithms (inside or outside the unit disk alike)."""
    return log_q1 + log_n - _logaddexp(log_q1, log_n - np.log(abs_detm))


@njit(inline=True)
def mis_node_value(log_q1, log_n, abs_detm, ref):
    """e^{−ref} f/(q₁ + q₂) of one near-critical node from :func:`mis_node_parts`, in linear
    space: f/(q₁ + q₂) = q₁n/(q₁ + n/|det M|) = 1/(1/n + 1/(q₁|det M|)). Two exponentials and no
    logarithm (:func:`mis_node` takes two logarithms and two exponentials); ``ref`` keeps the
    sum of a galaxy's nodes in range (the compiled rule falls back to :func:`mis_node` where it
    is not)."""
    return 1.0 / (math.exp(ref - log_n) + math.exp(ref - log_q1) / abs_detm)


@njit(inline=True)
def mis_node_parts(t1, t2, e1, e2, g1, g2, a, sigma_int, sigma_n, image):
    """(ln q₁, ln n, |det M|, outside) of one near-critical node (:func:`mis_node`): ln of the
    source prior's Gaussian and of the noise N₂(χ_obs − y; σ_n) at the node (each with its
    1/σ² but not its 1/(2π)), the de-lensing Jacobian at the image shape y, and whether χ_s or
    y leaves the unit disk."""
    inv_si = 0.5 / (sigma_int * sigma_int)
    inv_sn = 0.5 / (sigma_n * sigma_n)
    if image:
        y1 = e1 + SQRT2 * sigma_n * t1
        y2 = e2 + SQRT2 * sigma_n * t2
        s1, s2, m11, m12, m21, m22 = delens_matrix(y1, y2, g1, g2, a)
        x1 = s1
        x2 = s2
    else:
        x1 = SQRT2 * sigma_int * t1 + 0.0 * e1  # an array where e1 is one (numba's typing)
        x2 = SQRT2 * sigma_int * t2 + 0.0 * e1
        n1, n2, den = _lens_map(x1, x2, g1, g2, a, 1.0)
        y1 = n1 / den
        y2 = n2 / den
        s1, s2, m11, m12, m21, m22 = delens_matrix(y1, y2, g1, g2, a)
    abs_detm = np.abs(m11 * m22 - m12 * m21)
    log_q1 = -(x1 * x1 + x2 * x2) * inv_si - math.log(sigma_int * sigma_int)
    d1 = e1 - y1
    d2 = e2 - y2
    log_n = -(d1 * d1 + d2 * d2) * inv_sn - np.log(sigma_n * sigma_n)
    out = (x1 * x1 + x2 * x2 >= 1.0) | (y1 * y1 + y2 * y2 >= 1.0)
    return log_q1, log_n, abs_detm, out


@njit(inline=True)
def mis_log_constant(log_trunc):
    """The near-critical rule's constants: Gauss–Hermite's 1/π, the integrand's second 1/(2π)
    (the proposals' own normalisations cancel against the integrand's), the truncation."""
    return -math.log(math.pi) - LOG_2PI - log_trunc


@njit(inline=True)
def edge_log_constant(sigma_int2, sigma_n2, log_trunc):
    return -2.0 * LOG_2PI - np.log(sigma_int2 * sigma_n2) - log_trunc


def _lse(vals):
    top = np.max(vals, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = top + np.log(np.sum(np.exp(vals - top), axis=0))
    return np.where(top > -0.5 * OUTSIDE, out, -np.inf)


def quadrature_log_density(e1, e2, g1, g2, a, sigma_int2, sigma_n2, log_trunc, code):
    """ln p of galaxies (numpy arrays) by the quadrature ``code`` of :func:`method` (1–5; one
    code for all): a Python loop over the nodes only.

    1, 2: Gauss–Hermite under the product proposal (the source prior where every node falls
    outside the unit disk). 3, the edge rule: Gauss–Legendre in polar ε coordinates of the
    image plane over the box of :func:`edge_box` about χ_obs, whose outer edge is the unit
    circle (:func:`edge_node_log_integrand`). 4, near a critical curve the product proposal
    swings with the de-lensed shape (a change of g of 1e-11 moved one galaxy's ln p by 257), so
    two proposals that do not depend on it are combined by the balance heuristic
    (:func:`mis_node`), Gauss–Hermite of order ORDERS[1] over each; 5, the same of order
    ORDERS[2].
    """
    si = math.sqrt(sigma_int2)
    sn2 = np.broadcast_to(sigma_n2, e1.shape)
    zero = np.zeros(e1.shape)
    inv_si, inv_sn = 0.5 / sigma_int2, 0.5 / sn2
    args = (e1, e2, g1, g2, a)
    if code >= 4:
        nodes, logw, sn = GH_NODES[code - 3], GH_LOGW[code - 3], np.sqrt(sn2)
        return _lse(np.stack([
            logw[i] + logw[j] + mis_node(nodes[i], nodes[j], *args, si, sn, image)
            for image in (False, True) for i in range(nodes.size) for j in range(nodes.size)
        ])) + mis_log_constant(log_trunc)  # fmt: skip
    if code == 3:
        r_lo, r_hi, phi0, dphi = edge_box(e1, e2, np.sqrt(sn2))
        hr, hp = 0.5 * (r_hi - r_lo), dphi
        vals = np.stack([
            np.log(GL_WEIGHTS[i] * GL_PHI_WEIGHTS[j] * hr * hp) + edge_node_log_integrand(
                r_lo + hr * (GL_NODES[i] + 1.0), phi0 + hp * GL_PHI_NODES[j], *args, inv_si, inv_sn
            )
            for i in range(EDGE_ORDER) for j in range(EDGE_ORDER_PHI)
        ])  # fmt: skip
        return _lse(vals) + edge_log_constant(sigma_int2, sn2, log_trunc)
    s1, s2, m11, m12, m21, m22 = delens_matrix(*args)
    mu1, mu2, l11, l21, l22 = proposal(s1, s2, m11, m12, m21, m22, sigma_int2, sn2)
    nodes, logw = GH_NODES[code - 1], GH_LOGW[code - 1]
    out = _gauss_hermite(*args, mu1, mu2, l11, l21, l22, sigma_int2, sn2, log_trunc, nodes, logw)
    lost = ~np.isfinite(out)
    if lost.any():  # every node outside the unit disk: the source prior as the proposal
        z = zero[lost]
        out[lost] = _gauss_hermite(*(v[lost] for v in args), z, z, z + si, z, z + si,
                                   sigma_int2, sn2[lost], log_trunc, nodes, logw)  # fmt: skip
    return out


def _gauss_hermite(e1, e2, g1, g2, a, mu1, mu2, l11, l21, l22, sigma_int2, sigma_n2, log_trunc,
                   nodes, logw):  # fmt: skip
    inv_si, inv_sn = 0.5 / sigma_int2, 0.5 / sigma_n2
    vals = np.stack([
        logw[i] + logw[j] + node_log_integrand(
            nodes[i], nodes[j], e1, e2, g1, g2, a, mu1, mu2, l11, l21, l22, inv_si, inv_sn
        )
        for i in range(nodes.size) for j in range(nodes.size)
    ])  # fmt: skip
    with np.errstate(invalid="ignore", divide="ignore"):
        const = log_constant(l11, l22, sigma_int2, sigma_n2, log_trunc)
    return _lse(vals) + const


#: node evaluations × galaxies per call of a numpy quadrature (memory: ~8 bytes each, a few
#: arrays of this size at once)
QUADRATURE_BATCH = 2**22


def quadrature_chunks(which: np.ndarray, nodes_per_code: dict[int, int]):
    """(code, galaxy indices) of the galaxies that ``which`` assigns each rule, in chunks of at
    most QUADRATURE_BATCH / nodes galaxies (the numpy references evaluate every node of every
    galaxy of a call at once)."""
    for code, nodes in nodes_per_code.items():
        idx = np.flatnonzero(which == code)
        step = max(1, QUADRATURE_BATCH // nodes)
        for i in range(0, idx.size, step):
            yield code, idx[i : i + step]


def log_density(
    e, gamma, one_minus_kappa, sigma_int: float, sigma_n, *, max_code: int = TOP_CODE
) -> np.ndarray:
    """ln p(χ_obs | κ, γ) of the noise convolution, per galaxy (numpy; arrays broadcast).

    ``e`` complex observed χ, ``gamma`` complex γ (β applied), ``one_minus_kappa`` 1 − κ,
    ``sigma_int`` the source dispersion per component, ``sigma_n`` the noise σ per component
    (≥ 0; scalar or per galaxy; 0 gives the noise-free exact density); ``max_code``
    :data:`SCREEN_CODE` takes the lower-order rule next to a critical curve (a screened point).
    The reference for the compiled kernel; non-finite values are −∞.
    """
    e, gamma, a, sn = np.broadcast_arrays(
        np.asarray(e, complex), np.asarray(gamma, complex), one_minus_kappa, sigma_n
    )
    shape = e.shape
    e, gamma = e.ravel(), gamma.ravel()
    a = np.array(a, dtype=float).ravel()  # copies: broadcast views are read-only
    sn = np.array(sn, dtype=float).ravel()
    e1, e2, g1, g2 = e.real.copy(), e.imag.copy(), gamma.real.copy(), gamma.imag.copy()
    si2, sn2 = sigma_int**2, sn * sn
    log_trunc = log_truncation(sigma_int)
    with np.errstate(divide="ignore", invalid="ignore"):
        s1, s2, m11, m12, m21, m22 = delens_matrix(e1, e2, g1, g2, a)
        ratio, add = analytic_parts(s1, s2, m11, m12, m21, m22, g1, g2, a, si2, sn2)
        out = 0.5 * np.log(ratio) + add - math.log(2.0 * math.pi * si2) - log_trunc
        # rule_codes' inputs, from the de-lensed shape computed above (not de-lensed again)
        which = method((g1 * g1 + g2 * g2) / (a * a), sn, e1 * e1 + e2 * e2, s1 * s1 + s2 * s2)
        which = np.minimum(which, max_code)
        nodes = {1: ORDERS[0] ** 2, 2: ORDERS[1] ** 2, 3: EDGE_ORDER * EDGE_ORDER_PHI,
                 4: 2 * ORDERS[1] ** 2, 5: 2 * ORDERS[2] ** 2}  # fmt: skip
        for code, j in quadrature_chunks(which, nodes):
            out[j] = quadrature_log_density(
                e1[j], e2[j], g1[j], g2[j], a[j], si2, sn2[j], log_trunc, code
            )
    return np.where(np.isfinite(out), out, -np.inf).reshape(shape)
