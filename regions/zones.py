"""Maximal singularity-free zones around home, certified from below and from above.

Three families of nested closed convex zones ``Z(s)`` about the home pose h:

* ``disc``: the disc of radius s in (x, y) at the home orientation;
* ``box``: the box h +- s * ratios in (x, y, phi) (ratios default: X0's half widths);
* ``orientation``: the orientations phi in [phi0 - s_minus, phi0 + s_plus] at the home position.

**Lower bound** (every pose of Z(s_lo) is regular in the home mode): s_lo is
the least s at which Z(s) meets a leaf outside the home aspect or on one of
its seams (``Aspect.seams``: where two fronts of the aspect met holding
different roots, the mode is not one all through), or leaves X0.  For s
below it, Z(s) lies in the aspect's leaves, and at s_lo too (the union of
closed leaves is closed).  Computed in exact rationals, rounded down to a
double.

**Upper bound** (Z(s_hi) holds a proven singular pose of the home mode),
from either kind of wall across the aspect's boundary, both inside one zone
Z(s), which is convex, so the segment between them is inside too:

* type II: two poses of a leaf where the followed mode is ``type2`` (or
  undecided on posture cells alone, ``type2_walls``), with det J proven of
  opposite signs along the continued postures; det J vanishes between them;
* type I: a pose on the face shared with the aspect and a pose of the
  leaf where the cell the followed posture runs into (a fold, or any cell
  with proven signed ends) is proven root-free; the posture folds between
  them (``fold_walls`` gives the argument).

Neither needs the leaf to have proven the singularity itself, so a zone
search leaves the walls beyond what its bound needs unproven.

s_hi is the least such s, rounded up.
The poses are chosen by floats and proven with Arb
(``certify.points.det_sign_at``); they are reported, so anyone can
re-check them.  Where no such pair is found, the upper bound is None.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from itertools import product

import numpy as np
from pcr_certify.certify.box import Box
from pcr_certify.certify.data import Cell, Leaf, end_sign, open_cells
from pcr_certify.certify.interval import double_above as _up
from pcr_certify.certify.interval import double_below as _down
from pcr_certify.certify.interval import sqrt_bounds

from .aspect import Aspect, continued_cell

__all__ = ["Zone", "legs_zone", "size", "OFF_ZONE", "disc_zone", "box_zone", "orientation_zone", "zone_about", "zones",
           "fold_walls",
           "type2_walls"]

GRID = 5     # candidate witness poses per axis inside a boundary leaf
FAILURES_PER_WALL = 2    # unsettled root counts after which a fold wall's farther candidates are not tried


@dataclass
class Zone:
    kind: str
    lower: float                        # proven: every pose of Z(lower) is regular in the home mode
    upper: float | None                 # proven: Z(upper) holds a singular pose of it (None: none found)
    witness: tuple | None = None        # the two poses of opposite det J sign behind ``upper``
    detail: dict = field(default_factory=dict)
    certificate: dict | None = None     # what proves ``upper``, for the zone checker (``regions.zonecheck``)
    lower_certificate: object = None    # a disc proven through the legs (``certify.legzone.LegDisc``), or None:
                                        # the map's home aspect proves ``lower``

    def as_json(self) -> dict:
        return {"kind": self.kind, "lower": self.lower, "upper": self.upper,
                "witness": None if self.witness is None else [list(p) for p in self.witness], **self.detail}


def legs_zone(zone, wall, centre) -> Zone:
    """A zone proven through the legs' own coordinates (``certify.legzone``): its two certificates.

    ``zone`` is a ``LegDisc`` (a disc or a box); ``wall`` a ``LegFold`` (type I) or a ``LegSegment`` (type II).
    """
    detail = {"lower_from": "legs", "tiles": len(zone.tiles), "links": [len(c) for c in zone.chains]}
    if zone.kind == "box":
        detail["ratios"] = list(zone.ratios)
    if hasattr(wall, "fold"):
        witness = (wall.approach, wall.count.pose) if wall.approach else (wall.count.pose,)
        return Zone(zone.kind, zone.radius, wall.radius, witness,
                    {"upper_from": "type1", **detail, "fold_leg": wall.leg + 1}, {"kind": "leg-fold", "fold": wall}, zone)
    # det J has the tiles' sign at the centre and the other at the pose: it vanishes on the segment between
    return Zone(zone.kind, zone.radius, wall.radius, (tuple(centre), wall.pose),
                {"upper_from": "type2", **detail}, {"kind": "leg-type2", "segment": wall}, zone)


OFF_ZONE = Fraction(10) ** 30      # the size of a pose no zone of its kind holds (off a disc's plane, an orientation's line)


def size(kind: str, pose, centre, ratios=None) -> Fraction:
    """The least size of the zone of this kind about ``centre`` holding ``pose``, exactly, or OFF_ZONE.

    A disc's radius (the least double >= it: a square root), a box's scale max |p_a - c_a| / ratios_a,
    an orientation zone's |phi - phi0|.  The one formula behind every upper bound and its check.
    """
    d = [Fraction(p) - Fraction(c) for p, c in zip(pose, centre)]
    if kind == "disc":
        return OFF_ZONE if d[2] != 0 else Fraction(sqrt_bounds(d[0] ** 2 + d[1] ** 2)[1])
    if kind == "orientation":
        return OFF_ZONE if d[0] != 0 or d[1] != 0 else abs(d[2])
    return max(abs(d[a]) / Fraction(ratios[a]) for a in range(3))


def size_float(kind: str, pose, centre, ratios=None) -> float:
    """``size`` in floats, to order candidates (steering only)."""
    d = [p - c for p, c in zip(pose, centre)]
    if kind == "disc":
        return math.inf if d[2] != 0 else math.hypot(d[0], d[1])
    if kind == "orientation":
        return math.inf if d[0] != 0 or d[1] != 0 else abs(d[2])
    return max(abs(d[a]) / ratios[a] for a in range(3))


def _reach(kind: str, centre, ratios=None):
    """reach(q, p, exact=True): the least size of a zone holding both poses, rounded up to a double."""
    def reach(q, p, exact=True):
        if not exact:
            return max(size_float(kind, v, centre, ratios) for v in (q, p))
        return _up(max(size(kind, v, centre, ratios) for v in (q, p)))
    return reach


def _gap(lo: float, hi: float, h: float) -> Fraction:
    """Distance from h to the closed interval [lo, hi], exactly."""
    return max(Fraction(0), Fraction(lo) - Fraction(h), Fraction(h) - Fraction(hi))


class _Witnesses:
    """Arb proofs of det J's sign at poses of boundary leaves, along the followed mode's postures."""

    def __init__(self, robot, leaves: list[Leaf], precision: int):
        # the proofs at single poses: only the upper bounds need them
        from pcr_certify.certify import points

        self.points = points
        self.robot = robot
        self.leaves = leaves
        self.bits = precision

    def cells(self, n: int, postures) -> list:
        lf = self.leaves[n]
        if postures is None:
            return [None] * 3
        return [open_cells(lf.legs[i])[j] for i, j in enumerate(postures)]

    def pair(self, n: int, postures, candidates) -> tuple | None:
        """Point proofs (``PointProof``) at two of the candidate poses, det J > 0 and < 0, or None."""
        cells = self.cells(n, postures)
        values = []
        for p in candidates:
            try:
                values.append((self.points.float_det_at(self.robot, cells, p), p))
            except (ValueError, ZeroDivisionError, FloatingPointError):
                continue
        if not values:
            return None
        hi, lo = max(values), min(values)
        if not hi[0] > 0 > lo[0]:
            return None
        plus = self.points.det_point_proof(self.robot, cells, hi[1], self.bits)
        minus = self.points.det_point_proof(self.robot, cells, lo[1], self.bits)
        if plus is not None and minus is not None and plus.sign == 1 and minus.sign == -1:
            return plus, minus
        return None

    def float_free(self, leg: int, cell: Cell, poses) -> dict:
        """pose -> whether floats see g of the leg keep one sign over the cell there (steering: is a root
        count worth it?), for many poses in one evaluation."""
        from pcr_certify.symbolic.numeric import NUMPY, leg_function

        lg = self.robot.legs[leg]
        poses = list(poses)
        if not poses:
            return {}
        P = np.asarray(poses, dtype=float)
        k = np.linspace(cell.lo, cell.hi, 33)
        with np.errstate(all="ignore"):
            g = leg_function(lg.word, "closure_gradient")(NUMPY, P[:, 0:1], P[:, 1:2], P[:, 2:3], k[None, :],
                                                         *lg.parameters())[0]
        g = np.broadcast_to(np.asarray(g, dtype=float), (len(poses), len(k)))
        free = np.all(np.isfinite(g), axis=1) & (np.all(g > 0, axis=1) | np.all(g < 0, axis=1))
        return dict(zip(poses, free.tolist()))

    def no_root_at(self, leg: int, cell: Cell, pose):
        """Arb's proof that g of the leg has no root in the cell at this pose (a ``RootCount``), or None."""
        count = self.points.root_count_at(self.robot, leg, cell, pose, self.bits)
        return count if count is not None and count.count == 0 else None


