"""Run files: the grid of a study (configurations × masses × realisations × models).

A run YAML names a base field, per-configuration overrides of it (deep-merged), the main-halo
masses (every other halo's m200 = ``mass_ratio`` × main, unless a configuration sets its own
``mass_ratio`` or fixes a halo's ``m200``), the number of realisations, the models, overrides of
the models, and a seed. With ``recentre_priors: true`` each model halo's position prior is centred
on the true position of the field halo of the same name (as an X-ray position would be).

A *calibration* run (simulation-based calibration) has ``calibration: {truths: prior}`` instead
of ``masses``: every realisation draws its own truth from the prior of the first model (or, with
``truths: {halo.param: prior, ...}``, those parameters from a declared population and the rest
from the model's prior; statements always hold), sets the field's halos to it, simulates and fits.
Priors are never re-centred there (a prior that moves with the truth is not a prior).
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import AfterValidator, BeforeValidator, Field, StrictBool

from ..config import (
    Float,
    ModelConfig,
    Seed,
    deep_merge,
    field_from_dict,
    fit_queue_to_live_set,
    model_from_dict,
    pydantic_validate,
    read_yaml,
    validate_value,
)
from ..config.common import Strict
from ..errors import BayeswlInputError
from ..fileio import safe_name
from ..model import ModelSpace
from ..priors import Circle, Fixed, parse_prior
from ..profiles import get_profile


@dataclass
class RunSpec:
    """A validated run file."""

    name: str
    seed: int
    field: dict
    configs: dict[str, dict]
    masses: list[float]
    mass_ratio: float
    realisations: int
    models: dict[str, ModelConfig]  # model name → validated model (run overrides applied)
    recentre_priors: bool
    source: str
    text: str
    base_dir: Path = field(default_factory=Path)
    #: calibration runs: {param: Prior} of a declared population ({} = the model's prior), or None
    calibration: dict | None = None

    @property
    def calibration_model(self) -> str:
        return next(iter(self.models))

    def calibration_truth(self, seed: int) -> dict[str, float]:
        """Every parameter ``halo.param`` (free, fixed, derived) of one draw from the prior of
        :attr:`calibration_model` (population priors where declared), statements holding."""
        space = ModelSpace(self.model_config(self.calibration_model, {}))
        rng = np.random.default_rng(seed)
        cols = {n: space.names.index(n) for n in self.calibration}
        for _ in range(10_000):
            v = space.transform(rng.uniform(size=(1, space.ndim)))
            for n, prior in self.calibration.items():
                v[0, cols[n]] = prior.transform(rng.uniform(size=(1, 1)))[0, 0]
            if space.allowed(v)[0]:
                return {k: float(a[0]) for k, a in space.values(v).items()}
        raise BayeswlInputError(
            "no prior draw satisfies the statements", source=self.source, key="calibration"
        )

    def calibration_field_dict(self, config: str, truth: dict[str, float]) -> dict:
        """The field mapping of one configuration whose halos are those of the model at
        ``truth`` (a :meth:`calibration_truth`)."""
        over = copy.deepcopy(self.configs[config])
        over.pop("mass_ratio", None)
        d = deep_merge(self.field, over)
        model = self.model_config(self.calibration_model, {})
        d["halos"] = {
            h.name: {
                "profile": h.profile,
                **{p: truth[f"{h.name}.{p}"] for p in get_profile(h.profile).params},
            }
            for h in model.halos
        }
        return d

    def shrink(
        self,
        *,
        realisations: int | None = None,
        masses: list[float] | None = None,
        configs: list[str] | None = None,
    ) -> RunSpec:
        """A smaller grid of the same study (command-line ``--realisations`` etc.)."""
        out = copy.copy(self)
        if realisations is not None:
            out.realisations = check_realisations(
                realisations, source="command line", key="--realisations"
            )
        if masses is not None:
            out.masses = check_masses(masses, source="command line", key="--masses")
        if configs is not None:
            unknown = [c for c in configs if c not in self.configs]
            if unknown:
                raise BayeswlInputError(
                    f"unknown configuration; known: {', '.join(self.configs)}",
                    source=self.source,
                    key="--configs",
                    value=unknown[0],
                )
            out.configs = {c: self.configs[c] for c in configs}
        return out

    def effective_inputs(self, *, nlive: int | None = None) -> dict[str, str]:
        """A hash of every input a task of each part of the study depends on (see
        :meth:`bayeswl.batch.store.RunStore.open`)."""
        from ..fileio import sha256_of

        def h(obj) -> str:
            return sha256_of(json.dumps(obj, sort_keys=True, default=str))

        out = {
            "seed and grid rules": h(
                [
                    self.seed,
                    self.mass_ratio,
                    self.recentre_priors,
                    {k: str(v) for k, v in (self.calibration or {}).items()},
                    self.calibration is None,
                ]
            ),  # fmt: skip
            "--nlive": h(nlive),
        }
        for c, over in self.configs.items():
            out[f"configs.{c} (with the field)"] = h([self.field, over])
        for m, model in self.models.items():  # the validated model, every default included
            out[f"models.{m} (validated)"] = h(model.to_dict())
        return out

    def with_likelihood_form(self, form: str | None) -> RunSpec:
        """The same study with every model's ``likelihood.form`` set (command-line ``--form``);
        the override is appended to the run text, so the run directory records it."""
        if form is None:
            return self
        out = copy.copy(self)
        out.models = {k: m.with_likelihood(form=form, why="--form") for k, m in self.models.items()}
        out.text = f"{self.text.rstrip()}\n# command line: --form {form}\n"
        return out

    def field_dict(self, config: str, mass: float) -> dict:
        """The field mapping of one configuration at one main-halo mass."""
        over = copy.deepcopy(self.configs[config])
        ratio = float(over.pop("mass_ratio", self.mass_ratio))
        d = deep_merge(self.field, over)
        halos = d["halos"]
        for i, (hname, h) in enumerate(halos.items()):
            mp = get_profile(h.get("profile", "")).mass_param
            explicit = hname in (over.get("halos") or {}) and mp in over["halos"][hname]
            if i == 0:
                h[mp] = float(mass)
            elif not explicit:
                h[mp] = float(mass) * ratio
        return d

    def field_config(self, config: str, mass: float):
        return field_from_dict(
            self.field_dict(config, mass), source=f"{self.source} [{config}, m200={mass:.3g}]"
        )

    def model_config(self, model: str, truth: dict) -> ModelConfig:
        """The model a catalogue of known ``truth`` ({halo: {"x": .., "y": .., ...}}) is fitted
        with: with ``recentre_priors`` its position priors centred on the true positions
        (:meth:`ModelConfig.recentred`), otherwise the run's model as it is."""
        m = self.models[model]
        if not (self.recentre_priors and truth):
            return m
        names = {h.name for h in m.halos}
        return m.recentred({n: (t["x"], t["y"]) for n, t in truth.items() if n in names})

    def model_dict(self, model: str, truth: dict) -> dict:
        """:meth:`model_config` as the mapping its YAML file would hold (to derive a variant)."""
        return self.model_config(model, truth).to_dict()


