"""Compiled NFW-family kernels (numba), with numpy as the fallback and the reference.

1. :func:`nfw_f_h_compiled`: f(X) and h(X) of :mod:`bayeswl.profiles.nfw` in one pass, each
   element taking only the branch it needs.
2. Interpolation tables of f and hb = 4h/X² as functions of q = X², one cubic per cell, 64
   cells per octave of q (the cell is read off the IEEE-754 exponent and mantissa bits of q:
   no logarithm per galaxy). Outside 2^-40 < q < 2^24 the exact forms are used. The relative
   error of the tables is < 1e-9 (tested), far below the 1e-6 of |g| allowed.
3. :func:`nfw_family_loglike`: the whole source-plane ln L of a model whose halos are all NFW or
   pseudo-elliptical NFW, for K points × N galaxies in one fused loop: per point the halo scales
   (r200c, r_s, δ_c, κ_s; c200 from Macciò 2008 when asked), per galaxy the summed κ and γ, the
   de-lensed shape and its χ². No temporaries of size K × N are made.

The formulas are those of ``nfw.py`` and ``pe_nfw.py`` (which stay the reference: tests compare
the two to 1e-10 with exact functions and to the table tolerance with tables). If numba cannot
be imported, :data:`HAVE_NUMBA` is False and bayeswl uses the numpy path.
"""

from __future__ import annotations

import functools
import math
import warnings

import numpy as np

try:
    import numba
except Exception:  # pragma: no cover - exercised by the fallback test via monkeypatching
    numba = None
    warnings.warn(
        "numba unavailable: bayeswl falls back to the (slower) numpy NFW path",
        RuntimeWarning,
        stacklevel=2,
    )

HAVE_NUMBA = numba is not None

_BAND = 1e-2
_F = (1.0, -2.0 / 3.0, 7.0 / 15.0, -12.0 / 35.0, 83.0 / 315.0, -146.0 / 693.0)
_f = (1.0 / 3.0, -2.0 / 5.0, 13.0 / 35.0, -20.0 / 63.0, 61.0 / 231.0)

#: table layout: octaves of q = X² from 2^E_MIN to 2^E_MAX, CELLS cells per octave
E_MIN, E_MAX, CELLS = -40, 24, 64
N_OCT = E_MAX - E_MIN
#: halo type codes of the fused kernel
NFW_CODE, PE_NFW_CODE = 0, 1
#: maccio08 concentration: columns equal to this code derive c200 from m200
DERIVED_MACCIO = -1


def _njit(fn):
    return numba.njit(cache=True, fastmath=False)(fn) if HAVE_NUMBA else fn


@_njit
def f_h_exact(x):
    """f(X) and h(X) for one X > 0 (the closed forms and series of nfw.py)."""
    t = x - 1.0
    if abs(t) < _BAND:
        F = 1.0 + t * (
            -2.0 / 3.0
            + t * (7.0 / 15.0 + t * (-12.0 / 35.0 + t * (83.0 / 315.0 + t * (-146.0 / 693.0))))
        )
        f = 1.0 / 3.0 + t * (
            -2.0 / 5.0 + t * (13.0 / 35.0 + t * (-20.0 / 63.0 + t * (61.0 / 231.0)))
        )
    elif x < 1.0:
        F = math.acosh(1.0 / x) / math.sqrt(1.0 - x * x)
        f = (1.0 - F) / (x * x - 1.0)
    else:
        F = math.acos(1.0 / x) / math.sqrt(x * x - 1.0)
        f = (1.0 - F) / (x * x - 1.0)
    if x < 1e-2:  # the small-X series of nfw.nfw_h
        big_l = math.log(2.0 / x)
        x2 = x * x
        return f, x2 * (
            big_l / 2.0
            - 0.25
            + x2 * (3.0 * big_l / 8.0 - 7.0 / 32.0 + x2 * (5.0 * big_l / 16.0 - 37.0 / 192.0))
        )
    return f, F + math.log(0.5 * x)


if HAVE_NUMBA:

    @numba.njit(cache=True)
    def _f_h_flat(x, f, h):  # pragma: no cover - compiled
        for i in range(x.size):
            f[i], h[i] = f_h_exact(x[i])


