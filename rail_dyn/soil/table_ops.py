"""Compiled, GIL-free passes over a moving-solver kernel table (green.KernelTable).

A table row m holds g_c(s_j, ω_m) on the slowness grid; the points with k = ω_m·s_j > k_max
(beyond the coupling cut-off) are exact zeros. Because s increases along a row, the live points
of row m are a *prefix*: columns j < ``ends[m]``. Two passes use that:

- :func:`fill_table`: the kernel's values on the live points (a flat array, row by row) times
  the coupling weight, scattered into the four (n_ω, n_s) component arrays, zeros after each
  row's prefix — one write of each table entry. The NumPy form (a boolean-mask gather of k and
  ω, a boolean-mask scatter per component into a zeroed array, the weight product as a
  temporary) cost about as much CPU time as the kernel itself and held the GIL in its
  mask indexing.
- :func:`row_sums`: Σ_j g_c(s_j, ω_m)·w_j over the columns j0 + q (q < w.size) of the first
  ``n_rows`` rows, for real weights w (one speed's product-integration weights), each row only
  up to its live prefix. It replaces a complex matrix-vector product through NumPy's ``@``:
  NumPy keeps the GIL for a gufunc whose output has fewer than 500 elements (here one value
  per row, ~500 rows), so two study threads serialised on it; this loop releases the GIL and
  skips the zero tail of each row.

Why by hand: neither is a library operation (a ragged scatter with a weight; a matrix-vector
product restricted to ragged row prefixes); both are a few lines of loops.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["live_ends", "live_wavenumbers", "fill_table", "row_sums"]


@njit(cache=True, nogil=True)
def _live_ends(omega: np.ndarray, s: np.ndarray, k_max: float,
               ends: np.ndarray) -> int:  # pragma: no cover - compiled
    """ends[m] = number of j with ω_m·s_j ≤ k_max (the same product and comparison as the
    NumPy mask ``omega[:, None] * s[None, :] <= k_max``); returns Σ ends."""
    total = 0
    for m in range(omega.size):
        n = 0
        while n < s.size and omega[m] * s[n] <= k_max:
            n += 1
        ends[m] = n
        total += n
    return total


def live_ends(omega: np.ndarray, s: np.ndarray, k_max: float) -> np.ndarray:
    """Per row of a table on ``omega`` (rad/s, > 0) × ``s`` (s/m, increasing): the length of its
    live prefix, int64 (n_ω,)."""
    ends = np.empty(omega.size, dtype=np.int64)
    _live_ends(np.ascontiguousarray(omega, dtype=float), np.ascontiguousarray(s, dtype=float),
               float(k_max), ends)
    return ends


@njit(cache=True, nogil=True)
def _live_wavenumbers(omega: np.ndarray, s: np.ndarray, ends: np.ndarray,
                      k: np.ndarray) -> None:  # pragma: no cover - compiled
    p = 0
    for m in range(omega.size):
        for j in range(ends[m]):
            k[p] = omega[m] * s[j]
            p += 1


def live_wavenumbers(omega: np.ndarray, s: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """k = ω_m·s_j (rad/m) on the live points, row by row: ``K[live]`` of the NumPy form
    (the same product)."""
    k = np.empty(int(ends.sum()))
    _live_wavenumbers(np.ascontiguousarray(omega, dtype=float),
                      np.ascontiguousarray(s, dtype=float), ends, k)
    return k


@njit(cache=True, nogil=True)
def _fill(values: np.ndarray, weight: np.ndarray, ends: np.ndarray,
          out: np.ndarray) -> None:  # pragma: no cover - compiled
    n_w, n_s = out.shape
    p0 = 0
    for m in range(n_w):
        e = ends[m]
        for j in range(e):
            out[m, j] = values[p0 + j] * weight[p0 + j]
        for j in range(e, n_s):
            out[m, j] = 0.0
        p0 += e


def fill_table(values: np.ndarray, weight: np.ndarray, ends: np.ndarray,
               n_s: int) -> np.ndarray:
    """(n_ω, n_s) complex: ``values`` (n_live,) complex on the live points row by row, times
    ``weight`` (n_live,) real, in each row's prefix of ``ends`` columns; 0 after it (what the
    NumPy form ``arr = zeros(...); arr[live] = values * weight`` gives, bit for bit)."""
    out = np.empty((ends.size, int(n_s)), dtype=complex)
    _fill(np.ascontiguousarray(values, dtype=complex), np.ascontiguousarray(weight, dtype=float),
          ends, out)
    return out


@njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def _row_sums(tab: np.ndarray, ends: np.ndarray, j0: int, w: np.ndarray,
              out: np.ndarray) -> None:  # pragma: no cover - compiled
    # reassociation lets LLVM split each row's sum over SIMD lanes (as a BLAS kernel does);
    # no other fast-math assumption (inf and NaN keep their meaning)
    for m in range(out.size):
        stop = min(ends[m] - j0, w.size)
        re = 0.0
        im = 0.0
        for q in range(stop):
            z = tab[m, j0 + q]
            re += z.real * w[q]
            im += z.imag * w[q]
        out[m] = complex(re, im)


def row_sums(tab: np.ndarray, ends: np.ndarray, j0: int, w: np.ndarray,
             n_rows: int) -> np.ndarray:
    """(n_rows,) complex: Σ_q tab[m, j0 + q]·w[q] for m < n_rows (``tab`` complex (n_ω, n_s),
    C-contiguous; ``w`` real (n_s − j0,); the sum stops at each row's live prefix ``ends[m]``,
    beyond which the table is 0). Equals ``tab[:n_rows, j0:] @ w`` to round-off."""
    out = np.empty(int(n_rows), dtype=complex)
    _row_sums(tab, ends, int(j0), np.ascontiguousarray(w, dtype=float), out)
    return out


def warm_up() -> None:
    """Load (or on a machine's first run compile and cache) these passes by tiny calls, so that
    the first table of a process does not pay it (:func:`rail_dyn.soil.kernel.warm_up`)."""
    omega, s = np.array([1.0, 2.0]), np.array([0.5, 1.0, 1.5])
    ends = live_ends(omega, s, 2.0)
    k = live_wavenumbers(omega, s, ends)
    tab = fill_table(k.astype(complex), np.ones(k.size), ends, s.size)
    row_sums(tab, ends, 0, np.ones(s.size), omega.size)
