"""Soundness of the certification engine, checked from outside with floats.

The maps here are small (a box around home, coarse eps) so the suite stays
fast; the properties are the ones a wrong claim would break:

* inside a ``regular`` leaf, det J along the mode's postures keeps the
  claimed sign and no K entry vanishes, at densely sampled poses;
* a pose found on det J = 0 or on a double root (k_i = 0) by float root
  finding never lies in a leaf that calls that mode regular, or that proves a
  posture or a root-free cell where the double root is;
* posture counts agree with the float IK wherever the map proves them;
* presence claims (type1, type2) hold at their witnesses in floats too.
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from pcr_certify.certify.box import Box
from pcr_certify.certify.data import CellKind, Status
from pcr_certify.symbolic.numeric import NUMPY, SCALAR, leg_function
from pcr_certify.symbolic.postures import det_J, leg_roots

from tests.helpers import box_about, certified, reference_robot

CASES = {  # design: (half-widths of X0 around home, eps fraction)
    "RFR": ((0.012, 0.012, 0.25), 1 / 4),
    "FRR": ((0.006, 0.006, 0.06), 1 / 4),
    "RPF": ((0.006, 0.006, 0.06), 1 / 4),
    "PRF": ((0.01, 0.01, 0.1), 1 / 4),
}


@functools.lru_cache(maxsize=None)
def small_map(word):
    half, frac = CASES[word]
    m = certified(word, half, frac)
    return m.robot, m.root, m.leaves


@pytest.fixture(scope="module", params=list(CASES))
def mapped(request):
    return small_map(request.param)


def open_cells(leg):
    return [c for c in leg if c.kind != CellKind.FREE]


def root_in_cell(leg, pose, lo, hi):
    """The root of g(pose, .) in [lo, hi] by bisection on a sign change (None without one)."""
    g = lambda k: float(leg_function(leg.word, "closure")(SCALAR, *pose, k, *leg.parameters()))  # noqa: E731
    ga, gb = g(lo), g(hi)
    if ga == 0:
        return lo
    if gb == 0:
        return hi
    if (ga > 0) == (gb > 0):
        return None
    for _ in range(80):
        m = 0.5 * (lo + hi)
        gm = g(m)
        if gm == 0 or m in (lo, hi):
            return m
        lo, hi, ga = (m, hi, gm) if (gm > 0) == (ga > 0) else (lo, m, ga)
    return 0.5 * (lo + hi)


def branch_roots(robot, pose, cells):
    """The float root of each leg inside its posture cell (None when the floats find none)."""
    return [root_in_cell(leg, pose, c.lo, c.hi) for leg, c in zip(robot.legs, cells)]


def sample(box, n, rng):
    return [tuple(rng.uniform(lo, hi) for lo, hi in zip(box.lo, box.hi)) for _ in range(n)]


def test_regular_leaves_keep_their_sign_under_dense_sampling(mapped):
    robot, _, leaves = mapped
    rng = np.random.default_rng(1)
    claims = [(leaf, m) for leaf in leaves for m in leaf.modes if m.status == Status.REGULAR]
    checked = 0
    for n in rng.choice(len(claims), size=min(120, len(claims)), replace=False):
        leaf, m = claims[n]
        opens = [open_cells(leg) for leg in leaf.legs]
        cells = [opens[i][j] for i, j in enumerate(m.postures)]
        for pose in sample(leaf.box, 4, rng) + list(leaf.box.corners()):
            ks = branch_roots(robot, pose, cells)
            assert all(k is not None for k in ks), "a proven posture has no float root"
            assert np.sign(det_J(robot, pose, ks)) == m.sign
            for leg, k in zip(robot.legs, ks):
                entry = leg_function(leg.word, "row_entry")(SCALAR, *pose, k, *leg.parameters())[3]
                assert entry != 0.0
            checked += 1
    assert checked > 0


def test_posture_counts_agree_with_float_ik(mapped):
    robot, _, leaves = mapped
    rng = np.random.default_rng(2)
    for leaf in leaves:
        for i, leg in enumerate(leaf.legs):
            if not all(c.kind in (CellKind.FREE, CellKind.POSTURE) for c in leg):
                continue
            proven = sum(c.kind == CellKind.POSTURE for c in leg)
            for pose in sample(leaf.box, 3, rng):
                assert len(leg_roots(robot.legs[i], pose)) == proven


def leaf_at(leaves, pose):
    return next(lf for lf in leaves if lf.box.contains(pose))


def track(robot, a, b, ks0, n=64):
    """Follow one root per leg from pose a to pose b by Newton continuation (floats)."""
    grads = [leg_function(leg.word, "closure_gradient") for leg in robot.legs]
    poses, branches, ks = [], [], list(ks0)
    for t in np.linspace(0.0, 1.0, n + 1):
        p = tuple(u + t * (v - u) for u, v in zip(a, b))
        for i, leg in enumerate(robot.legs):
            for _ in range(30):
                g, *_, gk = grads[i](NUMPY, *p, ks[i], *leg.parameters())
                if gk == 0:
                    return poses, branches
                ks[i] -= g / gk
        poses.append(p)
        branches.append(tuple(ks))
    return poses, branches


@pytest.mark.parametrize("word", ["RFR", "FRR"])   # the small maps that hold type II claims
def test_singular_poses_found_by_floats_are_never_in_a_regular_leaf_of_their_mode(word):
    """det J = 0 on a branch followed by continuation lies in no leaf that calls that branch regular.

    Segments are drawn through the type II claims of the map (from one
    witness, through the other, and on across the neighbouring leaves), so
    they cross singular surfaces where regular claims are closest.
    """
    robot, box, leaves = small_map(word)
    rng = np.random.default_rng(3)
    seeds = [(lf, m) for lf in leaves for m in lf.modes if m.status == Status.TYPE2]
    assert seeds, "this map was chosen for its type II claims"
    found = 0
    for idx in rng.choice(len(seeds), size=min(6, len(seeds)), replace=False):
        leaf, m = seeds[idx]
        (p_plus, _), (p_minus, _) = m.witness
        mid = np.add(p_plus, p_minus) / 2
        span = np.subtract(p_minus, p_plus) * 4 + np.asarray(leaf.box.widths) * rng.uniform(-1, 1, 3)
        a = tuple(np.clip(mid - span, box.lo, box.hi))
        b = tuple(np.clip(mid + span, box.lo, box.hi))
        opens = [open_cells(leg) for leg in leaf.legs]
        ks0 = branch_roots(robot, tuple(mid), [opens[i][j] for i, j in enumerate(m.postures)])
        if None in ks0:
            continue
        for end in (a, b):
            poses, ks = track(robot, tuple(mid), end, ks0)
            dets = [det_J(robot, p, k) for p, k in zip(poses, ks)]
            for n in range(len(dets) - 1):
                if dets[n] * dets[n + 1] >= 0:
                    continue
                for q in (poses[n], poses[n + 1]):   # the zero lies between: no leaf there may claim regular
                    here = leaf_at(leaves, q)
                    hopens = [open_cells(leg) for leg in here.legs]
                    for hm in here.modes:
                        cells = [hopens[i][j] for i, j in enumerate(hm.postures)]
                        if all(c.lo <= kk <= c.hi for c, kk in zip(cells, ks[n])):
                            assert hm.status != Status.REGULAR, (q, hm)
                            found += 1
    assert found > 0, "no singular pose was found to test the claims against"


def box_meets(box, p, q):
    """The closed leaf box meets the segment from p to q (both within one sample step)."""
    return all(min(a, b) <= hi and max(a, b) >= lo for a, b, lo, hi in zip(p, q, box.lo, box.hi))


def test_double_roots_found_by_floats_are_never_inside_a_proven_cell(mapped):
    """A fold (two postures meeting, k_i = 0), located in floats, lies in no posture or free cell."""
    robot, box, leaves = mapped
    rng = np.random.default_rng(4)
    for _ in range(30):
        a, b = sample(box, 2, rng)
        for i, leg in enumerate(robot.legs):
            n = lambda t: len(leg_roots(leg, tuple(u + t * (v - u) for u, v in zip(a, b))))  # noqa: E731
            if n(0.0) == n(1.0):
                continue
            t0, t1 = 0.0, 1.0
            n0 = n(t0)
            for _ in range(40):
                tm = 0.5 * (t0 + t1)
                t0, t1 = (tm, t1) if n(tm) == n0 else (t0, tm)
            # just across the fold the two merging roots sit close together: their midpoint is k*
            p_before = tuple(u + t0 * (v - u) for u, v in zip(a, b))
            p_after = tuple(u + t1 * (v - u) for u, v in zip(a, b))
            r0, r1 = leg_roots(leg, p_before), leg_roots(leg, p_after)
            more, fewer = (r0, r1) if len(r0) > len(r1) else (r1, r0)
            pair = [k for k in more if min((abs(k - q) for q in fewer), default=np.inf) > 1e-3]
            if len(pair) != 2:
                continue  # a root left through a curvature limit, not a fold
            k_star = 0.5 * sum(pair)
            for p in (p_before, p_after):
                leaf = leaf_at(leaves, p)
                for cell in leaf.legs[i]:
                    if cell.lo < k_star < cell.hi:
                        assert cell.kind not in (CellKind.POSTURE, CellKind.FREE), (p, k_star, cell)


def test_presence_witnesses_hold_in_floats(mapped):
    robot, _, leaves = mapped
    for leaf in leaves:
        opens = [open_cells(leg) for leg in leaf.legs]
        for m in leaf.modes:
            if m.status == Status.TYPE2:
                cells = [opens[i][j] for i, j in enumerate(m.postures)]
                signs = {np.sign(det_J(robot, p, branch_roots(robot, p, cells))) for p, _ in m.witness}
                assert signs == {1.0, -1.0}
        for i, leg in enumerate(leaf.legs):
            for cell in leg:
                if cell.kind == CellKind.FOLD:
                    (p1, n1), (p2, n2) = ((w.pose, w.count) for w in cell.witness)
                    assert n1 != n2
                    assert len(leg_roots(robot.legs[i], p1, (cell.lo, cell.hi))) == n1
                    assert len(leg_roots(robot.legs[i], p2, (cell.lo, cell.hi))) == n2


def test_undecided_leaves_are_retried_at_twice_the_precision_and_say_so():
    """At 12 bits rounding hides signs; escalation to 24 bits proves more, records it, and verifies."""
    from pcr_certify.jobs import certify_robot
    from pcr_certify.regions.verify import verify_document

    robot = reference_robot("FRR")
    box = Box((-0.003, -0.003, -0.03), (0.003, 0.003, 0.03))
    eps = tuple(w / 4 for w in box.widths)
    low, _ = certify_robot(robot, box, eps, precision=12, escalate=False)
    high, _ = certify_robot(robot, box, eps, precision=12)
    undecided = lambda m: sum(md.status == Status.UNDECIDED for lf in m.leaves for md in lf.modes)  # noqa: E731
    assert undecided(high) < undecided(low)
    assert {lf.precision for lf in high.leaves} <= {12, 24} and any(lf.precision == 24 for lf in high.leaves)
    assert verify_document(high)["precision"] == 24         # re-proven at the precision each claim records


def test_a_box_is_examined_again_at_more_bits_only_where_a_miss_tried_again_alone_wins_there(monkeypatch):
    """At 53 bits a finest box's narrow misses are overestimation (its width), which more bits do not shrink:
    each is tried again alone at 106 bits, and the box is examined again only if that wins (at 12 bits it does,
    the test above).  On 3-FRR's example at eps 1/4, boxes with undecided modes and narrow misses are probed,
    and none is examined again; every examination at 106 bits follows a probe that said so."""
    from pcr_certify.certify import engine
    from pcr_certify.jobs import certify_robot

    robot = reference_robot("FRR")
    box = Box(*zip(*robot.workspace))
    probes, again = [], []
    probe, process = engine.ModeProblem._more_bits_help, engine.ModeProblem._process

    def spy_probe(self, box, near):
        probes.append((len(near), probe(self, box, near)))
        return probes[-1][1]

    def spy_process(self, node, finest, bits, *args, **kwargs):
        if bits > self.bits:
            again.append(probes[-1][1] if probes else None)
        return process(self, node, finest, bits, *args, **kwargs)

    monkeypatch.setattr(engine.ModeProblem, "_more_bits_help", spy_probe)
    monkeypatch.setattr(engine.ModeProblem, "_process", spy_process)
    certify_robot(robot, box, tuple(w / 4 for w in box.widths))
    assert sum(n > 0 for n, _ in probes) >= 10, "no narrow misses to try: the test would prove nothing"
    assert not any(said for _, said in probes)
    assert again == []


def test_a_box_near_a_fold_is_settled_on_its_own_image_before_it_is_cut():
    """The atlas's leg box may be four times the box's image: near a fold that alone can leave a cell
    unresolved.  A box whose own image stays clear of the fold gets proven cells there, uncut.

    The box: 1 mm half widths, its edge 0.5 mm short of the 3-RFR example's disc zone (29.0 mm, where
    leg 2 folds), towards the fold.  Its cells are checked as the verifier would (the kernel proves
    each over its leg box, which holds the image), and their postures against the float roots.
    """
    import math

    from pcr_certify.certify.engine import MapSpec, _unresolved_measure
    from pcr_certify.certify.interval import precision
    from pcr_certify.jobs import run_settings

    robot = reference_robot("RFR")
    root = Box(*zip(*robot.workspace))
    problem = MapSpec(robot, run_settings(root, tuple(w / 1024 for w in root.widths)), root, None).build()
    direction = (0.0259, 0.0130)
    d = 0.028988 - 1.5e-3
    c = tuple(d * v / math.hypot(*direction) for v in direction)
    box = Box((c[0] - 1e-3, c[1] - 1e-3, -1e-3), (c[0] + 1e-3, c[1] + 1e-3, 1e-3))
    with precision(53):
        image = problem.kernel.image(1, box)
        assert _unresolved_measure(problem.atlases[1].cells(image)) > 0     # the atlas alone would cut it
        _assert_settled(problem, robot, 1, box)


def _assert_settled(problem, robot, i: int, box: Box):
    """Leg i's cells over a box that can still be cut: none unresolved, each proven by the kernel over a
    leg box holding the box's image (as the verifier checks it), one posture cell per float root."""
    from pcr_certify.certify.engine import _unresolved_measure
    from pcr_certify.certify.legs import WBox, contains

    image = problem.kernel.image(i, box)
    cells = problem._cells(i, WBox.of_box(box), None, False, box)
    assert _unresolved_measure(cells) == 0
    for cell in cells:
        assert contains(cell.over, image) and problem.kernel.cell(i, cell) is None
    postures = [cell for cell in cells if cell.kind == CellKind.POSTURE]
    roots = leg_roots(robot.legs[i], box.centre)
    assert len(postures) == len(roots) and all(any(p.lo <= k <= p.hi for p in postures) for k in roots)


