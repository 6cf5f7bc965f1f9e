"""Checkpoints of a running certification: partial maps, so reading one can never run code.

A checkpoint is a ``pcr-region-map/2`` map like any other, written
atomically beside the map as ``MAP.checkpoint``, whose head's ``partial``
says how far the run got: the bisection paths of the frontier of subtrees
the search was cut into, and which of them are finished (with the boxes
each took).  Its leaves are those of the finished subtrees (and those met
while cutting the frontier), so ``verify`` checks them like any map's, only
not the tiling.  ``--resume`` reads it back as data, checks that it belongs
to the same robot, box and settings, cuts the same frontier again and
searches only the subtrees still pending: the finished map is the same as
an uninterrupted run's.
"""

from __future__ import annotations

from pathlib import Path

from .mapfile import MapError, RegionMap, load_map, robot_document, write_map

__all__ = ["CheckpointError", "checkpoint_path", "save_checkpoint", "load_checkpoint"]


class CheckpointError(ValueError):
    """A checkpoint that cannot be resumed, said in one line."""


def checkpoint_path(map_path) -> Path:
    return Path(f"{map_path}.checkpoint")


def save_checkpoint(path, partial_map: RegionMap) -> None:
    write_map(path, partial_map)


def load_checkpoint(path, robot, settings, root, engine_version: str
                    ) -> tuple[list[str], dict[int, tuple[list, int]], list] | None:
    """(frontier paths, {subtree index: (its leaves, boxes)}, leaves met cutting the frontier), or None if none.

    Raises CheckpointError if the file is damaged or belongs to another run, or was written by an
    engine version other than ``engine_version``, whose leaves a fresh run would not repeat.
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        m = load_map(path)
    except MapError as exc:
        raise CheckpointError(f"{exc} (a damaged checkpoint: delete it to start afresh)") from None
    if m.partial is None:
        raise CheckpointError(f"{path}: partial: expected a checkpoint (a partial map), got a finished map")
    for key, mine, theirs in (("robot", robot_document(robot), robot_document(m.robot)),
                              ("X0", (root.lo, root.hi), (m.root.lo, m.root.hi)),
                              ("settings", _normal(settings.as_json()), _normal(m.settings))):
        if mine != theirs:
            raise CheckpointError(f"{path}: {key}: expected the same {key} as this run (the checkpoint belongs to "
                                  "another run)")
    written_by = m.engine.get("engine")
    if written_by != engine_version:
        raise CheckpointError(f"{path}: engine.engine: expected engine version {engine_version!r}, the version of "
                              f"this run (the checkpoint's is {written_by!r}: delete it to start afresh)")
    frontier = list(m.partial["frontier"])
    done = {int(i): int(boxes) for i, boxes in m.partial["done"]}
    grouped: dict[int, list] = {i: [] for i in done}
    loose = []
    for leaf in m.leaves:
        owner = next((i for i in done if leaf.box.path.startswith(frontier[i])), None)
        (grouped[owner] if owner is not None else loose).append(leaf)
    return frontier, {i: (grouped[i], done[i]) for i in done}, loose


def _normal(settings: dict) -> dict:
    """Settings as they read back from JSON (lists, floats), for comparison."""
    out = dict(settings)
    out["eps"] = [float(v) for v in out["eps"]]
    if out.get("postures") is not None:
        out["postures"] = sorted(list(p) for p in out["postures"])
    return out
