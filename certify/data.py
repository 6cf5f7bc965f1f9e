"""The plain data every layer shares: statuses, cell kinds, cells, modes, leaves, run settings.

Nothing here computes or proves anything; the engine (``certify``), the map
format, the checker, the analyses, the pictures and the report all speak
this one vocabulary, so a status is spelled once (``Status.REGULAR``), not
as a string in ten modules.  Both enumerations are ``StrEnum``: a member
is its own name in JSON and compares equal to it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from enum import StrEnum

from .box import SPLIT_RATIO, Box

SCOPES = ("all", "home")   # what a map resolves to eps: every working mode, or the home aspect's edge

__all__ = ["SCOPES", "Status", "CellKind", "STATUSES", "FINAL", "SEVERITY", "KINDS", "LegBox", "RootCount", "Cell", "Piece",
           "SignProof", "PointProof", "StrokeProof", "ModeResult", "Leaf", "Settings", "RunStats", "open_cells",
           "same_root", "NO_MODE", "Join", "LegDisc", "LegFold", "LegSegment"]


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
class LegBox:
    """A box of one leg's own coordinates w (one or two of them: ``pcr_certify.symbolic`` says which).

    A leg sees the pose only through w(pose), so what is proven of its
    curvature cells over a leg box holds for every pose box whose image lies
    inside it: one proof serves many pose boxes.  With three coordinates it is a
    box of poses, the pose frame's (``pcr_certify.symbolic.frames``).
    """

    lo: tuple[float, ...]
    hi: tuple[float, ...]


@dataclass(frozen=True)
class RootCount:
    """The roots of one leg in a curvature cell at one exact pose, counted with their proof.

    ``cuts`` split the cell into pieces, each proven at that pose either root-free (g of one sign)
    or holding exactly one root (dg/dk of one sign, g of opposite signs at its ends).
    """

    pose: tuple[float, float, float]
    count: int
    cuts: tuple[float, ...] = ()


@dataclass(frozen=True)
class Cell:
    """One piece of a leg's curvature range over a box, with what was proven of it.

    ``over`` is the leg box over which ``kind`` is proven (``free``: g of sign ``sign``;
    ``posture``: dg/dk of sign ``sign`` and g of opposite signs at the ends, ``tight`` a
    sub-interval whose ends have those signs too; ``fold``: g of strict sign at the ends;
    ``limit``: at an end of the curvature range, g of strict sign at the inner end, and dg/dk of
    sign ``sign`` where that is not 0), so the claim holds for every pose whose w lies in it.  A leg box of three coordinates is
    a box of poses (``symbolic.frames``): the claim is proven over those poses themselves, in the pose
    frame (where the smallest leg box holding a box's image crosses a fold the image avoids).  A ``fold`` or ``limit`` cell
    also carries two ``RootCount`` witnesses at poses of its leaf.  Where dg/dk's sign was proven
    on pieces of the cell (a run of monotone pieces with one sign is monotone as a whole), ``cuts``
    are the pieces' inner ends.
    """

    lo: float
    hi: float
    kind: CellKind
    sign: int = 0                                   # free: of g; posture: of dg/dk; limit: of dg/dk, or 0 (unproven)
    tight: tuple[float, float] | None = None        # posture: a sub-interval holding the root
    witness: tuple | None = None                    # fold/limit: (RootCount, RootCount) at poses of the leaf
    over: LegBox | None = None                      # where it is proven (None: a legacy leaf's own box)
    cuts: tuple[float, ...] = ()                    # dg/dk's sign proven piece by piece between these

    def __hash__(self) -> int:
        # hashed by value, once: cells key the engine's memos and proofs (millions of lookups a map; dataclass
        # hashes, mostly cells' with their leg boxes and witnesses, were 5.4 % of 3-FPR's whole map at eps 1/32)
        try:
            return self._hash
        except AttributeError:
            got = hash(tuple(getattr(self, f.name) for f in fields(self)))     # the dataclass's own hash
            object.__setattr__(self, "_hash", got)
            return got

    def __getstate__(self) -> dict:
        # the remembered hash is this process's (str hashes are salted per process): not sent with the cell
        return {k: v for k, v in self.__dict__.items() if k != "_hash"}

    @property
    def key(self) -> tuple[float, float]:
        return (self.lo, self.hi)

    @property
    def proven(self) -> bool:
        """Final over the box: no smaller box can say more of it."""
        return self.kind in (CellKind.FREE, CellKind.POSTURE)

    def holds(self, k: float) -> bool:
        """k lies in the closed cell."""
        return self.lo <= k <= self.hi

    def overlaps(self, other: "Cell") -> bool:
        """The open intervals of the two cells meet."""
        return max(self.lo, other.lo) < min(self.hi, other.hi)


def end_sign(cell: Cell, side: str) -> int:
    """The proven sign of g at one end (``"lo"`` or ``"hi"``) of a proven cell, over its whole leg box (0 if
    none): a free cell's sign; across a posture's root g runs from -s to +s."""
    if cell.kind == CellKind.FREE:
        return cell.sign
    if cell.kind == CellKind.POSTURE:
        return cell.sign if side == "hi" else -cell.sign
    return 0


def open_cells(leg: list[Cell]) -> list[Cell]:
    """The cells a mode can pick: all but the root-free ones, in increasing k."""
    return [c for c in leg if c.kind != CellKind.FREE]


def same_root(a: Cell, b: Cell) -> bool:
    """Two posture cells, both proven over a set of poses, hold the same root at each of them.

    Over those poses dg/dk has the sign s on a and on b; if the open intervals overlap, their
    union is an interval on which g is strictly monotone, so it has one root there at most, and
    each cell holds one: the same.  (Disjoint cells hold different roots.)
    """
    return a.kind == CellKind.POSTURE and b.kind == CellKind.POSTURE and a.sign == b.sign and a.overlaps(b)


@dataclass(frozen=True)
class Piece:
    """One box of a cover: a bisection path below the claim's box, each root's hull on it, and at its centre.

    ``hulls[i]`` holds leg i's root at every pose of the piece, ``roots[i]`` at the piece's centre
    (both with ends of opposite proven signs there); k-dependent designs only.
    """

    path: str = ""
    hulls: tuple[tuple[float, float], ...] | None = None
    roots: tuple[tuple[float, float], ...] | None = None


@dataclass(frozen=True)
class SignProof:
    """det J proven of one sign over a box along three postures: the certificate of ``regular``.

    ``path`` is the box's bisection path (a leaf's, or an ancestor's: a claim over a box holds over
    its sub-boxes), ``cells`` the three posture cells (None when det J ignores the postures), and
    ``pieces`` a cover of the box on each of which the sign was proven, with the hull of every
    root over the piece.  ``precision`` is the Arb precision the engine proved it at.
    """

    path: str
    cells: tuple[Cell, Cell, Cell] | None
    sign: int
    pieces: tuple[Piece, ...] = (Piece(),)
    precision: int = 53
    form: str = ""          # det J ignores the postures: "expanded" when monotonicity needs the finer gradient


@dataclass(frozen=True)
class PointProof:
    """det J proven of sign ``sign`` at one exact pose, on roots enclosed in ``roots`` (one per leg)."""

    pose: tuple[float, float, float]
    sign: int
    roots: tuple[tuple[float, float], ...] | None = None    # k-dependent designs


@dataclass(frozen=True)
class StrokeProof:
    """Leg ``leg``'s stroke proven outside its limits over the leaf box on its posture's root, which the
    interval ``hull`` (inside the posture cell) holds at every pose of the box: the certificate of
    ``unreachable`` where the cell's own hull, over its leg box, is too wide to prove it."""

    leg: int
    hull: tuple[float, float]


