"""Error bounds for the numerical properties: float rounding, tracked; derivatives, bounded by Cauchy.

Two back ends for the generated evaluators (which take a back end ``m`` first):

``TRACKED``
    evaluates exactly what ``NUMPY`` evaluates (the same IEEE double operations in the
    same order, ``np.sin``, ``np.cos`` and ``F_float``), and carries with every value a
    rigorous bound on its distance to the exact real value of the expression at the
    exact inputs: a running error analysis (Wilkinson).  Each ``+ - *`` and ``/`` adds
    ``u |result|`` (round to nearest, ``u = 2^-53``) to the propagated input errors;
    ``sin``, ``cos`` and ``F(m, .)`` add their own error, bounded by comparing the float
    with Arb's enclosure at the float argument (``flint``'s own ``sin``, ``cos`` and
    ``hypgeom_0f1``, not the code under test), and propagate the argument's error with
    their Lipschitz constants (1 for sin and cos; ``|x| / (2m + 1)`` for ``F(m, .)``, from
    ``F'(m, x) = -x F(m + 1, x) / (2m + 1)`` and ``|F| <= 1`` on the real line).  The
    products' second-order term ``e_a e_b`` is kept, so the bound is not only first-order.
    An input may carry an error of its own (``Rounded(v, e)``): a pose computed in floats,
    a stencil point ``x + h`` rounded, or a box's half-width.

``COMPLEX``
    evaluates the same text over Arb's complex balls (``acb``), for Cauchy's estimate:
    an entire function bounded by ``M`` on the circle ``|z - c| = R`` has
    ``|f^(n)(t)| <= n! M R / (R - |t - c|)^(n + 1)`` for real ``t`` with ``|t - c| < R``.
    :func:`circle_bound` encloses ``M`` by covering the circle with small complex boxes
    (the maximum modulus principle makes the circle enough for the disc).

Every function of the model is entire in each of x, y, phi and k (polynomials, sin, cos,
and F, an entire function), so any radius is valid; the callers pick one from the scale
on which the function varies.
"""

from __future__ import annotations

import math

import numpy as np
from flint import acb, arb, ctx
from pcr_certify.symbolic.numeric import F_float, F_scalar

U = 2.0 ** -53          # unit roundoff of IEEE double precision, round to nearest
ETA = 2.0 ** -1074      # the absolute rounding of a result in the subnormal range
GROW = 1 + 2.0 ** -40   # covers the rounding of the bound's own float arithmetic
PI_ERROR = 1.23e-16     # |pi - float(pi)| = 1.2246e-16
EXACT_BITS = 128        # Arb's working precision for the elementary functions' own errors


def upper(v: arb) -> float:
    """The smallest double >= every point of the real ball v."""
    e = v.upper()
    f = float(e)
    return math.nextafter(f, math.inf) if arb(f) < e else f


def _distance(value: float, exact: arb) -> float:
    """A double >= |value - x| for every x in the ball `exact`."""
    return upper(abs(arb(value) - exact))


class Rounded:
    """A double v and a bound e >= |v - exact value|."""

    __slots__ = ("v", "e")

    def __init__(self, v, e: float = 0.0):
        self.v = float(v)
        self.e = float(e)

    def __repr__(self):
        return f"Rounded({self.v!r}, {self.e:.3g})"

    @staticmethod
    def of(x) -> "Rounded":
        return x if isinstance(x, Rounded) else Rounded(x)   # ints and doubles in the code are exact

    def __neg__(self):
        return Rounded(-self.v, self.e)

    def __pos__(self):
        return self

    def __add__(self, other):
        b = Rounded.of(other)
        v = self.v + b.v
        return Rounded(v, (self.e + b.e + U * abs(v) + ETA) * GROW)

    __radd__ = __add__

    def __sub__(self, other):
        return self + (-Rounded.of(other))

    def __rsub__(self, other):
        return Rounded.of(other) + (-self)

    def __mul__(self, other):
        b = Rounded.of(other)
        v = self.v * b.v
        return Rounded(v, (abs(self.v) * b.e + abs(b.v) * self.e + self.e * b.e + U * abs(v) + ETA) * GROW)

    __rmul__ = __mul__

    def __truediv__(self, other):
        b = Rounded.of(other)
        if not abs(b.v) > b.e:
            raise ZeroDivisionError(f"division by {b!r}, which may be 0")
        v = self.v / b.v
        return Rounded(v, ((self.e + abs(v) * b.e) / (abs(b.v) - b.e) + U * abs(v) + ETA) * GROW)

    def __rtruediv__(self, other):
        return Rounded.of(other) / self


def F_exact(m: int, x: arb) -> arb:
    """An Arb ball around F(m, x) = 0F1(; m + 1/2; -x^2/4), from flint directly (not the code under test)."""
    if m == 0:
        return x.cos()
    if m == 1:
        return x.sinc()
    return (-(x * x) / 4).hypgeom_0f1(arb(2 * m + 1) / 2)


