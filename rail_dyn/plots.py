"""Pure functions from results to HoloViews elements (DESIGN §6).

Every function takes arrays in SI units (m, s, Hz, rad/m, m/s) and converts to display units at
this edge only: displacement in mm, speed in km/h. Each quantity has its own ``hv.Dimension``
name (distance along the track ``x``, moving-frame distance ``x_prime``, time ``t``, frequency
``f``, wavenumber ``k``, speed ``v``), so Panel never links unrelated axes.

Each function returns the same element structure whatever its input (empty elements instead of
missing ones), so it can be the callback of an ``hv.DynamicMap`` that updates in place.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

import holoviews as hv
import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .units import m_to_mm, ms_to_kmh

# ---------------------------------------------------------------------------------------------
# Dimensions (name, label, unit). Display units: mm for displacement, km/h for speed.
X = hv.Dimension("x", label="Distance along track", unit="m")
X_PRIME = hv.Dimension("x_prime", label="Distance from the leading axle", unit="m")
T = hv.Dimension("t", label="Time", unit="s")
F = hv.Dimension("f", label="Frequency", unit="Hz")
K = hv.Dimension("k", label="Wavenumber", unit="rad/m")
V = hv.Dimension("v", label="Train speed", unit="km/h")
U = hv.Dimension("u", label="Displacement (up +)", unit="mm")
U_SNAP = hv.Dimension("u_snapshot", label="Displacement (up +)", unit="mm")
U_HIST = hv.Dimension("u_history", label="Displacement (up +)", unit="mm")
U_PEAK = hv.Dimension("u_peak", label="Peak displacement (up +)", unit="mm")
U_MEAS = hv.Dimension("u_measured", label="Measured displacement (up +)", unit="mm")
AMP = hv.Dimension("amplitude", label="Amplitude |ũ(f)|", unit="mm·s")
DAF = hv.Dimension("daf", label="DAF = peak-to-peak / quasi-static", unit="–")
MAG = hv.Dimension("magnitude", label="|response|", unit="m²/N")
DEPTH = hv.Dimension("depth", label="Depth below the surface", unit="m")
CS = hv.Dimension("c_s", label="Shear-wave speed c_S", unit="m/s")

SNAPSHOT_COLOR = "#1f4e79"
UP_COLOR = "#c0392b"
DOWN_COLOR = "#1f77b4"

# Ledsgaard measurements (DATA.md "Measurements to compare with"), speed km/h, mm (up +).
LEDSGAARD_DIGITISED_EXTREMES = ((70.0, -6.4, 0.05), (185.0, -10.9, 6.5))
"""Madshus & Kaynia (2000) digitised traces: (speed km/h, min mm, max mm)."""
LEDSGAARD_THESIS_RANGES = ((70.0, -6.0, 0.0), (200.0, -15.0, 6.0))
"""Thesis (Article I): (speed km/h, lowest mm, highest mm) of the measured track displacement."""
DATA_DIR = Path(__file__).parent / "data"
LEDSGAARD_TRACE_FILES = {70.0: "MadshusKaynia2000_digitised_70kmh.csv",
                         185.0: "MadshusKaynia2000_digitised_185kmh.csv"}


LEGEND = dict(legend_position="right")
"""Legends outside the frame, on the right: they never cover a curve's peak (issue 9)."""
AXLE_MARK = dict(marker="dash", angle=90,  # degrees (HoloViews converts)
                  size=9, line_width=1, color="#8c8c8c", alpha=0.8)
"""Axles as thin grey vertical ticks, drawn beneath the deflection curve
(:func:`_on_underlay_level`).
X2000 axles 2.9 m apart stay separate marks on a 300 m axis; on the Live tab's ~1,300 m
train-frame axis (2–3 m per pixel) the axles of a bogie necessarily share a pixel, and black
ticks on the zero line drawn over the curve merged into a black bar that hid the deflection
under the train (issue 9): grey beneath the curve, they read as the train's extent and the
curve stays visible over them."""


def _mm(u: ArrayLike) -> np.ndarray:
    return m_to_mm(np.asarray(u, dtype=float))


def hide_empty_legend_items(plot: Any, element: Any) -> None:
    """Bokeh hook: hide the legend entries of glyphs with no data (e.g. the Ledsgaard
    measurements on another site), so an overlay keeps one structure for a DynamicMap while its
    legend lists only what is drawn. Runs on every frame update (HoloViews executes hooks in
    ``update_frame`` too)."""
    for legend in plot.state.legend:
        for item in legend.items:
            item.visible = any(len(next(iter(r.data_source.data.values()), ())) > 0
                               for r in item.renderers if hasattr(r, "data_source"))


def titled(overlay: hv.Overlay, title: str) -> hv.Overlay:
    """``overlay`` with ``title`` on itself and on its first layer.

    A live plot composes a returned overlay with other maps (``dm * marker``, the pinned case):
    HoloViews drops the outer overlay's own options when overlays are multiplied, and the
    composed plot then shows its first layer's title. Setting both keeps the title in every
    composition."""
    first = next(iter(overlay.values()))
    first.opts(title=title)
    return overlay.opts(title=title)


NICE_MANTISSAS = (1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)
"""Round upper bounds of an amplitude axis (× 10^k): neighbours at most 33 % apart."""


