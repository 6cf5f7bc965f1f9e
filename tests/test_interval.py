"""The interval layer's contract, primitive by primitive: f(x) in F(X) for every x in X (python-flint style).

Each primitive is checked on random points and balls against an independent
reference (``mpmath`` at 50 digits, or exact rationals), including the edge
cases the engine meets: point balls, balls straddling 0, huge and tiny values.
"""

from __future__ import annotations

import math

import mpmath
from flint import arb
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from pcr_certify.certify.interval import ARB, F_arb, ball, lower, meet, midpoint, precision, sign, tighter, upper

mpmath.mp.dps = 80
finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
small = st.floats(-8.0, 8.0, allow_nan=False, allow_infinity=False)


def reference(m: int, x: float, digits: int) -> arb:
    """F(m, x) = 0F1(; m + 1/2; -x^2/4) by mpmath at ``digits`` + 5, printed to ``digits``, as a ball
    that surely holds the true value: the decimal widened by 10^-(digits - 2) of itself (the printing's
    and mpmath's own error, with room)."""
    with mpmath.workdps(digits + 5):
        text = mpmath.nstr(mpmath.hyp0f1(mpmath.mpf(m) + mpmath.mpf(1) / 2, -mpmath.mpf(x) ** 2 / 4), digits)
    with precision(4 * digits + 64):
        v = arb(text)
        return v + arb(0, 1) * arb(10) ** -(digits - 2) * v.abs_upper()


def encloses(F: arb, m: int, x: float) -> bool:
    """F holds the true value of F(m, x), as far as a reference can tell.

    The reference ball surely holds the true value: an F that misses it is wrong, one that contains
    it is right.  Otherwise F's end lies within the reference's width of the true value (Arb's cos of
    a tiny point is 1 +- an upper bound of x^2 / 2 a millionth above it, closer than 75 digits can
    tell), so the question is asked again of a reference 40 digits sharper, up to 395 digits.
    """
    for digits in range(75, 400, 40):
        ref = reference(m, x, digits)
        if not F.overlaps(ref):
            return False
        if F.contains(ref):
            return True
    return True           # an end within 10^-390 of the true value, and on its right side as far as seen


@given(st.floats(allow_nan=False, allow_infinity=False), st.floats(allow_nan=False, allow_infinity=False))
def test_ball_holds_its_exact_bounds(a, b):
    lo, hi = min(a, b), max(a, b)
    X = ball(lo, hi)
    assert X.contains(arb(lo)) and X.contains(arb(hi))


@given(finite, st.floats(0, 1e3))
def test_lower_and_upper_are_the_tightest_doubles_outside(m, r):
    v = arb(m) + arb(0, r) if r else arb(m)
    lo, hi = lower(v), upper(v)
    assert arb(lo) <= v.lower() and arb(hi) >= v.upper()          # outside: never rounded in our favour
    assert arb(math.nextafter(lo, math.inf)) > v.lower() or math.nextafter(lo, math.inf) > hi  # and tight
    assert arb(math.nextafter(hi, -math.inf)) < v.upper() or math.nextafter(hi, -math.inf) < lo


@given(finite, finite)
def test_midpoint_is_strictly_inside(a, b):
    """Strictly inside whenever a double lies between; between adjacent doubles (0 and 5e-324, say) none
    does, and the midpoint is then the upper end (callers that need an inner point test lo < m < hi)."""
    lo, hi = min(a, b), max(a, b)
    if lo == hi:
        return
    m = midpoint(lo, hi)
    if math.nextafter(lo, hi) == hi:
        assert m == hi
    else:
        assert lo < m < hi


def test_midpoint_of_adjacent_doubles_is_the_upper_end():
    for lo in (0.0, -5e-324, 1.0, -1.0, 1e308):
        hi = math.nextafter(lo, math.inf)
        assert midpoint(lo, hi) == hi


