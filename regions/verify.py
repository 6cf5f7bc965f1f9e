"""The independent checker: re-prove every claim of a region map from the certificates it carries.

It shares with the engine only the formulas (the generated evaluators of
``pcr_certify.symbolic._generated``), the ball helpers of ``certify.interval``,
boxes and the plain data of ``certify.data``; the engine's search, leg
solver, enclosures and paver are never imported (a test checks
``sys.modules``).  It searches nothing: every leg box, curvature cell, hull,
cover piece, root interval and witness it checks is read from the map, and
each is checked once, by one enclosure, at ``EXTRA_BITS`` more than the
precision the engine proved it at.  The engine runs this same checker on
what it is about to write (``validate``), so a map it produced honestly
always passes.

What is checked, leaf by leaf (the first failure is reported, with its leaf):

* the leaves tile ``X0``: each leaf's bounds are what its bisection path from
  ``X0`` gives, the paths are prefix-free and their volumes add up to 1;
* per leg, the cells partition the curvature range, and each cell's leg box
  holds the image of the leaf in the leg's own coordinates (``w(leaf)``,
  enclosed here); over its leg box a ``free`` cell has g of its sign, a
  ``posture`` cell dg/dk of its sign and g of opposite strict signs at its
  ends and at its hull's ends; a ``fold`` has strictly signed ends and two
  witness poses of the leaf whose root counts (each a partition of the cell
  into proven pieces at that pose) differ; a ``limit`` cell touches the
  end of the curvature range, is monotone, has a signed inner end and holds
  one root at one witness and none at the other;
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

from flint import arb
from pcr_certify.certify.box import Box, box_from_path
from pcr_certify.certify.data import CellKind, Leaf, SignProof, Status, open_cells, same_root
from pcr_certify.certify.interval import ARB, ball, midpoint, precision, sign
from pcr_certify.symbolic._generated import LEGS, cofactors3, det3

from .mapfile import MapError

__all__ = ["EXTRA_BITS", "VerifyError", "Rejection", "Checker", "CheckerSpec", "check_tiling", "verify_leaves",
           "verify_stream", "verify_document", "MapError"]

EXTRA_BITS = 32          # verify above the precision the engine proved each claim at


class VerifyError(Exception):
    def __init__(self, where: str, why: str):
        self.where, self.why = where, why
        super().__init__(f"{where}: {why}")


class Rejection(VerifyError):
    """A claim of one leaf that does not hold; ``target`` says which, so the engine can withdraw it.

    ``("cell", leg, index)`` or ``("mode", index)`` or ``("leaf", None)``.
    """

    def __init__(self, where: str, why: str, target=("leaf", None)):
        super().__init__(where, why)
        self.target = target


def _balls(v) -> tuple[arb, ...]:
    return tuple(e if isinstance(e, arb) else arb(e) for e in (v if isinstance(v, tuple) else (v,)))


def _meet(a: arb, b: arb) -> arb:
    """Two enclosures of one value: their intersection."""
    return a.intersection(b) if a.overlaps(b) else a


def _box_balls(lo, hi):
    X = tuple(ball(a, b) for a, b in zip(lo, hi))
    c = tuple(midpoint(a, b) if b > a else a for a, b in zip(lo, hi))
    return X, c, tuple(x - ci for x, ci in zip(X, c))


class _Leg:
    """One leg's generated functions with its parameters as balls (tolerances: every robot in them)."""

    def __init__(self, leg):
        self.leg = leg
        self.f = LEGS[leg.word]
        self.dim = self.f.leg_dim
        p, q = self.f.factor
        self.c = arb(p) / q
        self.params = tuple(ball(lo, hi) for lo, hi in leg.parameter_ranges())
        self.k_range = leg.k_range

    # the pose's image in the leg's own coordinates
    def image(self, lo, hi) -> tuple[arb, ...]:
        X, c, d = _box_balls(lo, hi)
        jac = _balls(self.f.leg_coordinates_jacobian(ARB, *X, *self.params))
        at_c = _balls(self.f.leg_coordinates(ARB, *(arb(v) for v in c), *self.params))
        out = []
        for i in range(self.dim):
            grads = jac[self.dim + 3 * i: self.dim + 3 * i + 3]
            out.append(_meet(jac[i], at_c[i] + sum((g * dz for g, dz in zip(grads, d)), arb(0))))
        return tuple(out)

    def image_at(self, pose) -> tuple[arb, ...]:
        return _balls(self.f.leg_coordinates(ARB, *(arb(v) for v in pose), *self.params))

    # the closure in the leg's own coordinates
    def g_range(self, W: tuple[arb, ...], centre, k_lo: float, k_hi: float) -> arb:
        """g over W x [k_lo, k_hi]: natural extension met with the mean value form."""
        K = ball(k_lo, k_hi)
        g = _balls(self.f.leg_closure_gradient(ARB, *W, K, *self.params))
        kc = midpoint(k_lo, k_hi) if k_hi > k_lo else k_lo
        gc = _balls(self.f.leg_closure_gradient(ARB, *(arb(v) for v in centre), arb(kc), *self.params))[0]
        offsets = (*(w - v for w, v in zip(W, centre)), K - kc)
        return _meet(g[0], gc + sum((gi * di for gi, di in zip(g[1:], offsets)), arb(0)))

    def gk_range(self, W, centre, k_lo: float, k_hi: float) -> arb:
        """dg/dk over W x [k_lo, k_hi]: natural extension met with the mean value form (Hessian)."""
        K = ball(k_lo, k_hi)
        kc = midpoint(k_lo, k_hi) if k_hi > k_lo else k_lo
        natural = _balls(self.f.leg_closure_gradient(ARB, *W, K, *self.params))[-1]
        h = _balls(self.f.leg_closure_hessian(ARB, *W, K, *self.params))
        n = self.dim + 1
        row = [h[_tri(n, j, n - 1)] for j in range(n)]            # d(g_k)/d(w.., k)
        gkc = _balls(self.f.leg_closure_gradient(ARB, *(arb(v) for v in centre), arb(kc), *self.params))[-1]
        offsets = (*(w - v for w, v in zip(W, centre)), K - kc)
        return _meet(natural, gkc + sum((r * di for r, di in zip(row, offsets)), arb(0)))

    # the closure in pose coordinates (rows of J and their derivatives)
    def gradient(self, X, K):
        return _balls(self.f.closure_gradient(ARB, *X, K, *self.params))

    def hessian(self, X, K):
        return _balls(self.f.closure_hessian(ARB, *X, K, *self.params))


