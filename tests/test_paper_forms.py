"""The derived J rows and K entries equal the paper's closed forms, symbolically.

For each design the closure of kinematics.md is differentiated by SymPy and
compared with the paper's Eqs. 10-18, 25-26, 34-35, 40-41, 44-45, 49-50,
64-65 and 73-74, written with the paper's own u_i1 (Eq. 1) and E_i (Eq. 3):
J_i = c dg/d(x, y, phi) and k_i = -c dg/dk with one constant c per design.
The difference simplifies to exactly 0: a proof, not a sampled check.
"""

from __future__ import annotations

import pytest
import sympy as sp
from pcr_certify.symbolic.designs import DESIGNS
from pcr_certify.symbolic.model import leg_model

pytestmark = pytest.mark.slow


def vanishes(expr) -> bool:
    return sp.simplify(expr.rewrite(sp.sin)) == 0


@pytest.mark.parametrize("word", list(DESIGNS))
def test_derived_row_equals_the_papers(word):
    m = leg_model(word)
    for derived, paper in zip(m.row, m.paper_row):
        assert vanishes(derived - paper)


@pytest.mark.parametrize("word", list(DESIGNS))
def test_derived_entry_equals_the_papers(word):
    m = leg_model(word)
    assert vanishes(m.entry - m.paper_entry)


@pytest.mark.parametrize("word", list(DESIGNS))
def test_factor_is_a_nonzero_constant(word):
    m = leg_model(word)
    assert m.factor == (sp.Rational(1, 2) if word in ("RFR", "FRR", "RRF") else 1)
