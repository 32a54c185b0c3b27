"""The result file of one fit: HDF5, schema declared once as data, written atomically.

The file is readable with h5py alone (``docs/results.md`` is generated from :data:`SCHEMA` by
:func:`schema_markdown`). It is written to a temporary sibling and renamed into place; the root
attribute ``complete`` is set last, and :func:`load_result` refuses a file without it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .errors import BayeswlInputError
from .estimators import normalised_weights
from .fileio import atomic_path, sha256_of

FORMAT = "bayeswl-result"
FORMAT_VERSION = 2  # 2: content_sha256

#: (HDF5 path, kind, description). kind: attr (root attribute), dataset, or group.
SCHEMA: tuple[tuple[str, str, str], ...] = (
    ("format", "attr", f"'{FORMAT}'"),
    ("format_version", "attr", "integer schema version"),
    ("complete", "attr", "True once every dataset is written (set last; a boolean)"),
    (
        "content_sha256",
        "attr",
        "sha256 of every other attribute and dataset (content_digest); checked on every read",
    ),
    ("logz", "attr", "ln evidence under the (statement-renormalised) prior"),
    ("logzerr", "attr", "1σ error of logz (sampler error and prior-volume error in quadrature)"),
    ("logz_sampler", "attr", "ln evidence as returned by dynesty, before the statement correction"),
    ("log_prior_volume", "attr", "ln of the prior mass where the statements hold (0 if none)"),
    ("logz_no_lens", "attr", "ln Z of the no-lens model (κ = γ = 0; no parameters: its ln L)"),
    ("ln_b_vs_no_lens", "attr", "logz − logz_no_lens: the detection significance of the model"),
    (
        "shear_profile_json",
        "attr",
        "JSON: binned g_t, g_× about the first halo at ml_polished, "
        "errors, the model's g_t, χ² to zero, and `quadrupole` (the residual g_t's amplitude, "
        "major-axis angle [deg], χ², p; bayeswl.shear_profile)",
    ),
    (
        "warnings_json",
        "attr",
        "JSON list: sanity warnings (no detection, radial or cross shear, a shape scatter that "
        "names a χ/ε mix-up, an elliptical main halo left in the residuals; docs/conventions.md)",
    ),
    ("information", "attr", "Kullback-Leibler information H [nats]"),
    ("ncall", "attr", "likelihood calls"),
    ("niter", "attr", "nested-sampling iterations"),
    ("runtime_s", "attr", "CPU seconds spent in the sampler"),
    ("method", "attr", "static or dynamic"),
    ("model_name", "attr", "name of the fitted model"),
    ("likelihood_form", "attr", "exact (probability of the observed shapes) or option7"),
    (
        "shape_errors",
        "attr",
        "per-galaxy shape errors used: sigma_total (weights: σ_n = √(σ_total² − σ_int²), "
        "option 7: replaces σ_int), "
        "sigma_e (measurement noise), or model (σ_int and sigma_shape only)",
    ),
    ("catalogue_data_sha256", "attr", "sha256 of the catalogue's x, y, e1, e2 (float64)"),
    ("logl_max_sampled", "attr", "highest ln L among the samples (the ml estimate)"),
    ("logl_max_polished", "attr", "ln L at ml_polished (>= logl_max_sampled)"),
    ("polish_nfev", "attr", "likelihood calls of the Nelder-Mead polish"),
    ("polish_converged", "attr", "every polish start met its tolerances within 1000 D calls"),
    (
        "periodic_json",
        "attr",
        "JSON {parameter: [lo, period]} of the periodic parameters (an angle of an SIE or "
        "PE-NFW with a prior spanning whole half turns: [0, 180] degrees); {} if none",
    ),
    ("param_names", "dataset", "(D,) names halo.param of the free parameters"),
    ("samples/params", "dataset", "(n, D) dead + final live points, physical units"),
    ("samples/u", "dataset", "(n, D) the same in the unit cube"),
    ("samples/logl", "dataset", "(n,) ln L"),
    ("samples/logwt", "dataset", "(n,) ln importance weight (unnormalised)"),
    ("samples/logvol", "dataset", "(n,) ln prior volume X"),
    ("samples/log_prior", "dataset", "(n,) ln π of the untruncated prior"),
    ("estimates/ml", "dataset", "(D,) maximum-likelihood sample"),
    ("estimates/ml_polished", "dataset", "(D,) ML sample polished by Nelder-Mead in the prior"),
    ("estimates/map", "dataset", "(D,) maximum-posterior sample"),
    ("estimates/mean", "dataset", "(D,) posterior mean (circular for a periodic angle)"),
    ("estimates/median", "dataset", "(D,) posterior median"),
    ("estimates/std", "dataset", "(D,) posterior standard deviation"),
    ("estimates/ci68", "dataset", "(D, 2) central 68% credible interval"),
    ("estimates/ci95", "dataset", "(D, 2) central 95% credible interval"),
    ("truth", "dataset", "(D,) true values where the catalogue is simulated, else NaN"),
    (
        "sky",
        "group",
        "only for sky catalogues: attributes centre_ra, centre_dec [deg] (the "
        "tangent point) and calibration_json (survey calibration applied); datasets halos (H,), "
        "estimators (E,), ra and dec (H, E) [deg] of every free halo position",
    ),
    (
        "provenance",
        "group",
        "attributes: bayeswl_version, dynesty_version, sampler_engine, numpy_version, "
        "model_yaml, model_json (the validated model with every default, as data), "
        "catalogue_path, catalogue_sha256, sampler_seed, catalogue_seed, realisation, "
        "truth_json (every halo of the simulated field), data_json (rows dropped by cause, "
        "calibration, column map, z_lens source), sampler_json, created",
    ),
)


def position_halos(param_names: list[str]) -> list[str]:
    """Halos whose position is a free parameter (both ``halo.x`` and ``halo.y``), in order."""
    return [n[:-2] for n in param_names if n.endswith(".x") and f"{n[:-2]}.y" in param_names]


@dataclass
class FitResult:
    """A result file in memory."""

    attrs: dict[str, Any]
    param_names: list[str]
    samples: dict[str, np.ndarray]
    estimates: dict[str, np.ndarray]
    truth: np.ndarray
    provenance: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None
    sky: dict[str, Any] | None = None

    @property
    def logz(self) -> float:
        return float(self.attrs["logz"])

    @property
    def logzerr(self) -> float:
        return float(self.attrs["logzerr"])

    def estimate(self, name: str, kind: str = "ml") -> float:
        return float(self.estimates[kind][self.param_names.index(name)])

    def truth_fields(self) -> dict:
        return json.loads(self.provenance.get("truth_json", "{}") or "{}")

    def model_fields(self) -> dict:
        """The fitted model as data (its YAML mapping with every default filled in:
        ``ModelConfig.to_dict``); for files written before ``model_json`` was stored, the
        mapping of their ``model_yaml`` text."""
        if self.provenance.get("model_json"):
            return json.loads(self.provenance["model_json"])
        import yaml

        return yaml.safe_load(self.provenance.get("model_yaml", "") or "{}") or {}

    def weights(self) -> np.ndarray:
        return normalised_weights(self.samples["logwt"])

    def periodic_ranges(self) -> dict[str, tuple[float, float]]:
        """Parameter → (the prior's lower end, the period) of the fit's periodic parameters
        (``ModelSpace.periodic_ranges`` by name; an SIE's ``angle``: (0, 180) degrees); empty for
        files written before it was stored (``periodic_json``)."""
        stored = json.loads(self.attrs.get("periodic_json", "{}") or "{}")
        return {name: (float(lo), float(period)) for name, (lo, period) in stored.items()}

    def effective_sample_size(self) -> float:
        """Kish's ESS of the importance weights, (Σw)²/Σw²."""
        w = self.weights()
        return float(1.0 / np.sum(w * w))

    def to_arviz(self, *, seed: int = 0, n_draws: int | None = None, catalogue=None):
        """An arviz ``DataTree`` with arviz's usual (chain, draw) dimensions: one chain of
        ``n_draws`` equal-weight draws (default: the weights' effective sample size, so draws
        are not mostly repeats), ln L in ``sample_stats``; the truth, units and the model in
        the tree's attributes (JSON strings). With ``catalogue`` (the fitted table), its
        galaxies' x, y [arcsec] and observed e1, e2 go in ``observed_data`` (dim ``galaxy``).

        A periodic parameter (:meth:`periodic_ranges`) has its draws moved by whole periods to
        within half a period of their circular mean, so that arviz's linear summaries of them
        are the circular ones bayeswl's estimates give (a draw may then lie up to half a period
        outside the prior's range: an angle of 178° ± 5° reads 172°…184°, not 2° and 176°)."""
        from arviz_base import from_dict

        from .estimators import circular_unwrap, equal_weight_indices

        n = int(round(self.effective_sample_size())) if n_draws is None else int(n_draws)
        idx = equal_weight_indices(self.samples["logwt"], seed, max(n, 1))
        draws = self.samples["params"][idx]
        periodic = self.periodic_ranges()
        if periodic:
            draws = draws.copy()
            flat = np.full(len(idx), 1.0 / len(idx))
            for name, (lo, period) in periodic.items():
                j = self.param_names.index(name)
                draws[:, j] = circular_unwrap(draws[:, j], flat, lo, period)[1]
        post = {nm: draws[None, :, j] for j, nm in enumerate(self.param_names)}
        groups = {"posterior": post, "sample_stats": {"lnL": self.samples["logl"][idx][None, :]}}
        dims = None
        if catalogue is not None:
            groups["observed_data"] = {c: np.asarray(catalogue[c], dtype=float)
                                       for c in ("x", "y", "e1", "e2")}  # fmt: skip
            dims = {c: ["galaxy"] for c in ("x", "y", "e1", "e2")}
        dt = from_dict(groups, dims=dims)
        from .profiles import parameter_units

        units = {nm: parameter_units().get(nm.split(".")[-1], "") for nm in self.param_names}
        truth = {nm: float(t) for nm, t in zip(self.param_names, self.truth, strict=True)
                 if np.isfinite(t)}  # fmt: skip
        dt.attrs.update(
            {
                "truth_json": json.dumps(truth),
                "units_json": json.dumps(units),
                "model_name": str(self.attrs.get("model_name", "")),
                "logz": float(self.logz),
                "logzerr": float(self.logzerr),
                "periodic_json": json.dumps(periodic),
            }
        )
        if self.sky is not None:
            centre = [float(self.sky["centre_ra"]), float(self.sky["centre_dec"])]
            dt.attrs["sky_centre_deg"] = centre
        return dt


def write_result(path: str | Path, result: FitResult) -> Path:
    """Write ``result`` to ``path`` atomically (temporary sibling, then rename)."""
    path = Path(path)
    size = 65536 + sum(np.asarray(v).nbytes for v in result.samples.values())
    with atomic_path(path, size=size) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["complete"] = False
        f.attrs["content_sha256"] = content_digest(result)
        for k, v in result.attrs.items():
            f.attrs[k] = v
        f.create_dataset("param_names", data=np.array(result.param_names, dtype="S"))
        for k, v in result.samples.items():
            f.create_dataset(f"samples/{k}", data=v, compression="gzip", shuffle=True)
        for k, v in result.estimates.items():
            f.create_dataset(f"estimates/{k}", data=v)
        f.create_dataset("truth", data=result.truth)
        g = f.create_group("provenance")
        for k, v in result.provenance.items():
            g.attrs[k] = v
        if result.sky is not None:
            g = f.create_group("sky")
            for k, v in result.sky.items():
                if k in ("halos", "estimators"):
                    g.create_dataset(k, data=np.array(v, dtype="S"))
                elif k in ("ra", "dec"):
                    g.create_dataset(k, data=np.asarray(v, dtype=float))
                else:
                    g.attrs[k] = v
        f.attrs["complete"] = True
    result.path = path
    return path


def load_result(path: str | Path) -> FitResult:
    """Read a result file; an incomplete, foreign or missing file is a one-line error."""
    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except (OSError, FileNotFoundError):
        raise BayeswlInputError("not a readable HDF5 result file", source=str(path)) from None
    with f:
        if f.attrs.get("format") != FORMAT:
            raise BayeswlInputError("not a bayeswl result file", source=str(path))
        f_version = f.attrs.get("format_version", 1)
        complete = f.attrs.get("complete", False)
        if not isinstance(complete, bool | np.bool_) or not complete:
            raise BayeswlInputError("incomplete result file", source=str(path), key="complete",
                                    value=_py(complete))  # fmt: skip
        try:
            attrs = {k: _py(v) for k, v in f.attrs.items()}
            names = [n.decode() for n in f["param_names"][()]]
            samples = {k: f[f"samples/{k}"][()] for k in f["samples"]}
            est = {k: f[f"estimates/{k}"][()] for k in f["estimates"]}
            truth = f["truth"][()]
            prov = {k: _py(v) for k, v in f["provenance"].attrs.items()}
            sky = None
            if "sky" in f:
                g = f["sky"]
                sky = {k: _py(v) for k, v in g.attrs.items()}
                sky.update({k: [b.decode() for b in g[k][()]] for k in ("halos", "estimators")})
                sky.update({k: g[k][()] for k in ("ra", "dec")})
        except (KeyError, OSError, AttributeError, TypeError) as exc:
            raise BayeswlInputError(
                f"damaged result file ({type(exc).__name__}: {exc})", source=str(path)
            ) from None
    for k in ("format", "format_version", "complete"):
        attrs.pop(k, None)
    stored = attrs.pop("content_sha256", None)
    result = FitResult(attrs, names, samples, est, truth, prov, path, sky)
    missing = [k for k in _REQUIRED_ESTIMATES if k not in est]
    if missing:
        raise BayeswlInputError("damaged result file: estimates missing", source=str(path),
                                key="estimates", value=missing)  # fmt: skip
    if stored is None and _py(f_version) >= 2:  # version 1 files predate checksums
        raise BayeswlInputError("result file without its checksum", source=str(path),
                                key="content_sha256")  # fmt: skip
    if stored is not None and stored != content_digest(result):
        raise BayeswlInputError(
            "content does not match its checksum (edited by hand or damaged); refit it",
            source=str(path),
            key="content_sha256",
        )
    return result


#: estimates every reader relies on
_REQUIRED_ESTIMATES = ("ml", "map", "mean", "median", "std", "ci68", "ci95")


def content_digest(result: FitResult) -> str:
    """sha256 over every attribute, dataset and provenance entry of ``result`` in a canonical
    order (names, dtypes, shapes and bytes of arrays; JSON of scalars), so the same content
    gives the same digest before writing and after reading. It detects damage and hand edits;
    it is not a signature (anyone can recompute it)."""
    parts: list[bytes | str] = []

    def add(name: str, v) -> None:
        if isinstance(v, np.ndarray) and v.dtype.kind not in "OSU":
            a = np.ascontiguousarray(v)
            parts.extend([name, a.dtype.str, json.dumps(list(a.shape)), a.tobytes()])
        elif isinstance(v, np.ndarray):
            parts.extend([name, json.dumps(_canon(v))])
        else:
            parts.extend([name, json.dumps(_canon(v), sort_keys=True, default=str)])

    skip = {"format", "format_version", "complete", "content_sha256"}
    for k in sorted(result.attrs):
        if k not in skip:
            add(f"attrs/{k}", result.attrs[k])
    add("param_names", list(result.param_names))
    for group, d in (("samples", result.samples), ("estimates", result.estimates),
                     ("provenance", result.provenance), ("sky", result.sky or {})):  # fmt: skip
        for k in sorted(d):
            v = d[k]
            add(f"{group}/{k}", np.asarray(v) if group in ("samples", "estimates") else v)
    add("truth", np.asarray(result.truth))
    return sha256_of(*parts)


def _py(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.generic):
        return v.item()
    return v


def _canon(v):
    """A JSON-able form of an attribute value, equal before writing and after reading."""
    v = _py(v)
    if isinstance(v, np.ndarray):
        return [_canon(x) for x in v.tolist()]
    if isinstance(v, list | tuple):
        return [_canon(x) for x in v]
    return v


def schema_markdown() -> str:
    """The schema as a Markdown table (for ``docs/results.md``)."""
    lines = ["| path | kind | meaning |", "| --- | --- | --- |"]
    lines += [f"| `{p}` | {k} | {d} |" for p, k, d in SCHEMA]
    return "\n".join(lines)
