"""Dashboard state classes without a server (param only)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from rail_dyn import presets
from rail_dyn.dashboard.state import (
    CUSTOM,
    DashboardState,
    InputError,
    SiteState,
    TrainState,
    frame_to_profile,
    parse_train_csv,
    profile_to_frame,
)
from rail_dyn.soil.layers import SoilInputError, rayleigh_ratio
from rail_dyn.soil.winkler import WinklerFoundation


@pytest.mark.parametrize("mode", ["E–ν", "c_S–c_P"])
def test_table_round_trip_reproduces_preset(mode):
    """profile → table → profile is the identity (both entry modes) for every preset."""
    for name in presets.sites():
        prof = presets.site(name)
        back = frame_to_profile(profile_to_frame(prof, mode), mode, prof.damping)
        for a, b in zip(prof.layers, back.layers, strict=True):
            assert a.thickness == b.thickness
            assert math.isclose(a.E, b.E, rel_tol=1e-10)
            assert math.isclose(a.nu, b.nu, rel_tol=1e-10, abs_tol=1e-12)


def test_wave_speed_table_follows_cs_edit():
    site = SiteState(preset="homogeneous_clay", entry_mode="c_S–c_P")
    ws0 = site.wave_speeds()
    df = site.layers.copy()
    df.loc[0, "cs"] = 2 * df.loc[0, "cs"]
    df.loc[0, "cp"] = 2 * df.loc[0, "cp"]  # same ν, doubled speeds
    site.layers = df
    ws1 = site.wave_speeds()
    assert site.error == ""
    assert site.preset == CUSTOM  # an edit leaves the preset
    np.testing.assert_allclose(ws1["cS_ms"], 2 * ws0["cS_ms"], rtol=1e-12)
    np.testing.assert_allclose(ws1["cR_kmh"], 3.6 * ws1["cR_ms"], rtol=1e-12)
    # c_R/c_S of the Rayleigh equation for ν = 0.3 (DATA.md: 0.927413)
    assert ws1["cR_ms"][0] / ws1["cS_ms"][0] == pytest.approx(0.927413, abs=2e-6)


def test_invalid_edit_names_layer_and_field_and_keeps_last_valid_profile():
    site = SiteState(preset="ledsgaard", entry_mode="c_S–c_P")
    good = site.profile
    site.layers.loc[2, "cs"] = -5.0  # Tabulator edits mutate in place
    site.mark_edited()
    assert site.error.startswith("Layer 3, c_S:")
    assert "> 0" in site.error
    assert site.profile is good
    with pytest.raises(InputError) as info:
        site.soil()
    assert info.value.group == "site"
    site.layers.loc[2, "cs"] = 65.0
    site.mark_edited()
    assert site.error == ""


def test_e_nu_entry_rejects_nu_half():
    site = SiteState(preset="homogeneous_sand", entry_mode="E–ν")
    df = site.layers.copy()
    df.loc[0, "nu"] = 0.5
    site.layers = df
    assert site.error.startswith("Layer 1, ν:")
    assert "incompressible" in site.error


def test_entry_mode_switch_converts_values():
    site = SiteState(preset="homogeneous_peat", entry_mode="E–ν")
    site.entry_mode = "c_S–c_P"
    prof = presets.site("homogeneous_peat")
    assert site.layers.loc[0, "cs"] == pytest.approx(prof.layers[0].cs)
    assert site.error == ""
    assert site.preset == "homogeneous_peat"  # same profile: still the preset


def test_add_and_remove_layers_keep_half_space_last():
    site = SiteState(preset="homogeneous_clay")
    site.add_layer()
    assert len(site.layers) == 2 and site.error == ""
    assert site.profile.layers[0].thickness == 2.0 and site.profile.layers[1].is_halfspace
    site.add_layer()
    assert len(site.profile.layers) == 3
    site.remove_layer(2)  # asking to remove the half-space removes the layer above it
    assert len(site.profile.layers) == 2 and site.profile.layers[-1].is_halfspace
    site.remove_layer()
    site.remove_layer()  # a single half-space stays
    assert len(site.layers) == 1


def test_missing_thickness_above_half_space_is_reported():
    site = SiteState(preset="peat_over_sand")
    site.layers.loc[0, "thickness"] = np.nan
    site.mark_edited()
    assert site.error.startswith("Layer 1, h:")


def test_winkler_foundation_and_reference_speed():
    site = SiteState(foundation="winkler", winkler_k=2e7)
    assert site.soil() == WinklerFoundation(2e7)
    assert math.isnan(site.rayleigh_speed())
    site.foundation = "layered"
    site.preset = "homogeneous_clay"
    lay = presets.site("homogeneous_clay").layers[0]
    assert site.rayleigh_speed() == pytest.approx(lay.cs * rayleigh_ratio(lay.nu))


def test_speed_bounds_and_conversion():
    st = DashboardState(speed_kmh=180.0)
    assert st.speed == pytest.approx(50.0)
    with pytest.raises(ValueError):
        st.speed_kmh = -1.0  # param bounds


def test_dashboard_state_collects_group_errors_and_keeps_inputs():
    st = DashboardState()
    before = st.inputs
    st.site.layers.loc[0, "rho"] = 0.0
    st.site.mark_edited()
    assert st.errors["site"].startswith("Layer 1, ρ:")
    assert before is not None and st.inputs is before  # last valid inputs survive


def test_train_csv_parsing_and_errors():
    df = parse_train_csv("x,load\n0,100\n2.5,120\n")
    assert list(df["load_kN"]) == [100, 120]
    with pytest.raises(InputError, match="columns"):
        parse_train_csv("a,b\n1,2\n")
    with pytest.raises(InputError, match="row 2"):
        parse_train_csv("x,load\n0,100\n1,abc\n")
    tr = TrainState()
    tr.set_custom_csv(b"nope")
    # a refused upload is reported (and selects the custom train so it is not silently ignored)
    assert "columns" in tr.upload_error and tr.kind == "custom"
    with pytest.raises(InputError, match="columns"):
        tr.train()
    tr.kind = "X2000 axles"
    assert tr.upload_error == "" and tr.train() is not None


def test_frame_needs_its_columns():
    with pytest.raises(SoilInputError):
        frame_to_profile(pd.DataFrame({"thickness": [np.nan]}), "E–ν")


def test_scenario_round_trip_restores_every_input():
    from rail_dyn import scenario

    st = DashboardState(speed_kmh=123.0, method="moving", coupling="width", f_max=25.0)
    st.site.layers.loc[1, "cs"] = 45.0
    st.site.mark_edited()
    st.track.params.EI = 1.5e8
    st.train.kind = "X2000 bogies"
    text = scenario.dumps(st.to_scenario())
    other = DashboardState()
    other.apply_scenario(scenario.loads(text))
    assert other.errors == {}
    assert other.speed_kmh == pytest.approx(123.0, rel=1e-12)
    assert other.site.preset == CUSTOM and other.site.layers.loc[1, "cs"] == 45.0
    assert other.track.params.EI == 1.5e8 and other.train.kind == "X2000 bogies"
    assert (other.coupling, other.f_max) == ("width", 25.0)
    assert other.inputs.soil == st.inputs.soil and other.inputs.track == st.inputs.track
    assert other.to_scenario() == st.to_scenario()


def test_scenario_of_winkler_and_custom_train():
    from rail_dyn import scenario

    st = DashboardState()
    st.site.param.update(foundation="winkler", winkler_k=3e7)
    st.train.set_custom_csv("x,load\n0,100\n3,150\n")
    sc = scenario.loads(scenario.dumps(st.to_scenario()))
    assert sc.site.winkler_k == 3e7 and sc.train.loads == (1e5, 1.5e5)
    other = DashboardState()
    other.apply_scenario(sc)
    assert other.inputs.soil == WinklerFoundation(3e7)
    assert other.inputs.train == st.inputs.train


def test_a_preset_scenario_applied_on_a_winkler_bed_is_that_preset():
    """From a Winkler bed whose (hidden) table holds another site, a scenario naming a preset
    gives exactly the inputs of that scenario, in one snapshot (the consistency test's seed 1
    found the preset marked "custom" with the old site's two layers)."""
    from rail_dyn import scenario

    want = DashboardState(speed_kmh=160.0)
    want.train.kind = "X2000 bogies"
    sc = scenario.loads(scenario.dumps(want.to_scenario()))
    st = DashboardState()
    st.site.preset = "homogeneous_clay"
    st.site.add_layer()
    st.site.foundation = "winkler"
    snapshots = []
    st.param.watch(lambda e: snapshots.append(e.new), "inputs")
    st.apply_scenario(sc)
    assert st.errors == {} and st.site.preset == "ledsgaard"
    assert st.inputs.fingerprint == want.inputs.fingerprint
    assert len(snapshots) == 1


def test_invalid_state_cannot_be_saved():
    st = DashboardState()
    st.site.layers.loc[0, "cs"] = 0.0
    st.site.mark_edited()
    with pytest.raises(InputError, match="Layer 1"):
        st.to_scenario()


@pytest.mark.parametrize("model", ["model1", "model2", "model3"])
def test_track_forms_come_from_the_registry_metadata(model):
    from rail_dyn.dashboard.state import TRACK_MODELS, track_params
    from rail_dyn.track.registry import track_model

    p = track_params(model)
    names = [n for n in p.param if n != "name"]
    info = track_model(model).fields
    assert names == list(info)
    assert all(p.param[n].label == info[n].label for n in names)  # "EI (N·m²)": unit shown
    st = DashboardState()
    st.track.model = next(k for k, v in TRACK_MODELS.items() if v == model)
    assert st.errors == {} and type(st.inputs.track) is track_model(model).cls
    good = st.inputs
    # an invalid field: the message names it by its label; the last valid inputs stay
    field = next(n for n in names if info[n].unit == "m" and not info[n].optional)
    setattr(st.track.params, field, -1.0)
    assert st.errors["track"].startswith(info[field].label)
    assert st.inputs is good


def test_one_table_edit_is_one_snapshot_however_many_events_report_it():
    """Served, Tabulator reports one cell edit twice (the edit event and the new value). The
    first validation already names the edited profile "custom": a second report of the same
    table makes no second snapshot (before, the first was named after the preset and the
    second "custom" — two computations, and the page's inputs differed from a single
    application of the same edit)."""
    st = DashboardState()
    assert st.site.preset == "ledsgaard"
    seen = []
    st.param.watch(lambda e: seen.append(e.new.fingerprint), "inputs")
    df = st.site.layers.copy()
    df.loc[3, "cs"] = 36.0
    st.site.layers = df
    assert st.site.preset == "custom" and st.inputs.soil.name == "custom"
    st.site.layers = df.copy()  # the second report of the same edit
    assert len(seen) == 1 and st.inputs.fingerprint == seen[0]
