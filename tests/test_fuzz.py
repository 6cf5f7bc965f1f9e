"""Hostile input: mutated robot files and region maps end in one line, or a valid result.

Every malformed, truncated, wrong-typed, huge or non-finite input to the robot
file loader (``pcr-certify ik``) and to the map reader, verifier and query
(``pcr-certify verify`` / ``query``) must end in exactly one line on stderr
and exit status 2 (``pcr-certify: error: <file>: <key>: expected ...``), or,
for the verifier, one ``pcr-certify: REJECTED ...`` line and exit status 1
when the map is well formed but a claim is false, or in a valid result:
never a traceback, never a hang.

A mutated map the verifier accepts is checked further: if what it claims
differs from what the engine wrote, an independent float oracle samples the
claims (leaf tiling, free and posture cells, det J's sign); a contradiction
would be a soundness bug, and some mutations (a box bound, a regular mode's
sign) are false by construction and must be rejected.
"""

from __future__ import annotations

import copy
import datetime
import json
import math
import os
import tomllib
import warnings
from dataclasses import dataclass
from fractions import Fraction
from itertools import product

import pytest
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st
from pcr_certify.certify.box import Box
from pcr_certify.cli import main
from pcr_certify.jobs import certify_robot
from pcr_certify.regions.mapfile import SCHEMA, leaf_from_json, number, read_map, robot_from_map, write_map
from pcr_certify.regions.robot_file import RobotFileError, load_robot
from pcr_certify.symbolic import _generated
from pcr_certify.symbolic.numeric import NUMPY, SCALAR, leg_function
from pcr_certify.symbolic.postures import leg_roots

from tests.helpers import EXAMPLES

# PCR_FUZZ_SCALE=20 runs twenty times the examples (a longer hunt; the default keeps the file well under a minute)
SCALE = float(os.environ.get("PCR_FUZZ_SCALE", "1"))
FUZZ = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                                   HealthCheck.data_too_large, HealthCheck.large_base_example])
EXAMPLE_NAMES = sorted(p.name for p in EXAMPLES.glob("3-*.toml"))
ORIGINAL_TEXT = {n: (EXAMPLES / n).read_bytes() for n in EXAMPLE_NAMES}
ORIGINAL_DATA = {n: tomllib.loads(t.decode()) for n, t in ORIGINAL_TEXT.items()}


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


# -- region maps --------------------------------------------------------------------------

@dataclass
class MapCase:
    name: str
    doc: dict
    text: bytes
    pose: tuple[float, float, float]


MAP_SPECS = {
    # the brief's map: one leaf, eight regular modes
    "rfr": ("3-RFR", Box((-0.01, -0.01, -0.05), (0.01, 0.01, 0.05)), (0.005, 0.005, 0.025), False),
    # two leaves (a tiling), type2 witnesses, 3-FRR's rigid links
    "frr": ("3-FRR", Box((-0.006, -0.006, -0.06), (-0.003, 0.0, -0.03)), (0.003, 0.003, 0.03), False),
    # a type2_only map: no legs, one mode with postures null
    "rfr-type2": ("3-RFR", Box((-0.01, -0.01, -0.05), (0.01, 0.01, 0.05)), (0.005, 0.005, 0.025), True),
}


@pytest.fixture(scope="module")
def maps(tmp_path_factory):
    out = {}
    folder = tmp_path_factory.mktemp("fuzz-maps")
    for name, (design, box, eps, type2_only) in MAP_SPECS.items():
        doc, _, _ = certify_robot(load_robot(EXAMPLES / f"{design}.toml"), box, eps, type2_only=type2_only)
        path = folder / f"{name}.json"
        write_map(path, doc)
        pose = (0.0, 0.0, 0.0) if box.contains((0.0, 0.0, 0.0)) else box.centre
        out[name] = MapCase(name, read_map(path), path.read_bytes(), pose)
    return out