def nice_ceiling(value: float, margin: float = 0.05) -> float | None:
    """The smallest round number m·10^k (m in :data:`NICE_MANTISSAS`) at or above
    ``value·(1 + margin)``; None for a value that is not finite and positive.

    Why: an amplitude axis that runs from 0 to a round number above the peak keeps its range
    and tick labels while a speed move changes the peak by a few per cent (it steps when the
    peak crosses a round number). The growth is then read against a steady scale, and the
    plot keeps its layout: a framewise range gave new tick labels at every move, and when their
    width changed (the spectrum's "0.05" ↔ "0.1": 43 ↔ 49 px) BokehJS re-measured and re-laid
    out the whole plot, 13–24 ms of the page per move (measured in Chromium)."""
    if not (math.isfinite(value) and value > 0.0):
        return None
    target = value * (1.0 + margin)
    k = math.floor(math.log10(target))
    for exponent in (k - 1, k, k + 1):  # (log10 rounding at a power of ten)
        for m in NICE_MANTISSAS:
            bound = float(f"{m:g}e{exponent}")
            if bound >= target:
                return bound
    return target  # not reached: 10^(k+1) > target


COLUMNS = ["dictionary"]
"""HoloViews storage of the live plots' curves: a dict of their column arrays. HoloViews would
pick pandas for a tuple of arrays (its first datatype), building a DataFrame per element and per
clone: a clone took 1.6 ms, a dictionary-backed one 0.9 ms, and reading a column back 0.25 ms
against 0.16 ms (the dashboard's in-place route clones every curve of the case and sweep plots
and reads their columns at each update)."""


def _f32(a: ArrayLike) -> np.ndarray:
    # Bokeh ships arrays with their dtype: float32 halves the websocket traffic.
    return np.asarray(a, dtype=np.float32)


def decimate(x: ArrayLike, *ys: ArrayLike, max_points: int = 2000) -> tuple[np.ndarray, ...]:
    """Keep every n-th sample so that about ``max_points`` remain (screen resolution), plus the
    samples of each ``y``'s minimum and maximum, so the plotted extremes are exact."""
    x = np.asarray(x)
    step = max(1, int(np.ceil(x.size / max_points)))
    if step == 1:
        return (x, *ys)
    ys = [np.asarray(y) for y in ys]
    keep = [np.arange(0, x.size, step)]
    for y in ys:
        if y.size:
            keep.append([int(np.argmin(y)), int(np.argmax(y))])
    idx = np.unique(np.concatenate(keep))
    return (x[idx], *(y[idx] for y in ys))


# ---------------------------------------------------------------------------------------------
def _tips(*pairs: tuple[str, str, str, str]) -> list[tuple[str, str]]:
    """Hover tooltips with rounded values and units: (label, column, format, unit)."""
    return [(label, f"@{{{col}}}{{{fmt}}} {unit}".rstrip()) for label, col, fmt, unit in pairs]


def deflection_snapshot(x: ArrayLike, u: ArrayLike, axles: ArrayLike | None = None, *,
                        moving_frame: bool = False,
                        title: str = "Track deflection") -> hv.Overlay:
    """Deflection along the track with the axle positions marked.

    x : positions (m) — fixed track coordinate, or the moving-frame coordinate x′ = x − front
        (``moving_frame=True``: leading axle at 0, the train moving towards +x, so the axles
        behind it at x′ < 0).
    u : displacement (m, upward positive).
    axles : axle positions in the same coordinate (m), drawn as thin ticks on the zero line.
    Returns Overlay[Curve, Scatter] (displacement in mm).
    """
    xd = X_PRIME if moving_frame else X
    line, ticks = deflection_snapshot_data(x, u, axles)
    curve = hv.Curve(line, xd, U_SNAP, label="deflection", datatype=COLUMNS).opts(
        color=SNAPSHOT_COLOR, line_width=2,
        hover_tooltips=_tips(("distance", xd.name, "0.0", "m"),
                             ("displacement", U_SNAP.name, "0.00", "mm")))
    marks = hv.Scatter(ticks, xd, U_SNAP, label="axles", datatype=COLUMNS).opts(**AXLE_MARK,
                                                               hooks=[_on_underlay_level])
    return titled((curve * marks).opts(show_legend=False), title)


def deflection_snapshot_data(x: ArrayLike, u: ArrayLike, axles: ArrayLike | None = None
                             ) -> list[tuple]:
    """The data of :func:`deflection_snapshot`, layer by layer: the curve's (x m, u mm) and the
    axle ticks' (x m, 0), float32, the curve decimated to screen resolution.

    Why apart from the elements: a drawn snapshot takes a new speed's numbers from this alone
    (the dashboard clones the drawn elements, ``views.inplace.with_layer_data``); building the
    elements with their options cost ~6 ms of the session thread per slider move."""
    xs, us = decimate(x, u)
    ax = np.asarray([] if axles is None else axles, dtype=float)
    return [(_f32(xs), _f32(_mm(us))), (_f32(ax), np.zeros(ax.size, np.float32))]


def snapshot_from_result(result: Any, t: float = 0.0, *, title: str | None = None
                         ) -> hv.Overlay:
    """:func:`deflection_snapshot` of a :class:`rail_dyn.results.Result` at time ``t`` (s).

    Moving solver: drawn in the train frame x′ (the profile at full resolution, axles at
    x′ = −positions); finite solver: along the model at the stored step nearest to ``t``.
    ``title``: the plot's title (default: "Track deflection", with ``t`` for the finite
    solver); given here rather than by a later ``.opts(title=…)``, which builds the overlay's
    options a second time (~1 ms)."""
    x, u, axles = _snapshot_of(result, t)
    if getattr(result, "is_moving", False):
        return deflection_snapshot(x, u, axles, moving_frame=True,
                                   title=title or "Track deflection")
    return deflection_snapshot(x, u, axles, title=title or f"Track deflection at t = {t:.2f} s")


def snapshot_from_result_data(result: Any, t: float = 0.0) -> list[tuple]:
    """:func:`deflection_snapshot_data` of what :func:`snapshot_from_result` draws."""
    return deflection_snapshot_data(*_snapshot_of(result, t))


