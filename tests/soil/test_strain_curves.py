"""Modulus-reduction and damping curves (rail_dyn.soil.strain_curves)."""

import math

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.soil.layers import SoilInputError
from rail_dyn.soil.strain_curves import (
    ATMOSPHERIC_PRESSURE,
    DarendeliCurve,
    HyperbolicCurve,
    TableCurve,
    curve_from_spec,
    masing_damping_hyperbolic,
    mean_effective_stress,
)

PA = ATMOSPHERIC_PRESSURE


# ---------------------------------------------------------------- Hardin–Drnevich hyperbola
def test_hyperbolic_published_point():
    """Hardin & Drnevich (1972b): G/G_max = ½ and ξ = ξ_max/2 + ξ_min at γ = γ_r; G/G_max = 1/11
    at 10 γ_r."""
    c = HyperbolicCurve(reference_strain=1e-3, damping_max=0.24, damping_min=0.01)
    assert float(c.modulus_ratio(1e-3)) == pytest.approx(0.5, rel=1e-12)
    assert float(c.damping(1e-3)) == pytest.approx(0.13, rel=1e-12)
    assert float(c.modulus_ratio(1e-2)) == pytest.approx(1 / 11, rel=1e-12)
    assert float(c.damping(0.0)) == pytest.approx(0.01)


# ---------------------------------------------------------------- Darendeli 2001
def test_darendeli_reference_strain_published_values():
    """Darendeli (2001) §9.2: γ_r = (0.0352 + 0.0010·PI·OCR^0.3246)·σ'^0.3483 %.

    PI = 0, OCR = 1, σ' = 1 atm: γ_r = 0.0352 % (the published PI = 0 curve at 1 atm);
    PI = 30, OCR = 1, σ' = 1 atm: 0.0652 %; PI = 0 at 4 atm: 0.0352·4^0.3483 = 0.0570 %."""
    assert DarendeliCurve(PI=0).reference_strain(PA) == pytest.approx(0.0352e-2, rel=1e-12)
    assert DarendeliCurve(PI=30).reference_strain(PA) == pytest.approx(0.0652e-2, rel=1e-12)
    assert DarendeliCurve(PI=0).reference_strain(4 * PA) == pytest.approx(
        0.0352e-2 * 4**0.3483, rel=1e-12)
    assert DarendeliCurve(PI=0).reference_strain(4 * PA) == pytest.approx(0.0570e-2, rel=2e-3)


def test_darendeli_modulus_and_damping_points():
    """PI = 0, OCR = 1, σ' = 1 atm, f = 1 Hz, N = 10 (Darendeli's reference curve):
    G/G_max(γ_r) = ½; G/G_max(0.1 %) = 1/(1 + (0.1/0.0352)^0.919) = 0.2770; D_min = 0.8005 %;
    D(0.1 %) = b·(G/G_max)^0.1·D_Masing + D_min with b = 0.6329 − 0.0057 ln 10 = 0.6198 and the
    hyperbola's Masing damping at x = 2.841 (c1 = 1.0014, c2 = −0.0013, c3 = 0.0000 at a =
    0.919) ≈ 13.8 % — the published PI = 0 curve gives ≈ 14 % at 0.1 %."""
    c = DarendeliCurve(PI=0)
    assert float(c.modulus_ratio(0.0352e-2, PA)) == pytest.approx(0.5, rel=1e-12)
    x = 0.1 / 0.0352
    assert float(c.modulus_ratio(1e-3, PA)) == pytest.approx(1 / (1 + x**0.919), rel=1e-12)
    assert float(c.modulus_ratio(1e-3, PA)) == pytest.approx(0.2770, abs=5e-4)
    assert c.damping_min(PA) == pytest.approx(0.008005, rel=1e-12)
    # independent evaluation of Eq. 9.3 written out here
    d1 = 100 / math.pi * (4 * (x - math.log(1 + x)) * (1 + x) / x**2 - 2)
    a = 0.919
    c1, c2, c3 = (-1.1143 * a * a + 1.8618 * a + 0.2523, 0.0805 * a * a - 0.0710 * a - 0.0095,
                  -0.0005 * a * a + 0.0002 * a + 0.0003)
    dm = c1 * d1 + c2 * d1**2 + c3 * d1**3
    b = 0.6329 - 0.0057 * math.log(10)
    expected = (b * (1 / (1 + x**a)) ** 0.1 * dm + 0.8005) / 100
    assert float(c.damping(1e-3, PA)) == pytest.approx(expected, rel=1e-10)
    assert 0.13 < expected < 0.15


def test_darendeli_trends():
    """Higher PI and higher confinement: more linear (larger γ_r), less damping at a strain."""
    lo, hi = DarendeliCurve(PI=0), DarendeliCurve(PI=50)
    g = 3e-4
    assert hi.modulus_ratio(g, PA) > lo.modulus_ratio(g, PA)
    assert hi.damping(g, PA) < lo.damping(g, PA)
    assert lo.modulus_ratio(g, 4 * PA) > lo.modulus_ratio(g, PA)
    gam = np.logspace(-7, -2, 80)  # (the model's damping peaks beyond ~3 % strain)
    assert np.all(np.diff(hi.modulus_ratio(gam, PA)) < 0)
    assert np.all(np.diff(hi.damping(gam, PA)) > 0)


def test_masing_series_matches_closed_form():
    """The small-strain series of the Masing damping joins the closed form continuously."""
    x = np.array([0.999e-3, 1.001e-3])
    d = masing_damping_hyperbolic(x)
    assert d[1] / d[0] == pytest.approx(1.001 / 0.999, rel=1e-6)
    assert float(masing_damping_hyperbolic(1e-5)) == pytest.approx(2e-5 / (3 * math.pi),
                                                                   rel=1e-4)


