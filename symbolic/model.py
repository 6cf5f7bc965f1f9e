"""The kinematic model of the nine designs, in SymPy: one source of truth.

For each design this module builds, from kinematics.md's table,

* the closure ``g(x, y, phi, k; leg parameters)`` whose zero set is the leg's
  constraint (the passive joints eliminated),
* the row of ``J`` and the entry of ``K`` **by differentiation**:
  ``J_i = c * dg/d(x, y, phi)`` and ``k_i = -c * dg/dk`` with the design's
  constant factor ``c`` (1/2 for the two quadratic closures and RFR, 1 for
  the six linear ones),
* the named vectors of the paper (``u_i``, ``v_i``, ``n_i``, ``Q1``, the
  joint point ``C_i``, the stroke ``s_i``) that the derived forms are
  compared with, and
* the paper's own closed forms (Eqs. 10-74), written with the paper's
  ``E_i`` matrix (Eq. 3), used **only** by the tests that prove the derived
  forms equal them.  Evaluators never see ``E_i``: it divides by
  ``1 - cos(l k)``.

The link uses the sinc family of ``symbolic.special`` so that every
expression is analytic, and evaluable, through ``k = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import sympy as sp

from .designs import DESIGNS, Design
from .special import F

__all__ = ["POSE", "K", "W", "LegModel", "leg_model", "rot", "E", "link_tip", "link_tip_dk", "paper_u1", "paper_Ei"]

x, y, phi = sp.symbols("x y phi", real=True)
k = sp.Symbol("k", real=True)
POSE = (x, y, phi)
K = k
W = sp.symbols("w1 w2", real=True)   # a leg's own coordinates (one or two of them)

E = sp.Matrix([[0, -1], [1, 0]])


def rot(t) -> sp.Matrix:
    return sp.Matrix([[sp.cos(t), -sp.sin(t)], [sp.sin(t), sp.cos(t)]])


def normal(t) -> sp.Matrix:
    """E (cos t, sin t): the unit normal of an axis at angle t (so R(s) normal(t) = normal(t + s))."""
    return sp.Matrix([-sp.sin(t), sp.cos(t)])


def link_tip(l, kk) -> sp.Matrix:
    """u1(k) of Eq. 1 in sinc form: l * [(lk/2) sinc(lk/2)^2, sinc(lk)]."""
    half = l * kk / 2
    return l * sp.Matrix([half * F(1, half) ** 2, F(1, l * kk)])


def link_tip_dk(l, kk) -> sp.Matrix:
    """du1/dk directly (kinematics.md): the paper's E_i u1 without E_i."""
    return link_tip(l, kk).diff(kk)


def paper_u1(l, kk) -> sp.Matrix:
    """Eq. 1 literally; tests only (singular at k = 0)."""
    return sp.Matrix([(1 - sp.cos(l * kk)) / kk, sp.sin(l * kk) / kk])


def paper_Ei(l, kk) -> sp.Matrix:
    """Eq. 3 literally; tests only (singular where cos(l k) = 1)."""
    return sp.Matrix([[-1 / kk, l], [l * sp.cos(l * kk) / (1 - sp.cos(l * kk)), -1 / kk]])


def _dot(a: sp.Matrix, b: sp.Matrix):
    return (a.T * b)[0, 0]


@dataclass
class LegModel:
    """One leg of one design: closure, derived row and entry, named vectors."""

    design: Design
    params: tuple[sp.Symbol, ...]
    closure: sp.Expr
    factor: sp.Rational
    vectors: dict[str, sp.Matrix] = field(default_factory=dict)
    stroke: sp.Expr | None = None
    paper_row: tuple[sp.Expr, sp.Expr, sp.Expr] | None = None
    paper_entry: sp.Expr | None = None  # with the paper's u1 and E_i: tests only
    # The leg sees the pose only through its own coordinates w(pose) (one or two): the closure is
    # g(pose, k) = leg_closure(w(pose), k) identically, so a leg's postures over a box of poses are
    # those over the box of w its image fills, proven once for every pose box with that image.
    leg_coordinates: tuple[sp.Expr, ...] = ()
    leg_closure: sp.Expr | None = None      # in the symbols W[:len(leg_coordinates)] and k

    @property
    def leg_symbols(self) -> tuple[sp.Symbol, ...]:
        return W[:len(self.leg_coordinates)]

    @property
    def leg_parameters(self) -> tuple[sp.Symbol, ...]:
        """The parameters the closure in leg coordinates depends on (the rest only place w)."""
        free = self.leg_closure.free_symbols
        return tuple(p for p in self.params if p in free)

    @property
    def variables(self) -> tuple[sp.Symbol, ...]:
        return (x, y, phi, k)

    @property
    def gradient(self) -> tuple[sp.Expr, ...]:
        """dg/d(x, y, phi, k)."""
        return tuple(sp.diff(self.closure, v) for v in self.variables)

    @property
    def hessian(self) -> tuple[sp.Expr, ...]:
        """Second derivatives of g, upper triangle of (x, y, phi, k) row by row (10 entries)."""
        vs = self.variables
        return tuple(sp.diff(self.closure, vs[i], vs[j]) for i in range(4) for j in range(i, 4))

    @property
    def row(self) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
        """The row of J, derived: c * dg/d(x, y, phi)."""
        return tuple(self.factor * sp.diff(self.closure, v) for v in POSE)

    @property
    def entry(self) -> sp.Expr:
        """The diagonal entry k_i of K, derived: -c * dg/dk."""
        return -self.factor * sp.diff(self.closure, k)


