"""The design verification report: one self-contained HTML file (and optionally a PDF) per map.

The first screen answers the designer's question, in mm and degrees with the
SI values beside: which robot (design, name, map file, parameters and
tolerances), which home posture and working mode, whether the map was
verified (a report whose map was not re-checked says so and does not look
like a pass), the proven singularity-free disc, box and orientation range
about home with their upper bounds and what limits each, and the error bar
(the undecided volume).  The details follow as tables, then the pictures,
an interactive 3-D view of the map (self-contained JavaScript, no network),
and the provenance (date, command line, the map's sha256, versions).

The report is built once as a list of blocks (headings, paragraphs, tables,
figures) and rendered twice from it: to HTML, and to a typeset PDF with
ReportLab's page layout (a pip-installable library with no system
dependencies, so ``pip install .`` alone makes ``report --pdf`` work; the
fonts are the DejaVu faces matplotlib ships).  Everything
in it is computed from the map file alone, so a reviewer can regenerate it.
"""

from __future__ import annotations

import base64
import datetime
import html
import io
import json
import math
import platform
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pcr_certify.certify.data import NO_MODE, CellKind, Status

from .aspect import MapContradiction, home_aspect
from .claims import check_claims
from .export import write_file
from .mapfile import SCHEMA, RegionMap
from .summary import LEAF_CLASSES, deg, leaf_class, mm, number, si, volumes
from .zones import zones as find_zones

__all__ = ["Analysis", "Verification", "analyse", "analysis_json", "analysis_text", "zone_limits", "report_blocks",
           "report_figures", "render_html", "write_report", "write_pdf"]


# -- the analysis -----------------------------------------------------------------------

@dataclass
class Verification:
    """What the independent checker said of the map file: None for status means it was not run."""

    status: str | None                  # "verified", "rejected" or None (not run)
    text: str = ""

    @property
    def ran(self) -> bool:
        return self.status is not None

    def __str__(self) -> str:
        return self.text or "verification not run"


@dataclass
class Analysis:
    """What the report says about a map, computed once."""

    map: RegionMap
    volumes: dict
    aspect: object | None                                   # the home aspect (regions.aspect.Aspect)
    zones: dict = field(default_factory=dict)
    claims: list = field(default_factory=list)              # {claim, paper, verdict, evidence}
    verification: Verification = field(default_factory=lambda: Verification(None))
    aspects: list = field(default_factory=list)             # every aspect known; the home aspect first
    sha256: str = ""
    size: int = 0
    created: str = ""
    command: str = ""
    tolerance_zones: list = field(default_factory=list)     # zone files (pcr-certify-zone/1) given, with checks
    contradiction: str = ""     # why the map's own claims contradict each other: no aspect, zone or claim drawn

    @property
    def rejected(self) -> bool:
        """The checker rejected the map, or its claims contradict each other."""
        return self.verification.status == "rejected" or bool(self.contradiction)

    def verdict(self) -> str:
        """The checker's word on the map, and the contradiction where the analysis met one."""
        contradicts = f"; REJECTED: the map contradicts itself: {self.contradiction}" if self.contradiction else ""
        return f"{self.verification}{contradicts}"

    # the names older callers use
    @property
    def robot(self):
        return self.map.robot

    @property
    def root(self):
        return self.map.root

    @property
    def leaves(self):
        return self.map.leaves


def _sha256(path) -> tuple[str, int]:
    """The file's sha256 and size, or ("", 0) if it cannot be read (a map made in memory)."""
    from .zonecheck import file_sha256

    try:
        return file_sha256(path), Path(path).stat().st_size
    except OSError:
        return "", 0


def analyse(m: RegionMap, verify: bool = True, ratios=None, workers: int = 1, progress=None,
            command: str = "", step=None, all_aspects: bool = False, zone_files=()) -> Analysis:
    """Everything the report says of a map in memory (a ``regions.mapfile.RegionMap``), computed once.

    With ``verify`` the independent checker re-proves every leaf of the map
    (``progress(leaf)`` after each) and its verdict goes into the report.
    ``step(what)``, a context manager, brackets the long steps after it
    (``pcr_certify.progress.Steps.step`` shows them on a terminal).
    ``all_aspects``: every generalized aspect of every mode too (``regions.aspect.all_aspects``; tens of
    seconds on a map of ten thousand leaves), not only home's.  ``zone_files``: zones bracketed to a
    tolerance (``pcr-certify zones``), each checked with its own map when ``verify`` is on.
    """
    step = step or _no_step
    verification = Verification(None)
    if verify:
        from pcr_certify.certify.parallel import executor

        from .verify import VerifyError, verify_document

        try:
            with executor(workers) as ex:
                r = verify_document(m, ex, progress=progress)
            verification = Verification("verified", f"verified: all {r['leaves']} leaves re-proven by the independent "
                                                    f"checker at {r['precision']} bits")
        except VerifyError as exc:
            verification = Verification("rejected", f"REJECTED: {exc}")
    contradiction = ""
    try:
        with step("the home aspect"):
            aspect = home_aspect(m.robot, m.leaves, m.root)
        with step("the zones about home and their upper bounds"):
            zones = find_zones(m.robot, aspect, m.leaves, m.root, m.precision, ratios) if aspect is not None else {}
        aspects, found = ([aspect] if aspect is not None else []), None
        if all_aspects:
            from .aspect import all_aspects as every_aspect

            with step("every aspect"):
                found = every_aspect(m.robot, m.leaves, m.root)
                aspects += _other_aspects(found, aspect)
        with step("the paper's claims"):
            # the map's evidence only: the symbolic and direct proofs are the ``claims`` command's
            claims = check_claims(m.robot, m.leaves, m.root, symbolic=False, direct=False, aspects=found,
                                  every_aspect=all_aspects)
    except MapContradiction as exc:
        # a map whose claims contradict each other is wrong (the checker, where it ran, rejects it too): the
        # report says so beside the checker's word, and draws no aspect, zone or claim from it
        contradiction = str(exc)
        aspect, zones, aspects, claims = None, {}, [], []
    tolerance_zones = []
    if zone_files:
        with step("the zone files"):
            tolerance_zones = [_zone_file(path, verify) for path in zone_files]
    sha, size = _sha256(m.path)
    return Analysis(m, volumes(m.leaves, m.root.volume()), aspect, zones, claims, verification,
                    aspects, sha, size,
                    datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat(), command,
                    tolerance_zones, contradiction)


def _other_aspects(found, home) -> list:
    """The generalized aspects (``regions.aspect.all_aspects``) other than home's, as rows the aspect table reads."""
    from types import SimpleNamespace

    out = []
    for g in found:
        if home is not None and (home.start, home.leaves[home.start]) in g.members:
            continue
        meets = sorted({b for f in g.folds for b in f.aspects if b != g.id})
        out.append(SimpleNamespace(name=f"aspect {g.id}" + (f" (meets {meets} across a fold)" if meets else ""),
                                   volume=g.volume, sign=g.sign, bounds=g.bounds, leaves=g.leaves,
                                   pose=g.representative, mode=g.label))
    return out


def _zone_file(path, verify: bool) -> dict:
    """A zone file's claim for the report, with the checker's verdict on it (or that it was not run)."""
    from .verify import VerifyError
    from .zonecheck import check_zone_file, read_zone_file

    doc = read_zone_file(path)                  # MapError, one line, if it is not a zone file
    verdict = "not re-checked"
    if verify:
        try:
            check_zone_file(path)
            verdict = "verified"
        except VerifyError as exc:
            verdict = f"REJECTED: {exc}"
    return {"path": str(path), "doc": doc, "verdict": verdict}


@contextmanager
def _no_step(what):
    yield


def analysis_json(a: Analysis) -> dict:
    """The aspect and the zones as plain data (``run --aspect home --json``; fields in the README)."""
    if a.aspect is None:
        return {"aspect": None, "zones": None}
    asp = a.aspect
    return {"aspect": {"mode": "home", "sign": asp.sign, "volume_fraction": float(asp.volume),
                       "volume": float(asp.volume * a.root.volume()), "bounds": [list(b) for b in asp.bounds],
                       "leaves": len(asp.leaves),
                       "undecided_touching_fraction": float(asp.undecided_touching),
                       "walls": {k: float(v) for k, v in sorted(asp.walls.items())}},
            "zones": {k: {**z.as_json(), "limited_by": limits} for (k, z), limits in
                      zip(a.zones.items(), (zone_limits(a).get(k) for k in a.zones))}}