JSON_SPECIAL = [
    "nan", "NaN", "inf", "-inf", "Infinity", "1e999", "-1e999", "1e-400", "-0.0", "0.0", "", " 0.1", "1_0", "0x10",
    "1e", ".", "\u0661", "+.5e-3", "regular", "type2", "undecided", "posture", "free", "fold", "abc", "aA", "\n",
    "x" * 10000, 10 ** 400, -10 ** 400, 2 ** 63, 0, 1, -1, 2, 0.5, 1e308, -0.0, float("nan"), float("inf"),
    float("-inf"), True, False, None, [], {}, [[]], ["0", "1"], ["1", "0"], ["0.1"] * 3, [["0", "1"]] * 3,
    [["1", "0"]] * 3, [[0, 1], [0, 1], [0, 1]], [["-1e308", "1e308"]] * 3, [0, 0, 0], [1, 1, 1], [[0, 0, 0]],
    [[]] * 3, ["0"] * 10000, [[["0", "0", "0"], 1]] * 2, {"a": 1}, {"status": "regular", "postures": [0, 0, 0]},
    Raw("1" + "0" * 5000), Raw("[" * 100000 + "]" * 100000), Raw("NaN"), Raw("-Infinity"), Raw("1e999"),
]
_json_scalars = st.one_of(st.integers(), st.floats(), st.booleans(), st.none(), st.text(max_size=8),
                          st.floats(allow_nan=False).map(repr))
map_values = st.one_of(st.sampled_from(JSON_SPECIAL), _json_scalars, st.lists(_json_scalars, max_size=4),
                       st.dictionaries(st.text(max_size=5), _json_scalars, max_size=3))


def json_dumps(doc, layout="line") -> str:
    """json.dumps, with Raw tokens put in verbatim; layout "map": as write_map lays a map out (the head
    indented, then one leaf per line: what verify and query stream), "line": all on one line."""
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

    doc = swap(doc)
    if layout == "map" and isinstance(doc, dict) and isinstance(doc.get("leaves"), list):
        head = json.dumps({k: v for k, v in doc.items() if k != "leaves"}, indent=1)[:-2]
        leaves = [json.dumps(leaf, separators=(",", ":")) for leaf in doc["leaves"]]
        text = head + ',\n "leaves": [\n' + ",\n".join(leaves) + "\n ]\n}\n"
    else:
        text = json.dumps(doc)
    for i, token in enumerate(raws):
        text = text.replace(f'"@@RAW{i}@@"', token)
    return text


# What a map claims, as the verifier reads it: two maps that read the same claim the same.
def claims_of(doc):
    try:
        s = doc["engine"].get("settings") or {}
        robot = robot_from_map(doc["robot"])
        x0 = tuple(tuple(number(v) for v in iv) for iv in doc["X0"])
        leaves = sorted((leaf_from_json(lf) for lf in doc["leaves"]), key=lambda lf: lf.box.path)
        return (robot.design, robot.legs, x0, json.dumps(s.get("postures")), bool(s.get("type2_only")),
                [(lf.box.lo, lf.box.hi, lf.box.path, lf.legs,
                  [(m.postures, m.status, m.sign, m.witness) for m in lf.modes]) for lf in leaves])
    except Exception as exc:       # noqa: BLE001 -- only ever compared with a well-formed map's claims
        return f"unreadable: {exc!r}"


def _poses(box: Box):
    c = box.centre
    yield c
    yield from box.corners()
    for a in range(3):
        for t in (0.25, 0.75):
            p = list(c)
            p[a] = box.lo[a] + t * (box.hi[a] - box.lo[a])
            yield tuple(p)


def _g(leg, pose, k):
    return leg_function(leg.word, "closure_gradient")(SCALAR, *pose, k, *leg.parameters())


def _det(robot, pose, kappas) -> tuple[float, float]:
    """det J and a scale for it (the product of the rows' norms), in floats."""
    rows, scale = [], 1.0
    for leg, k in zip(robot.legs, kappas):
        j1, j2, j3, _ = leg_function(leg.word, "row_entry")(NUMPY, *pose, k, *leg.parameters())
        rows += [float(j1), float(j2), float(j3)]
        scale *= math.hypot(float(j1), float(j2), float(j3))
    return float(_generated.det3(NUMPY, *rows)), scale


