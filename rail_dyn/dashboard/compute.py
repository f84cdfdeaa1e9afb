"""Engine calls of the dashboard: one case, critical speeds, the DAF sweep, the dispersion map,
the parameter study.

No Panel import. Every function takes a validated :class:`~rail_dyn.dashboard.store.Inputs`
and calls the public engine API (``rd.simulate``, ``rd.speed_sweep``, ``rd.critical_speed``,
``rd.dispersion_map``, :mod:`rail_dyn.studies`). Products that a speed change does not alter
(sweep, critical speeds, dispersion map) go through ``rail_dyn.cache.CACHE`` keyed on
:meth:`Inputs.case_key`, so a slider move and a second session on the same site reuse them.
Work runs on :data:`EXECUTOR` (threads: NumPy/SciPy release the GIL), never on the event loop.
"""

from __future__ import annotations

import logging
import math
import time
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

import rail_dyn as rd

from ..cache import CACHE
from ..dispersion import CriticalSpeed
from ..soil import kernel
from ..soil.layers import SoilProfile
from ..soil.winkler import WinklerFoundation
from ..solvers import SolverInputError
from ..units import kmh_to_ms

if TYPE_CHECKING:
    from ..results import Result
    from .store import Inputs

log = logging.getLogger("rail_dyn.dashboard")

EXECUTOR = ThreadPoolExecutor(max_workers=6, thread_name_prefix="rail_dyn-dashboard")
"""Process-wide worker threads for the dashboard's computations."""

SIDE_EXECUTOR = ThreadPoolExecutor(max_workers=2, thread_name_prefix="rail_dyn-dashboard-side")
"""Threads for products computed beside a store's computation (the dispersion map beside the
critical speed). Separate from :data:`EXECUTOR`, whose threads run the stores' computations and
wait for these: sharing one pool deadlocked once every thread was a store waiting for a map
queued behind it (six sessions opened at once)."""

OBSERVATION_HALF_WIDTH = 17.0
"""m: half the finite solver's peak-averaging window around the observation point."""

SWEEP_STEP = kmh_to_ms(3.0)
"""Speed step of the DAF curve (m/s): 3 km/h (smooth curves); every local maximum is then refined
to ≤ 1 km/h by ``rd.speed_sweep(refine=True)``, so the curve's maximum is the refined one. The
moving solver costs a few milliseconds per speed once the soil table is built."""

FILL_TOL = 1e-3
"""``fill_tol`` of the critical-speed sweep (``rd.critical_speed``): the 3 km/h grid is solved
where the DAF curve is not straight to 0.1 % of its maximum (and next to every maximum and
minimum), every fourth speed elsewhere: 176 → 116 solves for Ledsgaard, the same refined maxima
(tests/test_sweeps_fill.py). Where speeds are skipped the drawn curve is the chord of the solved
ones: measured within 0.31 % of the curve's maximum (peat over sand), under a pixel of the plot."""


def cached(key: tuple, fn: Callable[[], Any]) -> Any:
    """``CACHE.get_or_compute(key, fn)`` (single-flight, shared by all sessions)."""
    return CACHE.get_or_compute(key, fn)


def cache_stats() -> dict[str, Any]:
    """Counters of the shared cache and of the soil kernel (for the status pane and tests)."""
    return {"cache": CACHE.stats(), "kernel_points": int(kernel.KERNEL_COUNTER.value)}


def run_case(inputs: Inputs, method: str | None = None,
             progress: Callable[[int, int], None] | None = None, **options: Any) -> Result:
    """One simulation at ``inputs.speed`` (m/s) → :class:`rail_dyn.results.Result`.

    ``options`` go to the solver on top of :meth:`Inputs.solver_options` (e.g.
    ``soil_table="coarse"``)."""
    method = method or inputs.method
    opts = inputs.solver_options() | options
    if method == "finite":
        # Article II averages the peaks over the nodes of 201–235 m of the 335 m model: keep that
        # 34 m window, centred on the observation point (default 218 m gives exactly 201–235 m).
        x = inputs.observation_x
        opts.update(progress=progress,
                    observation=(x - OBSERVATION_HALF_WIDTH, x + OBSERVATION_HALF_WIDTH))
        opts.pop("soil_table", None)
    with warnings.catch_warnings():
        # the solver's messages travel in ``Result.warnings`` and are shown on the page
        warnings.simplefilter("ignore", UserWarning)
        return rd.simulate(inputs.soil, inputs.track, inputs.train, inputs.speed, method=method,
                           **opts)


