"""Certified forward kinematics: every platform pose with given link curvatures, each proven.

Given one curvature per leg, K = (k_1, k_2, k_3), the platform poses
(x, y, phi) of a box X0 where the robot closes are the solutions of

    g_i(x, y, phi, k_i) = 0,   i = 1, 2, 3,

three equations in three unknowns (the assembly modes).  Their Jacobian in
(x, y, phi) has the rows dg_i/d(x, y, phi), i.e. the rows of the paper's J
divided by the design's constant c: a solution is regular exactly where
det J != 0.

**Proofs** (Arb balls from the exact binary bounds of every box, the leg
parameters as balls, so tolerances are covered):

* *no solution in a box X*: some g_i(X, k_i) excludes 0 (natural extension
  intersected with the mean-value form), or the Krawczyk image K(X) misses X;
* *exactly one solution in a box U*: the Krawczyk image
  ``K(U) = c - Y F(c) + (I - Y F'(U)) (U - c)``, with c a point of U and Y
  any real matrix (the float inverse of F'(c)), lies in the interior of U
  (Krawczyk 1969, Moore 1977: then U holds a zero, and only one).
  Iterating ``U <- K(U) ∩ U`` gives a tight enclosure T of it.

Every part of X0 is either proven solution-free or lies in the uniqueness
box of a listed solution, so the count is proven complete unless some
boxes stay undecided at the smallest width (a singular or near-singular
solution: det J = 0 there, where Krawczyk cannot succeed), which are
returned.  Two listed solutions are the same when one's enclosure lies in
the other's uniqueness box, different when their enclosures are disjoint.

At each solution, for each leg: the given curvature is an exact root of
g_i(s, .) (s solves the system); it is proven a simple root (dg/dk of one
sign on an interval about k_i on which g changes sign), and its index among
the leg's roots in its curvature range is counted by a certified 1-D root
isolation (:func:`isolate_roots`); k_i of K, det J and its sign are
enclosed at T.  Floats only steer: centres, Y, where to cut.

The 1-D root isolation and the leg evaluator are also used by
``certify.path``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from flint import arb, ctx
from pcr_certify.symbolic import _generated
from pcr_certify.symbolic.numeric import SCALAR
from pcr_certify.symbolic.robot import Leg, Robot

from .box import Box
from .interval import ARB, ball, lower, midpoint, precision, sign, tighter, upper

__all__ = ["LegBalls", "RootPiece", "isolate_roots", "count_roots", "LegPosture", "Solution", "FKResult",
           "forward_kinematics", "krawczyk", "pose_balls"]


# -- one leg's generated functions on balls ------------------------------------------------

class LegBalls:
    """Arb evaluations of one leg's generated functions, its parameters as balls (tolerances included)."""

    def __init__(self, leg: Leg):
        self.leg = leg
        p, q = getattr(_generated, f"{leg.word}_FACTOR")
        self.factor = arb(p) / q
        self.params = tuple(ball(lo, hi) for lo, hi in leg.parameter_ranges())
        self.float_params = leg.parameters()
        self._grad = getattr(_generated, f"{leg.word}_closure_gradient")
        self._hess = getattr(_generated, f"{leg.word}_closure_hessian")
        self._row_entry = getattr(_generated, f"{leg.word}_row_entry")
        self._stroke = getattr(_generated, f"{leg.word}_stroke_gradient", None)

    def gradient(self, x, y, phi, k) -> tuple[arb, arb, arb, arb, arb]:
        """(g, g_x, g_y, g_phi, g_k) on balls."""
        return tuple(_arb(v) for v in self._grad(ARB, x, y, phi, k, *self.params))

    def hessian(self, x, y, phi, k) -> tuple[arb, ...]:
        """xx xy xphi xk yy yphi yk phiphi phik kk on balls."""
        return tuple(_arb(v) for v in self._hess(ARB, x, y, phi, k, *self.params))

    def row_entry(self, x, y, phi, k) -> tuple[arb, arb, arb, arb]:
        """(J_i1, J_i2, J_i3, k_i) on balls."""
        return tuple(_arb(v) for v in self._row_entry(ARB, x, y, phi, k, *self.params))

    def stroke(self, x, y, phi, k) -> arb | None:
        """The signed prismatic stroke on balls (None for designs without one)."""
        return None if self._stroke is None else _arb(self._stroke(ARB, x, y, phi, k, *self.params)[0])

    def float_gradient(self, x, y, phi, k) -> tuple[float, ...]:
        """(g, g_x, g_y, g_phi, g_k) in floats at the nominal parameters (steering only)."""
        return self._grad(SCALAR, x, y, phi, k, *self.float_params)

    def closure_over(self, P, k: arb, centre=None) -> arb:
        """g over the pose box P (balls) at curvature k, natural and mean-value (about ``centre``)."""
        grad = self.gradient(*P, k)
        if centre is None:
            return grad[0]
        at_c = self.gradient(*(arb(c) for c in centre), k)[0]
        mv = at_c + sum((grad[1 + j] * (P[j] - centre[j]) for j in range(3)), arb(0))
        return tighter(grad[0], mv)


