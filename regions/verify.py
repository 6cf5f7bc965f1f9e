"""An independent checker for region maps: re-prove every claim from what the map stores.

It shares with the engine only the formulas (the generated evaluators of
``symbolic._generated``), the ball helpers of ``certify.interval`` and the
box of ``certify.box``; the search, its enclosures and its heuristics are
not used.  It runs at a higher Arb precision than the run, and where one
enclosure over a box is too wide it covers the box by sub-boxes (or the
curvature cell by sub-cells) and proves the claim on each: a claim over a box
is proven when it is proven on a cover of it.  Nothing is searched for:
every interval, sign and witness it checks is read from the map.

What is checked, leaf by leaf (the first failure is reported, with its leaf):

* the leaves tile ``X0``: each leaf's bounds are what its bisection path from
  ``X0`` gives, the paths are prefix-free and their volumes add up to 1;
* per leg, the cells partition the curvature range; a ``free`` cell has g of
  the stated sign on leaf x cell; a ``posture`` cell has dg/dk of the stated
  sign on it and g of opposite strict signs at its two ends (exactly one root
  for every pose, no type I there); its ``hull`` has the same end signs;
  a ``fold`` has strictly signed ends and root counts at its two witness
  poses, counted here, that differ; a ``limit`` cell touches a curvature
  limit, is monotone, and holds one root at one witness and none at the other;
* the modes are exactly the products of the legs' non-free cells (or the
  run's ``postures`` selection); ``regular`` has det J of the stated sign
  along the three postures over the leaf; ``type2`` has det J of the two
  stated signs at its two witness poses; ``type1``/``limit`` contain a
  fold/limit cell; ``unreachable`` has a posture whose stroke is outside its
  limits over the leaf.
"""

from __future__ import annotations

from fractions import Fraction
from itertools import product
from math import prod

from flint import arb
from pcr_certify.certify.box import Box, box_from_path
from pcr_certify.certify.interval import ARB, ball, lower, midpoint, precision, sign, upper
from pcr_certify.symbolic import _generated

from .mapfile import (
    MAX_PRECISION,
    MapError,
    box_bounds,
    integer,
    leaf_from_json,
    number,
    postures_index,
    robot_from_map,
)

EXTRA_BITS = 32          # verify above the run's precision
MAX_DEPTH = 4            # how finely a claim's box may be covered


class VerifyError(Exception):
    def __init__(self, where: str, why: str):
        self.where, self.why = where, why
        super().__init__(f"{where}: {why}")


def _balls(v):
    return tuple(e if isinstance(e, arb) else arb(e) for e in (v if isinstance(v, tuple) else (v,)))


class _Leg:
    """One leg's generated functions with its parameters as balls."""

    def __init__(self, leg):
        w = leg.word
        self.leg = leg
        self.grad = getattr(_generated, f"{w}_closure_gradient")
        self.hess = getattr(_generated, f"{w}_closure_hessian")
        self.stroke = getattr(_generated, f"{w}_stroke_gradient", None)
        p, q = getattr(_generated, f"{w}_FACTOR")
        self.c = arb(p) / q
        self.params = tuple(ball(lo, hi) for lo, hi in leg.parameter_ranges())   # tolerances: every robot in them

    def gradient(self, X, K):
        return _balls(self.grad(ARB, *X, K, *self.params))

    def hessian(self, X, K):
        return _balls(self.hess(ARB, *X, K, *self.params))


def _box_balls(lo, hi):
    X = tuple(ball(a, b) for a, b in zip(lo, hi))
    c = tuple(midpoint(a, b) if b > a else a for a, b in zip(lo, hi))
    return X, c, tuple(x - ci for x, ci in zip(X, c))


def _g_range(leg: _Leg, lo, hi, k_lo, k_hi) -> arb:
    """g over [lo, hi] x [k_lo, k_hi]: natural extension intersected with the mean value form."""
    if lo == hi and k_lo == k_hi:
        return leg.gradient(tuple(arb(v) for v in lo), arb(k_lo))[0]
    X, c, d = _box_balls(lo, hi)
    K = ball(k_lo, k_hi)
    kc = midpoint(k_lo, k_hi) if k_hi > k_lo else k_lo
    g = leg.gradient(X, K)
    gc = leg.gradient(tuple(arb(v) for v in c), arb(kc))[0]
    mv = gc + sum((gi * di for gi, di in zip(g[1:], (*d, K - kc))), arb(0))
    return g[0].intersection(mv) if g[0].overlaps(mv) else g[0]


