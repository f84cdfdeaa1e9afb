"""The in-place route of the DAF and peaks plots clones the drawn elements with the numbers of
the plot functions' data functions (``plots.daf_vs_speed_data`` / ``peaks_vs_speed_data``,
``views.inplace.with_layer_data``) instead of building new elements with their options. It
must give exactly what the plot function gives for the new data: the same element types,
groups, labels, dimensions, values and options (HoloViews' plot and style options of every
layer and of the overlay), whatever the drawn element's data were. The same for the
dispersion map's route (``plots.dispersion_diagram_data``, ``views.live.diagram_with_data``),
whose colour range and guides' legend texts are options that follow the data."""

from __future__ import annotations

import functools
import math

import holoviews as hv
import numpy as np
import pandas as pd
import pytest
from bokeh.models import Span

from rail_dyn import plots
from rail_dyn.dashboard.views.inplace import leaves, with_layer_data
from rail_dyn.dashboard.views.live import diagram_with_data, stable_guide_labels, with_options
from rail_dyn.units import ms_to_kmh

hv.extension("bokeh")

SPEEDS_A = np.linspace(10.0, 120.0, 40)  # m/s
SPEEDS_B = np.linspace(12.0, 110.0, 37)


def _table(speeds: np.ndarray, scale: float) -> pd.DataFrame:
    return pd.DataFrame({"speed": speeds, "daf": 1 + scale * np.sin(speeds / 30.0) ** 2,
                         "peak_up": scale * 1e-3 * np.cos(speeds / 20.0),
                         "peak_down": -scale * 2e-3 * (1 + np.sin(speeds / 25.0) ** 2)})


def _options(el) -> dict:
    return {group: hv.Store.lookup_options("bokeh", el, group).kwargs
            for group in ("plot", "style")}


def assert_same_element(a, b) -> None:
    """``a`` and ``b`` draw the same: structure, values and options, layer by layer."""
    assert type(a) is type(b)
    assert _options(a) == _options(b)
    la, lb = leaves(a), leaves(b)
    assert len(la) == len(lb)
    for x, y in zip(la, lb, strict=True):
        assert (type(x), x.group, x.label) == (type(y), y.group, y.label)
        assert [d.name for d in x.dimensions()] == [d.name for d in y.dimensions()]
        assert [(d.label, d.unit) for d in x.dimensions()] == \
            [(d.label, d.unit) for d in y.dimensions()]
        assert _options(x) == _options(y)
        if isinstance(x, hv.VLine):
            np.testing.assert_array_equal(float(x.data), float(y.data))
            continue
        for dim in x.dimensions():
            va, vb = x.dimension_values(dim), y.dimension_values(dim)
            assert va.dtype == vb.dtype, dim.name
            np.testing.assert_array_equal(va, vb, err_msg=dim.name)


def _daf(table, strain, speed=None):
    return (plots.daf_vs_speed(table["speed"], table["daf"], current_speed=speed,
                               strain_compatible=strain),
            plots.daf_vs_speed_data(table["speed"], table["daf"], current_speed=speed,
                                    strain_compatible=strain))


def _peaks(table, strain, ledsgaard, speed=None):
    kw = dict(current_speed=speed, ledsgaard=ledsgaard, strain_compatible=strain)
    return (plots.peaks_vs_speed(table["speed"], table["peak_up"], table["peak_down"], **kw),
            plots.peaks_vs_speed_data(table["speed"], table["peak_up"], table["peak_down"],
                                      **kw))


STRAINS = [None, pd.DataFrame({"speed": [], "daf": [], "peak_up": [], "peak_down": []}),
           _table(SPEEDS_B[::3], 0.5)]


@pytest.mark.parametrize("strain", range(len(STRAINS)))
@pytest.mark.parametrize("speed", [None, 50.0])
def test_daf_clone_with_new_data_equals_the_plot_function(strain, speed):
    old_strain = STRAINS[strain] if strain != 2 else _table(SPEEDS_A[::4], 2.0)
    drawn, _ = _daf(_table(SPEEDS_A, 3.0), old_strain)
    fresh, layers = _daf(_table(SPEEDS_B, 5.0), STRAINS[strain], speed)
    new = with_layer_data(drawn, layers)
    assert_same_element(new, fresh)
    assert not np.array_equal(leaves(new)[0].dimension_values(1),
                              leaves(drawn)[0].dimension_values(1))  # new numbers shown


