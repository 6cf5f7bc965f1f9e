"""Certified forward kinematics, held to an independent float solver and to its own claims.

The independent solver is written here from kinematics.md's closures with
plain ``math`` (the arc of Eq. 1, no generated code) and solved by Newton's
method with a finite-difference Jacobian from many starts.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pcr_certify.certify.fk import forward_kinematics
from pcr_certify.cli import main
from pcr_certify.symbolic.postures import det_J, leg_roots

from tests.helpers import EXAMPLES, reference_robot

WIDE = ((-0.1, 0.1), (-0.1, 0.1), (-1.0, 1.0))


# -- an independent float model: kinematics.md's table, in plain math ---------------------------

def rot(t, v):
    c, s = math.cos(t), math.sin(t)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


def arc(l, k):
    """Eq. 1: u1 = [(1 - cos lk)/k, sin(lk)/k], with 1 - cos x = 2 sin(x/2)^2 (no cancellation near k = 0)."""
    if k == 0:
        return (0.0, l)
    return (2 * math.sin(l * k / 2) ** 2 / k, math.sin(l * k) / k)


def closure(leg, pose, k):
    """g_i of kinematics.md for RFR, FRR and FPR, from the table's own words."""
    x, y, phi = pose
    B = tuple(p + q for p, q in zip((x, y), rot(phi, leg.b)))
    a, l = leg.a, leg.link_length
    if leg.word == "RFR":
        rho = 2 * math.sin(l * k / 2) / k if k else l
        return (B[0] - a[0]) ** 2 + (B[1] - a[1]) ** 2 - rho ** 2
    tip = rot(leg.link_angle, arc(l, k))
    v = (B[0] - a[0] - tip[0], B[1] - a[1] - tip[1])
    if leg.word == "FRR":
        return v[0] ** 2 + v[1] ** 2 - leg.rigid_length ** 2
    assert leg.word == "FPR"
    d = rot(leg.link_angle - l * k, (math.cos(leg.prismatic_angle), math.sin(leg.prismatic_angle)))
    n = (-d[1], d[0])
    return n[0] * v[0] + n[1] * v[1]


def float_solutions(robot, kappas, box, starts=300, seed=1):
    """Newton (central differences, 40 steps) from random starts; the distinct converged poses inside the box."""
    rng = random.Random(seed)
    found = []
    for _ in range(starts):
        p = np.array([rng.uniform(lo, hi) for lo, hi in box])
        for _ in range(40):
            F = np.array([closure(leg, p, k) for leg, k in zip(robot.legs, kappas)])
            J = np.empty((3, 3))
            for j in range(3):
                h = 1e-7 * (box[j][1] - box[j][0])
                e = np.zeros(3)
                e[j] = h
                J[:, j] = [(closure(leg, p + e, k) - closure(leg, p - e, k)) / (2 * h)
                           for leg, k in zip(robot.legs, kappas)]
            try:
                step = np.linalg.solve(J, F)
            except np.linalg.LinAlgError:
                break
            p = p - step
            if not np.all(np.isfinite(p)) or np.max(np.abs(p)) > 10:
                break
            if np.max(np.abs(step) / [hi - lo for lo, hi in box]) < 1e-13:
                if all(lo <= v <= hi for v, (lo, hi) in zip(p, box)) and \
                        not any(np.max(np.abs(p - q) / [hi - lo for lo, hi in box]) < 1e-8 for q in found):
                    found.append(p.copy())
                break
    return found


def mismatches(result, floats, margin=1e-6):
    """Float solutions (at least ``margin`` of the box inside it) in no certified uniqueness box, and certified
    solutions no float start found.

    A float Newton solution that converged (steps below 1e-13 of the box) is
    within about cond(J) * 1e-16 of a true solution; the certified
    uniqueness boxes are at least 1e-9 of the box wide, so a true solution
    and its float approximation fall in the same one.
    """
    box = result.box
    inner = [p for p in floats if all(lo + margin * (hi - lo) < v < hi - margin * (hi - lo) for v, (lo, hi) in zip(p, box))]
    unmatched = [p for p in inner if not any(all(lo <= v <= hi for v, (lo, hi) in zip(p, s.unique_in))
                                             for s in result.solutions)]
    missed = [s for s in result.solutions if not any(all(lo <= v <= hi for v, (lo, hi) in zip(p, s.unique_in))
                                                     for p in floats)]
    return unmatched, missed


def home_curvatures(robot):
    from pcr_certify.symbolic.postures import home_postures

    return [leg_roots(leg, robot.home_pose)[j] for leg, j in zip(robot.legs, home_postures(robot))]


@pytest.fixture(scope="module")
def rfr_wide():
    robot = reference_robot("RFR")
    kappas = home_curvatures(robot)
    return robot, kappas, forward_kinematics(robot, kappas, WIDE)


def test_every_float_solution_is_certified_and_every_certified_one_is_found(rfr_wide):
    robot, kappas, result = rfr_wide
    assert result.complete and result.count >= 2          # home and at least one more assembly mode
    floats = float_solutions(robot, kappas, WIDE)
    unmatched, missed = mismatches(result, floats)
    assert not unmatched and not missed
    # the check itself can fail: with a certified solution removed, its float twin is unmatched
    dropped = type(result)(result.curvatures, result.box, result.solutions[1:], [], 0)
    assert mismatches(dropped, floats)[0]


