"""Every generalized aspect of a map, held to brute-force connectivity on small maps and to a certified map."""

from __future__ import annotations

import itertools
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pcr_certify.certify.box import Box
from pcr_certify.certify.data import Cell, CellKind, Leaf, ModeResult, Status
from pcr_certify.certify.fk import forward_kinematics
from pcr_certify.cli import main
from pcr_certify.jobs import certify_robot
from pcr_certify.regions.aspect import all_aspects, aspect_of_pose, aspects_report, home_aspect
from pcr_certify.regions.mapfile import write_map
from pcr_certify.symbolic.postures import home_postures, leg_roots

from tests.helpers import reference_robot

# -- brute force on synthetic maps -------------------------------------------------------------


def posture(lo, hi, s):
    return Cell(lo, hi, CellKind.POSTURE, s, (lo, hi))


FOLD = Cell(-10.0, 10.0, CellKind.FOLD, 0, None, (((0, 0, 0), 2), ((0, 0, 0), 0)))
# leg 1's cells in a leaf: two postures, the same with the first one's slope flipped (another root: it does
# not continue), one posture only, a fold joining both
PATTERNS = [
    [posture(-10.0, -2.0, -1), posture(2.0, 10.0, 1)],
    [posture(-10.0, -1.0, 1), posture(1.0, 10.0, 1)],
    [posture(-10.0, -3.0, -1), Cell(-3.0, 10.0, CellKind.FREE, 1)],
    [FOLD],
]
OTHER = [posture(-10.0, 10.0, 1)]


def synthetic_map(nx, ny, nz, patterns, statuses):
    root = Box((0.0, 0.0, 0.0), (float(nx), float(ny), float(nz)))
    leaves = []
    for n, (i, j, k) in enumerate(itertools.product(range(nx), range(ny), range(nz))):
        cells = list(PATTERNS[patterns[n]])
        opens = [c for c in cells if c.kind != CellKind.FREE]
        modes = []
        for q, c in enumerate(opens):
            if c.kind == CellKind.POSTURE:
                status = statuses[(n + q) % len(statuses)]
                # det J's sign follows the slope of leg 1's posture: continued postures keep it
                modes.append(ModeResult((q, 0, 0), status, c.sign if status == Status.REGULAR else 0))
            else:
                modes.append(ModeResult((q, 0, 0), Status.TYPE1))
        box = Box((float(i), float(j), float(k)), (i + 1.0, j + 1.0, k + 1.0), f"{i}{j}{k}")
        leaves.append(Leaf(box, [cells, OTHER, OTHER], modes, 53))
    return root, leaves


def shares_face(a: Box, b: Box) -> bool:
    for axis in range(3):
        touch = a.hi[axis] == b.lo[axis] or a.lo[axis] == b.hi[axis]
        if touch and all(max(a.lo[i], b.lo[i]) < min(a.hi[i], b.hi[i]) for i in range(3) if i != axis):
            return True
    return False


def opens(lf, leg):
    return [c for c in lf.legs[leg] if c.kind != CellKind.FREE]


def continues(c: Cell, d: Cell) -> bool:
    """The face rule, restated: posture cells of one slope whose open ranges meet."""
    return c.kind == d.kind == CellKind.POSTURE and c.sign == d.sign and max(c.lo, d.lo) < min(c.hi, d.hi)


def brute_components(leaves):
    nodes = [(n, m.postures) for n, lf in enumerate(leaves) for m in lf.modes if m.status == Status.REGULAR]
    parent = {v: v for v in nodes}

    def find(v):
        while parent[v] != v:
            v = parent[v]
        return v

    for (n, p), (m, q) in itertools.combinations(nodes, 2):
        if n != m and shares_face(leaves[n].box, leaves[m].box) and \
                all(continues(opens(leaves[n], i)[p[i]], opens(leaves[m], i)[q[i]]) for i in range(3)):
            parent[find((n, p))] = find((m, q))
    groups = {}
    for v in nodes:
        groups.setdefault(find(v), set()).add(v)
    return sorted(groups.values(), key=lambda g: sorted(g))


def brute_fold_meetings(leaves, components):
    """Pairs of components with members beside one fold leaf, whose leg-1 cells overlap its fold cell."""
    pairs = set()
    for lf in leaves:
        if opens(lf, 0)[0].kind != CellKind.FOLD:
            continue
        touching = set()
        for c, comp in enumerate(components):
            for n, p in comp:
                cell = opens(leaves[n], 0)[p[0]]
                if shares_face(leaves[n].box, lf.box) and max(cell.lo, FOLD.lo) < min(cell.hi, FOLD.hi):
                    touching.add(c)
        pairs |= {(a, b) for a in touching for b in touching if a < b}
    return pairs


