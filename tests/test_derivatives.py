"""Every generated derivative the proofs rely on, against central differences of what it differentiates.

A centred-form enclosure is only as true as its derivative: a wrong Hessian makes a Newton
or mean value enclosure, and so a certificate, false.  Each (function, derivative) pair of
``PAIRS`` is a Hypothesis property over all nine designs, random legs (tests.strategies),
random poses and curvatures including k = 0, |k| = 1e-12, |k| = 1e-6 / l and
k at or just inside +-2 pi / l.

The check, for a function f, one of its arguments z (the others fixed) and the generated
derivative f_z, at a point z0, with a step h (a power of two):

    D(h) = (f(z0 + h) - f(z0 - h)) / (2h)   must equal   f_z(z0)   within   T + rounding.

*Truncation.*  Taylor's theorem with Lagrange remainders gives
``D(h) - f_z(z0) = h^2 (f'''(xi+) + f'''(xi-)) / 12``, so ``|D - f_z| <= h^2 / 6 * max |f'''|``
over [z0 - h, z0 + h].  Every function of the model is entire in each argument (polynomials,
sin, cos and F), so Cauchy's estimate on a circle of radius R about z0 bounds it:
``|f'''| <= 3! M R / (R - h)^4`` with ``M >= |f|`` on the circle, enclosed in Arb's complex
balls (tests.bounds.circle_bound).  R is the scale on which f varies: f is a trigonometric
polynomial of degree <= 2 in phi and of exponential type <= 2l in k (it is built from u1(k),
an integral of cos and sin of k s over s in [0, l], and R(l k)), so ``M(R) ~ e^(2R)``
resp. ``e^(2lR)`` and ``M R / R^4`` is smallest near R = 3/2 resp. 3 / (2l); in x and y it
is a polynomial of degree <= 3, for which any R serves and R = 1 m (several times every
length the strategies draw) keeps M small.

*Rounding.*  f and f_z are evaluated in floats by the tracked back end (tests.bounds), which
returns exactly NUMPY's value and a rigorous bound on its error, the stencil points z0 +- h
included (they are rounded too).  D's own subtraction and division are tracked alike.  The
property asserts ``|D - f_z| <= e(D) + e(f_z) + T``: a bound that holds for every correct
derivative, with no case excluded.

*Step.*  h minimises ``T(h) + e(f) / h``: ``h = (e(f) R^3 / (2M))^(1/3)``, about
``eps^(1/3) R`` scaled by the ratio of f's rounding to its size, rounded down to a power of
two (and at most R / 8).

``test_a_perturbed_derivative_is_caught`` holds the check to its purpose: on the reference
robots, every non-zero derivative output multiplied by (1 + 1e-6) must be flagged.

To add a pair, add one row to ``PAIRS``: the two function names (``leg_pair``, or
``first_output`` where the value is the first output of the derivative's own tuple), which
outputs of f are differentiated, with respect to which leading arguments, and where each
derivative sits among df's outputs.  For instance, were ``{word}_leg_coordinates`` to return
(q1, q2) from (x, y, phi, k, *leg) and its Jacobian dq1/d(x, y, phi, k) then dq2/d(...):

    Pair("leg_coordinates_jacobian", leg_pair("leg_coordinates", "leg_coordinates_jacobian"),
         of=(0, 1), wrt=LEG_VARIABLES, index=lambda j, v: 4 * j + LEG_VARIABLES.index(v)),

and for a gradient whose first output is the value, ``first_output("leg_closure_gradient")``.
A function whose leading arguments are not (x, y, phi, k) names them in ``variables``; a
variable of a new kind needs its Cauchy radius in ``RADII``.  Designs without the function
are skipped; ``test_a_perturbed_derivative_is_caught`` covers the new row at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pcr_certify.symbolic import _generated
from pcr_certify.symbolic.designs import DESIGNS

from tests.bounds import GROW, Rounded, cauchy, circle_bound, tracked, within
from tests.helpers import reference_robot
from tests.strategies import cases

LENGTH_RADIUS = 1.0   # m: Cauchy radius in x and y (polynomial directions)
PHI_RADIUS = 1.5      # rad: trigonometric polynomials of degree <= 2 in phi
K_RADIUS = 1.5        # times 1 / l: exponential type <= 2 l in k
BOXES = 24            # complex boxes covering each Cauchy circle

X, Y, PHI, K = "x", "y", "phi", "k"
LEG_VARIABLES = (X, Y, PHI, K)   # the first four arguments of every leg function, in this order
HESSIAN_ORDER = [(X, X), (X, Y), (X, PHI), (X, K), (Y, Y), (Y, PHI), (Y, K), (PHI, PHI), (PHI, K), (K, K)]


def hessian_index(a: str, b: str) -> int:
    """Position of d^2 g / da db among closure_hessian's outputs (xx xy xphi xk yy yphi yk phiphi phik kk)."""
    pair = tuple(sorted((a, b), key=LEG_VARIABLES.index))
    return HESSIAN_ORDER.index(pair)


