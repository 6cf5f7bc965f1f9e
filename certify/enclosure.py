"""Enclosures of a leg's closure and of det J over boxes, as tight as cheaply possible.

Plain interval extension over-estimates badly on wide boxes, so every
enclosure here is the intersection of

* the natural extension (the generated code run on balls), and
* the centred (mean-value) form ``f(c) + sum_j f_j(X) (X_j - c_j)`` with the
  gradient ``f_j`` from the symbolic model enclosed over the box,

and, when every partial derivative keeps its sign over the box, the exact
range of a monotone function: the values at the two extreme corners.

``det J`` is taken along the proven posture branches ``k_i(p)`` of one
working mode: ``D(p) = det J(p, k_1(p), k_2(p), k_3(p))``, whose gradient is
the total derivative ``dD/dp_j = dD/dp_j + sum_i dD/dk_i dk_i/dp_j`` with
``dk_i/dp_j = -g_i,j / g_i,k`` (implicit function theorem, valid because the
branch's proof shows ``g_i,k != 0`` on it).  Rows and their derivatives
come from the generated closure gradient and Hessian; ``det`` and its
cofactors from the generated ``det3``/``cofactors3``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from flint import arb
from pcr_certify.symbolic import _generated
from pcr_certify.symbolic._generated import LEGS
from pcr_certify.symbolic.numeric import NUMPY
from pcr_certify.symbolic.robot import Leg, Robot

from .box import Box
from .interval import ARB, ball, midpoint, sign

__all__ = ["LegEnclosures", "centred", "Branch", "branch", "pose_branch", "det_range", "PoseDetJ", "pose_only"]

# Hessian entries in the generated order: xx xy xphi xk yy yphi yk phiphi phik kk
_H = {(0, 0): 0, (0, 1): 1, (0, 2): 2, (0, 3): 3, (1, 1): 4, (1, 2): 5, (1, 3): 6, (2, 2): 7, (2, 3): 8, (3, 3): 9}


def hess(h, i, j):
    return h[_H[(i, j) if i <= j else (j, i)]]


def _balls(values):
    return tuple(v if isinstance(v, arb) else arb(v) for v in values)


def centred(at_centre: arb, gradient, deltas) -> arb:
    """f(c) + sum_j gradient_j * (X_j - c_j)."""
    total = at_centre
    for g, d in zip(gradient, deltas):
        total = total + g * d
    return total


def tighter(a: arb, b: arb) -> arb:
    """Both are enclosures of the same set: keep their intersection."""
    return a.intersection(b) if a.overlaps(b) else a  # disjoint can only mean a bug upstream


class LegEnclosures:
    """Arb evaluations of one leg's generated functions (the leg's parameters as balls)."""

    def __init__(self, leg: Leg):
        self.leg = leg
        self.word = leg.word
        fns = LEGS[leg.word]
        p, q = fns.factor
        self.factor = arb(p) / q
        self.params = tuple(ball(lo, hi) for lo, hi in leg.parameter_ranges())   # tolerances included
        self._g = fns.closure
        self._grad = fns.closure_gradient
        self._hess = fns.closure_hessian
        self._stroke = fns.stroke_gradient

    # raw evaluations on balls -------------------------------------------------
    def g(self, x, y, phi, k) -> arb:
        return _balls((self._g(ARB, x, y, phi, k, *self.params),))[0]

    def gradient(self, x, y, phi, k):
        """(g, g_x, g_y, g_phi, g_k) on balls."""
        return _balls(self._grad(ARB, x, y, phi, k, *self.params))

    def hessian(self, x, y, phi, k):
        return _balls(self._hess(ARB, x, y, phi, k, *self.params))

    def stroke_gradient(self, x, y, phi, k):
        return _balls(self._stroke(ARB, x, y, phi, k, *self.params))

    # enclosures over a box ----------------------------------------------------
    def over(self, X, centre, deltas, K: arb, k_centre: float) -> "Enclosure":
        """Everything about g over X x K, computed lazily and once."""
        return Enclosure(self, X, centre, deltas, K, k_centre)

    def closure_at_k(self, X, centre, deltas, k: float) -> arb:
        """g over X at one exact curvature (natural and centred)."""
        kb = arb(k)
        grad = self.gradient(*X, kb)
        at_c = self.g(*(arb(c) for c in centre), kb)
        return tighter(grad[0], centred(at_c, grad[1:4], deltas))


class Enclosure:
    """g, its gradient and dg/dk over one box X x K: natural extensions tightened by centred forms."""

    def __init__(self, enc: LegEnclosures, X, centre, deltas, K: arb, k_centre: float):
        self.enc, self.X, self.K = enc, X, K
        self.deltas = (*deltas, K - k_centre)
        self.natural = enc.gradient(*X, K)                       # g, g_x, g_y, g_phi, g_k
        self.at_centre = enc.gradient(*(arb(c) for c in centre), arb(k_centre))
        self._hessian = None

    @property
    def g(self) -> arb:
        return tighter(self.natural[0], centred(self.at_centre[0], self.natural[1:], self.deltas))

    @property
    def hessian(self):
        if self._hessian is None:
            self._hessian = self.enc.hessian(*self.X, self.K)
        return self._hessian

    def partial(self, z: int) -> arb:
        """dg/dz over the box (z = 0..3 for x, y, phi, k), centred with the Hessian."""
        h = self.hessian
        row = tuple(hess(h, z, j) for j in range(4))
        return tighter(self.natural[1 + z], centred(self.at_centre[1 + z], row, self.deltas))

    def k_row(self):
        """d(dg/dk)/d(x, y, phi, k) over the box."""
        h = self.hessian
        return tuple(hess(h, j, 3) for j in range(4))


@dataclass
class Branch:
    """One proven posture over a box, ready for det J: rows and their derivatives."""

    rows: tuple[arb, arb, arb]                 # J row over X x T
    drows: tuple[tuple[arb, arb, arb], ...]    # d row / d(x, y, phi) along the branch (through k(p))
    drows_fixed_k: tuple[tuple[arb, arb, arb], ...]  # d row / d(x, y, phi) at fixed k
    drows_dk: tuple[arb, arb, arb]             # d row / dk
    k_offset: arb                              # T - k(centre): the root's range about its centre value
    rows_centre: tuple[arb, arb, arb]          # J row at the centre, on its root


def branch(enc: LegEnclosures, X, centre, deltas, T: tuple[float, float], k_centre: arb) -> Branch:
    """Rows of J along a proven posture: over the box X x T, and at the box centre."""
    c = enc.factor
    e = enc.over(X, centre, deltas, ball(*T), 0.5 * (T[0] + T[1]))
    g = (None, *(e.partial(z) for z in range(4)))
    h = e.hessian
    dk = tuple(-g[1 + z] / g[4] for z in range(3))
    rows = tuple(c * g[1 + j] for j in range(3))
    fixed = tuple(tuple(c * hess(h, j, z) for j in range(3)) for z in range(3))
    along_k = tuple(c * hess(h, j, 3) for j in range(3))
    # d(row_j)/dz along the branch = c (g_jz + g_jk dk/dz)
    drows = tuple(tuple(fixed[z][j] + along_k[j] * dk[z] for j in range(3)) for z in range(3))
    gc = enc.gradient(*(arb(v) for v in centre), k_centre)
    rows_centre = tuple(c * gc[1 + j] for j in range(3))
    return Branch(rows, drows, fixed, along_k, ball(*T) - k_centre, rows_centre)


def pose_branch(enc: LegEnclosures, X, centre, deltas) -> Branch:
    """The rows of J of a design whose rows do not depend on k (det J is then a pose function)."""
    c = enc.factor
    k0 = arb(0)   # any curvature: the rows do not see it
    natural = enc.gradient(*X, k0)
    h = enc.hessian(*X, k0)
    at_c = enc.gradient(*(arb(v) for v in centre), k0)
    fixed = tuple(tuple(c * hess(h, j, z) for j in range(3)) for z in range(3))
    rows = tuple(tighter(c * natural[1 + j], c * centred(at_c[1 + j], [hess(h, j, z) for z in range(3)], deltas))
                 for j in range(3))
    zero = (arb(0), arb(0), arb(0))
    return Branch(rows, fixed, fixed, zero, arb(0), tuple(c * at_c[1 + j] for j in range(3)))


def det_range(branches: tuple[Branch, Branch, Branch], deltas) -> tuple[arb, tuple[arb, arb, arb]]:
    """det J over the box along three posture branches; also its total gradient (for splitting).

    det J is multilinear in its rows, so with r_i the rows at the box centre
    (on the centre's roots, tight balls) and d_i(p) = row_i(p) - r_i the
    rows' variation over the box, exactly

        D = D(r) + sum_i cof(r)_i . d_i + sum_{i<j} det(.., d_i, .., d_j, ..) + det(d_1, d_2, d_3).

    The first-order terms are scalar functions of the pose whose weights
    cof(r)_i are tight, so each is enclosed by its own centred form (through
    k_i(p) by the implicit function theorem, and in (pose, k_i) with the
    root's range T_i - k_i(c), whichever is tighter); the remaining terms are
    second and third order in the box size.  The natural extension over
    X x T is intersected in as well.
    """
    r = [b.rows_centre for b in branches]
    flat_c = [v for row in r for v in row]
    cof = _generated.cofactors3(ARB, *flat_c)
    natural = _generated.det3(ARB, *(v for b in branches for v in b.rows))
    zero = arb(0)
    variations, first, grad = [], zero, [zero, zero, zero]
    for i, b in enumerate(branches):
        w = cof[3 * i: 3 * i + 3]
        split_deltas = (*deltas, b.k_offset)
        d = []
        for j in range(3):
            along = centred(zero, [b.drows[z][j] for z in range(3)], deltas)
            split = centred(zero, [b.drows_fixed_k[z][j] for z in range(3)] + [b.drows_dk[j]], split_deltas)
            d.append(tighter(tighter(b.rows[j] - r[i][j], along), split))
        variations.append(d)
        total_i = [sum((w[j] * b.drows[z][j] for j in range(3)), zero) for z in range(3)]
        split_i = [sum((w[j] * b.drows_fixed_k[z][j] for j in range(3)), zero) for z in range(3)]
        split_i.append(sum((w[j] * b.drows_dk[j] for j in range(3)), zero))
        lin = tighter(tighter(centred(zero, total_i, deltas), centred(zero, split_i, split_deltas)),
                      sum((w[j] * d[j] for j in range(3)), zero))
        first = first + lin
        grad = [g + t for g, t in zip(grad, total_i)]
    at_centre = _generated.det3(ARB, *flat_c)
    cubic = _generated.det3(ARB, *(v for d in variations for v in d))
    estimate = tighter(natural, at_centre + first + _second_order_naive(r, variations) + cubic)
    if sign(estimate):
        return estimate, tuple(grad)
    # the mean value form with the total gradient, cofactors over the whole box
    estimate = tighter(estimate, centred(at_centre, gradient_over(branches), deltas))
    if not sign(estimate):
        estimate = tighter(estimate, at_centre + first + _second_order(branches, r, deltas) + cubic)
    return estimate, tuple(grad)


def _with_rows(r, replaced: dict):
    rows = [replaced.get(i, r[i]) for i in range(3)]
    return _generated.det3(ARB, *rows[0], *rows[1], *rows[2])


_PAIRS = ((0, 1), (0, 2), (1, 2))


def _second_order_naive(r, variations) -> arb:
    """sum over pairs i < j of det with rows i, j replaced by their variations (as plain balls)."""
    return sum((_with_rows(r, {i: variations[i], j: variations[j]}) for i, j in _PAIRS), arb(0))


def _second_order(branches, r, deltas) -> arb:
    """The same second-order terms, as a quadratic form in the box offsets.

    Each row's variation is d_i = sum_z A_iz dz + b_i dk_i (mean value form in
    (pose, k_i)), so det(.., d_i, .., d_j, ..) is a sum of products of two
    offsets with coefficients det(.., U, .., V, ..); collecting equal
    products before enclosing them (and squares as squares) keeps the
    correlations that plain ball products lose.
    """
    coeff: dict = {}
    for i, j in _PAIRS:
        dirs_i = [(b, z) for z, b in enumerate(branches[i].drows_fixed_k)] + [(branches[i].drows_dk, 3 + i)]
        dirs_j = [(b, z) for z, b in enumerate(branches[j].drows_fixed_k)] + [(branches[j].drows_dk, 3 + j)]
        for U, a in dirs_i:
            for V, b in dirs_j:
                key = (a, b) if a <= b else (b, a)
                coeff[key] = coeff.get(key, arb(0)) + _with_rows(r, {i: U, j: V})
    offsets = (*deltas, *(b.k_offset for b in branches))
    total = arb(0)
    for (a, b), c in coeff.items():
        total = total + c * (ARB.sqr(offsets[a]) if a == b else offsets[a] * offsets[b])
    return total


def row_variations(branches, deltas) -> list[list[arb]]:
    """row_i(p) - row_i(centre) over the box: natural, and centred along the branch."""
    out = []
    for b in branches:
        d = []
        for j in range(3):
            along = centred(arb(0), [b.drows[z][j] for z in range(3)], deltas)
            split = centred(arb(0), [b.drows_fixed_k[z][j] for z in range(3)] + [b.drows_dk[j]],
                            (*deltas, b.k_offset))
            d.append(tighter(tighter(b.rows[j] - b.rows_centre[j], along), split))
        out.append(d)
    return out


def gradient_over(branches, deltas=None) -> tuple[arb, arb, arb]:
    """d(det J)/d(x, y, phi) over the whole box, along the branches.

    By Jacobi's formula dD/dz = sum_i det(rows with row i replaced by
    d row_i / dz).  With cofactors over the box that is loose; expanding each
    determinant's other two rows about the centre (r_j + d_j, multilinearity)
    keeps most of the cancellation, and both are intersected.
    """
    cof = _generated.cofactors3(ARB, *(v for b in branches for v in b.rows))
    plain = [sum((b.drows[z][j] * cof[3 * i + j] for i, b in enumerate(branches) for j in range(3)), arb(0))
             for z in range(3)]
    if deltas is None:
        return tuple(plain)
    r = [b.rows_centre for b in branches]
    d = row_variations(branches, deltas)

    def det_rows(rows):
        return _generated.det3(ARB, *rows[0], *rows[1], *rows[2])

    out = []
    for z in range(3):
        total = arb(0)
        for i, b in enumerate(branches):
            j, k = [m for m in range(3) if m != i]
            for pick_j, pick_k in ((r[j], r[k]), (d[j], r[k]), (r[j], d[k]), (d[j], d[k])):
                rows = [None, None, None]
                rows[i], rows[j], rows[k] = b.drows[z], pick_j, pick_k
                total = total + det_rows(rows)
        out.append(tighter(plain[z], total))
    return tuple(out)


def det_at_point(rows_at_point) -> arb:
    return _generated.det3(ARB, *rows_at_point)


def pose_only(robot: Robot) -> bool:
    """det J ignores the postures (3-RFR, 3-RFP, 3-PFR): the rows of J do not depend on k."""
    return not LEGS[robot.design].row_uses_k


def _ball(v):
    return v if isinstance(v, arb) else arb(v)


class PoseDetJ:
    """det J of a pose-only design: floats on arrays, Arb balls over boxes and at points."""

    def __init__(self, robot: Robot):
        if not pose_only(robot):
            raise ValueError(f"{robot.design_name}: det J depends on the curvatures")
        self.robot = robot
        fns = LEGS[robot.design]
        self.jacobian = fns.row_jacobian
        self.row = fns.row
        self.mean_value = fns.det_mean_value
        self.params = [leg.parameters() for leg in robot.legs]
        self.balls = [tuple(ball(lo, hi) for lo, hi in leg.parameter_ranges()) for leg in robot.legs]
        self.flat_balls = tuple(b for ps in self.balls for b in ps)

    def floats(self, x, y, phi) -> np.ndarray:
        """Vectorised det J (float; steering only)."""
        rows = []
        for ps in self.params:
            r = self.jacobian(NUMPY, x, y, phi, 0.0, *ps)
            rows += [np.broadcast_to(np.asarray(v, dtype=float), np.shape(x)) for v in r[:3]]
        return _generated.det3(NUMPY, *rows)

    def at(self, pose) -> arb:
        """det J at one exact pose."""
        P = tuple(arb(v) for v in pose)
        k0 = arb(0)
        rows = [_ball(v) for ps in self.balls for v in self.row(ARB, *P, k0, *ps)]
        return _generated.det3(ARB, *rows)

    def over(self, box: Box, finest: bool = False) -> arb:
        """A ball holding det J over the whole box.

        The mean value form D(c) + sum_z D_z(X) (X_z - c_z), D_z by Jacobi's
        formula over the box, met with the natural extension; where D is
        proven monotone along some coordinates its extremes lie on two
        opposite faces (or edges, corners), and those are enclosed instead.
        """
        D, grad = self._mean_value(box.lo, box.hi)
        if sign(D):
            return D
        signs = [sign(g) for g in grad]
        if not any(signs) and finest:   # Jacobi's formula expanded about the centre is tighter
            signs = [sign(g) for g in self._expanded_gradient(box)]
        if not any(signs):
            return D
        low = (tuple(box.hi[a] if signs[a] < 0 else box.lo[a] for a in range(3)),
               tuple(box.lo[a] if signs[a] > 0 else box.hi[a] for a in range(3)))
        high = (tuple(box.hi[a] if signs[a] > 0 else box.lo[a] for a in range(3)),
                tuple(box.lo[a] if signs[a] < 0 else box.hi[a] for a in range(3)))
        return self._mean_value(*low)[0].union(self._mean_value(*high)[0])

    def _mean_value(self, lo, hi):
        X = tuple(ball(a, b) for a, b in zip(lo, hi))
        c = tuple(midpoint(a, b) if b > a else a for a, b in zip(lo, hi))
        natural, mv, *grad = self.mean_value(ARB, *X, *(arb(v) for v in c), *(x - v for x, v in zip(X, c)),
                                              *self.flat_balls)
        return tighter(_ball(natural), _ball(mv)), [_ball(g) for g in grad]

    def _expanded_gradient(self, box: Box):
        X = box.balls()
        c = box.centre
        deltas = tuple(x - ci for x, ci in zip(X, c))
        P = tuple(arb(v) for v in c)
        branches = []
        for ps in self.balls:
            jac = [_ball(v) for v in self.jacobian(ARB, *X, arb(0), *ps)]
            rc = tuple(_ball(v) for v in self.row(ARB, *P, arb(0), *ps))
            fixed = tuple(tuple(jac[3 + 3 * z + j] for j in range(3)) for z in range(3))
            zero = (arb(0), arb(0), arb(0))
            branches.append(Branch(tuple(jac[:3]), fixed, fixed, zero, arb(0), rc))
        return gradient_over(branches, deltas)
