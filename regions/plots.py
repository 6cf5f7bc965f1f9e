"""Pictures of region maps and robots (matplotlib, Agg; no pyplot state).

Every function builds and returns its own :class:`matplotlib.figure.Figure`
and leaves the caller to :func:`save` it (PNG or SVG, by suffix, atomically).
Artists that tests and other tools may want to find carry a ``gid``:
``leaf-N`` (the rectangle of ``doc["leaves"][N]``), ``aspect-N``,
``zone-disc-lower``, ``zone-disc-upper``, ``zone-box``; in robot drawings
``base``, ``platform``, ``link-i``, ``rigid-i``, ``axis-i``, ``revolute-i``,
``clamp-i``, ``wrench-i`` (legs 0-based).  Pictures certify nothing: the
map's claims are the verifier's business, and the robot is drawn from floats.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Rectangle
from pcr_certify.symbolic.numeric import NUMPY, SCALAR, F_float, leg_function
from pcr_certify.symbolic.postures import home_postures, leg_roots
from pcr_certify.symbolic.robot import Robot

from .mapfile import atomic_write

__all__ = ["STATUS_KEYS", "COLOURS", "LABELS", "SEVERITY", "MAX_3D_BOXES", "leaf_status", "leaves_in_slice",
           "leaf_box", "posture_count", "slice_figure", "posture_count_figure", "singular_boxes_3d",
           "robot_curvatures", "robot_figure", "save"]

# -- statuses and their colours -----------------------------------------------------

NO_MODE = "no working mode"
STATUS_KEYS = ("regular+", "regular-", "regular", "type1", "type2", "limit", "unreachable", "undecided", NO_MODE)
COLOURS = {
    "regular+": "#4daf4a",      # green: det J > 0
    "regular-": "#377eb8",      # blue: det J < 0
    "regular": "#a6d96a",       # a regular mode whose sign the map does not record
    "type1": "#ff7f00",
    "type2": "#e41a1c",
    "limit": "#984ea3",
    "unreachable": "#d9d9d9",
    "undecided": "#ffff33",
    NO_MODE: "#636363",
}
LABELS = {
    "regular+": "regular, det J > 0",
    "regular-": "regular, det J < 0",
    "regular": "regular (sign not recorded)",
    "type1": "type I singularity",
    "type2": "type II singularity",
    "limit": "joint limit",
    "unreachable": "unreachable",
    "undecided": "undecided",
    NO_MODE: "no working mode",
}
# Summary precedence (worst first), as the rectangles' z-order too: leaves that
# share a face both lie in a slice through it, and a singular box must not hide
# behind a regular neighbour.
SEVERITY = ("undecided", "type2", "type1", "limit", "regular+", "regular-", "regular", "unreachable", NO_MODE)
_SINGULAR = ("type1", "type2", "limit")
MAX_3D_BOXES = 5000


def _mode_key(m: dict) -> str:
    if m["status"] != "regular":
        return m["status"]
    sign = int(m.get("sign", 0))
    return "regular+" if sign > 0 else "regular-" if sign < 0 else "regular"


def leaf_status(leaf: dict, mode=None) -> str:
    """The colour key of a map leaf: that mode's status, or the worst over its modes.

    ``mode`` is a posture-index triple; in a map it labels postures only within
    a leaf (indices shift where a posture leaves the curvature range), so a
    picture by mode shows labels, not postures followed across boxes.  A mode
    with ``postures: null`` (type2_only maps) stands for every mode.
    """
    modes = leaf["modes"]
    if mode is not None:
        want = [int(v) for v in mode]
        for m in modes:
            if m["postures"] is None or [int(v) for v in m["postures"]] == want:
                return _mode_key(m)
        return "unreachable"
    if not modes:
        return NO_MODE
    statuses = {m["status"] for m in modes}
    for s in ("undecided", "type2", "type1", "limit"):
        if s in statuses:
            return s
    for m in modes:  # the sign of the first regular mode names the leaf
        if m["status"] == "regular":
            return _mode_key(m)
    return "unreachable"


def leaf_box(leaf: dict) -> tuple[tuple[float, float], ...]:
    """The leaf's box as three float pairs (the map writes decimals as strings)."""
    return tuple((float(lo), float(hi)) for lo, hi in leaf["box"])


