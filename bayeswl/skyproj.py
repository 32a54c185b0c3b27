"""The tangent plane of a sky catalogue: bayeswl's (x west, y north) arcsec about a centre,
and back to RA/Dec (ICRS degrees). Below the fit, which reports the RA/Dec of its estimates,
and the survey readers, which project their catalogues."""

from __future__ import annotations

import astropy.units as u
import numpy as np
from astropy.coordinates import SkyCoord

from .estimators import ESTIMATORS
from .results import position_halos


def sky_to_tangent(ra, dec, centre: SkyCoord) -> tuple[np.ndarray, np.ndarray]:
    """Tangent-plane x (west), y (north) [arcsec] of (ra, dec) [deg] about ``centre``."""
    c = SkyCoord(np.asarray(ra, dtype=float) * u.deg, np.asarray(dec, dtype=float) * u.deg)
    off = c.transform_to(centre.skyoffset_frame())
    return -off.lon.to_value(u.arcsec), off.lat.to_value(u.arcsec)


def tangent_to_sky(x, y, centre: SkyCoord) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`sky_to_tangent`: (ra, dec) [deg] of tangent-plane (x, y) [arcsec]."""
    frame = centre.skyoffset_frame()
    off = SkyCoord(
        lon=-np.asarray(x, dtype=float) * u.arcsec,
        lat=np.asarray(y, dtype=float) * u.arcsec,
        frame=frame,
    )
    icrs = off.transform_to("icrs")
    return icrs.ra.to_value(u.deg), icrs.dec.to_value(u.deg)


def estimated_sky_positions(
    param_names: list[str], estimates: dict[str, np.ndarray], centre: SkyCoord
) -> dict:
    """RA/Dec [deg] of every halo with a free position, for each point estimator:
    ``{"halos": [H], "estimators": [E], "ra": (H, E), "dec": (H, E)}``."""
    halos = position_halos(param_names)
    ests = [k for k in ESTIMATORS if k in estimates]
    ra = np.full((len(halos), len(ests)), np.nan)
    dec = np.full_like(ra, np.nan)
    for i, h in enumerate(halos):
        jx, jy = param_names.index(f"{h}.x"), param_names.index(f"{h}.y")
        xs = [float(estimates[k][jx]) for k in ests]
        ys = [float(estimates[k][jy]) for k in ests]
        ra[i], dec[i] = tangent_to_sky(xs, ys, centre)
    return {"halos": halos, "estimators": ests, "ra": ra, "dec": dec}