def test_cells_at_the_ends_of_the_curvature_range_are_settled_on_a_boxs_own_image_before_it_is_cut():
    """Where det J follows the postures, a leg whose unresolved cells all reach an end of the curvature
    range (|k| = 2 pi / l, where 3-RPF's roots come close) has them cut again over a coarse box's own
    image; a search deciding its own cuts (``ends=False``) keeps the atlas's cells.

    The box: 3-RPF's example workspace cut six times (path aBcBca, about a quarter of X0 per axis);
    leg 3's atlas leg box leaves both end cells unresolved.  The settled cells are checked as the
    verifier would (the kernel proves each over its leg box, which holds the image), and their
    postures against the float roots at the box's centre.
    """
    from pcr_certify.certify.engine import MapSpec, _unresolved_measure
    from pcr_certify.certify.interval import precision
    from pcr_certify.certify.legs import WBox
    from pcr_certify.jobs import run_settings

    robot = reference_robot("RPF")
    root = Box(*zip(*robot.workspace))
    problem = MapSpec(robot, run_settings(root, tuple(w / 16 for w in root.widths)), root, None).build()
    box = problem.kernel.box("aBcBca")
    leg = problem.legs[2]
    with precision(53):
        image = problem.kernel.image(2, box)
        atlas = problem.atlases[2].cells(image)
        unresolved = [c for c in atlas if c.kind == CellKind.UNRESOLVED]
        assert unresolved and all(c.lo == leg.k_lo or c.hi == leg.k_hi for c in unresolved)
        assert _unresolved_measure(problem._cells(2, WBox.of_box(box), None, False, box, ends=False)) > 0
        _assert_settled(problem, robot, 2, box)