def critical_n_speeds(inputs: Inputs) -> int:
    """Grid size of the critical-speed sweep: :data:`SWEEP_STEP` apart over
    ``rd.critical_speed``'s default range (≈ 0.1 c_low … 1.3 c_high), 60 … 400 speeds. Finer
    than its default 60 so close double peaks of an axle pattern are both bracketed (Ledsgaard:
    the 60-point grid refines the lower peak at 173.5 km/h, DAF 6.876; this grid the higher one
    at 176.2 km/h, DAF 6.894)."""
    soil = inputs.soil
    if isinstance(soil, SoilProfile):
        top = 1.3 * max(lay.cr for lay in soil.layers)
    elif hasattr(inputs.track, "critical_speed_winkler"):  # Model 1: the closed form
        top = 1.5 * float(inputs.track.critical_speed_winkler(soil.k))
    else:
        # Models 2 and 3 have no closed form: the track–soil dispersion minimum, from which
        # rd.critical_speed takes its range on a Winkler bed (1.5 c_disp)
        _, c = rd.dispersion.track_soil_dispersion_curve(soil, inputs.track,
                                                         coupling=inputs.coupling)
        if not np.any(np.isfinite(c)):
            return 60  # no resonance: rd.critical_speed says so (no verdict)
        top = 1.5 * float(np.nanmin(c))
    return int(np.clip(math.ceil(top / SWEEP_STEP), 60, 400))


def critical(inputs: Inputs, **options: Any) -> CriticalSpeed | None:
    """Cached ``rd.critical_speed`` of the snapshot's soil, track and train on a fine grid
    (:func:`critical_n_speeds`, solved adaptively: :data:`FILL_TOL`), every DAF maximum refined
    to ≤ 1 km/h: the governing (sweep) estimate, the two dispersion estimates (m/s) and the
    refined sweep table that draws the DAF curve. None when it finds no resonance."""
    def work() -> CriticalSpeed | None:
        try:
            return rd.critical_speed(inputs.soil, inputs.track, inputs.train,
                                     coupling=inputs.coupling, f_max=inputs.f_max,
                                     n_speeds=critical_n_speeds(inputs), fill_tol=FILL_TOL,
                                     **options)
        except SolverInputError as err:
            log.info("no critical speed for %s: %s", inputs.fingerprint, err)
            return None

    return cached(("dashboard.critical", inputs.case_key(), tuple(sorted(options.items()))),
                  work)


def critical_known(inputs: Inputs) -> bool:
    """True when :func:`critical` of this case is in the shared cache: a speed change, or a
    case seen before."""
    return ("dashboard.critical", inputs.case_key(), ()) in CACHE


def sweep_range(inputs: Inputs, crit: CriticalSpeed | None) -> tuple[float, float]:
    """Speed range (m/s) of the DAF curve: from ``rd.critical_speed``'s reference (lowest)
    speed, so both DAFs share one quasi-static reference, to 1.3 × the highest layer Rayleigh
    speed (layered ground) or 1.5 × the critical speed (Winkler bed)."""
    soil = inputs.soil
    if crit is not None:
        lo = float(crit.reference_speed)
        if isinstance(soil, SoilProfile):
            cands = [lay.cr for lay in soil.layers]
            cands += [c for c in (crit.track_soil_dispersion, crit.sweep) if math.isfinite(c)]
            hi = 1.3 * max(cands)
        else:
            hi = 1.5 * max(crit.sweep, crit.track_soil_dispersion
                           if math.isfinite(crit.track_soil_dispersion) else 0.0)
        return lo, hi
    if isinstance(soil, WinklerFoundation):
        ref = float(inputs.track.critical_speed_winkler(soil.k))
    else:
        ref = min(lay.cr for lay in soil.layers)
    return 0.1 * ref, 1.5 * ref


def sweep_speeds(inputs: Inputs, crit: CriticalSpeed | None, min_speeds: int = 20
                 ) -> np.ndarray:
    """Speeds (m/s) of the DAF curve's grid: :data:`SWEEP_STEP` apart over :func:`sweep_range`,
    at least ``min_speeds`` (the refinement adds points around each maximum)."""
    lo, hi = sweep_range(inputs, crit)
    n = max(int(math.ceil((hi - lo) / SWEEP_STEP)) + 1, min_speeds)
    return np.linspace(lo, hi, n)


