"""The dashboard's computation helpers (rail_dyn/dashboard/compute.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.dashboard import compute
from rail_dyn.dashboard.state import TRACK_MODELS, DashboardState


@pytest.mark.parametrize("model", ["model1", "model2"])
def test_critical_grid_on_a_winkler_bed_spans_the_api_range(model):
    """On a Winkler bed the critical-speed grid covers rd.critical_speed's range (up to 1.5 × the
    track–soil dispersion minimum) at SWEEP_STEP. Model 2 has no closed-form Winkler critical
    speed: the grid size raised AttributeError there, and every pane stayed at the previous
    inputs (consistency test, sequence 17: 'ground winkler', 'track model2')."""
    st = DashboardState()
    st.site.foundation = "winkler"
    st.track.model = next(label for label, key in TRACK_MODELS.items() if key == model)
    inputs = st.inputs
    assert type(inputs.soil).__name__ == "WinklerFoundation"
    _, c = rd.dispersion.track_soil_dispersion_curve(inputs.soil, inputs.track,
                                                     coupling=inputs.coupling)
    expected = int(np.clip(math.ceil(1.5 * np.nanmin(c) / compute.SWEEP_STEP), 60, 400))
    assert compute.critical_n_speeds(inputs) == pytest.approx(expected, abs=1)
