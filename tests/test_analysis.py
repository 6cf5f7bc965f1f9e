"""The home aspect, the zones, the paper-claim checks and the report, held to independent numbers."""

from __future__ import annotations

import html
import math
import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pcr_certify.certify.box import Box
from pcr_certify.certify.data import Cell, Leaf, ModeResult, RootCount
from pcr_certify.cli import main
from pcr_certify.jobs import certify_robot
from pcr_certify.regions.aspect import FaceIndex, aspect_from, continued_cell, home_aspect
from pcr_certify.regions.claims import check_claims
from pcr_certify.regions.mapfile import write_map
from pcr_certify.regions.report import analyse, write_report
from pcr_certify.regions.zones import zones
from pcr_certify.symbolic.postures import leg_roots, working_modes

from tests.helpers import reference_robot

BOX = Box((-0.02, -0.02, -0.2), (0.02, 0.02, 0.2))


@pytest.fixture(scope="module")
def rfr():
    robot = reference_robot("RFR")
    m, _ = certify_robot(robot, BOX, tuple(w / 8 for w in BOX.widths), workers=1)
    leaves = m.leaves
    asp = home_aspect(robot, leaves, BOX)
    return robot, m, leaves, asp, zones(robot, asp, leaves, BOX)


# -- the face-continuity rule ---------------------------------------------------------

def posture(lo, hi, s=1):
    return Cell(lo, hi, "posture", s, (lo, hi))


def test_overlapping_cells_of_one_slope_continue_and_others_do_not():
    a = posture(1.0, 3.0)
    assert continued_cell(a, [Cell(-5.0, 2.5, "free", -1), posture(2.5, 6.0)]) == 0
    assert continued_cell(a, [posture(2.0, 6.0, -1)]) is None              # other slope: another root
    assert continued_cell(a, [posture(3.0, 6.0)]) is None                  # touching ends only
    assert continued_cell(a, [Cell(0.0, 4.0, "fold", 0, None, ((0, 0, 0), 0))]) is None


def two_leaves(cells_a, cells_b, sign_b=1):
    root = Box((0.0, 0.0, 0.0), (2.0, 1.0, 1.0))
    left, right = Box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), "a"), Box((1.0, 0.0, 0.0), (2.0, 1.0, 1.0), "A")
    return root, [Leaf(left, [cells_a] * 3, [ModeResult((0, 0, 0), "regular", 1)], 53),
                  Leaf(right, [cells_b] * 3, [ModeResult((0, 0, 0), "regular", sign_b)], 53)]


def test_the_aspect_crosses_a_face_only_where_the_postures_continue():
    root, leaves = two_leaves([posture(1.0, 3.0)], [posture(2.0, 4.0)])
    assert set(aspect_from(leaves, root, 0, (0, 0, 0)).leaves) == {0, 1}
    root, leaves = two_leaves([posture(1.0, 3.0)], [posture(3.5, 4.0)])
    asp = aspect_from(leaves, root, 0, (0, 0, 0))
    assert set(asp.leaves) == {0} and asp.boundary == [(1, None, "discontinued")]


def test_a_sign_change_across_a_continued_face_is_reported_as_a_broken_map():
    root, leaves = two_leaves([posture(1.0, 3.0)], [posture(2.0, 4.0)], sign_b=-1)
    with pytest.raises(ValueError, match="changes sign"):
        aspect_from(leaves, root, 0, (0, 0, 0))


def test_face_index_finds_exactly_the_boxes_sharing_a_face_of_positive_area(rfr):
    _, _, leaves, _, _ = rfr
    index = FaceIndex(leaves, BOX)
    rng = random.Random(3)
    for n in rng.sample(range(len(leaves)), 12):
        found = {m for m, _, _ in index.neighbours(n)}
        a = leaves[n].box
        brute = set()
        for m, lf in enumerate(leaves):
            b = lf.box
            for axis in range(3):
                touch = a.hi[axis] == b.lo[axis] or a.lo[axis] == b.hi[axis]
                others = all(max(a.lo[i], b.lo[i]) < min(a.hi[i], b.hi[i]) for i in range(3) if i != axis)
                if m != n and touch and others:
                    brute.add(m)
        assert found == brute


