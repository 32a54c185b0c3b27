"""Sky regions whose galaxies a fit leaves out: the strong-lensing core about a fixed position
(an X-ray peak, a BCG), or a mask (a star, a bad chip region).

Written in YAML as ``circle(x, y, r_min)`` or ``polygon(x1, y1, x2, y2, x3, y3, ...)``, in arcsec
in the catalogue's tangent-plane frame (the frame of its ``x``, ``y`` columns, +x west, +y
north). The positions are data, fixed before the fit: a region never follows a fitted halo, since
a selection that depends on the parameters would change the likelihood's data with them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

_FORM = re.compile(r"^\s*(circle|polygon)\s*\((.*)\)\s*$")


@dataclass(frozen=True)
class CircleRegion:
    x: float
    y: float
    r: float

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.hypot(x - self.x, y - self.y) < self.r

    def __str__(self) -> str:
        return f"circle({self.x!r}, {self.y!r}, {self.r!r})"


@dataclass(frozen=True)
class PolygonRegion:
    vertices: tuple[tuple[float, float], ...]

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        # imported here: matplotlib takes ~0.2 CPU-s to import, and only polygons need it
        from matplotlib.path import Path as _PolygonPath

        path = _PolygonPath(np.asarray(self.vertices))
        return path.contains_points(np.column_stack([x, y]))

    def __str__(self) -> str:
        return "polygon(" + ", ".join(f"{a!r}, {b!r}" for a, b in self.vertices) + ")"


Region = CircleRegion | PolygonRegion


def parse_region(text: str) -> Region:
    """A region from its YAML text; ValueError (with the reason) if it is not one."""
    m = _FORM.match(str(text))
    if not m:
        raise ValueError("expected circle(x, y, r_min) or polygon(x1, y1, x2, y2, x3, y3, ...)")
    kind, args = m.group(1), m.group(2)
    try:
        v = [float(a) for a in args.split(",")]
    except ValueError:
        raise ValueError(f"{kind}: its arguments must be numbers [arcsec]") from None
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{kind}: its arguments must be finite")
    if kind == "circle":
        if len(v) != 3 or v[2] <= 0:
            raise ValueError("circle(x, y, r_min) takes three numbers, r_min > 0 [arcsec]")
        return CircleRegion(*v)
    if len(v) < 6 or len(v) % 2:
        raise ValueError("polygon takes at least three (x, y) vertices [arcsec]")
    return PolygonRegion(tuple(zip(v[0::2], v[1::2], strict=True)))


def excluded(regions, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """True for the galaxies at (x, y) [arcsec] inside any of ``regions``."""
    out = np.zeros(np.shape(x), dtype=bool)
    for r in regions:
        out |= r.contains(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    return out
