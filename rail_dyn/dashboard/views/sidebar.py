"""Sidebar cards: the inputs (site, track, train, speed and solver) and the server status.

The cards bind widgets to the input model (:class:`~rail_dyn.dashboard.state.DashboardState`,
``store.state``); every valid change becomes a new snapshot that the store computes. Messages
of invalid inputs appear next to the input that caused them. The speed card's v/c_min line is
a result pane (it needs the soil's modal minimum), tagged with its fingerprint like the plots.
"""

from __future__ import annotations

import html
import json
import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import pandas as pd
import panel as pn
import param

from ...units import ms_to_kmh
from .. import compute
from ..heap import HEAP
from ..state import CS_CP_COLUMNS, E_NU_COLUMNS, ENTRY_MODES, WAVE_SPEED_TITLES
from ..store import CaseResult
from .base import PaneFrame, StoreView, TagPane, page_changes

log = logging.getLogger("rail_dyn.dashboard")

_EDITORS_E = {"thickness": {"type": "number", "step": 0.1, "min": 0},
              "E_MPa": {"type": "number", "step": 0.5}, "nu": {"type": "number", "step": 0.01},
              "rho": {"type": "number", "step": 10}, "eta": {"type": "number", "step": 0.01}}
_EDITORS_C = {"thickness": {"type": "number", "step": 0.1, "min": 0},
              "cs": {"type": "number", "step": 1}, "cp": {"type": "number", "step": 10},
              "rho": {"type": "number", "step": 10}, "eta": {"type": "number", "step": 0.01}}
EDITORS = {"E–ν": _EDITORS_E, "c_S–c_P": _EDITORS_C}

SLIDER_RANGE_KMH = (20.0, 400.0)
"""Speed slider range, km/h (step 1 km/h; the typed speed accepts the model's full range)."""

SLIDER_RESYNC_S = 3.0
"""For this long after the server moved the speed handle, every value the handle reports is
sent back to it (the report may predate the move; see :meth:`SpeedCard._on_slider`), s."""

SESSIONS: dict[int, Any] = {}
"""Live sessions' stores by id (the status pane reports their number)."""
SESSIONS_LOCK = threading.Lock()


def card(title: str, *objs: Any, collapsed: bool = False) -> pn.Card:
    """A sidebar card."""
    return pn.Card(*objs, title=title, collapsed=collapsed, sizing_mode="stretch_width",
                   margin=(4, 0))


def guarded(fn: Callable[[], Any], alert: pn.pane.Alert) -> Callable[[Any], None]:
    """A widget callback that shows a message instead of raising into the server log only."""
    def callback(event: Any = None) -> None:
        try:
            fn()
        except Exception:  # never a traceback in the page; the detail goes to the log
            log.exception("dashboard callback failed")
            alert.param.update(object="That action failed; the server log has the details.",
                               visible=True)

    return callback


def wave_table_html(frame: pd.DataFrame) -> str:
    """The derived wave-speed table as compact HTML."""
    head = "".join(f"<th>{html.escape(WAVE_SPEED_TITLES[c])}</th>" for c in frame.columns)
    rows = []
    for rec in frame.to_dict("records"):
        cells = "".join(f"<td>{int(v)}</td>" if c == "layer" else f"<td>{v:.1f}</td>"
                        for c, v in rec.items())
        rows.append(f"<tr>{cells}</tr>")
    return (f'<table class="rd-wave-speeds" style="font-size:0.8em;width:100%">'
            f"<thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>")


TABLE_CSS = """
:host .tabulator {font-size: 0.85em}
:host .tabulator .tabulator-col .tabulator-col-title {white-space: normal; text-overflow: clip;
                                                      overflow-wrap: anywhere}
"""
"""The layer table's headers wrap instead of being cut to "c_S …" in the 420 px sidebar."""

HALF_SPACE_TEXT = "∞ half-space"
"""What the half-space row's thickness cell shows (the value itself stays NaN: no thickness)."""


def layer_formatters() -> dict[str, Any]:
    """Cell formatters of the layer table (new Bokeh models per session): values rounded for
    display only (editing shows and keeps the exact value); the half-space thickness reads
    :data:`HALF_SPACE_TEXT` instead of "NaN"."""
    from bokeh.models.widgets.tables import NumberFormatter

    fmt = {c: NumberFormatter(format="0.[000]", text_align="right")
           for c in CS_CP_COLUMNS | E_NU_COLUMNS}
    fmt["thickness"] = NumberFormatter(format="0.[000]", nan_format=HALF_SPACE_TEXT,
                                       null_format=HALF_SPACE_TEXT, text_align="right")
    return fmt


