"""Complex frequencies ω = ω_r − iε (the finite solver's exponential window, Kausel & Roësset):
closed-form half-space kernel, analytic continuation (Cauchy–Riemann), decay → 0, caching."""

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.soil import green
from rail_dyn.soil.kernel import KERNEL_COUNTER, surface_flexibility


def _lamb_kernel(layer, k, w, damping="hysteretic+viscous"):
    """Homogeneous half-space, closed form (Lamb's problem in the (k, ω) domain, exp(+iωt)):
    G_zz = k_s²ν_p / (μ[4k²ν_pν_s − (2k² − k_s²)²]),  G_tt = 1/(μν_s)."""
    mu, lam = layer.complex_moduli(w, damping)
    ks2 = layer.rho * w * w / mu
    kp2 = layer.rho * w * w / (lam + 2 * mu)
    nup, nus = np.sqrt(k * k - kp2 + 0j), np.sqrt(k * k - ks2 + 0j)
    zz = ks2 * nup / (mu * (4 * k * k * nup * nus - (2 * k * k - ks2) ** 2))
    return zz, 1 / (mu * nus)


@pytest.mark.parametrize("eps", [0.0, 0.3, 3.0])
@pytest.mark.parametrize("w_r", [2 * np.pi * 5, -2 * np.pi * 20])
def test_halfspace_at_complex_frequency_equals_closed_form(w_r, eps):
    p = rd.SoilProfile.homogeneous(8e7, 0.3, 1900.0, 0.01)
    w = complex(w_r, -eps)
    k = np.linspace(0.05, 3.0, 200)
    f = surface_flexibility(p, k, w)
    w_pos = w if w_r > 0 else -np.conj(w)
    zz, tt = _lamb_kernel(p.layers[0], k, w_pos)
    if w_r < 0:                                  # real signals: X(ω) = conj X(−conj ω)
        zz, tt = np.conj(zz), np.conj(tt)
    np.testing.assert_allclose(f.zz, zz, rtol=1e-9)
    np.testing.assert_allclose(f.tt, tt, rtol=1e-9)


def test_complex_frequency_is_the_analytic_continuation_on_a_layered_profile():
    """Cauchy–Riemann: F(ω − iε) = F(ω) − iε F′(ω) + O(ε²) for Re ω > 0 (the hysteretic sign is
    constant there and the viscous term is continued analytically)."""
    p = rd.presets.site("ledsgaard")
    k = np.linspace(0.05, 2.0, 80)
    w, eps, h = 2 * np.pi * 8.0, 1e-3, 1e-3
    dF = (surface_flexibility(p, k, w + h).zz - surface_flexibility(p, k, w - h).zz) / (2 * h)
    taylor = surface_flexibility(p, k, w).zz - 1j * eps * dF
    got = surface_flexibility(p, k, w - 1j * eps).zz
    scale = np.abs(surface_flexibility(p, k, w).zz).max()
    assert np.abs(got - taylor).max() / scale < 1e-5
    # and it is not the real-frequency value (the decay changes the result at first order)
    assert np.abs(got - surface_flexibility(p, k, w).zz).max() / scale > 1e-5


def test_decay_to_zero_recovers_real_frequency_values():
    p = rd.presets.site("ledsgaard")
    k = np.linspace(0.0, 3.0, 50)
    a = surface_flexibility(p, k, 30.0)
    b = surface_flexibility(p, k, 30.0 - 1e-12j)
    np.testing.assert_allclose(b.zz, a.zz, rtol=1e-9)


def test_upper_half_plane_is_refused():
    p = rd.presets.site("ledsgaard")
    with pytest.raises(ValueError, match="Im omega"):
        surface_flexibility(p, 0.5, 10 + 1j)


def test_decayed_one_dimensional_column_limit_is_analytic():
    """k → 0 (kh ≪ 1 and k ≪ ω/c_P of the base): a layer over a half-space compresses as a 1-D
    column (the Winkler-like limit), closed form at complex ω with M = λ+2μ, k_p = ω√(ρ/M):
    K = M k_p cot(k_p h) − (M k_p / sin k_p h)² / (M k_p cot(k_p h) + i M_b k_pb),  G_zz = 1/K
    (the base radiating a down-going P wave, impedance i·M_b·k_pb for exp(+iωt))."""
    lay = rd.Layer(2.0, 5e7, 0.3, 1800.0, 0.02)
    base = rd.Layer(None, 5e9, 0.3, 2000.0, 0.02)
    p = rd.SoilProfile([lay, base])
    k = np.array([1e-6])
    w = 2 * np.pi * 6.0

    def column(wc):
        mu, lam = lay.complex_moduli(wc)
        M = lam + 2 * mu
        kp = wc * np.sqrt(lay.rho / M)
        mub, lamb = base.complex_moduli(wc)
        Mb = lamb + 2 * mub
        kpb = wc * np.sqrt(base.rho / Mb)
        ktt = M * kp / np.tan(kp * lay.thickness)
        ktb = -M * kp / np.sin(kp * lay.thickness)
        return 1 / (ktt - ktb**2 / (ktt + 1j * Mb * kpb))

    for eps in (0.0, 0.5, 3.0):
        wc = w - 1j * eps
        got = surface_flexibility(p, k, wc).zz[0]
        assert abs(got / column(wc) - 1) < 1e-3, (eps, got, column(wc))
    # the decay changes the value (so the check above is not trivially the real-ω one)
    assert abs(column(w - 3j) / column(w) - 1) > 1e-2


def test_nodal_flexibility_decay_matches_hankel_route_and_is_cached_per_decay():
    p = rd.SoilProfile([rd.Layer(2.0, 3e7, 0.3, 1700, 0.04), rd.Layer(None, 9e7, 0.3, 1900, 0.04)])
    decay = 1.5
    nf = green.nodal_flexibility(p, 121, 0.67, 4.0, 10.0, decay=decay)
    idx = np.array([0, 5, 30, 120])
    for m in (1, 10, 30):
        h = green.nodal_flexibility_hankel(p, idx * 0.67, nf.omega[m] - 1j * decay)
        err = np.abs(nf.zz[m, idx] - h) / np.abs(h[0])
        assert err.max() < 5e-3, (m, err)
    before = KERNEL_COUNTER.value
    again = green.nodal_flexibility(p, 121, 0.67, 4.0, 10.0, decay=decay)
    assert again is nf and KERNEL_COUNTER.value == before
    plain = green.nodal_flexibility(p, 121, 0.67, 4.0, 10.0)
    assert KERNEL_COUNTER.value > before          # a different decay is a different table
    assert np.abs(plain.zz - nf.zz).max() > 1e-3 * np.abs(plain.zz).max()
    tiny = green.nodal_flexibility(p, 121, 0.67, 4.0, 10.0, decay=1e-9)
    np.testing.assert_allclose(tiny.zz, plain.zz, rtol=1e-6, atol=1e-9 * np.abs(plain.zz).max())
    with pytest.raises(ValueError, match="decay"):
        green.nodal_flexibility(p, 121, 0.67, 4.0, 10.0, decay=-1.0)


def test_strip_flexibility_at_complex_frequency_is_conjugate_symmetric():
    p = rd.presets.site("peat_over_sand")
    a = green.strip_flexibility(p, 0.4, 20.0 - 0.5j)
    b = green.strip_flexibility(p, 0.4, -20.0 - 0.5j)
    np.testing.assert_allclose(b.zz, np.conj(a.zz), rtol=1e-12)
    c = green.strip_flexibility(p, 0.4, 20.0)
    assert abs(a.zz - c.zz) > 1e-4 * abs(c.zz)
