"""Codac 2 side of the benchmark: SIVIA on det J of the untwisted 3-RFR robot.

Three pieces, all on the same function (see :func:`det_j_rfr_float`):

* :func:`det_j_rfr_float` -- det J in floating point, numpy-vectorised;
* :func:`codac_pave` -- a Codac 2 SIVIA paving of a pose box into
  inside (det J > 0), outside (det J < 0) and boundary (undecided) leaves;
* :func:`oracle_boundary_fraction` -- a sampling estimate of the least
  undecided volume that any paving with a given leaf grid can leave.

Geometry (symmetric, untwisted): legs at ``theta_i = 90, 210, 330`` degrees,
base points ``a_i = 0.20 (cos theta_i, sin theta_i)``, platform points (moving
frame) ``b_i = 0.05 (cos theta_i, sin theta_i)``.  At the pose
``(x, y, phi)``, with ``Q = R(phi)`` and ``E = [[0, -1], [1, 0]]``,
``u_i = p + Q b_i - a_i`` and row ``i`` of ``J`` is
``[u_ix, u_iy, u_i^T E Q b_i]``.

For this geometry det J factors in closed form (SymPy)::

    det J = -(3 sqrt(3) / 80000) sin(phi) (400 (x^2 + y^2) + 8 cos(phi) - 17)

so the singular set is the whole plane ``phi = 0`` plus the surface
``x^2 + y^2 = (17 - 8 cos phi) / 400``.  The closed form is used only to
check the code (:func:`_det_j_rfr_factored`); Codac and the oracle both work
on the row/cofactor form above, as the project's own engine does.

Run ``python bench/codac_side.py [n ...]`` for a demo on the benchmark box
(default n = 8): for each n, Codac in both stopping modes (with a sampling
check of the decided leaves and of their grid) and the oracle on the three
grids of :data:`GRIDS`.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import math
import time

import numpy as np

__all__ = [
    "LEG_ANGLES_DEG",
    "BASE_RADIUS",
    "PLATFORM_RADIUS",
    "CODAC_SPLIT_RATIO",
    "BENCH_BOX",
    "det_j_rfr_float",
    "codac_pave",
    "oracle_boundary_fraction",
    "GRIDS",
    "grid_edges",
    "round_to_nearest",
]

LEG_ANGLES_DEG = (90.0, 210.0, 330.0)
BASE_RADIUS = 0.20
PLATFORM_RADIUS = 0.05
#: Codac 2.1.2 ``PavingNode::bisect`` splits the largest side at this ratio
#: (``IntervalVector.bisect_largest(ratio=0.49)``), not at the midpoint.  The
#: C++ parameter is a ``float``, so the ratio is 0.49 rounded to single
#: precision, 0.4900000095367...; the leaf grid is reproduced only with it.
CODAC_SPLIT_RATIO = float(np.float32(0.49))
#: The benchmark box ((xlo, xhi), (ylo, yhi), (philo, phihi)).
BENCH_BOX = ((-0.12, 0.12), (-0.12, 0.12), (-math.pi / 2, math.pi / 2))


def _leg_points():
    """Base and platform points as float tuples ``(ax, ay, bx, by)``, one per leg.

    The same floats feed the numpy and the Codac expressions, so both compute
    det J of exactly the same robot (``cos 90 deg`` is ``6e-17``, not ``0``).
    """
    legs = []
    for deg in LEG_ANGLES_DEG:
        t = math.radians(deg)
        c, s = math.cos(t), math.sin(t)
        legs.append((BASE_RADIUS * c, BASE_RADIUS * s, PLATFORM_RADIUS * c, PLATFORM_RADIUS * s))
    return tuple(legs)


def _rows(x, y, c, s):
    """The three rows ``(u_x, u_y, u^T E Q b)`` of J from ``x, y, cos phi, sin phi``.

    Written only with ``+ - *`` so that it works unchanged on numpy arrays and
    on Codac ``ScalarExpr`` objects.
    """
    rows = []
    for ax, ay, bx, by in _leg_points():
        qbx = bx * c - by * s  # Q b
        qby = bx * s + by * c
        ux = x + qbx - ax  # u = p + Q b - a
        uy = y + qby - ay
        w = uy * qbx - ux * qby  # u^T E Q b, E Q b = (-qby, qbx)
        rows.append((ux, uy, w))
    return rows


def _det3_cofactors(rows):
    """Determinant of a 3x3 matrix given by rows, expanded along the first row."""
    (a1, a2, a3), (b1, b2, b3), (c1, c2, c3) = rows
    return a1 * (b2 * c3 - b3 * c2) - a2 * (b1 * c3 - b3 * c1) + a3 * (b1 * c2 - b2 * c1)


def _libm():
    """The C maths library, for ``fegetround``/``fesetround``."""
    return ctypes.CDLL(ctypes.util.find_library("m"))


_FE_TONEAREST = 0  # glibc x86-64 and aarch64, and macOS


@contextlib.contextmanager
def round_to_nearest():
    """Run a block in IEEE round-to-nearest, then restore the caller's mode.

    ``import codac`` (2.1.2) switches the whole process to round-upward
    (``fegetround()`` becomes ``FE_UPWARD``) and Codac's interval arithmetic
    *relies* on that mode staying set: in round-to-nearest ``Interval(1) /
    Interval(3)`` comes out as a point that does not contain 1/3.  So every
    float computed after ``import codac`` (numpy and plain Python alike) is
    rounded upward, and this context manager must restore the mode on exit.
    """
    libm = _libm()
    saved = libm.fegetround()
    if libm.fesetround(_FE_TONEAREST) != 0:
        raise OSError("fesetround(FE_TONEAREST) failed")
    try:
        yield
    finally:
        libm.fesetround(saved)


def _det_abs(x, y, c, s):
    """det J with every input and operation made non-negative (``|.|``, ``-`` -> ``+``).

    Bounds the rounding error of :func:`_det3_cofactors` of :func:`_rows`:
    ``|fl(det) - det| <= gamma * _det_abs`` (see :func:`_det_and_tolerance`).
    """
    x, y, c, s = np.abs(x), np.abs(y), np.abs(c), np.abs(s)
    rows = []
    for ax, ay, bx, by in _leg_points():
        ax, ay, bx, by = abs(ax), abs(ay), abs(bx), abs(by)
        qbx = bx * c + by * s
        qby = bx * s + by * c
        ux = x + qbx + ax
        uy = y + qby + ay
        rows.append((ux, uy, uy * qbx + ux * qby))
    (a1, a2, a3), (b1, b2, b3), (c1, c2, c3) = rows
    return a1 * (b2 * c3 + b3 * c2) + a2 * (b1 * c3 + b3 * c1) + a3 * (b1 * c2 + b2 * c1)


#: Rounding-error factor for the float det J: the longest chain of operations
#: is 12 deep (cos/sin included), each off by at most 2 ulp-units of 2**-53 in
#: any rounding mode; 32 * 2**-52 covers 12 * 2 * 2**-53 with a wide margin.
_DET_ERROR_FACTOR = 32 * 2.0**-52


def _det_and_tolerance(x, y, phi):
    """Float det J and a bound on its rounding error, broadcast like the inputs."""
    c, s = np.cos(phi), np.sin(phi)
    d = _det3_cofactors(_rows(x, y, c, s))
    return d, _DET_ERROR_FACTOR * _det_abs(x, y, c, s)


def det_j_rfr_float(x, y, phi):
    """det J of the untwisted symmetric 3-RFR robot, in floating point.

    Parameters
    ----------
    x, y, phi : array_like
        Pose coordinates (metres, metres, radians); broadcast against each
        other with numpy rules.

    Returns
    -------
    numpy.ndarray or float
        ``det [[u_ix, u_iy, u_i^T E Q b_i]]_{i=1..3}``, the broadcast shape of
        the inputs.

    Notes
    -----
    Float only: near ``det J = 0`` the sign can be wrong by rounding (at
    ``phi = 0`` the exact value is 0 but the float result is ~1e-20 noise).
    The current rounding mode is used; after ``import codac`` that is
    round-upward (see :func:`round_to_nearest`).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    phi = np.asarray(phi, dtype=float)
    return _det3_cofactors(_rows(x, y, np.cos(phi), np.sin(phi)))


