"""Halo profiles, one class per profile, registered by name (``get_profile("nfw")``).

To add a profile: subclass :class:`HaloProfile` in a new module of this package, set ``name``,
``params``, ``units`` and ``bounds``, implement ``kappa_gamma`` for (K,) parameters and (N,)
positions, decorate with :func:`register`, and import the module here (``docs/profiles.md``).
"""

from . import einasto, isothermal, nfw, pe_nfw  # noqa: F401  (registration side effect)
from .base import (
    R_MIN_ARCSEC,
    HaloProfile,
    available_profiles,
    get_profile,
    parameter_units,
    register,
)

__all__ = [
    "HaloProfile",
    "R_MIN_ARCSEC",
    "available_profiles",
    "get_profile",
    "parameter_units",
    "register",
]
