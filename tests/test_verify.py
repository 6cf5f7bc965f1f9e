"""The independent checker accepts what the engine writes and rejects every kind of tampering."""

from __future__ import annotations

import copy
import json

import pytest
from pcr_certify.certify.box import Box
from pcr_certify.cli import main
from pcr_certify.jobs import certify_robot
from pcr_certify.regions.mapfile import read_map, write_map
from pcr_certify.regions.verify import VerifyError, verify_document

from tests.helpers import EXAMPLES, reference_robot


@pytest.fixture(scope="module")
def frr_map(tmp_path_factory):
    robot = reference_robot("FRR")
    box = Box((-0.006, -0.006, -0.06), (0.006, 0.006, 0.06))
    doc, _, _ = certify_robot(robot, box, tuple(w / 4 for w in box.widths))
    path = tmp_path_factory.mktemp("maps") / "frr.json"
    write_map(path, doc)
    return path


def test_verify_accepts_the_engines_map(frr_map, capsys):
    assert main(["verify", str(frr_map)]) == 0
    assert "verified" in capsys.readouterr().out


def test_written_map_reads_back_exactly(frr_map):
    doc = read_map(frr_map)
    assert doc["schema"] == "pcr-region-map/1"
    for leaf in doc["leaves"]:
        for lo, hi in leaf["box"]:
            assert repr(float(lo)) == lo and repr(float(hi)) == hi


def first(doc, pred):
    for n, leaf in enumerate(doc["leaves"]):
        for m in leaf["modes"]:
            if pred(m):
                return n, m
    pytest.skip("no such mode in this map")


def tampered(doc, how):
    doc = copy.deepcopy(doc)
    if how == "bounds":
        leaf = doc["leaves"][len(doc["leaves"]) // 2]
        leaf["box"][0][1] = repr(float(leaf["box"][0][1]) + 1e-4)
    elif how == "status":
        # a proven sign change called regular is false whatever the sign (an undecided one
        # turned regular might happen to be true, and the checker would rightly accept it)
        n, m = first(doc, lambda m: m["status"] == "type2")
        m["status"], m["sign"] = "regular", 1
        m.pop("witness")
    elif how == "sign":
        n, m = first(doc, lambda m: m["status"] == "regular")
        m["sign"] = -m["sign"]
    elif how == "posture interval":
        for leaf in doc["leaves"]:
            for leg in leaf["legs"]:
                for c in leg["cells"]:
                    if c[2] == "posture":
                        c[0] = repr(float(c[0]) + 0.5 * (float(c[1]) - float(c[0])))  # cut the cell in half
                        return doc
    elif how == "free cell made posture":
        for leaf in doc["leaves"]:
            for leg in leaf["legs"]:
                for c in leg["cells"]:
                    if c[2] == "free":
                        c[2], c[3] = "posture", 1
                        c[4:] = [[c[0], c[1]]]
                        return doc
    elif how == "robot parameter":
        doc["robot"]["legs"][0]["link_length"] = repr(float(doc["robot"]["legs"][0]["link_length"]) * 1.02)
    elif how == "dropped leaf":
        del doc["leaves"][0]
    elif how == "witness":
        n, m = first(doc, lambda m: m["status"] == "type2")
        m["witness"][0][0], m["witness"][1][0] = m["witness"][1][0], m["witness"][0][0]
    return doc


@pytest.mark.parametrize("how", ["bounds", "status", "sign", "posture interval", "free cell made posture",
                                 "robot parameter", "dropped leaf", "witness"])
def test_verify_rejects_a_tampered_map(frr_map, tmp_path, how, capsys):
    doc = tampered(read_map(frr_map), how)
    with pytest.raises(VerifyError):
        verify_document(doc)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    assert main(["verify", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "REJECTED" in err and "leaf" in err


def test_query_answers_inside_and_refuses_outside(frr_map, capsys):
    assert main(["query", str(frr_map), "--pose", "0.001", "-0.002", "0.01", "--json"]) == 0
    entry = json.loads(capsys.readouterr().out)
    lo, hi = zip(*[(float(a), float(b)) for a, b in entry["box"]])
    assert all(a <= p <= b for a, p, b in zip(lo, (0.001, -0.002, 0.01), hi))
    assert main(["query", str(frr_map), "--pose", "1", "1", "1"]) == 2


def test_run_command_writes_a_verified_map(tmp_path, capsys):
    out = tmp_path / "m.json"
    assert main(["run", str(EXAMPLES / "3-PFR.toml"), "--box", "-0.004", "0.004", "-0.004", "0.004", "-0.04", "0.04",
                 "--eps", "0.25", "--out", str(out), "--npz", str(tmp_path / "m.npz")]) == 0
    text = capsys.readouterr().out
    assert "regular" in text and str(out) in text
    assert main(["verify", str(out)]) == 0
    import numpy as np

    arrays = np.load(tmp_path / "m.npz")
    assert arrays["box_lo"].shape[1] == 3 and len(arrays["box_lo"]) == len(read_map(out)["leaves"])


def test_streamed_leaves_are_the_maps_leaves(frr_map):
    from pcr_certify.regions.mapfile import stream_map

    head, leaves = stream_map(frr_map)
    doc = read_map(frr_map)
    assert list(leaves) == doc["leaves"]
    assert head == {k: v for k, v in doc.items() if k != "leaves"}


def test_a_truncated_map_is_refused_in_one_line_and_a_pretty_printed_one_still_verifies(frr_map, tmp_path, capsys):
    raw = frr_map.read_bytes()
    cut = tmp_path / "cut.json"
    cut.write_bytes(raw[: len(raw) - len(raw) // 3])
    assert main(["verify", str(cut), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(cut) in err[0]
    pretty = tmp_path / "pretty.json"
    pretty.write_text(json.dumps(read_map(frr_map), indent=2))
    assert main(["verify", str(pretty), "--workers", "2"]) == 0
