"""Certification jobs: a robot in, a region map document out (what ``pcr-certify run`` does)."""

from __future__ import annotations

import signal
import threading
import time
from contextlib import contextmanager

from pcr_certify import __version__
from pcr_certify.certify.box import Box
from pcr_certify.certify.data import Settings
from pcr_certify.certify.distribute import dask_client, local_pool, plan, run_work
from pcr_certify.certify.search import ENGINE_VERSION, Engine
from pcr_certify.regions.checkpoint import load_checkpoint, save_checkpoint
from pcr_certify.regions.mapfile import map_document

DEFAULT_EPS_FRACTION = 1 / 32   # the default resolution: this fraction of X0 on each axis
CHECKPOINT_SECONDS = 5.0        # at most this much finished work is lost to a hard kill (plus running subtrees)


def default_eps(box: Box, fraction: float = DEFAULT_EPS_FRACTION) -> tuple[float, float, float]:
    return tuple(w * fraction for w in box.widths)


def run_settings(root: Box, eps=None, postures=None, precision: int = 53, max_boxes=None, time_limit=None,
                 type2_only: bool = False) -> Settings:
    return Settings(eps=tuple(eps) if eps is not None else default_eps(root), precision=precision,
                    postures=None if postures is None else frozenset(tuple(p) for p in postures),
                    max_boxes=max_boxes, time_limit=time_limit, type2_only=type2_only)


def certify_robot(robot, box: Box | None = None, eps=None, postures=None, precision: int = 53,
                  max_boxes=None, time_limit=None, type2_only: bool = False, workers: int = 1,
                  scheduler: str | None = None, checkpoint=None, resume: bool = False, progress=None,
                  checkpoint_every: float = CHECKPOINT_SECONDS):
    """Run the engine over ``box`` (default: the robot's workspace); return (document, leaves, stats).

    ``workers`` processes share the subtrees (or ``scheduler``: a Dask
    address, or ``"local"``); the map is the same for any number of them.
    With ``checkpoint`` (a path) the finished work is saved there every few
    seconds and on SIGINT/SIGTERM; ``resume`` continues from it (or starts
    afresh when there is none yet).
    """
    root = box if box is not None else Box(*zip(*robot.workspace))
    settings = run_settings(root, eps, postures, precision, max_boxes, time_limit, type2_only)
    if type2_only:
        engine = Engine(robot, settings)
        leaves = engine.run(root, workers=workers)
        stats = {"boxes": engine.stats.boxes, "seconds": engine.stats.seconds, "stopped_early": None}
    else:
        work = load_checkpoint(checkpoint, robot, settings, root) if resume else None
        with _executor(workers, scheduler) as executor:
            saver = _Saver(checkpoint, checkpoint_every)
            if work is None:
                work = plan(robot, settings, root, 0 if executor is None else workers)
                saver(work, force=True)
            with saver.on_signals(work):
                leaves, stats = run_work(work, executor, on_done=saver, progress=progress)
    doc = map_document(robot, root, settings, leaves, stats, __version__, ENGINE_VERSION)
    return doc, leaves, stats


def certify_to_file(robot, out, npz=None, **options):
    """``certify_robot``, then the map written atomically to ``out``; the checkpoint is removed after."""
    from pcr_certify.regions.checkpoint import checkpoint_path
    from pcr_certify.regions.mapfile import write_map, write_npz

    checkpoint = checkpoint_path(out)
    doc, leaves, stats = certify_robot(robot, checkpoint=checkpoint, **options)
    write_map(out, doc)
    if npz:
        write_npz(npz, leaves)
    checkpoint.unlink(missing_ok=True)
    return doc, leaves, stats


@contextmanager
def _executor(workers: int, scheduler: str | None):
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
    pool = local_pool(workers)
    try:
        yield pool
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)


class _Saver:
    """Writes the checkpoint at most every CHECKPOINT_SECONDS, and once more when interrupted."""

    def __init__(self, path, every: float = CHECKPOINT_SECONDS):
        self.path = path
        self.every = every
        self.last = time.monotonic()

    def __call__(self, work, force: bool = False) -> None:
        if self.path is None:
            return
        now = time.monotonic()
        if force or now - self.last >= self.every:
            save_checkpoint(self.path, work)
            self.last = now

    @contextmanager
    def on_signals(self, work):
        """SIGTERM becomes KeyboardInterrupt; either saves the checkpoint before the run ends."""
        def terminate(signum, frame):
            raise KeyboardInterrupt

        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGTERM, terminate) if self.path is not None and main else None
        try:
            yield
        except KeyboardInterrupt:
            self(work, force=True)
            raise
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
