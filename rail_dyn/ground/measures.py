"""Vibration measures at a receiver, from a uniformly sampled velocity history v(t) (m/s).

Definitions (all on the *vertical* component, the only one the ground field computes; no
frequency weighting — W_k of ISO 2631-1 or KB of DIN 4150-2 are not applied):

- **Peak particle velocity** (DIN 4150-3 "v_max" of one component): PPV = max_t |v(t)| (m/s),
  the largest sample refined by the parabola through it and its neighbours
  (:func:`peak_abs`).
- **Running RMS velocity** (ISO 2631-1:1997 §6.3.1, eq. (2), linear integration, τ = 1 s):
      v_rms(t₀) = [ (1/τ) ∫_{t₀−τ}^{t₀} v²(t) dt ]^{1/2}      (m/s),
  the integral taken over the samples in (t₀ − τ, t₀] (the record is zero before its start);
  ``method="exponential"`` gives eq. (3) (ISO 8041 exponential averaging, time constant τ):
      v_rms(t₀) = [ (1/τ) ∫_{−∞}^{t₀} v²(t) e^{(t−t₀)/τ} dt ]^{1/2}.
  The maximum over t₀ is the MTVV (maximum transient vibration value, eq. (4)).
- **One-third-octave band spectrum** (IEC 61260-1:2014, base-10 system): exact mid-band
  frequencies f_m = 1000·10^{x/10} Hz (integer x), band edges f_m·10^{∓1/20}, labelled by the
  nominal (ISO 266 R10) frequencies 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8 × 10ⁿ Hz. Ideal
  (brick-wall) bands from the DFT: the band energy E_b = Σ_{f_k ∈ band} c_k |V_k|²/T_rec with
  V_k = Δt·FFT(v)_k, T_rec = nΔt and c_k = 2 (1 at 0 and Nyquist), so that by Parseval the
  energies of all bins add up to ∫ v² dt (m²/s); the band RMS over an averaging time T is
  √(E_b/T) and its level L_v = 20 log₁₀(v_rms/v₀) dB re v₀ = 1e-9 m/s (ISO 1683).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import signal

RUNNING_RMS_WINDOW = 1.0
"""τ of the running RMS, s (ISO 2631-1 recommends 1 s)."""
V_REF = 1e-9
"""Reference velocity of velocity levels, m/s (ISO 1683)."""
NOMINAL_R10 = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)


def _uniform_dt(t: np.ndarray) -> float:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t must be a 1-D array of at least 2 samples, got shape {t.shape}")
    d = np.diff(t)
    dt = float(d.mean())
    if not (dt > 0 and np.allclose(d, dt, rtol=1e-6, atol=0.0)):
        raise ValueError("t must be uniformly spaced and increasing")
    return dt


def peak_abs(values: np.ndarray) -> float:
    """max |x| of a sampled signal, refined by the parabola through the largest |sample| and its
    two neighbours (signed values, so a smooth extremum is located to O(Δ³))."""
    x = np.asarray(values, dtype=float)
    i = int(np.argmax(np.abs(x)))
    best = abs(float(x[i]))
    if 0 < i < x.size - 1:
        a, b, c = x[i - 1], x[i], x[i + 1]
        den = a - 2 * b + c
        if den != 0 and np.sign(a) == np.sign(b) == np.sign(c):
            best = max(best, abs(float(b - 0.125 * (c - a) ** 2 / den)))
    return best


def ppv(t: np.ndarray, velocity: np.ndarray) -> float:
    """Peak particle velocity max_t |v(t)| (m/s) of one component (module docstring)."""
    _uniform_dt(t)
    return peak_abs(velocity)


def running_rms(t: np.ndarray, velocity: np.ndarray, window: float = RUNNING_RMS_WINDOW,
                method: str = "linear") -> np.ndarray:
    """Running RMS v_rms(t₀) (m/s) at every sample t₀ of ``t`` (module docstring).

    ``method="linear"``: ISO 2631-1 eq. (2), the mean square over the last round(τ/Δt) samples
    (a window of that many Δt ≈ τ), divided by τ; ``"exponential"``: eq. (3), the one-pole
    filter y_n = a·y_{n−1} + (1 − a)·v_n², a = e^{−Δt/τ} (scipy.signal.lfilter), exact for v²
    constant over each step.
    """
    dt = _uniform_dt(t)
    v = np.asarray(velocity, dtype=float)
    tau = float(window)
    if not (math.isfinite(tau) and tau > 0):
        raise ValueError(f"window must be finite and > 0 s, got {window}")
    v2 = v * v
    if method == "linear":
        m = max(int(round(tau / dt)), 1)
        c = np.concatenate([[0.0], np.cumsum(v2)])
        idx = np.arange(1, v.size + 1)
        ms = (c[idx] - c[np.maximum(idx - m, 0)]) * dt / (m * dt)
    elif method == "exponential":
        a = math.exp(-dt / tau)
        ms = signal.lfilter([1.0 - a], [1.0, -a], v2)
    else:
        raise ValueError(f"method must be 'linear' or 'exponential', got {method!r}")
    return np.sqrt(np.maximum(ms, 0.0))


def mtvv(t: np.ndarray, velocity: np.ndarray, window: float = RUNNING_RMS_WINDOW) -> float:
    """Maximum transient vibration value max_t₀ v_rms(t₀) (m/s), linear 1 s running RMS."""
    return float(running_rms(t, velocity, window).max())


def third_octave_bands(f_min: float = 1.0, f_max: float = 80.0) -> pd.DataFrame:
    """IEC 61260-1 base-10 one-third-octave bands whose mid-band frequency lies in
    [f_min, f_max] (Hz): columns nominal, centre, lower, upper (Hz)."""
    x_lo = math.ceil(10 * math.log10(f_min / 1000.0) - 1e-9)
    x_hi = math.floor(10 * math.log10(f_max / 1000.0) + 1e-9)
    x = np.arange(x_lo, x_hi + 1)
    centre = 1000.0 * 10.0 ** (x / 10.0)
    nominal = np.array([NOMINAL_R10[int(i) % 10] * 10.0 ** (int(i) // 10 + 3) for i in x])
    return pd.DataFrame({"nominal": nominal, "centre": centre, "lower": centre * 10 ** -0.05,
                         "upper": centre * 10 ** 0.05})


def third_octave_spectrum(t: np.ndarray, velocity: np.ndarray, *, duration: float | None = None,
                          f_min: float = 1.0, f_max: float = 80.0) -> pd.DataFrame:
    """One-third-octave band spectrum of the velocity (module docstring).

    Columns: nominal, centre, lower, upper (Hz), energy (m²/s: ∫_band of the one-sided energy
    spectrum), v_rms (m/s over ``duration`` s, default the record length) and level
    (dB re 1e-9 m/s). Bands above the Nyquist frequency 1/(2Δt) are dropped.
    """
    dt = _uniform_dt(t)
    v = np.asarray(velocity, dtype=float)
    n = v.size
    T_rec = n * dt
    T = T_rec if duration is None else float(duration)
    if not (math.isfinite(T) and T > 0):
        raise ValueError(f"duration must be finite and > 0 s, got {duration}")
    V = dt * np.fft.rfft(v)
    f = np.fft.rfftfreq(n, dt)
    c = np.full(f.size, 2.0)
    c[0] = 1.0
    if n % 2 == 0:
        c[-1] = 1.0
    density = c * np.abs(V) ** 2 / T_rec
    bands = third_octave_bands(f_min, min(f_max, 0.5 / dt))
    energy = np.array([density[(f >= lo) & (f < hi)].sum()
                       for lo, hi in zip(bands["lower"], bands["upper"], strict=True)])
    rms = np.sqrt(energy / T)
    with np.errstate(divide="ignore"):
        level = 20.0 * np.log10(rms / V_REF)
    return bands.assign(energy=energy, v_rms=rms, level=level)


__all__ = ["NOMINAL_R10", "RUNNING_RMS_WINDOW", "V_REF", "mtvv", "peak_abs", "ppv",
           "running_rms", "third_octave_bands", "third_octave_spectrum"]
