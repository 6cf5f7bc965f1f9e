"""The home aspect: the poses reachable from home without crossing a singularity, read off a map.

Leaves are joined face to face, and a working mode is followed from one leaf
to the next only where its postures are proven to continue across the shared
face.  The rule, for one leg: a posture cell A of one leaf and a posture
cell B of its neighbour, with the same sign of dg/dk and overlapping
curvature ranges, hold the same root at every pose of the face.  On the face
(it belongs to both closed boxes) dg/dk has that sign on A and on B, hence
on the interval A u B, so g has at most one root there; both cells hold one,
so it is the same root.  Disjoint cells hold different roots.  Nothing else
joins two leaves.

The aspect is then the face-connected set of leaves where the followed mode
is ``regular`` (its det J has one sign all through: it cannot change sign
across a face without vanishing on it).  Its neighbours across faces that
are not regular bound it: ``undecided`` ones are the honest error bar, the
others (type I, type II, limits) are proven walls.

All volumes are exact fractions of X0's volume; nothing here is rounded.
"""

from __future__ import annotations

from collections import defaultdict, deque
from dataclasses import dataclass, field
from fractions import Fraction

from pcr_certify.certify.box import Box
from pcr_certify.certify.data import Cell, CellKind, Leaf

POSTURE = CellKind.POSTURE

__all__ = ["FaceIndex", "continued_cell", "home_cells", "Aspect", "aspect_from", "home_aspect"]

GRID = 64   # buckets per axis for the face index


def _overlap(a_lo, a_hi, b_lo, b_hi) -> bool:
    """Open intervals meet: the closed ones share more than an end."""
    return max(a_lo, b_lo) < min(a_hi, b_hi)


class FaceIndex:
    """The face neighbours of every leaf: boxes that share a piece of a face of positive area.

    Faces are bucketed by their exact coordinate and a coarse grid on the
    other two axes, so a lookup touches only the leaves nearby.
    """

    def __init__(self, leaves: list[Leaf], root: Box):
        self.leaves = leaves
        self.root = root
        self._lower: dict = defaultdict(list)     # (axis, coordinate of the lower face, bucket...) -> leaves
        self._upper: dict = defaultdict(list)
        for n, lf in enumerate(leaves):
            for axis in range(3):
                for bucket in self._buckets(lf.box, axis):
                    self._lower[(axis, lf.box.lo[axis], *bucket)].append(n)
                    self._upper[(axis, lf.box.hi[axis], *bucket)].append(n)

    def _bucket(self, axis: int, v: float) -> int:
        lo, hi = self.root.lo[axis], self.root.hi[axis]
        return min(GRID - 1, max(0, int((v - lo) / (hi - lo) * GRID)))

    def _buckets(self, box: Box, axis: int):
        a, b = (i for i in range(3) if i != axis)
        for i in range(self._bucket(a, box.lo[a]), self._bucket(a, box.hi[a]) + 1):
            for j in range(self._bucket(b, box.lo[b]), self._bucket(b, box.hi[b]) + 1):
                yield i, j

    def neighbours(self, n: int):
        """(index, axis, side) of every leaf across a face of leaf n; side +1: across its upper face."""
        box = self.leaves[n].box
        found = set()
        for axis in range(3):
            others = [i for i in range(3) if i != axis]
            for side, faces, coordinate in ((1, self._lower, box.hi[axis]), (-1, self._upper, box.lo[axis])):
                for bucket in self._buckets(box, axis):
                    for m in faces.get((axis, coordinate, *bucket), ()):
                        other = self.leaves[m].box
                        if m not in found and all(_overlap(box.lo[i], box.hi[i], other.lo[i], other.hi[i])
                                                  for i in others):
                            found.add(m)
                            yield m, axis, side


def continued_cell(cell: Cell, cells: list[Cell]) -> int | None:
    """Index, among the neighbour's non-free cells, of the posture cell holding the same root."""
    if cell.kind != POSTURE:
        return None
    opens = [c for c in cells if c.kind != "free"]
    for j, c in enumerate(opens):
        if c.kind == POSTURE and c.sign == cell.sign and _overlap(cell.lo, cell.hi, c.lo, c.hi):
            return j
    return None


def _mode_of(leaf: Leaf, postures):
    for m in leaf.modes:
        if m.postures == postures:
            return m
    return None


def home_cells(leaves: list[Leaf], pose, curvatures) -> tuple[int, tuple[int, int, int]] | None:
    """The leaf holding ``pose`` and, per leg, its posture cell nearest the given curvature.

    Among the leaves whose closed box holds the pose (it may sit on faces),
    the first where that mode is regular, else the first.
    """
    candidates = []
    for n, lf in enumerate(leaves):
        if all(lo <= p <= hi for lo, hi, p in zip(lf.box.lo, lf.box.hi, pose)) and lf.legs:
            idx = []
            for leg, k in zip(lf.legs, curvatures):
                opens = [c for c in leg if c.kind != "free"]
                if not opens:
                    break
                idx.append(min(range(len(opens)),
                               key=lambda j: 0.0 if opens[j].lo <= k <= opens[j].hi
                               else min(abs(opens[j].lo - k), abs(opens[j].hi - k))))
            else:
                candidates.append((n, tuple(idx)))
    for n, idx in candidates:
        m = _mode_of(leaves[n], idx)
        if m is not None and m.status == "regular":
            return n, idx
    return candidates[0] if candidates else None


