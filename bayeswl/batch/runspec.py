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

import numpy as np
import yaml

from ..config import (
    deep_merge,
    field_from_dict,
    fit_queue_to_live_set,
    model_from_dict,
    read_yaml,
)
from ..errors import SEED_MAX, BayeswlInputError
from ..fileio import safe_name
from ..model import ModelSpace
from ..priors import Circle, Fixed, Gaussian, parse_prior
from ..profiles import get_profile

_RUN_KEYS = {
    "name",
    "description",
    "seed",
    "field",
    "field_overrides",
    "configs",
    "masses",
    "mass_ratio",
    "realisations",
    "models",
    "model_overrides",
    "recentre_priors",
    "sampler",
    "calibration",
}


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
    models: dict[str, dict]  # model name → model mapping (overrides applied)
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
        space = ModelSpace(model_from_dict(self.models[self.calibration_model], source=self.source))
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
        model = model_from_dict(self.models[self.calibration_model], source=self.source)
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
        for m, d in self.models.items():
            out[f"models.{m}"] = h(d)
        return out

    def with_likelihood_form(self, form: str | None) -> RunSpec:
        """The same study with every model's ``likelihood.form`` set (command-line ``--form``);
        the override is appended to the run text, so the run directory records it."""
        if form is None:
            return self
        out = copy.copy(self)
        over = {"likelihood": {"form": form}}
        out.models = {k: deep_merge(v, over) for k, v in self.models.items()}
        for i, (k, v) in enumerate(out.models.items()):
            model_from_dict(v, source=f"{self.source} [models[{i}] = {k}] (--form)")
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

    def model_dict(self, model: str, truth: dict) -> dict:
        """The model mapping for a catalogue of known truth (position priors re-centred)."""
        d = copy.deepcopy(self.models[model])
        if self.recentre_priors:
            for hname, h in d["halos"].items():
                if hname not in truth:
                    continue
                tx, ty = truth[hname]["x"], truth[hname]["y"]
                if "position" in h:
                    p = parse_prior(h["position"])
                    if isinstance(p, Circle):
                        h["position"] = f"circle({tx!r}, {ty!r}, {p.radius!r})"
                for ax, tv in (("x", tx), ("y", ty)):
                    if isinstance(h.get(ax), str):
                        p = parse_prior(h[ax])
                        if isinstance(p, Gaussian):
                            h[ax] = f"gaussian({tv!r}, {p.sigma!r})"
        return d

    def model_config(self, model: str, truth: dict):
        d = self.model_dict(model, truth)
        return model_from_dict(
            d, source=f"{self.source} [model {model}]", text=yaml.safe_dump(d, sort_keys=False)
        )


#: main-halo masses a study may ask for [M_sun]
MASS_RANGE = (1e10, 1e17)
#: realisations per grid point, and tasks per run, that a run may ask for
MAX_REALISATIONS = 1_000_000
MAX_TASKS = 10_000_000


def mass_label(mass: float) -> str:
    """The folder of a main-halo mass in the run directory: ``m8e14``, ``m1.25e14``."""
    return f"m{mass:.4g}".replace("+", "")


def check_masses(masses: list, *, source: str, key: str) -> list[float]:
    """Main-halo masses: finite numbers (not booleans) in :data:`MASS_RANGE`, whose folder
    labels (:func:`bayeswl.batch.tasks.mass_label`, 4 significant digits) all differ."""
    out = []
    for raw in masses:
        try:  # YAML 1.1 reads 8.0e14 (no sign in the exponent) as a string
            m = float(raw) if not isinstance(raw, bool) else math.nan
        except (TypeError, ValueError):
            m = math.nan
        if not np.isfinite(m) or not MASS_RANGE[0] <= m <= MASS_RANGE[1]:
            raise BayeswlInputError(
                f"a mass must be a number from {MASS_RANGE[0]:.0e} to {MASS_RANGE[1]:.0e} M_sun",
                source=source, key=key, value=raw,
            )  # fmt: skip
        out.append(m)
    labels: dict[str, float] = {}
    for m in out:
        if mass_label(m) in labels:
            raise BayeswlInputError(
                f"masses {labels[mass_label(m)]:g} and {m:g} share the folder {mass_label(m)} "
                "(4 significant digits): make them differ there or drop one",
                source=source, key=key, value=m,
            )  # fmt: skip
        labels[mass_label(m)] = m
    return out


