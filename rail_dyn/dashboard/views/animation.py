"""The Animation tab: the train passing (player) and an automatic speed sweep.

The speed sweep steps the line speed from *from* to *to* (km/h) by *step*, one step each time
the previous speed's result is complete (never faster than the engine: a step waits while the
store is busy), and shows the deflection in the train frame at each speed — the wave tail
growing as the speed approaches the critical speed. It moves the real input (the sidebar's
speed follows), so every other pane stays consistent with it.

Extends the store's :class:`~rail_dyn.dashboard.views.player.PlayerView` (the fixed-frame
passage), whose player gets the full width so its buttons are no longer clipped.
"""

from __future__ import annotations

from typing import Any

import holoviews as hv
import panel as pn
import param

from ... import plots
from ...units import ms_to_kmh
from ..store import CaseResult
from .base import PaneFrame
from .live import live_opts
from .player import PlayerView

TICK_MS = 400
"""Period of the sweep's check (ms): it advances only once the last step's result is shown."""


class AnimationView(PlayerView):
    """Player over the passage + automatic speed sweep in the train frame."""

    sweeping = param.Boolean(default=False, doc="The automatic speed sweep is running.")

    def __init__(self, **params: Any) -> None:
        # The train-frame stream first: the base class renders the current result on creation.
        self.train_pipe = hv.streams.Pipe(data=None)
        super().__init__(**params)
        # Full width and room for the loop buttons: at 520 px Panel's player clipped them.
        self.player.param.update(width=None, sizing_mode="stretch_width", height=90)
        self.sweep_from = pn.widgets.FloatInput(label="from (km/h)", value=60.0, step=10.0,
                                                start=5.0, end=500.0, width=110)
        self.sweep_to = pn.widgets.FloatInput(label="to (km/h)", value=300.0, step=10.0,
                                              start=5.0, end=500.0, width=110)
        self.sweep_step = pn.widgets.FloatInput(label="step (km/h)", value=10.0, step=1.0,
                                                start=0.5, end=100.0, width=110)
        self.sweep_button = pn.widgets.Toggle(label="▶ Sweep the speed", width=170,
                                              color="primary",
                                              css_classes=["rd-sweep-toggle"])
        self.sweep_text = pn.pane.HTML("", css_classes=["rd-sweep-status"], margin=(8, 10))
        self.sweep_button.link(self, value="sweeping")
        self.param.watch(self._on_sweeping, "sweeping")
        self._callback: Any = None
        self._target: float | None = None

        def train_frame(data: dict | None) -> hv.Overlay:
            if data is None:
                return plots.deflection_snapshot([0.0, 1.0], [0.0, 0.0], [], moving_frame=True)
            res = data["result"]
            return plots.snapshot_from_result(res).opts(
                title=f"Train frame at {ms_to_kmh(res.speed):.0f} km/h "
                      f"(DAF {data['daf']:.2f})")

        self.dm_train = hv.DynamicMap(train_frame, streams=[self.train_pipe]).opts(*live_opts())
        self.train_frame = PaneFrame("sweep", pn.pane.HoloViews(
            self.dm_train, linked_axes=False, sizing_mode="stretch_width"),
            sizing_mode="stretch_width")
        self.frames = [*self.frames, self.train_frame]
        self._built = True
        sweep_box = pn.Column(
            pn.pane.Markdown("**Automatic speed sweep**: the line speed steps up and the "
                             "deflection in the train frame follows, one complete result per "
                             "step.", sizing_mode="stretch_width"),
            pn.Row(self.sweep_from, self.sweep_to, self.sweep_step, self.sweep_button,
                   self.sweep_text), self.train_frame.layout, sizing_mode="stretch_width")
        self._layout = pn.Column(sweep_box, *self._layout.objects, sizing_mode="stretch_width")
        if self.store.result is not None:
            self.render(self.store.result)

    def render(self, result: CaseResult) -> None:
        """The passage frames (player) and the train-frame snapshot of ``result``."""
        super().render(result)
        self.train_pipe.send({"result": result.moving, "daf": result.daf})
        if getattr(self, "_built", False):
            self.train_frame.shown = result

    # ------------------------------------------------------------------ sweep
    def _on_sweeping(self, event: param.parameterized.Event) -> None:
        if event.new:
            self.start_sweep()
        else:
            self.stop_sweep()

    def start_sweep(self) -> None:
        """Set the first speed and advance on a periodic callback."""
        self._target = float(self.sweep_from.value)
        self.store.state.speed_kmh = self._target
        self._status()
        if self._callback is None and pn.state.curdoc is not None:
            self._callback = pn.state.add_periodic_callback(self.tick, period=TICK_MS)

    def stop_sweep(self, text: str = "stopped") -> None:
        """Stop advancing (the last speed stays)."""
        if self._callback is not None:
            self._callback.stop()
            self._callback = None
        self._target = None
        if self.sweep_button.value:
            self.sweep_button.value = False
        self.sweep_text.object = f"<span data-sweep='{text}'>Sweep {text}.</span>"

    def tick(self) -> bool:
        """Advance one step once the current step's result is complete; returns True when it
        advanced. Stops after the last speed."""
        if self._target is None:
            return False
        shown = self.store.result
        inputs = self.store.inputs
        done = (not self.store.busy and shown is not None and inputs is not None
                and shown.fingerprint == inputs.fingerprint)
        if not done:
            return False
        nxt = self._target + float(self.sweep_step.value)
        if nxt > float(self.sweep_to.value) + 1e-9:
            self.stop_sweep("finished")
            return False
        self._target = nxt
        self.store.state.speed_kmh = nxt
        self._status()
        return True

    def _status(self) -> None:
        self.sweep_text.object = (f"<span data-sweep='running' data-speed='{self._target!r}'>"
                                  f"Sweeping: {self._target:.0f} km/h (to "
                                  f"{self.sweep_to.value:.0f})</span>")

    def destroy(self) -> None:
        """Stop the sweep and drop this view's stream subscribers."""
        self.stop_sweep()
        self.dm_train.data.clear()
        self.train_pipe.clear()


__all__ = ["AnimationView"]
