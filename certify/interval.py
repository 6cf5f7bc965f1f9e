"""The thin interval layer: Arb balls for the generated code, and boxes.

Everything that makes a claim goes through here.  Balls come from
python-flint's ``arb`` (outward-rounded midpoint-radius arithmetic); a box's
exact binary bounds become a ball that contains them, never one rounded to
the nearest.  Precision is Arb's working precision in bits, set for a block
with :func:`precision`.
"""

from __future__ import annotations

import contextlib
import math
from fractions import Fraction

from flint import arb, arb_poly, ctx

__all__ = ["ARB", "ball", "precision", "lower", "upper", "sign", "meet", "tighter", "midpoint", "F_arb", "double_below",
           "double_above", "sqrt_bounds"]


def ball(lo: float, hi: float | None = None) -> arb:
    """The smallest Arb ball we can make that contains the real interval [lo, hi]."""
    if hi is None or hi == lo:
        return arb(lo)
    if not lo <= hi:
        raise ValueError(f"empty interval [{lo}, {hi}]")
    return arb(lo).union(arb(hi))


def lower(v: arb) -> float:
    """The largest double <= every point of v."""
    e = v.lower()  # exact
    f = float(e)
    return math.nextafter(f, -math.inf) if arb(f) > e else f


def upper(v: arb) -> float:
    """The smallest double >= every point of v."""
    e = v.upper()
    f = float(e)
    return math.nextafter(f, math.inf) if arb(f) < e else f


def sign(v: arb) -> int:
    """+1 or -1 when v is proven to have that strict sign, else 0 (compared with a made zero: python-flint
    would convert an int each call)."""
    if v > _ZERO:
        return 1
    if v < _ZERO:
        return -1
    return 0


def meet(a: arb, b: arb) -> arb:
    """Both are enclosures of the same set: keep their intersection (for a value whose sign is not asked:
    a coefficient, a coordinate; ``tighter`` for one whose sign is).

    One that is not finite says nothing and is dropped: Arb's ``nan`` (0/0, a quotient by a ball
    holding 0) overlaps every ball, and intersecting with it would lose the other's bound.
    """
    if not b.is_finite():
        return a
    if not a.is_finite():
        return b
    return a.intersection(b) if a.overlaps(b) else a  # disjoint can only mean a bug upstream


def tighter(a: arb, b: arb) -> arb:
    """``meet``, but where the intersection, rounded, holds 0 while one of the two is of one strict sign,
    that one is kept: a sign either proves is never lost.  (The intersection's midpoint and radius are
    rounded outward; where one ball is barely of one sign that can take the sign away: in random trials
    of barely signed balls, 8,525 of 105,870.)"""
    r = meet(a, b)
    if r > _ZERO or r < _ZERO:
        return r
    return a if (a > _ZERO or a < _ZERO) else b if (b > _ZERO or b < _ZERO) else r


def double_below(q: Fraction) -> float:
    """The largest double <= the exact rational q."""
    v = float(q)
    return v if Fraction(v) <= q else math.nextafter(v, -math.inf)


def double_above(q: Fraction) -> float:
    """The smallest double >= the exact rational q."""
    v = float(q)
    return v if Fraction(v) >= q else math.nextafter(v, math.inf)


def sqrt_bounds(q: Fraction) -> tuple[float, float]:
    """The largest double <= sqrt(q) and the smallest >= it, checked in exact rationals."""
    v = math.sqrt(float(q))
    lo = hi = v
    while Fraction(lo) ** 2 > q:
        lo = math.nextafter(lo, -math.inf)
    while Fraction(hi) ** 2 < q:
        hi = math.nextafter(hi, math.inf)
    while Fraction(math.nextafter(lo, math.inf)) ** 2 <= q and math.nextafter(lo, math.inf) <= hi:
        lo = math.nextafter(lo, math.inf)
    return lo, hi


def midpoint(lo: float, hi: float) -> float:
    """A double strictly inside (lo, hi) when one exists (the exact midpoint when representable); hi when
    lo and hi are adjacent doubles, with none between."""
    m = lo / 2 + hi / 2 if abs(lo) > 1e300 or abs(hi) > 1e300 else (lo + hi) / 2
    if not lo < m < hi:
        m = math.nextafter(lo, hi)
    return m


@contextlib.contextmanager
def precision(bits: int):
    """Run a block at Arb working precision ``bits``."""
    old = ctx.prec
    ctx.prec = bits
    try:
        yield
    finally:
        ctx.prec = old


_UNIT = arb(0, 1)  # the ball [-1, 1]
_ZERO = arb(0)
_ONE = arb(1)
_NARROW = arb(2.0**-20)   # F's argument this narrow (relative): one series evaluation is as tight


_F_MEMO: dict = {}
F_MEMO_LIMIT = 100_000      # entries (about 46 MB measured); cleared when full