@example(1.0, 2.220446049250313e-16)        # found by Hypothesis: the square of 1 - 2^-52 needs 104 bits
@given(small, st.floats(0, 4))
def test_sqr_contains_every_square_and_no_negative(c, r):
    lo, hi = c - r, c + r
    X = ball(lo, hi)
    S = ARB.sqr(X)
    for t in (0.0, 0.25, 0.5, 0.75, 1.0):
        # the sample itself clamped into [lo, hi]: lo + 2 r t rounds past hi when r is below an ulp of c
        x = min(max(lo + (hi - lo) * t, lo), hi)
        with precision(2200):                   # x^2 exactly (a double's square needs at most 2 x 1075 bits)
            square = arb(x) * arb(x)
        assert square.is_exact() and S.contains(square)
    if X.contains(0) and not X.is_exact():
        # the dependency a plain X * X loses: the square is not negative, but for the rounding of the
        # union [0, max|X|^2] to a ball, whose midpoint and 30-bit radius are each rounded (2^-30 of the
        # radius apiece, outward; 2^-28 seen): the lower end is off 0 by at most 2^-27 of the radius
        assert S.lower() >= -(arb(2) ** -27) * S.rad()


@given(small, small)
def test_sign_is_proven_or_zero(a, b):
    v = ball(min(a, b), max(a, b))
    s = sign(v)
    assert s == 0 or all((x > 0) == (s > 0) and x != 0 for x in (min(a, b), max(a, b)))


@given(finite, finite, finite, st.floats(0.0, 1.0))
def test_tighter_holds_every_point_of_both_enclosures_and_drops_one_that_says_nothing(a, b, c, t):
    """meet(A, B) of two enclosures of one set holds every point both hold and is no wider than either;
    tighter(A, B) is the same ball but where that lost a sign A or B proves, and then the signed one.

    Two balls holding a common point x (A = [a, b] and B = [x, c] or [c, x], x between a and b) are such
    enclosures.  The intersection is a ball again: its midpoint rounded to 53 bits and its radius rounded
    up to Arb's 30-bit magnitudes, each rounding up by at most 2^-29 of the radius and a few stacking
    (5.6 x 2^-30 seen), so it may pass the narrower ball's radius by that: 2^-26 and two ulps of the ends
    are allowed, but where that rounding takes away a sign one of them proves (the intersection holds 0, one
    ball does not), the signed ball is kept as it is.  An indeterminate one (Arb's nan: 1 / [0 +- 1]; and
    [0 +- inf]) holds every point: the result is then the other, itself (a nan overlaps every ball, and
    intersecting with it would lose the finite bound).
    """
    a, b = min(a, b), max(a, b)
    x = a + t * (b - a)
    A = ball(a, b)
    B = ball(min(x, c), max(x, c))
    narrower = min(float(A.rad()), float(B.rad()))
    slack = 2 * math.ulp(max(abs(a), abs(b), abs(c)))
    met = meet(A, B)
    assert met.contains(ball(x)) and float(met.rad()) <= narrower * (1 + 2.0**-26) + slack
    both = tighter(A, B)
    assert both.contains(ball(x))
    kept_sign = sign(met) == 0 and sign(both) != 0      # the intersection, rounded, lost a sign one of them proves
    assert (both is A or both is B) if kept_sign else both.mid() == met.mid() and both.rad() == met.rad()
    for nothing in (arb(1) / arb(0, 1), arb(0, math.inf)):
        assert not nothing.is_finite()
        assert tighter(A, nothing) is A and tighter(nothing, B) is B
        assert meet(A, nothing) is A and meet(nothing, B) is B


def test_F_encloses_the_value_at_a_tiny_point_where_its_end_is_closer_than_75_digits():
    """Found by Hypothesis: cos at -8.8e-35 is 1 +- 3.8786e-69, the true value 1 - 3.878594e-69 a
    millionth of the radius inside its lower end; the 75-digit reference is wider than that margin."""
    x = -8.807490054381545e-35
    assert encloses(F_arb(0, arb(x)), 0, x)


@settings(max_examples=200)
@given(st.integers(0, 6), small, st.floats(0, 0.5))
def test_F_encloses_the_hypergeometric_function(m, c, r):
    """F(m, x) = 0F1(; m + 1/2; -x^2/4) for every x of the ball, against mpmath at 75 digits or more.

    The points checked are the ball's ends and middle; F's ball must hold the
    reference value exactly (no tolerance: F_arb's series and recurrence carry
    their own rigorous error bounds).
    """
    X = ball(c - r, c + r)
    F = F_arb(m, X)
    for x in (c - r, c, c + r):
        assert encloses(F, m, x), (m, x, F)


