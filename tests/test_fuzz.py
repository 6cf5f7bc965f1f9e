"""Hostile input: mutated robot files and region maps end in one line, or a valid result.

Every malformed, truncated, wrong-typed, huge or non-finite input to the robot
file loader (``pcr-certify ik``) and to the map reader behind ``verify``,
``query``, ``report --no-verify`` and ``plot`` must end in exactly one line
on stderr and exit status 2 (``pcr-certify: error: <file>: <key>: expected
...``), or, for the verifier, one ``pcr-certify: REJECTED <file>: ...`` line
and exit status 1 when the map is well formed but a claim is false, or in a
valid result: never a traceback, never a hang.

Maps are ``pcr-region-map/2``, fuzzed in both forms: JSON lines (the head,
then ``B``/``C``/``L``/``P``/``F`` records) and the ``.npz`` columns.  The
mutations start from small real maps made by the engine once per module:
deleted, extra and wrong-typed entries in every kind of record and in the
head, references to rows that do not exist or come later, huge and
non-finite numbers, booleans for integers, duplicated, reordered and dropped
lines, wrong tags, bytes cut or replaced (invalid UTF-8), and npz files with
arrays missing, of the wrong dtype or shape, or with offsets out of range.

A mutated map the verifier accepts is checked further: if what it claims
differs from what the engine wrote, an independent float oracle samples the
claims (leaf tiling, free and posture cells, det J's sign on regular leaves,
type2 witnesses); a contradiction would be a soundness bug, and some
mutations (a regular mode's or a sign proof's sign flipped) are false by
construction and must be rejected.
"""

from __future__ import annotations

import copy
import datetime
import io
import json
import math
import os
import tomllib
import warnings
import zipfile
from dataclasses import dataclass
from fractions import Fraction
from itertools import product

import numpy as np
import pytest
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st
from pcr_certify.certify.box import Box
from pcr_certify.certify.data import KINDS, STATUSES, CellKind, Status, open_cells
from pcr_certify.cli import main
from pcr_certify.jobs import certify_robot
from pcr_certify.regions import report as report_module
from pcr_certify.regions.mapfile import SCHEMA, load_map, write_map
from pcr_certify.regions.robot_file import RobotFileError, load_robot
from pcr_certify.symbolic import _generated
from pcr_certify.symbolic.numeric import NUMPY, SCALAR, leg_function
from pcr_certify.symbolic.postures import leg_roots

from tests.helpers import EXAMPLES

# PCR_FUZZ_SCALE=20 runs twenty times the examples (a longer hunt; the default keeps the file near two minutes)
SCALE = float(os.environ.get("PCR_FUZZ_SCALE", "1"))
FUZZ = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                                   HealthCheck.data_too_large, HealthCheck.large_base_example])
EXAMPLE_NAMES = sorted(p.name for p in EXAMPLES.glob("3-*.toml"))
ORIGINAL_TEXT = {n: (EXAMPLES / n).read_bytes() for n in EXAMPLE_NAMES}
ORIGINAL_DATA = {n: tomllib.loads(t.decode()) for n, t in ORIGINAL_TEXT.items()}


def examples(n: int) -> int:
    return max(1, int(n * SCALE))


class Raw(str):
    """A token written verbatim into the TOML or JSON text (what the writers cannot say)."""

    def __repr__(self):
        return f"Raw({str.__repr__(self[:12])}... {len(self)} chars)" if len(self) > 20 else f"Raw({str.__repr__(self)})"


# -- a tiny TOML writer: everything as inline values -----------------------------------------

def _toml_string(s: str) -> str:
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif " " <= ch <= "~":
            out.append(ch)
        elif ord(ch) <= 0xFFFF:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(f"\\U{ord(ch):08X}")
    return '"' + "".join(out) + '"'