def F_arb(m: int, v: arb) -> arb:
    """Ball enclosure of F(m, v) = 0F1(; m + 1/2; -v^2/4) (see symbolic.special).

    F(1) is Arb's own rigorous sinc.  For m >= 2 the power series in
    z = -v^2/4 is used where |v| < 1 (:func:`_F_series`), the closed form by
    the upward recurrence where |v| >= 1 (no cancellation to speak of), and
    Arb's 0F1 on a ball that straddles |v| = 1; all are intersected with the
    a-priori bound |F(m, v)| <= 1, valid for every real v.

    F's argument is l k: it does not depend on the pose, so the same balls
    come back for every leg box a curvature is tried on (about half the
    calls of m >= 2 in a home search).  Those are remembered, keyed by the
    ball's exact midpoint and radius and the precision: the value returned
    is the one computed for that very ball.
    """
    if m == 1:
        return v.sinc()   # Arb's own, rigorous and tight through 0
    if m == 0:
        return v.cos()
    if not v.is_finite():
        return _F_higher(m, v)
    key = (m, v.mid().man_exp(), v.rad().man_exp(), ctx.prec)
    got = _F_MEMO.get(key)
    if got is None:
        if len(_F_MEMO) >= F_MEMO_LIMIT:
            _F_MEMO.clear()
        got = _F_MEMO[key] = _F_higher(m, v)
    return got


class _ArbBackend:
    """The back end ``m`` of the generated code, for Arb balls."""

    @staticmethod
    def sin(v):
        return v.sin() if type(v) is arb else arb(v).sin()

    @staticmethod
    def cos(v):
        return v.cos() if type(v) is arb else arb(v).cos()

    @property
    def pi(self):
        return arb.pi()

    @staticmethod
    def frac(p, q):
        return arb(p) / q

    @staticmethod
    def sqr(v):
        """v^2 with no dependency loss: [0, max|v|^2] when v straddles 0.

        Asked as two comparisons with a made zero, not ``v.contains(0)``: the same test (a ball of one
        strict sign holds no 0), at half the cost (python-flint converts the 0 each call); a million calls
        in the Codac box's full job."""
        if v > _ZERO or v < _ZERO or v.is_exact():
            return v * v
        top = v.abs_upper()
        return _ZERO.union(top * top)

    F = staticmethod(F_arb)   # the generated code's m.F, with no wrapper between


ARB = _ArbBackend()


def _F_higher(m: int, v: arb) -> arb:
    """F(m, v) for m >= 2 (see :func:`F_arb`)."""
    b = v.abs_upper()
    if b < _ONE:
        series, tail = _F_series(m)
        if v.rad() <= _NARROW * (v.mid().abs_upper() + _NARROW):
            # a narrow ball: the series on it once (Horner's overestimation is of the ball's own width)
            r = series(-ARB.sqr(v) / 4) + tail
        else:
            # F(m, .) falls strictly with |v| on [0, 1] (dF/dv = -v F(m + 1, v) / (2m + 1), and F > 0
            # there): its range over the ball is spanned by the values at the ends of |v|
            a = v.abs_lower()
            r = (series(-b * b / 4) + tail).union(series(-a * a / 4) + tail)
        return r.intersection(_UNIT)
    if v.abs_lower() >= _ONE:
        prev, cur = v.cos(), v.sinc()
        inv_sq = 1 / ARB.sqr(v)
        for j in range(1, m):
            prev, cur = cur, (2 * j + 1) * (2 * j - 1) * (cur - prev) * inv_sq
        r = cur
    else:
        r = (-ARB.sqr(v) / 4).hypgeom_0f1(arb(2 * m + 1) / 2)
    if not r.is_finite():
        return _UNIT
    return r.intersection(_UNIT)


_SERIES: dict = {}


def _F_series(m: int) -> tuple[arb_poly, arb]:
    """F(m)'s power series sum_n z^n / (n! (m + 1/2)_n) for |z| < 1/4, and a ball holding its tail there.

    The coefficients are exact rationals rounded to balls at the working
    precision; N terms are kept so that the tail, bounded by its first term
    |z|^N / (N! (m + 1/2)_N) times the geometric factor 1 / (1 - 1/4) (each
    further ratio is below |z| / N^2 < 1/4), is below 2^-(prec + 8) for every
    |z| < 1/4: one bound for them all, so an evaluation is one polynomial in
    C (Horner) plus that ball [-t, t].  Made once per order and precision.
    """
    key = (m, ctx.prec)
    got = _SERIES.get(key)
    if got is None:
        coeffs, c, n = [], arb(1), 0
        # an exact power of two, compared as a ball: a float 2.0 ** -(prec + 8) underflows to 0 above 1066 bits
        tail = arb(2) ** -(ctx.prec + 8)
        while True:
            coeffs.append(c)
            n += 1
            c = c / (n * (arb(2 * m - 1) / 2 + n))
            # the first omitted term at |z| = 1/4, times 4/3 for the rest
            bound = c * arb(4) ** -n * 4 / 3
            if bound.abs_upper() < tail:
                break
        got = _SERIES[key] = (arb_poly(coeffs), arb(0, bound.abs_upper()))
    return got
