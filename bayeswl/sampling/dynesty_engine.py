"""Nested sampling with dynesty: the only module, with its patches beside it, that imports it.

:func:`run_nested` takes a picklable log-likelihood with a vectorised ``batch`` method, a picklable
prior transform, and plain settings, and returns a :class:`NestedRun` of numpy arrays. The nlive
initial live points are drawn from the seeded ``rstate`` and evaluated in one batched call.
With ``sample: rwalk`` and ``queue_size`` > 1 the random walks of a whole proposal queue advance
in lockstep (:class:`BatchedRandomWalk`), one batched likelihood call per step, and in static
runs the unit-cube phase before the first bound update is batched too
(:class:`BatchedUnitCube`); otherwise
dynesty's own samplers call the likelihood one point at a time. Checkpoints are written every
``checkpoint_every`` seconds with dynesty's own save (write to a temporary file, then rename),
signed with this user's key (:mod:`bayeswl.signed_pickle`); ``resume=True`` continues an
interrupted run from its checkpoint if the signature verifies.
"""

from __future__ import annotations

import contextlib
import copy
import sys
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import dynesty
import dynesty.bounding
import dynesty.sampler
import dynesty.utils
import numpy as np
from dynesty.internal_samplers import (
    RWalkSampler,
    SamplerReturn,
    UniformBoundSampler,
    UnitCubeSampler,
)
from dynesty.utils import get_random_generator

from ..config import SamplerSpec
from ..estimators import normalised_weights
from ..signed_pickle import signing
from .dynesty_patches import installed as dynesty_patches_installed

#: dynesty's own default number of random-walk steps (used when a spec sets walks: null)
RWALK_DEFAULT_WALKS = 25


@dataclass
class NestedRun:
    """The outcome of one nested-sampling run (dead points and final live points)."""

    samples: np.ndarray  # (n, D) physical parameters
    samples_u: np.ndarray  # (n, D) unit cube
    logl: np.ndarray
    logwt: np.ndarray
    logvol: np.ndarray
    logz: float
    logzerr: float
    information: float
    ncall: int
    niter: int
    runtime_s: float
    method: str
    settings: dict[str, Any]
    dynesty_version: str = dynesty.__version__
    engine: str = f"dynesty {dynesty.__version__}"  # the engine that ran, with its version

    def weights(self) -> np.ndarray:
        """Normalised importance weights of the samples."""
        return normalised_weights(self.logwt)


class _SharesModel:
    """Mixin of the batched samplers: they hold the vectorised likelihood and prior transform
    (keywords ``loglike``, ``transform``), do their work for the whole proposal queue in
    ``prepare_sampler`` (:meth:`_queue`) and hand finished results to dynesty's queue."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.loglike = kwargs["loglike"]
        self.transform = kwargs["transform"]

    def __deepcopy__(self, memo):
        # dynesty deep-copies its internal sampler; the likelihood and prior transform are
        # shared, not copied (a copy would also hide them from callers that instrument them)
        memo[id(self.loglike)] = self.loglike
        memo[id(self.transform)] = self.transform
        new = self.__class__.__new__(self.__class__)
        memo[id(self)] = new
        for key, value in self.__dict__.items():
            setattr(new, key, copy.deepcopy(value, memo))
        return new

    def prepare_sampler(self, loglstar=None, points=None, axes=None, seeds=None, **_):
        """dynesty's hook, called once per queue: the new points, as ``SamplerReturn``s."""
        return self._queue(loglstar, points, axes, get_random_generator(seeds[0]))

    @staticmethod
    def sample(args):
        return args


