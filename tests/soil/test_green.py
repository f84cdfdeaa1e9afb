"""Strip and nodal Green's functions: independent routes, closed forms, convergence, reuse."""

import numpy as np
import pytest
from scipy.integrate import quad

import rail_dyn as rd
from rail_dyn.cache import CACHE
from rail_dyn.soil import green
from rail_dyn.soil.kernel import KERNEL_COUNTER, surface_flexibility


def _brute_strip(p, kx, w, sigma=1.5):
    """F_zz by adaptive quadrature over k_y (no slowness grid, no product weights)."""
    def part(ky, real):
        z = surface_flexibility(p, np.hypot(kx, ky), w).zz * np.exp(-0.5 * (kx**2 + ky**2)
                                                                    * sigma**2)
        return z.real if real else z.imag
    re = quad(part, 0, 8, args=(True,), limit=4000, epsrel=1e-9, epsabs=0)[0]
    im = quad(part, 0, 8, args=(False,), limit=4000, epsrel=1e-9, epsabs=0)[0]
    return (re + 1j * im) / np.pi


@pytest.mark.parametrize("kx, v", [(0.05, 50.0), (0.3, 50.0), (1.0, 30.0), (0.6, 80.0)])
def test_strip_on_ray_matches_adaptive_quadrature(kx, v):
    p = rd.presets.site("ledsgaard")
    ref = _brute_strip(p, kx, kx * v)
    ray = green.strip_flexibility_on_ray(p, v, np.array([-kx])).zz[0]   # k_x < 0 ⇒ ω > 0
    direct = green.strip_flexibility(p, kx, kx * v).zz
    assert abs(direct / ref - 1) < 2e-3
    assert abs(ray / ref - 1) < 5e-3      # + interpolation in log ω along the ray


def test_ray_symmetries():
    p = rd.presets.site("peat_over_sand")
    kx = np.linspace(0.02, 2.0, 40)
    a = green.strip_flexibility_on_ray(p, 40.0, kx)
    b = green.strip_flexibility_on_ray(p, 40.0, -kx)
    np.testing.assert_allclose(a.zz, np.conj(b.zz))       # real field ⇒ X(−k,−ω) = conj X(k,ω)
    np.testing.assert_allclose(a.xz, np.conj(b.xz))


def test_strip_static_homogeneous_plane_strain_limit():
    """A uniform-in-x load (k_x → 0 at fixed ω) on the bell: check the 2-D strip against the
    k_y quadrature of Boussinesq (1−ν)/(μk)·W."""
    p = rd.SoilProfile.homogeneous(1e8, 0.3, 2000.0, 0.0)
    mu = p.layers[0].mu
    kx = 0.4
    ref = quad(lambda ky: (1 - 0.3) / (mu * np.hypot(kx, ky)) * np.exp(-0.5 * (kx**2 + ky**2)
                                                                       * 1.5**2), 0, 20)[0] / np.pi
    got = green.strip_flexibility(p, kx, 1e-4).zz
    assert abs(got / ref - 1) < 2e-3


def test_nodal_flexibility_hankel_and_strip_routes_agree():
    p = rd.presets.site("ledsgaard")
    nf = green.nodal_flexibility(p, 301, 0.67, 8.0, 20.0)
    idx = np.array([0, 5, 30, 100, 300])
    for m in (1, 40, 120, 160):
        h = green.nodal_flexibility_hankel(p, idx * 0.67, nf.omega[m])
        err = np.abs(nf.zz[m, idx] - h) / np.abs(h[0])
        assert err.max() < 5e-3, (m, err)


def test_static_line_green_function_approaches_boussinesq():
    """Gaussian bell load, static: G(r) → (1−ν)/(2πμr) for r ≫ σ (1 % at r = 10σ)."""
    p = rd.SoilProfile.homogeneous(1e8, 0.3, 2000.0, 0.0)
    sigma, dx = 1.5, 0.5
    nf = green.nodal_flexibility(p, 200, dx, 8.0, 1.0, sigma=sigma)
    mu = p.layers[0].mu
    j = int(10 * sigma / dx)
    bous = (1 - 0.3) / (2 * np.pi * mu * (j * dx))
    assert nf.zz[0, j].real / bous == pytest.approx(1.0, abs=0.01)
    # horizontal displacement toward the load (Boussinesq u_r = −(1−2ν)P/(4πμr))
    assert nf.xz[0, j].real / (-(1 - 0.6) / (4 * np.pi * mu * j * dx)) == pytest.approx(1, abs=0.02)


