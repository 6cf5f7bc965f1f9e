"""Float leg postures: every root reported satisfies the closure, and none is missing.

The bounds come from leg_roots' own arithmetic, not from guesses:

* leg_roots finds a simple root by bracketing a sign change of g evaluated over SCALAR
  (its steering back end) down to a bracket ``4 u |r|`` wide; tests.bounds.TRACKED_SCALAR
  bounds that evaluation's rounding, delta_S.  The exact root then lies within
  ``eps_r = 4 u |r| + 4 delta_S(r) / |g_k(r)|`` of r (a sign change of g_S moved by the
  rounding delta_S through the slope g_k; the factor 4 covers the floor at the far end of
  the bracket and a slope that varies by up to half over the interval), so the exact closure,
  decided in Arb, changes sign across ``r +- 2 eps_r``.
* A critical point of g where |g| is at most ``DOUBLE_ROOT_LEVEL`` times the closure's scale
  is reported as a (near-)double root: that is leg_roots' contract (postures.py), stated
  here as the specification of a near-double root.  Such a root satisfies the closure to
  that level, and lies where a parabola of curvature |g_kk| / 2 stays within it.
* A sign change of the sampled NUMPY closure between two samples whose |g| exceeds both
  evaluations' rounding floors (tests.bounds.TRACKED, TRACKED_SCALAR) is a sign change of
  leg_roots' own g too, inside a monotone piece: a reported root lies in that interval (to
  the bracket's width).  Where a sample is at the floor, the root is at that sample or it is
  a near-double root whose critical point is at the floor: a reported root lies within the
  neighbouring samples.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from flint import arb, ctx
from hypothesis import given, settings
from hypothesis import strategies as st
from pcr_certify.certify.interval import ARB
from pcr_certify.symbolic.designs import DESIGNS
from pcr_certify.symbolic.numeric import NUMPY, SCALAR, leg_function
from pcr_certify.symbolic.postures import home_postures, leg_postures, leg_roots, working_modes
from pcr_certify.symbolic.robot import Leg

from tests.bounds import TRACKED, TRACKED_SCALAR, U, tracked
from tests.helpers import reference_robot
from tests.strategies import arc_tip, cases, rot

SAMPLES = 20001
DOUBLE_ROOT_LEVEL = 1e-12   # leg_roots' contract: a critical point with |g| <= 1e-12 of the scale is a double root


def closure_values(leg, pose, ks):
    return np.asarray(leg_function(leg.word, "closure")(NUMPY, *pose, ks, *leg.parameters()), dtype=float)


def exact(leg, pose, k, name="closure"):
    """The generated function at exact inputs, as Arb balls at 128 bits (radius ~1e-38 relative)."""
    old = ctx.prec
    ctx.prec = 128
    try:
        out = leg_function(leg.word, name)(ARB, *(arb(v) for v in pose), arb(k), *(arb(p) for p in leg.parameters()))
    finally:
        ctx.prec = old
    return out if isinstance(out, tuple) else (out,)


def scalar_floor(leg, pose, k) -> float:
    """Rounding bound of leg_roots' own g (closure_gradient over SCALAR, output 0) at k."""
    g = leg_function(leg.word, "closure_gradient")
    return tracked(g, *pose, k, *leg.parameters(), backend=TRACKED_SCALAR)[0].e


def numpy_floor(leg, pose, k) -> float:
    """Rounding bound of the NUMPY closure the test samples, at k."""
    return tracked(leg_function(leg.word, "closure"), *pose, k, *leg.parameters(), backend=TRACKED)[0].e


def slope(leg, pose, k) -> float:
    return float(leg_function(leg.word, "closure_gradient")(NUMPY, *pose, k, *leg.parameters())[4])


def root_radius(leg, pose, r) -> float:
    """eps_r of the module docstring: how far the exact root of a bracketed float root r can be."""
    gk = abs(slope(leg, pose, r))
    return 4 * U * abs(r) + (4 * scalar_floor(leg, pose, r) / gk if gk > 0 else math.inf)