def analysis_text(a: Analysis) -> str:
    """The aspect and the zones in a few lines (``run --aspect home``), in mm and degrees."""
    if a.contradiction:
        return f"home aspect: not drawn (the map contradicts itself: {a.contradiction})"
    if a.aspect is None:
        return "home aspect: none (the home mode is not proven regular at the home pose)"
    d = analysis_json(a)["aspect"]
    lines = [f"home aspect: {d['volume_fraction']:.2%} of X0 in {d['leaves']} leaves, det J "
             f"{'+' if d['sign'] > 0 else '-'}; undecided touching it {d['undecided_touching_fraction']:.2%} of X0"
             + (" (a --type2-only map: det J's sign alone; type I singularities and reachability are not mapped)"
                if a.map.type2_only else "")]
    limits = zone_limits(a)
    for name, z in a.zones.items():
        free, within = _zone_words(name, z)
        lines += [f"  {name}: proven free {free}", f"    a singularity proven within: {within}",
                  f"    limited by: {'; '.join(limits.get(name, []))}"]
    return "\n".join(lines)


# -- what limits each zone ----------------------------------------------------------------

_STATUS_WORDS = {"type2": "type II (det J = 0)", "undecided": "undecided volume (a finer eps may push it out)",
                 "unreachable": "unreachable poses", "discontinued": "a posture not proven to continue",
                 "limit": "a joint limit", "type1": "type I", NO_MODE: "no working mode"}


def _opens(leg):
    return [c for c in leg if c.kind != CellKind.FREE]


_WALLS: dict = {}


def _walls(asp) -> dict:
    """The aspect's boundary leaves -> (mode, status), built once per aspect (the zone table asks per leaf)."""
    got = _WALLS.get(id(asp))
    if got is None or got[0] is not asp:
        _WALLS.clear()
        got = _WALLS[id(asp)] = (asp, {m: (mode, status) for m, mode, status in asp.boundary})
    return got[1]


def _wall_words(a: Analysis, n: int) -> str:
    """Why leaf n is not in the home aspect, in a designer's words: type I of leg i, type II, a limit, ..."""
    asp, leaves = a.aspect, a.map.leaves
    walls = _walls(asp)
    if n not in walls:
        return f"{_STATUS_WORDS.get(leaf_class(leaves[n]), leaf_class(leaves[n]))} (not joined to the aspect)"
    mode, status = walls[n]
    if status not in ("type1", "limit") or not leaves[n].legs:
        return _STATUS_WORDS.get(status, str(status))
    inner = leaves[asp.reached_from[n]]
    postures = asp.leaves[asp.reached_from[n]]
    legs = []
    want = CellKind.FOLD if status == "type1" else CellKind.LIMIT
    for i, j in enumerate(postures or ()):
        cell = _opens(inner.legs[i])[j]
        if mode is not None:
            hit = _opens(leaves[n].legs[i])[mode[i]].kind == want
        else:
            hit = any(c.kind == want and max(cell.lo, c.lo) < min(cell.hi, c.hi) for c in leaves[n].legs[i])
        if hit:
            legs.append(i + 1)
    if status == "type1":
        return f"type I of leg {', '.join(map(str, legs))}" if legs else "type I"
    return (f"the curvature limit of leg {', '.join(map(str, legs))}" if legs
            else "a stroke limit" if a.robot.legs[0].design.prismatic else "a joint limit")


def _gap(lo, hi, h):
    return max(0.0, lo - h, h - hi)


def _edge(lo, hi, h):
    return max(0.0, min(h - lo, hi - h))


def zone_limits(a: Analysis) -> dict[str, list[str]]:
    """Per zone, what stops its lower bound: the nearest leaf outside the home aspect, or the edge of X0.

    Floats pick the blocker (the bound itself is the zone's, proven in exact
    rationals by ``regions.zones``); blockers within a relative 1e-9 of the
    nearest are all named.
    """
    if a.aspect is None or not a.zones:
        return {}
    leaves, root, members = a.map.leaves, a.map.root, a.aspect.leaves
    x0, y0, phi0 = a.robot.home_pose
    out = {}

    def name(found):
        best = min(d for d, _ in found)
        tol = 1e-9 * max(best, 1e-300)
        words = []
        for d, what in sorted(found, key=lambda t: t[0]):
            if d <= best + tol:
                w = "the edge of the mapped box X0" if what is None else _wall_words(a, what)
                if w not in words:
                    words.append(w)
        return words

    found = [(min(_edge(root.lo[0], root.hi[0], x0), _edge(root.lo[1], root.hi[1], y0)), None)]
    for n, lf in enumerate(leaves):
        b = lf.box
        if n not in members and b.lo[2] <= phi0 <= b.hi[2]:
            found.append((math.hypot(_gap(b.lo[0], b.hi[0], x0), _gap(b.lo[1], b.hi[1], y0)), n))
    out["disc"] = name(found)
    if "box" in a.zones:
        r = a.zones["box"].detail.get("ratios") or [w / 2 for w in root.widths]
        home = a.robot.home_pose
        found = [(min(_edge(root.lo[i], root.hi[i], home[i]) / r[i] for i in range(3)), None)]
        for n, lf in enumerate(leaves):
            if n not in members:
                found.append((max(_gap(lf.box.lo[i], lf.box.hi[i], home[i]) / r[i] for i in range(3)), n))
        out["box"] = name(found)
    sides = {}
    for side in (-1, 1):
        found = [((root.hi[2] - phi0) if side > 0 else (phi0 - root.lo[2]), None)]
        for n, lf in enumerate(leaves):
            b = lf.box
            if n in members or not (b.lo[0] <= x0 <= b.hi[0] and b.lo[1] <= y0 <= b.hi[1]):
                continue
            if side > 0 and b.hi[2] >= phi0:
                found.append((max(0.0, b.lo[2] - phi0), n))
            if side < 0 and b.lo[2] <= phi0:
                found.append((max(0.0, phi0 - b.hi[2]), n))
        sides[side] = name(found)
    out["orientation"] = [f"below: {'; '.join(sides[-1])}", f"above: {'; '.join(sides[1])}"]
    return out


def _zone_words(name: str, z) -> tuple[str, str]:
    """(proven free, singularity within) of a zone, in mm and degrees (lower bounds rounded down, upper up)."""
    if name == "disc":
        free = f"radius ≥ {mm(z.lower, 'down')} ({si(z.lower, 'm')})"
        within = "none proven in X0" if z.upper is None else f"radius ≤ {mm(z.upper, 'up')} ({si(z.upper, 'm')})"
    elif name == "box":
        hx, hy, hphi = z.detail["half_widths_lower"]
        free = f"±{mm(hx, 'down')} × ±{mm(hy, 'down')} × ±{deg(hphi, 'down')} (scale {z.lower:.6g} of the ratios)"
        if z.upper is None:
            within = "none proven in X0"
        else:
            rx, ry, rphi = (z.upper * q for q in z.detail["ratios"])
            within = f"±{mm(rx, 'up')} × ±{mm(ry, 'up')} × ±{deg(rphi, 'up')} (scale {z.upper:.6g})"
    else:
        d = z.detail
        free = (f"-{deg(d['minus_lower'], 'down')} ... +{deg(d['plus_lower'], 'down')} "
                f"(-{d['minus_lower']!r} ... +{d['plus_lower']!r} rad)")
        within = "; ".join(f"{side}: " + ("none proven in X0" if d.get(key) is None else
                                          f"within {sign}{deg(d[key], 'up')} ({sign}{d[key]!r} rad)")
                           for side, key, sign in (("below", "minus_upper", "-"), ("above", "plus_upper", "+")))
    return free, within


# -- the document as blocks ------------------------------------------------------------------
#
# Inline text of paragraphs and cells is a small markup both renderers read: already escaped
# text with <b>, <i>, <code>, <sub>, <sup> and <br/> only.  ``t()`` escapes plain text.

def t(text) -> str:
    return html.escape(str(text), quote=False)


@dataclass
class Heading:
    level: int
    text: str
    anchor: str = ""


@dataclass
class Para:
    markup: str
    cls: str = ""


@dataclass
class Table:
    head: list | None
    rows: list
    cls: str = ""
    row_classes: list | None = None      # a CSS class per row ("ok", "bad", "warn", "")
    widths: list | None = None           # relative column widths (PDF)
    caption: str = ""


@dataclass
class Picture:
    title: str
    png: bytes | None
    note: str = ""


@dataclass
class Banner:
    status: str                          # "ok", "bad" or "warn"
    title: str
    markup: str


@dataclass
class Viewer:
    data: dict                           # the 3-D view's boxes (see _viewer_data)


@dataclass
class PageBreak:
    pass


def _yes(v) -> str:
    return "yes" if v else "no"


def _or_none(v, fmt=str, none="not set") -> str:
    return none if v is None else fmt(v)


def _range_mm(lo, hi) -> str:
    return f"{mm(lo)} ... {mm(hi)}"