def sweep(inputs: Inputs, crit: CriticalSpeed | None, **options: Any) -> pd.DataFrame:
    """The DAF curve's table (speed m/s, peak_up, peak_down, peak_to_peak m, daf –, refined):
    ``crit.sweep_table``, the refined sweep of the critical-speed estimate itself, so the
    curve's maximum *is* the governing critical speed; without an estimate a cached
    ``rd.speed_sweep(refine=True)`` over :func:`sweep_speeds`."""
    if crit is not None and crit.sweep_table is not None:
        return crit.sweep_table
    speeds = sweep_speeds(inputs, crit)

    def work() -> pd.DataFrame:
        return rd.speed_sweep(inputs.soil, inputs.track, inputs.train, speeds, method="moving",
                              refine=True, **(inputs.solver_options() | options))

    return cached(("dashboard.sweep", inputs.case_key(), tuple(np.round(speeds, 12)),
                   tuple(sorted(options.items()))), work)


@dataclass(frozen=True)
class DispersionData:
    """Data of the dispersion diagram: k (rad/m), f (Hz), magnitude (n_f, n_k) m²/N, modal
    curves [(f Hz, c m/s, label)], guide speeds {name: m/s}."""

    k: np.ndarray
    f: np.ndarray
    magnitude: np.ndarray
    modes: tuple
    guides: dict


def dispersion(inputs: Inputs) -> DispersionData | None:
    """Cached dispersion-diagram data (None for a Winkler bed: no waves, nothing to map)."""
    if not isinstance(inputs.soil, SoilProfile):
        return None
    key = ("dashboard.dispersion", inputs.soil, inputs.track, inputs.coupling,
           float(inputs.f_max))
    return cached(key, lambda: _dispersion(inputs))


def _dispersion(inputs: Inputs) -> DispersionData:
    """``rd.dispersion_map`` on an even (k, f) grid up to f_max (an even grid draws as one
    image glyph)."""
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
    for i, c in enumerate(np.atleast_2d(np.asarray(m.mode_c, float))):
        if np.isfinite(c).any():
            modes.append((np.asarray(m.mode_f, float), c,
                          "fundamental mode" if i == 0 else f"mode {i + 1}"))
    return DispersionData(np.asarray(m.k, float), np.asarray(m.f, float), mag, tuple(modes),
                          wave_speed_guides(soil))


STUDY_PARAMETERS = {
    "embankment EI (Model 1)": ("track EI", True),
    "top-layer E": ("layer 0 E", True),
    "top-layer thickness": ("layer 0 thickness", False),
    "top-layer η": ("layer 0 eta", False),
    "top-layer ν": ("layer 0 nu", False),
}
"""Study parameters offered by the dashboard → (rail_dyn.studies parameter, values are factors)."""

STUDY_MIN_SPEEDS = 61
"""At least this many speeds per study curve (smooth curves; the study refines each maximum)."""


def study_speeds(inputs: Inputs) -> np.ndarray:
    """Speeds (m/s) of every study curve: the Live tab's DAF-curve grid (:func:`sweep_speeds`
    over :func:`sweep_range`: from the critical-speed estimate's reference speed to 1.3 × the
    highest layer Rayleigh speed, or 1.5 × the critical speed on a Winkler bed), at least
    :data:`STUDY_MIN_SPEEDS`, so the curve of the unchanged case is the Live tab's curve and
    its maximum is the verdict's. (A range of 0.1–1.3 × c_R of the softest layer ended at
    183 km/h on Ledsgaard, before the peaks of the stiffer cases: critical speed 180 km/h.)
    Computes :func:`critical` when it is not cached: call it on a worker thread."""
    return sweep_speeds(inputs, critical(inputs), STUDY_MIN_SPEEDS)


def run_study(scenario: Any, label: str, values: list[float], speeds: np.ndarray,
              progress: Callable[[int, int], None] | None = None) -> dict[str, pd.DataFrame]:
    """A one-parameter study with :mod:`rail_dyn.studies` (threads) → {legend label: sweep}.

    ``values``: factors or absolute values (see :data:`STUDY_PARAMETERS`); ``speeds`` (m/s) of
    every curve; ``progress(done, total)`` is called as cases finish."""
    from .. import studies

    parameter, factors = STUDY_PARAMETERS[label]
    sp = studies.StudySpeeds(speeds=tuple(float(v) for v in speeds))
    study = studies.Study(base=scenario, vary=(studies.Vary(parameter, tuple(values), factors),),
                          speeds=sp, name="dashboard", method="moving")
    total = study.n_cases
    done = [0]

    def hook(case_id: str) -> None:
        done[0] += 1
        if progress:
            progress(done[0], total)

    res = studies.run_study(study, executor=2, hook=hook)
    unit = "×" if factors else ""
    return {f"{label} = {unit}{v:g}": tab
            for tab, v in zip(res.curves.values(), values, strict=False)}


class Timer:
    """Wall-clock timer (ms)."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()

    @property
    def ms(self) -> float:
        """Milliseconds since construction."""
        return (time.perf_counter() - self.t0) * 1e3
