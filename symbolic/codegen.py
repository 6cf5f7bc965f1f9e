"""Generate the evaluators from the SymPy model: one text, two back ends.

Every generated function takes a back end ``m`` as its first argument and
uses only ``m``'s names (``m.sin``, ``m.cos``, ``m.F``, ``m.sqr``,
``m.frac``, ``m.pi``) besides ``+ - * /``.  With ``m = symbolic.numeric.NUMPY``
it evaluates vectorised floats; with ``m = certify.interval.ARB`` it evaluates
python-flint ``arb`` balls, outward rounded.  So the float and the interval
evaluators are the same generated code, and both are the SymPy derivation.

Run ``python -m pcr_certify.symbolic.codegen`` to rewrite ``symbolic/_generated.py``;
a test checks that the committed file is exactly what this produces.
"""

from __future__ import annotations

import sys
from pathlib import Path

import sympy as sp
from sympy.printing.str import StrPrinter

from .designs import DESIGNS
from .model import POSE, K, leg_model

GENERATED = Path(__file__).with_name("_generated.py")


class BackendPrinter(StrPrinter):
    """Prints SymPy expressions as Python over a back end ``m``."""

    def _print_Function(self, expr):
        name = type(expr).__name__
        if name in ("sin", "cos"):
            return f"m.{name}({self._print(expr.args[0])})"
        raise ValueError(f"no back end for {name}")

    def _print_F(self, expr):
        order, arg = expr.args
        return f"m.F({int(order)}, {self._print(arg)})"

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.as_base_exp()
        if exp == 2:
            return f"m.sqr({self._print(base)})"
        if exp.is_Integer and exp > 2:
            return "(" + " * ".join([self.parenthesize(base, 100)] * int(exp)) + ")"
        if exp == -1:
            return f"(1 / {self.parenthesize(base, 100)})"
        raise ValueError(f"no back end for power {expr}")

    def _print_Rational(self, expr):
        return f"m.frac({expr.p}, {expr.q})"

    def _print_Half(self, expr):
        return "m.frac(1, 2)"

    def _print_Pi(self, expr):
        return "m.pi"

    def _print_Integer(self, expr):
        return str(int(expr))

    def _print_Float(self, expr):  # pragma: no cover - the model has no floats
        raise ValueError("the model must be exact: no floats")


def _function_source(name: str, args: list[sp.Symbol], exprs: list[sp.Expr], doc: str) -> str:
    printer = BackendPrinter()
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("t"), optimizations="basic")
    lines = [f"def {name}(m, {', '.join(str(a) for a in args)}):", f'    """{doc}"""']
    for sym, value in replacements:
        lines.append(f"    {sym} = {printer.doprint(value)}")
    body = [printer.doprint(e) for e in reduced]
    if len(body) == 1:
        lines.append(f"    return {body[0]}")
    else:
        lines.append("    return (")
        lines += [f"        {b}," for b in body]
        lines.append("    )")
    return "\n".join(lines)


def determinant_functions() -> list[str]:
    """det of a 3x3 matrix (rows r1, r2, r3) and its cofactor matrix.

    det J = det3(row_1, row_2, row_3) of the derived rows; by Jacobi's formula
    d(det J)/dz = sum over rows r and columns j of d(row_r[j])/dz * cofactor[r][j],
    and d(row_r)/dz is c times second derivatives of the closure, so det J and
    its gradient need nothing but the generated rows and closure Hessians.
    """
    a = sp.Matrix(3, 3, lambda r, c: sp.Symbol(f"a{r + 1}{c + 1}", real=True))
    args = list(a)
    cof = a.adjugate().T
    return [
        _function_source("det3", args, [a.det(method="berkowitz").expand()], "det of [[a11, a12, a13], ...]."),
        _function_source("cofactors3", args, list(cof), "Cofactor matrix, row by row: d det / d a_rc."),
    ]


