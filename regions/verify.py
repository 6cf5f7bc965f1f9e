"""The independent checker: re-prove every claim of a region map from the certificates it carries.

It decides every claim with the proof kernel (``certify.kernel``: the
generated formulas evaluated in Arb on the certificate's boxes), the same
kernel the engine's claims were proven by, at the precision the map records
for them; the engine's search, leg solver, atlas and paver are never imported
(a test checks ``sys.modules``).  It searches nothing: every leg box,
curvature cell, hull, cover piece, root interval and witness it checks is
read from the map, and what leaves share is checked once.  The engine also
runs this checker on each leaf before writing it, so a map it produced
honestly always passes; what the checker adds to the engine's own kernel
calls is everything else a map asserts: the tiling, the partitions of the
curvature ranges, the images inside their leg boxes, the mode lists, which
proof serves which leaf, and the file as it was read back.

What is checked, leaf by leaf (the first failure is reported, with its leaf):

* the leaves tile ``X0``: each leaf's bounds are what its bisection path from
  ``X0`` gives, the paths are prefix-free and their volumes add up to 1;
* per leg, the cells partition the curvature range, and each cell's leg box
  holds the image of the leaf in the leg's own coordinates (``w(leaf)``,
  enclosed here), or the leaf itself for a box of poses (the pose frame,
  ``symbolic.frames``: the claim is then proven with the closure in the
  pose); over its leg box a ``free`` cell has g of its sign, a
  ``posture`` cell dg/dk of its sign and g of opposite strict signs at its
  ends and at its hull's ends; a ``fold`` has strictly signed ends and two
  witness poses of the leaf whose root counts (each a partition of the cell
  into proven pieces at that pose) differ; a ``limit`` cell touches the
  end of the curvature range, has a signed inner end, holds one root at
  one witness and none at the other (so g changes sign at the limit inside
  the leaf), and is monotone where it states dg/dk's sign;
* the modes are exactly the products of the legs' open cells (or the run's
  selection); ``regular`` carries a sign proof, proven over the leaf or an
  ancestor (a claim over a box holds over its sub-boxes) along posture
  cells holding the same roots as the leaf's: its pieces tile that box, on
  each the root hulls have signed ends and det J has the stated sign;
  ``type2`` has det J of both signs at two witness poses of the leaf, on
  roots enclosed there; ``type1``/``limit`` contain a fold/limit cell;
  ``unreachable`` has a posture whose stroke is outside its limits.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from itertools import product
from math import prod

from pcr_certify.certify.box import SPLIT_RATIO, Box
from pcr_certify.certify.data import CellKind, Leaf, SignProof, Status, StrokeProof, open_cells, same_root
from pcr_certify.certify.interval import precision
from pcr_certify.certify.kernel import Kernel
from pcr_certify.certify.parallel import few_collections
from pcr_certify.symbolic.frames import is_pose_frame

from .mapfile import MapError

__all__ = ["VerifyError", "Rejection", "Checker", "CheckerSpec", "check_tiling", "verify_leaves",
           "verify_stream", "verify_document", "MapError"]


class VerifyError(Exception):
    def __init__(self, where, why: str):
        self.where, self.why = str(where), why
        super().__init__(f"{self.where}: {why}")


class Rejection(VerifyError):
    """A claim of one leaf that does not hold; ``target`` says which, so the engine can withdraw it.

    ``("cell", leg, index)`` or ``("mode", index)`` or ``("leaf", None)``.
    """

    def __init__(self, where: str, why: str, target=("leaf", None)):
        super().__init__(where, why)
        self.target = target


@dataclass(frozen=True)
class CheckerSpec:
    """What a checker needs, as data (so worker processes can build their own)."""

    robot: object
    root: Box
    selection: frozenset | None = None
    type2_only: bool = False
    split_ratio: float = SPLIT_RATIO     # where the engine cuts boxes (a map records its own): its pieces' paths

    def build(self, kernel: Kernel | None = None) -> "Checker":
        return Checker(self.robot, self.root, self.selection, self.type2_only, self.split_ratio, kernel)


class Checker:
    """Re-proves a map's claims leaf by leaf with the proof kernel; what several leaves share is checked once."""

    def __init__(self, robot, root: Box, selection=None, type2_only: bool = False, split_ratio: float = SPLIT_RATIO,
                 kernel: Kernel | None = None):
        self.robot = robot
        self.root = root
        self.selection = selection
        self.type2_only = type2_only
        if kernel is not None and kernel.ratio != split_ratio:
            # the kernel cuts a proof's cover pieces: at another ratio it would re-prove other boxes
            raise ValueError(f"the checker's split ratio {split_ratio} is not its kernel's {kernel.ratio}")
        self.kernel = kernel or Kernel(robot, root, split_ratio)
        self.pose_only = self.kernel.pose_only
        self._states: dict = {}      # a leg's list of cells already checked: partition and claims
        if type2_only and not self.pose_only:
            raise VerifyError("settings", f"type2_only, but det J of {robot.design_name} depends on the postures")

    # -- one leaf ---------------------------------------------------------------------------
    def check_leaf(self, leaf: Leaf, where: str = "leaf") -> None:
        """Raise Rejection at the first claim of the leaf that does not hold."""
        with precision(leaf.precision):
            if self.type2_only:
                self._type2_only_leaf(leaf, where)
                return
            if len(leaf.legs) != 3:
                raise Rejection(where, "three legs expected")
            for i, cells in enumerate(leaf.legs):
                self._leg(i, leaf, cells, f"{where}, leg {i + 1}")
            self._modes(leaf, where)

    def _leg(self, i: int, leaf: Leaf, cells, where: str) -> None:
        """Leg i's cells partition its range and hold over their leg boxes (once per list of cells), and the
        leaf's image lies inside each leg box, or the leaf inside each box of poses (per leaf); fold and limit
        witnesses are poses of the leaf."""
        key = (i, tuple(cells), leaf.precision)      # by value: the same cells are the same claims
        known = self._states.get(key)
        if known is None:
            if len(self._states) > 100_000:
                self._states.clear()
            self._partition(i, cells, where)
            known = self._states[key] = {c.over for c in cells if c.kind != CellKind.UNRESOLVED}
        for W in known:
            if not self.kernel.image_inside(i, leaf.box, W):
                j = next(j for j, c in enumerate(cells) if c.over == W and c.kind != CellKind.UNRESOLVED)
                raise Rejection(self._where(where, j, cells[j]), "the leaf is not inside the cell's box of poses"
                                if is_pose_frame(W.lo) else "the leaf's image in the leg's coordinates is not "
                                "inside the cell's leg box", ("cell", i, j))
        for j, cell in enumerate(cells):
            if cell.kind in (CellKind.FOLD, CellKind.LIMIT):
                self._witnesses(i, leaf.box, cell, self._where(where, j, cell), (i, j))

    @staticmethod
    def _where(where: str, j: int, cell) -> str:
        return f"{where}, cell {j} [{cell.lo!r}, {cell.hi!r}] ({cell.kind})"

    def _partition(self, i: int, cells, where: str) -> None:
        kernel = self.kernel
        k_lo, k_hi = self.robot.legs[i].k_range
        if not cells or cells[0].lo != k_lo or cells[-1].hi != k_hi:
            raise Rejection(where, f"cells do not span the curvature range [{k_lo!r}, {k_hi!r}]")
        for a, b in zip(cells, cells[1:]):
            if a.hi != b.lo:
                raise Rejection(where, f"cells [{a.lo!r}, {a.hi!r}] and [{b.lo!r}, {b.hi!r}] do not abut")
        for j, cell in enumerate(cells):
            if not cell.lo < cell.hi:
                raise Rejection(self._where(where, j, cell), "empty cell", ("cell", i, j))
            if cell.kind == CellKind.UNRESOLVED:
                continue
            why = kernel.cell(i, cell, pose_frame=True)
            if why:
                raise Rejection(self._where(where, j, cell), why, ("cell", i, j))

    def _witnesses(self, i: int, box: Box, cell, here: str, target) -> None:
        if not cell.witness or len(cell.witness) != 2:
            raise Rejection(here, "no witness poses", ("cell", *target))
        counts = []
        for wit in cell.witness:
            if not box.contains(wit.pose):
                raise Rejection(here, "a witness pose lies outside the leaf", ("cell", *target))
            n = self.kernel.count(i, wit.pose, cell.lo, cell.hi, wit.cuts)
            if n != wit.count:
                raise Rejection(here, f"at {list(wit.pose)} the root count is not proven to be {wit.count}",
                                ("cell", *target))
            counts.append(n)
        # a fold's ends are signed: counts that differ, by two or more, mean roots met inside.  A limit cell's
        # inner end is signed: counts 0 and 1 mean g changes sign at the limit, so a root reaches it (with dg/dk
        # unsigned the cell may hold more roots elsewhere in the leaf, as an unresolved cell may)
        if counts[0] == counts[1] or (cell.kind == CellKind.LIMIT and sorted(counts) != [0, 1]):
            raise Rejection(here, f"root counts {counts} do not prove a {cell.kind}", ("cell", *target))

    # -- modes ------------------------------------------------------------------------------
    def _modes(self, leaf: Leaf, where: str) -> None:
        opens = [open_cells(cells) for cells in leaf.legs]
        sizes = [len(o) for o in opens]
        seen = [m.postures for m in leaf.modes]
        if self.selection is None:
            expected = set(product(*map(range, sizes))) if len(seen) == prod(sizes) else None
        else:
            expected = {idx for idx in self.selection if all(0 <= i < n for i, n in zip(idx, sizes))}
        if expected is None or len(seen) != len(set(seen)) or set(seen) != expected:
            raise Rejection(where, "the modes listed are not the products of the legs' postures")
        for n, m in enumerate(leaf.modes):
            if m.status == Status.UNDECIDED:
                continue
            cells = [opens[i][j] for i, j in enumerate(m.postures)]
            kinds = {c.kind for c in cells}
            here = _Lazy(where, m)
            target = ("mode", n)
            if m.status == Status.TYPE1:
                if CellKind.FOLD not in kinds:
                    raise Rejection(here, "no proven fold among its postures", target)
            elif m.status == Status.LIMIT:
                if CellKind.LIMIT not in kinds:
                    raise Rejection(here, "no proven limit crossing among its postures", target)
            elif m.status == Status.UNREACHABLE:
                # on a posture cell's hull, or on the hull the mode's StrokeProof gives of one leg's root
                if kinds != {CellKind.POSTURE} or not (
                        any(self.kernel.stroke_outside(i, leaf.box, c) for i, c in enumerate(cells))
                        or (isinstance(m.proof, StrokeProof) and self.kernel.stroke_outside_on(m.proof, leaf.box,
                                                                                              cells))):
                    raise Rejection(here, "no posture proven outside its stroke limits", target)
            elif m.status == Status.REGULAR:
                if kinds != {CellKind.POSTURE} or m.sign not in (1, -1):
                    raise Rejection(here, "a regular mode needs three proven postures and a sign", target)
                self._regular(leaf, cells, m, here, target)
                # on the posture cell's hull, or on the sign proof's hulls of the same root (proven above)
                if not all(self.kernel.stroke_inside(i, leaf.box, c) or self.kernel.stroke_inside_along(m.proof, i)
                           for i, c in enumerate(cells)):
                    raise Rejection(here, "a posture not proven inside its stroke limits", target)
            elif m.status == Status.TYPE2:
                if kinds != {CellKind.POSTURE}:
                    raise Rejection(here, "a type2 claim needs three proven postures", target)
                self._type2(leaf.box, cells, m, here, target)
            else:
                raise Rejection(here, "unknown status", target)

    def _regular(self, leaf: Leaf, cells, m, here: str, target) -> None:
        proof = m.proof
        if not isinstance(proof, SignProof) or proof.sign != m.sign:
            raise Rejection(here, "no sign proof of det J for the stated sign", target)
        if not leaf.box.path.startswith(proof.path):
            raise Rejection(here, "the sign proof is about a box that does not hold the leaf", target)
        if not self.pose_only and (proof.cells is None or not all(same_root(a, b) for a, b in zip(proof.cells, cells))):
            raise Rejection(here, "the sign proof is along postures that are not the leaf's", target)
        why = self.kernel.sign_proof(proof, leaf.box)
        if why:
            raise Rejection(here, why, target)

    def _type2(self, box: Box, cells, m, here: str, target) -> None:
        proofs = m.proof
        if not proofs or len(proofs) != 2 or {p.sign for p in proofs} != {1, -1}:
            raise Rejection(here, "a type2 claim needs two witnesses of opposite signs", target)
        for p in proofs:
            if not box.contains(p.pose):
                raise Rejection(here, f"witness {list(p.pose)} lies outside the leaf", target)
            if self.pose_only != (p.roots is None):
                raise Rejection(here, "witness roots missing or misplaced", target)
            if self.kernel.point_det_sign(p.pose, cells, p.roots) != p.sign:
                raise Rejection(here, f"det J at witness {list(p.pose)} not proven of sign {p.sign:+d}", target)

    def _type2_only_leaf(self, leaf: Leaf, where: str) -> None:
        if leaf.legs or len(leaf.modes) != 1 or leaf.modes[0].postures is not None:
            raise Rejection(where, "a type2_only leaf has no legs and one mode for every posture")
        m = leaf.modes[0]
        here = f"{where} ({m.status})"
        if m.status == Status.REGULAR:
            proof = m.proof
            if not isinstance(proof, SignProof) or proof.sign != m.sign or proof.cells is not None \
                    or not leaf.box.path.startswith(proof.path):
                raise Rejection(here, "no sign proof of det J over the leaf", ("mode", 0))
            why = self.kernel.sign_proof(proof, leaf.box)
            if why:
                raise Rejection(here, why, ("mode", 0))
        elif m.status == Status.TYPE2:
            self._type2(leaf.box, None, m, here, ("mode", 0))
        elif m.status != Status.UNDECIDED:
            raise Rejection(here, "a type2_only map has regular, type2 and undecided leaves only", ("mode", 0))


