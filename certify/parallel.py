"""One way to run independent tasks in parallel: in this process, on a process pool, or on Dask.

The engine's subtrees, the type II paver's subtrees and the checker's chunks
of leaves are all independent tasks whose results are put back in a fixed
order, so every caller gets the same answer for any number of workers.
Executors share one interface, ``submit(fn, *args) -> future``; a future
has ``result()``.  This module knows nothing of what the tasks compute (the
checker uses it too, so it must not import the engine), only how a process
running them treats the cyclic garbage collector (``few_collections``).
"""

from __future__ import annotations

import gc
import os
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager

__all__ = ["Serial", "default_workers", "executor", "as_completed", "process_pool", "dask_client", "few_collections",
           "COLLECT_AFTER"]

# Container objects allocated (net) between two runs of the cyclic garbage collector's youngest generation,
# while a search or a check runs, or a map file is written or read: CPython's default is 700.  The engine's and
# the checker's memos hold millions of long-lived objects, and results come back as tens of thousands of leaves;
# each older-generation pass walks them all, and finds almost nothing (a 3-FPR map at eps 1/32 in one process:
# 1,057 objects in 8,302 passes).  That map with 2 workers, the two in turn (2026-12-25, 08:00-08:20): six runs
# with the default took 39.0-48.5 s, six with 100,000 31.3-41.1 s (a million: 30.2 and 30.7 s; 10,000: 33.6 and
# 34.2 s); the parent, unpickling the workers' leaves, spent 12.8-15.1 s of CPU against 5.8-8.5 s, the workers
# 68-86 s against 59-78 s.  The same leaves and peak memory.
COLLECT_AFTER = 100_000


def default_workers() -> int:
    """All the cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:   # not on Linux
        return os.cpu_count() or 1


class Serial:
    """The trivial executor: each task runs when submitted, in this process."""

    workers = 1

    def submit(self, fn, *args) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args))
        except BaseException as exc:          # delivered by result(), as a pool would
            fut.set_exception(exc)
        return fut

    def shutdown(self, cancel_futures: bool = False) -> None:
        pass


def _collect_rarely() -> tuple:
    """Let the collector's youngest generation wait for ``COLLECT_AFTER`` allocations (never fewer than it did), and
    return the threshold it had.  A pool worker starts so: it runs only this package's tasks, so it collects
    rarely for its whole life, its tasks' arguments and results (leaves) included."""
    old = gc.get_threshold()
    gc.set_threshold(max(COLLECT_AFTER, old[0]), *old[1:])
    return old


@contextmanager
def few_collections():
    """Run the cyclic garbage collector rarely inside the block (``COLLECT_AFTER``); restored on exit.

    Reference counting still frees everything at once; only cycles wait, a bounded number of objects.
    The threshold is the process's: blocks in two threads at once would restore it for each other (only
    speed would suffer).  Usable as a decorator too.
    """
    old = _collect_rarely()
    try:
        yield
    finally:
        gc.set_threshold(*old)


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes, forked where the platform allows.

    Fork lets the workers inherit the imported evaluators (and any memo the
    parent filled) instead of importing them again.
    """
    import multiprocessing as mp

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_collect_rarely)
    pool.workers = workers
    return pool


def dask_client(scheduler: str, workers: int | None = None):
    """A ``dask.distributed.Client``: ``"local"`` starts a LocalCluster of worker processes."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        raise RuntimeError("the Dask scheduler needs dask.distributed: pip install 'pcr-certify[dask]'") from exc
    if scheduler == "local":
        n = workers or default_workers()
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    client.workers = max(1, len(client.scheduler_info().get("workers", {})) or (workers or 1))
    return client


@contextmanager
def executor(workers: int = 1, scheduler: str | None = None):
    """The executor for ``workers`` processes (or a Dask ``scheduler``), shut down on exit."""
    if scheduler is not None:
        client = dask_client(scheduler, workers)
        try:
            yield client
        finally:
            cluster = getattr(client, "cluster", None)
            client.close()
            if cluster is not None:
                cluster.close()
        return
    pool = Serial() if workers <= 1 else process_pool(workers)
    try:
        yield pool
    finally:
        pool.shutdown(cancel_futures=True)


def as_completed(executor, futures):
    """Futures in the order they finish, for any of the executors above."""
    if hasattr(executor, "gather"):          # a dask.distributed.Client
        from dask.distributed import as_completed as dask_as_completed

        return dask_as_completed(list(futures))
    from concurrent.futures import as_completed as local_as_completed

    return local_as_completed(list(futures))