def _alert(css: str) -> pn.pane.Alert:
    return pn.pane.Alert(" ", alert_type="danger", visible=False, css_classes=[css])


class SiteCard(StoreView):
    """Site preset, ground model, editable layer table, derived wave speeds."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        site = self.store.state.site
        self.site = site
        self._syncing = False
        self._pushing_table = False
        self.alert = _alert("rd-site-error")
        self.preset = pn.widgets.Select.from_param(site.param.preset, name="Site preset",
                                                 css_classes=["rd-preset"])
        self.foundation = pn.widgets.RadioButtonGroup.from_param(site.param.foundation,
                                                                 button_type="default",
                                                                 css_classes=["rd-foundation"])
        self.winkler_k = pn.widgets.FloatInput.from_param(site.param.winkler_k,
                                                          name="Winkler k (N/m²)")
        self.entry_mode = pn.widgets.RadioButtonGroup.from_param(site.param.entry_mode,
                                                                 css_classes=["rd-entry-mode"])
        self.damping = pn.widgets.Select.from_param(site.param.damping, name="Soil damping")
        self.table = pn.widgets.Tabulator(
            site.layers.copy(), show_index=False, layout="fit_columns",
            titles=ENTRY_MODES[site.entry_mode], editors=EDITORS[site.entry_mode],
            selectable="checkbox", sizing_mode="stretch_width", css_classes=["rd-layers"],
            sortable=False,  # the row order is the layer order: no sort arrows, no reordering
            header_tooltips=dict(ENTRY_MODES[site.entry_mode]),
            stylesheets=[TABLE_CSS], formatters=layer_formatters())
        self.table.on_edit(self._on_table_edit)
        # Panel may process the table-edit event before the edited data (served with threads,
        # the two messages can race): the value event fires once the data has arrived.
        self.table.param.watch(self._on_table_value, "value")
        self.add = pn.widgets.Button(name="Add layer", button_type="light", width=100,
                                     css_classes=["rd-add-layer"])
        self.remove = pn.widgets.Button(name="Remove layer", button_type="light", width=110,
                                        css_classes=["rd-remove-layer"])
        self.add.on_click(guarded(site.add_layer, self.alert))
        self.remove.on_click(guarded(self._remove_selected, self.alert))
        self.winkler_note = pn.pane.Markdown(
            "Winkler bed: the layer table does not apply (springs of stiffness k instead).",
            visible=False, styles={"font-size": "0.8em", "color": "#8a5a00"})
        self.wave_table = pn.pane.HTML(wave_table_html(site.wave_speeds()),
                                       css_classes=["rd-wave-table"])
        site.param.watch(self._on_site_table, ["layers", "entry_mode"])
        site.param.watch(self._on_foundation, "foundation")
        site.param.watch(self._on_error, "error")
        self.store.state.param.watch(self._on_error, "errors")
        self._on_foundation()
        self._layout = card(
            "Site", self.preset, self.foundation, self.winkler_k, self.entry_mode,
            pn.pane.Markdown("Layers from the surface down; the **last row is the half-space** "
                             "(its thickness is ignored). Click a cell to edit it.",
                             styles={"font-size": "0.8em"}),
            self.winkler_note, self.table, pn.Row(self.add, self.remove), self.alert,
            self.damping, pn.pane.Markdown("**Wave speeds** (derived)", margin=(0, 10)),
            self.wave_table)

    def _remove_selected(self) -> None:
        sel = self.table.selection
        self.site.remove_layer(sel[0] if sel else None)

    def _on_table_edit(self, event: Any) -> None:
        self._syncing = True
        try:
            self.site.layers = self.table.value.copy()
        finally:
            self._syncing = False

    def _on_table_value(self, event: Any) -> None:
        if not self._pushing_table:
            self._on_table_edit(event)

    def _on_site_table(self, *_: Any) -> None:
        site = self.site
        if not self._syncing:
            mode = site.entry_mode
            self._pushing_table = True
            try:
                with pn.io.hold():
                    self.table.param.update(titles=ENTRY_MODES[mode], editors=EDITORS[mode],
                                            header_tooltips=dict(ENTRY_MODES[mode]),
                                            value=site.layers.copy())
            finally:
                self._pushing_table = False
        self.wave_table.object = wave_table_html(site.wave_speeds())

    def _on_foundation(self, *_: Any) -> None:
        winkler = self.site.foundation == "winkler"
        for w in (self.table, self.add, self.remove, self.entry_mode, self.damping, self.preset):
            w.disabled = winkler
        self.winkler_k.visible = winkler
        self.winkler_note.visible = winkler

    def _on_error(self, *_: Any) -> None:
        msg = self.store.state.errors.get("site", "")
        self.alert.param.update(object=msg or " ", visible=bool(msg))


class TrackCard(StoreView):
    """Track model and its parameters (one numeric input per field, with its unit)."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        track = self.store.state.track
        self.track = track
        self.model = pn.widgets.Select.from_param(track.param.model, name="Track model",
                                                  css_classes=["rd-track-model"])
        self.fields = pn.Column(sizing_mode="stretch_width", css_classes=["rd-track-fields"])
        self.alert = _alert("rd-track-error")
        track.param.watch(self._on_params, "params")
        self.store.state.param.watch(self._on_error, "errors")
        self._on_params()
        self._layout = card("Track", self.model, self.fields, self.alert)

    def _on_params(self, *_: Any) -> None:
        p = self.track.params
        names = [n for n in p.param if n != "name"]
        widgets = {n: {"type": pn.widgets.IntInput if isinstance(p.param[n], param.Integer)
                       else pn.widgets.FloatInput} for n in names}
        self.fields[:] = [pn.Param(p, parameters=names, widgets=widgets, show_name=False,
                                   sizing_mode="stretch_width")]

    def _on_error(self, *_: Any) -> None:
        msg = self.store.state.errors.get("track", "")
        self.alert.param.update(object=msg or " ", visible=bool(msg))


