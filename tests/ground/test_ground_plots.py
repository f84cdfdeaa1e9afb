"""HoloViews plots of the ground results (rail_dyn.ground.plots): element structure, symmetric
diverging colour limits, axles, Mach lines only above the wave speed and at arcsin(c/v)."""

import math
import warnings

import holoviews as hv
import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.ground import ground_response
from rail_dyn.ground import plots as gp
from rail_dyn.ground.receivers import receiver_spectra, receiver_table
from rail_dyn.solvers.moving import MovingSolverWarning

hv.extension("bokeh")

CLAY = rd.presets.site("homogeneous_clay")
C_R = CLAY.wave_speeds()[0].cr
MODEL1 = rd.presets.track("model1")
X2000 = rd.trains.x2000("axle")


def _g(v, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingSolverWarning)
        return ground_response(CLAY, MODEL1, X2000, v, y=np.linspace(0, 40, 21), **kw)


def test_field_image_is_mirrored_symmetric_and_has_axles():
    g = _g(0.8 * C_R)
    ov = gp.field_image(g, CLAY)
    img = ov.get(0)
    assert isinstance(img, hv.Image)
    z = img.dimension_values(2, flat=False)
    assert z.shape == (41, 256)                       # 21 distances mirrored to 41 rows
    assert np.allclose(z, z[::-1], atol=1e-6 * np.abs(z).max())
    lo, hi = img.opts.get().kwargs["clim"]
    assert lo == -hi and hi == pytest.approx(np.abs(g.values).max() * 1e3, rel=1e-5)
    assert img.opts.get().kwargs["cmap"] == "RdBu_r"
    axles = ov.get(1)
    assert isinstance(axles, hv.Scatter) and len(axles) == X2000.n_axles
    assert len(ov) == 2                               # subcritical: no Mach line


def test_mach_lines_drawn_for_exceeded_wave_speeds_at_arcsin_c_over_v():
    lay = CLAY.layers[0]
    v = 0.5 * (lay.cs + lay.cp)                       # above c_R and c_S, below c_P
    ov = gp.field_image(_g(v), CLAY)
    paths = [el for el in ov if isinstance(el, hv.Curve)]
    assert [p.label[0] for p in paths] == ["R", "S"]
    for p, c in zip(paths, (lay.cr, lay.cs), strict=True):
        xs, ys = p.dimension_values(0), p.dimension_values(1)
        assert (xs[1], ys[1]) == (0.0, 0.0)                  # from the leading axle, backwards
        assert xs[2] < 0 and ys[2] == -ys[0] > 0
        angle = math.degrees(math.atan2(ys[2], -xs[2]))
        assert angle == pytest.approx(math.degrees(math.asin(c / v)), abs=1e-6)
    # each Mach line has a legend entry (an hv.Path had none)
    fig = hv.renderer("bokeh").get_plot(ov).state
    labels = [item.label.value for legend in fig.legend for item in legend.items]
    assert [lab[0] for lab in labels if lab[0] in "RS"] == ["R", "S"]


def test_receiver_plots_and_ppv_versus_distance():
    g = _g(1.2 * C_R, quantity="velocity")
    hs = [g.history(d) for d in (5.0, 20.0)]
    ov = gp.receiver_histories(hs)
    assert len(ov) == 2 and ov.get(0).vdims[0].unit == "mm/s"
    assert np.abs(ov.get(0).dimension_values(1)).max() == pytest.approx(
        np.abs(hs[0].values).max() * 1e3, rel=1e-5)
    tab = receiver_table(g, [0.0, 10.0, 30.0])
    pv = gp.ppv_vs_distance(tab)
    assert np.allclose(pv.get(0).dimension_values(1), tab["ppv_m_s"] * 1e3)
    bl = gp.band_levels(receiver_spectra(g, [10.0, 30.0]))
    assert len(bl) == 2
    # empty inputs keep the structure
    assert isinstance(gp.receiver_histories([]), hv.Overlay)
    assert isinstance(gp.ppv_vs_distance(tab.iloc[:0]), hv.Overlay)


def test_plots_render_with_bokeh_and_physics_imports_no_plotting_library():
    import subprocess
    import sys

    g = _g(1.2 * C_R)
    fig = hv.render(gp.field_image(g, CLAY), backend="bokeh")
    assert fig is not None
    code = ("import sys, rail_dyn, rail_dyn.ground, rail_dyn.ground.receivers; "
            "rail_dyn.ground_response; "
            "bad = [m for m in ('holoviews', 'panel', 'bokeh', 'matplotlib') if m in sys.modules]; "
            "assert not bad, bad")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def _legends(fig) -> dict[str, list]:
    """The figure's legends that list something, by Bokeh side panel."""
    from bokeh.models import Legend

    return {side: [m for m in getattr(fig, side) if isinstance(m, Legend) and m.items]
            for side in ("center", "above", "below", "left", "right")}


def _labels(legend) -> list[str]:
    return [item.label.value for item in legend.items]


def test_every_ground_legend_sits_below_the_frame_not_over_the_data():
    """Issue 9: the field's legend covered the wave train, the receivers' legend the velocity
    coda, the PPV legend the curves. Rendered with Bokeh, each legend is in the panel below the
    frame (none in ``center``, the data area), in rows, its entries all listed."""
    lay = CLAY.layers[0]
    g = _g(0.5 * (lay.cs + lay.cp), quantity="velocity")  # Mach lines of R and S
    distances = [0.0, 2.5, 5.0, 10.0, 20.0, 40.0, 80.0]
    table = receiver_table(g, distances)
    plots = {
        "field": (gp.field_image(g, CLAY), ["axles", "R", "S"]),
        "histories": (gp.receiver_histories([g.history(d) for d in distances]),
                      [f"y = {d:g} m" for d in distances]),
        "ppv": (gp.ppv_vs_distance(table), ["PPV", "max 1 s running RMS"]),
        "bands": (gp.band_levels(receiver_spectra(g, [10.0, 30.0])), ["y = 10 m", "y = 30 m"]),
    }
    for name, (overlay, want) in plots.items():
        legends = _legends(hv.render(overlay, backend="bokeh"))
        assert not legends["center"], f"{name}: a legend inside the frame covers the data"
        assert [side for side, found in legends.items() if found] == ["below"], name
        (legend,) = legends["below"]
        labels = _labels(legend)
        assert [lab[:len(w)] for lab, w in zip(labels, want, strict=True)] == want, name
        assert legend.orientation == "horizontal" and legend.margin == 0, name
        assert legend.spacing == gp.LEGEND_SPACING, name
    # seven receivers: wrapped into rows of five rather than one row cut off at the plot's edge
    (legend,) = _legends(hv.render(plots["histories"][0], backend="bokeh"))["below"]
    assert legend.ncols == gp.RECEIVER_LEGEND_COLUMNS == 5
