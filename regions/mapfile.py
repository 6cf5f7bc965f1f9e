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
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from pcr_certify.certify.box import Box
from pcr_certify.certify.data import KINDS, STATUSES, Cell, CellKind, Leaf, ModeResult, Status
from pcr_certify.symbolic.robot import Leg, Robot

SCHEMA = "pcr-region-map/1"

__all__ = ["SCHEMA", "MapError", "RegionMap", "load_map", "map_from_document",
           "stream_map", "map_document", "write_map", "read_map", "write_npz", "robot_from_map",
           "leaf_from_json", "exact", "number", "atomic_write"]


MAX_PRECISION = 16384     # bits: a map asking for more is refused (10**6 bits took 283 s on a one-leaf map)
MAX_PATH = 10_000         # letters of a bisection path: doubles cannot be cut ~2100 times along one axis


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
        if leg.tolerances:
            entry["tolerances"] = {name: [exact(lo), exact(hi)] for name, lo, hi in leg.tolerances}
        legs.append(entry)
    return {"design": robot.design_name, "name": robot.name, "legs": legs,
            "home": {"pose": [exact(v) for v in robot.home_pose],
                     "curvatures": None if robot.home_curvatures is None
                     else [exact(v) for v in robot.home_curvatures]},
            "workspace": [[exact(lo), exact(hi)] for lo, hi in robot.workspace],
            "angles": "radians"}


def robot_from_map(doc: dict, path="<map>") -> Robot:
    """The map's robot, every parameter the design needs present and typed (MapError otherwise)."""
    from pcr_certify.symbolic.designs import DESIGNS, normalize_design_name

    doc = _table(doc, path, "robot")
    design = doc.get("design")
    if not isinstance(design, str):
        raise MapError(path, "robot.design", f"a design name such as '3-RFR', got {_show(design)}")
    try:
        word = normalize_design_name(design)
    except KeyError:
        raise MapError(path, "robot.design", "one of " + ", ".join(f"3-{w}" for w in DESIGNS)
                       + f", got {_show(design)}") from None
    d = DESIGNS[word]
    legs = []
    for i, entry in enumerate(_array(doc.get("legs"), path, "robot.legs", 3, "legs")):
        where = f"robot.legs[{i}]"
        entry = _table(entry, path, where)

        def given(k, needed):
            if entry.get(k) is None and needed:
                raise MapError(path, f"{where}.{k}", f"a value for a {d.name} leg (the key is missing)")
            return entry.get(k) is not None and needed

        def length(k, needed=True):
            if not given(k, needed):
                return None
            v = number(entry[k], path, f"{where}.{k}")
            if not v > 0:
                raise MapError(path, f"{where}.{k}", f"a positive length, got {v!r}")
            return v

        legs.append(_with_tolerances(Leg(word,
                        a=numbers(entry.get("a"), path, f"{where}.a", 2),
                        b=numbers(entry.get("b"), path, f"{where}.b", 2),
                        link_length=length("link_length"),
                        link_angle=number(entry["link_angle"], path, f"{where}.link_angle")
                        if given("link_angle", d.link_frame != "free") else None,
                        rigid_length=length("rigid_length", d.has_rigid_length),
                        prismatic_angle=number(entry["prismatic_angle"], path, f"{where}.prismatic_angle")
                        if given("prismatic_angle", d.prismatic is not None) else None,
                        curvature_limits=interval(entry["curvature_limits"], path, f"{where}.curvature_limits",
                                                  strict=True) if entry.get("curvature_limits") is not None else None,
                        stroke_limits=interval(entry["stroke_limits"], path, f"{where}.stroke_limits", strict=True)
                        if d.prismatic is not None and entry.get("stroke_limits") is not None else None),
                                         entry.get("tolerances"), path, where))
    home = _table(doc.get("home"), path, "robot.home")
    curvatures = home.get("curvatures")
    name = doc.get("name") or ""
    if not isinstance(name, str):
        raise MapError(path, "robot.name", f"a string, got {_show(name)}")
    return Robot(word, tuple(legs), pose(home.get("pose"), path, "robot.home.pose"),
                 tuple(interval(iv, path, f"robot.workspace[{a}]")
                       for a, iv in enumerate(_array(doc.get("workspace"), path, "robot.workspace", 3, "intervals"))),
                 None if curvatures is None else numbers(curvatures, path, "robot.home.curvatures", 3), name)


def _with_tolerances(leg: Leg, raw, path, where: str) -> Leg:
    """The leg with its stored tolerances: each a parameter of the design, an interval holding the nominal."""
    if raw is None:
        return leg
    raw = _table(raw, path, f"{where}.tolerances")
    nominal = dict(zip(leg.design.parameters, leg.parameters()))
    out = []
    for name, iv in raw.items():
        key = f"{where}.tolerances.{name}"
        if name not in nominal:
            raise MapError(path, key, f"a parameter of the design ({', '.join(leg.design.parameters)})")
        lo, hi = interval(iv, path, key)
        if not lo <= nominal[name] <= hi:
            raise MapError(path, key, f"an interval holding the nominal value {nominal[name]!r}")
        out.append((name, lo, hi))
    return replace(leg, tolerances=tuple(out))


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


