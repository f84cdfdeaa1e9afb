"""The Article II report keeps every figure and verdict while its rendering gets cheaper: one
section per thesis figure (Figs. 3–12) with the thesis's statement, the measured lines, one
Bokeh root and its PNG; a verdict per site of every parameter family; and the direct Bokeh
conversion draws every curve, marker and legend entry of the HoloViews figure it is given."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from rail_dyn import plots
from rail_dyn.reports import article2, common, render

VERDICT = re.compile(r"consistent with the thesis|DIFFERS from the thesis")


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("article2")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        path = article2.build(out, quick=True)
    return out, path.read_text(encoding="utf-8")


def _sections(text: str) -> dict[int, str]:
    parts = text.split("<h2>")[1:]
    return {int(re.match(r"Fig\. (\d+)", p).group(1)): p for p in parts}


def test_every_figure_has_its_section_png_and_bokeh_root(quick_report):
    out, text = quick_report
    sections = _sections(text)
    expected = {3, 4, 5, 6, 7} | {fam[0] for fam in article2.FAMILIES}
    assert set(sections) == expected and len(sections) == text.count("<h2>")
    assert text.count("data-root-id") == len(sections)
    for n, body in sections.items():
        assert "class='thesis'" in body and "class='measured'" in body, n
        png = re.search(r"PNG: (article2_fig\d\d\.png)", body).group(1)
        assert png == f"article2_fig{n:02d}.png"
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_every_verdict_is_still_stated(quick_report):
    _, text = quick_report
    sections = _sections(text)
    ref = sections[7]
    for claim in ("homogeneous half-spaces — late, strong rise: ", "peak near ",
                  "about twice the homogeneous-sand DAF"):
        line = next(li for li in re.findall(r"<li>(.*?)</li>", ref) if claim in li)
        assert VERDICT.search(line), line
    for fig_no, *_ in article2.FAMILIES:
        sites = article2.QUICK[fig_no][0]
        judged = [li for li in re.findall(r"<li>(.*?)</li>", sections[fig_no]) if "→" in li]
        assert len(judged) == len(sites), (fig_no, judged)
        assert all(VERDICT.search(li) for li in judged), (fig_no, judged)


def test_bokeh_conversion_draws_every_element():
    hv = render.holoviews()
    x = np.linspace(0.1, 1.0, 12)
    groups = {f"E ×{f:g}": (x[: 8 + i], 1 + f * x[: 8 + i] ** 2) for i, f in enumerate((0.5, 1, 2))}
    panel = common.curves(groups, common.dim("v_ratio", "v / c_R"), plots.DAF, "one site")
    fig = render.to_bokeh(hv.Layout([panel, panel], label="family").cols(2))
    from bokeh.models import Legend, Line, Scatter

    assert len(fig.children) == 2
    for plot, _row, _col in fig.children:
        lines = [r for r in plot.renderers if isinstance(r.glyph, Line)]
        marks = [r for r in plot.renderers if isinstance(r.glyph, Scatter)]
        assert len(lines) == len(marks) == len(groups)
        (legend,) = plot.select({"type": Legend})
        assert [it.label.value for it in legend.items] == list(groups)
        assert all(len(it.renderers) == 2 for it in legend.items)  # the curve and its points
        src = lines[0].data_source
        for r, (label, (gx, gy)) in zip(lines, groups.items(), strict=True):
            xs = np.asarray(src.data[r.glyph.x])
            ys = np.asarray(src.data[r.glyph.y])
            keep = ~np.isnan(xs)
            assert np.array_equal(xs[keep], gx) and np.array_equal(ys[keep], gy), label
        assert plot.title.text == "one site"


def test_titles_come_from_labels_without_a_plotting_backend():
    hv = render.holoviews()
    o = common.curves({"a": ([0, 1], [1, 2])}, common.dim("x", "x"), plots.DAF, "T1")
    assert render._title(o) == "T1"
    assert render._title(hv.Layout([o, o], label="Fig. 9: t").cols(2)) == "Fig. 9: t"