def _gk_range(leg: _Leg, lo, hi, k_lo, k_hi) -> arb:
    X, c, d = _box_balls(lo, hi)
    K = ball(k_lo, k_hi)
    kc = midpoint(k_lo, k_hi) if k_hi > k_lo else k_lo
    natural = leg.gradient(X, K)[4]
    h = leg.hessian(X, K)
    row = (h[3], h[6], h[8], h[9])       # d(g_k)/d(x, y, phi, k)
    gkc = leg.gradient(tuple(arb(v) for v in c), arb(kc))[4]
    mv = gkc + sum((r * di for r, di in zip(row, (*d, K - kc))), arb(0))
    return natural.intersection(mv) if natural.overlaps(mv) else natural


def _halves(lo, hi, scale=None):
    """Split a pose box across its widest side, relative to ``scale`` (the claim's box) if given."""
    scale = scale or (1.0, 1.0, 1.0)
    a = max(range(3), key=lambda i: (hi[i] - lo[i]) / scale[i])
    m = midpoint(lo[a], hi[a])
    left_hi, right_lo = list(hi), list(lo)
    left_hi[a] = m
    right_lo[a] = m
    return (lo, tuple(left_hi)), (tuple(right_lo), hi)


def _covered(test, lo, hi, depth=0, scale=None) -> bool:
    """test(lo, hi) on the pose box, or on a cover of it by halves, up to MAX_DEPTH.

    Halves are cut across the side widest relative to the claim's own box, so
    that metres and radians take turns: three levels make the 2 x 2 x 2 cover.
    """
    if scale is None:
        scale = tuple((h - l) or 1.0 for l, h in zip(lo, hi))
    if test(lo, hi):
        return True
    if depth >= MAX_DEPTH or lo == hi:
        return False
    return all(_covered(test, a, b, depth + 1, scale) for a, b in _halves(lo, hi, scale))


def _sign_on(leg, lo, hi, k_lo, k_hi, want: int, of="g", depth=0) -> bool:
    """g (or dg/dk) has sign `want` on box x [k_lo, k_hi], on a cover in k and pose if need be."""
    rng = (_g_range if of == "g" else _gk_range)(leg, lo, hi, k_lo, k_hi)
    if sign(rng) == want:
        return True
    if depth >= 2 * MAX_DEPTH:
        return False
    if k_hi > k_lo and (depth % 2 == 0 or lo == hi):
        m = midpoint(k_lo, k_hi)
        return all(_sign_on(leg, lo, hi, a, b, want, of, depth + 1) for a, b in ((k_lo, m), (m, k_hi)))
    return all(_sign_on(leg, a, b, k_lo, k_hi, want, of, depth + 1) for a, b in _halves(lo, hi))


def _signed(leg, lo, hi, k) -> bool:
    """g at curvature k proven nonzero (of either sign) over the pose box."""
    return _sign_on(leg, lo, hi, k, k, 1) or _sign_on(leg, lo, hi, k, k, -1)


def _count_at(leg: _Leg, pose, k_lo, k_hi, budget=512) -> int | None:
    """Roots of g(pose, .) in [k_lo, k_hi], counted by bisection into free and monotone pieces."""
    stack, count = [(k_lo, k_hi)], 0
    while stack:
        budget -= 1
        if budget < 0:
            return None
        a, b = stack.pop()
        if sign(_g_range(leg, pose, pose, a, b)):
            continue
        s = sign(_gk_range(leg, pose, pose, a, b))
        if s:
            ga, gb = (sign(_g_range(leg, pose, pose, k, k)) for k in (a, b))
            if ga and gb:
                count += ga != gb
                continue
        m = midpoint(a, b)
        if not a < m < b:
            return None
        stack += [(a, m), (m, b)]
    return count