class _Lazy:
    """Where a mode's claim sits, spelled out only if it is rejected (most leaves are not)."""

    __slots__ = ("where", "mode")

    def __init__(self, where: str, mode):
        self.where, self.mode = where, mode

    def __str__(self) -> str:
        return f"{self.where}, mode {list(self.mode.postures)} ({self.mode.status})"


# -- the whole map ------------------------------------------------------------------------

def check_disjoint(paths) -> list[str]:
    """The leaves' bisection paths name pairwise disjoint boxes of one bisection tree; the paths, sorted.

    Paths are compared as nodes of one tree: a path that is a prefix of another
    overlaps it, and two paths that part at a node must cut it along one axis
    (``bca`` and ``cba`` cut the same box in another order, so a tree holds only
    one of them).  Among sorted paths it is enough to look at neighbours: the
    leaves below a node are contiguous, and every two parting there sit beside
    one another across the boundary of their sub-blocks.
    """
    paths = sorted(paths)
    for a, b in zip(paths, paths[1:]):
        if b.startswith(a):
            raise VerifyError(f"leaf {b!r}", f"overlaps leaf {a!r}")
        n = next(i for i, (x, y) in enumerate(zip(a, b)) if x != y)
        if a[n].lower() != b[n].lower():
            axis = {"a": "x", "b": "y", "c": "phi"}
            raise VerifyError(f"leaf {b!r}", f"cuts box {b[:n]!r} along {axis[b[n].lower()]} where leaf {a!r} cuts it "
                              f"along {axis[a[n].lower()]}: expected the leaves of one bisection of X0 (they may "
                              "overlap)")
    return paths