def _range_deg(lo, hi) -> str:
    return f"{deg(lo)} ... {deg(hi)}"


def _x0_text(box_lo, box_hi) -> str:
    return (f"x {_range_mm(box_lo[0], box_hi[0])}, y {_range_mm(box_lo[1], box_hi[1])}, "
            f"phi {_range_deg(box_lo[2], box_hi[2])}")


def _x0_si(box_lo, box_hi) -> str:
    return ", ".join(f"[{lo!r}, {hi!r}]" for lo, hi in zip(box_lo, box_hi)) + " (m, m, rad)"


def _volume_words(fraction, root) -> str:
    """A fraction of X0 as a percentage and as mm² · degrees (SI beside)."""
    v = float(fraction) * float(root.volume())
    return f"{float(fraction):.3%} of X0 = {number(v * 1e6 * 180 / math.pi)} mm²·° ({number(v)} m²·rad)"


def _home_mode(a: Analysis):
    """(postures at home as root indices, curvatures, det J at home) by floats, or None."""
    from pcr_certify.symbolic.postures import det_J, home_postures, leg_roots

    chosen = home_postures(a.robot)
    if chosen is None:
        return None
    roots = [leg_roots(leg, a.robot.home_pose) for leg in a.robot.legs]
    kappas = [r[j] for r, j in zip(roots, chosen)]
    return chosen, [len(r) for r in roots], kappas, det_J(a.robot, a.robot.home_pose, kappas)


def _polar(points):
    radii = [math.hypot(*p) for p in points]
    angles = [math.degrees(math.atan2(p[1], p[0])) % 360 for p in points]
    return radii, angles


def _same(values, rel=1e-9):
    return all(abs(v - values[0]) <= rel * max(1.0, abs(values[0])) for v in values)


def _parameter_summary(robot) -> str:
    """The robot's geometry in one paragraph of markup (the symmetric shorthand where it applies)."""
    legs = robot.legs
    ra, ta = _polar([lg.a for lg in legs])
    rb, tb = _polar([lg.b for lg in legs])
    parts = []
    if _same(ra):
        parts.append(f"base points at radius {t(mm(ra[0]))}, angles {', '.join(f'{v:.4g}°' for v in ta)}")
    if _same(rb):
        twist = [((b - c + 180) % 360) - 180 for b, c in zip(tb, ta)]
        parts.append(f"platform points at radius {t(mm(rb[0]))}"
                     + (f", twisted by {twist[0]:.4g}°" if _same(twist) and abs(twist[0]) > 1e-9 else ""))
    lengths = [lg.link_length for lg in legs]
    parts.append(f"link length l = {t(mm(lengths[0]))}" if _same(lengths)
                 else "link lengths l = " + ", ".join(t(mm(v)) for v in lengths))
    if legs[0].rigid_length is not None:
        parts.append("rigid link L = " + ", ".join(sorted({t(mm(lg.rigid_length)) for lg in legs})))
    kr = [lg.k_range for lg in legs]
    full = all(math.isclose(-lo, hi, rel_tol=1e-12) and math.isclose(hi * lg.link_length, 2 * math.pi, rel_tol=1e-9)
               for (lo, hi), lg in zip(kr, legs))
    parts.append("curvature limits |kappa| ≤ 2π/l (the closed circle)" if full
                 else "curvature limits " + "; ".join(f"[{lo:.4g}, {hi:.4g}] 1/m" for lo, hi in kr))
    if any(lg.stroke_limits for lg in legs):
        parts.append("stroke limits " + "; ".join(_or_none(lg.stroke_limits, lambda s: _range_mm(*s), "none")
                                                 for lg in legs))
    tol = [(i, name, lo, hi) for i, lg in enumerate(legs, 1) for name, lo, hi in lg.tolerances]
    parts.append(f"tolerances on {len(tol)} parameters (every claim holds for every robot within them)" if tol
                 else "no tolerances (nominal parameters)")
    return "; ".join(parts) + "."


_PARAM_NAMES = {"ax": ("a_x", "mm"), "ay": ("a_y", "mm"), "bx": ("b_x", "mm"), "by": ("b_y", "mm"),
                "l": ("link length l", "mm"), "psi": ("link frame angle psi", "deg"),
                "L": ("rigid length L", "mm"), "sigma": ("prismatic axis angle sigma", "deg")}


def _value(v, unit):
    return f"{mm(v) if unit == 'mm' else deg(v)} <span class='si'>({si(v, 'm' if unit == 'mm' else 'rad')})</span>"


def _parameter_rows(robot) -> list:
    rows = []
    names = robot.legs[0].design.parameters
    for name in names:
        label, unit = _PARAM_NAMES[name]
        cells = [t(label)]
        for leg in robot.legs:
            nominal = dict(zip(names, leg.parameters()))[name]
            tol = {n: (lo, hi) for n, lo, hi in leg.tolerances}.get(name)
            text = _value(nominal, unit)
            if tol:
                lo, hi = tol
                text += (f"<br/>within [{mm(lo) if unit == 'mm' else deg(lo)}, "
                         f"{mm(hi) if unit == 'mm' else deg(hi)}]")
            cells.append(text)
        rows.append(cells)
    rows.append(["curvature limits kappa"] + [f"[{lo:.6g}, {hi:.6g}] 1/m" for lo, hi in (lg.k_range for lg in robot.legs)])
    if robot.legs[0].design.prismatic:
        rows.append(["stroke limits"] + [_or_none(lg.stroke_limits, lambda s: t(_range_mm(*s)), "unlimited")
                                         for lg in robot.legs])
    return rows


def _first_screen(a: Analysis) -> list:
    m, robot = a.map, a.robot
    out = [Heading(1, f"Design verification report: {robot.design_name} {robot.name}".rstrip(), "top"),
           Para(f"Map <code>{t(m.path)}</code> · sha256 <code>{t(a.sha256[:16])}…</code> · "
                f"report of {t(a.created)} · pcr-certify {t(_version())}", "meta")]
    v = a.verification
    if a.contradiction:
        out.append(Banner("bad", "Map REJECTED: its own claims contradict each other: do not use these results",
                          t(a.contradiction)))
    if v.status == "verified":
        out.append(Banner("ok", "Map verified", t(v.text)))
    elif v.status == "rejected":
        out.append(Banner("bad", "Map REJECTED by the checker: do not use these results", t(v.text)))
    else:
        out.append(Banner("warn", "Map NOT verified: the independent checker was not run",
                          "The figures below are the engine's claims, not yet re-proven. Run "
                          f"<code>pcr-certify verify {t(m.path)}</code> or make the report without "
                          "<code>--no-verify</code>."))
    if m.run.get("stopped_early"):
        out.append(Banner("warn", "The run stopped early",
                          f"{t(m.run['stopped_early'])}: the rest of X0 is undecided."))
    out.append(Heading(2, "Singularity-free zones about home", "zones"))
    if a.contradiction:
        out.append(Para("<b>Not drawn.</b> The map's own claims contradict each other "
                        f"({t(a.contradiction)}): no zone is drawn from it.", "bad"))
    elif a.aspect is None:
        out.append(Para("<b>None.</b> The home working mode is not proven regular at the home pose (or home lies "
                        "outside X0, or does not close): the map proves no singularity-free zone about home.", "bad"))
    else:
        limits = zone_limits(a)
        rows = []
        what = {"disc": "disc in (x, y) at the home orientation", "box": "box in (x, y, phi) about home",
                "orientation": "orientation range at the home position"}
        for name, z in a.zones.items():
            free, within = _zone_words(name, z)
            rows.append([f"<b>{t(what[name])}</b>", t(free), t(within), t("; ".join(limits.get(name, [])))])
        out.append(Table(["zone", "proven free (every pose regular in the home mode)",
                          "a singularity proven within", "limited by"], rows, "zones", widths=[2.2, 3, 2.6, 2.6]))
    out.append(Table(None, _key_facts(a), "facts", widths=[1.6, 6]))
    return out