def _snapshot_of(result: Any, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, u, axles) of a Result's snapshot: the moving solver's train-frame profile (axles at
    x′ = −positions), or the finite solver's stored step nearest to ``t``."""
    if getattr(result, "is_moving", False):
        return result.profile_x, result.profile, -np.asarray(result.train.positions, float)
    return result.x, result.snapshot(t), result.axle_positions(t)


def history_title(x_obs: float | None = None) -> str:
    """The history plot's title (``x_obs``: the observation point, m)."""
    where = "" if x_obs is None else f" at x = {x_obs:.0f} m"
    return f"History at the observation point{where}"


def history_data(t: ArrayLike, u: ArrayLike) -> list[tuple]:
    """The data of :func:`history`: its curve's (t s, u mm), float32, decimated to screen
    resolution (apart from the element for the dashboard's in-place update, as
    :func:`deflection_snapshot_data`)."""
    ts, us = decimate(t, u)
    return [(_f32(ts), _f32(_mm(us)))]


def history(t: ArrayLike, u: ArrayLike, *, x_obs: float | None = None) -> hv.Curve:
    """Displacement history u(t) at the observation point (t in s, u in m → mm)."""
    (line,) = history_data(t, u)
    return hv.Curve(line, T, U_HIST, datatype=COLUMNS).opts(
        title=history_title(x_obs), color=SNAPSHOT_COLOR, line_width=2,
        hover_tooltips=_tips(("time", T.name, "0.000", "s"),
                             ("displacement", U_HIST.name, "0.00", "mm")))


def history_from_result(result: Any) -> hv.Curve:
    """:func:`history` of a :class:`rail_dyn.results.Result` (its observation point)."""
    return history(result.history_t, result.history, x_obs=result.observation_x)


def history_from_result_data(result: Any) -> list[tuple]:
    """:func:`history_data` of what :func:`history_from_result` draws."""
    return history_data(result.history_t, result.history)


def spectrum_data(f: ArrayLike, amplitude: ArrayLike, *, f_max: float | None = None
                  ) -> list[tuple]:
    """The data of :func:`spectrum`: its curve's (f Hz, amplitude mm·s), float32, cut at
    ``f_max`` and decimated (apart from the element, as :func:`history_data`)."""
    f = np.asarray(f, float)
    a = np.asarray(amplitude, float)
    if f_max is not None:
        keep = f <= f_max
        f, a = f[keep], a[keep]
    fs, as_ = decimate(f, a)
    return [(_f32(fs), _f32(_mm(as_)))]


def spectrum_limits(layers: list[tuple]) -> dict[str, tuple[float, float]]:
    """The spectrum's options that follow its data (``layers``: :func:`spectrum_data`): the
    amplitude axis from 0 to :func:`nice_ceiling` of the peak, a steady axis while sliding;
    HoloViews' own range, ``(nan, nan)``, without a peak."""
    amp = np.asarray(layers[0][1], float)
    finite = amp[np.isfinite(amp)]
    top = nice_ceiling(float(finite.max())) if finite.size else None
    return {"ylim": (0.0, top) if top is not None else (math.nan, math.nan)}


def spectrum(f: ArrayLike, amplitude: ArrayLike, *, f_max: float | None = None) -> hv.Curve:
    """Amplitude spectrum |ũ(f)| (f in Hz, amplitude in m·s → mm·s), optionally cut at f_max;
    the amplitude axis runs from 0 to :func:`nice_ceiling` of the peak."""
    layers = spectrum_data(f, amplitude, f_max=f_max)
    return hv.Curve(layers[0], F, AMP, datatype=COLUMNS).opts(
        title="Spectrum at the observation point", color=SNAPSHOT_COLOR, line_width=2,
        **spectrum_limits(layers),
        hover_tooltips=_tips(("frequency", F.name, "0.00", "Hz"),
                             ("amplitude", AMP.name, "0.000", "mm·s")))


def spectrum_from_result(result: Any, f_max: float | None = None) -> hv.Curve:
    """:func:`spectrum` of a :class:`rail_dyn.results.Result` (cut at ``f_max``, Hz)."""
    f, a = result.spectrum()
    return spectrum(f, a, f_max=f_max)


def spectrum_from_result_data(result: Any, f_max: float | None = None) -> list[tuple]:
    """:func:`spectrum_data` of what :func:`spectrum_from_result` draws."""
    f, a = result.spectrum()
    return spectrum_data(f, a, f_max=f_max)


