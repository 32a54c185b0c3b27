"""Fields: what to simulate (galaxies, redshifts, contaminants, survey columns, the halos'
true parameters), validated into a frozen :class:`FieldConfig`."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import (
    Field,
    field_validator,
    model_validator,
)

from ..cosmology import make_cosmology
from ..errors import SEED_MAX, BayeswlInputError
from ..profiles import get_profile
from ..units import to_value
from .common import Float, Seed, Strict, halo_entry, param_name
from .yaml_io import pydantic_validate, read_yaml, require_mapping

#: the largest simulated catalogue (memory: K × N arrays in the likelihood)
MAX_GALAXIES = 1e6

# --------------------------------------------------------------------------------------------
# fields
# --------------------------------------------------------------------------------------------


class RedshiftSpec(Strict):
    """Source redshifts: one value (``fixed``) or the p(z) ∝ z² exp[−(z/z*)^1.5] (``smail``)."""

    kind: Literal["fixed", "smail"] = "fixed"
    z: Float = Field(1.0, gt=0)
    z_med: Float = Field(1.0, gt=0)
    #: photometric redshifts: the catalogue's z is z_true + N(0, photo_z_error (1 + z_true))
    #: (z_true kept beside it); 0: z is the true redshift
    photo_z_error: Float = Field(0.0, ge=0, lt=1)


class GalaxySpec(Strict):
    density: Float = Field(80.0, gt=0, le=10_000, description="background galaxies per arcmin²")
    field_size: Float = Field(200.0, gt=0, description="side of the square field [arcsec]")
    poisson: bool = False
    sigma_int: Float = Field(0.3, ge=0, lt=1)
    redshift: RedshiftSpec = RedshiftSpec()
    #: the shape convention of the catalogue: intrinsic shapes drawn with sigma_int per
    #: component in it, bias and noise added in it (chi; or epsilon, as KiDS and DES measure)
    ellipticity: Literal["chi", "epsilon"] = "chi"

    @field_validator("field_size", mode="before")
    @classmethod
    def _size_unit(cls, v):
        return to_value(v, "arcsec", key="galaxies.field_size")

    @property
    def n_expected(self) -> float:
        return self.density * (self.field_size / 60.0) ** 2

    @model_validator(mode="after")
    def _bounded_catalogue(self):
        if self.n_expected > MAX_GALAXIES:
            raise ValueError(
                f"{self.n_expected:.3g} galaxies (density × area) exceed {MAX_GALAXIES:.0e}"
            )
        return self


class ContaminantSpec(Strict):
    shape_bias: Float = Field(0.0, ge=0, lt=1, description="σ of the additive bias amplitude")
    pixel_noise: Float = Field(0.0, ge=0, lt=1, description="σ of per-galaxy noise amplitude")
    #: "spin2": the paper's A e^{2iψ}, A ~ N(0, pixel_noise) (not a 2-D Gaussian);
    #: "gaussian": N(0, pixel_noise) per component, the density the exact likelihood
    #: convolves with (CONVENTIONS), written to the catalogue as its sigma_e column
    noise_form: Literal["spin2", "gaussian"] = "spin2"
    #: a galaxy whose observed shape reaches |e| >= 1: "drop" it (and count it), as a shape
    #: catalogue would, or "keep" it (gaussian noise only: its sigma_e keeps it fittable)
    unmeasurable: Literal["drop", "keep"] = "drop"
    member_fraction: Float = Field(0.0, ge=0, le=10, description="members / background count")

    @model_validator(mode="after")
    def _keep_needs_gaussian_noise(self):
        if self.unmeasurable == "keep" and self.noise_form != "gaussian":
            raise ValueError("unmeasurable: keep needs noise_form: gaussian (a sigma_e per galaxy)")
        return self


class SurveySpec(Strict):
    """A field written as a survey publishes it (:mod:`bayeswl.realdata.survey_format`): RA/Dec
    about ``centre`` [deg], shapes in the field's convention carrying ``E_i = (1 + m) R_ii e_i +
    c_i`` (R_ii per galaxy ~ N(response, response_scatter), c_i ~ N(c_mean_i, c_scatter)) and
    weights 1/((1 + m) R̄)²(σ_n² + σ_int²) (lensfit's form), with the column map that undoes it.
    A run whose field has one fits each catalogue as read back through that column map."""

    m: Float = Field(0.0, gt=-1, lt=1)
    response: Float = Field(1.0, gt=0, le=10)
    response_scatter: Float = Field(0.0, ge=0, le=1)
    c_mean: tuple[Float, Float] = (0.0, 0.0)
    c_scatter: Float = Field(0.0, ge=0, lt=1)
    centre: tuple[Float, Float] = (150.1, 2.2)


class HaloSpec(Strict):
    """One simulated halo: a registered profile and a value for each of its parameters."""

    name: str
    profile: str
    values: dict[str, float]
    concentration_rule: str | None = None


class FieldConfig(Strict):
    name: str
    seed: Seed
    z_lens: Float
    cosmology: Any = None
    halos: tuple[HaloSpec, ...]
    galaxies: GalaxySpec
    contaminants: ContaminantSpec
    survey: SurveySpec | None = None
    source: str = "<field>"
    raw: dict = Field(default_factory=dict, repr=False)

    def truth(self) -> dict[str, dict[str, float]]:
        """Every halo's profile and parameter values (concentrations resolved)."""
        cosmo = make_cosmology(self.cosmology)
        h = float(cosmo.H0.value) / 100.0
        out = {}
        for hs in self.halos:
            vals = dict(hs.values)
            if hs.concentration_rule:
                prof = get_profile(hs.profile)
                c = prof.concentration(hs.concentration_rule, vals[prof.mass_param], h)
                vals[prof.concentration_param] = float(c)
            out[hs.name] = {"profile": hs.profile, **vals}
        return out


def parse_field_halo(name: str, spec: Any, *, source: str) -> HaloSpec:
    key, spec, profile = halo_entry(name, spec, source=source)
    values: dict[str, float] = {}
    rule = None
    for k, raw in spec.items():
        if k == "profile":
            continue
        pname = param_name(profile, k, raw, source=source, key=key)
        if pname == profile.concentration_param and (named := profile.concentration_rule(raw)):
            rule = named
            continue
        values[pname] = to_value(raw, profile.units[pname], key=f"{key}.{k}", source=source)
    needed = [
        p for p in profile.params
        if p not in values and not (p == profile.concentration_param and rule)
    ]  # fmt: skip
    if needed:
        raise BayeswlInputError("missing key", source=source, key=f"{key}.{needed[0]}")
    mp = profile.mass_param
    if values[mp] <= 0:
        raise BayeswlInputError(
            "mass must be positive",
            source=source,
            key=f"{key}.{mp}",
            value=spec.get(mp, values[mp]),
        )
    profile.check(values, source=source, prefix=f"{key}.")
    return HaloSpec(name=name, profile=profile.name, values=values, concentration_rule=rule)


def field_from_dict(data: dict, *, source: str = "<field>") -> FieldConfig:
    """Validate a field mapping (see ``runs/fields/baseline.yaml``)."""
    data = require_mapping(data, source=source, key="")
    allowed = {"name", "seed", "z_lens", "cosmology", "halos", "galaxies", "contaminants",
               "survey"}  # fmt: skip
    for k in data:
        if k not in allowed:
            raise BayeswlInputError("unknown key", source=source, key=k)
    for k in ("seed", "halos"):
        if k not in data:
            raise BayeswlInputError("missing key", source=source, key=k)
    seed = data["seed"]
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed <= SEED_MAX:
        raise BayeswlInputError(
            "seed must be a non-negative integer", source=source, key="seed", value=seed
        )
    z_lens = to_value(data.get("z_lens", 0.6), "", key="z_lens", source=source)
    if not 0 < z_lens < 10:
        raise BayeswlInputError("must lie in (0, 10)", source=source, key="z_lens", value=z_lens)
    try:
        make_cosmology(data.get("cosmology"))
    except BayeswlInputError as exc:
        raise BayeswlInputError(str(exc), source=source) from None
    halos_raw = require_mapping(data["halos"], source=source, key="halos")
    if not halos_raw:
        raise BayeswlInputError("a field needs at least one halo", source=source, key="halos")
    halos = tuple(parse_field_halo(n, s, source=source) for n, s in halos_raw.items())
    galaxies = pydantic_validate(GalaxySpec, data.get("galaxies"), source=source, prefix="galaxies")
    if galaxies.n_expected < 1:
        raise BayeswlInputError(
            "the field has no galaxies (density × area < 1)",
            source=source,
            key="galaxies.density",
            value=galaxies.density,
        )
    contaminants = pydantic_validate(
        ContaminantSpec, data.get("contaminants"), source=source, prefix="contaminants"
    )
    if galaxies.ellipticity == "epsilon" and contaminants.unmeasurable == "keep":
        raise BayeswlInputError(
            "an epsilon field drops unmeasurable galaxies (an ε with |ε| >= 1 is no shape)",
            source=source,
            key="contaminants.unmeasurable",
            value="keep",
        )
    survey = None
    if data.get("survey") is not None:
        survey = pydantic_validate(SurveySpec, data["survey"], source=source, prefix="survey")
    if galaxies.redshift.kind == "fixed" and not galaxies.redshift.z > z_lens:
        raise BayeswlInputError(
            f"every source would lie in front of the lens (z_lens = {z_lens:g})",
            source=source,
            key="galaxies.redshift.z",
            value=galaxies.redshift.z,
        )
    return FieldConfig(
        name=str(data.get("name", Path(source).stem)),
        seed=seed,
        z_lens=z_lens,
        cosmology=data.get("cosmology"),
        halos=halos,
        galaxies=galaxies,
        contaminants=contaminants,
        survey=survey,
        source=source,
        raw=data,
    )


def load_field(path: str | Path) -> FieldConfig:
    return field_from_dict(read_yaml(path), source=str(path))
