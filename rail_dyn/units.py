"""Unit conversions used at the edges (widgets, labels, CLI, reports). SI everywhere inside.

Every conversion between the SI units of the engine and the units an engineer reads (km/h, mm,
kN, MPa, Hz) goes through these helpers, so that a factor is written once. Each accepts a
scalar (returned as a Python float) or an array-like (returned as a float ndarray).

>>> kmh_to_ms(180.0)
50.0
>>> round(ms_to_kmh(50.0), 9)
180.0
>>> m_to_mm(-0.0125)
-12.5
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

KMH_PER_MS = 3.6
MM_PER_M = 1e3
N_PER_KN = 1e3
PA_PER_MPA = 1e6

__all__ = ["KMH_PER_MS", "MM_PER_M", "N_PER_KN", "PA_PER_MPA", "kmh_to_ms", "ms_to_kmh",
           "m_to_mm", "mm_to_m", "n_to_kn", "kn_to_n", "pa_to_mpa", "mpa_to_pa", "hz_to_rad",
           "rad_to_hz"]


@overload
def _scale(x: float, factor: float, divide: bool = False) -> float: ...
@overload
def _scale(x: ArrayLike, factor: float, divide: bool = False) -> NDArray[np.float64]: ...
def _scale(x, factor, divide=False):
    # dividing by the factor (not multiplying by its inverse) keeps km/h → m/s → km/h exact
    # for the round numbers engineers type
    arr = np.asarray(x, dtype=float) if np.ndim(x) else float(x)
    return arr / factor if divide else arr * factor


def kmh_to_ms(v_kmh: ArrayLike) -> float | NDArray[np.float64]:
    """Speed in km/h → m/s."""
    return _scale(v_kmh, KMH_PER_MS, divide=True)


def ms_to_kmh(v_ms: ArrayLike) -> float | NDArray[np.float64]:
    """Speed in m/s → km/h."""
    return _scale(v_ms, KMH_PER_MS)


def m_to_mm(x_m: ArrayLike) -> float | NDArray[np.float64]:
    """Length (displacement) in m → mm."""
    return _scale(x_m, MM_PER_M)


def mm_to_m(x_mm: ArrayLike) -> float | NDArray[np.float64]:
    """Length (displacement) in mm → m."""
    return _scale(x_mm, MM_PER_M, divide=True)


def n_to_kn(f_n: ArrayLike) -> float | NDArray[np.float64]:
    """Force in N → kN."""
    return _scale(f_n, N_PER_KN, divide=True)


def kn_to_n(f_kn: ArrayLike) -> float | NDArray[np.float64]:
    """Force in kN → N."""
    return _scale(f_kn, N_PER_KN)


def pa_to_mpa(p_pa: ArrayLike) -> float | NDArray[np.float64]:
    """Stress / modulus in Pa → MPa."""
    return _scale(p_pa, PA_PER_MPA, divide=True)


def mpa_to_pa(p_mpa: ArrayLike) -> float | NDArray[np.float64]:
    """Stress / modulus in MPa → Pa."""
    return _scale(p_mpa, PA_PER_MPA)


def hz_to_rad(f_hz: ArrayLike) -> float | NDArray[np.float64]:
    """Frequency in Hz → angular frequency in rad/s."""
    return _scale(f_hz, 2.0 * math.pi)


def rad_to_hz(omega: ArrayLike) -> float | NDArray[np.float64]:
    """Angular frequency in rad/s → frequency in Hz."""
    return _scale(omega, 2.0 * math.pi, divide=True)