def check_realisations(n: object, *, source: str, key: str) -> int:
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_REALISATIONS:
        raise BayeswlInputError(
            f"must be an integer from 1 to {MAX_REALISATIONS}", source=source, key=key, value=n
        )
    return n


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
    """Read and validate a run YAML; every model and every configuration is checked up front."""
    path = Path(path)
    src = str(path)
    data = read_yaml(path)
    for k in data:
        if k not in _RUN_KEYS:
            raise BayeswlInputError("unknown key", source=src, key=k)
    calibration_raw = data.get("calibration")
    for k in ("field", "models") if calibration_raw is not None else ("field", "models", "masses"):
        if k not in data:
            raise BayeswlInputError("missing key", source=src, key=k)
    base = path.parent
    fpath = _resolve(base, data["field"])
    field_d = deep_merge(read_yaml(fpath), data.get("field_overrides") or {})
    configs = data.get("configs") or {"default": {}}
    if not isinstance(configs, dict):
        raise BayeswlInputError(
            "expected a mapping of name → overrides", source=src, key="configs", value=configs
        )
    configs = {str(k): ({} if v is None else v) for k, v in configs.items()}
    for name, over in configs.items():
        safe_name(name, source=src, key=f"configs.{name}")
        if not isinstance(over, dict):
            raise BayeswlInputError(
                "expected a mapping of overrides", source=src, key=f"configs.{name}", value=over
            )
    mass_ratio = data.get("mass_ratio", 0.1)
    if (
        isinstance(mass_ratio, bool)
        or not isinstance(mass_ratio, int | float)
        or not (0 < float(mass_ratio) < 1)
    ):
        raise BayeswlInputError(
            "a number in (0, 1)", source=src, key="mass_ratio", value=mass_ratio
        )
    recentre = data.get("recentre_priors", True)
    if not isinstance(recentre, bool):
        raise BayeswlInputError("true or false", source=src, key="recentre_priors", value=recentre)
    masses = data.get("masses", [0.0]) if calibration_raw is not None else data["masses"]
    if not isinstance(masses, list) or not masses:
        raise BayeswlInputError("expected a non-empty list", source=src, key="masses", value=masses)
    if calibration_raw is None:
        masses = check_masses(masses, source=src, key="masses")
    models = {}
    mlist = data["models"] if isinstance(data["models"], list) else [data["models"]]
    if not mlist:
        raise BayeswlInputError("a run needs at least one model", source=src, key="models")
    for i, m in enumerate(mlist):
        mp = _resolve(base, m)
        md = read_yaml(mp)
        md = deep_merge(md, data.get("model_overrides") or {})
        if data.get("sampler"):
            md = deep_merge(md, {"sampler": data["sampler"]})
        _fit_queue_to_live_set(md, data)
        name = str(md.get("name", mp.stem))
        safe_name(name, source=src, key=f"models[{i}].name")
        if name in models:
            raise BayeswlInputError(
                "two models of the run share this name", source=src, key=f"models[{i}]", value=name
            )
        model_from_dict(md, source=f"{src} [models[{i}] = {m}]")  # validate now
        models[name] = md
    seed = data.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed <= SEED_MAX:
        raise BayeswlInputError(
            f"seed must be an integer from 0 to {SEED_MAX}", source=src, key="seed", value=seed
        )
    nreal = check_realisations(data.get("realisations", 1), source=src, key="realisations")
    calibration = None
    if calibration_raw is not None:
        if "masses" in data:
            raise BayeswlInputError(
                "a calibration run draws its masses from the prior: remove masses",
                source=src,
                key="masses",
            )
        if "recentre_priors" in data and recentre:
            raise BayeswlInputError(
                "a calibration run cannot re-centre priors on the truth it drew",
                source=src,
                key="recentre_priors",
                value=data["recentre_priors"],
            )
        calibration = _parse_calibration(calibration_raw, models, src)
    run = RunSpec(
        name=str(data.get("name", path.stem)),
        seed=seed,
        field=field_d,
        configs=configs,
        masses=masses,
        mass_ratio=float(mass_ratio),
        realisations=nreal,
        models=models,
        recentre_priors=calibration is None and recentre,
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
        for mass in (masses[0], masses[-1]):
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


def _parse_calibration(raw, models: dict[str, dict], src: str) -> dict:
    """``{truths: prior}`` → {}; ``{truths: {halo.param: prior}}`` → {name: Prior}."""
    if not isinstance(raw, dict) or set(raw) - {"truths"}:
        raise BayeswlInputError(
            "expected {truths: prior} or {truths: {halo.param: prior, ...}}",
            source=src,
            key="calibration",
            value=raw,
        )
    truths = raw.get("truths", "prior")
    if truths == "prior":
        return {}
    if not isinstance(truths, dict) or not truths:
        raise BayeswlInputError(
            "expected 'prior' or a mapping halo.param: prior",
            source=src,
            key="calibration.truths",
            value=truths,
        )
    first = next(iter(models))
    names = ModelSpace(model_from_dict(models[first], source=src)).names
    out = {}
    for name, text in truths.items():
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
