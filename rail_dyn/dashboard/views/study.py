"""The Study tab: vary one parameter of the current scenario, get the family of DAF curves
(Article II Figs. 8–12), with progress. Runs on worker threads via :mod:`rail_dyn.studies`."""

from __future__ import annotations

import logging
from typing import Any

import holoviews as hv
import numpy as np
import pandas as pd
import panel as pn

from ... import plots
from ...soil.layers import SoilProfile
from .. import compute
from ..state import InputError
from .base import StoreView
from .live import live_opts

log = logging.getLogger("rail_dyn.dashboard")


class StudyView(StoreView):
    """Parameter, values, Run; a family of DAF curves against speed."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self.study: dict[str, pd.DataFrame] = {}
        self.pipe = hv.streams.Pipe(data={})
        self.parameter = pn.widgets.Select(name="Parameter",
                                           options=list(compute.STUDY_PARAMETERS))
        self.values = pn.widgets.TextInput(name="Values (factors for E and EI)",
                                           value="0.5, 1, 2")
        self.run_button = pn.widgets.Button(name="Run study", button_type="primary",
                                            css_classes=["rd-study-run"])
        self.progress = pn.indicators.Progress(value=0, max=100, visible=False,
                                               sizing_mode="stretch_width")
        self.msg = pn.pane.Alert("", alert_type="danger", visible=False)
        self.run_button.on_click(lambda e: self.run())
        dm = hv.DynamicMap(lambda data: plots.study_family(data or {},
                                                           title="Parameter study: DAF curves"),
                           streams=[self.pipe]).opts(*live_opts())
        self.dm = dm
        self.pane = pn.pane.HoloViews(dm, linked_axes=False, sizing_mode="stretch_width")
        self._layout = pn.Column(
            pn.pane.Markdown("Vary one parameter of the current scenario; each value is a speed "
                             "sweep over the Live tab's DAF-curve range, 3 km/h apart, every "
                             "maximum refined to ≤ 1 km/h (Article II Figs. 8–12)."),
            pn.Row(self.parameter, self.values, self.run_button), self.progress, self.msg,
            self.pane, sizing_mode="stretch_width")

    def run(self) -> None:
        """Run the selected one-parameter study on worker threads (progress bar)."""
        inputs = self.store.inputs
        try:
            values = [float(v) for v in self.values.value.replace(";", ",").split(",")
                      if v.strip()]
            if not values:
                raise ValueError("give at least one value")
            base = self.store.state.to_scenario()
        except ValueError as err:
            self.msg.param.update(object=f"Study values: {err}", visible=True)
            return
        except InputError as err:
            self.msg.param.update(object=f"Study: {err.message}", visible=True)
            return
        if inputs is None:
            return
        self.msg.visible = False
        label = self.parameter.value
        if label.startswith("top-layer") and not isinstance(inputs.soil, SoilProfile):
            self.msg.param.update(object="Study: a Winkler bed has no layers to vary.",
                                  visible=True)
            return
        self.progress.param.update(value=0, visible=True)

        dispatch = self.store.dispatch  # the page is changed on the session thread only

        def progress(done: int, total: int) -> None:
            value = int(np.clip(100 * done / max(total, 1), 0, 100))
            dispatch(lambda: setattr(self.progress, "value", value))

        def show(fam: dict[str, pd.DataFrame]) -> None:
            self.study = fam
            self.pipe.send(fam)
            self.progress.visible = False

        def failed(err: Exception) -> None:
            self.msg.param.update(object=f"The study failed ({type(err).__name__}: {err}).",
                                  visible=True)
            self.progress.visible = False

        def work() -> None:
            try:
                # the speed range needs the critical speed (cached after the Live tab's result)
                fam = compute.run_study(base, label, values, compute.study_speeds(inputs),
                                        progress)
            except Exception as err:  # the message on the page, the detail in the log
                log.exception("study failed")
                dispatch(lambda err=err: failed(err))
                return
            dispatch(lambda: show(fam))

        compute.EXECUTOR.submit(work)
