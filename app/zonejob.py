"""Zones to a tolerance: the largest singularity-free zone about a pose, bracketed until upper / lower - 1 <= tol.

A map's zones are as sharp as its grid.  This job asks the question
directly: it grows the home aspect (``certify.homesearch``), reads the
zone off the result (``regions.zones``: the lower bound from the aspect's
leaves, the upper bound from Arb-proven witnesses), and grows it again
with a resolution a few times finer than the bracket, cutting only boxes
that meet the zone of the last upper bound (shrunk by tol / 2: nothing
beyond it can pull the lower bound further under the upper bound than
that), until the bracket is within ``tol``.  The rounds share one search
tree: each goes on from the last one's tiles, so a round costs only what
its finer resolution adds, not a new search of the zone's box from a
coarse tiling.  The search box:

* ``disc``: the disc of radius r about the centre in (x, y), at its
  orientation; a thin slab in phi (``SLAB`` wide), so the search is planar;
* ``box``: centre +- s * ratios in (x, y, phi) (ratios default: the first
  search box's half widths);
* ``orientation``: the orientations about the centre's at its position; a
  thin column in (x, y).

Every round's claims are proven as in any map (the last round's map is the
certificate behind the lower bound); floats only choose where to cut and
which poses to try as witnesses.  The last map and the zone with its
certificate are what ``regions.zonecheck`` re-checks.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from fractions import Fraction

from pcr_certify import __version__
from pcr_certify.certify.box import SPLIT_RATIO, Box
from pcr_certify.certify.engine import ENGINE_VERSION, MapSpec
from pcr_certify.certify.homesearch import HomeSearch
from pcr_certify.certify.interval import double_below
from pcr_certify.certify.legzone import box_through_legs, disc_through_legs, legs_route
from pcr_certify.certify.parallel import executor
from pcr_certify.regions.aspect import home_aspect
from pcr_certify.regions.mapfile import RegionMap, make_map
from pcr_certify.regions.verify import CheckerSpec
from pcr_certify.regions.zones import Zone, legs_zone, zone_about
from pcr_certify.symbolic.postures import home_postures, leg_roots

from .jobs import run_settings

__all__ = ["KINDS", "SLAB", "ZoneRound", "ZoneRun", "zone_robot", "certify_zone"]

KINDS = ("disc", "box", "orientation")
SLAB = 1e-9          # half width of the search box on the axes a disc or an orientation zone does not span
REFINE = 6           # each round's resolution: the last bracket (upper - lower) over this
COARSEST = 1 / 8     # the first round's resolution: this fraction of the search box
LEGS_FIRST = 1 / 4   # where the legs' route will take over after it, the first round need only prove the centre
TARGET = 0.5         # a round resolves the zone of size upper / (1 + TARGET * tol), the last upper bound's


@dataclass
class ZoneRound:
    lower: float
    upper: float | None
    leaves: int
    boxes: int
    seconds: float
    box: Box                            # where the round cut boxes: the bounding box of the zone it resolved


@dataclass
class ZoneRun:
    zone: Zone
    map: RegionMap                      # the last round's map: its home aspect proves ``zone.lower``
    robot: object                       # the robot with its home moved to the centre, in the chosen mode
    rounds: list[ZoneRound] = field(default_factory=list)
    tol: float = 0.0
    reached: bool = False               # upper / lower - 1 <= tol (or no singularity exists in the box)
    ratios: tuple | None = None

    @property
    def seconds(self) -> float:
        return sum(r.seconds for r in self.rounds)


def zone_robot(robot, centre=None, postures=None):
    """The robot with its home at ``centre`` (default: its home) in the working mode ``postures`` (indices
    into each leg's roots at the centre, as ``ik`` lists them; default: the home rule of the conventions)."""
    if centre is None:
        centre, curvatures = robot.home_pose, robot.home_curvatures
    else:
        centre, curvatures = tuple(float(v) for v in centre), None
    if postures is not None:
        roots = [leg_roots(leg, centre) for leg in robot.legs]
        for i, (r, j) in enumerate(zip(roots, postures)):
            if not 0 <= j < len(r):
                raise ValueError(f"--postures {','.join(map(str, postures))}: expected indices below the number "
                                 f"of postures of each leg at the centre (leg {i + 1} has {len(r)})")
        curvatures = tuple(r[j] for r, j in zip(roots, postures))
    moved = replace(robot, home_pose=centre, home_curvatures=curvatures)
    chosen = home_postures(moved)
    if chosen is None:
        raise ValueError(f"--pose {' '.join(map(repr, centre))}: expected a centre where every leg of "
                         f"{robot.design_name} closes")
    return replace(moved, home_curvatures=tuple(leg_roots(leg, centre)[j] for leg, j in zip(moved.legs, chosen)))


def _search_box(kind: str, start: Box, centre, reach, ratios) -> Box:
    """The box searched: the zone of size ``reach`` (None: all of ``start``) about the centre, within ``start``."""
    x0, y0, phi0 = centre
    if kind == "disc":
        half = (reach, reach, SLAB)
    elif kind == "orientation":
        half = (SLAB, SLAB, reach)
    else:
        half = tuple(None if reach is None else reach * r for r in ratios)
    lo, hi = [], []
    for a, (c, h) in enumerate(zip(centre, half)):
        a_lo, a_hi = start.lo[a], start.hi[a]
        if h is not None:
            # a hair wider than the zone, so that the zone's own edge is inside the box
            h = h * (1 + 1e-6) + 1e-15
            a_lo, a_hi = max(a_lo, c - h), min(a_hi, c + h)
        lo.append(a_lo)
        hi.append(a_hi)
    return Box(tuple(lo), tuple(hi))


def _eps(kind: str, box: Box, gap: float | None, ratios, coarsest: float = COARSEST) -> tuple[float, float, float]:
    """The round's resolution; the axes a disc or an orientation zone does not span are never cut."""
    w = box.widths
    if gap is None:
        coarse = tuple(v * coarsest for v in w)
        if kind == "disc":
            return (coarse[0], coarse[1], w[2])
        if kind == "orientation":
            return (w[0], w[1], coarse[2])
        return coarse
    step = gap / REFINE
    if kind == "disc":
        return (step, step, w[2])
    if kind == "orientation":
        return (w[0], w[1], step)
    return tuple(step * r for r in ratios)


def _relevant(kind: str, centre, reach, ratios):
    """Steering only: does a box meet the zone of size ``reach``?  (Cutting elsewhere adds nothing.)"""
    if reach is None:
        return None
    x0, y0, phi0 = centre

    def gap(box: Box, a: int, c: float) -> float:
        return max(0.0, box.lo[a] - c, c - box.hi[a])

    if kind == "disc":
        return lambda b: math.hypot(gap(b, 0, x0), gap(b, 1, y0)) <= reach * (1 + 1e-9)
    if kind == "orientation":
        return lambda b: gap(b, 2, phi0) <= reach * (1 + 1e-9)
    return lambda b: max(gap(b, a, c) / r for a, (c, r) in enumerate(zip(centre, ratios))) <= reach * (1 + 1e-9)


def certify_zone(robot, kind: str = "disc", tol: float = 1e-4, centre=None, postures=None, box: Box | None = None,
                 ratios=None, precision: int = 53, max_rounds: int = 12, progress=None,
                 through_legs: bool = True, workers: int = 1) -> ZoneRun:
    """Bracket the zone of ``kind`` about ``centre`` in the mode ``postures`` to ``tol`` (see the module docstring).

    ``box``: where to look (default: the robot's workspace); the zone is also limited by its edge.
    ``progress(round)`` is called after each round.  Stops after ``max_rounds`` with ``reached`` False.
    ``through_legs``: try a disc through the legs' own coordinates after the first round (False: the map
    search alone, as for the designs and robots that route does not handle).  ``workers``: processes sharing
    each round's boxes (the same zone for any number of them).
    """
    if kind not in KINDS:
        raise ValueError(f"--kind {kind}: expected one of {', '.join(KINDS)}")
    moved = zone_robot(robot, centre, postures)
    start = box if box is not None else Box(*zip(*robot.workspace))
    if not start.contains(moved.home_pose):
        raise ValueError(f"the centre {list(moved.home_pose)} lies outside the box searched")
    if kind == "box":
        ratios = tuple(ratios) if ratios is not None else tuple(w / 2 for w in start.widths)
    run = ZoneRun(None, None, moved, tol=tol, ratios=ratios)
    root = _search_box(kind, start, moved.home_pose, None, ratios)
    # one tree for every round: each goes on from the last one's tiles, finer and only where the zone is
    with executor(workers) as ex:
        search = HomeSearch(root, moved.home_pose, moved.home_curvatures, executor=ex)
        reach = gap = None
        # the first round's map proves the centre regular in its mode: the certificate the legs' route builds on
        legs_first = through_legs and kind in ("disc", "box") and legs_route(moved, kind)
        coarsest = LEGS_FIRST if legs_first else COARSEST
        # where the legs' route takes over, the first round need only prove the centre regular in its mode; should
        # the route then find nothing, the round is grown into a map of the aspect like any other (the few leaves
        # about the centre prove only a tiny zone: a next round resolved to it would cut a hundred times finer)
        home_only, legs_tried, pending = legs_first, False, None
        while len(run.rounds) < max_rounds:          # each pass adds a round but for two once-only retries below
            began, before = pending or (time.monotonic(), search.examined)
            pending = None
            eps = _eps(kind, root, gap, ratios, coarsest)
            settings = run_settings(root, eps, None, precision, scope="home")
            spec = MapSpec(moved, settings, root, CheckerSpec(moved, root, None, False, SPLIT_RATIO))
            # a box beyond the zone of size target cannot pull the lower bound under it, and target is within
            # tol / 2 of the upper bound: cutting it could only sharpen a bracket that is already good enough
            target = None if reach is None else reach / (1 + TARGET * tol)
            # the walls within the last upper bound are still proven at the finest boxes: the next bound is there
            leaves = search.grow(spec.build(), eps, relevant=_relevant(kind, moved.home_pose, target, ratios),
                                 refined=_relevant(kind, moved.home_pose, reach, ratios), home_only=home_only)
            boxes = search.examined - before
            aspect = home_aspect(moved, leaves, root)
            zone = None if aspect is None else zone_about(kind, moved, aspect, leaves, root, precision, ratios)
            seconds = time.monotonic() - began
            stats = {"boxes": search.examined, "leaves": len(leaves), "seconds": round(seconds, 3), "stopped_early": None}
            m = make_map(moved, root, settings, leaves, stats, __version__, ENGINE_VERSION)
            if zone is None and coarsest != COARSEST and not run.rounds:
                coarsest, pending = COARSEST, (began, before)     # too coarse to prove the centre: the usual first round
                continue
            if zone is None:
                raise ValueError(f"{robot.design_name}: the mode is not proven regular at the centre "
                                 f"{list(moved.home_pose)} (a singularity there, or too close to tell)")
            if kind in ("disc", "box") and through_legs and not legs_tried:
                legs_tried = True
                # the legs' own coordinates see a disc (a box, for the designs with one leg coordinate) as one
                # interval each: where they reach the bracket, no pose boxes along the wall are needed
                # (``certify.legzone``); the first round's map stays the certificate that the centre is regular
                found = disc_through_legs(moved, moved.home_pose, moved.home_curvatures,
                                          _edge_reach(kind, start, moved.home_pose, ratios), start, tol, precision) \
                    if kind == "disc" else \
                    box_through_legs(moved, moved.home_pose, moved.home_curvatures, ratios,
                                     _edge_reach(kind, start, moved.home_pose, ratios), start, tol, precision)
                if found is not None and found[0].radius > zone.lower:
                    zone = legs_zone(*found, moved.home_pose)
                elif home_only:
                    home_only, pending = False, (began, before)      # the same round, grown on from its tiles
                    continue
            home_only = False
            run.zone, run.map = zone, m
            run.rounds.append(ZoneRound(zone.lower, zone.upper, len(leaves), boxes, seconds,
                                        _search_box(kind, root, moved.home_pose, target, ratios)))
            if progress is not None:
                progress(run.rounds[-1])
            if boxes == 0 and len(run.rounds) > 1:
                break                         # nothing was left to cut where the zone is: a finer round changes nothing
            if zone.upper is None:
                # no singular pose proven in the box: done if the lower bound is the box's edge, else look closer
                if reach is None and zone.lower >= _edge_reach(kind, start, moved.home_pose, ratios) * (1 - 1e-12):
                    run.reached = True
                    break
                gap = (zone.lower if gap is None else gap) / 2
                continue
            if zone.lower > 0 and zone.upper / zone.lower - 1 <= tol:
                run.reached = True
                break
            if zone.lower >= _edge_reach(kind, start, moved.home_pose, ratios) * (1 - 1e-12):
                # free up to the box's edge: the zone is as large as the box allows, and a singular pose beyond
                # it (the upper bound) cannot make it larger, however sharp
                run.reached = True
                break
            if zone.lower_certificate is not None:
                break             # the legs' route gives its bracket at once; the map search would start afresh
            reach, gap = zone.upper, zone.upper - zone.lower
    return run


def _cap(box: Box, centre, ratios) -> float:
    """The largest double s with the zone centre +- s * ratios inside the box, exactly (rationals).

    ``ratios`` maps each axis the zone spans to its ratio: a disc {0: 1, 1: 1}, an orientation range {2: 1},
    a box its three ratios.
    """
    return double_below(min((min(Fraction(centre[a]) - Fraction(box.lo[a]), Fraction(box.hi[a]) - Fraction(centre[a]))
                             / Fraction(r)) for a, r in ratios.items()))


def _edge_reach(kind: str, box: Box, centre, ratios) -> float:
    """The size at which the zone about the centre meets the edge of the box."""
    spans = {"disc": {0: 1.0, 1: 1.0}, "orientation": {2: 1.0}}.get(kind) or dict(enumerate(ratios))
    return _cap(box, centre, spans)
