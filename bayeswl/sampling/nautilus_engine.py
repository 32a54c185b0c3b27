"""Importance nested sampling with nautilus (Lange 2023): the only module that imports it.

:func:`run_nautilus` takes the same arguments as :func:`bayeswl.sampling.run_nested` (a
log-likelihood with a vectorised ``batch`` method, a prior transform with one, plain settings)
and returns the same :class:`~bayeswl.sampling.NestedRun`, so results, evidences, the SBC
machinery and the report do not know which engine ran. nautilus explores the unit cube with
neural-network-bounded shells and keeps every likelihood evaluation as an importance sample:

* ``samples``, ``samples_u``, ``logl``: every point of the posterior (the exploration phase
  left out, as nautilus' own ``discard_exploration=True``);
* ``logwt`` = ln(shell volume / points in the shell) + ln L, so ``logsumexp(logwt) = ln Z``
  as for dynesty; ``logvol`` = ln(shell volume / points in the shell), a point's prior volume;
* ``logzerr``: √(1/n_eff), the relative error of an importance-sampling estimate of Z with
  n_eff effective samples (an approximation; nautilus gives no error of its own);
* ``ncall``: nautilus' count of likelihood evaluations, ``niter`` the number of points.

Settings read from the :class:`~bayeswl.config.SamplerSpec`: nlive (nautilus' ``n_live``),
n_eff, f_live, n_networks, seed; a checkpoint is nautilus' own HDF5 file at
``checkpoint_file`` (``resume=True`` continues it).
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import nautilus
import numpy as np

from ..config import SamplerSpec
from ..errors import BayeswlInputError
from .dynesty_engine import NestedRun


def _identity(u: np.ndarray) -> np.ndarray:
    return u


def run_nautilus(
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
    """Sample the posterior and ln Z with nautilus; see the module docstring. ``periodic``:
    the unit-cube coordinates that wrap (nautilus' ``periodic``).

    ``checkpoint_tag`` is not needed: nautilus' checkpoint is HDF5 data, nothing is unpickled.
    """
    spec = settings if isinstance(settings, SamplerSpec) else SamplerSpec.model_validate(settings)
    if progress is None:
        progress = sys.stderr.isatty()
    t0 = time.process_time()

    def cube_loglike(u: np.ndarray) -> np.ndarray:
        return np.asarray(loglike.batch(prior_transform.batch(np.atleast_2d(u))), dtype=float)

    resumed = resume and checkpoint_file is not None and Path(checkpoint_file).exists()
    if checkpoint_file is not None and not resumed:
        Path(checkpoint_file).unlink(missing_ok=True)
    sampler = _new_sampler(cube_loglike, ndim, spec, checkpoint_file, resumed, periodic)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        sampler.run(
            f_live=spec.f_live,
            n_eff=spec.n_eff,
            discard_exploration=True,
            verbose=bool(progress),
        )
    run = _nested_run(sampler, prior_transform, spec, time.process_time() - t0)
    if resumed:
        run.settings["resumed"] = True
    return run


def _new_sampler(
    cube_loglike,
    ndim: int,
    spec: SamplerSpec,
    checkpoint_file: str | Path | None,
    resumed: bool,
    periodic: Sequence[int] = (),
) -> nautilus.Sampler:
    """A nautilus sampler on the unit cube, continuing ``checkpoint_file`` when ``resumed``."""
    try:
        return nautilus.Sampler(
            _identity,
            cube_loglike,
            n_dim=ndim,
            n_live=spec.nlive,
            n_networks=spec.n_networks,
            periodic=list(periodic) or None,
            vectorized=True,
            seed=spec.seed,
            filepath=None if checkpoint_file is None else str(checkpoint_file),
            resume=resumed,
        )
    except (OSError, KeyError, ValueError) as exc:
        if not resumed:
            raise
        # nautilus rewrites its HDF5 checkpoint in place: a run killed while writing leaves it
        # unreadable
        raise BayeswlInputError(
            f"checkpoint unreadable ({type(exc).__name__}: {exc}); it was probably interrupted "
            "while being written: rerun without --resume",
            source=str(checkpoint_file),
        ) from None


def _nested_run(
    sampler: nautilus.Sampler, prior_transform, spec: SamplerSpec, runtime_s: float
) -> NestedRun:
    """The finished sampler's posterior as a :class:`NestedRun` (see the module docstring)."""
    u, log_w, logl = (np.asarray(a, dtype=float) for a in sampler.posterior())
    logz = float(sampler.log_z)
    logwt = log_w + logz  # nautilus normalises log_w, so logsumexp(logwt) = ln Z
    n_eff = float(sampler.n_eff)
    w = np.exp(log_w)
    finite = np.isfinite(logl)
    information = float(np.sum(w[finite] * (logl[finite] - logz)))
    run = NestedRun(
        samples=np.asarray(prior_transform.batch(u), dtype=float),
        samples_u=u,
        logl=logl,
        logwt=logwt,
        logvol=logwt - logl,
        logz=logz,
        logzerr=math.sqrt(1.0 / max(n_eff, 1.0)),
        information=information,
        ncall=int(sampler.n_like),
        niter=int(u.shape[0]),
        runtime_s=runtime_s,
        method="nautilus",
        settings=spec.model_dump(),
    )
    run.engine = f"nautilus {nautilus.__version__}"
    return run
