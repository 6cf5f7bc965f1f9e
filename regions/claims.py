"""The paper's claims about where singularities can and cannot occur, checked on a certified map.

Each check reads only proven facts of the map (the verifier re-proves them)
and says ``confirmed on X0``, ``contradicted`` (with the witness leaf) or
``not testable on X0`` (the map holds nothing that bears on the claim).
"Confirmed on X0" is only that: no counterexample inside this box, for
this robot.

* Sec. 4.1: 3-RFP and 3-FRP have no type II singularity ("their Pluecker
  lines will never intersect in praxis due to mechanical interferences").
  A ``type2`` leaf is a pose pair with det J proven of opposite signs, a
  zero of det J in between; the map knows no interference, so a
  contradiction reads "det J = 0 is proven at a pose of X0; whether the
  robot can get there is a matter of its collision model".
Verdicts are ``confirmed on X0`` only when nothing in the map is undecided;
otherwise ``not contradicted on X0``.

* Sec. 4.2: type I singularities occur at |kappa_i| = 2 pi / l (all designs
  but 3-FPR and 3-RPF, for which the paper says they do not).  A ``limit``
  cell is a posture proven to reach the end of the curvature range
  (|kappa| = 2 pi / l when the limits are the full circle) inside its box,
  with dg/dk, i.e. k_i, proven nonzero all over the cell: K stays regular
  there, no type I singularity.
* Sec. 4.2 (3-RFR): the type I singularities are at kappa_i = 0 (the
  straight link): every proven fold cell must contain kappa = 0.
* Sec. 4.2: type I singularities separate leg posture counts: every leaf
  with a proven fold has two poses with different posture counts (the fold
  witness), and no ``regular`` mode sits on a fold.  (True by construction
  of the proofs; listed so that the report states it.)
"""

from __future__ import annotations

import math

from pcr_certify.certify.data import CellKind

FOLD, LIMIT = CellKind.FOLD, CellKind.LIMIT

__all__ = ["check_claims"]

CONFIRMED, CONTRADICTED, UNTESTABLE = "confirmed on X0", "contradicted", "not testable on X0"
NOT_CONTRADICTED = "not contradicted on X0"   # no counterexample proven, but undecided volume could hide one
AT_WITNESS = "confirmed at a witness"         # the claim is about particular poses: one is proven


def _undecided(leaves) -> bool:
    return any(m.status == "undecided" for lf in leaves for m in lf.modes) or \
        any(c.kind == "unresolved" for lf in leaves for leg in lf.legs for c in leg)


def _claim(claim: str, where: str, verdict: str, evidence: str) -> dict:
    return {"claim": claim, "paper": where, "verdict": verdict, "evidence": evidence}


def _box_text(leaf) -> str:
    return "[" + ", ".join(f"[{lo!r}, {hi!r}]" for lo, hi in zip(leaf.box.lo, leaf.box.hi)) + "]"


def check_claims(robot, leaves) -> list[dict]:
    design = robot.design
    out = []
    if design in ("RFP", "FRP"):
        out.append(_no_type2(robot, leaves))
    out.append(_full_circle(robot, leaves))
    if design == "RFR":
        out.append(_rfr_folds_at_straight(leaves))
    out.append(_folds_change_counts(leaves))
    return out


def _no_type2(robot, leaves) -> dict:
    claim = f"{robot.design_name} has no type II singularity"
    for lf in leaves:
        for m in lf.modes:
            if m.status == "type2":
                (p, _), (q, _) = m.witness
                return _claim(claim, "Sec. 4.1", CONTRADICTED,
                              f"leaf {lf.box.path!r} {_box_text(lf)}, mode {list(m.postures) if m.postures else 'all'}: "
                              f"det J > 0 at {list(p)} and < 0 at {list(q)} (proven), so det J = 0 between them "
                              "(the map has no collision model: the paper's 'in praxis' caveat is not checked)")
    if _undecided(leaves):
        return _claim(claim, "Sec. 4.1", NOT_CONTRADICTED,
                      "no type II singularity proven in X0; some volume is undecided (see the volumes)")
    return _claim(claim, "Sec. 4.1", CONFIRMED, "every mode of every leaf is regular or not a working mode")


def _full_circle(robot, leaves) -> dict:
    fpr_like = robot.design in ("FPR", "RPF")
    claim = (f"{robot.design_name}: " + ("no type I singularity at |kappa| = 2 pi / l" if fpr_like
                                         else "a type I singularity occurs at |kappa| = 2 pi / l"))
    full = [math.isclose(abs(v), 2 * math.pi / leg.link_length, rel_tol=1e-12)
            for leg in robot.legs for v in leg.k_range]
    if not any(full):
        return _claim(claim, "Sec. 4.2", UNTESTABLE, "the curvature limits are not the full circle")
    for lf in leaves:
        for i, leg in enumerate(lf.legs):
            for c in leg:
                if c.kind == LIMIT and c.sign:
                    evidence = (f"leaf {lf.box.path!r} {_box_text(lf)}, leg {i + 1}: a posture reaches the curvature "
                                f"limit inside the box with dg/dk of sign {c.sign:+d} proven on "
                                f"[{c.lo!r}, {c.hi!r}], so k_{i + 1} != 0 there and K is regular")
                    return _claim(claim, "Sec. 4.2", AT_WITNESS if fpr_like else CONTRADICTED, evidence)
    return _claim(claim, "Sec. 4.2", UNTESTABLE, "no posture is proven to reach |kappa| = 2 pi / l inside X0")


def _rfr_folds_at_straight(leaves) -> dict:
    claim = "3-RFR: type I singularities at kappa_i = 0 (straight link)"
    folds = 0
    for lf in leaves:
        for i, leg in enumerate(lf.legs):
            for c in leg:
                if c.kind == FOLD:
                    folds += 1
                    if not c.lo <= 0.0 <= c.hi:
                        return _claim(claim, "Sec. 4.2", CONTRADICTED,
                                      f"leaf {lf.box.path!r}, leg {i + 1}: a proven fold in [{c.lo!r}, {c.hi!r}], "
                                      "away from kappa = 0")
    if not folds:
        return _claim(claim, "Sec. 4.2", UNTESTABLE, "no fold proven inside X0")
    return _claim(claim, "Sec. 4.2", NOT_CONTRADICTED if _undecided(leaves) else CONFIRMED,
                  f"all {folds} proven fold cells contain kappa = 0"
                  + ("; undecided volume remains, where others could hide" if _undecided(leaves) else ""))


def _folds_change_counts(leaves) -> dict:
    claim = "type I singularities are where the number of leg postures changes"
    folds = [(lf, c) for lf in leaves for leg in lf.legs for c in leg if c.kind == FOLD]
    if not folds:
        return _claim(claim, "Sec. 4.2, Fig. 14", UNTESTABLE, "no fold proven inside X0")
    bad = [(lf, c) for lf, c in folds if c.witness is None or c.witness[0].count == c.witness[1].count]
    if bad:
        lf, c = bad[0]
        return _claim(claim, "Sec. 4.2, Fig. 14", CONTRADICTED, f"leaf {lf.box.path!r}: a fold without a count change")
    return _claim(claim, "Sec. 4.2, Fig. 14", CONFIRMED,
                  f"{len(folds)} proven folds, each with two poses of different posture counts in its cell")
