"""certify/homesearch.py: what the home search asks of the boxes it cuts.

The halves of a box cut for the followed mode's sake leave a leg's unresolved
cells unrefined where ``meets`` says no refinement can give a cell the followed
mode accepts.  That saves work only if it is exact: a cell it rejects must hold
no piece the mode would match (else the aspect loses boxes), and a cell it
accepts must hold one (else nothing is saved).  The refined pieces of a cell lie
inside it, and the widest such piece is the cell itself, so both directions are
checked against the cell taken as a posture cell of the followed sign.
"""

from __future__ import annotations

from dataclasses import replace

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from pcr_certify.certify.box import SPLIT_RATIO, Box, box_from_path
from pcr_certify.certify.data import Cell, CellKind, open_cells
from pcr_certify.certify.engine import MapSpec, State
from pcr_certify.certify.homesearch import _HoldsCurvatures, _SameRoots
from pcr_certify.certify.paver import Node
from pcr_certify.jobs import run_settings

from tests.helpers import reference_robot

ends = st.floats(min_value=-200.0, max_value=200.0, allow_nan=False)


@st.composite
def cells(draw, kind):
    """A cell of positive width (a leg's cells are: they tile its curvature range)."""
    a, b = sorted((draw(ends), draw(ends)))
    assume(a < b)
    return Cell(a, b, kind, sign=draw(st.sampled_from([-1, 1])))


@st.composite
def pieces(draw, cell: Cell):
    """A sub-interval of ``cell`` (what refining it can give), of either sign."""
    a, b = sorted((draw(st.floats(cell.lo, cell.hi)), draw(st.floats(cell.lo, cell.hi))))
    return Cell(a, b, CellKind.POSTURE, sign=draw(st.sampled_from([-1, 1])))


@given(cells(CellKind.POSTURE), cells(CellKind.POSTURE), ends)
def test_cells_overlap_when_their_open_intervals_meet_and_hold_their_closed_ends(a, b, k):
    """``Cell.overlaps`` (what ``same_root`` and the search's focus rest on): the open intervals meet,
    i.e. neither lies wholly at or beyond the other's end; ``Cell.holds``: the closed interval."""
    assert a.overlaps(b) == b.overlaps(a) == (not (a.hi <= b.lo or b.hi <= a.lo))
    assert a.holds(a.lo) and a.holds(a.hi) and a.holds(k) == (a.lo <= k and not a.hi < k)


def test_touching_cells_do_not_overlap():
    left, right = Cell(0.0, 1.0, CellKind.POSTURE, sign=1), Cell(1.0, 2.0, CellKind.POSTURE, sign=1)
    assert not left.overlaps(right) and Cell(0.5, 1.5, CellKind.UNRESOLVED).overlaps(right)


@given(st.data(), st.lists(cells(CellKind.POSTURE), min_size=3, max_size=3), st.integers(0, 2))
def test_an_unresolved_cell_is_refined_exactly_when_a_piece_of_it_can_continue_the_followed_root(data, followed, leg):
    wanted = _SameRoots(tuple(followed))
    unresolved = data.draw(cells(CellKind.UNRESOLVED))
    piece = data.draw(pieces(unresolved))
    mode = list(followed)
    mode[leg] = piece
    if wanted(mode):
        assert wanted.meets(leg, unresolved)
    widest = list(followed)
    widest[leg] = replace(unresolved, kind=CellKind.POSTURE, sign=followed[leg].sign)
    assert wanted.meets(leg, unresolved) == wanted(widest)


@given(st.data(), st.lists(ends, min_size=3, max_size=3), st.integers(0, 2))
def test_an_unresolved_cell_is_refined_exactly_when_it_holds_the_home_curvature(data, curvatures, leg):
    wanted = _HoldsCurvatures(tuple(curvatures))
    unresolved = data.draw(cells(CellKind.UNRESOLVED))
    piece = data.draw(pieces(unresolved))
    mode = [Cell(k, k, CellKind.POSTURE, sign=1) for k in curvatures]
    mode[leg] = piece
    if wanted(mode):
        assert wanted.meets(leg, unresolved)
    mode[leg] = replace(unresolved, kind=CellKind.POSTURE)
    assert wanted.meets(leg, unresolved) == wanted(mode)


