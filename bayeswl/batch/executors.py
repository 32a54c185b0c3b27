"""Engines that run task payloads: in-process, a local process pool, or Dask distributed.

One factory, :func:`choose_executor`, returns an object whose ``run(fn, payloads)`` yields each
outcome as it completes, whatever the engine (the shape of schwimmbad's ``choose_pool``). The
same task function runs everywhere; Dask is imported only when asked for.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed

from ..errors import BayeswlInputError
from .tasks import pin_threads


class SerialExecutor:
    name = "serial"

    def run(self, fn: Callable, payloads: Iterable[dict]) -> Iterator[dict]:
        for p in payloads:
            yield fn(p)

    def close(self) -> None:
        pass


class ProcessExecutor:
    """A pool of fresh (spawned) processes, one single-threaded fit each."""

    name = "processes"

    def __init__(self, workers: int):
        self.workers = workers
        self.pool = ProcessPoolExecutor(
            max_workers=workers, mp_context=mp.get_context("spawn"), initializer=pin_threads
        )

    def run(self, fn, payloads):
        futures = [self.pool.submit(fn, p) for p in payloads]
        for f in as_completed(futures):
            yield f.result()

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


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

    def close(self) -> None:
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
