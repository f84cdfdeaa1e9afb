"""Element matrices of the track models: small pure functions of floats → numpy arrays.

All matrices are real (elastic); the hysteretic loss K(1 + iα·sign ω) is applied at assembly.
Units: lengths m, E/G Pa, areas m², EI N·m², densities kg/m³ (mass per length kg/m), springs N/m.

- :func:`euler_bernoulli_beam` — Hermite cubic beam, DOFs (w₁, θ₁, w₂, θ₂), θ = dw/dx;
  K = EI/L³[...], consistent M = mL/420[...] (Przemieniecki 1968, §5 and §11).
- :func:`timoshenko_beam` — 2-node beam with interdependent interpolation (IIE; Reddy 1997,
  Friedman & Kosmatka 1993): exact static stiffness, free of shear locking,
  Φ = 12EI/(k_s G A L²); DOFs (w₁, ψ₁, w₂, ψ₂).
- :func:`bar` — 2-node axial bar (EA/L, consistent mass ρAL/6·[[2,1],[1,2]]).
- :func:`spring` — k·[[1, −1], [−1, 1]].
- :func:`plane_stress_quad` — 4-node plane-stress quadrilateral in the (x, z) plane with
  a thickness interpolated from its nodal values (linear in z for the embankment), 2×2 Gauss,
  with Wilson's condensed incompatible bending modes (Q6: no shear locking);
  DOFs (u₁, w₁, …, u₄, w₄).
- :func:`plane_stress_layer_kx` — the same continuum discretised in depth only: 2-node line
  element in z for fields ∝ exp(i k_x x) (semi-analytical FEM), DOFs (w₁, u₁, w₂, u₂).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["euler_bernoulli_beam", "timoshenko_beam", "timoshenko_shape_functions", "bar",
           "spring", "plane_stress_matrix", "plane_stress_quad", "plane_stress_layer_kx",
           "plane_stress_layer_coefficients",
           "hermite_shape_functions"]


def hermite_shape_functions(xi: ArrayLike, length: float) -> np.ndarray:
    """Cubic Hermite shape functions at ξ = x/L ∈ [0, 1], shape (..., 4): (N_w1, N_θ1, N_w2, N_θ2).

    A point force P at ξ on a beam element is consistently distributed to nodal forces and
    moments P·N(ξ) (the seed's load distribution, DESIGN §2.4).
    """
    xi = np.asarray(xi, dtype=float)
    L = float(length)
    return np.stack([1 - 3 * xi**2 + 2 * xi**3,
                     L * (xi - 2 * xi**2 + xi**3),
                     3 * xi**2 - 2 * xi**3,
                     L * (-xi**2 + xi**3)], axis=-1)


def euler_bernoulli_beam(EI: float, mass: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and consistent mass (4×4) of a Hermite Euler–Bernoulli beam element.

    EI N·m², mass kg/m, length m; DOFs (w₁, θ₁, w₂, θ₂) with θ = dw/dx.
    """
    L = float(length)
    K = EI / L**3 * np.array([[12, 6 * L, -12, 6 * L],
                              [6 * L, 4 * L**2, -6 * L, 2 * L**2],
                              [-12, -6 * L, 12, -6 * L],
                              [6 * L, 2 * L**2, -6 * L, 4 * L**2]], dtype=float)
    M = mass * L / 420.0 * np.array([[156, 22 * L, 54, -13 * L],
                                     [22 * L, 4 * L**2, 13 * L, -3 * L**2],
                                     [54, 13 * L, 156, -22 * L],
                                     [-13 * L, -3 * L**2, -22 * L, 4 * L**2]], dtype=float)
    return K, M


def timoshenko_shape_functions(xi: ArrayLike, length: float,
                               phi: float) -> tuple[np.ndarray, np.ndarray]:
    """Interdependent interpolation of a 2-node Timoshenko beam at ξ = x/L.

    Returns (N_w, N_ψ), each shape (..., 4) on DOFs (w₁, ψ₁, w₂, ψ₂); Φ = 12EI/(k_s G A L²).
    They solve the homogeneous static Timoshenko equations exactly (hence no shear locking).
    """
    xi = np.asarray(xi, dtype=float)
    L = float(length)
    c = 1.0 / (1.0 + phi)
    Nw = c * np.stack([2 * xi**3 - 3 * xi**2 - phi * xi + 1 + phi,
                       L * (xi**3 - (2 + phi / 2) * xi**2 + (1 + phi / 2) * xi),
                       -2 * xi**3 + 3 * xi**2 + phi * xi,
                       L * (xi**3 - (1 - phi / 2) * xi**2 - (phi / 2) * xi)], axis=-1)
    Np = c * np.stack([6 / L * (xi**2 - xi),
                       3 * xi**2 - (4 + phi) * xi + 1 + phi,
                       -6 / L * (xi**2 - xi),
                       3 * xi**2 - (2 - phi) * xi], axis=-1)
    return Nw, Np


def timoshenko_beam(EI: float, GAs: float, mass: float, rotary_inertia: float,
                    length: float) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and consistent mass (4×4) of a 2-node Timoshenko beam (IIE).

    EI N·m²; GAs = k_s·G·A (N) the shear stiffness; mass ρA kg/m; rotary_inertia ρI kg·m;
    length m. DOFs (w₁, ψ₁, w₂, ψ₂), ψ the cross-section rotation (→ dw/dx for GAs → ∞).

    K = EI/((1+Φ)L³)·[[12, 6L, −12, 6L], [6L, (4+Φ)L², −6L, (2−Φ)L²], …] (exact static
    stiffness); M = ∫(ρA N_wᵀN_w + ρI N_ψᵀN_ψ) dx with the same interdependent shape functions
    (5-point Gauss, exact for these degree-6 integrands).
    """
    L = float(length)
    phi = 12.0 * EI / (GAs * L**2)
    K = EI / ((1 + phi) * L**3) * np.array(
        [[12, 6 * L, -12, 6 * L],
         [6 * L, (4 + phi) * L**2, -6 * L, (2 - phi) * L**2],
         [-12, -6 * L, 12, -6 * L],
         [6 * L, (2 - phi) * L**2, -6 * L, (4 + phi) * L**2]], dtype=float)
    g, wts = np.polynomial.legendre.leggauss(5)
    xi = 0.5 * (g + 1.0)
    wts = 0.5 * wts * L
    Nw, Np = timoshenko_shape_functions(xi, L, phi)
    M = (mass * np.einsum("q,qi,qj->ij", wts, Nw, Nw)
         + rotary_inertia * np.einsum("q,qi,qj->ij", wts, Np, Np))
    return K, M


def bar(EA: float, mass: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Axial bar (2×2): K = EA/L·[[1, −1], [−1, 1]], consistent M = ρA L/6·[[2, 1], [1, 2]]."""
    L = float(length)
    K = EA / L * np.array([[1.0, -1.0], [-1.0, 1.0]])
    M = mass * L / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
    return K, M


def spring(k: float) -> np.ndarray:
    """Two-node spring (N/m): k·[[1, −1], [−1, 1]]."""
    return float(k) * np.array([[1.0, -1.0], [-1.0, 1.0]])


def plane_stress_matrix(E: float, nu: float) -> np.ndarray:
    """Plane-stress elasticity D (Pa) on (ε_x, ε_z, γ_xz): E/(1−ν²)[[1, ν, 0], [ν, 1, 0],
    [0, 0, (1−ν)/2]]."""
    return E / (1.0 - nu**2) * np.array([[1.0, nu, 0.0], [nu, 1.0, 0.0],
                                         [0.0, 0.0, 0.5 * (1.0 - nu)]])


_Q4_XI = np.array([-1.0, 1.0, 1.0, -1.0])
_Q4_ETA = np.array([-1.0, -1.0, 1.0, 1.0])


def plane_stress_quad(x: np.ndarray, z: np.ndarray, thickness: np.ndarray | float, E: float,
                      nu: float, rho: float, *, n_gauss: int = 2,
                      incompatible_modes: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and consistent mass (8×8) of a 4-node plane-stress quadrilateral.

    ``x``, ``z``: nodal coordinates (m), counter-clockwise in the (x, z) plane; ``thickness``:
    nodal thicknesses (m, bilinearly interpolated — linear in z for the embankment); E Pa,
    ν, ρ kg/m³. DOFs (u₁, w₁, u₂, w₂, …) with u along x and w along z.
    K = ∫ Bᵀ D B t dA, M = ∫ ρ t NᵀN dA, n_gauss × n_gauss Gauss points (2: exact for
    rectangles with linear thickness).

    ``incompatible_modes`` (default True): Wilson's incompatible bending modes 1 − ξ², 1 − η² for
    u and w (Q6; Wilson, Taylor, Doherty & Ghaboussi 1973), statically condensed, so that the
    element bends without shear locking: the bilinear element (False) cannot represent the
    curvature of a bent beam and carries it by spurious shear, so a slender cantilever meshed
    with two elements through its depth comes out far too stiff. The modes' strain matrix is
    evaluated with the centre Jacobian (Taylor, Beresford & Wilson 1976) and made orthogonal to
    constant stress, ∫ B_i t dA = 0 (its thickness-weighted mean removed), so the element passes
    the patch test for any shape and thickness variation. The mass uses the compatible
    (bilinear) shape functions only, as is usual for condensed internal modes.
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    t = np.asarray(thickness, dtype=float) * np.ones(4)
    D = plane_stress_matrix(E, nu)
    g, wg = np.polynomial.legendre.leggauss(n_gauss)
    xz = np.column_stack([x, z])
    J0 = 0.25 * np.array([_Q4_XI, _Q4_ETA]) @ xz          # Jacobian at the centre
    K = np.zeros((8, 8))
    M = np.zeros((8, 8))
    Bs, Bis, wqs = [], [], []
    for a, wa in zip(g, wg, strict=True):
        for b, wb in zip(g, wg, strict=True):
            N = 0.25 * (1 + _Q4_XI * a) * (1 + _Q4_ETA * b)
            dN = 0.25 * np.array([_Q4_XI * (1 + _Q4_ETA * b), _Q4_ETA * (1 + _Q4_XI * a)])
            J = dN @ xz
            detJ = np.linalg.det(J)
            if detJ <= 0:
                raise ValueError("quadrilateral nodes must be counter-clockwise and non-degenerate")
            dNx = np.linalg.solve(J, dN)  # rows: dN/dx, dN/dz
            B = np.zeros((3, 8))
            B[0, 0::2] = dNx[0]
            B[1, 1::2] = dNx[1]
            B[2, 0::2] = dNx[1]
            B[2, 1::2] = dNx[0]
            tq = N @ t
            wq = wa * wb * detJ * tq
            K += wq * B.T @ D @ B
            Nm = np.zeros((2, 8))
            Nm[0, 0::2] = N
            Nm[1, 1::2] = N
            M += rho * wq * Nm.T @ Nm
            # incompatible modes P = (1 − ξ², 1 − η²): dP/dξ = (−2ξ, 0), dP/dη = (0, −2η)
            dP = np.linalg.solve(J0, np.array([[-2 * a, 0.0], [0.0, -2 * b]]))
            dP *= np.linalg.det(J0) / detJ
            Bi = np.zeros((3, 4))      # internal DOFs (u_a, u_b, w_a, w_b)
            Bi[0, 0:2] = dP[0]
            Bi[1, 2:4] = dP[1]
            Bi[2, 0:2] = dP[1]
            Bi[2, 2:4] = dP[0]
            Bs.append(B)
            Bis.append(Bi)
            wqs.append(wq)
    if not incompatible_modes:
        return K, M
    wqs = np.array(wqs)
    Bis = np.array(Bis)
    Bis -= np.einsum("q,qij->ij", wqs, Bis) / wqs.sum()        # ∫ B_i t dA = 0
    Kci = np.einsum("q,qki,kl,qlj->ij", wqs, np.array(Bs), D, Bis)
    Kii = np.einsum("q,qki,kl,qlj->ij", wqs, Bis, D, Bis)
    return K - Kci @ np.linalg.solve(Kii, Kci.T), M


def plane_stress_layer_kx(kx: ArrayLike, h: float, t_top: float, t_bottom: float, E: float,
                          nu: float,
                          rho: float) -> tuple[np.ndarray, np.ndarray]:
    """Depth element of the plane-stress continuum for fields ∝ exp(i k_x x) (semi-analytical).

    A 2-node linear element over a layer of height ``h`` (m), nodes at its top (1) and bottom
    (2), thickness varying linearly from ``t_top`` to ``t_bottom`` (m). DOFs (w₁, u₁, w₂, u₂),
    w along z (down), u along x. Strains ε_x = i k_x u, ε_z = ∂w/∂z, γ = ∂u/∂z + i k_x w, so
    B = B₀ + i k_x B₁ and K(k_x) = ∫ Bᴴ D B t dz = A₀ + k_x² A₂ + i k_x A₁ (Hermitian),
    M = ∫ ρ t NᵀN dz (:func:`plane_stress_layer_coefficients`). Returns K (..., 4, 4) complex
    and M (4, 4).
    """
    kx = np.asarray(kx, dtype=float)
    A0, A1, A2, M = plane_stress_layer_coefficients(h, t_top, t_bottom, E, nu, rho)
    K = A0 + (kx**2)[..., None, None] * A2 + 1j * kx[..., None, None] * A1
    return K, M


def plane_stress_layer_coefficients(h: float, t_top: float, t_bottom: float, E: float,
                                    nu: float, rho: float
                                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The real 4×4 matrices (A₀, A₁, A₂, M) of :func:`plane_stress_layer_kx`'s element,
    K(k_x) = A₀ + i k_x A₁ + k_x² A₂ (N/m per metre: A₁ antisymmetric, so K is Hermitian) and
    M (kg/m per metre). 3-point Gauss (exact for the linear N and thickness)."""
    D = plane_stress_matrix(E, nu)
    g, wg = np.polynomial.legendre.leggauss(3)
    s = 0.5 * (g + 1.0)
    A0 = np.zeros((4, 4))
    A1 = np.zeros((4, 4))
    A2 = np.zeros((4, 4))
    M = np.zeros((4, 4))
    for si, wi in zip(s, wg, strict=True):
        N = np.array([1.0 - si, si])
        dN = np.array([-1.0, 1.0]) / h
        t = t_top + (t_bottom - t_top) * si
        w = 0.5 * wi * h * t
        B0 = np.zeros((3, 4))
        B1 = np.zeros((3, 4))
        B0[1, 0::2] = dN          # eps_z from w
        B0[2, 1::2] = dN          # gamma from u'
        B1[0, 1::2] = N           # eps_x = i k u
        B1[2, 0::2] = N           # gamma from i k w
        A0 += w * B0.T @ D @ B0
        A2 += w * B1.T @ D @ B1
        A1 += w * (B0.T @ D @ B1 - B1.T @ D @ B0)
        Nm = np.zeros((2, 4))
        Nm[0, 0::2] = N
        Nm[1, 1::2] = N
        M += rho * w * Nm.T @ Nm
    return A0, A1, A2, M
