"""Checkpoints of a running certification: what is done survives an interruption.

A checkpoint is the ``certify.distribute.Work`` of the run (the subtrees,
the leaves of those finished), pickled and written atomically beside the
map as ``MAP.checkpoint``.  ``--resume`` reads it back and searches only the
subtrees still pending; since subtrees are independent the finished map is
the same as an uninterrupted run's.  A checkpoint is only ever a cache of
work: it is re-checked against the run's robot, box and settings before
use, and the map made from it is verified like any other.  (Pickle runs
code on load: resume only checkpoints you wrote yourself.)
"""

from __future__ import annotations

import pickle
from pathlib import Path

from .mapfile import atomic_write

FORMAT = "pcr-certify-checkpoint/1"


class CheckpointError(ValueError):
    """A checkpoint that cannot be resumed, said in one line."""


def checkpoint_path(map_path) -> Path:
    return Path(f"{map_path}.checkpoint")


def save_checkpoint(path, work) -> None:
    atomic_write(Path(path), lambda fh: pickle.dump({"format": FORMAT, "work": work}, fh,
                                                     protocol=pickle.HIGHEST_PROTOCOL))


def load_checkpoint(path, robot, settings, root):
    """The saved work, if it belongs to this very run (same robot, box and settings); None if none."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            data = pickle.load(fh)
    except FileNotFoundError:
        return None       # nothing saved yet: the run starts from the beginning
    except Exception as exc:   # a truncated or foreign file: whatever unpickling raised
        raise CheckpointError(f"{path}: (file): expected a {FORMAT} file ({type(exc).__name__})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path}: format: expected {FORMAT}")
    work = data["work"]
    for key, mine, theirs in (("robot", robot, work.robot), ("box", root, work.root),
                              ("settings", settings, work.settings)):
        if mine != theirs:
            raise CheckpointError(f"{path}: {key}: expected the same {key} as this run (the checkpoint "
                                  "belongs to another run)")
    return work
