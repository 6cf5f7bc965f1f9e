"""The twelve legs of one continuum link and two passive joints, and the nine designs.

A leg is a word over {R, P, F} with exactly one F (the actuated
constant-curvature link) and two passive joints, read from base to platform
(paper, Table 2).  Three of the twelve words carry two prismatic joints; a
symmetric 3-DOF robot built from them cannot control the platform's
translation (paper Sec. 2.2, after Bonev et al. 2003), so they are rejected.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["LegWord", "leg_words", "DESIGNS", "Design", "design", "normalize_design_name"]


@dataclass(frozen=True)
class LegWord:
    word: str
    rejected_because: str | None

    @property
    def design_name(self) -> str:
        return f"3-{self.word}"


_TWO_PRISMATIC = (
    "two passive prismatic joints: the platform's translation is uncontrollable "
    "(paper Table 2, after Bonev et al. 2003)"
)


def leg_words() -> list[LegWord]:
    """All words with one F and two passive joints, in the paper's Table 2 order."""
    words = sorted({"".join(p) for f_pos in range(3) for p in _words_with_f_at(f_pos)}, key=_table_order)
    return [LegWord(w, _TWO_PRISMATIC if w.count("P") == 2 else None) for w in words]


def _words_with_f_at(f_pos: int):
    for passive in ("RR", "RP", "PR", "PP"):
        letters = list(passive)
        letters.insert(f_pos, "F")
        yield tuple(letters)


_TABLE_ORDER = ["RFR", "RRF", "RFP", "RPF", "PFR", "PRF", "PFP", "PPF", "FRR", "FRP", "FPR", "FPP"]


def _table_order(word: str) -> int:
    return _TABLE_ORDER.index(word)


@dataclass(frozen=True)
class Design:
    """What a design's legs are made of, as kinematics.md's table states it."""

    word: str                # "RFR"
    chain: str               # base to platform, in words
    link_frame: str          # "free", "base" (Q1 = R(psi)) or "platform" (Q1 = Q R(psi))
    prismatic: str | None    # None, "base", "platform" or "link-end"
    has_rigid_length: bool   # FRR, RRF: a rigid link of fixed length L
    closure_text: str        # the closure g = 0 of kinematics.md, as text
    paper_equations: str     # where the paper gives J and K

    @property
    def name(self) -> str:
        return f"3-{self.word}"

    @property
    def parameters(self) -> tuple[str, ...]:
        """Per-leg parameter names, in the order the generated evaluators take them."""
        names = ["ax", "ay", "bx", "by", "l"]
        if self.link_frame != "free":
            names.append("psi")
        if self.has_rigid_length:
            names.append("L")
        if self.prismatic is not None:
            names.append("sigma")
        return tuple(names)


DESIGNS: dict[str, Design] = {
    d.word: d
    for d in [
        Design("RFR", "R at a, continuum link, R at B", "free", None, False,
               "|B - a|^2 - rho(k)^2,  rho = 2 sin(l k / 2) / k", "Eqs. 10-14"),
        Design("RRF", "R at a, rigid link L, R at C = B + Q1 u1, link fixed to the platform at B",
               "platform", None, True, "|B + Q1 u1 - a|^2 - L^2", "Eqs. 25-26"),
        Design("RFP", "R at a, continuum link, P fixed to the platform (axis Q d0)",
               "platform", "platform", False, "(Q n0)^T (B - a + Q1 u1)", "Eqs. 34-35"),
        Design("RPF", "R at a, P fixed to the link end C = B + Q1 u1, link fixed to the platform at B",
               "platform", "link-end", False, "n^T (B + Q1 u1 - a),  n = Q1 R(-l k) n2", "Eqs. 62-65"),
        Design("PFR", "P on the base through a (axis d), continuum link on the slider, R at B",
               "base", "base", False, "n^T (B - a - Q1 u1)", "Eqs. 40-41"),
        Design("PRF", "P on the base through a (axis d), R at C = B + Q1 u1, link fixed to the platform at B",
               "platform", "base", False, "n^T (B + Q1 u1 - a)", "Eqs. 44-45"),
        Design("FRR", "link fixed at a, R at C = a + Q1 u1, rigid link L, R at B",
               "base", None, True, "|B - a - Q1 u1|^2 - L^2", "Eqs. 15-18"),
        Design("FRP", "link fixed at a, R at C = a + Q1 u1, P fixed to the platform (axis Q d0)",
               "base", "platform", False, "(Q n0)^T (B - a - Q1 u1)", "Eqs. 49-50"),
        Design("FPR", "link fixed at a, P fixed to the link tip C = a + Q1 u1, R at B",
               "base", "link-end", False, "n^T (B - a - Q1 u1),  n = Q1 R(-l k) n2", "Eqs. 73-74"),
    ]
}


def normalize_design_name(name: str) -> str:
    """'3-RFR', 'rfr' -> 'RFR'; raises KeyError for anything else."""
    word = name.strip().upper()
    if word.startswith("3-"):
        word = word[2:]
    if word not in DESIGNS:
        raise KeyError(name)
    return word


def design(name: str) -> Design:
    return DESIGNS[normalize_design_name(name)]


# Sanity at import: the nine designs are exactly the accepted words.
assert sorted(DESIGNS) == sorted(w.word for w in leg_words() if w.rejected_because is None)
