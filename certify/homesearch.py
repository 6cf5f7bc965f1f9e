"""The home aspect first: a search that cuts boxes only where the home mode's region has its edge.

A full map cuts every box in which any working mode is still undecided, so
its cost grows with every mode's singular surfaces (hundreds of modes for
some designs).  A designer first wants the home aspect: the poses reachable
from home without meeting a singularity.  This search grows it:

1. X0 is cut into a coarse tiling, each box deciding only the home mode
   (the postures holding the home curvatures, where they do);
2. the leaf holding the home pose is cut until the home mode (the postures
   holding the home curvatures) is proven regular in it;
3. the aspect grows face by face, in waves (every member on its edge at
   once, so a wave's boxes can be examined in parallel): across a face, each leg's posture
   continues into the neighbour's posture cell holding the same root
   (``certify.data.same_root``); a neighbour where that mode is proven
   regular joins; one where it is not (or where a posture does not provably
   continue) is cut, and its halves looked at again, until it joins or is
   no wider than eps: then it is a wall (type I, type II, a limit, or
   undecided: the honest error bar).  A tile the aspect reaches that was not
   decided for the followed mode (a coarse tile, or one decided for another
   member's postures) is decided for it first.

Boxes away from the aspect's edge stay coarse.  The halves of a box cut
for the aspect's sake decide only the mode being followed (its postures
continue the member's, ``certify.engine.ModeProblem.leaf_now(wanted=...)``);
their other modes are left undecided unless their cells alone say more,
since proving them would cost as much again for each mode and answer a
question nobody asked of the search.  For the same reason a leg's
unresolved cells that cannot hold the followed root (they do not overlap
its cell) are not refined in those halves.  Every leaf's claims are what the full
problem proves of it, so the result is a map like any other: it tiles X0,
its claims are proven and certified, and ``regions.aspect.home_aspect``
finds the same aspect in it.
"""

from __future__ import annotations

from dataclasses import dataclass

from .box import Box, depths_for
from .data import CellKind, Leaf, Status, open_cells, same_root
from .parallel import few_collections
from .paver import Node, Split, built, tree_order

__all__ = ["grow_home_aspect", "HomeSearch", "COARSE_FRACTION", "examine_boxes"]

COARSE_FRACTION = 1 / 8     # the first tiling: boxes about this fraction of X0 per axis
CHUNKS_PER_WORKER = 4       # a wave's boxes go to each worker in this many tasks: busy to the end, few messages
# fewer boxes a worker than this are examined here: the search towards the home pose cuts one box at a
# time, and workers would examine its halves with none of the memos this process has of their parent
SMALL_WAVE = 4


@dataclass
class _Tile:
    leaf: Leaf
    split: Split | None         # how to cut it (None: it was finest at the resolution it was examined at)
    inherited: object           # what the parent proved (``Node.state``), to examine it again (None: never)
    wanted: object              # the modes its examination decided (None: every mode)


class _Tree:
    """Every box of the search's bisection tree by its path, to find a tile's face neighbours by descent.

    Tiles are the tree's current leaves; a cut adds two children.  A tile's
    neighbours are found from the root down, into the nodes whose closed box
    meets the tile's: the cost is the depth times the boxes touching it, not
    the number of tiles.
    """

    def __init__(self, root: Box):
        self.root = root.path
        self.boxes: dict[str, Box] = {root.path: root}
        self.children: dict[str, list[str]] = {}

    def add(self, box: Box) -> None:
        if box.path not in self.boxes and box.path != self.root:
            self.children.setdefault(box.path[:-1], []).append(box.path)
        self.boxes[box.path] = box

    def neighbours(self, box: Box, tiles: dict):
        """Paths of the tiles sharing a piece of a face of positive area with the box."""
        found = set()
        (x0, y0, z0), (x1, y1, z1) = box.lo, box.hi
        boxes, children = self.boxes, self.children
        stack = [self.root]
        while stack:
            path = stack.pop()
            node = boxes[path]
            (a0, b0, c0), (a1, b1, c1) = node.lo, node.hi
            if a0 > x1 or x0 > a1 or b0 > y1 or y0 > b1 or c0 > z1 or z0 > c1:
                continue            # the closed boxes do not meet
            if path in tiles:
                if path != box.path and _share_face(node, box):
                    found.add(path)
                continue
            stack += children.get(path, ())
        return found