def _det_j_rfr_factored(x, y, phi):
    """The closed form of det J (see the module docstring); for checks only."""
    x, y, phi = (np.asarray(v, dtype=float) for v in (x, y, phi))
    return -3.0 * math.sqrt(3.0) / 80000.0 * np.sin(phi) * (400.0 * (x * x + y * y) + 8.0 * np.cos(phi) - 17.0)


def _codac_det_function(box, eps):
    """Codac ``AnalyticFunction`` of det J in normalised coordinates.

    Variable ``s_k`` maps to the original coordinate ``lo_k + eps_k * s_k``.
    """
    import codac

    s = codac.VectorVar(3)
    (xlo, _), (ylo, _), (plo, _) = box
    ex, ey, ep = eps
    x = xlo + ex * s[0]
    y = ylo + ey * s[1]
    phi = plo + ep * s[2]
    # The determinant is expanded by cofactors here: codac.det() of a 3x3
    # matrix expression returns +-1 in Codac 2.1.2 (checked in the demo).
    return codac.AnalyticFunction([s], _det3_cofactors(_rows(x, y, codac.cos(phi), codac.sin(phi))))


def _leaf_arrays(paving):
    """Leaves of a Codac ``PavingInOut`` as ``(lo, hi, label)`` numpy arrays.

    ``label`` is +1 inside, -1 outside, 0 boundary.  A Codac leaf carries
    ``boxes() = (outer, inner)``: SIVIA empties ``inner`` when the leaf is
    proven inside the set and ``outer`` when proven outside it.
    """
    lo, hi, label = [], [], []

    def visit(node):
        if node.is_leaf():
            outer, inner = node.boxes()
            box = node.hull()
            lo.append(box.lb())
            hi.append(box.ub())
            label.append(1 if inner.is_empty() else (-1 if outer.is_empty() else 0))
        return True

    paving.tree().visit(visit)
    return np.array(lo, dtype=float), np.array(hi, dtype=float), np.array(label, dtype=np.int8)