@dataclass
class ModeResult:
    postures: tuple[int, int, int] | None   # 0-based, into each leg's open cells of the leaf; None: every mode
    status: Status
    sign: int = 0                           # regular: the sign of det J
    witness: tuple | None = None            # type2: ((pose, +1), (pose, -1))
    # regular / type2 / unreachable: the certificate (an unreachable mode proven on its cells' hulls has none)
    proof: SignProof | tuple[PointProof, PointProof] | StrokeProof | None = None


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
    scope: str = "all"            # "all": every mode is resolved to eps; "home": the home aspect's edge only

    def as_json(self) -> dict:
        return {"eps": list(self.eps), "precision": self.precision, "split_ratio": SPLIT_RATIO,
                "postures": None if self.postures is None else sorted(list(p) for p in self.postures),
                "max_boxes": self.max_boxes, "time_limit": self.time_limit, "type2_only": self.type2_only,
                "escalate": self.escalate, "scope": self.scope}


@dataclass
class RunStats:
    boxes: int = 0
    leaves: int = 0
    seconds: float = 0.0
    stopped_early: str | None = None
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Join:
    """Link ``a``'s root at the leg point ``at`` (inside both links' leg boxes) lies in ``root``, inside both cells.

    Each cell has one root over its leg box and never at its ends, so on the (connected) meet of the two
    leg boxes the two roots are then one: a join at one point joins them wherever they meet
    (``Kernel.cover_holds``).  ``b = -1``: the fold cell of a ``LegFold`` (its entries).
    """

    a: int
    b: int
    at: tuple[float, ...]
    root: tuple[float, float]


@dataclass(frozen=True)
class LegDisc:
    """The zone of size ``radius`` is regular in the followed mode: a cover per leg, det J's sign per tile."""

    radius: float
    chains: tuple[tuple[Cell, ...], ...]           # per leg, the cover's links: posture cells over leg boxes
    joins: tuple[tuple[Join, ...], ...]            # per leg, a join for every two links whose leg boxes meet
    half: float                                    # the tiled square: centre +- half in x and y
    tiles: tuple[tuple, ...]                       # (path, det J's sign (0: the tile misses the disc), hulls)
    precision: int
    kind: str = "disc"                             # or "box": the zone centre +- radius * ratios, tiled as an octree
    ratios: tuple | None = None
    home_roots: tuple = ()                         # per leg, an interval holding the cover's root at the centre


@dataclass(frozen=True)
class LegFold:
    """The zone of size ``radius`` holds a singular pose of the followed mode (``certify.legzone``)."""

    radius: float
    leg: int
    fold: Cell                                     # over a leg box at the cover's edge: g signed at both ends
    entries: tuple[Join, ...]                      # each link of the leg's cover meeting that box: its root
                                                   # at a point of the meet, inside ``fold`` (b = -1)
    count: RootCount                               # the witness pose, where the cell holds no root
    pieces: int = 16                               # the segment from the centre to it, cut into boxes: first
                                                   # inside the covers, then the fold leg's inside ``fold``'s box
    approach: tuple = ()                           # floats, for show: the pose on the segment to it where w
                                                   # reaches the cover's edge (the fold lies past it)


@dataclass(frozen=True)
class LegSegment:
    """The zone of size ``radius`` holds a type II singular pose of the followed mode (det J a function of the
    pose): det J proven of the sign opposite the zone's tiles at ``pose``, and the segment from the centre to
    it, cut into ``pieces`` boxes, inside every leg's chain (so the postures continue along it)."""

    radius: float
    pose: tuple[float, float, float]
    sign: int
    pieces: int
