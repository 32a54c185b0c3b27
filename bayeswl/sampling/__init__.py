"""The samplers: ln Z and posterior samples of a picklable vectorised log-likelihood under a
prior transform, returned as a :class:`NestedRun` of numpy arrays whatever engine ran.

* :mod:`.dynesty_engine`: dynesty's static nested sampler with batched proposals
  (:func:`run_nested`, the default engine);
* :mod:`.dynesty_patches`: the replacements of dynesty internals it runs with, only for a
  tested dynesty release;
* :mod:`.nautilus_engine`: importance nested sampling with nautilus (:func:`run_nautilus`,
  ``sampler: {engine: nautilus}``), imported only when a model asks for it.

Nothing here knows of catalogues, models or files beyond the checkpoint path it is given.
"""

from .dynesty_engine import (
    RWALK_DEFAULT_WALKS,
    BatchedRandomWalk,
    BatchedUniformBound,
    BatchedUnitCube,
    NestedRun,
    run_nested,
)

__all__ = [
    "RWALK_DEFAULT_WALKS",
    "BatchedRandomWalk",
    "BatchedUniformBound",
    "BatchedUnitCube",
    "NestedRun",
    "run_nested",
]
