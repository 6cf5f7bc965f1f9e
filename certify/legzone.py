"""Disc and box zones proven through the legs' own coordinates: no pose boxes along the wall.

A leg sees the pose only through its own coordinates w; on the disc of
radius s about the centre (at the centre's orientation) the designs with one
such coordinate that moves with (x, y) (3-RFR, 3-RFP, 3-PFR, 3-PRF: |B - a|^2
or a stroke along the prismatic axis, the other coordinate phi) see the disc
as one interval of it, enclosed exactly enough by ``Kernel.disc_image``.  So:

* **lower bound**: each leg's postures over that interval are a *cover*:
  posture cells over leg boxes, here a chain along the coordinate
  (``Kernel.cover_holds``: every two links whose leg boxes meet are joined,
  their roots shown to be one at a point of the meet), the link at the
  centre holding the centre's posture (the map's home posture:
  ``home_roots``): no leg folds anywhere on the disc and each root is one
  continuous function of the pose; det J is then proven of one sign on a
  quadtree of tiles covering the disc, each tile's roots the cover's hull
  over the part of its image inside the disc's (``Kernel.disc_tile_sign``).
  The disc's edge near a fold needs no small pose boxes at all: only the
  chain's leg boxes shrink towards the fold, and they are intervals.
* **upper bound**: a leg box from the last link of the leg whose fold is
  nearest to past the fold, where the curvature cell holding the cover's
  root has g of one strict sign at both ends (the root cannot leave it
  there), entered from every link it meets (``Kernel.fold_entered``), and a
  pose of the disc, within X0, whose w lies in that leg box and where the
  cell holds no root.  The segment from the centre to that pose stays in the
  covers and then, for the fold's leg, in that leg box, never back
  (``Kernel.segment_in_covers``), so the posture continued along it must end
  first: at a fold (a type I singular pose) or at an earlier singularity of
  any kind, inside the disc of that pose's size.  (Never back: with two leg
  coordinates a path may wind round a cusp of the fold inside that box and
  come out on another root.)

A **box** zone (``box_through_legs``) has no closed-form image: floats find
how far it reaches, the covers go most of the way to each fold, and each tile
of an octree over the box proves its own image inside them and det J's sign
(``Kernel.box_tile_sign``).  For det J a function of the pose and one leg
coordinate (3-RFR, 3-RFP, 3-PFR), where det J's sign change comes before any
fold, the upper bound is a pose of the zone where det J has the other sign,
its segment from the centre inside every cover (``LegSegment``): the
postures go on along it to where det J vanishes.  Legs that see a box
through (w1, phi) (3-PRF, 3-FRP: ``_StripSearch``) are covered by chains over
strips of phi, joined across the strips; their fold is a curve w1*(phi),
and the strips narrow only where the zone comes near it; det J follows the
postures, so each tile carries its roots' hulls.

Floats only steer (where the folds and walls are, how long a leg box to try,
which pose to take as the witness); every claim is an Arb proof the checker
(``regions.zonecheck``) repeats from the certificate.  Robots with stroke
limits are not handled here (a stroke limit could end the posture before the
fold, and that is not a singular pose): the map search does them, as it does
every design and zone this route declines.
"""

from __future__ import annotations

import copy
import math
from fractions import Fraction

import numpy as np
from flint import arb
from pcr_certify.symbolic.numeric import SCALAR

from .box import SPLIT_RATIO, Box
from .data import Cell, CellKind, Join, LegBox, LegDisc, LegFold, LegSegment
from .interval import double_above, lower, midpoint, precision, sqrt_bounds, upper
from .kernel import (
    Kernel,
    exact_size,
    inside_leg_box,
    link_part,
    links_meeting,
    meeting_pairs,
    meets_disc,
    one_coordinate_zone,
    tile_root,
    zone_box,
)
from .legs import LegCertifier, WBox

__all__ = ["disc_through_legs", "box_through_legs", "legs_route", "phi_strip_zone"]

MAX_LINKS = 400          # leg boxes per chain before the search gives up
MAX_TILE_DEPTH = 24      # cuts of the disc's square before a tile is given up
MAX_TILES = 200_000       # a box zone near a wall parallel to its face needs tens of thousands


class _LegSteer:
    """One leg in floats along its first coordinate (the others fixed): where its root folds."""

    def __init__(self, leg, fixed: tuple[float, ...]):
        from pcr_certify.symbolic._generated import LEGS

        self.f = LEGS[leg.word].leg_closure_gradient
        self.params = leg.parameters()
        self.fixed = fixed

    def at(self, fixed: tuple[float, ...]) -> "_LegSteer":
        """The same leg with its other coordinates fixed elsewhere (no lookups again: the strip search asks at
        every step of a continuation in phi)."""
        moved = copy.copy(self)
        moved.fixed = fixed
        return moved

    def _g(self, u: float, k: float):
        v = self.f(SCALAR, u, *self.fixed, k, *self.params)
        return float(v[0]), float(v[1]), float(v[-1])

    def _newton(self, u: float, k: float, sign_k: int) -> float | None:
        for _ in range(30):
            g, _, gk = self._g(u, k)
            if gk == 0 or (gk > 0) != (sign_k > 0):
                return None
            step = g / gk
            k -= step
            if abs(step) <= 1e-15 * max(1.0, abs(k)):
                g, _, gk = self._g(u, k)
                return k if gk != 0 and (gk > 0) == (sign_k > 0) else None
        return None

    def fold(self, u0: float, k0: float, sign_k: int, direction: int, u_far: float) -> float | None:
        """The first coordinate where the root through (u0, k0) folds going towards u_far; None if it does not."""
        span = abs(u_far - u0)
        h = span / 256
        u, k = u0, k0
        while h > 1e-15 * max(1.0, abs(u)):
            if (u_far - u) * direction <= 0:
                return None
            u1 = u + direction * h
            _, gu, gk = self._g(u, k)
            k1 = self._newton(u1, k - gu / gk * (u1 - u), sign_k)
            if k1 is None:
                h /= 2
                continue
            u, k = u1, k1
            h *= 1.5
        return u


def disc_through_legs(robot, centre, curvatures, cap: float, X0: Box, tol: float, bits: int = 53):
    """(LegDisc, LegFold) bracketing the disc zone to ``tol``, or None where this route does not reach it."""
    if not one_coordinate_zone(robot, "disc"):
        return None
    with precision(bits):
        return _Search(robot, centre, curvatures, cap, X0, tol, bits).run()


