"""Moving-frame (steady state, infinite track) vs finite-track solution (issue 4 item 6).

Tolerance: the moving solution is converged to < 0.2 % in p2p (test_moving_soil); the finite one
carries (i) its 0.67 m Hermite mesh and the dt = dx/(4v) sampling of the peak (a sampled extreme
is low by ≈ w''·(v·dt)²/8, a few 0.1 %), (ii) the f_max = 30 Hz cut, (iii) a 335 m beam whose
start-up transient has to decay before the observation nodes (201–235 m). Measured on Ledsgaard,
Model 1, X2000: moving/finite − 1 = −1.1 % (70 km/h), −0.6 % (150 km/h), −0.4 % (200 km/h);
we assert 2 %. On a Winkler bed the only damping is the beam's, so the finite run's start-up
transient decays slowly: the check uses a heavily damped beam (loss 0.3) and speeds where the
moving-frame response dominates (0.6 and 0.8 v_cr; measured −0.7 % and +0.1 %).
"""

import pytest

import rail_dyn as rd
from rail_dyn.soil.winkler import WinklerFoundation
from rail_dyn.solvers import simulate
from rail_dyn.track import EulerBernoulliTrack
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
def test_moving_matches_finite_on_ledsgaard_at_200_kmh():
    # the most dynamic of the three speeds; 70 and 150 km/h (measured figures in the module
    # docstring) cost ~2 min of finite runs more and are printed by
    # `benchmarks/bench_moving.py --finite` instead of slowing the suite
    kmh = 200
    soil = rd.presets.site("ledsgaard")
    track = EulerBernoulliTrack()
    v = kmh / 3.6
    fin = simulate(soil, track, X2000, v, method="finite")
    mov = simulate(soil, track, X2000, v, f_max=30.0)
    assert mov.peak_to_peak == pytest.approx(fin.peak_to_peak, rel=0.02)
