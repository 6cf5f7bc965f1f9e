"""Boxes of poses (x, y, phi) with exact double bounds, bisected into a tree.

A box remembers the path of bisections that made it from the root box
``X0`` (one letter per split: ``a``/``A`` for the lower/upper half in x,
``b``/``B`` in y, ``c``/``C`` in phi), so a map's leaves can be checked to
tile ``X0`` exactly, and every bound to be the one its path implies.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from .interval import ball, midpoint

AXES = ("x", "y", "phi")
_LOW, _HIGH = "abc", "ABC"


@dataclass(frozen=True)
class Box:
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    path: str = ""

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

    def split(self, axis: int) -> tuple["Box", "Box"]:
        m = midpoint(self.lo[axis], self.hi[axis])
        lo_hi = list(self.hi)
        lo_hi[axis] = m
        hi_lo = list(self.lo)
        hi_lo[axis] = m
        return (Box(self.lo, tuple(lo_hi), self.path + _LOW[axis]),
                Box(tuple(hi_lo), self.hi, self.path + _HIGH[axis]))


def box_from_path(root: Box, path: str) -> Box:
    """Replay a bisection path from the root box."""
    box = root
    for step in path:
        if step in _LOW:
            box = box.split(_LOW.index(step))[0]
        elif step in _HIGH:
            box = box.split(_HIGH.index(step))[1]
        else:
            raise ValueError(f"bad path letter {step!r}")
    return box