def _codac_eps(widths, n_split_depth):
    """Normalised Codac eps for the ``depth_matched`` mode (see :func:`codac_pave`)."""
    k = n_split_depth
    r_small, r_large = min(CODAC_SPLIT_RATIO, 1 - CODAC_SPLIT_RATIO), max(CODAC_SPLIT_RATIO, 1 - CODAC_SPLIT_RATIO)
    lo = max(w * r_large**k for w in widths)  # largest piece after k splits of any axis
    hi = min(w * r_small ** (k - 1) for w in widths)  # smallest piece after k-1 splits
    if not lo * (1 + 1e-9) < hi:
        raise ValueError("depth_matched needs the same number of cells per axis")
    return lo * (1 + 1e-9)


def codac_pave(box, eps, *, depth_matched=False, audit=True, return_leaves=False):
    """Pave ``box`` by Codac 2 SIVIA into det J > 0, det J < 0 and undecided.

    Parameters
    ----------
    box : ((float, float), (float, float), (float, float))
        ``((xlo, xhi), (ylo, yhi), (philo, phihi))`` in metres and radians.
    eps : (float, float, float)
        Per-axis leaf size ``(ex, ey, ephi)``: no undecided leaf is wider than
        ``e_k`` along axis ``k``.
    depth_matched : bool, optional
        If False (default) Codac stops exactly by the rule above.  If True,
        all axes must have the same ``(hi - lo) / e = n`` (a power of two) and
        the Codac eps is set so that every axis is bisected exactly
        ``log2 n`` times (see Notes): then a fully refined region has exactly
        ``n^3`` leaves, like a midpoint-bisection engine at leaf size
        ``side / n``, but its leaves are 0.49/0.51 cells.
    audit : bool, optional
        Re-evaluate det J (Codac, same function) on every decided leaf after
        the timed call and move to ``boundary`` the leaves whose enclosure
        touches 0 (see Notes).  ``audit_moved`` counts them.
    return_leaves : bool, optional
        Also return the leaves, in original units, under ``"leaves_lo"``,
        ``"leaves_hi"`` (``(L, 3)`` arrays) and ``"leaves_label"`` (``(L,)``,
        +1 inside, -1 outside, 0 boundary).

    Returns
    -------
    dict
        ``seconds`` (wall time of the ``codac.sivia`` call only), ``leaves``
        (number of leaf boxes of every kind), ``inside_leaves``,
        ``outside_leaves``, ``boundary_leaves``, ``inside_volume``,
        ``outside_volume``, ``boundary_volume`` (original units, m^2 rad),
        ``*_fraction`` (the same over the box volume), ``audit_moved``,
        ``codac_eps`` (the scalar eps given to Codac, normalised units),
        ``split_ratio`` and ``codac_version``.

    Notes
    -----
    *Call.*  ``codac.sivia(X0, f, Interval(0, oo), eps)`` (Codac 2.1.2
    signature ``sivia(x0, f, y, eps, verbose=False) -> PavingInOut``).  It is
    ``regular_pave`` with the test ``f([x]) subset y -> inside``,
    ``f([x]) cap y empty -> outside``, else bisect if ``max_diam > eps``.
    ``f.eval(x)`` uses ``EvalMode.DEFAULT`` (= NATURAL | CENTERED: the
    natural extension intersected with the centred, mean-value, form).  There are no contractors: every leaf is
    a bisection cell.

    *Strictness.*  ``y = [0, +oo]`` is closed, so Codac calls a leaf inside
    when the enclosure's lower bound is ``>= 0``; outside (upper bound
    ``< 0``) is already strict.  With ``audit`` the inside leaves whose lower
    bound is exactly 0 are counted as boundary, so ``inside`` means
    det J > 0 on the whole closed leaf.

    *Anisotropy.*  Codac's eps is one scalar bound on a leaf's largest side,
    and ``bisect_largest`` splits the largest side, both in the coordinates
    it is given.  The box here is far from cubic (phi spans pi, x 0.24), so
    Codac paves the normalised box ``s_k = (q_k - lo_k) / e_k``, i.e.
    ``[0, (hi_k - lo_k) / e_k]`` per axis, with ``eps = 1``, and the
    function is composed with ``q_k = lo_k + e_k s_k``.  Then
    ``max_diam(s-leaf) <= 1`` is exactly ``width_k(q-leaf) <= e_k`` on every
    axis, and "largest side" means largest relative to its own ``e_k``.
    Volumes are scaled back by ``ex * ey * ephi``.

    *Bisection ratio.*  Codac bisects the largest side at 0.49 of its width
    (exactly ``float32(0.49)``, :data:`CODAC_SPLIT_RATIO`), not at the
    midpoint.  Cells after ``k`` splits have widths ``W 0.49^a 0.51^(k-a)``,
    and ``W 0.51^k > W / 2^k``: at ``eps = W / n`` about half of the cells
    need one more split, so the finest leaves are about 0.5 ... 1.0 of ``e``
    (48 pieces per axis instead of 32 for n = 32, 86 for 64, 192 for 128;
    :func:`grid_edges` ``"codac-eps"``).  The leaf grid is not the midpoint
    grid: e.g. ``phi = 0`` (where det J vanishes identically for this robot)
    is not a cell face here, so one layer of leaves straddles it where a
    midpoint engine has two layers touching it.  ``depth_matched`` picks
    ``eps`` in ``[W 0.51^k, W 0.49^(k-1))``, so each axis is split exactly
    ``k = log2 n`` times (:func:`grid_edges` ``"codac-depth"``).

    *Cost.*  Codac evaluates the expression as a tree: a subexpression used
    k times (``cos phi``, the rows in the cofactor expansion) is evaluated k
    times, at roughly 1 microsecond per node, so one evaluation of det J
    costs ~0.2 ms natural and ~0.4 ms in the default mode.  This changes the
    time, not the enclosures.

    *Rounding mode.*  Codac's arithmetic needs the process-wide round-upward
    mode that ``import codac`` sets (see :func:`round_to_nearest`); this
    function refuses to run if ``Interval(1) / Interval(3)`` has width 0.
    """
    import codac

    (xlo, xhi), (ylo, yhi), (plo, phi_hi) = box
    lows = (xlo, ylo, plo)
    widths_orig = (xhi - xlo, yhi - ylo, phi_hi - plo)
    if any(w <= 0 for w in widths_orig) or any(e <= 0 for e in eps):
        raise ValueError("box sides and eps must be positive")
    widths = tuple(w / e for w, e in zip(widths_orig, eps))  # normalised sides
    if depth_matched:
        n = widths[0]
        if not all(abs(w - n) <= 1e-9 * n for w in widths) or round(n) & (round(n) - 1):
            raise ValueError("depth_matched needs (hi - lo) / e = n, a power of two, on every axis")
        codac_eps = _codac_eps(widths, int(round(math.log2(n))))
    else:
        codac_eps = 1.0

    if not (codac.Interval(1.0) / codac.Interval(3.0)).diam() > 0:
        raise RuntimeError("the FPU is not in round-upward mode: Codac's intervals would not be enclosures")
    f = _codac_det_function(box, eps)
    x0 = codac.IntervalVector([[0.0, w] for w in widths])
    y = codac.Interval(0.0, codac.oo)

    t0 = time.perf_counter()
    paving = codac.sivia(x0, f, y, codac_eps)
    seconds = time.perf_counter() - t0

    lo, hi, label = _leaf_arrays(paving)
    audit_moved = 0
    if audit:
        for i in np.flatnonzero(label != 0):
            value = f.eval(codac.IntervalVector([[lo[i, k], hi[i, k]] for k in range(3)]))
            if value.contains(0.0):
                label[i] = 0
                audit_moved += 1

    scale = float(np.prod(eps))
    vol = np.prod(hi - lo, axis=1) * scale
    total = float(np.prod(widths_orig))
    out = {
        "seconds": seconds,
        "leaves": int(label.size),
        "codac_eps": codac_eps,
        "split_ratio": CODAC_SPLIT_RATIO,
        "audit_moved": audit_moved,
        "codac_version": codac.__version__,
    }
    for name, code in (("inside", 1), ("outside", -1), ("boundary", 0)):
        mask = label == code
        v = float(vol[mask].sum())
        out[f"{name}_leaves"] = int(mask.sum())
        out[f"{name}_volume"] = v
        out[f"{name}_fraction"] = v / total
    if return_leaves:
        e = np.asarray(eps, dtype=float)
        out["leaves_lo"] = np.asarray(lows) + lo * e
        out["leaves_hi"] = np.asarray(lows) + hi * e
        out["leaves_label"] = label
    return out


