"""A self-contained HTML report of one case: inputs, verdict, every plot, software version.

"Self-contained" means the page makes no request at all when opened from disk on an offline
machine: no CDN script or stylesheet, no web font, no favicon fetch, no Panel static file.

Why not ``panel.save(..., resources=INLINE)``: Panel's models carry stylesheet links to
``cdn.holoviz.org`` (markdown.css, loading.css, theme CSS) and favicon links, and once Panel is
imported Bokeh's bundle also lists the ``es-module-shims`` script of Panel's ESM models under
``static/extensions/panel/…`` — the three console errors of the old export. This module
therefore uses plain Bokeh: each HoloViews element is rendered to a Bokeh model
(``hv.render``), embedded with ``bokeh.embed.components``, and BokehJS itself is read from
Bokeh's installed static files and inlined; the tables are plain HTML with an inline style
sheet and the system font stack. No Panel import.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import html
import math
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import holoviews as hv
import holoviews.plotting.bokeh  # noqa: F401  (the Bokeh backend, without a notebook extension)
import numpy as np
from bokeh.embed import components
from bokeh.model import Model
from bokeh.util.paths import bokehjs_path

from .. import plots
from ..units import m_to_mm, ms_to_kmh, n_to_kn, pa_to_mpa

PLOT_WIDTH = 620
PLOT_HEIGHT = 340
"""Fixed plot size in the report, px (a file has no responsive container to fill)."""

STYLE = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,"Helvetica Neue",Arial,sans-serif;
margin:24px;color:#222;max-width:1320px}
h1{font-size:1.5em;color:#1f4e79;margin-bottom:4px}
h2{font-size:1.15em;color:#1f4e79;border-bottom:1px solid #ccd;padding-bottom:2px;margin-top:1.4em}
table.rd{border-collapse:collapse;font-size:0.9em;margin:6px 0}
table.rd th,table.rd td{border:1px solid #ccd;padding:3px 8px;text-align:left;white-space:nowrap}
table.rd th{background:#eef2f7}
.rd-verdict{font-size:1.05em;background:#f6f8fb;border-left:4px solid #1f4e79;padding:8px 12px}
.rd-plots{display:flex;flex-wrap:wrap;gap:12px}
.rd-foot{font-size:0.8em;color:#666;margin-top:2em}
"""

Rows = Sequence[tuple[str, str]]


def software_versions() -> dict[str, str]:
    """Versions of rail_dyn and the libraries that made the numbers and plots."""
    from .. import __version__

    out = {"rail_dyn": __version__}
    for dist in ("numpy", "scipy", "holoviews", "bokeh"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:  # a library not installed has no version to show
            out[dist] = "not installed"
    return out


def bokehjs_inline() -> str:
    """BokehJS (the core bundle only: plots need no widgets, tables, GL or MathJax) as one
    ``<script>`` element, read from Bokeh's installed static files."""
    code = (Path(bokehjs_path()) / "js" / "bokeh.min.js").read_text(encoding="utf-8")
    return f"<script type=\"text/javascript\">\n{code}\n</script>"


def _table(rows: Rows, header: tuple[str, str] | None = None) -> str:
    head = ("<thead><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header)
            + "</tr></thead>") if header else ""
    body = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>"
                   for k, v in rows)
    return f"<table class=\"rd\">{head}<tbody>{body}</tbody></table>"


def use_bokeh_backend() -> None:
    """Make Bokeh HoloViews' current backend (the plot functions set Bokeh options), as
    ``hv.extension("bokeh")`` does in the app — here without a notebook or server."""
    if hv.Store.current_backend != "bokeh":
        hv.Store.set_current_backend("bokeh")


def _fixed_size(element: Any) -> Any:
    """The element at the report's fixed size (not responsive)."""
    return element.opts(width=PLOT_WIDTH, height=PLOT_HEIGHT, responsive=False, clone=True,
                        backend="bokeh")


def _check_bokeh_only(models: Sequence[Model]) -> None:
    # A model of an extension (Panel) would need that extension's JS, which the report does not
    # carry; fail here rather than ship a page that logs errors.
    for root in models:
        for m in root.references():
            module = type(m).__view_module__.split(".")[0]
            if module != "bokeh":
                raise ValueError(f"report plots must be plain Bokeh models; {type(m).__name__} "
                                 f"comes from {module!r}")


