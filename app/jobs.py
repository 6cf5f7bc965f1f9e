"""Certification jobs: a robot in, a region map out (what ``pcr-certify run`` does), wired from the layers.

The engine (``certify.engine``) is handed the independent checker
(``regions.verify``) so that what it writes is what ``verify`` accepts; the
paver (``certify.paver``) shares the search out on an executor
(``certify.parallel``); checkpoints are partial maps (``regions.checkpoint``).
"""

from __future__ import annotations

import signal
import threading
import time
from contextlib import contextmanager
from fractions import Fraction

from pcr_certify import __version__
from pcr_certify.certify.box import SPLIT_RATIO, Box
from pcr_certify.certify.data import Settings
from pcr_certify.certify.engine import ENGINE_VERSION, MapSpec
from pcr_certify.certify.parallel import executor
from pcr_certify.certify.paver import Subtree, pave, tree_order
from pcr_certify.regions.checkpoint import CheckpointError, checkpoint_path, load_checkpoint, save_checkpoint
from pcr_certify.regions.mapfile import RegionMap, make_map, write_map
from pcr_certify.regions.verify import CheckerSpec

__all__ = ["DEFAULT_EPS_FRACTION", "default_eps", "run_settings", "certify_robot", "certify_to_file"]

DEFAULT_EPS_FRACTION = 1 / 32   # the default resolution: this fraction of X0 on each axis
CHECKPOINT_SECONDS = 5.0        # at most this much finished work is lost to a hard kill (plus running subtrees),
SAVE_SHARE = 20                 # or SAVE_SHARE times the last save's duration, if longer


def default_eps(box: Box, fraction: float = DEFAULT_EPS_FRACTION) -> tuple[float, float, float]:
    return tuple(w * fraction for w in box.widths)


def run_settings(root: Box, eps=None, postures=None, precision: int = 53, max_boxes=None, time_limit=None,
                 type2_only: bool = False, escalate: bool = True, scope: str = "all") -> Settings:
    return Settings(eps=tuple(eps) if eps is not None else default_eps(root), precision=precision,
                    postures=None if postures is None else frozenset(tuple(p) for p in postures),
                    max_boxes=max_boxes, time_limit=time_limit, type2_only=type2_only, escalate=escalate,
                    scope=scope)


def certify_robot(robot, box: Box | None = None, eps=None, postures=None, precision: int = 53,
                  max_boxes=None, time_limit=None, type2_only: bool = False, workers: int = 1,
                  scheduler: str | None = None, checkpoint=None, resume: bool = False, progress=None,
                  checkpoint_every: float = CHECKPOINT_SECONDS, validate: bool = True,
                  escalate: bool = True, scope: str = "all") -> tuple[RegionMap, dict]:
    """Certify ``box`` (default: the robot's workspace): the map in memory, and the run's figures.

    ``workers`` processes share the subtrees (or ``scheduler``: a Dask
    address, or ``"local"``); the map is the same for any number of them.
    With ``checkpoint`` (a path) the finished work is saved there every few
    seconds and on SIGINT/SIGTERM as a partial map; ``resume`` continues from
    it (or starts afresh when there is none).  ``validate``: the engine runs
    the checker on every leaf before it is written (off only for tests of the
    engine itself).  ``scope="home"``: resolve only the home aspect's edge to
    eps (``certify.homesearch``), every other leaf as coarse as it can be.
    """
    root = box if box is not None else Box(*zip(*robot.workspace))
    settings = run_settings(root, eps, postures, precision, max_boxes, time_limit, type2_only, escalate, scope)
    checker = CheckerSpec(robot, root, settings.postures, type2_only, SPLIT_RATIO) if validate else None
    spec = MapSpec(robot, settings, root, checker)
    if scope == "home":
        return _home_scope(robot, root, settings, spec, workers, scheduler)
    saved = load_checkpoint(checkpoint, robot, settings, root, ENGINE_VERSION) if resume and checkpoint is not None \
        else None
    done, seconds_before = {}, 0.0
    expect = None
    if saved is not None:
        frontier, finished, _ = saved
        done = {i: Subtree(None, leaves, boxes) for i, (leaves, boxes) in finished.items()}

        def expect(paths):
            if paths != frontier:
                raise CheckpointError(f"{checkpoint}: partial.frontier: expected the frontier this run cuts "
                                      "(the checkpoint was written by another version of the engine)")
    saver = _Saver(checkpoint, checkpoint_every, robot, root, settings, progress)
    start = time.monotonic()
    with executor(workers, scheduler) as ex, saver.on_signals():
        paving = pave(spec, root, settings.eps, executor=ex, time_limit=time_limit, max_boxes=max_boxes,
                      done=done, on_subtree=saver, expect_frontier=expect)
    stats = {"boxes": paving.boxes, "leaves": len(paving.leaves),
             "seconds": round(seconds_before + time.monotonic() - start, 3), "stopped_early": paving.stopped_early,
             "resumed_subtrees": len(done), "subtrees": len(paving.subtrees)}
    m = make_map(robot, root, settings, paving.leaves,
                 {k: stats[k] for k in ("boxes", "leaves", "seconds", "stopped_early")}, __version__, ENGINE_VERSION)
    return m, stats


