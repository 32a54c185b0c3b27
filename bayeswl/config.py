"""Validated YAML: fields (what to simulate) and models (what to fit) as typed objects.

Every input error is raised here as a :class:`~bayeswl.errors.BayeswlInputError` whose one-line
message names the file, the key and the value. Defaults follow CONVENTIONS.
"""

from __future__ import annotations

import copy
import os
import re
import stat
from pathlib import Path
from typing import Annotated, Any, Literal

import astropy.units as u
import numpy as np
import yaml
from pydantic import (
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from .cosmology import make_cosmology
from .errors import SEED_MAX, BayeswlInputError
from .fileio import check_expanded_size
from .priors import Circle, Fixed, Prior, Statement, parse_prior, prior_text
from .profiles import get_profile
from .regions import Region, parse_region
from .units import to_value

#: the largest simulated catalogue (memory: K × N arrays in the likelihood)
MAX_GALAXIES = 1e6
#: the largest YAML file read (models, fields, runs, cluster files are a few kB)
MAX_YAML_BYTES = 1 << 20


def _not_bool(v):
    """YAML's ``true``/``yes`` are booleans: not taken as 1 where a number is asked for."""
    if isinstance(v, bool | np.bool_):
        raise ValueError(f"expected a number, not the boolean {v}")
    return v


#: an integer that is not a boolean
Int = Annotated[int, BeforeValidator(_not_bool)]
#: a finite float that is not a boolean (no inf, no nan)
Float = Annotated[float, BeforeValidator(_not_bool), AllowInfNan(False)]
#: a seed: 0 <= seed <= SEED_MAX
Seed = Annotated[int, BeforeValidator(_not_bool), Field(ge=0, le=SEED_MAX)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------


def read_yaml(path: str | Path) -> dict:
    """A YAML mapping from ``path``; a missing file, bad syntax or non-mapping is one error line."""
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        raise BayeswlInputError(f"cannot read: {exc.strerror}", source=str(p)) from None
    if not stat.S_ISREG(st.st_mode):
        raise BayeswlInputError("not a regular file", source=str(p))
    if st.st_size > MAX_YAML_BYTES:
        raise BayeswlInputError(
            f"{st.st_size} bytes: a YAML input is at most {MAX_YAML_BYTES}", source=str(p)
        )
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise BayeswlInputError(
            f"not UTF-8 text (byte {exc.start}: {exc.object[exc.start : exc.start + 1]!r})",
            source=str(p),
        ) from None
    except OSError as exc:
        raise BayeswlInputError(f"cannot read: {exc.strerror}", source=str(p)) from None
    return parse_yaml_text(text, source=str(p))


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml's safe loader, refusing a mapping that repeats a key (YAML says keys are unique;
    PyYAML would silently keep the last, e.g. drop the first of two halos of one name), and
    reading flow-style priors: in ``{x: gaussian(0, 30)}`` YAML splits the value at the comma
    into ``x: "gaussian(0"`` and a key ``"30)"`` without a value; such pieces are joined again."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode) and node.flow_style:
            node.value = _join_split_calls(node.value)
        seen = set()
        for key_node, _ in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise yaml.constructor.ConstructorError(
                    None, None, "a key must be a plain value, not a list or a mapping",
                    key_node.start_mark,
                )  # fmt: skip
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _join_split_calls(pairs):
    """(key, value) nodes of a flow mapping with ``f(a, b)`` values re-joined (see above)."""
    out = []
    for k, v in pairs:
        prev = out[-1][1] if out else None
        if (
            isinstance(k, yaml.ScalarNode)
            and isinstance(v, yaml.ScalarNode)
            and v.tag.endswith(":null")
            and isinstance(prev, yaml.ScalarNode)
            and isinstance(prev.value, str)
            and prev.value.count("(") > prev.value.count(")")
        ):
            prev.value = f"{prev.value}, {k.value}"
            prev.tag = "tag:yaml.org,2002:str"
            continue
        out.append((k, v))
    return out


def parse_yaml_text(text: str, *, source: str) -> dict:
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise BayeswlInputError(f"malformed YAML: {where}{problem}", source=source) from None
    except RecursionError:
        raise BayeswlInputError("malformed YAML: nested too deeply", source=source) from None
    check_expanded_size(data, source=source)
    if not isinstance(data, dict):
        raise BayeswlInputError(
            "expected a YAML mapping at the top level", source=source, value=type(data).__name__
        )
    return data


def deep_merge(base: dict, over: dict) -> dict:
    """``base`` updated by ``over`` recursively; a ``None`` value in ``over`` deletes the key,
    and a mapping with ``replace: true`` replaces the mapping it meets instead of merging."""
    out = copy.deepcopy(base)
    for k, v in (over or {}).items():
        if v is None:
            out.pop(k, None)
        elif isinstance(v, dict) and isinstance(out.get(k), dict) and not v.get("replace"):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(
                {a: b for a, b in v.items() if a != "replace"} if isinstance(v, dict) else v
            )
    return out


def pydantic_validate(cls: type[BaseModel], data: Any, *, source: str, prefix: str):
    """``cls`` validated from ``data``; the first error as one :class:`BayeswlInputError` line."""
    try:
        return cls.model_validate(data if data is not None else {})
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in (prefix, *err["loc"]) if p != "")
        msg = err["msg"].replace("Value error, ", "")
        if err["type"] == "extra_forbidden":
            msg = f"unknown key (allowed: {', '.join(_fields_at(cls, err['loc'][:-1]))})"
        raise BayeswlInputError(
            msg,
            source=source,
            key=loc,
            value=err.get("input") if err["type"] != "missing" else None,
        ) from None


