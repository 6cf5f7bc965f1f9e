"""The certification problems the paver solves: every working mode of a robot, or det J's sign alone.

``MapSpec(robot, settings, root, checker)`` is the problem as data; its
``build()`` gives the box test for ``certify.paver.pave``:

* :class:`ModeProblem`, the full map.  Per pose box: each leg's curvature
  cells, taken from the leg box of its own coordinates that holds the box's
  image (``certify.legs.LegAtlas``: proven once, shared by every pose box
  with an image there); the working modes (one posture cell per leg); per
  mode ``regular`` when three postures are proven and det J has a proven
  sign along them, ``unreachable`` (stroke limits), ``type1``/``limit`` (a
  fold/limit cell among its postures), and at the finest boxes ``type2``
  (det J of both signs at two poses) or ``undecided``.  A box inherits what
  its parent proved: cells whose leg box still holds its image, and the
  sign proofs of modes already regular (claims over a box hold over its
  sub-boxes).  det K = k1 k2 k3, so type I is a property of each leg alone,
  decided in the leg's coordinates; only det J needs the whole mode.
* :class:`DetSignProblem`, the ``type2_only`` map of the designs whose det J
  ignores the postures (3-RFR, 3-RFP, 3-PFR): det J's sign alone, steered by
  floats on whole batches of boxes.

Every claim is decided by the proof kernel (``certify.kernel``) from the
certificate that goes into the leaf (``certify.data``: leg boxes, hulls,
root intervals, cover pieces, witnesses); the engine only searches for
certificates worth proving, steered by floats.  Before a leaf leaves the
engine the checker (``spec.checker``, wired in by the application, sharing
the kernel and its memos) checks the whole leaf as ``verify`` will, and
anything it refuses is withdrawn, so an honest map always verifies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import partial
from itertools import product
from operator import attrgetter

import numpy as np
from flint import arb
from flint import ctx as flint_ctx  # Arb's working precision
from pcr_certify.symbolic._generated import LEGS, det3
from pcr_certify.symbolic.frames import is_pose_frame
from pcr_certify.symbolic.numeric import NUMPY
from pcr_certify.symbolic.robot import Robot

from .box import SPLIT_RATIO, Box, depths_for
from .data import (
    FINAL,
    Cell,
    CellKind,
    Leaf,
    LegBox,
    ModeResult,
    Piece,
    PointProof,
    Settings,
    SignProof,
    Status,
    StrokeProof,
    open_cells,
    same_root,
)
from .interval import midpoint, precision, sign
from .kernel import Kernel, pose_only
from .legs import LegAtlas, LegCertifier, WBox, contains, outward
from .paver import Node, Split
from .points import point_proof

__all__ = ["ENGINE_VERSION", "MapSpec", "State", "ModeProblem", "DetSignProblem"]

ENGINE_VERSION = "26"   # 26: a regular mode's posture is within its stroke limits on its posture cell's hull or on
#                          the hulls of its sign proof's pieces (``Kernel.stroke_inside_along``), and a mode whose
#                          strokes the cells leave open gets its det J claim; an unreachable one may carry the hull
#                          of its root over the leaf (``StrokeProof``); where det J ignores the postures, a leg
#                          whose strokes its cells leave open has cells over the box's own image
#                          (``_stroke_cells``): with stroke limits, modes that stayed undecided are decided (no
#                          example has stroke limits: their maps are engine 25's)
#                          25: a limit cell is proven by its witnesses' root counts (one and none) and its signed inner
#                          end, with no need of dg/dk's sign (``LegCertifier._limit``): where a root enters at the
#                          closed circle and dg/dk vanishes there (3-RFP) or nearly (3-FRP), finest boxes are limit
#                          boxes, no longer undecided
#                          24: a det J claim tries its box's own enclosure before the floats, unless the floats ruled
#                          out a claim with the same roots in the nearest ancestor with new claims, or none had any
#                          (``_det_claim``): a claim the floats would have ruled out for too little clearance may
#                          now hold
#                          23: a finest box is examined again at twice the precision only where its first narrow miss
#                          of each kind, tried again alone at those bits, is won or narrowed by half
#                          (``_more_bits_help``): the same maps but where another examination at 106 bits decided
#                          other modes through other cells (3-RRF's whole map at eps 1/16: one mode of one box,
#                          undecided 5.364 % of X0 against 5.361 %); whole maps at eps 1/32, 1 worker, side by
#                          side with engine 22: 3-PRF 149.5 s against 163.3, 3-FRR 173.9 s against 184.7, the same
#                          status hashes
#                          22: det J along the postures takes each leg's root as a Taylor model over the box,
#                          k(p) - k(c) in a . (p - c) + rest (``kernel.root_model``), in its first- and second-order
#                          terms and the rows' variations: the cancellation between moving the pose and moving the
#                          root with it is kept (whole maps at eps 1/16, 1 worker, side by side with engine 21:
#                          3-RRF 103.0 s and 5.36 % of X0 undecided against 133.0 s and 7.27 %, 3-FRR 46.3 s and
#                          3.38 % against 59.6 s and 3.98 %, 3-PRF 26.0 s and 2.43 % against 27.4 s and 2.46 %;
#                          3-FRP the same map, 3-RPF and 3-FPR the same volumes)
#                          21: det J along the postures encloses each leg's closure gradient and Hessian over the
#                          box by four parts of the root's hull in k (``kernel.K_PARTS``): tighter enclosures,
#                          less undecided (whole maps at eps 1/16, 1 worker, side by side with engine 20: 3-RRF
#                          147.7 s and 7.27 % of X0 undecided against 161.1 s and 12.51 %, 3-FRR 79.3 s and 3.98 %
#                          against 85.1 s and 5.07 %, 3-PRF 31.1 s and 2.46 % against 33.5 s and 2.71 %; 3-FRP the
#                          same map, 3-RPF and 3-FPR the same volumes); home scopes: other leaves, the same aspects
#                          and undecided touching them at eps 1/32 (0.01 % of X0); zones may change too
#                          20: in a whole map where det J follows the postures, a box that can still be cut settles
#                          the unresolved cells at the ends of the curvature range over its own image (``_cells``):
#                          whole maps at eps 1/32, 1 worker, side by side with engine 19: 3-RPF 90.6 s and 8,832
#                          leaves against 319.9 s and 27,064, 3-FPR 73.7 s against 376.0, 3-FRP 103.2 s against
#                          185.4, the same volumes but 3-FRP's (undecided 5.443 % against 5.453 %); at eps 1/16
#                          3-FRR 70.6 s against 85.0 (undecided 5.069 % against 5.094 %), 3-RRF about 10 % slower
#                          (12.509 % against 12.560 %).  Home scopes, 3-PRF (no such cells) and the pose-only
#                          designs (3-RFR, 3-RFP, 3-PFR) keep engine 19's maps
#                          19: a finest box's unresolved cells, where floats see the same roots all over it, are
#                          cut again over the pose box itself (the pose frame, ``symbolic.frames``): the
#                          smallest leg box holding the box's image can cross a fold the image avoids (3-RRF
#                          over issue 11's box at eps 1/32, home scope: the aspect 51.25 % of X0 with 1.50 %
#                          undecided touching it, against 45.9 % and 5.85 %)
#                          18: det J along the postures: a box that can still be cut tries a cover by halves too,
#                          where its legs' cells are final (3-FRR's box at eps 1/16, home scope: 1,667 leaves
#                          against 2,595, the same aspect and undecided volume; 3-RRF's example 1,122 against
#                          2,198); a cover whose box's own enclosure was unbounded and far from signed (rad >
#                          2 |mid|) tries the box's deepest pieces first (3-RRF's box zone: 4,801 tries against
#                          5,749)
#                          17: det J of the pose-only designs over a box: its coefficients in (x, y) also by the
#                          second-order Taylor form in phi (Lagrange's remainder on d2C/dphi2), and d/dphi by
#                          the mean value form on it (fewer, larger leaves: the Codac box's det J map at eps
#                          side/64 has 11,591 leaves against 12,156); det J at an exact pose from those
#                          coefficients at its phi, met with the rows' determinant where that is not signed (the
#                          same map); a leg's image over a pose box also by the second-order Taylor form (the
#                          full job there: 5,919 leaves against 6,412, less undecided); ``tighter`` keeps a
#                          sign either ball proves where the rounded intersection loses it; steering that can
#                          move leaves: a fold's witnesses among equal predicted gaps at corners before the
#                          centre, root-count guesses on g~ at the points' leg coordinates (the k grids are
#                          np.linspace's doubles, as at engine 16);
#                          16: det J's sign alone (``type2_only``) tries a proof where the floats' least |det J|
#                          is a tenth of their spread, not 0.35 of it (fewer, larger leaves; the same volumes on
#                          the Codac box), and a finest box's cover by halves cuts first across det J's
#                          variation, then as before (more covers found, fewer pieces tried); a sign proof
#                          of det J (pose-only designs) encloses, where det J is proven monotone, only the
#                          face of its extreme towards 0 (it proves every sign the two faces proved), and a
#                          face's enclosure meets the mean value form only where the expansion in (x, y) is
#                          not signed; the examples' maps of 3-RFR and 3-PFR at eps 1/16 are the same; a
#                          float root at a pose is found on g~ at its leg coordinates (steering, and the
#                          brackets of point proofs: roots move in their last bits, up to 4e-14 relative; the
#                          maps compared are the same: 3-PRF's home scope at eps 1/16 and 1/32, 3-FPR's whole
#                          map at eps 1/8); the clearance's test is written without a division (the same but
#                          at ties);
#                          15: the closure in leg coordinates of the six designs with a prismatic joint has each
#                          rotated axis normal at one angle (sin(sigma - w2 - psi), not products of the sines of
#                          sigma and w2 + psi): tighter enclosures, larger home aspects (3-PRF, 3-FRP, 3-RFP at
#                          eps 1/16); so have the link frame on the platform (R(phi + psi)) and the prismatic
#                          axes in the pose closures (3-RRF and 3-RPF at eps 1/8: less undecided); a count's
#                          first cuts come from floats of g~ alone (not its gradient's first entry): witnesses'
#                          cuts moved in their last digits; the float det J's rows at the roots' linear guess
#                          (steering: 3-RRF's home search at eps 1/32 ends with 2,488 leaves, not 2,497); the
#                          home search's coarse tiles cut no axis past the coarse size (the same aspects, fewer
#                          leaves);
#                          14: a box not yet at eps whose image's leg box has corners where floats count other
#                          roots in an unresolved cell refines it over that image with a budget of 8 cuts, not
#                          32 (it cannot be proven there; the narrowing still helps its halves): the examples'
#                          whole maps of 3-RFR and 3-PFR unchanged, 3-RFP's and the Codac box's other leaves,
#                          the same volumes; a root count at a pose starts from cuts about the float turns of g,
#                          and a limit crossing is tried only where floats see one (the same statuses, witnesses
#                          with other cuts or at other corners);
#                          13: det J of the pose-only designs (3-RFR, 3-RFP, 3-PFR) is also enclosed from its
#                          exact expansion in (x, y) (``PoseDetJ._quadratic``): tighter, fewer leaves (the
#                          Codac box's type II map at side/64: 21,301 against 29,384; the examples' whole maps
#                          unchanged); det J along the postures stops at its natural extension where that is
#                          signed (the same maps, faster);
#                          12: the home search grows its aspect in waves (home-scope maps and zones: the same
#                          aspects, other modes decided in a few tiles: 3-PRF at eps 1/32, mode-averaged
#                          undecided 81.14 % of X0 against 81.17 %; whole maps unchanged);
#                          11: a box cut for a followed mode refines that mode's unresolved cells over its own
#                          image at any size (home-scope maps and zones: other leaves; whole maps unchanged),
#                          and an indeterminate (nan) enclosure no longer voids the one it is intersected with
#                          (det J where a root's slope is unbounded: tighter, a few more proofs);
#                          10: the float Newton of the steering stops once converged (the same statuses; hulls
#                          and roots that differ in their last bits); 9: a cover's piece whose det J enclosure
#                          and whose parent's are unbounded tries its deepest pieces first (the same verdicts,
#                          other pieces); 8: the home search's coarse tiles too decide only the home mode (maps
#                          of the whole problem are unchanged); 7: the home search's finest halves leave a leg
#                          unrefined where none of its unresolved cells can hold the followed root (the same);
#                          6: a posture's hull pads each end by what its proof needs (tighter hulls), and where
#                          the root is not proven monotone its range starts from its linearisation at the centre;
#                          5: the default curvature limit one ulp inside 2 pi / l where it was outside (its cells'
#                          ends moved); 4: where det J ignores the postures, a box near a fold tries its own
#                          image before it is cut; 3: the home search decides only the followed mode it cuts for

FREE, POSTURE, FOLD, LIMIT, UNRESOLVED = (CellKind.FREE, CellKind.POSTURE, CellKind.FOLD, CellKind.LIMIT,
                                          CellKind.UNRESOLVED)
REFERENCE_MARGIN = 2.0**-20      # the atlas's reference box: the image of X0 widened by this fraction
COVER_DEPTH = 3                  # a box's det J claim may rest on up to 2^3 pieces
# A cover tries its deepest pieces first where the box's own enclosure was unbounded and its radius passed its
# distance from 0 by more than this (steering: halves seldom halve an overshoot; on 3-RRF's box zone the halves
# of 484 of 499 such covers failed and their eighths held)
DEEPEST_FIRST = 2.0
POSED_LIMIT = 20_000            # cells cut over pose boxes remembered (as ``legs.EXACT_LIMIT``)


@dataclass(frozen=True)
class MapSpec:
    """A certification problem as data: what worker processes are sent, and build their problem from."""

    robot: Robot
    settings: Settings
    root: Box
    checker: object = None        # a spec whose build() has check_leaf(leaf) and sign_proof(proof)

    def build(self):
        return DetSignProblem(self) if self.settings.type2_only else ModeProblem(self)


@dataclass
class State:
    """What a box inherits from its parent."""

    legs: tuple | None = None             # each leg's cells (None: not looked at yet)
    proofs: dict | None = None            # cells of a mode -> the SignProof of an ancestor (regular modes)
    det: SignProof | None = None          # pose-only designs: det J's sign proof over an ancestor
    hulls: dict | None = None             # (leg, posture cell) -> a hull of its root over the parent box
    ruled_out: tuple | None = None        # cells of the modes the floats ruled out in the nearest ancestor with
                                          # new det J claims (None: no ancestor had any)


@dataclass
class _BoxWork:
    """What one box's modes share while the box is examined (thrown away with the box)."""

    hulls: dict = field(default_factory=dict)       # (leg, cell, sub-box) -> (hull, root at its centre)
    float_rows: dict = field(default_factory=dict)  # (leg, cell) -> rows of J at the box's grid poses, floats
    batch: tuple = ()                               # each leg's posture cells whose float rows are made together
    rows: dict = field(default_factory=dict)        # the kernel's memo of each leg's rows over a (sub-)box
    pose_det: ModeResult | None = None              # designs whose det J ignores the postures: its status
    near: list = field(default_factory=list)        # proofs that failed narrowly, to retry at more bits (``_NearMiss``)
    complete: bool = False                          # every leg's cells are free or posture cells
    inherited: dict | None = None                   # the parent's hulls: (leg, cell) -> hull over the parent
    proof_index: "_RootIndex | None" = None         # the parent's proofs by each leg's cell
    ruled_before: tuple | None = None               # ``State.ruled_out`` of the box
    claims: int = 0                                 # det J claims new in the box
    ruled_out: list = field(default_factory=list)   # the cells of those the floats ruled out before any enclosure
    ruled_index: "_RootIndex | None" = None         # ``ruled_before`` by each leg's cell
    strokes: dict = field(default_factory=dict)     # (leg, cell) -> its stroke's status, and the StrokeProof
                                                    # on the root's hull over the box where the cell's left it open

    def ruled(self, state: State) -> tuple | None:
        """What the box's halves inherit as ``State.ruled_out``."""
        return tuple(self.ruled_out) if self.claims else state.ruled_out

    def enclosure_first(self, cells) -> bool:
        """Whether a claim tries the box's enclosure before the floats: the floats ruled out no claim above
        whose postures hold the same roots (see ``ModeProblem._det_claim``)."""
        if self.ruled_before is None:
            return False
        if not self.ruled_before:
            return True
        if self.ruled_index is None:
            self.ruled_index = _RootIndex(self.ruled_before, cells_of=tuple)
        return self.ruled_index.first(cells) is None

    def own_hulls(self, box: Box) -> dict:
        """This box's hulls, for its halves to start from (a hull over a box holds over its parts)."""
        return {(i, c): h for (i, c, lo, hi), (h, _) in self.hulls.items() if lo == box.lo and hi == box.hi}


