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

from flint import arb

from symbolic import _generated
from symbolic.robot import Leg

from .interval import ARB, ball, sign

__all__ = ["LegEnclosures", "centred", "Branch", "det_range"]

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
        p, q = getattr(_generated, f"{leg.word}_FACTOR")
        self.factor = arb(p) / q
        self.params = tuple(ball(*p) if isinstance(p, tuple) else ball(p) for p in leg.parameters())
        self._g = getattr(_generated, f"{leg.word}_closure")
        self._grad = getattr(_generated, f"{leg.word}_closure_gradient")
        self._hess = getattr(_generated, f"{leg.word}_closure_hessian")
        stroke = getattr(_generated, f"{leg.word}_stroke_gradient", None)
        self._stroke = stroke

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
    drows: tuple[tuple[arb, arb, arb], ...]    # d row / d(x, y, phi), total (through k(p))
    dk: tuple[arb, arb, arb]                   # dk/d(x, y, phi) over the box
    rows_centre: tuple[arb, arb, arb]          # J row at the centre, on its root


def branch(enc: LegEnclosures, X, centre, deltas, T: tuple[float, float], k_centre: arb) -> Branch:
    """Rows of J along a proven posture: over the box X x T, and at the box centre."""
    c = enc.factor
    e = enc.over(X, centre, deltas, ball(*T), 0.5 * (T[0] + T[1]))
    g = (None, *(e.partial(z) for z in range(4)))
    h = e.hessian
    gk = g[4]
    dk = tuple(-g[1 + j] / gk for j in range(3))
    rows = tuple(c * g[1 + j] for j in range(3))
    # d(row_j)/dz along the branch = c (g_jz + g_jk dk/dz)
    drows = tuple(tuple(c * (hess(h, j, z) + hess(h, j, 3) * dk[z]) for j in range(3)) for z in range(3))
    gc = enc.gradient(*(arb(v) for v in centre), k_centre)
    rows_centre = tuple(c * gc[1 + j] for j in range(3))
    return Branch(rows, drows, dk, rows_centre)


def det_range(branches: tuple[Branch, Branch, Branch], deltas) -> tuple[arb, tuple[arb, arb, arb]]:
    """det J over the box along three branches: centred form with the total gradient, and natural."""
    flat = [v for b in branches for v in b.rows]
    natural = _generated.det3(ARB, *flat)
    cof = _generated.cofactors3(ARB, *flat)
    at_c = _generated.det3(ARB, *(v for b in branches for v in b.rows_centre))
    grad = []
    for z in range(3):
        total = arb(0)
        for i, b in enumerate(branches):
            for j in range(3):
                total = total + b.drows[z][j] * cof[3 * i + j]
        grad.append(total)
    return tighter(natural, centred(at_c, grad, deltas)), tuple(grad)


def det_at_point(rows_at_point) -> arb:
    return _generated.det3(ARB, *rows_at_point)


def monotone_signs(gradient) -> tuple[int, ...] | None:
    """Signs of all partials when each is proven nonzero, else None."""
    s = tuple(sign(g) for g in gradient)
    return s if all(s) else None