def _arb(v) -> arb:
    return v if isinstance(v, arb) else arb(v)


def pose_balls(box) -> tuple[arb, arb, arb]:
    """A Box, or ((lo, hi) x3), as three balls holding its exact bounds."""
    if isinstance(box, Box):
        return box.balls()
    return tuple(ball(lo, hi) for lo, hi in box)


# -- 1-D: the roots of g(P, .) for a box of poses -------------------------------------------

@dataclass(frozen=True)
class RootPiece:
    """A piece [lo, hi] of a curvature range over a box of poses P."""

    lo: float
    hi: float
    roots: int | None       # 0 or 1 proven for every pose of P; None: undecided
    slope: int = 0          # sign of dg/dk on the piece when proven (roots == 1 always has one)


def _piece(lb: LegBalls, P, centre, lo: float, hi: float) -> RootPiece | None:
    """What one interval says by itself, or None when it must be cut."""
    K = ball(lo, hi)
    grad = lb.gradient(*P, K)
    km = midpoint(lo, hi) if lo < hi else lo
    g_mid = lb.closure_over(P, arb(km), centre)
    g = tighter(grad[0], g_mid + grad[4] * (K - km))
    if sign(g):
        return RootPiece(lo, hi, 0, sign(grad[4]))
    slope = sign(grad[4])
    if not slope:
        return None
    a, b = sign(lb.closure_over(P, arb(lo), centre)), sign(lb.closure_over(P, arb(hi), centre))
    if a and b:
        return RootPiece(lo, hi, 1 if a != b else 0, slope)
    return None


def isolate_roots(lb: LegBalls, P, lo: float, hi: float, centre=None, min_width: float | None = None,
                  budget: int = 400) -> list[RootPiece]:
    """Cut [lo, hi] into pieces each proven to hold 0 or 1 root of g(p, .) for every pose p of P.

    A piece where g excludes 0 holds none; one where dg/dk has a proven
    sign holds at most one, and exactly one when g has proven opposite
    signs at its ends (the same proven sign: none).  Anything else is cut
    (a little off the middle, so that a root on a cut point moves off it),
    down to ``min_width``, below which it is returned undecided
    (``roots=None``): a double root, or a root within rounding of an end.
    After ``budget`` evaluations whatever is left is returned undecided.
    """
    P = tuple(P)
    min_width = min_width if min_width is not None else 1e-11 * max(1.0, hi - lo)
    out: list[RootPiece] = []
    stack = [(lo, hi)]
    while stack:
        a, b = stack.pop()
        budget -= 1
        if budget < 0:
            out.append(RootPiece(a, b, None))
            continue
        piece = _piece(lb, P, centre, a, b)
        if piece is None and b - a <= min_width:
            with precision(4 * ctx.prec):     # a root within rounding of an end: look closer once
                piece = _piece(lb, P, centre, a, b)
        if piece is not None:
            out.append(piece)
        elif b - a <= min_width:
            out.append(RootPiece(a, b, None))
        else:
            m = a + (b - a) * (127 / 256)
            if not a < m < b:
                out.append(RootPiece(a, b, None))
                continue
            stack.append((m, b))
            stack.append((a, m))
    out.sort(key=lambda r: r.lo)
    return _merge_free(out)