def test_postures_agree_on_every_face_the_aspect_crosses(rfr):
    """At sampled poses of each shared face, both leaves' cells hold the same float root."""
    robot, _, leaves, asp, _ = rfr
    index = FaceIndex(leaves, BOX)
    rng = random.Random(5)
    checked = 0
    for n in rng.sample(sorted(asp.leaves), min(15, len(asp.leaves))):
        for m, axis, side in index.neighbours(n):
            if m not in asp.leaves:
                continue
            a, b = leaves[n].box, leaves[m].box
            pose = [rng.uniform(max(a.lo[i], b.lo[i]), min(a.hi[i], b.hi[i])) for i in range(3)]
            pose[axis] = a.hi[axis] if side > 0 else a.lo[axis]
            for i, leg in enumerate(robot.legs):
                ca = [c for c in leaves[n].legs[i] if c.kind != "free"][asp.leaves[n][i]]
                cb = [c for c in leaves[m].legs[i] if c.kind != "free"][asp.leaves[m][i]]
                ra = [r for r in leg_roots(leg, pose) if ca.lo <= r <= ca.hi]
                rb = [r for r in leg_roots(leg, pose) if cb.lo <= r <= cb.hi]
                assert len(ra) == 1 and len(rb) == 1 and math.isclose(ra[0], rb[0], rel_tol=1e-9, abs_tol=1e-9)
                checked += 1
    assert checked > 0


# -- the zones ---------------------------------------------------------------------

def mode_det(robot, lf, idx, pose) -> float:
    """Float det J at a pose of leaf lf, on the postures its cells ``idx`` hold (found independently)."""
    wm = working_modes(robot, pose)
    cells = [[c for c in lf.legs[i] if c.kind != "free"][j] for i, j in enumerate(idx)]
    picks = []
    for i, c in enumerate(cells):
        js = [j for j, p in enumerate(wm.legs[i]) if c.lo <= p.kappa <= c.hi]
        assert len(js) == 1, "a proven posture cell holds exactly one root"
        picks.append(js[0])
    return next(m.det_J for m in wm.modes if tuple(m.postures) == tuple(picks))


def home_det_sign(robot, leaves, asp, pose) -> set[int]:
    """Float det J signs, at the pose, of the aspect's mode in every aspect leaf holding the pose."""
    return {1 if mode_det(robot, leaves[n], idx, pose) > 0 else -1
            for n, idx in asp.leaves.items() if leaves[n].box.contains(pose)}


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(r=st.floats(0, 1), t=st.floats(0, 2 * math.pi), u=st.floats(-1, 1), v=st.floats(-1, 1), w=st.floats(-1, 1))
def test_every_sampled_pose_of_a_proven_zone_is_regular_in_the_home_mode(rfr, r, t, u, v, w):
    robot, _, leaves, asp, z = rfr
    x0, y0, phi0 = robot.home_pose
    rho = z["disc"].lower * r
    samples = [(x0 + rho * math.cos(t), y0 + rho * math.sin(t), phi0)]
    hx, hy, hphi = z["box"].detail["half_widths_lower"]
    samples.append((x0 + u * hx, y0 + v * hy, phi0 + w * hphi))
    o = z["orientation"].detail
    samples.append((x0, y0, phi0 + (o["plus_lower"] * w if w >= 0 else o["minus_lower"] * w)))
    for pose in samples:
        assert home_det_sign(robot, leaves, asp, pose) == {asp.sign}


def test_upper_bound_witnesses_show_the_singularity_they_claim(rfr):
    """type2: float det J of both signs on one boundary posture; type1: the followed posture's fold cell
    holds a root on the aspect's face and none at the far witness."""
    robot, _, leaves, asp, z = rfr
    kinds = set()
    for zone in z.values():
        if zone.upper is None:
            continue
        kinds.add(zone.detail["upper_from"])
        p, q = zone.witness
        assert zone.lower <= zone.upper
        if zone.detail["upper_from"] == "type2":
            holders = [(m, mode) for m, mode, status in asp.boundary
                       if status == "type2" and leaves[m].box.contains(p) and leaves[m].box.contains(q)]
            assert any(mode_det(robot, leaves[m], mode, p) > 0 > mode_det(robot, leaves[m], mode, q)
                       for m, mode in holders)
        else:
            walls = [(m, i, c) for m, _, status in asp.boundary if status == "type1"
                     and leaves[m].box.contains(p) and leaves[m].box.contains(q)
                     for i, leg in enumerate(leaves[m].legs) for c in leg if c.kind == "fold"]
            assert any([r for r in leg_roots(robot.legs[i], p) if c.lo < r < c.hi]
                       and not [r for r in leg_roots(robot.legs[i], q) if c.lo < r < c.hi] for _, i, c in walls)
    assert kinds == {"type1", "type2"}       # this map has both kinds of walls around home


