"""Point queries on a region map: which leaf holds a pose, what it says, and whether home reaches it.

The answer is read from the map in memory (``regions.mapfile.load_map``)
and its home aspect (``regions.aspect.home_aspect``).  A pose on a face
shared by several leaves belongs to each of their closed boxes; it is in
the home aspect if any of them is (the aspect is a union of closed boxes).

Exit statuses of ``pcr-certify query`` (``EXIT_STATUS``), for scripts:

* 0: the pose is in the home aspect: proven regular in the home working
  mode, and reached from home without crossing a singularity or a limit;
* 3: the pose is not in the home aspect, and the map proves why (a
  singularity, a limit, another working mode's region, no home aspect);
* 4: the map cannot tell: the leaf holding the pose is undecided (where it
  borders the home aspect: undecided for the home mode) at the run's eps,
  or the map has no home aspect and that leaf is undecided;
* 2: a usage error (bad map, pose outside X0), as for every command.
"""

from __future__ import annotations

from dataclasses import dataclass

from pcr_certify.certify.data import CellKind, Leaf, Status

from .summary import pose_text

__all__ = ["IN_ASPECT", "OUTSIDE", "UNDECIDED", "EXIT_STATUS", "Answer", "leaves_at", "answer", "answer_json",
           "describe", "leaf_json"]

IN_ASPECT, OUTSIDE, UNDECIDED = 0, 3, 4
EXIT_STATUS = {IN_ASPECT: "in the home aspect", OUTSIDE: "not in the home aspect",
               UNDECIDED: "undecided: the map cannot tell at its eps"}


def leaves_at(leaves: list[Leaf], pose) -> list[int]:
    """Indices of the leaves whose closed box holds the pose, in map order."""
    return [n for n, lf in enumerate(leaves) if lf.box.contains(pose)]


@dataclass
class Answer:
    pose: tuple[float, float, float]
    index: int                              # the leaf described (an aspect leaf if any holds the pose)
    leaf: Leaf
    status: int                             # IN_ASPECT, OUTSIDE or UNDECIDED
    home_mode: tuple | None                 # the home mode's posture labels in this leaf (in the aspect)
    home_sign: int | None                   # det J's sign in the home aspect
    reason: str                             # why, in words
    map_path: str = ""


def _undecided(leaf: Leaf) -> bool:
    return any(m.status == Status.UNDECIDED for m in leaf.modes) or \
        any(c.kind == CellKind.UNRESOLVED for leg in leaf.legs for c in leg)


def answer(m, pose, aspect) -> Answer | None:
    """What the map ``m`` says at ``pose``, given its home aspect (None: it has none); None outside X0."""
    pose = tuple(float(v) for v in pose)
    holding = leaves_at(m.leaves, pose)
    if not holding:
        return None
    members = aspect.leaves if aspect is not None else {}
    inside = [n for n in holding if n in members]
    if inside:
        n = inside[0]
        return Answer(pose, n, m.leaves[n], IN_ASPECT, members[n], aspect.sign,
                      "proven regular in the home mode and face-connected to home", m.path)
    n = holding[0]
    leaf = m.leaves[n]
    if aspect is None:
        if _undecided(leaf):
            return Answer(pose, n, leaf, UNDECIDED, None, None, "the map has no home aspect (home is not proven "
                          "regular in its mode) and the leaf holding the pose is undecided", m.path)
        return Answer(pose, n, leaf, OUTSIDE, None, None,
                      "the map has no home aspect (home is not proven regular in its mode)", m.path)
    walls = {b: status for b, _, status in aspect.boundary}
    bordering = [b for b in holding if b in walls]
    if bordering:
        n = bordering[0]
        leaf, status = m.leaves[n], walls[bordering[0]]
        if status == Status.UNDECIDED:
            return Answer(pose, n, leaf, UNDECIDED, None, aspect.sign,
                          "the leaf borders the home aspect and is undecided for the home mode", m.path)
        return Answer(pose, n, leaf, OUTSIDE, None, aspect.sign,
                      f"the leaf borders the home aspect; for the home mode it is {_WALL_WORDS.get(status, status)}",
                      m.path)
    if _undecided(leaf):
        return Answer(pose, n, leaf, UNDECIDED, None, aspect.sign,
                      "the leaf is not joined to the home aspect and part of it is undecided", m.path)
    return Answer(pose, n, leaf, OUTSIDE, None, aspect.sign,
                  "the leaf is not face-connected to the home aspect in the home mode", m.path)


