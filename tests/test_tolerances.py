"""Uncertain geometry: a map made with parameter tolerances holds for every robot inside them."""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pcr_certify.certify.box import Box
from pcr_certify.jobs import certify_robot
from pcr_certify.regions.mapfile import load_map, write_map
from pcr_certify.regions.verify import verify_document
from pcr_certify.symbolic.postures import det_J, leg_roots

from tests.helpers import EXAMPLES, reference_robot

BOX = Box((-0.006, -0.006, -0.06), (0.006, 0.006, 0.06))


def toleranced(robot, rel=0.0005, coordinate=0.00005):
    """Every length +-rel, every base and platform coordinate +-coordinate (metres)."""
    legs = []
    for leg in robot.legs:
        tol = []
        for name, v in zip(leg.design.parameters, leg.parameters()):
            if name in ("l", "L"):
                tol.append((name, v * (1 - rel), v * (1 + rel)))
            elif name in ("ax", "ay", "bx", "by"):
                tol.append((name, v - coordinate, v + coordinate))
        legs.append(replace(leg, tolerances=tuple(tol)))
    return robot.with_legs(legs)


@functools.lru_cache(maxsize=None)
def tolerance_map(word):
    robot = toleranced(reference_robot(word))
    m, _ = certify_robot(robot, BOX, tuple(w / 4 for w in BOX.widths))
    return robot, m, m.leaves


def sampled_robot(robot, fractions):
    """The robot with each toleranced parameter at lo + f (hi - lo)."""
    legs, it = [], iter(fractions)
    for leg in robot.legs:
        legs.append(leg.with_parameters({name: lo + next(it) * (hi - lo) for name, lo, hi in leg.tolerances}))
    return robot.with_legs(legs)


WORDS = ("FRR", "RFR")


@pytest.mark.parametrize("word", WORDS)
def test_a_toleranced_map_is_a_map_still_mostly_decided(word):
    robot, doc, leaves = tolerance_map(word)
    statuses = [m.status for lf in leaves for m in lf.modes]
    assert statuses and statuses.count("regular") > len(statuses) / 2
    assert all(lf.precision >= 53 for lf in leaves)


@pytest.mark.parametrize("word", WORDS)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_every_robot_inside_the_tolerances_obeys_the_map(word, data):
    """For a robot drawn inside the tolerances and a pose drawn inside a leaf: each proven posture
    cell holds exactly one root, free cells none, and regular modes have det J of the claimed sign."""
    robot, _, leaves = tolerance_map(word)
    n_tol = sum(len(leg.tolerances) for leg in robot.legs)
    sample = sampled_robot(robot, data.draw(st.lists(st.floats(0, 1), min_size=n_tol, max_size=n_tol)))
    leaf = leaves[data.draw(st.integers(0, len(leaves) - 1))]
    pose = tuple(data.draw(st.floats(lo, hi)) for lo, hi in zip(leaf.box.lo, leaf.box.hi))
    found = []
    for leg, cells in zip(sample.legs, leaf.legs):
        roots = leg_roots(leg, pose)
        chosen = []
        for c in cells:
            inside = [r for r in roots if c.lo < r < c.hi]
            if c.kind == "free":
                assert not inside, (c, inside)
            elif c.kind == "posture":
                assert len(inside) == 1, (c, inside)
                chosen.append(inside[0])
            else:
                chosen.append(None)
        found.append(chosen)
    for m in leaf.modes:
        if m.status == "regular":
            ks = [found[i][j] for i, j in enumerate(m.postures)]
            d = det_J(sample, pose, ks)
            assert d * m.sign > 0, (m, d)


def test_tolerances_survive_the_map_and_the_verifier_checks_them(tmp_path):
    robot, m, _ = tolerance_map("FRR")
    path = tmp_path / "m.json"
    write_map(path, m)
    back = load_map(path).robot
    for mine, theirs in zip(robot.legs, back.legs):
        assert theirs.tolerances == mine.tolerances and theirs.parameter_ranges() == mine.parameter_ranges()
        assert theirs.k_range == mine.k_range
    verify_document(load_map(path))


def test_a_robot_file_with_tolerances_runs_end_to_end(tmp_path, capsys):
    from pcr_certify.cli import main

    text = (EXAMPLES / "3-FRR.toml").read_text()
    # +-0.1 mm on every length: the parameters enter the enclosures as plain balls (no centred
    # form in them), so much wider tolerances leave most of a small map undecided
    text = text.replace("link_length = 0.10", "link_length = [0.0999, 0.1001]")
    text = text.replace("base_radius = 0.20", "base_radius = [0.1999, 0.2001]")
    text = text.replace("platform_radius = 0.05", "platform_radius = [0.0499, 0.0501]")
    text = text.replace("rigid_length = 0.10", "rigid_length = [0.0999, 0.1001]")
    robot_file = tmp_path / "tol.toml"
    robot_file.write_text(text)
    m = tmp_path / "m.json"
    assert main(["run", str(robot_file), "--box", "-0.004", "0.004", "-0.004", "0.004", "-0.04", "0.04",
                 "--eps", "0.5", "--quiet", "--workers", "1", "--out", str(m)]) == 0
    assert main(["verify", str(m), "--workers", "1"]) == 0
    robot = load_map(m).robot
    names = {name for leg in robot.legs for name, _, _ in leg.tolerances}
    assert {"l", "L", "ax", "ay", "bx", "by"} <= names
    lo, hi = next((lo, hi) for name, lo, hi in robot.legs[0].tolerances if name == "l")
    assert lo <= 0.0999 and hi >= 0.1001 and math.isclose(robot.legs[0].link_length, 0.1)
    assert main(["report", str(m), "--no-verify", "--out", str(tmp_path / "r.html")]) == 0
    assert "tolerances" in (tmp_path / "r.html").read_text()
