"""The compiled reductions over galaxies of the shape likelihood (:mod:`bayeswl.likelihood`).

Each kernel takes κ and γ (γ₁, γ₂) at β = 1, (K, N), for K parameter points, the galaxies'
shapes and β (one entry per galaxy, or per (galaxy, β node)), and writes ln L per point
(``shape_loglike_*``: the sum over galaxies plus ``log_norm``) or per entry
(``galaxy_loglike_*``, for a mixture over redshift nodes). The forms are those of the numpy
reference, :meth:`bayeswl.likelihood.ShearLikelihood.galaxy_terms`: noise-free χ (``exact``
with the de-lensing Jacobian, or ``option7``), χ convolved with image-plane noise
(:mod:`bayeswl.noise`'s closed form and quadrature rules), and ε shapes
(:mod:`bayeswl.epsilon_density`). Non-finite values become −∞.

The kernels inline the formulas of :mod:`bayeswl.lensing`, :mod:`bayeswl.noise` and
:mod:`bayeswl.epsilon_density` and freeze their rules (Gauss–Hermite orders) at compilation; the
on-disk cache follows those modules (:func:`bayeswl._numba.clear_stale_kernel_cache`).
"""

from __future__ import annotations

import math

import numpy as np

from . import epsilon_density, noise
from ._numba import njit
from .lensing import jacobian_b2, jacobian_numerator, lensing_determinant, transform_components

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
    """The compiled reduction over galaxies of the χ terms of
    :meth:`bayeswl.likelihood.ShearLikelihood.galaxy_terms`.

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

#: the Gauss–Hermite rules of :mod:`bayeswl.noise`, flat for the compiled kernel
_GH_T = np.concatenate(noise.GH_NODES)
_GH_LOGW = np.concatenate(noise.GH_LOGW)
_GH_W = np.exp(_GH_LOGW)
_GH_START = np.array([0, *np.cumsum(noise.ORDERS)[:-1]], dtype=np.int64)
_GH_N = np.array(noise.ORDERS, dtype=np.int64)
_GL_T = np.asarray(noise.GL_NODES)
_GL_W = np.asarray(noise.GL_WEIGHTS)
_GL_PHI_T = np.asarray(noise.GL_PHI_NODES)
_GL_PHI_W = np.asarray(noise.GL_PHI_WEIGHTS)


@njit(inline=True)
def _online_lse(top, acc, v):
    """One step of a running log-sum-exp: (top, acc) with Σ e^v = acc e^top."""
    if v > top:
        return v, acc * math.exp(top - v) + 1.0
    return top, acc + math.exp(v - top)


@njit(inline=True)
def _lse_value(top, acc):
    return top + math.log(acc) if top > -0.5 * noise.OUTSIDE else -math.inf


@njit(inline=True)
def _quadrature_log_density(e1, e2, g1, g2, a, sigma_int2, sigma_n2, log_trunc, code, trig):
    """One galaxy's ln p by :func:`bayeswl.noise.quadrature_log_density`'s rule ``code``
    (``trig`` a (2, EDGE_ORDER_PHI) scratch array for the edge rule)."""
    si = math.sqrt(sigma_int2)
    inv_si = 0.5 / sigma_int2
    inv_sn = 0.5 / sigma_n2
    if code >= 4:  # near a critical curve: two proposals continuous in g, balanced
        sn = math.sqrt(sigma_n2)
        start = _GH_START[code - 3]
        stop = start + _GH_N[code - 3]
        return _critical_sum(e1, e2, g1, g2, a, si, sn, start, stop) + noise.mis_log_constant(
            log_trunc
        )
    if code == 3:  # the edge rule, in the image plane: a sum of products, one exp a node
        r_lo, r_hi, phi0, dphi = noise.edge_box(e1, e2, math.sqrt(sigma_n2))
        hr = 0.5 * (r_hi - r_lo)
        c0, s0 = math.cos(phi0), math.sin(phi0)
        for j in range(noise.EDGE_ORDER_PHI):  # cos, sin of φ0 + Δφ t_j by angle addition
            cd, sd = math.cos(dphi * _GL_PHI_T[j]), math.sin(dphi * _GL_PHI_T[j])
            trig[0, j] = c0 * cd - s0 * sd
            trig[1, j] = s0 * cd + c0 * sd
        ref = noise.edge_node_exponent(r_lo + hr, c0, s0, e1, e2, g1, g2, a, inv_si, inv_sn)[1]
        acc = 0.0
        for i in range(noise.EDGE_ORDER):
            rho = r_lo + hr * (_GL_T[i] + 1.0)
            radial = _GL_W[i] * math.exp(noise.edge_radial_log_factor(rho))
            part = 0.0
            for j in range(noise.EDGE_ORDER_PHI):
                abs_detm, expo = noise.edge_node_exponent(
                    rho, trig[0, j], trig[1, j], e1, e2, g1, g2, a, inv_si, inv_sn
                )
                part += _GL_PHI_W[j] * abs_detm * math.exp(expo - ref)
            acc += radial * part
        if not acc > 0.0:
            return -math.inf
        const = noise.edge_log_constant(sigma_int2, sigma_n2, log_trunc)
        return math.log(acc * hr * dphi) + ref + const
    s1, s2, m11, m12, m21, m22 = noise.delens_matrix(e1, e2, g1, g2, a)
    mu1, mu2, l11, l21, l22 = noise.proposal(s1, s2, m11, m12, m21, m22, sigma_int2, sigma_n2)
    out = _gauss_hermite(
        e1, e2, g1, g2, a, mu1, mu2, l11, l21, l22, sigma_int2, sigma_n2, log_trunc, code
    )
    if out == -math.inf:  # every node outside the unit disk: the source prior as proposal
        out = _gauss_hermite(
            e1, e2, g1, g2, a, 0.0, 0.0, si, 0.0, si, sigma_int2, sigma_n2, log_trunc, code
        )
    return out


#: a linear-space sum of a galaxy's near-critical nodes is trusted within (1/LINEAR_RANGE,
#: LINEAR_RANGE) of e^ref (far from under- and overflow); outside it, and where ref is not
#: finite, the nodes are summed again in logarithms
LINEAR_RANGE = 1e250


@njit(inline=True)
def _critical_sum(e1, e2, g1, g2, a, si, sn, start, stop):
    """ln Σ of the near-critical rule's weighted nodes (:func:`bayeswl.noise.mis_node`, less
    :func:`bayeswl.noise.mis_log_constant`), Gauss–Hermite nodes start…stop of both proposals.

    Summed in linear space relative to ref, the node value at the image proposal's centre
    (y = χ_obs), by :func:`bayeswl.noise.mis_node_value`: 2 exponentials a node instead of 4
    transcendental functions; in logarithms (as the numpy reference) where ref or the sum is
    out of range."""
    lq1, ln_, det, _ = noise.mis_node_parts(0.0, 0.0, e1, e2, g1, g2, a, si, sn, True)
    ref = noise.mis_node_log_value(lq1, ln_, det)
    if math.isfinite(ref):
        acc = 0.0
        for image in (False, True):
            for p in range(start, stop):
                for q in range(start, stop):
                    lq1, ln_, det, out = noise.mis_node_parts(
                        _GH_T[p], _GH_T[q], e1, e2, g1, g2, a, si, sn, image
                    )
                    if not out:
                        acc += _GH_W[p] * _GH_W[q] * noise.mis_node_value(lq1, ln_, det, ref)
        if 1.0 / LINEAR_RANGE < acc < LINEAR_RANGE:
            return math.log(acc) + ref
    top, acc = -math.inf, 0.0
    for image in (False, True):
        for p in range(start, stop):
            for q in range(start, stop):
                v = (
                    _GH_LOGW[p]
                    + _GH_LOGW[q]
                    + noise.mis_node(_GH_T[p], _GH_T[q], e1, e2, g1, g2, a, si, sn, image)
                )
                top, acc = _online_lse(top, acc, v)
    return _lse_value(top, acc)


@njit(inline=True)
def _gauss_hermite(e1, e2, g1, g2, a, mu1, mu2, l11, l21, l22, sigma_int2, sigma_n2, log_trunc,
                   which):  # fmt: skip
    start = _GH_START[which - 1]
    stop = start + _GH_N[which - 1]
    inv_si = 0.5 / sigma_int2
    inv_sn = 0.5 / sigma_n2
    top, acc = -math.inf, 0.0
    for p in range(start, stop):
        for q in range(start, stop):
            v = _GH_LOGW[p] + _GH_LOGW[q] + noise.node_log_integrand(
                _GH_T[p], _GH_T[q], e1, e2, g1, g2, a, mu1, mu2, l11, l21, l22, inv_si, inv_sn
            )  # fmt: skip
            top, acc = _online_lse(top, acc, v)
    return _lse_value(top, acc) + noise.log_constant(l11, l22, sigma_int2, sigma_n2, log_trunc)


@njit(inline=True)
def _noisy_galaxy(e1, e2, b, kappa, g1, g2, sn, sigma_int2):
    """One galaxy's closed-form parts (:func:`bayeswl.noise.analytic_parts`) and method."""
    a = 1.0 - b * kappa
    gg1 = b * g1
    gg2 = b * g2
    s1, s2, m11, m12, m21, m22 = noise.delens_matrix(e1, e2, gg1, gg2, a)
    ratio, add = noise.analytic_parts(
        s1, s2, m11, m12, m21, m22, gg1, gg2, a, sigma_int2, sn * sn
    )  # fmt: skip
    closed = noise.closed_form_applies(
        (gg1 * gg1 + gg2 * gg2) / (a * a), sn, e1 * e1 + e2 * e2, s1 * s1 + s2 * s2
    )
    return ratio, add, closed, a, gg1, gg2, s1, s2


