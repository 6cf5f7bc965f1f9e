"""Disc zones through the legs' own coordinates (``certify.legzone``): bounds against a float scan and the map
search, and the zone checker's re-proof of both certificates (an honest file passes, an altered one fails)."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from pcr_certify.cli import main
from pcr_certify.regions.mapfile import MapError
from pcr_certify.regions.verify import VerifyError
from pcr_certify.regions.zonecheck import check_zone_file, write_zone_file
from pcr_certify.zonejob import certify_zone

from tests.helpers import reference_robot
from tests.test_zonejob import SCAN_STEP, first_singularity, write_zone


@pytest.fixture(scope="module")
def rfr():
    return reference_robot("RFR")


@pytest.fixture(scope="module")
def legs_run(rfr):
    return certify_zone(rfr, "disc", 1e-4)


@pytest.fixture(scope="module")
def map_run(rfr):
    return certify_zone(rfr, "disc", 2e-2, through_legs=False)


@pytest.fixture(scope="module")
def prf_run():
    return certify_zone(reference_robot("PRF"), "disc", 1e-3)


def _scan_agrees(run):
    """lower <= every ray's first singularity (+ one scan step: the scan's own resolution), and the ray through
    the fold's witness meets one no farther than upper + one step (the witness is at distance <= upper)."""
    z = run.zone
    for a in np.linspace(0, 2 * math.pi, 24, endpoint=False):
        t = first_singularity(run.robot, (math.cos(a), math.sin(a), 0.0), reach=0.035)
        assert t is None or z.lower <= t + SCAN_STEP, (a, t, z.lower)
    p = np.array(z.witness[-1][:2]) - np.array(run.robot.home_pose[:2])
    t = first_singularity(run.robot, (*(p / np.linalg.norm(p)), 0.0), reach=0.035)
    assert t is not None and t <= z.upper + SCAN_STEP


def test_the_disc_through_the_legs_is_bracketed_and_floats_agree(legs_run):
    z = legs_run.zone
    assert legs_run.reached and z.detail["lower_from"] == "legs" and len(legs_run.rounds) == 1
    assert 0 < z.lower <= z.upper <= z.lower * (1 + 1e-4)
    _scan_agrees(legs_run)


def test_the_two_routes_bracket_the_same_fold(legs_run, map_run):
    """Independent certificates of one zone: each route's lower bound lies under the other's upper bound."""
    a, b = legs_run.zone, map_run.zone
    assert a.lower <= b.upper and b.lower <= a.upper
    assert b.lower <= a.lower                  # and the legs' bracket is the sharper (1e-4 against 2e-2)


def test_a_posture_dependent_det_j_disc_verifies(prf_run, tmp_path):
    """3-PRF: det J needs the postures, so each tile carries its roots' hulls, which the checker re-proves."""
    z = prf_run.zone
    assert prf_run.reached and z.detail["lower_from"] == "legs" and z.lower <= z.upper <= z.lower * (1 + 1e-3)
    _scan_agrees(prf_run)
    path, doc = write_zone(tmp_path, prf_run)
    assert any(t["hulls"] for t in doc["lower_certificate"]["tiles"])
    assert check_zone_file(path)["lower"] == z.lower


def test_an_honest_zone_file_through_the_legs_verifies(legs_run, tmp_path, capsys):
    path, _ = write_zone(tmp_path, legs_run)
    assert main(["verify", str(path), "--workers", "1"]) == 0
    assert "verified" in capsys.readouterr().out


def _altered(doc, how):
    doc = copy.deepcopy(doc)
    lc, cert = doc["lower_certificate"], doc["certificate"]
    if how == "disc widened":
        lc["radius"] = doc["lower"] = doc["lower"] * (1 + 1e-3)
    elif how == "tile dropped":
        lc["tiles"].pop()
    elif how == "tile sign flipped":
        t = next(t for t in lc["tiles"] if t["det_J_sign"])
        t["det_J_sign"] = -t["det_J_sign"]
    elif how == "join moved":
        lc["chains"][0]["joins"][0] = [j + 1.0 for j in lc["chains"][0]["joins"][0]]
    elif how == "chain cut short":
        chain = lc["chains"][cert["leg"]]
        chain["links"].pop()
        chain["joins"].pop()
    elif how == "witness pose moved":
        cert["free"]["pose"] = [(p + c) / 2 for p, c in zip(cert["free"]["pose"], doc["centre"])]
    elif how == "upper lowered":
        doc["upper"] = doc["upper"] * (1 - 1e-5)
    elif how == "fold cell narrowed":
        cert["fold"]["hi"] = (cert["fold"]["lo"] + cert["fold"]["hi"]) / 2
    return doc


@pytest.mark.parametrize("how", ["disc widened", "tile dropped", "tile sign flipped", "join moved",
                                 "chain cut short", "witness pose moved", "upper lowered", "fold cell narrowed"])
def test_a_zone_file_through_the_legs_claiming_more_is_rejected(legs_run, tmp_path, how):
    _, doc = write_zone(tmp_path, legs_run)
    bad = tmp_path / "bad.json"
    write_zone_file(bad, _altered(doc, how))
    with pytest.raises((VerifyError, MapError)):
        check_zone_file(bad)
