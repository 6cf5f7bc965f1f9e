"""Point queries on a region map: which leaf holds a pose, and what it says."""

from __future__ import annotations

from .mapfile import MapError, number


def leaf_at(doc: dict, pose, path="<map>") -> dict | None:
    """The (first) leaf whose closed box holds the pose, as stored in the map; None outside X0."""
    for n, leaf in enumerate(doc["leaves"]):
        try:
            box = [(number(lo, path, f"leaves[{n}].box"), number(hi, path, f"leaves[{n}].box"))
                   for lo, hi in leaf["box"]]
        except (KeyError, TypeError, ValueError):
            raise MapError(path, f"leaves[{n}].box", "three [lo, hi] pairs") from None
        if all(lo <= p <= hi for (lo, hi), p in zip(box, pose)):
            return leaf
    return None


def describe(leaf: dict) -> str:
    lines = [f"leaf {leaf['path'] or '(root)'}: x [{leaf['box'][0][0]}, {leaf['box'][0][1]}], "
             f"y [{leaf['box'][1][0]}, {leaf['box'][1][1]}], phi [{leaf['box'][2][0]}, {leaf['box'][2][1]}]"]
    for i, leg in enumerate(leaf["legs"], start=1):
        opens = [c for c in leg["cells"] if c[2] != "free"]
        text = ", ".join(f"[{j}] {c[2]} k in [{float(c[0]):.6g}, {float(c[1]):.6g}]" for j, c in enumerate(opens))
        lines.append(f"  leg {i}: {text or 'no posture (unreachable)'}")
    if not leaf["modes"]:
        lines.append("  no working mode: some leg closes nowhere in this box")
    for m in leaf["modes"]:
        extra = f" (det J {'+' if m['sign'] > 0 else '-'})" if m["status"] == "regular" else ""
        lines.append(f"  mode {m['postures']}: {m['status']}{extra}")
    return "\n".join(lines)
