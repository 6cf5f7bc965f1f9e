"""Every explicit claim of the paper's Section 4, checked: on a certified map, symbolically, and by direct proofs.

The statements (quoted from ``paper.md``, Section 4; designs in brackets
are those each applies to, the paper's "equivalent for" partners included):

4.1 Type II singularities

* P1 [RFR FRR RRF] "If a leg of the planar PCR contains two passive revolute joints, the Plücker line
  passes through the centres of both joints"
* P2 [RFP PFR PRF FRP RPF FPR] "If a leg contains a passive revolute and a passive prismatic joint, the
  Plücker line passes through the centre of the former joint while being orthogonal to the axis of the
  latter joint."
* P3 [all] "J becomes singular and type II singularities occur when its three Plücker lines intersect at
  a common point or are parallel to each other."
* P4 [RFR FRR PFR] "Example type II singularity occurrences for three of the considered 3-DOF PCR,
  namely the 3-RFR, 3-FRR and 3-PFR designs" (Figure 12): they occur.
* P5 [all] "The loci and occurrences of these singularities depend on both the current joint
  configuration of the PCR, but also on its design parameters and the leg assembly."
* P6 [RFP PFR PRF FRP] "the Plücker lines for the 3-RFP, 3-PFR, 3-PRF, and 3-FRP PCRs can never be
  parallel as long as the prismatic joints are not aligned."
* P7 [RFP FRP] "type II singularities cannot occur in the 3-RFP and 3-FRP PCRs, since their Plücker
  lines will never intersect in praxis due to mechanical interferences."

4.2 Type I singularities

* T1 [FRP, and all linear-closure designs by 4.2.3-4.2.4] "the determinant of Jacobian matrix K for the
  3-FRP PCR becomes 0 when vector n_i is orthogonal to vector Q_i1 E_i u_i1 ... its direction is always
  tangent to the course of the tip of the corresponding continuum link"
* T2 [all] "type I singularities of the PCR discussed in this paper separate different leg posture
  solutions. Thus, type I singularities occur, when the number of possible leg posture solution varies"
  (two checks: a fold changes the count; a change of count is a type I singularity)
* T3 [all] "In this case, two separate working modes of the PCR join."
* T4 [all] "designs that are featuring the same kinematic structure in their legs, but with a reversed
  arrangement, have similar type I singularity conditions ... The same is true for most of the
  remaining designs, with the 3-RFR being the exception."
* R1 [RFR] 4.2.1 "generally two configurations for each leg exist ... the continuum link exhibits the same
  magnitude of curvature κ_i, however is bent in different directions."
* R2 [RFR] 4.2.1 "When the number of inverse kinematic solutions reduces to one, a type I singularity
  occurs. This is the case for κ_i = 0"
* R3 [RFR] 4.2.1 "type I singularities occur, when |κ_i| = 2π l_i^-1 ... vector u_i = 0, and k_i = 0. In
  fact, this leads to both a type I and type II singularity"
* F1 [FRR RRF] 4.2.2 "up to four different solutions can be identified, if the distance between B_i and
  A_i decreases."
* F2 [FRR RRF] 4.2.2 "a type I singularity occurs. In this case, Q_i1 E_i u_i1, which is tangent to the
  trajectory of the continuum link (blue), is orthogonal to v_i"
* C1 [FRR RRF RFP PFR FRP PRF] 4.2.2-4.2.4 "type I singularities also occur for the maximum bending
  curvature |κ_i| = 2π l_i^-1. In this case, u_i = 0, leading to a singularity in K."
* A1 [RFP PFR] 4.2.3 "the number of possible solutions in the general case could differ from two"
* A2 [RFP PFR] 4.2.3 "Q_i1 E_i u_i1 ... is orthogonal to n_i" (see T1)
* V1 [RFP PFR FRP PRF] 4.2.3-4.2.4 "Another straightforward type I singularity occurs, when the prismatic
  joint is fully retracted such that v_i = 0. In this case, vector n_i becomes undefined. This
  additionally leads to a type II singularity, since J ... exhibits a zero-row in this case."
  (4.2.3 then says "equivalent for the 3-FRP PCR, as the individual entries of K in Eq. 41": Eq. 41 is
  3-PFR's, so 3-PFR is meant.)
* B1 [FRP PRF] 4.2.4 "In the general case, more than just two solutions might exist"
* S1 [FPR RPF] 4.2.5 "a type I singularity exists, when vector n_i is orthogonal to vector
  (Q_i1 E_i u_i1 - l_i E v_i)" (3-RPF: "Q_i1 E_i u_i1 = -l_i E v_i for the second ... condition")
* S2 [FPR RPF] 4.2.5 "the vector (Q_i1 E_i u_i1 - l_i E v_i) will never be orthogonal to vector n_i. The
  only cases, in which type I singularities occur, is when either vector v_i = 0 and vector n_i
  becomes undefined, or when Q_i1 E_i u_i1 = l_i E v_i"
* S3 [FPR RPF] 4.2.5 "Thus, unlike for the other designs, a type I singularity does not occur in the
  maximum bending curvature |κ_i| = 2π l_i^-1."
* S4 [FPR RPF] 4.2.5 "in praxis, one of these solutions would be unattainable due mechanical limits and
  interferences." (no collision model here: not testable)

**Verdicts.**  ``confirmed on X0`` / ``not contradicted on X0`` (no
counterexample proven, undecided volume left) / ``contradicted`` (with a
proven counterexample, or a symbolic proof) / ``not testable on X0`` /
``confirmed at a witness`` (an existence claim: one proven instance) /
``confirmed symbolically`` (a SymPy identity on the model, which is
decisive: the model's closures are kinematics.md's, and its K and J are
their derivatives, proven equal to the paper's Eqs. 10-74 by
tests/test_paper_forms.py).

**Evidence** comes from three sources, each a proof:

* the certified map (its leaves; the verifier re-proves them);
* SymPy on ``symbolic.model`` (``symbolic=True``), for statements about
  k_i and rows of J that are identities in the model;
* direct Arb proofs over a search box larger than X0 (``direct=True``;
  default: home +- max(4 half-widths of X0, 0.1 m) in x, y and
  +- max(3 half-widths, 1 rad) in phi), for existence claims and
  counterexamples away from X0: a root at exactly |κ| = 2π/l with k_i of a
  proven sign, a pose built so that v_i = 0 exactly, a double root
  (g = dg/dk = 0, k_i = 0) proven by the Krawczyk operator in (t, k) on a
  line of poses, proven posture counts (``certify.fk.isolate_roots``), and
  type II witnesses from certified paths (``certify.path``).  Floats only
  choose where to look.

Where the paper is wrong.  Its reason for C1, "u_i = 0, leading to a
singularity in K", fails: K's entry contains E_i u_i1 = du1/dk (proven
here), and E_i has 1/(1 - cos l k): at |κ| = 2π/l the product tends to
du1/dk = (0, l^2 / (2π)) != 0, not 0.  The entries there are (SymPy):
3-RFP -l^2 cos(ψ - σ)/(2π), 3-PFR l^2 cos(ψ - σ)/(2π), 3-PRF and 3-FRP
±l^2 cos(φ ± (ψ - σ))/(2π), 3-FRR/3-RRF l^2/(2π) times a component of
B - a: a type I singularity at the full circle only where that vanishes
(for the reference 3-RFP always, its links leaving their bases along the
prismatic axes; for the reference 3-PFR never).  V1's n_i is the prismatic
axis' normal, defined by the joint whatever v_i is: at v_i = 0 the row of J
is (n_i, ...) with |n_i| = 1 and k_i = ±n_i . Q_i1 du1/dk, nonzero at a
proven pose.  S2: at a root k_i = n_i . Q_i1 du1/dk - l s_i (s_i the
stroke), which vanishes on a whole surface of poses: type I singularities
with v_i != 0 exist (proven).  For 3-FPR/3-RPF at |κ| = 2π/l, k_i = -l s_i
(reference geometry): S3 holds except where v_i = 0.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from flint import arb
from pcr_certify.certify.box import Box
from pcr_certify.certify.data import CellKind, Status
from pcr_certify.certify.fk import LegBalls, count_roots, isolate_roots
from pcr_certify.certify.interval import lower, sign, upper
from pcr_certify.symbolic import _generated
from pcr_certify.symbolic.numeric import NUMPY, SCALAR

FOLD, LIMIT, POSTURE, FREE = CellKind.FOLD, CellKind.LIMIT, CellKind.POSTURE, CellKind.FREE

__all__ = ["check_claims", "claims_text", "search_box", "STATEMENTS", "CONFIRMED", "CONTRADICTED", "UNTESTABLE",
           "NOT_CONTRADICTED", "AT_WITNESS", "SYMBOLIC"]

CONFIRMED, CONTRADICTED, UNTESTABLE = "confirmed on X0", "contradicted", "not testable on X0"
NOT_CONTRADICTED = "not contradicted on X0"   # no counterexample proven, but undecided volume could hide one
AT_WITNESS = "confirmed at a witness"         # the claim is about particular poses: one is proven
SYMBOLIC = "confirmed symbolically"           # a SymPy identity on the model

REVOLUTE_CENTRES = {"RFR": ("a", "B"), "FRR": ("C", "B"), "RRF": ("a", "C"), "RFP": ("a",), "PFR": ("B",),
                    "PRF": ("C",), "FRP": ("C",), "RPF": ("a",), "FPR": ("B",)}
MIRROR = {"FRR": "RRF", "RRF": "FRR", "RFP": "PFR", "PFR": "RFP", "FRP": "PRF", "PRF": "FRP",
          "FPR": "RPF", "RPF": "FPR", "RFR": "RFR"}
LINEAR = ("RFP", "PFR", "PRF", "FRP")


# -- small helpers ---------------------------------------------------------------------------

def _claim(claim: str, where: str, verdict: str, evidence: str, key: str = "") -> dict:
    return {"claim": claim, "paper": where, "verdict": verdict, "evidence": evidence, "key": key}


def _undecided(leaves) -> bool:
    return any(m.status == Status.UNDECIDED for lf in leaves for m in lf.modes) or \
        any(c.kind == CellKind.UNRESOLVED for lf in leaves for leg in lf.legs for c in leg)


def _box_text(leaf) -> str:
    return "[" + ", ".join(f"[{lo!r}, {hi!r}]" for lo, hi in zip(leaf.box.lo, leaf.box.hi)) + "]"


def _iv(v: arb) -> str:
    return f"[{lower(v):.6g}, {upper(v):.6g}]"


def _pose_text(p) -> str:
    return "(" + ", ".join(f"{v:.9g}" for v in p) + ")"


def search_box(robot, root: Box | None = None) -> Box:
    """The box of the direct proofs: home +- max(4 half-widths of X0, 0.1 m) in x, y, +- max(3, 1 rad) in phi."""
    ws = root if root is not None else Box(*zip(*robot.workspace))
    h = robot.home_pose
    half = [0.5 * w for w in ws.widths]
    r = (max(4 * half[0], 0.1), max(4 * half[1], 0.1), max(3 * half[2], 1.0))
    return Box(tuple(c - d for c, d in zip(h, r)), tuple(c + d for c, d in zip(h, r)))


# -- SymPy on the model (cached per design) ----------------------------------------------------

def _sp():
    import sympy as sp
    from pcr_certify.symbolic.model import POSE, E, K, leg_model, link_tip_dk, paper_Ei, paper_u1, rot
    return sp, POSE, E, K, leg_model, link_tip_dk, paper_Ei, paper_u1, rot


def _zero_cheap(expr) -> bool:
    """Identically 0 after expanding (products and sums of angles): polynomial identities in sin/cos of atoms."""
    import sympy as sp

    e = sp.expand(expr)
    return e == 0 or sp.expand(sp.expand_trig(e)) == 0


def _zero(expr) -> bool:
    import sympy as sp

    e = sp.expand(sp.expand_trig(sp.expand(expr)))
    return e == 0 or sp.simplify(e) == 0


def _plausibly_zero(expr, seed: int = 3) -> bool:
    """At two random points, |expr| is at rounding level (only to choose which identity to prove)."""
    import sympy as sp

    rng = random.Random(seed)
    syms = sorted(expr.free_symbols, key=str)
    for _ in range(2):
        val = expr.subs({s: sp.Float(rng.uniform(0.2, 1.3), 30) for s in syms}).rewrite(sp.sin).evalf(30)
        if abs(complex(val)) > 1e-20:
            return False
    return True


@lru_cache(maxsize=None)
def sympy_plucker(word: str) -> dict:
    """Each row of J as a Plücker line (direction (J1, J2), moment J3 about p): through which joint centres, and
    orthogonal to the prismatic axis d?  (q - p) x w = J3 is the line through q."""
    sp, POSE, E, K, leg_model, *_ = _sp()
    m = leg_model(word)
    w = sp.Matrix(m.row[:2])
    p = sp.Matrix(POSE[:2])
    out = {}
    for name in REVOLUTE_CENTRES[word]:
        q = sp.Matrix(m.params[:2]) if name == "a" else m.vectors[name]
        r = q - p
        out[name] = _zero(r[0] * w[1] - r[1] * w[0] - m.row[2])
    if "d" in m.vectors:
        d = m.vectors["d"]
        out["orthogonal to the axis"] = _zero(w[0] * d[0] + w[1] * d[1])
        n = m.vectors["n"]
        out["along n"] = _zero(w[0] * n[1] - w[1] * n[0])
    return out


@lru_cache(maxsize=None)
def sympy_concurrent_or_parallel() -> tuple[bool, bool]:
    """det of three line rows (w_i, (q - p) x w_i) through one point q vanishes; so does it for parallel w_i."""
    import sympy as sp

    q1, q2 = sp.symbols("q1 q2", real=True)
    ws = [sp.symbols(f"w{i}x w{i}y", real=True) for i in range(3)]
    rows = [[wx, wy, q1 * wy - q2 * wx] for wx, wy in ws]
    concurrent = sp.expand(sp.Matrix(rows).det()) == 0
    m = sp.symbols("m0:3", real=True)
    wx, wy = ws[0]
    parallel = sp.expand(sp.Matrix([[wx, wy, m[i]] for i in range(3)]).det()) == 0
    return concurrent, parallel


@lru_cache(maxsize=None)
def sympy_row_uses_k(word: str) -> bool:
    sp, POSE, E, K, leg_model, *_ = _sp()
    return not all(_zero(sp.diff(r, K)) for r in leg_model(word).row)


@lru_cache(maxsize=None)
def sympy_tangent() -> bool:
    """The paper's E_i u_i1 (Eqs. 1, 3) is du1/dk: the tangent of the tip's course."""
    sp, POSE, E, K, leg_model, link_tip_dk, paper_Ei, paper_u1, rot = _sp()
    l = sp.Symbol("l", positive=True)
    return all(sp.simplify(e) == 0 for e in paper_Ei(l, K) * paper_u1(l, K) - paper_u1(l, K).diff(K))


@lru_cache(maxsize=None)
def sympy_full_circle_limit() -> tuple:
    """lim_{k -> 2 pi / l} E_i u_i1: not 0 although u_i1 -> 0 (E_i has 1 / (1 - cos l k))."""
    sp, POSE, E, K, leg_model, link_tip_dk, paper_Ei, paper_u1, rot = _sp()
    l = sp.Symbol("l", positive=True)
    lim = tuple(sp.limit(e, K, 2 * sp.pi / l) for e in paper_Ei(l, K) * paper_u1(l, K))
    u = tuple(sp.limit(e, K, 2 * sp.pi / l) for e in paper_u1(l, K))
    return lim, u


@lru_cache(maxsize=None)
def sympy_entry_form(word: str):
    """k_i in the paper's words, checked against the derived entry: (text, holds)."""
    sp, POSE, E, K, leg_model, link_tip_dk, *_ = _sp()
    m = leg_model(word)
    v = m.vectors
    l = next(s for s in m.params if s.name == "l")
    du = link_tip_dk(l, K)

    def dot(a, b):
        return (a.T * b)[0, 0]

    if word == "RFR":
        return "k_i = -(1/2) d(rho^2)/dk, rho = 2 sin(l k / 2) / k", True
    if word in ("FRR", "RRF"):
        s = 1 if word == "FRR" else -1
        return (f"k_i = {'+' if s > 0 else '-'}v_i . Q_i1 du1/dk", _zero(m.entry - s * dot(v["v"], v["Q1"] * du)))
    if word in LINEAR:
        s = -1 if word in ("RFP", "PRF") else 1
        return (f"k_i = {'+' if s > 0 else '-'}n_i . Q_i1 du1/dk", _zero(m.entry - s * dot(v["n"], v["Q1"] * du)))
    if word == "FPR":
        return "k_i = n_i . (Q_i1 du1/dk - l E v_i)", _zero(m.entry - dot(v["n"], v["Q1"] * du - l * E * v["v"]))
    return "k_i = -n_i . (Q_i1 du1/dk + l E v_i)", _zero(m.entry + dot(v["n"], v["Q1"] * du + l * E * v["v"]))