def generated(word: str, name: str):
    return getattr(_generated, f"{word}_{name}", None)


def det_of_rows(word: str):
    """det J = det3 of the three legs' rows, as a function of (x, y, phi, *leg 1, *leg 2, *leg 3)."""
    row, n = generated(word, "row"), len(DESIGNS[word].parameters)

    def f(m, x, y, phi, *params):
        rows = [row(m, x, y, phi, 0, *params[i * n:(i + 1) * n]) for i in range(3)]
        return (_generated.det3(m, *rows[0], *rows[1], *rows[2]),)
    return f


def det_gradient(word: str):
    """(dD/dx, dD/dy, dD/dphi) from det_mean_value at a point (box = centre = the point, offsets 0)."""
    mean_value = generated(word, "det_mean_value")

    def df(m, x, y, phi, *params):
        return tuple(mean_value(m, x, y, phi, x, y, phi, 0, 0, 0, *params)[2:5])
    return df


def xy_coefficients_pair(word):
    """det J's coefficients as a polynomial in (x, y), as functions of (x, y, phi, *three legs) (they ignore x
    and y), and their derivatives in phi (outputs 6 to 11)."""
    coefficients = generated(word, "det_xy_coefficients")
    if coefficients is None:
        return None
    return ((lambda m, x, y, phi, *params: tuple(coefficients(m, phi, *params)[:6])),
            (lambda m, x, y, phi, *params: tuple(coefficients(m, phi, *params)[6:])))


@dataclass(frozen=True)
class Pair:
    """A generated function f, its generated derivative df, and how df's outputs are laid out."""

    name: str
    functions: Callable[[str], tuple]   # word -> (f, df), or None where the design has no such pair
    of: tuple[int, ...]                 # the outputs of f that df differentiates
    wrt: tuple[str, ...]                # the variables differentiated (names from `variables`, radii in RADII)
    index: Callable[[int, str], int]    # (output of f, variable) -> position in df's outputs
    three_legs: bool = False            # f takes (x, y, phi, *three legs' parameters), else (x, y, phi, k, *leg's)
    variables: tuple[str, ...] = LEG_VARIABLES   # names of f's leading arguments, in order


def leg_pair(f_name: str, df_name: str):
    def functions(word):
        f, df = generated(word, f_name), generated(word, df_name)
        return (f, df) if f is not None and df is not None else None
    return functions


def det_pair(word):
    return (det_of_rows(word), det_gradient(word)) if generated(word, "det_mean_value") else None


def leg_coordinates_pair(dim: int):
    """w(x, y, phi) and its Jacobian, for the designs with ``dim`` leg coordinates (k is not an argument)."""
    def functions(word):
        if _generated.LEGS[word].leg_dim != dim:
            return None
        fns = _generated.LEGS[word]

        def f(m, x, y, phi, k, *params):
            w = fns.leg_coordinates(m, x, y, phi, *params)
            return w if isinstance(w, tuple) else (w,)

        def df(m, x, y, phi, k, *params):
            return tuple(fns.leg_coordinates_jacobian(m, x, y, phi, *params)[dim:])
        return f, df
    return functions


def leg_closure_pair(dim: int, what: str):
    """The closure in leg coordinates, g(w.., k) (``leg_closure``), and its gradient (or the gradient and its
    Hessian).

    The property holds at any (w, k), so the drawn x (and y) stand in for w1 (and w2): the
    closure is a polynomial of degree 2 in w, so the Cauchy radius of x and y serves as well.
    """
    def functions(word):
        fns = _generated.LEGS[word]
        if fns.leg_dim != dim:
            return None

        def args(x, y, k):
            return (x, k) if dim == 1 else (x, y, k)

        def gradient(m, x, y, phi, k, *params):
            return tuple(fns.leg_closure_gradient(m, *args(x, y, k), *params))

        if what == "gradient":
            # the value is the generated leg_closure (the kernel's centre value), not the gradient's first output
            return (lambda m, x, y, phi, k, *p: (fns.leg_closure(m, *args(x, y, k), *p),)), gradient
        return gradient, (lambda m, x, y, phi, k, *p: tuple(fns.leg_closure_hessian(m, *args(x, y, k), *p)))
    return functions


