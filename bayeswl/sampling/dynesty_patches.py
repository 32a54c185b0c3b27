"""dynesty's per-iteration bookkeeping, made cheaper without changing a number: the only place
where bayeswl replaces parts of dynesty.

* :func:`progress_integration`: ln w, ln Z and H in scalar arithmetic (dynesty: scipy's
  ``logsumexp`` of two numbers);
* :func:`get_seed_sequence`: the queue's seeds spawned lazily (dynesty: all of them eagerly);
* :func:`fill_queue`: a proposal queue's start points and ellipsoids drawn in one pass
  (:func:`draw_starts`; dynesty: one ``propose_live`` call per point).

Each is tested against dynesty's own code path (tests/test_fit.py: the same values, the same
seeds and generator state, the same run to the bit). :func:`installed` puts them in place while
a run goes and only for the dynesty versions they were checked against (:data:`TESTED`, also
the pin in pyproject.toml); any other dynesty runs its own code unchanged, slower.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence

import dynesty
import dynesty.bounding
import dynesty.sampler
import dynesty.utils
import numpy as np

#: dynesty versions [low, high) whose code these replacements were checked against
TESTED = ((3, 0), (3, 3))


def dynesty_is_tested(version: str = dynesty.__version__) -> bool:
    """Whether ``version`` (dynesty's ``__version__``) lies in :data:`TESTED`."""
    try:
        major_minor = tuple(int(p) for p in version.split(".")[:2])
    except ValueError:
        return False
    return TESTED[0] <= major_minor < TESTED[1]


def progress_integration(loglstar, loglstar_new, logz, logvol, dlogvol, h):
    """dynesty's per-iteration update of ln w, ln Z and H (``dynesty.utils.progress_integration``)
    in scalar arithmetic.

    dynesty writes the shell volume as scipy's ``logsumexp`` of two numbers, ~90 µs per
    iteration through scipy's array-API layer (0.4-0.6 s of a 4 s fit); here it is
    ln V + ln(½ expm1(Δ ln V)), the same quantity (to rounding). The other lines are dynesty's.
    """
    logdvol = logvol + math.log(0.5 * math.expm1(dlogvol))
    logwt = np.logaddexp(loglstar_new, loglstar) + logdvol
    logz_new = np.logaddexp(logz, logwt)
    lzterm = (
        math.exp(loglstar - logz_new + logdvol) * loglstar
        + math.exp(loglstar_new - logz_new + logdvol) * loglstar_new
    )
    h_new = lzterm + math.exp(logz - logz_new) * (h + logz) - logz_new
    return logwt, logz_new, h_new


class SpawnedSeeds(Sequence):
    """``SeedSequence(entropy).spawn(n)``, each child made only when it is asked for.

    Child i of a spawn is ``SeedSequence(entropy, spawn_key=(i,))`` (numpy's definition of
    ``spawn``), so every item equals the eager list's, and ``rstate`` advanced the same.
    """

    def __init__(self, entropy: np.ndarray, n: int):
        self.entropy, self.n = entropy, n

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self.n))]
        j = i + self.n if i < 0 else i
        if not 0 <= j < self.n:
            raise IndexError(i)
        return np.random.SeedSequence(self.entropy, spawn_key=(j,))


def get_seed_sequence(rstate: np.random.Generator, nitems: int) -> SpawnedSeeds:
    """dynesty's ``utils.get_seed_sequence`` (one seed per queued proposal), lazily.

    dynesty spawns ``queue_size`` seeds per queue fill, ~0.3 ms for 20, ~230 times a fit; the
    batched walk uses only the first. The same draw from ``rstate``, the same seeds.
    """
    return SpawnedSeeds(rstate.integers(0, 2**63 - 1, size=4), nitems)


#: a start point whose ellipsoid distance² is within this of 1 is checked by dynesty itself
#: (a batched einsum may round differently from dynesty's point-by-point one)
_CONTAINS_MARGIN = 1e-9

#: dynesty's own ``Sampler._fill_queue``, which :func:`fill_queue` wraps
_DYNESTY_FILL_QUEUE = dynesty.sampler.Sampler._fill_queue