@njit(fast=True)
def shape_loglike_noisy(kappa, g1, g2, e1, e2, beta, sn, sigma_int2, log_trunc, log_norm, screen,
                        out):  # fmt: skip
    """The exact form with image-plane noise (:func:`bayeswl.noise.log_density`, ``sn`` σ_n per
    galaxy) for the K points of κ, γ (K, N): ``log_norm`` plus Σ_i of ln p_i less its constant
    −ln(2πσ_int²) − ``log_trunc``. A point is first taken with the lower-order rule next to
    critical curves (:data:`bayeswl.noise.SCREEN_CODE`); where its ln L is above ``screen``,
    the galaxies whose rule was lowered are taken again at full order (``screen`` −∞: full
    order in one pass). Galaxies in blocks of :data:`BLOCK`, as the noise-free kernel: the
    closed form's ratios multiplied without a branch, one logarithm per block; the few galaxies
    that need quadrature are taken in a second pass over their block."""
    n = e1.size
    const = -math.log(2.0 * math.pi * sigma_int2) - log_trunc
    closed_in_block = np.empty(BLOCK, dtype=np.bool_)
    trig = np.empty((2, noise.EDGE_ORDER_PHI))
    lowered = np.empty(n, dtype=np.int64)  # galaxies whose rule was lowered, and their terms
    lowered_terms = np.empty(n)
    first = noise.SCREEN_CODE if screen > -math.inf else noise.TOP_CODE
    for k in range(kappa.shape[0]):
        tot = 0.0
        m = 0
        for blk in range((n + BLOCK - 1) // BLOCK):
            start = np.uint64(blk * BLOCK)
            stop = np.uint64(min(blk * BLOCK + BLOCK, n))
            prod = 1.0
            nquad = 0
            for i in range(start, stop):
                ratio, add, closed, a, gg1, gg2, s1, s2 = _noisy_galaxy(
                    e1[i], e2[i], beta[i], kappa[k, i], g1[k, i], g2[k, i], sn[i], sigma_int2
                )  # fmt: skip
                prod *= ratio if closed else 1.0
                tot += add if closed else 0.0
                nquad += 0 if closed else 1
                closed_in_block[i - start] = closed
            if 1.0 / BIG < prod < BIG:
                tot += 0.5 * math.log(prod)
                prod = 1.0
            if nquad == 0 and prod == 1.0:
                continue
            for i in range(start, stop):  # quadrature, or logarithms galaxy by galaxy
                if closed_in_block[i - start] and prod == 1.0:
                    continue
                ratio, add, closed, a, gg1, gg2, s1, s2 = _noisy_galaxy(
                    e1[i], e2[i], beta[i], kappa[k, i], g1[k, i], g2[k, i], sn[i], sigma_int2
                )  # fmt: skip
                if not closed:
                    which = noise.method(
                        (gg1 * gg1 + gg2 * gg2) / (a * a), sn[i], e1[i] * e1[i] + e2[i] * e2[i],
                        s1 * s1 + s2 * s2,
                    )  # fmt: skip
                    term = _quadrature_log_density(
                        e1[i], e2[i], gg1, gg2, a, sigma_int2, sn[i] * sn[i], log_trunc,
                        min(which, first), trig,
                    ) - const  # fmt: skip
                    tot += term
                    if which > first:
                        lowered[m] = i
                        lowered_terms[m] = term
                        m += 1
                elif prod != 1.0:
                    tot += 0.5 * math.log(ratio)
        if m > 0 and log_norm + tot > screen:
            for j in range(m):  # the lowered galaxies at full order
                i = lowered[j]
                ratio, add, closed, a, gg1, gg2, s1, s2 = _noisy_galaxy(
                    e1[i], e2[i], beta[i], kappa[k, i], g1[k, i], g2[k, i], sn[i], sigma_int2
                )  # fmt: skip
                tot += _quadrature_log_density(
                    e1[i], e2[i], gg1, gg2, a, sigma_int2, sn[i] * sn[i], log_trunc,
                    noise.TOP_CODE, trig,
                ) - const - lowered_terms[j]  # fmt: skip
        val = log_norm + tot
        out[k] = val if math.isfinite(val) else -math.inf


_EPS_GH_T = np.concatenate(epsilon_density.GH_NODES)
_EPS_GH_LOGW = np.concatenate(epsilon_density.GH_LOGW)
_EPS_GH_START = np.array([0, *np.cumsum(epsilon_density.ORDERS)[:-1]], dtype=np.int64)
_EPS_GH_N = np.array(epsilon_density.ORDERS, dtype=np.int64)


@njit(inline=True)
def _epsilon_rule(e1, e2, g1, g2, a, mu1, mu2, v, sigma_int2, sigma_n2, code):
    start = _EPS_GH_START[code - 1]
    stop = start + _EPS_GH_N[code - 1]
    sv = math.sqrt(2.0 * v)
    inv_si = 0.5 / sigma_int2
    inv_sn = 0.5 / sigma_n2
    top, acc = -math.inf, 0.0
    for p in range(start, stop):
        for q in range(start, stop):
            val = _EPS_GH_LOGW[p] + _EPS_GH_LOGW[q] + epsilon_density.node_log_integrand(
                _EPS_GH_T[p], _EPS_GH_T[q], e1, e2, g1, g2, a, mu1, mu2, sv, inv_si, inv_sn
            )  # fmt: skip
            top, acc = _online_lse(top, acc, val)
    return _lse_value(top, acc) + epsilon_density.quadrature_constant(v, sigma_int2, sigma_n2)


@njit(inline=True)
def _epsilon_galaxy(e1, e2, b, kappa, g1, g2, sn, sigma_int2, max_code):
    """One galaxy's ln p of its ε shape: the closed form or Gauss–Hermite as
    :func:`bayeswl.epsilon_density.method` says (rules above ``max_code`` lowered to it), and
    whether its rule was lowered."""
    a = 1.0 - b * kappa
    gg1 = b * g1
    gg2 = b * g2
    sn2 = sn * sn
    code = epsilon_density.method(gg1, gg2, a, sn)
    if code == 0:
        return epsilon_density.closed_form(e1, e2, gg1, gg2, a, sigma_int2, sn2), False
    lowered = code > max_code
    code = min(code, max_code)
    mu1, mu2, v = epsilon_density.proposal(e1, e2, gg1, gg2, a, sigma_int2, sn2)
    val = _epsilon_rule(e1, e2, gg1, gg2, a, mu1, mu2, v, sigma_int2, sn2, code)
    if val == -math.inf:  # every node outside the unit disk: the source prior as proposal
        val = _epsilon_rule(e1, e2, gg1, gg2, a, 0.0, 0.0, sigma_int2, sigma_int2, sn2, code)
    return val, lowered


@njit(fast=True)
def shape_loglike_epsilon(kappa, g1, g2, e1, e2, beta, sn, sigma_int2, offset, screen, out):
    """The exact form for ε shapes (``e1``, ``e2`` the observed ε, ``sn`` σ_n per galaxy in ε)
    at the K points of κ, γ (K, N): ``offset[k]`` (the selection of noisy shapes, ≤ 0) plus
    Σ_i ln p_i of :func:`bayeswl.epsilon_density.log_density`, the closed form or Gauss–Hermite
    per galaxy as its ``method`` says. Screened as :func:`shape_loglike_noisy`: the lower-order
    rule next to critical curves first (:data:`bayeswl.epsilon_density.SCREEN_CODE`), the
    lowered galaxies again at full order where ln L is above ``screen``."""
    n = e1.size
    lowered = np.empty(n, dtype=np.int64)
    lowered_terms = np.empty(n)
    first = epsilon_density.SCREEN_CODE if screen > -math.inf else epsilon_density.TOP_CODE
    for k in range(kappa.shape[0]):
        tot = offset[k]
        m = 0
        for i in range(n):
            val, low = _epsilon_galaxy(
                e1[i], e2[i], beta[i], kappa[k, i], g1[k, i], g2[k, i], sn[i], sigma_int2, first
            )  # fmt: skip
            tot += val
            if low:
                lowered[m] = i
                lowered_terms[m] = val
                m += 1
        if m > 0 and tot > screen:
            for j in range(m):
                i = lowered[j]
                val, low = _epsilon_galaxy(
                    e1[i], e2[i], beta[i], kappa[k, i], g1[k, i], g2[k, i], sn[i], sigma_int2,
                    epsilon_density.TOP_CODE,
                )  # fmt: skip
                tot += val - lowered_terms[j]
        out[k] = tot if math.isfinite(tot) else -math.inf


def _make_galaxy_kernel(exact: bool):
    """Per-entry terms of :meth:`bayeswl.likelihood.ShearLikelihood.galaxy_terms` (χ, no
    noise), compiled: out[k, i] for point k and entry i (a closure constant as
    :func:`_make_shape_kernel`)."""

    def galaxy_loglike(kappa, g1, g2, e1, e2, root, beta, inv_s2, out):
        for k in range(kappa.shape[0]):
            for i in range(e1.size):
                b = beta[i]
                om = 1.0 - b * kappa[k, i]
                gg1 = b * g1[k, i]
                gg2 = b * g2[k, i]
                n1, n2, den = _delens_c(e1[i], e2[i], gg1, gg2, om, -1.0)
                val = -0.5 * inv_s2[i] * ((n1 * n1 + n2 * n2) / (den * den))
                if exact:
                    num, den4 = _jacobian_parts(e1[i], e2[i], root[i], gg1, gg2, om, den)
                    val = val + math.log(num) - math.log(den4) if num > 0.0 else -math.inf
                out[k, i] = val

    return galaxy_loglike


galaxy_loglike_option7 = njit(_make_galaxy_kernel(False), fast=True)
galaxy_loglike_exact = njit(_make_galaxy_kernel(True), fast=True)


@njit(fast=True)
def galaxy_loglike_noisy(kappa, g1, g2, e1, e2, beta, sn, sigma_int2, log_trunc, max_code,
                         reduced, out):  # fmt: skip
    """Per-entry terms of the noise-convolved χ density (those of :func:`shape_loglike_noisy`,
    galaxy by galaxy) with rules up to ``max_code``; ``reduced[k]`` counts point k's entries
    whose rule was lowered to it."""
    const = -math.log(2.0 * math.pi * sigma_int2) - log_trunc
    trig = np.empty((2, noise.EDGE_ORDER_PHI))
    for k in range(kappa.shape[0]):
        for i in range(e1.size):
            ratio, add, closed, a, gg1, gg2, s1, s2 = _noisy_galaxy(
                e1[i], e2[i], beta[i], kappa[k, i], g1[k, i], g2[k, i], sn[i], sigma_int2
            )  # fmt: skip
            if closed:
                out[k, i] = 0.5 * math.log(ratio) + add
            else:
                which = noise.method(
                    (gg1 * gg1 + gg2 * gg2) / (a * a), sn[i], e1[i] * e1[i] + e2[i] * e2[i],
                    s1 * s1 + s2 * s2,
                )  # fmt: skip
                reduced[k] += which > max_code
                out[k, i] = _quadrature_log_density(
                    e1[i], e2[i], gg1, gg2, a, sigma_int2, sn[i] * sn[i], log_trunc,
                    min(which, max_code), trig,
                ) - const  # fmt: skip


@njit(fast=True)
def galaxy_loglike_epsilon(kappa, g1, g2, e1, e2, beta, sn, sigma_int2, max_code, reduced, out):
    """Per-entry ln p of ε shapes (those of :func:`shape_loglike_epsilon`, galaxy by galaxy)."""
    for k in range(kappa.shape[0]):
        for i in range(e1.size):
            out[k, i], lowered = _epsilon_galaxy(
                e1[i], e2[i], beta[i], kappa[k, i], g1[k, i], g2[k, i], sn[i], sigma_int2,
                max_code,
            )  # fmt: skip
            reduced[k] += lowered
