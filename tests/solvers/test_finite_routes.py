"""The fast coupling route of the finite solver (``solver="iterative"``, the default:
preconditioned GMRES on the interface forces, :mod:`rail_dyn.solvers.toeplitz_coupling`) gives
the direct route's result (block-tridiagonal selected inverse and one dense Schur-complement
solve per frequency, ``solver="direct"``), for every track model, on a stand-in soil and on the
real Ledsgaard table at ω − iε of the default window.

Tolerance: GMRES stops at a relative residual of GMRES_RTOL = 1e-9; measured against the
dense solve the histories then differ by ≤ 2e-7 of their largest value on the stand-in soil
(Model 3, κ(A) ~ 6e4 at the lowest frequencies); 1e-6 leaves room for the dense route's own
rounding and would catch a wrong coupling term, which moves the histories by percents.
"""

import numpy as np
import pytest
from test_toeplitz_coupling import _stand_in_soil

import rail_dyn as rd
import rail_dyn.soil.green as green
from rail_dyn.soil.green import NodalFlexibility
from rail_dyn.solvers import finite as fin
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
def test_iterative_route_equals_the_direct_route(monkeypatch, track):
    monkeypatch.setattr(green, "nodal_flexibility", _fake_nodal)
    it = _run(track)
    di = _run(track, solver="direct")
    assert it.meta["solver"] == "iterative" and it.meta["gmres_fallbacks"] == 0
    scale = np.abs(di.displacement).max()
    assert scale > 0
    np.testing.assert_allclose(it.displacement, di.displacement, rtol=0, atol=HIST_TOL * scale)


@pytest.mark.slow
def test_iterative_route_equals_the_direct_route_on_ledsgaard_model3():
    """The real soil table (Ledsgaard, ω − iε of the default window), Model 3, a 100 m track at
    8 Hz: histories within HIST_TOL of the direct route."""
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


def test_load_spectrum_is_the_transform_of_the_nodal_forces():
    """The node-major load spectrum equals the direct DFT of the nodal force histories built
    axle by axle (one axle, no ramp, no window: each node's force is P·N(ξ) while the axle is on
    one of its elements)."""
    from rail_dyn.track.elements import hermite_shape_functions

    n_nodes, dx, v, n_fft = 11, 1.0, 10.0, 64
    dt = dx / (4 * v)
    train = rd.Train([0.0], [1e5])
    Sw, Sm = fin.load_spectrum(train, v, n_nodes=n_nodes, dx=dx, n_fft=n_fft, dt=dt, m_max=10)
    Fw = np.zeros((n_fft, n_nodes))
    Fm = np.zeros((n_fft, n_nodes))
    for n in range(n_fft):
        x = v * n * dt
        if 0 <= x < (n_nodes - 1) * dx:
            e = min(int(x / dx), n_nodes - 2)
            N = hermite_shape_functions(np.array([x / dx - e]), dx)[0] * 1e5
            Fw[n, e] += N[0]
            Fw[n, e + 1] += N[2]
            Fm[n, e] += N[1]
            Fm[n, e + 1] += N[3]
    k = np.arange(11)[:, None] * np.arange(n_fft)[None, :]
    W = np.exp(-2j * np.pi * k / n_fft) * dt
    np.testing.assert_allclose(Sw, W @ Fw, rtol=0, atol=1e-9 * np.abs(Sw).max())
    np.testing.assert_allclose(Sm, W @ Fm, rtol=0, atol=1e-9 * np.abs(Sm).max())