def _key_facts(a: Analysis) -> list:
    m, robot = a.map, a.robot
    x, y, phi = robot.home_pose
    home = _home_mode(a)
    rows = [["robot", f"<b>{t(robot.design_name)}</b> {t(robot.name)} ({t(robot.legs[0].design.chain)})"],
            ["parameters", _parameter_summary(robot)]]
    if home is None:
        rows.append(["home", f"{t(mm(x))}, {t(mm(y))}, {t(deg(phi))}: <b>some leg does not close there</b>"])
    else:
        chosen, counts, kappas, det = home
        rows.append(["home posture", f"x = {t(mm(x))}, y = {t(mm(y))}, phi = {t(deg(phi))} "
                     f"<span class='si'>({x!r} m, {y!r} m, {phi!r} rad)</span>; curvatures kappa = "
                     + ", ".join(f"{k:.5g}" for k in kappas) + " 1/m"])
        rows.append(["working mode", f"mode {list(chosen)} (0-based labels: root " + ", ".join(
                     f"{j + 1} of {n}" for j, n in zip(chosen, counts))
                     + f" of legs 1, 2, 3 in increasing kappa); det J {'> 0' if det > 0 else '< 0'} at home"
                     + ("" if a.aspect is None else f" and all through its aspect (proven sign {a.aspect.sign:+d})")])
    if a.aspect is not None:
        rows.append(["home aspect", t(_volume_words(a.aspect.volume, m.root))
                     + f" in {len(a.aspect.leaves)} leaves: the poses reached from home without a singularity"])
    undecided = a.volumes["by_leaf"].get(Status.UNDECIDED, 0)
    touching = a.aspect.undecided_touching if a.aspect is not None else 0
    rows.append(["error bar", f"undecided: {t(_volume_words(undecided, m.root))}"
                 + (f"; of it touching the home aspect: {float(touching):.3%} of X0" if a.aspect is not None else "")])
    rows.append(["mapped box X0", f"{t(_x0_text(m.root.lo, m.root.hi))} <span class='si'>"
                 f"({t(_x0_si(m.root.lo, m.root.hi))})</span>; resolution eps "
                 + ", ".join(t(mm(e) if i < 2 else deg(e)) for i, e in enumerate(m.eps))])
    return rows


def _version() -> str:
    from pcr_certify import __version__

    return __version__


def _details(a: Analysis) -> list:
    m, robot = a.map, a.robot
    out = [PageBreak(), Heading(2, "Robot", "robot"),
           Para(f"{t(robot.design_name)}: {t(robot.legs[0].design.chain)}. Lengths in mm and angles in degrees, "
                "the exact SI value (m, rad) beside; points a_i in the fixed frame, b_i in the platform's."),
           Table(["parameter", "leg 1", "leg 2", "leg 3"], _parameter_rows(robot), widths=[2, 3, 3, 3])]
    s = m.settings
    eps_frac = [e / w for e, w in zip(m.eps, m.root.widths)]
    run = m.run
    out += [Heading(2, "Run", "run"), Table(["setting", "value"], [
        ["mapped box X0", f"{t(_x0_text(m.root.lo, m.root.hi))}<br/><span class='si'>{t(_x0_si(m.root.lo, m.root.hi))}</span>"],
        ["resolution eps", ", ".join(t(mm(e) if i < 2 else deg(e)) for i, e in enumerate(m.eps))
         + f" (1/{1 / eps_frac[0]:.4g}, 1/{1 / eps_frac[1]:.4g}, 1/{1 / eps_frac[2]:.4g} of X0's widths)"],
        ["working precision", f"{m.precision} bits (Arb)"],
        ["modes mapped", "every working mode" if s.get("postures") is None
         else ", ".join(f"postures {list(p)}" for p in s["postures"])],
        ["det J only (--type2-only)", _yes(m.type2_only)],
        ["budget", f"boxes: {_or_none(s.get('max_boxes'), none='no limit')}; time: "
                   f"{_or_none(s.get('time_limit'), lambda v: f'{v:g} s', 'no limit')}"],
        ["escalation", "undecided leaves retried at twice the precision" if s.get("escalate", True) else "off"],
        ["work done", f"{run.get('boxes', '?')} boxes, {run.get('leaves', len(m.leaves))} leaves in "
                      f"{_or_none(run.get('seconds'), lambda v: f'{v:.1f} s', '?')}"],
        ["stopped early", _or_none(run.get("stopped_early"), t, "no: the search finished")],
        ["map written by", f"pcr-certify {t(m.engine.get('version', '?'))}, engine {t(m.engine.get('engine', '?'))}"]],
        widths=[2, 6])]
    ver = a.verification
    out += [Heading(2, "Verification", "verification"), Table(None, [
        ["independent checker", {"verified": "<b>verified</b>", "rejected": "<b>REJECTED</b>"}.get(ver.status,
                                                                                              "<b>not run</b>")],
        ["what it said", t(ver.text) if ver.ran else "the report was made with --no-verify: nothing here is re-proven"],
        ["to re-check", f"<code>pcr-certify verify {t(m.path)}</code> (regions/verify.py: it loads none of the "
                        "engine's search code and re-proves every claim of the file at 32 bits more)"]],
        "facts", row_classes=[{"verified": "ok", "rejected": "bad"}.get(ver.status, "warn"), "", ""], widths=[1.6, 6])]
    v = a.volumes
    rows = [[t(s_), t(_volume_words(v["by_leaf"][s_], m.root))] for s_ in LEAF_CLASSES if v["by_leaf"].get(s_)]
    out += [Heading(2, "Volumes", "volumes"),
            Para("Each leaf counted once, by the worst status among its working modes ('regular' only when every "
                 "mode is regular; 'no working mode' where some leg closes nowhere)."),
            Table(["leaves by their worst mode", "volume"], rows, row_classes=[_status_class(r[0]) for r in rows],
                  widths=[2, 5])]
    mode_rows = []
    for label, st in sorted(v["by_mode"].items(), key=lambda kv: (kv[0] is not None, kv[0] or ())):
        mode_rows.append([t("every mode (det J ignores the postures)" if label is None else str(list(label)))]
                         + [f"{float(st[s_]):.2%}" if st.get(s_) else "" for s_ in Status])
    out += [Para("Per mode label [i, j, k]: 0-based indices into each leg's postures in increasing kappa within "
                 "each leaf (a label names a posture only within a leaf, so these are labels, not postures followed "
                 "across the map; the aspects below follow postures across faces):"),
            Table(["mode"] + [str(s_) for s_ in Status], mode_rows, "numbers")]
    out += _aspect_blocks(a)
    out += _zone_detail_blocks(a)
    out.append(Heading(2, "The paper's claims", "claims"))
    if a.contradiction:
        out.append(Para("<b>Not checked.</b> The map's own claims contradict each other: no claim is checked on it.",
                        "bad"))
        return out
    out += [Para("Each claim checked on this map only: 'confirmed on X0' means no counterexample in this box, for "
                 "this robot; 'not contradicted' means none proven, with undecided volume left."),
            Table(["claim", "paper", "verdict", "evidence"],
                  [[t(c.get("claim", "")), t(c.get("paper", "")), f"<b>{t(c.get('verdict', ''))}</b>",
                    t(c.get("evidence", ""))] for c in a.claims],
                  row_classes=[_verdict_class(c.get("verdict", "")) for c in a.claims], widths=[3, 1.2, 1.6, 5])]
    return out


def _status_class(s) -> str:
    return {"regular": "ok", "type1": "bad", "type2": "bad", "limit": "bad", "undecided": "warn"}.get(str(s), "")


def _verdict_class(v: str) -> str:
    v = str(v)
    return "bad" if v.startswith("contradicted") else "ok" if v.startswith("confirmed") else "warn"


def _aspect_rows(a: Analysis) -> list:
    rows = []
    for k, asp in enumerate(a.aspects):
        start = a.map.leaves[getattr(asp, "start", 0)]
        rep = getattr(asp, "pose", None) or getattr(asp, "representative", None) or start.box.centre
        mode = getattr(asp, "mode", None)
        if mode is None:
            mode = asp.leaves.get(getattr(asp, "start", 0)) if isinstance(asp.leaves, dict) else None
        b = asp.bounds
        rows.append([t(getattr(asp, "name", None) or ("home" if k == 0 and asp is a.aspect else f"aspect {k + 1}")),
                     t("every mode" if mode is None else str(list(mode))),
                     f"{asp.sign:+d}", t(_volume_words(asp.volume, a.map.root)), str(len(asp.leaves)),
                     t(_x0_text([lo for lo, _ in b], [hi for _, hi in b])),
                     t(f"{mm(rep[0])}, {mm(rep[1])}, {deg(rep[2])}")])
    return rows


