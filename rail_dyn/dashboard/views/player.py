"""The Animation tab as before the restructure (a player over the train passage). Issue 9B's
``views/animation.py`` replaces it."""

from __future__ import annotations

from typing import Any

import holoviews as hv
import numpy as np
import panel as pn

from ... import plots
from ..store import CaseResult
from .base import PaneFrame, StoreView
from .live import live_opts

N_FRAMES = 60


class PlayerView(StoreView):
    """The deflection along the track while the train passes (fixed frame)."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self.pipe = hv.streams.Pipe(data=None)
        self.frame_stream = hv.streams.Stream.define("Frame", frame=0)()

        def anim(data: dict | None, frame: int) -> hv.Overlay:
            if data is None:
                return plots.deflection_snapshot([0.0, 1.0], [0.0, 0.0], [])
            res, times = data["result"], data["times"]
            t = float(times[min(int(frame), len(times) - 1)])
            return plots.deflection_snapshot(res.x, res.snapshot(t), res.axle_positions(t),
                                             title=f"Train passing: t = {t:.2f} s")

        self.dm = hv.DynamicMap(anim, streams=[self.pipe, self.frame_stream]).opts(*live_opts())
        self.player = pn.widgets.Player(name="Train passing", start=0, end=N_FRAMES - 1,
                                        value=0, interval=120, loop_policy="loop", width=520)
        self.player.param.watch(lambda e: self.frame_stream.event(frame=e.new), "value")
        pane = pn.pane.HoloViews(self.dm, linked_axes=False, sizing_mode="stretch_width")
        self.frame = PaneFrame("animation", pane, sizing_mode="stretch_width")
        self.frames = [self.frame]
        self._layout = pn.Column(pn.pane.Markdown("The deflection along the track while the "
                                                  "train passes (fixed frame)."),
                                 self.player, self.frame.layout, sizing_mode="stretch_width")
        if self.store.result is not None:
            self.render(self.store.result)
        self.mark()

    def render(self, result: CaseResult) -> None:
        """Frames of ``result``'s passage."""
        res = result.shown
        t = res.t if not res.is_moving else res.history_t
        times = np.linspace(float(t[0]), float(t[-1]), N_FRAMES)
        self.pipe.send({"result": res, "times": times})
        self.frame.shown = result
