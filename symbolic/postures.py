"""Leg postures and working modes at one pose, in floats.

For a pose, a leg closes at every root ``k`` of ``g(pose, k) = 0`` inside its
curvature limits.  :func:`leg_roots` finds them all, sorted, near-double
roots included, by this argument:

1. ``g`` is analytic in ``k``, so its k-derivative ``g_k`` is well
   approximated on ``[k_min, k_max]`` by a Chebyshev interpolant whose
   coefficients we let decay to rounding level; the interpolant's real roots
   (eigenvalues of its colleague matrix) are the critical points of ``g``.
2. Between two consecutive critical points ``g`` is monotone, so each such
   piece holds at most one root, and it holds one exactly when ``g`` takes
   opposite signs at the piece's ends; a bracketing solver then finds it.
3. A root cannot hide without a sign change unless it sits at a critical
   point (a double root, a type I singularity); every critical point where
   ``|g|`` is at rounding level is reported as a root itself.

So a root is missed only if two critical points are closer than the
interpolant resolves and ``g`` vanishes between them too (a triple root,
which a pose sits on with probability zero); two roots ``1e-7`` apart
straddle a critical point and are both found.  None of this certifies
anything: the interval engine proves postures from scratch; these floats
only steer it, and answer ``pcr-certify ik``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import product

import numpy as np
from numpy.polynomial import Chebyshev

from ._generated import det3
from .numeric import NUMPY, SCALAR, F_float, leg_function
from .robot import Leg, Robot

__all__ = ["leg_roots", "Posture", "Mode", "leg_postures", "working_modes", "det_J", "home_postures",
           "critical_points"]

_MAX_DEGREE = 1024


def _interpolant(fun, lo: float, hi: float) -> Chebyshev:
    """Chebyshev interpolant of fun on [lo, hi], degree doubled until its tail is at rounding level."""
    degree = 32
    while True:
        p = Chebyshev.interpolate(fun, degree, domain=[lo, hi])
        scale = np.max(np.abs(p.coef))
        if scale == 0 or np.max(np.abs(p.coef[-4:])) <= 1e-14 * scale or degree >= _MAX_DEGREE:
            return p.trim(1e-15 * scale if scale else 0)
        degree *= 2


def _real_roots(p: Chebyshev, lo: float, hi: float) -> np.ndarray:
    if p.degree() < 1:
        return np.empty(0)
    r = p.roots()
    # near-real conjugate pairs are how a near-double zero shows; keep them
    r = r[np.abs(r.imag) <= 1e-6 * (hi - lo)].real
    return np.sort(r[(r >= lo) & (r <= hi)])


def critical_points(leg: Leg, pose, lo: float, hi: float) -> np.ndarray:
    """Zeros of dg/dk on [lo, hi] (float estimates, sorted)."""
    grad = leg_function(leg.word, "closure_gradient")
    params = leg.parameters()
    x, y, phi = pose

    def g_k(k):
        return grad(NUMPY, x, y, phi, k, *params)[4] * np.ones_like(k)

    return _real_roots(_interpolant(g_k, lo, hi), lo, hi)


def _bracketed_root(f, a: float, b: float, fa: float, fb: float) -> float:
    """Illinois (regula falsi) on a sign change, finished by bisection to the last bit."""
    for _ in range(200):
        c = b - fb * (b - a) / (fb - fa)
        if not (min(a, b) < c < max(a, b)):
            c = 0.5 * (a + b)
        fc = f(c)
        if fc == 0:
            return c
        if (fc > 0) == (fb > 0):
            b, fb = c, fc
            fa *= 0.5
        else:
            a, fa = b, fb
            b, fb = c, fc
        if abs(b - a) <= 4 * np.finfo(float).eps * max(abs(a), abs(b), 1e-300):
            break
    return b if abs(fb) <= abs(fa) else a


def leg_roots(leg: Leg, pose, k_range: tuple[float, float] | None = None) -> list[float]:
    """Every root of g(pose, k) = 0 with k in k_range (default: the leg's curvature limits), sorted."""
    return roots_and_critical_points(leg, pose, k_range)[0]


def roots_and_critical_points(leg: Leg, pose, k_range=None) -> tuple[list[float], list[float]]:
    """The roots of g(pose, .) in k_range, and the critical points of g found on the way."""
    lo, hi = k_range if k_range is not None else leg.k_range
    closure = leg_function(leg.word, "closure_gradient")
    params = leg.parameters()
    x, y, phi = (float(v) for v in pose)

    def g(k):
        return closure(SCALAR, x, y, phi, k, *params)[0]

    def g_scale(k):
        # the size of the terms that cancel in g, for a rounding-level test
        v = closure(SCALAR, x, y, phi, k, *params)
        return abs(v[0]) + abs(v[4]) * (hi - lo) * 1e-3 + 1e-300

    critical = [float(c) for c in critical_points(leg, pose, lo, hi)]
    points = [lo, *critical, hi]
    values = [g(k) for k in points]
    tol = 1e-12 * max(g_scale(k) for k in (lo, 0.5 * (lo + hi), hi))
    roots: list[float] = []
    for (a, fa), (b, fb) in zip(zip(points, values), zip(points[1:], values[1:])):
        if fa == 0:
            roots.append(a)
        elif (fa > 0) != (fb > 0) and fb != 0:
            roots.append(_bracketed_root(g, a, b, fa, fb))
        elif abs(fa) <= tol and a not in (lo, hi):
            roots.append(a)  # a critical point on the axis: a (near-)double root
    if values[-1] == 0:
        roots.append(hi)
    return _dedupe(sorted(float(r) for r in roots), hi - lo), critical


def _dedupe(roots: list[float], width: float) -> list[float]:
    out: list[float] = []
    for r in roots:
        if not out or r - out[-1] > 1e-15 * max(width, abs(r)):
            out.append(r)
    return out


def _wrap(angle: float) -> float:
    return math.remainder(angle, 2 * math.pi)


def _revolute_angles(leg: Leg, pose, k: float, points) -> dict[str, float]:
    """Relative angles of the passive revolute joints (distal body minus proximal body)."""
    phi = pose[2]
    l, word, psi = leg.link_length, leg.word, leg.link_angle
    bx, by = points[0], points[1]
    if word == "RFR":
        ax, ay = leg.a
        half = 0.5 * l * k
        chord_in_frame = math.atan2(F_float(1, l * k), half * F_float(1, half) ** 2)  # u1's direction
        link_frame = math.atan2(by - ay, bx - ax) - chord_in_frame
        return {"R_a": _wrap(link_frame), "R_B": _wrap(phi - (link_frame - l * k))}
    tip = (psi if leg.design.link_frame == "base" else phi + psi) - l * k  # link tip frame angle
    cx, cy = points[2], points[3]
    if word == "FRR":
        rigid = math.atan2(by - cy, bx - cx)
        return {"R_C": _wrap(rigid - tip), "R_B": _wrap(phi - rigid)}
    if word == "RRF":
        ax, ay = leg.a
        rigid = math.atan2(cy - ay, cx - ax)
        return {"R_a": _wrap(rigid), "R_C": _wrap(tip - rigid)}
    if word in ("RFP", "RPF"):
        return {"R_a": _wrap(tip)}
    if word == "PRF":
        return {"R_C": _wrap(tip)}
    return {"R_B" if word in ("PFR", "FPR") else "R_C": _wrap(phi - tip)}  # PFR, FPR; FRP


@dataclass
class Posture:
    """One leg posture at one pose."""

    kappa: float                  # the link's curvature
    k: float                      # the paper's k_i (K's diagonal entry); 0 at a type I singularity
    row: tuple[float, float, float]  # the leg's row of J
    stroke: float | None          # signed prismatic stroke d^T v (prismatic designs)
    revolute: dict[str, float]    # passive revolute joint angles, rad
    joint_points: dict[str, tuple[float, float]]
    within_limits: bool

    def as_json(self) -> dict:
        """The paper's names: ``kappa`` the link's curvature (1/m), ``k_i`` K's entry (0 at a type I singularity)."""
        out = {"kappa": self.kappa, "k_i": self.k, "J_row": list(self.row), "within_limits": self.within_limits,
               "revolute": self.revolute, "points": {n: list(p) for n, p in self.joint_points.items()}}
        if self.stroke is not None:
            out["stroke"] = self.stroke
        return out


def leg_postures(leg: Leg, pose) -> list[Posture]:
    """All postures of one leg at one pose, sorted by increasing curvature."""
    row_entry = leg_function(leg.word, "row_entry")
    points_fn = leg_function(leg.word, "joint_points")
    stroke_fn = leg_function(leg.word, "stroke_gradient") if leg.design.prismatic else None
    params = leg.parameters()
    out = []
    for kappa in leg_roots(leg, pose):
        j1, j2, j3, entry = (float(v) for v in row_entry(NUMPY, *pose, kappa, *params))
        pts = [float(v) for v in points_fn(NUMPY, *pose, kappa, *params)]
        named = {"B": (pts[0], pts[1])}
        if len(pts) > 2:
            named["C"] = (pts[2], pts[3])
        stroke = float(stroke_fn(NUMPY, *pose, kappa, *params)[0]) if stroke_fn else None
        lo, hi = leg.k_range
        ok = lo <= kappa <= hi
        if stroke is not None and leg.stroke_limits is not None:
            ok = ok and leg.stroke_limits[0] <= stroke <= leg.stroke_limits[1]
        out.append(Posture(kappa, entry, (j1, j2, j3), stroke, _revolute_angles(leg, pose, kappa, pts),
                           named, bool(ok)))
    return out


def det_J(robot: Robot, pose, kappas) -> float:
    """det J at a pose and one curvature per leg (the paper's J, rows derived)."""
    rows = []
    for leg, kappa in zip(robot.legs, kappas):
        j1, j2, j3, _ = leg_function(leg.word, "row_entry")(NUMPY, *pose, kappa, *leg.parameters())
        rows += [j1, j2, j3]
    return float(det3(NUMPY, *rows))


@dataclass
class Mode:
    postures: tuple[int, int, int]   # 0-based index into each leg's posture list
    det_J: float
    within_limits: bool = True

    def as_json(self) -> dict:
        """``postures``: 0-based indices into each leg's postures (increasing kappa); ``det_J`` at the pose."""
        return {"postures": list(self.postures), "det_J": self.det_J, "within_limits": self.within_limits}


@dataclass
class PoseAnalysis:
    pose: tuple[float, float, float]
    legs: list[list[Posture]]
    modes: list[Mode] = field(default_factory=list)


def working_modes(robot: Robot, pose) -> PoseAnalysis:
    """Every posture of every leg, and det J for every working mode (one posture per leg)."""
    pose = tuple(float(v) for v in pose)
    legs = [leg_postures(leg, pose) for leg in robot.legs]
    modes = []
    for idx in product(*(range(len(p)) for p in legs)):
        chosen = [legs[i][j] for i, j in enumerate(idx)]
        rows = [v for p in chosen for v in p.row]
        modes.append(Mode(idx, float(det3(NUMPY, *rows)), all(p.within_limits for p in chosen)))
    return PoseAnalysis(pose, legs, modes)


def home_postures(robot: Robot) -> tuple[int, int, int] | None:
    """The home working mode at the home pose, as indices into each leg's postures.

    With ``home_curvatures`` in the robot, the root nearest each; otherwise
    kinematics.md's rule: the straight link (k = 0) where it closes, else the
    smallest positive root.  None when some leg does not close at home.
    """
    chosen = []
    for i, leg in enumerate(robot.legs):
        roots = leg_roots(leg, robot.home_pose)
        if not roots:
            return None
        if robot.home_curvatures is not None:
            target = robot.home_curvatures[i]
            chosen.append(min(range(len(roots)), key=lambda j: abs(roots[j] - target)))
            continue
        straight = [j for j, r in enumerate(roots) if abs(r) <= 1e-9 * (leg.k_range[1] - leg.k_range[0])]
        positive = [j for j, r in enumerate(roots) if r > 0]
        if straight:
            chosen.append(straight[0])
        elif positive:
            chosen.append(positive[0])
        else:
            chosen.append(len(roots) - 1)
    return tuple(chosen)
