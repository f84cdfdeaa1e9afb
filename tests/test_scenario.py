"""Scenario files: exact round-trip, strict validation with messages naming file/table/key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import rail_dyn as rd
from rail_dyn import scenario as sc

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

LAYERED = """
name = "two layers"
speeds_kmh = [70.0, 200.0]

[site]
damping = "hysteretic"

[[site.layers]]
thickness = 2.0
cs = 60.0
cp = 400.0
rho = 1300.0
eta = 0.05

[[site.layers]]
E = 160e6
nu = 0.4
rho = 2000.0
eta = 0.04

[track]
model = "model1"
EI = 80e6
mass = 18270.0
width = 9
loss = 0.01

[train]
positions = [0.0, 2.9, 9.5]
loads_kN = [181.0, 181.0, 180.0]

[solver]
method = "finite"
coupling = "width"
f_max = 25.0
[solver.options]
n_elements = 300
"""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_file_values_are_converted_to_si(tmp_path):
    s = sc.load(write(tmp_path, LAYERED))
    assert s.speeds == (70 / 3.6, 200 / 3.6)
    assert s.train.loads == (181e3, 181e3, 180e3)
    soil, track, train = s.build()
    # c_S-c_P entry: the layer's shear speed is the one given (E, nu derived from it)
    assert soil.layers[0].cs == pytest.approx(60.0, rel=1e-12)
    assert soil.layers[0].cp == pytest.approx(400.0, rel=1e-12)
    assert soil.damping == "hysteretic"
    assert track.EI == 80e6 and track.width == 9.0
    assert train.n_axles == 3
    assert s.solver.kwargs() == {"coupling": "width", "f_max": 25.0, "n_elements": 300}


@pytest.mark.parametrize("text", [LAYERED, "speeds = [10.0]\n[site]\npreset = 'ledsgaard'\n"
                                  "[track]\npreset = 'model2'\nmodel = 'model2'\n"
                                  "[train]\nkind = 'bogie'\n",
                                  "speeds = [33.3]\n[site]\nwinkler_k = 1e7\n[track]\n"
                                  "model = 'model3'\nn_layers = 3\n[train]\nkind = 'single'\n"])
def test_save_load_round_trip_is_exact(tmp_path, text):
    s1 = sc.load(write(tmp_path, text, "a.toml"))
    p2 = sc.save(s1, tmp_path / "b.toml")
    s2 = sc.load(p2)
    assert s2 == s1
    p3 = sc.save(s2, tmp_path / "c.toml")
    assert p3.read_text() == p2.read_text()  # load → save → load is a fixed point
    assert s2.build()[0] == s1.build()[0]


def test_dict_round_trip_and_awkward_floats():
    s = sc.Scenario(speeds=(0.1 + 0.2, 1e-7, 123456789.123456789), name='a "quoted"\nname',
                    site=sc.SiteSpec(layers=(sc.LayerSpec(None, 1475.0, 0.05, E=22.09e6,
                                                          nu=0.49),)))
    assert sc.Scenario.from_dict(s.to_dict()) == s
    assert sc.loads(sc.dumps(s)) == s
    assert sc.loads(sc.dumps(s)).speeds[0] == 0.1 + 0.2  # bit-exact, not 0.3


def test_examples_load_and_build():
    files = sorted(EXAMPLES.glob("*.toml"))
    scen = [f for f in files if "[study]" not in f.read_text()]
    assert scen, "no example scenarios"
    for f in scen:
        s = sc.load(f)
        soil, track, train = s.build()
        assert train.n_axles >= 1
        assert all(v > 0 for v in s.speeds)


BAD = [
    # (text, substrings that the message must contain)
    ("speeds=[1.0]\n[site]\npreset='ledsgaard'\ncolour='red'\n[track]\npreset='model1'\n"
     "[train]\nkind='axle'\n", ["bad.toml", "[site]", "'colour'", "unknown key"]),
    ("speeds=[1.0]\n[site]\npreset='ledsgaard'\n[track]\npreset='model1'\n",
     ["bad.toml", "(top level)", "'train'", "missing"]),
    ("speeds=[]\n[site]\npreset='ledsgaard'\n[track]\npreset='model1'\n[train]\nkind='axle'\n",
     ["'speeds'", "empty"]),
    ("speeds=['fast']\n[site]\npreset='ledsgaard'\n[track]\npreset='model1'\n"
     "[train]\nkind='axle'\n", ["'speeds'", "number"]),
    ("speeds=[1.0]\n[site]\npreset='atlantis'\n[track]\npreset='model1'\n[train]\nkind='axle'\n",
     ["[site]", "'preset'", "atlantis"]),
    ("speeds=[1.0]\n[site]\n[[site.layers]]\nthickness=1.0\nE=1e6\nnu=0.6\nrho=1000.0\n"
     "[[site.layers]]\nE=1e6\nnu=0.3\nrho=1000.0\n[track]\npreset='model1'\n"
     "[train]\nkind='axle'\n", ["[site.layers[0]]", "'nu'", "0.5"]),
    ("speeds=[1.0]\n[site]\n[[site.layers]]\nE=1e6\nnu=0.3\nrho=1000.0\n"
     "[[site.layers]]\nE=1e6\nnu=0.3\nrho=1000.0\n[track]\npreset='model1'\n"
     "[train]\nkind='axle'\n", ["[site.layers[0]]", "'thickness'"]),
    ("speeds=[1.0]\n[site]\nwinkler_k='soft'\n[track]\npreset='model1'\n[train]\nkind='axle'\n",
     ["[site]", "'winkler_k'", "number"]),
    ("speeds=[1.0]\n[site]\nwinkler_k=1e7\n[track]\nmodel='model1'\nstiffness=1.0\n"
     "[train]\nkind='axle'\n", ["[track]", "'stiffness'", "unknown key", "EI"]),
    ("speeds=[1.0]\n[site]\nwinkler_k=1e7\n[track]\nmodel='model1'\nEI=-5.0\n"
     "[train]\nkind='axle'\n", ["[track]", "EI"]),
    ("speeds=[1.0]\n[site]\nwinkler_k=1e7\n[track]\nmodel='model9'\n[train]\nkind='axle'\n",
     ["[track]", "'model'", "model9"]),
    ("speeds=[1.0]\n[site]\nwinkler_k=1e7\n[track]\npreset='model1'\n[train]\nkind='tram'\n",
     ["[train]", "'kind'", "tram"]),
    ("speeds=[1.0]\n[site]\nwinkler_k=1e7\n[track]\npreset='model1'\n[train]\n"
     "positions=[0.0, 3.0]\nloads_kN=[100.0]\n", ["[train]", "'loads'"]),
    ("speeds=[1.0]\n[site]\nwinkler_k=1e7\n[track]\npreset='model1'\n[train]\nkind='axle'\n"
     "[solver]\nmethod='magic'\n", ["[solver]", "'method'", "magic"]),
    ("speeds=[1.0]\n[site]\nwinkler_k=1e7\n[track]\npreset='model1'\n[train]\nkind='axle'\n"
     "[solver]\nf_max=true\n", ["[solver]", "'f_max'", "number"]),
    ("speeds=[1.0]\n[site]\nwinkler_k=1e7\n[track]\npreset='model1'\n[train]\nkind='axle'\n"
     "[solver.options]\nf_max=3.0\n", ["[solver.options]", "'f_max'"]),
    ("speeds = [1.0\n", ["bad.toml", "not valid TOML"]),
]


@pytest.mark.parametrize("text,needles", BAD)
def test_bad_input_names_file_table_and_key(tmp_path, text, needles):
    p = write(tmp_path, text, "bad.toml")
    with pytest.raises(sc.ScenarioError) as info:
        sc.load(p)
    msg = str(info.value)
    assert isinstance(info.value, ValueError)
    for needle in needles:
        assert needle in msg, (needle, msg)


def test_missing_file_is_a_scenario_error(tmp_path):
    with pytest.raises(sc.ScenarioError, match="cannot read"):
        sc.load(tmp_path / "nope.toml")


def test_public_access_through_rd():
    assert rd.scenario.load is sc.load
    assert not math.isnan(sc.Scenario().speeds[0])


def test_damping_key_reaches_the_soil_with_the_quasi_static_size():
    """[site] damping = "hysteretic" drops the viscous term η·f/100 Hz of the seed's model
    (DESIGN §2.1). Where the load varies much faster in space than the waves (k ≫ ω/c_S) a
    homogeneous half-space responds quasi-statically, F_zz ∝ 1/μ* (Boussinesq in the Hankel
    domain), so F(hysteretic+viscous)/F(hysteretic) = (1 + iη)/(1 + 2iη) at 100 Hz — a
    direction (less flexible, more lag) and a size (|ratio| − 1 ≈ −1.5η² for small η), not just
    "different". k = 500 rad/m is 250 × ω/c_S here: the dynamic correction is ~(ω/c_S k)² ≈ 2e-5.
    """
    eta = 0.05
    site = {"layers": [{"cs": 250.0, "cp": 500.0, "rho": 1800.0, "eta": eta}]}
    common = {"speeds": [10.0], "track": {"preset": "model1"}, "train": {"kind": "single"}}
    both = sc.Scenario.from_dict({**common, "site": site}).site.build()
    hyst = sc.Scenario.from_dict({**common, "site": {**site, "damping": "hysteretic"}}
                                 ).site.build()
    assert both.damping == "hysteretic+viscous" and hyst.damping == "hysteretic"
    w = 2 * math.pi * 100.0
    ratio = complex(rd.surface_flexibility(both, 500.0, w).zz
                    / rd.surface_flexibility(hyst, 500.0, w).zz)
    expected = (1 + 1j * eta) / (1 + 2j * eta)
    assert abs(ratio - expected) < 1e-4
    assert abs(ratio) < 1 and ratio.imag < 0  # stiffer in magnitude, lagging further
    # and at 0.1 Hz the viscous term is 1/1000 of η: the models agree to ~η/1000
    w = 2 * math.pi * 0.1
    low = complex(rd.surface_flexibility(both, 0.5, w).zz / rd.surface_flexibility(hyst, 0.5, w).zz)
    assert abs(low - 1) < 2 * eta / 1000
