"""The Measurements tab: measured traces beside computed ones, in the Live tab's train frame.

Top: the Ledsgaard traces (Madshus & Kaynia 2000, digitised; 70 and 185 km/h) with the moving
solver's deflection at the same speeds on the Ledsgaard site with the *current* track and train,
so changing the track model shows how the comparison moves. Distances are x′ = distance from
the leading axle, the train moving towards +x (the axles behind at x′ < 0) — as in the Live
tab's snapshot.

Bottom: the user's own trace (CSV: distance or time, displacement; ≤ 1 MB; a malformed file
gets a message naming the line and column) beside the deflection computed for the current
inputs at the line speed.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
from typing import Any

import holoviews as hv
import numpy as np
import panel as pn

from ... import plots, presets
from ...units import kmh_to_ms, ms_to_kmh
from .. import compute
from ..measurements import MAX_BYTES, MeasuredTrace, MeasurementFileError, parse_measured_trace
from ..store import CaseResult
from .base import PaneFrame, StoreView
from .live import live_opts

log = logging.getLogger("rail_dyn.dashboard")

MEASURED_SPEEDS_KMH = (70.0, 185.0)

UPLOAD_HELP = (
    "**Your measurement** (CSV, ≤ 1 MB): a header line and two columns — distance `x_m` (or "
    "time `t_s` at a fixed sensor) and displacement `w_mm` (mm, or `w_m` in metres, upward "
    "positive). Time becomes distance behind the leading axle at the line speed (x′ = −v·t, the "
    "leading axle passing at t = 0). Lines starting with `#` are comments.")


def ledsgaard_computed(inputs: Any) -> dict[float, tuple[np.ndarray, np.ndarray]]:
    """Moving-solver profiles (x′ m, displacement m) on the Ledsgaard site with the track,
    train and solver options of ``inputs`` at the measured speeds (cached, shared)."""
    site = presets.site("ledsgaard")
    out = {}
    for v in MEASURED_SPEEDS_KMH:
        case = dataclasses.replace(inputs, soil=site, speed=kmh_to_ms(v), method="moving")
        key = ("dashboard.measurements", case.case_key(), case.speed)
        res = compute.cached(key, lambda case=case: compute.run_case(case, method="moving"))
        out[v] = (np.asarray(res.profile_x), np.asarray(res.profile))
    return out


class MeasurementsView(StoreView):
    """Ledsgaard measured versus computed; the user's upload versus computed."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self._lock = threading.Lock()
        self._key: Any = None
        self.trace: MeasuredTrace | None = None
        self.ledsgaard_pipe = hv.streams.Pipe(data=None)
        self.upload_pipe = hv.streams.Pipe(data=None)

        def ledsgaard(data: dict | None) -> hv.Overlay:
            return plots.measured_traces(data)

        def upload(data: dict | None) -> hv.Overlay:
            if data is None:
                return plots.uploaded_vs_computed([], [])
            tr = data["trace"]
            return plots.uploaded_vs_computed(
                data["x"], data["u"], speed_kmh=data["speed_kmh"],
                measured_x=() if tr is None else tr.x_prime,
                measured_mm=() if tr is None else tr.w_mm,
                measured_label="your measurement" if tr is None else tr.label)

        self.dm_ledsgaard = hv.DynamicMap(ledsgaard, streams=[self.ledsgaard_pipe]).opts(
            *live_opts())
        self.dm_upload = hv.DynamicMap(upload, streams=[self.upload_pipe]).opts(*live_opts())
        self.frame_ledsgaard = PaneFrame("measured", pn.pane.HoloViews(
            self.dm_ledsgaard, linked_axes=False, sizing_mode="stretch_width"),
            sizing_mode="stretch_width")
        self.frame_upload = PaneFrame("uploaded", pn.pane.HoloViews(
            self.dm_upload, linked_axes=False, sizing_mode="stretch_width"),
            sizing_mode="stretch_width")
        # The Ledsgaard pane is computed off the loop after each new case (cold soil table:
        # seconds), so this view tags it itself when its data arrive (see :meth:`mark`).
        self.frames = [self.frame_upload]
        self.file = pn.widgets.FileInput(accept=".csv,.txt", label="Measured trace CSV",
                                         css_classes=["rd-up-measurement"])
        self.sign = pn.widgets.Select(
            label="Distance column", css_classes=["rd-measurement-sign"],
            options={"train frame (as the Live tab: behind the train < 0)": "train_frame",
                     "positive behind the leading axle (as the Ledsgaard files)":
                         "behind_positive"})
        self.alert = pn.pane.Alert(" ", alert_type="danger", visible=False,
                                   css_classes=["rd-measurement-error"])
        self.info = pn.pane.HTML("", css_classes=["rd-measurement-info"])
        self.file.param.watch(self._on_file, "value")
        self.sign.param.watch(lambda e: self._reparse(), "value")
        self._data: bytes | None = None
        self._layout = pn.Column(
            pn.pane.Markdown("Distance from the leading axle x′, the train moving towards +x "
                             "(the Live tab's frame). Dashed: measured at Ledsgaard; solid: "
                             "computed on the Ledsgaard site with the current track and train.",
                             sizing_mode="stretch_width"),
            self.frame_ledsgaard.layout,
            pn.pane.Markdown(UPLOAD_HELP, sizing_mode="stretch_width"),
            pn.Row(self.file, self.sign), self.alert, self.info, self.frame_upload.layout,
            sizing_mode="stretch_width")
        if self.store.result is not None:
            self.render(self.store.result)
        self.mark()

    # ------------------------------------------------------------------ results
    def render(self, result: CaseResult) -> None:
        """Computed overlays for ``result``'s inputs (the Ledsgaard ones off the event loop)."""
        self._send_upload(result)
        key = result.inputs.case_key()
        if key == self._key:
            self.frame_ledsgaard.shown = result
            return
        self._key = key

        def work() -> None:
            try:
                data = ledsgaard_computed(result.inputs)
            except Exception:  # shown as a stale pane; the detail goes to the log
                log.exception("computed Ledsgaard traces failed")
                return

            def show() -> None:  # on the session thread (the page's models live there)
                with self._lock:
                    if self._key != key:
                        return
                    self.ledsgaard_pipe.send(data)
                    self.frame_ledsgaard.shown = result
                    self.frame_ledsgaard.mark(self.store)

            self.store.dispatch(show)

        compute.EXECUTOR.submit(work)

    def _send_upload(self, result: CaseResult | None) -> None:
        if result is None:
            return
        res = result.moving
        self.upload_pipe.send({"x": res.profile_x, "u": res.profile, "trace": self.trace,
                               "speed_kmh": float(ms_to_kmh(result.inputs.speed))})
        self.frame_upload.shown = result

    # ------------------------------------------------------------------ upload
    def load(self, data: bytes, name: str = "upload") -> MeasuredTrace | None:
        """Read an uploaded trace (errors shown next to the upload; the old trace stays)."""
        self._data, self._name = data, name
        return self._reparse()

    def _reparse(self) -> MeasuredTrace | None:
        if self._data is None:
            return None
        if len(self._data) > MAX_BYTES:
            self.alert.param.update(object=f"Measurement not loaded: the file is larger than "
                                           f"1 MB ({len(self._data)} bytes).", visible=True)
            return None
        try:
            trace = parse_measured_trace(self._data, name=self._name,
                                         speed=self.store.state.speed,
                                         distance_sign=self.sign.value)
        except MeasurementFileError as err:
            self.alert.param.update(object=f"Measurement not loaded: {err}", visible=True)
            return None
        self.trace = trace
        self.alert.visible = False
        self.info.object = (f"<div data-points='{trace.x_prime.size}' style='font-size:0.85em'>"
                            f"{trace.x_prime.size} samples from {trace.label}; x′ from "
                            f"{trace.x_prime.min():.1f} to {trace.x_prime.max():.1f} m, "
                            f"displacement {trace.w_mm.min():.2f} … {trace.w_mm.max():.2f} mm"
                            f"</div>")
        self._send_upload(self.store.result)
        self.mark()
        return trace

    def _on_file(self, event: Any) -> None:
        if not event.new:
            return
        try:
            self.load(event.new, self.file.filename or "upload")
        except Exception:  # never only in the log
            log.exception("measurement upload failed")
            self.alert.param.update(object="Measurement not loaded: the file could not be read "
                                           "(details in the server log).", visible=True)

    def mark(self) -> None:
        """Refresh the tags: the upload pane by the store's rule, the Ledsgaard pane
        "current" once its traces belong to the current inputs' case (track, train, solver
        options — the speeds are fixed at 70 and 185 km/h), "updating…" while computed."""
        super().mark()
        shown = self.frame_ledsgaard.shown
        inputs = self.store.inputs
        if shown is not None and inputs is not None and \
                shown.inputs.case_key() == inputs.case_key() and not self.store.state.errors:
            self.frame_ledsgaard.shown = self.store.result or shown
        self.frame_ledsgaard.mark(self.store)

    def destroy(self) -> None:
        """Drop cached frames and stream subscribers (the page closed)."""
        for dm in (self.dm_ledsgaard, self.dm_upload):
            dm.data.clear()
        self.ledsgaard_pipe.clear()
        self.upload_pipe.clear()


__all__ = ["MeasurementsView", "ledsgaard_computed"]