@pytest.mark.parametrize("strain", range(len(STRAINS)))
@pytest.mark.parametrize("ledsgaard", [False, True])
def test_peaks_clone_with_new_data_equals_the_plot_function(strain, ledsgaard):
    drawn, _ = _peaks(_table(SPEEDS_A, 3.0), STRAINS[strain], not ledsgaard)
    fresh, layers = _peaks(_table(SPEEDS_B, 5.0), STRAINS[strain], ledsgaard, 40.0)
    assert_same_element(with_layer_data(drawn, layers), fresh)


def test_another_number_of_layers_is_declined():
    drawn, _ = _daf(_table(SPEEDS_A, 3.0), None)  # Curve, Scatter, VLine
    _, layers = _daf(_table(SPEEDS_B, 5.0), STRAINS[2])  # one layer more
    assert with_layer_data(drawn, layers) is None


def test_the_check_sees_a_wrong_clone():
    """The comparison above is not vacuous: layers given in the wrong order, or an element
    with other options, are told apart."""
    drawn, _ = _peaks(_table(SPEEDS_A, 3.0), None, False)
    fresh, layers = _peaks(_table(SPEEDS_B, 5.0), None, False)
    swapped = [layers[1], layers[0], *layers[2:]]
    with pytest.raises(AssertionError):
        assert_same_element(with_layer_data(drawn, swapped), fresh)
    recoloured = drawn.clone([leaves(drawn)[0].opts(color="green"), *leaves(drawn)[1:]])
    with pytest.raises(AssertionError):
        assert_same_element(with_layer_data(recoloured, layers), fresh)


def _normalised(options: dict) -> dict:
    """Options with each hook as (function, arguments): a ``functools.partial`` (the guides'
    legend texts) compares by identity."""
    out = {}
    for group, kw in options.items():
        kw = dict(kw)
        if "hooks" in kw:
            kw["hooks"] = [(h.func, h.args, tuple(sorted(h.keywords.items())))
                           if isinstance(h, functools.partial) else h for h in kw["hooks"]]
        out[group] = kw
    return out


def _site(seed: int, n_k: int, n_f: int, guides: dict) -> dict:
    rng = np.random.default_rng(seed)
    k = np.linspace(0.05, 4.0 + seed, n_k)
    f = np.linspace(0.0, 30.0 + seed, n_f)
    fm = np.linspace(2.0, 25.0, 12)
    modes = [(fm, 40.0 + 5 * seed + 2 * fm, "mode 1"), (fm, 60.0 + seed + fm, "mode 2")]
    return dict(k=k, f=f, magnitude=rng.uniform(1e-10, 10 ** -(6 + seed / 10), (n_f, n_k)),
                modes=modes, wave_speeds=guides)