def draw_starts(sampler, loglstar: float) -> list | None:
    """The (start point, axes) pairs that dynesty's ``propose_live`` would return for the rest of
    a proposal queue, drawn in one pass; None (``rstate`` untouched) where that does not apply.

    dynesty draws each start point and then an ellipsoid of its multi-ellipsoid bound, one point
    at a time (~30 µs each, ~5000 times a fit): ``rstate.choice`` of the live points above ln L*
    (the same draw as ``integers`` into them, ~8 µs cheaper) and the cumulative ellipsoid
    probabilities of ``bound.get_random_axes``, the same for every point of a queue. Here the
    draws come in the same order from ``rstate``, so they are the same numbers; dynesty's check
    that every start lies in the bound (which updates the bound when one does not) runs for the
    queue at once. Where a start is outside or too near the edge, ``rstate`` is put back and
    dynesty proposes the queue itself. Only for a :class:`~dynesty.bounding.MultiEllipsoid`, bare or
    wrapped in a :class:`~dynesty.bounding.PeriodicBound` (whose ``contains`` unwraps the point).
    """
    bound = sampler.bound
    periodic = isinstance(bound, dynesty.bounding.PeriodicBound)
    if periodic:  # its ellipsoids live on the window that puts the live points in one piece
        bound = bound.bound
    if type(bound) is not dynesty.bounding.MultiEllipsoid or bound.need_centers:
        return None
    live = np.nonzero(sampler.live_logl > loglstar)[0]
    need = sampler.queue_size - sampler.nqueue
    if live.size == 0 or need <= 0:
        return None
    rstate = sampler.rstate
    state = rstate.bit_generator.state
    cum = np.cumsum(np.exp(bound.logvol_ells - bound.logvol))
    picks, draws = np.empty(need, dtype=int), np.empty(need)
    for k in range(need):
        picks[k] = live[rstate.integers(live.size)]
        draws[k] = rstate.random()
    ells = np.minimum(np.searchsorted(cum, draws), cum.size - 1)
    u = sampler.live_u[picks]
    u_fit = sampler.bound._unwrap(u[:, : sampler.ncdim]) if periodic else u[:, : sampler.ncdim]
    delt = u_fit[:, None, :] - bound.ctrs[None, :, :]
    d2 = np.einsum("kai,aij,kaj->ka", delt, bound.ams, delt)
    if not np.all(np.min(d2, axis=1) < 1.0 - _CONTAINS_MARGIN):
        rstate.bit_generator.state = state
        return None
    return [(u[k].copy(), bound.ells[e].axes) for k, e in enumerate(ells)]


def fill_queue(self, loglstar):
    """dynesty's ``Sampler._fill_queue`` with the start points of :func:`draw_starts`.

    dynesty's method runs unchanged (its seeds, its call of the internal sampler); only its
    ``propose_live`` hands out the starts drawn beforehand. Installed on dynesty's ``Sampler``
    class while a run goes (:func:`installed`).
    """
    starts = draw_starts(self, loglstar)
    if starts is None:
        return _DYNESTY_FILL_QUEUE(self, loglstar)
    pending = iter(starts)
    self.propose_live = lambda *args: next(pending)
    try:
        return _DYNESTY_FILL_QUEUE(self, loglstar)
    finally:
        del self.propose_live


#: dynesty.sampler's module-level names that :func:`installed` replaces
FAST_PATHS = {
    "progress_integration": progress_integration,
    "get_seed_sequence": get_seed_sequence,
}


@contextlib.contextmanager
def installed():
    """dynesty's sampler uses :data:`FAST_PATHS` and :func:`fill_queue` (the same numbers,
    cheaper) while the block runs.

    Only for a dynesty in :data:`TESTED`, and each only where dynesty still calls its own
    function of that name; otherwise dynesty's own code runs unchanged. dynesty's functions are
    put back after.
    """
    if not dynesty_is_tested():
        yield
        return
    swapped = [
        name
        for name in FAST_PATHS
        if getattr(dynesty.sampler, name, None) is getattr(dynesty.utils, name, object())
    ]
    for name in swapped:
        setattr(dynesty.sampler, name, FAST_PATHS[name])
    sampler_class = dynesty.sampler.Sampler
    fill = sampler_class._fill_queue is _DYNESTY_FILL_QUEUE
    if fill:
        sampler_class._fill_queue = fill_queue
    try:
        yield
    finally:
        for name in swapped:
            setattr(dynesty.sampler, name, getattr(dynesty.utils, name))
        if fill:
            sampler_class._fill_queue = _DYNESTY_FILL_QUEUE
