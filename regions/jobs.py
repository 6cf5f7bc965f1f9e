"""Certification jobs: a robot in, a region map document out (what ``pcr-certify run`` does)."""

from __future__ import annotations

from certify.box import Box
from certify.search import ENGINE_VERSION, Engine, Settings
from pcr_certify import __version__

from .mapfile import map_document

DEFAULT_EPS_FRACTION = 1 / 32   # the default resolution: this fraction of X0 on each axis


def default_eps(box: Box, fraction: float = DEFAULT_EPS_FRACTION) -> tuple[float, float, float]:
    return tuple(w * fraction for w in box.widths)


def certify_robot(robot, box: Box | None = None, eps=None, postures=None, precision: int = 53,
                  max_boxes=None, time_limit=None, progress=None, type2_only: bool = False):
    """Run the engine over ``box`` (default: the robot's workspace) and build the map document."""
    root = box if box is not None else Box(*zip(*robot.workspace))
    settings = Settings(eps=tuple(eps) if eps is not None else default_eps(root), precision=precision,
                        postures=None if postures is None else frozenset(tuple(p) for p in postures),
                        max_boxes=max_boxes, time_limit=time_limit, type2_only=type2_only)
    engine = Engine(robot, settings)
    leaves = engine.run(root, progress)
    doc = map_document(robot, root, settings, leaves, engine.stats, __version__, ENGINE_VERSION)
    return doc, leaves, engine
