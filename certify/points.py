"""What holds at one exact pose: free functions over a robot (Arb proofs, or floats that only steer).

The analyses (zones, aspects, paths) ask these questions of single poses
picked by floats: det J's proven sign on given posture cells, the proven
number of a leg's roots in a curvature interval, and the same in floats.
"""

from __future__ import annotations

from functools import lru_cache

from flint import arb
from pcr_certify.symbolic._generated import det3
from pcr_certify.symbolic.numeric import SCALAR
from pcr_certify.symbolic.robot import Robot

from .data import Cell, CellKind, RootCount
from .enclosure import LegEnclosures
from .interval import ARB, ball, precision, sign
from .legs import LegCertifier

__all__ = ["det_sign_at", "float_det_at", "root_count_at", "roots_at"]


@lru_cache(maxsize=16)
def _legs(robot: Robot) -> tuple[tuple[LegCertifier, LegEnclosures], ...]:
    return tuple((LegCertifier(leg), LegEnclosures(leg)) for leg in robot.legs)


def roots_at(robot: Robot, cells, pose, bits: int = 53) -> tuple[tuple[float, float], ...]:
    """Each posture cell's root at the pose, in a tight interval whose ends have opposite proven signs."""
    with precision(bits):
        return tuple(_legs(robot)[i][0].root_at(pose, c) for i, c in enumerate(cells))


def det_sign_at(robot: Robot, cells, pose, bits: int = 53) -> int:
    """det J's proven sign at one exact pose on the roots of the three posture cells (0: not proven).

    For designs whose det J ignores the postures, the cells may be anything (they are not used).
    """
    with precision(bits):
        P = tuple(arb(v) for v in pose)
        rows = []
        for (certifier, enc), c in zip(_legs(robot), cells):
            if c is not None and c.kind == CellKind.POSTURE:
                k = ball(*certifier.root_at(pose, c))
            else:
                k = arb(0)
            g = enc.gradient(*P, k)
            rows += [enc.factor * g[1 + j] for j in range(3)]
        return sign(det3(ARB, *rows))


def float_det_at(robot: Robot, cells, pose) -> float:
    """The same in floats (steering only)."""
    rows = []
    for (certifier, _), c in zip(_legs(robot), cells):
        if c is not None and c.kind == CellKind.POSTURE:
            lo, hi = c.tight or (c.lo, c.hi)
            k = certifier.float_root(pose, lo, hi)
        else:
            k = 0.0
        rows += certifier.float_row(pose, k)
    return float(det3(SCALAR, *rows))


def root_count_at(robot: Robot, leg: int, cell: Cell, pose, bits: int = 53) -> RootCount | None:
    """The proven number of leg ``leg``'s roots in the cell's curvature range at the pose (None: not settled)."""
    with precision(bits):
        return _legs(robot)[leg][0].count_at(pose, cell.lo, cell.hi)