def _root_ball(leg: _Leg, pose, k_lo, k_hi, s) -> arb:
    """The unique root in a posture cell at one pose: interval Newton, bisection where it stalls."""
    P = tuple(arb(v) for v in pose)
    for _ in range(40):
        width = k_hi - k_lo
        if width <= 1e-12 * max(1.0, abs(k_lo), abs(k_hi)):
            break
        m = midpoint(k_lo, k_hi)
        gm = leg.gradient(P, arb(m))[0]
        gk = leg.gradient(P, ball(k_lo, k_hi))[4]
        if sign(gk):
            N = arb(m) - gm / gk        # holds the root: m - g(m) / g_k(xi)
            new_lo, new_hi = max(k_lo, lower(N)), min(k_hi, upper(N))
            if new_lo <= new_hi and new_hi - new_lo <= 0.5 * width:
                k_lo, k_hi = new_lo, new_hi
                continue
        sm = sign(gm)
        if not sm:
            break
        k_lo, k_hi = (k_lo, m) if sm == s else (m, k_hi)
    return ball(k_lo, k_hi)


def _hull(leg: _Leg, lo, hi, cell, start=None) -> tuple[float, float]:
    """A hull of the posture's root over the box.

    g is monotone in k on the cell (sign ``cell.sign`` of dg/dk, proven by the
    leg check), so [a, b] holds the root at every pose of the box as soon as
    g(X, a) has sign -s and g(X, b) sign s.  ``start`` (the map's own hull, or
    the leaf's hull for a piece of a cover) is used when it passes that test;
    otherwise bisection from the cell's ends.  Then interval Newton.
    """
    s = cell.sign
    if start is not None and cell.lo <= start[0] <= start[1] <= cell.hi and \
            sign(_g_range(leg, lo, hi, start[0], start[0])) == -s and \
            sign(_g_range(leg, lo, hi, start[1], start[1])) == s:
        a, b = start
    else:
        a, b = _bisected_hull(leg, lo, hi, cell)
    # interval Newton: for every pose p, r(p) = m - g(p, m) / g_k(p, xi) with xi in [a, b]
    for _ in range(3):
        m = midpoint(a, b)
        gk = _gk_range(leg, lo, hi, a, b)
        if not sign(gk):
            break
        N = arb(m) - _g_range(leg, lo, hi, m, m) / gk
        new_a, new_b = max(a, lower(N)), min(b, upper(N))
        if not new_a <= new_b or new_b - new_a > 0.9 * (b - a):
            break
        a, b = new_a, new_b
    return a, b


def _bisected_hull(leg: _Leg, lo, hi, cell) -> tuple[float, float]:
    a, b, s = cell.lo, cell.hi, cell.sign
    for _ in range(30):                  # while the midpoint is off the root range, halve
        m = midpoint(a, b)
        sm = sign(_g_range(leg, lo, hi, m, m))
        if not sm:
            break
        a, b = (a, m) if sm == s else (m, b)
    for _ in range(8):                   # then pull each end in
        m = midpoint(a, 0.5 * (a + b))
        if sign(_g_range(leg, lo, hi, m, m)) == -s:
            a = m
        m = midpoint(0.5 * (a + b), b)
        if sign(_g_range(leg, lo, hi, m, m)) == s:
            b = m
    return a, b


