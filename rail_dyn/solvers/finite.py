"""The seed's finite-track solver (Article I §3; DESIGN §2.4).

A finite track of ``n_elements`` × ``dx`` (default 500 × 0.67 m = 335 m) carries a train at
speed v that enters at the left end (leading axle at x = 0 at t = 0) and runs until its last axle
has left the model. Procedure:

1. **Loads.** Time step dt ≤ dx/(4v) (the train crosses one element in at least four steps; dt is
   chosen as T/n_fft with n_fft a power of two, so that also f_max stays below Nyquist). Each
   axle load P is distributed to the rail DOFs of its element by the cubic Hermite shape
   functions (nodal forces and moments P·N(ξ)). The nodal load histories are transformed with
   ũ(ω) = ∫ u e^{−iωt} dt ≈ dt·FFT.
2. **Window.** T = :func:`rail_dyn.soil.green.ladder_window` (duration + ``tail``): the smallest
   power of two seconds ≥ the passage time plus a zero-padded tail in which the free oscillation
   decays. Its frequencies ω_m = 2π m/T (m = 0..⌊f_max·T⌋) lie on a fixed ladder, so runs at
   different speeds share one cached soil table (a second speed evaluates no soil kernel).
3. **Per frequency.** The structure's dynamic stiffness K_b = K + i·sign(ω)·K_loss − ω²M
   (hysteretic loss K(1 + iα), banded, :mod:`rail_dyn.track.assembly`) is coupled to the soil
   flexibility G between the coupling points (Toeplitz, G_ij = zz[|i−j|], and for Models 2/3 the
   longitudinal xx and the odd xz; :func:`rail_dyn.soil.green.nodal_flexibility`) through the
   interface forces q on the soil (downward positive)::

       K_b u = f − B q,   Bᵀu = G q   ⇒   (G + Bᵀ K_b⁻¹ B) q = Bᵀ K_b⁻¹ f,   u = K_b⁻¹(f − B q)

   never a dense inverse of the global matrix: K_b⁻¹f is one banded solve
   (scipy.linalg.solve_banded); the structure's flexibility Bᵀ K_b⁻¹ B between the coupling
   points (and to the rail) comes from the block-tridiagonal recursion of
   :mod:`rail_dyn.solvers._blocks` (O(N²) per frequency, batched over blocks of frequencies;
   :func:`coupled_solve` is the equivalent many-right-hand-side banded route, kept as the
   reference); then one dense solve of the size of the coupling DOFs. At ω = 0 the free
   structure is singular (rigid-body modes), so there a small reference spring K_r is moved from
   the soil to the structure (Woodbury identity; exact):
   ((I − G K_r)⁻¹G + Bᵀ(K_b + B K_r Bᵀ)⁻¹B) q = Bᵀ(K_b + B K_r Bᵀ)⁻¹ f.
   A :class:`~rail_dyn.soil.winkler.WinklerFoundation` instead adds its spring matrix to K_b.
4. **Back to time.** Inverse real FFT (numpy.fft.irfft) to the rail displacement history at
   every node; bins above f_max are zero.

Signs: inside, z and loads point down (the soil's convention); the :class:`Result` reports the
rail displacement **upward positive** (one sign flip here). Peaks (Article II): the average over
the nodes inside ``observation`` (default 201–235 m) of each node's max and min.
"""

from __future__ import annotations

import contextlib
import math
import os
import warnings
from collections.abc import Callable

import numpy as np
import scipy.linalg as sla

from ..results import Result
from ..soil.winkler import WinklerFoundation
from ..track.assembly import FiniteStructure, assemble, to_banded, winkler_matrix
from ..track.elements import hermite_shape_functions
from ..track.models import EulerBernoulliTrack, Model2Track, Model3Track
from . import SolverInputError, check_speed

__all__ = ["simulate_finite", "FiniteTrackWarning", "TrackLengthWarning",
           "MeshResolutionWarning", "DEVELOPMENT_LENGTH", "MIN_NODES_PER_WAVELENGTH",
           "frequency_plan", "coupled_solve", "load_spectrum", "shortest_wavelength"]

DEVELOPMENT_LENGTH = 60.0
"""m: the observation range should be at least this far from both ends of the finite track for
the response to be fully developed (the seed observes 201–235 m of 335 m: ≥ 100 m from either
end; 60 m is a few decay lengths of the entry/exit transients on the Ledsgaard site)."""

