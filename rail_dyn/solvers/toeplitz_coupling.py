"""Iterative solution of the soil–structure coupling of the finite track (Toeplitz soil, banded
structure, circulant preconditioner) — the fast route of :mod:`rail_dyn.solvers.finite`.

Per frequency the finite solver solves, for the interface forces q (module docstring of
:mod:`rail_dyn.solvers.finite`),

    (G + S_s + Bᵀ K_b⁻¹ B) q = Bᵀ K_b⁻¹ f,

G the soil flexibility between the coupling points (block Toeplitz: c×c blocks, c = 1 for the
vertical-only Model 1, 2 for vertical + longitudinal), S_s the series springs' flexibility
(diagonal), K_b the banded structure. Forming Bᵀ K_b⁻¹ B (a dense N·c square) and factorising it
costs O((N c)³) per frequency. Here instead the system is solved by GMRES (Saad & Schultz 1986;
scipy.sparse.linalg.gmres) with

- G·q by FFT: the Toeplitz blocks embedded in circulants of size M ≥ 2N (O(M log M));
- Bᵀ K_b⁻¹ B·q by one banded LU solve (LAPACK zgbtrf once per frequency, zgbtrs per iteration:
  O(n_dof·bandwidth));
- preconditioner: the inverse of the same operator for the *infinite, uniform* track — a block
  circulant whose symbol at θ = k·dx is Ĝ(θ) + S_s + [S(θ)⁻¹]_cc with the structure's symbol
  S(θ) = D + U e^{iθ} + Uᵀ e^{−iθ} of an interior node (D, U its diagonal and upper node blocks).
  This is the moving solver's physics on the finite mesh; the finite track differs from it only
  through its ends, a perturbation of low rank, so GMRES converges in a few tens of iterations
  (T. Chan 1988; R. Chan & Ng 1996, "Conjugate gradient methods for Toeplitz systems").

Every iteration costs O(N log N), so a frequency costs O(iterations · N log N) instead of O(N³).
A frequency whose GMRES does not reach the tolerance is solved by the direct banded route.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.fft
import scipy.linalg as sla
from scipy.linalg import lapack
from scipy.sparse.linalg import LinearOperator, gmres

__all__ = ["CouplingSystem", "CouplingBatch", "batched_gmres", "circulant_symbols", "GMRES_RTOL",
           "GMRES_RESTART"]

GMRES_RTOL = 1e-9
"""Relative residual at which GMRES stops. The histories need ~1e-4, but the coupled system can
have a condition number of ~1e4 at single frequencies: at 1e-7 the interface forces of the tests'
stand-in soil differ from the dense solve by up to 2.5e-3 of their maximum (the peak-to-peak on
Ledsgaard by < 2e-6), so the tolerance stays at 1e-9 (18 instead of 15 median iterations)."""

GMRES_RESTART = 80
"""Krylov vectors kept before a restart; MAX_CYCLES restarts at most."""

MAX_CYCLES = 4


def _fft_size(n: int) -> int:
    """Smallest power of two ≥ 2n (circulant embedding of an n × n Toeplitz matrix)."""
    return 1 << int(np.ceil(np.log2(2 * n)))


def circulant_symbols(columns: dict[tuple[int, int], np.ndarray], n: int, c: int,
                      M: int) -> np.ndarray:
    """FFT symbols Ĝ (M, c, c) of the block-Toeplitz matrix whose (a, b) block has entries
    g_ab(i − j), ``columns[(a, b)]`` = g_ab(s) for s = −(n−1)..(n−1) (length 2n − 1), embedded
    in circulants of size M (≥ 2n − 1). The generators may carry leading batch axes
    (..., 2n − 1): the symbols are then (..., M, c, c)."""
    lead = next(iter(columns.values())).shape[:-1]
    out = np.zeros(lead + (M, c, c), dtype=complex)
    s = np.arange(-(n - 1), n)
    for (a, b), g in columns.items():
        col = np.zeros(lead + (M,), dtype=complex)
        col[..., s % M] = g
        out[..., :, a, b] = scipy.fft.fft(col, axis=-1)
    return out


@dataclass
class CouplingSystem:
    """The coupled system of one frequency (see module docstring).

    ``lab`` (3bw+1, n_dof): the structure's dynamic stiffness in LAPACK ``gbtrf`` band storage
    (half-bandwidth ``bw``; the first bw rows are workspace; overwritten by the LU factors);
    ``c_dof`` (N·c,): the DOF of each coupling column, node-major; ``G_hat`` (M, c, c):
    the soil's circulant symbols; ``series`` (N·c,) or None: series flexibility (m/N);
    ``D``, ``U`` (d, d): an interior node's diagonal and upper blocks; ``c_local`` (c,): local
    DOF index of each coupling direction within a node.
    """

    lab: np.ndarray
    bw: int
    c_dof: np.ndarray
    G_hat: np.ndarray
    series: np.ndarray | None
    D: np.ndarray
    U: np.ndarray
    c_local: np.ndarray

    def __post_init__(self) -> None:
        n_dof = self.lab.shape[1]
        self._lu, self._piv, info = lapack.zgbtrf(self.lab, self.bw, self.bw, overwrite_ab=True)
        if info != 0:
            raise np.linalg.LinAlgError(f"banded LU failed (info {info})")
        self.n_dof = n_dof
        self.c = self.G_hat.shape[1]
        self.N = self.c_dof.size // self.c
        self.M = self.G_hat.shape[0]
        self._P_inv = self._preconditioner_symbol()
        # (c, c, M) copies: the matrix–vector products run along contiguous frequency rows
        self._G_sym = np.ascontiguousarray(np.moveaxis(self.G_hat, 0, -1))
        self._P_sym = np.ascontiguousarray(np.moveaxis(self._P_inv, 0, -1))
        self.iterations = 0

    def solve_structure(self, rhs: np.ndarray) -> np.ndarray:
        """K_b⁻¹ rhs (rhs (n_dof,) or (n_dof, k))."""
        x, info = lapack.zgbtrs(self._lu, self.bw, self.bw, rhs, self._piv)
        if info != 0:
            raise np.linalg.LinAlgError(f"banded solve failed (info {info})")
        return x

    def _circulant(self, symbol: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The block circulant of ``symbol`` (c, c, M) applied to q (N·c,), node-major: FFTs along
        the contiguous last axis of (c, M) arrays (one per direction)."""
        Q = np.zeros((self.c, self.M), dtype=complex)
        Q[:, : self.N] = q.reshape(self.N, self.c).T
        Qh = scipy.fft.fft(Q, axis=-1, overwrite_x=True)
        if self.c == 1:
            Y = symbol[0, 0] * Qh[0]
            return scipy.fft.ifft(Y, overwrite_x=True)[: self.N]
        Y = np.empty_like(Qh)
        Y[0] = symbol[0, 0] * Qh[0] + symbol[0, 1] * Qh[1]
        Y[1] = symbol[1, 0] * Qh[0] + symbol[1, 1] * Qh[1]
        return scipy.fft.ifft(Y, axis=-1, overwrite_x=True)[:, : self.N].T.ravel()

    def _soil(self, q: np.ndarray) -> np.ndarray:
        """(G + S_s) q by FFT."""
        out = self._circulant(self._G_sym, q)
        if self.series is not None:
            out = out + self.series * q
        return out

    def _structure(self, q: np.ndarray) -> np.ndarray:
        """Bᵀ K_b⁻¹ B q."""
        rhs = np.zeros(self.n_dof, dtype=complex)
        rhs[self.c_dof] = q
        return self.solve_structure(rhs)[self.c_dof]

    def matvec(self, q: np.ndarray) -> np.ndarray:
        """(G + S_s + Bᵀ K_b⁻¹ B) q."""
        self.iterations += 1
        return self._soil(q) + self._structure(q)

    def _preconditioner_symbol(self) -> np.ndarray:
        """(Ĝ + S_s + [S(θ)⁻¹]_cc)⁻¹ on the M circulant frequencies θ_j = 2πj/M.

        [S(θ)⁻¹]_cc from a solve with the c coupling unit vectors (not a full inverse), and only
        for 0 ≤ θ ≤ π: the chain is symmetric (lower blocks Uᵀ), so S(−θ) = S(θ)ᵀ and
        [S(−θ)⁻¹]_cc = ([S(θ)⁻¹]_cc)ᵀ."""
        half = self.M // 2 + 1
        theta = 2 * np.pi * np.arange(half) / self.M
        e = np.exp(1j * theta)[:, None, None]
        S = self.D[None] + self.U[None] * e + self.U.T[None] / e
        E = np.zeros((half, self.D.shape[0], self.c), dtype=complex)
        E[:, self.c_local, np.arange(self.c)] = 1.0
        X = np.linalg.solve(S, E)[:, self.c_local, :]
        Sinv = np.empty((self.M, self.c, self.c), dtype=complex)
        Sinv[:half] = X
        Sinv[half:] = np.swapaxes(X[1:self.M - half + 1][::-1], 1, 2)
        P = self.G_hat + Sinv
        if self.series is not None:
            mid = (self.N // 2) * self.c
            P = P + np.diag(self.series[mid:mid + self.c])[None]
        return np.linalg.inv(P)

    def precondition(self, r: np.ndarray) -> np.ndarray:
        """The infinite-track approximation of the inverse applied to r."""
        return self._circulant(self._P_sym, r)

    def solve(self, f: np.ndarray,
              G_dense: Callable[[], np.ndarray] | None = None) -> tuple[np.ndarray, bool]:
        """Structure displacements u = K_b⁻¹(f − B q) (n_dof,) for the load f (n_dof,), and
        whether GMRES converged (if not and ``G_dense`` is given — a callable returning the
        dense G + S_s — the interface forces come from the direct dense solve)."""
        y = self.solve_structure(f.astype(complex))
        r = y[self.c_dof]
        n = r.size
        A = LinearOperator((n, n), matvec=self.matvec, dtype=complex)
        Mop = LinearOperator((n, n), matvec=self.precondition, dtype=complex)
        q, info = gmres(A, r, rtol=GMRES_RTOL, restart=GMRES_RESTART, maxiter=MAX_CYCLES, M=Mop)
        ok = info == 0
        if not ok and G_dense is not None:
            Bcols = np.zeros((self.n_dof, n), dtype=complex)
            Bcols[self.c_dof, np.arange(n)] = 1.0
            X = self.solve_structure(Bcols)[self.c_dof]
            q = sla.solve(G_dense() + X, r)
        rhs = np.zeros(self.n_dof, dtype=complex)
        rhs[self.c_dof] = q
        return y - self.solve_structure(rhs), ok


def soil_columns(zz: np.ndarray, xx: np.ndarray | None,
                 xz: np.ndarray | None) -> dict[tuple[int, int], np.ndarray]:
    """The block-Toeplitz generators g_ab(s), s = −(N−1)..N−1, of the soil flexibility between
    coupling points from the nodal flexibility rows (``zz``, ``xx`` even in s, ``xz`` odd: u_x at
    x_i per unit F_z at x_j = sign(i−j)·xz[|i−j|]); block order (z, x) as the coupling columns."""
    n = zz.shape[-1]
    s = np.arange(-(n - 1), n)
    a = np.abs(s)
    cols = {(0, 0): zz[..., a]}
    if xx is not None:
        cols[(1, 1)] = xx[..., a]
        cols[(1, 0)] = np.sign(s) * xz[..., a]
        cols[(0, 1)] = -np.sign(s) * xz[..., a]     # G_zx = G_xzᵀ
    return cols


# ----------------------------------------------------------------------------- batched route
BATCH_RTOL = 1e-13
"""Preconditioned relative residual ‖M⁻¹(b − A x)‖/‖M⁻¹b‖ at which the batched GMRES stops:
tighter than GMRES_RTOL because it is a weaker measure than scipy's criterion where the coupled
operator is ill conditioned (low frequencies; κ(A) ~ 1e5 on the tests' stand-in soil). Measured
on the stand-in soil, Model 3, 4 Hz, histories against the direct path: scipy at 1e-9 2.0e-7 of
the peak (22 iterations); batched at 1e-9 and 1e-11 up to 3.2e-6 (14); at 1e-13 4.1e-8 (15)."""

BATCH_RESIDUAL_TOL = GMRES_RTOL
"""A system of a batch whose residual ‖M⁻¹(b − A x)‖/‖M⁻¹b‖, recomputed after the batched GMRES,
exceeds this (the scalar route's own criterion) is solved again by the scalar route
(:meth:`CouplingSystem.solve`). The recomputed residual can stall above BATCH_RTOL where the
coupled operator is ill conditioned (Model 2 on Ledsgaard below 1.5 Hz: 1e-10…6e-10)."""

MAX_BATCH_ITERATIONS = 120
"""Krylov vectors of the batched GMRES (no restart; the scalar route allows MAX_CYCLES ×
GMRES_RESTART = 320 iterations and takes over any system that has not converged here)."""


def batched_gmres(matvec: Callable[[np.ndarray, np.ndarray], np.ndarray],
                  precondition: Callable[[np.ndarray], np.ndarray], b: np.ndarray, *,
                  rtol: float = GMRES_RTOL, maxiter: int | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """GMRES (Saad & Schultz 1986) on nb independent systems A_b x_b = b_b at once, left
    preconditioned (M_b⁻¹A_b x_b = M_b⁻¹b_b: the residual monitored is ‖M⁻¹(b − A x)‖, which
    bounds the error through the small condition number of M⁻¹A — the coupled operator A
    itself can have κ ~ 1e4, GMRES_RTOL), Arnoldi by classical Gram–Schmidt applied twice
    (CGS2: as stable as modified Gram–Schmidt, and a batched matrix product instead of a
    loop), complex Givens rotations.

    Why not scipy.sparse.linalg.gmres: it solves one system at a time, and on the finite track
    (1000 unknowns, ~20 iterations) its per-iteration Python work costs as much as the FFTs
    and banded solves; batched over the frequencies of a block the same operations run on
    (nb, n) arrays. ``matvec(V, active)``: A_b V_b for the systems where ``active`` (rows of
    inactive ones may be anything); ``precondition(V)``: M_b⁻¹ V_b; b (nb, n).
    Returns x (nb, n), converged (nb,) bool (residual estimate ≤ rtol·‖M⁻¹b‖) and the iteration
    count of each system. Each system's solution uses the Krylov space at which it converged;
    the Arnoldi of a converged system is frozen (its rows are zeroed)."""
    maxiter = MAX_BATCH_ITERATIONS if maxiter is None else int(maxiter)
    nb, n = b.shape
    b = precondition(b)
    beta = np.linalg.norm(b, axis=1)
    safe = np.where(beta > 0, beta, 1.0)
    V = np.zeros((nb, maxiter + 1, n), dtype=complex)
    Vc = np.zeros((nb, maxiter + 1, n), dtype=complex)      # conj(V), kept row by row
    H = np.zeros((nb, maxiter + 1, maxiter), dtype=complex)
    cs = np.zeros((nb, maxiter))
    sn = np.zeros((nb, maxiter), dtype=complex)
    g = np.zeros((nb, maxiter + 1), dtype=complex)
    g[:, 0] = beta
    V[:, 0] = b / safe[:, None]
    Vc[:, 0] = V[:, 0].conj()
    its = np.zeros(nb, dtype=int)
    done = beta == 0
    for j in range(maxiter):
        active = ~done
        if not active.any():
            break
        W = precondition(matvec(V[:, j], active))
        W[done] = 0.0
        Vj, Vcj = V[:, : j + 1], Vc[:, : j + 1]
        h = np.zeros((nb, j + 1), dtype=complex)
        for _ in range(2):                                   # CGS2
            dh = (Vcj @ W[:, :, None])[:, :, 0]
            W -= (dh[:, None, :] @ Vj)[:, 0]
            h += dh
        hn = np.linalg.norm(W, axis=1)
        V[:, j + 1] = W / np.where(hn > 0, hn, 1.0)[:, None]
        Vc[:, j + 1] = V[:, j + 1].conj()
        col = np.empty((nb, j + 2), dtype=complex)
        col[:, : j + 1] = h
        col[:, j + 1] = hn
        for i in range(j):                                   # previous rotations
            t = cs[:, i] * col[:, i] + sn[:, i] * col[:, i + 1]
            col[:, i + 1] = -np.conj(sn[:, i]) * col[:, i] + cs[:, i] * col[:, i + 1]
            col[:, i] = t
        a, bb = col[:, j], col[:, j + 1]
        rho = np.hypot(np.abs(a), np.abs(bb))
        zero = rho == 0
        ra = np.where(zero, 1.0, rho)
        absa = np.abs(a)
        phase = np.where(absa > 0, a / np.where(absa > 0, absa, 1.0), 1.0)
        cs[:, j] = np.where(zero, 1.0, absa / ra)
        sn[:, j] = np.where(zero, 0.0, phase * np.conj(bb) / ra)
        col[:, j] = np.where(zero, a, phase * rho)
        col[:, j + 1] = 0.0
        H[:, : j + 2, j] = col
        g[:, j + 1] = -np.conj(sn[:, j]) * g[:, j]
        g[:, j] = cs[:, j] * g[:, j]
        its[active] = j + 1
        done = done | (np.abs(g[:, j + 1]) <= rtol * beta) | (hn == 0)
    converged = beta == 0
    converged |= np.abs(g[np.arange(nb), its]) <= rtol * beta
    y_basis = np.zeros((nb, n), dtype=complex)
    for k in range(nb):
        m = its[k]
        if m == 0:
            continue
        y = sla.solve_triangular(H[k, :m, :m], g[k, :m])
        y_basis[k] = y @ V[k, :m]
    return y_basis, converged, its


@dataclass
class CouplingBatch:
    """The coupled systems of a batch of nb frequencies (see module docstring), solved together
    by :func:`batched_gmres`: the soil products and the preconditioner as batched FFTs, the
    structure by one banded LU per frequency.

    ``labs``: nb arrays (3bw+1, n_dof), Fortran order, the structures' dynamic stiffness in
    LAPACK ``gbtrf`` band storage (overwritten by their LU factors); ``G_hat`` (nb, M, c, c);
    ``series`` (nb, N·c) or None; ``D``, ``U`` (nb, d, d) an interior node's blocks; the other
    fields as :class:`CouplingSystem`."""

    labs: list[np.ndarray]
    bw: int
    c_dof: np.ndarray
    G_hat: np.ndarray
    series: np.ndarray | None
    D: np.ndarray
    U: np.ndarray
    c_local: np.ndarray

    def __post_init__(self) -> None:
        self.nb = len(self.labs)
        self.n_dof = self.labs[0].shape[1]
        self.c = self.G_hat.shape[-1]
        self.N = self.c_dof.size // self.c
        self.M = self.G_hat.shape[1]
        self._lu = []
        for lab in self.labs:
            lu, piv, info = lapack.zgbtrf(lab, self.bw, self.bw, overwrite_ab=True)
            if info != 0:
                raise np.linalg.LinAlgError(f"banded LU failed (info {info})")
            self._lu.append((lu, piv))
        self.labs = []
        P_inv = self._preconditioner_symbols()
        # (nb, c, c, M): the products run along contiguous frequency rows
        self._G_sym = np.ascontiguousarray(np.moveaxis(self.G_hat, 1, -1))
        self._P_sym = np.ascontiguousarray(np.moveaxis(P_inv, 1, -1))
        self.iterations = np.zeros(self.nb, dtype=int)
        self._Q = np.zeros((self.nb, self.c, self.M), dtype=complex)

    def _preconditioner_symbols(self) -> np.ndarray:
        """(Ĝ + S_s + [S(θ)⁻¹]_cc)⁻¹ (nb, M, c, c): :meth:`CouplingSystem._preconditioner_symbol`
        for every frequency of the batch at once."""
        half = self.M // 2 + 1
        theta = 2 * np.pi * np.arange(half) / self.M
        e = np.exp(1j * theta)[None, :, None, None]
        S = self.D[:, None] + self.U[:, None] * e + np.swapaxes(self.U, 1, 2)[:, None] / e
        E = np.zeros((self.D.shape[1], self.c), dtype=complex)
        E[self.c_local, np.arange(self.c)] = 1.0
        X = np.linalg.solve(S, np.broadcast_to(E, S.shape[:2] + E.shape))[:, :, self.c_local, :]
        Sinv = np.empty((self.nb, self.M, self.c, self.c), dtype=complex)
        Sinv[:, :half] = X
        Sinv[:, half:] = np.swapaxes(X[:, 1:self.M - half + 1][:, ::-1], 2, 3)
        P = self.G_hat + Sinv
        if self.series is not None:
            mid = (self.N // 2) * self.c
            P = P + np.einsum("bi,ij->bij", self.series[:, mid:mid + self.c],
                              np.eye(self.c))[:, None]
        return np.linalg.inv(P)

    def _circulant(self, symbol: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The block circulants ``symbol`` (nb, c, c, M) applied to q (nb, N·c), node-major."""
        nb, c, N = q.shape[0], self.c, self.N
        Q = self._Q                         # zero beyond N: the circulant embedding
        Q[:, :, :N] = np.swapaxes(q.reshape(nb, N, c), 1, 2)
        Qh = scipy.fft.fft(Q, axis=-1)
        if c == 1:
            Y = symbol[:, 0] * Qh
        else:
            Y = np.empty_like(Qh)
            Y[:, 0] = symbol[:, 0, 0] * Qh[:, 0] + symbol[:, 0, 1] * Qh[:, 1]
            Y[:, 1] = symbol[:, 1, 0] * Qh[:, 0] + symbol[:, 1, 1] * Qh[:, 1]
        y = scipy.fft.ifft(Y, axis=-1, overwrite_x=True)[:, :, :N]
        return np.swapaxes(y, 1, 2).reshape(nb, N * c)

    def solve_structure(self, k: int, rhs: np.ndarray) -> np.ndarray:
        """K_b⁻¹ rhs for frequency k of the batch (rhs (n_dof,) or (n_dof, r))."""
        lu, piv = self._lu[k]
        x, info = lapack.zgbtrs(lu, self.bw, self.bw, rhs, piv)
        if info != 0:
            raise np.linalg.LinAlgError(f"banded solve failed (info {info})")
        return x

    def matvec(self, q: np.ndarray, active: np.ndarray) -> np.ndarray:
        """(G + S_s + Bᵀ K_b⁻¹ B) q for the batch (q (nb, N·c)); rows of inactive systems are
        left at their soil part."""
        out = self._circulant(self._G_sym, q)
        if self.series is not None:
            out += self.series * q
        rhs = np.zeros(self.n_dof, dtype=complex)
        for k in np.flatnonzero(active):
            rhs[self.c_dof] = q[k]
            out[k] += self.solve_structure(k, rhs)[self.c_dof]
            self.iterations[k] += 1
        return out

    def precondition(self, r: np.ndarray) -> np.ndarray:
        """The infinite-track approximation of the inverses applied to r (nb, N·c)."""
        return self._circulant(self._P_sym, r)

    def solve(self, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Structure displacements u_k = K_b⁻¹(f_k − B q_k) (nb, n_dof) for the loads f (nb,
        n_dof); the interface forces q (nb, N·c); and, per system, whether its recomputed
        (preconditioned) residual ‖M⁻¹(r − A q)‖/‖M⁻¹r‖ is ≤ BATCH_RESIDUAL_TOL (a system that
        is not is for the caller to solve again by the scalar route)."""
        f = np.asarray(f, dtype=complex)
        y = np.stack([self.solve_structure(k, f[k]) for k in range(self.nb)])
        r = y[:, self.c_dof]
        q, _, _ = batched_gmres(self.matvec, self.precondition, r, rtol=BATCH_RTOL,
                                maxiter=MAX_BATCH_ITERATIONS)
        u = np.empty_like(y)
        for k in range(self.nb):
            rhs = f[k].copy()
            rhs[self.c_dof] -= q[k]
            u[k] = self.solve_structure(k, rhs)
        # the true residual without another structure solve: Bᵀu = r − Bᵀ K_b⁻¹ B q, so
        # r − (G + S_s + Bᵀ K_b⁻¹ B) q = Bᵀu − (G + S_s) q
        soil = self._circulant(self._G_sym, q)
        if self.series is not None:
            soil += self.series * q
        res = np.linalg.norm(self.precondition(u[:, self.c_dof] - soil), axis=1)
        self.residual = res / np.maximum(np.linalg.norm(self.precondition(r), axis=1), 1e-300)
        return u, q, self.residual <= BATCH_RESIDUAL_TOL