def test_zone_upper_witnesses_are_inside_the_zone_they_bound(rfr):
    robot, _, _, _, z = rfr
    x0, y0, phi0 = robot.home_pose
    for name, zone in z.items():
        if zone.upper is None:
            continue
        for p in zone.witness:
            if name == "disc":
                assert p[2] == phi0 and math.hypot(p[0] - x0, p[1] - y0) <= zone.upper
            elif name == "box":
                assert all(abs(p[a] - robot.home_pose[a]) <= zone.upper * zone.detail["ratios"][a] for a in range(3))
            else:
                assert (p[0], p[1]) == (x0, y0) and abs(p[2] - phi0) <= zone.upper


# -- the paper's claims --------------------------------------------------------------

def test_rfr_fold_claim_is_confirmed_on_a_real_map_and_refuted_by_a_fold_away_from_zero(rfr):
    robot, _, leaves, _, _ = rfr
    verdicts = {c["claim"]: c["verdict"] for c in check_claims(robot, leaves)}
    undecided = any(m.status == "undecided" for lf in leaves for m in lf.modes) or \
        any(c.kind == "unresolved" for lf in leaves for leg in lf.legs for c in leg)
    assert verdicts["3-RFR: type I singularities at kappa_i = 0 (straight link)"] == (
        "not contradicted on X0" if undecided else "confirmed on X0")
    fake = Leaf(BOX, [[Cell(1.0, 2.0, "fold", 0, None, (RootCount((0, 0, 0), 0), RootCount((0, 0, 0), 2)))]] * 3, [],
                53)
    verdicts = {c["claim"]: c["verdict"] for c in check_claims(robot, [fake])}
    assert verdicts["3-RFR: type I singularities at kappa_i = 0 (straight link)"] == "contradicted"


def test_a_proven_type2_leaf_contradicts_no_type2_claims():
    robot = reference_robot("FRP")
    leaf = Leaf(BOX, [[posture(1.0, 2.0)]] * 3, [ModeResult((0, 0, 0), "type2", 0, (((0, 0, 0), 1), ((0, 0, 0.1), -1)))],
                53)
    verdicts = {c["claim"]: c["verdict"] for c in check_claims(robot, [leaf])}
    assert verdicts["3-FRP has no type II singularity"] == "contradicted"


# -- the report and the commands ---------------------------------------------------------

def test_report_has_every_section_and_embedded_pictures(rfr, tmp_path):
    _, m, _, _, _ = rfr
    out = tmp_path / "r.html"
    write_report(analyse(m), out)
    text = html.unescape(out.read_text())
    for head in ("Robot", "Run", "Verification", "Volumes", "Home aspect", "Singularity-free zones",
                 "The paper's claims", "Pictures"):
        assert f"<h2>{head}" in text
    assert "verified:" in text and text.count("data:image/png;base64,") >= 5


def test_run_with_aspect_and_report_from_the_command_line(tmp_path, capsys):
    m, r = tmp_path / "m.json", tmp_path / "r.html"
    assert main(["run", str(reference_robot_path("RFR")), "--box", "-0.01", "0.01", "-0.01", "0.01", "-0.1", "0.1",
                 "--eps", "0.25", "--workers", "1", "--quiet", "--out", str(m), "--aspect", "home"]) == 0
    out = capsys.readouterr().out
    assert "home aspect:" in out and "disc" in out and "orientation" in out
    assert main(["report", str(m), "--out", str(r)]) == 0
    assert main(["plot", str(m), "slice", "--out", str(tmp_path / "s.png")]) == 0
    assert (tmp_path / "s.png").stat().st_size > 1000


def reference_robot_path(word):
    from tests.helpers import EXAMPLES

    return EXAMPLES / f"3-{word}.toml"


def test_report_of_a_tampered_map_says_rejected(rfr, tmp_path):
    import json

    _, m, _, _, _ = rfr
    p = tmp_path / "bad.json"
    write_map(p, m)
    lines = [json.loads(line) for line in p.read_text().splitlines()]
    leaf = next(r for r in lines[1:] if r[0] == "F" and any(md[0] == "type2" for md in r[4]))
    n = next(i for i, md in enumerate(leaf[4]) if md[0] == "type2")
    leaf[4][n] = ["regular", 1, 0]          # a proven sign change called regular, on some other proof
    p.write_text("\n".join(json.dumps(r) for r in lines) + "\n")
    assert main(["report", str(p), "--out", str(tmp_path / "bad.html")]) == 1
    assert "REJECTED" in (tmp_path / "bad.html").read_text()

