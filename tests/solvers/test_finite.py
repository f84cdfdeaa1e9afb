"""Finite-track solver (DESIGN §2.4): closed forms on a Winkler bed, the static limit,
reciprocity, convergence, model equivalence, and the Ledsgaard site with the X2000 train."""

import math
import warnings

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.soil.winkler import WinklerFoundation
from rail_dyn.solvers import SolverInputError
from rail_dyn.solvers import finite as fin
from rail_dyn.track import EulerBernoulliTrack, Model2Track, Model3Track
from rail_dyn.track.assembly import assemble, to_banded, winkler_matrix
from rail_dyn.track.models import THESIS_EA

# DATA.md closed-form example: EI = 1e8 N·m², k = 1e7 N/m², m = 1e4 kg/m, P = 1e5 N.
EI, K, MASS, P = 1e8, 1e7, 1e4, 1e5
BETA = (K / (4 * EI)) ** 0.25
V_CR = (4 * K * EI / MASS**2) ** 0.25
OBS = (150.0, 185.0)  # around mid-track of the 335 m model
ONE = rd.Train([0.0], [P])


def closed_form(v: float) -> float:
    """Deflection under a load moving at v on an undamped Winkler beam, Pβ/(2k√(1−α²)), m."""
    a = v / V_CR
    return P * BETA / (2 * K * math.sqrt(1 - a * a))


def test_slow_load_matches_winkler_closed_form():
    # 5 m/s = 0.06 v_cr: quasi-static, the dynamic correction (1−α²)^{-1/2} is 2e-3 of the
    # static value. f_max = 5 Hz holds the whole response: a node feels the load for
    # ~2π/(βv) ≈ 3 s, so its spectrum has decayed by orders of magnitude below 5 Hz.
    beam = EulerBernoulliTrack(EI=EI, mass=MASS, width=3.0, loss=0.0)
    res = fin.simulate_finite(WinklerFoundation(K), beam, ONE, 5.0, f_max=5.0, observation=OBS)
    assert -res.peak_down == pytest.approx(closed_form(5.0), rel=0.01)
    assert closed_form(0.0) == pytest.approx(1.98818e-3, rel=1e-5)


def _damped_reference(beam, v):
    """Independent steady state: the numeric inverse FT of Model 1's receptance on ω = −k_x v
    (hysteretic loss included), at the load."""
    kx = np.linspace(-15, 15, 300001)
    H = beam.rail_receptance(kx, -kx * v, WinklerFoundation(K))
    return float(np.sum(H).real * (kx[1] - kx[0]) / (2 * np.pi)) * P


@pytest.mark.slow
def test_moving_load_at_0_6_vcr_matches_undamped_closed_form():
    # Light damping (beam loss 0.1: a Winkler bed has no damping and the free modes near the
    # cut-off frequency √(k/m) must decay within the window); a long tail (T = 64 s) so that the
    # exit transient does not wrap around. f_max = 20 Hz: at 0.6 v_cr the response under the load
    # lasts ~1/(βv) ≈ 0.1 s, its spectrum is negligible above ~10 Hz.
    v = 0.6 * V_CR
    beam = EulerBernoulliTrack(EI=EI, mass=MASS, width=3.0, loss=0.1)
    res = fin.simulate_finite(WinklerFoundation(K), beam, ONE, v, f_max=20.0, observation=OBS,
                              tail=30.0)
    assert -res.peak_down == pytest.approx(closed_form(v), rel=0.03)
    assert -res.peak_down == pytest.approx(_damped_reference(beam, v), rel=0.01)
    # the dynamic amplification itself is resolved (25 % above static at α = 0.6)
    assert -res.peak_down > 1.2 * closed_form(0.0)


def test_zero_speed_limit_is_the_static_fe_solution():
    # At 0.5 m/s (α = 0.006) the dynamic correction is 2e-5: each node's largest deflection is
    # the static FE deflection under the load standing on that node.
    beam = EulerBernoulliTrack(EI=EI, mass=MASS, width=3.0, loss=0.0)
    n_el, dx = 120, 1.0
    res = fin.simulate_finite(WinklerFoundation(K), beam, ONE, 0.5, n_elements=n_el, dx=dx,
                              f_max=1.0, observation=(60.0, 60.0), tail=0.0)
    s = assemble(beam, n_el, dx)
    Ks = (s.K + winkler_matrix(s, K, beam)).toarray()
    f = np.zeros(s.n_dof)
    f[s.rail_w[60]] = P
    static = np.linalg.solve(Ks, f)[s.rail_w[60]]
    assert -res.peak_down == pytest.approx(static, rel=1e-3)


