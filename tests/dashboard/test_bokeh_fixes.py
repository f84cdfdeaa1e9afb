"""rail_dyn.dashboard.bokeh_fixes: the stylesheet guard is registered for the page (its effect
in the browser: tests/ui/test_dashboard_ui.py,
``test_stylesheet_guard_is_installed_and_plots_follow_a_resize``)."""

from bokeh.document import Document
from bokeh.models import CustomJS

from rail_dyn.dashboard import bokeh_fixes


def test_install_registers_the_guard_once_the_document_is_ready():
    doc = Document()
    bokeh_fixes.install(doc)
    callbacks = doc.callbacks._js_event_callbacks.get("document_ready", [])
    assert len(callbacks) == 1 and isinstance(callbacks[0], CustomJS)
    assert callbacks[0].code == bokeh_fixes.SAME_STYLESHEET_GUARD
    assert "textContent === css" in callbacks[0].code


def test_install_without_a_document_does_nothing():
    bokeh_fixes.install(None)  # (a session without a page: nothing to patch, no error)