def _merge_free(pieces: list[RootPiece]) -> list[RootPiece]:
    merged: list[RootPiece] = []
    for p in pieces:
        if merged and p.roots == 0 and merged[-1].roots == 0:
            merged[-1] = RootPiece(merged[-1].lo, p.hi, 0)
        else:
            merged.append(p)
    return merged


def count_roots(pieces: list[RootPiece]) -> int | None:
    """The proven number of roots, or None when some piece is undecided."""
    if any(p.roots is None for p in pieces):
        return None
    return sum(p.roots for p in pieces)


def simple_root_interval(lb: LegBalls, P, k: float, k_range, centre=None) -> tuple[float, float, int] | None:
    """An interval [k - r, k + r] on which g(p, .) has exactly one root, simple, for each p of P.

    Proven by dg/dk of one sign over P x [k - r, k + r] and g of opposite
    proven signs at its ends; r shrinks from 1e-3 of the range.  None when
    no r works (k is not a simple root of every pose of P).
    """
    span = k_range[1] - k_range[0]
    r = 1e-3 * span
    while r > 1e-13 * max(span, abs(k)):
        lo, hi = k - r, k + r
        grad = lb.gradient(*P, ball(lo, hi))
        s = sign(grad[4])
        if s:
            a, b = sign(lb.closure_over(P, arb(lo), centre)), sign(lb.closure_over(P, arb(hi), centre))
            if a and b and a != b:
                return lo, hi, s
        r /= 8
    return None


# -- the Krawczyk operator in (x, y, phi) ---------------------------------------------------

def _residuals(legs: list[LegBalls], kappas, c) -> list[arb]:
    point = tuple(arb(v) for v in c)
    return [lb.gradient(*point, arb(k))[0] for lb, k in zip(legs, kappas)]


def _jacobian_over(legs: list[LegBalls], kappas, X) -> list[list[arb]]:
    rows = []
    for lb, k in zip(legs, kappas):
        g = lb.gradient(*X, arb(k))
        rows.append([g[1], g[2], g[3]])
    return rows


def _float_jacobian(legs, kappas, c) -> np.ndarray:
    return np.array([lb.float_gradient(*c, k)[1:4] for lb, k in zip(legs, kappas)], dtype=float)


def _float_residual(legs, kappas, c) -> np.ndarray:
    return np.array([lb.float_gradient(*c, k)[0] for lb, k in zip(legs, kappas)], dtype=float)


def krawczyk(legs: list[LegBalls], kappas, box: tuple[tuple[float, float], ...], centre=None):
    """The Krawczyk image of a box: (image balls, verdict) with verdict 'unique', 'none' or 'open'.

    'unique': the image lies in the box's interior, so the box holds exactly
    one solution; 'none': the image misses the box, so it holds none.
    """
    X = pose_balls(box)
    c = tuple(centre) if centre is not None else tuple(midpoint(lo, hi) if lo < hi else lo for lo, hi in box)
    try:
        Y = np.linalg.inv(_float_jacobian(legs, kappas, c))
    except np.linalg.LinAlgError:
        return None, "open"
    if not np.all(np.isfinite(Y)):
        return None, "open"
    Yb = [[arb(float(Y[i, j])) for j in range(3)] for i in range(3)]
    F = _residuals(legs, kappas, c)
    J = _jacobian_over(legs, kappas, X)
    d = [X[j] - c[j] for j in range(3)]
    image = []
    for i in range(3):
        yf = sum((Yb[i][j] * F[j] for j in range(3)), arb(0))
        total = arb(c[i]) - yf
        for m in range(3):
            # (I - Y J)_{im}
            e = (arb(1) if i == m else arb(0)) - sum((Yb[i][j] * J[j][m] for j in range(3)), arb(0))
            total = total + e * d[m]
        image.append(total)
    if any(not v.is_finite() for v in image):
        return image, "open"
    if all(image[j] > box[j][0] and image[j] < box[j][1] for j in range(3)):
        return image, "unique"
    if any(image[j] < box[j][0] or image[j] > box[j][1] for j in range(3)):
        return image, "none"
    return image, "open"


def _intersect(box, image) -> tuple[tuple[float, float], ...] | None:
    out = []
    for (lo, hi), v in zip(box, image):
        a, b = max(lo, lower(v)), min(hi, upper(v))
        if a > b:
            return None
        out.append((a, b))
    return tuple(out)


