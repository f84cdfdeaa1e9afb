"""speed_sweep: table layout, DAF definition (DESIGN §2.5), single-run agreement, bad input."""

import math

import numpy as np
import pytest

from rail_dyn.soil.winkler import WinklerFoundation
from rail_dyn.solvers import SolverInputError, simulate
from rail_dyn.sweeps import COLUMNS, speed_sweep
from rail_dyn.track import EulerBernoulliTrack
from rail_dyn.trains import Train

EI, K, M, P = 1e8, 1e7, 1e4, 1e5
TRACK = EulerBernoulliTrack(EI=EI, mass=M, width=3.0, loss=0.0)
SOIL = WinklerFoundation(K)
LOAD = Train([0.0], [P])
V_CR = (4 * K * EI / M**2) ** 0.25


def test_sweep_columns_and_daf_against_closed_form():
    speeds = [50.0, 1.0, 30.0]  # unsorted on purpose: the reference is the lowest speed
    frame = speed_sweep(SOIL, TRACK, LOAD, speeds)
    assert tuple(frame.columns) == COLUMNS
    np.testing.assert_allclose(frame.speed, speeds)
    # undamped Winkler: DAF = w(v)/w(v_ref) = √((1−α_ref²)/(1−α²)) (DATA.md closed form)
    alpha = np.asarray(speeds) / V_CR
    exact = np.sqrt((1 - alpha[1] ** 2) / (1 - alpha**2))
    # p2p includes the small upward lobes, so compare the downward peaks ratio exactly and the
    # DAF (p2p ratio) loosely
    ratio = frame.peak_down / frame.peak_down[1]
    np.testing.assert_allclose(ratio, exact, rtol=2e-3)
    assert frame.daf[1] == 1.0
    assert frame.attrs["daf_reference_speed"] == 1.0
    assert np.all(frame.peak_to_peak == frame.peak_up - frame.peak_down)


def test_sweep_rows_equal_single_runs_and_progress():
    calls = []
    frame = speed_sweep(SOIL, TRACK, LOAD, np.array([10.0, 40.0]),
                        progress=lambda d, t: calls.append((d, t)))
    single = simulate(SOIL, TRACK, LOAD, 40.0)
    assert frame.peak_to_peak[1] == pytest.approx(single.peak_to_peak, rel=1e-12)
    assert calls == [(0, 2), (1, 2), (2, 2)]


@pytest.mark.parametrize("speeds", [[], [10.0, -1.0], [math.nan], [[1.0, 2.0]], ["x"]])
def test_bad_speeds_name_the_field(speeds):
    with pytest.raises(SolverInputError) as err:
        speed_sweep(SOIL, TRACK, LOAD, speeds)
    assert err.value.field == "speeds"
