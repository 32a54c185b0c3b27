"""Bayes factors between fits and their verbal scales."""

from __future__ import annotations

import math

#: Kass & Raftery (1995) on 2 ln B.
_KASS_RAFTERY = (
    (2.0, "not worth more than a bare mention"),
    (6.0, "positive"),
    (10.0, "strong"),
    (math.inf, "very strong"),
)
#: Jeffreys' scale on |ln B| as used in cosmology (Trotta 2008).
_JEFFREYS = ((1.0, "inconclusive"), (2.5, "weak"), (5.0, "moderate"), (math.inf, "strong"))


def bayes_factor(logz_a: float, err_a: float, logz_b: float, err_b: float) -> tuple[float, float]:
    """ln B_AB = ln Z_A − ln Z_B and its error (independent errors in quadrature)."""
    return logz_a - logz_b, math.hypot(err_a, err_b)


def wording(ln_b: float) -> dict[str, str]:
    """Kass–Raftery and Jeffreys words for the evidence in favour of the preferred model."""
    favoured = "A" if ln_b >= 0 else "B"
    two = 2.0 * abs(ln_b)
    kr = next(w for lim, w in _KASS_RAFTERY if two < lim)
    jf = next(w for lim, w in _JEFFREYS if abs(ln_b) < lim)
    return {"favours": favoured, "kass_raftery": kr, "jeffreys": jf}
