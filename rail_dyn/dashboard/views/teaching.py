"""The Live tab with the lecturer's tools: *Pin* a case and overlay it; presenter mode.

- **Pin** keeps the shown result (its snapshot, history, DAF and peak curves) and overlays it,
  grey and dashed, on the live plots while the inputs change — Winkler versus half-space, before
  and after a layer edit. The pinned curves carry their own value dimensions (``u_pinned``,
  ``daf_pinned``, ``u_peak_pinned``) and the bar names the pinned inputs and their fingerprint,
  so what is pinned is never mistaken for what is live.
- **Presenter mode** hides the sidebar and the export/status clutter, enlarges the page (CSS
  zoom 1.3: fonts, plots, canvases alike) and shows a large speed slider in the bar instead.
  The toggle runs in the browser (no round trip) and on the server (the slider's visibility).

:class:`TeachingLiveView` extends :class:`~rail_dyn.dashboard.views.live.LiveView` by
overlaying one more ``DynamicMap`` per plot; the live view's own rendering is unchanged.
"""

from __future__ import annotations

import html
from dataclasses import dataclass
from typing import Any

import holoviews as hv
import numpy as np
import panel as pn
import param

from ... import plots
from ...units import ms_to_kmh, pa_to_mpa
from ..store import CaseResult, Inputs
from .live import LiveView, live_opts
from .sidebar import SpeedHandle, SpeedSlider

PRESENTER_ZOOM = 1.3
PRESENTER_CSS = f"""
body.rd-presenter #sidebar, body.rd-presenter #sidebar-toggle {{display: none !important;}}
body.rd-presenter #main {{zoom: {PRESENTER_ZOOM}; max-width: 100% !important;
                          flex: 1 1 100% !important;}}
"""
PRESENTER_JS = """
const on = source.active;
let st = document.getElementById('rd-presenter-style');
if (!st) {
  st = document.createElement('style');
  st.id = 'rd-presenter-style';
  st.textContent = css;
  document.head.appendChild(st);
}
document.body.classList.toggle('rd-presenter', on);
window.dispatchEvent(new Event('resize'));
"""


def describe_inputs(inputs: Inputs) -> str:
    """A short name of an input snapshot: site (or Winkler k), track, speed, rounded."""
    soil = inputs.soil
    if getattr(soil, "layers", None) is None:
        site = f"Winkler k = {pa_to_mpa(soil.k):.0f} MN/m²"
    else:
        site = getattr(soil, "name", "") or "custom site"
    ei = getattr(inputs.track, "EI", None)
    track = type(inputs.track).__name__ + (f" EI {ei / 1e6:.3g} MN·m²" if ei else "")
    return f"{site}, {track}, {ms_to_kmh(inputs.speed):.0f} km/h"


@dataclass(frozen=True)
class PinnedCase:
    """The plotted data of one result, kept to overlay on later ones (SI arrays)."""

    fingerprint: str
    label: str
    moving_frame: bool
    x: np.ndarray
    u: np.ndarray
    t: np.ndarray
    history: np.ndarray
    speeds: np.ndarray
    daf: np.ndarray
    peak_up: np.ndarray
    peak_down: np.ndarray


def pin_case(result: CaseResult) -> PinnedCase:
    """The pinned copy of ``result``'s plotted data (the shown solver's snapshot at t = 0 and
    history; the sweep's DAF and peaks)."""
    res = result.shown
    if res.is_moving:
        x, u = np.asarray(res.profile_x), np.asarray(res.profile)
    else:
        x, u = np.asarray(res.x), np.asarray(res.snapshot(0.0))
    tab = result.sweep
    return PinnedCase(result.fingerprint,
                      f"pinned {result.fingerprint}: {describe_inputs(result.inputs)}",
                      bool(res.is_moving), x, u, np.asarray(res.history_t),
                      np.asarray(res.history), np.asarray(tab["speed"], float),
                      np.asarray(tab["daf"], float), np.asarray(tab["peak_up"], float),
                      np.asarray(tab["peak_down"], float))


PIN_LEGEND = "pinned case"
"""The pinned curves' legend entry: short, so the legends above the plots keep to one line per
entry; the bar above the plots names the pinned inputs in full."""


# The callbacks' argument is named ``data``: the stream parameter of ``hv.streams.Pipe``.
def _pinned_snapshot(data: PinnedCase | None) -> hv.Curve:
    pin = data
    if pin is None:
        return plots.pinned_overlay([], [], "pinned", vdim=plots.U_PINNED)
    dim = plots.X_PRIME if pin.moving_frame else plots.X
    return plots.pinned_overlay(pin.x, pin.u, PIN_LEGEND, dim=dim, vdim=plots.U_PINNED)


def _pinned_history(data: PinnedCase | None) -> hv.Curve:
    pin = data
    t, h = ((), ()) if pin is None else (pin.t, pin.history)
    return plots.pinned_overlay(t, h, PIN_LEGEND, dim=plots.T,
                                vdim=plots.U_PINNED)


def _pinned_daf(data: PinnedCase | None) -> hv.Curve:
    pin = data
    v, d = ((), ()) if pin is None else (ms_to_kmh(pin.speeds), pin.daf)
    return plots.pinned_overlay(v, d, PIN_LEGEND, dim=plots.V,
                                vdim=plots.DAF_PINNED, scale_mm=False)


