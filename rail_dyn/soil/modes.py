"""Rayleigh-mode dispersion of a layered half-space from the stiffness-matrix secular function.

A Rayleigh mode at frequency ω and phase velocity c is a non-trivial free-surface solution: the
condensed P-SV surface stiffness K(k = ω/c, ω) of the *undamped* profile is singular,
det K = 0 (Kausel & Roësset 1981). Guided modes exist for c below the half-space shear speed.

The secular function is the determinant of the assembled stack stiffness (real for an undamped
profile), see :func:`rail_dyn.soil.kernel.surface_stiffness_determinant`: unlike the condensed
surface stiffness it has no poles at the resonances of clamped sub-stacks, which otherwise sit
next to the roots of modes trapped in a soft buried layer (Ledsgaard above ~20 Hz). Roots are
bracketed by sign changes on a fine scan in c, refined with Chandrupatla's bracketing method
(the iteration of SciPy's ``find_root``, compiled: see :func:`_chandrupatla`), and a bracket is
kept only if |det| at the refined point is smaller than at both ends (the few remaining poles,
single clamped layers, make it larger). The whole search — scan, refinement, pole test — is one
compiled call that releases the GIL (:func:`_search_compiled`): the dashboard computes it beside
the GIL-bound critical-speed sweep.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from .kernel import (
    _N_SLOTS,
    BLOCK,
    KERNEL_COUNTER,
    _determinants,
    _layer_arrays,
)
from .layers import Layer, SoilProfile


def undamped(profile: SoilProfile) -> SoilProfile:
    """The same profile with every loss factor set to zero."""
    return SoilProfile([Layer(la.thickness, la.E, la.nu, la.rho, 0.0) for la in profile.layers],
                       damping=profile.damping, name=profile.name)


SCAN_CHUNK = 256
"""Scan steps per frequency in one pass of :func:`modal_dispersion`'s scan over the frequencies
still short of roots (a frequency stops at its ``n_modes``-th root; :func:`fundamental_minimum`
stops after the first pass with a counted root). The secular function is evaluated 64 points
at a time (the kernel's block), only as far as a frequency needs."""


def modal_dispersion(profile: SoilProfile, frequencies: ArrayLike, n_modes: int = 1,
                     n_scan: int = 3000) -> np.ndarray:
    """Phase velocities (m/s) of the first ``n_modes`` Rayleigh modes at ``frequencies`` (Hz).

    Returns an array (n_modes, n_f) for n_modes > 1 and (n_f,) for n_modes = 1; NaN where a mode
    does not exist (below its cut-off frequency, or leaky above the half-space shear speed).
    The damping of the profile is ignored (undamped secular function).

    Roots are bracketed by the sign changes of the secular function on ``n_scan`` phase
    velocities from 0.6·min c_R to the half-space shear speed, in increasing c (the secular
    function of :func:`rail_dyn.soil.kernel.surface_stiffness_determinant`), and stops for a
    frequency once it has ``n_modes`` roots (the points past them cannot change the lowest
    roots). Each bracket is refined by Chandrupatla's method to 1e-11
    relative — SciPy's :func:`scipy.optimize.elementwise.find_root` iteration, compiled with the
    scan in one call without the GIL (:func:`_search_compiled`; SciPy has no compiled bracketing
    root finder callable with a numba function).
    """
    if n_modes < 1:
        raise ValueError(f"n_modes must be >= 1, got {n_modes}")
    f = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if np.any(~np.isfinite(f)) or np.any(f <= 0):
        raise ValueError("frequencies must be finite and > 0 Hz")
    out = _search(undamped(profile), f, n_modes, n_scan)
    return out if n_modes > 1 else out[0]


def fundamental_minimum(profile: SoilProfile, frequencies: ArrayLike,
                        k_max: float | None = None, n_scan: int = 3000) -> float:
    """min over ``frequencies`` (Hz) of the fundamental mode's phase velocity (m/s) of
    :func:`modal_dispersion`, counting only frequencies whose fundamental-mode wavenumber
    2πf/c is ≤ ``k_max`` (rad/m) when given; NaN if none.

    The same roots as ``nanmin(modal_dispersion(...))`` with the same filter: the scan rises in
    c for every frequency together, so once a chunk has produced a counted root, every frequency
    without a root yet has its fundamental above that chunk and above the roots found — the scan
    stops there instead of running to the half-space shear speed for the low frequencies.
    """
    f = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if np.any(~np.isfinite(f)) or np.any(f <= 0):
        raise ValueError("frequencies must be finite and > 0 Hz")
    c = _search(undamped(profile), f, 1, n_scan, k_max=k_max, minimum=True)[0]
    if k_max is not None:
        c = np.where(2 * np.pi * f / c <= k_max, c, np.nan)
    return float(np.nanmin(c)) if np.any(np.isfinite(c)) else np.nan


def _search(prof: SoilProfile, f: np.ndarray, n_modes: int, n_scan: int,
            k_max: float | None = None, minimum: bool = False) -> np.ndarray:
    """(n_modes, n_f) roots of the undamped ``prof`` (the scan of :func:`modal_dispersion`);
    ``minimum``: stop once a chunk has found a fundamental root with 2πf/c ≤ ``k_max`` (the
    other frequencies' roots are then NaN: see :func:`fundamental_minimum`). One compiled call
    (:func:`_search_compiled`): the GIL is released for the whole search."""
    c_hi = prof.layers[-1].cs * (1 - 1e-9)
    c_lo = 0.6 * min(la.cr for la in prof.layers)
    out = np.full((n_modes, f.size), np.nan)
    if c_hi <= c_lo:
        return out
    c_scan = np.linspace(c_lo, c_hi, n_scan)
    h, mu0, nu, rho, eta = _layer_arrays(prof)
    n_points = _search_compiled(h, mu0, nu, rho, eta, prof.damping == "hysteretic+viscous",
                                prof.cs_max, 2 * np.pi * f, c_scan, n_modes, SCAN_CHUNK,
                                np.inf if k_max is None else float(k_max), minimum, out)
    KERNEL_COUNTER.add(n_points)
    return out


def warm_up(profile: SoilProfile) -> None:
    """Load (or compile) :func:`_search_compiled` by a tiny search on ``profile`` (8 scan
    points, one frequency; not counted in ``KERNEL_COUNTER``: a warm-up, not a result)."""
    prof = undamped(profile)
    h, mu0, nu, rho, eta = _layer_arrays(prof)
    c = np.linspace(0.6 * min(la.cr for la in prof.layers), prof.layers[-1].cs, 8)
    _search_compiled(h, mu0, nu, rho, eta, prof.damping == "hysteretic+viscous", prof.cs_max,
                     np.array([2 * np.pi * 10.0]), c, 1, SCAN_CHUNK, np.inf, False,
                     np.full((1, 1), np.nan))


# --------------------------------------------------------------------------- compiled search
# Why by hand: SciPy's bracketing root finders take Python callables (find_root iterates in
# Python around a vectorised call; brentq & co. call back per point) — none is callable with a
# numba function from compiled code (scipy.optimize.cython_optimize is a Cython C-pointer API,
# with the profile to pass through a void*). The scalar Chandrupatla iteration below is SciPy's
# (scipy.optimize.elementwise.find_root, SciPy 1.17: the same steps, tests and tolerances, in the
# same floating-point order), so that it returns the roots of the former find_root route.
_FIND_ROOT_MAXITER = 2046.0
"""find_root's default iteration limit: log2(float max) − log2(smallest normal)."""
_FATOL = float(np.finfo(float).smallest_normal)
"""find_root's default ``fatol``."""
_XRTOL = 1e-11
"""Relative tolerance of the roots (``xatol`` = 0)."""


@njit(cache=True, nogil=True, error_model="numpy")
def _sign(x: float) -> float:  # pragma: no cover
    """np.sign (NaN for NaN)."""
    if x > 0:
        return 1.0
    if x < 0:
        return -1.0
    if x == 0:
        return 0.0
    return np.nan


@njit(cache=True, nogil=True, error_model="numpy")
def _sqrt(x: float) -> float:  # pragma: no cover
    """np.sqrt of a float (NaN below 0)."""
    return math.sqrt(x) if x >= 0 else np.nan


@njit(cache=True, nogil=True, error_model="numpy")
def _termination(x1: float, f1: float, x2: float, f2: float,
                 frtol: float) -> tuple:  # pragma: no cover
    """find_root's check_termination for one bracket: (stop, status, x_min, f_min, dx, tol)
    with status 0 converged, −1 sign error, −3 non-finite value, 1 in progress."""
    if abs(f1) < abs(f2):
        xmin, fmin = x1, f1
    else:
        xmin, fmin = x2, f2
    stop = False
    status = 1
    if abs(fmin) <= _FATOL + frtol:
        status = 0
        stop = True
    if _sign(f1) == _sign(f2) and not stop:
        xmin, fmin, status, stop = np.nan, np.nan, -1, True
    if (not (np.isfinite(x1) and np.isfinite(x2)) or (np.isnan(f1) and np.isnan(f2))) \
            and not stop:
        xmin, fmin, status, stop = np.nan, np.nan, -3, True
    dx = abs(x2 - x1)
    tol = abs(xmin) * _XRTOL + 0.0
    if dx < tol:
        status = 0
        stop = True
    return stop, status, xmin, fmin, dx, tol


@njit(cache=True, nogil=True, error_model="numpy")
def _chandrupatla(a: float, b: float, fa: float, fb: float, om: float, h: np.ndarray,
                  mu0: np.ndarray, nu: np.ndarray, rho: np.ndarray, eta: np.ndarray,
                  viscous: bool, cs_max: float, W: np.ndarray, kb: np.ndarray, wb: np.ndarray,
                  scratch: np.ndarray, db: np.ndarray) -> tuple:  # pragma: no cover
    """The root in c ∈ [a, b] (m/s) of the secular function at ω = ``om`` (rad/s), given its
    values ``fa``, ``fb`` at the ends (Chandrupatla 1997, as SciPy's find_root with
    xrtol = 1e-11, xatol = 0): (x, f(x), success, kernel points evaluated)."""
    x1, f1, x2, f2 = a, fa, b, fb
    x3, f3 = x2, f2
    frtol = 0.0 * min(abs(f1), abs(f2))
    t = 0.5
    stop, status, xmin, fmin, dx, tol = _termination(x1, f1, x2, f2, frtol)
    nit = 0.0
    n_eval = 0
    while not stop and nit < _FIND_ROOT_MAXITER:
        x = x1 + t * (x2 - x1)
        kb[0] = om / x
        wb[0] = complex(om, 0.0)
        _determinants(kb, wb, 0, 1, h, mu0, nu, rho, eta, viscous, cs_max, W, scratch, db)
        f = db[0]
        n_eval += 1
        x3, f3 = x2, f2
        if _sign(f) == _sign(f1):
            x3, f3 = x1, f1
        else:
            x2, f2 = x1, f1
        x1, f1 = x, f
        nit += 1.0
        stop, status, xmin, fmin, dx, tol = _termination(x1, f1, x2, f2, frtol)
        if stop:
            break
        xi1 = (x1 - x2) / (x3 - x2)
        phi1 = (f1 - f2) / (f3 - f2)
        alpha = (x3 - x1) / (x2 - x1)
        if (1 - _sqrt(1 - xi1)) < phi1 and phi1 < _sqrt(xi1):
            t = (f1 / (f1 - f2) * f3 / (f3 - f2)
                 - alpha * f1 / (f3 - f1) * f2 / (f2 - f3))
        else:
            t = 0.5
        tl = 0.5 * tol / dx
        th = 1 - tl
        if t < tl or np.isnan(tl):
            t = tl
        if t > th or np.isnan(th):
            t = th
    return xmin, fmin, stop and status == 0, n_eval


@njit(cache=True, nogil=True, error_model="numpy")
def _search_compiled(h: np.ndarray, mu0: np.ndarray, nu: np.ndarray, rho: np.ndarray,
                     eta: np.ndarray, viscous: bool, cs_max: float, w: np.ndarray,
                     c_scan: np.ndarray, n_modes: int, chunk: int, k_max: float,
                     minimum: bool, out: np.ndarray) -> int:  # pragma: no cover
    """The scan of :func:`modal_dispersion` for every ω = ``w`` (rad/s), roots written to
    ``out`` (n_modes, n_ω; NaN where none); returns the kernel points evaluated.

    Chunk by chunk of ``chunk`` scan steps, for every frequency still short of ``n_modes``
    roots: the secular function on the chunk's phase velocities (the block driver, 64 points a
    time, only as far as needed: the points past a frequency's last root cannot change its
    lowest roots), each sign change refined by :func:`_chandrupatla`, and the root kept only if
    |det| there is below both ends (a bracket around a pole converges to it, where |det| is
    larger). ``minimum``: stop after the first chunk with a root at 2πf/c ≤ ``k_max``."""
    n_f = w.size
    n_scan = c_scan.size
    found = np.zeros(n_f, np.int64)
    W = np.empty(_N_SLOTS * BLOCK)
    kc = np.empty(chunk + 1)
    wc = np.empty(chunk + 1, np.complex128)
    dc = np.empty(chunk + 1)
    sc = np.empty((5, chunk + 1, 1), np.complex128)
    k1 = np.empty(1)
    w1 = np.empty(1, np.complex128)
    d1 = np.empty(1)
    s1 = np.empty((5, 1, 1), np.complex128)
    n_points = 0
    start = 0
    while start < n_scan - 1:
        stop = min(start + chunk, n_scan - 1)
        m = stop - start + 1
        n_active = 0
        for col in range(n_f):
            if found[col] >= n_modes:
                continue
            n_active += 1
            om = w[col]
            for i in range(m):
                kc[i] = om / c_scan[start + i]
                wc[i] = complex(om, 0.0)
            done = 0                       # points of the chunk evaluated
            for i in range(m - 1):
                if found[col] >= n_modes:
                    break
                if i + 1 >= done:
                    nxt = min(done + BLOCK, m)
                    _determinants(kc, wc, done, nxt, h, mu0, nu, rho, eta, viscous, cs_max, W,
                                  sc, dc)
                    n_points += nxt - done
                    done = nxt
                lo = dc[i]
                hi = dc[i + 1]
                if _sign(lo) * _sign(hi) < 0:
                    x, fx, ok, n_eval = _chandrupatla(c_scan[start + i], c_scan[start + i + 1],
                                                      lo, hi, om, h, mu0, nu, rho, eta,
                                                      viscous, cs_max, W, k1, w1, s1, d1)
                    n_points += n_eval
                    # a bracket around a pole (a clamped single-layer resonance) converges to
                    # the pole, where |det| is larger than at the bracket's ends: not a root
                    if ok and abs(fx) < min(abs(lo), abs(hi)):
                        out[found[col], col] = x
                        found[col] += 1
        if n_active == 0:
            break
        start = stop
        if minimum:
            for col in range(n_f):
                if found[col] > 0 and w[col] / out[0, col] <= k_max:
                    return n_points
    return n_points