MIN_NODES_PER_WAVELENGTH = 6
"""The shortest free bending wave of the track at f_max must span at least this many nodes
(λ/dx + 1 ≥ 6, i.e. five elements)."""

REGULARISATION = 1e-3
"""ω = 0: reference spring K_r = REGULARISATION / G_ii moved from the soil to the structure."""


class FiniteTrackWarning(UserWarning):
    """Base class of the finite solver's warnings."""


class TrackLengthWarning(FiniteTrackWarning):
    """The track is too short for the train or for a steady state at the observation range."""


class MeshResolutionWarning(FiniteTrackWarning):
    """f_max asks for waves the mesh does not resolve."""


# ----------------------------------------------------------------------------- planning
def shortest_wavelength(track, f_max: float) -> float:
    """Shortest free bending wavelength (m) of the track's beams at f_max (Hz):
    λ = 2π (EI/(m ω²))^{1/4}. For Model 3 the rail and the embankment as a beam of the trapezoid
    (E·I, ρA). Soil waves shorter than the coupling bell are filtered by the coupling weight
    (exp(−k²σ²/2)), so the structure's own waves set the mesh requirement."""
    w = 2 * math.pi * f_max
    if isinstance(track, EulerBernoulliTrack):
        beams = [(track.EI, track.mass)]
    elif isinstance(track, Model2Track):
        beams = [(track.rail_EI, track.rail_mass), (track.emb_EI, track.emb_mass)]
    else:
        a, b, h = track.top_width, track.bottom_width, track.height
        inertia = h**3 * (a * a + 4 * a * b + b * b) / (36 * (a + b))
        beams = [(track.rail_EI, track.rail_mass),
                 (track.emb_E * inertia, track.emb_rho * track.emb_area)]
    return min(2 * math.pi * (EI / (m * w * w)) ** 0.25 for EI, m in beams)


def frequency_plan(length: float, train, speed: float, dx: float, f_max: float,
                   tail: float) -> dict:
    """Time window and grids: passage time (s), T (s), n_fft, dt (s), m_max, omega (rad/s)."""
    from ..soil.green import ladder_window

    duration = (length + train.positions[-1]) / speed
    T = ladder_window(duration + tail)
    m_max = int(math.floor(f_max * T + 1e-9))
    n_fft = 2 ** max(1, math.ceil(math.log2(max(T / (dx / (4 * speed)), 2 * (m_max + 1)))))
    return {"duration": duration, "T": T, "n_fft": n_fft, "dt": T / n_fft, "m_max": m_max,
            "omega": 2 * math.pi * np.arange(m_max + 1) / T}


def load_spectrum(train, speed: float, n_nodes: int, dx: float, n_fft: int, dt: float,
                  m_max: int) -> tuple[np.ndarray, np.ndarray]:
    """Spectra (m_max+1, n_nodes) of the rail nodal forces (N·s) and moments (N·m·s).

    Time samples t_n = n·dt; axle i at x = v t − positions[i], on the track while 0 ≤ x < L;
    Hermite distribution P·N(ξ) to the nodes of its element; ũ(ω_m) ≈ dt·rfft.
    """
    L = (n_nodes - 1) * dx
    t = dt * np.arange(n_fft)
    x = speed * t[:, None] - np.asarray(train.positions)[None, :]
    P = np.broadcast_to(np.asarray(train.loads)[None, :], x.shape)
    on = (x >= 0) & (x < L)
    x, P = x[on], P[on]
    n_t = np.broadcast_to(np.arange(n_fft)[:, None], on.shape)[on]
    e = np.minimum((x / dx).astype(int), n_nodes - 2)
    N = hermite_shape_functions(x / dx - e, dx) * P[:, None]
    Fw = np.zeros((n_fft, n_nodes))
    Fm = np.zeros((n_fft, n_nodes))
    np.add.at(Fw, (n_t, e), N[:, 0])
    np.add.at(Fm, (n_t, e), N[:, 1])
    np.add.at(Fw, (n_t, e + 1), N[:, 2])
    np.add.at(Fm, (n_t, e + 1), N[:, 3])
    Sw = dt * np.fft.rfft(Fw, axis=0)[: m_max + 1]
    Sm = dt * np.fft.rfft(Fm, axis=0)[: m_max + 1]
    return Sw, Sm