def box_through_legs(robot, centre, curvatures, ratios, cap: float, X0: Box, tol: float, bits: int = 53):
    """The same for the box zone centre +- s * ratios: for designs whose det J ignores the postures and whose
    legs see the pose through one coordinate each (3-RFR, 3-RFP, 3-PFR), or whose legs see it through (w1, phi)
    (3-PRF, 3-FRP); None elsewhere."""

    if not legs_route(robot, "box"):
        return None
    search = _StripSearch if phi_strip_zone(robot) else _BoxSearch
    with precision(bits):
        return search(robot, centre, curvatures, cap, X0, tol, bits, tuple(ratios)).run()


def legs_route(robot, kind: str) -> bool:
    """This route may prove the zone of this kind (``disc_through_legs``, ``box_through_legs``)."""
    from pcr_certify.symbolic._generated import LEGS

    if kind == "disc":
        return one_coordinate_zone(robot, "disc")
    if kind != "box":
        return False
    return (one_coordinate_zone(robot, "box") and not any(LEGS[leg.word].row_uses_k for leg in robot.legs)) or \
        phi_strip_zone(robot)


def phi_strip_zone(robot) -> bool:
    """Each leg sees the pose through (w1, phi) (3-PRF, 3-FRP: an offset along the prismatic axis, and phi), and
    no stroke is limited: a box zone's legs are covered in strips of phi (``_StripSearch``)."""
    from pcr_certify.symbolic._generated import LEGS

    for leg in robot.legs:
        fns = LEGS[leg.word]
        if leg.stroke_limits is not None or fns.leg_dim != 2:
            return False
        jac = fns.leg_coordinates_jacobian(SCALAR, 0.0, 0.0, 0.0, *leg.parameters())
        if [v if type(v) is int else None for v in jac[5:8]] != [0, 0, 1]:      # literally phi
            return False
    return True


