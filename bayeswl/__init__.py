"""bayeswl: Bayesian weak-lensing astrometry of galaxy clusters.

Layers, from the bottom up: :mod:`bayeswl.cosmology` and :mod:`bayeswl.profiles` (physics),
:mod:`bayeswl.lensing`, :mod:`bayeswl.simulate` and :mod:`bayeswl.catalogue` (data),
:mod:`bayeswl.priors`, :mod:`bayeswl.likelihood` and :mod:`bayeswl.sampling` (inference),
:mod:`bayeswl.results` (storage), :mod:`bayeswl.batch` (orchestration),
:mod:`bayeswl.analysis` and :mod:`bayeswl.report` (reporting). Conventions: ``docs/conventions.md``.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("bayeswl")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
