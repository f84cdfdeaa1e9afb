"""The verdict: this site's critical speed and how close the line speed is to it.

One sentence first (the governing critical speed: the DAF maximum of a sweep refined around its
maxima, ``rd.critical_speed(...).sweep``), then the range of the three estimates with their
names, the line speed as a fraction of the critical speed, and the user's design margin (default
0.7, a common rule of thumb) with the highest line speed that respects it. Below: the numbers of
the current case. The numbers travel in ``data-verdict`` / ``data-result`` attributes (SI) so
browser tests compare them with an offline computation.
"""

from __future__ import annotations

import html
import json
import math
from typing import Any

import panel as pn

from ...units import m_to_mm, ms_to_kmh
from ..store import CaseResult
from .base import PaneFrame, StoreView, TagPane


def _kmh(v: float) -> str:
    return f"{ms_to_kmh(v):.0f} km/h" if math.isfinite(v) else "–"


def finite_check_rows(res: Any) -> list[tuple[str, str]]:
    """The finite solver's self-check (``res.diagnostics``) as (label, value) rows: the
    window's periodic image and the difference from the moving solver's steady state
    (``rd.FiniteTrackWarning`` fires above 2 %; its message is listed under the numbers)."""
    diag = getattr(res, "diagnostics", None)
    if diag is None:
        return []
    rows = [("finite: window image", f"{100 * diag.window_residual:.2f} % of the peak")]
    if diag.steady_state_difference is not None:
        rows.append(("finite vs moving steady state",
                     f"{100 * diag.steady_state_difference:+.2f} % peak-to-peak"))
    elif diag.steady_state_note:
        rows.append(("finite vs moving steady state", diag.steady_state_note))
    return rows


def verdict_html(result: CaseResult, margin: float) -> str:
    """HTML of the verdict of ``result`` with design margin ``margin`` (fraction of v_cr)."""
    v = result.verdict
    inputs = result.inputs
    res = result.shown
    case = {"peak_up": res.peak_up, "peak_down": res.peak_down, "daf": result.daf,
            "speed": inputs.speed, "method": res.method, "fingerprint": result.fingerprint}
    if v is None:
        sentence = ("No critical speed found for these inputs (no resonance in the speed "
                    "range); the curves below show the response.")
        data: dict[str, Any] = {}
    else:
        data = v.as_dict(margin)
        lo, hi = v.estimate_range
        names = "; ".join(f"{html.escape(name)} {_kmh(val)}" for name, val in
                          sorted(v.estimates.items(), key=lambda kv: kv[1])
                          if math.isfinite(val))
        ok = v.respects(margin)
        verdict_word = ("respects" if ok else "exceeds")
        color = "#1b7a3a" if ok else "#b00020"
        sentence = (
            f"<div class='rd-verdict-main' style='font-size:1.35em'>Critical speed of this "
            f"site: <b class='rd-vcrit'>{_kmh(v.critical_speed)}</b> "
            f"<span style='font-size:0.7em;color:#555'>(DAF {v.critical_daf:.2f}; maximum of "
            f"the speed sweep refined to ≤ 1 km/h)</span></div>"
            f"<div style='font-size:0.85em;color:#333'>The three estimates span "
            f"{_kmh(lo)}–{_kmh(hi)}: {names}.</div>"
            f"<div style='font-size:1.1em;margin-top:4px'>Line speed "
            f"<b>{_kmh(v.line_speed)}</b> = <b class='rd-ratio'>{v.ratio:.2f}</b> × critical "
            f"speed. With the design margin {margin:.2f} × v_cr the highest line speed is "
            f"<b class='rd-allowed'>{_kmh(v.allowed_speed(margin))}</b>: this line speed "
            f"<b style='color:{color}'>{verdict_word}</b> it.</div>")
    rows = [("speed", _kmh(inputs.speed)), ("solver", res.method),
            ("peak up", f"{m_to_mm(res.peak_up):+.2f} mm"),
            ("peak down", f"{m_to_mm(res.peak_down):+.2f} mm"),
            ("peak-to-peak", f"{m_to_mm(res.peak_to_peak):.2f} mm"),
            ("DAF at this speed", f"{result.daf:.2f}" if math.isfinite(result.daf) else "–")]
    if inputs.method == "finite" and result.finite is None:
        rows.append(("finite solver", "not run for these inputs: press Run"))
    rows += finite_check_rows(res)
    cells = "".join(f"<div class='rd-num'><div style='font-size:0.75em;color:#555'>"
                    f"{html.escape(k)}</div><div style='font-size:1.1em;font-weight:600'>"
                    f"{html.escape(val)}</div></div>" for k, val in rows)
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in result.notes)
    notes_html = (f"<ul class='rd-notes' style='font-size:0.8em;color:#8a5a00'>{notes}</ul>"
                  if notes else "")
    return (f"<div class='rd-verdict' data-verdict='{html.escape(json.dumps(data))}' "
            f"data-result='{html.escape(json.dumps(case))}'>{sentence}"
            f"<div style='display:flex;flex-wrap:wrap;gap:18px;margin-top:6px'>{cells}</div>"
            f"{notes_html}</div>")


class HeadlineView(StoreView):
    """The verdict pane with its design-margin input."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        # set directly (changes at every slider move; see TagPane)
        self.html = TagPane("", css_classes=["rd-headline"], margin=(5, 10))
        self.margin = pn.widgets.FloatInput.from_param(
            self.store.param.design_margin, width=230, css_classes=["rd-margin"],
            name="Design margin (× v_cr)",
            description="Highest allowed line speed as a fraction of the critical speed; 0.7 "
                        "is a common rule of thumb.")
        self.frame = PaneFrame("headline", self.html, sizing_mode="stretch_width")
        self.frames = [self.frame]
        self._layout = pn.Row(self.frame.layout, self.margin, sizing_mode="stretch_width")
        self.store.param.watch(lambda e: self._redraw(), "design_margin")
        if self.store.result is not None:
            self.render(self.store.result)
        self.mark()

    def _redraw(self) -> None:
        if self.frame.shown is not None:
            self.html.object = verdict_html(self.frame.shown, self.store.design_margin)

    def render(self, result: CaseResult) -> None:
        """Show the verdict of ``result`` (a first result without the critical-speed estimates
        leaves the older verdict on screen, marked "updating…")."""
        if "critical" in result.pending:
            return
        self.frame.shown = result
        self._redraw()