def leaves_in_slice(doc: dict, phi: float) -> list[int]:
    """Indices of the leaves whose closed phi range holds phi."""
    phi = float(phi)
    out = []
    for n, leaf in enumerate(doc["leaves"]):
        lo, hi = leaf["box"][2]
        if float(lo) <= phi <= float(hi):
            out.append(n)
    return out


def _new_figure(figsize=(7.0, 6.0)) -> Figure:
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _robot_title(doc: dict) -> str:
    robot = doc.get("robot", {})
    return robot.get("name") or robot.get("design", "map")


def _xy_limits(ax, doc: dict, extra=()) -> None:
    """Fix the view on X0's (x, y) (so slices of one map line up), widened to hold ``extra`` boxes."""
    (x0, x1), (y0, y1) = [(float(lo), float(hi)) for lo, hi in doc["X0"][:2]]
    for bx0, bx1, by0, by1 in extra:
        x0, x1, y0, y1 = min(x0, bx0), max(x1, bx1), min(y0, by0), max(y1, by1)
    mx, my = 0.03 * (x1 - x0 or 1.0), 0.03 * (y1 - y0 or 1.0)
    ax.set_xlim(x0 - mx, x1 + mx)
    ax.set_ylim(y0 - my, y1 + my)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


# -- slices of a map ----------------------------------------------------------------

def slice_figure(doc: dict, phi: float, mode=None, aspect=None, zones=None, title=None) -> Figure:
    """The leaves of a map at one platform angle, as (x, y) rectangles coloured by status."""
    fig = _new_figure()
    ax = fig.add_subplot()
    present = set()
    in_slice = leaves_in_slice(doc, phi)
    for n in in_slice:
        leaf = doc["leaves"][n]
        key = leaf_status(leaf, mode)
        present.add(key)
        (x0, x1), (y0, y1), _ = leaf_box(leaf)
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor=COLOURS[key], edgecolor="white",
                               linewidth=0.3, zorder=1 + (len(SEVERITY) - SEVERITY.index(key)) / len(SEVERITY),
                               gid=f"leaf-{n}"))
    handles = [Patch(facecolor=COLOURS[k], edgecolor="none", label=LABELS[k]) for k in SEVERITY if k in present]

    outlined = sorted(set(aspect or ()) & set(in_slice))
    for n in outlined:
        (x0, x1), (y0, y1), _ = leaf_box(doc["leaves"][n])
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="black", linewidth=2.0,
                               zorder=3, gid=f"aspect-{n}"))
    if outlined:
        handles.append(Patch(fill=False, edgecolor="black", linewidth=2.0, label="home aspect"))

    extents = _draw_zones(ax, zones or {}, float(phi), handles)
    _xy_limits(ax, doc, extents)
    if handles:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    if title is None:
        which = "worst mode per leaf" if mode is None else f"mode {list(mode)}"
        title = f"{_robot_title(doc)}: phi = {float(phi):.6g} rad, {which}"
    ax.set_title(title)
    return fig


