"""Volumes of a map per status and per mode, and the summary of a run (text and JSON)."""

from __future__ import annotations

from collections import defaultdict
from decimal import ROUND_CEILING, ROUND_FLOOR, ROUND_HALF_EVEN, Decimal, localcontext
from fractions import Fraction

from pcr_certify.certify.box import VolumeSums, dyadic_volume
from pcr_certify.certify.data import NO_MODE, SEVERITY, STATUSES, Status

__all__ = ["NO_MODE", "LEAF_CLASSES", "leaf_class", "volumes", "volumes_json", "summary_text", "summary_json",
           "scaled", "number", "mm", "deg", "si", "pose_text"]

# Every word a summary can give a leaf, in the order tables list them: the statuses, and
# "no working mode" (some leg closes nowhere in the leaf: there is no mode to have a status).
LEAF_CLASSES = (Status.REGULAR, Status.TYPE1, Status.TYPE2, Status.LIMIT, Status.UNREACHABLE, NO_MODE,
                Status.UNDECIDED)


def leaf_class(leaf) -> str:
    """One word for a whole leaf: the worst status among its modes ('regular' only when every mode is)."""
    if not leaf.modes:
        return NO_MODE
    statuses = {m.status for m in leaf.modes}
    return next(s for s in SEVERITY if s in statuses)


def volumes(leaves, root_volume: Fraction) -> dict:
    """Fractions of X0's volume: per leaf class, per (mode label, status), and averaged over each leaf's modes.

    Exact: every sum is kept as an integer over a power of two; a leaf with n modes adds
    its volume times the count of each status to that status's sum over n.
    """
    sums = VolumeSums()
    for lf in leaves:
        n, e = dyadic_volume(lf.box)
        sums.add(("leaf", leaf_class(lf)), n, e)
        if not lf.modes:
            sums.add(("average", NO_MODE, 1), n, e)
        counts: dict = defaultdict(int)
        for m in lf.modes:
            sums.add(("mode", m.postures, m.status), n, e)
            counts[m.status] += 1
        for status, k in counts.items():
            sums.add(("average", status, len(lf.modes)), n, e, k)
    by_class: dict[str, Fraction] = {}
    by_mode: dict[tuple, dict[str, Fraction]] = defaultdict(dict)
    mode_average: dict[str, Fraction] = defaultdict(Fraction)
    for key in sums.sums:
        if key[0] == "leaf":
            by_class[key[1]] = sums.fraction(key, root_volume)
        elif key[0] == "mode":
            by_mode[key[1]][key[2]] = sums.fraction(key, root_volume)
        else:
            mode_average[key[1]] += sums.fraction(key, root_volume * key[2])
    return {"by_leaf": by_class, "by_mode": dict(by_mode), "mode_average": dict(mode_average)}


def _ordered(fractions: dict) -> dict:
    return {str(s): float(fractions[s]) for s in LEAF_CLASSES if fractions.get(s)}


def volumes_json(vols: dict) -> dict:
    """The volumes as plain JSON: fractions of X0 as floats, modes as a list (see the README's field table)."""
    modes = sorted(vols["by_mode"].items(), key=lambda kv: (kv[0] is not None, kv[0] or ()))
    return {"by_leaf": _ordered(vols["by_leaf"]), "mode_average": _ordered(vols["mode_average"]),
            "by_mode": [{"postures": None if label is None else list(label),
                         "statuses": {str(s): float(st[s]) for s in STATUSES if st.get(s)}} for label, st in modes]}


def summary_text(doc_run: dict, vols: dict, out_path: str | None, robot_name: str, max_modes: int = 12) -> str:
    lines = [f"{robot_name}: {doc_run['leaves']} leaves from {doc_run['boxes']} boxes in {doc_run['seconds']:.1f} s"]
    if doc_run.get("stopped_early"):
        lines.append(f"stopped early ({doc_run['stopped_early']}): the rest of X0 is undecided")
    lines.append("volume of X0, leaves by their worst mode (regular = every mode regular):")
    for s in LEAF_CLASSES:
        if vols["by_leaf"].get(s):
            lines.append(f"  {s:<16} {float(vols['by_leaf'][s]):8.2%}")
    lines.append("volume of X0 x modes, averaged over the modes of each leaf:")
    for s in LEAF_CLASSES:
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


def summary_json(doc_run: dict, vols: dict, out_path: str | None, robot) -> dict:
    """``run --json``: what the run did and the volumes (fields in the README's table)."""
    return {"map": None if out_path is None else str(out_path), "design": robot.design_name, "name": robot.name,
            "leaves": doc_run["leaves"], "boxes": doc_run["boxes"], "seconds": doc_run["seconds"],
            "stopped_early": doc_run.get("stopped_early"), "volumes": volumes_json(vols)}


# -- the designer's units ------------------------------------------------------------
#
# Lengths in mm and angles in degrees, with the SI value beside.  A proven lower bound is
# shown rounded down and a proven upper bound rounded up, so no printed digit claims more
# than the proof; the SI value is the exact double.

_PI = Decimal("3.14159265358979323846264338327950288419716939937510582097494459")


def _significant(value: Decimal, digits: int, rounding) -> str:
    """``value`` to ``digits`` significant digits, plain below a million and above 1e-5, else 1.234e-13."""
    if value == 0:
        return "0"
    exponent = value.adjusted() - digits + 1
    q = value.quantize(Decimal(1).scaleb(exponent), rounding=rounding)
    if not -5 <= q.adjusted() < 7:
        sign, mantissa = ("-" if q < 0 else ""), f"{abs(q).scaleb(-q.adjusted()):f}".rstrip("0").rstrip(".")
        return f"{sign}{mantissa}e{q.adjusted():+03d}"
    text = f"{q:f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return text


def scaled(v: float, unit: str, digits: int = 4, rounding: str = "nearest") -> str:
    """``v`` (metres or radians) in mm or degrees, ``digits`` significant, rounded "down", "up" or "nearest"."""
    exact = Decimal(float(v))
    value = exact * 1000 if unit == "mm" else exact * 180 / _PI if unit == "deg" else exact
    mode = {"down": ROUND_FLOOR, "up": ROUND_CEILING, "nearest": ROUND_HALF_EVEN}[rounding]
    with localcontext() as ctx:
        ctx.prec = 60
        return _significant(value, digits, mode)


def mm(v: float, rounding: str = "nearest", digits: int = 4) -> str:
    return f"{scaled(v, 'mm', digits, rounding)} mm"


def deg(v: float, rounding: str = "nearest", digits: int = 4) -> str:
    return f"{scaled(v, 'deg', digits, rounding)}°"


def number(v: float, digits: int = 4, rounding: str = "nearest") -> str:
    """A plain number to ``digits`` significant digits (no unit conversion)."""
    return scaled(v, "", digits, rounding)


def si(v: float, unit: str) -> str:
    """The exact double, shortest form, with its SI unit."""
    return f"{float(v)!r} {unit}"


def pose_text(pose) -> str:
    """A pose in mm and degrees, SI beside."""
    x, y, phi = (float(v) for v in pose)
    return (f"x = {mm(x)}, y = {mm(y)}, phi = {deg(phi)}  "
            f"({x!r} m, {y!r} m, {phi!r} rad)")
