"""Finite solver: no wrap-around at default settings (exponential window, smooth entry) and the
self-check on every result (``res.diagnostics``, FiniteTrackWarning naming the cause).

Reference: infinite Euler–Bernoulli beam on a Winkler bed under a moving load (Frýba 1972,
DATA.md closed form): deflection under the load Pβ/(2k√(1−α²)), α = v/v_cr (undamped); the
damped steady state is the moving solver's (the numeric inverse transform of the same beam's
receptance on ω = −k_x v).
"""

import math
import warnings

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.results import FiniteDiagnostics
from rail_dyn.soil.winkler import WinklerFoundation
from rail_dyn.solvers import finite as fin
from rail_dyn.track import EulerBernoulliTrack

# DATA.md closed-form example: EI = 1e8 N·m², k = 1e7 N/m², m = 1e4 kg/m, P = 1e5 N.
EI, K, MASS, P = 1e8, 1e7, 1e4, 1e5
BETA = (K / (4 * EI)) ** 0.25
V_CR = (4 * K * EI / MASS**2) ** 0.25
ONE = rd.Train([0.0], [P])
BED = WinklerFoundation(K)


def closed_form(v: float) -> float:
    """Undamped deflection under the load, m (Frýba; DATA.md)."""
    a = v / V_CR
    return P * BETA / (2 * K * math.sqrt(1 - a * a))


def _beam(loss: float) -> EulerBernoulliTrack:
    return EulerBernoulliTrack(EI=EI, mass=MASS, width=3.0, loss=loss)


@pytest.mark.parametrize("ratio", [0.3, 0.5, 0.8])
def test_default_settings_match_the_undamped_closed_form_at_beam_loss_0_001(ratio):
    # The only damping is the beam's 0.001 (the bed has none): the free oscillation never dies
    # out inside the window. Without the exponential window the issue measured 8.86 mm against
    # 2.95 mm here; the plain-FFT run below shows the wrap-around the window removes.
    v = ratio * V_CR
    with warnings.catch_warnings():
        warnings.simplefilter("error", fin.FiniteTrackWarning)   # and none fires
        res = fin.simulate_finite(BED, _beam(0.001), ONE, v)
    assert -res.peak_down == pytest.approx(closed_form(v), rel=0.02)
    assert res.diagnostics.window_residual < fin.IMAGE_TOL
    assert res.meta["decay"] == pytest.approx(math.log(201) / res.meta["T"])


@pytest.mark.parametrize("ratio", [0.3, 0.5, 0.8])
def test_default_settings_match_the_damped_steady_state_at_beam_loss_0_01(ratio):
    v = ratio * V_CR
    beam = _beam(0.01)
    res = fin.simulate_finite(BED, beam, ONE, v)
    steady = rd.simulate(BED, beam, ONE, v, method="moving")
    assert res.peak_down == pytest.approx(steady.peak_down, rel=0.01)
    assert res.peak_to_peak == pytest.approx(steady.peak_to_peak, rel=0.01)
    assert res.diagnostics.steady_state_difference == pytest.approx(
        res.peak_to_peak / steady.peak_to_peak - 1, abs=1e-12)


def test_plain_fft_wraps_around_and_the_warning_names_it():
    # decay = 0, no tail, abrupt entry: the undecayed free oscillation (34 % of the peak at the
    # end of the window) re-enters the histories in full.
    v = 0.3 * V_CR
    with pytest.warns(fin.WrapAroundWarning, match="Wrap-around") as rec:
        res = fin.simulate_finite(BED, _beam(0.001), ONE, v, decay=0.0, tail=0.0, ramp=0.0,
                                  steady_state_check=False)
    d = res.diagnostics
    assert d.decay == 0.0 and d.window_residual == pytest.approx(d.window_remainder)
    assert d.window_residual > fin.WINDOW_TOL
    assert any("Wrap-around" in w for w in res.warnings)
    assert len(str(rec[0].message).split(". ")) == 1            # one sentence (dashboard)
    assert -res.peak_down > 1.05 * closed_form(v)               # and the answer is wrong
    # the same abrupt entry with the exponential window: the image is gone (< 0.5 %) ...
    with pytest.warns(fin.SteadyStateWarning, match="Not steady") as rec:
        res = fin.simulate_finite(BED, _beam(0.001), ONE, v, ramp=0.0)
    assert not any(issubclass(w.category, fin.WrapAroundWarning) for w in rec)
    assert res.diagnostics.window_residual < fin.IMAGE_TOL
    # ... but the entry transient itself reaches the observation range: the steady-state check
    # catches it (the abrupt entry leaves free waves of 30 % of the peak-to-peak at 201–235 m)
    assert res.diagnostics.steady_state_difference > fin.STEADY_TOL
    assert isinstance(res.diagnostics, FiniteDiagnostics)