@pytest.mark.parametrize("word", ["RRF", "PRF", "FRR", "RFR"])
@settings(max_examples=8, deadline=None)
@given(half=st.tuples(st.floats(1e-4, 4e-3), st.floats(1e-4, 4e-3), st.floats(1e-3, 4e-2)),
       offset=st.tuples(st.floats(-0.01, 0.01), st.floats(-0.01, 0.01), st.floats(-0.1, 0.1)))
def test_a_posture_hull_over_a_box_holds_every_root_and_the_kernel_proves_it(word, half, offset):
    """The engine's proposal of a posture's hull (its ends padded until their signs are proven) is one
    the kernel accepts, and holds the float root at 64 poses drawn in the box and at its 8 corners."""
    from pcr_certify.certify.engine import MapSpec
    from pcr_certify.certify.interval import precision
    from pcr_certify.certify.legs import WBox
    from pcr_certify.jobs import run_settings

    robot = reference_robot(word)
    root = Box(*zip(*robot.workspace))
    problem = MapSpec(robot, run_settings(root, tuple(w / 64 for w in root.widths)), root, None).build()
    centre = tuple(h + o for h, o in zip(robot.home_pose, offset))
    box = Box(tuple(c - h for c, h in zip(centre, half)), tuple(c + h for c, h in zip(centre, half)))
    rng = np.random.default_rng(0)
    poses = sample(box, 64, rng) + [tuple(c) for c in itertools.product(*zip(box.lo, box.hi))]
    with precision(53):
        for i, leg in enumerate(robot.legs):
            cells = problem._cells(i, WBox.of_box(box), None, False, box)
            for cell in (c for c in cells if c.kind == CellKind.POSTURE):
                hull = problem.legs[i].hull(WBox.of_balls(problem.kernel.image(i, box)), cell)
                assert cell.lo <= hull[0] <= hull[1] <= cell.hi
                assert problem.kernel.hull_holds(i, cell, hull, box), (i, cell, hull)
                for pose in poses:
                    k = root_in_cell(leg, pose, cell.lo, cell.hi)
                    assert k is not None and hull[0] <= k <= hull[1], (i, cell, hull, pose, k)


@pytest.mark.parametrize("word", ["RFR", "RFP", "PFR"])
@settings(max_examples=30, deadline=None)
@given(data=st.data(), half=st.tuples(st.floats(1e-6, 0.05), st.floats(1e-6, 0.05), st.floats(1e-5, 0.6)),
       flat=st.tuples(st.booleans(), st.booleans(), st.booleans()), expanded=st.booleans())
def test_det_j_over_a_box_holds_det_j_and_its_partials_at_every_pose_of_it(word, data, half, flat, expanded):
    """f(x) in F(X) for the pose-only designs' det J: ``PoseDetJ.over`` (the polynomial form, the mean value form,
    the faces of the coordinates it proves monotone) and ``_quadratic``'s value and partials, which steer that
    choice, hold det J's ball at the box's corners and at 24 poses drawn in it.  That ball (``_rows_det``: Arb
    on the rows of J at the exact pose, about 1e-19 wide, not the polynomial the forms are built on) holds
    det J, so an enclosure that misses it misses det J; ``at``, the polynomial at the pose, overlaps it.  Random robots
    (tests.strategies) and boxes about their poses, up to half X0 wide; some have zero width along an axis,
    as the faces ``over`` encloses do.  ``proves_sign`` (one face, of the extreme towards 0) proves a sign
    wherever ``over`` does, and never one that det J at a pose of the box is proven not to have."""
    from pcr_certify.certify.interval import sign
    from pcr_certify.certify.kernel import PoseDetJ

    from tests.strategies import cases

    case = data.draw(cases(word))
    det = PoseDetJ(case.robot)
    h = tuple(0.0 if f else w for f, w in zip(flat, half))
    box = Box(tuple(c - w for c, w in zip(case.pose, h)), tuple(c + w for c, w in zip(case.pose, h)))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    poses = [tuple(c) for c in itertools.product(*zip(box.lo, box.hi))] + sample(box, 24, rng)
    D = det.over(box, expanded)
    Q, grad = det._quadratic(box.lo, box.hi)
    proven = [want for want in (1, -1) if det.proves_sign(box, want, expanded)]
    assert sign(D) == 0 or sign(D) in proven, (D, proven)
    if proven:      # a wrong face shows only near where det J is least (greatest): look on a 5 x 5 x 5 grid too
        poses += [tuple(lo + (hi - lo) * t for lo, hi, t in zip(box.lo, box.hi, ts))
                  for ts in itertools.product((0.0, 0.25, 0.5, 0.75, 1.0), repeat=3)]
    for pose in poses:
        value = det._rows_det(pose)
        assert det.at(pose).overlaps(value), (pose, det.at(pose), value)
        assert D.overlaps(value) and Q.overlaps(value), (pose, D, Q, value)
        assert all(sign(value) != -want for want in proven), (pose, value, proven)
        _, partials = det._mean_value(pose, pose)          # D's partials at the exact pose (a point box)
        for z in range(3):
            assert grad[z].overlaps(partials[z]), (pose, z, grad[z], partials[z])


def _about_home(word, half, offset):
    """The reference robot of 3-<word>, its map problem at eps X0 / 64, and the box home + offset +- half."""
    from pcr_certify.certify.engine import MapSpec
    from pcr_certify.jobs import run_settings

    robot = reference_robot(word)
    root = Box(*zip(*robot.workspace))
    problem = MapSpec(robot, run_settings(root, tuple(w / 64 for w in root.widths)), root, None).build()
    return robot, problem, box_about(tuple(h + o for h, o in zip(robot.home_pose, offset)), half)


@pytest.mark.parametrize("word", ["RRF", "PRF", "FRR", "FPR"])
@settings(max_examples=6, deadline=None)
@given(half=st.tuples(st.floats(1e-4, 4e-3), st.floats(1e-4, 4e-3), st.floats(1e-3, 4e-2)),
       offset=st.tuples(st.floats(-0.01, 0.01), st.floats(-0.01, 0.01), st.floats(-0.1, 0.1)))
def test_det_j_along_the_postures_over_a_box_holds_det_j_at_every_pose_of_it(word, half, offset):
    """f(x) in F(X) for ``Kernel.det_enclosure`` (det J along three posture roots over a pose box, given their
    hulls and their roots at the centre, as a proof's piece carries them; the natural extension over the hulls,
    and where that is not signed the centred forms) and the centred forms on their own (``det_range``, which the
    small boxes here seldom reach through it) hold det J at 24 poses drawn in the box and at its corners; so do
    the second-order terms of its expansion about the centre (``kernel._second_order``, which ``det_range``
    asks for only where the others leave det J unsigned): sum over pairs i < j of det3 with rows i and j
    replaced by their variations row(p) - row(c).
    There det J is Arb's det3 of the rows on each leg's root, itself proven inside a ball of 1e-9 relative width
    about the float root (``Kernel.root_at``), so an enclosure that misses that ball misses det J.  Each leg's
    first posture cell over the box; boxes about home of the reference robots, as in the hull test above."""
    from dataclasses import replace

    from flint import arb
    from pcr_certify.certify.interval import ARB, precision
    from pcr_certify.certify.kernel import _PAIRS, _second_order, _with_rows, box_balls, branch, det_range
    from pcr_certify.certify.legs import WBox
    from pcr_certify.symbolic import _generated

    robot, problem, box = _about_home(word, half, offset)
    kernel = problem.kernel
    rng = np.random.default_rng(1)
    poses = sample(box, 24, rng) + [tuple(c) for c in itertools.product(*zip(box.lo, box.hi))]
    with precision(53):
        cells, hulls, roots = [], [], []
        for i in range(3):
            opens = [c for c in problem._cells(i, WBox.of_box(box), None, False, box) if c.kind == CellKind.POSTURE]
            if not opens:
                return                    # no posture of this leg over the box: nothing to enclose
            hull = problem.legs[i].hull(WBox.of_balls(kernel.image(i, box)), opens[0])
            cells.append(opens[0])
            hulls.append(hull)
            roots.append(problem.legs[i].root_at(box.centre, replace(opens[0], tight=hull)))
        D, _ = kernel.det_enclosure(cells, hulls, roots, box)
        # the centred forms alone, as the kernel builds them where the natural extension is not signed
        X, mid, deltas = box_balls(box.lo, box.hi)
        at_mid = [kernel.root_at(i, cells[i], roots[i], mid) for i in range(3)]
        assert None not in at_mid, (cells, roots)
        branches = tuple(branch(kernel.legs[i], X, mid, deltas, hulls[i], at_mid[i]) for i in range(3))
        centred, _ = det_range(branches, deltas)
        at_centre = [b.rows_centre for b in branches]
        second = _second_order(branches, at_centre, deltas)
        assert D.is_finite() and centred.is_finite() and second.is_finite(), (cells, hulls, roots)
        for pose in poses:
            rows = []
            for i, (leg, cell) in enumerate(zip(robot.legs, cells)):
                k = root_in_cell(leg, pose, cell.lo, cell.hi)
                assert k is not None, (i, cell, pose)
                pad = 1e-9 * (1 + abs(k))
                kc = kernel.root_at(i, cell, (k - pad, k + pad), pose)
                assert kc is not None, (i, cell, pose, k)
                g = kernel.legs[i].gradient(*(arb(v) for v in pose), kc)
                rows += [kernel.legs[i].factor * g[1 + j] for j in range(3)]
            value = _generated.det3(ARB, *rows)
            assert D.overlaps(value) and centred.overlaps(value), (pose, D, centred, value)
            d = [[rows[3 * i + j] - at_centre[i][j] for j in range(3)] for i in range(3)]
            pairs = sum((_with_rows(at_centre, {i: d[i], j: d[j]}) for i, j in _PAIRS), arb(0))
            assert second.overlaps(pairs), (pose, second, pairs)


