"""Type II maps of the designs whose det J is a function of the pose alone.

For 3-RFR, 3-RFP and 3-PFR the rows of J do not depend on the curvatures
(``{word}_ROW_USES_K`` in the generated code), so det J is one function of
``(x, y, phi)``, the same for every working mode.  Its sign can then be
paved directly, much faster than the full map:

* the search goes level by level; at each level a float pass evaluates det J
  on a 3 x 3 x 3 grid in every open box at once (numpy) and only predicts:
  a box whose 27 values share a sign is worth an Arb proof, a box whose
  values change sign is split (or, at the finest level, given a presence
  proof), and the axis along which the values vary most is the one cut;
* every claim is Arb's: ``regular`` when the enclosure of det J over the box
  (the multilinear expansion of ``certify.enclosure.det_range`` about the
  box centre, intersected with the natural extension) excludes 0;
  ``type2`` when det J is proven > 0 at one pose of the box and < 0 at
  another; anything else at the finest level stays ``undecided``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from flint import arb
from pcr_certify.symbolic import _generated
from pcr_certify.symbolic.numeric import NUMPY
from pcr_certify.symbolic.robot import Robot

from .box import SPLIT_RATIO, Box
from .enclosure import Branch, gradient_over, tighter
from .interval import ARB, ball, midpoint, sign

__all__ = ["PoseDetJ", "PavedBox", "pave_sign", "pose_only"]


def pose_only(robot: Robot) -> bool:
    return not getattr(_generated, f"{robot.design}_ROW_USES_K")


class PoseDetJ:
    """det J of a pose-only design: floats on arrays, Arb balls over boxes and at points."""

    def __init__(self, robot: Robot):
        if not pose_only(robot):
            raise ValueError(f"{robot.design_name}: det J depends on the curvatures")
        self.robot = robot
        self.jacobian = getattr(_generated, f"{robot.design}_row_jacobian")
        self.row = getattr(_generated, f"{robot.design}_row")
        self.mean_value = getattr(_generated, f"{robot.design}_det_mean_value")
        self.params = [leg.parameters() for leg in robot.legs]
        self.balls = [tuple(ball(lo, hi) for lo, hi in leg.parameter_ranges()) for leg in robot.legs]
        self.flat_balls = tuple(b for ps in self.balls for b in ps)

    def floats(self, x, y, phi) -> np.ndarray:
        """Vectorised det J (float; steering only)."""
        rows = []
        for ps in self.params:
            r = self.jacobian(NUMPY, x, y, phi, 0.0, *ps)
            rows += [np.broadcast_to(np.asarray(v, dtype=float), np.shape(x)) for v in r[:3]]
        return _generated.det3(NUMPY, *rows)

    def _rows_at(self, pose) -> list:
        P = tuple(arb(v) for v in pose)
        k0 = arb(0)
        return [tuple(_ball(v) for v in self.row(ARB, *P, k0, *ps)) for ps in self.balls]

    def at(self, pose) -> arb:
        rows = self._rows_at(pose)
        return _generated.det3(ARB, *(v for r in rows for v in r))

    def over(self, box: Box, finest: bool = False) -> arb:
        """A ball holding det J over the whole box.

        The mean value form D(c) + sum_z D_z(X) (X_z - c_z), D_z by Jacobi's
        formula over the box, intersected with the natural extension; where
        D is proven monotone along some coordinates, its extremes lie on two
        opposite faces (or edges, corners) and those are enclosed instead.
        """
        D, grad = self._mean_value(box.lo, box.hi)
        if sign(D):
            return D
        signs = [sign(g) for g in grad]
        if not any(signs) and finest:   # Jacobi's formula expanded about the centre is tighter
            signs = [sign(g) for g in self._expanded_gradient(box)]
        if not any(signs):
            return D
        low = (tuple(box.hi[a] if signs[a] < 0 else box.lo[a] for a in range(3)),
               tuple(box.lo[a] if signs[a] > 0 else box.hi[a] for a in range(3)))
        high = (tuple(box.hi[a] if signs[a] > 0 else box.lo[a] for a in range(3)),
                tuple(box.lo[a] if signs[a] < 0 else box.hi[a] for a in range(3)))
        return self._mean_value(*low)[0].union(self._mean_value(*high)[0])

    def _mean_value(self, lo, hi):
        X = tuple(ball(a, b) for a, b in zip(lo, hi))
        c = tuple(midpoint(a, b) if b > a else a for a, b in zip(lo, hi))
        natural, mv, *grad = self.mean_value(ARB, *X, *(arb(v) for v in c), *(x - v for x, v in zip(X, c)),
                                              *self.flat_balls)
        return tighter(_ball(natural), _ball(mv)), [_ball(g) for g in grad]

    def _expanded_gradient(self, box: Box):
        X = box.balls()
        c = box.centre
        deltas = tuple(x - ci for x, ci in zip(X, c))
        branches = []
        for ps, rc in zip(self.balls, self._rows_at(c)):
            jac = [_ball(v) for v in self.jacobian(ARB, *X, arb(0), *ps)]
            fixed = tuple(tuple(jac[3 + 3 * z + j] for j in range(3)) for z in range(3))
            zero = (arb(0), arb(0), arb(0))
            branches.append(Branch(tuple(jac[:3]), fixed, fixed, zero, arb(0), rc))
        return gradient_over(branches, deltas)


def _ball(v):
    return v if isinstance(v, arb) else arb(v)


@dataclass
class PavedBox:
    box: Box
    status: str                 # regular, type2, undecided
    sign: int = 0
    witness: tuple | None = None


CLEARANCE = 0.35   # float steering: try a proof when min |det J| > CLEARANCE * its spread over the box
_GRID = np.array([(i, j, k) for i in range(3) for j in range(3) for k in range(3)], dtype=float) / 2.0


def _sample(boxes):
    lo = np.array([b.lo for b in boxes])
    hi = np.array([b.hi for b in boxes])
    pts = lo[:, None, :] + (hi - lo)[:, None, :] * _GRID[None, :, :]
    # the grid's ends are the box's exact bounds, so witnesses are exact poses of the box
    pts[:, _GRID[:, 0] == 1.0, 0] = hi[:, None, 0]
    pts[:, _GRID[:, 1] == 1.0, 1] = hi[:, None, 1]
    pts[:, _GRID[:, 2] == 1.0, 2] = hi[:, None, 2]
    return pts


def _variation(values: np.ndarray) -> np.ndarray:
    """Mean |change| of the 27 samples across each axis, per box (for choosing the cut)."""
    v = values.reshape(-1, 3, 3, 3)
    return np.stack([np.abs(v[:, 2] - v[:, 0]).mean(axis=(1, 2)),
                     np.abs(v[:, :, 2] - v[:, :, 0]).mean(axis=(1, 2)),
                     np.abs(v[:, :, :, 2] - v[:, :, :, 0]).mean(axis=(1, 2))], axis=1)


def _last_chance(f: PoseDetJ, box: Box, pts, values) -> PavedBox:
    """A finest box that neither proof settled: a finer float look, then a cover by halves.

    A sign change the 27 samples missed may show on a 5 x 5 x 5 grid (then
    two Arb point values prove it); a regular box whose enclosure is a little
    too wide is often proven on its two halves (a claim over a box is proven
    on a cover of it).
    """
    t = np.linspace(0.0, 1.0, 5)
    grid = np.stack(np.meshgrid(*[lo + (hi - lo) * t for lo, hi in zip(box.lo, box.hi)], indexing="ij"), -1)
    grid = grid.reshape(-1, 3)
    v = f.floats(grid[:, 0], grid[:, 1], grid[:, 2])
    if v.min() < 0 < v.max():
        hi_p, lo_p = tuple(grid[v.argmax()]), tuple(grid[v.argmin()])
        if sign(f.at(hi_p)) == 1 and sign(f.at(lo_p)) == -1:
            return PavedBox(box, "type2", 0, ((hi_p, 1), (lo_p, -1)))
        return PavedBox(box, "undecided")
    s = _covered_sign(f, box, _variation(values[None, :])[0], COVER_DEPTH)
    return PavedBox(box, "regular", s) if s else PavedBox(box, "undecided")


COVER_DEPTH = 3   # a finest box may be covered by up to 2^3 pieces to prove it regular


def _covered_sign(f: PoseDetJ, box: Box, variation, depth: int) -> int:
    """The sign of det J over the box, proven on the box or on a cover of it by halves; 0 if not."""
    s = sign(f.over(box, True))
    if s or depth == 0:
        return s
    axis = int(np.argmax(variation / np.maximum(np.asarray(box.widths), 1e-300) * np.asarray(box.widths)))
    a, b = box.split(axis, 0.5)
    sa = _covered_sign(f, a, variation, depth - 1)
    return sa if sa and _covered_sign(f, b, variation, depth - 1) == sa else 0


def _level(f: PoseDetJ, frontier: list[Box], depths, ratio: float) -> tuple[list[PavedBox], list[Box]]:
    """One level of the search over a list of boxes: their leaves, and the boxes cut for the next."""
    leaves: list[PavedBox] = []
    pts = _sample(frontier)
    values = f.floats(pts[..., 0], pts[..., 1], pts[..., 2])
    vmin, vmax = values.min(axis=1), values.max(axis=1)
    variation = _variation(values)
    nxt: list[Box] = []
    for n, box in enumerate(frontier):
        finest = all(box.depth(a) >= d for a, d in enumerate(depths))
        if vmin[n] > 0 or vmax[n] < 0:
            # an Arb proof is worth trying when det J stays clear of 0 compared with how
            # much it varies over the box, or when the box cannot be cut any more
            clearance = min(abs(vmin[n]), abs(vmax[n])) / (vmax[n] - vmin[n] + 1e-300)
            if finest or clearance > CLEARANCE:
                s = sign(f.over(box, finest))
                if s:
                    leaves.append(PavedBox(box, "regular", s))
                    continue
        elif finest:
            hi_p, lo_p = tuple(pts[n, values[n].argmax()]), tuple(pts[n, values[n].argmin()])
            if sign(f.at(hi_p)) == 1 and sign(f.at(lo_p)) == -1:
                leaves.append(PavedBox(box, "type2", 0, ((hi_p, 1), (lo_p, -1))))
                continue
        if finest:
            leaves.append(_last_chance(f, box, pts[n], values[n]))
            continue
        open_axes = [a for a in range(3) if box.depth(a) < depths[a]]
        axis = max(open_axes, key=lambda a: (variation[n, a], depths[a] - box.depth(a)))
        nxt.extend(box.split(axis, ratio))
    return leaves, nxt


_WORKER: dict = {}


def _worker_init(robot, bits):
    from flint import ctx

    ctx.prec = bits
    _WORKER["f"] = PoseDetJ(robot)


def _worker_level(args):
    frontier, depths, ratio = args
    return _level(_WORKER["f"], frontier, depths, ratio)


CHUNK = 256   # boxes per task: large enough that pickling costs little next to the Arb work


def pave_sign(f: PoseDetJ, root: Box, depths, ratio: float = SPLIT_RATIO, progress=None,
              workers: int = 1) -> tuple[list[PavedBox], int]:
    """Pave ``root`` by the proven sign of det J down to ``depths`` cuts per axis.

    With ``workers > 1`` every level is shared out in chunks to a pool of
    processes; the leaves are the same, in the same order, for any number of
    workers.  Returns the leaves and the number of boxes examined.
    """
    leaves: list[PavedBox] = []
    frontier = [root]
    inner = 0
    pool = None
    if workers > 1:
        import multiprocessing as mp

        from flint import ctx

        pool = mp.get_context("fork").Pool(workers, _worker_init, (f.robot, ctx.prec))
    try:
        while frontier:
            inner += len(frontier)
            if pool is None or len(frontier) < 2 * CHUNK:
                new_leaves, nxt = _level(f, frontier, depths, ratio)
            else:
                chunks = [frontier[i:i + CHUNK] for i in range(0, len(frontier), CHUNK)]
                new_leaves, nxt = [], []
                for lv, nx in pool.imap(_worker_level, [(c, depths, ratio) for c in chunks]):
                    new_leaves += lv
                    nxt += nx
            leaves += new_leaves
            if progress is not None:
                progress(len(leaves), len(nxt))
            frontier = nxt
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    return leaves, inner
