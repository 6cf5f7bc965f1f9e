"""Leg postures, proven in the leg's own coordinates: the curvature range cut into cells.

A leg sees the platform pose only through one or two coordinates of its own,
``w(x, y, phi)`` (``pcr_certify.symbolic.model``: for 3-RFR the squared chord
``|B - a|^2``, for 3-FRR the platform point in the link's frame, ...), and its
closure is ``g(pose, k) = g~(w(pose), k)`` identically.  So the cells of its
curvature range are proven over a box ``W`` of those coordinates, once, and
hold for every pose box whose image lies in ``W``: the :class:`LegAtlas`
keeps leg boxes on a grid and certifies each the first time a pose box needs
it.  Over ``W x K`` a cell is

``free``
    ``g~(W x K)`` excludes 0: no posture there.
``posture``
    ``dg~/dk`` keeps one sign on ``W x K`` (``g~`` strictly monotone in ``k``
    for every ``w``: at most one root, no type I singularity) and
    ``g~(W, k_lo)``, ``g~(W, k_hi)`` have strict opposite signs (exactly one
    root, for every ``w``).  ``tight`` is a sub-interval whose ends have those
    signs too.
``unresolved``
    Nothing proven.  At the finest pose boxes an unresolved cell whose ends
    are signed may still be proven a ``fold`` (two poses of the box with
    different root counts in it: the roots cannot leave through the signed
    ends, so some pose in between has a double root, ``k_i = 0``, a type I
    singularity) or a ``limit`` (a monotone cell at the end of the curvature
    range holding the root at one pose and not at another: the posture
    crosses the curvature limit, a workspace boundary, not a singularity).

Floats (the closure sampled at the box centre) only choose where to cut the
curvature range; every cell's kind is an Arb proof over the leg box.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from dataclasses import dataclass, replace
from itertools import product

import numpy as np
from flint import arb
from flint import ctx as flint_ctx  # Arb's working precision (the name ctx is a leg box's here)
from pcr_certify.symbolic.frames import is_pose_frame
from pcr_certify.symbolic.numeric import NUMPY, SCALAR
from pcr_certify.symbolic.robot import Leg

from .box import Box
from .data import Cell, CellKind, LegBox, RootCount, end_sign
from .interval import ball, lower, midpoint, sign, upper
from .kernel import LegEnclosures

__all__ = ["WBox", "LegEvaluator", "LegCertifier", "LegAtlas", "merge_unresolved"]

FREE, POSTURE, FOLD, LIMIT, UNRESOLVED = (CellKind.FREE, CellKind.POSTURE, CellKind.FOLD, CellKind.LIMIT,
                                          CellKind.UNRESOLVED)


@dataclass
class WBox:
    """A box in some coordinates as balls, with its centre and offsets, computed once per box."""

    X: tuple[arb, ...]
    centre: tuple[float, ...]
    deltas: tuple[arb, ...]
    widths: tuple[float, ...]

    @classmethod
    def of(cls, lo, hi) -> "WBox":
        X = tuple(ball(a, b) for a, b in zip(lo, hi))
        c = tuple(midpoint(a, b) if b > a else a for a, b in zip(lo, hi))
        return cls(X, c, tuple(x - v for x, v in zip(X, c)), tuple(b - a for a, b in zip(lo, hi)))

    @classmethod
    def of_box(cls, box: Box) -> "WBox":
        return cls.of(box.lo, box.hi)

    @classmethod
    def of_leg_box(cls, W: LegBox) -> "WBox":
        return cls.of(W.lo, W.hi)

    @classmethod
    def of_balls(cls, values: tuple[arb, ...]) -> "WBox":
        """An image (balls) as the kernel takes it: the balls themselves, centred at their midpoints."""
        centre = tuple(float(v.mid()) for v in values)
        return cls(tuple(values), centre, tuple(v - c for v, c in zip(values, centre)),
                   tuple(2 * float(v.rad()) for v in values))


def outward(values: tuple[arb, ...]) -> LegBox:
    """The smallest box of doubles holding every ball."""
    return LegBox(tuple(lower(v) for v in values), tuple(upper(v) for v in values))


SLACK = 2.0**-20   # of a leg box's width: how far inside it an image must lie to be trusted there

# Arb's enclosure of the same image moves with the precision by far more than rounding (its error
# bounds for sin and cos over a ball are precision-dependent: 1e-9 of the width was seen), so an image
# is only placed in a leg box with room to spare, and the checker (at another precision) agrees.


def contains(W: LegBox, values: tuple[arb, ...]) -> bool:
    """Every ball lies inside the leg box, SLACK of its width clear of the edges (exact comparisons)."""
    for v, lo, hi in zip(values, W.lo, W.hi):
        room = SLACK * (hi - lo)
        if not (float(v.lower()) >= lo + room and float(v.upper()) <= hi - room):
            return False
    return True


class LegEvaluator:
    """One leg's evaluations, through the proof kernel's (so the search decides exactly as the kernel checks)."""

    def __init__(self, leg: Leg, enc: LegEnclosures | None = None):
        self.leg = leg
        self.enc = enc or LegEnclosures(leg)
        self.fns = self.enc.f           # the leg's own coordinates, or the pose frame's (``symbolic.frames``)
        self.dim = self.fns.leg_dim
        self.params = self.enc.params
        self.nominal = leg.parameters()
        self.factor = self.enc.factor

    def g(self, ctx: WBox, a: float, b: float) -> arb:
        """g over W x [a, b] (the kernel's enclosure)."""
        return self.enc.g_range(ctx.X, ctx.centre, a, b)

    def gk(self, ctx: WBox, a: float, b: float) -> arb:
        """dg/dk over W x [a, b] (the kernel's enclosure)."""
        return self.enc.gk_range(ctx.X, ctx.centre, a, b)

    def g_sign(self, ctx: WBox, a: float, b: float) -> int:
        """g's proven sign over W x [a, b] (0: none; the kernel's, natural extension first)."""
        return self.enc.sign_at(ctx.X, ctx.centre, a) if a == b else self.enc.sign_over(ctx.X, ctx.centre, a, b)

    def gk_sign(self, ctx: WBox, a: float, b: float) -> int:
        """dg/dk's proven sign over W x [a, b] (0: none; the kernel's, natural extension first)."""
        return self.enc.gk_sign_over(ctx.X, ctx.centre, a, b)

    def gradient(self, W, a: float, b: float) -> tuple[arb, ...]:
        """(g, dg/dw.., dg/dk) over the balls W x [a, b], natural extension (steering and split heuristics)."""
        return self.enc.natural("gradient", W, a, b)

    def hessian(self, W, a: float, b: float) -> tuple[arb, ...]:
        """g's Hessian over the balls W x [a, b], natural extension, as its upper triangle row by row."""
        return self.enc.natural("hessian", W, a, b)

    def image(self, box) -> tuple[arb, ...]:
        """The kernel's enclosure of w over a pose box."""
        return self.enc.image(box.lo, box.hi)

    def image_at(self, pose) -> tuple[arb, ...]:
        return self.enc.image_at(pose)

    def image_at_floats(self, pose) -> tuple[float, ...]:
        """w at one pose, in floats (steering)."""
        w = self.fns.leg_coordinates(SCALAR, *pose, *self.nominal)
        return w if isinstance(w, tuple) else (w,)

    def image_jacobian_floats(self, pose) -> np.ndarray:
        """dw/d(x, y, phi) at a pose, in floats (steering: which pose axis moves the leg most)."""
        jac = self.fns.leg_coordinates_jacobian(SCALAR, *pose, *self.nominal)
        return np.array(jac[self.dim:], dtype=float).reshape(self.dim, 3)


def _k_row(ev: LegEvaluator, ctx: WBox, a: float, b: float) -> tuple[arb, ...]:
    """d(dg/dk)/d(w.., k) over W x [a, b] (for deciding whether cutting k pays)."""
    h = ev.hessian(ctx.X, a, b)
    n = ev.dim + 1
    return tuple(_hess(h, n, j, n - 1) for j in range(n))


def _hess(h, n: int, i: int, j: int) -> arb:
    """Entry (i, j) of a symmetric n x n Hessian stored as its upper triangle row by row."""
    if i > j:
        i, j = j, i
    return h[i * n - i * (i - 1) // 2 + (j - i)]


@dataclass(frozen=True)
class CentreProfile:
    """g~ sampled at a leg box's centre on a k grid (floats: steering only).

    ``features``: where g~ changes sign (the left end of the grid step) and where its slope does
    (the grid point), sorted: where to cut k.  ``crossing_steps``: the grid steps [k_i, k_i+1]
    over which g~ changes sign; ``turn_steps``: the pairs of steps [k_i-1, k_i+1] over which its slope does,
    so dg~/dk takes both signs there (mean value theorem).  Only values clear of the floats'
    rounding (1e-9 of the largest |g~| sampled) count, so that a sign Arb could prove is not
    declared lost.
    """

    features: tuple[float, ...]
    crossing_steps: tuple[list[float], list[float]]    # (left ends, right ends), both increasing
    turn_steps: tuple[list[float], list[float]]

    @classmethod
    def of(cls, ks: np.ndarray, g: np.ndarray) -> "CentreProfile":
        positive, rising = g > 0, np.diff(g) > 0
        crossing = positive[:-1] != positive[1:]              # per grid step
        turn = rising[:-1] != rising[1:]                      # per inner grid point
        features = sorted(np.concatenate((ks[:-1][crossing], ks[1:-1][turn])).tolist())
        tol = 1e-9 * float(np.max(np.abs(g)))
        clear = np.abs(g) > tol
        steep = np.abs(np.diff(g)) > tol
        crossings = np.flatnonzero(crossing & clear[:-1] & clear[1:])
        turns = np.flatnonzero(turn & steep[:-1] & steep[1:]) + 1
        return cls(tuple(features), (ks[crossings].tolist(), ks[crossings + 1].tolist()),
                   (ks[turns - 1].tolist(), ks[turns + 1].tolist()))

    def crosses(self, lo: float, hi: float) -> bool:
        """g~ at the centre takes both strict signs in [lo, hi]."""
        return _holds_step(self.crossing_steps, lo, hi)

    def turns(self, lo: float, hi: float) -> bool:
        """dg~/dk at the centre takes both strict signs in [lo, hi]."""
        return _holds_step(self.turn_steps, lo, hi)


CentreProfile.EMPTY = CentreProfile((), ([], []), ([], []))


def _holds_step(steps: tuple[list[float], list[float]], lo: float, hi: float) -> bool:
    """Some step [l, r] lies in [lo, hi]: the first to start at or after lo ends first (both ends increase)."""
    lefts, rights = steps
    i = bisect_left(lefts, lo)
    return i < len(lefts) and rights[i] <= hi


class LegCertifier:
    """Proves one leg's cells over boxes of its own coordinates, and counts its roots at poses."""

    def __init__(self, leg: Leg, k_resolution: float = 2.0**-24, enc: LegEnclosures | None = None):
        self.leg = leg
        self.ev = LegEvaluator(leg, enc)
        self.k_lo, self.k_hi = leg.k_range
        self.k_min_width = (self.k_hi - self.k_lo) * k_resolution
        self._pose_scalar = self.ev.fns.closure_gradient
        self._factor = self.ev.fns.factor[0] / self.ev.fns.factor[1]
        self._counts: dict = {}

    # -- g~ at one curvature over a leg box -----------------------------------------------
    def at_k(self, ctx: WBox, k: float) -> arb:
        """g~ over W at one exact curvature (the kernel's enclosure)."""
        return self.ev.g(ctx, k, k)

    def sign_at_k(self, ctx: WBox, k: float) -> int:
        return self.ev.g_sign(ctx, k, k)

    # -- the cells over a leg box ----------------------------------------------------------
    def cells(self, W: LegBox, budget: int = 64) -> tuple[Cell, ...]:
        """The whole curvature range over the leg box W, cut into proven cells (and unresolved ones)."""
        return self.cells_between(W, self.k_lo, self.k_hi, budget)

    def cells_between(self, W: LegBox, lo: float, hi: float, budget: int = 32) -> tuple[Cell, ...]:
        """The curvatures [lo, hi] alone over the leg box W, cut into proven cells (and unresolved ones)."""
        return tuple(self._isolate(WBox.of_leg_box(W), W, lo, hi, (0, 0), budget))

    def refine(self, W: LegBox, cells, budget: int = 48) -> tuple[Cell, ...]:
        """The same cells with the unresolved ones cut further over W (their proven neighbours fix end signs)."""
        ctx = WBox.of_leg_box(W)
        out: list[Cell] = []
        for i, c in enumerate(cells):
            if c.kind != UNRESOLVED:
                out.append(c)
                continue
            known = (self._end_sign(cells[i - 1], "hi") if i > 0 else 0,
                     self._end_sign(cells[i + 1], "lo") if i + 1 < len(cells) else 0)
            out += self._isolate(ctx, W, c.lo, c.hi, known, budget)
        return tuple(merge_unresolved(out))

    def _end_sign(self, cell: Cell, end: str) -> int:
        """A neighbour's proven sign of g at its end, taken as known where it holds over the box being cut:
        not one proven over a pose box when a leg box is cut (it says nothing of the leg box's other points).
        One proven over a leg box holds at every pose whose image lies in it: a pose box cut takes it (the
        kernel proves it again there; 3-RRF over issue 11's box at eps 1/16, home scope: the aspect 39.0 %
        of X0 with 7.3 % undecided touching it, against 37.4 % and 8.7 % when such signs were not taken)."""
        if cell.over is not None and is_pose_frame(cell.over.lo) and not self.ev.enc.pose_frame:
            return 0
        return end_sign(cell, end)

    def _isolate(self, ctx: WBox, W: LegBox, a: float, b: float, known, budget: int) -> list[Cell]:
        """Cells for [a, b] over W: the whole range first, then cuts where it is not decided."""
        end_signs = {a: known[0], b: known[1]}
        profile = corners = None
        stack, out = [(a, b)], []
        while stack:
            lo, hi = stack.pop()
            budget -= 1
            verdict, data = (self.classify(ctx, lo, hi, (end_signs.get(lo, 0), end_signs.get(hi, 0)), profile)
                             if budget >= 0 else (UNRESOLVED, None))
            if verdict == FREE:
                end_signs.setdefault(lo, data)
                end_signs.setdefault(hi, data)
            elif verdict == POSTURE:
                end_signs.setdefault(lo, -data)
                end_signs.setdefault(hi, data)
            if verdict != "split":
                out.append((lo, hi, verdict, data))
                continue
            if profile is None:
                profile = self._centre_profile(ctx, a, b)
                corners = list(product(*zip(_los(ctx), _his(ctx))))
                corners = [corners[0], corners[-1], *corners[1:-1]]     # opposite corners first: they disagree first
            c, sc = self._good_cut(ctx, lo, hi, profile.features, corners)
            if sc:
                end_signs[c] = sc
            stack.append((c, hi))
            stack.append((lo, c))
        # monotone pieces whose end signs were unknown when looked at: neighbours proven since may
        # fix them, and a run of them with one sign of dg/dk is monotone as a whole
        cells = []
        pieces = [Cell(lo, hi, UNRESOLVED, sign=data or 0) if verdict == UNRESOLVED else (lo, hi, verdict, data)
                  for lo, hi, verdict, data in out]
        for c in merge_unresolved(pieces):
            if isinstance(c, tuple):
                cells.append(self._cell(ctx, W, *c))
                continue
            sa, sb = end_signs.get(c.lo, 0), end_signs.get(c.hi, 0)
            if c.sign and sa and sb:
                cell = self._cell(ctx, W, c.lo, c.hi, *((POSTURE, c.sign) if sa != sb else (FREE, sa)))
                cells.append(replace(cell, cuts=c.cuts))     # dg/dk's sign was proven on these pieces
            else:
                cells.append(replace(c, over=W))
        return cells

    def _cell(self, ctx, W, lo, hi, verdict, data) -> Cell:
        if verdict == POSTURE:
            tight = self._tighten(ctx, lo, hi, data, (lo, hi))
            return Cell(lo, hi, POSTURE, sign=data, tight=tight, over=W)
        if verdict == FREE:
            return Cell(lo, hi, FREE, sign=data, over=W)
        return Cell(lo, hi, UNRESOLVED, sign=data or 0, over=W)

    def classify(self, ctx: WBox, a: float, b: float, known=(0, 0), profile: "CentreProfile | None" = None):
        """One cell's verdict over W: free, posture, split (worth cutting k) or unresolved.

        ``known`` are signs of g~ at the ends already proven over W (0: not known).  ``profile``:
        g~ sampled at W's centre; where it changes sign in [a, b] g~ is not tried for a sign over
        the cell, and where its slope does, dg~/dk is not (no enclosure over W can be signed there).
        """
        sg = 0 if profile is not None and profile.crosses(a, b) else self.ev.g_sign(ctx, a, b)
        if sg:
            return FREE, sg
        s = 0 if profile is not None and profile.turns(a, b) else self.ev.gk_sign(ctx, a, b)
        if s:
            sa = known[0] or self.sign_at_k(ctx, a)
            sb = known[1] or self.sign_at_k(ctx, b)
            if sa and sb:
                return (POSTURE, s) if sa != sb else (FREE, sa)
            return UNRESOLVED, s      # a root crosses an end of the cell for some w of the box
        # Cutting k helps only while k, not w, makes dg/dk straddle 0 and g's enclosure wide;
        # near a genuine critical point g varies like w_k^2, so cuts stop paying.
        krow = _k_row(self.ev, ctx, a, b)
        wk = b - a
        gk_from_k = krow[-1].abs_upper() * wk
        gk_from_w = sum((r.abs_upper() * w for r, w in zip(krow[:-1], ctx.widths)), arb(0))
        if wk > self.k_min_width and gk_from_k >= gk_from_w / 2:
            return "split", None
        return UNRESOLVED, None

    def _centre_profile(self, ctx: WBox, a: float, b: float, samples: int = 257) -> "CentreProfile":
        """g~ at the centre of W on a k grid in [a, b] (floats: steering only)."""
        sampled = self._centre_samples(ctx, a, b, samples)
        return CentreProfile.EMPTY if sampled is None else CentreProfile.of(*sampled)

    def _centre_samples(self, ctx: WBox, a: float, b: float, samples: int):
        """(k grid, g~ on it at the centre of W) in [a, b]; None if too narrow or not finite (floats)."""
        if b - a <= self.k_min_width:
            return None
        ks = _k_grid(a, b, samples)
        with np.errstate(all="ignore"):
            g = np.broadcast_to(np.asarray(self.ev.fns.leg_closure(NUMPY, *ctx.centre, ks, *self.ev.nominal),
                                           dtype=float), ks.shape)
        return (ks, g) if np.all(np.isfinite(g)) else None

    def _good_cut(self, ctx: WBox, lo: float, hi: float, features, corners) -> tuple[float, int]:
        """A cut in (lo, hi) where g~ is proven nonzero over all of W, if one is quickly found.

        A cut crossed by a root for some w leaves both halves undecidable, so
        candidates are tried (between the centre's roots and extrema first,
        then at fixed fractions) and the first with a strictly signed g~ wins.
        """
        inner = [f for f in features if lo < f < hi]
        pts = [lo, *inner, hi]
        candidates = [0.5 * (p + q) for p, q in zip(pts[:-1], pts[1:]) if q - p > 0.1 * (hi - lo)]
        candidates += [lo + t * (hi - lo) for t in (0.5, 0.3, 0.7)]
        for c in candidates:
            # a root crossing the cut for some corner of W makes Arb's sign fail there: not tried (on 3-FRP's
            # home search at eps 1/16, 45,522 of 55,990 candidates; none of them was ever signed)
            if lo < c < hi and self._one_sign_at(corners, c):
                sc = self.sign_at_k(ctx, c)
                if sc:
                    return c, sc
        return midpoint(lo, hi), 0

    def _one_sign_at(self, points, k: float) -> bool:
        """Whether floats give g~ one strict sign at every point at curvature k (or are not finite: nothing
        known).  Steering only: where they do not, g~ has a root at k for some point, and no enclosure
        over a box holding them can be signed.  One point at a time, in plain floats (cheaper than
        numpy for so few), stopping at the first that disagrees."""
        f, params = self.ev.fns.leg_closure, self.ev.nominal
        first = None
        for p in points:
            v = f(SCALAR, *p, k, *params)
            s = v > 0
            if v == 0 or not math.isfinite(v) or (first is not None and s != first):
                return not math.isfinite(v)
            first = s
        return True

    # -- root hulls ------------------------------------------------------------------------
    def hull(self, ctx: WBox, cell: Cell, start=None, steps: int = 2) -> tuple[float, float]:
        """A sub-interval of a posture cell holding its root for every w of ``ctx`` (ends signed over it).

        ``start``: a hull over a box holding ``ctx`` (a child box starts from its parent's).
        Where the root is proven monotone in every coordinate over the box, its extremes are the
        roots at two opposite corners: those are found (floats) and bracketed, the ends padded
        until g is proven of the right signs there over the whole box; where it is not, the range of
        its linearisation at the centre is padded the same way; where that fails, interval Newton.
        """
        start = start or cell.tight or (cell.lo, cell.hi)
        found = self._monotone_hull(ctx, cell, start)
        return found if found is not None else self._tighten(ctx, cell.lo, cell.hi, cell.sign, start, steps)

    def _monotone_hull(self, ctx: WBox, cell: Cell, start) -> tuple[float, float] | None:
        s = cell.sign
        grad = self.ev.gradient(ctx.X, *start)
        dirs = [sign(g) for g in grad[1:-1]]            # dk/dw_j = -g_wj / g_k: sign -sign(g_wj) * s
        if not all(dirs):
            return self._linear_hull(ctx, cell, start)
        lo_w = tuple(hi if d * s > 0 else lo for d, (lo, hi) in zip(dirs, zip(_los(ctx), _his(ctx))))
        hi_w = tuple(lo if d * s > 0 else hi for d, (lo, hi) in zip(dirs, zip(_los(ctx), _his(ctx))))
        r_lo, r_hi = self._float_root_w(lo_w, *start), self._float_root_w(hi_w, *start)
        if not (math.isfinite(r_lo) and math.isfinite(r_hi)) or r_lo > r_hi:
            return None
        return self._signed_ends(ctx, cell, start, r_lo, r_hi, abs(float(grad[-1].mid())))

    def _linear_hull(self, ctx: WBox, cell: Cell, start) -> tuple[float, float] | None:
        """Where the root is not proven monotone: its range guessed from its linearisation at the centre
        (floats), r_c +- sum_j |dk/dw_j| h_j, the ends then padded until proven as for a monotone root."""
        r = self._float_root_w(ctx.centre, *start)
        if not math.isfinite(r):
            return None
        v = self.ev.fns.leg_closure_gradient(SCALAR, *ctx.centre, r, *self.ev.nominal)
        if not v[-1]:
            return None
        spread = sum(abs(v[1 + j] / v[-1]) * w / 2 for j, w in enumerate(ctx.widths))
        return self._signed_ends(ctx, cell, start, r - spread, r + spread, abs(v[-1]))

    def _signed_ends(self, ctx: WBox, cell: Cell, start, r_lo: float, r_hi: float, slope: float):
        """The guessed root range [r_lo, r_hi] widened at each end until that end's sign is proven (None if not)."""
        pad = 1e-6 * (r_hi - r_lo) + 8 * math.ulp(max(abs(r_lo), abs(r_hi), 1.0))
        a = self._signed_end(ctx, r_lo, -pad, start[0], cell.lo, -cell.sign, slope)
        b = None if a is None else self._signed_end(ctx, r_hi, pad, start[1], cell.hi, cell.sign, slope)
        return None if b is None else (a, b)

    def _signed_end(self, ctx: WBox, r: float, pad: float, bound: float, cell_end: float, want: int,
                    slope: float, tries: int = 5) -> float | None:
        """The point r + pad (pad's sign says which way; not past ``bound``) where g is proven of sign ``want``
        over ctx, the pad grown until it is: the cell's own end needs no proof.

        g over W at one curvature is the image's true range widened by the enclosure's overestimation,
        so the pad that proves the sign is about that excess over |dg/dk|: each failed try moves the end
        by twice the amount the enclosure passes 0, over the float slope, or 4 times as far, if farther.
        """
        for _ in range(tries):
            e = max(bound, r + pad) if pad < 0 else min(bound, r + pad)
            if e == cell_end:
                return e
            if self.sign_at_k(ctx, e) == want:
                return e
            G = self.at_k(ctx, e)
            if e == bound or not G.is_finite():
                return None
            excess = float(G.upper()) if want < 0 else -float(G.lower())
            step = abs(e - r) + 2 * excess / slope if slope > 0 else 0.0
            pad = math.copysign(max(4 * abs(pad), step), pad)
        return None

    def _float_root_w(self, w, lo: float, hi: float) -> float:
        """Safeguarded Newton on floats for the root of g~(w, .) in [lo, hi] (steering only)."""
        params = self.ev.nominal
        f = self.ev.fns.leg_closure_gradient

        def g(k):
            v = f(SCALAR, *w, k, *params)
            return v[0], v[-1]

        return _safeguarded_newton(g, lo, hi)

    def _tighten(self, ctx: WBox, a: float, b: float, s: int, start, steps: int = 2) -> tuple[float, float]:
        """Contract [lo, hi] (ends of signs -s, +s over ctx) towards the hull of the root over ctx.

        While g~ at the midpoint m has a proven sign, the root range lies on
        one side: keep that half.  Once m falls inside it, interval Newton:
        for every w the root r = m - g~(w, m) / g~_k(w, xi), xi in T, so
        T & N(T) with N(T) = m - g~(W, m) / g~_k(W x T) still holds every root.
        The new ends are padded and their signs proven, so the hull can be
        re-checked on its own.
        """
        lo, hi = start
        if not (lo == a or self.sign_at_k(ctx, lo) == -s) or not (hi == b or self.sign_at_k(ctx, hi) == s):
            lo, hi = a, b
        for _ in range(20):
            m = midpoint(lo, hi)
            if not lo < m < hi:
                break
            sm = self.sign_at_k(ctx, m)
            if sm:
                lo, hi = (lo, m) if sm == s else (m, hi)
                continue
            gm = self.at_k(ctx, m)
            gk = self.ev.gk(ctx, lo, hi)
            if not sign(gk):
                return self._pull_ends(ctx, lo, m, hi, s)
            N = arb(m) - gm / gk
            new_lo, new_hi = max(lo, lower(N)), min(hi, upper(N))
            if new_lo > new_hi:
                break
            pad = 1e-2 * (new_hi - new_lo) + 4 * math.ulp(max(abs(new_lo), abs(new_hi), 1.0))
            t_lo, t_hi = max(lo, new_lo - pad), min(hi, new_hi + pad)
            if not ((t_lo == lo or self.sign_at_k(ctx, t_lo) == -s) and (t_hi == hi or self.sign_at_k(ctx, t_hi) == s)):
                break
            contraction = (t_hi - t_lo) / (hi - lo) if hi > lo else 1.0
            lo, hi = t_lo, t_hi
            steps -= 1
            if steps <= 0 or contraction > 0.5:
                break
        return lo, hi

    def _pull_ends(self, ctx: WBox, lo: float, inside: float, hi: float, s: int, steps: int = 6):
        """Shrink [lo, hi] around the root range over ctx, which covers ``inside``, by bisection of each end."""
        a, b = lo, inside
        for _ in range(steps):
            m = midpoint(a, b)
            a, b = (m, b) if self.sign_at_k(ctx, m) == -s else (a, m)
        c, d = inside, hi
        for _ in range(steps):
            m = midpoint(c, d)
            c, d = (c, m) if self.sign_at_k(ctx, m) == s else (m, d)
        return a, d

    # -- points ----------------------------------------------------------------------------
    def float_root(self, pose, lo: float, hi: float) -> float:
        """Safeguarded Newton on floats for the unique root in [lo, hi] (steering only).

        On g~ at the pose's leg coordinates, which has the pose closure's roots: w is evaluated once, and
        each step then costs half a step on the pose closure (3-FRR: 12 us against 21 us a call, about 6
        calls a root).
        """
        return self._float_root_w(self.ev.image_at_floats(pose), lo, hi)

    def float_rows(self, points: np.ndarray, intervals, centre=None) -> list[np.ndarray]:
        """The leg's row of J at many poses (rows of ``points``) on each posture's root in one of
        ``intervals`` ((lo, hi) pairs), roughly: an (n, 3) array per interval, steering only.

        The root at each pose is the one at ``centre`` (a pose near them all) moved along its gradient,
        kept inside [lo, hi]; its error is of the square of the poses' distance to the centre, and the
        rows' of that times their slope in k, which steering does not see.  (A Newton step from there,
        the rows then evaluated again, cost a third of the float det J's time for the same maps of 3-PRF,
        3-FRP and 3-FPR; 3-RRF's home search at eps 1/32 ended with 2,497 leaves, not 2,488.)  The
        intervals' rows are evaluated in one vectorised call (numpy's cost at 27 poses an interval is
        mostly per operation); each interval's root at the centre is still found on its own.
        """
        n = len(points)
        params = self.ev.nominal
        f = self._pose_scalar
        c = tuple(points.mean(axis=0)) if centre is None else tuple(centre)
        ks = []
        x, y, phi = points[:, 0], points[:, 1], points[:, 2]
        with np.errstate(all="ignore"):
            for lo, hi in intervals:
                kc = self.float_root(c, lo, hi)
                gc = f(SCALAR, *c, kc, *params)
                k = kc - (gc[1] * (x - c[0]) + gc[2] * (y - c[1]) + gc[3] * (phi - c[2])) / gc[4]
                ks.append(np.clip(np.where(np.isfinite(k), k, kc), lo, hi))
            count = len(ks)
            k = np.concatenate(ks)
            v = f(NUMPY, np.tile(x, count), np.tile(y, count), np.tile(phi, count), k, *params)
        rows = self._factor * np.stack([np.broadcast_to(v[j], k.shape) for j in (1, 2, 3)], axis=1)
        return [rows[j * n:(j + 1) * n] for j in range(count)]

    def float_row(self, pose, k: float) -> list[float]:
        """The leg's row of J at one pose and curvature, in floats (steering only)."""
        g = self._pose_scalar(SCALAR, *pose, k, *self.ev.nominal)
        return [self._factor * g[1], self._factor * g[2], self._factor * g[3]]

    def root_at(self, pose, cell: Cell) -> tuple[float, float]:
        """A tight interval holding the posture's root at one exact pose of the cell's boxes (ends signed there)."""
        lo, hi = cell.tight or (cell.lo, cell.hi)
        ctx = WBox.of_balls(self.ev.image_at(pose))
        r = self.float_root(pose, lo, hi)
        for delta in (1e-13, 1e-10, 1e-7):
            d = delta * max(1.0, abs(r))
            a, b = max(lo, r - d), min(hi, r + d)
            if self.sign_at_k(ctx, a) == -cell.sign and self.sign_at_k(ctx, b) == cell.sign:
                return a, b
        # no tiny bracket holds (the parameters' tolerances spread the root): contract the hull at the pose
        return self._tighten(ctx, cell.lo, cell.hi, cell.sign, (lo, hi), steps=8)


    def count_at(self, pose, a: float, b: float, budget: int = 256) -> RootCount | None:
        """The roots in [a, b] at one exact pose, counted by bisection into proven pieces; None if not settled.

        Remembered per pose and interval: the presence proofs of neighbouring boxes ask at their
        shared corners.
        """
        key = (tuple(pose), a, b, budget, flint_ctx.prec)
        if key in self._counts:
            return self._counts[key]
        if len(self._counts) > 200_000:
            self._counts.clear()
        found = self._counts[key] = self._count_at(pose, a, b, budget)
        return found

    def _count_at(self, pose, a: float, b: float, budget: int) -> RootCount | None:
        ctx = WBox.of_balls(self.ev.image_at(pose))
        cuts = [a, *self._count_cuts(ctx, a, b), b]
        stack, count = list(zip(cuts[-2::-1], cuts[:0:-1])), 0
        done: list[tuple[float, float]] = []
        while stack:
            budget -= 1
            if budget < 0:
                return None
            lo, hi = stack.pop()
            verdict, data = self.classify(ctx, lo, hi)
            if verdict == FREE:
                done.append((lo, hi))
                continue
            if verdict == POSTURE:
                count += 1
                done.append((lo, hi))
                continue
            m = midpoint(lo, hi)
            if hi - lo <= self.k_min_width * 2.0**-16 or not lo < m < hi:
                return None
            stack += [(m, hi), (lo, m)]
        cuts = sorted({x for piece in done for x in piece} - {a, b})
        return RootCount(tuple(pose), count, tuple(cuts))

    def _count_cuts(self, ctx: WBox, a: float, b: float, samples: int = 257) -> list[float]:
        """Where to cut [a, b] first to count the roots at one pose (floats: steering only).

        About each turn t of g~ (its extrema on a k grid), g~ ~ g~(t) + g~''(t) (k - t)^2 / 2: a piece
        [t - r, t + r] with r = sqrt(|g~(t) / g~''(t)|) / 2 is proven of one sign by the mean value form
        (its spread there is |g~(t)| / 2), and beyond it g~ is monotone, proven so on pieces that grow
        outwards, up to half way to the next turn.  dg~/dk ~ g~''(t) (k - t) is nearly linear there, which
        its mean value form encloses closely, so a piece may be several times wider than its distance to
        the turn: each is 8 times the last.  (Classify calls a count on the Codac box's full job at
        side/64: 12.3 halving from [a, b], 9.4 with pieces doubling, 5.6 growing 4 times, 5.1 growing 8
        times, 6.3 growing 16 times.)
        """
        sampled = self._centre_samples(ctx, a, b, samples)
        if sampled is None:
            return []
        ks, g = sampled
        rising = np.diff(g) > 0
        at = np.flatnonzero(rising[:-1] != rising[1:]) + 1
        step = ks[1] - ks[0]
        with np.errstate(all="ignore"):
            reach = np.sqrt(np.abs(g[at]) / (np.abs(g[at - 1] - 2 * g[at] + g[at + 1]) / step**2)) / 2
        turns = ks[at].tolist()
        bounds = [a, *(0.5 * (p + q) for p, q in zip(turns, turns[1:])), b]
        cuts = set(bounds[1:-1])
        for t, r, lo, hi in zip(turns, reach.tolist(), bounds, bounds[1:]):
            r = max(r, step) if math.isfinite(r) else step
            d = r
            while t - d > lo or t + d < hi:
                cuts.update(c for c in (t - d, t + d) if lo < c < hi)
                d *= 8
        return sorted(cuts)

    # -- presence proofs, at the finest pose boxes ------------------------------------------
    def prove_presence(self, box: Box, cells: list[Cell]) -> list[Cell]:
        """Unresolved cells with signed ends turned into proven folds (type I) or limit crossings."""
        out = []
        for i, cell in enumerate(cells):
            if cell.kind != UNRESOLVED:
                out.append(cell)
                continue
            ctx = WBox.of_leg_box(cell.over)
            ends = (self._end_sign(cells[i - 1], "hi") if i > 0 else 0) or self.sign_at_k(ctx, cell.lo), \
                (self._end_sign(cells[i + 1], "lo") if i + 1 < len(cells) else 0) or self.sign_at_k(ctx, cell.hi)
            out.append(self._fold(box, cell, ends) or self._limit(box, cell, ctx, ends) or cell)
        return out

    def _fold(self, box: Box, cell: Cell, ends) -> Cell | None:
        if not all(ends):
            return None
        points = [box.centre, *box.corners()]
        predicted = dict(zip(points, self.predicted_counts(points, cell.lo, cell.hi)))
        # the widest predicted gap first; among equal gaps, corners before the centre: a corner is shared by
        # up to eight boxes, and a neighbour along the fold has often counted it already.  (Not "the pair whose
        # counts are remembered": that depends on what this process examined before, and the map must not.)
        centre = points[0]
        pairs = sorted(((p, q) for p in predicted for q in predicted if predicted[p] < predicted[q]),
                       key=lambda pq: (predicted[pq[0]] - predicted[pq[1]], (pq[0] == centre) + (pq[1] == centre)))
        for p, q in pairs[:4]:
            n_p, n_q = self.count_at(p, cell.lo, cell.hi), self.count_at(q, cell.lo, cell.hi)
            if n_p is not None and n_q is not None and n_p.count != n_q.count:
                return replace(cell, kind=FOLD, witness=(n_p, n_q))
        return None

    def predicted_counts(self, points, lo: float, hi: float, samples: int = 65) -> list[int]:
        """Sign changes of g~ on a k grid at each point's leg coordinates: a float guess of the root count.

        g~ has the pose closure's roots, and w is evaluated once a point, not at every curvature: on
        the Codac box's full job these guesses took a tenth of the run on the pose closure.
        """
        pts = np.asarray(points, dtype=float)
        ks = _k_grid(lo, hi, samples)
        with np.errstate(all="ignore"):
            w = self.ev.fns.leg_coordinates(NUMPY, pts[:, 0], pts[:, 1], pts[:, 2], *self.ev.nominal)
            w = w if isinstance(w, tuple) else (w,)
            g = self.ev.fns.leg_closure(NUMPY, *(np.broadcast_to(np.asarray(v, dtype=float), (len(pts),))[:, None]
                                                 for v in w), ks[None, :], *self.ev.nominal)
        return _sign_changes(np.broadcast_to(g, (len(points), samples))).tolist()

    def counts_change_over(self, W: LegBox, cell: Cell, samples: int = 257) -> bool:
        """Floats at the corners of the leg box W count different roots in the cell (steering only).

        Where they do, no cell there can be proven free or posture over W (a root count is constant
        over a leg box on which such a cell holds): cutting k over W can narrow the cell, never settle
        it.  Floats may miss two roots closer than the grid's step: the answer only steers.
        """
        corners = np.array(list(product(*zip(W.lo, W.hi))), dtype=float)
        ks = _k_grid(cell.lo, cell.hi, samples)
        with np.errstate(all="ignore"):
            g = self.ev.fns.leg_closure(NUMPY, *(corners[:, j:j + 1] for j in range(self.ev.dim)), ks[None, :],
                                        *self.ev.nominal)
        counts = _sign_changes(np.broadcast_to(np.asarray(g, dtype=float), (len(corners), samples)))
        return bool(counts.min() != counts.max())

    def _limit(self, box: Box, cell: Cell, ctx: WBox, ends) -> Cell | None:
        """A cell at a curvature limit through which a root enters the range inside the box.

        Its inner end's sign is proven over the leg box, so a pose of the box where the cell holds no root and
        one where it holds one (each count proven by ``count_at``) have g of opposite signs at the limit: on the
        segment between them, inside the box, a root is at the limit.  dg/dk's sign on the cell (``sign``) is
        kept where it is proven (the cell then holds one root or none over the whole box); it need not be.
        Where g's slope in k vanishes at the limit itself, it never can be: at the closed circle (k l = 2 pi)
        3-RFP's dg/dk is 0 at every pose (its links leave their bases along the prismatic axes: a type I
        singularity there, as the paper says), and 3-FRP's at the poses sampled with phi = 0 (to 1e-19; 5e-4 at
        phi = 0.3), so no cell of a box near them is monotone.  Over issue 11's box at eps 1/32 the cells so left
        unresolved, all reaching |k| > 40 / m, were 4.76 points of 3-RFP's 4.97 % undecided (mode-averaged)
        and 3.04 of 3-FRP's 3.38 %.

        Floats steer: where they count the same roots at the centre and every corner the crossing is rarely
        inside the box, and each count in Arb costs; where they count two roots somewhere, the cell holds
        another posture too (the home posture of 3-RFP, k = 0, with a root entering at the limit at the home
        pose), and it is left to be cut, so that the limit claim is not made of the posture that stays.
        """
        at_lo, at_hi = cell.lo == self.k_lo, cell.hi == self.k_hi
        if at_lo == at_hi:
            return None
        inner = ends[1] if at_lo else ends[0]
        if not inner:
            return None
        points = [box.centre, *box.corners()]
        predicted = self.predicted_counts(points, cell.lo, cell.hi)
        if not (0 in predicted and 1 in predicted):
            return None
        # dg/dk's sign in Arb only for a cell the floats let through (most do not: no crossing in the box)
        s = cell.sign or self.ev.gk_sign(ctx, cell.lo, cell.hi)
        if not s and max(predicted) > 1:
            return None
        firsts = [predicted.index(0), predicted.index(1)]
        found: dict[int, RootCount] = {}
        for p in [points[j] for j in firsts] + [p for j, p in enumerate(points) if j not in firsts]:
            n = self.count_at(p, cell.lo, cell.hi, budget=16)
            if n is not None:
                found.setdefault(n.count, n)
            if 0 in found and 1 in found:
                return replace(cell, kind=LIMIT, sign=s, witness=(found[0], found[1]))
        return None


_STEPS: dict = {}


def _k_grid(lo: float, hi: float, samples: int) -> np.ndarray:
    """``np.linspace(lo, hi, samples)`` for samples >= 2, the same doubles (i * step + lo, the last one hi),
    without its overhead: about 4 us a call against 9-16 us, some 30,000 calls on the Codac box's full job."""
    steps = _STEPS.get(samples)
    if steps is None:
        steps = _STEPS[samples] = np.arange(samples, dtype=float)
    step = (hi - lo) / (samples - 1)
    # as numpy does it, down to a step that underflows to 0 (subnormal widths: scaled after the division)
    ks = (steps * step if step != 0 else steps / (samples - 1) * (hi - lo)) + lo
    ks[-1] = hi
    return ks


def _sign_changes(g: np.ndarray) -> np.ndarray:
    """The sign changes along each row of samples (floats: a guess of each row's root count)."""
    s = np.sign(g)
    return np.count_nonzero(s[:, :-1] * s[:, 1:] < 0, axis=1)


def _padded(W: LegBox) -> LegBox:
    pad = [4 * SLACK * (b - a) + 4 * math.ulp(max(abs(a), abs(b), 1e-300)) for a, b in zip(W.lo, W.hi)]
    return LegBox(tuple(a - p for a, p in zip(W.lo, pad)), tuple(b + p for b, p in zip(W.hi, pad)))


def _los(ctx: WBox):
    return tuple(lower(x) for x in ctx.X)


def _his(ctx: WBox):
    return tuple(upper(x) for x in ctx.X)


def merge_unresolved(cells: list) -> list:
    """Adjacent unresolved cells become one (their outer ends are the proven neighbours').

    The merged cell keeps a sign of dg/dk only when every piece was proven monotone with that
    sign, and then the pieces' inner ends as its ``cuts`` (the certificate of its monotonicity).
    """
    out: list = []
    for c in cells:
        if out and isinstance(c, Cell) and isinstance(out[-1], Cell) and c.kind == UNRESOLVED \
                and out[-1].kind == UNRESOLVED:
            prev = out[-1]
            s = prev.sign if prev.sign == c.sign else 0
            out[-1] = Cell(prev.lo, c.hi, UNRESOLVED, sign=s, over=prev.over,
                           cuts=(*prev.cuts, prev.hi, *c.cuts) if s else ())
        else:
            out.append(c)
    return out


MAX_LEVEL = 60        # grid levels below the top cell (2^-60 of it: far below any image)

# Leg cells proven over a leg box depend only on the leg's closure in its own coordinates: its design,
# the parameters that closure uses (as balls: tolerances included), the curvature range, and the box.
# Boxes lie on one absolute dyadic grid, so legs with the same closure (the three legs of a symmetric
# robot, the candidates of a sweep that keep the link) and runs in the same process share them.
_SHARED: dict = {}
SHARED_LIMIT = 200_000
EXACT_LIMIT = 20_000      # cells over pose boxes' own images remembered per atlas


class LegAtlas:
    """A leg's certified leg boxes, on a dyadic grid of its own coordinates, each certified the first time.

    The grid at level n has cells of width h_n = 2^(E - n) starting at every
    multiple of h_n / 2 (E: per coordinate, from the size of X0's image), so
    an image of width at most h_n / 2 always lies in one of them, with room;
    a pose box gets the finest such cell.  Every pose box whose image lies in
    the same cell gets the same proven cells, computed once: the leg's work
    grows with the size of its own one- or two-dimensional range, not with
    the number of pose boxes.  The grid's bounds are exact binary numbers.
    """

    def __init__(self, certifier: LegCertifier, reference: LegBox):
        self.certifier = certifier
        self.top = tuple(math.ceil(math.log2(max(b - a, 1e-300))) + 1 for a, b in zip(reference.lo, reference.hi))
        leg = certifier.leg
        fns = certifier.ev.fns
        used = set(fns.leg_parameters)
        closure = tuple((name, lo, hi) for name, (lo, hi) in zip(leg.design.parameters, leg.parameter_ranges())
                        if name in used)
        self.identity = (leg.word, closure, leg.k_range, self.top)
        self.hits = self.misses = 0
        self._exact: dict = {}

    def grid_box(self, image: tuple[arb, ...]) -> tuple[tuple, LegBox] | None:
        """(key, leg box) of the grid cell holding the image; None if none does (a huge or odd image)."""
        key, lo, hi = [], [], []
        for v, top in zip(image, self.top):
            a, b = lower(v), upper(v)
            if not (math.isfinite(a) and math.isfinite(b)):
                return None
            width = b - a
            level = MAX_LEVEL if width <= 0 else min(MAX_LEVEL, top - 1 - math.ceil(math.log2(width)))
            for n in range(max(level, 0), -1, -1):
                h = 2.0 ** (top - n)
                step = h / 2
                m = math.floor(a / step)
                c_lo, c_hi = m * step, m * step + h              # exact: powers of two times integers
                room = SLACK * h
                if c_lo + room <= a and b <= c_hi - room:
                    break
                if c_lo + room > a and (m - 1) * step + room <= a and b <= (m - 1) * step + h - room:
                    m, c_lo, c_hi = m - 1, (m - 1) * step, (m - 1) * step + h
                    break
            else:
                return None
            key.append((n, m))
            lo.append(c_lo)
            hi.append(c_hi)
        return tuple(key), LegBox(tuple(lo), tuple(hi))

    def cells(self, image: tuple[arb, ...]) -> tuple[Cell, ...] | None:
        """The proven cells of the grid leg box holding the image (certified now if not yet)."""
        found = self.grid_box(image)
        if found is None:
            return None
        key, W = found
        shared = (self.identity, key)
        cells = _SHARED.get(shared)
        if cells is None:
            self.misses += 1
            if len(_SHARED) > SHARED_LIMIT:
                _SHARED.clear()
            cells = _SHARED[shared] = self.certifier.cells(W)
        else:
            self.hits += 1
        return cells

    def exact(self, image: tuple[arb, ...], start=None, budget: int = 32) -> tuple[Cell, ...]:
        """Cells over the image's own box (not shared): the last resort where grid boxes are too wide.

        The box is the image widened by a hair (a few SLACK of its width and a few ulps), so that
        an enclosure of the same image at another precision, the checker's, still lies inside it.
        """
        # the same box is often examined twice (a home search decides a tile again for the mode it follows):
        # the same image and start give the same cells, so they are remembered
        key = (tuple((lower(v), upper(v)) for v in image), None if start is None else tuple(start), budget,
               flint_ctx.prec)
        got = self._exact.get(key)
        if got is not None:
            return got
        if len(self._exact) > EXACT_LIMIT:
            self._exact.clear()
        W = _padded(outward(image))
        if start is None:
            got = self.certifier.cells(W, budget=budget)
        else:
            got = self.certifier.refine(W, tuple(replace(c, over=W) if c.kind == UNRESOLVED else c for c in start),
                                        budget=budget)
        self._exact[key] = got
        return got


def _safeguarded_newton(g, lo: float, hi: float) -> float:
    """The root of g in [lo, hi] (g(k) -> (value, derivative), a sign change across the interval):
    Newton steps kept inside a shrinking bracket, bisection where a step would leave it (floats,
    steering only)."""
    glo = g(lo)[0]
    k, a, b = 0.5 * (lo + hi), lo, hi
    for _ in range(60):
        val, dk = g(k)
        if val == 0:
            return k
        if (val > 0) == (glo > 0):
            a = k
        else:
            b = k
        step = k - val / dk if dk else 0.5 * (a + b)
        if abs(step - k) <= 2e-16 * max(1.0, abs(k)):
            # converged: the step is rounding noise and may fall just outside the bracket, which k now
            # ends; bisecting then walked back to k in some 20 halvings (about one call in eight on 3-FRR)
            return step if a <= step <= b else k
        k_new = step if a < step < b else 0.5 * (a + b)
        if abs(k_new - k) <= 2e-16 * max(1.0, abs(k)):
            return k_new
        k = k_new
    return k