def _fields_at(cls: type[BaseModel], loc: tuple) -> list[str]:
    """The field names of the (nested) model at ``loc`` inside ``cls``, for error messages."""
    for part in loc:
        field = cls.model_fields.get(str(part))
        sub = getattr(field, "annotation", None) if field else None
        if not (isinstance(sub, type) and issubclass(sub, BaseModel)):
            break
        cls = sub
    return list(cls.model_fields)


def _require_mapping(data: Any, *, source: str, key: str) -> dict:
    if not isinstance(data, dict):
        raise BayeswlInputError(
            "expected a mapping",
            source=source,
            key=key,
            value=data if data is None else type(data).__name__,
        )
    return data


# --------------------------------------------------------------------------------------------
# fields
# --------------------------------------------------------------------------------------------


class RedshiftSpec(_Strict):
    """Source redshifts: one value (``fixed``) or the p(z) ∝ z² exp[−(z/z*)^1.5] (``smail``)."""

    kind: Literal["fixed", "smail"] = "fixed"
    z: Float = Field(1.0, gt=0)
    z_med: Float = Field(1.0, gt=0)
    #: photometric redshifts: the catalogue's z is z_true + N(0, photo_z_error (1 + z_true))
    #: (z_true kept beside it); 0: z is the true redshift
    photo_z_error: Float = Field(0.0, ge=0, lt=1)


class GalaxySpec(_Strict):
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


class ContaminantSpec(_Strict):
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


class SurveySpec(_Strict):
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


class HaloSpec(_Strict):
    """One simulated halo: a registered profile and a value for each of its parameters."""

    name: str
    profile: str
    values: dict[str, float]
    concentration_rule: str | None = None


class FieldConfig(_Strict):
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


_PARAM_UNITS_ALIAS = {"concentration": "c200"}


#: halo names: they make parameter names ``halo.param``, HDF5 attributes and report labels
_HALO_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,31}")


def _halo_profile(name: str, spec: Any, *, source: str):
    """The key prefix, the mapping and the registered profile of one halo entry."""
    if not isinstance(name, str) or not _HALO_NAME.fullmatch(name):
        raise BayeswlInputError(
            "a halo name must be a letter, then letters, digits or _ (at most 32; it names "
            "parameters halo.param)",
            source=source,
            key="halos",
            value=name,
        )
    key = f"halos.{name}"
    spec = _require_mapping(spec, source=source, key=key)
    if "profile" not in spec:
        raise BayeswlInputError("missing key", source=source, key=f"{key}.profile")
    try:
        profile = get_profile(spec["profile"])
    except BayeswlInputError:
        raise BayeswlInputError(
            "unknown profile", source=source, key=f"{key}.profile", value=spec["profile"]
        ) from None
    return key, spec, profile