@dataclass(frozen=True)
class _NearMiss:
    """A det J proof that failed narrowly: what to try again at more bits before the box is examined again.

    ``points``: a sign change the floats saw at two poses, ((pose, wanted sign), ...) not proven there;
    ``piece``: an enclosure over the box, bounded and of the floats' sign about its midpoint, with ``radius``.
    """

    cells: tuple
    points: tuple = ()
    piece: Piece | None = None
    radius: float = 0.0


class _RootIndex:
    """Items of an ancestor that name three posture cells (its sign proofs, or the cells of modes the floats
    ruled out), by each leg's cell: the first item whose roots a mode's cells hold.

    The same as trying every item in turn with ``same_root`` on its three cells, without doing so for every
    mode of a box (3-FPR has some twenty modes a box; its whole map at eps 1/8: 27.7 s against 28.9 s).
    """

    def __init__(self, items, cells_of=attrgetter("cells")):
        self.items = list(items)
        self.by_leg: list[dict] = [{}, {}, {}]
        for n, item in enumerate(self.items):
            for i, c in enumerate(cells_of(item)):
                self.by_leg[i].setdefault(c, set()).add(n)
        self._found: dict = {}

    def _hits(self, i: int, c) -> set:
        """The items whose leg i holds the root of the cell c (once per cell: a box's modes share its cells,
        which live as long as the index, so the cell's identity is its key)."""
        key = (i, id(c))
        got = self._found.get(key)
        if got is None or got[0] is not c:
            got = self._found[key] = (c, set().union(*(ns for parent, ns in self.by_leg[i].items()
                                                         if same_root(parent, c))))
        return got[1]

    def first(self, cells):
        common: set | None = None
        for i, c in enumerate(cells):
            hits = self._hits(i, c)
            common = hits if common is None else common & hits
            if not common:
                return None
        return self.items[min(common)]