GRIDS = ("midpoint", "codac-depth", "codac-eps", "pcr-certify")
PCR_SPLIT_RATIO = 127 / 256  # certify.box.SPLIT_RATIO


def grid_edges(lo, hi, n, grid="midpoint"):
    """Cell edges along one axis ``[lo, hi]`` of the finest leaves of a bisection engine.

    Parameters
    ----------
    lo, hi : float
        The axis range.
    n : int
        Leaf size is ``(hi - lo) / n``; a power of two.
    grid : {"midpoint", "codac-depth", "codac-eps"}
        ``"midpoint"``: ``log2 n`` levels of midpoint bisection, the uniform
        grid of ``n`` cells.  ``"codac-depth"``: ``log2 n`` levels of
        bisection at 0.49 (:data:`CODAC_SPLIT_RATIO`), ``n`` unequal cells,
        the grid of :func:`codac_pave` with ``depth_matched=True``.
        ``"pcr-certify"``: ``log2 n`` levels of cuts at 127/256, the finest
        leaves of pcr-certify's engine (``certify.box``).
        ``"codac-eps"``: bisect at 0.49 while a cell is wider than
        ``(hi - lo) / n``, the grid of :func:`codac_pave` by default (more
        than ``n`` cells: 48 for n = 32, 86 for 64, 192 for 128).  In both
        Codac grids the split is computed in the normalised coordinate
        ``(q - lo) / e`` as Codac does; the cells of a fully refined 3-D
        Codac paving are the tensor product of these 1-D cells, because
        ``bisect_largest`` never splits an axis that is already ``<= eps``.

    Returns
    -------
    numpy.ndarray
        Increasing edges, ``lo`` first and ``hi`` last.
    """
    depth = int(round(math.log2(n)))
    if n < 1 or 2**depth != n:
        raise ValueError("n must be a power of two")
    if grid not in GRIDS:
        raise ValueError(f"grid must be one of {GRIDS}")
    e = (hi - lo) / n
    ratio = {"midpoint": 0.5, "pcr-certify": PCR_SPLIT_RATIO}.get(grid, CODAC_SPLIT_RATIO)
    cells = [(0.0, (hi - lo) / e)]  # normalised
    for level in range(64):
        done = level >= depth if grid != "codac-eps" else all(b - a <= 1.0 for a, b in cells)
        if done:
            break
        new = []
        for a, b in cells:
            if grid == "codac-eps" and b - a <= 1.0:
                new.append((a, b))
            else:
                m = a + ratio * (b - a)
                new += [(a, m), (m, b)]
        cells = new
    edges = lo + e * np.array([a for a, _ in cells] + [cells[-1][1]])
    edges[0], edges[-1] = lo, hi
    return edges