def _toeplitz_soil(n, omega):
    """A symmetric, complex, decaying Toeplitz flexibility standing in for the soil (m/N)."""
    j = np.arange(n)
    c = 1e-8 * (1.0 + 0.3j) / (1.0 + 0.4 * j) * np.exp(-1j * 0.05 * omega * j)
    from scipy.linalg import toeplitz

    return toeplitz(c, c)


@pytest.mark.parametrize("track", [EulerBernoulliTrack(EA=None), EulerBernoulliTrack(EA=THESIS_EA),
                                   Model2Track()])
@pytest.mark.parametrize("omega", [0.0, 12.0])
def test_coupled_dynamic_stiffness_is_reciprocal(track, omega):
    # u_i due to a unit force at j equals u_j due to a unit force at i (Maxwell–Betti), through
    # the Schur-complement coupling (and the ω = 0 Woodbury regularisation).
    s = assemble(track, 40, 0.67)
    bw = s.bandwidth
    sgn = 1.0 if omega > 0 else 0.0
    ab = to_banded(s.K, bw) + 1j * sgn * to_banded(s.K_loss, bw) - omega**2 * to_banded(s.M, bw)
    nz = s.n_nodes
    Gz = _toeplitz_soil(nz, omega)
    if s.coupling_dir.size == nz:
        G = Gz
    else:
        G = np.zeros((2 * nz, 2 * nz), complex)
        G[0::2, 0::2] = Gz
        G[1::2, 1::2] = 2 * Gz
        G[1::2, 0::2] = 0.2 * Gz * np.sign(np.subtract.outer(np.arange(nz), np.arange(nz)))
        G[0::2, 1::2] = G[1::2, 0::2].T
        if s.series_k is not None:
            G = G + np.diag(1.0 / s.series_k)
    K_r = None
    if omega == 0.0:
        K_r = fin.REGULARISATION / np.real(np.diag(G))
        import scipy.sparse as sp

        ab = ab + to_banded(s.B @ sp.diags(K_r) @ s.B.T, bw)
    i, j = s.rail_w[5], s.rail_theta[31]
    f = np.zeros((s.n_dof, 2), complex)
    f[i, 0] = 1.0
    f[j, 1] = 1.0
    u = fin.coupled_solve(ab, bw, s.B, f, G, K_r)
    assert abs(u[j, 0]) > 0
    assert u[j, 0] == pytest.approx(u[i, 1], rel=1e-8)
    # and the flexibility formulation equals the direct global solve with the soil stiffness
    dense = (s.K + 1j * sgn * s.K_loss - omega**2 * s.M).toarray()
    Bd = s.B.toarray()
    direct = np.linalg.solve(dense + Bd @ np.linalg.inv(G) @ Bd.T, f)
    np.testing.assert_allclose(u, direct, rtol=1e-6, atol=1e-9 * np.abs(direct).max())


def test_bad_speed_and_options():
    beam = EulerBernoulliTrack()
    for v in (0.0, -3.0, math.nan, math.inf):
        with pytest.raises(SolverInputError, match="speed"):
            fin.simulate_finite(WinklerFoundation(K), beam, ONE, v)
    with pytest.raises(SolverInputError, match="observation"):
        fin.simulate_finite(WinklerFoundation(K), beam, ONE, 10.0, observation=(300, 400))
    with pytest.raises(SolverInputError, match="n_elements"):
        fin.simulate_finite(WinklerFoundation(K), beam, ONE, 10.0, n_elements=1)
    with pytest.raises(SolverInputError, match="bogus"):
        fin.simulate_finite(WinklerFoundation(K), beam, ONE, 10.0, bogus=1)


def test_warnings_name_lengths_and_resolution():
    beam = EulerBernoulliTrack()
    long_train = rd.Train([0.0, 250.0], [P, P])
    with pytest.warns(fin.TrackLengthWarning, match="250 m exceeds the track length 200 m"):
        fin.simulate_finite(WinklerFoundation(K), beam, long_train, 30.0, n_elements=200,
                            dx=1.0, f_max=2.0, observation=(80.0, 120.0))
    with pytest.warns(fin.TrackLengthWarning, match="closer than 60 m"):
        fin.simulate_finite(WinklerFoundation(K), beam, ONE, 30.0, n_elements=100, dx=1.0,
                            f_max=2.0, observation=(20.0, 30.0))
    with pytest.warns(fin.MeshResolutionWarning, match="f_max = 30 Hz"):
        fin.simulate_finite(WinklerFoundation(K), beam, ONE, 30.0, n_elements=100, dx=2.0,
                            f_max=30.0, observation=(90.0, 110.0))
    # the seed's default mesh (0.67 m, 30 Hz) resolves Model 1's bending waves: no warning
    assert fin.shortest_wavelength(beam, 30.0) / 0.67 + 1 >= fin.MIN_NODES_PER_WAVELENGTH