# ----------------------------------------------------------------------------- soil matrices
def _toeplitz_sym(c: np.ndarray) -> np.ndarray:
    """Symmetric (not Hermitian) Toeplitz matrix T_ij = c[|i−j|]."""
    return sla.toeplitz(c, c)


def soil_flexibility_matrix(structure: FiniteStructure, nodal, m: int) -> np.ndarray:
    """Soil flexibility between the coupling columns of ``structure`` at frequency index m.

    zz[|i−j|] (and for z/x coupling: xx[|i−j|], G_xz[i, j] = sign(i−j)·xz[|i−j|] = u_x at
    x_i per unit F_z at x_j, G_zx = G_xzᵀ), m/N; plus the series springs' flexibility."""
    zz = _toeplitz_sym(nodal.zz[m])
    if structure.coupling_dir.size == structure.n_nodes:
        G = zz
    else:
        n = structure.n_nodes
        j = np.arange(n)
        sep = j[:, None] - j[None, :]
        gxz = np.sign(sep) * nodal.xz[m][np.abs(sep)]
        G = np.empty((2 * n, 2 * n), dtype=complex)
        G[0::2, 0::2] = zz
        G[1::2, 1::2] = _toeplitz_sym(nodal.xx[m])
        G[1::2, 0::2] = gxz
        G[0::2, 1::2] = gxz.T
    return G


def coupled_solve(ab: np.ndarray, bw: int, B, f: np.ndarray, G: np.ndarray | None,
                  K_r: np.ndarray | None = None, rows: np.ndarray | None = None,
                  B_dense: np.ndarray | None = None) -> np.ndarray:
    """Displacements u (n_dof, n_rhs) of the structure (band storage ``ab``, half-bandwidth ``bw``)
    coupled to a soil of flexibility G at the columns of ``B`` (sparse n_dof × n_c), for loads f
    (n_dof, n_rhs), by the flexibility (Schur-complement) formulation of the module docstring.

    ``K_r`` (n_c,): reference springs already added to ``ab`` as B·diag(K_r)·Bᵀ (ω = 0
    regularisation); the soil flexibility is corrected to (I − G K_r)⁻¹G (Woodbury, exact).
    ``G`` None: no soil (``ab`` holds everything). ``rows``: return only these DOFs;
    ``B_dense``: B as a dense array (reused across frequencies)."""
    if G is None:
        u = sla.solve_banded((bw, bw), ab, f, check_finite=False)
        return u if rows is None else u[rows]
    nc = B.shape[1]
    Bd = B.toarray() if B_dense is None else B_dense
    rhs = np.concatenate([Bd, f], axis=1).astype(complex)
    Y = sla.solve_banded((bw, bw), ab, rhs, overwrite_b=True, check_finite=False)
    BtY = B.T @ Y                      # sparse selection: (n_c, n_c + n_rhs)
    C = BtY[:, :nc]
    r = BtY[:, nc:]
    if K_r is not None:
        G = np.linalg.solve(np.eye(nc) - G * K_r[None, :], G)
    q = np.linalg.solve(G + C, r)
    if rows is not None:
        Y = Y[rows]
    return Y[:, nc:] - Y[:, :nc] @ q


# ----------------------------------------------------------------------------- checks
def _check_options(n_elements, dx, f_max, coupling, observation, tail):
    try:
        n = int(n_elements)
    except (TypeError, ValueError):
        raise SolverInputError(f"must be an integer, got {n_elements!r}",
                               field="n_elements") from None
    if n != n_elements or n < 2:
        raise SolverInputError(f"must be an integer >= 2, got {n_elements!r}", field="n_elements")
    vals = {}
    for name, val in (("dx", dx), ("f_max", f_max), ("tail", tail)):
        try:
            v = float(val)
        except (TypeError, ValueError):
            raise SolverInputError(f"must be a number, got {val!r}", field=name) from None
        if not math.isfinite(v) or (v <= 0 if name != "tail" else v < 0):
            raise SolverInputError(f"must be finite and {'>= 0' if name == 'tail' else '> 0'}, "
                                   f"got {v}", field=name)
        vals[name] = v
    if coupling not in ("bell", "width"):
        raise SolverInputError(f"must be 'bell' or 'width', got {coupling!r}", field="coupling")
    try:
        lo, hi = (float(v) for v in observation)
    except (TypeError, ValueError):
        raise SolverInputError(f"must be (x_min, x_max) in m, got {observation!r}",
                               field="observation") from None
    L = n * vals["dx"]
    if not (0 <= lo <= hi <= L):
        raise SolverInputError(f"must satisfy 0 <= x_min <= x_max <= track length {L:g} m, got "
                               f"{observation!r}", field="observation")
    return n, vals["dx"], vals["f_max"], (lo, hi), vals["tail"]


