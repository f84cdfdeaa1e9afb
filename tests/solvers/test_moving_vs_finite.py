"""Moving-frame (steady state, infinite track) vs finite-track solution (issue 4 item 6).

Tolerance: the moving solution is converged to < 0.2 % in p2p (test_moving_soil); the finite one
carries (i) its 0.67 m Hermite mesh and the dt = dx/(4v) sampling of the peak (a sampled extreme
is low by ≈ w''·(v·dt)²/8, a few 0.1 %), (ii) the f_max = 30 Hz cut, (iii) a 335 m beam whose
start-up transient has to decay before the observation nodes (201–235 m). Measured on Ledsgaard,
Model 1, X2000: moving/finite − 1 = −1.1 % (70 km/h), −0.6 % (150 km/h), −0.4 % (200 km/h);
we assert 2 %. On a Winkler bed the only damping is the beam's, so the finite run's start-up
transient decays slowly: the check uses a heavily damped beam (loss 0.3) and speeds where the
moving-frame response dominates (0.6 and 0.8 v_cr; measured −0.7 % and +0.1 %).

Issue 11 (exponential window, smooth entry, GMRES coupling, Model 1's axial DOF), finite/moving − 1
in p2p: Ledsgaard 200 km/h −0.55 % (vertical only) and −1.65 % (with EA); Article II clay
(ν = 0.3, G_xz active) at 0.3 / 0.6 / 0.8 c_R: +1.8 / −0.7 / −2.0 % (vertical only) and
+1.8 / −0.7 / −2.8 % (with EA) — at 0.8 c_R on clay the two solvers differ by more than 2 %
(the finite result's self-check warns there).
"""

import pytest

import rail_dyn as rd
from rail_dyn.soil.winkler import WinklerFoundation
from rail_dyn.solvers import simulate
from rail_dyn.track import EulerBernoulliTrack
from rail_dyn.track.models import THESIS_EA
from rail_dyn.trains import x2000

X2000 = x2000("axle")


@pytest.mark.parametrize("ratio", [0.6, 0.8])
def test_moving_matches_finite_on_damped_winkler(ratio):
    soil = WinklerFoundation(2e7)
    track = EulerBernoulliTrack(loss=0.3)
    v = ratio * track.critical_speed_winkler(soil.k)
    fin = simulate(soil, track, X2000, v, method="finite")
    mov = simulate(soil, track, X2000, v, f_max=30.0)
    assert mov.peak_to_peak == pytest.approx(fin.peak_to_peak, rel=0.015)
    assert mov.peak_down == pytest.approx(fin.peak_down, rel=0.015)


@pytest.mark.slow
@pytest.mark.parametrize("EA", [None, THESIS_EA], ids=["vertical", "axial"])
def test_moving_matches_finite_on_article_ii_clay_with_and_without_axial_dof(EA):
    # ν = 0.3: the soil's xz coupling is active, so the axial DOF enters both solvers' forms
    soil = rd.presets.site("homogeneous_clay")
    track = EulerBernoulliTrack(EA=EA)
    v = 0.6 * soil.wave_speeds()[-1].cr
    fin = simulate(soil, track, X2000, v, method="finite")
    mov = simulate(soil, track, X2000, v, f_max=30.0)
    assert mov.peak_to_peak == pytest.approx(fin.peak_to_peak, rel=0.02)
    assert fin.diagnostics.steady_state_difference == pytest.approx(
        fin.peak_to_peak / mov.peak_to_peak - 1, abs=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("EA", [None, THESIS_EA], ids=["vertical", "axial"])
def test_moving_matches_finite_on_ledsgaard_at_200_kmh(EA):
    # the most dynamic of the three speeds; 70 and 150 km/h (measured figures in the module
    # docstring) cost ~2 min of finite runs more and are printed by
    # `benchmarks/bench_moving.py --finite` instead of slowing the suite
    kmh = 200
    soil = rd.presets.site("ledsgaard")
    track = EulerBernoulliTrack(EA=EA)
    v = kmh / 3.6
    fin = simulate(soil, track, X2000, v, method="finite")
    mov = simulate(soil, track, X2000, v, f_max=30.0)
    assert mov.peak_to_peak == pytest.approx(fin.peak_to_peak, rel=0.02)


@pytest.mark.slow
def test_model2_finite_and_wavenumber_forms_on_clay_at_three_speeds():
    # Article II clay (ν = 0.3: the longitudinal coupling xx, xz is active). Model 2's finite
    # form (discrete sleepers, ground springs in series with the Toeplitz soil) against its
    # wavenumber form (smeared springs, 7×7 stiffness with the soil's 2×2): measured
    # finite/moving − 1 = +1.8 %, −0.6 %, −2.9 % at 0.3, 0.6, 0.8 c_R. Not within 1 %: the same
    # difference appears for Model 1 with its axial DOF (+1.8 %, −0.7 %, −2.8 %), so it belongs
    # to the finite model of this soil (335 m track, entry/exit), not to Model 2's coupling,
    # which is checked here by the two differences agreeing within 0.3 %.
    soil = rd.presets.site("homogeneous_clay")
    cr = soil.wave_speeds()[-1].cr
    import warnings

    for ratio in (0.3, 0.6, 0.8):
        diffs = []
        for track in (rd.Model2Track(), EulerBernoulliTrack(EA=THESIS_EA)):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                fin = simulate(soil, track, X2000, ratio * cr, method="finite")
            mov = simulate(soil, track, X2000, ratio * cr, f_max=30.0)
            diffs.append(fin.peak_to_peak / mov.peak_to_peak - 1)
        assert abs(diffs[0]) < 0.035, (ratio, diffs)
        assert diffs[0] == pytest.approx(diffs[1], abs=0.003), (ratio, diffs)
