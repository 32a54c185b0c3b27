"""Tasks of a run and the one function that executes a task, on any engine.

A task is (configuration, main-halo mass, realisation, model). Its seeds derive from the run
seed and its coordinates only, so a result does not depend on the worker count, the engine or the
order of execution:

* the field seed of (configuration, mass) = SeedSequence([run seed, crc32(config),
  crc32(mass)]); the catalogue is realisation k of that field (shared by every model fitted to it,
  so profile comparisons see the same catalogue);
* the sampler seed = SeedSequence([run seed, crc32(config), crc32(mass), k, crc32(model)]);
* in a calibration run, realisation k's truth is drawn from the prior with the seed
  SeedSequence([run seed, crc32(config), k, crc32("calibration truth")]).
"""

from __future__ import annotations

import os
import traceback
import zlib
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import BayeswlInputError
from .runspec import MAX_TASKS, RunSpec, mass_label
from .store import catalogue_key, task_key

THREAD_VARS = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMBA_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
)


def pin_threads() -> None:
    """One BLAS/OpenMP/numba thread per worker (set before numpy loads in a fresh process)."""
    for v in THREAD_VARS:
        os.environ[v] = "1"


def _crc(s: str) -> int:
    return zlib.crc32(s.encode())


@dataclass(frozen=True)
class Task:
    config: str
    mass: float
    realisation: int
    model: str
    field_seed: int
    sampler_seed: int

    @property
    def key(self) -> str:
        return task_key(self.config, mass_label(self.mass), self.model, self.realisation)

    @property
    def catalogue_key(self) -> str:
        return catalogue_key(self.config, mass_label(self.mass), self.realisation)


def field_seed(run_seed: int, config: str, mass: float) -> int:
    ss = np.random.SeedSequence([run_seed, _crc(config), _crc(mass_label(mass))])
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def sampler_seed(run_seed: int, config: str, mass: float, k: int, model: str) -> int:
    ss = np.random.SeedSequence([run_seed, _crc(config), _crc(mass_label(mass)), k, _crc(model)])
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def calibration_seed(run_seed: int, config: str, k: int) -> int:
    """The seed of realisation k's prior draw in a calibration run."""
    ss = np.random.SeedSequence([run_seed, _crc(config), k, _crc("calibration truth")])
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def make_tasks(run: RunSpec) -> list[Task]:
    n = len(run.configs) * len(run.masses) * run.realisations * len(run.models)
    if n > MAX_TASKS:
        raise BayeswlInputError(
            f"{n} tasks (configs x masses x realisations x models) exceed {MAX_TASKS}",
            source=run.source,
            key="realisations",
            value=run.realisations,
        )
    return [
        Task(c, m, k, mod, field_seed(run.seed, c, m), sampler_seed(run.seed, c, m, k, mod))
        for c in run.configs
        for m in run.masses
        for k in range(run.realisations)
        for mod in run.models
    ]


def task_payload(
    run: RunSpec, task: Task, *, keep_catalogue: bool = False, nlive: int | None = None
) -> dict:
    """Everything a worker needs, as plain data (no file access on the worker)."""
    if run.calibration is not None:
        truth = run.calibration_truth(calibration_seed(run.seed, task.config, task.realisation))
        field_d = run.calibration_field_dict(task.config, truth)
    else:
        field_d = run.field_dict(task.config, task.mass)
    field_d["seed"] = task.field_seed
    return {
        "task": asdict(task),
        "key": task.key,
        "catalogue_key": task.catalogue_key,
        "field": field_d,
        "run": run,
        "keep_catalogue": keep_catalogue,
        "nlive": nlive,
    }


def task_catalogue(field, realisation: int):
    """The catalogue a task fits: realisation k of its field, and, where the field has a
    ``survey`` block, as read back from its survey file (bayeswl.realdata.survey_format)."""
    from ..simulate import simulate

    table = simulate(field, realisation)
    if field.survey is not None:
        from ..realdata.survey_format import survey_round_trip

        table = survey_round_trip(table, field.survey, sigma_int=field.galaxies.sigma_int,
                                  seed=field.seed, realisation=realisation)  # fmt: skip
    return table


def execute(payload: dict) -> dict:
    """Simulate the task's catalogue and fit its model; never raises (failures are returned)."""
    from ..config import field_from_dict

    t = payload["task"]
    try:
        field = field_from_dict(payload["field"], source=f"task {payload['key']}")
        table = task_catalogue(field, t["realisation"])
        run: RunSpec = payload["run"]
        model = run.model_config(t["model"], table.meta["truth"])
        extra = {
            "config": t["config"],
            "main_mass": float(t["mass"]),
            "model": t["model"],
            "run_name": run.name,
            "calibration_run": run.calibration is not None,
        }
        return fit_outcome(payload, table, model, t["sampler_seed"], extra)
    except Exception as exc:  # a failing task is recorded, it does not stop the batch
        return failure(payload, exc)


def execute_observed(payload: dict) -> dict:
    """Fit a model to a catalogue carried in the payload (real data); never raises."""
    from ..config import model_from_dict

    try:
        model = model_from_dict(
            payload["model"], source=f"task {payload['key']}", text=payload["model_text"]
        )
        return fit_outcome(payload, payload["table"], model, payload["seed"], payload["extra"])
    except Exception as exc:
        return failure(payload, exc)


def fit_outcome(payload: dict, table, model, seed: int, extra: dict) -> dict:
    from ..fit import fit_catalogue

    res = fit_catalogue(table, model, seed=seed, nlive=payload.get("nlive"), progress=False)
    res.provenance.update({"task_key": payload["key"], **extra})
    return {
        "key": payload["key"],
        "ok": True,
        "result": res,
        "catalogue": table if payload.get("keep_catalogue") else None,
        "catalogue_key": payload.get("catalogue_key", payload["key"]),
    }


def failure(payload: dict, exc: Exception) -> dict:
    return {
        "key": payload["key"],
        "ok": False,
        "error": f"{type(exc).__name__}: {exc}",
        "traceback": traceback.format_exc(),
    }
