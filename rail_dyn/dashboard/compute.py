"""Engine calls of the dashboard: one case, the speed sweep, the dispersion map, the study.

No Panel import. Every function takes a validated :class:`~rail_dyn.dashboard.state.Inputs`
and calls the public engine API (``rd.simulate``, ``rd.speed_sweep``, ``rd.dispersion_map``,
``rd.critical_speed``, ``rd.modal_dispersion``, :mod:`rail_dyn.studies`). Products shared by all
sessions (sweep tables, dispersion maps) go through ``rail_dyn.cache.CACHE`` keyed on the frozen
inputs, so two sessions on the same site compute them once. Work runs on :data:`EXECUTOR`
(threads: NumPy/SciPy release the GIL), never on the server's event loop.
"""

from __future__ import annotations

import logging
import math
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ..soil.layers import SoilProfile
from ..soil.winkler import WinklerFoundation
from .state import Inputs

log = logging.getLogger("rail_dyn.dashboard")

EXECUTOR = ThreadPoolExecutor(max_workers=4, thread_name_prefix="rail_dyn-dashboard")
"""Process-wide worker threads for the dashboard's computations."""

OBSERVATION_HALF_WIDTH = 17.0
"""m: half the finite solver's peak-averaging window around the observation point."""

N_SWEEP = 24
"""Number of speeds of the dashboard's DAF sweep."""


def _cache():
    try:
        from ..cache import CACHE
    except ImportError:  # pragma: no cover - the cache module is part of the package
        return None
    return CACHE


def cached(key: tuple, fn):
    """``CACHE.get_or_compute(key, fn)`` (single-flight, shared by all sessions)."""
    cache = _cache()
    return fn() if cache is None else cache.get_or_compute(key, fn)


def cache_stats() -> dict[str, Any]:
    """Counters of the shared cache and of the soil kernel (for the status pane and tests)."""
    out: dict[str, Any] = {}
    cache = _cache()
    if cache is not None:
        out["cache"] = cache.stats()
    try:
        from ..soil import green

        counter = green.KERNEL_COUNTER
        out["kernel_points"] = int(getattr(counter, "value", counter))
    except (ImportError, AttributeError, TypeError):
        pass
    return out


def solver_options(inputs: Inputs) -> dict[str, Any]:
    return {"coupling": inputs.coupling, "f_max": inputs.f_max}


def run_case(inputs: Inputs, method: str | None = None, progress=None):
    """One simulation at ``inputs.speed`` → :class:`rail_dyn.results.Result`."""
    from ..solvers import simulate

    method = method or inputs.method
    opts = solver_options(inputs)
    if method == "finite":
        # Article II averages the peaks over the nodes of 201–235 m of the 335 m model: keep that
        # 34 m window, centred on the observation point (default 218 m gives exactly 201–235 m).
        x = inputs.observation_x
        opts.update(progress=progress,
                    observation=(x - OBSERVATION_HALF_WIDTH, x + OBSERVATION_HALF_WIDTH))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = simulate(inputs.soil, inputs.track, inputs.train, inputs.speed, method=method,
                       **opts)
    for w in caught:
        log.info("solver warning: %s", w.message)
    return res


def reference_speed(soil) -> float:
    """Reference Rayleigh speed (m/s) for v/c_R: that of the bottom layer (the half-space), the
    Article II convention; NaN for a Winkler bed."""
    if isinstance(soil, SoilProfile):
        return soil.layers[-1].cr
    return float("nan")


def sweep_speeds(inputs: Inputs) -> np.ndarray:
    """Speeds (m/s) of the dashboard's sweep: 0.1…1.2 × the reference speed — the half-space's
    c_R for a layered site, the beam-on-springs critical speed for a Winkler bed — and always
    up to 1.2 × the current speed."""
    soil = inputs.soil
    if isinstance(soil, WinklerFoundation):
        try:
            ref = float(inputs.track.critical_speed_winkler(soil.k))
        except (AttributeError, TypeError, ValueError):
            ref = 100.0
    else:
        ref = reference_speed(soil)
    top = max(1.2 * ref, 1.2 * inputs.speed)
    return np.linspace(0.1 * ref, top, N_SWEEP)


def speed_table(inputs: Inputs, speeds) -> pd.DataFrame:
    """Moving-solver sweep → DataFrame(speed m/s, peak_up, peak_down, peak_to_peak m, daf).

    ``rd.speed_sweep`` when available; otherwise a loop over ``rd.simulate`` with DAF(v) =
    peak-to-peak(v) / peak-to-peak(lowest speed) (DESIGN §2.5)."""
    speeds = [float(v) for v in speeds]
    opts = solver_options(inputs)
    try:
        from ..sweeps import speed_sweep
    except ImportError:
        speed_sweep = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if speed_sweep is not None:
            tab = pd.DataFrame(speed_sweep(inputs.soil, inputs.track, inputs.train, speeds,
                                           method="moving", **opts))
            return tab[["speed", "peak_up", "peak_down", "peak_to_peak", "daf"]]
        from ..solvers import simulate

        rows = []
        for v in speeds:
            r = simulate(inputs.soil, inputs.track, inputs.train, v, method="moving", **opts)
            rows.append({"speed": v, "peak_up": r.peak_up, "peak_down": r.peak_down,
                         "peak_to_peak": r.peak_to_peak})
    tab = pd.DataFrame(rows)
    tab["daf"] = tab["peak_to_peak"] / tab.loc[tab["speed"].idxmin(), "peak_to_peak"]
    return tab


