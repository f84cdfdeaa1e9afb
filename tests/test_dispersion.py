"""Critical-speed estimates and dispersion-map data against closed forms: beam on a Winkler bed
(c(k)² = (EIk⁴ + k_w)/(m k²), min = v_cr) and a homogeneous half-space (one critical speed at c_R,
Dieterman & Metrikine 1996; Rayleigh ridge of the soil's strip flexibility)."""

import math

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.dispersion import critical_speed, dispersion_map, track_soil_dispersion_curve
from rail_dyn.soil.winkler import WinklerFoundation
from rail_dyn.solvers import SolverInputError
from rail_dyn.track import EulerBernoulliTrack


@pytest.mark.parametrize("EI, m, kw", [(1e8, 1e4, 1e7), (1e7, 5e3, 3e7), (1e9, 2e4, 3e7)])
def test_winkler_dispersion_curve_and_minimum_match_closed_form(EI, m, kw):
    track = EulerBernoulliTrack(EI=EI, mass=m, width=3.0, loss=0.01)
    k, c = track_soil_dispersion_curve(WinklerFoundation(kw), track)
    exact = np.sqrt((EI * k**4 + kw) / (m * k**2))
    ok = np.isfinite(c)
    assert ok.sum() > 50
    # the resonance locus lies within one 2 %-candidate step of the closed-form curve
    assert np.max(np.abs(c[ok] / exact[ok] - 1)) < 0.01
    v_cr = (4 * kw * EI / m**2) ** 0.25
    assert np.nanmin(c) == pytest.approx(v_cr, rel=1e-3)


def test_winkler_critical_speed_sweep_and_dispersion_agree_with_vcr():
    EI, m, kw = 1e8, 1e4, 1e7
    res = critical_speed(WinklerFoundation(kw), EulerBernoulliTrack(EI=EI, mass=m, width=3.0),
                         n_speeds=16)
    v_cr = (4 * kw * EI / m**2) ** 0.25
    assert res.track_soil_dispersion == pytest.approx(v_cr, rel=1e-3)
    # the refined sweep maximum: within the 1 km/h refinement bracket of v_cr (+ the small
    # shift of the maximum by the beam's loss factor 0.01)
    assert abs(res.sweep - v_cr) < rd.units.kmh_to_ms(1.0)
    tab = res.sweep_table
    assert tab.refined.any() and res.sweep in set(tab.speed)
    assert res.sweep_daf == pytest.approx(tab.daf.max(), rel=1e-12)
    assert math.isnan(res.soil_rayleigh_min)
    assert res.sweep_daf > 5


def test_halfspace_critical_speed_estimates_near_rayleigh_speed():
    soil = rd.presets.site("homogeneous_clay")
    cr = soil.layers[0].cr
    res = critical_speed(soil, EulerBernoulliTrack(EI=1e9, mass=1000.0), n_speeds=16)
    assert res.soil_rayleigh_min == pytest.approx(cr, rel=5e-3)
    assert abs(res.sweep / cr - 1) < 0.05
    assert abs(res.track_soil_dispersion / cr - 1) < 0.05


def test_soil_map_has_rayleigh_ridge_and_modal_curve():
    soil = rd.presets.site("homogeneous_clay")
    cr = soil.layers[0].cr
    f = np.array([6.0, 12.0, 18.0])
    k = np.linspace(0.3, 3.0, 271)
    # a narrow coupling (σ = 0.3 m) so the bell does not filter the ridge away at 18 Hz
    m = dispersion_map(soil, k=k, f=f, n_modes=1, sigma=0.3)
    assert m.magnitude.shape == (f.size, k.size)
    assert m.quantity.startswith("soil")
    for row, fi in zip(m.magnitude, f, strict=True):
        kr = 2 * np.pi * fi / cr
        window = (k > 0.8 * kr) & (k < 1.2 * kr)
        j = int(np.argmax(np.where(window, row, 0.0)))
        assert k[j] == pytest.approx(kr, rel=0.02)  # the Rayleigh pole k = ω/c_R
        assert row[j] > 1.5 * max(row[window][0], row[window][-1])  # a real peak
    np.testing.assert_allclose(m.mode_c[0], cr, rtol=5e-3)
    np.testing.assert_allclose(m.mode_k[0], 2 * np.pi * m.mode_f / m.mode_c[0])
    assert m.layers[0].cr == pytest.approx(cr) and m.layers[0].cp > m.layers[0].cs > cr
    np.testing.assert_allclose(m.speed_line(cr, k), cr * k / (2 * np.pi))


def test_track_map_ridge_on_winkler_follows_beam_dispersion():
    EI, m_, kw = 1e8, 1e4, 1e7
    track = EulerBernoulliTrack(EI=EI, mass=m_, width=3.0, loss=0.01)
    k = np.array([0.2, 0.5, 1.0])
    f = np.linspace(0.5, 40.0, 3951)
    m = dispersion_map(WinklerFoundation(kw), track, k=k, f=f)
    ridge_f = f[np.argmax(m.magnitude, axis=0)]
    exact = np.sqrt((EI * k**4 + kw) / m_) / (2 * np.pi)  # free vibration ω² = (EIk⁴ + k_w)/m
    np.testing.assert_allclose(ridge_f, exact, atol=0.02)
    assert m.layers == () and m.quantity.startswith("track")


def test_bad_map_grid_names_field():
    with pytest.raises(SolverInputError) as err:
        dispersion_map(WinklerFoundation(1e7), k=[-1.0, 1.0])
    assert err.value.field == "k"