def pose_det_function(word: str) -> list[str]:
    """For designs whose rows ignore k: det J's mean value form over a box, fused for three legs.

    Returns (det3 of the rows over the box, D(centre) + sum_z D_z(box) * d_z,
    D_x, D_y, D_phi over the box), D_z from Jacobi's formula with the rows'
    cofactors over the box.  The box enters as (x, y, phi), its centre as
    (xc, yc, phic), the offsets X - c as (dx, dy, dphi): one call, with the
    rows' shared subexpressions (sin and cos of phi) computed once, instead
    of six calls per box.
    """
    legs = _pose_rows(word)
    if legs is None:
        return []
    xc, yc, phic, dx, dy, dphi = sp.symbols("xc yc phic dx dy dphi", real=True)
    centre = {POSE[0]: xc, POSE[1]: yc, POSE[2]: phic}
    rows, drows, rows_c, leg_args = [], [], [], []
    for row, params in legs:
        leg_args += params
        rows += row
        drows += [sp.diff(e, v) for v in POSE for e in row]       # leg i: d(row)/dx, /dy, /dphi
        rows_c += [e.subs(centre) for e in row]
    args = [*POSE, xc, yc, phic, dx, dy, dphi, *leg_args]
    text = _function_source(f"{word}_det_mean_value", args, rows + drows + rows_c,
                            "(det J over the box, its mean value form, dD/dx, dD/dy, dD/dphi over the box).")
    head, ret = text.split("    return (\n")
    values = [v.strip().rstrip(",") for v in ret.strip().rstrip(")").strip().splitlines()]
    r, dr, rc = values[:9], values[9:36], values[36:45]
    lines = [head.rstrip("\n")]
    lines += [f"    a{n} = {v}" for n, v in enumerate(r)]
    lines += [f"    c{n} = {v}" for n, v in enumerate(rc)]
    lines.append("    cof = cofactors3(m, " + ", ".join(f"a{n}" for n in range(9)) + ")")
    for z, name in enumerate(("gx", "gy", "gp")):
        terms = []
        for i in range(3):
            for j in range(3):
                d = dr[9 * i + 3 * z + j]
                if d != "0":
                    terms.append(f"cof[{3 * i + j}]" if d == "1" else f"({d}) * cof[{3 * i + j}]")
        lines.append(f"    {name} = " + (" + ".join(terms) or "0"))
    lines.append("    natural = det3(m, " + ", ".join(f"a{n}" for n in range(9)) + ")")
    lines.append("    centre = det3(m, " + ", ".join(f"c{n}" for n in range(9)) + ")")
    lines.append("    return natural, centre + gx * dx + gy * dy + gp * dphi, gx, gy, gp")
    return ["\n".join(lines)]


def _pose_rows(word: str):
    """The three legs' rows of J of a design whose rows ignore k, each with its leg's parameter symbols
    (suffixed 1, 2, 3); None for the designs whose rows depend on k."""
    model = leg_model(word)
    if any(sp.simplify(sp.diff(e, K)) != 0 for e in model.row):
        return None
    legs = []
    for i in (1, 2, 3):
        subs = {p: sp.Symbol(f"{p.name}{i}", **p.assumptions0) for p in model.params}
        # the rows do not depend on k (some only after simplification): take them at k = 0, exactly
        legs.append(([e.subs(subs, simultaneous=True).subs(K, 0) for e in model.row], [subs[p] for p in model.params]))
    return legs


def pose_det_quadratic(word: str) -> list[str]:
    """For designs whose rows ignore k: det J as a polynomial in (x, y), which ends at the second degree.

    A row's first two entries are affine in (x, y) with the same slopes for every leg (x + ..., y + ...
    for 3-RFR; constants for the prismatic designs), so no term of det J has x or y more than twice: det J
    is C00 + C10 x + C01 y + C20 x^2 + C11 x y + C02 y^2 with coefficients functions of phi (checked here:
    its third derivatives in (x, y) vanish).  Returns the six at phi, then each one's first derivative in
    phi, then each one's second.
    A box's enclosure from them loses only what phi's range costs, where the rows' cancellations make
    the mean value form's loose (``certify.kernel.PoseDetJ``); and they depend on phi alone, so the
    boxes of one phi range share them.
    """
    legs = _pose_rows(word)
    if legs is None:
        return []
    x, y, phi = POSE
    D = sp.Matrix([row for row, _ in legs]).det(method="berkowitz")
    if any(sp.expand(sp.diff(D, x, a, y, 3 - a)) != 0 for a in range(4)):
        raise ValueError(f"3-{word}: det J is not of degree 2 in (x, y)")
    origin = {x: 0, y: 0}
    coefficients = [D.subs(origin), sp.diff(D, x).subs(origin), sp.diff(D, y).subs(origin),
                    sp.diff(D, x, 2).subs(origin) / 2, sp.diff(D, x, y).subs(origin), sp.diff(D, y, 2).subs(origin) / 2]
    args = [phi, *(p for _, params in legs for p in params)]
    return [_function_source(f"{word}_det_xy_coefficients", args,
                             [*coefficients, *(sp.diff(c, phi) for c in coefficients),
                              *(sp.diff(c, phi, 2) for c in coefficients)],
                             "(C00, C10, C01, C20, C11, C02 of det J = sum C_ab x^a y^b at phi, then each one's "
                             "d/dphi, then each one's d2/dphi2).")]


