"""Plot functions: render with Bokeh (no server) and check the glyph data, axes and mappers."""

from __future__ import annotations

import holoviews as hv
import numpy as np
import pandas as pd
import pytest
from bokeh.models import GridPlot, LogColorMapper

from rail_dyn import plots

hv.extension("bokeh")


def _renderers(fig, glyph: str):
    return [r for r in fig.renderers
            if hasattr(r, "glyph") and type(r.glyph).__name__ == glyph]


def test_snapshot_converts_to_mm_and_marks_axles():
    x = np.linspace(-150.0, 50.0, 801)
    u = -2e-3 * np.exp(-(x / 20) ** 2)
    axles = np.array([0.0, -2.9, -9.5])
    fig = hv.render(plots.deflection_snapshot(x, u, axles, moving_frame=True), backend="bokeh")
    (line,) = _renderers(fig, "Line")
    np.testing.assert_allclose(line.data_source.data["u_snapshot"], u * 1e3, rtol=1e-6)
    (marks,) = _renderers(fig, "Scatter")
    np.testing.assert_allclose(marks.data_source.data["x_prime"], axles, rtol=1e-6)
    # thin vertical ticks, not filled triangles that merge into a bar at 2.9 m axle spacing
    assert marks.glyph.marker == "dash"
    assert marks.glyph.angle == pytest.approx(np.pi / 2)
    assert marks.glyph.line_width <= 2
    # grey ticks beneath the curve: on the Live tab's ~1,300 m axis a bogie's axles share a
    # pixel, and black ticks drawn over the curve hid the deflection under the train
    assert marks.level == "underlay" and line.level == "glyph"
    assert marks.glyph.line_color != "black" and marks.glyph.line_alpha < 1
    assert fig.xaxis.axis_label == "Distance from the leading axle (m)"
    assert fig.yaxis.axis_label == "Displacement (up +) (mm)"


def test_decimation_bounds_points_and_keeps_exact_extremes():
    x = np.arange(10001.0)
    y = np.sin(x / 50.0)
    y[4321] = -3.0  # a one-sample spike a stride would miss
    xs, ys = plots.decimate(x, y, max_points=2000)
    assert xs.size <= 2002 and xs[0] == 0 and np.all(ys == y[xs.astype(int)])
    assert ys.min() == -3.0 and ys.max() == y.max()
    assert np.all(np.diff(xs) > 0)


def test_history_and_spectrum_axes_are_distinct_dimensions():
    t = np.linspace(0, 2, 200)
    h = plots.history(t, 1e-3 * np.sin(t), x_obs=218.0)
    s = plots.spectrum(np.linspace(0, 50, 101), np.ones(101) * 1e-4, f_max=30.0)
    fh, fs = hv.render(h, backend="bokeh"), hv.render(s, backend="bokeh")
    assert fh.xaxis.axis_label == "Time (s)" and fs.xaxis.axis_label == "Frequency (Hz)"
    (ls,) = _renderers(fs, "Line")
    assert ls.data_source.data["f"].max() == pytest.approx(30.0)  # cut at f_max
    np.testing.assert_allclose(ls.data_source.data["amplitude"], 0.1, rtol=1e-6)
    names = {d.name for el in (h, s) for d in el.kdims + el.vdims}
    assert names == {"t", "u_history", "f", "amplitude"}


def test_nice_ceiling_is_the_next_round_number_above_the_peak_with_its_margin():
    for value in np.geomspace(3.7e-6, 4.2e3, 97):  # 9 decades, every mantissa met
        top = plots.nice_ceiling(value)
        target = value * 1.05
        assert top >= target, value
        exponent = np.floor(np.log10(top * (1 + 1e-12)))
        mantissa = top / 10.0 ** exponent
        assert min(abs(mantissa - m) for m in plots.NICE_MANTISSAS) < 1e-9 * mantissa, value
        # the smallest such number: the round number below it is under the target
        below = [m * 10.0 ** e for e in (exponent - 1, exponent) for m in plots.NICE_MANTISSAS
                 if m * 10.0 ** e < top * (1 - 1e-9)]
        assert max(below) < target, value
        assert top <= target * 4 / 3 * (1 + 1e-9), value  # neighbours ≤ a third apart (3 → 4)


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_nice_ceiling_has_no_round_bound_for_a_non_positive_or_non_finite_peak(value):
    assert plots.nice_ceiling(value) is None