def _det_sign_over(legs, cells, lo, hi, cache: dict) -> int:
    """The sign of det J along three postures over a pose box (0 when not proven on this box)."""
    X, c, d = _box_balls(lo, hi)
    rows, drows_z, drows_k, k_off, rows_c, dk_dz = [], [], [], [], [], []
    for i, (leg, cell) in enumerate(zip(legs, cells)):
        key = (i, cell.lo, cell.hi, lo, hi)
        if key not in cache:
            # the first box asked about is the leaf itself: its hull seeds those of a cover's pieces
            leaf_key = ("leaf", i, cell.lo, cell.hi)
            hull = _hull(leg, lo, hi, cell, cache.get(leaf_key, cell.tight))
            cache.setdefault(leaf_key, hull)
            cache[key] = (hull, _root_ball(leg, c, *hull, cell.sign))
        (t_lo, t_hi), kc = cache[key]
        T = ball(t_lo, t_hi)
        g = leg.gradient(X, T)
        h = leg.hessian(X, T)
        rows.append([leg.c * g[1 + j] for j in range(3)])
        # d row_j / d z at fixed k (z = x, y, phi) and d row_j / dk, from the Hessian
        idx = {(0, 0): 0, (0, 1): 1, (0, 2): 2, (0, 3): 3, (1, 1): 4, (1, 2): 5, (1, 3): 6, (2, 2): 7, (2, 3): 8,
               (3, 3): 9}
        H = lambda i, j: h[idx[(min(i, j), max(i, j))]]  # noqa: E731
        drows_z.append([[leg.c * H(j, z) for j in range(3)] for z in range(3)])
        drows_k.append([leg.c * H(j, 3) for j in range(3)])
        k_off.append(T - kc)
        # k(p) is C^1 on the box (dg/dk proven nonzero): dk/dz = -g_z / g_k, over X x T
        dk_dz.append([-g[1 + z] / g[4] for z in range(3)])
        gc = leg.gradient(tuple(arb(v) for v in c), kc)
        rows_c.append([leg.c * gc[1 + j] for j in range(3)])
    flat = [v for r in rows for v in r]
    natural = _generated.det3(ARB, *flat)
    cof = _generated.cofactors3(ARB, *flat)
    at_c = _generated.det3(ARB, *(v for r in rows_c for v in r))
    # (1) mean value form in (x, y, phi, k1, k2, k3): (p, k(p)) and (c, k(c)) both lie in X x T
    terms = at_c
    for z in range(3):
        dz = sum((drows_z[i][z][j] * cof[3 * i + j] for i in range(3) for j in range(3)), arb(0))
        terms = terms + dz * d[z]
    for i in range(3):
        dk = sum((drows_k[i][j] * cof[3 * i + j] for j in range(3)), arb(0))
        terms = terms + dk * k_off[i]
    D = _meet(natural, terms)
    if sign(D):
        return sign(D)
    # (1b) the same along the postures: det J(p, k(p)) is a function of the pose alone, and its
    # total derivative is sum_ij cof_ij (d row_ij/dz + d row_ij/dk_i dk_i/dz)
    total = at_c
    for z in range(3):
        dz = sum(((drows_z[i][z][j] + drows_k[i][j] * dk_dz[i][z]) * cof[3 * i + j]
                  for i in range(3) for j in range(3)), arb(0))
        total = total + dz * d[z]
    D = _meet(D, total)
    if sign(D):
        return sign(D)
    # (2) det is multilinear in its rows r_i + v_i (r_i at the centre, v_i the variation over the
    # box): D = D(r) + sum_i cof(r)_i . v_i + (products of two or three variations), exactly.
    cof_c = _generated.cofactors3(ARB, *(v for r in rows_c for v in r))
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
        second = second + _generated.det3(ARB, *(v for r in rows2 for v in r))
    third = _generated.det3(ARB, *(v for r in variation for v in r))
    return sign(_meet(D, at_c + first + second + third))


def _meet(a: arb, b: arb) -> arb:
    """Two enclosures of one value: their intersection."""
    return a.intersection(b) if a.overlaps(b) else a


def _pose_det(legs, lo, hi):
    """det J of a design whose rows ignore k, over a pose box: (enclosure, gradient enclosures)."""
    X, c, d = _box_balls(lo, hi)
    k0 = arb(0)
    rows, drows, rows_c = [], [], []
    for leg in legs:
        g = leg.gradient(X, k0)
        h = leg.hessian(X, k0)
        H = ((h[0], h[1], h[2]), (h[1], h[4], h[5]), (h[2], h[5], h[7]))   # d(g_j)/d(z), j, z in x, y, phi
        rows += [leg.c * g[1 + j] for j in range(3)]
        drows.append([[leg.c * H[j][z] for j in range(3)] for z in range(3)])
        gc = leg.gradient(tuple(arb(v) for v in c), k0)
        rows_c += [leg.c * gc[1 + j] for j in range(3)]
    cof = _generated.cofactors3(ARB, *rows)
    grad = [sum((drows[i][z][j] * cof[3 * i + j] for i in range(3) for j in range(3)), arb(0)) for z in range(3)]
    mv = _generated.det3(ARB, *rows_c) + sum((g * dz for g, dz in zip(grad, d)), arb(0))
    natural = _generated.det3(ARB, *rows)
    return (natural.intersection(mv) if natural.overlaps(mv) else natural), grad