def float_contradiction(doc) -> str | None:
    """An independent float check of an accepted map's claims; a contradiction found is returned."""
    s = doc["engine"].get("settings") or {}
    robot = robot_from_map(doc["robot"])
    x0 = Box(*zip(*((number(a), number(b)) for a, b in doc["X0"])))
    leaves = [leaf_from_json(lf) for lf in doc["leaves"]]
    # tiling: inside X0, pairwise disjoint interiors, volumes adding up
    if sum((lf.box.volume() for lf in leaves), Fraction(0)) != x0.volume():
        return "leaf volumes do not add up to X0's"
    for lf in leaves:
        if not all(a <= lo and hi <= b for a, lo, hi, b in zip(x0.lo, lf.box.lo, lf.box.hi, x0.hi)):
            return f"leaf {lf.box.path!r} sticks out of X0"
    for p, q in product(leaves, repeat=2):
        if p is not q and all(max(a, c) < min(b, d) for a, b, c, d in zip(p.box.lo, p.box.hi, q.box.lo, q.box.hi)):
            return f"leaves {p.box.path!r} and {q.box.path!r} overlap"
    for lf in leaves:
        where = f"leaf {lf.box.path!r}"
        if s.get("type2_only"):
            (m,) = lf.modes
            for pose in _poses(lf.box) if m.status == "regular" else ():
                d, scale = _det(robot, pose, (0.0, 0.0, 0.0))
                if abs(d) > 1e-9 * scale and (d > 0) != (m.sign > 0):
                    return f"{where}: det J = {d} at {pose}, claimed sign {m.sign}"
            continue
        roots_at = {}
        for i, (leg, cells) in enumerate(zip(robot.legs, lf.legs)):
            k_lo, k_hi = leg.k_range
            tol = 1e-9 * (k_hi - k_lo)
            for pose in _poses(lf.box):
                roots = leg_roots(leg, pose, (k_lo, k_hi))
                for j, c in enumerate(cells):
                    inside = [r for r in roots if c.lo + tol < r < c.hi - tol]
                    if c.kind == "free":
                        if inside:
                            return f"{where} leg {i} cell {j}: free, but a root at k = {inside[0]} at {pose}"
                        g = _g(leg, pose, 0.5 * (c.lo + c.hi))[0]
                        if abs(g) > 1e-9 and (g > 0) != (c.sign > 0):
                            return f"{where} leg {i} cell {j}: free of sign {c.sign}, but g = {g} at {pose}"
                    elif c.kind == "posture":
                        near = [r for r in roots if c.lo - tol <= r <= c.hi + tol]
                        if len(near) != 1:
                            return f"{where} leg {i} cell {j}: posture, but roots {near} at {pose}"
                        if not c.tight[0] - tol <= near[0] <= c.tight[1] + tol:
                            return f"{where} leg {i} cell {j}: root {near[0]} outside its hull {c.tight} at {pose}"
                        roots_at[(i, j, pose)] = near[0]
        opens = [[j for j, c in enumerate(cells) if c.kind != "free"] for cells in lf.legs]
        for m in lf.modes:
            if m.status != "regular":
                continue
            cells = [opens[i][j] for i, j in enumerate(m.postures)]
            for pose in _poses(lf.box):
                d, scale = _det(robot, pose, [roots_at[(i, j, pose)] for i, j in enumerate(cells)])
                if abs(d) > 1e-9 * scale and (d > 0) != (m.sign > 0):
                    return f"{where} mode {m.postures}: det J = {d} at {pose}, claimed sign {m.sign}"
    return None


