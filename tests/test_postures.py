"""Float leg postures: every root reported satisfies the closure, and none is missing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pcr_certify.symbolic.designs import DESIGNS
from pcr_certify.symbolic.numeric import NUMPY, leg_function
from pcr_certify.symbolic.postures import home_postures, leg_postures, leg_roots, working_modes
from pcr_certify.symbolic.robot import Leg

from tests.helpers import reference_robot
from tests.strategies import arc_tip, cases, rot

SAMPLES = 20001


def closure_values(leg, pose, ks):
    return np.asarray(leg_function(leg.word, "closure")(NUMPY, *pose, ks, *leg.parameters()), dtype=float)


def closure_scale(leg, pose):
    """The size of the terms of g, for a residual test that does not depend on units."""
    lo, hi = leg.k_range
    ks = np.linspace(lo, hi, 257)
    return float(np.max(np.abs(closure_values(leg, pose, ks)))) + 1e-300


@pytest.mark.parametrize("word", list(DESIGNS))
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_reported_postures_satisfy_the_closure_and_none_is_missing(word, data):
    case = data.draw(cases(word))
    i = data.draw(st.integers(0, 2))
    leg = case.robot.legs[i]
    roots = leg_roots(leg, case.pose)
    assert roots == sorted(roots)
    lo, hi = leg.k_range
    assert all(lo <= r <= hi for r in roots)
    scale = closure_scale(leg, case.pose)
    for r in roots:
        assert abs(closure_values(leg, case.pose, np.array([r]))[0]) <= 1e-10 * scale
    # the construction's own root is found
    assert min(abs(r - case.k0[i]) for r in roots) <= 1e-7 * (hi - lo)
    # every sign change seen by dense sampling brackets a reported root
    ks = np.linspace(lo, hi, SAMPLES)
    g = closure_values(leg, case.pose, ks)
    for j in np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]:
        assert any(ks[j] - 1e-9 <= r <= ks[j + 1] + 1e-9 for r in roots), (ks[j], ks[j + 1], roots)


def folded_leg(k0: float, gap: float) -> tuple[Leg, tuple]:
    """An FRR leg whose closure has a double root at k0, its rigid link then shortened by `gap`.

    With a = w - L e and e orthogonal to dw/dk (w = B - Q1 u1), both g and
    dg/dk vanish at k0: the circle |w - a| = L is tangent to the tip's path.
    Shortening L by `gap` makes it cut the path twice near k0.
    """
    l, psi, L = 0.1, 0.3, 0.08
    pose = (0.01, -0.02, 0.1)
    tip = rot(psi, arc_tip(l, k0))
    dk = 1e-7
    dtip = [(p - m) / (2 * dk) for p, m in zip(rot(psi, arc_tip(l, k0 + dk)), rot(psi, arc_tip(l, k0 - dk)))]
    w = (pose[0] - tip[0], pose[1] - tip[1])       # b = 0: B is the platform origin
    e = (-dtip[1], dtip[0])
    n = math.hypot(*e)
    # the tangency is a fold only if the circle lies on one side: check the outward sense
    a = (w[0] - L * e[0] / n, w[1] - L * e[1] / n)
    return Leg("FRR", a=a, b=(0.0, 0.0), link_length=l, link_angle=psi, rigid_length=L - gap), pose


@pytest.mark.parametrize("k0", [-40.0, -3.0, 5.0, 25.0])
@pytest.mark.parametrize("gap", [1e-6, 1e-9, -1e-9])
def test_roots_near_a_double_root_are_found(k0, gap):
    leg, pose = folded_leg(k0, gap)
    roots = leg_roots(leg, pose)
    # a fine sample around k0 decides whether the pair is real (sign changes) or not
    ks = np.linspace(k0 - 0.5, k0 + 0.5, 400001)
    g = closure_values(leg, pose, ks)
    changes = ks[:-1][np.sign(g[:-1]) * np.sign(g[1:]) < 0]
    near = [r for r in roots if abs(r - k0) < 0.5]
    if len(changes) == 2:
        assert len(near) == 2 and all(abs(r - c) < 1e-4 for r, c in zip(near, changes)), (near, changes)
    else:
        # no real pair: at most the (near-)double root itself, never a spurious pair
        assert len(near) <= 1 and all(abs(r - k0) < 1e-3 for r in near)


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
        assert all(abs(k) < 1e-9 for k in chosen)
    else:                                     # else the smallest positive root
        assert all(k > 0 for k in chosen)
        for i, j in enumerate(home):
            assert all(p.kappa <= 0 for p in analysis.legs[i][:j])


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_rfr_postures_come_in_opposite_curvature_pairs(data):
    """Paper Sec. 4.2.1: two postures per leg, same |kappa|, opposite bending (one, straight, at the fold)."""
    case = data.draw(cases("RFR"))
    for leg in case.robot.legs:
        roots = leg_roots(leg, case.pose)
        if len(roots) == 1:
            assert abs(roots[0]) < 1e-6 * leg.k_range[1]   # |B - a| = l: the two postures meet at k = 0
        else:
            # near the fold g ~ c (k^2 - k0^2), so a rounding error d in g moves a root by d / (2 c k0):
            # pairs of nearly straight links agree only to about sqrt(machine epsilon) of the range
            assert len(roots) == 2 and math.isclose(roots[0], -roots[1], rel_tol=1e-9,
                                                    abs_tol=1e-7 * leg.k_range[1])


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