def _pose_det_sign_over(legs, lo, hi) -> int:
    """Its sign over the box; where it is monotone along some axes, from the two extreme faces."""
    D, grad = _pose_det(legs, lo, hi)
    if sign(D):
        return sign(D)
    s = [sign(g) for g in grad]
    if not any(s):
        return 0
    low = (tuple(hi[a] if s[a] < 0 else lo[a] for a in range(3)), tuple(lo[a] if s[a] > 0 else hi[a] for a in range(3)))
    high = (tuple(hi[a] if s[a] > 0 else lo[a] for a in range(3)), tuple(lo[a] if s[a] < 0 else hi[a] for a in range(3)))
    s_low, s_high = sign(_pose_det(legs, *low)[0]), sign(_pose_det(legs, *high)[0])
    return s_low if s_low == s_high else 0


def _check_type2_only(legs, leaf, where: str) -> None:
    """A leaf of a type2_only map: det J (a function of the pose) has the claimed sign, or both."""
    if leaf.legs or len(leaf.modes) != 1 or leaf.modes[0].postures is not None:
        raise VerifyError(where, "a type2_only leaf has no legs and one mode for every posture")
    m, box = leaf.modes[0], leaf.box
    here = f"{where} ({m.status})"
    if m.status == "regular":
        if m.sign not in (1, -1) or not _covered(lambda a, b: _pose_det_sign_over(legs, a, b) == m.sign,
                                                 box.lo, box.hi):
            raise VerifyError(here, f"det J not proven of sign {m.sign:+d} over the leaf")
    elif m.status == "type2":
        if not m.witness or {s for _, s in m.witness} != {1, -1}:
            raise VerifyError(here, "a type2 claim needs two witnesses of opposite signs")
        for pose, s in m.witness:
            if not _inside(box, pose) or sign(_pose_det(legs, pose, pose)[0]) != s:
                raise VerifyError(here, f"det J at witness {list(pose)} not proven of sign {s:+d}")
    elif m.status != "undecided":
        raise VerifyError(here, "a type2_only map has regular, type2 and undecided leaves only")


def _det_sign_at(legs, cells, pose) -> int:
    rows = []
    for leg, cell in zip(legs, cells):
        k = _root_ball(leg, pose, cell.lo, cell.hi, cell.sign)
        g = leg.gradient(tuple(arb(v) for v in pose), k)
        rows += [leg.c * g[1 + j] for j in range(3)]
    return sign(_generated.det3(ARB, *rows))


def _inside(box: Box, pose) -> bool:
    return all(lo <= p <= hi for lo, p, hi in zip(box.lo, pose, box.hi))


