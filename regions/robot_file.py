"""Robot files: TOML in, a validated :class:`symbolic.robot.Robot` out.

A robot file names its design, gives its legs either by the symmetric
shorthand (``[geometry]``) or one by one (three ``[[legs]]`` tables), a home
pose and a default workspace box.  Lengths in metres, geometry angles in
degrees (keys ending ``_deg``), poses in metres and radians, curvatures in 1/m.

Every problem is reported as one :class:`RobotFileError` naming the file,
the key and what was expected; nothing is half-loaded.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from pathlib import Path

from flint import arb
from pcr_certify.symbolic.designs import DESIGNS, normalize_design_name
from pcr_certify.symbolic.robot import Leg, Robot, full_circle_curvature, symmetric_legs

__all__ = ["RobotFileError", "load_robot", "robot_from_dict"]


class RobotFileError(ValueError):
    """A robot file that cannot be used, said in one line."""

    def __init__(self, path, key: str, expected: str, got=None):
        self.path, self.key, self.expected = str(path), _printable(key), _printable(expected)
        tail = "" if got is None else f", got {_show(got)}"
        super().__init__(f"{_printable(self.path)}: {self.key}: expected {self.expected}{tail}")


def _printable(text) -> str:
    """The text on one line: characters that would break or colour it (newlines, escapes) spelled out."""
    text = str(text)
    return text if text.isprintable() else "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _show(value) -> str:
    try:
        text = repr(value)
    except (RecursionError, ValueError):   # nested past the recursion limit; an int past str()'s digit limit
        text = f"<a {type(value).__name__}>"
    return _printable(text if len(text) <= 60 else text[:57] + "...")


_TOP_KEYS = {"design", "name", "geometry", "legs", "home", "workspace"}
_GEOMETRY_KEYS = {"base_radius", "platform_radius", "leg_angles_deg", "twist_deg", "link_length",
                  "rigid_length", "link_angle_offset_deg", "prismatic_angle_offset_deg",
                  "curvature_limits", "stroke_limits"}
_LEG_KEYS = {"a", "b", "link_length", "link_angle_deg", "rigid_length", "prismatic_angle_deg",
             "curvature_limits", "stroke_limits"}
_HOME_KEYS = {"pose", "curvatures"}
_WORKSPACE_KEYS = {"x", "y", "phi"}


class _Reader:
    """Typed access to one table of the file, every failure a RobotFileError."""

    def __init__(self, path, table: dict, prefix: str):
        self.path, self.table, self.prefix = path, table, prefix

    def key(self, name: str) -> str:
        return f"{self.prefix}{name}"

    def check_keys(self, allowed: set[str], required: set[str] = frozenset()):
        for name in self.table:
            if name not in allowed:
                raise RobotFileError(self.path, self.key(name), "no such key (allowed: "
                                     + ", ".join(sorted(allowed)) + ")")
        for name in sorted(required):
            if name not in self.table:
                raise RobotFileError(self.path, self.key(name), "a value (the key is missing)")

    def number(self, name: str, *, positive=False, default=None):
        if name not in self.table:
            return default
        return _as_number(self.path, self.key(name), self.table[name], positive=positive)

    def vector(self, name: str, n: int, *, default=None, positive=False, coordinate=False):
        if name not in self.table:
            return default
        value = self.table[name]
        if not isinstance(value, list) or len(value) != n:
            raise RobotFileError(self.path, self.key(name), f"a list of {n} numbers", value)
        return tuple(_as_number(self.path, f"{self.key(name)}[{i}]", v, positive=positive, coordinate=coordinate)
                     for i, v in enumerate(value))

    def length(self, name: str):
        """A length, or a toleranced one ``[lo, hi]``: (nominal, (lo, hi) or None); (None, None) if absent.

        The nominal value of a tolerance is its midpoint: it only steers the
        search, every proof covers the whole interval.
        """
        if name not in self.table:
            return None, None
        value = self.table[name]
        if isinstance(value, list):
            lo, hi = self.vector(name, 2, positive=True)
            if not lo <= hi:
                raise RobotFileError(self.path, self.key(name), "a tolerance [lower, upper] with lower <= upper",
                                     value)
            return (lo + hi) / 2, (lo, hi)
        return self.number(name, positive=True), None

    def interval(self, name: str, *, default=None):
        v = self.vector(name, 2, default=None)
        if v is None:
            return default
        if not v[0] < v[1]:
            raise RobotFileError(self.path, self.key(name), "[lower, upper] with lower < upper", list(v))
        return v


# Lengths (and the coordinates of a and b) are kept to a range in which the float evaluators of `ik`
# and the search cannot overflow: squares of 1e154 already do.
MIN_LENGTH, MAX_LENGTH = 1e-6, 1e6   # metres


def _as_number(path, key, value, *, positive=False, coordinate=False) -> float:
    """A finite number; ``positive``: a length, in [MIN_LENGTH, MAX_LENGTH]; ``coordinate``: |v| <= MAX_LENGTH."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RobotFileError(path, key, "a number", value)
    try:
        value = float(value)
    except OverflowError:                  # an integer beyond the largest double
        raise RobotFileError(path, key, "a finite number", value) from None
    if not math.isfinite(value):
        raise RobotFileError(path, key, "a finite number", value)
    if positive and not value > 0:
        raise RobotFileError(path, key, "a positive number", value)
    if positive and not MIN_LENGTH <= value <= MAX_LENGTH:
        raise RobotFileError(path, key, f"a length from {MIN_LENGTH:g} to {MAX_LENGTH:g} m", value)
    if coordinate and not abs(value) <= MAX_LENGTH:
        raise RobotFileError(path, key, f"a coordinate of at most {MAX_LENGTH:g} m in magnitude", value)
    return value


