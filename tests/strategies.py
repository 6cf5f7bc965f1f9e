"""Hypothesis strategies: valid robots of every design, with a pose they reach.

A robot is built backwards so that the pose is reachable by construction:
draw the pose, each leg's platform point, link, and one curvature ``k0``,
then place the base point ``a`` where that leg closes at ``k0``.  The
construction uses plain ``math`` (the constant-curvature arc of Eq. 1), not
the code under test, so ``k0`` is an independent witness of one root.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hypothesis import strategies as st
from pcr_certify.symbolic.designs import DESIGNS
from pcr_certify.symbolic.robot import Leg, Robot

WORDS = tuple(DESIGNS)


def rot(t, v):
    c, s = math.cos(t), math.sin(t)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


def add(*vs):
    return (sum(v[0] for v in vs), sum(v[1] for v in vs))


def scale(c, v):
    return (c * v[0], c * v[1])


def _sinc(t: float) -> float:
    return math.sin(t) / t if t else 1.0


def arc_tip(l, k):
    """Eq. 1, u1(k) = [(1 - cos lk)/k, sin(lk)/k], in a form without cancellation.

    1 - cos(lk) = 2 sin(lk/2)^2, and with t = lk the components are l (t/2) sinc(t/2)^2 and
    l sinc(t): every operation is then a product, a quotient or a correctly rounded sin, so each
    component is within a few ulp of the exact arc (the textbook form loses all digits of the
    first component once (lk)^2 / 2 is below the rounding of cos).  Dividing by k instead of t
    lost the second component's digits where lk is subnormal: sin(lk) / k with lk rounded to a
    few bits put a leg built at k = 2.2e-313 2.7e-11 of its length too far to close.  At k = 0
    the limit (0, l).
    """
    t = l * k
    return (l * (t / 2) * _sinc(t / 2) ** 2, l * _sinc(t))


@dataclass(frozen=True)
class Case:
    robot: Robot
    pose: tuple[float, float, float]
    k0: tuple[float, float, float]  # one known root per leg


finite = dict(allow_nan=False, allow_infinity=False)


def leg_closing_at(word: str, pose, *, l, k0, b, beta, psi=None, sigma=None, rigid_length=None, stroke=0.0) -> Leg:
    """The leg of design ``word`` with link length l, platform point b and angles psi, sigma whose
    base point a is placed so that it closes at ``pose`` with curvature k0.

    beta is the direction of the last piece that closes the chain (the chord of an RFR leg, the
    rigid link of FRR and RRF); for the prismatic designs the slider sits at ``stroke``.
    """
    d = DESIGNS[word]
    x, y, phi = pose
    B = add((x, y), rot(phi, b))
    e_beta = (math.cos(beta), math.sin(beta))
    u1 = arc_tip(l, k0)
    q1 = psi if d.link_frame == "base" else (phi + psi if psi is not None else None)
    if word == "RFR":
        a = add(B, scale(-math.hypot(*u1), e_beta))
    else:
        tip = rot(q1, u1)
        if word == "FRR":
            a = add(B, scale(-1, tip), scale(-rigid_length, e_beta))
        elif word == "RRF":
            a = add(B, tip, scale(-rigid_length, e_beta))
        else:
            if d.prismatic == "platform":
                axis = rot(phi + sigma, (1.0, 0.0))
            elif d.prismatic == "base":
                axis = rot(sigma, (1.0, 0.0))
            else:
                axis = rot(q1 - l * k0 + sigma, (1.0, 0.0))
            sign = +1 if word in ("RFP", "RPF", "PRF") else -1   # B - a +- tip lies along the axis
            a = add(B, scale(sign, tip), scale(-stroke, axis))
    return Leg(word, a=a, b=b, link_length=l, link_angle=psi, rigid_length=rigid_length, prismatic_angle=sigma)


@st.composite
def legs_through(draw, word: str, pose):
    """One leg of design ``word`` that closes at ``pose`` with a drawn curvature k0."""
    d = DESIGNS[word]
    l = draw(st.floats(0.05, 0.2, **finite))
    kmax = 2 * math.pi / l
    k0 = draw(st.floats(-0.95 * kmax, 0.95 * kmax, **finite))
    rb = draw(st.floats(0.0, 0.06, **finite))
    tb = draw(st.floats(-math.pi, math.pi, **finite))
    b = (rb * math.cos(tb), rb * math.sin(tb))
    psi = draw(st.floats(-math.pi, math.pi, **finite)) if d.link_frame != "free" else None
    sigma = draw(st.floats(-math.pi, math.pi, **finite)) if d.prismatic else None
    beta = draw(st.floats(-math.pi, math.pi, **finite))
    Lr = draw(st.floats(0.05, 0.15, **finite)) if d.has_rigid_length else None
    s = draw(st.floats(-0.1, 0.1, **finite))
    leg = leg_closing_at(word, pose, l=l, k0=k0, b=b, beta=beta, psi=psi, sigma=sigma, rigid_length=Lr, stroke=s)
    return leg, k0


@st.composite
def cases(draw, word: str | None = None):
    """A valid robot of one design, a pose it reaches, and one root per leg."""
    word = word or draw(st.sampled_from(WORDS))
    pose = (draw(st.floats(-0.05, 0.05, **finite)), draw(st.floats(-0.05, 0.05, **finite)),
            draw(st.floats(-0.6, 0.6, **finite)))
    legs, ks = zip(*(draw(legs_through(word, pose)) for _ in range(3)))
    box = tuple((v - 0.1, v + 0.1) for v in pose)
    return Case(Robot(word, tuple(legs), pose, box), pose, tuple(ks))
