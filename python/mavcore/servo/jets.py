"""Truncated Taylor series ("jets") in time for exact higher derivatives.

A jet of order K is an array ``(..., K + 1)`` of normalised Taylor coefficients
``a_k = x^(k)(t) / k!``. Propagating jets through Γ^-1 and arctan gives the 3rd and 4th
derivatives that the flatness map (2.38)-(2.41) needs without hand-written tensors of
third and fourth partial derivatives, and without finite differences.
"""

from __future__ import annotations

from math import factorial

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def from_derivatives(derivs: ArrayLike) -> FloatArray:
    """Jet from derivatives stacked on the last axis: (x, ẋ, ẍ, ...)."""
    d = np.asarray(derivs, dtype=float)
    return d / np.array([factorial(k) for k in range(d.shape[-1])])


def to_derivatives(jet: ArrayLike) -> FloatArray:
    """Derivatives (x, ẋ, ẍ, ...) of a jet."""
    a = np.asarray(jet, dtype=float)
    return a * np.array([factorial(k) for k in range(a.shape[-1])])


def mul(a: FloatArray, b: FloatArray) -> FloatArray:
    """Product (Cauchy product of the coefficients)."""
    a, b = np.broadcast_arrays(a, b)
    out = np.zeros_like(a)
    for k in range(a.shape[-1]):
        out[..., k] = np.sum(a[..., : k + 1] * b[..., k::-1], axis=-1)
    return out


def div(a: FloatArray, b: FloatArray) -> FloatArray:
    """Quotient a / b (b_0 != 0)."""
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    out = np.zeros_like(a)
    for k in range(a.shape[-1]):
        acc = (
            a[..., k] - np.sum(b[..., 1 : k + 1] * out[..., k - 1 :: -1][..., :k], axis=-1)
            if k
            else a[..., 0]
        )
        out[..., k] = acc / b[..., 0]
    return out


def sqrt(a: FloatArray) -> FloatArray:
    """Square root (a_0 > 0)."""
    a = np.asarray(a, float)
    out = np.zeros_like(a)
    out[..., 0] = np.sqrt(a[..., 0])
    for k in range(1, a.shape[-1]):
        cross = np.sum(out[..., 1:k] * out[..., k - 1 : 0 : -1], axis=-1) if k > 1 else 0.0
        out[..., k] = (a[..., k] - cross) / (2.0 * out[..., 0])
    return out


def derivative(a: FloatArray) -> FloatArray:
    """Jet of the time derivative (one order lower)."""
    a = np.asarray(a, float)
    return a[..., 1:] * np.arange(1, a.shape[-1])


def integrate(da: FloatArray, value: ArrayLike) -> FloatArray:
    """Jet whose derivative is ``da`` and whose value is ``value`` (one order higher)."""
    da = np.asarray(da, float)
    out = np.zeros(da.shape[:-1] + (da.shape[-1] + 1,))
    out[..., 0] = value
    out[..., 1:] = da / np.arange(1, da.shape[-1] + 1)
    return out


def atan(a: FloatArray) -> FloatArray:
    """arctan, from d/dt atan(u) = u̇ / (1 + u²)."""
    a = np.asarray(a, float)
    one_plus = mul(a, a)
    one_plus[..., 0] += 1.0
    return integrate(div(derivative(a), one_plus[..., :-1]), np.arctan(a[..., 0]))


def atan2(y: FloatArray, x: FloatArray) -> FloatArray:
    """atan2(y, x), from d/dt = (x ẏ - y ẋ) / (x² + y²)."""
    y, x = np.broadcast_arrays(np.asarray(y, float), np.asarray(x, float))
    num = mul(x[..., :-1], derivative(y)) - mul(y[..., :-1], derivative(x))
    den = (mul(x, x) + mul(y, y))[..., :-1]
    return integrate(div(num, den), np.arctan2(y[..., 0], x[..., 0]))


def sincos(a: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(sin a, cos a) by the coupled recurrences s' = c a', c' = -s a'."""
    a = np.asarray(a, float)
    s = np.zeros_like(a)
    c = np.zeros_like(a)
    s[..., 0] = np.sin(a[..., 0])
    c[..., 0] = np.cos(a[..., 0])
    for k in range(1, a.shape[-1]):
        j = np.arange(1, k + 1)
        ja = j * a[..., 1 : k + 1]
        s[..., k] = np.sum(ja * c[..., k - 1 :: -1][..., :k], axis=-1) / k
        c[..., k] = -np.sum(ja * s[..., k - 1 :: -1][..., :k], axis=-1) / k
    return s, c
