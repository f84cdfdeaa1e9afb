"""The Live tab: deflection snapshot, history, spectrum, DAF and peaks versus speed, and the
dispersion diagram — every pane from one complete result, each with its freshness tag.

Data go through ``hv.streams.Pipe`` s into ``hv.DynamicMap`` s, so the plots update in place
(zoom kept, framewise ranges). A speed change re-sends the case (snapshot, history, spectrum)
and moves the speed marks in place (:meth:`LiveView.move_speed_marks`: only the marks' own
subplots are updated, two numbers or one 50-point line to the page); the DAF, peaks and
dispersion overlays are re-rendered only when their data are other objects (another site).
"""

from __future__ import annotations

import functools
import logging
import math
import threading
from typing import Any

import holoviews as hv
import numpy as np
import pandas as pd
import panel as pn
from bokeh.models import Span

from ... import plots
from ...soil.layers import SoilProfile
from ...units import ms_to_kmh
from ..store import CaseResult
from .base import PaneFrame, StoreView, page_changes
from .inplace import drawn_plots, plan_update, source_columns, with_layer_data
from .map_update import plan_map_update

log = logging.getLogger("rail_dyn.dashboard")

PLOT_OPTS = dict(responsive=True, height=300, tools=["hover"], show_grid=True)
NORM = dict(framewise=True)  # (axiswise=True stops framewise ranges updating here)
LEDSGAARD_NAMES = ("ledsgaard", "ledsgaard_thesis_table1")

WINKLER_DISPERSION_TEXT = (
    "**No dispersion diagram on a Winkler bed.** A bed of independent springs carries no "
    "waves: there are no soil modes and no wave speeds to draw. The only critical speed is that "
    "of the beam on springs, v_cr = (4·k·EI/m²)^¼ (the headline). Choose the layered ground "
    "to see the f–k diagram.")


NO_SWEEP = pd.DataFrame({"speed": [], "daf": [], "peak_up": [], "peak_down": []})
"""The empty strain-compatible sweep of a linear soil (its curves drawn empty)."""


AXIS_BORDER_PX = 72
"""Fixed minimum left border (px) of the live line plots: room for the y axis's tick labels and
its label. Bokeh sizes the border to the widest tick label; a speed move that changes the
labels of a plot (its y range, framewise) otherwise changed the plot's inner width by a few
pixels (426 ↔ 432 px, measured), and the page re-ran its layout and sent the new width back
after every move. Bokeh's ``min_border_left`` through HoloViews' ``backend_opts``."""


def with_options(clone: Any, drawn: Any, options: dict[str, Any]) -> Any:
    """``clone`` (:func:`.inplace.with_layer_data` of ``drawn``: it shares the drawn element's
    options) with those of ``options`` that differ from the drawn element's plot options; a
    title on an overlay is set with :func:`rail_dyn.plots.titled` (on it and on its first
    layer, as the plot functions do). Each ``.opts`` call builds the element's options anew
    (~1 ms), so an unchanged option (the history's title on a speed move, the spectrum's
    round axis until the peak crosses a round number) is not set again."""
    current = hv.Store.lookup_options("bokeh", drawn, "plot").kwargs
    changed = {k: v for k, v in options.items() if not _same_option(current.get(k), v)}
    title = changed.pop("title", None)
    if title is not None:
        clone = (plots.titled(clone, title) if isinstance(clone, hv.Overlay)
                 else clone.opts(title=title))
    return clone.opts(**changed) if changed else clone


