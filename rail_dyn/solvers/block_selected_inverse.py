"""Selected inverse of a block-tridiagonal matrix (recursive Green's functions), batched.

The finite track's dynamic stiffness A(ω) is block tridiagonal when its DOFs are numbered node
by node (d per node; elements couple neighbouring nodes only). The soil coupling needs
X = A⁻¹ restricted to a few DOFs per node (the coupling and rail DOFs, ``sel``) between *all*
pairs of nodes — a dense (N·s × N·s) matrix. Block Gaussian elimination from the left gives the
left-connected blocks g_i = (D_i − U_{i−1}ᵀ g_{i−1} U_{i−1})⁻¹ and the transfer matrices
T_i = −g_i U_i, and then (A symmetric, U_i the block (i, i+1)):

    G_ii = g_i + T_i G_{i+1,i+1} T_iᵀ,    G_ij = T_i G_{i+1,j}  (j > i),    G_ji = G_ijᵀ

(e.g. Petersen et al., J. Comput. Phys. 2008). Cost O(N² d² s) instead of the N·s banded solves
of O(N·d) each; every operation is batched over a block of frequencies so the Python loop over
the nodes is paid once per block.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["node_blocks", "selected_inverse"]


def node_blocks(A: sp.spmatrix, d: int) -> tuple[np.ndarray, np.ndarray]:
    """Diagonal blocks D (N, d, d) and upper blocks U (N−1, d, d) of a block-tridiagonal matrix."""
    coo = A.tocoo()
    n = A.shape[0] // d
    ni, nj = coo.row // d, coo.col // d
    li, lj = coo.row % d, coo.col % d
    if np.any(np.abs(ni - nj) > 1):
        raise ValueError("matrix is not block tridiagonal with the given block size")
    D = np.zeros((n, d, d), dtype=coo.data.dtype)
    U = np.zeros((max(n - 1, 0), d, d), dtype=coo.data.dtype)
    on = ni == nj
    np.add.at(D, (ni[on], li[on], lj[on]), coo.data[on])
    up = nj == ni + 1
    np.add.at(U, (ni[up], li[up], lj[up]), coo.data[up])
    return D, U


def selected_inverse(D: np.ndarray, U: np.ndarray, sel: np.ndarray) -> np.ndarray:
    """X[b] = A_b⁻¹ on the DOFs (node i, local sel[k]) ordered node-major, for a batch b.

    D (nb, N, d, d), U (nb, N−1, d, d) complex (A symmetric: lower blocks are Uᵀ).
    Returns X (nb, N·s, N·s) with s = len(sel), symmetric.
    """
    nb, N, d, _ = D.shape
    s = len(sel)
    g = np.empty_like(D)
    T = np.empty_like(U)
    g[:, 0] = np.linalg.inv(D[:, 0])
    for i in range(1, N):
        Ui = U[:, i - 1]
        T[:, i - 1] = -g[:, i - 1] @ Ui
        g[:, i] = np.linalg.inv(D[:, i] + np.swapaxes(Ui, 1, 2) @ T[:, i - 1])
    X = np.zeros((nb, N * s, N * s), dtype=D.dtype)
    Z = np.zeros((nb, d, N * s), dtype=D.dtype)
    Gd = g[:, N - 1]
    Z[:, :, (N - 1) * s:] = Gd[:, :, sel]
    X[:, (N - 1) * s:, (N - 1) * s:] = Gd[:, sel][:, :, sel]
    for i in range(N - 2, -1, -1):
        Ti = T[:, i]
        Gd = g[:, i] + Ti @ Gd @ np.swapaxes(Ti, 1, 2)
        lo = (i + 1) * s
        Z[:, :, lo:] = Ti @ Z[:, :, lo:]
        Z[:, :, i * s:lo] = Gd[:, :, sel]
        row = Z[:, sel, i * s:]
        X[:, i * s:lo, i * s:] = row
        X[:, lo:, i * s:lo] = np.swapaxes(row[:, :, s:], 1, 2)   # G_ji = G_ijᵀ
    return X