def _check_leg(leg: _Leg, box: Box, cells, where: str) -> None:
    lo, hi = box.lo, box.hi
    k_lo, k_hi = leg.leg.k_range
    if not cells or cells[0].lo != k_lo or cells[-1].hi != k_hi:
        raise VerifyError(where, f"cells do not span the curvature range [{k_lo!r}, {k_hi!r}]")
    for a, b in zip(cells, cells[1:]):
        if a.hi != b.lo:
            raise VerifyError(where, f"cells [{a.lo!r}, {a.hi!r}] and [{b.lo!r}, {b.hi!r}] do not abut")
    for j, cell in enumerate(cells):
        here = f"{where}, cell {j} [{cell.lo!r}, {cell.hi!r}] ({cell.kind})"
        if not cell.lo < cell.hi:
            raise VerifyError(here, "empty cell")
        if cell.kind == "free":
            if cell.sign not in (1, -1) or not (_sign_on(leg, lo, hi, cell.lo, cell.hi, cell.sign)
                                                or _monotone_without_root(leg, lo, hi, cell)):
                raise VerifyError(here, "g not proven of the stated sign (a posture may hide here)")
        elif cell.kind == "posture":
            s = cell.sign
            if s not in (1, -1) or not _sign_on(leg, lo, hi, cell.lo, cell.hi, s, of="dg/dk"):
                raise VerifyError(here, "dg/dk not proven of the stated sign")
            t_lo, t_hi = cell.tight
            if not cell.lo <= t_lo <= t_hi <= cell.hi:
                raise VerifyError(here, "the hull is not inside its cell")
            for k, want in ((cell.lo, -s), (cell.hi, s), (t_lo, -s), (t_hi, s)):
                if not _sign_on(leg, lo, hi, k, k, want):
                    raise VerifyError(here, f"g at k = {k!r} not proven of sign {want:+d}")
        elif cell.kind in ("fold", "limit"):
            if not cell.witness or len(cell.witness) != 2:
                raise VerifyError(here, "no witness poses")
            (p1, n1), (p2, n2) = cell.witness
            if not (_inside(box, p1) and _inside(box, p2)):
                raise VerifyError(here, "a witness pose lies outside the leaf")
            if cell.kind == "fold":
                if not all(_signed(leg, lo, hi, k) for k in (cell.lo, cell.hi)):
                    raise VerifyError(here, "g at the cell's ends not proven nonzero")
            else:
                at_lo, at_hi = cell.lo == k_lo, cell.hi == k_hi
                inner = cell.hi if at_lo else cell.lo
                if at_lo == at_hi or cell.sign not in (1, -1) \
                        or not _sign_on(leg, lo, hi, cell.lo, cell.hi, cell.sign, of="dg/dk") \
                        or not _signed(leg, lo, hi, inner):
                    raise VerifyError(here, "not a monotone cell at a curvature limit with a signed inner end")
                if sorted((n1, n2)) != [0, 1]:
                    raise VerifyError(here, "a limit crossing needs counts 0 and 1")
            c1, c2 = _count_at(leg, p1, cell.lo, cell.hi), _count_at(leg, p2, cell.lo, cell.hi)
            if c1 != n1 or c2 != n2 or n1 == n2:
                raise VerifyError(here, f"root counts at the witnesses are {c1}, {c2}, not {n1}, {n2} (and must differ)")
        elif cell.kind != "unresolved":
            raise VerifyError(here, "unknown cell kind")


def _monotone_without_root(leg: _Leg, lo, hi, cell) -> bool:
    """g monotone in k on the cell (dg/dk of one sign) with g of the cell's sign at both ends: no root."""
    return (any(_sign_on(leg, lo, hi, cell.lo, cell.hi, s, of="dg/dk") for s in (1, -1))
            and all(_sign_on(leg, lo, hi, k, k, cell.sign) for k in (cell.lo, cell.hi)))


def _stroke_outside(leg: _Leg, box: Box, cell) -> bool:
    limits = leg.leg.stroke_limits
    if limits is None or leg.stroke is None:
        return False
    X, _, _ = _box_balls(box.lo, box.hi)
    s = _balls(leg.stroke(ARB, *X, ball(*cell.tight), *leg.params))[0]
    return bool(s < arb(limits[0]) or s > arb(limits[1]))


def _check_modes(legs, leaf, selection, where: str) -> None:
    opens = [[c for c in cells if c.kind != "free"] for cells in leaf.legs]
    sizes = [len(o) for o in opens]
    seen = [m.postures for m in leaf.modes]
    if selection is None:
        # the product is only built once the map lists as many modes (thousands of cells per leg would
        # otherwise make billions of them before the comparison)
        expected = set(product(*map(range, sizes))) if len(seen) == prod(sizes) else None
    else:
        expected = {idx for idx in selection if all(0 <= i < n for i, n in zip(idx, sizes))}
    if expected is None or len(seen) != len(set(seen)) or set(seen) != expected:
        raise VerifyError(where, "the modes listed are not the products of the legs' postures")
    box = leaf.box
    cache: dict = {}
    for m in leaf.modes:
        cells = [opens[i][j] for i, j in enumerate(m.postures)]
        kinds = {c.kind for c in cells}
        here = f"{where}, mode {list(m.postures)} ({m.status})"
        if m.status == "undecided":
            continue
        if m.status == "type1":
            if "fold" not in kinds:
                raise VerifyError(here, "no proven fold among its postures")
        elif m.status == "limit":
            if "limit" not in kinds:
                raise VerifyError(here, "no proven limit crossing among its postures")
        elif m.status == "unreachable":
            if kinds != {"posture"} or not any(_stroke_outside(lg, box, c) for lg, c in zip(legs, cells)):
                raise VerifyError(here, "no posture proven outside its stroke limits")
        elif m.status == "regular":
            if kinds != {"posture"} or m.sign not in (1, -1):
                raise VerifyError(here, "a regular mode needs three proven postures and a sign")
            if not _covered(lambda a, b: _det_sign_over(legs, cells, a, b, cache) == m.sign, box.lo, box.hi):
                raise VerifyError(here, f"det J not proven of sign {m.sign:+d} over the leaf")
        elif m.status == "type2":
            if kinds != {"posture"} or not m.witness or len(m.witness) != 2:
                raise VerifyError(here, "a type2 claim needs three proven postures and two witnesses")
            signs = set()
            for pose, s in m.witness:
                if not _inside(box, pose) or _det_sign_at(legs, cells, pose) != s:
                    raise VerifyError(here, f"det J at witness {list(pose)} not proven of sign {s:+d}")
                signs.add(s)
            if signs != {1, -1}:
                raise VerifyError(here, "the witnesses must have opposite signs")
        else:
            raise VerifyError(here, "unknown status")