# Finest boxes of the 3-FRP example's home search at eps 1/16 where a leg kept unresolved cells away
# from the followed root (found by logging that search); each is a bisection path from X0.
FRP_FOCUS_BOXES = ["CcCCABaBabAb", "CcCCABaBabab", "CCccABAbabab"]


@pytest.mark.parametrize("path", FRP_FOCUS_BOXES)
def test_a_followed_mode_is_decided_as_it_is_when_every_cell_is_refined(path):
    """The home search's halves refine only the legs whose unresolved cells can hold the followed root.

    For each mode of the fully refined leaf (every posture cell proven), the same box decided for that
    mode alone must give it exactly one matching mode, with the same status and sign: the skipped
    refinement only leaves other modes open.  At least one leg must differ, or nothing was skipped.
    """
    robot = reference_robot("FRP")
    root = Box(*zip(*robot.workspace))
    problem = MapSpec(robot, run_settings(root, tuple(w / 16 for w in root.widths)), root, None).build()
    box = box_from_path(root, path)
    full, _ = problem.leaf_now(Node(box, State()), True)
    skipped = False
    for mode in full.modes:
        cells = [open_cells(leg)[j] for leg, j in zip(full.legs, mode.postures)]
        if not all(c.kind == CellKind.POSTURE for c in cells):
            continue
        wanted = _SameRoots(tuple(cells))
        focused, _ = problem.leaf_now(Node(box, State()), True, wanted)
        matched = [m for m in focused.modes if wanted([open_cells(leg)[j] for leg, j in zip(focused.legs, m.postures)])]
        assert [(m.status, m.sign) for m in matched] == [(mode.status, mode.sign)]
        skipped |= focused.legs != full.legs
    assert skipped


def _search_map(robot, root, eps, leaves, examined):
    from pcr_certify.certify.engine import ENGINE_VERSION
    from pcr_certify.regions.mapfile import make_map

    settings = run_settings(root, eps, None, 53, scope="home")
    return make_map(robot, root, settings, leaves, {"boxes": examined, "leaves": len(leaves), "seconds": 0.0,
                                                    "stopped_early": None}, "test", ENGINE_VERSION)


def test_a_resumed_search_goes_on_from_its_tiles_and_is_a_map_that_verifies():
    """A zone search's rounds share one tree: growing again at a finer eps keeps every tile and member, cuts
    tiles that were finest before (re-examined from their parent's proofs), and examines fewer boxes than a
    fresh search at that eps; its leaves still tile X0 and pass the independent checker."""
    from pcr_certify.certify.homesearch import HomeSearch, grow_home_aspect
    from pcr_certify.regions.aspect import home_aspect
    from pcr_certify.regions.verify import CheckerSpec, verify_document
    from pcr_certify.zonejob import zone_robot

    robot = zone_robot(reference_robot("RFR"))            # with its home curvatures
    root = Box(*zip(*robot.workspace))
    coarse, fine = (tuple(w / n for w in root.widths) for n in (8, 16))

    def problem(eps):
        return MapSpec(robot, run_settings(root, eps, None, 53, scope="home"), root,
                       CheckerSpec(robot, root, None, False, SPLIT_RATIO)).build()

    search = HomeSearch(root, robot.home_pose, robot.home_curvatures)
    first = search.grow(problem(coarse), coarse)
    members = set(search.members)
    aspect_first = home_aspect(robot, first, root)
    before = search.examined
    second = search.grow(problem(fine), fine)
    resumed = search.examined - before
    fresh_leaves, fresh = grow_home_aspect(problem(fine), root, fine, robot.home_pose, robot.home_curvatures)

    assert members <= set(search.members)
    assert sum(lf.box.volume() for lf in second) == root.volume()
    coarse_depth = max(lf.box.depth(0) for lf in first)
    assert max(lf.box.depth(0) for lf in second) > coarse_depth           # tiles finest at 1/8 were cut again
    assert resumed < fresh
    aspect_second = home_aspect(robot, second, root)
    assert aspect_second.volume >= aspect_first.volume
    assert verify_document(_search_map(robot, root, fine, second, search.examined))["leaves"] == len(second)


