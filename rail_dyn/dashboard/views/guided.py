"""The Lessons tab, minimal: choose a lesson, its first step's scenario sets the inputs (one
snapshot). Issue 9B's ``views/lessons.py`` (stepping, presenter mode) replaces it."""

from __future__ import annotations

import logging
from typing import Any

import panel as pn

from ..lessons import LESSONS
from .base import StoreView

log = logging.getLogger("rail_dyn.dashboard")


class GuidedView(StoreView):
    """Lesson selector and its explanation."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self.lesson = pn.widgets.Select(name="Lesson", css_classes=["rd-lesson"],
                                        options={"—": ""} | {
                                            lesson.title: key
                                            for key, lesson in LESSONS.items()})
        self.text = pn.pane.Markdown("Choose a guided scenario.")
        self.lesson.param.watch(self._on_lesson, "value")
        self._layout = pn.Column(self.lesson, self.text, sizing_mode="stretch_width")

    def apply(self, key: str) -> None:
        """Set the inputs of lesson ``key``'s first step (one snapshot when all are set)."""
        lesson = LESSONS[key]
        step = lesson.step(0)
        try:
            self.store.state.apply_scenario(step.scenario)
        except Exception:  # the message on the page, the detail in the log
            log.exception("lesson %s failed", key)
            self.text.object = "That lesson could not be applied; the server log has details."
            return
        self.text.object = (f"### {lesson.title}\n\n{lesson.summary}\n\n"
                            f"**{step.title}.** {step.text}")

    def _on_lesson(self, event: Any) -> None:
        if event.new:
            self.apply(event.new)