def design_functions(word: str) -> list[str]:
    model = leg_model(word)
    args = [*POSE, K, *model.params]
    g = model.closure
    c = sp.Rational(model.factor)
    rows_use_k = any(sp.simplify(sp.diff(e, K)) != 0 for e in model.row)
    out = [
        f"# J_i = c dg/d(x, y, phi), k_i = -c dg/dk with c = p / q:\n{word}_FACTOR = ({c.p}, {c.q})",
        f"# whether the row of J depends on the curvature (if not, det J is a function of the pose only):\n"
        f"{word}_ROW_USES_K = {rows_use_k}",
        _function_source(f"{word}_closure", args, [g], "g(x, y, phi, k): the leg's closure."),
        _function_source(f"{word}_closure_gradient", args, [g, *model.gradient],
                         "(g, dg/dx, dg/dy, dg/dphi, dg/dk)."),
        _function_source(f"{word}_closure_hessian", args, list(model.hessian),
                         "Second derivatives of g: xx xy xphi xk yy yphi yk phiphi phik kk."),
        _function_source(f"{word}_closure_jet", args, [g, *model.gradient, *model.hessian],
                         "(g, its gradient, its Hessian) in one pass: closure_gradient's outputs, then "
                         "closure_hessian's, their common subexpressions evaluated once."),
        _function_source(f"{word}_row_entry", args, [*model.row, model.entry],
                         "(J_i1, J_i2, J_i3, k_i): the paper's row of J and entry of K, derived."),
        _function_source(f"{word}_row", args, list(model.row), "(J_i1, J_i2, J_i3): the row of J alone."),
        _function_source(f"{word}_row_jacobian", args,
                         [*model.row, *(sp.diff(e, v) for v in POSE for e in model.row)],
                         "(J_i1, J_i2, J_i3, then d(J_i1, J_i2, J_i3)/dx, /dy, /dphi) at fixed k."),
    ]
    points = [model.vectors["B"][0], model.vectors["B"][1]]
    if "C" in model.vectors:
        points += [model.vectors["C"][0], model.vectors["C"][1]]
    out.append(_function_source(f"{word}_joint_points", args, points,
                                "(Bx, By[, Cx, Cy]): platform point and link/rest-of-leg joint."))
    out += leg_coordinate_functions(word)
    if model.stroke is not None:
        s = model.stroke
        out.append(_function_source(f"{word}_stroke_gradient", args,
                                    [s, *(sp.diff(s, v) for v in (*POSE, K))],
                                    "(s, ds/dx, ds/dy, ds/dphi, ds/dk): signed prismatic stroke d^T v."))

    return out


def leg_coordinate_functions(word: str) -> list[str]:
    """The leg in its own coordinates w: w(pose) with its Jacobian, and the closure in (w, k).

    ``{word}_leg_coordinates(m, x, y, phi, *params)`` and ``..._jacobian`` (w, then dw/d(x, y, phi)
    per coordinate); ``{word}_leg_closure(m, *w, k, *params)`` -> g,
    ``{word}_leg_closure_gradient(m, *w, k, *params)`` -> (g, dg/dw.., dg/dk) and
    ``..._hessian`` (upper triangle over (w.., k)).  They take the design's full parameter list; the
    closure in w depends only on ``{word}_LEG_PARAMETERS``.
    """
    model = leg_model(word)
    params = list(model.params)
    w = list(model.leg_coordinates)
    ws = list(model.leg_symbols)
    g = model.leg_closure
    variables = [*ws, K]
    hessian = [sp.diff(g, variables[i], variables[j]) for i in range(len(variables)) for j in range(i, len(variables))]
    return [
        f"# the leg's own coordinates: how many, and the parameters its closure in them depends on:\n"
        f"{word}_LEG_DIM = {len(w)}\n{word}_LEG_PARAMETERS = {tuple(str(p) for p in model.leg_parameters)!r}",
        _function_source(f"{word}_leg_coordinates", [*POSE, *params], w, "w(x, y, phi): the leg's own coordinates."),
        _function_source(f"{word}_leg_coordinates_jacobian", [*POSE, *params],
                         [*w, *(sp.diff(e, v) for e in w for v in POSE)],
                         "(w.., then dw_i/dx, dw_i/dy, dw_i/dphi for each coordinate i)."),
        _function_source(f"{word}_leg_coordinates_hessian", [*POSE, *params],
                         [sp.diff(e, POSE[a], POSE[b]) for e in w for a in range(3) for b in range(a, 3)],
                         "Second derivatives of each w_i in (x, y, phi): xx xy xphi yy yphi phiphi, coordinate by "
                         "coordinate."),
        _function_source(f"{word}_leg_closure", [*variables, *params], [g],
                         "g(w.., k): the closure in the leg's own coordinates, its value alone."),
        _function_source(f"{word}_leg_closure_gradient", [*variables, *params], [g, *(sp.diff(g, v) for v in variables)],
                         "(g, dg/dw.., dg/dk): the closure in the leg's own coordinates."),
        _function_source(f"{word}_leg_closure_hessian", [*variables, *params], hessian,
                         "Second derivatives of g(w.., k), upper triangle over (w.., k) row by row."),
    ]