def _warn(msgs: list[str], cls, text: str) -> None:
    msgs.append(text)
    warnings.warn(text, cls, stacklevel=3)


# ----------------------------------------------------------------------------- the solver
def simulate_finite(soil, track, train, speed: float, *, n_elements: int = 500, dx: float = 0.67,
                    f_max: float = 30.0, coupling: str = "bell",
                    observation: tuple[float, float] = (201.0, 235.0), tail: float = 2.0,
                    progress: Callable[[int, int], None] | None = None,
                    **options) -> Result:
    """Rail deflection of a finite ``track`` on ``soil`` under ``train`` at ``speed`` (m/s).

    Parameters
    ----------
    soil : SoilProfile or WinklerFoundation.
    track : EulerBernoulliTrack, Model2Track or Model3Track.
    train : rail_dyn.trains.Train (positions m, loads N downward).
    speed : m/s, finite and > 0 (else SolverInputError naming 'speed').
    n_elements, dx : mesh, default 500 × 0.67 m (the seed's 335 m).
    f_max : highest frequency, Hz (default 30).
    coupling : "bell" (default) or "width" (DESIGN §2.2); σ = track.bell_sigma.
    observation : x-range (m) whose nodes' peaks are averaged (default 201–235 m, Article II).
    tail : s of zero padding after the last axle has left, before the window is rounded up to
        the ladder (free oscillation decays there instead of wrapping around).
    progress : callable(done, total) called after every block of frequencies, or None.
    options : ``block`` (frequencies per progress call, default 16); ``threads`` (BLAS threads
        in the frequency loop, default 1: the many small dense solves run fastest
        single-threaded, and a shared machine is not oversubscribed; None: leave as is);
        ``workers`` (threads working on different frequency blocks of the soil-coupled loop,
        default min(2, CPU count));
        ``rel`` forwarded to the soil table; unknown options raise SolverInputError.

    Returns a :class:`rail_dyn.results.Result` (``from_histories``): x (n_nodes,) m, t (n_fft,) s
    over the whole window T, displacement (n_t, n_nodes) m of the rail, upward positive;
    ``meta`` holds the grids (T, dt, n_frequencies, f_max, dx, n_elements, coupling).
    """
    v = check_speed(speed)
    n_el, dx, f_max, obs, tail = _check_options(n_elements, dx, f_max, coupling, observation,
                                                tail)
    block = int(options.pop("block", 16))
    threads = options.pop("threads", 1)
    workers = int(options.pop("workers", min(2, os.cpu_count() or 1)))
    rel = options.pop("rel", None)
    if options:
        raise SolverInputError(f"unknown option(s) {sorted(options)}", field=sorted(options)[0])
    if not isinstance(track, EulerBernoulliTrack | Model2Track | Model3Track):
        raise SolverInputError(f"unknown track type {type(track).__name__}", field="track")
    L = n_el * dx
    msgs: list[str] = []
    if train.length > L:
        _warn(msgs, TrackLengthWarning, f"train length {train.length:g} m exceeds the track "
                                        f"length {L:g} m: the whole train is never on the track")
    if obs[0] < DEVELOPMENT_LENGTH or obs[1] > L - DEVELOPMENT_LENGTH:
        _warn(msgs, TrackLengthWarning,
              f"observation range {obs[0]:g}–{obs[1]:g} m is closer than {DEVELOPMENT_LENGTH:g} "
              f"m to an end of the {L:g} m track: the response may not be fully developed")
    lam = shortest_wavelength(track, f_max)
    if lam / dx + 1 < MIN_NODES_PER_WAVELENGTH:
        _warn(msgs, MeshResolutionWarning,
              f"f_max = {f_max:g} Hz: the shortest bending wavelength {lam:.3g} m spans "
              f"{lam / dx + 1:.1f} nodes of dx = {dx:g} m (< {MIN_NODES_PER_WAVELENGTH}); "
              f"lower f_max or refine dx")

    plan = frequency_plan(L, train, v, dx, f_max, tail)
    structure = assemble(track, n_el, dx)
    n_nodes = structure.n_nodes
    bw = structure.bandwidth
    abK = to_banded(structure.K, bw)
    abL = to_banded(structure.K_loss, bw)
    abM = to_banded(structure.M, bw)
    Sw, Sm = load_spectrum(train, v, n_nodes, dx, plan["n_fft"], plan["dt"], plan["m_max"])
    omega = plan["omega"]
    n_w = omega.size

    winkler = isinstance(soil, WinklerFoundation)
    nodal = None
    if winkler:
        abK = abK + to_banded(winkler_matrix(structure, soil.k, track), bw)
    else:
        from ..soil.green import nodal_flexibility

        kw = {} if rel is None else {"rel": rel}
        nodal = nodal_flexibility(soil, n_nodes, dx, plan["T"], f_max, coupling=coupling,
                                  sigma=track.bell_sigma, **kw)
        if nodal.omega.size != n_w or not np.allclose(nodal.omega, omega):
            raise RuntimeError("soil table frequencies do not match the finite solver's ladder")

    with _blas_threads(threads):
        U = _frequency_loop(structure, bw, abK, abL, abM, Sw, Sm, omega, winkler, nodal,
                            progress, block, workers)
    return _result(U, plan, structure, v, train, obs, msgs, f_max, dx, n_el, coupling,
                   winkler, track)