def changes_sign(leg, pose, lo, hi) -> bool:
    """The exact closure has strictly opposite signs at lo and hi (decided in Arb)."""
    a, b = exact(leg, pose, lo)[0], exact(leg, pose, hi)[0]
    return (a < 0 and b > 0) or (a > 0 and b < 0)


def double_root_level(leg, pose) -> float:
    """leg_roots' threshold for a near-double root: DOUBLE_ROOT_LEVEL times the closure's scale,
    |g| + 1e-3 (k_max - k_min) |g_k| at k_min, the middle and k_max (postures.py)."""
    lo, hi = leg.k_range
    grad = leg_function(leg.word, "closure_gradient")
    values = [grad(SCALAR, *pose, k, *leg.parameters()) for k in (lo, 0.5 * (lo + hi), hi)]
    return DOUBLE_ROOT_LEVEL * max(abs(v[0]) + abs(v[4]) * (hi - lo) * 1e-3 for v in values)


def is_a_root(leg, pose, r) -> bool:
    """r is within eps_r of a simple root, or a near-double root by leg_roots' contract: |g(r)| at the
    double-root level, and a critical point of g (a sign change of the exact g_k) within reach of r."""
    eps = root_radius(leg, pose, r)
    if math.isfinite(eps) and changes_sign(leg, pose, r - 2 * eps, r + 2 * eps):
        return True
    if abs(float(exact(leg, pose, r)[0])) > double_root_level(leg, pose) + scalar_floor(leg, pose, r):
        return False
    reach = double_root_reach(leg, pose, r)
    return math.isinf(reach) or slope_changes_sign(leg, pose, r - reach, r + reach)


def slope_changes_sign(leg, pose, lo, hi) -> bool:
    a, b = exact(leg, pose, lo, "closure_gradient")[4], exact(leg, pose, hi, "closure_gradient")[4]
    return not (a > 0 and b > 0) and not (a < 0 and b < 0)


def double_root_reach(leg, pose, k) -> float:
    """How far from a critical point k a near-double root can be reported: where
    |g(k)| + |g_kk| d^2 / 4 stays below the double-root level (|g_kk| varying by at most half)."""
    gkk = abs(float(leg_function(leg.word, "closure_hessian")(NUMPY, *pose, k, *leg.parameters())[9]))
    level = double_root_level(leg, pose) + abs(float(exact(leg, pose, k)[0]))
    return math.sqrt(4 * level / gkk) if gkk > 0 else math.inf


def above_floor(leg, pose, k, g) -> bool:
    """The sampled NUMPY value g at k has the sign of the exact closure and of leg_roots' own g."""
    return abs(g) > numpy_floor(leg, pose, k) + scalar_floor(leg, pose, k)


def bracketed(leg, pose, ks, g, j, roots) -> bool:
    """The sign change of the samples between ks[j] and ks[j + 1] holds a reported root (module docstring)."""
    if above_floor(leg, pose, ks[j], g[j]) and above_floor(leg, pose, ks[j + 1], g[j + 1]):
        lo, hi = ks[j] - 4 * U * abs(ks[j]), ks[j + 1] + 4 * U * abs(ks[j + 1])
    else:
        lo, hi = ks[max(j - 1, 0)], ks[min(j + 2, len(ks) - 1)]
    return any(lo <= r <= hi for r in roots)


