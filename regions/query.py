"""Point queries on a region map: which leaf holds a pose, and what it says."""

from __future__ import annotations

from .mapfile import MapError, box_bounds, leaf_from_json


def leaf_at(doc: dict, pose, path="<map>") -> dict | None:
    """The (first) leaf whose closed box holds the pose, as stored in the map; None outside X0.

    The leaf returned is well formed (MapError otherwise), so :func:`describe` can print it.
    """
    leaves = doc.get("leaves") if isinstance(doc, dict) else None
    if not isinstance(leaves, list):
        raise MapError(path, "leaves", "a list")
    return leaf_among(leaves, pose, path)


def leaf_among(leaves, pose, path="<map>") -> dict | None:
    """The same over any iterable of leaf objects (``regions.mapfile.stream_map`` streams them)."""
    for n, leaf in enumerate(leaves):
        if not isinstance(leaf, dict):
            raise MapError(path, f"leaves[{n}]", "a leaf (a JSON object)")
        lo, hi = box_bounds(leaf.get("box"), path, f"leaves[{n}].box")
        if all(a <= p <= b for a, p, b in zip(lo, pose, hi)):
            leaf_from_json(leaf, path, f"leaves[{n}]")
            return leaf
    return None


def describe(leaf: dict) -> str:
    """A leaf returned by :func:`leaf_at`, in words."""
    lines = [f"leaf {leaf['path'] or '(root)'}: x [{leaf['box'][0][0]}, {leaf['box'][0][1]}], "
             f"y [{leaf['box'][1][0]}, {leaf['box'][1][1]}], phi [{leaf['box'][2][0]}, {leaf['box'][2][1]}]"]
    for i, leg in enumerate(leaf["legs"], start=1):
        opens = [c for c in leg["cells"] if c[2] != "free"]
        text = ", ".join(f"[{j}] {c[2]} k in [{float(c[0]):.6g}, {float(c[1]):.6g}]" for j, c in enumerate(opens))
        lines.append(f"  leg {i}: {text or 'no posture (unreachable)'}")
    if not leaf["modes"]:
        lines.append("  no working mode: some leg closes nowhere in this box")
    for m in leaf["modes"]:
        s = m.get("sign", 0)
        extra = f" (det J {'+' if s > 0 else '-' if s < 0 else '?'})" if m["status"] == "regular" else ""
        lines.append(f"  mode {m['postures']}: {m['status']}{extra}")
    return "\n".join(lines)