def _draw_zones(ax, zones: dict, phi: float, handles: list) -> list:
    """The proven disc (solid), its upper bound (dashed) and the proven box; returns their extents."""
    extents = []
    disc = zones.get("disc")
    if disc is not None:
        cx, cy = (float(v) for v in disc["centre"])
        radii = [("lower", float(disc["lower"]), "-", "proven free disc")]
        if disc.get("upper") is not None:
            radii.append(("upper", float(disc["upper"]), "--", "disc upper bound"))
        for name, r, style, label in radii:
            ax.add_patch(Circle((cx, cy), r, fill=False, edgecolor="black", linestyle=style, linewidth=1.5,
                                zorder=4, gid=f"zone-disc-{name}"))
            handles.append(Line2D([], [], color="black", linestyle=style, label=f"{label} (r = {r:.4g} m)"))
            extents.append((cx - r, cx + r, cy - r, cy + r))
        ax.plot([cx], [cy], marker="+", color="black", zorder=4)
    box = zones.get("box")
    if box is not None:
        cx, cy, cphi = (float(v) for v in box["centre"])
        hx, hy, hphi = (float(v) for v in box["half_widths_lower"])
        if abs(phi - cphi) <= hphi:
            ax.add_patch(Rectangle((cx - hx, cy - hy), 2 * hx, 2 * hy, fill=False, edgecolor="black",
                                   linestyle="-.", linewidth=1.5, zorder=4, gid="zone-box"))
            handles.append(Line2D([], [], color="black", linestyle="-.", label="proven free box"))
            extents.append((cx - hx, cx + hx, cy - hy, cy + hy))
    return extents


def _is_type2_only(doc: dict) -> bool:
    settings = doc.get("engine", {}).get("settings", {})
    return bool(settings.get("type2_only")) or (bool(doc["leaves"]) and all(not lf["legs"] for lf in doc["leaves"]))


def posture_count(leaf: dict, leg: int) -> tuple[int, bool]:
    """(number of non-free cells of the leg, whether that count is certified: no unresolved cell)."""
    cells = leaf["legs"][leg]["cells"]
    return sum(c[2] != "free" for c in cells), not any(c[2] == "unresolved" for c in cells)


def posture_count_figure(doc: dict, leg: int, phi: float) -> Figure:
    """Per leaf of the slice, how many non-free curvature cells leg ``leg`` (0-based) has."""
    if _is_type2_only(doc):
        raise ValueError("this is a type2_only map: its legs are not mapped, so it holds no posture counts")
    if leg not in (0, 1, 2):
        raise ValueError(f"leg must be 0, 1 or 2 (0-based), got {leg!r}")
    indices = leaves_in_slice(doc, phi)
    counts = {n: posture_count(doc["leaves"][n], leg) for n in indices}
    top = max([c for c, _ in counts.values()] + [1])
    # one colour per integer count: a discrete map, boundaries at the half-integers
    cmap = ListedColormap(colormaps["viridis"](np.linspace(0.0, 1.0, top + 1)))
    norm = BoundaryNorm(np.arange(-0.5, top + 1.5), cmap.N)

    fig = _new_figure()
    ax = fig.add_subplot()
    uncertified = False
    for n in indices:
        count, certified = counts[n]
        (x0, x1), (y0, y1), _ = leaf_box(doc["leaves"][n])
        if certified:
            style = dict(facecolor=cmap(norm(count)), edgecolor="white", linewidth=0.3)
        else:
            uncertified = True
            style = dict(facecolor="#bdbdbd", edgecolor="#636363", hatch="///", linewidth=0.3)
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, gid=f"leaf-{n}", **style))
    _xy_limits(ax, doc)
    bar = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, ticks=range(top + 1))
    bar.set_label(f"leg {leg + 1}: non-free curvature cells (posture labels)")
    if uncertified:
        ax.legend(handles=[Patch(facecolor="#bdbdbd", edgecolor="#636363", hatch="///",
                                 label="uncertified (unresolved cells)")], loc="upper right", fontsize="small")
    ax.set_title(f"{_robot_title(doc)}: leg {leg + 1} postures, phi = {float(phi):.6g} rad")
    return fig


# -- singular boxes in 3D ---------------------------------------------------------------