@pytest.mark.parametrize("word", list(DESIGNS))
@settings(max_examples=25)
@given(data=st.data())
def test_reported_postures_satisfy_the_closure_and_none_is_missing(word, data):
    case = data.draw(cases(word))
    i = data.draw(st.integers(0, 2))
    leg, pose = case.robot.legs[i], case.pose
    roots = leg_roots(leg, pose)
    assert roots == sorted(roots)
    lo, hi = leg.k_range
    assert all(lo <= r <= hi for r in roots)
    for r in roots:
        assert is_a_root(leg, pose, r), (r, roots)
    # the construction's own root is found, where it is a simple root of the leg as built in floats
    k0 = case.k0[i]
    eps0 = 2 * abs(float(exact(leg, pose, k0)[0])) / max(abs(slope(leg, pose, k0)), 1e-300) + 4 * U * abs(k0)
    if changes_sign(leg, pose, k0 - 2 * eps0, k0 + 2 * eps0):
        assert any(abs(r - k0) <= 2 * eps0 + 2 * root_radius(leg, pose, r) for r in roots), (k0, eps0, roots)
    # every sign change seen by dense sampling brackets a reported root
    ks = np.linspace(lo, hi, SAMPLES)
    g = closure_values(leg, pose, ks)
    for j in np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]:
        assert bracketed(leg, pose, ks, g, j, roots), (ks[j], ks[j + 1], g[j], g[j + 1], roots)


def arc_tangent(l, k):
    """du1/dk of Eq. 1 in closed form, k != 0: [(l k sin lk - (1 - cos lk)) / k^2, (l k cos lk - sin lk) / k^2]."""
    c, s = math.cos(l * k), math.sin(l * k)
    return ((l * k * s - 2 * math.sin(l * k / 2) ** 2) / (k * k), (l * k * c - s) / (k * k))


def folded_leg(k0: float, gap: float) -> tuple[Leg, tuple]:
    """An FRR leg whose closure has a double root at k0, its rigid link then shortened by `gap`.

    With a = w - L e and e orthogonal to dw/dk (w = B - Q1 u1), both g and
    dg/dk vanish at k0: the circle |w - a| = L is tangent to the tip's path.
    Shortening L by `gap` makes it cut the path twice near k0, or not at all.
    """
    l, psi, L = 0.1, 0.3, 0.08
    pose = (0.01, -0.02, 0.1)
    tip = rot(psi, arc_tip(l, k0))
    dtip = rot(psi, arc_tangent(l, k0))
    w = (pose[0] - tip[0], pose[1] - tip[1])       # b = 0: B is the platform origin
    e = (-dtip[1], dtip[0])
    n = math.hypot(*e)
    a = (w[0] - L * e[0] / n, w[1] - L * e[1] / n)
    return Leg("FRR", a=a, b=(0.0, 0.0), link_length=l, link_angle=psi, rigid_length=L - gap), pose


@pytest.mark.parametrize("k0", [-40.0, -3.0, 5.0, 25.0])
@pytest.mark.parametrize("gap", [1e-6, 1e-9, -1e-9])
def test_roots_near_a_double_root_are_found(k0, gap):
    """A fine sample around k0 decides whether the pair is real (two sign changes) or not.

    A real pair: each sign change brackets a reported root, and each is a root (module
    docstring).  No pair: at
    most one reported root near k0, never a spurious pair, and it is a near-double root by
    leg_roots' contract, within reach of k0 (a critical point of g to rounding, by construction).
    """
    leg, pose = folded_leg(k0, gap)
    roots = leg_roots(leg, pose)
    ks = np.linspace(k0 - 0.5, k0 + 0.5, 400001)
    g = closure_values(leg, pose, ks)
    changes = np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]
    near = [r for r in roots if abs(r - k0) < 0.5]
    if len(changes) == 2:
        assert len(near) == 2 and all(bracketed(leg, pose, ks, g, j, near) for j in changes), (near, ks[changes])
        assert all(is_a_root(leg, pose, r) for r in near), near
    else:
        assert len(changes) == 0 and len(near) <= 1, (near, ks[changes])
        assert all(is_a_root(leg, pose, r) and abs(r - k0) <= double_root_reach(leg, pose, k0) for r in near)