def nfw_f_h_compiled(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """f(X) and h(X) for any array of X > 0 (numba)."""
    xa = np.ascontiguousarray(x, dtype=np.float64)
    f = np.empty_like(xa)
    h = np.empty_like(xa)
    _f_h_flat(xa.reshape(-1), f.reshape(-1), h.reshape(-1))
    return f, h


def build_tables() -> np.ndarray:
    """Cubic coefficients, shape (2, N_OCT, CELLS, 4): [f, hb] × octave × cell × power of t."""
    from .nfw import nfw_f, nfw_h

    tnodes = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0])
    vand_inv = np.linalg.inv(np.vander(tnodes, 4, increasing=True))
    e = np.arange(E_MIN, E_MAX)[:, None, None]
    cell = np.arange(CELLS)[None, :, None]
    m = 0.5 + (cell + tnodes[None, None, :]) / (2.0 * CELLS)
    q = np.ldexp(m, e)
    x = np.sqrt(q)
    f = nfw_f(x)
    hb = 4.0 * nfw_h(x) / q
    out = np.empty((2, N_OCT, CELLS, 4))
    out[0] = f @ vand_inv.T
    out[1] = hb @ vand_inv.T
    return out


@functools.cache
def tables() -> np.ndarray:
    """The interpolation tables, built once per process (about 10 ms)."""
    return build_tables()


_FRAC_BITS = 52 - int(np.log2(CELLS))  # mantissa bits below the cell index


@_njit
def f_hb_bits(q, tables, buf, ibuf):
    """f and hb = 4h/X² at q = X² from the tables (exact forms outside their range).

    The cell is read off the IEEE-754 bits of q (``ibuf`` is an int64 view of the 1-element
    float64 ``buf``): exponent → octave, top mantissa bits → cell, the rest → position t in the
    cell. This is frexp without the call (3 ns instead of 8 per lookup).
    """
    buf[0] = q
    b = ibuf[0]
    o = ((b >> 52) & 0x7FF) - 1022 - E_MIN
    if o < 0 or o >= N_OCT:
        x = math.sqrt(q)
        f, h = f_h_exact(x)
        return f, 4.0 * h / q
    j = (b >> _FRAC_BITS) & (CELLS - 1)
    t = (b & ((1 << _FRAC_BITS) - 1)) * (1.0 / (1 << _FRAC_BITS))
    a = tables[0, o, j]
    c = tables[1, o, j]
    return (a[0] + t * (a[1] + t * (a[2] + t * a[3])), c[0] + t * (c[1] + t * (c[2] + t * c[3])))


@_njit
def f_hb_table(q, tables):
    """:func:`f_hb_bits` for one value (tests, tools)."""
    buf = np.empty(1)
    return f_hb_bits(q, tables, buf, buf.view(np.int64))


@_njit
def f_hb_exact(q, tables, buf, ibuf):
    x = math.sqrt(q)
    f, h = f_h_exact(x)
    return f, 4.0 * h / q


