"""Zones to a tolerance (``pcr_certify.zonejob``) and their checker (``regions.zonecheck``).

The bounds are held against an independent computation: the home postures
continued in floats along rays from the centre (``symbolic.postures``: the
roots of each leg's closure, the one nearest the last followed), stopping at
the first fold (the followed root vanishes) or sign change of det J.
"""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pcr_certify.certify.box import Box
from pcr_certify.cli import main
from pcr_certify.regions.mapfile import write_map
from pcr_certify.regions.verify import VerifyError
from pcr_certify.regions.zonecheck import check_zone, check_zone_file, file_sha256, write_zone_file, zone_document
from pcr_certify.symbolic.postures import det_J, leg_roots
from pcr_certify.zonejob import certify_zone

from tests.helpers import EXAMPLES, reference_robot

SCAN_STEP = 2e-5        # m (disc) or rad (orientation): the float scan's final step along a ray
COARSE_STEPS = (1e-3, 1e-4)


def _scan(robot, home, direction, t, kappas, sign, step, until):
    """Step from t (postures ``kappas``) until the first fold or det J sign change: (t_event, t_before, kappas
    at t_before), or None before ``until``."""
    while t < until:
        nxt_t = t + step
        pose = tuple(home + nxt_t * np.asarray(direction))
        nxt = []
        for leg, k in zip(robot.legs, kappas):
            roots = leg_roots(leg, pose)
            r = min(roots, key=lambda v: abs(v - k)) if roots else None
            # away from a fold the followed root moves by O(step * dk/dpose); a jump means it vanished
            if r is None or abs(r - k) > 0.05 * (leg.k_range[1] - leg.k_range[0]):
                return nxt_t, t, kappas
            nxt.append(r)
        if np.sign(det_J(robot, pose, nxt)) != sign:
            return nxt_t, t, kappas
        t, kappas = nxt_t, nxt
    return None


def first_singularity(robot, direction, reach=0.06):
    """Distance along ``direction`` (a unit vector in (x, y, phi)) from home to the first fold or det J sign change
    of the home postures continued in floats, or None within ``reach``.

    Located with coarse steps, then again from the last pose before it with finer ones: the event lies in
    (t - SCAN_STEP, t].  A coarse step can only stop early (a fast-moving root near a fold looks like a jump),
    never skip an event the fine scan would see after it, since the fine scan restarts before the stop.
    Near a fold the float roots of the closure are accurate to about the square root of their residual
    (1e-8 of the curvature range), far below the step.
    """
    home = np.array(robot.home_pose)
    kappas = list(robot.home_curvatures)
    sign = np.sign(det_J(robot, tuple(home), kappas))
    t, until = 0.0, reach
    for step in (*COARSE_STEPS, SCAN_STEP):
        hit = _scan(robot, home, direction, t, kappas, sign, step, until)
        if hit is None:
            return None
        event, t, kappas = hit
        until = event
    return event


@pytest.fixture(scope="module")
def rfr():
    return reference_robot("RFR")


@pytest.fixture(scope="module")
def disc_run(rfr):
    """The map search alone (the route every design and kind has)."""
    return certify_zone(rfr, "disc", 2e-2, through_legs=False)


@pytest.fixture(scope="module")
def legs_run(rfr):
    """The same disc through the legs' own coordinates (``certify.legzone``), to the benchmark's tolerance."""
    return certify_zone(rfr, "disc", 1e-4)


@pytest.fixture(scope="module")
def box_legs_run():
    """A box zone through the legs, bounded by type II (3-PFR: det J of the pose, one leg coordinate)."""
    return certify_zone(reference_robot("PFR"), "box", 1e-3)


@pytest.fixture(scope="module")
def orientation_run(rfr):
    return certify_zone(rfr, "orientation", 1e-3)


def write_zone(tmp_path, run, name="zone"):
    map_path = tmp_path / f"{name}.map.json"
    write_map(map_path, run.map)
    doc = zone_document(run, map_path.name, file_sha256(map_path))
    path = tmp_path / f"{name}.json"
    write_zone_file(path, doc)
    return path, doc