def test_progress_hook_reports_every_block():
    calls = []
    beam = EulerBernoulliTrack(EI=EI, mass=MASS, width=3.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fin.TrackLengthWarning)
        res = fin.simulate_finite(WinklerFoundation(K), beam, ONE, 20.0, n_elements=100, dx=1.0,
                                  f_max=4.0, observation=(40.0, 60.0),
                                  progress=lambda d, t: calls.append((d, t)), block=8)
    n = res.meta["n_frequencies"]
    # (0, n) before the first frequency, then one call per block
    assert calls[0] == (0, n)
    assert calls[-1] == (n, n) and len(calls) == 1 + math.ceil(n / 8)
    assert all(b[0] > a[0] for a, b in zip(calls, calls[1:], strict=False))


def test_progress_counts_a_cold_soil_table_build_then_every_few_frequencies():
    """A soil whose nodal table is not cached: progress moves during the table's build (its
    kernel step and one step per table frequency, reported every 8) and then every few solved
    frequencies, never backwards, ending at (total, total) with total = table steps + solved
    frequencies."""
    soil = rd.SoilProfile([rd.Layer(None, 15.37e6, 0.3, 2000.0, 0.045)])   # not cached elsewhere
    calls = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fin.TrackLengthWarning)
        res = fin.simulate_finite(soil, EulerBernoulliTrack(), ONE, 30.0, n_elements=100,
                                  dx=1.0, f_max=10.0, observation=(45.0, 55.0),
                                  steady_state_check=False,
                                  progress=lambda d, t: calls.append((d, t)))
    n = res.meta["n_frequencies"]
    total = calls[-1][1]
    assert calls[0] == (0, n) and calls[-1] == (total, total)
    assert total == (n + 1) + n                  # table: kernel step + n frequencies; then n
    table_phase = [d for d, t in calls if t == total and d <= n + 1]
    assert len(table_phase) >= n // 8            # the bar moves during the cold build
    done = [d for d, _ in calls]
    assert all(b >= a for a, b in zip(done, done[1:], strict=False))
    solve_phase = [d for d in done if d > n + 1]
    assert len(solve_phase) >= n // 4            # and every few frequencies after it