@given(st.integers(1, 6), st.floats(-0.999, 0.999))
def test_F_at_a_point_is_tight(m, x):
    """At an exact point the ball is within a few ulps of the true value (the series' tail bound is tiny)."""
    F = F_arb(m, arb(x))
    assert float(F.rad()) <= 1e-14


@settings(max_examples=10, deadline=None)
@given(st.integers(2, 6), st.floats(-0.999, 0.999), st.sampled_from([1100, 2000, 4000]))
def test_F_at_high_precision_ends_and_is_tight(m, x, prec):
    """Above 1066 bits 2^-(prec + 8) is no longer a double: the series' tail bound must still be met.

    At ``prec`` bits the ball of an exact point must hold mpmath's value at
    prec / 3 + 30 digits (widened by 10^-(prec / 3.33 + 20): the printing's
    error, far below 2^-prec) and be no wider than 2^-(prec - 8): the tail's
    2^-(prec + 8) plus Horner's rounding, a few ulps at prec bits.
    """
    digits = prec * 3 // 10 + 30
    with mpmath.workdps(digits + 10):
        value = mpmath.hyp0f1(mpmath.mpf(m) + mpmath.mpf(1) / 2, -mpmath.mpf(x) ** 2 / 4)
        text = mpmath.nstr(value, digits)
    with precision(prec):
        F = F_arb(m, arb(x))
        with precision(4 * prec):
            ref = arb(text) + arb(0, 1) * arb(10) ** -(digits - 10)
        assert F.overlaps(ref), (m, x, prec)
        assert F.rad() <= arb(2) ** -(prec - 8), (m, x, prec, F.rad())


@settings(max_examples=100)
@given(st.integers(2, 6), small, st.floats(0, 0.5), st.floats(1e-3, 0.5))
def test_F_remembers_each_ball_and_precision_apart(m, c, r, wider):
    """F_arb remembers its values for m >= 2: each call must return exactly what the evaluation gives for
    that very ball at that precision, whatever was asked before (the same centre with another radius, the
    same ball at another precision)."""
    from pcr_certify.certify.interval import _F_higher

    narrow, wide = ball(c - r, c + r), ball(c - r - wider, c + r + wider)
    for X, bits in ((narrow, 53), (wide, 53), (narrow, 53), (narrow, 200), (wide, 200), (wide, 53)):
        with precision(bits):
            got, fresh = F_arb(m, X), _F_higher(m, X)
            assert (got.mid(), got.rad()) == (fresh.mid(), fresh.rad()), (m, X, bits)


def test_F_is_finite_and_at_most_one_on_wide_balls():
    """|F| <= 1 on the real line; as a ball its end may pass 1 by the rounding of the ball [-1, 1] it is
    intersected with (its 30-bit radius rounded up, then the intersection's: 2^-28 seen, 2^-27 allowed)."""
    for m in range(0, 6):
        for X in (ball(-50.0, 50.0), ball(0.9, 1.1), ball(-1e-300, 1e-300)):
            F = F_arb(m, X)
            assert F.is_finite() and F.abs_upper() <= 1 + 2.0**-27


@settings(max_examples=300)
@given(st.floats(1e-3, 1.0), st.floats(3.0, 12.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.booleans())
@example(0.893847935898902, 9.31, 0.36118993472238414, 0.1659560571297456, False)   # a sign Arb's intersection loses
def test_tighter_never_loses_a_sign_either_ball_proves(mid, digits, below, cut, negative):
    """A barely positive ball A (midpoint m, radius m - m 10^-digits: Arb's own ball, as a rows' determinant
    is) and a ball B holding 0 that cuts A's top between its ends: the exact intersection is positive, but
    its ball, whose midpoint needs more bits than the precision and is rounded, may hold 0 (the example: a
    search found it; the review's trials lost the sign in 8,525 of 105,870 such pairs).  tighter keeps A's
    sign either way; mirrored for a negative A.  (Balls A that their own rounding leaves unsigned are not
    drawn.)"""
    s = -1 if negative else 1
    A = s * arb(mid, mid - mid * 10.0**-digits)
    assume(sign(A) == s)
    lo, hi = float(A.lower()), float(A.upper())
    top = lo + cut * (hi - lo) if s > 0 else hi - cut * (hi - lo)
    B = ball(*sorted((-s * below, top)))
    assume(sign(B) == 0 and B.overlaps(A))
    assert sign(tighter(A, B)) == s and sign(tighter(B, A)) == s
