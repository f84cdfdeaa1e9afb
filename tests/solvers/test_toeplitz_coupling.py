"""The iterative soil–structure coupling (preconditioned GMRES with FFT Toeplitz products) equals
the direct dense solve of the coupled system, for every track model, and converges in few
iterations (the infinite-track circulant preconditioner)."""

import numpy as np
import pytest
import scipy.sparse as sp

from rail_dyn.solvers.block_selected_inverse import node_blocks
from rail_dyn.solvers.toeplitz_coupling import CouplingSystem, circulant_symbols, soil_columns
from rail_dyn.track import EulerBernoulliTrack, Model2Track, Model3Track
from rail_dyn.track.assembly import assemble, to_banded
from rail_dyn.track.models import THESIS_EA


def _stand_in_soil(n, omega):
    """Decaying, oscillating, complex nodal flexibility rows (m/N): zz, xx even, xz odd."""
    j = np.arange(n)
    zz = 1e-8 * (1.0 + 0.3j) / (1.0 + 0.4 * j) * np.exp(-1j * 0.05 * omega * j)
    xx = 1.5 * zz
    xz = 0.2e-8 * (0.5 + 0.2j) * np.sign(j) / (1.0 + 0.3 * j) * np.exp(-1j * 0.04 * omega * j)
    return zz, xx, xz


def _dense_G(zz, xx, xz, c):
    n = zz.size
    i = np.arange(n)
    sep = i[:, None] - i[None, :]
    Gzz = zz[np.abs(sep)]
    if c == 1:
        return Gzz
    G = np.zeros((2 * n, 2 * n), complex)
    G[0::2, 0::2] = Gzz
    G[1::2, 1::2] = xx[np.abs(sep)]
    G[1::2, 0::2] = np.sign(sep) * xz[np.abs(sep)]
    G[0::2, 1::2] = G[1::2, 0::2].T
    return G


@pytest.mark.parametrize("track", [EulerBernoulliTrack(EA=None), EulerBernoulliTrack(EA=THESIS_EA),
                                   Model2Track(), Model3Track()],
                         ids=["model1", "model1-EA", "model2", "model3"])
def test_gmres_coupling_equals_the_dense_solve(track):
    s = assemble(track, 80, 0.67)
    omega = 25.0 - 0.6j                         # ω − iε of the exponential window
    bw = s.bandwidth
    ab = to_banded(s.K, bw) + 1j * to_banded(s.K_loss, bw) - omega**2 * to_banded(s.M, bw)
    lab = np.concatenate([np.zeros((bw, ab.shape[1])), ab]).astype(complex)
    d, N = s.dofs_per_node, s.n_nodes
    Bc = s.B.tocsc()
    c_dof = Bc.indices[Bc.indptr[:-1]]
    c = c_dof.size // N
    zz, xx, xz = _stand_in_soil(N, omega.real)
    series = None if s.series_k is None else 1.0 / (s.series_k * (1 + 0.01j))
    A = (s.K + 1j * s.K_loss - omega**2 * s.M).tocsr()
    DK, UK = node_blocks(A, d)
    M = 1 << int(np.ceil(np.log2(2 * N)))
    system = CouplingSystem(lab=lab, bw=bw, c_dof=c_dof,
                            G_hat=circulant_symbols(soil_columns(zz, xx if c == 2 else None,
                                                                 xz if c == 2 else None),
                                                    N, c, M),
                            series=series, D=DK[N // 2], U=UK[N // 2], c_local=c_dof[:c] % d)
    f = np.zeros(s.n_dof, complex)
    f[s.rail_w[30]] = 1e5
    f[s.rail_theta[31]] = 2e4
    u, ok = system.solve(f)
    assert ok and system.iterations < 40
    G = _dense_G(zz, xx, xz, c)
    if series is not None:
        G = G + np.diag(series)
    Bd = s.B.toarray()
    direct = np.linalg.solve(A.toarray() + Bd @ np.linalg.inv(G) @ Bd.T, f)
    np.testing.assert_allclose(u, direct, rtol=0, atol=1e-7 * np.abs(direct).max())
    # the soil product by FFT is the Toeplitz product
    q = np.random.default_rng(1).standard_normal(c_dof.size) + 0j
    soil_only = system._soil(q) - (0 if series is None else series * q)
    np.testing.assert_allclose(soil_only, _dense_G(zz, xx, xz, c) @ q, rtol=1e-10,
                               atol=1e-12 * np.abs(soil_only).max())
    assert sp.issparse(s.B)


def test_finite_solver_reports_its_coupling_solver(monkeypatch):
    # the soil-coupled finite run records the GMRES iteration counts (and would record a
    # fallback to the direct solve); a small stand-in run through simulate_finite
    import rail_dyn as rd
    from rail_dyn.soil.green import NodalFlexibility
    from rail_dyn.solvers import finite as fin

    def fake_nodal(profile, n_nodes, dx, T, f_max, coupling="bell", sigma=1.5, decay=0.0,
                   **kw):
        m = int(np.floor(f_max * T + 1e-9)) + 1
        omega = 2 * np.pi * np.arange(m) / T
        rows = [_stand_in_soil(n_nodes, w) for w in omega]
        zz, xx, xz = (np.array([r[i] for r in rows]) for i in range(3))
        return NodalFlexibility(omega, zz, xx, xz, dx, T)

    import rail_dyn.soil.green as green

    monkeypatch.setattr(green, "nodal_flexibility", fake_nodal)
    soil = rd.presets.site("homogeneous_clay")
    kw = dict(n_elements=120, dx=0.67, f_max=4.0, observation=(60.0, 70.0),
              steady_state_check=False)
    with pytest.warns(fin.TrackLengthWarning):
        it = fin.simulate_finite(soil, EulerBernoulliTrack(), rd.Train([0.0], [1e5]), 20.0, **kw)
    with pytest.warns(fin.TrackLengthWarning):
        di = fin.simulate_finite(soil, EulerBernoulliTrack(), rd.Train([0.0], [1e5]), 20.0,
                                 solver="direct", **kw)
    assert it.meta["solver"] == "iterative" and di.meta["solver"] == "direct"
    assert 0 < it.meta["gmres_iterations_max"] < 60 and it.meta["gmres_fallbacks"] == 0
    np.testing.assert_allclose(it.displacement, di.displacement, rtol=0,
                               atol=1e-6 * np.abs(di.displacement).max())