@pytest.mark.parametrize("word", ["RRF", "PRF", "FRR", "FPR"])
@settings(max_examples=8, deadline=None)
@given(half=st.tuples(st.floats(1e-4, 8e-3), st.floats(1e-4, 8e-3), st.floats(1e-3, 8e-2)),
       offset=st.tuples(st.floats(-0.01, 0.01), st.floats(-0.01, 0.01), st.floats(-0.1, 0.1)))
def test_a_posture_roots_taylor_model_over_a_box_holds_the_root_at_every_pose_of_it(word, half, offset):
    """f(x) in F(X) for ``kernel.root_model`` (k(p) - k(c) in slope . (p - c) + rest, what det J's first- and
    second-order terms are built on): at the box's corners and 12 poses drawn in it, the root k(p), proven
    inside a ball of 1e-9 relative width about the float root (``Kernel.root_at``), minus the proven root at the
    centre, overlaps the model evaluated at p.  Both sides are enclosures of the same number, so they can only
    miss each other if the model is wrong.  Each leg's first posture cell over boxes about home of the reference
    robots, up to 0.016 m x 0.016 m x 0.16 rad, twice the det J test's above (where some leg has a posture cell
    and the model is built: its linear part can leave the hull where the root bends, near a fold)."""
    from dataclasses import replace

    from flint import arb
    from hypothesis import assume
    from pcr_certify.certify.interval import precision
    from pcr_certify.certify.kernel import box_balls, centred, root_model
    from pcr_certify.certify.legs import WBox

    robot, problem, box = _about_home(word, half, offset)
    kernel = problem.kernel
    poses = sample(box, 12, np.random.default_rng(2)) + [tuple(c) for c in itertools.product(*zip(box.lo, box.hi))]
    built = 0
    with precision(53):
        X, mid, deltas = box_balls(box.lo, box.hi)
        for i, leg in enumerate(robot.legs):
            opens = [c for c in problem._cells(i, WBox.of_box(box), None, False, box) if c.kind == CellKind.POSTURE]
            if not opens:
                continue
            hull = problem.legs[i].hull(WBox.of_balls(kernel.image(i, box)), opens[0])
            if not kernel.hull_holds(i, opens[0], hull, box):
                continue                  # the model is built only on a proven hull
            at_mid = kernel.root_at(i, opens[0], problem.legs[i].root_at(box.centre, replace(opens[0], tight=hull)),
                                    mid)
            enc = kernel.legs[i]
            e = enc.over(X, mid, deltas, hull)
            at_root = enc.gradient(*(arb(v) for v in mid), at_mid)
            model = root_model(enc, mid, deltas, hull, at_mid, at_root, e.hessian, e.partial(3))
            if model is None:
                continue
            built += 1
            for pose in poses:
                k = root_in_cell(leg, pose, opens[0].lo, opens[0].hi)
                assert k is not None, (i, pose)
                pad = 1e-9 * (1 + abs(k))
                kp = kernel.root_at(i, opens[0], (k - pad, k + pad), pose)
                assert kp is not None, (i, pose, k)
                offsets = [arb(v) - c for v, c in zip(pose, mid)]
                predicted = centred(model.rest, model.slope, offsets)
                assert (kp - at_mid).overlaps(predicted), (i, pose, kp - at_mid, predicted)
    assume(built)


def _tiles_exactly(box: Box, pieces) -> bool:
    """The pieces (boxes) fill the box and overlap only on faces: their volumes add up to its volume, exactly,
    and each lies inside it (so no part of the box is left out or counted twice)."""
    inside = all(b.lo[a] >= box.lo[a] and b.hi[a] <= box.hi[a] for b in pieces for a in range(3))
    return inside and sum(b.volume() for b in pieces) == box.volume()


def _halves_paths(box: Box, depth: int, weights=(1.0, 1.0, 1.0)) -> list[str]:
    """The relative paths of every piece down to ``depth`` levels of halves, cut as ``_cover_pieces`` cuts
    (across the side widest relative to the box, each side's width weighted)."""
    out, level = [], [box]
    for _ in range(depth):
        level = [h for b in level
                 for h in b.split(max(range(3), key=lambda a: weights[a] * b.widths[a] / box.widths[a]))]
        out += [b.path[len(box.path):] for b in level]
    return out


COVER_BOX = Box((-0.01, 0.02, -0.3), (0.03, 0.05, 0.1))


@settings(max_examples=160, deadline=None)
@given(verdicts=st.lists(st.booleans(), min_size=15, max_size=15),
       unbounded=st.lists(st.booleans(), min_size=15, max_size=15),
       weights=st.one_of(st.just((1.0, 1.0, 1.0)),
                         st.tuples(*[st.floats(1e-3, 1e3, allow_nan=False)] * 3)),
       deepest_first=st.booleans())
def test_a_cover_by_halves_tiles_the_box_with_proven_pieces_whichever_level_is_tried_first(verdicts, unbounded,
                                                                                          weights, deepest_first):
    """``_cover_pieces`` with any verdicts on the box and its 14 halves, quarters and eighths, and any of them
    said to have had unbounded enclosures: the cover it returns tiles the box with pieces the predicate
    accepts, and trying a piece's deepest pieces first (where it and its parent were unbounded) changes only
    the pieces, never whether a cover is found (that one exists is decided here by an independent
    recursion over the same halves); nor does trying the box's own deepest pieces first (``deepest_first``).
    With any weights of the sides (det J's variation along each axis, as the sign-alone paver gives them),
    the halves are those the weights choose."""
    from pcr_certify.certify.box import box_from_path
    from pcr_certify.certify.engine import COVER_DEPTH, _cover_pieces

    box = COVER_BOX
    paths = ["", *_halves_paths(box, COVER_DEPTH, weights)]
    verdict, wide = dict(zip(paths, verdicts)), dict(zip(paths, unbounded))
    verdict[""] = False                    # a cover is looked for only where the box itself failed

    def proven(sub: Box) -> bool:
        return verdict[sub.path[len(box.path):]]

    def exists(path: str) -> bool:
        if verdict[path]:
            return True
        deeper = [p for p in verdict if len(p) == len(path) + 1 and p.startswith(path)]
        return bool(deeper) and all(exists(p) for p in deeper)

    got = _cover_pieces(box, proven, unbounded=lambda sub: wide[sub.path[len(box.path):]], weights=weights,
                        deepest_first=deepest_first)
    assert (got is not None) == exists("")
    if got is not None:
        pieces = [box_from_path(box, p) for p in got]
        assert all(verdict[p] for p in got)
        assert _tiles_exactly(box, pieces)