def test_solutions_satisfy_the_closures_and_their_postures_are_the_float_roots(rfr_wide):
    """At the centre c of the tight enclosure T: |g_i(c)| <= sum_j |dg_i/dx_j| w_j + 1e-13 S (mean value over T,
    which holds the true zero, plus the float evaluation's rounding, S = |B - a|^2 + rho^2 <= 1 m^2 here)."""
    robot, kappas, result = rfr_wide
    for s in result.solutions:
        c = s.centre
        widths = [hi - lo for lo, hi in s.pose]
        assert max(widths) < 1e-12
        for leg, k, posture in zip(robot.legs, kappas, s.legs):
            g = closure(leg, c, k)
            grad = [(closure(leg, [v + (1e-7 if j == m else 0) for m, v in enumerate(c)], k) - g) / 1e-7 for j in range(3)]
            assert abs(g) <= sum(abs(d) * w for d, w in zip(grad, widths)) + 1e-13
            roots = leg_roots(leg, c)
            assert posture.simple and posture.roots == len(roots)
            assert posture.index == min(range(len(roots)), key=lambda j: abs(roots[j] - k))
        assert s.det_sign == (1 if det_J(robot, c, kappas) > 0 else -1)


def test_a_curvature_triple_of_a_pose_has_that_pose_among_its_solutions():
    robot = reference_robot("FPR")
    pose = (0.004, -0.003, 0.05)
    kappas = [leg_roots(leg, pose)[1] for leg in robot.legs]
    box = ((-0.01, 0.01), (-0.01, 0.01), (-0.1, 0.1))
    result = forward_kinematics(robot, kappas, box)
    assert result.complete
    near = [s for s in result.solutions if max(abs(a - b) for a, b in zip(s.centre, pose)) < 1e-9]
    assert len(near) == 1
    floats = float_solutions(robot, kappas, box, starts=60)
    assert mismatches(result, floats) == ([], [])


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(x=st.floats(-0.015, 0.015), y=st.floats(-0.015, 0.015), phi=st.floats(-0.15, 0.15),
       word=st.sampled_from(["RFR", "FRR"]))
def test_forward_kinematics_of_the_curvatures_of_a_pose_finds_it_and_nothing_the_float_solver_misses(x, y, phi, word):
    """The pose's own curvatures (float roots, within ~1e-15 of exact): a certified solution within
    |J^-1| |dg/dk| 1e-13 of the pose, here < 1e-9 (J well conditioned away from det J = 0, checked)."""
    robot = reference_robot(word)
    pose = (x, y, phi)
    kappas = [min(leg_roots(leg, pose), key=lambda r: abs(r - k)) for leg, k in zip(robot.legs, home_curvatures(robot))]
    if abs(det_J(robot, pose, kappas)) < 1e-6:
        return                                    # near a type II singularity: the pose is not an isolated solution
    box = ((x - 0.004, x + 0.004), (y - 0.004, y + 0.004), (phi - 0.04, phi + 0.04))
    result = forward_kinematics(robot, kappas, box)
    assert any(max(abs(a - b) for a, b in zip(s.centre, pose)) < 1e-9 for s in result.solutions)
    if result.complete:
        assert mismatches(result, float_solutions(robot, kappas, box, starts=40)) == ([], [])


def test_fk_command_prints_and_refuses_bad_input(capsys):
    path = str(EXAMPLES / "3-RFR.toml")
    ks = [f"{k!r}" for k in home_curvatures(reference_robot("RFR"))]
    assert main(["fk", path, "--curvatures", *ks]) == 0
    out = capsys.readouterr().out
    assert "1 solution(s) in X0, the count proven complete" in out and "working mode [1, 1, 1]" in out
    assert main(["fk", path, "--curvatures", *ks, "--json"]) == 0
    import json

    doc = json.loads(capsys.readouterr().out)
    assert doc["count"] == 1 and doc["complete"] and doc["solutions"][0]["det_J_sign"] == 1
    assert main(["fk", path, "--curvatures", "1e3", "0", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--curvatures: leg 1" in err
    assert main(["fk", path, "--curvatures", *ks, "--box", "1", "0", "0", "1", "0", "1"]) == 2
    assert "--box" in capsys.readouterr().err


def test_a_singular_solution_stays_undecided_and_a_boundary_one_is_flagged():
    """At phi = -10 deg the reference 3-RFR's untwisted platform has concurrent lines (det J = 0): that pose's
    curvatures have no regular solution there, so the count is not claimed; a solution on a face of X0 is
    reported as such, neither counted in nor out."""
    robot = reference_robot("RFR")
    pose = (0.0, 0.0, -math.radians(10))
    ks = [leg_roots(leg, pose)[1] for leg in robot.legs]
    result = forward_kinematics(robot, ks, ((-0.002, 0.002), (-0.002, 0.002), (-0.18, -0.17)), min_width=1e-4)
    assert not result.complete and result.undecided
    assert any(all(lo <= v <= hi for v, (lo, hi) in zip(pose, u)) for u in result.undecided)
    assert all(abs(s.centre[2] - pose[2]) > 1e-6 for s in result.solutions)
    edge = forward_kinematics(robot, home_curvatures(robot), ((0.0, 0.01), (-0.01, 0.01), (-0.1, 0.1)))
    assert edge.count == 0 and not edge.complete and [s.in_box for s in edge.solutions] == [None]