def check_map_file(case: MapCase, path, capsys, *, false_claim=False):
    """verify: 0, 1 (one REJECTED line) or 2 (one error line naming the file); query: 0 or 2, one line."""
    code, out, err = run_cli(capsys, ["verify", path])
    assert code in (0, 1, 2)
    if code == 2:
        line = one_line(err)
        assert line.startswith(f"pcr-certify: error: {path}: ") and ": expected " in line, line
    elif code == 1:
        assert one_line(err).startswith(f"pcr-certify: REJECTED {path}: ")
    else:
        assert "verified" in out
        assert not false_claim, "the verifier accepted a false claim"
        doc = read_map(path)
        if claims_of(doc) != claims_of(case.doc):
            why = float_contradiction(doc)
            assert why is None, f"the verifier accepted a map whose claims floats contradict: {why}"
    code, out, err = run_cli(capsys, ["query", path, "--pose", *case.pose])
    assert code in (0, 2)
    if code == 2:
        line = one_line(err)
        assert (line.startswith(f"pcr-certify: error: {path}: ") and ": expected " in line) \
            or line.startswith("pcr-certify: error: --pose "), line
    else:
        assert out.startswith("leaf ")


def test_the_fuzzed_maps_verify(maps, tmp_path, capsys):
    for case in maps.values():
        path = tmp_path / "map.json"
        path.write_bytes(case.text)
        code, out, _ = run_cli(capsys, ["verify", path])
        assert code == 0 and "verified" in out
        assert float_contradiction(case.doc) is None
        check_map_file(case, path, capsys)


@pytest.mark.parametrize("name, examples", [("rfr", 200), ("frr", 60), ("rfr-type2", 80)])
def test_mutated_map_is_one_line_or_verified(maps, name, examples, tmp_path, capsys):
    case = maps[name]

    @settings(max_examples=int(examples * SCALE), **FUZZ)
    @given(mutated(case.doc, map_values), st.sampled_from(["map", "line"]))
    def fuzz(doc_log, layout):
        doc, log = doc_log
        note(f"{name}, {layout} layout: {log}")
        path = tmp_path / "map.json"
        path.write_text(json_dumps(doc, layout), encoding="utf-8")
        check_map_file(case, path, capsys)

    fuzz()


@pytest.mark.parametrize("name, examples", [("rfr", 60), ("frr", 25), ("rfr-type2", 40)])
def test_damaged_map_bytes_are_one_line_or_verified(maps, name, examples, tmp_path, capsys):
    case = maps[name]

    @settings(max_examples=int(examples * SCALE), **FUZZ)
    @given(byte_damage(case.text))
    def fuzz(text):
        note(repr(text[-200:]))
        path = tmp_path / "map.json"
        path.write_bytes(text)
        check_map_file(case, path, capsys)

    fuzz()


# -- claim mutations: a well-typed change to what the map claims -----------------------------

def claim_fields(doc):
    """(path, what) of every value in the map that carries a claim."""
    for a in range(3):
        for b in range(2):
            yield ("X0", a, b), "bound"
    for i, leg in enumerate(doc["robot"]["legs"]):
        for key, v in leg.items():
            if isinstance(v, list):
                for j in range(len(v)):
                    yield ("robot", "legs", i, key, j), "robot"
            else:
                yield ("robot", "legs", i, key), "robot"
    for n, leaf in enumerate(doc["leaves"]):
        for a in range(3):
            for b in range(2):
                yield ("leaves", n, "box", a, b), "bound"
        yield ("leaves", n, "path"), "path"
        for i, leg in enumerate(leaf["legs"]):
            for j, c in enumerate(leg["cells"]):
                cell = ("leaves", n, "legs", i, "cells", j)
                yield cell + (0,), "number"
                yield cell + (1,), "number"
                yield cell + (2,), "kind"
                yield cell + (3,), "cell sign"
                if c[2] == "posture":
                    yield cell + (4, 0), "number"
                    yield cell + (4, 1), "number"
        for j, m in enumerate(leaf["modes"]):
            mode = ("leaves", n, "modes", j)
            yield mode + ("status",), "status"
            if m["status"] == "regular":
                yield mode + ("sign",), "sign"
            for w, (_pose, _) in enumerate(m.get("witness") or ()):
                for a in range(3):
                    yield mode + ("witness", w, 0, a), "number"
                yield mode + ("witness", w, 1), "cell sign"
            if m["postures"] is not None:
                yield mode + ("postures", 0), "index"


