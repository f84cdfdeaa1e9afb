"""A page-side fix for BokehJS 3.x, installed in every served session (:func:`install`).

**Identical stylesheets are not rewritten.** BokehJS positions each renderer's DOM element
(glyph renderers, axes, grids, titles, legends, …: ~25 per plot) by a ``<style>`` element in its
shadow root, and rewrites that element's text at *every* paint, whether or not the box moved
(``RendererView.paint`` → ``update_position`` → ``InlineStyleSheet.replace`` →
``el.textContent = css``; BokehJS 3.9, ``core/dom.ts``). Chromium re-parses a rewritten sheet and
invalidates the styles of its scope, and BokehJS reads computed styles during the same paint
(``VisualProperties._get_css_value``: ``getComputedStyle(el).getPropertyValue('--bk-…')``), so
every rewrite is followed by a forced style recalculation of the page (~0.6 ms each with this
page's ~300 shadow roots, measured: 45 per slider move). Skipping a write of the text the
element already holds changes nothing on the page (the same sheet stays in force) and removes
those recalculations; a changed box is written as before.

Why a patch and not a setting: no Bokeh or Panel option avoids the rewrite. The fix is
feature-detected: with another BokehJS whose module lacks the method, nothing is changed.
tests/ui/test_dashboard_ui.py checks it is installed and that plots still follow a resize.
"""

from __future__ import annotations

from typing import Any

from bokeh.models import CustomJS

SAME_STYLESHEET_GUARD = """
const dom = (typeof Bokeh !== 'undefined' && Bokeh.require) ? Bokeh.require('core/dom') : null;
const Sheet = dom ? dom.InlineStyleSheet : null;
const proto = Sheet ? Sheet.prototype : null;
if (proto && typeof proto._update === 'function' && !proto._update.__rd_same_guard) {
  const update = proto._update;
  const guarded = function (css) {
    if (this.el != null && this.el.textContent === css) return;  // the same sheet: no re-parse
    return update.call(this, css);
  };
  guarded.__rd_same_guard = true;
  proto._update = guarded;
}
window.__rd_same_stylesheet_guard = proto != null && proto._update.__rd_same_guard === true;
"""
"""The JavaScript of the fix (idempotent; ``window.__rd_same_stylesheet_guard`` says whether it
is in force)."""


def install(doc: Any) -> None:
    """Run :data:`SAME_STYLESHEET_GUARD` in the page of Bokeh document ``doc`` once it is ready
    (Bokeh's ``document_ready`` event; nothing for ``None``, e.g. a session without a page)."""
    if doc is None:
        return
    doc.js_on_event("document_ready", CustomJS(code=SAME_STYLESHEET_GUARD))