def _tri(n: int, i: int, j: int) -> int:
    """Index of entry (i, j) of a symmetric n x n matrix stored as its upper triangle row by row."""
    if i > j:
        i, j = j, i
    return i * n - i * (i - 1) // 2 + (j - i)


_H4 = {(0, 0): 0, (0, 1): 1, (0, 2): 2, (0, 3): 3, (1, 1): 4, (1, 2): 5, (1, 3): 6, (2, 2): 7, (2, 3): 8, (3, 3): 9}


def _h4(h, i, j):
    return h[_H4[(min(i, j), max(i, j))]]


@dataclass(frozen=True)
class CheckerSpec:
    """What a checker needs, as data (so worker processes can build their own)."""

    robot: object
    root: Box
    selection: frozenset | None = None
    type2_only: bool = False
    split_ratio: float = 0.5

    def build(self) -> "Checker":
        return Checker(self.robot, self.root, self.selection, self.type2_only, self.split_ratio)


class Checker:
    """Re-proves a map's claims leaf by leaf; what several leaves share is checked once."""

    def __init__(self, robot, root: Box, selection=None, type2_only: bool = False, split_ratio: float = 0.5):
        self.robot = robot
        self.root = root
        self.selection = selection
        self.type2_only = type2_only
        self.ratio = split_ratio
        self.legs = [_Leg(leg) for leg in robot.legs]
        self.pose_only = not LEGS[robot.design].row_uses_k
        self._cells: dict = {}        # (leg, cell, bits) -> None or the reason it fails
        self._proofs: dict = {}       # (id of a sign proof, bits) -> None or the reason
        self._boxes: dict = {}        # path -> Box

    def box(self, path: str) -> Box:
        b = self._boxes.get(path)
        if b is None:
            b = self._boxes[path] = box_from_path(self.root, path, self.ratio)
            if len(self._boxes) > 100_000:
                self._boxes.clear()
        return b

    # -- one leaf ---------------------------------------------------------------------------
    def check_leaf(self, leaf: Leaf, where: str = "leaf") -> None:
        """Raise Rejection at the first claim of the leaf that does not hold."""
        with precision(leaf.precision + EXTRA_BITS):
            if self.type2_only:
                self._type2_only_leaf(leaf, where)
                return
            if len(leaf.legs) != 3:
                raise Rejection(where, "three legs expected")
            for i, cells in enumerate(leaf.legs):
                self._leg(i, leaf, cells, f"{where}, leg {i + 1}")
            self._modes(leaf, where)

    def _leg(self, i: int, leaf: Leaf, cells, where: str) -> None:
        leg = self.legs[i]
        k_lo, k_hi = leg.k_range
        if not cells or cells[0].lo != k_lo or cells[-1].hi != k_hi:
            raise Rejection(where, f"cells do not span the curvature range [{k_lo!r}, {k_hi!r}]")
        for a, b in zip(cells, cells[1:]):
            if a.hi != b.lo:
                raise Rejection(where, f"cells [{a.lo!r}, {a.hi!r}] and [{b.lo!r}, {b.hi!r}] do not abut")
        image = leg.image(leaf.box.lo, leaf.box.hi)
        for j, cell in enumerate(cells):
            here = f"{where}, cell {j} [{cell.lo!r}, {cell.hi!r}] ({cell.kind})"
            if not cell.lo < cell.hi:
                raise Rejection(here, "empty cell", ("cell", i, j))
            if cell.kind == CellKind.UNRESOLVED:
                continue
            W = cell.over
            if W is None or len(W.lo) != leg.dim or len(W.hi) != leg.dim:
                raise Rejection(here, f"no leg box of {leg.dim} coordinates for the cell", ("cell", i, j))
            if not all(v.lower() >= lo and v.upper() <= hi for v, lo, hi in zip(image, W.lo, W.hi)):
                raise Rejection(here, "the leaf's image in the leg's coordinates is not inside the cell's leg box",
                                ("cell", i, j))
            key = (i, cell, leaf.precision)
            if key not in self._cells:
                self._cells[key] = self._cell_over_leg_box(leg, cell)
            why = self._cells[key]
            if why:
                raise Rejection(here, why, ("cell", i, j))
            if cell.kind in (CellKind.FOLD, CellKind.LIMIT):
                self._witnesses(leg, leaf.box, cell, here, (i, j))

    def _cell_over_leg_box(self, leg: _Leg, cell) -> str | None:
        """Why the cell's claim over its leg box fails, or None when it holds."""
        W, centre, _ = _box_balls(cell.over.lo, cell.over.hi)
        at = lambda k: sign(leg.g_range(W, centre, k, k))  # noqa: E731
        points = [cell.lo, *cell.cuts, cell.hi]
        if any(not a < b for a, b in zip(points, points[1:])):
            return "the cuts of the cell are not inside it, in increasing order"

        def monotone() -> int:
            """dg/dk's one sign on every piece between the cuts (0: not proven)."""
            signs = {sign(leg.gk_range(W, centre, a, b)) for a, b in zip(points, points[1:])}
            return signs.pop() if len(signs) == 1 else 0

        if cell.kind == CellKind.FREE:
            if cell.sign not in (1, -1):
                return "a free cell needs the sign of g"
            if not cell.cuts and sign(leg.g_range(W, centre, cell.lo, cell.hi)) == cell.sign:
                return None
            # monotone in k with ends of the same sign: no root either
            if monotone() and at(cell.lo) == cell.sign and at(cell.hi) == cell.sign:
                return None
            return "g not proven of the stated sign (a posture may hide here)"
        if cell.kind == CellKind.POSTURE:
            s = cell.sign
            if s not in (1, -1) or monotone() != s:
                return "dg/dk not proven of the stated sign"
            t_lo, t_hi = cell.tight or (cell.lo, cell.hi)
            if not cell.lo <= t_lo <= t_hi <= cell.hi:
                return "the hull is not inside its cell"
            for k, want in ((cell.lo, -s), (cell.hi, s), (t_lo, -s), (t_hi, s)):
                if at(k) != want:
                    return f"g at k = {k!r} not proven of sign {want:+d}"
            return None
        if cell.kind == CellKind.FOLD:
            if not (at(cell.lo) and at(cell.hi)):
                return "g at the cell's ends not proven nonzero"
            return None
        if cell.kind == CellKind.LIMIT:
            k_lo, k_hi = leg.k_range
            at_lo, at_hi = cell.lo == k_lo, cell.hi == k_hi
            inner = cell.hi if at_lo else cell.lo
            if at_lo == at_hi or cell.sign not in (1, -1) or monotone() != cell.sign or not at(inner):
                return "not a monotone cell at a curvature limit with a signed inner end"
            return None
        return "unknown cell kind"

    def _witnesses(self, leg: _Leg, box: Box, cell, here: str, target) -> None:
        if not cell.witness or len(cell.witness) != 2:
            raise Rejection(here, "no witness poses", ("cell", *target))
        counts = []
        for wit in cell.witness:
            if not box.contains(wit.pose):
                raise Rejection(here, "a witness pose lies outside the leaf", ("cell", *target))
            n = self._count(leg, wit.pose, cell.lo, cell.hi, wit.cuts)
            if n != wit.count:
                raise Rejection(here, f"at {list(wit.pose)} the root count is not proven to be {wit.count}",
                                ("cell", *target))
            counts.append(n)
        if counts[0] == counts[1] or (cell.kind == CellKind.LIMIT and sorted(counts) != [0, 1]):
            raise Rejection(here, f"root counts {counts} do not prove a {cell.kind}", ("cell", *target))

    def _count(self, leg: _Leg, pose, lo: float, hi: float, cuts) -> int | None:
        """Roots at one pose in [lo, hi]: each piece between the given cuts proven free or one root."""
        points = [lo, *cuts, hi]
        if any(not a < b for a, b in zip(points, points[1:])):
            return None
        w = leg.image_at(pose)
        centre = tuple(float(v.mid()) for v in w)
        at = {k: sign(leg.g_range(w, centre, k, k)) for k in points}
        count = 0
        for a, b in zip(points, points[1:]):
            if sign(leg.g_range(w, centre, a, b)):
                continue
            if sign(leg.gk_range(w, centre, a, b)) and at[a] and at[b]:
                count += at[a] != at[b]
                continue
            return None
        return count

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
            cells = [opens[i][j] for i, j in enumerate(m.postures)]
            kinds = {c.kind for c in cells}
            here = f"{where}, mode {list(m.postures)} ({m.status})"
            target = ("mode", n)
            if m.status == Status.UNDECIDED:
                continue
            if m.status == Status.TYPE1:
                if CellKind.FOLD not in kinds:
                    raise Rejection(here, "no proven fold among its postures", target)
            elif m.status == Status.LIMIT:
                if CellKind.LIMIT not in kinds:
                    raise Rejection(here, "no proven limit crossing among its postures", target)
            elif m.status == Status.UNREACHABLE:
                if kinds != {CellKind.POSTURE} or not any(self._stroke_outside(i, leaf.box, c)
                                                          for i, c in enumerate(cells)):
                    raise Rejection(here, "no posture proven outside its stroke limits", target)
            elif m.status == Status.REGULAR:
                if kinds != {CellKind.POSTURE} or m.sign not in (1, -1):
                    raise Rejection(here, "a regular mode needs three proven postures and a sign", target)
                self._regular(leaf, cells, m, here, target)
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
        if self.pose_only:
            if proof.cells is not None:
                raise Rejection(here, "det J ignores the postures: its proof names none", target)
        elif proof.cells is None or not all(same_root(a, b) for a, b in zip(proof.cells, cells)):
            raise Rejection(here, "the sign proof is along postures that are not the leaf's", target)
        why = self.sign_proof(proof)
        if why:
            raise Rejection(here, why, target)

    def sign_proof(self, proof: SignProof) -> str | None:
        """Why the proof does not prove det J's sign over its box, or None (checked once per proof)."""
        key = (id(proof), proof.precision)
        cached = self._proofs.get(key)
        if cached is not None:
            return cached[1]
        with precision(proof.precision + EXTRA_BITS):
            why = self._sign_proof(proof)
        self._proofs[key] = (proof, why)        # the proof is kept alive, so its id stays its own
        return why

    def _sign_proof(self, proof: SignProof) -> str | None:
        box = self.box(proof.path)
        paths = [p.path for p in proof.pieces]
        if not paths or any(not set(p) <= set("abcABC") for p in paths):
            return "a cover piece has a bad path"
        if sum(Fraction(1, 2 ** len(p)) for p in paths) != 1 or any(
                b.startswith(a) for a in paths for b in paths if a is not b and a != b) or len(set(paths)) != len(paths):
            return "the cover pieces do not tile the proof's box"
        if not self.pose_only:
            # the postures' proofs must hold over the whole box of the claim, not only over the leaf
            for i, (leg, cell) in enumerate(zip(self.legs, proof.cells)):
                if cell.kind != CellKind.POSTURE or cell.over is None:
                    return "the sign proof's postures are not proven posture cells"
                image = leg.image(box.lo, box.hi)
                if not all(v.lower() >= lo and v.upper() <= hi for v, lo, hi in zip(image, cell.over.lo, cell.over.hi)):
                    return f"the box's image is not inside the leg box of posture {i + 1}"
                key = (i, cell, proof.precision)
                if key not in self._cells:
                    self._cells[key] = self._cell_over_leg_box(leg, cell)
                if self._cells[key]:
                    return f"posture {i + 1}: {self._cells[key]}"
        for piece in proof.pieces:
            sub = box_from_path(box, piece.path, self.ratio) if piece.path else box
            if self.pose_only:
                s = self._pose_det_sign(sub.lo, sub.hi)
            else:
                if piece.hulls is None or len(piece.hulls) != 3 or piece.roots is None or len(piece.roots) != 3:
                    return "a cover piece without root hulls"
                s = self._det_sign(proof.cells, piece.hulls, piece.roots, sub)
            if s != proof.sign:
                return f"det J not proven of sign {proof.sign:+d} on cover piece {piece.path!r}"
        return None

    def _hull_ok(self, leg: _Leg, cell, hull, sub: Box) -> bool:
        lo, hi = hull
        if not cell.lo <= lo <= hi <= cell.hi:
            return False
        w = leg.image(sub.lo, sub.hi)
        centre = tuple(float(v.mid()) for v in w)
        return sign(leg.g_range(w, centre, lo, lo)) == -cell.sign and sign(leg.g_range(w, centre, hi, hi)) == cell.sign

    def _det_sign(self, cells, hulls, roots, sub: Box) -> int:
        """det J's sign over a pose box along three posture roots with the given hulls (0: not proven)."""
        for leg, cell, hull in zip(self.legs, cells, hulls):
            if not self._hull_ok(leg, cell, hull, sub):
                return 0
        X, c, d = _box_balls(sub.lo, sub.hi)
        rows, drows_z, drows_k, k_off, rows_c, dk_dz = [], [], [], [], [], []
        for leg, cell, (t_lo, t_hi), root in zip(self.legs, cells, hulls, roots):
            kc = _root_at(leg, c, (t_lo, t_hi), root, cell.sign)
            if kc is None:
                return 0
            T = ball(t_lo, t_hi)
            g = leg.gradient(X, T)
            h = leg.hessian(X, T)
            rows.append([leg.c * g[1 + j] for j in range(3)])
            drows_z.append([[leg.c * _h4(h, j, z) for j in range(3)] for z in range(3)])
            drows_k.append([leg.c * _h4(h, j, 3) for j in range(3)])
            k_off.append(T - kc)
            dk_dz.append([-g[1 + z] / g[4] for z in range(3)])     # implicit function theorem: g_k != 0 on T
            gc = leg.gradient(tuple(arb(v) for v in c), kc)
            rows_c.append([leg.c * gc[1 + j] for j in range(3)])
        flat = [v for r in rows for v in r]
        natural = det3(ARB, *flat)
        cof = cofactors3(ARB, *flat)
        at_c = det3(ARB, *(v for r in rows_c for v in r))
        # (1) mean value form in (x, y, phi, k1, k2, k3): (p, k(p)) and (c, k(c)) both lie in X x T
        terms = at_c
        for z in range(3):
            terms = terms + sum((drows_z[i][z][j] * cof[3 * i + j] for i in range(3) for j in range(3)), arb(0)) * d[z]
        for i in range(3):
            terms = terms + sum((drows_k[i][j] * cof[3 * i + j] for j in range(3)), arb(0)) * k_off[i]
        D = _meet(natural, terms)
        if sign(D):
            return sign(D)
        # (2) along the postures: det J(p, k(p)) is a function of the pose, with total derivative
        # sum_ij cof_ij (d row_ij/dz + d row_ij/dk_i dk_i/dz)
        total = at_c
        for z in range(3):
            total = total + sum(((drows_z[i][z][j] + drows_k[i][j] * dk_dz[i][z]) * cof[3 * i + j]
                                 for i in range(3) for j in range(3)), arb(0)) * d[z]
        D = _meet(D, total)
        if sign(D):
            return sign(D)
        # (3) multilinear in the rows r_i + v_i (r_i at the centre, v_i their variation over the box):
        # D = D(r) + sum_i cof(r)_i . v_i + (products of two or three variations), exactly
        cof_c = cofactors3(ARB, *(v for r in rows_c for v in r))
        variation = []
        for i in range(3):
            v = []
            for j in range(3):
                lin = sum((drows_z[i][z][j] * d[z] for z in range(3)), drows_k[i][j] * k_off[i])
                v.append(_meet(rows[i][j] - rows_c[i][j], lin))
            variation.append(v)
        first = arb(0)
        for i in range(3):
            w = cof_c[3 * i: 3 * i + 3]
            lin = sum((sum((w[j] * drows_z[i][z][j] for j in range(3)), arb(0)) * d[z] for z in range(3)),
                      sum((w[j] * drows_k[i][j] for j in range(3)), arb(0)) * k_off[i])
            first = first + _meet(lin, sum((w[j] * variation[i][j] for j in range(3)), arb(0)))
        second = arb(0)
        for i, j in ((0, 1), (0, 2), (1, 2)):
            rows2 = [list(r) for r in rows_c]
            rows2[i], rows2[j] = variation[i], variation[j]
            second = second + det3(ARB, *(v for r in rows2 for v in r))
        third = det3(ARB, *(v for r in variation for v in r))
        return sign(_meet(D, at_c + first + second + third))

    def _pose_det(self, lo, hi):
        """det J of a design whose rows ignore k, over a pose box: (enclosure, gradient enclosures)."""
        X, c, d = _box_balls(lo, hi)
        k0 = arb(0)
        rows, drows, rows_c = [], [], []
        for leg in self.legs:
            g = leg.gradient(X, k0)
            h = leg.hessian(X, k0)
            rows += [leg.c * g[1 + j] for j in range(3)]
            drows.append([[leg.c * _h4(h, j, z) for j in range(3)] for z in range(3)])
            gc = leg.gradient(tuple(arb(v) for v in c), k0)
            rows_c += [leg.c * gc[1 + j] for j in range(3)]
        cof = cofactors3(ARB, *rows)
        grad = [sum((drows[i][z][j] * cof[3 * i + j] for i in range(3) for j in range(3)), arb(0)) for z in range(3)]
        mv = det3(ARB, *rows_c) + sum((g * dz for g, dz in zip(grad, d)), arb(0))
        return _meet(det3(ARB, *rows), mv), grad

    def _pose_det_sign(self, lo, hi) -> int:
        """Its sign over the box; where it is monotone along some axes, from the two extreme faces."""
        D, grad = self._pose_det(lo, hi)
        if sign(D):
            return sign(D)
        s = [sign(g) for g in grad]
        if not any(s):
            return 0
        low = (tuple(hi[a] if s[a] < 0 else lo[a] for a in range(3)), tuple(lo[a] if s[a] > 0 else hi[a] for a in range(3)))
        high = (tuple(hi[a] if s[a] > 0 else lo[a] for a in range(3)), tuple(lo[a] if s[a] < 0 else hi[a] for a in range(3)))
        s_low, s_high = sign(self._pose_det(*low)[0]), sign(self._pose_det(*high)[0])
        return s_low if s_low == s_high else 0

    def _point_det_sign(self, pose, cells, roots) -> int:
        """det J's sign at one pose on roots enclosed in ``roots`` (checked to hold them there)."""
        P = tuple(arb(v) for v in pose)
        rows = []
        for i, leg in enumerate(self.legs):
            if cells is None:
                k = arb(0)
            else:
                lo, hi = roots[i]
                cell = cells[i]
                if not cell.lo <= lo <= hi <= cell.hi:
                    return 0
                w = leg.image_at(pose)
                centre = tuple(float(v.mid()) for v in w)
                if sign(leg.g_range(w, centre, lo, lo)) != -cell.sign or sign(leg.g_range(w, centre, hi, hi)) != cell.sign:
                    return 0
                k = ball(lo, hi)
            g = leg.gradient(P, k)
            rows += [leg.c * g[1 + j] for j in range(3)]
        return sign(det3(ARB, *rows))

    def _type2(self, box: Box, cells, m, here: str, target) -> None:
        proofs = m.proof
        if not proofs or len(proofs) != 2 or {p.sign for p in proofs} != {1, -1}:
            raise Rejection(here, "a type2 claim needs two witnesses of opposite signs", target)
        for p in proofs:
            if not box.contains(p.pose):
                raise Rejection(here, f"witness {list(p.pose)} lies outside the leaf", target)
            on = None if self.pose_only else cells
            if self.pose_only != (p.roots is None) or (not self.pose_only and len(p.roots) != 3):
                raise Rejection(here, "witness roots missing or misplaced", target)
            if self._point_det_sign(p.pose, on, p.roots) != p.sign:
                raise Rejection(here, f"det J at witness {list(p.pose)} not proven of sign {p.sign:+d}", target)

    def _stroke_outside(self, i: int, box: Box, cell) -> bool:
        leg = self.legs[i]
        limits = leg.leg.stroke_limits
        if limits is None or leg.f.stroke_gradient is None:
            return False
        X, _, _ = _box_balls(box.lo, box.hi)
        s = _balls(leg.f.stroke_gradient(ARB, *X, ball(*(cell.tight or (cell.lo, cell.hi))), *leg.params))[0]
        return bool(s < arb(limits[0]) or s > arb(limits[1]))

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
            why = self.sign_proof(proof)
            if why:
                raise Rejection(here, why, ("mode", 0))
        elif m.status == Status.TYPE2:
            self._type2(leaf.box, None, m, here, ("mode", 0))
        elif m.status != Status.UNDECIDED:
            raise Rejection(here, "a type2_only map has regular, type2 and undecided leaves only", ("mode", 0))


