"""rd.soil_displacement: Boussinesq at depth (wavenumber domain), the surface value, interfaces."""

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.soil.kernel import soil_displacement, surface_flexibility


@pytest.mark.parametrize("nu", [0.25, 0.4, 0.49])
def test_boussinesq_at_depth_in_the_wavenumber_domain(nu):
    """ω → 0 on a homogeneous half-space: G_zz(k, z) = (1+ν)(2(1−ν) + kz)e^{−kz}/(E k) and the
    radial companion (1+ν)((1−2ν) − kz)e^{−kz}/(E k), the engineering shear strain kernel
    2(1+ν)kz e^{−kz}/E — three decades of k, kz from 0 to 5."""
    E = 1e8
    p = rd.SoilProfile.homogeneous(E, nu, 2000.0, 0.0)
    for k in np.logspace(-2, 1, 16):
        z = np.linspace(0.0, 5.0, 26) / k
        d = soil_displacement(p, k, 1e-6, z)
        kz = k * z
        uz = (1 + nu) * (2 * (1 - nu) + kz) * np.exp(-kz) / (E * k)
        ur = (1 + nu) * ((1 - 2 * nu) - kz) * np.exp(-kz) / (E * k)
        grz = 2 * (1 + nu) * kz * np.exp(-kz) / E
        np.testing.assert_allclose(d.uz.real, uz, rtol=5e-3)
        # ur changes sign at kz = 1−2ν: compare against its scale
        assert np.abs(d.ur.real - ur).max() < 5e-3 * np.abs(ur).max()
        assert np.abs(d.grz.real - grz).max() < 5e-3 * np.abs(grz).max()
        assert d.uz.shape == z.shape


@pytest.mark.parametrize("w", [2 * np.pi * 3.0, 2 * np.pi * 25.0, 2 * np.pi * 12.0 - 1.5j])
def test_equals_surface_flexibility_at_the_surface(w):
    p = rd.presets.site("ledsgaard")
    k = np.linspace(0.0, 3.0, 61)
    d = soil_displacement(p, k, w, np.array([0.0, 2.0]))
    f = surface_flexibility(p, k, w)
    fin = np.isfinite(f.zz)
    np.testing.assert_allclose(d.uz[fin, 0], f.zz[fin], rtol=1e-9)
    np.testing.assert_allclose(d.ur[fin, 0], f.rz[fin], rtol=1e-7,
                               atol=1e-9 * np.abs(f.rz[fin]).max())   # reciprocity F12 = F21
    # free surface: σ_zz = −1 (the unit downward traction) and τ_rz = 0
    mu, lam = p.layers[0].complex_moduli(w)
    szz = lam * (d.ezz[:, 0] + d.ehh[:, 0]) + 2 * mu * d.ezz[:, 0]
    np.testing.assert_allclose(szz[fin], -1.0, atol=1e-8)
    assert np.abs(mu * d.grz[fin, 0]).max() < 1e-8


def test_negative_frequency_is_the_conjugate():
    p = rd.presets.site("peat_over_sand")
    k = np.linspace(0.05, 2.0, 20)
    z = np.array([0.5, 3.0, 12.0])
    a, b = soil_displacement(p, k, 30.0, z), soil_displacement(p, k, -30.0, z)
    np.testing.assert_allclose(b.uz, np.conj(a.uz))
    np.testing.assert_allclose(b.grz, np.conj(a.grz))


def test_layered_profile_continuous_across_interfaces():
    """Displacements and the tractions σ_zz, τ_rz (each side with its own moduli) are continuous
    at every interface; the strains jump where the stiffness does."""
    p = rd.presets.site("ledsgaard")
    k = np.linspace(0.02, 3.0, 40)
    w = 2 * np.pi * 15.0
    eps = 1e-7
    for j, zi in enumerate(p.depths[1:], start=1):
        d = soil_displacement(p, k, w, np.array([zi - eps, zi + eps]))
        scale = np.abs(d.uz).max()
        assert np.abs(d.uz[:, 0] - d.uz[:, 1]).max() < 1e-6 * scale
        assert np.abs(d.ur[:, 0] - d.ur[:, 1]).max() < 1e-6 * scale
        above, below = p.layers[j - 1], p.layers[j]
        tr = []
        for side, lay in ((0, above), (1, below)):
            mu, lam = lay.complex_moduli(w)
            tr.append((lam * (d.ezz[:, side] + d.ehh[:, side]) + 2 * mu * d.ezz[:, side],
                       mu * d.grz[:, side]))
        assert np.abs(tr[0][0] - tr[1][0]).max() < 1e-5
        assert np.abs(tr[0][1] - tr[1][1]).max() < 1e-5
        jump = np.abs(d.ezz[:, 0] - d.ezz[:, 1]).max() / np.abs(d.ezz).max()
        if above.E != below.E:
            assert jump > 1e-3               # a real discontinuity, so the check above bites


def test_within_a_layer_it_is_the_wave_solution_not_an_interpolation():
    """Splitting a layer at a depth changes nothing at that depth (and between)."""
    lay = dict(E=4e7, nu=0.33, rho=1800.0, eta=0.03)
    one = rd.SoilProfile([rd.Layer(6.0, **lay), rd.Layer(None, 2e8, 0.3, 2000.0, 0.03)])
    two = rd.SoilProfile([rd.Layer(2.5, **lay), rd.Layer(3.5, **lay),
                          rd.Layer(None, 2e8, 0.3, 2000.0, 0.03)])
    k = np.linspace(0.05, 2.5, 30)[:, None]
    z = np.array([0.7, 2.5, 4.1, 9.0])
    a, b = soil_displacement(one, k, 40.0, z), soil_displacement(two, k, 40.0, z)
    for name in ("uz", "ur", "ezz", "ehh", "grz"):
        x, y = getattr(a, name), getattr(b, name)
        np.testing.assert_allclose(y, x, rtol=1e-7, atol=1e-9 * np.abs(x).max())


def test_bad_depth():
    with pytest.raises(ValueError, match="depth"):
        soil_displacement(rd.presets.site("ledsgaard"), 0.5, 10.0, [-1.0])


def test_public_export():
    d = rd.soil_displacement(rd.presets.site("ledsgaard"), [0.5, 1.0], 10.0, [0.0, 1.0, 2.0])
    assert d.uz.shape == (2, 3)
