"""The Study tab's speeds cover the Live tab's DAF curve, so the unchanged case's study curve is
the Live tab's curve: its maximum is the verdict's critical speed, and a stiffer case's peak lies
inside the range (0.1–1.3 × c_R of the softest layer ended at 183 km/h on Ledsgaard, before the
peak of EI × 2; the verdict is 180 km/h)."""

from __future__ import annotations

import numpy as np
import pytest

from rail_dyn.dashboard import compute
from rail_dyn.dashboard.state import DashboardState
from rail_dyn.units import kmh_to_ms, ms_to_kmh


@pytest.fixture(scope="module")
def ledsgaard():
    st = DashboardState()  # the default site, track and train: Ledsgaard, Model 1, X2000
    return st, st.inputs


def test_study_speeds_span_the_daf_curve(ledsgaard):
    _, inputs = ledsgaard
    crit = compute.critical(inputs)
    speeds = compute.study_speeds(inputs)
    lo, hi = compute.sweep_range(inputs, crit)
    assert speeds[0] == pytest.approx(lo) and speeds[-1] == pytest.approx(hi)
    assert len(speeds) >= compute.STUDY_MIN_SPEEDS
    assert np.diff(speeds).max() <= kmh_to_ms(3.0) * (1 + 1e-12)
    assert speeds[-1] > 1.5 * crit.sweep  # far past the critical speed


def test_unchanged_case_study_curve_peaks_at_the_verdict(ledsgaard):
    st, inputs = ledsgaard
    crit = compute.critical(inputs)
    fam = compute.run_study(st.to_scenario(), "embankment EI (Model 1)", [1.0, 2.0],
                            compute.study_speeds(inputs))
    same, stiff = fam.values()
    v_same = same["speed"].iloc[int(np.argmax(same["daf"]))]
    # both refine each maximum to ≤ 1 km/h: within 2 km/h (the tolerance)
    assert abs(ms_to_kmh(v_same) - ms_to_kmh(crit.sweep)) <= 2.0
    i = int(np.argmax(stiff["daf"]))
    assert 0 < i < len(stiff) - 1, "the stiffer case's peak lies inside the range"
    assert stiff["speed"].iloc[i] > v_same  # a stiffer track, a higher critical speed
