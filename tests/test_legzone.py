"""Disc zones through the legs' own coordinates (``certify.legzone``): bounds against a float scan and the map
search, and the zone checker's re-proof of both certificates (an honest file passes, an altered one fails)."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pcr_certify.cli import main
from pcr_certify.regions.mapfile import MapError
from pcr_certify.regions.verify import VerifyError
from pcr_certify.regions.zonecheck import check_zone, check_zone_file, write_zone_file, zone_document
from pcr_certify.zonejob import certify_zone

from tests.helpers import reference_robot
from tests.test_zonejob import SCAN_STEP, first_singularity, restate, write_zone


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
        join = lc["chains"][0]["joins"][0]
        join["root"] = [v + 1.0 for v in join["root"]]
    elif how == "join dropped":         # two links whose leg boxes meet, their roots not shown to be one
        lc["chains"][1]["joins"].pop(0)
    elif how == "chain cut short":      # its last link gone, with the joins and the fold's entry naming it
        chain = lc["chains"][cert["leg"]]
        chain["links"].pop()
        n = len(chain["links"])
        chain["joins"] = [j for j in chain["joins"] if max(j["a"], j["b"]) < n]
        cert["entries"] = [e for e in cert["entries"] if e["link"] < n]
    elif how == "entry dropped":        # a link meets the fold's leg box: its root there not shown in the cell
        cert["entries"].pop()
    elif how == "witness pose moved":
        cert["free"]["pose"] = [(p + c) / 2 for p, c in zip(cert["free"]["pose"], doc["centre"])]
    elif how == "upper lowered":
        doc["upper"] = doc["upper"] * (1 - 1e-5)
    elif how == "fold cell narrowed":
        cert["fold"]["hi"] = (cert["fold"]["lo"] + cert["fold"]["hi"]) / 2
    elif how == "home root moved":      # to the leg's other posture at the centre: not the map's mode
        lc["home_roots"][0] = [-v for v in reversed(lc["home_roots"][0])]
    elif how == "another mode named":
        doc["curvatures"][0] = -doc["curvatures"][0]
    elif how == "negative sizes":
        doc["lower"], doc["upper"] = -1.0, -doc["upper"]
    return doc


@pytest.mark.parametrize("how", ["disc widened", "tile dropped", "tile sign flipped", "join moved", "join dropped",
                                 "chain cut short", "entry dropped", "witness pose moved", "upper lowered", "fold cell narrowed",
                                 "home root moved", "another mode named", "negative sizes"])
def test_a_zone_file_through_the_legs_claiming_more_is_rejected(legs_run, tmp_path, how):
    _, doc = write_zone(tmp_path, legs_run)
    bad = tmp_path / "bad.json"
    write_zone_file(bad, restate(_altered(doc, how)))
    with pytest.raises((VerifyError, MapError)):
        check_zone_file(bad)


@pytest.fixture(scope="module")
def box_run():
    """3-RFR's box zone (det J of the pose alone): bounded by a type II wall."""
    return certify_zone(reference_robot("RFR"), "box", 1e-3)


def test_a_box_zone_through_the_legs_is_bracketed_and_floats_agree(box_run):
    """Along rays c + t * (ratios * u), u on the unit cube's surface, t is the box zone's size: the first
    singularity of each lies beyond the lower bound (less one scan step), and the one through the type II
    witness within the upper bound (plus a step)."""
    z = box_run.zone
    assert box_run.reached and z.detail["lower_from"] == "legs" and z.detail["upper_from"] == "type2"
    assert 0 < z.lower <= z.upper <= z.lower * (1 + 1e-3)
    _box_rays_agree(box_run, seed=7, rays=16)