def sweep(inputs: Inputs) -> pd.DataFrame:
    """The cached sweep table of ``inputs`` (independent of the current speed except for the
    range, which grows with it)."""
    speeds = sweep_speeds(inputs)
    key = ("dashboard.sweep", inputs.soil, inputs.track, inputs.train, inputs.coupling,
           inputs.f_max, tuple(np.round(speeds, 9)))
    return cached(key, lambda: speed_table(inputs, speeds))


@dataclass(frozen=True)
class DispersionData:
    """Data of the dispersion diagram: k (rad/m), f (Hz), magnitude (n_f, n_k), modal curves
    [(f Hz, c m/s, label)], guide speeds {name: m/s}, critical-speed estimates {name: m/s}."""

    k: np.ndarray
    f: np.ndarray
    magnitude: np.ndarray
    modes: tuple
    guides: dict
    estimates: dict


def dispersion(inputs: Inputs) -> DispersionData | None:
    """Cached dispersion-diagram data (None for a Winkler bed: no waves, nothing to map)."""
    soil = inputs.soil
    if not isinstance(soil, SoilProfile):
        return None
    key = ("dashboard.dispersion", soil, inputs.track, inputs.train, inputs.coupling,
           inputs.f_max)
    return cached(key, lambda: _dispersion(inputs))


CRITICAL_NAMES = {"sweep": "fine sweep, DAF max", "track_soil_dispersion":
                  "track–soil dispersion", "soil_rayleigh_min": "soil fundamental mode, min c"}


def _dispersion(inputs: Inputs) -> DispersionData:
    """``rd.dispersion_map`` on an even (k, f) grid up to f_max plus ``rd.critical_speed``."""
    import rail_dyn as rd

    from ..plots import wave_speed_guides

    soil = inputs.soil
    f = np.linspace(inputs.f_max / 60, inputs.f_max, 60)
    k_max = min(2 * np.pi * inputs.f_max / (0.8 * soil.cs_min), 4.0)
    k = np.linspace(k_max / 100, k_max, 100)
    m = rd.dispersion_map(soil, inputs.track, k=k, f=f, coupling=inputs.coupling)
    mag = np.abs(np.asarray(m.magnitude))
    if mag.shape == (k.size, f.size):
        mag = mag.T
    modes = []
    mode_c = np.atleast_2d(np.asarray(m.mode_c, float))
    for i, c in enumerate(mode_c):
        if np.isfinite(c).any():
            modes.append((np.asarray(m.mode_f, float), c,
                          "fundamental mode" if i == 0 else f"mode {i + 1}"))
    estimates: dict[str, float] = {}
    try:
        est = rd.critical_speed(soil, inputs.track, inputs.train, coupling=inputs.coupling)
        for name, label in CRITICAL_NAMES.items():
            val = getattr(est, name, float("nan"))
            if isinstance(val, int | float) and math.isfinite(val):
                estimates[label] = float(val)
    except (ValueError, TypeError) as err:
        log.info("critical-speed estimates unavailable: %s", err)
    return DispersionData(np.asarray(m.k, float), np.asarray(m.f, float), mag, tuple(modes),
                          wave_speed_guides(soil), estimates)


def daf_at(result, table: pd.DataFrame | None) -> float:
    """DAF of ``result``: its peak-to-peak over that of the sweep's lowest (quasi-static) speed
    (DESIGN §2.5); NaN without a table."""
    if table is None or len(table) == 0:
        return float("nan")
    ref = float(table.loc[table["speed"].idxmin(), "peak_to_peak"])
    return result.peak_to_peak / ref if ref > 0 else float("nan")


def sweep_maximum(table: pd.DataFrame | None) -> float:
    """Speed (m/s) of the DAF maximum of the sweep (the DESIGN §2.5 critical-speed estimate)."""
    if table is None or len(table) == 0:
        return float("nan")
    return float(table.loc[table["daf"].idxmax(), "speed"])


STUDY_PARAMETERS = {
    "embankment EI (Model 1)": ("track EI", True),
    "top-layer E": ("layer 0 E", True),
    "top-layer thickness": ("layer 0 thickness", False),
    "top-layer η": ("layer 0 eta", False),
    "top-layer ν": ("layer 0 nu", False),
}
"""Study parameters offered by the dashboard → (rail_dyn.studies parameter, values are factors)."""


def run_study(scenario, label: str, values, fractions=None, progress=None,
              speeds=None) -> dict[str, pd.DataFrame]:
    """A one-parameter study with :mod:`rail_dyn.studies` (threads) → {label: sweep table}.

    ``values``: factors or absolute values (see :data:`STUDY_PARAMETERS`); ``fractions`` of the
    half-space's Rayleigh speed, or absolute ``speeds`` (m/s; a Winkler bed has no c_R);
    ``progress(done, total)`` is called as cases start."""
    from .. import studies

    parameter, factors = STUDY_PARAMETERS[label]
    if speeds is not None:
        sp = studies.StudySpeeds(speeds=tuple(float(v) for v in speeds))
    else:
        sp = studies.StudySpeeds(fractions=tuple(fractions), relative_to="layer -1")
    study = studies.Study(base=scenario, vary=(studies.Vary(parameter, tuple(values), factors),),
                          speeds=sp, name="dashboard", method="moving")
    total = study.n_cases
    done = [0]

    def hook(case_id: str) -> None:
        done[0] += 1
        if progress:
            progress(done[0], total)

    res = studies.run_study(study, executor=2, hook=hook)
    out = {}
    for (cid, tab), v in zip(res.curves.items(), values, strict=False):
        out[f"{'×' if factors else ''}{v:g}"] = tab
        del cid
    return out


class Timer:
    """Wall-clock timer (ms) for the server-side update time shown in the status pane."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()

    @property
    def ms(self) -> float:
        return (time.perf_counter() - self.t0) * 1e3