def _blas_threads(threads):
    """Context limiting the BLAS thread pool (threadpoolctl), or a no-op."""
    if threads is None:
        return contextlib.nullcontext()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - optional speed-up
        return contextlib.nullcontext()
    return threadpool_limits(limits=int(threads), user_api="blas")


def _frequency_loop(structure, bw, abK, abL, abM, Sw, Sm, omega, winkler, nodal, progress,
                    block, workers=1) -> np.ndarray:
    """Rail displacement spectra U (n_omega, n_nodes), m·s, downward positive."""
    n_w = omega.size
    n_nodes = structure.n_nodes
    U = np.zeros((n_w, n_nodes), dtype=complex)

    def load(m):
        f = np.zeros((structure.n_dof, 1), dtype=complex)
        f[structure.rail_w, 0] = Sw[m]
        f[structure.rail_theta, 0] = Sm[m]
        return f

    if winkler:
        for m in range(n_w):
            s = 1.0 if m > 0 else 0.0
            ab = abK + 1j * s * abL - omega[m] ** 2 * abM
            U[m] = coupled_solve(ab, bw, None, load(m), None, rows=structure.rail_w)[:, 0]
            if progress is not None and ((m + 1) % block == 0 or m + 1 == n_w):
                progress(m + 1, n_w)
        return U
    return _coupled_loop(structure, bw, abK, abL, abM, load, omega, nodal, progress, block,
                         workers)