def test_cells_over_a_boxs_own_image_are_remembered_per_image_start_and_precision():
    """``LegAtlas.exact`` remembers its cells (a home search examines some boxes twice): asked again with the
    same image, start and precision it returns them; with another start or precision, what a fresh atlas
    computes for that start and precision (the key holds all three)."""
    from pcr_certify.certify.engine import MapSpec
    from pcr_certify.certify.interval import precision
    from pcr_certify.jobs import run_settings

    robot = reference_robot("RRF")
    root = Box(*zip(*robot.workspace))

    def atlas():
        return MapSpec(robot, run_settings(root, tuple(w / 8 for w in root.widths)), root, None).build()

    problem = atlas()
    box = Box((0.022, -0.03, 0.22), (0.03, -0.022, 0.3))          # a corner of X0, near a fold of leg 1
    image = problem.kernel.image(0, box)
    remembered = problem.atlases[0]
    start = remembered.cells(image)

    def fresh(start, bits):
        with precision(bits):
            return atlas().atlases[0].exact(image, start)

    with precision(53):
        plain, refined = remembered.exact(image), remembered.exact(image, start)
        assert remembered.exact(image) is plain and remembered.exact(image, start) is refined
    with precision(106):
        finer = remembered.exact(image, start)
    assert plain == fresh(None, 53) and refined == fresh(start, 53) and finer == fresh(start, 106)
    assert plain != refined          # the start matters here, so a key without it fails this test (checked);
    # this box's cells come out the same at both precisions, so the precision in the key is not tested by it


@pytest.mark.parametrize("c, p", [(2, 5), (3, 5), (5, 3), (7, 3), (10, 3), (11, 5), (17, 3), (23, 5)])
def test_the_float_newton_of_the_steering_stops_where_it_has_converged(c, p):
    """``_safeguarded_newton`` on k^p = c in [0, 4]: the root to within 4 ulps (the float step is exact to
    rounding, so the last iterate is within a few ulps of the true root c^(1/p)), in at most 12 evaluations:
    one at the bracket's lower end, a few damped steps from its midpoint, then Newton's quadratic phase,
    which doubles the correct digits each step (6-9 evaluations in all for these cases; 12 leaves room for
    three more damped steps).  These eight cases took 25-61 evaluations when a converged step that fell a
    rounding error outside the bracket was bisected back (checked)."""
    from pcr_certify.certify.legs import _safeguarded_newton

    calls = []

    def g(k):
        calls.append(k)
        return k ** p - c, p * k ** (p - 1)

    r = _safeguarded_newton(g, 0.0, 4.0)
    true = c ** (1 / p)
    assert abs(r - true) <= 4 * math.ulp(true)
    assert len(calls) <= 12


@pytest.mark.parametrize("word", ["RFR", "FRR", "PRF"])
@settings(max_examples=10, deadline=None)
@given(where=st.tuples(st.floats(0, 1), st.floats(0, 1)), size=st.floats(2.0**-12, 2.0**-3))
def test_floats_see_no_root_count_change_over_a_leg_box_where_a_cell_is_proven(word, where, size):
    """``LegCertifier.counts_change_over`` steers the engine away from refining where no cell can be proven.
    Where the certifier proves a cell free or posture over a leg box, g~ keeps one sign, or is monotone
    in k with signed ends, for every w of the box: its sign changes on any k grid number 0 or 1 at every
    corner, the same at all, and the predicate must say "no change".  It must say "change" over the whole
    image of X0 for a leg whose posture count there is 0 at some poses and 1 at others (checked with the
    float IK).  (Failed once with the comparison of the corners' counts inverted.)"""
    from pcr_certify.certify.data import LegBox
    from pcr_certify.certify.engine import MapSpec
    from pcr_certify.certify.interval import precision
    from pcr_certify.certify.legs import outward
    from pcr_certify.jobs import run_settings

    robot = reference_robot(word)
    root = Box(*zip(*robot.workspace))
    problem = MapSpec(robot, run_settings(root, tuple(w / 8 for w in root.widths)), root, None).build()
    leg = problem.legs[0]
    with precision(53):
        top = outward(leg.ev.image(root))
        lo = tuple(a + t * (1 - size) * (b - a) for a, b, t in zip(top.lo, top.hi, where))
        W = LegBox(lo, tuple(v + size * (b - a) for v, a, b in zip(lo, top.lo, top.hi)))
        proven = [c for c in leg.cells(W) if c.kind in (CellKind.FREE, CellKind.POSTURE)]
    assert proven, "no cell proven: nothing tested"
    assert not any(leg.counts_change_over(W, c) for c in proven)


@pytest.mark.parametrize("word", ["RFR", "FRR", "PRF", "FRP"])
@settings(max_examples=10, deadline=None)
@given(where=st.tuples(st.floats(0, 1), st.floats(0, 1)), size=st.floats(2.0**-10, 2.0**-2),
       pad=st.tuples(st.floats(0, 0.2), st.floats(0, 0.2)))
def test_the_float_screens_never_skip_a_sign_arb_proves(word, where, size, pad):
    """The leg certifier skips Arb where floats show a sign cannot be proven: g~ over a k interval where its
    samples at the leg box's centre change sign (``CentreProfile.crosses``), dg~/dk where the samples'
    slope does (``turns``), and g~ at a cut k where it differs in sign at two corners (``_one_sign_at``).
    Each skip must be one Arb could not have avoided: over a leg box drawn in the image of X0 and the
    intervals around each float crossing and turn (widened by drawn fractions of the range), where the
    screens must fire, and between any two points of a 17-point k grid, Arb's sign (natural extension,
    then the mean value form) is 0 wherever a screen fires.
    (Failed once with the crossings' test inverted, once with the corners' agreement inverted.)"""
    from pcr_certify.certify.data import LegBox
    from pcr_certify.certify.engine import MapSpec
    from pcr_certify.certify.interval import precision
    from pcr_certify.certify.legs import WBox, outward
    from pcr_certify.jobs import run_settings

    robot = reference_robot(word)
    root = Box(*zip(*robot.workspace))
    problem = MapSpec(robot, run_settings(root, tuple(w / 8 for w in root.widths)), root, None).build()
    leg = problem.legs[0]
    fired = 0
    with precision(53):
        top = outward(leg.ev.image(root))
        lo = tuple(a + t * (1 - size) * (b - a) for a, b, t in zip(top.lo, top.hi, where))
        W = LegBox(lo, tuple(v + size * (b - a) for v, a, b in zip(lo, top.lo, top.hi)))
        ctx = WBox.of_leg_box(W)
        k_lo, k_hi = leg.k_lo, leg.k_hi
        profile = leg._centre_profile(ctx, k_lo, k_hi)
        span = k_hi - k_lo
        grid = np.linspace(k_lo, k_hi, 17).tolist()
        for steps, screen, arb_sign in ((profile.crossing_steps, profile.crosses, leg.ev.g_sign),
                                        (profile.turn_steps, profile.turns, leg.ev.gk_sign)):
            around = [(max(k_lo, left - pad[0] * span), min(k_hi, right + pad[1] * span)) for left, right in zip(*steps)]
            assert all(screen(a, b) for a, b in around)
            for a, b in [*around, *itertools.combinations(grid, 2)]:
                if screen(a, b):
                    fired += 1
                    assert arb_sign(ctx, a, b) == 0, (a, b)
        corners = list(itertools.product(*zip(W.lo, W.hi)))
        for k in np.linspace(k_lo, k_hi, 65)[1:-1]:
            if not leg._one_sign_at(corners, float(k)):
                fired += 1
                assert leg.sign_at_k(ctx, float(k)) == 0, k
    assert fired, "no screen fired: nothing tested"


def test_floats_see_the_root_count_change_over_a_leg_box_spanning_two_poses_of_different_counts():
    """The other half of ``counts_change_over``'s contract: over the leg box spanned by the images of two
    poses of 3-RFR's X0 (its leg coordinate is one chord, so the box's corners are those images) where the
    float IK counts different roots, each root more than four k-grid steps from the others and from the
    range's ends, the predicate says "change".  (Failed once with the comparison inverted.)"""
    from pcr_certify.certify.data import Cell, LegBox
    from pcr_certify.certify.engine import MapSpec
    from pcr_certify.jobs import run_settings

    robot = reference_robot("RFR")
    root = Box(*zip(*robot.workspace))
    problem = MapSpec(robot, run_settings(root, tuple(w / 8 for w in root.widths)), root, None).build()
    for leg, certifier in zip(robot.legs, problem.legs):  # noqa: B007 (the leg found is used after the loop)
        lo, hi = leg.k_range
        step = (hi - lo) / 256
        seen = {}
        for pose in itertools.product(*(np.linspace(a, b, 9) for a, b in robot.workspace)):
            roots = leg_roots(leg, pose)
            gaps = np.diff([lo, *roots, hi])
            if np.all(gaps > 4 * step):
                seen.setdefault(len(roots), pose)
        if len(seen) > 1:
            break
    assert len(seen) > 1, "no leg with two root counts: nothing tested"
    (p, q) = list(seen.values())[:2]
    w = sorted(float(certifier.ev.fns.leg_coordinates(SCALAR, *pose, *leg.parameters())) for pose in (p, q))
    assert certifier.counts_change_over(LegBox((w[0],), (w[1],)), Cell(lo, hi, CellKind.UNRESOLVED))


