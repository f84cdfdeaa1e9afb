"""The Soil model tab: switch the strain-compatible ("equivalent-linear") soil on, choose the
curves per layer, and see what it does — effective strain and G/G_max versus depth at the
current speed, and the DAF and the peaks versus speed, linear beside strain-compatible.

The controls build one :class:`rail_dyn.EquivalentLinear` and set it as the input model's
``soil_model`` (part of the snapshot's fingerprint); a bad value is named next to the controls
and the last valid model (and result) stays. The plots are pure functions of the results
(:func:`strain_profile_plot`, :func:`daf_comparison_plot`, :func:`peaks_comparison_plot`); every
pane carries the ``.rd-fp`` freshness tag of :mod:`.base`.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import holoviews as hv
import numpy as np
import pandas as pd
import panel as pn
import param

from ...soil.equivalent_linear import (
    LEDSGAARD_CURVES,
    LEDSGAARD_WATER_TABLE,
    EquivalentLinear,
    EquivalentLinearSolution,
)
from ...soil.layers import SoilInputError, SoilProfile
from ...soil.strain_curves import GRAVITY
from ...units import m_to_mm, ms_to_kmh
from ..store import CaseResult
from .base import PaneFrame, StoreView

log = logging.getLogger("rail_dyn.dashboard")

CURVE_CHOICES = ("Darendeli (PI, OCR)", "hyperbolic (γ_r)", "linear")
"""Curve choice per layer: Darendeli (2001) from the plasticity index PI (%) and OCR; the
hyperbolic model with a reference strain γ_r (%); or a linear layer."""
PLOT_OPTS = dict(responsive=True, height=300, tools=["hover"], show_grid=True)

EXPLAIN = (
    "**Strain-compatible soil.** Near the critical speed the soil under the track strains far "
    "beyond the small-strain range: its shear modulus drops and its damping rises. With the "
    "switch on, every speed iterates equivalent-linear moduli (SHAKE's method, as Madshus & "
    "Kaynia 2000 at Ledsgaard): each layer is split into sublayers, the moving solution gives "
    "the maximum shear strain under the track centre line, the curves give G/G_max and damping "
    "at `strain ratio` × that strain (half the strain range: the unload–reload amplitude), until "
    "every modulus changes by < 1 %. The embankment's weight (track mass·g/width) is the "
    "surcharge of the effective stresses. Model 1 only. A strain-compatible sweep is slower "
    "than the linear one: a few linear solutions per speed.")


def _depth_axis(sol: EquivalentLinearSolution) -> np.ndarray:
    return np.asarray(sol.depth, dtype=float)


def strain_profile_plot(sol: EquivalentLinearSolution | None) -> hv.Layout:
    """Effective (and peak) shear strain in % and G/G_max versus depth (m, downward) of the
    strain-compatible state ``sol``; empty curves without one."""
    if sol is None:
        z = np.array([0.0, 1.0])
        eff = peak = np.array([math.nan, math.nan])
        ratio = np.array([math.nan, math.nan])
        title = "Linear soil: switch on the strain-compatible soil"
    else:
        z = _depth_axis(sol)
        eff, peak = 100.0 * sol.effective_strain, 100.0 * sol.peak_strain
        ratio = sol.modulus_ratio
        title = (f"Strain-compatible state at {ms_to_kmh(sol.speed):.0f} km/h "
                 f"({len(sol.iterations)} iterations)")
    opts = dict(invert_axes=True, invert_yaxis=True, **PLOT_OPTS)
    strain = (hv.Curve((z, eff), "depth", "strain", label="effective strain")
              * hv.Curve((z, peak), "depth", "strain", label="strain amplitude")
              ).opts(hv.opts.Curve(**opts)).opts(
        title=title, xlabel="depth (m)", ylabel="shear strain (%)", legend_position="bottom_right")
    modulus = hv.Curve((z, ratio), "depth", hv.Dimension("modulus_ratio", label="G/G_max"),
                       label="G/G_max").opts(
        **opts, ylim=(0, 1.05), xlabel="depth (m)", ylabel="G/G_max (–)",
        title="Modulus reduction versus depth")
    return hv.Layout([strain, modulus]).cols(2)


def daf_comparison_plot(linear: pd.DataFrame | None, strain_compatible: pd.DataFrame | None,
                        speed: float = math.nan) -> hv.Overlay:
    """DAF versus speed (km/h): the linear sweep and the strain-compatible one (each relative
    to its own lowest speed, DESIGN §2.5), the current ``speed`` (m/s) marked."""
    curves = []
    for label, tab in (("linear", linear), ("strain-compatible", strain_compatible)):
        if tab is None or len(tab) == 0:
            curves.append(hv.Curve(([], []), "speed", "DAF", label=label))
            continue
        curves.append(hv.Curve((ms_to_kmh(tab["speed"].to_numpy()), tab["daf"].to_numpy()),
                               "speed", "DAF", label=label))
    out = hv.Overlay(curves)
    if math.isfinite(speed):
        out = out * hv.VLine(float(ms_to_kmh(speed))).opts(color="gray", line_dash="dotted")
    return out.opts(hv.opts.Curve(**PLOT_OPTS)).opts(
        title="DAF versus speed: linear and strain-compatible soil", xlabel="speed (km/h)",
        ylabel="DAF (–)", legend_position="right")


def peaks_comparison_plot(linear: pd.DataFrame | None,
                          strain_compatible: pd.DataFrame | None) -> hv.Overlay:
    """Peak up and peak down (mm) versus speed (km/h), linear and strain-compatible."""
    curves = []
    for label, tab, dash in (("linear", linear, "solid"),
                             ("strain-compatible", strain_compatible, "dashed")):
        for col, name in (("peak_up", "up"), ("peak_down", "down")):
            if tab is None or len(tab) == 0:
                data: tuple = ([], [])
            else:
                data = (ms_to_kmh(tab["speed"].to_numpy()), m_to_mm(tab[col].to_numpy()))
            curves.append(hv.Curve(data, "speed", "peak", label=f"{label}, {name}").opts(
                line_dash=dash))
    return hv.Overlay(curves).opts(hv.opts.Curve(**PLOT_OPTS)).opts(
        title="Peaks versus speed: linear and strain-compatible soil", xlabel="speed (km/h)",
        ylabel="deflection (mm)", legend_position="right")


class LayerCurveRow:
    """The curve choice of one layer: model, its parameter (PI % or γ_r %) and OCR."""

    def __init__(self, index: int, spec: dict | None) -> None:
        self.index = index
        model, value, ocr = "linear", 30.0, 1.0
        if spec and spec.get("model") == "darendeli":
            model, value, ocr = CURVE_CHOICES[0], float(spec["PI"]), float(spec.get("OCR", 1))
        elif spec and spec.get("model") == "hyperbolic":
            model, value = CURVE_CHOICES[1], 100.0 * float(spec["reference_strain"])
        elif spec is None:
            model = CURVE_CHOICES[2]
        self.model = pn.widgets.Select(name=f"Layer {index + 1}", options=list(CURVE_CHOICES),
                                       value=model if model in CURVE_CHOICES
                                       else CURVE_CHOICES[2], width=170,
                                       css_classes=[f"rd-soil-curve-{index}"])
        self.value = pn.widgets.FloatInput(name="PI (%) / γ_r (%)", value=value, width=110,
                                           css_classes=[f"rd-soil-value-{index}"])
        self.ocr = pn.widgets.FloatInput(name="OCR", value=ocr, width=80,
                                         css_classes=[f"rd-soil-ocr-{index}"])
        self.layout = pn.Row(self.model, self.value, self.ocr)

    def spec(self) -> dict | None:
        """The curve spec of :func:`rail_dyn.soil.strain_curves.curve_from_spec`."""
        if self.model.value == CURVE_CHOICES[2]:
            return None
        if self.model.value == CURVE_CHOICES[0]:
            return {"model": "darendeli", "PI": self.value.value, "OCR": self.ocr.value}
        gamma = self.value.value
        return {"model": "hyperbolic",
                "reference_strain": None if gamma is None else gamma / 100.0}


class SoilModelView(StoreView):
    """Toggle, curves per layer, and the strain, G/G_max, DAF and peaks panes.

    ``shown`` is False while the tab is not on screen (``create_app`` follows the tabs): the
    plots are then not rebuilt for each result (a slider move cost ~60 ms here for a hidden
    tab); the panes keep saying "updating…" and are drawn when the tab is opened."""

    shown = param.Boolean(default=True, doc="The tab is on screen (draw the plots).")

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self._drawn: tuple = ()
        self.param.watch(self._on_shown, "shown")
        self.toggle = pn.widgets.Checkbox(name="strain-compatible soil", value=False,
                                          css_classes=["rd-soil-model-toggle"])
        self.strain_ratio = pn.widgets.FloatInput(name="strain ratio γ_eff/γ", value=0.65,
                                                  width=140, css_classes=["rd-soil-ratio"])
        self.water_table = pn.widgets.FloatInput(name="water table (m)",
                                                 value=LEDSGAARD_WATER_TABLE, width=120)
        self.ledsgaard = pn.widgets.Button(name="Documented Ledsgaard curves",
                                           css_classes=["rd-soil-ledsgaard"])
        self.message = pn.pane.Alert("", alert_type="danger", visible=False,
                                     css_classes=["rd-soil-model-error"])
        self.rows: list[LayerCurveRow] = []
        self.rows_box = pn.Column()
        self.strain_pane = pn.pane.HoloViews(strain_profile_plot(None), linked_axes=False,
                                             sizing_mode="stretch_width")
        self.daf_pane = pn.pane.HoloViews(daf_comparison_plot(None, None), linked_axes=False,
                                          sizing_mode="stretch_width")
        self.peaks_pane = pn.pane.HoloViews(peaks_comparison_plot(None, None),
                                            linked_axes=False, sizing_mode="stretch_width")
        self.strain_frame = PaneFrame("soil_strain", self.strain_pane,
                                      sizing_mode="stretch_width")
        self.daf_frame = PaneFrame("soil_daf", self.daf_pane, sizing_mode="stretch_width")
        self.peaks_frame = PaneFrame("soil_peaks", self.peaks_pane, sizing_mode="stretch_width")
        self.frames = [self.strain_frame, self.daf_frame, self.peaks_frame]
        self._n_layers = -1
        self._holding = False
        self._rebuild_rows(self.store.inputs)
        for w in (self.toggle, self.strain_ratio, self.water_table):
            w.param.watch(lambda *_: self.apply(), "value")
        self.ledsgaard.on_click(lambda *_: self.use_ledsgaard())
        self._layout = pn.Column(
            pn.pane.Markdown(EXPLAIN),
            pn.Row(self.toggle, self.strain_ratio, self.water_table, self.ledsgaard),
            self.rows_box, self.message, self.strain_frame.layout, self.daf_frame.layout,
            self.peaks_frame.layout, sizing_mode="stretch_width", css_classes=["rd-soil-model"])
        if self.store.result is not None:
            self.render(self.store.result)
        self.mark()

    # ------------------------------------------------------------------ controls
    def _rebuild_rows(self, inputs: Any) -> None:
        soil = None if inputs is None else inputs.soil
        n = soil.n_layers if isinstance(soil, SoilProfile) else 0
        if n == self._n_layers:
            return
        self._n_layers = n
        specs = list(LEDSGAARD_CURVES[:n]) if n == len(LEDSGAARD_CURVES) else (
            [{"model": "darendeli", "PI": 30.0, "OCR": 1.0}] * max(n - 1, 0) + [None])[:n]
        self.rows = [LayerCurveRow(i, s) for i, s in enumerate(specs)]
        for row in self.rows:
            for w in (row.model, row.value, row.ocr):
                w.param.watch(lambda *_: self.apply(), "value")
        self.rows_box.objects = [r.layout for r in self.rows] or [
            pn.pane.Markdown("A Winkler bed has no layers: the strain-compatible soil needs "
                             "the layered ground.")]

    def use_ledsgaard(self) -> None:
        """The documented Ledsgaard choice (:data:`LEDSGAARD_CURVES`) in the rows."""
        if len(self.rows) != len(LEDSGAARD_CURVES):
            self._error("the documented Ledsgaard curves need the 5-layer Ledsgaard site")
            return
        self._holding = True       # one snapshot for the whole change, not one per widget
        try:
            for row, spec in zip(self.rows, LEDSGAARD_CURVES, strict=True):
                row.model.value = CURVE_CHOICES[0]
                row.value.value = float(spec["PI"])
                row.ocr.value = float(spec["OCR"])
            self.water_table.value = LEDSGAARD_WATER_TABLE
            self.strain_ratio.value = 0.65
            self.toggle.value = True
        finally:
            self._holding = False
        self.apply()

    def _error(self, text: str) -> None:
        self.message.param.update(object=text, visible=True)

    def build(self) -> EquivalentLinear | None:
        """The model of the controls (None when switched off); SoilInputError if invalid."""
        if not self.toggle.value:
            return None
        inputs = self.store.inputs
        if inputs is None or not isinstance(inputs.soil, SoilProfile):
            raise SoilInputError("the strain-compatible soil needs the layered ground",
                                 field="soil")
        track = inputs.track
        surcharge = float(track.mass) * GRAVITY / float(track.width) \
            if hasattr(track, "mass") and hasattr(track, "width") else 0.0
        return EquivalentLinear([r.spec() for r in self.rows],
                                strain_ratio=self.strain_ratio.value,
                                water_table=self.water_table.value, surcharge=surcharge,
                                strain_amplitude="half_range")

    def apply(self) -> None:
        """Set the input model's soil model from the controls; a bad value is named here and
        the last valid model stays."""
        if self._holding:
            return
        try:
            model = self.build()
        except SoilInputError as err:
            where = f"layer {err.layer + 1}, " if err.layer is not None else ""
            self._error(f"Soil model: {where}{err.field}: {err.reason}")
            return
        except (TypeError, ValueError) as err:
            self._error(f"Soil model: {err}")
            return
        self.message.visible = False
        current = self.store.state.soil_model
        if model is None and current is None:
            return
        if model is not None and current is not None and model.to_dict() == current.to_dict():
            return
        self.store.state.soil_model = model

    def _on_inputs(self, event: Any) -> None:
        self._rebuild_rows(self.store.inputs)
        super()._on_inputs(event)

    # ------------------------------------------------------------------ results
    def _on_shown(self, event: Any) -> None:
        if event.new and self.store.result is not None:
            self.render(self.store.result)
            self.mark()

    def render(self, result: CaseResult) -> None:
        if not self.shown:
            return  # drawn when the tab is opened; the panes say "updating…" meanwhile
        sol = result.moving.meta.get("equivalent_linear")
        try:
            # each plot is rebuilt only when its data are other objects (a speed change on a
            # linear soil redraws only the DAF plot's speed mark)
            drawn = self._drawn or (object(), object(), object())
            if sol is not None or drawn[0] is not None:
                self.strain_pane.object = strain_profile_plot(sol)
            self.daf_pane.object = daf_comparison_plot(result.sweep, result.soil_model_sweep,
                                                       result.inputs.speed)
            if drawn[1] is not result.sweep or drawn[2] is not result.soil_model_sweep:
                self.peaks_pane.object = peaks_comparison_plot(result.sweep,
                                                               result.soil_model_sweep)
            self._drawn = (sol, result.sweep, result.soil_model_sweep)  # (kept: `is` checks)
        except Exception:  # the message in the log; the frames keep the last plots
            log.exception("soil-model view failed for %s", result.fingerprint)
            return
        for frame in self.frames:
            frame.shown = result


__all__ = ["CURVE_CHOICES", "SoilModelView", "daf_comparison_plot", "peaks_comparison_plot",
           "strain_profile_plot"]