def _nudged(text: str, how) -> str:
    v = float(text)
    if how == "up":
        return repr(math.nextafter(v, math.inf))
    if how == "down":
        return repr(math.nextafter(v, -math.inf))
    return repr(v * how if how != 0 else 0.0)


NUDGES = ("up", "down", 1 + 1e-12, 1 - 1e-9, 1 + 1e-6, 1 - 1e-3, 1.02, 0.5, 2.0, -1.0, 0)


@st.composite
def claim_mutation(draw, doc):
    """doc with one claim-carrying value changed to another well-typed value; and whether the new claim is false."""
    doc = copy.deepcopy(doc)
    path, what = draw(st.sampled_from(list(claim_fields(doc))))
    parent, key = _get(doc, path[:-1]), path[-1]
    old = parent[key]
    if what in ("bound", "number", "robot"):
        new = _nudged(old, draw(st.sampled_from(NUDGES)))
    elif what == "kind":
        new = draw(st.sampled_from(["free", "posture", "fold", "limit", "unresolved"]))
    elif what in ("cell sign", "sign"):
        new = draw(st.sampled_from([-old, 0, 1, -1]))
    elif what == "status":
        new = draw(st.sampled_from(["regular", "type1", "type2", "limit", "unreachable", "undecided"]))
    elif what == "path":
        new = draw(st.sampled_from(["", "a", "A", old + "a", old[:-1], old.swapcase()]))
    else:
        new = old + draw(st.sampled_from([-1, 1, 2]))
    parent[key] = new
    # false by construction: a leaf's or X0's bound moved (the leaves no longer tile X0), or a regular mode's
    # sign flipped while its status stays regular
    false_claim = (what == "bound" and float(new) != float(old)) or (what == "sign" and new == -old)
    return doc, (path, old, new), false_claim


@pytest.mark.parametrize("name, examples", [("rfr", 100), ("frr", 35), ("rfr-type2", 40)])
def test_claim_mutation_is_rejected_unless_true(maps, name, examples, tmp_path, capsys):
    case = maps[name]

    @settings(max_examples=int(examples * SCALE), **FUZZ)
    @given(claim_mutation(case.doc))
    def fuzz(mutation):
        doc, change, false_claim = mutation
        note(f"{name}: {change}")
        path = tmp_path / "map.json"
        write_map(path, doc)
        check_map_file(case, path, capsys, false_claim=false_claim)

    fuzz()


def test_schema_is_what_the_engine_writes(maps):
    assert all(case.doc["schema"] == SCHEMA for case in maps.values())


# -- what the fuzzers found, pinned ---------------------------------------------------------

def _set(*path_value):
    *path, value = path_value

    def edit(doc):
        _get(doc, path[:-1])[path[-1]] = value
    return edit


def _unresolved_cells(doc, n=1000):
    """Every leg's curvature range cut into n unresolved cells: n**3 modes a naive check would build."""
    for leaf in doc["leaves"]:
        for leg in leaf["legs"]:
            lo, hi = leg["cells"][0][0], leg["cells"][-1][1]
            cuts = [lo] + [repr(float(lo) + (float(hi) - float(lo)) * i / n) for i in range(1, n)] + [hi]
            leg["cells"] = [[a, b, "unresolved", 0] for a, b in zip(cuts, cuts[1:])]


def _reversed_x(doc):
    doc["X0"][0].reverse()
    doc["leaves"][0]["box"][0].reverse()


def _one_entry_cell(doc):
    del doc["leaves"][0]["legs"][0]["cells"][0][1:]


