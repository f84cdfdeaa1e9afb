"""The Export card: the report, CSV of every plotted dataset, the scenario file and its upload.

- ``report.html``: one self-contained file (inputs, verdict, every plot, software version;
  :mod:`rail_dyn.dashboard.report`) of the *shown* result — the snapshot whose fingerprint the
  panes carry, never a half-updated mix.
- CSV: the plotted units (mm, km/h) with the SI columns beside them
  (:mod:`rail_dyn.dashboard.datasets`).
- ``scenario.toml``: the inputs with the speed in the km/h the user typed, read back exactly
  (:mod:`rail_dyn.dashboard.scenario_file`); uploads over 1 MB or malformed files show a message
  naming the table and key, and change nothing.
"""

from __future__ import annotations

import io
import logging
from typing import Any

import pandas as pd
import panel as pn

from ...scenario import ScenarioError
from .. import datasets
from ..measurements import MAX_BYTES
from ..report import case_report
from ..scenario_file import apply_scenario, dumps_kmh, loads_kmh
from ..state import InputError
from .base import StoreView
from .sidebar import card

log = logging.getLogger("rail_dyn.dashboard")

DATASETS = ("snapshot", "history", "spectrum", "speed_sweep", "dispersion")


class ExportsCard(StoreView):
    """Report / CSV / TOML downloads and the scenario upload."""

    live: Any = None  # kept for the app's composition (the report renders from the result)

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self.dl_report = pn.widgets.FileDownload(
            callback=self.report, filename="rail_dyn_report.html",
            label="Report (HTML, works offline)", color="primary",
            css_classes=["rd-dl-report"], sizing_mode="stretch_width")
        self.downloads = [
            pn.widgets.FileDownload(callback=lambda k=k: self.csv(k), filename=f"{k}.csv",
                                    label=f"{k}.csv", color="light",
                                    css_classes=[f"rd-dl-{k}"]) for k in DATASETS]
        self.dl_toml = pn.widgets.FileDownload(callback=self.toml, filename="scenario.toml",
                                               label="scenario.toml", color="success",
                                               css_classes=["rd-dl-toml"])
        self.up_toml = pn.widgets.FileInput(accept=".toml", label="Upload scenario",
                                            css_classes=["rd-up-toml"])
        self.up_toml.param.watch(self._on_upload, "value")
        self.alert = pn.pane.Alert(" ", alert_type="danger", visible=False,
                                   css_classes=["rd-toml-error"])
        self._layout = card(
            "Export", self.dl_report,
            pn.pane.Markdown("CSV in the plotted units (mm, km/h) with SI columns beside them. "
                             "PNG: the save tool on each plot's toolbar.",
                             styles={"font-size": "0.8em"}),
            pn.FlexBox(*self.downloads), self.dl_toml, self.up_toml, self.alert)

    # ------------------------------------------------------------------ downloads
    def datasets(self) -> dict[str, pd.DataFrame]:
        """Every plotted dataset of the shown result (plotted units + SI columns)."""
        result = self.store.result
        if result is None:
            return {}
        return datasets.plotted_datasets(result.shown, result.sweep,
                                         dispersion=result.dispersion)

    def csv(self, kind: str) -> io.StringIO:
        """One dataset as CSV (a one-line note when it is not computed, e.g. no dispersion
        map on a Winkler bed)."""
        frame = self.datasets().get(kind)
        if frame is None:
            frame = pd.DataFrame({"note": [f"no {kind} data for these inputs"]})
        return io.StringIO(datasets.csv_text(frame))

    def report_text(self) -> str:
        """The report of the shown result (HTML text; a short note before any result)."""
        result = self.store.result
        if result is None:
            return ("<!DOCTYPE html><html><head><meta charset='utf-8'></head><body><p>No result "
                    "to report yet.</p></body></html>")
        if result.pending:  # a first result: no verdict or map yet, never a report without
            return ("<!DOCTYPE html><html><head><meta charset='utf-8'></head><body><p>The "
                    "critical-speed estimates of these inputs are still being computed: export "
                    "the report once the headline shows them.</p></body></html>")
        return case_report(result, margin=float(self.store.design_margin))

    def report(self) -> io.BytesIO:
        """The report as a download."""
        return io.BytesIO(self.report_text().encode("utf-8"))

    def html(self) -> io.BytesIO:
        """The HTML export: the self-contained report (:meth:`report`)."""
        return self.report()

    def toml(self) -> io.StringIO:
        """The inputs as a scenario file, speed in the typed km/h."""
        state = self.store.state
        try:
            text = dumps_kmh(state.to_scenario(), [float(state.speed_kmh)])
        except InputError as err:
            text = f"# cannot save: {err.message}\n"
        return io.StringIO(text)

    # ------------------------------------------------------------------ upload
    def load(self, data: bytes, filename: str = "upload") -> None:
        """Apply an uploaded scenario (≤ 1 MB); a refused file shows why, inputs unchanged.
        The speed becomes exactly the file's ``speeds_kmh`` value when it gives one."""
        if len(data) > MAX_BYTES:
            self.alert.param.update(object=f"Scenario not loaded: the file is larger than 1 MB "
                                           f"({len(data)} bytes).", visible=True)
            return
        try:
            scen, typed = loads_kmh(data.decode("utf-8"), source=filename)
        except UnicodeDecodeError:
            self.alert.param.update(object="Scenario not loaded: the file is not UTF-8 text.",
                                    visible=True)
            return
        except ScenarioError as err:
            self.alert.param.update(object=f"Scenario not loaded: {err}", visible=True)
            return
        apply_scenario(self.store.state, scen, typed[0] if typed else None)
        self.alert.visible = False

    def _on_upload(self, event: Any) -> None:
        if not event.new:
            return
        try:
            self.load(event.new, self.up_toml.filename or "upload")
        except Exception:  # never only in the log: the page says it failed
            log.exception("scenario upload failed")
            self.alert.param.update(object="Scenario not loaded: the file could not be applied "
                                           "(details in the server log).", visible=True)


__all__ = ["DATASETS", "ExportsCard"]
