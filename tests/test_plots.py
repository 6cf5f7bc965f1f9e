"""Pictures: what is drawn matches the map and the kinematics, not just that something is drawn.

Expected values are computed here from kinematics.md's formulas and the map
format's definitions, not with regions.plots' own helpers.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.patches import Circle, Rectangle
from pcr_certify.certify.box import Box
from pcr_certify.jobs import certify_robot
from pcr_certify.regions import plots
from pcr_certify.regions.mapfile import read_map, write_map
from pcr_certify.symbolic.designs import DESIGNS
from pcr_certify.symbolic.postures import home_postures, leg_roots

from tests.helpers import ROOT, reference_robot

ALL = ("regular+", "regular-", "type1", "type2", "limit", "unreachable", "undecided", "no working mode")


# -- maps --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def engine_map(tmp_path_factory):
    """A small real map of the reference 3-RFR (81 leaves, about a second), read back from its file."""
    robot = reference_robot("RFR")
    root = Box((-0.03, -0.03, -0.1), (0.03, 0.03, 0.1))
    doc, _, _ = certify_robot(robot, root, (0.01, 0.01, 0.1))
    path = tmp_path_factory.mktemp("map") / "rfr.json"
    write_map(path, doc)
    return read_map(path)


def expected_summary(leaf) -> str:
    """The brief's precedence: undecided > type2 > type1 > limit > regular (first one's sign) > unreachable."""
    if not leaf["modes"]:
        return "no working mode"
    statuses = [m["status"] for m in leaf["modes"]]
    for s in ("undecided", "type2", "type1", "limit"):
        if s in statuses:
            return s
    for m in leaf["modes"]:
        if m["status"] == "regular":
            return "regular+" if m["sign"] > 0 else "regular-"
    return "unreachable"


def leaf_json(box, modes, legs=None):
    return {"path": "", "box": [[repr(float(lo)), repr(float(hi))] for lo, hi in box], "precision": 53,
            "legs": legs if legs is not None else [{"cells": []} for _ in range(3)], "modes": modes}


def mode(postures, status, sign=None):
    m = {"postures": postures, "status": status}
    if status == "regular":
        m["sign"] = sign
    return m


def synthetic_doc(leaves, x0=((0.0, 1.0), (0.0, 1.0), (-1.0, 1.0)), type2_only=False):
    return {"schema": "pcr-region-map/1", "engine": {"settings": {"type2_only": type2_only}},
            "robot": {"design": "3-RFR", "name": "synthetic"}, "X0": [[repr(a), repr(b)] for a, b in x0],
            "eps": ["0.1", "0.1", "0.1"], "leaves": leaves}


def one_mode_of(status):
    """The modes of a leaf whose summary is ``status``."""
    if status == "no working mode":
        return []
    if status.startswith("regular"):
        return [mode([0, 0, 0], "regular", 1 if status == "regular+" else -1)]
    return [mode([0, 0, 0], status)]


def strip_doc(statuses):
    """One leaf per status, side by side in x, all spanning phi in [-1, 1]."""
    leaves = [leaf_json(((i, i + 1.0), (0.0, 1.0), (-1.0, 1.0)), one_mode_of(s)) for i, s in enumerate(statuses)]
    return synthetic_doc(leaves, x0=((0.0, float(len(statuses))), (0.0, 1.0), (-1.0, 1.0)))


def leaf_rectangles(fig, prefix="leaf-"):
    ax = fig.axes[0]
    return {int(p.get_gid()[len(prefix):]): p for p in ax.patches
            if isinstance(p, Rectangle) and (p.get_gid() or "").startswith(prefix)}


def legend_labels(fig):
    return [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


def floats(box):
    return [(float(lo), float(hi)) for lo, hi in box]


# -- slices ----------------------------------------------------------------------

@pytest.mark.parametrize("phi", [-0.07, 0.0, 0.05])
def test_slice_has_one_rectangle_per_leaf_coloured_by_its_summary(engine_map, phi):
    fig = plots.slice_figure(engine_map, phi)
    rects = leaf_rectangles(fig)
    expected = [n for n, lf in enumerate(engine_map["leaves"])
                if float(lf["box"][2][0]) <= phi <= float(lf["box"][2][1])]
    assert expected and sorted(rects) == expected
    for n in expected:
        leaf = engine_map["leaves"][n]
        (x0, x1), (y0, y1), _ = floats(leaf["box"])
        r = rects[n]
        assert (r.get_x(), r.get_y(), r.get_width(), r.get_height()) == pytest.approx((x0, y0, x1 - x0, y1 - y0))
        assert r.get_facecolor() == to_rgba(plots.COLOURS[expected_summary(leaf)])
    present = {expected_summary(engine_map["leaves"][n]) for n in expected}
    assert sorted(legend_labels(fig)) == sorted(plots.LABELS[s] for s in present)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]" and ax.get_aspect() == 1.0


def test_the_engine_map_shows_more_than_one_status(engine_map):
    # otherwise the colour test above would prove little
    assert len({expected_summary(lf) for lf in engine_map["leaves"]}) >= 3


@pytest.mark.parametrize("statuses", [ALL, ("type2", "regular-", "no working mode"), ("limit",)])
def test_legend_names_exactly_the_statuses_present(statuses):
    fig = plots.slice_figure(strip_doc(statuses), 0.0)
    assert sorted(legend_labels(fig)) == sorted(plots.LABELS[s] for s in statuses)
    assert len(set(legend_labels(fig))) == len(statuses)
    rects = leaf_rectangles(fig)
    for n, s in enumerate(statuses):
        assert rects[n].get_facecolor() == to_rgba(plots.COLOURS[s])


def test_every_status_has_its_own_colour():
    assert len({to_rgba(plots.COLOURS[s]) for s in ALL}) == len(ALL)


@pytest.mark.parametrize("modes, summary", [
    ([mode([0, 0, 0], "regular", 1), mode([0, 0, 1], "type1"), mode([0, 1, 0], "type2")], "type2"),
    ([mode([0, 0, 0], "type2"), mode([1, 0, 0], "undecided")], "undecided"),
    ([mode([0, 0, 0], "limit"), mode([1, 0, 0], "type1")], "type1"),
    ([mode([0, 0, 0], "regular", -1), mode([1, 0, 0], "limit")], "limit"),
    ([mode([0, 0, 0], "unreachable"), mode([1, 0, 0], "regular", -1), mode([1, 1, 0], "regular", 1)], "regular-"),
    ([mode([0, 0, 0], "unreachable")], "unreachable"),
])
def test_summary_takes_the_worst_mode(modes, summary):
    doc = synthetic_doc([leaf_json(((0.0, 1.0), (0.0, 1.0), (-1.0, 1.0)), modes)])
    fig = plots.slice_figure(doc, 0.5)
    assert leaf_rectangles(fig)[0].get_facecolor() == to_rgba(plots.COLOURS[summary])


def test_colouring_by_mode_uses_that_modes_status_and_unreachable_where_it_is_missing():
    box = lambda i: ((float(i), i + 1.0), (0.0, 1.0), (-1.0, 1.0))  # noqa: E731
    doc = synthetic_doc([
        leaf_json(box(0), [mode([0, 0, 0], "type1"), mode([1, 0, 0], "regular", -1)]),
        leaf_json(box(1), [mode([0, 0, 0], "regular", 1)]),
        leaf_json(box(2), []),
    ], x0=((0.0, 3.0), (0.0, 1.0), (-1.0, 1.0)))
    by_mode = leaf_rectangles(plots.slice_figure(doc, 0.0, mode=(1, 0, 0)))
    assert [by_mode[n].get_facecolor() for n in range(3)] == \
        [to_rgba(plots.COLOURS[s]) for s in ("regular-", "unreachable", "unreachable")]
    # a type2_only map's single mode (postures null) speaks for every mode
    t2 = synthetic_doc([leaf_json(box(0), [mode(None, "type2")])], type2_only=True)
    assert leaf_rectangles(plots.slice_figure(t2, 0.0, mode=(2, 1, 0)))[0].get_facecolor() == \
        to_rgba(plots.COLOURS["type2"])


def test_only_leaves_whose_phi_range_holds_phi_are_drawn():
    doc = synthetic_doc([
        leaf_json(((0.0, 1.0), (0.0, 1.0), (-1.0, 0.0)), one_mode_of("type1")),
        leaf_json(((0.0, 1.0), (0.0, 1.0), (0.0, 1.0)), one_mode_of("regular+")),
    ])
    assert sorted(leaf_rectangles(plots.slice_figure(doc, -0.5))) == [0]
    assert sorted(leaf_rectangles(plots.slice_figure(doc, 0.5))) == [1]
    # on the shared face both are in the slice; the singular one is drawn on top
    rects = leaf_rectangles(plots.slice_figure(doc, 0.0))
    assert sorted(rects) == [0, 1] and rects[0].get_zorder() > rects[1].get_zorder()


def test_aspect_outline_and_zones():
    doc = strip_doc(("regular+", "regular+", "type1"))
    zones = {"disc": {"centre": (1.0, 0.5), "lower": 0.3, "upper": 0.45},
             "box": {"centre": (1.5, 0.5, 0.2), "half_widths_lower": (0.2, 0.1, 0.1)}}
    fig = plots.slice_figure(doc, 0.25, aspect={0, 1}, zones=zones, title="t")
    outlines = leaf_rectangles(fig, "aspect-")
    assert sorted(outlines) == [0, 1]
    for n, r in outlines.items():
        assert r.get_edgecolor() == to_rgba("black") and r.get_linewidth() >= 2 and not r.get_fill()
        assert r.get_x() == float(n) and r.get_width() == 1.0
    circles = {p.get_gid(): p for p in fig.axes[0].patches if isinstance(p, Circle)}
    assert circles["zone-disc-lower"].get_radius() == 0.3 and circles["zone-disc-lower"].get_linestyle() == "-"
    assert circles["zone-disc-upper"].get_radius() == 0.45 and circles["zone-disc-upper"].get_linestyle() == "--"
    assert circles["zone-disc-lower"].center == (1.0, 0.5)
    zbox = [p for p in fig.axes[0].patches if p.get_gid() == "zone-box"]
    assert len(zbox) == 1 and (zbox[0].get_x(), zbox[0].get_width()) == pytest.approx((1.3, 0.4))
    assert fig.axes[0].get_title() == "t"
    # outside the box's phi range it is not drawn; no upper bound: one circle
    fig = plots.slice_figure(doc, 0.5, zones={"disc": {"centre": (1.0, 0.5), "lower": 0.3, "upper": None},
                                              "box": zones["box"]})
    gids = [p.get_gid() for p in fig.axes[0].patches]
    assert "zone-box" not in gids and "zone-disc-upper" not in gids and "zone-disc-lower" in gids


# -- posture counts -------------------------------------------------------------------

def cells(*kinds):
    return {"cells": [["-1.0", "1.0", k, 1] for k in kinds]}


def test_posture_counts_are_coloured_by_count_and_unresolved_leaves_are_marked():
    legs = lambda first: [first, cells("posture"), cells("free")]  # noqa: E731
    doc = synthetic_doc([
        leaf_json(((0.0, 1.0), (0.0, 1.0), (-1.0, 1.0)), [], legs(cells("free", "posture", "free", "posture"))),
        leaf_json(((1.0, 2.0), (0.0, 1.0), (-1.0, 1.0)), [], legs(cells("free"))),
        leaf_json(((2.0, 3.0), (0.0, 1.0), (-1.0, 1.0)), [], legs(cells("posture", "fold", "limit"))),
        leaf_json(((3.0, 4.0), (0.0, 1.0), (-1.0, 1.0)), [], legs(cells("posture", "unresolved"))),
    ], x0=((0.0, 4.0), (0.0, 1.0), (-1.0, 1.0)))
    fig = plots.posture_count_figure(doc, 0, 0.0)
    rects = leaf_rectangles(fig)
    assert len(fig.axes) == 2   # the map and its colorbar
    colours = {n: rects[n].get_facecolor() for n in range(3)}
    assert len(set(colours.values())) == 3            # counts 2, 0, 3: three colours
    assert not any(rects[n].get_hatch() for n in range(3))
    assert rects[3].get_hatch() and rects[3].get_facecolor() == to_rgba("#bdbdbd")
    assert any("uncertified" in t for t in legend_labels(fig))
    # leg 1 has one posture everywhere: one colour, nothing uncertified
    fig = plots.posture_count_figure(doc, 1, 0.0)
    assert len({r.get_facecolor() for r in leaf_rectangles(fig).values()}) == 1
    assert fig.axes[0].get_legend() is None


def test_posture_counts_of_the_engine_map(engine_map):
    fig = plots.posture_count_figure(engine_map, 2, 0.05)
    rects = leaf_rectangles(fig)
    by_count = {}
    for n, r in rects.items():
        leg_cells = engine_map["leaves"][n]["legs"][2]["cells"]
        if any(c[2] == "unresolved" for c in leg_cells):
            assert r.get_hatch()
            continue
        by_count.setdefault(sum(c[2] != "free" for c in leg_cells), set()).add(r.get_facecolor())
    assert by_count and all(len(c) == 1 for c in by_count.values())   # one colour per count ...
    assert len({next(iter(c)) for c in by_count.values()}) == len(by_count)  # ... and one count per colour


def test_posture_counts_refuse_type2_only_maps_and_bad_legs():
    doc = synthetic_doc([leaf_json(((0.0, 1.0), (0.0, 1.0), (-1.0, 1.0)), [mode(None, "regular", 1)], [])],
                        type2_only=True)
    with pytest.raises(ValueError, match="type2_only"):
        plots.posture_count_figure(doc, 0, 0.0)
    with pytest.raises(ValueError, match="leg"):
        plots.posture_count_figure(strip_doc(("type1",)), 3, 0.0)


# -- singular boxes in 3D -----------------------------------------------------------------

def scatter_count(fig):
    return sum(len(c.get_offsets()) for c in fig.axes[0].collections)


def test_singular_boxes_3d_draws_only_singular_leaves(engine_map):
    fig = plots.singular_boxes_3d(engine_map)
    singular = sum(expected_summary(lf) in ("type1", "type2", "limit") for lf in engine_map["leaves"])
    assert singular > 0 and scatter_count(fig) == singular
    assert fig.axes[0].name == "3d"
    assert str(singular) in fig.axes[0].get_title()


def test_singular_boxes_3d_subsamples_large_maps():
    rng = np.random.default_rng(1)
    leaves = []
    for n in range(7000):
        x, y, p = rng.uniform(0, 1, 3)
        status = ("type1", "type2", "limit", "regular+")[n % 4]
        leaves.append(leaf_json(((x, x + 0.01), (y, y + 0.01), (p, p + 0.01)), one_mode_of(status)))
    doc = synthetic_doc(leaves, x0=((0.0, 1.01), (0.0, 1.01), (0.0, 1.01)))
    fig = plots.singular_boxes_3d(doc)
    total = sum(n % 4 != 3 for n in range(7000))
    assert total > plots.MAX_3D_BOXES
    assert scatter_count(fig) == plots.MAX_3D_BOXES == 5000
    assert f"5000 of {total}" in fig.axes[0].get_title()


# -- the robot -------------------------------------------------------------------------

def rot(t, v):
    c, s = math.cos(t), math.sin(t)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def lines(fig):
    return {ln.get_gid(): np.array(ln.get_xydata(), dtype=float) for ln in fig.axes[0].get_lines() if ln.get_gid()}


def on_line(point, through, direction, tol=1e-9):
    d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    r = np.asarray(point, dtype=float) - np.asarray(through, dtype=float)
    return abs(r[0] * d[1] - r[1] * d[0]) <= tol


def test_rfr_home_platform_is_kinematics_md_triangle_and_each_row_line_runs_through_a_and_b():
    robot = reference_robot("RFR")
    drawn = lines(plots.robot_figure(robot, (0.0, 0.0, 0.0)))
    theta = [math.radians(t) for t in (90, 210, 330)]
    tau = math.radians(10)   # kinematics.md: 3-RFR's platform points are twisted by 10 deg
    a = [0.20 * np.array([math.cos(t), math.sin(t)]) for t in theta]
    B = [0.05 * np.array([math.cos(t + tau), math.sin(t + tau)]) for t in theta]   # p = 0, Q = I
    np.testing.assert_allclose(drawn["platform"], np.array(B + B[:1]), atol=1e-15)
    np.testing.assert_allclose(drawn["base"], np.array(a), atol=1e-15)
    for i in range(3):
        link = drawn[f"link-{i}"]
        np.testing.assert_allclose(link[0], a[i], atol=1e-12)
        np.testing.assert_allclose(link[-1], B[i], atol=1e-12)
        # J's row of RFR is (u, u . E Q b), u = B - a: the force along the chord, through both joints
        w = drawn[f"wrench-{i}"]
        direction = w[1] - w[0]
        assert on_line(a[i], w[0], direction) and on_line(B[i], w[0], direction)


def menger_curvature(p, q, r):
    """1 / radius of the circle through three points."""
    a, b, c = np.linalg.norm(q - p), np.linalg.norm(r - q), np.linalg.norm(r - p)
    area2 = abs((q - p)[0] * (r - p)[1] - (q - p)[1] * (r - p)[0])
    return 2 * area2 / (a * b * c)


# Each leg's chain read off kinematics.md's table: which end of the link sits
# where ("start" is the link frame's origin, "end" its tip), the rigid link,
# which point a prismatic axis carries ("through") and which point must lie
# on it, and where the revolute joints are.
CHAINS = {
    "RFR": dict(start="a", end="B", revolute=("a", "B")),
    "FRR": dict(start="a", rigid=("end", "B"), revolute=("end", "B")),
    "RRF": dict(start="B", rigid=("a", "end"), revolute=("a", "end")),
    "RFP": dict(end="a", on_axis=("start", "B"), revolute=("a",)),
    "PFR": dict(end="B", on_axis=("start", "a"), revolute=("B",)),
    "PRF": dict(start="B", on_axis=("end", "a"), revolute=("end",)),
    "FRP": dict(start="a", on_axis=("end", "B"), revolute=("end",)),
    "RPF": dict(start="B", on_axis=("a", "end"), revolute=("a",)),
    "FPR": dict(start="a", on_axis=("B", "end"), revolute=("B",)),
}
POSES = [(0.0, 0.0, 0.0), (0.01, -0.02, 0.2)]


@pytest.mark.parametrize("pose", POSES, ids=["home", "moved"])
@pytest.mark.parametrize("word", list(DESIGNS))
def test_robot_drawing_follows_kinematics_md(word, pose):
    robot = reference_robot(word)
    fig = plots.robot_figure(robot, pose)
    drawn = lines(fig)
    assert all(np.all(np.isfinite(v)) for v in drawn.values())
    x, y, phi = pose
    ks = plots.robot_curvatures(robot, pose)
    if pose == robot.home_pose:   # at home: kinematics.md's home postures
        assert ks == tuple(leg_roots(lg, pose)[j] for lg, j in zip(robot.legs, home_postures(robot)))
    chain = CHAINS[word]
    d = DESIGNS[word]
    B_all = []
    for i, (leg, k) in enumerate(zip(robot.legs, ks)):
        l = leg.link_length
        B = np.array([x, y]) + rot(phi, leg.b)
        B_all.append(B)
        arc = drawn[f"link-{i}"]
        points = {"a": np.array(leg.a), "B": B, "start": arc[0], "end": arc[-1]}
        # the link: length l, constant curvature |k|, bending to the right of its tangent for k > 0
        assert np.sum(np.linalg.norm(np.diff(arc, axis=0), axis=1)) == pytest.approx(l, rel=1e-3)
        for j in (len(arc) // 4, len(arc) // 2):
            assert menger_curvature(arc[0], arc[j], arc[-1]) == pytest.approx(abs(k), rel=1e-6, abs=1e-6)
        for name in ("start", "end"):
            if name in chain:
                np.testing.assert_allclose(points[name], points[chain[name]], atol=1e-12)
        if d.link_frame != "free":
            frame = leg.link_angle + (phi if d.link_frame == "platform" else 0.0)
            tangent = rot(frame, (0.0, 1.0))
            if abs(k * l) < 1e-9:
                assert all(on_line(p, arc[0], tangent) for p in arc)
            else:
                centre = arc[0] + rot(frame, (1.0, 0.0)) / k
                np.testing.assert_allclose(np.linalg.norm(arc - centre, axis=1), 1 / abs(k), rtol=1e-9)
        if "rigid" in chain:
            p, q = (points[n] for n in chain["rigid"])
            np.testing.assert_allclose(drawn[f"rigid-{i}"], np.array([p, q]), atol=1e-12)
            assert np.linalg.norm(q - p) == pytest.approx(leg.rigid_length, rel=1e-9)
        axis_dir = None
        if "on_axis" in chain:
            frame = leg.link_angle + (phi if d.link_frame == "platform" else 0.0)
            angle = {"base": leg.prismatic_angle, "platform": phi + leg.prismatic_angle,
                     "link-end": frame - l * k + leg.prismatic_angle}[d.prismatic]
            axis_dir = np.array([math.cos(angle), math.sin(angle)])
            point, through = (points[n] for n in chain["on_axis"])
            assert on_line(point, through, axis_dir)
            axis = drawn[f"axis-{i}"]
            assert on_line(axis[0], through, axis_dir) and on_line(axis[1], through, axis_dir)
        revolute = np.array([points[n] for n in chain["revolute"]])
        np.testing.assert_allclose(drawn[f"revolute-{i}"], revolute, atol=1e-12)
        # J t = K kdot: with kdot = 0 the row annihilates every twist the leg's passive joints
        # allow, so its line runs through each revolute joint and is normal to a prismatic axis
        w = drawn[f"wrench-{i}"]
        direction = w[1] - w[0]
        for r in revolute:
            assert on_line(r, w[0], direction, tol=1e-9), (word, i, "revolute")
        if axis_dir is not None:
            assert abs(direction @ axis_dir) <= 1e-9 * np.linalg.norm(direction)
    np.testing.assert_allclose(drawn["platform"], np.array(B_all + B_all[:1]), atol=1e-12)


def test_robot_curvatures_snap_to_the_nearest_root_and_follow_the_home_branch():
    robot = reference_robot("RFR")
    pose = (0.004, -0.003, 0.05)
    roots = [leg_roots(lg, pose) for lg in robot.legs]
    asked = plots.robot_curvatures(robot, pose, curvatures=(-10.0, -10.0, -10.0))
    assert asked == tuple(min(r, key=lambda v: abs(v + 10.0)) for r in roots)
    home = plots.robot_curvatures(robot, robot.home_pose)
    moved = plots.robot_curvatures(robot, pose)
    assert all(m in r for m, r in zip(moved, roots))
    assert all(abs(m - h) < 2.0 for m, h in zip(moved, home))   # a small motion: the branch stays near
    with pytest.raises(ValueError, match="does not close"):
        plots.robot_figure(robot, (0.5, 0.5, 0.0))


# -- files ------------------------------------------------------------------------------

def test_save_writes_png_and_svg_atomically(tmp_path, engine_map):
    fig = plots.slice_figure(engine_map, 0.0)
    plots.save(fig, tmp_path / "slice.png")
    plots.save(fig, tmp_path / "slice.svg")
    assert (tmp_path / "slice.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = (tmp_path / "slice.svg").read_text()
    assert "<svg" in svg and 'id="leaf-' in svg
    assert sorted(p.name for p in tmp_path.iterdir()) == ["slice.png", "slice.svg"]
    with pytest.raises(ValueError, match="png or .svg"):
        plots.save(fig, tmp_path / "slice.pdf")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["slice.png", "slice.svg"]


def test_a_failed_save_leaves_neither_the_file_nor_a_temporary(tmp_path, monkeypatch):
    fig = plots.robot_figure(reference_robot("FRR"), (0.0, 0.0, 0.0))

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(fig, "savefig", broken)
    with pytest.raises(RuntimeError):
        plots.save(fig, tmp_path / "robot.png")
    assert list(tmp_path.iterdir()) == []


def test_pictures_never_load_pyplot():
    # pyplot keeps global figures; a library that draws must not pull it in
    code = ("import sys; from regions import plots; from tests.helpers import ROOT, reference_robot; "
            "plots.robot_figure(reference_robot('PFR'), (0.0, 0.0, 0.0)); "
            "assert 'matplotlib.pyplot' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
