"""The branch-and-bound search: bisect X0 until every working mode is decided or eps is reached.

Each box inherits what its parent proved (a claim over a box holds over
every sub-box): proven leg cells, and the modes already ``regular`` or
``unreachable``.  Only what is still open is re-examined, so the work per
box is proportional to what is undecided there.  A box is a leaf when every
mode of it is ``regular`` or ``unreachable`` (or it has no working mode at
all), or when it is no wider than ``eps`` on every axis; at that size the
presence proofs are tried on what is left (``type1``, ``type2``, ``limit``),
and anything still unproven is ``undecided``.

Statuses of a mode in a leaf:

``regular``      postures proven, within limits, ``det J`` of proven sign over the box;
``unreachable``  a posture proven outside its stroke limits over the whole box;
``type1``        a type I singularity of a posture of the mode is proven inside;
``type2``        ``det J`` proven to take both signs at two poses of the box on the mode's branches;
``limit``        a posture proven to cross its curvature or stroke limit inside the box;
``undecided``    nothing of the above proven (only at ``eps``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from itertools import product

from flint import arb
from pcr_certify.symbolic import _generated
from pcr_certify.symbolic._generated import det3
from pcr_certify.symbolic.numeric import SCALAR
from pcr_certify.symbolic.robot import Robot

from .box import SPLIT_RATIO, Box, depths_for
from .data import FINAL, STATUSES, Leaf, ModeResult, RunStats, Settings, Status, open_cells  # noqa: F401
from .enclosure import Branch, branch, det_at_point, det_range, pose_branch
from .interval import ball, midpoint, precision, sign
from .legs import FOLD, LIMIT, POSTURE, UNRESOLVED, BoxContext, Cell, LegSolver
from .paving import PoseDetJ, pave_sign

REGULAR, TYPE1, TYPE2, LIMIT_STATUS, UNREACHABLE, UNDECIDED = Status

ENGINE_VERSION = "1"


@dataclass
class _Node:
    box: Box
    legs: list[list[Cell]]
    inherited: dict = field(default_factory=dict)   # mode key -> ModeResult (final statuses only)


class Engine:
    """Certifies a robot's pose boxes; the robot and the settings are data passed in."""

    def __init__(self, robot: Robot, settings: Settings):
        self.robot = robot
        self.settings = settings
        self.solvers = [LegSolver(leg) for leg in robot.legs]
        self.stats = RunStats()
        self.depths = (0, 0, 0)
        self.pose_only = not getattr(_generated, f"{robot.design}_ROW_USES_K")
        self._bits = settings.precision      # the working precision of the box being processed

    # -- the search -----------------------------------------------------------
    def run(self, root: Box, progress=None, workers: int = 1) -> list[Leaf]:
        """The whole map of ``root``, in this process (see ``certify.distribute`` for many)."""
        if self.settings.type2_only:
            return self._run_type2_only(root, progress, workers)
        start = time.monotonic()
        self.prepare(root)
        deadline = None if self.settings.time_limit is None else time.time() + self.settings.time_limit
        leaves, boxes = self.subtree(self.root_node(root), deadline, self.settings.max_boxes, progress)
        self.stats.boxes = boxes
        return self.finish(leaves, start)

    def prepare(self, root: Box) -> None:
        self.depths = depths_for(root, self.settings.eps)

    def root_node(self, root: Box) -> "_Node":
        return _Node(root, [s.initial() for s in self.solvers])

    def finish(self, leaves: list[Leaf], start: float) -> list[Leaf]:
        """Leaves in depth-first order of the bisection tree, whatever order they came in."""
        tree_order(leaves)
        self.stats.leaves = len(leaves)
        self.stats.seconds = time.monotonic() - start
        return leaves

    def subtree(self, node: "_Node", deadline: float | None = None, max_boxes: int | None = None,
                progress=None) -> tuple[list[Leaf], int]:
        """Depth-first search below ``node``: its leaves and the number of boxes examined.

        A box's outcome depends on the box and what its parent proved only, so
        subtrees are independent: searched here or anywhere else, in any
        order, they give the same leaves.  ``deadline`` (``time.time()``) and
        ``max_boxes`` end the search early; what is left is ``undecided``.
        """
        leaves: list[Leaf] = []
        stack = [node]
        boxes = 0
        with precision(self.settings.precision):
            while stack:
                spent = self._budget_spent(boxes, max_boxes, deadline)
                if spent:
                    self.stats.stopped_early = spent
                    leaves.extend(self._undecided_leaf(n) for n in stack)
                    break
                n = stack.pop()
                boxes += 1
                leaf, children = self.process(n)
                if leaf is not None and self.settings.escalate and _undecided(leaf):
                    leaf = self._escalated(n, leaf)
                if leaf is not None:
                    leaves.append(leaf)
                    if progress is not None:
                        progress(leaf)
                stack.extend(reversed(children))
        return leaves, boxes

    def _escalated(self, node: "_Node", leaf: Leaf) -> Leaf:
        """An eps-leaf with undecided modes, processed again at twice the precision; the better one.

        Near a singularity the enclosures are sums of nearly cancelling terms,
        and at 53 bits their rounding can be what keeps a sign from being
        proven.  The leaf records the precision its claims were proven at.
        """
        bits = 2 * self.settings.precision
        self._bits = bits
        try:
            with precision(bits):
                again, _ = self.process(node)
        finally:
            self._bits = self.settings.precision
        return again if _undecided(again) < _undecided(leaf) else leaf

    def frontier(self, root: Box, size: int) -> tuple[list[Leaf], list["_Node"], int]:
        """Breadth-first from ``root`` until ``size`` open subtrees (or none) are left.

        Returns the leaves met on the way, the open nodes in tree order, and
        the boxes examined.  The nodes are the units of work handed out.
        """
        leaves: list[Leaf] = []
        nodes = [self.root_node(root)]
        boxes = 0
        with precision(self.settings.precision):
            while nodes and len(nodes) < size:
                nxt = []
                for n in nodes:
                    boxes += 1
                    leaf, children = self.process(n)
                    if leaf is not None:
                        leaves.append(leaf)
                    nxt.extend(children)
                nodes = nxt
        return leaves, nodes, boxes

    def _run_type2_only(self, root: Box, progress=None, workers: int = 1) -> list[Leaf]:
        """det J's sign alone, for designs where it is a function of the pose (certify.paving)."""
        if not self.pose_only:
            raise ValueError(f"{self.robot.design_name}: det J depends on the postures; type2_only needs "
                             "3-RFR, 3-RFP or 3-PFR")
        start = time.monotonic()
        self.depths = depths_for(root, self.settings.eps)
        with precision(self.settings.precision):
            paved, self.stats.boxes = pave_sign(PoseDetJ(self.robot), root, self.depths, SPLIT_RATIO,
                                                  workers=workers)
        leaves = [Leaf(p.box, [], [ModeResult(None, p.status, p.sign, p.witness)], self.settings.precision)
                  for p in paved]
        tree_order(leaves)
        self.stats.leaves = len(leaves)
        self.stats.seconds = time.monotonic() - start
        return leaves

    @staticmethod
    def _budget_spent(boxes: int, max_boxes: int | None, deadline: float | None) -> str | None:
        if max_boxes is not None and boxes >= max_boxes:
            return "max_boxes"
        if deadline is not None and time.time() >= deadline:
            return "time_limit"
        return None

    def _undecided_leaf(self, node: _Node) -> Leaf:
        """A box the budget did not reach: everything not already final is undecided."""
        lists = [open_cells(leg) for leg in node.legs]
        modes = []
        for idx in product(*(range(len(lst)) for lst in lists)):
            key = tuple(lists[i][j].key for i, j in enumerate(idx))
            prior = node.inherited.get(key)
            if self._wanted(idx):
                modes.append(ModeResult(idx, prior.status, prior.sign) if prior else ModeResult(idx, UNDECIDED))
        return Leaf(node.box, node.legs, modes, self.settings.precision)

    def _wanted(self, idx) -> bool:
        return self.settings.postures is None or idx in self.settings.postures

    def at_eps(self, box: Box) -> bool:
        return all(box.depth(a) >= d for a, d in enumerate(self.depths))

    def process(self, node: _Node) -> tuple[Leaf | None, list[_Node]]:
        box = node.box
        ctx = BoxContext.of(box)
        hints: list = []
        finest = self.at_eps(box)
        legs = [solver.analyse(ctx, cells, hints, thorough=finest) for solver, cells in zip(self.solvers, node.legs)]
        if finest:
            legs = [solver.prove_presence(ctx, box, cells) for solver, cells in zip(self.solvers, legs)]
        lists = [open_cells(leg) for leg in legs]
        if any(not lst for lst in lists):        # some leg cannot close anywhere in the box
            return Leaf(box, legs, [], self._bits), []

        branches: dict = {}
        modes: list[ModeResult] = []
        finals: dict = {}
        points = None
        for idx in product(*(range(len(lst)) for lst in lists)):
            if not self._wanted(idx):
                continue
            cells = [lists[i][j] for i, j in enumerate(idx)]
            key = tuple(c.key for c in cells)
            prior = node.inherited.get(key)
            if prior is not None:
                result = ModeResult(idx, prior.status, prior.sign)
            else:
                result = self._mode(idx, cells, ctx, branches, hints)
                if result.status == UNDECIDED and finest:
                    if points is None:
                        points = _witness_grid(box)
                    result = (self._type2_witness(idx, cells, points, branches)
                              or self._covered_regular(idx, cells, box, points, branches) or result)
            modes.append(result)
            if result.status in FINAL:
                finals[key] = result
        # postures tightened in this box pass their tighter hulls on to the leaf and the children
        legs = [[branches.get(("tight", i, c.key), c) for c in leg] for i, leg in enumerate(legs)]
        all_final = all(m.status in FINAL for m in modes) and all(c.proven for leg in legs for c in leg)
        if all_final or finest:
            return Leaf(box, legs, modes, self._bits), []
        axis = self._split_axis(box, hints)
        return None, [_Node(child, legs, finals) for child in box.split(axis)]

    # -- one working mode -----------------------------------------------------
    def _mode(self, idx, cells: list[Cell], ctx: BoxContext, branches: dict, hints) -> ModeResult:
        kinds = {c.kind for c in cells}
        if UNRESOLVED in kinds:
            return ModeResult(idx, UNDECIDED)
        if FOLD in kinds:
            return ModeResult(idx, TYPE1)
        if LIMIT in kinds:
            return ModeResult(idx, LIMIT_STATUS)
        limits = [self._stroke_status(i, c, ctx) for i, c in enumerate(cells)]
        if UNREACHABLE in limits:
            return ModeResult(idx, UNREACHABLE)
        if UNDECIDED in limits:
            return ModeResult(idx, UNDECIDED)
        if self.pose_only:       # det J is one function of the pose for every mode: once per box
            if "pose-only" not in branches:
                bs = tuple(pose_branch(solver.enc, ctx.X, ctx.centre, ctx.deltas) for solver in self.solvers)
                branches["pose-only"] = det_range(bs, ctx.deltas)
            D, grad = branches["pose-only"]
        else:
            bs = tuple(self._branch(i, c, ctx, branches) for i, c in enumerate(cells))
            D, grad = det_range(bs, ctx.deltas)
        s = sign(D)
        if s:
            return ModeResult(idx, REGULAR, s)
        if all(g.is_finite() for g in grad):
            hints.append(tuple(float(g.abs_upper()) * w for g, w in zip(grad, ctx.widths)))
        return ModeResult(idx, UNDECIDED)

    def _branch(self, i: int, cell: Cell, ctx: BoxContext, cache: dict) -> Branch:
        """det J's view of one posture over this box, after tightening its root hull to the box."""
        key = (i, cell.key)
        if key not in cache:
            solver = self.solvers[i]
            tight = solver.tighten(ctx, cell)
            k_centre = solver.root_at(ctx.centre, tight)
            cache[key] = branch(solver.enc, ctx.X, ctx.centre, ctx.deltas, tight.tight, k_centre)
            cache[("tight", i, cell.key)] = tight
        return cache[key]

    def _stroke_status(self, i: int, cell: Cell, ctx: BoxContext) -> str:
        leg = self.robot.legs[i]
        if leg.stroke_limits is None:
            return REGULAR
        enc = self.solvers[i].enc
        T = ball(*cell.tight)
        s_box = enc.stroke_gradient(*ctx.X, T)[0]
        lo, hi = (arb(v) for v in leg.stroke_limits)
        if s_box > lo and s_box < hi:
            return REGULAR
        if s_box < lo or s_box > hi:
            return UNREACHABLE
        return UNDECIDED

    def _type2_witness(self, idx, cells, points, cache) -> ModeResult | None:
        """det J of the mode proven > 0 at one pose of the box and < 0 at another.

        Float det J at every candidate pose picks the most positive and the
        most negative; Arb then proves the two signs (roots enclosed at those
        poses inside the mode's proven posture cells, det J at them).  Along
        the segment between them the branches are continuous (the cells'
        proofs cover the whole box), so det J vanishes in between.
        """
        if any(c.kind != POSTURE for c in cells):
            return None
        if self.pose_only:
            if "pose-only witness" not in cache:
                cache["pose-only witness"] = self._witness(cells, points, cache)
            found = cache["pose-only witness"]
        else:
            found = self._witness(cells, points, cache)
        if found is None:
            return None
        return ModeResult(idx, TYPE2, witness=((found[1], 1), (found[-1], -1)))

    def _float_dets(self, cells, points, cache) -> list[float]:
        """det J (floats, steering only) at the candidate poses, on these postures."""
        key = ("float-dets", "pose-only" if self.pose_only else tuple(c.key for c in cells))
        if key not in cache:
            values = []
            for p in points:
                rows = []
                for i, c in enumerate(cells):
                    k = self._float_root(i, c, p, cache)
                    rows += self.solvers[i].float_row(p, k)
                values.append(float(det3(SCALAR, *rows)))
            cache[key] = values
        return cache[key]

    def _covered_regular(self, idx, cells, box: Box, points, cache) -> ModeResult | None:
        """``regular`` proven on a cover of the leaf by its 2 x 2 x 2 sub-boxes, all of one sign.

        A leaf at eps is not split further, but its claim may be proven piece
        by piece: each sub-box gets its own tightened posture hulls and det J
        enclosure (the cells' proofs hold on every sub-box).  Tried only when
        the floats show no sign change; the verifier re-proves it on its own
        cover.
        """
        if any(c.kind != POSTURE for c in cells):
            return None
        values = self._float_dets(cells, points, cache)
        if not (min(values) > 0 or max(values) < 0):
            return None
        want = 1 if values[0] > 0 else -1
        for sub in _cover(box):
            ctx = BoxContext.of(sub)
            if self.pose_only:
                key = ("cover", sub.lo, sub.hi)
                if key not in cache:
                    bs = tuple(pose_branch(solver.enc, ctx.X, ctx.centre, ctx.deltas) for solver in self.solvers)
                    cache[key] = det_range(bs, ctx.deltas)[0]
                D = cache[key]
            else:
                sub_cache = cache.setdefault(("cover", sub.lo, sub.hi), {})
                bs = tuple(self._branch(i, c, ctx, sub_cache) for i, c in enumerate(cells))
                D = det_range(bs, ctx.deltas)[0]
            if sign(D) != want:
                return None
        return ModeResult(idx, REGULAR, want)

    def _witness(self, cells, points, cache):
        """Two poses of the box with det J proven > 0 and < 0 on these postures, or None."""
        values = self._float_dets(cells, points, cache)
        hi_i = max(range(len(points)), key=lambda n: values[n])
        lo_i = min(range(len(points)), key=lambda n: values[n])
        if not (values[hi_i] > 0 > values[lo_i]):
            return None
        found = {}
        for n in (hi_i, lo_i):
            p = points[n]
            rows = []
            for i, c in enumerate(cells):
                key = ("root", i, c.key, p)
                if key not in cache:
                    cache[key] = self.solvers[i].root_at(p, c)
                g = self.solvers[i].enc.gradient(*(arb(v) for v in p), cache[key])
                rows += [self.solvers[i].enc.factor * g[1 + j] for j in range(3)]
            found[sign(det_at_point(rows))] = p
        return found if 1 in found and -1 in found else None

    def det_sign_at(self, cells: list[Cell], pose) -> int:
        """det J's proven sign at one exact pose of a leaf, on the postures of ``cells`` (0: unproven).

        Each root is enclosed at the pose inside its proven posture cell, then
        the rows and det J are evaluated on those balls.
        """
        with precision(self.settings.precision):
            rows = []
            for i, c in enumerate(cells):
                k = self.solvers[i].root_at(pose, c) if c.kind == POSTURE else arb(0)
                g = self.solvers[i].enc.gradient(*(arb(v) for v in pose), k)
                rows += [self.solvers[i].enc.factor * g[1 + j] for j in range(3)]
            return sign(det_at_point(rows))

    def float_det_at(self, cells: list[Cell], pose) -> float:
        """The same in floats (steering only)."""
        rows = []
        for i, c in enumerate(cells):
            lo, hi = c.tight or (c.lo, c.hi)
            k = self.solvers[i].float_root(pose, lo, hi) if c.kind == POSTURE else 0.0
            rows += self.solvers[i].float_row(pose, k)
        return float(det3(SCALAR, *rows))

    def _float_root(self, i, cell, p, cache) -> float:
        key = ("float-root", i, cell.key, p)
        if key not in cache:
            lo, hi = cell.tight
            cache[key] = self.solvers[i].float_root(p, lo, hi)
        return cache[key]

    def _split_axis(self, box: Box, hints) -> int:
        open_axes = [a for a in range(3) if box.depth(a) < self.depths[a]]
        score = [0.0, 0.0, 0.0]
        for h in hints:
            total = sum(h)
            if total > 0:
                for a in range(3):
                    score[a] += h[a] / total
        if any(score[a] > 0 for a in open_axes):
            return max(open_axes, key=lambda a: score[a])
        return max(open_axes, key=lambda a: self.depths[a] - box.depth(a))


def _undecided(leaf: Leaf) -> int:
    return sum(m.status == UNDECIDED for m in leaf.modes)


def _cover(box: Box) -> list[Box]:
    """The box cut once across each axis: 8 sub-boxes."""
    boxes = [box]
    for axis in range(3):
        boxes = [half for b in boxes for half in b.split(axis)]
    return boxes


def _witness_grid(box: Box) -> list[tuple[float, float, float]]:
    """27 candidate poses: the corners, edge and face midpoints and the centre of the box."""
    axes = [(lo, midpoint(lo, hi), hi) for lo, hi in zip(box.lo, box.hi)]
    return [(x, y, p) for x in axes[0] for y in axes[1] for p in axes[2]]


def tree_order(leaves: list[Leaf]) -> list[Leaf]:
    """Sort leaves, in place, into depth-first order of the bisection tree (lower halves first)."""
    leaves.sort(key=lambda lf: _path_key(lf.box.path))
    return leaves


def _path_key(path: str) -> tuple:
    """Depth-first order of the bisection tree: lower halves first."""
    return tuple(0 if ch.islower() else 1 for ch in path), path
