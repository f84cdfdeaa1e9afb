"""Wavenumber and frequency grids for the soil tables, and their error control.

The soil's surface flexibility G(k, ω) has poles at the modal wavenumbers k = ω/c_m(ω) (sharp
peaks of relative half-width ≈ η/2 for a loss factor η) and branch points at ω/c_P, ω/c_S of the
half-space. All of them lie at phase *slownesses* s = k/ω inside a band fixed by the profile's wave
speeds, whatever the frequency. The radial grid is therefore a fixed grid in slowness s (k = ω·s):

* ``[0, s_0]`` uniform, ``[s_0, s_a]`` geometric with 5 % steps (s_0 = 0.05/c_P,max,
  s_a = 0.8/c_S,max: the body-wave region: P branch points, soil-column P resonances),
* ``[s_a, s_b]`` geometric with relative step ``rel`` (s_b = 1.2/(0.85·c_S,min): every surface-wave
  pole; default rel = η_min/5 clipped to [0.1 %, 0.4 %], i.e. ≥ 2.5 points per pole half-width),
* ``[s_b, k_max/ω_min]`` geometric with 3 % steps (evanescent region, smooth, decaying).

Points with k = ω·s > k_max (beyond the coupling weight's cut-off, where the weight < 1e-12) are
not evaluated. This base grid is then refined by the seed's criterion (:func:`refine_slowness_grid`
in :mod:`rail_dyn.soil.green`): wherever the average of two neighbouring samples of G_zz·W differs
from the value midway by more than 1 % of the largest sample, at any of a log-spaced sample of
the table's frequencies, the midpoint is inserted; repeated until none fails (at most 8 passes).
"""

from __future__ import annotations

import numpy as np

from .layers import SoilProfile

WEIGHT_FLOOR = 1e-12          # coupling weight below which the kernel is not evaluated
TAIL_REL = 0.03
OMEGA_TAIL_REL = 0.03
BODY_REL = 0.05
MIDPOINT_TOL = 0.01       # the seed's criterion: 1 % of the largest sample
MIN_REL = 1e-3           # an undamped pole is a true singularity: no grid resolves it


def cutoff_wavenumber(coupling: str, sigma: float) -> float:
    """k_max (rad/m) where the coupling weight falls below WEIGHT_FLOOR."""
    ln = -np.log(WEIGHT_FLOOR)
    if coupling == "bell":            # exp(−k²σ²/2)
        return float(np.sqrt(2 * ln) / sigma)
    if coupling == "width":           # exp(−k_y²σ²) (the k_x part has no cut-off, see green.py)
        return float(np.sqrt(ln) / sigma)
    raise ValueError(f"coupling must be 'bell' or 'width', got {coupling!r}")


def default_rel(profile: SoilProfile) -> float:
    eta_min = min(lay.eta for lay in profile.layers)
    return float(np.clip(eta_min / 5, MIN_REL, 4e-3))


def _geom(a: float, b: float, rel: float) -> np.ndarray:
    n = max(int(np.ceil(np.log(b / a) / np.log1p(rel))), 1)
    return a * (b / a) ** (np.arange(n + 1) / n)


def slowness_grid(profile: SoilProfile, omega_min: float, k_max: float,
                  rel: float | None = None, body_rel: float = BODY_REL,
                  tail_rel: float = TAIL_REL) -> np.ndarray:
    """Fixed slowness grid s (s/m), starting at 0, for radial wavenumbers k = ω·s (relative
    steps: ``body_rel`` below s_a, ``rel`` over the surface-wave band, ``tail_rel`` beyond)."""
    rel = default_rel(profile) if rel is None else rel
    s_a = 0.8 / profile.cs_max
    s_b = 1.2 / (0.85 * profile.cs_min)
    s_c = max(k_max / omega_min, s_b * 1.01)
    s_0 = 0.05 / max(lay.cp for lay in profile.layers)
    lo = np.linspace(0.0, s_0, 11)[:-1]
    body = _geom(s_0, s_a, body_rel)[:-1]
    mid = _geom(s_a, s_b, rel)
    tail = _geom(s_b, s_c, tail_rel)[1:]
    return np.concatenate([lo, body, mid, tail])


def moving_frequency_grid(profile: SoilProfile, k_max: float, v_max: float,
                          rel: float = 7.5e-3, tail_rel: float = OMEGA_TAIL_REL) -> np.ndarray:
    """Angular frequencies (rad/s) of the moving solver's table.

    Geometric, relative step ``rel`` (0.75 %) over 0.2–60 Hz, 3 % outside, from 1e-3 rad/s up to
    k_max·v_max so that every ray ω = k_x·v with v ≤ v_max reaches the coupling cut-off. Along a
    ray the strip flexibility has features of relative width ≳ η/(2|d ln c/d ln ω|) ≳ 2 %, so 0.75 %
    gives ≥ 2 points per half-width for the linear interpolation in log ω.
    """
    w_lo, w_a, w_b = 1e-3, 2 * np.pi * 0.2, 2 * np.pi * 60.0
    w_hi = max(k_max * v_max, w_b * 1.05)
    return np.concatenate([_geom(w_lo, w_a, tail_rel)[:-1], _geom(w_a, w_b, rel)[:-1],
                           _geom(w_b, w_hi, tail_rel)])


def halve_steps(grid: np.ndarray, times: int = 1, geometric: bool = False) -> np.ndarray:
    """``grid`` with a midpoint inserted in every step, ``times`` times (convergence checks);
    ``geometric`` uses √(a·b) (log-spaced grids, all values > 0)."""
    g = np.asarray(grid, dtype=float)
    for _ in range(int(times)):
        mid = np.sqrt(g[1:] * g[:-1]) if geometric else 0.5 * (g[1:] + g[:-1])
        out = np.empty(2 * g.size - 1)
        out[0::2], out[1::2] = g, mid
        g = out
    return g


def ladder_window(duration: float) -> float:
    """FFT window T (s) of the finite solver: the smallest power of two seconds ≥ ``duration``.

    Its frequencies ω_m = 2π·m/T are shared by every speed whose run fits the same window, and a
    window's grid is a subset of every longer one, so soil tables are reused across speeds.
    """
    duration = float(duration)
    if not np.isfinite(duration) or duration <= 0:
        raise ValueError(f"duration must be finite and > 0 s, got {duration}")
    return float(2.0 ** max(0, int(np.ceil(np.log2(duration) - 1e-12))))
