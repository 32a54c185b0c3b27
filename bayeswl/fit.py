"""One fit: a catalogue and a model in, a result file out (glue between the layers)."""

from __future__ import annotations

import json
import sys
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from astropy.table import Table

from . import __version__
from .catalogue import file_sha256, plain
from .config import ModelConfig, SamplerSpec, pydantic_validate, queue_for_live_set
from .errors import BayeswlInputError
from .estimators import estimates
from .fileio import sha256_of, write_text_atomic
from .likelihood import PriorTransform, build_likelihood
from .likelihood_inputs import shape_error_column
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
        data["queue_size"] = queue_for_live_set(data["queue_size"], nlive)
    return pydantic_validate(SamplerSpec, data, source="command line", prefix="")


def corrected_evidence(
    logz: float, logzerr: float, space: ModelSpace, volume: tuple[float, float] | None = None
) -> dict[str, float]:
    """ln Z under the statement-truncated prior: ln Z_sampler − ln V (errors in quadrature)."""
    log_v, log_v_err = space.log_prior_volume() if volume is None else volume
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

    With ``out``, a checkpoint ``out.ckpt`` is kept while the sampler runs, with its
    fingerprint ``out.ckpt.json`` (model text, the likelihood's data, sampler settings, seed,
    version). ``resume=True`` continues the checkpoint only if its fingerprint matches, and
    refuses otherwise in one line without reading (unpickling) it; the checkpoint itself is
    signed with this user's key and the fingerprint, and unpickled only if that verifies
    (:mod:`bayeswl.signed_pickle`). Both go once the result file is complete.
    """
    source = str(catalogue_path or "<catalogue>")
    space = ModelSpace(model)
    truth = _checked_truth(table, model, space, check_truth)
    loglike = build_likelihood(space, table, source=source)
    settings = sampler_settings(model, seed=seed, nlive=nlive)
    volume = space.log_prior_volume()  # before sampling: statements that exclude all fail here
    ckpt = _checkpoint_path(out, settings.engine)
    periodic = space.periodic_ranges()
    run = _sample(
        model, space, loglike, settings, ckpt, list(periodic), resume=resume, progress=progress
    )
    log_prior = space.log_prior(run.samples)
    est = estimates(run.samples, run.logwt, run.logl, log_prior, periodic)
    polished = polish_maximum(
        loglike.batch,
        space.transform,
        run.samples_u,
        run.logl,
        run.weights(),
        periodic=list(periodic),
    )
    est["ml_polished"] = polished.theta
    evidence = corrected_evidence(run.logz, run.logzerr, space, volume)
    attrs = _fit_attrs(model, table, loglike, run, evidence, polished)
    attrs["periodic_json"] = json.dumps({space.names[j]: list(r) for j, r in periodic.items()})
    draws = posterior_draws(run.samples, run.weights(), settings.seed)
    diag = fit_diagnostics(loglike, est["ml_polished"], attrs["ln_b_vs_no_lens"], draws)
    attrs["shear_profile_json"] = json.dumps(diag["profile"])
    attrs["warnings_json"] = json.dumps(diag["warnings"])
    result = FitResult(
        sky=_sky_estimates(table, space.names, est),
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
        provenance=_provenance(model, table, catalogue_path, run, settings, truth),
    )
    if out is not None:
        write_result(out, result)
    if ckpt is not None:
        ckpt.unlink(missing_ok=True)
        _fingerprint_path(ckpt).unlink(missing_ok=True)
    return result


def _sample(
    model: ModelConfig,
    space: ModelSpace,
    loglike,
    settings: SamplerSpec,
    ckpt: Path | None,
    periodic: list[int],
    *,
    resume: bool,
    progress: bool | None,
):
    """Run the model's engine, checkpointing to ``ckpt`` (if any) under the fit's fingerprint,
    with the unit-cube columns ``periodic`` wrapped; ``resume`` continues a checkpoint whose
    fingerprint matches and refuses any other."""
    tag = ""
    if ckpt is not None:
        fp = fingerprint(model, loglike, settings)
        resume = _check_resume(ckpt, fp, resume)
        tag = json.dumps(fp, sort_keys=True)
    return _engine(settings.engine)(
        loglike,
        PriorTransform(space),
        space.ndim,
        settings,
        checkpoint_file=ckpt,
        checkpoint_tag=tag,
        resume=resume,
        progress=progress,
        periodic=periodic,
    )


def _checkpoint_path(out: str | Path | None, engine: str) -> Path | None:
    """Where the sampler keeps its checkpoint beside the result file ``out``, or None (no
    ``out``, or no key to sign a dynesty checkpoint with: the fit goes on without one)."""
    if out is None:
        return None
    # nautilus keeps its checkpoint as HDF5 and wants the suffix
    suffix = ".ckpt.h5" if engine == "nautilus" else ".ckpt"
    if engine == "dynesty" and not _checkpoint_key_available():
        return None
    return Path(out).with_name(Path(out).name + suffix)


def _checked_truth(table: Table, model: ModelConfig, space: ModelSpace, check_truth: bool) -> dict:
    """The catalogue's truth ({} for real data), checked against the model's priors (unless
    ``check_truth`` is false); a simulated catalogue must be for the model's z_lens."""
    truth = dict(table.meta.get("truth") or {})
    if truth and check_truth:
        space.check_truth(truth)
    cat_z = table.meta.get("z_lens")
    if cat_z is not None and abs(float(cat_z) - model.z_lens) > 1e-9:  # simulated for another
        raise BayeswlInputError(
            f"the catalogue was made for z_lens = {float(cat_z):g}",
            source=model.source,
            key="z_lens",
            value=model.z_lens,
        )
    return truth