def _symbols_for(d: Design) -> dict[str, sp.Symbol]:
    positive = {"l", "L"}
    return {name: sp.Symbol(name, real=True, positive=name in positive) for name in d.parameters}


@lru_cache(maxsize=None)
def leg_model(word: str) -> LegModel:
    """The SymPy model of one leg of design ``word`` ('RFR', ..., 'FPR')."""
    d = DESIGNS[word]
    s = _symbols_for(d)
    a = sp.Matrix([s["ax"], s["ay"]])
    b = sp.Matrix([s["bx"], s["by"]])
    l = s["l"]
    Q = rot(phi)
    p = sp.Matrix([x, y])
    B = p + Q * b
    u1 = link_tip(l, k)
    u1_paper = paper_u1(l, k)
    Eu1_paper = paper_Ei(l, k) * u1_paper
    params = tuple(s[name] for name in d.parameters)

    if word == "RFR":
        u = B - a                       # Eq. 11: from A to B
        rho = l * F(1, l * k / 2)       # 2 sin(lk/2)/k in sinc form
        g = _dot(u, u) - rho**2
        rho_p = 2 / k * sp.sin(l * k / 2)
        alpha_p = l / k * sp.cos(l * k / 2) - rho_p / k
        return LegModel(d, params, g, sp.Rational(1, 2), {"u": u, "B": B},
                        paper_row=(u[0], u[1], _dot(u, E * Q * b)),
                        paper_entry=rho_p * alpha_p,
                        leg_coordinates=(_dot(u, u),),                 # |B - a|^2: the chord's square
                        leg_closure=W[0] - rho**2)

    psi = s["psi"]
    # Q1 = Q R(psi) on the platform is R(phi + psi): one angle, so its sines are of one argument (an
    # enclosure over a box is tighter than that of the products of those of phi and psi)
    link_angle = psi if d.link_frame == "base" else phi + psi
    Q1 = rot(link_angle)

    if word in ("FRR", "RRF"):
        L = s["L"]
        if word == "FRR":
            u, u_p = Q1 * u1, Q1 * u1_paper
            C = a + u
            v = B - a - u
            g = _dot(v, v) - L**2
            v_p = B - a - u_p
            row_p = (v_p[0], v_p[1], _dot(v_p, E * Q * b))          # Eq. 15
            entry_p = _dot(v_p, Q1 * Eu1_paper)                      # Eq. 18
        else:
            u, u_p = -Q1 * u1, -Q1 * u1_paper
            C = B - u
            v = B - a - u
            g = _dot(v, v) - L**2
            v_p = B - a - u_p
            row_p = (v_p[0], v_p[1], _dot(v_p, E * (Q * b - u_p)))  # Eq. 25
            entry_p = -_dot(v_p, Q1 * Eu1_paper)                     # Eq. 26
        # |B - a -+ Q1 u1| = |Q1^T (B - a) -+ u1|: in the link frame the rigid link's base is w
        w = Q1.T * (B - a)
        wv = sp.Matrix(W[:2])
        gw = _dot(wv - u1, wv - u1) if word == "FRR" else _dot(wv + u1, wv + u1)
        return LegModel(d, params, g, sp.Rational(1, 2),
                        {"u": u, "v": v, "C": C, "B": B, "Q1": Q1},
                        paper_row=row_p, paper_entry=entry_p,
                        leg_coordinates=tuple(w), leg_closure=gw - L**2)

    sigma = s["sigma"]                                # the prismatic axis's angle in its body
    if d.prismatic == "platform":                     # RFP, FRP: axis Q d0
        axis_angle = phi + sigma
    elif d.prismatic == "base":                       # PFR, PRF: axis d fixed
        axis_angle = sigma
    else:                                             # RPF, FPR: axis d2 in the link-end frame, Q1 R(-l k) d2
        axis_angle = link_angle - l * k + sigma
    dvec = sp.Matrix([sp.cos(axis_angle), sp.sin(axis_angle)])
    n = normal(axis_angle)                            # E dvec

    if word in ("RFP", "RPF", "PRF"):
        u, u_p = -Q1 * u1, -Q1 * u1_paper
    else:                                             # PFR, FRP, FPR
        u, u_p = Q1 * u1, Q1 * u1_paper
    v = B - a - u
    v_p = B - a - u_p
    # C joins the link to the rest of the leg: at the link's base end for
    # RFP (its frame sits on the slider), at its tip for FRP and FPR, and on
    # the slider or link end next to B for PFR, PRF and RPF.
    C = a + u if word in ("RFP", "FRP", "FPR") else B - u
    g = _dot(n, v)

    if word == "RFP":
        row_p = (n[0], n[1], _dot(n, E * (a - p)))                   # Eq. 34
        entry_p = -_dot(n, Q1 * Eu1_paper)                           # Eq. 35
    elif word == "PFR":
        row_p = (n[0], n[1], _dot(n, E * Q * b))                     # Eq. 40
        entry_p = _dot(n, Q1 * Eu1_paper)                            # Eq. 41
    elif word == "PRF":
        row_p = (n[0], n[1], _dot(n, E * (Q * b - u_p)))             # Eq. 44
        entry_p = -_dot(n, Q1 * Eu1_paper)                           # Eq. 45
    elif word == "FRP":
        row_p = (n[0], n[1], _dot(n, E * (Q * b - v_p)))             # Eq. 49
        entry_p = _dot(n, Q1 * Eu1_paper)                            # Eq. 50
    elif word == "RPF":
        row_p = (n[0], n[1], _dot(n, E * (a - p)))                   # Eq. 65
        entry_p = -_dot(n, Q1 * Eu1_paper + l * E * v_p)             # Eq. 64
    else:  # FPR
        row_p = (n[0], n[1], _dot(n, E * Q * b))                     # Eq. 74
        entry_p = _dot(n, Q1 * Eu1_paper - l * E * v_p)              # Eq. 73

    w, gw = _prismatic_leg_coordinates(word, B - a, Q1, sigma, psi, u1, l)
    return LegModel(d, params, g, sp.Integer(1),
                    {"u": u, "v": v, "n": n, "d": dvec, "C": C, "B": B, "Q1": Q1},
                    stroke=_dot(dvec, v), paper_row=row_p, paper_entry=entry_p,
                    leg_coordinates=w, leg_closure=gw)


