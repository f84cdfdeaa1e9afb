"""The Panel app: ``create_app()`` builds one session's template (``panel serve app.py``).

Structure (Panel's model / views / factory pattern):

- :class:`~rail_dyn.dashboard.state.DashboardState` owns the inputs (no Panel);
- :class:`Session` binds widgets to it, runs the engine on worker threads
  (:data:`rail_dyn.dashboard.compute.EXECUTOR`), and pushes arrays into ``hv.streams.Pipe`` s
  feeding ``hv.DynamicMap`` s, so the plots update in place;
- :func:`create_app` lays the session out in a ``BootstrapTemplate`` (no web-font or CDN
  request: every resource is served by the Panel server itself).

Errors: invalid inputs show their message next to the input and the last valid result stays;
a failed computation shows an alert (the traceback goes to the server log only).
"""

from __future__ import annotations

import html
import io
import json
import logging
import threading
import time
from pathlib import Path
from typing import Any

import holoviews as hv
import numpy as np
import pandas as pd
import panel as pn
import param

from .. import plots
from . import compute
from .lessons import LESSONS
from .state import (
    CS_CP_COLUMNS,
    E_NU_COLUMNS,
    ENTRY_MODES,
    WAVE_SPEED_TITLES,
    DashboardState,
    InputError,
    Inputs,
)

log = logging.getLogger("rail_dyn.dashboard")

ASSETS = Path(__file__).resolve().parents[2] / "assets"
LOGO = ASSETS / "logo.svg"

INTRO = """
**rail_dyn** predicts how a railway track deflects under a train on soft layered ground. When
the train speed approaches the speed of surface (Rayleigh) waves in the ground, the deflection
grows and becomes a wave train: the *critical speed*. Choose a site, a track and a train; drag
the speed; watch the plots. The *Lessons* tab has guided scenarios.
"""

PLOT_OPTS = dict(responsive=True, height=300, tools=["hover"], show_grid=True)
NORM = dict(framewise=True)  # (axiswise=True stops framewise ranges updating here)


def _live_opts():
    """Options of every live plot: axis ranges follow each new frame (framewise)."""
    return (hv.opts.Curve(**PLOT_OPTS, **NORM), hv.opts.Scatter(**NORM),
            hv.opts.Overlay(**NORM), hv.opts.Image(responsive=True, height=380, tools=["hover"],
                                                   **NORM))

_EDITORS_E = {"thickness": {"type": "number", "step": 0.1, "min": 0},
              "E_MPa": {"type": "number", "step": 0.5}, "nu": {"type": "number", "step": 0.01},
              "rho": {"type": "number", "step": 10}, "eta": {"type": "number", "step": 0.01}}
_EDITORS_C = {"thickness": {"type": "number", "step": 0.1, "min": 0},
              "cs": {"type": "number", "step": 1}, "cp": {"type": "number", "step": 10},
              "rho": {"type": "number", "step": 10}, "eta": {"type": "number", "step": 0.01}}
EDITORS = {"E–ν": _EDITORS_E, "c_S–c_P": _EDITORS_C}

_SESSIONS_LOCK = threading.Lock()
_WARMED = False
SESSIONS: dict[int, Session] = {}
"""Live sessions by id (cleared in on_session_destroyed); the status pane reports their number."""


def _ensure_extension() -> None:
    if "tabulator" not in pn.extension._loaded_extensions:
        pn.extension("tabulator", notifications=True, sizing_mode="stretch_width")
    hv.extension("bokeh", logo=False)
    # Canvas, not WebGL: a few thousand points per line draw fast on canvas, and WebGL falls
    # back to slow software rendering in browsers without a GPU (headless, remote desktops).
    hv.renderer("bokeh").webgl = False


def _empty_snapshot():
    return plots.deflection_snapshot([0.0, 1.0], [0.0, 0.0], [], moving_frame=True)


def _wave_table_html(frame: pd.DataFrame) -> str:
    head = "".join(f"<th>{html.escape(WAVE_SPEED_TITLES[c])}</th>" for c in frame.columns)
    rows = []
    for rec in frame.to_dict("records"):
        cells = "".join(f"<td>{int(v)}</td>" if c == "layer" else f"<td>{v:.1f}</td>"
                        for c, v in rec.items())
        rows.append(f"<tr>{cells}</tr>")
    return (f'<table class="rd-wave-speeds" style="font-size:0.8em;width:100%">'
            f"<thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>")


