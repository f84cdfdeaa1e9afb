"""Speed sweeps: peaks and dynamic amplification factor versus train speed (DESIGN §2.5).

``speed_sweep`` runs one solver per speed and tabulates, for each speed v (m/s),

- ``peak_up``, ``peak_down`` (m, upward positive: peak_down < 0 for the trough under the train),
- ``peak_to_peak`` = peak_up − peak_down (m),
- ``daf`` = peak_to_peak(v) / peak_to_peak(v_ref), with v_ref the **lowest speed of the sweep**
  (the quasi-static reference; Article II uses 0.1·c_R). Include a low speed in the sweep if the
  DAF is to mean "relative to quasi-static".

With ``method="moving"`` the soil table is built once (first speed) and every further speed is
arithmetic plus one FFT (:mod:`rail_dyn.solvers.moving`); with ``"finite"`` each speed is a full
finite-track run. Peaks of the finite solver are the Article II averages over the observation
range (:class:`rail_dyn.results.Result`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from .solvers import SolverInputError, check_speed, solver_for

COLUMNS = ("speed", "peak_up", "peak_down", "peak_to_peak", "daf")


def check_speeds(speeds: Sequence[float] | np.ndarray) -> np.ndarray:
    """Speeds as a float array (m/s); each must be finite and > 0 (SolverInputError 'speeds')."""
    arr = np.atleast_1d(np.asarray(speeds, dtype=object))
    if arr.ndim != 1 or arr.size == 0:
        raise SolverInputError("must be a non-empty 1-D sequence of speeds in m/s",
                               field="speeds")
    out = np.empty(arr.size)
    for i, v in enumerate(arr):
        try:
            out[i] = check_speed(v, name="speeds")
        except SolverInputError as err:
            raise SolverInputError(f"entry {i}: {err.reason}", field="speeds") from None
    return out


def daf(peak_to_peak: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """DAF = p2p / p2p at the lowest speed (DESIGN §2.5), dimensionless."""
    ref = peak_to_peak[int(np.argmin(speeds))]
    return peak_to_peak / ref if ref > 0 and math.isfinite(ref) else np.full_like(peak_to_peak,
                                                                                   np.nan)


def speed_sweep(soil, track, train, speeds, method: str = "moving",
                progress: Callable[[int, int], None] | None = None, **options):
    """Peaks and DAF of ``train`` on ``track`` over ``soil`` for every speed in ``speeds`` (m/s).

    Returns a pandas DataFrame with columns speed (m/s), peak_up, peak_down, peak_to_peak (m) and
    daf (–), one row per speed in the given order. ``options`` go to the solver (coupling, f_max,
    grid overrides, …). ``progress(done, total)`` is called after each speed. Messages of the
    solver (supersonic speed, coarse grid) are collected in ``frame.attrs["warnings"]``; the
    reference speed of the DAF is ``frame.attrs["daf_reference_speed"]``.
    """
    import warnings as _warnings

    import pandas as pd

    v = check_speeds(speeds)
    solve = solver_for(method)
    rows = np.empty((v.size, 3))
    notes: list[str] = []
    if progress:
        progress(0, v.size)
    with _warnings.catch_warnings():
        # collected in attrs instead of one warning per speed
        _warnings.simplefilter("ignore", UserWarning)
        for i, vi in enumerate(v):
            res = solve(soil, track, train, float(vi), **options)
            rows[i] = res.peak_up, res.peak_down, res.peak_to_peak
            notes.extend(res.warnings)
            if progress:
                progress(i + 1, v.size)
    frame = pd.DataFrame({"speed": v, "peak_up": rows[:, 0], "peak_down": rows[:, 1],
                          "peak_to_peak": rows[:, 2], "daf": daf(rows[:, 2], v)})
    frame.attrs["warnings"] = tuple(dict.fromkeys(notes))
    frame.attrs["daf_reference_speed"] = float(v.min())
    frame.attrs["method"] = method
    return frame


__all__ = ["COLUMNS", "check_speeds", "daf", "speed_sweep"]
