"""Data-only update of the drawn dispersion diagram (an ``hv.Image`` of |H(k, f)| with the
modal curves and the wave-speed guides): a layer edit gives the map new numbers, not a new
structure.

HoloViews' update of the drawn overlay re-resolves the options, styles, legend and hooks of
every subplot (~0.1 s of the session thread per edit, measured with py-spy on the served app).
Here only what a new frame of the same structure changes is set, as HoloViews sets it:

- the image's ColumnDataSource (``image``, ``x``, ``y``, ``dw``, ``dh``: the element's bounds,
  :meth:`holoviews.plotting.bokeh.raster.RasterPlot.get_data`) and its colour mapper's
  ``low``/``high`` (the element's ``clim``, which the diagram always sets);
- each curve's source columns (its dimensions' values);
- the framewise x/y ranges (``start``, ``end`` and the ``reset_*`` the reset tool returns to):
  the union of the elements' extents, the speed line's included — HoloViews' range for this
  overlay has no padding, which is checked on the drawn plot first;
- each curve's plot hooks are run (the guides' legend texts,
  :func:`~rail_dyn.dashboard.views.live.legend_text`).

Anything else (another set of curves, a title, a source or range not of that form) makes
:func:`plan_map_update` decline and the caller sends the frame through HoloViews.
tests/dashboard/test_edit_path.py compares the page with a fresh render.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import holoviews as hv
import numpy as np
from holoviews.core.util import dimension_sanitizer

from .inplace import leaf_plots, leaves, title_of

RANGE_RTOL = 1e-9
"""Relative agreement (of the span) between a drawn range and the drawn elements' extent."""

IMAGE_COLUMNS = {"image", "x", "y", "dw", "dh"}
"""The source columns of a one-value-dimension ``hv.Image`` (HoloViews' ``RasterPlot``)."""


def _signature(el: Any) -> tuple:
    return (type(el), el.group, el.label, tuple(d.name for d in el.dimensions()))


def _curve_columns(el: hv.Curve, source: Any) -> dict | None:
    dims = {dimension_sanitizer(d.name): d for d in el.dimensions()}
    if set(source.data) != set(dims):
        return None
    return {col: np.asarray(el.dimension_values(dims[col])) for col in source.data}


def _curve_extent(el: Any, data: dict) -> tuple[float, float, float, float]:
    x = np.asarray(data[dimension_sanitizer(el.kdims[0].name)], float)
    y = np.asarray(data[dimension_sanitizer(el.vdims[0].name)], float)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if not x.size or not y.size:
        return (math.nan,) * 4
    return (float(x.min()), float(y.min()), float(x.max()), float(y.max()))


def _union(extents: list[tuple[float, float, float, float]]) -> tuple[float, ...]:
    ok = [e for e in extents if all(math.isfinite(v) for v in e)]
    if not ok:
        return (math.nan,) * 4
    return (min(e[0] for e in ok), min(e[1] for e in ok), max(e[2] for e in ok),
            max(e[3] for e in ok))


def _matches(rng: Any, lo: float, hi: float) -> bool:
    try:
        r0, r1 = float(rng.start), float(rng.end)
    except (AttributeError, TypeError, ValueError):
        return False
    span = hi - lo
    return (all(math.isfinite(v) for v in (r0, r1, lo, hi)) and span > 0
            and abs(r0 - lo) <= RANGE_RTOL * span and abs(r1 - hi) <= RANGE_RTOL * span)


def plan_map_update(plot: Any, element: Any, old_element: Any, speed_stream: Any,
                    line: hv.Curve) -> Callable[[], None] | None:
    """How to show the diagram ``element`` in the drawn overlay ``plot`` (which draws
    ``old_element`` and, fed by ``speed_stream``, the speed line, to be redrawn as ``line``) by
    setting data only; None when that cannot give HoloViews' result (module docstring). The
    returned function applies it; the caller moves the speed line itself."""
    new_leaves, old_leaves = leaves(element), leaves(old_element)
    if [_signature(e) for e in new_leaves] != [_signature(e) for e in old_leaves]:
        return None
    if title_of(element) != title_of(old_element):
        return None
    subs = leaf_plots(plot)
    marks = [s for s in subs if speed_stream in getattr(s, "streams", ())]
    fed = [s for s in subs if s not in marks]
    if len(marks) != 1 or len(fed) != len(new_leaves):
        return None
    updates = []
    old_ext, new_ext = [], []
    for sub in fed:
        frame = sub.current_frame
        match = [e for e in new_leaves if frame is not None and _signature(e) == _signature(frame)]
        source = sub.handles.get("source")
        if len(match) != 1 or source is None:
            return None
        el = match[0]
        if isinstance(el, hv.Image):
            clim = hv.Store.lookup_options("bokeh", el, "plot").kwargs.get("clim")
            mapper = sub.handles.get("color_mapper")
            if (set(source.data) != IMAGE_COLUMNS or mapper is None or clim is None
                    or len(el.vdims) != 1):
                return None
            lo, b, r, t = (float(v) for v in el.bounds.lbrt())
            data = {"image": [el.dimension_values(2, flat=False)], "x": [lo], "y": [b],
                    "dw": [r - lo], "dh": [t - b]}
            old_ext.append(tuple(float(v) for v in frame.bounds.lbrt()))
            new_ext.append((lo, b, r, t))
            updates.append((sub, el, source, data, (mapper, clim)))
        elif isinstance(el, hv.Curve):
            data = _curve_columns(el, source)
            if data is None or any((len(v) == 0) != (len(source.data[c]) == 0)
                                   for c, v in data.items()):
                return None  # an empty curve filled or emptied: its legend entry changes
            old_ext.append(_curve_extent(el, source.data))
            new_ext.append(_curve_extent(el, data))
            updates.append((sub, el, source, data, None))
        else:
            return None
    (mark,) = marks
    mark_source = mark.handles.get("source")
    if mark_source is None or not isinstance(mark.current_frame, hv.Curve):
        return None
    old_ext.append(_curve_extent(mark.current_frame, mark_source.data))
    new_ext.append(_curve_extent(line, {c: line.dimension_values(c) for c in
                                        (line.kdims[0].name, line.vdims[0].name)}))
    ol, ob, orr, ot = _union(old_ext)
    nl, nb, nr, nt = _union(new_ext)
    x_range, y_range = plot.handles.get("x_range"), plot.handles.get("y_range")
    if not (_matches(x_range, ol, orr) and _matches(y_range, ob, ot)):
        return None  # not the unpadded extent (a padded, hard or soft range): HoloViews
    if not all(math.isfinite(v) for v in (nl, nb, nr, nt)) or nr <= nl or nt <= nb:
        return None

    def apply() -> None:
        for sub, el, source, data, mapper in updates:
            source.data = data
            if mapper is not None:
                cm, (low, high) = mapper
                cm.update(low=low, high=high)
            sub.current_frame = el
        for rng, (lo, hi) in ((x_range, (nl, nr)), (y_range, (nb, nt))):
            rng.update(start=lo, end=hi, reset_start=lo, reset_end=hi)
        for sub, el, *_ in updates:  # as HoloViews runs them after each update of the plot
            for hook in hv.Store.lookup_options("bokeh", el, "plot").kwargs.get("hooks", []):
                hook(sub, el)

    return apply


__all__ = ["plan_map_update"]
