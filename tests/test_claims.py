"""The paper's Section 4 claims: every direct proof held to independent plain-math floats, every symbolic
check shown to fail on an altered expression, the verdicts on a certified map, and the command."""

from __future__ import annotations

import json
import math

import pytest
import sympy as sp
from pcr_certify.certify.box import Box
from pcr_certify.cli import main
from pcr_certify.jobs import certify_robot
from pcr_certify.regions import claims as C
from pcr_certify.regions.mapfile import write_map
from pcr_certify.symbolic.postures import leg_roots

from tests.helpers import EXAMPLES, reference_robot
from tests.test_fk import arc, rot
from tests.test_fk import closure as closure_rfr_frr_fpr


def closure(leg, pose, k):
    """kinematics.md's closures in plain math (RFR, FRR, FPR from test_fk; RFP and PFR here)."""
    if leg.word not in ("RFP", "PFR"):
        return closure_rfr_frr_fpr(leg, pose, k)
    x, y, phi = pose
    B = tuple(p + q for p, q in zip((x, y), rot(phi, leg.b)))
    axis = (math.cos(leg.prismatic_angle), math.sin(leg.prismatic_angle))
    if leg.word == "RFP":                       # (Q n0)^T (B - a + Q1 u1), Q1 = Q R(psi)
        n = rot(phi, (-axis[1], axis[0]))
        tip = rot(phi + leg.link_angle, arc(leg.link_length, k))
        v = (B[0] - leg.a[0] + tip[0], B[1] - leg.a[1] + tip[1])
    else:                                       # n^T (B - a - Q1 u1), Q1 = R(psi)
        n = (-axis[1], axis[0])
        tip = rot(leg.link_angle, arc(leg.link_length, k))
        v = (B[0] - leg.a[0] - tip[0], B[1] - leg.a[1] - tip[1])
    return n[0] * v[0] + n[1] * v[1]


def k_entry(leg, pose, k, h=1e-6):
    """k_i = -c dg/dk by central differences (c = 1/2 for RFR, FRR, RRF; 1 otherwise); error ~ h^2 g''' + eps g / h."""
    c = 0.5 if leg.word in ("RFR", "FRR", "RRF") else 1.0
    return -c * (closure(leg, pose, k + h) - closure(leg, pose, k - h)) / (2 * h)


def direct(word):
    robot = reference_robot(word)
    return robot, C._Direct(robot, C.search_box(robot))


# -- the direct proofs, against plain math ---------------------------------------------------------

@pytest.mark.parametrize("word", ["FRR", "PFR"])
def test_a_root_at_exactly_the_full_circle_with_k_i_nonzero(word):
    """The two ends of the certified piece: plain-math g at k = 2 pi / l of opposite signs; k_i there equal to the
    enclosure to the difference quotient's error (h^2 |g'''| + 1e-16 |g| / h < 1e-8 here) plus its variation over the
    tiny piece."""
    robot, d = direct(word)
    w = d.full_circle()
    assert w is not None
    leg = robot.legs[w["leg"] - 1]
    k = w["kappa_sign"] * 2 * math.pi / leg.link_length
    p, q, ta, tb = w["segment"]
    ends = [tuple(a + t * (b - a) for a, b in zip(p, q)) for t in (ta, tb)]
    assert closure(leg, ends[0], k) * closure(leg, ends[1], k) < 0
    lo, hi = C.lower(w["k_entry"]), C.upper(w["k_entry"])
    assert lo - 1e-8 <= k_entry(leg, w["pose"], k) <= hi + 1e-8 and (lo > 0 or hi < 0)
    # the check can fail: 0.9 of the full circle is no root there
    assert closure(leg, ends[0], 0.9 * k) * closure(leg, ends[1], 0.9 * k) > 0


@pytest.mark.parametrize("word", ["RFP", "PFR"])
def test_the_v_zero_pose_closes_with_k_i_and_the_row_nonzero(word):
    """At the built pose, plain-math g is at rounding level (|g| < 1e-15: all terms ~0.2 m) and k_i matches."""
    robot, d = direct(word)
    w = d.v_zero()
    leg = robot.legs[0]
    assert abs(closure(leg, w["pose"], w["kappa"])) < 1e-15
    entry = k_entry(leg, w["pose"], w["kappa"])
    assert C.lower(w["k_entry"]) - 1e-8 <= entry <= C.upper(w["k_entry"]) + 1e-8
    assert abs(entry) > 1e-5                                   # a robust witness, not rounding noise
    assert C.lower(w["row_norm2"]) > 0.99                      # |n| = 1: no zero row
    moved = (w["pose"][0] + 1e-3, w["pose"][1] + 1e-3, w["pose"][2])   # the check can fail: elsewhere g != 0
    assert abs(closure(leg, moved, w["kappa"])) > 1e-6


