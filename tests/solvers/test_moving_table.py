"""The moving solver's soil table: its resolution is converged (halving every step changes the
peak-to-peak by < 0.5 %), the coarse progressive table is ≤ 2 % off, readiness is observable."""

from dataclasses import replace

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.soil import green
from rail_dyn.soil.kernel import KERNEL_COUNTER
from rail_dyn.solvers import SolverInputError
from rail_dyn.solvers.moving import Receptance, solve_moving
from rail_dyn.track import EulerBernoulliTrack
from rail_dyn.trains import x2000

SITES = ["ledsgaard", "peat_over_sand"]
TRACK = EulerBernoulliTrack()
TRAIN = x2000("axle")


def _critical(soil):
    sweep = rd.speed_sweep(soil, TRACK, TRAIN, np.linspace(20.0, 120.0, 51))
    return float(sweep.speed[sweep.daf.idxmax()])


def _ptp(soil, speeds, soil_table):
    rec = Receptance(soil, TRACK, "bell", None, soil_table)
    out = []
    for v in speeds:
        w = solve_moving(rec, TRAIN, v).profile
        out.append(w.max() - w.min())
    return np.array(out)


@pytest.mark.slow
@pytest.mark.parametrize("site", SITES)
def test_halving_every_table_step_changes_peak_to_peak_by_less_than_half_a_percent(site):
    soil = rd.presets.site(site)
    speeds = _critical(soil) * np.array([0.5, 0.75, 1.0, 1.25, 1.5])
    full = green.TABLE_RESOLUTIONS["full"]
    a = _ptp(soil, speeds, full)
    before = KERNEL_COUNTER.value
    b = _ptp(soil, speeds, replace(full, halve=1))
    live = int((green.moving_table(soil, sigma=TRACK.bell_sigma).zz != 0).sum())
    assert KERNEL_COUNTER.value - before > 3 * live          # the halved table was really built
    change = np.abs(b / a - 1)
    assert change.max() < 5e-3, change


@pytest.mark.parametrize("site", SITES)
def test_coarse_table_within_two_percent_of_full_with_a_fraction_of_the_points(site):
    soil = rd.presets.site(site)
    speeds = _critical(soil) * np.array([0.3, 0.6, 0.9, 1.0, 1.1, 1.4])
    full = _ptp(soil, speeds, "full")
    before = KERNEL_COUNTER.value
    coarse = _ptp(soil, speeds, "coarse")
    coarse_points = KERNEL_COUNTER.value - before
    full_points = int((green.moving_table(soil, sigma=TRACK.bell_sigma).zz != 0).sum())
    assert np.abs(coarse / full - 1).max() < 0.02
    assert coarse_points < full_points / 3


def test_moving_table_ready_and_the_solver_option():
    soil = rd.SoilProfile([rd.Layer(2.2, 2.1e7, 0.35, 1750.0, 0.04),
                           rd.Layer(None, 9e7, 0.3, 1950.0, 0.04)])
    assert not green.moving_table_ready(soil, sigma=TRACK.bell_sigma)
    res = rd.simulate(soil, TRACK, TRAIN, 40.0, soil_table="coarse")
    assert res.meta["soil_table"] == "coarse"
    assert green.moving_table_ready(soil, sigma=TRACK.bell_sigma, soil_table="coarse")
    assert not green.moving_table_ready(soil, sigma=TRACK.bell_sigma)
    full = rd.simulate(soil, TRACK, TRAIN, 40.0)
    assert green.moving_table_ready(soil, sigma=TRACK.bell_sigma)
    assert res.peak_to_peak == pytest.approx(full.peak_to_peak, rel=0.02)
    assert not green.moving_table_ready(soil, coupling="width", sigma=TRACK.bell_sigma)


def test_speed_sweep_passes_the_table_option_through():
    soil = rd.presets.site("ledsgaard")
    coarse = rd.speed_sweep(soil, TRACK, TRAIN, [30.0, 50.0], soil_table="coarse")
    full = rd.speed_sweep(soil, TRACK, TRAIN, [30.0, 50.0])
    np.testing.assert_allclose(coarse.peak_to_peak, full.peak_to_peak, rtol=0.02)
    assert not np.allclose(coarse.peak_to_peak, full.peak_to_peak, rtol=1e-9, atol=0)


def test_bad_table_option_names_the_field():
    with pytest.raises(SolverInputError, match="soil_table") as err:
        rd.simulate(rd.presets.site("ledsgaard"), TRACK, TRAIN, 40.0, soil_table="medium")
    assert err.value.field == "soil_table"
    with pytest.raises(ValueError, match="soil_table"):
        green.moving_table(rd.presets.site("ledsgaard"), soil_table="medium")