@pytest.mark.parametrize("word", ["RFR", "FRR", "PRF", "RRF"])
@settings(max_examples=12, deadline=None)
@given(where=st.tuples(st.floats(0, 1), st.floats(0, 1), st.floats(0, 1)), part=st.tuples(st.floats(0, 1),
                                                                                          st.floats(0, 1)))
def test_a_root_count_at_a_pose_is_the_float_ik_count_and_the_kernel_proves_it(word, where, part):
    """``LegCertifier.count_at`` (its pieces first cut about the float turns of g, then halved where not
    proven) at a pose drawn in X0, over a curvature interval drawn in the range: its count is the number of
    float IK roots there, and the kernel, given only its cuts, proves the same count.  Poses where a float
    root lies within 1e-6 of the interval's ends, or two roots within 1e-6 of each other, are left out (the
    float count is not trusted there).  (Failed once with a first cut outside the interval.)"""
    from pcr_certify.certify.engine import MapSpec
    from pcr_certify.certify.interval import precision
    from pcr_certify.jobs import run_settings

    robot = reference_robot(word)
    root = Box(*zip(*robot.workspace))
    problem = MapSpec(robot, run_settings(root, tuple(w / 8 for w in root.widths)), root, None).build()
    pose = tuple(a + t * (b - a) for (a, b), t in zip(robot.workspace, where))
    for i, (leg, certifier) in enumerate(zip(robot.legs, problem.legs)):
        k_lo, k_hi = leg.k_range
        lo, hi = sorted(k_lo + t * (k_hi - k_lo) for t in part)
        if hi - lo < 1e-3:
            continue
        roots = leg_roots(leg, pose, (lo, hi))
        if np.any(np.diff(leg_roots(leg, pose)) < 1e-6) or any(min(r - lo, hi - r) < 1e-6 for r in roots):
            continue
        with precision(53):
            found = certifier.count_at(pose, lo, hi)
            assert found is not None
            assert found.count == len(roots)
            assert problem.kernel.count(i, pose, lo, hi, found.cuts) == len(roots)


def test_a_root_crossing_the_curvature_limit_inside_a_box_is_proven_a_limit_there_and_nowhere_else():
    """3-RFR with curvature limits [-12, 12] 1/m: on the segment from home to y = 0.02 m, leg 1's two roots
    (k and -k: its closure is even in k) leave the range together at one y (float IK, bisected to 1e-10 m).
    A finest box of 1e-5 m about that pose gets a ``limit`` cell for leg 1 at each end of the range, each
    with witnesses counting 0 and 1 roots, which the kernel proves; a box 1e-3 m short of it gets none.
    (Failed once with the float gate before the limit proof inverted.)"""
    from dataclasses import replace as replaced

    from pcr_certify.certify.engine import MapSpec
    from pcr_certify.certify.interval import precision
    from pcr_certify.certify.legs import WBox
    from pcr_certify.jobs import run_settings

    base = reference_robot("RFR")
    robot = base.with_legs([replaced(leg, curvature_limits=(-12.0, 12.0)) for leg in base.legs])
    leg = robot.legs[0]

    def count(y):
        return len(leg_roots(leg, (0.0, y, 0.0)))

    a, b = 0.0, 0.02
    assert count(a) != count(b)
    while b - a > 1e-10:
        m = 0.5 * (a + b)
        a, b = (m, b) if count(m) == count(a) else (a, m)
    root = Box(*zip(*robot.workspace))
    problem = MapSpec(robot, run_settings(root, tuple(w / 1024 for w in root.widths)), root, None).build()

    def cells(centre):
        box = box_about(centre, (1e-5, 1e-5, 1e-5))
        with precision(53):
            return problem._cells(0, WBox.of_box(box), None, True, box)

    limits = [c for c in cells((0.0, a, 0.0)) if c.kind == CellKind.LIMIT]
    assert [(c.lo, c.hi) for c in limits if c.lo == leg.k_range[0] or c.hi == leg.k_range[1]] == \
        [(c.lo, c.hi) for c in limits] and len(limits) == 2
    for c in limits:
        assert sorted(n.count for n in c.witness) == [0, 1] and problem.kernel.cell(0, c) is None
    assert not any(c.kind == CellKind.LIMIT for c in cells((0.0, a - 1e-3, 0.0)))



@pytest.mark.parametrize("word", ["PRF", "PFR"])
def test_stroke_limits_make_a_mode_unreachable_only_where_a_posture_leaves_them_and_the_checker_agrees(word):
    """3-PRF (and 3-PFR, whose det J ignores the postures) about home (+- 4 mm, +- 0.04 rad, eps a quarter of
    the box) with leg 1's slider limited to [0, 0.2] m and leg 2's to [-0.2, 0] m.  At home each leg's two
    postures have strokes +-0.0846 m (3-PFR: 0.092 and -0.075 m; float IK), so only modes (0, 1, *) can be
    reached.  Every ``unreachable`` mode has, at the leaf's centre and
    corners, a posture whose float stroke lies outside its limits; every ``regular`` one has all three inside,
    and every mode (0, 1, *) is regular; the checker accepts the map.  The strokes move over the box by
    about its size (a few mm), far less than their 75 mm distance to the limits, so the floats need no
    tolerance.  Verified against limits that leave leg 2's posture 1 outside ([-0.2, -0.1] m), the map is
    rejected, and so it is where an unreachable mode's stroke proof names another leg, or a hull that does
    not hold the root (the part of the posture cell below it, where the stroke is outside too).
    (Before engine 26 every mode (0, 1, *) and most others stayed undecided: the strokes were enclosed on
    the posture cells' hulls over their leg boxes, [-0.19, 0.05] m for 3-PRF's leg 2's posture 1; failed
    so for 3-PFR once on purpose without its cells over the box's own image.)"""
    from dataclasses import replace

    from pcr_certify.certify.data import StrokeProof
    from pcr_certify.jobs import certify_robot
    from pcr_certify.regions.verify import VerifyError, verify_document
    from pcr_certify.symbolic.postures import leg_postures

    def limited(limits):
        base = reference_robot(word)
        return base.with_stroke_limits({i: lim for i, lim in enumerate(limits) if lim is not None})

    robot = limited([(0.0, 0.2), (-0.2, 0.0), None])
    box = box_about(robot.home_pose, (0.004, 0.004, 0.04))
    m, _ = certify_robot(robot, box, tuple(w / 4 for w in box.widths))
    verify_document(m)
    seen = set()
    for leaf in m.leaves:
        opens = [open_cells(leg) for leg in leaf.legs]
        for pose in (leaf.box.centre, *leaf.box.corners()):
            postures = [leg_postures(leg, pose) for leg in robot.legs]
            for mode in leaf.modes:
                assert (mode.status == Status.REGULAR) == (tuple(mode.postures[:2]) == (0, 1)), mode
                if mode.status not in (Status.UNREACHABLE, Status.REGULAR):
                    continue
                seen.add(mode.status)
                inside = []
                for leg, cells, j, found in zip(robot.legs, opens, mode.postures, postures):
                    (p,) = [q for q in found if cells[j].lo <= q.kappa <= cells[j].hi]
                    lim = leg.stroke_limits
                    inside.append(lim is None or lim[0] <= p.stroke <= lim[1])
                assert all(inside) == (mode.status == Status.REGULAR), (leaf.box.path, mode.postures, inside)
    assert seen == {Status.UNREACHABLE, Status.REGULAR}
    with pytest.raises(VerifyError, match="stroke limits"):
        verify_document(replace(m, robot=limited([(0.0, 0.2), (-0.2, -0.1), None])))
    proven = [(lf, n) for lf in m.leaves for n, md in enumerate(lf.modes) if isinstance(md.proof, StrokeProof)]
    # 3-PFR's leg cells are made over the box's own image, and their hulls prove it (its sign proofs have none)
    assert bool(proven) == (word == "PRF")
    for lf, n in proven[:1]:
        md = lf.modes[n]
        cell = open_cells(lf.legs[md.proof.leg])[md.postures[md.proof.leg]]
        # another leg, and the part of the posture cell below the hull: a hull that does not hold the root
        for wrong in (replace(md.proof, leg=2), replace(md.proof, hull=(cell.lo, md.proof.hull[0]))):
            lf.modes[n] = replace(md, proof=wrong)
            with pytest.raises(VerifyError, match="outside its stroke limits"):
                verify_document(m)