#: main-halo masses a study may ask for [M_sun]
MASS_RANGE = (1e10, 1e17)
#: realisations per grid point, and tasks per run, that a run may ask for
MAX_REALISATIONS = 1_000_000
MAX_TASKS = 10_000_000


def mass_label(mass: float) -> str:
    """The folder of a main-halo mass in the run directory: ``m8e14``, ``m1.25e14``."""
    return f"m{mass:.4g}".replace("+", "")


def _mass(raw: object) -> float:
    try:  # YAML 1.1 reads 8.0e14 (no sign in the exponent) as a string
        m = float(raw) if not isinstance(raw, bool | np.bool_) else math.nan
    except (TypeError, ValueError):
        m = math.nan
    if not np.isfinite(m) or not MASS_RANGE[0] <= m <= MASS_RANGE[1]:
        raise ValueError(
            f"a mass must be a number from {MASS_RANGE[0]:.0e} to {MASS_RANGE[1]:.0e} M_sun"
        )
    return m


def _distinct_folders(masses: list[float]) -> list[float]:
    labels: dict[str, float] = {}
    for m in masses:
        if mass_label(m) in labels:
            raise ValueError(
                f"masses {labels[mass_label(m)]:g} and {m:g} share the folder {mass_label(m)} "
                "(4 significant digits): make them differ there or drop one"
            )
        labels[mass_label(m)] = m
    return masses