def _inside(aspect: Aspect, n: int) -> bool:
    """Leaf n is one the zone may take as regular in the followed mode: a member, and not on a seam."""
    return n in aspect.leaves and n not in aspect.seams


def fold_walls(aspect: Aspect, leaves: list[Leaf], robot=None):
    """(boundary leaf, its wall cell, the leg, the face shared with the aspect) where the followed posture
    runs into a cell whose ends are proven signed: a proven fold, or an unresolved cell between two proven
    cells.

    The followed posture cell ``a`` of the aspect leaf must meet, among the
    boundary leaf's cells, only free ones and this one wall cell ``f`` (closed
    intervals).  Free cells hold no root and ``f``'s ends are signed over the
    whole leaf (a fold's own claim; an unresolved cell's neighbours', free or
    posture cells whose ends the map proves), so at every pose q of the
    shared face the followed root r(q), unique in ``a``, lies inside ``f``.
    Roots cannot leave ``f`` through its ends anywhere in the leaf; so along
    the segment from q to a pose p0 where ``f`` holds no root, r must meet
    another root: a type I singularity of the followed posture lies on
    [q, p0].  Nothing of ``f`` but its signed ends is used, so the leaf need
    not have proven the fold itself (a zone search leaves that to its bound).
    The other legs' followed postures must continue into posture cells of the
    leaf, so that their roots exist all along the segment: the fold is then a
    pose of the mode.  A ``robot`` with stroke limits gets no fold wall (the
    strokes along the segment are not proven inside them; without a robot,
    none either): its zones' upper bounds come from proven type II leaves.
    """
    if not _free_strokes(robot):
        return
    for m, _, status in aspect.boundary:
        if status not in ("type1", "undecided"):
            continue
        n = aspect.reached_from[m]
        if n in aspect.seams:
            continue
        a_leaf, b_leaf = leaves[n], leaves[m]
        if aspect.leaves[n] is None:
            continue        # a type2_only map follows no postures (and claims no fold: the verifier says so)
        followed = [open_cells(leg)[j] for leg, j in zip(a_leaf.legs, aspect.leaves[n])]
        continued = [continued_cell(c, b_leaf.legs[i]) is not None for i, c in enumerate(followed)]
        for i, a in enumerate(followed):
            if not all(continued[u] for u in range(len(followed)) if u != i):
                continue
            cells = b_leaf.legs[i]
            met = [t for t, c in enumerate(cells) if max(a.lo, c.lo) <= min(a.hi, c.hi)]
            walls = [t for t in met if cells[t].kind != "free"]
            if len(walls) != 1:
                continue
            t = walls[0]
            f = cells[t]
            if _signed_ends(cells, t) and max(a.lo, f.lo) < min(a.hi, f.hi):
                face = (tuple(max(p, q) for p, q in zip(a_leaf.box.lo, b_leaf.box.lo)),
                        tuple(min(p, q) for p, q in zip(a_leaf.box.hi, b_leaf.box.hi)))
                yield m, f, i, face