def _param_name(profile, k: str, raw: object, *, source: str, key: str) -> str:
    """The profile parameter a YAML key names (``concentration`` = ``c200``), or an error."""
    pname = _PARAM_UNITS_ALIAS.get(k, k)
    if pname not in profile.params:
        raise BayeswlInputError(
            f"unknown parameter for profile {profile.name} (has {', '.join(profile.params)})",
            source=source,
            key=f"{key}.{k}",
            value=raw,
        )
    return pname


def parse_field_halo(name: str, spec: Any, *, source: str) -> HaloSpec:
    key, spec, profile = _halo_profile(name, spec, source=source)
    values: dict[str, float] = {}
    rule = None
    for k, raw in spec.items():
        if k == "profile":
            continue
        pname = _param_name(profile, k, raw, source=source, key=key)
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
    data = _require_mapping(data, source=source, key="")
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
    halos_raw = _require_mapping(data["halos"], source=source, key="halos")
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


# --------------------------------------------------------------------------------------------
# models
# --------------------------------------------------------------------------------------------


class NzSpec(_Strict):
    """A source population n(z) a fit assumes (bayeswl.redshifts): the Smail form of the
    simulator (median z_med) or flat."""

    kind: Literal["smail", "flat"] = "smail"
    z_med: Float = Field(1.0, gt=0, lt=6)


class LikelihoodSpec(_Strict):
    #: "exact": the probability of the observed shapes (calibrated); "option7": Lenstool's
    #: source-plane χ², the paper's (its posteriors are too wide), see bayeswl.likelihood
    form: Literal["exact", "option7"] = "exact"
    sigma_int: Float = Field(0.3, gt=0, lt=1)
    sigma_shape: Float = Field(0.0, ge=0, lt=1)
    #: one z for every source; "per_galaxy": each galaxy's z; "photometric": each galaxy's
    #: photo-z PDF (a z_pdf column, or z with z_err or photo_z_error, times n_z);
    #: "population": no per-galaxy z, every galaxy drawn from n_z (bayeswl.redshifts)
    z_source: Float | Literal["per_galaxy", "photometric", "population"] = 1.0
    n_z: NzSpec | None = None
    #: σ_z / (1 + z) of photometric redshifts, where the catalogue has no z_err column
    photo_z_error: Float = Field(0.0, ge=0, lt=1)
    #: Gauss nodes in β per galaxy of a marginalised redshift (photometric, population)
    z_nodes: Int = Field(3, ge=1, le=16)
    exclude_members: bool = False
    #: galaxies inside any of these regions are left out: ``circle(x, y, r_min)`` (the strong-
    #: lensing core about an X-ray peak or a BCG) or ``polygon(x1, y1, ...)`` (a mask), arcsec
    #: in the catalogue's frame (bayeswl.regions); default none
    exclude_regions: tuple[str, ...] = ()
    #: use a catalogue's per-galaxy ``sigma_e`` (added to sigma_int) or ``sigma_total`` columns
    use_shape_errors: bool = True

    @field_validator("exclude_regions", mode="before")
    @classmethod
    def _regions(cls, v):
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, list | tuple):
            raise ValueError("expected a list of circle(x, y, r_min) or polygon(...) regions")
        return tuple(str(parse_region(r)) for r in v)

    @property
    def sigma(self) -> float:
        return float(np.hypot(self.sigma_int, self.sigma_shape))

    @property
    def regions(self) -> tuple[Region, ...]:
        return tuple(parse_region(r) for r in self.exclude_regions)


