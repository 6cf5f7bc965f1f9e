"""Pictures of region maps and robots (matplotlib, Agg; no pyplot state).

Every function builds and returns its own :class:`matplotlib.figure.Figure`
and leaves the caller to :func:`save` it (PNG or SVG, by suffix, atomically)
or to encode it with :func:`png_bytes`.  Figures have no layout engine: each
is laid out once, when built, with its axes at a fixed size in inches and
room measured for its title and legends; a PNG is drawn once and cropped to
what is drawn.
Maps are drawn from the map in memory (``regions.mapfile.RegionMap`` and its
``certify.data.Leaf`` objects), lengths in mm and angles in degrees (the
data stay in metres and radians; only the tick labels are scaled).

Artists that tests and other tools may want to find carry a ``gid``: in map
pictures ``status-KEY`` (one collection of rectangles per status, its leaf
indices in ``.leaf_indices``), ``aspect-outline`` (the outline of the union
of the home aspect's leaves in the slice), ``zone-disc-lower``,
``zone-disc-upper``, ``zone-box``, ``home``; in the 3-D picture
``singular-KEY`` (one collection of boxes per status, six faces a box in
``.faces3d``); in robot drawings
``base``, ``platform``, ``link-i``, ``rigid-i``, ``axis-i``, ``revolute-i``,
``clamp-i``, ``wrench-i``, ``leg-number-i`` (legs 0-based).  Pictures
certify nothing: the map's claims are the verifier's business, and the
robot is drawn from floats.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import BoundaryNorm, ListedColormap, to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Rectangle
from matplotlib.ticker import FuncFormatter
from pcr_certify.certify.data import NO_MODE, CellKind, Leaf, Status
from pcr_certify.symbolic.numeric import NUMPY, SCALAR, F_float, leg_function
from pcr_certify.symbolic.postures import home_postures, leg_roots
from pcr_certify.symbolic.robot import Robot

from .export import write_file
from .summary import mm

__all__ = ["STATUS_KEYS", "COLOURS", "LABELS", "SEVERITY", "MAX_3D_BOXES", "OKABE_ITO", "leaf_status",
           "leaves_in_slice", "union_outline", "slice_figure", "posture_count", "posture_count_figure",
           "singular_boxes_3d", "robot_curvatures", "robot_figure", "png_bytes", "save"]

# -- statuses and their colours -----------------------------------------------------

# Okabe & Ito's palette, told apart with every common colour-vision deficiency
OKABE_ITO = {"orange": "#E69F00", "sky blue": "#56B4E9", "bluish green": "#009E73", "yellow": "#F0E442",
             "blue": "#0072B2", "vermillion": "#D55E00", "reddish purple": "#CC79A7", "black": "#000000"}
STATUS_KEYS = ("regular+", "regular-", "regular", "type1", "type2", "limit", "unreachable", "undecided", NO_MODE)
COLOURS = {
    "regular+": OKABE_ITO["bluish green"],     # det J > 0
    "regular-": OKABE_ITO["sky blue"],         # det J < 0
    "regular": "#8FD3B8",                      # a regular mode whose sign the map does not record
    "type1": OKABE_ITO["orange"],
    "type2": OKABE_ITO["vermillion"],
    "limit": OKABE_ITO["reddish purple"],
    "unreachable": "#F2F2F2",
    "undecided": "#FFFFFF",                    # white, hatched grey: nothing is known there
    NO_MODE: "#555555",
}
HATCHES = {"undecided": "////"}
HATCH_COLOUR = "#707070"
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
# Summary precedence (worst first), and the draw order: leaves that share a face both
# lie in a slice through it, and a singular box must not hide behind a regular neighbour.
SEVERITY = ("undecided", "type2", "type1", "limit", "regular+", "regular-", "regular", "unreachable", NO_MODE)
_SINGULAR = ("type1", "type2", "limit")
MAX_3D_BOXES = 4000
ASPECT_EDGE = "#000000"


def _mode_key(m) -> str:
    if m.status != Status.REGULAR:
        return str(m.status)
    return "regular+" if m.sign > 0 else "regular-" if m.sign < 0 else "regular"


def leaf_status(leaf: Leaf, mode=None) -> str:
    """The colour key of a leaf: that mode's status, or the worst over its modes.

    ``mode`` is a posture-index triple; in a map it labels postures only within
    a leaf (indices shift where a posture leaves the curvature range), so a
    picture by mode shows labels, not postures followed across boxes.  A mode
    with ``postures`` None (type2_only maps) stands for every mode.
    """
    if mode is not None:
        want = tuple(int(v) for v in mode)
        for m in leaf.modes:
            if m.postures is None or tuple(m.postures) == want:
                return _mode_key(m)
        return "unreachable"
    if not leaf.modes:
        return NO_MODE
    statuses = {m.status for m in leaf.modes}
    for s in ("undecided", "type2", "type1", "limit"):
        if s in statuses:
            return s
    for m in leaf.modes:  # the sign of the first regular mode names the leaf
        if m.status == Status.REGULAR:
            return _mode_key(m)
    return "unreachable"


def leaves_in_slice(leaves, phi: float) -> list[int]:
    """Indices of the leaves whose closed phi range holds phi."""
    phi = float(phi)
    return [n for n, lf in enumerate(leaves) if lf.box.lo[2] <= phi <= lf.box.hi[2]]


def _new_figure(figsize=(7.5, 6.0)) -> Figure:
    """A figure on an Agg canvas, with no layout engine: each picture places its axes with :func:`_place`."""
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


# -- layout ----------------------------------------------------------------------------
#
# A fixed layout: the axes get a size in inches (the map's own proportions, so its x and y
# scales agree), and the figure is sized around them with margins that hold the tick labels
# and the measured title and legends.  (A constrained layout measured every artist on each
# draw, and bbox_inches="tight" drew the picture twice: most of a picture's time.)  The
# margins are generous; png_bytes crops the blank canvas, so the PNG is as tight as before.

_MARGIN = dict(left=1.5, right=0.35, bottom=1.1, top=0.35)     # inches beside the axes box
_GAP = 0.35                                                      # inches of blank beyond a measured artist
_BELOW = 0.5                    # inches from the axes' bottom to a legend under them: the x tick labels and label
_COLORBAR = dict(pad=0.25, width=0.25, labels=1.0)              # inches: gap, bar, its ticks and label
MAP_SIZE = (5.0, 5.0)           # the largest axes box of a map, inches (so slices of one map line up)
ROBOT_SIZE = (6.0, 5.6)         # the largest axes box of a robot drawing


def _title(ax, text) -> None:
    """The axes' title, above their top: placed, not moved on each draw to clear top tick labels (there are none).

    (A 3-D axes' ``set_title`` lowers the title into the axes, for the draw to move it back up.)
    """
    ax.set_title(text, fontsize="medium", y=1.0)
    ax.title.set_y(1.0)


def _inches(fig, artist) -> tuple[float, float]:
    """Width and height of an artist as it will be drawn, in inches (they do not depend on its position)."""
    box = artist.get_window_extent(fig.canvas.get_renderer())
    return box.width / fig.dpi, box.height / fig.dpi


def _equal_size(ax, most) -> tuple[float, float]:
    """The largest (width, height) in inches within ``most`` in the proportions of the axes' x and y limits."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    ratio = abs(y1 - y0) / abs(x1 - x0)
    w = min(most[0], most[1] / ratio)
    return w, w * ratio


def _place(fig, ax, size, legend=None, below=None, colorbar=None) -> None:
    """Size the figure around ``ax``, ``size`` = (w, h) inches, and fix the axes (and a colour bar's) position.

    ``legend``: a legend anchored right of the axes at their top (:func:`_legend_outside`);
    ``below``: a legend with loc="upper center", hung under the x axis's labels; ``colorbar``: the
    axes of a colour bar, put right of the axes at their height.  The title is measured too.
    """
    w, h = size
    left, right, bottom = _MARGIN["left"], _MARGIN["right"], _MARGIN["bottom"]
    title_w, title_h = _inches(fig, ax.title)
    top = _MARGIN["top"] + title_h
    if colorbar is not None:
        right += _COLORBAR["pad"] + _COLORBAR["width"] + _COLORBAR["labels"]
        over = (_inches(fig, colorbar.yaxis.label)[1] - h) / 2 + _GAP   # a label longer than the bar overhangs
        top, bottom = max(top, over), max(bottom, over)
    if legend is not None:
        legend_w, legend_h = _inches(fig, legend)
        right = max(right, 0.02 * w + legend_w + _GAP)
        bottom = max(bottom, legend_h - h + _GAP)
    side = (title_w - w) / 2 + _GAP              # a title wider than the axes overhangs both sides
    if below is not None:
        below_w, below_h = _inches(fig, below)
        bottom = max(bottom, _BELOW + below_h + _GAP)
        side = max(side, (below_w - w) / 2 + _GAP)
    left, right = max(left, side), max(right, side)
    width, height = left + w + right, bottom + h + top
    fig.set_size_inches(width, height)
    ax.set_position([left / width, bottom / height, w / width, h / height])
    if colorbar is not None:
        colorbar.set_position([(left + w + _COLORBAR["pad"]) / width, bottom / height, _COLORBAR["width"] / width,
                               h / height])
    if below is not None:       # its top under the x axis's tick labels and label, whatever the axes' height
        below.set_bbox_to_anchor(((left + w / 2) / width, (bottom - _BELOW) / height), transform=fig.transFigure)


def _robot_title(m) -> str:
    return m.robot.name or m.robot.design_name


_MM = FuncFormatter(lambda v, _: f"{v * 1e3:.6g}")


def _mm_axes(ax) -> None:
    """Metres in the data, millimetres on the ticks."""
    ax.xaxis.set_major_formatter(_MM)
    ax.yaxis.set_major_formatter(_MM)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")


def _xy_limits(ax, m, extra=()) -> None:
    """Fix the view on X0's (x, y) (so slices of one map line up), widened to hold ``extra`` boxes."""
    (x0, y0), (x1, y1) = m.root.lo[:2], m.root.hi[:2]
    for bx0, bx1, by0, by1 in extra:
        x0, x1, y0, y1 = min(x0, bx0), max(x1, bx1), min(y0, by0), max(y1, by1)
    mx, my = 0.03 * (x1 - x0 or 1.0), 0.03 * (y1 - y0 or 1.0)
    ax.set_xlim(x0 - mx, x1 + mx)
    ax.set_ylim(y0 - my, y1 + my)
    ax.set_aspect("equal")
    _mm_axes(ax)


def _legend_outside(ax, handles, title=None):
    """The key right of the axes, at their top: :func:`_place` makes room for it."""
    return ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
                     fontsize="small", title=title, title_fontsize="small")