class _Search:
    def __init__(self, robot, centre, curvatures, cap, X0, tol, bits):
        self.robot, self.centre, self.curvatures = robot, tuple(centre), tuple(curvatures)
        self.cap, self.X0, self.tol, self.bits = cap, X0, tol, bits
        self.kernel = Kernel(robot, X0, SPLIT_RATIO)
        self.certifiers = [LegCertifier(leg, enc=self.kernel.legs[i]) for i, leg in enumerate(robot.legs)]
        self._w0 = tuple(enc.image_at(self.centre) for enc in self.kernel.legs)     # each leg's point at the centre
        self._u0 = tuple(float(w[0].mid()) for w in self._w0)                        # its first coordinate, steering

    # -- steering ------------------------------------------------------------------------------
    def _image(self, i: int, s: float):
        return self.kernel.disc_image(i, self.centre, s)

    def _radius_at(self, i: int, side: int, u: float, s_max: float) -> float:
        """The zone size at which leg i's reach gets to u on the side (+1: its upper end), by bisection."""
        lo, hi = 0.0, s_max
        for _ in range(60):
            mid = (lo + hi) / 2
            if (self._reach(i, mid)[side > 0] - u) * side >= 0:
                hi = mid
            else:
                lo = mid
        return hi

    def _home_cell(self, i: int, cells) -> Cell | None:
        k = self.curvatures[i]
        return next((c for c in cells if c.kind == CellKind.POSTURE and c.lo <= k <= c.hi), None)

    def _reach(self, i: int, s: float) -> tuple[float, float]:
        """Where leg i's first coordinate reaches over the zone of size s: (lowest, highest); steering."""
        end = self._image(i, s)[0]
        return float(end.lower()), float(end.upper())

    def _size(self, pose) -> float:
        """The least size of the zone holding the pose, rounded up (exact)."""
        return sqrt_bounds(exact_size(pose, self.centre))[1]

    def run(self):
        far = self.cap * (1 + 2 * self.tol) * 1.001
        folds = []     # (radius, leg, side, u*)
        starts, fold_at = [], {}
        for i in range(3):
            u0 = self._u0[i]
            fixed = tuple(float(v.mid()) for v in self._w0[i][1:])
            rest = tuple((f, f) for f in fixed)
            start = self._start(i, u0, rest)
            if start is None:
                return None
            starts.append((u0, rest, start))
            steer = _LegSteer(self.robot.legs[i], fixed)
            k0 = self.curvatures[i]
            reach = self._reach(i, far)
            for side in (1, -1):
                u_star = steer.fold(u0, k0, start.sign, side, reach[side > 0])
                if u_star is not None:
                    fold_at[i, side] = u_star
                    folds.append((self._radius_at(i, side, u_star, far), i, side, u_star))
        wall = self._type2_wall(far)          # (size, direction) of det J's first sign change, or None
        if wall is not None and (not folds or wall[0] < min(folds)[0]):
            return self._type2_zone(wall, starts, fold_at)
        if not folds:
            return None
        s_fold, leg, side, u_star = min(folds)
        if s_fold > far / 1.001:
            return None
        s_lo = min(self.cap, s_fold / (1 + self.tol * self.lower_gap))
        s_far = max(s_fold * (1 + self.tol / 4), s_lo * (1 + self.tol))     # as far as any accepted witness
        chains = self._chains(starts, fold_at, s_lo, s_far)
        if chains is None:
            return None
        fold = self._fold(leg, side, [c for c, _ in chains], chains[leg][0], u_star, s_fold)
        if fold is None:
            return None
        zone = self._tiles(chains, s_lo)
        if zone is None:
            return None
        if fold.radius / s_lo - 1 > self.tol and s_lo < self.cap:
            return None           # (at the box's edge the zone is as large as the box allows: the bracket stays)
        return zone, fold

    margin = 0.0       # a disc's image is enclosed exactly enough: its chain needs no more than the image
    # the lower bound sits this share of tol under the wall's float estimate (the witness goes at most an
    # eighth of tol past it): room for the tiles and links next to the wall, the bracket still within tol
    lower_gap = 0.6

    def _chains(self, starts, fold_at, s_lo: float, s_far: float | None = None):
        """Each leg's chain over what the zone of size s_lo needs and, on its sides without a fold, what the
        witness's zone of size s_far reaches (the segment to the witness must stay in the chains); None if one
        is not proven."""
        chains = []
        for i, (u0, rest, start) in enumerate(starts):
            need = list(self._need(i, s_lo))
            beyond = self._need(i, s_far) if s_far is not None else need
            for n, sd in ((0, -1), (1, 1)):
                # past what the zone's tiles need, towards the fold if there is one (their enclosures are wider
                # than the zone's image), else a little beyond, and as far as the witness's zone reaches: the
                # postures must go on along the segment to the witness
                u_f = fold_at.get((i, sd))
                if u_f is not None:
                    need[n] += 0.75 * (u_f - need[n])
                else:
                    need[n] += sd * self.margin * abs(need[n] - u0)
                    need[n] = min(need[n], beyond[n]) if sd < 0 else max(need[n], beyond[n])
            links = self._chain(i, rest, start, *need)
            cover = None if links is None else self._cover(i, links)
            if cover is None:
                return None
            chains.append(cover)
        return chains

    def _type2_wall(self, far: float):
        """(size, pose) of det J's first proven-worthy sign change about the centre (floats); None here: a disc's
        walls are taken as folds (the examples' are), type II walls are left to the map search."""
        return None

    def _type2_zone(self, wall, starts, fold_at):
        return None

    def _need(self, i: int, s: float) -> tuple[float, float]:
        """The first coordinate's range the chain must hold for the zone of size s (doubles outside it)."""
        end = self._image(i, s)[0]
        return lower(end), upper(end)

    # -- the chains ----------------------------------------------------------------------------
    @staticmethod
    def _box(a: float, b: float, rest) -> LegBox:
        """The leg box [a, b] in the first coordinate, ``rest`` ((lo, hi) each) in the others."""
        return LegBox((a, *(lo for lo, _ in rest)), (b, *(hi for _, hi in rest)))

    def _start(self, i: int, u0: float, rest, root=None) -> Cell | None:
        """A posture cell over a small leg box about u0 holding the home curvature (or, given ``root``, that
        interval of curvatures)."""
        h = max(abs(u0), 1e-3) * 2.0**-12
        for _ in range(20):
            W = self._box(u0 - h, u0 + h, rest)
            cells = self.certifiers[i].cells(W)
            if root is None:
                found = self._home_cell(i, cells)
            else:
                found = next((c for c in cells if c.kind == CellKind.POSTURE and c.lo <= root[0] and root[1] <= c.hi),
                             None)
            if found is not None and self.kernel.cover_holds(i, (found,), ()) is None:
                return found
            h /= 4
        return None

    def _next(self, i: int, a: float, b: float, rest, after: Cell):
        """(join, cell): the root of ``after`` at the leg point a, and the posture cell over the leg box between
        a and b holding it; None if not proven."""
        join = self._entry(i, after, (a, *(lo for lo, _ in rest)))
        if join is None:
            return None
        W = self._box(min(a, b), max(a, b), rest)
        cert = self.certifiers[i]
        # first the curvatures about the last cell (the root moves little from one link to the next): the
        # whole range's cells are the same proofs, far more of them
        width = after.hi - after.lo
        window = (max(cert.k_lo, after.lo - width / 2), min(cert.k_hi, after.hi + width / 2))
        near = cert.cells_between(W, *window)
        found = _holding(near, join)
        if found is None and any(c.kind == CellKind.UNRESOLVED and c.lo <= join[1] and join[0] <= c.hi for c in near):
            found = _holding(cert.refine(W, near), join)      # unresolved about the root: cut further there
        elif found is None:
            # the root is not where the window looked: the whole range
            cells = cert.cells(W)
            found = _holding(cells, join) or _holding(cert.refine(W, cells), join)
        return None if found is None else (join, found)

    def _chain(self, i: int, rest, start: Cell, need_lo: float, need_hi: float):
        """Links from ``start`` out to [need_lo, need_hi] along the first coordinate (``rest`` in the others), in
        increasing w, each holding the last one's root at their shared end; None if not proven."""
        links, stuck = self._reach_out(i, rest, start, need_lo, need_hi)
        return None if stuck else links

    def _reach_out(self, i: int, rest, start: Cell, need_lo: float, need_hi: float):
        """(links, stuck): the chain as far as it is proven towards each end, and the sides (+1, -1) where it
        stopped short."""
        right, left = [(None, start)], [(None, start)]
        stuck = []
        for side, out, target in ((1, right, need_hi), (-1, left, need_lo)):
            h = (start.over.hi[0] - start.over.lo[0]) * 4
            misses = 0
            while (target - (out[-1][1].over.hi[0] if side > 0 else out[-1][1].over.lo[0])) * side > 0:
                if len(right) + len(left) > MAX_LINKS:
                    stuck.append(side)
                    break
                a = out[-1][1].over.hi[0] if side > 0 else out[-1][1].over.lo[0]
                h = min(h, abs(target - a))
                b = target if h == abs(target - a) else a + side * h
                got = self._next(i, a, b, rest, out[-1][1])
                if got is None:
                    h /= 2
                    misses += 1
                    if misses > 12 or h < 1e-15 * max(1.0, abs(a)) or h < abs(target - a) * 2.0**-10:
                        stuck.append(side)      # a fold (or the strip too wide for one cell) is in the way
                        break
                    continue
                out.append(got)
                misses = 0
                h *= 2
        return tuple(c for _, c in reversed(left[1:])) + tuple(c for _, c in right), stuck

    def _cover(self, i: int, links):
        """(links, joins): a join wherever two links' leg boxes meet, at the middle of the meet; None if a join
        is not proven or the cover does not hold."""
        joins = []
        for n, m in meeting_pairs([c.over for c in links]):
            A, B = links[n].over, links[m].over
            at = tuple(midpoint(max(a, c), min(b, d)) for a, b, c, d in zip(A.lo, A.hi, B.lo, B.hi))
            root = self._entry(i, links[n], at)
            if root is None or not links[m].lo <= root[0] <= root[1] <= links[m].hi:
                return None
            joins.append(Join(n, m, at, root))
        cover = (tuple(links), tuple(joins))
        return cover if self.kernel.cover_holds(i, *cover) is None else None

    # -- the fold past the chain ----------------------------------------------------------------
    def _fold(self, i: int, side: int, covers, chain, u_star: float, s_fold: float) -> LegFold | None:
        """The leg box from the last link of ``chain`` (links along leg i's first coordinate, in its cover) to
        past the fold, its fold cell entered from every link of the cover it meets, and a witness pose where
        the cell holds no root."""
        last = chain[-1] if side > 0 else chain[0]
        rest = tuple(zip(last.over.lo[1:], last.over.hi[1:]))
        a = last.over.hi[0] if side > 0 else last.over.lo[0]
        near = last.over.lo[0] if side > 0 else last.over.hi[0]      # the box holds the last link too
        gap = abs(u_star - a)
        cert = self.certifiers[i]
        links = covers[i]
        for scale in (1.0, 0.5, 0.25, 2.0):
            b = u_star + side * gap * scale
            W = self._box(min(near, b), max(near, b), rest)
            got = self._fold_cell(i, links, last, a, W)
            if got is None:
                continue
            fold, entries = got
            pose = self._witness(i, side, (u_star + b) / 2, s_fold)
            if pose is None:
                continue
            approach = self._witness(i, side, a, s_fold)
            image = self.kernel.legs[i].image_at(pose)
            if not inside_leg_box(image, W):
                continue
            count = cert.count_at(pose, fold.lo, fold.hi)
            if count is None or count.count != 0:
                continue
            pieces = next((n for n in (16, 128, 1024) if self.kernel.segment_in_covers(
                covers, self.centre, pose, n, fold=(i, fold))), None)
            if pieces is None:
                continue
            return LegFold(self._size(pose), i, fold, entries, count, pieces, approach or ())
        return None

    def _fold_cell(self, i: int, links, last: Cell, a: float, W: LegBox):
        """(fold cell over W, its entries): the cells about the root of ``last`` at its end a, between the free
        cells around it, entered from every link of the cover meeting W; None if not proven."""
        cert = self.certifiers[i]
        cells = cert.refine(W, cert.cells(W))
        tight = self._entry(i, last, (a, *last.over.lo[1:]))
        cell = None if tight is None else _between_free(cells, tight)
        if cell is None:
            return None
        fold = Cell(cell[0], cell[1], CellKind.FOLD, over=W)
        entries = self._entries(i, links, fold)
        if entries is None or self.kernel.fold_entered(i, links, fold, entries) is not None:
            return None
        return fold, entries

    def _entries(self, i: int, links, fold: Cell):
        """Per link meeting the fold's leg box, its root at the middle of the meet, inside the fold cell."""
        out = []
        for n, c in enumerate(links):
            A, B = c.over, fold.over
            if not all(lo <= d and e <= hi for lo, hi, e, d in zip(A.lo, A.hi, B.lo, B.hi)):
                continue
            at = tuple(midpoint(max(lo, e), min(hi, d)) for lo, hi, e, d in zip(A.lo, A.hi, B.lo, B.hi))
            root = self._entry(i, c, at)
            if root is None or not fold.lo <= root[0] <= root[1] <= fold.hi:
                return None
            out.append(Join(n, -1, at, root))
        return tuple(out)

    def _entry(self, i: int, cell: Cell, w) -> tuple[float, float] | None:
        """A tight interval holding the cell's root at the leg point w (Arb-proven signs at its ends)."""
        r = self.certifiers[i]._float_root_w(w, cell.lo, cell.hi)
        for delta in (1e-13, 1e-10, 1e-7, 1e-4):
            d = delta * max(1.0, abs(r))
            got = (max(cell.lo, r - d), min(cell.hi, r + d))
            if self.kernel.root_at_leg_point(i, cell, got, w):
                return got
        return None

    def _witness(self, i: int, side: int, u_target: float, s_fold: float):
        """A pose of X0 at the centre's orientation whose w is u_target, near the disc's edge (floats)."""
        x0, y0, phi0 = self.centre
        enc = self.kernel.legs[i]
        angles = np.linspace(0.0, 2 * math.pi, 721)[:-1]

        def u_at(p):
            return float(enc.image_at(p)[0].mid())

        best = max(angles, key=lambda t: side * u_at((x0 + s_fold * math.cos(t), y0 + s_fold * math.sin(t), phi0)))
        d = (math.cos(best), math.sin(best))
        lo, hi = 0.0, 2 * s_fold
        for _ in range(80):
            mid = (lo + hi) / 2
            if (u_at((x0 + mid * d[0], y0 + mid * d[1], phi0)) - u_target) * side >= 0:
                hi = mid
            else:
                lo = mid
        pose = (x0 + hi * d[0], y0 + hi * d[1], phi0)
        return pose if self.X0.contains(pose) else None

    def _home_roots(self, chains):
        """Per leg, a tight interval holding the chain's root at the centre (its ends' signs proven there)."""
        out = []
        for i, chain in enumerate(chains):
            link = next(c for c in chain if inside_leg_box(self._w0[i], c.over))
            out.append(self.certifiers[i].root_at(self.centre, link))
        return tuple(out)

    # -- det J over the disc ----------------------------------------------------------------------
    def _hulls(self, covers, tile: Box, ends, ref):
        """Per leg, (hull over the w box ``ends[i]`` (exact ends), root at the reference pose ``ref``): proposals
        the kernel then proves (None for the designs whose det J ignores the postures)."""
        if self.kernel.pose_only:
            return None
        out = []
        for i, links in enumerate(covers):
            box = ends[i]
            if box is None:
                return None
            box = tuple((arb(lo), arb(hi)) for lo, hi in box)
            met = links_meeting(links, tuple((lower(lo), upper(hi)) for lo, hi in box))
            at_ref = self.kernel.legs[i].image_at(ref)
            here = next((c for c in links_meeting(links, tuple((lower(v), upper(v)) for v in at_ref))
                         if inside_leg_box(at_ref, c.over)), None)
            if not met or here is None:
                return None
            hull = self._union_hull(i, met, box)
            root = self.certifiers[i].root_at(ref, here)
            out.append((hull, (max(hull[0], root[0]), min(hull[1], root[1]))))
        return tuple(out)

    def _union_hull(self, i: int, met, box) -> tuple[float, float]:
        """The union of the root's hulls over each link's part of the w box ``box`` (balls per coordinate).

        A link's own hull (``tight``, proven over its whole leg box) bounds its part's, so a part's hull is
        computed only where the link's hull reaches past the union found so far: the links are taken by
        their hulls' lower ends upwards while those lie below the union's, then by their upper ends
        downwards.  The union is the same as over every part; the links not looked at need no proof
        either (``Kernel.cover_hull_holds``: their hulls lie inside it).
        """
        parts: dict[int, tuple[float, float]] = {}

        def part_hull(n: int) -> tuple[float, float]:
            if n not in parts:
                parts[n] = self.certifiers[i].hull(WBox.of_balls(link_part(box, met[n])), met[n])
            return parts[n]

        tights = [c.tight or (c.lo, c.hi) for c in met]
        lo, hi = math.inf, -math.inf
        for n in sorted(range(len(met)), key=lambda n: tights[n][0]):
            if tights[n][0] >= lo:
                break
            a, b = part_hull(n)
            lo, hi = min(lo, a), max(hi, b)
        for n in sorted(range(len(met)), key=lambda n: -tights[n][1]):
            if tights[n][1] <= hi:
                break
            a, b = part_hull(n)
            lo, hi = min(lo, a), max(hi, b)
        return lo, hi

    def _tiles(self, chains_and_joins, s: float) -> LegDisc | None:
        chains = tuple(c for c, _ in chains_and_joins)
        joins = tuple(j for _, j in chains_and_joins)
        images = [self._image(i, s) for i in range(3)]
        root = tile_root(self.centre, s)
        stack, done = [root], []
        while stack:
            tile = stack.pop()
            if len(done) > MAX_TILES:
                return None
            if not meets_disc(tile, self.centre, s):
                done.append((tile.path, 0, None))
                continue
            ref = tuple(min(max(c, lo), hi) for c, lo, hi in zip(self.centre, tile.lo, tile.hi))
            hulls = self._hulls(chains, tile, [self.kernel.clipped_image(i, tile, images[i]) for i in range(3)], ref)
            got = self.kernel.disc_tile_sign(chains, tile, self.centre, images, hulls)
            if got:
                done.append((tile.path, got, hulls))
                continue
            if len(tile.path) >= MAX_TILE_DEPTH:
                return None
            axis = 0 if tile.width(0) >= tile.width(1) else 1
            low, high = tile.split(axis)
            stack += [high, low]
        return LegDisc(s, chains, joins, s, tuple(done), self.bits, home_roots=self._home_roots(chains))


