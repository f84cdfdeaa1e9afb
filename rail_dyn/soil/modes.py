"""Rayleigh-mode dispersion of a layered half-space from the stiffness-matrix secular function.

A Rayleigh mode at frequency ω and phase velocity c is a non-trivial free-surface solution: the
condensed P-SV surface stiffness K(k = ω/c, ω) of the *undamped* profile is singular,
det K = 0 (Kausel & Roësset 1981). Guided modes exist for c below the half-space shear speed.

The secular function is the determinant of the assembled stack stiffness (real for an undamped
profile), see :func:`rail_dyn.soil.kernel.surface_stiffness_determinant`: unlike the condensed
surface stiffness it has no poles at the resonances of clamped sub-stacks, which otherwise sit
next to the roots of modes trapped in a soft buried layer (Ledsgaard above ~20 Hz). Roots are
bracketed by sign changes on a fine scan in c, refined with Chandrupatla's bracketing method
(SciPy's vectorised ``find_root``, every bracket of a scan chunk at once), and a bracket is kept
only if |det| at the refined point is smaller than at both ends (the few remaining poles, single
clamped layers, make it larger).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize.elementwise import find_root

from .kernel import surface_stiffness_determinant
from .layers import Layer, SoilProfile


def undamped(profile: SoilProfile) -> SoilProfile:
    """The same profile with every loss factor set to zero."""
    return SoilProfile([Layer(la.thickness, la.E, la.nu, la.rho, 0.0) for la in profile.layers],
                       damping=profile.damping, name=profile.name)


def _secular(profile: SoilProfile, omega: ArrayLike, c: ArrayLike) -> np.ndarray:
    """The real secular function at phase velocities ``c`` (m/s) and ``omega`` (rad/s),
    broadcast together."""
    omega = np.asarray(omega, dtype=float)
    return surface_stiffness_determinant(profile, omega / np.asarray(c), omega).real


SCAN_CHUNK = 256
"""Scan points per frequency evaluated at a time by :func:`modal_dispersion`: the scan stops at
the chunk in which a frequency's ``n_modes``-th root is found (the fundamental mode usually
lies in the first chunk or two of 3000)."""


def modal_dispersion(profile: SoilProfile, frequencies: ArrayLike, n_modes: int = 1,
                     n_scan: int = 3000) -> np.ndarray:
    """Phase velocities (m/s) of the first ``n_modes`` Rayleigh modes at ``frequencies`` (Hz).

    Returns an array (n_modes, n_f) for n_modes > 1 and (n_f,) for n_modes = 1; NaN where a mode
    does not exist (below its cut-off frequency, or leaky above the half-space shear speed).
    The damping of the profile is ignored (undamped secular function).

    Roots are bracketed by the sign changes of the secular function on ``n_scan`` phase
    velocities from 0.6·min c_R to the half-space shear speed, in increasing c. The scan runs
    :data:`SCAN_CHUNK` points at a time for every frequency still short of ``n_modes`` roots in
    one kernel call, and stops for a frequency once it has them (the points past them cannot
    change the lowest roots). The brackets of a chunk are refined together by Chandrupatla's
    method (:func:`scipy.optimize.elementwise.find_root`, one vectorised kernel call per
    iteration) to 1e-11 relative.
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
    other frequencies' roots are then NaN: see :func:`fundamental_minimum`)."""
    c_hi = prof.layers[-1].cs * (1 - 1e-9)
    c_lo = 0.6 * min(la.cr for la in prof.layers)
    if c_hi <= c_lo:
        return np.full((n_modes, f.size), np.nan)
    c_scan = np.linspace(c_lo, c_hi, n_scan)
    w = 2 * np.pi * f
    out = np.full((n_modes, f.size), np.nan)
    found = np.zeros(f.size, dtype=int)
    active = np.arange(f.size)
    start = 0
    while active.size and start < n_scan - 1:
        stop = min(start + SCAN_CHUNK, n_scan - 1)
        cc = c_scan[start:stop + 1]           # overlaps the last chunk by one point
        d = _secular(prof, w[active, None], cc[None, :])
        jj, ii = np.nonzero(np.sign(d[:, :-1]) * np.sign(d[:, 1:]) < 0)  # row-major: c order
        if jj.size:
            lo, hi = d[jj, ii], d[jj, ii + 1]
            res = find_root(lambda x, om: _secular(prof, om, x), (cc[ii], cc[ii + 1]),
                            args=(w[active[jj]],), tolerances={"xrtol": 1e-11, "xatol": 0.0})
            # a bracket around a pole (a clamped single-layer resonance) converges to the pole,
            # where |det| is larger than at the bracket's ends: not a root
            real = res.success & (np.abs(res.f_x) < np.minimum(np.abs(lo), np.abs(hi)))
            for j, c in zip(jj[real], res.x[real], strict=True):
                col = active[j]
                if found[col] < n_modes:
                    out[found[col], col] = c
                    found[col] += 1
        active = active[found[active] < n_modes]
        start = stop
        if minimum:
            counted = found > 0
            if k_max is not None:
                counted &= w / np.where(counted, out[0], 1.0) <= k_max
            if counted.any():
                break
    return out
