"""What holds at one exact pose: free functions over a robot (Arb proofs, or floats that only steer).

The analyses (zones, aspects, paths) ask these questions of single poses
picked by floats: det J's proven sign on given posture cells, the proven
number of a leg's roots in a curvature interval, and the same in floats.
"""

from __future__ import annotations

from functools import lru_cache

from pcr_certify.symbolic._generated import det3
from pcr_certify.symbolic.numeric import SCALAR
from pcr_certify.symbolic.robot import Robot

from .box import SPLIT_RATIO, Box
from .data import Cell, CellKind, PointProof, RootCount
from .interval import precision
from .kernel import Kernel
from .legs import LegCertifier

__all__ = ["det_sign_at", "det_point_proof", "point_proof", "float_det_at", "root_count_at", "roots_at"]


@lru_cache(maxsize=16)
def _kernel(robot: Robot) -> tuple[Kernel, tuple[LegCertifier, ...]]:
    kernel = Kernel(robot, Box((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), SPLIT_RATIO)
    return kernel, tuple(LegCertifier(leg, enc=enc) for leg, enc in zip(robot.legs, kernel.legs))


def _legs(robot: Robot):
    kernel, certifiers = _kernel(robot)
    return tuple(zip(certifiers, kernel.legs))


def roots_at(robot: Robot, cells, pose, bits: int = 53) -> tuple[tuple[float, float], ...]:
    """Each posture cell's root at the pose, in a tight interval whose ends have opposite proven signs."""
    with precision(bits):
        return tuple(_legs(robot)[i][0].root_at(pose, c) for i, c in enumerate(cells))


def det_point_proof(robot: Robot, cells, pose, bits: int = 53) -> PointProof | None:
    """det J's proven sign at one exact pose on the roots of the three posture cells, with the root
    enclosures the proof used (what ``certify.kernel.Kernel.point_det_sign`` re-checks); None if not proven.

    For designs whose det J ignores the postures, the cells may be anything (they are not used).
    """
    kernel, certifiers = _kernel(robot)
    pose = tuple(pose)
    with precision(bits):
        if kernel.pose_only:
            s = kernel.point_det_sign(pose)
            return PointProof(pose, s) if s else None
        if any(c is None or c.kind != CellKind.POSTURE for c in cells):
            return None
        return point_proof(kernel, certifiers, cells, pose)


def point_proof(kernel: Kernel, certifiers, cells, pose) -> PointProof | None:
    """det J's sign at the pose along three posture cells, proven by the kernel on the root
    enclosures the leg certifiers find there (at the current precision); None if not proven."""
    roots = tuple(leg.root_at(pose, c) for leg, c in zip(certifiers, cells))
    s = kernel.point_det_sign(pose, cells, roots)
    return PointProof(tuple(pose), s, roots) if s else None


def det_sign_at(robot: Robot, cells, pose, bits: int = 53) -> int:
    """det J's proven sign at one exact pose on the roots of the three posture cells (0: not proven)."""
    proof = det_point_proof(robot, cells, pose, bits)
    return 0 if proof is None else proof.sign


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
