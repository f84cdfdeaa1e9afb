"""Finite-track assembly: Models 1–3 on a uniform mesh of ``n_elements`` × ``dx`` (m).

The finite solver (:mod:`rail_dyn.solvers.finite`, DESIGN §2.4) needs, per model:

- real stiffness ``K``, loss stiffness ``K_loss = Σ α_e K_e`` and consistent mass ``M`` (so that
  the dynamic stiffness is K + i·sign(ω)·K_loss − ω²M, the hysteretic K(1 + iα) per component);
- the rail DOFs that receive the axle loads (w, θ at every node: Hermite distribution) and
  whose vertical displacement is reported;
- the coupling to the soil: a matrix ``B`` (n_dof × n_c) whose columns pick the displacement of
  each coupling point (vertical and, for Models 2/3, longitudinal at every node), the node and
  direction of each coupling column, and an optional series flexibility (Model 2's ground springs,
  in series with the soil);
- for a Winkler bed: the matrix to add instead of a Green's function.

DOFs are numbered node by node (``d`` per node), so every matrix is banded with half-bandwidth
< 2d; ``to_banded`` gives LAPACK band storage for :func:`scipy.linalg.solve_banded`.
z points down (displacements and forces downward positive), x forward.

Node DOFs:
    Model 1: (w, θ) of the beam, and (w, θ, u) with the axial DOF (``EA`` set).
    Model 2: (w_r, θ_r, u_r, w_e, ψ_e, u_e): rail EB beam + bar, embankment Timoshenko + bar.
    Model 3: (w_r, θ_r, u_r, w_0, u_0, …, w_n, u_n): rail, then the embankment node rows from
    the top (row 0, under the sleepers) to the bottom (row n, on the soil).
Discrete springs (sleepers, ground springs) act at every node with their stiffness scaled by the
node's tributary length over their spacing (dx/spacing; half at the two end nodes) — with the
default dx = spacing = 0.67 m this is one sleeper per node, as in the seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from . import elements as el
from .models import EulerBernoulliTrack, Model2Track, Model3Track

__all__ = ["FiniteStructure", "assemble", "to_banded", "winkler_matrix"]


@dataclass(frozen=True, eq=False)
class FiniteStructure:
    """Assembled finite track (see module docstring). Matrices are scipy.sparse CSR, SI units.

    ``rail_w``/``rail_theta``: DOF index of the rail w/θ at each node (n_nodes,).
    ``B``: CSR (n_dof, n_c); ``coupling_node``, ``coupling_dir`` ('z' or 'x') per column.
    ``series_k``/``series_loss``: stiffness (N/m) and loss of a spring in series between each
    coupling point and the soil (None: direct contact).
    """

    n_nodes: int
    dx: float
    dofs_per_node: int
    K: sp.csr_matrix
    K_loss: sp.csr_matrix
    M: sp.csr_matrix
    rail_w: np.ndarray
    rail_theta: np.ndarray
    B: sp.csr_matrix
    coupling_node: np.ndarray
    coupling_dir: np.ndarray
    series_k: np.ndarray | None = None
    series_loss: float = 0.0

    @property
    def n_dof(self) -> int:
        return self.K.shape[0]

    @property
    def bandwidth(self) -> int:
        """Half-bandwidth of K + M + B Bᵀ (max |i − j| of a nonzero)."""
        pat = (abs(self.K) + abs(self.M) + abs(self.B @ self.B.T)).tocoo()
        return int(np.max(np.abs(pat.row - pat.col)))


class _Builder:
    def __init__(self, n_dof: int):
        self.n = n_dof
        self.rows: dict[str, list] = {"K": [], "L": [], "M": []}

    def add(self, which: str, dofs: ArrayLike, mat: ArrayLike) -> None:
        dofs = np.asarray(dofs)
        n = dofs.size   # row-major (i, j) pairs without meshgrid (called once per element)
        self.rows[which].append((np.repeat(dofs, n), np.tile(dofs, n),
                                 np.asarray(mat, dtype=float).ravel()))

    def add_kl(self, dofs: ArrayLike, K: ArrayLike, alpha: float) -> None:
        self.add("K", dofs, K)
        if alpha:
            self.add("L", dofs, alpha * np.asarray(K))

    def matrix(self, which: str) -> sp.csr_matrix:
        parts = self.rows[which]
        if not parts:
            return sp.csr_matrix((self.n, self.n))
        r = np.concatenate([p[0] for p in parts])
        c = np.concatenate([p[1] for p in parts])
        v = np.concatenate([p[2] for p in parts])
        return sp.coo_matrix((v, (r, c)), shape=(self.n, self.n)).tocsr()


def _tributary(n_nodes: int, dx: float) -> np.ndarray:
    t = np.full(n_nodes, dx)
    t[0] = t[-1] = 0.5 * dx
    return t


def _spring(b: _Builder, dofs: ArrayLike, coef: ArrayLike, k: float, alpha: float) -> None:
    a = np.asarray(coef, dtype=float)
    b.add_kl(dofs, k * np.outer(a, a), alpha)


def _add_sleepers(b: _Builder, tr: Model2Track | Model3Track, n_nodes: int, dx: float, d: int,
                  emb_wu: Callable[[int], tuple[int, int]]) -> None:
    """Sleeper springs (Models 2, 3) between the rail's (w, u) at each node and the embankment
    DOFs ``emb_wu(node) -> (w, u)``, scaled by tributary length over the sleeper spacing."""
    trib = _tributary(n_nodes, dx)
    for j in range(n_nodes):
        o = d * j
        s = trib[j] / tr.sleeper_spacing
        w, u = emb_wu(j)
        _spring(b, [o, w], [1.0, -1.0], tr.sleeper_kv * s, tr.sleeper_loss)
        _spring(b, [o + 2, u], [1.0, -1.0], tr.sleeper_kh * s, tr.sleeper_loss)


def assemble(track: EulerBernoulliTrack | Model2Track | Model3Track, n_elements: int,
             dx: float) -> FiniteStructure:
    """Assemble ``track`` (Model 1, 2 or 3) on ``n_elements`` elements of length ``dx`` (m)."""
    if isinstance(track, EulerBernoulliTrack):
        return _assemble_model1(track, n_elements, dx)
    if isinstance(track, Model2Track):
        return _assemble_model2(track, n_elements, dx)
    if isinstance(track, Model3Track):
        return _assemble_model3(track, n_elements, dx)
    raise TypeError(f"unknown track type {type(track).__name__}")


def _assemble_model1(tr: EulerBernoulliTrack, n_el: int, dx: float) -> FiniteStructure:
    """Model 1: Hermite beam (w, θ) per node, plus the axial bar (u) when ``tr.EA`` is set;
    coupled to the soil in w (and u) at every node."""
    n_nodes = n_el + 1
    axial = tr.EA is not None
    d = 3 if axial else 2
    b = _Builder(d * n_nodes)
    Ke, Me = el.euler_bernoulli_beam(tr.EI, tr.mass, dx)
    if axial:
        Kb, Mb = el.bar(tr.EA, tr.mass, dx)
    for e in range(n_el):
        o = d * e
        bend = [o, o + 1, o + d, o + d + 1]
        b.add_kl(bend, Ke, tr.loss)
        b.add("M", bend, Me)
        if axial:
            ax = [o + 2, o + d + 2]
            b.add_kl(ax, Kb, tr.loss)
            b.add("M", ax, Mb)
    rail_w = d * np.arange(n_nodes)
    if axial:
        rows = np.ravel(np.column_stack([rail_w, rail_w + 2]))
        nodes, dirs = np.repeat(np.arange(n_nodes), 2), np.tile(["z", "x"], n_nodes)
    else:
        rows, nodes, dirs = rail_w, np.arange(n_nodes), np.array(["z"] * n_nodes)
    B = sp.csr_matrix((np.ones(rows.size), (rows, np.arange(rows.size))),
                      shape=(b.n, rows.size))
    return FiniteStructure(n_nodes, dx, d, b.matrix("K"), b.matrix("L"), b.matrix("M"), rail_w,
                           rail_w + 1, B, nodes, dirs)


def _add_rail(b: _Builder, tr: Model2Track | Model3Track, n_el: int, dx: float, d: int) -> None:
    Ke, Me = el.euler_bernoulli_beam(tr.rail_EI, tr.rail_mass, dx)
    Kb, Mb = el.bar(tr.rail_E * tr.rail_A, tr.rail_mass, dx)
    for e in range(n_el):
        o = d * e
        bend = [o, o + 1, o + d, o + d + 1]
        ax = [o + 2, o + d + 2]
        b.add_kl(bend, Ke, tr.rail_loss)
        b.add("M", bend, Me)
        b.add_kl(ax, Kb, tr.rail_loss)
        b.add("M", ax, Mb)


def _assemble_model2(tr: Model2Track, n_el: int, dx: float) -> FiniteStructure:
    n_nodes = n_el + 1
    d = 6
    b = _Builder(d * n_nodes)
    _add_rail(b, tr, n_el, dx, d)
    Kt, Mt = el.timoshenko_beam(tr.emb_EI, tr.emb_ks * tr.emb_G * tr.emb_A, tr.emb_mass,
                                tr.emb_rotary_inertia, dx)
    Kb, Mb = el.bar(tr.emb_E * tr.emb_A, tr.emb_mass, dx)
    for e in range(n_el):
        o = d * e
        bend = [o + 3, o + 4, o + d + 3, o + d + 4]
        ax = [o + 5, o + d + 5]
        b.add_kl(bend, Kt, tr.emb_loss)
        b.add("M", bend, Mt)
        b.add_kl(ax, Kb, tr.emb_loss)
        b.add("M", ax, Mb)
    # springs between the beam axes (node to node, as the seed's beam model)
    _add_sleepers(b, tr, n_nodes, dx, d, lambda j: (d * j + 3, d * j + 5))
    trib = _tributary(n_nodes, dx)
    # coupling: the embankment's w_e (z) and u_e (x) at every node, through the ground springs
    rows = np.ravel([[d * j + 3, d * j + 5] for j in range(n_nodes)])
    B = sp.csr_matrix((np.ones(2 * n_nodes), (rows, np.arange(2 * n_nodes))),
                      shape=(b.n, 2 * n_nodes))
    g = trib / tr.spring_spacing
    series = np.ravel(np.column_stack([tr.spring_kv * g, tr.spring_kh * g]))
    return FiniteStructure(n_nodes, dx, d, b.matrix("K"), b.matrix("L"), b.matrix("M"),
                           d * np.arange(n_nodes), d * np.arange(n_nodes) + 1, B,
                           np.repeat(np.arange(n_nodes), 2), np.tile(["z", "x"], n_nodes),
                           series_k=series, series_loss=tr.spring_loss)


def _assemble_model3(tr: Model3Track, n_el: int, dx: float) -> FiniteStructure:
    n_nodes = n_el + 1
    nr = tr.n_layers + 1
    d = 3 + 2 * nr
    b = _Builder(d * n_nodes)
    _add_rail(b, tr, n_el, dx, d)
    z = tr.node_depths()
    t = tr.thickness(z)
    quads = []
    for j in range(tr.n_layers):
        Kq, Mq = el.plane_stress_quad([0.0, dx, dx, 0.0], [z[j], z[j], z[j + 1], z[j + 1]],
                                      [t[j], t[j], t[j + 1], t[j + 1]], tr.emb_E, tr.emb_nu,
                                      tr.emb_rho)
        quads.append((j, Kq, Mq))

    def wu(node: int, row: int) -> tuple[int, int]:
        o = d * node + 3 + 2 * row
        return o, o + 1

    for e in range(n_el):
        for j, Kq, Mq in quads:
            corners = [(e, j), (e + 1, j), (e + 1, j + 1), (e, j + 1)]
            dofs = []
            for node, row in corners:
                w, u = wu(node, row)
                dofs += [u, w]          # quad DOF order (u, w) per node
            b.add_kl(dofs, Kq, tr.emb_loss)
            b.add("M", dofs, Mq)
    _add_sleepers(b, tr, n_nodes, dx, d, lambda j: wu(j, 0))
    rows = []
    for j in range(n_nodes):
        rows += list(wu(j, nr - 1))
    B = sp.csr_matrix((np.ones(2 * n_nodes), (rows, np.arange(2 * n_nodes))),
                      shape=(b.n, 2 * n_nodes))
    return FiniteStructure(n_nodes, dx, d, b.matrix("K"), b.matrix("L"), b.matrix("M"),
                           d * np.arange(n_nodes), d * np.arange(n_nodes) + 1, B,
                           np.repeat(np.arange(n_nodes), 2), np.tile(["z", "x"], n_nodes))


def winkler_matrix(structure: FiniteStructure, k: float,
                   track: EulerBernoulliTrack | Model2Track | Model3Track) -> sp.csr_matrix:
    """Stiffness of a Winkler bed k (N/m² per metre of track) on the finite structure.

    Model 1: the consistent matrix k∫NᵀN dx over the Hermite shape functions (= the beam's
    consistent mass matrix with m → k); with the axial DOF also k·(tributary length) on u.
    Models 2/3: at each coupling point a spring of k times the tributary length, vertically and
    longitudinally (a Winkler bed has no longitudinal stiffness of its own, but the track must be
    held), in series with Model 2's ground springs.
    """
    n = structure.n_dof
    if isinstance(track, EulerBernoulliTrack):
        d = structure.dofs_per_node
        _, Mk = el.euler_bernoulli_beam(1.0, k, structure.dx)
        b = _Builder(n)
        for e in range(structure.n_nodes - 1):
            b.add("M", [d * e, d * e + 1, d * e + d, d * e + d + 1], Mk)
        bed = b.matrix("M")
        if d == 2:
            return bed
        # the axial DOF: k times the tributary length, as Models 2/3 (held longitudinally)
        trib = _tributary(structure.n_nodes, structure.dx)
        ax = d * np.arange(structure.n_nodes) + 2
        return (bed + sp.csr_matrix((k * trib, (ax, ax)), shape=(n, n))).tocsr()
    trib = _tributary(structure.n_nodes, structure.dx)
    kc = k * trib[structure.coupling_node]
    if structure.series_k is not None:
        kc = 1.0 / (1.0 / kc + 1.0 / structure.series_k)
    Bc = structure.B.tocsc()
    return (Bc @ sp.diags(kc) @ Bc.T).tocsr()


def to_banded(A: sp.spmatrix, bw: int) -> np.ndarray:
    """LAPACK band storage ab[bw + i − j, j] = A[i, j] (for solve_banded((bw, bw), ab, ...))."""
    coo = A.tocoo()
    ab = np.zeros((2 * bw + 1, A.shape[1]), dtype=np.result_type(A.dtype, float))
    np.add.at(ab, (bw + coo.row - coo.col, coo.col), coo.data)
    return ab