def _box_rays_agree(run, seed: int, rays: int):
    """Along rays c + t * (ratios * u), u on the unit cube's surface, t is the box zone's size: the first
    singularity of each (float continuation of the postures) lies beyond the lower bound, less one scan step;
    the one through the witness within the upper bound, plus a step."""
    z = run.zone
    r = np.array(z.detail["ratios"])
    rng = np.random.default_rng(seed)
    for _ in range(rays):
        u = rng.uniform(-1, 1, 3)
        u[rng.integers(3)] = rng.choice([-1.0, 1.0])
        t = first_singularity(run.robot, tuple(r * u), reach=1.0)
        assert t is None or z.lower <= t + SCAN_STEP, (u, t, z.lower)
    c = np.array(run.robot.home_pose)
    d = (np.array(z.witness[-1]) - c) / r
    t = first_singularity(run.robot, tuple(r * d / np.abs(d).max()), reach=1.0)
    assert t is not None and t <= z.upper + SCAN_STEP


def test_a_box_zone_file_verifies_and_a_bolder_one_does_not(box_run, tmp_path):
    path, doc = write_zone(tmp_path, box_run)
    assert check_zone_file(path)["upper"] == box_run.zone.upper
    for how in ("tile dropped", "type II sign flipped", "upper lowered", "pose pulled inside", "ratios changed"):
        bad = copy.deepcopy(doc)
        lc, cert = bad["lower_certificate"], bad["certificate"]
        if how == "tile dropped":
            lc["tiles"].pop()
        elif how == "type II sign flipped":
            cert["det_J_sign"] = -cert["det_J_sign"]
        elif how == "upper lowered":
            bad["upper"] *= 1 - 1e-6
        elif how == "pose pulled inside":      # det J there has the tiles' sign
            cert["pose"] = [(p + c) / 2 for p, c in zip(cert["pose"], bad["centre"])]
        elif how == "ratios changed":
            bad["detail"]["ratios"][2] *= 2
        write_zone_file(tmp_path / "bad.json", restate(bad))
        with pytest.raises((VerifyError, MapError)):
            check_zone_file(tmp_path / "bad.json")


def _det_tiles(run, radius, omit=()):
    """The disc's quadtree re-tiled on det J alone (what a forger who skips the legs could write); tiles whose
    path starts with one of ``omit`` are left out, and their siblings' other halves cut the other way."""
    from pcr_certify.certify.box import SPLIT_RATIO
    from pcr_certify.certify.interval import precision
    from pcr_certify.certify.kernel import Kernel, meets_disc, tile_root

    kernel = Kernel(run.robot, run.map.root, SPLIT_RATIO)
    centre, tiles = run.robot.home_pose, []
    with precision(53):
        stack = [tile_root(centre, radius)]
        while stack:
            t = stack.pop()
            if any(t.path.startswith(o) for o in omit):
                continue
            if not meets_disc(t, centre, radius):
                tiles.append({"path": t.path, "det_J_sign": 0, "hulls": None})
                continue
            sgn = kernel.pose_det_sign(t)
            if sgn:
                tiles.append({"path": t.path, "det_J_sign": sgn, "hulls": None})
                continue
            low, high = t.split(0 if t.width(0) >= t.width(1) else 1)
            stack += [high, low]
    return tiles


def test_a_disc_past_the_chains_is_rejected_even_where_det_j_is_signed(legs_run, tmp_path):
    """3-RFR's det J ignores the postures, so its tiles ask nothing of the chains: the disc's whole image must
    still lie in them (a forged disc past the fold, det J re-tiled, found by a review)."""
    _, doc = write_zone(tmp_path, legs_run)
    bad = copy.deepcopy(doc)
    radius = 0.0299                      # past the fold at 0.02899 m, det J still of one sign there
    bad.update(lower=radius, upper=None, certificate=None, relative_bracket=None, upper_from=None)
    bad["lower_certificate"].update(radius=radius, half=radius, tiles=_det_tiles(legs_run, radius))
    write_zone_file(tmp_path / "bad.json", bad)
    with pytest.raises(VerifyError, match="chain does not hold"):
        check_zone_file(tmp_path / "bad.json")