def test_steady_state_check_does_not_apply_near_the_ends():
    with pytest.warns(fin.TrackLengthWarning):
        res = fin.simulate_finite(BED, _beam(0.01), ONE, 30.0, n_elements=100, dx=1.0,
                                  f_max=5.0, observation=(20.0, 30.0))
    assert res.diagnostics.steady_state_difference is None
    assert "not fully developed" in res.diagnostics.steady_state_note
    res = fin.simulate_finite(BED, _beam(0.01), ONE, 30.0, steady_state_check=False)
    assert res.diagnostics.steady_state_difference is None


def test_bad_window_options_name_the_field():
    for kw, field in (({"decay": -1.0}, "decay"), ({"tail": math.nan}, "tail"),
                      ({"ramp": 400.0}, "ramp"), ({"start": "flying"}, "start")):
        with pytest.raises(rd.solvers.SolverInputError, match=field):
            fin.simulate_finite(BED, _beam(0.01), ONE, 30.0, **kw)


def test_frequency_plan_is_a_dataclass_on_the_ladder():
    plan = fin.frequency_plan(335.0, ONE, 30.0, dx=0.67, f_max=30.0, tail=0.0)
    assert isinstance(plan, fin.FrequencyPlan)
    # 11.2 s passage: the 12 s rung of the 2^k ∪ 3·2^k ladder (16 s on the power-of-two one)
    assert plan.T == 12.0 and plan.duration == pytest.approx(335.0 / 30.0)
    assert plan.m_max == 360 and plan.omega.size == 361
    assert plan.dt <= 0.67 / (4 * 30.0)
    assert plan.decay * plan.T == pytest.approx(math.log(201))
    assert plan.complex_omega[3] == pytest.approx(plan.omega[3] - 1j * plan.decay)


def test_on_track_start_places_the_train_on_the_first_109_m():
    # Article II's start condition: the whole X2000 (108 m) on the first 109 m at t = 0. The
    # observation range (201–235 m) sees the same steady state as with the entering train.
    train = rd.trains.x2000("axle")
    beam = EulerBernoulliTrack(loss=0.3)
    bed = WinklerFoundation(2e7)
    v = 0.6 * beam.critical_speed_winkler(bed.k)
    on = fin.simulate_finite(bed, beam, train, v, start="on_track")
    entering = fin.simulate_finite(bed, beam, train, v)
    x0 = on.axle_positions(0.0)
    assert x0.max() == pytest.approx(109.0) and x0.min() >= 0.0
    assert entering.axle_positions(0.0).max() == 0.0
    assert on.meta["start"] == "on_track" and on.meta["ramp"] == 0.0
    assert on.meta["duration"] < entering.meta["duration"]
    assert on.peak_to_peak == pytest.approx(entering.peak_to_peak, rel=0.01)
    # causality: at t = 0 the track is still at rest under the suddenly placed train (the
    # periodic image of the window end is < 0.5 %)
    j = int(round(50.0 / 0.67))
    assert abs(on.displacement[0, j]) < 0.01 * abs(on.displacement[:, j]).max()


@pytest.mark.slow
def test_no_warning_fires_on_ledsgaard_at_200_kmh():
    # The thesis's case at default settings: the self-check passes (window residual and the
    # steady-state difference both < 2 %; measured with the soil's mild window, T = 16 s:
    # 0.24 % and −1.6 %, the 335 m model's run-in, not the window: the strong window on
    # T = 8 s gives −1.7 %).
    soil = rd.presets.site("ledsgaard")
    with warnings.catch_warnings():
        warnings.simplefilter("error", fin.FiniteTrackWarning)
        res = rd.simulate(soil, rd.presets.track("model1"), rd.trains.x2000("axle"),
                          rd.units.kmh_to_ms(200.0), method="finite")
    d = res.diagnostics
    assert d.window_residual < fin.WINDOW_TOL
    assert d.steady_state_difference is not None
    assert abs(d.steady_state_difference) < fin.STEADY_TOL
    assert not res.warnings
    growth, _ = res.meta["late_growth"]
    assert growth < fin.GROWTH_FACTOR


