"""Small shared helpers for the tests."""

from __future__ import annotations

import functools
from pathlib import Path

from pcr_certify.certify.box import Box
from pcr_certify.regions.robot_file import load_robot

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def reference_robot(word: str):
    """The shipped reference robot of design 3-<word>."""
    return load_robot(EXAMPLES / f"3-{word}.toml")


def box_about(centre, half) -> Box:
    return Box(tuple(c - h for c, h in zip(centre, half)), tuple(c + h for c, h in zip(centre, half)))


@functools.lru_cache(maxsize=None)
def certified(word: str, half: tuple, fraction: float, **options):
    """The map (in memory) of the reference robot over home +- half at eps = fraction of the box per axis."""
    from pcr_certify.jobs import certify_robot

    robot = reference_robot(word)
    box = box_about(robot.home_pose, half)
    m, _ = certify_robot(robot, box, tuple(w * fraction for w in box.widths), **options)
    return m
