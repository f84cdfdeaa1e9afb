"""Receivers beside the track: vibration measures at given distances from the centre line.

For each distance y (m) the receiver's vertical histories come from
:meth:`rail_dyn.ground.field.GroundResponse.history` (full resolution of the moving solver) and
the measures from :mod:`rail_dyn.ground.measures`:

- peak displacement max|u| (m), PPV max|v| (m/s), peak acceleration max|a| (m/s²);
- MTVV: the maximum of the 1 s linear running RMS velocity (ISO 2631-1 eq. (2)), m/s;
- one-third-octave band RMS velocity over the passage time T_p = max(L_train/v, 1 s) — the
  time from the leading to the last axle passing the receiver's abscissa, at least the 1 s of
  the running RMS — and its level (dB re 1e-9 m/s); the band of the largest level is reported.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from .field import GroundResponse, check_positions
from .measures import RUNNING_RMS_WINDOW, mtvv, peak_abs, third_octave_spectrum


def passage_time(response: GroundResponse) -> float:
    """T_p = max(L_train/v, 1 s), s: the averaging time of the band spectra (module doc)."""
    positions = np.asarray(response.train.positions, dtype=float)
    length = float(positions.max() - positions.min())
    return max(length / response.speed, RUNNING_RMS_WINDOW)


def receiver_spectra(response: GroundResponse, distances: Sequence[float], *,
                     f_min: float = 1.0, f_max: float = 80.0) -> pd.DataFrame:
    """One-third-octave band spectra of the vertical velocity at each distance (long format):
    columns y_m, band_hz (nominal), centre_hz, v_rms_m_s, level_dB (re 1e-9 m/s), over the
    passage time :func:`passage_time`."""
    ys = check_positions(distances, "y", distances=True)
    T = passage_time(response)
    frames = []
    for y in ys:
        h = response.history(float(y), quantity="velocity")
        bands = third_octave_spectrum(h.t, h.values, duration=T, f_min=f_min, f_max=f_max)
        frames.append(pd.DataFrame({"y_m": float(y), "band_hz": bands["nominal"],
                                    "centre_hz": bands["centre"], "v_rms_m_s": bands["v_rms"],
                                    "level_dB": bands["level"]}))
    return pd.concat(frames, ignore_index=True)


def receiver_table(response: GroundResponse, distances: Sequence[float]) -> pd.DataFrame:
    """One row per receiver distance (m): columns y_m, peak_displacement_m, ppv_m_s, mtvv_m_s,
    peak_acceleration_m_s2, max_band_hz, max_band_level_dB (module docstring)."""
    ys = check_positions(distances, "y", distances=True)
    spectra = receiver_spectra(response, ys)
    rows = []
    for y in ys:
        y = float(y)
        u = response.history(y, quantity="displacement")
        v = response.history(y, quantity="velocity")
        a = response.history(y, quantity="acceleration")
        band = spectra[spectra["y_m"] == y]
        top = band.loc[band["level_dB"].idxmax()]
        rows.append({"y_m": y, "peak_displacement_m": peak_abs(u.values),
                     "ppv_m_s": peak_abs(v.values), "mtvv_m_s": mtvv(v.t, v.values),
                     "peak_acceleration_m_s2": peak_abs(a.values),
                     "max_band_hz": float(top["band_hz"]),
                     "max_band_level_dB": float(top["level_dB"])})
    return pd.DataFrame(rows)


__all__ = ["passage_time", "receiver_spectra", "receiver_table"]