@dataclass
class Aspect:
    """A face-connected regular region of one followed working mode."""

    leaves: dict[int, tuple[int, int, int] | None]      # leaf index -> the mode's postures there
    sign: int                                           # of det J all through
    volume: Fraction                                    # fraction of X0
    bounds: tuple[tuple[float, float], ...]             # bounding box
    walls: dict[str, Fraction] = field(default_factory=dict)   # neighbour status -> its volume (fraction)
    boundary: list[tuple[int, tuple | None, str]] = field(default_factory=list)   # (leaf, mode, status)
    start: int = 0
    reached_from: dict[int, int] = field(default_factory=dict)   # boundary leaf -> the aspect leaf beside it

    @property
    def undecided_touching(self) -> Fraction:
        return self.walls.get("undecided", Fraction(0))


def aspect_from(leaves: list[Leaf], root: Box, start: int, postures, index: FaceIndex | None = None) -> Aspect:
    """The aspect of the mode ``postures`` of leaf ``start`` (which must be regular there)."""
    index = index or FaceIndex(leaves, root)
    first = _mode_of(leaves[start], postures)
    if first is None or first.status != "regular":
        raise ValueError(f"the mode {postures} is not regular in leaf {leaves[start].box.path!r}")
    sign = first.sign
    members: dict[int, tuple | None] = {start: postures}
    boundary: dict[int, tuple] = {}
    reached_from: dict[int, int] = {}
    queue = deque([start])
    while queue:
        n = queue.popleft()
        here = members[n]
        for m, _, _ in index.neighbours(n):
            if m in members:
                continue
            nxt = _follow(leaves[n], here, leaves[m])
            if isinstance(nxt, str):                # the postures do not provably continue
                if m not in boundary:
                    boundary[m] = (None, nxt)
                    reached_from[m] = n
                continue
            mode = _mode_of(leaves[m], nxt)
            status = "unreachable" if mode is None else mode.status
            if status == "regular":
                if mode.sign != sign:
                    raise ValueError(f"det J changes sign across a face between regular leaves "
                                     f"{leaves[n].box.path!r} and {leaves[m].box.path!r}: the map is wrong")
                members[m] = nxt
                boundary.pop(m, None)
                queue.append(m)
            else:
                boundary[m] = (nxt, status)
                reached_from[m] = n
    total = root.volume()
    volume = sum((leaves[n].box.volume() for n in members), Fraction(0)) / total
    walls: dict[str, Fraction] = defaultdict(Fraction)
    for m, (_, status) in boundary.items():
        walls[status] += leaves[m].box.volume() / total
    bounds = tuple((min(leaves[n].box.lo[a] for n in members), max(leaves[n].box.hi[a] for n in members))
                   for a in range(3))
    return Aspect(members, sign, volume, bounds, dict(walls),
                  [(m, mode, status) for m, (mode, status) in sorted(boundary.items())], start,
                  {m: reached_from[m] for m in boundary})


WALL_OF_KIND = {"fold": "type1", "limit": "limit", "unresolved": "undecided"}


def _follow(a: Leaf, postures, b: Leaf):
    """The mode of leaf b continuing ``postures`` of leaf a across their face, or why it does not.

    Returns the posture indices in b, or a status string: ``type1`` / ``limit``
    when a posture runs into a proven fold / limit cell of b, ``undecided``
    into an unresolved one, ``discontinued`` when no continuation is proven.
    """
    if postures is None:                 # type2_only maps: det J ignores the postures
        return None
    idx, walls = [], []
    for i, j in enumerate(postures):
        cell = [c for c in a.legs[i] if c.kind != "free"][j]
        k = continued_cell(cell, b.legs[i])
        if k is None:
            met = [c.kind for c in b.legs[i] if c.kind in WALL_OF_KIND and _overlap(cell.lo, cell.hi, c.lo, c.hi)]
            walls.append(WALL_OF_KIND[met[0]] if met else "discontinued")
        idx.append(k)
    if walls:
        for status in ("type1", "limit", "undecided", "discontinued"):
            if status in walls:
                return status
    return tuple(idx)


def home_aspect(robot, leaves: list[Leaf], root: Box, index: FaceIndex | None = None) -> Aspect | None:
    """The aspect of the robot's home mode (home pose, home postures); None if home is not regular."""
    pose = robot.home_pose
    if not leaves or not leaves[0].legs:            # a type2_only map: follow det J's sign alone
        for n, lf in enumerate(leaves):
            if lf.box.contains(pose) and lf.modes and lf.modes[0].status == "regular":
                return aspect_from(leaves, root, n, None, index)
        return None
    from pcr_certify.symbolic.postures import home_postures, leg_roots

    chosen = home_postures(robot)
    if chosen is None:
        return None
    curvatures = [leg_roots(leg, pose)[j] for leg, j in zip(robot.legs, chosen)]
    found = home_cells(leaves, pose, curvatures)
    if found is None:
        return None
    n, idx = found
    mode = _mode_of(leaves[n], idx)
    if mode is None or mode.status != "regular":
        return None
    return aspect_from(leaves, root, n, idx, index)
