"""The exact likelihood of ε-type shapes, ε = (a − b)/(a + b) e^{2iθ} (CONVENTIONS,
"Measurement noise": a survey's σ and weights are in its own convention, never in χ).

A catalogue of ε shapes (KiDS lensfit, DES metacalibration) is fitted in ε: the intrinsic
shapes are a 2-D Gaussian of σ_int per component *in ε*, truncated to |ε_s| < 1, and per-galaxy
measurement noise σ_n is per component of the observed ε. De-lensing is the Möbius map of
:func:`bayeswl.lensing.delens_epsilon`; written with γ and a = 1 − κ multiplied through (so
nothing divides by 1 − κ), with det A = a² − |γ|², P = |aε − γ|² and Q = |a − γ*ε|²,

* outside the critical curve (det A > 0): |ε_s|² = P/Q and |det ∂ε_s/∂ε| = (det A)²/Q²;
* inside (det A < 0, the anti-holomorphic branch): |ε_s|² = Q/P and |det ∂ε_s/∂ε| = (det A)²/P².

(P − Q = −(1 − |ε|²) det A, so |ε_s| < 1 whenever |ε| < 1, on both sides.) Without noise,
p(ε_obs) = p_s(ε_s) |det ∂ε_s/∂ε_obs| exactly.

The Möbius map is conformal, so image-plane noise pulled back to the source plane is isotropic
to first order: N₂(σ_n) in ε_obs becomes N₂(σ_n |h′|) about ε_s*, with |h′|² = J the Jacobian
above. The noise-convolved density p(ε_obs) = ∫ p_s(ε_s) N₂(ε_obs − L(ε_s); σ_n) d²ε_s is the
linearised Gaussian

    ln p ≈ ln J − ln(2π σ_t²) − |ε_s*|²/(2σ_t²) − ln(1 − e^{−1/(2σ_t²)}),   σ_t² = σ_int² + σ_n² J,

plus the first order in the map's curvature (:func:`closed_form`), exact at σ_n = 0. Where
that is not small (√q σ_n ≥ U_CLOSED, q = min(|g|², 1/|g|²)) the integral is taken by
Gauss–Hermite quadrature in the source plane under the product of the source prior and the
pulled-back noise (:func:`proposal`, :func:`node_log_integrand`), of order 4 far from a
critical curve rising to 64 next to one (:data:`ORDERS`, :data:`Q_STEPS`). Measured against
brute-force 2-D integration (tests/test_epsilon_density.py, docs/survey.md): |Δ ln p| ≤ 2e-3
per galaxy for |g| ≤ 0.45 at σ_n ≤ 0.1, ≤ 6e-3 up to |g| = 0.75 and far inside a critical
curve (with orders 4 and 8 only; the information equality per galaxy, which the likelihood
of a catalogue feels, is in docs/survey.md). A catalogue's shapes lie inside the unit circle,
so each density is divided by the probability of that (:mod:`bayeswl.epsilon_selection`).

Everything is plain arithmetic on scalars or arrays, so the numpy path (:func:`log_density`)
and the compiled kernel (:mod:`bayeswl.likelihood`) share the formulas.
"""

from __future__ import annotations

import math

import numpy as np

from ._numba import njit
from .noise import quadrature_chunks

LOG_2PI = math.log(2.0 * math.pi)


@njit(inline=True)
def delens_parts(e1, e2, g1, g2, a):
    """(|ε_s|², J = |det ∂ε_s/∂ε_obs|) of observed ε shapes (e1, e2) under γ and a = 1 − κ
    (scalars or arrays). J = 0 on the critical curve; a = γ = 0 gives NaN (callers map it)."""
    det = a * a - (g1 * g1 + g2 * g2)
    p1 = a * e1 - g1
    p2 = a * e2 - g2
    q1 = a - (g1 * e1 + g2 * e2)
    q2 = g2 * e1 - g1 * e2
    pp = p1 * p1 + p2 * p2
    qq = q1 * q1 + q2 * q2
    outside = (det > 0.0) * 1.0
    num = outside * pp + (1.0 - outside) * qq
    den = outside * qq + (1.0 - outside) * pp
    return num / den, det * det / (den * den)


