"""Certified region maps: the ``pcr-region-map/1`` JSON format, and ``.npz`` for numpy users.

A map holds the robot's full parameter set, the root box ``X0``, ``eps``, the
engine's version and settings, and every leaf box of the search:

    {"schema": "pcr-region-map/1",
     "engine": {"name", "version", "engine", "settings"},
     "robot": {...},  "X0": [[lo, hi] x3],  "eps": [..x3],
     "run": {"boxes", "leaves", "seconds", "stopped_early"},
     "leaves": [{"path", "box": [[lo, hi] x3], "precision",
                 "legs": [{"cells": [[lo, hi, kind, sign, hull?, witness?], ...]} x3],
                 "modes": [{"postures": [i, j, k], "status", "sign"?, "witness"?}, ...]}]}

Every real number that is part of a claim (box bounds, curvature cells,
witness poses, robot parameters) is written as the shortest decimal string
that parses back to the same double, so nothing is rounded on the way.
A leg's ``cells`` partition its curvature range; kinds are ``free`` (sign:
of g), ``posture`` (sign: of dg/dk; hull: an interval holding the root),
``fold``, ``limit`` and ``unresolved``.  A mode's ``postures`` are 0-based
indices into the leg's non-free cells, in increasing curvature; in a
``type2_only`` map (designs whose det J ignores the postures) legs are not
mapped and the one mode of each leaf has ``postures: null``: its status is
det J's, for every working mode.

Writes are atomic: a temporary file in the same folder, then a rename.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from pathlib import Path

import numpy as np

from certify.box import Box
from certify.legs import FREE, Cell
from certify.search import STATUSES, Leaf, ModeResult
from symbolic.robot import Leg, Robot

SCHEMA = "pcr-region-map/1"
KINDS = ("free", "posture", "fold", "limit", "unresolved")

__all__ = ["SCHEMA", "MapError", "map_document", "write_map", "read_map", "write_npz", "robot_from_map",
           "leaf_from_json", "exact", "number", "atomic_write"]


MAX_PRECISION = 4096      # bits: a map asking for more is refused (verifying at it would take for ever)
MAX_DEPTH = 100           # nesting of JSON arrays and objects (a map needs 6)


class MapError(ValueError):
    """A map file that is not a valid pcr-region-map/1, said in one line."""

    def __init__(self, path, key: str, expected: str):
        self.path, self.key = str(path), _printable(key)
        super().__init__(f"{_printable(path)}: {self.key}: expected {_printable(expected)}")


def _printable(text) -> str:
    """The text on one line: characters that would break or colour it (newlines, escapes) spelled out."""
    text = str(text)
    return text if text.isprintable() else "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _show(value) -> str:
    """A value from the file, short, for a message."""
    if isinstance(value, (dict, list)):
        return f"a JSON {'object' if isinstance(value, dict) else 'array'}"
    try:
        text = repr(value)
    except ValueError:                 # an int past str()'s digit limit
        text = "a huge integer"
    return text if len(text) <= 40 else text[:37] + "..."


def exact(v: float) -> str:
    """The shortest decimal that reads back as the same double."""
    return repr(float(v))


_DECIMAL = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


def number(text, path="<map>", key="?") -> float:
    """A finite real: a decimal string (what maps write), or a JSON number."""
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise MapError(path, key, f"a number written as a string, got {_show(text)}")
    if isinstance(text, str) and not _DECIMAL.fullmatch(text):
        raise MapError(path, key, f"a decimal number, got {_show(text)}")
    try:
        v = float(text)
    except (ValueError, OverflowError):
        raise MapError(path, key, f"a finite number, got {_show(text)}") from None
    if not math.isfinite(v):
        raise MapError(path, key, f"a finite number, got {_show(text)}")
    return v


def integer(value, path="<map>", key="?", lo=None, hi=None) -> int:
    """A JSON integer (not a boolean, not a float) in [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise MapError(path, key, f"an integer, got {_show(value)}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        rng = f"at least {lo}" if hi is None else f"at most {hi}" if lo is None else f"in {lo} ... {hi}"
        raise MapError(path, key, f"an integer {rng}, got {_show(value)}")
    return value


def _table(value, path, key) -> dict:
    if not isinstance(value, dict):
        raise MapError(path, key, f"a JSON object, got {_show(value)}")
    return value


def _array(value, path, key, n=None, what="") -> list:
    if not isinstance(value, list) or (n is not None and len(value) != n):
        raise MapError(path, key, (f"a list of {n} {what}" if n is not None else "a list").rstrip()
                       + f", got {_show(value) if not isinstance(value, list) else f'{len(value)} entries'}")
    return value


def numbers(value, path, key, n) -> tuple[float, ...]:
    """A list of exactly n numbers."""
    return tuple(number(v, path, f"{key}[{i}]") for i, v in enumerate(_array(value, path, key, n, "numbers")))


def interval(value, path, key, *, strict=False) -> tuple[float, float]:
    """[lo, hi] with lo <= hi (lo < hi if strict)."""
    lo, hi = numbers(value, path, key, 2)
    if not (lo < hi if strict else lo <= hi):
        raise MapError(path, key, f"[lower, upper] with lower {'<' if strict else '<='} upper, got [{lo!r}, {hi!r}]")
    return lo, hi


def box_bounds(value, path, key) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Three [lo, hi] pairs (x, y, phi), lo <= hi: the box's (lo, hi) corners."""
    pairs = [interval(iv, path, f"{key}[{a}]") for a, iv in enumerate(_array(value, path, key, 3, "[lo, hi] pairs"))]
    return tuple(lo for lo, _ in pairs), tuple(hi for _, hi in pairs)


def pose(value, path, key) -> tuple[float, float, float]:
    return numbers(value, path, key, 3)


def postures_index(value, path, key) -> tuple[int, int, int] | None:
    """A mode's postures: three 0-based indices, or null (a type2_only map)."""
    if value is None:
        return None
    return tuple(integer(v, path, f"{key}[{i}]", lo=0) for i, v in enumerate(_array(value, path, key, 3, "indices")))


# -- robot ----------------------------------------------------------------------

def robot_document(robot: Robot) -> dict:
    legs = []
    for leg in robot.legs:
        entry = {"a": [exact(v) for v in leg.a], "b": [exact(v) for v in leg.b],
                 "link_length": exact(leg.link_length),
                 "curvature_limits": [exact(v) for v in leg.k_range]}
        for key, value in (("link_angle", leg.link_angle), ("rigid_length", leg.rigid_length),
                           ("prismatic_angle", leg.prismatic_angle)):
            if value is not None:
                entry[key] = exact(value)
        if leg.stroke_limits is not None:
            entry["stroke_limits"] = [exact(v) for v in leg.stroke_limits]
        legs.append(entry)
    return {"design": robot.design_name, "name": robot.name, "legs": legs,
            "home": {"pose": [exact(v) for v in robot.home_pose],
                     "curvatures": None if robot.home_curvatures is None
                     else [exact(v) for v in robot.home_curvatures]},
            "workspace": [[exact(lo), exact(hi)] for lo, hi in robot.workspace],
            "angles": "radians"}


def robot_from_map(doc: dict, path="<map>") -> Robot:
    from symbolic.designs import DESIGNS, normalize_design_name

    try:
        word = normalize_design_name(doc["design"])
        legs = []
        for i, entry in enumerate(doc["legs"]):
            d = DESIGNS[word]
            get = lambda k: number(entry[k], path, f"robot.legs[{i}].{k}") if k in entry else None  # noqa: E731
            pair = lambda k: tuple(number(v, path, f"robot.legs[{i}].{k}") for v in entry[k]) \
                if entry.get(k) is not None else None  # noqa: E731
            legs.append(Leg(word, a=pair("a"), b=pair("b"), link_length=get("link_length"),
                            link_angle=get("link_angle") if d.link_frame != "free" else None,
                            rigid_length=get("rigid_length") if d.has_rigid_length else None,
                            prismatic_angle=get("prismatic_angle") if d.prismatic else None,
                            curvature_limits=pair("curvature_limits"),
                            stroke_limits=pair("stroke_limits") if d.prismatic else None))
        if len(legs) != 3:
            raise MapError(path, "robot.legs", "three legs")
        home = doc["home"]
        return Robot(word, tuple(legs),
                     tuple(number(v, path, "robot.home.pose") for v in home["pose"]),
                     tuple(tuple(number(v, path, "robot.workspace") for v in iv) for iv in doc["workspace"]),
                     None if home.get("curvatures") is None
                     else tuple(number(v, path, "robot.home.curvatures") for v in home["curvatures"]),
                     doc.get("name", ""))
    except (KeyError, TypeError, IndexError) as exc:
        raise MapError(path, "robot", f"a complete robot parameter set ({type(exc).__name__}: {exc})") from None


# -- leaves ---------------------------------------------------------------------

def _cell_json(c: Cell) -> list:
    out = [exact(c.lo), exact(c.hi), c.kind, c.sign]
    if c.kind == "posture":
        out.append([exact(v) for v in c.tight])
    elif c.witness is not None:
        out.append([[[exact(v) for v in pose], n] for pose, n in c.witness])
    return out


def _mode_json(m: ModeResult) -> dict:
    out = {"postures": None if m.postures is None else list(m.postures), "status": m.status}
    if m.status == "regular":
        out["sign"] = m.sign
    if m.witness is not None:
        out["witness"] = [[[exact(v) for v in pose], s] for pose, s in m.witness]
    return out


def leaf_json(leaf: Leaf) -> dict:
    return {"path": leaf.box.path,
            "box": [[exact(lo), exact(hi)] for lo, hi in zip(leaf.box.lo, leaf.box.hi)],
            "precision": leaf.precision,
            "legs": [{"cells": [_cell_json(c) for c in leg]} for leg in leaf.legs],
            "modes": [_mode_json(m) for m in leaf.modes]}


def leaf_from_json(doc: dict, path="<map>", where="leaf") -> Leaf:
    """A leaf back from its JSON form (types checked; the claims are the verifier's business)."""
    try:
        box = Box(tuple(number(iv[0], path, f"{where}.box") for iv in doc["box"]),
                  tuple(number(iv[1], path, f"{where}.box") for iv in doc["box"]), str(doc["path"]))
        legs = []
        for i, leg in enumerate(doc["legs"]):
            cells = []
            for j, c in enumerate(leg["cells"]):
                key = f"{where}.legs[{i}].cells[{j}]"
                kind = c[2]
                if kind not in KINDS:
                    raise MapError(path, key, f"a cell kind in {KINDS}")
                tight = witness = None
                if kind == "posture":
                    tight = (number(c[4][0], path, key), number(c[4][1], path, key))
                elif len(c) > 4 and c[4] is not None:
                    witness = tuple((tuple(number(v, path, key) for v in pose), int(n)) for pose, n in c[4])
                cells.append(Cell(number(c[0], path, key), number(c[1], path, key), kind, int(c[3]), tight, witness))
            legs.append(cells)
        modes = []
        for j, m in enumerate(doc["modes"]):
            key = f"{where}.modes[{j}]"
            if m["status"] not in STATUSES:
                raise MapError(path, key, f"a status in {STATUSES}")
            witness = None
            if "witness" in m:
                witness = tuple((tuple(number(v, path, key) for v in pose), int(s)) for pose, s in m["witness"])
            postures = None if m["postures"] is None else tuple(int(v) for v in m["postures"])
            modes.append(ModeResult(postures, m["status"], int(m.get("sign", 0)), witness))
        return Leaf(box, legs, modes, int(doc.get("precision", 53)))
    except MapError:
        raise
    except (KeyError, TypeError, IndexError, ValueError) as exc:
        raise MapError(path, where, f"a leaf of {SCHEMA} ({type(exc).__name__}: {exc})") from None


# -- whole maps -------------------------------------------------------------------

def map_document(robot: Robot, root: Box, settings, leaves, stats: dict, version: str, engine_version: str) -> dict:
    return {"schema": SCHEMA,
            "engine": {"name": "pcr-certify", "version": version, "engine": engine_version,
                       "settings": settings.as_json()},
            "robot": robot_document(robot),
            "X0": [[exact(lo), exact(hi)] for lo, hi in zip(root.lo, root.hi)],
            "eps": [exact(e) for e in settings.eps],
            "run": {"boxes": stats["boxes"], "leaves": len(leaves), "seconds": round(stats["seconds"], 3),
                    "stopped_early": stats["stopped_early"]},
            "leaves": [leaf_json(lf) for lf in leaves]}


def atomic_write(path: Path, write) -> None:
    """Call ``write(fh)`` on a temporary file beside ``path``, then rename it over ``path``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_map(path, document: dict) -> None:
    """Write the JSON map atomically (one leaf per line, so it streams and diffs well)."""
    def write(fh):
        head = {k: v for k, v in document.items() if k != "leaves"}
        text = json.dumps(head, indent=1)[:-2]  # drop the closing brace: leaves follow
        fh.write(text.encode())
        fh.write(b',\n "leaves": [\n')
        leaves = document["leaves"]
        for i, leaf in enumerate(leaves):
            fh.write(json.dumps(leaf, separators=(",", ":")).encode())
            fh.write(b",\n" if i + 1 < len(leaves) else b"\n")
        fh.write(b" ]\n}\n")
    atomic_write(Path(path), write)


def read_map(path) -> dict:
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            doc = json.load(fh)
    except OSError as exc:
        raise MapError(path, "(file)", f"a readable map ({type(exc).__name__})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise MapError(path, "(syntax)", f"JSON ({exc})") from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise MapError(path, "schema", f'"{SCHEMA}"')
    for key in ("engine", "robot", "X0", "eps", "leaves"):
        if key not in doc:
            raise MapError(path, key, "a value (the key is missing)")
    if not isinstance(doc["leaves"], list):
        raise MapError(path, "leaves", "a list")
    return doc


_STATUS_CODE = {s: i for i, s in enumerate(STATUSES)}
_KIND_CODE = {k: i for i, k in enumerate(KINDS)}


def write_npz(path, leaves) -> None:
    """The same leaves as flat arrays: boxes, cells (leaf, leg, lo, hi, kind, sign), modes (leaf, i, j, k, status, sign)."""
    box_lo = np.array([lf.box.lo for lf in leaves], dtype=float).reshape(-1, 3)
    box_hi = np.array([lf.box.hi for lf in leaves], dtype=float).reshape(-1, 3)
    cells = [(n, i, c.lo, c.hi, _KIND_CODE[c.kind], c.sign) for n, lf in enumerate(leaves)
             for i, leg in enumerate(lf.legs) for c in leg if c.kind != FREE]
    modes = [(n, *(m.postures or (-1, -1, -1)), _STATUS_CODE[m.status], m.sign)
             for n, lf in enumerate(leaves) for m in lf.modes]

    def write(fh):
        np.savez_compressed(fh, box_lo=box_lo, box_hi=box_hi,
                            cells=np.array(cells, dtype=float).reshape(-1, 6),
                            modes=np.array(modes, dtype=np.int64).reshape(-1, 6),
                            statuses=np.array(STATUSES), kinds=np.array(KINDS))
    atomic_write(Path(path), write)
