"""Coverage of credible intervals: the fraction of realisations whose truth lies inside them."""

from __future__ import annotations

import math


def coverage(flags) -> dict:
    """Fraction of True in ``flags`` with its binomial error."""
    flags = list(flags)
    n = len(flags)
    if n == 0:
        return {"fraction": math.nan, "error": math.nan, "n": 0}
    p = sum(bool(f) for f in flags) / n
    return {"fraction": p, "error": math.sqrt(max(p * (1 - p), 1.0 / n) / n), "n": n}