def _aspect_blocks(a: Analysis) -> list:
    out = [Heading(2, "Home aspect", "home-aspect")]
    if a.contradiction:
        out.append(Para("<b>Not drawn.</b> The map's own claims contradict each other: no aspect is drawn from it.",
                        "bad"))
    elif a.aspect is None:
        out.append(Para("No home aspect: the home mode is not proven regular at the home pose (or home is outside X0, "
                        "or does not close)."))
    else:
        asp = a.aspect
        out += [Para("The poses reached from home without crossing a singularity or a limit: the leaves reached by "
                     "following the home working mode across faces where each posture provably continues, all "
                     "regular with one sign of det J."
                     + (" <b>A --type2-only map:</b> the aspect follows det J's sign alone; type I singularities and "
                        "reachability are not mapped, so it may hold poses the robot cannot reach." if a.map.type2_only
                        else "")),
                Table(None, [["volume", t(_volume_words(asp.volume, a.map.root))],
                             ["leaves", str(len(asp.leaves))],
                             ["det J", f"{'> 0' if asp.sign > 0 else '< 0'} all through it"],
                             ["bounding box", t(_x0_text([lo for lo, _ in asp.bounds], [hi for _, hi in asp.bounds]))],
                             ["error bar", f"undecided volume across its faces: {float(asp.undecided_touching):.3%} "
                                           "of X0"]], "facts", widths=[1.6, 6])]
        walls = [[t(_STATUS_WORDS.get(k, k) if k != "type1" else "type I (a leg posture folds)"),
                  f"{float(v):.3%} of X0"] for k, v in sorted(asp.walls.items())]
        out += [Para("What bounds it: its neighbours across faces, by what they are for the home mode ('undecided' is "
                     "the error bar, the rest are proven walls):"),
                Table(["neighbour", "volume"], walls, row_classes=[_status_class(w) for w in sorted(asp.walls)],
                      widths=[4, 2])]
    out.append(Heading(2, "Aspects", "aspects"))
    if not a.aspects:
        out.append(Para("No aspect is known for this map."))
        return out
    out += [Para("Every aspect the analysis found (the home aspect first): a face-connected region where one "
                 "working mode, followed across faces, is regular with one sign of det J."),
            Table(["aspect", "mode (at its start)", "det J", "volume", "leaves", "bounding box", "a pose in it"],
                  _aspect_rows(a), widths=[1, 1.5, 0.7, 2.4, 0.8, 3, 2])]
    return out


def _pose_words(p) -> str:
    return f"({mm(p[0])}, {mm(p[1])}, {deg(p[2])})"


def _zone_detail_blocks(a: Analysis) -> list:
    if not a.zones:
        return []
    rows = []
    for name, z in a.zones.items():
        kind = {"type2": "type II: det J proven > 0 at one pose and < 0 at the other",
                "type1": "type I: a posture folds between these poses"}.get(z.detail.get("upper_from"), "")
        rows.append([t(name), f"{z.lower!r}", _or_none(z.upper, repr, "none proven in X0"),
                     "" if z.witness is None else t(kind + ": " + "; ".join(_pose_words(p) for p in z.witness))])
    box = a.zones.get("box")
    notes = []
    if box is not None:
        r = box.detail.get("ratios")
        notes.append(f"The box zone is home ± s × ratios with ratios ({t(mm(r[0]))}, {t(mm(r[1]))}, {t(deg(r[2]))}); "
                     "s is the number in the table.")
    notes.append("Lower bounds are proven: every pose of the zone is regular in the home mode. Upper bounds are "
                 "proven: the zone of that size holds a singular pose, between the two witnesses.")
    return [Heading(2, "Zones in detail", "zone-detail"),
            Table(["zone", "proven free up to (SI: m, scale, rad)", "singularity within", "the singularity behind the "
                   "upper bound"], rows, widths=[1.2, 2, 2, 5])] + [Para(n) for n in notes] + \
        _tolerance_zone_blocks(a)


def _tolerance_zone_blocks(a: Analysis) -> list:
    if not a.tolerance_zones:
        return []
    units = {"disc": ("radius", mm), "orientation": ("nearer side", deg), "box": ("scale s of the ratios", repr)}
    rows = []
    for z in a.tolerance_zones:
        d = z["doc"]
        what, fmt = units.get(d.get("kind"), ("size", repr))
        up = d.get("upper")
        through_legs = (d.get("detail") or {}).get("lower_from") == "legs"
        rows.append([t(f"{d.get('kind')} about {_pose_words(d.get('centre', (0, 0, 0)))}"), t(what),
                     t(f"{fmt(d.get('lower'))} ({d.get('lower')!r}), "
                       + ("through the legs' own coordinates" if through_legs else "from its map's aspect")),
                     t("none proven" if up is None else f"{fmt(up)} ({up!r}), {d.get('upper_from')}"),
                     t("-" if d.get("relative_bracket") is None else f"{d['relative_bracket']:.2e} "
                       f"(tolerance {d.get('tolerance')!r})"), t(z["verdict"]), t(z["path"])])
    return [Heading(2, "Zones to a tolerance", "tolerance-zones"),
            Para("Zones bracketed directly (<code>pcr-certify zones</code>), not to this map's grid: each from its own "
                 "zone file and map, re-checked by the checker when the report verifies."),
            Table(["zone", "size", "proven free up to", "singularity within", "bracket", "check", "file"], rows,
                  row_classes=["ok" if z["verdict"] == "verified" else "bad" if z["verdict"].startswith("REJECTED")
                               else "warn" for z in a.tolerance_zones], widths=[2, 1.2, 1.8, 2.2, 1.6, 1.2, 1.8])]


def _provenance(a: Analysis) -> list:
    import flint

    m = a.map
    return [Heading(2, "Provenance", "provenance"), Table(None, [
        ["report made", t(a.created)],
        ["command line", f"<code>{t(a.command or '(from Python)')}</code>"],
        ["map file", f"<code>{t(m.path)}</code>, {a.size} bytes, schema {t(m.raw.get('schema') or SCHEMA)}"],
        ["map sha256", f"<code>{t(a.sha256 or 'unreadable')}</code>"],
        ["map made by", f"pcr-certify {t(m.engine.get('version', '?'))}, engine {t(m.engine.get('engine', '?'))}"],
        ["report made by", f"pcr-certify {t(_version())}, Python {t(platform.python_version())}, python-flint "
                           f"{t(getattr(flint, '__version__', '?'))}"]], "facts", widths=[1.6, 6])]


def report_blocks(a: Analysis, figures=None, viewer: bool = True) -> list:
    """The whole report as blocks: the first screen, the details, the pictures, the provenance."""
    blocks = _first_screen(a) + _details(a)
    blocks += [PageBreak(), Heading(2, "Pictures", "pictures")]
    if viewer:
        blocks += [Heading(3, "The map in 3-D (drag to turn, wheel to zoom)", "viewer"), Viewer(_viewer_data(a))]
    for title, png in (figures if figures is not None else _figures(a)):
        blocks.append(Picture(title, png))
    return blocks + _provenance(a)


# -- pictures -------------------------------------------------------------------------------------

def _figures(a: Analysis, slices: int = 2, progress=None):
    """(title, PNG bytes or None) of every picture of the report."""
    from . import plots

    m = a.map
    phi0 = a.robot.home_pose[2]
    shown = []

    def add(title, make):
        try:
            fig = make()
        except ValueError as exc:            # e.g. the robot does not close at home: say so, draw the rest
            shown.append((f"{title}: cannot be drawn ({exc})", None))
            return
        shown.append((title, _png(fig)))
        if progress is not None:
            progress()

    in_root = m.root.lo[2] <= phi0 <= m.root.hi[2]
    if in_root:
        add(f"Slice at the home orientation phi = {deg(phi0)}: the home aspect (outlined) and the zones",
            lambda: plots.slice_figure(m, phi0, aspect=a.aspect, zones=a.zones))
    lo, hi = m.root.lo[2], m.root.hi[2]
    for k in (0, slices + 1) if slices else ():
        phi = lo + (hi - lo) * (0.1 if k == 0 else 0.9)
        add(f"Slice at phi = {deg(phi)}", lambda phi=phi: plots.slice_figure(m, phi, aspect=a.aspect))
    if not m.type2_only and in_root:
        for leg in range(3):
            add(f"Number of postures of leg {leg + 1} at phi = {deg(phi0)}",
                lambda leg=leg: plots.posture_count_figure(m, leg, phi0))
    add("Singular and limit boxes in (x, y, phi), as the boxes they are", lambda: plots.singular_boxes_3d(m))
    add("The robot at home, with the lines of its rows of J", lambda: plots.robot_figure(a.robot, a.robot.home_pose))
    return shown


def _png(fig) -> bytes:
    """The picture at 120 dpi, its blank margins cropped (``plots.png_bytes``: one draw, no tight-bbox pass)."""
    from .plots import png_bytes

    return png_bytes(fig, dpi=120)


# -- the interactive 3-D view -------------------------------------------------------------------------