@pytest.mark.slow
def test_late_growth_of_the_exponential_window_is_caught():
    """Article II clay (soft, η = 0.045), vertical-only Model 1, 0.3 c_R with an 8 s tail
    (T = 64 s): after the train has passed, the windowed response grows like e^{εt} (measured
    from 1 % to 21 % of the peak over the late segments; uplift +1.2 mm against the moving
    solver's ≈ 0). The window residual divides that by e^{εT} and misses it; the growth check
    names it. The plain FFT (decay 0) on the same window has no such growth and agrees with the
    moving solver within 1 % (measured −0.13 % trough)."""
    soil = rd.presets.site("homogeneous_clay")
    track = EulerBernoulliTrack(EA=None)
    train = rd.trains.x2000("axle")
    v = 0.3 * soil.wave_speeds()[-1].cr
    with pytest.warns(fin.WindowGrowthWarning, match="Window growth"):   # the strong window
        res = fin.simulate_finite(soil, track, train, v, tail=8.0, steady_state_check=False,
                                  decay=fin.window_decay(64.0))
    growth, last = res.meta["late_growth"]
    assert growth > fin.GROWTH_FACTOR and last > fin.WINDOW_TOL
    assert res.diagnostics.window_residual < fin.WINDOW_TOL       # the residual alone misses it
    steady = rd.simulate(soil, track, train, v, f_max=30.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", fin.WindowGrowthWarning)
        plain = fin.simulate_finite(soil, track, train, v, decay=0.0, tail=8.0,
                                    steady_state_check=False)
    assert plain.peak_down == pytest.approx(steady.peak_down, rel=0.01)
    assert plain.meta["late_growth"] is None


def test_soil_window_gain_sets_the_decay():
    plan = fin.frequency_plan(335.0, ONE, 30.0, dx=0.67, f_max=30.0, tail=2.0,
                              gain=fin.SOIL_WINDOW_GAIN)
    assert plan.decay * plan.T == pytest.approx(math.log(3.0))
    assert fin.frequency_plan(335.0, ONE, 30.0, dx=0.67, f_max=30.0, tail=2.0,
                              gain=3.0, decay=0.1).decay == 0.1      # an explicit decay wins


@pytest.mark.slow
def test_default_settings_on_ledsgaard_at_70_kmh_match_the_moving_solver_without_warning():
    """X2000 at 70 km/h (quasi-static) on Ledsgaard, Model 1 preset, every setting at its
    default. The strong window (e^{εT} = 201) gave +3.6 % peak-to-peak and a late uplift of
    0.15 mm instead of the moving solver's 0.011 mm, with a WindowGrowthWarning; the soil's mild
    window (e^{εT} = 3, 2 s tail, T = 32 s) measured +0.36 % and 0.0125 mm."""
    soil = rd.presets.site("ledsgaard")
    track, train = rd.presets.track("model1"), rd.trains.x2000("axle")
    v = rd.units.kmh_to_ms(70.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", fin.FiniteTrackWarning)
        res = fin.simulate_finite(soil, track, train, v)
    assert res.meta["decay"] * res.meta["T"] == pytest.approx(math.log(fin.SOIL_WINDOW_GAIN))
    assert res.meta["window_passes"] == 1
    steady = rd.simulate(soil, track, train, v, f_max=30.0)
    assert res.peak_to_peak == pytest.approx(steady.peak_to_peak, rel=0.01)
    assert res.peak_down == pytest.approx(steady.peak_down, rel=0.01)
    assert res.diagnostics.steady_state_difference == pytest.approx(
        res.peak_to_peak / steady.peak_to_peak - 1, abs=1e-9)
    assert res.peak_up < 0.05 * -res.peak_down               # no spurious late uplift
    assert not res.warnings


@pytest.mark.slow
def test_a_window_that_ends_with_the_passage_gets_a_second_pass():
    """200 km/h on Ledsgaard with ``tail=0``: T = 8 s ends right after the passage and 30 % of
    the peak is still ringing there (residual ≈ 10 % with e^{εT} = 3), so the solver repeats
    the run on the doubled window, where the residual is below IMAGE_TOL and no warning fires;
    the result is the default run's (2 s tail, T = 16 s)."""
    soil = rd.presets.site("ledsgaard")
    track, train = rd.presets.track("model1"), rd.trains.x2000("axle")
    v = rd.units.kmh_to_ms(200.0)
    calls = []
    with warnings.catch_warnings():
        warnings.simplefilter("error", fin.FiniteTrackWarning)
        res = fin.simulate_finite(soil, track, train, v, tail=0.0, steady_state_check=False,
                                  progress=lambda d, t: calls.append((d, t)))
    assert res.meta["window_passes"] == 2 and res.meta["T"] == 16.0
    # one progress count over both passes: never backwards, the total covers both windows'
    # frequencies (8 s: 241, 16 s: 481; plus any cold table steps), ending at (total, total)
    done = [d for d, _ in calls]
    assert all(b >= a for a, b in zip(done, done[1:], strict=False))
    assert calls[-1][0] == calls[-1][1] >= 241 + 481
    assert calls[0] == (0, 241) or calls[0][1] > 241
    assert res.meta["window_image"] < fin.IMAGE_TOL
    assert res.diagnostics.window_residual == pytest.approx(res.meta["window_image"])
    steady = rd.simulate(soil, track, train, v, f_max=30.0)
    assert res.peak_to_peak == pytest.approx(steady.peak_to_peak, rel=fin.STEADY_TOL)


@pytest.mark.slow
def test_default_settings_on_clay_at_0_3_cr_match_the_moving_solver():
    """Article II clay (ν = 0.3, η = 0.045), Model 1 preset, 0.3 c_R, default settings. The
    strong window gave the trough +1.0 % off (its e^{εt} amplifies the error of the hysteretic
    loss continued to ω − iε); the mild window measured +0.87 % p2p, +0.92 % trough."""
    soil = rd.presets.site("homogeneous_clay")
    track, train = rd.presets.track("model1"), rd.trains.x2000("axle")
    v = 0.3 * soil.wave_speeds()[-1].cr
    with warnings.catch_warnings():
        warnings.simplefilter("error", fin.FiniteTrackWarning)
        res = fin.simulate_finite(soil, track, train, v, steady_state_check=False)
    steady = rd.simulate(soil, track, train, v, f_max=30.0)
    assert res.peak_to_peak == pytest.approx(steady.peak_to_peak, rel=0.01)
    assert res.peak_down == pytest.approx(steady.peak_down, rel=0.01)


def test_finite_window_ladder():
    # the smallest rung of 2^k ∪ 3·2^k s (≥ 1 s) that holds the duration
    for duration, T in ((0.3, 1.0), (1.0, 1.0), (1.2, 1.5), (2.5, 3.0), (3.1, 4.0), (5.0, 6.0),
                        (7.0, 8.0), (8.1, 12.0), (10.0, 12.0), (12.0, 12.0), (12.1, 16.0),
                        (17.0, 24.0), (24.5, 32.0)):
        assert fin.finite_window(duration) == T
    with pytest.raises(ValueError):
        fin.finite_window(0.0)
    assert fin.soil_window_gain(16.0) == fin.SOIL_WINDOW_GAIN
    assert fin.soil_window_gain(12.0) == fin.SHORT_RUNG_GAIN


@pytest.mark.slow
def test_the_12_s_window_keeps_the_16_s_windows_peaks_at_200_kmh():
    """The finer window ladder (session 11): at 200 km/h on Ledsgaard (Model 1 preset, every
    setting at its default) the passage and the 2 s tail take 10.0 s, so the window is T = 12 s
    (361 frequencies, e^{εT} = SHORT_RUNG_GAIN) instead of 16 s (481, e^{εT} = 3). Against the
    16 s window (forced by the tail): peak-to-peak, trough and uplift within 0.1 % (measured
    8.0e-5 / 3.4e-4 / 7.5e-4 with e^{εT} = 6 on the 12 s window), in one pass, with the image
    check (< IMAGE_TOL; measured 0.34 %) and no warning. A wrap-around of the 12 s window
    or a wrong decay on its rung would move the uplift first (it follows the ringing)."""
    soil = rd.presets.site("ledsgaard")
    track, train = rd.presets.track("model1"), rd.trains.x2000("axle")
    v = rd.units.kmh_to_ms(200.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", fin.FiniteTrackWarning)
        new = fin.simulate_finite(soil, track, train, v)
    assert new.meta["T"] == 12.0 and new.meta["n_frequencies"] == 361
    assert new.meta["window_passes"] == 1 and new.meta["window_image"] < fin.IMAGE_TOL
    assert new.meta["decay"] * 12.0 == pytest.approx(math.log(fin.SHORT_RUNG_GAIN))
    old = fin.simulate_finite(soil, track, train, v, tail=16.0 - new.meta["duration"],
                              steady_state_check=False)
    assert old.meta["T"] == 16.0 and old.meta["window_passes"] == 1
    assert new.peak_to_peak == pytest.approx(old.peak_to_peak, rel=1e-3)
    assert new.peak_down == pytest.approx(old.peak_down, rel=1e-3)
    assert new.peak_up == pytest.approx(old.peak_up, rel=1e-3)
    # the whole observed history, not only its extremes: within 0.5 % of the peak
    node = int(np.argmin(np.abs(new.x - 218.0)))          # the middle of 201–235 m
    t = np.arange(0.0, new.meta["duration"], 0.01)
    a = np.interp(t, new.t, new.displacement[:, node])
    b = np.interp(t, old.t, old.displacement[:, node])
    assert np.abs(a - b).max() < 5e-3 * np.abs(b).max()
