"""Certified paths, held to a dense float scan: the postures continued in small steps, det J's sign along them.

The scan is independent of the proof and of the generated code: 3-RFR's
closure |B - a|^2 - rho(k)^2 and row of J (u, u . E Q b), u = B - a
(paper Eqs. 10-11), are written here in plain math; each leg's root is
continued by Newton's method (central-difference derivative) from the
previous step's, in steps small enough that it moves far less than the
distance 2|k| to the other root.
"""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pcr_certify.certify.data import Status
from pcr_certify.certify.path import PathError, certify_path, read_path
from pcr_certify.cli import main
from pcr_certify.symbolic.postures import det_J, home_postures, leg_roots

from tests.helpers import EXAMPLES, reference_robot

RFR = reference_robot("RFR")


def lerp(p, q, u):
    return tuple(q) if u == 1 else tuple(a + u * (b - a) for a, b in zip(p, q))


def u_vector(leg, pose):
    x, y, phi = pose
    c, s = math.cos(phi), math.sin(phi)
    B = (x + c * leg.b[0] - s * leg.b[1], y + s * leg.b[0] + c * leg.b[1])
    return (B[0] - leg.a[0], B[1] - leg.a[1]), (B[0] - x, B[1] - y)


def rfr_closure(leg, pose, k):
    u, _ = u_vector(leg, pose)
    l = leg.link_length
    rho = 2 * math.sin(l * k / 2) / k if k else l
    return u[0] ** 2 + u[1] ** 2 - rho ** 2


def rfr_det(robot, pose):
    rows = []
    for leg in robot.legs:
        u, qb = u_vector(leg, pose)
        rows.append((u[0], u[1], u[0] * -qb[1] + u[1] * qb[0]))     # u . E Q b, E = R(90 deg)
    (a, b, c), (d, e, f), (g, h, i) = rows
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def newton(leg, pose, k):
    for _ in range(60):
        g = rfr_closure(leg, pose, k)
        h = 1e-6 * max(1.0, abs(k))
        dg = (rfr_closure(leg, pose, k + h) - rfr_closure(leg, pose, k - h)) / (2 * h)
        if dg == 0:
            return math.nan
        step = g / dg
        k -= step
        if abs(step) < 1e-13 * max(1.0, abs(k)):
            return k
    return math.nan


def scan(robot, poses, start, steps=400):
    """Float continuation along the polyline: per sample (segment, u, pose, roots followed, det J)."""
    ks = list(start)
    out = []
    for j in range(len(poses) - 1):
        for n in range(steps + 1):
            u = n / steps
            pose = lerp(poses[j], poses[j + 1], u)
            ks = [newton(leg, pose, k) if math.isfinite(k) else math.nan for leg, k in zip(robot.legs, ks)]
            out.append((j, u, pose, tuple(ks), rfr_det(robot, pose) if all(map(math.isfinite, ks)) else math.nan))
    return out


def home_start(robot, pose):
    from dataclasses import replace

    chosen = home_postures(replace(robot, home_pose=pose))
    return [leg_roots(leg, pose)[j] for leg, j in zip(robot.legs, chosen)]


def regular_along(result, samples, robot):
    """Every sample: each followed root simple (3-RFR: |k| >= 1e-6, away from the fold k = 0 where +-k meet)
    and det J of the certified sign (RFR's det J does not depend on the postures); the certified vertex
    curvatures equal the continued roots to their enclosure's width plus Newton's error (|g| / |dg/dk| with
    |g| ~ 1e-17 and |dg/dk| ~ 1e-3: 1e-12 is ample)."""
    problems = []
    for j, u, _, ks, det in samples:
        if not (det * result.det_sign > 0):
            problems.append(("det", j, u))
        if not all(math.isfinite(k) and abs(k) >= 1e-6 for k in ks):
            problems.append(("fold", j, u))
    vertices = [s for s in samples if s[1] == 1.0] + [samples[0]]
    for p in result.points:
        match = [s for s in vertices if s[2] == tuple(p.pose)]
        for (lo, hi), k in zip(p.curvatures, match[0][3]):
            if not lo - 1e-12 <= k <= hi + 1e-12:
                problems.append(("curvature", p.t))
    return problems