def _contract(legs, kappas, box, rounds: int = 60) -> tuple[tuple[float, float], ...]:
    """Shrink a uniqueness box about its solution by U <- K(U) ∩ U until it stops shrinking."""
    for _ in range(rounds):
        image, verdict = krawczyk(legs, kappas, box)
        if image is None:
            break
        smaller = _intersect(box, image)
        if smaller is None:           # cannot happen for a box holding a solution
            raise ArithmeticError("a uniqueness box lost its solution: rounding error in the proof")
        if all(b - a >= 0.9 * (hi - lo) for (a, b), (lo, hi) in zip(smaller, box)):
            box = smaller
            break
        box = smaller
    return box


# -- what a solution is --------------------------------------------------------------------

@dataclass
class LegPosture:
    """One leg at one certified solution."""

    kappa: float                            # the given curvature
    simple: bool                            # proven a simple root of g_i(s, .)
    index: int | None                       # 0-based among the leg's roots in its curvature range (None: unproven)
    roots: int | None                       # how many roots the leg has there (None: unproven)
    k_entry: tuple[float, float]            # k_i of K, enclosed
    stroke: tuple[float, float] | None      # prismatic stroke, enclosed
    within_limits: bool | None              # stroke inside its limits: proven True / False, None: undecided
    note: str = ""                          # why index or roots are unproven

    def as_json(self) -> dict:
        out = {"kappa": self.kappa, "simple_root": self.simple, "posture_index": self.index, "roots": self.roots,
               "k_entry": list(self.k_entry), "within_limits": self.within_limits}
        if self.note:
            out["note"] = self.note
        if self.stroke is not None:
            out["stroke"] = list(self.stroke)
        return out


@dataclass
class Solution:
    pose: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]   # tight enclosure
    unique_in: tuple[tuple[float, float], ...]     # the box where it is the only solution
    in_box: bool | None                            # in X0: proven True / False; None: on its boundary
    legs: list[LegPosture] = field(default_factory=list)
    det_J: tuple[float, float] = (0.0, 0.0)
    det_sign: int = 0                              # proven sign of det J there (0: unproven)
    aspect: dict | None = None                     # filled by the caller when a map is given

    @property
    def centre(self) -> tuple[float, float, float]:
        return tuple(0.5 * (lo + hi) for lo, hi in self.pose)

    @property
    def mode(self) -> tuple[int, int, int] | None:
        idx = tuple(p.index for p in self.legs)
        return idx if len(idx) == 3 and all(i is not None for i in idx) else None

    def as_json(self) -> dict:
        return {"pose": [list(p) for p in self.pose], "pose_mid": list(self.centre),
                "unique_in": [list(p) for p in self.unique_in], "in_box": self.in_box,
                "legs": [p.as_json() for p in self.legs], "det_J": list(self.det_J), "det_J_sign": self.det_sign,
                "mode": None if self.mode is None else list(self.mode), "aspect": self.aspect}


@dataclass
class FKResult:
    curvatures: tuple[float, float, float]
    box: tuple[tuple[float, float], ...]
    solutions: list[Solution]                   # in X0 or on its boundary (in_box True or None)
    undecided: list[tuple[tuple[float, float], ...]]   # boxes of X0 where nothing was proven
    boxes: int = 0
    precision: int = 53

    @property
    def complete(self) -> bool:
        """The count is proven: nothing undecided, no solution on the boundary of X0."""
        return not self.undecided and all(s.in_box is True for s in self.solutions)

    @property
    def count(self) -> int:
        return sum(1 for s in self.solutions if s.in_box is True)

    def as_json(self) -> dict:
        return {"curvatures": list(self.curvatures), "box": [list(b) for b in self.box],
                "count": self.count, "complete": self.complete,
                "on_boundary": sum(1 for s in self.solutions if s.in_box is None),
                "solutions": [s.as_json() for s in self.solutions],
                "undecided": [[list(b) for b in u] for u in self.undecided], "boxes": self.boxes,
                "precision": self.precision}


# -- the search ------------------------------------------------------------------------------

