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

**Every aspect** (:func:`all_aspects`): the generalized aspects of the map
(after Chablat and Wenger 1998: the maximal connected regions of
(pose, posture) space where a working mode is regular), as the
face-connected components of the set of pairs (leaf, mode) with the mode
``regular``, joined by the same continuity rule.  The unit is the pair,
not the leaf: a leaf may belong to two aspects in two modes, and, since
postures are followed by continuity and not by index, one aspect may even
hold a leaf in two modes (a leg that changes posture around a cusp without
meeting a fold of its own).  Two aspects *meet across a type I fold* when
each has a boundary leaf F where the followed posture of the same leg runs
into the same proven fold cell of F (a double root, k_i = 0, proven
inside it) while the other two legs continue into the same cells of F:
there the two postures of that leg join, and so do the two working modes.
"""

from __future__ import annotations

from collections import defaultdict, deque
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
from pcr_certify.certify.box import Box, total_volume
from pcr_certify.certify.data import Cell, CellKind, Leaf, Status

POSTURE = CellKind.POSTURE

__all__ = ["MapContradiction", "FaceIndex", "continued_cell", "home_cells", "Aspect", "aspect_from", "home_aspect",
           "GeneralAspect", "FoldMeeting", "all_aspects", "aspect_of_pose", "aspects_summary", "aspects_report",
           "aspects_text"]


class MapContradiction(ValueError):
    """The map's own claims contradict each other (regular leaves of opposite signs across a face): only a
    wrong map does that, and the verifier rejects it; what reads the map stops there."""


def _overlap(a_lo, a_hi, b_lo, b_hi) -> bool:
    """Open intervals meet: the closed ones share more than an end."""
    return max(a_lo, b_lo) < min(a_hi, b_hi)


class FaceIndex:
    """The face neighbours of every leaf: boxes that share a piece of a face of positive area.

    Found for all leaves at once, on first use: along each axis, the leaves whose
    upper face lies on a coordinate are paired with those whose lower face lies
    on the same coordinate (exact doubles) and kept where they overlap in the
    other two axes (numpy, in blocks of bounded size).
    """

    BLOCK = 1 << 20       # pairs compared at once

    def __init__(self, leaves: list[Leaf], root: Box):
        self.leaves = leaves
        self.root = root
        self._adjacent: list[list] | None = None

    def neighbours(self, n: int) -> list[tuple[int, int, int]]:
        """(index, axis, side) of every leaf across a face of leaf n; side +1: across its upper face."""
        if self._adjacent is None:
            self._adjacent = self._pairs()
        return self._adjacent[n]

    def _pairs(self) -> list[list]:
        adjacent: list[list] = [[] for _ in self.leaves]
        if not self.leaves:
            return adjacent
        lo = np.array([lf.box.lo for lf in self.leaves], dtype=float)
        hi = np.array([lf.box.hi for lf in self.leaves], dtype=float)
        for axis in range(3):
            b, c = (i for i in range(3) if i != axis)
            by_hi, by_lo = np.argsort(hi[:, axis], kind="stable"), np.argsort(lo[:, axis], kind="stable")
            his, los = hi[by_hi, axis], lo[by_lo, axis]
            for v in np.intersect1d(his, los):
                below = by_hi[np.searchsorted(his, v, "left"):np.searchsorted(his, v, "right")]
                above = by_lo[np.searchsorted(los, v, "left"):np.searchsorted(los, v, "right")]
                step = max(1, self.BLOCK // len(above))
                for start in range(0, len(below), step):
                    u = below[start:start + step, None]
                    meet = ((np.maximum(lo[u, b], lo[above, b]) < np.minimum(hi[u, b], hi[above, b]))
                            & (np.maximum(lo[u, c], lo[above, c]) < np.minimum(hi[u, c], hi[above, c])))
                    for i, j in zip(*np.nonzero(meet)):
                        m, k = int(u[i, 0]), int(above[j])
                        adjacent[m].append((k, axis, 1))
                        adjacent[k].append((m, axis, -1))
        for lst in adjacent:
            lst.sort(key=lambda t: (t[1], -t[2], t[0]))
        return adjacent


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
    # members on either side of a face across which the postures do not continue into the ones the other
    # member was reached with (two fronts met with different roots of a leg: around a cusp, a posture
    # can change without a singularity): no zone may take such a leaf as if one mode held all through
    seams: set[int] = field(default_factory=set)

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
    seams: set[int] = set()
    queue = deque([start])
    while queue:
        n = queue.popleft()
        here = members[n]
        for m, _, _ in index.neighbours(n):
            if m in members:
                if _follow(leaves[n], here, leaves[m]) != members[m]:
                    seams.update((n, m))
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
                    raise MapContradiction(f"det J changes sign across a face between regular leaves "
                                           f"{leaves[n].box.path!r} and {leaves[m].box.path!r}: expected one sign "
                                           "across the face (det J cannot vanish there): the map is wrong, run verify")
                members[m] = nxt
                boundary.pop(m, None)
                queue.append(m)
            else:
                boundary[m] = (nxt, status)
                reached_from[m] = n
    total = root.volume()
    volume = total_volume(leaves[n].box for n in members) / total
    walls: dict[str, Fraction] = {}
    for status in {status for _, status in boundary.values()}:
        walls[status] = total_volume(leaves[m].box for m, (_, st) in boundary.items() if st == status) / total
    bounds = tuple((min(leaves[n].box.lo[a] for n in members), max(leaves[n].box.hi[a] for n in members))
                   for a in range(3))
    return Aspect(members, sign, volume, bounds, dict(walls),
                  [(m, mode, status) for m, (mode, status) in sorted(boundary.items())], start,
                  {m: reached_from[m] for m in boundary}, seams)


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


# -- every aspect -------------------------------------------------------------------------------

@dataclass
class FoldMeeting:
    """Two aspects whose postures of one leg run into one proven fold cell of a common boundary leaf."""

    aspects: tuple[int, int]
    leaf: int                         # the fold leaf F
    leg: int                          # 0-based
    cell: tuple[float, float]         # the fold cell's curvature range in F

    def as_json(self, leaves=None) -> dict:
        out = {"aspects": list(self.aspects), "leaf": self.leaf, "leg": self.leg + 1, "fold_cell": list(self.cell)}
        if leaves is not None:
            out["box"] = [list(b) for b in zip(leaves[self.leaf].box.lo, leaves[self.leaf].box.hi)]
        return out


@dataclass
class GeneralAspect:
    """One generalized aspect: a face-connected set of (leaf, mode) pairs, the mode regular in each."""

    id: int
    members: dict[tuple[int, tuple | None], None]       # (leaf, postures) pairs, in visiting order
    sign: int                                           # of det J all through
    volume: Fraction                                    # of the leaves it covers, fraction of X0
    bounds: tuple[tuple[float, float], ...]
    walls: dict[str, Fraction] = field(default_factory=dict)     # boundary status -> volume (fraction of X0)
    start: tuple[int, tuple | None] = (0, None)
    representative: tuple[float, float, float] | None = None     # a pose inside (centre of its largest leaf)
    label: tuple | None = None                          # the mode's postures there (indices of that leaf)
    curvatures: tuple[float, ...] | None = None         # the posture there: each leg's root in its cell (floats)
    folds: list[FoldMeeting] = field(default_factory=list)

    @property
    def leaves(self) -> set[int]:
        return {n for n, _ in self.members}

    def as_json(self, leaves=None) -> dict:
        return {"id": self.id, "sign": self.sign, "volume_fraction": float(self.volume),
                "volume_exact": f"{self.volume.numerator}/{self.volume.denominator}", "pairs": len(self.members),
                "leaves": len(self.leaves), "bounds": [list(b) for b in self.bounds],
                "walls": {k: float(v) for k, v in self.walls.items()},
                "representative_pose": None if self.representative is None else list(self.representative),
                "mode_there": None if self.label is None else list(self.label),
                "curvatures_there": None if self.curvatures is None else list(self.curvatures),
                "meets_across_fold": sorted({b for m in self.folds for b in m.aspects if b != self.id})}


def _open(leaf: Leaf, i: int) -> list[Cell]:
    return [c for c in leaf.legs[i] if c.kind != CellKind.FREE]


def _continuation(a: Leaf, postures, b: Leaf) -> list[tuple[str, int | None]]:
    """Per leg, where its posture cell of leaf a goes in leaf b: ('posture', j) or (wall kind, j) or ('discontinued', None)."""
    out = []
    for i, j in enumerate(postures):
        cell = _open(a, i)[j]
        k = continued_cell(cell, b.legs[i])
        if k is not None:
            out.append(("posture", k))
            continue
        walls = [(n, c) for n, c in enumerate(_open(b, i))
                 if c.kind in (CellKind.FOLD, CellKind.LIMIT, CellKind.UNRESOLVED) and _overlap(cell.lo, cell.hi, c.lo, c.hi)]
        out.append((str(walls[0][1].kind), walls[0][0]) if walls else ("discontinued", None))
    return out


def all_aspects(robot, leaves: list[Leaf], root: Box, index: FaceIndex | None = None) -> list[GeneralAspect]:
    """Every generalized aspect of the map, largest first (see the module doc), with their fold meetings."""
    index = index or FaceIndex(leaves, root)
    owner: dict[tuple[int, tuple | None], int] = {}
    grown = []
    for n, lf in enumerate(leaves):
        for m in lf.modes:
            if m.status != Status.REGULAR or (n, m.postures) in owner:
                continue
            members, boundary = _grow(leaves, index, n, m.postures, m.sign)
            aid = len(grown)
            for key in members:
                owner[key] = aid
            grown.append((members, boundary, m.sign, (n, m.postures)))
    total = root.volume()
    aspects = []
    for aid, (members, boundary, sgn, start) in enumerate(grown):
        covered = {n for n, _ in members}
        volume = total_volume(leaves[n].box for n in covered) / total
        walled = {(m, status) for m, _, status, _ in boundary}
        walls = {status: total_volume(leaves[m].box for m, st in walled if st == status) / total
                 for status in {st for _, st in walled}}
        bounds = tuple((min(leaves[n].box.lo[a] for n in covered), max(leaves[n].box.hi[a] for n in covered))
                       for a in range(3))
        aspects.append(GeneralAspect(aid, members, sgn, volume, bounds, dict(walls), start))
    _fold_meetings(leaves, grown, aspects)
    order = sorted(range(len(aspects)), key=lambda a: (-aspects[a].volume, aspects[a].start))
    renumber = {old: new for new, old in enumerate(order)}
    for f in {id(f): f for a in aspects for f in a.folds}.values():      # each meeting is shared by two aspects
        f.aspects = tuple(renumber[a] for a in f.aspects)
    out = []
    for old in order:
        asp = aspects[old]
        asp.id = renumber[old]
        _represent(robot, leaves, asp)
        out.append(asp)
    return out


def _grow(leaves, index, start: int, postures, sgn):
    """Breadth-first over (leaf, mode) pairs from one regular pair; the members and the boundary met."""
    members = {(start, postures): None}
    boundary = []                      # (leaf m, its continued postures or None, status, from (n, postures))
    queue = deque([(start, postures)])
    while queue:
        n, here = queue.popleft()
        for m, _, _ in index.neighbours(n):
            if here is None:           # a type2_only map: det J ignores the postures
                nxt = None
            else:
                steps = _continuation(leaves[n], here, leaves[m])
                if any(kind != "posture" for kind, _ in steps):
                    kinds = [kind for kind, _ in steps]
                    status = next((WALL_OF_KIND.get(k, k) for k in ("fold", "limit", "unresolved", "discontinued")
                                   if k in kinds), "discontinued")
                    boundary.append((m, tuple(steps), status, (n, here)))
                    continue
                nxt = tuple(j for _, j in steps)
            if (m, nxt) in members:
                continue
            mode = _mode_of(leaves[m], nxt)
            status = "unreachable" if mode is None else mode.status
            if status == Status.REGULAR:
                if mode.sign != sgn:
                    raise MapContradiction(f"det J changes sign across a face between regular leaves "
                                           f"{leaves[n].box.path!r} and {leaves[m].box.path!r}: expected one sign "
                                           "across the face (det J cannot vanish there): the map is wrong, run verify")
                members[(m, nxt)] = None
                queue.append((m, nxt))
            else:
                boundary.append((m, None if nxt is None else tuple(("posture", j) for j in nxt), str(status), (n, here)))
    return members, [b for b in boundary if (b[0], _postures_of(b[1])) not in members]


def _postures_of(steps):
    if steps is None:
        return None
    return tuple(j for _, j in steps) if all(kind == "posture" for kind, _ in steps) else ("wall",)


def _fold_meetings(leaves, grown, aspects) -> None:
    """Aspects whose boundary runs, in one leg, into the same fold cell of the same leaf, the other legs alike."""
    at: dict[tuple, set[int]] = defaultdict(set)
    for aid, (_, boundary, _, _) in enumerate(grown):
        for m, steps, _, _ in boundary:
            if steps is None:
                continue
            folds = [i for i, (kind, _) in enumerate(steps) if kind == "fold"]
            if len(folds) != 1 or any(kind != "posture" for i, (kind, _) in enumerate(steps) if i != folds[0]):
                continue
            i = folds[0]
            key = (m, i, steps[i][1], tuple(j for n, (_, j) in enumerate(steps) if n != i))
            at[key].add(aid)
    seen = set()
    for (m, i, j, _), ids in at.items():
        cell = _open(leaves[m], i)[j]
        for a in sorted(ids):
            for b in sorted(ids):
                if a < b and (a, b, m, i) not in seen:
                    seen.add((a, b, m, i))
                    meeting = FoldMeeting((a, b), m, i, (cell.lo, cell.hi))
                    aspects[a].folds.append(meeting)
                    aspects[b].folds.append(meeting)


def _represent(robot, leaves, asp: GeneralAspect) -> None:
    """A pose inside the aspect (the centre of its largest leaf), its mode label and curvatures there."""
    n, postures = max(asp.members, key=lambda key: (leaves[key[0]].box.volume(), -key[0]))
    box = leaves[n].box
    asp.representative = box.centre
    asp.label = postures
    if postures is None or robot is None:
        return
    asp.curvatures = tuple(_root_in_cell(leg, box.centre, _open(leaves[n], i)[j])
                           for i, (leg, j) in enumerate(zip(robot.legs, postures)))


def _root_in_cell(leg, pose, cell: Cell) -> float:
    """The one root of g(pose, .) in a posture cell, in floats: g is monotone there, so bisect its sign change."""
    from pcr_certify.symbolic.numeric import SCALAR, leg_function

    closure = leg_function(leg.word, "closure")
    params = leg.parameters()

    def g(k):
        return closure(SCALAR, *pose, k, *params)

    lo, hi = cell.tight or (cell.lo, cell.hi)
    g_lo = g(lo)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:
            break
        g_mid = g(mid)
        if (g_mid > 0) == (g_lo > 0):
            lo, g_lo = mid, g_mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def aspect_of_pose(aspects: list[GeneralAspect], leaves: list[Leaf], pose_box, curvatures) -> dict:
    """Which aspect holds the pose (a box of poses: its enclosure) in the posture ``curvatures`` (exact roots there).

    The pose's enclosure must lie in a leaf, and each curvature in a posture
    cell of that leaf (which holds exactly one root at each pose of the
    leaf, so that root is the given one): then the pair (leaf, mode) names
    the aspect.  Otherwise the answer says why not.
    """
    box = [tuple(b) if isinstance(b, (tuple, list)) else (b, b) for b in pose_box]
    owner = {key: a.id for a in aspects for key in key_iter(a)}
    reasons = []
    for n, lf in enumerate(leaves):
        if not all(l <= lo and hi <= h for l, h, (lo, hi) in zip(lf.box.lo, lf.box.hi, box)):
            continue
        if not lf.legs:                      # type2_only map
            key = (n, None)
        else:
            idx = []
            for i, k in enumerate(curvatures):
                cells = [j for j, c in enumerate(_open(lf, i)) if c.kind == POSTURE and c.lo <= k <= c.hi]
                idx.append(cells[0] if cells else None)
            if None in idx:
                reasons.append(f"leaf {lf.box.path!r}: a curvature is not in a proven posture cell")
                continue
            key = (n, tuple(idx))
        if key in owner:
            return {"aspect": owner[key], "leaf": n, "mode": None if key[1] is None else list(key[1]),
                    "text": f"in aspect {owner[key]} (leaf {lf.box.path!r}, mode {list(key[1]) if key[1] else 'all'})"}
        mode = _mode_of(lf, key[1])
        reasons.append(f"leaf {lf.box.path!r}: the mode is {mode.status if mode else 'not a working mode'} there")
    return {"aspect": None, "text": "in no certified aspect: " + ("; ".join(reasons) if reasons else
                                                                 "the pose is not inside one leaf of the map")}


def key_iter(asp: GeneralAspect):
    return iter(asp.members)


def aspects_summary(aspects: list[GeneralAspect]) -> dict:
    """How many aspects, per det J sign and per mode label at their representative pose, and their volume."""
    by_label: dict = defaultdict(lambda: {"aspects": 0, "volume_fraction": 0.0})
    for a in aspects:
        key = "all" if a.label is None else ",".join(map(str, a.label))
        by_label[key]["aspects"] += 1
        by_label[key]["volume_fraction"] += float(a.volume)
    return {"aspects": len(aspects), "positive": sum(1 for a in aspects if a.sign > 0),
            "negative": sum(1 for a in aspects if a.sign < 0),
            "volume_fraction": float(sum((a.volume for a in aspects), Fraction(0))),
            "by_mode_label": dict(by_label),
            "fold_meetings": len({(f.aspects, f.leaf, f.leg) for a in aspects for f in a.folds})}


def aspects_report(robot, leaves: list[Leaf], root: Box, index: FaceIndex | None = None) -> dict:
    """Every aspect as plain data: the summary, one entry per aspect, the fold meetings (for ``--aspect all``)."""
    aspects = all_aspects(robot, leaves, root, index)
    meetings = {}
    for a in aspects:
        for f in a.folds:
            meetings[(f.aspects, f.leaf, f.leg)] = f
    home = home_aspect(robot, leaves, root, index) if robot is not None else None
    home_id = None
    if home is not None:
        key = (home.start, home.leaves[home.start])
        home_id = next((a.id for a in aspects if key in a.members), None)
    return {"summary": aspects_summary(aspects), "home_aspect": home_id,
            "aspects": [a.as_json() for a in aspects],
            "fold_meetings": [f.as_json(leaves) for f in meetings.values()]}


def aspects_text(report: dict, volume: float | None = None, limit: int = 30) -> str:
    """The report of :func:`aspects_report` in a few lines; ``volume``: X0's, to give m^2 rad too."""
    s = report["summary"]
    lines = [f"{s['aspects']} aspect(s): {s['positive']} with det J > 0, {s['negative']} with det J < 0"
             + (f"; the home aspect is {report['home_aspect']}" if report["home_aspect"] is not None else "")]
    for a in report["aspects"][:limit]:
        vol = f"{a['volume_fraction']:.2%} of X0" + (f" = {a['volume_fraction'] * volume:.4g} m^2 rad" if volume else "")
        pose = ", ".join(f"{v:.4g}" for v in a["representative_pose"])
        ks = "" if a["curvatures_there"] is None else ", curvatures " + ", ".join(f"{k:.6g}" for k in a["curvatures_there"])
        meets = f"; meets {a['meets_across_fold']} across a type I fold" if a["meets_across_fold"] else ""
        lines.append(f"  [{a['id']}] det J {'>' if a['sign'] > 0 else '<'} 0, {vol} in {a['leaves']} leaves; "
                     f"at ({pose}) mode {a['mode_there']}{ks}{meets}")
    if len(report["aspects"]) > limit:
        lines.append(f"  ... and {len(report['aspects']) - limit} smaller ones")
    lines.append(f"{len(report['fold_meetings'])} fold meeting(s) (two aspects whose postures of one leg run into one "
                 "proven fold cell of a common boundary leaf)")
    return "\n".join(lines)