def _toml_value(v) -> str:
    if isinstance(v, Raw):
        return str(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, (datetime.datetime, datetime.date, datetime.time)):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_string(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def toml_dumps(doc: dict) -> str:
    return "".join(f"{_toml_string(k)} = {_toml_value(v)}\n" for k, v in doc.items())


# -- mutations of nested data ------------------------------------------------------------------

def _paths(obj, prefix=()):
    yield prefix
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    for k, v in items:
        yield from _paths(v, prefix + (k,))


def _get(obj, path):
    for k in path:
        obj = obj[k]
    return obj


FACTORS = (-1.0, 0.0, 2.0, 0.5, 1e300, -1e300, 1e-300)


def _scaled(v, factor):
    """A number (or a number written as a string, as maps do) times a factor, of the same type."""
    if isinstance(v, bool):
        return not v
    if isinstance(v, int):     # exactly, however large
        return {-1.0: -v, 0.0: 0, 2.0: 2 * v, 0.5: v // 2, 1e300: v * 10 ** 300, -1e300: -v * 10 ** 300,
                1e-300: v // 10 ** 300}[factor]
    if isinstance(v, float):
        return v * factor
    return repr(float(v) * factor)


def _is_number(v) -> bool:
    if isinstance(v, (int, float)):
        return True
    if isinstance(v, str):
        try:
            return math.isfinite(float(v))
        except ValueError:
            return False
    return False


@st.composite
def mutated(draw, doc, values, max_steps=3):
    """doc after one to three random edits at random paths: replace, delete, add a key, append, cut, scale."""
    doc = copy.deepcopy(doc)
    log = []
    for _ in range(draw(st.integers(1, max_steps))):
        path = draw(st.sampled_from(list(_paths(doc))))
        target = _get(doc, path)
        ops = ["replace", "delete"] if path else []
        if isinstance(target, dict):
            ops.append("add key")
        if isinstance(target, list):
            ops += ["append", "cut"]
        if path and _is_number(target):
            ops += ["scale", "scale"]
        op = draw(st.sampled_from(ops))
        parent, key = (_get(doc, path[:-1]), path[-1]) if path else (None, None)
        if op == "replace":
            parent[key] = copy.deepcopy(draw(values))
        elif op == "delete":
            del parent[key]
        elif op == "add key":
            path = path + (draw(st.text(min_size=1, max_size=6)),)
            target[path[-1]] = copy.deepcopy(draw(values))
        elif op == "append":
            target.append(copy.deepcopy(draw(values)))
        elif op == "cut":
            del target[draw(st.integers(0, len(target))):]
        else:
            parent[key] = _scaled(target, draw(st.sampled_from(FACTORS)))
        log.append((op, path, None if op in ("delete", "cut") else _short(_get(doc, path))))
    return doc, log


def _short(v):
    text = repr(v)
    return text if len(text) < 80 else text[:77] + "..."


@st.composite
def byte_damage(draw, text: bytes):
    """The file's bytes cut at a random offset, or with a random slice replaced by random bytes."""
    if draw(st.booleans()):
        return text[:draw(st.integers(0, len(text)))]
    i = draw(st.integers(0, len(text)))
    j = draw(st.integers(i, min(len(text), i + 8)))
    junk = draw(st.one_of(st.binary(min_size=1, max_size=8),
                          st.sampled_from([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x00", b"\xef\xbb\xbf", b"\n"])))
    return text[:i] + junk + text[j:]


# -- the CLI, in process -------------------------------------------------------------------

def run_cli(capsys, argv):
    capsys.readouterr()
    code = main([str(a) for a in argv])   # any exception escaping main is a failure of this test
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), f"expected one line on stderr, got {err!r}"
    err.encode("utf-8")     # printable on a UTF-8 terminal: no lone surrogates
    return lines[0]


# -- robot files -------------------------------------------------------------------------

WHEN = datetime.datetime(1979, 5, 27, 7, 32, tzinfo=datetime.timezone.utc)
ROBOT_SPECIAL = [
    10 ** 400, -10 ** 400, 2 ** 64, -1, 0, 1, 3, float("nan"), float("inf"), float("-inf"), -0.0, 0.0, 1e308,
    -1e308, 5e-324, 1e-300, 1e300, 1e30, 1e-30, True, False, "", "x", "3-RFR", "3-FRR", "nan", "0.1",
    "line\nbreak", "\u2028\x1b[31m\x00\x7f", [], {}, [[]], [{}], [0.1], [0.1, 0.2], [0.1, 0.2, 0.3], [0.1] * 4,
    [float("nan")] * 2, [float("inf"), 1.0], [1.0, -1.0], [-1.0, 1.0], [-1e308, 1e308], [-1e-300, 1e-300],
    [0.0, 0.0, 0.0], [1e308, 1e308, 1e308], [-0.05, 0.05], [True, False], ["a", "b", "c"], {"x": 1},
    {"a": {"b": [1, {"c": 2}]}}, WHEN, datetime.date(2024, 1, 1), [WHEN] * 3,
    {"a": [0.2, 0.0], "b": [0.05, 0.0], "link_length": 0.1},
    Raw("1" + "0" * 5000), Raw("[" * 3000 + "]" * 3000), Raw("{a = " * 3000 + "1" + "}" * 3000),
]
_robot_scalars = st.one_of(st.integers(), st.floats(), st.booleans(), st.text(max_size=8))
robot_values = st.one_of(st.sampled_from(ROBOT_SPECIAL), _robot_scalars, st.lists(_robot_scalars, max_size=4),
                         st.dictionaries(st.text(max_size=5), _robot_scalars, max_size=3))


def _finite_json(text):
    def refuse(token):
        raise AssertionError(f"ik answered {token} for a robot the loader accepted")
    return json.loads(text, parse_constant=refuse)


def check_robot_file(path, capsys):
    """ik on the file: 0, or 2 with one line naming the file; load_robot agrees, raising only RobotFileError.

    A robot that loads gets finite numbers from ik, and no float warnings (overflow) on the way.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        code, _, err = run_cli(capsys, ["ik", path, "--pose", "0", "0", "0"])
        assert code in (0, 2)
        try:
            load_robot(path)
        except RobotFileError as exc:
            assert code == 2
            line = one_line(err)
            assert line == f"pcr-certify: error: {exc}"
            assert line.startswith(f"pcr-certify: error: {path}: ") and ": expected " in line
        else:
            assert code == 0
            code, out, _ = run_cli(capsys, ["ik", path, "--pose", "0", "0", "0", "--json"])
            assert code == 0
            _finite_json(out)


def test_toml_writer_round_trips_the_examples():
    for name, data in ORIGINAL_DATA.items():
        assert tomllib.loads(toml_dumps(data)) == data, name


@settings(max_examples=int(200 * SCALE), **FUZZ)
@given(data=st.data())
def test_mutated_robot_file_is_one_line_or_loads(data, tmp_path, capsys):
    name = data.draw(st.sampled_from(EXAMPLE_NAMES))
    doc, log = data.draw(mutated(ORIGINAL_DATA[name], robot_values))
    note(f"{name}: {log}")
    text = toml_dumps(doc)
    path = tmp_path / "robot.toml"
    path.write_text(text, encoding="utf-8")
    check_robot_file(path, capsys)


@settings(max_examples=int(100 * SCALE), **FUZZ)
@given(data=st.data())
def test_damaged_robot_file_bytes_are_one_line_or_load(data, tmp_path, capsys):
    name = data.draw(st.sampled_from(EXAMPLE_NAMES))
    text = data.draw(byte_damage(ORIGINAL_TEXT[name]))
    note(f"{name}: {text!r}")
    path = tmp_path / "robot.toml"
    path.write_bytes(text)
    check_robot_file(path, capsys)


@pytest.mark.parametrize("text", [
    "design = 1" + "0" * 5000,                                 # an integer Python refuses to convert
    "design = " + "[" * 5000 + "]" * 5000,                     # nesting deeper than the recursion limit
    'design = "3-RFR"\n"a\\nb\\u2028c" = 1\n',                 # a key that would break the line
    ORIGINAL_TEXT["3-RFR.toml"].decode().replace("base_radius = 0.20", "base_radius = 1" + "0" * 400),  # 10**400
    ORIGINAL_TEXT["3-RFR.toml"].decode().replace("[workspace]", "[workspace]\n\"x\\ny\" = 1"),  # a key with a newline
])
def test_hostile_robot_file_cases(text, tmp_path, capsys):
    path = tmp_path / "robot.toml"
    path.write_text(text)
    with pytest.raises(RobotFileError):
        load_robot(path)
    check_robot_file(path, capsys)


# -- region maps: the real maps the mutations start from -----------------------------------------

def _about(centre, half) -> Box:
    return Box(tuple(c - h for c, h in zip(centre, half)), tuple(c + h for c, h in zip(centre, half)))


MAP_SPECS = {
    # name: (design, X0 (None: home +- 4 mm, 0.04 rad), eps as fractions of X0 per axis, options); each takes seconds
    # 3-FRR across a type II surface: two leaves, regular modes (sign proofs with cover pieces and root hulls),
    # type2 modes (witness poses with roots) and undecided ones
    "frr": ("3-FRR", Box((-0.0255, -0.0155, 0.29), (-0.02, -0.01, 0.4)), (1, 1, 0.5), {}),
    # 3-RFR across its folds: four leaves, four leg states, fold cells with root-count witnesses, type1 modes
    "rfr-fold": ("3-RFR", Box((0.015, 0.015, -0.05), (0.03, 0.03, 0.05)), (0.5, 0.5, 1), {}),
    # 3-PFR about home with a selection of modes (their postures written in every mode)
    "pfr": ("3-PFR", None, (0.25, 0.25, 0.25), {"postures": [(0, 0, 0), (1, 1, 1)]}),
    # 3-PRF about home with two sliders limited (one leaf): unreachable modes with stroke proofs, regular ones whose
    # strokes are proven on their sign proofs' hulls
    "prf-stroke": ("3-PRF", None, (0.25, 0.25, 0.25), {"stroke_limits": {0: (0.0, 0.2), 1: (-0.2, 0.0)}}),
    # a type2_only map of 3-RFR over its workspace: no legs, one mode a leaf, sign proofs without cells
    "rfr-type2": ("3-RFR", "workspace", (0.5, 0.5, 0.5), {"type2_only": True}),
}
TAGS = ("B", "C", "L", "P", "F")


@dataclass(repr=False)
class MapCase:
    name: str
    text: bytes              # the JSON lines file, as write_map wrote it
    npz: bytes               # the same map as .npz
    head: dict
    records: list            # the records after the head, parsed
    claims: tuple
    pose: tuple[float, float, float]   # a pose inside X0, for query

    def __repr__(self):
        return f"MapCase({self.name!r})"


def _box_for(robot, where) -> Box:
    if where is None:
        return _about(robot.home_pose, (0.004, 0.004, 0.04))
    if where == "workspace":
        return Box(*zip(*robot.workspace))
    return where


@pytest.fixture(scope="module")
def maps(tmp_path_factory):
    out = {}
    folder = tmp_path_factory.mktemp("fuzz-maps")
    for name, (design, where, fractions, options) in MAP_SPECS.items():
        robot = load_robot(EXAMPLES / f"{design}.toml")
        options = dict(options)
        if "stroke_limits" in options:
            robot = robot.with_stroke_limits(options.pop("stroke_limits"))
        box = _box_for(robot, where)
        m, _ = certify_robot(robot, box, tuple(w * f for w, f in zip(box.widths, fractions)), **options)
        path, npz = folder / f"{name}.json", folder / f"{name}.npz"
        write_map(path, m)
        write_map(npz, m)
        head, *records = [json.loads(line) for line in path.read_bytes().splitlines()]
        out[name] = MapCase(name, path.read_bytes(), npz.read_bytes(), head, records, claims_of(load_map(path)),
                            box.centre)
    return out


MAP_NAMES = list(MAP_SPECS)


# -- what a map claims, and an independent float oracle of it -----------------------------------

def claims_of(m) -> tuple:
    """What a map read into memory claims (not how it proves it): two maps that claim the same compare equal."""
    leaves = sorted(((lf.box.path, lf.box.lo, lf.box.hi,
                      tuple(tuple((c.lo, c.hi, c.kind, c.sign, c.tight) for c in cells) for cells in lf.legs),
                      tuple((md.postures, md.status, md.sign if md.status == Status.REGULAR else 0, md.witness)
                            for md in lf.modes)) for lf in m.leaves), key=lambda t: t[0])
    return (m.robot, m.root.lo, m.root.hi, m.selection, m.type2_only, m.split_ratio, leaves)


def _poses(box: Box):
    c = box.centre
    yield c
    yield from box.corners()
    for a in range(3):
        for t in (0.25, 0.75):
            p = list(c)
            p[a] = box.lo[a] + t * (box.hi[a] - box.lo[a])
            yield tuple(p)


def _g(leg, pose, k) -> float:
    return float(leg_function(leg.word, "closure_gradient")(SCALAR, *pose, k, *leg.parameters())[0])


def _det(robot, pose, kappas) -> tuple[float, float]:
    """det J and a scale for it (the product of the rows' norms, Hadamard's bound on |det J|), in floats."""
    rows, scale = [], 1.0
    for leg, k in zip(robot.legs, kappas):
        j1, j2, j3, _ = leg_function(leg.word, "row_entry")(NUMPY, *pose, k, *leg.parameters())
        rows += [float(j1), float(j2), float(j3)]
        scale *= math.hypot(float(j1), float(j2), float(j3))
    return float(_generated.det3(NUMPY, *rows)), scale


# Tolerances of the oracle (it reports only what floats contradict beyond their own error): roots come from
# the Chebyshev interpolant polished by Newton steps, good to ~1e-12 of the curvature range for the simple
# roots a posture cell holds, so a root within 1e-9 of the range of a cell's end is not held against the cell;
# det J is a 3x3 determinant of rows evaluated to ~1e-15 relative error, so |det J| below 1e-9 of the product
# of the rows' norms (which bounds |det J|) is no evidence of its sign.
ROOT_TOL = 1e-9
DET_TOL = 1e-9
# a stroke is a sum of a few products of lengths below 1 m with sines and cosines, each to ~1e-16, and moves by
# |ds/dk| < 1 m times the root's error (ROOT_TOL of a range below 130 1/m): within 1e-6 m of a limit it is no
# evidence of a side
STROKE_TOL = 1e-6


def float_contradiction(m) -> str | None:
    """An independent float check of a map's claims (a ``RegionMap``); a contradiction found is returned."""
    robot, root, leaves = m.robot, m.root, m.leaves
    # tiling: inside X0, pairwise disjoint interiors, volumes adding up
    for lf in leaves:
        if not all(a <= lo and hi <= b for a, lo, hi, b in zip(root.lo, lf.box.lo, lf.box.hi, root.hi)):
            return f"leaf {lf.box.path!r} sticks out of X0"
    for p, q in product(leaves, repeat=2):
        if p is not q and all(max(a, c) < min(b, d) for a, b, c, d in zip(p.box.lo, p.box.hi, q.box.lo, q.box.hi)):
            return f"leaves {p.box.path!r} and {q.box.path!r} overlap"
    if sum((lf.box.volume() for lf in leaves), Fraction(0)) != root.volume():
        return "leaf volumes do not add up to X0's"
    for lf in leaves:
        where = f"leaf {lf.box.path!r}"
        if m.type2_only:
            for md in lf.modes:
                if md.status == Status.REGULAR:
                    for pose in _poses(lf.box):
                        d, scale = _det(robot, pose, (0.0, 0.0, 0.0))
                        if abs(d) > DET_TOL * scale and (d > 0) != (md.sign > 0):
                            return f"{where}: det J = {d} at {pose}, claimed sign {md.sign}"
                elif md.status == Status.TYPE2:
                    for pose, s in md.witness:
                        d, scale = _det(robot, pose, (0.0, 0.0, 0.0))
                        if abs(d) > DET_TOL * scale and (d > 0) != (s > 0):
                            return f"{where}: det J = {d} at witness {pose}, claimed sign {s}"
            continue
        roots_at = {}
        for i, (leg, cells) in enumerate(zip(robot.legs, lf.legs)):
            k_lo, k_hi = leg.k_range
            tol = ROOT_TOL * (k_hi - k_lo)
            for pose in _poses(lf.box):
                roots = leg_roots(leg, pose, (k_lo, k_hi))
                for j, c in enumerate(cells):
                    inside = [r for r in roots if c.lo + tol < r < c.hi - tol]
                    if c.kind == CellKind.FREE:
                        if inside:
                            return f"{where} leg {i} cell {j}: free, but a root at k = {inside[0]} at {pose}"
                        g = _g(leg, pose, 0.5 * (c.lo + c.hi))
                        if abs(g) > 1e-9 and (g > 0) != (c.sign > 0):
                            return f"{where} leg {i} cell {j}: free of sign {c.sign}, but g = {g} at {pose}"
                    elif c.kind == CellKind.POSTURE:
                        near = [r for r in roots if c.lo - tol <= r <= c.hi + tol]
                        if len(near) != 1:
                            return f"{where} leg {i} cell {j}: posture, but roots {near} at {pose}"
                        t_lo, t_hi = c.tight or (c.lo, c.hi)
                        if not t_lo - tol <= near[0] <= t_hi + tol:
                            return f"{where} leg {i} cell {j}: root {near[0]} outside its hull {c.tight} at {pose}"
                        roots_at[(i, id(c), pose)] = near[0]
        opens = [open_cells(cells) for cells in lf.legs]
        for md in lf.modes:
            if md.status not in (Status.REGULAR, Status.TYPE2, Status.UNREACHABLE):
                continue
            cells = [opens[i][j] for i, j in enumerate(md.postures)]
            if md.status in (Status.REGULAR, Status.UNREACHABLE) and any(leg.stroke_limits for leg in robot.legs):
                for pose in _poses(lf.box):
                    strokes = [_stroke_within(leg, pose, roots_at[(i, id(c), pose)])
                               for i, (leg, c) in enumerate(zip(robot.legs, cells))]
                    if md.status == Status.REGULAR and False in strokes:
                        return f"{where} mode {md.postures}: a stroke outside its limits at {pose}, claimed regular"
                    if md.status == Status.UNREACHABLE and all(strokes):
                        return f"{where} mode {md.postures}: every stroke within its limits at {pose}, claimed unreachable"
            if md.status == Status.UNREACHABLE:
                continue
            if md.status == Status.REGULAR:
                for pose in _poses(lf.box):
                    d, scale = _det(robot, pose, [roots_at[(i, id(c), pose)] for i, c in enumerate(cells)])
                    if abs(d) > DET_TOL * scale and (d > 0) != (md.sign > 0):
                        return f"{where} mode {md.postures}: det J = {d} at {pose}, claimed sign {md.sign}"
            else:
                for pose, s in md.witness:
                    ks = []
                    for leg, c in zip(robot.legs, cells):
                        tol = ROOT_TOL * (leg.k_range[1] - leg.k_range[0])
                        near = [r for r in leg_roots(leg, pose, leg.k_range) if c.lo - tol <= r <= c.hi + tol]
                        if len(near) != 1:
                            return f"{where} mode {md.postures}: witness {pose}: roots {near} in a posture cell"
                        ks.append(near[0])
                    d, scale = _det(robot, pose, ks)
                    if abs(d) > DET_TOL * scale and (d > 0) != (s > 0):
                        return f"{where} mode {md.postures}: det J = {d} at witness {pose}, claimed sign {s}"
    return None


def _stroke_within(leg, pose, k) -> bool | None:
    """The leg's float stroke at the pose and root k inside its limits (None: within STROKE_TOL of one, no
    evidence either way)."""
    if leg.stroke_limits is None:
        return True
    s = float(leg_function(leg.word, "stroke_gradient")(NUMPY, *pose, k, *leg.parameters())[0])
    lo, hi = leg.stroke_limits
    if min(abs(s - lo), abs(s - hi)) <= STROKE_TOL:
        return None
    return lo < s < hi


# -- the CLI on a map file ----------------------------------------------------------------------

def _no_png(fig) -> bytes:
    """The report's pictures are built from the map, but not rasterised (8 PNGs: 10-25 s on the CI machine)."""
    return b""


def check_map_file(case: MapCase, path, capsys, *, false_claim=False, pictures=False, monkeypatch=None):
    """verify (0, 1 with one REJECTED line, or 2 with one line naming the file); query: its answer (0 in the home
    aspect, 3 not, 4 undecided) or 2 with one line.

    With ``pictures``, also ``report --no-verify`` and ``plot``: 0, or 2 with one line naming the file,
    exactly when verify's answer is 2 (all three read the map with the same reader).
    An accepted map that claims something else than the engine's is held to the float oracle.
    """
    code, out, err = run_cli(capsys, ["verify", path, "--workers", "1"])
    assert code in (0, 1, 2), (code, err)
    if code == 2:
        line = one_line(err)
        assert line.startswith(f"pcr-certify: error: {path}: ") and ": expected " in line, line
    elif code == 1:
        assert one_line(err).startswith(f"pcr-certify: REJECTED {path}: ")
    else:
        assert "verified" in out
        assert not false_claim, "the verifier accepted a false claim"
        m = load_map(path)
        if claims_of(m) != case.claims:
            why = float_contradiction(m)
            assert why is None, f"the verifier accepted a map whose claims floats contradict: {why}"
    verify_code = code
    code, out, err = run_cli(capsys, ["query", path, "--pose", *case.pose])
    assert code in (0, 2, 3, 4), (code, err)
    if code == 2:
        line = one_line(err)
        assert line.startswith(f"pcr-certify: error: {path}: ") and ": expected " in line, line
    else:
        assert out.startswith("pose ") and "\nleaf " in out
    if not pictures:
        return
    monkeypatch.setattr(report_module, "_png", _no_png)
    html_out = path.parent / "report.html"
    code, out, err = run_cli(capsys, ["report", path, "--no-verify", "--out", html_out])
    assert code in (0, 1, 2), (code, err)
    assert (code == 2) == (verify_code == 2), (verify_code, code, err)
    if code == 2:
        assert one_line(err).startswith(f"pcr-certify: error: {path}: ")
    elif code == 1:       # the analysis met claims that contradict each other: only a false map has them
        assert verify_code == 1 and "; REJECTED: the map contradicts itself: " in out and html_out.exists()
    else:
        assert "verification not run" in out and html_out.exists()
    for kind, suffix in (("slice", "png"), ("singular", "svg")):
        picture = path.parent / f"picture.{suffix}"
        code, out, err = run_cli(capsys, ["plot", path, kind, "--out", picture])
        assert code in (0, 2), (code, err)
        if code == 2:
            assert one_line(err).startswith(f"pcr-certify: error: {path}: ")
        else:
            assert out.startswith(f"{kind} picture written") and picture.exists()
        if verify_code == 2:
            assert code == 2


def test_the_fuzzed_maps_verify_and_the_oracle_agrees(maps, tmp_path, capsys, monkeypatch):
    for case in maps.values():
        for suffix, data in (("json", case.text), ("npz", case.npz)):
            path = tmp_path / f"map.{suffix}"
            path.write_bytes(data)
            code, out, _ = run_cli(capsys, ["verify", path, "--workers", "1"])
            assert code == 0 and "verified" in out
            m = load_map(path)
            assert claims_of(m) == case.claims
            assert float_contradiction(m) is None, case.name
        check_map_file(case, path, capsys, pictures=True, monkeypatch=monkeypatch)
    # what the maps hold, so that every kind of record and claim is fuzzed
    tags = {r[0] for case in maps.values() for r in case.records}
    assert tags == set(TAGS)
    statuses = {md.status for case in maps.values() for lf in load_map_bytes(case, tmp_path).leaves for md in lf.modes}
    assert {Status.REGULAR, Status.TYPE2, Status.TYPE1, Status.UNDECIDED, Status.UNREACHABLE} <= statuses
    assert any(r[0] == "F" and any(e[0] == "unreachable" and len(e) == 3 for e in r[4])
               for case in maps.values() for r in case.records), "no unreachable mode with a stroke proof"
    assert any(m.status == Status.REGULAR for lf in load_map_bytes(maps["prf-stroke"], tmp_path).leaves
               for m in lf.modes), "no regular mode with stroke limits"
    kinds = {c.kind for case in maps.values() for lf in load_map_bytes(case, tmp_path).leaves
             for cells in lf.legs for c in cells}
    assert {CellKind.FREE, CellKind.POSTURE, CellKind.FOLD} <= kinds


def load_map_bytes(case, tmp_path):
    path = tmp_path / "read.json"
    path.write_bytes(case.text)
    return load_map(path)


def test_the_oracle_finds_false_claims(maps, tmp_path):
    """The oracle is not blind: a regular mode's sign flipped, a free cell called a posture, a leaf moved, a
    regular mode called unreachable and an unreachable one regular."""
    for name in ("frr", "pfr", "rfr-type2"):
        m = load_map_bytes(maps[name], tmp_path)
        md = next(md for lf in m.leaves for md in lf.modes if md.status == Status.REGULAR)
        md.sign = -md.sign
        assert "claimed sign" in float_contradiction(m), name
    m = load_map_bytes(maps["pfr"], tmp_path)
    leg = m.leaves[0].legs[0]
    j = next(j for j, c in enumerate(leg) if c.kind == CellKind.FREE)
    leg[j] = type(leg[j])(leg[j].lo, leg[j].hi, CellKind.POSTURE, 1, (leg[j].lo, leg[j].hi))
    assert "posture, but roots []" in float_contradiction(m)
    m = load_map_bytes(maps["rfr-type2"], tmp_path)
    a, b = m.leaves[:2]
    b.box = a.box
    assert "overlap" in float_contradiction(m)
    m.leaves.remove(b)
    assert "do not add up" in float_contradiction(m)
    for claimed, told in ((Status.REGULAR, "claimed unreachable"), (Status.UNREACHABLE, "claimed regular")):
        m = load_map_bytes(maps["prf-stroke"], tmp_path)
        md = next(md for lf in m.leaves for md in lf.modes if md.status == claimed)
        md.status = Status.UNREACHABLE if claimed == Status.REGULAR else Status.REGULAR
        assert told in float_contradiction(m)


# -- JSON lines: writing mutated records back ---------------------------------------------------

JSON_SPECIAL = [
    "nan", "NaN", "inf", "-inf", "Infinity", "-Infinity", "1e999", "1e-400", "-0.0", "0.0", "", " 0.1", "1_0",
    "0x10", "1e", ".", "\u0661", "+.5e-3", "regular", "type2", "undecided", "posture", "free", "fold", "abc", "aA",
    "B", "C", "L", "P", "F", "\n", "\ud800", "\x1b[31m", "x" * 10000, "abcABC" * 2000,
    10 ** 400, -10 ** 400, 2 ** 63, 2 ** 31, 0, 1, -1, 2, 3, 127, 0.5, 1.0, 1e308, -1e308, -0.0, 5e-324,
    float("nan"), float("inf"), float("-inf"), True, False, None, [], {}, [[]], [0], [0, 1], [1, 0], [0.0, 1.0],
    [0, 0, 0], [1, 1, 1], [-1, 0, 1], [[0, 1]] * 3, [[1, 0]] * 3, [[-1e308, 1e308]] * 3, [[0, 0, 0]], [[]] * 3,
    [True, False], [0] * 10000, [[[0.0, 0.0, 0.0], 1, []]] * 2, ["", [[0, 1]] * 3, None], {"a": 1},
    Raw("1" + "0" * 400), Raw("-1" + "0" * 400), Raw("1" + "0" * 5000), Raw("1e400"), Raw("-1e400"), Raw("-0"),
    Raw("NaN"), Raw("Infinity"), Raw("-Infinity"), Raw("[" * 100000 + "]" * 100000),
    Raw("[NaN, Infinity]"), Raw('"\\ud800"'),
]
# Integers between 1000 and 20000 are left out: as a precision (up to regions.mapfile.MAX_PRECISION) they are
# valid, and verify re-proves every claim at them, but slowly (8 leaves of 3-FRR at 5000 bits: 9 s), too slow for
# hundreds of drawn maps.  (Before 2026-12-22 verify never ended above 1066 bits: _F_series's float tail bound
# underflowed to 0; tests/test_interval.py now checks F there.)
HANGING_PRECISIONS = range(1000, 20000)
_json_scalars = st.one_of(st.integers().filter(lambda v: v not in HANGING_PRECISIONS), st.floats(), st.booleans(),
                          st.none(), st.text(max_size=8))
map_values = st.one_of(st.sampled_from(JSON_SPECIAL), _json_scalars, st.lists(_json_scalars, max_size=4),
                       st.dictionaries(st.text(max_size=5), _json_scalars, max_size=3))


def json_line(obj) -> bytes:
    """One JSON record, with Raw tokens put in verbatim and floats' NaN/Infinity as JSON's literals."""
    raws = []

    def swap(v):
        if isinstance(v, Raw):
            raws.append(str(v))
            return f"@@RAW{len(raws) - 1}@@"
        if isinstance(v, dict):
            return {k: swap(x) for k, x in v.items()}
        if isinstance(v, list):
            return [swap(x) for x in v]
        return v

    text = json.dumps(swap(obj), separators=(",", ":"))
    for i, token in enumerate(raws):
        text = text.replace(f'"@@RAW{i}@@"', token)
    return text.encode() + b"\n"


def map_text(head, records) -> bytes:
    return b"".join(json_line(r) for r in [head, *records])


def write_json_map(tmp_path, head, records):
    path = tmp_path / "map.json"
    path.write_bytes(map_text(head, records))
    return path


def test_the_writer_here_writes_what_write_map_writes(maps):
    for case in maps.values():
        assert map_text(case.head, case.records) == case.text


@st.composite
def record_mutation(draw, case: MapCase):
    """The map with one to three edits of one record (the head, or a record of a drawn tag)."""
    head, records = copy.deepcopy(case.head), copy.deepcopy(case.records)
    tag = draw(st.sampled_from(["head", *sorted({r[0] for r in records})]))
    if tag == "head":
        head, log = draw(mutated(head, map_values))
        return head, records, ("head", log)
    n = draw(st.sampled_from([n for n, r in enumerate(records) if r[0] == tag]))
    records[n], log = draw(mutated(records[n], map_values))
    return head, records, (f"record {n + 1} ({tag})", log)


@settings(max_examples=examples(160), **FUZZ)
@given(data=st.data())
def test_mutated_record_is_one_line_or_verified(maps, data, tmp_path, capsys):
    case = maps[data.draw(st.sampled_from(MAP_NAMES), label="map")]
    head, records, log = data.draw(record_mutation(case))
    note(f"{case.name}: {log}")
    check_map_file(case, write_json_map(tmp_path, head, records), capsys)


def reference_sites(head, records):
    """(where, table) of every row number a record holds: where as a path into the record list."""
    with_postures = (head.get("settings") or {}).get("postures") is not None
    for n, r in enumerate(records):
        if r[0] == "C" and r[6] is not None:
            yield (n, 6), "B"
        elif r[0] == "L":
            yield from (((n, i, j), "C") for i in (1, 2, 3) for j in range(len(r[i])))
        elif r[0] == "P" and r[2] is not None:
            yield from (((n, 2, i), "C") for i in range(3))
        elif r[0] == "F":
            if r[2] is not None:
                yield (n, 2), "L"
            for k, mode in enumerate(r[4]):
                e = mode[1:] if with_postures else mode
                if e[0] == "regular":
                    yield (n, 4, k, 3 if with_postures else 2), "P"


@st.composite
def reference_mutation(draw, case: MapCase):
    """A row number changed (to a row that does not exist, another row, a wrong type), or the row moved after its use."""
    head, records = copy.deepcopy(case.head), copy.deepcopy(case.records)
    (n, *inner), table = draw(st.sampled_from(list(reference_sites(head, records))))
    rows = [i for i, r in enumerate(records) if r[0] == table]
    parent = records[n]
    for k in inner[:-1]:
        parent = parent[k]
    old = parent[inner[-1]]
    how = draw(st.sampled_from(["missing", "another row", "wrong type", "row after its use"]))
    if how == "missing":
        parent[inner[-1]] = draw(st.sampled_from([-1, len(rows), len(rows) + 1, 2 ** 31, 2 ** 63, 10 ** 400]))
    elif how == "another row":
        parent[inner[-1]] = draw(st.integers(0, len(rows) - 1))
    elif how == "wrong type":
        parent[inner[-1]] = draw(st.sampled_from([True, False, float(old), str(old), None, [old], {"row": old},
                                                  Raw("NaN"), Raw(f"{old}e0"), Raw("1" + "0" * 400)]))
    else:
        row = records.pop(rows[old])
        records.insert(draw(st.integers(n, len(records))), row)
    return head, records, (n + 1, inner, table, old, how, parent[inner[-1]] if how != "row after its use" else None)


@settings(max_examples=examples(80), **FUZZ)
@given(data=st.data())
def test_bad_reference_is_one_line_or_verified(maps, data, tmp_path, capsys):
    case = maps[data.draw(st.sampled_from(MAP_NAMES), label="map")]
    head, records, log = data.draw(reference_mutation(case))
    note(f"{case.name}: {log}")
    check_map_file(case, write_json_map(tmp_path, head, records), capsys)


BAD_TAGS = ["X", "b", "f", "", "BB", "leaf", 0, 1, None, True, ["F"], {"tag": "F"}, "\u0392"]
JUNK_LINES = [b"[]", b"{}", b"null", b"0", b'"F"', b'["X"]', b'["F"]', b"[1]", b"[", b"]", b"  ", b"\t",
              b'{"schema": "pcr-region-map/2"}', b"\xff\xfe", b"\x00"]


@st.composite
def line_mutation(draw, case: MapCase):
    """The file's lines duplicated, reordered, dropped, joined, junk inserted or a record's tag changed."""
    lines = case.text.splitlines()
    log = []
    for _ in range(draw(st.integers(1, 3))):
        n = len(lines)
        op = draw(st.sampled_from(["duplicate", "swap", "drop", "move", "junk", "tag", "join", "crlf", "reverse"]))
        i = draw(st.integers(0, n - 1))
        j = draw(st.integers(0, n - 1))
        if op == "duplicate":
            lines.insert(j, lines[i])
        elif op == "swap":
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "drop" and n > 1:
            del lines[i]
        elif op == "move":
            lines.insert(j, lines.pop(i))
        elif op == "junk":
            lines.insert(j, draw(st.sampled_from(JUNK_LINES)))
        elif op == "tag":
            try:
                record = json.loads(lines[i])
            except ValueError:
                continue
            if isinstance(record, list) and record:
                record[0] = draw(st.sampled_from(BAD_TAGS))
                lines[i] = json_line(record).rstrip(b"\n")
        elif op == "join" and i + 1 < n:
            lines[i:i + 2] = [lines[i] + lines[i + 1]]
        elif op == "crlf":
            lines = [line + b"\r" for line in lines]
        elif op == "reverse":
            lines = lines[:1] + lines[:0:-1]
        log.append((op, i, j))
    end = draw(st.sampled_from([b"\n", b"", b"\n\n"]))
    return b"\n".join(lines) + end, log


@settings(max_examples=examples(80), **FUZZ)
@given(data=st.data())
def test_reordered_lines_are_one_line_or_verified(maps, data, tmp_path, capsys):
    case = maps[data.draw(st.sampled_from(MAP_NAMES), label="map")]
    text, log = data.draw(line_mutation(case))
    note(f"{case.name}: {log}")
    path = tmp_path / "map.json"
    path.write_bytes(text)
    check_map_file(case, path, capsys)


@settings(max_examples=examples(80), **FUZZ)
@given(data=st.data())
def test_damaged_map_bytes_are_one_line_or_verified(maps, data, tmp_path, capsys):
    case = maps[data.draw(st.sampled_from(MAP_NAMES), label="map")]
    text = data.draw(byte_damage(case.text))
    note(f"{case.name}: ...{text[-200:]!r}")
    path = tmp_path / "map.json"
    path.write_bytes(text)
    check_map_file(case, path, capsys)


# -- claim mutations: a well-typed change to what the map claims -----------------------------

NUDGES = ("up", "down", 1 + 1e-12, 1 - 1e-9, 1 + 1e-6, 1 - 1e-3, 1.02, 0.5, 2.0, -1.0, 0)


def _nudged(v, how) -> float:
    v = float(v)
    if how == "up":
        return math.nextafter(v, math.inf)
    if how == "down":
        return math.nextafter(v, -math.inf)
    return v * how if how != 0 else 0.0


def _numbers_in(obj, prefix=()):
    """Paths of the numbers inside obj: JSON numbers (not booleans), and decimal strings (the robot's)."""
    if isinstance(obj, bool):
        return
    if isinstance(obj, (int, float)) or (isinstance(obj, str) and _is_number(obj)):
        yield prefix
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    for k, v in items:
        yield from _numbers_in(v, prefix + (k,))


def claim_fields(head, records):
    """(path, what) of every value in the map that carries a claim or its proof; paths start at 'head' or n."""
    yield from ((("head", "X0", a, b), "number") for a in range(3) for b in range(2))
    yield ("head", "settings", "split_ratio"), "number"
    for i, leg in enumerate(head["robot"]["legs"]):
        for p in _numbers_in(leg):
            yield ("head", "robot", "legs", i, *p), "number"
    with_postures = head["settings"].get("postures") is not None
    for n, r in enumerate(records):
        if r[0] == "B":
            yield from (((n, side, a), "number") for side in (1, 2) for a in range(len(r[side])))
        elif r[0] == "C":
            yield (n, 2), "number"
            yield (n, 3), "number"
            yield (n, 4), "kind"
            yield (n, 5), "sign"
            for p in _numbers_in(r[7:10]):
                yield (n, p[0] + 7, *p[1:]), "number"
        elif r[0] == "P":
            yield (n, 1), "path"
            yield (n, 3), "sign"
            for q, piece in enumerate(r[5]):
                yield (n, 5, q, 0), "path"
                for p in _numbers_in(piece[1:]):
                    yield (n, 5, q, p[0] + 1, *p[1:]), "number"
        elif r[0] == "F":
            yield (n, 1), "path"
            for k, mode in enumerate(r[4]):
                o = 1 if with_postures else 0
                if with_postures:
                    yield (n, 4, k, 0, 0), "index"
                yield (n, 4, k), "status"
                if mode[o] == "regular":
                    yield (n, 4, k, o + 1), "sign"
                elif mode[o] == "type2":
                    for w in range(len(mode[o + 1])):
                        yield from (((n, 4, k, o + 1, w, 0, a), "number") for a in range(3))
                        yield (n, 4, k, o + 1, w, 1), "sign"


def _at(head, records, path):
    obj = head if path[0] == "head" else records[path[0]]
    for k in path[1:-1]:
        obj = obj[k]
    return obj, path[-1]


@st.composite
def claim_mutation(draw, case: MapCase):
    """The map with one claim-carrying value changed to another well-typed value; and whether it is false."""
    head, records = copy.deepcopy(case.head), copy.deepcopy(case.records)
    path, what = draw(st.sampled_from(list(claim_fields(head, records))))
    parent, key = _at(head, records, path)
    old = parent[key]
    false_claim = False
    with_postures = head["settings"].get("postures") is not None
    if what == "number":
        new = _nudged(old, draw(st.sampled_from(NUDGES)))
        new = repr(new) if isinstance(old, str) else new
    elif what == "kind":
        new = str(draw(st.sampled_from(KINDS)))
    elif what == "sign":
        new = draw(st.sampled_from([-old, 0, 1, -1]))
    elif what == "index":
        new = old + draw(st.sampled_from([-1, 1, 2]))
    elif what == "path":
        others = [r[1] for r in records if r[0] == "F" and r[1] != old]
        choices = ["", "a", "A", old + "a", old[:-1], old.swapcase(), old[::-1], *others[:1],
                   *("".join(reversed(p)) for p in others[:2])]
        new = draw(st.sampled_from(choices))
    else:   # a mode's status, with entries of the right types for it
        mode = old
        o = 1 if with_postures else 0
        status = draw(st.sampled_from([str(s) for s in STATUSES]))
        proof = next((n for n, r in enumerate(x for x in records if x[0] == "P")), 0)
        witness = [[list(case_pose(head)), 1, None], [list(case_pose(head)), -1, None]]
        entries = {"regular": [1, proof], "type2": [witness]}.get(status, [])
        new = mode[:o] + [status, *entries]
    parent[key] = new
    if what == "sign" and path[0] != "head" and records[path[0]][0] == "F" and new == -old and old != 0:
        false_claim = len(path) == 4          # a regular mode's sign flipped (its proof says the other sign)
    if what == "sign" and path[0] != "head" and records[path[0]][0] == "P" and new == -old:
        # the sign proof flipped, and every regular mode that names it: the engine proved the other sign
        row = sum(1 for r in records[:path[0]] if r[0] == "P")
        o = 1 if with_postures else 0
        for r in records:
            if r[0] == "F":
                for mode in r[4]:
                    if mode[o] == "regular" and mode[o + 2] == row:
                        mode[o + 1] = new
        false_claim = True
    return head, records, (path, old, new), false_claim


def case_pose(head):
    return [float(lo + (hi - lo) / 2) for lo, hi in head["X0"]]


@settings(max_examples=examples(100), **FUZZ)
@given(data=st.data())
def test_claim_mutation_is_rejected_unless_true(maps, data, tmp_path, capsys):
    case = maps[data.draw(st.sampled_from(MAP_NAMES), label="map")]
    head, records, change, false_claim = data.draw(claim_mutation(case))
    note(f"{case.name}: {change}, false by construction: {false_claim}")
    check_map_file(case, write_json_map(tmp_path, head, records), capsys, false_claim=false_claim)


# -- the pictures and the report read the same maps ------------------------------------------

@settings(max_examples=examples(16), **FUZZ)
@given(data=st.data())
def test_report_and_plot_of_a_mutated_map_are_one_line_or_written(maps, data, tmp_path, capsys, monkeypatch):
    case = maps[data.draw(st.sampled_from(MAP_NAMES), label="map")]
    kind = data.draw(st.sampled_from(["record", "reference", "claim", "npz"]), label="mutation")
    if kind == "npz":
        arrays, log = data.draw(npz_mutation(case))
        path = write_npz_arrays(tmp_path, arrays)
    else:
        strategy = {"record": record_mutation, "reference": reference_mutation, "claim": claim_mutation}[kind]
        head, records, log, *_ = data.draw(strategy(case))
        path = write_json_map(tmp_path, head, records)
    note(f"{case.name}: {log}")
    check_map_file(case, path, capsys, pictures=True, monkeypatch=monkeypatch)


# -- npz: arrays missing, of the wrong dtype or shape, offsets out of range ---------------------

class Arrays(dict):
    """The arrays of an npz map (shown short: Hypothesis prints what it draws)."""

    def __repr__(self):
        return f"Arrays({', '.join(f'{k}: {v.dtype}{list(v.shape)}' for k, v in self.items())})"


def npz_arrays(case: MapCase) -> Arrays:
    with np.load(io.BytesIO(case.npz), allow_pickle=False) as z:
        return Arrays({k: z[k] for k in z.files})


def write_npz_arrays(tmp_path, arrays):
    path = tmp_path / "map.npz"
    with open(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return path


DTYPES = [np.float64, np.float32, np.float16, np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint64, np.bool_,
          np.complex128, "<U8", "S8", "<m8[s]", object]
FLOAT_SPECIAL = [math.nan, math.inf, -math.inf, 1e308, -1e308, -0.0, 5e-324, 1e300, 0.5]


def _cast(a, dtype):
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        try:
            return a.astype(dtype)
        except (ValueError, TypeError, OverflowError):
            return np.zeros(a.shape, dtype=dtype)


def _clipped(dtype, v: int) -> int:
    info = np.iinfo(dtype)
    return min(max(v, int(info.min)), int(info.max))


def _padded(data: bytes, n: int) -> bytes:
    return data + b" " * (-len(data) % n)


def _special_value(draw, a):
    if a.dtype.kind == "f":
        return draw(st.sampled_from(FLOAT_SPECIAL))
    if a.dtype.kind in "iu":
        info = np.iinfo(a.dtype)
        return draw(st.sampled_from([v for v in (-1, -2, 0, 1, 3, 127, 255, 2 ** 31 - 1, -2 ** 31, 10 ** 6,
                                                 int(info.max), int(info.min)) if info.min <= v <= info.max]))
    return None


@st.composite
def npz_mutation(draw, case: MapCase):
    """The map's arrays with one to three of them dropped, recast, reshaped, given special values or a new head."""
    arrays = npz_arrays(case)
    npz_head = json.loads(bytes(arrays["head"]))
    log = []
    for _ in range(draw(st.integers(1, 3))):
        key = draw(st.sampled_from(sorted(arrays) + ["zzz"] + ["head"] * 6))
        # an array an earlier draw made a scalar is still an array to damage further (0-d: sliced as one element)
        a = np.asarray(arrays.get(key, np.zeros(3)))
        one_d = a.reshape(-1) if a.ndim == 0 else a
        op = draw(st.sampled_from(["drop", "dtype", "shape", "value", "value", "float column"] if key != "head"
                                  else ["drop", "dtype", "shape", "head", "head", "head"]))
        if op == "float column" and a.size and a.dtype.kind in "iub":
            a = a.astype(float)          # an integer column written as floats, one of them not an integer
            i = draw(st.integers(0, a.size - 1))
            a.reshape(-1)[i] = draw(st.sampled_from(FLOAT_SPECIAL))
            log.append((op, key, i, a.reshape(-1)[i].item()))
            arrays[key] = a
            continue
        if op == "drop":
            arrays.pop(key, None)
        elif op == "dtype":
            arrays[key] = _cast(a, draw(st.sampled_from(DTYPES)))
        elif op == "shape":
            how = draw(st.sampled_from(["flat", "column", "row", "transpose", "empty", "first", "doubled", "scalar",
                                        "reversed"]))
            arrays[key] = {"flat": lambda: a.ravel(), "column": lambda: a[..., None], "row": lambda: a[None],
                           "transpose": lambda: a.T, "empty": lambda: one_d[:0], "first": lambda: one_d[:1],
                           "doubled": lambda: np.concatenate([a, a]) if a.ndim else a,
                           "scalar": lambda: a.ravel()[0] if a.size else np.array(0, dtype=a.dtype),
                           "reversed": lambda: one_d[::-1]}[how]()
            op = f"shape {how}"
        elif op == "value" and a.size and a.dtype.kind in "fiu":
            a = a.copy()
            flat = a.reshape(-1)
            i = draw(st.integers(0, flat.size - 1))
            if key.endswith("_offsets") and a.dtype.kind in "iu":
                how = draw(st.sampled_from(["past the end", "negative", "decreasing", "huge"]))
                flat[i] = _clipped(a.dtype, {"past the end": int(flat[-1]) + draw(st.integers(1, 5)),
                                             "negative": -draw(st.integers(1, 5)), "decreasing": int(flat[i]) - 1,
                                             "huge": 2 ** 62}[how])
                op = f"offsets {how}"
            else:
                flat[i] = _special_value(draw, a)
            log.append((op, key, i, flat[i].item()))
            arrays[key] = a
            continue
        elif op == "head":
            doc = copy.deepcopy(npz_head)
            how = draw(st.sampled_from(["edit", "bytes", "dtype"]))
            if how == "edit":
                doc, edits = draw(mutated(doc, map_values))
                arrays["head"] = np.frombuffer(json_line(doc), dtype=np.uint8)
                log.append(("head", edits))
                continue
            if how == "bytes":
                arrays["head"] = np.frombuffer(draw(byte_damage(json.dumps(doc).encode())) or b" ", dtype=np.uint8)
            else:
                arrays["head"] = draw(st.sampled_from([np.array(json.dumps(doc)), np.array(10 ** 15), np.array([]),
                                                       np.frombuffer(json.dumps(doc).encode(), np.uint8)[None],
                                                       np.frombuffer(_padded(json.dumps(doc).encode(), 4), np.float32)]))
            op = f"head {how}"
        log.append((op, key, str(arrays[key].dtype) if key in arrays else None,
                    arrays[key].shape if key in arrays else None))
    return arrays, log


@settings(max_examples=examples(120), **FUZZ)
@given(data=st.data())
def test_damaged_npz_arrays_are_one_line_or_verified(maps, data, tmp_path, capsys):
    case = maps[data.draw(st.sampled_from(MAP_NAMES), label="map")]
    arrays, log = data.draw(npz_mutation(case))
    note(f"{case.name}: {log}")
    check_map_file(case, write_npz_arrays(tmp_path, arrays), capsys)


@settings(max_examples=examples(40), **FUZZ)
@given(data=st.data())
def test_damaged_npz_bytes_are_one_line_or_verified(maps, data, tmp_path, capsys):
    case = maps[data.draw(st.sampled_from(MAP_NAMES), label="map")]
    text = data.draw(byte_damage(case.npz))
    note(f"{case.name}: {len(text)} bytes of {len(case.npz)}")
    path = tmp_path / "map.npz"
    path.write_bytes(text)
    check_map_file(case, path, capsys)


def test_a_zip_member_damaged_inside_is_one_line(maps, tmp_path, capsys):
    """Bytes flipped inside a compressed array (a CRC or zlib error on reading it), for every array."""
    case = maps["frr"]
    with zipfile.ZipFile(io.BytesIO(case.npz)) as z:
        infos = z.infolist()
    for info in infos:
        data = bytearray(case.npz)
        start = info.header_offset + 30 + len(info.filename) + len(info.extra)
        data[start + info.compress_size // 2] ^= 0xFF
        path = tmp_path / "map.npz"
        path.write_bytes(bytes(data))
        check_map_file(case, path, capsys)


def test_schema_is_what_the_engine_writes(maps):
    assert all(case.head["schema"] == SCHEMA for case in maps.values())
    for case in maps.values():
        assert json.loads(bytes(npz_arrays(case)["head"]))["schema"] == SCHEMA


# -- what the fuzzers found, pinned ---------------------------------------------------------

def _first(records, tag, pred=lambda r: True) -> list:
    return next(r for r in records if r[0] == tag and pred(r))


def _last_row(records, tag) -> int:
    return max(n for n, r in enumerate(records) if r[0] == tag)


def _set_head(*path_value):
    *path, value = path_value

    def edit(head, records):
        obj = head
        for k in path[:-1]:
            obj = obj[k]
        obj[path[-1]] = value
    return edit


def _v1_map(head, records):
    """A pcr-region-map/1 map as the old writer laid it out: one JSON document, the head indented."""
    return json.dumps({"schema": "pcr-region-map/1", "engine": head["engine"], "robot": head["robot"],
                       "X0": head["X0"], "leaves": []}, indent=1).encode()


HOSTILE_MAPS = {   # name: (map, edit of (head, records), verify's exit status, query's) -- what it did before, in a comment
    # JSON lines
    "a record tagged with a list": ("frr", lambda h, r: _first(r, "B").__setitem__(0, ["B"]), 2, 2),   # TypeError
    "counts a list": ("frr", _set_head("counts", [1]), 2, 2),                  # AttributeError at the end of verify
    "counts.leaves true": ("frr", _set_head("counts", "leaves", True), 2, 2),  # 'expected True leaves', at the end
    "type2_only 1": ("frr", _set_head("settings", "type2_only", 1), 2, 2),     # read as true: REJECTED
    "run 0": ("frr", _set_head("run", 0), 2, 2),                               # read as {}: verified
    "robot name false": ("frr", _set_head("robot", "name", False), 2, 2),      # read as '': verified
    "a lone surrogate in the robot's name": ("pfr", _set_head("robot", "name", "\ud800"), 2, 2),  # report:
    # UnicodeEncodeError writing the HTML; plot: TypeError in matplotlib's text layout
    "a lone surrogate in a settings key": ("pfr", _set_head("settings", "\udfff", 1), 2, 2),    # report: the same
    # held before, kept: v1 maps, rows out of order, huge and non-finite numbers
    "a duplicated leaf": ("frr", lambda h, r: r.append(_first(r, "F")), 2, 2),   # (the message said 'truncated')
    "a v1 map": ("frr", _v1_map, 2, 2),
    "a v1 map on one line": ("frr", lambda h, r: json_line({"schema": "pcr-region-map/1", "leaves": []}), 2, 2),
    "a cell naming a leg box that does not exist": ("frr", lambda h, r: _first(r, "C").__setitem__(6, 3), 2, 2),
    "a leaf naming a sign proof defined after it": ("frr", lambda h, r: r.append(r.pop(_last_row(r, "P"))), 2, 2),
    "NaN as a cell bound": ("frr", lambda h, r: _first(r, "C").__setitem__(2, Raw("NaN")), 2, 2),
    "Infinity as a leg box bound": ("frr", lambda h, r: _first(r, "B")[1].__setitem__(0, Raw("Infinity")), 2, 2),
    "10**400 as a leaf's precision": ("frr", lambda h, r: _first(r, "F").__setitem__(3, 10 ** 400), 2, 2),
    "true as a cell's leg": ("frr", lambda h, r: _first(r, "C").__setitem__(1, True), 2, 2),
    "precision 10**6": ("frr", _set_head("settings", "precision", 10 ** 6), 2, 2),
    "a 5000-digit integer": ("frr", _set_head("run", "boxes", Raw("1" + "0" * 5000)), 2, 2),
    "arrays nested 100000 deep": ("frr", _set_head("run", "boxes", Raw("[" * 100000 + "]" * 100000)), 2, 2),
    "a path of 20000 letters": ("frr", lambda h, r: _first(r, "F").__setitem__(1, "a" * 20000), 2, 2),
    "a type2 witness pose of two numbers": ("frr", lambda h, r: _first(r, "F")[4][1][1][0].__setitem__(0, [0, 0]),
                                            2, 2),
    "a leaf of a full map without a leg state": ("pfr", lambda h, r: _first(r, "F").__setitem__(2, None), 2, 2),
    # verify: REJECTED (no cells); query: the home aspect taken as a type2_only map's, a line without 'expected'
    "a leaf of a type2_only map with a leg state": ("rfr-type2", lambda h, r: _first(r, "F").__setitem__(2, 0), 2, 2),
    # held before: such a map has no leg states to name
}


@pytest.mark.parametrize("name", list(HOSTILE_MAPS))
def test_hostile_map_cases(maps, name, tmp_path, capsys, monkeypatch):
    which, edit, verify_code, query_code = HOSTILE_MAPS[name]
    case = maps[which]
    head, records = copy.deepcopy(case.head), copy.deepcopy(case.records)
    text = edit(head, records)
    path = tmp_path / "map.json"
    path.write_bytes(text if isinstance(text, bytes) else map_text(head, records))
    code, _, err = run_cli(capsys, ["verify", path, "--workers", "1"])
    assert code == verify_code, err
    code, _, err = run_cli(capsys, ["query", path, "--pose", *case.pose])
    assert code == query_code, err
    check_map_file(case, path, capsys, pictures=True, monkeypatch=monkeypatch)


def test_a_v1_map_is_refused_with_how_to_convert_it(maps, tmp_path, capsys):
    path = tmp_path / "old.json"
    path.write_bytes(_v1_map(maps["frr"].head, []))
    code, _, err = run_cli(capsys, ["verify", path])
    assert code == 2 and "pcr-region-map/1" in one_line(err) and f"pcr-certify upgrade {path}" in err


def _recast(key, dtype, value=None):
    def edit(arrays):
        a = arrays[key].astype(dtype)
        if value is not None:
            a.reshape(-1)[0] = value
        arrays[key] = a
    return edit


def _offset(key, i, value):
    def edit(arrays):
        arrays[key] = arrays[key].copy()
        arrays[key][i] = value
    return edit


HOSTILE_NPZ = {   # name: (map, edit of the arrays, verify's exit status, query's) -- what it did before, in a comment
    "the head a 0-d integer array": ("frr", lambda a: a.update(head=np.array(10 ** 15)), 2, 2),   # MemoryError
    # (bytes() of an integer allocates that many bytes)
    "the head a string array": ("frr", lambda a: a.update(head=np.array(bytes(a["head"]).decode())), 2, 2),  # read
    # as UTF-32 JSON: verified
    "a cell's leg as float infinity": ("frr", _recast("cell_leg", float, math.inf), 2, 2),       # OverflowError
    "a leaf's precision as float infinity": ("frr", _recast("leaf_precision", float, math.inf), 2, 2),  # the same
    "a cell's kind as float infinity": ("rfr-fold", _recast("cell_kind", float, math.inf), 2, 2),   # the same
    "witness counts as complex numbers": ("rfr-fold", _recast("witness_count", complex), 2, 2),   # imaginary
    # parts dropped, with a ComplexWarning: verified
    "cell bounds as strings": ("frr", _recast("cell_k", "<U8"), 2, 2),     # read back cut to 8 characters: REJECTED
    "leaf path offsets negative": ("frr", _offset("leaf_path_offsets", 0, -1), 2, 2),   # a path read from the
    # buffer's end, as numpy indexes: REJECTED (a leaf path '')
    "leaf path offsets past the end": ("frr", _offset("leaf_path_offsets", -1, 2 ** 62), 2, 2),   # verified
    "piece offsets decreasing": ("frr", _offset("proof_pieces_offsets", 2, 0), 2, 2),   # a proof given its
    # neighbour's pieces: REJECTED ('a cover piece has a bad path')
    # held before, kept
    "mode offsets past the end": ("frr", _offset("leaf_modes_offsets", -1, 2 ** 62), 2, 2),
    "an array missing": ("frr", lambda a: a.pop("cell_sign"), 2, 2),
    "the head missing": ("frr", lambda a: a.pop("head"), 2, 2),
    "an object array": ("frr", _recast("cell_k", object), 2, 2),
    "a state's cells out of range": ("frr", _offset("state_leg1", 0, 10 ** 6), 2, 2),
}


@pytest.mark.parametrize("name", list(HOSTILE_NPZ))
def test_hostile_npz_cases(maps, name, tmp_path, capsys, monkeypatch):
    which, edit, verify_code, query_code = HOSTILE_NPZ[name]
    case = maps[which]
    arrays = npz_arrays(case)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", np.exceptions.ComplexWarning)
        edit(arrays)
    path = write_npz_arrays(tmp_path, arrays)
    code, _, err = run_cli(capsys, ["verify", path, "--workers", "1"])
    assert code == verify_code, err
    code, _, err = run_cli(capsys, ["query", path, "--pose", *case.pose])
    assert code == query_code, err
    check_map_file(case, path, capsys, pictures=True, monkeypatch=monkeypatch)


# -- well-formed maps that claim too much through their tiling ------------------------------------
#
# Both were accepted once (check_tiling compared paths as strings, and a checkpoint's leaves were not checked
# for overlap); regions/verify.check_disjoint now reads paths as nodes of one bisection tree.

def _leaf_line(records, path):
    return next(r for r in records if r[0] == "F" and r[1] == path)


def test_a_leaf_twice_under_two_paths_is_rejected(maps, tmp_path, capsys):
    case = maps["rfr-type2"]
    head, records = copy.deepcopy(case.head), copy.deepcopy(case.records)
    twin = copy.deepcopy(_leaf_line(records, "cba"))
    twin[1] = "bca"                      # x, y, phi cut in another order: the same box
    other = next(r for r in records if r[0] == "F" and r[1] != "cba")     # any leaf but the one duplicated
    records[records.index(other)] = twin     # ... in place of it: the leaf count stays, its box is left out
    path = write_json_map(tmp_path, head, records)
    assert float_contradiction(load_map(path)) == "leaves 'cba' and 'bca' overlap"
    code, _, err = run_cli(capsys, ["verify", path, "--workers", "1"])
    assert code == 1, f"verified a map that lists one box twice and leaves leaf {other[1]!r} out"


def test_a_partial_map_with_a_leaf_twice_is_rejected(maps, tmp_path, capsys):
    case = maps["rfr-type2"]
    head, records = copy.deepcopy(case.head), copy.deepcopy(case.records)
    head["partial"] = {"frontier": [""], "done": []}
    head["counts"]["leaves"] += 1
    records.append(copy.deepcopy(_leaf_line(records, "cba")))
    path = write_json_map(tmp_path, head, records)
    code, _, err = run_cli(capsys, ["verify", path, "--workers", "1"])
    assert code == 1, "verified a partial map that lists one leaf twice"
    assert "overlaps leaf 'cba'" in one_line(err)
    records.pop()                        # the same checkpoint without the twin: verified, and said to be partial
    head["counts"]["leaves"] -= 1
    code, out, err = run_cli(capsys, ["verify", write_json_map(tmp_path, head, records), "--workers", "1"])
    assert code == 0 and "a checkpoint" in out, err