def _root_at(leg: _Leg, pose, hull, root, s: int) -> arb | None:
    """The given interval ``root`` (inside ``hull``) holds the posture's root at the pose: its ends have signs -s, s."""
    lo, hi = root
    if not hull[0] <= lo <= hi <= hull[1]:
        return None
    w = leg.image_at(pose)
    centre = tuple(float(v.mid()) for v in w)
    if sign(leg.g_range(w, centre, lo, lo)) != -s or sign(leg.g_range(w, centre, hi, hi)) != s:
        return None
    return ball(lo, hi)


# -- the whole map ------------------------------------------------------------------------

def check_tiling(root: Box, paths, ratio: float) -> None:
    """The leaves' bisection paths tile X0 (bounds are re-derived from the paths by the reader)."""
    paths = sorted(paths)
    for a, b in zip(paths, paths[1:]):
        if b.startswith(a):
            raise VerifyError(f"leaf {b!r}", f"overlaps leaf {a!r}")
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
    if not partial:
        check_tiling(spec.root, paths, spec.split_ratio)
    return {"leaves": n_leaves, "precision": bits + EXTRA_BITS, "design": spec.robot.design_name}


def verify_stream(head, leaves, path="<map>", progress=None, executor=None) -> dict:
    """Check a map given as its head (``regions.mapfile.MapHead``) and an iterator of its leaves."""
    spec = head.checker_spec()
    return verify_leaves(spec, leaves, executor, progress, partial=head.partial)


def verify_document(region_map, executor=None, progress=None) -> dict:
    """Check a map held in memory (a ``regions.mapfile.RegionMap``)."""
    return verify_leaves(region_map.checker_spec(), region_map.leaves, executor, progress,
                         partial=getattr(region_map, "partial", False))
