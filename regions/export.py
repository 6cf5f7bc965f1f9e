"""Exports of a map for other tools: a CSV of the leaves, VTK hexahedra for ParaView, the zone file.

* ``leaves_csv``: one row per leaf: its box (m, m, rad, exact doubles), its
  summary, whether it is in the home aspect, each leg's number of postures,
  and the status of every mode label the map holds.
* ``leaves_vtu``: the leaves as VTK ``.vtu`` hexahedra (via meshio), in mm,
  mm and degrees, with the same fields as cell data (codes below).
* ``zone_file``: the certified zones about home as a small JSON document a
  motion planner can load: every bound rounded inward (a planner that stays
  inside the numbers stays inside the proof).

Files are written atomically and honour the umask (``write_file``).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from fractions import Fraction
from pathlib import Path

import numpy as np
from pcr_certify.certify.data import STATUSES, CellKind, Status

from .mapfile import atomic_write
from .summary import LEAF_CLASSES, leaf_class

__all__ = ["write_file", "honour_umask", "mode_labels", "leaves_csv", "leaves_vtu", "zone_document", "zone_file",
           "STATUS_CODES", "SUMMARY_CODES", "ZONE_SCHEMA"]

STATUS_CODES = {str(s): i for i, s in enumerate(STATUSES)}          # a mode's status; -1: no such mode in the leaf
SUMMARY_CODES = {str(s): i for i, s in enumerate(LEAF_CLASSES)}      # a leaf's summary
ZONE_SCHEMA = "pcr-certify-zones/1"


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def honour_umask(path) -> None:
    """Give a file the mode a plain ``open()`` would have (0666 less the umask); atomic writes start at 0600."""
    os.chmod(path, 0o666 & ~_umask())


def write_file(path, write) -> None:
    """``regions.mapfile.atomic_write``, then the mode the umask asks for."""
    atomic_write(Path(path), write)
    honour_umask(path)


def _label(postures) -> str:
    return "every_mode" if postures is None else "mode_" + "_".join(str(j) for j in postures)


def mode_labels(m) -> list:
    """Every mode label of the map (posture triples, or None in a type2_only map), sorted."""
    labels = {md.postures for lf in m.leaves for md in lf.modes}
    return sorted(labels, key=lambda p: (p is not None, p or ()))


def _postures(leaf, i) -> int | str:
    if not leaf.legs:
        return ""
    return sum(c.kind != CellKind.FREE for c in leaf.legs[i])


def leaves_csv(m, path, aspect=None) -> None:
    """One row per leaf (see the module's docstring); statuses by name, empty where the leaf lacks the mode."""
    labels = mode_labels(m)
    members = aspect.leaves if aspect is not None else {}
    columns = ["leaf", "path", "x_lo", "x_hi", "y_lo", "y_hi", "phi_lo", "phi_hi", "summary", "in_home_aspect",
               "postures_leg1", "postures_leg2", "postures_leg3", "precision"] + [_label(p) for p in labels]

    def write(fh):
        text = io.StringIO()
        w = csv.writer(text, lineterminator="\n")
        w.writerow(columns)
        for n, lf in enumerate(m.leaves):
            statuses = {md.postures: str(md.status) for md in lf.modes}
            w.writerow([n, lf.box.path, *(repr(v) for pair in zip(lf.box.lo, lf.box.hi) for v in pair),
                        str(leaf_class(lf)), int(n in members), *(_postures(lf, i) for i in range(3)), lf.precision]
                       + [statuses.get(p, "") for p in labels])
        fh.write(text.getvalue().encode())
    write_file(path, write)


_HEX = ((0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1))   # VTK's order


def leaves_vtu(m, path, aspect=None) -> None:
    """The leaves as hexahedra (x, y in mm, phi in degrees) with cell data; written with meshio."""
    import meshio

    scale = np.array([1e3, 1e3, 180.0 / math.pi])
    lo = np.array([lf.box.lo for lf in m.leaves], dtype=float).reshape(-1, 3) * scale
    hi = np.array([lf.box.hi for lf in m.leaves], dtype=float).reshape(-1, 3) * scale
    corners = np.stack([np.where(np.array(c, dtype=bool), hi, lo) for c in _HEX], axis=1)     # (n, 8, 3)
    points = corners.reshape(-1, 3)
    cells = np.arange(len(points), dtype=np.int64).reshape(-1, 8)
    members = aspect.leaves if aspect is not None else {}
    data = {"summary": np.array([SUMMARY_CODES[str(leaf_class(lf))] for lf in m.leaves], dtype=np.int32),
            "in_home_aspect": np.array([int(n in members) for n in range(len(m.leaves))], dtype=np.int32),
            "precision": np.array([lf.precision for lf in m.leaves], dtype=np.int32)}
    if not m.type2_only:
        for i in range(3):
            data[f"postures_leg{i + 1}"] = np.array([_postures(lf, i) for lf in m.leaves], dtype=np.int32)
    for p in mode_labels(m):
        status = np.full(len(m.leaves), -1, dtype=np.int32)
        sign = np.zeros(len(m.leaves), dtype=np.int32)
        for n, lf in enumerate(m.leaves):
            for md in lf.modes:
                if md.postures == p:
                    status[n] = STATUS_CODES[str(md.status)]
                    sign[n] = md.sign if md.status == Status.REGULAR else 0
        data[f"status_{_label(p)}"] = status
        data[f"det_J_sign_{_label(p)}"] = sign
    mesh = meshio.Mesh(points, [("hexahedron", cells)], cell_data={k: [v] for k, v in data.items()})
    import tempfile

    with tempfile.TemporaryDirectory() as folder:       # meshio writes to a name; the file then moves atomically
        scratch = Path(folder) / "leaves.vtu"
        meshio.vtu.write(str(scratch), mesh, binary=True, compression="zlib")
        data = scratch.read_bytes()
    write_file(path, lambda fh: fh.write(data))


# -- the zone file --------------------------------------------------------------------------

def _inward(centre: float, offset: float, side: int) -> float:
    """centre + side * offset rounded toward the centre (exactly, from the doubles)."""
    q = Fraction(centre) + side * Fraction(offset)
    v = float(q)
    if (Fraction(v) - q) * side > 0:                 # rounded outward: step back toward the centre
        v = math.nextafter(v, -math.inf if side > 0 else math.inf)
    return v


def zone_document(a) -> dict:
    """The zones of an ``Analysis`` (``regions.report.analyse``) as plain JSON, bounds rounded inward."""
    robot, m = a.robot, a.map
    x0, y0, phi0 = robot.home_pose
    doc = {"schema": ZONE_SCHEMA, "units": {"length": "m", "angle": "rad"},
           "robot": {"design": robot.design_name, "name": robot.name},
           "map": {"path": str(m.path), "sha256": a.sha256},
           "verified": False if a.rejected else {"verified": True}.get(a.verification.status),
           "meaning": "every pose inside a zone is proven regular in the home working mode (Arb, from the map's "
                      "boxes); the upper bounds are proven to hold a singular pose of that mode",
           "home": {"pose": [x0, y0, phi0]}, "zones": None}
    if a.aspect is None:
        return doc
    start = a.aspect.leaves.get(a.aspect.start)
    doc["home"].update(postures=None if start is None else list(start), det_J_sign=a.aspect.sign)
    zones = {}
    z = a.zones.get("disc")
    if z is not None:
        zones["disc"] = {"centre": [x0, y0], "phi": phi0, "radius": z.lower, "singular_within_radius": z.upper}
    z = a.zones.get("box")
    if z is not None:
        half = z.detail["half_widths_lower"]
        zones["box"] = {"centre": [x0, y0, phi0], "half_widths": list(half),
                        "lo": [_inward(c, h, -1) for c, h in zip((x0, y0, phi0), half)],
                        "hi": [_inward(c, h, 1) for c, h in zip((x0, y0, phi0), half)],
                        "singular_within_half_widths": None if z.upper is None
                        else [float(Fraction(z.upper) * Fraction(r)) for r in z.detail["ratios"]]}
    z = a.zones.get("orientation")
    if z is not None:
        d = z.detail
        zones["orientation"] = {"position": [x0, y0], "phi_min": _inward(phi0, d["minus_lower"], -1),
                                "phi_max": _inward(phi0, d["plus_lower"], 1),
                                "singular_within_offset_below": d.get("minus_upper"),
                                "singular_within_offset_above": d.get("plus_upper")}
    doc["zones"] = zones
    asp = a.aspect
    doc["aspect"] = {"volume_fraction": float(asp.volume), "leaves": len(asp.leaves),
                     "bounds": [list(b) for b in asp.bounds],
                     "undecided_touching_fraction": float(asp.undecided_touching)}
    return doc


def zone_file(a, path) -> None:
    text = json.dumps(zone_document(a), indent=1) + "\n"
    write_file(path, lambda fh: fh.write(text.encode()))