@njit(inline=True)
def lens_map(x1, x2, g1, g2, a):
    """The Möbius lensing map of source shapes x (ε) with γ and a = 1 − κ multiplied through:
    (a x + γ)/(a + γ* x) outside the critical curve, (a + γ x*)/(a x* + γ*) inside."""
    det = a * a - (g1 * g1 + g2 * g2)
    o = (det > 0.0) * 1.0
    # γx* = g1x1 + g2x2 + i(g2x1 − g1x2) and γ*x = g1x1 + g2x2 + i(g1x2 − g2x1)
    r = g1 * x1 + g2 * x2
    t = g1 * x2 - g2 * x1
    n1 = o * (a * x1 + g1) + (1.0 - o) * (a + r)
    n2 = o * (a * x2 + g2) - (1.0 - o) * t
    d1 = o * (a + r) + (1.0 - o) * (a * x1 + g1)
    d2 = o * t - (1.0 - o) * (a * x2 + g2)
    dd = d1 * d1 + d2 * d2
    return (n1 * d1 + n2 * d2) / dd, (n2 * d1 - n1 * d2) / dd


@njit(inline=True)
def delens_map(e1, e2, g1, g2, a):
    """ε_s* = L⁻¹(ε_obs) as components: (aε − γ)/(a − γ*ε) outside the critical curve,
    (a − γε*)/(aε* − γ*) inside (:func:`bayeswl.lensing.delens_epsilon` with γ, a)."""
    det = a * a - (g1 * g1 + g2 * g2)
    o = (det > 0.0) * 1.0
    r = g1 * e1 + g2 * e2
    t = g1 * e2 - g2 * e1
    n1 = o * (a * e1 - g1) + (1.0 - o) * (a - r)
    n2 = o * (a * e2 - g2) + (1.0 - o) * t
    d1 = o * (a - r) + (1.0 - o) * (a * e1 - g1)
    d2 = -o * t - (1.0 - o) * (a * e2 - g2)
    dd = d1 * d1 + d2 * d2
    return (n1 * d1 + n2 * d2) / dd, (n2 * d1 - n1 * d2) / dd


@njit(inline=True)
def closed_form(e1, e2, g1, g2, a, sigma_int2, sigma_n2):
    """ln p of the noise convolution to first order in the map's curvature (module docstring),
    per galaxy, with γ and a = 1 − κ (scalars or arrays).

    In the image residual u = y − ε_obs, the Möbius inverse is exactly h(ε_obs + u) = ε_s* +
    h′u/(1 − cu) (inside the critical curve: of u*, h the map of ε*), and |h′(y)|² =
    J/|1 − cu|⁴. Under the Gaussian in u of the linearised integrand (isotropic, mean m,
    variance w per component) the first order in c adds 4 Re(c m) − Re(c[ε_s*⁎ h′ m² +
    J m(|m|² + 4w)])/σ_int² to the linearised ln p of :func:`log_density` at the same σ_t.
    """
    det = a * a - (g1 * g1 + g2 * g2)
    o = (det > 0.0) * 1.0
    z = e1 + 1j * e2
    gam = g1 + 1j * g2
    zb = o * z + (1.0 - o) * (e1 - 1j * e2)  # the variable the branch's map is Möbius in
    # outside: h(z) = (az − γ)/(a − γ*z); inside: M(w) = (a − γw)/(aw − γ*) at w = z*
    den = o * (a - gam.conjugate() * zb) + (1.0 - o) * (a * zb - gam.conjugate())
    num = o * (a * zb - gam) + (1.0 - o) * (a - gam * zb)
    s = num / den
    hp = (2.0 * o - 1.0) * det / (den * den)
    c = o * gam.conjugate() / den - (1.0 - o) * a / den
    jac = hp.real * hp.real + hp.imag * hp.imag
    st2 = sigma_int2 + sigma_n2 * jac
    e2s = s.real * s.real + s.imag * s.imag
    w = sigma_int2 * sigma_n2 / st2
    m = -(w * jac / sigma_int2) * s / hp
    mm = m.real * m.real + m.imag * m.imag
    bterm = c * (s.conjugate() * hp * m * m + jac * m * (mm + 4.0 * w))
    first = 4.0 * (c * m).real - bterm.real / sigma_int2
    return (np.log(jac) - LOG_2PI - np.log(st2) - 0.5 * e2s / st2
            - np.log(-np.expm1(-0.5 / st2)) + first)  # fmt: skip