def test_a_root_entering_at_the_closed_circle_where_dg_dk_vanishes_is_proven_a_limit_by_counts_of_one_and_none():
    """3-RFP as shipped (curvature limits +-2 pi / l): its links leave their bases along the prismatic axes, so
    at the closed circle dg/dk = 0 at every pose (floats: below 1e-12 of dg/dk's size at k l = pi) and no cell
    reaching the limit can be proven monotone there.  On a segment across x, leg 1's root count within
    [40, 2 pi / l] changes where g at the limit changes sign (float IK, bisected to 1e-10 m).  A finest box of
    1e-5 m about that pose gets a ``limit`` cell for leg 1 at the upper end, without a dg/dk sign, whose two
    witnesses count one root and none; the kernel proves the cell, the checker accepts its witnesses and
    rejects them when both are the same pose; and floats (the closure itself, not the engine) put g at the limit
    of opposite signs at the two witnesses, the fact the claim rests on.  A box 1e-3 m short of it gets no
    limit cell there.  (Failed with the limit proof asking for dg/dk's sign, as in engine 24, and with the
    checker's count test removed.)"""
    from dataclasses import replace as replaced

    from pcr_certify.certify.engine import MapSpec
    from pcr_certify.certify.interval import precision
    from pcr_certify.certify.legs import WBox
    from pcr_certify.jobs import run_settings
    from pcr_certify.regions.verify import Checker, Rejection

    robot = reference_robot("RFP")
    leg = robot.legs[0]
    k_lo, k_hi = leg.k_range
    closure = leg_function(leg.word, "closure_gradient")
    params = leg.parameters()
    y, phi = 0.005, 0.05
    assert abs(closure(SCALAR, 0.01, y, phi, k_hi, *params)[4]) < \
        1e-12 * abs(closure(SCALAR, 0.01, y, phi, 0.5 * k_hi, *params)[4])

    def count(x):
        return len(leg_roots(leg, (x, y, phi), (40.0, k_hi)))

    a, b = -0.02, 0.02
    assert count(a) % 2 != count(b) % 2
    while b - a > 1e-10:
        m = 0.5 * (a + b)
        a, b = (m, b) if count(m) % 2 == count(a) % 2 else (a, m)
    root = Box(*zip(*robot.workspace))
    problem = MapSpec(robot, run_settings(root, tuple(w / 1024 for w in root.widths)), root, None).build()

    def cells(centre):
        box = box_about(centre, (1e-5, 1e-5, 1e-5))
        with precision(53):
            return box, problem._cells(0, WBox.of_box(box), None, True, box)

    box, found = cells((a, y, phi))
    at_top = [c for c in found if c.kind == CellKind.LIMIT and c.hi == k_hi]
    assert len(at_top) == 1
    cell = at_top[0]
    assert cell.sign == 0 and sorted(n.count for n in cell.witness) == [0, 1]
    with precision(53):
        assert problem.kernel.cell(0, cell) is None
        assert all(problem.kernel.cell(0, replaced(cell, sign=s)) for s in (1, -1))   # not monotone, either way
        checker = Checker(robot, root)
        checker._witnesses(0, box, cell, "leaf", (0, 0))
        with pytest.raises(Rejection, match="do not prove"):
            checker._witnesses(0, box, replaced(cell, witness=(cell.witness[0],) * 2), "leaf", (0, 0))
    at_limit = [closure(SCALAR, *n.pose, k_hi, *params)[0] for n in cell.witness]
    assert at_limit[0] * at_limit[1] < 0
    assert not any(c.kind == CellKind.LIMIT and c.hi == k_hi for c in cells((a - 1e-3, y, phi))[1])


_cell_ends = st.integers(0, 8)


@settings(max_examples=200, deadline=None)
@given(proofs=st.lists(st.tuples(*(st.tuples(_cell_ends, st.integers(1, 3), st.sampled_from([-1, 1]))
                                   for _ in range(3))), min_size=1, max_size=12),
       mode=st.tuples(*(st.tuples(_cell_ends, st.integers(1, 3), st.sampled_from([-1, 1])) for _ in range(3))))
def test_the_index_of_an_ancestors_proofs_finds_the_first_proof_holding_a_modes_roots(proofs, mode):
    """``_RootIndex.first`` returns what trying every proof in turn with ``same_root`` on its three cells
    returns (the first such proof, or None), for posture cells on a small grid so that overlaps, shared
    ends and sign mismatches all occur.  (Failed once returning the last proof instead of the first.)"""
    from pcr_certify.certify.data import Cell, SignProof, same_root
    from pcr_certify.certify.engine import _RootIndex

    def cell(lo, width, s):
        return Cell(float(lo), float(lo + width), CellKind.POSTURE, sign=s)

    found = {}
    for n, legs in enumerate(proofs):
        cells = tuple(cell(*c) for c in legs)
        found[(n, cells)] = SignProof(str(n), cells, 1, (), 53)
    cells = [cell(*c) for c in mode]
    expected = next((p for p in found.values() if all(same_root(a, b) for a, b in zip(p.cells, cells))), None)
    assert _RootIndex(found.values()).first(cells) is expected


@settings(max_examples=300, deadline=None)
@given(ends=st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)).map(sorted),
       samples=st.sampled_from([2, 3, 5, 65, 257]))
@example(ends=(-0.1, 1e-17), samples=5)               # lo + (hi - lo) rounds to 0, not to hi
@example(ends=(0.0, 2.2250738585e-313), samples=65)   # a subnormal width: the step underflows
def test_the_k_grid_is_numpys_linspace_double_for_double(ends, samples):
    """The leg certifier's k grids (float steering) are built without ``np.linspace``'s overhead; they must be
    the very same doubles, so that the steering, and so the maps, are what they were with it."""
    from pcr_certify.certify.legs import _k_grid

    lo, hi = ends
    assert np.array_equal(_k_grid(lo, hi, samples), np.linspace(lo, hi, samples))


@settings(max_examples=100, deadline=None)
@given(a=st.floats(-10, 10), width=st.floats(0, 1), bits=st.sampled_from([30, 53, 106]))
def test_a_remembered_k_ball_holds_its_range_at_its_precision(a, width, bits):
    """``k_ball`` holds [k_lo, k_hi] (Arb's containment at the ends), is ``ball``'s value at the precision it is
    asked at, and another precision gets its own (a memo keyed without it would hand a 30-bit ball to a
    106-bit caller)."""
    from flint import arb
    from pcr_certify.certify.interval import ball, precision
    from pcr_certify.certify.kernel import k_ball

    b = a + width
    for p in (bits, 30 if bits != 30 else 106):
        with precision(p):
            K = k_ball(a, b)
            assert K.contains(arb(a)) and K.contains(arb(b))
            ref = ball(a, b)
            assert K.mid() == ref.mid() and K.rad() == ref.rad()


def test_balls_makes_every_output_of_the_generated_code_a_ball():
    """``_balls``: a tuple of balls comes back as it is; a constant (the generated code's 0 and 1) inside one, or a
    lone value, becomes a ball of the same value."""
    from flint import arb
    from pcr_certify.certify.kernel import _balls

    t = (arb(1), arb(2))
    assert _balls(t) is t
    mixed = _balls((arb("0.5"), 1, 0))
    assert all(type(v) is arb for v in mixed) and [float(v.mid()) for v in mixed] == [0.5, 1.0, 0.0]
    assert _balls(3)[0] == arb(3) and type(_balls(arb(2))[0]) is arb and len(_balls(arb(2))) == 1


