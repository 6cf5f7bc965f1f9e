"""The proof kernel: every claim a map makes is decided here, by the engine and again by the checker.

Each function takes a claim and its certificate (boxes, leg boxes, curvature
cells, hulls, root intervals, cover pieces, witness poses: all read, none
searched for) and says, with Arb's outward-rounded ball arithmetic at the
current precision, whether it holds.  The engine (``certify.engine``) only
searches: floats steer it to certificates worth trying, and it writes a claim
only when this kernel proves it; the checker (``regions.verify``) runs the
same kernel on what the file says.  Given the same certificate and
precision the kernel gives the same answer, so an honest map always passes
its checker; a claim whose certificate is altered, or a leaf that claims
what its certificate does not prove, fails.  (Arb's enclosures are not
monotone in the precision: the same image was seen to move by 1e-9 of its
width between 53 and 85 bits, so re-proving at another precision could
reject a true claim; the checker re-proves at the precision recorded.)

Enclosures are as tight as cheaply possible: the natural extension (the
generated code on balls) met with centred (mean value) forms whose
gradients come from the symbolic model, and for det J along the postures'
roots ``D(p) = det J(p, k_1(p), k_2(p), k_3(p))`` its multilinear expansion
about the box centre, each first-order term centred through ``k_i(p)`` by
the implicit function theorem (``dk_i/dp = -g_i,p / g_i,k``, valid because
the posture's proof shows ``g_i,k != 0``) and through a Taylor model of the
root, ``k_i(p) - k_i(c)`` in ``a . (p - c) + rest`` (``root_model``).

Nothing here searches, imports the engine, or knows about files.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import reduce

import numpy as np
from flint import arb, ctx
from pcr_certify.symbolic import _generated, frames
from pcr_certify.symbolic._generated import LEGS
from pcr_certify.symbolic.numeric import SCALAR
from pcr_certify.symbolic.robot import Leg, Robot

from .box import Box, box_from_path
from .data import CellKind, SignProof
from .interval import ARB, ball, lower, meet, midpoint, precision, sign, tighter, upper
from .interval import double_above as _up
from .interval import double_below as _down

__all__ = ["Kernel", "LegEnclosures", "PoseDetJ", "pose_only", "box_balls", "tighter", "det_range", "branch",
           "root_model", "tile_root", "meets_disc", "exact_size", "zone_box", "one_coordinate_zone", "inside_leg_box"]

# det J along the postures encloses each leg's closure gradient and Hessian over the pose box times the root's
# hull T by parts of T (``LegEnclosures.jet_over_k_parts``).  Their natural extensions over T in one piece were, on
# the boxes whose det J enclosure was not signed (whole maps at eps 1/8, medians), 7.6 times their range sampled
# at 27 poses x 5 curvatures in g_k and 6.6-10 times in the Hessian's phi-phi, phi-k and k-k entries on 3-RRF
# (6.9 and 2.5-11 times on 3-FRR); over 4 parts, 3.0 and 2.7-5.1 times (2.7 and 1.7-4.7), and the radii of the
# det J enclosures of 3-RRF's boxes 3.0 times |det J| at the centre against 5.8.  Whole maps at eps 1/16, 1
# worker, side by side: 3-RRF 147.7 s and 7.27 % of X0 undecided (mode-averaged) against 161.1 s and 12.51 %,
# 3-FRR 79.3 s and 3.98 % against 85.1 s and 5.07 %, 3-PRF 31.1 s and 2.46 % against 33.5 s and 2.71 %; 3-FRP's
# map the same, 3-RPF's and 3-FPR's volumes the same.  Two parts gave less, eight cost more; cutting phi in two
# as well: 3-FRR's map at eps 1/8 20 % slower for 0.1 points less undecided.  The natural extension over T in
# one piece is still what the first test uses (the rows' det3, signed for most boxes of 3-FPR and 3-PRF), so a
# box signed by it costs no more.
K_PARTS = 4

# Hessian entries in the generated order: xx xy xphi xk yy yphi yk phiphi phik kk
_H = {(0, 0): 0, (0, 1): 1, (0, 2): 2, (0, 3): 3, (1, 1): 4, (1, 2): 5, (1, 3): 6, (2, 2): 7, (2, 3): 8, (3, 3): 9}


def hess(h, i, j):
    return h[_H[(i, j) if i <= j else (j, i)]]


def tri(n: int, i: int, j: int) -> int:
    """Index of entry (i, j) of a symmetric n x n matrix stored as its upper triangle row by row."""
    if i > j:
        i, j = j, i
    return i * n - i * (i - 1) // 2 + (j - i)


def box_balls(lo, hi):
    """(balls, centre, offsets) of a box given by its corners."""
    X = tuple(ball(a, b) for a, b in zip(lo, hi))
    c = tuple(midpoint(a, b) if b > a else a for a, b in zip(lo, hi))
    return X, c, tuple(x - ci for x, ci in zip(X, c))


def _balls(values) -> tuple[arb, ...]:
    """The generated code's output (a value or a tuple) as a tuple of balls; its constants (0, 1) made balls.
    Most outputs are balls already, and are returned as they are (a fifth of the cost of converting each:
    half a million calls in the Codac box's full job)."""
    if type(values) is not tuple:
        return (values if type(values) is arb else arb(values),)
    for v in values:
        if type(v) is not arb:
            return tuple(v if type(v) is arb else arb(v) for v in values)
    return values


_K_BALLS: dict = {}


def k_ball(k_lo: float, k_hi: float) -> arb:
    """``ball(k_lo, k_hi)``, remembered per precision: a curvature range comes back for many leg boxes (the
    cells' cuts), and each sign over it asks for it up to three times."""
    key = (k_lo, k_hi, ctx.prec)
    got = _K_BALLS.get(key)
    if got is None:
        if len(_K_BALLS) > 200_000:
            _K_BALLS.clear()
        got = _K_BALLS[key] = ball(k_lo, k_hi)
    return got


def _centre_inside(W, centre) -> bool:
    """The mean value form's centre lies in the balls W.  Callers pass the doubles nearest the balls' midpoints:
    exact at 53 bits or fewer (a midpoint of 53 bits is a double), not always above, where a ball may be
    narrower than a double's spacing (then the form is not used)."""
    return ctx.prec <= 53 or all(w.lower() <= v <= w.upper() for w, v in zip(W, centre))


def centred(at_centre: arb, gradient, deltas) -> arb:
    """f(c) + sum_j gradient_j * (X_j - c_j)."""
    total = at_centre
    for g, d in zip(gradient, deltas):
        total = total + g * d
    return total


class LegEnclosures:
    """Arb evaluations of one leg's generated functions (the leg's parameters as balls, tolerances included).

    ``pose_frame``: the leg's coordinates are the pose itself (``symbolic.frames``): its leg boxes are
    pose boxes, and what is proven over one holds for the poses in it."""

    def __init__(self, leg: Leg, pose_frame: bool = False):
        self.leg = leg
        self.word = leg.word
        self.pose_frame = pose_frame
        fns = self.f = frames.pose_frame(LEGS[leg.word]) if pose_frame else LEGS[leg.word]
        self.dim = fns.leg_dim
        p, q = fns.factor
        self.factor = arb(p) / q
        self.params = tuple(ball(lo, hi) for lo, hi in leg.parameter_ranges())
        self.k_range = leg.k_range
        self._g = fns.closure
        self._grad = fns.closure_gradient
        self._hess = fns.closure_hessian
        self._jet = fns.closure_jet
        self._stroke = fns.stroke_gradient
        # g at one curvature over a leg box, and a pose's image: a posture's hull is proposed (by the engine's
        # search) and then proven (by this kernel), which evaluates the same ends over the same image twice.
        # Keyed by the image's identity (the kernel's images are memoised objects), checked with ``is``.
        self._at_k: dict = {}
        self._signs: dict = {}
        self._images_at: dict = {}
        # the natural extensions over W x [k_lo, k_hi]: a cell's verdict asks for g, then dg/dk, then the
        # k row of the Hessian over the same balls; each is evaluated once (same identity check)
        self._natural: dict = {}

    # the pose's image in the leg's own coordinates ----------------------------
    def image(self, lo, hi) -> tuple[arb, ...]:
        """An enclosure of w over a pose box: natural extension met with the mean value form and the
        second-order Taylor form."""
        X, c, d = box_balls(lo, hi)
        if self.pose_frame:
            return X
        jac = _balls(self.f.leg_coordinates_jacobian(ARB, *X, *self.params))
        at_c = self.image_at(c)
        out = []
        for i in range(self.dim):
            grads = jac[self.dim + 3 * i: self.dim + 3 * i + 3]
            out.append(meet(jac[i], at_c[i] + sum((g * dz for g, dz in zip(grads, d)), arb(0))))
        # and the second-order Taylor form: w(c) + grad w(c) . d + d^T H(X) d / 2 (Lagrange's remainder, H over
        # the box).  The mean value form's gradient over the box loses what phi's range turns; this keeps the
        # first order exact: on the Codac box's full job at side/64, 5,919 leaves against 6,412 and 3,579
        # refinements of a leg against 4,935, less undecided (1.194 % of the box against 1.224 %)
        H = _balls(self.f.leg_coordinates_hessian(ARB, *X, *self.params))
        jc = _balls(self.f.leg_coordinates_jacobian(ARB, *(arb(v) for v in c), *self.params))
        half_sq = [ARB.sqr(dz) / 2 for dz in d]
        for i in range(self.dim):
            q = at_c[i] + sum((g * dz for g, dz in zip(jc[self.dim + 3 * i: self.dim + 3 * i + 3], d)), arb(0))
            xx, xy, xphi, yy, yphi, phiphi = H[6 * i: 6 * i + 6]
            q = (q + xx * half_sq[0] + yy * half_sq[1] + phiphi * half_sq[2]
                 + xy * d[0] * d[1] + xphi * d[0] * d[2] + yphi * d[1] * d[2])
            out[i] = meet(out[i], q)
        return tuple(out)

    def image_at(self, pose) -> tuple[arb, ...]:
        """w at one exact pose (remembered per pose and precision: the same tuple for every caller)."""
        key = (*map(float, pose), ctx.prec)
        got = self._images_at.get(key)
        if got is None:
            if len(self._images_at) > 50_000:
                self._images_at.clear()
            w = self.f.leg_coordinates(ARB, *(arb(v) for v in pose), *self.params)
            got = self._images_at[key] = _balls(w)
        return got

    def disc_image(self, centre, s: float) -> tuple[arb, ...]:
        """An enclosure of w over the disc of radius s about the centre in (x, y), at the centre's phi.

        Taylor's formula with the Lagrange remainder about the centre c, d = p - c in the disc:
        w(p) = w(c) + grad w(c) . d + d^T H d / 2, H at a point of the disc, so over the disc's bounding
        square.  |grad . d| <= |grad| r and d^T H d lies between lambda_min r^2 and lambda_max r^2
        (Gershgorin over H's balls), r = |d| in [0, s]; the worst r is taken in closed form.  Exact for
        w affine in (x, y) (a prismatic leg's stroke axis) and for |B - a|^2 (3-RFR).
        """
        x0, y0, phi0 = (arb(v) for v in centre)
        S = arb(s)
        square = (x0 + arb(0, s), y0 + arb(0, s), phi0)
        at_c = _balls(self.f.leg_coordinates_jacobian(ARB, x0, y0, phi0, *self.params))
        H = _balls(self.f.leg_coordinates_hessian(ARB, *square, *self.params))
        out = []
        for i in range(self.dim):
            gx, gy = at_c[self.dim + 3 * i], at_c[self.dim + 3 * i + 1]
            G = arb((ARB.sqr(gx) + ARB.sqr(gy)).sqrt().upper())
            hxx, hxy, hyy = H[6 * i], H[6 * i + 1], H[6 * i + 3]
            lam_lo = arb(min((hxx - abs(hxy)).lower(), (hyy - abs(hxy)).lower()))
            lam_hi = arb(max((hxx + abs(hxy)).upper(), (hyy + abs(hxy)).upper()))
            w = at_c[i]
            out.append(arb((w - _worst_rise(G, -lam_lo, S)).lower()).union(
                arb((w + _worst_rise(G, lam_hi, S)).upper())))
        return tuple(out)

    # the closure in the leg's own coordinates ---------------------------------
    def g_range(self, W, centre, k_lo: float, k_hi: float) -> arb:
        """g over W x [k_lo, k_hi]: natural extension met with the mean value form."""
        if k_lo != k_hi:
            return self._g_range(W, centre, k_lo, k_hi)
        return _per_image(self._at_k, (id(W), tuple(centre), k_lo, ctx.prec), W, 100_000,
                          lambda: self._g_range(W, centre, k_lo, k_hi))

    def natural(self, which: str, W, k_lo: float, k_hi: float) -> tuple[arb, ...]:
        """``leg_closure_gradient`` or ``leg_closure_hessian`` (``which``) on the balls W x [k_lo, k_hi]."""
        fn = self.f.leg_closure_gradient if which == "gradient" else self.f.leg_closure_hessian
        if k_lo == k_hi:
            return _balls(fn(ARB, *W, k_ball(k_lo, k_hi), *self.params))
        return _per_image(self._natural, (which, id(W), k_lo, k_hi, ctx.prec), W, 256,
                          lambda: _balls(fn(ARB, *W, k_ball(k_lo, k_hi), *self.params)))

    def _g_range(self, W, centre, k_lo: float, k_hi: float) -> arb:
        K = k_ball(k_lo, k_hi)
        g = self.natural("gradient", W, k_lo, k_hi)
        if not _centre_inside(W, centre):
            return g[0]
        kc = midpoint(k_lo, k_hi) if k_hi > k_lo else k_lo
        gc = _balls(self.f.leg_closure(ARB, *(arb(v) for v in centre), arb(kc), *self.params))[0]
        offsets = (*(w - v for w, v in zip(W, centre)), K - kc)
        return tighter(g[0], gc + sum((gi * di for gi, di in zip(g[1:], offsets)), arb(0)))

    def gk_range(self, W, centre, k_lo: float, k_hi: float) -> arb:
        """dg/dk over W x [k_lo, k_hi]: natural extension met with the mean value form (Hessian)."""
        K = k_ball(k_lo, k_hi)
        kc = midpoint(k_lo, k_hi) if k_hi > k_lo else k_lo
        natural = self.natural("gradient", W, k_lo, k_hi)[-1]
        if not _centre_inside(W, centre):
            return natural
        h = self.natural("hessian", W, k_lo, k_hi)
        n = self.dim + 1
        row = [h[tri(n, j, n - 1)] for j in range(n)]              # d(g_k)/d(w.., k)
        gkc = _balls(self.f.leg_closure_gradient(ARB, *(arb(v) for v in centre), arb(kc), *self.params))[-1]
        offsets = (*(w - v for w, v in zip(W, centre)), K - kc)
        return tighter(natural, gkc + sum((r * di for r, di in zip(row, offsets)), arb(0)))

    def sign_over(self, W, centre, k_lo: float, k_hi: float) -> int:
        """g's proven sign over W x [k_lo, k_hi] (0: none).  The natural extension of g alone first (no
        gradient): where it is signed, so is every tighter enclosure, with that sign; only where it is not,
        ``g_range``'s (the mean value form met with it)."""
        return sign(_balls(self.f.leg_closure(ARB, *W, k_ball(k_lo, k_hi), *self.params))[0]) or \
            sign(self.g_range(W, centre, k_lo, k_hi))

    def sign_at(self, W, centre, k: float) -> int:
        """g's proven sign over W at one curvature (0: none), as ``sign_over``; remembered per image as
        ``g_range`` is (a cut's sign is asked by both pieces it ends, and again by their checks)."""
        return _per_image(self._signs, (id(W), tuple(centre), k, ctx.prec), W, 100_000,
                          lambda: self.sign_over(W, centre, k, k))

    def gk_sign_over(self, W, centre, k_lo: float, k_hi: float) -> int:
        """dg/dk's proven sign over W x [k_lo, k_hi] (0: none): its natural extension first, then
        ``gk_range``'s mean value form (the Hessian) only where that is not signed."""
        return sign(self.natural("gradient", W, k_lo, k_hi)[-1]) or sign(self.gk_range(W, centre, k_lo, k_hi))

    # raw evaluations on balls -------------------------------------------------
    def g(self, x, y, phi, k) -> arb:
        return _balls((self._g(ARB, x, y, phi, k, *self.params),))[0]

    def gradient(self, x, y, phi, k):
        """(g, g_x, g_y, g_phi, g_k) on balls."""
        return _balls(self._grad(ARB, x, y, phi, k, *self.params))

    def hessian(self, x, y, phi, k):
        return _balls(self._hess(ARB, x, y, phi, k, *self.params))

    def jet(self, x, y, phi, k):
        """(g, g_x, g_y, g_phi, g_k, then the Hessian's ten entries) on balls, in one pass."""
        return _balls(self._jet(ARB, x, y, phi, k, *self.params))

    def jet_over_k_parts(self, X, T: tuple[float, float], parts: int = K_PARTS) -> tuple[arb, ...]:
        """The jet (g, its gradient, its Hessian) over X x [T0, T1]: the union of the natural extensions over
        ``parts`` equal parts of [T0, T1] (each part's ends exact and shared with the next, so together they
        are [T0, T1]).

        g sees k through the link's arc, functions of l k whose natural extensions over a wide range of l k
        lose much (see ``K_PARTS``)."""
        lo, hi = T
        if parts <= 1 or not lo < hi:
            return self.jet(*X, ball(lo, hi))
        # lo + (hi - lo) (j / parts) rounds monotonically in j: the parts are in order and meet end to end
        cuts = [lo, *(lo + (hi - lo) * (j / parts) for j in range(1, parts)), hi]
        values = [self.jet(*X, ball(a, b)) for a, b in zip(cuts[:-1], cuts[1:])]
        return tuple(reduce(arb.union, v) for v in zip(*values))

    def stroke_gradient(self, x, y, phi, k):
        return _balls(self._stroke(ARB, x, y, phi, k, *self.params))

    # enclosures over a box ----------------------------------------------------
    def over(self, X, centre, deltas, T: tuple[float, float], natural=None) -> "Enclosure":
        """Everything about g over X x [T0, T1], computed once (``natural``: its gradient's natural
        extension there in one piece, if already known: it is met with the one by parts)."""
        return Enclosure(self, X, centre, deltas, T, natural)

    def closure_at_k(self, X, centre, deltas, k: float) -> arb:
        """g over X at one exact curvature (natural and centred)."""
        kb = arb(k)
        grad = self.gradient(*X, kb)
        at_c = self.g(*(arb(c) for c in centre), kb)
        return tighter(grad[0], centred(at_c, grad[1:4], deltas))


class Enclosure:
    """g, its gradient and dg/dk over one box X x [T0, T1]: natural extensions (by parts of T) tightened by centred
    forms."""

    def __init__(self, enc: LegEnclosures, X, centre, deltas, T: tuple[float, float], natural=None):
        k_centre = 0.5 * (T[0] + T[1])
        self.deltas = (*deltas, ball(*T) - k_centre)
        jet = enc.jet_over_k_parts(X, T)
        parts = jet[:5]                                          # g, g_x, g_y, g_phi, g_k
        self.natural = parts if natural is None else tuple(tighter(a, b) for a, b in zip(parts, natural))
        self.hessian = jet[5:]
        self.at_centre = enc.gradient(*(arb(c) for c in centre), arb(k_centre))

    @property
    def g(self) -> arb:
        return tighter(self.natural[0], centred(self.at_centre[0], self.natural[1:], self.deltas))

    def partial(self, z: int) -> arb:
        """dg/dz over the box (z = 0..3 for x, y, phi, k), centred with the Hessian."""
        h = self.hessian
        row = tuple(hess(h, z, j) for j in range(4))
        return tighter(self.natural[1 + z], centred(self.at_centre[1 + z], row, self.deltas))

    def k_row(self):
        """d(dg/dk)/d(x, y, phi, k) over the box."""
        h = self.hessian
        return tuple(hess(h, j, 3) for j in range(4))


def tile_root(centre, half: float) -> Box:
    """The square tiled: centre +- half in (x, y), rounded outwards, at the centre's orientation."""
    x0, y0, phi0 = centre
    lo = tuple(_down(Fraction(c) - Fraction(half)) for c in (x0, y0))
    hi = tuple(_up(Fraction(c) + Fraction(half)) for c in (x0, y0))
    return Box((*lo, phi0), (*hi, phi0))


def meets_disc(tile: Box, centre, radius: float) -> bool:
    """The closed tile meets the closed disc (exact rationals)."""
    d2 = Fraction(0)
    for a in range(2):
        c = Fraction(centre[a])
        gap = max(Fraction(tile.lo[a]) - c, c - Fraction(tile.hi[a]), Fraction(0))
        d2 += gap * gap
    return d2 <= Fraction(radius) ** 2


def exact_size(pose, centre) -> Fraction:
    """|pose - centre|^2 in (x, y), exactly."""
    return sum(((Fraction(p) - Fraction(c)) ** 2 for p, c in zip(pose[:2], centre[:2])), Fraction(0))


def inside_leg_box(image, W) -> bool:
    """The balls of a leg image lie inside the leg box W (exact comparisons)."""
    return all(v.lower() >= lo and v.upper() <= hi for v, lo, hi in zip(image, W.lo, W.hi, strict=True))


# strict: a box of other coordinates (a pose box, three) never compares with a leg's as if it were one
def _holds_point(W, w) -> bool:
    return all(lo <= v <= hi for v, lo, hi in zip(w, W.lo, W.hi, strict=True))


def _boxes_meet(V, W) -> bool:
    """The closed leg boxes V and W share a point."""
    return all(a <= d and c <= b for a, b, c, d in zip(V.lo, V.hi, W.lo, W.hi, strict=True))


def meeting_pairs(boxes) -> list[tuple[int, int]]:
    """Every (n, m), n < m, of leg boxes that share a point (closed boxes; swept along the first coordinate)."""
    order = sorted(range(len(boxes)), key=lambda n: boxes[n].lo[0])
    out = []
    for a, n in enumerate(order):
        for m in order[a + 1:]:
            if boxes[m].lo[0] > boxes[n].hi[0]:
                break
            if _boxes_meet(boxes[n], boxes[m]):
                out.append((min(n, m), max(n, m)))
    return out


_LINK_BOXES: dict = {}


def links_meeting(links, box) -> list:
    """The links whose leg boxes meet the closed box (lo, hi per coordinate, doubles): exact comparisons of
    doubles, vectorised over the cover (remembered per cover: tiles ask the same cover again and again)."""
    got = _LINK_BOXES.get(id(links))
    if got is None or got[0] is not links:
        if len(_LINK_BOXES) > 64:
            _LINK_BOXES.clear()
        got = _LINK_BOXES[id(links)] = (links, np.array([c.over.lo for c in links], dtype=float),
                                        np.array([c.over.hi for c in links], dtype=float))
    _, lo, hi = got
    b_lo = np.array([a for a, _ in box], dtype=float)
    b_hi = np.array([b for _, b in box], dtype=float)
    return [links[n] for n in np.flatnonzero(np.all(lo <= b_hi, axis=1) & np.all(hi >= b_lo, axis=1))]


def link_part(ends, link) -> tuple | None:
    """Balls holding the part of the box with these exact ends (lo, hi per coordinate: doubles or exact balls)
    inside the link's leg box; None if they do not meet."""
    part = []
    for (a, b), lo, hi in zip(ends, link.over.lo, link.over.hi, strict=True):
        a, b = max(arb(a), arb(lo)), min(arb(b), arb(hi))
        if a > b:
            return None
        part.append(a.union(b))
    return tuple(part)


def union_holds(boxes, box) -> bool:
    """The closed box (lo, hi per coordinate, doubles) lies inside the union of the closed leg boxes.

    Along the last coordinate the boxes' ends cut the box into slabs no box's face crosses; each slab's
    rest must be covered by the boxes spanning the whole slab (the same question, one coordinate less),
    and along the first coordinate the spans of those boxes must leave no gap.  Exact: comparisons of
    doubles only.
    """
    dim = len(box)
    met = [W for W in boxes if all(W.lo[a] <= hi and lo <= W.hi[a] for a, (lo, hi) in enumerate(box))]
    if any(all(W.lo[a] <= lo and hi <= W.hi[a] for a, (lo, hi) in enumerate(box)) for W in met):
        return True
    if dim == 1 or not met:
        reach = box[0][0]
        for W in sorted(met, key=lambda W: W.lo[0]):
            if W.lo[0] > reach:
                return False
            reach = max(reach, W.hi[0])
        return bool(met) and reach >= box[0][1]
    last = dim - 1
    lo, hi = box[last]
    cuts = sorted({lo, hi} | {v for W in met for v in (W.lo[last], W.hi[last]) if lo < v < hi})
    slabs = [(lo, lo)] if lo == hi else list(zip(cuts, cuts[1:]))
    for a, b in slabs:
        spanning = [W for W in met if W.lo[last] <= a and b <= W.hi[last]]
        if not union_holds(spanning, box[:-1]):
            return False
    return True


def one_coordinate_zone(robot, kind: str) -> bool:
    """Each leg sees the zone (a disc at the centre's phi, or a box) through one coordinate: the others are
    fixed by phi (a disc) or absent (a box); and no stroke is limited.  Where the legs' route to a zone
    searches in chains along one coordinate (``certify.legzone``; its checker needs only covers, of any
    dimension)."""
    for leg in robot.legs:
        fns = LEGS[leg.word]
        if leg.stroke_limits is not None or (kind == "box" and fns.leg_dim != 1):
            return False
        # the generated code spells an identically zero derivative as the literal 0
        jac = fns.leg_coordinates_jacobian(SCALAR, *robot.home_pose, *leg.parameters())
        for j in range(1, fns.leg_dim):
            if any(not (type(v) is int and v == 0) for v in jac[fns.leg_dim + 3 * j: fns.leg_dim + 3 * j + 2]):
                return False
    return True


def zone_box(centre, s: float, ratios) -> Box:
    """The box zone centre +- s * ratios, rounded outwards to doubles."""
    lo = tuple(_down(Fraction(c) - Fraction(s) * Fraction(r)) for c, r in zip(centre, ratios))
    hi = tuple(_up(Fraction(c) + Fraction(s) * Fraction(r)) for c, r in zip(centre, ratios))
    return Box(lo, hi)


def _worst_rise(G: arb, A: arb, S: arb) -> arb:
    """An upper bound on max over r in [0, S] of G r + A r^2 / 2 (G >= 0 and A exact balls)."""
    at_end = G * S + A * S * S / 2
    if A < 0:
        vertex = G / (-A)
        if vertex < S:
            return G * G / (-2 * A)
        if not vertex >= S:       # undecided: a bound for either case
            return arb(max((G * G / (-2 * A)).upper(), at_end.upper()))
    elif not A >= 0:
        return G * S + abs(A) * S * S / 2
    return at_end


@dataclass
class Branch:
    """One proven posture over a box, ready for det J: rows and their derivatives."""

    rows: tuple[arb, arb, arb]                 # J row over X x T
    drows: tuple[tuple[arb, arb, arb], ...]    # d row / d(x, y, phi) along the branch (through k(p))
    drows_fixed_k: tuple[tuple[arb, arb, arb], ...]  # d row / d(x, y, phi) at fixed k
    drows_dk: tuple[arb, arb, arb]             # d row / dk
    k_offset: arb                              # T - k(centre): the root's range about its centre value
    rows_centre: tuple[arb, arb, arb]          # J row at the centre, on its root
    variations: tuple[arb, arb, arb]           # row(p) - row(centre) over the box (``_branch``)
    # (U_z, offset_z), z = 0..3, with row(p) - row(centre) in sum_z U_z offset_z over the box: through the root's
    # Taylor model (offsets p - c and its rest) where there is one, else in (pose, k) (p - c and T - k(c))
    directions: tuple
    root_model: RootModel | None               # k(p) - k(centre) as a Taylor model (``root_model``)


@dataclass
class RootModel:
    """A posture's root over a box as a first-order Taylor model: k(p) - k(c) in slope . (p - c) + rest for
    every p of the box, the slope exact (doubles near dk/dp at the centre) and the rest second order in the box
    size (plus the width of the centre root's ball)."""

    slope: tuple[arb, arb, arb]
    rest: arb


def root_model(enc: LegEnclosures, centre, deltas, T: tuple[float, float], k_centre: arb, at_root, hessian,
               g_k: arb) -> RootModel | None:
    """k(p) - k(c) over the box X = c + deltas along a posture whose roots there lie in T (``k_centre``: the
    root at c, ``at_root`` the closure's gradient there; ``hessian`` and ``g_k``: the closure's Hessian and
    dg/dk over X x T), or None.

    With m and a the doubles nearest k(c) and dk/dp(c) = -g_p / g_k, k_lin(p) = m + a . (p - c) stays in T
    (checked), so e(p) = g(p, k_lin(p)) is enclosed by its second-order Taylor form (its Hessian
    H_pp + H_pk a^T + a H_kp + H_kk a a^T over X x T, its gradient at c nearly 0), and
    0 = g(p, k(p)) = e(p) + g_k(p, zeta) (k(p) - k_lin(p)) gives k(p) - k_lin(p) in -e(X) / g_k(X x T).
    Where k(p) - k(c) is taken in T - k(c) instead, the first-order terms of det J lose the cancellation
    between moving the pose and moving the root with it."""
    m = arb(float(k_centre.mid()))
    # the gradient on the centre root's ball holds the one at m, where m lies in that ball (at 53 bits, always)
    at_m = at_root if k_centre.contains(m) else enc.gradient(*(arb(v) for v in centre), m)
    slope = tuple(arb(float((-at_m[1 + z] / at_m[4]).mid())) for z in range(3))
    if not all(a.is_finite() for a in slope):
        return None
    linear = m + centred(arb(0), slope, deltas)
    if not (linear >= arb(T[0]) and linear <= arb(T[1])):
        return None
    e = at_m[0] + centred(arb(0), [at_m[1 + z] + at_m[4] * slope[z] for z in range(3)], deltas)
    curvature = arb(0)
    for z in range(3):
        for w in range(z, 3):
            h = (hess(hessian, z, w) + hess(hessian, z, 3) * slope[w] + slope[z] * hess(hessian, 3, w)
                 + slope[z] * slope[w] * hess(hessian, 3, 3))
            curvature += h * ARB.sqr(deltas[z]) if z == w else 2 * h * deltas[z] * deltas[w]
    rest = -(e + curvature / 2) / g_k + (m - k_centre)
    if not rest.is_finite():
        return None
    # k(p) - k(c) also lies in T - k(c): on a wide box the second-order rest can be the wider of the two
    return RootModel(slope, meet(rest, ball(*T) - k_centre - centred(arb(0), slope, deltas)))


def _branch(rows, drows, fixed, along_k, k_offset: arb, rows_centre, deltas, model: RootModel | None = None) -> Branch:
    """A Branch with its rows' variations over the box: the natural difference met with the centred forms
    along the branch, in (pose, k) and through the root's Taylor model.  They depend on the leg alone, so every
    mode along this posture shares them (a 3-FPR map at eps 1/16: 58 regular modes a leaf on average, about
    13 branches)."""
    zero = arb(0)
    split_deltas = (*deltas, k_offset)
    variations = tuple(
        meet(meet(rows[j] - rows_centre[j], centred(zero, [drows[z][j] for z in range(3)], deltas)),
                centred(zero, [fixed[z][j] for z in range(3)] + [along_k[j]], split_deltas))
        for j in range(3))
    if model is None:
        directions = (*zip(fixed, deltas), (along_k, k_offset))
    else:
        along = tuple(tuple(f[j] + along_k[j] * a for j in range(3)) for f, a in zip(fixed, model.slope))
        directions = (*zip(along, deltas), (along_k, model.rest))
        variations = tuple(meet(v, centred(zero, [U[j] for U, _ in directions], [o for _, o in directions]))
                           for j, v in enumerate(variations))
    return Branch(rows, drows, fixed, along_k, k_offset, rows_centre, variations, directions, model)


def branch(enc: LegEnclosures, X, centre, deltas, T: tuple[float, float], k_centre: arb, natural=None) -> Branch:
    """Rows of J along a proven posture: over the box X x T, and at the box centre (``natural``: the closure's
    gradient over X x T in one piece, if already known; it is met with the one by parts of T)."""
    c = enc.factor
    e = enc.over(X, centre, deltas, T, natural)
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
    model = root_model(enc, centre, deltas, T, k_centre, gc, h, g[4])
    return _branch(rows, drows, fixed, along_k, ball(*T) - k_centre, rows_centre, deltas, model)


def det_range(branches: tuple[Branch, Branch, Branch], deltas) -> tuple[arb, tuple[arb, arb, arb]]:
    """det J over the box along three posture branches; also its total gradient (for splitting).

    det J is multilinear in its rows, so with r_i the rows at the box centre
    (on the centre's roots, tight balls) and d_i(p) = row_i(p) - r_i the
    rows' variation over the box, exactly

        D = D(r) + sum_i cof(r)_i . d_i + sum_{i<j} det(.., d_i, .., d_j, ..) + det(d_1, d_2, d_3).

    The first-order terms are scalar functions of the pose whose weights
    cof(r)_i are tight, so each is enclosed by centred forms, met: through
    k_i(p) by the implicit function theorem, in (pose, k_i) with the root's
    range T_i - k_i(c), and through the root's Taylor model (``root_model``:
    k_i(p) - k_i(c) = a . (p - c) + rest, which keeps the cancellation between
    moving the pose and moving the root).  The remaining terms are second and
    third order in the box size.  The natural extension over X x T is
    intersected in as well.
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
        d = b.variations
        variations.append(d)
        total_i = [sum((w[j] * b.drows[z][j] for j in range(3)), zero) for z in range(3)]
        split_i = [sum((w[j] * b.drows_fixed_k[z][j] for j in range(3)), zero) for z in range(3)]
        split_i.append(sum((w[j] * b.drows_dk[j] for j in range(3)), zero))
        lin = meet(meet(centred(zero, total_i, deltas), centred(zero, split_i, split_deltas)),
                      sum((w[j] * d[j] for j in range(3)), zero))
        if b.root_model is not None:
            lin = meet(lin, centred(zero, [sum((w[j] * U[j] for j in range(3)), zero) for U, _ in b.directions],
                                    [o for _, o in b.directions]))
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

    Each row's variation is d_i = sum_z A_iz dz + b_i e_i (``Branch.directions``:
    e_i the rest of the root's Taylor model, or k_i - k_i(c)), so
    det(.., d_i, .., d_j, ..) is a sum of products of two offsets with
    coefficients det(.., U, .., V, ..); collecting equal products before
    enclosing them (and squares as squares) keeps the correlations that plain
    ball products lose.  Offsets 0-2 are the pose's, 3 + i leg i's own.
    """
    directions = [b.directions for b in branches]
    coeff: dict = {}
    for i, j in _PAIRS:
        for a, (U, _) in zip((0, 1, 2, 3 + i), directions[i]):
            for b, (V, _) in zip((0, 1, 2, 3 + j), directions[j]):
                key = (a, b) if a <= b else (b, a)
                coeff[key] = coeff.get(key, arb(0)) + _with_rows(r, {i: U, j: V})
    offsets = (*deltas, *(d[3][1] for d in directions))
    total = arb(0)
    for (a, b), c in coeff.items():
        total = total + c * (ARB.sqr(offsets[a]) if a == b else offsets[a] * offsets[b])
    return total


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
    d = [b.variations for b in branches]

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


class PoseDetJ:
    """det J of a pose-only design (its rows ignore k): Arb balls over boxes and at points."""

    def __init__(self, robot: Robot):
        if not pose_only(robot):
            raise ValueError(f"{robot.design_name}: det J depends on the curvatures")
        self.robot = robot
        fns = LEGS[robot.design]
        self.jacobian = fns.row_jacobian
        self.row = fns.row
        self.mean_value = fns.det_mean_value
        self.xy_coefficients = fns.det_xy_coefficients
        self._coefficients: dict = {}
        self._wholes: dict = {}
        self.balls = [tuple(ball(lo, hi) for lo, hi in leg.parameter_ranges()) for leg in robot.legs]
        self.flat_balls = tuple(b for ps in self.balls for b in ps)

    def at(self, pose) -> arb:
        """det J at one exact pose: its polynomial in (x, y) on the coefficients at the pose's phi (which the
        poses of one phi share: remembered), met with the rows' determinant only where that is not signed.
        (On the Codac box at eps side/64 the two witnesses of a sign change cost a tenth of the run on the
        rows alone.)"""
        x, y, phi = pose
        D = _about(self._xy_coefficients(phi, phi)[:6], arb(x), arb(y))[0]
        return D if sign(D) else tighter(D, self._rows_det(pose))     # tighter keeps the rows' sign

    def _rows_det(self, pose) -> arb:
        P = tuple(arb(v) for v in pose)
        k0 = arb(0)
        rows = [_ball(v) for ps in self.balls for v in self.row(ARB, *P, k0, *ps)]
        return _generated.det3(ARB, *rows)

    def over(self, box, expanded: bool = False) -> arb:
        """A ball holding det J over the whole box.

        det J's exact expansion in (x, y) about the box's centre, its
        coefficients enclosed over the box's phi range (``_quadratic``); where
        that is not signed, met with the mean value form D(c) + sum_z D_z(X)
        (X_z - c_z), D_z by Jacobi's formula over the box, and the natural
        extension.  Where D is proven monotone along some coordinates (by
        either form's partials) its extremes lie on two opposite faces (or
        edges, corners), and those are enclosed instead.  ``expanded``: also
        try Jacobi's formula expanded about the box centre for the
        monotonicity (tighter, and dearer).
        """
        D, signs = self._whole(box, expanded)
        if sign(D) or not any(signs):
            return D
        low, high = _extreme_faces(box, signs)
        return tighter(D, self._face(*low).union(self._face(*high)))

    def proves_sign(self, box, want: int, expanded: bool = False) -> bool:
        """det J has the sign ``want`` (+1 or -1) at every pose of the box: as ``over`` proves it, but where D
        is proven monotone along some coordinates only the face (edge, corner) of its extreme towards 0 is
        enclosed (D's least value lies on the low one, its greatest on the high one): one face, not two."""
        D, signs = self._whole(box, expanded)
        if sign(D) or not any(signs):
            return sign(D) == want
        low, high = _extreme_faces(box, signs)
        return sign(self._face(*(low if want > 0 else high))) == want

    def _whole(self, box, expanded: bool) -> tuple[arb, list[int]]:
        """(det J over the box by both forms, the signs of its partials proven over it: 0 where none).

        The forms without the expanded gradient are remembered per box: a finest box tries the plain form,
        then the expanded one, and a cover asks its enclosure and its sign; each adds only what differs.
        """
        D, signs = _remembered(self._wholes, (box.lo, box.hi, ctx.prec), 100_000, lambda: self._forms(box))
        if not sign(D) and not any(signs) and expanded:   # Jacobi's formula expanded about the centre is tighter
            signs = [sign(g) for g in self._expanded_gradient(box)]
        return D, signs

    def _forms(self, box) -> tuple[arb, list[int]]:
        balls = box_balls(box.lo, box.hi)       # both forms' (X, centre, offsets)
        D, grad = self._quadratic(box.lo, box.hi, balls=balls)
        if sign(D):
            return D, [0, 0, 0]
        signs = [sign(g) for g in grad]
        if not all(signs):
            mv, mv_grad = self._mean_value(box.lo, box.hi, balls)
            D = tighter(D, mv)
            if sign(D):
                return D, signs
            signs = [s or sign(g) for s, g in zip(signs, mv_grad)]
        return D, signs

    def _face(self, lo, hi) -> arb:
        """det J over a face (edge, corner) of a box: the expansion in (x, y), then, where that is not
        signed, met with the mean value form (on 3-RFR's Codac box at eps side/64 the first signs
        nearly every face, and the second cost a sixth of the run)."""
        balls = box_balls(lo, hi)
        D = self._quadratic(lo, hi, partials=False, balls=balls)[0]
        return D if sign(D) else tighter(D, self._mean_value(lo, hi, balls)[0])

    def _quadratic(self, lo, hi, partials: bool = True, balls=None) -> tuple[arb, list[arb] | None]:
        """det J over the box [lo, hi] and its partials, from its exact expansion in (x, y) about the centre's
        (x, y): the polynomial's coefficients (``det_xy_coefficients``) over the box's phi range by their
        natural extension met with the mean value form and the second-order Taylor form in phi; nothing else
        is enclosed.

        On 3-RFR's face phi = -0.1745 of its box zone about home, det J is 5.96e-9 to 6.12e-9; the mean value
        form encloses it in [+/- 4.8e-5] (the rows' products cancel to 1e-4 of their size), this form in
        [5.9555e-9, 6.1212e-9], its true range (det J at a corner and at the centre).
        ``partials``: also d/dx, d/dy, d/dphi over the box (else None).  ``balls``: ``box_balls(lo, hi)``, where
        the caller has them.
        """
        _, c, (dx, dy, dphi) = balls or box_balls(lo, hi)
        xc, yc = arb(c[0]), arb(c[1])
        over_phi = self._xy_coefficients(lo[2], hi[2])
        taylor, slopes = _about(over_phi[:6], xc, yc), _about(over_phi[6:12], xc, yc)
        if lo[2] < hi[2]:
            # T(phi) in T(c) + T'(Phi) dphi (mean value form), and in T(c) + T'(c) dphi + T''(Phi) dphi^2 / 2
            # (Taylor's, Lagrange's remainder); T'(phi) in T'(c) + T''(Phi) dphi.  T = A C(phi) with A fixed by
            # (xc, yc), so T'' = A C''.  The second order keeps most of what the rows' cancellation in phi
            # leaves: on the Codac box at eps side/64, of 6,210 mean value forms asked where this one alone
            # did not sign D or all its partials, 800 helped; with it, 364 are asked (and 5,114 faces' against
            # 121), and the map has 11,591 leaves against 12,156, in 40 % less time.
            at_pc = self._xy_coefficients(c[2], c[2])
            at_c, slopes_c, curv = _about(at_pc[:6], xc, yc), _about(at_pc[6:12], xc, yc), _about(over_phi[12:], xc, yc)
            half_sq = ARB.sqr(dphi) / 2
            taylor = [meet(meet(t, a + s * dphi), a + sc * dphi + q * half_sq)
                      for t, a, s, sc, q in zip(taylor, at_c, slopes, slopes_c, curv)]
            slopes = [meet(s, sc + q * dphi) for s, sc, q in zip(slopes, slopes_c, curv)]
        monomials = (dx, dy, ARB.sqr(dx), ARB.sqr(dy))     # shared by the value and d/dphi
        if not partials:
            return _offsets_polynomial(taylor, monomials), None
        _, Dx, Dy, C20, C11, C02 = taylor
        return _offsets_polynomial(taylor, monomials), [Dx + 2 * C20 * dx + C11 * dy, Dy + C11 * dx + 2 * C02 * dy,
                                                       _offsets_polynomial(slopes, monomials)]

    def _xy_coefficients(self, phi_lo: float, phi_hi: float) -> tuple[arb, ...]:
        """The polynomial's coefficients and their phi derivatives over [phi_lo, phi_hi] (remembered: they do not
        depend on x and y, so the boxes of one phi range share them)."""
        key = (phi_lo, phi_hi, ctx.prec)
        got = self._coefficients.get(key)
        if got is None:
            if len(self._coefficients) > 100_000:
                self._coefficients.clear()
            got = self._coefficients[key] = _balls(self.xy_coefficients(ARB, ball(phi_lo, phi_hi), *self.flat_balls))
        return got

    def _mean_value(self, lo, hi, balls=None):
        X, c, offsets = balls or box_balls(lo, hi)
        natural, mv, *grad = self.mean_value(ARB, *X, *(arb(v) for v in c), *offsets, *self.flat_balls)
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
            branches.append(_branch(tuple(jac[:3]), fixed, fixed, zero, arb(0), rc, deltas))
        return gradient_over(branches, deltas)


def _extreme_faces(box, signs) -> tuple[tuple, tuple]:
    """(low, high): the faces (edges, corners) of the box, as (lo, hi) corners, holding D's least and greatest
    values where D's partials have the proven ``signs`` (0: not monotone along that axis, the whole side)."""
    low = (tuple(box.hi[a] if signs[a] < 0 else box.lo[a] for a in range(3)),
           tuple(box.lo[a] if signs[a] > 0 else box.hi[a] for a in range(3)))
    high = (tuple(box.hi[a] if signs[a] > 0 else box.lo[a] for a in range(3)),
            tuple(box.lo[a] if signs[a] < 0 else box.hi[a] for a in range(3)))
    return low, high


def _remembered(memo: dict, key: tuple, limit: int, compute):
    """``compute()`` remembered under ``key`` (its value is a function of the key alone); the memo starts
    afresh past ``limit`` entries."""
    got = memo.get(key)
    if got is None:
        if len(memo) > limit:
            memo.clear()
        got = memo[key] = compute()
    return got


def _per_image(memo: dict, key: tuple, W, limit: int, compute):
    """``compute()`` remembered under ``key``, which holds ``id(W)``: kept with W itself, so that another image
    given the same id after W is gone never gets W's answer; the memo starts afresh past ``limit`` entries."""
    got = memo.get(key)
    if got is None or got[0] is not W:
        if len(memo) > limit:
            memo.clear()
        got = memo[key] = (W, compute())
    return got[1]


def _offsets_polynomial(T, monomials) -> arb:
    """T0 + T1 dx + T2 dy + T3 dx^2 + T4 dx dy + T5 dy^2 (the coefficients as ``_about`` gives them), the
    offsets and their squares given as (dx, dy, dx^2, dy^2)."""
    dx, dy, dx2, dy2 = monomials
    return T[0] + T[1] * dx + T[2] * dy + T[3] * dx2 + T[4] * dx * dy + T[5] * dy2


def _about(C, xc: arb, yc: arb) -> list[arb]:
    """The coefficients of C00 + C10 x + C01 y + C20 x^2 + C11 x y + C02 y^2 in the offsets (x - xc, y - yc):
    (value, d/dx and d/dy at the centre, then C20, C11, C02 as they are).  xc and yc are exact points, so
    their squares are plain products."""
    C00, C10, C01, C20, C11, C02 = C
    return [C00 + C10 * xc + C01 * yc + C20 * (xc * xc) + C11 * xc * yc + C02 * (yc * yc),
            C10 + 2 * C20 * xc + C11 * yc, C01 + C11 * xc + 2 * C02 * yc, C20, C11, C02]


_UNBOUNDED = arb(0, float("inf"))     # proves nothing
_UNSEEN = object()                    # a memo's miss (None is an answer: the claim holds)


def pose_only(robot: Robot) -> bool:
    """det J ignores the postures (3-RFR, 3-RFP, 3-PFR): the rows of J do not depend on k."""
    return not LEGS[robot.design].row_uses_k


def _ball(v):
    return v if isinstance(v, arb) else arb(v)


class Kernel:
    """The claims of one robot's maps, decided from their certificates (what is shared is decided once).

    Memos are keyed by the claim and the precision, so the engine and the
    checker sharing one kernel never prove the same thing twice.
    """

    def __init__(self, robot: Robot, root: Box, split_ratio: float):
        self.robot = robot
        self.root = root
        self.ratio = split_ratio
        self.legs = [LegEnclosures(leg) for leg in robot.legs]
        # the same closures with the pose as the leg's coordinates: cells proven over a pose box itself
        self.pose_legs = [LegEnclosures(leg, pose_frame=True) for leg in robot.legs]
        self.pose_only = pose_only(robot)
        self.pose_det = PoseDetJ(robot) if self.pose_only else None
        self._cells: dict = {}
        self._proofs: dict = {}
        self._points: dict = {}
        self._boxes: dict = {}
        self._dets: dict = {}
        self._branches: dict = {}      # a leg's rows over a box along a root: the modes of a leaf share them
        self._counts: dict = {}
        self._images: dict = {}

    def box(self, path: str) -> Box:
        b = self._boxes.get(path)
        if b is None:
            if len(self._boxes) > 200_000:
                self._boxes.clear()
            b = self._boxes[path] = box_from_path(self.root, path, self.ratio)
        return b

    # -- leg cells --------------------------------------------------------------------------
    def image(self, i: int, box: Box) -> tuple[arb, ...]:
        """The enclosure of leg i's coordinates over the box (remembered: engine and checker both ask)."""
        key = (i, box.lo, box.hi, ctx.prec)
        got = self._images.get(key)
        if got is None:
            if len(self._images) > 200_000:
                self._images.clear()
            got = self._images[key] = self.legs[i].image(box.lo, box.hi)
        return got

    def image_inside(self, i: int, box: Box, W) -> bool:
        """The box's image in leg i's coordinates lies inside the leg box W (exact comparisons); for a box W
        of the pose frame, the box itself."""
        if frames.is_pose_frame(W.lo):
            return all(lo <= a and b <= hi for a, b, lo, hi in zip(box.lo, box.hi, W.lo, W.hi))
        image = self.image(i, box)
        return len(W.lo) == len(image) and all(v.lower() >= lo and v.upper() <= hi
                                               for v, lo, hi in zip(image, W.lo, W.hi))

    def pose_image(self, box: Box) -> tuple[arb, ...]:
        """The box as balls: its image in the pose frame (remembered, as ``image`` is: the same object for
        every caller, which the enclosures' memos key on)."""
        key = ("pose", box.lo, box.hi, ctx.prec)
        got = self._images.get(key)
        if got is None:
            if len(self._images) > 200_000:
                self._images.clear()
            got = self._images[key] = box_balls(box.lo, box.hi)[0]
        return got

    def frame(self, i: int, W) -> LegEnclosures:
        """Leg i's enclosures in the frame of the box W: its own coordinates, or the pose's."""
        return self.pose_legs[i] if frames.is_pose_frame(W.lo) else self.legs[i]

    def image_in_frame(self, i: int, box: Box, W) -> tuple[arb, ...]:
        """The box's image in the frame of the box W (``frame``): in leg i's coordinates, or the box itself."""
        return self.pose_image(box) if frames.is_pose_frame(W.lo) else self.image(i, box)

    def cell(self, i: int, cell, pose_frame: bool = False) -> str | None:
        """Why the cell's claim over its leg box fails, or None when it holds (decided once per precision).

        ``pose_frame``: the cell's box may be a box of poses (``symbolic.frames``): a leaf's cells and a sign
        proof's postures, whose boxes are checked to hold the leaf's (or the proof's) box.  A zone's covers
        are chains of leg boxes met and joined in the leg's coordinates: there a pose box is refused.

        Remembered by the cell's value: leaves share their cells, and a cell sent to another process
        and back (the home search's waves) is the same claim, checked once.
        """
        if not pose_frame and cell.over is not None and frames.is_pose_frame(cell.over.lo):
            return "a box of poses where a box of the leg's own coordinates is needed"
        key = (i, cell, ctx.prec)
        got = self._cells.get(key, _UNSEEN)
        if got is _UNSEEN:
            if len(self._cells) > 400_000:
                self._cells.clear()
            got = self._cells[key] = self._cell(self.legs[i] if cell.over is None else self.frame(i, cell.over), cell)
        return got

    def _cell(self, leg: LegEnclosures, cell) -> str | None:
        if cell.over is None or len(cell.over.lo) != leg.dim or len(cell.over.hi) != leg.dim:
            return "no box of the leg's coordinates (nor a pose box) for the cell"
        W, centre, _ = box_balls(cell.over.lo, cell.over.hi)
        at = lambda k: leg.sign_at(W, centre, k)  # noqa: E731
        points = [cell.lo, *cell.cuts, cell.hi]
        if any(not a < b for a, b in zip(points, points[1:])):
            return "the cuts of the cell are not inside it, in increasing order"

        def monotone() -> int:
            """dg/dk's one sign on every piece between the cuts (0: not proven)."""
            signs = {leg.gk_sign_over(W, centre, a, b) for a, b in zip(points, points[1:])}
            return signs.pop() if len(signs) == 1 else 0

        if cell.kind == CellKind.FREE:
            if cell.sign not in (1, -1):
                return "a free cell needs the sign of g"
            if not cell.cuts and leg.sign_over(W, centre, cell.lo, cell.hi) == cell.sign:
                return None
            if monotone() and at(cell.lo) == cell.sign and at(cell.hi) == cell.sign:
                return None       # monotone in k with ends of the same sign: no root either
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
            return None if at(cell.lo) and at(cell.hi) else "g at the cell's ends not proven nonzero"
        if cell.kind == CellKind.LIMIT:
            k_lo, k_hi = leg.k_range
            at_lo, at_hi = cell.lo == k_lo, cell.hi == k_hi
            inner = cell.hi if at_lo else cell.lo
            if at_lo == at_hi or cell.sign not in (-1, 0, 1) or not at(inner):
                return "not a cell at a curvature limit with a signed inner end"
            # the witnesses' counts, one and none, prove the crossing (``regions.verify``); a sign says more
            if cell.sign and monotone() != cell.sign:
                return "dg/dk not proven of the stated sign"
            return None
        if cell.kind == CellKind.UNRESOLVED:
            return None
        return "unknown cell kind"

    def count(self, i: int, pose, lo: float, hi: float, cuts) -> int | None:
        """Roots of leg i at one pose in [lo, hi]: each piece between the cuts proven free or holding one."""
        key = (i, tuple(pose), lo, hi, tuple(cuts), ctx.prec)
        if key not in self._counts:
            if len(self._counts) > 200_000:
                self._counts.clear()
            self._counts[key] = self._count(i, pose, lo, hi, cuts)
        return self._counts[key]

    def _count(self, i: int, pose, lo: float, hi: float, cuts) -> int | None:
        leg = self.legs[i]
        points = [lo, *cuts, hi]
        if any(not a < b for a, b in zip(points, points[1:])):
            return None
        w = leg.image_at(pose)
        centre = tuple(float(v.mid()) for v in w)
        count = 0
        for a, b in zip(points, points[1:]):
            if leg.sign_over(w, centre, a, b):
                continue
            # only a piece not proven free needs its ends' signs (most cuts lie between free pieces)
            sa, sb = leg.sign_at(w, centre, a), leg.sign_at(w, centre, b)
            if leg.gk_sign_over(w, centre, a, b) and sa and sb:
                count += sa != sb
                continue
            return None
        return count

    def _stroke_side(self, i: int, box: Box, hull) -> int:
        """Where leg i's stroke over the box along its root's hull [k0, k1] lies: 1 inside its limits, -1
        outside them, 0 neither proven (the leg must have limits)."""
        lo, hi = self.legs[i].leg.stroke_limits
        X, _, _ = box_balls(box.lo, box.hi)
        s = self.legs[i].stroke_gradient(*X, ball(*hull))[0]
        if s > arb(lo) and s < arb(hi):
            return 1
        return -1 if s < arb(lo) or s > arb(hi) else 0

    def stroke_outside(self, i: int, box: Box, cell) -> bool:
        """Leg i's stroke on this posture is outside its limits over the whole box (on the cell's hull)."""
        leg = self.legs[i]
        if leg.leg.stroke_limits is None or leg._stroke is None:
            return False
        return self._stroke_side(i, box, cell.tight or (cell.lo, cell.hi)) == -1

    def stroke_inside(self, i: int, box: Box, cell) -> bool:
        """Leg i's stroke on this posture is inside its limits over the whole box (on the cell's hull)."""
        if self.legs[i].leg.stroke_limits is None:
            return True
        return self._stroke_side(i, box, cell.tight or (cell.lo, cell.hi)) == 1

    def stroke_outside_on(self, proof, box: Box, cells) -> bool:
        """A StrokeProof's leg has its stroke outside its limits at every pose of the box: its hull lies in the
        leg's posture cell and holds the root over the box (``hull_holds``), and the stroke over the box along
        the hull is outside the limits."""
        i, hull = proof.leg, proof.hull
        if not (type(i) is int and 0 <= i < 3) or cells[i].kind != CellKind.POSTURE:
            return False
        if self.legs[i].leg.stroke_limits is None or self.legs[i]._stroke is None \
                or not self.hull_holds(i, cells[i], hull, box):
            return False
        return self._stroke_side(i, box, hull) == -1

    def stroke_inside_along(self, proof, i: int) -> bool:
        """Leg i's stroke inside its limits at every pose of a sign proof's box, on the root of the proof's
        posture: over each cover piece along that root's hull there (the hull proven to hold it,
        ``hull_holds``).  Where the posture cell's own hull, proven over the cell's leg box (up to four times
        the box's image), is too wide for ``stroke_inside``: 3-PRF about home with its slider limited 20 mm
        past its stroke, every mode stayed undecided on the cells' hulls.  False where the proof has no hulls
        (det J ignores the postures).  Remembered by the proof object, as ``sign_proof`` is."""
        key = ("stroke", i, id(proof))
        cached = self._proofs.get(key)
        if cached is not None and cached[0] is proof:
            return cached[1]
        with precision(proof.precision):
            got = self._stroke_inside_along(proof, i)
        self._proofs[key] = (proof, got)
        return got

    def _stroke_inside_along(self, proof, i: int) -> bool:
        if self.legs[i].leg.stroke_limits is None:
            return True
        if proof.cells is None or any(p.hulls is None or len(p.hulls) != 3 for p in proof.pieces):
            return False
        box, cell = self.box(proof.path), proof.cells[i]
        for piece in proof.pieces:
            sub = box_from_path(box, piece.path, self.ratio) if piece.path else box
            if not (self.hull_holds(i, cell, piece.hulls[i], sub) and self._stroke_side(i, sub, piece.hulls[i]) == 1):
                return False
        return True

    # -- det J ---------------------------------------------------------------------------------
    def hull_holds(self, i: int, cell, hull, box: Box) -> bool:
        """[lo, hi] inside the posture cell holds leg i's root at every pose of the box (ends signed there)."""
        lo, hi = hull
        if not cell.lo <= lo <= hi <= cell.hi:
            return False
        # in the cell's frame: where it was proven over the pose box, the box's image in the leg's coordinates may
        # be what kept it from being proven there
        leg, w = (self.frame(i, cell.over), self.image_in_frame(i, box, cell.over)) if cell.over is not None else \
            (self.legs[i], self.image(i, box))
        centre = tuple(float(v.mid()) for v in w)       # the engine's, which proposed the hull (``WBox.of_balls``)
        return leg.sign_at(w, centre, lo) == -cell.sign and leg.sign_at(w, centre, hi) == cell.sign

    def root_at(self, i: int, cell, interval, pose) -> arb | None:
        """The interval (inside the cell) holds leg i's root at the pose: its ends have signs -s, s there."""
        w = self.legs[i].image_at(pose)
        return ball(*interval) if self._root_in(i, cell, interval, w, tuple(float(v.mid()) for v in w)) else None

    def cover_root_at(self, i: int, links, interval, pose) -> arb | None:
        """The interval holds the cover's root at the pose (its leg image in one link, or on the faces between
        several: then for each link the image meets, over their meet, the interval inside the link's cell with
        g of signs -s, s at its ends, and the links holding the whole image); None if not proven."""
        w = self.legs[i].image_at(pose)
        box = tuple((lower(v), upper(v)) for v in w)
        near = links_meeting(links, box)
        here = next((c for c in near if inside_leg_box(w, c.over)), None)
        if here is not None:
            return self.root_at(i, here, interval, pose)
        if not near or not union_holds([c.over for c in near], box):
            return None
        exact = tuple((v.lower(), v.upper()) for v in w)
        for c in near:
            part = link_part(exact, c)
            if part is None or not self._root_in(i, c, interval, part, tuple(float(p.mid()) for p in part)):
                return None
        return ball(*interval)

    def _root_in(self, i: int, cell, interval, W, centre) -> bool:
        """The interval lies in the cell and its ends have g of signs -s, s over the leg balls W."""
        lo, hi = interval
        if not cell.lo <= lo <= hi <= cell.hi:
            return False
        leg = self.legs[i]
        return leg.sign_at(W, centre, lo) == -cell.sign and leg.sign_at(W, centre, hi) == cell.sign

    def det_sign(self, cells, hulls, roots, box: Box) -> int:
        """det J's proven sign over a pose box along three posture roots (0: not proven).

        ``hulls[i]`` must hold leg i's root over the box and ``roots[i]`` at its centre.
        """
        if self.pose_only:
            return self.pose_det_sign(box)
        return sign(self.det_enclosure(cells, hulls, roots, box)[0])

    def det_enclosure(self, cells, hulls, roots, box: Box, memo: dict | None = None):
        """(det J over the box along the roots, its gradient): unbounded when a hull or root does not hold.

        Memoised per box, postures, hulls, roots and precision (the engine's attempt is the proof's
        check); ``memo`` (a dict) keeps each leg's rows over the box for modes that share a posture.
        """
        key = (box.lo, box.hi, tuple(cells), tuple(map(tuple, hulls)), tuple(map(tuple, roots)), ctx.prec)
        got = self._dets.get(key)
        if got is None:
            if len(self._dets) > 400_000:
                self._dets.clear()
            got = self._dets[key] = self._det_enclosure(cells, hulls, roots, box, memo)
        return got

    def _det_enclosure(self, cells, hulls, roots, box: Box, memo: dict | None):
        if memo is None:
            # the checker's proofs come one leaf at a time, and a leaf's modes share their legs' rows
            # (a design with 50 modes shares each leg's few roots among them)
            memo = self._branches
            if len(memo) > 20_000:
                memo.clear()
        X, centre, deltas = box_balls(box.lo, box.hi)
        # first the natural extension, det3 of the rows over the box x the hulls: it needs the hulls alone, and
        # where it is signed the centred forms are not built (96 % of the enclosures of a 3-FPR map at eps 1/8,
        # 99.8 % of a 3-PRF home search at 1/16, 1 % of 3-RRF's map); its gradient is then not computed
        # (unbounded: only an unsigned enclosure's is asked for); the branches reuse the closure's gradient
        gradients, rows = [], []
        for i, (cell, hull) in enumerate(zip(cells, hulls)):
            key = ("kernel gradient", i, cell, tuple(hull), box.lo, box.hi, ctx.prec)
            g = memo.get(key)
            if g is None:
                g = memo[key] = self.legs[i].gradient(*X, ball(*hull)) if self.hull_holds(i, cell, hull, box) else ()
            if not g:
                return _UNBOUNDED, (_UNBOUNDED,) * 3
            gradients.append(g)
            rows += [self.legs[i].factor * v for v in g[1:4]]
        natural = _generated.det3(ARB, *rows)
        if sign(natural):
            return natural, (_UNBOUNDED,) * 3
        branches = []
        for i, (cell, hull, root) in enumerate(zip(cells, hulls, roots)):
            key = ("kernel branch", i, cell, tuple(hull), tuple(root), box.lo, box.hi, ctx.prec)
            b = memo.get(key)
            if b is None:
                kc = self.root_at(i, cell, root, centre)
                if kc is None or not (hull[0] <= root[0] and root[1] <= hull[1]):
                    return _UNBOUNDED, (_UNBOUNDED,) * 3
                b = memo[key] = branch(self.legs[i], X, centre, deltas, hull, kc, gradients[i])
            branches.append(b)
        return det_range(tuple(branches), deltas)

    def pose_det_enclosure(self, box: Box, expanded: bool = False) -> arb:
        """det J over the box, for the designs whose det J ignores the postures (memoised per box and form)."""
        return _remembered(self._dets, (box.lo, box.hi, expanded, ctx.prec), 400_000,
                           lambda: self.pose_det.over(box, expanded))

    def pose_det_sign(self, box: Box, expanded: bool = False) -> int:
        return sign(self.pose_det_enclosure(box, expanded))

    def pose_det_proves(self, box: Box, want: int, expanded: bool = False) -> bool:
        """det J is proven of the sign ``want`` over the box (``PoseDetJ.proves_sign``; memoised per box, form
        and sign).  It proves every sign ``pose_det_sign`` proves, so what the engine claimed either way, the
        checker, which asks this, re-proves."""
        return _remembered(self._dets, (box.lo, box.hi, expanded, want, ctx.prec), 400_000,
                           lambda: self.pose_det.proves_sign(box, want, expanded))

    def point_det_sign(self, pose, cells=None, roots=None) -> int:
        """det J's proven sign at one exact pose, on roots enclosed in ``roots`` (k-dependent designs)."""
        if self.pose_only:
            return _remembered(self._points, (tuple(pose), ctx.prec), 1_000_000,
                               lambda: sign(self.pose_det.at(pose)))
        if cells is None or roots is None or len(roots) != 3:
            return 0
        P = tuple(arb(v) for v in pose)
        rows = []
        for i, (cell, interval) in enumerate(zip(cells, roots)):
            k = self.root_at(i, cell, interval, pose)
            if k is None:
                return 0
            g = self.legs[i].gradient(*P, k)
            rows += [self.legs[i].factor * g[1 + j] for j in range(3)]
        return sign(_generated.det3(ARB, *rows))

    # -- a disc through the legs' own coordinates ------------------------------------------------
    def disc_image(self, i: int, centre, s: float) -> tuple[arb, ...]:
        """An enclosure of leg i's coordinates over the disc of radius s about the centre (at its phi)."""
        return self.legs[i].disc_image(centre, s)

    def cover_holds(self, i: int, links, joins) -> str | None:
        """Why leg i's cover does not carry one root across its links' leg boxes, or None.

        A cover is posture cells over leg boxes (its links: one root in each cell over its box, dg/dk
        signed, g signed at the cell's ends so the root is never there).  Every two links whose leg
        boxes meet need a join (``Join``): link a's root at a point of the meet proven inside both
        cells, where it is then link b's one root too; on the meet (a box, connected) the two roots
        never reach either cell's ends, so they stay equal all over it.  The roots then make one
        continuous function of w over the union of the (closed) leg boxes: no fold (dg/dk signed),
        inside the curvature range, and one continuation of the posture along any path in it.
        """
        if not links:
            return "a cover needs links"
        k_lo, k_hi = self.legs[i].k_range
        dim = self.legs[i].dim
        for n, cell in enumerate(links):
            if cell.kind != CellKind.POSTURE or cell.over is None or cell.tight is None:
                return f"link {n}: not a posture cell with a leg box and a hull"
            if not k_lo <= cell.lo < cell.hi <= k_hi:
                return f"link {n}: the cell leaves the curvature range"
            why = self.cell(i, cell)
            if why:
                return f"link {n}: {why}"
        joined = set()
        for n, join in enumerate(joins):
            if not (0 <= join.a < len(links) and 0 <= join.b < len(links)) or join.a == join.b:
                return f"join {n}: not two links of the cover"
            first, second = links[join.a], links[join.b]
            if len(join.at) != dim or not (_holds_point(first.over, join.at) and _holds_point(second.over, join.at)):
                return f"join {n}: its point is not in both links' leg boxes"
            if not (second.lo <= join.root[0] <= join.root[1] <= second.hi and
                    self.root_at_leg_point(i, first, join.root, join.at)):
                return f"join {n}: link {join.a}'s root at its point is not proven inside both cells"
            joined.add((min(join.a, join.b), max(join.a, join.b)))
        for pair in meeting_pairs([c.over for c in links]):
            if pair not in joined:
                return f"links {pair[0]} and {pair[1]}: their leg boxes meet but they are not joined"
        return None

    def fold_entered(self, i: int, links, fold, entries) -> str | None:
        """Why the cover's root is not proven to enter the fold cell wherever the cover meets its leg box, or None.

        ``fold``: a cell over a leg box where g has one strict sign at both of its ends (so no root
        crosses them there).  Each link whose leg box meets the fold's needs an entry (a ``Join`` with
        b = -1): its root at a point of the meet, inside the fold cell; on the meet that root then stays
        strictly inside the fold cell (it never reaches the cell's ends there).
        """
        k_lo, k_hi = self.legs[i].k_range
        if fold.over is None or not k_lo <= fold.lo < fold.hi <= k_hi or self.cell(i, fold) is not None:
            return "g not proven of strict sign at both ends of the fold cell"
        entered = set()
        for join in entries:
            if join.b != -1 or not 0 <= join.a < len(links):
                return "an entry is not from a link of the cover into the fold cell"
            link = links[join.a]
            if len(join.at) != self.legs[i].dim or not (_holds_point(link.over, join.at) and
                                                        _holds_point(fold.over, join.at)):
                return f"entry from link {join.a}: its point is not in both leg boxes"
            if not (fold.lo <= join.root[0] <= join.root[1] <= fold.hi and
                    self.root_at_leg_point(i, link, join.root, join.at)):
                return f"entry from link {join.a}: the link's root is not proven inside the fold cell there"
            entered.add(join.a)
        for n, c in enumerate(links):
            if _boxes_meet(c.over, fold.over) and n not in entered:
                return f"link {n} meets the fold's leg box without an entry"
        return None

    def clipped_image(self, i: int, tile: Box, disc) -> tuple[tuple[arb, arb], ...] | None:
        """Leg i's coordinates over the tile's poses inside the disc (whose image is ``disc``): both enclose them.

        As exact ends (lower, upper) per coordinate: a ball of the intersection would round its radius up.
        """
        out = []
        for v, d in zip(self.image(i, tile), disc):
            lo, hi = max(v.lower(), d.lower()), min(v.upper(), d.upper())
            if lo > hi:
                return None
            out.append((lo, hi))
        return tuple(out)

    @staticmethod
    def cover_covers(links, ends) -> bool:
        """The box of w with these ends (lo, hi per coordinate; doubles or exact balls) lies inside the union of
        the links' leg boxes."""
        box = tuple((lower(arb(a)), upper(arb(b))) for a, b in ends)
        return bool(links) and len(box) == len(links[0].over.lo) and \
            union_holds([c.over for c in links_meeting(links, box)], box)

    def cover_hull_holds(self, i: int, links, ends, hull) -> bool:
        """The hull holds the cover's root at every w of the box ``ends`` (exact ends, inside the cover): over
        the part of each link's leg box it meets, g has signs -s and +s at the ends of the hull's part inside
        the link's cell (s the link's), so the link's root there lies in that part; or that part holds the
        link's own hull (``tight``, proven with the posture cell over its whole leg box), so nothing more is
        needed."""
        if not self.cover_covers(links, ends):
            return False
        if hull is None:
            return True
        leg = self.legs[i]
        for c in links_meeting(links, tuple((lower(arb(a)), upper(arb(b))) for a, b in ends)):
            # the root there lies in the link's cell: the hull's part inside it must hold it (links of
            # neighbouring strips have cells of different ends)
            k_lo, k_hi = max(hull[0], c.lo), min(hull[1], c.hi)
            if k_lo > k_hi:
                return False
            t_lo, t_hi = c.tight or (c.lo, c.hi)
            if c.kind == CellKind.POSTURE and k_lo <= t_lo and t_hi <= k_hi and self.cell(i, c) is None:
                continue         # the link's own hull (proven over all of its leg box) lies in the hull's part
            part = link_part(ends, c)
            centre = tuple(float(v.mid()) for v in part)
            if leg.sign_at(part, centre, k_lo) != -c.sign or leg.sign_at(part, centre, k_hi) != c.sign:
                return False
        return True

    def root_at_leg_point(self, i: int, cell, interval, w) -> bool:
        """The interval (inside the posture cell) holds leg i's root at the exact leg point w."""
        return self._root_in(i, cell, interval, tuple(arb(v) for v in w), tuple(w))

    def disc_tile_sign(self, covers, tile: Box, centre, images, hulls) -> int:
        """det J's proven sign over the tile's poses inside the disc whose images are ``images``, along the
        covers' roots, ``hulls[i]`` = (hull, root): leg i's root over those poses and at the reference pose
        (0: not proven).

        The tile's image is clipped to the disc's (the poses that matter are in both); det J is expanded
        about the tile's pose nearest the centre (inside the disc: the tile meets it), so every segment
        the centred forms integrate along stays in the tile and the disc.
        """
        if self.pose_only:
            return self.pose_det_sign(tile)
        ref = tuple(min(max(c, lo), hi) for c, lo, hi in zip(centre, tile.lo, tile.hi))
        return self._tile_sign(covers, tile, ref, [self.clipped_image(i, tile, d) for i, d in enumerate(images)],
                               hulls)

    def box_tile_sign(self, covers, tile: Box, hulls=None) -> int:
        """det J's proven sign over a pose box whose image in each leg's coordinates lies inside its cover
        (0: not proven); where det J follows the postures, along the covers' roots with ``hulls`` as in
        ``disc_tile_sign``, expanded about the tile's middle."""
        if not self.pose_only:
            return self._tile_sign(covers, tile, tuple(midpoint(a, b) for a, b in zip(tile.lo, tile.hi)),
                                   [self._image_ends(i, tile) for i in range(3)], hulls)
        got = self.pose_det_sign(tile)        # first: near a type II wall it is det J that is not yet proven
        return got if got and all(self.cover_covers(c, self._image_ends(i, tile)) for i, c in enumerate(covers)) else 0

    def _image_ends(self, i: int, box: Box) -> tuple:
        """Leg i's coordinates over the pose box as exact ends (lower, upper) per coordinate."""
        return tuple((v.lower(), v.upper()) for v in self.image(i, box))

    def _tile_sign(self, covers, tile: Box, ref, ends, hulls) -> int:
        """det J's sign over the tile along the covers' roots, the roots over the w boxes ``ends`` (exact ends)
        held by ``hulls[i][0]`` and at the reference pose (in the tile) by ``hulls[i][1]``."""
        if hulls is None or len(hulls) != 3:
            return 0
        X = tile.balls()
        deltas = tuple(x - r for x, r in zip(X, ref))
        branches = []
        for i, (links, box, proposal) in enumerate(zip(covers, ends, hulls)):
            if proposal is None or box is None:
                return 0
            hull, root = proposal
            if not self.cover_hull_holds(i, links, box, hull) or not hull[0] <= root[0] <= root[1] <= hull[1]:
                return 0
            kc = self.cover_root_at(i, links, root, ref)
            if kc is None:
                return 0
            branches.append(branch(self.legs[i], X, ref, deltas, hull, kc))
        return sign(det_range(tuple(branches), deltas)[0])

    def segment_in_covers(self, covers, centre, pose, pieces: int, legs=(0, 1, 2), fold=None) -> bool:
        """Every pose of the segment from the centre to ``pose`` has the coordinates of each leg of ``legs``
        inside its cover: the segment cut at j / pieces (exact rationals), each piece's bounding box rounded
        outwards and enclosed.

        ``fold = (leg, cell)``: that leg's pieces are first inside its cover and from some piece on (the
        last at least) inside the fold cell's leg box, never back: its root is the cover's up to there,
        then trapped in the fold cell (``fold_entered``) to the end.
        """
        if not 1 <= pieces <= 100_000:
            return False
        c = [Fraction(v) for v in centre]
        d = [Fraction(p) - v for p, v in zip(pose, c)]
        at = [[c[a] + Fraction(j, pieces) * d[a] for a in range(3)] for j in range(pieces + 1)]
        boxes = [Box(tuple(_down(min(a, b)) for a, b in zip(p0, p1)), tuple(_up(max(a, b)) for a, b in zip(p0, p1)))
                 for p0, p1 in zip(at, at[1:])]
        for i in legs:
            inside = len(boxes)
            if fold is not None and fold[0] == i:
                while inside and self.image_inside(i, boxes[inside - 1], fold[1].over):
                    inside -= 1
                if inside == len(boxes):
                    return False
            if not all(self.cover_covers(covers[i], self._image_ends(i, box)) for box in boxes[:inside]):
                return False
        return True

    def sign_proof(self, proof: SignProof, box: Box | None = None) -> str | None:
        """Why the proof does not prove det J's sign over its box, or None (decided once per proof).

        ``box``: the box at the proof's path, if the caller has it (else it is cut from X0 again).
        Remembered by the proof object, not its value as the cells are (``cell``): a map has about 27
        distinct proofs a leaf on 3-FPR, and hashing each by value made its verify 5 % slower.
        """
        key = id(proof)
        cached = self._proofs.get(key)
        if cached is not None and cached[0] is proof:
            return cached[1]
        with precision(proof.precision):
            why = self._sign_proof(proof, box if box is not None and box.path == proof.path else None)
        if len(self._proofs) > 500_000:
            self._proofs.clear()
        self._proofs[key] = (proof, why)        # the proof is kept alive, so its id stays its own
        return why

    def _sign_proof(self, proof: SignProof, box: Box | None) -> str | None:
        if proof.sign not in (1, -1):
            return "a sign proof needs a sign"
        box = box or self.box(proof.path)
        if proof.form not in ("", "expanded") or (proof.form and not self.pose_only):
            return f"unknown form {proof.form!r} of a sign proof"
        paths = [p.path for p in proof.pieces]
        if not paths or any(not set(p) <= set("abcABC") for p in paths):
            return "a cover piece has a bad path"
        if sum((Fraction(1, 2 ** len(p)) for p in paths), Fraction(0)) != 1 or len(set(paths)) != len(paths) or any(
                b.startswith(a) for a in paths for b in paths if a != b):
            return "the cover pieces do not tile the proof's box"
        if self.pose_only:
            if proof.cells is not None:
                return "det J ignores the postures: its proof names none"
        else:
            if proof.cells is None or len(proof.cells) != 3:
                return "a sign proof of det J along the postures names three posture cells"
            # the postures' proofs must hold over the whole box of the claim, not only over a leaf
            for i, cell in enumerate(proof.cells):
                if cell.kind != CellKind.POSTURE or cell.over is None:
                    return "the sign proof's postures are not proven posture cells"
                if not self.image_inside(i, box, cell.over):
                    return f"the box's image is not inside the leg box of posture {i + 1}"
                why = self.cell(i, cell, pose_frame=True)
                if why:
                    return f"posture {i + 1}: {why}"
        for piece in proof.pieces:
            sub = box_from_path(box, piece.path, self.ratio) if piece.path else box
            if self.pose_only:
                proven = self.pose_det_proves(sub, proof.sign, proof.form == "expanded")
            else:
                if piece.hulls is None or len(piece.hulls) != 3 or piece.roots is None or len(piece.roots) != 3:
                    return "a cover piece without root hulls"
                proven = self.det_sign(proof.cells, piece.hulls, piece.roots, sub) == proof.sign
            if not proven:
                return f"det J not proven of sign {proof.sign:+d} on cover piece {piece.path!r}"
        return None
