"""Rendering HoloViews figures for reports: PNG through the matplotlib backend, one
self-contained HTML page through Bokeh with inline resources (no CDN: it must render offline)."""

from __future__ import annotations

import html
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["ensure_backends", "save_png", "Section", "HtmlReport"]

_LOADED = False


def ensure_backends() -> Any:
    """Load HoloViews' Bokeh and matplotlib plotting backends (Bokeh current); returns ``hv``."""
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


def save_png(obj: Any, path: str | Path) -> Path:
    """Write a HoloViews object as PNG (matplotlib backend)."""
    hv = ensure_backends()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    hv.save(obj, path, backend="matplotlib", fmt="png")
    return path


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

    def __init__(self, title: str, intro: str = ""):
        self.title, self.intro = title, intro
        self.sections: list[Section] = []

    def add(self, section: Section) -> Section:
        self.sections.append(section)
        return section

    def write(self, path: str | Path) -> Path:
        hv = ensure_backends()
        from bokeh.embed import components
        from bokeh.resources import INLINE

        renderer = hv.renderer("bokeh")
        models = [renderer.get_plot(s.figure).state for s in self.sections]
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