def test_the_disc_is_bracketed_to_the_tolerance_and_floats_agree(disc_run, rfr):
    """lower <= every ray's first singularity (+ one scan step), and the ray through the upper bound's witnesses
    meets a singularity no farther than upper + the witnesses' spread + one step."""
    z = disc_run.zone
    assert disc_run.reached and z.upper is not None and 0 < z.lower <= z.upper <= z.lower * (1 + 2e-2)
    moved = disc_run.robot
    hits = []
    for a in np.linspace(0, 2 * math.pi, 24, endpoint=False):
        t = first_singularity(moved, (math.cos(a), math.sin(a), 0.0), reach=0.035)
        assert t is None or z.lower <= t + SCAN_STEP, (a, t, z.lower)
        hits.append(t)
    assert any(t is not None for t in hits)           # the scan does see the walls the zone stops at
    q, p = (np.array(w[:2]) for w in z.witness)
    mid = (q + p) / 2
    t = first_singularity(moved, (*(mid / np.linalg.norm(mid)), 0.0), reach=0.035)
    assert t is not None and t <= z.upper + np.linalg.norm(q - p) + SCAN_STEP


def test_the_orientation_range_is_bracketed_and_floats_agree(orientation_run):
    """The same along phi at the centre, both ways: each side's first singularity lies beyond the proven range."""
    z = orientation_run.zone
    assert orientation_run.reached and z.upper is not None and z.lower <= z.upper <= z.lower * (1 + 1e-3)
    for side, proven in ((1, z.detail["plus_lower"]), (-1, z.detail["minus_lower"])):
        t = first_singularity(orientation_run.robot, (0.0, 0.0, float(side)), reach=0.6)
        assert t is None or proven <= t + SCAN_STEP