def test_ledsgaard_soil_mode_minimum_over_excitable_wavenumbers():
    """DATA.md: the lowest fundamental-mode phase velocity is about 45–47 m/s. Above ~20 Hz the
    mode is trapped in the soft organic clay (c → 41 m/s) at k beyond what the bell excites."""
    from rail_dyn.dispersion import soil_rayleigh_min

    p = rd.presets.site("ledsgaard")
    assert 45.0 <= soil_rayleigh_min(p, k_max=2.0 / 1.5) <= 47.5
    assert soil_rayleigh_min(p) < 43.0


@pytest.mark.slow
def test_ledsgaard_default_critical_speed_is_the_global_maximum_of_a_fine_scan():
    """Under the X2000 the Ledsgaard DAF has two close maxima (≈173.5 and ≈176 km/h, DAF within
    0.3 %) inside one step of the default 60-speed grid: the default call must return the higher
    one — within 1 km/h of the best speed of a 0.25 km/h scan, and no lower than its DAF."""
    from rail_dyn.sweeps import speed_sweep
    from rail_dyn.units import kmh_to_ms, ms_to_kmh

    soil, track, train = (rd.presets.site("ledsgaard"), rd.presets.track("model1"),
                          rd.trains.x2000("axle"))
    res = critical_speed(soil, track, train)
    v_ref = res.reference_speed
    scan = speed_sweep(soil, track, train,
                       np.concatenate([[v_ref], kmh_to_ms(np.arange(165.1, 190.0, 0.25))]))
    best = int(scan.daf.idxmax())
    assert abs(ms_to_kmh(res.sweep) - ms_to_kmh(scan.speed[best])) <= 1.0
    assert res.sweep_daf >= scan.daf[best] * (1 - 1e-3)


@pytest.mark.parametrize("site", ["ledsgaard", "peat_over_sand", "homogeneous_clay"])
def test_map_strip_flexibility_equals_the_weight_matrix_sums(site):
    """The map's strip flexibility (compiled strip sums over the live columns only) equals the
    product integration written out with the weight matrices of ``segment_weights`` on the whole
    slowness grid, within 1e-12 of each component's largest value (rounding; a dropped
    segment, a wrong reused root/arccos or a wrong end column differs by ≫ 1e-6). k_x = 0
    (σ = 0) and a σ on a grid node are included."""
    from rail_dyn.soil import green
    from rail_dyn.soil.table_grids import cutoff_wavenumber, default_rel

    soil, sig = rd.presets.site(site), 1.5
    f = np.linspace(0.5, 30.0, 12)
    w = 2 * np.pi * f
    k_max = cutoff_wavenumber("bell", sig)
    s = green._grid(soil, np.unique(w), "bell", sig, k_max, default_rel(soil))
    k = np.append(np.linspace(0.0, 5.0, 41), s[s.size // 3] * w[4])
    K, W = np.meshgrid(k, w)
    got = green.strip_flexibility(soil, K, W, coupling="bell", sigma=sig)
    tab = green.kernel_table(soil, w, s, "bell", sig, k_max)
    ref = np.empty((3,) + K.shape, complex)
    for m, wm in enumerate(w):
        a, b, c, d = green.segment_weights(s, np.abs(k) / wm)
        pre = wm / np.pi
        ref[0, m] = pre * (a @ tab.zz[m])
        ref[1, m] = pre * (b @ tab.rr[m] + c @ tab.tt[m])
        ref[2, m] = 1j * pre * (d @ tab.rz[m])
    for i, name in enumerate(("zz", "xx", "xz")):
        scale = np.abs(ref[i]).max()
        assert scale > 0
        np.testing.assert_allclose(getattr(got, name), ref[i], rtol=0, atol=1e-12 * scale)


def test_critical_speed_finds_the_track_soil_resonance_once(monkeypatch):
    """Issue 10: one mechanism, one place. On a soil profile rd.critical_speed finds the
    track–soil resonance once (resonance_speed on the soil table's rays) and its sweep is seeded
    with that value; the per-wavenumber curve is not traced again. The estimate stays within
    1 % of that independent curve's minimum, and the sweep equals a sweep that finds its seeds
    itself over the same range."""
    import rail_dyn.solvers.moving as moving
    from rail_dyn import dispersion
    from rail_dyn.sweeps import speed_sweep

    soil, track = rd.presets.site("ledsgaard"), rd.presets.track("model1")
    train = rd.trains.x2000("axle")
    calls = {"ray": 0, "curve": 0}
    real_ray, real_curve = moving.resonance_speed, dispersion.track_soil_dispersion_curve

    def counted_ray(*a, **kw):
        calls["ray"] += 1
        return real_ray(*a, **kw)

    def counted_curve(*a, **kw):
        calls["curve"] += 1
        return real_curve(*a, **kw)

    monkeypatch.setattr(moving, "resonance_speed", counted_ray)
    monkeypatch.setattr(dispersion, "track_soil_dispersion_curve", counted_curve)
    est = critical_speed(soil, track, train, f_max=30.0, n_speeds=30)
    assert calls == {"ray": 1, "curve": 0}
    monkeypatch.undo()
    c_curve = np.nanmin(track_soil_dispersion_curve(soil, track)[1])
    assert abs(est.track_soil_dispersion / c_curve - 1) < 0.01
    crs = [lay.cr for lay in soil.layers]
    speeds = np.linspace(0.1 * min(crs), 1.3 * max(crs), 30)
    own = speed_sweep(soil, track, train, speeds, refine=True, f_max=30.0)
    assert est.track_soil_dispersion < min(crs) * 1.3  # the default range is the sweep's
    np.testing.assert_array_equal(own["speed"].to_numpy(), est.sweep_table["speed"].to_numpy())
    np.testing.assert_array_equal(own["daf"].to_numpy(), est.sweep_table["daf"].to_numpy())
