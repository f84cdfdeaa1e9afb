"""Pure functions from results to HoloViews elements (DESIGN §6).

Every function takes arrays in SI units (m, s, Hz, rad/m, m/s) and converts to display units at
this edge only: displacement in mm, speed in km/h. Each quantity has its own ``hv.Dimension``
name (distance along the track ``x``, moving-frame distance ``x_prime``, time ``t``, frequency
``f``, wavenumber ``k``, speed ``v``), so Panel never links unrelated axes.

Each function returns the same element structure whatever its input (empty elements instead of
missing ones), so it can be the callback of an ``hv.DynamicMap`` that updates in place.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import lru_cache
from pathlib import Path

import holoviews as hv
import numpy as np
import pandas as pd

from .units import ms_to_kmh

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


def _mm(u) -> np.ndarray:
    return np.asarray(u, dtype=float) * 1e3


def _f32(a) -> np.ndarray:
    # Bokeh ships arrays with their dtype: float32 halves the websocket traffic.
    return np.asarray(a, dtype=np.float32)


def decimate(x, *ys, max_points: int = 2000):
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
def deflection_snapshot(x, u, axles=None, *, moving_frame: bool = False,
                        title: str = "Track deflection") -> hv.Overlay:
    """Deflection along the track with the axle positions marked.

    x : positions (m) — fixed track coordinate, or the moving-frame coordinate x′ = x − front
        (``moving_frame=True``).
    u : displacement (m, upward positive).
    axles : axle positions in the same coordinate (m), drawn as markers on the zero line.
    Returns Overlay[Curve, Scatter] (displacement in mm).
    """
    xd = X_PRIME if moving_frame else X
    xs, us = decimate(x, u)
    curve = hv.Curve((_f32(xs), _f32(_mm(us))), xd, U_SNAP, label="deflection").opts(
        color=SNAPSHOT_COLOR, line_width=2)
    ax = np.asarray([] if axles is None else axles, dtype=float)
    marks = hv.Scatter((_f32(ax), np.zeros(ax.size, np.float32)), xd, U_SNAP,
                       label="axles").opts(marker="inverted_triangle", size=9, color="black")
    return (curve * marks).opts(title=title, show_legend=False)


def snapshot_from_result(result, t: float = 0.0) -> hv.Overlay:
    """:func:`deflection_snapshot` of a :class:`rail_dyn.results.Result` at time ``t`` (s).

    Moving solver: drawn in the train frame x′ (the profile at full resolution, axles at
    x′ = −positions); finite solver: along the model at the stored step nearest to ``t``."""
    if getattr(result, "is_moving", False):
        return deflection_snapshot(result.profile_x, result.profile,
                                   -np.asarray(result.train.positions, float), moving_frame=True)
    return deflection_snapshot(result.x, result.snapshot(t), result.axle_positions(t),
                               title=f"Track deflection at t = {t:.2f} s")


def history(t, u, *, x_obs: float | None = None) -> hv.Curve:
    """Displacement history u(t) at the observation point (t in s, u in m → mm)."""
    ts, us = decimate(t, u)
    where = "" if x_obs is None else f" at x = {x_obs:g} m"
    return hv.Curve((_f32(ts), _f32(_mm(us))), T, U_HIST).opts(
        title=f"History at the observation point{where}", color=SNAPSHOT_COLOR, line_width=2)


def history_from_result(result) -> hv.Curve:
    return history(result.history_t, result.history, x_obs=result.observation_x)


def spectrum(f, amplitude, *, f_max: float | None = None) -> hv.Curve:
    """Amplitude spectrum |ũ(f)| (f in Hz, amplitude in m·s → mm·s), optionally cut at f_max."""
    f = np.asarray(f, float)
    a = np.asarray(amplitude, float)
    if f_max is not None:
        keep = f <= f_max
        f, a = f[keep], a[keep]
    fs, as_ = decimate(f, a)
    return hv.Curve((_f32(fs), _f32(_mm(as_))), F, AMP).opts(
        title="Spectrum at the observation point", color=SNAPSHOT_COLOR, line_width=2)


def spectrum_from_result(result, f_max: float | None = None) -> hv.Curve:
    f, a = result.spectrum()
    return spectrum(f, a, f_max=f_max)


# ---------------------------------------------------------------------------------------------
def dispersion_diagram(k, f, magnitude, *, speed: float | None = None,
                       modes: Sequence[tuple] | None = None,
                       wave_speeds: Mapping[str, float] | None = None,
                       clim: tuple[float, float] | None = None) -> hv.Overlay:
    """Dispersion diagram (Article I Fig. 11): |response| over wavenumber–frequency.

    k : (n_k,) wavenumbers, rad/m, evenly spaced, > 0.
    f : (n_f,) frequencies, Hz, evenly spaced.
    magnitude : (n_f, n_k) magnitude (> 0; drawn with a log colour scale).
    speed : train speed (m/s) → the line f = v·k/(2π) where the moving load excites the ground.
    modes : [(f (Hz) array, c (m/s) array, label), …] modal phase velocities → k = 2πf/c.
    wave_speeds : {'c_P': m/s, 'c_S': …, 'c_R': …} → straight lines f = c·k/(2π) (guides).
    Returns Overlay[Image, Curve (speed line), Curve × modes, Curve × wave lines].
    """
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
    # hv.Image rows run top to bottom: flip so that f increases upwards.
    img = hv.Image(_f32(mag[::-1]), kdims=[K, F], vdims=[MAG], bounds=bounds).opts(
        cmap="viridis", cnorm="log", clim=clim, colorbar=True, title="Dispersion diagram")
    elements = [img]
    kline = np.array([k[0], k[-1]])
    fmax = f[-1]
    if speed is not None and speed > 0:
        elements.append(speed_line(speed, (k[0], k[-1]), fmax))
    for fm, cm, label in modes or ():
        fm = np.asarray(fm, float)
        cm = np.asarray(cm, float)
        ok = np.isfinite(cm) & (cm > 0)
        elements.append(hv.Curve((2 * np.pi * fm[ok] / cm[ok], fm[ok]), K, F,
                                 label=label).opts(color="orange", line_width=2))
    for name, c in (wave_speeds or {}).items():
        kk = np.linspace(kline[0], min(kline[1], 2 * np.pi * fmax / c), 20)
        elements.append(hv.Curve((kk, c * kk / (2 * np.pi)), K, F, label=name).opts(
            color="lightgray", line_width=1, line_dash="dotted"))
    return hv.Overlay(elements).opts(title="Dispersion diagram (log colour scale)",
                                     legend_position="top_left")


def speed_line(speed: float | None, k_range: tuple[float, float], f_max: float) -> hv.Curve:
    """The train-speed line f = v·k/(2π) (speed m/s, k rad/m, f Hz) over ``k_range``, cut at
    ``f_max``: where a load moving at v excites the ground (ω = −k·v). Empty for no speed."""
    if speed is None or not np.isfinite(speed) or speed <= 0:
        ks = np.empty(0)
    else:
        ks = np.linspace(k_range[0], min(k_range[1], 2 * np.pi * f_max / speed), 50)
    label = f"train speed {ms_to_kmh(speed):.0f} km/h" if ks.size else "train speed"
    return hv.Curve((ks, (speed or 0.0) * ks / (2 * np.pi)), K, F, label=label).opts(
        color="white", line_width=2, line_dash="dashed")


def speed_marker(speed: float | None) -> hv.VLine:
    """A dashed vertical line at the current speed (m/s → km/h) for the versus-speed plots."""
    at = float(ms_to_kmh(speed)) if speed else float("nan")
    return hv.VLine(at).opts(color="black", line_dash="dashed", line_width=1)


# ---------------------------------------------------------------------------------------------
def ledsgaard_trace(speed_kmh: float) -> pd.DataFrame:
    """A digitised Ledsgaard track-displacement trace (Madshus & Kaynia 2000): columns x (m,
    along the train, arbitrary offset) and w_mm (mm, upward +). ``speed_kmh`` ∈ {70, 185}."""
    return _read_trace(float(speed_kmh)).copy()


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


def measured_traces() -> hv.Overlay:
    """The two digitised Ledsgaard traces (70 and 185 km/h) along the train."""
    curves = []
    for v, color in ((70.0, "#7f8c8d"), (185.0, "#8e44ad")):
        df = _read_trace(v)
        curves.append(hv.Curve((df["x"].to_numpy(), df["w_mm"].to_numpy()), X_PRIME, U_MEAS,
                               label=f"measured {v:.0f} km/h").opts(color=color))
    return hv.Overlay(curves).opts(title="Ledsgaard measured track displacement "
                                         "(Madshus & Kaynia 2000, digitised)",
                                   legend_position="bottom_right")


def daf_vs_speed(speeds, daf, *, current_speed: float | None = None) -> hv.Overlay:
    """DAF versus speed (speeds m/s → km/h) with the current speed (m/s) as a dashed line.
    Returns Overlay[Curve, Scatter, VLine]."""
    v = _f32(ms_to_kmh(np.asarray(speeds, float)))
    vline_at = float(ms_to_kmh(current_speed)) if current_speed else float("nan")
    marker = hv.VLine(vline_at).opts(color="black", line_dash="dashed", line_width=1)
    return (hv.Curve((v, _f32(daf)), V, DAF, label="DAF").opts(color="black", line_width=2)
            * hv.Scatter((v, _f32(daf)), V, DAF).opts(color="black", size=4)
            * marker).opts(title="Dynamic amplification factor", show_legend=False)


def peaks_vs_speed(speeds, peak_up, peak_down, *, current_speed: float | None = None,
                   ledsgaard: bool = False) -> hv.Overlay:
    """Peak upward and downward displacement versus speed (m/s → km/h, m → mm, up +).

    ``ledsgaard=True`` overlays the Ledsgaard measurements of DATA.md (digitised extremes at
    70/185 km/h, the thesis's ranges at 70/200 km/h); otherwise those scatters are empty.
    Returns Overlay[Curve up, Curve down, Scatter, Scatter, VLine]."""
    v = _f32(ms_to_kmh(np.asarray(speeds, float)))
    vline_at = float(ms_to_kmh(current_speed)) if current_speed else float("nan")
    marker = hv.VLine(vline_at).opts(color="black", line_dash="dashed", line_width=1)
    up = hv.Curve((v, _f32(_mm(peak_up))), V, U_PEAK, label="peak up").opts(color=UP_COLOR,
                                                                          line_width=2)
    down = hv.Curve((v, _f32(_mm(peak_down))), V, U_PEAK, label="peak down").opts(
        color=DOWN_COLOR, line_width=2)
    if ledsgaard:
        dig = np.array([(s, lo) for s, lo, _ in LEDSGAARD_DIGITISED_EXTREMES]
                       + [(s, hi) for s, _, hi in LEDSGAARD_DIGITISED_EXTREMES])
        thesis = np.array([(s, lo) for s, lo, _ in LEDSGAARD_THESIS_RANGES]
                          + [(s, hi) for s, _, hi in LEDSGAARD_THESIS_RANGES])
    else:
        dig = thesis = np.empty((0, 2))
    meas1 = hv.Scatter((dig[:, 0], dig[:, 1]), V, U_PEAK,
                       label="Ledsgaard measured (Madshus & Kaynia 2000)").opts(
        marker="diamond", size=10, color="#8e44ad")
    meas2 = hv.Scatter((thesis[:, 0], thesis[:, 1]), V, U_PEAK,
                       label="Ledsgaard measured (thesis)").opts(marker="square", size=8,
                                                                 color="#16a085")
    return (up * down * meas1 * meas2 * marker).opts(title="Peak displacement versus speed",
                                                     legend_position="bottom_left")


def speed_curves(speeds, peak_up, peak_down, daf, *, current_speed: float | None = None,
                 ledsgaard: bool = False) -> hv.Layout:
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


def study_family(tables: Mapping[str, pd.DataFrame], *, normalise_by: float | None = None,
                 title: str = "Parameter study") -> hv.Overlay:
    """Family of DAF curves (Article II Figs. 8–12): one curve per study value.

    tables : label → speed-sweep table (columns speed m/s, daf).
    normalise_by : a reference speed (m/s) → the x axis is v / c_ref instead of km/h.
    """
    if normalise_by:
        xd = hv.Dimension("v_ratio", label="v / c_R", unit="–")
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
    return hv.Overlay(curves).opts(title=title, legend_position="top_left")


def wave_speed_guides(profile) -> dict[str, float]:
    """{'c_P': …, 'c_S': …, 'c_R': …} of the softest layer (lowest c_S), m/s, for the
    dispersion diagram's guide lines."""
    speeds = profile.wave_speeds()
    soft = min(speeds, key=lambda w: w.cs)
    return {"c_P (softest layer)": soft.cp, "c_S (softest layer)": soft.cs,
            "c_R (softest layer)": soft.cr}