def test_a_search_for_the_home_mode_alone_finds_the_same_aspect_deciding_fewer_modes():
    """``every_mode=False`` (the default): the coarse tiles decide only the home mode, and a tile the aspect
    reaches is decided again for the followed mode; the aspect is the one the every-mode search finds, and
    fewer modes are decided (3-RRF, many modes, at eps 1/8 of a slab about home)."""
    from pcr_certify.certify.data import Status
    from pcr_certify.certify.homesearch import HomeSearch
    from pcr_certify.regions.aspect import home_aspect
    from pcr_certify.zonejob import zone_robot

    robot = zone_robot(reference_robot("RRF"))
    ws = Box(*zip(*robot.workspace))
    root = Box((ws.lo[0], ws.lo[1], -1e-9), (ws.hi[0], ws.hi[1], 1e-9))
    eps = (ws.widths[0] / 8, ws.widths[1] / 8, root.widths[2])
    problem = MapSpec(robot, run_settings(root, eps, None, 53, scope="home"), root, None).build()
    found = {}
    for every_mode in (True, False):
        leaves = HomeSearch(root, robot.home_pose, robot.home_curvatures, every_mode=every_mode).grow(problem, eps)
        aspect = home_aspect(robot, leaves, root)
        decided = sum(m.status != Status.UNDECIDED for lf in leaves for m in lf.modes)
        found[every_mode] = (aspect.volume, {lf.box.path for n, lf in enumerate(leaves) if n in aspect.leaves}, decided)
    assert found[False][:2] == found[True][:2]
    assert found[False][2] < found[True][2] / 4


def test_a_home_only_search_proves_the_centre_and_grows_from_it_later():
    """``home_only``: X0 is cut only towards home, until the home mode is proven regular in the leaf holding it
    (the first round of a zone through the legs): its leaves tile X0, the checker accepts them, the home pose's
    leaf is regular in the home mode, and it examines under a fifth of the boxes the usual first round does
    (3-RFP at a quarter of X0's sides).  Growing again afterwards finds the aspect a search from scratch
    finds at that eps (the same volume)."""
    from pcr_certify.certify.data import Status
    from pcr_certify.certify.homesearch import HomeSearch
    from pcr_certify.regions.aspect import home_aspect
    from pcr_certify.regions.verify import CheckerSpec, verify_document
    from pcr_certify.zonejob import zone_robot

    robot = zone_robot(reference_robot("RFP"))
    root = Box(*zip(*robot.workspace))
    eps = tuple(w / 4 for w in root.widths)

    def problem():
        return MapSpec(robot, run_settings(root, eps, None, 53, scope="home"), root,
                       CheckerSpec(robot, root, None, False, SPLIT_RATIO)).build()

    search = HomeSearch(root, robot.home_pose, robot.home_curvatures)
    first = search.grow(problem(), eps, home_only=True)
    assert sum(lf.box.volume() for lf in first) == root.volume()
    assert verify_document(_search_map(robot, root, eps, first, search.examined))["leaves"] == len(first)
    aspect = home_aspect(robot, first, root)
    home_leaf = next(lf for n, lf in enumerate(first) if n in aspect.leaves and lf.box.contains(robot.home_pose))
    assert any(m.status == Status.REGULAR for m in home_leaf.modes)
    usual = HomeSearch(root, robot.home_pose, robot.home_curvatures)
    fresh = usual.grow(problem(), eps)
    assert search.examined * 5 < usual.examined
    grown = search.grow(problem(), eps)
    a, b = home_aspect(robot, grown, root), home_aspect(robot, fresh, root)
    assert a.volume == b.volume


