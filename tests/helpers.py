"""Small shared helpers for the tests."""

from __future__ import annotations

from pathlib import Path

from pcr_certify.regions.robot_file import load_robot

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def reference_robot(word: str):
    """The shipped reference robot of design 3-<word>."""
    return load_robot(EXAMPLES / f"3-{word}.toml")