class _BatchedRejection(_SharesModel):
    """Rejection sampling of {ln L > ln L*} for a whole proposal queue in batched calls.

    dynesty draws one candidate at a time until one beats ln L*; here candidates for all
    ``queue_size`` requests are drawn together (:meth:`_propose`) and evaluated in one
    ``transform.batch`` and one ``loglike.batch`` call, and the first ``queue_size`` that beat
    ln L* are the new points: i.i.d. uniform in {ln L > ln L*} ∩ (the proposal's support), as
    dynesty's. The batch size follows the acceptance of the previous batch. ``ncalls`` counts
    every evaluation (those after the last accepted point go to it).
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.acceptance = 0.5

    def _propose(self, m: int, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def _queue(self, loglstar, points, axes, rng):
        q = len(points)
        us, vs, logls, calls = [], [], [], []
        since = 0  # evaluations since the last accepted point
        while len(logls) < q:
            want = q - len(logls)
            m = int(min(np.ceil(1.2 * want / self.acceptance), 100 * q))
            u = self._propose(m, rng)  # m drawn, len(u) <= m of them worth a likelihood call
            v = self.transform.batch(u)
            logl = np.asarray(self.loglike.batch(v), dtype=float)
            good = np.flatnonzero(logl > loglstar)
            self.acceptance = max(len(good), 1) / m
            m = len(u)
            last = -1
            for i in good[:want]:
                us.append(u[i])
                vs.append(v[i])
                logls.append(float(logl[i]))
                calls.append(since + i - last)
                since, last = 0, i
            since += m - 1 - last
        calls[-1] += since
        return [
            SamplerReturn(
                u=u,
                v=v,
                logl=logl,
                ncalls=int(n),
                evaluation_history=[],
                tuning_info=None,
                proposal_stats={"n_proposals": int(n)},
            )
            for u, v, logl, n in zip(us, vs, logls, calls, strict=True)
        ]


class BatchedUnitCube(_BatchedRejection, UnitCubeSampler):
    """dynesty's sampling of the whole unit cube (its phase before the first bound update),
    for a whole proposal queue in batched calls (:class:`_BatchedRejection`)."""

    def _propose(self, m, rng):
        return rng.random((m, self.ndim))


class BatchedUniformBound(_BatchedRejection, UniformBoundSampler):
    """dynesty's ``sample: unif`` (uniform within the bound, kept where ln L > ln L*) for a
    whole proposal queue in batched calls (:class:`_BatchedRejection`).

    Its correctness does not rest on a chain's mixing, only on the bound enclosing the
    likelihood contour (dynesty bootstraps the bound's enlargement for this sampler), which is
    why the reference posteriors use it. Candidates in a multi-ellipsoid bound are drawn as
    dynesty's ``MultiEllipsoid.sample`` draws them (an ellipsoid by volume, a uniform point in
    it, kept with probability 1/q where q ellipsoids contain it), vectorised; those outside the
    unit cube are dropped before any likelihood call.
    """

    def prepare_sampler(self, loglstar=None, points=None, axes=None, seeds=None, **kw):
        ns = kw["nested_sampler"]
        self.bound = ns.bound
        self.ndim, self.ncdim = ns.ndim, ns.ncdim
        if ns.bound.need_centers:
            self.bound.ctrs = ns.live_u[:, : ns.ncdim]
        return super().prepare_sampler(loglstar, points, axes, seeds)

    def _propose(self, m, rng):
        nc = self.ncdim
        bound, (lo, hi) = _unwrapped(self.bound)
        if type(bound) is dynesty.bounding.MultiEllipsoid:
            probs = np.exp(bound.logvol_ells - bound.logvol)
            idx = np.minimum(np.searchsorted(np.cumsum(probs), rng.random(m)), probs.size - 1)
            z = rng.standard_normal((m, nc))
            z *= (rng.random(m) ** (1.0 / nc) / np.linalg.norm(z, axis=1))[:, None]
            x = np.empty((m, nc))
            for a in np.unique(idx):  # one matrix product per ellipsoid
                sel = idx == a
                x[sel] = bound.ctrs[a] + z[sel] @ bound.ells[a].axes.T
            x = x[np.all((x > lo) & (x < hi), axis=1)]  # before the costlier overlap count
            n_in = np.zeros(len(x))
            for a in range(bound.nells):
                d = x - bound.ctrs[a]
                n_in += np.sum((d @ bound.ams[a]) * d, axis=1) < 1.0
            x = x[rng.random(len(x)) < 1.0 / np.maximum(n_in, 1.0)]  # 0 only by rounding
        else:
            x = np.asarray(bound.samples(m, rstate=rng)).reshape(m, nc)
            x = x[np.all((x > lo) & (x < hi), axis=1)]
        if bound is not self.bound:  # from the periodic bound's window back into [0, 1)
            x[:, self.bound.periodic] = np.mod(x[:, self.bound.periodic], 1.0)
        if nc < self.ndim:
            x = np.concatenate([x, rng.random((len(x), self.ndim - nc))], axis=1)
        return x


def _unwrapped(bound) -> tuple[Any, tuple[np.ndarray | float, np.ndarray | float]]:
    """The bound that draws the points and the open box they must fall in: a
    :class:`~dynesty.bounding.PeriodicBound`'s wrapped bound, whose periodic coordinates live in
    the window [lo, lo + 1) (the points to be taken modulo 1 after), or the bound itself and
    the unit cube."""
    if isinstance(bound, dynesty.bounding.PeriodicBound):
        lo = np.zeros(bound.ndim)
        lo[bound.periodic] = bound.lo
        return bound.bound, (lo, lo + 1.0)
    return bound, (0.0, 1.0)


class BatchedRandomWalk(_SharesModel, RWalkSampler):
    """dynesty's random walk, advanced in lockstep for the whole proposal queue.

    Each of the ``queue_size`` chains starts at a live point and takes exactly ``walks`` steps,
    proposed uniformly in the bounding ellipsoid of its start (scaled by the tuned ``scale``) and
    accepted when ln L > ln L*, exactly as :class:`dynesty.internal_samplers.RWalkSampler`
    does; dynesty's ``tune`` (inherited) adapts the scale to the target acceptance. The
    difference is the cost: every step of all chains is one vectorised prior transform and one
    vectorised likelihood call (``loglike.batch``, ``transform.batch``) instead of one Python
    round trip per point, so the work happens here in ``prepare_sampler`` and
    :meth:`sample` only hands the finished results back to dynesty's queue. ``ncalls`` counts
    likelihood evaluations (proposals outside the unit cube are rejected without one).
    """

    def _queue(self, loglstar, points, axes, rng):
        u = np.array(points, dtype=float)
        ax = np.array(axes, dtype=float)
        q, n = u.shape
        nc = ax.shape[1]
        periodic = self.sampler_kwargs.get("periodic")
        v = np.full_like(u, np.nan)
        logl = np.full(q, np.nan)
        walks = self.sampler_kwargs["walks"]
        n_accept = np.zeros(q, dtype=int)
        ncall = np.zeros(q, dtype=int)
        for _ in range(walks):
            z = rng.standard_normal((q, nc))
            # np.linalg.norm(z, axis=1) as numpy computes it, without its Python layer
            r = rng.random(q) ** (1.0 / nc) / np.sqrt(np.add.reduce(z * z, axis=1))
            prop = u.copy()
            prop[:, :nc] += self.scale * np.einsum("qij,qj->qi", ax, z * r[:, None])
            if n > nc:
                prop[:, nc:] = rng.random((q, n - nc))
            if periodic is not None:
                prop[:, periodic] = np.mod(prop[:, periodic], 1.0)
            inside = np.all((prop > 0.0) & (prop < 1.0), axis=1)
            ok = np.flatnonzero(inside)
            vp = self.transform.batch(prop[ok] if ok.size < q else prop)
            lp = np.asarray(self.loglike.batch(vp), dtype=float)
            ncall[ok] += 1
            acc = lp > loglstar
            take = ok[acc]
            u[take], v[take], logl[take] = prop[take], vp[acc], lp[acc]
            n_accept[take] += 1
        n_reject = walks - n_accept  # every step not accepted (outside the cube or ln L <= L*)
        stuck = np.flatnonzero(n_accept == 0)
        if stuck.size:  # no step accepted: the start point itself (as dynesty re-evaluates it)
            v[stuck] = self.transform.batch(u[stuck])
            logl[stuck] = self.loglike.batch(v[stuck])
            ncall[stuck] += 1
        return [
            SamplerReturn(
                u=u[i],
                v=v[i],
                logl=float(logl[i]),
                ncalls=int(ncall[i]),
                evaluation_history=[],
                tuning_info={
                    "accept": int(n_accept[i]),
                    "reject": int(n_reject[i]),
                    "scale": self.scale,
                },
                proposal_stats={"n_accept": int(n_accept[i]), "n_reject": int(n_reject[i])},
            )
            for i in range(q)
        ]


class _InProcessPool:
    """The 'pool' dynesty needs for a proposal queue: plain ``map`` in this process."""

    def __init__(self, size: int):
        self.size = size

    @staticmethod
    def map(fn, iterable):
        return map(fn, iterable)


def _sampler_kwargs(spec: SamplerSpec, loglike=None, prior_transform=None) -> dict[str, Any]:
    kw: dict[str, Any] = {"bound": spec.bound, "sample": spec.sample}
    queue = spec.queue_size  # SamplerSpec keeps it within the live set
    vectorised = queue > 1 and hasattr(loglike, "batch") and hasattr(prior_transform, "batch")
    if vectorised and kw["sample"] == "rwalk":
        kw["sample"] = BatchedRandomWalk(
            walks=spec.walks or RWALK_DEFAULT_WALKS, loglike=loglike, transform=prior_transform
        )
    elif vectorised and kw["sample"] == "unif":
        kw["sample"] = BatchedUniformBound(loglike=loglike, transform=prior_transform)
    if queue > 1:
        kw["pool"] = _InProcessPool(queue)
        kw["queue_size"] = queue
    if spec.facc is not None:
        kw["facc"] = spec.facc
    if spec.walks is not None and kw["sample"] == "rwalk":
        kw["walks"] = spec.walks
    if spec.slices is not None and kw["sample"] in ("slice", "rslice"):
        kw["slices"] = spec.slices
    return kw


def _batched(fn, points: np.ndarray) -> np.ndarray:
    """``fn`` over the rows of ``points``: one vectorised ``fn.batch`` call where it has one."""
    if hasattr(fn, "batch"):
        return np.asarray(fn.batch(points))
    return np.array([fn(p) for p in points])


def _initial_live_points(rstate, nlive: int, ndim: int, prior_transform, loglike) -> list:
    """nlive uniform unit-cube points with their parameters and ln L, each in one batched call."""
    u0 = rstate.random((nlive, ndim))
    v0 = _batched(prior_transform, u0)
    return [u0, v0, _batched(loglike, v0)]


#: the dynesty sampler class of each ``method``
_SAMPLERS = {"static": dynesty.NestedSampler, "dynamic": dynesty.DynamicNestedSampler}


def _new_static_sampler(loglike, prior_transform, ndim: int, nlive: int, rstate, kwargs: dict):
    """A static sampler started from prior draws, with the phase before its first bound update
    batched too."""
    sampler = dynesty.NestedSampler(
        loglike,
        prior_transform,
        ndim,
        nlive=nlive,
        rstate=rstate,
        live_points=_initial_live_points(rstate, nlive, ndim, prior_transform, loglike),
        **kwargs,
    )
    if isinstance(kwargs["sample"], _SharesModel):
        # dynesty's constructor fixes its point-by-point unit-cube sampler for that phase
        sampler.internal_sampler = BatchedUnitCube(
            ndim=ndim, loglike=loglike, transform=prior_transform
        )
    return sampler


def _dynamic_settings(spec: SamplerSpec, live_points: list | None) -> dict[str, Any]:
    """``run_nested`` arguments of a dynamic run: its batches, their weight and stopping rule,
    and the initial live points (None on resume)."""
    out = {
        "nlive_batch": spec.nlive_batch or spec.nlive,
        "wt_kwargs": {"pfrac": spec.pfrac},
        "maxbatch": None if spec.maxbatch is None else int(spec.maxbatch),
        "use_stop": spec.maxbatch is None,
    }
    if live_points is not None:
        out["live_points"] = live_points
    return out


def _collected(res, spec: SamplerSpec, runtime_s: float) -> NestedRun:
    """A :class:`NestedRun` from dynesty's results object."""
    return NestedRun(
        samples=np.asarray(res.samples),
        samples_u=np.asarray(res.samples_u),
        logl=np.asarray(res.logl),
        logwt=np.asarray(res.logwt),
        logvol=np.asarray(res.logvol),
        logz=float(np.asarray(res.logz)[-1]),
        logzerr=float(np.asarray(res.logzerr)[-1]),
        information=float(np.asarray(res.information)[-1]),
        ncall=int(np.sum(res.ncall)),
        niter=int(res.niter),
        runtime_s=runtime_s,
        method=spec.method,
        settings=spec.model_dump(),
    )