def test_tiles_that_do_not_tile_the_square_are_rejected(legs_run, tmp_path):
    """Paths that sum to the square's area but part along different axes leave a quadrant out (a review's
    forgery: {"a..", "B.."} misses "Ab"); the map checker's tiling rule catches it."""
    _, doc = write_zone(tmp_path, legs_run)
    bad = copy.deepcopy(doc)
    tiles = bad["lower_certificate"]["tiles"]
    bad["lower_certificate"]["tiles"] = [{"path": "a", "det_J_sign": tiles[0]["det_J_sign"], "hulls": None},
                                         {"path": "B", "det_J_sign": tiles[0]["det_J_sign"], "hulls": None}]
    write_zone_file(tmp_path / "bad.json", bad)
    with pytest.raises(VerifyError, match="tile"):
        check_zone_file(tmp_path / "bad.json")


def test_a_box_zone_bounded_by_a_fold_verifies(tmp_path):
    """3-RFP's box zone ends at a fold: the leg-fold certificate on an octree of tiles; a bolder file fails."""
    run = certify_zone(reference_robot("RFP"), "box", 1e-3)
    z = run.zone
    assert run.reached and z.detail["lower_from"] == "legs" and z.detail["upper_from"] == "type1"
    path, doc = write_zone(tmp_path, run)
    assert check_zone_file(path)["lower"] == z.lower
    bad = copy.deepcopy(doc)
    bad["certificate"]["pieces"] = 0
    write_zone_file(tmp_path / "bad.json", bad)
    with pytest.raises(VerifyError, match="segment"):
        check_zone_file(tmp_path / "bad.json")


@settings(max_examples=3, deadline=None)
@given(dx=st.floats(-0.005, 0.005), dy=st.floats(-0.005, 0.005), kind=st.sampled_from(["disc", "box"]))
def test_zones_through_the_legs_about_any_centre_never_invert_and_verify(dx, dy, kind):
    """About poses near home, at a coarse tolerance: lower <= upper, and the checker accepts the job's file (two
    rounds at most: where the legs' route declines, the map search's first rounds have the same properties)."""
    run = certify_zone(reference_robot("PFR"), kind, 0.05, centre=(dx, dy, 0.0), max_rounds=2)
    z = run.zone
    assert z.upper is None or z.lower <= z.upper
    check_zone(json.loads(json.dumps(zone_document(run, "m.json", ""))), run.map)


# -- covers of two leg coordinates (strips of phi) ------------------------------------------------------------

_cell_ends = st.integers(0, 8)


@st.composite
def _boxes(draw, n_max=6):
    """Integer boxes in [0, 8]^2 (lo <= hi; some of zero width), as the leg boxes of a cover."""
    from pcr_certify.certify.data import LegBox

    out = []
    for _ in range(draw(st.integers(0, n_max))):
        a, b, c, d = (draw(_cell_ends) for _ in range(4))
        out.append(LegBox((min(a, b), min(c, d)), (max(a, b), max(c, d))))
    return out


@st.composite
def _strip_boxes(draw):
    """Boxes as a strip cover lays them: strips of the second coordinate, each cut along the first, some
    dropped (so the query is often covered, sometimes just not)."""
    from pcr_certify.certify.data import LegBox

    ys = sorted(set(draw(st.lists(_cell_ends, min_size=2, max_size=4))))
    out = []
    for y0, y1 in zip(ys, ys[1:]):
        xs = sorted(set(draw(st.lists(_cell_ends, min_size=2, max_size=5))))
        out += [LegBox((x0, y0), (x1, y1)) for x0, x1 in zip(xs, xs[1:])]
    return [b for b in out if not draw(st.integers(0, 9)) == 0]


