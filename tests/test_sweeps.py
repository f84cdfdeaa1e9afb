"""speed_sweep: table layout, DAF against the closed form of a moving load on a Winkler beam
(Frýba 1972; DATA.md), refinement of the DAF maxima (COORD interface 2), bad input."""

import math

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.soil.winkler import WinklerFoundation
from rail_dyn.solvers import SolverInputError, simulate
from rail_dyn.sweeps import COLUMNS, local_maxima, speed_sweep
from rail_dyn.track import EulerBernoulliTrack
from rail_dyn.trains import Train
from rail_dyn.units import kmh_to_ms, ms_to_kmh

EI, K, M, P = 1e8, 1e7, 1e4, 1e5
TRACK = EulerBernoulliTrack(EI=EI, mass=M, width=3.0, loss=0.0)
SOIL = WinklerFoundation(K)
LOAD = Train([0.0], [P])
V_CR = (4 * K * EI / M**2) ** 0.25
BETA = (K / (4 * EI)) ** 0.25


def winkler_peaks(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undamped beam on a Winkler bed, sub-critical moving load (Frýba 1972, §1.3):
    w(ξ) = w₀ e^{−a|ξ|}(cos bξ + (a/b) sin b|ξ|), a = β√(1−α²), b = β√(1+α²),
    w₀ = Pβ/(2k√(1−α²)), α = v/v_cr. w′ ∝ sin bξ, so the upward extreme is at bξ = π:
    peak_down = −w₀, peak_up = w₀ e^{−πa/b} (upward positive)."""
    alpha = np.asarray(v) / V_CR
    a, b = BETA * np.sqrt(1 - alpha**2), BETA * np.sqrt(1 + alpha**2)
    w0 = P * BETA / (2 * K * np.sqrt(1 - alpha**2))
    return w0 * np.exp(-np.pi * a / b), -w0


def test_sweep_columns_peaks_and_daf_against_closed_form():
    speeds = [50.0, 1.0, 30.0, 70.0]  # unsorted on purpose: the table is sorted, ref = lowest
    frame = speed_sweep(SOIL, TRACK, LOAD, speeds)
    assert tuple(frame.columns) == (*COLUMNS, "refined")
    np.testing.assert_array_equal(frame.speed, sorted(speeds))
    assert not frame.refined.any() and frame.attrs["maxima"] == []
    up, down = winkler_peaks(frame.speed.to_numpy())
    # the moving solver's grid resolves the peaks to ~1e-4 (measured ≤ 1.2e-4): 1e-3 is 8× that
    np.testing.assert_allclose(frame.peak_down, down, rtol=1e-3)
    np.testing.assert_allclose(frame.peak_up, up, rtol=1e-3)
    exact_daf = (up - down) / (up[0] - down[0])
    np.testing.assert_allclose(frame.daf, exact_daf, rtol=2e-3)
    assert exact_daf[-1] > 1.5  # the check is not a comparison of ones: α = 0.88 at 70 m/s
    assert frame.attrs["daf_reference_speed"] == 1.0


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


@pytest.mark.parametrize("tol", [0.0, -1.0, math.nan, "1"])
def test_bad_refine_tol_names_the_field(tol):
    with pytest.raises(SolverInputError) as err:
        speed_sweep(SOIL, TRACK, LOAD, [10.0, 20.0, 30.0], refine=True, refine_tol=tol)
    assert err.value.field == "refine_tol"


def test_local_maxima():
    assert local_maxima(np.array([1.0, 2.0, 1.0, 3.0, 3.0, 3.0, 0.0])).tolist() == [1, 4]
    assert local_maxima(np.array([3.0, 2.0, 1.0])).tolist() == []
    assert local_maxima(np.array([1.0, np.nan, 2.0, 1.0])).tolist() == [2]


def test_refinement_finds_a_narrow_peak_the_coarse_grid_steps_over():
    # light damping (α = 0.002): the resonance at v_cr is ~0.1 m/s wide; a 10 m/s grid sees DAF
    # ≈ 18 at its best point, the true peak is ~3× higher and within 1 km/h of v_cr
    beam = EulerBernoulliTrack(EI=EI, mass=M, width=3.0, loss=0.002)
    grid = np.arange(10.0, 151.0, 10.0)
    frame = speed_sweep(SOIL, beam, LOAD, grid, refine=True)
    coarse = frame[~frame.refined]
    v_best, daf_best = frame.attrs["maxima"][0]
    assert abs(v_best - V_CR) < kmh_to_ms(1.0)
    assert daf_best > 2.5 * coarse.daf.max()
    # brute force on a 0.01 m/s scan around v_cr (not aligned with the refined speeds)
    scan = speed_sweep(SOIL, beam, LOAD, np.concatenate([[10.0], np.arange(78.003, 81.0, 0.01)]))
    v_scan = scan.speed[scan.daf.idxmax()]
    assert abs(v_best - v_scan) < kmh_to_ms(1.0)
    assert daf_best >= 0.98 * scan.daf.max()
    # few extra solves: Brent's search needs ~10 per maximum for a 20 m/s → 1 km/h bracket
    n_max = len(frame.attrs["maxima"])
    assert frame.attrs["n_solves"] <= grid.size + 14 * n_max
    assert frame.refined.sum() == frame.attrs["n_solves"] - grid.size
    assert [m[1] for m in frame.attrs["maxima"]] == sorted((m[1] for m in frame.attrs["maxima"]),
                                                           reverse=True)


def test_edge_maximum_is_reported_not_refined():
    frame = speed_sweep(SOIL, TRACK, LOAD, [10.0, 20.0, 30.0, 40.0], refine=True)
    # one probe in the middle of the last interval; the rise goes on to 40 m/s: no maximum
    assert frame.attrs["maxima"] == []
    assert frame.speed[frame.refined].tolist() == [35.0]
    assert frame.peak_to_peak.idxmax() == frame.speed.idxmax()
    assert any("last speed" in w for w in frame.attrs["warnings"])


def test_peak_inside_the_last_interval_is_found():
    """The grid's largest value at its last speed, the true peak inside the last interval: the
    damped beam's DAF maximum near v_cr (79.5 m/s) between 76 and 84 m/s, on a grid that rises
    convexly to 84 m/s, is found within 1 km/h of a 0.1 m/s scan."""
    beam = EulerBernoulliTrack(EI=EI, mass=M, width=3.0, loss=0.2)
    grid = [10.0, 40.0, 76.0, 84.0]
    frame = speed_sweep(SOIL, beam, LOAD, grid, refine=True)
    p = frame.set_index("speed").peak_to_peak
    assert p[84.0] > p[76.0]                       # the grid alone puts the maximum at the end
    scan = speed_sweep(SOIL, beam, LOAD, np.arange(76.0, 84.0, 0.1))
    v_scan = scan.speed[scan.peak_to_peak.idxmax()]
    v_max, _ = frame.attrs["maxima"][0]
    assert abs(v_max - v_scan) < kmh_to_ms(1.0)
    assert not any("last speed" in w for w in frame.attrs["warnings"])


@pytest.mark.slow
def test_ledsgaard_refined_maxima_equal_a_brute_force_scan():
    soil, track, train = (rd.presets.site("ledsgaard"), rd.presets.track("model1"),
                          rd.trains.x2000("axle"))
    frame = speed_sweep(soil, track, train, kmh_to_ms(np.arange(20.0, 301.0, 20.0)), refine=True)
    maxima = frame.attrs["maxima"]
    assert len(maxima) >= 1
    v0, d0 = maxima[0]
    assert 150 < ms_to_kmh(v0) < 210  # the thesis: critical speed ≈ 180 km/h (Article I)
    # 0.25 km/h scan over ±10 km/h, offset from the coarse grid and from v0
    c = round(ms_to_kmh(v0))
    scan = speed_sweep(soil, track, train, kmh_to_ms(np.arange(c - 10.1, c + 10.0, 0.25)))
    v_scan = scan.speed[scan.peak_to_peak.idxmax()]
    assert abs(ms_to_kmh(v0) - ms_to_kmh(v_scan)) <= 1.0
    p_best = frame.peak_to_peak[frame.speed == v0].iloc[0]
    assert p_best >= scan.peak_to_peak.max() * (1 - 1e-3)


def test_local_maxima_follow_scipy_find_peaks_with_plateaus_and_nan():
    from scipy.signal import find_peaks

    from rail_dyn.sweeps import local_maxima

    rng = np.random.default_rng(3)
    for n in (0, 1, 2, 3, 7, 40):
        for _ in range(200):
            x = rng.integers(0, 4, n).astype(float)
            if n and rng.random() < 0.3:
                x[rng.integers(0, n)] = np.nan
            expect = find_peaks(np.where(np.isfinite(x), x, -np.inf))[0]
            np.testing.assert_array_equal(local_maxima(x), expect)


def _memo_peak(v0: float, width: float):
    """A _MemoSolver over an analytic resonance p2p(v) = 1/((v − v0)² + width²) (no solver)."""
    from types import SimpleNamespace

    from rail_dyn.sweeps import _MemoSolver

    def solve(_soil, _track, _train, v):
        p = 1.0 / ((v - v0) ** 2 + width**2)
        return SimpleNamespace(peak_up=0.0, peak_down=-p, peak_to_peak=p, warnings=())

    return _MemoSolver(solve, None, None, None, options={}, progress=None)


@pytest.mark.parametrize("v0, width", [(51.3, 0.05), (53.9, 2.0), (47.2, 0.3)])
def test_refine_bracket_reaches_the_peak_within_tol(v0, width):
    """Brent from the grid maximum's three known values (the strict bracket a < b < c) ends
    within refine_tol of the true maximum, on narrow and broad peaks, including the zoom of a
    wide bracket; no speed outside [a, c] is solved; ≤ 14 solves beyond the zoom."""
    from rail_dyn.sweeps import REFINE_TOL, ZOOM_POINTS, _refine_bracket

    run = _memo_peak(v0, width)
    a, b, c = 40.0, 50.0, 60.0
    for s in (a, b, c):
        run(s)
    (v_best, p_best), = _refine_bracket(run, a, b, c, tol=REFINE_TOL)
    assert abs(v_best - v0) < REFINE_TOL
    assert p_best == max(r[2] for r in run.rows.values())
    assert all(a <= s <= c for s in run.rows)
    assert len(run.rows) - 3 <= ZOOM_POINTS + 14


def test_refine_bracket_on_a_plateau_falls_back_to_the_bounded_search():
    """Equal values at b and a neighbour (no strict three-point bracket): the bounded search
    over [a, c] still finds the peak inside it."""
    from rail_dyn.sweeps import REFINE_TOL, _refine_bracket

    run = _memo_peak(41.0, 0.5)
    a, b, c = 40.0, 41.0, 42.0
    run.rows[b] = run.rows[a] = (0.0, -1.0, 1.0)   # a plateau at a and b
    run(c)
    (v_best, _), = _refine_bracket(run, a, b, c, tol=REFINE_TOL)
    assert abs(v_best - 41.0) < REFINE_TOL