def check_tiling(root: Box, paths, ratio: float) -> None:
    """The leaves' bisection paths tile X0 (bounds are re-derived from the paths by the reader)."""
    paths = check_disjoint(paths)
    total = sum((Fraction(1, 2 ** len(p)) for p in paths), Fraction(0))
    if total != 1:
        known = set(paths)
        prefixes = {p[:n] for p in paths for n in range(len(p))}
        for p in paths:
            if p:
                sibling = p[:-1] + p[-1].swapcase()
                if sibling not in known and sibling not in prefixes:
                    raise VerifyError(f"leaf {sibling!r}", "missing: its box is covered by no leaf")
        raise VerifyError("leaves", f"do not tile X0 (they cover {float(total):.6g} of it)")


_WORKER: dict = {}


def _check_chunk(spec: CheckerSpec, chunk) -> tuple[int, str, str] | None:
    """Worker side: the first failing leaf of a chunk of (index, leaf) as (index, where, why), or None."""
    checker = _WORKER.get(spec)
    if checker is None:
        _WORKER.clear()
        checker = _WORKER[spec] = spec.build()
    with few_collections():       # the kernel's memos are long-lived: see ``parallel.COLLECT_AFTER``
        for n, leaf in chunk:
            try:
                checker.check_leaf(leaf, f"leaf {n} (path {leaf.box.path!r})")
            except VerifyError as exc:
                return n, exc.where, exc.why
    return None