def build_report(*, title: str, inputs: Mapping[str, Rows], verdict: str, verdict_rows: Rows,
                 plots: Mapping[str, Any], fingerprint: str = "",
                 notes: Sequence[str] = (), generated: _dt.datetime | None = None) -> str:
    """The report as HTML text.

    inputs : section title → rows of (input, value with unit), e.g. {"Site": [("preset",
        "ledsgaard"), …], "Track": …}.
    verdict : the headline sentence; verdict_rows : its numbers (name, value with unit).
    plots : plot title → HoloViews element (each rendered at a fixed size).
    fingerprint : the inputs' short fingerprint (ties the report to a dashboard state).
    """
    if not plots:
        raise ValueError("a report needs at least one plot")
    use_bokeh_backend()
    figs = [hv.render(_fixed_size(el), backend="bokeh") for el in plots.values()]
    _check_bokeh_only(figs)
    script, divs = components(figs)
    when = (generated or _dt.datetime.now(_dt.UTC)).strftime("%Y-%m-%d %H:%M UTC")
    versions = software_versions()
    parts = [f"<h1>{html.escape(title)}</h1>",
             f"<div>Generated {html.escape(when)} by rail_dyn {html.escape(versions['rail_dyn'])}"
             + (f" — inputs fingerprint <code class=\"rd-fingerprint\">{html.escape(fingerprint)}"
                "</code>" if fingerprint else "") + "</div>",
             "<h2>Verdict</h2>", f"<div class=\"rd-verdict\">{html.escape(verdict)}</div>",
             _table(verdict_rows), "<h2>Inputs</h2>"]
    for section, rows in inputs.items():
        parts += [f"<h3>{html.escape(section)}</h3>", _table(rows)]
    parts.append("<h2>Plots</h2><div class=\"rd-plots\">")
    for name, div in zip(plots, divs, strict=True):
        parts.append(f"<figure class=\"rd-plot\" data-plot=\"{html.escape(name)}\">{div}"
                     f"<figcaption>{html.escape(name)}</figcaption></figure>")
    parts.append("</div>")
    for note in notes:
        parts.append(f"<p>{html.escape(note)}</p>")
    parts += ["<h2>Software</h2>", _table(list(versions.items()), ("package", "version")),
              "<div class=\"rd-foot\">Self-contained file: opens offline, no network requests."
              "</div>"]
    # data: favicon: the browser would otherwise ask for /favicon.ico.
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(title)}</title>\n<link rel=\"icon\" href=\"data:,\">\n"
            f"<style>{STYLE}</style>\n{bokehjs_inline()}\n{script}\n</head>\n<body>\n"
            + "\n".join(parts) + "\n</body>\n</html>\n")


# ---------------------------------------------------------------------------------------------
def _g(v: float, unit: str = "", digits: int = 4) -> str:
    """A number rounded to ``digits`` significant digits with its unit (no '23.1633…')."""
    text = f"{v:.{digits}g}" if math.isfinite(v) else "–"
    return f"{text} {unit}".rstrip()


def input_rows(inputs: Any) -> dict[str, Rows]:
    """Readable rows of an input snapshot (``store.Inputs``: soil, track, train, speed m/s,
    method, f_max Hz, coupling), rounded, with units; the half-space's thickness reads
    "half-space", never NaN."""
    soil = inputs.soil
    out: dict[str, Rows] = {}
    layers = getattr(soil, "layers", None)
    if layers is None:
        out["Site"] = [("ground model", "Winkler bed (independent springs)"),
                       ("k", _g(pa_to_mpa(soil.k), "MN/m²"))]
    else:
        rows = [("site", getattr(soil, "name", "") or "custom"),
                ("damping", str(getattr(soil, "damping", "")))]
        for i, lay in enumerate(layers, start=1):
            h = "half-space" if lay.thickness is None else _g(lay.thickness, "m")
            rows.append((f"layer {i}", f"h {h}; c_S {_g(lay.cs, 'm/s')}; c_P "
                                       f"{_g(lay.cp, 'm/s')}; ρ {_g(lay.rho, 'kg/m³')}; "
                                       f"η {_g(lay.eta)}"))
        out["Site"] = rows
    track = inputs.track
    rows = [("model", type(track).__name__)]
    if dataclasses.is_dataclass(track):
        for f in dataclasses.fields(track):
            v = getattr(track, f.name)
            if isinstance(v, int | float) and not isinstance(v, bool):
                rows.append((f.name, _g(float(v))))
    out["Track (SI units)"] = rows
    train = inputs.train
    loads = np.asarray(train.loads, float)
    out["Train"] = [("axles", str(loads.size)),
                    ("length", _g(float(np.ptp(np.asarray(train.positions, float))), "m")),
                    ("total load", _g(float(n_to_kn(loads.sum())), "kN"))]
    out["Speed and solver"] = [("line speed", _g(float(ms_to_kmh(inputs.speed)), "km/h", 5)),
                               ("solver", str(inputs.method)),
                               ("f_max", _g(float(inputs.f_max), "Hz")),
                               ("coupling", str(inputs.coupling))]
    return out


