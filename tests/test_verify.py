"""The independent checker accepts what the engine writes, and rejects every kind of tampering.

Tampering is done on the map file itself (its JSON-lines records), the way a
corrupted or forged map would reach a user.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from flint import arb
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pcr_certify.certify.box import Box
from pcr_certify.cli import main
from pcr_certify.jobs import certify_robot
from pcr_certify.regions.mapfile import load_map, stream_map, write_map
from pcr_certify.regions.verify import VerifyError, verify_document

from tests.helpers import EXAMPLES, reference_robot
from tests.strategies import cases


@pytest.fixture(scope="module")
def frr_map(tmp_path_factory):
    robot = reference_robot("FRR")
    box = Box((-0.006, -0.006, -0.06), (0.006, 0.006, 0.06))
    m, _ = certify_robot(robot, box, tuple(w / 4 for w in box.widths))
    path = tmp_path_factory.mktemp("maps") / "frr.json"
    write_map(path, m)
    return path


def records(path):
    lines = path.read_text().splitlines()
    return json.loads(lines[0]), [json.loads(line) for line in lines[1:]]


def write_records(path, head, recs):
    path.write_text("\n".join(json.dumps(r) for r in [head, *recs]) + "\n")


def test_verify_accepts_the_engines_map(frr_map, capsys):
    assert main(["verify", str(frr_map)]) == 0
    assert "verified" in capsys.readouterr().out


def test_the_map_reads_back_as_the_same_leaves(frr_map, tmp_path):
    """Written, read and written again, a map is the same bytes (nothing rounded, ids deterministic)."""
    m = load_map(frr_map)
    assert m.head.raw["schema"] == "pcr-region-map/2"
    again = tmp_path / "again.json"
    write_map(again, m)
    assert again.read_bytes() == frr_map.read_bytes()
    npz = tmp_path / "m.npz"
    write_map(npz, m)
    back = load_map(npz)
    write_map(tmp_path / "from_npz.json", back)
    assert (tmp_path / "from_npz.json").read_bytes() == frr_map.read_bytes()
    assert main(["verify", str(npz)]) == 0


def first(recs, tag, pred=lambda r: True):
    for n, r in enumerate(recs):
        if r[0] == tag and pred(r):
            return n, r
    pytest.skip(f"no such {tag} record in this map")


def leaf_mode(recs, status):
    for r in recs:
        if r[0] == "F":
            for m in r[4]:
                if m[0] == status:
                    return r, m
    pytest.skip(f"no {status} mode in this map")


def tamper(head, recs, how):
    if how == "path":
        _, r = first(recs, "F", lambda r: r[1])
        r[1] = r[1][:-1] + r[1][-1].swapcase()
    elif how == "status":
        # a proven sign change called regular is false whatever proof it names
        _, m = leaf_mode(recs, "type2")
        proof = next(n for n, r in enumerate(x for x in recs if x[0] == "P"))
        m[:] = ["regular", 1, proof]
    elif how == "sign":
        _, m = leaf_mode(recs, "regular")
        m[1] = -m[1]
    elif how == "proof sign":
        _, r = first(recs, "P")
        r[3] = -r[3]
        for leaf in recs:
            if leaf[0] == "F":
                for m in leaf[4]:
                    if m[0] == "regular" and m[2] == 0:
                        m[1] = -m[1]
    elif how == "posture interval":
        _, r = first(recs, "C", lambda r: r[4] == "posture")
        r[2] = r[2] + 0.5 * (r[3] - r[2])              # cut the cell in half
    elif how == "free cell made posture":
        _, r = first(recs, "C", lambda r: r[4] == "free")
        r[4], r[5], r[7] = "posture", 1, [r[2], r[3]]
    elif how == "robot parameter":
        head["robot"]["legs"][0]["link_length"] = repr(float(head["robot"]["legs"][0]["link_length"]) * 1.02)
    elif how == "dropped leaf":
        n, _ = first(recs, "F")
        del recs[n]
        head["counts"]["leaves"] -= 1
    elif how == "witness":
        _, m = leaf_mode(recs, "type2")
        m[1][0][0], m[1][1][0] = m[1][1][0], m[1][0][0]
    elif how == "leg box":
        _, r = first(recs, "B")
        mid = [(a + b) / 2 for a, b in zip(r[1], r[2])]
        r[1] = mid                                      # half the leg box: images no longer fit
    elif how == "hull":
        _, r = first(recs, "P", lambda r: r[5] and r[5][0][1])
        lo, hi = r[5][0][1][0]
        r[5][0][1][0] = [lo + 0.49 * (hi - lo), hi - 0.49 * (hi - lo)]
    elif how == "cover piece":
        _, r = first(recs, "P", lambda r: len(r[5]) > 1)
        del r[5][0]
    elif how == "tolerance dropped":
        head["robot"]["legs"][0]["tolerances"] = {"l": ["0.0999", "0.1001"]}
    return head, recs


HOW = ["path", "status", "sign", "proof sign", "posture interval", "free cell made posture", "robot parameter",
       "dropped leaf", "witness", "leg box", "hull"]


@pytest.mark.parametrize("how", HOW)
def test_verify_rejects_a_tampered_map(frr_map, tmp_path, how, capsys):
    head, recs = tamper(*records(frr_map), how)
    bad = tmp_path / "bad.json"
    write_records(bad, head, recs)
    assert main(["verify", str(bad), "--workers", "1"]) == 1
    err = capsys.readouterr().err
    assert "REJECTED" in err and "leaf" in err, err


def test_a_cover_piece_removed_is_rejected(tmp_path, capsys):
    """Maps whose claims rest on covers: drop one piece of one cover, and the claim falls."""
    robot = reference_robot("RFR")
    box = Box((-0.012, -0.012, -0.25), (0.012, 0.012, 0.25))
    m, _ = certify_robot(robot, box, tuple(w / 4 for w in box.widths))
    path = tmp_path / "rfr.json"
    write_map(path, m)
    head, recs = records(path)
    covered = [r for r in recs if r[0] == "P" and len(r[5]) > 1]
    if not covered:
        pytest.skip("no claim of this map needed a cover")
    del covered[0][5][0]
    write_records(path, head, recs)
    assert main(["verify", str(path), "--workers", "1"]) == 1
    assert "cover" in capsys.readouterr().err


def test_query_answers_inside_and_refuses_outside(frr_map, capsys):
    assert main(["query", str(frr_map), "--pose", "0.001", "-0.002", "0.01", "--json"]) == 0
    entry = json.loads(capsys.readouterr().out)
    assert all(a <= p <= b for (a, b), p in zip(entry["box"], (0.001, -0.002, 0.01)))
    assert main(["query", str(frr_map), "--pose", "1", "1", "1"]) == 2


def test_run_command_writes_a_verified_map(tmp_path, capsys):
    out = tmp_path / "m.json"
    assert main(["run", str(EXAMPLES / "3-PFR.toml"), "--box", "-0.004", "0.004", "-0.004", "0.004", "-0.04", "0.04",
                 "--eps", "0.25", "--out", str(out), "--npz", str(tmp_path / "m.npz"), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "regular" in text and str(out) in text
    assert main(["verify", str(out)]) == 0
    arrays = np.load(tmp_path / "m.npz")
    assert len(arrays["leaf_state"]) == len(load_map(out).leaves)


def test_streamed_leaves_are_the_maps_leaves(frr_map):
    head, leaves = stream_map(frr_map)
    m = load_map(frr_map)
    assert list(leaves) == m.leaves
    assert head.robot == m.robot and head.root == m.root


def test_a_truncated_map_is_refused_in_one_line(frr_map, tmp_path, capsys):
    raw = frr_map.read_bytes()
    cut = tmp_path / "cut.json"
    cut.write_bytes(raw[: len(raw) - len(raw) // 3])
    assert main(["verify", str(cut), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(cut) in err[0]


def test_a_version_1_map_is_refused_with_how_to_convert_it(tmp_path, capsys):
    old = tmp_path / "old.json"
    old.write_text('{"schema": "pcr-region-map/1",\n "engine": {},\n "leaves": [\n ]\n}\n')
    assert main(["verify", str(old)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pcr-region-map/1" in err[0] and "upgrade" in err[0]


def test_the_issue_s_false_alarm_leaf_verifies(tmp_path):
    """The 3-FRR box on which the v1 checker rejected a true claim (leaf 'ABcbaC', mode [1, 0, 0])."""
    out = tmp_path / "s.json"
    assert main(["run", str(EXAMPLES / "3-FRR.toml"), "--box", "-0.03", "-0.015", "-0.03", "-0.015", "-0.3", "-0.1",
                 "--eps", "0.25", "--workers", "1", "--out", str(out), "--quiet"]) == 0
    assert main(["verify", str(out), "--workers", "1"]) == 0


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(case=cases(), half=st.tuples(st.floats(0.0005, 0.004), st.floats(0.0005, 0.004), st.floats(0.005, 0.04)),
       fraction=st.sampled_from([0.5, 0.25]))
def test_an_honest_map_always_verifies(case, half, fraction):
    """Random robots of all nine designs, random small boxes and eps: the engine's map passes the checker.

    The engine runs the checker on every leaf before writing it; this checks the
    whole round trip (tables, file, reader, a fresh checker) never cries wolf.
    """
    robot = case.robot
    box = Box(tuple(p - h for p, h in zip(case.pose, half)), tuple(p + h for p, h in zip(case.pose, half)))
    m, _ = certify_robot(robot, box, tuple(w * fraction for w in box.widths), max_boxes=64)
    verify_document(m)                         # in memory
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "m.json"
        write_map(path, m)
        try:
            verify_document(load_map(path))    # and back from the file
        except VerifyError as exc:             # pragma: no cover - the property's failure
            raise AssertionError(f"an honest map was rejected: {exc}") from None


def test_a_hull_that_does_not_hold_is_refused_after_the_true_one_was_proven(frr_map):
    """The kernel keeps each leg's rows over a box for the other modes of the leaf: keyed by everything they
    rest on, so a forged hull met after the honest one is decided on its own, and falls."""
    from dataclasses import replace as replaced

    from pcr_certify.certify.box import SPLIT_RATIO, box_from_path
    from pcr_certify.certify.kernel import Kernel

    m = load_map(frr_map)
    kernel = Kernel(m.robot, m.root, SPLIT_RATIO)
    proofs = [md.proof for lf in m.leaves for md in lf.modes if md.status.value == "regular" and md.proof is not None]
    proof = next(p for p in proofs if p.pieces and p.pieces[0].hulls)
    piece = proof.pieces[0]
    box = box_from_path(kernel.box(proof.path), piece.path, SPLIT_RATIO) if piece.path else kernel.box(proof.path)
    assert kernel.det_sign(proof.cells, piece.hulls, piece.roots, box) == proof.sign
    cell, (lo, hi) = proof.cells[0], piece.hulls[0]
    # a hull inside the posture cell that misses the root's range over the box: its end signs fail
    forged = (cell.lo, cell.lo + 1e-3 * (lo - cell.lo)) if lo > cell.lo else (hi + 0.999 * (cell.hi - hi), cell.hi)
    assert kernel.det_sign(proof.cells, (forged, *piece.hulls[1:]), piece.roots, box) == 0
    assert kernel.det_sign(proof.cells, piece.hulls, piece.roots, replaced(box)) == proof.sign


def test_g_at_one_curvature_is_remembered_per_image_not_per_centre():
    """The kernel remembers g over a leg image at one curvature (the engine proposes a hull's ends, the
    kernel proves the same ends again): a second image about the same centre, wider, gets its own
    enclosure, wider than the first, never the first one's (which would prove a sign it does not have)."""
    from pcr_certify.certify.kernel import LegEnclosures

    robot = reference_robot("RRF")
    enc = LegEnclosures(robot.legs[0])
    box = Box((-0.002, -0.002, -0.02), (0.002, 0.002, 0.02))
    narrow = enc.image(box.lo, box.hi)
    centre = tuple(float(w.mid()) for w in narrow)
    wide = tuple(w + arb(0, 10 * float(w.rad())) for w in narrow)
    k = 1.0
    first = enc.g_range(narrow, centre, k, k)
    assert enc.g_range(narrow, centre, k, k) is first          # remembered
    second = enc.g_range(wide, centre, k, k)
    assert second.rad() > first.rad() and second.contains(first)


