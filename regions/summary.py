"""Volumes of a map per status and per mode, and the text summary of a run."""

from __future__ import annotations

from collections import defaultdict
from fractions import Fraction

from pcr_certify.certify.data import STATUSES

NO_MODE = "no working mode"   # a leaf where some leg closes nowhere: unreachable in every posture


def leaf_class(leaf) -> str:
    """One word for a whole leaf: 'regular' only when every mode of it is regular."""
    if not leaf.modes:
        return NO_MODE
    statuses = {m.status for m in leaf.modes}
    for s in ("undecided", "type2", "type1", "limit"):   # worst first (the pictures use this order too)
        if s in statuses:
            return s
    return "unreachable" if statuses == {"unreachable"} else "regular"


def volumes(leaves, root_volume: Fraction) -> dict:
    """Fractions of X0's volume: per leaf class, and per (mode label, status)."""
    by_class: dict[str, Fraction] = defaultdict(Fraction)
    by_mode: dict[tuple, dict[str, Fraction]] = defaultdict(lambda: defaultdict(Fraction))
    mode_average: dict[str, Fraction] = defaultdict(Fraction)
    for lf in leaves:
        v = lf.box.volume() / root_volume
        by_class[leaf_class(lf)] += v
        if not lf.modes:
            mode_average[NO_MODE] += v
        for m in lf.modes:
            by_mode[m.postures][m.status] += v
            mode_average[m.status] += v / len(lf.modes)
    return {"by_leaf": dict(by_class), "by_mode": {k: dict(v) for k, v in by_mode.items()},
            "mode_average": dict(mode_average)}


def summary_text(doc_run: dict, vols: dict, out_path: str | None, robot_name: str, max_modes: int = 12) -> str:
    lines = [f"{robot_name}: {doc_run['leaves']} leaves from {doc_run['boxes']} boxes in {doc_run['seconds']:.1f} s"]
    if doc_run.get("stopped_early"):
        lines.append(f"stopped early ({doc_run['stopped_early']}): the rest of X0 is undecided")
    order = ["regular", "type1", "type2", "limit", "unreachable", NO_MODE, "undecided"]
    lines.append("volume of X0, leaves by their worst mode (regular = every mode regular):")
    for s in order:
        if vols["by_leaf"].get(s):
            lines.append(f"  {s:<16} {float(vols['by_leaf'][s]):8.2%}")
    lines.append("volume of X0 x modes, averaged over the modes of each leaf:")
    for s in order:
        if vols["mode_average"].get(s):
            lines.append(f"  {s:<16} {float(vols['mode_average'][s]):8.2%}")
    modes = sorted(vols["by_mode"].items(), key=lambda kv: -float(kv[1].get("regular", 0)))
    if modes:
        lines.append("per mode (posture indices in each leaf's sorted list; a label names a posture only "
                     "within a leaf):")
        for label, st in modes[:max_modes]:
            cells = ", ".join(f"{s} {float(v):.1%}" for s, v in sorted(st.items(), key=lambda kv: STATUSES.index(kv[0])))
            lines.append(f"  {'every mode (det J ignores the postures)' if label is None else list(label)}: {cells}")
        if len(modes) > max_modes:
            lines.append(f"  ... and {len(modes) - max_modes} more modes")
    if out_path:
        lines.append(f"map written to {out_path}")
    return "\n".join(lines)
