"""Compiled strip sums of one frequency: F_c(σ_p) = Σ_j w_c,j(σ_p)·g_c,j for many slownesses σ_p.

The same product-integration weights as :func:`rail_dyn.soil.green.segment_weights` (its
docstring has the kernels and moments), summed against one row of a kernel table without
forming the (n_σ, n_s) weight matrices. Why by hand: the dispersion map evaluates 100 σ per
frequency on ~500 slownesses; NumPy's version builds ~20 temporaries of that size per frequency
(≈ 100 ns per weight), while here each segment costs one square root, one logarithm and one
arccos, the right end's root and arccos are reused as the next segment's left end, and only the
segments with s > σ are visited (the weights vanish below σ). No library forms these
closed-form weights. :func:`table_strip_sums` runs them for every row of a table in one call
(the GIL released throughout: the dashboard computes its map beside a GIL-bound sweep).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _first_segment(s: np.ndarray, sg: float) -> tuple:  # pragma: no cover
    """(j, a, √(a²−σ²), arccos(σ/a)): the first segment [s_j, s_j+1] with s_j+1 > σ (the
    segments below have zero weight), its left end a = max(s_j, σ)."""
    j = np.searchsorted(s, sg, side="right") - 1
    if j < 0:
        j = 0
    a = max(s[j], sg)
    ra = math.sqrt(max(a * a - sg * sg, 0.0))
    acos_a = math.acos(min(max(sg / a, -1.0), 1.0)) if (sg > 0 and a > 0) else 0.0
    return j, a, ra, acos_a


@njit(cache=True, nogil=True)
def _moments(a: float, ra: float, acos_a: float, b: float, sg: float) -> tuple:  # pragma: no cover
    """The zeroth and first moments over the segment [a, b] of the zz, rr and rz kernels of
    :func:`rail_dyn.soil.green.segment_weights` at σ = ``sg``, with the left end's root ``ra``
    and arccos ``acos_a`` carried over: (√(b²−σ²), arccos(σ/b), zz0, zz1, rr0, rr1, rz0, rz1)."""
    s2 = sg * sg
    rb = math.sqrt(max(b * b - s2, 0.0))
    if sg > 0:
        dL = math.log((b + rb) / (a + ra))
        acos_b = math.acos(min(max(sg / b, -1.0), 1.0))
        dA = acos_b - acos_a
    else:
        dL = 0.0
        acos_b = 0.0
        dA = 0.0
    return (rb, acos_b, rb - ra, 0.5 * (b * rb - a * ra + s2 * dL), sg * dA, s2 * dL, sg * dL,
            sg * (rb - ra))



@njit(cache=True, nogil=True)
def _strip_sums(s: np.ndarray, sig: np.ndarray, gzz: np.ndarray, grr: np.ndarray,
                gtt: np.ndarray, grz: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """out[:, p] = the sums at σ = sig[p]. Each term is ((w₀ g₀ + w₁ g₁)/h) with real w and h,
    written on the real and imaginary parts: the values of the complex form (numba turns a
    real operand into a complex one, and its complex division by h + 0i divides both parts by
    h), without its complex products by zero and the branches of the complex division."""
    n_s = s.size
    for p in range(sig.size):
        sg = sig[p]
        j, a, ra, acos_a = _first_segment(s, sg)
        zr = zi = rr_r = rr_i = tr = ti = xr = xi = 0.0
        for i in range(j, n_s - 1):
            s0 = s[i]
            s1 = s[i + 1]
            b = max(s1, sg)
            if not b > a:
                continue
            rb, acos_b, zz0, zz1, rr0, rr1, rz0, rz1 = _moments(a, ra, acos_a, b, sg)
            h = s1 - s0
            w0 = s1 * zz0 - zz1
            w1 = zz1 - s0 * zz0
            g0 = gzz[i]
            g1 = gzz[i + 1]
            zr += (w0 * g0.real + w1 * g1.real) / h
            zi += (w0 * g0.imag + w1 * g1.imag) / h
            w0 = s1 * rr0 - rr1
            w1 = rr1 - s0 * rr0
            g0 = grr[i]
            g1 = grr[i + 1]
            rr_r += (w0 * g0.real + w1 * g1.real) / h
            rr_i += (w0 * g0.imag + w1 * g1.imag) / h
            t0 = zz0 - rr0
            t1 = zz1 - rr1
            w0 = s1 * t0 - t1
            w1 = t1 - s0 * t0
            g0 = gtt[i]
            g1 = gtt[i + 1]
            tr += (w0 * g0.real + w1 * g1.real) / h
            ti += (w0 * g0.imag + w1 * g1.imag) / h
            w0 = s1 * rz0 - rz1
            w1 = rz1 - s0 * rz0
            g0 = grz[i]
            g1 = grz[i + 1]
            xr += (w0 * g0.real + w1 * g1.real) / h
            xi += (w0 * g0.imag + w1 * g1.imag) / h
            a = b
            ra = rb
            acos_a = acos_b
        out[0, p] = complex(zr, zi)
        out[1, p] = complex(rr_r, rr_i)
        out[2, p] = complex(tr, ti)
        out[3, p] = complex(xr, xi)


def strip_sums(s: np.ndarray, sigma: np.ndarray, zz: np.ndarray, rr: np.ndarray,
               tt: np.ndarray, rz: np.ndarray) -> np.ndarray:
    """(4, n_σ) complex: Σ_j w_c,j(σ_p)·g_c,j for c = zz, rr, tt, rz, with the weights of
    :func:`rail_dyn.soil.green.segment_weights` on the slowness grid ``s`` (s/m, increasing)
    at the slownesses ``sigma`` (s/m, ≥ 0) and ``zz`` … ``rz`` one kernel-table row each on
    ``s`` (g linear between samples; the grid ends where the row does)."""
    s = np.ascontiguousarray(s, dtype=float)
    sig = np.ascontiguousarray(np.atleast_1d(sigma), dtype=float)
    out = np.empty((4, sig.size), dtype=complex)
    rows = [np.ascontiguousarray(r, dtype=complex) for r in (zz, rr, tt, rz)]
    _strip_sums(s, sig, *rows, out)
    return out


@njit(cache=True, nogil=True)
def _table_strip_sums(s: np.ndarray, omega: np.ndarray, akx: np.ndarray, order: np.ndarray,
                      bounds: np.ndarray, k_max: float, zz: np.ndarray, rr: np.ndarray,
                      tt: np.ndarray, rz: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """:func:`_strip_sums` of every table row m at the points ``order[bounds[m]:bounds[m+1]]``
    (σ = akx/ω_m), on the columns that contribute: from the last s at or below the row's
    smallest σ to the first s with ω_m·s beyond ``k_max`` (the table is 0 from there on; that
    node still closes the last live segment)."""
    n_s = s.size
    for m in range(omega.size):
        b0 = bounds[m]
        b1 = bounds[m + 1]
        if b1 == b0:
            continue
        wm = omega[m]
        amin = akx[order[b0]]
        for q in range(b0, b1):
            amin = min(amin, akx[order[q]])
        j0 = max(np.searchsorted(s, amin / wm, side="right") - 1, 0)
        j1 = min(np.searchsorted(s, k_max / wm, side="right") + 1, n_s)
        sig = np.empty(b1 - b0)
        for q in range(b0, b1):
            sig[q - b0] = akx[order[q]] / wm
        part = np.empty((4, b1 - b0), dtype=np.complex128)
        _strip_sums(s[j0:j1], sig, zz[m, j0:j1], rr[m, j0:j1], tt[m, j0:j1], rz[m, j0:j1],
                    part)
        for q in range(b0, b1):
            for c in range(4):
                out[c, order[q]] = part[c, q - b0]


def table_strip_sums(s: np.ndarray, omega: np.ndarray, row: np.ndarray, akx: np.ndarray,
                     k_max: float, zz: np.ndarray, rr: np.ndarray, tt: np.ndarray,
                     rz: np.ndarray) -> np.ndarray:
    """(4, n_points) complex: :func:`strip_sums` of every point at σ = ``akx``/ω of its table
    row ``row`` (``omega`` (n_ω,) rad/s > 0, ``zz`` … ``rz`` (n_ω, n_s) on ``s``), in one
    compiled call that releases the GIL (a dispersion map: 60 rows of 100 points; per-row
    calls from Python took the GIL back 60 times, waiting for it each time beside a busy
    thread)."""
    order = np.argsort(row, kind="stable")
    bounds = np.searchsorted(row[order], np.arange(np.asarray(omega).size + 1))
    out = np.zeros((4, akx.size), dtype=complex)
    tabs = [np.ascontiguousarray(t, dtype=complex) for t in (zz, rr, tt, rz)]
    _table_strip_sums(np.ascontiguousarray(s, dtype=float),
                      np.ascontiguousarray(omega, dtype=float),
                      np.ascontiguousarray(akx, dtype=float), order, bounds, float(k_max),
                      *tabs, out)
    return out


@njit(cache=True, nogil=True)
def _segment_weights(s: np.ndarray, sig: np.ndarray, w: np.ndarray) -> None:  # pragma: no cover
    """w[c, p, :] = the weights of :func:`rail_dyn.soil.green.segment_weights` at σ = sig[p]
    (c = zz, rr, tt, rz), segment by segment as :func:`_strip_sums`."""
    n_s = s.size
    for p in range(sig.size):
        for c in range(4):
            for i in range(n_s):
                w[c, p, i] = 0.0
        sg = sig[p]
        j, a, ra, acos_a = _first_segment(s, sg)
        for i in range(j, n_s - 1):
            s0 = s[i]
            s1 = s[i + 1]
            b = max(s1, sg)
            if not b > a:
                continue
            rb, acos_b, zz0, zz1, rr0, rr1, rz0, rz1 = _moments(a, ra, acos_a, b, sg)
            h = s1 - s0
            w[0, p, i] += (s1 * zz0 - zz1) / h
            w[0, p, i + 1] += (zz1 - s0 * zz0) / h
            w[1, p, i] += (s1 * rr0 - rr1) / h
            w[1, p, i + 1] += (rr1 - s0 * rr0) / h
            t0 = zz0 - rr0
            t1 = zz1 - rr1
            w[2, p, i] += (s1 * t0 - t1) / h
            w[2, p, i + 1] += (t1 - s0 * t0) / h
            w[3, p, i] += (s1 * rz0 - rz1) / h
            w[3, p, i + 1] += (rz1 - s0 * rz0) / h
            a = b
            ra = rb
            acos_a = acos_b


def segment_weight_stack(s: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """(4, n_σ, n_s) float: the product-integration weights of
    :func:`rail_dyn.soil.green.segment_weights` (zz, rr, tt, rz) on the grid ``s`` (s/m,
    increasing) at the slownesses ``sigma`` (s/m, ≥ 0; flattened), compiled: only the segments
    with s > σ are visited, one root, logarithm and arccos per segment, and no temporaries
    (the NumPy form made ~40 passes over (n_σ, n_s) arrays; a moving solve needs one σ)."""
    s = np.ascontiguousarray(s, dtype=float)
    sig = np.ascontiguousarray(np.ravel(sigma), dtype=float)
    w = np.empty((4, sig.size, s.size))
    _segment_weights(s, sig, w)
    return w