def _unresolved_measure(cells) -> float:
    return sum(c.hi - c.lo for c in cells if c.kind == UNRESOLVED)


def _holding(cells, piece: Cell) -> Cell:
    """The cell where the piece starts (a refined piece may span several unresolved cells, merged)."""
    return next(c for c in cells if c.lo <= piece.lo < c.hi)


def _at_range_ends(leg: LegCertifier, cells) -> bool:
    """Every unresolved cell reaches an end of the leg's curvature range."""
    return all(c.lo == leg.k_lo or c.hi == leg.k_hi for c in cells if c.kind == UNRESOLVED)


def _open_question(cells, meets=None) -> bool:
    """Some unresolved cell is left that ``meets`` accepts (default: any)."""
    return any(c.kind == UNRESOLVED and (meets is None or meets(c)) for c in cells)


class _Checked:
    """The proof kernel, and the injected leaf checker (None: engine tests of the search alone)."""

    def __init__(self, spec: MapSpec):
        self.kernel = Kernel(spec.robot, spec.root, SPLIT_RATIO)
        self.checker = spec.checker.build(self.kernel) if spec.checker is not None else None

    def leaf(self, leaf: Leaf):
        """None if the checker accepts the leaf, else its Rejection."""
        if self.checker is None:
            return None
        try:
            self.checker.check_leaf(leaf)
        except Exception as exc:      # Rejection; anything else is a bug and must surface
            if not hasattr(exc, "target"):
                raise
            return exc
        return None

    def sign_proof(self, proof: SignProof, box: Box | None = None) -> bool:
        """The kernel proves det J's sign as the proof certifies it."""
        return not self.kernel.sign_proof(proof, box)

    def cells(self, i: int, cells: tuple) -> tuple:
        """Leg i's cells with any the kernel does not prove made unresolved (decided once per cell)."""
        out = []
        for c in cells:
            if c.kind in (CellKind.FREE, CellKind.POSTURE) and self.kernel.cell(i, c, pose_frame=True):
                c = Cell(c.lo, c.hi, CellKind.UNRESOLVED, over=c.over)
            out.append(c)
        return tuple(out)