def test_diagram_clone_with_new_data_equals_the_plot_function():
    """A new site's map (other grid, bounds, colour range, modal curves, guide values) from
    clones of the drawn diagram equals the diagram built afresh, options included (the colour
    range, the guides' legend texts with their km/h values)."""
    a = _site(0, 60, 40, {"c_P": 300.0, "c_S": 41.0, "c_R": 38.5})
    b = _site(1, 64, 44, {"c_P": 320.0, "c_S": 47.3, "c_R": 44.0})
    drawn = stable_guide_labels(plots.dispersion_diagram(**a))
    fresh = stable_guide_labels(plots.dispersion_diagram(**b))
    new = diagram_with_data(drawn, plots.dispersion_diagram_data(**b))
    assert new is not None
    assert _normalised(_options(new)) == _normalised(_options(fresh))
    la, lb = leaves(new), leaves(fresh)
    assert len(la) == len(lb) == 1 + 2 + 3
    for x, y in zip(la, lb, strict=True):
        assert (type(x), x.group, x.label) == (type(y), y.group, y.label)
        assert [d.name for d in x.dimensions()] == [d.name for d in y.dimensions()]
        assert _normalised(_options(x)) == _normalised(_options(y))
        for i in range(len(x.dimensions())):
            np.testing.assert_array_equal(x.dimension_values(i), y.dimension_values(i))
    assert la[0].bounds.lbrt() == lb[0].bounds.lbrt()
    np.testing.assert_array_equal(la[0].dimension_values(2, flat=False),
                                  lb[0].dimension_values(2, flat=False))
    # the guides' legend texts say the new values (the hook's argument)
    texts = [h.args[0] for el in la[3:]
             for h in hv.Store.lookup_options("bokeh", el, "plot").kwargs["hooks"]
             if isinstance(h, functools.partial)]
    assert texts == [f"{n} = {ms_to_kmh(c):.0f} km/h" for n, c in b["wave_speeds"].items()]
    assert _normalised(_options(la[0])) != _normalised(_options(leaves(drawn)[0]))  # clim


def test_a_diagram_with_other_curves_is_declined():
    a = _site(0, 60, 40, {"c_P": 300.0, "c_S": 41.0, "c_R": 38.5})
    drawn = stable_guide_labels(plots.dispersion_diagram(**a))
    fewer = dict(a, modes=a["modes"][:1])
    assert diagram_with_data(drawn, plots.dispersion_diagram_data(**fewer)) is None
    renamed = dict(a, wave_speeds={"c_P": 300.0, "c_S": 41.0, "c_Love": 38.5})
    assert diagram_with_data(drawn, plots.dispersion_diagram_data(**renamed)) is None


def test_an_in_place_sweep_update_does_not_resend_a_nan_mark():
    """The DAF and peaks overlays carry a VLine at NaN (the live speed marks are other layers).
    Bokeh compares NaN != NaN, so setting NaN again sent a property change on every layer
    edit; the in-place update now leaves it (and still draws the new sweep in place)."""
    from test_edit_path import _edits
    from test_inplace import Drawn

    from rail_dyn.dashboard.views import inplace

    res = _edits()[1:]  # three edited sites (no Ledsgaard measurements: one structure)
    live = Drawn(res[0], in_place=True)
    live.show(res[1])
    figs = [inplace.drawn_plots(live.view.panes[n])[0].handles["plot"] for n in ("daf", "peaks")]
    nan_spans = {s.id for fig in figs for s in fig.select({"type": Span})
                 if isinstance(s.location, float) and math.isnan(s.location)}
    sources = {r.data_source.id for fig in figs for r in fig.renderers
               if hasattr(r, "data_source")}
    assert len(nan_spans) == 2
    events = []
    live.doc.on_change(events.append)
    live.show(res[2])
    changed = {(e.model.id, getattr(e, "attr", None)) for e in events if hasattr(e, "model")}
    assert not {(sid, "location") for sid in nan_spans} & changed
    assert {sid for sid, _ in changed} & sources  # the new sweep was sent (in place)
    assert all(isinstance(s.location, float) and math.isnan(s.location)
               for fig in figs for s in fig.select({"type": Span}) if s.id in nan_spans)


def _moving_result(speed: float, n: int, shift: float):
    """A stand-in for a moving Result: what plots.snapshot_from_result reads."""
    x = np.linspace(-600.0, 400.0, n)
    from types import SimpleNamespace
    train = SimpleNamespace(positions=np.array([0.0, 2.9, 17.7, 20.6]) + shift)
    return SimpleNamespace(is_moving=True, speed=speed, profile_x=x,
                           profile=-1e-3 * (1 + speed / 50) * np.exp(-((x + 10) / 30) ** 2),
                           train=train)