def _signed_ends(cells: list[Cell], t: int) -> bool:
    """Cell t's ends are proven signed over its leaf: it is a fold, or an unresolved cell whose neighbours,
    touching it, have a proven sign at the shared ends (``end_sign``: free or posture cells)."""
    if cells[t].kind == "fold":
        return True
    if cells[t].kind != "unresolved" or t == 0 or t + 1 == len(cells):
        return False
    before, f, after = cells[t - 1], cells[t], cells[t + 1]
    return before.hi == f.lo and f.hi == after.lo and bool(end_sign(before, "hi")) and bool(end_sign(after, "lo"))


def _free_strokes(robot) -> bool:
    """No leg of the robot has stroke limits (None: no robot to tell, so no)."""
    return robot is not None and all(leg.stroke_limits is None for leg in robot.legs)


def _clamp(pose, face):
    """The point of the closed face nearest the pose, axis by axis (None if a fixed coordinate misses it)."""
    return tuple(min(max(p, lo), hi) for p, lo, hi in zip(pose, *face))


def _fold_bound(aspect, leaves, witnesses, on_zone, candidates, reach):
    """The least reach(q, p0) over fold walls: q on the shared face, p0 a pose of the boundary leaf with no
    root in the fold cell (proven), both satisfying ``on_zone`` (the zone's slice or line).

    ``reach(q, p, exact=True)``: the bound (exact, rounded up), or with ``exact=False`` its float value,
    which only orders the candidates; the float look at the fold cell (``witnesses.float_free``) only
    decides which poses are worth an Arb root count.  Neither claims anything: a skipped candidate can
    only leave the bound larger than it might be.
    """
    best = None
    walls = []
    for m, fold, leg, face in fold_walls(aspect, leaves, witnesses.robot):
        q = on_zone(face)
        if q is not None:
            walls.append((reach(q, q), m, fold, leg, q))
    # reach(q, p) >= reach(q, q): walls nearest first, and none once they cannot beat the best bound
    for near, m, fold, leg, q in sorted(walls, key=lambda w: w[0]):
        if best is not None and near >= best[0]:
            break
        stored = [tuple(w.pose) for w in (fold.witness or ()) if w.count == 0 and on_zone((w.pose, w.pose)) == tuple(w.pose)]
        # nearest first: the first pose proven root-free gives this wall's bound.  Floats can call a pose
        # free that lies too near the fold for Arb to settle at this precision (a count then spends its
        # whole budget), and so are the next ones; after a few such the wall is left (steering only).
        failures = 0
        poses = sorted(set(stored) | set(candidates(leaves[m].box)), key=lambda p: reach(q, p, exact=False))
        free = None
        for p0 in poses:
            if best is not None and reach(q, p0, exact=False) > float(best[0]) * (1 + 1e-6):
                break                     # the rest are farther (in floats, up to rounding): none beats the best
            if p0 not in stored:
                free = free if free is not None else witnesses.float_free(leg, fold, [p for p in poses if p not in stored])
                if not free[p0]:
                    continue
            r = reach(q, p0)
            if best is not None and r >= best[0]:
                continue
            count = witnesses.no_root_at(leg, fold, p0)
            if count is not None:
                if best is None or r < best[0]:
                    best = (r, (q, p0), "type1", {"kind": "type1", "leaf": leaves[m].box.path, "leg": leg,
                                                  "cell": [fold.lo, fold.hi], "face_pose": list(q), "free": count})
                break
            failures += 1
            if failures >= FAILURES_PER_WALL:
                break
    return best


