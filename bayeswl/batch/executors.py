"""Engines that run task payloads: in-process, a local process pool, or Dask distributed.

One factory, :func:`choose_executor`, returns an object whose ``run(fn, payloads)`` yields each
outcome as it completes, whatever the engine (the shape of schwimmbad's ``choose_pool``). The
same task function runs everywhere; Dask is imported only when asked for.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing as mp
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

from ..errors import BayeswlInputError
from .tasks import pin_threads


class SerialExecutor:
    name = "serial"

    def run(self, fn: Callable, payloads: Iterable[dict]) -> Iterator[dict]:
        for p in payloads:
            yield fn(p)

    def close(self, abort: bool = False) -> None:
        pass


def worker_init(driver: int) -> None:
    """Set up a spawned worker of process ``driver``: one thread, Ctrl-C left to the driver
    (which ends the batch and the workers), and exit when the driver dies (no orphans holding
    memory)."""
    pin_threads()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:  # Linux: the kernel kills this process when its parent goes
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != driver:  # it died before prctl
        os._exit(1)
    threading.Thread(target=_exit_with, args=(driver,), daemon=True).start()


def _exit_with(driver: int) -> None:
    """Where prctl is missing: poll the parent once a second."""
    while os.getppid() == driver:
        time.sleep(1.0)
    os._exit(1)


@contextlib.contextmanager
def _children_ignore_sigint():
    """Workers are spawned (on submit) while SIGINT is ignored, so they start with it ignored:
    a Ctrl-C to the process group cannot interrupt a worker still importing, before
    :func:`worker_init` runs (it printed a KeyboardInterrupt traceback). A Ctrl-C in this short
    window is lost; the driver gets the next."""
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        yield
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)


def _pool(workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=mp.get_context("spawn"),
        initializer=worker_init,
        initargs=(os.getpid(),),
    )


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now: running tasks are abandoned (they are rerun by the next batch)."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


class ProcessExecutor:
    """A pool of fresh (spawned) processes, one single-threaded fit each.

    A worker that dies (an out-of-memory kill, a segfault) breaks the whole pool: the driver
    then starts a new pool and resubmits every unfinished task; a task that was unfinished at
    two breaks runs alone in a pool of its own, and if that one dies too it is returned as a
    failure (``ok: False``, cause stated), so the other tasks finish.
    """

    name = "processes"

    def __init__(self, workers: int):
        self.workers = workers
        self.pool = _pool(workers)

    def run(self, fn, payloads):
        pending = dict(enumerate(payloads))
        breaks: dict[int, int] = {}
        while pending:
            for i in [i for i in pending if breaks.get(i, 0) >= 2]:
                yield _run_alone(fn, pending.pop(i))
            if not pending:
                break
            with _children_ignore_sigint():
                futures = {self.pool.submit(fn, p): i for i, p in pending.items()}
            try:
                for f in as_completed(futures):
                    out = f.result()
                    del pending[futures[f]]
                    yield out
            except BrokenProcessPool:
                for i in pending:
                    breaks[i] = breaks.get(i, 0) + 1
                self.pool.shutdown(wait=False, cancel_futures=True)
                self.pool = _pool(self.workers)

    def close(self, abort: bool = False) -> None:
        """Wait for the pool's processes; ``abort`` (Ctrl-C, SIGTERM): stop them now."""
        if abort:
            _terminate(self.pool)
        else:
            self.pool.shutdown(wait=True, cancel_futures=True)


def _run_alone(fn, payload: dict) -> dict:
    pool = _pool(1)
    try:
        with _children_ignore_sigint():
            future = pool.submit(fn, payload)
        return future.result()
    except BrokenProcessPool:
        return {
            "key": payload.get("key", "?"),
            "ok": False,
            "error": "the worker process died running this task, twice (killed, e.g. by the "
            "out-of-memory killer, or crashed)",
            "traceback": "",
        }
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


class DaskExecutor:
    """Tasks on a Dask cluster: a new LocalCluster, or an existing scheduler by address."""

    name = "dask"

    def __init__(self, *, workers: int | None = None, scheduler: str | None = None):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise BayeswlInputError(
                "Dask is not installed: pip install 'bayeswl[dask]'", key="--dask/--scheduler"
            ) from None
        self.cluster = None
        if scheduler:
            self.client = Client(scheduler)
        else:
            self.cluster = LocalCluster(
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
            self.client = Client(self.cluster)

    def run(self, fn, payloads):
        from dask.distributed import as_completed as dask_completed

        futures = self.client.map(fn, list(payloads), pure=False)
        for f in dask_completed(futures):
            yield f.result()

    def close(self, abort: bool = False) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def choose_executor(
    *, workers: int | None = None, dask: str | None = None, scheduler: str | None = None
):
    """Serial for one worker, a process pool for more, Dask when ``dask`` or ``scheduler``."""
    pin_threads()  # inherited by spawned workers and LocalCluster processes
    if dask or scheduler:
        return DaskExecutor(workers=workers, scheduler=scheduler)
    workers = workers or os.cpu_count() or 1
    return SerialExecutor() if workers == 1 else ProcessExecutor(workers)