@pytest.mark.parametrize("word", list(DESIGNS))
def test_every_reference_robot_has_postures_at_home(word):
    robot = reference_robot(word)
    analysis = working_modes(robot, robot.home_pose)
    assert all(len(leg) >= 1 for leg in analysis.legs)
    assert len(analysis.modes) == math.prod(len(leg) for leg in analysis.legs)
    home = home_postures(robot)
    assert home is not None
    chosen = [analysis.legs[i][j].kappa for i, j in enumerate(home)]
    if word in ("RFP", "FRP", "RPF", "FPR"):   # kinematics.md: the straight link closes at home
        # k = 0 closes the reference geometry up to the rounding of its parameters (degrees to radians, cos,
        # sin): the exact root is within 2 |g(0)| / |g_k(0)| of 0, the float root within 2 eps_r of it
        pose = robot.home_pose
        for leg, k in zip(robot.legs, chosen):
            off = 2 * abs(float(exact(leg, pose, 0.0)[0])) / abs(slope(leg, pose, 0.0))
            assert abs(k) <= off + 2 * root_radius(leg, pose, k), (k, off)
    else:                                     # else the smallest positive root
        assert all(k > 0 for k in chosen)
        for i, j in enumerate(home):
            assert all(p.kappa <= 0 for p in analysis.legs[i][:j])


@settings(max_examples=40)
@given(data=st.data())
def test_rfr_postures_come_in_opposite_curvature_pairs(data):
    """Paper Sec. 4.2.1: two postures per leg, same |kappa|, opposite bending (one, straight, at the fold).

    RFR's closure |B - a|^2 - l^2 F(1, lk/2)^2 is even in k exactly, so its roots are +-k*.
    Each float root r is within eps_r of an exact root (module docstring), so the pair
    satisfies |r0 + r1| <= 2 eps_r0 + 2 eps_r1; near the fold (k* -> 0, g_k -> 0) eps_r grows
    as the roots' conditioning does.  A single root is the double root at k = 0 (|B - a| = l),
    reported within reach of that critical point.
    """
    case = data.draw(cases("RFR"))
    for leg in case.robot.legs:
        roots = leg_roots(leg, case.pose)
        if len(roots) == 1:
            assert abs(roots[0]) <= double_root_reach(leg, case.pose, 0.0), roots
        else:
            assert len(roots) == 2, roots
            bound = 2 * root_radius(leg, case.pose, roots[0]) + 2 * root_radius(leg, case.pose, roots[1])
            assert abs(roots[0] + roots[1]) <= bound, (roots, bound)


def test_rfr_type_I_at_the_straight_link():
    """Paper Sec. 4.2.1: k_i = 0 where the link is straight (|B - a| = l), i.e. K singular."""
    robot = reference_robot("RFR")
    leg = robot.legs[0]
    entry = leg_function("RFR", "row_entry")(NUMPY, 0.0, 0.0, 0.0, 0.0, *leg.parameters())[3]
    assert entry == 0.0


def test_postures_report_joint_values_and_limits():
    robot = reference_robot("PFR")
    for leg in robot.legs:
        for p in leg_postures(leg, robot.home_pose):
            assert p.stroke is not None and set(p.revolute) == {"R_B"} and p.within_limits


def test_an_rfr_leg_built_at_a_subnormal_curvature_closes_at_its_pose():
    """The strategies' legs close at their pose with their drawn curvature, down to subnormal ones: a leg built
    at k0 = 2.2250738585e-313 (the example Hypothesis found: |B - a| came out 2.7e-11 of the link length too
    long, so the leg reached nowhere and the pairs test above found no root) has |B - a| = l to the last ulp,
    and leg_roots finds its double root at 0 (g(0) = |B - a|^2 - l^2 is then exactly 0), within the reach the
    pairs test allows it."""
    from tests.strategies import arc_tip, leg_closing_at

    l, k0 = 0.15625, 2.2250738585e-313
    assert math.hypot(*arc_tip(l, k0)) == l
    leg = leg_closing_at("RFR", (0.0, 0.0, 0.0), l=l, k0=k0, b=(0.0, 0.0), beta=0.0)
    roots = leg_roots(leg, (0.0, 0.0, 0.0))
    assert len(roots) == 1 and abs(roots[0]) <= double_root_reach(leg, (0.0, 0.0, 0.0), 0.0), roots