def triangle(n: int, i: int, j: int) -> int:
    """Position of entry (i, j) of a symmetric n x n Hessian stored as its upper triangle row by row."""
    i, j = min(i, j), max(i, j)
    return i * n - i * (i - 1) // 2 + (j - i)


def first_output(name: str):
    """f = the first output of `name` alone (a value whose derivatives follow it in the same tuple)."""
    def functions(word):
        fun = generated(word, name)
        return None if fun is None else ((lambda m, *a: fun(m, *a)[:1]), fun)
    return functions


PAIRS = [
    Pair("closure_gradient", leg_pair("closure", "closure_gradient"), of=(0,), wrt=LEG_VARIABLES,
         index=lambda j, v: 1 + LEG_VARIABLES.index(v)),
    Pair("closure_hessian", leg_pair("closure_gradient", "closure_hessian"), of=(1, 2, 3, 4), wrt=LEG_VARIABLES,
         index=lambda j, v: hessian_index(LEG_VARIABLES[j - 1], v)),
    Pair("stroke_gradient", first_output("stroke_gradient"), of=(0,), wrt=LEG_VARIABLES,
         index=lambda j, v: 1 + LEG_VARIABLES.index(v)),
    Pair("row_jacobian", leg_pair("row", "row_jacobian"), of=(0, 1, 2), wrt=(X, Y, PHI),
         index=lambda j, v: 3 + 3 * LEG_VARIABLES.index(v) + j),
    Pair("det_mean_value", det_pair, of=(0,), wrt=(X, Y, PHI), index=lambda j, v: LEG_VARIABLES.index(v),
         three_legs=True),
    Pair("det_xy_coefficients", xy_coefficients_pair, of=(0, 1, 2, 3, 4, 5), wrt=(PHI,), index=lambda j, v: j,
         three_legs=True),
    Pair("leg_coordinates_jacobian (1 coordinate)", leg_coordinates_pair(1), of=(0,), wrt=(X, Y, PHI),
         index=lambda j, v: 3 * j + LEG_VARIABLES.index(v)),
    Pair("leg_coordinates_jacobian (2 coordinates)", leg_coordinates_pair(2), of=(0, 1), wrt=(X, Y, PHI),
         index=lambda j, v: 3 * j + LEG_VARIABLES.index(v)),
    Pair("leg_closure_gradient (1 coordinate)", leg_closure_pair(1, "gradient"), of=(0,), wrt=(X, K),
         index=lambda j, v: 1 + (X, K).index(v)),
    Pair("leg_closure_gradient (2 coordinates)", leg_closure_pair(2, "gradient"), of=(0,), wrt=(X, Y, K),
         index=lambda j, v: 1 + (X, Y, K).index(v)),
    Pair("leg_closure_hessian (1 coordinate)", leg_closure_pair(1, "hessian"), of=(1, 2), wrt=(X, K),
         index=lambda j, v: triangle(2, j - 1, (X, K).index(v))),
    Pair("leg_closure_hessian (2 coordinates)", leg_closure_pair(2, "hessian"), of=(1, 2, 3), wrt=(X, Y, K),
         index=lambda j, v: triangle(3, j - 1, (X, Y, K).index(v))),
]


@dataclass
class Record:
    """One comparison: output j of f differentiated in v, at step h."""

    j: int
    v: str
    h: float
    D: Rounded       # the central difference
    G: Rounded       # the generated derivative
    T: float         # truncation bound

    @property
    def slack(self) -> float:
        return (self.D.e + self.G.e + self.T) * GROW

    def holds(self, G: float | None = None) -> bool:
        return abs(self.D.v - (self.G.v if G is None else G)) <= self.slack


RADII = {X: lambda l: LENGTH_RADIUS, Y: lambda l: LENGTH_RADIUS, PHI: lambda l: PHI_RADIUS, K: lambda l: K_RADIUS / l}