@lru_cache(maxsize=None)
def sympy_entry_at_full_circle(word: str) -> str:
    """k_i at k = 2 pi / l, simplified: the paper-worded form of :func:`sympy_entry_form` (an identity, checked
    there) with du1/dk(2 pi / l) = (0, l^2 / (2 pi)) (checked in :func:`sympy_full_circle_limit`)."""
    sp, POSE, E, K, leg_model, link_tip_dk, *_ = _sp()
    m = leg_model(word)
    l = next(s for s in m.params if s.name == "l")
    if word == "RFR":
        return str(sp.simplify(m.entry.subs(K, 2 * sp.pi / l).rewrite(sp.sin)))
    at = {K: 2 * sp.pi / l}
    v = {name: m.vectors[name].subs(at).applyfunc(lambda e: e.rewrite(sp.sin)) for name in ("v", "n", "Q1")
         if name in m.vectors}
    du = sp.Matrix([0, l ** 2 / (2 * sp.pi)])

    def dot(a, b):
        return (a.T * b)[0, 0]

    if word in ("FRR", "RRF"):
        e = (1 if word == "FRR" else -1) * dot(v["v"], v["Q1"] * du)
    elif word in LINEAR:
        e = (-1 if word in ("RFP", "PRF") else 1) * dot(v["n"], v["Q1"] * du)
    elif word == "FPR":
        e = dot(v["n"], v["Q1"] * du - l * E * v["v"])
    else:
        e = -dot(v["n"], v["Q1"] * du + l * E * v["v"])
    return str(sp.simplify(e))


