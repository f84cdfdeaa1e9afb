"""HoloViews plots of the ground-vibration results: pure functions results → elements.

Imported only when a plot is wanted (``rail_dyn.ground`` itself imports no plotting library).
Display units at this edge: displacement mm, velocity mm/s, acceleration m/s², speed km/h;
every quantity has its own ``hv.Dimension`` name so Panel never links unrelated axes. Each
function returns the same element structure whatever its input (empty elements instead of
missing ones), so it can feed an ``hv.DynamicMap``/``pn.pane.HoloViews`` that updates in place.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import holoviews as hv
import numpy as np
import pandas as pd

from ..units import ms_to_kmh
from .field import GroundResponse, ReceiverHistory, mach_angles
from .figures import mirrored

X_TRAIN = hv.Dimension("x_ground", label="x in the train frame (leading axle at 0)", unit="m")
Y_LAT = hv.Dimension("y_ground", label="Lateral distance y", unit="m")
T_REC = hv.Dimension("t_receiver", label="Time (leading axle at 0)", unit="s")
DIST = hv.Dimension("distance", label="Distance from the centre line", unit="m")
V_PEAK = hv.Dimension("ppv", label="Vertical velocity", unit="mm/s")
BAND = hv.Dimension("band", label="One-third-octave band", unit="Hz")
LEVEL = hv.Dimension("level", label="Band level L_v re 1 nm/s", unit="dB")

DISPLAY = {"displacement": (1e3, "mm", "Vertical displacement (up +)"),
           "velocity": (1e3, "mm/s", "Vertical velocity (up +)"),
           "acceleration": (1.0, "m/s²", "Vertical acceleration (up +)")}
MACH_COLORS = {"R": "#2ca02c", "S": "#ff7f0e", "P": "#9467bd"}
FIELD_CMAP = "RdBu_r"
LEGEND_SPACING = 12
"""px between legend entries in a row (Bokeh's 3 px ran the axles' marker into the next line)."""
LEGEND_BELOW = dict(legend_position="bottom", legend_opts={"spacing": LEGEND_SPACING, "margin": 0})
"""Legends below the frame, entries in a row (HoloViews lays a "bottom" legend out
horizontally): inside the frame they covered the field's wave train, the receivers' velocity
coda and the PPV curves (issue 9); on the right they would narrow the half-width receiver plots
by a legend's width and sit beside the field's colour bar. No margin: with Bokeh's default the
legend sat nearer the plot below than its own axis label."""
RECEIVER_LEGEND_COLUMNS = 5
"""Receiver entries per legend row: the default five distances fit one row of a half-width
plot (about 400 px); more distances wrap to further rows instead of being cut off."""


def value_dimension(quantity: str, name: str = "ground") -> hv.Dimension:
    """The value dimension of a ground quantity in display units."""
    _, unit, label = DISPLAY[quantity]
    return hv.Dimension(f"{name}_{quantity}", label=label, unit=unit)


def _uniform(a: np.ndarray) -> bool:
    d = np.diff(a)
    return a.size > 1 and bool(np.allclose(d, d[0], rtol=1e-6, atol=0.0))


def colorbar_title(plot: object, element: hv.Element) -> None:
    """Bokeh hook: the colour bar's title is the element's value dimension. HoloViews titles a
    colour bar once, when the plot is made: a live plot's later frames (another quantity, e.g.
    velocity after displacement) kept the first title."""
    bar = plot.handles.get("colorbar")
    if bar is not None:
        bar.title = element.vdims[0].pprint_label


def field_image(response: GroundResponse, soil: object | None = None) -> hv.Overlay:
    """The surface field in the train frame, mirrored to −y … y: an ``hv.Image`` (``QuadMesh``
    for a non-uniform grid) with a diverging colour map whose limits are symmetric about 0,
    the axles (markers at y = 0) and — given the ``soil`` — the Mach lines from the leading
    axle at θ = arcsin(c/v) for the soil's slowest R, S, P speeds below the train speed
    (:func:`rail_dyn.ground.field.mach_angles`)."""
    factor, _, _ = DISPLAY[response.quantity]
    y, vals = mirrored(response)
    z = np.asarray(vals * factor, dtype=np.float32)
    vd = value_dimension(response.quantity)
    scale = float(np.abs(z).max()) or 1.0
    x = np.asarray(response.x, dtype=float)
    if _uniform(x) and _uniform(y):
        dx, dy = (x[1] - x[0]) / 2, (y[1] - y[0]) / 2
        img = hv.Image(z[::-1], kdims=[X_TRAIN, Y_LAT], vdims=[vd],
                       bounds=(x[0] - dx, y[0] - dy, x[-1] + dx, y[-1] + dy))
    else:
        img = hv.QuadMesh((x, y, z), kdims=[X_TRAIN, Y_LAT], vdims=[vd])
    img = img.opts(cmap=FIELD_CMAP, clim=(-scale, scale), colorbar=True, tools=["hover"],
                   hooks=[colorbar_title])
    axles = -np.asarray(response.train.positions, dtype=float)
    marks = hv.Scatter((axles, np.zeros_like(axles)), X_TRAIN, Y_LAT, label="axles").opts(
        color="black", marker="triangle", size=6)
    y_max = float(np.abs(y).max()) or 1.0
    lines = []
    for label, c, theta in (mach_angles(soil, response.speed) if soil is not None else []):
        xe = -y_max / math.tan(theta)
        # a Curve drawn in the given point order (not a function of x), not an hv.Path:
        # HoloViews gives paths no legend entry, and the legend names each line's angle
        lines.append(hv.Curve(([xe, 0.0, xe], [-y_max, 0.0, y_max]), X_TRAIN, Y_LAT,
                              label=f"{label}: arcsin({c:.0f}/v) = {math.degrees(theta):.1f}°")
                     .opts(color=MACH_COLORS[label], line_dash="dashed", line_width=1.5))
    title = (f"Ground surface, {response.quantity} at {ms_to_kmh(response.speed):.0f} km/h "
             f"(train moving →)")
    return hv.Overlay([img, marks, *lines]).opts(title=title, **LEGEND_BELOW)


def receiver_histories(histories: Sequence[ReceiverHistory]) -> hv.Overlay:
    """Time histories at fixed receivers, one curve per distance (display units)."""
    curves = []
    quantity = histories[0].quantity if histories else "velocity"
    factor, _, _ = DISPLAY[quantity]
    vd = value_dimension(quantity, "receiver")
    for h in histories:
        curves.append(hv.Curve((np.asarray(h.t, dtype=np.float32),
                                np.asarray(h.values * factor, dtype=np.float32)), T_REC, vd,
                               label=f"y = {h.y:g} m"))
    if not curves:
        curves = [hv.Curve(([], []), T_REC, vd)]
    # Bokeh's ncols (a Legend property, through HoloViews' legend_opts) wraps the row; HoloViews'
    # own legend_cols would turn the legend vertical and fill it column by column
    legend = dict(LEGEND_BELOW, legend_opts={**LEGEND_BELOW["legend_opts"],
                                             "ncols": RECEIVER_LEGEND_COLUMNS})
    return hv.Overlay(curves).opts(title=f"Receivers: vertical {quantity}", **legend)


def ppv_vs_distance(table: pd.DataFrame) -> hv.Overlay:
    """PPV and the maximum 1 s running RMS (MTVV) versus distance, mm/s, log scale
    (``table`` from :func:`rail_dyn.ground.receivers.receiver_table`)."""
    d = np.asarray(table["y_m"], dtype=float) if len(table) else np.array([])
    ppv = np.asarray(table["ppv_m_s"], dtype=float) * 1e3 if len(table) else np.array([])
    rms = np.asarray(table["mtvv_m_s"], dtype=float) * 1e3 if len(table) else np.array([])
    el = [hv.Curve((d, ppv), DIST, V_PEAK, label="PPV"),
          hv.Scatter((d, ppv), DIST, V_PEAK, label="PPV").opts(size=7),
          hv.Curve((d, rms), DIST, V_PEAK, label="max 1 s running RMS").opts(
              line_dash="dashed"),
          hv.Scatter((d, rms), DIST, V_PEAK, label="max 1 s running RMS").opts(
              marker="square", size=6)]
    return hv.Overlay(el).opts(title="Vibration versus distance", logy=True, **LEGEND_BELOW)


def band_levels(spectra: pd.DataFrame) -> hv.Overlay:
    """One-third-octave band levels (dB re 1 nm/s) per receiver distance, on a log frequency
    axis (``spectra`` from :func:`rail_dyn.ground.receivers.receiver_spectra`)."""
    curves = []
    for y, part in spectra.groupby("y_m", sort=True):
        ok = np.isfinite(part["level_dB"])
        curves.append(hv.Curve((part["centre_hz"][ok], part["level_dB"][ok]), BAND, LEVEL,
                               label=f"y = {y:g} m").opts(interpolation="steps-mid"))
    if not curves:
        curves = [hv.Curve(([], []), BAND, LEVEL)]
    return hv.Overlay(curves).opts(title="One-third-octave band levels of velocity", logx=True,
                                   **LEGEND_BELOW)


__all__ = ["FIELD_CMAP", "LEGEND_BELOW", "RECEIVER_LEGEND_COLUMNS", "band_levels", "field_image",
           "ppv_vs_distance", "receiver_histories", "value_dimension"]