def power_of_two_below(x: float) -> float:
    return 2.0 ** math.floor(math.log2(x))


def compare(pair: Pair, f, df, args, link_length: float) -> list[Record]:
    """Central differences of f against df at args, for every (output, variable) of the pair."""
    at = tracked(f, *args)
    derivative = tracked(df, *args)
    records = []
    for v in pair.wrt:
        i = pair.variables.index(v)
        R = RADII[v](link_length)
        M = circle_bound(f, args, i, R, BOXES)
        assert all(math.isfinite(M[j]) for j in pair.of), (pair.name, v, M)  # else the bound would be vacuous
        e = max(at[j].e for j in pair.of)
        size = max(max(M[j] for j in pair.of), 1e-300)
        h = power_of_two_below(min(R / 8, (max(e, 1e-300) * R ** 3 / (2 * size)) ** (1 / 3)))
        shifted = [list(args), list(args)]
        shifted[0][i] = Rounded(args[i]) + h
        shifted[1][i] = Rounded(args[i]) - h
        plus, minus = tracked(f, *shifted[0]), tracked(f, *shifted[1])
        for j in pair.of:
            D = (plus[j] - minus[j]) / (2 * h)
            T = h * h / 6 * cauchy(M[j], R, 3, h)
            records.append(Record(j, v, h, D, derivative[pair.index(j, v)], T))
    return records


def leg_arguments(leg, pose, k):
    return (*pose, k, *leg.parameters())


def three_leg_arguments(robot, pose):
    return (*pose, *(p for leg in robot.legs for p in leg.parameters()))


curvature_kinds = st.sampled_from(["random", "zero", "1e-12", "1e-6/l", "kmax", "just inside kmax"])


def draw_curvature(data, kmax: float, link_length: float) -> float:
    kind = data.draw(curvature_kinds)
    sign = data.draw(st.sampled_from([1.0, -1.0]))
    return {"random": data.draw(st.floats(-kmax, kmax)), "zero": 0.0, "1e-12": sign * 1e-12,
            "1e-6/l": sign * 1e-6 / link_length, "kmax": sign * kmax,
            "just inside kmax": sign * kmax * (1 - data.draw(st.floats(1e-12, 1e-3)))}[kind]


def cases_of(pair: Pair):
    return [pytest.param(word, pair, id=f"{word}-{pair.name}") for word in DESIGNS if pair.functions(word)]


@pytest.mark.parametrize("word, pair", [p for pair in PAIRS for p in cases_of(pair)])
@settings(max_examples=15)
@given(data=st.data())
def test_derivative_equals_central_differences(word, pair, data):
    f, df = pair.functions(word)
    case = data.draw(cases(word))
    if pair.three_legs:
        args, l = three_leg_arguments(case.robot, case.pose), min(leg.link_length for leg in case.robot.legs)
    else:
        leg = case.robot.legs[data.draw(st.integers(0, 2))]
        l = leg.link_length
        args = leg_arguments(leg, case.pose, draw_curvature(data, leg.k_range[1], l))
    for r in compare(pair, f, df, args, l):
        assert r.holds(), (pair.name, f"output {r.j} by {r.v}", f"h={r.h}", r.D, r.G, f"T={r.T:.3g}", args)


@dataclass(frozen=True)
class Identity:
    """Two generated functions that compute the same quantities by different expressions."""

    name: str
    functions: Callable[[str], tuple | None]   # word -> (lhs, rhs), each (m, *args) -> tuple
    three_legs: bool = False


def gradient_value(word):
    g, grad = generated(word, "closure"), generated(word, "closure_gradient")
    return (lambda m, *a: (g(m, *a),)), (lambda m, *a: grad(m, *a)[:1])


def row_values(word):
    row, jac = generated(word, "row"), generated(word, "row_jacobian")
    return (lambda m, *a: tuple(row(m, *a))), (lambda m, *a: tuple(jac(m, *a)[:3]))


def row_entry_from_gradient(word):
    """(J_i, k_i) = (c dg/d(x, y, phi), -c dg/dk), c = p / q (kinematics.md)."""
    p, q = getattr(_generated, f"{word}_FACTOR")
    row_entry, grad = generated(word, "row_entry"), generated(word, "closure_gradient")

    def from_gradient(m, *a):
        _, gx, gy, gphi, gk = grad(m, *a)
        return (gx * p / q, gy * p / q, gphi * p / q, -gk * p / q)
    return (lambda m, *a: tuple(row_entry(m, *a))), from_gradient