def type2_walls(aspect: Aspect, leaves: list[Leaf], robot=None) -> list[tuple[int, tuple | None]]:
    """(boundary leaf, the followed mode's postures there) where det J of opposite proven signs at two poses
    proves a type II singularity of the mode between them.

    The mode is ``type2`` there; or, for a ``robot`` without stroke limits, ``undecided`` with every cell
    a posture cell: one root each, continuous over the leaf, so det J along them is continuous and two
    signs mean a zero between the poses, whether or not the leaf has proven it.  (With stroke limits an
    undecided mode may leave them inside the leaf, and the zero would be no pose of the robot.)
    """
    free_strokes = _free_strokes(robot)
    out = []
    for m, mode, status in aspect.boundary:
        if aspect.reached_from[m] in aspect.seams:
            continue
        if status == "type2" or (free_strokes and status == "undecided" and mode is not None and all(
                open_cells(leg)[j].kind == "posture" for leg, j in zip(leaves[m].legs, mode))):
            out.append((m, mode))
    return out


def _grid(lo: float, hi: float) -> list[float]:
    return sorted({lo + (hi - lo) * t / (GRID - 1) for t in range(GRID)} | {hi})


def disc_zone(aspect: Aspect, leaves: list[Leaf], root: Box, home, witnesses: _Witnesses | None = None) -> Zone:
    x0, y0, phi0 = home
    blockers = [Fraction(0)] if not root.contains(home) else []
    d2 = [min(_gap_in(root, 0, x0), _gap_in(root, 1, y0)) ** 2]           # to X0's edge in the plane
    for n, lf in enumerate(leaves):
        if _inside(aspect, n) or not lf.box.lo[2] <= phi0 <= lf.box.hi[2]:
            continue
        d2.append(_gap(lf.box.lo[0], lf.box.hi[0], x0) ** 2 + _gap(lf.box.lo[1], lf.box.hi[1], y0) ** 2)
    lower = sqrt_bounds(min(blockers + d2))[0]
    best = None
    if witnesses is not None:
        for m, mode in type2_walls(aspect, leaves, witnesses.robot):
            b = leaves[m].box
            if not b.lo[2] <= phi0 <= b.hi[2]:
                continue
            pair = witnesses.pair(m, mode, [(x, y, phi0) for x, y in product(_grid(b.lo[0], b.hi[0]),
                                                                               _grid(b.lo[1], b.hi[1]))])
            if pair is None:
                continue
            r = _up(max(size("disc", p.pose, home) for p in pair))
            if best is None or r < best[0]:
                best = _type2_best(r, leaves[m], mode, pair)

        def on_slice(face):
            lo, hi = face
            return _clamp((x0, y0, phi0), face) if lo[2] <= phi0 <= hi[2] else None

        fold = _fold_bound(aspect, leaves, witnesses, on_slice,
                           lambda b: [(x, y, phi0) for x, y in product(_grid(b.lo[0], b.hi[0]), _grid(b.lo[1], b.hi[1]))]
                           if b.lo[2] <= phi0 <= b.hi[2] else [], _reach("disc", home))
        if fold is not None and (best is None or fold[0] < best[0]):
            best = fold
    return _zone("disc", lower, best, {"centre": [x0, y0], "phi": phi0})