class TrainCard(StoreView):
    """Train preset or a custom axle table uploaded as CSV (≤ 1 MB)."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        train = self.store.state.train
        self.train = train
        self.kind = pn.widgets.Select.from_param(train.param.kind, name="Train",
                                                 css_classes=["rd-train-kind"])
        self.upload = pn.widgets.FileInput(accept=".csv", name="Custom train CSV",
                                           css_classes=["rd-train-upload"])
        self.alert = _alert("rd-train-error")
        self.upload.param.watch(self._on_upload, "value")
        self.store.state.param.watch(self._on_error, "errors")
        self._layout = card(
            "Train", self.kind, self.upload,
            pn.pane.Markdown("Custom CSV: columns `x` (m behind the first axle) and `load` (kN), "
                             "at most 1 MB.", styles={"font-size": "0.8em"}), self.alert)

    def _on_upload(self, event: Any) -> None:
        if event.new:
            guarded(lambda: self.train.set_custom_csv(event.new), self.alert)()

    def _on_error(self, *_: Any) -> None:
        msg = self.store.state.errors.get("train", "")
        self.alert.param.update(object=f"Train: {msg}" if msg else " ", visible=bool(msg))


def served_document() -> Any:
    """The session's Bokeh document when served (its event loop runs the callbacks), else
    None."""
    doc = pn.state.curdoc
    return doc if doc is not None and doc.session_context is not None else None


class SpeedSlider(pn.widgets.FloatSlider):
    """Panel's ``FloatSlider`` whose moves the server handles at once.

    Served, Panel holds every change the browser reports for 50 ms before processing it
    (``Syncable._debounce``: a timeout callback per batch of changes) unless the property is
    one of the widget's ``_priority_changes``, which are processed on the next turn of the
    event loop (Panel's Tabulator lists its ``data`` there for its edit events). A speed move
    sends ``value`` and ``value_throttled`` together, already throttled by the browser, and the
    50 ms were the largest single wait between the key press and the submission (measured in
    the browser: the first reply to a move came 75–85 ms after it, 50 ms of it this hold).
    Panel has no public setting for it; its own class-level list is the one switch.

    Nor do its moves count for Panel's busy state (``_busy__ignore``, the class-level list of
    "property changes that should not trigger busy indicator"): the template shows no busy
    indicator (``busy_indicator=None``) and the slider's callbacks only submit (the store's
    own "computing…" status says when the worker computes), yet Panel's busy counter (a
    validated list parameter set twice per event, two events per move) cost ~3 ms of the
    session thread before every speed submission (py-spy of the served app)."""

    _priority_changes: ClassVar[list[str]] = ["value", "value_throttled"]
    _busy__ignore: ClassVar[list[str]] = ["value", "value_throttled"]


class SpeedHandle:
    """Keeps a speed slider's handle and the input model's ``speed_kmh`` one value.

    The handle's releases (``value_throttled``) set the speed; every speed that did not come
    from this handle (typed, lesson, upload, the other slider) is pushed to it. Bokeh sends only
    changes and never echoes the browser's own change back, so two cases need care:

    - the push compares with the handle's ``value`` only: ``value_throttled`` keeps the last
      *user* release and is stale after a push (released at 185 km/h, an upload pushed 120,
      then 185 typed: no push, the handle showed 120 while 185 was computed);
    - a value the browser sent before a push reached it is computed, while the browser then
      shows the pushed speed (an arrow key 120 → 121 during an upload to 160: 121 computed,
      160 shown). For :data:`SLIDER_RESYNC_S` after a push (served: until the closing
      callback the push scheduled has run, see :meth:`_open_window`) every reported value is
      sent back,
      so the last word the browser hears is the speed in use. An echo of the handle's own
      value can pull back a handle the user has moved on since; so an echo opens a window of
      its own, and the later releases are echoed too, until the last one.
    """

    def __init__(self, slider: pn.widgets.FloatSlider, state: Any) -> None:
        self.slider, self.state = slider, state
        self._from_handle = False
        self._pushed_at = -math.inf  # time.monotonic() of the last push (without a server)
        self._pushes = 0  # pushes so far; a window closes only if no later push reopened it
        self._window_open = False  # served: open from a push until its closing callback ran
        self._behind = False  # a speed arrived while the slider was hidden: pushed when shown
        slider.param.watch(self._on_value, "value")
        slider.param.watch(self._on_release, "value_throttled")
        slider.param.watch(self._on_visible, "visible")
        state.param.watch(self._on_speed, "speed_kmh")

    def _on_value(self, event: Any) -> None:
        self.state.speed_events_at["value"] = time.perf_counter()

    def _on_release(self, event: Any) -> None:
        if event.new is None:
            return
        self.state.speed_events_at["release"] = time.perf_counter()
        self._from_handle = True
        try:
            # What the new speed changes on the page at once (the typed speed, the status
            # card, ...) goes in one message: Panel sends each pane's change as a message of
            # its own outside a hold (two per move, each serialised against every model of
            # the document and applied by the page in a task of its own). The resend below
            # stays outside: combined, its nudge and return would cancel out.
            with page_changes(pn.state.curdoc):
                self.state.speed_kmh = float(event.new)
        finally:
            self._from_handle = False
        if self._window_open or time.monotonic() - self._pushed_at < SLIDER_RESYNC_S:
            self._resend(float(event.new))
            # An echo is a push too: it reaches the browser after the user's later moves and
            # pulls the handle back, so the releases sent before it arrived must be echoed as
            # well, even once the first push's window has closed (typed 120, keys 119 … 116:
            # the handle stayed at 118 while 116 was computed)
            self._open_window()

    def _open_window(self) -> None:
        """Open the resend window at a push. Served, it is closed by a callback the push
        schedules on the session's event loop :data:`SLIDER_RESYNC_S` later, followed by one
        more turn of the loop: a release that reached the server before the window closes is
        handled before it, however long the loop was held up (an upload, a publication). A
        clock read at the release could close it while such a release still waited in the
        queue. Without a server: the clock."""
        self._pushes += 1
        doc = served_document()
        if doc is None:
            self._pushed_at = time.monotonic()
            return
        self._window_open = True
        push = self._pushes

        def close() -> None:
            if self._pushes == push:  # a later push keeps its own window open
                self._window_open = False

        doc.add_timeout_callback(lambda: doc.add_next_tick_callback(close),
                                 int(SLIDER_RESYNC_S * 1000))

    def _resend(self, value: float) -> None:
        """Send ``value`` to the browser's handle although the server's model holds it already
        (Bokeh sends only changes: a nudge of 1e-6 km/h and back; the browser ends on
        ``value``). A new float object: Panel drops an update whose value *is* the object
        the browser sent (its guard against echoing a change still in flight)."""
        self.slider.value = value - 1e-6 if value > self.slider.start else value + 1e-6
        self.slider.value = float(np.float64(value))

    def _on_speed(self, event: Any) -> None:
        if self._from_handle:
            return
        if not self.slider.visible:
            # a hidden handle (the presenter's large slider while presenter mode is off) cannot
            # be moved and shows nothing: it takes the speed when shown, not at every move of
            # the other slider (a message to the page and a timer each)
            self._behind = True
            return
        self._push(event.new)

    def _on_visible(self, event: Any) -> None:
        if event.new and self._behind:
            self._behind = False
            self._push(self.state.speed_kmh)

    def _push(self, speed_kmh: float) -> None:
        new = float(np.clip(speed_kmh, self.slider.start, self.slider.end))
        if new != self.slider.value:
            self.slider.value = new
            self._open_window()


class SpeedCard(StoreView):
    """Speed (slider and typed), v/c_min, solver choice and the finite run (Run, Cancel,
    percentage with a time estimate)."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        st = self.store.state
        lo, hi = SLIDER_RANGE_KMH
        self.slider = SpeedSlider(name="Speed (km/h)", start=lo, end=hi, step=1.0,
                                  value=float(np.clip(st.speed_kmh, lo, hi)),
                                  css_classes=["rd-speed"], sizing_mode="stretch_width")
        self.handle = SpeedHandle(self.slider, st)
        self.typed = pn.widgets.FloatInput.from_param(st.param.speed_kmh, name="Line speed "
                                                      "(km/h)", step=1.0, width=140,
                                                      css_classes=["rd-speed-typed"])
        # set directly, as the freshness tags (changes at every slider move; see TagPane)
        self.info = TagPane("", css_classes=["rd-speed-info"], margin=(0, 10))
        self.frame = PaneFrame("speed_info", self.info, sizing_mode="stretch_width")
        self.frames = [self.frame]
        self.method = pn.widgets.RadioButtonGroup.from_param(st.param.method)
        self.coupling = pn.widgets.Select.from_param(st.param.coupling, name="Soil coupling")
        self.f_max = pn.widgets.FloatInput.from_param(st.param.f_max, name="f_max (Hz)")
        self.observation_x = pn.widgets.FloatInput.from_param(
            st.param.observation_x, name="Observation point, finite solver (m)")
        self.run = pn.widgets.Button(name="Run finite solver", button_type="primary",
                                     css_classes=["rd-run"])
        self.cancel = pn.widgets.Button(name="Cancel", button_type="warning",
                                        css_classes=["rd-cancel"], visible=False)
        self.run.on_click(lambda e: self.store.run_finite())
        self.cancel.on_click(lambda e: self.store.cancel())
        self.progress = pn.indicators.Progress(value=0, max=100, visible=False,
                                               sizing_mode="stretch_width", bar_color="primary")
        self.progress_text = pn.pane.Markdown("", css_classes=["rd-progress-text"],
                                              margin=(0, 10))
        st.param.watch(self._on_run_state, "method")
        self.store.param.watch(self._on_run_state, ["finite_running", "progress",
                                                    "progress_text"])
        self._on_run_state()
        self._layout = card("Speed and solver", self.slider, self.typed, self.frame.layout,
                            self.method, pn.Row(self.run, self.cancel), self.progress,
                            self.progress_text, self.coupling, self.f_max, self.observation_x)
        if self.store.result is not None:
            self.render(self.store.result)
        self.mark()

    def _on_run_state(self, *_: Any) -> None:
        running = self.store.finite_running
        self.run.disabled = running or self.store.state.method != "finite"
        self.cancel.visible = running
        self.progress.param.update(visible=running, value=int(100 * self.store.progress))
        self.progress_text.object = self.store.progress_text if (
            running or self.store.progress_text == "cancelled") else ""

    def render(self, result: CaseResult) -> None:
        """v/c_min of ``result``: the governing ratio of the speed to the soil's slowest wave
        (c_min comes with the critical-speed estimates: not from a first result)."""
        if "critical" in result.pending:
            return
        v = result.inputs.speed
        cmin = result.c_min
        soil = result.inputs.soil
        if math.isfinite(cmin) and cmin > 0:
            crs = [lay.cr for lay in soil.layers]
            txt = (f"v = {ms_to_kmh(v):.0f} km/h · <b>v/c_min = {v / cmin:.2f}</b> (c_min = "
                   f"{ms_to_kmh(cmin):.0f} km/h: minimum phase velocity of the soil's "
                   f"fundamental mode) · v/c_R of the softest layer {v / min(crs):.2f}")
        else:
            txt = f"v = {ms_to_kmh(v):.0f} km/h (spring bed: no waves, no c_min)"
        self.info.object = f"<p style='margin:0.3em 0'>{txt}</p>"  # (numbers only: no escape)
        self.frame.shown = result