# A box of the 3-RRF example's box zone (its search box is the workspace) near the corner where leg 2's
# root about k = 11 comes close to another: the atlas's leg box, up to four times its image, leaves that
# root unresolved (the zone search once cut boxes down to 2^-17 of X0 there); its own image resolves it.
RRF_CORNER_BOX = "BCACBACBACBaC"
# its grandparent, where a regular mode of the leaf still needs a cover of halves: since engine 21 (det J's enclosures
# by parts of k) the corner box's mode that needed one is proven by the box's own enclosure, and since engine 22 (the
# roots as Taylor models) its parent's too (that leaf's one regular mode: 2 pieces at engine 21, 1 at engine 22)
RRF_COVER_BOX = RRF_CORNER_BOX[:-2]


class _NotEager(_SameRoots):
    eager = False


def test_a_box_cut_for_a_followed_mode_resolves_its_root_over_its_own_image_before_the_finest_size():
    """A box that is not finest, decided for a mode it continues (``_SameRoots``, eager), gets a posture cell
    holding that mode's root where the atlas alone leaves it unresolved: a mode of the leaf continues the
    followed one (the fully refined leaf's, at k near 11 for leg 2), and the leaf passes the checker.
    Without ``eager`` the followed root stays in an unresolved cell: that is what the refinement is for.
    """
    from pcr_certify.certify.homesearch import _follow
    from pcr_certify.regions.verify import CheckerSpec

    robot = reference_robot("RRF")
    root = Box(*zip(*robot.workspace))
    eps = tuple(w / 1024 for w in root.widths)
    box = box_from_path(root, RRF_CORNER_BOX)

    def problem():
        return MapSpec(robot, run_settings(root, eps), root, None).build()

    full, _ = problem().leaf_now(Node(box, State()), True)
    followed = next(cells for m in full.modes
                    for cells in [[open_cells(leg)[j] for leg, j in zip(full.legs, m.postures)]]
                    if all(c.kind == CellKind.POSTURE for c in cells) and cells[1].holds(11.0))
    eager, _ = problem().leaf_now(Node(box, State()), False, _SameRoots(tuple(followed)))
    lazy, _ = problem().leaf_now(Node(box, State()), False, _NotEager(tuple(followed)))
    assert _follow(followed, lazy) is None
    assert any(c.kind == CellKind.UNRESOLVED and c.holds(11.0) for c in lazy.legs[1])
    assert _follow(followed, eager) is not None
    CheckerSpec(robot, root).build().check_leaf(eager)


class _Copying:
    """An executor of two 'workers' that runs each task here on a pickled copy of its arguments and returns a
    pickled copy of its result, as a process pool does: nothing the search shares by identity survives."""

    workers = 2

    def __init__(self):
        self.tasks = 0

    def submit(self, fn, *args):
        import pickle
        from concurrent.futures import Future

        self.tasks += 1
        fut: Future = Future()
        fut.set_result(pickle.loads(pickle.dumps(fn(*pickle.loads(pickle.dumps(args))))))
        return fut


@pytest.mark.parametrize("word", ["RFR", "FRP"])
def test_the_home_search_gives_the_leaves_of_one_process_on_workers(word):
    """Each wave's boxes examined elsewhere (pickled there and back, or on a pool of two processes) give
    the leaves and the count of boxes examined that one process gives: an examination depends on its box,
    what it inherited and the modes wanted alone, and the results are applied in the wave's order.
    3-RFR (det J of the pose: no mode followed) and 3-FRP (the home mode followed across faces), eps 1/8."""
    from pcr_certify.certify.homesearch import grow_home_aspect
    from pcr_certify.certify.parallel import executor
    from pcr_certify.zonejob import zone_robot

    robot = zone_robot(reference_robot(word))            # with its home curvatures
    root = Box(*zip(*robot.workspace))
    eps = tuple(w / 8 for w in root.widths)
    spec = MapSpec(robot, run_settings(root, eps, None, 53, scope="home"), root, None)

    def grow(ex):
        return grow_home_aspect(spec.build(), root, eps, robot.home_pose, robot.home_curvatures, executor=ex)

    alone = grow(None)
    copying = _Copying()
    assert grow(copying) == alone
    assert copying.tasks > 0                          # the waves were large enough to be sent out
    with executor(2) as pool:
        assert grow(pool) == alone


