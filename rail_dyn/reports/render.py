"""Rendering HoloViews figures for reports: PNG drawn with matplotlib, one self-contained HTML
page through Bokeh with inline resources (no CDN: it must render offline).

The figures are HoloViews elements (from :mod:`rail_dyn.plots` and the report modules); they are
converted here element by element (Curve, Scatter, VLine, Image, Table; Overlays; Layouts)
straight to matplotlib and Bokeh — HoloViews' own renderers cost about a second per figure,
which dominated the reports' run time. Neither conversion needs a HoloViews plotting backend
(:func:`holoviews`; titles are the elements' labels): loading one imports Panel (~2 CPU-s),
which only figures styled with ``.opts`` need (:func:`ensure_backends`)."""

from __future__ import annotations

import html
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ensure_backends", "holoviews", "save_png", "to_bokeh", "Section", "HtmlReport"]

_LOADED = False


def holoviews() -> Any:
    """The ``holoviews`` module without a plotting backend: enough to build and read the
    elements this module converts (loading HoloViews' backends imports Panel, seconds)."""
    import holoviews as hv

    return hv


def ensure_backends() -> Any:
    """Load HoloViews' Bokeh and matplotlib plotting backends (Bokeh current); returns ``hv``.
    Only figures that set HoloViews options (``.opts``) need them; this module does not."""
    global _LOADED
    import holoviews as hv

    if not _LOADED:
        import matplotlib

        matplotlib.use("Agg", force=True)
        import holoviews.plotting.bokeh  # noqa: F401
        import holoviews.plotting.mpl  # noqa: F401

        hv.Store.set_current_backend("bokeh")
        _LOADED = True
    return hv


def _panels(obj: Any) -> tuple[list[Any], int]:
    """Panels of a Layout (or the object itself) and the number of columns."""
    hv = holoviews()
    if isinstance(obj, hv.Layout):
        return list(obj), int(getattr(obj, "_max_cols", 1) or 1)
    return [obj], 1


def _elements(panel: Any) -> list[Any]:
    hv = holoviews()
    return list(panel) if isinstance(panel, hv.Overlay) else [panel]


def _title(obj: Any) -> str:
    """The title set by ``.opts(title=…)`` (when a backend is loaded), else the label."""
    if _LOADED:
        try:
            title = str(obj.opts.get("plot").kwargs.get("title", "") or "")
        except Exception:  # noqa: BLE001 - options lookup is best effort
            title = ""
        if title:
            return title
    return str(getattr(obj, "label", "") or "")


def _image(el: Any) -> tuple[np.ndarray, tuple[float, ...], tuple[float, float]]:
    """(data with row 0 at the bottom, (left, bottom, right, top), (low, high) > 0)."""
    data = np.asarray(el.dimension_values(2, flat=False), float)  # row 0: lowest y
    left, bottom, right, top = el.bounds.lbrt()
    pos = data[data > 0]
    hi = float(pos.max()) if pos.size else 1.0
    return np.clip(data, hi * 1e-3, None), (left, bottom, right, top), (hi * 1e-3, hi)


_MARGIN_LEFT, _MARGIN_RIGHT, _MARGIN_BOTTOM, _MARGIN_TOP = 0.85, 0.2, 0.6, 0.35
_SUPTITLE, _GAP_X, _GAP_Y = 0.35, 1.0, 0.9
"""Margins and gaps of :func:`save_png`'s panels, inches (axis labels, tick labels, titles)."""


