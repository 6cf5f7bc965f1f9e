"""Certified region maps: ``pcr-region-map/2``, as JSON lines or as compressed numpy columns (``.npz``).

A map is its head (the robot's full parameter set, the root box ``X0``, the
engine's version and settings, the run's figures) and its leaves, the boxes
of the bisection of ``X0`` with everything proven over each and the
certificates of the proofs.  What many leaves share is written once, in
tables named by row numbers: leg boxes, curvature cells, leg states (each
leaf's three lists of cells) and sign proofs of det J.  The README's map
section documents every field; in short, one JSON record per line:

    {"schema": "pcr-region-map/2", "engine", "settings", "robot", "X0", "run", "partial", "counts"}
    ["B", lo, hi]                                      a leg box (the leg's own coordinates)
    ["C", leg, lo, hi, kind, sign, box, hull, witness, cuts]   a curvature cell proven over leg box ``box``
    ["L", [cells of leg 1], [.. leg 2], [.. leg 3]]     a leg state
    ["P", path, cells, sign, precision, pieces]         det J's sign proven over the box at ``path``
    ["F", path, state, precision, modes]                a leaf: its box is the one its path cuts from X0

Tables come before the leaves that use them, so a map is read a record at a
time.  Every number is a JSON number written as the shortest decimal that
reads back as the same double: nothing is rounded on the way.  Writes are
atomic (a temporary file, then a rename) and honour the umask.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from dataclasses import dataclass, field, replace
from itertools import product
from pathlib import Path

import numpy as np
from pcr_certify.certify.box import SPLIT_RATIO, Box, box_from_path
from pcr_certify.certify.data import (
    KINDS,
    STATUSES,
    Cell,
    CellKind,
    Leaf,
    LegBox,
    ModeResult,
    Piece,
    PointProof,
    RootCount,
    SignProof,
    Status,
    StrokeProof,
)
from pcr_certify.certify.parallel import few_collections
from pcr_certify.symbolic._generated import LEGS
from pcr_certify.symbolic.frames import POSE_DIM, is_pose_frame
from pcr_certify.symbolic.robot import Leg, Robot

SCHEMA = "pcr-region-map/2"
OLD_SCHEMAS = ("pcr-region-map/1",)

__all__ = ["SCHEMA", "MapError", "MapHead", "RegionMap", "make_map", "load_map", "stream_map", "write_map",
           "version1_head",
           "write_npz", "robot_from_map", "robot_document", "exact", "number", "atomic_write"]


MAX_PRECISION = 16384     # bits: a map asking for more is refused (10**6 bits took 283 s on a one-leaf map)
MAX_PATH = 10_000         # letters of a bisection path: doubles cannot be cut ~2100 times along one axis


class MapError(ValueError):
    """A map file that is not a valid pcr-region-map/2, said in one line."""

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
    if type(value) is int and (lo is None or value >= lo) and (hi is None or value <= hi):
        return value                  # the common case, first (JSON decodes integers as exactly int)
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
    name = "" if doc.get("name") is None else doc["name"]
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


# -- the tables a map is made of --------------------------------------------------------------
#
# Everything several leaves share is written once, in a table, and named by its row number: the
# leg boxes, the curvature cells proven over them, each leaf's three lists of cells (a leg state:
# consecutive leaves mostly share one), and the sign proofs of det J (a claim proven over a box
# serves every leaf below it).  Rows are numbered in the order the leaves, in tree order, first
# use them, so a map is the same bytes for the same leaves.

_KIND_OF = {str(k): k for k in KINDS}           # the words a map writes -> the vocabulary (a dict: Enum() is slow)
_STATUS_OF = {str(st): st for st in STATUSES}
TAGS = {"B": "leg box", "C": "cell", "L": "leg state", "P": "sign proof", "F": "leaf"}
_PATH = re.compile(r"[abcABC]*")


@dataclass
class Tables:
    """Row numbers of the shared objects, assigned in order of first use."""

    legboxes: dict = field(default_factory=dict)
    cells: dict = field(default_factory=dict)
    states: dict = field(default_factory=dict)
    proofs: dict = field(default_factory=dict)
    # leaves share their cell and proof objects: (leg, id) -> (the object, its row) finds them
    # without hashing their fields (witnesses, pieces) again; the object is kept so its id stays its own
    _seen: dict = field(default_factory=dict)

    def legbox(self, W: LegBox) -> int:
        return self.legboxes.setdefault(W, len(self.legboxes))

    def cell(self, leg: int, c: Cell) -> int:
        hit = self._seen.get((leg, id(c)))
        if hit is not None:
            return hit[1]
        key = (leg, c)
        if key not in self.cells:
            if c.over is not None:
                self.legbox(c.over)
            self.cells[key] = len(self.cells)
        self._seen[(leg, id(c))] = (c, self.cells[key])
        return self.cells[key]

    def state(self, legs) -> int | None:
        if not legs:
            return None
        key = tuple(tuple(self.cell(i, c) for c in cells) for i, cells in enumerate(legs))
        return self.states.setdefault(key, len(self.states))

    def proof(self, p: SignProof) -> int:
        hit = self._seen.get(("proof", id(p)))
        if hit is not None:
            return hit[1]
        if p not in self.proofs:
            if p.cells is not None:
                for i, c in enumerate(p.cells):
                    self.cell(i, c)
            self.proofs[p] = len(self.proofs)
        self._seen[("proof", id(p))] = (p, self.proofs[p])
        return self.proofs[p]


def _cell_record(leg: int, c: Cell, t: Tables) -> list:
    witness = None if c.witness is None else [[list(w.pose), w.count, list(w.cuts)] for w in c.witness]
    return ["C", leg, c.lo, c.hi, str(c.kind), c.sign, None if c.over is None else t.legboxes[c.over],
            None if c.tight is None else list(c.tight), witness, list(c.cuts)]


def _proof_record(p: SignProof, t: Tables) -> list:
    cells = None if p.cells is None else [t.cells[(i, c)] for i, c in enumerate(p.cells)]
    pieces = [[q.path, None if q.hulls is None else [list(h) for h in q.hulls],
               None if q.roots is None else [list(r) for r in q.roots]] for q in p.pieces]
    return ["P", p.path, cells, p.sign, p.precision, pieces]


def _mode_record(m: ModeResult, t: Tables, with_postures: bool) -> list:
    if m.status == Status.REGULAR:
        out = [str(m.status), m.sign, t.proof(m.proof)]
    elif m.status == Status.TYPE2:
        out = [str(m.status), [[list(p.pose), p.sign, None if p.roots is None else [list(r) for r in p.roots]]
                               for p in m.proof]]
    elif m.status == Status.UNREACHABLE and m.proof is not None:
        out = [str(m.status), m.proof.leg, list(m.proof.hull)]
    else:
        out = [str(m.status)]
    return [list(m.postures), *out] if with_postures else out


def encode(leaves, with_postures: bool) -> tuple[Tables, list[list]]:
    """The tables and the leaf records of leaves in tree order."""
    t = Tables()
    records = []
    for lf in leaves:
        state = t.state(lf.legs)
        modes = [_mode_record(m, t, with_postures) for m in lf.modes]
        records.append(["F", lf.box.path, state, lf.precision, modes])
    return t, records


def table_records(t: Tables) -> list[list]:
    out = [["B", list(W.lo), list(W.hi)] for W in t.legboxes]
    out += [_cell_record(leg, c, t) for leg, c in t.cells]
    out += [["L", *[list(ids) for ids in state]] for state in t.states]
    out += [_proof_record(p, t) for p in t.proofs]
    return out


# -- the map in memory --------------------------------------------------------------

@dataclass
class MapHead:
    """Everything a map says but its leaves and tables: robot, X0, settings, run, and a checkpoint's progress."""

    path: str
    robot: Robot
    root: Box
    settings: dict                      # the engine's settings as stored (eps, precision, postures, ...)
    engine: dict                        # name, version, engine version
    run: dict                           # boxes, leaves, seconds, stopped_early
    partial: dict | None = None         # a checkpoint: {"frontier": [paths], "done": [[index, boxes], ...]}
    raw: dict = field(default_factory=dict, repr=False)

    @property
    def eps(self) -> tuple[float, float, float]:
        return tuple(self.settings["eps"])

    @property
    def precision(self) -> int:
        return int(self.settings.get("precision", 53))

    @property
    def selection(self) -> frozenset | None:
        sel = self.settings.get("postures")
        return None if sel is None else frozenset(tuple(p) for p in sel)

    @property
    def type2_only(self) -> bool:
        return bool(self.settings.get("type2_only"))

    @property
    def split_ratio(self) -> float:
        return float(self.settings.get("split_ratio", SPLIT_RATIO))

    def checker_spec(self):
        from .verify import CheckerSpec

        return CheckerSpec(self.robot, self.root, self.selection, self.type2_only, self.split_ratio)