def _rounded(seconds: float) -> float | None:
    return round(seconds, 4) if math.isfinite(seconds) else None


class StatusCard(StoreView):
    """Server status: sessions, updates, timings, cache and soil-kernel counters, and the
    fingerprint of the inputs on screen (``.rd-inputs-fp``)."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        # a Bokeh Div set directly: refreshed twice per slider move (see TagPane)
        self.html = TagPane("", css_classes=["rd-status"])
        self.store.param.watch(lambda *e: self.refresh(), ["busy", "error", "updates"])
        self._layout = card("Server status", self.html)
        self.refresh()

    def status(self) -> dict[str, Any]:
        """The numbers shown (and read by tests and the benchmark)."""
        with SESSIONS_LOCK:
            n = len(SESSIONS)
        st = self.store
        return {"sessions": n, "updates": st.updates, "busy": st.busy,
                "errors": dict(st.state.errors),
                "inputs": st.inputs.fingerprint if st.inputs is not None else "",
                "result": st.result.fingerprint if st.result is not None else "",
                "last_compute_s": round(st.last_seconds, 4)
                if math.isfinite(st.last_seconds) else None,
                # seconds from the submission of the latest inputs (benchmark, tests)
                "table_ready_s": _rounded(st.table_ready_seconds),
                "computed_s": _rounded(st.computed_seconds),
                "served_s": _rounded(st.served_seconds),
                "first_result_s": _rounded(st.first_seconds),
                # the server part of the latest submission, split (seconds after it): a worker
                # starts; the moving solve is done; the complete result is computed; its
                # publication starts on the session thread; every view has rendered
                "split_s": {"worker_start": _rounded(st.worker_seconds),
                            "moving_done": _rounded(
                                st.worker_seconds + st.result.timings.get("table", math.nan)
                                if st.result is not None else math.nan),
                            "computed": _rounded(st.computed_seconds),
                            "publication_start": _rounded(st.publication_seconds),
                            "served": _rounded(st.served_seconds),
                            # when the submission came from a slider: its value and release
                            # events' arrival on the server (negative: before the submission)
                            **self._slider_split()},
                "products_s": {k: round(v, 3) for k, v in st.result.timings.items()}
                if st.result is not None else {},
                # the garbage collector's idle passes so far (rail_dyn.dashboard.heap)
                "heap": HEAP.stats(),
                **compute.cache_stats()}

    def _slider_split(self) -> dict[str, float | None]:
        """Seconds from the submission back to the slider events that made it (the latest
        ``value`` and release events, if the release came at most 1 s before the submission;
        else None)."""
        at = self.store.state.speed_events_at
        sub = self.store.submitted_at
        release = at.get("release", math.nan)
        if not (math.isfinite(sub) and 0.0 <= sub - release < 1.0):
            return {"slider_value": None, "slider_release": None}
        value = at.get("value", math.nan)
        return {"slider_value": _rounded(value - sub) if 0.0 <= release - value < 1.0 else None,
                "slider_release": _rounded(release - sub)}

    def refresh(self) -> None:
        """Redraw the status."""
        s = self.status()
        cache = s["cache"]
        text = (f"inputs <b class='rd-inputs-fp' data-fp='{s['inputs']}'>{s['inputs']}</b>"
                f" · {'computing…' if s['busy'] else 'idle'} · {s['sessions']} session(s) · "
                f"{s['updates']} results<br>last computation "
                f"{s['last_compute_s'] if s['last_compute_s'] is not None else '–'} s · "
                f"cache {cache['hits']} hits / {cache['computations']} computations, "
                f"{cache['bytes'] / 1e6:.1f} MB · soil kernel {s['kernel_points']:,} points")
        self.html.object = (f"<div class='rd-status-data' style='font-size:0.75em' "
                            f"data-status='{html.escape(json.dumps(s))}'>{text}</div>")

    def _on_inputs(self, event: param.parameterized.Event) -> None:
        self.refresh()
