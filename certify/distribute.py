"""Sharing a search out: independent subtrees on a process pool or a Dask cluster.

The search tree is cut breadth-first into a frontier of open nodes
(``Engine.frontier``); each node's subtree is then searched on its own
(``Engine.subtree``), anywhere.  A box's outcome depends only on the box and
on what its parent proved, so the leaves are the same whoever searches a
subtree and in whatever order they come back; sorted into tree order they
make the same map for any number of workers.  A subtree lost with its worker
is simply searched again.

The work unit is a subtree, not a box: a few dozen units per worker keep
the pool busy while the messages stay few.

Executors, all behind one ``submit(fn, *args) -> future`` interface:

* ``None``: in this process, one subtree after another;
* a ``concurrent.futures.ProcessPoolExecutor``;
* a ``dask.distributed.Client`` (see ``dask_client``).
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

from pcr_certify.symbolic.robot import Robot

from .box import Box
from .search import Engine, Leaf, Settings, tree_order

__all__ = ["Work", "plan", "search_subtree", "run_work", "local_pool", "dask_client", "default_workers"]

UNITS_PER_WORKER = 16


def default_workers() -> int:
    """All the cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:   # not on Linux
        return os.cpu_count() or 1


@dataclass
class Work:
    """The state of a run: what is done, what is still to search.  Picklable (checkpoints)."""

    robot: Robot
    settings: Settings
    root: Box
    leaves: list[Leaf]                       # leaves met while cutting the frontier
    nodes: list                              # the subtrees' roots, in tree order
    done: dict[int, tuple[list[Leaf], int]] = field(default_factory=dict)   # index -> (leaves, boxes)
    boxes: int = 0                           # boxes examined while cutting the frontier
    seconds: float = 0.0                     # search time spent by earlier sessions (resumed runs)

    @property
    def pending(self) -> list[int]:
        return [i for i in range(len(self.nodes)) if i not in self.done]

    def volume_done(self) -> float:
        """The fraction of X0 whose subtree is finished."""
        total = self.root.volume()
        vol = sum(lf.box.volume() for lf in self.leaves) + sum(self.nodes[i].box.volume() for i in self.done)
        return vol / total if total > 0 else 1.0


def plan(robot: Robot, settings: Settings, root: Box, workers: int = 1) -> Work:
    """Cut the search of ``root`` into subtrees: enough for ``workers`` to share evenly."""
    engine = Engine(robot, settings)
    engine.prepare(root)
    size = 1 if workers <= 1 else UNITS_PER_WORKER * workers
    leaves, nodes, boxes = engine.frontier(root, max(size, 16))
    return Work(robot, settings, root, leaves, nodes, boxes=boxes)


_ENGINES: dict = {}


def _engine(robot: Robot, settings: Settings, root: Box) -> Engine:
    """One engine per worker process and problem (the solvers hold only the robot's data)."""
    key = (robot, settings, root)
    if key not in _ENGINES:
        _ENGINES.clear()
        engine = Engine(robot, settings)
        engine.prepare(root)
        _ENGINES[key] = engine
    return _ENGINES[key]


def search_subtree(robot: Robot, settings: Settings, root: Box, node, deadline, max_boxes):
    """Worker side: the leaves of one subtree, the boxes examined, and why it stopped early."""
    engine = _engine(robot, settings, root)
    engine.stats.stopped_early = None
    leaves, boxes = engine.subtree(node, deadline, max_boxes)
    return leaves, boxes, engine.stats.stopped_early


def run_work(work: Work, executor=None, on_done=None, progress=None) -> tuple[list[Leaf], dict]:
    """Search every pending subtree of ``work`` and return all leaves (tree order) and run stats.

    ``on_done(work)`` is called after each subtree is recorded in ``work.done``
    (checkpoints); ``progress(work)`` likewise, for progress bars.  Budgets:
    ``time_limit`` is one deadline for all; ``max_boxes`` is shared out evenly
    among the subtrees still to search, so with a box budget the map depends
    on how the work was cut.
    """
    s = work.settings
    start = time.monotonic()
    deadline = None if s.time_limit is None else time.time() + max(0.0, s.time_limit - work.seconds)
    pending = work.pending
    share = None
    if s.max_boxes is not None:
        spent = work.boxes + sum(b for _, b in work.done.values())
        share = max(1, (s.max_boxes - spent) // max(1, len(pending)))
    stopped = None

    def record(i, result):
        nonlocal stopped
        leaves, boxes, why = result
        work.done[i] = (leaves, boxes)
        stopped = stopped or why
        if on_done is not None:
            on_done(work)
        if progress is not None:
            progress(work)

    if executor is None:
        for i in pending:
            record(i, search_subtree(work.robot, s, work.root, work.nodes[i], deadline, share))
    else:
        futures = {executor.submit(search_subtree, work.robot, s, work.root, work.nodes[i], deadline, share): i
                   for i in pending}
        for fut in _as_completed(executor, futures):
            record(futures[fut], fut.result())
    work.seconds += time.monotonic() - start
    leaves = list(work.leaves)
    boxes = work.boxes
    for i in range(len(work.nodes)):
        sub, b = work.done[i]
        leaves.extend(sub)
        boxes += b
    tree_order(leaves)
    return leaves, {"boxes": boxes, "leaves": len(leaves), "seconds": work.seconds,
                    "stopped_early": stopped}


def _as_completed(executor, futures):
    if hasattr(executor, "gather"):          # a dask.distributed.Client
        from dask.distributed import as_completed

        return as_completed(list(futures))
    from concurrent.futures import as_completed

    return as_completed(list(futures))


def local_pool(workers: int) -> ProcessPoolExecutor | None:
    """A process pool of ``workers`` (None for one: the search then runs in this process)."""
    if workers <= 1:
        return None
    import multiprocessing as mp

    # fork: the workers inherit the imported evaluators instead of importing them again
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    return ProcessPoolExecutor(workers, mp_context=ctx)


def dask_client(scheduler: str, workers: int | None = None):
    """A ``dask.distributed.Client``: ``"local"`` starts a LocalCluster of worker processes."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        raise RuntimeError("the Dask scheduler needs dask.distributed: pip install 'pcr-certify[dask]'") from exc
    if scheduler == "local":
        cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=True,
                               dashboard_address=None)
        return Client(cluster)
    return Client(scheduler)
