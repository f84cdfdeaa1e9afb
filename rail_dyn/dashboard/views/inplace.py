"""Data-only updates of drawn HoloViews plots: new arrays into their Bokeh ColumnDataSources.

A speed change gives the snapshot, history and spectrum new numbers but the same structure
(same elements, labels, dimensions, styles). HoloViews' update of a drawn plot re-resolves
options, styles, legends, hooks and ranges of every subplot (50–80 ms of server CPU for the
three panes, and property changes the page re-applies). Here only what a new frame of the same
structure changes is set: each fed subplot's ColumnDataSource ``data`` (the element's
dimension values under the source's own column names), the framewise axis ranges and the
title. No new Bokeh model, so no model-graph walk (see
:func:`~rail_dyn.dashboard.views.base.graph_freeze`).

**Ranges.** HoloViews sets a framewise range to the data extent padded by a fraction of its
span on either side (the plot's ``padding``). That fraction is read back from the drawn plot
(its range against the extent of the data it draws now) and applied to the new extent, so the
result is HoloViews' own range; a drawn range that is not of that form (a hard or soft range,
an empty or flat extent) makes :func:`plan_update` decline, and the caller sends the frame
through the normal HoloViews path. A frame with a hard range of its own (its ``xlim`` /
``ylim`` plot option, e.g. the spectrum's round amplitude axis) gets that range, as HoloViews
sets it, if the drawn range is the drawn frame's. A curve that empties or fills is drawn in
place only where the legend follows the data (:func:`follows_empty_data`).
tests/dashboard/test_inplace.py compares the two paths.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import holoviews as hv
import numpy as np
from bokeh.models import Span
from holoviews.core.util import dimension_sanitizer

from ...plots import hide_empty_legend_items

RANGE_RTOL = 1e-6
"""Relative agreement (of the span) required between a drawn range and its padded extent."""


def leaves(element: Any) -> list:
    """The elements of an overlay (or the element itself), in order."""
    return list(element.values()) if isinstance(element, hv.Overlay) else [element]


def leaf_plots(plot: Any) -> list:
    """The element subplots of a drawn (overlay) plot, in order, or the plot itself."""
    subs = getattr(plot, "subplots", None)
    return [s for s in subs.values() if s is not None] if subs else [plot]


def drawn_plots(pane: Any) -> list:
    """Every distinct HoloViews plot of a Panel HoloViews pane (one per rendered copy)."""
    out, seen = [], set()
    for plot, _ in list(pane._plots.values()):
        if id(plot) not in seen:
            seen.add(id(plot))
            out.append(plot)
    return out


def _signature(el: Any) -> tuple:
    return (type(el), el.group, el.label, tuple(d.name for d in el.dimensions()))


def title_of(element: Any) -> str | None:
    """The ``title`` plot option of ``element`` (None when not set)."""
    return hv.Store.lookup_options("bokeh", element, "plot").kwargs.get("title")


def source_columns(el: Any, source: Any) -> dict | None:
    """The source's columns filled from ``el`` (None if a column is not one of its dims)."""
    dims = {dimension_sanitizer(d.name): d for d in el.dimensions()}
    data = {}
    for col in source.data:
        dim = dims.get(col)
        if dim is None:
            return None
        data[col] = el.dimension_values(dim)
    return data


def _extent(arrays: list[np.ndarray]) -> tuple[float, float]:
    vals = [a[np.isfinite(a)] for a in (np.asarray(x, float) for x in arrays) if a.size]
    vals = [v for v in vals if v.size]
    if not vals:
        return (math.nan, math.nan)
    return (min(float(v.min()) for v in vals), max(float(v.max()) for v in vals))


def _axis_columns(sub: Any) -> tuple[str, str] | None:
    el = sub.current_frame
    if el is None or len(el.kdims) < 1 or len(el.vdims) < 1:
        return None
    return dimension_sanitizer(el.kdims[0].name), dimension_sanitizer(el.vdims[0].name)