MAX_VIEWER_BOXES = 60_000
_VIEW_CLASSES = (   # key, label, colour, opacity, shown at first
    ("aspect", "home aspect", "#009E73", 0.10, False),
    ("regular", "regular, outside the home aspect", "#56B4E9", 0.06, False),
    ("type1", "type I singularity", "#E69F00", 0.55, True),
    ("type2", "type II singularity", "#D55E00", 0.90, True),
    ("limit", "joint limit", "#CC79A7", 0.60, True),
    ("undecided", "undecided", "#6E6E6E", 0.35, True),
    ("unreachable", "unreachable", "#BDBDBD", 0.05, False),
    (NO_MODE, "no working mode", "#555555", 0.05, False),
)


def _viewer_data(a: Analysis) -> dict:
    m = a.map
    keys = [c[0] for c in _VIEW_CLASSES]
    members = a.aspect.leaves if a.aspect is not None else {}
    kinds = np.empty(len(m.leaves), dtype=np.uint8)
    for n, lf in enumerate(m.leaves):
        c = leaf_class(lf)
        kinds[n] = keys.index("aspect" if n in members else str(c) if str(c) in keys else NO_MODE)
    order = np.arange(len(m.leaves))
    if len(order) > MAX_VIEWER_BOXES:    # keep every singular box first, then a fixed sample of the rest
        rank = np.array([0 if keys[k] in ("type1", "type2", "limit", "undecided") else 1 for k in kinds])
        rng = np.random.default_rng(0)
        order = np.lexsort((rng.random(len(order)), rank))[:MAX_VIEWER_BOXES]
        order.sort()
    scale = np.array([1e3, 1e3, 180 / math.pi])
    lo = np.array([m.leaves[n].box.lo for n in order], dtype=float).reshape(-1, 3) * scale
    hi = np.array([m.leaves[n].box.hi for n in order], dtype=float).reshape(-1, 3) * scale
    boxes = np.stack([lo, hi], axis=2).reshape(-1, 6).astype("<f4")
    counts = np.bincount(kinds, minlength=len(keys))
    return {"root": [[lo_ * s, hi_ * s] for lo_, hi_, s in zip(m.root.lo, m.root.hi, scale)],
            "home": [v * s for v, s in zip(a.robot.home_pose, scale)],
            "classes": [{"key": k, "label": lab, "colour": col, "alpha": al, "on": on, "count": int(counts[i])}
                        for i, (k, lab, col, al, on) in enumerate(_VIEW_CLASSES)],
            "boxes": base64.b64encode(boxes.tobytes()).decode(),
            "kinds": base64.b64encode(kinds[order].astype(np.uint8).tobytes()).decode(),
            "shown": int(len(order)), "total": int(len(m.leaves))}


# -- HTML ------------------------------------------------------------------------------------------

STYLE = """
:root{--ok:#0a6e3a;--okbg:#e3f4ea;--bad:#a4161a;--badbg:#fde4e4;--warn:#7a4b00;--warnbg:#fff1d6;--line:#d0d4da}
*{box-sizing:border-box}
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;color:#1d2026;margin:0;
 line-height:1.4;background:#fff}
main{max-width:1180px;margin:0 auto;padding:14px 22px 40px}
h1{font-size:1.45rem;margin:0 0 2px}
h2{font-size:1.12rem;margin:22px 0 6px;border-bottom:1px solid var(--line);padding-bottom:3px}
h3{font-size:1rem;margin:16px 0 6px}
p{margin:5px 0}
p.meta{color:#5a606b;font-size:.86rem;margin-bottom:8px}
code{font-family:"DejaVu Sans Mono",Menlo,Consolas,monospace;font-size:.88em}
.si{color:#5a606b;font-size:.9em}
.banner{border-radius:6px;padding:7px 12px;margin:6px 0 4px;border:1px solid}
.banner b.title{font-size:1.05rem;display:block}
.banner.ok{background:var(--okbg);border-color:var(--ok);color:var(--ok)}
.banner.bad{background:var(--badbg);border-color:var(--bad);color:var(--bad)}
.banner.warn{background:var(--warnbg);border-color:#c98a00;color:var(--warn)}
.banner.warn b.title::before{content:"\\26A0  "}
.banner.bad b.title::before{content:"\\2716  "}
.banner.ok b.title::before{content:"\\2714  "}
table{border-collapse:collapse;margin:4px 0 8px;width:100%;font-size:.88rem}
th,td{border:1px solid var(--line);padding:3px 7px;text-align:left;vertical-align:top}
th{background:#eef1f5;font-weight:600}
table.facts td:first-child{font-weight:600;white-space:nowrap;width:1%;background:#f7f8fa}
table.zones td:first-child{width:20%}
table.numbers td{text-align:right}table.numbers td:first-child{text-align:left}
tr.ok td:first-child{border-left:4px solid var(--ok)}tr.bad td:first-child{border-left:4px solid var(--bad)}
tr.warn td:first-child{border-left:4px solid #c98a00}
p.bad{color:var(--bad)}
figure{margin:10px 0 18px}figure img{max-width:100%;border:1px solid var(--line)}
figcaption{font-weight:600;margin-bottom:4px}
nav{font-size:.85rem;margin:2px 0 6px;color:#5a606b}nav a{color:#1f5fa8;margin-right:10px}
#viewer{display:flex;gap:12px;align-items:flex-start;flex-wrap:wrap}
#viewer canvas{border:1px solid var(--line);background:#fbfbfc;cursor:grab;touch-action:none}
#viewer .side{font-size:.85rem;min-width:220px}
#viewer label{display:block;margin:2px 0}
#viewer .sw{display:inline-block;width:12px;height:12px;border:1px solid #777;margin-right:5px;vertical-align:-1px}
@media print{.pagebreak{page-break-before:always}nav,#viewer{display:none}}
"""


def _banner_html(b: Banner) -> str:
    return f"<div class='banner {b.status}' id='verdict'><b class='title'>{t(b.title)}</b>{b.markup}</div>"


def _table_html(tb: Table) -> str:
    out = [f"<table class='{tb.cls}'>" if tb.cls else "<table>"]
    if tb.head:
        out.append("<tr>" + "".join(f"<th>{h if '<' in str(h) else t(h)}</th>" for h in tb.head) + "</tr>")
    for k, row in enumerate(tb.rows):
        cls = tb.row_classes[k] if tb.row_classes and tb.row_classes[k] else ""
        out.append((f"<tr class='{cls}'>" if cls else "<tr>") + "".join(f"<td>{c}</td>" for c in row) + "</tr>")
    return "\n".join(out + ["</table>"])


def _block_html(b) -> str:
    if isinstance(b, Heading):
        anchor = f"<a id='{b.anchor}'></a>" if b.anchor else ""
        return f"{anchor}<h{b.level}>{t(b.text)}</h{b.level}>"
    if isinstance(b, Para):
        return f"<p class='{b.cls}'>{b.markup}</p>" if b.cls else f"<p>{b.markup}</p>"
    if isinstance(b, Table):
        return _table_html(b)
    if isinstance(b, Banner):
        return _banner_html(b)
    if isinstance(b, Picture):
        if b.png is None:
            return f"<figure><figcaption>{t(b.title)}</figcaption></figure>"
        return (f"<figure><figcaption>{t(b.title)}</figcaption><img alt='{t(b.title)}' "
                f"src='data:image/png;base64,{base64.b64encode(b.png).decode()}'></figure>")
    if isinstance(b, Viewer):
        return _viewer_html(b.data)
    if isinstance(b, PageBreak):
        return "<div class='pagebreak'></div>"
    raise TypeError(type(b))


_NAV = [("zones", "zones"), ("robot", "robot"), ("run", "run"), ("verification", "verification"),
        ("volumes", "volumes"), ("home-aspect", "home aspect"),
        ("claims", "claims"), ("pictures", "pictures"), ("viewer", "3-D view"), ("provenance", "provenance")]


def render_html(a: Analysis, blocks) -> str:
    body = []
    for k, b in enumerate(blocks):
        body.append(_block_html(b))
        if k == 1:   # after the title and its line of provenance
            body.append("<nav>" + "".join(f"<a href='#{h}'>{t(w)}</a>" for h, w in _NAV) + "</nav>")
    title = f"{a.robot.design_name} {a.robot.name}".strip()
    return ("<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>Design verification report: {t(title)}</title><style>{STYLE}</style></head>"
            "<body><main>\n" + "\n".join(body) + "\n</main></body></html>\n")


def _viewer_html(data: dict) -> str:
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    note = ("" if data["shown"] == data["total"] else
            f"<p class='si'>{data['shown']} of {data['total']} leaves embedded: every singular, limit and undecided "
            "one first, then a fixed sample of the rest.</p>")
    return (f"<div id='viewer'><canvas id='view3d' width='760' height='560' role='img' "
            f"aria-label='the map in three dimensions'></canvas><div class='side' id='view3d-side'>"
            f"<noscript>The 3-D view needs JavaScript; the static pictures below show the same map.</noscript></div>"
            f"</div>{note}<script id='view3d-data' type='application/json'>{payload}</script>"
            f"<script>{VIEWER_JS}</script>")