def run_nested(
    loglike,
    prior_transform,
    ndim: int,
    settings: SamplerSpec | Mapping[str, Any],
    *,
    checkpoint_file: str | Path | None = None,
    checkpoint_tag: str = "",
    resume: bool = False,
    progress: bool | None = None,
    periodic: Sequence[int] = (),
) -> NestedRun:
    """Run static or dynamic nested sampling and collect the results.

    ``periodic``: the unit-cube coordinates that wrap (u = 0 and 1 the same point; dynesty's
    ``periodic``: its bounds are built across the seam and walks step over it).

    Checkpoints are signed with this user's key and ``checkpoint_tag`` (what the fit is), and a
    checkpoint is unpickled on resume only if its signature verifies
    (:mod:`bayeswl.signed_pickle`).

    ``settings``: a :class:`~bayeswl.config.SamplerSpec` (a mapping is validated into one, so
    its defaults are the only ones): method (static|dynamic), nlive, bound, sample, walks,
    slices, queue_size, facc, dlogz, maxcall, seed, checkpoint_every [s]; for dynamic runs also
    nlive_batch, maxbatch (a fixed number of batches; None: dynesty's stopping rule) and pfrac
    (the posterior share of the batch weight, 1 = posterior only). ``progress=None`` shows
    dynesty's progress bar only when stderr is a terminal.
    """
    spec = settings if isinstance(settings, SamplerSpec) else SamplerSpec.model_validate(settings)
    method, nlive, dlogz, maxcall = spec.method, spec.nlive, spec.dlogz, spec.maxcall
    if progress is None:
        progress = sys.stderr.isatty()
    rstate = np.random.default_rng(spec.seed)
    ckpt = None if checkpoint_file is None else str(checkpoint_file)
    every = spec.checkpoint_every
    t0 = time.process_time()
    kwargs = _sampler_kwargs(spec, loglike, prior_transform)
    if periodic:
        kwargs["periodic"] = [int(i) for i in periodic]
    resumed = resume and ckpt is not None and Path(ckpt).exists()
    signed = signing(dynesty.utils, checkpoint_tag) if ckpt else contextlib.nullcontext()
    with warnings.catch_warnings(), dynesty_patches_installed(), signed:
        warnings.simplefilter("ignore", RuntimeWarning)
        common = {
            "maxcall": maxcall,
            "print_progress": progress,
            "checkpoint_file": ckpt,
            "checkpoint_every": every,
            "save_bounds": False,
            "resume": resumed,
        }
        if resumed:
            sampler = _SAMPLERS[method].restore(ckpt, pool=kwargs.get("pool"))
        elif method == "static":
            sampler = _new_static_sampler(loglike, prior_transform, ndim, nlive, rstate, kwargs)
        else:
            sampler = dynesty.DynamicNestedSampler(
                loglike, prior_transform, ndim, nlive=nlive, rstate=rstate, **kwargs
            )
        if method == "static":
            sampler.run_nested(dlogz=dlogz, **common)
        else:
            live = (
                None if resumed
                else _initial_live_points(rstate, nlive, ndim, prior_transform, loglike)
            )  # fmt: skip
            dyn = _dynamic_settings(spec, live)
            sampler.run_nested(dlogz_init=dlogz, nlive_init=nlive, **dyn, **common)
    run = _collected(sampler.results, spec, time.process_time() - t0)
    if resumed:
        run.settings["resumed"] = True
    return run
