"""Data exports: CSV in the plotted units with SI beside them; TOML in the typed km/h."""

from __future__ import annotations

import io

import numpy as np
import pandas as pd
import pytest

import rail_dyn as rd
from rail_dyn import scenario as sc
from rail_dyn.dashboard import datasets
from rail_dyn.dashboard.scenario_file import dumps_kmh, loads_kmh
from rail_dyn.units import kmh_to_ms


@pytest.fixture(scope="module")
def clay_case():
    soil = rd.presets.site("homogeneous_clay")
    track = rd.presets.track("model1")
    train = rd.trains.x2000("bogie")
    res = rd.simulate(soil, track, train, kmh_to_ms(120.0), method="moving")
    sweep = rd.speed_sweep(soil, track, train, kmh_to_ms(np.array([60.0, 120.0, 170.0])))
    return res, sweep


def test_csv_has_plotted_units_and_si_columns(clay_case):
    res, sweep = clay_case
    tabs = datasets.plotted_datasets(res, sweep)
    assert set(tabs) == {"snapshot", "history", "spectrum", "speed_sweep"}
    snap = tabs["snapshot"]
    assert list(snap.columns) == ["x_prime_m", "displacement_mm", "displacement_m"]
    np.testing.assert_allclose(snap["displacement_mm"], res.profile * 1e3)
    np.testing.assert_array_equal(snap["displacement_m"], res.profile)
    sw = tabs["speed_sweep"]
    np.testing.assert_allclose(sw["speed_kmh"], [60.0, 120.0, 170.0])
    np.testing.assert_allclose(sw["peak_down_mm"], sweep["peak_down"] * 1e3)
    np.testing.assert_array_equal(sw["speed_m_s"], sweep["speed"])
    np.testing.assert_array_equal(sw["daf"], sweep["daf"])
    # the CSV text reads back to the same SI numbers
    back = pd.read_csv(io.StringIO(datasets.csv_text(sw)))
    np.testing.assert_array_equal(back["peak_up_m"], sweep["peak_up"])
    hist = tabs["history"]
    assert list(hist.columns) == ["t_s", "displacement_mm", "displacement_m"]
    assert list(tabs["spectrum"].columns) == ["f_Hz", "amplitude_mm_s", "amplitude_m_s"]


def test_study_table_has_case_column(clay_case):
    _, sweep = clay_case
    tab = datasets.study_table({"EI = 8e+07 N·m²": sweep, "EI = 1.6e+08 N·m²": sweep})
    assert len(tab) == 2 * len(sweep)
    assert set(tab["case"]) == {"EI = 8e+07 N·m²", "EI = 1.6e+08 N·m²"}
    assert "speed_kmh" in tab.columns and "speed_m_s" in tab.columns


@pytest.mark.parametrize("kmh", [185.0, 70.0, 0.1 + 0.2, 123.456789, 333.3])
def test_toml_keeps_typed_kmh_exactly(kmh):
    scen = sc.Scenario(site=sc.SiteSpec(preset="ledsgaard"), speeds=(kmh_to_ms(kmh),))
    text = dumps_kmh(scen, [kmh])
    assert f"speeds_kmh = [{kmh!r}]" in text
    assert "speeds =" not in text
    back, typed = loads_kmh(text)
    assert typed == (kmh,)  # exactly what was typed
    assert back.site == scen.site and back.track == scen.track
    assert back.speeds[0] == pytest.approx(scen.speeds[0], rel=1e-15)


def test_toml_without_typed_speed_is_canonical_si_and_errors_name_the_key():
    scen = sc.Scenario(site=sc.SiteSpec(preset="ledsgaard"), speeds=(20.0,))
    text = dumps_kmh(scen, None)
    assert "speeds = [20.0]" in text
    _, typed = loads_kmh(text)
    assert typed == pytest.approx((72.0,))
    with pytest.raises(sc.ScenarioError, match="speeds_kmh"):
        loads_kmh(text.replace("speeds = [20.0]", "speeds_kmh = [-3.0]"))


def test_an_si_speed_reads_back_as_its_short_km_h_value():
    """120 km/h written in SI (33.333333333333336 m/s) shows as 120 km/h (not
    120.00000000000001), and the engine still gets exactly the file's m/s speed; a speed with no
    short km/h form keeps its full conversion."""
    from rail_dyn.dashboard.state import DashboardState
    from rail_dyn.units import ms_to_kmh

    base = DashboardState().to_scenario()
    for v_ms, kmh in ((kmh_to_ms(120.0), 120.0), (kmh_to_ms(160.0), 160.0),
                      (44.4444, float(ms_to_kmh(44.4444)))):
        text = sc.dumps_dict({**base.to_dict(), "speeds": [v_ms]})
        _, speeds = loads_kmh(text)
        assert speeds == (kmh,)
        assert kmh_to_ms(speeds[0]) == v_ms
    assert float(ms_to_kmh(kmh_to_ms(120.0))) != 120.0  # the case this guards