def _engine(name: str):
    """The sampling function of ``sampler.engine``: nautilus is imported only when used (it
    loads scikit-learn)."""
    if name == "nautilus":
        from .sampling.nautilus_engine import run_nautilus

        return run_nautilus
    return run_nested


def _fit_attrs(model: ModelConfig, table: Table, loglike, run, evidence: dict, polished) -> dict:
    """The result's attributes: the evidence (prior-volume corrected) and its Bayes factor
    against no lens, the sampler's numbers, what was fitted, and the ML polish."""
    logz_none = loglike.no_lens_logl()
    return {
        **evidence,
        "logz_no_lens": logz_none,
        "ln_b_vs_no_lens": evidence["logz"] - logz_none,
        **_run_attrs(run),
        "model_name": model.name,
        "n_galaxies": int(loglike.e.size),
        "likelihood_form": loglike.form,
        "shape_errors": shape_error_column(model.likelihood, table) or "model",
        "catalogue_data_sha256": catalogue_data_sha256(table),
        "logl_max_sampled": polished.logl_start,
        "logl_max_polished": polished.logl,
        "polish_nfev": polished.nfev,
        "polish_converged": polished.converged,
    }


def _run_attrs(run) -> dict:
    """The sampler run's own numbers for the result's attributes."""
    return {
        "information": run.information,
        "ncall": run.ncall,
        "niter": run.niter,
        "runtime_s": run.runtime_s,
        "method": run.method,
    }