def _inside(inner, outer) -> bool:
    return all(o_lo <= i_lo and i_hi <= o_hi for (i_lo, i_hi), (o_lo, o_hi) in zip(inner, outer))


def _disjoint(a, b) -> bool:
    return any(a_hi < b_lo or b_hi < a_lo for (a_lo, a_hi), (b_lo, b_hi) in zip(a, b))


def _excluded(legs, kappas, box) -> bool:
    """Some closure is proven nonzero all over the box."""
    X = pose_balls(box)
    c = tuple(midpoint(lo, hi) if lo < hi else lo for lo, hi in box)
    return any(sign(lb.closure_over(X, arb(k), c)) for lb, k in zip(legs, kappas))


def _newton_centre(legs, kappas, box):
    """A few float Newton steps from the box centre; the result if it stays in the box (steering)."""
    c = np.array([0.5 * (lo + hi) for lo, hi in box])
    for _ in range(6):
        try:
            step = np.linalg.solve(_float_jacobian(legs, kappas, tuple(c)), _float_residual(legs, kappas, tuple(c)))
        except np.linalg.LinAlgError:
            return None
        c = c - step
        if not np.all(np.isfinite(c)):
            return None
    if all(lo <= v <= hi for v, (lo, hi) in zip(c, box)):
        return tuple(float(v) for v in c)
    return None


def _split(box, scale):
    """Cut the widest axis (relative to ``scale``) a little off the middle."""
    axis = max(range(3), key=lambda a: (box[a][1] - box[a][0]) / scale[a])
    lo, hi = box[axis]
    m = lo + (hi - lo) * (127 / 256)
    if not lo < m < hi:
        return None
    left, right = list(box), list(box)
    left[axis], right[axis] = (lo, m), (m, hi)
    return tuple(left), tuple(right)


def _inflated(box, root, fraction: float = 0.25):
    """The box grown by ``fraction`` of its width on each side (not clipped to X0: solutions near its faces)."""
    return tuple((lo - fraction * (hi - lo), hi + fraction * (hi - lo)) for lo, hi in box)


def forward_kinematics(robot: Robot, curvatures, box=None, *, bits: int = 53, min_width: float = 1e-7,
                       max_boxes: int = 200_000) -> FKResult:
    """Every pose of ``box`` (default: the robot's workspace) where the legs close at ``curvatures``.

    ``min_width`` is relative to the box's widths: boxes narrower on every
    axis are returned undecided (touching ones merged into their hull: about
    a singular solution they come in swarms).  Raises ValueError for a
    curvature outside its leg's limits or a box with lo > hi.
    """
    kappas = tuple(float(k) for k in curvatures)
    if len(kappas) != 3:
        raise ValueError(f"expected three curvatures, got {len(kappas)}")
    for i, (leg, k) in enumerate(zip(robot.legs, kappas)):
        lo, hi = leg.k_range
        if not (math.isfinite(k) and lo <= k <= hi):
            raise ValueError(f"curvature {i + 1}: expected a value in the leg's limits [{lo!r}, {hi!r}], got {k!r}")
    if isinstance(box, Box):
        root = tuple(zip(box.lo, box.hi))
    else:
        root = tuple(tuple(map(float, b)) for b in (box if box is not None else robot.workspace))
    if any(not lo <= hi for lo, hi in root):
        raise ValueError(f"expected a box with lo <= hi on each axis, got {root}")
    scale = tuple(max(hi - lo, 1e-300) for lo, hi in root)
    with precision(bits):
        legs = [LegBalls(leg) for leg in robot.legs]
        found: list[Solution] = []
        undecided = []
        stack = [root]
        boxes = 0
        while stack:
            X = stack.pop()
            boxes += 1
            if boxes > max_boxes:
                undecided.append(X)
                undecided.extend(stack)
                break
            if any(_inside(X, s.unique_in) for s in found):
                continue                   # any solution here is that one
            if _excluded(legs, kappas, X):
                continue
            image, verdict = krawczyk(legs, kappas, X, _newton_centre(legs, kappas, X))
            if verdict == "none":
                continue
            U = X if verdict == "unique" else None
            contracting = image is not None and all(2 * v.rad() < hi - lo for v, (lo, hi) in zip(image, X))
            if U is None and contracting:            # a solution near a face of X: try a box grown about it
                grown = _inflated(X, root)
                _, v2 = krawczyk(legs, kappas, grown, _newton_centre(legs, kappas, grown))
                if v2 == "unique":
                    U = grown
            if U is not None:
                # U holds X: any solution of X is U's one solution
                if _add_solution(legs, kappas, U, root, found) == "ambiguous":
                    undecided.append(X)
                continue
            if image is not None:
                shrunk = _intersect(X, image)
                if shrunk is None:
                    continue
                if all((b - a) <= 0.5 * (hi - lo) for (a, b), (lo, hi) in zip(shrunk, X)):
                    stack.append(shrunk)   # every solution of X is in K(X)
                    continue
            if all((hi - lo) <= min_width * s for (lo, hi), s in zip(X, scale)):
                undecided.append(X)
                continue
            halves = _split(X, scale)
            if halves is None:
                undecided.append(X)
            else:
                stack.extend(halves)
        solutions = [s for s in found if s.in_box is not False]
        for s in solutions:
            _describe(robot, legs, kappas, s)
    solutions.sort(key=lambda s: s.centre)
    return FKResult(kappas, root, solutions, _merged(undecided), boxes, bits)