def _share_face(a: Box, b: Box) -> bool:
    """The closed boxes share a piece of a face of positive area."""
    for axis in range(3):
        if a.hi[axis] == b.lo[axis] or a.lo[axis] == b.hi[axis]:
            if all(max(a.lo[i], b.lo[i]) < min(a.hi[i], b.hi[i]) for i in range(3) if i != axis):
                return True
    return False


def _follow(cells, leaf: Leaf):
    """The mode of ``leaf`` whose postures hold the same roots as ``cells``, or None."""
    if len(leaf.legs) != 3:
        return None
    idx = []
    for cell, leg in zip(cells, leaf.legs):
        opens = open_cells(leg)
        match = [j for j, c in enumerate(opens) if same_root(cell, c)]
        if len(match) != 1:
            return None
        idx.append(match[0])
    idx = tuple(idx)
    return next((m for m in leaf.modes if m.postures == idx), None)


@dataclass(frozen=True)
class _SameRoots:
    """Wanted: the modes whose postures hold the same roots as ``cells`` (the mode being followed).

    ``eager``: the box is cut only until those roots have cells in it, so the engine refines the
    unresolved cells that may hold them over the box's own image at once (``ModeProblem._cells``).
    """

    cells: tuple
    eager = True

    def __call__(self, cells) -> bool:
        return all(same_root(a, b) for a, b in zip(self.cells, cells))

    def meets(self, i: int, cell) -> bool:
        """Leg i's unresolved ``cell``, refined, can give a posture cell that ``same_root`` matches.

        Its pieces lie inside it, so none overlaps the followed cell unless the cell itself does.
        """
        return self.cells[i].overlaps(cell)


@dataclass(frozen=True)
class _HoldsCurvatures:
    """Wanted: the modes whose posture cells hold these curvatures (the home mode)."""

    curvatures: tuple

    def __call__(self, cells) -> bool:
        return all(c.kind == CellKind.POSTURE and c.holds(k) for c, k in zip(cells, self.curvatures))

    def meets(self, i: int, cell) -> bool:
        return cell.holds(self.curvatures[i])


def _mode_cells(leaf: Leaf, postures):
    return [open_cells(leg)[j] for leg, j in zip(leaf.legs, postures)]


def grow_home_aspect(problem, root: Box, eps, home_pose, home_curvatures, coarse=COARSE_FRACTION, relevant=None,
                     every_mode=False, executor=None):
    """The leaves of X0 with the home aspect grown to resolution ``eps`` (see the module docstring).

    ``problem``: a ``certify.engine.ModeProblem``; ``home_curvatures``: one curvature per leg, the home
    posture's root at the home pose (floats: they only pick the cells, which are proven).
    ``relevant(box)``: where the aspect's edge is worth resolving (default everywhere); a tile for which
    it is false is never cut for the aspect's sake (a zone search resolves only what its zone meets).
    ``every_mode``: the coarse tiles decide every mode (see ``HomeSearch``), not only the home mode.
    ``executor``: examines the boxes of each wave in parallel (``certify.parallel``; the same leaves
    for any number of workers).
    Returns (leaves in tree order, the number of boxes examined).
    """
    search = HomeSearch(root, home_pose, home_curvatures, coarse, every_mode, executor)
    leaves = search.grow(problem, eps, relevant)
    return leaves, search.examined


