"""Certified paths: the robot follows a polyline of poses in one working mode, or stops where it cannot.

A path is a list of poses joined by straight segments in (x, y, phi),
``p(u) = p_j + u (p_{j+1} - p_j)`` with u in [0, 1] (time-stamped rows map u
to t linearly).  The robot starts in one posture per leg at the first pose
(the home rule of kinematics.md applied there, or the root nearest given
curvatures) and follows each leg's root by continuity.

**What is proven, piece by piece.**  A segment is cut into pieces
``[u_a, u_b]`` (adaptively: halved on failure, doubled on success).  For a
piece, with P the ball enclosure of the exact segment points p([u_a, u_b]),
and for each leg a curvature interval ``K = [k_lo, k_hi]``:

1. dg/dk has one proven sign s over P x K, and g(p(u), k_lo), g(p(u), k_hi)
   have proven opposite signs for every u of the piece (a mean-value form
   in u): so for each u, K holds exactly one root k(u), a simple one, and
   by the implicit function theorem it is a continuous (analytic) function
   of u: no type I singularity (k_i = -c dg/dk != 0) on the piece;
2. K contains the interval proven at u_a to hold the followed root there
   (alone), so the root of the piece is the followed one: the postures
   chain from piece to piece;
3. K lies inside the curvature limits and the prismatic stroke over P x K
   inside the stroke limits: no joint limit met;
4. det J over P x K_1 x K_2 x K_3 has the proven sign of the mode: no type
   II singularity.

At u_b the root is contracted (1-D interval Newton at the point p(u_b)) to a
tight interval, the start of the next piece.  When every piece of every
segment passes, the path is certified: every pose of it is regular in the
one working mode it started in, with the curvatures printed at the
vertices (enclosures of the continued roots).

**Where it stops.**  At the first piece that cannot be proven, with

* ``type2``: two poses p(u_a), p(u_b) of the piece whose det J, on the
  followed postures (proven continuous between them by 1.), have proven
  opposite signs: det J = 0 between them;
* ``type1``: a fold proven by root counts: a curvature interval K_f that
  holds the followed root at p(u_a), no root at p(u_b), and no root on its
  two ends for any u of [u_a, u_b].  A root that stayed simple would
  continue (implicit function theorem) as a continuous k(u) inside K_f all
  the way to u_b, where K_f has none: so the followed root meets a double
  root, k_i = 0, in between;
* ``limit``: the followed root, continued by 1., starts inside the
  curvature limits and is proven outside them at u_b (or the stroke is);
* ``undecided``: nothing of the above could be proven on the piece at the
  smallest step (say so, with the piece).

A stop is reported only from a piece of at most ``STOP_STEP`` of its
segment (the pieces before it are certified), so the certified part of the
path (``last_regular``) reaches up close to the event; type II and limit
witnesses are narrowed further by bisection.

Floats steer (Newton continuation of the roots, where to cut); every claim
is an Arb proof from the exact doubles of the path's vertices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from flint import arb
from pcr_certify.symbolic import _generated
from pcr_certify.symbolic.postures import home_postures, leg_roots

from .data import Status
from .fk import LegBalls, count_roots, isolate_roots, simple_root_interval
from .interval import ARB, ball, lower, precision, sign, upper

__all__ = ["PathPoint", "PathResult", "certify_path", "PathError", "read_path"]

MIN_STEP = 2.0 ** -40         # smallest piece, as a fraction of a segment
STOP_STEP = 2.0 ** -20        # a stop is reported from a piece this small: the path is certified up close to it
MAX_PIECES = 100_000          # per path: past it, the rest is undecided


class PathError(ValueError):
    """A path that cannot be used (too short, times not increasing, a start curvature that is no root)."""


@dataclass
class PathPoint:
    """The followed postures at one vertex of the path, proven."""

    t: float
    pose: tuple[float, float, float]
    curvatures: list[tuple[float, float]]     # each leg's root, enclosed
    det_sign: int

    def as_json(self) -> dict:
        return {"t": self.t, "pose": list(self.pose), "curvatures": [list(k) for k in self.curvatures],
                "curvatures_mid": [0.5 * (a + b) for a, b in self.curvatures], "det_J_sign": self.det_sign}


@dataclass
class PathResult:
    status: Status                            # REGULAR: the whole path certified; else why it stopped
    start_postures: tuple[int | None, ...]    # posture index of each leg at the first pose (proven)
    det_sign: int                             # the mode's det J sign at the start
    points: list[PathPoint] = field(default_factory=list)    # every vertex reached
    pieces: int = 0
    stop: dict | None = None                  # where and why it stopped, with the witness

    @property
    def certified(self) -> bool:
        return self.status == Status.REGULAR

    def as_json(self) -> dict:
        return {"status": str(self.status), "certified": self.certified,
                "start_postures": list(self.start_postures), "det_J_sign": self.det_sign,
                "pieces": self.pieces, "points": [p.as_json() for p in self.points], "stop": self.stop}


# -- reading a path file ----------------------------------------------------------------------

def read_path(path) -> tuple[list[tuple[float, float, float]], list[float] | None]:
    """Poses (and times) from a CSV file: rows ``x,y,phi`` or ``t,x,y,phi``; '#' comments, one optional header."""
    import csv

    poses, times = [], []
    width = None
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(line for line in fh if line.strip() and not line.lstrip().startswith("#")))
    except (OSError, UnicodeDecodeError) as exc:
        raise PathError(f"{path}: cannot be read ({exc.__class__.__name__})") from None
    for n, row in enumerate(rows, start=1):
        cells = [c.strip() for c in row]
        if n == 1 and cells and all(c.lower() in ("t", "x", "y", "phi", "time") for c in cells):
            width = len(cells)
            continue
        if width is None:
            width = len(cells)
        if width not in (3, 4) or len(cells) != width:
            raise PathError(f"{path}: row {n}: expected x,y,phi or t,x,y,phi (the same on every row), got {len(cells)} "
                            "values")
        try:
            values = [float(c) for c in cells]
        except ValueError:
            raise PathError(f"{path}: row {n}: expected numbers, got {','.join(cells)[:60]!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise PathError(f"{path}: row {n}: expected finite numbers")
        if width == 4:
            times.append(values[0])
            values = values[1:]
        poses.append(tuple(values))
    if len(poses) < 2:
        raise PathError(f"{path}: expected at least two poses, got {len(poses)}")
    if times and any(b <= a for a, b in zip(times, times[1:])):
        raise PathError(f"{path}: column t: expected strictly increasing times")
    return poses, (times or None)


# -- the proofs ----------------------------------------------------------------------------------

class _Segment:
    """p(u) = p0 + u (p1 - p0), in balls from the exact doubles p0, p1."""

    def __init__(self, p0, p1):
        self.p0, self.p1 = tuple(map(float, p0)), tuple(map(float, p1))
        self.d = tuple(arb(b) - arb(a) for a, b in zip(self.p0, self.p1))

    def balls(self, u: arb):
        return tuple(arb(a) + u * d for a, d in zip(self.p0, self.d))

    def floats(self, u: float):
        return tuple(a + u * (b - a) for a, b in zip(self.p0, self.p1))


def _g_over_piece(lb: LegBalls, seg: _Segment, ua: float, ub: float, k: arb) -> arb:
    """g(p(u), k) for u in [ua, ub]: natural, and the mean-value form in u about the middle."""
    U = ball(ua, ub)
    P = seg.balls(U)
    grad = lb.gradient(*P, k)
    uc = 0.5 * (ua + ub)
    at_c = lb.gradient(*seg.balls(arb(uc)), k)[0]
    dg_du = grad[1] * seg.d[0] + grad[2] * seg.d[1] + grad[3] * seg.d[2]
    mv = at_c + dg_du * (U - uc)
    return mv.intersection(grad[0]) if mv.overlaps(grad[0]) else grad[0]


def _tight_root(lb: LegBalls, P, K: tuple[float, float], rounds: int = 30) -> tuple[float, float] | None:
    """Contract an interval holding exactly one simple root of g(P, .) (P a tiny ball): 1-D interval Newton."""
    lo, hi = K
    for _ in range(rounds):
        Kb = ball(lo, hi)
        gk = lb.gradient(*P, Kb)[4]
        if not sign(gk):
            return None
        m = 0.5 * (lo + hi)
        gm = lb.gradient(*P, arb(m))[0]
        N = arb(m) - gm / gk
        new_lo, new_hi = max(lo, lower(N)), min(hi, upper(N))
        if new_lo > new_hi:
            return None                         # no root: cannot happen when K holds one
        if new_hi - new_lo >= 0.9 * (hi - lo):
            lo, hi = new_lo, new_hi
            break
        lo, hi = new_lo, new_hi
    return lo, hi


def _det(rows) -> arb:
    return _generated.det3(ARB, *rows)


def _rows(legs, P, Ks) -> list[arb]:
    out = []
    for lb, K in zip(legs, Ks):
        j1, j2, j3, _ = lb.row_entry(*P, K)
        out += [j1, j2, j3]
    return out


def _within(v: arb, lo: float, hi: float) -> int:
    """+1: v proven inside [lo, hi]; -1: proven outside; 0: undecided."""
    if v >= lo and v <= hi:
        return 1
    if v < lo or v > hi:
        return -1
    return 0


# -- steering ----------------------------------------------------------------------------------

def _newton(lb: LegBalls, pose, k: float, span: float) -> float | None:
    """Float Newton on g(pose, .) from k; None if it does not settle nearby (a fold ahead, say)."""
    x, y, phi = pose
    k0 = k
    for _ in range(40):
        g = lb.float_gradient(x, y, phi, k)
        if g[4] == 0 or not math.isfinite(g[4]):
            return None
        step = g[0] / g[4]
        k -= step
        if not math.isfinite(k) or abs(k - k0) > 0.05 * span:
            return None
        if abs(step) <= 1e-14 * max(1.0, abs(k)):
            return k
    return None


# -- the path ------------------------------------------------------------------------------------

def _start_roots(robot, pose, curvatures):
    """The starting root of each leg at the first pose (floats: which root to follow)."""
    roots = [leg_roots(leg, pose) for leg in robot.legs]
    if curvatures is not None:
        out = []
        for i, (leg, rs, k) in enumerate(zip(robot.legs, roots, curvatures)):
            if not rs:
                raise PathError(f"leg {i + 1} does not close at the first pose {list(pose)}")
            near = min(rs, key=lambda r: abs(r - k))
            span = leg.k_range[1] - leg.k_range[0]
            if abs(near - k) > 1e-6 * span:
                raise PathError(f"--curvatures: leg {i + 1}: expected a root at the first pose, got {k!r} "
                                f"(the roots there: {', '.join(f'{r:.9g}' for r in rs)})")
            out.append(near)
        return out
    chosen = home_postures(replace(robot, home_pose=tuple(pose)))
    if chosen is None:
        raise PathError(f"some leg does not close at the first pose {list(pose)}")
    return [rs[j] for rs, j in zip(roots, chosen)]


def certify_path(robot, poses, times=None, curvatures=None, *, bits: int = 53, max_pieces: int = MAX_PIECES,
                 min_step: float = MIN_STEP, count_start: bool = True) -> PathResult:
    """Prove the robot follows the polyline ``poses`` in one working mode, or say where it cannot (see module doc).

    ``count_start``: also prove each starting posture's index among its leg's roots (a 1-D root isolation
    per leg; None where it cannot be decided, e.g. a root at a curvature limit).
    """
    poses = [tuple(float(v) for v in p) for p in poses]
    if len(poses) < 2:
        raise PathError(f"expected at least two poses, got {len(poses)}")
    times = [float(t) for t in times] if times is not None else [float(j) for j in range(len(poses))]
    if len(times) != len(poses) or any(b <= a for a, b in zip(times, times[1:])):
        raise PathError("expected one strictly increasing time per pose")
    with precision(bits):
        follower = _Follower(robot, poses, times, max_pieces, min_step)
        follower.count_start = count_start
        return follower.run(_start_roots(robot, poses[0], curvatures))


class _Follower:
    def __init__(self, robot, poses, times, max_pieces, min_step):
        self.robot, self.poses, self.times = robot, poses, times
        self.legs = [LegBalls(leg) for leg in robot.legs]
        self.spans = [leg.k_range[1] - leg.k_range[0] for leg in robot.legs]
        self.max_pieces, self.min_step = max_pieces, min_step
        self.pieces = 0
        self.count_start = True
        self.stop_step = STOP_STEP
        self.final = False

    # -- the start ------------------------------------------------------------------------
    def run(self, start_roots) -> PathResult:
        P0 = tuple(arb(v) for v in self.poses[0])
        Ks, slopes, index = [], [], []
        for i, (leg, lb, k) in enumerate(zip(self.robot.legs, self.legs, start_roots)):
            found = simple_root_interval(lb, P0, k, leg.k_range)
            if found is None:
                return PathResult(Status.UNDECIDED, (), 0, stop={"segment": 0, "t": [self.times[0]] * 2, "leg": i + 1,
                                               "reason": f"leg {i + 1}'s starting curvature {k!r} is not proven a "
                                                         "simple root at the first pose (a type I singularity?)"})
            lo, hi, s = found
            Ks.append(_tight_root(lb, P0, (lo, hi)) or (lo, hi))
            slopes.append(s)
            if not self.count_start:
                index.append(None)
            else:
                index.append(count_roots(isolate_roots(lb, P0, leg.k_range[0], lo)) if lo > leg.k_range[0] else 0)
        det0 = _det(_rows(self.legs, P0, [ball(*K) for K in Ks]))
        s0 = sign(det0)
        result = PathResult(Status.UNDECIDED, tuple(index), s0)
        if not s0:
            result.stop = {"segment": 0, "t": [self.times[0]] * 2, "reason": "det J is not proven nonzero at the "
                           "first pose (a type II singularity?)"}
            return result
        limit = self._limits_at(P0, Ks)
        if limit:
            result.status = Status.LIMIT
            result.stop = {"segment": 0, "t": [self.times[0]] * 2, "reason": limit}
            return result
        result.points.append(PathPoint(self.times[0], self.poses[0], Ks, s0))
        floats = [0.5 * (a + b) for a, b in Ks]
        for j in range(len(self.poses) - 1):
            seg = _Segment(self.poses[j], self.poses[j + 1])
            if seg.p0 == seg.p1:
                result.points.append(PathPoint(self.times[j + 1], seg.p1, Ks, s0))
                continue
            outcome = self._segment(j, seg, Ks, slopes, floats, s0)
            result.pieces = self.pieces
            if isinstance(outcome, dict):
                result.status = outcome.pop("status")
                result.stop = outcome
                return result
            Ks, floats = outcome
            result.points.append(PathPoint(self.times[j + 1], seg.p1, Ks, s0))
        result.status = Status.REGULAR
        result.pieces = self.pieces
        return result

    def _limits_at(self, P, Ks) -> str:
        for i, (leg, lb, K) in enumerate(zip(self.robot.legs, self.legs, Ks)):
            lo, hi = leg.k_range
            if K[0] < lo or K[1] > hi:
                return f"leg {i + 1}'s curvature [{K[0]!r}, {K[1]!r}] is not proven inside its limits"
            st = lb.stroke(*P, ball(*K))
            if st is not None and leg.stroke_limits is not None and _within(st, *leg.stroke_limits) != 1:
                return f"leg {i + 1}'s stroke is not proven inside its limits"
        return ""

    def _t(self, j, u) -> float:
        return self.times[j] + u * (self.times[j + 1] - self.times[j])

    # -- one segment ---------------------------------------------------------------------
    def _segment(self, j, seg: _Segment, Ks, slopes, floats, s0):
        ua, h = 0.0, 0.25
        while ua < 1.0:
            if self.pieces >= self.max_pieces:
                return {"status": Status.UNDECIDED, "segment": j, "t": [self._t(j, ua)] * 2,
                        "reason": f"more than {self.max_pieces} pieces: stopped"}
            ub = min(1.0, ua + h)
            self.final = h <= self.stop_step     # only then is a stop reported, so only then narrowed
            verdict = self._piece(seg, ua, ub, Ks, slopes, floats, s0)
            if verdict[0] == "ok":
                self.pieces += 1
                Ks, floats = verdict[1], verdict[2]
                ua = ub
                h = min(2 * h, 0.5)
                continue
            if verdict[0] == "stop" and h > self.stop_step:
                h = h / 2                       # certify the path up close to the event first
                continue
            if verdict[0] == "stop":
                stop = verdict[1]
                start = stop.pop("ua", ua)
                stop.update(segment=j, t=[self._t(j, start), self._t(j, stop.pop("ub"))],
                            last_regular=PathPoint(self._t(j, ua), seg.floats(ua), Ks, s0).as_json())
                return stop
            leg = verdict[2]
            if leg is not None:                 # a leg's root may fold ahead: look a little beyond
                for reach in (1, 2, 4, 8, 16):
                    fold = self._fold(seg, ua, min(1.0, ua + reach * h), leg, Ks[leg], floats[leg])
                    if fold is not None and h > self.stop_step:
                        break                   # proven ahead: first certify the path up close to it
                    if fold is not None:
                        fold.update(segment=j, t=[self._t(j, ua), self._t(j, fold.pop("ub"))],
                                    last_regular=PathPoint(self._t(j, ua), seg.floats(ua), Ks, s0).as_json())
                        return fold
            if h <= self.min_step:
                reason = verdict[1]
                return {"status": Status.UNDECIDED, "segment": j, "t": [self._t(j, ua), self._t(j, ub)],
                        "pose": list(seg.floats(ua)),
                        "reason": f"cannot be decided on this piece at the smallest step: {reason}"}
            h = h / 2
        return Ks, floats

    def _piece(self, seg: _Segment, ua: float, ub: float, Ks, slopes, floats, s0):
        """('ok', Ks at ub, float roots at ub) | ('stop', witness) | ('split', why, the leg to blame or None)."""
        pose_b = seg.floats(ub)
        predicted = []
        for i, (lb, k) in enumerate(zip(self.legs, floats)):
            kb = _newton(lb, pose_b, k, self.spans[i])
            if kb is None:
                return "split", f"leg {i + 1}'s root is not followed by Newton to the end of the piece", i
            predicted.append(kb)
        U = ball(ua, ub)
        P = seg.balls(U)
        Pb = seg.balls(arb(ub))
        pieces_K, tight_b = [], []
        for i, (lb, K, kb) in enumerate(zip(self.legs, Ks, predicted)):
            proven = self._follow_leg(lb, seg, ua, ub, P, K, kb, slopes[i])
            if proven is None:
                return "split", f"leg {i + 1}'s root is not proven simple and alone on the piece", i
            pieces_K.append(proven)
            tb = _tight_root(lb, Pb, proven)
            if tb is None:
                return "split", f"leg {i + 1}'s root at the end of the piece is not contracted", i
            tight_b.append(tb)
        # joint limits: the root of the piece lies in its K, so K inside the limits proves it
        for i, (leg, lb, K, tb) in enumerate(zip(self.robot.legs, self.legs, pieces_K, tight_b)):
            lo, hi = leg.k_range
            if K[0] < lo or K[1] > hi:
                if tb[1] < lo or tb[0] > hi:
                    if self.final:
                        ua, ub, tb = self._narrow_limit(seg, ua, ub, lb, K, (lo, hi), tb)
                    return "stop", {"status": Status.LIMIT, "ub": ub, "ua": ua, "leg": i + 1,
                                    "reason": f"leg {i + 1}'s curvature leaves its limits [{lo!r}, {hi!r}]: the "
                                              f"continued root is inside them at the first witness pose and in "
                                              f"[{tb[0]!r}, {tb[1]!r}] at the second",
                                    "poses": [list(seg.floats(ua)), list(seg.floats(ub))]}
                return "split", f"leg {i + 1}'s curvature is near its limit", None
            if leg.stroke_limits is not None:
                st = lb.stroke(*P, ball(*K))
                if st is not None and _within(st, *leg.stroke_limits) != 1:
                    st_b = lb.stroke(*Pb, ball(*tb))
                    if _within(st_b, *leg.stroke_limits) == -1:
                        return "stop", {"status": Status.LIMIT, "ub": ub, "leg": i + 1,
                                        "reason": f"leg {i + 1}'s stroke leaves its limits {list(leg.stroke_limits)}",
                                        "poses": [list(seg.floats(ua)), list(pose_b)]}
                    return "split", f"leg {i + 1}'s stroke is near its limit", None
        det = _det(_rows(self.legs, P, [ball(*K) for K in pieces_K]))
        if sign(det) == s0:
            return "ok", tight_b, [0.5 * (a + b) for a, b in tight_b]
        det_b = sign(_det(_rows(self.legs, Pb, [ball(*K) for K in tight_b])))
        if det_b == -s0:
            if self.final:
                ua, ub = self._narrow_sign_change(seg, ua, ub, pieces_K, s0)
            return "stop", {"status": Status.TYPE2, "ub": ub,
                            "reason": "det J changes sign on the followed postures: a type II singularity",
                            "poses": [list(seg.floats(ua)), list(seg.floats(ub))], "det_J_signs": [s0, -s0],
                            "ua": ua}
        return "split", "det J is not proven of one sign on the piece", None

    def _narrow_limit(self, seg, ua, ub, lb, K, limits, tb, rounds: int = 40):
        """Bisect [ua, ub] about where the continued root (alone in K all along the piece) crosses the limits."""
        lo, hi = limits
        for _ in range(rounds):
            um = 0.5 * (ua + ub)
            if not ua < um < ub:
                break
            t = _tight_root(lb, seg.balls(arb(um)), K)
            if t is None:
                break
            if lo <= t[0] and t[1] <= hi:
                ua = um
            elif t[1] < lo or t[0] > hi:
                ub, tb = um, t
            else:
                break
        return ua, ub, tb

    def _narrow_sign_change(self, seg, ua, ub, pieces_K, s0, rounds: int = 40):
        """Bisect [ua, ub] keeping det J's proven sign change (the piece's K_i hold the followed roots all along)."""
        for _ in range(rounds):
            um = 0.5 * (ua + ub)
            if not ua < um < ub:
                break
            P = seg.balls(arb(um))
            tight = [_tight_root(lb, P, K) for lb, K in zip(self.legs, pieces_K)]
            if any(t is None for t in tight):
                break
            s = sign(_det(_rows(self.legs, P, [ball(*t) for t in tight])))
            if s == s0:
                ua = um
            elif s == -s0:
                ub = um
            else:
                break
        return ua, ub

    def _follow_leg(self, lb, seg, ua, ub, P, K_a, kb: float, slope: int):
        """A curvature interval proven (points 1 and 2 of the module doc) on the piece, or None."""
        a_lo, a_hi = K_a
        lo0, hi0 = min(a_lo, kb), max(a_hi, kb)
        spread = hi0 - lo0
        for widen in (0.5, 2.0, 8.0):
            margin = widen * spread + 1e-12 * max(1.0, abs(kb))
            lo, hi = lo0 - margin, hi0 + margin
            gk = lb.gradient(*P, ball(lo, hi))[4]
            if sign(gk) != slope:
                continue
            g_lo = sign(_g_over_piece(lb, seg, ua, ub, arb(lo)))
            g_hi = sign(_g_over_piece(lb, seg, ua, ub, arb(hi)))
            if g_lo and g_hi and g_lo != g_hi:
                return lo, hi
        return None

    def _fold(self, seg, ua, ub, i, K_a, k):
        """Try to prove that leg i's followed root folds on [ua, ub] (see the module doc); the witness or None."""
        lb = self.legs[i]
        span = self.spans[i]
        # the float roots near the followed one at ua: the fold joins it with a neighbour
        neighbours = sorted(leg_roots(self.robot.legs[i], seg.floats(ua)), key=lambda r: abs(r - k))[:2]
        if len(neighbours) < 2:
            return None
        width = abs(neighbours[1] - neighbours[0])
        k_min, k_max = self.robot.legs[i].k_range
        for pad in (1.0, 3.0, 10.0):
            lo = max(k_min, min(K_a[0], *neighbours) - pad * width - 1e-9 * span)
            hi = min(k_max, max(K_a[1], *neighbours) + pad * width + 1e-9 * span)
            if not (lo <= K_a[0] and K_a[1] <= hi):
                continue
            # no root of g(p(ub), .) in [lo, hi], none on the two ends all along the piece
            Pb = seg.balls(arb(ub))
            if not sign(lb.gradient(*Pb, ball(lo, hi))[0]):
                pieces = isolate_roots(lb, Pb, lo, hi)
                if count_roots(pieces) != 0:
                    continue
            if sign(_g_over_piece(lb, seg, ua, ub, arb(lo))) and sign(_g_over_piece(lb, seg, ua, ub, arb(hi))):
                return {"status": Status.TYPE1, "ub": ub, "leg": i + 1, "curvature_interval": [lo, hi],
                        "reason": f"leg {i + 1}'s followed root folds (k_{i + 1} = 0): [{lo!r}, {hi!r}] holds it "
                                  "at the start of the piece, no root at its end, and none on its ends in between",
                        "poses": [list(seg.floats(ua)), list(seg.floats(ub))]}
        return None
