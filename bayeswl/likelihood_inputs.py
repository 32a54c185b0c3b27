"""What a catalogue and a model's likelihood settings give the likelihood, per galaxy used:
β (or β nodes and weights, :mod:`bayeswl.redshifts`), the shape convention, σ_int and the
measurement noise σ_n, with a one-line error naming the column or key for bad input.
"""

from __future__ import annotations

import warnings

import numpy as np

from .errors import BayeswlInputError


def source_lensing(spec, table, use: np.ndarray, geometry, *, source: str):
    """(β, node weights) of the galaxies a fit uses, for ``likelihood.z_source``: one z (a
    float β, None); ``per_galaxy`` β(z_i), None; ``photometric`` ``z_nodes`` Gauss nodes in β
    (N, K) of each galaxy's PDF and their weights; ``population`` those of n(z) for every
    galaxy (:mod:`bayeswl.redshifts`)."""
    from . import redshifts
    from .config import NzSpec

    mode = spec.z_source
    if not isinstance(mode, str):
        return float(geometry.beta(float(mode))), None
    n = int(use.sum())
    if mode == "population":
        zg = redshifts.grid()
        nz = redshifts.population_density(zg, spec.n_z.kind, spec.n_z.z_med)[None, :]
        nodes, w = redshifts.beta_nodes(geometry, zg, nz, spec.z_nodes)
        shape = (n, spec.z_nodes)
        return np.broadcast_to(nodes, shape).copy(), np.broadcast_to(w, shape).copy()
    if mode == "photometric" and "z_pdf" in table.colnames:
        zg = np.asarray(table.meta.get("z_pdf_grid", []), dtype=float)
        pdf = np.asarray(table["z_pdf"], dtype=float)[use]
        if pdf.ndim != 2 or zg.shape != pdf.shape[1:] or not np.all(np.diff(zg) > 0):
            raise BayeswlInputError(
                "a z_pdf column needs meta z_pdf_grid: increasing redshifts, one per PDF entry",
                source=source, key="meta.z_pdf_grid", value=f"{zg.size} values for {pdf.shape}",
            )  # fmt: skip
        if not (np.all(np.isfinite(pdf)) and np.all(pdf >= 0)
                and np.all(np.trapezoid(pdf, zg, axis=1) > 0)):  # fmt: skip
            raise BayeswlInputError("photo-z PDFs must be finite, >= 0 and not all 0",
                                    source=source, key="z_pdf")  # fmt: skip
        nodes, w = redshifts.beta_nodes(geometry, zg, pdf, spec.z_nodes)
        return _behind(nodes, geometry, source), w
    if "z" not in table.colnames:
        raise BayeswlInputError(
            "per-galaxy redshifts asked for but the catalogue has no z",
            source=source,
            key="likelihood.z_source",
            value=mode,
        )
    z = np.asarray(table["z"], dtype=float)[use]
    if mode == "per_galaxy":
        return _behind(geometry.beta(z), geometry, source), None
    sigma = None
    if "z_err" in table.colnames:
        sigma = np.asarray(table["z_err"], dtype=float)[use]
        bad = ~(np.isfinite(sigma) & (sigma > 0))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise BayeswlInputError(f"{int(bad.sum())} photo-z errors not finite and > 0 "
                                    f"(first: row {i})", source=source, key="z_err",
                                    value=float(sigma[i]))  # fmt: skip
    elif not spec.photo_z_error > 0:
        raise BayeswlInputError(
            "photometric redshifts need their errors: a z_err column, or photo_z_error",
            source=source,
            key="likelihood.photo_z_error",
            value=spec.photo_z_error,
        )
    zg = redshifts.grid()
    nz = spec.n_z or NzSpec(kind="flat")
    prior = redshifts.population_density(zg, nz.kind, nz.z_med)
    pdf = redshifts.galaxy_pdfs(zg, z, sigma, spec.photo_z_error, prior)
    nodes, w = redshifts.beta_nodes(geometry, zg, pdf, spec.z_nodes)
    return _behind(nodes, geometry, source), w