def _make_kernel(exact: bool):
    """The fused kernel with the tabulated radial functions, or with the exact forms (tests).

    ``exact`` is a closure constant, so numba compiles the branch away (a run-time flag in the
    inner loop stops it inlining the radial functions and costs a factor 2.5). The closure holds
    only that bool: a captured numba function would be pickled into numba's cache key with a
    per-process id, so the cache would never hit and every process would recompile (2.4 s).
    """

    def nfw_family_loglike(theta, fixed, spec, consts, x, y, e1, e2, beta, inv_s2, tables, out):
        """ln L for K points ``theta`` (K, D) of an NFW/PE-NFW model, written to ``out``.

        ``spec`` (H, 7) int: halo type, then for x, y, m200, c200, ellipticity, angle the
        column of theta (≥ 0), ``DERIVED_MACCIO`` (c200 from m200) or −(2 + index into
        ``fixed``).
        """
        # consts: rho_crit, sigma_crit_inf, mpc_to_arcsec, h, log_norm, r_min²; inv_s2 = 1/σ_i²
        rho_c, sig_inf, mpc2as, hub, log_norm, rmin2 = (
            consts[0],
            consts[1],
            consts[2],
            consts[3],
            consts[4],
            consts[5],
        )
        n_h = spec.shape[0]
        n_g = x.size
        xs = np.empty(n_h)
        ys = np.empty(n_h)
        inv_ts2 = np.empty(n_h)
        ks = np.empty(n_h)
        ca = np.empty(n_h)
        sa = np.empty(n_h)
        c2 = np.empty(n_h)
        s2 = np.empty(n_h)
        ep = np.empty(n_h)
        vals = np.empty(6)
        buf = np.empty(1)
        ibuf = buf.view(np.int64)
        for k in range(theta.shape[0]):
            for j in range(n_h):
                for p in range(6):
                    col = spec[j, 1 + p]
                    if col >= 0:
                        vals[p] = theta[k, col]
                    elif col == -1:  # derived Macciò concentration
                        vals[p] = 0.0
                    else:
                        vals[p] = fixed[-col - 2]
                m200 = vals[2]
                c200 = vals[3]
                if spec[j, 4] == -1:
                    c200 = 10.0 ** (0.830 - 0.098 * math.log10(max(m200, 1e-300) * hub / 1e12))
                xs[j] = vals[0]
                ys[j] = vals[1]
                if m200 > 0.0 and c200 > 0.0:
                    r200 = (3.0 * m200 / (4.0 * math.pi * 200.0 * rho_c)) ** (1.0 / 3.0)
                    r_s = r200 / c200
                    delta_c = (200.0 / 3.0) * c200**3 / (math.log1p(c200) - c200 / (1.0 + c200))
                    ks[j] = delta_c * rho_c * r_s / sig_inf
                    ts = r_s * mpc2as
                else:
                    ks[j] = 0.0
                    ts = 1.0
                inv_ts2[j] = 1.0 / (ts * ts)
                ep[j] = vals[4]
                ang = vals[5] * math.pi / 180.0
                ca[j] = math.cos(ang)
                sa[j] = math.sin(ang)
                c2[j] = math.cos(2.0 * ang)
                s2[j] = math.sin(2.0 * ang)
            chi2 = 0.0
            for i in range(n_g):
                kap = 0.0
                g1 = 0.0
                g2 = 0.0
                for j in range(n_h):
                    if ks[j] == 0.0:
                        continue
                    dx = x[i] - xs[j]
                    dy = y[i] - ys[j]
                    if spec[j, 0] == NFW_CODE:
                        r2 = dx * dx + dy * dy
                        if r2 < rmin2:
                            r2 = rmin2
                        if exact:
                            f, hb = f_hb_exact(r2 * inv_ts2[j], tables, buf, ibuf)
                        else:
                            f, hb = f_hb_bits(r2 * inv_ts2[j], tables, buf, ibuf)
                        gt = ks[j] * (hb - 2.0 * f)
                        kap += 2.0 * ks[j] * f
                        g1 -= gt * (dx * dx - dy * dy) / r2
                        g2 -= gt * 2.0 * dx * dy / r2
                    else:
                        xp = dx * ca[j] + dy * sa[j]
                        yp = -dx * sa[j] + dy * ca[j]
                        a = 1.0 - ep[j]
                        b = 1.0 + ep[j]
                        r2 = a * xp * xp + b * yp * yp
                        if r2 < 1e-8:
                            r2 = 1e-8
                        if exact:
                            f, hb = f_hb_exact(r2 * inv_ts2[j], tables, buf, ibuf)
                        else:
                            f, hb = f_hb_bits(r2 * inv_ts2[j], tables, buf, ibuf)
                        kk = 2.0 * ks[j] * f
                        kb = ks[j] * hb
                        ax2 = a * a * xp * xp / r2
                        by2 = b * b * yp * yp / r2
                        axy = a * b * xp * yp / r2
                        pxx = 2.0 * kk * ax2 + kb * (a - 2.0 * ax2)
                        pyy = 2.0 * kk * by2 + kb * (b - 2.0 * by2)
                        pxy = 2.0 * (kk - kb) * axy
                        kap += 0.5 * (pxx + pyy)
                        gr1 = 0.5 * (pxx - pyy)
                        g1 += gr1 * c2[j] - pxy * s2[j]
                        g2 += gr1 * s2[j] + pxy * c2[j]
                bi = beta[i]
                kap *= bi
                g1 *= bi
                g2 *= bi
                # de-lensing multiplied through by (1 − κ)² (lensing.delens_shape)
                om = 1.0 - kap
                ee1 = e1[i]
                ee2 = e2[i]
                gg1 = g1 * g1 - g2 * g2
                gg2 = 2.0 * g1 * g2
                n1 = om * om * ee1 - 2.0 * om * g1 + gg1 * ee1 + gg2 * ee2
                n2 = om * om * ee2 - 2.0 * om * g2 + gg2 * ee1 - gg1 * ee2
                den = om * om + g1 * g1 + g2 * g2 - 2.0 * om * (g1 * ee1 + g2 * ee2)
                chi2 += inv_s2[i] * (n1 * n1 + n2 * n2) / (den * den)
            val = -0.5 * chi2 + log_norm
            out[k] = val if math.isfinite(val) else -math.inf

    return nfw_family_loglike


if HAVE_NUMBA:
    # reassociation and FMA contraction let LLVM vectorise the sums (21 → 17 µs per point,
    # measured A/B); no nnan/ninf, so the −∞ guard for non-finite values stays
    nfw_family_loglike = numba.njit(cache=True, fastmath={"contract", "reassoc", "arcp", "nsz"})(
        _make_kernel(exact=False)
    )
    nfw_family_loglike_exact = numba.njit(cache=True)(_make_kernel(exact=True))
else:  # pragma: no cover
    nfw_family_loglike = nfw_family_loglike_exact = None
