"""Pictures: what is drawn matches the map and the kinematics, not just that something is drawn.

Maps are the in-memory objects (``RegionMap`` of ``Leaf``), made by the
engine or by hand.  Expected values are computed here from the conventions
(docs/conventions.md) and the map's definitions, not with regions.plots'
own helpers.
"""

from __future__ import annotations

import io
import itertools
import math
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.colors import to_rgb, to_rgba
from matplotlib.patches import Circle
from pcr_certify.certify.box import Box
from pcr_certify.certify.data import Cell, Leaf, ModeResult
from pcr_certify.jobs import certify_robot
from pcr_certify.regions import plots
from pcr_certify.regions.mapfile import RegionMap, load_map, write_map
from pcr_certify.symbolic.designs import DESIGNS
from pcr_certify.symbolic.postures import home_postures, leg_roots

from tests.helpers import ROOT, reference_robot

ALL = ("regular+", "regular-", "regular", "type1", "type2", "limit", "unreachable", "undecided", "no working mode")


# -- maps --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def engine_map(tmp_path_factory):
    """A small real map of the reference 3-RFR (81 leaves, a few seconds), read back from its file."""
    robot = reference_robot("RFR")
    root = Box((-0.03, -0.03, -0.1), (0.03, 0.03, 0.1))
    doc, _ = certify_robot(robot, root, (0.01, 0.01, 0.1))
    path = tmp_path_factory.mktemp("map") / "rfr.json"
    write_map(path, doc)
    return load_map(path)


def expected_summary(leaf) -> str:
    """The precedence: undecided > type2 > type1 > limit > regular (first one's sign) > unreachable."""
    if not leaf.modes:
        return "no working mode"
    statuses = [m.status for m in leaf.modes]
    for s in ("undecided", "type2", "type1", "limit"):
        if s in statuses:
            return s
    for m in leaf.modes:
        if m.status == "regular":
            return "regular+" if m.sign > 0 else "regular-" if m.sign < 0 else "regular"
    return "unreachable"


def mode(postures, status, sign=0):
    return ModeResult(None if postures is None else tuple(postures), status, sign)


def leaf(box, modes, legs=None):
    (x0, x1), (y0, y1), (p0, p1) = box
    return Leaf(Box((x0, y0, p0), (x1, y1, p1)), legs if legs is not None else [[], [], []], modes, 53)


def synthetic_map(leaves, x0=((0.0, 1.0), (0.0, 1.0), (-1.0, 1.0)), type2_only=False, home=(0.0, 0.0, 0.0)):
    from dataclasses import replace

    robot = replace(reference_robot("RFR"), home_pose=home, name="synthetic")
    root = Box(tuple(lo for lo, _ in x0), tuple(hi for _, hi in x0))
    return RegionMap("<synthetic>", robot, root, {"type2_only": type2_only, "eps": [0.1, 0.1, 0.1]},
                     {"name": "pcr-certify"}, {}, leaves=leaves)


def one_mode_of(status):
    """The modes of a leaf whose summary is ``status``."""
    if status == "no working mode":
        return []
    if status.startswith("regular"):
        return [mode([0, 0, 0], "regular", {"regular+": 1, "regular-": -1, "regular": 0}[status])]
    return [mode([0, 0, 0], status)]


def strip_map(statuses):
    """One leaf per status, side by side in x, all spanning phi in [-1, 1]."""
    leaves = [leaf(((i, i + 1.0), (0.0, 1.0), (-1.0, 1.0)), one_mode_of(s)) for i, s in enumerate(statuses)]
    return synthetic_map(leaves, x0=((0.0, float(len(statuses))), (0.0, 1.0), (-1.0, 1.0)))


def status_collections(fig):
    """status key -> the collection of its leaves' rectangles."""
    return {c.get_gid()[len("status-"):]: c for c in fig.axes[0].collections
            if (c.get_gid() or "").startswith("status-")}


def drawn_status(fig) -> dict[int, str]:
    """leaf index -> the status key it is drawn with (each leaf in exactly one collection)."""
    out = {}
    for key, c in status_collections(fig).items():
        for n in c.leaf_indices:
            assert n not in out, f"leaf {n} drawn twice"
            out[n] = key
    return out


def legend_labels(fig):
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)
    return [t.get_text() for lg in legends for t in lg.get_texts()]