def test_line_green_function_converges_with_wavenumber_resolution():
    p = rd.presets.site("ledsgaard")
    idx = np.array([0, 10, 100])
    coarse = green.nodal_flexibility(p, 101, 0.67, 4.0, 10.0, rel=4e-3)
    fine = green.nodal_flexibility(p, 101, 0.67, 4.0, 10.0, rel=1e-3)
    scale = np.abs(fine.zz[:, :1])
    err = np.abs(coarse.zz[:, idx] - fine.zz[:, idx]) / scale
    assert err.max() < 5e-3


def test_seed_midpoint_criterion_holds_on_the_grid():
    """Seed's error control: the average of neighbouring samples is within 1 % of the midpoint."""
    for name in ("ledsgaard", "peat_over_sand"):
        p = rd.presets.site(name)
        assert green.midpoint_error(p, 2 * np.pi * np.array([1.0, 5.0, 15.0, 30.0])) < 0.01


def test_second_speed_evaluates_no_kernel_and_cache_counts():
    p = rd.SoilProfile([rd.Layer(3.0, 2e7, 0.35, 1700, 0.03),
                        rd.Layer(None, 8e7, 0.3, 1900, 0.03)])
    green.strip_flexibility_on_ray(p, 30.0, np.linspace(-2, 2, 64))
    before, hits = KERNEL_COUNTER.value, CACHE.stats()["hits"]
    for v in (35.0, 50.0, 70.0):
        green.strip_flexibility_on_ray(p, v, np.linspace(-2, 2, 64))
    assert KERNEL_COUNTER.value == before
    assert CACHE.stats()["hits"] >= hits + 3


def test_shorter_window_served_from_longer_table():
    p = rd.SoilProfile([rd.Layer(2.0, 3e7, 0.3, 1700, 0.04), rd.Layer(None, 9e7, 0.3, 1900, 0.04)])
    long = green.nodal_flexibility(p, 50, 0.67, 8.0, 5.0)
    before = KERNEL_COUNTER.value
    short = green.nodal_flexibility(p, 50, 0.67, 4.0, 5.0)
    assert KERNEL_COUNTER.value == before
    np.testing.assert_array_equal(short.zz, long.zz[::2])
    np.testing.assert_allclose(short.omega, 2 * np.pi * np.arange(short.omega.size) / 4.0)


def test_ladder_window():
    assert green.ladder_window(7.9) == 8.0
    assert green.ladder_window(8.0) == 8.0
    assert green.ladder_window(8.1) == 16.0
    assert green.ladder_window(0.3) == 1.0
    with pytest.raises(ValueError):
        green.ladder_window(0.0)


def test_bad_coupling_and_sigma():
    p = rd.presets.site("homogeneous_clay")
    with pytest.raises(ValueError, match="coupling"):
        green.strip_flexibility(p, 0.1, 1.0, coupling="glue")
    with pytest.raises(ValueError, match="sigma"):
        green.strip_flexibility(p, 0.1, 1.0, sigma=-1)
    with pytest.raises(ValueError, match="speed"):
        green.strip_flexibility_on_ray(p, 0.0, [0.1])