def save_png(obj: Any, path: str | Path) -> Path:
    """Write a HoloViews object (Curve/Scatter/VLine/Image/Table, Overlays, Layouts) as a PNG,
    drawn directly with matplotlib (HoloViews' own matplotlib backend costs ~1 s a figure).
    A bare :class:`matplotlib.figure.Figure` on the Agg canvas (no pyplot state) with fixed
    margins in inches: ``tight_layout``/constrained layout measure every text by an extra
    draw (×1.6 the drawing cost of a 4-panel figure)."""
    hv = holoviews()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    panels, ncols = _panels(obj)
    nrows = -(-len(panels) // ncols)
    width, height = 6.4 * ncols, 3.4 * nrows
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    title = _title(obj) if len(panels) > 1 else ""
    has_image = any(isinstance(el, hv.Image) for panel in panels for el in _elements(panel))
    top = _MARGIN_TOP + (_SUPTITLE if title else 0.0)
    fig.subplots_adjust(left=_MARGIN_LEFT / width, right=1 - _MARGIN_RIGHT / width,
                        bottom=_MARGIN_BOTTOM / height, top=1 - top / height,
                        wspace=(_GAP_X + (0.9 if has_image else 0.0)) / (6.4 - _MARGIN_LEFT),
                        hspace=_GAP_Y / (3.4 - _MARGIN_BOTTOM - _MARGIN_TOP))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    for ax, panel in zip(axes.flat, panels, strict=False):
        labelled = False
        limits = None
        for el in _elements(panel):
            if isinstance(el, hv.Table):
                ax.axis("off")
                cols = [d.pprint_label for d in el.dimensions()]
                rows = [[f"{v:g}" if isinstance(v, float) else str(v) for v in r]
                        for r in el.array().tolist()]
                ax.table(cellText=rows, colLabels=cols, loc="center")
                continue
            if isinstance(el, hv.VLine):
                ax.axvline(float(el.data), color="black", ls="--", lw=1)
                continue
            if isinstance(el, hv.Image):
                data, (l, b, r, t), (lo, hi) = _image(el)
                im = ax.imshow(data, extent=(l, r, b, t), origin="lower", aspect="auto",
                               norm=LogNorm(lo, hi), cmap="viridis")
                fig.colorbar(im, ax=ax, label=el.vdims[0].pprint_label)
                limits = ((l, r), (b, t))
            elif isinstance(el, hv.Scatter):
                ax.scatter(el.dimension_values(0), el.dimension_values(1), s=10,
                           color="black" if el.label == "axles" else None, zorder=3)
            elif isinstance(el, hv.Curve):
                ax.plot(el.dimension_values(0), el.dimension_values(1), lw=1.5,
                        label=el.label or None)
                labelled |= bool(el.label)
            ax.set_xlabel(el.kdims[0].pprint_label)
            ax.set_ylabel(el.vdims[0].pprint_label if el.vdims else el.kdims[1].pprint_label)
        if limits is not None:  # an image fixes the frame; lines drawn over it are clipped
            ax.set_xlim(*limits[0])
            ax.set_ylim(*limits[1])
        ax.set_title(_title(panel) or "", fontsize=10)
        if labelled:
            ax.legend(fontsize=7, loc="best")
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=80)
    return path