def check_tiling(root: Box, leaves, ratio: float) -> None:
    total = Fraction(0)
    paths = sorted(lf.box.path for lf in leaves)
    for a, b in zip(paths, paths[1:]):
        if b.startswith(a):
            raise VerifyError(f"leaf {b!r}", f"overlaps leaf {a!r}")
    for lf in leaves:
        try:
            expected = box_from_path(root, lf.box.path, ratio)
        except ValueError as exc:
            raise VerifyError(f"leaf {lf.box.path!r}", str(exc)) from None
        if expected.lo != lf.box.lo or expected.hi != lf.box.hi:
            raise VerifyError(f"leaf {lf.box.path!r}", "bounds are not those of its bisection path")
        total += Fraction(1, 2 ** len(lf.box.path))
    if total != 1:
        known = set(paths)
        prefixes = {p[:n] for p in paths for n in range(len(p))}
        for p in paths:
            if p:
                sibling = p[:-1] + p[-1].swapcase()
                if sibling not in known and sibling not in prefixes:
                    raise VerifyError(f"leaf {sibling!r}", "missing: its box is covered by no leaf")
        raise VerifyError("leaves", f"do not tile X0 (they cover {float(total):.6g} of it)")


def _read_head(doc: dict, path):
    """Everything the checks read but the leaves, typed and shaped (MapError otherwise): robot, X0, settings."""
    if not isinstance(doc, dict):
        raise MapError(path, "(document)", "a JSON object")
    for key in ("engine", "robot", "X0"):
        if key not in doc:
            raise MapError(path, key, "a value (the key is missing)")
    robot = robot_from_map(doc["robot"], path)
    root = Box(*box_bounds(doc["X0"], path, "X0"))
    engine = doc["engine"]
    if not isinstance(engine, dict) or not isinstance(engine.get("settings") or {}, dict):
        raise MapError(path, "engine.settings", "a JSON object")
    raw = engine.get("settings") or {}
    selection = raw.get("postures")
    if selection is not None:
        if not isinstance(selection, list):
            raise MapError(path, "engine.settings.postures", "null or a list of [i, j, k] posture indices")
        selection = {postures_index(p, path, f"engine.settings.postures[{n}]") for n, p in enumerate(selection)}
    ratio = number(raw.get("split_ratio", 0.5), path, "engine.settings.split_ratio")
    if not 0 < ratio < 1:
        raise MapError(path, "engine.settings.split_ratio", f"a ratio strictly between 0 and 1, got {ratio!r}")
    type2_only = raw.get("type2_only")
    if type2_only is not None and not isinstance(type2_only, bool):
        raise MapError(path, "engine.settings.type2_only", "true, false or null")
    settings = {"postures": selection, "split_ratio": ratio, "type2_only": bool(type2_only),
                "precision": integer(raw.get("precision", 53), path, "engine.settings.precision", 2, MAX_PRECISION)}
    return robot, root, settings


def _check_leaf(legs, leaf, n: int, selection, type2_only: bool) -> None:
    where = f"leaf {n} (path {leaf.box.path!r})"
    if type2_only:
        _check_type2_only(legs, leaf, where)
        return
    if len(leaf.legs) != 3:
        raise VerifyError(where, "three legs expected")
    for i, (leg, cells) in enumerate(zip(legs, leaf.legs)):
        _check_leg(leg, leaf.box, cells, f"{where}, leg {i + 1}")
    _check_modes(legs, leaf, selection, where)


