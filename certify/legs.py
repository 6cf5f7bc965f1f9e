"""Leg postures over a box of poses, proven: the curvature range cut into cells.

For one leg and one pose box ``X`` the curvature range ``[k_min, k_max]`` is
partitioned into cells, each with a proof over all of ``X``:

``free``
    ``g(X x K)`` excludes 0: no posture there, for any pose of the box.
``posture``
    ``dg/dk`` keeps one sign on ``X x K`` (so ``g`` is strictly monotone in
    ``k`` for every pose: at most one root, and no type I singularity of it)
    and ``g(X, k_lo)``, ``g(X, k_hi)`` have strict opposite signs (so exactly
    one root, for every pose).  This is the existence-and-uniqueness
    conclusion of an interval Newton test, obtained directly.  A tighter
    sub-interval ``tight`` holding the root for every pose comes from
    interval Newton steps and is checked by the same sign test.
``fold``
    A type I singularity is proven inside: ``g(X, k_lo)`` and ``g(X, k_hi)``
    exclude 0, and at two exact poses ``P1, P2`` of ``X`` the numbers of roots
    in the cell (each counted rigorously) differ.  Along the segment from P1
    to P2 (inside the convex box) no root can leave through the cell's ends,
    so if ``dg/dk`` never vanished at a root, the implicit function theorem
    would carry every root across the segment and the counts would agree:
    some pose of ``X`` therefore has a double root, ``k_i = 0``.
``limit``
    ``dg/dk`` keeps its sign on the cell, which touches a curvature limit,
    and the root is proven inside the cell at one exact pose of ``X`` and
    absent at another: the posture crosses its curvature limit inside ``X``
    (not a singularity, a workspace boundary).
``unresolved``
    Nothing proven yet.

Floats (the Chebyshev root finder at the box centre) only choose where to
cut; every cell's kind is an Arb proof.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from flint import arb
from pcr_certify.symbolic import _generated
from pcr_certify.symbolic.numeric import NUMPY, SCALAR, leg_function
from pcr_certify.symbolic.postures import roots_and_critical_points
from pcr_certify.symbolic.robot import Leg

from .data import Cell, CellKind
from .enclosure import LegEnclosures
from .interval import ball, lower, midpoint, sign, upper

FREE, POSTURE, FOLD, LIMIT, UNRESOLVED = CellKind



@dataclass
class BoxContext:
    """A box's balls, centre and offsets, computed once and shared by every evaluation."""

    X: tuple[arb, arb, arb]
    centre: tuple[float, float, float]
    deltas: tuple[arb, arb, arb]
    widths: tuple[float, float, float]

    @classmethod
    def of(cls, box) -> "BoxContext":
        X = box.balls()
        c = box.centre
        return cls(X, c, tuple(x - ci for x, ci in zip(X, c)), box.widths)

    @classmethod
    def point(cls, pose) -> "BoxContext":
        X = tuple(arb(v) for v in pose)
        return cls(X, tuple(pose), (arb(0), arb(0), arb(0)), (0.0, 0.0, 0.0))