@few_collections()               # the problem's memos are long-lived: see ``parallel.COLLECT_AFTER``
def examine_boxes(spec, items) -> list:
    """Worker side: ``leaf_now`` of each (node, finest, wanted) of the problem ``spec`` builds."""
    problem = built(spec)
    return [problem.leaf_now(node, finest, wanted) for node, finest, wanted in items]


class HomeSearch:
    """The home aspect's search, resumable at a finer resolution (a zone search's rounds share one tree).

    ``grow(problem, eps, relevant)`` resolves the aspect's edge down to ``eps`` where ``relevant``
    says so; a later call with a smaller eps (and a problem built for it: its depths) goes on from
    the tiles as they are.  A tile that was finest at the last resolution is looked at again from
    what its parent proved before it is cut; every other tile, and the aspect found so far, is kept.
    So the work of a round is only what its finer resolution adds.

    The aspect grows in waves: every member on the aspect's edge looks at its neighbours at once,
    and the boxes a wave examines (neighbours decided again for the followed mode, the halves of
    the tiles it cuts) go to ``executor`` together.  An examination depends on its box, what the
    box inherited and the modes wanted alone, and a wave's results are applied in a fixed order,
    so the leaves are the same for any number of workers.
    """

    def __init__(self, root: Box, home_pose, home_curvatures, coarse=COARSE_FRACTION, every_mode=False,
                 executor=None):
        self.root = root
        self.home_pose = home_pose
        self.holds_home = _HoldsCurvatures(tuple(home_curvatures))
        self.coarse = coarse
        # True: the coarse tiling decides every mode, as a map of the whole problem would (engine 7 and
        # before; the same aspects, at twice the cost where modes are many: 3-FPR's home search at eps
        # 1/16, 47.0 s of CPU against 19.2 s, 3-RPF 26.1 s against 11.9 s)
        self.every_mode = every_mode
        self.executor = executor
        self.tiles: dict[str, _Tile] = {}
        self.tree = _Tree(root)
        self.examined = 0
        self.members: dict[str, list] = {}      # tile path -> the followed mode's cells there
        self.walls: set[str] = set()            # members next to a tile that was not joined nor cut

    @few_collections()
    def grow(self, problem, eps, relevant=None, refined=None, home_only: bool = False) -> list[Leaf]:
        """The leaves (tree order) with the aspect's edge resolved to ``eps`` where ``relevant``.

        ``refined(box)``: where a finest box gets its last refinements (folds and type II walls proven,
        cells cut over its own image; default: where ``relevant``).  ``home_only``: no coarse tiling and
        no growth: X0 cut only towards the home pose, until the home mode is proven regular in the leaf
        holding it (a zone through the legs needs no more of the map); a later call grows the aspect
        from that leaf as usual.
        """
        relevant = relevant or (lambda box: True)
        refined = refined or relevant
        depths = depths_for(self.root, eps)
        tiles, members = self.tiles, self.members

        def finest(box: Box) -> bool:
            return all(box.depth(a) >= d for a, d in enumerate(depths))

        def place(nodes: list[tuple[Node, object]]) -> None:
            """Examine the (node, wanted) pairs (in parallel) and keep them as tiles, in their order."""
            # a finest box's last refinements (folds proven, cells cut over its own image) only where it matters
            items = [(node, finest(node.box) and refined(node.box), wanted) for node, wanted in nodes]
            for (node, _, wanted), (leaf, split) in zip(items, self._examine(problem, items)):
                self.examined += 1
                self.tree.add(node.box)
                self._keep(node, leaf, split, wanted)

        def cut(cuts: dict[str, object]) -> None:
            """Cut the tiles (path -> wanted); their halves decide only the modes ``wanted`` accepts."""
            popped = {path: tiles.pop(path) for path in cuts}
            # finest at an earlier resolution: how to cut it, from its parent's proofs
            again = [path for path, tile in popped.items() if tile.split is None]
            place([(Node(popped[path].leaf.box, popped[path].inherited), cuts[path]) for path in again])
            for path in again:
                popped[path] = tiles.pop(path)
            halves = []
            for path, tile in popped.items():
                lo, hi = tile.leaf.box.split(tile.split.axis)
                halves += [(Node(lo, tile.split.state), cuts[path]), (Node(hi, tile.split.state), cuts[path])]
            place(halves)

        if not tiles:
            if home_only:
                place([(problem.root(self.root), self.holds_home)])
            else:
                self._coarse_tiling(problem, depths, finest)
        if not members:
            # the home leaf, cut until the home mode is proven regular in it
            while True:
                path = next((p for p, t in tiles.items() if t.leaf.box.contains(self.home_pose)), None)
                if path is None:
                    break
                tile = tiles[path]
                mode = _home_mode(tile.leaf, self.holds_home.curvatures)
                if mode is not None and mode.status == Status.REGULAR:
                    members[path] = _mode_cells(tile.leaf, mode.postures)
                    self.walls.add(path)
                    break
                if finest(tile.leaf.box):
                    break
                cut({path: self.holds_home})
        if not members or home_only:
            return tree_order([t.leaf for t in tiles.values()])

        # grow the aspect in waves, from the members whose edge may move at this resolution
        edge = sorted(self.walls)
        self.walls = set()
        while edge:
            pairs = [(path, other) for path in edge if path in tiles
                     for other in sorted(self.tree.neighbours(tiles[path].leaf.box, tiles)) if other not in members]
            # 1. neighbours not yet decided for the mode followed into them: examined for it (the first member's)
            again: dict[str, _SameRoots] = {}
            for path, other in pairs:
                tile = tiles[other]
                if other not in again and not self._decided(tile, _follow(members[path], tile.leaf), members[path]):
                    again[other] = _SameRoots(tuple(members[path]))
            place([(Node(tiles[p].leaf.box, tiles[p].inherited), wanted) for p, wanted in again.items()])
            # 2. each neighbour joins the aspect, is cut (its halves looked at in the next wave), or is a wall
            nxt: set[str] = set()
            cuts: dict[str, _SameRoots] = {}
            for path, other in pairs:
                cells = members[path]
                if other in members:
                    continue
                if other in cuts:
                    nxt.add(path)
                    continue
                tile = tiles[other]
                mode = _follow(cells, tile.leaf)
                if not self._decided(tile, mode, cells):
                    nxt.add(path)             # examined for another member's roots: for these in the next wave
                    continue
                if mode is not None and mode.status == Status.REGULAR:
                    members[other] = _mode_cells(tile.leaf, mode.postures)
                    nxt.add(other)
                elif not finest(tile.leaf.box) and _worth_cutting(tile.leaf, mode) and relevant(tile.leaf.box):
                    cuts[other] = _SameRoots(tuple(cells))
                    nxt.add(path)             # look again at this member's new neighbours
                else:
                    self.walls.add(path)
            cut(cuts)
            edge = sorted(nxt)
        return tree_order([t.leaf for t in tiles.values()])

    def _decided(self, tile: _Tile, mode, cells) -> bool:
        """The tile says what it can of ``mode``, the one continuing ``cells`` (``_follow``): nothing is left to
        decide again."""
        return self.every_mode or (mode is not None and mode.status != Status.UNDECIDED) or \
            _decided_for(tile, mode, cells)

    def _examine(self, problem, items) -> list:
        """``problem.leaf_now`` of each (node, finest, wanted), on the executor's workers when there are several."""
        workers = getattr(self.executor, "workers", 1)
        if workers <= 1 or len(items) < SMALL_WAVE * workers:
            return [problem.leaf_now(*item) for item in items]
        size = -(-len(items) // (CHUNKS_PER_WORKER * workers))
        futures = [self.executor.submit(examine_boxes, problem.spec, items[n:n + size])
                   for n in range(0, len(items), size)]
        return [out for fut in futures for out in fut.result()]

    def _coarse_tiling(self, problem, depths, finest) -> None:
        """X0 cut breadth first down to the coarse depths, each box deciding the home mode (every mode if
        ``every_mode``)."""
        coarse_depths = tuple(min(c, d) for c, d in
                              zip(depths_for(self.root, tuple(w * self.coarse for w in self.root.widths)), depths))
        wanted = None if self.every_mode else self.holds_home
        level = [problem.root(self.root)]
        while level:
            nxt = []
            items = [(node, finest(node.box), wanted) for node in level]
            for node, (leaf, split) in zip(level, self._examine(problem, items)):
                self.examined += 1
                coarse_done = all(node.box.depth(a) >= d for a, d in enumerate(coarse_depths))
                self.tree.add(node.box)
                if not coarse_done and split is not None and not _final(leaf):
                    axis = split.axis
                    if node.box.depth(axis) >= coarse_depths[axis]:
                        # the engine's choice (it may cut down to eps) is past the coarse depth on that axis:
                        # the coarsest other, so that coarse tiles stay coarse (the growth cuts them where the
                        # aspect needs it).  Home scope at eps 1/32, all nine examples: the same aspects, up to
                        # 75 % fewer leaves, 153.7 s against 187.3 for the nine with 2 workers
                        axis = min((a for a in range(3) if node.box.depth(a) < coarse_depths[a]),
                                   key=lambda a: node.box.depth(a) / max(coarse_depths[a], 1))
                    lo, hi = node.box.split(axis)
                    nxt += [Node(lo, split.state), Node(hi, split.state)]
                else:
                    self._keep(node, leaf, split, wanted)
            level = nxt

    def _keep(self, node: Node, leaf: Leaf, split, wanted) -> _Tile:
        """The examined box as a tile, with what it needs to be examined again: a finest one (to cut it at a
        finer resolution), and any where the aspect may ask it for another mode (not ``every_mode``)."""
        again = split is None or not self.every_mode
        self.tiles[node.box.path] = _Tile(leaf, split, node.state if again else None, wanted)
        return self.tiles[node.box.path]


def _decided_for(tile: _Tile, mode, cells) -> bool:
    """The tile's examination decided ``mode``, the one continuing the member's ``cells`` (asked of the
    tile's own cells: "same root" is not transitive), or it cannot be examined again.  Where no mode
    continues them (``mode`` None), it was decided for them if it was examined for these very roots."""
    if tile.wanted is None or tile.inherited is None:
        return True
    if mode is None:
        return isinstance(tile.wanted, _SameRoots) and tile.wanted(cells)
    return tile.wanted(_mode_cells(tile.leaf, mode.postures))


def _final(leaf: Leaf) -> bool:
    """Every mode proven regular or unreachable, every cell proven: no smaller box says more."""
    return all(c.kind in (CellKind.FREE, CellKind.POSTURE) for leg in leaf.legs for c in leg) and \
        all(m.status in (Status.REGULAR, Status.UNREACHABLE) for m in leaf.modes)


def _worth_cutting(leaf: Leaf, mode) -> bool:
    """A neighbour is cut unless it is proven to end the aspect for good (no mode: no leg closes)."""
    return bool(leaf.modes) and (mode is None or mode.status != Status.UNREACHABLE)


def _home_mode(leaf: Leaf, curvatures):
    """The mode of the leaf whose cells hold the home curvatures (None if a leg has no such cell)."""
    if len(leaf.legs) != 3:
        return None
    idx = []
    for leg, k in zip(leaf.legs, curvatures):
        opens = open_cells(leg)
        holding = [j for j, c in enumerate(opens) if c.kind == CellKind.POSTURE and c.holds(k)]
        if len(holding) != 1:
            return None
        idx.append(holding[0])
    return next((m for m in leaf.modes if m.postures == tuple(idx)), None)
