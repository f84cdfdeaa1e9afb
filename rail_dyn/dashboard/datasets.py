"""Every plotted dataset as a table, in the plotted units with the SI columns beside them.

The plots show displacement in mm and speed in km/h (``rail_dyn.plots``); an engineer who
downloads a CSV expects the numbers on the screen, a script expects SI. Each table therefore
has both: ``displacement_mm`` and ``displacement_m``, ``speed_kmh`` and ``speed_m_s``. Column
names carry the unit after the last underscore. Pure functions of results (no Panel).
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from ..units import m_to_mm, ms_to_kmh


def snapshot_table(result: Any) -> pd.DataFrame:
    """Deflection along the track: moving solver in the train frame (``x_prime_m``: leading
    axle at 0, train moving towards +x), finite solver along the model at t = 0 (``x_m``)."""
    if result.is_moving:
        x, u, xname = np.asarray(result.profile_x), np.asarray(result.profile), "x_prime_m"
    else:
        x, u, xname = np.asarray(result.x), np.asarray(result.snapshot(0.0)), "x_m"
    return pd.DataFrame({xname: x, "displacement_mm": m_to_mm(u), "displacement_m": u})


def history_table(result: Any) -> pd.DataFrame:
    """Displacement history at the observation point: t (s), displacement (mm and m)."""
    u = np.asarray(result.history)
    return pd.DataFrame({"t_s": np.asarray(result.history_t), "displacement_mm": m_to_mm(u),
                         "displacement_m": u})


def spectrum_table(result: Any) -> pd.DataFrame:
    """Amplitude spectrum |ũ(f)|: f (Hz), amplitude (mm·s and m·s)."""
    f, a = result.spectrum()
    a = np.asarray(a)
    return pd.DataFrame({"f_Hz": np.asarray(f), "amplitude_mm_s": m_to_mm(a),
                         "amplitude_m_s": a})


def sweep_table(sweep: pd.DataFrame) -> pd.DataFrame:
    """A ``rd.speed_sweep`` table (SI) with the plotted units first: speed_kmh, peak_*_mm, then
    the SI columns (speed_m_s, peak_*_m), daf and any other columns (e.g. ``refined``)."""
    out = pd.DataFrame({"speed_kmh": ms_to_kmh(np.asarray(sweep["speed"], float))})
    for col in ("peak_up", "peak_down", "peak_to_peak"):
        out[f"{col}_mm"] = m_to_mm(np.asarray(sweep[col], float))
    out["daf"] = np.asarray(sweep["daf"], float)
    out["speed_m_s"] = np.asarray(sweep["speed"], float)
    for col in ("peak_up", "peak_down", "peak_to_peak"):
        out[f"{col}_m"] = np.asarray(sweep[col], float)
    for col in sweep.columns:
        if col not in {"speed", "peak_up", "peak_down", "peak_to_peak", "daf"}:
            out[col] = sweep[col].to_numpy()
    return out


def dispersion_table(k: Any, f: Any, magnitude: Any) -> pd.DataFrame:
    """The f–k map as long rows: k (rad/m), f (Hz), |response| (m²/N)."""
    kk, ff = np.meshgrid(np.asarray(k), np.asarray(f))
    return pd.DataFrame({"k_rad_m": kk.ravel(), "f_Hz": ff.ravel(),
                         "magnitude_m2_N": np.asarray(magnitude).ravel()})


def study_table(study: Mapping[str, pd.DataFrame]) -> pd.DataFrame:
    """A parameter study (label → speed-sweep table) as one table with a ``case`` column."""
    if not study:
        return pd.DataFrame(columns=["case", "speed_kmh", "daf", "speed_m_s"])
    return pd.concat([sweep_table(tab).assign(case=label) for label, tab in study.items()],
                     ignore_index=True)


def plotted_datasets(result: Any = None, sweep: pd.DataFrame | None = None, *,
                     dispersion: Any = None,
                     study: Mapping[str, pd.DataFrame] | None = None) -> dict[str, pd.DataFrame]:
    """Every available plotted dataset by name (snapshot, history, spectrum, speed_sweep,
    dispersion, study). ``dispersion`` is any object with ``k``, ``f``, ``magnitude``."""
    out: dict[str, pd.DataFrame] = {}
    if result is not None:
        out["snapshot"] = snapshot_table(result)
        out["history"] = history_table(result)
        out["spectrum"] = spectrum_table(result)
    if sweep is not None:
        out["speed_sweep"] = sweep_table(sweep)
    if dispersion is not None:
        out["dispersion"] = dispersion_table(dispersion.k, dispersion.f, dispersion.magnitude)
    if study:
        out["study"] = study_table(study)
    return out


def csv_text(frame: pd.DataFrame) -> str:
    """CSV text of ``frame`` (no index; floats at full ``repr`` precision, so SI columns
    round-trip exactly)."""
    buf = io.StringIO()
    frame.to_csv(buf, index=False)
    return buf.getvalue()


__all__ = ["csv_text", "dispersion_table", "history_table", "plotted_datasets",
           "snapshot_table", "spectrum_table", "study_table", "sweep_table"]
