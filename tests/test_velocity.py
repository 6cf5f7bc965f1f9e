"""J t = K kdot (paper Eq. 7) against a fourth-order central difference of a tracked posture.

Along a smooth platform motion pose(t) = pose0 + t w + t^2 curl, a leg's posture k(t) is the
root of g(pose(t), k) = 0 through the drawn root k0 at t = 0, followed by Newton's method.
Differentiating g(pose(t), k(t)) = 0 at t = 0 gives grad_pose g . w + g_k k'(0) = 0, that is
J_i . w = k_i k'(0) with J_i = c grad_pose g and k_i = -c g_k.  The test computes k'(0) by

    kdot = (8 (k(h) - k(-h)) - (k(2h) - k(-2h))) / (12 h)

and asserts J_i(k(0)) . w = k_i(k(0)) kdot within a bound made of three parts, each derived
from the computation and none a guess:

1. *The branch and its derivatives* (a Rouché certificate, in Arb's complex balls).  With
   c = g_k(pose0, k0), a radius r with ``|g(0, k0)| + r max_{|k - k0| <= r} |g_k(0, k) - c| < |c| r``
   makes g(0, .) have exactly one zero in the disc |k - k0| < r (it is then closer to
   c (k - k0) than |c| r on the circle), and ``|g(0, k)| >= m_r`` there, m_r the margin.  A radius
   rho with ``rho max |d/dt g(pose(t), k)| < m_r`` over |t| <= rho and the k-disc makes
   g(pose(t), .) keep exactly one, simple, zero k(t) in the disc for every complex |t| <= rho:
   k(t) is analytic there and |k(t) - k0| < r.  Cauchy's estimate then bounds its fifth
   derivative on |t| <= 2h: ``|k^(5)| <= 5! r rho / (rho - 2h)^6``.  No r or rho is found
   (halving from a start taken from g_kk and d/dt g) only near a fold, where the branch
   is not smooth on any scale the floats resolve: such cases are excluded, the stated
   condition being that a certificate with r >= 1e6 |g(0, k0)| / |c| exists.

2. *Truncation.*  Taylor's theorem with Lagrange remainders at +-h and +-2h gives
   ``|kdot - k'(0)| <= (8 * 2 + 32 * 2) h^5 max|k^(5)| / (120 * 12 h) = h^4 max|k^(5)| / 18``.

3. *Rounding.*  Every float is tracked (tests.bounds.TRACKED: NUMPY's value and a rigorous
   bound on its error).  The path pose(t) is computed in floats and carries its rounding.
   Newton stops when |g| is at its rounding floor (the tracked error of g at that point,
   computed from the terms' magnitudes), and the tracked root's error is then bounded a
   posteriori: ``|k_float(t) - k(t)| <= (|g(t, k_float)| + e(g)) / min |g_k|``, the minimum
   over the certified polydisc (the mean value theorem on the real segment between the
   two).  That error enters kdot through the stencil, and J_i and k_i (evaluated at
   k_float(0), not at k(0)) through their Lipschitz bounds in k; the row and entry products
   are tracked alike.  The assertion: the two sides' exact values can be equal,
   ``|lhs - rhs| <= e(lhs) + e(rhs)``, with kdot's error including the truncation bound.

The step h minimises truncation plus rounding: ``h = rho (e_k / (18 r))^(1/5)`` roughly
(``6.7 r h^4 / rho^5`` against ``1.5 e_k / h``), rounded down to a power of two so that
+-h and +-2h are exact.
"""

from __future__ import annotations

import math

import pytest
from flint import acb, arb, ctx
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from pcr_certify.certify.interval import ARB
from pcr_certify.symbolic.designs import DESIGNS
from pcr_certify.symbolic.numeric import NUMPY, leg_function

from tests.bounds import COMPLEX, GROW, Rounded, cauchy, tracked, upper, within
from tests.strategies import cases, leg_closing_at

NEWTON_STEPS = 60


def path(pose0, w, curl, t):
    """pose(t) = pose0 + t w + t^2 curl, for Rounded t (floats, with the rounding tracked) or acb t."""
    return tuple(p + t * a + t * t * c for p, a, c in zip(pose0, w, curl))


def lower_abs(z) -> float:
    """A double <= |z| for every point of the complex box z: |z| >= max(|Re z|, |Im z|) (0 if it may hold 0)."""
    z = acb(z)
    lo = max(float(z.real.abs_lower()), float(z.imag.abs_lower()))
    return max(0.0, math.nextafter(lo, 0.0))


def branch_certificate(leg, pose0, w, curl, k0):
    """(r, rho, gk_min) of the Rouché argument (module docstring, part 1), or None."""
    grad = leg_function(leg.word, "closure_gradient")
    hess = leg_function(leg.word, "closure_hessian")
    params = leg.parameters()
    old = ctx.prec
    ctx.prec = 64
    try:
        g0, *gp, c = grad(NUMPY, *pose0, k0, *params)
        c = float(c)
        if c == 0:
            return None
        at_k0 = ARB_point(grad, (*pose0, k0), params)
        residual = upper(abs(at_k0[0]))               # |g(0, k0)|, the drawn root's own inexactness
        gkk = abs(float(hess(NUMPY, *pose0, k0, *params)[9]))
        r = min(abs(c) / (4 * gkk) if gkk > 0 else math.inf, 1.0 / leg.link_length)
        floor_r = 1e6 * residual / abs(c)
        for _ in range(200):
            if r < floor_r:
                return None
            K = acb(arb(k0, r), arb(0, r))            # a square holding the disc |k - k0| <= r
            spread = upper(abs(acb(grad(COMPLEX, *(acb(p) for p in pose0), K, *map(acb, params))[4]) - c))
            margin = abs(c) * r - residual - r * spread
            if margin > 0:
                break
            r /= 2
        else:
            return None
        speed = abs(sum(float(a) * b for a, b in zip(gp, w)))   # d/dt g at (0, k0)
        rho = margin / speed if speed > 0 else 1.0            # halved below until the condition holds
        for _ in range(200):
            T = acb(arb(0, rho), arb(0, rho))
            P = path([acb(p) for p in pose0], w, curl, T)
            _, gx, gy, gphi, gk = grad(COMPLEX, *P, K, *map(acb, params))
            dgdt = gx * (w[0] + 2 * T * curl[0]) + gy * (w[1] + 2 * T * curl[1]) + gphi * (w[2] + 2 * T * curl[2])
            gk_min = lower_abs(gk)
            if rho * upper(abs(acb(dgdt))) < margin and gk_min > 0:
                return r, rho, gk_min
            rho /= 2
        return None
    finally:
        ctx.prec = old


