"""The Ground tab: vibration of the ground surface beside the track (issue 12).

From the store's latest complete result it takes the *inputs* (soil, track, train, speed,
coupling, f_max), computes :func:`rail_dyn.ground.ground_response` and the receivers on the
dashboard's executor — never on the event loop — and shows, tagged with that result's
fingerprint: the surface field in the train frame (mirrored in y, axles, Mach lines), the
velocity histories at the receivers and PPV / MTVV versus distance. Receiver distances (m) and
the field quantity are set by the user; a bad distance list is named next to its input and the
last valid plots stay. Exports: CSV of the receiver table and of the field (SI columns); PNG
from each plot's toolbar. A newer request supersedes an older one (its result is dropped).
"""

from __future__ import annotations

import html
import io
import logging
import threading
from typing import Any

import holoviews as hv
import numpy as np
import pandas as pd
import panel as pn
import param

from ...ground import ground_response
from ...ground import plots as gplots
from ...ground.cli import parse_distances
from ...ground.field import QUANTITIES, GroundInputError
from ...ground.receivers import receiver_table
from ...soil.layers import SoilProfile
from ..compute import EXECUTOR
from ..store import CaseResult
from .base import PaneFrame, StoreView

log = logging.getLogger("rail_dyn.dashboard")

DEFAULT_DISTANCES = "0,5,10,20,40"
FIELD_NX, FIELD_NY = 256, 64
AHEAD, BEHIND = 50.0, 150.0
LEGEND_ROW = 40
"""px of plot height for the legend row below each frame (rail_dyn.ground.plots.LEGEND_BELOW):
the frames keep the heights they had with the legend inside them."""
PLOT_OPTS = dict(responsive=True, height=300 + LEGEND_ROW, show_grid=True, framewise=True)
FIELD_HEIGHT = 380 + LEGEND_ROW
WINKLER_TEXT = ("**No ground field on a Winkler bed.** Independent springs carry no waves to "
                "the ground beside the track; choose a layered soil to see the surface field.")


def ground_opts() -> tuple:
    """Plot options of the tab (axis ranges follow each new frame)."""
    # the colour bar on every frame: a plot gets one only if its first frame (the empty
    # placeholder) has one, and the field's colour scale is unreadable without it
    return (hv.opts.Image(responsive=True, height=FIELD_HEIGHT, framewise=True,
                          colorbar=True),
            hv.opts.Curve(**PLOT_OPTS), hv.opts.Scatter(framewise=True),
            hv.opts.Path(framewise=True), hv.opts.Overlay(framewise=True))