def queue_for_live_set(queue_size: int, nlive: int) -> int:
    """The walk queue of a sampler whose live set was set to ``nlive`` and its queue not: the
    given queue, or a third of the live set where that is less (at least 1).

    A queue's walks all start from the live set of its fill, and the threshold rises while the
    queue is used up: a queue as long as the live set discards many of its points and lowers
    ln Z (NFW + NFW at nlive 60, 6 seeds: −341.05 at a queue of 60 against −340.34 at 20); the
    shipped models use a fifth (40 of 200). An explicit ``queue_size`` up to nlive is taken as
    given.
    """
    return max(1, min(int(queue_size), int(nlive) // 3))


def fit_queue_to_live_set(sampler: dict, wanted: dict) -> None:
    """Where the settings a user asked for (``wanted``) set nlive but not queue_size, the merged
    ``sampler`` mapping's queue is fitted to the new live set (:func:`queue_for_live_set`), in
    place. A value that is not a number is left for the spec's validation."""
    if "nlive" not in wanted or "queue_size" in wanted or "queue_size" not in sampler:
        return
    try:
        sampler["queue_size"] = queue_for_live_set(sampler["queue_size"], sampler["nlive"])
    except (TypeError, ValueError):
        pass


class SamplerSpec(_Strict):
    #: dynesty (bayeswl.sampling) or nautilus (bayeswl.sampling_nautilus; reads nlive, n_eff,
    #: f_live, n_networks and seed, the other settings are dynesty's)
    engine: Literal["dynesty", "nautilus"] = "dynesty"
    method: Literal["static", "dynamic"] = "static"
    nlive: Int = Field(200, ge=10, le=100_000)
    bound: Literal["none", "single", "multi", "balls", "cubes"] = "multi"
    sample: Literal["unif", "rwalk", "slice", "rslice"] = "rwalk"
    walks: Int | None = Field(25, ge=1, le=100_000)
    slices: Int | None = Field(None, ge=1, le=100_000)
    queue_size: Int = Field(
        40, ge=1, le=100_000, description="rwalk chains advanced together, batched"
    )
    facc: Float | None = Field(0.3, gt=0, le=1, description="rwalk target acceptance")
    dlogz: Float = Field(
        0.5, gt=0, description="stop when the live points could raise ln Z by less than this"
    )
    nlive_batch: Int | None = Field(
        None, ge=10, le=100_000, description="dynamic: live points per batch"
    )
    maxbatch: Int | None = Field(None, ge=0, le=10_000, description="dynamic: number of batches")
    pfrac: Float = Field(0.8, ge=0, le=1, description="dynamic: posterior share of the weight")
    maxcall: Int | None = Field(None, ge=1, le=10**12)
    n_eff: Int = Field(
        10_000, ge=100, le=10**7, description="nautilus: effective posterior samples wanted"
    )
    f_live: Float = Field(
        0.01, gt=0, lt=1, description="nautilus: evidence share left in the live set"
    )
    n_networks: Int = Field(4, ge=1, le=64, description="nautilus: networks per bound")
    seed: Seed = 0
    checkpoint_every: Float = Field(60.0, gt=0, le=1e6, description="seconds")

    @model_validator(mode="after")
    def _queue_within_live_points(self):
        if "queue_size" not in self.model_fields_set:  # the default follows a small nlive
            object.__setattr__(self, "queue_size", queue_for_live_set(self.queue_size, self.nlive))
        elif self.queue_size > self.nlive:
            raise ValueError(f"queue_size {self.queue_size} exceeds nlive {self.nlive}")
        return self


class ModelHalo(_Strict):
    """One fitted halo: its profile, a prior per free parameter, fixed values, a c(M) rule."""

    name: str
    profile: str
    priors: dict[str, Prior]
    concentration_rule: str | None = None
    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)


class ModelConfig(_Strict):
    name: str
    halos: tuple[ModelHalo, ...]
    statements: tuple[Statement, ...] = ()
    likelihood: LikelihoodSpec = LikelihoodSpec()
    sampler: SamplerSpec = SamplerSpec()
    z_lens: float = 0.6
    cosmology: Any = None
    source: str = "<model>"
    text: str = ""
    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)

    def __init__(self, **data: Any) -> None:
        """A model built in Python (without YAML text) goes through the same checks as a YAML
        file (a one-line :class:`BayeswlInputError` otherwise) and keeps the YAML of what it is
        as its text, for provenance."""
        super().__init__(**data)
        if not self.text:
            checked = model_from_dict(self.to_dict(), source=self.source)
            object.__setattr__(self, "text", checked.text)

    def with_z_lens(self, z_lens: float, *, why: str) -> ModelConfig:
        """The same model for a lens at ``z_lens`` (validated again: sources must lie behind
        it); ``why`` says where the redshift came from (in the source of any error)."""
        data = {**self.to_dict(), "z_lens": float(z_lens)}
        return model_from_dict(data, source=f"{self.source} [z_lens from {why}]")

    def to_dict(self) -> dict:
        """The model as the mapping its YAML file would hold."""
        halos = {}
        for h in self.halos:
            d: dict[str, Any] = {"profile": h.profile}
            for pname, prior in h.priors.items():
                d[pname] = prior_text(prior)
            if h.concentration_rule:
                d[get_profile(h.profile).concentration_param] = h.concentration_rule
            halos[h.name] = d
        out = {
            "name": self.name,
            "z_lens": self.z_lens,
            "halos": halos,
            "statements": [str(st) for st in self.statements],
            "likelihood": self.likelihood.model_dump(),
            "sampler": self.sampler.model_dump(),
        }
        if self.cosmology is not None:
            out["cosmology"] = self.cosmology
        return out

    def free_parameters(self) -> list[str]:
        """Names ``halo.param`` of the sampled parameters, in sampler order."""
        names = []
        for h in self.halos:
            for pname, prior in h.priors.items():
                if isinstance(prior, Circle):
                    names += [f"{h.name}.x", f"{h.name}.y"]
                elif not isinstance(prior, Fixed):
                    names.append(f"{h.name}.{pname}")
        return names