class ModeProblem:
    """The full map: every working mode of every pose box (see the module docstring)."""

    def __init__(self, spec: MapSpec):
        self.spec = spec
        self.robot = spec.robot
        self.settings = spec.settings
        self.bits = spec.settings.precision
        self.depths = depths_for(spec.root, spec.settings.eps)
        self.check = _Checked(spec)
        self.kernel = self.check.kernel
        self.legs = [LegCertifier(leg, enc=enc) for leg, enc in zip(spec.robot.legs, self.kernel.legs)]
        self.pose_legs = [LegCertifier(leg, enc=enc) for leg, enc in zip(spec.robot.legs, self.kernel.pose_legs)]
        self.pose_only = pose_only(spec.robot)
        self.stroke_limited = any(leg.stroke_limits is not None for leg in spec.robot.legs)
        self.floats = PoseDetFloats(spec.robot) if self.pose_only else None
        self._validated_cells: dict = {}
        self._posed: dict = {}          # (leg, box, cells, precision) -> its cells cut over the pose box
        with precision(self.bits):
            self.atlases = [LegAtlas(c, _widened(outward(c.ev.image(spec.root)))) for c in self.legs]

    # -- the paver's interface ---------------------------------------------------------------
    def root(self, box: Box) -> Node:
        return Node(box, State())

    def examine(self, nodes, finest) -> list:
        return [self._examine(n, f) for n, f in zip(nodes, finest)]

    def unfinished(self, node: Node) -> Leaf:
        """A box a budget did not reach: its inherited cells, modes regular where inherited, else undecided."""
        with precision(self.bits):
            ctx = WBox.of_box(node.box)
            # no refinement here: a budget that ran out wants the box's leaf now
            legs = [self._cells(i, ctx, node.state.legs[i] if node.state.legs else None, False, node.box, ends=False)
                    for i in range(3)]
            modes, work = [], _BoxWork()
            for idx, cells in self._modes(legs):
                proof = self._inherited(node.state, cells, work)
                modes.append(ModeResult(idx, Status.REGULAR, proof.sign, proof=proof) if proof
                             else ModeResult(idx, Status.UNDECIDED))
            return self._validated(Leaf(node.box, [list(c) for c in legs], modes, self.bits))

    # -- one box -----------------------------------------------------------------------------
    def _examine(self, node: Node, finest: bool):
        with precision(self.bits):
            out = self._process(node, finest, self.bits)
        if isinstance(out, Leaf) and finest and self.settings.escalate and _undecided(out) \
                and self._more_bits_help(node.box, self._near):
            # rounding, not overestimation, may be what hides a sign near cancellation: the direct
            # proofs once more at twice the precision (covers, which fight overestimation, are not redone)
            bits = 2 * self.bits
            with precision(bits):
                again = self._process(node, finest, bits, covers=False)
            if _undecided(again) < _undecided(out):
                out = again
        return self._validated(out) if isinstance(out, Leaf) else out

    def _more_bits_help(self, box: Box, near) -> bool:
        """Whether twice the precision wins one of the box's narrow misses when it is tried again alone
        (steering: the box is then examined again at those bits, and only that proves anything).

        Rounding hides a sign only where an enclosure is nearly as tight as the precision allows; on a box
        of the width a map reaches its width is overestimation, which more bits do not shrink.  Which of the
        two it is belongs to the box and the precision, not to one mode, so the first miss of each kind is
        tried again, alone: its point values, or the same enclosure on the same hulls, narrower by half or
        signed.  (Whole maps at eps 1/32, 1 worker: of 1,886 boxes of 3-PRF and 3,024 of 3-FRR examined
        again at 106 bits, none had fewer undecided modes, and they cost 9 % of the run; 3-RRF at eps 1/16,
        1 of 1,213, whose other cells at 106 bits, not its enclosures, decided other modes.)
        """
        points = next((m for m in near if m.points), None)
        enclosure = next((m for m in near if m.piece is not None), None)
        with precision(2 * self.bits):
            if points is not None and all(self._point_proof(points.cells, p, want) for p, want in points.points):
                return True
            if enclosure is not None:
                piece = enclosure.piece
                D, _ = self.kernel.det_enclosure(enclosure.cells, piece.hulls, piece.roots, box)
                return bool(sign(D)) or float(D.rad()) < enclosure.radius / 2
        return False

    def _process(self, node: Node, finest: bool, bits: int, covers: bool = True, force_leaf: bool = False,
                 wanted=None):
        box, state = node.box, node.state
        ctx = WBox.of_box(box)
        meets = getattr(wanted, "meets", None)
        eager = getattr(wanted, "eager", False)
        # a search deciding its own cuts (``leaf_now``) keeps engine 19's cells (3-FRP's home scope at eps 1/16
        # settling the ends too: the aspect 90.81 % of X0 with 0.174 % undecided touching it, against 90.84 % and
        # 0.148 %)
        legs = [self._cells(i, ctx, state.legs[i] if state.legs else None, finest, box,
                            None if meets is None else partial(meets, i), eager, ends=not force_leaf)
                for i in range(3)]
        if self.stroke_limited and self.pose_only:
            legs = [self._stroke_cells(i, box, cells) for i, cells in enumerate(legs)]
        if any(not open_cells(cells) for cells in legs):          # some leg closes nowhere in the box
            leaf = Leaf(box, [list(c) for c in legs], [], bits)
            return (leaf, None) if force_leaf else leaf
        # a whole map examines every mode, so each leg's posture cells are all asked for their float rows (made in
        # one call); a search for some modes asks for a few of them
        batch = tuple(tuple(c for c in cells if c.kind == POSTURE) for cells in legs) \
            if wanted is None and self.settings.postures is None else ()
        work = _BoxWork(inherited=state.hulls, batch=batch, ruled_before=state.ruled_out,
                        complete=all(c.kind in (FREE, POSTURE) for cells in legs for c in cells))
        modes, proofs = [], {}
        det = state.det
        det_open = False
        hints = []
        for idx, cells in self._modes(legs):
            if wanted is not None and not wanted(cells):
                result = _unexamined(idx, cells)
            else:
                result = self._mode(idx, cells, box, ctx, state, work, finest, bits, hints, covers)
            if result.status == Status.REGULAR:
                if self.pose_only:
                    det = result.proof
                else:
                    proofs[tuple(cells)] = result.proof
            elif result.status == Status.UNDECIDED and self.pose_only and all(c.kind == POSTURE for c in cells):
                det_open = True
            modes.append(result)
        self._near = work.near
        if force_leaf or finest or (work.complete and all(m.status in FINAL for m in modes)):
            leaf = Leaf(box, [list(c) for c in legs], modes, bits)
            if not force_leaf:
                return leaf
            axes = [a for a in range(3) if box.depth(a) < self.depths[a]]
            split = Split(self._split_axis(box, ctx, legs, hints), State(tuple(legs), proofs,
                                                                         det if not det_open else None,
                                                                         work.own_hulls(box),
                                                                         work.ruled(state))) if axes else None
            return leaf, split
        axis = self._split_axis(box, ctx, legs, hints)
        return Split(axis, State(tuple(legs), proofs, det if not det_open else None, work.own_hulls(box),
                                 work.ruled(state)))

    def leaf_now(self, node: Node, finest: bool, wanted=None) -> tuple[Leaf, Split | None]:
        """The box as a leaf whatever is still open in it, and how it would be cut (None: it cannot be).

        For searches that decide themselves which boxes to cut (the home aspect's): every mode's
        status as far as this box size proves it, validated as any leaf.  ``wanted(cells)``: only
        the modes whose three posture cells it accepts are decided; the others are left
        ``undecided`` (or what their cells alone say: ``type1``, ``limit``), at no cost.  If it
        also has ``meets(i, cell)``, a finest box refines leg i only where an unresolved cell is
        accepted by it (one that refined could give a cell of a wanted mode); if it is also ``eager``,
        a box of any size does (see ``_cells``).
        """
        if self.pose_only:
            wanted = None           # one det J claim serves every mode: nothing to save, nothing to leave open
        with precision(self.bits):
            leaf, split = self._process(node, finest, self.bits, force_leaf=True, wanted=wanted)
        if finest and self.settings.escalate and _undecided(leaf, wanted) and self._more_bits_help(node.box, self._near):
            with precision(2 * self.bits):
                again, _ = self._process(node, finest, 2 * self.bits, covers=False, force_leaf=True, wanted=wanted)
            if _undecided(again, wanted) < _undecided(leaf, wanted):
                leaf = again
        return self._validated(leaf), split

    def _cells(self, i: int, ctx: WBox, parent, finest: bool, box: Box, meets=None, eager: bool = False,
               ends: bool = True) -> tuple:
        """Leg i's cells over the box: the parent's while they are final, else the atlas's (finer).

        ``meets(cell)``: whether an unresolved cell can hold a root of the wanted modes; at a finest
        box a leg none of whose unresolved cells it accepts is left as it is (refining it could only
        prove what no wanted mode asks).  ``eager``: such a cell is refined over the box's own image
        at any box size, not only at the finest (a search following one mode across faces: below).
        ``ends``: where det J follows the postures, a leg every one of whose unresolved cells reaches an end of
        the curvature range has them refined so at any box size too (below; a wide cell reaching an end counts).
        ``leaf_now`` (the only caller with ``meets`` or ``eager``) and ``unfinished`` pass False.
        """
        leg = self.legs[i]
        image = self.kernel.image(i, box)
        # the parent's cells share a few leg boxes (the atlas's, their own image's, a pose box): each is checked once
        valid = parent is not None and all(self._holds(i, box, image, W)
                                           for W in {c.over for c in parent if c.over is not None})
        if valid and _unresolved_measure(parent) == 0:
            return parent
        cells = self.atlases[i].cells(image)
        cells = None if cells is None else self._proven_cells(i, cells)
        if cells is None or (valid and _unresolved_measure(cells) > _unresolved_measure(parent)):
            cells = parent if valid else self._proven_cells(i, self.atlases[i].exact(image))
        if not finest and _unresolved_measure(cells) > 0 and (
                ((self.pose_only or (ends and _at_range_ends(leg, cells))) and self._no_crossing_seen(i, box, cells))
                or (eager and _open_question(cells, meets))):
            # the atlas's leg box is up to four times the image: near a fold that alone can leave a
            # cell unresolved; where floats see no root count change over the box, its own image may settle
            # it.  Where det J follows the postures, only a leg whose unresolved cells all reach an end of the
            # curvature range (a wide cell reaching one counts; measured so): there a root is close to its limit
            # (the closed circle, |k| l = 2 pi, where 3-RPF's and 3-FPR's postures come), and the atlas's wider
            # leg box lets it cross; the image's own box settles it as a posture or a free cell, and the box may
            # be a leaf at once (engine 20; whole maps at eps 1/16, 1 worker: 3-RPF 23.0 s and 2,064 leaves
            # against 59.4 s and 3,910, 3-FPR 18.7 s against 53.8, the same volumes; 3-FRP 22.5 s against 33.1,
            # its undecided volume 0.001 points larger (10.738 % of X0 against 10.737 %); 3-PRF has no such
            # cells and keeps its map).  Inner cells are near folds, and there it costs more than it saves
            # (refining every such cell: 3-RRF's whole map at eps 1/8 36.0 s against 28.8, 3-PRF's at 1/16 22.8
            # against 21.9).  (Engine 5, refining them all where det J follows the postures, lost part of 3-PRF's
            # home aspect, 69 % of X0 instead of 78 % at eps 1/16: near a fold the roots are not monotone over a
            # box, and their hulls were then wide.  With engine 6's hulls the aspect is the same, 77.89 %, with
            # 1,773 leaves instead of 2,766, but the CPU time is not better: home scope at eps 1/16, 3-RRF 50.8 s against 39.9,
            # 3-FRP 46.3 against 44.0; the 3-FRR example's whole map at eps 1/16, 125.5 s against 116.4.)
            # But a search following one mode (``eager``) cuts a box only until that mode's root has a cell
            # in it, and where the atlas leaves that root unresolved it would cut many times over (3-RRF's
            # box zone: boxes 2^17 times smaller than X0, near a corner where two roots of leg 2 come
            # close): there its unresolved cells that can hold the root are refined over its own image.
            # (Engine 11: 3-RRF's box zone 32.9 s against 40.8, 664 leaves against 1,624; home scope at
            # eps 1/16, 3-FRP 27.8 s against 37.8, 3-PRF 24.3 against 31.5, 3-RRF 38.8 against 36.5.)
            # where floats count other roots at the corners of the image's leg box, no cell there can be
            # proven: the cuts only narrow the unresolved cell for the box's halves, and the first few do
            # that (Codac box's full job at side/64: 1,425 of 1,435 such refinements failed, 7.5 s of 34 with
            # 32 cuts each; with 8, the same volumes, 29.2 s against 35.2, side by side; with none, 3-PFR's
            # example at eps 1/32 left 50 % more undecided)
            budget = 8 if self._counts_change(i, image, cells) else 32
            own = self._proven_cells(i, self.atlases[i].exact(image, start=cells, budget=budget))
            if _unresolved_measure(own) < _unresolved_measure(cells):
                cells = own
        if finest and _open_question(cells, meets):
            # a fold or limit crossing inside the box is proven on the cells as they are; only what that
            # leaves open is cut again over the box's own image (a leg box up to four times narrower).
            # (Refining only the cells ``meets`` accepts, not the whole leg, gave the same leaves and
            # volumes of 3-FRP's home map at eps 1/16 and saved no time: the leg is the unit.)
            cells = tuple(leg.prove_presence(box, list(cells)))
            if _unresolved_measure(cells) > 0:
                cells = self._proven_cells(i, self.atlases[i].exact(image, start=cells))
                if _unresolved_measure(cells) > 0:
                    cells = tuple(leg.prove_presence(box, list(cells)))
            if leg.ev.dim > 1 and _open_question(cells, meets) and self._no_crossing_seen(i, box, cells):
                # last, over the pose box: where the image's own leg box settles a cell, the map stays engine 18's
                # (3-PRF's home scope at eps 1/32: the same status hash; tried first, its aspect was 83.065 % of X0
                # with 0.052 % undecided touching it against 83.080 % and 0.037 %; 3-RRF's box at eps 1/32: 51.25 %
                # and 1.50 % against 51.2 % and 1.6 %).  A leg of one coordinate has an interval for an image: its
                # leg box holds no pose beyond it (3-RFP's home scope with the pose frame: 84.18 % with 0.062 %
                # undecided touching it, against 84.21 % and 0.034 % without)
                cells = self._over_pose_box(i, box, cells)
        return tuple(cells)

    def _stroke_cells(self, i: int, box: Box, cells: tuple) -> tuple:
        """Leg i's cells, over the box's own image where a posture's stroke is open on its cell's hull.

        A design whose det J ignores the postures has sign proofs without hulls, so its strokes are proven on the
        cells' hulls alone, and those hold over the cells' leg boxes, up to four times the image: 3-PFR about
        home with its sliders limited 85 mm past their strokes kept every reachable mode undecided.  Over the
        image's own box the hulls are about as narrow as the box; kept where nothing more is left unresolved.
        """
        if self.robot.legs[i].stroke_limits is None or not any(
                c.kind == POSTURE and self._stroke(i, c, box) == Status.UNDECIDED for c in cells):
            return cells
        own = self._proven_cells(i, self.atlases[i].exact(self.kernel.image(i, box)))
        return own if _unresolved_measure(own) <= _unresolved_measure(cells) else cells

    def _over_pose_box(self, i: int, box: Box, cells) -> tuple:
        """The unresolved cells cut again over the pose box itself (``symbolic.frames``), where floats see the
        same roots all over it: the smallest leg box holding the box's image can cross a fold that the image
        stays clear of (a leg's two roots close together, at the edge of the home aspect), and then no cell
        over it is proven.  Kept where it leaves less unresolved; an unresolved cell keeps its own leg box.

        (3-RRF over the issue's box at eps 1/32: of 401 such cells at the home aspect's undecided edge, whose
        floats counted two roots all over the box, 41 were separated over the image's leg box and 388 over
        the pose box, by the same mean value form.)  The cuts it takes are many: at eps 1/16 that box's
        home aspect is 29.8 % of X0 with 11.7 % undecided touching it with a budget of 8 cuts, 31.4 and
        11.6 % with 16, 38.3 and 7.9 % with 32, 39.0 and 7.3 % with 64 (90.4 s against 92.0 with 32; measured with
        the pose box tried before the image's leg box).
        """
        # a home search examines a tile again for the mode it follows: the same box and cells give the same cells
        key = (i, box.lo, box.hi, tuple(cells), flint_ctx.prec)
        got = self._posed.get(key)
        if got is None:
            if len(self._posed) > POSED_LIMIT:
                self._posed.clear()
            got = self._posed[key] = self._cut_over_pose_box(i, box, tuple(cells))
        return got

    def _cut_over_pose_box(self, i: int, box: Box, cells: tuple) -> tuple:
        W = LegBox(box.lo, box.hi)
        start = tuple(replace(c, over=W) if c.kind == UNRESOLVED else c for c in cells)
        posed = self.check.cells(i, self.pose_legs[i].refine(W, start, budget=64))
        if not _unresolved_measure(posed) < _unresolved_measure(cells):
            return cells
        # an unresolved cell keeps a box of the leg's own coordinates: ``prove_presence`` and ``LegAtlas.exact``
        # work it over again in them (``WBox.of_leg_box(cell.over)``)
        return tuple(replace(c, over=_holding(cells, c).over) if c.kind == UNRESOLVED else c for c in posed)

    def _holds(self, i: int, box: Box, image, W) -> bool:
        """The box's image lies inside the leg box W, with room (``contains``), or the box inside W, a box of
        poses (exactly: a pose box is the same at any precision)."""
        return self.kernel.image_inside(i, box, W) if is_pose_frame(W.lo) else contains(W, image)

    def _no_crossing_seen(self, i: int, box: Box, cells) -> bool:
        """Floats at the box's centre and corners count the same roots in each unresolved cell (steering)."""
        points = [box.centre, *box.corners()]
        for c in cells:
            if c.kind == UNRESOLVED and len(set(self.legs[i].predicted_counts(points, c.lo, c.hi))) > 1:
                return False
        return True

    def _counts_change(self, i: int, image, cells) -> bool:
        """Floats count other roots of some unresolved cell at the corners of the image's leg box (steering)."""
        W = outward(image)
        return any(c.kind == UNRESOLVED and self.legs[i].counts_change_over(W, c) for c in cells)

    def _proven_cells(self, i: int, cells: tuple) -> tuple:
        """The atlas's proposal as the kernel proves it (once per proposal)."""
        key = (i, id(cells))
        got = self._validated_cells.get(key)
        if got is None or got[0] is not cells:
            got = self._validated_cells[key] = (cells, self.check.cells(i, cells))
        return got[1]

    def _modes(self, legs):
        """(postures, cells) of every wanted mode: one open cell per leg."""
        lists = [open_cells(cells) for cells in legs]
        wanted = self.settings.postures
        for idx in product(*(range(len(lst)) for lst in lists)):
            if wanted is None or idx in wanted:
                yield idx, [lists[i][j] for i, j in enumerate(idx)]

    def _inherited(self, state: State, cells, work: _BoxWork) -> SignProof | None:
        if self.pose_only:
            return state.det if state.det is not None and all(c.kind == POSTURE for c in cells) else None
        if not state.proofs:
            return None
        proof = state.proofs.get(tuple(cells))
        if proof is not None:
            return proof
        # a leg was refined: the same roots in new cells (the box's modes share one index of the proofs)
        if work.proof_index is None:
            work.proof_index = _RootIndex(state.proofs.values())
        return work.proof_index.first(cells)

    def _mode(self, idx, cells, box: Box, ctx: WBox, state: State, work: _BoxWork, finest, bits, hints,
              covers: bool) -> ModeResult:
        # asked of every mode (58 a leaf on 3-FPR): a box whose cells are all final has no fold, limit or
        # unresolved cell to look for, and a robot with no stroke limit no stroke to enclose
        if not work.complete and any(c.kind in (FOLD, LIMIT, UNRESOLVED) for c in cells):
            return _unexamined(idx, cells)
        open_strokes = ()
        if self.stroke_limited:
            limits = [self._box_stroke(i, cells, box, work) for i in range(3)]
            if any(status == Status.UNREACHABLE and proof is None for status, proof in limits):
                return ModeResult(idx, Status.UNREACHABLE)
            open_strokes = [i for i, (status, _) in enumerate(limits) if status != Status.REGULAR]
            for i in open_strokes:
                if limits[i][1] is not None:
                    return ModeResult(idx, Status.UNREACHABLE, proof=limits[i][1])
            if open_strokes and self.pose_only:        # its sign proofs carry no hulls to enclose a stroke on
                return ModeResult(idx, Status.UNDECIDED)
        proof = self._inherited(state, cells, work)
        if proof is not None and (not open_strokes or self._strokes_inside(proof, open_strokes)):
            return ModeResult(idx, Status.REGULAR, proof.sign, proof=proof)
        if self.pose_only:
            if work.pose_det is None:
                work.pose_det = self._pose_det_claim(box, finest, bits, hints, covers)
            return replace(work.pose_det, postures=idx)
        result = self._det_claim(idx, cells, box, ctx, work, finest, bits, hints, covers)
        if open_strokes and not (result.status == Status.REGULAR and self._strokes_inside(result.proof, open_strokes)):
            return ModeResult(idx, Status.UNDECIDED)
        return result

    def _box_stroke(self, i: int, cells, box: Box, work: _BoxWork) -> tuple[Status, StrokeProof | None]:
        """Leg i's stroke on a mode's posture cell over the box, once per box and cell (the box's modes share its
        cells): regular or unreachable on the cell's hull; else unreachable on the root's hull over the box, with
        that StrokeProof; else undecided."""
        cell = cells[i]
        key = (i, cell)
        got = work.strokes.get(key)
        if got is None:
            status, proof = self._stroke(i, cell, box), None
            if status == Status.UNDECIDED:
                # the cell's hull is the root's over the cell's leg box: the root's over this box is narrower
                outside = StrokeProof(i, tuple(self._hull(i, cell, box, work)[0]))
                if self.kernel.stroke_outside_on(outside, box, cells):
                    status, proof = Status.UNREACHABLE, outside
            got = work.strokes[key] = (status, proof)
        return got

    def _strokes_inside(self, proof: SignProof, legs) -> bool:
        """These legs' strokes inside their limits on the sign proof's hulls (the cells' hulls, over the cells' leg
        boxes, could not show it: the proof's, over pieces of the box, are narrower)."""
        return all(self.kernel.stroke_inside_along(proof, i) for i in legs)

    # -- det J ---------------------------------------------------------------------------------
    def _pose_det_claim(self, box: Box, finest: bool, bits: int, hints, covers: bool) -> ModeResult:
        pts = _grid(box)
        values = self.floats(*np.asarray(pts).T)
        result = pose_det_claim(self.kernel, box, pts, values, finest, bits, covers, gate=not finest)
        if result is None:
            hints.append(_variation(values))
            return ModeResult(None, Status.UNDECIDED)
        return result

    def _hull(self, i: int, cell: Cell, sub: Box, work: _BoxWork, start=None) -> tuple:
        """(hull over the box, root interval at its centre) of leg i's posture in a cell: proposals."""
        key = (i, cell, sub.lo, sub.hi)
        got = work.hulls.get(key)       # one lookup: asked for by every mode along the cell (64 a leaf on 3-RPF)
        if got is None:
            # in the cell's frame, as the kernel checks the hull (``Kernel.hull_holds``)
            leg = (self.pose_legs if is_pose_frame(cell.over.lo) else self.legs)[i]
            image = WBox.of_balls(self.kernel.image_in_frame(i, sub, cell.over))
            hull = leg.hull(image, cell, start)
            got = work.hulls[key] = (hull, leg.root_at(sub.centre, replace(cell, tight=hull)))
        return got

    def _det_on(self, cells, sub: Box, work: _BoxWork, within: Box | None = None,
                inherit: bool = False) -> tuple[arb, tuple, Piece]:
        """det J over a box along the postures (the kernel's enclosure), with the piece that certifies it.

        ``within``: a box holding ``sub`` whose hulls are known (a cover piece's leaf); ``inherit``: the
        box is the one examined, and its parent's hulls are a start.
        """
        if within is not None:
            starts = [self._hull(i, c, within, work)[0] for i, c in enumerate(cells)]
        elif inherit and work.inherited:
            starts = [work.inherited.get((i, c)) for i, c in enumerate(cells)]
        else:
            starts = [None] * 3
        got = [self._hull(i, c, sub, work, start) for (i, c), start in zip(enumerate(cells), starts)]
        piece = Piece("", tuple(h for h, _ in got), tuple(r for _, r in got))
        D, grad = self.kernel.det_enclosure(cells, piece.hulls, piece.roots, sub, work.rows)
        return D, grad, piece

    def _det_claim(self, idx, cells, box: Box, ctx: WBox, work: _BoxWork, finest, bits, hints, covers) -> ModeResult:
        """det J along the mode's postures: floats on a 27-point grid to rule the claim out, Arb to prove it.

        A sign change seen in floats means no proof of one sign exists: the box is
        cut (or, at the finest boxes, the change is proven by two point values);
        floats of one sign but close to 0 against their spread make a proof over
        the whole box unlikely, so a box that can still be cut is cut instead.
        Where the box's own enclosure is not signed, a cover by halves is tried
        (at any box size once the legs' cells are final: 3-RRF's and 3-FRR's
        enclosures along the postures seldom hold over a box whose roots move
        far over it, and its pieces, about the size of its halves, cost less
        than examining the halves).

        The floats are what rule claims out; where they ruled out no claim with the same roots in the nearest
        ancestor that had new claims (``State.ruled_out``), det J is taken to be away from 0 along these
        postures, and the box's own enclosure is tried first: the floats are made only if it fails (steering
        either way: only the enclosure proves).  Whole maps at eps 1/32: 101,735 of 3-RPF's 101,770 new claims
        held on that enclosure, and their floats were 10 % of the run; 3-FPR's map now makes the floats for
        5,287 of its 85,060 claims (57.5 s against 69.0, one after the other).  At eps 1/16 the floats ruled
        out 8,057 of 3-FRR's 17,720 claims, whose enclosures cost 1.5 ms each; they stay first about those
        modes.
        """
        pts = _grid(box)
        work.claims += 1
        first = None
        if work.enclosure_first(cells):
            first = self._det_on(cells, box, work, inherit=True)
            result = self._held(idx, cells, box, first, bits)
            if result is not None:
                return result
        values = self._float_dets(cells, box, pts, work)
        if not np.all(np.isfinite(values)):
            work.ruled_out.append(tuple(cells))
            return ModeResult(idx, Status.UNDECIDED)
        vmin, vmax = float(values.min()), float(values.max())
        if vmin < 0 < vmax or (not finest and min(-vmin if vmax < 0 else vmin, 1e300) <
                               CLEARANCE * (vmax - vmin)):
            work.ruled_out.append(tuple(cells))
            if not finest:
                hints.append(_variation(values))
                return ModeResult(idx, Status.UNDECIDED)
            if vmin < 0 < vmax:
                hi_n, lo_n = int(np.argmax(values)), int(np.argmin(values))
                proofs = [self._point_proof(cells, pts[n], want) for n, want in ((hi_n, 1), (lo_n, -1))]
                if all(proofs):
                    return ModeResult(idx, Status.TYPE2, witness=((pts[hi_n], 1), (pts[lo_n], -1)),
                                      proof=tuple(proofs))
                # a sign change seen but not proven: rounding may be why
                work.near.append(_NearMiss(tuple(cells), points=((pts[hi_n], 1), (pts[lo_n], -1))))
                return ModeResult(idx, Status.UNDECIDED)
        if first is None:
            first = self._det_on(cells, box, work, inherit=True)
            result = self._held(idx, cells, box, first, bits)
            if result is not None:
                return result
        D, grad, piece = first
        bounded = _bounded(D, grad)
        if bounded and abs(float(D.mid())) > float(D.rad()) / 2:
            work.near.append(_NearMiss(tuple(cells), piece=piece, radius=float(D.rad())))
        def undecided() -> ModeResult:
            if not finest:
                hints.append(_variation(values))       # the box is cut: det J's variation steers the axis
            return ModeResult(idx, Status.UNDECIDED)

        # a box that can still be cut tries a cover too, where its legs' cells are final (else it is cut for them
        # anyway): pieces about the size of its halves, proven without their legs' cells and modes
        if not covers or (not finest and not work.complete) or (bounded and not _cover_worth(values, D)):
            return undecided()
        want = 1 if vmin > 0 else -1
        found: dict = {}
        unbounded = {box.path: not bounded}

        def proven(sub: Box) -> bool:
            D, grad, p = self._det_on(cells, sub, work, within=box)
            found[sub.path] = p
            unbounded[sub.path] = not _bounded(D, grad)
            return sign(D) == want

        paths = _cover_pieces(box, proven, unbounded=lambda sub: unbounded.get(sub.path, False),
                              deepest_first=not bounded and _overshoot(D) > DEEPEST_FIRST)
        if paths is not None:
            regular = self._regular(idx, cells, box, want, tuple(replace(found[box.path + p], path=p)
                                                                for p in paths), bits)
            if regular is not None:
                return regular
        return undecided()

    def _held(self, idx, cells, box: Box, first, bits: int) -> ModeResult | None:
        """The mode regular if det J's enclosure over the box (``_det_on``) is signed and the kernel proves it."""
        D, _, piece = first
        s = sign(D)
        return self._regular(idx, cells, box, s, (piece,), bits) if s else None

    def _regular(self, idx, cells, box: Box, s: int, pieces: tuple, bits: int) -> ModeResult | None:
        """The mode regular of sign s on the sign proof by these pieces, if the kernel proves it (else None)."""
        proof = SignProof(box.path, tuple(cells), s, pieces, bits)
        return ModeResult(idx, Status.REGULAR, s, proof=proof) if self.check.sign_proof(proof, box) else None

    def _float_dets(self, cells, box: Box, pts, work: _BoxWork) -> np.ndarray:
        """det J at the grid poses on the postures' float roots (steering only)."""
        P = np.asarray(pts, dtype=float)
        rows = []
        for i, c in enumerate(cells):
            if (i, c) not in work.float_rows:
                # every posture of the leg at once: much of the cost is per call (3-RPF: 4 postures a leg)
                todo = [d for d in (work.batch[i] if work.batch else ()) if (i, d) not in work.float_rows]
                todo = todo if c in todo else [*todo, c]
                got = self.legs[i].float_rows(P, [d.tight or (d.lo, d.hi) for d in todo], box.centre)
                work.float_rows.update(((i, d), r) for d, r in zip(todo, got))
            rows += [work.float_rows[i, c][:, j] for j in range(3)]
        return det3(NUMPY, *rows)

    def _point_proof(self, cells, pose, want: int) -> PointProof | None:
        proof = point_proof(self.kernel, self.legs, cells, pose)
        return proof if proof is not None and proof.sign == want else None

    def _stroke(self, i: int, cell: Cell, box: Box) -> Status:
        if self.kernel.stroke_inside(i, box, cell):
            return Status.REGULAR
        if self.kernel.stroke_outside(i, box, cell):
            return Status.UNREACHABLE
        return Status.UNDECIDED

    # -- steering --------------------------------------------------------------------------------
    def _split_axis(self, box: Box, ctx: WBox, legs, hints) -> int:
        """The open axis that most shrinks what is undecided: det J's variation, or a leg's image."""
        open_axes = [a for a in range(3) if box.depth(a) < self.depths[a]]
        score = [0.0, 0.0, 0.0]
        for h in hints:
            total = sum(h)
            if total > 0:
                for a in range(3):
                    score[a] += h[a] / total
        for i, cells in enumerate(legs):
            if _unresolved_measure(cells) > 0:
                jac = np.abs(self.legs[i].ev.image_jacobian_floats(ctx.centre)) * np.asarray(box.widths)
                for row in jac:
                    total = row.sum()
                    if total > 0:
                        for a in range(3):
                            score[a] += row[a] / total
        if any(score[a] > 0 for a in open_axes):
            return max(open_axes, key=lambda a: score[a])
        return max(open_axes, key=lambda a: self.depths[a] - box.depth(a))

    # -- the checker's word ------------------------------------------------------------------------
    def _validated(self, leaf: Leaf) -> Leaf:
        """The leaf as the checker accepts it: a claim it cannot re-prove is withdrawn (undecided)."""
        for _ in range(64):
            rejection = self.check.leaf(leaf)
            if rejection is None:
                return leaf
            kind, *where = rejection.target
            if kind == "mode":
                n = where[0]
                modes = list(leaf.modes)
                modes[n] = ModeResult(modes[n].postures, Status.UNDECIDED)
                leaf = replace(leaf, modes=modes)
            elif kind == "cell":
                i, j = where
                legs = [list(c) for c in leaf.legs]
                old = legs[i][j]
                legs[i][j] = Cell(old.lo, old.hi, UNRESOLVED, over=old.over)
                # the open cells changed: every mode is re-listed, undecided
                modes = [ModeResult(idx, Status.UNDECIDED) for idx, _ in self._modes(legs)] \
                    if all(open_cells(c) for c in legs) else []
                leaf = replace(leaf, legs=legs, modes=modes)
            else:
                raise RuntimeError(f"the engine wrote a leaf the checker rejects as a whole: {rejection} (leaf "
                                   f"{leaf.box.path!r}, box {list(zip(leaf.box.lo, leaf.box.hi))}, legs' cells "
                                   f"{[[(c.lo, c.hi, str(c.kind)) for c in cells] for cells in leaf.legs]})")
        raise RuntimeError(f"the checker keeps rejecting leaf {leaf.box.path!r}")


