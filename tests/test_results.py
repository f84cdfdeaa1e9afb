"""Result: shapes, peaks (Article II averaging), moving-frame views, spectrum, export."""

from types import SimpleNamespace

import numpy as np
import pytest

from rail_dyn.results import FINITE_OBSERVATION, Result, ResultInputError

TRAIN = SimpleNamespace(positions=np.array([0.0, 3.0]), loads=np.array([1e5, 1e5]))


def _finite(amplitude_of_x):
    x = np.arange(0.0, 335.0, 0.67)
    t = np.linspace(0.0, 10.0, 501)
    u = -np.sin(np.pi * t / 10.0)[:, None] * amplitude_of_x(x)[None, :]
    u[250, :] -= 0.1 * amplitude_of_x(x)  # a sharper trough at mid-time
    return Result.from_histories(speed=40.0, train=TRAIN, x=x, t=t, displacement=u,
                                 front_position=-5.0), x


def test_finite_peaks_average_each_node_extremes_over_observation_range():
    res, x = _finite(lambda x: 1e-3 * (1 + x / 335.0))
    inside = (x >= FINITE_OBSERVATION[0]) & (x <= FINITE_OBSERVATION[1])
    amp = 1e-3 * (1 + x[inside] / 335.0)
    # min of each node is −1.1·amp at mid-time (sin = 1 there); max is 0 at t = 0.
    assert res.peak_down == pytest.approx(-(1.1 * amp).mean(), rel=1e-12)
    assert res.peak_up == pytest.approx(0.0, abs=1e-15)
    assert res.peak_to_peak == pytest.approx(res.peak_up - res.peak_down)
    assert res.displacement.shape == (res.t.size, res.x.size)
    assert FINITE_OBSERVATION[0] <= res.observation_x <= FINITE_OBSERVATION[1]


def test_finite_shape_mismatch_names_field():
    with pytest.raises(ResultInputError, match="displacement"):
        Result.from_histories(speed=1.0, train=TRAIN, x=[0, 1, 2], t=[0, 1],
                              displacement=np.zeros((3, 2)), front_position=0.0)


def test_axle_positions_move_at_speed():
    res, _ = _finite(lambda x: np.ones_like(x))
    np.testing.assert_allclose(res.axle_positions(2.0), -5.0 + 80.0 - TRAIN.positions)


def _moving(speed=50.0):
    xp = np.linspace(-200.0, 100.0, 3001)
    w = -1e-3 * np.exp(-((xp + 10.0) / 8.0) ** 2) + 2e-4 * np.exp(-((xp - 5.0) / 4.0) ** 2)
    return Result.from_moving_profile(speed=speed, train=TRAIN, x_prime=xp, profile=w), xp, w


def test_moving_history_is_profile_seen_at_t_equals_minus_xprime_over_v():
    res, xp, w = _moving()
    t = res.history_t
    assert np.all(np.diff(t) > 0)
    # u(0, t) = w(−v t)
    np.testing.assert_allclose(res.history, np.interp(-50.0 * t, xp, w), atol=1e-15)
    # peaks are refined between samples: compare with the continuous profile on a dense grid
    dense = np.linspace(-200.0, 100.0, 300001)
    wd = -1e-3 * np.exp(-((dense + 10.0) / 8.0) ** 2) + 2e-4 * np.exp(-((dense - 5.0) / 4.0) ** 2)
    assert res.peak_up == pytest.approx(wd.max(), rel=1e-5)
    assert res.peak_down == pytest.approx(wd.min(), rel=1e-5)
    # the parabolic refinement beats the raw samples by an order of magnitude
    assert abs(w.max() - wd.max()) > 10 * abs(res.peak_up - wd.max())


def test_moving_displacement_grid_is_decimated_and_consistent_with_snapshot():
    res, xp, w = _moving()
    u = res.displacement
    assert u.shape == (res.t.size, res.x.size)
    assert res.x.size <= 400 and res.t.size <= 400
    i = res.t.size // 3
    np.testing.assert_allclose(u[i], res.snapshot(res.t[i]), atol=1e-15)
    # a snapshot at t moves the profile by v·t
    np.testing.assert_allclose(res.snapshot(0.4), np.interp(res.x - 20.0, xp, w, 0, 0))


def test_spectrum_of_gaussian_matches_closed_form():
    # w(x′) = −A exp(−(x′/s)²) → u(0,t) = −A exp(−(vt/s)²), |ũ(f)| = A·√π·(s/v)·exp(−(πfs/v)²)
    xp = np.linspace(-400.0, 400.0, 8001)
    A, s, v = 1e-3, 6.0, 30.0
    res = Result.from_moving_profile(speed=v, train=TRAIN, x_prime=xp,
                                     profile=-A * np.exp(-(xp / s) ** 2))
    f, amp = res.spectrum()
    exact = A * np.sqrt(np.pi) * s / v * np.exp(-(np.pi * f * s / v) ** 2)
    keep = f < 3.0
    np.testing.assert_allclose(amp[keep], exact[keep], rtol=1e-3, atol=1e-9 * exact.max())


def test_export_roundtrip(tmp_path):
    import pandas as pd

    res, xp, w = _moving()
    path = res.to_csv(tmp_path / "profile.csv", kind="profile")
    back = pd.read_csv(path)
    np.testing.assert_allclose(back["displacement_m"].to_numpy(), w)
    assert list(res.to_frame("peaks").columns) == ["speed", "peak_up", "peak_down", "peak_to_peak"]
    with pytest.raises(ResultInputError, match="kind"):
        res.to_frame("nonsense")


def test_finite_diagnostics_is_frozen_and_absent_from_moving_results():
    import dataclasses

    from rail_dyn.results import FiniteDiagnostics

    d = FiniteDiagnostics(window_residual=1e-3, window_remainder=0.2, decay=0.66, window=8.0)
    assert d.steady_state_difference is None and d.steady_state_peak_to_peak is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.window_residual = 0.5
    res = Result.from_moving_profile(speed=30.0, train=TRAIN, x_prime=np.linspace(-50, 10, 61),
                                     profile=np.zeros(61))
    assert res.diagnostics is None
    fin, _ = _finite(lambda x: 1e-3 + 0 * x)
    assert fin.diagnostics is None          # set by the finite solver, not by the constructor