_CALL_WITH_UNIT = re.compile(r"^\s*(\w+\s*\(.*\))\s*(.*?)\s*$")


def parse_prior_with_unit(raw: Any, unit: str, *, key: str, source: str) -> Prior:
    """A prior in ``unit``: ``"gaussian(0, 0.5) arcmin"`` (the unit after the call applies to
    every argument), ``"49 arcsec"`` or ``49`` (fixed), as field files take their values."""
    if isinstance(raw, str) and (m := _CALL_WITH_UNIT.match(raw)) and m.group(2):
        try:
            scale = float(u.Unit(m.group(2)).to(u.Unit(unit) if unit else u.dimensionless_unscaled))
        except (ValueError, u.UnitConversionError):
            raise BayeswlInputError(
                f"wrong unit, expected {unit or 'dimensionless'}", source=source, key=key,
                value=raw,
            ) from None  # fmt: skip
        return parse_prior(m.group(1), key=key, source=source, scale=scale)
    if isinstance(raw, str) and not _CALL_WITH_UNIT.match(raw):
        return Fixed(to_value(raw, unit, key=key, source=source))
    return parse_prior(raw, key=key, source=source)


def parse_model_halo(name: str, spec: Any, *, source: str) -> ModelHalo:
    key, spec, profile = _halo_profile(name, spec, source=source)
    priors: dict[str, Prior] = {}
    rule = None
    for k, raw in spec.items():
        if k == "profile":
            continue
        if k == "position":
            prior = parse_prior_with_unit(raw, "arcsec", key=f"{key}.position", source=source)
            if not isinstance(prior, Circle):
                raise BayeswlInputError(
                    "position takes a joint prior: circle(x0, y0, radius)",
                    source=source,
                    key=f"{key}.position",
                    value=raw,
                )
            priors["position"] = prior
            continue
        pname = _param_name(profile, k, raw, source=source, key=key)
        if pname == profile.concentration_param and (named := profile.concentration_rule(raw)):
            rule = named
            continue
        prior = parse_prior_with_unit(raw, profile.units[pname], key=f"{key}.{k}", source=source)
        lo, hi = prior.bounds
        plo, phi = profile.bounds[pname]
        if isinstance(prior, Fixed):
            profile.check({pname: prior.value}, source=source, prefix=f"{key}.")
        elif lo < plo or hi > phi:
            raise BayeswlInputError(
                f"prior support leaves the physical range [{plo:g}, {phi:g})",
                source=source,
                key=f"{key}.{k}",
                value=raw,
            )
        priors[pname] = prior
    if "position" in priors and ({"x", "y"} & set(priors)):
        raise BayeswlInputError(
            "give either position or x and y", source=source, key=f"{key}.position"
        )
    covered = set(priors) | ({"x", "y"} if "position" in priors else set())
    covered |= {profile.concentration_param} if rule else set()
    missing = [p for p in profile.params if p not in covered]
    if missing:
        raise BayeswlInputError("missing prior", source=source, key=f"{key}.{missing[0]}")
    return ModelHalo(name=name, profile=profile.name, priors=priors, concentration_rule=rule)


