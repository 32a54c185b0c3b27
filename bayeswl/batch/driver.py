"""``bayeswl batch``: run every missing task of a run and store each outcome as it arrives."""

from __future__ import annotations

import sys
from pathlib import Path

from tqdm import tqdm

from ..catalogue import write_catalogue
from ..results import write_result
from .executors import choose_executor
from .runspec import RunSpec, load_run
from .store import RunStore
from .tasks import execute, make_tasks, task_payload


def run_batch(
    run: RunSpec,
    out: Path,
    *,
    workers: int | None = None,
    dask: str | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    keep_catalogues: bool = False,
    nlive: int | None = None,
    restart: bool = False,
) -> dict:
    """Run the tasks of ``run`` not yet done in ``out``; return done/failed/total counts.

    A rerun in ``out`` must have the same effective inputs where it overlaps (``restart``
    sets the old results aside instead); more grid points extend the study.
    """
    store = RunStore(out)
    tasks = {t.key: t for t in make_tasks(run)}
    with store.locked():
        store.open(run.text, run.source, inputs=run.effective_inputs(nlive=nlive), restart=restart)
        return run_tasks(
            store,
            list(tasks),
            execute,
            lambda key: task_payload(run, tasks[key], keep_catalogue=keep_catalogues, nlive=nlive),
            workers=workers,
            dask=dask,
            scheduler=scheduler,
            progress=progress,
            desc=run.name,
        )


def run_tasks(
    store: RunStore,
    keys: list[str],
    fn,
    make_payload,
    *,
    workers=None,
    dask=None,
    scheduler=None,
    progress=None,
    desc: str = "",
) -> dict:
    """Run ``fn(make_payload(key))`` for every key without a result; store each outcome."""
    with store.locked():
        return _run_locked(store, keys, fn, make_payload, workers=workers, dask=dask,
                           scheduler=scheduler, progress=progress, desc=desc)  # fmt: skip


def _run_locked(store, keys, fn, make_payload, *, workers, dask, scheduler, progress, desc):
    store.register_tasks(keys)
    pending = [k for k in keys if not store.verify(k)]
    if progress is None:
        progress = sys.stderr.isatty()
    failed = 0
    bar = tqdm(
        total=len(keys),
        initial=len(keys) - len(pending),
        disable=not progress,
        unit="fit",
        desc=desc,
        dynamic_ncols=True,
    )
    try:
        if pending:
            executor = choose_executor(workers=workers, dask=dask, scheduler=scheduler)
            try:
                for outcome in executor.run(fn, (make_payload(k) for k in pending)):
                    key = outcome["key"]
                    if outcome["ok"]:
                        if outcome.get("catalogue") is not None:
                            write_catalogue(
                                outcome["catalogue"], store.catalogue_path(outcome["catalogue_key"])
                            )
                        try:
                            write_result(store.result_path(key), outcome["result"])
                        except OSError as exc:  # e.g. a read-only results folder: go on
                            failed += 1
                            store.record_failure(key, f"cannot write the result: {exc}", "")
                            bar.update(1)
                            continue
                        store.clear_failure(key)
                    else:
                        failed += 1
                        store.record_failure(key, outcome["error"], outcome["traceback"])
                    bar.update(1)
                    bar.set_postfix(failed=failed)
            finally:
                executor.close()
    finally:
        bar.close()
    done = sum(store.is_done(k) for k in keys)
    return {"total": len(keys), "done": done, "failed": failed, "ran": len(pending)}


def run_batch_cli(a) -> int:
    run = load_run(a.run).shrink(realisations=a.realisations, masses=a.masses, configs=a.configs)
    run = run.with_likelihood_form(a.form)
    summary = run_batch(
        run,
        Path(a.out),
        workers=a.workers,
        dask=a.dask,
        scheduler=a.scheduler,
        progress=False if a.quiet else None,
        keep_catalogues=a.keep_catalogues,
        nlive=a.nlive,
        restart=a.restart,
    )
    print(
        f"{a.out}: {summary['done']}/{summary['total']} tasks done "
        f"({summary['ran']} run now, {summary['failed']} failed)"
    )
    return 0 if summary["failed"] == 0 else 1
