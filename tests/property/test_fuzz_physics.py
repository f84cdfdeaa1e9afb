"""Property: valid random profiles (ν up to 0.499, layers 0.1–100 m, c_S 20–2000 m/s, η 0–0.2)
give finite, non-NaN moving-solver results below and above their Rayleigh speed
(0.5 and 1.2 × c_R, c_R the lowest Rayleigh speed of the layers)."""

import math
import warnings

import numpy as np
import pytest
from fuzz_settings import PHYSICS
from hypothesis import given
from strategies import valid_profile_rows

import rail_dyn as rd

pytestmark = pytest.mark.fuzz
TRACK = rd.presets.track("model1")
LOAD = rd.Train([0.0], [1e5])


def profile(rows: list[tuple]) -> rd.SoilProfile:
    """Layers from (h, c_S, ν, η) with ρ = 1800 kg/m³: E = 2ρc_S²(1 + ν)."""
    rho = 1800.0
    return rd.SoilProfile([rd.Layer(h, 2 * rho * cs**2 * (1 + nu), nu, rho, eta)
                           for h, cs, nu, eta in rows])


@PHYSICS
@given(rows=valid_profile_rows())
def test_random_valid_profiles_give_finite_moving_results(rows):
    soil = profile(rows)
    c_r = min(lay.cr for lay in soil.layers)
    p2p = []
    for factor in (0.5, 1.2):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # supersonic notes are expected
            res = rd.simulate(soil, TRACK, LOAD, factor * c_r)
        for value in (res.peak_up, res.peak_down, res.peak_to_peak):
            assert math.isfinite(value)
        assert np.all(np.isfinite(res.displacement))
        assert res.peak_down < 0 < res.peak_to_peak  # the load pushes the rail down
        # bounded by the softest possible support: the static deflection of the beam on the
        # softest layer's static Winkler stiffness is far above any computed peak
        assert res.peak_to_peak < 1.0
        p2p.append(res.peak_to_peak)
    assert all(p > 0 for p in p2p)