def test_spectrum_axis_runs_from_zero_to_a_round_number_that_a_small_change_keeps():
    f = np.linspace(0, 50, 101)
    shape = np.exp(-((f - 8.0) / 3.0) ** 2)
    ranges = []
    for peak_mm in (0.171, 0.175, 0.179):  # a few per cent: about one speed step
        fig = hv.render(plots.spectrum(f, shape * peak_mm * 1e-3), backend="bokeh")
        ranges.append((fig.y_range.start, fig.y_range.end))
    assert ranges == [(0.0, 0.2)] * 3  # the same axis and ticks: no re-layout in the page
    fig = hv.render(plots.spectrum(f, shape * 0.25e-3), backend="bokeh")
    assert (fig.y_range.start, fig.y_range.end) == (0.0, 0.3)  # the peak crossed 0.2/1.05
    # no peak (the empty placeholder): HoloViews' own range
    flat = hv.render(plots.spectrum([0.0, 1.0], [0.0, 0.0]), backend="bokeh")
    assert plots.nice_ceiling(0.0) is None and flat.y_range.end != 0.2


def test_dispersion_diagram_log_scale_speed_line_and_modes():
    k = np.linspace(0.05, 3.0, 60)
    f = np.linspace(0.0, 30.0, 31)
    mag = 1e-9 * (1 + np.add.outer(f, k))
    v = 50.0
    c_mode = np.full(f.size, 45.0)
    d = plots.dispersion_diagram(k, f, mag, speed=v, modes=[(f, c_mode, "mode 1")],
                                 wave_speeds={"c_S": 41.0})
    fig = hv.render(d, backend="bokeh")
    (img,) = _renderers(fig, "Image")
    assert isinstance(img.glyph.color_mapper, LogColorMapper)
    assert img.glyph.color_mapper.low > 0
    lines = _renderers(fig, "Line")
    assert len(lines) == 3
    speed = lines[0].data_source.data
    # the speed line is f = v·k/2π
    np.testing.assert_allclose(speed["f"], v * speed["k"] / (2 * np.pi), rtol=1e-6)
    mode = lines[1].data_source.data
    np.testing.assert_allclose(mode["k"], 2 * np.pi * f / 45.0, rtol=1e-6)  # k = 2πf/c
    with pytest.raises(ValueError, match="shape"):
        plots.dispersion_diagram(k, f, mag.T)


def test_speed_curves_mark_current_speed_and_overlay_ledsgaard():
    v = np.array([10.0, 30.0, 50.0, 60.0])
    up = np.array([0.0, 1e-4, 3e-3, 1e-3])
    down = np.array([-4e-3, -4.5e-3, -9e-3, -6e-3])
    daf = (up - down) / (up[0] - down[0])
    lay = plots.speed_curves(v, up, down, daf, current_speed=50.0, ledsgaard=True)
    grid = hv.render(lay, backend="bokeh")
    assert isinstance(grid, GridPlot)
    figs = [child[0] for child in grid.children]
    daf_fig, peak_fig = figs
    (dline,) = _renderers(daf_fig, "Line")
    np.testing.assert_allclose(dline.data_source.data["v"], v * 3.6, rtol=1e-6)
    spans = [r for r in daf_fig.renderers + daf_fig.center if type(r).__name__ == "Span"]
    assert spans and spans[0].location == pytest.approx(180.0)
    scatters = _renderers(peak_fig, "Scatter")
    meas = np.concatenate([s.data_source.data["u_peak"] for s in scatters])
    assert -10.9 in meas and 6.5 in meas and -15.0 in meas
    off = hv.render(plots.speed_curves(v, up, down, daf), backend="bokeh")
    peak_off = off.children[1][0]
    assert all(len(s.data_source.data["u_peak"]) == 0 for s in _renderers(peak_off, "Scatter"))
    # no empty "Ledsgaard measured" legend entries on other sites; shown on Ledsgaard
    assert _visible_legend(peak_off) == ["peak up", "peak down"]
    assert _visible_legend(peak_fig) == ["peak up", "peak down",
                                         "measured (Madshus & Kaynia)",
                                         "measured (thesis)"]


def _visible_legend(fig) -> list[str]:
    (legend,) = fig.legend
    return [item.label.value for item in legend.items if item.visible]


def _legend_outside(fig) -> bool:
    (legend,) = fig.legend
    return legend in fig.right


@pytest.mark.parametrize("make", [
    lambda: plots.peaks_vs_speed([10.0, 50.0], [0.0, 3e-3], [-4e-3, -9e-3]),
    lambda: plots.dispersion_diagram(np.linspace(0.1, 1, 5), np.linspace(0, 10, 4),
                                     np.ones((4, 5)), speed=40.0,
                                     modes=[(np.linspace(0, 10, 4), np.full(4, 45.0), "mode 1")]),
    lambda: plots.measured_traces(),
    lambda: plots.study_family({f"EI = {e} N·m²": pd.DataFrame({"speed": [1.0, 2.0],
                                                              "daf": [1.0, e]})
                                for e in (2.0, 3.0)}),
], ids=["peaks", "dispersion", "measured", "study"])
def test_legends_sit_outside_the_frame(make):
    """A legend inside the frame covered the DAF peak, the peak-up curve and the modal curves."""
    assert _legend_outside(hv.render(make(), backend="bokeh"))