@pytest.mark.parametrize("word", ["RFR", "RRF", "RFP", "RPF", "PFR", "PRF", "FRR", "FRP", "FPR"])
@settings(max_examples=25, deadline=None)
@given(data=st.data(), half=st.tuples(st.floats(1e-6, 0.05), st.floats(1e-6, 0.05), st.floats(1e-5, 0.8)),
       flat=st.tuples(st.booleans(), st.booleans(), st.booleans()))
def test_a_leg_image_over_a_box_holds_the_leg_coordinates_at_every_pose_of_it(word, data, half, flat):
    """f(x) in F(X) for each leg's coordinates w over a pose box (``LegEnclosures.image``: the natural extension,
    the mean value form and the second-order Taylor form met): the box's corners and 24 poses drawn in it have
    w (Arb at the exact pose, ``image_at``, a ball about 1e-19 wide) overlapping the box's image.  Random robots
    (tests.strategies) and boxes about their poses, phi up to 0.8 rad either side; some of zero width along an
    axis."""
    from pcr_certify.certify.kernel import LegEnclosures

    from tests.strategies import cases

    case = data.draw(cases(word))
    h = tuple(0.0 if f else w for f, w in zip(flat, half))
    box = Box(tuple(c - w for c, w in zip(case.pose, h)), tuple(c + w for c, w in zip(case.pose, h)))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    poses = [tuple(c) for c in itertools.product(*zip(box.lo, box.hi))] + sample(box, 24, rng)
    for leg in case.robot.legs:
        enc = LegEnclosures(leg)
        image = enc.image(box.lo, box.hi)
        for pose in poses:
            at = enc.image_at(pose)
            assert all(W.overlaps(w) for W, w in zip(image, at)), (pose, image, at)


@pytest.mark.parametrize("word", ["RRF", "FRR", "PRF", "RPF"])
@settings(max_examples=15, deadline=None)
@given(data=st.data(), half=st.tuples(st.floats(1e-6, 0.02), st.floats(1e-6, 0.02), st.floats(1e-5, 0.3)),
       k_range=st.tuples(st.floats(-60.0, 60.0), st.floats(0.0, 20.0)), parts=st.sampled_from([1, 2, 3, 4, 7]))
def test_the_closure_gradient_and_hessian_by_parts_of_k_hold_them_at_every_point_of_the_box(word, data, half,
                                                                                           k_range, parts):
    """f(x) in F(X) for ``LegEnclosures.jet_over_k_parts`` (what det J along the postures is built on): g, its
    gradient and Hessian (the jet, one generated pass) over a pose box X times [T0, T1], as the union of the
    natural extensions over ``parts`` parts of [T0, T1], overlap the gradient and the Hessian evaluated on their
    own in Arb at 120 bits (balls about 1e-36 wide) at the box's corners and 6 poses drawn in it, each at T0, T1,
    the cuts between parts and 3 curvatures drawn in [T0, T1].
    Random robots (tests.strategies); T0 in [-60, 60] and T1 up to 20 above it, so |k| l reaches past 2 pi (g is
    entire in k, and the enclosures must hold wherever they are asked).  Every entry must be finite: a nan
    would overlap anything."""
    from flint import arb
    from pcr_certify.certify.interval import precision
    from pcr_certify.certify.kernel import LegEnclosures, box_balls

    from tests.strategies import cases

    case = data.draw(cases(word))
    box = Box(tuple(c - w for c, w in zip(case.pose, half)), tuple(c + w for c, w in zip(case.pose, half)))
    T = (k_range[0], k_range[0] + k_range[1])
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    poses = [tuple(c) for c in itertools.product(*zip(box.lo, box.hi))] + sample(box, 6, rng)
    ks = [T[0], T[1], *(T[0] + (T[1] - T[0]) * (j / parts) for j in range(1, parts)),
          *rng.uniform(T[0], T[1], 3)]
    for leg in case.robot.legs:
        enc = LegEnclosures(leg)
        with precision(53):
            X = box_balls(box.lo, box.hi)[0]
            jet = enc.jet_over_k_parts(X, T, parts)
            assert len(jet) == 15 and all(v.is_finite() for v in jet), jet
        with precision(120):
            for pose in poses:
                for k in ks:
                    at = (*(arb(v) for v in pose), arb(float(k)))
                    g, h = enc.gradient(*at), enc.hessian(*at)
                    assert all(a.overlaps(b) for a, b in zip(jet, (*g, *h))), (pose, k, jet, g, h)


@pytest.mark.parametrize("word, fraction", [("RPF", 1 / 8), ("FRR", 1 / 8)])
def test_det_j_floats_come_first_only_where_they_ruled_out_the_same_roots_above(monkeypatch, word, fraction):
    """The floats only steer det J's claims: they rule a claim out before any enclosure is tried (a sign
    change, or too little clearance).  A claim tries its box's own enclosure first, and makes the floats only
    where that does not hold, unless the floats ruled out a claim with the same roots in the nearest ancestor
    that had new claims (``State.ruled_out``), or no ancestor had any.

    Watched from outside on the examples' whole maps (every box examined in this process): the cells of each
    claim, which of the floats and the enclosure over the box it made first, and whether the floats ruled it
    out (they were made last: no enclosure was tried or looked at after them).  From those logs alone, with
    ``same_root``: each claim's order is the one its ancestors' claims call for.  On 3-FRR at eps 1/8 the
    floats rule claims out, and both orders are exercised.  On 3-RPF, where det J is far from 0 and the
    floats rule out nothing, the map is the one floats-first makes, with fewer float evaluations.
    """
    from pcr_certify.certify import engine
    from pcr_certify.certify.data import same_root
    from pcr_certify.jobs import certify_robot

    robot = reference_robot(word)
    box = Box(*zip(*robot.workspace))
    eps = tuple(w * fraction for w in box.widths)
    det_claim, floats, det_on = engine.ModeProblem._det_claim, engine.ModeProblem._float_dets, engine.ModeProblem._det_on
    bounded = engine._bounded

    def run(spied: bool):
        claims, log = {}, []

        def spy_claim(self, idx, cells, box, *args):
            log.clear()
            result = det_claim(self, idx, cells, box, *args)
            claims.setdefault(box.path, []).append((tuple(cells), tuple(log)))
            return result

        def spy_floats(self, *args):
            log.append("floats")
            return floats(self, *args)

        def spy_det_on(self, cells, sub, work, within=None, inherit=False):
            if inherit:             # the enclosure over the box itself (covers' pieces pass ``within``)
                log.append("enclosure")
            return det_on(self, cells, sub, work, within, inherit)

        def spy_bounded(D, grad):   # an enclosure that did not hold is looked at: the floats let it through
            log.append("looked at")
            return bounded(D, grad)

        with monkeypatch.context() as m:
            if spied:
                for name, f in [("_det_claim", spy_claim), ("_float_dets", spy_floats), ("_det_on", spy_det_on)]:
                    m.setattr(engine.ModeProblem, name, f)
                m.setattr(engine, "_bounded", spy_bounded)
            else:
                m.setattr(engine._BoxWork, "enclosure_first", lambda self, cells: False)
                m.setattr(engine.ModeProblem, "_float_dets", spy_floats)
            leaves = certify_robot(robot, box, eps)[0].leaves
        return claims, log, leaves

    claims, _, leaves = run(spied=True)
    ruled = {path: [cells for cells, made in got if made[-1] == "floats"] for path, got in claims.items()}

    def enclosure_first(path, cells):
        above = path[:-1]
        while above and above not in claims:
            above = above[:-1]
        return above in claims and not any(all(map(same_root, r, cells)) for r in ruled[above])

    orders = set()
    for path, got in claims.items():
        for cells, made in got:
            first = enclosure_first(path, cells)
            assert made[0] == ("enclosure" if first else "floats"), (path, cells, made)
            orders.add(first)
    assert sum(len(got) for got in claims.values()) > 100
    if word == "FRR":
        assert orders == {True, False} and any(ruled.values())
    else:
        assert True in orders and not any(ruled.values())
        made_floats = sum("floats" in made for got in claims.values() for _, made in got)
        _, old_floats, old_leaves = run(spied=False)
        assert made_floats < len(old_floats)
        assert [(lf.box.path, [(r.postures, r.status, r.sign) for r in lf.modes]) for lf in leaves] == \
            [(lf.box.path, [(r.postures, r.status, r.sign) for r in lf.modes]) for lf in old_leaves]