VIEWER_JS = r"""
(function(){
"use strict";
var D=JSON.parse(document.getElementById('view3d-data').textContent);
var cv=document.getElementById('view3d'),cx=cv.getContext('2d'),side=document.getElementById('view3d-side');
function dec(s,T){var b=atob(s),u=new Uint8Array(b.length);for(var i=0;i<b.length;i++)u[i]=b.charCodeAt(i);
 return new T(u.buffer);}
var B=dec(D.boxes,Float32Array),K=dec(D.kinds,Uint8Array),N=K.length,R=D.root;
var cen=[0,1,2].map(function(a){return (R[a][0]+R[a][1])/2;}),half=[0,1,2].map(function(a){return (R[a][1]-R[a][0])/2||1;});
var on=D.classes.map(function(c){return c.on;}),cut=1.0,yaw=-0.6,pitch=0.45,zoom=1.0,drag=null;
function rgb(h){return [parseInt(h.substr(1,2),16),parseInt(h.substr(3,2),16),parseInt(h.substr(5,2),16)];}
var RGB=D.classes.map(function(c){return rgb(c.colour);});
var html='<b>show</b>';
D.classes.forEach(function(c,i){if(!c.count)return;
 html+='<label><input type="checkbox" data-k="'+i+'"'+(c.on?' checked':'')+'> <span class="sw" style="background:'+c.colour+
 '"></span>'+c.label+' <span class="si">('+c.count+')</span></label>';});
html+='<p><label>cut at phi &le; <span id="view3d-cut"></span><br><input type="range" min="0" max="1000" value="1000" '+
 'id="view3d-slider" style="width:200px"></label></p><p class="si">drag: turn &middot; wheel: zoom &middot; '+
 'double click: reset<br>axes in mm, mm and degrees</p>';
side.innerHTML+=html;
side.querySelectorAll('input[type=checkbox]').forEach(function(el){el.addEventListener('change',function(){
 on[+el.getAttribute('data-k')]=el.checked;draw();});});
var sl=document.getElementById('view3d-slider'),cl=document.getElementById('view3d-cut');
sl.addEventListener('input',function(){cut=sl.value/1000;draw();});
function rot(p){var x=(p[0]-cen[0])/half[0],y=(p[1]-cen[1])/half[1],z=(p[2]-cen[2])/half[2];
 var c=Math.cos(yaw),s=Math.sin(yaw),x1=c*x-s*y,y1=s*x+c*y,cp=Math.cos(pitch),sp=Math.sin(pitch);
 return [x1, cp*z - sp*y1, sp*z + cp*y1];}
function scr(v){var f=Math.min(cv.width,cv.height)*0.31*zoom;return [cv.width/2+f*v[0], cv.height/2-f*v[1], v[2]];}
function P(p){return scr(rot(p));}
function draw(){
 var W=cv.width,H=cv.height;cx.clearRect(0,0,W,H);
 var phiCut=R[2][0]+cut*(R[2][1]-R[2][0]);cl.textContent=phiCut.toFixed(2)+'\u00b0';
 var vis=[],depth=[];
 for(var n=0;n<N;n++){if(!on[K[n]])continue;var o=6*n;if(B[o+4]>phiCut)continue;
  var c=rot([(B[o]+B[o+1])/2,(B[o+2]+B[o+3])/2,(B[o+4]+B[o+5])/2]);vis.push(n);depth.push(c[2]);}
 var idx=vis.map(function(_,i){return i;});idx.sort(function(a,b){return depth[b]-depth[a];});
 var ax=[rot([cen[0]+half[0],cen[1],cen[2]]),rot([cen[0],cen[1]+half[1],cen[2]]),rot([cen[0],cen[1],cen[2]+half[2]])];
 var sgn=ax.map(function(v){return v[2]<0?1:0;});   // the face of each axis turned to the viewer (hi: 1)
 var shade=[0.80,0.92,1.0];
 for(var q=0;q<idx.length;q++){var n=vis[idx[q]],o=6*n,k=K[n],c=RGB[k],al=D.classes[k].alpha;
  var lo=[B[o],B[o+2],B[o+4]],hi=[B[o+1],B[o+3],B[o+5]];
  for(var a=0;a<3;a++){var f=[];var b1=(a+1)%3,b2=(a+2)%3;
   var corners=[[0,0],[1,0],[1,1],[0,1]];
   for(var j=0;j<4;j++){var p=[0,0,0];p[a]=sgn[a]?hi[a]:lo[a];
    p[b1]=corners[j][0]?hi[b1]:lo[b1];p[b2]=corners[j][1]?hi[b2]:lo[b2];f.push(P(p));}
   var s=shade[a];cx.fillStyle='rgba('+Math.round(c[0]*s)+','+Math.round(c[1]*s)+','+Math.round(c[2]*s)+','+al+')';
   cx.beginPath();cx.moveTo(f[0][0],f[0][1]);for(j=1;j<4;j++)cx.lineTo(f[j][0],f[j][1]);cx.closePath();cx.fill();}}
 // X0's frame and its axes
 cx.strokeStyle='#555';cx.lineWidth=1;cx.fillStyle='#222';cx.font='12px sans-serif';
 for(var e=0;e<12;e++){var a1=e>>2,bits=e&3,p0=[0,0,0],p1=[0,0,0];var u=(a1+1)%3,w=(a1+2)%3;
  p0[a1]=R[a1][0];p1[a1]=R[a1][1];p0[u]=p1[u]=R[u][bits&1];p0[w]=p1[w]=R[w][bits>>1];
  var s0=P(p0),s1=P(p1);cx.beginPath();cx.moveTo(s0[0],s0[1]);cx.lineTo(s1[0],s1[1]);cx.stroke();}
 var names=['x [mm]','y [mm]','phi [\u00b0]'];
 function lerp(p,q,t){return [p[0]+t*(q[0]-p[0]),p[1]+t*(q[1]-p[1])];}
 function num(v){return (Math.abs(v)>=100?v.toFixed(0):Math.abs(v)>=1?v.toFixed(1):v.toPrecision(2)).replace(/\.0$/,'');}
 for(a=0;a<3;a++){var pa=[R[0][0],R[1][0],R[2][0]],pb=pa.slice();pb[a]=R[a][1];
  var sa=P(pa),sb=P(pb),mid=lerp(sa,sb,0.5),lo=lerp(sa,sb,0.1);
  cx.font='bold 12px sans-serif';cx.fillText(names[a],mid[0]+6,mid[1]+14);cx.font='11px sans-serif';
  cx.fillText(num(R[a][0]),lo[0]+6,lo[1]+14);cx.fillText(num(R[a][1]),sb[0]+6,sb[1]+14);}
 var h=P(D.home);cx.fillStyle='#fff';cx.strokeStyle='#000';cx.beginPath();
 for(var i=0;i<10;i++){var r=i%2?4:9,t=Math.PI/2+i*Math.PI/5;cx.lineTo(h[0]+r*Math.cos(t),h[1]-r*Math.sin(t));}
 cx.closePath();cx.fill();cx.stroke();cx.fillStyle='#222';cx.fillText('home',h[0]+10,h[1]-8);
 cv.setAttribute('data-drawn',String(vis.length));
}
cv.addEventListener('pointerdown',function(e){drag=[e.clientX,e.clientY,yaw,pitch];cv.setPointerCapture(e.pointerId);});
cv.addEventListener('pointermove',function(e){if(!drag)return;yaw=drag[2]+(e.clientX-drag[0])*0.01;
 pitch=Math.max(-1.5,Math.min(1.5,drag[3]+(e.clientY-drag[1])*0.01));draw();});
cv.addEventListener('pointerup',function(){drag=null;});
cv.addEventListener('wheel',function(e){e.preventDefault();zoom*=Math.exp(-e.deltaY*0.001);draw();},{passive:false});
cv.addEventListener('dblclick',function(){yaw=-0.6;pitch=0.45;zoom=1;draw();});
draw();
})();
"""


# -- writing -----------------------------------------------------------------------------------------

def report_figures(a: Analysis, progress=None) -> list:
    """(title, PNG bytes or None) of every picture of the report: drawn once, for the HTML and the PDF alike."""
    return _figures(a, progress=progress)


def write_report(a: Analysis, out, pdf=None, progress=None, figures=None) -> None:
    """Write the HTML report to ``out`` (and the PDF to ``pdf``), each atomically, umask honoured."""
    figures = figures if figures is not None else _figures(a, progress=progress)
    page = render_html(a, report_blocks(a, figures))
    write_file(Path(out), lambda fh: fh.write(page.encode()))
    if pdf:
        write_pdf(a, pdf, figures)


