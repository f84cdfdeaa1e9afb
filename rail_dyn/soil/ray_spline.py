"""The not-a-knot cubic spline of the per-speed ray values, fitted without scipy's per-call
overhead.

:class:`rail_dyn.soil.green.RayValues` fits one spline of k_x·F in ln k_x per component and
speed (three per speed for Model 1 with EA; a study case solves ~35 speeds). Fitting ~500
points with :class:`scipy.interpolate.CubicSpline` cost 0.2–0.8 ms, mostly its input checks and
the banded-solver wrapper, against ~10 µs of arithmetic. The spline here is the same spline —
the not-a-knot end conditions and the first-derivative formulation of
:class:`~scipy.interpolate.CubicSpline` (de Boor, *A Practical Guide to Splines*, ch. IV), the
tridiagonal system solved by the Thomas algorithm (interior rows are diagonally dominant; the
two end rows are eliminated first) — and it is evaluated by scipy's
:class:`~scipy.interpolate.PPoly` (``construct_fast``). ``tests/soil/test_ray_spline.py`` checks
it against ``CubicSpline``.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.interpolate import CubicSpline, PPoly


@njit(cache=True, nogil=True, inline="always")
def _over(z: complex, a: float) -> complex:
    """z/a for a real divisor a: two real divisions (numba's complex ÷ real goes through the
    general complex division)."""
    return complex(z.real / a, z.imag / a)


@njit(cache=True, nogil=True)
def _not_a_knot_coefficients(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """PPoly coefficients (4, n − 1) of the not-a-knot cubic spline through (x, y), n ≥ 4 (y
    complex)."""
    n = x.size
    dx = np.empty(n - 1)
    slope = np.empty(n - 1, dtype=y.dtype)
    for i in range(n - 1):
        dx[i] = x[i + 1] - x[i]
        slope[i] = _over(y[i + 1] - y[i], dx[i])
    sub = np.empty(n)
    diag = np.empty(n)
    sup = np.empty(n)
    b = np.empty(n, dtype=y.dtype)
    d0 = x[2] - x[0]
    diag[0], sup[0] = dx[1], d0
    b[0] = _over((dx[0] + 2 * d0) * dx[1] * slope[0] + dx[0] ** 2 * slope[1], d0)
    for i in range(1, n - 1):
        sub[i], diag[i], sup[i] = dx[i], 2 * (dx[i - 1] + dx[i]), dx[i - 1]
        b[i] = 3 * (dx[i] * slope[i - 1] + dx[i - 1] * slope[i])
    d1 = x[n - 1] - x[n - 3]
    sub[n - 1], diag[n - 1] = d1, dx[n - 3]
    b[n - 1] = _over(dx[n - 2] ** 2 * slope[n - 3]
                     + (2 * d1 + dx[n - 2]) * dx[n - 3] * slope[n - 2], d1)
    # Thomas algorithm: forward elimination, back substitution
    for i in range(1, n):
        f = sub[i] / diag[i - 1]
        diag[i] -= f * sup[i - 1]
        b[i] -= f * b[i - 1]
    s = np.empty(n, dtype=y.dtype)
    s[n - 1] = _over(b[n - 1], diag[n - 1])
    for i in range(n - 2, -1, -1):
        s[i] = _over(b[i] - sup[i] * s[i + 1], diag[i])
    c = np.empty((4, n - 1), dtype=y.dtype)
    for i in range(n - 1):
        t = _over(s[i] + s[i + 1] - 2 * slope[i], dx[i])
        c[0, i] = _over(t, dx[i])
        c[1, i] = _over(slope[i] - s[i], dx[i]) - t
        c[2, i] = s[i]
        c[3, i] = y[i]
    return c


def not_a_knot_spline(x: np.ndarray, y: np.ndarray) -> PPoly:
    """The not-a-knot cubic spline through (x, y) (1-D, x strictly increasing, y complex),
    extrapolating; the same spline as ``CubicSpline(x, y, extrapolate=True)``."""
    x = np.ascontiguousarray(x, dtype=float)
    y = np.ascontiguousarray(y, dtype=complex)
    if x.size < 4:
        return CubicSpline(x, y, extrapolate=True)
    return PPoly.construct_fast(_not_a_knot_coefficients(x, y), x, extrapolate=True)


@njit(cache=True, nogil=True)
def _strip_values(c: np.ndarray, x: np.ndarray, lk: np.ndarray, ak: np.ndarray,
                  pos: np.ndarray, beyond: np.ndarray, negate: bool, out: np.ndarray) -> None:
    """out = p(min(lk, x[-1]))/ak, conjugated where ``pos``, negated if ``negate``, 0 where
    ``beyond``; p the cubic PPoly (c (4, n − 1), breakpoints x), evaluated as scipy's PPoly
    (interval x[j] ≤ t < x[j+1], the end intervals extrapolating; the sum of c[3 − m]·(t −
    x[j])^m in that order): what :class:`rail_dyn.soil.green._RayStrip` did in six NumPy passes,
    in one loop without the GIL."""
    last = x.size - 2
    x_end = x[x.size - 1]
    j = 0
    t_prev = -np.inf
    for i in range(lk.size):
        if beyond[i]:
            out[i] = 0.0
            continue
        t = min(lk[i], x_end)
        # j = the last breakpoint ≤ t, in [0, last] (np.searchsorted(x, t, "right") − 1,
        # clipped): walked forward from the previous point's interval while the points ascend
        # (the solver's wavenumbers do), searched afresh otherwise
        if t >= t_prev:
            while j < last and x[j + 1] <= t:
                j += 1
        else:
            j = min(max(np.searchsorted(x, t, side="right") - 1, 0), last)
        t_prev = t
        d = t - x[j]
        z = d
        v = c[3, j] + c[2, j] * z
        z *= d
        v += c[1, j] * z
        z *= d
        v += c[0, j] * z
        a = ak[i]
        y = complex(v.real / a, v.imag / a)  # (a real divisor: two real divisions)
        if pos[i]:
            y = y.conjugate()
        out[i] = -y if negate else y


@njit(cache=True, nogil=True)
def _strip_rows(lkr: np.ndarray, kv: np.ndarray, n: np.ndarray, lk: np.ndarray, ak: np.ndarray,
                pos: np.ndarray, beyond: np.ndarray, negate: bool, out: np.ndarray) -> None:
    """Row i of ``out`` = :func:`strip_values` of the not-a-knot spline through (lkr[i, :n[i]],
    kv[i, :n[i]]) at (lk[i], ak[i], pos, beyond[i]): the fit and the evaluation of many speeds'
    ray splines in one compiled call (every n[i] ≥ 4)."""
    for i in range(lkr.shape[0]):
        m = n[i]
        x = np.ascontiguousarray(lkr[i, :m])
        c = _not_a_knot_coefficients(x, np.ascontiguousarray(kv[i, :m]))
        _strip_values(c, x, lk[i], ak[i], pos, beyond[i], negate, out[i])


def strip_rows(lkr: np.ndarray, kv: np.ndarray, n: np.ndarray, lk: np.ndarray, ak: np.ndarray,
               pos: np.ndarray, beyond: np.ndarray, negate: bool = False) -> np.ndarray:
    """Per row i (one speed): the not-a-knot spline through (lkr[i, :n[i]], kv[i, :n[i]]) (ln
    k_x, complex values; n[i] ≥ 4) evaluated as :func:`strip_values` at ``lk[i]`` over ``ak[i]``,
    conjugated where ``pos``, negated if ``negate``, zero where ``beyond[i]``: complex, the
    shape of ``lk`` (n_rows, n_points). The same spline and evaluation as
    :func:`not_a_knot_spline` + :func:`strip_values` row by row (tests/soil/test_ray_spline.py),
    without their per-row calls."""
    out = np.empty(lk.shape, dtype=complex)
    _strip_rows(np.ascontiguousarray(lkr, dtype=float), np.ascontiguousarray(kv, dtype=complex),
                np.ascontiguousarray(n, dtype=np.int64), np.ascontiguousarray(lk, dtype=float),
                np.ascontiguousarray(ak, dtype=float), np.ascontiguousarray(pos, dtype=np.bool_),
                np.ascontiguousarray(beyond, dtype=np.bool_), negate, out)
    return out


def strip_values(spline: PPoly, lk: np.ndarray, ak: np.ndarray, pos: np.ndarray,
                 beyond: np.ndarray, negate: bool = False) -> np.ndarray:
    """``spline`` (a cubic PPoly in ln k_x) at ``lk`` (clipped to its last breakpoint) over
    ``ak``, conjugated where ``pos``, negated if ``negate``, zero where ``beyond`` (complex,
    the shape of ``lk``): the per-component step of :class:`rail_dyn.soil.green._RayStrip`."""
    c = np.ascontiguousarray(spline.c, dtype=complex)
    out = np.empty(lk.shape, dtype=complex)
    if c.ndim != 2 or c.shape[0] != 4:  # (a spline of < 4 points from CubicSpline: generic)
        y = spline(np.minimum(lk, float(spline.x[-1]))) / ak
        y = np.where(pos, np.conj(y), y)
        y = -y if negate else y
        y[beyond] = 0.0
        return y
    _strip_values(c, np.ascontiguousarray(spline.x, dtype=float), lk.ravel(), ak.ravel(),
                  pos.ravel(), beyond.ravel(), negate, out.reshape(-1))
    return out


__all__ = ["not_a_knot_spline", "strip_rows", "strip_values"]