#: the closed form is used where √q σ_n < U_CLOSED, q = min(|g|², 1/|g|²) (its error then
#: ≲ 1e-3 per galaxy); elsewhere Gauss–Hermite of order ORDERS[k], k the number of
#: Q_STEPS that q exceeds: nearer a critical curve the integrand varies faster (measured by the
#: information equality, bayeswl.analysis.information: at |g| = 0.97 order 8 gave a score
#: variance 3.8× order 64's, E[s²]/E[−H] 0.83 and a mean score 49 standard errors from 0; order
#: 64 0.95 and 0.8 se; at 0.94 order 32 0.99 and 0.5 se)
U_CLOSED = 0.012
Q_STEPS = (0.36, 0.6, 0.9)
ORDERS = (4, 8, 32, 64)
#: the highest rule :func:`method` assigns, and the rule that stands in for rules 3 and 4 at a
#: screened point (bayeswl.likelihood.SCREEN_MARGIN): order 8; against orders 32/64 at
#: |g| = 0.8–1.1, σ_int 0.26, σ_n 0.05, 400 shapes each: |Δ ln p| ≤ 0.94, mean ≤ 0.004
TOP_CODE = 4
SCREEN_CODE = 2
GH_NODES = tuple(np.polynomial.hermite.hermgauss(n)[0] for n in ORDERS)
GH_LOGW = tuple(np.log(np.polynomial.hermite.hermgauss(n)[1]) for n in ORDERS)
#: subtracted from a node's ln integrand outside the unit disk (a select without a branch)
OUTSIDE = 1e300


@njit(inline=True)
def method(g1, g2, a, sigma_n):
    """0: the closed form (always where σ_n = 0: the exact noise-free density); 1, 2:
    Gauss–Hermite of order ORDERS[code − 1] (the nearer the critical curve, the higher)."""
    g2abs = (g1 * g1 + g2 * g2) / (a * a)
    q = np.minimum(g2abs, 1.0 / g2abs)
    quad = (q * sigma_n * sigma_n >= U_CLOSED * U_CLOSED) * 1
    return quad * (1 + (q > Q_STEPS[0]) * 1 + (q > Q_STEPS[1]) * 1 + (q > Q_STEPS[2]) * 1)


@njit(inline=True)
def proposal(e1, e2, g1, g2, a, sigma_int2, sigma_n2):
    """Mean (μ1, μ2) and variance v per component of the Gaussian in the source plane that is
    the product of the source prior N(0, σ_int²) and the pulled-back noise N(ε_s*, σ_n² J)."""
    s1, s2 = delens_map(e1, e2, g1, g2, a)
    jac = delens_parts(e1, e2, g1, g2, a)[1]
    sb2 = sigma_n2 * jac
    f = sigma_int2 / (sigma_int2 + sb2)
    return f * s1, f * s2, f * sb2


@njit(inline=True)
def node_log_integrand(t1, t2, e1, e2, g1, g2, a, mu1, mu2, sv, inv_2si2, inv_2sn2):
    """ln of p_s(x) N₂(ε_obs − L(x); σ_n) e^{|t|²} at x = μ + √(2v) t, less the constants of
    :func:`quadrature_constant` (−OUTSIDE where |x| ≥ 1, where p_s is 0)."""
    x1 = mu1 + sv * t1
    x2 = mu2 + sv * t2
    r2 = x1 * x1 + x2 * x2
    y1, y2 = lens_map(x1, x2, g1, g2, a)
    d1 = e1 - y1
    d2 = e2 - y2
    val = t1 * t1 + t2 * t2 - r2 * inv_2si2 - (d1 * d1 + d2 * d2) * inv_2sn2
    return val - OUTSIDE * (r2 >= 1.0)