def _widened(W):
    """The reference leg box, a little wider than the image of X0 so that every sub-box's image fits."""
    lo = tuple(a - REFERENCE_MARGIN * (b - a) - 1e-300 for a, b in zip(W.lo, W.hi))
    hi = tuple(b + REFERENCE_MARGIN * (b - a) + 1e-300 for a, b in zip(W.lo, W.hi))
    return type(W)(lo, hi)


def _undecided(leaf: Leaf, wanted=None) -> int:
    """The leaf's undecided modes (among those ``wanted`` accepts: the others were not looked at)."""
    if wanted is None:
        return sum(m.status == Status.UNDECIDED for m in leaf.modes)
    opens = [open_cells(leg) for leg in leaf.legs]
    return sum(m.status == Status.UNDECIDED and wanted([o[j] for o, j in zip(opens, m.postures)])
               for m in leaf.modes if m.postures is not None)


def _unexamined(idx, cells) -> ModeResult:
    """A mode not asked for: what its cells alone prove (a fold or a limit among them), else undecided."""
    kinds = {c.kind for c in cells}
    if FOLD in kinds:
        return ModeResult(idx, Status.TYPE1)
    if LIMIT in kinds:
        return ModeResult(idx, Status.LIMIT)
    return ModeResult(idx, Status.UNDECIDED)


