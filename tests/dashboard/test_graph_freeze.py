"""``graph_freeze``: one model-graph recomputation when the graph changed, none when only data
did (a speed change), and the document's model index always right afterwards."""

from __future__ import annotations

import pytest
from bokeh.document import Document
from bokeh.models import ColumnDataSource, Div
from bokeh.plotting import figure

from rail_dyn.dashboard.views.base import graph_freeze


@pytest.fixture
def page():
    doc = Document()
    source = ColumnDataSource({"x": [0.0, 1.0], "y": [0.0, 1.0]})
    fig = figure()
    fig.line("x", "y", source=source)
    doc.add_root(fig)
    calls = []
    recompute = doc.models.recompute

    def counted() -> None:
        calls.append(1)
        recompute()

    doc.models.recompute = counted
    return doc, fig, source, calls


def test_data_only_changes_walk_no_model_graph(page):
    """Data, range bounds and text reference no models: no walk at the end, even around
    nested freezes (HoloViews wraps each plot update in one), where ``freeze()`` walks."""
    doc, fig, source, calls = page
    with graph_freeze(doc):
        with doc.models.freeze():
            source.data = {"x": [0.0, 2.0], "y": [1.0, 3.0]}
            fig.x_range.start = -1.0
            fig.title.text = "186 km/h"
    assert calls == []
    with doc.models.freeze():  # Bokeh's own: walks although nothing changed in the graph
        source.data = {"x": [0.0, 3.0], "y": [1.0, 4.0]}
    assert calls == [1]


def test_a_new_model_is_indexed_once(page):
    """A model added inside (a new renderer, its glyph and source) is in the document's index
    after one walk: the graph is recomputed exactly when it changed."""
    doc, fig, _source, calls = page
    with graph_freeze(doc):
        with doc.models.freeze():
            r = fig.scatter([0.0], [1.0])
        assert doc.get_model_by_id(r.id) is None  # held back inside
    assert calls == [1]
    assert doc.get_model_by_id(r.id) is r
    assert doc.get_model_by_id(r.glyph.id) is r.glyph


def test_a_removed_model_leaves_the_index(page):
    """Taking a renderer out is a graph change too."""
    doc, fig, _source, calls = page
    r = fig.renderers[0]
    assert doc.get_model_by_id(r.id) is r
    with graph_freeze(doc):
        fig.renderers = []
    assert calls == [1]
    assert doc.get_model_by_id(r.id) is None


def test_a_new_root_is_indexed(page):
    doc, _fig, _source, calls = page
    div = Div(text="x")
    with graph_freeze(doc):
        doc.add_root(div)
    assert doc.get_model_by_id(div.id) is div
    assert calls  # recomputed (``add_root`` relies on the freeze's exit)


def test_inside_another_freeze_that_freeze_recomputes(page):
    """Already frozen: the outer freeze owns the recomputation (it walks at its exit)."""
    doc, fig, _source, calls = page
    with doc.models.freeze():
        with graph_freeze(doc):
            r = fig.scatter([0.0], [1.0])
        assert calls == []
    assert calls == [1]
    assert doc.get_model_by_id(r.id) is r