def _coupled_loop(structure, bw, abK, abL, abM, load, omega, nodal, progress, block, workers):
    """Soil-coupled frequency loop: the structure's flexibility at the coupling and rail DOFs
    from the batched block-tridiagonal selected inverse (:mod:`rail_dyn.solvers._blocks`),
    K_b⁻¹f from one banded solve, then the Schur-complement solve on the coupling DOFs."""
    from ._blocks import node_blocks, selected_inverse

    d = structure.dofs_per_node
    N = structure.n_nodes
    Bc = structure.B.tocsc()
    c_dof = Bc.indices[Bc.indptr[:-1]]             # unit columns: the DOF of each coupling point
    if not (np.all(np.diff(Bc.indptr) == 1) and np.allclose(Bc.data, 1.0)):
        raise ValueError("coupling columns must select single DOFs")
    sel = np.unique(np.concatenate([c_dof % d, structure.rail_w % d]))
    ns = sel.size
    pos = {int(l): k for k, l in enumerate(sel)}
    c_pos = (c_dof // d) * ns + np.array([pos[int(l)] for l in c_dof % d])
    r_pos = (structure.rail_w // d) * ns + pos[int(structure.rail_w[0] % d)]
    DK, UK = node_blocks(structure.K, d)
    DL, UL = node_blocks(structure.K_loss, d)
    DM, UM = node_blocks(structure.M, d)
    n_w = omega.size
    same = np.array_equal(c_pos, np.arange(N * ns)) and np.array_equal(r_pos, c_pos)
    nb = int(max(1, min(block, 2.5e8 // (16 * (N * ns) ** 2))))
    U = np.zeros((n_w, N), dtype=complex)
    nc = c_dof.size

    def batch(m0: int) -> tuple[np.ndarray, np.ndarray]:
        ms = np.arange(m0, min(m0 + nb, n_w))
        w = omega[ms][:, None, None, None]
        sg = (ms > 0).astype(float)[:, None, None, None]
        D = DK[None] + 1j * sg * DL[None] - w**2 * DM[None]
        Ub = UK[None] + 1j * sg * UL[None] - w**2 * UM[None]
        Gs = np.empty((ms.size, nc, nc), dtype=complex)
        rhs = np.empty((ms.size, nc), dtype=complex)
        yr = np.empty((ms.size, N), dtype=complex)
        for b, m in enumerate(ms):
            G = soil_flexibility_matrix(structure, nodal, m)
            sgn = 1.0 if m > 0 else 0.0
            if structure.series_k is not None:
                G = G + np.diag(1.0 / (structure.series_k * (1 + 1j * sgn * structure.series_loss)))
            ab = abK + 1j * sgn * abL - omega[m] ** 2 * abM
            if m == 0:
                K_r = REGULARISATION / np.real(np.diag(G))
                np.add.at(D[b], (c_dof // d, c_dof % d, c_dof % d), K_r)
                ab = ab + to_banded(structure.B @ _diag_sparse(K_r) @ structure.B.T, bw)
                G = np.linalg.solve(np.eye(nc) - G * K_r[None, :], G)
            y = sla.solve_banded((bw, bw), ab, load(m), check_finite=False)[:, 0]
            Gs[b] = G
            rhs[b] = y[c_dof]
            yr[b] = y[structure.rail_w]
        X = selected_inverse(D, Ub, sel)
        if same:
            # Model 1: coupling = rail DOFs, so X q = rhs − G q and X can be overwritten
            X += Gs
            q = np.linalg.solve(X, rhs[..., None])
        else:
            Xrc = X[:, r_pos[:, None], c_pos[None, :]]
            A = X[:, c_pos[:, None], c_pos[None, :]]
            A += Gs
            q = np.linalg.solve(A, rhs[..., None])
            return ms, yr - (Xrc @ q)[..., 0]
        return ms, yr - rhs + (Gs @ q)[..., 0]

    starts = range(0, n_w, nb)
    if workers > 1:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=workers) as pool:
            done = 0
            for ms, ub in pool.map(batch, starts):
                U[ms] = ub
                done += ms.size
                if progress is not None:
                    progress(done, n_w)
    else:
        for m0 in starts:
            ms, ub = batch(m0)
            U[ms] = ub
            if progress is not None:
                progress(int(ms[-1]) + 1, n_w)
    return U


def _result(U, plan, structure, v, train, obs, msgs, f_max, dx, n_el, coupling, winkler,
            track) -> Result:
    n_nodes = structure.n_nodes
    n_w = U.shape[0]
    n_fft, dt = plan["n_fft"], plan["dt"]
    full = np.zeros((n_fft // 2 + 1, n_nodes), dtype=complex)
    full[:n_w] = U
    hist = -np.fft.irfft(full / dt, n=n_fft, axis=0)   # upward positive
    x = dx * np.arange(n_nodes)
    t = dt * np.arange(n_fft)
    meta = {"T": plan["T"], "dt": dt, "n_fft": n_fft, "n_frequencies": n_w, "f_max": f_max,
            "dx": dx, "n_elements": n_el, "coupling": coupling, "duration": plan["duration"],
            "soil": "winkler" if winkler else "layered", "track_model": type(track).__name__,
            "peaks": f"average over the nodes in {obs[0]:g}–{obs[1]:g} m of each node's max/min"}
    return Result.from_histories(speed=v, train=train, x=x, t=t, displacement=hist,
                                 front_position=0.0, observation=obs, warnings=msgs, meta=meta,
                                 method="finite")


def _diag_sparse(v):
    import scipy.sparse as sp

    return sp.diags(v)