@lru_cache(maxsize=None)
def sympy_mirror(word: str) -> dict:
    """The reversed leg is the same leg seen from the platform: with T^-1 = (-R(-phi) p, -phi) and a, b swapped,
    the partner's v (u for 3-RFR) is -R(-phi) v and its n is R(-phi) n, so its closure is +-g and its k_i
    vanishes at the corresponding postures.  Returns {vector: sign} (None where the identity fails)."""
    sp, POSE, E, K, leg_model, link_tip_dk, paper_Ei, paper_u1, rot = _sp()
    x, y, phi = POSE
    partner = MIRROR[word]
    m1, m2 = leg_model(word), leg_model(partner)
    s1 = {s.name: s for s in m1.params}
    inv = rot(-phi) * sp.Matrix([-x, -y])
    sub = {x: inv[0], y: inv[1], phi: -phi}
    swap = {"ax": "bx", "ay": "by", "bx": "ax", "by": "ay"}
    for s in m2.params:
        sub[s] = s1[swap.get(s.name, s.name)]
    R = rot(-phi)
    out = {}
    for name in ("u", "v", "n") if word == "RFR" else ("v", "n"):
        if name not in m1.vectors or name not in m2.vectors:
            continue
        a, b = m1.vectors[name], m2.vectors[name].subs(sub, simultaneous=True)
        signs = [c for c in (1, -1) if all(_plausibly_zero(e) for e in b - c * R * a)] or [1, -1]
        out[name] = next((c for c in signs if all(_zero(e) for e in b - c * R * a)), None)
    return out


@lru_cache(maxsize=None)
def sympy_rfr() -> dict:
    """3-RFR: g is even in k, and dg/dk = k h(k) with h = l^4 F(1, lk/2) F(2, lk/2) / 6."""
    sp, POSE, E, K, leg_model, *_ = _sp()
    from pcr_certify.symbolic.special import F

    m = leg_model("RFR")
    l = next(s for s in m.params if s.name == "l")
    even = _zero(m.closure.subs(K, -K) - m.closure)
    h = l ** 4 * F(1, l * K / 2) * F(2, l * K / 2) / 6
    factor = _zero(sp.diff(m.closure, K) - K * h)
    at_circle = _zero(m.entry.subs(K, 2 * sp.pi / l).rewrite(sp.sin))
    # F(2, v) = 3 (sin v - v cos v) / v^3 and d/dv (sin v - v cos v) = v sin v: positive on (0, pi]
    v = sp.Symbol("v", positive=True)
    f2 = sp.simplify(F(2, v).rewrite(sp.sin) - 3 * (sp.sin(v) - v * sp.cos(v)) / v ** 3) == 0
    deriv = sp.simplify(sp.diff(sp.sin(v) - v * sp.cos(v), v) - v * sp.sin(v)) == 0
    return {"even": even, "factor": factor, "entry_zero_at_full_circle": at_circle, "F2_form": f2 and deriv}


# -- direct proofs (Arb), lazily --------------------------------------------------------------

def _points(box: Box, n: int, seed: int) -> np.ndarray:
    rng = random.Random(seed)
    return np.array([[rng.uniform(lo, hi) for lo, hi in zip(box.lo, box.hi)] for _ in range(n)])


def _closure_np(leg, poses: np.ndarray, k):
    fn = getattr(_generated, f"{leg.word}_closure")
    return fn(NUMPY, poses[:, 0:1], poses[:, 1:2], poses[:, 2:3], k, *leg.parameters())


def _pose_balls(p0, d, t: arb):
    return tuple(arb(a) + t * arb(b) for a, b in zip(p0, d))


