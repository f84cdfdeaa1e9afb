"""The batched moving solve (``simulate_moving_peaks`` / ``solve_moving_many``): every speed's
peaks, grid and messages equal those of its own ``rd.simulate(..., method="moving")``, on
layered soil with each track model, on a Winkler bed and on a lightly damped bed, including
speeds whose grid rule doubles the window and speeds above the lowest P-wave speed."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn import presets
from rail_dyn.solvers import SolverInputError
from rail_dyn.solvers.moving import (
    MovingSolverWarning,
    Receptance,
    simulate_moving_peaks,
    solve_moving,
    solve_moving_many,
)
from rail_dyn.sweeps import _batch_solver, _MemoSolver
from rail_dyn.trains import x2000

RTOL = 1e-10
TRAIN = x2000()


def _singles(soil, track, train, speeds, **opts):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingSolverWarning)
        return [rd.simulate(soil, track, train, float(v), method="moving", **opts)
                for v in speeds]


def _check_equal(soil, track, train, speeds, **opts):
    """The batch against one simulate per speed; returns the batch (for further checks)."""
    ref = _singles(soil, track, train, speeds, **opts)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MovingSolverWarning)
        got = simulate_moving_peaks(soil, track, train, speeds, **opts)
    for name in ("peak_up", "peak_down", "peak_to_peak"):
        want = np.array([getattr(r, name) for r in ref])
        np.testing.assert_allclose(getattr(got, name), want, rtol=RTOL, atol=0, err_msg=name)
    assert got.warnings == tuple(tuple(r.warnings) for r in ref)
    # the same messages are issued as warnings (one per message and speed, in order)
    assert [str(w.message) for w in caught] == [m for r in ref for m in r.warnings]
    return got, ref


def _window_grew(ref):
    """True when some speed's grid rule lengthened the window beyond the first one."""
    return len({r.meta["window"] for r in ref}) > 1


@pytest.fixture(scope="module")
def ledsgaard():
    return presets.site("ledsgaard")


@pytest.mark.parametrize("model", ["model1", "model2", "model3"])
def test_batch_equals_single_solves_ledsgaard(ledsgaard, model):
    """Ledsgaard under the X2000, each track model: speeds from quasi-static through the
    critical range (where the window doubles) to above the lowest P-wave speed."""
    track = presets.track(model)
    cp_min = ledsgaard.cp_min
    speeds = np.concatenate([np.linspace(8.0, 75.0, 9 if model == "model1" else 5),
                             [cp_min * 1.02, cp_min * 1.1]])
    got, ref = _check_equal(ledsgaard, track, TRAIN, speeds)
    assert _window_grew(ref)  # the doublings are exercised
    assert any(m.startswith("supersonic") for m in got.warnings[-1])
    assert np.all(got.peak_to_peak > 0)


def test_batch_equals_single_solves_winkler():
    """A beam on a Winkler bed across its closed-form critical speed (4kEI/m²)^¼."""
    soil = rd.WinklerFoundation(1e7)
    beam = rd.EulerBernoulliTrack(EI=1e8, mass=1e4, width=3.0, loss=0.05)
    v_cr = (4 * 1e7 * 1e8 / 1e4**2) ** 0.25
    speeds = v_cr * np.array([0.2, 0.6, 0.9, 0.97, 1.0, 1.03, 1.2, 1.6])
    _check_equal(soil, beam, TRAIN, speeds)
    _check_equal(soil, beam, rd.Train([0.0], [1e5]), speeds)


def test_batch_equals_single_solves_lightly_damped():
    """A lightly damped Winkler bed (loss 0.002: a resonance narrower than the first window's
    Δk, so the rule doubles the window several times, and a coarse-grid note at the top) and
    the lightly damped peat over sand."""
    soil = rd.WinklerFoundation(1e7)
    beam = rd.EulerBernoulliTrack(EI=1e8, mass=1e4, width=3.0, loss=0.002)
    v_cr = (4 * 1e7 * 1e8 / 1e4**2) ** 0.25
    speeds = v_cr * np.array([0.5, 0.95, 0.99, 1.0, 1.01, 1.05])
    got, ref = _check_equal(soil, beam, TRAIN, speeds)
    assert _window_grew(ref)
    peat = presets.site("peat_over_sand")
    _check_equal(peat, presets.track("model1"), TRAIN, np.linspace(10.0, 45.0, 8))


def test_solve_moving_many_equals_solve_moving(ledsgaard):
    """The raw solutions (grid, H, profile, decay length) row by row."""
    rec = Receptance(ledsgaard, presets.track("model1"))
    speeds = [12.0, 40.0, 47.5, 52.0, 90.0]
    many = solve_moving_many(rec, TRAIN, speeds)
    for v, sol in zip(speeds, many, strict=True):
        one = solve_moving(Receptance(ledsgaard, presets.track("model1")), TRAIN, v)
        assert sol.grid == one.grid
        assert sol.decay_length == pytest.approx(one.decay_length, rel=1e-12)
        assert sol.warnings == one.warnings
        np.testing.assert_allclose(sol.H, one.H, rtol=1e-12, atol=0)
        np.testing.assert_allclose(sol.profile, one.profile, rtol=0,
                                   atol=1e-12 * np.abs(one.profile).max())


