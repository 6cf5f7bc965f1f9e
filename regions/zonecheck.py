"""The zone file (``pcr-certify-zone/1``) and its checker: a zone's bounds re-proven from its map and certificate.

A zone file states one zone about a centre pose in one working mode (the
robot of its map has its home there, with the mode's curvatures): its kind,
a proven lower bound (every pose of the zone of that size is regular in the
mode, reached from the centre without a singularity) and, where found, a
proven upper bound (the zone of that size holds a singular pose of the
mode) with its certificate.  It names the region map behind it (path,
relative to the zone file, and sha256).

The checker searches nothing:

1. the map must be the one named (sha256) and pass the independent map
   checker (``regions.verify``);
2. the lower bound must not exceed the one the map's home aspect gives
   (``regions.aspect`` and the exact geometry of ``regions.zones``, both
   pure functions of the verified leaves);
3. the upper bound's certificate is re-proven with the proof kernel at the
   map's precision: for ``type2``, a leaf across the aspect's boundary where
   the followed mode is ``type2`` (or, without stroke limits, undecided on
   posture cells alone: ``regions.zones.type2_walls``), and det J of opposite
   signs at two of its poses on the roots enclosed there; for ``type1``, a
   leaf where the followed posture meets only one cell with signed ends (a
   fold, or an unresolved cell between proven ones) besides free cells, the
   other legs' postures continue, and the robot has no stroke limits, a pose
   on the face it shares with the aspect and a pose of the leaf where that
   cell holds no root (``regions.zones.fold_walls`` gives the argument); and
   the poses must lie in the zone of the stated upper size.

A disc or box zone proven through the legs' own coordinates (``certify.legzone``)
carries its own certificate of the lower bound (``lower_certificate``: per leg a
cover of posture cells over leg boxes, a join wherever two of them meet, the
roots at the centre, and the tiles of the zone with det J's sign), re-proven here
with the same kernel: the covers (``Kernel.cover_holds``), the centre's roots
against the map's home cells, the tiles as one bisection tree
(``verify.check_tiling``), each tile's images inside the covers and its det J
sign; its upper bound is a ``leg-fold`` (a leg box from the cover's edge past the
fold whose cell the root cannot leave, entered from every link it meets, holding
no root at the witness; the segment to it stays in the covers, then in that box)
or, where det J is a function of the pose, a ``leg-type2`` (det J of the other
sign at a pose whose segment from the centre stays in every cover).
"""

from __future__ import annotations

import hashlib
import json
import math
from fractions import Fraction
from pathlib import Path

from pcr_certify.certify.data import Cell, CellKind, Join, LegBox, PointProof, RootCount, open_cells
from pcr_certify.certify.interval import precision

from . import zones
from .aspect import home_aspect
from .mapfile import MapError, interval, load_map, number
from .verify import VerifyError, check_tiling, verify_document

__all__ = ["ZONE_SCHEMA", "file_sha256", "zone_document", "write_zone_file", "read_zone_file", "check_zone",
           "check_zone_file"]

ZONE_SCHEMA = "pcr-certify-zone/1"