def det_values(word):
    """det_mean_value's natural extension and its mean value form (offsets 0) at a point: det3 of the rows."""
    if not generated(word, "det_mean_value"):
        return None
    mean_value, rows = generated(word, "det_mean_value"), det_of_rows(word)

    def both(m, x, y, phi, *params):
        out = mean_value(m, x, y, phi, x, y, phi, 0, 0, 0, *params)
        return (out[0], out[1])
    return both, (lambda m, *a: rows(m, *a) * 2)


def det_polynomial(word):
    """det J from its coefficients as a polynomial in (x, y), C00 + C10 x + C01 y + C20 x^2 + C11 x y + C02 y^2:
    det3 of the rows, at every pose."""
    coefficients = generated(word, "det_xy_coefficients")
    if coefficients is None:
        return None

    def polynomial(m, x, y, phi, *params):
        c00, c10, c01, c20, c11, c02 = coefficients(m, phi, *params)[:6]
        return (c00 + c10 * x + c01 * y + c20 * x * x + c11 * x * y + c02 * y * y,)
    return det_of_rows(word), polynomial


IDENTITIES = [
    Identity("gradient's value is the closure", gradient_value),
    Identity("row_jacobian's value is the row", row_values),
    Identity("row_entry is c times the gradient", row_entry_from_gradient),
    Identity("det_mean_value at a point is det3 of the rows", det_values, three_legs=True),
    Identity("det_xy_coefficients make det3 of the rows", det_polynomial, three_legs=True),
]


@pytest.mark.parametrize("word, identity", [pytest.param(w, i, id=f"{w}-{i.name}") for i in IDENTITIES
                                            for w in DESIGNS if i.functions(w)])
@settings(max_examples=15)
@given(data=st.data())
def test_identities_between_generated_functions(word, identity, data):
    """Both sides are floats with tracked rounding: their exact values must be equal, |a - b| <= e(a) + e(b)."""
    lhs, rhs = identity.functions(word)
    case = data.draw(cases(word))
    if identity.three_legs:
        args = three_leg_arguments(case.robot, case.pose)
    else:
        leg = case.robot.legs[data.draw(st.integers(0, 2))]
        args = leg_arguments(leg, case.pose, draw_curvature(data, leg.k_range[1], leg.link_length))
    for n, (a, b) in enumerate(zip(tracked(lhs, *args), tracked(rhs, *args))):
        assert within(a, b), (identity.name, n, a, b, args)


REFERENCE_POINTS = [(0.01, -0.02, 0.1), (-0.03, 0.02, -0.4)]


@pytest.mark.parametrize("pair", PAIRS, ids=[p.name for p in PAIRS])
def test_a_perturbed_derivative_is_caught(pair):
    """Each pair's check sees a relative error of 1e-6 in any derivative output large enough for it to show.

    The reference robots at two poses and three curvatures (0, a bent link, the full
    circle).  An output that is 0 within its own rounding (|value| <= its error bound: an
    exact 0 of the generated code, or k_i at k = 0) cannot be perturbed relatively and is
    skipped.
    """
    checked = 0
    for word in DESIGNS:
        functions = pair.functions(word)
        if functions is None:
            continue
        f, df = functions
        robot = reference_robot(word)
        leg = robot.legs[1]
        kmax = leg.k_range[1]
        for pose in REFERENCE_POINTS:
            for k in (0.0, 0.37 * kmax, -kmax):
                args = three_leg_arguments(robot, pose) if pair.three_legs else leg_arguments(leg, pose, k)
                for r in compare(pair, f, df, args, leg.link_length):
                    assert r.holds(), (word, pair.name, r)
                    # a perturbation larger than the check's own slack must be caught; outputs 0 within
                    # their rounding, or so small (cos(pi/2) = 6e-17 in floats) that 1e-6 of them is far below
                    # the finite difference's slack, cannot be, and are skipped
                    if abs(r.G.v) > r.G.e and 1e-6 * abs(r.G.v) > 2 * r.slack:
                        checked += 1
                        assert not r.holds(r.G.v * (1 + 1e-6)), (word, pair.name, r, r.slack / abs(r.G.v))
                if pair.three_legs:
                    break
    assert checked > 0