def _gap_in(root: Box, axis: int, h: float) -> Fraction:
    """Distance from h to the boundary of X0 along one axis (0 outside)."""
    return max(Fraction(0), min(Fraction(h) - Fraction(root.lo[axis]), Fraction(root.hi[axis]) - Fraction(h)))


def box_zone(aspect: Aspect, leaves: list[Leaf], root: Box, home, ratios=None, witnesses=None) -> Zone:
    """Z(s) = home +- s * ratios; ``s`` is reported, and the half widths s * ratios."""
    ratios = tuple(ratios) if ratios is not None else tuple(w / 2 for w in root.widths)
    r = [Fraction(v) for v in ratios]
    scales = [min(_gap_in(root, a, home[a]) / r[a] for a in range(3))]
    for n, lf in enumerate(leaves):
        if _inside(aspect, n):
            continue
        scales.append(max(_gap(lf.box.lo[a], lf.box.hi[a], home[a]) / r[a] for a in range(3)))
    lower = _down(min(scales))
    best = None
    for m, mode in type2_walls(aspect, leaves, witnesses.robot if witnesses is not None else None):
        # the map's own proven witnesses, if the leaf proved them at the precision the zone checker re-proves at
        # (an escalated leaf's, at twice the bits, might not hold at the map's)
        stored = next((md.proof for md in leaves[m].modes if md.postures == mode and md.status == "type2"), None) \
            if witnesses is not None and leaves[m].precision == witnesses.bits else None
        pair = tuple(stored) if stored else None
        if pair is None and witnesses is not None:
            b = leaves[m].box
            pair = witnesses.pair(m, mode, list(product(*(_grid(lo, hi) for lo, hi in zip(b.lo, b.hi)))))
        if pair is None:
            continue
        s = _up(max(size("box", p.pose, home, ratios) for p in pair))
        if best is None or s < best[0]:
            best = _type2_best(s, leaves[m], mode, pair)
    if witnesses is not None:
        fold = _fold_bound(aspect, leaves, witnesses, lambda face: _clamp(home, face),
                           lambda b: list(product(*(_grid(lo, hi) for lo, hi in zip(b.lo, b.hi)))),
                           _reach("box", home, ratios))
        if fold is not None and (best is None or fold[0] < best[0]):
            best = fold
    return _zone("box", lower, best, {"centre": list(home), "ratios": list(ratios),
                                      "half_widths_lower": [_down(Fraction(lower) * q) for q in r]})


def _type2_best(bound, leaf: Leaf, postures, pair) -> tuple:
    """An upper bound from a type II wall: the bound, the two poses, and the certificate the checker reads."""
    return (bound, tuple(p.pose for p in pair), "type2",
            {"kind": "type2", "leaf": leaf.box.path, "postures": None if postures is None else list(postures),
             "proofs": list(pair)})


def _zone(kind: str, lower: float, best, detail: dict) -> Zone:
    """The zone, with its upper bound from ``best`` = (bound, witness poses, "type1" | "type2", certificate)."""
    if best is None:
        return Zone(kind, lower, None, None, {**detail, "upper_from": None})
    return Zone(kind, lower, best[0], best[1], {**detail, "upper_from": best[2]}, best[3])


