"""Float evaluators of the model: the generated code over numpy.

Floats steer (which root to try, where to split, what to draw); they never
certify anything.  Every function here broadcasts over numpy arrays of
poses and curvatures.
"""

from __future__ import annotations

import math

import numpy as np

from . import _generated

__all__ = ["NUMPY", "SCALAR", "F_float", "F_scalar", "leg_function"]


# Below this |x| the float evaluator sums the power series (the closed forms
# cancel catastrophically near 0); above it, the upward recurrence from
# cos and sinc loses at most a few digits for the m <= 4 the model uses.
SERIES_RADIUS = 2.0
_SERIES_TERMS = 24


_COEFFS: dict[int, np.ndarray] = {}


def _series_coefficients(m: int) -> np.ndarray:
    """sum_n z^n / (n! (m + 1/2)_n), highest power first (for np.polyval)."""
    if m not in _COEFFS:
        c, out = 1.0, [1.0]
        for n in range(1, _SERIES_TERMS):
            c = c / (n * (m + 0.5 + n - 1))
            out.append(c)
        _COEFFS[m] = np.array(out[::-1])
    return _COEFFS[m]


def _F_series(m: int, x: np.ndarray) -> np.ndarray:
    """The power series in z = -x^2/4 by Horner's rule (|z| <= 1 here: 24 terms reach rounding level).

    Terms past rounding level for the largest |z| at hand are left out: the n-th term is below
    |z|^n / n!^2, under 2^-60 of the sum once n >= 17 for |z| <= 1 and n >= 11 for |z| <= 1/4.
    """
    z = -(x * x) / 4.0
    zmax = float(np.max(np.abs(z))) if np.size(z) else 0.0
    coeffs = _series_coefficients(m)
    keep = 17 if zmax > 0.25 else 11 if zmax > 1 / 64 else 7
    y = np.full_like(z, coeffs[-keep])
    for c in coeffs[len(coeffs) - keep + 1:]:
        y = y * z + c
    return y


def _F_recurrence(m: int, x: np.ndarray) -> np.ndarray:
    prev, cur = np.cos(x), np.sin(x) / x
    if m == 0:
        return prev
    for j in range(1, m):
        prev, cur = cur, (2 * j + 1) * (2 * j - 1) * (cur - prev) / (x * x)
    return cur


def F_float(m, x):
    """Vectorised float F(m, x) = 0F1(; m + 1/2; -x^2/4) (see symbolic.special); scalar in, scalar out."""
    m = int(m)
    scalar = np.ndim(x) == 0
    x = np.asarray(x, dtype=float)
    if m <= 1:
        # cos and sinc: no cancellation anywhere (sin(x) / x keeps sin's relative accuracy down to 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            if m == 0:
                out = np.cos(x)
            elif x.all():                    # no 0 to mend (the common case: half the time of the masks)
                out = np.sin(x) / x
            else:
                out = np.where(x == 0, 1.0, np.sin(x) / np.where(x == 0, 1.0, x))
        return float(out) if scalar else out
    small = np.abs(x) < SERIES_RADIUS
    if small.all():
        out = _F_series(m, x)
    else:
        out = np.empty_like(x)
        if small.any():
            out[small] = _F_series(m, x[small])
        big = ~small
        with np.errstate(invalid="ignore", divide="ignore"):
            out[big] = _F_recurrence(m, x[big])
    return float(out) if scalar else out


class _NumpyBackend:
    """The back end ``m`` of the generated code, for floats."""

    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    F = staticmethod(F_float)
    pi = np.pi

    @staticmethod
    def sqr(v):
        return v * v

    @staticmethod
    def frac(p, q):
        return p / q


NUMPY = _NumpyBackend()


def F_scalar(m: int, x: float) -> float:
    """F(m, x) for one Python float, for steering: cos and sinc as they are; for m >= 2 a short series
    near 0, the recurrence elsewhere.

    The recurrence loses about m decimal digits at |x| = 1/2, which steering
    does not mind; the vectorised ``F_float`` is the accurate one.
    """
    if m <= 1:
        return math.cos(x) if m == 0 else (math.sin(x) / x if x else 1.0)
    if abs(x) < 0.5:
        z = -(x * x) / 4.0
        term = total = 1.0
        for n in range(1, 9):
            term *= z / (n * (m + n - 0.5))
            total += term
        return total
    prev, cur = math.cos(x), math.sin(x) / x
    if m == 0:
        return prev
    for j in range(1, m):
        prev, cur = cur, (2 * j + 1) * (2 * j - 1) * (cur - prev) / (x * x)
    return cur


class _ScalarBackend:
    """The back end ``m`` for single Python floats: the cheapest way to steer one point."""

    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    F = staticmethod(F_scalar)
    pi = math.pi

    @staticmethod
    def sqr(v):
        return v * v

    @staticmethod
    def frac(p, q):
        return p / q


SCALAR = _ScalarBackend()


def leg_function(word: str, name: str):
    """The generated leg function ``{word}_{name}`` (takes m first)."""
    return getattr(_generated, f"{word}_{name}")