def _new_range(rng: Any, old: tuple[float, float], new: tuple[float, float]
               ) -> tuple[float, float] | None:
    """``new`` padded as the drawn ``rng`` pads ``old`` (None: ``rng`` is not of that form)."""
    try:
        r0, r1 = float(rng.start), float(rng.end)
    except (AttributeError, TypeError, ValueError):
        return None
    (d0, d1), (n0, n1) = old, new
    span, nspan = d1 - d0, n1 - n0
    if not all(math.isfinite(v) for v in (r0, r1, d0, d1, n0, n1)) or span <= 0 or nspan <= 0:
        return None
    pad = ((r1 - r0) / span - 1.0) / 2.0
    if pad < -RANGE_RTOL or abs(r0 - (d0 - pad * span)) > RANGE_RTOL * (r1 - r0):
        return None  # not the padded data extent (a hard or soft range): HoloViews decides
    pad = max(pad, 0.0)
    return (n0 - pad * nspan, n1 + pad * nspan)


_MIXED = object()
"""An overlay with a hard range on one of its layers: HoloViews combines them; not mapped."""


def hard_limits(element: Any, key: str) -> Any:
    """The element's hard range ``key`` ('xlim' / 'ylim' plot option: a (low, high) tuple), None
    when it has none (or ``(nan, nan)``, HoloViews' default), :data:`_MIXED` when only one end
    is set or a layer of an overlay has one."""
    def option(el: Any) -> Any:
        value = hv.Store.lookup_options("bokeh", el, "plot").kwargs.get(key)
        try:
            finite = [math.isfinite(float(v)) for v in value]
        except TypeError:  # None, or not a pair of numbers
            return value
        if not any(finite):
            return None  # (nan, nan): HoloViews' own range, as without the option
        return tuple(value) if all(finite) else _MIXED

    if isinstance(element, hv.Overlay) and any(option(e) is not None for e in element.values()):
        return _MIXED
    return option(element)


def _fixed_range(rng: Any, old: Any, new: Any) -> tuple[float, float] | None:
    """``new`` (a hard range) if the drawn ``rng`` is the hard range ``old``, else None."""
    try:
        r0, r1 = float(rng.start), float(rng.end)
        (o0, o1), (n0, n1) = (float(v) for v in old), (float(v) for v in new)
    except (AttributeError, TypeError, ValueError):
        return None  # (None, _MIXED, a partial range: HoloViews decides)
    if not all(math.isfinite(v) for v in (r0, r1, o0, o1, n0, n1)) or n1 <= n0:
        return None
    tol = RANGE_RTOL * max(abs(r1 - r0), abs(o1 - o0))
    if abs(r0 - o0) > tol or abs(r1 - o1) > tol:
        return None
    return (n0, n1)


def _is_nan(value: Any) -> bool:
    return isinstance(value, float) and math.isnan(value)


def with_layer_data(element: Any, layers: list[tuple]) -> Any | None:
    """``element`` (an overlay, or one element) with new data, layer by layer: each leaf cloned
    with its entry of ``layers`` (a tuple of its dimensions' arrays; a ``VLine``: a 1-tuple of
    its x), the overlay around them cloned. None when the counts differ.

    A clone keeps the leaf's identity for HoloViews' options (``Element.clone`` keeps its
    ``id``), so the result has the drawn element's options, type, group, label and dimensions
    and only the new numbers: what a plot function returns for new data whose options do not
    depend on the data (``plots.daf_vs_speed`` / ``peaks_vs_speed`` with their ``*_data``
    functions; tests/dashboard/test_layer_data.py checks the equality). ~0.7 ms per leaf,
    against ~3 ms for a new element with its options."""
    old = leaves(element)
    if len(old) != len(layers):
        return None
    new = [leaf.clone(float(data[0])) if isinstance(leaf, hv.VLine) else leaf.clone(data)
           for leaf, data in zip(old, layers, strict=True)]
    return element.clone(new) if isinstance(element, hv.Overlay) else new[0]


