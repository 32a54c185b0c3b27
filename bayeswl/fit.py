"""One fit: a catalogue and a model in, a result file out (glue between the layers)."""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from astropy.table import Table

from . import __version__
from .catalogue import file_sha256
from .config import ModelConfig, SamplerSpec, pydantic_validate
from .estimators import estimates
from .likelihood import PriorTransform, build_likelihood
from .model import ModelSpace
from .polish import polish_maximum
from .results import FitResult, write_result
from .sampling import run_nested


def sampler_settings(
    model: ModelConfig, *, seed: int | None = None, nlive: int | None = None
) -> SamplerSpec:
    """The model's sampler spec with command-line ``seed``/``nlive`` applied, validated like
    the YAML (``--nlive 0`` is a one-line error, not a dynesty traceback)."""
    updates = {k: v for k, v in (("seed", seed), ("nlive", nlive)) if v is not None}
    if not updates:
        return model.sampler
    data = {**model.sampler.model_dump(), **updates}
    if "nlive" in updates:  # a smaller live set takes a queue that fits it
        data["queue_size"] = min(data["queue_size"], int(nlive))
    return pydantic_validate(SamplerSpec, data, source="command line", prefix="")


def corrected_evidence(logz: float, logzerr: float, space: ModelSpace) -> dict[str, float]:
    """ln Z under the statement-truncated prior: ln Z_sampler − ln V (errors in quadrature)."""
    log_v, log_v_err = space.log_prior_volume()
    return {
        "logz": logz - log_v,
        "logzerr": float(np.hypot(logzerr, log_v_err)),
        "logz_sampler": logz,
        "log_prior_volume": log_v,
    }


def truth_vector(names: list[str], truth: dict) -> np.ndarray:
    out = np.full(len(names), np.nan)
    for i, n in enumerate(names):
        halo, param = n.split(".")
        if halo in truth and param in truth[halo]:
            out[i] = float(truth[halo][param])
    return out


def fit_catalogue(
    table: Table,
    model: ModelConfig,
    *,
    out: str | Path | None = None,
    catalogue_path: str | Path | None = None,
    seed: int | None = None,
    nlive: int | None = None,
    resume: bool = False,
    progress: bool | None = None,
    check_truth: bool = True,
) -> FitResult:
    """Fit ``model`` to ``table``; write the result to ``out`` if given and return it.

    With ``out``, a checkpoint ``out.ckpt`` is kept while the sampler runs, ``resume=True``
    continues from it, and it is removed once the result file is complete.
    """
    space = ModelSpace(model)
    truth = dict(table.meta.get("truth") or {})
    if truth and check_truth:
        space.check_truth(truth)
    loglike = build_likelihood(space, table, source=str(catalogue_path or "<catalogue>"))
    settings = sampler_settings(model, seed=seed, nlive=nlive)
    ckpt = None if out is None else Path(out).with_name(Path(out).name + ".ckpt")
    run = run_nested(
        loglike,
        PriorTransform(space),
        space.ndim,
        settings,
        checkpoint_file=ckpt,
        resume=resume,
        progress=progress,
    )
    log_prior = space.log_prior(run.samples)
    est = estimates(run.samples, run.logwt, run.logl, log_prior)
    polished = polish_maximum(loglike.batch, space.transform, run.samples_u, run.logl)
    est["ml_polished"] = polished.theta
    prov = {
        "bayeswl_version": __version__,
        "dynesty_version": run.dynesty_version,
        "numpy_version": np.__version__,
        "model_yaml": model.text,
        "catalogue_path": str(catalogue_path or ""),
        "catalogue_sha256": file_sha256(catalogue_path) if catalogue_path else "",
        "sampler_seed": settings.seed,
        "catalogue_seed": int(table.meta.get("seed", -1)),
        "realisation": int(table.meta.get("realisation", -1)),
        "truth_json": json.dumps(truth),
        "sampler_json": json.dumps(settings.model_dump()),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    attrs = {
        **corrected_evidence(run.logz, run.logzerr, space),
        "information": run.information,
        "ncall": run.ncall,
        "niter": run.niter,
        "runtime_s": run.runtime_s,
        "method": run.method,
        "model_name": model.name,
        "n_galaxies": int(loglike.e.size),
        "likelihood_form": loglike.form,
        "logl_max_sampled": polished.logl_start,
        "logl_max_polished": polished.logl,
        "polish_nfev": polished.nfev,
    }
    result = FitResult(
        attrs=attrs,
        param_names=list(space.names),
        samples={
            "params": run.samples,
            "u": run.samples_u,
            "logl": run.logl,
            "logwt": run.logwt,
            "logvol": run.logvol,
            "log_prior": log_prior,
        },
        estimates=est,
        truth=truth_vector(space.names, truth),
        provenance=prov,
    )
    if out is not None:
        write_result(out, result)
        if ckpt is not None and ckpt.exists():
            ckpt.unlink()
    return result