# ---------------------------------------------------------------------------------------------
def dispersion_diagram_data(k: ArrayLike, f: ArrayLike, magnitude: ArrayLike, *,
                            speed: float | None = None,
                            modes: Sequence[tuple] | None = None,
                            wave_speeds: Mapping[str, float] | None = None,
                            clim: tuple[float, float] | None = None) -> dict[str, Any]:
    """The data of :func:`dispersion_diagram` (same arguments): ``image`` (the image's
    float32 rows, f increasing upwards), ``bounds`` (left, bottom, right, top: k rad/m, f Hz),
    ``clim`` (the colour range, m²/N) and ``curves``, [(label, (k, f)), …] in the overlay's
    order after the image (speed line, modes, wave-speed guides).

    Why apart from the elements: a drawn diagram of the same structure takes new numbers from
    this alone (the dashboard's in-place update of the map clones its drawn elements,
    ``rail_dyn.dashboard.views.live.diagram_with_data``)."""
    k = np.asarray(k, float)
    f = np.asarray(f, float)
    mag = np.abs(np.asarray(magnitude, float))
    if mag.shape != (f.size, k.size):
        raise ValueError(f"magnitude must have shape (n_f, n_k) = ({f.size}, {k.size}), "
                         f"got {mag.shape}")
    positive = mag[mag > 0]
    if clim is None:
        hi = float(positive.max()) if positive.size else 1.0
        clim = (hi * 1e-3, hi)
    mag = np.clip(mag, clim[0], None)
    dk = (k[-1] - k[0]) / max(k.size - 1, 1)
    df = (f[-1] - f[0]) / max(f.size - 1, 1)
    bounds = (k[0] - dk / 2, f[0] - df / 2, k[-1] + dk / 2, f[-1] + df / 2)
    curves: list[tuple[str, tuple[np.ndarray, np.ndarray]]] = []
    kline = np.array([k[0], k[-1]])
    fmax = f[-1]
    if speed is not None and speed > 0:
        curves.append(("train speed", speed_line_data(speed, (k[0], k[-1]), fmax)))
    for fm, cm, label in modes or ():
        fm = np.asarray(fm, float)
        cm = np.asarray(cm, float)
        ok = np.isfinite(cm) & (cm > 0)
        curves.append((label, (2 * np.pi * fm[ok] / cm[ok], fm[ok])))
    for name, c in (wave_speeds or {}).items():
        kk = np.linspace(kline[0], min(kline[1], 2 * np.pi * fmax / c), 20)
        curves.append((f"{name} = {ms_to_kmh(c):.0f} km/h", (kk, c * kk / (2 * np.pi))))
    # hv.Image rows run top to bottom: flip so that f increases upwards.
    return {"image": _f32(mag[::-1]), "bounds": bounds, "clim": clim, "curves": curves}


def dispersion_diagram(k: ArrayLike, f: ArrayLike, magnitude: ArrayLike, *,
                       speed: float | None = None,
                       modes: Sequence[tuple] | None = None,
                       wave_speeds: Mapping[str, float] | None = None,
                       clim: tuple[float, float] | None = None) -> hv.Overlay:
    """Dispersion diagram (Article I Fig. 11): |response| over wavenumber–frequency.

    k : (n_k,) wavenumbers, rad/m, evenly spaced, > 0.
    f : (n_f,) frequencies, Hz, evenly spaced.
    magnitude : (n_f, n_k) magnitude (> 0; drawn with a log colour scale).
    speed : train speed (m/s) → the line f = v·k/(2π) where the moving load excites the ground.
    modes : [(f (Hz) array, c (m/s) array, label), …] modal phase velocities → k = 2πf/c.
    wave_speeds : {'c_P': m/s, 'c_S': …, 'c_R': …} → straight lines f = c·k/(2π) (guides),
        labelled with their value in km/h.
    Returns Overlay[Image, Curve (speed line), Curve × modes, Curve × wave lines]; the legend
    sits outside, right of the colour bar, so it covers neither the modal curves nor the map.
    Its data are :func:`dispersion_diagram_data`'s.
    """
    data = dispersion_diagram_data(k, f, magnitude, speed=speed, modes=modes,
                                   wave_speeds=wave_speeds, clim=clim)
    img = hv.Image(data["image"], kdims=[K, F], vdims=[MAG], bounds=data["bounds"]).opts(
        cmap="viridis", cnorm="log", clim=data["clim"], colorbar=True,
        title="Dispersion diagram")
    elements = [img]
    curves = iter(data["curves"])
    if speed is not None and speed > 0:
        ks = np.asarray(k, float)
        elements.append(speed_line(speed, (ks[0], ks[-1]), np.asarray(f, float)[-1]))
        next(curves)
    for _ in modes or ():
        label, kf = next(curves)
        elements.append(hv.Curve(kf, K, F, label=label, datatype=COLUMNS).opts(
            color="orange", line_width=2))
    for label, kf in curves:
        elements.append(hv.Curve(kf, K, F, label=label, datatype=COLUMNS).opts(
            color="lightgray", line_width=1, line_dash="dotted"))
    return titled(hv.Overlay(elements).opts(**LEGEND),
                  "Dispersion diagram (dotted: softest layer)")


