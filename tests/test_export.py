"""Exports: the CSV and the VTU files hold the map's leaves as they are; the zone file never promises more.

Expected values come from the map in memory (``Leaf`` objects) and the zones of
``regions.zones``; the files are read back with the csv module and meshio.
"""

from __future__ import annotations

import csv
import json
import math
from fractions import Fraction

import numpy as np
import pytest
from pcr_certify.certify.box import Box
from pcr_certify.jobs import certify_robot
from pcr_certify.regions import export
from pcr_certify.regions.mapfile import load_map, write_map
from pcr_certify.regions.report import analyse

from tests.helpers import reference_robot

WORST_FIRST = ("undecided", "type2", "type1", "limit", "regular", "unreachable")


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    folder = tmp_path_factory.mktemp("export")
    robot = reference_robot("RFR")
    root = Box((-0.03, -0.03, -0.1), (0.03, 0.03, 0.1))
    doc, _ = certify_robot(robot, root, (0.01, 0.01, 0.1))
    write_map(folder / "rfr.json", doc)
    m = load_map(folder / "rfr.json")
    a = analyse(m, verify=False)
    export.leaves_csv(m, folder / "leaves.csv", a.aspect)
    export.leaves_vtu(m, folder / "leaves.vtu", a.aspect)
    export.zone_file(a, folder / "zones.json")
    return folder, m, a


def summary(leaf) -> str:
    if not leaf.modes:
        return "no working mode"
    statuses = {str(md.status) for md in leaf.modes}
    return next(s for s in WORST_FIRST if s in statuses)


def test_the_csv_has_one_row_per_leaf_with_its_exact_box_and_every_modes_status(exported):
    folder, m, a = exported
    with open(folder / "leaves.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(m.leaves)
    labels = sorted({md.postures for lf in m.leaves for md in lf.modes})
    mode_columns = [c for c in rows[0] if c.startswith("mode_")]
    assert mode_columns == ["mode_" + "_".join(map(str, p)) for p in labels]
    for n, (row, lf) in enumerate(zip(rows, m.leaves)):
        assert int(row["leaf"]) == n and row["path"] == lf.box.path
        bounds = [float(row[k]) for k in ("x_lo", "x_hi", "y_lo", "y_hi", "phi_lo", "phi_hi")]
        assert bounds == [v for pair in zip(lf.box.lo, lf.box.hi) for v in pair]      # exact doubles
        assert row["summary"] == summary(lf)
        assert row["in_home_aspect"] == str(int(n in a.aspect.leaves))
        assert [int(row[f"postures_leg{i}"]) for i in (1, 2, 3)] == \
            [sum(c.kind != "free" for c in leg) for leg in lf.legs]
        statuses = {md.postures: str(md.status) for md in lf.modes}
        for p, column in zip(labels, mode_columns):
            assert row[column] == statuses.get(p, "")
    assert {r["summary"] for r in rows} >= {"regular", "type1"}      # the test sees more than one status


def test_the_vtu_holds_each_leaf_as_a_hexahedron_in_mm_and_degrees_with_its_fields(exported):
    import meshio

    folder, m, a = exported
    mesh = meshio.read(folder / "leaves.vtu")
    (block,) = mesh.cells
    assert block.type == "hexahedron" and len(block.data) == len(m.leaves)
    scale = np.array([1e3, 1e3, 180 / math.pi])
    codes = {s: i for i, s in enumerate(("regular", "type1", "type2", "limit", "unreachable", "no working mode",
                                         "undecided"))}
    data = {k: v[0] for k, v in mesh.cell_data.items()}
    for n, (hexa, lf) in enumerate(zip(block.data, m.leaves)):
        corners = mesh.points[hexa]
        np.testing.assert_allclose(corners.min(axis=0), np.array(lf.box.lo) * scale, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(corners.max(axis=0), np.array(lf.box.hi) * scale, rtol=1e-12, atol=1e-12)
        # VTK's node order: the bottom face counter-clockwise, then the top one above it
        lo, hi = np.array(lf.box.lo) * scale, np.array(lf.box.hi) * scale
        np.testing.assert_allclose(corners[[0, 1, 2, 3], 2], lo[2]) and np.testing.assert_allclose(corners[4:, 2], hi[2])
        np.testing.assert_allclose(corners[1] - corners[0], [hi[0] - lo[0], 0, 0], atol=1e-9)
        np.testing.assert_allclose(corners[3] - corners[0], [0, hi[1] - lo[1], 0], atol=1e-9)
        assert data["summary"][n] == codes[summary(lf)]
        assert data["in_home_aspect"][n] == int(n in a.aspect.leaves)
        for md in lf.modes:
            label = "mode_" + "_".join(map(str, md.postures))
            assert data[f"status_{label}"][n] == ("regular", "type1", "type2", "limit", "unreachable",
                                                  "undecided").index(md.status)
            assert data[f"det_J_sign_{label}"][n] == (md.sign if md.status == "regular" else 0)
    absent = [n for n, lf in enumerate(m.leaves) if not lf.modes]
    assert all(data["status_mode_0_0_0"][n] == -1 for n in absent)


def test_the_zone_file_never_promises_more_than_the_proof(exported):
    folder, m, a = exported
    doc = json.loads((folder / "zones.json").read_text())
    assert doc["schema"] == "pcr-certify-zones/1" and doc["units"] == {"length": "m", "angle": "rad"}
    assert doc["verified"] is None and doc["map"]["sha256"] == a.sha256
    x0, y0, phi0 = m.robot.home_pose
    zones = doc["zones"]
    assert zones["disc"]["radius"] == a.zones["disc"].lower and zones["disc"]["centre"] == [x0, y0]
    box = a.zones["box"]
    for i, (c, h) in enumerate(zip((x0, y0, phi0), box.detail["half_widths_lower"])):
        lo, hi = zones["box"]["lo"][i], zones["box"]["hi"][i]
        assert Fraction(c) - Fraction(h) <= Fraction(lo) and Fraction(hi) <= Fraction(c) + Fraction(h)   # inward
        assert hi - lo == pytest.approx(2 * h, rel=1e-12)
    o = a.zones["orientation"].detail
    assert Fraction(zones["orientation"]["phi_min"]) >= Fraction(phi0) - Fraction(o["minus_lower"])
    assert Fraction(zones["orientation"]["phi_max"]) <= Fraction(phi0) + Fraction(o["plus_lower"])
    # what a planner would do with it: every leaf meeting the box's interior is in the home aspect
    lo, hi = zones["box"]["lo"], zones["box"]["hi"]
    for n, lf in enumerate(m.leaves):
        if all(max(l1, l2) < min(h1, h2) for l1, h1, l2, h2 in zip(lf.box.lo, lf.box.hi, lo, hi)):
            assert n in a.aspect.leaves


def test_inward_rounding_rounds_toward_the_centre():
    # 0.1 + 0.2 is not a double: the sum rounded to nearest (0.30000000000000004) lies outside
    assert Fraction(export._inward(0.1, 0.2, 1)) <= Fraction(0.1) + Fraction(0.2)
    assert Fraction(export._inward(-0.1, 0.2, -1)) >= Fraction(-0.1) - Fraction(0.2)
    assert export._inward(0.5, 0.25, 1) == 0.75 and export._inward(0.5, 0.25, -1) == 0.25    # exact stays exact