def singular_boxes_3d(doc: dict) -> Figure:
    """Centres of the leaves whose summary status is type1, type2 or limit, sized by volume."""
    chosen = [(n, leaf_status(lf)) for n, lf in enumerate(doc["leaves"]) if leaf_status(lf) in _SINGULAR]
    total = len(chosen)
    if total > MAX_3D_BOXES:
        # a fixed seed: the same map always gives the same picture
        keep = np.sort(np.random.default_rng(0).choice(total, MAX_3D_BOXES, replace=False))
        chosen = [chosen[i] for i in keep]

    fig = _new_figure((7.0, 6.5))
    ax = fig.add_subplot(projection="3d")
    if chosen:
        boxes = np.array([leaf_box(doc["leaves"][n]) for n, _ in chosen])   # (m, 3, 2)
        centres = boxes.mean(axis=2)
        volume = np.prod(boxes[:, :, 1] - boxes[:, :, 0], axis=1)
        size = 4.0 + 60.0 * (volume / volume.max()) ** (2.0 / 3.0)  # marker area ~ a face of the box
        keys = np.array([k for _, k in chosen])
        for key in _SINGULAR:
            sel = keys == key
            if sel.any():
                ax.scatter(centres[sel, 0], centres[sel, 1], centres[sel, 2], s=size[sel], c=COLOURS[key],
                           depthshade=False, label=LABELS[key], gid=f"singular-{key}")
        ax.legend(loc="upper left", fontsize="small")
    (x0, x1), (y0, y1), (p0, p1) = [(float(lo), float(hi)) for lo, hi in doc["X0"]]
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_zlim(p0, p1)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("phi [rad]")
    if total == 0:
        shown = "no singular boxes"
    elif total > MAX_3D_BOXES:
        shown = f"{MAX_3D_BOXES} of {total} singular boxes drawn (random subsample)"
    else:
        shown = f"{total} singular boxes"
    ax.set_title(f"{_robot_title(doc)}: {shown}")
    return fig


# -- the robot ---------------------------------------------------------------------

# How each design lays its leg out (kinematics.md's table): where the link's
# frame sits ("a", "B" or "C"), which point its tip reaches, the rigid link
# (two points) and the prismatic axis (the body carrying it, and the two
# points it must span), and which points are revolute joints.
_LAYOUT = {
    "RFR": dict(origin="a", tip="B", rigid=None, axis=None, revolute=("a", "B")),
    "FRR": dict(origin="a", tip="C", rigid=("C", "B"), axis=None, revolute=("C", "B")),
    "RRF": dict(origin="B", tip="C", rigid=("a", "C"), axis=None, revolute=("a", "C")),
    "RFP": dict(origin="C", tip="a", rigid=None, axis=("B", "C"), revolute=("a",)),
    "PFR": dict(origin="C", tip="B", rigid=None, axis=("a", "C"), revolute=("B",)),
    "PRF": dict(origin="B", tip="C", rigid=None, axis=("a", "C"), revolute=("C",)),
    "FRP": dict(origin="a", tip="C", rigid=None, axis=("C", "B"), revolute=("C",)),
    "RPF": dict(origin="B", tip="C", rigid=None, axis=("C", "a"), revolute=("a",)),
    "FPR": dict(origin="a", tip="C", rigid=None, axis=("C", "B"), revolute=("B",)),
}
_LEG_COLOURS = ("#e41a1c", "#377eb8", "#4daf4a")
_ARC_SAMPLES = 97


def _same_pose(p, q) -> bool:
    return all(abs(float(u) - float(v)) <= 1e-12 * (1 + abs(float(v))) for u, v in zip(p, q))


def _nearest(values, target: float) -> float:
    return min(values, key=lambda r: abs(r - target))


def _track(leg, start, k: float, pose, steps: int = 64) -> float:
    """Follow a root k of g from pose ``start`` to ``pose`` along the segment (Newton, floats)."""
    grad = leg_function(leg.word, "closure_gradient")
    params = leg.parameters()
    lo, hi = leg.k_range
    for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
        p = [a + s * (b - a) for a, b in zip(start, pose)]
        for _ in range(8):
            v = grad(SCALAR, *p, k, *params)
            if v[4] == 0 or not math.isfinite(v[4]):
                break   # a fold: leave it to the final snap onto a true root
            k = min(max(k - v[0] / v[4], lo), hi)
    return k