class Session:
    """One browser session: widgets bound to a :class:`DashboardState`, live plots, exports."""

    def __init__(self, state: DashboardState | None = None):
        self.state = state or DashboardState()
        self.id = id(self)
        self._gen = 0
        self._lock = threading.Lock()
        self._push_lock = threading.Lock()  # one thread at a time updates this session's plots
        self._syncing = False
        self._pushing_table = False
        self.result = None            # last valid Result shown
        self.table: pd.DataFrame | None = None
        self.disp: compute.DispersionData | None = None
        self.study: dict[str, pd.DataFrame] = {}
        self.last_server_ms = float("nan")
        self.updates = 0
        self.busy = False
        self._last_full: Inputs | None = None
        self._build_streams()
        self._build_widgets()
        self.state.param.watch(self._on_inputs, "inputs")
        self.state.param.watch(self._on_errors, "errors")
        self.state.site.param.watch(self._on_site_table, ["layers", "entry_mode"])
        self.state.track.param.watch(self._on_track_params, "params")
        self._on_errors()

    def start(self) -> None:
        """First computation (called once the page is served: ``pn.state.onload``)."""
        if self.state.inputs is not None:
            self.submit(self.state.inputs, full=True)

    # ------------------------------------------------------------------ streams and plots
    def _build_streams(self) -> None:
        self.case_pipe = hv.streams.Pipe(data=None)
        self.sweep_pipe = hv.streams.Pipe(data=None)
        self.disp_pipe = hv.streams.Pipe(data=None)
        self.study_pipe = hv.streams.Pipe(data={})
        self.frame = hv.streams.Stream.define("Frame", frame=0)()
        # The current speed alone (markers, speed line): a speed change re-sends only these.
        self.speed_stream = hv.streams.Stream.define("Speed", speed=float("nan"))()

        def snap(data):
            if data is None:
                return _empty_snapshot()
            return plots.snapshot_from_result(data["result"]).opts(
                title=f"Deflection in the train frame at {data['speed_kmh']:.0f} km/h")

        def hist(data):
            if data is None:
                return plots.history([0.0, 1.0], [0.0, 0.0])
            return plots.history_from_result(data["result"])

        def spec(data):
            if data is None:
                return plots.spectrum([0.0, 1.0], [0.0, 0.0])
            return plots.spectrum_from_result(data["result"], f_max=data["f_max"])

        def daf(data):
            if data is None:
                return plots.daf_vs_speed([1.0, 2.0], [1.0, 1.0])
            tab = data["table"]
            return plots.daf_vs_speed(tab["speed"], tab["daf"])

        def peaks(data):
            if data is None:
                return plots.peaks_vs_speed([1.0, 2.0], [0.0, 0.0], [0.0, 0.0])
            tab = data["table"]
            return plots.peaks_vs_speed(tab["speed"], tab["peak_up"], tab["peak_down"],
                                        ledsgaard=data["ledsgaard"])

        def disp(data):
            if data is None:
                k = np.linspace(0.1, 1.0, 4)
                f = np.linspace(0.0, 1.0, 3)
                return plots.dispersion_diagram(k, f, np.ones((3, 4)))
            d = data["disp"]
            return plots.dispersion_diagram(d.k, d.f, d.magnitude, modes=d.modes,
                                            wave_speeds=d.guides)

        def marker(speed):
            return plots.speed_marker(speed)

        def line(speed):
            d = self.disp
            if d is None:
                return plots.speed_line(None, (0.1, 1.0), 1.0)
            return plots.speed_line(speed, (float(d.k[0]), float(d.k[-1])), float(d.f[-1]))

        def anim(data, frame):
            if data is None:
                return plots.deflection_snapshot([0.0, 1.0], [0.0, 0.0], [])
            res = data["result"]
            times = data["times"]
            t = float(times[min(int(frame), len(times) - 1)])
            return plots.deflection_snapshot(res.x, res.snapshot(t), res.axle_positions(t),
                                             title=f"Train passing: t = {t:.2f} s")

        def study(data):
            return plots.study_family(data or {}, title="Parameter study: DAF curves",
                                      normalise_by=self._study_ref)

        self._study_ref = None
        mk = hv.DynamicMap
        self.dm = {
            "snapshot": mk(snap, streams=[self.case_pipe]),
            "history": mk(hist, streams=[self.case_pipe]),
            "spectrum": mk(spec, streams=[self.case_pipe]),
            "daf": mk(daf, streams=[self.sweep_pipe])
            * mk(marker, streams=[self.speed_stream]),
            "peaks": mk(peaks, streams=[self.sweep_pipe])
            * mk(marker, streams=[self.speed_stream]),
            "dispersion": mk(disp, streams=[self.disp_pipe])
            * mk(line, streams=[self.speed_stream]),
            "animation": mk(anim, streams=[self.case_pipe, self.frame]),
            "study": mk(study, streams=[self.study_pipe]),
        }
        # DynamicMap.opts returns a new DynamicMap: keep it (norm options: framewise ranges).
        self.dm = {k: dm.opts(*_live_opts()) for k, dm in self.dm.items()}
        self.panes = {name: pn.pane.HoloViews(dm, linked_axes=False, sizing_mode="stretch_width")
                      for name, dm in self.dm.items()}

    # ------------------------------------------------------------------ widgets
    def _build_widgets(self) -> None:
        st = self.state
        site = st.site
        w: dict[str, Any] = {}
        w["preset"] = pn.widgets.Select.from_param(site.param.preset, label="Site preset")
        w["foundation"] = pn.widgets.RadioButtonGroup.from_param(site.param.foundation,
                                                                 color="default")
        w["winkler_k"] = pn.widgets.FloatInput.from_param(site.param.winkler_k,
                                                          label="Winkler k (N/m²)")
        w["entry_mode"] = pn.widgets.RadioButtonGroup.from_param(site.param.entry_mode)
        w["damping"] = pn.widgets.Select.from_param(site.param.damping, label="Soil damping")
        self.layer_table = pn.widgets.Tabulator(
            site.layers.copy(), show_index=False, layout="fit_columns",
            titles=ENTRY_MODES[site.entry_mode], editors=EDITORS[site.entry_mode],
            selectable="checkbox", sizing_mode="stretch_width", css_classes=["rd-layers"],
            stylesheets=[":host .tabulator {font-size: 0.85em}"],
            formatters={c: {"type": "plaintext"} for c in CS_CP_COLUMNS | E_NU_COLUMNS})
        self.layer_table.on_edit(self._on_table_edit)
        # Panel may process the table-edit event before the edited data (served with threads,
        # the two messages can race): the value event fires once the data has arrived.
        self.layer_table.param.watch(self._on_table_value, "value")
        w["add_layer"] = pn.widgets.Button(label="Add layer", color="light", width=100)
        w["remove_layer"] = pn.widgets.Button(label="Remove layer", color="light",
                                              width=110)
        w["add_layer"].on_click(lambda e: self._guard(site.add_layer))
        w["remove_layer"].on_click(lambda e: self._guard(self._remove_selected))
        self.site_alert = pn.pane.Alert("", alert_type="danger", visible=False,
                                        css_classes=["rd-site-error"])
        self.wave_table = pn.pane.HTML(_wave_table_html(site.wave_speeds()),
                                       css_classes=["rd-wave-table"])
        # track
        w["track_model"] = pn.widgets.Select.from_param(st.track.param.model, label="Track model")
        self.track_params = pn.Column()
        self._on_track_params()
        self.track_alert = pn.pane.Alert("", alert_type="danger", visible=False)
        # train
        w["train"] = pn.widgets.Select.from_param(st.train.param.kind, label="Train")
        w["train_upload"] = pn.widgets.FileInput(accept=".csv", label="Custom train CSV")
        w["train_upload"].param.watch(self._on_train_upload, "value")
        self.train_alert = pn.pane.Alert("", alert_type="danger", visible=False)
        # speed
        b = st.param.speed_kmh.bounds
        w["speed"] = pn.widgets.FloatSlider(label="Speed (km/h)", start=b[0], end=b[1], step=1.0,
                                            value=st.speed_kmh, css_classes=["rd-speed"])
        w["speed"].param.watch(lambda e: setattr(st, "speed_kmh", float(e.new)),
                               "value_throttled")
        st.param.watch(self._on_speed_param, "speed_kmh")
        self.speed_info = pn.pane.Markdown("", css_classes=["rd-speed-info"], margin=(0, 10))
        # solver
        w["method"] = pn.widgets.RadioButtonGroup.from_param(st.param.method)
        w["coupling"] = pn.widgets.Select.from_param(st.param.coupling, label="Soil coupling")
        w["f_max"] = pn.widgets.FloatInput.from_param(st.param.f_max, label="f_max (Hz)")
        w["observation_x"] = pn.widgets.FloatInput.from_param(
            st.param.observation_x, label="Observation point, finite solver (m)")
        w["run"] = pn.widgets.Button(label="Run finite solver", color="primary",
                                     disabled=st.method != "finite")
        w["run"].on_click(lambda e: self.run_finite())
        st.param.watch(lambda e: setattr(w["run"], "disabled", e.new != "finite"), "method")
        self.progress = pn.indicators.Progress(value=0, max=100, visible=False,
                                               sizing_mode="stretch_width", bar_color="primary")
        self.w = w
        # main-area panes
        self.alert = pn.pane.Alert("", alert_type="warning", visible=False,
                                   css_classes=["rd-compute-error"])
        self.headline = pn.pane.HTML("", css_classes=["rd-headline"])
        self.status = pn.pane.HTML("", css_classes=["rd-status"], styles={"font-size": "0.7em"})
        # player
        self.player = pn.widgets.Player(label="Train passing", start=0, end=59, value=0,
                                        interval=120, loop_policy="loop", width=520)
        self.player.param.watch(lambda e: self.frame.event(frame=e.new), "value")
        # lessons
        self.lesson = pn.widgets.Select(label="Lesson", options={"—": ""} | {
            lesson.title: key for key, lesson in LESSONS.items()})
        self.lesson_text = pn.pane.Markdown("Choose a guided scenario.")
        self.lesson.param.watch(self._on_lesson, "value")
        # study
        self.study_param = pn.widgets.Select(label="Parameter",
                                             options=list(compute.STUDY_PARAMETERS))
        self.study_values = pn.widgets.TextInput(label="Values (factors for E and EI)",
                                                 value="0.5, 1, 2")
        self.study_run = pn.widgets.Button(label="Run study", color="primary")
        self.study_progress = pn.indicators.Progress(value=0, max=100, visible=False,
                                                     sizing_mode="stretch_width")
        self.study_msg = pn.pane.Alert("", alert_type="danger", visible=False)
        self.study_run.on_click(lambda e: self.run_study())
        # export
        self.downloads = [
            pn.widgets.FileDownload(callback=lambda k=k: self._csv(k), filename=f"{k}.csv",
                                    label=f"{k}.csv", color="light",
                                    css_classes=[f"rd-dl-{k}"])
            for k in ("snapshot", "history", "spectrum", "speed_sweep", "dispersion", "study")]
        self.dl_html = pn.widgets.FileDownload(callback=self._html, filename="rail_dyn_plots.html",
                                               label="plots.html (self-contained)",
                                               color="light", css_classes=["rd-dl-html"])
        self.dl_toml = pn.widgets.FileDownload(callback=self._toml, filename="scenario.toml",
                                               label="scenario.toml", color="success",
                                               css_classes=["rd-dl-toml"])
        self.up_toml = pn.widgets.FileInput(accept=".toml", label="Upload scenario",
                                            css_classes=["rd-up-toml"])
        self.up_toml.param.watch(self._on_toml_upload, "value")
        self.toml_alert = pn.pane.Alert("", alert_type="danger", visible=False)
        self._update_speed_info()

    # ------------------------------------------------------------------ state → widgets
    def _guard(self, fn) -> None:
        try:
            fn()
        except Exception:  # never a traceback in the page
            log.exception("dashboard callback failed")
            self._show_alert("That action failed; the server log has the details.")

    def _remove_selected(self) -> None:
        sel = self.layer_table.selection
        self.state.site.remove_layer(sel[0] if sel else None)

    def _on_table_edit(self, event) -> None:
        self._syncing = True
        try:
            self.state.site.layers = self.layer_table.value.copy()
        finally:
            self._syncing = False

    def _on_table_value(self, event) -> None:
        if not self._pushing_table:
            self._on_table_edit(event)

    def _on_site_table(self, *_):
        site = self.state.site
        if not self._syncing:
            mode = site.entry_mode
            self._pushing_table = True
            try:
                with pn.io.hold():
                    self.layer_table.param.update(titles=ENTRY_MODES[mode],
                                                  editors=EDITORS[mode],
                                                  value=site.layers.copy())
            finally:
                self._pushing_table = False
        self.wave_table.object = _wave_table_html(site.wave_speeds())
        self._update_speed_info()

    def _on_track_params(self, *_):
        p = self.state.track.params
        names = [n for n in p.param if n != "name"]
        widgets = {n: {"type": pn.widgets.IntInput if isinstance(p.param[n], param.Integer)
                       else pn.widgets.FloatInput} for n in names}
        self.track_params[:] = [pn.Param(p, parameters=names, widgets=widgets, show_name=False,
                                         sizing_mode="stretch_width")]

    def _on_speed_param(self, event) -> None:
        self._t_event = compute.Timer()
        self.last_event_wall = time.time()
        slider = self.w["speed"]
        # Only echo changes that did not come from the slider (lessons, uploads): echoing the
        # slider's own throttled value would reset a handle the user has already moved on.
        if event.new not in (slider.value, slider.value_throttled):
            slider.value = event.new
        self._update_speed_info()

    def _update_speed_info(self) -> None:
        st = self.state
        ratio = st.v_over_cr()
        cr = st.site.rayleigh_speed()
        if np.isfinite(ratio):
            txt = (f"v = {st.speed_kmh:.0f} km/h = {st.speed:.1f} m/s · **v/c_R = {ratio:.2f}** "
                   f"(c_R,min = {cr * 3.6:.0f} km/h, softest layer)")
        else:
            txt = f"v = {st.speed_kmh:.0f} km/h = {st.speed:.1f} m/s (spring bed: no c_R)"
        self.speed_info.object = txt

    def _on_errors(self, *_):
        errs = self.state.errors
        for group, pane in (("site", self.site_alert), ("track", self.track_alert),
                            ("train", self.train_alert)):
            msg = errs.get(group, "")
            pane.param.update(object=msg or " ", visible=bool(msg))
        self._update_status()

    def _on_train_upload(self, event) -> None:
        if event.new:
            self.state.train.set_custom_csv(event.new)
            if self.state.train.error:
                self.train_alert.param.update(object=self.state.train.error, visible=True)

    def _on_lesson(self, event) -> None:
        key = event.new
        if not key:
            return
        lesson = LESSONS[key]
        self._guard(lambda: lesson.apply(self.state))
        self.lesson_text.object = f"### {lesson.title}\n\n{lesson.explanation}"

    def _show_alert(self, msg: str) -> None:
        self.alert.param.update(object=msg, visible=True)

    # ------------------------------------------------------------------ computation
    def _on_inputs(self, event) -> None:
        new = event.new
        if new is None:
            return
        full = not new.same_case_except_speed(self._last_full)
        self.submit(new, full=full)

    def submit(self, inputs: Inputs, full: bool) -> None:
        """Compute on a worker thread; a newer submission supersedes an older one."""
        with self._lock:
            self._gen += 1
            gen = self._gen
        if full:
            self._last_full = inputs
            self.busy = True
            for name in ("snapshot", "daf", "peaks", "dispersion"):
                self.panes[name].loading = True
        compute.EXECUTOR.submit(self._work, gen, inputs, full)

    def _current(self, gen: int) -> bool:
        with self._lock:
            return gen == self._gen

    def _work(self, gen: int, inputs: Inputs, full: bool) -> None:
        timer = compute.Timer()
        try:
            if inputs.method == "moving" or self.result is None or full:
                res = compute.run_case(inputs, method="moving")
            else:
                res = None  # finite selected: keep its result until Run is pressed again
            table = compute.sweep(inputs) if full or self.table is None else self.table
            if not self._current(gen):
                return
            self._push(inputs, res, table, timer)
            if full:
                for name in ("snapshot", "daf", "peaks"):
                    self.panes[name].loading = False
                self._push_dispersion(inputs, gen)
        except Exception as err:
            log.exception("computation failed")
            if self._current(gen):
                self._show_alert(f"The computation failed ({type(err).__name__}); the last "
                                 "valid result stays on screen. Details are in the server log.")
        finally:
            if self._current(gen):
                for name in ("snapshot", "daf", "peaks", "dispersion"):
                    self.panes[name].loading = False
                self.busy = False
                self._update_status()

    def _push(self, inputs: Inputs, res, table, timer) -> None:
        with self._push_lock, pn.io.hold():
            if res is not None:
                self.result = res
                self._send_case(res, inputs)
            if table is not self.table or self.sweep_pipe.data is None:
                self.table = table
                ledsgaard = getattr(inputs.soil, "name", "") in ("ledsgaard",
                                                                 "ledsgaard_thesis_table1")
                self.sweep_pipe.send({"table": table, "ledsgaard": ledsgaard})
            self.speed_stream.event(speed=inputs.speed)
            self.alert.visible = False
            self.last_server_ms = timer.ms
            self.last_push_wall = time.time()
            t_ev = getattr(self, "_t_event", None)
            self.last_event_ms = t_ev.ms if t_ev is not None else float("nan")
            self._t_event = None
            self.updates += 1
            self._update_headline(inputs)
            self._update_status()

    def _send_case(self, res, inputs: Inputs) -> None:
        t = res.t if not res.is_moving else res.history_t
        times = np.linspace(float(t[0]), float(t[-1]), 60)
        self.case_pipe.send({"result": res, "f_max": inputs.f_max, "times": times,
                             "speed_kmh": res.speed * 3.6})

    def _push_dispersion(self, inputs: Inputs, gen: int) -> None:
        try:
            d = compute.dispersion(inputs)
        except (ImportError, AttributeError) as err:
            log.info("dispersion diagram unavailable: %s", err)
            d = None
        if not self._current(gen):
            return
        self.disp = d
        with self._push_lock, pn.io.hold():
            self.disp_pipe.send(None if d is None else {"disp": d})
            self.speed_stream.event(speed=inputs.speed)
            self._update_headline(inputs)
            self._update_status()

    def _update_headline(self, inputs: Inputs) -> None:
        res = self.result
        if res is None:
            return
        ratio = inputs.speed / compute.reference_speed(inputs.soil)
        rmin = self.state.v_over_cr()
        daf = compute.daf_at(res, self.table) if res.is_moving else float("nan")
        vmax = compute.sweep_maximum(self.table)
        rows = [("speed", f"{inputs.speed * 3.6:.0f} km/h"),
                ("v/c_R (softest layer)", f"{rmin:.2f}" if np.isfinite(rmin) else "–"),
                ("v/c_R (half-space)", f"{ratio:.2f}" if np.isfinite(ratio) else "–")]
        c_mode = (self.disp.estimates.get(compute.CRITICAL_NAMES["soil_rayleigh_min"])
                  if self.disp is not None else None)
        if c_mode:
            rows.append(("v / min phase velocity of the fundamental mode",
                         f"{inputs.speed / c_mode:.2f}"))
        rows += [
                ("peak up", f"{res.peak_up * 1e3:+.2f} mm"),
                ("peak down", f"{res.peak_down * 1e3:+.2f} mm"),
                ("peak-to-peak", f"{res.peak_to_peak * 1e3:.2f} mm"),
                ("DAF", f"{daf:.2f}" if np.isfinite(daf) else "–"),
                ("critical speed (DAF max of sweep)",
                 f"{vmax * 3.6:.0f} km/h" if np.isfinite(vmax) else "–")]
        if self.disp is not None:
            for name, v in self.disp.estimates.items():
                rows.append((f"critical speed ({name})", f"{v * 3.6:.0f} km/h"))
        rows.append(("solver", res.method))
        cells = "".join(f"<div class='rd-num'><div style='font-size:0.75em;color:#555'>"
                        f"{html.escape(k)}</div><div style='font-size:1.3em;font-weight:600'>"
                        f"{html.escape(v)}</div></div>" for k, v in rows)
        data = json.dumps({"peak_up": res.peak_up, "peak_down": res.peak_down, "daf": daf,
                           "speed": inputs.speed, "method": res.method})
        self.headline.object = (f"<div style='display:flex;flex-wrap:wrap;gap:18px' "
                                f"data-result='{html.escape(data)}'>{cells}</div>")

    def status_dict(self) -> dict[str, Any]:
        with _SESSIONS_LOCK:
            n = len(SESSIONS)
        return {"rd_status": 1, "sessions": n, "updates": self.updates, "busy": self.busy,
                "errors": dict(self.state.errors),
                "last_server_ms": round(self.last_server_ms, 3),
                "last_event_ms": round(getattr(self, "last_event_ms", float("nan")), 3),
                "last_event_wall": getattr(self, "last_event_wall", None),
                "last_push_wall": getattr(self, "last_push_wall", None),
                **compute.cache_stats()}

    def _update_status(self) -> None:
        self.status.object = (f"<code class='rd-status-json'>"
                              f"{html.escape(json.dumps(self.status_dict()))}</code>")

    def run_finite(self) -> None:
        """Run the finite solver on demand, with progress (off the event loop)."""
        inputs = self.state.inputs
        if inputs is None:
            return
        with self._lock:
            self._gen += 1
            gen = self._gen
        self.progress.param.update(value=0, visible=True)

        def progress(done, total):
            self.progress.value = int(100 * done / max(total, 1))

        def work():
            timer = compute.Timer()
            try:
                res = compute.run_case(inputs, method="finite", progress=progress)
                if self._current(gen):
                    self._push(inputs, res, self.table, timer)
            except Exception as err:
                log.exception("finite solver failed")
                self._show_alert(f"The finite solver failed ({type(err).__name__}); the last "
                                 "valid result stays on screen. Details are in the server log.")
            finally:
                self.progress.visible = False

        compute.EXECUTOR.submit(work)

    def run_study(self) -> None:
        """Run the selected one-parameter study on worker threads (progress bar)."""
        try:
            values = [float(v) for v in self.study_values.value.replace(";", ",").split(",")
                      if v.strip()]
            if not values:
                raise ValueError("give at least one value")
            base = self.state.to_scenario()
        except (ValueError, InputError) as err:
            self.study_msg.param.update(object=f"Study: {err}", visible=True)
            return
        self.study_msg.visible = False
        label = self.study_param.value
        fractions = np.linspace(0.1, 1.0, 10)
        inputs = self.state.inputs
        self._study_ref = compute.reference_speed(inputs.soil) if inputs else None
        if not np.isfinite(self._study_ref or np.nan):
            self._study_ref = None
        self.study_progress.param.update(value=0, visible=True)

        def progress(done, total):
            self.study_progress.value = int(100 * (done - 0.5) / max(total, 1))

        winkler = inputs is not None and self._study_ref is None
        speeds = compute.sweep_speeds(inputs) if winkler else None

        def work():
            try:
                fam = compute.run_study(base, label, values, fractions, progress, speeds=speeds)
                self.study = fam
                self.study_pipe.send(fam)
            except Exception as err:
                log.exception("study failed")
                self.study_msg.param.update(object=f"The study failed ({type(err).__name__}: "
                                                   f"{err}).", visible=True)
            finally:
                self.study_progress.visible = False

        compute.EXECUTOR.submit(work)

    # ------------------------------------------------------------------ exports
    def datasets(self) -> dict[str, pd.DataFrame]:
        """Every plotted dataset as a DataFrame with SI units in the column names."""
        out: dict[str, pd.DataFrame] = {}
        res = self.result
        if res is not None:
            if res.is_moving:
                out["snapshot"] = pd.DataFrame({"x_prime_m": res.profile_x,
                                                "displacement_m": res.profile})
            else:
                out["snapshot"] = pd.DataFrame({"x_m": res.x,
                                                "displacement_m": res.snapshot(0.0)})
            out["history"] = pd.DataFrame({"t_s": res.history_t, "displacement_m": res.history})
            f, a = res.spectrum()
            out["spectrum"] = pd.DataFrame({"f_Hz": f, "amplitude_m_s": a})
        if self.table is not None:
            out["speed_sweep"] = self.table.rename(columns={
                "speed": "speed_m_s", "peak_up": "peak_up_m", "peak_down": "peak_down_m",
                "peak_to_peak": "peak_to_peak_m"})
        if self.disp is not None:
            kk, ff = np.meshgrid(self.disp.k, self.disp.f)
            out["dispersion"] = pd.DataFrame({"k_rad_m": kk.ravel(), "f_Hz": ff.ravel(),
                                              "magnitude": self.disp.magnitude.ravel()})
        if self.study:
            out["study"] = pd.concat([t.assign(case=k) for k, t in self.study.items()],
                                     ignore_index=True)
        return out

    def _csv(self, kind: str) -> io.StringIO:
        frame = self.datasets().get(kind)
        if frame is None:
            frame = pd.DataFrame({"note": [f"no {kind} data computed yet"]})
        buf = io.StringIO()
        frame.to_csv(buf, index=False)
        buf.seek(0)
        return buf

    def _html(self) -> io.BytesIO:
        from bokeh.resources import INLINE

        # Evaluate each DynamicMap with its streams' current values: static, current plots.
        layout = hv.Layout([self.dm[k][()] for k in ("snapshot", "history", "spectrum", "daf",
                                                     "peaks", "dispersion")]).cols(2)
        layout = layout.opts(hv.opts.Curve(responsive=False, width=520, height=300),
                             hv.opts.Image(responsive=False, width=520, height=320))
        from bokeh.embed import file_html

        text = file_html(hv.render(layout, backend="bokeh"), INLINE, title="rail_dyn plots")
        return io.BytesIO(text.encode("utf-8"))

    def _toml(self) -> io.StringIO:
        from .. import scenario

        try:
            text = scenario.dumps(self.state.to_scenario())
        except InputError as err:
            text = f"# cannot save: {err.message}\n"
        return io.StringIO(text)

    def _on_toml_upload(self, event) -> None:
        from .. import scenario

        if not event.new:
            return
        try:
            sc = scenario.loads(event.new.decode("utf-8"), source=self.up_toml.filename or
                                "upload")
            self.state.apply_scenario(sc)
        except (ValueError, UnicodeDecodeError) as err:
            self.toml_alert.param.update(object=f"Scenario not loaded: {err}", visible=True)
            return
        self.toml_alert.visible = False
        self._on_site_table()

    def destroy(self) -> None:
        with _SESSIONS_LOCK:
            SESSIONS.pop(self.id, None)
        with self._lock:
            self._gen += 1
        self.result = self.table = self.disp = None
        for dm in self.dm.values():
            dm.data.clear()  # cached frames
        for stream in (self.case_pipe, self.sweep_pipe, self.disp_pipe, self.study_pipe,
                       self.frame, self.speed_stream):
            stream.clear()  # drop subscribers (plots of the closed page)


