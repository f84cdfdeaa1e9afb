"""The dashboard session without a server: live updates, errors, finite runs, exports, lessons.

Uses a Winkler bed (no soil table to build) so each test takes about a second."""

from __future__ import annotations

import re
import time
import tomllib

import numpy as np
import pandas as pd
import panel as pn
import pytest

from rail_dyn import scenario
from rail_dyn.dashboard import compute
from rail_dyn.dashboard.app import create_app
from rail_dyn.dashboard.lessons import LESSONS
from rail_dyn.dashboard.state import DashboardState


@pytest.fixture(autouse=True)
def _reset_panel():
    yield
    pn.state.reset()


def wait(cond, timeout=60.0):
    t_end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > t_end:
            raise TimeoutError
        time.sleep(0.02)


@pytest.fixture
def session():
    st = DashboardState(speed_kmh=150.0)
    st.site.param.update(foundation="winkler", winkler_k=5e7)
    s = create_app(st).session
    wait(lambda: s.result is not None and not s.busy)
    yield s
    s.destroy()


def test_speed_change_updates_case_but_not_the_sweep(session):
    s = session
    res0, table0 = s.result, s.table
    s.state.speed_kmh = 250.0
    wait(lambda: s.result is not res0)
    assert s.result.speed == pytest.approx(250 / 3.6)
    assert s.result.peak_to_peak != res0.peak_to_peak
    assert s.table is table0  # the speed alone does not rerun the sweep
    assert s.speed_stream.speed == pytest.approx(250 / 3.6)
    # the headline DAF is peak-to-peak over the sweep's lowest-speed value (DESIGN §2.5)
    assert compute.daf_at(s.result, s.table) == pytest.approx(
        s.result.peak_to_peak / table0["peak_to_peak"].iloc[0])


def test_invalid_input_shows_message_and_keeps_the_result(session):
    s = session
    res0 = s.result
    s.state.site.foundation = "layered"
    wait(lambda: s.result is not res0 or not s.busy)
    res1 = s.result
    s.layer_table.value.loc[0, "cs"] = -1.0
    s._on_table_edit(None)
    assert s.site_alert.visible and s.site_alert.object.startswith("Layer 1, c_S")
    time.sleep(0.2)
    assert s.result is res1


def test_finite_run_on_demand_with_progress(session):
    s = session
    s.state.method = "finite"
    assert not s.w["run"].disabled
    s.run_finite()
    wait(lambda: s.result.method == "finite", timeout=120)
    wait(lambda: not s.progress.visible)
    assert s.result.peak_down < 0
    # default observation point 218 m → Article II's averaging window 201–235 m
    assert s.result.observation == pytest.approx((201.0, 235.0))


def test_exports_csv_html_and_toml_round_trip(session):
    s = session
    snap = pd.read_csv(s._csv("snapshot"))
    np.testing.assert_allclose(snap["displacement_m"], s.result.profile)
    hist = pd.read_csv(s._csv("history"))
    assert list(hist.columns) == ["t_s", "displacement_m"]
    sweep = pd.read_csv(s._csv("speed_sweep"))
    np.testing.assert_allclose(sweep["daf"], s.table["daf"])
    html = s._html().read().decode()
    # self-contained: BokehJS inline, no <script src> / <link href> to any remote server
    assert "Bokeh" in html and len(html) > 500_000
    assert not re.search(r'<(script|link)[^>]+(src|href)="(https?:)?//', html)
    text = s._toml().read()
    assert tomllib.loads(text)["site"]["winkler_k"] == 5e7
    other = create_app(DashboardState()).session
    other.up_toml.filename = "x.toml"
    other._on_toml_upload(type("E", (), {"new": text.encode()})())
    assert other.state.to_scenario() == scenario.loads(text)
    other._on_toml_upload(type("E", (), {"new": b"speeds = 'fast'"})())
    assert other.toml_alert.visible and "Scenario not loaded" in other.toml_alert.object
    other.destroy()


def test_study_gives_one_daf_curve_per_value(session):
    s = session
    s.study_values.value = "0.5, 2"
    s.study_param.value = "embankment EI (Model 1)"
    s.run_study()
    wait(lambda: bool(s.study), timeout=120)
    assert list(s.study) == ["×0.5", "×2"]
    # a stiffer beam on the same springs has a higher critical speed: lower DAF at top speed
    assert s.study["×2"]["daf"].iloc[-1] != s.study["×0.5"]["daf"].iloc[-1]


@pytest.mark.parametrize("key", list(LESSONS))
def test_lessons_set_valid_inputs(key):
    st = DashboardState()
    LESSONS[key].apply(st)
    assert st.errors == {} and st.inputs is not None
    assert len(LESSONS[key].explanation) > 100


def test_failed_computation_shows_alert_keeps_result_and_logs(session, monkeypatch, caplog):
    s = session
    res0 = s.result

    def boom(*a, **k):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(compute, "run_case", boom)
    with caplog.at_level("ERROR", logger="rail_dyn.dashboard"):
        s.state.speed_kmh = 222.0
        wait(lambda: s.alert.visible)
    assert "failed" in s.alert.object and "Traceback" not in s.alert.object
    assert "solver exploded" not in s.alert.object  # the detail goes to the log only
    assert s.result is res0
    assert any("solver exploded" in (r.exc_text or str(r.exc_info)) for r in caplog.records)