_WALL_WORDS = {"type1": "a type I singularity (a leg posture folds)", "type2": "a type II singularity (det J = 0)",
               "limit": "a curvature or stroke limit", "unreachable": "unreachable",
               "discontinued": "a posture not proven to continue from the aspect"}


def _cell_json(c, index):
    out = {"kappa": [c.lo, c.hi], "kind": str(c.kind), "sign": c.sign, "index": index,
           "hull": None if c.tight is None else list(c.tight),
           "witness": None if c.witness is None else [{"pose": list(w.pose), "roots": w.count} for w in c.witness]}
    return out


def leaf_json(leaf: Leaf) -> dict:
    """A leaf with named fields (the README's field table of ``query --json``)."""
    legs = []
    for leg in leaf.legs:
        j, cells = 0, []
        for c in leg:
            cells.append(_cell_json(c, None if c.kind == CellKind.FREE else j))
            j += c.kind != CellKind.FREE
        legs.append(cells)
    return {"path": leaf.box.path, "box": [[lo, hi] for lo, hi in zip(leaf.box.lo, leaf.box.hi)],
            "precision": leaf.precision, "legs": legs,
            "modes": [{"postures": None if md.postures is None else list(md.postures), "status": str(md.status),
                       "det_J_sign": md.sign if md.status == Status.REGULAR else None,
                       "witness": None if md.witness is None else [{"pose": list(p), "det_J_sign": s}
                                                                   for p, s in md.witness]}
                      for md in leaf.modes]}


def answer_json(a: Answer) -> dict:
    return {"map": a.map_path, "pose": list(a.pose), "exit_status": a.status, "verdict": EXIT_STATUS[a.status],
            "in_home_aspect": a.status == IN_ASPECT, "reason": a.reason,
            "home_mode": None if a.home_mode is None else list(a.home_mode), "home_det_J_sign": a.home_sign,
            "leaf_index": a.index, **leaf_json(a.leaf)}


def describe(a: Answer) -> str:
    """The answer in words: the pose, the verdict, then the leaf."""
    leaf = a.leaf
    verdict = EXIT_STATUS[a.status]
    if a.status == IN_ASPECT and a.home_mode is not None:
        verdict += f" (home mode = postures {list(a.home_mode)} in this leaf"
        verdict += f", det J {'+' if a.home_sign > 0 else '-'})" if a.home_sign else ")"
    lines = [f"pose {pose_text(a.pose)}", f"  {verdict}: {a.reason}",
             f"leaf {leaf.box.path or '(root)'!r} (#{a.index}): x [{leaf.box.lo[0]!r}, {leaf.box.hi[0]!r}] m, "
             f"y [{leaf.box.lo[1]!r}, {leaf.box.hi[1]!r}] m, phi [{leaf.box.lo[2]!r}, {leaf.box.hi[2]!r}] rad"]
    for i, leg in enumerate(leaf.legs, start=1):
        opens = [c for c in leg if c.kind != CellKind.FREE]
        text = ", ".join(f"[{j}] {c.kind} kappa in [{c.lo:.6g}, {c.hi:.6g}] 1/m" for j, c in enumerate(opens))
        lines.append(f"  leg {i}: {text or 'no posture (it closes nowhere in this leaf)'}")
    if not leaf.modes:
        lines.append("  no working mode: some leg closes nowhere in this box")
    for md in leaf.modes:
        extra = f" (det J {'+' if md.sign > 0 else '-' if md.sign < 0 else '?'})" if md.status == Status.REGULAR else ""
        label = "every mode (det J ignores the postures)" if md.postures is None else f"mode {list(md.postures)}"
        home = "  <- home" if a.home_mode is not None and md.postures == a.home_mode else ""
        lines.append(f"  {label}: {md.status}{extra}{home}")
    return "\n".join(lines)