def verdict_text(case: Any, margin: float) -> tuple[str, Rows]:
    """The verdict sentence and its numbers for a ``store.CaseResult`` and a design margin
    (fraction of the critical speed)."""
    res = case.shown
    rows: list[tuple[str, str]] = [
        ("peak up", _g(float(m_to_mm(res.peak_up)), "mm", 3)),
        ("peak down", _g(float(m_to_mm(res.peak_down)), "mm", 3)),
        ("peak-to-peak", _g(float(m_to_mm(res.peak_to_peak)), "mm", 3)),
        ("DAF at the line speed", _g(float(case.daf), "", 3))]
    v = case.verdict
    if v is None:
        return ("No critical speed found for these inputs (no resonance in the speed range).",
                rows)
    kmh = float(ms_to_kmh(v.critical_speed))
    word = "respects" if v.respects(margin) else "exceeds"
    sentence = (f"Critical speed of this site: {kmh:.0f} km/h (DAF {v.critical_daf:.2f}, "
                f"maximum of the refined speed sweep). Line speed "
                f"{float(ms_to_kmh(v.line_speed)):.0f} km/h = {v.ratio:.2f} × critical speed; "
                f"with the design margin {margin:.2f} × v_cr the highest line speed is "
                f"{float(ms_to_kmh(v.allowed_speed(margin))):.0f} km/h: this line speed "
                f"{word} it.")
    rows = [("critical speed (governing)", f"{kmh:.0f} km/h")] + [
        (f"estimate: {name}", f"{float(ms_to_kmh(val)):.0f} km/h" if math.isfinite(val)
         else "–") for name, val in v.estimates.items()] + [
        ("line speed / critical speed", f"{v.ratio:.2f}"),
        ("design margin", f"{margin:.2f} × v_cr"),
        ("highest line speed within the margin",
         f"{float(ms_to_kmh(v.allowed_speed(margin))):.0f} km/h")] + rows
    return sentence, rows


def case_plots(case: Any) -> dict[str, Any]:
    """Every plot of the dashboard for one ``store.CaseResult``: deflection, history, spectrum,
    DAF and peaks versus speed, dispersion diagram (layered ground), c_S versus depth."""
    res = case.shown
    sweep = case.sweep
    speed = float(case.inputs.speed)
    soil = case.inputs.soil
    ledsgaard = getattr(soil, "name", "") in ("ledsgaard", "ledsgaard_thesis_table1")
    out: dict[str, Any] = {
        "Deflection": plots.snapshot_from_result(res),
        "History": plots.history_from_result(res),
        "Spectrum": plots.spectrum_from_result(res, f_max=float(case.inputs.f_max)),
        "DAF versus speed": plots.daf_vs_speed(sweep["speed"], sweep["daf"],
                                               current_speed=speed),
        "Peaks versus speed": plots.peaks_vs_speed(sweep["speed"], sweep["peak_up"],
                                                   sweep["peak_down"], current_speed=speed,
                                                   ledsgaard=ledsgaard)}
    d = case.dispersion
    if d is not None:
        out["Dispersion diagram"] = plots.dispersion_diagram(d.k, d.f, d.magnitude,
                                                             speed=speed, modes=d.modes,
                                                             wave_speeds=d.guides)
    if getattr(soil, "layers", None):
        out["c_S versus depth"] = plots.cs_versus_depth(soil)
    return out


def case_report(case: Any, *, margin: float, title: str = "rail_dyn case report") -> str:
    """:func:`build_report` of one ``store.CaseResult`` (inputs, verdict, every plot)."""
    use_bokeh_backend()
    sentence, rows = verdict_text(case, margin)
    return build_report(title=title, inputs=input_rows(case.inputs), verdict=sentence,
                        verdict_rows=rows, plots=case_plots(case),
                        fingerprint=getattr(case, "fingerprint", ""),
                        notes=tuple(getattr(case, "notes", ())))


__all__ = ["PLOT_HEIGHT", "PLOT_WIDTH", "bokehjs_inline", "build_report", "case_plots",
           "case_report", "input_rows", "software_versions", "verdict_text"]