@pytest.mark.slow
def test_error_against_the_steady_state_falls_with_refinement():
    """Winkler beam at 0.5 v_cr with the X2000-like pair of loads, beam loss 0.1. Reference: the
    moving solver's steady state on a 4 km window with Δx = 2 cm (an independent route: the
    infinite track's receptance, no time window). Halving dx and doubling f_max together
    (125 × 2.68 m / 5 Hz → 250 × 1.34 m / 10 Hz → 500 × 0.67 m / 20 Hz) the peak-to-peak error
    falls every step (measured 1.5 %, 0.86 %, 0.07 %; 1000 × 0.335 m / 40 Hz: 2e-6), and the
    finest is below 0.2 %."""
    beam = EulerBernoulliTrack(EI=EI, mass=MASS, width=3.0, loss=0.1)
    train = rd.Train([0.0, 2.9], [P, P])
    v = 0.5 * V_CR
    ref = rd.simulate(WinklerFoundation(K), beam, train, v, window=4000.0, dx=0.02)
    errors = []
    for n, dx, f_max in ((125, 2.68, 5.0), (250, 1.34, 10.0), (500, 0.67, 20.0)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", fin.MeshResolutionWarning)
            res = fin.simulate_finite(WinklerFoundation(K), beam, train, v, n_elements=n,
                                      dx=dx, f_max=f_max, observation=OBS)
        errors.append(abs(res.peak_to_peak / ref.peak_to_peak - 1))
    assert errors[0] > errors[1] > errors[2], errors
    assert errors[2] < 0.002, errors
    assert errors[0] > 5 * errors[2], errors      # the refinement, not luck, brings it down


def _wavenumber_deflection(track, v, k=1e7):
    kx = np.linspace(-15, 15, 300001)
    H = track.rail_receptance(kx, -kx * v, WinklerFoundation(k))
    return float(np.sum(H).real * (kx[1] - kx[0]) / (2 * np.pi)) * P


def test_models_1_2_3_finite_match_their_wavenumber_form_and_model1_matches_model2():
    # Quasi-static (2 m/s: no entry transient on the undamped bed; f_max = 2 Hz holds the
    # response, which lasts ~8 s at a node). Independent routes: the finite assembly vs the
    # infinite-track receptance of the same model (numeric inverse FT), within 1 % (the finite
    # model lumps the bed and the sleepers at the nodes).
    soil = WinklerFoundation(1e7)
    m2 = Model2Track()
    m1 = EulerBernoulliTrack(EI=m2.emb_EI + m2.rail_EI, mass=m2.emb_mass + m2.rail_mass)
    peaks = {}
    for name, tr in (("m1", m1), ("m2", m2), ("m3", Model3Track())):
        res = fin.simulate_finite(soil, tr, ONE, 2.0, n_elements=200, dx=0.67, f_max=2.0,
                                  observation=(62.0, 72.0))
        peaks[name] = -res.peak_down
        assert peaks[name] == pytest.approx(_wavenumber_deflection(tr, 2.0), rel=0.01)
    # Model 1 vs Model 2 (rail EI included in Model 1): Model 2 adds the Timoshenko shear
    # compliance (EIβ²/(k_s G A) ≈ 0.04) and the ground springs in series with the bed
    # (k/k_spring ≈ 1.8 %, deflection ∝ k^{-3/4}); together < 8 %, and Model 2 is softer.
    assert peaks["m1"] < peaks["m2"] < 1.08 * peaks["m1"]
    # Model 3 is stiffer: the continuum trapezoid (E·I = 1.6e8 N·m²) bonded to the bed
    assert peaks["m3"] < peaks["m1"]


# ----------------------------------------------------------------------------- Ledsgaard
# Reduced model for the test suite: 300 elements × 0.67 m (201 m) observed at 125–140 m (≥ 60 m
# from both ends) and f_max = 12 Hz. The checks still hold: the 70 km/h trough is quasi-static
# (a node feels a bogie for ~1 s: content < 5 Hz), the 200 km/h wave train has its energy near
# v/λ ≈ 3–6 Hz, and the full 500-element / 30 Hz run gives the same trough at 70 km/h
# (−4.83 mm vs −4.82 mm here; see the benchmark). The same f_max for every speed lets all runs
# share one soil table (T = 32, 16, 8 s are slices of the 32 s ladder).
LEDS = dict(n_elements=300, dx=0.67, f_max=12.0, observation=(125.0, 140.0))


@pytest.fixture(scope="module")
def ledsgaard():
    return rd.presets.site("ledsgaard")


def _tail(res) -> float:
    """Largest |u| at the observation node 0.3–1.3 s after the last axle has passed it, m."""
    t_last = (res.observation_x + res.train.positions[-1]) / res.speed
    sel = (res.t > t_last + 0.3) & (res.t < t_last + 1.3)
    return float(np.abs(res.history[sel]).max())


@pytest.mark.slow
def test_ledsgaard_x2000_quasi_static_at_70_and_waves_at_200_kmh(ledsgaard):
    m1 = rd.presets.track("model1")
    train = rd.trains.x2000("axle")
    slow = fin.simulate_finite(ledsgaard, m1, train, 70 / 3.6, **LEDS)
    fast = fin.simulate_finite(ledsgaard, m1, train, 200 / 3.6, **LEDS)
    # The moving solver at the same inputs (coupling, f_max = 12 Hz): the steady state. At
    # 70 km/h (quasi-static) only the mesh and the sampling of the peak separate them (a few
    # 0.1 %; measured +0.35 % p2p, +0.5 % trough): 1 %. At 200 km/h the reduced model's 125 m
    # run-in leaves part of the start-up transient at the observation nodes (measured +3.0 %
    # p2p, +1.4 % trough; the default 335 m model: −1.7 % p2p): 4 % and 2 %.
    slow_ss = rd.simulate(ledsgaard, m1, train, 70 / 3.6, f_max=12.0)
    fast_ss = rd.simulate(ledsgaard, m1, train, 200 / 3.6, f_max=12.0)
    assert slow.peak_to_peak == pytest.approx(slow_ss.peak_to_peak, rel=0.01)
    assert slow.peak_down == pytest.approx(slow_ss.peak_down, rel=0.01)
    assert fast.peak_to_peak == pytest.approx(fast_ss.peak_to_peak, rel=0.04)
    assert fast.peak_down == pytest.approx(fast_ss.peak_down, rel=0.02)
    assert slow.diagnostics.steady_state_difference == pytest.approx(
        slow.peak_to_peak / slow_ss.peak_to_peak - 1, abs=1e-9)
    # measured (DATA.md): 70 km/h 0 … −6 mm; 200 km/h +6 … −15 mm, peak-to-peak ×3.5
    assert slow.peak_up < 0.1 * -slow.peak_down          # a trough, hardly any uplift
    assert fast.peak_up > 0.3 * -fast.peak_down          # upward motion at 200 km/h
    assert _tail(fast) > 0.2 * fast.peak_to_peak         # free oscillation behind the train
    assert _tail(fast) / fast.peak_to_peak > 2 * _tail(slow) / slow.peak_to_peak
    assert fast.peak_to_peak / slow.peak_to_peak > 2


@pytest.mark.slow
def test_second_speed_evaluates_no_soil_kernel(ledsgaard):
    """Runs on the same ladder window T share one soil table: a second speed evaluates no
    kernel point and computes nothing new. (With the exponential window the table depends on
    ε = ln 201 / T, so a shorter window is no longer a slice of a longer one's table: one table
    per ladder window. Run alone, the old form of this test — 70 then 160 km/h, T = 16 and 8 s —
    failed on main too.) The self-check's moving solve is off: its table is another one."""
    from rail_dyn.cache import CACHE
    from rail_dyn.soil.green import KERNEL_COUNTER

    m1 = rd.presets.track("model1")
    train = rd.trains.x2000("bogie")
    kw = dict(LEDS, steady_state_check=False)
    first = fin.simulate_finite(ledsgaard, m1, train, 70 / 3.6, **kw)
    points, computations = KERNEL_COUNTER.value, CACHE.stats()["computations"]
    res = fin.simulate_finite(ledsgaard, m1, train, 75 / 3.6, **kw)
    assert res.meta["T"] == first.meta["T"]
    assert KERNEL_COUNTER.value == points
    assert CACHE.stats()["computations"] == computations


@pytest.mark.slow
def test_axle_bogie_single_same_daf_pattern(ledsgaard):
    # Article I Fig. 10b: the three load models give the same DAF-versus-speed pattern with
    # different amplitudes. DAF = p2p(v)/p2p(70 km/h); the maximum lies at the same speed.
    m1 = rd.presets.track("model1")
    speeds = np.array([70.0, 140.0, 180.0, 220.0]) / 3.6
    daf, p2p = {}, {}
    for kind in ("axle", "bogie", "single"):
        train = rd.trains.x2000(kind)
        pp = np.array([fin.simulate_finite(ledsgaard, m1, train, v, **LEDS).peak_to_peak
                       for v in speeds])
        p2p[kind] = pp
        daf[kind] = pp / pp[0]
    for kind, d in daf.items():
        assert np.argmax(d) == 2, (kind, d)                 # strongest near 180 km/h
        assert d[2] > 3 and d[1] < 2, (kind, d)             # sharp rise between 140 and 180
    # different amplitudes: the single bogie is not the whole train
    assert not np.allclose(p2p["single"], p2p["axle"], rtol=0.05)
    assert not np.allclose(p2p["bogie"], p2p["axle"], rtol=0.05)


@pytest.mark.parametrize("name", ["model1", "model2", "model3"])
def test_block_selected_inverse_matches_dense_inverse(name):
    # The soil-coupled loop takes the structure's flexibility at the coupling/rail DOFs from the
    # block-tridiagonal recursion; it must equal the dense inverse (batched, two frequencies).
    from rail_dyn.solvers.block_selected_inverse import node_blocks, selected_inverse

    tr = rd.presets.track(name)
    s = assemble(tr, 30, 0.67)
    d = s.dofs_per_node
    sel = np.array(sorted({0, d - 2, d - 1}))
    Ds, Us, refs = [], [], []
    for w in (15.0, 60.0):  # away from the free structure's near-singular ω → 0
        A = (s.K + 1j * s.K_loss - w * w * s.M).tocsr()
        D, U = node_blocks(A, d)
        Ds.append(D)
        Us.append(U)
        idx = np.ravel([[j * d + loc for loc in sel] for j in range(s.n_nodes)])
        refs.append(np.linalg.inv(A.toarray())[np.ix_(idx, idx)])
    X = selected_inverse(np.array(Ds), np.array(Us), sel)
    for b, ref in enumerate(refs):
        np.testing.assert_allclose(X[b], ref, rtol=0, atol=1e-9 * np.abs(ref).max())


@pytest.mark.slow
def test_model1_and_model2_same_pattern_on_ledsgaard(ledsgaard):
    # The seed: Models 1 and 2 give identical patterns. Model 2 adds the rail (EI 6.38e6 on top
    # of the embankment's 80e6), Timoshenko shear and the ground springs in series with the soil
    # (each a few % softer or stiffer), and the longitudinal coupling; near the critical speed
    # the response is sensitive to such changes, so peak-to-peak within 15 % and the same
    # character (trough with uplift ≥ 30 % of it).
    train = rd.trains.x2000("axle")
    v = 200 / 3.6
    r1 = fin.simulate_finite(ledsgaard, rd.presets.track("model1"), train, v, **LEDS)
    r2 = fin.simulate_finite(ledsgaard, rd.presets.track("model2"), train, v, **LEDS)
    assert r2.peak_to_peak == pytest.approx(r1.peak_to_peak, rel=0.15)
    assert r2.peak_up > 0.3 * -r2.peak_down
    # the two histories at the observation node are strongly correlated
    corr = np.corrcoef(r1.history, r2.history)[0, 1]
    assert corr > 0.95


@pytest.mark.slow
@pytest.mark.parametrize("ratio", [0.3, 0.6, 0.8])
def test_model2_finite_equals_its_wavenumber_form_within_1_percent(ratio):
    """Model 2 (rail — discrete sleepers — Timoshenko embankment — discrete ground springs) at
    default mesh and settings against its wavenumber form (smeared springs, the moving solver) on
    a Winkler bed, the X2000 at 0.3, 0.6 and 0.8 of the equivalent Model 1's v_cr. A Winkler bed
    has no start-up memory of its own, so the 335 m model reaches its steady state at 201–235 m
    once the track is damped (embankment and ground-spring loss 0.1): what is left is the
    discretisation (measured +0.23, −0.02, −0.52 % p2p). On soft soil the finite model's run-in
    and window add their own differences (tests/solvers/test_moving_vs_finite.py)."""
    import dataclasses

    bed = WinklerFoundation(2e7)
    track = dataclasses.replace(Model2Track(), emb_loss=0.1, spring_loss=0.1)
    v = ratio * EulerBernoulliTrack(loss=0.1).critical_speed_winkler(bed.k)
    train = rd.trains.x2000("axle")
    res = fin.simulate_finite(bed, track, train, v, steady_state_check=False)
    steady = rd.simulate(bed, track, train, v, f_max=30.0)
    assert res.peak_to_peak == pytest.approx(steady.peak_to_peak, rel=0.01)
    assert res.peak_down == pytest.approx(steady.peak_down, rel=0.01)


@pytest.mark.slow
@pytest.mark.parametrize("EA", [None, THESIS_EA], ids=["vertical", "axial"])
def test_finite_reaches_the_moving_steady_state_on_clay_at_0_8_cr_given_the_run_in(EA):
    """Article II clay (ν = 0.3: G_xz active), 0.8 c_R. On the default 335 m model the finite
    peak-to-peak is 2.1 % (vertical) / 2.8 % (axial) below the moving solver's: neither the mesh
    (dx/2: < 1e-4 change), nor f_max (60 Hz: < 1e-4), nor the window (plain FFT: within 0.1 %)
    is the cause, but the start-up: a Rayleigh wave launched at the entry runs ahead of the
    train at only c_R − v = 0.2 c_R, so 200 m of run-in are not enough to forget it (a longer
    entry ramp makes it worse, the trough being built over the load's past). With 670 m and the
    observation range 436–470 m the two solvers agree within 2 % (measured −0.4 % vertical)."""
    soil = rd.presets.site("homogeneous_clay")
    track = EulerBernoulliTrack(EA=EA)
    train = rd.trains.x2000("axle")
    v = 0.8 * soil.wave_speeds()[-1].cr
    res = fin.simulate_finite(soil, track, train, v, n_elements=1000,
                              observation=(436.0, 470.0), steady_state_check=False)
    steady = rd.simulate(soil, track, train, v, f_max=30.0)
    assert res.peak_to_peak == pytest.approx(steady.peak_to_peak, rel=0.02)
