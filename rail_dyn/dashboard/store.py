"""One snapshot, one result: the dashboard's data store (Panel's DataStore / View pattern).

- :class:`Inputs` — an immutable, validated snapshot of every engine input (SI units) with a
  short content hash, :attr:`Inputs.fingerprint`. It is the only thing a computation receives.
- :class:`Computation` — produces *every* derived quantity of one snapshot (moving result,
  critical-speed estimates, the DAF sweep, the dispersion-diagram data, the finite result when
  asked) as one :class:`CaseResult`.
- :class:`DataStore` — a ``param.Parameterized`` that turns the input model's snapshots into
  computations on a worker thread. ``result`` holds the latest **complete** result; a newer
  snapshot supersedes older work as a whole (the older result is discarded, never one pane of
  it), so every view renders data of exactly one snapshot and can show its fingerprint.

No Panel import: the store is unit-tested without a server (tests/dashboard/test_store.py).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
import param

from ..soil.layers import SoilProfile
from ..units import ms_to_kmh
from .heap import HEAP

if TYPE_CHECKING:  # annotations only: compute imports this module
    from ..dispersion import CriticalSpeed
    from ..results import Result
    from .compute import DispersionData

log = logging.getLogger("rail_dyn.dashboard")

FINGERPRINT_LENGTH = 10
"""Hex digits of :attr:`Inputs.fingerprint` (40 bits: no collision among a session's inputs)."""


def _canonical(obj: Any) -> str:
    """A text form of ``obj`` that is equal exactly when the values are: dataclasses by their
    fields, floats by ``repr`` (round-trips the double), arrays by their bytes."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        inner = ",".join(f"{f.name}={_canonical(getattr(obj, f.name))}"
                         for f in dataclasses.fields(obj))
        return f"{type(obj).__name__}({inner})"
    if isinstance(obj, tuple | list):
        return "(" + ",".join(_canonical(v) for v in obj) + ")"
    if isinstance(obj, dict):
        return "{" + ",".join(f"{_canonical(k)}:{_canonical(v)}"
                              for k, v in sorted(obj.items(), key=lambda kv: repr(kv[0]))) + "}"
    if isinstance(obj, np.ndarray):
        return f"array{obj.shape}{obj.dtype.str}:{hashlib.blake2b(obj.tobytes()).hexdigest()}"
    if isinstance(obj, float | np.floating):
        return repr(float(obj))
    return repr(obj)


@dataclass(frozen=True)
class Inputs:
    """A validated snapshot of every engine input (all SI; speed in m/s).

    ``soil`` is a :class:`~rail_dyn.soil.layers.SoilProfile` or a
    :class:`~rail_dyn.soil.winkler.WinklerFoundation`; ``track`` one of the track dataclasses;
    ``train`` a :class:`~rail_dyn.trains.Train`; ``method`` the solver the live plots show
    ('moving', or 'finite' on demand); ``f_max`` (Hz) and ``coupling`` go to the solver;
    ``observation_x`` (m) is the finite solver's observation point; ``soil_model`` (None =
    linear) is passed to the solver unchanged (the equivalent-linear hook of issue 13)."""

    soil: Any
    track: Any
    train: Any
    speed: float
    method: str = "moving"
    f_max: float = 30.0
    observation_x: float = 218.0
    coupling: str = "bell"
    soil_model: Any = None

    @functools.cached_property
    def fingerprint(self) -> str:
        """Short hex digest of the whole content (10 hex digits, blake2b; computed once per
        snapshot: every pane's freshness check asks for it)."""
        text = _canonical(self)
        return hashlib.blake2b(text.encode(), digest_size=8).hexdigest()[:FINGERPRINT_LENGTH]

    def case_key(self) -> tuple:
        """Everything but the speed, the displayed method and the observation point: the key of
        the products a speed change does not alter (sweep, critical speeds, dispersion map)."""
        return (self.soil, self.track, self.train, self.coupling, float(self.f_max),
                self.soil_model)

    def solver_options(self) -> dict[str, Any]:
        """Keyword options for ``rd.simulate`` / ``rd.speed_sweep`` (soil_model only when set,
        so the linear default needs nothing from the solver)."""
        opts: dict[str, Any] = {"coupling": self.coupling, "f_max": float(self.f_max)}
        if self.soil_model is not None:
            opts["soil_model"] = self.soil_model
        return opts

    def with_speed(self, speed: float) -> Inputs:
        """The same snapshot at another speed (m/s)."""
        return dataclasses.replace(self, speed=float(speed))


CRITICAL_NAMES = {"sweep": "DAF maximum of the refined sweep",
                  "track_soil_dispersion": "track–soil dispersion curve",
                  "soil_rayleigh_min": "soil fundamental mode, minimum phase velocity"}
"""Names of the three critical-speed estimates of ``rd.critical_speed`` (attribute → label)."""

DEFAULT_DESIGN_MARGIN = 0.7
"""Line speed ≤ 0.7 × critical speed: a common rule of thumb (e.g. Madshus & Kaynia 2000 keep
well below the critical speed; the Swedish practice the thesis cites uses about 70 %)."""


@dataclass(frozen=True)
class Verdict:
    """The headline answer: this site's critical speed and how close the line speed is to it.

    ``critical_speed`` (m/s) is the governing estimate: the DAF maximum of a speed sweep refined
    around its maxima (``rd.critical_speed(...).sweep``); ``critical_daf`` its DAF; ``estimates``
    maps the names of :data:`CRITICAL_NAMES` to the three estimates (m/s, NaN when not defined);
    ``line_speed`` (m/s) the current speed."""

    critical_speed: float
    critical_daf: float
    estimates: dict[str, float]
    line_speed: float

    @property
    def ratio(self) -> float:
        """Line speed as a fraction of the governing critical speed (–)."""
        return self.line_speed / self.critical_speed if self.critical_speed > 0 else math.nan

    @property
    def estimate_range(self) -> tuple[float, float]:
        """Lowest and highest of the finite estimates (m/s)."""
        vals = [v for v in self.estimates.values() if math.isfinite(v)]
        return (min(vals), max(vals)) if vals else (math.nan, math.nan)

    def allowed_speed(self, margin: float) -> float:
        """Highest line speed (m/s) that keeps ``line speed ≤ margin × critical speed``."""
        return margin * self.critical_speed

    def respects(self, margin: float) -> bool:
        """True when the line speed respects the design margin."""
        return self.line_speed <= self.allowed_speed(margin) * (1 + 1e-12)

    def as_dict(self, margin: float) -> dict[str, Any]:
        """JSON-friendly numbers (SI and km/h) for the page's data attribute and tests."""
        lo, hi = self.estimate_range
        return {"critical_speed": self.critical_speed,
                "critical_kmh": float(ms_to_kmh(self.critical_speed)),
                "critical_daf": self.critical_daf, "ratio": self.ratio,
                "range_kmh": [float(ms_to_kmh(lo)), float(ms_to_kmh(hi))],
                "estimates_kmh": {k: float(ms_to_kmh(v)) for k, v in self.estimates.items()},
                "line_speed": self.line_speed, "margin": margin,
                "allowed_kmh": float(ms_to_kmh(self.allowed_speed(margin))),
                "respects": self.respects(margin)}


@dataclass(frozen=True)
class CaseResult:
    """Every derived quantity of one :class:`Inputs` snapshot.

    ``moving``: the moving-solver :class:`~rail_dyn.results.Result` at ``inputs.speed``;
    ``sweep``: the ``rd.speed_sweep`` table of the DAF curve (speed m/s, peak_up, peak_down,
    peak_to_peak m, daf –); ``critical``: ``rd.critical_speed`` (None when it finds no
    resonance); ``dispersion``: data of the dispersion diagram (None for a Winkler bed);
    ``finite``: the finite-solver result when it was asked for this snapshot; ``coarse``: True
    for a result from the coarse soil table (``Computation(soil_table="coarse")``; the store no
    longer asks for one: the full table is as quick now); ``seconds``: wall time."""

    inputs: Inputs
    moving: Result
    sweep: pd.DataFrame
    critical: CriticalSpeed | None
    dispersion: DispersionData | None
    finite: Result | None = None
    coarse: bool = False
    seconds: float = math.nan
    notes: tuple[str, ...] = ()
    fingerprint: str = field(default="", compare=False)
    pending: tuple[str, ...] = ()
    """Products of the snapshot not computed yet (:data:`PENDING_PRODUCTS`): the quick first
    result of a new case has the moving result, the critical-speed estimates and their refined
    sweep (the DAF curve), while its dispersion map (or strain-compatible sweep) is still being
    computed; views whose pane needs a pending product leave that pane "updating…" (with its
    older data) until the complete result."""
    timings: dict = field(default_factory=dict, compare=False)
    """Wall seconds of the products (``table``: the moving result, which builds the soil table
    when it is new; ``sweep``, ``critical``, ``dispersion``)."""
    soil_model_sweep: pd.DataFrame | None = None
    """With ``inputs.soil_model``: its strain-compatible sweep beside the linear ``sweep``
    (``rail_dyn.soil.equivalent_linear.strain_compatible_sweep``, :data:`SOIL_MODEL_SPEEDS`
    speeds over the sweep's range); None for a linear soil and the coarse first result."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "fingerprint", self.inputs.fingerprint)

    @property
    def shown(self) -> Result:
        """The result the live plots show: the finite one when the finite solver is selected
        and was run for this snapshot, otherwise the moving one."""
        if self.inputs.method == "finite" and self.finite is not None:
            return self.finite
        return self.moving

    @property
    def daf(self) -> float:
        """DAF at the current speed: moving peak-to-peak over that of the sweep's lowest
        (quasi-static) speed (DESIGN §2.5)."""
        ref = float(self.sweep["peak_to_peak"].iloc[int(np.argmin(self.sweep["speed"]))])
        return self.moving.peak_to_peak / ref if ref > 0 else math.nan

    @property
    def verdict(self) -> Verdict | None:
        """The headline verdict (None without a critical-speed estimate)."""
        if self.critical is None:
            return None
        est = {label: float(getattr(self.critical, name)) for name, label in
               CRITICAL_NAMES.items()}
        return Verdict(float(self.critical.sweep), float(self.critical.sweep_daf), est,
                       float(self.inputs.speed))

    @property
    def c_min(self) -> float:
        """Minimum phase velocity of the soil's fundamental mode (m/s; NaN without one)."""
        if self.critical is None:
            return math.nan
        return float(self.critical.soil_rayleigh_min)


PENDING_PRODUCTS = ("dispersion", "soil_model")
"""What the quick first result of a new case can lack (see :attr:`CaseResult.pending`): the
dispersion map, and with a soil model its strain-compatible sweep. ``"critical"`` is never
pending: the DAF curve is the critical speed's own sweep, so both come together."""

SOIL_MODEL_SPEEDS = 16
"""Speeds of the strain-compatible sweep (each one an iteration of a few linear solutions)."""


class Superseded(Exception):
    """Raised inside a computation when a newer snapshot has replaced its inputs."""


class Computation:
    """Every derived quantity of one snapshot → :class:`CaseResult`.

    ``finite=True`` also runs the finite solver (minutes; ``progress(done, total)`` reports its
    frequency blocks); ``cancelled()`` is polled between steps and inside the finite run, and
    raises :class:`Superseded` once true; ``soil_table="coarse"`` asks the solver for the quick
    coarse soil table (progressive soil, issue 10)."""

    def __init__(self, inputs: Inputs, *, finite: bool = False,
                 cancelled: Callable[[], bool] | None = None,
                 progress: Callable[[int, int], None] | None = None,
                 soil_table: str | None = None) -> None:
        self.inputs = inputs
        self.finite = finite
        self.cancelled = cancelled or (lambda: False)
        self.progress = progress
        self.soil_table = soil_table
        self.timings: dict[str, float] = {}

    def _timed(self, name: str, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        out = fn()
        self.timings[name] = time.perf_counter() - t0
        return out

    def _check(self) -> None:
        if self.cancelled():
            raise Superseded(self.inputs.fingerprint)

    def run(self, partial: Callable[[CaseResult], None] | None = None) -> CaseResult:
        """Compute moving result, critical speeds, DAF sweep, dispersion data (and finite).

        The DAF curve is ``rd.critical_speed``'s own refined sweep (``sweep_table``): one sweep
        per case, never a second one on another grid. ``partial(result)``, when given, is
        called once the critical speed (with that sweep) is known while the dispersion map
        (or the strain-compatible sweep) is still being computed: the quick first result of a
        new case, its missing products named in :attr:`CaseResult.pending`. It is not called
        when nothing is missing by then (the map is computed beside the critical speed and is
        usually done first): the complete result follows at once."""
        from . import compute

        t0 = time.perf_counter()
        inputs = self.inputs
        extra = {} if self.soil_table is None else {"soil_table": self.soil_table}
        self._check()
        moving = self._timed("table", lambda: compute.run_case(inputs, method="moving",
                                                               **extra))
        self._check()
        # the dispersion map needs no moving solution: computed on another worker while the
        # critical speed is (both are soil-kernel work; cached, so a superseded map is kept)
        disp_future = compute.SIDE_EXECUTOR.submit(self._timed, "dispersion",
                                                   lambda: compute.dispersion(inputs))
        critical = self._timed("critical", lambda: compute.critical(inputs, **extra))
        self._check()
        sweep = compute.sweep(inputs, critical, **extra)
        self._check()
        with_soil_model = inputs.soil_model is not None and self.soil_table != "coarse"
        if partial is not None:
            missing = tuple(name for name, todo in (("dispersion", not disp_future.done()),
                                                    ("soil_model", with_soil_model)) if todo)
            if missing:
                disp_now = None if "dispersion" in missing else disp_future.result()
                notes = tuple(dict.fromkeys((*moving.warnings,
                                             *sweep.attrs.get("warnings", ()))))
                partial(CaseResult(inputs, moving, sweep, critical, disp_now,
                                   seconds=time.perf_counter() - t0, notes=notes,
                                   pending=missing, timings=dict(self.timings)))
        disp = disp_future.result()
        soil_model_sweep = None
        if with_soil_model:
            from ..soil.equivalent_linear import strain_compatible_sweep

            self._check()
            speeds = np.linspace(sweep["speed"].min(), sweep["speed"].max(), SOIL_MODEL_SPEEDS)
            soil_model_sweep = compute.cached(
                ("dashboard.soil_model_sweep", inputs.case_key(), SOIL_MODEL_SPEEDS),
                lambda: strain_compatible_sweep(inputs.soil, inputs.track, inputs.train, speeds,
                                                inputs.soil_model, check=self._check,
                                                coupling=inputs.coupling, f_max=inputs.f_max))
        finite = None
        if self.finite:
            def progress(done: int, total: int) -> None:
                self._check()  # a newer snapshot or Cancel stops the finite run here
                if self.progress is not None:
                    self.progress(done, total)

            finite = compute.run_case(inputs, method="finite", progress=progress)
        self._check()
        notes = tuple(dict.fromkeys((*moving.warnings, *sweep.attrs.get("warnings", ()),
                                     *(finite.warnings if finite is not None else ()))))
        return CaseResult(inputs, moving, sweep, critical, disp, finite,
                          coarse=self.soil_table == "coarse",
                          seconds=time.perf_counter() - t0, notes=notes,
                          soil_model_sweep=soil_model_sweep, timings=dict(self.timings))


def run_now(fn: Callable[[], None]) -> None:
    """The dispatcher without a server: run ``fn`` at once, on the calling thread."""
    fn()


class DataStore(param.Parameterized):
    """The session's data: input model → snapshots → the latest complete result.

    ``state`` is the input model (:class:`~rail_dyn.dashboard.state.DashboardState`); each new
    valid snapshot of it is submitted. ``inputs`` is the latest submitted snapshot, ``result``
    the latest complete :class:`CaseResult`; while ``result.fingerprint != inputs.fingerprint``
    the views mark their panes "updating…". ``design_margin`` is the user's fraction of the
    critical speed for the verdict (a view setting: changing it recomputes nothing).

    **One session thread.** ``param`` objects are not thread-safe (a ``param.update`` racing
    another on the same object can lose its events or leave the object's watcher batching
    switched on, so its watchers never fire again). So the store changes its public parameters
    — and with them every view — only through ``dispatch(fn)``, which runs ``fn`` on the
    session's thread: served, the Bokeh document's event loop (``create_app`` passes
    :func:`rail_dyn.dashboard.views.base.session_dispatcher`); without a server, at once
    (:func:`run_now`). The worker thread only computes; what it publishes is checked against
    the latest submission again on the session thread, so a result queued for publication is
    dropped if a newer snapshot arrived meanwhile."""

    state = param.Parameter(default=None, doc="The input model (DashboardState).")
    inputs = param.ClassSelector(class_=Inputs, default=None, allow_None=True,
                                 doc="The latest submitted snapshot.")
    result = param.ClassSelector(class_=CaseResult, default=None, allow_None=True,
                                 doc="The latest complete result.")
    busy = param.Boolean(default=False, doc="A computation is running or queued.")
    finite_running = param.Boolean(default=False, doc="The finite solver is running.")
    progress = param.Number(default=0.0, bounds=(0.0, 1.0),
                            doc="Fraction done of the running finite solve.")
    progress_text = param.String(default="", doc="Percentage and time estimate of the run.")
    error = param.String(default="", doc="Message of the last failed computation ('' if none).")
    design_margin = param.Number(default=DEFAULT_DESIGN_MARGIN, bounds=(0.05, 1.0), step=0.05,
                                 label="Design margin (× critical speed)",
                                 doc="Highest allowed line speed as a fraction of the critical "
                                     "speed; 0.7 is a common rule of thumb.")
    updates = param.Integer(default=0, doc="Complete results published so far.")

    def __init__(self, state: Any = None, *, executor: Any = None, autostart: bool = True,
                 dispatch: Callable[[Callable[[], None]], None] | None = None,
                 defer: Callable[[Callable[[], None]], None] | None = None,
                 **params: Any) -> None:
        from .compute import EXECUTOR
        from .state import DashboardState

        super().__init__(state=state or DashboardState(), **params)
        self._executor = executor or EXECUTOR
        self.dispatch = dispatch or run_now
        """``dispatch(fn)``: run ``fn`` on the session thread (views publishing from workers)."""
        self.defer = defer or run_now
        """``defer(fn)``: run ``fn`` on the session thread after the event being handled
        (served: the next turn of its event loop; see :meth:`soon`)."""
        self._soon: dict[Callable[[], None], None] = {}
        self._lock = threading.RLock()
        self._token = 0
        self._job: tuple[Inputs, bool] | None = None
        self._pending: CaseResult | None = None   # complete, queued for publication
        self._running = False
        self._closed = False
        self.last_seconds = math.nan
        self.first_seconds = math.nan
        """Seconds from the submission to the quick first result (NaN: none was needed)."""
        self.served_seconds = math.nan
        """Seconds from the submission until the views had rendered the complete result."""
        self.table_ready_seconds = math.nan
        """Seconds from the submission until the moving result (which builds the soil table of
        a new soil) was computed: "the soil table is ready" (the benchmark's reference)."""
        self.computed_seconds = math.nan
        """Seconds from the submission until the complete result was computed (queued for
        publication); ``served_seconds`` minus this is the publication (queue and views)."""
        self.worker_seconds = math.nan
        """Seconds from the submission until a worker thread started computing it."""
        self.publication_seconds = math.nan
        """Seconds from the submission until its complete result's publication started on the
        session thread (``computed_seconds`` → this: the hop to the session's event loop)."""
        self.submitted_at = math.nan
        self.published_at = math.nan
        self.state.param.watch(self._on_state_inputs, "inputs")
        HEAP.watch(self)  # no idle garbage collection while this store computes
        if autostart and self.state.inputs is not None:
            self.submit(self.state.inputs)

    # ------------------------------------------------------------------ session thread
    def soon(self, fn: Callable[[], None]) -> None:
        """Run ``fn`` (called on the session thread) once after the event being handled, with
        every other ``fn`` asked for meanwhile (an equal one once): the views' "updating…"
        marks of a new submission. Served, the submission's worker has started by then, so
        the marks no longer delay its computation; without a server: at once."""
        first = not self._soon
        self._soon[fn] = None
        if first:
            self.defer(self._run_soon)

    def _run_soon(self) -> None:
        while self._soon:
            fns, self._soon = list(self._soon), {}
            for fn in fns:
                try:
                    fn()
                except Exception:  # one failed mark must not keep the others from the page
                    log.exception("a deferred view update failed")

    def _update(self, token: int | None = None, **values: Any) -> None:
        """Set public parameters on the session thread (``dispatch``); with ``token``, only
        if no newer submission has arrived by the time it runs there."""
        def apply() -> None:
            with self._lock:
                if token is not None and not self._current(token):
                    return
                self.param.update(**values)

        self.dispatch(apply)

    def _publish(self, res: CaseResult, token: int, *, final: bool) -> None:
        """Show ``res`` (on the session thread) unless a newer snapshot superseded it between
        the end of its computation and now; ``final``: the store is idle afterwards."""
        def apply() -> None:
            with self._lock:
                if final and self._pending is res:
                    self._pending = None
                if not self._current(token):
                    return  # superseded while queued: the newer snapshot's result follows
                self.published_at = time.perf_counter()
                if final:
                    self.last_seconds = res.seconds
                    self.publication_seconds = self.published_at - self.submitted_at
                try:
                    # the views render in the result's watchers; only then is the store idle
                    self.param.update(result=res, error="", updates=self.updates + 1,
                                      **({"progress": 1.0 if res.finite is not None else 0.0}
                                         if final else {}))
                    if final:
                        HEAP.note_activity()  # the page is busy with this result now
                        # submission → every view rendered on the server (the page's share
                        # is what the browser benchmark measures beyond this)
                        self.served_seconds = time.perf_counter() - self.submitted_at
                        self.param.update(busy=False, finite_running=False)
                except Exception:  # a view failed to render: say so on the page
                    log.exception("rendering the result %s failed", res.fingerprint)
                    self.param.update(busy=False, finite_running=False,
                                      error="Showing the new result failed; the "
                                            "server log has the details.")

        self.dispatch(apply)

    # ------------------------------------------------------------------ submission
    def _on_state_inputs(self, event: param.parameterized.Event) -> None:
        if event.new is not None:
            self.submit(event.new)

    def submit(self, inputs: Inputs, *, finite: bool = False) -> bool:
        """Ask for the complete result of ``inputs`` (``finite``: with the finite solver).

        Supersedes any older request as a whole. A snapshot equal to the one already wanted
        (same fingerprint, no new finite request) is ignored: one user action that fires several
        events costs one computation. Returns True when a computation was queued."""
        with self._lock:
            if self._closed:
                return False
            fp = inputs.fingerprint
            if not finite and self._job is not None and self._job[0].fingerprint == fp:
                return False  # being computed
            if not finite and self._job is None:
                if self._pending is not None and self._pending.fingerprint == fp:
                    return False  # computed, its publication is queued
                if (self._pending is None and self.result is not None
                        and self.result.fingerprint == fp and not self.result.pending):
                    # on screen already (e.g. back to it after a failed computation)
                    if self.inputs is None or self.inputs.fingerprint != fp:
                        self._update(inputs=inputs, error="")
                    return False
            HEAP.note_activity()
            self._token += 1
            self._pending = None  # a queued publication is now superseded
            self._job = (inputs, finite)
            self.first_seconds = self.table_ready_seconds = self.computed_seconds = math.nan
            self.worker_seconds = self.publication_seconds = math.nan
            start = not self._running
            self._running = True
            self.submitted_at = time.perf_counter()
            self._update(inputs=inputs, busy=True, finite_running=finite, progress=0.0,
                         progress_text="")
        if start:
            self._executor.submit(self._loop)
        return True

    def run_finite(self) -> bool:
        """Run the finite solver for the current snapshot (Cancel: :meth:`cancel`)."""
        if self.inputs is None or self.finite_running:
            return False
        return self.submit(self.inputs, finite=True)

    def cancel(self) -> None:
        """Stop a running finite solve; the moving result of the snapshot stays."""
        with self._lock:
            if self._job is None or not self._job[1]:
                return
            inputs = self._job[0]
            self._token += 1
            self._job = (inputs, False)
            self._update(finite_running=False, progress=0.0, progress_text="cancelled")

    def close(self) -> None:
        """Stop accepting work (session closed); a running computation is discarded."""
        with self._lock:
            self._closed = True
            self._token += 1
            self._job = None
            self._pending = None

    # ------------------------------------------------------------------ worker
    def _current(self, token: int) -> bool:
        with self._lock:
            return token == self._token and not self._closed

    def _loop(self) -> None:
        """Worker: compute the wanted snapshot; if a newer one arrived meanwhile, discard the
        result and start again; otherwise queue it for publication on the session thread
        (:meth:`_publish` checks once more that nothing newer arrived)."""
        while True:
            with self._lock:
                if self._job is None or self._closed:
                    self._running = False
                    return
                inputs, finite = self._job
                token = self._token
                t_start = time.perf_counter()
                self.worker_seconds = t_start - self.submitted_at

            def cancelled(token: int = token) -> bool:
                return not self._current(token)

            def progress(done: int, total: int, t_start: float = t_start,
                         token: int = token) -> None:
                frac = done / max(total, 1)
                spent = time.perf_counter() - t_start
                left = spent / frac - spent if frac > 0 else math.nan
                text = f"{100 * frac:.0f} %" + (f", about {left:.0f} s left"
                                                if math.isfinite(left) else "")
                self._update(token, progress=min(frac, 1.0), progress_text=text)

            try:
                t_full = time.perf_counter()
                partial = None
                if not finite and self._new_case(inputs):
                    def partial(res: CaseResult, token: int = token, t0: float = t_full) -> None:
                        self._publish_first(res, token, t0)
                res = Computation(inputs, finite=finite, cancelled=cancelled,
                                  progress=progress).run(partial)
                with self._lock:
                    if not math.isfinite(self.table_ready_seconds):
                        self.table_ready_seconds = (t_full - self.submitted_at
                                                    + res.timings.get("table", 0.0))
            except Superseded:
                continue
            except Exception as err:  # any engine failure: message on the page, detail logged
                log.exception("computation failed for inputs %s", inputs.fingerprint)
                with self._lock:
                    if token != self._token:
                        continue
                    self._job = None
                    self._running = False
                    self._update(
                        token, busy=False, finite_running=False,
                        error=f"The computation failed ({type(err).__name__}); the last "
                              "valid result stays on screen. Details are in the server log.")
                return
            with self._lock:
                if token != self._token:
                    continue  # superseded while computing: discard the whole result
                self._job = None
                self._running = False
                self._pending = res
                self.computed_seconds = time.perf_counter() - self.submitted_at
                self._publish(res, token, final=True)
                return

    @staticmethod
    def _new_case(inputs: Inputs) -> bool:
        """A layered soil whose critical speed is not computed yet: its complete result may be
        preceded by a quick first one (see :meth:`Computation.run`'s ``partial``). A Winkler
        bed, a speed change or a case seen before is quick anyway."""
        from . import compute

        return isinstance(inputs.soil, SoilProfile) and not compute.critical_known(inputs)

    def _publish_first(self, res: CaseResult, token: int, t_start: float) -> None:
        """Publish the quick first result ``res`` of a new case (worker thread) unless
        superseded; the complete result of the same snapshot follows."""
        if not self._current(token):
            return
        with self._lock:
            self.first_seconds = time.perf_counter() - self.submitted_at
            self.table_ready_seconds = t_start - self.submitted_at + res.timings["table"]
        self._publish(res, token, final=False)


__all__ = ["CRITICAL_NAMES", "DEFAULT_DESIGN_MARGIN", "PENDING_PRODUCTS", "CaseResult",
           "Computation", "DataStore", "Inputs", "Superseded", "Verdict", "run_now"]