CHUNK = 256   # leaves per task when checking in parallel


def verify_leaves(spec: CheckerSpec, leaves, executor=None, progress=None, partial: bool = False) -> dict:
    """Check leaves (any iterable of ``Leaf``); raise VerifyError at the first failing one, in map order.

    With an executor of ``certify.parallel`` (more than one worker) chunks of
    leaves are checked in parallel, a few chunks in flight at a time.
    ``partial``: a checkpoint's leaves, which need not tile X0 yet.
    """
    paths: list[str] = []
    bits = 0
    failures = []
    n_leaves = 0

    def numbered():
        nonlocal n_leaves, bits
        for n, leaf in enumerate(leaves):
            paths.append(leaf.box.path)
            bits = max(bits, leaf.precision)
            n_leaves = n + 1
            yield n, leaf

    # the leaves are read (and, with workers, pickled) here, and the kernel's memos are long-lived
    with few_collections():
        if executor is None or getattr(executor, "workers", 1) <= 1:
            checker = spec.build()
            for n, leaf in numbered():
                try:
                    checker.check_leaf(leaf, f"leaf {n} (path {leaf.box.path!r})")
                except VerifyError as exc:
                    failures.append((n, exc.where, exc.why))
                    break
                if progress is not None:
                    progress(n + 1)
        else:
            pending, chunk = [], []
            limit = 4 * executor.workers
            for n, leaf in numbered():
                chunk.append((n, leaf))
                if len(chunk) == CHUNK:
                    pending.append(executor.submit(_check_chunk, spec, chunk))
                    chunk = []
                while len(pending) > limit:
                    r = pending.pop(0).result()
                    if r is not None:
                        failures.append(r)
                if progress is not None:
                    progress(n + 1)
            if chunk:
                pending.append(executor.submit(_check_chunk, spec, chunk))
            failures += [r for r in (p.result() for p in pending) if r is not None]
    if failures:
        _, where, why = min(failures)
        raise VerifyError(where, why)
    if partial:                         # a checkpoint covers part of X0, but never a box twice
        check_disjoint(paths)
    else:
        check_tiling(spec.root, paths, spec.split_ratio)
    return {"leaves": n_leaves, "precision": bits, "design": spec.robot.design_name, "partial": bool(partial)}


def verify_stream(head, leaves, path="<map>", progress=None, executor=None) -> dict:
    """Check a map given as its head (``regions.mapfile.MapHead``) and an iterator of its leaves."""
    spec = head.checker_spec()
    return verify_leaves(spec, leaves, executor, progress, partial=head.partial)


def verify_document(region_map, executor=None, progress=None) -> dict:
    """Check a map held in memory (a ``regions.mapfile.RegionMap``)."""
    return verify_leaves(region_map.checker_spec(), region_map.leaves, executor, progress,
                         partial=getattr(region_map, "partial", False))