def speed_line_data(speed: float | None, k_range: tuple[float, float], f_max: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """(k, f) of :func:`speed_line`: 50 points of f = v·k/(2π) over ``k_range`` cut at
    ``f_max`` (k rad/m, f Hz); empty for no speed."""
    if speed is None or not np.isfinite(speed) or speed <= 0:
        ks = np.empty(0)
    else:
        ks = np.linspace(k_range[0], min(k_range[1], 2 * np.pi * f_max / speed), 50)
    return ks, (speed or 0.0) * ks / (2 * np.pi)


def speed_line(speed: float | None, k_range: tuple[float, float], f_max: float) -> hv.Curve:
    """The train-speed line f = v·k/(2π) (speed m/s, k rad/m, f Hz) over ``k_range``, cut at
    ``f_max``: where a load moving at v excites the ground (ω = −k·v). Empty for no speed."""
    # one label for every speed: a label per speed made HoloViews add a new subplot (renderer,
    # legend entry) to a live map at each new speed
    return hv.Curve(speed_line_data(speed, k_range, f_max), K, F, label="train speed",
                    datatype=COLUMNS).opts(
        color="crimson", line_width=2, line_dash="dashed",  # seen on the map and in the legend
        hooks=[_on_overlay_level])


def speed_marker_at(speed: float | None) -> float:
    """Where :func:`speed_marker` draws its line: the speed in km/h (NaN for no speed)."""
    return float(ms_to_kmh(speed)) if speed else float("nan")


def speed_marker(speed: float | None) -> hv.VLine:
    """A dashed vertical line at the current speed (m/s → km/h) for the versus-speed plots,
    on Bokeh's overlay level (see :func:`_on_overlay_level`)."""
    return hv.VLine(speed_marker_at(speed)).opts(color="black", line_dash="dashed",
                                                 line_width=1, level="overlay")


def _on_level(level: str) -> Any:
    """A Bokeh hook that draws the element's renderer on the plot's ``level`` (HoloViews offers
    ``level`` as an option of annotations such as VLine, not of a Curve or Scatter). One hook
    object per level: elements built at different times then carry equal options."""
    def hook(plot: Any, element: Any) -> None:
        renderer = plot.handles.get("glyph_renderer")
        if renderer is not None:
            renderer.level = level
    hook.__name__ = hook.__qualname__ = f"_on_{level}_level"
    return hook


_on_underlay_level = _on_level("underlay")
"""Beneath the glyphs: the axle ticks under the deflection curve."""
_on_overlay_level = _on_level("overlay")
"""On the overlay level: BokehJS repaints only the overlay layer of a plot when nothing else in
it changed, so a speed mark that moves on a plot whose curves stay (the DAF, peaks and
dispersion plots on a slider move) does not repaint the whole plot."""


# ---------------------------------------------------------------------------------------------
def cs_versus_depth(profile: Any, *, half_space_depth: float | None = None) -> hv.Overlay:
    """Shear-wave speed c_S (m/s) versus depth (m, downward) of a layered site, as a step plot.

    The half-space has no bottom: it is drawn down to ``half_space_depth`` (m; default the depth
    of its top plus the larger of 5 m and half the layered thickness) and labelled, so the plot
    never shows NaN or an infinite thickness. A ``WinklerFoundation`` (no layers) gives an empty
    curve titled accordingly. Returns Overlay[Curve (steps), Scatter (layer mid-points, hover
    shows layer, thickness, c_S, c_P)].
    """
    layers = list(getattr(profile, "layers", ()))
    mid_dims = [CS, "layer", "h_m", "c_p"]
    if not layers:
        empty = hv.Curve(([], []), DEPTH, CS)
        mids = hv.Scatter(([], [], [], [], []), DEPTH, mid_dims)
        return (empty * mids).opts(title="c_S versus depth: no layers (Winkler bed)",
                                   show_legend=False)
    tops = np.concatenate([[0.0], np.cumsum([lay.thickness for lay in layers[:-1]])])
    top_hs = float(tops[-1])
    bottom = (half_space_depth if half_space_depth is not None
              else top_hs + max(5.0, 0.5 * top_hs))
    if bottom <= top_hs:
        raise ValueError(f"half_space_depth must exceed the half-space's top at {top_hs:g} m, "
                         f"got {bottom:g}")
    bottoms = np.concatenate([tops[1:], [bottom]])
    z = np.column_stack([tops, bottoms]).ravel()
    cs = np.repeat([lay.cs for lay in layers], 2)
    steps = hv.Curve((z, cs), DEPTH, CS, label="c_S").opts(color=SNAPSHOT_COLOR, line_width=2)
    h = [lay.thickness if lay.thickness is not None else np.nan for lay in layers]
    mid = 0.5 * (tops + bottoms)
    mids = hv.Scatter((mid, [lay.cs for lay in layers], np.arange(1, len(layers) + 1),
                       np.nan_to_num(h, nan=-1.0), [lay.cp for lay in layers]),
                      DEPTH, mid_dims).opts(
        color=SNAPSHOT_COLOR, size=6,
        hover_tooltips=[("layer", "@{layer}"), ("c_S", "@{c_s}{0.0} m/s"),
                        ("c_P", "@{c_p}{0.0} m/s"), ("depth", "@{depth}{0.00} m")])
    # Given as (depth, c_S): the overlay's invert_axes swaps it like the curve.
    # left of the line: the half-space is usually the stiffest, so a label on its right was
    # clipped by the plot's edge (nothing is drawn left of it below the last layer)
    label = hv.Text(0.5 * (top_hs + bottom), float(cs[-1]), "half-space (no bottom) ",
                    halign="right", fontsize=9)
    # Depth downward: the axes are swapped (depth vertical) and the depth axis inverted.
    flip = dict(invert_axes=True, invert_yaxis=True)
    return (steps.opts(**flip) * mids.opts(**flip) * label).opts(
        title="Shear-wave speed c_S versus depth", show_legend=False)


# ---------------------------------------------------------------------------------------------
def ledsgaard_trace(speed_kmh: float) -> pd.DataFrame:
    """A digitised Ledsgaard track-displacement trace (Madshus & Kaynia 2000) as stored: columns
    x (m, along the train, the axles behind the first at x > 0, arbitrary offset) and w_mm (mm,
    upward +). ``speed_kmh`` ∈ {70, 185}. :func:`measured_traces` draws it in the train frame."""
    return _read_trace(float(speed_kmh)).copy()


def ledsgaard_trace_train_frame(speed_kmh: float) -> pd.DataFrame:
    """The trace of :func:`ledsgaard_trace` in the Live tab's train frame: column ``x_prime``
    (m) = −x (leading axle near 0, the train moving towards +x, the axles behind at x′ < 0),
    ``w_mm`` (mm, up +)."""
    df = _read_trace(float(speed_kmh))
    return pd.DataFrame({"x_prime": -df["x"].to_numpy(), "w_mm": df["w_mm"].to_numpy()})


@lru_cache(maxsize=4)
def _read_trace(speed_kmh: float) -> pd.DataFrame:
    try:
        name = LEDSGAARD_TRACE_FILES[speed_kmh]
    except KeyError:
        raise ValueError(f"no digitised trace at {speed_kmh} km/h; choose one of "
                         f"{sorted(LEDSGAARD_TRACE_FILES)}") from None
    # The header's description contains a comma: skip it and name the two columns.
    df = pd.read_csv(DATA_DIR / name, skiprows=1, header=None, names=["x", "w_mm"])
    return df


MEASURED_COLORS = {70.0: "#7f8c8d", 185.0: "#8e44ad"}
COMPUTED_COLORS = {70.0: "#2c3e50", 185.0: "#c0392b"}


def measured_traces(computed: Mapping[float, tuple[ArrayLike, ArrayLike]] | None = None,
                    *, uploaded: tuple[ArrayLike, ArrayLike, str] | None = None
                    ) -> hv.Overlay:
    """The two digitised Ledsgaard traces (70 and 185 km/h) in the train frame of the Live tab
    (x′ = −x: leading axle at 0, the train moving towards +x), with computed traces overlaid.

    computed : {speed km/h: (x′ m, displacement m)} — e.g. the moving solver's profile
        (``Result.profile_x``, ``Result.profile``) at 70 and 185 km/h; drawn solid, the
        measurements dashed. Missing speeds give empty curves (one structure for a DynamicMap).
    uploaded : (x′ m, displacement mm, label) — a user's measured trace (already in the train
        frame, see ``rail_dyn.dashboard.measurements``).
    Returns Overlay[Curve meas 70, Curve meas 185, Curve comp 70, Curve comp 185, Curve upload].
    """
    curves = []
    for v, color in MEASURED_COLORS.items():
        df = ledsgaard_trace_train_frame(v)
        curves.append(hv.Curve((df["x_prime"].to_numpy(), df["w_mm"].to_numpy()), X_PRIME,
                               U_MEAS, label=f"measured {v:.0f} km/h").opts(
            color=color, line_dash="dashed", line_width=2))
    for v, color in COMPUTED_COLORS.items():
        xp, u = (computed or {}).get(v, ((), ()))
        xs, us = decimate(np.asarray(xp, float), np.asarray(u, float))
        curves.append(hv.Curve((_f32(xs), _f32(_mm(us))), X_PRIME, U_MEAS,
                               label=f"computed {v:.0f} km/h").opts(color=color, line_width=2))
    ux, uu, ulabel = uploaded if uploaded is not None else ((), (), "your measurement")
    curves.append(hv.Curve((_f32(ux), _f32(uu)), X_PRIME, U_MEAS, label=ulabel).opts(
        color="#27ae60", line_width=2))
    return hv.Overlay(curves).opts(
        title="Ledsgaard: measured (Madshus & Kaynia 2000, digitised) and computed",
        hooks=[hide_empty_legend_items], **LEGEND)


DAF_STRAIN = hv.Dimension("daf_strain", label=DAF.label, unit="–")
PEAK_STRAIN = hv.Dimension("u_peak_strain", label=U_PEAK.label, unit="mm")
"""Value dimensions of the strain-compatible (equivalent-linear) curves drawn beside the linear
ones: same labels (one y axis), own names so a reader (and a browser test) can tell them
apart."""
STRAIN_COLOR = "#e67e22"


def _strain_table(table: pd.DataFrame | None) -> tuple[np.ndarray, ...]:
    """(v km/h, daf, peak_up mm, peak_down mm) of a strain-compatible sweep (empty for None)."""
    if table is None or len(table) == 0:
        e = np.empty(0, np.float32)
        return e, e, e, e
    return (_f32(ms_to_kmh(np.asarray(table["speed"], float))),
            _f32(np.asarray(table["daf"], float)), _f32(_mm(table["peak_up"])),
            _f32(_mm(table["peak_down"])))


def daf_vs_speed_data(speeds: ArrayLike, daf: ArrayLike, *,
                      current_speed: float | None = None,
                      strain_compatible: pd.DataFrame | None = None) -> list[tuple]:
    """The data of :func:`daf_vs_speed`, layer by layer in its overlay's order: a tuple of
    arrays per curve or scatter (its dimensions' values: v km/h, DAF), the VLine's x (km/h,
    NaN for no speed) as a 1-tuple. ``strain_compatible`` None: no strain-compatible layer.

    Why apart from the elements: a drawn plot of the same structure takes new numbers from
    this alone (the dashboard's in-place update clones its drawn elements with these data,
    ``rail_dyn.dashboard.views.inplace.with_layer_data``); building the elements with their
    options costs ~10 ms, the data ~0.1 ms."""
    v = _f32(ms_to_kmh(np.asarray(speeds, float)))
    vline_at = float(ms_to_kmh(current_speed)) if current_speed else float("nan")
    d = _f32(daf)
    layers: list[tuple] = [(v, d), (v, d)]
    if strain_compatible is not None:
        sv, sd, _, _ = _strain_table(strain_compatible)
        layers.append((sv, sd))
    return [*layers, (vline_at,)]


def daf_vs_speed(speeds: ArrayLike, daf: ArrayLike, *,
                 current_speed: float | None = None,
                 strain_compatible: pd.DataFrame | None = None) -> hv.Overlay:
    """DAF versus speed (speeds m/s → km/h) with the current speed (m/s) as a dashed line.

    ``strain_compatible``: a strain-compatible sweep table (speed m/s, daf –; each DAF relative
    to its own lowest speed, DESIGN §2.5) drawn beside the linear curve, orange dashed; an
    empty table draws an empty curve (one overlay structure for a DynamicMap) with no legend
    entry (:func:`hide_empty_legend_items`). Returns Overlay[Curve, Scatter, VLine] or, with
    ``strain_compatible``, Overlay[Curve, Scatter, Curve, VLine]; its data are
    :func:`daf_vs_speed_data`'s."""
    layers = daf_vs_speed_data(speeds, daf, current_speed=current_speed,
                               strain_compatible=strain_compatible)
    marker = hv.VLine(layers[-1][0]).opts(color="black", line_dash="dashed", line_width=1)
    tips = _tips(("speed", V.name, "0.0", "km/h"), ("DAF", DAF.name, "0.00", ""))
    out = (hv.Curve(layers[0], V, DAF, label="DAF", datatype=COLUMNS).opts(
        color="black", line_width=2, hover_tooltips=tips)
           * hv.Scatter(layers[1], V, DAF, datatype=COLUMNS).opts(color="black", size=3,
                                                hover_tooltips=tips))
    if strain_compatible is None:
        return titled((out * marker).opts(show_legend=False), "Dynamic amplification factor")
    tips_s = _tips(("speed", V.name, "0.0", "km/h"), ("DAF", DAF_STRAIN.name, "0.00", ""))
    el = hv.Curve(layers[2], V, DAF_STRAIN, label="strain-compatible soil", datatype=COLUMNS).opts(
        color=STRAIN_COLOR, line_width=2, line_dash="dashed", hover_tooltips=tips_s)
    return titled((out * el * marker).opts(hooks=[hide_empty_legend_items], **LEGEND),
                  "Dynamic amplification factor")


def peaks_vs_speed_data(speeds: ArrayLike, peak_up: ArrayLike, peak_down: ArrayLike, *,
                        current_speed: float | None = None, ledsgaard: bool = False,
                        strain_compatible: pd.DataFrame | None = None) -> list[tuple]:
    """The data of :func:`peaks_vs_speed`, layer by layer in its overlay's order (as
    :func:`daf_vs_speed_data`): (v km/h, peak mm) of peak up, peak down, the two measurement
    scatters (empty unless ``ledsgaard``), the two strain-compatible curves (only with
    ``strain_compatible``), then the VLine's x (km/h, NaN for no speed) as a 1-tuple."""
    v = _f32(ms_to_kmh(np.asarray(speeds, float)))
    vline_at = float(ms_to_kmh(current_speed)) if current_speed else float("nan")
    if ledsgaard:
        dig = np.array([(s, lo) for s, lo, _ in LEDSGAARD_DIGITISED_EXTREMES]
                       + [(s, hi) for s, _, hi in LEDSGAARD_DIGITISED_EXTREMES])
        thesis = np.array([(s, lo) for s, lo, _ in LEDSGAARD_THESIS_RANGES]
                          + [(s, hi) for s, _, hi in LEDSGAARD_THESIS_RANGES])
    else:
        dig = thesis = np.empty((0, 2))
    layers: list[tuple] = [(v, _f32(_mm(peak_up))), (v, _f32(_mm(peak_down))),
                           (dig[:, 0], dig[:, 1]), (thesis[:, 0], thesis[:, 1])]
    if strain_compatible is not None:
        sv, _, su, sd = _strain_table(strain_compatible)
        layers += [(sv, su), (sv, sd)]
    return [*layers, (vline_at,)]


def peaks_vs_speed(speeds: ArrayLike, peak_up: ArrayLike, peak_down: ArrayLike, *,
                   current_speed: float | None = None, ledsgaard: bool = False,
                   strain_compatible: pd.DataFrame | None = None) -> hv.Overlay:
    """Peak upward and downward displacement versus speed (m/s → km/h, m → mm, up +).

    ``ledsgaard=True`` overlays the Ledsgaard measurements of DATA.md (digitised extremes at
    70/185 km/h, the thesis's ranges at 70/200 km/h); otherwise those scatters are empty and
    their legend entries hidden (:func:`hide_empty_legend_items`). The legend sits outside the
    frame, right, so it never covers the peak-up curve.
    ``strain_compatible``: a strain-compatible sweep table (speed m/s, peak_up, peak_down m)
    drawn beside the linear curves, dashed (empty: no legend entries, as above).
    Returns Overlay[Curve up, Curve down, Scatter, Scatter, VLine], with ``strain_compatible``
    two more curves before the VLine; its data are :func:`peaks_vs_speed_data`'s."""
    layers = peaks_vs_speed_data(speeds, peak_up, peak_down, current_speed=current_speed,
                                 ledsgaard=ledsgaard, strain_compatible=strain_compatible)
    marker = hv.VLine(layers[-1][0]).opts(color="black", line_dash="dashed", line_width=1)
    tips = _tips(("speed", V.name, "0.0", "km/h"), ("peak", U_PEAK.name, "0.00", "mm"))
    up = hv.Curve(layers[0], V, U_PEAK, label="peak up", datatype=COLUMNS).opts(
        color=UP_COLOR, line_width=2, hover_tooltips=tips)
    down = hv.Curve(layers[1], V, U_PEAK, label="peak down", datatype=COLUMNS).opts(
        color=DOWN_COLOR, line_width=2, hover_tooltips=tips)
    meas1 = hv.Scatter(layers[2], V, U_PEAK, datatype=COLUMNS,
                       label="measured (Madshus & Kaynia)").opts(
        marker="diamond", size=10, color="#8e44ad", hover_tooltips=tips)
    meas2 = hv.Scatter(layers[3], V, U_PEAK, datatype=COLUMNS,
                       label="measured (thesis)").opts(
        marker="square", size=8, color="#16a085", hover_tooltips=tips)
    out = up * down * meas1 * meas2
    if strain_compatible is not None:
        tips_s = _tips(("speed", V.name, "0.0", "km/h"), ("peak", PEAK_STRAIN.name, "0.00", "mm"))
        out = (out * hv.Curve(layers[4], V, PEAK_STRAIN, label="strain-compatible, up",
                              datatype=COLUMNS).opts(
            color=UP_COLOR, line_width=2, line_dash="dashed", hover_tooltips=tips_s)
            * hv.Curve(layers[5], V, PEAK_STRAIN, label="strain-compatible, down",
                       datatype=COLUMNS).opts(
            color=DOWN_COLOR, line_width=2, line_dash="dashed", hover_tooltips=tips_s))
    return titled((out * marker).opts(hooks=[hide_empty_legend_items], **LEGEND),
                  "Peak displacement versus speed")


def speed_curves(speeds: ArrayLike, peak_up: ArrayLike, peak_down: ArrayLike, daf: ArrayLike,
                 *, current_speed: float | None = None, ledsgaard: bool = False) -> hv.Layout:
    """:func:`daf_vs_speed` + :func:`peaks_vs_speed` side by side (speeds m/s, peaks m)."""
    return (daf_vs_speed(speeds, daf, current_speed=current_speed)
            + peaks_vs_speed(speeds, peak_up, peak_down, current_speed=current_speed,
                             ledsgaard=ledsgaard)).cols(2)


def speed_curves_from_table(table: pd.DataFrame, *, current_speed: float | None = None,
                            ledsgaard: bool = False) -> hv.Layout:
    """:func:`speed_curves` of a ``rd.speed_sweep`` table (columns speed, peak_up, peak_down,
    peak_to_peak, daf; SI)."""
    return speed_curves(table["speed"], table["peak_up"], table["peak_down"], table["daf"],
                        current_speed=current_speed, ledsgaard=ledsgaard)


def study_label(parameter: str, value: float, unit: str = "") -> str:
    """Legend label of one study curve: parameter, value rounded to 3 significant digits, unit
    (e.g. ``"EI = 8e+07 N·m²"``, ``"E factor = 0.5"``)."""
    return f"{parameter} = {value:.3g}" + (f" {unit}" if unit and unit != "–" else "")


def study_family(tables: Mapping[str, pd.DataFrame], *, normalise_by: float | None = None,
                 reference: str = "c_R", title: str = "Parameter study") -> hv.Overlay:
    """Family of DAF curves (Article II Figs. 8–12): one curve per study value.

    tables : label → speed-sweep table (columns speed m/s, daf); give labels with the parameter
        and unit (:func:`study_label`).
    normalise_by : a reference speed (m/s) → the x axis is v / ``reference`` instead of km/h;
        ``reference`` names it on the axis (e.g. "c_R,min (softest layer)").
    The legend sits outside, right.
    """
    if normalise_by:
        xd = hv.Dimension("v_ratio", label=f"v / {reference}", unit="–")
    else:
        xd = V
    curves = []
    for label, tab in tables.items():
        s = np.asarray(tab["speed"], float)
        xs = s / normalise_by if normalise_by else ms_to_kmh(s)
        curves.append(hv.Curve((_f32(xs), _f32(tab["daf"])), xd, DAF, label=str(label)).opts(
            line_width=2))
    if not curves:
        curves.append(hv.Curve(([], []), xd, DAF))
    return hv.Overlay(curves).opts(title=title, **LEGEND)


def wave_speed_guides(profile: Any) -> dict[str, float]:
    """{'c_P': …, 'c_S': …, 'c_R': …} of the softest layer (lowest c_S), m/s, for the
    dispersion diagram's guide lines (its title names the layer: short legend labels)."""
    speeds = profile.wave_speeds()
    soft = min(speeds, key=lambda w: w.cs)
    return {"c_P": soft.cp, "c_S": soft.cs, "c_R": soft.cr}


def pinned_overlay(x: ArrayLike, u: ArrayLike, label: str, *,
                   dim: hv.Dimension = X_PRIME, vdim: hv.Dimension = U_SNAP,
                   scale_mm: bool = True) -> hv.Curve:
    """A pinned case's curve to overlay on a live plot (grey, dashed), in that plot's
    dimensions: ``x`` in the plot's x unit, ``u`` in m (→ mm when ``scale_mm``) or already
    display units. ``label`` names the pinned inputs (e.g. "pinned: Winkler k = 50 MN/m²")."""
    xs, us = decimate(np.asarray(x, float), np.asarray(u, float))
    ys = _mm(us) if scale_mm else us
    return hv.Curve((_f32(xs), _f32(ys)), dim, vdim, label=label).opts(
        color="#7f7f7f", line_dash="dashed", line_width=2)


U_PINNED = hv.Dimension("u_pinned", label="Displacement (up +)", unit="mm")
DAF_PINNED = hv.Dimension("daf_pinned", label="DAF = peak-to-peak / quasi-static", unit="–")
PEAK_PINNED = hv.Dimension("u_peak_pinned", label="Peak displacement (up +)", unit="mm")
"""Value dimensions of pinned curves: same labels as the live ones (one y axis), own names so
a reader (and a browser test) can tell the pinned data from the live data."""


def uploaded_vs_computed(computed_x: ArrayLike, computed_u: ArrayLike, *,
                         measured_x: ArrayLike = (), measured_mm: ArrayLike = (),
                         measured_label: str = "your measurement",
                         speed_kmh: float | None = None) -> hv.Overlay:
    """A user's measured trace beside the computed deflection, both in the train frame x′ (m;
    leading axle at 0, the train moving towards +x).

    computed_x, computed_u : the moving solver's profile (m, m → mm) at the line speed.
    measured_x, measured_mm : the uploaded trace (m, mm; see ``dashboard.measurements``).
    Returns Overlay[Curve computed, Curve measured] (the measured curve empty before an upload).
    """
    xs, us = decimate(np.asarray(computed_x, float), np.asarray(computed_u, float))
    at = f" at {speed_kmh:.0f} km/h" if speed_kmh is not None else ""
    comp = hv.Curve((_f32(xs), _f32(_mm(us))), X_PRIME, U_MEAS,
                    label=f"computed{at}").opts(color=SNAPSHOT_COLOR, line_width=2)
    meas = hv.Curve((_f32(measured_x), _f32(measured_mm)), X_PRIME, U_MEAS,
                    label=measured_label).opts(color="#27ae60", line_width=2)
    return (comp * meas).opts(title="Your measured trace and the computed deflection",
                              hooks=[hide_empty_legend_items], **LEGEND)
