"""The generated evaluators: reproducible, cheap to import, float and Arb in agreement.

The float (numpy) and interval (Arb) evaluators are one generated text run
over two back ends.  These properties hold them to each other: the Arb ball
of a point or a box must contain the float values at that point or at
points drawn inside the box, including curvatures within 1e-12 of 0 and at
+-k_max, where the sinc forms must keep both finite and tight.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from flint import arb
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pcr_certify.certify.interval import ARB, ball
from pcr_certify.symbolic import codegen
from pcr_certify.symbolic.designs import DESIGNS
from pcr_certify.symbolic.numeric import NUMPY, leg_function

from tests.helpers import reference_robot
from tests.strategies import cases

LEG_FUNCTIONS = ["closure", "closure_gradient", "closure_hessian", "row_entry", "joint_points"]


def functions_of(word):
    names = list(LEG_FUNCTIONS)
    if DESIGNS[word].prismatic:
        names.append("stroke_gradient")
    return names


def as_tuple(v):
    return v if isinstance(v, tuple) else (v,)


def as_balls(v):
    """Generated outputs that are constants (a Hessian's 2, say) come back as ints."""
    return tuple(e if isinstance(e, arb) else arb(e) for e in as_tuple(v))


def float_in(value: float, enclosure, slack: float) -> bool:
    """value lies in the ball, up to `slack` for the float evaluation's own rounding."""
    mid, rad = float(enclosure.mid()), float(enclosure.rad())
    return abs(value - mid) <= rad * (1 + 1e-12) + slack


def test_committed_module_is_what_the_model_generates():
    assert codegen.GENERATED.read_text() == codegen.generate()


def test_evaluators_import_without_sympy():
    # import cost stays low because the derivation never runs at import
    code = ("import sys, symbolic.numeric, symbolic.postures, certify.interval, regions.robot_file;"
            "assert 'sympy' not in sys.modules, sorted(m for m in sys.modules if 'sympy' in m)[:3]")
    subprocess.run([sys.executable, "-c", code], check=True)


curvature_at = st.sampled_from(["random", "zero", "near-zero", "+kmax", "-kmax"])


def pick_k(draw_kind, k_random, kmax):
    return {"random": k_random, "zero": 0.0, "near-zero": 1e-12 * math.copysign(1, k_random),
            "+kmax": kmax, "-kmax": -kmax}[draw_kind]


@pytest.mark.parametrize("word", list(DESIGNS))
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_arb_ball_of_a_point_contains_the_float_value(word, data):
    case = data.draw(cases(word))
    leg = case.robot.legs[data.draw(st.integers(0, 2))]
    kmax = leg.k_range[1]
    k = pick_k(data.draw(curvature_at), data.draw(st.floats(-kmax, kmax)), kmax)
    point = (*case.pose, k)
    params = leg.parameters()
    for name in functions_of(word):
        f = leg_function(word, name)
        floats = as_tuple(f(NUMPY, *point, *params))
        balls = as_balls(f(ARB, *(ball(v) for v in point), *(ball(p) for p in params)))
        for v, e in zip(floats, balls):
            assert e.is_finite(), (name, point)
            assert float_in(float(v), e, 1e-10 * (1 + abs(float(v)))), (name, point, v, e)


@pytest.mark.parametrize("word", list(DESIGNS))
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_arb_ball_of_a_box_contains_the_float_values_inside_it(word, data):
    case = data.draw(cases(word))
    leg = case.robot.legs[0]
    kmax = leg.k_range[1]
    kc = pick_k(data.draw(curvature_at), data.draw(st.floats(-kmax, kmax)), kmax)
    widths = [data.draw(st.floats(0, 0.02)) for _ in range(3)] + [data.draw(st.floats(0, 2.0))]
    centre = (*case.pose, kc)
    box = [(c - w / 2, c + w / 2) for c, w in zip(centre, widths)]
    box[3] = (max(box[3][0], -kmax), min(box[3][1], kmax))
    assume(box[3][0] <= box[3][1])
    params = leg.parameters()
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    samples = [[rng.uniform(lo, hi) if hi > lo else lo for lo, hi in box] for _ in range(16)]
    samples += [[lo for lo, _ in box], [hi for _, hi in box]]  # two corners, exactly
    for name in functions_of(word):
        f = leg_function(word, name)
        enclosure = as_balls(f(ARB, *(ball(lo, hi) for lo, hi in box), *(ball(p) for p in params)))
        for point in samples:
            for v, e in zip(as_tuple(f(NUMPY, *point, *params)), enclosure):
                assert float_in(float(v), e, 1e-12 * (1 + abs(float(v)))), (name, box, point, v, e)


@pytest.mark.parametrize("word", list(DESIGNS))
@pytest.mark.parametrize("where", ["zero", "+kmax", "-kmax"])
def test_enclosures_stay_tight_at_zero_and_full_circle_curvature(word, where):
    """A box 1e-8 wide around k = 0 or +-k_max gives balls ~1e-8 wide, never blow-ups."""
    robot = reference_robot(word)
    leg = robot.legs[0]
    kmax = leg.k_range[1]
    k = {"zero": 0.0, "+kmax": kmax, "-kmax": -kmax}[where]
    w = 1e-8
    box = [(v - w, v + w) for v in (0.01, -0.005, 0.1)] + [(min(k - w, kmax), min(k + w, kmax))]
    params = [ball(p) for p in leg.parameters()]
    for name in functions_of(word):
        for e in as_balls(leg_function(word, name)(ARB, *(ball(lo, hi) for lo, hi in box), *params)):
            assert e.is_finite() and float(e.rad()) < 1e-5, (name, e)