_PATH = re.compile(r"[abcABC]*")


def _witnesses(value, path, key, lo, hi) -> tuple:
    """[[pose, n], ...]: poses of three numbers, each with an integer n in [lo, hi]."""
    out = []
    for w, item in enumerate(_array(value, path, key)):
        here = f"{key}[{w}]"
        p, n = _array(item, path, here, 2, "entries, [pose, integer]")
        out.append((pose(p, path, f"{here}[0]"), integer(n, path, f"{here}[1]", lo, hi)))
    return tuple(out)


def _cell(c, path, key) -> Cell:
    c = _array(c, path, key)
    if len(c) not in (4, 5):
        raise MapError(path, key, f"[lo, hi, kind, sign, hull or witness?], got {len(c)} entries")
    kind = c[2]
    if kind not in KINDS:
        raise MapError(path, f"{key}[2]", f"a cell kind in {tuple(map(str, KINDS))}, got {_show(kind)}")
    kind = CellKind(kind)
    tight = witness = None
    if kind == "posture":
        if len(c) != 5:
            raise MapError(path, f"{key}[4]", "the hull [lo, hi] of a posture cell (it is missing)")
        tight = numbers(c[4], path, f"{key}[4]", 2)
    elif len(c) == 5 and c[4] is not None:
        witness = _witnesses(c[4], path, f"{key}[4]", 0, None)
    return Cell(number(c[0], path, f"{key}[0]"), number(c[1], path, f"{key}[1]"), kind,
                integer(c[3], path, f"{key}[3]", -1, 1), tight, witness)


def _mode(m, path, key) -> ModeResult:
    m = _table(m, path, key)
    status = m.get("status")
    if status not in STATUSES:
        raise MapError(path, f"{key}.status", f"a status in {tuple(map(str, STATUSES))}, got {_show(status)}")
    status = Status(status)
    if "postures" not in m:
        raise MapError(path, f"{key}.postures", "three posture indices or null (the key is missing)")
    witness = None if m.get("witness") is None else _witnesses(m["witness"], path, f"{key}.witness", -1, 1)
    return ModeResult(postures_index(m["postures"], path, f"{key}.postures"), status,
                      integer(m.get("sign", 0), path, f"{key}.sign", -1, 1), witness)


def leaf_from_json(doc: dict, path="<map>", where="leaf") -> Leaf:
    """A leaf back from its JSON form (types checked; the claims are the verifier's business)."""
    doc = _table(doc, path, where)
    for key in ("path", "box", "legs", "modes"):
        if key not in doc:
            raise MapError(path, f"{where}.{key}", "a value (the key is missing)")
    if not isinstance(doc["path"], str) or not _PATH.fullmatch(doc["path"]) or len(doc["path"]) > MAX_PATH:
        raise MapError(path, f"{where}.path", f"a bisection path of at most {MAX_PATH} letters a b c A B C, "
                       f"got {_show(doc['path'])}")
    lo, hi = box_bounds(doc["box"], path, f"{where}.box")
    legs = []
    for i, leg in enumerate(_array(doc["legs"], path, f"{where}.legs")):
        here = f"{where}.legs[{i}]"
        cells = _array(_table(leg, path, here).get("cells"), path, f"{here}.cells")
        legs.append([_cell(c, path, f"{here}.cells[{j}]") for j, c in enumerate(cells)])
    modes = [_mode(m, path, f"{where}.modes[{j}]") for j, m in enumerate(_array(doc["modes"], path, f"{where}.modes"))]
    return Leaf(Box(lo, hi, doc["path"]), legs, modes,
                integer(doc.get("precision", 53), path, f"{where}.precision", 2, MAX_PRECISION))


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
    except RecursionError:
        raise MapError(path, "(syntax)", "JSON nested less deeply") from None
    except ValueError as exc:        # JSONDecodeError, UnicodeDecodeError, an int past Python's digit limit
        raise MapError(path, "(syntax)", f"JSON ({exc})") from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise MapError(path, "schema", f'"{SCHEMA}"')
    for key in ("engine", "robot", "X0", "eps", "leaves"):
        if key not in doc:
            raise MapError(path, key, "a value (the key is missing)")
    if not isinstance(doc["leaves"], list):
        raise MapError(path, "leaves", "a list")
    return doc


LEAVES_LINE = b' "leaves": ['


