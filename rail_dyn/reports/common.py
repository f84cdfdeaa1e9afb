"""Figure builders and small measurements shared by the reproduction reports.

Figures are HoloViews elements in display units (mm, km/h) built on :mod:`rail_dyn.plots`
dimensions; measurements are computed from the results at run time, never hard-coded.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import plots
from ..units import m_to_mm, ms_to_kmh

if TYPE_CHECKING:
    import holoviews as hv

    from ..results import Result

__all__ = ["profile_overlay", "history_overlay", "spectrum_overlay", "curves", "onset",
           "verdict", "mm", "kmh"]

V_RATIO = None  # created lazily (needs holoviews)


def _hv() -> Any:
    from .render import holoviews

    return holoviews()


def mm(v: float) -> str:
    """A displacement (m) as a signed mm string."""
    return f"{m_to_mm(v):+.2f} mm"


def kmh(v: float) -> str:
    """A speed (m/s) as km/h."""
    return f"{ms_to_kmh(v):.0f} km/h"


def _window(res: Result, ahead: float = 60.0,
            behind: float = 150.0) -> tuple[np.ndarray, np.ndarray]:
    """Moving-frame profile of ``res`` cropped to [−(train length + behind), ahead] m."""
    x, u = np.asarray(res.profile_x), np.asarray(res.profile)
    keep = (x >= -(res.train.length + behind)) & (x <= ahead)
    return x[keep], u[keep]


def profile_overlay(results: Mapping[str, Result], title: str, *, ahead: float = 60.0,
                    behind: float = 150.0) -> hv.Overlay:
    """Deflection along the track in the train's frame (x′ = 0: leading axle), one curve per
    result (label → Result), axles marked; mm, upward positive."""
    hv = _hv()
    items = []
    first = None
    for label, res in results.items():
        x, u = _window(res, ahead, behind)
        items.append(hv.Curve((x, m_to_mm(u)), plots.X_PRIME, plots.U_SNAP, label=label))
        first = first or res
    if first is not None:
        ax = -np.asarray(first.train.positions, float)
        items.append(hv.Scatter((ax, np.zeros_like(ax)), plots.X_PRIME, plots.U_SNAP,
                                label="axles"))  # drawn black by the renderers
    return hv.Overlay(items, label=title)


def history_overlay(results: Mapping[str, Result], title: str, *, ahead: float = 60.0,
                    behind: float = 150.0) -> hv.Overlay:
    """Displacement history at a fixed point, t = 0 when the leading axle passes (mm)."""
    hv = _hv()
    items = []
    for label, res in results.items():
        x, u = _window(res, ahead, behind)
        t = -x / res.speed
        order = np.argsort(t)
        items.append(hv.Curve((t[order], m_to_mm(u[order])), plots.T, plots.U_HIST, label=label))
    return hv.Overlay(items, label=title)


def spectrum_overlay(results: Mapping[str, Result], title: str,
                     f_max: float = 30.0) -> hv.Overlay:
    """Amplitude spectra |ũ(f)| of the histories (mm·s), up to ``f_max`` Hz."""
    hv = _hv()
    items = []
    for label, res in results.items():
        f, a = res.spectrum()
        keep = f <= f_max
        fs, as_ = plots.decimate(f[keep], a[keep])
        items.append(hv.Curve((fs, m_to_mm(as_)), plots.F, plots.AMP, label=label))
    return hv.Overlay(items, label=title)


def curves(groups: Mapping[str, tuple[Sequence[float], Sequence[float]]], xdim: hv.Dimension,
           ydim: hv.Dimension, title: str, *, points: bool = True) -> hv.Overlay:
    """Overlay of labelled curves (x, y) already in display units."""
    hv = _hv()
    items = []
    for label, (x, y) in groups.items():
        items.append(hv.Curve((np.asarray(x, float), np.asarray(y, float)), xdim, ydim,
                              label=str(label)))
        if points:
            items.append(hv.Scatter((np.asarray(x, float), np.asarray(y, float)), xdim, ydim,
                                    label=str(label)))
    return hv.Overlay(items, label=title)


def onset(ratio: Sequence[float], daf: Sequence[float], level: float = 1.3) -> float:
    """First speed (same unit as ``ratio``) at which the DAF reaches ``level`` (linear
    interpolation between the sweep points); NaN if it never does."""
    r, d = np.asarray(ratio, float), np.asarray(daf, float)
    order = np.argsort(r)
    r, d = r[order], d[order]
    above = np.nonzero(d >= level)[0]
    if above.size == 0:
        return math.nan
    i = int(above[0])
    if i == 0:
        return float(r[0])
    return float(r[i - 1] + (level - d[i - 1]) * (r[i] - r[i - 1]) / (d[i] - d[i - 1]))


def verdict(ok: bool) -> str:
    """Plain-language comparison outcome."""
    return "consistent with the thesis" if ok else "DIFFERS from the thesis"


def dim(name: str, label: str, unit: str | None = None) -> hv.Dimension:
    """A HoloViews dimension (name, axis label, display unit)."""
    hv = _hv()
    return hv.Dimension(name, label=label, unit=unit)