def test_an_honest_zone_file_verifies(disc_run, tmp_path, capsys):
    path, _ = write_zone(tmp_path, disc_run)
    assert main(["verify", str(path), "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "verified" in out and "lower bound" in out and "re-proven" in out


def restate(doc):
    """A tampered document's shown fields (bracket, what the upper bound is from, the witness) made to agree with
    its bounds and certificate again, so that the checker judges the claim itself (the shown fields have their
    own test)."""
    from pcr_certify.regions.zonecheck import UPPER_FROM, certificate_pose

    lower, upper = doc["lower"], doc["upper"]
    doc["relative_bracket"] = None if upper is None or lower <= 0 else upper / lower - 1
    cert = doc.get("certificate") or {}
    doc["upper_from"] = None if upper is None else UPPER_FROM.get(cert.get("kind"))
    pose = certificate_pose(cert)
    if pose is not None and doc.get("witness"):
        doc["witness"][-1] = pose
    return doc


@pytest.mark.parametrize("field, value", [("relative_bracket", 1e-12), ("upper_from", "type2"),
                                          ("witness", [[9.0, 9.0, 9.0]])])
def test_fields_shown_beside_the_bounds_must_agree_with_them(legs_run, tmp_path, field, value):
    """The report prints the bracket, the upper bound's kind and its witness next to "verified": a review's
    forgery changed them alone and passed."""
    _, doc = write_zone(tmp_path, legs_run)
    write_zone_file(tmp_path / "bad.json", {**doc, field: value})
    with pytest.raises(VerifyError, match=field):
        check_zone_file(tmp_path / "bad.json")


def _bad(doc, how):
    doc = copy.deepcopy(doc)
    if how == "lower raised":
        doc["lower"] = doc["lower"] * (1 + 1e-9) + 1e-12
    elif how == "upper lowered":
        doc["upper"] = doc["upper"] * (1 - 1e-3)
    elif how == "witness pose moved":
        cert = doc["certificate"]
        target = cert["free"] if cert["kind"] == "type1" else cert["proofs"][0]
        target["pose"][0] = (target["pose"][0] + doc["centre"][0]) / 2     # into the aspect
    elif how == "certificate dropped":
        doc["certificate"] = None
    elif how == "other centre":
        doc["centre"][0] += 1e-6
    return doc


@pytest.mark.parametrize("how", ["lower raised", "upper lowered", "witness pose moved", "certificate dropped",
                                 "other centre"])
def test_a_zone_file_claiming_more_is_rejected(disc_run, tmp_path, how):
    path, doc = write_zone(tmp_path, disc_run)
    bad = tmp_path / "bad.json"
    write_zone_file(bad, {**restate(_bad(doc, how)), "map": doc["map"]})
    with pytest.raises(VerifyError):
        check_zone_file(bad)


def test_a_zone_file_on_another_map_is_rejected(disc_run, orientation_run, tmp_path, capsys):
    path, doc = write_zone(tmp_path, disc_run)
    write_map(tmp_path / doc["map"]["path"], orientation_run.map)         # the map swapped under the zone file
    assert main(["verify", str(path), "--workers", "1"]) == 1
    assert "sha256" in capsys.readouterr().err


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(dx=st.floats(-0.01, 0.01), dy=st.floats(-0.01, 0.01), kind=st.sampled_from(["orientation", "disc"]))
def test_zones_about_any_centre_verify_and_never_invert(rfr, dx, dy, kind):
    """About poses near home, at a coarse tolerance: lower <= upper, and the checker accepts what the job proved."""
    run = certify_zone(rfr, kind, 0.2, centre=(dx, dy, 0.0))
    z = run.zone
    assert z.upper is None or z.lower <= z.upper
    check_zone(json.loads(json.dumps(zone_document(run, "m.json", ""))), run.map)


def test_zones_command_writes_a_zone_file_that_verify_accepts(tmp_path, capsys, disc_run, legs_run, box_legs_run):
    """The orientation zone's upper bound is type II, the disc's type I: between them every field is printed."""
    from tests.test_cli import check_fields

    out = tmp_path / "z.json"
    code = main(["zones", str(EXAMPLES / "3-RFR.toml"), "--kind", "orientation", "--tol", "1e-2", "--quiet",
                 "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0 and "orientation zone: free up to" in text and (tmp_path / "z.map.json").exists()
    _, disc = write_zone(tmp_path, disc_run, "disc")
    _, legs = write_zone(tmp_path, legs_run, "legs")
    _, box = write_zone(tmp_path, box_legs_run, "box")
    check_fields("zones --json", [json.loads(out.read_text()), disc, legs, box])
    assert main(["verify", str(out), "--json"]) == 0
    check_fields("verify --json of a zone file", [json.loads(capsys.readouterr().out)])


@pytest.mark.parametrize("argv, flag", [
    (["--tol", "0"], "--tol"),
    (["--tol", "-1e-3"], "--tol"),
    (["--postures", "0,0,9"], "--postures"),
    (["--pose", "5", "5", "0"], "--pose"),
    (["--ratios", "1", "1", "1"], "--ratios"),            # only with --kind box
    (["--max-rounds", "0"], "--max-rounds"),
])
def test_bad_zone_options_are_one_line_before_any_work(tmp_path, capsys, argv, flag):
    code = main(["zones", str(EXAMPLES / "3-RFR.toml"), *argv, "--out", str(tmp_path / "z.json")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and flag in err[0] and "expected" in err[0], err
    assert not (tmp_path / "z.json").exists()


def test_a_box_zone_is_limited_by_the_box_searched(rfr):
    """No singularity within a tiny box about home: the zone is the box itself (its edge is the limit)."""
    box = Box((-0.002, -0.002, -0.02), (0.002, 0.002, 0.02))
    run = certify_zone(rfr, "box", 1e-3, box=box)
    assert run.reached and run.zone.upper is None and run.zone.lower == 1.0


def test_the_report_shows_zone_files_with_the_checkers_verdict(orientation_run, legs_run, tmp_path, capsys):
    path, doc = write_zone(tmp_path, orientation_run)
    legs, _ = write_zone(tmp_path, legs_run, "legs")
    bad = tmp_path / "bad.json"
    write_zone_file(bad, restate(_bad(doc, "lower raised")))
    html = tmp_path / "r.html"
    code = main(["report", str(tmp_path / doc["map"]["path"]), "--out", str(html), "--quiet", "--all-aspects",
                 "--zone-file", str(path), "--zone-file", str(bad), "--zone-file", str(legs)])
    assert code == 0, capsys.readouterr().err
    page = html.read_text()
    section = page[page.index("Zones to a tolerance"):]
    assert "verified" in section and "REJECTED" in section and "exceeds what the map proves" in section
    assert "through the legs" in section and "from its map" in section       # how each lower bound was proven
    assert page.count("<tr") > 0 and "aspect" in page


def test_a_report_zone_file_that_is_not_one_is_one_line(orientation_run, tmp_path, capsys):
    path, doc = write_zone(tmp_path, orientation_run)
    (tmp_path / "no.json").write_text("[1, 2]")
    code = main(["report", str(tmp_path / doc["map"]["path"]), "--out", str(tmp_path / "r.html"), "--quiet",
                 "--zone-file", str(tmp_path / "no.json")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--zone-file" in err[0] and "expected" in err[0]
    assert not (tmp_path / "r.html").exists()


def _with_cells(m, path, leg, change):
    """The map with leaf ``path``'s leg cells changed by ``change(cells) -> cells`` (kinds made weaker: the
    modes on a changed cell become undecided), verified again."""
    from dataclasses import replace

    from pcr_certify.certify.data import Leaf, ModeResult, Status, open_cells
    from pcr_certify.regions.verify import verify_document

    leaves = list(m.leaves)
    n = next(i for i, lf in enumerate(leaves) if lf.box.path == path)
    leaf = leaves[n]
    legs = [list(c) for c in leaf.legs]
    legs[leg] = change(legs[leg])
    changed = {j for j, c in enumerate(open_cells(legs[leg])) if c.kind == "unresolved"}
    modes = [md if md.postures is None or md.postures[leg] not in changed else ModeResult(md.postures, Status.UNDECIDED)
             for md in leaf.modes]
    leaves[n] = Leaf(leaf.box, legs, modes, leaf.precision)
    weaker = replace(m, leaves=leaves)
    verify_document(weaker)
    return weaker


def test_a_fold_wall_needs_only_its_cells_signed_ends(disc_run):
    """The type I upper bound's argument uses only that the wall cell's ends are signed over its leaf, so it
    holds when the fold is left unresolved between proven neighbours; an unresolved cell beside an unresolved
    one, or at an end of the curvature range, has an end nothing signs."""
    from pcr_certify.certify.data import Cell, CellKind
    from pcr_certify.regions.zones import _signed_ends

    doc = zone_document(disc_run, "map", "0")
    cert = doc["certificate"]
    assert cert["kind"] == "type1"
    leg, (lo, hi) = cert["leg"], cert["cell"]

    def unprove(cells, beside=0):
        t = next(t for t, c in enumerate(cells) if (c.lo, c.hi) == (lo, hi))
        return [Cell(c.lo, c.hi, CellKind.UNRESOLVED, over=c.over) if abs(u - t) <= beside else c
                for u, c in enumerate(cells)], t

    weaker = _with_cells(disc_run.map, cert["leaf"], leg, lambda cells: unprove(cells)[0])
    assert check_zone(doc, weaker)["upper"] == doc["upper"]
    cells = next(lf for lf in disc_run.map.leaves if lf.box.path == cert["leaf"]).legs[leg]
    assert _signed_ends(*unprove(cells)) and not _signed_ends(*unprove(cells, beside=1))
    assert not _signed_ends(*unprove(cells[unprove(cells)[1]:]))              # the wall first: its lower end open


def test_a_type2_wall_needs_only_posture_cells_and_no_stroke_limits(orientation_run):
    """det J's two proven signs in a leaf where the followed mode continues on posture cells prove a zero between
    them whether the leaf's mode is ``type2`` or ``undecided``; not when a stroke limit may end the mode inside."""
    from dataclasses import replace

    from pcr_certify.certify.data import Leaf, ModeResult, Status
    from pcr_certify.regions.zonecheck import ZoneError

    doc = zone_document(orientation_run, "map", "0")
    cert = doc["certificate"]
    assert cert["kind"] == "type2"
    m = orientation_run.map
    leaves = list(m.leaves)
    n = next(i for i, lf in enumerate(leaves) if lf.box.path == cert["leaf"])
    mode = tuple(cert["postures"])
    leaves[n] = Leaf(leaves[n].box, leaves[n].legs,
                     [ModeResult(md.postures, Status.UNDECIDED) if md.postures == mode else md for md in leaves[n].modes],
                     leaves[n].precision)
    undecided = replace(m, leaves=leaves)
    assert check_zone(doc, undecided)["upper"] == doc["upper"]
    limited = replace(m.robot, legs=tuple(replace(leg, stroke_limits=(-1.0, 1.0)) for leg in m.robot.legs))
    with pytest.raises(ZoneError, match="not a type2 wall"):
        check_zone(doc, replace(undecided, robot=limited))
    assert check_zone(doc, replace(m, robot=limited))["upper"] == doc["upper"]      # a proven type2 leaf still is


def test_a_fold_wall_needs_the_other_legs_postures_and_no_stroke_limits(disc_run):
    """The fold is a pose of the mode only where the other legs' roots go on (posture cells in the wall's leaf),
    and only where no stroke limit can end the mode first (no robot with stroke limits gets a fold wall)."""
    from dataclasses import replace

    from pcr_certify.certify.data import Cell, CellKind
    from pcr_certify.regions.aspect import continued_cell
    from pcr_certify.regions.zonecheck import ZoneError

    doc = zone_document(disc_run, "map", "0")
    cert = doc["certificate"]
    m = disc_run.map
    limited = replace(m.robot, legs=tuple(replace(leg, stroke_limits=(-1.0, 1.0)) for leg in m.robot.legs))
    with pytest.raises(ZoneError, match="no fold wall"):
        check_zone(doc, replace(m, robot=limited))
    from pcr_certify.regions.aspect import home_aspect

    aspect = home_aspect(m.robot, m.leaves, m.root)
    n = next(i for i, lf in enumerate(m.leaves) if lf.box.path == cert["leaf"])
    here = m.leaves[aspect.reached_from[n]]
    other = next(i for i in range(3) if i != cert["leg"])
    followed = [c for c in here.legs[other] if c.kind != "free"][aspect.leaves[aspect.reached_from[n]][other]]

    def unprove_continued(cells):
        t = continued_cell(followed, cells)
        opens = [u for u, c in enumerate(cells) if c.kind != "free"]
        return [Cell(c.lo, c.hi, CellKind.UNRESOLVED, over=c.over) if u == opens[t] else c for u, c in enumerate(cells)]

    with pytest.raises(ZoneError, match="no fold wall"):
        check_zone(doc, _with_cells(m, cert["leaf"], other, unprove_continued))


def test_when_the_legs_route_finds_nothing_the_first_round_becomes_a_map_of_the_aspect(monkeypatch):
    """Where the legs' route would take over, the first round only proves the centre (a few leaves about it);
    should the route find nothing, that round is grown into a map of the aspect before the next round is
    resolved to it.  (Resolved to the few leaves' tiny zone instead, the next round cut about a hundred
    times finer, and did not end in 15 minutes: a review's finding.)  3-RFP's box with the route forced to
    fail: its first round proves the zone the map search's first round proves, and the three rounds examine
    at most five times the map search's boxes (its first round is at a quarter of the box, not an eighth,
    so its bracket is wider), and the checker accepts the result."""
    import pcr_certify.zonejob as zonejob

    robot = reference_robot("RFP")
    plain = certify_zone(robot, "box", 1e-2, max_rounds=3, through_legs=False)
    monkeypatch.setattr(zonejob, "box_through_legs", lambda *args, **kwargs: None)
    run = zonejob.certify_zone(robot, "box", 1e-2, max_rounds=3)
    assert len(run.rounds) == 3 and run.zone.lower_certificate is None
    assert run.rounds[0].lower >= plain.rounds[0].lower / 2 and run.zone.lower >= run.rounds[0].lower
    assert sum(r.boxes for r in run.rounds) <= 5 * sum(r.boxes for r in plain.rounds)
    check_zone(json.loads(json.dumps(zone_document(run, "m.json", ""))), run.map)
