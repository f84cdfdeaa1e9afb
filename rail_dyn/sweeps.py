"""Speed sweeps: peaks and dynamic amplification factor versus train speed (DESIGN §2.5).

``speed_sweep`` runs one solver per speed and tabulates, for each speed v (m/s),

- ``peak_up``, ``peak_down`` (m, upward positive: peak_down < 0 for the trough under the train),
- ``peak_to_peak`` = peak_up − peak_down (m),
- ``daf`` = peak_to_peak(v) / peak_to_peak(v_ref), with v_ref the **lowest speed of the sweep**
  (the quasi-static reference; Article II uses 0.1·c_R). Include a low speed in the sweep if the
  DAF is to mean "relative to quasi-static".

With ``refine=True`` every interior local maximum of the DAF on the given speeds is bracketed by
its two neighbours, a wide bracket is resampled on a finer grid (each of its local maxima
becomes a bracket: two close peaks are both found), and each is refined by Brent's bounded
search (golden section with parabolic steps, :func:`scipy.optimize.minimize_scalar`) until the
bracket is below ``refine_tol``; the extra
speeds become rows of the table (``refined`` True) and the refined maxima are listed in
``frame.attrs["maxima"]``. A coarse grid can step over a narrow resonance peak (light damping);
the refined maximum is what a report should quote. For the moving solver on a layered soil the
grid is first seeded with speeds just around the track–soil resonance speed
(:data:`SEED_STEPS` × :func:`rail_dyn.solvers.moving.resonance_speed`, the lowest phase velocity
of the coupled dispersion curve, found on the soil table without a solve): the critical-speed
peak there can be narrower than the grid step and lower grid points elsewhere can hide it.

With ``method="moving"`` the soil table is built once (first speed) and every further speed is
arithmetic plus one FFT (:mod:`rail_dyn.solvers.moving`); with ``"finite"`` each speed is a full
finite-track run. Peaks of the finite solver are the Article II averages over the observation
range (:class:`rail_dyn.results.Result`).

>>> import rail_dyn as rd
>>> beam = rd.EulerBernoulliTrack(EI=1e8, mass=1e4, width=3.0, loss=0.05)
>>> frame = speed_sweep(rd.WinklerFoundation(1e7), beam, rd.Train([0.0], [1e5]),
...                     [10.0, 40.0, 80.0, 120.0], refine=True)
>>> v_max, daf_max = frame.attrs["maxima"][0]
>>> abs(v_max - (4 * 1e7 * 1e8 / 1e4**2) ** 0.25) < 2.0   # v_cr = (4kEI/m²)^¼ ≈ 79.5 m/s
True
>>> bool(frame.refined.any()), list(frame.columns)[-1]
(True, 'refined')
"""

from __future__ import annotations

import math
import warnings as _warnings
from collections.abc import Callable, Sequence
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import minimize_scalar

from .solvers import SolverInputError, check_speed, simulate, solver_for
from .units import kmh_to_ms, ms_to_kmh

if TYPE_CHECKING:
    import pandas as pd

COLUMNS = ("speed", "peak_up", "peak_down", "peak_to_peak", "daf")
"""The physical columns of a sweep table (a ``refined`` flag column follows them)."""
REFINE_TOL = kmh_to_ms(1.0)
"""Default bracket width (m/s) to which ``refine=True`` narrows every DAF maximum: 1 km/h."""
SEED_STEPS = (0.99, 1.0, 1.01, 1.02)
"""Multiples of the track–soil resonance speed (:func:`rail_dyn.solvers.moving.resonance_speed`)
that ``refine=True`` adds to a moving-solver sweep over a layered soil: a lightly damped
critical-speed peak can be narrower than the grid step (peat over sand: DAF 9.7 at 0.32 c_R,
half a grid step from the nearest speed, lower than a broad maximum elsewhere), and it lies just
above the speed where the ray ω = k·v first touches the coupled dispersion curve."""
FILL_COARSE = 4
"""With ``fill_tol``, ``speed_sweep`` first solves every FILL_COARSE-th given speed (and the last),
then bisects each interval, level by level, only where the DAF curve is not locally linear (see
``_fill_grid``): 2 halvings, so a skipped speed lies in an interval of at most 4 grid steps."""
ZOOM_POINTS = 6
"""Interior speeds with which ``refine=True`` resamples a bracket wider than
(ZOOM_POINTS + 1)·2·refine_tol before the Brent search (close peaks; see ``_refine_brackets``)."""