def _pinned_peaks(data: PinnedCase | None) -> hv.Overlay:
    pin = data
    label = PIN_LEGEND
    v = () if pin is None else ms_to_kmh(pin.speeds)
    up = plots.pinned_overlay(v, () if pin is None else pin.peak_up, label + " (up)",
                              dim=plots.V, vdim=plots.PEAK_PINNED)
    down = plots.pinned_overlay(v, () if pin is None else pin.peak_down, label + " (down)",
                                dim=plots.V, vdim=plots.PEAK_PINNED)
    return up * down


class TeachingLiveView(LiveView):
    """The live plots with a pinned-case overlay and the presenter-mode bar above them."""

    presenter = param.Boolean(default=False, doc="Presenter mode (large, fewer controls).")

    def __init__(self, **params: Any) -> None:
        self.pin_pipe = hv.streams.Pipe(data=None)
        self.pinned: PinnedCase | None = None
        super().__init__(**params)
        self.pin_button = pn.widgets.Button(label="Pin this case", width=150,
                                            css_classes=["rd-pin"])
        self.unpin_button = pn.widgets.Button(label="Unpin", width=90, disabled=True,
                                              css_classes=["rd-unpin"])
        self.pin_tag = pn.pane.HTML(self._pin_html(), css_classes=["rd-pin-tag"],
                                    sizing_mode="stretch_width", margin=(8, 10))
        self.presenter_toggle = pn.widgets.Toggle(label="Presenter mode", width=150,
                                                  css_classes=["rd-presenter-toggle"])
        self.presenter_toggle.jscallback(value=PRESENTER_JS, args={"css": PRESENTER_CSS})
        self.presenter_toggle.link(self, value="presenter")
        state = self.store.state
        lo, hi = state.param.speed_kmh.bounds
        self.big_speed = SpeedSlider(label="Speed (km/h)", start=20.0,
                                                end=min(hi, 400.0), step=1.0,
                                                value=float(state.speed_kmh), visible=False,
                                                css_classes=["rd-presenter-speed"],
                                                sizing_mode="stretch_width",
                                                stylesheets=[":host {font-size: 1.3em;}"])
        self.big_speed_handle = SpeedHandle(self.big_speed, state)
        self.param.watch(self._on_presenter, "presenter")
        self.pin_button.on_click(lambda e: self.pin())
        self.unpin_button.on_click(lambda e: self.unpin())
        bar = pn.Column(pn.Row(self.pin_button, self.unpin_button, self.presenter_toggle,
                               self.pin_tag, sizing_mode="stretch_width"),
                        self.big_speed, sizing_mode="stretch_width",
                        css_classes=["rd-teaching-bar"])
        self._layout = pn.Column(bar, *self._layout.objects, sizing_mode="stretch_width")

    def _dynamic_maps(self) -> dict[str, hv.DynamicMap]:
        dms = super()._dynamic_maps()
        extra = {"snapshot": _pinned_snapshot, "history": _pinned_history, "daf": _pinned_daf,
                 "peaks": _pinned_peaks}
        # The composed overlay takes the live plots' options again: legends outside, right,
        # empty entries hidden (an unpinned curve lists nothing); no legend on the snapshot
        # and history (the bar names the pinned case).
        legend = {"snapshot": False, "history": False, "daf": True, "peaks": True}
        # Above the plot, in columns: inside it the legend covered the peak-up curve and the
        # modal curves; on the right (the peaks plot's four long entries) it left the plot
        # itself about 100 px wide at the half-page width.
        for name, fn in extra.items():
            pinned = hv.DynamicMap(fn, streams=[self.pin_pipe])
            dms[name] = (dms[name] * pinned).opts(
                *live_opts(), hv.opts.Overlay(show_legend=legend[name],
                                              legend_position="top", legend_cols=2,
                                              hooks=[plots.hide_empty_legend_items]))
        dms["dispersion"] = dms["dispersion"].opts(
            hv.opts.Overlay(legend_position="top", legend_cols=3))
        return dms

    # ------------------------------------------------------------------ pin
    def _pin_html(self) -> str:
        pin = self.pinned
        if pin is None:
            return ("<div class='rd-pinned' data-fp='' style='font-size:0.85em;color:#666'>"
                    "Nothing pinned: <b>Pin</b> keeps the shown case as a grey dashed curve on "
                    "the plots while you change the inputs.</div>")
        return (f"<div class='rd-pinned' data-fp='{pin.fingerprint}' "
                f"style='font-size:0.85em;color:#444'>Grey dashed: "
                f"<b>{html.escape(pin.label)}</b></div>")

    def pin(self) -> PinnedCase | None:
        """Pin the shown result (nothing while none is complete)."""
        result = self.store.result
        if result is None:
            return None
        self.pinned = pin_case(result)
        self.pin_pipe.send(self.pinned)
        self.pin_tag.object = self._pin_html()
        self.unpin_button.disabled = False
        return self.pinned

    def unpin(self) -> None:
        """Remove the pinned overlay."""
        self.pinned = None
        self.pin_pipe.send(None)
        self.pin_tag.object = self._pin_html()
        self.unpin_button.disabled = True

    # ------------------------------------------------------------------ presenter
    def _on_presenter(self, event: param.parameterized.Event) -> None:
        self.big_speed.visible = bool(event.new)

    def destroy(self) -> None:
        """Drop the pinned stream's subscribers too."""
        super().destroy()
        self.pin_pipe.clear()


__all__ = ["PRESENTER_CSS", "PinnedCase", "TeachingLiveView", "describe_inputs", "pin_case"]