def _sub_grid(edges, m):
    """Sample points of every cell: ``m`` per cell, both ends included, shared."""
    t = np.linspace(0.0, 1.0, m)[:-1]
    pts = (edges[:-1, None] + np.diff(edges)[:, None] * t).ravel()
    return np.append(pts, edges[-1])


def _any_per_cell(a, m, axis):
    """Reduce a boolean sample array to cells of ``m`` samples sharing their ends."""
    win = np.lib.stride_tricks.sliding_window_view(a, m, axis=axis)
    index = [slice(None)] * a.ndim
    index[axis] = slice(None, None, m - 1)
    return win[tuple(index)].any(axis=-1)


def oracle_boundary_fraction(box, n, samples_per_cell=5, *, grid="midpoint", max_points_per_slab=2_000_000):
    """Fraction of grid cells of ``box`` that meet det J = 0, estimated by sampling.

    This is the least undecided volume that any paving whose finest leaves
    are the ``n^3`` cells of the grid can leave: a cell that meets the
    surface det J = 0 can be certified neither det J > 0 nor det J < 0.  It
    is defined for the stopping rule of a bisection engine that stops at
    cells of exactly ``side / n`` per axis (``n`` a power of two), i.e. the
    uniform grid.

    Parameters
    ----------
    box : ((float, float), (float, float), (float, float))
        ``((xlo, xhi), (ylo, yhi), (philo, phihi))``.
    n : int
        Cells per axis, a power of two.
    samples_per_cell : int, optional
        ``m``: det J is sampled on an ``m x m x m`` sub-grid of each cell that
        includes its corners (neighbouring cells share their face samples).
        A cell counts when the samples take both signs or one is 0, where
        "is 0" means ``|det| <=`` a rigorous bound on the float rounding
        error of that sample (at ``phi = 0`` det J is exactly 0 but its float
        value is ~1e-20 noise of either sign, so "exactly 0" would depend on
        the noise).  Evaluated in round-to-nearest whatever the caller's
        mode (see :func:`round_to_nearest`).
    grid : {"midpoint", "codac-depth", "codac-eps"}, optional
        ``"midpoint"`` (default) is the uniform grid above.  The two Codac
        grids (see :func:`grid_edges`) are the finest leaves of
        :func:`codac_pave` with ``depth_matched=True`` and by default; their
        cells are unequal, so the result is then a volume fraction, and it
        is the lower bound that fits Codac, whose leaves are not the uniform
        grid.
    max_points_per_slab : int, optional
        Samples evaluated at once; memory is about 200 bytes per sample
        (2 M samples, the default, stay well under 1 GB at any ``n``).

    Returns
    -------
    dict
        ``fraction`` (volume fraction of the box in counted cells; equals the
        cell fraction for the uniform grid), ``cells`` (count),
        ``cells_total`` (cells in the grid: ``n^3`` unless
        ``grid="codac-eps"``), ``n``, ``samples_per_cell``, ``grid``,
        ``seconds``.

    Notes
    -----
    Sampling can only miss cells (a zero of det J between samples, e.g. a
    tangency of the surface or a thin lens, goes unseen), never invent one:
    a sign is trusted only beyond its rounding-error bound, and a sample
    within that bound (relative ~1e-14) of 0 is counted as a zero.  So
    ``cells`` is a lower bound estimate of the true count, and ``fraction``
    of the true least undecided volume.  For this robot the plane
    ``phi = 0`` is a grid face of the uniform grid whenever the phi range is
    symmetric: det J is 0 on that face, so both adjacent layers count
    (``2 / n`` of the volume from the plane alone), although an engine whose
    grid does not have ``phi = 0`` as a face (Codac at 0.49) needs only one
    layer there.
    """
    m = int(samples_per_cell)
    if m < 2:
        raise ValueError("samples_per_cell must be >= 2 (the corners)")
    t0 = time.perf_counter()
    edges = [grid_edges(lo, hi, n, grid) for lo, hi in box]
    xs, ys = (_sub_grid(e, m) for e in edges[:2])
    ps_edges = edges[2]
    # A slab is a run of whole phi-cells; its samples are (phi, x, y).
    per_phi_point = xs.size * ys.size
    cells_per_slab = max(1, (max_points_per_slab // per_phi_point - 1) // (m - 1))
    vol_x, vol_y, vol_p = (np.diff(e) for e in edges)
    vol_xy = np.outer(vol_x, vol_y)
    cells = 0
    volume = 0.0
    n_phi = ps_edges.size - 1
    for j0 in range(0, n_phi, cells_per_slab):
        j1 = min(n_phi, j0 + cells_per_slab)
        ps = _sub_grid(ps_edges[j0 : j1 + 1], m)
        with round_to_nearest():
            d, tol = _det_and_tolerance(xs[None, :, None], ys[None, None, :], ps[:, None, None])
        hits = None
        for sign in (d >= -tol, d <= tol):
            s = sign
            for axis in range(3):
                s = _any_per_cell(s, m, axis)
            hits = s if hits is None else hits & s
        cells += int(hits.sum())
        volume += float(np.einsum("pxy,p,xy->", hits.astype(float), vol_p[j0:j1], vol_xy))
    total = float(np.prod([hi - lo for lo, hi in box]))
    return {
        "fraction": volume / total,
        "cells": cells,
        "cells_total": int(np.prod([e.size - 1 for e in edges])),
        "n": n,
        "samples_per_cell": m,
        "grid": grid,
        "seconds": time.perf_counter() - t0,
    }


def _check_inside_outside(result, samples=4, rng=None):
    """Sample points in every decided leaf of a ``return_leaves`` result.

    Returns ``(wrong, unsure, total)``: samples whose float det J certainly
    has the sign opposite to the leaf's label, samples too close to 0 for
    float to tell, and samples drawn (two opposite corners per leaf, then
    uniform points).
    """
    rng = np.random.default_rng(0) if rng is None else rng
    lo, hi, label = result["leaves_lo"], result["leaves_hi"], result["leaves_label"]
    keep = label != 0
    lo, hi, label = lo[keep], hi[keep], label[keep]
    t = rng.random((samples, lo.shape[0], 3))
    t[0], t[1] = 0.0, 1.0  # two opposite corners, then random points
    pts = lo + t * (hi - lo)
    with round_to_nearest():
        d, tol = _det_and_tolerance(pts[..., 0], pts[..., 1], pts[..., 2])
    wrong = np.count_nonzero(d * label < -tol)  # certainly the wrong sign
    unsure = np.count_nonzero(np.abs(d) <= tol)  # too close to 0 to tell
    return int(wrong), int(unsure), int(d.size)


def _codac_det_pitfall():
    """Codac's own det() of a constant 3x3 matrix expression (true value -3)."""
    import codac

    z = codac.VectorVar(1)
    g = codac.AnalyticFunction([z], codac.det(codac.mat(codac.vec(z[0], 1, 2), codac.vec(3, 4, 5), codac.vec(6, 7, 9))))
    return g.eval(codac.IntervalVector([[1.0, 1.0]]))


def _demo(ns):
    import codac  # noqa: F401  (sets round-upward for the whole process)

    print(f"codac {codac.__version__}; float 1/3 after import codac: {float(np.float64(1) / np.float64(3))!r}")
    rng = np.random.default_rng(1)
    p = rng.uniform([-0.2, -0.2, -3.0], [0.2, 0.2, 3.0], size=(1000, 3)).T
    with round_to_nearest():
        err = np.max(np.abs(det_j_rfr_float(*p) - _det_j_rfr_factored(*p)))
    print(f"float det J vs closed form, max abs diff on 1000 poses: {err:.2e}")
    print(f"codac.det of [[1,3,6],[2,4,7],[3,5,9]] (true -3): {_codac_det_pitfall()}")

    sides = [hi - lo for lo, hi in BENCH_BOX]
    for n in ns:
        eps = tuple(s / n for s in sides)
        for matched in (False, True):
            r = codac_pave(BENCH_BOX, eps, depth_matched=matched, return_leaves=True)
            wrong, unsure, total = _check_inside_outside(r)
            lo, _hi = r["leaves_lo"], r["leaves_hi"]
            grid = "codac-depth" if matched else "codac-eps"
            on_grid = all(
                np.isin(np.round(lo[:, k], 12), np.round(grid_edges(*BENCH_BOX[k], n, grid), 12)).all() for k in range(3)
            )
            print(
                f"codac n={n:4d} depth_matched={matched!s:5}: {r['seconds']:8.2f} s, {r['leaves']:8d} leaves, "
                f"boundary {r['boundary_fraction']:.5f}, inside {r['inside_fraction']:.5f}, "
                f"outside {r['outside_fraction']:.5f}, audit moved {r['audit_moved']}; "
                f"sampled decided leaves: {wrong} wrong sign, {unsure} too close to 0, of {total}; "
                f"leaf corners on the {grid} grid: {on_grid}"
            )
        for grid in GRIDS:
            o = oracle_boundary_fraction(BENCH_BOX, n, grid=grid)
            print(
                f"oracle n={n:4d} grid={grid:11s}: fraction {o['fraction']:.5f} "
                f"({o['cells']} of {o['cells_total']} cells, {o['seconds']:.1f} s)"
            )


if __name__ == "__main__":
    import sys

    _demo([int(a) for a in sys.argv[1:]] or [8])