def rectangle(path):
    v = path.vertices[:4]
    return (v[:, 0].min(), v[:, 0].max(), v[:, 1].min(), v[:, 1].max())


# -- slices ----------------------------------------------------------------------

@pytest.mark.parametrize("phi", [-0.07, 0.0, 0.05])
def test_slice_draws_each_leaf_of_the_slice_once_in_the_colour_of_its_summary(engine_map, phi):
    fig = plots.slice_figure(engine_map, phi)
    drawn = drawn_status(fig)
    expected = [n for n, lf in enumerate(engine_map.leaves) if lf.box.lo[2] <= phi <= lf.box.hi[2]]
    assert expected and sorted(drawn) == expected
    for key, coll in status_collections(fig).items():
        assert coll.get_facecolor()[0].tolist() == list(to_rgba(plots.COLOURS[key]))
        for n, path in zip(coll.leaf_indices, coll.get_paths()):
            lf = engine_map.leaves[n]
            assert expected_summary(lf) == key
            assert rectangle(path) == pytest.approx((lf.box.lo[0], lf.box.hi[0], lf.box.lo[1], lf.box.hi[1]))
    present = {expected_summary(engine_map.leaves[n]) for n in expected}
    assert sorted(legend_labels(fig)) == sorted(plots.LABELS[s] for s in present)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x [mm]" and ax.get_ylabel() == "y [mm]" and ax.get_aspect() == 1.0


def test_the_engine_map_shows_more_than_one_status(engine_map):
    # otherwise the colour test above would prove little
    assert len({expected_summary(lf) for lf in engine_map.leaves}) >= 3


def test_ticks_are_millimetres_of_the_metre_data(engine_map):
    fig = plots.slice_figure(engine_map, 0.0)
    fig.canvas.draw()
    ax = fig.axes[0]
    for value, label in zip(ax.get_xticks(), ax.get_xticklabels()):
        if label.get_text():
            assert float(label.get_text().replace("\u2212", "-")) == pytest.approx(value * 1e3, abs=1e-9)


@pytest.mark.parametrize("statuses", [ALL, ("type2", "regular-", "no working mode"), ("limit",)])
def test_legend_names_exactly_the_statuses_present(statuses):
    fig = plots.slice_figure(strip_map(statuses), 0.0)
    assert sorted(legend_labels(fig)) == sorted(plots.LABELS[s] for s in statuses)
    assert len(set(legend_labels(fig))) == len(statuses)
    assert drawn_status(fig) == dict(enumerate(statuses))


def test_every_status_has_its_own_colour():
    assert len({to_rgba(plots.COLOURS[s]) for s in ALL}) == len(ALL)


# Machado, Oliveira & Fernandes (2009), severity 1: linear-RGB matrices simulating dichromacy.
DICHROMACY = {
    "protanopia": [[0.152286, 1.052583, -0.204868], [0.114503, 0.786281, 0.099216], [-0.003882, -0.048116, 1.051998]],
    "deuteranopia": [[0.367322, 0.860646, -0.227968], [0.280085, 0.672501, 0.047413], [-0.011820, 0.042940, 0.968881]],
    "tritanopia": [[1.255528, -0.076749, -0.178779], [-0.078411, 0.930809, 0.147602], [0.004733, 0.691367, 0.303900]],
    "normal vision": np.eye(3).tolist(),
}


