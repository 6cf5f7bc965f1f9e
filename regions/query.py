"""Point queries on a region map: which leaf holds a pose, and what it says."""

from __future__ import annotations

from pcr_certify.certify.data import Status, open_cells

__all__ = ["leaf_among", "leaf_summary", "describe"]


def leaf_among(leaves, pose):
    """The first leaf (of any iterable, e.g. ``regions.mapfile.stream_map``'s) whose closed box holds the pose."""
    for leaf in leaves:
        if leaf.box.contains(pose):
            return leaf
    return None


def leaf_summary(leaf) -> dict:
    """A leaf as plain data: its box, each leg's open cells and each mode's status (the --json answer)."""
    return {"path": leaf.box.path, "box": [[lo, hi] for lo, hi in zip(leaf.box.lo, leaf.box.hi)],
            "legs": [[{"kind": str(c.kind), "kappa": [c.lo, c.hi], "sign": c.sign} for c in open_cells(cells)]
                     for cells in leaf.legs],
            "modes": [{"postures": None if m.postures is None else list(m.postures), "status": str(m.status),
                       **({"sign": m.sign} if m.status == Status.REGULAR else {})} for m in leaf.modes]}


def describe(leaf) -> str:
    """A leaf, in words."""
    b = leaf.box
    lines = [f"leaf {b.path or '(root)'}: x [{b.lo[0]}, {b.hi[0]}], y [{b.lo[1]}, {b.hi[1]}], "
             f"phi [{b.lo[2]}, {b.hi[2]}]"]
    for i, cells in enumerate(leaf.legs, start=1):
        text = ", ".join(f"[{j}] {c.kind} kappa in [{c.lo:.6g}, {c.hi:.6g}]" for j, c in enumerate(open_cells(cells)))
        lines.append(f"  leg {i}: {text or 'no posture (unreachable)'}")
    if not leaf.modes:
        lines.append("  no working mode: some leg closes nowhere in this box")
    for m in leaf.modes:
        extra = f" (det J {'+' if m.sign > 0 else '-'})" if m.status == Status.REGULAR else ""
        lines.append(f"  mode {'every' if m.postures is None else list(m.postures)}: {m.status}{extra}")
    return "\n".join(lines)



