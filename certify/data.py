"""The plain data every layer shares: statuses, cell kinds, cells, modes, leaves, run settings.

Nothing here computes or proves anything; the engine (``certify``), the map
format, the checker, the analyses, the pictures and the report all speak
this one vocabulary, so a status is spelled once (``Status.REGULAR``), not
as a string in ten modules.  Both enumerations are ``StrEnum``: a member
is its own name in JSON and compares equal to it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from .box import SPLIT_RATIO, Box

__all__ = ["Status", "CellKind", "STATUSES", "FINAL", "SEVERITY", "KINDS", "Cell", "ModeResult", "Leaf",
           "Settings", "RunStats", "open_cells", "NO_MODE"]


class Status(StrEnum):
    """What a leaf says of one working mode; each but ``UNDECIDED`` an Arb proof over the leaf."""

    REGULAR = "regular"            # postures proven, within limits, det J of one proven sign
    TYPE1 = "type1"                # a posture of the mode proven to fold (k_i = 0) inside
    TYPE2 = "type2"                # det J proven > 0 at one pose and < 0 at another
    LIMIT = "limit"                # a posture proven to cross a curvature or stroke limit inside
    UNREACHABLE = "unreachable"    # a posture proven outside its stroke limits over the whole box
    UNDECIDED = "undecided"        # nothing proven at eps: the honest error bar


class CellKind(StrEnum):
    """What a leg's curvature cell is, over a box of poses."""

    FREE = "free"                  # g excludes 0: no posture
    POSTURE = "posture"            # exactly one root, dg/dk signed: no type I singularity
    FOLD = "fold"                  # a double root (type I singularity) proven inside
    LIMIT = "limit"                # the root proven to enter the curvature range inside
    UNRESOLVED = "unresolved"      # nothing proven


STATUSES = tuple(Status)
KINDS = tuple(CellKind)
FINAL = frozenset({Status.REGULAR, Status.UNREACHABLE})     # nothing left to find in a smaller box
# worst first: a leaf is summarised by the worst status among its modes (pictures and tables alike)
SEVERITY = (Status.UNDECIDED, Status.TYPE2, Status.TYPE1, Status.LIMIT, Status.REGULAR, Status.UNREACHABLE)
NO_MODE = "no working mode"     # a leaf where some leg closes nowhere: no mode to speak of


@dataclass(frozen=True)
class Cell:
    """One piece of a leg's curvature range over a box, with what was proven of it."""

    lo: float
    hi: float
    kind: CellKind
    sign: int = 0                                   # free: of g; posture/limit: of dg/dk on the cell
    tight: tuple[float, float] | None = None        # posture: a sub-interval holding the root
    witness: tuple | None = None                    # fold/limit: ((pose, count), (pose, count))

    @property
    def key(self) -> tuple[float, float]:
        return (self.lo, self.hi)

    @property
    def proven(self) -> bool:
        """Final over the box: no smaller box can say more of it."""
        return self.kind in (CellKind.FREE, CellKind.POSTURE)


def open_cells(leg: list[Cell]) -> list[Cell]:
    """The cells a mode can pick: all but the root-free ones, in increasing k."""
    return [c for c in leg if c.kind != CellKind.FREE]


@dataclass
class ModeResult:
    postures: tuple[int, int, int] | None   # 0-based, into each leg's open cells of the leaf; None: every mode
    status: Status
    sign: int = 0                           # regular: the sign of det J
    witness: tuple | None = None            # type2: ((pose, +1), (pose, -1))


@dataclass
class Leaf:
    box: Box
    legs: list[list[Cell]]                  # each leg's partition of its curvature range ([] when not mapped)
    modes: list[ModeResult]
    precision: int

    @property
    def reachable(self) -> bool:
        return all(any(c.kind != CellKind.FREE for c in leg) for leg in self.legs)


@dataclass(frozen=True)
class Settings:
    eps: tuple[float, float, float]
    precision: int = 53
    postures: frozenset[tuple[int, int, int]] | None = None   # restrict the map to these modes
    max_boxes: int | None = None
    time_limit: float | None = None
    type2_only: bool = False      # pose-only det J designs: map det J's sign alone, no postures
    escalate: bool = True         # retry undecided eps-leaves at twice the precision

    def as_json(self) -> dict:
        return {"eps": list(self.eps), "precision": self.precision, "split_ratio": SPLIT_RATIO,
                "postures": None if self.postures is None else sorted(list(p) for p in self.postures),
                "max_boxes": self.max_boxes, "time_limit": self.time_limit, "type2_only": self.type2_only,
                "escalate": self.escalate}


@dataclass
class RunStats:
    boxes: int = 0
    leaves: int = 0
    seconds: float = 0.0
    stopped_early: str | None = None
    extra: dict = field(default_factory=dict)
