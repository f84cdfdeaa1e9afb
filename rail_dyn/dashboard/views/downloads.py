"""Export card as before the restructure (CSV of every plotted dataset, plots as HTML, the
scenario as TOML and its upload). Issue 9B's ``views/exports.py`` replaces it."""

from __future__ import annotations

import io
import logging
from typing import Any

import holoviews as hv
import numpy as np
import pandas as pd
import panel as pn

from ... import scenario
from ..state import MAX_UPLOAD_BYTES, InputError
from .base import StoreView
from .sidebar import card

log = logging.getLogger("rail_dyn.dashboard")

DATASETS = ("snapshot", "history", "spectrum", "speed_sweep", "dispersion")


class DownloadsCard(StoreView):
    """CSV / HTML / TOML downloads and the scenario upload (≤ 1 MB, errors named)."""

    live: Any = None  # the LiveView whose plots the HTML export saves (set by the app)

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self.downloads = [
            pn.widgets.FileDownload(callback=lambda k=k: self.csv(k), filename=f"{k}.csv",
                                    label=f"{k}.csv", button_type="light",
                                    css_classes=[f"rd-dl-{k}"]) for k in DATASETS]
        self.dl_html = pn.widgets.FileDownload(callback=self.html, filename="rail_dyn_plots.html",
                                               label="plots.html (self-contained)",
                                               button_type="light", css_classes=["rd-dl-html"])
        self.dl_toml = pn.widgets.FileDownload(callback=self.toml, filename="scenario.toml",
                                               label="scenario.toml", button_type="success",
                                               css_classes=["rd-dl-toml"])
        self.up_toml = pn.widgets.FileInput(accept=".toml", name="Upload scenario",
                                            css_classes=["rd-up-toml"])
        self.up_toml.param.watch(self._on_upload, "value")
        self.alert = pn.pane.Alert(" ", alert_type="danger", visible=False,
                                   css_classes=["rd-toml-error"])
        self._layout = card("Export", pn.pane.Markdown("PNG: the save tool on each plot's "
                                                       "toolbar."),
                            *self.downloads, self.dl_html, self.dl_toml, self.up_toml,
                            self.alert)

    def datasets(self) -> dict[str, pd.DataFrame]:
        """Every plotted dataset of the shown result, SI units in the column names."""
        out: dict[str, pd.DataFrame] = {}
        result = self.store.result
        if result is None:
            return out
        res = result.shown
        if res.is_moving:
            out["snapshot"] = pd.DataFrame({"x_prime_m": res.profile_x,
                                            "displacement_m": res.profile})
        else:
            out["snapshot"] = pd.DataFrame({"x_m": res.x, "displacement_m": res.snapshot(0.0)})
        out["history"] = pd.DataFrame({"t_s": res.history_t, "displacement_m": res.history})
        f, a = res.spectrum()
        out["spectrum"] = pd.DataFrame({"f_Hz": f, "amplitude_m_s": a})
        out["speed_sweep"] = result.sweep.rename(columns={
            "speed": "speed_m_s", "peak_up": "peak_up_m", "peak_down": "peak_down_m",
            "peak_to_peak": "peak_to_peak_m"})
        d = result.dispersion
        if d is not None:
            kk, ff = np.meshgrid(d.k, d.f)
            out["dispersion"] = pd.DataFrame({"k_rad_m": kk.ravel(), "f_Hz": ff.ravel(),
                                              "magnitude": d.magnitude.ravel()})
        return out

    def csv(self, kind: str) -> io.StringIO:
        """One dataset as CSV."""
        frame = self.datasets().get(kind)
        if frame is None:
            frame = pd.DataFrame({"note": [f"no {kind} data computed yet"]})
        buf = io.StringIO()
        frame.to_csv(buf, index=False)
        buf.seek(0)
        return buf

    def html(self) -> io.BytesIO:
        """The live plots as one HTML file with inline BokehJS."""
        from bokeh.embed import file_html
        from bokeh.resources import INLINE

        dm = self.live.dm
        layout = hv.Layout([dm[k][()] for k in ("snapshot", "history", "spectrum", "daf",
                                                "peaks", "dispersion")]).cols(2)
        layout = layout.opts(hv.opts.Curve(responsive=False, width=520, height=300),
                             hv.opts.Image(responsive=False, width=520, height=320))
        text = file_html(hv.render(layout, backend="bokeh"), INLINE, title="rail_dyn plots")
        return io.BytesIO(text.encode("utf-8"))

    def toml(self) -> io.StringIO:
        """The inputs as a scenario TOML."""
        try:
            text = scenario.dumps(self.store.state.to_scenario())
        except InputError as err:
            text = f"# cannot save: {err.message}\n"
        return io.StringIO(text)

    def load(self, data: bytes, filename: str = "upload") -> None:
        """Apply an uploaded scenario (≤ 1 MB); a refused file shows why, inputs unchanged."""
        if len(data) > MAX_UPLOAD_BYTES:
            self.alert.param.update(object=f"Scenario not loaded: the file is larger than 1 MB "
                                           f"({len(data)} bytes).", visible=True)
            return
        try:
            sc = scenario.loads(data.decode("utf-8"), source=filename)
            self.store.state.apply_scenario(sc)
        except (ValueError, UnicodeDecodeError, KeyError, StopIteration) as err:
            self.alert.param.update(object=f"Scenario not loaded: {err}", visible=True)
            return
        self.alert.visible = False

    def _on_upload(self, event: Any) -> None:
        if not event.new:
            return
        try:
            self.load(event.new, self.up_toml.filename or "upload")
        except Exception:  # never only in the log
            log.exception("scenario upload failed")
            self.alert.param.update(object="Scenario not loaded: the file could not be applied "
                                           "(details in the server log).", visible=True)
