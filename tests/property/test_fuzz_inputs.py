"""Property: every input through the public API either succeeds or raises the package's input
error naming the field — layers, profiles, track parameters, trains, speeds, scenario and study
tables (as dicts; the file forms are in test_fuzz_files.py)."""

import math

import pytest
from fuzz_settings import CHEAP
from hypothesis import given
from hypothesis import strategies as st
from strategies import (
    junk_scalar,
    junk_value,
    layer_table,
    plausible,
)

import rail_dyn as rd
from rail_dyn import scenario as sc
from rail_dyn import studies
from rail_dyn.soil.layers import SoilInputError
from rail_dyn.solvers import SolverInputError
from rail_dyn.sweeps import check_speeds
from rail_dyn.track import TrackInputError
from rail_dyn.track.registry import TRACK_MODELS
from rail_dyn.trains import TrainInputError

pytestmark = pytest.mark.fuzz

JF = junk_scalar
LAYER_FIELDS = {"thickness", "E", "nu", "rho", "eta", "cs", "cp"}


@CHEAP
@given(h=st.one_of(st.none(), junk_scalar), E=plausible(1e5, 1e10, JF),
       nu=plausible(0.0, 0.499, JF), rho=plausible(1000.0, 2500.0, JF),
       eta=plausible(0.0, 0.2, JF))
def test_layer_accepts_or_names_the_field(h, E, nu, rho, eta):
    try:
        lay = rd.Layer(h, E, nu, rho, eta)
    except SoilInputError as err:
        assert err.field in LAYER_FIELDS
        assert err.field in str(err)
        return
    for x in (lay.E, lay.nu, lay.rho, lay.eta, lay.cs, lay.cp, lay.cr):
        assert math.isfinite(x)
    assert lay.E > 0 and 0 <= lay.nu < 0.5 and lay.rho > 0 and lay.eta >= 0
    assert 0 < lay.cr < lay.cs < lay.cp


@CHEAP
@given(h=st.one_of(st.none(), junk_scalar), cs=plausible(20.0, 2000.0, JF),
       cp=plausible(40.0, 5000.0, JF), rho=plausible(1000.0, 2500.0, JF),
       eta=plausible(0.0, 0.2, JF))
def test_layer_from_wave_speeds_accepts_or_names_the_field(h, cs, cp, rho, eta):
    try:
        lay = rd.Layer.from_wave_speeds(h, cs, cp, rho, eta)
    except SoilInputError as err:
        assert err.field in LAYER_FIELDS
        return
    assert math.isclose(lay.cs, float(cs), rel_tol=1e-9)


@CHEAP
@given(rows=layer_table)
def test_scenario_layer_tables_parse_or_name_table_and_key(rows):
    d = {"speeds": [10.0], "site": {"layers": rows}, "track": {"preset": "model1"},
         "train": {"kind": "single"}}
    try:
        s = sc.Scenario.from_dict(d)
    except sc.ScenarioError as err:
        assert err.table.startswith("site")
        given_keys = {k for r in rows if isinstance(r, dict) for k in r} if isinstance(
            rows, list) else set()
        assert err.key is None or err.key in LAYER_FIELDS | {"layers"} | given_keys
        assert err.table in str(err)
        return
    prof = s.site.build()
    assert len(prof.layers) == len(rows) and prof.layers[-1].thickness is None
    assert all(math.isfinite(w.cs) and math.isfinite(w.cp) and 0 < w.cr < w.cs
               for w in prof.wave_speeds())
    # what was accepted survives the file round trip exactly
    assert sc.loads(sc.dumps(s)) == s


@st.composite
def track_params(draw):
    model = draw(st.sampled_from(sorted(TRACK_MODELS)))
    info = TRACK_MODELS[model].fields
    names = draw(st.sets(st.sampled_from(sorted(info)), max_size=4))
    params = {}
    for n in names:
        fi = info[n]
        lo = fi.softbounds[0] if fi.softbounds else 0.0
        hi = fi.softbounds[1] if fi.softbounds else 1.0
        params[n] = draw(st.one_of(st.integers(int(lo), int(hi)), junk_scalar) if fi.integer
                         else plausible(lo, hi))
    return model, params


@CHEAP
@given(case=track_params())
def test_track_parameters_build_or_name_the_field(case):
    model, params = case
    cls = TRACK_MODELS[model].cls
    try:
        track = cls(**params)
    except TrackInputError as err:
        # the field given, or the field a cross-field rule names (bottom ≥ top width)
        assert err.field in params or err.field == "bottom_width"
        assert err.field in str(err)
        return
    for name, fi in TRACK_MODELS[model].fields.items():
        v = getattr(track, name)
        assert (v is None and fi.optional) or math.isfinite(v)
    hash(track)


@CHEAP
@given(case=track_params())
def test_scenario_track_tables_parse_or_name_the_key(case):
    model, params = case
    d = {"speeds": [10.0], "site": {"winkler_k": 1e7}, "track": {"model": model, **params},
         "train": {"kind": "single"}}
    try:
        s = sc.Scenario.from_dict(d)
    except sc.ScenarioError as err:
        assert err.table == "track"
        assert err.key in params or err.key in ("bottom_width", "preset")
        return
    assert type(s.track.build()) is TRACK_MODELS[model].cls