def model_from_dict(data: dict, *, source: str = "<model>", text: str = "") -> ModelConfig:
    """Validate a model mapping (see ``models/nfw_main_sub.yaml``)."""
    data = _require_mapping(data, source=source, key="")
    allowed = {
        "name",
        "halos",
        "statements",
        "likelihood",
        "sampler",
        "z_lens",
        "cosmology",
        "description",
    }
    for k in data:
        if k not in allowed:
            raise BayeswlInputError("unknown key", source=source, key=k)
    if "halos" not in data:
        raise BayeswlInputError("missing key", source=source, key="halos")
    halos_raw = _require_mapping(data["halos"], source=source, key="halos")
    if not halos_raw:
        raise BayeswlInputError("a model needs at least one halo", source=source, key="halos")
    halos = tuple(parse_model_halo(n, s, source=source) for n, s in halos_raw.items())
    known = {f"{h.name}.{p}" for h in halos for p in get_profile(h.profile).params}
    raw_statements = data.get("statements") or []
    if not isinstance(raw_statements, list):
        raise BayeswlInputError(
            "expected a list", source=source, key="statements", value=raw_statements
        )
    statements = []
    for i, s in enumerate(raw_statements):
        st = Statement.parse(s, source=source, key=f"statements[{i}]")
        for side in (st.left, st.right):
            if side not in known:
                raise BayeswlInputError(
                    "unknown parameter in statement",
                    source=source,
                    key=f"statements[{i}]",
                    value=side,
                )
        statements.append(st)
    z_lens = to_value(data.get("z_lens", 0.6), "", key="z_lens", source=source)
    if not 0 < z_lens < 10:
        raise BayeswlInputError("must lie in (0, 10)", source=source, key="z_lens", value=z_lens)
    try:
        make_cosmology(data.get("cosmology"))
    except BayeswlInputError as exc:
        raise BayeswlInputError(str(exc), source=source) from None
    likelihood = pydantic_validate(
        LikelihoodSpec, data.get("likelihood"), source=source, prefix="likelihood"
    )
    sampler = pydantic_validate(SamplerSpec, data.get("sampler"), source=source, prefix="sampler")
    if likelihood.z_source == "population" and likelihood.n_z is None:
        raise BayeswlInputError(
            "z_source: population needs the population: likelihood.n_z: {kind: smail, z_med: ...}",
            source=source,
            key="likelihood.n_z",
        )
    if not isinstance(likelihood.z_source, str) and not float(likelihood.z_source) > z_lens:
        raise BayeswlInputError(
            f"sources must lie behind the lens (z_lens = {z_lens:g})",
            source=source,
            key="likelihood.z_source",
            value=likelihood.z_source,
        )
    return ModelConfig(
        name=str(data.get("name", Path(source).stem)),
        halos=halos,
        statements=tuple(statements),
        likelihood=likelihood,
        sampler=sampler,
        z_lens=z_lens,
        cosmology=data.get("cosmology"),
        source=source,
        text=text or yaml.safe_dump(data, sort_keys=False),
    )


def load_model(path: str | Path) -> ModelConfig:
    p = Path(path)
    data = read_yaml(p)
    return model_from_dict(data, source=str(p), text=p.read_text())
