"""Rayleigh-mode dispersion of a layered half-space from the stiffness-matrix secular function.

A Rayleigh mode at frequency ω and phase velocity c is a non-trivial free-surface solution: the
condensed P-SV surface stiffness K(k = ω/c, ω) of the *undamped* profile is singular,
det K = 0 (Kausel & Roësset 1981). Guided modes exist for c below the half-space shear speed.

The secular function is the determinant of the assembled stack stiffness (real for an undamped
profile), see :func:`rail_dyn.soil.kernel.surface_stiffness_determinant`: unlike the condensed
surface stiffness it has no poles at the resonances of clamped sub-stacks, which otherwise sit
next to the roots of modes trapped in a soft buried layer (Ledsgaard above ~20 Hz). Roots are
bracketed by sign changes on a fine scan in c, refined with Brent's method, and a bracket is kept
only if |det| at the refined point is smaller than at both ends (the few remaining poles, single
clamped layers, make it larger).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from .kernel import surface_stiffness_determinant
from .layers import Layer, SoilProfile


def undamped(profile: SoilProfile) -> SoilProfile:
    """The same profile with every loss factor set to zero."""
    return SoilProfile([Layer(la.thickness, la.E, la.nu, la.rho, 0.0) for la in profile.layers],
                       damping=profile.damping, name=profile.name)


def _secular(profile: SoilProfile, omega: float, c: ArrayLike) -> np.ndarray:
    return surface_stiffness_determinant(profile, omega / np.asarray(c), omega).real


def modal_dispersion(profile: SoilProfile, frequencies: ArrayLike, n_modes: int = 1,
                     n_scan: int = 3000) -> np.ndarray:
    """Phase velocities (m/s) of the first ``n_modes`` Rayleigh modes at ``frequencies`` (Hz).

    Returns an array (n_modes, n_f) for n_modes > 1 and (n_f,) for n_modes = 1; NaN where a mode
    does not exist (below its cut-off frequency, or leaky above the half-space shear speed).
    The damping of the profile is ignored (undamped secular function).
    """
    if n_modes < 1:
        raise ValueError(f"n_modes must be >= 1, got {n_modes}")
    f = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if np.any(~np.isfinite(f)) or np.any(f <= 0):
        raise ValueError("frequencies must be finite and > 0 Hz")
    prof = undamped(profile)
    c_hi = prof.layers[-1].cs * (1 - 1e-9)
    c_lo = 0.6 * min(la.cr for la in prof.layers)
    if c_hi <= c_lo:
        return np.full((n_modes, f.size), np.nan) if n_modes > 1 else np.full(f.size, np.nan)
    c_scan = np.linspace(c_lo, c_hi, n_scan)
    out = np.full((n_modes, f.size), np.nan)
    for j, fj in enumerate(f):
        w = 2 * np.pi * fj
        d = _secular(prof, w, c_scan)
        roots = []
        for i in np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0):
            a, b = c_scan[i], c_scan[i + 1]
            c = brentq(lambda x, w=w: float(_secular(prof, w, np.array([x]))[0]), a, b,
                       xtol=1e-10 * b, rtol=1e-12)
            dc = abs(float(_secular(prof, w, np.array([c]))[0]))
            if dc < min(abs(d[i]), abs(d[i + 1])):
                roots.append(c)
            if len(roots) == n_modes:
                break
        out[: len(roots), j] = roots
    return out if n_modes > 1 else out[0]