def lab(rgb, simulate):
    """CIE L*a*b* (D65) of an sRGB colour as seen with the given dichromacy."""
    c = np.array(rgb)
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    linear = np.clip(np.array(simulate) @ linear, 0.0, 1.0)
    xyz = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]) @ linear
    t = xyz / np.array([0.95047, 1.0, 1.08883])
    f = np.where(t > (6 / 29) ** 3, np.cbrt(t), t / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


@pytest.mark.parametrize("vision", list(DICHROMACY))
def test_status_colours_stay_apart_for_colour_blind_readers(vision):
    """Any two status colours differ by at least five just-noticeable differences (CIE76 Delta E 2.3 each).

    'undecided' is told apart by its hatching, not its colour, and is left out.
    (The palette before this one, ColorBrewer's Set1, fails: its blue 'det J < 0' and purple 'limit' are 10.0
    apart for deuteranopes.)
    """
    keys = [k for k in ALL if k != "undecided"]
    for a, b in itertools.combinations(keys, 2):
        d = np.linalg.norm(lab(to_rgb(plots.COLOURS[a]), DICHROMACY[vision]) - lab(to_rgb(plots.COLOURS[b]),
                                                                                     DICHROMACY[vision]))
        assert d >= 5 * 2.3, (vision, a, b, d)
    assert plots.HATCHES["undecided"]


@pytest.mark.parametrize("modes, summary", [
    ([mode([0, 0, 0], "regular", 1), mode([0, 0, 1], "type1"), mode([0, 1, 0], "type2")], "type2"),
    ([mode([0, 0, 0], "type2"), mode([1, 0, 0], "undecided")], "undecided"),
    ([mode([0, 0, 0], "limit"), mode([1, 0, 0], "type1")], "type1"),
    ([mode([0, 0, 0], "regular", -1), mode([1, 0, 0], "limit")], "limit"),
    ([mode([0, 0, 0], "unreachable"), mode([1, 0, 0], "regular", -1), mode([1, 1, 0], "regular", 1)], "regular-"),
    ([mode([0, 0, 0], "unreachable")], "unreachable"),
])
def test_summary_takes_the_worst_mode(modes, summary):
    m = synthetic_map([leaf(((0.0, 1.0), (0.0, 1.0), (-1.0, 1.0)), modes)])
    assert drawn_status(plots.slice_figure(m, 0.5)) == {0: summary}


def test_colouring_by_mode_uses_that_modes_status_and_unreachable_where_it_is_missing():
    box = lambda i: ((float(i), i + 1.0), (0.0, 1.0), (-1.0, 1.0))  # noqa: E731
    m = synthetic_map([
        leaf(box(0), [mode([0, 0, 0], "type1"), mode([1, 0, 0], "regular", -1)]),
        leaf(box(1), [mode([0, 0, 0], "regular", 1)]),
        leaf(box(2), []),
    ], x0=((0.0, 3.0), (0.0, 1.0), (-1.0, 1.0)))
    assert drawn_status(plots.slice_figure(m, 0.0, mode=(1, 0, 0))) == {0: "regular-", 1: "unreachable", 2: "unreachable"}
    # a type2_only map's single mode (postures None) speaks for every mode
    t2 = synthetic_map([leaf(box(0), [mode(None, "type2")])], type2_only=True)
    assert drawn_status(plots.slice_figure(t2, 0.0, mode=(2, 1, 0))) == {0: "type2"}


def test_only_leaves_whose_phi_range_holds_phi_are_drawn_and_singular_ones_on_top():
    m = synthetic_map([
        leaf(((0.0, 1.0), (0.0, 1.0), (-1.0, 0.0)), one_mode_of("type1")),
        leaf(((0.0, 1.0), (0.0, 1.0), (0.0, 1.0)), one_mode_of("regular+")),
    ])
    assert sorted(drawn_status(plots.slice_figure(m, -0.5))) == [0]
    assert sorted(drawn_status(plots.slice_figure(m, 0.5))) == [1]
    # on the shared face both are in the slice; the singular one is drawn on top
    colls = status_collections(plots.slice_figure(m, 0.0))
    assert colls["type1"].get_zorder() > colls["regular+"].get_zorder()


# -- the outline of the aspect --------------------------------------------------------------

def boundary_length_and_inside(segments, inside):
    """Total length, and whether some segment's midpoint lies strictly inside the region (it must not)."""
    total, interior = 0.0, False
    for (x0, y0), (x1, y1) in segments:
        total += math.hypot(x1 - x0, y1 - y0)
        mx, my, h = x0 + 0.3711 * (x1 - x0), y0 + 0.3711 * (y1 - y0), 1e-6
        interior |= all(inside(mx + dx, my + dy) for dx, dy in ((h, h), (-h, h), (h, -h), (-h, -h)))
    return total, interior


def test_union_outline_is_the_boundary_of_the_union_not_of_each_rectangle():
    # an L of unequal rectangles: [0,2]x[0,1] cut in three pieces, plus [0,1]x[1,3] cut in two
    rects = [(0, 0.5, 0, 1), (0.5, 1.25, 0, 1), (1.25, 2, 0, 1), (0, 1, 1, 2.5), (0, 1, 2.5, 3)]
    segments = plots.union_outline(rects)

    def inside(x, y):
        return (0 < x < 2 and 0 < y < 1) or (0 < x < 1 and 0 < y < 3)
    total, interior = boundary_length_and_inside(segments, inside)
    assert total == pytest.approx(2 + 1 + 1 + 2 + 1 + 3)      # the L's perimeter: 10
    assert not interior
    assert len(segments) == 6                                   # maximal straight pieces: the L has six sides


def test_union_outline_of_a_hole_has_inner_and_outer_rings():
    ring = [(0, 3, 0, 1), (0, 3, 2, 3), (0, 1, 1, 2), (2, 3, 1, 2)]
    total, interior = boundary_length_and_inside(plots.union_outline(ring),
                                                 lambda x, y: 0 < x < 3 and 0 < y < 3 and not (1 < x < 2 and 1 < y < 2))
    assert total == pytest.approx(12 + 4) and not interior


def test_aspect_is_outlined_as_one_region_and_zones_are_drawn():
    m = strip_map(("regular+", "regular+", "type1"))
    zones = {"disc": {"centre": (1.0, 0.5), "phi": 0.25, "lower": 0.3, "upper": 0.45},
             "box": {"centre": (1.5, 0.5, 0.2), "half_widths_lower": (0.2, 0.1, 0.1)}}
    fig = plots.slice_figure(m, 0.25, aspect={0, 1}, zones=zones, title="t")
    outline = [c for c in fig.axes[0].collections if c.get_gid() == "aspect-outline"]
    assert len(outline) == 1
    segments = [tuple(map(tuple, s)) for s in outline[0].get_segments()]
    total, interior = boundary_length_and_inside(segments, lambda x, y: 0 < x < 2 and 0 < y < 1)
    assert total == pytest.approx(6.0) and not interior        # [0,2]x[0,1]: the shared edge x = 1 is not drawn
    circles = {p.get_gid(): p for p in fig.axes[0].patches if isinstance(p, Circle)}
    assert circles["zone-disc-lower"].get_radius() == 0.3 and circles["zone-disc-lower"].get_linestyle() == "-"
    assert circles["zone-disc-upper"].get_radius() == 0.45 and circles["zone-disc-upper"].get_linestyle() == "--"
    assert circles["zone-disc-lower"].center == (1.0, 0.5)
    zbox = [p for p in fig.axes[0].patches if p.get_gid() == "zone-box"]
    assert len(zbox) == 1 and (zbox[0].get_x(), zbox[0].get_width()) == pytest.approx((1.3, 0.4))
    assert fig.axes[0].get_title() == "t"
    # outside the box's phi range it is not drawn, nor the disc off its orientation; no upper bound: one circle
    fig = plots.slice_figure(m, 0.5, zones={"disc": {**zones["disc"], "phi": 0.5, "upper": None}, "box": zones["box"]})
    gids = [p.get_gid() for p in fig.axes[0].patches]
    assert "zone-box" not in gids and "zone-disc-upper" not in gids and "zone-disc-lower" in gids
    fig = plots.slice_figure(m, 0.7, zones=zones)
    assert not any((p.get_gid() or "").startswith("zone-disc") for p in fig.axes[0].patches)


def test_the_engine_maps_aspect_outline_encloses_exactly_its_leaves(engine_map):
    from pcr_certify.regions.aspect import home_aspect

    aspect = home_aspect(engine_map.robot, engine_map.leaves, engine_map.root)
    assert aspect is not None
    fig = plots.slice_figure(engine_map, 0.0, aspect=aspect)
    (outline,) = [c for c in fig.axes[0].collections if c.get_gid() == "aspect-outline"]
    members = [engine_map.leaves[n].box for n in aspect.leaves
               if engine_map.leaves[n].box.lo[2] <= 0 <= engine_map.leaves[n].box.hi[2]]

    def inside(x, y):
        return any(b.lo[0] < x < b.hi[0] and b.lo[1] < y < b.hi[1] for b in members)
    _, interior = boundary_length_and_inside([tuple(map(tuple, s)) for s in outline.get_segments()], inside)
    assert not interior
    # every drawn segment separates a member from a non-member (or X0's outside)
    for (x0, y0), (x1, y1) in outline.get_segments():
        mx, my = x0 + 0.3711 * (x1 - x0), y0 + 0.3711 * (y1 - y0)   # off the leaves' corners
        nx, ny = (y1 - y0), (x0 - x1)
        h = 1e-7 / math.hypot(nx, ny)
        assert inside(mx + h * nx, my + h * ny) != inside(mx - h * nx, my - h * ny)


def test_nothing_is_cut_off_the_picture(engine_map):
    """Every label, title, legend and colour bar lies inside the figure (they were cut before)."""
    from pcr_certify.regions.aspect import home_aspect
    from pcr_certify.regions.zones import zones

    aspect = home_aspect(engine_map.robot, engine_map.leaves, engine_map.root)
    z = zones(engine_map.robot, aspect, engine_map.leaves, engine_map.root)
    for fig in (plots.slice_figure(engine_map, 0.0, aspect=aspect, zones=z), plots.posture_count_figure(engine_map, 0, 0.0),
                plots.robot_figure(engine_map.robot, engine_map.robot.home_pose), plots.singular_boxes_3d(engine_map)):
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        drawn = fig.get_tightbbox(renderer)           # everything drawn: labels, titles, legends, colour bars
        frame = fig.bbox_inches
        assert drawn.x0 >= frame.x0 - 0.01 and drawn.y0 >= frame.y0 - 0.01, (fig.axes[0].get_title(), drawn)
        assert drawn.x1 <= frame.x1 + 0.01 and drawn.y1 <= frame.y1 + 0.01, (fig.axes[0].get_title(), drawn)


# -- posture counts -------------------------------------------------------------------

def cells(*kinds):
    return [Cell(-1.0, 1.0, k, 1, (0.0, 0.0) if k == "posture" else None) for k in kinds]


def count_collections(fig):
    return {c.get_gid(): c for c in fig.axes[0].collections if c.get_gid() in ("counts", "uncertified")}


def test_posture_counts_are_coloured_by_count_and_unresolved_leaves_are_marked():
    legs = lambda first: [first, cells("posture"), cells("free")]  # noqa: E731
    m = synthetic_map([
        leaf(((0.0, 1.0), (0.0, 1.0), (-1.0, 1.0)), [], legs(cells("free", "posture", "free", "posture"))),
        leaf(((1.0, 2.0), (0.0, 1.0), (-1.0, 1.0)), [], legs(cells("free"))),
        leaf(((2.0, 3.0), (0.0, 1.0), (-1.0, 1.0)), [], legs(cells("posture", "fold", "limit"))),
        leaf(((3.0, 4.0), (0.0, 1.0), (-1.0, 1.0)), [], legs(cells("posture", "unresolved"))),
    ], x0=((0.0, 4.0), (0.0, 1.0), (-1.0, 1.0)))
    fig = plots.posture_count_figure(m, 0, 0.0)
    colls = count_collections(fig)
    assert len(fig.axes) == 2   # the map and its colour bar
    assert "number of postures of leg 1" in fig.axes[1].get_ylabel()
    colours = dict(zip(colls["counts"].leaf_indices, map(tuple, colls["counts"].get_facecolor())))
    assert sorted(colours) == [0, 1, 2] and len(set(colours.values())) == 3    # counts 2, 0, 3: three colours
    assert colls["uncertified"].leaf_indices == [3] and colls["uncertified"].get_hatch()
    assert any("not certified" in t for t in legend_labels(fig))
    # leg 2 has one posture everywhere: one colour, nothing uncertified
    fig = plots.posture_count_figure(m, 1, 0.0)
    assert len({tuple(c) for c in count_collections(fig)["counts"].get_facecolor()}) == 1
    assert "uncertified" not in count_collections(fig) and not legend_labels(fig)


def test_posture_counts_of_the_engine_map(engine_map):
    fig = plots.posture_count_figure(engine_map, 2, 0.05)
    colls = count_collections(fig)
    by_count = {}
    for n, colour in zip(colls["counts"].leaf_indices, colls["counts"].get_facecolor()):
        leg_cells = engine_map.leaves[n].legs[2]
        assert not any(c.kind == "unresolved" for c in leg_cells)
        by_count.setdefault(sum(c.kind != "free" for c in leg_cells), set()).add(tuple(colour))
    for n in getattr(colls.get("uncertified"), "leaf_indices", []):
        assert any(c.kind == "unresolved" for c in engine_map.leaves[n].legs[2])
    assert by_count and all(len(c) == 1 for c in by_count.values())   # one colour per count ...
    assert len({next(iter(c)) for c in by_count.values()}) == len(by_count)  # ... and one count per colour


def test_posture_counts_refuse_type2_only_maps_and_bad_legs():
    m = synthetic_map([leaf(((0.0, 1.0), (0.0, 1.0), (-1.0, 1.0)), [mode(None, "regular", 1)], [])], type2_only=True)
    with pytest.raises(ValueError, match="type2_only"):
        plots.posture_count_figure(m, 0, 0.0)
    with pytest.raises(ValueError, match="leg"):
        plots.posture_count_figure(strip_map(("type1",)), 3, 0.0)


# -- singular boxes in 3D -----------------------------------------------------------------

def singular_collections(fig):
    return {c.get_gid()[len("singular-"):]: c for c in fig.axes[0].collections
            if (c.get_gid() or "").startswith("singular-")}


def test_singular_boxes_are_drawn_as_the_boxes_they_are_type2_in_front(engine_map):
    fig = plots.singular_boxes_3d(engine_map)
    colls = singular_collections(fig)
    expected = {k: [n for n, lf in enumerate(engine_map.leaves) if expected_summary(lf) == k]
                for k in ("type1", "type2", "limit")}
    assert sum(map(len, expected.values())) > 0
    for key, coll in colls.items():
        assert coll.leaf_indices == expected[key]
    assert {k for k, v in expected.items() if v} == set(colls)
    assert fig.axes[0].name == "3d" and not fig.axes[0].computed_zorder
    if "type2" in colls and "type1" in colls:
        assert colls["type2"].get_zorder() > colls["type1"].get_zorder()
        assert colls["type2"].get_alpha() > colls["type1"].get_alpha()
    # six faces per box, spanning the box in mm, mm and degrees: marks scale with the boxes
    scale = np.array([1e3, 1e3, 180 / math.pi])
    for coll in colls.values():
        faces = np.asarray(coll.faces3d).reshape(len(coll.leaf_indices), 6 * 4, 3)
        for n, v in zip(coll.leaf_indices, faces):
            b = engine_map.leaves[n].box
            assert v.min(axis=0) == pytest.approx(np.array(b.lo) * scale)
            assert v.max(axis=0) == pytest.approx(np.array(b.hi) * scale)
    total = sum(map(len, expected.values()))
    assert str(total) in fig.axes[0].get_title()


def test_singular_boxes_3d_subsamples_large_maps():
    rng = np.random.default_rng(1)
    leaves = []
    for n in range(3000):
        x, y, p = rng.uniform(0, 1, 3)
        status = ("type1", "type2", "limit", "regular+")[n % 4]
        leaves.append(leaf(((x, x + 0.01), (y, y + 0.01), (p, p + 0.01)), one_mode_of(status)))
    m = synthetic_map(leaves, x0=((0.0, 1.01), (0.0, 1.01), (0.0, 1.01)))
    fig = plots.singular_boxes_3d(m, max_boxes=500)
    colls = singular_collections(fig)
    assert {k: len(c.leaf_indices) for k, c in colls.items()} == {"type1": 500, "type2": 500, "limit": 500}
    assert "1500 of 2250" in fig.axes[0].get_title()
    again = singular_collections(plots.singular_boxes_3d(m, max_boxes=500))
    assert all(again[k].leaf_indices == colls[k].leaf_indices for k in colls)      # a fixed sample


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


def test_rfr_home_platform_is_the_reference_triangle_and_each_row_line_runs_through_a_and_b():
    robot = reference_robot("RFR")
    drawn = lines(plots.robot_figure(robot, (0.0, 0.0, 0.0)))
    theta = [math.radians(t) for t in (90, 210, 330)]
    tau = math.radians(10)   # docs/conventions.md: 3-RFR's platform points are twisted by 10 deg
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


def test_robot_picture_numbers_its_legs_and_has_a_key():
    robot = reference_robot("FRR")
    fig = plots.robot_figure(robot, (0.0, 0.0, 0.0))
    numbers = {t.get_gid(): t for t in fig.axes[0].texts if (t.get_gid() or "").startswith("leg-number-")}
    assert sorted(numbers) == ["leg-number-0", "leg-number-1", "leg-number-2"]
    for i, leg in enumerate(robot.legs):
        t = numbers[f"leg-number-{i}"]
        assert t.get_text() == str(i + 1) and tuple(t.xy) == pytest.approx(leg.a)
        # the number's disc has the leg's colour, as its link
        link = next(ln for ln in fig.axes[0].get_lines() if ln.get_gid() == f"link-{i}")
        assert to_rgba(t.get_bbox_patch().get_facecolor()) == to_rgba(link.get_color())
    labels = legend_labels(fig)
    assert {"leg 1", "leg 2", "leg 3", "continuum link", "rigid link", "revolute joint"} <= set(labels)


def menger_curvature(p, q, r):
    """1 / radius of the circle through three points."""
    a, b, c = np.linalg.norm(q - p), np.linalg.norm(r - q), np.linalg.norm(r - p)
    area2 = abs((q - p)[0] * (r - p)[1] - (q - p)[1] * (r - p)[0])
    return 2 * area2 / (a * b * c)


# Each leg's chain read off the conventions' table: which end of the link sits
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
def test_robot_drawing_follows_the_conventions(word, pose):
    robot = reference_robot(word)
    fig = plots.robot_figure(robot, pose)
    drawn = lines(fig)
    assert all(np.all(np.isfinite(v)) for v in drawn.values())
    x, y, phi = pose
    ks = plots.robot_curvatures(robot, pose)
    if pose == robot.home_pose:   # at home: the conventions' home postures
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
    assert "<svg" in svg and 'id="status-' in svg
    assert sorted(p.name for p in tmp_path.iterdir()) == ["slice.png", "slice.svg"]
    with pytest.raises(ValueError, match="png or .svg"):
        plots.save(fig, tmp_path / "slice.pdf")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["slice.png", "slice.svg"]


@pytest.mark.parametrize("name", ["robot.png", "robot.svg"])
def test_a_failed_save_leaves_neither_the_file_nor_a_temporary(tmp_path, monkeypatch, name):
    fig = plots.robot_figure(reference_robot("FRR"), (0.0, 0.0, 0.0))

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(fig, "savefig", broken)         # SVG
    monkeypatch.setattr(fig.canvas, "draw", broken)     # PNG: drawn on the Agg canvas, then cropped
    with pytest.raises(RuntimeError):
        plots.save(fig, tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def png_pixels(data: bytes) -> np.ndarray:
    from PIL import Image

    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


def engine_pictures(engine_map):
    """Each kind of picture of the engine map, as the report draws them."""
    from pcr_certify.regions.aspect import home_aspect
    from pcr_certify.regions.zones import zones

    aspect = home_aspect(engine_map.robot, engine_map.leaves, engine_map.root)
    z = zones(engine_map.robot, aspect, engine_map.leaves, engine_map.root)
    return {"slice": lambda: plots.slice_figure(engine_map, 0.0, aspect=aspect, zones=z),
            "counts": lambda: plots.posture_count_figure(engine_map, 0, 0.0),
            "3d": lambda: plots.singular_boxes_3d(engine_map),
            "robot": lambda: plots.robot_figure(engine_map.robot, engine_map.robot.home_pose)}


def test_png_is_the_drawn_picture_cropped_to_its_artists_in_one_draw(engine_map, monkeypatch):
    """png_bytes draws once (no layout engine, no tight-bbox pass) and keeps PAD_INCHES of blank round the ink."""
    dpi = 100
    pad = round(plots.PAD_INCHES * dpi)
    for kind, make in engine_pictures(engine_map).items():
        fig = make()
        assert fig.get_layout_engine() is None, kind
        draws = []
        original = fig.draw
        monkeypatch.setattr(fig, "draw", lambda renderer, _o=original: (draws.append(1), _o(renderer))[1])
        pixels = png_pixels(plots.png_bytes(fig, dpi=dpi))
        assert len(draws) == 1, kind
        assert fig.dpi == 100.0, kind                          # the figure's own dpi is left as it was
        ink = (pixels != 255).any(axis=2)
        rows, cols = np.flatnonzero(ink.any(axis=1)), np.flatnonzero(ink.any(axis=0))
        assert (rows[0], cols[0]) == (pad, pad), kind
        assert (pixels.shape[0] - 1 - rows[-1], pixels.shape[1] - 1 - cols[-1]) == (pad, pad), kind
        # no larger than what a tight bbox gives (the 3-D axes' tight box holds blank beyond its panes)
        tight = io.BytesIO()
        fig.savefig(tight, format="png", dpi=dpi, bbox_inches="tight")
        assert all(p <= t + 4 for p, t in zip(pixels.shape[:2], png_pixels(tight.getvalue()).shape[:2])), kind


def test_titles_clear_the_legends_and_the_axes(engine_map):
    for kind, make in engine_pictures(engine_map).items():
        fig = make()
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        ax = fig.axes[0]
        title = ax.title.get_window_extent(renderer)
        assert title.y0 >= ax.get_window_extent(renderer).y1 - 1e-6, kind      # above the axes, 3-D ones too
        for lg in [a.get_legend() for a in fig.axes if a.get_legend() is not None]:
            assert not title.overlaps(lg.get_window_extent(renderer)), kind


def test_png_falls_back_to_a_tight_box_when_something_reaches_the_canvas_edge():
    fig = plots.slice_figure(strip_map(("type1",)), 0.0)
    fig.text(0.99, 0.5, "past the right edge", ha="left")           # half off the canvas: would be cut
    pixels = png_pixels(plots.png_bytes(fig, dpi=80))
    assert pixels.shape[1] > fig.get_size_inches()[0] * 80           # the tight box holds the text


@pytest.mark.parametrize("case", ["all statuses and zones", "uncertified counts", "tall map"])
def test_nothing_is_cut_off_odd_shaped_maps(case):
    """The fixed layout holds legends taller than the axes, a legend below them, titles wider than them."""
    legs = lambda first: [first, cells("posture"), cells("free")]  # noqa: E731
    if case == "all statuses and zones":
        zones = {"disc": {"centre": (1.0, 0.5), "phi": 0.0, "lower": 0.3, "upper": 0.45},
                 "box": {"centre": (1.5, 0.5, 0.0), "half_widths_lower": (0.2, 0.1, 0.1)}}
        fig = plots.slice_figure(strip_map(ALL), 0.0, aspect={0, 1}, zones=zones)
    elif case == "uncertified counts":
        m = synthetic_map([leaf(((float(i), i + 1.0), (0.0, 1.0), (-1.0, 1.0)), [],
                                legs(cells("posture", "unresolved") if i == 3 else cells("posture"))) for i in range(4)],
                          x0=((0.0, 4.0), (0.0, 1.0), (-1.0, 1.0)))
        fig = plots.posture_count_figure(m, 0, 0.0)
    else:
        m = synthetic_map([leaf(((0.0, 0.1), (0.0, 1.0), (-1.0, 1.0)), one_mode_of("type2"))],
                          x0=((0.0, 0.1), (0.0, 1.0), (-1.0, 1.0)))
        fig = plots.slice_figure(m, 0.0)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    drawn, frame = fig.get_tightbbox(renderer), fig.bbox_inches
    assert drawn.x0 >= frame.x0 and drawn.y0 >= frame.y0 and drawn.x1 <= frame.x1 and drawn.y1 <= frame.y1, drawn
    ax = fig.axes[0]
    legends = [a for a in ax.get_children() if a is ax.get_legend()]
    for lg in legends:     # a legend never lies over the axes' tick labels or label
        box = lg.get_window_extent(renderer)
        assert not box.overlaps(ax.xaxis.get_tightbbox(renderer)) and not box.overlaps(ax.get_window_extent())
    # and the PNG took the fast path: nothing reached the edge of the canvas
    pixels = png_pixels(plots.png_bytes(fig, dpi=100))
    assert pixels.shape[1] <= fig.get_size_inches()[0] * 100 and pixels.shape[0] <= fig.get_size_inches()[1] * 100


def test_pictures_never_load_pyplot():
    # pyplot keeps global figures; a library that draws must not pull it in
    code = ("import sys; from pcr_certify.regions import plots; from tests.helpers import reference_robot; "
            "plots.robot_figure(reference_robot('PFR'), (0.0, 0.0, 0.0)); "
            "assert 'matplotlib.pyplot' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)



def test_zone_legends_never_print_more_than_the_proof():
    """A lower bound is printed rounded down, an upper bound rounded up (4 significant digits, in mm)."""
    m = strip_map(("regular+",))
    zones = {"disc": {"centre": (0.5, 0.5), "phi": 0.0, "lower": 0.0265757420989, "upper": 0.0290221}}
    labels = legend_labels(plots.slice_figure(m, 0.0, zones=zones))
    assert "proven free disc, r ≥ 26.57 mm" in labels           # 26.5757... down, not 26.58
    assert "a singularity within r ≤ 29.03 mm" in labels        # 29.0221 up, not 29.02
