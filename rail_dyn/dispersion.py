"""Critical-speed estimates and the data of the dispersion diagram (Article I Fig. 11; DESIGN §2.5).

``critical_speed(soil, track, train=None)`` returns three labelled estimates (m/s):

- ``sweep`` — the speed of the DAF maximum of a refined moving-solver sweep
  (:func:`rail_dyn.sweeps.speed_sweep` with ``refine=True``) (the definition of
  the critical speed used in the thesis); ``train=None`` means one unit load;
- ``track_soil_dispersion`` — the lowest phase velocity of the coupled track–soil system. Its
  dispersion curve is the resonance locus of the rail receptance: the phase velocity c
  maximising |H(k, ω = k·c)|. For a beam on a Winkler bed this is exactly
  c(k)² = (EIk⁴ + k_w)/(m k²), whose minimum is v_cr = (4k_wEI/m²)^{1/4}. On a soil profile it
  is read per frequency on the rays of the cached soil table (no kernel evaluation,
  :func:`track_soil_resonance`), and the same value seeds the sweep's grid;
- ``soil_rayleigh_min`` — the minimum phase velocity of the soil's first Rayleigh mode
  (Madshus & Kaynia 2000) from :func:`rail_dyn.soil.modes.modal_dispersion`, over the
  wavenumbers the embankment excites (k ≤ 2/σ; NaN for Winkler).

``dispersion_map(soil, track=None, k=..., f=...)`` returns the magnitude of the soil's strip
flexibility |F_zz(k, ω)| (direct evaluation, :func:`rail_dyn.soil.green.strip_flexibility`) or,
with a track, of the rail receptance |H(k, ω)|, on a (f, k) grid, with the modal curves and the
P/S/R lines of every layer.
"""

from __future__ import annotations

import math
import warnings as _warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .soil.layers import SoilProfile
from .soil.winkler import WinklerFoundation
from .solvers import SolverInputError
from .solvers.moving import MovingSolverWarning, Receptance
from .sweeps import REFINE_TOL, speed_sweep

if TYPE_CHECKING:
    import pandas as pd

DISPERSION_K = np.geomspace(0.02, 4.0, 240)
"""Wavenumbers (rad/m) on which the track–soil dispersion curve is traced."""
RELEVANCE = 0.05
"""Dispersion curve only where the quasi-static |H(k)| is ≥ this fraction of its maximum."""


@dataclass(frozen=True)
class CriticalSpeed:
    """Critical-speed estimates, m/s (module docstring). ``sweep_daf`` is the DAF at ``sweep``
    (relative to the lowest speed of the sweep, ``reference_speed``)."""

    sweep: float
    track_soil_dispersion: float
    soil_rayleigh_min: float
    sweep_daf: float
    reference_speed: float
    sweep_table: pd.DataFrame | None = field(default=None, compare=False, repr=False)
    """The refined sweep (:func:`rail_dyn.sweeps.speed_sweep` with ``refine=True``)."""


def _soil(soil: object) -> SoilProfile | WinklerFoundation:
    if not isinstance(soil, SoilProfile | WinklerFoundation):
        raise SolverInputError(f"must be a SoilProfile or a WinklerFoundation, got "
                               f"{type(soil).__name__}", field="soil")
    return soil


def _amplitudes(rec: Receptance, k: np.ndarray, c: np.ndarray) -> np.ndarray:
    """|H(k, ω = −k·c)| for every candidate speed c (rows) and wavenumber k (columns)."""
    A = np.empty((c.size, k.size))
    if isinstance(rec.soil, SoilProfile):
        # the table products of every candidate speed in one pass (no solve, no kernel call)
        from .soil.green import ray_values_batch

        ray_values_batch(rec.soil, c, rec.coupling, rec.track.bell_sigma, rec.soil_table,
                         ("zz", "rr", "tt", "rz")
                         if getattr(rec.track, "soil_directions", 1) == 2 else ("zz",))
    for i, ci in enumerate(c):
        A[i] = np.abs(rec(k, float(ci)))
    return A