def test_the_coarse_tiling_cuts_no_box_past_the_coarse_size_on_any_axis():
    """The first tiling stops at boxes of ``COARSE_FRACTION`` of X0 per axis, and a box the engine would cut
    along an axis already that fine is cut along the coarsest other: every coarse tile's depth is at most the
    coarse depth on each axis (3-FRR at eps 1/16, where the engine's own axis choices went to depth 4 on one
    axis before the others reached 3; at eps 1/32 the nine examples' home aspects were the same, with up to
    75 % fewer leaves).
    (Failed before the change: tiles of depth 4.)"""
    from pcr_certify.certify.box import depths_for
    from pcr_certify.certify.homesearch import COARSE_FRACTION, HomeSearch

    robot = reference_robot("FRR")
    root = Box(*zip(*robot.workspace))
    eps = tuple(w / 16 for w in root.widths)
    problem = MapSpec(robot, run_settings(root, eps, None, 53, scope="home"), root, None).build()
    depths = depths_for(root, eps)
    coarse = depths_for(root, tuple(w * COARSE_FRACTION for w in root.widths))
    from pcr_certify.symbolic.postures import home_postures, leg_roots

    curvatures = [leg_roots(leg, robot.home_pose)[j] for leg, j in zip(robot.legs, home_postures(robot))]
    search = HomeSearch(root, robot.home_pose, curvatures)
    search._coarse_tiling(problem, depths, lambda box: all(box.depth(a) >= d for a, d in enumerate(depths)))
    assert search.tiles
    too_deep = [p for p, t in search.tiles.items() if any(t.leaf.box.depth(a) > coarse[a] for a in range(3))]
    assert not too_deep, too_deep[:5]


def test_a_cover_at_a_box_that_can_still_be_cut_is_re_proven_there_and_in_the_halves_that_inherit_it():
    """det J's sign along a mode's postures proven by a cover of halves at a box that is not finest (engine 18)
    is a claim like any other: a fresh checker, with its own kernel and the engine's split ratio, re-proves the
    leaf from a pickled copy, and re-proves the half that inherits that proof (its pieces relative to the
    parent's box, which the checker cuts again from X0).  A checker cutting at 0.5 instead cuts other pieces
    and must reject the same leaf: the pieces are the parent's, not any halves.  3-RRF near a corner of X0
    (the grandparent of the box of the test above), the followed mode as the home search follows it."""
    import pickle

    from pcr_certify.certify.data import Status
    from pcr_certify.regions.verify import CheckerSpec, Rejection

    robot = reference_robot("RRF")
    root = Box(*zip(*robot.workspace))
    eps = tuple(w / 1024 for w in root.widths)
    box = box_from_path(root, RRF_COVER_BOX)

    def problem():
        return MapSpec(robot, run_settings(root, eps), root, CheckerSpec(robot, root, None, False, SPLIT_RATIO)).build()

    full, _ = problem().leaf_now(Node(box, State()), True)
    followed = next(cells for m in full.modes
                    for cells in [[open_cells(leg)[j] for leg, j in zip(full.legs, m.postures)]]
                    if all(c.kind == CellKind.POSTURE for c in cells) and cells[1].holds(11.0))
    wanted = _SameRoots(tuple(followed))
    leaf, split = problem().leaf_now(Node(box, State()), False, wanted)
    covered = [m for m in leaf.modes if m.status == Status.REGULAR and len(m.proof.pieces) > 1]
    assert covered and split is not None, [m.status for m in leaf.modes]
    CheckerSpec(robot, root).build().check_leaf(pickle.loads(pickle.dumps(leaf)))
    with pytest.raises(Rejection):
        CheckerSpec(robot, root, None, False, 0.5).build().check_leaf(pickle.loads(pickle.dumps(leaf)))
    lo, _ = box.split(split.axis)
    child, _ = problem().leaf_now(Node(lo, pickle.loads(pickle.dumps(split.state))), False, wanted)
    inherited = [m for m in child.modes if m.status == Status.REGULAR and m.proof.path == box.path]
    assert inherited and all(len(m.proof.pieces) > 1 for m in inherited), [m.status for m in child.modes]
    CheckerSpec(robot, root).build().check_leaf(pickle.loads(pickle.dumps(child)))
