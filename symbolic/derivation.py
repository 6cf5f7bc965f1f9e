"""The derivation of one design, as text a person can check against the paper."""

from __future__ import annotations

import sympy as sp

from .designs import DESIGNS
from .model import leg_model
from .special import F

__all__ = ["derivation_text"]


def _readable(expr) -> str:
    """sinc for F(1, .), F2/F3 for the higher members, trig collected."""
    z = sp.Wild("z")
    expr = expr.replace(F(1, z), sp.Function("sinc")(z))
    expr = expr.replace(F(2, z), sp.Function("F2")(z)).replace(F(3, z), sp.Function("F3")(z))
    return sp.sstr(sp.factor_terms(expr))


def derivation_text(word: str) -> str:
    d = DESIGNS[word]
    m = leg_model(word)
    lines = [
        f"{d.name}: {d.chain}",
        f"leg parameters: {', '.join(d.parameters)}   (pose x, y, phi; curvature k)",
        f"kinematics.md closure: g = {d.closure_text}",
        "",
        "closure (sinc form, analytic through k = 0):",
        f"  g = {_readable(m.closure)}",
        "",
        f"J row = {m.factor} * dg/d(x, y, phi)   (the paper's {d.paper_equations}):",
    ]
    for name, e in zip(("J_i1", "J_i2", "J_i3"), m.row):
        lines.append(f"  {name} = {_readable(e)}")
    lines += [
        "",
        f"K entry k_i = -{m.factor} * dg/dk:",
        f"  k_i = {_readable(m.entry)}",
        "",
        "det J = det [J_1; J_2; J_3], the rows above for legs 1, 2, 3 (each with its own",
        "parameters and curvature k_1, k_2, k_3):",
        "  det J = J_11 (J_22 J_33 - J_23 J_32) - J_12 (J_21 J_33 - J_23 J_31) + J_13 (J_21 J_32 - J_22 J_31)",
        "",
        "sinc(z) = sin(z)/z;  F2(z) = 3 (sin z - z cos z)/z^3;  F3(z) = 15 ((3 - z^2) sin z - 3 z cos z)/z^5;",
        "F(m, z) = 0F1(; m + 1/2; -z^2/4), d/dz F(m, z) = -z/(2m+1) F(m+1, z).",
    ]
    if m.stroke is not None:
        lines += ["", "signed stroke s_i = d^T v_i:", f"  s_i = {_readable(m.stroke)}"]
    return "\n".join(lines)