def _provenance(model: ModelConfig, table: Table, catalogue_path, run, settings, truth) -> dict:
    """What made the result: versions, the model as text and as data, the catalogue (path,
    sha256, seed, realisation, what the reader did), the sampler's settings and seed, truths."""
    return {
        "bayeswl_version": __version__,
        "dynesty_version": run.dynesty_version,
        "sampler_engine": run.engine,
        "numpy_version": np.__version__,
        "model_yaml": model.text,
        "model_json": json.dumps(plain(model.to_dict())),
        "catalogue_path": str(catalogue_path or ""),
        "catalogue_sha256": file_sha256(catalogue_path) if catalogue_path else "",
        "sampler_seed": settings.seed,
        "catalogue_seed": int(table.meta.get("seed", -1)),
        "realisation": int(table.meta.get("realisation", -1)),
        "truth_json": json.dumps(truth),
        "data_json": json.dumps(plain(data_provenance(table))),
        "sampler_json": json.dumps(settings.model_dump()),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def _sky_estimates(table: Table, names, est: dict) -> dict | None:
    """For a sky catalogue (its meta holds the tangent point): the centre, the survey
    calibration and every halo's estimated RA/Dec; None for a tangent-plane catalogue."""
    if "centre_ra" not in table.meta or "centre_dec" not in table.meta:
        return None
    from astropy.coordinates import SkyCoord

    from .skyproj import estimated_sky_positions

    centre = SkyCoord(float(table.meta["centre_ra"]), float(table.meta["centre_dec"]), unit="deg")
    return {
        "centre_ra": float(table.meta["centre_ra"]),
        "centre_dec": float(table.meta["centre_dec"]),
        "calibration_json": json.dumps(table.meta.get("calibration") or {}),
        **estimated_sky_positions(list(names), est, centre),
    }


def data_provenance(table: Table) -> dict:
    """What the catalogue reader did to the data before the fit: rows dropped by cause, rows
    without a usable z, survey calibration, the column map (shape convention, e2 sign, weight
    column), where z_lens came from, galaxies a simulation dropped as unmeasurable."""
    keys = ("dropped", "bad_z", "calibration", "column_map", "z_lens_source", "n_unmeasurable")
    return {k: table.meta[k] for k in keys if k in table.meta}


def posterior_draws(samples: np.ndarray, weights: np.ndarray, seed: int, n: int = 40):
    """``n`` points drawn from the weighted posterior samples, with their own seeded generator
    (the same fit gives the same draws)."""
    rng = np.random.default_rng([int(seed), 7])
    return samples[rng.choice(len(samples), size=n, p=weights / weights.sum())]


def fit_diagnostics(
    loglike, theta_ml: np.ndarray, ln_b: float, draws: np.ndarray | None = None
) -> dict:
    """The shear profile about the model's first halo at the ML point and the sanity warnings
    (:mod:`bayeswl.shear_profile`), stored with the result (``shear_profile_json``,
    ``warnings_json``) and printed by ``bayeswl fit`` and ``summary``."""
    from .shear_profile import (
        fitted_profile,
        main_centre,
        sanity_warnings,
        shape_scatter,
    )

    profile = fitted_profile(loglike, theta_ml, main_centre(loglike, theta_ml), draws)
    scatter = shape_scatter(loglike, theta_ml)
    return {"profile": profile, "scatter": scatter,
            "warnings": sanity_warnings(profile, ln_b, scatter)}  # fmt: skip


def _checkpoint_key_available() -> bool:
    """Whether this user's checkpoint key can be read or made; if not (a read-only home, a
    bad BAYESWL_KEY_FILE), say so in one line: the fit runs without a checkpoint."""
    from .signed_pickle import user_key

    try:
        user_key()
    except BayeswlInputError as exc:
        print(f"bayeswl: warning: {exc}; this fit keeps no checkpoint (no --resume)",
              file=sys.stderr)  # fmt: skip
        return False
    return True


def fingerprint(model: ModelConfig, loglike, settings: SamplerSpec) -> dict[str, str]:
    """What a checkpoint belongs to: hashes of the model text and of the likelihood's data
    (positions, shapes, β, σ after every selection), the sampler settings, the version."""

    def flat(a) -> np.ndarray:  # per galaxy, or (N, K) β nodes and weights as they are
        a = np.asarray(a, dtype=float)
        return np.ascontiguousarray(a if a.ndim > 1 else np.broadcast_to(a, loglike.x.shape))

    arrays = [flat(a) for a in (loglike.x, loglike.y, loglike.e.real, loglike.e.imag,
                                loglike.beta, loglike.sigma, loglike.sigma_noise)]  # fmt: skip
    if loglike.beta_weights is not None:
        arrays.append(flat(loglike.beta_weights))
    tags = [str(loglike.form)] + ([loglike.ellipticity] if loglike.ellipticity != "chi" else [])
    sampler = settings.model_dump(exclude={"checkpoint_every"})
    return {
        "model_sha256": sha256_of(model.text),
        "data_sha256": sha256_of(*(a.tobytes() for a in arrays), *tags),
        "sampler": json.dumps(sampler, sort_keys=True),
        "bayeswl_version": __version__,
    }


def catalogue_data_sha256(table: Table) -> str:
    """A hash of the galaxies themselves (x, y, e1, e2 as float64): equal for two fits of the
    same catalogue whatever its file or format, so Bayes factors can check it."""
    cols = [np.ascontiguousarray(np.asarray(table[c], dtype=float)) for c in ("x", "y", "e1", "e2")]
    return sha256_of(*(c.tobytes() for c in cols))


def _fingerprint_path(ckpt: Path) -> Path:
    return ckpt.with_name(ckpt.name + ".json")


def _check_resume(ckpt: Path, fp: dict[str, str], resume: bool) -> bool:
    """Whether to resume from ``ckpt``; writes the fingerprint of a fresh run."""
    fp_path = _fingerprint_path(ckpt)
    if resume and ckpt.exists():
        try:
            stored = json.loads(fp_path.read_text())
        except (OSError, ValueError):
            raise BayeswlInputError(
                "checkpoint without a readable fingerprint; not resuming (and not unpickling) "
                "it: rerun without --resume",
                source=str(ckpt),
            ) from None
        changed = [k for k in fp if stored.get(k) != fp[k]]
        if changed:
            what = {
                "model_sha256": "model",
                "data_sha256": "catalogue or likelihood",
                "sampler": "sampler settings or seed",
                "bayeswl_version": "bayeswl version",
            }
            raise BayeswlInputError(
                "the checkpoint belongs to another fit (different "
                + ", ".join(what[k] for k in changed) + "); rerun without --resume",
                source=str(ckpt),
            )  # fmt: skip
        return True
    if resume:
        print(f"bayeswl: no checkpoint {ckpt}; starting afresh", file=sys.stderr)
    ckpt.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(fp_path, json.dumps(fp))
    return False
