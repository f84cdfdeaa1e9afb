"""The track registry and field metadata (COORD interface 1): one place says what a field is."""

import dataclasses
import math

import pytest

import rail_dyn as rd
from rail_dyn import scenario as sc
from rail_dyn.solvers.moving import track_is_undamped
from rail_dyn.track import EulerBernoulliTrack, Model2Track, Model3Track, TrackInputError
from rail_dyn.track.fields import FieldInfo, field_info
from rail_dyn.track.registry import TRACK_MODELS, model_key, track_model

MODELS = list(TRACK_MODELS.values())


def test_registry_lists_the_three_models_and_the_presets_are_their_defaults():
    assert {k: m.cls for k, m in TRACK_MODELS.items()} == {
        "model1": EulerBernoulliTrack, "model2": Model2Track, "model3": Model3Track}
    assert set(rd.presets.tracks()) == set(TRACK_MODELS)
    for m in MODELS:
        t = rd.presets.track(m.key)
        assert type(t) is m.cls and t == m.cls()
        assert model_key(t) == m.key and track_model(m.key) is m
        assert m.label.startswith(f"Model {m.key[-1]}")


def test_unknown_model_names_the_field():
    with pytest.raises(TrackInputError) as err:
        track_model("model4")
    assert err.value.field == "model" and "model4" in str(err.value)
    with pytest.raises(TrackInputError):
        model_key(object())
    with pytest.raises(KeyError, match="model4"):
        rd.presets.track("model4")


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.key)
def test_every_field_carries_metadata_and_its_default_is_valid(model):
    info = field_info(model.cls)
    assert list(info) == [f.name for f in dataclasses.fields(model.cls)]
    default = model.cls()
    for name, fi in info.items():
        assert isinstance(fi, FieldInfo)
        assert fi.unit and fi.label and fi.unit in fi.label or fi.unit == "–", name
        assert fi.coerce(getattr(default, name)) == getattr(default, name)
        if fi.softbounds is not None and getattr(default, name) is not None:
            lo, hi = fi.softbounds
            assert lo <= getattr(default, name) <= hi, name


def test_field_info_refuses_a_plain_object():
    with pytest.raises(TypeError):
        field_info(object())


# Hand-written on purpose (not read from the metadata): a mutation of the metadata must fail.
LOSS_FACTORS = {"model1": {"loss"},
                "model2": {"rail_loss", "sleeper_loss", "emb_loss", "spring_loss"},
                "model3": {"rail_loss", "sleeper_loss", "emb_loss"}}
UNITS = {("model1", "EI"): "N·m²", ("model1", "mass"): "kg/m", ("model1", "EA"): "N",
         ("model2", "sleeper_kv"): "N/m", ("model2", "emb_rho"): "kg/m³",
         ("model3", "emb_E"): "Pa", ("model3", "n_layers"): "–"}


def test_loss_factors_and_units_are_declared_not_guessed():
    for key, names in LOSS_FACTORS.items():
        info = track_model(key).fields
        assert {n for n, fi in info.items() if fi.loss_factor} == names
    for (key, name), unit in UNITS.items():
        assert track_model(key).fields[name].unit == unit
    assert track_model("model3").fields["n_layers"].integer
    assert track_model("model1").fields["EA"].optional


@pytest.mark.parametrize("key", sorted(LOSS_FACTORS))
def test_track_is_undamped_reads_the_loss_factor_metadata(key):
    cls = track_model(key).cls
    zero = {n: 0.0 for n in LOSS_FACTORS[key]}
    assert track_is_undamped(cls(**zero))
    assert not track_is_undamped(cls())
    for n in LOSS_FACTORS[key]:  # any one loss factor > 0 makes the track damped
        assert not track_is_undamped(cls(**{**zero, n: 1e-3}))
    assert not track_is_undamped(object())  # cannot say: treated as damped


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.key)
def test_bounds_in_the_metadata_are_what_the_model_enforces(model):
    for name, fi in model.fields.items():
        lo, hi = fi.bounds
        lo_in, hi_in = fi.inclusive_bounds
        if lo is not None:
            below = lo if not lo_in else (lo - 1 if fi.integer else lo - 1e-9 * max(1, abs(lo)))
            with pytest.raises(TrackInputError) as err:
                model.cls(**{name: below})
            assert err.value.field == name
        if hi is not None:
            above = hi if not hi_in else hi + 1e-9
            with pytest.raises(TrackInputError) as err:
                model.cls(**{name: above})
            assert err.value.field == name
        bad = 2.5 if fi.integer else math.inf
        with pytest.raises(TrackInputError) as err:
            model.cls(**{name: bad})
        assert err.value.field == name


def test_model1_positive_fields_reject_zero_and_loss_accepts_it():
    # hand-written expectations (Article I Table 2 quantities: EI, m, b > 0; α ≥ 0)
    for name in ("EI", "mass", "width", "EA"):
        with pytest.raises(TrackInputError, match=name):
            EulerBernoulliTrack(**{name: 0.0})
    assert EulerBernoulliTrack(loss=0.0).loss == 0.0
    assert EulerBernoulliTrack(EA=None).EA is None
    assert EulerBernoulliTrack(EA=1e9).EA == 1e9
    with pytest.raises(TrackInputError, match="emb_nu"):
        Model2Track(emb_nu=0.5)
    assert Model2Track(emb_nu=0.0).emb_nu == 0.0


def test_scenario_reads_the_registry():
    assert sc.track_fields("model1")[:4] == ("EI", "mass", "width", "loss")
    assert sc.track_int_fields("model3") == ("n_layers",)
    assert sc.track_int_fields("model2") == ()
    base = {"speeds": [20.0], "site": {"winkler_k": 1e7}, "train": {"kind": "single"}}
    s = sc.Scenario.from_dict({**base, "track": {"preset": "model2", "rail_EI": 7e6}})
    assert s.track.model == "model2" and s.track.build().rail_EI == 7e6
    with pytest.raises(sc.ScenarioError) as err:
        sc.Scenario.from_dict({**base, "track": {"model": "model1", "preset": "model3"}})
    assert err.value.key == "preset"
    with pytest.raises(sc.ScenarioError) as err:
        sc.Scenario.from_dict({**base, "track": {"model": "model3", "n_layers": 2.0}})
    assert err.value.key == "n_layers"
    with pytest.raises(sc.ScenarioError) as err:
        sc.Scenario.from_dict({**base, "track": {"model": "model1", "EI": -1.0}})
    assert err.value.key == "EI" and "> 0" in str(err.value)