@settings(max_examples=400, deadline=None)
@given(boxes=st.one_of(_boxes(), _strip_boxes()), query=_boxes(n_max=1).filter(bool))
def test_union_holds_agrees_with_the_unit_cells(boxes, query):
    """A box of integer ends lies in a union of integer boxes iff each of its unit cells (or, along a coordinate
    of zero width, its unit segments or its point) lies in one of them: an oracle independent of the sweep."""
    from itertools import product

    from pcr_certify.certify.kernel import union_holds

    q = query[0]
    spans = [[(lo, lo)] if lo == hi else [(j, j + 1) for j in range(int(lo), int(hi))] for lo, hi in zip(q.lo, q.hi)]
    want = all(any(all(W.lo[a] <= c[a][0] and c[a][1] <= W.hi[a] for a in range(2)) for W in boxes)
               for c in product(*spans))
    assert union_holds(boxes, tuple(zip(map(float, q.lo), map(float, q.hi)))) == want


@pytest.fixture(scope="module")
def strip_run():
    """3-PRF's box zone: its legs see the pose through (offset, phi), so each cover is strips of phi."""
    return certify_zone(reference_robot("PRF"), "box", 1e-3)


def test_a_box_zone_through_strips_of_phi_is_bracketed_and_floats_agree(strip_run):
    """As for 3-RFR's box, with det J along the postures, the fold's witness last among the zone's witnesses."""
    z = strip_run.zone
    assert strip_run.reached and z.detail["lower_from"] == "legs" and z.detail["upper_from"] == "type1"
    assert 0 < z.lower <= z.upper <= z.lower * (1 + 1e-3)
    assert any(len({(c.over.lo[1], c.over.hi[1]) for c in links}) > 1 for links in z.lower_certificate.chains)
    _box_rays_agree(strip_run, seed=11, rays=12)


def _strip_altered(doc, how):
    doc = copy.deepcopy(doc)
    lc, cert = doc["lower_certificate"], doc["certificate"]
    if how == "cross join dropped":        # two links of neighbouring strips, meeting on a face of phi
        for chain in lc["chains"]:
            links = chain["links"]
            cross = [n for n, j in enumerate(chain["joins"])
                     if links[j["a"]]["over"]["hi"][1] == links[j["b"]]["over"]["lo"][1]
                     or links[j["b"]]["over"]["hi"][1] == links[j["a"]]["over"]["lo"][1]]
            if cross:
                chain["joins"].pop(cross[0])
                break
    elif how == "hull narrowed":           # a tile's roots said to be where they are at its middle only
        t = next(t for t in lc["tiles"] if t["hulls"])
        h = t["hulls"][cert["leg"]]
        h["hull"] = list(h["root"])
    elif how == "entry dropped":
        cert["entries"].pop(0)
    elif how == "fold box narrowed in phi":  # the segment's last pieces leave it
        over = cert["fold"]["over"]
        over["lo"][1] = over["hi"][1] = (over["lo"][1] + over["hi"][1]) / 2
    return doc


@pytest.mark.parametrize("how, why", [("cross join dropped", "not joined"), ("hull narrowed", "det J not proven"),
                                      ("entry dropped", "without an entry"), ("fold box narrowed in phi", None)])
def test_a_strip_zone_file_verifies_and_an_altered_one_does_not(strip_run, tmp_path, how, why):
    path, doc = write_zone(tmp_path, strip_run)
    assert check_zone_file(path)["lower"] == strip_run.zone.lower
    write_zone_file(tmp_path / "bad.json", restate(_strip_altered(doc, how)))
    with pytest.raises((VerifyError, MapError), match=why):
        check_zone_file(tmp_path / "bad.json")


@settings(max_examples=3, deadline=None)
@given(dx=st.floats(-0.004, 0.004), dy=st.floats(-0.004, 0.004), dphi=st.floats(-0.1, 0.1))
def test_box_zones_through_strips_about_any_centre_never_invert_and_verify(dx, dy, dphi):
    """3-PRF's box about poses well inside its home aspect (its box zone about home reaches 0.02 m and 0.2 rad),
    at a coarse tolerance: the strip route's lower bound never exceeds its upper bound, and the checker accepts
    the job's file."""
    run = certify_zone(reference_robot("PRF"), "box", 0.05, centre=(dx, dy, dphi), max_rounds=2)
    z = run.zone
    assert z.upper is None or z.lower <= z.upper
    check_zone(json.loads(json.dumps(zone_document(run, "m.json", ""))), run.map)