def test_ledsgaard_traces_match_data_md_extremes():
    t70, t185 = plots.ledsgaard_trace(70), plots.ledsgaard_trace(185)
    assert t70["w_mm"].min() == pytest.approx(-6.4, abs=0.05)
    assert t70["w_mm"].max() == pytest.approx(0.05, abs=0.01)
    assert t185["w_mm"].min() == pytest.approx(-10.9, abs=0.05)
    assert t185["w_mm"].max() == pytest.approx(6.5, abs=0.05)
    with pytest.raises(ValueError):
        plots.ledsgaard_trace(100)
    fig = hv.render(plots.measured_traces(), backend="bokeh")
    lines = _renderers(fig, "Line")  # 2 measured + 2 computed + 1 uploaded (empty here)
    assert [len(r.data_source.data["u_measured"]) > 0 for r in lines] == [True, True, False,
                                                                          False, False]


def test_study_family_one_curve_per_value_normalised_labelled_with_parameter_and_unit():
    tabs = {plots.study_label("EI", e * 1e7, "N·m²"):
            pd.DataFrame({"speed": [10.0, 20.0], "daf": [1.0, 1.0 + e]}) for e in (1, 2, 3)}
    fig = hv.render(plots.study_family(tabs, normalise_by=40.0,
                                       reference="c_R,min (softest layer)"), backend="bokeh")
    lines = _renderers(fig, "Line")
    assert len(lines) == 3
    np.testing.assert_allclose(lines[0].data_source.data["v_ratio"], [0.25, 0.5])
    assert fig.xaxis.axis_label == "v / c_R,min (softest layer) (–)"
    assert _visible_legend(fig) == ["EI = 1e+07 N·m²", "EI = 2e+07 N·m²", "EI = 3e+07 N·m²"]
    assert plots.study_label("E factor", 0.5, "–") == "E factor = 0.5"
    assert plots.study_label("h", 1.23456, "m") == "h = 1.23 m"


def test_cs_versus_depth_steps_with_finite_half_space():
    import rail_dyn as rd

    prof = rd.presets.site("ledsgaard")
    fig = hv.render(plots.cs_versus_depth(prof), backend="bokeh")
    (line,) = _renderers(fig, "Line")
    z, cs = line.data_source.data["depth"], line.data_source.data["c_s"]
    thick = [lay.thickness for lay in prof.layers[:-1]]
    tops = np.concatenate([[0.0], np.cumsum(thick)])
    # two points per layer (top, bottom) at that layer's c_S: a step plot
    np.testing.assert_allclose(z[0::2], tops)
    np.testing.assert_allclose(cs[0::2], [lay.cs for lay in prof.layers])
    np.testing.assert_allclose(cs[1::2], cs[0::2])
    assert np.all(np.isfinite(z)) and np.all(np.isfinite(cs))
    assert z[-1] > tops[-1]  # the half-space drawn down to a finite depth
    assert z[-1] == pytest.approx(tops[-1] + max(5.0, tops[-1] / 2))
    assert fig.yaxis.axis_label == "Depth below the surface (m)"
    assert fig.xaxis.axis_label == "Shear-wave speed c_S (m/s)"
    assert fig.y_range.start > fig.y_range.end  # depth increases downward
    (text,) = _renderers(fig, "Text")
    assert "half-space" in text.data_source.data["text"][0]
    assert "nan" not in str(text.data_source.data).lower()
    winkler = hv.render(plots.cs_versus_depth(rd.WinklerFoundation(50e6)), backend="bokeh")
    assert "Winkler" in winkler.title.text
    with pytest.raises(ValueError, match="half_space_depth"):
        plots.cs_versus_depth(prof, half_space_depth=1.0)


def test_hover_values_rounded_with_units():
    fig = hv.render(plots.peaks_vs_speed([10.0, 50.0], [0.0, 3e-3], [-4e-3, -9e-3]),
                    backend="bokeh")
    tips = [t.tooltips for t in fig.tools if type(t).__name__ == "HoverTool"]
    text = str(tips)
    assert "{0.0} km/h" in text and "{0.00} mm" in text