#: main-halo masses [M_sun]: numbers (not booleans) in :data:`MASS_RANGE` whose folder labels
#: (:func:`mass_label`, 4 significant digits) all differ
Masses = Annotated[
    list[Annotated[float, BeforeValidator(_mass)]],
    Field(min_length=1),
    AfterValidator(_distinct_folders),
]


def _realisations(n: object) -> object:
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_REALISATIONS:
        raise ValueError(f"must be an integer from 1 to {MAX_REALISATIONS}")
    return n


#: realisations per grid point
Realisations = Annotated[int, BeforeValidator(_realisations)]


def _name_text(v: object) -> object:
    return str(v) if isinstance(v, int | float) and not isinstance(v, bool) else v


def _as_list(v: object) -> object:
    return [v] if isinstance(v, str) else v


def _at_least_one(v: list[str]) -> list[str]:
    if not v:
        raise ValueError("a run needs at least one model")
    return v


class CalibrationSpec(Strict):
    """``calibration: {truths: prior}`` or ``{truths: {halo.param: prior, ...}}``."""

    truths: Literal["prior"] | dict[str, str] = "prior"


class RunFile(Strict):
    """A run YAML as written (paths still relative to it); :func:`load_run` resolves it into
    a :class:`RunSpec`."""

    name: Annotated[str, BeforeValidator(_name_text)] | None = None
    description: str | None = None
    seed: Seed = 0
    field: str
    field_overrides: dict[str, Any] | None = None
    configs: dict[str, dict[str, Any] | None] | None = None
    masses: Masses | None = None
    mass_ratio: Annotated[Float, Field(gt=0, lt=1)] = 0.1
    realisations: Realisations = 1
    models: Annotated[list[str], BeforeValidator(_as_list), AfterValidator(_at_least_one)]
    model_overrides: dict[str, Any] | None = None
    recentre_priors: StrictBool | None = None
    sampler: dict[str, Any] | None = None
    calibration: CalibrationSpec | None = None

    def check_grid(self, *, source: str) -> None:
        """A study has masses; a calibration run draws them and never re-centres priors."""
        if self.calibration is None and self.masses is None:
            raise BayeswlInputError("missing key", source=source, key="masses")
        if self.calibration is not None and self.masses is not None:
            raise BayeswlInputError(
                "a calibration run draws its masses from the prior: remove masses",
                source=source, key="masses",
            )  # fmt: skip
        if self.calibration is not None and self.recentre_priors:
            raise BayeswlInputError(
                "a calibration run cannot re-centre priors on the truth it drew",
                source=source, key="recentre_priors", value=self.recentre_priors,
            )  # fmt: skip


def check_masses(masses: list, *, source: str, key: str) -> list[float]:
    """Main-halo masses (:data:`Masses`) given outside a run file (``--masses``)."""
    return validate_value(Masses, masses, source=source, key=key)


def check_realisations(n: object, *, source: str, key: str) -> int:
    return validate_value(Realisations, n, source=source, key=key)


def _resolve(base: Path, p: str) -> Path:
    q = Path(p)
    return q if q.is_absolute() else (base / q)


def _fit_queue_to_live_set(md: dict, data: dict) -> None:
    """A run that sets a model's nlive but not its queue_size gives it a queue that fits the
    live set, as ``--nlive`` does (:func:`bayeswl.config.fit_queue_to_live_set`)."""
    overrides = data.get("model_overrides")
    wanted = {
        **((overrides.get("sampler") or {}) if isinstance(overrides, dict) else {}),
        **(data.get("sampler") if isinstance(data.get("sampler"), dict) else {}),
    }
    if isinstance(md.get("sampler"), dict):
        fit_queue_to_live_set(md["sampler"], wanted)


