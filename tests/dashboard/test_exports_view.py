"""The Export card and report of a real store result (no server)."""

from __future__ import annotations

import re

import pandas as pd
import pytest
from fakes import wait

from rail_dyn.dashboard.state import DashboardState
from rail_dyn.dashboard.store import DataStore
from rail_dyn.dashboard.views.exports import ExportsCard


@pytest.fixture(scope="module")
def card():
    st = DashboardState(speed_kmh=185.0)
    store = DataStore(st)
    wait(lambda: store.result is not None and not store.busy)
    yield ExportsCard(store=store)
    store.close()


def test_csv_downloads_have_plotted_and_si_units(card):
    sweep = pd.read_csv(card.csv("speed_sweep"))
    assert {"speed_kmh", "speed_m_s", "peak_up_mm", "peak_up_m", "daf"} <= set(sweep.columns)
    res = card.store.result
    assert sweep["speed_m_s"].tolist() == res.sweep["speed"].tolist()
    snap = pd.read_csv(card.csv("snapshot"))
    assert list(snap.columns) == ["x_prime_m", "displacement_mm", "displacement_m"]


def test_toml_round_trip_keeps_the_typed_kmh_exactly(card):
    st = card.store.state
    st.speed_kmh = 123.456789
    text = card.toml().getvalue()
    assert "speeds_kmh = [123.456789]" in text
    st.speed_kmh = 70.0
    card.load(text.encode(), "s.toml")
    assert st.speed_kmh == 123.456789
    assert not card.alert.visible
    card.load(b"speeds_kmh = [1]\n[site]\npreset = 'nowhere'\n", "bad.toml")
    assert card.alert.visible and "bad.toml" in card.alert.object
    assert st.speed_kmh == 123.456789  # unchanged
    card.load(b"x" * 1_000_001, "big.toml")
    assert "larger than 1 MB" in card.alert.object


def test_report_holds_inputs_verdict_every_plot_and_version(card):
    wait(lambda: card.store.result is not None and not card.store.busy
         and card.store.result.fingerprint == card.store.inputs.fingerprint)
    text = card.report().getvalue().decode()
    res = card.store.result
    assert res.fingerprint in text
    assert "Critical speed of this site" in text
    assert text.count('class="rd-plot"') == 7  # deflection … dispersion, c_S versus depth
    visible = re.sub(r"<script.*?</script>", "", text, flags=re.S)  # what a reader sees
    assert "layer 5" in visible and "half-space" in visible
    assert "nan" not in visible.lower()
    assert not re.search(r'(src|href)="(https?:|//|static/)', visible)
    from rail_dyn import __version__

    assert f"rail_dyn {__version__}" in visible