def _merged(boxes):
    """Touching boxes (closed boxes that meet) replaced by the hull of each cluster."""
    boxes = list(boxes)
    merged = True
    while merged:
        merged = False
        out = []
        for b in boxes:
            for n, c in enumerate(out):
                if not _disjoint(b, c):
                    out[n] = tuple((min(x[0], y[0]), max(x[1], y[1])) for x, y in zip(b, c))
                    merged = True
                    break
            else:
                out.append(b)
        boxes = out
    return boxes


def _add_solution(legs, kappas, U, root, found: list[Solution]) -> str:
    """Record the solution of the uniqueness box U unless it is one already listed."""
    tight = _contract(legs, kappas, U)
    for s in found:
        if _inside(tight, s.unique_in) or _inside(s.pose, U):
            return "known"
    if not all(_disjoint(tight, s.pose) for s in found):
        return "ambiguous"
    if _inside(tight, root):
        in_box = True
    elif _disjoint(tight, root):
        in_box = False
    else:
        in_box = None
    found.append(Solution(tight, U, in_box))
    return "new"


def _describe(robot, legs, kappas, s: Solution) -> None:
    """Postures, k_i, det J at a solution, proven at its tight enclosure."""
    T = pose_balls(s.pose)
    rows = []
    for leg, lb, k in zip(robot.legs, legs, kappas):
        j1, j2, j3, entry = lb.row_entry(*T, arb(k))
        rows += [j1, j2, j3]
        k_range = leg.k_range
        simple = simple_root_interval(lb, T, k, k_range)
        index = total = None
        note = "" if simple is not None else "the curvature is not proven a simple root (a fold, k_i = 0, may be here)"
        if simple is not None:
            lo, hi, _ = simple
            below = isolate_roots(lb, T, k_range[0], lo) if lo > k_range[0] else []
            above = isolate_roots(lb, T, hi, k_range[1]) if hi < k_range[1] else []
            index, n_above = count_roots(below), count_roots(above)
            if index is not None and n_above is not None:
                total = index + 1 + n_above
            else:
                note = _undecided_note(below + above, k_range)
        st = lb.stroke(*T, arb(k))
        within = True
        if st is not None and leg.stroke_limits is not None:
            smin, smax = leg.stroke_limits
            within = True if (st >= smin and st <= smax) else False if (st < smin or st > smax) else None
        s.legs.append(LegPosture(k, simple is not None, index, total, (lower(entry), upper(entry)),
                                 None if st is None else (lower(st), upper(st)), within, note))
    det = _generated.det3(ARB, *rows)
    s.det_J = (lower(det), upper(det))
    s.det_sign = sign(det)


def _undecided_note(pieces: list[RootPiece], k_range) -> str:
    open_ = [p for p in pieces if p.roots is None]
    if open_ and all(p.lo == k_range[0] or p.hi == k_range[1] for p in open_):
        return "a root lies within rounding of the curvature limit: whether it counts is not decided"
    return "some roots of the leg are not isolated (a double root, a type I singularity, may be there)"