def stream_map(path):
    """(head, leaves): the map without its leaves, and an iterator over the leaf objects.

    Maps as ``write_map`` lays them out (one leaf per line) are read a line
    at a time, so memory holds one leaf, not the map; the iterator raises
    MapError if the file ends before the closing ``]``.  Any other layout of
    valid JSON is read whole (``read_map``).
    """
    path = Path(path)
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise MapError(path, "(file)", f"a readable map ({type(exc).__name__})") from None
    head_lines = []
    with fh:
        for line in fh:
            if line.rstrip(b"\r\n") == LEAVES_LINE:
                break
            head_lines.append(line)
            if len(head_lines) > 100_000:       # no head is that long: not our layout
                break
        else:
            head_lines = None
    if not head_lines:
        doc = read_map(path)
        return {k: v for k, v in doc.items() if k != "leaves"}, iter(doc["leaves"])
    text = b"".join(head_lines).rstrip()
    try:
        head = json.loads(text.rstrip(b",") + b"}")
    except (ValueError, RecursionError):
        doc = read_map(path)
        return {k: v for k, v in doc.items() if k != "leaves"}, iter(doc["leaves"])
    if not isinstance(head, dict) or head.get("schema") != SCHEMA:
        raise MapError(path, "schema", f'"{SCHEMA}"')
    for key in ("engine", "robot", "X0", "eps"):
        if key not in head:
            raise MapError(path, key, "a value (the key is missing)")
    return head, _leaf_lines(path, len(b"".join(head_lines)) + len(LEAVES_LINE))


def _leaf_lines(path, offset: int):
    with open(path, "rb") as fh:
        fh.seek(offset)
        fh.readline()                            # the rest of the "leaves": [ line
        n = 0
        for line in fh:
            body = line.strip()
            if body == b"]":
                tail = fh.read().strip()
                if tail != b"}":
                    raise MapError(path, "(syntax)", "the map to end with ] } after the leaves")
                return
            if not body:
                continue
            try:
                yield json.loads(body.rstrip(b","))
            except (ValueError, RecursionError):
                raise MapError(path, f"leaves[{n}]", "one leaf of JSON per line (the file is damaged or "
                               "truncated)") from None
            n += 1
    raise MapError(path, "(syntax)", "the leaves to end with ] (the file is truncated)")


_STATUS_CODE = {s: i for i, s in enumerate(STATUSES)}
_KIND_CODE = {k: i for i, k in enumerate(KINDS)}


def write_npz(path, leaves) -> None:
    """The same leaves as flat arrays: boxes, cells (leaf, leg, lo, hi, kind, sign), modes (leaf, i, j, k, status, sign)."""
    box_lo = np.array([lf.box.lo for lf in leaves], dtype=float).reshape(-1, 3)
    box_hi = np.array([lf.box.hi for lf in leaves], dtype=float).reshape(-1, 3)
    cells = [(n, i, c.lo, c.hi, _KIND_CODE[c.kind], c.sign) for n, lf in enumerate(leaves)
             for i, leg in enumerate(lf.legs) for c in leg if c.kind != CellKind.FREE]
    modes = [(n, *(m.postures or (-1, -1, -1)), _STATUS_CODE[m.status], m.sign)
             for n, lf in enumerate(leaves) for m in lf.modes]

    def write(fh):
        np.savez_compressed(fh, box_lo=box_lo, box_hi=box_hi,
                            cells=np.array(cells, dtype=float).reshape(-1, 6),
                            modes=np.array(modes, dtype=np.int64).reshape(-1, 6),
                            statuses=np.array(STATUSES), kinds=np.array(KINDS))
    atomic_write(Path(path), write)


# -- the map in memory --------------------------------------------------------------

@dataclass
class RegionMap:
    """A map read back: what every analysis, picture and report works on (never the raw JSON)."""

    path: str
    robot: Robot
    root: Box
    leaves: list[Leaf]
    settings: dict                      # the engine's settings as stored (eps, precision, postures, ...)
    engine: dict                        # name, version, engine version
    run: dict                           # boxes, leaves, seconds, stopped_early
    head: dict = field(default_factory=dict, repr=False)   # everything else the file's head holds

    @property
    def eps(self) -> tuple[float, float, float]:
        return tuple(self.settings.get("eps") or self.head.get("eps"))

    @property
    def type2_only(self) -> bool:
        """A map of det J's sign alone (designs whose det J ignores the postures): legs are not mapped."""
        return bool(self.settings.get("type2_only")) or (bool(self.leaves) and all(not lf.legs for lf in self.leaves))

    @property
    def precision(self) -> int:
        return int(self.settings.get("precision", 53))


def map_from_document(doc: dict, path="<map>") -> RegionMap:
    """A map document (as ``read_map`` returns it) in memory, every leaf parsed and typed."""
    robot = robot_from_map(doc["robot"], path)
    root = Box(*box_bounds(doc["X0"], path, "X0"))
    leaves = [leaf_from_json(lf, path, f"leaves[{n}]") for n, lf in enumerate(doc["leaves"])]
    engine = _table(doc["engine"], path, "engine")
    settings = _table(engine.get("settings") or {}, path, "engine.settings")
    head = {k: v for k, v in doc.items() if k != "leaves"}
    return RegionMap(str(path), robot, root, leaves, settings, engine, doc.get("run") or {}, head)


def load_map(path) -> RegionMap:
    """Read a map file into memory (MapError, one line, if it is not a valid map)."""
    return map_from_document(read_map(path), path)
