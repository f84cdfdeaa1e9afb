"""Strain-compatible (equivalent-linear) soil: strains at depth, the iteration, its limits."""

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import quad

import rail_dyn as rd
from rail_dyn.soil.equivalent_linear import (
    EquivalentLinear,
    EquivalentLinearError,
    centreline_strains,
)
from rail_dyn.soil.layers import SoilInputError
from rail_dyn.soil.strain_curves import HyperbolicCurve
from rail_dyn.solvers.grids import centred_grid


def boussinesq_axis_strain(P, E, nu, sigma, z):
    """ε_zz (extension positive) on the axis at depth z under a Gaussian pressure of total P and
    standard deviation σ on an elastic half-space: the Boussinesq point-load stresses
    (compression positive) σ_z = 3Pz³/(2πR⁵), σ_r + σ_θ = (P/2π)(3r²z/R⁵ − (1−2ν)z/R³)
    (Timoshenko & Goodier §138), ε_zz = −(σ_z − ν(σ_r+σ_θ))/E, integrated over the bell."""
    def point(r):
        R = math.hypot(r, z)
        sz = 3 * z**3 / (2 * math.pi * R**5)
        sh = (3 * r * r * z / R**5 - (1 - 2 * nu) * z / R**3) / (2 * math.pi)
        return -(sz - nu * sh) / E

    def bell(r):
        return math.exp(-r * r / (2 * sigma**2)) / (2 * math.pi * sigma**2) * 2 * math.pi * r

    # the bell is < e^-72 beyond 12σ; a longer interval only makes quad miss the bell
    val, _ = quad(lambda r: point(r) * bell(r), 0, 12 * sigma, limit=400)
    return P * val