def robot_curvatures(robot: Robot, pose, curvatures=None) -> tuple[float, float, float]:
    """The curvature of each leg's link at ``pose``: a root of its closure.

    Given ``curvatures``, the root nearest each (as a robot file's home
    curvatures are read).  Otherwise the home postures: at the home pose
    :func:`symbolic.postures.home_postures`; elsewhere each home root followed
    by continuation along the straight segment from home to ``pose`` (floats:
    across a singularity the branch followed is a guess).
    """
    pose = tuple(float(v) for v in pose)
    roots = [leg_roots(leg, pose) for leg in robot.legs]
    for i, r in enumerate(roots):
        if not r:
            raise ValueError(f"leg {i + 1} of {robot.design_name} does not close at pose {pose}")
    if curvatures is not None:
        return tuple(_nearest(r, float(c)) for r, c in zip(roots, curvatures))
    home = home_postures(robot)
    if home is None:
        raise ValueError(f"{robot.design_name} does not close at its home pose {robot.home_pose}: "
                         "pass curvatures")
    home_k = [leg_roots(leg, robot.home_pose)[j] for leg, j in zip(robot.legs, home)]
    if _same_pose(pose, robot.home_pose):
        return tuple(home_k)
    return tuple(_nearest(r, _track(leg, robot.home_pose, k, pose))
                 for leg, r, k in zip(robot.legs, roots, home_k))


def _arc(origin, angle: float, l: float, k: float) -> np.ndarray:
    """Points of the constant-curvature link, base to tip: origin + R(angle) u1(s), s in [0, l].

    u1(s) = s [(s k/2) sinc(s k/2)^2, sinc(s k)] (kinematics.md, Eq. 1 analytic
    through k = 0), so k ~ 0 draws the straight segment along R(angle) (0, 1).
    """
    s = np.linspace(0.0, l, _ARC_SAMPLES)
    half = 0.5 * s * k
    u = np.stack([s * half * F_float(1, half) ** 2, s * F_float(1, s * k)])
    c, sn = math.cos(angle), math.sin(angle)
    return np.array(origin)[:, None] + np.array([[c, -sn], [sn, c]]) @ u


def _link_frame_angle(leg, phi: float, k: float, points: dict) -> float:
    """The angle of Q1, the link's base frame, in the fixed frame."""
    if leg.design.link_frame == "base":
        return leg.link_angle
    if leg.design.link_frame == "platform":
        return phi + leg.link_angle
    # RFR: the link turns freely; its chord u1 must point from a to B
    half = 0.5 * leg.link_length * k
    chord_in_frame = math.atan2(F_float(1, 2 * half), half * F_float(1, half) ** 2)
    ax, ay = points["a"]
    bx, by = points["B"]
    return math.atan2(by - ay, bx - ax) - chord_in_frame


def _axis_angle(leg, phi: float, k: float, link_angle: float) -> float:
    """The angle of the prismatic axis d in the fixed frame."""
    body = leg.design.prismatic
    if body == "base":
        return leg.prismatic_angle
    if body == "platform":
        return phi + leg.prismatic_angle
    return link_angle - leg.link_length * k + leg.prismatic_angle   # link end: Q1 R(-l k) d2


def _segment_along(p, q, angle: float, overhang: float) -> np.ndarray:
    """The part of the line through p with direction ``angle`` that spans p and q's foot, plus overhang."""
    d = np.array([math.cos(angle), math.sin(angle)])
    p = np.asarray(p, dtype=float)
    t = float(d @ (np.asarray(q, dtype=float) - p))
    lo, hi = min(0.0, t) - overhang, max(0.0, t) + overhang
    return np.stack([p + lo * d, p + hi * d], axis=1)


