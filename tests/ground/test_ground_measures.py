"""Vibration measures (rail_dyn.ground.measures, rail_dyn.ground.receivers): closed forms for
sines (RMS = A/√2, Parseval), the IEC 61260-1 base-10 band plan, receiver table consistency."""

import math
import warnings

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.ground import GroundInputError, ground_response
from rail_dyn.ground.measures import (
    mtvv,
    peak_abs,
    ppv,
    running_rms,
    third_octave_bands,
    third_octave_spectrum,
)
from rail_dyn.ground.receivers import passage_time, receiver_spectra, receiver_table
from rail_dyn.solvers.moving import MovingSolverWarning

DT = 1.0 / 1024


def _sine(f, A=2e-3, T=6.0, phase=0.3):
    t = np.arange(0.0, T, DT)
    return t, A * np.sin(2 * np.pi * f * t + phase)


def test_ppv_refines_the_peak_between_samples():
    t = np.arange(0.0, 1.0, 1 / 40.0)                     # 10 samples per period at 4 Hz
    v = 3e-3 * np.cos(2 * np.pi * 4 * t + 0.3)            # peaks half-way between samples
    raw = np.abs(v).max()
    assert raw < 0.96 * 3e-3                              # the samples miss the peak
    assert ppv(t, v) == pytest.approx(3e-3, rel=5e-3)
    assert abs(ppv(t, v) - 3e-3) < abs(raw - 3e-3)
    assert peak_abs(np.array([0.0, -2.0, 1.0])) >= 2.0


def test_running_rms_of_a_sine_is_amplitude_over_root_two():
    """ISO 2631-1 eq. (2), τ = 1 s: a steady sine of amplitude A has v_rms = A/√2 once the window
    is full (whole periods: exact), and √(t/τ)·A/√2 while it fills."""
    A = 2e-3
    t, v = _sine(10.0, A)
    r = running_rms(t, v)
    full = t >= 1.0
    assert np.allclose(r[full], A / math.sqrt(2), rtol=2e-3)
    half = np.argmin(np.abs(t - 0.5))
    assert r[half] == pytest.approx(math.sqrt(0.5) * A / math.sqrt(2), rel=1e-2)
    assert mtvv(t, v) == pytest.approx(A / math.sqrt(2), rel=2e-3)
    # eq. (3), exponential averaging: the same steady value (ripple of the one-pole filter at
    # 2f = 20 Hz is ≈ 1/(2π·20 s·τ) ≈ 1 % of the mean square)
    e = running_rms(t, v, method="exponential")
    assert np.allclose(e[t > 5.0], A / math.sqrt(2), rtol=1.5e-2)
    with pytest.raises(ValueError, match="method"):
        running_rms(t, v, method="peak")


def test_third_octave_bands_follow_iec_61260_base_10():
    b = third_octave_bands(1.0, 80.0)
    assert list(b["nominal"]) == [1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20, 25,
                                  31.5, 40, 50, 63, 80]
    assert np.allclose(b["centre"], 1000 * 10 ** (np.arange(-30, -10) / 10))
    assert np.allclose(b["upper"][:-1].to_numpy(), b["lower"][1:].to_numpy())  # contiguous
    assert np.allclose(b["upper"] / b["lower"], 10**0.1)


def test_band_spectrum_puts_each_sine_in_its_band_with_its_rms():
    """Sines at 2, 10 and 40 Hz (whole periods in the record): each band holds A_i/√2 over the
    record (Parseval), the others nothing; the level is 20 log10(v_rms / 1 nm/s)."""
    t = np.arange(0.0, 8.0, DT)
    amps = {2.0: 1e-3, 10.0: 4e-4, 40.0: 2e-4}
    v = sum(A * np.sin(2 * np.pi * f * t) for f, A in amps.items())
    s = third_octave_spectrum(t, v)
    for f, A in amps.items():
        row = s[np.isclose(s["nominal"], f)].iloc[0]
        assert row["v_rms"] == pytest.approx(A / math.sqrt(2), rel=1e-6)
        assert row["level"] == pytest.approx(20 * math.log10(A / math.sqrt(2) / 1e-9), abs=1e-4)
    others = s[~s["nominal"].isin(list(amps))]
    assert others["v_rms"].max() < 1e-6 * min(amps.values())
    total = (s["energy"]).sum()
    assert total == pytest.approx(np.sum(v**2) * DT, rel=1e-9)
    # a shorter averaging time raises the band RMS as √(T_rec/T)
    s2 = third_octave_spectrum(t, v, duration=2.0)
    assert np.allclose(s2["v_rms"], s["v_rms"] * 2.0)


def test_measures_refuse_non_uniform_time():
    t = np.array([0.0, 0.1, 0.3, 0.4])
    with pytest.raises(ValueError, match="uniformly"):
        ppv(t, np.ones(4))


CLAY = rd.presets.site("homogeneous_clay")
MODEL1 = rd.presets.track("model1")
X2000 = rd.trains.x2000("axle")


def _response(v):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingSolverWarning)
        return ground_response(CLAY, MODEL1, X2000, v, y=[0.0, 10.0])


def test_receiver_table_is_consistent_with_the_field_and_decays_with_distance():
    g = _response(40.0)
    ys = [0.0, 5.0, 10.0, 20.0, 40.0]
    tab = receiver_table(g, ys)
    assert list(tab["y_m"]) == ys
    assert tab["ppv_m_s"].iloc[2] == pytest.approx(g.ppv[1], rel=1e-9)   # y = 10 m both ways
    assert np.all(np.diff(tab["ppv_m_s"]) < 0)
    assert np.all(np.diff(tab["peak_displacement_m"]) < 0)
    assert np.all(tab["mtvv_m_s"] < tab["ppv_m_s"])
    assert passage_time(g) == pytest.approx(max(X2000.length / 40.0, 1.0))
    spec = receiver_spectra(g, [10.0])
    # band energies over T_p add up to at most the history's ∫v² dt (bands 1–80 Hz only)
    h = g.history(10.0, quantity="velocity")
    assert (spec["v_rms_m_s"] ** 2).sum() * passage_time(g) <= np.sum(h.values**2) * (
        h.t[1] - h.t[0]) * (1 + 1e-9)


def test_receiver_distances_are_checked():
    g = _response(40.0)
    for bad in ([-5.0], [float("nan")], []):
        with pytest.raises(GroundInputError) as err:
            receiver_table(g, bad)
        assert err.value.field == "y"