def test_axis_strain_matches_boussinesq_slow_load():
    """Homogeneous half-space, one Gaussian bell (σ = 1.5 m, 100 kN) moving at 1 m/s (c_S =
    100 m/s: quasi-static to (v/c)² = 1e-4): ε_zz under the load within 1 % of Boussinesq
    integrated over the bell at 2, 5 and 10 m."""
    E, nu, rho = 48.0e6, 0.3, 1846.0   # c_S ≈ 100 m/s
    soil = rd.SoilProfile.homogeneous(E, nu, rho, eta=0.0)
    grid = centred_grid(0.0, 4000.0, 1 << 14)
    P = 1.0e5
    depths = np.array([2.0, 5.0, 10.0])
    strains = centreline_strains(soil, 1.0, grid, depths, contact_force=np.full(grid.n // 2, P),
                                 sigma=1.5)
    under = np.array([np.interp(0.0, strains.x, e) for e in strains.ezz])
    ref = np.array([boussinesq_axis_strain(P, E, nu, 1.5, z) for z in depths])
    assert np.all(ref < 0)
    np.testing.assert_allclose(under, ref, rtol=0.01)
    # symmetric about the load and largest (most compressive) under it
    i0 = int(np.argmin(np.abs(strains.x)))
    assert np.all(np.argmin(strains.ezz, axis=1) == i0)


# ---------------------------------------------------------------- the iteration
SOFT = rd.SoilProfile([rd.Layer.from_wave_speeds(2.0, 60.0, 400.0, 1500.0, 0.04),
                       rd.Layer.from_wave_speeds(None, 150.0, 1500.0, 1800.0, 0.04)])
TRACK = rd.EulerBernoulliTrack()
BOGIE = rd.trains.x2000("single")
SPEED = 40.0   # m/s: 0.72 c_S of the top layer, a dynamic case with strains ~1e-3
CURVES = [HyperbolicCurve(reference_strain=1e-3, damping_max=0.2), None]


def _simulate(train, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return rd.simulate(SOFT, TRACK, train, SPEED, **kw)


def test_small_load_limit_equals_linear():
    """Loads × 1e-6: the strains are ~1e-9, G/G_max = 1 to 1e-6, so the strain-compatible result
    equals the linear one within 0.1 % after scaling back."""
    tiny = rd.Train(BOGIE.positions, np.asarray(BOGIE.loads) * 1e-6)
    lin = _simulate(BOGIE)
    el = _simulate(tiny, soil_model=EquivalentLinear(CURVES, sublayer=1.0))
    sol = el.meta["equivalent_linear"]
    assert len(sol.sublayers) == 3 and len(sol.iterations) == 1
    np.testing.assert_allclose(sol.modulus_ratio, 1.0, atol=1e-5)
    assert el.peak_to_peak * 1e6 == pytest.approx(lin.peak_to_peak, rel=1e-3)
    assert el.peak_down * 1e6 == pytest.approx(lin.peak_down, rel=1e-3)


def test_converges_decreasing_and_independent_of_start():
    """The change per iteration decreases; starting from G/G_max = 0.3 everywhere converges to
    the same moduli within 1 % and the same peak-to-peak within 1 %."""
    model = EquivalentLinear(CURVES)
    a = model.solve(SOFT, TRACK, BOGIE, SPEED, start=np.ones(3))
    b = model.solve(SOFT, TRACK, BOGIE, SPEED, start=np.full(3, 0.3))
    h = a.history
    assert h.size >= 2 and h[-1] < 0.01
    assert np.all(np.diff(h) < 0)
    assert np.all(a.modulus_ratio[:2] < 0.9)   # the strains are large enough to matter
    assert a.modulus_ratio[2] == 1.0           # the half-space kept linear (no curve)
    np.testing.assert_allclose(b.modulus_ratio, a.modulus_ratio, rtol=0.01)
    ra = rd.simulate(a.profile, TRACK, BOGIE, SPEED)
    rb = rd.simulate(b.profile, TRACK, BOGIE, SPEED)
    assert rb.peak_to_peak == pytest.approx(ra.peak_to_peak, rel=0.01)
    # strain compatibility: the curves at the effective strains give the moduli used
    gam = a.effective_strain[:2]
    np.testing.assert_allclose(CURVES[0].modulus_ratio(gam), a.modulus_ratio[:2], rtol=0.01)


def test_not_converging_is_a_clear_error():
    model = EquivalentLinear(CURVES, max_iterations=1)
    with pytest.raises(EquivalentLinearError, match="did not converge in 1 iterations") as err:
        model.solve(SOFT, TRACK, BOGIE, SPEED, start=np.ones(3))
    assert len(err.value.history) == 1


@pytest.mark.parametrize("kwargs, field", [
    (dict(strain_ratio=0.0), "strain_ratio"),
    (dict(strain_ratio=1.5), "strain_ratio"),
    (dict(sublayer=0.0), "sublayer"),
    (dict(sublayer=-1.0), "sublayer"),
    (dict(strain_measure="von_mises"), "strain_measure"),
    (dict(water_table=-2.0), "water_table"),
])
def test_bad_settings_name_the_field(kwargs, field):
    with pytest.raises(SoilInputError) as err:
        EquivalentLinear(CURVES, **kwargs)
    assert err.value.field == field


def test_bad_curve_names_layer_and_field():
    with pytest.raises(SoilInputError) as err:
        EquivalentLinear([{"model": "hyperbolic", "reference_strain": 1e-3},
                          {"model": "darendeli", "PI": -3}])
    assert (err.value.layer, err.value.field) == (1, "PI")
    with pytest.raises(SoilInputError) as err:
        EquivalentLinear([{"model": "hyperbolic", "reference_strain": -1e-3}])
    assert (err.value.layer, err.value.field) == (0, "reference_strain")
    with pytest.raises(SoilInputError, match="3 curves given for a profile of 2 layers"):
        EquivalentLinear(CURVES + [None]).solve(SOFT, TRACK, BOGIE, SPEED)


def test_split_keeps_the_profile():
    """Sublayers ≤ 1 m, the same materials: the linear solution does not change."""
    prof = rd.SoilProfile([rd.Layer(2.5, 5e6, 0.45, 1500.0, 0.04),
                           rd.Layer(None, 5e7, 0.45, 1800.0, 0.04)])
    split, subs = EquivalentLinear([None, None], sublayer=1.0).split(prof)
    assert [s.layer for s in subs] == [0, 0, 0, 1]
    assert [lay.thickness for lay in split.layers[:3]] == pytest.approx([2.5 / 3] * 3)
    assert [s.mid for s in subs] == pytest.approx([2.5 / 6, 2.5 / 2, 2.5 * 5 / 6, 3.0])


def test_only_model1():
    with pytest.raises(rd.solvers.SolverInputError, match="Model 1") as err:
        EquivalentLinear(CURVES).solve(SOFT, rd.presets.track("model2"), BOGIE, SPEED)
    assert err.value.field == "track"


def test_sweep_warm_starts_from_previous_speed():
    """rd.speed_sweep passes soil_model through; the second speed starts from the first speed's
    converged moduli (the memo) and converges to the same state as a cold start within 1 %."""
    model = EquivalentLinear(CURVES)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        table = rd.speed_sweep(SOFT, TRACK, BOGIE, [SPEED - 4.0, SPEED], soil_model=model)
    assert list(table["speed"]) == [SPEED - 4.0, SPEED]
    warm = model.solve(SOFT, TRACK, BOGIE, SPEED)       # starts from the memo of SPEED
    cold = EquivalentLinear(CURVES).solve(SOFT, TRACK, BOGIE, SPEED)
    assert len(warm.iterations) <= len(cold.iterations)
    np.testing.assert_allclose(warm.modulus_ratio, cold.modulus_ratio, rtol=0.01)
    lin = rd.speed_sweep(SOFT, TRACK, BOGIE, [SPEED])["peak_to_peak"].iloc[0]
    assert table["peak_to_peak"].iloc[1] > 1.05 * lin          # softer soil: larger deflection


def test_finite_solver_takes_the_moving_moduli():
    """method="finite" with a soil model: the moduli of the moving iteration, then one finite
    run; with loads × 1e-6 it equals the linear finite run within 0.1 % after scaling back."""
    tiny = rd.Train(BOGIE.positions, np.asarray(BOGIE.loads) * 1e-6)
    opts = dict(method="finite", n_elements=160, f_max=12.0, observation=(70.0, 90.0))
    lin = _simulate(BOGIE, **opts)
    el = _simulate(tiny, soil_model=EquivalentLinear(CURVES), **opts)
    assert "moving iteration" in el.meta["soil_model"]
    assert el.meta["equivalent_linear"].profile.n_layers == 3
    assert el.peak_to_peak * 1e6 == pytest.approx(lin.peak_to_peak, rel=1e-3)


def test_dict_round_trip_and_unknown_key():
    """Scenario/CLI form: to_dict → from_dict is exact; an unknown key is named."""
    from rail_dyn.soil.equivalent_linear import ledsgaard_model

    m = ledsgaard_model(rd.presets.track("model1"), strain_ratio=0.5)
    back = EquivalentLinear.from_dict(m.to_dict())
    assert back.to_dict() == m.to_dict() and back.curves == m.curves
    assert m.surcharge == pytest.approx(18270.0 * 9.81 / 9.0)
    with pytest.raises(SoilInputError) as err:
        EquivalentLinear.from_dict({"curves": [], "strain_ration": 0.5})
    assert err.value.field == "strain_ration"


# ---------------------------------------------------------------- the fast paths
def test_half_range_without_pairs_equals_the_pairwise_maximum():
    """The half-range amplitude without the pairs (maximum shear: the branch-and-bound over
    directions; octahedral: convex hull and functionals) equals ½·max over all pairs of
    γ(ε(x₁) − ε(x₂)) (brute force) to the stated error, from below. Depth 2 has ε_yy chosen so
    that c = ε_yy − ½(ε_xx + ε_zz) = 0 (the in-plane family 2|Δp| decides), depth 3 a large
    ε_yy (the family |Δp| + |Δc| decides)."""
    from rail_dyn.soil.equivalent_linear import HALF_RANGE_RTOL, CentrelineStrains

    rng = np.random.default_rng(7)
    n = 120
    comps = [rng.normal(size=(4, n)).cumsum(axis=1) for _ in range(4)]
    comps[1][2] = 0.5 * (comps[0][2] + comps[2][2])
    comps[1][3] *= 5.0
    s = CentrelineStrains(np.arange(n) * 0.5, np.array([1.0, 2.0, 3.0, 4.0]), *comps)
    stack = np.stack([s.exx, s.eyy, s.ezz, s.gxz])
    for measure, rtol in (("max_shear", 2 * HALF_RANGE_RTOL), ("octahedral", 3e-3)):
        brute = []
        for i in range(4):
            c = stack[:, i]
            d = c[:, :, None] - c[:, None, :]
            e1, e2, e3 = CentrelineStrains(s.x[:1], s.depth[:1], *d).principal()
            g = e1 - e3 if measure == "max_shear" else \
                (2 / 3) * np.sqrt((e1 - e2) ** 2 + (e2 - e3) ** 2 + (e3 - e1) ** 2)
            brute.append(0.5 * g.max())
        fast = s.peak_shear_strain(measure, "half_range")
        assert np.all(fast <= np.array(brute) * (1 + 1e-12))      # a lower bound …
        np.testing.assert_allclose(fast, brute, rtol=rtol)         # … within the stated error
        # the closed forms of the measures equal the sorted principal strains
        e1, e2, e3 = s.principal()
        ref = e1 - e3 if measure == "max_shear" else \
            (2 / 3) * np.sqrt((e1 - e2) ** 2 + (e2 - e3) ** 2 + (e3 - e1) ** 2)
        np.testing.assert_allclose(s.shear_strain(measure), ref, rtol=1e-12, atol=1e-12)


def test_ray_receptance_matches_the_site_table():
    """The single-speed ray (the iteration's soil) against the moving solver's site table:
    Ledsgaard, X2000, the peak-to-peak within 0.5 % ("full" steps) and 1 % ("coarse")."""
    from rail_dyn.soil.equivalent_linear import ray_moving_solution

    soil = rd.presets.site("ledsgaard")
    track = rd.presets.track("model1")
    train = rd.trains.x2000("axle")
    for v in (kmh_to_ms_(185.0), kmh_to_ms_(70.0)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = rd.simulate(soil, track, train, v).peak_to_peak
        for table, tol in (("full", 0.005), ("coarse", 0.01)):
            sol, _ = ray_moving_solution(soil, track, train, v, [], soil_table=table)
            p2p = sol.profile.max() - sol.profile.min()
            assert p2p == pytest.approx(ref, rel=tol), (v, table)


def kmh_to_ms_(v):
    from rail_dyn.units import kmh_to_ms

    return float(kmh_to_ms(v))


def test_strain_compatible_sweep_keeps_failed_speeds_as_nan():
    from rail_dyn.soil.equivalent_linear import strain_compatible_sweep

    ok = strain_compatible_sweep(SOFT, TRACK, BOGIE, [SPEED - 4.0, SPEED],
                                 EquivalentLinear(CURVES))
    assert list(ok["converged"]) == [True, True] and ok["daf"].iloc[0] == 1.0
    assert np.all(ok["min_modulus_ratio"] < 0.9)
    bad = strain_compatible_sweep(SOFT, TRACK, BOGIE, [SPEED], EquivalentLinear(
        CURVES, max_iterations=1))
    assert not bad["converged"].iloc[0] and math.isnan(bad["peak_to_peak"].iloc[0])
    assert "did not converge" in bad.attrs["warnings"][0]


def test_settings_not_the_memo_make_the_model():
    """The warm-start memo is not a field: a fingerprint of the fields does not change when the
    model has solved a speed (the dashboard's snapshot of its inputs)."""
    from dataclasses import fields

    model = EquivalentLinear(CURVES)
    names = {f.name for f in fields(model)}
    assert "_memo" not in names and "_lock" not in names
    before = repr([getattr(model, n) for n in sorted(names - {"strain_function"})])
    model.solve(SOFT, TRACK, BOGIE, SPEED)
    assert repr([getattr(model, n) for n in sorted(names - {"strain_function"})]) == before


def test_ray_rows_from_the_grid_equal_all_rows():
    """The ray evaluated lazily (the moving grid's own wavenumbers as rows where the log rows
    would be denser, nothing below the grid but a margin) against all log rows of the ray (the
    spline through them, as before): Ledsgaard at 185 km/h and the soft test profile at 40 m/s,
    the peak-to-peak within 1e-5 and the strip flexibility on the grid within 1e-4 of its
    largest value, with fewer than 60 % of the kernel points; a request on a window twice as
    long (Δk/2, as the grid rule's doubling asks) adds its rows and still agrees."""
    from rail_dyn.soil.equivalent_linear import RayReceptance
    from rail_dyn.soil.green import KERNEL_COUNTER
    from rail_dyn.solvers.moving import solve_moving

    cases = [(rd.presets.site("ledsgaard"), rd.presets.track("model1"), rd.trains.x2000("axle"),
              kmh_to_ms_(185.0)), (SOFT, TRACK, BOGIE, SPEED)]
    for soil, track, train, v in cases:
        for table in ("coarse", "full"):
            counts, sols, recs = [], [], []
            for k_min in (None, 0.0):
                p0 = KERNEL_COUNTER.value
                rec = RayReceptance(soil, track, v, soil_table=table, k_min=k_min)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    sols.append(solve_moving(rec, train, v))
                counts.append(KERNEL_COUNTER.value - p0)
                recs.append(rec)
            lazy, every = sols
            p2p = [s.profile.max() - s.profile.min() for s in sols]
            assert p2p[0] == pytest.approx(p2p[1], rel=1e-5), (v, table)
            k = lazy.grid.k
            a, b = recs[0].strip(k).zz, recs[1].strip(k).zz
            assert np.abs(a - b).max() < 1e-4 * np.abs(b).max()
            assert counts[0] < 0.6 * counts[1], (v, table, counts)
            # a doubled window: Δk/2 from (½)Δk/2 up
            k2 = (np.arange(2 * k.size) + 0.5) * 0.5 * lazy.grid.dk
            before = recs[0].rows.size
            a2, b2 = recs[0].strip(k2).zz, recs[1].strip(k2).zz
            assert recs[0].rows.size > before
            assert np.abs(a2 - b2).max() < 1e-4 * np.abs(b2).max()


def test_strain_strips_beside_the_moving_solve_equal_one_after_the_other(monkeypatch):
    """The strain strips computed in a second thread beside the moving solve (for the grid
    rule's first window) give the same strains as computed after it; rows below that window
    (a grid on a longer window) are computed when asked for."""
    import rail_dyn.soil.equivalent_linear as el

    depths = np.array([0.5, 1.5, 3.0])
    out = {}
    for parallel in (True, False):
        monkeypatch.setattr(el, "PARALLEL_STRAINS", parallel)
        sol, st = el.ray_moving_solution(SOFT, TRACK, BOGIE, SPEED, depths)
        out[parallel] = st
    for name in ("exx", "eyy", "ezz", "gxz"):
        np.testing.assert_allclose(getattr(out[True], name), getattr(out[False], name),
                                   rtol=1e-12, atol=1e-15)
    rec = el.RayReceptance(SOFT, TRACK, SPEED)
    rec.prefetch_strains(depths, 0.01)
    have = len(rec._strip_rows)
    idx = rec.strain_rows(0.001)
    strips = rec.strain_strips(idx, depths)
    assert len(rec._strip_rows) > have and strips["ezz"].shape == (3, idx.size)
    fresh = el.RayReceptance(SOFT, TRACK, SPEED).strain_strips(idx, depths)
    # the slowness grid's far tail ends at k_max/ω of the lowest row of each batch: rows
    # computed in two batches differ from one batch in the last digits (1e-10) only
    np.testing.assert_allclose(strips["ezz"], fresh["ezz"], rtol=1e-8)


def test_result_states_its_accuracy():
    """The iteration history carries the estimated distance to the fixed point after every
    iteration; the last is below the tolerance, and one more update from the converged moduli
    calls for a change of G no larger than it (the moduli are strain-compatible to it)."""
    model = EquivalentLinear(CURVES)
    sol = model.solve(SOFT, TRACK, BOGIE, SPEED, start=np.ones(3))
    d = sol.distance_history
    assert d.size == len(sol.iterations) and d[-1] < model.tolerance <= d[0]
    again = model.solve(SOFT, TRACK, BOGIE, SPEED, start=sol.modulus_ratio)
    assert again.history[0] <= max(d[-1], 1e-9) * 1.5


def test_accepted_result_is_within_tolerance_of_the_fixed_point():
    """"Every modulus changes < 1 %" is true of the result: the accepted moduli are within the
    tolerance of the fixed point (measured by iterating on to 1e-5), from a cold start and from
    a start 3 % off the fixed point (where one update asks for less than 1 %, but the true
    distance is larger: the first iteration is accepted only at a fifth of the tolerance)."""
    exact = EquivalentLinear(CURVES, tolerance=1e-5).solve(SOFT, TRACK, BOGIE, SPEED,
                                                            start=np.ones(3))
    model = EquivalentLinear(CURVES)
    near = np.minimum(exact.modulus_ratio * 1.02, 1.0)
    for start in (np.ones(3), near):
        sol = model.solve(SOFT, TRACK, BOGIE, SPEED, start=start)
        true = np.max(np.abs(sol.modulus_ratio / exact.modulus_ratio - 1.0))
        assert true < model.tolerance
        assert sol.distance_history[-1] < model.tolerance
    # from the near start one update asks for less than the tolerance, yet it is not accepted
    first = EquivalentLinear(CURVES, max_iterations=1)
    with pytest.raises(EquivalentLinearError) as err:
        first.solve(SOFT, TRACK, BOGIE, SPEED, start=near)
    assert err.value.history[0] < model.tolerance


def test_two_strain_compatible_states_are_flagged():
    """Ledsgaard (X2000, default Model 1): between ~84.8 and 88 km/h the iteration from the
    small-strain moduli and the one warm-started from the soft state above the jump converge
    to different states. Solved in the order 82.9, 88.6, 85.3 km/h (a jump between the first
    two), the last is flagged ambiguous and carries the other state; the states differ by more
    than 20 % in the smallest G/G_max, and each is strain-compatible to the tolerance."""
    from rail_dyn.soil.equivalent_linear import ledsgaard_model
    from rail_dyn.units import kmh_to_ms

    soil, track = rd.presets.site("ledsgaard"), rd.presets.track("model1")
    train = rd.trains.x2000("axle")
    model = ledsgaard_model(track)
    below, above = (model.solve(soil, track, train, kmh_to_ms(v)) for v in (82.9, 88.6))
    assert not below.ambiguous
    assert np.max(np.abs(np.log(below.modulus_ratio / above.modulus_ratio))) > 0.3
    sol = model.solve(soil, track, train, kmh_to_ms(85.3))
    assert sol.ambiguous
    lows = sorted(np.min(s.modulus_ratio) for s in (sol,) + sol.alternatives)
    assert lows[-1] > 1.2 * lows[0]
    for s in (sol,) + sol.alternatives:
        assert s.distance_history[-1] < model.tolerance


def test_cubic_strain_rows_match_every_row(monkeypatch):
    """The strain strips on every fourth row carried to the grid by the cubic spline in log k_x
    (the default) against every row: Ledsgaard's strain-compatible profile at 185 km/h (X2000,
    Model 1, coarse steps, where the interpolation errs most), the peak shear-strain amplitude
    of every sublayer within 0.5 %; the linear interpolation on the same rows is not (> 1 %),
    so the tolerance tells the two apart."""
    import rail_dyn.soil.equivalent_linear as el
    from rail_dyn.solvers.moving import load_spectrum_on_grid, solve_moving

    soil, track = rd.presets.site("ledsgaard"), rd.presets.track("model1")
    train = rd.trains.x2000("axle")
    v = kmh_to_ms_(185.0)
    sol = el.ledsgaard_model(track).solve(soil, track, train, v)
    rec = el.RayReceptance(sol.profile, track, v, soil_table="coarse")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ms = solve_moving(rec, train, v)
    k = ms.grid.k
    w_z = el.vertical_contact_deflection(track, k, v, rec.strip(k),
                                         ms.H * load_spectrum_on_grid(train, ms.grid))

    def amplitude(stride):
        st = rec.strains(w_z, ms.grid, sol.depth, stride=stride)
        return st.peak_shear_strain("max_shear", "half_range")

    every = amplitude(1)
    assert el.STRAIN_ROW_STRIDE == 4 and el.STRAIN_INTERPOLATION == "cubic"
    assert np.max(np.abs(amplitude(4) / every - 1)) < 5e-3
    monkeypatch.setattr(el, "STRAIN_INTERPOLATION", "linear")
    assert np.max(np.abs(amplitude(4) / every - 1)) > 1e-2


def test_blocked_depth_fields_equal_the_kernel():
    """The blocked depth kernel of the strain strips (rail_dyn.soil.depth_block) against
    rail_dyn.soil.kernel.soil_displacement (the point function), on Ledsgaard's split profile at
    the points of a strain strip (K = ω·s up to the cut-off, 70 km/h, every slowness of the
    coarse steps) and at random points, at depths in every sublayer, on interfaces, in the
    half-space and unsorted; and on a two-layer profile with viscous damping. Every field within
    1e-7 of its largest value per depth (the point and blocked forms of the kernel itself differ
    by 2e-8 at k < 0.01 rad/m, where the condensation cancels; 1e-10 above 0.3 rad/m), and at
    z = 0 the vertical displacement equal to the kernel's blocked surface flexibility to 1e-8
    (re-synthesised from the top layer's wave amplitudes: 2e-10 found)."""
    from rail_dyn.soil import green, kernel
    from rail_dyn.soil.depth_block import depth_fields
    from rail_dyn.soil.equivalent_linear import ledsgaard_model

    soil, track = rd.presets.site("ledsgaard"), rd.presets.track("model1")
    split, subs = ledsgaard_model(track).split(soil)
    v = kmh_to_ms_(70.0)
    k_max = green.cutoff_wavenumber("bell", track.bell_sigma)
    res = green.table_resolution("coarse")
    omega = np.geomspace(0.02, k_max, 25) * v
    s = green.slowness_grid(split, float(omega[0]), k_max, green.default_rel(split),
                            res.body_rel, res.tail_rel, res.far_rel)
    K = omega[:, None] * s[None, s >= 1.0 / v]
    W = np.broadcast_to(omega[:, None], K.shape)
    live = K <= k_max
    rng = np.random.default_rng(7)
    k_rand = rng.uniform(0.005, 6.0, 500)
    k = np.concatenate([K[live], k_rand])
    w = np.concatenate([W[live], k_rand * rng.uniform(10.0, 400.0, 500)])
    depth = np.concatenate([[0.0, 1.1, 4.1, 25.0, 40.0], [sb.mid for sb in subs]])
    depth = depth[rng.permutation(depth.size)]
    viscous = rd.SoilProfile([rd.Layer(2.0, 3e7, 0.35, 1800.0, 0.04),
                              rd.Layer(None, 2e8, 0.3, 2000.0, 0.02)],
                             damping="hysteretic+viscous")
    for profile, z in ((split, depth), (viscous, np.array([3.0, 0.0, 1.0, 2.0, 2.5]))):
        got = depth_fields(profile, k, w, z)
        ref = kernel.soil_displacement(profile, k, w, z)
        for name, g in zip(("uz", "ezz", "ehh", "grz"), got, strict=True):
            r = getattr(ref, name).T                                   # (n_z, n_points)
            scale = np.abs(r).max(axis=1, keepdims=True)
            at_surface = z == 0.0
            if name == "grz":             # zero at the free surface: rounding noise there
                r, g, scale = r[~at_surface], g[~at_surface], scale[~at_surface]
            assert np.all(np.abs(g - r) <= 1e-7 * scale), name
        zz = kernel.surface_flexibility(profile, k, w).zz
        np.testing.assert_allclose(got[0][z == 0.0][0], zz, rtol=1e-8)


def test_blocked_strain_strips_equal_the_point_kernel(monkeypatch):
    """The strain strips of the iteration by the blocked depth kernel equal those by
    soil_displacement (BLOCKED_DEPTH_FIELDS False) within 1e-9 of each component's largest
    value, on Ledsgaard's split profile at 185 km/h; and so the strain amplitudes of one
    iteration agree to 1e-9."""
    import rail_dyn.soil.equivalent_linear as el

    soil, track = rd.presets.site("ledsgaard"), rd.presets.track("model1")
    model = el.ledsgaard_model(track)
    split, subs = model.split(soil)
    depths = np.array([sb.mid for sb in subs])
    v = kmh_to_ms_(185.0)
    out = {}
    for blocked in (True, False):
        monkeypatch.setattr(el, "BLOCKED_DEPTH_FIELDS", blocked)
        rec = el.RayReceptance(split, track, v)
        strips = rec.strain_strips(rec.strain_rows(0.005), depths)
        _, st = el.ray_moving_solution(split, track, rd.trains.x2000("axle"), v, depths)
        out[blocked] = strips, st.peak_shear_strain("max_shear", "half_range")
    for name, a in out[True][0].items():
        b = out[False][0][name]
        assert np.abs(a - b).max() <= 1e-9 * np.abs(b).max(), name
    np.testing.assert_allclose(out[True][1], out[False][1], rtol=1e-9)


def test_paired_transforms_equal_one_each(monkeypatch):
    """The strain components transformed two per complex FFT (PAIRED_TRANSFORMS) equal one
    transform_profile each, to 1e-12 of each component's largest value (Ledsgaard, 185 km/h,
    the iteration's ray path), and an odd number of components transforms the last one
    alone."""
    import rail_dyn.soil.equivalent_linear as el
    from rail_dyn.solvers.grids import transform_profile

    soil, track = rd.presets.site("ledsgaard"), rd.presets.track("model1")
    split, subs = el.ledsgaard_model(track).split(soil)
    depths = np.array([sb.mid for sb in subs])
    v = kmh_to_ms_(185.0)
    out = {}
    for paired in (True, False):
        monkeypatch.setattr(el, "PAIRED_TRANSFORMS", paired)
        _, out[paired] = el.ray_moving_solution(split, track, rd.trains.x2000("axle"), v,
                                                depths)
    for name in ("exx", "eyy", "ezz", "gxz"):
        a, b = getattr(out[True], name), getattr(out[False], name)
        assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max(), name
    grid = centred_grid(50.0, 400.0, 256)
    rng = np.random.default_rng(3)
    Y = rng.normal(size=(3, 2, 100)) + 1j * rng.normal(size=(3, 2, 100))
    got = el._transform_pairs(grid, Y)
    for c in range(3):
        full = np.zeros((2, 128), dtype=complex)
        full[:, :100] = Y[c]
        ref = transform_profile(grid, full)
        assert np.abs(got[c] - ref).max() <= 1e-12 * np.abs(ref).max()


def test_creeping_is_detected_only_when_it_creeps():
    """_creeping: the Ledsgaard 88.6 km/h attempts that did not converge in 15 iterations are
    caught (after 5 and 7), the one that converged after an overshoot (3.6 → 12 → 24 %) is
    not, nor a contracting iteration, nor one with too few iterations or already near the
    tolerance."""
    from rail_dyn.soil.equivalent_linear import _creeping

    assert _creeping([0.055, 0.048, 0.037, 0.036, 0.035], 15, 0.01)
    assert _creeping([0.475, 0.290, 0.133, 0.060, 0.052, 0.050, 0.048], 15, 0.01)
    assert not _creeping([0.475, 0.290, 0.133, 0.060, 0.052, 0.050], 15, 0.01)
    assert not _creeping([0.068, 0.059, 0.042, 0.036, 0.124, 0.241], 15, 0.01)
    assert not _creeping([0.2, 0.1, 0.05, 0.04, 0.02], 15, 0.01)
    assert not _creeping([0.037, 0.036, 0.035], 15, 0.01)
    # slow, but it would reach the tolerance in the iterations left
    assert not _creeping([0.02, 0.012, 0.0115, 0.011, 0.0105], 15, 0.01)


def test_creeping_attempts_stop_and_reach_the_same_state(monkeypatch):
    """Ledsgaard (X2000, default Model 1) solved at 77.1, 82.9 and 88.6 km/h as the sweep does
    (88.6 km/h lies just past the fold: the warm start from the stiff branch creeps): with the
    creeping attempts stopped (CREEP_STOP) every speed reaches the same state as with every
    attempt run to 15 iterations (the same attempt succeeds: G within 1e-9), in fewer
    iterations, and 88.6 km/h still converges within the tolerance."""
    import rail_dyn.soil.equivalent_linear as el
    from rail_dyn.units import kmh_to_ms

    soil, track = rd.presets.site("ledsgaard"), rd.presets.track("model1")
    train = rd.trains.x2000("axle")
    states, counts = {}, {}
    for stop in (True, False):
        monkeypatch.setattr(el, "CREEP_STOP", stop)
        model = el.ledsgaard_model(track)
        n = [0]
        solve_from = el.EquivalentLinear._solve_from

        def counted(self, *a, _f=solve_from, _n=n, **k):
            try:
                sol = _f(self, *a, **k)
            except el.EquivalentLinearError as err:
                _n[0] += len(err.history)
                raise
            _n[0] += len(sol.iterations)
            return sol

        monkeypatch.setattr(el.EquivalentLinear, "_solve_from", counted)
        states[stop] = [model.solve(soil, track, train, kmh_to_ms(v))
                        for v in (77.1, 82.9, 88.6)]
        counts[stop] = n[0]
        monkeypatch.setattr(el.EquivalentLinear, "_solve_from", solve_from)
    for a, b in zip(states[True], states[False], strict=True):
        np.testing.assert_allclose(a.modulus_ratio, b.modulus_ratio, rtol=1e-9)
    assert counts[True] <= counts[False] - 10, counts
    assert states[True][-1].distance_history[-1] < 0.01