def _home_scope(robot, root: Box, settings: Settings, spec: MapSpec, workers: int = 1,
                scheduler: str | None = None) -> tuple[RegionMap, dict]:
    """The home aspect grown to eps, each wave of its boxes shared by ``workers`` processes (or ``scheduler``)."""
    from pcr_certify.certify.homesearch import grow_home_aspect
    from pcr_certify.symbolic.postures import home_postures, leg_roots

    start = time.monotonic()
    chosen = home_postures(robot)
    if chosen is None:
        raise ValueError(f"{robot.design_name}: no home posture (a leg does not close at the home pose)")
    curvatures = [leg_roots(leg, robot.home_pose)[j] for leg, j in zip(robot.legs, chosen)]
    with executor(workers, scheduler) as ex:
        leaves, boxes = grow_home_aspect(spec.build(), root, settings.eps, robot.home_pose, curvatures, executor=ex)
    stats = {"boxes": boxes, "leaves": len(leaves), "seconds": round(time.monotonic() - start, 3),
             "stopped_early": None, "resumed_subtrees": 0, "subtrees": 1}
    m = make_map(robot, root, settings, leaves, {k: stats[k] for k in ("boxes", "leaves", "seconds", "stopped_early")},
                 __version__, ENGINE_VERSION)
    return m, stats


def certify_to_file(robot, out, npz=None, **options) -> tuple[RegionMap, dict]:
    """``certify_robot``, then the map written atomically to ``out`` (and ``npz``); the checkpoint is removed after."""
    checkpoint = checkpoint_path(out)
    m, stats = certify_robot(robot, checkpoint=checkpoint, **options)
    m.path = str(out)
    write_map(out, m)
    if npz:
        write_map(npz, m)
    checkpoint.unlink(missing_ok=True)
    return m, stats


class _Saver:
    """After each subtree: progress, and at most every few seconds (and when interrupted) the checkpoint."""

    def __init__(self, path, every: float, robot, root: Box, settings: Settings, progress=None):
        self.path, self.every = path, every
        self.robot, self.root, self.settings = robot, root, settings
        self.progress = progress
        self.last = time.monotonic()
        self.paving = None

    def __call__(self, paving, force: bool = False) -> None:
        self.paving = paving
        if self.progress is not None:
            self.progress(_Progress(paving, self.root))
        if self.path is None:
            return
        now = time.monotonic()
        if force or now - self.last >= self.every:
            self.save()
            self.last = time.monotonic()
            # a save writes every finished leaf again: space them so that saving stays within
            # 1/SAVE_SHARE of the run (a 10^4-leaf map takes seconds to write)
            self.every = max(self.every, SAVE_SHARE * (self.last - now))

    def save(self) -> None:
        p = self.paving
        if p is None or self.path is None:
            return
        finished = [(i, st) for i, st in enumerate(p.subtrees) if st.leaves is not None]
        leaves = list(p.leaves) + [lf for _, st in finished for lf in st.leaves]
        partial = {"frontier": [st.node.box.path for st in p.subtrees], "done": [[i, st.boxes] for i, st in finished]}
        m = make_map(self.robot, self.root, self.settings, tree_order(leaves),
                     {"boxes": p.boxes, "leaves": len(leaves), "seconds": None, "stopped_early": None},
                     __version__, ENGINE_VERSION, partial=partial)
        save_checkpoint(self.path, m)

    @contextmanager
    def on_signals(self):
        """SIGTERM becomes KeyboardInterrupt; either saves the checkpoint before the run ends."""
        def terminate(signum, frame):
            raise KeyboardInterrupt

        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGTERM, terminate) if self.path is not None and main else None
        try:
            yield
        except KeyboardInterrupt:
            self.save()
            raise
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)


class _Progress:
    """What a progress bar shows of a running paving: the fraction of X0 finished, subtrees and boxes."""

    def __init__(self, paving, root: Box):
        self.paving = paving
        self.root = root

    @property
    def done(self) -> int:
        return sum(st.leaves is not None for st in self.paving.subtrees)

    @property
    def total(self) -> int:
        return len(self.paving.subtrees)

    @property
    def boxes(self) -> int:
        return self.paving.boxes + sum(st.boxes for st in self.paving.subtrees if st.leaves is not None)

    def volume_done(self) -> float:
        total = self.root.volume()
        vol = sum((lf.box.volume() for lf in self.paving.leaves), Fraction(0))
        vol += sum((lf.box.volume() for st in self.paving.subtrees if st.leaves is not None for lf in st.leaves),
                   Fraction(0))
        return float(vol / total) if total > 0 else 1.0