@dataclass
class _Direct:
    """The direct proofs for one robot over one search box, each computed once."""

    robot: object
    box: Box
    seed: int = 7
    _cache: dict = field(default_factory=dict)

    def legs(self):
        if "legs" not in self._cache:
            self._cache["legs"] = [LegBalls(leg) for leg in self.robot.legs]
        return self._cache["legs"]

    # a posture exactly at |kappa| = 2 pi / l ------------------------------------------------
    def full_circle(self) -> dict | None:
        """A pose of the search box where some leg closes at exactly kappa = +-2 pi / l, with k_i's sign proven."""
        if "circle" in self._cache:
            return self._cache["circle"]
        found = None
        samples = _points(self.box, 600, self.seed)
        for i, (leg, lb) in enumerate(zip(self.robot.legs, self.legs())):
            l_ball = lb.params[leg.design.parameters.index("l")]
            for s in (1, -1):
                K = s * 2 * arb.pi() / l_ball                    # holds the exact value(s) 2 pi / l
                g = _closure_np(leg, samples, s * 2 * math.pi / leg.link_length)[:, 0]
                pos, neg = samples[g > 0], samples[g < 0]
                for p, q in zip(pos[:12], neg[:12]):
                    found = self._circle_crossing(i, lb, p, q, K, s)
                    if found:
                        break
                if found:
                    break
            if found:
                break
        self._cache["circle"] = found
        return found

    def _circle_crossing(self, i, lb, p, q, K, s):
        d = q - p
        k = float(K.mid())
        a, b = 0.0, 1.0
        ga = lb.float_gradient(*p, k)[0]
        for _ in range(60):                                  # float bisection: where g(p(t), 2 pi / l) = 0
            m = 0.5 * (a + b)
            gm = lb.float_gradient(*(p + m * d), k)[0]
            if (gm > 0) == (ga > 0):
                a, ga = m, gm
            else:
                b = m
        for pad in (1e-9, 1e-7, 1e-5):
            ta, tb = max(0.0, a - pad), min(1.0, b + pad)
            ga_ = lb.gradient(*_pose_balls(p, d, arb(ta)), K)[0]
            gb_ = lb.gradient(*_pose_balls(p, d, arb(tb)), K)[0]
            if sign(ga_) and sign(gb_) and sign(ga_) != sign(gb_):
                T = arb(ta).union(arb(tb))
                entry = lb.row_entry(*_pose_balls(p, d, T), K)[3]
                if sign(entry):
                    pose = tuple(float(v) for v in p + 0.5 * (ta + tb) * d)
                    return {"leg": i + 1, "kappa_sign": s, "pose": pose, "k_entry": entry,
                            "segment": (tuple(map(float, p)), tuple(map(float, q)), ta, tb)}
                return None
        return None

    # a pose with v_i = 0 -----------------------------------------------------------------------
    def v_zero(self) -> dict | None:
        """A pose built so that v_i = 0 exactly for leg 1 at some curvature k0: then g = n . v = 0 there."""
        if "v0" in self._cache:
            return self._cache["v0"]
        robot = self.robot
        leg, lb = robot.legs[0], self.legs()[0]
        d = leg.design
        phi = robot.home_pose[2]
        best = None
        kmax = leg.k_range[1]
        for frac in (0.0, 0.1, -0.1, 0.25, -0.25, 0.5, -0.5, 1.0):
            k0 = frac * kmax
            P = self._v_zero_pose(leg, lb, phi, k0)
            entry = lb.row_entry(*P, arb(k0))[3]
            # a robust witness: k_i far from rounding level (a symmetric geometry can make it vanish at kappa = 0)
            robust = sign(entry) and abs(float(entry.mid())) > 1e-6 * leg.link_length ** 2
            pose = tuple(float(v.mid()) for v in P)
            key = (not robust, math.dist(pose[:2], robot.home_pose[:2]))
            if best is None or key < best[0]:
                best = (key, k0, P, pose)
        _, k0, P, pose = best
        j1, j2, j3, entry = lb.row_entry(*P, arb(k0))
        g = lb.gradient(*P, arb(k0))[0]
        stroke = lb.stroke(*P, arb(k0))
        out = {"leg": 1, "kappa": k0, "pose": pose, "pose_balls": P, "g": g, "k_entry": entry,
               "row_norm2": j1 * j1 + j2 * j2, "stroke": stroke, "design": d.word}
        self._cache["v0"] = out
        return out

    @staticmethod
    def _v_zero_pose(leg, lb, phi: float, k0: float):
        """p = a + u - Q b with u = +-Q1 u1(k0), so that B - a - u = 0 (balls: the exact pose lies inside)."""
        names = leg.design.parameters
        par = dict(zip(names, lb.params))
        ax, ay, bx, by, l, psi = (par[n] for n in ("ax", "ay", "bx", "by", "l", "psi"))
        ph = arb(phi)
        q1 = psi + ph if leg.design.link_frame == "platform" else psi
        kk = arb(k0)
        x = kk * l
        half = x / 2
        u1 = (l * half * half.sinc() ** 2, l * x.sinc())
        Q1u1 = (q1.cos() * u1[0] - q1.sin() * u1[1], q1.sin() * u1[0] + q1.cos() * u1[1])
        s = -1 if leg.word in ("RFP", "RPF", "PRF") else 1
        Qb = (ph.cos() * bx - ph.sin() * by, ph.sin() * bx + ph.cos() * by)
        return (ax + s * Q1u1[0] - Qb[0], ay + s * Q1u1[1] - Qb[1], ph)

    # a proven double root ---------------------------------------------------------------------
    def fold(self) -> dict | None:
        """A type I singularity proven on a line of poses: (t, k) with g = dg/dk = 0, by the Krawczyk operator."""
        if "fold" in self._cache:
            return self._cache["fold"]
        found = None
        home = np.array(self.robot.home_pose, dtype=float)
        rng = random.Random(self.seed)
        targets = [np.array([rng.uniform(lo, hi) for lo, hi in zip(self.box.lo, self.box.hi)]) for _ in range(24)]
        for target in targets:
            for i, leg in enumerate(self.robot.legs):
                found = self._fold_on_ray(i, leg, home, target - home)
                if found:
                    break
            if found:
                break
        self._cache["fold"] = found
        return found

    def _fold_on_ray(self, i, leg, p0, d):
        lo, hi = leg.k_range
        ks = np.linspace(lo, hi, 801)[1:-1]
        ts = np.linspace(0.0, 1.0, 81)
        grad = getattr(_generated, f"{leg.word}_closure_gradient")
        poses = p0[None, :] + ts[:, None] * d[None, :]
        g_k = grad(NUMPY, poses[:, 0:1], poses[:, 1:2], poses[:, 2:3], ks[None, :], *leg.parameters())[4]
        g = _closure_np(leg, poses, ks[None, :])
        g_k = np.broadcast_to(g_k, g.shape)
        # a critical point of g(p(t), .) whose critical value changes sign between two t: a fold between
        crit = np.sign(g_k[:, :-1]) != np.sign(g_k[:, 1:])
        sg = np.sign(g[:, :-1])
        hits = np.zeros((len(ts) - 1, crit.shape[1]), dtype=bool)
        for o in range(-3, 4):                   # the critical point moves little from one t to the next
            shifted = np.roll(crit[1:], -o, axis=1) & np.roll(sg[1:], -o, axis=1).__ne__(sg[:-1])
            hits |= crit[:-1] & shifted
        for n, j in list(zip(*np.nonzero(hits)))[:6]:
            proof = self._krawczyk_fold(i, p0, d, 0.5 * (ts[n] + ts[n + 1]), ks[j])
            if proof:
                return proof
        return None

    def _krawczyk_fold(self, i, p0, d, t, k):
        lb = self.legs()[i]
        hs = getattr(_generated, f"{self.robot.legs[i].word}_closure_hessian")
        par = self.robot.legs[i].parameters()
        for _ in range(30):                             # float Newton on (g, g_k) = 0 in (t, k)
            p = p0 + t * d
            g = lb.float_gradient(*p, k)
            h = hs(SCALAR, *p, k, *par)
            J = np.array([[g[1] * d[0] + g[2] * d[1] + g[3] * d[2], g[4]],
                          [h[3] * d[0] + h[6] * d[1] + h[8] * d[2], h[9]]])
            try:
                step = np.linalg.solve(J, [g[0], g[4]])
            except np.linalg.LinAlgError:
                return None
            t, k = t - step[0], k - step[1]
            if not (math.isfinite(t) and math.isfinite(k)) or not 0 <= t <= 1:
                return None
        try:
            Y = np.linalg.inv(J)
        except np.linalg.LinAlgError:
            return None
        lo, hi = self.robot.legs[i].k_range
        for r in (1e-6, 1e-8, 1e-10):
            box = ((t - r, t + r), (k - r * (hi - lo), k + r * (hi - lo)))
            verdict = self._krawczyk2(lb, p0, d, box, (t, k), Y)
            if verdict is not None:
                T, Kb = verdict
                if not (Kb.lower() > lo and Kb.upper() < hi):
                    return None
                P = _pose_balls(p0, d, T)
                return {"leg": i + 1, "t": T, "kappa": Kb, "pose_balls": P,
                        "pose": tuple(float(v.mid()) for v in P), "kappa_mid": float(Kb.mid()),
                        "ray": (tuple(map(float, p0)), tuple(map(float, d))),
                        "counts": self._counts_about(lb, p0, d, t, k, (lo, hi))}
        return None

    @staticmethod
    def _counts_about(lb, p0, d, t, k, k_range, dt=1e-7):
        """Proven root counts in kappa* +- 1e-2 of the range at p(t* - dt) and p(t* + dt), and over the whole range."""
        r = 1e-2 * (k_range[1] - k_range[0])
        t = float(t)
        out = []
        for s in (-dt, dt):
            P = _pose_balls(p0, d, arb(t + s))
            near = count_roots(isolate_roots(lb, P, max(k_range[0], k - r), min(k_range[1], k + r)))
            whole = count_roots(isolate_roots(lb, P, *k_range))
            out.append({"t": t + s, "pose": tuple(float(v.mid()) for v in P), "near": near, "total": whole})
        return out

    def _krawczyk2(self, lb, p0, d, box, c, Y):
        Tb, Kb = (arb(lo).union(arb(hi)) for lo, hi in box)
        P = _pose_balls(p0, d, Tb)
        Pc = _pose_balls(p0, d, arb(c[0]))
        gc = lb.gradient(*Pc, arb(c[1]))
        G = lb.gradient(*P, Kb)
        H = lb.hessian(*P, Kb)
        dv = [arb(v) for v in d]
        J = [[G[1] * dv[0] + G[2] * dv[1] + G[3] * dv[2], G[4]], [H[3] * dv[0] + H[6] * dv[1] + H[8] * dv[2], H[9]]]
        F = [gc[0], gc[4]]
        Z = [Tb - c[0], Kb - c[1]]
        image = []
        for r in range(2):
            total = arb(c[r]) - sum((arb(float(Y[r, j])) * F[j] for j in range(2)), arb(0))
            for m in range(2):
                e = (arb(1) if r == m else arb(0)) - sum((arb(float(Y[r, j])) * J[j][m] for j in range(2)), arb(0))
                total = total + e * Z[m]
            image.append(total)
        if all(image[j] > box[j][0] and image[j] < box[j][1] for j in range(2)):
            return image[0], image[1]
        return None

    # posture counts ---------------------------------------------------------------------------
    def posture_counts(self) -> dict:
        """The largest and smallest numbers of postures of leg 1 found, each proven at a pose (1-D isolation)."""
        if "counts" in self._cache:
            return self._cache["counts"]
        leg, lb = self.robot.legs[0], self.legs()[0]
        samples = _points(self.box, 1500, self.seed + 1)
        lo, hi = leg.k_range
        ks = np.linspace(lo, hi, 3001)
        g = _closure_np(leg, samples, ks[None, :])
        changes = np.sum(np.sign(g[:, :-1]) != np.sign(g[:, 1:]), axis=1)
        order = np.argsort(-changes)
        proven = {}
        for n in list(order[:6]) + list(order[::-1][:40]):
            c = int(changes[n])
            if c in proven and len(proven) > 1:
                continue
            P = tuple(arb(float(v)) for v in samples[n])
            count = count_roots(isolate_roots(lb, P, lo, hi))
            if count is not None and count not in proven:
                proven[count] = tuple(float(v) for v in samples[n])
        out = {"proven": proven, "max_float": int(changes.max()), "samples": len(samples)}
        self._cache["counts"] = out
        return out

    # type II along certified paths ---------------------------------------------------------
    def type2(self) -> dict | None:
        if "type2" in self._cache:
            return self._cache["type2"]
        from pcr_certify.certify.path import PathError, certify_path

        found = None
        h = self.robot.home_pose
        half = [0.5 * w for w in self.box.widths]
        directions = [(0, 0, 1), (0, 0, -1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (1, 1, 1), (-1, -1, -1)]
        for dvec in directions:
            target = tuple(c + s * w for c, s, w in zip(h, dvec, half))
            try:
                res = certify_path(self.robot, [h, target], max_pieces=400, count_start=False)
            except PathError:
                break
            if res.status == Status.TYPE2:
                found = res.stop
                break
        self._cache["type2"] = found
        return found


# -- the statements ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Statement:
    key: str
    section: str
    quote: str
    designs: tuple[str, ...]


ALL = ("RFR", "RRF", "RFP", "RPF", "PFR", "PRF", "FRR", "FRP", "FPR")
STATEMENTS = [
    Statement("P1", "Sec. 4.1", "two passive revolute joints: the Plücker line passes through both centres",
              ("RFR", "FRR", "RRF")),
    Statement("P2", "Sec. 4.1", "a revolute and a prismatic joint: the Plücker line passes through the revolute's "
              "centre, orthogonal to the prismatic axis", ("RFP", "PFR", "PRF", "FRP", "RPF", "FPR")),
    Statement("P3", "Sec. 4.1", "J is singular when the three Plücker lines meet in a point or are parallel", ALL),
    Statement("P4", "Sec. 4.1, Fig. 12", "type II singularities occur (3-RFR, 3-FRR, 3-PFR)", ("RFR", "FRR", "PFR")),
    Statement("P5", "Sec. 4.1", "the type II loci depend on the joint configuration and the leg assembly", ALL),
    Statement("P6", "Sec. 4.1", "the Plücker lines are never parallel unless the prismatic joints are aligned", LINEAR),
    Statement("P7", "Sec. 4.1", "no type II singularity", ("RFP", "FRP")),
    Statement("T1", "Sec. 4.2, 4.2.3-4.2.4", "det K = 0 iff n_i is orthogonal to Q_i1 E_i u_i1, the tangent of "
              "the link tip's course", LINEAR),
    Statement("T2a", "Sec. 4.2, Fig. 14", "type I singularities are where the number of leg postures changes", ALL),
    Statement("T2b", "Sec. 4.2", "the number of leg postures changes only at type I singularities", ALL),
    Statement("T3", "Sec. 4.2", "at a type I singularity two working modes join", ALL),
    Statement("T4", "Sec. 4.2", "reversed designs have the same type I conditions (3-RFR the exception)", ALL),
    Statement("R1", "Sec. 4.2.1", "two postures per leg, of the same |kappa_i|, bent either way", ("RFR",)),
    Statement("R2", "Sec. 4.2.1", "type I singularities at kappa_i = 0 (straight link)", ("RFR",)),
    Statement("R3", "Sec. 4.2.1", "at |kappa_i| = 2 pi / l: u_i = 0, k_i = 0, and a type II singularity", ("RFR",)),
    Statement("F1", "Sec. 4.2.2", "up to four postures per leg", ("FRR", "RRF")),
    Statement("F2", "Sec. 4.2.2", "det K = 0 iff Q_i1 E_i u_i1 (tangent of the tip's course) is orthogonal to v_i",
              ("FRR", "RRF")),
    Statement("C1", "Sec. 4.2.2-4.2.4", "a type I singularity occurs at |kappa_i| = 2 pi / l (u_i = 0)",
              ("FRR", "RRF", "RFP", "PFR", "FRP", "PRF")),
    Statement("A1", "Sec. 4.2.3", "the number of postures can differ from two", ("RFP", "PFR")),
    Statement("V1", "Sec. 4.2.3-4.2.4", "v_i = 0 (prismatic joint retracted) is a type I singularity (n_i undefined) "
              "and a type II singularity (a zero row of J)", LINEAR),
    Statement("B1", "Sec. 4.2.4", "more than two postures can exist", ("FRP", "PRF")),
    Statement("S1", "Sec. 4.2.5", "det K = 0 iff n_i is orthogonal to Q_i1 E_i u_i1 - l E v_i (3-RPF: + l E v_i)",
              ("FPR", "RPF")),
    Statement("S2", "Sec. 4.2.5", "type I singularities only where v_i = 0 or Q_i1 E_i u_i1 = l E v_i",
              ("FPR", "RPF")),
    Statement("S3", "Sec. 4.2.5", "no type I singularity at |kappa_i| = 2 pi / l", ("FPR", "RPF")),
    Statement("S4", "Sec. 4.2.5", "one of the two postures is unattainable in praxis (interference)", ("FPR", "RPF")),
]


def statements_for(word: str) -> list[Statement]:
    return [s for s in STATEMENTS if word in s.designs]


def check_claims(robot, leaves, root: Box | None = None, *, symbolic: bool = True, direct: bool = True,
                 aspects=None, box: Box | None = None, every_aspect: bool = True) -> list[dict]:
    """Every statement of Sec. 4 that concerns the robot's design, with verdict and evidence (a list of dicts
    {claim, paper, verdict, evidence, key}).  ``leaves``: a certified map's (may be empty); ``aspects``:
    ``regions.aspect.all_aspects`` of it, computed here if needed unless ``every_aspect`` is False (then the
    claim that needs them says it was not checked); ``box``: the direct proofs' search box."""
    leaves = list(leaves)
    if root is None and leaves:
        root = Box(tuple(min(lf.box.lo[a] for lf in leaves) for a in range(3)),
                   tuple(max(lf.box.hi[a] for lf in leaves) for a in range(3)))
    ctx = _Context(robot, leaves, root, symbolic, direct, aspects, box)
    ctx.every_aspect = every_aspect or aspects is not None
    out = []
    for st in statements_for(robot.design):
        out.append(getattr(ctx, f"check_{st.key}")(st))
    return out


def claims_text(claims: list[dict]) -> str:
    lines = []
    for c in claims:
        lines.append(f"[{c['key']}] {c['paper']}: {c['claim']}\n     -> {c['verdict'].upper()}: {c['evidence']}")
    return "\n".join(lines)


class _Context:
    def __init__(self, robot, leaves, root, symbolic, direct, aspects, box):
        self.robot, self.leaves, self.root = robot, leaves, root
        self.symbolic, self.direct_on = symbolic, direct
        self._aspects = aspects
        self.word = robot.design
        self.name = robot.design_name
        self.direct = _Direct(robot, box or search_box(robot, root)) if direct else None
        self.undecided = _undecided(leaves)

    def c(self, st: Statement, verdict: str, evidence: str, claim: str | None = None) -> dict:
        return _claim(claim or f"{self.name}: {st.quote}", st.section, verdict, evidence, st.key)

    def on_map(self, evidence: str) -> str:
        return CONFIRMED if not self.undecided else NOT_CONTRADICTED

    def aspects(self):
        if self._aspects is None and self.leaves and self.root is not None:
            from .aspect import all_aspects

            self._aspects = all_aspects(self.robot, self.leaves, self.root)
        return self._aspects or []

    # 4.1 ------------------------------------------------------------------------------------
    def check_P1(self, st):
        return self._plucker(st)

    def check_P2(self, st):
        return self._plucker(st)

    def _plucker(self, st):
        if not self.symbolic:
            return self.c(st, UNTESTABLE, "symbolic checks off")
        got = sympy_plucker(self.word)
        text = ", ".join(f"{'through ' + k if len(k) == 1 else k}: {'yes' if v else 'NO'}" for k, v in got.items())
        return self.c(st, SYMBOLIC if all(got.values()) else CONTRADICTED,
                      f"SymPy: the row (J1, J2, J3) of the model, as the line {{q: (q - p) x (J1, J2) = J3}}: {text}")

    def check_P3(self, st):
        if not self.symbolic:
            return self.c(st, UNTESTABLE, "symbolic checks off")
        concurrent, parallel = sympy_concurrent_or_parallel()
        ok = concurrent and parallel
        return self.c(st, SYMBOLIC if ok else CONTRADICTED,
                      "SymPy: det of three rows (w_i, (q - p) x w_i) through one point q is identically 0, and so is "
                      "det of three rows with one direction w; conversely a zero det makes one row a combination of "
                      "the others, whose line passes through their meeting point (or is parallel to both)")

    def _type2_evidence(self):
        for lf in self.leaves:
            for m in lf.modes:
                if m.status == Status.TYPE2:
                    (p, _), (q, _) = m.witness
                    return (f"map leaf {lf.box.path!r} {_box_text(lf)}, mode "
                            f"{list(m.postures) if m.postures else 'all'}: det J > 0 at {list(p)} and < 0 at {list(q)} "
                            "(proven), so det J = 0 between them")
        if self.direct is not None:
            w = self.direct.type2()
            if w:
                p, q = w["poses"]
                return (f"certified path from home: det J of the followed home postures proven > 0 at "
                        f"{_pose_text(p)} and < 0 at {_pose_text(q)} (or the reverse), the postures proven continuous "
                        "in between: det J = 0 there")
        return None

    def check_P4(self, st):
        ev = self._type2_evidence()
        if ev:
            return self.c(st, AT_WITNESS, ev)
        return self.c(st, UNTESTABLE, "no type II singularity proven in X0 or along the search paths")

    def check_P5(self, st):
        notes = []
        verdict = UNTESTABLE
        if self.symbolic and not sympy_row_uses_k(self.word):
            return self.c(st, CONTRADICTED, f"SymPy: for {self.name} every row of J is independent of the curvature "
                          "(d J_i / d kappa_i = 0), so det J is a function of the pose alone: its type II locus is the "
                          "same in every working mode (leg assembly)")
        for lf in self.leaves:
            statuses = {m.postures: m for m in lf.modes}
            reg = [m for m in statuses.values() if m.status == Status.REGULAR]
            sing = [m for m in statuses.values() if m.status == Status.TYPE2]
            if reg and sing:
                verdict = AT_WITNESS
                notes.append(f"map leaf {lf.box.path!r}: mode {list(reg[0].postures)} regular all over it (proven) while "
                             f"mode {list(sing[0].postures)} has det J = 0 inside (proven): the loci differ by mode")
                break
        if self.symbolic:
            notes.append("SymPy: the rows of J depend on kappa_i")
        return self.c(st, verdict, "; ".join(notes) or "no leaf with one mode regular and another type II")

    def check_P6(self, st):
        if not self.symbolic:
            return self.c(st, UNTESTABLE, "symbolic checks off")
        got = sympy_plucker(self.word)
        legs = self.direct.legs() if self.direct else [LegBalls(leg) for leg in self.robot.legs]
        crosses = []
        for i in range(3):
            for j in range(i + 1, 3):
                si = legs[i].params[self.robot.legs[i].design.parameters.index("sigma")]
                sj = legs[j].params[self.robot.legs[j].design.parameters.index("sigma")]
                crosses.append((sj - si).sin())            # the axes' angle: fixed on the base, or turning together
        ok = got["along n"] and all(sign(v) for v in crosses)
        return self.c(st, SYMBOLIC if ok else CONTRADICTED,
                      "SymPy: each row's direction (J1, J2) is along n_i, the normal of the prismatic axis; the axes of "
                      "this robot are pairwise at proven nonzero angles (sin of their differences "
                      f"{', '.join(_iv(v) for v in crosses)}), "
                      "the same at every pose (all on the base, or all on the platform): the lines are never parallel")

    def check_P7(self, st):
        claim = f"{self.name} has no type II singularity"
        ev = self._type2_evidence()
        if ev:
            return self.c(st, CONTRADICTED, ev + " (no collision model here: the paper's 'in praxis' caveat is not "
                          "checked)", claim)
        if self.undecided:
            return self.c(st, NOT_CONTRADICTED, "no type II singularity proven in X0; some volume is undecided", claim)
        return self.c(st, CONFIRMED, "every mode of every leaf is regular or not a working mode", claim)

    # 4.2 --------------------------------------------------------------------------------------
    def _entry_form(self, st, extra=""):
        if not self.symbolic:
            return self.c(st, UNTESTABLE, "symbolic checks off")
        text, holds = sympy_entry_form(self.word)
        tangent = sympy_tangent()
        ok = holds and tangent
        fold = self.direct.fold() if self.direct else None
        ev = (f"SymPy: the derived entry is {text} ({'identity' if holds else 'FAILS'}), and the paper's E_i u_i1 = "
              f"du1/dk ({'identity' if tangent else 'FAILS'}), the tangent of k -> u1(k)")
        if fold:
            ev += (f"; a type I singularity proven: leg {fold['leg']} at pose ~{_pose_text(fold['pose'])}, kappa "
                   f"{_iv(fold['kappa'])} (g = dg/dk = 0, Krawczyk in (t, kappa))")
        return self.c(st, SYMBOLIC if ok else CONTRADICTED, ev + extra)

    def check_T1(self, st):
        return self._entry_form(st)

    def check_F2(self, st):
        return self._entry_form(st)

    def check_S1(self, st):
        return self._entry_form(st)

    def _direct_fold_counts(self):
        """A Krawczyk-proven fold whose two sides have proven different root counts, and its text, or None."""
        fold = self.direct.fold() if self.direct else None
        if not fold:
            return None
        a, b = fold["counts"]
        if None in (a["near"], b["near"]) or a["near"] == b["near"]:
            return None
        return fold, (f"a type I singularity proven off the map (g = dg/dk = 0, Krawczyk in (t, kappa)): leg "
                      f"{fold['leg']} at ~{_pose_text(fold['pose'])}, kappa {_iv(fold['kappa'])}; at the poses "
                      f"{_pose_text(a['pose'])} and {_pose_text(b['pose'])} on either side the leg has {a['near']} and "
                      f"{b['near']} proven roots within 1e-2 of its range of kappa* ({a['total']} and {b['total']} in all)")

    def check_T2a(self, st):
        claim = "type I singularities are where the number of leg postures changes"
        folds = [(lf, c) for lf in self.leaves for leg in lf.legs for c in leg if c.kind == FOLD]
        if not folds:
            direct = self._direct_fold_counts()
            if direct:
                return self.c(st, AT_WITNESS, "no fold proven inside X0; " + direct[1], claim)
            return self.c(st, UNTESTABLE, "no fold proven inside X0", claim)
        bad = [(lf, c) for lf, c in folds if c.witness is None or c.witness[0].count == c.witness[1].count]
        if bad:
            lf, c = bad[0]
            return self.c(st, CONTRADICTED, f"leaf {lf.box.path!r}: a fold without a count change", claim)
        return self.c(st, CONFIRMED, f"{len(folds)} proven folds, each with two poses of different posture counts in "
                      "its cell", claim)

    def check_T2b(self, st):
        for lf in self.leaves:
            for i, leg in enumerate(lf.legs):
                for c in leg:
                    if c.kind == LIMIT and c.sign:
                        return self.c(st, CONTRADICTED, f"map leaf {lf.box.path!r} {_box_text(lf)}, leg {i + 1}: a "
                                      "posture enters or leaves the curvature range inside the box (the count changes) "
                                      f"with dg/dk of sign {c.sign:+d} proven on [{c.lo!r}, {c.hi!r}]: k_{i + 1} != 0, "
                                      "K regular")
        w = self.direct.full_circle() if self.direct else None
        if w:
            return self.c(st, CONTRADICTED, self._circle_text(w) + ": there a posture leaves the range |kappa| <= "
                          "2 pi / l (the count changes) with K regular")
        return self.c(st, UNTESTABLE, "no posture proven to cross a curvature limit with k_i != 0")

    def check_T3(self, st):
        if not getattr(self, "every_aspect", True):
            return self.c(st, UNTESTABLE, "not checked here: it needs every aspect of the map (report --all-aspects, "
                          "or the claims command)")
        asp = self.aspects()
        meetings = {(f.aspects, f.leaf, f.leg): f for a in asp for f in a.folds}
        if meetings:
            f = next(iter(meetings.values()))
            lf = self.leaves[f.leaf]
            return self.c(st, AT_WITNESS, f"{len(meetings)} fold meeting(s) in the map, e.g. aspects {list(f.aspects)} "
                          f"(modes differing in leg {f.leg + 1}) both run into the proven fold cell "
                          f"[{f.cell[0]:.6g}, {f.cell[1]:.6g}] of leaf {lf.box.path!r} {_box_text(lf)}")
        if not any(c.kind == FOLD for lf in self.leaves for leg in lf.legs for c in leg):
            direct = self._direct_fold_counts()
            if direct and {direct[0]["counts"][0]["near"], direct[0]["counts"][1]["near"]} == {0, 2}:
                return self.c(st, AT_WITNESS, "no fold proven inside X0; " + direct[1] + ": two postures of the "
                              "leg, hence two working modes, meet there and vanish")
            return self.c(st, UNTESTABLE, "no fold proven inside X0")
        return self.c(st, NOT_CONTRADICTED, "folds are proven in X0, but no two aspects are proven to run into one")

    def check_T4(self, st):
        if not self.symbolic:
            return self.c(st, UNTESTABLE, "symbolic checks off")
        got = sympy_mirror(self.word)
        ok = bool(got) and all(v is not None for v in got.values())
        partner = "3-" + MIRROR[self.word]
        sub = ", ".join(f"{k} -> {'+' if v == 1 else '-' if v == -1 else '?'}R(-phi) {k}" for k, v in got.items())
        if self.word == "RFR":
            return self.c(st, SYMBOLIC if ok else CONTRADICTED,
                          f"SymPy: 3-RFR reversed is 3-RFR: with T -> T^-1 and a_i <-> b_i, {sub}, so its closure and "
                          "k_i are invariant; it is 'the exception' only in having no other partner")
        return self.c(st, SYMBOLIC if ok else CONTRADICTED,
                      f"SymPy: {partner} is {self.name}'s leg seen from the platform: with T -> T^-1 = (-R(-phi) p, -phi) "
                      f"and a_i <-> b_i (same l, psi, sigma, L), {sub}; so its closure is +-g_i at the same kappa_i and "
                      "its k_i vanishes at exactly the corresponding postures")

    def check_R1(self, st):
        notes = []
        verdict = UNTESTABLE
        if self.symbolic:
            r = sympy_rfr()
            notes.append(f"SymPy: g_i(-kappa) = g_i(kappa) ({'identity' if r['even'] else 'FAILS'}): the postures come in "
                         "pairs +-kappa")
            verdict = SYMBOLIC if r["even"] else CONTRADICTED
        counts = {}
        for lf in self.leaves:
            for leg in lf.legs:
                if all(c.proven for c in leg):
                    n = sum(1 for c in leg if c.kind == POSTURE)
                    counts[n] = counts.get(n, 0) + 1
        if counts:
            bad = [n for n in counts if n not in (0, 2)]
            notes.append(f"map: posture counts per leg over leaves with every cell proven: {dict(sorted(counts.items()))}")
            if bad:
                verdict = CONTRADICTED
        return self.c(st, verdict, "; ".join(notes) or "no data")

    def check_R2(self, st):
        claim = "3-RFR: type I singularities at kappa_i = 0 (straight link)"
        folds = 0
        for lf in self.leaves:
            for i, leg in enumerate(lf.legs):
                for c in leg:
                    if c.kind == FOLD:
                        folds += 1
                        if not c.lo <= 0.0 <= c.hi:
                            return self.c(st, CONTRADICTED, f"leaf {lf.box.path!r}, leg {i + 1}: a proven fold in "
                                          f"[{c.lo!r}, {c.hi!r}], away from kappa = 0", claim)
        sym = ""
        if self.symbolic:
            r = sympy_rfr()
            sym = ("; SymPy: dg/dk = k l^4 F(1, lk/2) F(2, lk/2) / 6 "
                   f"({'identity' if r['factor'] else 'FAILS'}), F(1, v) = sin(v)/v > 0 and F(2, v) = 3 (sin v - v cos v)"
                   f" / v^3 > 0 on (0, pi) ({'identity' if r['F2_form'] else 'FAILS'}; d/dv (sin v - v cos v) = v sin v):"
                   " k_i = 0 exactly at kappa_i = 0 and |kappa_i| = 2 pi / l")
        if not folds:
            return self.c(st, SYMBOLIC if sym else UNTESTABLE, "no fold proven inside X0" + sym, claim)
        return self.c(st, NOT_CONTRADICTED if self.undecided else CONFIRMED,
                      f"all {folds} proven fold cells contain kappa = 0"
                      + ("; undecided volume remains, where others could hide" if self.undecided else "") + sym, claim)

    def check_R3(self, st):
        if not self.symbolic:
            return self.c(st, UNTESTABLE, "symbolic checks off")
        r = sympy_rfr()
        return self.c(st, SYMBOLIC if r["entry_zero_at_full_circle"] else CONTRADICTED,
                      "SymPy: k_i at |kappa| = 2 pi / l is 0 (rho = 2 sin(l k / 2) / k vanishes there, and k_i = -rho "
                      "rho'); the closure then forces |B_i - a_i| = rho = 0, so u_i = 0 and J's row (u_i, u_i . E Q b_i) "
                      "is zero: det J = 0.  The paper is right for 3-RFR (such poses need B_i on a_i, far outside X0)")

    def check_F1(self, st):
        return self._counts(st, lambda mx: mx <= 4, at_least=4)

    def check_A1(self, st):
        return self._counts(st, None, differ_from=2)

    def check_B1(self, st):
        return self._counts(st, None, at_least=3)

    def _counts(self, st, bound, at_least=None, differ_from=None):
        if self.direct is None:
            return self.c(st, UNTESTABLE, "direct proofs off")
        got = self.direct.posture_counts()
        proven = got["proven"]
        if not proven:
            return self.c(st, UNTESTABLE, "no posture count proven at the sampled poses")
        text = "; ".join(f"{n} postures proven at {_pose_text(p)}" for n, p in sorted(proven.items()))
        ev = (f"leg 1 at {got['samples']} random poses of the search box {_box_bounds(self.direct.box)} "
              f"(float counts up to {got['max_float']}); certified root isolation: {text}")
        mx = max(proven)
        if bound is not None and not bound(mx):
            return self.c(st, CONTRADICTED, ev)
        # an existence claim with no instance found is not contradicted by that, only untested
        if at_least is not None:
            return self.c(st, AT_WITNESS if mx >= at_least else UNTESTABLE, ev)
        if differ_from is not None:
            return self.c(st, AT_WITNESS if any(n != differ_from for n in proven) else UNTESTABLE, ev)
        return self.c(st, NOT_CONTRADICTED, ev)

    def _circle_text(self, w) -> str:
        return (f"leg {w['leg']} closes at exactly kappa = {'+' if w['kappa_sign'] > 0 else '-'}2 pi / l at a pose of "
                f"the segment near {_pose_text(w['pose'])} (g of proven opposite signs at the two ends of a short "
                f"piece, at the exact 2 pi / l), with k_{w['leg']} in {_iv(w['k_entry'])} all along the piece")

    def check_C1(self, st):
        notes = []
        if self.symbolic:
            lim, u = sympy_full_circle_limit()
            notes.append(f"SymPy: as kappa -> 2 pi / l, u_i1 -> {list(u)} but the paper's E_i u_i1 -> {list(lim)} != 0 "
                         f"(E_i has 1/(1 - cos l k)); k_i at 2 pi / l = {sympy_entry_at_full_circle(self.word)}")
        w = self.direct.full_circle() if self.direct else None
        if w:
            notes.append("proven counterexample: " + self._circle_text(w))
            return self.c(st, CONTRADICTED, "; ".join(notes))
        if self.direct is not None and self.word in ("RFP", "PFR"):
            legs = self.direct.legs()
            vals = []
            for leg, lb in zip(self.robot.legs, legs):
                K = 2 * arb.pi() / lb.params[leg.design.parameters.index("l")]
                vals.append(lb.row_entry(*(arb(v) for v in self.robot.home_pose), K)[3])
            if all(_negligible(v, self.robot.legs[0].link_length ** 2) for v in vals):
                notes.append("for this robot k_i at 2 pi / l is pose-independent and zero up to the rounding of its "
                             f"angles to doubles for every leg ({', '.join(_iv(v) for v in vals)}, against "
                             "l^2 / (2 pi) ~ 1e-3): cos(psi_i - sigma_i) = 0, the links leave their "
                             "bases along the prismatic axes; so here every posture at the full circle is a type I "
                             "singularity, as the paper says (but not for another psi_i - sigma_i)")
                return self.c(st, SYMBOLIC, "; ".join(notes))
        for lf in self.leaves:
            for i, leg in enumerate(lf.legs):
                for c in leg:
                    if c.kind == LIMIT and c.sign:
                        notes.append(f"map leaf {lf.box.path!r}, leg {i + 1}: a posture reaches the curvature limit "
                                     f"with dg/dk of sign {c.sign:+d} proven on [{c.lo!r}, {c.hi!r}]")
                        return self.c(st, CONTRADICTED, "; ".join(notes))
        return self.c(st, CONTRADICTED if notes and self.symbolic else UNTESTABLE,
                      "; ".join(notes) or "no posture proven at |kappa| = 2 pi / l")

    def check_V1(self, st):
        if self.direct is None:
            return self.c(st, UNTESTABLE, "direct proofs off")
        w = self.direct.v_zero()
        entry, norm2 = w["k_entry"], w["row_norm2"]
        ev = (f"leg 1 at the pose p = a + u - Q b (u = +-Q_11 u1(kappa0), kappa0 = {w['kappa']:.9g}), ~{_pose_text(w['pose'])}"
              f": v_1 = 0 exactly, so g_1 = n_1 . v_1 = 0 (enclosure {_iv(w['g'])}); n_1 is the unit normal of the "
              f"prismatic axis, defined by the joint; k_1 in {_iv(entry)} and |(J_11, J_12)|^2 in {_iv(norm2)}")
        if sign(entry) and norm2 > 0:
            return self.c(st, CONTRADICTED, ev + ": K and J are regular in that leg (proven)")
        return self.c(st, NOT_CONTRADICTED, ev)

    def check_S2(self, st):
        notes = []
        fold = self.direct.fold() if self.direct else None
        if fold:
            lb = self.direct.legs()[fold["leg"] - 1]
            P, K = fold["pose_balls"], fold["kappa"]
            stroke = lb.stroke(*P, K)
            vec = self._fpr_vector(fold["leg"] - 1, P, K)
            norm2 = vec[0] * vec[0] + vec[1] * vec[1]
            notes.append(f"a type I singularity proven (g = dg/dk = 0, Krawczyk in (t, kappa)): leg {fold['leg']} at "
                         f"~{_pose_text(fold['pose'])}, kappa {_iv(K)}, with the stroke s in {_iv(stroke)} (so v != 0) "
                         f"and |Q E u - {'+' if self.word == 'RPF' else '-'}l E v|^2 in {_iv(norm2)}")
            if sign(stroke) and norm2 > 0:
                notes[-1] += ": neither of the paper's two cases (proven)"
                v0 = self.direct.v_zero()
                if sign(v0["k_entry"]):
                    notes.append(f"and v_i = 0 is no type I singularity in general: leg 1 at the pose built with "
                                 f"v_1 = 0 exactly at kappa0 = {v0['kappa']:.9g}, ~{_pose_text(v0['pose'])}, has k_1 in "
                                 f"{_iv(v0['k_entry'])} (n_1 = Q_11 R(-l kappa) n_2 is defined by the link end, not by v_1)")
                return self.c(st, CONTRADICTED, "; ".join(notes))
        if self.symbolic:
            text, holds = sympy_entry_form(self.word)
            notes.append(f"SymPy: {text} ({'identity' if holds else 'FAILS'}); at a root v_i = s_i d_i, so E v_i = "
                         "s_i n_i and k_i = n_i . Q_i1 du1/dk -+ l s_i, zero on a whole surface of poses")
        return self.c(st, NOT_CONTRADICTED if notes else UNTESTABLE, "; ".join(notes) or "no fold found")

    def _fpr_vector(self, i, P, K):
        """Q_i1 du1/dk - l E v_i (3-FPR) or + l E v_i (3-RPF), on balls."""
        leg = self.robot.legs[i]
        lb = self.direct.legs()[i]
        par = dict(zip(leg.design.parameters, lb.params))
        l, psi = par["l"], par["psi"]
        q1 = psi + P[2] if leg.design.link_frame == "platform" else psi
        x = K * l
        half = x / 2
        # du1/dk = l^2 [sinc(x) - sinc(x/2)^2 / 2, (x cos x - sin x) / x^2], the second as -x F(2, x) / 3
        du = (l * l * (x.sinc() - half.sinc() ** 2 / 2), -l * l * x * _F2(x) / 3)
        Qdu = (q1.cos() * du[0] - q1.sin() * du[1], q1.sin() * du[0] + q1.cos() * du[1])
        s = 1 if leg.word == "FPR" else -1
        u1 = (l * half * half.sinc() ** 2, l * x.sinc())
        Qu = (q1.cos() * u1[0] - q1.sin() * u1[1], q1.sin() * u1[0] + q1.cos() * u1[1])
        c, sn = P[2].cos(), P[2].sin()
        B = (P[0] + c * par["bx"] - sn * par["by"], P[1] + sn * par["bx"] + c * par["by"])
        u = Qu if s > 0 else (-Qu[0], -Qu[1])
        v = (B[0] - par["ax"] - u[0], B[1] - par["ay"] - u[1])
        Ev = (-v[1], v[0])
        return (Qdu[0] - s * l * Ev[0], Qdu[1] - s * l * Ev[1])

    def check_S3(self, st):
        notes = []
        if self.symbolic:
            notes.append(f"SymPy: k_i at |kappa| = 2 pi / l is {sympy_entry_at_full_circle(self.word)}, i.e. "
                         f"{'+' if self.word == 'FPR' else '-'}l^2 cos(sigma_i) / (2 pi) - l s_i with s_i = d_i . v_i the "
                         "stroke (there C_i = a_i)")
        w = self.direct.full_circle() if self.direct else None
        if w:
            notes.append("a posture at exactly |kappa| = 2 pi / l with K regular: " + self._circle_text(w))
        legs = self.direct.legs() if self.direct else [LegBalls(leg) for leg in self.robot.legs]
        cosines = [lb.params[leg.design.parameters.index("sigma")].cos() for leg, lb in zip(self.robot.legs, legs)]
        if all(_negligible(c, 1.0) for c in cosines):
            notes.append(f"for this robot cos(sigma_i) in {', '.join(_iv(c) for c in cosines)}, zero up to the rounding "
                         "of 90 deg to a double (the link-end axis continues the link): k_i vanishes at the full circle "
                         "only where the stroke s_i = +-l cos(sigma_i) / (2 pi) is below 1e-17 m, i.e. at v_i = 0 (B_i on "
                         "a_i), the case the paper lists on its own; elsewhere at |kappa| = 2 pi / l, K is regular")
            return self.c(st, SYMBOLIC if self.symbolic else (NOT_CONTRADICTED if w else UNTESTABLE), "; ".join(notes))
        notes.append(f"for this robot cos(sigma_i) in {', '.join(_iv(c) for c in cosines)}: k_i = 0 at the full circle "
                     "where the stroke is s_i = +-l cos(sigma_i) / (2 pi) != 0, so v_i != 0: a type I singularity at "
                     "|kappa| = 2 pi / l")
        return self.c(st, CONTRADICTED if self.symbolic else UNTESTABLE, "; ".join(notes))

    def check_S4(self, st):
        return self.c(st, UNTESTABLE, "no collision or interference model: nothing here can decide it")


def _negligible(v: arb, scale: float) -> bool:
    """|v| <= 1e-12 scale: zero but for the rounding of a geometry given in degrees (cos 90 deg = 6e-17 in doubles)."""
    return max(abs(lower(v)), abs(upper(v))) <= 1e-12 * scale


def _F2(x: arb) -> arb:
    from pcr_certify.certify.interval import F_arb

    return F_arb(2, x)


def _box_bounds(box: Box) -> str:
    return "[" + ", ".join(f"[{lo:.4g}, {hi:.4g}]" for lo, hi in zip(box.lo, box.hi)) + "]"

