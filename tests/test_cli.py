"""The command line: designs, derive and ik --json on every example."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pcr_certify.cli import main
from pcr_certify.symbolic.designs import DESIGNS
from pcr_certify.symbolic.numeric import NUMPY, leg_function

from tests.helpers import EXAMPLES, reference_robot


def test_designs_lists_twelve_legs_marks_three_names_nine(capsys):
    assert main(["designs"]) == 0
    out = capsys.readouterr().out
    rejected = [line for line in out.splitlines() if "rejected" in line]
    assert sorted(line.split()[0] for line in rejected) == ["FPP", "PFP", "PPF"]
    for word in DESIGNS:
        assert f"3-{word}" in out


@pytest.mark.parametrize("word", ["FRR", "RPF"])
def test_derive_prints_closure_row_entry_and_det(word, capsys):
    assert main(["derive", f"3-{word}"]) == 0
    out = capsys.readouterr().out
    for needle in ("g = ", "J_i1 = ", "J_i3 = ", "k_i = ", "det J"):
        assert needle in out


def test_derive_unknown_design_is_a_one_line_error(capsys):
    assert main(["derive", "3-PPF"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.parametrize("word", list(DESIGNS))
def test_ik_json_at_home(word, capsys):
    robot = reference_robot(word)
    assert main(["ik", str(EXAMPLES / f"3-{word}.toml"), "--pose", "0", "0", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["design"] == f"3-{word}" and out["pose"] == [0.0, 0.0, 0.0]
    assert len(out["legs"]) == 3 and all(len(leg) >= 1 for leg in out["legs"])
    sizes = [len(leg) for leg in out["legs"]]
    assert len(out["modes"]) == sizes[0] * sizes[1] * sizes[2]
    for _i, (leg, postures) in enumerate(zip(robot.legs, out["legs"])):
        kappas = [p["kappa"] for p in postures]
        assert kappas == sorted(kappas)
        for p in postures:
            # k is K's entry at that posture: -c dg/dk of the closure
            _, _, _, _, gk = leg_function(word, "closure_gradient")(NUMPY, 0.0, 0.0, 0.0, p["kappa"],
                                                                     *leg.parameters())
            c = 0.5 if word in ("RFR", "FRR", "RRF") else 1.0
            assert p["k"] == pytest.approx(-c * gk, rel=1e-12, abs=1e-300)
            # the row is c * dg/d(x, y, phi): check it by central differences of the closure
            h = 1e-6
            for axis in range(3):
                plus, minus = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
                plus[axis], minus[axis] = h, -h
                g = leg_function(word, "closure")
                fd = (g(NUMPY, *plus, p["kappa"], *leg.parameters()) - g(NUMPY, *minus, p["kappa"], *leg.parameters())) / (2 * h)
                assert p["J_row"][axis] == pytest.approx(c * fd, rel=1e-6, abs=1e-9)
    for mode in out["modes"]:
        rows = [out["legs"][i][j]["J_row"] for i, j in enumerate(mode["postures"])]
        assert mode["det_J"] == pytest.approx(float(np.linalg.det(np.array(rows))), rel=1e-9, abs=1e-15)


def test_ik_human_readable(capsys):
    assert main(["ik", str(EXAMPLES / "3-RFR.toml"), "--pose", "0", "0", "0"]) == 0
    out = capsys.readouterr().out
    assert "leg 1: 2 posture(s)" in out and "working modes (8)" in out