__all__ = ["COLUMNS", "REFINE_TOL", "check_speeds", "daf", "local_maxima", "speed_sweep"]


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
        except OverflowError:  # an int beyond the float range (check_speed lets it through)
            raise SolverInputError(f"entry {i}: must be a finite speed in m/s, got {v!r:.40}",
                                   field="speeds") from None
    return out


def daf(peak_to_peak: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """DAF = p2p / p2p at the lowest speed (DESIGN §2.5), dimensionless.

    >>> daf(np.array([2.0, 1.0, 3.0]), np.array([20.0, 10.0, 30.0])).tolist()
    [2.0, 1.0, 3.0]
    """
    ref = peak_to_peak[int(np.argmin(speeds))]
    return peak_to_peak / ref if ref > 0 and math.isfinite(ref) else np.full_like(peak_to_peak,
                                                                                   np.nan)


def local_maxima(values: np.ndarray) -> np.ndarray:
    """Indices of the interior local maxima of ``values`` (plateaus: their middle; NaN ignored).

    >>> local_maxima(np.array([1.0, 3.0, 2.0, 2.0, 5.0, 4.0])).tolist()
    [1, 4]
    """
    x = np.where(np.isfinite(values), values, -np.inf).ravel()
    if x.size < 3:
        return np.empty(0, dtype=np.intp)
    # the rule of scipy.signal.find_peaks without arguments (tested against it), on the runs of
    # equal values: importing scipy.signal costs ~0.4 s of a report's start-up
    change = np.flatnonzero(x[1:] != x[:-1])
    starts = np.concatenate([[0], change + 1])
    ends = np.concatenate([change, [x.size - 1]])
    run = x[starts]
    inner = np.arange(1, run.size - 1)
    top = inner[(run[inner] > run[inner - 1]) & (run[inner] > run[inner + 1])]
    return (starts[top] + ends[top]) // 2


class _MemoSolver:
    """One solver call per distinct speed: ``rows[speed] = (peak_up, peak_down, peak_to_peak)``
    (m), solver messages in ``notes``, ``progress(done, total)`` after every solve."""

    def __init__(self, solve: Callable[..., Any], soil: Any, track: Any, train: Any, *,
                 options: dict[str, Any], progress: Callable[[int, int], None] | None) -> None:
        self.solve, self.args, self.options = solve, (soil, track, train), options
        self.progress = progress
        self.rows: dict[float, tuple[float, float, float]] = {}
        self.notes: list[str] = []
        self.total = 0
        self.last_report: tuple[int, int] | None = None
        self.prepare: Callable[[np.ndarray], None] | None = None
        self.batch: Callable[[np.ndarray], Any] | None = None

    def many(self, speeds: np.ndarray) -> np.ndarray:
        """Peak-to-peak displacements (m) at ``speeds`` (m/s); the speeds not solved yet are
        prepared together first (``prepare``: the moving solver's ray products in one pass) and
        solved together (``batch``: :func:`rail_dyn.solvers.moving.simulate_moving_peaks`, the
        rows, notes and progress reports those of one solve per speed in the same order)."""
        new = np.array(list(dict.fromkeys(s for s in map(float, speeds) if s not in self.rows)))
        if self.prepare is not None and new.size > 1:
            self.prepare(new)
        if self.batch is not None and new.size > 1:
            peaks = self.batch(new)
            for i, s in enumerate(new.tolist()):
                self.rows[s] = (float(peaks.peak_up[i]), float(peaks.peak_down[i]),
                                float(peaks.peak_to_peak[i]))
                self.notes.extend(peaks.warnings[i])
                if self.progress:
                    self.last_report = (len(self.rows), max(self.total, len(self.rows)))
                    self.progress(*self.last_report)
        return np.array([self(float(s)) for s in speeds])

    def __call__(self, speed: float) -> float:
        """Peak-to-peak displacement (m) at ``speed`` (m/s)."""
        speed = float(speed)
        if speed not in self.rows:
            res = self.solve(*self.args, speed, **self.options)
            self.rows[speed] = (res.peak_up, res.peak_down, res.peak_to_peak)
            self.notes.extend(res.warnings)
            if self.progress:
                self.last_report = (len(self.rows), max(self.total, len(self.rows)))
                self.progress(*self.last_report)
        return self.rows[speed][2]


def speed_sweep(soil: Any, track: Any, train: Any, speeds: Sequence[float] | np.ndarray,
                method: str = "moving", *, refine: bool = False,
                refine_tol: float = REFINE_TOL,
                progress: Callable[[int, int], None] | None = None,
                resonance_speed: float | None = None,
                fill_tol: float | None = None,
                **solver_options: Any) -> pd.DataFrame:
    """Peaks and DAF of ``train`` on ``track`` over ``soil`` for every speed in ``speeds`` (m/s).

    Returns a pandas DataFrame with columns speed (m/s), peak_up, peak_down, peak_to_peak (m),
    daf (–) and refined (bool: a speed added by the refinement), sorted by speed.
    ``solver_options`` go to the solver unchanged (coupling, f_max, soil_table, grid overrides…).

    ``refine``: bracket every interior local DAF maximum by its neighbours on ``speeds`` (plus,
    for the moving solver on a layered soil, the resonance seeds of the module docstring) and
    narrow it to ``refine_tol`` (m/s, default 1 km/h) by Brent's bounded search;
    ``frame.attrs["maxima"]`` lists the refined maxima as (speed m/s, daf), highest first (empty
    without ``refine``). A grid maximum at the first or last speed is probed at the middle of its
    end interval (one solve); if the probe is higher it brackets a peak, which is refined. Else
    the maximum stays at the end speed and cannot be bracketed: it is not in ``maxima`` and
    ``attrs["warnings"]`` says so.

    ``resonance_speed`` (m/s): the track–soil resonance speed of the seeds when the caller has
    already computed it (:func:`rail_dyn.critical_speed` does, for its estimate), so that it is
    not found twice; None (default): :func:`rail_dyn.solvers.moving.resonance_speed` over the
    sweep's range. NaN: no seeds.

    ``fill_tol`` (–, with ``refine``; None: every given speed is solved): solve the given speeds
    adaptively — every :data:`FILL_COARSE`-th speed (and the last) first, then the midpoint of an
    interval of given speeds only where the curve there is not a straight line within
    ``fill_tol`` × its maximum (the chord's error estimated from the second divided differences
    of the solved neighbours, max|p''|·Δ²/8) or where a local maximum or minimum of the solved
    points touches the interval; each solved midpoint's halves are tested again, down to the
    given grid. Every local maximum is thus bracketed by given-grid neighbours, as without
    ``fill_tol``; skipped speeds (not rows of the table) lie where the curve is straight to
    about ``fill_tol`` (an estimate, not a bound: 0.31 % measured with ``fill_tol=1e-3``). The
    dashboard's critical speed for Ledsgaard: 176 → 116 solves with ``fill_tol=1e-3``, the
    same refined maxima (tests/test_sweeps_fill.py).

    ``progress(done, total)`` is called after each solve (``total`` grows by the refinement's
    estimate once the grid is done). Messages of the solver (supersonic speed, coarse grid) are
    collected in ``frame.attrs["warnings"]``; the reference speed of the DAF is
    ``frame.attrs["daf_reference_speed"]``; ``attrs["n_solves"]`` counts the solver runs.
    """
    import pandas as pd

    v = np.unique(check_speeds(speeds))  # sorted; a speed given twice is solved once
    if not (isinstance(refine_tol, int | float) and math.isfinite(refine_tol)
            and refine_tol > 0):
        raise SolverInputError(f"must be a finite speed > 0 in m/s, got {refine_tol!r}",
                               field="refine_tol")
    solver_for(method)  # an unknown method fails here, before any solve
    # through rd.simulate, so that solver options such as soil_model= are honoured
    run = _MemoSolver(partial(simulate, method=method), soil, track, train,
                      options=solver_options, progress=progress)
    run.total = v.size
    if progress:
        progress(0, v.size)
    maxima: list[tuple[float, float]] = []
    with _warnings.catch_warnings():
        # collected in attrs instead of one warning per speed
        _warnings.simplefilter("ignore", UserWarning)
        run(float(v[0]))  # the solver checks its inputs (and builds the soil table) first
        run.prepare = _ray_preparer(soil, track, method, solver_options)
        run.batch = _batch_solver(soil, track, train, method, solver_options)
        # the speeds near the track-soil resonance join the grid (no solve to find them)
        seeds = (_resonance_seeds(soil, track, method, v, solver_options, resonance_speed)
                 if refine and v.size >= 3 else np.empty(0))
        run.total += seeds.size
        if refine and fill_tol is not None and v.size >= 3:
            grid = _fill_grid(run, v, seeds, _check_fill_tol(fill_tol))
        else:
            grid = np.union1d(v, seeds)
        p2p = run.many(grid)
        if refine and v.size >= 3:
            peaks = local_maxima(p2p)
            # the zoom, golden-section steps to narrow its bracket to refine_tol, plus Brent's
            # setup (an estimate for progress)
            widest = max((grid[i + 1] - grid[i - 1] for i in peaks), default=0.0)
            zoom = widest > (ZOOM_POINTS + 1) * 2 * refine_tol
            last = widest * (2 / (ZOOM_POINTS + 1) if zoom else 1.0)
            per_peak = (ZOOM_POINTS * zoom
                        + math.ceil(math.log(max(last / refine_tol, 1.0)) / math.log(1.618)) + 3)
            run.total += per_peak * len(peaks)
            maxima.extend(_refine_brackets(run, [(float(grid[i - 1]), float(grid[i]),
                                                  float(grid[i + 1])) for i in peaks],
                                           tol=refine_tol))
            maxima = list(dict(maxima).items())     # a speed found from two brackets: once
            g = int(np.nanargmax(np.where(np.isfinite(p2p), p2p, -np.inf)))
            if g in (0, grid.size - 1):
                # a grid maximum at an end may hide a peak inside the end interval (a rise to
                # the last speed says nothing about the interval itself): one probe at its
                # midpoint; if that is higher than the end, it brackets the peak
                a, c = (float(grid[0]), float(grid[1])) if g == 0 else (float(grid[-2]),
                                                                        float(grid[-1]))
                mid = 0.5 * (a + c)
                if run(mid) > p2p[g]:
                    maxima.extend(_refine_bracket(run, a, mid, c, tol=refine_tol))
                    g = -1
            if g in (0, grid.size - 1):
                end = "first" if g == 0 else "last"
                run.notes.append(f"the DAF maximum of the sweep is at its {end} speed"
                                 f" ({ms_to_kmh(grid[g]):.1f} km/h) and cannot be bracketed: "
                                 "extend the speed range")
    rows, notes = run.rows, run.notes
    speed = np.array(sorted(rows))
    table = np.array([rows[s] for s in speed]).reshape(-1, 3)
    d = daf(table[:, 2], speed)
    ref = table[0, 2] if table[0, 2] > 0 else math.nan
    frame = pd.DataFrame({"speed": speed, "peak_up": table[:, 0], "peak_down": table[:, 1],
                          "peak_to_peak": table[:, 2], "daf": d,
                          "refined": ~np.isin(speed, v)})
    frame.attrs["maxima"] = sorted(((float(s), float(p / ref)) for s, p in maxima),
                                   key=lambda m: -m[1])
    frame.attrs["warnings"] = tuple(dict.fromkeys(notes))
    frame.attrs["daf_reference_speed"] = float(speed[0])
    frame.attrs["method"] = method
    frame.attrs["n_solves"] = len(rows)
    frame.attrs["refine_tol"] = float(refine_tol) if refine else None
    if progress and run.last_report != (len(rows), len(rows)):
        progress(len(rows), len(rows))
    return frame


def _check_fill_tol(fill_tol: Any) -> float:
    """``fill_tol`` as a float in (0, 1) (SolverInputError 'fill_tol')."""
    if not (isinstance(fill_tol, int | float) and not isinstance(fill_tol, bool)
            and math.isfinite(fill_tol) and 0 < fill_tol < 1):
        raise SolverInputError(f"must be a number in (0, 1), got {fill_tol!r}", field="fill_tol")
    return float(fill_tol)


def _fill_grid(run: _MemoSolver, v: np.ndarray, seeds: np.ndarray, tol: float) -> np.ndarray:
    """The speeds of ``v`` (sorted, m/s) worth solving, with ``seeds``: every FILL_COARSE-th and
    the last first, then level by level the midpoint (in ``v``) of each interval that
    :func:`_needs_midpoint` flags; returns every solved speed (sorted), seeds included. Each
    level's new speeds are solved together (``run.many``: one ray-product pass)."""
    n = v.size
    idx = sorted(set(range(0, n, FILL_COARSE)) | {n - 1})
    solved = {float(v[i]) for i in idx} | {float(s) for s in seeds}
    active = [(a, b) for a, b in zip(idx[:-1], idx[1:], strict=True) if b - a >= 2]
    while active:
        xs = np.array(sorted(solved))
        ys = run.many(xs)
        scale = float(np.max(np.abs(ys[np.isfinite(ys)]), initial=0.0))
        nxt = []
        for a, b in active:
            if _needs_midpoint(xs, ys, float(v[a]), float(v[b]), tol * scale):
                m = (a + b) // 2
                solved.add(float(v[m]))
                nxt += [(i, j) for i, j in ((a, m), (m, b)) if j - i >= 2]
        active = nxt
    out = np.array(sorted(solved))
    run.many(out)
    return out


def _needs_midpoint(xs: np.ndarray, ys: np.ndarray, a: float, c: float, tol: float) -> bool:
    """True when the solved curve (``xs`` m/s, ``ys``) on [a, c] (both in ``xs``) may differ
    from its chord by more than ``tol`` (units of ``ys``): a non-finite value, a local extremum
    of the solved points at a, c or between them (a peak or trough nearby), or the chord error
    max|y''|·(c − a)²/8 with y'' the second divided differences of the solved points from one
    before a to one after c."""
    i, j = int(np.searchsorted(xs, a)), int(np.searchsorted(xs, c))
    lo, hi = max(i - 1, 0), min(j + 1, xs.size - 1)
    x, y = xs[lo:hi + 1], ys[lo:hi + 1]
    if not np.all(np.isfinite(y)) or x.size < 3:
        return True
    dy = np.diff(y) / np.diff(x)
    turn = dy[1:] * dy[:-1] <= 0  # at x[1:-1]: a maximum, minimum or plateau
    if turn.any():
        return True
    curv = 2.0 * np.diff(dy) / (x[2:] - x[:-2])
    return float(np.max(np.abs(curv))) * (c - a) ** 2 / 8.0 > tol


def _ray_preparer(soil: Any, track: Any, method: str,
                  options: dict[str, Any]) -> Callable[[np.ndarray], None] | None:
    """For a moving-solver sweep over a layered soil: a function that computes the soil table's
    ray products of many speeds in one pass (:func:`rail_dyn.soil.green.ray_values_batch`);
    None otherwise."""
    from .soil.layers import SoilProfile

    if (method != "moving" or not isinstance(soil, SoilProfile)
            or options.get("soil_model") is not None or not hasattr(track, "bell_sigma")):
        return None
    from .soil.green import ray_values_batch

    # the longitudinal terms only for a track with an axial degree of freedom on the soil
    names = ("zz", "rr", "tt", "rz") if getattr(track, "soil_directions", 1) == 2 else ("zz",)

    def prepare(speeds: np.ndarray) -> None:
        ray_values_batch(soil, speeds, options.get("coupling", "bell"), track.bell_sigma,
                         options.get("soil_table", "full"), names)

    return prepare


def _batch_solver(soil: Any, track: Any, train: Any, method: str,
                  options: dict[str, Any]) -> Callable[[np.ndarray], Any] | None:
    """For a moving-solver sweep: the batched solve of many speeds,
    :func:`rail_dyn.solvers.moving.simulate_moving_peaks` with the sweep's options (the same
    peaks as one ``simulate`` per speed); None otherwise (the finite solver, a strain-compatible
    ``soil_model``, which solves another soil per speed)."""
    if method != "moving" or options.get("soil_model") is not None:
        return None
    from .solvers.moving import simulate_moving_peaks

    opts = {k: val for k, val in options.items() if k != "soil_model"}
    return partial(simulate_moving_peaks, soil, track, train, **opts)


def _resonance_seeds(soil: Any, track: Any, method: str, v: np.ndarray,
                     options: dict[str, Any], known: float | None = None) -> np.ndarray:
    """The SEED_STEPS multiples of the track–soil resonance speed inside (v[0], v[-1]) (m/s)
    for a moving-solver sweep over a layered soil; empty otherwise (a Winkler bed's single broad
    peak is resolved by the grid; a strain-compatible ``soil_model`` solves another soil).
    ``known``: that speed as the caller computed it (m/s), else found over (v[0], v[-1])."""
    from .soil.layers import SoilProfile

    if (method != "moving" or not isinstance(soil, SoilProfile)
            or options.get("soil_model") is not None):
        return np.empty(0)
    if known is None:
        from .solvers.moving import resonance_speed

        c = resonance_speed(soil, track, float(v[0]), float(v[-1]),
                            coupling=options.get("coupling", "bell"),
                            soil_table=options.get("soil_table", "full"))
    else:
        c = float(known)
    if not math.isfinite(c):
        return np.empty(0)
    seeds = c * np.asarray(SEED_STEPS)
    seeds = seeds[(seeds > v[0]) & (seeds < v[-1])]
    return seeds[~np.isin(seeds, v)]


def _refine_bracket(run: _MemoSolver, a: float, b: float, c: float, *,
                    tol: float) -> list[tuple[float, float]]:
    """Every maximum (speed m/s, peak-to-peak m) in [a, c], given that b is a grid maximum there:
    :func:`_refine_brackets` of this one bracket."""
    return _refine_brackets(run, [(a, b, c)], tol=tol)


def _refine_brackets(run: _MemoSolver, brackets: Sequence[tuple[float, float, float]], *,
                     tol: float) -> list[tuple[float, float]]:
    """Every maximum (speed m/s, peak-to-peak m) in each bracket [a, c], given that b is a grid
    maximum there; the brackets are searched side by side (:func:`_in_lockstep`: each search's
    next speeds solved together, one batched solve per step), each exactly as on its own.

    Zoom first: a bracket wider than (ZOOM_POINTS + 1)·2·tol is sampled once on ZOOM_POINTS
    equally spaced interior speeds and each local maximum of that finer grid becomes a bracket
    of its own — two peaks closer than the coarse grid step share one coarse bracket,
    and a search that follows one of them may miss the higher (Ledsgaard under the X2000:
    173.5 and 176.0 km/h, DAF 6.864 and 6.881). Then Brent's method (golden section +
    parabolic interpolation) on each bracket, started at its best point b when b is strictly
    above a and c (``minimize_scalar(method="brent", bracket=(a, b, c))``, final bracket ≤
    2/3·tol + 4e-11), else (a plateau) bounded on [a, c]; the bounded search stops when
    |x − midpoint| ≤ 2·tol₁ − (bracket)/2 with tol₁ = √ε·|x| + xatol/3 (SciPy's
    ``fminbound``), i.e. a final bracket ≤ 4·tol₁; ``xatol = tol/2`` keeps it ≤ 2/3·tol +
    4√ε·|x| < tol. Per bracket the best speed ever solved in it is returned, so a bracket
    holding two peaks never returns less than its grid maximum.
    """
    wide = [(a, b, c) for a, b, c in brackets if (c - a) > (ZOOM_POINTS + 1) * 2 * tol]
    zoom = {br: np.unique(np.append(np.linspace(br[0], br[2], ZOOM_POINTS + 2), br[1]))
            for br in wide}
    if zoom:  # every wide bracket's zoom in one batched solve
        run.many(np.concatenate(list(zoom.values())))
    todo: list[tuple[float, float, float]] = []
    for br in brackets:
        sub = [br]
        if br in zoom:
            xs = zoom[br]
            peaks = local_maxima(run.many(xs))
            if peaks.size:
                sub = [(float(xs[i - 1]), float(xs[i]), float(xs[i + 1])) for i in peaks]
        todo.extend(sub)

    def search(a: float, b: float, c: float) -> Callable[[Callable[[float], float]], Any]:
        if run(b) > max(run(a), run(c)):  # (memoised: no solve) a strict bracket
            # Brent from the bracket's best point b (SciPy's Brent.optimize starts at xb inside
            # [xa, xc]; the three values are memoised), not from a golden-section point of
            # [a, c] as the bounded search: 46.8 → 43.2 solves per case of the bench study,
            # maxima within 4e-5 of the bounded search's. It stops when
            # |x − midpoint| ≤ 2·tol₁ − (bracket)/2, tol₁ = xtol·|x| + 1e-11, i.e. a final
            # bracket ≤ 4·tol₁ ≤ tol·2/3 + 4e-11 with xtol = tol/(6c) (x ≤ c): the bounded
            # search's bound below
            return lambda p2p: minimize_scalar(lambda s: -p2p(s), bracket=(a, b, c),
                                               method="brent",
                                               options={"xtol": tol / (6 * c), "maxiter": 200})
        # a plateau: no strict bracket for the three-point start
        return lambda p2p: minimize_scalar(lambda s: -p2p(s), bounds=(a, c), method="bounded",
                                           options={"xatol": 0.5 * tol, "maxiter": 200})

    _in_lockstep(run, [search(*br) for br in todo])
    found: list[tuple[float, float]] = []
    for a, b, c in todo:
        inside = [(s, r[2]) for s, r in run.rows.items() if a <= s <= c and math.isfinite(r[2])]
        found.append(max(inside, key=lambda sp: sp[1], default=(b, run(b))))
    return found


class _Aborted(Exception):
    """Ends a lockstep search whose sibling or batched solve failed."""


def _in_lockstep(run: _MemoSolver, searches: Sequence[Callable[[Callable[[float], float]],
                                                               Any]]) -> None:
    """Run the sequential ``searches`` (each a function of the objective p2p(speed)) side by side:
    each in its own thread, its objective blocking until every live search has asked for its
    next speed (or finished); those speeds are then solved in one batched ``run.many`` (a
    memoised speed is answered at once). Each search sees exactly the values it would see alone,
    so it takes the same steps; only the solves are grouped. Why threads: SciPy's scalar
    minimisers call their objective and offer no ask/tell interface; a thread per search keeps
    them unchanged. ``run`` is solved only while every live search waits on its own event (one
    wake-up per search and step), so it is never used concurrently. An error in a solve or a
    search ends every search and is raised here."""
    if len(searches) <= 1:
        for go in searches:
            go(run)
        return
    import threading

    lock = threading.Lock()
    asked: dict[int, float] = {}
    answers: dict[int, float] = {}
    wake = [threading.Event() for _ in searches]   # a search's speed is solved (or abort)
    ready = threading.Event()                      # every live search has asked or ended
    live = set(range(len(searches)))
    failure: list[BaseException] = []

    def objective(i: int) -> Callable[[float], float]:
        def p2p(speed: float) -> float:
            speed = float(speed)
            if speed in run.rows:
                return run.rows[speed][2]
            with lock:
                asked[i] = speed
                if len(asked) == len(live):
                    ready.set()
            wake[i].wait()
            wake[i].clear()
            if failure:
                raise _Aborted
            return answers.pop(i)
        return p2p

    def worker(i: int) -> None:
        try:
            searches[i](objective(i))
        except _Aborted:
            pass
        except BaseException as err:  # noqa: BLE001 - raised again in the calling thread
            with lock:
                failure.append(err)
        finally:
            with lock:
                live.discard(i)
                if len(asked) == len(live):
                    ready.set()

    threads = [threading.Thread(target=worker, args=(i,), daemon=True,
                                name=f"rail_dyn-refine-{i}") for i in range(len(searches))]
    for t in threads:
        t.start()
    try:
        while True:
            ready.wait()
            ready.clear()
            with lock:  # every live search waits on its event: run is ours
                if failure or not live:
                    break
                step = dict(asked)
                asked.clear()
            try:
                run.many(np.array(list(step.values())))
            except BaseException as err:  # noqa: BLE001 - raised below, after the threads end
                failure.append(err)
                break
            for i, speed in step.items():
                answers[i] = run.rows[speed][2]
                wake[i].set()
    finally:
        if failure:
            for event in wake:
                event.set()
        for t in threads:
            t.join()
    if failure:
        raise failure[0]