def _grid(box: Box) -> list[tuple[float, float, float]]:
    """27 candidate poses: the corners, edge and face midpoints and the centre of the box."""
    axes = [(lo, midpoint(lo, hi), hi) for lo, hi in zip(box.lo, box.hi)]
    return [(x, y, p) for x in axes[0] for y in axes[1] for p in axes[2]]


def _variation(values) -> tuple[float, float, float]:
    """Mean |change| of det J's 27 grid values across each axis (for choosing the cut)."""
    v = np.asarray(values).reshape(3, 3, 3)
    return (float(np.abs(v[2] - v[0]).mean()), float(np.abs(v[:, 2] - v[:, 0]).mean()),
            float(np.abs(v[:, :, 2] - v[:, :, 0]).mean()))


def _bounded(D: arb, grad) -> bool:
    """det J's enclosure and its total gradient are finite.  The gradient is not where a root's slope
    dk/dz = -g_z / g_k is not (g_k not signed over the box's hull in pose coordinates): D then has only
    the forms that do without the slope, and the heuristics treat it as they treat an unbounded one (a
    cover is always worth trying; engine 9's measurements were made when such a D came out unbounded)."""
    return D.is_finite() and all(g.is_finite() for g in grad)


def _cover_worth(values, D: arb) -> bool:
    """Floats say a cover by halves may prove what the box's enclosure could not.

    Halving every side roughly halves an enclosure's spread, so a cover can
    only succeed where det J stays clear of 0 by a fair part of that spread.
    """
    if not D.is_finite():
        return True
    return min(abs(v) for v in values) > float(D.rad()) / 4