@pytest.mark.parametrize("word", ["FRR", "FPR"])
def test_a_krawczyk_fold_is_a_double_root_where_two_postures_meet(word):
    """At the fold: g and dg/dk vanish (plain math, to their difference error); along the ray the roots near
    kappa* number two on one side and none on the other (a fold, not a tangency that keeps them)."""
    robot, d = direct(word)
    f = d.fold()
    assert f is not None
    leg = robot.legs[f["leg"] - 1]
    k = f["kappa_mid"]
    assert abs(closure(leg, f["pose"], k)) < 1e-12
    assert abs(k_entry(leg, f["pose"], k)) < 1e-7
    p0, dvec = f["ray"]
    t = float(f["t"].mid())
    near = []
    for s in (-1e-3, 1e-3):
        pose = tuple(a + (t + s) * b for a, b in zip(p0, dvec))
        near.append(len([r for r in leg_roots(leg, pose) if abs(r - k) < 0.05 * leg.k_range[1]]))
    assert sorted(near) == [0, 2]


def test_proven_posture_counts_agree_with_dense_sign_changes():
    robot, d = direct("FRR")
    got = d.posture_counts()["proven"]
    assert 4 in got
    leg = robot.legs[0]
    for n, pose in got.items():
        lo, hi = leg.k_range
        ks = [lo + (hi - lo) * j / 20000 for j in range(20001)]
        g = [closure(leg, pose, k) for k in ks]
        assert sum(1 for a, b in zip(g, g[1:]) if (a > 0) != (b > 0)) == n


# -- the symbolic checks fail on altered expressions ---------------------------------------------------

def test_zero_tests_see_a_nonzero_remainder():
    x = sp.Symbol("x")
    assert C._zero(sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1) and not C._zero(sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1 + x / 1000)
    assert C._plausibly_zero(sp.sin(2 * x) - 2 * sp.sin(x) * sp.cos(x)) and not C._plausibly_zero(sp.sin(2 * x))


def test_symbolic_facts_the_claims_rest_on():
    assert all(C.sympy_plucker("FRR").values()) and all(C.sympy_plucker("RFP").values())
    assert C.sympy_tangent() and C.sympy_concurrent_or_parallel() == (True, True)
    lim, u = C.sympy_full_circle_limit()
    assert list(u) == [0, 0] and lim[0] == 0 and lim[1] != 0
    assert C.sympy_entry_form("PFR")[1] and C.sympy_mirror("FRR") == {"v": -1}
    assert not C.sympy_row_uses_k("RFR") and C.sympy_row_uses_k("FRR")
    rfr = C.sympy_rfr()
    assert all(rfr.values())


def test_the_full_circle_entry_formula_matches_plain_math():
    """PFR: k_i(2 pi / l) = l^2 cos(psi - sigma) / (2 pi), pose-independent: evaluated from SymPy's string and by
    differences of the plain-math closure at two poses (error < 1e-8, see k_entry)."""
    robot = reference_robot("PFR")
    leg = robot.legs[1]
    expr = sp.sympify(C.sympy_entry_at_full_circle("PFR"))
    values = {"l": leg.link_length, "psi": leg.link_angle, "sigma": leg.prismatic_angle}
    formula = float(expr.subs({sp.Symbol(n): v for n, v in values.items()}))
    k = 2 * math.pi / leg.link_length
    for pose in ((0.0, 0.0, 0.0), (0.03, -0.02, 0.4)):
        assert abs(k_entry(leg, pose, k) - formula) < 1e-8
    assert abs(formula) > 1e-3                              # the reference 3-PFR: K regular at the full circle


# -- verdicts on a certified map, and the command ------------------------------------------------------

BOX = Box((-0.02, -0.02, -0.2), (0.02, 0.02, 0.2))


@pytest.fixture(scope="module")
def rfr_map():
    robot = reference_robot("RFR")
    region, _ = certify_robot(robot, BOX, tuple(w / 8 for w in BOX.widths), workers=1)
    return robot, region, region.leaves


def test_rfr_verdicts_on_a_certified_map(rfr_map):
    robot, _, leaves = rfr_map
    verdicts = {c["key"]: c for c in C.check_claims(robot, leaves, BOX)}
    assert set(verdicts) == {s.key for s in C.statements_for("RFR")}
    assert verdicts["P4"]["verdict"] == C.AT_WITNESS                 # type II proven in the map
    assert verdicts["P5"]["verdict"] == C.CONTRADICTED               # det J ignores the postures
    assert verdicts["T3"]["verdict"] == C.AT_WITNESS                 # aspects of two modes meet at a fold
    assert verdicts["R1"]["verdict"] == C.SYMBOLIC and "map: posture counts" in verdicts["R1"]["evidence"]
    assert verdicts["R3"]["verdict"] == C.SYMBOLIC                   # the paper is right for 3-RFR
    assert all(c["verdict"] != C.CONTRADICTED for k, c in verdicts.items() if k not in ("P5",))


def test_claims_command(rfr_map, tmp_path, capsys):
    robot, doc, _ = rfr_map
    m = tmp_path / "m.json"
    write_map(m, doc)
    path = str(EXAMPLES / "3-RFR.toml")
    assert main(["claims", path, "--map", str(m), "--no-sympy", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {c["key"] for c in out["claims"]} == {s.key for s in C.statements_for("RFR")}
    assert main(["claims", path, "--eps", "2"]) == 2
    assert "--eps" in capsys.readouterr().err
    assert main(["claims", str(EXAMPLES / "3-FRR.toml"), "--map", str(m)]) == 2
    assert "expected a map of 3-FRR" in capsys.readouterr().err
