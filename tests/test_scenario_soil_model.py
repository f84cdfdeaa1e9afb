"""The ``[soil_model]`` table of scenario files and the CLI's soil-model options (issue 13):
round trip, the model reaching the solver, and bad input named by table, layer and key."""

from __future__ import annotations

import math

import pytest

from rail_dyn import cli
from rail_dyn import scenario as sc
from rail_dyn.soil.equivalent_linear import EquivalentLinear, ledsgaard_model

BASE = """
speeds_kmh = [70.0]
[site]
{site}
[track]
model = "model1"
preset = "model1"
[train]
kind = "single"
"""

TWO_LAYERS = """
[[site.layers]]
thickness = 2.0
cs = 60.0
cp = 400.0
rho = 1500.0
eta = 0.04
[[site.layers]]
cs = 150.0
cp = 1500.0
rho = 1800.0
eta = 0.04
"""

SOIL_MODEL = """
[soil_model]
model = "equivalent_linear"
strain_ratio = 0.5
sublayer = 0.5
water_table = 1.0
[[soil_model.curves]]
model = "hyperbolic"
reference_strain = 1e-3
damping_max = 0.2
[[soil_model.curves]]
"""


def _text(site: str = TWO_LAYERS, soil_model: str = SOIL_MODEL) -> str:
    return BASE.format(site=site) + soil_model


def test_soil_model_table_round_trip_and_build():
    s = sc.loads(_text(), "case.toml")
    assert s.soil_model is not None
    model = s.soil_model.build(s.track.build())
    assert isinstance(model, EquivalentLinear)
    assert (model.strain_ratio, model.sublayer, model.water_table) == (0.5, 0.5, 1.0)
    assert model.curves[1] is None                    # the empty table: a linear layer
    assert model.curves[0].reference_strain == 1e-3
    back = sc.loads(sc.dumps(s))
    assert back == s
    assert back.soil_model.build().to_dict() == model.to_dict()
    kw = s.solver_kwargs()
    assert isinstance(kw["soil_model"], EquivalentLinear)
    assert "soil_model" not in sc.loads(_text(soil_model="")).solver_kwargs()


def test_ledsgaard_preset_follows_the_track():
    text = BASE.format(site='preset = "ledsgaard"') + (
        '[soil_model]\npreset = "ledsgaard"\nstrain_ratio = 0.6\n')
    s = sc.loads(text)
    model = s.soil_model.build(s.track.build())
    ref = ledsgaard_model(s.track.build(), strain_ratio=0.6)
    assert model.to_dict() == ref.to_dict()
    assert model.surcharge == pytest.approx(18270.0 * 9.81 / 9.0)
    assert sc.loads(sc.dumps(s)) == s


def test_table_curve_round_trip():
    curves = """
[soil_model]
[[soil_model.curves]]
model = "table"
strain = [1e-6, 1e-4, 1e-2]
modulus_ratio = [1.0, 0.7, 0.1]
damping = [0.01, 0.05, 0.2]
"""
    s = sc.loads(_text(soil_model=curves))
    model = s.soil_model.build()
    assert model.curves[0].modulus_ratio(1e-4) == pytest.approx(0.7)
    assert sc.loads(sc.dumps(s)) == s