class _TrackedBackend:
    """A float back end that also bounds its rounding; sin, cos and F evaluate with the given float functions."""

    def __init__(self, sin, cos, F):
        self._sin, self._cos, self._F = sin, cos, F

    @staticmethod
    def _elementary(value, exact, a: Rounded, lipschitz: float) -> Rounded:
        """value = f(a.v) in floats; exact(ball) encloses f; the error: own rounding + Lipschitz * a's error."""
        old = ctx.prec
        ctx.prec = EXACT_BITS
        try:
            own = _distance(float(value), exact(arb(a.v)))
        finally:
            ctx.prec = old
        return Rounded(value, (lipschitz * a.e + own) * GROW)

    def sin(self, a):
        a = Rounded.of(a)
        return self._elementary(self._sin(a.v), arb.sin, a, 1.0)

    def cos(self, a):
        a = Rounded.of(a)
        return self._elementary(self._cos(a.v), arb.cos, a, 1.0)

    def F(self, m, a):
        a = Rounded.of(a)
        m = int(m)
        lipschitz = (abs(a.v) + a.e) / (2 * m + 1)   # sup |x| / (2m + 1) over [a.v - a.e, a.v + a.e]
        return self._elementary(self._F(m, a.v), lambda x: F_exact(m, x), a, min(lipschitz, 1.0) if m == 0 else lipschitz)

    @property
    def pi(self):
        return Rounded(math.pi, PI_ERROR)

    @staticmethod
    def sqr(a):
        a = Rounded.of(a)
        v = a.v * a.v
        return Rounded(v, (2 * abs(a.v) * a.e + a.e * a.e + U * v + ETA) * GROW)

    @staticmethod
    def frac(p, q):
        return Rounded.of(p) / q


TRACKED = _TrackedBackend(np.sin, np.cos, F_float)               # what NUMPY computes, with its error bound
TRACKED_SCALAR = _TrackedBackend(math.sin, math.cos, F_scalar)   # what SCALAR computes (root finding steers with it)


def tracked(f, *args, backend=TRACKED) -> tuple[Rounded, ...]:
    """f's outputs over the tracked back end (inputs: doubles, taken as exact, or Rounded)."""
    out = f(backend, *(Rounded.of(a) for a in args))
    return tuple(Rounded.of(v) for v in (out if isinstance(out, tuple) else (out,)))


def within(a: Rounded, b: Rounded, slack: float = 0.0) -> bool:
    """Whether the exact values of a and b can differ by at most `slack`: |a.v - b.v| <= a.e + b.e + slack."""
    return abs(a.v - b.v) <= (a.e + b.e + slack) * GROW


class _ComplexBackend:
    """The generated code over Arb's complex balls, for Cauchy's estimates."""

    @staticmethod
    def sin(z):
        return acb(z).sin()

    @staticmethod
    def cos(z):
        return acb(z).cos()

    @staticmethod
    def F(m, z):
        z = acb(z)
        if m == 0:
            return z.cos()
        if m == 1:
            return z.sinc()
        return (-(z * z) / 4).hypgeom_0f1(acb(2 * m + 1) / 2)

    @property
    def pi(self):
        return acb.pi()

    @staticmethod
    def sqr(z):
        return z * z

    @staticmethod
    def frac(p, q):
        return acb(p) / q


COMPLEX = _ComplexBackend()


def circle_bound(f, args, i: int, radius: float, boxes: int = 16) -> list[float]:
    """For each output of f, a bound M >= |f_j| on the circle |args[i] - c| = radius (c = args[i]).

    The circle is covered by `boxes` complex boxes, each centred on the middle of an arc of
    angle 2 pi / boxes with half-side radius * pi / boxes (every point of that arc is within
    2 radius sin(pi / (2 boxes)) <= radius pi / boxes of the centre).
    """
    c = args[i]
    half = radius * math.pi / boxes
    bound: list[float] | None = None
    old = ctx.prec
    ctx.prec = 64
    try:
        for n in range(boxes):
            theta = 2 * math.pi * (n + 0.5) / boxes
            z = acb(arb(c + radius * math.cos(theta), half), arb(radius * math.sin(theta), half))
            point = [acb(a) for a in args]
            point[i] = z
            out = f(COMPLEX, *point)
            values = [upper(abs(acb(v))) for v in (out if isinstance(out, tuple) else (out,))]
            bound = values if bound is None else [max(a, b) for a, b in zip(bound, values)]
    finally:
        ctx.prec = old
    return [b if math.isfinite(b) else math.inf for b in bound]


def cauchy(M: float, radius: float, n: int, distance: float) -> float:
    """Bound on |f^(n)(t)| for |t - c| <= distance < radius, f bounded by M on |z - c| = radius."""
    return math.factorial(n) * M * radius / (radius - distance) ** (n + 1) * GROW
