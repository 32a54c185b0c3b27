"""How many clusters a bulleticity detection needs (the paper's Fig. 10).

The error in the mean of N offsets, each with the measurement scatter σ and the cosmic-shear
scatter σ_cs = 0.7″ (Dietrich et al. 2012) added in quadrature: √(σ² + σ_cs²)/√N. A k-σ detection of
a mean bulleticity b needs N ≥ k² (σ² + σ_cs²) / b².
"""

from __future__ import annotations

import math

import numpy as np

COSMIC_SHEAR_SCATTER = 0.7  # arcsec, 5 kpc at z = 0.6
BULLETICITY = {"z=0.6": 2.0, "z=0.3": 3.5}  # expected offsets [arcsec] (Massey et al. 2011)


def error_in_mean(sigma: float, n, *, cosmic: float = COSMIC_SHEAR_SCATTER) -> np.ndarray:
    return np.sqrt(sigma**2 + cosmic**2) / np.sqrt(np.asarray(n, dtype=float))


def clusters_needed(
    sigma: float, signal: float, *, n_sigma: float = 3.0, cosmic: float = COSMIC_SHEAR_SCATTER
) -> int:
    return int(math.ceil(n_sigma**2 * (sigma**2 + cosmic**2) / signal**2))