def _type2_with_short_witness(doc):
    m = doc["leaves"][0]["modes"][0]
    m.update(status="type2", witness=[[["0.0", "0.0"], 1], [["0.0", "0.0", "0.0"], -1]])
    m.pop("sign", None)


HOSTILE_MAPS = {   # name: (edit of the rfr map, verify's exit status, query's) -- what it did before, in a comment
    "precision 10**6": (_set("engine", "settings", "precision", 10 ** 6), 2, 0),       # verified, in 283 s
    "precision -1000": (_set("engine", "settings", "precision", -1000), 2, 0),         # verified, as if 53
    "zero link, default limits": (lambda d: d["robot"]["legs"][0].update(link_length="0", curvature_limits=None),
                                  2, 0),                                                 # ZeroDivisionError
    "three curvature limits": (lambda d: d["robot"]["legs"][0]["curvature_limits"].append("1.0"), 2, 0),  # ValueError
    "a as the string '12'": (_set("robot", "legs", 0, "a", "12"), 2, 0),               # read as a = (1, 2)
    "design not a string": (_set("robot", "design", True), 2, 0),                      # AttributeError
    "engine not an object": (_set("engine", "pcr-certify"), 2, 0),                      # AttributeError
    "postures selection of lists": (_set("engine", "settings", "postures", [[[0], 0, 0]]), 2, 0),   # TypeError
    "type2_only the string 'false'": (_set("engine", "settings", "type2_only", "false"), 2, 0),    # REJECTED
    "path not a string": (_set("leaves", 0, "path", 123), 2, 2),                       # REJECTED, 'bad letter'
    "path of 20000 letters": (_set("leaves", 0, "path", "a" * 20000), 2, 2),           # quadratic replay
    "X0 lower > upper": (_reversed_x, 2, 2),                                           # ValueError: empty interval
    "two X0 intervals": (lambda d: d["X0"].pop(), 2, 0),                               # REJECTED
    "sign 1.5": (_set("leaves", 0, "modes", 0, "sign", 1.5), 2, 2),                   # verified as sign 1
    "sign Infinity": (_set("leaves", 0, "modes", 0, "sign", float("inf")), 2, 2),     # OverflowError
    "witness pose of two numbers": (_type2_with_short_witness, 2, 2),                  # TypeError in det J
    "box bound '0.0_1'": (_set("X0", 0, 1, "0.0_1"), 2, 0),                            # read as 0.01
    "box bound in Arabic digits": (_set("X0", 0, 1, "\u0661"), 2, 0),                  # read as 1.0
    "leaf box of two pairs": (lambda d: d["leaves"][0]["box"].pop(), 2, 2),            # query: IndexError
    "regular mode without its sign": (lambda d: d["leaves"][0]["modes"][0].pop("sign"), 1, 0),  # query: KeyError
    "cell of one entry": (_one_entry_cell, 2, 2),                                      # query: IndexError
    "1000 unresolved cells a leg": (_unresolved_cells, 1, 0),                          # 10**9 modes built
    "a 5000-digit integer": (_set("run", "boxes", Raw("1" + "0" * 5000)), 2, 2),       # ValueError from json
    "arrays nested 100000 deep": (_set("run", "boxes", Raw("[" * 100000 + "]" * 100000)), 2, 2),  # RecursionError
}


@pytest.mark.parametrize("name", list(HOSTILE_MAPS))
def test_hostile_map_cases(maps, name, tmp_path, capsys):
    edit, verify_code, query_code = HOSTILE_MAPS[name]
    case = maps["rfr"]
    doc = copy.deepcopy(case.doc)
    edit(doc)
    path = tmp_path / "map.json"
    for layout in ("map", "line"):
        path.write_text(json_dumps(doc, layout), encoding="utf-8")
        code, _, err = run_cli(capsys, ["verify", path])
        assert code == verify_code, (layout, err)
        code, _, err = run_cli(capsys, ["query", path, "--pose", *case.pose])
        assert code == query_code, (layout, err)
        check_map_file(case, path, capsys)