# ---------------------------------------------------------------- user table
def test_table_interpolates_in_log_strain():
    t = TableCurve([1e-5, 1e-4, 1e-3], [1.0, 0.8, 0.4], [0.01, 0.03, 0.09])
    assert float(t.modulus_ratio(math.sqrt(1e-5 * 1e-4))) == pytest.approx(0.9)
    assert float(t.damping(1e-3)) == pytest.approx(0.09)
    assert float(t.modulus_ratio(1.0)) == pytest.approx(0.4)   # held beyond the table


@pytest.mark.parametrize("kwargs, field", [
    (dict(strain=[1e-5, 1e-4, 1e-3], modulus_ratio=[1.0, 0.9, 0.95], damping=[0.01, 0.02, 0.03]),
     "modulus_ratio"),
    (dict(strain=[1e-5, 1e-4, 1e-3], modulus_ratio=[1.0, 0.9, 0.8], damping=[0.01, 0.03, 0.02]),
     "damping"),
    (dict(strain=[1e-4, 1e-5, 1e-3], modulus_ratio=[1.0, 0.9, 0.8], damping=[0.01, 0.02, 0.03]),
     "strain"),
    (dict(strain=[1e-5, 1e-4], modulus_ratio=[1.0, 0.9, 0.8], damping=[0.01, 0.02]),
     "modulus_ratio"),
])
def test_table_bad_input_names_layer_and_field(kwargs, field):
    with pytest.raises(SoilInputError) as err:
        curve_from_spec({"model": "table", **kwargs}, layer=2)
    assert err.value.layer == 2 and err.value.field == field
    assert "layer 2" in str(err.value) and field in str(err.value)


@pytest.mark.parametrize("spec, field", [
    ({"model": "hyperbolic", "reference_strain": 0.0}, "reference_strain"),
    ({"model": "hyperbolic", "reference_strain": -1e-3}, "reference_strain"),
    ({"model": "darendeli", "PI": -5}, "PI"),
    ({"model": "darendeli", "PI": 20, "OCR": 0.5}, "OCR"),
    ({"model": "darendeli", "PI": 20, "colour": 1}, "colour"),
    ({"model": "spline"}, "model"),
])
def test_bad_curve_specs(spec, field):
    with pytest.raises(SoilInputError) as err:
        curve_from_spec(spec, layer=1)
    assert err.value.layer == 1 and err.value.field == field


def test_direct_construction_names_field():
    with pytest.raises(SoilInputError, match="reference_strain"):
        rd.HyperbolicCurve(reference_strain=0.0)
    with pytest.raises(SoilInputError, match="PI"):
        rd.DarendeliCurve(PI=-1)


# ---------------------------------------------------------------- mean effective stress
def test_mean_effective_stress_two_layers():
    """σ'_v by hand: 2 m of ρ = 1500 above the water table at 2 m, then ρ = 1800:
    at 5 m σ'_v = (1500·2 + 1800·3)·9.81 − 1000·9.81·3; σ'_m = σ'_v(1 + 2·0.5)/3."""
    prof = rd.SoilProfile([rd.Layer(2.0, 5e6, 0.3, 1500.0), rd.Layer(None, 5e6, 0.3, 1800.0)])
    sv = (1500 * 2 + 1800 * 3) * 9.81 - 1000 * 9.81 * 3
    got = mean_effective_stress(prof, [5.0], water_table=2.0, K0=0.5)
    assert got[0] == pytest.approx(sv * 2 / 3, rel=1e-12)
    assert mean_effective_stress(prof, [1.0], 2.0, K0=1.0)[0] == pytest.approx(1500 * 9.81)


def test_mean_effective_stress_bad_input():
    prof = rd.SoilProfile([rd.Layer(None, 5e6, 0.3, 1800.0)])
    with pytest.raises(SoilInputError, match="water_table"):
        mean_effective_stress(prof, [1.0], water_table=-1.0)
    with pytest.raises(SoilInputError, match="K0"):
        mean_effective_stress(prof, [1.0], water_table=0.0, K0=0.0)


def test_strain_at_inverts_the_curves():
    """``strain_at`` (G/G_max → γ) of the hyperbolic and Darendeli curves (closed form) equals
    the bisection of the curve itself, and maps back to the ratio; a table's is the bisection."""
    from rail_dyn.soil.strain_curves import (
        STRAIN_SEARCH_RANGE,
        DarendeliCurve,
        HyperbolicCurve,
        TableCurve,
        bisect_strain,
    )

    curves = [(HyperbolicCurve(reference_strain=1e-3), None),
              (DarendeliCurve(PI=60.0, OCR=1.5), 25e3), (DarendeliCurve(PI=30.0, OCR=4.0), 8e3),
              (TableCurve([1e-5, 1e-3, 1e-2], [1.0, 0.5, 0.1], [0.01, 0.1, 0.2]), None)]
    for curve, sm in curves:
        for r in (0.999, 0.9, 0.5, 0.245, 0.11, 0.02):
            g = curve.strain_at(r, sm)
            assert g == pytest.approx(bisect_strain(curve, r, sm), rel=1e-12)
            if STRAIN_SEARCH_RANGE[0] < g < STRAIN_SEARCH_RANGE[1]:
                assert float(curve.modulus_ratio(g, sm)) == pytest.approx(r, rel=1e-12)