def test_a_certified_path_is_regular_all_along_the_dense_scan():
    poses = [(0.0, 0.0, 0.0), (0.01, 0.0, 0.0), (0.01, 0.01, 0.1), (-0.01, 0.005, -0.05)]
    result = certify_path(RFR, poses)
    assert result.status == Status.REGULAR and len(result.points) == len(poses)
    samples = scan(RFR, poses, home_start(RFR, poses[0]))
    assert regular_along(result, samples, RFR) == []
    # the check can fail: the opposite det sign, or a vertex curvature off by 1e-9, is caught
    flipped = type(result)(result.status, result.start_postures, -result.det_sign, result.points)
    assert regular_along(flipped, samples, RFR)
    off = type(result)(result.status, result.start_postures, result.det_sign,
                       [type(p)(p.t, p.pose, [(lo + 1e-9, hi + 1e-9) for lo, hi in p.curvatures], p.det_sign)
                        for p in result.points])
    assert regular_along(off, samples, RFR)


def test_a_type2_stop_has_det_J_of_both_signs_at_its_witness_poses_and_the_scan_agrees():
    poses = [(0.0, 0.0, 0.0), (0.0, 0.0, -0.5)]
    result = certify_path(RFR, poses)
    assert result.status == Status.TYPE2
    t0, t1 = result.stop["t"]
    samples = scan(RFR, poses, home_start(RFR, poses[0]), steps=800)
    first_flip = next(s for s in samples if s[4] * result.det_sign < 0)
    before = [s for s in samples if s[1] <= t0]
    assert all(s[4] * result.det_sign > 0 for s in before)           # regular up to the certified part
    assert t0 - 1e-9 <= first_flip[1] <= t1 + 1 / 800 + 1e-9           # the scan's flip is in the witness piece
    p, q = result.stop["poses"]
    ks_p = [min(leg_roots(leg, p), key=lambda r: abs(r - k)) for leg, k in zip(RFR.legs, before[-1][3])]
    assert det_J(RFR, p, ks_p) * result.det_sign > 0
    ks_q = [min(leg_roots(leg, q), key=lambda r: abs(r - k)) for leg, k in zip(RFR.legs, ks_p)]
    assert det_J(RFR, q, ks_q) * result.det_sign < 0
    assert math.isclose(p[2], -math.radians(10), abs_tol=1e-9)       # the untwisted platform: concurrent lines


def test_a_fold_stop_leaves_no_root_in_its_interval_at_the_far_witness():
    poses = [(0.0, 0.0, 0.0), (0.0, -0.05, 0.0)]
    result = certify_path(RFR, poses)
    assert result.status == Status.TYPE1 and result.stop["leg"] == 1
    lo, hi = result.stop["curvature_interval"]
    p, q = result.stop["poses"]
    leg = RFR.legs[0]
    assert [r for r in leg_roots(leg, p) if lo <= r <= hi]              # the followed root is there at the start
    assert not [r for r in leg_roots(leg, q) if lo <= r <= hi]          # and gone at the end
    samples = scan(RFR, poses, home_start(RFR, poses[0]), steps=200)
    lost = next(s for s in samples if not math.isfinite(s[3][0]) or abs(s[3][0]) < 1e-3 or s[3][0] < 0)
    assert result.stop["t"][0] - 1e-9 <= lost[1] <= result.stop["t"][1] + 1 / 200


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(x=st.floats(-0.02, 0.02), y=st.floats(-0.02, 0.02), phi=st.floats(-0.3, 0.3))
def test_sampled_poses_of_a_certified_path_are_regular_in_its_mode(x, y, phi):
    poses = [(0.0, 0.0, 0.0), (x, y, phi)]
    result = certify_path(RFR, poses)
    samples = scan(RFR, poses, home_start(RFR, poses[0]), steps=60)
    if result.status == Status.REGULAR:
        assert regular_along(result, samples, RFR) == []
    elif result.status == Status.TYPE2:
        # 1e-6 of the segment off the proven sign change, |det J| ~ 1e-10 >> its float error (~1e-18)
        t0, t1 = result.stop["t"]
        before, after = lerp(poses[0], poses[1], t0 - 1e-6), lerp(poses[0], poses[1], t1 + 1e-6)
        assert rfr_det(RFR, before) * result.det_sign > 0 > rfr_det(RFR, after) * result.det_sign
    else:
        assert result.status in (Status.TYPE1, Status.LIMIT, Status.UNDECIDED)


