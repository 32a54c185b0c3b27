"""Nested sampling with dynesty: the only module that imports it.

:func:`run_nested` takes a picklable log-likelihood with a vectorised ``batch`` method, a picklable
prior transform, and plain settings, and returns a :class:`NestedRun` of numpy arrays. The nlive
initial live points are drawn from the seeded ``rstate`` and evaluated in one batched call;
proposal chains (rwalk, slice) then call the likelihood one point at a time, as dynesty's
internal samplers require. Checkpoints are written every ``checkpoint_every`` seconds with
dynesty's own save (write to a temporary file, then rename); ``resume=True`` continues an
interrupted run from its checkpoint.
"""

from __future__ import annotations

import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import dynesty
import numpy as np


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

    def weights(self) -> np.ndarray:
        """Normalised importance weights of the samples."""
        w = np.exp(self.logwt - self.logwt.max())
        return w / w.sum()


def _sampler_kwargs(settings: dict[str, Any]) -> dict[str, Any]:
    kw = {"bound": settings.get("bound", "multi"), "sample": settings.get("sample", "rwalk")}
    if settings.get("walks") is not None and kw["sample"] == "rwalk":
        kw["walks"] = int(settings["walks"])
    if settings.get("slices") is not None and kw["sample"] in ("slice", "rslice"):
        kw["slices"] = int(settings["slices"])
    return kw


def _batched(fn, points: np.ndarray) -> np.ndarray:
    """``fn`` over the rows of ``points``: one vectorised ``fn.batch`` call where it has one."""
    if hasattr(fn, "batch"):
        return np.asarray(fn.batch(points))
    return np.array([fn(p) for p in points])


def run_nested(
    loglike,
    prior_transform,
    ndim: int,
    settings: dict[str, Any],
    *,
    checkpoint_file: str | Path | None = None,
    resume: bool = False,
    progress: bool | None = None,
) -> NestedRun:
    """Run static or dynamic nested sampling and collect the results.

    ``settings`` keys: method (static|dynamic), nlive, bound, sample, walks, slices, dlogz,
    maxcall, seed, checkpoint_every [s]. ``progress=None`` shows dynesty's progress bar only when
    stderr is a terminal.
    """
    method = settings.get("method", "static")
    nlive = int(settings.get("nlive", 250))
    dlogz = float(settings.get("dlogz", 0.1))
    maxcall = settings.get("maxcall")
    if progress is None:
        progress = sys.stderr.isatty()
    rstate = np.random.default_rng(int(settings.get("seed", 0)))
    ckpt = None if checkpoint_file is None else str(checkpoint_file)
    every = float(settings.get("checkpoint_every", 60.0))
    t0 = time.process_time()
    kwargs = _sampler_kwargs(settings)
    resumed = resume and ckpt is not None and Path(ckpt).exists()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        common = {
            "maxcall": maxcall,
            "print_progress": progress,
            "checkpoint_file": ckpt,
            "checkpoint_every": every,
            "save_bounds": False,
            "resume": resumed,
        }
        if method == "static":
            if resumed:
                sampler = dynesty.NestedSampler.restore(ckpt)
            else:
                u0 = rstate.random((nlive, ndim))
                v0 = _batched(prior_transform, u0)
                l0 = _batched(loglike, v0)
                sampler = dynesty.NestedSampler(
                    loglike,
                    prior_transform,
                    ndim,
                    nlive=nlive,
                    rstate=rstate,
                    live_points=[u0, v0, l0],
                    **kwargs,
                )
            sampler.run_nested(dlogz=dlogz, **common)
        elif method == "dynamic":
            if resumed:
                sampler = dynesty.DynamicNestedSampler.restore(ckpt)
            else:
                sampler = dynesty.DynamicNestedSampler(
                    loglike, prior_transform, ndim, nlive=nlive, rstate=rstate, **kwargs
                )
            sampler.run_nested(dlogz_init=dlogz, nlive_init=nlive, **common)
        else:
            raise ValueError(f"unknown sampling method {method!r}")
    res = sampler.results
    run = NestedRun(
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
        runtime_s=time.process_time() - t0,
        method=method,
        settings=dict(settings),
    )
    if resumed:
        run.settings["resumed"] = True
    return run