def test_a_root_on_the_face_between_two_links_is_proven_from_both(legs_run):
    """A pose whose leg image (a ball) straddles the end two links share lies in neither link alone: the
    cover's root there is still proven, from each link over its part of the ball (an honest file from another
    producer could use such a pose; the review found the checker refused it), and a wrong interval is not."""
    import math

    from pcr_certify.certify.box import SPLIT_RATIO
    from pcr_certify.certify.kernel import Kernel, inside_leg_box
    from pcr_certify.certify.legs import LegCertifier

    run = legs_run
    kernel = Kernel(run.robot, run.map.root, SPLIT_RATIO)
    links, enc, c = run.zone.lower_certificate.chains[0], kernel.legs[0], run.robot.home_pose
    found = None
    for n in range(1, len(links)):
        end = links[n].over.lo[0]
        u = lambda x: float(enc.image_at((x, c[1], c[2]))[0].mid()) - end  # noqa: E731
        lo, hi = c[0], c[0] + 0.03
        if u(lo) * u(hi) > 0:
            continue
        for _ in range(200):                       # |B - a|^2 = end along x, in floats
            lo, hi = (lo, (lo + hi) / 2) if u(lo) * u((lo + hi) / 2) <= 0 else ((lo + hi) / 2, hi)
        x = lo
        for _ in range(64):                        # a double whose image ball holds the end inside it
            w = enc.image_at((x, c[1], c[2]))[0]
            if w.lower() < end < w.upper():
                found = n, (x, c[1], c[2])
                break
            x = math.nextafter(x, math.inf)
        if found:
            break
    assert found is not None
    n, pose = found
    assert not any(inside_leg_box(enc.image_at(pose), link.over) for link in links)
    cert = LegCertifier(run.robot.legs[0], enc=enc)
    r1, r2 = cert.root_at(pose, links[n - 1]), cert.root_at(pose, links[n])
    J = (min(r1[0], r2[0]), max(r1[1], r2[1]))
    assert kernel.cover_root_at(0, links, J, pose) is not None
    assert kernel.cover_root_at(0, links, (J[1] + 1e-6, J[1] + 1e-3), pose) is None