@pytest.mark.parametrize("n_new", [5001, 3000])  # decimated (another step) or not
def test_snapshot_clone_with_new_data_and_title_equals_the_plot_function(n_new):
    drawn = plots.snapshot_from_result(_moving_result(40.0, 4001, 0.0), title="at 144 km/h")
    before = {id(el): _options(el) for el in [drawn, *leaves(drawn)]}
    new = _moving_result(55.0, n_new, 1.0)
    clone = plots.titled(with_layer_data(drawn, plots.snapshot_from_result_data(new)),
                         "at 198 km/h")
    assert_same_element(clone, plots.snapshot_from_result(new, title="at 198 km/h"))
    # the drawn element keeps its own title and options (the clone's title is its own)
    assert {id(el): _options(el) for el in [drawn, *leaves(drawn)]} == before
    assert hv.Store.lookup_options("bokeh", drawn, "plot").kwargs["title"] == "at 144 km/h"


def _case_result(peak_m: float, n: int, x_obs: float):
    """A stand-in for a moving Result: what plots.history_from_result and
    spectrum_from_result read."""
    from types import SimpleNamespace

    t = np.linspace(0.0, 4.0, n)
    f = np.linspace(0.0, 60.0, n // 2)
    hist = -peak_m * np.exp(-((t - 2.0) / 0.3) ** 2)
    amp = peak_m * 0.2 * np.exp(-((f - 9.0) / 4.0) ** 2)
    return SimpleNamespace(history_t=t, history=hist, observation_x=x_obs,
                           spectrum=lambda: (f, amp))


CASES = [  # (drawn, new): the same axis and title; another title; the spectrum's axis steps;
    # its peak vanishes (HoloViews' own range); decimated or not
    ((1.0e-3, 4001, 0.0), (1.01e-3, 3001, 0.0)),
    ((1.0e-3, 4001, 0.0), (1.0e-3, 4001, 218.0)),
    ((1.0e-3, 3001, 0.0), (1.6e-3, 5001, 0.0)),
    ((1.0e-3, 3001, 0.0), (0.0, 3001, 0.0)),
]


@pytest.mark.parametrize(("old", "new"), CASES)
def test_history_and_spectrum_clones_with_their_options_equal_the_plot_functions(old, new):
    """The history and spectrum take new numbers by cloning (their data functions) and the
    options that follow the data (the history's title, the spectrum's round axis) set only
    where they changed: the result equals the plot function's for the new data, and the drawn
    element keeps its own options."""
    f_max = 40.0
    drawn_r, new_r = _case_result(*old), _case_result(*new)
    for make, data, opts in (
            (plots.history_from_result, plots.history_from_result_data,
             lambda r, _: {"title": plots.history_title(r.observation_x)}),
            (functools.partial(plots.spectrum_from_result, f_max=f_max),
             functools.partial(plots.spectrum_from_result_data, f_max=f_max),
             lambda _, layers: plots.spectrum_limits(layers))):
        drawn = make(drawn_r)
        before = _options(drawn)
        layers = data(new_r)
        clone = with_options(with_layer_data(drawn, layers), drawn, opts(new_r, layers))
        assert_same_element(clone, make(new_r))
        assert _options(drawn) == before
    top = plots.spectrum_limits(plots.spectrum_from_result_data(new_r, f_max=f_max))["ylim"]
    assert (math.isnan(top[1]) if new[0] == 0.0 else top[0] == 0.0 and top[1] > 0)


def test_with_options_sets_only_what_changed():
    drawn = plots.spectrum(np.linspace(0, 50, 101), 1e-4 * np.hanning(101))
    (line,) = plots.spectrum_data(np.linspace(0, 50, 101), 1.02e-4 * np.hanning(101))
    clone = with_layer_data(drawn, [line])
    same = with_options(clone, drawn, plots.spectrum_limits([line]))
    assert same is clone and same.id == drawn.id  # the same round axis: no new options
    other = with_options(with_layer_data(drawn, [line]), drawn, {"ylim": (0.0, 0.5)})
    assert other.id != drawn.id
    assert hv.Store.lookup_options("bokeh", other, "plot").kwargs["ylim"] == (0.0, 0.5)
    assert hv.Store.lookup_options("bokeh", drawn, "plot").kwargs["ylim"] == (0.0, 0.12)