@njit(inline=True)
def quadrature_constant(v, sigma_int2, sigma_n2):
    """ln(2v) of the change of variables, the two Gaussians' 1/(2πσ²), the truncation of p_s."""
    return (np.log(2.0 * v) - 2.0 * LOG_2PI - np.log(sigma_int2 * sigma_n2)
            - np.log(-np.expm1(-0.5 / sigma_int2)))  # fmt: skip


def _quadrature(e1, e2, g1, g2, a, sigma_int2, sigma_n2, code):
    """ln p by Gauss–Hermite of order ORDERS[code − 1] under :func:`proposal` (numpy arrays;
    the source prior as the proposal where every node falls outside the unit disk)."""
    nodes, logw = GH_NODES[code - 1], GH_LOGW[code - 1]
    mu1, mu2, v = proposal(e1, e2, g1, g2, a, sigma_int2, sigma_n2)

    def rule(mu1, mu2, v):
        sv = np.sqrt(2.0 * v)
        vals = np.stack([
            logw[i] + logw[j] + node_log_integrand(
                nodes[i], nodes[j], e1, e2, g1, g2, a, mu1, mu2, sv, 0.5 / sigma_int2,
                0.5 / sigma_n2,
            )
            for i in range(nodes.size) for j in range(nodes.size)
        ])  # fmt: skip
        top = np.max(vals, axis=0)
        lse = top + np.log(np.sum(np.exp(vals - top), axis=0))
        return np.where(top > -0.5 * OUTSIDE, lse, -np.inf) + quadrature_constant(
            v, sigma_int2, sigma_n2
        )

    out = rule(mu1, mu2, v)
    lost = ~np.isfinite(out)
    if lost.any():
        z = np.zeros(e1.shape)
        out = np.where(lost, rule(z, z, z + sigma_int2), out)
    return out


def log_density(
    eps, gamma, one_minus_kappa, sigma_int: float, sigma_n=0.0, *, max_code: int = TOP_CODE
) -> np.ndarray:
    """ln p(ε_obs | κ, γ) per galaxy (numpy; arrays broadcast): ``eps`` complex observed ε,
    ``gamma`` complex γ (β applied), ``one_minus_kappa`` 1 − κ, ``sigma_int`` the intrinsic σ
    per component in ε, ``sigma_n`` the measurement noise σ per component in ε (≥ 0, scalar or
    per galaxy; 0 gives the exact noise-free density); ``max_code`` :data:`SCREEN_CODE` takes
    order 8 next to a critical curve (a screened point). The reference for the compiled kernel;
    non-finite values are −∞."""
    eps, gamma, a, sn = np.broadcast_arrays(
        np.asarray(eps, complex), np.asarray(gamma, complex), one_minus_kappa, sigma_n
    )
    shape = eps.shape
    e1, e2 = eps.real.ravel().copy(), eps.imag.ravel().copy()
    g1, g2 = gamma.real.ravel().copy(), gamma.imag.ravel().copy()
    a = np.asarray(a, dtype=float).ravel().copy()
    sn2 = np.asarray(sn, dtype=float).ravel() ** 2
    si2 = float(sigma_int) ** 2
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = np.asarray(closed_form(e1, e2, g1, g2, a, si2, sn2), dtype=float)
        which = np.minimum(method(g1, g2, a, np.sqrt(sn2)), max_code)
        nodes = {code: n * n for code, n in enumerate(ORDERS, start=1)}
        for code, j in quadrature_chunks(which, nodes):
            out[j] = _quadrature(e1[j], e2[j], g1[j], g2[j], a[j], si2, sn2[j], code)
    return np.where(np.isfinite(out), out, -np.inf).reshape(shape)
