"""The one special-function family the model needs, analytic through k = 0.

    F(m, x) = 0F1(; m + 1/2; -x^2 / 4)

so that F(0, x) = cos x and F(1, x) = sinc x = sin x / x, and in general
F(m, x) = (2m - 1)!! j_{m-1}(x) / x^(m-1) with j_n the spherical Bessel
function.  The family is closed under differentiation,

    d/dx F(m, x) = -x / (2m + 1) * F(m + 1, x),

which is why the whole kinematic model (link tip, its k-derivative, second
derivatives) can be written without ever dividing by k: the constant-curvature
link of kinematics.md is

    u1(k)    = l * [ (x/2) * F(1, x/2)^2 ,  F(1, x) ],   x = l k,

and SymPy's chain rule only ever produces F(m, .) with m = 1, 2, 3, ...
Every F is even, F(m, 0) = 1 and |F(m, x)| <= 1 on the real line (it is a
normalised average of cos(x t)), facts the interval layer uses.

This module holds the SymPy class; the float evaluator is
``symbolic.numeric.F_float`` and the interval (Arb) one ``certify.interval.F_arb``.
"""

from __future__ import annotations

import sympy

__all__ = ["F"]


class F(sympy.Function):
    """F(m, x) = 0F1(; m + 1/2; -x^2/4); F(1, x) is sinc x."""

    nargs = 2

    @classmethod
    def eval(cls, m, x):
        if x.is_zero:
            return sympy.S.One
        if m == 0:
            return sympy.cos(x)
        if x.could_extract_minus_sign():  # even in x: keep one canonical form
            return cls(m, -x)
        return None

    def fdiff(self, argindex=2):
        if argindex != 2:
            raise sympy.ArgumentIndexError(self, argindex)
        m, x = self.args
        return -x / (2 * m + 1) * F(m + 1, x)

    def _eval_rewrite_as_sin(self, m, x, **kwargs):
        """Closed form by the recurrence F(m+1) = (2m+1)(2m-1)(F(m) - F(m-1))/x^2."""
        m = int(m)
        prev, cur = sympy.cos(x), sympy.sin(x) / x
        if m == 0:
            return prev
        for j in range(1, m):
            prev, cur = cur, (2 * j + 1) * (2 * j - 1) * (cur - prev) / x**2
        return cur

    _eval_rewrite_as_cos = _eval_rewrite_as_sin

    def _eval_evalf(self, prec):
        m, x = self.args
        if not (m.is_Integer and x.is_number):
            return None
        return sympy.hyper([], [m + sympy.S.Half], -x**2 / 4)._eval_evalf(prec)