def write_pdf(a: Analysis, path, figures=None) -> None:
    """The same report as a typeset PDF (ReportLab): title, the same first page, tables, pictures, page numbers."""
    blocks = report_blocks(a, figures if figures is not None else _figures(a), viewer=False)
    data = render_pdf(blocks, title=f"Design verification report: {a.robot.design_name} {a.robot.name}".strip(),
                      subject=f"map {a.map.path}, sha256 {a.sha256}")
    write_file(Path(path), lambda fh: fh.write(data))


# -- PDF -----------------------------------------------------------------------------------------------

_PDF_COLOURS = {"ok": ("#0a6e3a", "#e3f4ea"), "bad": ("#a4161a", "#fde4e4"), "warn": ("#7a4b00", "#fff1d6")}


def _fonts() -> tuple[str, str]:
    """Register matplotlib's DejaVu faces with ReportLab (they hold phi, °, ≥ ...); (sans, mono) family names."""
    from matplotlib import get_data_path
    from reportlab.lib.fonts import addMapping
    from reportlab.pdfbase import pdfmetrics
    from reportlab.pdfbase.ttfonts import TTFont

    if "DejaVuSans" not in pdfmetrics.getRegisteredFontNames():
        folder = Path(get_data_path()) / "fonts" / "ttf"
        for name, file in (("DejaVuSans", "DejaVuSans.ttf"), ("DejaVuSans-Bold", "DejaVuSans-Bold.ttf"),
                           ("DejaVuSans-Oblique", "DejaVuSans-Oblique.ttf"),
                           ("DejaVuSans-BoldOblique", "DejaVuSans-BoldOblique.ttf"),
                           ("DejaVuSansMono", "DejaVuSansMono.ttf")):
            pdfmetrics.registerFont(TTFont(name, str(folder / file)))
        addMapping("DejaVuSans", 0, 0, "DejaVuSans")
        addMapping("DejaVuSans", 1, 0, "DejaVuSans-Bold")
        addMapping("DejaVuSans", 0, 1, "DejaVuSans-Oblique")
        addMapping("DejaVuSans", 1, 1, "DejaVuSans-BoldOblique")
    return "DejaVuSans", "DejaVuSansMono"


def _rl_markup(markup: str, mono: str) -> str:
    """The blocks' inline markup in ReportLab's paragraph dialect."""
    import re

    text = markup.replace("<code>", f"<font face='{mono}'>").replace("</code>", "</font>")
    text = text.replace("<sup>", "<super>").replace("</sup>", "</super>")
    text = re.sub(r"<span class='si'>", "<font color='#5a606b'>", text).replace("</span>", "</font>")
    return text


def render_pdf(blocks, title: str, subject: str = "") -> bytes:
    """Typeset the blocks on A4 pages: the first page as the HTML's first screen, then tables and pictures."""
    from reportlab.lib import colors
    from reportlab.lib.enums import TA_LEFT
    from reportlab.lib.pagesizes import A4
    from reportlab.lib.styles import ParagraphStyle
    from reportlab.lib.units import mm as MM
    from reportlab.platypus import Image, KeepTogether, Paragraph, SimpleDocTemplate, Spacer, TableStyle
    from reportlab.platypus import PageBreak as RLBreak
    from reportlab.platypus import Table as RLTable

    sans, mono = _fonts()
    base = ParagraphStyle("body", fontName=sans, fontSize=8.6, leading=11, alignment=TA_LEFT)
    cell = ParagraphStyle("cell", parent=base, fontSize=7.6, leading=9.4)
    head_cell = ParagraphStyle("head", parent=cell, fontName="DejaVuSans-Bold")
    styles = {1: ParagraphStyle("h1", parent=base, fontName="DejaVuSans-Bold", fontSize=15, leading=19, spaceAfter=2),
              2: ParagraphStyle("h2", parent=base, fontName="DejaVuSans-Bold", fontSize=11.5, leading=14, spaceBefore=9,
                                spaceAfter=4, textColor=colors.HexColor("#1d2026")),
              3: ParagraphStyle("h3", parent=base, fontName="DejaVuSans-Bold", fontSize=9.5, leading=12, spaceBefore=6,
                                spaceAfter=3)}
    meta = ParagraphStyle("meta", parent=base, fontSize=7.6, textColor=colors.HexColor("#5a606b"), spaceAfter=5)
    page_w, page_h = A4
    margin = 16 * MM
    width = page_w - 2 * margin
    story = []

    def para(markup, style=base):
        return Paragraph(_rl_markup(markup, mono), style)

    for b in blocks:
        if isinstance(b, Heading):
            story.append(Paragraph(t(b.text), styles[min(b.level, 3)]))
        elif isinstance(b, Para):
            story.append(para(b.markup, meta if b.cls == "meta" else base))
        elif isinstance(b, Banner):
            fg, bg = _PDF_COLOURS[b.status]
            mark = {"ok": "\u2714", "bad": "\u2716", "warn": "\u26a0"}[b.status]
            text_style = ParagraphStyle("banner", parent=base, textColor=colors.HexColor(fg))
            title_style = ParagraphStyle("bannerhead", parent=text_style, fontName="DejaVuSans-Bold", fontSize=10.5,
                                         leading=13)
            box = RLTable([[[Paragraph(f"{mark}  {t(b.title)}", title_style), para(b.markup, text_style)]]],
                          colWidths=[width])
            box.setStyle(TableStyle([("BACKGROUND", (0, 0), (-1, -1), colors.HexColor(bg)),
                                     ("BOX", (0, 0), (-1, -1), 0.9, colors.HexColor(fg)),
                                     ("TOPPADDING", (0, 0), (-1, -1), 5), ("BOTTOMPADDING", (0, 0), (-1, -1), 6)]))
            story += [box, Spacer(1, 4)]
        elif isinstance(b, Table):
            ncols = max(len(r) for r in ([b.head] if b.head else []) + b.rows)
            rel = b.widths or [1] * ncols
            widths = [width * w / sum(rel) for w in rel]
            data = []
            if b.head:
                data.append([para(h if "<" in str(h) else t(h), head_cell) for h in b.head])
            first_bold = b.cls == "facts"
            for row in b.rows:
                data.append([para(f"<b>{c}</b>" if first_bold and j == 0 else c, cell) for j, c in enumerate(row)])
            tb = RLTable(data, colWidths=widths, repeatRows=1 if b.head else 0)
            style = [("GRID", (0, 0), (-1, -1), 0.4, colors.HexColor("#c5cad2")),
                     ("VALIGN", (0, 0), (-1, -1), "TOP"), ("TOPPADDING", (0, 0), (-1, -1), 2.2),
                     ("BOTTOMPADDING", (0, 0), (-1, -1), 2.6)]
            if b.head:
                style.append(("BACKGROUND", (0, 0), (-1, 0), colors.HexColor("#eef1f5")))
            if first_bold:
                style.append(("BACKGROUND", (0, 0), (0, -1), colors.HexColor("#f7f8fa")))
            for k, cls in enumerate(b.row_classes or []):
                if cls:
                    r = k + (1 if b.head else 0)
                    style.append(("LINEBEFORE", (0, r), (0, r), 3, colors.HexColor(_PDF_COLOURS[cls][0])))
            tb.setStyle(TableStyle(style))
            story += [tb, Spacer(1, 5)]
        elif isinstance(b, Picture):
            caption = Paragraph(t(b.title), styles[3])
            if b.png is None:
                story.append(caption)
                continue
            from reportlab.lib.utils import ImageReader

            iw, ih = ImageReader(io.BytesIO(b.png)).getSize()
            scale = min(width / iw, (page_h - 2 * margin - 40 * MM) / ih)
            story.append(KeepTogether([caption, Image(io.BytesIO(b.png), iw * scale, ih * scale)]))
        elif isinstance(b, PageBreak):
            story.append(RLBreak())

    def footer(canvas, doc):
        canvas.saveState()
        canvas.setFont(sans, 7)
        canvas.setFillColor(colors.HexColor("#5a606b"))
        canvas.drawString(margin, 9 * MM, title)
        canvas.drawRightString(page_w - margin, 9 * MM, f"page {doc.page}")
        canvas.restoreState()

    buf = io.BytesIO()
    doc = SimpleDocTemplate(buf, pagesize=A4, leftMargin=margin, rightMargin=margin, topMargin=14 * MM,
                            bottomMargin=16 * MM, title=title, author="pcr-certify", subject=subject,
                            creator=f"pcr-certify {_version()}")
    doc.build(story, onFirstPage=footer, onLaterPages=footer)
    return buf.getvalue()