@CHEAP
@given(positions=st.one_of(st.lists(plausible(0.0, 200.0), max_size=6), junk_value),
       loads=st.one_of(st.lists(plausible(1.0, 5e5), max_size=6), junk_value))
def test_train_accepts_or_names_the_field(positions, loads):
    try:
        train = rd.Train(positions, loads)
    except TrainInputError as err:
        assert err.field in ("positions", "loads")
        return
    assert train.n_axles == len(positions) and min(train.loads) > 0
    assert all(math.isfinite(x) for x in train.positions + train.loads)


@CHEAP
@given(speeds=st.one_of(st.lists(junk_scalar, max_size=4), junk_value))
def test_speed_lists_are_checked_with_the_field_named(speeds):
    try:
        v = check_speeds(speeds)
    except SolverInputError as err:
        assert err.field == "speeds"
        return
    assert (v > 0).all() and v.size >= 1


TOP = {"name": st.text(max_size=5), "description": st.text(max_size=5),
       "speeds": st.lists(plausible(1.0, 200.0), max_size=3),
       "speeds_kmh": st.lists(plausible(1.0, 500.0), max_size=3),
       "site": st.one_of(st.fixed_dictionaries({"preset": st.sampled_from(
           ["ledsgaard", "homogeneous_clay", "nowhere"])}),
           st.fixed_dictionaries({"winkler_k": plausible(1e5, 1e9)}),
           st.fixed_dictionaries({"layers": layer_table}), junk_value),
       "track": st.one_of(st.fixed_dictionaries({"preset": st.sampled_from(
           ["model1", "model2", "model9"])}), track_params().map(
           lambda mp: {"model": mp[0], **mp[1]}), junk_value),
       "train": st.one_of(st.fixed_dictionaries({"kind": st.sampled_from(
           ["axle", "single", "tram"])}), st.fixed_dictionaries(
           {"positions": st.lists(plausible(0.0, 50.0), max_size=3),
            "loads_kN": st.lists(plausible(1.0, 500.0), max_size=3)}), junk_value),
       "solver": st.one_of(st.fixed_dictionaries(
           {"method": st.sampled_from(["moving", "finite", "magic"]),
            "f_max": plausible(1.0, 100.0)}), junk_value),
       "junk": junk_value}


@st.composite
def scenario_dict(draw):
    keys = draw(st.sets(st.sampled_from(sorted(TOP))))
    return {k: draw(TOP[k]) for k in keys}


@CHEAP
@given(d=st.one_of(scenario_dict(), junk_value))
def test_scenario_tables_parse_or_name_table_and_key(d):
    try:
        s = sc.Scenario.from_dict(d)
    except sc.ScenarioError as err:
        assert err.key is not None or err.table or "must be a table" in err.reason
        assert err.key is None or repr(err.key) in str(err)
        return
    assert s.speeds and all(v > 0 for v in s.speeds)
    s.build()
    assert sc.loads(sc.dumps(s)) == s


STUDY = {"name": st.text(max_size=4), "method": st.sampled_from(["moving", "finite", "x"]),
         "refine": st.one_of(st.booleans(), junk_scalar),
         "vary": st.one_of(st.lists(st.fixed_dictionaries(
             {"parameter": st.sampled_from(["track EI", "layer 0 E", "layer 9 nu", "site",
                                            "train kind", "winkler k", "track nope", "x"]),
              "values": st.lists(st.one_of(plausible(1e5, 1e9), st.sampled_from(
                  ["axle", "ledsgaard", "peat"])), max_size=3)}), max_size=2), junk_value),
         "speeds": st.one_of(st.fixed_dictionaries({"speeds": st.lists(plausible(1.0, 100.0),
                                                                        max_size=3)}),
                             st.fixed_dictionaries({"fractions": st.lists(
                                 plausible(0.05, 1.5), max_size=3),
                                 "relative_to": st.sampled_from(["layer -1", "layer 7", "x"])}),
                             junk_value)}


@st.composite
def study_dict(draw):
    keys = draw(st.sets(st.sampled_from(sorted(STUDY))))
    base = draw(st.sampled_from([
        {"site": {"winkler_k": 1e7}, "track": {"preset": "model1"}, "train": {"kind": "single"}},
        {"site": {"preset": "homogeneous_clay"}, "track": {"preset": "model1"},
         "train": {"kind": "axle"}}]))
    return {**base, "study": {k: draw(STUDY[k]) for k in keys}}


@CHEAP
@given(d=st.one_of(study_dict(), junk_value))
def test_study_tables_parse_or_raise_a_study_error_naming_the_place(d):
    try:
        study = studies.Study.from_dict(d, "fuzz.toml")
    except sc.ScenarioError as err:
        assert err.key or err.table
        return
    except studies.StudyError as err:
        assert "[" in str(err) or "parameter" in str(err)  # the table or parameter is named
        return
    assert study.n_cases == len(study.cases()) >= 1