def test_batch_with_grid_overrides_and_options(ledsgaard):
    """User grid overrides and solver options are applied to every speed as in simulate."""
    track = presets.track("model1")
    speeds = [20.0, 45.0, 60.0]
    _check_equal(ledsgaard, track, TRAIN, speeds, n_k=2048, window=900.0)
    _check_equal(ledsgaard, track, TRAIN, speeds, dx=0.8, coupling="width", f_max=30.0)
    _check_equal(ledsgaard, track, TRAIN, speeds, soil_table="coarse")


def test_batch_checks_its_inputs(ledsgaard):
    track = presets.track("model1")
    for bad, field in (({"coupling": "glue"}, "coupling"), ({"f_max": -1.0}, "f_max"),
                       ({"soil_table": "huge"}, "soil_table"), ({"window": 50.0}, "window"),
                       ({"n_k": 7}, "n_k")):
        with pytest.raises(SolverInputError) as err:
            simulate_moving_peaks(ledsgaard, track, TRAIN, [20.0, 30.0], **bad)
        assert err.value.field == field
    with pytest.raises(SolverInputError) as err:
        simulate_moving_peaks(ledsgaard, track, TRAIN, [20.0, -1.0])
    assert err.value.field == "speed"


def test_memo_solver_batch_rows_notes_and_progress_as_one_solve_per_speed(ledsgaard):
    """_MemoSolver.many with the batch: the rows, notes and progress calls are those of the
    per-speed route, in the same order."""
    track = presets.track("model1")
    speeds = np.array([10.0, 30.0, 30.0, 48.0, ledsgaard.cp_min * 1.05])
    reports = {"batch": [], "single": []}
    runs = {}
    for kind in ("batch", "single"):
        run = _MemoSolver(rd.simulate, ledsgaard, track, TRAIN, options={},
                          progress=lambda d, t, k=kind: reports[k].append((d, t)))
        run.total = 4
        if kind == "batch":
            run.batch = _batch_solver(ledsgaard, track, TRAIN, "moving", {})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MovingSolverWarning)
            p2p = run.many(speeds)
        runs[kind] = (run, p2p)
    (b, pb), (s, ps) = runs["batch"], runs["single"]
    assert list(b.rows) == list(s.rows)
    for v in s.rows:
        np.testing.assert_allclose(b.rows[v], s.rows[v], rtol=RTOL, atol=0)
    np.testing.assert_allclose(pb, ps, rtol=RTOL, atol=0)
    assert b.notes == s.notes and any(n.startswith("supersonic") for n in b.notes)
    assert reports["batch"] == reports["single"] == [(1, 4), (2, 4), (3, 4), (4, 4)]


@pytest.mark.parametrize("ascending", [True, False])
def test_strip_rows_equal_the_per_speed_spline_and_evaluation(ascending):
    """The fused fit + evaluation of many rays (ray_spline.strip_rows) equals, row by row,
    not_a_knot_spline + strip_values bit for bit: ascending points (the forward-walked interval
    search) and shuffled ones (the binary search), rays of different lengths."""
    from rail_dyn.soil.ray_spline import not_a_knot_spline, strip_rows, strip_values

    rng = np.random.default_rng(7)
    rows, n_pts = 6, 900
    base = np.sort(rng.uniform(-4.0, 2.0, 300))
    lkr = base[None, :] - np.log(np.linspace(10.0, 90.0, rows))[:, None]
    kv = rng.normal(size=(rows, 300)) + 1j * rng.normal(size=(rows, 300))
    n = np.array([300, 250, 4, 17, 299, 120])
    kx = np.linspace(-6.0, 6.0, n_pts)
    if not ascending:
        kx = rng.permutation(kx)
    ak = np.maximum(np.abs(kx)[None, :], np.exp(lkr[:, :1]))
    lk = np.log(ak)
    pos = kx > 0
    beyond = np.abs(kx)[None, :] > np.linspace(3.0, 5.5, rows)[:, None]
    for negate in (False, True):
        got = strip_rows(lkr, kv, n, lk, ak, pos, beyond, negate)
        for i in range(rows):
            spline = not_a_knot_spline(lkr[i, :n[i]], kv[i, :n[i]])
            want = strip_values(spline, lk[i], ak[i], pos, beyond[i], negate)
            np.testing.assert_array_equal(got[i], want)