def orientation_zone(aspect: Aspect, leaves: list[Leaf], root: Box, home, witnesses=None) -> Zone:
    """[phi0 - minus, phi0 + plus] at the home position; ``lower``/``upper`` are min(minus, plus)."""
    x0, y0, phi0 = home
    plus = [Fraction(root.hi[2]) - Fraction(phi0)]
    minus = [Fraction(phi0) - Fraction(root.lo[2])]
    for n, lf in enumerate(leaves):
        b = lf.box
        if _inside(aspect, n) or not (b.lo[0] <= x0 <= b.hi[0] and b.lo[1] <= y0 <= b.hi[1]):
            continue
        if b.hi[2] >= phi0:
            plus.append(max(Fraction(0), Fraction(b.lo[2]) - Fraction(phi0)))
        if b.lo[2] <= phi0:
            minus.append(max(Fraction(0), Fraction(phi0) - Fraction(b.hi[2])))
    lo_plus, lo_minus = _down(min(plus)), _down(min(minus))
    up = {1: None, -1: None}
    if witnesses is not None:
        for m, mode in type2_walls(aspect, leaves, witnesses.robot):
            b = leaves[m].box
            if not (b.lo[0] <= x0 <= b.hi[0] and b.lo[1] <= y0 <= b.hi[1]):
                continue
            pair = witnesses.pair(m, mode, [(x0, y0, p) for p in _grid(b.lo[2], b.hi[2])])
            if pair is None:
                continue
            side = 1 if b.lo[2] >= phi0 else -1 if b.hi[2] <= phi0 else 0
            if side == 0:
                continue
            reach = _up(max(size("orientation", p.pose, home) for p in pair))
            if up[side] is None or reach < up[side][0]:
                up[side] = _type2_best(reach, leaves[m], mode, pair)
        for side in (1, -1):
            def on_line(face, side=side):
                lo, hi = face
                inside = lo[0] <= x0 <= hi[0] and lo[1] <= y0 <= hi[1]
                q = _clamp((x0, y0, phi0), face)
                return q if inside and (q[2] - phi0) * side >= 0 else None

            def line_points(b, side=side):
                on_side = b.lo[2] >= phi0 if side > 0 else b.hi[2] <= phi0
                inside = b.lo[0] <= x0 <= b.hi[0] and b.lo[1] <= y0 <= b.hi[1]
                return [(x0, y0, p) for p in _grid(b.lo[2], b.hi[2])] if inside and on_side else []

            fold = _fold_bound(aspect, leaves, witnesses, on_line, line_points,
                               _reach("orientation", home))
            if fold is not None and (up[side] is None or fold[0] < up[side][0]):
                up[side] = fold
    found = [u for u in up.values() if u is not None]
    return _zone("orientation", min(lo_plus, lo_minus), min(found, key=lambda u: u[0]) if found else None,
                 {"centre": [x0, y0], "phi": phi0, "minus_lower": lo_minus, "plus_lower": lo_plus,
                  "minus_upper": None if up[-1] is None else up[-1][0],
                  "plus_upper": None if up[1] is None else up[1][0]})


def zone_about(kind: str, robot, aspect: Aspect, leaves: list[Leaf], root: Box, precision: int = 53,
               ratios=None) -> Zone:
    """One zone (``disc``, ``box`` or ``orientation``) about the robot's home pose, with its upper bound's proofs."""
    w = _Witnesses(robot, leaves, precision)
    home = robot.home_pose
    if kind == "disc":
        return disc_zone(aspect, leaves, root, home, w)
    if kind == "orientation":
        return orientation_zone(aspect, leaves, root, home, w)
    if kind == "box":
        return box_zone(aspect, leaves, root, home, ratios, w)
    raise ValueError(f"expected a zone kind disc, box or orientation, got {kind!r}")


def zones(robot, aspect: Aspect, leaves: list[Leaf], root: Box, precision: int = 53, ratios=None) -> dict:
    """The three zones about the robot's home pose."""
    home = robot.home_pose
    w = _Witnesses(robot, leaves, precision)
    return {"disc": disc_zone(aspect, leaves, root, home, w), "box": box_zone(aspect, leaves, root, home, ratios, w),
            "orientation": orientation_zone(aspect, leaves, root, home, w)}