def load_run(path: str | Path) -> RunSpec:
    """Read and validate a run YAML (:class:`RunFile`); every model and every configuration is
    checked up front."""
    path = Path(path)
    src = str(path)
    raw = read_yaml(path)
    data = pydantic_validate(RunFile, raw, source=src, prefix="")
    data.check_grid(source=src)
    base = path.parent
    field_d = deep_merge(read_yaml(_resolve(base, data.field)), data.field_overrides or {})
    configs = {k: v or {} for k, v in (data.configs or {"default": {}}).items()}
    for name in configs:
        safe_name(name, source=src, key=f"configs.{name}")
    models = {}
    for i, m in enumerate(data.models):
        mp = _resolve(base, m)
        md = deep_merge(read_yaml(mp), data.model_overrides or {})
        if data.sampler:
            md = deep_merge(md, {"sampler": data.sampler})
        _fit_queue_to_live_set(md, raw)
        name = str(md.get("name", mp.stem))
        safe_name(name, source=src, key=f"models[{i}].name")
        if name in models:
            raise BayeswlInputError(
                "two models of the run share this name", source=src, key=f"models[{i}]", value=name
            )
        models[name] = model_from_dict(
            md, source=f"{src} [models[{i}] = {m}]", text=yaml.safe_dump(md, sort_keys=False)
        )
    calibration = (
        None if data.calibration is None else _parse_calibration(data.calibration, models, src)
    )
    run = RunSpec(
        name=data.name or path.stem,
        seed=data.seed,
        field=field_d,
        configs=configs,
        masses=data.masses or [0.0],
        mass_ratio=data.mass_ratio,
        realisations=data.realisations,
        models=models,
        recentre_priors=calibration is None and data.recentre_priors is not False,
        source=src,
        text=path.read_text(),
        base_dir=base,
        calibration=calibration,
    )
    if calibration is not None:
        for c in configs:  # a draw of each configuration must give a valid field
            try:
                field_from_dict(run.calibration_field_dict(c, run.calibration_truth(0)), source=src)
            except BayeswlInputError as exc:
                raise BayeswlInputError(f"configuration {c!r}: {exc}", source=src) from None
        return run
    for c in configs:  # every configuration must give a valid field whose truth the priors admit
        for mass in (run.masses[0], run.masses[-1]):
            fcfg = run.field_config(c, mass)
            truth = fcfg.truth()
            for mname in models:
                try:
                    ModelSpace(run.model_config(mname, truth)).check_truth(truth)
                except BayeswlInputError as exc:
                    raise BayeswlInputError(
                        f"configuration {c!r} at m200={mass:.3g}: {exc}", source=src
                    ) from None
    return run


def _parse_calibration(spec: CalibrationSpec, models: dict[str, ModelConfig], src: str) -> dict:
    """``{truths: prior}`` → {}; ``{truths: {halo.param: prior}}`` → {name: Prior}."""
    if spec.truths == "prior":
        return {}
    if not spec.truths:
        raise BayeswlInputError(
            "expected 'prior' or a mapping halo.param: prior",
            source=src, key="calibration.truths", value=spec.truths,
        )  # fmt: skip
    first = next(iter(models))
    names = ModelSpace(models[first]).names
    out = {}
    for name, text in spec.truths.items():
        key = f"calibration.truths.{name}"
        if name not in names:
            raise BayeswlInputError(
                f"not a sampled parameter of model {first!r}; known: {', '.join(names)}",
                source=src,
                key=key,
            )
        prior = parse_prior(text, key=key, source=src)
        if isinstance(prior, (Circle, Fixed)):
            raise BayeswlInputError(
                "a population takes one-dimensional priors", source=src, key=key, value=text
            )
        out[name] = prior
    return out