def _card(title: str, *objs, collapsed: bool = False) -> pn.Card:
    return pn.Card(*objs, title=title, collapsed=collapsed, sizing_mode="stretch_width",
                   margin=(4, 0))


def create_app(state: DashboardState | None = None) -> pn.template.BaseTemplate:
    """Build one session's template (call once per session; ``panel serve app.py``)."""
    global _WARMED
    _ensure_extension()
    with _SESSIONS_LOCK:
        first, _WARMED = not _WARMED, True
    if first:  # fill the shared cache for the default site as soon as the server starts
        compute.EXECUTOR.submit(warm)
    s = Session(state)
    with _SESSIONS_LOCK:
        SESSIONS[s.id] = s
    if pn.state.curdoc is not None:
        try:
            pn.state.on_session_destroyed(lambda ctx, s=s: s.destroy())
        except Exception:  # not in a server context (tests, notebooks)
            pass
    # Compute after the page is served, so no worker thread touches a plot being rendered.
    pn.state.onload(s.start)
    w = s.w
    site_card = _card(
        "Site", w["preset"], w["foundation"], w["winkler_k"], w["entry_mode"],
        pn.pane.Markdown("Layers from the surface down; the **last row is the half-space** "
                         "(thickness NaN: ignored). Click a cell to edit it.",
                         styles={"font-size": "0.8em"}),
        s.layer_table, pn.Row(w["add_layer"], w["remove_layer"]), s.site_alert, w["damping"],
        pn.pane.Markdown("**Wave speeds** (derived)", margin=(0, 10)), s.wave_table)
    track_card = _card("Track", w["track_model"], s.track_params, s.track_alert, collapsed=True)
    train_card = _card("Train", w["train"], w["train_upload"],
                       pn.pane.Markdown("Custom CSV: columns `x` (m behind the first axle) and "
                                        "`load` (kN).", styles={"font-size": "0.8em"}),
                       s.train_alert)
    speed_card = _card("Speed and solver", w["speed"], s.speed_info, w["method"], w["run"],
                       s.progress, w["coupling"], w["f_max"], w["observation_x"])
    export_card = _card("Export", pn.pane.Markdown("PNG: the save tool on each plot's toolbar."),
                        *s.downloads, s.dl_html, s.dl_toml, s.up_toml, s.toml_alert,
                        collapsed=False)
    status_card = _card("Server status", s.status, collapsed=False)

    live = pn.Column(
        s.headline,
        pn.Row(s.panes["snapshot"], s.panes["history"]),
        pn.Row(s.panes["daf"], s.panes["peaks"]),
        pn.Row(s.panes["spectrum"], s.panes["dispersion"]),
        sizing_mode="stretch_width")
    animation = pn.Column(pn.pane.Markdown("The deflection along the track while the train "
                                           "passes (fixed frame)."),
                          s.player, s.panes["animation"], sizing_mode="stretch_width")
    study = pn.Column(pn.pane.Markdown("Vary one parameter of the current scenario; each value "
                                       "is a speed sweep from 0.1 to 1.0 × c_R of the "
                                       "half-space (Article II Figs. 8–12)."),
                      pn.Row(s.study_param, s.study_values, s.study_run),
                      s.study_progress, s.study_msg, s.panes["study"],
                      sizing_mode="stretch_width")
    lessons = pn.Column(s.lesson, s.lesson_text, sizing_mode="stretch_width")
    measured = pn.Column(pn.pane.HoloViews(plots.measured_traces().opts(
        hv.opts.Curve(responsive=True, height=320)), linked_axes=False),
        sizing_mode="stretch_width")
    tabs = pn.Tabs(("Live", live), ("Animation", animation), ("Study", study),
                   ("Lessons", lessons), ("Measurements", measured), dynamic=True,
                   sizing_mode="stretch_width")
    template = pn.template.BootstrapTemplate(
        title="rail_dyn — track deflection at critical speed",
        logo=str(LOGO) if LOGO.exists() else None,
        favicon=str(LOGO) if LOGO.exists() else None,
        sidebar_width=420, header_background="#1f4e79")
    template.sidebar.extend([site_card, track_card, train_card, speed_card, export_card,
                             status_card])
    template.main.extend([pn.pane.Markdown(INTRO, sizing_mode="stretch_width"), s.alert, tabs])
    template.session = s  # for tests and benchmarks
    s._update_status()
    return template


def warm() -> None:
    """Fill the shared cache for the default site (server start: ``panel serve --warm``)."""
    st = DashboardState()
    if st.inputs is not None:
        try:
            compute.run_case(st.inputs, method="moving")
            compute.sweep(st.inputs)
            compute.dispersion(st.inputs)
        except Exception:
            log.exception("warming the default site failed")


__all__ = ["Session", "create_app", "warm"]
