"""certify/box.py (bisection replay, exact volume sums) and the home search's tree of boxes, each against its plain definition."""

from __future__ import annotations

from fractions import Fraction

from hypothesis import given, settings
from hypothesis import strategies as st
from pcr_certify.certify.box import SPLIT_RATIO, Box, VolumeSums, box_from_path, dyadic_volume, total_volume
from pcr_certify.certify.homesearch import _share_face, _Tree

ROOT = Box((-0.03, -0.03, -0.3), (0.03, 0.03, 0.3))
OTHER = Box((-0.12, -0.1, -1.5707963267948966), (0.12, 0.1, 1.5707963267948966))

paths = st.text(alphabet="abcABC", max_size=40)
finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False, allow_subnormal=True)


@st.composite
def boxes(draw):
    lo, hi = [], []
    for _ in range(3):
        a, b = sorted((draw(finite), draw(finite)))
        lo.append(a)
        hi.append(b)
    return Box(tuple(lo), tuple(hi))


def naive_replay(root: Box, path: str, ratio: float = SPLIT_RATIO) -> Box:
    """The definition: one split per letter from the root."""
    box = root
    for step in path:
        axis = "abc".index(step.lower())
        box = box.split(axis, ratio)[0 if step.islower() else 1]
    return box


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([ROOT, OTHER]), paths, st.sampled_from([SPLIT_RATIO, 0.5])), max_size=12))
def test_replay_from_the_last_common_prefix_is_the_replay_from_the_root(calls):
    """Paths in any order, across two roots and two ratios: the cached replay equals one split per letter."""
    for root, path, ratio in calls:
        assert box_from_path(root, path, ratio) == naive_replay(root, path, ratio)


def test_a_bad_letter_is_refused_and_does_not_spoil_the_next_replay():
    box_from_path(ROOT, "abcA")
    try:
        box_from_path(ROOT, "abx")
    except ValueError as exc:
        assert "'x'" in str(exc)
    else:
        raise AssertionError("a path with the letter x was replayed")
    assert box_from_path(ROOT, "abC") == naive_replay(ROOT, "abC")


@settings(max_examples=200, deadline=None)
@given(boxes())
def test_dyadic_volume_is_the_exact_volume(box):
    n, e = dyadic_volume(box)
    assert Fraction(n, 2**e) == box.volume()


@settings(max_examples=60, deadline=None)
@given(st.lists(boxes(), max_size=20))
def test_total_volume_is_the_exact_sum(bs):
    assert total_volume(bs) == sum((b.volume() for b in bs), Fraction(0))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from("abc"), boxes(), st.integers(1, 4)), max_size=20))
def test_volume_sums_per_key_are_the_exact_sums(items):
    """Keys added in any order, volumes of any exponent, with multiplicities: each key's exact sum."""
    sums = VolumeSums()
    for key, box, times in items:
        sums.add(key, *dyadic_volume(box), times)
    over = Fraction(3, 7)
    for key in {k for k, _, _ in items}:
        want = sum((b.volume() * t for k, b, t in items if k == key), Fraction(0)) / over
        assert sums.fraction(key, over) == want


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 2)), min_size=1, max_size=60))
def test_the_home_search_tree_finds_exactly_the_face_neighbours(cuts):
    """Tiles of a random bisection tree: the descent finds what a scan of every tile finds."""

    tree = _Tree(ROOT)
    tiles = {"": ROOT}
    for pick, axis in cuts:
        path = sorted(tiles)[pick % len(tiles)]
        for child in tiles.pop(path).split(axis):
            tiles[child.path] = child
            tree.add(child)
    for path, box in tiles.items():
        brute = {p for p, b in tiles.items() if p != path and _share_face(b, box)}
        assert tree.neighbours(box, tiles) == brute


def test_share_face_is_a_face_of_positive_area():
    a = Box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))

    assert _share_face(a, Box((1.0, 0.5, 0.5), (2.0, 2.0, 2.0)))
    assert not _share_face(a, Box((1.0, 1.0, 0.0), (2.0, 2.0, 1.0)))       # an edge only
    assert not _share_face(a, Box((1.5, 0.0, 0.0), (2.0, 1.0, 1.0)))       # apart
