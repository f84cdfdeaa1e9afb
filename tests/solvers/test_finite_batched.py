"""The speed-up path of the finite solver (batched GMRES over blocks of frequencies,
:func:`rail_dyn.solvers.toeplitz_coupling.batched_gmres`, :class:`CouplingBatch`) gives the
direct path's result (block-tridiagonal selected inverse and one dense Schur-complement solve
per frequency, ``solver="direct"``).

Tolerance: the batched GMRES stops at a preconditioned relative residual of BATCH_RTOL = 1e-11
and is accepted at GMRES_RTOL = 1e-9; with the condition number of the preconditioned operator
(≲ 1e2 on these cases) that bounds the error of the interface forces, hence of the histories, by
~1e-7 of their largest value; 1e-6 leaves room for the dense route's own rounding at κ(A) ~ 1e5.
"""

import numpy as np
import pytest
from test_toeplitz_coupling import _stand_in_soil

import rail_dyn as rd
import rail_dyn.soil.green as green
from rail_dyn.soil.green import NodalFlexibility
from rail_dyn.solvers import finite as fin
from rail_dyn.solvers import toeplitz_coupling as tc
from rail_dyn.track import EulerBernoulliTrack, Model2Track, Model3Track
from rail_dyn.track.models import THESIS_EA

HIST_TOL = 1e-6


def _fake_nodal(profile, n_nodes, dx, T, f_max, coupling="bell", sigma=1.5, decay=0.0, **kw):
    m = int(np.floor(f_max * T + 1e-9)) + 1
    omega = 2 * np.pi * np.arange(m) / T
    rows = [_stand_in_soil(n_nodes, w) for w in omega]
    zz, xx, xz = (np.array([r[i] for r in rows]) for i in range(3))
    return NodalFlexibility(omega, zz, xx, xz, dx, T)


def _run(track, **kw):
    soil = rd.presets.site("homogeneous_clay")
    opts = dict(n_elements=120, dx=0.67, f_max=4.0, observation=(60.0, 70.0),
                steady_state_check=False)
    opts.update(kw)
    with pytest.warns(fin.TrackLengthWarning):
        return fin.simulate_finite(soil, track, rd.Train([0.0, 2.5], [1e5, 1e5]), 20.0, **opts)


@pytest.mark.parametrize("track", [EulerBernoulliTrack(EA=None), EulerBernoulliTrack(EA=THESIS_EA),
                                   Model2Track(), Model3Track()],
                         ids=["model1", "model1-EA", "model2", "model3"])
def test_batched_gmres_equals_the_direct_path(monkeypatch, track):
    monkeypatch.setattr(green, "nodal_flexibility", _fake_nodal)
    it = _run(track)
    di = _run(track, solver="direct")
    assert it.meta["solver"] == "iterative" and it.meta["gmres_fallbacks"] == 0
    scale = np.abs(di.displacement).max()
    assert scale > 0
    np.testing.assert_allclose(it.displacement, di.displacement, rtol=0, atol=HIST_TOL * scale)


def test_a_frequency_the_batch_does_not_converge_is_solved_alone(monkeypatch):
    """With the batched GMRES cut to 3 Krylov vectors no frequency converges in the batch: every
    one is solved again by the scalar route, counted in meta, and the result is unchanged."""
    monkeypatch.setattr(green, "nodal_flexibility", _fake_nodal)
    monkeypatch.setattr(tc, "MAX_BATCH_ITERATIONS", 3)
    track = Model2Track()
    it = _run(track)
    di = _run(track, solver="direct")
    assert it.meta["gmres_solved_alone"] == it.meta["n_frequencies"]
    np.testing.assert_allclose(it.displacement, di.displacement, rtol=0,
                               atol=HIST_TOL * np.abs(di.displacement).max())


def test_batched_gmres_solves_independent_systems():
    """Unit check against numpy's dense solve: nb systems of different difficulty at once, each
    to its own tolerance; one with too few Krylov vectors reports that it has not converged."""
    rng = np.random.default_rng(3)
    nb, n = 5, 60
    A = np.eye(n)[None] * (2.0 + np.arange(nb)[:, None, None]) + 0.3 * (
        rng.standard_normal((nb, n, n)) + 1j * rng.standard_normal((nb, n, n))) / np.sqrt(n)
    b = rng.standard_normal((nb, n)) + 1j * rng.standard_normal((nb, n))
    Minv = 1.0 / np.diagonal(A, axis1=1, axis2=2)                  # Jacobi preconditioner

    def matvec(V, active):
        return np.einsum("bij,bj->bi", A, V)

    def precondition(V):
        return Minv * V

    x, ok, its = tc.batched_gmres(matvec, precondition, b, rtol=1e-12, maxiter=n)
    assert ok.all() and (its < n).all()
    np.testing.assert_allclose(x, np.linalg.solve(A, b[..., None])[..., 0], rtol=0, atol=1e-9)
    _, ok, its = tc.batched_gmres(matvec, precondition, b, rtol=1e-12, maxiter=4)
    assert not ok.any() and (its == 4).all()


@pytest.mark.slow
def test_batched_path_equals_the_direct_path_on_ledsgaard_model3():
    """The real soil table (Ledsgaard, ω − iε of the default window), Model 3, a 100 m track at
    8 Hz: histories within HIST_TOL of the direct path."""
    soil = rd.presets.site("ledsgaard")
    kw = dict(n_elements=150, dx=0.67, f_max=8.0, observation=(45.0, 55.0),
              steady_state_check=False)
    train, v = rd.Train([0.0, 2.9], [1e5, 1e5]), rd.units.kmh_to_ms(200.0)
    with pytest.warns(fin.TrackLengthWarning):
        it = fin.simulate_finite(soil, rd.presets.track("model3"), train, v, **kw)
    with pytest.warns(fin.TrackLengthWarning):
        di = fin.simulate_finite(soil, rd.presets.track("model3"), train, v, solver="direct", **kw)
    assert it.meta["gmres_fallbacks"] == 0
    np.testing.assert_allclose(it.displacement, di.displacement, rtol=0,
                               atol=HIST_TOL * np.abs(di.displacement).max())