def _rect(box) -> list[tuple[float, float]]:
    (x0, y0), (x1, y1) = box.lo[:2], box.hi[:2]
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def _status_collection(ax, leaves, indices, key, zorder) -> PolyCollection:
    hatch = HATCHES.get(key)
    coll = PolyCollection([_rect(leaves[n].box) for n in indices], facecolors=COLOURS[key],
                          edgecolors=HATCH_COLOUR if hatch else COLOURS[key], linewidths=0.0 if hatch else 0.3,
                          hatch=hatch, zorder=zorder, gid=f"status-{key}")
    coll.leaf_indices = list(indices)
    ax.add_collection(coll)
    return coll


def _legend_patch(key) -> Patch:
    hatch = HATCHES.get(key)
    return Patch(facecolor=COLOURS[key], edgecolor=HATCH_COLOUR if hatch else "#555555", hatch=hatch,
                 linewidth=0.5, label=LABELS[key])


def union_outline(boxes) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The boundary of the union of axis-aligned rectangles (x0, x1, y0, y1), as maximal straight segments.

    Coordinates are compressed to the rectangles' own edges, the cells of that
    grid marked covered, and an edge kept where a covered cell meets an
    uncovered one: exact, whatever the sizes of the rectangles.
    """
    boxes = list(boxes)
    if not boxes:
        return []
    xs = np.unique([v for b in boxes for v in (b[0], b[1])])
    ys = np.unique([v for b in boxes for v in (b[2], b[3])])
    covered = np.zeros((len(xs) - 1, len(ys) - 1), dtype=bool)       # cell (i, j): [xs[i], xs[i+1]] x [ys[j], ys[j+1]]
    for x0, x1, y0, y1 in boxes:
        i0, i1 = np.searchsorted(xs, [x0, x1])
        j0, j1 = np.searchsorted(ys, [y0, y1])
        covered[i0:i1, j0:j1] = True
    cols = np.zeros((len(xs) + 1, len(ys) - 1), dtype=bool)
    cols[1:-1] = covered
    rows = np.zeros((len(xs) - 1, len(ys) + 1), dtype=bool)
    rows[:, 1:-1] = covered
    vertical = cols[:-1] != cols[1:]            # (len(xs), len(ys) - 1): the edge x = xs[i] over y-cell j
    horizontal = (rows[:, :-1] != rows[:, 1:]).T    # (len(ys), len(xs) - 1): the edge y = ys[j] over x-cell i
    segments = [((xs[i], ys[a]), (xs[i], ys[b])) for i, a, b in _runs(vertical)]
    segments += [((xs[a], ys[j]), (xs[b], ys[j])) for j, a, b in _runs(horizontal)]
    return segments


def _runs(flags: np.ndarray):
    """(row, start, end) of every maximal run of True along the rows of a 2-D array (end exclusive)."""
    padded = np.zeros((flags.shape[0], flags.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = flags
    step = np.diff(padded, axis=1)
    starts, ends = np.argwhere(step == 1), np.argwhere(step == -1)
    return [(int(r), int(a), int(b)) for (r, a), (_, b) in zip(starts, ends)]


# -- slices of a map ----------------------------------------------------------------

def _zone_data(z) -> dict:
    return z.as_json() if hasattr(z, "as_json") else dict(z)


def slice_figure(m, phi: float, mode=None, aspect=None, zones=None, title=None) -> Figure:
    """The leaves of a map at one platform angle, as (x, y) rectangles coloured by status.

    ``aspect``: an ``Aspect`` (or the indices of its leaves), outlined as one
    region; ``zones``: the zones (``regions.zones.Zone`` or their JSON) drawn
    where they cut this slice.
    """
    fig = _new_figure()
    ax = fig.add_subplot()
    leaves = m.leaves
    in_slice = leaves_in_slice(leaves, phi)
    by_key: dict[str, list[int]] = {}
    for n in in_slice:
        by_key.setdefault(leaf_status(leaves[n], mode), []).append(n)
    for rank, key in enumerate(SEVERITY):
        if key in by_key:
            _status_collection(ax, leaves, by_key[key], key, 1 + (len(SEVERITY) - rank) / len(SEVERITY))
    handles = [_legend_patch(k) for k in SEVERITY if k in by_key]

    members = set(getattr(aspect, "leaves", aspect) or ())
    outlined = [n for n in in_slice if n in members]
    if outlined:
        segments = union_outline([(leaves[n].box.lo[0], leaves[n].box.hi[0], leaves[n].box.lo[1], leaves[n].box.hi[1])
                                  for n in outlined])
        ax.add_collection(LineCollection(segments, colors=ASPECT_EDGE, linewidths=2.0, zorder=3, gid="aspect-outline",
                                         capstyle="projecting"))
        handles.append(Line2D([], [], color=ASPECT_EDGE, linewidth=2.0, label="home aspect (outline)"))

    extents = _draw_zones(ax, {k: _zone_data(z) for k, z in (zones or {}).items()}, float(phi), handles)
    home = m.robot.home_pose
    if zones and abs(home[2] - float(phi)) <= 1e-12 * (1 + abs(home[2])):
        ax.plot([home[0]], [home[1]], marker="*", markersize=11, color="white", markeredgecolor="black",
                linestyle="none", zorder=5, gid="home")
        handles.append(Line2D([], [], marker="*", markersize=11, color="white", markeredgecolor="black",
                              linestyle="none", label="home"))
    _xy_limits(ax, m, extents)
    legend = _legend_outside(ax, handles) if handles else None
    if title is None:
        which = "worst mode per leaf" if mode is None else f"mode {list(mode)}"
        title = f"{_robot_title(m)}: phi = {math.degrees(float(phi)):.4g}° ({float(phi):.4g} rad), {which}"
    _title(ax, title)
    _place(fig, ax, _equal_size(ax, MAP_SIZE), legend=legend)
    return fig


def _draw_zones(ax, zones: dict, phi: float, handles: list) -> list:
    """The proven disc (solid), its upper bound (dashed) and the proven box; returns their extents.

    Legends print a proven lower bound rounded down and an upper bound rounded up.
    """
    extents = []
    disc = zones.get("disc")
    if disc is not None and abs(float(disc.get("phi", phi)) - phi) <= 1e-12 * (1 + abs(phi)):
        cx, cy = (float(v) for v in disc["centre"])
        radii = [("lower", float(disc["lower"]), "-", "proven free disc, r ≥", "down")]
        if disc.get("upper") is not None:
            radii.append(("upper", float(disc["upper"]), "--", "a singularity within r ≤", "up"))
        for name, r, style, label, rounding in radii:
            ax.add_patch(Circle((cx, cy), r, fill=False, edgecolor="black", linestyle=style, linewidth=1.5,
                                zorder=4, gid=f"zone-disc-{name}"))
            handles.append(Line2D([], [], color="black", linestyle=style, label=f"{label} {mm(r, rounding)}"))
            extents.append((cx - r, cx + r, cy - r, cy + r))
    box = zones.get("box")
    if box is not None:
        cx, cy, cphi = (float(v) for v in box["centre"])
        hx, hy, hphi = (float(v) for v in box["half_widths_lower"])
        if abs(phi - cphi) <= hphi:
            ax.add_patch(Rectangle((cx - hx, cy - hy), 2 * hx, 2 * hy, fill=False, edgecolor="black",
                                   linestyle="-.", linewidth=1.5, zorder=4, gid="zone-box"))
            handles.append(Line2D([], [], color="black", linestyle="-.",
                                  label=f"proven free box, ±{mm(hx, 'down')} × ±{mm(hy, 'down')}"))
            extents.append((cx - hx, cx + hx, cy - hy, cy + hy))
    return extents


def posture_count(leaf: Leaf, leg: int) -> tuple[int, bool]:
    """(number of postures of the leg: its cells that are not root-free, whether that count is certified)."""
    cells = leaf.legs[leg]
    return sum(c.kind != CellKind.FREE for c in cells), not any(c.kind == CellKind.UNRESOLVED for c in cells)


def posture_count_figure(m, leg: int, phi: float) -> Figure:
    """Per leaf of the slice, the number of postures of leg ``leg`` (0-based): its non-free curvature cells."""
    if m.type2_only:
        raise ValueError("this is a type2_only map: its legs are not mapped, so it holds no posture counts")
    if leg not in (0, 1, 2):
        raise ValueError(f"leg must be 0, 1 or 2 (0-based), got {leg!r}")
    indices = leaves_in_slice(m.leaves, phi)
    counts = {n: posture_count(m.leaves[n], leg) for n in indices}
    top = max([c for c, _ in counts.values()] + [1])
    # one colour per integer count: a discrete map, boundaries at the half-integers
    cmap = ListedColormap(colormaps["viridis"](np.linspace(0.0, 1.0, top + 1)))
    norm = BoundaryNorm(np.arange(-0.5, top + 1.5), cmap.N)

    fig = _new_figure()
    ax = fig.add_subplot()
    certain = [n for n in indices if counts[n][1]]
    unsure = [n for n in indices if not counts[n][1]]
    if certain:
        colours = cmap(norm(np.array([counts[n][0] for n in certain])))      # one look-up for all the leaves
        coll = PolyCollection([_rect(m.leaves[n].box) for n in certain], linewidths=0.3, gid="counts",
                              facecolors=colours, edgecolors=colours)
        coll.leaf_indices = certain
        ax.add_collection(coll)
    if unsure:
        coll = PolyCollection([_rect(m.leaves[n].box) for n in unsure], facecolors="#BDBDBD", edgecolors="#636363",
                              hatch="///", linewidths=0.0, gid="uncertified")
        coll.leaf_indices = unsure
        ax.add_collection(coll)
    _xy_limits(ax, m)
    cax = fig.add_axes((0.0, 0.0, 1.0, 1.0))          # placed beside the map by _place
    bar = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=cax, ticks=range(top + 1))
    bar.set_label(f"number of postures of leg {leg + 1}")
    below = None
    if unsure:
        below = ax.legend(handles=[Patch(facecolor="#BDBDBD", edgecolor="#636363", hatch="///",
                                         label="count not certified (unresolved cells)")], loc="upper center",
                          fontsize="small")        # under the x axis: _place anchors it
    _title(ax, f"{_robot_title(m)}: number of postures of leg {leg + 1}, "
               f"phi = {math.degrees(float(phi)):.4g}° ({float(phi):.4g} rad)")
    _place(fig, ax, _equal_size(ax, MAP_SIZE), below=below, colorbar=cax)
    return fig


# -- singular boxes in 3D ---------------------------------------------------------------

_CUBE_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))
_STYLE_3D = {"type1": dict(alpha=0.30, zorder=1), "limit": dict(alpha=0.45, zorder=2),
             "type2": dict(alpha=0.85, zorder=3)}


def _cuboids(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The six faces of each box, (m * 6, 4, 3)."""
    corners = np.stack([np.where([(i >> a) & 1 for a in range(3)], hi, lo) for i in range(8)], axis=1)   # (m, 8, 3)
    return corners[:, _CUBE_FACES, :].reshape(-1, 4, 3)


