"""Layers, profiles, wave speeds: closed forms of DATA.md and input validation."""

import math

import pytest

import rail_dyn as rd
from rail_dyn.soil.layers import SoilInputError


@pytest.mark.parametrize("nu, ratio", [(0.25, 0.919402), (0.3, 0.927413), (0.4, 0.942195),
                                       (0.49, 0.954074)])
def test_rayleigh_root_matches_data_table_to_6_digits(nu, ratio):
    assert rd.rayleigh_speed(1.0, nu) == pytest.approx(ratio, abs=5e-7)


def test_rayleigh_root_solves_the_rayleigh_equation():
    for nu in (0.0, 0.1, 0.33, 0.45, 0.499):
        cs, cp = 1.0, math.sqrt(2 * (1 - nu) / (1 - 2 * nu))
        cr = rd.rayleigh_speed(cs, nu)
        lhs = (2 - cr**2) ** 2
        rhs = 4 * math.sqrt(1 - cr**2 / cp**2) * math.sqrt(1 - cr**2)
        assert lhs == pytest.approx(rhs, rel=1e-12)


@pytest.mark.parametrize("name, speeds_kmh", [
    ("homogeneous_peat", (591.8, 116.1, 110.6)),
    ("homogeneous_sand", (1490.5, 608.5, 573.3)),
    ("homogeneous_clay", (361.7, 193.4, 179.3)),
])
def test_article2_wave_speed_table_matches_computed_columns(name, speeds_kmh):
    ws = rd.presets.site(name).wave_speeds()[0]
    got = (ws.cp * 3.6, ws.cs * 3.6, ws.cr * 3.6)
    assert got == pytest.approx(speeds_kmh, abs=0.06)


def test_ledsgaard_site_values_and_thesis_cr():
    p = rd.presets.site("ledsgaard")
    assert [round(w.cs * 3.6) for w in p.wave_speeds()] == [259, 148, 234, 313, 360]
    # Thesis Table 3's c_R are 0.954·c_S (ν = 0.49): the crust (ν from c_P/c_S) is close to it
    assert p.wave_speeds()[0].cr / p.wave_speeds()[0].cs == pytest.approx(0.954, abs=0.002)


def test_from_wave_speeds_round_trip():
    lay = rd.Layer.from_wave_speeds(2.0, 80.0, 300.0, 1700.0, 0.03)
    assert (lay.cs, lay.cp) == pytest.approx((80.0, 300.0), rel=1e-12)


def test_approximation_close_to_exact():
    for nu in (0.25, 0.4, 0.49):
        assert rd.soil.layers.rayleigh_speed_approx(1, nu) == pytest.approx(
            rd.rayleigh_speed(1, nu), rel=5e-3)


def test_complex_moduli_hysteretic_plus_viscous_equal_at_100_hz():
    lay = rd.Layer(None, 1e7, 0.3, 1800, 0.05)
    w100 = 2 * math.pi * 100
    mu, lam = lay.complex_moduli(w100)
    assert mu.imag / mu.real == pytest.approx(2 * 0.05)       # η + η·(100/100)
    mu_h, _ = lay.complex_moduli(w100, damping="hysteretic")
    assert mu_h.imag / mu_h.real == pytest.approx(0.05)
    mu_neg, _ = lay.complex_moduli(-w100)
    assert mu_neg == pytest.approx(mu.conjugate())
    assert lam == pytest.approx(2 * mu * 0.3 / 0.4)


def test_profiles_are_hashable_values():
    a, b = rd.presets.site("ledsgaard"), rd.presets.site("ledsgaard")
    assert a == b and hash(a) == hash(b)
    assert a != a.with_damping("hysteretic")
    assert len({a, b}) == 1


@pytest.mark.parametrize("row, field", [
    (dict(thickness=-1.0, E=1e7, nu=0.3, rho=1800, eta=0.02), "thickness"),
    (dict(thickness=0.0, E=1e7, nu=0.3, rho=1800, eta=0.02), "thickness"),
    (dict(thickness=2.0, E=1e7, nu=0.5, rho=1800, eta=0.02), "nu"),
    (dict(thickness=2.0, E=1e7, nu=-0.1, rho=1800, eta=0.02), "nu"),
    (dict(thickness=2.0, E=0.0, nu=0.3, rho=1800, eta=0.02), "E"),
    (dict(thickness=2.0, E=1e7, nu=0.3, rho=-5, eta=0.02), "rho"),
    (dict(thickness=2.0, E=1e7, nu=0.3, rho=1800, eta=-0.01), "eta"),
    (dict(thickness=2.0, E=float("nan"), nu=0.3, rho=1800, eta=0.02), "E"),
    (dict(thickness=2.0, cs=100.0, cp=120.0, rho=1800, eta=0.02), "cp"),
    (dict(thickness=2.0, cs=-100.0, cp=500.0, rho=1800, eta=0.02), "cs"),
])
def test_bad_layer_names_layer_and_field(row, field):
    rows = [dict(thickness=1.0, E=1e7, nu=0.3, rho=1800, eta=0.02), row,
            dict(thickness=None, E=2e7, nu=0.3, rho=1800, eta=0.02)]
    with pytest.raises(SoilInputError) as err:
        rd.SoilProfile.from_rows(rows)
    assert err.value.layer == 1 and err.value.field == field
    assert "layer 1" in str(err.value) and field in str(err.value)


