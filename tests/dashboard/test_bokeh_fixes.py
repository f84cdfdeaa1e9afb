"""rail_dyn.dashboard.bokeh_fixes: the stylesheet guard and the legend fix are registered for
the page (their effect in the browser: tests/ui/test_dashboard_ui.py,
``test_stylesheet_guard_is_installed_and_plots_follow_a_resize`` and the two legend tests)."""

from bokeh.document import Document
from bokeh.models import CustomJS

from rail_dyn.dashboard import bokeh_fixes


def test_install_registers_the_guard_once_the_document_is_ready():
    doc = Document()
    bokeh_fixes.install(doc)
    callbacks = doc.callbacks._js_event_callbacks.get("document_ready", [])
    assert all(isinstance(cb, CustomJS) for cb in callbacks)
    assert [cb.code for cb in callbacks] == [bokeh_fixes.SAME_STYLESHEET_GUARD,
                                             bokeh_fixes.LEGEND_ITEMS_COALESCE]
    assert "textContent === css" in callbacks[0].code
    assert "_render_items" in callbacks[1].code and "queueMicrotask" in callbacks[1].code


def test_install_without_a_document_does_nothing():
    bokeh_fixes.install(None)  # (a session without a page: nothing to patch, no error)
