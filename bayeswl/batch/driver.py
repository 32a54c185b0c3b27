"""``bayeswl batch``: run every missing task of a run and store each outcome as it arrives."""

from __future__ import annotations

import errno
import sys
from pathlib import Path

from tqdm import tqdm

from ..catalogue import write_catalogue
from ..errors import BayeswlInputError, raise_if_terminated
from ..results import write_result
from .executors import choose_executor
from .runspec import RunSpec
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
                expected = set(pending)
                for outcome in executor.run(fn, (make_payload(k) for k in pending)):
                    key = outcome.get("key") if isinstance(outcome, dict) else None
                    if key not in expected:  # a worker is not trusted to name paths
                        failed += 1
                        print(f"bayeswl: a worker returned an outcome for a task not asked for "
                              f"({key!r}); ignored", file=sys.stderr)  # fmt: skip
                        continue
                    expected.discard(key)
                    failed += not _store_outcome(store, key, outcome)
                    bar.update(1)
                    bar.set_postfix(failed=failed)
                    raise_if_terminated()
            except BaseException:  # Ctrl-C, SIGTERM, disk full: stop the workers now
                executor.close(abort=True)
                raise
            executor.close()
    finally:
        bar.close()
    done = sum(store.is_done(k) for k in keys)
    return {"total": len(keys), "done": done, "failed": failed, "ran": len(pending)}


def _store_outcome(store: RunStore, key: str, outcome: dict) -> bool:
    """Write a task's result (and catalogue) or its failure; whether it succeeded.

    A result that cannot be written is that task's failure and the batch goes on, except when
    the disk is full: then the batch stops with one line (lock released, rerun to continue)."""
    try:
        if outcome["ok"]:
            try:
                if outcome.get("catalogue") is not None:
                    # catalogue_path checks the key: it stays inside catalogues/
                    path = store.catalogue_path(outcome["catalogue_key"])
                    write_catalogue(outcome["catalogue"], path)
                write_result(store.result_path(key), outcome["result"])
            except (OSError, BayeswlInputError) as exc:  # e.g. a read-only results folder
                if _disk_full(exc):
                    raise
                store.record_failure(key, f"cannot write the result: {exc}", "")
                return False
            store.clear_failure(key)
            return True
        store.record_failure(key, outcome["error"], outcome["traceback"])
        return False
    except OSError as exc:
        if _disk_full(exc):
            raise BayeswlInputError(
                f"no space left on device while storing task {key}; the batch stopped (results "
                "so far are kept): free space and rerun the same command to continue",
                source=str(store.root),
            ) from None
        raise


def _disk_full(exc: BaseException) -> bool:
    # h5py reports it as an OSError whose errno is unset and whose text carries errno 28
    text = str(exc)
    return isinstance(exc, OSError) and (
        exc.errno in (errno.ENOSPC, errno.EDQUOT) or "No space left" in text or "errno = 28" in text
    )