def plan_update(plot: Any, element: Any, stream: Any, old_element: Any
                ) -> Callable[[], None] | None:
    """How to show ``element`` in the drawn ``plot`` by setting data only, or None.

    ``stream``: the stream whose DynamicMap returned the drawn ``old_element`` (its subplots are
    the ones to update; others, such as a pinned overlay, keep their data). None when the new
    frame's structure differs from the drawn one, a column or range cannot be mapped, or the
    title would have to change on a plot whose title is not the element's: then the caller
    updates through HoloViews. The returned function applies the update."""
    new_leaves, old_leaves = leaves(element), leaves(old_element)
    if [_signature(e) for e in new_leaves] != [_signature(e) for e in old_leaves]:
        return None
    subs = leaf_plots(plot)
    fed = [s for s in subs if stream in getattr(s, "streams", ())]
    if len(fed) != len(new_leaves):
        return None
    updates = []
    marks = []  # vertical lines: no source, one number (a Bokeh Span's location)
    for sub in fed:
        frame = sub.current_frame
        match = [e for e in new_leaves if frame is not None and _signature(e) == _signature(frame)]
        if len(match) != 1:
            return None
        if isinstance(frame, hv.VLine):
            span = sub.handles.get("glyph")
            if not isinstance(span, Span):
                return None
            marks.append((sub, match[0], span))
            continue
        source = sub.handles.get("source")
        if source is None:
            return None
        data = source_columns(match[0], source)
        if data is None:
            return None
        if (any((len(v) == 0) != (len(source.data[c]) == 0) for c, v in data.items())
                and not follows_empty_data(element)):
            return None  # an empty curve filled (or emptied): its legend entry changes
        updates.append((sub, match[0], source, data))
    # framewise ranges: the extent over every subplot's x and y columns, before and after
    # (a vertical line adds its x)
    xy_old: tuple[list, list] = ([], [])
    xy_new: tuple[list, list] = ([], [])
    new_data = {id(sub): data for sub, _, _, data in updates}
    new_mark = {id(sub): el for sub, el, _ in marks}
    for sub in subs:
        if isinstance(sub.current_frame, hv.VLine):
            xy_old[0].append(np.atleast_1d(float(sub.current_frame.data)))
            xy_new[0].append(np.atleast_1d(float(new_mark.get(id(sub),
                                                              sub.current_frame).data)))
            continue
        cols = _axis_columns(sub)
        source = sub.handles.get("source")
        if cols is None or source is None:
            return None
        for axis, col in enumerate(cols):
            if col not in source.data:
                return None
            xy_old[axis].append(source.data[col])
            xy_new[axis].append(new_data.get(id(sub), source.data)[col])
    ranges = []
    for axis, (name, key) in enumerate((("x_range", "xlim"), ("y_range", "ylim"))):
        rng = plot.handles.get(name)
        lim_old, lim_new = hard_limits(old_element, key), hard_limits(element, key)
        if lim_old is None and lim_new is None:
            bounds = _new_range(rng, _extent(xy_old[axis]), _extent(xy_new[axis]))
        else:
            bounds = _fixed_range(rng, lim_old, lim_new)
        if bounds is None:
            return None
        ranges.append((rng, bounds))
    title_old, title_new = title_of(old_element), title_of(element)
    fig = plot.handles.get("plot")
    # the figure's title follows the element's title option only where it shows it (a
    # composed overlay, such as the pinned-case one, shows its own): set it only then
    set_title = (title_new != title_old and title_new is not None and fig is not None
                 and fig.title is not None and fig.title.text == title_old)

    def apply() -> None:
        for sub, el, source, data in updates:
            source.data = data
            sub.current_frame = el
        for sub, el, span in marks:
            at = float(el.data)  # (as HoloViews sets it, NaN included)
            if not (_is_nan(at) and _is_nan(span.location)):
                span.location = at  # (NaN to NaN: Bokeh sees NaN != NaN and re-sends it)
            sub.current_frame = el
        for rng, (lo, hi) in ranges:
            rng.update(start=lo, end=hi)
        if set_title:
            fig.title.text = title_new
        if fig is not None and follows_empty_data(element):
            # as HoloViews' update_frame runs the hook: the legend lists what is drawn now
            hide_empty_legend_items(plot, element)

    return apply


def follows_empty_data(element: Any) -> bool:
    """True when ``element``'s legend entries follow its curves' emptiness (its plot hooks
    include :func:`rail_dyn.plots.hide_empty_legend_items`): a curve that empties or fills is
    then drawn in place, with the hook run again as HoloViews runs it at every frame (the
    Ledsgaard measurements, emptied by the first edit away from the preset)."""
    hooks = hv.Store.lookup_options("bokeh", element, "plot").kwargs.get("hooks") or ()
    return hide_empty_legend_items in hooks


__all__ = ["drawn_plots", "follows_empty_data", "hard_limits", "leaf_plots", "leaves",
           "plan_update", "source_columns", "title_of", "with_layer_data"]