_SIZE_3D = (6.5, 6.0)      # inches: the 3-D axes hold their tick labels and the key


def singular_boxes_3d(m, max_boxes: int = MAX_3D_BOXES) -> Figure:
    """The leaves whose summary is type I, type II or a limit, drawn as the boxes they are (mm, mm, degrees).

    Type II boxes are drawn last and most opaque, so they stand in front of the
    translucent type I boxes; over ``max_boxes`` per status, a fixed random
    subsample is drawn (and the title says so).
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    chosen = {key: [] for key in _SINGULAR}
    for n, lf in enumerate(m.leaves):
        key = leaf_status(lf)
        if key in chosen:
            chosen[key].append(n)
    fig = _new_figure((7.5, 6.5))
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    scale = np.array([1e3, 1e3, 180.0 / math.pi])
    handles, drawn, total = [], 0, 0
    for key in ("type1", "limit", "type2"):
        indices = chosen[key]
        total += len(indices)
        if len(indices) > max_boxes:   # a fixed seed: the same map always gives the same picture
            keep = np.sort(np.random.default_rng(0).choice(len(indices), max_boxes, replace=False))
            indices = [indices[i] for i in keep]
        if not indices:
            continue
        drawn += len(indices)
        lo = np.array([m.leaves[n].box.lo for n in indices]) * scale
        hi = np.array([m.leaves[n].box.hi for n in indices]) * scale
        faces = _cuboids(lo, hi)
        # faces only: outlining 6 faces a box in the faces' own colour took half the picture's time, and the
        # translucent faces' overlaps already show each box's edges
        coll = Poly3DCollection(faces, facecolors=COLOURS[key], edgecolors="none", linewidths=0.0,
                                gid=f"singular-{key}", **_STYLE_3D[key])
        coll.leaf_indices, coll.faces3d = indices, faces
        ax.add_collection3d(coll)
        handles.append(Patch(facecolor=COLOURS[key], alpha=_STYLE_3D[key]["alpha"], label=LABELS[key]))
    lo, hi = np.array(m.root.lo) * scale, np.array(m.root.hi) * scale
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("phi [°]")
    home = np.array(m.robot.home_pose) * scale
    if m.root.contains(m.robot.home_pose):
        ax.scatter([home[0]], [home[1]], [home[2]], marker="*", s=120, color="white", edgecolors="black", zorder=4,
                   depthshade=False)
        handles.append(Line2D([], [], marker="*", markersize=11, color="white", markeredgecolor="black",
                              linestyle="none", label="home"))
    if handles:
        ax.legend(handles=handles, loc="upper left", fontsize="small")    # a 3-D axes' corner is empty
    if total == 0:
        shown = "no singular or limit boxes in X0"
    elif drawn < total:
        shown = f"{drawn} of {total} singular and limit boxes drawn (random subsample)"
    else:
        shown = f"{total} singular and limit boxes"
    _title(ax, f"{_robot_title(m)}: {shown}")
    _place(fig, ax, _SIZE_3D)
    return fig


# -- the robot ---------------------------------------------------------------------

# How each design lays its leg out (docs/conventions.md's table): where the link's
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
_LEG_COLOURS = (OKABE_ITO["vermillion"], OKABE_ITO["blue"], OKABE_ITO["bluish green"])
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

    u1(s) = s [(s k/2) sinc(s k/2)^2, sinc(s k)] (docs/conventions.md, Eq. 1 analytic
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
    Check (RFR, docs/conventions.md): row = (u, u . E Q b) with u = B - a gives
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
    size = float(max(hi - lo))
    numbers = []                                    # each leg's number beside its base point, outward
    for named in legs_points:
        out = np.array(named["a"]) - np.array([x, y])
        numbers.append(np.array(named["a"]) + 0.07 * size * out / (np.linalg.norm(out) or 1.0))
    pts = np.vstack([pts, *numbers])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    margin = 0.06 * float(max(hi - lo))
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
    for i, (named, where) in enumerate(zip(legs_points, numbers)):
        ax.annotate(str(i + 1), named["a"], xytext=tuple(where), ha="center", va="center",
                    fontsize="medium", fontweight="bold", color="white", zorder=8, gid=f"leg-number-{i}",
                    bbox=dict(boxstyle="circle,pad=0.25", facecolor=_LEG_COLOURS[i], edgecolor="none"))
    ax.set_xlim(lo[0] - margin, hi[0] + margin)
    ax.set_ylim(lo[1] - margin, hi[1] + margin)
    ax.set_aspect("equal")
    _mm_axes(ax)

    handles = [Line2D([], [], color=_LEG_COLOURS[i], linewidth=2.5, label=f"leg {i + 1}") for i in range(3)]
    handles += [Line2D([], [], color="black", linewidth=2.5, label="continuum link"),
                Line2D([], [], color="black", linewidth=0.9, linestyle="-.", label="line of the leg's row of J"),
                Line2D([], [], linestyle="none", marker="o", markerfacecolor="white", markeredgecolor="black",
                       label="revolute joint"),
                Line2D([], [], linestyle="none", marker="^", color="black", label="base point a_i"),
                Line2D([], [], color="black", linewidth=1.5, label="platform (B_1 B_2 B_3)"),
                Line2D([], [], linestyle="none", marker="+", markersize=9, color="black", label="platform point p")]
    if any(lf.design.link_frame != "free" for lf in robot.legs):
        handles.append(Line2D([], [], linestyle="none", marker="s", color="black", label="clamped link end"))
    if any(_LAYOUT[lf.word]["rigid"] for lf in robot.legs):
        handles.append(Line2D([], [], color="#525252", linewidth=3.0, label="rigid link"))
    if any(_LAYOUT[lf.word]["axis"] for lf in robot.legs):
        handles.append(Line2D([], [], color="#525252", linewidth=1.2, linestyle="--", label="prismatic axis"))
    legend = _legend_outside(ax, handles, title="key")
    title = (f"{robot.name or robot.design_name} at x = {x * 1e3:.4g} mm, y = {y * 1e3:.4g} mm, "
             f"phi = {math.degrees(phi):.4g}°\n"
             f"curvatures kappa = ({', '.join(f'{k:.4g}' for k in ks)}) 1/m")
    if skipped:
        title += f"\nthe row of J of leg {', '.join(map(str, skipped))} is a pure moment (its line is at infinity)"
    _title(ax, title)
    _place(fig, ax, _equal_size(ax, ROBOT_SIZE), legend=legend)
    return fig



# -- files ------------------------------------------------------------------------

_FORMATS = {".png": "png", ".svg": "svg"}
PAD_INCHES = 0.1        # blank kept around what is drawn, as bbox_inches="tight" keeps
_PNG_COMPRESSION = 3    # zlib level: 20-40 % less time than the default 6 on these pictures, files 5-10 % larger


def png_bytes(fig: Figure, dpi: float = 150) -> bytes:
    """The figure as a PNG at ``dpi``, cropped to what is drawn plus ``PAD_INCHES``: one draw.

    The pictures' fixed layouts leave blank canvas round their artists; the
    rows and columns of pixels that are all background are cut off here (what
    ``bbox_inches="tight"`` does by measuring every artist, at the cost of a
    second draw).  Should anything reach the canvas's edge, where it may be
    cut, the figure is saved with ``bbox_inches="tight"`` instead.
    """
    from PIL import Image

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    old = fig.dpi
    try:
        fig.dpi = dpi
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        background = np.round(np.array(to_rgba(fig.get_facecolor())) * 255).astype(np.uint8)
        ink = rgba.view(np.uint32)[..., 0] != background.view(np.uint32)[0]     # a pixel as one word: one pass
        rows, cols = np.flatnonzero(ink.any(axis=1)), np.flatnonzero(ink.any(axis=0))
        edge = len(rows) and (rows[0] == 0 or cols[0] == 0 or rows[-1] == ink.shape[0] - 1
                              or cols[-1] == ink.shape[1] - 1)
        if not edge:
            pad = int(round(PAD_INCHES * dpi))
            if len(rows):
                rgba = rgba[max(rows[0] - pad, 0):rows[-1] + pad + 1, max(cols[0] - pad, 0):cols[-1] + pad + 1]
            opaque = background[3] == 255
            image = Image.fromarray(np.ascontiguousarray(rgba[..., :3] if opaque else rgba))
    finally:
        fig.dpi = old
    buf = io.BytesIO()
    if edge:
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    else:
        image.save(buf, format="png", compress_level=_PNG_COMPRESSION)
    return buf.getvalue()


def save(fig: Figure, path) -> None:
    """Write the figure as PNG or SVG (by the suffix), atomically (a temporary file, then a rename), umask honoured.

    Everything drawn is kept inside the picture, its blank margins trimmed
    (:func:`png_bytes`; ``bbox_inches="tight"`` for SVG).
    """
    path = Path(path)
    fmt = _FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise ValueError(f"{path}: expected a .png or .svg file name")
    if fmt == "png":
        write_file(path, lambda fh: fh.write(png_bytes(fig, dpi=150)))
    else:
        write_file(path, lambda fh: fig.savefig(fh, format=fmt, bbox_inches="tight"))
