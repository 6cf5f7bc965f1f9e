"""J t = K kdot (paper Eq. 7) against central finite differences of a tracked posture.

Along a smooth platform motion pose(t), each leg's posture is followed by
continuation (Newton from the previous curvature), and dk/dt is taken by
central differences; the derived row of J and entry of K must then satisfy
J_i . dpose/dt = k_i dk_i/dt to finite-difference accuracy.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pcr_certify.symbolic.designs import DESIGNS
from pcr_certify.symbolic.numeric import NUMPY, leg_function

from tests.strategies import cases


def motion(pose0, w, curl):
    """pose(t) = pose0 + t w + t^2 curl: a smooth, not straight, path."""
    return lambda t: tuple(p + t * a + t * t * c for p, a, c in zip(pose0, w, curl))


def track(leg, path, k0, ts):
    """Continue the root k0 at t = 0 along the path by Newton steps."""
    grad = leg_function(leg.word, "closure_gradient")
    params = leg.parameters()
    ks, k = {}, k0
    for t in ts:
        for _ in range(50):
            g, *_, gk = grad(NUMPY, *path(t), k, *params)
            step = g / gk
            k -= step
            if abs(step) <= 1e-15 * max(1.0, abs(k)):
                break
        ks[t] = k
    return ks


@pytest.mark.parametrize("word", list(DESIGNS))
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_J_t_equals_K_kdot_along_a_motion(word, data):
    case = data.draw(cases(word))
    i = data.draw(st.integers(0, 2))
    leg, k0 = case.robot.legs[i], case.k0[i]
    unit = st.floats(-1, 1)
    w = (data.draw(unit) * 0.01, data.draw(unit) * 0.01, data.draw(unit) * 0.1)
    curl = (data.draw(unit) * 0.01, data.draw(unit) * 0.01, data.draw(unit) * 0.1)
    assume(math.hypot(*w) > 1e-4)
    *_, gk = leg_function(word, "closure_gradient")(NUMPY, *case.pose, k0, *leg.parameters())
    assume(abs(gk) > 1e-4)  # a regular posture: the branch is a smooth function of t
    h = 1e-5
    path = motion(case.pose, w, curl)
    ks = track(leg, path, k0, [0.0, h, -h, 2 * h, -2 * h])
    # fourth-order central difference: error O(h^4 k''''), well below the tolerance
    kdot = (8 * (ks[h] - ks[-h]) - (ks[2 * h] - ks[-2 * h])) / (12 * h)
    j1, j2, j3, entry = leg_function(word, "row_entry")(NUMPY, *case.pose, ks[0.0], *leg.parameters())
    lhs = j1 * w[0] + j2 * w[1] + j3 * w[2]
    rhs = entry * kdot
    scale = abs(j1 * w[0]) + abs(j2 * w[1]) + abs(j3 * w[2]) + abs(rhs)
    # the tracked k carries ~1e-15 relative rounding, amplified by 1/h in kdot
    noise = abs(entry) * 1e-15 * max(1.0, abs(k0)) / h * 10
    assert abs(lhs - rhs) <= 1e-6 * scale + noise, (lhs, rhs)