def _prismatic_leg_coordinates(word, v, Q1, sigma, psi, u1, l):
    """(w(pose), closure in w) of the six designs with a prismatic joint.

    ``v = B - a``; the axis normal in the body that carries the axis is ``normal(sigma)``, and a rotation
    of it by t is ``normal(sigma + t)``: one angle, so that each sine and cosine of the closure is of one
    argument, not products of those of sigma and the rotation (the same function; an enclosure over a
    box of w or k is tighter by the products' dependency, and two of the sines are not evaluated).
    """
    w1, w2 = W
    if word == "RFP":      # (Q n0)^T (v + Q R(psi) u1) = (R(phi) n0)^T v + (R(-psi) n0)^T u1
        return (_dot(normal(sigma + phi), v),), w1 + _dot(normal(sigma - psi), u1)
    if word == "PFR":      # n^T (v - R(psi) u1)
        return (_dot(normal(sigma), v),), w1 - _dot(normal(sigma - psi), u1)
    if word == "PRF":      # n^T (v + Q R(psi) u1): the offset along n, and phi
        return (_dot(normal(sigma), v), phi), w1 + _dot(normal(sigma - w2 - psi), u1)
    if word == "FRP":      # (Q n0)^T (v - R(psi) u1) = (R(phi) n0)^T v - (R(phi - psi) n0)^T u1
        return (_dot(normal(sigma + phi), v), phi), w1 - _dot(normal(sigma + w2 - psi), u1)
    # RPF, FPR: n = Q1 R(-l k) n2, so n^T (v -+ Q1 u1) = (R(-l k) n2)^T (Q1^T v -+ u1)
    wv = sp.Matrix(W[:2])
    inner = wv + u1 if word == "RPF" else wv - u1
    return tuple(Q1.T * v), _dot(normal(sigma - l * k), inner)