def _locus(A: np.ndarray, c: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Per column, the c of the maximum of A (parabola in ln c); NaN at the range edges."""
    j = np.argmax(A, axis=0)
    out = np.full(A.shape[1], np.nan)
    ok = (j > 0) & (j < c.size - 1) & keep
    cols = np.flatnonzero(ok)
    jj = j[ok]
    a, b, d = A[jj - 1, cols], A[jj, cols], A[jj + 1, cols]
    lc = np.log(c)
    den = a - 2 * b + d
    shift = np.where(den != 0, 0.5 * (a - d) / np.where(den != 0, den, 1.0), 0.0)
    step = np.where(shift >= 0, lc[np.minimum(jj + 1, c.size - 1)] - lc[jj], lc[jj] - lc[jj - 1])
    out[ok] = np.exp(lc[jj] + np.clip(shift, -0.5, 0.5) * step)
    return out


def track_soil_dispersion_curve(soil: SoilProfile | WinklerFoundation, track: Any,
                                k: ArrayLike = DISPERSION_K, *, coupling: str = "bell",
                                refine: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The coupled dispersion curve c(k) (m/s) on ``k`` (rad/m): per k, the phase velocity c
    maximising |H(k, ω = −k·c)| over candidate speeds (geometric 2 % steps over 0.5·c_S,min –
    1.5·c_S,max of a soil profile or 2–600 m/s on a Winkler bed, then
    0.1 % steps within ±3 % of the lowest value found). NaN where the maximum is at the edge of the
    candidate range (no resonance), and where the quasi-static |H(k)| is below ``RELEVANCE`` of
    its maximum (wavenumbers the track does not respond to: beyond the bell cut-off the soil
    holds the rail and the maximum would be the bare soil's Rayleigh pole)."""
    rec = Receptance(_soil(soil), track, coupling)
    k = np.asarray(k, dtype=float)
    if isinstance(soil, SoilProfile):  # the coupled waves lie between these (2 % steps)
        lo, hi = 0.5 * soil.cs_min, 1.5 * soil.cs_max
        c = np.geomspace(lo, hi, max(int(math.log(hi / lo) / math.log(1.02)), 8) + 1)
    else:
        c = np.geomspace(2.0, 600.0, 289)
    A = _amplitudes(rec, k, c)
    keep = A[0] >= RELEVANCE * A[0].max()
    curve = _locus(A, c, keep)
    if refine and np.any(np.isfinite(curve)):
        c0 = float(np.nanmin(curve))
        near = np.isfinite(curve) & (curve <= 1.03 * c0)
        fine = np.geomspace(0.97 * c0, 1.06 * c0, 91)
        cols = np.flatnonzero(near)
        curve[cols] = _locus(_amplitudes(rec, k[cols], fine), fine, np.ones(cols.size, bool))
    return k, curve


def _min_curve(soil: SoilProfile | WinklerFoundation, track: Any, coupling: str) -> float:
    """min_k c(k) of :func:`track_soil_dispersion_curve` (m/s; NaN if no resonance)."""
    _, c = track_soil_dispersion_curve(soil, track, coupling=coupling)
    return float(np.nanmin(c)) if np.any(np.isfinite(c)) else math.nan


def track_soil_resonance(soil: SoilProfile | WinklerFoundation, track: Any,
                         coupling: str = "bell", soil_table: str = "full") -> float:
    """The ``track_soil_dispersion`` estimate (m/s; NaN if no resonance): the lowest phase
    velocity of the coupled track–soil dispersion curve.

    On a soil profile it is :func:`rail_dyn.solvers.moving.resonance_speed` over
    0.1·min c_R … 1.3·max c_R of the layers — the default range of :func:`critical_speed`'s
    sweep, whose resonance seeds are this same value (passed on, not found twice). It reads the
    resonance locus per frequency on the moving soil table's own rays (no kernel call), and
    agrees with the per-wavenumber curve of :func:`track_soil_dispersion_curve` within 1 %
    (tests/solvers/test_moving_resonance.py). On a Winkler bed, which has no soil table, it is
    the minimum of that curve (closed-form receptance, (4k_wEI/m²)^¼ for a beam)."""
    if isinstance(soil, WinklerFoundation):
        return _min_curve(soil, track, coupling)
    from .solvers.moving import resonance_speed

    crs = [lay.cr for lay in soil.layers]
    return resonance_speed(soil, track, 0.1 * min(crs), 1.3 * max(crs), coupling=coupling,
                           soil_table=soil_table)


def soil_rayleigh_min(soil: SoilProfile | WinklerFoundation, frequencies: ArrayLike | None = None,
                      k_max: float | None = None) -> float:
    """Minimum phase velocity (m/s) of the soil's first Rayleigh mode over ``frequencies`` (Hz;
    default 0.5–60 Hz, 120 log-spaced), counting only wavenumbers k = 2πf/c ≤ ``k_max`` (rad/m)
    when given; NaN for a Winkler bed (no waves).

    Why ``k_max``: in a profile with a soft buried layer (Ledsgaard) the fundamental mode at high
    frequency is trapped in that layer and its phase velocity falls towards the layer's shear
    speed, at wavenumbers the embankment cannot excite. :func:`critical_speed` passes the
    wavenumber where the bell coupling weight exp(−k²σ²/2) has fallen to e⁻² (k = 2/σ).
    """
    if isinstance(soil, WinklerFoundation):
        return math.nan
    from .soil.modes import fundamental_minimum

    f = np.geomspace(0.5, 60.0, 120) if frequencies is None else np.asarray(frequencies, float)
    # the scan stops at the lowest counted root (the same minimum as the whole curve's)
    return float(fundamental_minimum(soil, f, k_max=k_max))


def critical_speed(soil: SoilProfile | WinklerFoundation, track: Any, train: Any = None, *,
                   coupling: str = "bell", speed_range: tuple[float, float] | None = None,
                   n_speeds: int = 60, refine_tol: float = REFINE_TOL,
                   f_max: float | None = None, fill_tol: float | None = None,
                   **solver_options: Any) -> CriticalSpeed:
    """Critical-speed estimates of ``track`` on ``soil`` (module docstring), m/s.

    The sweep covers ``speed_range`` (m/s; default 0.1·c_low … 1.3·c_high with c_low the lowest of
    the dispersion estimate and the layers' Rayleigh speeds, c_high the highest) with ``n_speeds``
    speeds and refines every local DAF maximum to ``refine_tol`` (m/s; default 1 km/h) with
    :func:`rail_dyn.sweeps.speed_sweep` (``refine=True``); the highest refined maximum is the
    ``sweep`` estimate and the refined table is ``sweep_table``. ``train=None``: one unit load.
    ``solver_options`` go to the moving solver (e.g. ``soil_table``). ``fill_tol``: solve the
    grid adaptively, skipping speeds where the DAF curve is straight to that fraction of its
    maximum (:func:`rail_dyn.sweeps.speed_sweep`; None, the default: every speed).

    >>> import rail_dyn as rd
    >>> beam = rd.EulerBernoulliTrack(EI=1e8, mass=1e4, width=3.0)
    >>> est = critical_speed(rd.WinklerFoundation(1e7), beam, n_speeds=16)
    >>> round(est.track_soil_dispersion, 1), abs(est.sweep - 79.5) < 0.5   # (4kEI/m²)^¼ = 79.53
    (79.5, True)
    """
    from .trains import Train

    _soil(soil)
    train = Train((0.0,), (1.0,)) if train is None else train
    if isinstance(soil, SoilProfile):
        # the soil's first-mode minimum is independent of the rest and nearly all compiled
        # kernel work (which releases the GIL): computed on a worker thread beside the sweep
        from concurrent.futures import ThreadPoolExecutor

        side = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rail_dyn-rayleigh")
        ray_future = side.submit(soil_rayleigh_min, soil, k_max=2.0 / track.bell_sigma)
        side.shutdown(wait=False)
    else:
        ray_future = None
    try:
        return _critical_speed(soil, track, train, coupling, speed_range, n_speeds, refine_tol,
                               f_max, ray_future, solver_options, fill_tol)
    finally:
        if ray_future is not None:
            ray_future.cancel()


def _critical_speed(soil: SoilProfile | WinklerFoundation, track: Any, train: Any, coupling: str,
                    speed_range: tuple[float, float] | None, n_speeds: int, refine_tol: float,
                    f_max: float | None, ray_future: Any,
                    solver_options: dict[str, Any],
                    fill_tol: float | None = None) -> CriticalSpeed:
    """:func:`critical_speed` after its checks; ``ray_future`` holds the soil_rayleigh_min
    being computed (None: a Winkler bed, NaN)."""
    c_disp = track_soil_resonance(soil, track, coupling,
                                  solver_options.get("soil_table", "full"))
    if speed_range is None:
        if isinstance(soil, SoilProfile):
            crs = [lay.cr for lay in soil.layers]
            lows = [x for x in (c_disp, min(crs)) if math.isfinite(x)]
            lo, hi = 0.1 * min(lows), 1.3 * max(max(crs), c_disp if math.isfinite(c_disp) else 0)
        else:
            if not math.isfinite(c_disp):
                raise SolverInputError("no resonance found; give speed_range", field="speed_range")
            lo, hi = 0.1 * c_disp, 1.5 * c_disp
    else:
        lo, hi = (float(x) for x in speed_range)
        if not 0 < lo < hi:
            raise SolverInputError(f"needs 0 < v_min < v_max, got {speed_range}",
                                   field="speed_range")
    with _warnings.catch_warnings():
        _warnings.simplefilter("ignore", MovingSolverWarning)
        frame = speed_sweep(soil, track, train, np.linspace(lo, hi, int(n_speeds)), refine=True,
                            refine_tol=refine_tol, coupling=coupling, f_max=f_max,
                            resonance_speed=(c_disp if isinstance(soil, SoilProfile)
                                             else None),
                            fill_tol=fill_tol, **solver_options)
    if frame.attrs["maxima"]:
        best_v, best_daf = frame.attrs["maxima"][0]
    else:  # the maximum is at an end of the range (attrs["warnings"] says so)
        i = int(frame.daf.idxmax())
        best_v, best_daf = float(frame.speed[i]), float(frame.daf[i])
    c_ray = math.nan if ray_future is None else ray_future.result()
    return CriticalSpeed(sweep=best_v, track_soil_dispersion=c_disp,
                         soil_rayleigh_min=c_ray, sweep_daf=best_daf,
                         reference_speed=float(lo), sweep_table=frame)


@dataclass(frozen=True)
class LayerLines:
    """Body- and surface-wave speeds of one layer (m/s): lines f = c·k/(2π) in the diagram."""

    cp: float
    cs: float
    cr: float


@dataclass(frozen=True)
class DispersionMap:
    """Data of the f–k dispersion diagram (Article I Fig. 11).

    Attributes
    ----------
    k : (n_k,) wavenumbers, rad/m.
    f : (n_f,) frequencies, Hz.
    magnitude : (n_f, n_k) |F_zz| (soil strip flexibility) or |H| (rail receptance with a
        track), m²/N (downward displacement per unit downward line force, wavenumber domain).
    quantity : "soil strip flexibility |F_zz|" or "track–soil receptance |H|".
    mode_f : (n_fm,) frequencies of the modal curves, Hz.
    mode_c : (n_modes, n_fm) phase velocities of the Rayleigh modes, m/s (NaN: no mode).
    mode_k : (n_modes, n_fm) their wavenumbers 2πf/c, rad/m.
    layers : per layer (surface first) its c_P, c_S, c_R (m/s).
    """

    k: np.ndarray
    f: np.ndarray
    magnitude: np.ndarray
    quantity: str
    mode_f: np.ndarray
    mode_c: np.ndarray
    mode_k: np.ndarray
    layers: tuple[LayerLines, ...]

    @staticmethod
    def speed_line(speed: float, k: np.ndarray) -> np.ndarray:
        """f = v·k/(2π) (Hz) of a load at ``speed`` (m/s) on wavenumbers ``k`` (rad/m)."""
        return float(speed) * np.asarray(k) / (2.0 * math.pi)


def dispersion_map(soil: SoilProfile | WinklerFoundation, track: Any = None,
                   k: ArrayLike | None = None, f: ArrayLike | None = None, *,
                   coupling: str = "bell",
                   sigma: float | None = None, n_modes: int = 3) -> DispersionMap:
    """|soil strip flexibility| or |track–soil receptance| over the (f, k) plane, modal curves and
    per-layer wave-speed lines (see :class:`DispersionMap`).

    ``k``: wavenumbers, rad/m (default 0.01–2 rad/m, 160 points); ``f``: frequencies, Hz
    (default 0.25–30 Hz, 120 points); ``sigma``: coupling width (m; default the track's
    ``bell_sigma``, else 1.5 m). The soil part is the direct evaluation
    :func:`rail_dyn.soil.green.strip_flexibility` (kernel calls and compiled strip sums); the
    modal curves (:func:`rail_dyn.soil.modes.modal_dispersion`, 60 frequencies over ``f``) are
    searched on a worker thread beside it — both are compiled calls that release the GIL."""
    _soil(soil)
    k = np.linspace(0.01, 2.0, 160) if k is None else np.asarray(k, dtype=float)
    f = np.linspace(0.25, 30.0, 120) if f is None else np.asarray(f, dtype=float)
    for name, arr in (("k", k), ("f", f)):
        if arr.ndim != 1 or arr.size < 2 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise SolverInputError("must be a 1-D array of ≥ 2 finite positive values",
                                   field=name)
    if sigma is None:
        sigma = track.bell_sigma if track is not None else 1.5
    K, W = np.meshgrid(k, 2.0 * math.pi * f)
    if isinstance(soil, WinklerFoundation):
        flex = soil
        soil_mag = np.full(K.shape, 1.0 / soil.k)
        lines: tuple[LayerLines, ...] = ()
        mode_f = np.geomspace(0.5, float(f.max()), 2)
        mode_c = np.full((n_modes, mode_f.size), np.nan)
    else:
        from concurrent.futures import ThreadPoolExecutor

        from .soil.green import strip_flexibility
        from .soil.modes import modal_dispersion

        mode_f = np.linspace(max(float(f.min()), 0.25), float(f.max()), 60)
        # the modal search and the strip flexibility are independent and both compiled work
        # that releases the GIL (one call each): the modes on a worker thread beside the map
        side = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rail_dyn-modes")
        modes_future = side.submit(modal_dispersion, soil, mode_f, n_modes=n_modes)
        side.shutdown(wait=False)
        flex = strip_flexibility(soil, K, W, coupling=coupling, sigma=sigma)
        soil_mag = np.abs(flex.zz)
        lines = tuple(LayerLines(w.cp, w.cs, w.cr) for w in soil.wave_speeds())
        mode_c = np.asarray(modes_future.result(), dtype=float).reshape(n_modes, mode_f.size)
    if track is None:
        mag, quantity = soil_mag, "soil strip flexibility |F_zz|"
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            H = track.rail_receptance(K, W, flex)
        mag = np.abs(np.where(np.isfinite(H), H, 0.0))
        quantity = "track–soil receptance |H|"
    with np.errstate(divide="ignore", invalid="ignore"):
        mode_k = 2.0 * math.pi * mode_f[None, :] / mode_c
    return DispersionMap(k=k, f=f, magnitude=mag, quantity=quantity, mode_f=mode_f,
                         mode_c=mode_c, mode_k=mode_k, layers=lines)


__all__ = ["CriticalSpeed", "DispersionMap", "LayerLines", "critical_speed", "dispersion_map",
           "soil_rayleigh_min", "track_soil_dispersion_curve", "track_soil_resonance"]