_JOB: dict = {}


def _check_chunk(chunk) -> tuple[int, str, str] | None:
    """Worker side: the first failing leaf of a chunk of (index, leaf) as (index, where, why), or None."""
    job = _JOB
    for n, leaf in chunk:
        with precision(max(job["bits"], leaf.precision) + EXTRA_BITS):
            try:
                _check_leaf(job["legs"], leaf, n, job["selection"], job["type2_only"])
            except VerifyError as exc:
                return n, exc.where, exc.why
    return None


def verify_document(doc: dict, path="<map>", progress=None, workers: int = 1) -> dict:
    """Check a map document held in memory (see ``verify_stream``)."""
    if not isinstance(doc, dict):
        raise MapError(path, "(document)", "a JSON object")
    if not isinstance(doc.get("leaves"), list):
        raise MapError(path, "leaves", "a list")
    return verify_stream({k: v for k, v in doc.items() if k != "leaves"}, iter(doc["leaves"]), path, progress,
                         workers)


CHUNK = 64   # leaves per task when checking in parallel


def verify_stream(head: dict, leaves, path="<map>", progress=None, workers: int = 1) -> dict:
    """Check a map given as its head and an iterator of leaf objects; raise VerifyError at the first failing leaf.

    Leaves are read one at a time (``regions.mapfile.stream_map``), so a map
    need not fit in memory: only each leaf's box is kept, for the tiling
    check at the end.  With ``workers > 1`` chunks of leaves are checked by
    forked processes, a few chunks in flight at a time; the first failing
    leaf in map order is reported, as in a serial check.
    """
    robot, root, settings = _read_head(head, path)
    selection = settings["postures"]
    run_bits = settings["precision"]
    legs = [_Leg(leg) for leg in robot.legs]
    type2_only = settings["type2_only"]
    if type2_only and getattr(_generated, f"{robot.design}_ROW_USES_K"):
        raise VerifyError("settings", f"type2_only, but det J of {robot.design_name} depends on the postures")
    boxes: list = []
    bits_seen = [run_bits]

    def parsed():
        for n, raw in enumerate(leaves):
            leaf = leaf_from_json(raw, path, f"leaves[{n}]")
            boxes.append(_BoxOnly(leaf.box))
            bits_seen.append(leaf.precision)
            yield n, leaf

    # each leaf is checked EXTRA_BITS above the run's precision, or above its own if it was escalated
    failures = []
    if workers > 1:
        import multiprocessing as mp

        _JOB.update(legs=legs, selection=selection, type2_only=type2_only, bits=run_bits)
        try:
            with mp.get_context("fork").Pool(workers) as pool:
                pending, chunk = [], []
                for n, leaf in parsed():
                    chunk.append((n, leaf))
                    if len(chunk) == CHUNK:
                        pending.append(pool.apply_async(_check_chunk, (chunk,)))
                        chunk = []
                    while len(pending) > 4 * workers:
                        r = pending.pop(0).get()
                        if r is not None:
                            failures.append(r)
                    if progress is not None:
                        progress(leaf)
                if chunk:
                    pending.append(pool.apply_async(_check_chunk, (chunk,)))
                failures += [r for r in (p.get() for p in pending) if r is not None]
        finally:
            _JOB.clear()
    else:
        for n, leaf in parsed():
            with precision(max(run_bits, leaf.precision) + EXTRA_BITS):
                try:
                    _check_leaf(legs, leaf, n, selection, type2_only)
                except VerifyError as exc:
                    failures.append((n, exc.where, exc.why))
                    break
            if progress is not None:
                progress(leaf)
    if failures:
        _, where, why = min(failures)
        raise VerifyError(where, why)
    check_tiling(root, boxes, settings["split_ratio"])
    return {"leaves": len(boxes), "precision": max(bits_seen) + EXTRA_BITS, "design": robot.design_name}


class _BoxOnly:
    """What the tiling check needs of a leaf: its box."""

    __slots__ = ("box",)

    def __init__(self, box):
        self.box = box


__all__ = ["VerifyError", "MapError", "verify_document", "verify_stream", "check_tiling"]