def _overshoot(D: arb) -> float:
    """How far an unsigned enclosure's radius passes its distance from 0: rad / |mid| (inf if not finite)."""
    mid = abs(float(D.mid())) if D.is_finite() else 0.0
    return float(D.rad()) / mid if mid > 0 else math.inf


def _cover_pieces(box: Box, proven, depth: int = COVER_DEPTH, unbounded=None,
                  weights=(1.0, 1.0, 1.0), deepest_first: bool = False) -> tuple[str, ...] | None:
    """Relative paths of a cover of the box by halves on each of which ``proven(sub)`` holds; None if none.

    Halves are cut across the side widest relative to the box itself, so
    that metres and radians take turns: three levels make the 2 x 2 x 2 cover.

    ``unbounded(sub)`` (asked after ``proven(sub)``): the enclosure tried there
    was unbounded (a hull not proven, or dg/dk not signed over it).  A piece
    whose enclosure and whose parent's both were unbounded says little of its
    own halves, so its deepest pieces are tried first and are its cover if
    they all hold; else its halves, as usual.  So the verdict is the same
    either way; only the pieces may differ.  (On 3-RRF's box zone every half
    and quarter of such a box failed, 2,923 of 2,923 tries, and the eighths
    held; on 3-FRR's, the halves of most such boxes held.)  ``deepest_first``:
    the box's own enclosure was such (unbounded, and far from signed): its
    deepest pieces are tried first too.  (3-RRF's box zone: 4,801 tries
    against 5,749, the same pieces for 484 of its 499 covers.)
    """
    scale = tuple(w or 1.0 for w in box.widths)
    unbounded = unbounded or (lambda sub: False)

    def halves(sub: Box):
        return sub.split(max(range(3), key=lambda a: weights[a] * sub.widths[a] / scale[a]))

    def cover(sub: Box, level: int, parent_unbounded: bool):
        if proven(sub):
            return [sub.path[len(box.path):]]
        if level == 0:
            return None
        if level > 1 and parent_unbounded and unbounded(sub):
            pieces = [sub]
            for _ in range(level):
                pieces = [half for piece in pieces for half in halves(piece)]
            if all(proven(piece) for piece in pieces):
                return [piece.path[len(box.path):] for piece in pieces]
        out = []
        for half in halves(sub):
            got = cover(half, level - 1, unbounded(sub))
            if got is None:
                return None
            out += got
        return out

    got = cover(box, depth, deepest_first)
    return None if got is None else tuple(got)


