"""Boxes of poses (x, y, phi) with exact double bounds, bisected into a tree.

A box remembers the path of bisections that made it from the root box
``X0`` (one letter per split: ``a``/``A`` for the lower/upper part in x,
``b``/``B`` in y, ``c``/``C`` in phi), so a map's leaves can be checked to
tile ``X0`` exactly, and every bound to be the one its path implies.

A box is cut at ``lo + r (hi - lo)`` with ``r = SPLIT_RATIO``, a little off
the middle: symmetric robots have singular sets on round values (phi = 0,
x = 0), and a cut exactly there would leave the singular plane on the face of
two boxes, neither of which could then be proven regular.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from fractions import Fraction

from .interval import ball, midpoint

AXES = ("x", "y", "phi")
_LOW, _HIGH = "abc", "ABC"
SPLIT_RATIO = 127 / 256   # exact in binary


@dataclass(frozen=True)
class Box:
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    path: str = ""
    cuts: tuple[int, int, int] = (0, 0, 0)   # how many times the root was cut along each axis

    def width(self, axis: int) -> float:
        return self.hi[axis] - self.lo[axis]

    @property
    def widths(self) -> tuple[float, float, float]:
        return tuple(h - l for l, h in zip(self.lo, self.hi))

    @property
    def centre(self) -> tuple[float, float, float]:
        return tuple(midpoint(l, h) for l, h in zip(self.lo, self.hi))

    def volume(self) -> Fraction:
        """Exact volume (the bounds are dyadic rationals)."""
        v = Fraction(1)
        for l, h in zip(self.lo, self.hi):
            v *= Fraction(h) - Fraction(l)
        return v

    def balls(self):
        """The box as three Arb balls containing its exact bounds."""
        return tuple(ball(l, h) for l, h in zip(self.lo, self.hi))

    def corners(self):
        for i in range(8):
            yield tuple(self.hi[a] if i >> a & 1 else self.lo[a] for a in range(3))

    def contains(self, pose) -> bool:
        return all(l <= p <= h for l, p, h in zip(self.lo, pose, self.hi))

    def depth(self, axis: int) -> int:
        """How many times the root box was cut along this axis to make this box."""
        return self.cuts[axis]

    def split(self, axis: int, ratio: float = SPLIT_RATIO) -> tuple["Box", "Box"]:
        lo, hi = self.lo[axis], self.hi[axis]
        m = lo + ratio * (hi - lo)
        if not lo < m < hi:
            m = midpoint(lo, hi)
        lo_hi = list(self.hi)
        lo_hi[axis] = m
        hi_lo = list(self.lo)
        hi_lo[axis] = m
        cuts = tuple(c + (a == axis) for a, c in enumerate(self.cuts))
        return (Box(self.lo, tuple(lo_hi), self.path + _LOW[axis], cuts),
                Box(tuple(hi_lo), self.hi, self.path + _HIGH[axis], cuts))


def _dyadic(x: float) -> tuple[int, int]:
    """x = n / 2^e exactly (a double is a dyadic rational)."""
    n, d = x.as_integer_ratio()
    return n, d.bit_length() - 1


def dyadic_volume(box) -> tuple[int, int]:
    """A box's exact volume as n / 2^e."""
    n, e = 1, 0
    for lo, hi in zip(box.lo, box.hi):
        (a, ea), (b, eb) = _dyadic(lo), _dyadic(hi)
        w = max(ea, eb)
        n *= (b << (w - eb)) - (a << (w - ea))
        e += w
    return n, e


class VolumeSums:
    """Exact sums of dyadic volumes, kept as integers over one power of two (Fractions cost a gcd an add)."""

    def __init__(self):
        self.e = 0
        self.sums: dict = defaultdict(int)

    def add(self, key, n: int, e: int, times: int = 1) -> None:
        if e > self.e:
            shift = e - self.e
            for k in self.sums:
                self.sums[k] <<= shift
            self.e = e
        self.sums[key] += (n << (self.e - e)) * times

    def fraction(self, key, over: Fraction) -> Fraction:
        return Fraction(self.sums[key], 1 << self.e) / over


def total_volume(boxes) -> Fraction:
    """The exact sum of the boxes' volumes."""
    sums = VolumeSums()
    for box in boxes:
        sums.add(None, *dyadic_volume(box))
    return sums.fraction(None, Fraction(1))


def depths_for(root: Box, eps) -> tuple[int, int, int]:
    """Cuts per axis to reach resolution eps: the least d with width / 2^d <= eps.

    Cuts are not exactly halves, so a box after d cuts is at most
    (2 (1 - SPLIT_RATIO))^d = (129/128)^d times width / 2^d wide: within a few
    per cent of eps for the depths used.
    """
    out = []
    for lo, hi, e in zip(root.lo, root.hi, eps):
        d, w = 0, hi - lo
        while w > e * (1 + 1e-9):
            w /= 2
            d += 1
        out.append(d)
    return tuple(out)


def box_from_path(root: Box, path: str, ratio: float = SPLIT_RATIO) -> Box:
    """Replay a bisection path from the root box."""
    return _REPLAY.box(root, path, ratio)


class _Replay:
    """The boxes along the last path replayed, so that the next one starts from their common prefix.

    Maps list their leaves in tree order, where consecutive paths share most of
    their letters: reading a map's boxes costs about one split a leaf instead of
    one per letter of its path.
    """

    def __init__(self):
        self.key = None
        self.path = ""
        self.boxes: list[Box] = []

    def box(self, root: Box, path: str, ratio: float) -> Box:
        if self.key != (root, ratio):
            self.key, self.path, self.boxes = (root, ratio), "", [root]
        n = 0
        for a, b in zip(self.path, path):
            if a != b:
                break
            n += 1
        boxes = self.boxes[:n + 1]
        for step in path[n:]:
            if step in _LOW:
                boxes.append(boxes[-1].split(_LOW.index(step), ratio)[0])
            elif step in _HIGH:
                boxes.append(boxes[-1].split(_HIGH.index(step), ratio)[1])
            else:
                raise ValueError(f"bad path letter {step!r}")
        self.path, self.boxes = path, boxes
        return boxes[-1]


_REPLAY = _Replay()