def test_natural_extensions_are_remembered_per_image_interval_and_precision():
    """A cell's verdict asks for g, dg/dk and the Hessian's k row over the same leg image and curvature
    interval, so the kernel evaluates each natural extension once.  Whatever was asked before (another
    interval, a wider image about the same centre, another precision), each answer must be exactly the
    direct evaluation over that very image and interval."""
    from pcr_certify.certify.interval import ARB, ball, precision
    from pcr_certify.certify.kernel import LegEnclosures, _balls

    robot = reference_robot("FRP")
    enc = LegEnclosures(robot.legs[1])
    box = Box((-0.002, -0.002, -0.02), (0.002, 0.002, 0.02))
    narrow = enc.image(box.lo, box.hi)
    wide = tuple(w + arb(0, 10 * float(w.rad())) for w in narrow)
    fns = {"gradient": enc.f.leg_closure_gradient, "hessian": enc.f.leg_closure_hessian}
    asks = [(narrow, 1.0, 2.0, 53), (narrow, 1.0, 3.0, 53), (wide, 1.0, 2.0, 53), (narrow, 1.0, 2.0, 120),
            (narrow, 1.0, 2.0, 53), (wide, 1.0, 3.0, 53)]
    for which, fn in fns.items():
        for W, a, b, bits in asks:
            with precision(bits):
                got = enc.natural(which, W, a, b)
                direct = _balls(fn(ARB, *W, ball(a, b), *enc.params))
                assert [(v.mid(), v.rad()) for v in got] == [(v.mid(), v.rad()) for v in direct], (which, a, b, bits)