def test_time_stamped_csv_and_given_curvatures(tmp_path):
    f = tmp_path / "traj.csv"
    f.write_text("# a trajectory\nt,x,y,phi\n0,0,0,0\n0.5,0.005,0,0\n2.0,0.005,0.005,0\n")
    poses, times = read_path(f)
    assert times == [0.0, 0.5, 2.0] and poses[1] == (0.005, 0.0, 0.0)
    mirrored = [-k for k in home_start(RFR, poses[0])]                  # RFR: the other bending of every leg
    result = certify_path(RFR, poses, times, mirrored)
    assert result.certified and [p.t for p in result.points] == times
    assert all(hi < 0 for p in result.points for _, hi in p.curvatures)
    with pytest.raises(PathError, match="expected a root"):
        certify_path(RFR, poses, times, [1.0, 1.0, 1.0])


@pytest.mark.parametrize("text, message", [
    ("0,0,0\n", "at least two poses"),
    ("0,0,0\n1,2\n", "row 2"),
    ("t,x,y,phi\n1,0,0,0\n0,0,0,0.1\n", "increasing"),
    ("0,0,zero\n0,0,0\n", "expected numbers"),
])
def test_bad_path_files_are_refused_in_one_line(tmp_path, capsys, text, message):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    assert main(["path", str(EXAMPLES / "3-RFR.toml"), str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "bad.csv" in err


def test_path_command_text_and_json(tmp_path, capsys):
    f = tmp_path / "p.csv"
    f.write_text("0,0,0\n0.01,0,0\n")
    assert main(["path", str(EXAMPLES / "3-RFR.toml"), str(f)]) == 0
    assert "CERTIFIED" in capsys.readouterr().out
    g = tmp_path / "q.csv"
    g.write_text("0,0,0\n0,0,-0.5\n")
    assert main(["path", str(EXAMPLES / "3-RFR.toml"), str(g), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "type2" and not doc["certified"] and len(doc["stop"]["poses"]) == 2


def test_a_limit_stop_is_where_the_continued_root_crosses_the_curvature_limit():
    """Limits [-12, 12] 1/m: the scan's root of leg 1 reaches 12 inside the witness interval (to the scan's step),
    stays below it up to the certified part's end, and the check fails on a limit the scan never reaches."""
    from dataclasses import replace

    robot = RFR.with_legs([replace(leg, curvature_limits=(-12.0, 12.0)) for leg in RFR.legs])
    poses = [(0.0, 0.0, 0.0), (0.0, 0.02, 0.0)]
    result = certify_path(robot, poses)
    assert result.status == Status.LIMIT and result.stop["leg"] == 1
    t0, t1 = result.stop["t"]
    samples = scan(robot, poses, home_start(robot, poses[0]), steps=2000)

    def crossing(limit):
        return next((s[1] for s in samples if s[3][0] > limit), None)

    assert t0 - 1e-9 <= crossing(12.0) <= t1 + 1 / 2000
    assert all(s[3][0] < 12.0 for s in samples if s[1] <= result.stop["last_regular"]["t"])
    assert t1 - t0 < 1e-9 and result.stop["last_regular"]["t"] > t0 - 1e-5
    assert crossing(30.0) is None