def test_measured_traces_in_train_frame_with_computed_overlay():
    """The Live tab draws the train frame x′ (leading axle 0, axles behind at x′ < 0, the train
    moving towards +x); the stored traces have the axles behind at x > 0: x′ = −x."""
    x70 = plots.ledsgaard_trace(70)
    tf = plots.ledsgaard_trace_train_frame(70)
    np.testing.assert_allclose(tf["x_prime"], -x70["x"])
    # the trace's deepest trough under the leading bogie sits near the leading axle (|x′| < 2 m)
    # and the rest of the train is behind it (x′ < 0)
    assert abs(tf["x_prime"][tf["w_mm"].idxmin()]) < 2.0
    assert np.median(tf["x_prime"]) < 0
    xp = np.linspace(-120.0, 20.0, 500)
    comp = -5e-3 * np.exp(-(xp / 3) ** 2)
    fig = hv.render(plots.measured_traces({185.0: (xp, comp)},
                                          uploaded=(np.array([-1.0, 0.0]),
                                                    np.array([-2.0, -3.0]), "site A")),
                    backend="bokeh")
    lines = {r.name: r for r in _renderers(fig, "Line")}
    data = [r.data_source.data for r in _renderers(fig, "Line")]
    assert len(data) == 5
    np.testing.assert_allclose(data[3]["u_measured"], comp * 1e3, rtol=1e-5,
                               atol=1e-6)  # computed, mm
    np.testing.assert_allclose(data[4]["u_measured"], [-2.0, -3.0])
    assert fig.xaxis.axis_label == "Distance from the leading axle (m)"
    assert _visible_legend(fig) == ["measured 70 km/h", "measured 185 km/h",
                                    "computed 185 km/h", "site A"]
    assert lines  # renderers exist


def test_speed_marks_are_drawn_on_the_overlay_level():
    """The speed marks (the versus-speed plots' VLine, the dispersion map's train-speed line)
    render on Bokeh's overlay level: BokehJS then repaints only a plot's overlay layer when a
    mark moves and its curves stay (a slider move). The curves stay on the primary levels."""
    from rail_dyn.plots import speed_line, speed_marker

    marked = hv.Curve(([50.0, 100.0], [1.0, 2.0])) * speed_marker(25.0)
    fig = hv.render(marked, backend="bokeh")
    spans = [r for r in fig.center + fig.renderers if type(r).__name__ == "Span"]
    assert [s.level for s in spans] == ["overlay"]
    assert {r.level for r in fig.renderers if type(r).__name__ == "GlyphRenderer"} == {"glyph"}

    line = hv.Curve(([0.1, 1.0], [1.0, 2.0]), label="curve") * speed_line(40.0, (0.1, 1.0), 20.0)
    fig = hv.render(line, backend="bokeh")
    levels = {r.name if r.name else i: r.level for i, r in enumerate(fig.renderers)
              if type(r).__name__ == "GlyphRenderer"}
    assert sorted(levels.values()) == ["glyph", "overlay"]


def test_live_plot_curves_keep_their_columns_in_a_dict_and_so_do_their_clones():
    """The live plots' curves are dictionary-backed (plots.COLUMNS): HoloViews' first choice,
    pandas, built a DataFrame per element and per clone of the dashboard's in-place route."""
    from rail_dyn.dashboard.views.inplace import leaves, with_layer_data

    x = np.linspace(-50.0, 50.0, 301)
    speeds = pd.Series(np.linspace(10.0, 90.0, 30))
    elements = [
        plots.deflection_snapshot(x, -1e-3 * np.exp(-(x / 9) ** 2), [0.0, -2.9]),
        plots.history(np.linspace(0, 2, 200), 1e-3 * np.sin(np.linspace(0, 2, 200))),
        plots.spectrum(np.linspace(0, 50, 101), np.ones(101) * 1e-4),
        plots.daf_vs_speed(speeds, 1 + speeds / 100, current_speed=40.0,
                           strain_compatible=pd.DataFrame({"speed": [], "daf": []})),
        plots.peaks_vs_speed(speeds, speeds * 1e-5, -speeds * 2e-5, ledsgaard=True),
        plots.dispersion_diagram(np.linspace(0.1, 2.0, 20), np.linspace(0.0, 30.0, 15),
                                 np.ones((15, 20)), speed=50.0,
                                 wave_speeds={"c_R (half-space)": 60.0}),
    ]
    for el in elements:
        curves = [e for e in leaves(el) if isinstance(e, (hv.Curve, hv.Scatter))]
        assert curves and all(e.interface.datatype == "dictionary" for e in curves), el
        if any(isinstance(e, hv.Image) for e in leaves(el)):
            continue  # (the map's own route: views.live.diagram_with_data)
        clone = with_layer_data(el, [(float(e.data),) if isinstance(e, hv.VLine)
                                     else tuple(e.dimension_values(d) for d in e.dimensions())
                                     for e in leaves(el)])
        assert all(e.interface.datatype == "dictionary" for e in leaves(clone)
                   if isinstance(e, (hv.Curve, hv.Scatter)))