class GroundView(StoreView):
    """Surface field, receiver histories and PPV versus distance of the current inputs.

    ``shown`` is False while the tab is not on screen (``create_app`` follows the tabs): the
    field (tenths of a second of CPU per result) is then not computed for every slider move; it
    is computed for the latest result when the tab is opened."""

    shown = param.Boolean(default=True, doc="The tab is on screen (compute the field).")

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self.param.watch(self._on_shown, "shown")
        self._lock = threading.Lock()
        self._token = 0
        self._request: tuple | None = None
        self.computed: dict[str, Any] | None = None   # the last published data (for exports)
        self.distances = pn.widgets.TextInput(name="Receiver distances from the centre line (m)",
                                              value=DEFAULT_DISTANCES, width=320,
                                              css_classes=["rd-ground-distances"])
        self.quantity = pn.widgets.Select(name="Field quantity", options=list(QUANTITIES),
                                          value="displacement", width=160,
                                          css_classes=["rd-ground-quantity"])
        self.alert = pn.pane.Alert(" ", alert_type="danger", visible=False,
                                   css_classes=["rd-ground-error"])
        self.note = pn.pane.Markdown(WINKLER_TEXT, visible=False, css_classes=["rd-ground-note"])
        self.status = pn.pane.HTML("", css_classes=["rd-ground-status"])
        self.pipes = {k: hv.streams.Pipe(data=None) for k in ("field", "histories", "ppv")}
        dm = {"field": hv.DynamicMap(self._field, streams=[self.pipes["field"]]),
              "histories": hv.DynamicMap(self._histories, streams=[self.pipes["histories"]]),
              "ppv": hv.DynamicMap(self._ppv, streams=[self.pipes["ppv"]])}
        self.dm = {k: v.opts(*ground_opts()) for k, v in dm.items()}
        self.panes = {k: pn.pane.HoloViews(v, linked_axes=False, sizing_mode="stretch_width")
                      for k, v in self.dm.items()}
        self.frame = {k: PaneFrame(f"ground_{k}", p, sizing_mode="stretch_width")
                      for k, p in self.panes.items()}
        self.frames = list(self.frame.values())
        self.dl_receivers = pn.widgets.FileDownload(
            callback=lambda: self.csv("receivers"), filename="ground_receivers.csv",
            label="ground_receivers.csv", button_type="light",
            css_classes=["rd-dl-ground-receivers"])
        self.dl_field = pn.widgets.FileDownload(
            callback=lambda: self.csv("field"), filename="ground_field.csv",
            label="ground_field.csv", button_type="light", css_classes=["rd-dl-ground-field"])
        self.distances.param.watch(self._on_control, "value")
        self.quantity.param.watch(self._on_control, "value")
        f = self.frame
        self._layout = pn.Column(
            pn.Row(self.distances, self.quantity, self.dl_receivers, self.dl_field),
            self.alert, self.note, self.status, f["field"].layout,
            pn.Row(f["histories"].layout, f["ppv"].layout), sizing_mode="stretch_width")
        if self.store.result is not None:
            self.render(self.store.result)
        self.mark()

    # ------------------------------------------------------------------ plot callbacks
    @staticmethod
    def _field(data: dict | None) -> hv.Overlay:
        if data is None:
            return hv.Overlay([hv.Image(np.zeros((2, 2)), kdims=[gplots.X_TRAIN, gplots.Y_LAT])])
        return gplots.field_image(data["response"], data["soil"])

    @staticmethod
    def _histories(data: dict | None) -> hv.Overlay:
        return gplots.receiver_histories([] if data is None else data["histories"])

    @staticmethod
    def _ppv(data: dict | None) -> hv.Overlay:
        empty = pd.DataFrame({"y_m": [], "ppv_m_s": [], "mtvv_m_s": []})
        return gplots.ppv_vs_distance(empty if data is None else data["table"])

    # ------------------------------------------------------------------ requests
    def _on_control(self, event: Any) -> None:
        if self.store.result is not None:
            self.render(self.store.result)

    def _on_shown(self, event: Any) -> None:
        if event.new and self.store.result is not None:
            self.render(self.store.result)

    def render(self, result: CaseResult) -> None:
        """Queue the ground computation of ``result``'s inputs (returns at once)."""
        try:
            distances = parse_distances(self.distances.value)
        except GroundInputError as err:
            self.alert.object = f"Receiver distances: {err.reason}"
            self.alert.visible = True
            return
        self.alert.visible = False
        inputs = result.inputs
        if not isinstance(inputs.soil, SoilProfile):
            with self._lock:
                self._token += 1          # drop any running computation of a layered soil
                self._request = None
            with pn.io.hold():
                for pipe in self.pipes.values():
                    pipe.send(None)
                self.computed = None
                for frame in self.frames:
                    frame.shown = result
                self.note.visible = True
                self.status.object = ""
            self.mark()
            return
        self.note.visible = False
        if not self.shown:
            return  # computed when the tab is opened (its panes say "updating…" meanwhile)
        # the first result of a new case and the complete one share a fingerprint and the
        # moving inputs of the field: one computation, whose panes then carry the complete one
        request = (result.fingerprint, result.coarse, tuple(distances), self.quantity.value)
        with self._lock:
            if request == self._request:
                if self.computed is not None and \
                        self.computed["fingerprint"] == result.fingerprint:
                    for frame in self.frames:
                        frame.shown = result
                    self.mark()
                return
            self._request = request
            self._token += 1
            token = self._token
        self.status.object = "<i>computing the ground field…</i>"
        EXECUTOR.submit(self._compute, result, distances, self.quantity.value, token)

    def _current(self, token: int) -> bool:
        with self._lock:
            return token == self._token

    def _compute(self, result: CaseResult, distances: list[float], quantity: str,
                 token: int) -> None:
        """Worker thread: the field, histories and table of one snapshot; published only if no
        newer request arrived meanwhile."""
        try:
            inputs = result.inputs
            length = float(inputs.train.length)
            x = np.linspace(-length - BEHIND, AHEAD, FIELD_NX)
            y = np.linspace(0.0, max(max(distances), 10.0), FIELD_NY)
            g = ground_response(inputs.soil, inputs.track, inputs.train, inputs.speed, x=x,
                                y=y, quantity=quantity, coupling=inputs.coupling,
                                f_max=inputs.f_max)
            if not self._current(token):
                return
            histories = [g.history(d, quantity="velocity") for d in distances]
            table = receiver_table(g, distances)
        except Exception as err:  # engine failure: message on the page, detail in the log
            log.exception("ground computation failed for inputs %s", result.fingerprint)

            def failed(err: Exception = err) -> None:
                if self._current(token):
                    self.status.object = f"<b>ground field failed:</b> {html.escape(str(err))}"

            self.store.dispatch(failed)
            return

        def publish() -> None:  # on the session thread (the page's models live there)
            if not self._current(token):
                return
            try:
                self._publish(result, g, histories, table)
            except Exception:  # a failed page update must not vanish inside the executor
                log.exception("ground view update failed for inputs %s", result.fingerprint)
                self.status.object = "<b>Showing the ground field failed</b>; the server log " \
                                     "has the details."

        if self._current(token):
            self.store.dispatch(publish)

    def _publish(self, result: CaseResult, g: Any, histories: list, table: pd.DataFrame) -> None:
        latest = self.store.result
        if latest is not None and latest.fingerprint == result.fingerprint:
            result = latest  # the complete result arrived while the field was computed
        with pn.io.hold():
            self.pipes["field"].send({"response": g, "soil": result.inputs.soil})
            self.pipes["histories"].send({"histories": histories})
            self.pipes["ppv"].send({"table": table})
            self.computed = {"response": g, "table": table, "fingerprint": result.fingerprint}
            for frame in self.frames:
                frame.shown = result
            self.status.object = ""
        self.mark()

    # ------------------------------------------------------------------ export
    def datasets(self) -> dict[str, pd.DataFrame]:
        """The plotted data of the last published computation, SI units in the column names."""
        if self.computed is None:
            return {}
        g = self.computed["response"]
        xx, yy = np.meshgrid(g.x, g.y)
        unit = {"m": "m", "m/s": "m_s", "m/s²": "m_s2"}[g.unit]
        field = pd.DataFrame({"x_m": xx.ravel(), "y_m": yy.ravel(),
                              f"{g.quantity}_{unit}": g.values.ravel()})
        return {"receivers": self.computed["table"], "field": field}

    def csv(self, kind: str) -> io.StringIO:
        """One dataset as CSV (empty before the first result)."""
        frame = self.datasets().get(kind, pd.DataFrame())
        buf = io.StringIO()
        frame.to_csv(buf, index=False)
        buf.seek(0)
        return buf
