"""The Lessons tab: choose a lesson, then step through its scenario (previous / next).

Each step sets every input at once (one snapshot: ``state.apply_scenario`` of the step's
scenario, the speed exactly as the lesson types it) and shows the step's text. The step's
inputs are listed under the text, so a reader sees what changed. Lessons are data
(:mod:`rail_dyn.dashboard.lessons`).
"""

from __future__ import annotations

import html
import logging
from typing import Any

import panel as pn
import param

from ...units import ms_to_kmh
from ..lessons import LESSONS, Lesson, LessonStep
from ..scenario_file import apply_scenario
from .base import StoreView

log = logging.getLogger("rail_dyn.dashboard")


def step_inputs_text(step: LessonStep) -> str:
    """One line naming the step's inputs: site, track EI, train, speed (rounded, units)."""
    scen = step.scenario
    site = (f"Winkler bed k = {scen.site.winkler_k / 1e6:.0f} MN/m²" if scen.site.is_winkler
            else f"site {scen.site.preset}")
    ei = scen.track.param_dict().get("EI")
    track = f"{scen.track.model}" + (f", EI = {ei / 1e6:.0f} MN·m²" if ei else "")
    return (f"{site}; {track}; train X2000 {scen.train.kind}s; "
            f"speed {step.speed_kmh:g} km/h")


class LessonsView(StoreView):
    """Lesson selector, step text, previous / next."""

    lesson_key = param.String(default="", doc="Key of the chosen lesson ('' = none).")
    step_index = param.Integer(default=0, bounds=(0, None), doc="0-based step of the lesson.")

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self.select = pn.widgets.Select(label="Lesson", css_classes=["rd-lesson"],
                                        options={"—": ""} | {
                                            lesson.title: key for key, lesson in LESSONS.items()})
        self.prev = pn.widgets.Button(label="◀ Previous", disabled=True, width=120,
                                      css_classes=["rd-lesson-prev"])
        self.next = pn.widgets.Button(label="Next ▶", disabled=True, width=120,
                                      color="primary", css_classes=["rd-lesson-next"])
        self.counter = pn.pane.HTML("", css_classes=["rd-lesson-counter"], margin=(8, 10))
        self.text = pn.pane.Markdown("Choose a guided scenario. Each lesson is a few steps; "
                                     "**Next** sets the inputs of the next step.",
                                     css_classes=["rd-lesson-text"],
                                     sizing_mode="stretch_width")
        self.inputs_line = pn.pane.HTML("", css_classes=["rd-lesson-inputs"],
                                        sizing_mode="stretch_width")
        self.select.param.watch(self._on_select, "value")
        self.prev.on_click(lambda e: self.go(self.step_index - 1))
        self.next.on_click(lambda e: self.go(self.step_index + 1))
        self._layout = pn.Column(self.select, pn.Row(self.prev, self.next, self.counter),
                                 self.text, self.inputs_line, sizing_mode="stretch_width")

    @property
    def lesson(self) -> Lesson | None:
        """The chosen lesson (None before a choice)."""
        return LESSONS.get(self.lesson_key)

    def choose(self, key: str) -> None:
        """Start lesson ``key`` at its first step."""
        self.lesson_key = key
        self.go(0)

    def apply(self, key: str) -> None:
        """Start lesson ``key`` (the first step's inputs): :meth:`choose`."""
        self.choose(key)

    def go(self, index: int) -> None:
        """Apply step ``index`` (clamped) of the chosen lesson: its inputs, then its text."""
        lesson = self.lesson
        if lesson is None:
            return
        index = min(max(int(index), 0), len(lesson.steps) - 1)
        step = lesson.steps[index]
        try:
            apply_scenario(self.store.state, step.scenario, step.speed_kmh)
        except Exception:  # the message on the page, the detail in the log
            log.exception("lesson %s step %d failed", lesson.key, index)
            self.text.object = "That step could not be applied; the server log has details."
            return
        self.step_index = index
        n = len(lesson.steps)
        self.counter.object = (f"<span data-step='{index + 1}' data-steps='{n}'>Step "
                               f"{index + 1} of {n}</span>")
        self.text.object = (f"### {lesson.title}\n\n**{index + 1}. {step.title}.** "
                            f"{step.text}")
        self.inputs_line.object = (f"<div style='font-size:0.85em;color:#444' "
                                   f"data-speed-kmh='{step.speed_kmh!r}'>Inputs of this step: "
                                   f"{html.escape(step_inputs_text(step))} "
                                   f"({float(ms_to_kmh(step.scenario.speeds[0])):.0f} km/h "
                                   f"on the speed slider)</div>")
        self.prev.disabled = index == 0
        self.next.disabled = index == n - 1

    def _on_select(self, event: Any) -> None:
        if event.new:
            self.choose(event.new)
        else:
            self.lesson_key = ""
            self.prev.disabled = self.next.disabled = True


__all__ = ["LessonsView", "step_inputs_text"]
