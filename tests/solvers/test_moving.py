"""Moving-frame solver on a Winkler bed: closed forms of DATA.md and the analytic deflection
shape from the roots of the characteristic quartic; dispatcher and bad input."""

import math

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.soil.winkler import WinklerFoundation
from rail_dyn.solvers import SolverInputError, simulate
from rail_dyn.solvers.moving import MovingSolverWarning
from rail_dyn.track import EulerBernoulliTrack
from rail_dyn.trains import Train

# DATA.md "Closed-form checks": EI = 1e8 N·m², k = 1e7 N/m², m = 1e4 kg/m, P = 1e5 N.
EI, K, M, P = 1e8, 1e7, 1e4, 1e5
TRACK = EulerBernoulliTrack(EI=EI, mass=M, width=3.0, loss=0.0)
SOIL = WinklerFoundation(K)
LOAD = Train([0.0], [P])
V_CR = (4 * K * EI / M**2) ** 0.25


def winkler_shape(xp, v):
    """Undamped steady deflection (downward, m) of EI w'''' + m v² w'' + k w = P δ(x′).

    Roots of the characteristic quartic EI s⁴ + m v² s² + k = 0 (subcritical): s = ±a ± ib with
    a = β√(1−α²), b = β√(1+α²), β = (k/4EI)^{1/4}, α = v/v_cr. The even decaying solution is
    w = e^{−a|x|}(A cos b|x| + B sin b|x|) with w′(0⁺) = 0 (symmetry) and the shear jump
    EI w‴(0⁺) = P/2."""
    beta = (K / (4 * EI)) ** 0.25
    alpha = v / V_CR
    a, b = beta * math.sqrt(1 - alpha**2), beta * math.sqrt(1 + alpha**2)
    z = complex(-a, b)
    # w = Re[(A − iB) e^{z x}] with B = aA/b; w‴(0) = Re[(A − iB) z³] = P/(2EI)
    A = P / (2 * EI) / ((1 - 1j * a / b) * z**3).real
    B = a * A / b
    r = np.abs(xp)
    return np.exp(-a * r) * (A * np.cos(b * r) + B * np.sin(b * r))


@pytest.mark.parametrize("v, expected_mm", [(1e-3, 1.98818), (30.0, 2.14678), (50.0, 2.55670)])
def test_winkler_peak_matches_closed_form(v, expected_mm):
    res = simulate(SOIL, TRACK, LOAD, v)
    assert -res.peak_down * 1e3 == pytest.approx(expected_mm, rel=2e-3)
    assert res.method == "moving" and res.warnings == ()


def test_closed_forms_are_consistent_with_quartic_roots():
    # independent check of the test's own reference: w(0) = Pβ/(2k√(1−α²)) (DATA.md)
    beta = (K / (4 * EI)) ** 0.25
    for v in (0.0, 30.0, 50.0):
        exact = P * beta / (2 * K * math.sqrt(1 - (v / V_CR) ** 2))
        assert winkler_shape(np.array([0.0]), v)[0] == pytest.approx(exact, rel=1e-12)
    assert V_CR == pytest.approx(79.527, rel=1e-5)


def test_winkler_full_shape_at_0_6_vcr_within_1_percent_rms():
    v = 0.6 * V_CR
    res = simulate(SOIL, TRACK, LOAD, v)
    xp = res.profile_x
    keep = np.abs(xp) < 30.0
    ref = -winkler_shape(xp[keep], v)  # upward positive
    rms = np.sqrt(np.mean((res.profile[keep] - ref) ** 2)) / np.sqrt(np.mean(ref**2))
    assert rms < 0.01
    # the history at a fixed point is the profile seen at t = −x′/v
    np.testing.assert_allclose(res.history, -winkler_shape(-v * res.history_t, v), atol=5e-3 *
                               abs(res.peak_down))


def test_grid_convergence_on_a_two_axle_train():
    train = Train([0.0, 2.9], [1e5, 1e5])
    coarse = simulate(SOIL, TRACK, train, 40.0, dx=0.4)
    fine = simulate(SOIL, TRACK, train, 40.0, dx=0.05)
    auto = simulate(SOIL, TRACK, train, 40.0)
    assert abs(coarse.peak_to_peak - fine.peak_to_peak) / fine.peak_to_peak < 2e-2
    assert abs(auto.peak_to_peak - fine.peak_to_peak) / fine.peak_to_peak < 1e-3


def test_damped_winkler_at_critical_speed_is_finite_and_larger():
    track = EulerBernoulliTrack(EI=EI, mass=M, width=3.0, loss=0.05)
    slow = simulate(SOIL, track, LOAD, 10.0)
    crit = simulate(SOIL, track, LOAD, V_CR)
    assert np.isfinite(crit.peak_to_peak) and crit.peak_to_peak > 3 * slow.peak_to_peak


def test_undamped_at_critical_speed_raises_clear_error():
    with pytest.raises(SolverInputError, match="loss factor") as err:
        simulate(SOIL, TRACK, LOAD, V_CR)
    assert err.value.field == "speed"


@pytest.mark.parametrize("speed", [0.0, -3.0, float("nan"), float("inf"), "fast"])
def test_bad_speed_names_the_field(speed):
    with pytest.raises(SolverInputError) as err:
        rd.simulate(SOIL, TRACK, LOAD, speed)
    assert err.value.field == "speed"


def test_unknown_method_and_coupling():
    with pytest.raises(SolverInputError) as err:
        simulate(SOIL, TRACK, LOAD, 10.0, method="magic")
    assert err.value.field == "method"
    with pytest.raises(SolverInputError) as err:
        simulate(SOIL, TRACK, LOAD, 10.0, coupling="glue")
    assert err.value.field == "coupling"


def test_forced_coarse_grid_warns_with_points_per_wavelength():
    with pytest.warns(MovingSolverWarning, match="points per wavelength"):
        res = simulate(SOIL, TRACK, LOAD, 30.0, dx=1.5)
    assert any("points per wavelength" in w for w in res.warnings)


def test_progress_callback_is_called():
    calls = []
    simulate(SOIL, TRACK, LOAD, 30.0, progress=lambda d, t: calls.append((d, t)))
    assert calls[0] == (0, 1) and calls[-1] == (1, 1)


def test_load_spectrum_recurrence_matches_direct_sum():
    from rail_dyn.solvers.grids import centred_grid
    from rail_dyn.solvers.moving import load_spectrum, load_spectrum_on_grid
    from rail_dyn.trains import x2000

    train = x2000("axle")
    grid = centred_grid(train.positions[-1], 2000.0, 8192)
    np.testing.assert_allclose(load_spectrum_on_grid(train, grid), load_spectrum(train, grid.k),
                               rtol=0, atol=1e-10 * sum(train.loads))