@pytest.mark.parametrize("pose_frame", [False, True])
@pytest.mark.parametrize("word", ["RFR", "FRR", "PRF", "RRF"])
@settings(max_examples=10, deadline=None)
@given(where=st.tuples(st.floats(0, 1), st.floats(0, 1), st.floats(0, 1)), half=st.floats(1e-6, 4e-3),
       t=st.floats(0, 1), span=st.sampled_from([0.0, 1e-4, 1e-2]))
def test_the_signs_of_g_and_dg_dk_over_an_image_and_curvatures_hold_at_every_point_of_them(word, pose_frame, where,
                                                                                         half, t, span):
    """``LegEnclosures.sign_over`` and ``gk_sign_over`` (the natural extension first, then the mean value
    form): where one proves a sign of g (of dg/dk) over the image of a pose box and a curvature interval (a
    point, or 1e-4 or 1e-2 of the range), g (dg/dk) has that sign at the corners and at 16 drawn points of
    the image, each at the interval's ends and middle, in floats (to 1e-9 of the largest value among them:
    the float evaluation's rounding, some 1e-15 of the terms, is far below that); and each is signed
    wherever ``g_range`` (``gk_range``) is, with the same sign.  In the leg's own coordinates and in the pose
    frame (the image is then the pose box, and g the closure in the pose; the float reference is still the
    closure in w, at w(pose)).  (Failed once with the natural extension's sign negated, in each; and in the
    pose frame with its closure negated.)"""
    import itertools

    from pcr_certify.certify.interval import lower, sign, upper
    from pcr_certify.certify.kernel import LegEnclosures
    from pcr_certify.symbolic._generated import LEGS
    from pcr_certify.symbolic.numeric import SCALAR

    robot = reference_robot(word)
    centre = tuple(a + u * (b - a) for (a, b), u in zip(robot.workspace, where))
    box = Box(tuple(c - half for c in centre), tuple(c + half for c in centre))
    rng = np.random.default_rng(0)
    for leg in robot.legs:
        enc = LegEnclosures(leg, pose_frame=pose_frame)
        W = enc.image(box.lo, box.hi)
        mid = tuple(float(w.mid()) for w in W)
        k_lo = leg.k_range[0] + t * (1 - span) * (leg.k_range[1] - leg.k_range[0])
        k_hi = k_lo + span * (leg.k_range[1] - leg.k_range[0])
        lo, hi = [lower(w) for w in W], [upper(w) for w in W]
        points = list(itertools.product(*zip(lo, hi))) + [tuple(a + u * (b - a) for a, b, u in zip(lo, hi, r))
                                                          for r in rng.random((16, len(W)))]
        # the reference in the leg's own coordinates, whatever the frame (in the pose frame: at w(pose))
        own = LEGS[leg.word]
        at = [own.leg_coordinates(SCALAR, *p, *leg.parameters()) if pose_frame else p for p in points]
        gradients = [own.leg_closure_gradient(SCALAR, *(w if isinstance(w, tuple) else (w,)), k, *leg.parameters())
                     for w in at for k in (k_lo, 0.5 * (k_lo + k_hi), k_hi)]
        for s, full, values in ((enc.sign_over(W, mid, k_lo, k_hi), sign(enc.g_range(W, mid, k_lo, k_hi)),
                                 [float(v[0]) for v in gradients]),
                                (enc.gk_sign_over(W, mid, k_lo, k_hi), sign(enc.gk_range(W, mid, k_lo, k_hi)),
                                 [float(v[-1]) for v in gradients])):
            assert not full or s == full
            scale = max(abs(v) for v in values)
            assert not s or all(v * s > -1e-9 * scale for v in values)