@settings(max_examples=60, deadline=None)
@given(data=st.data(), nx=st.integers(1, 4), ny=st.integers(1, 3), nz=st.integers(1, 2))
def test_aspects_are_the_brute_force_components_and_fold_meetings(data, nx, ny, nz):
    n = nx * ny * nz
    patterns = data.draw(st.lists(st.integers(0, len(PATTERNS) - 1), min_size=n, max_size=n))
    statuses = data.draw(st.lists(st.sampled_from([Status.REGULAR, Status.REGULAR, Status.TYPE2, Status.UNDECIDED]),
                                  min_size=1, max_size=5))
    root, leaves = synthetic_map(nx, ny, nz, patterns, statuses)
    aspects = all_aspects(None, leaves, root)
    components = brute_components(leaves)
    assert sorted((set(a.members) for a in aspects), key=lambda g: sorted(g)) == components
    assert [a.volume for a in aspects] == sorted((a.volume for a in aspects), reverse=True)
    index_of = {frozenset(c): i for i, c in enumerate(components)}
    found = set()
    for a in aspects:
        for f in a.folds:
            x, y = (index_of[frozenset(next(b for b in aspects if b.id == i).members)] for i in f.aspects)
            found.add((min(x, y), max(x, y)))
    assert found == brute_fold_meetings(leaves, components)


def test_brute_force_itself_sees_a_broken_continuation():
    """The comparison can fail: with leaf 1's first posture's slope flipped, the two leaves split in two aspects."""
    root, leaves = synthetic_map(2, 1, 1, [0, 0], [Status.REGULAR])
    assert len(all_aspects(None, leaves, root)) == 2          # mode 0 and mode 1, each across both leaves
    bad = leaves[1].legs[0][0]
    leaves[1].legs[0][0] = Cell(bad.lo, bad.hi, bad.kind, -bad.sign, bad.tight)
    leaves[1].modes[0].sign = -1
    assert len(all_aspects(None, leaves, root)) == 3 == len(brute_components(leaves))


# -- on a certified map ------------------------------------------------------------------------------

BOX = Box((-0.02, -0.02, -0.2), (0.02, 0.02, 0.2))


@pytest.fixture(scope="module")
def rfr_map():
    robot = reference_robot("RFR")
    region, _ = certify_robot(robot, BOX, tuple(w / 8 for w in BOX.widths), workers=1)
    return robot, region, region.leaves


def test_every_regular_pair_is_in_exactly_one_aspect_and_home_is_one_of_them(rfr_map):
    robot, _, leaves = rfr_map
    aspects = all_aspects(robot, leaves, BOX)
    pairs = [(n, m.postures) for n, lf in enumerate(leaves) for m in lf.modes if m.status == Status.REGULAR]
    owners = [[a.id for a in aspects if key in a.members] for key in pairs]
    assert all(len(o) == 1 for o in owners)
    home = home_aspect(robot, leaves, BOX)
    match = [a for a in aspects if (home.start, home.leaves[home.start]) in a.members]
    assert len(match) == 1 and match[0].leaves == set(home.leaves) and match[0].volume == home.volume
    assert len(aspects) == 8          # 3-RFR: each leg bends either way, det J ignores how: 2^3 modes
    assert {a.volume for a in aspects} == {home.volume}


def test_representative_curvatures_are_float_roots_in_their_cells(rfr_map):
    robot, _, leaves = rfr_map
    for a in all_aspects(robot, leaves, BOX):
        n, postures = max(a.members, key=lambda key: leaves[key[0]].box.volume())
        for i, (leg, k) in enumerate(zip(robot.legs, a.curvatures)):
            cell = opens(leaves[n], i)[a.label[i]]
            roots = [r for r in leg_roots(leg, a.representative) if cell.lo <= r <= cell.hi]
            assert len(roots) == 1 and abs(roots[0] - k) <= 1e-9 * max(1.0, abs(k))


def test_fold_meetings_join_modes_that_differ_in_the_folding_leg_only(rfr_map):
    robot, _, leaves = rfr_map
    aspects = {a.id: a for a in all_aspects(robot, leaves, BOX)}
    meetings = [f for a in aspects.values() for f in a.folds]
    assert meetings                                     # the map reaches |B_i - a_i| = l somewhere
    for f in meetings:
        a, b = (aspects[i] for i in f.aspects)
        assert a.label[f.leg] != b.label[f.leg]
        assert [x for i, x in enumerate(a.label) if i != f.leg] == [x for i, x in enumerate(b.label) if i != f.leg]
        assert f.cell[0] <= 0.0 <= f.cell[1]            # 3-RFR folds at the straight link


def test_forward_kinematics_solution_at_home_lies_in_the_home_aspect(rfr_map):
    robot, _, leaves = rfr_map
    aspects = all_aspects(robot, leaves, BOX)
    ks = [leg_roots(leg, robot.home_pose)[j] for leg, j in zip(robot.legs, home_postures(robot))]
    sol = forward_kinematics(robot, ks, BOX).solutions
    where = aspect_of_pose(aspects, leaves, sol[0].pose, ks)
    home = home_aspect(robot, leaves, BOX)
    assert where["aspect"] is not None and (home.start, home.leaves[home.start]) in aspects[where["aspect"]].members
    mirrored = aspect_of_pose(aspects, leaves, sol[0].pose, [-k for k in ks])
    assert mirrored["aspect"] not in (None, where["aspect"])