def _wrench_line(row, pose, span: float):
    """The line of a row (j1, j2, j3) of J, or None for a pure moment.

    J t = K kdot with t = (xdot, ydot, phidot) of P = (x, y): the row pairs
    with t as a force f = (j1, j2) and its moment j3 about P, so the row is the
    force f acting along the line of points Q with (Q - P) x f = j3 (2D cross
    product, z component).  Its foot from P is Q = P + j3 (j2, -j1) / |f|^2.
    Check (RFR, kinematics.md): row = (u, u . E Q b) with u = B - a gives
    (Q - P) x u = (Q b) x u at Q = B: the line through B along the link's chord.
    The line does not change with the row's scale or sign (the factor c).
    """
    j1, j2, j3 = (float(v) for v in row)
    f2 = j1 * j1 + j2 * j2
    if f2 <= 1e-24 * (f2 + j3 * j3) or f2 == 0.0:
        return None
    foot = np.array([pose[0] + j3 * j2 / f2, pose[1] - j3 * j1 / f2])
    d = np.array([j1, j2]) / math.sqrt(f2)
    return np.stack([foot - span * d, foot + span * d], axis=1)


def robot_figure(robot: Robot, pose, curvatures=None) -> Figure:
    """The robot at ``pose``: base points, platform, legs (links as arcs), and the lines of J's rows."""
    pose = tuple(float(v) for v in pose)
    x, y, phi = pose
    ks = robot_curvatures(robot, pose, curvatures)
    fig = _new_figure((8.5, 6.0))
    ax = fig.add_subplot()

    legs_points = []
    for leg, k in zip(robot.legs, ks):
        pts = leg_function(leg.word, "joint_points")(NUMPY, *pose, k, *leg.parameters())
        named = {"a": tuple(leg.a), "B": (float(pts[0]), float(pts[1]))}
        if len(pts) > 2:
            named["C"] = (float(pts[2]), float(pts[3]))
        legs_points.append(named)

    base = np.array([p["a"] for p in legs_points])
    platform = np.array([p["B"] for p in legs_points])
    # everything the view must hold; the lines of J are drawn long and clipped by it
    reach = [base, platform, np.array([[x, y]])]
    for i, (leg, k, named) in enumerate(zip(robot.legs, ks, legs_points)):
        colour = _LEG_COLOURS[i]
        lay = _LAYOUT[leg.word]
        angle = _link_frame_angle(leg, phi, k, named)
        arc = _arc(named[lay["origin"]], angle, leg.link_length, k)
        reach.append(arc.T)
        ax.plot(arc[0], arc[1], color=colour, linewidth=2.5, solid_capstyle="round", zorder=3, gid=f"link-{i}")
        if leg.design.link_frame != "free":  # the clamped end of the link: its frame's origin
            o = named[lay["origin"]]
            ax.plot([o[0]], [o[1]], marker="s", markersize=5, color=colour, zorder=7, gid=f"clamp-{i}")
        if lay["rigid"] is not None:
            p, q = (named[n] for n in lay["rigid"])
            ax.plot([p[0], q[0]], [p[1], q[1]], color="#525252", linewidth=3.0, zorder=2, gid=f"rigid-{i}")
        if lay["axis"] is not None:
            p, q = (named[n] for n in lay["axis"])
            seg = _segment_along(p, q, _axis_angle(leg, phi, k, angle), 0.15 * leg.link_length)
            reach.append(seg.T)
            ax.plot(seg[0], seg[1], color="#525252", linewidth=1.2, linestyle="--", zorder=2, gid=f"axis-{i}")
        rev = np.array([named[n] for n in lay["revolute"]])
        ax.plot(rev[:, 0], rev[:, 1], linestyle="none", marker="o", markersize=7, markerfacecolor="white",
                markeredgecolor="black", zorder=6, gid=f"revolute-{i}")

    ax.plot(*np.vstack([platform, platform[:1]]).T, color="black", linewidth=1.5, zorder=4, gid="platform")
    ax.plot(base[:, 0], base[:, 1], linestyle="none", marker="^", markersize=9, color="black", zorder=5,
            gid="base")
    ax.plot([x], [y], linestyle="none", marker="+", markersize=9, color="black", zorder=5, gid="P")

    pts = np.vstack(reach)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    margin = 0.08 * float(max(hi - lo))
    span = 4.0 * float(max(hi - lo)) + 1.0
    skipped = []
    for i, (leg, k) in enumerate(zip(robot.legs, ks)):
        row = leg_function(leg.word, "row")(NUMPY, *pose, k, *leg.parameters())
        line = _wrench_line(row, pose, span)
        if line is None:
            skipped.append(i + 1)
            continue
        ax.plot(line[0], line[1], color=_LEG_COLOURS[i], linewidth=0.9, linestyle="-.", zorder=1,
                gid=f"wrench-{i}")
    ax.set_xlim(lo[0] - margin, hi[0] + margin)
    ax.set_ylim(lo[1] - margin, hi[1] + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")

    handles = [Line2D([], [], color="black", linewidth=2.5, label="continuum link (leg colour)"),
               Line2D([], [], color="black", linewidth=0.9, linestyle="-.", label="line of J's row (leg colour)"),
               Line2D([], [], linestyle="none", marker="o", markerfacecolor="white", markeredgecolor="black",
                      label="revolute joint"),
               Line2D([], [], linestyle="none", marker="^", color="black", label="base point a_i")]
    if any(lf.design.link_frame != "free" for lf in robot.legs):
        handles.append(Line2D([], [], linestyle="none", marker="s", color="black", label="clamped link end"))
    if any(_LAYOUT[lf.word]["rigid"] for lf in robot.legs):
        handles.append(Line2D([], [], color="#525252", linewidth=3.0, label="rigid link"))
    if any(_LAYOUT[lf.word]["axis"] for lf in robot.legs):
        handles.append(Line2D([], [], color="#525252", linewidth=1.2, linestyle="--", label="prismatic axis"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    title = (f"{robot.name or robot.design_name} at (x, y, phi) = ({x:.4g}, {y:.4g}, {phi:.4g})\n"
             f"k = ({', '.join(f'{k:.4g}' for k in ks)}) 1/m")
    if skipped:
        title += f"; J row of leg {', '.join(map(str, skipped))} is a pure moment (line at infinity)"
    ax.set_title(title, fontsize="medium")
    return fig


# -- files ------------------------------------------------------------------------

_FORMATS = {".png": "png", ".svg": "svg"}


def save(fig: Figure, path) -> None:
    """Write the figure as PNG or SVG (by the suffix), atomically: a temporary file, then a rename."""
    path = Path(path)
    fmt = _FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise ValueError(f"{path}: expected a .png or .svg file name")
    atomic_write(path, lambda fh: fig.savefig(fh, format=fmt, dpi=150 if fmt == "png" else None))


def document(m) -> dict:
    """A map in memory (``RegionMap``) as the plain nested data the pictures read.

    Leaves as dicts: ``box`` [[lo, hi] x3], ``legs`` [{"cells": [[lo, hi, kind, sign], ...]}],
    ``modes`` [{"postures", "status", "sign"}]; plus the head's ``robot``, ``X0``, ``eps``,
    ``engine`` (with its ``settings``) and ``run``.
    """
    from .mapfile import robot_document

    leaves = [{"path": lf.box.path, "box": [[lo, hi] for lo, hi in zip(lf.box.lo, lf.box.hi)],
               "legs": [{"cells": [[c.lo, c.hi, str(c.kind), c.sign] for c in cells]} for cells in lf.legs],
               "modes": [{"postures": None if md.postures is None else list(md.postures), "status": str(md.status),
                          "sign": md.sign} for md in lf.modes]} for lf in m.leaves]
    return {"robot": robot_document(m.robot), "X0": [[lo, hi] for lo, hi in zip(m.root.lo, m.root.hi)],
            "eps": list(m.eps), "engine": {**m.engine, "settings": m.settings}, "run": m.run, "leaves": leaves}