@pytest.mark.parametrize("soil_model, table, key", [
    # curves not monotonic (G/G_max must fall with strain)
    ("[soil_model]\n[[soil_model.curves]]\nmodel = \"table\"\nstrain = [1e-6, 1e-4, 1e-2]\n"
     "modulus_ratio = [1.0, 0.5, 0.7]\ndamping = [0.01, 0.05, 0.2]\n",
     "soil_model.curves[0]", "modulus_ratio"),
    # γ_r ≤ 0
    ("[soil_model]\n[[soil_model.curves]]\n[[soil_model.curves]]\nmodel = \"hyperbolic\"\n"
     "reference_strain = 0.0\n", "soil_model.curves[1]", "reference_strain"),
    # PI < 0
    ("[soil_model]\n[[soil_model.curves]]\nmodel = \"darendeli\"\nPI = -5.0\n",
     "soil_model.curves[0]", "PI"),
    # strain_ratio outside (0, 1]
    (SOIL_MODEL.replace("strain_ratio = 0.5", "strain_ratio = 1.5"), "soil_model",
     "strain_ratio"),
    (SOIL_MODEL.replace("strain_ratio = 0.5", "strain_ratio = 0.0"), "soil_model",
     "strain_ratio"),
    # sublayer ≤ 0
    (SOIL_MODEL.replace("sublayer = 0.5", "sublayer = -1.0"), "soil_model", "sublayer"),
    (SOIL_MODEL.replace("sublayer = 0.5", "sublayer = 0"), "soil_model", "sublayer"),
    # unknown keys, wrong types, too many curves, no curves
    (SOIL_MODEL.replace("sublayer = 0.5", "sublayers = 0.5"), "soil_model", "sublayers"),
    (SOIL_MODEL.replace('model = "hyperbolic"', 'model = "hyperbolik"'),
     "soil_model.curves[0]", "model"),
    (SOIL_MODEL.replace("strain_ratio = 0.5", 'strain_ratio = "half"'), "soil_model",
     "strain_ratio"),
    (SOIL_MODEL + "[[soil_model.curves]]\n[[soil_model.curves]]\n", "soil_model", "curves"),
    ("[soil_model]\nstrain_ratio = 0.5\n", "soil_model", "curves"),
    ('[soil_model]\nmodel = "mohr_coulomb"\npreset = "ledsgaard"\n', "soil_model", "model"),
])
def test_bad_soil_model_names_table_and_key(soil_model, table, key):
    with pytest.raises(sc.ScenarioError) as err:
        sc.loads(_text(soil_model=soil_model), "case.toml")
    assert (err.value.table, err.value.key) == (table, key), str(err.value)
    assert str(err.value).startswith("case.toml: ")


@pytest.fixture
def scenario_file(tmp_path):
    path = tmp_path / "soft.toml"
    path.write_text(_text())
    return path


def test_cli_run_with_soil_model_writes_the_soil_table(scenario_file, tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["run", str(scenario_file), "--out", str(out), "--strain-ratio",
                     "0.65"]) == 0
    text = capsys.readouterr().out
    assert "strain-compatible soil:" in text
    rows = (out / "70kmh_soil.csv").read_text().splitlines()
    assert rows[0].startswith("layer,top,bottom,depth,peak_strain")
    assert len(rows) == 1 + 5                    # 2 m in 0.5 m sublayers + the half-space
    ratios = [float(r.split(",")[6]) for r in rows[1:]]
    assert all(0 < g <= 1 for g in ratios) and ratios[-1] == 1.0   # linear half-space
    assert not math.isclose(min(ratios), 1.0)


def test_cli_linear_override_and_bad_options(scenario_file, tmp_path, capsys):
    out = tmp_path / "lin"
    assert cli.main(["run", str(scenario_file), "--out", str(out), "--soil-model",
                     "linear"]) == 0
    assert not (out / "70kmh_soil.csv").exists()
    capsys.readouterr()
    code = cli.main(["run", str(scenario_file), "--out", str(out), "--strain-ratio", "2"])
    err = capsys.readouterr().err
    assert code == 2 and "[soil_model] key 'strain_ratio'" in err and len(err.splitlines()) == 1
    code = cli.main(["sweep", str(scenario_file), "--speeds", "60,70", "--sublayer", "0"])
    err = capsys.readouterr().err
    assert code == 2 and "[soil_model] key 'sublayer'" in err
    code = cli.main(["run", str(scenario_file), "--soil-model", "linear", "--strain-ratio",
                     "0.5"])
    assert code == 2 and "--strain-ratio" in capsys.readouterr().err
