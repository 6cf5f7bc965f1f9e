"""The generated evaluators: reproducible, cheap to import, float and Arb in agreement.

The float (numpy) and interval (Arb) evaluators are one generated text run
over two back ends.  These properties hold them to each other: the Arb ball
of a point or a box must contain the float values at that point or at
points drawn inside the box, including curvatures within 1e-12 of 0 and at
+-k_max, where the sinc forms must keep both finite and tight.

The float values are allowed exactly their own rounding: tests.bounds.TRACKED
evaluates what NUMPY evaluates (the test asserts the values are identical) and
bounds the distance of each value to the exact one rigorously.  The exact value
lies in the ball, so the float lies in the ball widened by that bound; the
containment is decided in Arb, with no float conversion of the ball.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from flint import arb
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from pcr_certify.certify.interval import ARB, ball, precision
from pcr_certify.symbolic import codegen
from pcr_certify.symbolic.designs import DESIGNS
from pcr_certify.symbolic.numeric import NUMPY, leg_function

from tests.bounds import Rounded, tracked
from tests.helpers import reference_robot
from tests.strategies import cases

LEG_FUNCTIONS = ["closure", "closure_gradient", "closure_hessian", "closure_jet", "row_entry", "joint_points"]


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


def float_in(value: Rounded, enclosure: arb) -> bool:
    """The float lies in the ball widened by its own rounding bound (the exact value it rounds is in the ball)."""
    return (enclosure + arb(0, value.e)).contains(arb(value.v))


def float_values(f, point, params, same_as_numpy: bool = False) -> tuple[Rounded, ...]:
    """NUMPY's values of f at the point, with their rounding bounds (asserted to be NUMPY's, if asked)."""
    values = tracked(f, *point, *params)
    if same_as_numpy:
        assert tuple(float(v) for v in as_tuple(f(NUMPY, *point, *params))) == tuple(v.v for v in values)
    return values


def test_committed_module_is_what_the_model_generates():
    assert codegen.GENERATED.read_text() == codegen.generate()


def test_evaluators_import_without_sympy():
    # import cost stays low because the derivation never runs at import
    code = ("import sys, pcr_certify.symbolic.numeric, pcr_certify.symbolic.postures, pcr_certify.certify.interval,"
            " pcr_certify.regions.robot_file;"
            "assert 'sympy' not in sys.modules, sorted(m for m in sys.modules if 'sympy' in m)[:3]")
    subprocess.run([sys.executable, "-c", code], check=True)


curvature_at = st.sampled_from(["random", "zero", "near-zero", "+kmax", "-kmax"])


def pick_k(draw_kind, k_random, kmax):
    return {"random": k_random, "zero": 0.0, "near-zero": 1e-12 * math.copysign(1, k_random),
            "+kmax": kmax, "-kmax": -kmax}[draw_kind]


@pytest.mark.parametrize("word", list(DESIGNS))
@settings(max_examples=25)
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
        floats = float_values(f, point, params, same_as_numpy=True)
        balls = as_balls(f(ARB, *(ball(v) for v in point), *(ball(p) for p in params)))
        for v, e in zip(floats, balls):
            assert e.is_finite(), (name, point)
            assert float_in(v, e), (name, point, v, e)


@pytest.mark.parametrize("word", list(DESIGNS))
@settings(max_examples=20)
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
            for v, e in zip(float_values(f, point, params), enclosure):
                assert float_in(v, e), (name, box, point, v, e)


TIGHT = 4   # an enclosure within 4 times the true range costs the search at most 2 bisections per axis
BITS = 128  # working precision of the tightness test: Arb's own rounding, < 2^-120 (1 + |value|), is then negligible


@pytest.mark.parametrize("word", list(DESIGNS))
@pytest.mark.parametrize("where", ["zero", "+kmax", "-kmax"])
def test_enclosures_stay_tight_at_zero_and_full_circle_curvature(word, where):
    """A box 2e-8 wide around k = 0 or +-k_max gives balls ~1e-8 wide, never blow-ups.

    The true range: f over the box lies within e_w of f(centre), where e_w is the tracked
    error bound with every input carrying its half-width w (the propagation is rigorous:
    products keep their second-order term, sin and cos are 1-Lipschitz, F(m, .) is
    |x| / (2m + 1)-Lipschitz).  A natural interval extension propagates radii by the same
    rules, so without a blow-up its radius is about e_w, plus its own rounding, which at
    BITS bits is below 2^-120 (1 + |value|) for the few hundred operations of a function.
    The sinc forms must keep the radius within TIGHT times e_w plus that rounding.  A blow-up
    (a division by k near 0, the [-1, 1] fallback of F) is orders of magnitude beyond.
    """
    robot = reference_robot(word)
    leg = robot.legs[0]
    kmax = leg.k_range[1]
    k = {"zero": 0.0, "+kmax": kmax, "-kmax": -kmax}[where]
    w = 1e-8
    box = [(v - w, v + w) for v in (0.01, -0.005, 0.1)] + [(min(k - w, kmax), min(k + w, kmax))]
    centre = [0.5 * (lo + hi) for lo, hi in box]       # exact: the bounds are a few ulp from each other
    params = [ball(p) for p in leg.parameters()]
    for name in functions_of(word):
        f = leg_function(word, name)
        spread = tracked(f, *(Rounded(c, c - lo) for c, (lo, _) in zip(centre, box)), *leg.parameters())
        with precision(BITS):
            enclosure = as_balls(f(ARB, *(ball(lo, hi) for lo, hi in box), *params))
        for e, s in zip(enclosure, spread):
            rounding = 2.0 ** -120 * (1 + abs(float(e.mid())))
            assert e.is_finite() and float(e.rad()) <= TIGHT * s.e + rounding, (name, e, s)


@pytest.mark.parametrize("word", list(DESIGNS))
@settings(max_examples=25)
@given(data=st.data())
def test_leg_closure_is_its_gradients_first_output_and_the_closure_at_the_poses_leg_coordinates(word, data):
    """g~(w, k) alone (the kernel's centre value) is one value with g~ as its gradient's first output, and
    with the pose closure: g(pose, k) = g~(w(pose), k), the identity every leg box's cells rest on
    (``symbolic.model`` derives the two separately, g~ with each rotated axis normal at one angle).

    At the leg coordinates of a drawn pose and a drawn curvature, all at 128 bits: the balls must meet
    pairwise (each holds the exact value; they are about 1e-38 wide here, so a wrong identity fails unless
    its error is below that at every draw), and the finite-difference test of test_derivatives ties the
    value to the gradient only up to a constant.  (The second failed once with the normal of 3-PRF's
    closure at sigma + w2 + psi instead of sigma - w2 - psi.)
    """
    from pcr_certify.symbolic._generated import LEGS

    case = data.draw(cases(word))
    leg = case.robot.legs[data.draw(st.integers(0, 2))]
    fns = LEGS[word]
    kmax = leg.k_range[1]
    k = pick_k(data.draw(curvature_at), data.draw(st.floats(-kmax, kmax)), kmax)
    params = [ball(p) for p in leg.parameters()]
    with precision(128):
        pose = [ball(v) for v in case.pose]
        w = as_balls(fns.leg_coordinates(ARB, *pose, *params))
        value = as_balls(fns.leg_closure(ARB, *w, ball(k), *params))[0]
        first = as_balls(fns.leg_closure_gradient(ARB, *w, ball(k), *params))[0]
        on_pose = as_balls(fns.closure(ARB, *pose, ball(k), *params))[0]
    assert value.overlaps(first), (word, case.pose, k, value, first)
    assert value.overlaps(on_pose), (word, case.pose, k, value, on_pose)