def leg_table(words) -> str:
    """The typed table of every design's generated functions: one lookup, not getattr by name."""
    names = ("closure", "closure_gradient", "closure_hessian", "closure_jet", "row_entry", "row", "row_jacobian",
             "joint_points", "leg_coordinates", "leg_coordinates_jacobian", "leg_coordinates_hessian", "leg_closure",
             "leg_closure_gradient", "leg_closure_hessian")
    lines = ["LEGS = {"]
    for word in words:
        model = leg_model(word)
        fields = [f"word={word!r}", f"factor={word}_FACTOR", f"row_uses_k={word}_ROW_USES_K",
                  f"leg_dim={word}_LEG_DIM", f"leg_parameters={word}_LEG_PARAMETERS"]
        fields += [f"{n}={word}_{n}" for n in names]
        fields.append(f"stroke_gradient={word + '_stroke_gradient' if model.stroke is not None else None}")
        pose_only = _pose_rows(word) is not None      # the designs both pose-only functions are generated for
        fields.append(f"det_mean_value={word + '_det_mean_value' if pose_only else None}")
        fields.append(f"det_xy_coefficients={word + '_det_xy_coefficients' if pose_only else None}")
        lines.append(f"    {word!r}: LegFunctions(" + ", ".join(fields) + "),")
    lines.append("}")
    return "\n".join(lines)


TABLE_CLASS = '''class LegFunctions(NamedTuple):
    """One design's generated evaluators (each takes the back end ``m`` first)."""

    word: str
    factor: tuple[int, int]           # J_i = c dg/d(x, y, phi), k_i = -c dg/dk, c = p / q
    row_uses_k: bool                  # False: det J is a function of the pose alone
    leg_dim: int                      # how many coordinates of its own the leg sees the pose through
    leg_parameters: tuple[str, ...]   # the parameters of the closure in those coordinates
    closure: Callable
    closure_gradient: Callable
    closure_hessian: Callable
    closure_jet: Callable             # (closure_gradient's outputs, closure_hessian's) in one pass
    row_entry: Callable
    row: Callable
    row_jacobian: Callable
    joint_points: Callable
    leg_coordinates: Callable
    leg_coordinates_jacobian: Callable
    leg_coordinates_hessian: Callable
    leg_closure: Callable             # g(w.., k) alone: where an enclosure needs no derivative
    leg_closure_gradient: Callable
    leg_closure_hessian: Callable
    stroke_gradient: Callable | None  # the prismatic designs
    det_mean_value: Callable | None   # the designs whose rows ignore k
    det_xy_coefficients: Callable | None  # the same designs: det J's coefficients as a polynomial in (x, y)'''


HEADER = '''"""GENERATED by ``python -m pcr_certify.symbolic.codegen`` from ``symbolic.model``. Do not edit.

SymPy {version}.  Every function takes a back end ``m`` first (see
``symbolic.codegen``); leg functions take (x, y, phi, k, *leg parameters),
det J is composed from the rows by ``det3`` and ``cofactors3``.
"""
# fmt: off
# ruff: noqa

from typing import Callable, NamedTuple
'''


def generate() -> str:
    parts = [HEADER.format(version=sp.__version__), TABLE_CLASS, *determinant_functions()]
    for word in DESIGNS:
        parts.extend(design_functions(word))
        parts.extend(pose_det_function(word))
        parts.extend(pose_det_quadratic(word))
    parts.append(leg_table(DESIGNS))
    return "\n\n\n".join(parts) + "\n"


def main(argv: list[str] | None = None) -> int:
    text = generate()
    GENERATED.write_text(text)
    print(f"wrote {GENERATED} ({len(text.splitlines())} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