def _behind(beta: np.ndarray, geometry, source: str) -> np.ndarray:
    if not np.any(beta > 0):
        raise BayeswlInputError(
            f"no galaxy lies behind the lens (z_lens = {geometry.z_lens:g})", source=source, key="z"
        )
    return beta


def catalogue_ellipticity(table, *, source: str) -> str:
    """The shape convention of a catalogue (``meta["ellipticity"]``: ``"chi"``, the default, or
    ``"epsilon"``): its e1, e2 are χ either way; its σ columns and a fit's σ_int are in this
    convention."""
    conv = table.meta.get("ellipticity", "chi")
    if conv not in ("chi", "epsilon"):
        raise BayeswlInputError("unknown shape convention; known: chi, epsilon", source=source,
                                key="meta.ellipticity", value=str(conv))  # fmt: skip
    return str(conv)


def shape_errors(spec, table, use: np.ndarray, *, source: str):
    """(σ, σ_n) of :class:`ShearLikelihood` for a model's likelihood settings and a catalogue.

    option 7: σ = √(σ_int² + σ_n²) in the source plane (Lenstool), σ_n unused; a
    ``sigma_total`` column (from survey weights) is that σ. exact: σ = σ_int, and σ_n the
    image-plane noise: the model's ``sigma_shape`` or, where the catalogue has one (and
    ``use_shape_errors``), its per-galaxy ``sigma_e``, or from ``sigma_total`` the noise part
    √(σ_total² − σ_int²) (:func:`noise_from_total`: weights w = 1/(σ_n² + σ_int²), as lensfit,
    HSC and DES define them). Columns per component, in the catalogue's shape convention.
    """
    noise_sigma: np.ndarray | float = spec.sigma_shape
    sigma: np.ndarray | float = spec.sigma if spec.form == "option7" else spec.sigma_int
    col = shape_error_column(spec, table)
    if col is not None:
        s = np.asarray(table[col], dtype=float)[use]
        bad = ~(np.isfinite(s) & ((s > 0) if col == "sigma_total" else (s >= 0)))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise BayeswlInputError(
                f"{int(bad.sum())} per-galaxy shape errors not finite and "
                f"{'> 0' if col == 'sigma_total' else '>= 0'} (first: row {i})",
                source=source,
                key=col,
                value=float(s[i]),
            )
        if col == "sigma_total" and spec.form == "option7":
            sigma, noise_sigma = s, 0.0
        elif col == "sigma_total":
            noise_sigma = noise_from_total(s, spec.sigma_int, source=source)
        elif spec.form == "option7":
            sigma = np.hypot(spec.sigma_int, s)
        else:
            noise_sigma = s
    return sigma, noise_sigma


#: σ_total below σ_int by less than this fraction is σ_int (rounding in 1/√w), silently
TOTAL_TOLERANCE = 1e-9


def noise_from_total(total: np.ndarray, sigma_int: float, *, source: str) -> np.ndarray:
    """σ_n = √(σ_total² − σ_int²) per galaxy: the measurement-noise part of a total per-
    component σ (a survey weight 1/σ_total²). A σ_total below σ_int (the weights were made with
    a smaller σ_int than the fit's) is taken as no noise, with one warning line."""
    low = total < sigma_int * (1.0 - TOTAL_TOLERANCE)
    if low.any():
        warnings.warn(
            f"{source}: {int(low.sum())} of {total.size} galaxies have 1/sqrt(weight) below "
            f"likelihood.sigma_int = {sigma_int:g} (smallest {float(total.min()):.4g}): taken as "
            "no measurement noise; is sigma_int the one the survey's weights were made with?",
            stacklevel=3,
        )
    return np.sqrt(np.maximum(total * total - sigma_int * sigma_int, 0.0))


def shape_error_column(spec, table) -> str | None:
    """The catalogue column that gives per-galaxy shape errors to a fit (``sigma_total``, which
    replaces σ_int, before ``sigma_e``), or None where the model's σ_int and sigma_shape are
    all there is (no such column, or ``use_shape_errors: false``)."""
    if not spec.use_shape_errors:
        return None
    return next((c for c in ("sigma_total", "sigma_e") if c in table.colnames), None)