class LegSolver:
    """Proves the cells of one leg over boxes; holds the leg as balls."""

    def __init__(self, leg: Leg, k_resolution: float = 2.0**-24):
        self.leg = leg
        self.enc = LegEnclosures(leg)
        self.k_lo, self.k_hi = leg.k_range
        self.k_min_width = (self.k_hi - self.k_lo) * k_resolution
        self._g_scalar = leg_function(leg.word, "closure_gradient")
        self._params = leg.parameters()
        p, q = getattr(_generated, f"{leg.word}_FACTOR")
        self._factor = p / q

    # -- the cells over a box ----------------------------------------------
    def initial(self) -> list[Cell]:
        return [Cell(self.k_lo, self.k_hi, UNRESOLVED)]

    def analyse(self, ctx: BoxContext, cells: list[Cell], hints: list | None = None,
                thorough: bool = False) -> list[Cell]:
        """Re-prove what the parent could not: proven cells carry over (a sub-box of a proof is proven).

        The proven neighbours of an open cell also fix the sign of g at its two
        ends, over the whole box, without another enclosure.
        """
        out: list[Cell] = []
        for i, cell in enumerate(cells):
            if cell.proven:
                out.append(cell)
                continue
            known = (_end_sign(cells[i - 1], "hi") if i > 0 else 0,
                     _end_sign(cells[i + 1], "lo") if i + 1 < len(cells) else 0)
            out.extend(self._isolate(ctx, cell.lo, cell.hi, hints, known, thorough))
        return _merge_unresolved(out)

    def _isolate(self, ctx: BoxContext, a: float, b: float, hints, known=(0, 0), thorough=False) -> list[Cell]:
        """Cells for [a, b] over the box: the whole range first, then cuts where it is not decided.

        The effort is bounded: an open core inherited from the parent (most
        often a fold's neighbourhood, which only smaller boxes resolve) gets a
        few cuts; the whole range of a first look more; the finest boxes, the
        last chance, the most.
        """
        wide = b - a > (self.k_hi - self.k_lo) / 8
        budget = 48 if thorough else (24 if wide else 6)
        features = None if wide or thorough else []
        end_signs = {a: known[0], b: known[1]}
        stack, out = [(a, b)], []
        while stack:
            lo, hi = stack.pop()
            budget -= 1
            verdict, data = (self.classify(ctx, lo, hi, hints, (end_signs.get(lo, 0), end_signs.get(hi, 0)),
                                           thorough) if budget >= 0 else (UNRESOLVED, None))
            if verdict == FREE:
                end_signs.setdefault(lo, data)
                end_signs.setdefault(hi, data)
            elif verdict == POSTURE:
                end_signs.setdefault(lo, -data)
                end_signs.setdefault(hi, data)
            if verdict != "split":
                out.append((lo, hi, verdict, data))
                continue
            if features is None:
                features = self._centre_features(ctx, a, b)
            c, sc = self._good_cut(ctx, lo, hi, features)
            if sc:
                end_signs[c] = sc
            stack.append((c, hi))
            stack.append((lo, c))
        # Monotone pieces whose end signs were unknown when looked at: neighbours proven since
        # may fix them, and a run of them with one sign of dg/dk is monotone as a whole.
        cells = []
        for c in _merge_unresolved([Cell(lo, hi, UNRESOLVED, sign=data or 0) if verdict == UNRESOLVED
                                    else (lo, hi, verdict, data) for lo, hi, verdict, data in out]):
            if isinstance(c, tuple):
                cells.append(self._cell(ctx, *c))
                continue
            sa, sb = end_signs.get(c.lo, 0), end_signs.get(c.hi, 0)
            if c.sign and sa and sb:
                cells.append(self._cell(ctx, c.lo, c.hi, *((POSTURE, c.sign) if sa != sb else (FREE, sa))))
            else:
                cells.append(c)
        return cells

    def _cell(self, ctx, lo, hi, verdict, data) -> Cell:
        if verdict == POSTURE:
            return self._posture(ctx, lo, hi, data)
        if verdict == FREE:
            return Cell(lo, hi, FREE, sign=data)
        return Cell(lo, hi, UNRESOLVED, sign=data or 0)

    def classify(self, ctx: BoxContext, a: float, b: float, hints=None, known=(0, 0), thorough=False):
        """One cell's verdict over the box: free, posture, split (worth cutting k) or unresolved.

        ``known`` are signs of g at the ends already proven over the box (0: not known).
        """
        enc = self.enc
        kc = midpoint(a, b) if b > a else a
        e = enc.over(ctx.X, ctx.centre, ctx.deltas, ball(a, b), kc)
        sg = sign(e.g)
        if sg:
            return FREE, sg
        grad = e.natural
        s = sign(e.partial(3))
        if s:
            sa = known[0] or sign(enc.closure_at_k(ctx.X, ctx.centre, ctx.deltas, a))
            sb = known[1] or sign(enc.closure_at_k(ctx.X, ctx.centre, ctx.deltas, b))
            if sa and sb:
                return (POSTURE, s) if sa != sb else (FREE, sa)
            if hints is not None:
                hints.append(tuple(abs(float(g.mid())) + float(g.rad()) for g in grad[1:4]))
            return UNRESOLVED, s      # a root crosses an end of the cell inside the box
        # Cutting k helps only while k, not the pose, makes both dg/dk straddle 0 and g's
        # enclosure wide; near a genuine critical point g varies like w_k^2, so cuts stop paying.
        krow = e.k_row()
        wk = b - a
        gk_from_k = krow[3].abs_upper() * wk
        gk_from_pose = sum(r.abs_upper() * w for r, w in zip(krow[:3], ctx.widths))
        g_from_k = grad[4].abs_upper() * wk
        g_from_pose = sum(r.abs_upper() * w for r, w in zip(grad[1:4], ctx.widths))
        if hints is not None:
            hints.append(tuple(float(r.abs_upper()) * w for r, w in zip(krow[:3], ctx.widths)))
        worth = gk_from_k >= gk_from_pose / 2 and (thorough or g_from_k >= g_from_pose / 2)
        if wk > self.k_min_width and worth:
            return "split", None
        return UNRESOLVED, None

    def _centre_features(self, ctx: BoxContext, a: float, b: float) -> list[float]:
        """Float roots and critical points of g at the box centre in [a, b] (steering only)."""
        if b - a <= self.k_min_width:
            return []
        try:
            roots, critical = roots_and_critical_points(self.leg, ctx.centre, (a, b))
            return sorted(set(roots) | set(critical))
        except (ValueError, FloatingPointError, ZeroDivisionError, np.linalg.LinAlgError):
            return []

    def _good_cut(self, ctx: BoxContext, lo: float, hi: float, features: list[float]) -> float:
        """A cut in (lo, hi) where g is proven nonzero over the whole box, if one is quickly found.

        A cut crossed by a root somewhere in the box leaves both halves
        undecidable, so candidates are tried (between the centre's roots and
        critical points first, then at fixed fractions) and the first one with
        g(X, cut) of strict sign is taken.  Floats choose; Arb checks.
        """
        inner = [f for f in features if lo < f < hi]
        pts = [lo, *inner, hi]
        candidates = [0.5 * (p + q) for p, q in zip(pts[:-1], pts[1:]) if q - p > 0.1 * (hi - lo)]
        candidates += [lo + t * (hi - lo) for t in (0.5, 0.3, 0.7)]
        for c in candidates:
            if lo < c < hi:
                sc = sign(self.enc.closure_at_k(ctx.X, ctx.centre, ctx.deltas, c))
                if sc:
                    return c, sc
        return midpoint(lo, hi), 0

    def _posture(self, ctx: BoxContext, a: float, b: float, s: int) -> Cell:
        """A proven posture cell, with a tight hull of its root over the box."""
        return self.tighten(ctx, Cell(a, b, POSTURE, sign=s, tight=(a, b)))

    def tighten(self, ctx: BoxContext, cell: Cell, steps: int = 2) -> Cell:
        """The posture cell with ``tight`` contracted towards the hull of its root over this box.

        While g at the midpoint m of T has a proven sign, the root range lies
        on one side: keep that half.  Once m falls inside it, interval Newton:
        for every pose p the root r(p) = m - g(p, m) / g_k(p, xi) for some xi
        in T, so T & N(T), N(T) = m - g(X, m) / g_k(X x T), still holds every
        root.  Where g_k's enclosure is not sign-definite, each end is pulled
        in by bisection against m instead.
        """
        enc, s = self.enc, cell.sign
        at = lambda k: sign(enc.closure_at_k(ctx.X, ctx.centre, ctx.deltas, k))  # noqa: E731
        lo, hi = cell.tight
        for _ in range(20):
            m = midpoint(lo, hi)
            gm = enc.closure_at_k(ctx.X, ctx.centre, ctx.deltas, m)
            sm = sign(gm)
            if sm:                              # the kept half's new end has a proven sign
                lo, hi = (lo, m) if sm == s else (m, hi)
                continue
            gk = enc.gradient(*ctx.X, ball(lo, hi))[4]
            if not sign(gk):
                gk = enc.over(ctx.X, ctx.centre, ctx.deltas, ball(lo, hi), m).partial(3)
            if not sign(gk):
                return replace(cell, tight=self._pull_ends(ctx, lo, m, hi, s))
            N = arb(m) - gm / gk
            new_lo, new_hi = max(lo, lower(N)), min(hi, upper(N))
            if new_lo > new_hi:
                break
            # Newton's hull holds every root, but its ends are not yet signed: pad a
            # little and prove them, so the hull can be re-checked on its own
            pad = 1e-2 * (new_hi - new_lo) + 4 * math.ulp(max(abs(new_lo), abs(new_hi), 1.0))
            t_lo, t_hi = max(lo, new_lo - pad), min(hi, new_hi + pad)
            if not ((t_lo == lo or at(t_lo) == -s) and (t_hi == hi or at(t_hi) == s)):
                break
            contraction = (t_hi - t_lo) / (hi - lo) if hi > lo else 1.0
            lo, hi = t_lo, t_hi
            steps -= 1
            if steps <= 0 or contraction > 0.5:
                break
        return replace(cell, tight=(lo, hi))

    def _pull_ends(self, ctx: BoxContext, lo: float, inside: float, hi: float, s: int, steps: int = 6):
        """Shrink [lo, hi] around the root range over the box, which covers ``inside``.

        g has sign -s at lo and +s at hi over the whole box; each end moves
        inward by bisection against ``inside`` while the new point keeps its
        proven sign.
        """
        at = lambda k: sign(self.enc.closure_at_k(ctx.X, ctx.centre, ctx.deltas, k))  # noqa: E731
        a, b = lo, inside
        for _ in range(steps):
            m = midpoint(a, b)
            a, b = (m, b) if at(m) == -s else (a, m)
        c, d = inside, hi
        for _ in range(steps):
            m = midpoint(c, d)
            c, d = (c, m) if at(m) == s else (m, d)
        return a, d

    # -- points -------------------------------------------------------------
    def float_root(self, pose, lo: float, hi: float) -> float:
        """Safeguarded Newton on floats for the unique root in [lo, hi] (steering only)."""
        g = lambda k: self._g_scalar(SCALAR, *pose, k, *self._params)  # noqa: E731
        glo = g(lo)[0]
        k = 0.5 * (lo + hi)
        a, b = lo, hi
        for _ in range(60):
            val, *_, dk = g(k)
            if val == 0:
                return k
            if (val > 0) == (glo > 0):
                a = k
            else:
                b = k
            step = k - val / dk if dk else 0.5 * (a + b)
            k_new = step if a < step < b else 0.5 * (a + b)
            if abs(k_new - k) <= 2e-16 * max(1.0, abs(k)):
                return k_new
            k = k_new
        return k

    def float_row(self, pose, k: float) -> list[float]:
        """The leg's row of J at one pose and curvature, in floats (steering only)."""
        g = self._g_scalar(SCALAR, *pose, k, *self._params)
        return [self._factor * g[1], self._factor * g[2], self._factor * g[3]]

    def root_at(self, pose, cell: Cell) -> arb:
        """A tight ball holding the posture's root at one exact pose of the cell's box."""
        lo, hi = cell.tight or (cell.lo, cell.hi)
        r = self.float_root(pose, lo, hi)
        P = tuple(arb(v) for v in pose)
        for delta in (1e-13, 1e-10, 1e-7):
            d = delta * max(1.0, abs(r))
            a, b = max(lo, r - d), min(hi, r + d)
            sa, sb = sign(self.enc.g(*P, arb(a))), sign(self.enc.g(*P, arb(b)))
            if sa and sb and sa != sb:
                return ball(a, b)
        # no tiny bracket holds: the parameters' tolerances spread the root. Contract the cell's
        # hull at this pose instead (bisection and interval Newton over the parameter balls).
        at_pose = self.tighten(BoxContext.point(pose), replace(cell, tight=(lo, hi)), steps=8)
        return ball(*at_pose.tight)   # still true: the cell's proof covers this pose

    def count_at(self, pose, a: float, b: float, budget: int = 256) -> int | None:
        """The number of roots in [a, b] at one exact pose, proven; None if not settled."""
        ctx = BoxContext.point(pose)
        stack, count = [(a, b)], 0
        while stack:
            budget -= 1
            if budget < 0:
                return None
            lo, hi = stack.pop()
            verdict, _ = self.classify(ctx, lo, hi)
            if verdict == FREE:
                continue
            if verdict == POSTURE:
                count += 1
                continue
            if hi - lo <= self.k_min_width * 2.0**-16:
                return None
            m = midpoint(lo, hi)
            stack += [(lo, m), (m, hi)]
        return count

    # -- presence proofs, at the finest boxes -------------------------------
    def prove_presence(self, ctx: BoxContext, box, cells: list[Cell]) -> list[Cell]:
        """Try to turn unresolved cells into proven folds (type I) or limit crossings."""
        out = []
        for i, cell in enumerate(cells):
            if cell.kind != UNRESOLVED:
                out.append(cell)
                continue
            known = (_end_sign(cells[i - 1], "hi") if i > 0 else 0,
                     _end_sign(cells[i + 1], "lo") if i + 1 < len(cells) else 0)
            out.append(self._fold(ctx, box, cell, known) or self._limit(ctx, box, cell, known) or cell)
        return out

    def _fold(self, ctx, box, cell: Cell, known=(0, 0)) -> Cell | None:
        ends = [known[0] or sign(self.enc.closure_at_k(ctx.X, ctx.centre, ctx.deltas, cell.lo)),
                known[1] or sign(self.enc.closure_at_k(ctx.X, ctx.centre, ctx.deltas, cell.hi))]
        if not all(ends):
            return None
        points = [box.centre, *box.corners()]
        predicted = dict(zip(points, self._predicted_counts(points, cell.lo, cell.hi)))
        # try the pairs the floats predict to differ, most different first
        pairs = sorted(((p, q) for p in predicted for q in predicted if predicted[p] < predicted[q]),
                       key=lambda pq: predicted[pq[0]] - predicted[pq[1]])
        for p, q in pairs[:4]:
            n_p, n_q = self.count_at(p, cell.lo, cell.hi), self.count_at(q, cell.lo, cell.hi)
            if n_p is not None and n_q is not None and n_p != n_q:
                return replace(cell, kind=FOLD, witness=((p, n_p), (q, n_q)))
        return None

    def _predicted_counts(self, points, lo: float, hi: float, samples: int = 65) -> list[int]:
        """Sign changes of g on a k grid, at each point: a float guess of the root count."""
        pts = np.asarray(points, dtype=float)
        ks = np.linspace(lo, hi, samples)
        g = leg_function(self.leg.word, "closure")(NUMPY, pts[:, 0:1], pts[:, 1:2], pts[:, 2:3], ks[None, :],
                                                   *self._params)
        g = np.broadcast_to(g, (len(points), samples))
        return [int(np.count_nonzero(np.sign(row[:-1]) * np.sign(row[1:]) < 0)) for row in g]

    def _limit(self, ctx, box, cell: Cell, known=(0, 0)) -> Cell | None:
        """A monotone cell at a curvature limit whose root enters the range inside the box."""
        at_lo, at_hi = cell.lo == self.k_lo, cell.hi == self.k_hi
        if not cell.sign or at_lo == at_hi:
            return None
        inner, inner_known = (cell.hi, known[1]) if at_lo else (cell.lo, known[0])
        if not (inner_known or sign(self.enc.closure_at_k(ctx.X, ctx.centre, ctx.deltas, inner))):
            return None
        found = {}
        for p in [box.centre, *box.corners()]:
            n = self.count_at(p, cell.lo, cell.hi, budget=8)
            if n is not None:
                found.setdefault(n, p)
            if 0 in found and 1 in found:
                return replace(cell, kind=LIMIT, witness=((found[0], 0), (found[1], 1)))
        return None


def _end_sign(cell: Cell, side: str) -> int:
    """The proven sign of g at one end of a proven cell, over its whole box (0 if none)."""
    if cell.kind == FREE:
        return cell.sign
    if cell.kind == POSTURE:   # g runs from -s to +s across the root
        return cell.sign if side == "hi" else -cell.sign
    return 0


def _merge_unresolved(cells: list) -> list:
    """Adjacent unresolved cells become one (their outer ends are the proven neighbours')."""
    out: list = []
    for c in cells:
        if out and isinstance(c, Cell) and isinstance(out[-1], Cell) and c.kind == UNRESOLVED \
                and out[-1].kind == UNRESOLVED:
            prev = out[-1]
            out[-1] = Cell(prev.lo, c.hi, UNRESOLVED, sign=prev.sign if prev.sign == c.sign else 0)
        else:
            out.append(c)
    return out