# -- det J's sign alone ------------------------------------------------------------------------

CLEARANCE = 0.35   # float steering: try a proof when min |det J| > CLEARANCE * its spread over the box
# The same for det J's sign alone (``DetSignProblem``), where a failed proof costs one enclosure and a box
# proven early saves its subtree: on the Codac box at eps side/64 (and side/128), 0.1 leaves 12,156 leaves
# (47,599) against 21,301 (74,818) at 0.35, the same volumes, and runs in 20 % less time; 0.05 is no faster.
TYPE2_CLEARANCE = 0.1


def pose_det_claim(kernel: Kernel, box: Box, pts, values, finest: bool, bits: int, covers: bool,
                   gate: bool, cover_gate: bool = True, clearance: float = CLEARANCE,
                   spread: tuple[float, float] | None = None) -> ModeResult | None:
    """det J's status over a box for the designs whose det J ignores the postures; None: cut the box.

    Floats on the box's 27-point grid steer: one sign, clear of 0 against its
    spread (``gate``; or the box cannot be cut), and the kernel is asked to
    prove that sign (the cheap form first, at the finest boxes the finer one);
    a sign change at the finest boxes is proven by two point values.  What a
    finest box cannot settle that way gets a finer float look (5 x 5 x 5) and
    a cover by halves (``cover_gate``: only where floats say it may succeed).
    ``spread``: the values' (min, max), where the caller has them.
    """
    vmin, vmax = spread if spread is not None else (float(np.min(values)), float(np.max(values)))
    one_sign = vmin > 0 or vmax < 0
    if one_sign:
        want = 1 if vmin > 0 else -1
        if finest or not gate or min(abs(vmin), abs(vmax)) > clearance * (vmax - vmin):
            for form in ("", "expanded") if finest else ("",):
                proof = SignProof(box.path, None, want, precision=bits, form=form)
                if not kernel.sign_proof(proof, box):
                    return ModeResult(None, Status.REGULAR, want, proof=proof)
    if not finest:
        return None
    if not one_sign:
        found = _type2(kernel, pts, values)
        if found is not None:
            return found
    t = np.linspace(0.0, 1.0, 5)
    axes = [np.concatenate([lo + (hi - lo) * t[:-1], [hi]]) for lo, hi in zip(box.lo, box.hi)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    v = kernel_floats(kernel)(grid[:, 0], grid[:, 1], grid[:, 2])
    if v.min() < 0 < v.max():
        return _type2(kernel, [tuple(map(float, p)) for p in grid], v) or ModeResult(None, Status.UNDECIDED)
    if not covers or (cover_gate and not _cover_worth(values, kernel.pose_det_enclosure(box, True))):
        return ModeResult(None, Status.UNDECIDED)
    want = 1 if v[0] > 0 else -1

    def proven(sub: Box) -> bool:
        return kernel.pose_det_proves(sub, want, True)

    pieces = _cover_pieces(box, proven, weights=_variation(values)) or _cover_pieces(box, proven)
    if pieces is not None:
        proof = SignProof(box.path, None, want, tuple(Piece(p) for p in pieces), bits, "expanded")
        if not kernel.sign_proof(proof, box):
            return ModeResult(None, Status.REGULAR, want, proof=proof)
    return ModeResult(None, Status.UNDECIDED)


def _type2(kernel: Kernel, pts, values) -> ModeResult | None:
    """A sign change seen in floats, proven by Arb at the most positive and the most negative pose."""
    hi_p, lo_p = tuple(pts[int(np.argmax(values))]), tuple(pts[int(np.argmin(values))])
    if kernel.point_det_sign(hi_p) == 1 and kernel.point_det_sign(lo_p) == -1:
        return ModeResult(None, Status.TYPE2, witness=((hi_p, 1), (lo_p, -1)),
                          proof=(PointProof(hi_p, 1), PointProof(lo_p, -1)))
    return None


_FLOATS: dict = {}


def kernel_floats(kernel: Kernel) -> "PoseDetFloats":
    """The float det J of the kernel's robot (steering), made once."""
    key = id(kernel)
    got = _FLOATS.get(key)
    if got is None or got[0] is not kernel:
        _FLOATS.clear()
        got = _FLOATS[key] = (kernel, PoseDetFloats(kernel.robot))
    return got[1]


_UNIT_GRID = np.array([(i, j, k) for i in range(3) for j in range(3) for k in range(3)], dtype=float) / 2.0


class PoseDetFloats:
    """det J of a pose-only design in floats, vectorised over arrays of poses (steering only)."""

    def __init__(self, robot: Robot):
        fns = LEGS[robot.design]
        self.jacobian = fns.row_jacobian
        self.params = [leg.parameters() for leg in robot.legs]

    def __call__(self, x, y, phi) -> np.ndarray:
        rows = []
        with np.errstate(all="ignore"):
            for ps in self.params:
                r = self.jacobian(NUMPY, x, y, phi, 0.0, *ps)
                rows += [np.broadcast_to(np.asarray(v, dtype=float), np.shape(x)) for v in r[:3]]
            return det3(NUMPY, *rows)


class DetSignProblem:
    """det J's sign over pose boxes, for designs where it is a function of the pose alone.

    A batch of boxes is steered at once: det J in floats on a 3 x 3 x 3 grid
    of every box (numpy), so that an Arb proof is tried only where the floats
    promise one (the 27 values share a sign, clear of 0 against their spread)
    and a box whose values change sign is cut across the axis they vary most
    along.  At the finest boxes: a sign change seen in floats is proven by two
    Arb point values (``type2``), a box whose floats keep one sign is proven
    regular on itself or on a cover by halves, anything else is undecided.
    Arb point values at grid corners are kept: neighbouring boxes share them.
    """

    def __init__(self, spec: MapSpec):
        if not pose_only(spec.robot):
            raise ValueError(f"{spec.robot.design_name}: det J depends on the postures; type2_only needs "
                             "3-RFR, 3-RFP or 3-PFR")
        self.spec = spec
        self.bits = spec.settings.precision
        self.floats = PoseDetFloats(spec.robot)
        self.check = _Checked(spec)
        self.kernel = self.check.kernel
        self.depths = depths_for(spec.root, spec.settings.eps)

    def root(self, box: Box) -> Node:
        return Node(box)

    def unfinished(self, node: Node) -> Leaf:
        return Leaf(node.box, [], [ModeResult(None, Status.UNDECIDED)], self.bits)

    def examine(self, nodes, finest) -> list:
        boxes = [n.box for n in nodes]
        lo = np.array([b.lo for b in boxes])
        hi = np.array([b.hi for b in boxes])
        pts = lo[:, None, :] + (hi - lo)[:, None, :] * _UNIT_GRID[None, :, :]
        for a in range(3):           # the grid's ends are the box's exact bounds: witnesses are poses of the box
            pts[:, _UNIT_GRID[:, a] == 1.0, a] = hi[:, None, a]
        values = self.floats(pts[..., 0], pts[..., 1], pts[..., 2])
        vmin, vmax = values.min(axis=1), values.max(axis=1)
        v = values.reshape(-1, 3, 3, 3)
        variation = np.stack([np.abs(v[:, 2] - v[:, 0]).mean(axis=(1, 2)), np.abs(v[:, :, 2] - v[:, :, 0]).mean(axis=(1, 2)),
                              np.abs(v[:, :, :, 2] - v[:, :, :, 0]).mean(axis=(1, 2))], axis=1)
        out = []
        with precision(self.bits):
            for n, box in enumerate(boxes):
                out.append(self._one(box, finest[n], pts[n], values[n], float(vmin[n]), float(vmax[n]),
                                     variation[n]))
        return out

    def _one(self, box: Box, finest: bool, pts, values, vmin: float, vmax: float, variation):
        result = pose_det_claim(self.kernel, box, pts, values, finest, self.bits, True, gate=True, cover_gate=False,
                                clearance=TYPE2_CLEARANCE, spread=(vmin, vmax))
        if result is not None:
            return self._leaf(box, result)
        open_axes = [a for a in range(3) if box.depth(a) < self.depths[a]]
        axis = max(open_axes, key=lambda a: (variation[a], self.depths[a] - box.depth(a)))
        return Split(axis)

    def _leaf(self, box: Box, mode: ModeResult) -> Leaf:
        leaf = Leaf(box, [], [mode], self.bits)
        if self.check.leaf(leaf) is not None:
            leaf = Leaf(box, [], [ModeResult(None, Status.UNDECIDED)], self.bits)
        return leaf
