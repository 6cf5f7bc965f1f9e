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

from flint import arb, ctx

__all__ = ["ARB", "ball", "hull", "precision", "lower", "upper", "sign", "midpoint"]


def ball(lo: float, hi: float | None = None) -> arb:
    """The smallest Arb ball we can make that contains the real interval [lo, hi]."""
    if hi is None or hi == lo:
        return arb(lo)
    if not lo <= hi:
        raise ValueError(f"empty interval [{lo}, {hi}]")
    return arb(lo).union(arb(hi))


def hull(a: arb, b: arb) -> arb:
    return a.union(b)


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
    """+1 or -1 when v is proven to have that strict sign, else 0."""
    if v > 0:
        return 1
    if v < 0:
        return -1
    return 0


def midpoint(lo: float, hi: float) -> float:
    """A double strictly inside (lo, hi) when lo < hi (the exact midpoint when representable)."""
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


class _ArbBackend:
    """The back end ``m`` of the generated code, for Arb balls."""

    @staticmethod
    def sin(v):
        return arb(v).sin()

    @staticmethod
    def cos(v):
        return arb(v).cos()

    @property
    def pi(self):
        return arb.pi()

    @staticmethod
    def frac(p, q):
        return arb(p) / q

    @staticmethod
    def sqr(v):
        """v^2 with no dependency loss: [0, max|v|^2] when v straddles 0."""
        if v.contains(0) and not v.is_exact():
            top = v.abs_upper()
            return arb(0).union(top * top)
        return v * v

    @staticmethod
    def F(m, v):
        return F_arb(m, v)


ARB = _ArbBackend()


def F_arb(m: int, v: arb) -> arb:
    """Ball enclosure of F(m, v) = 0F1(; m + 1/2; -v^2/4) (see symbolic.special).

    F(1) is Arb's own rigorous sinc.  For m >= 2 the closed form by the
    upward recurrence is used where |v| >= 1 (no cancellation to speak of),
    the hypergeometric series where |v| < 1; both are intersected with
    the a-priori bound |F(m, v)| <= 1, valid for every real v.
    """
    if m == 1:
        return v.sinc()   # Arb's own, rigorous and tight through 0
    if m == 0:
        return v.cos()
    if v.abs_lower() >= 1:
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