def test_two_threads_asking_for_one_site_build_its_table_once():
    import threading

    p = rd.SoilProfile([rd.Layer(1.5, 2.5e7, 0.3, 1700, 0.035),
                        rd.Layer(None, 7e7, 0.3, 1900, 0.035)])
    before = CACHE.stats()["computations"]
    out = []
    threads = [threading.Thread(target=lambda: out.append(green.moving_table(p)))
               for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert out[0] is out[1]
    # one slowness grid + one table, whichever thread got there first
    assert CACHE.stats()["computations"] - before == 2


def test_batched_ray_products_equal_the_one_speed_products():
    """green.ray_values_batch (one matrix product for many speeds) gives the strip flexibility
    of green.ray_values computed speed by speed, every component, to round-off; afterwards
    ray_values hands out the prepared objects."""
    import rail_dyn as rd
    from rail_dyn.soil import green

    soil = rd.presets.site("peat_over_sand")
    speeds = np.array([25.0, 48.0, 71.5, 160.0])
    kx = np.concatenate([-np.geomspace(0.01, 3.0, 50), np.geomspace(0.01, 3.0, 50)])
    one = [green.RayValues(green.moving_table(soil), float(v), "bell", 1.5).strip(kx)
           for v in speeds]
    batch = green.ray_values_batch(soil, speeds)
    for a, b in zip(one, batch, strict=True):
        sb = b.strip(kx)
        for c in ("zz", "xx", "xz"):
            ref = getattr(a, c)
            np.testing.assert_allclose(getattr(sb, c), ref, rtol=1e-11,
                                       atol=1e-11 * np.abs(ref).max())
    assert green.ray_values(soil, float(speeds[1])) is batch[1]


def test_ray_weights_from_the_first_live_column_equal_the_full_grid_weights():
    """RayValues computes the product-integration weights only from the column below σ = 1/v
    on (as table_products does): every weight below it is exactly zero on the full grid, and the
    rest are bit-identical, at slow and fast speeds."""
    from rail_dyn.soil.green import segment_weights

    s = np.geomspace(1 / 400.0, 0.08, 300)
    for v in (20.0, 57.3, 130.0, 399.0):
        sigma = 1.0 / v
        j = max(int(np.searchsorted(s, sigma)) - 1, 0)
        full = segment_weights(s, sigma)
        part = segment_weights(s[j:], sigma)
        for w_full, w_part in zip(full, part, strict=True):
            assert np.all(w_full[:j] == 0.0)
            np.testing.assert_array_equal(w_full[j:], w_part)


def _segment_weights_numpy(s, sigma):
    """The NumPy form of segment_weights before it was compiled (the reference)."""
    sigma = np.asarray(sigma, dtype=float)[..., None]
    s0, s1 = s[:-1], s[1:]
    a, b = np.maximum(s0, sigma), np.maximum(s1, sigma)
    live = b > a
    ra = np.sqrt(np.maximum(a * a - sigma * sigma, 0.0))
    rb = np.sqrt(np.maximum(b * b - sigma * sigma, 0.0))
    pos = live & (sigma > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        dL = np.where(pos, np.log((b + rb) / np.where(a > 0, a + ra, 1.0)), 0.0)
        dA = np.where(pos, np.arccos(np.clip(sigma / b, -1, 1))
                      - np.arccos(np.clip(sigma / np.where(a > 0, a, sigma), -1, 1)), 0.0)
    zz0, zz1 = rb - ra, 0.5 * (b * rb - a * ra + sigma * sigma * dL)
    rr0, rr1 = sigma * dA, sigma * sigma * dL
    rz0, rz1 = sigma * dL, sigma * (rb - ra)
    h = s1 - s0
    out = []
    for m0, m1 in ((zz0, zz1), (rr0, rr1), (zz0 - rr0, zz1 - rr1), (rz0, rz1)):
        m0, m1 = np.where(live, m0, 0.0), np.where(live, m1, 0.0)
        w = np.zeros(sigma.shape[:-1] + s.shape)
        w[..., :-1] += (s1 * m0 - m1) / h
        w[..., 1:] += (m1 - s0 * m0) / h
        out.append(w)
    return out


@pytest.mark.parametrize("sigma", [0.0, 1 / 399.0, 0.0123, np.array([0.0, 1 / 250.0, 0.03, 0.2]),
                                   np.array([[1 / 60.0, 1 / 90.0], [0.05, 1e-6]])])
def test_compiled_segment_weights_equal_the_numpy_formulas(sigma):
    """segment_weights (compiled, segment by segment) equals the NumPy closed forms to 1e-12 of
    the largest zz weight (the scale of all four: K_rr, K_tt ≤ K_zz; rr's moment σ·Δarccos
    carries a round-off of ~1e-16, amplified by (s₁m₀ − m₁)/h on 1 % steps, in either form:
    measured 7e-13 here, libm's arccos against NumPy's): σ = 0,
    inside the grid, at a node, beyond its end, and arrays of σ."""
    from rail_dyn.soil.green import segment_weights

    s = np.concatenate([[0.0], np.geomspace(1 / 400.0, 0.08, 300)])
    s = np.insert(s, 120, 0.0123)   # σ = 0.0123 falls on a node
    s.sort()
    got = segment_weights(s, sigma)
    refs = _segment_weights_numpy(s, sigma)
    scale = np.abs(refs[0]).max(axis=-1, keepdims=True)
    for g, ref in zip(got, refs, strict=True):
        assert g.shape == ref.shape
        assert np.all(np.abs(g - ref) <= 1e-12 * scale)
    # a σ inside the grid has weights; one beyond its end has none
    assert np.array_equal(scale[..., 0] > 0, np.asarray(sigma) < s[-1])