def file_sha256(path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


# -- writing ------------------------------------------------------------------------------

def _proof_json(p: PointProof) -> dict:
    return {"pose": list(p.pose), "det_J_sign": p.sign, "roots": None if p.roots is None else [list(r) for r in p.roots]}


def _cell_json(c) -> dict:
    return {"lo": c.lo, "hi": c.hi, "sign": c.sign, "tight": None if c.tight is None else list(c.tight),
            "over": {"lo": list(c.over.lo), "hi": list(c.over.hi)}, "cuts": list(c.cuts)}


def _leg_disc_json(d) -> dict | None:
    if d is None:
        return None
    return {"kind": f"leg-{d.kind}", "radius": d.radius, "half": d.half, "precision": d.precision,
            "home_roots": [list(r) for r in d.home_roots],
            "ratios": None if d.ratios is None else list(d.ratios),
            "chains": [{"links": [_cell_json(c) for c in chain],
                        "joins": [{"a": j.a, "b": j.b, "at": list(j.at), "root": list(j.root)} for j in joins]}
                       for chain, joins in zip(d.chains, d.joins)],
            "tiles": [{"path": path, "det_J_sign": sgn,
                       "hulls": None if hulls is None else [{"hull": list(h), "root": list(r)} for h, r in hulls]}
                      for path, sgn, hulls in d.tiles]}


def _certificate_json(cert: dict | None):
    if cert is None:
        return None
    if cert["kind"] == "leg-type2":
        seg = cert["segment"]
        return {"kind": "leg-type2", "pose": list(seg.pose), "det_J_sign": seg.sign, "pieces": seg.pieces}
    if cert["kind"] == "leg-fold":
        f = cert["fold"]
        fold = {k: v for k, v in _cell_json(f.fold).items() if k not in ("sign", "tight")}
        return {"kind": "leg-fold", "leg": f.leg, "fold": fold, "pieces": f.pieces,
                "entries": [{"link": j.a, "at": list(j.at), "root": list(j.root)} for j in f.entries],
                "free": {"pose": list(f.count.pose), "roots": f.count.count, "cuts": list(f.count.cuts)}}
    if cert["kind"] == "type2":
        return {"kind": "type2", "leaf": cert["leaf"], "postures": cert["postures"],
                "proofs": [_proof_json(p) for p in cert["proofs"]]}
    free: RootCount = cert["free"]
    return {"kind": "type1", "leaf": cert["leaf"], "leg": cert["leg"], "cell": list(cert["cell"]),
            "face_pose": list(cert["face_pose"]), "free": {"pose": list(free.pose), "roots": free.count,
                                                          "cuts": list(free.cuts)}}


def zone_document(run, map_path, map_sha256: str) -> dict:
    """A finished zone search (``pcr_certify.zonejob.ZoneRun``) as the zone file's JSON."""
    z = run.zone
    robot = run.robot
    upper, lower = z.upper, z.lower
    return {"schema": ZONE_SCHEMA, "kind": z.kind,
            "robot": {"design": robot.design_name, "name": robot.name},
            "centre": list(robot.home_pose), "curvatures": list(robot.home_curvatures),
            "lower": lower, "upper": upper,
            "relative_bracket": None if upper is None or lower <= 0 else upper / lower - 1,
            "tolerance": run.tol, "tolerance_reached": run.reached,
            "upper_from": z.detail.get("upper_from"),
            "witness": None if z.witness is None else [list(p) for p in z.witness],
            "certificate": _certificate_json(z.certificate),
            "lower_certificate": _leg_disc_json(z.lower_certificate),
            "detail": {k: v for k, v in z.detail.items() if k != "upper_from"},
            "map": {"path": str(map_path), "sha256": map_sha256},
            "rounds": [{"lower": r.lower, "upper": r.upper, "leaves": r.leaves, "boxes": r.boxes,
                        "seconds": round(r.seconds, 3),
                        "box": [[lo, hi] for lo, hi in zip(r.box.lo, r.box.hi)]} for r in run.rounds]}


def write_zone_file(path, document: dict) -> None:
    from .mapfile import atomic_write

    atomic_write(Path(path), lambda fh: fh.write((json.dumps(document, indent=1) + "\n").encode()))


# -- checking -----------------------------------------------------------------------------

class ZoneError(VerifyError):
    """The zone file claims something its map and certificate do not prove."""


def _pose(v, where, key):
    if not isinstance(v, list) or len(v) != 3 or not all(isinstance(c, (int, float)) and not isinstance(c, bool)
                                                        and math.isfinite(c) for c in v):
        raise MapError(where, key, f"a pose [x, y, phi] of three finite numbers, got {v!r}")
    return tuple(float(c) for c in v)




def check_zone(doc: dict, m, where: str = "zone") -> dict:
    """Check a zone document against its (already verified) map ``m``; raise ZoneError if it claims too much."""
    from pcr_certify.certify.kernel import Kernel

    kind = doc.get("kind")
    if kind not in ("disc", "box", "orientation"):
        raise MapError(where, "kind", f"disc, box or orientation, got {kind!r}")
    lower = number(doc.get("lower"), where, "lower")
    upper = None if doc.get("upper") is None else number(doc.get("upper"), where, "upper")
    robot = m.robot
    centre = _pose(doc.get("centre"), where, "centre")
    if centre != tuple(robot.home_pose):
        raise ZoneError(where, f"the centre {list(centre)} is not the home pose of the map's robot")
    ratios = None
    if kind == "box":
        ratios = (doc.get("detail") or {}).get("ratios")
        if not isinstance(ratios, list) or len(ratios) != 3 or not all(
                isinstance(r, (int, float)) and not isinstance(r, bool) and math.isfinite(r) and r > 0 for r in ratios):
            raise MapError(where, "detail.ratios", f"three positive numbers, got {ratios!r}")
    aspect = home_aspect(robot, m.leaves, m.root)
    if aspect is None:
        raise ZoneError(where, "the map proves no home aspect: the centre is not proven regular in the mode")
    proven = {"disc": zones.disc_zone, "orientation": zones.orientation_zone}.get(kind)
    derived = proven(aspect, m.leaves, m.root, centre) if proven else \
        zones.box_zone(aspect, m.leaves, m.root, centre, ratios)
    if lower < 0:
        raise MapError(where, "lower", f"a size >= 0, got {lower!r}")
    if list(doc.get("curvatures") or []) != list(robot.home_curvatures or []):
        raise ZoneError(where, "the curvatures are not the home curvatures of the map's robot")
    _check_stated(doc, lower, upper, where)
    legs = None
    through_legs = kind in ("disc", "box") and isinstance(doc.get("lower_certificate"), dict)
    if lower > derived.lower and not through_legs:
        raise ZoneError(where, f"lower bound {lower!r} exceeds what the map proves ({derived.lower!r})")
    if through_legs:          # checked whenever present, even where the map alone proves the lower bound
        legs = _check_leg_zone(doc["lower_certificate"], kind, ratios, robot, m.root, centre,
                               lower if lower > derived.lower else 0.0, where, _home_cells(aspect, m))
    if upper is None:
        return {"lower": lower, "upper": None}
    if upper < lower:
        raise ZoneError(where, f"upper bound {upper!r} below the lower bound {lower!r}")
    cert = doc.get("certificate")
    if isinstance(cert, dict) and cert.get("kind") in ("leg-fold", "leg-type2"):
        if not through_legs:
            raise ZoneError(where, f"a {cert['kind']} certificate needs the legs' certificate of the lower bound")
        if legs is None:
            legs = _check_leg_zone(doc["lower_certificate"], kind, ratios, robot, m.root, centre, 0.0, where,
                                   _home_cells(aspect, m))
        (_check_leg_fold if cert["kind"] == "leg-fold" else _check_leg_type2)(cert, legs, robot, m.root, centre,
                                                                              upper, where)
        return {"lower": lower, "upper": upper}
    if not isinstance(cert, dict) or cert.get("kind") not in ("type1", "type2"):
        raise ZoneError(where, "an upper bound needs a certificate of kind type1, type2 or leg-fold")
    by_path = {lf.box.path: n for n, lf in enumerate(m.leaves)}
    n = by_path.get(cert.get("leaf"))
    if n is None:
        raise ZoneError(where, f"certificate.leaf {cert.get('leaf')!r}: no such leaf in the map")
    leaf = m.leaves[n]
    kernel = Kernel(robot, m.root, m.split_ratio)
    with precision(m.precision):
        if cert["kind"] == "type2":
            walls = set(zones.type2_walls(aspect, m.leaves, robot))
            postures = None if cert.get("postures") is None else tuple(cert["postures"])
            if (n, postures) not in walls:
                raise ZoneError(where, "certificate: the leaf is not a type2 wall of the home aspect in that mode")
            cells = [None] * 3 if postures is None else \
                [open_cells(leaf.legs[i])[j] for i, j in enumerate(postures)]
            proofs = cert.get("proofs")
            if not isinstance(proofs, list) or len(proofs) != 2:
                raise ZoneError(where, "certificate.proofs: expected two point proofs")
            signs = set()
            for p in proofs:
                pose = _pose(p.get("pose"), where, "certificate.proofs[].pose")
                roots = p.get("roots")
                roots = None if roots is None else tuple(tuple(float(v) for v in r) for r in roots)
                if not leaf.box.contains(pose):
                    raise ZoneError(where, f"certificate: the pose {list(pose)} lies outside its leaf")
                s = kernel.point_det_sign(pose, cells, roots)
                if s != p.get("det_J_sign") or s == 0:
                    raise ZoneError(where, f"certificate: det J at {list(pose)} is not proven of sign "
                                           f"{p.get('det_J_sign')!r}")
                signs.add(s)
                if zones.size(kind, pose, centre, ratios) > Fraction(upper):
                    raise ZoneError(where, f"certificate: the pose {list(pose)} lies outside the zone of size {upper!r}")
            if signs != {1, -1}:
                raise ZoneError(where, "certificate: det J needs both signs")
        else:
            found = [(fold, leg, face) for b, fold, leg, face in zones.fold_walls(aspect, m.leaves, robot) if b == n]
            leg = cert.get("leg")
            cell = cert.get("cell")
            match = [(f, face) for f, i, face in found if i == leg and [f.lo, f.hi] == cell]
            if not match:
                raise ZoneError(where, "certificate: no fold wall of the home aspect in that leaf, leg and cell")
            fold, face = match[0]
            q = _pose(cert.get("face_pose"), where, "certificate.face_pose")
            if not all(lo <= v <= hi for v, lo, hi in zip(q, *face)):
                raise ZoneError(where, f"certificate: {list(q)} is not on the face shared with the aspect")
            free = cert.get("free") or {}
            p0 = _pose(free.get("pose"), where, "certificate.free.pose")
            if not leaf.box.contains(p0):
                raise ZoneError(where, f"certificate: the pose {list(p0)} lies outside its leaf")
            cuts = free.get("cuts")
            if not isinstance(cuts, list) or not all(isinstance(c, (int, float)) for c in cuts):
                raise MapError(where, "certificate.free.cuts", "a list of numbers")
            if kernel.count(leg, p0, fold.lo, fold.hi, tuple(float(c) for c in cuts)) != 0:
                raise ZoneError(where, f"certificate: the fold cell is not proven root-free at {list(p0)}")
            for pose in (q, p0):
                if zones.size(kind, pose, centre, ratios) > Fraction(upper):
                    raise ZoneError(where, f"certificate: the pose {list(pose)} lies outside the zone of size {upper!r}")
    return {"lower": lower, "upper": upper}


UPPER_FROM = {"type1": "type1", "leg-fold": "type1", "type2": "type2", "leg-type2": "type2"}   # what each proves


def certificate_pose(cert) -> list | None:
    """The singular side's pose a legs' certificate names (the witness shown last); None for the others."""
    if not isinstance(cert, dict):
        return None
    if cert.get("kind") == "leg-fold":
        return (cert.get("free") or {}).get("pose")
    return cert.get("pose") if cert.get("kind") == "leg-type2" else None


def _check_stated(doc: dict, lower: float, upper: float | None, where: str) -> None:
    """The fields a reader is shown beside the bounds agree with them and with the certificate (the report
    prints them next to "verified")."""
    bracket = None if upper is None or lower <= 0 else upper / lower - 1
    if doc.get("relative_bracket") != bracket:
        raise ZoneError(where, f"relative_bracket {doc.get('relative_bracket')!r} is not upper / lower - 1 ({bracket!r})")
    cert = doc.get("certificate")
    stated = UPPER_FROM.get(cert.get("kind")) if isinstance(cert, dict) else None
    if doc.get("upper_from") != (None if upper is None else stated):
        raise ZoneError(where, f"upper_from {doc.get('upper_from')!r} is not what the certificate proves ({stated!r})")
    witness, pose = doc.get("witness"), certificate_pose(cert)
    if pose is not None and (not isinstance(witness, list) or not witness or witness[-1] != pose):
        raise ZoneError(where, "witness: its last pose is not the certificate's")


# -- a disc proven through the legs' own coordinates (``certify.legzone``) ---------------------------------

def _cell(d, kind, where, key, dim: int) -> Cell:
    """A cell over a box of the leg's own ``dim`` coordinates (a zone's covers are met and joined in them)."""
    if not isinstance(d, dict) or not isinstance(d.get("over"), dict):
        raise MapError(where, key, "a cell {lo, hi, sign, tight, over: {lo, hi}}")
    over = LegBox(tuple(number(v, where, key) for v in d["over"].get("lo") or ()),
                  tuple(number(v, where, key) for v in d["over"].get("hi") or ()))
    if len(over.lo) != dim or len(over.hi) != dim or not all(a <= b for a, b in zip(over.lo, over.hi)):
        raise MapError(where, key + ".over", f"a leg box of the leg's {dim} coordinates with lo <= hi on each")
    sgn = d.get("sign")
    tight = None if d.get("tight") is None else interval(d["tight"], where, key + ".tight")
    cuts = d.get("cuts") or []
    if not isinstance(cuts, list):
        raise MapError(where, key + ".cuts", "a list of numbers")
    return Cell(number(d.get("lo"), where, key), number(d.get("hi"), where, key), kind,
                sign=sgn if sgn in (-1, 0, 1) else 0, tight=tight, over=over,
                cuts=tuple(number(c, where, key + ".cuts") for c in cuts))


def _join(d, where, key, fold: bool = False) -> Join:
    """A join {a, b, at, root} of two links (or a fold's entry {link, at, root})."""
    names = ("link",) if fold else ("a", "b")
    if not isinstance(d, dict) or any(not isinstance(d.get(n), int) or isinstance(d.get(n), bool) for n in names) \
            or not isinstance(d.get("at"), list):
        raise MapError(where, key, "{link, at, root}" if fold else "a join {a, b, at, root}")
    at = tuple(number(v, where, key + ".at") for v in d["at"])
    root = interval(d.get("root"), where, key + ".root")
    return Join(d["link"], -1, at, root) if fold else Join(d["a"], d["b"], at, root)


def _home_cells(aspect, m):
    """Per leg, the cell of the map's home leaf that holds the mode's posture (the mode the zone is of)."""
    leaf, postures = m.leaves[aspect.start], aspect.leaves[aspect.start]
    return None if postures is None else [open_cells(leaf.legs[i])[j] for i, j in enumerate(postures)]


def _check_leg_zone(cert: dict, kind: str, ratios, robot, X0, centre, lower: float, where: str, home_cells):
    """Re-prove a leg-disc or leg-box certificate (``certify.legzone``'s lower bound); what the upper bound's
    check needs of it (the parsed chains, the tiles' sign)."""
    from pcr_certify.certify.box import SPLIT_RATIO, box_from_path
    from pcr_certify.certify.kernel import Kernel, meets_disc, tile_root, zone_box

    if cert.get("kind") != f"leg-{kind}":
        raise ZoneError(where, f"lower_certificate: expected kind leg-{kind}")
    if kind == "box" and cert.get("ratios") != list(ratios):
        raise ZoneError(where, "lower_certificate: its ratios are not the zone's")
    radius = number(cert.get("radius"), where, "lower_certificate.radius")
    half = number(cert.get("half"), where, "lower_certificate.half")
    bits = cert.get("precision")
    if not isinstance(bits, int) or not 16 <= bits <= 4096:
        raise MapError(where, "lower_certificate.precision", "a precision in bits")
    if radius < lower:
        raise ZoneError(where, f"lower_certificate: its disc ({radius!r}) is smaller than the lower bound {lower!r}")
    if kind == "disc":
        for a in range(2):
            c = Fraction(centre[a])
            if c - Fraction(radius) < Fraction(X0.lo[a]) or c + Fraction(radius) > Fraction(X0.hi[a]):
                raise ZoneError(where, "lower_certificate: the disc is not inside the map's box")
        if half < radius:
            raise ZoneError(where, "lower_certificate: the tiled square does not hold the disc")
        root = tile_root(centre, half)
    else:
        root = zone_box(centre, radius, ratios)
        if not all(a >= b and c <= d for a, c, b, d in zip(root.lo, root.hi, X0.lo, X0.hi)):
            raise ZoneError(where, "lower_certificate: the box zone is not inside the map's box")
    chains_doc = cert.get("chains")
    if not isinstance(chains_doc, list) or len(chains_doc) != 3:
        raise MapError(where, "lower_certificate.chains", "three chains")
    # a stroke limit could end a posture inside the zone without a singular pose: the covers say nothing of it
    if any(leg.stroke_limits is not None for leg in robot.legs):
        raise ZoneError(where, "lower_certificate: the legs' route needs a robot without stroke limits")
    kernel = Kernel(robot, X0, SPLIT_RATIO)
    chains, joins = [], []
    with precision(bits):
        for i, ch in enumerate(chains_doc):
            key = f"lower_certificate.chains[{i}]"
            if not isinstance(ch, dict) or not isinstance(ch.get("links"), list) or not isinstance(ch.get("joins"), list):
                raise MapError(where, key, "{links: [...], joins: [...]}")
            links = tuple(_cell(c, CellKind.POSTURE, where, key + ".links", kernel.legs[i].dim) for c in ch["links"])
            js = tuple(_join(j, where, key + ".joins") for j in ch["joins"])
            why = kernel.cover_holds(i, links, js)
            if why:
                raise ZoneError(where, f"{key}: {why}")
            # the chain's root at the centre is the map's home posture: one interval holds both cells' roots
            # there, inside both cells, and each cell has one root (the mode the map's aspect follows)
            roots = cert.get("home_roots")
            if not isinstance(roots, list) or len(roots) != 3:
                raise MapError(where, "lower_certificate.home_roots", "three [lo, hi] intervals")
            J = interval(roots[i], where, "lower_certificate.home_roots")
            if home_cells is None or kernel.cover_root_at(i, links, J, centre) is None or \
                    kernel.root_at(i, home_cells[i], J, centre) is None:
                raise ZoneError(where, f"{key}: the chain's root at the centre is not proven the map's home posture")
            chains.append(links)
            joins.append(js)
        images = [kernel.disc_image(i, centre, radius) for i in range(3)] if kind == "disc" else None
        tiles = cert.get("tiles")
        if not isinstance(tiles, list) or not tiles:
            raise MapError(where, "lower_certificate.tiles", "a list of tiles")
        paths = [t.get("path") if isinstance(t, dict) else None for t in tiles]
        if any(not isinstance(p, str) or not set(p) <= set("aAbB" if kind == "disc" else "aAbBcC") for p in paths):
            raise ZoneError(where, "lower_certificate: a tile's path has letters other than its axes' cuts")
        try:
            check_tiling(root, paths, SPLIT_RATIO)        # the map checker's rule: one bisection tree, tiled
        except VerifyError as exc:
            raise ZoneError(where, f"lower_certificate: the tiles do not tile the zone's box ({exc})") from None
        # every leg's cover holds the disc's whole image (the tiles' clipped hulls check only what det J uses;
        # a box's tiles each check their own image)
        for i, chain in enumerate(chains if kind == "disc" else ()):
            if not kernel.cover_covers(chain, tuple((v.lower(), v.upper()) for v in images[i])):
                raise ZoneError(where, f"lower_certificate: leg {i + 1}'s chain does not hold the disc's image")
        signs = set()
        for t, path in zip(tiles, paths):
            tile = box_from_path(root, path, SPLIT_RATIO)
            want = t.get("det_J_sign")
            signs.add(want)
            if kind == "disc" and want == 0:
                if meets_disc(tile, centre, radius):
                    raise ZoneError(where, f"lower_certificate: tile {path!r} meets the disc")
                continue
            hulls = t.get("hulls")
            if hulls is not None and (not isinstance(hulls, list) or len(hulls) != 3 or
                                      not all(isinstance(h, dict) for h in hulls)):
                raise MapError(where, f"lower_certificate.tiles[{path!r}].hulls", "three {hull, root} or null")
            hulls = None if hulls is None else tuple(
                (interval(h.get("hull"), where, "hull"), interval(h.get("root"), where, "root")) for h in hulls)
            got = kernel.box_tile_sign(tuple(chains), tile, hulls) if kind == "box" else \
                kernel.disc_tile_sign(tuple(chains), tile, centre, images, hulls)
            if want not in (1, -1) or got != want:
                raise ZoneError(where, f"lower_certificate: det J not proven of sign {want!r} on tile {path!r}")
    signs.discard(0)
    if len(signs) != 1:
        raise ZoneError(where, "lower_certificate: the tiles' det J signs disagree")    # impossible if proven
    return {"chains": chains, "joins": joins, "precision": bits, "kernel": kernel, "kind": kind, "ratios": ratios,
            "sign": signs.pop()}


def _check_leg_fold(cert: dict, legs, robot, X0, centre, upper: float, where: str) -> None:
    """Re-prove a leg-fold certificate: the upper bound of a zone through the legs (``certify.legzone``)."""
    from pcr_certify.certify.kernel import inside_leg_box

    i = cert.get("leg")
    if i not in (0, 1, 2):
        raise MapError(where, "certificate.leg", "0, 1 or 2")
    if any(leg.stroke_limits is not None for leg in robot.legs):
        raise ZoneError(where, "certificate: a leg-fold needs a robot without stroke limits")
    kernel = legs["kernel"]
    fold = _cell(cert.get("fold"), CellKind.FOLD, where, "certificate.fold", kernel.legs[i].dim)
    entries = cert.get("entries")
    if not isinstance(entries, list):
        raise MapError(where, "certificate.entries", "a list of {link, at, root}")
    entries = tuple(_join(e, where, "certificate.entries", fold=True) for e in entries)
    free = cert.get("free") or {}
    pose = _pose(free.get("pose"), where, "certificate.free.pose")
    cuts = free.get("cuts")
    if not isinstance(cuts, list):
        raise MapError(where, "certificate.free.cuts", "a list of numbers")
    with precision(legs["precision"]):
        why = kernel.fold_entered(i, legs["chains"][i], fold, entries)
        if why:
            raise ZoneError(where, f"certificate: {why}")
        _in_zone(legs, pose, X0, centre, upper, where)
        if not inside_leg_box(kernel.legs[i].image_at(pose), fold.over):
            raise ZoneError(where, "certificate: the pose's leg coordinates are not in the fold's leg box")
        if kernel.count(i, pose, fold.lo, fold.hi, tuple(number(c, where, "cuts") for c in cuts)) != 0:
            raise ZoneError(where, f"certificate: the fold cell is not proven root-free at {list(pose)}")
        # along the segment from the centre to the pose leg i's coordinates stay in its cover and then, never
        # back, in the fold's leg box (its posture is the cover's, then trapped in the fold cell, which holds
        # no root at the pose: it ends on the way), and the other legs' stay in their covers (their postures
        # go on, so where leg i's ends is a pose of the mode, not past another leg's curvature limit)
        pieces = cert.get("pieces")
        if not isinstance(pieces, int) or isinstance(pieces, bool) or \
                not kernel.segment_in_covers(legs["chains"], centre, pose, pieces, fold=(i, fold)):
            raise ZoneError(where, "certificate: the segment to the pose is not inside the covers, then the fold's box")


def _in_zone(legs, pose, X0, centre, upper: float, where: str) -> None:
    """The pose lies in the zone of size ``upper`` (exact) and in the map's box."""
    if not all(lo <= v <= hi for v, lo, hi in zip(pose, X0.lo, X0.hi)):
        raise ZoneError(where, f"certificate: {list(pose)} is not a pose of the map's box")
    outside = zones.size(legs["kind"], pose, centre, legs["ratios"]) > Fraction(upper)
    if outside:
        raise ZoneError(where, f"certificate: the pose {list(pose)} lies outside the zone of size {upper!r}")


def _check_leg_type2(cert: dict, legs, robot, X0, centre, upper: float, where: str) -> None:
    """Re-prove a leg-type2 certificate: det J (a function of the pose) of the sign opposite the zone's tiles at a
    pose of the zone of size ``upper``, and the segment from the centre to it inside every leg's chain, so
    the postures continue along it to where det J vanishes."""
    pose = _pose(cert.get("pose"), where, "certificate.pose")
    pieces = cert.get("pieces")
    if not isinstance(pieces, int) or isinstance(pieces, bool):
        raise MapError(where, "certificate.pieces", "a whole number")
    kernel = legs["kernel"]
    if not kernel.pose_only:
        raise ZoneError(where, "certificate: a leg-type2 needs det J of the pose alone")
    with precision(legs["precision"]):
        _in_zone(legs, pose, X0, centre, upper, where)
        if cert.get("det_J_sign") != -legs["sign"] or kernel.point_det_sign(pose) != -legs["sign"]:
            raise ZoneError(where, f"certificate: det J at {list(pose)} not proven of the sign opposite the zone's")
        if not kernel.segment_in_covers(legs["chains"], centre, pose, pieces):
            raise ZoneError(where, "certificate: the segment from the centre is not inside every leg's cover")


def read_zone_file(path) -> dict:
    """A zone file's JSON (MapError, one line, if it is not one)."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MapError(path, "(file)", f"a {ZONE_SCHEMA} JSON file ({type(exc).__name__})") from None
    if not isinstance(doc, dict) or doc.get("schema") != ZONE_SCHEMA:
        raise MapError(path, "schema", repr(ZONE_SCHEMA))
    return doc


def check_zone_file(path, executor=None) -> dict:
    """Read a zone file, verify its map, and check the zone; raise MapError (bad file) or VerifyError."""
    path = Path(path)
    doc = read_zone_file(path)
    ref = doc.get("map")
    if not isinstance(ref, dict) or not isinstance(ref.get("path"), str) or not isinstance(ref.get("sha256"), str):
        raise MapError(path, "map", '{"path": ..., "sha256": ...}')
    map_path = (path.parent / ref["path"]) if not Path(ref["path"]).is_absolute() else Path(ref["path"])
    if not map_path.is_file():
        raise MapError(path, "map.path", f"the zone's map file ({map_path} does not exist)")
    if file_sha256(map_path) != ref["sha256"]:
        raise VerifyError(f"{path}: map", f"{map_path} is not the map the zone was proven on (sha256 differs)")
    m = load_map(map_path)
    report = verify_document(m, executor)
    zone = check_zone(doc, m, f"{path}")
    return {**report, "zone": doc["kind"], **zone, "zone_map": str(map_path)}