def to_bokeh(obj: Any) -> Any:
    """Bokeh model of a HoloViews object (same element set as :func:`save_png`), built
    directly (a fraction of the cost of HoloViews' renderer). Glyphs are added with
    ``add_glyph`` (no per-glyph non-selection/muted copies; the legend hides, it does not
    mute); a panel's glyphs share one data source and one view, and a
    Scatter that marks the points of the Curve before it shares that Curve's columns and
    legend entry: serialisation cost grows with the number of models (418 → 190 for a
    4-panel figure of 3 curves with points)."""
    hv = holoviews()
    from bokeh.layouts import gridplot
    from bokeh.models import (
        CDSView,
        ColorBar,
        ColumnDataSource,
        DataTable,
        Legend,
        LegendItem,
        Line,
        LogColorMapper,
        Range1d,
        Scatter,
        Span,
        TableColumn,
    )
    from bokeh.palettes import Category10_10, Viridis256
    from bokeh.plotting import figure

    panels, ncols = _panels(obj)
    models = []
    for panel in panels:
        els = _elements(panel)
        if len(els) == 1 and isinstance(els[0], hv.Table):
            el = els[0]
            cols = [d.pprint_label for d in el.dimensions()]
            arr = el.array().tolist()
            src = ColumnDataSource({f"c{i}": [r[i] for r in arr] for i in range(len(cols))})
            models.append(DataTable(source=src, columns=[TableColumn(field=f"c{i}", title=c)
                                                         for i, c in enumerate(cols)],
                                    width=700, height=40 + 28 * len(arr), index_position=None))
            continue
        first = next(e for e in els if not isinstance(e, hv.VLine))
        ylab = first.vdims[0].pprint_label if first.vdims else first.kdims[1].pprint_label
        p = figure(width=1000 // ncols, height=320, title=_title(panel),
                   x_axis_label=first.kdims[0].pprint_label, y_axis_label=ylab,
                   tools="pan,wheel_zoom,box_zoom,reset,save,hover")
        n_curves = 0
        image_frame = None
        items: list[Any] = []
        # one data source per panel (columns x<i>/y<i>, NaN-padded to one length: a line
        # breaks at NaN, a marker is not drawn) and one view for its glyphs
        columns: dict[str, np.ndarray] = {}
        glyphs: list[tuple[Any, Any]] = []  # (glyph, legend label or None / legend item)
        last: tuple[Any, str, Any] | None = None  # (curve element, its column, legend item)
        for el in els:
            if isinstance(el, hv.VLine):
                p.add_layout(Span(location=float(el.data), dimension="height",
                                  line_dash="dashed", line_color="black"))
            elif isinstance(el, hv.Image):
                data, (l, b, r, t), (lo, hi) = _image(el)
                mapper = LogColorMapper(palette=Viridis256, low=lo, high=hi)
                p.image(image=[data], x=l, y=b, dw=r - l, dh=t - b, color_mapper=mapper)
                p.add_layout(ColorBar(color_mapper=mapper, title=el.vdims[0].pprint_label),
                             "right")
                image_frame = (l, r, b, t)
            elif isinstance(el, hv.Scatter):
                color = "black" if el.label == "axles" else Category10_10[(n_curves - 1) % 10]
                x, y = el.dimension_values(0), el.dimension_values(1)
                shared = (last is not None and last[0].label == el.label
                          and np.array_equal(last[0].dimension_values(0), x)
                          and np.array_equal(last[0].dimension_values(1), y))
                if shared:
                    col = last[1]
                else:
                    col = str(len(columns) // 2)
                    columns["x" + col], columns["y" + col] = x, y
                glyphs.append((Scatter(x="x" + col, y="y" + col, size=5, fill_color=color,
                                       line_color=color), last[2] if shared else None))
            elif isinstance(el, hv.Curve):
                col = str(len(columns) // 2)
                columns["x" + col], columns["y" + col] = (el.dimension_values(0),
                                                          el.dimension_values(1))
                item = LegendItem(label=el.label, renderers=[]) if el.label else None
                if item is not None:
                    items.append(item)
                glyphs.append((Line(x="x" + col, y="y" + col, line_width=2,
                                    line_color=Category10_10[n_curves % 10]), item))
                last = (el, col, item)
                n_curves += 1
        if glyphs:
            size = max(len(v) for v in columns.values())
            padded = {}
            for name, v in columns.items():
                v = np.asarray(v, dtype=float)
                padded[name] = np.concatenate([v, np.full(size - v.size, np.nan)])
            src = ColumnDataSource(padded)
            view = CDSView()    # a view belongs to one source: panels differ in length
            for glyph, item in glyphs:
                r = p.add_glyph(src, glyph, view=view)
                if item is not None:
                    item.renderers.append(r)
        if image_frame is not None:
            p.x_range = Range1d(image_frame[0], image_frame[1])
            p.y_range = Range1d(image_frame[2], image_frame[3])
        if items:
            p.add_layout(Legend(items=items, location="top_left", click_policy="hide",
                                label_text_font_size="8pt"))
        models.append(p)
    return models[0] if len(models) == 1 else gridplot(models, ncols=ncols)


@dataclass
class Section:
    """One figure of a report: heading, the HoloViews object, the thesis's statement, what we
    measured (computed at run time) and the PNG file name."""

    heading: str
    figure: Any
    thesis: str = ""
    measured: list[str] = field(default_factory=list)
    png: str | None = None


_CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
h1{font-size:1.6em} h2{font-size:1.25em;margin-top:2em;border-bottom:1px solid #ccc}
.thesis{background:#f4f1ea;border-left:4px solid #b08d57;padding:.5em 1em}
.measured{background:#eef4f8;border-left:4px solid #4a7fa7;padding:.5em 1em}
table{border-collapse:collapse} td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}
"""


_EXTERNAL_TAG = re.compile(r"<script[^>]*\bsrc=[^>]*>\s*</script>|<link[^>]*\bhref=[^>]*>",
                           re.IGNORECASE)


def _inline_resources(text: str) -> str:
    """Bokeh's inline resources without the file references that extensions (Panel's module
    shims) register: the report must not load anything (it is opened offline, from a file)."""
    return _EXTERNAL_TAG.sub("", text)


class HtmlReport:
    """Collects sections and writes one HTML file with Bokeh JS/CSS inlined."""

    def __init__(self, title: str, intro: str = "") -> None:
        self.title, self.intro = title, intro
        self.sections: list[Section] = []

    def add(self, section: Section) -> Section:
        self.sections.append(section)
        return section

    def write(self, path: str | Path) -> Path:
        from bokeh.embed import components
        from bokeh.resources import INLINE

        models = [to_bokeh(s.figure) for s in self.sections]
        script, divs = components(models) if models else ("", ())
        parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
                 f"<title>{html.escape(self.title)}</title><style>{_CSS}</style>",
                 _inline_resources(INLINE.render()), script, "</head><body>",
                 f"<h1>{html.escape(self.title)}</h1>"]
        if self.intro:
            parts.append(f"<p>{self.intro}</p>")
        for s, div in zip(self.sections, divs, strict=True):
            parts.append(f"<h2>{html.escape(s.heading)}</h2>")
            if s.thesis:
                parts.append(f"<div class='thesis'><b>Thesis:</b> {html.escape(s.thesis)}</div>")
            if s.measured:
                items = "".join(f"<li>{html.escape(m)}</li>" for m in s.measured)
                parts.append(f"<div class='measured'><b>rail_dyn (computed now):</b>"
                             f"<ul>{items}</ul></div>")
            parts.append(div)
            if s.png:
                parts.append(f"<p><small>PNG: {html.escape(s.png)}</small></p>")
        parts.append("</body></html>")
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("\n".join(parts), encoding="utf-8")
        return path
