"""Page-side fixes for BokehJS 3.x, installed in every served session (:func:`install`).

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

**A legend's items are built at most twice per task.** A ``LegendView`` rebuilds every item
(its DOM and one canvas per glyph icon) on a change of *any* model its items reach
(``on_transitive_change(items, …, {recursive: true})``: the renderers, their glyphs and data
sources), once per changed model. A layer edit gives the DAF, peaks and dispersion plots new
data in one message, and their three legends were rebuilt 26 times while BokehJS applied it
(14–20 ms of the page per edit, measured; one rebuild per slider move). The first rebuild of a
task runs at once, as before (``render()`` relies on its items); a repeat within the same task
is replaced by one rebuild at the task's end (a microtask, before the next frame paints),
followed by a paint request for the new icons, so the legend ends on the last state as before.

Why patches and not settings: no Bokeh or Panel option avoids either. Both are
feature-detected: with another BokehJS whose module lacks the method, nothing is changed.
tests/ui/test_dashboard_ui.py checks they are installed, that plots still follow a resize and
that the legends end on the page's last state.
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
"""The JavaScript of the stylesheet fix (idempotent; ``window.__rd_same_stylesheet_guard`` says
whether it is in force)."""

LEGEND_ITEMS_COALESCE = """
const legend = (typeof Bokeh !== 'undefined' && Bokeh.require)
  ? Bokeh.require('models/annotations/legend') : null;
const view = legend ? legend.LegendView : null;
const lproto = view ? view.prototype : null;
if (lproto && typeof lproto._render_items === 'function'
    && !lproto._render_items.__rd_coalesced) {
  const render_items = lproto._render_items;
  const coalesced = function () {
    if (this.__rd_built_in_task) {  // a repeat in this task: once more at its end
      if (!this.__rd_build_again) {
        this.__rd_build_again = true;
        queueMicrotask(() => {
          this.__rd_build_again = false;
          if (this.is_destroyed) return;
          render_items.call(this);
          this.request_paint();  // (the new items' glyph icons)
        });
      }
      return;
    }
    this.__rd_built_in_task = true;
    queueMicrotask(() => { this.__rd_built_in_task = false; });
    return render_items.call(this);
  };
  coalesced.__rd_coalesced = true;
  lproto._render_items = coalesced;
}
window.__rd_legend_items_coalesced = lproto != null
  && lproto._render_items.__rd_coalesced === true;
"""
"""The JavaScript of the legend fix (idempotent; ``window.__rd_legend_items_coalesced`` says
whether it is in force)."""

FIXES = (SAME_STYLESHEET_GUARD, LEGEND_ITEMS_COALESCE)
"""Every fix, in the order they are installed."""


def install(doc: Any) -> None:
    """Run :data:`FIXES` in the page of Bokeh document ``doc`` once it is ready (Bokeh's
    ``document_ready`` event; nothing for ``None``, e.g. a session without a page). Each fix is
    its own callback: one that finds nothing to patch leaves the others in force."""
    if doc is None:
        return
    for code in FIXES:
        doc.js_on_event("document_ready", CustomJS(code=code))