def load_robot(path) -> Robot:
    """Read and validate a robot file."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotFileError(path, "(file)", "a readable UTF-8 TOML file", type(exc).__name__) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RobotFileError(path, "(syntax)", "valid TOML", str(exc)) from None
    except RecursionError:
        raise RobotFileError(path, "(syntax)", "valid TOML nested less deeply") from None
    except ValueError as exc:              # e.g. an integer past Python's digit limit for int(str)
        raise RobotFileError(path, "(syntax)", "valid TOML", str(exc)) from None
    return robot_from_dict(data, path)


def robot_from_dict(data: dict, path="<robot>") -> Robot:
    top = _Reader(path, data, "")
    top.check_keys(_TOP_KEYS, {"design", "home", "workspace"})
    if not isinstance(data["design"], str):
        raise RobotFileError(path, "design", "a design name such as '3-RFR'", data["design"])
    try:
        word = normalize_design_name(data["design"])
    except KeyError:
        raise RobotFileError(path, "design", "one of " + ", ".join(f"3-{w}" for w in DESIGNS),
                             data["design"]) from None
    name = data.get("name", "")
    if not isinstance(name, str):
        raise RobotFileError(path, "name", "a string", name)

    if ("geometry" in data) == ("legs" in data):
        raise RobotFileError(path, "geometry/legs", "exactly one of a [geometry] table or three [[legs]]")
    if "geometry" in data:
        legs = _symmetric(path, word, _table(path, data, "geometry"))
    else:
        raw = data["legs"]
        if not isinstance(raw, list) or len(raw) != 3 or not all(isinstance(t, dict) for t in raw):
            raise RobotFileError(path, "legs", "three [[legs]] tables", raw)
        legs = tuple(_explicit_leg(path, word, t, i) for i, t in enumerate(raw))
    for i, leg in enumerate(legs):
        _check_leg_limits(path, "geometry" if "geometry" in data else f"legs[{i}]", leg)

    home = _Reader(path, _table(path, data, "home"), "home.")
    home.check_keys(_HOME_KEYS, {"pose"})
    home_pose = home.vector("pose", 3)
    home_curvatures = home.vector("curvatures", 3)

    ws = _Reader(path, _table(path, data, "workspace"), "workspace.")
    ws.check_keys(_WORKSPACE_KEYS, _WORKSPACE_KEYS)
    workspace = tuple(ws.interval(axis) for axis in ("x", "y", "phi"))
    for axis, (lo, hi), h in zip(("x", "y", "phi"), workspace, home_pose):
        if not lo <= h <= hi:
            raise RobotFileError(path, f"home.pose ({axis})", f"a pose inside workspace.{axis} = [{lo}, {hi}]", h)
    return Robot(word, legs, home_pose, workspace, home_curvatures, name, source=data)


def _table(path, data, name) -> dict:
    value = data[name]
    if not isinstance(value, dict):
        raise RobotFileError(path, name, "a table", value)
    return value


def _symmetric(path, word: str, table: dict):
    d = DESIGNS[word]
    r = _Reader(path, table, "geometry.")
    allowed = set(_GEOMETRY_KEYS)
    if not d.has_rigid_length:
        allowed.discard("rigid_length")
    if d.link_frame == "free":
        allowed.discard("link_angle_offset_deg")
    if d.prismatic is None:
        allowed -= {"prismatic_angle_offset_deg", "stroke_limits"}
    required = {"base_radius", "platform_radius", "link_length"} | ({"rigid_length"} if d.has_rigid_length else set())
    r.check_keys(allowed, required)
    angles = r.vector("leg_angles_deg", 3, default=(90.0, 210.0, 330.0))
    offset = r.number("link_angle_offset_deg")
    p_offset = r.number("prismatic_angle_offset_deg")
    base, base_tol = r.length("base_radius")
    platform, platform_tol = r.length("platform_radius")
    link, link_tol = r.length("link_length")
    rigid, rigid_tol = r.length("rigid_length")
    twist = math.radians(r.number("twist_deg", default=0.0))
    legs = symmetric_legs(
        word,
        base_radius=base,
        platform_radius=platform,
        link_length=link,
        leg_angles=tuple(math.radians(a) for a in angles),
        twist=twist,
        rigid_length=rigid,
        link_angle_offset=None if offset is None else math.radians(offset),
        prismatic_angle_offset=None if p_offset is None else math.radians(p_offset),
        curvature_limits=r.interval("curvature_limits"),
        stroke_limits=r.interval("stroke_limits"),
    )
    out = []
    for leg, t in zip(legs, (math.radians(a) for a in angles)):
        tol = []
        if base_tol:
            tol += _coordinate_ranges(("ax", "ay"), base_tol, t, leg.a)
        if platform_tol:
            tol += _coordinate_ranges(("bx", "by"), platform_tol, t + twist, leg.b)
        tol += [(name, *iv) for name, iv in (("l", link_tol), ("L", rigid_tol)) if iv]
        out.append(replace(leg, tolerances=tuple(tol)) if tol else leg)
    return tuple(out)


def _coordinate_ranges(names, radius_range, angle: float, nominal) -> list:
    """x, y of r (cos t, sin t) for r in the range: linear in r, so its ends, widened by an ulp
    each way for the rounding of the products, and holding the nominal point."""
    out = []
    for name, f, v in zip(names, (math.cos(angle), math.sin(angle)), nominal):
        ends = sorted((radius_range[0] * f, radius_range[1] * f))
        lo = min(math.nextafter(ends[0], -math.inf), v)
        hi = max(math.nextafter(ends[1], math.inf), v)
        out.append((name, lo, hi))
    return out


def _explicit_leg(path, word: str, table: dict, i: int) -> Leg:
    d = DESIGNS[word]
    r = _Reader(path, table, f"legs[{i}].")
    allowed = {"a", "b", "link_length", "curvature_limits"}
    required = {"a", "b", "link_length"}
    if d.link_frame != "free":
        allowed.add("link_angle_deg")
        required.add("link_angle_deg")
    if d.has_rigid_length:
        allowed.add("rigid_length")
        required.add("rigid_length")
    if d.prismatic is not None:
        allowed |= {"prismatic_angle_deg", "stroke_limits"}
        required.add("prismatic_angle_deg")
    r.check_keys(allowed, required)
    psi = r.number("link_angle_deg")
    sigma = r.number("prismatic_angle_deg")
    link, link_tol = r.length("link_length")
    rigid, rigid_tol = r.length("rigid_length")
    return Leg(word=word, a=r.vector("a", 2, coordinate=True), b=r.vector("b", 2, coordinate=True),
               link_length=link,
               link_angle=None if psi is None else math.radians(psi),
               rigid_length=rigid,
               prismatic_angle=None if sigma is None else math.radians(sigma),
               curvature_limits=r.interval("curvature_limits"),
               stroke_limits=r.interval("stroke_limits"),
               tolerances=tuple((name, *iv) for name, iv in (("l", link_tol), ("L", rigid_tol)) if iv))


def _check_leg_limits(path, prefix: str, leg: Leg) -> None:
    """|k| <= 2 pi / l, checked exactly: beyond it the arc overlaps itself."""
    if leg.curvature_limits is None:
        return
    longest = max([leg.link_length] + [hi for name, _, hi in leg.tolerances if name == "l"])
    for bound in leg.curvature_limits:
        if arb(abs(bound)) * arb(longest) > 2 * arb.pi():
            raise RobotFileError(path, f"{prefix}.curvature_limits",
                                 f"|k| <= 2 pi / link_length = {full_circle_curvature(longest)!r}"
                                 + (" (the longest link in tolerance)" if longest != leg.link_length else ""),
                                 list(leg.curvature_limits))