@pytest.mark.parametrize("f_max", [None, 12.0])
def test_ray_strips_equal_ray_values_strips(ledsgaard, f_max):
    """RayStrips (all speeds' strip flexibilities at once) against RayValues.strip per speed,
    prepared and not: every component, both signs of k_x, a low-pass f_max, a speed above the
    table's V_MAX_TABLE (its top frequency cuts the ray off)."""
    from rail_dyn.soil import green

    speeds = np.array([7.5, 33.0, 51.0, 140.0, 450.0])
    kx = np.concatenate([-np.geomspace(6.0, 1e-3, 300), np.geomspace(1e-3, 6.0, 700)])
    strips = green.RayStrips(ledsgaard, speeds, kx, f_max=f_max)
    assert strips.splined
    for i, v in enumerate(speeds):
        ref = green.RayValues(green.moving_table(ledsgaard), float(v), "bell", 1.5).strip(
            kx, f_max)
        for name in ("zz", "xx", "xz"):
            want = getattr(ref, name)
            np.testing.assert_allclose(getattr(strips, name)[i], want, rtol=0,
                                       atol=1e-13 * np.abs(want).max(), err_msg=name)
    sub = strips.rows(1, 3)
    np.testing.assert_array_equal(sub.xz, strips.xz[1:3])


@pytest.mark.parametrize("model", ["model2", "model3"])
def test_compiled_receptance_equals_numpy_solve(ledsgaard, model):
    """Models 2/3: the compiled receptance (every matrix built from the track's stiffness terms
    and eliminated point by point) equals np.linalg.solve on the NumPy stiffness stacks of the
    moving solver (Ledsgaard's strip flexibility on two speed lines, and the rigid strip beyond
    the cut-off, where both give NaN)."""
    from rail_dyn.soil import green
    from rail_dyn.solvers.moving import _RigidStrip

    track = presets.track(model)
    speeds = np.array([30.0, 70.0])
    kx = np.geomspace(1e-3, 4.5, 600)
    strips = green.RayStrips(ledsgaard, speeds, kx, sigma=track.bell_sigma)
    K = np.broadcast_to(kx, (2, kx.size))
    for soil in (strips, _RigidStrip(K, 4.9)):
        with np.errstate(all="ignore"):
            S = track.dynamic_stiffness(K, -K * speeds[:, None], soil)
            rhs = np.zeros(S.shape[:-1] + (1,), dtype=complex)
            rhs[..., 0, 0] = 1.0
            want = np.linalg.solve(S, rhs)[..., 0, 0]
            got = track.rail_receptance(K, -K * speeds[:, None], soil)
        assert got.shape == want.shape
        np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want))
        ok = np.isfinite(want)
        # (the stacks' condition numbers reach ~1e9: two elimination orders differ ~1e-11)
        np.testing.assert_allclose(got[ok], want[ok], rtol=1e-9)


def test_stiffness_terms_pivot_and_report_a_singular_matrix():
    """The terms' elimination pivots (a zero leading entry) and raises LinAlgError for an
    exactly singular matrix, as NumPy does."""
    from rail_dyn.track.models import IK, INERTIA, ONE, StiffnessTerms

    terms = StiffnessTerms(2)  # [[0, 1], [2, 3]] + the soil (zero) on both DOFs
    for (i, j), c in np.ndenumerate(np.array([[0.0, 1.0], [2.0, 3.0]])):
        terms.add(i, j, INERTIA, ONE, c)
    got = terms.receptance(np.zeros(1), np.zeros(1), None)
    assert got[0] == pytest.approx(np.linalg.inv([[0.0, 1.0], [2.0, 3.0]])[0, 0])
    singular = StiffnessTerms(3)
    singular.add(0, 0, INERTIA, ONE, 1.0)
    singular.add(1, 1, INERTIA, IK, 1.0)  # i k_x: zero at k_x = 0, and DOF 2 has nothing
    with pytest.raises(np.linalg.LinAlgError):
        singular.receptance(np.zeros(3), np.ones(3), None)


@pytest.mark.parametrize("EA", [None, 2e9])
def test_compiled_winkler_receptance_equals_the_stiffness_stack(EA):
    """Model 1 on a Winkler bed: the compiled closed form equals the dynamic-stiffness route
    (1/S₀₀, or S₁₁/det with EA) to round-off, on both signs of k and ω = 0 at k = 0."""
    beam = rd.EulerBernoulliTrack(EI=1e8, mass=1e4, width=3.0, loss=0.05, EA=EA)
    soil = rd.WinklerFoundation(5e7)
    k = np.linspace(-3.0, 3.0, 20001)
    for v in (20.0, 80.0, 300.0):
        got = beam.rail_receptance(k, -k * v, soil)
        S = beam.dynamic_stiffness(k, -k * v, soil)
        if S.shape[-1] == 1:
            want = 1.0 / S[..., 0, 0]
        else:
            want = S[..., 1, 1] / (S[..., 0, 0] * S[..., 1, 1] - S[..., 0, 1] * S[..., 1, 0])
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=0)
    assert beam.rail_receptance(np.zeros((2, 3)), np.zeros((2, 3)), soil).shape == (2, 3)