class _BoxSearch(_Search):
    """The box zone centre +- s * ratios (det J a function of the pose; one leg coordinate each).

    The zone's image in a leg coordinate has no closed form, so floats find where it reaches (the
    corners and a grid of the box) and each tile of the octree over the zone proves its own image
    inside the chains, by the kernel's enclosure of a pose box; near the fold the tiles shrink only
    until that enclosure's second-order excess fits between the zone's reach and the chain's end,
    which the chain takes most of the way to the fold.
    """

    margin = 0.25
    max_tile_depth = 3 * MAX_TILE_DEPTH // 2
    split_phi_when_uncovered = False
    grid_points = 9            # per axis of the zone, where floats look for its reach

    def __init__(self, robot, centre, curvatures, cap, X0, tol, bits, ratios):
        super().__init__(robot, centre, curvatures, cap, X0, tol, bits)
        self.ratios = ratios
        from pcr_certify.symbolic._generated import LEGS
        from pcr_certify.symbolic.numeric import NUMPY

        from .engine import PoseDetFloats

        t = np.linspace(-1.0, 1.0, self.grid_points)
        self._grid = np.stack(np.meshgrid(t, t, t, indexing="ij"), -1).reshape(-1, 3)
        self._numpy = NUMPY
        self._fns = [LEGS[leg.word].leg_coordinates for leg in robot.legs]
        self._params = [leg.parameters() for leg in robot.legs]
        # steering: where det J changes sign, where it is a function of the pose
        self._det_floats = PoseDetFloats(robot) if self.kernel.pose_only else None

    def _zone(self, s: float) -> Box:
        return zone_box(self.centre, s, self.ratios)

    def _image(self, i: int, s: float):
        return self.kernel.image(i, self._zone(s))

    def _points(self, s: float) -> np.ndarray:
        return np.array(self.centre)[None, :] + s * np.array(self.ratios)[None, :] * self._grid

    def _u(self, i: int, pts: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            w = self._fns[i](self._numpy, pts[:, 0], pts[:, 1], pts[:, 2], *self._params[i])
        return np.broadcast_to(np.asarray(w[0] if isinstance(w, tuple) else w, dtype=float), (len(pts),))

    def _reach(self, i: int, s: float) -> tuple[float, float]:
        u = self._u(i, self._points(s))
        return float(u.min()), float(u.max())

    def _need(self, i: int, s: float) -> tuple[float, float]:
        return self._reach(i, s)

    def _size(self, pose) -> float:
        return double_above(max(abs(Fraction(p) - Fraction(c)) / Fraction(r) for p, c, r in zip(pose, self.centre, self.ratios)))

    def _witness(self, i: int, side: int, u_target: float, s_fold: float):
        """A pose of X0 whose w is u_target, on the segment from the centre to the zone's farthest grid point."""
        pts = self._points(s_fold)
        u = self._u(i, pts)
        far = pts[int(np.argmax(side * u))]
        c = np.array(self.centre)
        lo, hi = 0.0, 2.0
        for _ in range(80):
            mid = (lo + hi) / 2
            if (self._u(i, (c + mid * (far - c))[None, :])[0] - u_target) * side >= 0:
                hi = mid
            else:
                lo = mid
        pose = tuple(float(v) for v in c + hi * (far - c))
        return pose if self.X0.contains(pose) else None

    def _det(self, pts: np.ndarray) -> np.ndarray:
        return self._det_floats(pts[:, 0], pts[:, 1], pts[:, 2])

    def _type2_wall(self, far: float):
        """The least size at which det J changes sign on the zone's surface, and where (floats: a grid of each
        face, then the best face point refined by coordinate search)."""
        c, r = np.array(self.centre), np.array(self.ratios)
        home = np.sign(self._det(c[None, :])[0])
        t = np.linspace(-1.0, 1.0, 33)
        a, b = (v.ravel() for v in np.meshgrid(t, t, indexing="ij"))
        faces = []
        for axis in range(3):
            for end in (-1.0, 1.0):
                f = np.empty((len(a), 3))
                others = [x for x in range(3) if x != axis]
                f[:, axis], f[:, others[0]], f[:, others[1]] = end, a, b
                faces.append(f)
        faces = np.concatenate(faces)

        def first(points, s_max):
            """Per direction (rows, unit-box surface points), the least size where det J's sign flips (inf)."""
            lo = np.zeros(len(points))
            hi = np.full(len(points), s_max)
            flips = np.sign(self._det(c + hi[:, None] * r * points)) == -home
            for _ in range(50):
                mid = (lo + hi) / 2
                flip = np.sign(self._det(c + mid[:, None] * r * points)) == -home
                hi, lo = np.where(flip, mid, hi), np.where(flip, lo, mid)
            return np.where(flips, hi, np.inf)

        sizes = first(faces, far)
        n = int(np.argmin(sizes))
        if not np.isfinite(sizes[n]):
            return None
        best = faces[n].copy()
        axis = int(np.argmax(np.abs(best)))
        step = 2.0 / 32
        for _ in range(40):             # coordinate search on the face for a nearer flip
            moved = False
            for j in (x for x in range(3) if x != axis):
                trial = np.array([best, best, best])
                trial[0, j] = max(-1.0, best[j] - step)
                trial[2, j] = min(1.0, best[j] + step)
                got = first(trial, far)
                k = int(np.argmin(got))
                if got[k] < sizes[n] and k != 1:
                    best, sizes[n], moved = trial[k], got[k], True
            if not moved:
                step /= 2
                if step < 1e-9:
                    break
        return float(sizes[n]), best

    def _type2_zone(self, wall, starts, fold_at):
        s_wall, direction = wall
        s_lo = min(self.cap, s_wall / (1 + self.tol * self.lower_gap))
        chains = self._chains(starts, fold_at, s_lo, s_wall * (1 + self.tol / 2))   # the witnesses lie within
        if chains is None:
            return None
        zone = self._tiles(chains, s_lo)
        if zone is None:
            return None
        sign = zone.tiles[0][1]
        c, r = np.array(self.centre), np.array(self.ratios)
        for push in (1 / 8, 1 / 4, 1 / 2):      # the witness within the chains' reach (tol / 2 past the wall)
            pose = tuple(float(v) for v in c + s_wall * (1 + push * self.tol) * r * direction)
            if not self.X0.contains(pose) or self.kernel.point_det_sign(pose) != -sign:
                continue
            segment = LegSegment(self._size(pose), pose, -sign, 64)
            if segment.radius / s_lo - 1 > self.tol and s_lo < self.cap:
                continue
            for pieces in (64, 512, 4096):
                if self.kernel.segment_in_covers(zone.chains, self.centre, pose, pieces):
                    return zone, LegSegment(segment.radius, pose, -sign, pieces)
        return None

    def _tiles(self, chains_and_joins, s: float) -> LegDisc | None:
        chains = tuple(c for c, _ in chains_and_joins)
        joins = tuple(j for _, j in chains_and_joins)
        root = self._zone(s)
        if not all(lo >= a and hi <= b for lo, hi, a, b in zip(root.lo, root.hi, self.X0.lo, self.X0.hi)):
            return None
        scale = tuple(w or 1.0 for w in root.widths)
        stack, done = [root], []
        while stack:
            tile = stack.pop()
            if len(done) > MAX_TILES:
                return None
            hulls = None
            if not self.kernel.pose_only:
                ends = [tuple((v.lower(), v.upper()) for v in self.kernel.image(i, tile)) for i in range(3)]
                hulls = self._hulls(chains, tile, ends, tuple(midpoint(a, b) for a, b in zip(tile.lo, tile.hi)))
            got = self.kernel.box_tile_sign(chains, tile, hulls)
            if got:
                done.append((tile.path, got, hulls))
                continue
            if len(tile.path) >= self.max_tile_depth:
                return None
            axis = max(range(3), key=lambda a: tile.width(a) / scale[a])
            if not self.kernel.pose_only and self.split_phi_when_uncovered and not all(
                    self.kernel.cover_covers(c, e) for c, e in zip(chains, ends)):
                axis = 2          # a cover's reach changes from strip to strip of phi: the tile must fit them
            low, high = tile.split(axis)
            stack += [high, low]
        return LegDisc(s, chains, joins, s, tuple(done), self.bits, "box", self.ratios, self._home_roots(chains))


def _holding(cells, tight) -> Cell | None:
    """The posture cell holding the interval of curvatures, if one does."""
    return next((c for c in cells if c.kind == CellKind.POSTURE and c.lo <= tight[0] and tight[1] <= c.hi), None)


def _between_free(cells, tight) -> tuple[float, float] | None:
    """The curvatures between the free cells (or the range's ends) around the root's hull: g is signed at
    both of its ends over the leg box (the free cells' own signs)."""
    inside = [n for n, c in enumerate(cells) if c.lo <= tight[1] and tight[0] <= c.hi]
    if not inside:
        return None
    n_lo, n_hi = inside[0], inside[-1]
    while n_lo > 0 and cells[n_lo - 1].kind != CellKind.FREE:
        n_lo -= 1
    while n_hi + 1 < len(cells) and cells[n_hi + 1].kind != CellKind.FREE:
        n_hi += 1
    if any(c.kind == CellKind.FREE for c in cells[n_lo:n_hi + 1]):
        return None
    return (cells[n_lo].lo, cells[n_hi].hi)


MAX_STRIPS = 256          # phi strips per leg before the strip search gives up


class _StripSearch(_BoxSearch):
    """A box zone for legs that see the pose through (w1, phi) (3-PRF, 3-FRP; det J follows the postures).

    Each leg's cover is strips of phi, each a chain of links along w1 over the strip's phi range, joined
    across the strips wherever two links meet (``Kernel.cover_holds``).  The fold is a curve w1*(phi):
    floats follow it at a grid of phi, and a strip is halved while the zone's reach in it comes within
    the fold's nearest point in it, so the strips narrow only where the zone touches the fold.  The
    tiles carry their roots' hulls; the upper bound is a fold box past the chain of the witness's strip.
    Type II walls are not looked for: where det J vanishes first, the tiles fail and the map search
    answers.
    """

    margin = 0.25
    max_tile_depth = 60
    split_phi_when_uncovered = True
    grid_points = 17           # the zone first meets a fold curve, not a plane: a finer look

    def _type2_wall(self, far: float):
        return None

    def _phis(self, s: float) -> tuple[float, float]:
        z = self._zone(s)
        return z.lo[2], z.hi[2]

    def run(self):
        far = self.cap * (1 + 2 * self.tol) * 1.001
        lo, hi = self._phis(far)
        self._phi_grid = np.linspace(lo, hi, 33)
        self._steers = [_LegSteer(leg, (self.centre[2],)) for leg in self.robot.legs]
        starts, curves = [], {}
        for i in range(3):
            u0, phi0 = self._u0[i], self.centre[2]
            start = self._start(i, u0, ((phi0, phi0),))
            if start is None:
                return None
            starts.append((u0, start))
            reach = self._reach(i, far)
            for side in (1, -1):
                curve = self._fold_curve(i, u0, start.sign, side, reach[side > 0])
                if curve is not None:
                    curves[i, side] = curve
        self._curves = curves
        for _ in range(3):
            folds = [(self._fold_size(i, side, far), i, side) for i, side in curves]
            folds = [f for f in folds if f[0] is not None]
            if not folds:
                return None
            s_fold, leg, side = min(folds)
            # the grid's curve is interpolated: trace the fold again at the phi where the zone first meets it
            pts = self._points(s_fold)
            touch = float(pts[int(np.argmax(self._past(curves[leg, side], side, pts, leg))), 2])
            if np.min(np.abs(self._phi_grid - touch)) <= 1e-12 * max(1.0, abs(touch)):
                break
            self._add_phi(touch, starts, far)
        s_lo = min(self.cap, s_fold / (1 + self.tol * self.lower_gap))
        s_far = max(s_fold * (1 + self.tol / 4), s_lo * (1 + self.tol))
        covers = []
        for i in range(3):
            got = self._strip_cover(i, starts[i], curves, s_lo, s_far)
            if got is None:
                return None
            covers.append(got)
        fold = self._strip_fold(leg, side, covers, curves[leg, side], s_fold)
        if fold is None:
            return None
        zone = self._tiles([(links, joins) for links, joins, _ in covers], s_lo)
        if zone is None:
            return None
        if fold.radius / s_lo - 1 > self.tol and s_lo < self.cap:
            return None
        return zone, fold

    # -- steering: the fold curve --------------------------------------------------------------
    def _root_at_phi(self, i: int, u0: float, phi: float, k: float, sign_k: int) -> float | None:
        """The root through (u0, the centre's phi, k) continued in phi to (u0, phi), w1 held (floats)."""
        phi0 = self.centre[2]
        steer = self._steers[i]
        t, h = 0.0, 1.0 / 16
        while t < 1.0:
            t1 = min(1.0, t + h)
            k1 = steer.at((phi0 + t1 * (phi - phi0),))._newton(u0, k, sign_k)
            if k1 is None:
                h /= 2
                if h < 1e-9:
                    return None
                continue
            t, k = t1, k1
        return k

    def _fold_curve(self, i: int, u0: float, sign_k: int, side: int, u_far: float, phis=None):
        """w1*(phi) on the phi grid (nan where the root does not fold before u_far): steering."""
        k0 = self.curvatures[i]
        phis = self._phi_grid if phis is None else phis
        out = np.full(len(phis), np.nan)
        for n, phi in enumerate(phis):
            k = self._root_at_phi(i, u0, float(phi), k0, sign_k)
            if k is None:
                continue
            u = self._steers[i].at((float(phi),)).fold(u0, k, sign_k, side, u_far)
            if u is not None:
                out[n] = u
        return None if np.all(np.isnan(out)) else out

    def _add_phi(self, phi: float, starts, far: float) -> None:
        """Every fold curve traced again at one more phi of the grid."""
        n = int(np.searchsorted(self._phi_grid, phi))
        self._phi_grid = np.insert(self._phi_grid, n, phi)
        for (i, side), curve in self._curves.items():
            u0, start = starts[i]
            got = self._fold_curve(i, u0, start.sign, side, self._reach(i, far)[side > 0], (phi,))
            self._curves[i, side] = np.insert(curve, n, np.nan if got is None else got[0])

    def _past(self, curve, side: int, pts: np.ndarray, i: int) -> np.ndarray:
        """side * (w1 - w1*(phi)) at the poses (+ past the fold; -inf where no fold is known at that phi)."""
        known = ~np.isnan(curve)
        star = np.interp(pts[:, 2], self._phi_grid[known], curve[known])
        return side * (self._u(i, pts) - star)

    def _fold_size(self, i: int, side: int, far: float) -> float | None:
        """The least size at which the zone's grid reaches past leg i's fold curve on that side (floats)."""
        curve = self._curves[i, side]
        if self._past(curve, side, self._points(far), i).max() < 0:
            return None
        lo, hi = 0.0, far
        for _ in range(60):
            mid = (lo + hi) / 2
            if self._past(curve, side, self._points(mid), i).max() >= 0:
                hi = mid
            else:
                lo = mid
        return hi

    # -- the covers ---------------------------------------------------------------------------
    def _strip_need(self, i: int, p0: float, p1: float, s: float) -> tuple[float, float]:
        """The first coordinate's range over the poses of the zone of size s with phi in [p0, p1] (floats)."""
        z = self._zone(s)
        a, b = max(p0, z.lo[2]), min(p1, z.hi[2])
        t = np.linspace(-1.0, 1.0, 17)
        xs, ys = np.meshgrid(t, t, indexing="ij")
        pts = []
        for phi in np.linspace(a, b, 5):
            pts.append(np.stack([self.centre[0] + s * self.ratios[0] * xs.ravel(),
                                 self.centre[1] + s * self.ratios[1] * ys.ravel(),
                                 np.full(xs.size, phi)], -1))
        u = self._u(i, np.concatenate(pts))
        return float(u.min()), float(u.max())

    def _strip_limit(self, i: int, side: int, p0: float, p1: float) -> float | None:
        """The fold curve's nearest point over [p0, p1] on that side (floats; None: no fold known)."""
        curve = self._curves.get((i, side))
        if curve is None:
            return None
        known = ~np.isnan(curve)
        phis = np.concatenate([[p0, p1], self._phi_grid[(self._phi_grid > p0) & (self._phi_grid < p1)]])
        star = np.interp(phis, self._phi_grid[known], curve[known])
        return float(star.min() if side > 0 else star.max())

    def _strip_cover(self, i: int, start, curves, s_lo: float, s_far: float):
        """(links, joins, strips) of leg i: strips of phi from the centre's outwards, halved near the fold."""
        u0, home = start
        phi0 = self.centre[2]
        lo, hi = self._phis(s_far * (1 + self.tol))
        todo_up = [(phi0, phi0 + (hi - phi0) / 2), (phi0 + (hi - phi0) / 2, hi)]
        todo_down = [(phi0 - (phi0 - lo) / 2, phi0), (lo, phi0 - (phi0 - lo) / 2)]
        strips = {}
        links: list[Cell] = []
        for todo, toward in ((todo_up, 1), (todo_down, -1)):
            before = None                      # the last strip built, next to this one
            while todo:
                if len(strips) > MAX_STRIPS:
                    return None
                p0, p1 = todo.pop(0)
                need = self._strip_range(i, p0, p1, s_lo, s_far)
                chain = None
                if need is not None:
                    # near the fold a wide strip fails too: the roots move with phi, and the cell must hold
                    # one of them over the whole strip
                    rest = ((p0, p1),)
                    if before is None:
                        first = self._start(i, u0, rest, self._home_tight(i, home, u0))
                    else:
                        first = self._strip_start(i, before, p0 if toward > 0 else p1, rest, need)
                    chain = None if first is None else self._grow(i, p0, p1, first, need, s_lo, s_far)
                if chain is None:
                    if p1 - p0 < 1e-9 * max(1.0, abs(p0)):
                        return None
                    mid = midpoint(p0, p1)
                    todo[:0] = [(p0, mid), (mid, p1)] if toward > 0 else [(mid, p1), (p0, mid)]
                    continue
                strips[p0, p1] = chain
                links.extend(chain)
                before = chain
        cover = self._cover(i, links)
        return None if cover is None else (*cover, strips)

    def _grow(self, i: int, p0: float, p1: float, first: Cell, need, s_lo: float, s_far: float, depth: int = 0):
        """Links over the strip [p0, p1] from ``first`` out to ``need``; where they stop short (the strip too wide
        near the fold for one cell to hold the root over it), on in each half of the strip from there."""
        links, stuck = self._reach_out(i, ((p0, p1),), first, *need)
        if not stuck:
            return links
        if depth >= 12 or p1 - p0 < 1e-9 * max(1.0, abs(p0)):
            return None
        out = list(links)
        mid = midpoint(p0, p1)
        for side in stuck:
            last = links[-1] if side > 0 else links[0]
            a = last.over.hi[0] if side > 0 else last.over.lo[0]
            h = (last.over.hi[0] - last.over.lo[0]) / 2
            for q0, q1 in ((p0, mid), (mid, p1)):
                half = self._strip_range(i, q0, q1, s_lo, s_far)
                if half is None:
                    return None
                got = None
                for _ in range(8):
                    got = self._next(i, a, a + side * h, ((q0, q1),), last)
                    if got is not None:
                        break
                    h /= 4
                if got is None:
                    return None
                target = (a, half[1]) if side > 0 else (half[0], a)
                more = self._grow(i, q0, q1, got[1], target, s_lo, s_far, depth + 1)
                if more is None:
                    return None
                out.extend(more)
        return tuple(out)

    def _home_tight(self, i: int, home: Cell, u0: float):
        """The home cell's root at the leg point (u0, the centre's phi), tight: the home strips start from it."""
        return self._entry(i, home, (u0, self.centre[2]))

    def _strip_range(self, i: int, p0: float, p1: float, s_lo: float, s_far: float):
        """What the strip's chain must hold along w1, or None if the zone in it comes too near a fold."""
        need = list(self._strip_need(i, p0, p1, s_lo))
        beyond = self._strip_need(i, p0, p1, s_far)
        u0 = self._u0[i]
        for n, sd in ((0, -1), (1, 1)):
            u_f = self._strip_limit(i, sd, p0, p1)
            if u_f is not None:
                if (need[n] - u_f) * sd >= 0:
                    return None
                need[n] += 0.75 * (u_f - need[n])
            else:
                need[n] += sd * self.margin * abs(need[n] - u0)
                need[n] = min(need[n], beyond[n]) if sd < 0 else max(need[n], beyond[n])
        return tuple(need)

    def _strip_start(self, i: int, before, t: float, rest, need):
        """A posture cell over a small box of the new strip, at its phi end t shared with the last strip, holding
        the last strip's root there."""
        at_t = [c for c in before if c.over.lo[1] <= t <= c.over.hi[1]]
        if not at_t:
            return None
        lo, hi = min(c.over.lo[0] for c in at_t), max(c.over.hi[0] for c in at_t)
        u = min(max(self._u0[i], lo, need[0]), hi, need[1])
        link = next((c for c in at_t if c.over.lo[0] <= u <= c.over.hi[0]), None)
        root = None if link is None else self._entry(i, link, (u, t))
        return None if root is None else self._start(i, u, rest, root)

    # -- the fold past the witness's strip -----------------------------------------------------
    def _strip_fold(self, i: int, side: int, covers, curve, s_fold: float) -> LegFold | None:
        """The witness on the segment towards where the zone first passes the fold curve, a little past it, and
        the fold box past the chain of its strip."""
        pts = self._points(s_fold * (1 + self.tol / 8))
        past = self._past(curve, side, pts, i)
        far = pts[int(np.argmax(past))]
        c = np.array(self.centre)
        lo, hi = 0.0, 2.0
        for _ in range(80):
            mid = (lo + hi) / 2
            if self._past(curve, side, (c + mid * (far - c))[None, :], i)[0] >= 0:
                hi = mid
            else:
                lo = mid
        links = covers[i][0]
        for push in (1 / 8, 1 / 4, 1 / 2):
            pose = tuple(float(v) for v in c + hi * (1 + push * self.tol) * (far - c))
            if not self.X0.contains(pose):
                continue
            u_w = float(self.kernel.legs[i].image_at(pose)[0].mid())
            # the cover's farthest link at the witness's phi: the fold box goes on from it
            at_phi = [c for c in links if c.over.lo[1] <= pose[2] <= c.over.hi[1]]
            if not at_phi:
                continue
            last = max(at_phi, key=lambda c: c.over.hi[0]) if side > 0 else min(at_phi, key=lambda c: c.over.lo[0])
            a = last.over.hi[0] if side > 0 else last.over.lo[0]
            if (u_w - a) * side <= 0:
                continue
            # the box holds the segment's last 4/1024 (the links near the fold are far narrower than a piece,
            # in w1 and in phi), entered from every link it meets
            back = tuple(float(v) for v in c + (1 - 4 / 1024) * (np.array(pose) - c))
            u_back = float(self.kernel.legs[i].image_at(back)[0].mid())
            pad = abs(pose[2] - back[2]) / 16
            rest = ((min(last.over.lo[1], back[2] - pad, pose[2] - pad), max(last.over.hi[1], back[2] + pad,
                                                                            pose[2] + pad)),)
            near = a - side * max(8 * abs(u_w - a), 1.25 * abs(u_w - u_back))
            cert = self.certifiers[i]
            for scale in (1.0, 2.0, 0.5):
                b = u_w + side * abs(u_w - a) * scale
                W = self._box(min(near, b), max(near, b), rest)
                got = self._fold_cell(i, links, last, a, W)
                if got is None:
                    continue
                fold, entries = got
                count = cert.count_at(pose, fold.lo, fold.hi)
                if count is None or count.count != 0:
                    continue
                plain = [cv[0] for cv in covers]
                pieces = next((n for n in (1024, 4096) if self.kernel.segment_in_covers(
                    plain, self.centre, pose, n, fold=(i, fold))), None)
                if pieces is None:
                    continue
                return LegFold(self._size(pose), i, fold, entries, count, pieces, ())
        return None