@dataclass
class RegionMap(MapHead):
    """A map: its head and its leaves (``certify.data.Leaf``, tree order). What analyses and pictures read."""

    leaves: list = field(default_factory=list)

    @property
    def head(self) -> MapHead:
        return MapHead(self.path, self.robot, self.root, self.settings, self.engine, self.run, self.partial, self.raw)


def head_document(m: MapHead) -> dict:
    return {"schema": SCHEMA, "engine": m.engine, "settings": m.settings, "robot": robot_document(m.robot),
            "X0": [[lo, hi] for lo, hi in zip(m.root.lo, m.root.hi)], "run": m.run, "partial": m.partial}


def make_map(robot: Robot, root: Box, settings, leaves, run: dict, version: str, engine_version: str,
             partial: dict | None = None, path: str = "<map>") -> RegionMap:
    """The map of a finished (or partial) run, in memory."""
    engine = {"name": "pcr-certify", "version": version, "engine": engine_version}
    return RegionMap(str(path), robot, root, settings.as_json(), engine, dict(run), partial, leaves=list(leaves))


# -- writing --------------------------------------------------------------------------

def atomic_write(path: Path, write) -> None:
    """Call ``write(fh)`` on a temporary file beside ``path``, then rename it over ``path``.

    The file gets the mode a plain ``open()`` would give it (0666 less the umask), not the
    0600 of a temporary file, so colleagues and web servers can read what the tool writes.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)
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


def _line(record) -> bytes:
    return json.dumps(record, separators=(",", ":"), allow_nan=False).encode() + b"\n"


@few_collections()               # tens of thousands of leaves made into records: see ``parallel.COLLECT_AFTER``
def write_map(path, m: RegionMap) -> None:
    """Write the map atomically: ``.npz`` by its suffix (columnar, compressed), else JSON lines."""
    if str(path).endswith(".npz"):
        write_npz(path, m)
        return
    t, leaves = encode(m.leaves, m.selection is not None)
    tables = table_records(t)

    def write(fh):
        head = head_document(m)
        head["counts"] = {"legboxes": len(t.legboxes), "cells": len(t.cells), "legstates": len(t.states),
                          "proofs": len(t.proofs), "leaves": len(leaves)}
        fh.write(_line(head))
        for r in tables:
            fh.write(_line(r))
        for r in leaves:
            fh.write(_line(r))
    atomic_write(Path(path), write)


# -- reading ------------------------------------------------------------------------------

def _reject_constant(name):
    raise ValueError(f"{name} is not a number a map may hold")


_DECODER = json.JSONDecoder(parse_constant=_reject_constant)    # one decoder: json.loads with options builds one a call


def _json(text: bytes, path, key):
    try:
        return _DECODER.decode(text.decode("utf-8"))
    except RecursionError:
        raise MapError(path, key, "JSON nested less deeply") from None
    except ValueError as exc:        # JSONDecodeError, UnicodeDecodeError, an int past Python's digit limit
        raise MapError(path, key, f"one JSON record ({exc})") from None


def _schema_error(path, found) -> MapError:
    if found in OLD_SCHEMAS:
        return MapError(path, "schema", f'"{SCHEMA}": this is a {found} map, whose claims carry no certificates; '
                        f"re-certify it with `pcr-certify upgrade {path} --out NEW.json` (the same robot, box and "
                        "settings, run by this engine)")
    return MapError(path, "schema", f'"{SCHEMA}"')


def read_head(doc, path) -> MapHead:
    """The head record, typed (MapError otherwise)."""
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise _schema_error(path, doc.get("schema") if isinstance(doc, dict) else None)
    try:            # JSON may escape a lone surrogate (\ud800), which no UTF-8 report, picture or terminal can hold
        json.dumps(doc, ensure_ascii=False).encode()
    except UnicodeEncodeError:
        raise MapError(path, "(head)", "text in valid Unicode (it holds a lone surrogate, such as \\ud800)") from None
    except RecursionError:
        raise MapError(path, "(head)", "JSON nested less deeply") from None
    for key in ("engine", "settings", "robot", "X0"):
        if key not in doc:
            raise MapError(path, key, "a value (the key is missing)")
    robot = robot_from_map(doc["robot"], path)
    root = Box(*box_bounds(doc["X0"], path, "X0"))
    if not all(w > 0 for w in root.widths):       # a flat X0 has no volume to map (and no faces to follow)
        raise MapError(path, "X0", "lower < upper on every axis, got "
                       + ", ".join(f"[{lo!r}, {hi!r}]" for lo, hi in zip(root.lo, root.hi)))
    engine = _table(doc["engine"], path, "engine")
    settings = dict(_table(doc["settings"], path, "settings"))
    settings["eps"] = list(numbers(settings.get("eps"), path, "settings.eps", 3))
    if not all(e > 0 for e in settings["eps"]):
        raise MapError(path, "settings.eps", "three positive widths")
    settings["precision"] = integer(settings.get("precision", 53), path, "settings.precision", 2, MAX_PRECISION)
    ratio = number(settings.get("split_ratio", SPLIT_RATIO), path, "settings.split_ratio")
    if not 0 < ratio < 1:
        raise MapError(path, "settings.split_ratio", f"a ratio strictly between 0 and 1, got {ratio!r}")
    selection = settings.get("postures")
    if selection is not None:
        settings["postures"] = [list(postures_index(p, path, f"settings.postures[{n}]"))
                                for n, p in enumerate(_array(selection, path, "settings.postures"))]
    if not (settings.get("type2_only") is None or isinstance(settings["type2_only"], bool)):   # 1 == True
        raise MapError(path, "settings.type2_only", "true, false or null")
    run = {} if doc.get("run") is None else doc["run"]
    partial = doc.get("partial")
    if partial is not None:
        partial = _table(partial, path, "partial")
        frontier = _array(partial.get("frontier"), path, "partial.frontier")
        if not all(isinstance(p, str) and _PATH.fullmatch(p) for p in frontier):
            raise MapError(path, "partial.frontier", "bisection paths")
        done = _array(partial.get("done"), path, "partial.done")
        for n, d in enumerate(done):
            d = _array(d, path, f"partial.done[{n}]", 2, "integers, [subtree, boxes]")
            integer(d[0], path, f"partial.done[{n}][0]", 0, len(frontier) - 1)
            integer(d[1], path, f"partial.done[{n}][1]", 0)
    return MapHead(str(path), robot, root, settings, engine, _table(run, path, "run"), partial, doc)


class _Reader:
    """Rebuilds the shared objects from their records, checking types and references as it goes."""

    def __init__(self, head: MapHead):
        self.head = head
        self.path = head.path
        self.dim = LEGS[head.robot.design].leg_dim
        self.legboxes: list[LegBox] = []
        self.cells: list[tuple[int, Cell]] = []
        self.states: list = []
        self.proofs: list[SignProof] = []
        self.n_leaves = 0
        self._state_modes: dict = {}

    def ref(self, table: list, value, key):
        if type(value) is int and 0 <= value < len(table):
            return table[value]
        i = integer(value, self.path, key, 0)
        if i >= len(table):
            raise MapError(self.path, key, f"a row number below {len(table)} (the row must come first)")
        return table[i]

    def record(self, r, n: int):
        """One record (a list with a tag); returns a Leaf for leaf records, None otherwise."""
        key = f"record {n}"
        if not isinstance(r, list) or not r or not isinstance(r[0], str) or r[0] not in TAGS:   # a list is unhashable
            raise MapError(self.path, key, f"a record [tag, ...] with a tag in {''.join(TAGS)}, got {_show(r)}")
        tag = r[0]
        if tag == "F":
            return self.leaf(r, key)
        if tag == "B":
            _array(r, self.path, key, 3, "entries ['B', lo, hi]")
            # a box of the leg's own coordinates, or of the pose (three: a cell proven over a pose box itself)
            n_lo = POSE_DIM if isinstance(r[1], list) and len(r[1]) == POSE_DIM else self.dim
            lo, hi = numbers(r[1], self.path, f"{key}[1]", n_lo), numbers(r[2], self.path, f"{key}[2]", n_lo)
            if not all(a <= b for a, b in zip(lo, hi)):
                raise MapError(self.path, key, "a leg box with lo <= hi")
            self.legboxes.append(LegBox(lo, hi))
        elif tag == "C":
            self.cells.append(self.cell(r, key))
        elif tag == "L":
            _array(r, self.path, key, 4, "entries ['L', cells of leg 1, 2, 3]")
            state = []
            for i in range(3):
                ids = _array(r[1 + i], self.path, f"{key}[{1 + i}]")
                cells = []
                for j, v in enumerate(ids):
                    leg, c = self.ref(self.cells, v, f"{key}[{1 + i}][{j}]")
                    if leg != i:
                        raise MapError(self.path, f"{key}[{1 + i}][{j}]", f"a cell of leg {i + 1}")
                    cells.append(c)
                state.append(cells)
            self.states.append(state)
        elif tag == "P":
            self.proofs.append(self.proof(r, key))
        return None

    def cell(self, r, key):
        _array(r, self.path, key, 10, "entries ['C', leg, lo, hi, kind, sign, leg box, hull, witness, cuts]")
        leg = integer(r[1], self.path, f"{key}[1]", 0, 2)
        lo, hi = number(r[2], self.path, f"{key}[2]"), number(r[3], self.path, f"{key}[3]")
        kind = _KIND_OF.get(r[4]) if isinstance(r[4], str) else None
        if kind is None:
            raise MapError(self.path, f"{key}[4]", f"a cell kind in {tuple(map(str, KINDS))}, got {_show(r[4])}")
        s = integer(r[5], self.path, f"{key}[5]", -1, 1)
        over = None if r[6] is None else self.ref(self.legboxes, r[6], f"{key}[6]")
        tight = None if r[7] is None else numbers(r[7], self.path, f"{key}[7]", 2)
        witness = None
        if r[8] is not None:
            witness = []
            for w, item in enumerate(_array(r[8], self.path, f"{key}[8]", 2, "witnesses")):
                here = f"{key}[8][{w}]"
                p, count, cuts = _array(item, self.path, here, 3, "entries [pose, count, cuts]")
                witness.append(RootCount(pose(p, self.path, f"{here}[0]"), integer(count, self.path, f"{here}[1]", 0),
                                         tuple(number(v, self.path, f"{here}[2]") for v in _array(cuts, self.path,
                                                                                                  f"{here}[2]"))))
            witness = tuple(witness)
        cuts = tuple(number(v, self.path, f"{key}[9]") for v in _array(r[9], self.path, f"{key}[9]"))
        return leg, Cell(lo, hi, kind, s, tight, witness, over, cuts)

    def proof(self, r, key) -> SignProof:
        _array(r, self.path, key, 6, "entries ['P', path, cells, sign, precision, pieces]")
        path = self._path(r[1], f"{key}[1]")
        cells = None
        if r[2] is not None:
            cells = []
            for i, v in enumerate(_array(r[2], self.path, f"{key}[2]", 3, "cells")):
                leg, c = self.ref(self.cells, v, f"{key}[2][{i}]")
                if leg != i:
                    raise MapError(self.path, f"{key}[2][{i}]", f"a cell of leg {i + 1}")
                cells.append(c)
            cells = tuple(cells)
        s = integer(r[3], self.path, f"{key}[3]", -1, 1)
        bits = integer(r[4], self.path, f"{key}[4]", 2, MAX_PRECISION)
        pieces = []
        for n, q in enumerate(_array(r[5], self.path, f"{key}[5]")):
            here = f"{key}[5][{n}]"
            q = _array(q, self.path, here, 3, "entries [path, hulls, roots]")
            pieces.append(Piece(self._path(q[0], f"{here}[0]"), self._pairs(q[1], f"{here}[1]"),
                                self._pairs(q[2], f"{here}[2]")))
        return SignProof(path, cells, s, tuple(pieces), bits)

    def _pairs(self, value, key):
        if value is None:
            return None
        return tuple(numbers(v, self.path, f"{key}[{i}]", 2) for i, v in enumerate(_array(value, self.path, key, 3,
                                                                                           "intervals")))

    def _path(self, value, key) -> str:
        if not isinstance(value, str) or not _PATH.fullmatch(value) or len(value) > MAX_PATH:
            raise MapError(self.path, key, f"a bisection path of at most {MAX_PATH} letters a b c A B C, "
                           f"got {_show(value)}")
        return value

    def leaf(self, r, key) -> Leaf:
        _array(r, self.path, key, 5, "entries ['F', path, leg state, precision, modes]")
        path = self._path(r[1], f"{key}[1]")
        try:
            box = box_from_path(self.head.root, path, self.head.split_ratio)
        except ValueError as exc:
            raise MapError(self.path, f"{key}[1]", f"a path that can be cut from X0 ({exc})") from None
        if (r[2] is None) != self.head.type2_only:
            # the readers take a leaf without cells for det J's sign alone (the home aspect follows its one mode)
            raise MapError(self.path, f"{key}[2]", "null: a type2_only map's leaves have no leg cells"
                           if self.head.type2_only else "a leg state: only a type2_only map's leaves have none")
        legs = [] if r[2] is None else [list(c) for c in self.ref(self.states, r[2], f"{key}[2]")]
        bits = integer(r[3], self.path, f"{key}[3]", 2, MAX_PRECISION)
        with_postures = self.head.selection is not None
        all_modes = self._modes(r[2], legs)
        modes = []
        entries = _array(r[4], self.path, f"{key}[4]")
        # modes are listed in product order; a list of another length is the checker's to reject
        # (its modes are not the products of the legs' postures), so extra entries get no postures
        for n, e in enumerate(entries):
            here = f"{key}[4][{n}]"
            e = _array(e, self.path, here)
            if with_postures:
                if not e:
                    raise MapError(self.path, here, "[postures, status, ...]")
                idx, e = postures_index(e[0], self.path, f"{here}[0]"), e[1:]
            else:
                idx = (all_modes[n] if n < len(all_modes) else (-1, -1, -1)) if legs else None
            modes.append(self.mode(idx, e, here))
        self.n_leaves += 1
        return Leaf(box, legs, modes, bits)

    def _modes(self, state, legs) -> list:
        """The posture indices of every mode of a leg state, in product order (once per state)."""
        if not legs:
            return [None]
        got = self._state_modes.get(state)
        if got is None:
            opens = [[c for c in cells if c.kind != CellKind.FREE] for cells in legs]
            got = self._state_modes[state] = list(product(*(range(len(o)) for o in opens)))
        return got

    def mode(self, idx, e, key) -> ModeResult:
        status = _STATUS_OF.get(e[0]) if e and isinstance(e[0], str) else None
        if status is None:
            raise MapError(self.path, f"{key}[0]", f"a status in {tuple(map(str, STATUSES))}, got {_show(e[:1])}")
        if status == Status.REGULAR:
            _array(e, self.path, key, 3, "entries [status, sign, proof]")
            proof = self.ref(self.proofs, e[2], f"{key}[2]")
            return ModeResult(idx, status, integer(e[1], self.path, f"{key}[1]", -1, 1), proof=proof)
        if status == Status.TYPE2:
            _array(e, self.path, key, 2, "entries [status, witnesses]")
            proofs = []
            for w, item in enumerate(_array(e[1], self.path, f"{key}[1]", 2, "witnesses")):
                here = f"{key}[1][{w}]"
                p, s, roots = _array(item, self.path, here, 3, "entries [pose, sign, roots]")
                proofs.append(PointProof(pose(p, self.path, f"{here}[0]"), integer(s, self.path, f"{here}[1]", -1, 1),
                                         self._pairs(roots, f"{here}[2]")))
            return ModeResult(idx, status, witness=tuple((p.pose, p.sign) for p in proofs), proof=tuple(proofs))
        if status == Status.UNREACHABLE and len(e) != 1:
            _array(e, self.path, key, 3, "entries [status] or [status, leg, hull]")
            leg = integer(e[1], self.path, f"{key}[1]", 0, 2)
            return ModeResult(idx, status, proof=StrokeProof(leg, interval(e[2], self.path, f"{key}[2]")))
        _array(e, self.path, key, 1, "entries [status]")
        return ModeResult(idx, status)


def stream_map(path) -> tuple[MapHead, "object"]:
    """(head, leaves): the map's head and an iterator over its leaves, read a record at a time.

    Only the shared tables and one leaf are in memory at once, so a map need
    not fit in memory; the iterator raises MapError where the file is damaged
    or ends early.  ``.npz`` maps are read by their arrays.
    """
    if str(path).endswith(".npz"):
        return stream_npz(path)
    path = Path(path)
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise MapError(path, "(file)", f"a readable map ({type(exc).__name__})") from None
    first = fh.readline(1_000_000)
    if first.lstrip().startswith(b"{") and not first.rstrip().endswith(b"}"):
        fh.close()                       # one JSON document over many lines: a /1 map, or not ours
        raise _schema_error(path, _sniff_schema(path))
    head = read_head(_json(first, path, "(head)"), path)
    counts = {} if head.raw.get("counts") is None else _table(head.raw["counts"], path, "counts")
    if counts.get("leaves") is not None:
        integer(counts["leaves"], path, "counts.leaves", 0)

    def leaves():
        reader = _Reader(head)
        with fh:
            for n, line in enumerate(fh, start=1):
                if not line.strip():
                    continue
                leaf = reader.record(_json(line, path, f"record {n}"), n)
                if leaf is not None:
                    yield leaf
        expected = counts.get("leaves")
        if isinstance(expected, int) and reader.n_leaves != expected:
            raise MapError(path, "(file)", f"{expected} leaves, found {reader.n_leaves} (the file is "
                           + ("truncated)" if reader.n_leaves < expected else "not the one its head counts)"))
    return head, leaves()


def version1_head(path) -> tuple[Robot, Box, dict]:
    """The robot, X0 and settings of a ``pcr-region-map/1`` map (to certify them again: ``upgrade``)."""
    path = Path(path)
    head = []
    try:
        with open(path, "rb") as fh:
            for line in fh:
                if line.rstrip(b"\r\n") == b' "leaves": [':
                    break
                head.append(line)
                if len(head) > 100_000:
                    break
    except OSError as exc:
        raise MapError(path, "(file)", f"a readable map ({type(exc).__name__})") from None
    doc = _json(b"".join(head).rstrip().rstrip(b",") + b"}", path, "(head)")
    if not isinstance(doc, dict) or doc.get("schema") != "pcr-region-map/1":
        raise MapError(path, "schema", '"pcr-region-map/1" (upgrade reads version 1 maps)')
    robot = robot_from_map(doc.get("robot"), path)
    root = Box(*box_bounds(doc.get("X0"), path, "X0"))
    settings = _table((_table(doc.get("engine"), path, "engine")).get("settings") or {}, path, "engine.settings")
    settings["eps"] = list(numbers(doc.get("eps"), path, "eps", 3))
    return robot, root, settings


def _sniff_schema(path) -> str | None:
    try:
        with open(path, "rb") as fh:
            m = re.search(rb'"schema"\s*:\s*"([^"]*)"', fh.read(4096))
    except OSError:
        return None
    return m.group(1).decode(errors="replace") if m else None


@few_collections()               # and read back into objects
def load_map(path) -> RegionMap:
    """Read a map file into memory (MapError, one line, if it is not a valid map)."""
    head, leaves = stream_map(path)
    return RegionMap(**vars(head), leaves=list(leaves))


# -- the binary, columnar form ------------------------------------------------------------------
#
# The same records as arrays (numpy .npz, compressed): strings (paths) as one byte buffer with
# offsets, every list as a flat array with offsets, floats as float64 (exact), small integers as
# int8/int32.  The head is the same JSON as the first line of the JSON form.

def _offsets(rows):
    """Where each of a list of lists starts in their concatenation (and where the last ends)."""
    offsets = np.zeros(len(rows) + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([len(r) for r in rows])
    return offsets


def _flat(rows, dtype):
    """A list of lists as (values, offsets)."""
    return np.array([v for r in rows for v in r], dtype=dtype), _offsets(rows)


def _nan_pairs(rows, n: int):
    """Optional lists of n (lo, hi) pairs as an (m, n, 2) float array, NaN where absent."""
    out = np.full((len(rows), n, 2), np.nan)
    for i, r in enumerate(rows):
        if r is not None:
            out[i] = r
    return out


_KIND_CODE = {k: i for i, k in enumerate(KINDS)}
_STATUS_CODE = {s: i for i, s in enumerate(STATUSES)}


def write_npz(path, m: RegionMap) -> None:
    """The map as compressed columns (see the README's map section, field by field)."""
    t, leaves = encode(m.leaves, m.selection is not None)
    # the leg's own boxes, then the pose boxes (cells proven over a pose box itself), numbered in that order
    legboxes = [W for W in t.legboxes if not is_pose_frame(W.lo)]
    poseboxes = [W for W in t.legboxes if is_pose_frame(W.lo)]
    numbered = {W: n for n, W in enumerate(legboxes + poseboxes)}
    cells = list(t.cells)
    arrays = {"head": np.frombuffer(json.dumps(head_document(m)).encode(), dtype=np.uint8)}
    dim = LEGS[m.robot.design].leg_dim
    arrays["legbox_lo"] = np.array([W.lo for W in legboxes], dtype=float).reshape(-1, dim)
    arrays["legbox_hi"] = np.array([W.hi for W in legboxes], dtype=float).reshape(-1, dim)
    if poseboxes:
        arrays["posebox_lo"] = np.array([W.lo for W in poseboxes], dtype=float).reshape(-1, POSE_DIM)
        arrays["posebox_hi"] = np.array([W.hi for W in poseboxes], dtype=float).reshape(-1, POSE_DIM)
    arrays["cell_leg"] = np.array([leg for leg, _ in cells], dtype=np.int8)
    arrays["cell_k"] = np.array([(c.lo, c.hi) for _, c in cells], dtype=float).reshape(-1, 2)
    arrays["cell_kind"] = np.array([_KIND_CODE[c.kind] for _, c in cells], dtype=np.int8)
    arrays["cell_sign"] = np.array([c.sign for _, c in cells], dtype=np.int8)
    arrays["cell_over"] = np.array([-1 if c.over is None else numbered[c.over] for _, c in cells], dtype=np.int32)
    arrays["cell_hull"] = np.array([c.tight or (np.nan, np.nan) for _, c in cells], dtype=float).reshape(-1, 2)
    arrays["cell_cuts"], arrays["cell_cuts_offsets"] = _flat([c.cuts for _, c in cells], float)
    wit = [(n, w) for n, (_, c) in enumerate(cells) for w in (c.witness or ())]
    arrays["witness_cell"] = np.array([n for n, _ in wit], dtype=np.int32)
    arrays["witness_pose"] = np.array([w.pose for _, w in wit], dtype=float).reshape(-1, 3)
    arrays["witness_count"] = np.array([w.count for _, w in wit], dtype=np.int32)
    arrays["witness_cuts"], arrays["witness_cuts_offsets"] = _flat([w.cuts for _, w in wit], float)
    states = list(t.states)
    for i in range(3):
        arrays[f"state_leg{i + 1}"], arrays[f"state_leg{i + 1}_offsets"] = _flat([s[i] for s in states], np.int32)
    proofs = list(t.proofs)
    arrays["proof_path"], arrays["proof_path_offsets"] = _strings([p.path for p in proofs])
    arrays["proof_cells"] = np.array([[-1] * 3 if p.cells is None else [t.cells[(i, c)] for i, c in enumerate(p.cells)]
                                      for p in proofs], dtype=np.int32).reshape(-1, 3)
    arrays["proof_sign"] = np.array([p.sign for p in proofs], dtype=np.int8)
    arrays["proof_precision"] = np.array([p.precision for p in proofs], dtype=np.int32)
    pieces = [q for p in proofs for q in p.pieces]
    arrays["proof_pieces_offsets"] = _offsets([p.pieces for p in proofs])
    arrays["piece_path"], arrays["piece_path_offsets"] = _strings([q.path for q in pieces])
    arrays["piece_hulls"] = _nan_pairs([q.hulls for q in pieces], 3)
    arrays["piece_roots"] = _nan_pairs([q.roots for q in pieces], 3)
    arrays["leaf_path"], arrays["leaf_path_offsets"] = _strings([r[1] for r in leaves])
    arrays["leaf_state"] = np.array([-1 if r[2] is None else r[2] for r in leaves], dtype=np.int32)
    arrays["leaf_precision"] = np.array([r[3] for r in leaves], dtype=np.int32)
    modes = [(lf, mode) for lf in m.leaves for mode in lf.modes]
    arrays["leaf_modes_offsets"] = _offsets([lf.modes for lf in m.leaves])
    arrays["mode_status"] = np.array([_STATUS_CODE[md.status] for _, md in modes], dtype=np.int8)
    arrays["mode_sign"] = np.array([md.sign for _, md in modes], dtype=np.int8)
    arrays["mode_proof"] = np.array([t.proofs[md.proof] if md.status == Status.REGULAR else -1 for _, md in modes],
                                    dtype=np.int32)
    if m.selection is not None:
        arrays["mode_postures"] = np.array([md.postures for _, md in modes], dtype=np.int32).reshape(-1, 3)
    points = [(n, p) for n, (_, md) in enumerate(modes) if md.status == Status.TYPE2 for p in md.proof]
    arrays["point_mode"] = np.array([n for n, _ in points], dtype=np.int32)
    arrays["point_pose"] = np.array([p.pose for _, p in points], dtype=float).reshape(-1, 3)
    arrays["point_sign"] = np.array([p.sign for _, p in points], dtype=np.int8)
    arrays["point_roots"] = _nan_pairs([p.roots for _, p in points], 3)
    strokes = [(n, md.proof) for n, (_, md) in enumerate(modes) if md.status == Status.UNREACHABLE and md.proof]
    if strokes:     # maps with no unreachable mode proven on a hull of its own have none
        arrays["stroke_mode"] = np.array([n for n, _ in strokes], dtype=np.int32)
        arrays["stroke_leg"] = np.array([p.leg for _, p in strokes], dtype=np.int8)
        arrays["stroke_hull"] = np.array([p.hull for _, p in strokes], dtype=float).reshape(-1, 2)

    def write(fh):
        np.savez_compressed(fh, **arrays)
    atomic_write(Path(path), write)


def _strings(items):
    data = "".join(items).encode()
    offsets = np.zeros(len(items) + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([len(s) for s in items])
    return np.frombuffer(data, dtype=np.uint8).copy(), offsets


def _string(buf, offsets, i) -> str:
    return bytes(buf[offsets[i]:offsets[i + 1]]).decode()


_FLOAT_ARRAYS = frozenset({"legbox_lo", "legbox_hi", "posebox_lo", "posebox_hi",
                           "cell_k", "cell_hull", "cell_cuts", "witness_pose", "witness_cuts",
                           "piece_hulls", "piece_roots", "point_pose", "point_roots", "stroke_hull"})


def stream_npz(path):
    """(head, leaves) of a map in the columnar form; the records are rebuilt and checked as from JSON lines."""
    path = Path(path)
    try:
        z = np.load(path, allow_pickle=False)
        a = {k: z[k] for k in z.files}
    except (OSError, ValueError, KeyError, EOFError) as exc:   # zipfile.BadZipFile is an OSError? no: ValueError
        raise MapError(path, "(file)", f"a readable .npz map ({type(exc).__name__})") from None
    except Exception as exc:       # a damaged zip
        raise MapError(path, "(file)", f"a readable .npz map ({type(exc).__name__})") from None
    if "head" not in a:
        raise MapError(path, "head", "the map's head (the array is missing)")
    if a["head"].dtype != np.uint8 or a["head"].ndim != 1:     # bytes() of a 0-d integer array allocates that many
        raise MapError(path, "head", f"the map's head as JSON bytes (a 1-D uint8 array), got {a['head'].dtype} "
                       f"of shape {a['head'].shape}")
    head = read_head(_json(a["head"].tobytes(), path, "head"), path)

    checked: set = set()

    def get(key):
        if key not in a:
            raise MapError(path, key, "an array of the map (it is missing)")
        v = a[key]
        if key in checked:
            return v
        floats = key in _FLOAT_ARRAYS      # int() of a float column's inf, of a complex, ... is no integer
        if v.dtype.kind not in ("f" if floats else "iu"):
            raise MapError(path, key, f"an array of {'floats' if floats else 'integers'}, got {v.dtype}")
        if key.endswith("_offsets"):       # else a negative or decreasing offset reads other rows' values
            n = _OFFSETS_INTO.get(key, lambda: len(get(key[:-len("_offsets")])))()
            if v.ndim != 1 or not len(v) or v[0] != 0 or v[-1] != n or np.any(np.diff(v) < 0):
                raise MapError(path, key, f"offsets from 0 to {n}, never decreasing")
        checked.add(key)
        return v

    _OFFSETS_INTO = {"proof_pieces_offsets": lambda: len(get("piece_path_offsets")) - 1,
                     "leaf_modes_offsets": lambda: len(get("mode_status"))}

    def f(v):
        v = float(v)
        return v

    def pairs(arr):
        return None if np.isnan(arr).all() else tuple((f(lo), f(hi)) for lo, hi in arr)

    def records():
        for lo, hi in zip(get("legbox_lo"), get("legbox_hi")):
            yield ["B", [f(v) for v in lo], [f(v) for v in hi]]
        if "posebox_lo" in a or "posebox_hi" in a:     # maps with no cell over a pose box have none
            for lo, hi in zip(get("posebox_lo"), get("posebox_hi")):
                yield ["B", [f(v) for v in lo], [f(v) for v in hi]]
        wc, wp, wn = get("witness_cell"), get("witness_pose"), get("witness_count")
        cuts, cut_off = get("witness_cuts"), get("witness_cuts_offsets")
        by_cell: dict = {}
        for n in range(len(wc)):
            by_cell.setdefault(int(wc[n]), []).append([[f(v) for v in wp[n]], int(wn[n]),
                                                        [f(v) for v in cuts[cut_off[n]:cut_off[n + 1]]]])
        for n in range(len(get("cell_leg"))):
            k = get("cell_k")[n]
            hull = get("cell_hull")[n]
            over = int(get("cell_over")[n])
            kind = int(get("cell_kind")[n])
            if not 0 <= kind < len(KINDS):
                raise MapError(path, f"cell_kind[{n}]", f"a cell kind code below {len(KINDS)}")
            cc, cco = get("cell_cuts"), get("cell_cuts_offsets")
            yield ["C", int(get("cell_leg")[n]), f(k[0]), f(k[1]), str(KINDS[kind]), int(get("cell_sign")[n]),
                   None if over < 0 else over, None if np.isnan(hull).any() else [f(hull[0]), f(hull[1])],
                   by_cell.get(n), [f(v) for v in cc[cco[n]:cco[n + 1]]]]
        legs = [(get(f"state_leg{i}"), get(f"state_leg{i}_offsets")) for i in (1, 2, 3)]
        for n in range(len(legs[0][1]) - 1):
            yield ["L", *[[int(v) for v in vals[off[n]:off[n + 1]]] for vals, off in legs]]
        pp, ppo = get("proof_path"), get("proof_path_offsets")
        qo = get("proof_pieces_offsets")
        qp, qpo, qh, qr = get("piece_path"), get("piece_path_offsets"), get("piece_hulls"), get("piece_roots")
        for n in range(len(get("proof_sign"))):
            cells = [int(v) for v in get("proof_cells")[n]]
            pieces = [[_string(qp, qpo, q), _listed(pairs(qh[q])), _listed(pairs(qr[q]))]
                      for q in range(int(qo[n]), int(qo[n + 1]))]
            yield ["P", _string(pp, ppo, n), None if cells[0] < 0 else cells, int(get("proof_sign")[n]),
                   int(get("proof_precision")[n]), pieces]
        lp, lpo, mo = get("leaf_path"), get("leaf_path_offsets"), get("leaf_modes_offsets")
        status, msign, mproof = get("mode_status"), get("mode_sign"), get("mode_proof")
        postures = get("mode_postures") if "mode_postures" in a else None
        pm, ppose, psign, proots = get("point_mode"), get("point_pose"), get("point_sign"), get("point_roots")
        points: dict = {}
        for n in range(len(pm)):
            points.setdefault(int(pm[n]), []).append([[f(v) for v in ppose[n]], int(psign[n]),
                                                      _listed(pairs(proots[n]))])
        strokes: dict = {}
        if "stroke_mode" in a or "stroke_leg" in a or "stroke_hull" in a:
            sm, sl, sh = get("stroke_mode"), get("stroke_leg"), get("stroke_hull")
            for n in range(len(sm)):
                strokes[int(sm[n])] = [int(sl[n]), [f(v) for v in sh[n]]]
        for n in range(len(get("leaf_state"))):
            modes = []
            for j in range(int(mo[n]), int(mo[n + 1])):
                code = int(status[j])
                if not 0 <= code < len(STATUSES):
                    raise MapError(path, f"mode_status[{j}]", f"a status code below {len(STATUSES)}")
                s = STATUSES[code]
                e = [str(s), int(msign[j]), int(mproof[j])] if s == Status.REGULAR else \
                    [str(s), points.get(j, [])] if s == Status.TYPE2 else [str(s), *strokes.get(j, ())]
                modes.append([[int(v) for v in postures[j]], *e] if postures is not None else e)
            state = int(get("leaf_state")[n])
            yield ["F", _string(lp, lpo, n), None if state < 0 else state, int(get("leaf_precision")[n]), modes]

    def leaves():
        reader = _Reader(head)
        try:
            for n, r in enumerate(records(), start=1):
                leaf = reader.record(r, n)
                if leaf is not None:
                    yield leaf
        except (IndexError, ValueError, TypeError) as exc:
            if isinstance(exc, MapError):
                raise
            raise MapError(path, "(arrays)", f"consistent arrays ({type(exc).__name__}: {exc})") from None
    return head, leaves()


def _listed(pairs):
    return None if pairs is None else [list(p) for p in pairs]
