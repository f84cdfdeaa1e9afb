"""Stiffness-matrix kernel against closed forms (Boussinesq, Rayleigh, SH) and invariances."""

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.soil.kernel import surface_flexibility
from rail_dyn.soil.layers import VISCOUS_REFERENCE_HZ


def _half(nu, eta=0.0, E=1e8, rho=2000.0):
    return rd.SoilProfile.homogeneous(E, nu, rho, eta)


@pytest.mark.parametrize("nu", [0.0, 0.25, 0.4, 0.49])
def test_boussinesq_static_limit_over_three_decades(nu):
    p = _half(nu)
    mu = p.layers[0].mu
    k = np.logspace(-2, 1, 31)
    f = surface_flexibility(p, k, 1e-6)
    np.testing.assert_allclose(f.zz.real, (1 - nu) / (mu * k), rtol=5e-3)
    np.testing.assert_allclose(f.rr.real, (1 - nu) / (mu * k), rtol=5e-3)   # Cerruti
    np.testing.assert_allclose(f.tt.real, 1 / (mu * k), rtol=5e-3)
    np.testing.assert_allclose(f.rz.real, (1 - 2 * nu) / (2 * mu * k), rtol=5e-3, atol=1e-20)


def test_exact_zero_frequency_equals_static_limit():
    p = _half(0.3)
    k = np.array([0.1, 1.0])
    np.testing.assert_allclose(surface_flexibility(p, k, 0.0).zz,
                               surface_flexibility(p, k, 1e-9).zz, rtol=1e-6)
    assert np.isinf(surface_flexibility(p, 0.0, 0.0).zz)


@pytest.mark.parametrize("nu, f_hz", [(0.3, 10.0), (0.45, 25.0)])
def test_rayleigh_pole_of_lightly_damped_halfspace(nu, f_hz):
    p = _half(nu, eta=0.002)
    w = 2 * np.pi * f_hz
    kr = w / p.layers[0].cr
    k = np.linspace(0.8 * kr, 1.2 * kr, 40001)
    peak = k[np.argmax(np.abs(surface_flexibility(p, k, w).zz))]
    assert peak / kr == pytest.approx(1.0, abs=5e-3)


def test_splitting_a_halfspace_into_layers_changes_nothing():
    lay = dict(E=5e7, nu=0.35, rho=1900.0, eta=0.04)
    one = rd.SoilProfile([rd.Layer(None, **lay)])
    many = rd.SoilProfile([rd.Layer(1.5, **lay), rd.Layer(7.0, **lay), rd.Layer(None, **lay)])
    k = np.linspace(0.0, 4.0, 200)
    for w in (0.5, 60.0, 300.0):
        a, b = surface_flexibility(one, k, w), surface_flexibility(many, k, w)
        for c in ("zz", "rr", "rz", "tt"):
            np.testing.assert_allclose(getattr(b, c), getattr(a, c), rtol=1e-9,
                                       atol=1e-12 * np.abs(getattr(a, c)).max())


def test_conjugate_symmetry_in_frequency():
    p = rd.presets.site("ledsgaard")
    k = np.linspace(0.01, 3, 50)
    a, b = surface_flexibility(p, k, 40.0), surface_flexibility(p, k, -40.0)
    np.testing.assert_allclose(b.zz, np.conj(a.zz))
    np.testing.assert_allclose(b.rz, np.conj(a.rz))


def test_reciprocity_psv_flexibility_matrix_symmetric():
    """The P-SV flexibility in (i·u_x, u_z) is symmetric: build both off-diagonal terms."""
    from rail_dyn.soil.kernel import _evaluate, _inv2

    p = rd.presets.site("ledsgaard")
    k = np.linspace(0.05, 3.0, 60)
    w = np.full_like(k, 2 * np.pi * 8)
    K = _evaluate(p, k, w, stiffness=True)
    F11, F12, F21, F22 = _inv2(*K[:4])
    np.testing.assert_allclose(F12, F21, rtol=1e-8, atol=1e-10 * np.abs(F22).max())


def test_high_frequency_thick_layer_is_stable():
    """30 m layer at 100 Hz: ω·h/c_S ≈ 190 (Thomson–Haskell would overflow e^{k h} ≈ e^{600})."""
    top = rd.Layer(30.0, 2e7, 0.3, 1800.0, 0.0)
    base = rd.Layer(None, 2e8, 0.3, 2000.0, 0.02)
    p = rd.SoilProfile([top, base])
    w = 2 * np.pi * 100
    k = np.linspace(0.0, 20.0, 4001)
    f = surface_flexibility(p, k, w)
    assert np.all(np.isfinite(f.zz)) and np.all(np.isfinite(f.rz))
    # deep evanescent waves do not see the base: equals the half-space of the top material
    far = k > 3 * w / top.cs
    alone = surface_flexibility(rd.SoilProfile([rd.Layer(None, 2e7, 0.3, 1800.0, 0.0)]),
                                k[far], w)
    np.testing.assert_allclose(f.zz[far], alone.zz, rtol=1e-9)


@pytest.mark.parametrize("f_hz", [7.0, 100.0, 230.0])
def test_damping_model_switch(f_hz):
    """At one real frequency f the default model μ0(1 + iη(1 + f/100 Hz)) is the hysteretic model
    with every loss factor scaled by (1 + f/100 Hz) (DESIGN §2.1), so the two kernels must agree to
    round-off — and differ from the hysteretic model with the unscaled η by far more."""
    p = rd.presets.site("ledsgaard")
    scale = 1 + f_hz / VISCOUS_REFERENCE_HZ
    scaled = rd.SoilProfile([rd.Layer(lay.thickness, lay.E, lay.nu, lay.rho, lay.eta * scale)
                             for lay in p.layers], damping="hysteretic")
    k = np.linspace(0.02, 3.0, 300)
    w = 2 * np.pi * f_hz
    viscous = surface_flexibility(p, k, w)
    hyst_scaled = surface_flexibility(scaled, k, w)
    hyst = surface_flexibility(p.with_damping("hysteretic"), k, w)
    for c in ("zz", "rr", "rz", "tt"):
        a, b = getattr(viscous, c), getattr(hyst_scaled, c)
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12 * np.abs(b).max())
    assert np.abs(viscous.zz - hyst.zz).max() > 1e-3 * np.abs(hyst.zz).max()
    # negative frequencies: both models are conjugate-symmetric (the loss term flips with ω)
    np.testing.assert_allclose(surface_flexibility(p, k, -w).zz, np.conj(viscous.zz),
                               rtol=1e-12)
