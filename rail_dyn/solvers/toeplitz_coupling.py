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

__all__ = ["CouplingSystem", "circulant_symbols", "GMRES_RTOL", "GMRES_RESTART"]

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
    in circulants of size M (≥ 2n − 1)."""
    out = np.zeros((M, c, c), dtype=complex)
    s = np.arange(-(n - 1), n)
    for (a, b), g in columns.items():
        col = np.zeros(M, dtype=complex)
        col[s % M] = g
        out[:, a, b] = np.fft.fft(col)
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
    n = zz.size
    s = np.arange(-(n - 1), n)
    a = np.abs(s)
    cols = {(0, 0): zz[a]}
    if xx is not None:
        cols[(1, 1)] = xx[a]
        cols[(1, 0)] = np.sign(s) * xz[a]
        cols[(0, 1)] = -np.sign(s) * xz[a]     # G_zx = G_xzᵀ
    return cols