def test_a_tiles_union_hull_is_the_union_over_every_link_it_meets(strip_run):
    """``_union_hull`` computes a part's hull only where the link's own hull reaches past the union found so
    far; on 3-PRF's box tiles (12 of them, each leg) that union is the one over every link the tile's image
    meets, computed part by part as before, and the kernel accepts it."""
    from flint import arb
    from pcr_certify.certify.box import Box, box_from_path
    from pcr_certify.certify.interval import lower, upper
    from pcr_certify.certify.kernel import links_meeting
    from pcr_certify.certify.legs import WBox
    from pcr_certify.certify.legzone import _StripSearch

    run, cert = strip_run, strip_run.zone.lower_certificate
    robot = run.robot
    X0 = Box(*zip(*robot.workspace))
    search = _StripSearch(robot, robot.home_pose, robot.home_curvatures, 1.0, X0, 1e-3, 53, run.ratios)
    root = search._zone(cert.radius)
    tiles = [t for t in cert.tiles if t[2] is not None]
    for path, _, _ in tiles[:: max(1, len(tiles) // 12)][:12]:
        tile = box_from_path(root, path)
        for i, links in enumerate(cert.chains):
            box = tuple((arb(v.lower()), arb(v.upper())) for v in search.kernel.image(i, tile))
            met = [c for c in links_meeting(links, tuple((lower(a), upper(b)) for a, b in box))
                   if all(a <= w_hi and w_lo <= b for (a, b), w_lo, w_hi in zip(box, c.over.lo, c.over.hi))]
            every = [search.certifiers[i].hull(WBox.of_balls(tuple(max(a, arb(w_lo)).union(min(b, arb(w_hi)))
                                                                    for (a, b), w_lo, w_hi in
                                                                    zip(box, c.over.lo, c.over.hi))), c)
                     for c in met]
            hull = search._union_hull(i, met, box)
            assert hull == (min(h[0] for h in every), max(h[1] for h in every)), (path, i)
            ends = tuple((a.lower(), b.upper()) for a, b in box)
            assert search.kernel.cover_hull_holds(i, links, ends, hull), (path, i)


@st.composite
def _links_with_parts(draw):
    """Links (posture cells with their own hulls) and, per link, the hull of its root over the tile's part of
    its leg box: inside the link's hull, anywhere (the tiles' parts need not follow the links' order)."""
    from pcr_certify.certify.data import Cell, CellKind, LegBox

    n = draw(st.integers(1, 8))
    links, parts = [], []
    for j in range(n):
        t = sorted(draw(st.lists(st.floats(-5, 5), min_size=4, max_size=4)))
        links.append(Cell(t[0] - 1, t[3] + 1, CellKind.POSTURE, sign=1, tight=(t[0], t[3]),
                          over=LegBox((float(j), 0.0), (float(j + 1), 1.0))))
        parts.append((t[1], t[2]))
    return links, parts


@settings(max_examples=300, deadline=None)
@given(data=_links_with_parts())
def test_the_union_hull_computes_parts_only_where_a_links_hull_reaches_past_it(data):
    """``_union_hull`` against the union over every part, with the parts' hulls given (a stand-in certifier):
    always the same union; and a part whose link's own hull lies inside the union of the parts computed
    before it is never computed (that is the saving)."""
    from flint import arb
    from pcr_certify.certify.legzone import _Search

    links, parts = data
    asked = []

    class Certifier:
        def hull(self, ctx, cell):
            n = links.index(cell)
            asked.append(n)
            return parts[n]

    class Search:
        certifiers = [Certifier()]

    box = ((arb(0), arb(len(links))), (arb(0), arb(1)))
    got = _Search._union_hull(Search(), 0, links, box)
    assert got == (min(p[0] for p in parts), max(p[1] for p in parts))
    assert len(asked) == len(set(asked))
    lo, hi = math.inf, -math.inf
    for n in asked:
        assert links[n].tight[0] < lo or links[n].tight[1] > hi, (n, asked)
        lo, hi = min(lo, parts[n][0]), max(hi, parts[n][1])


def test_a_links_own_hull_excuses_its_part_only_when_the_cell_proves_it(strip_run):
    """``Kernel.cover_hull_holds`` needs no sign proofs over a link's part when the link's own hull lies in the
    tile's hull, but only because the cell's proof covers that hull: a link whose stated hull is a point at
    its cell's lower end (where g is of strict sign: no root there) does not make that point a hull."""
    from dataclasses import replace

    from pcr_certify.certify.box import SPLIT_RATIO, Box
    from pcr_certify.certify.data import CellKind
    from pcr_certify.certify.kernel import Kernel

    robot = strip_run.robot
    kernel = Kernel(robot, Box(*zip(*robot.workspace)), SPLIT_RATIO)
    i, link = 1, strip_run.zone.lower_certificate.chains[1][0]
    ends = tuple(zip(link.over.lo, link.over.hi))
    assert kernel.cover_hull_holds(i, (link,), ends, link.tight)
    assert kernel.cover_hull_holds(i, (link,), ends, (link.lo, link.hi))
    forged = replace(link, tight=(link.lo, link.lo))
    assert kernel.cell(i, forged) is not None
    assert not kernel.cover_hull_holds(i, (forged,), ends, (link.lo, link.lo))
    # an unresolved cell claims nothing (the kernel finds nothing wrong with it), so its "hull" excuses nothing
    # either: a review found it did, for a caller that had not checked the cover first
    unresolved = replace(link, kind=CellKind.UNRESOLVED, sign=0, tight=(link.lo, link.lo))
    assert kernel.cell(i, unresolved) is None
    assert not kernel.cover_hull_holds(i, (unresolved,), ends, (link.lo, link.lo))
