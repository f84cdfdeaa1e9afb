"""The cheap resonance indicator of the moving solver (rail_dyn.solvers.moving.resonance_speed):
|H| on the soil table's ray points of many speeds at once, against the independent per-wavenumber
route of rail_dyn.dispersion (track_soil_dispersion_curve) and the Rayleigh speed."""

import math

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn import dispersion
from rail_dyn.soil import green
from rail_dyn.solvers.moving import Receptance, ray_receptance, resonance_speed


@pytest.mark.parametrize("name", ["homogeneous_sand", "peat_over_sand", "ledsgaard"])
def test_resonance_speed_equals_the_minimum_of_the_dispersion_curve(name):
    """Two parametrisations of one resonance locus: per frequency (resonance_speed, 0.5 % speed
    steps) and per wavenumber (dispersion, 0.1 % steps); 1 % apart at most (measured ≤ 0.52 %)."""
    soil, track = rd.presets.site(name), rd.presets.track("model1")
    c = resonance_speed(soil, track, 10.0, 300.0)
    ref = dispersion.track_soil_dispersion_curve(soil, track)[1]
    assert math.isfinite(c)
    assert abs(c / np.nanmin(ref) - 1) < 0.01


def test_a_light_beam_on_a_half_space_resonates_at_the_rayleigh_speed():
    """A beam of negligible mass and stiffness reads the soil's own strip flexibility, whose
    resonance on a half-space is the (non-dispersive) Rayleigh speed: within 1.5 %."""
    sand = rd.presets.site("homogeneous_sand")
    c_r = sand.layers[-1].cr
    beam = rd.EulerBernoulliTrack(EI=1e3, mass=1.0, width=3.0, loss=0.01)
    assert abs(resonance_speed(sand, beam, 0.1 * c_r, 1.3 * c_r) / c_r - 1) < 0.015


def test_no_resonance_inside_a_range_below_it_gives_nan():
    soil, track = rd.presets.site("homogeneous_sand"), rd.presets.track("model1")
    c = resonance_speed(soil, track, 10.0, 300.0)
    assert math.isnan(resonance_speed(soil, track, 0.2 * c, 0.6 * c))


def test_ray_receptance_equals_the_solver_receptance_on_the_ray_points():
    """The batched |H| equals the solver's own H(k, ω = −k v) (splines through the same ray
    values) at the ray points, to round-off."""
    soil, track = rd.presets.site("peat_over_sand"), rd.presets.track("model1")
    v = np.array([30.0, 55.0, 90.0])
    k, A = ray_receptance(soil, track, v)
    table = green.moving_table(soil, "bell", track.bell_sigma)
    for i, vi in enumerate(v):
        live = (A[i] > 0) & (k[i] >= table.omega[0] / vi)
        kk = k[i][live][1:-3]           # the ray points, off the spline's clamped ends
        H = np.abs(Receptance(soil, track)(-kk, float(vi)))
        np.testing.assert_allclose(A[i][live][1:-3], H, rtol=1e-9)


@pytest.mark.parametrize("model, held", [("model1", True), ("model2", False), ("model3", False)])
def test_a_rigid_soil_holds_the_rail_only_where_the_track_rests_on_it(model, held):
    """Beyond the coupling cut-off the soil is rigid. Model 1 rests on it with every DOF, so the
    solver sets H = 0 there without evaluating the track; the evaluation itself must agree (0 or
    NaN → 0). Models 2/3 keep rail and sleepers above it: the solver evaluates the track there
    (its result is the evaluation's, whatever it is)."""
    from rail_dyn.solvers.moving import _RigidStrip

    soil, track = rd.presets.site("peat_over_sand"), rd.presets.track(model)
    rec = Receptance(soil, track)
    assert rec.held_by_rigid_soil is held
    table = green.moving_table(soil, "bell", track.bell_sigma)
    k = np.linspace(1.1, 4.0, 64) * table.k_max          # beyond the bell's cut-off
    with np.errstate(all="ignore"):
        H = np.asarray(track.rail_receptance(k, -k * 50.0, _RigidStrip(k, table.k_max)),
                       dtype=complex)
    H = np.where(np.isfinite(H), H, 0.0)
    if held:
        assert np.abs(H).max() == 0.0
    np.testing.assert_array_equal(rec(k, 50.0), H)