def test_a_checker_refuses_a_kernel_that_cuts_cover_pieces_at_another_ratio():
    """The kernel cuts a sign proof's cover pieces from its box at the checker's split ratio: a checker handed a
    kernel of another ratio would re-prove other boxes than the engine proved, so it refuses it; one of the same
    ratio is taken as it is."""
    from pcr_certify.certify.box import SPLIT_RATIO
    from pcr_certify.certify.kernel import Kernel
    from pcr_certify.regions.verify import Checker

    robot = reference_robot("RFR")
    root = Box(*zip(*robot.workspace))
    kernel = Kernel(robot, root, 0.5)
    with pytest.raises(ValueError, match="split ratio"):
        Checker(robot, root, split_ratio=SPLIT_RATIO, kernel=kernel)
    assert Checker(robot, root, split_ratio=0.5, kernel=kernel).kernel is kernel


def test_cells_proven_over_a_pose_box_are_written_read_and_verified(tmp_path, capsys):
    """Cells in the pose frame (``symbolic.frames``), end to end.  3-RRF's finest box 'bcacabcABcABcab' of issue
    11's box at eps 1/32 lies at the edge of its home aspect, where a leg's two roots come close (a fold just
    outside the box): the smallest leg box holding the box's image crosses that fold, so no cells separating
    the roots are proven over it, and over the pose box itself they are.  The box alone, as a map of one leaf:
    its cells over the pose box are over the leaf's own box; some posture among them fails over the image's leg
    box (the frame was needed); a regular mode rests on one; the map read back from JSON lines and from .npz
    has the same leaves, and both verify.  A pose box cut to the leaf's lower half in x (the leaf no longer
    inside it) is rejected; one widened to issue 11's whole box (the leaf inside it, the claims not proven
    over it) is rejected too.  Outside a leaf (a zone's covers, met and joined in the leg's coordinates) the
    kernel refuses a cell over a pose box.  (Failed once with the pose frame not tried, no cell then over the
    pose box; once with a pose box's containment of the leaf not checked, the cut box then verified; once
    with a pose box's claims not checked, the widened box then verified; and once with a pose box accepted
    outside a leaf.)"""
    from dataclasses import replace

    from pcr_certify.certify.box import SPLIT_RATIO, box_from_path
    from pcr_certify.certify.data import CellKind, LegBox, Status, open_cells
    from pcr_certify.certify.kernel import Kernel
    from pcr_certify.certify.legs import outward
    from pcr_certify.symbolic.frames import is_pose_frame

    robot = reference_robot("RRF")
    cut = box_from_path(Box((-0.06, -0.06, -0.5236), (0.06, 0.06, 0.5236)), "bcacabcABcABcab", SPLIT_RATIO)
    root = Box(cut.lo, cut.hi)
    m, _ = certify_robot(robot, root, root.widths)
    (leaf,) = m.leaves
    posed = [(i, c) for i, leg in enumerate(leaf.legs) for c in leg if c.over is not None and is_pose_frame(c.over.lo)]
    assert posed and all(c.over == LegBox(root.lo, root.hi) for _, c in posed)
    kernel = Kernel(robot, root, SPLIT_RATIO)
    assert all(kernel.cell(i, c, pose_frame=True) is None for i, c in posed)
    assert any(kernel.cell(i, replace(c, over=outward(kernel.image(i, root))), pose_frame=True) for i, c in posed
               if c.kind == CellKind.POSTURE)
    assert any(mode.status == Status.REGULAR and any(is_pose_frame(open_cells(leaf.legs[i])[j].over.lo)
                                                     for i, j in enumerate(mode.postures)) for mode in leaf.modes)
    for name in ("one.json", "one.npz"):
        write_map(tmp_path / name, m)
        assert load_map(tmp_path / name).leaves == m.leaves
        assert main(["verify", str(tmp_path / name), "--workers", "1"]) == 0
    capsys.readouterr()
    for how, why in (("cut", "not inside"), ("widened", "not proven")):
        head, recs = records(tmp_path / "one.json")
        box = next(r for r in recs if r[0] == "B" and len(r[1]) == 3)
        if how == "cut":
            box[2][0] = 0.5 * (box[1][0] + box[2][0])
        else:
            box[1], box[2] = [-0.06, -0.06, -0.5236], [0.06, 0.06, 0.5236]
        write_records(tmp_path / "bad.json", head, recs)
        assert main(["verify", str(tmp_path / "bad.json"), "--workers", "1"]) == 1, how
        assert why in capsys.readouterr().err, how
    i, c = next((i, c) for i, c in posed if c.kind == CellKind.POSTURE)
    assert kernel.cell(i, c) and "leg's own coordinates" in kernel.cell(i, c)
    assert kernel.cover_holds(i, (c,), ())