def ARB_point(f, point, params):
    return f(ARB, *(arb(v) for v in point), *(arb(p) for p in params))


def track(leg, pose0, w, curl, t: float, gk_min: float, k_start: float) -> Rounded:
    """The root at pose(t) by Newton from k_start, stopped at g's rounding floor; with its error bound."""
    closure = leg_function(leg.word, "closure")
    grad = leg_function(leg.word, "closure_gradient")
    params = leg.parameters()
    pose = path(pose0, w, curl, Rounded(t))              # Rounded: the float pose and its rounding
    floats = [p.v for p in pose]
    k = k_start
    for _ in range(NEWTON_STEPS):
        g, *_, gk = grad(NUMPY, *floats, k, *params)
        (value,) = tracked(closure, *pose, k, *params)
        if abs(value.v) <= value.e or gk == 0:        # at the rounding floor: no digit left to gain
            break
        k = float(k - g / gk)
    (value,) = tracked(closure, *pose, k, *params)
    return Rounded(k, (abs(value.v) + value.e) / gk_min * GROW)


def check_motion(leg, pose0, w, curl, k0):
    """The assertion of the module docstring; returns (lhs, rhs) or None where no certificate exists."""
    certificate = branch_certificate(leg, pose0, w, curl, k0)
    if certificate is None:
        return None
    r, rho, gk_min = certificate
    floor = tracked(leg_function(leg.word, "closure"), *pose0, k0, *leg.parameters())[0].e
    e_k = 2 * floor / gk_min
    h = 2.0 ** math.floor(math.log2(min(rho / 8, rho * (1.5 * e_k / (26.7 * r)) ** 0.2 if e_k > 0 else rho / 8)))
    ks = {0.0: track(leg, pose0, w, curl, 0.0, gk_min, k0)}
    for side in (1, -1):                                  # continuation: each step starts from the last root
        k = ks[0.0]
        for t in (side * h, 2 * side * h):
            ks[t] = k = track(leg, pose0, w, curl, t, gk_min, k.v)
    for t, kt in ks.items():
        assert abs(kt.v - k0) + kt.e < r, ("Newton left the certified disc", t, kt, k0, r)
    kdot = (8 * (ks[h] - ks[-h]) - (ks[2 * h] - ks[-2 * h])) / (12 * h)
    truncation = h ** 4 / 18 * cauchy(r, rho, 5, 2 * h)
    kdot = Rounded(kdot.v, (kdot.e + truncation) * GROW)
    j1, j2, j3, entry = tracked(leg_function(leg.word, "row_entry"), *pose0, ks[0.0], *leg.parameters())
    lhs = j1 * w[0] + j2 * w[1] + j3 * w[2]
    rhs = entry * kdot
    return lhs, rhs


@pytest.mark.parametrize("word", list(DESIGNS))
@settings(max_examples=30)
@given(data=st.data())
def test_J_t_equals_K_kdot_along_a_motion(word, data):
    case = data.draw(cases(word))
    i = data.draw(st.integers(0, 2))
    leg, k0 = case.robot.legs[i], case.k0[i]
    unit = st.floats(-1, 1)
    w = (data.draw(unit) * 0.01, data.draw(unit) * 0.01, data.draw(unit) * 0.1)
    curl = (data.draw(unit) * 0.01, data.draw(unit) * 0.01, data.draw(unit) * 0.1)
    result = check_motion(leg, case.pose, w, curl, k0)
    assume(result is not None)     # near a fold: no certified smooth branch (module docstring, part 1)
    lhs, rhs = result
    assert within(lhs, rhs), (lhs, rhs)


def test_the_tiny_motion_of_issue_15():
    """The case of issue 15: an FRP leg, pose (0, 0, 2^-23), link_angle 0.125, k0 = 1, a motion of 1e-9.

    Both sides are ~1e-9 and differ by ~4e-13, which a relative bound of 1e-6 could not
    hold; the derived bound does, and a wrong k_i (here scaled by 1 + 1e-3) still fails.
    """
    pose = (0.0, 0.0, 1.192092896e-07)
    leg = leg_closing_at("FRP", pose, l=0.125, k0=1.0, b=(0.03, -0.01), beta=0.4, psi=0.125, sigma=0.7)
    w, curl = (1e-9, -2e-9, 3e-9), (0.0, 1e-9, 0.0)
    lhs, rhs = check_motion(leg, pose, w, curl, 1.0)
    assert within(lhs, rhs), (lhs, rhs)
    assert not within(lhs, Rounded(rhs.v * (1 + 1e-3), rhs.e)), (lhs, rhs)