def _same_option(a: Any, b: Any) -> bool:
    """Equal option values, NaN equal to NaN (HoloViews' unset range is ``(nan, nan)``)."""
    if isinstance(a, tuple) and isinstance(b, tuple) and len(a) == len(b):
        return all(_same_option(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def live_opts() -> tuple:
    """Options of every live plot: axis ranges follow each new frame (framewise); a fixed
    left border (:data:`AXIS_BORDER_PX`)."""
    border = {"backend_opts": {"plot.min_border_left": AXIS_BORDER_PX}}
    return (hv.opts.Curve(**PLOT_OPTS, **NORM, **border), hv.opts.Scatter(**NORM),
            hv.opts.Overlay(**NORM, **border), hv.opts.Image(responsive=True, height=380,
                                                             tools=["hover"], **NORM))


GUIDE_SEPARATOR = " = "
"""Between a wave-speed guide's name and its value in its legend label ("c_S (softest layer) =
148 km/h", :func:`rail_dyn.plots.dispersion_diagram`)."""


def stable_guide_labels(diagram: hv.Overlay) -> hv.Overlay:
    """The dispersion diagram with each wave-speed guide labelled by its name only and a hook
    (:func:`legend_text`) that writes its full label, value included, into its legend entry:
    the same page as ``diagram``.

    Why: HoloViews matches the curves of a new frame to the drawn ones by (type, group,
    label). A guide whose value changed (a layer edit) was another curve to it: it added a new
    renderer, glyph, source and legend item (22 Bokeh models per edit, the older renderers
    kept hidden) and walked the page's model graph again. With names only, a new site's map
    updates the drawn models' data (tests/dashboard/test_edit_path.py)."""
    items, changed = [], False
    for el in diagram:
        if isinstance(el, hv.Curve) and GUIDE_SEPARATOR in el.label:
            hooks = hv.Store.lookup_options("bokeh", el, "plot").kwargs.get("hooks", [])
            el = el.relabel(el.label.split(GUIDE_SEPARATOR)[0]).opts(
                hooks=[*hooks, functools.partial(legend_text, el.label)])
            changed = True
        items.append(el)
    return diagram.clone(items) if changed else diagram


def _guide_hooks(el: Any, label: str) -> list:
    """The hooks of a guide's curve labelled ``label`` (its full label, value included): its
    own hooks but an older :func:`legend_text`, then the legend text of ``label``."""
    hooks = hv.Store.lookup_options("bokeh", el, "plot").kwargs.get("hooks", [])
    keep = [h for h in hooks if not (isinstance(h, functools.partial)
                                     and h.func is legend_text)]
    return [*keep, functools.partial(legend_text, label)]


def diagram_with_data(drawn: hv.Overlay, data: dict) -> hv.Overlay | None:
    """The drawn dispersion diagram ``drawn`` (as :func:`stable_guide_labels` returns it)
    with the numbers of ``data`` (:func:`rail_dyn.plots.dispersion_diagram_data`): what
    ``stable_guide_labels(plots.dispersion_diagram(…))`` returns for them, built from clones of
    the drawn elements (their options by identity) — the image with its new bounds and
    colour range (``clim``, an option), each curve with its new (k, f), a guide with the
    legend text of its new value (a hook, an option). None when the curves are not the drawn
    ones (another number, another label): then HoloViews draws the new diagram.

    Why: building the diagram's ~10 elements with their options took ~30 ms of the session
    thread per layer edit (measured in process; more under load); the clones ~5 ms.
    tests/dashboard/test_layer_data.py checks the equality with the plot function."""
    old = list(drawn)
    curves = data["curves"]
    if len(old) != 1 + len(curves) or not isinstance(old[0], hv.Image) \
            or any(not isinstance(el, hv.Curve) for el in old[1:]):
        return None
    img = old[0].clone(data["image"], bounds=data["bounds"])
    if hv.Store.lookup_options("bokeh", img, "plot").kwargs.get("clim") != data["clim"]:
        img = img.opts(clim=data["clim"])
    items = [img]
    for el, (label, kf) in zip(old[1:], curves, strict=True):
        name = label.split(GUIDE_SEPARATOR)[0] if GUIDE_SEPARATOR in label else label
        if el.label != name:
            return None
        new = el.clone(kf)
        if GUIDE_SEPARATOR in label:
            new = new.opts(hooks=_guide_hooks(el, label))
        items.append(new)
    return drawn.clone(items)


def legend_text(text: str, plot: Any, element: Any) -> None:
    """Bokeh hook of one curve (HoloViews runs it after each update of the curve's plot): its
    legend entry shows ``text``."""
    renderer = plot.handles.get("glyph_renderer")
    for legend in plot.state.legend:
        for item in legend.items:
            if renderer in item.renderers:
                shown = item.label.get("value") if isinstance(item.label, dict) else \
                    getattr(item.label, "value", item.label)
                if shown != text:
                    item.label = {"value": text}  # (the form HoloViews sets)


def _empty_snapshot() -> hv.Overlay:
    return plots.deflection_snapshot([0.0, 1.0], [0.0, 0.0], [], moving_frame=True)


class LiveView(StoreView):
    """The live plots of the current case (moving solver, or the finite run when asked)."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self._render_lock = threading.Lock()
        self.case_pipe = hv.streams.Pipe(data=None)
        self.sweep_pipe = hv.streams.Pipe(data=None)
        self.disp_pipe = hv.streams.Pipe(data=None)
        self.speed_stream = hv.streams.Stream.define("Speed", speed=float("nan"))()
        self._sent_sweep: Any = None
        self._sent_disp: Any = None
        self._disp_k = (0.1, 1.0)
        self._disp_fmax = 1.0
        self._case_fns: dict[str, Any] = {}
        self._layer_fns: dict[str, Any] = {}  # pane → its plot's data function (in place)
        self._option_fns: dict[str, Any] = {}  # pane → its options that follow the data
        self._sweep_fns: dict[str, Any] = {}
        self._case_drawn: dict[str, Any] = {}  # the element each case pane draws now
        self._marks_at: float | None = None  # the speed (m/s) the speed marks were moved to
        self._rerendered: set[str] = set()
        self._speed_only: dict[tuple[str, str], bool] = {}
        self.dm = self._dynamic_maps()
        self.panes = {name: pn.pane.HoloViews(dm, linked_axes=False, sizing_mode="stretch_width")
                      for name, dm in self.dm.items()}
        self.winkler_note = pn.pane.Markdown(WINKLER_DISPERSION_TEXT, visible=False,
                                             css_classes=["rd-winkler-note"],
                                             sizing_mode="stretch_width")
        # The Winkler bed hides the dispersion map through this box, never through the
        # HoloViews pane itself: served, setting that pane's ``visible`` made Panel 1.9 copy its
        # Bokeh stylesheets (ImportedStyleSheet objects) into a list-of-str parameter, which
        # raised inside the result's watchers, and every later view kept the older result.
        self.disp_box = pn.Column(self.panes["dispersion"], sizing_mode="stretch_width")
        contents = {**self.panes, "dispersion": self.disp_box}
        self.frame = {name: PaneFrame(name, pane, sizing_mode="stretch_width")
                      for name, pane in contents.items()}
        self.frame["dispersion"].layout.append(self.winkler_note)
        self.frames = list(self.frame.values())
        f = self.frame
        self._layout = pn.Column(
            pn.Row(f["snapshot"].layout, f["history"].layout),
            pn.Row(f["daf"].layout, f["peaks"].layout),
            pn.Row(f["spectrum"].layout, f["dispersion"].layout),
            sizing_mode="stretch_width")
        if self.store.result is not None:
            self.render(self.store.result)
        self.mark()

    def _dynamic_maps(self) -> dict[str, hv.DynamicMap]:
        def snap_title(data: dict) -> str:
            res = data["result"]
            if res.is_moving:
                return f"Deflection in the train frame at {ms_to_kmh(res.speed):.0f} km/h"
            return f"Finite track at t = 0 (fixed frame), {ms_to_kmh(res.speed):.0f} km/h"

        def snap(data: dict | None) -> hv.Overlay:
            if data is None:
                return _empty_snapshot()
            # titled: see plots.titled
            return plots.snapshot_from_result(data["result"], title=snap_title(data))

        def hist(data: dict | None) -> hv.Curve:
            if data is None:
                return plots.history([0.0, 1.0], [0.0, 0.0])
            return plots.history_from_result(data["result"])

        def spec(data: dict | None) -> hv.Curve:
            if data is None:
                return plots.spectrum([0.0, 1.0], [0.0, 0.0])
            return plots.spectrum_from_result(data["result"], f_max=data["f_max"])

        # The strain-compatible curves are always in the overlay (empty for a linear soil):
        # a DynamicMap keeps one structure.
        def daf(data: dict | None) -> hv.Overlay:
            if data is None:
                return plots.daf_vs_speed([1.0, 2.0], [1.0, 1.0], strain_compatible=NO_SWEEP)
            tab = data["table"]
            return plots.daf_vs_speed(tab["speed"], tab["daf"],
                                      strain_compatible=data["strain_compatible"])

        def peaks(data: dict | None) -> hv.Overlay:
            if data is None:
                return plots.peaks_vs_speed([1.0, 2.0], [0.0, 0.0], [0.0, 0.0],
                                            strain_compatible=NO_SWEEP)
            tab = data["table"]
            return plots.peaks_vs_speed(tab["speed"], tab["peak_up"], tab["peak_down"],
                                        ledsgaard=data["ledsgaard"],
                                        strain_compatible=data["strain_compatible"])

        # the same plots' data alone, for the in-place route (views/inplace.py
        # with_layer_data): the drawn elements cloned with new numbers
        def daf_layers(data: dict) -> list[tuple]:
            tab = data["table"]
            return plots.daf_vs_speed_data(tab["speed"], tab["daf"],
                                           strain_compatible=data["strain_compatible"])

        def peaks_layers(data: dict) -> list[tuple]:
            tab = data["table"]
            return plots.peaks_vs_speed_data(tab["speed"], tab["peak_up"], tab["peak_down"],
                                             ledsgaard=data["ledsgaard"],
                                             strain_compatible=data["strain_compatible"])

        def disp(data: dict | None) -> hv.Image:
            if data is None:
                k = np.linspace(0.1, 1.0, 4)
                f = np.linspace(0.0, 1.0, 3)
                return plots.dispersion_diagram(k, f, np.ones((3, 4)))
            d = data["disp"]
            return stable_guide_labels(plots.dispersion_diagram(d.k, d.f, d.magnitude,
                                                                modes=d.modes,
                                                                wave_speeds=d.guides))

        def marker(speed: float) -> hv.VLine:
            return plots.speed_marker(speed)

        def line(speed: float) -> hv.Curve:
            return plots.speed_line(speed if np.isfinite(speed) else None, self._disp_k,
                                    self._disp_fmax)

        def drawn(name: str, fn: Any) -> Any:
            def callback(data: dict | None) -> Any:  # (the Pipe's parameter name)
                el = fn(data)
                self._case_drawn[name] = el
                return el
            return callback

        self._case_fns = {"snapshot": snap, "history": hist, "spectrum": spec}
        self._disp_fn = disp
        self._sweep_fns = {"daf": daf, "peaks": peaks}
        self._layer_fns = {"daf": daf_layers, "peaks": peaks_layers,
                           "snapshot": lambda data: plots.snapshot_from_result_data(
                               data["result"]),
                           "history": lambda data: plots.history_from_result_data(
                               data["result"]),
                           "spectrum": lambda data: plots.spectrum_from_result_data(
                               data["result"], f_max=data["f_max"])}
        # the options that follow the data, from (data, layers): what the plot functions set
        self._option_fns = {
            "snapshot": lambda data, _: {"title": snap_title(data)},
            "history": lambda data, _: {"title": plots.history_title(
                data["result"].observation_x)},
            "spectrum": lambda _, layers: plots.spectrum_limits(layers)}
        mk = hv.DynamicMap
        dms = {
            "snapshot": mk(drawn("snapshot", snap), streams=[self.case_pipe]),
            "history": mk(drawn("history", hist), streams=[self.case_pipe]),
            "spectrum": mk(drawn("spectrum", spec), streams=[self.case_pipe]),
            "daf": mk(drawn("daf", daf), streams=[self.sweep_pipe])
            * mk(marker, streams=[self.speed_stream]),
            "peaks": mk(drawn("peaks", peaks), streams=[self.sweep_pipe])
            * mk(marker, streams=[self.speed_stream]),
            "dispersion": mk(drawn("dispersion", disp), streams=[self.disp_pipe])
            * mk(line, streams=[self.speed_stream]),
        }
        # DynamicMap.opts returns a new DynamicMap: keep it (norm options: framewise ranges).
        out = {k: dm.opts(*live_opts()) for k, dm in dms.items()}
        return out

    def render(self, result: CaseResult) -> None:
        """Send every plot the data of ``result`` (one snapshot), then tag the panes."""
        inputs = result.inputs
        with self._render_lock, pn.io.hold():
            # The marks' stream takes the speed silently first: an overlay re-rendered below
            # (new sweep or map) draws its mark at this speed, and the others move in place.
            self.speed_stream.update(speed=inputs.speed)
            self._rerendered = set()
            redrawn = False  # an overlay with a speed mark got new data
            case = {"result": result.shown, "f_max": inputs.f_max}
            if not self.update_case_in_place(case):
                self.case_pipe.send(case)
            # the strain-compatible sweep of this very snapshot (its soil model is part of the
            # fingerprint) beside the linear one; none for a linear soil
            sweeps = (result.sweep, result.soil_model_sweep)
            if self._sent_sweep is None or any(a is not b for a, b in
                                               zip(sweeps, self._sent_sweep, strict=True)):
                ledsgaard = getattr(inputs.soil, "name", "") in LEDSGAARD_NAMES
                strain = NO_SWEEP if result.soil_model_sweep is None else result.soil_model_sweep
                data = {"table": result.sweep, "ledsgaard": ledsgaard,
                        "strain_compatible": strain}
                if not self.update_in_place(self._sweep_fns, self.sweep_pipe, data):
                    self.sweep_pipe.send(data)
                    # (HoloViews updates only the subplots of the triggering stream: the speed
                    # marks keep their older location, so they are moved below in any case)
                self._sent_sweep = sweeps
                redrawn = True
            layered = isinstance(inputs.soil, SoilProfile)
            d = result.dispersion
            if d is not None and d is not self._sent_disp:
                redrawn = True
                self._disp_k = (float(d.k[0]), float(d.k[-1]))
                self._disp_fmax = float(d.f[-1])
                if not self.update_map_in_place({"disp": d}, inputs.speed):
                    self.disp_pipe.send({"disp": d})
                self._sent_disp = d
            self.disp_box.visible = layered
            self.winkler_note.visible = not layered
            if redrawn or self._marks_at != inputs.speed:
                # (not again when the inputs' "updating…" marks moved them already: mark())
                self.move_speed_marks(inputs.speed)
            for name, frame in self.frame.items():
                if name == "dispersion" and layered and "dispersion" in result.pending:
                    continue  # the older map stays, marked "updating…"
                frame.shown = result

    def update_case_in_place(self, case: dict) -> bool:
        """Show ``case`` (the case pipe's data) in the drawn snapshot, history and spectrum by
        setting their data, ranges and titles only (:mod:`.inplace`); False, with nothing
        changed, when a pane is not drawn yet or its new frame differs in structure (then the
        pipe's event re-renders them through HoloViews). The pipe takes ``case`` silently,
        so a later full render of these plots draws it too."""
        return self.update_in_place(self._case_fns, self.case_pipe, case)

    def update_in_place(self, fns: dict[str, Any], pipe: Any, data: dict) -> bool:
        """Show the pipe's new ``data`` in the drawn panes of ``fns`` (pane name → the
        DynamicMap callback fed by ``pipe``) by data only (:mod:`.inplace`): the case panes on
        a speed change, the DAF and peaks panes on a new sweep of the same structure (another
        soil); False, with nothing changed, when a pane is not drawn or its structure differs
        (then the pipe's event re-renders through HoloViews). The pipe takes ``data``
        silently, so a later full render draws it too.

        A pane with a data function (:attr:`_layer_fns`: every pane drawn this way) gets its
        drawn element cloned with the new numbers (:func:`.inplace.with_layer_data`) instead
        of a new element built with its options (~3 ms apiece); the options that follow the
        data (:attr:`_option_fns`: the snapshot's and history's titles, the spectrum's round
        axis) are set on the clone where they differ from the drawn element's
        (:func:`with_options`). A pane without one calls its DynamicMap callback."""
        plans, new = [], {}
        for name, fn in fns.items():
            drawn = self._case_drawn.get(name)
            plots_ = drawn_plots(self.panes[name])
            if drawn is None or not plots_:
                return False
            layer_fn = self._layer_fns.get(name)
            el = None
            if layer_fn is not None:
                layers = layer_fn(data)
                el = with_layer_data(drawn, layers)
                if el is not None and name in self._option_fns:
                    el = with_options(el, drawn, self._option_fns[name](data, layers))
            new[name] = el if el is not None else fn(data)
            for plot in plots_:
                plan = plan_update(plot, new[name], pipe, drawn)
                if plan is None:
                    return False
                plans.append(plan)
        for apply in plans:
            apply()
        self._case_drawn.update(new)
        pipe.update(data=data)
        return True

    def update_map_in_place(self, data: dict, speed: float) -> bool:
        """Show the dispersion pipe's new ``data`` (another site's map, same structure) in the
        drawn diagram by data only (:mod:`.map_update`), its speed line's extent at ``speed``
        (m/s) counted in the ranges; False, with nothing changed, when the pane is not drawn or
        its structure differs (then the pipe's event re-renders through HoloViews). The pipe
        takes ``data`` silently, so a later full render draws it too."""
        drawn = self._case_drawn.get("dispersion")
        plots_ = drawn_plots(self.panes["dispersion"])
        if drawn is None or not plots_:
            return False
        d = data["disp"]
        new = diagram_with_data(drawn, plots.dispersion_diagram_data(
            d.k, d.f, d.magnitude, modes=d.modes, wave_speeds=d.guides))
        if new is None:  # (other curves: plan_map_update declines them)
            new = self._disp_fn(data)
        line = self._mark_element("dispersion", speed)
        plans = [plan_map_update(plot, new, drawn, self.speed_stream, line) for plot in plots_]
        if any(plan is None for plan in plans):
            return False
        for apply in plans:
            apply()
        self._case_drawn["dispersion"] = new
        self.disp_pipe.update(data=data)
        return True

    def _mark_element(self, name: str, speed: float) -> Any:
        """The speed mark of pane ``name`` at ``speed`` (m/s): what its DynamicMap returns."""
        if name == "dispersion":
            return plots.speed_line(speed if np.isfinite(speed) else None, self._disp_k,
                                    self._disp_fmax)
        return plots.speed_marker(speed)

    def move_speed_marks(self, speed: float) -> None:
        """Put the current-speed marks of the DAF, peaks and dispersion plots at ``speed``.

        A speed-stream event would re-render each whole overlay (its curves, ranges, legend
        items, hooks: 200–300 ms of server time per slider move, and a document-wide model
        walk for each legend change). Instead only the subplots fed by the speed stream get the
        new mark (``update_frame`` with the element, as HoloViews does for a subplot whose
        stream triggered). A mark outside the plot's current x range (the marks set the soft
        range, framewise) and a plot not drawn yet take the full event, so the axis follows."""
        full = False
        for name in ("daf", "peaks", "dispersion"):
            if name in self._rerendered:
                continue  # drawn with this speed already
            subplots = self._mark_subplots(name)
            if not subplots:
                full = full or bool(self.panes[name]._plots)
                continue
            x = float(ms_to_kmh(speed)) if name != "dispersion" else None
            for sub in subplots:
                xr = sub.handles.get("x_range")
                try:  # (numpy scalars from the data; None for a range not set yet)
                    lo, hi = float(xr.start), float(xr.end)
                except (AttributeError, TypeError, ValueError):
                    lo = hi = float("nan")
                if x is not None and not (np.isfinite(x) and lo <= x <= hi):
                    full = True
                    continue
                try:
                    if not self._move_mark_in_place(name, sub, speed):
                        sub.update_frame(sub.current_key, sub.current_ranges,
                                         element=self._mark_element(name, speed))
                except Exception:  # the in-place move is an optimisation: the event always works
                    log.exception("moving the speed mark of %s in place failed", name)
                    full = True
        if full:
            self.speed_stream.event(speed=speed)
        self._marks_at = speed

    def _move_mark_in_place(self, name: str, sub: Any, speed: float) -> bool:
        """Move the speed mark drawn by subplot ``sub`` of pane ``name`` to ``speed`` by data
        only; False (nothing changed) when it cannot, then HoloViews' ``update_frame`` does.

        A vertical line is one number (its Bokeh Span's ``location``); the dispersion map's
        speed line is 50 points of one ColumnDataSource (the line is cut at f_max, so no axis
        range follows it). HoloViews' ``update_frame`` of the subplot re-resolves its options
        and styles for that (~5–10 ms each), and building the new element with its options
        (``plots.speed_marker`` / ``speed_line``) another ~1 ms: the new frame is the drawn
        element cloned with the new data (the same options by identity), the data from the
        same functions (``plots.speed_marker_at`` / ``speed_line_data``).
        tests/dashboard/test_slider_path.py checks this equals the ``update_frame`` route."""
        frame = sub.current_frame
        glyph = sub.handles.get("glyph")
        if isinstance(frame, hv.VLine):
            if not isinstance(glyph, Span):
                return False
            at = plots.speed_marker_at(speed)
            glyph.location = at  # (as HoloViews sets it, NaN included)
            sub.current_frame = frame.clone(at)
            return True
        source = sub.handles.get("source")
        if name != "dispersion" or not isinstance(frame, hv.Curve) or source is None:
            return False
        el = frame.clone(plots.speed_line_data(speed if np.isfinite(speed) else None,
                                               self._disp_k, self._disp_fmax))
        data = source_columns(el, source)
        if data is None or any((len(v) == 0) != (len(source.data[c]) == 0)
                               for c, v in data.items()):
            return False  # (an emptied or filled line changes its legend entry: HoloViews)
        source.data = data
        sub.current_frame = el
        return True

    SPEED_FREE = ("daf", "peaks", "dispersion")
    """Panes whose data do not depend on the line speed (the sweep and the dispersion map of
    the case); only their speed marks do."""

    def mark(self) -> None:
        """Refresh the tags; for new inputs that differ from a pane's result **only in the line
        speed**, the panes of :data:`SPEED_FREE` are brought up to date at once instead of
        being marked "updating…": their speed marks move to the new speed here (two numbers
        and one line to the page), and then they show exactly what the new result will show,
        so their tags carry the new inputs' fingerprint. The result, when it comes, changes
        nothing on them (tests/dashboard/test_inplace.py checks both routes give the same
        page)."""
        inputs = self.store.inputs
        ahead: dict[str, str] = {}
        if inputs is not None and not self.store.state.errors:
            for name in self.SPEED_FREE:
                shown = self.frame[name].shown
                if shown is not None and shown.fingerprint != inputs.fingerprint \
                        and self._only_speed_differs(shown.inputs, inputs):
                    ahead[name] = inputs.fingerprint
        if ahead and self._marks_at != inputs.speed:
            with self._render_lock, page_changes(pn.state.curdoc):
                self.speed_stream.update(speed=inputs.speed)
                self._rerendered = set()
                self.move_speed_marks(inputs.speed)
        for name, frame in self.frame.items():
            frame.mark(self.store, shows=ahead.get(name))

    def _only_speed_differs(self, old: Any, new: Any) -> bool:
        """True when snapshots ``old`` and ``new`` are equal but for the speed."""
        key = (old.fingerprint, new.fingerprint)
        if key not in self._speed_only:
            if len(self._speed_only) > 64:
                self._speed_only.clear()
            self._speed_only[key] = old.with_speed(new.speed).fingerprint == new.fingerprint
        return self._speed_only[key]

    def _mark_subplots(self, name: str) -> list:
        """HoloViews subplots of pane ``name`` (every rendered copy) fed by the speed stream."""
        out: list = []

        def walk(plot: Any) -> None:
            for sub in (getattr(plot, "subplots", None) or {}).values():
                if sub is None:
                    continue
                if self.speed_stream in getattr(sub, "streams", ()) and "plot" in sub.handles:
                    out.append(sub)
                else:
                    walk(sub)

        seen = set()
        for plot, _ in list(self.panes[name]._plots.values()):
            if id(plot) not in seen:
                seen.add(id(plot))
                walk(plot)
        return out

    def destroy(self) -> None:
        """Drop cached frames and stream subscribers (the page closed)."""
        for dm in self.dm.values():
            dm.data.clear()
        for stream in (self.case_pipe, self.sweep_pipe, self.disp_pipe, self.speed_stream):
            stream.clear()
