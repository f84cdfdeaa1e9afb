"""The Measurements tab as before the restructure (Ledsgaard's digitised traces). Issue 9B's
``views/measurements.py`` replaces it."""

from __future__ import annotations

from typing import Any

import holoviews as hv
import panel as pn

from ... import plots
from .base import StoreView


class MeasuredView(StoreView):
    """Madshus & Kaynia (2000) measured traces at Ledsgaard."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self._layout = pn.Column(pn.pane.HoloViews(plots.measured_traces().opts(
            hv.opts.Curve(responsive=True, height=320)), linked_axes=False),
            sizing_mode="stretch_width")