def test_aspects_command(rfr_map, tmp_path, capsys):
    _, doc, _ = rfr_map
    m = tmp_path / "m.json"
    write_map(m, doc)
    assert main(["aspects", str(m)]) == 0
    out = capsys.readouterr().out
    assert "8 aspect(s)" in out and "the home aspect is" in out and "fold meeting" in out
    assert main(["aspects", str(m), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["summary"]["aspects"] == 8 and report["home_aspect"] is not None
    assert aspects_report(*rfr_map[0:1], rfr_map[2], BOX)["summary"] == report["summary"]
    (tmp_path / "bad.json").write_text("{}")
    assert main(["aspects", str(tmp_path / "bad.json")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_fk_command_names_the_aspect_of_each_solution(rfr_map, tmp_path, capsys):
    robot, doc, leaves = rfr_map
    m = tmp_path / "m.json"
    write_map(m, doc)
    ks = [leg_roots(leg, robot.home_pose)[j] for leg, j in zip(robot.legs, home_postures(robot))]
    from tests.helpers import EXAMPLES

    args = ["fk", str(EXAMPLES / "3-RFR.toml"), "--curvatures", *map(repr, ks), "--box", "-0.02", "0.02", "-0.02",
            "0.02", "-0.2", "0.2", "--map", str(m)]
    assert main(args + ["--json"]) == 0
    sol = json.loads(capsys.readouterr().out)["solutions"]
    home = aspects_report(robot, leaves, BOX)["home_aspect"]
    assert len(sol) == 1 and sol[0]["aspect"]["aspect"] == home
    assert main(args[:-1] + [str(EXAMPLES / "3-FRR.toml")]) == 2      # not a map file: one line
    assert capsys.readouterr().err.count("\n") == 1


def test_run_with_aspect_all_prints_the_aspects_of_the_new_map(tmp_path, capsys):
    """``run --aspect all`` reports what ``aspects`` reports for the map it wrote (same text, same counts)."""
    from tests.helpers import EXAMPLES

    m = tmp_path / "m.json"
    box = [repr(v) for pair in zip(BOX.lo, BOX.hi) for v in pair]
    assert main(["run", str(EXAMPLES / "3-RFR.toml"), "--box", *box, "--eps", "0.125", "--workers", "1", "--quiet",
                 "--out", str(m), "--aspect", "all"]) == 0
    printed = capsys.readouterr().out
    assert main(["aspects", str(m)]) == 0
    listed = capsys.readouterr().out.split("\n", 1)[1]        # after the "design: map ..., N leaves" line
    assert listed.strip() and listed.strip() in printed and "8 aspect(s)" in printed


def _ring(d_cells):
    """Four leaves around a vertical edge: A (start) and its two neighbours B, C, and D beside both. Leg 1's
    home root continues from A into B and C, and from each into one of D's cells."""
    cells = {"000": [posture(-10.0, -1.0, 1), posture(1.0, 10.0, 1)],
             "100": [posture(-10.0, -5.0, 1), posture(5.0, 10.0, 1)],
             "010": [posture(-4.0, -0.5, 1), posture(5.0, 10.0, 1)],
             "110": d_cells}
    root = Box((-5.0, -5.0, 0.0), (2.0, 2.0, 1.0))        # X0's edge 1.5 from A's centre: the ring decides
    leaves = []
    for path, leg in cells.items():
        i, j = int(path[0]), int(path[1])
        modes = [ModeResult((q, 0, 0), Status.REGULAR, 1) for q in range(len(leg))]
        leaves.append(Leaf(Box((float(i), float(j), 0.0), (i + 1.0, j + 1.0, 1.0), path), [leg, OTHER, OTHER], modes, 53))
    return root, leaves


def test_fronts_meeting_with_different_roots_are_a_seam_no_zone_crosses():
    """Reached from B, D's first cell holds the home root; reached from C, its second does (around the edge the
    root changed without a singularity, as around a cusp). Those two members are a seam, and the zone about
    a pose of A stops where they begin; where the fronts agree there is none."""
    from pcr_certify.regions.aspect import aspect_from
    from pcr_certify.regions.zones import disc_zone

    root, leaves = _ring([posture(-10.0, -4.5, 1), posture(-4.5, 10.0, 1)])
    aspect = aspect_from(leaves, root, 0, (0, 0, 0))
    assert set(aspect.leaves) == {0, 1, 2, 3} and aspect.seams == {2, 3}
    assert disc_zone(aspect, leaves, root, (0.5, 0.5, 0.5)).lower == 0.5      # C's box begins 0.5 away
    root, leaves = _ring([posture(-10.0, 10.0, 1)])
    aspect = aspect_from(leaves, root, 0, (0, 0, 0))
    assert aspect.seams == set() and disc_zone(aspect, leaves, root, (0.5, 0.5, 0.5)).lower == 1.5  # X0's edge