def test_halfspace_missing_or_mid_profile():
    with pytest.raises(SoilInputError, match="last layer must be the half-space"):
        rd.SoilProfile([rd.Layer(2.0, 1e7, 0.3, 1800)])
    with pytest.raises(SoilInputError, match="must be the last layer"):
        rd.SoilProfile([rd.Layer(None, 1e7, 0.3, 1800), rd.Layer(None, 1e7, 0.3, 1800)])


def test_nothing_silently_clipped():
    lay = rd.Layer(None, 1e7, 0.4999, 1800, 0.0)
    assert lay.nu == 0.4999


@pytest.mark.parametrize("field, value", [
    ("E", 10**400), ("rho", -(10**400)), ("nu", 10**400), ("eta", 10**400),
    ("thickness", 10**400)])
def test_integers_beyond_the_float_range_name_the_field(field, value):
    row = {**dict(thickness=2.0, E=1e7, nu=0.3, rho=1800.0, eta=0.05), field: value}
    with pytest.raises(SoilInputError, match=f"field '{field}'.*beyond the float range"):
        rd.Layer(**row)
    rows = [row, dict(thickness=None, E=1e8, nu=0.3, rho=2000.0, eta=0.05)]
    with pytest.raises(SoilInputError, match=f"layer 0, field '{field}'") as err:
        rd.SoilProfile.from_rows(rows)
    assert (err.value.layer, err.value.field) == (0, field)


@pytest.mark.parametrize("cs, cp, field", [(100.0, 1e155, "cp"), (100.0, 10**400, "cp"),
                                           (1e154, 1e155, "cs"), (1e49, 1e50, "cs")])
def test_wave_speeds_that_overflow_name_the_field(cs, cp, field):
    """c_P ≈ 1e155 used to raise OverflowError (c_P**2); c_S = 1e49 m/s gives E ≈ 1e98·ρ, beyond
    the representable moduli."""
    rows = [dict(thickness=1.0, cs=80.0, cp=300.0, rho=1700.0, eta=0.02),
            dict(thickness=None, cs=cs, cp=cp, rho=1000.0, eta=0.02)]
    with pytest.raises(SoilInputError, match=f"layer 1, field '{field}'") as err:
        rd.SoilProfile.from_rows(rows)
    assert (err.value.layer, err.value.field) == (1, field)


@pytest.mark.parametrize("E, rho, field", [(1e10, 1e-309, "rho"), (1e-309, 1800.0, "E"),
                                           (5e-324, 1800.0, "E"), (1e90, 1e-99, "rho"),
                                           (1e-99, 1e90, "E"), (1e99, 1e-3, "E")])
def test_moduli_and_densities_whose_wave_speed_is_not_representable_name_the_field(E, rho,
                                                                                   field):
    """E/ρ → inf or 0 (a subnormal density gave c_S = inf): refused, naming layer and field."""
    with pytest.raises(SoilInputError, match=f"layer 2, field '{field}'"):
        rd.SoilProfile([rd.Layer(1.0, 1e7, 0.3, 1800.0), rd.Layer(2.0, 2e7, 0.3, 1800.0),
                        rd.Layer(None, 1e8, 0.3, 2000.0)]).replace_layer(2, E=E, rho=rho)


def test_extreme_but_representable_layers_give_finite_flexibilities():
    """At the edges of the accepted range the kernel still returns finite values."""
    import numpy as np

    from rail_dyn.soil.kernel import surface_flexibility

    for lay in (rd.Layer(None, 1e100, 0.3, 1e50), rd.Layer(None, 1e-60, 0.49, 1e-100),
                rd.Layer(None, 1e3, 0.0, 1e-3)):
        f = surface_flexibility(rd.SoilProfile([lay]), [1e-3, 1.0, 30.0], 2 * np.pi * 50)
        assert np.all(np.isfinite(f.zz)) and np.all(np.isfinite(f.tt))


def test_loss_factor_beyond_the_representable_range_names_eta():
    with pytest.raises(SoilInputError, match="field 'eta'"):
        rd.Layer(None, 1e7, 0.3, 1800.0, 1e11)
