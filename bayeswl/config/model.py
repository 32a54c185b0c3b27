"""Models: what to fit (halos with their priors, the likelihood's settings, the sampler's),
validated into a frozen :class:`ModelConfig`."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Literal

import astropy.units as u
import numpy as np
import yaml
from pydantic import (
    ConfigDict,
    Field,
    field_validator,
    model_validator,
)

from ..cosmology import make_cosmology
from ..errors import BayeswlInputError
from ..priors import Circle, Fixed, Gaussian, Prior, Statement, parse_prior, prior_text
from ..profiles import get_profile
from ..regions import Region, parse_region
from ..units import to_value
from .common import Float, Int, Seed, Strict, halo_entry, param_name
from .yaml_io import pydantic_validate, read_yaml, require_mapping

# --------------------------------------------------------------------------------------------
# models
# --------------------------------------------------------------------------------------------


class NzSpec(Strict):
    """A source population n(z) a fit assumes (bayeswl.redshifts): the Smail form of the
    simulator (median z_med) or flat."""

    kind: Literal["smail", "flat"] = "smail"
    z_med: Float = Field(1.0, gt=0, lt=6)


class LikelihoodSpec(Strict):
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


class SamplerSpec(Strict):
    #: dynesty (bayeswl.sampling) or nautilus (bayeswl.sampling.nautilus_engine; reads nlive, n_eff,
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


class ModelHalo(Strict):
    """One fitted halo: its profile, a prior per free parameter, fixed values, a c(M) rule."""

    name: str
    profile: str
    priors: dict[str, Prior]
    concentration_rule: str | None = None
    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)


class ModelConfig(Strict):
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

    def _copy(self, **update: Any) -> ModelConfig:
        """A copy with fields replaced (already validated by the caller) and the YAML text of
        what it now is, for provenance."""
        new = self.model_copy(update=update)
        object.__setattr__(new, "text", yaml.safe_dump(new.to_dict(), sort_keys=False))
        return new

    def with_likelihood(self, *, why: str, **changes: Any) -> ModelConfig:
        """The same model with likelihood settings changed (``form="option7"``), checked as a
        model file's ``likelihood`` block is; ``why`` (e.g. ``"--form"``) names where the change
        came from, in the source of any error and of the copy."""
        source = f"{self.source} ({why})"
        likelihood = pydantic_validate(
            LikelihoodSpec,
            {**self.likelihood.model_dump(exclude_unset=True), **changes},
            source=source,
            prefix="likelihood",
        )
        return self._copy(likelihood=likelihood, source=source)

    def recentred(self, positions: dict[str, tuple[float, float]]) -> ModelConfig:
        """The same model with each named halo's position prior centred on its (x, y) [arcsec,
        the catalogue frame], as an X-ray position would centre it: a ``circle`` prior moves
        its centre (same radius), a ``gaussian`` on x or y its mean (same σ); fixed and other
        priors, and halos not named, stay as they are."""
        halos = []
        for h in self.halos:
            if h.name not in positions:
                halos.append(h)
                continue
            tx, ty = (float(v) for v in positions[h.name])
            priors = dict(h.priors)
            if isinstance(priors.get("position"), Circle):
                priors["position"] = Circle(tx, ty, priors["position"].radius)
            for ax, tv in (("x", tx), ("y", ty)):
                if isinstance(priors.get(ax), Gaussian):
                    priors[ax] = Gaussian(tv, priors[ax].sigma)
            halos.append(h.model_copy(update={"priors": priors}))
        return self._copy(halos=tuple(halos))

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
    key, spec, profile = halo_entry(name, spec, source=source)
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
        pname = param_name(profile, k, raw, source=source, key=key)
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


def _statements(raw, known: set[str], source: str) -> tuple[Statement, ...]:
    """The model's ``statements`` (e.g. ``main.m200 > sub1.m200``), each naming parameters in
    ``known``."""
    if not isinstance(raw, list):
        raise BayeswlInputError("expected a list", source=source, key="statements", value=raw)
    statements = []
    for i, s in enumerate(raw):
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
    return tuple(statements)


def _likelihood(raw, z_lens: float, source: str) -> LikelihoodSpec:
    """The ``likelihood`` block, with the checks that need the rest of the model: a population
    n(z) where one is needed, and a single source redshift behind the lens."""
    likelihood = pydantic_validate(LikelihoodSpec, raw, source=source, prefix="likelihood")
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
    return likelihood


def model_from_dict(data: dict, *, source: str = "<model>", text: str = "") -> ModelConfig:
    """Validate a model mapping (see ``models/nfw_main_sub.yaml``)."""
    data = require_mapping(data, source=source, key="")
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
    halos_raw = require_mapping(data["halos"], source=source, key="halos")
    if not halos_raw:
        raise BayeswlInputError("a model needs at least one halo", source=source, key="halos")
    halos = tuple(parse_model_halo(n, s, source=source) for n, s in halos_raw.items())
    known = {f"{h.name}.{p}" for h in halos for p in get_profile(h.profile).params}
    statements = _statements(data.get("statements") or [], known, source)
    z_lens = to_value(data.get("z_lens", 0.6), "", key="z_lens", source=source)
    if not 0 < z_lens < 10:
        raise BayeswlInputError("must lie in (0, 10)", source=source, key="z_lens", value=z_lens)
    try:
        make_cosmology(data.get("cosmology"))
    except BayeswlInputError as exc:
        raise BayeswlInputError(str(exc), source=source) from None
    likelihood = _likelihood(data.get("likelihood"), z_lens, source)
    sampler = pydantic_validate(SamplerSpec, data.get("sampler"), source=source, prefix="sampler")
    return ModelConfig(
        name=str(data.get("name", Path(source).stem)),
        halos=halos,
        statements=statements,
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
