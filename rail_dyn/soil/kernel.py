"""Surface flexibilities and displacements at depth of a layered viscoelastic half-space: the
stiffness-matrix method, compiled (numba).

Kausel & Roësset (1981), "Stiffness matrices for layered soils", BSSA 71(6). Each layer gets its
exact dynamic stiffness matrix (P-SV: 4×4, SH: 2×2) relating the displacements at its top and
bottom interfaces to the external forces there; the half-space gets a 2×2 (P-SV) / 1×1 (SH)
element. Assembly is done by static condensation from the bottom up (a Schur complement per
interface), which is the same as solving the assembled banded system for a surface load but needs
only explicit 2×2 algebra per (k, ω) point. It is compiled with numba as one point function
(:func:`_point`: surface flexibilities, the condensed stiffness with its pivots, or the fields at
depth, by ``mode``) and, for the two surface modes, the same algebra over blocks of
:data:`BLOCK` points (:func:`_block`: each stage one loop over the block's points, which LLVM
vectorises — SIMD across points, with branch-free exp/cos/sin/sqrt; ×4 per core against the
point function), called from one driver (:func:`_run`, ``parallel=True``: contiguous chunks of
points shared among numba's threads; one chunk, on the calling thread, for small calls or where
the caller is already parallel, :func:`use_one_kernel_thread`). ``cache=True``: the machine
code of its single signature is written next to this file on the first call (the one-time JIT)
and loaded by every later process (~0.5 s). The plain-NumPy version this replaced is kept in
``tests/soil/reference_kernel.py`` as the reference.

Conventions
-----------
* Time dependence ``exp(+iωt)``; z points **down** into the soil; the flexibilities relate the
  surface displacement to the surface traction *in the same direction* (downward/downward for zz).
* Wave basis normalised at the interface a wave leaves, e.g. ``exp(−ν(z − z_top))`` for a
  down-going and ``exp(−ν(z_bot − z))`` for an up-going wave, with ``Re ν ≥ 0``. Every
  exponential therefore has modulus ≤ 1: no overflow and no loss of precision at large ω·h
  (unlike the Thomson–Haskell propagator product).
* Radiation condition: ``ν = sqrt(k² − ω²/c²)`` on the principal branch for Re ω ≥ 0 (outgoing /
  decaying with ``exp(+iωt)``); Re ω < 0 is evaluated as ``conj(F(k, −conj ω))``, which is exact
  because the complex moduli are conjugate-symmetric.
* Complex frequencies ω = ω_r − iε (ε ≥ 0, the exponential window e^{−εt} of Kausel & Roësset):
  the hysteretic loss term takes its sign from Re ω, the viscous term η·ω/(2π·100 Hz) and the
  wave basis use the complex ω (the analytic continuation of the real-frequency result).
* Output (per radial wavenumber k ≥ 0 and ω): ``zz`` vertical, ``rr`` radial (in-plane
  horizontal), ``tt`` transverse (SH) flexibility and ``rz`` the P-SV coupling, all in m³/N
  (2-D wavenumber domain). In the Cartesian convention of the project (fields
  ∝ ``exp(+i(ωt + k x))`` with the wave vector along x):
  ``û_x = rr·q̂_x + i·rz·q̂_z`` and ``û_z = −i·rz·q̂_x + zz·q̂_z``. The P-SV flexibility matrix in the
  variables (i·u_x, u_z) is real-symmetric for an elastic soil; reciprocity is ``rz = zr``.
* Static limit: at ω = 0 the P and S solutions of the wave basis coincide (the matrix degenerates).
  Below |ω| < 1e-3·k·max(c_S) the kinematics are evaluated at |ω| = 1e-3·k·max(c_S) (with the
  phase of ω) and the moduli at the true ω: the flexibility is analytic in ω² there, so this
  changes it by O(1e-6) relative, while the conditioning loss is ~1e6·eps ≈ 1e-10. At
  k = ω = 0 the flexibility is infinite and returned as ``inf``.

Savings kept from the NumPy kernel: a layer's bottom blocks come from its top blocks by
reciprocity (K_bt = K_tbᵀ) and mirror symmetry (K_bb = R K_tt R, R = diag(1, −1)); SH is the
closed-form 2×2 layer matrix. ``fastmath`` is off: the kernel is checked against the reference
to 1e-10 relative, the ``+ 0j`` that fixes the radiating branch of an undamped wave relies on
IEEE signed zeros, which fast-math may drop, and without it the vector and scalar iterations of
a block loop round identically (a point's value does not depend on its place in a block).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import get_num_threads, njit, prange, set_num_threads
from numpy.typing import ArrayLike

from ..counters import Counter
from .layers import VISCOUS_REFERENCE_HZ, Layer, SoilProfile

STATIC_RATIO = 1e-3
PARALLEL_MIN_POINTS = 16384
"""Fewer points than this run as one chunk on the calling thread (≈ 5–15 ms of arithmetic). A
parallel region costs ~20–50 µs on an idle machine but milliseconds on a loaded one, where it
waits for a descheduled thread: the slowness-grid refinement's many small calls (~1–5k points)
took 18 ms each with two threads at load 6–10, twice the time of the coarse table itself."""

_JIT = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")
_INLINE = dict(_JIT, inline="always")
"""The small algebra is inlined in numba's IR: LLVM did not inline these calls (tuple returns
through pointers), and a call inside a loop over points stops its vectorisation."""
_OMEGA_VISCOUS = 2 * math.pi * VISCOUS_REFERENCE_HZ
_NO_DEPTHS = np.empty(0)
_ARRAY_FLAGS = ("C_CONTIGUOUS", "ALIGNED", "WRITEABLE")


@dataclass(frozen=True)
class SurfaceFlexibility:
    """Surface flexibilities (m³/N) on the input (k, ω) points; see the module docstring."""

    zz: np.ndarray
    rr: np.ndarray
    rz: np.ndarray
    tt: np.ndarray


KERNEL_COUNTER = Counter("kernel points")
"""Kernel evaluations: ``value`` = (k, ω) points evaluated, ``calls`` = kernel calls."""


# --------------------------------------------------------------------------- compiled algebra
# 2×2 matrices are 4-tuples (a, b, c, d) = [[a, b], [c, d]] of complex scalars.
@njit(**_INLINE)
def _recip(z: complex) -> complex:
    """1/z by one real division (numba's complex division guards against overflow with
    branches; the moduli here are far from the float range, |z|² ≪ 1e300)."""
    return np.conj(z) * (1.0 / (z.real * z.real + z.imag * z.imag))


@njit(**_INLINE)
def _inv2(a: complex, b: complex, c: complex, d: complex) -> tuple:
    r = _recip(a * d - b * c)
    return d * r, -b * r, -c * r, a * r


@njit(**_INLINE)
def _mul(X: tuple, Y: tuple) -> tuple:
    a, b, c, d = X
    e, f, g, h = Y
    return (a * e + b * g, a * f + b * h, c * e + d * g, c * f + d * h)


@njit(**_INLINE)
def _add(X: tuple, Y: tuple) -> tuple:
    return (X[0] + Y[0], X[1] + Y[1], X[2] + Y[2], X[3] + Y[3])


@njit(**_INLINE)
def _neg(X: tuple) -> tuple:
    return (-X[0], -X[1], -X[2], -X[3])


@njit(**_INLINE)
def _coldiag(X: tuple, e1: complex, e2: complex) -> tuple:
    """X · diag(e1, e2)."""
    return (X[0] * e1, X[1] * e2, X[2] * e1, X[3] * e2)


@njit(**_JIT)
def _matvec(X: tuple, u0: complex, u1: complex) -> tuple:
    return X[0] * u0 + X[1] * u1, X[2] * u0 + X[3] * u1


@njit(**_JIT)
def _moduli(mu0: float, nu: float, eta: float, viscous: bool, w: complex) -> tuple:
    """(μ(ω), λ(ω)) of DESIGN §2.1 at complex ω (hysteretic sign from Re ω)."""
    sgn = 0.0
    if w.real > 0:
        sgn = 1.0
    elif w.real < 0:
        sgn = -1.0
    loss = eta * sgn + 0j
    if viscous:
        loss = eta * (sgn + w / _OMEGA_VISCOUS)
    mu = mu0 * (1 + 1j * loss)
    return mu, 2 * mu * nu / (1 - 2 * nu)


@njit(**_JIT)
def _wavenumbers(k2: float, w2: complex, rho: float, mu: complex, lam: complex) -> tuple:
    """(ν_p, ν_s, k_s²): vertical wavenumbers sqrt(k² − k_c²) on the radiating branch."""
    rw2 = rho * w2
    ks2 = rw2 * _recip(mu)
    kp2 = rw2 * _recip(lam + 2 * mu)
    # principal branch: Re ν ≥ 0; "+ 0j" turns a −0.0 imaginary part into +0.0 so that an
    # undamped propagating wave gets ν = +i·|k_z| (outgoing with exp(+iωt)), not −i·|k_z|
    return np.sqrt(k2 - kp2 + 0j), np.sqrt(k2 - ks2 + 0j), ks2


@njit(**_JIT)
def _basis(k: float, nup: complex, nus: complex) -> tuple:
    """A (down-going) and B (up-going) displacement columns in (i·u_x, u_z) per unit amplitude."""
    A = (k + 0j, nus, -nup, -k + 0j)
    B = (k + 0j, -nus, nup, -k + 0j)
    return A, B


@njit(**_JIT)
def _psv_layer(k: float, nup: complex, nus: complex, mu: complex, ks2: complex,
               h: float) -> tuple:
    """Exact P-SV stiffness blocks (K_tt, K_tb) of a layer and the pieces that recover its wave
    amplitudes (Kausel & Roësset 1981): U_top = A·a + B·E·b, U_bot = A·E·a + B·b."""
    return _psv_layer_e(k, nup, nus, mu, ks2, np.exp(-nup * h), np.exp(-nus * h))


@njit(**_INLINE)
def _psv_layer_e(k: float, nup: complex, nus: complex, mu: complex, ks2: complex,
                 Ep: complex, Es: complex) -> tuple:
    """:func:`_psv_layer` with the layer's exponentials E_p = exp(−ν_p h), E_s = exp(−ν_s h)
    given (the blocked driver evaluates them for a block of points in one vector loop)."""
    beta = mu * (2 * k * k - ks2)
    sp = 2 * mu * k * nup
    ss = 2 * mu * k * nus
    A, B = _basis(k, nup, nus)
    Ainv = _inv2(A[0], A[1], A[2], A[3])
    BE = _coldiag(B, Ep, Es)
    G = _mul(_coldiag(A, Ep, Es), Ainv)                # A·E·A⁻¹
    C = _add(B, _neg(_mul(G, BE)))                     # B − A E A⁻¹ B E
    Cinv = _inv2(C[0], C[1], C[2], C[3])
    # Forces on the top from down-going (S_a) and up-going (S_b·E) waves. With the amplitudes
    # for unit top displacements b_t = −C⁻¹G, a_t = A⁻¹(I − B E b_t) and for unit bottom
    # displacements b_b = C⁻¹, a_b = −A⁻¹ B E C⁻¹ (block elimination), the blocks reduce to
    # K_tb = M·C⁻¹ and K_tt = S_a A⁻¹ − K_tb·G with M = S_b E − S_a A⁻¹ B E: 6 products, not 11.
    SaAinv = _mul((sp, beta, -beta, -ss), Ainv)
    M = _add(_coldiag((-sp, beta, -beta, ss), Ep, Es), _neg(_mul(SaAinv, BE)))
    Ktb = _mul(M, Cinv)
    Ktt = _add(SaAinv, _neg(_mul(Ktb, G)))
    return Ktt, Ktb, Ainv, BE, G, Cinv, Es


@njit(**_INLINE)
def _psv_halfspace(k: float, nup: complex, nus: complex, mu: complex, ks2: complex) -> tuple:
    """2×2 P-SV stiffness of the half-space (down-going waves only)."""
    beta = mu * (2 * k * k - ks2)
    # D = [[k, nus], [-nup, -k]];  S = [[2μkν_p, β], [−β, −2μkν_s]]
    d11, d12, d21, d22 = _inv2(k + 0j, nus, -nup, -k + 0j)
    s11, s12, s21, s22 = 2 * mu * k * nup, beta, -beta, -2 * mu * k * nus
    return (s11 * d11 + s12 * d21, s11 * d12 + s12 * d22,
            s21 * d11 + s22 * d21, s21 * d12 + s22 * d22)


@njit(**_JIT)
def _kinematic(k: float, w: complex, cs_max: float) -> complex:
    floor = STATIC_RATIO * k * cs_max
    aw = abs(w)
    if aw >= floor:
        return w
    if aw > 0:
        return floor * (w / aw)
    return floor + 0j


FLEXIBILITY, STIFFNESS, DEPTH = 0, 1, 2
"""What :func:`_point` writes per (k, ω) point: the surface flexibilities (zz, rr, rz, tt), the
condensed P-SV surface stiffness and its pivot product, or the fields at the depths ``z``."""


@njit(**_JIT)
def _point(mode: int, k: float, w: complex, z: np.ndarray, top: np.ndarray, h: np.ndarray,
           mu0: np.ndarray, nu: np.ndarray, rho: np.ndarray, eta: np.ndarray, viscous: bool,
           cs_max: float, T: np.ndarray, out: np.ndarray, i: int) -> None:
    """Every kernel output at one (k, ω) point, written to ``out[:, i, :]`` (see the ``mode``
    constants): bottom-up condensation (Schur complement per interface), then either the
    surface flexibility (with the SH recursion), the stiffness with Π det(pivot blocks)/(μk)²,
    or the recovery of each layer's wave amplitudes and the fields at depth. ``T`` (n_layers, 4)
    is scratch for the condensed layer maps U_bot = T·U_top."""
    n = h.size
    k2 = k * k
    wk = _kinematic(k, w, cs_max)
    w2 = wk * wk
    mu, lam = _moduli(mu0[n - 1], nu[n - 1], eta[n - 1], viscous, w)
    nup, nus, ks2 = _wavenumbers(k2, w2, rho[n - 1], mu, lam)
    K = _psv_halfspace(k, nup, nus, mu, ks2)
    Ksh = mu * nus
    piv = 1.0 + 0j
    for j in range(n - 2, -1, -1):
        mu, lam = _moduli(mu0[j], nu[j], eta[j], viscous, w)
        nup, nus, ks2 = _wavenumbers(k2, w2, rho[j], mu, lam)
        Ktt, Ktb, _, _, _, _, Es = _psv_layer(k, nup, nus, mu, ks2, h[j])
        # reciprocity and mirror symmetry give the bottom blocks for free
        Kbt = (Ktb[0], Ktb[2], Ktb[1], Ktb[3])
        Kbb = (Ktt[0], -Ktt[1], -Ktt[2], Ktt[3])
        P = _add(Kbb, K)
        if mode == STIFFNESS:
            piv = piv * (P[0] * P[3] - P[1] * P[2]) / (mu0[j] * max(k, 1e-300)) ** 2
        Tj = _neg(_mul(_inv2(P[0], P[1], P[2], P[3]), Kbt))
        K = _add(Ktt, _mul(Ktb, Tj))
        if mode == DEPTH:
            T[j, 0], T[j, 1], T[j, 2], T[j, 3] = Tj[0], Tj[1], Tj[2], Tj[3]
        elif mode == FLEXIBILITY:
            # SH: closed-form 2×2 layer matrix  μν/(1−E²)·[[1+E², −2E], [−2E, 1+E²]]
            c = mu * nus * _recip(1 - Es * Es)
            diag, off = c * (1 + Es * Es), -2 * c * Es
            Ksh = diag - off * off * _recip(diag + Ksh)
    if mode == STIFFNESS:
        out[0, i, 0], out[1, i, 0], out[2, i, 0], out[3, i, 0] = K[0], K[1], K[2], K[3]
        out[4, i, 0] = piv
        return
    F11, F12, F21, F22 = _inv2(K[0], K[1], K[2], K[3])
    if mode == FLEXIBILITY:
        out[0, i, 0], out[1, i, 0] = F22, F11
        out[2, i, 0], out[3, i, 0] = 0.5 * (F12 + F21), 1.0 / Ksh
        return
    # DEPTH: (X, u_z, ∂X/∂z, ∂u_z/∂z) at the sorted depths z, X the first P-SV variable
    u0, u1 = F12, F22                    # surface displacements for the force (0, 1)
    iz = 0
    for j in range(n):
        mu, lam = _moduli(mu0[j], nu[j], eta[j], viscous, w)
        nup, nus, ks2 = _wavenumbers(k2, w2, rho[j], mu, lam)
        A, B = _basis(k, nup, nus)
        last = j == n - 1
        if last:
            Ainv = _inv2(A[0], A[1], A[2], A[3])
            a0, a1 = _matvec(Ainv, u0, u1)
            b0 = 0j
            b1 = 0j
            bottom = np.inf
            v0, v1 = u0, u1
        else:
            _, _, Ainv, BE, G, Cinv, _ = _psv_layer(k, nup, nus, mu, ks2, h[j])
            v0, v1 = _matvec((T[j, 0], T[j, 1], T[j, 2], T[j, 3]), u0, u1)
            g0, g1 = _matvec(G, u0, u1)
            b0, b1 = _matvec(Cinv, v0 - g0, v1 - g1)      # b = C⁻¹(U_bot − G U_top)
            e0, e1 = _matvec(BE, b0, b1)
            a0, a1 = _matvec(Ainv, u0 - e0, u1 - e1)      # a = A⁻¹(U_top − B E b)
            bottom = top[j] + h[j]
        while iz < z.size and (z[iz] <= bottom or last):
            zeta = z[iz] - top[j]
            dp = np.exp(-nup * zeta) * a0
            ds = np.exp(-nus * zeta) * a1
            if last:
                up = 0j
                us = 0j
            else:
                up = np.exp(-nup * (h[j] - zeta)) * b0
                us = np.exp(-nus * (h[j] - zeta)) * b1
            out[0, i, iz] = A[0] * dp + A[1] * ds + B[0] * up + B[1] * us
            out[1, i, iz] = A[2] * dp + A[3] * ds + B[2] * up + B[3] * us
            out[2, i, iz] = (-nup * (A[0] * dp - B[0] * up) - nus * (A[1] * ds - B[1] * us))
            out[3, i, iz] = (-nup * (A[2] * dp - B[2] * up) - nus * (A[3] * ds - B[3] * us))
            iz += 1
        u0, u1 = v0, v1


# --------------------------------------------------------------------------- blocked driver
BLOCK = 64
"""Points per block of the blocked driver (:func:`_block`): each stage of the condensation runs
as one loop over a block's points, with the per-point values in one flat work array at constant
offsets (``slot·BLOCK + p``), so that LLVM vectorises every stage (SIMD across points) — a
5-layer point is ~100 complex products and 18 complex sqrt/exp, too little per point to vectorise
inside one point. 29 slots × 64 points × 8 bytes = 15 kB stay in the L1 cache."""

_LN2_HI = 6.93147180369123816490e-01      # fdlibm's split of ln 2: n·LN2_HI is exact, n < 2^20
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e+00
_PIO2_1 = 1.57079632673412561417e+00      # fdlibm's split of π/2 (33 + 33 + 53 bits)
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_TWO_OVER_PI = 6.36619772367581382433e-01
_POW2_NEG = np.ldexp(1.0, -np.arange(1023))
_EXP_ARG_MAX = 700.0
"""e^{−a} for a > 700 (< 1e-304) is returned as 0: it multiplies O(1) terms only."""
_TRIG_ARG_MAX = 2.0 ** 19
"""|Im ν·h| above this (a layer thousands of wavelengths thick) is recomputed with libm's cexp:
the three-part Cody–Waite reduction is exact only for n·π/2 with n < 2^20."""


@njit(**_INLINE)
def _exp_neg(a: float) -> float:
    """e^{−a} for a ≥ 0 (NaN stays NaN), to a few ulp, branch-free so that a loop over points
    vectorises (libm's exp is a scalar call): e^{−a} = 2^{−n}·e^{−r}, n = round(a/ln 2),
    |r| ≤ ln2/2, e^{−r} by its Taylor series to r^13 (truncation 4e-18), 2^{−n} from a table."""
    n = math.floor(a * _INV_LN2 + 0.5)
    x = -((a - n * _LN2_HI) - n * _LN2_LO)
    p = 1.0 / 6227020800.0
    p = p * x + 1.0 / 479001600.0
    p = p * x + 1.0 / 39916800.0
    p = p * x + 1.0 / 3628800.0
    p = p * x + 1.0 / 362880.0
    p = p * x + 1.0 / 40320.0
    p = p * x + 1.0 / 5040.0
    p = p * x + 1.0 / 720.0
    p = p * x + 1.0 / 120.0
    p = p * x + 1.0 / 24.0
    p = p * x + 1.0 / 6.0
    p = p * x + 0.5
    p = p * x + 1.0
    p = p * x + 1.0
    idx = min(max(int(n), 0), 1022) if a == a else 0
    return p * _POW2_NEG[idx] if a <= _EXP_ARG_MAX else 0.0


@njit(**_INLINE)
def _cos_sin(b: float) -> tuple:
    """(cos b, sin b) to a few ulp for |b| < 2^19·π/2 (Cody–Waite reduction by π/2 in three
    parts, Taylor series on |r| ≤ π/4 to r^18 / r^17: truncation < 1e-19), branch-free."""
    n = math.floor(b * _TWO_OVER_PI + 0.5)
    r = ((b - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3
    z = r * r
    s = -1.0 / 355687428096000.0
    s = s * z + 1.0 / 1307674368000.0
    s = s * z - 1.0 / 6227020800.0
    s = s * z + 1.0 / 39916800.0
    s = s * z - 1.0 / 362880.0
    s = s * z + 1.0 / 5040.0
    s = s * z - 1.0 / 120.0
    s = s * z + 1.0 / 6.0
    s = r * (1.0 - z * s)
    c = 1.0 / 6402373705728000.0
    c = c * z - 1.0 / 20922789888000.0
    c = c * z + 1.0 / 87178291200.0
    c = c * z - 1.0 / 479001600.0
    c = c * z + 1.0 / 3628800.0
    c = c * z - 1.0 / 40320.0
    c = c * z + 1.0 / 720.0
    c = c * z - 1.0 / 24.0
    c = c * z + 0.5
    c = 1.0 - z * c
    q = n - 4.0 * math.floor(0.25 * n)             # n mod 4 (exact), as a float: vectorises
    swap = q == 1.0 or q == 3.0
    cos_b = s if swap else c
    sin_b = c if swap else s
    cos_b = -cos_b if q == 1.0 or q == 2.0 else cos_b
    sin_b = -sin_b if q >= 2.0 else sin_b
    return cos_b, sin_b


@njit(**_INLINE)
def _sqrt_radiating(x: float, y: float) -> tuple:
    """(Re, Im) of the principal sqrt(x + iy) (Re ≥ 0), branch-free; a −0.0 imaginary part is
    taken as +0.0 (as ``np.sqrt(z + 0j)``: the undamped propagating wave gets ν = +i|k_z|).
    |x + iy| ≪ 1e154 here (no hypot scaling needed)."""
    y = y + 0.0
    t = math.sqrt(0.5 * (math.sqrt(x * x + y * y) + abs(x)))
    q = 0.5 * y / t if t > 0 else 0.0
    if x >= 0:
        return t, q
    return abs(q), math.copysign(t, y)


_SLOT_NAMES = ("k", "w2", "w", "mu", "ks2", "nup", "nus", "Ep", "Es", "K11", "K12", "K21", "K22",
               "Ksh", "piv")
"""Work slots of the blocked driver, one per (real) point quantity or two per complex one:
k; the kinematic ω² and the true ω; per medium μ(ω), k_s², ν_p, ν_s, E_p, E_s; the condensed
P-SV stiffness K, the SH stiffness and the pivot product."""
_N_SLOTS = 1 + 2 * (len(_SLOT_NAMES) - 1)
_UB = np.uint64(BLOCK)
(_K, _W2, _W, _MU, _KS2, _NUP, _NUS, _EP, _ES, _K11, _K12, _K21, _K22, _KSH,
 _PIV) = (np.uint64(BLOCK * max(2 * s - 1, 0)) for s in range(len(_SLOT_NAMES)))
"""Slot offsets as unsigned constants: numba then emits no negative-index wraparound, whose
selects made the addresses non-affine to LLVM and stopped the vectorisation."""


@njit(**_INLINE)
def _get(W: np.ndarray, s: np.uint64, p: np.uint64) -> complex:
    return complex(W[s + p], W[s + _UB + p])


@njit(**_INLINE)
def _put(W: np.ndarray, s: np.uint64, p: np.uint64, z: complex) -> None:
    W[s + p] = z.real
    W[s + _UB + p] = z.imag


@njit(**_JIT)
def _block_medium(nb: np.uint64, m0: float, nuj: float, rj: float, ej: float, hj: float,
                  layer: bool, viscous: bool, W: np.ndarray) -> None:
    """One medium's μ(ω), k_s², ν_p, ν_s and (a layer) E_p, E_s for a block, as
    :func:`_moduli`, :func:`_wavenumbers` and ``np.exp`` in :func:`_point`."""
    pfac = (1 - 2 * nuj) / (2 * (1 - nuj))       # μ/(λ + 2μ)
    for p in range(nb):
        kk = W[_K + p]
        wc = _get(W, _W, p)
        sgn = (1.0 if wc.real > 0 else 0.0) - (1.0 if wc.real < 0 else 0.0)
        loss = ej * (sgn + wc / _OMEGA_VISCOUS) if viscous else ej * sgn + 0j
        mu = m0 * (1 + 1j * loss)
        ks2 = rj * _get(W, _W2, p) * _recip(mu)
        kp2 = ks2 * pfac
        k2 = kk * kk
        pr, pi = _sqrt_radiating(k2 - kp2.real, -kp2.imag)
        sr, si = _sqrt_radiating(k2 - ks2.real, -ks2.imag)
        _put(W, _MU, p, mu)
        _put(W, _KS2, p, ks2)
        _put(W, _NUP, p, complex(pr, pi))
        _put(W, _NUS, p, complex(sr, si))
    if not layer:
        return
    for p in range(nb):
        ap = _exp_neg(W[_NUP + p] * hj)
        cp, sp = _cos_sin(W[_NUP + _UB + p] * hj)
        as_ = _exp_neg(W[_NUS + p] * hj)
        cs, ss = _cos_sin(W[_NUS + _UB + p] * hj)
        _put(W, _EP, p, complex(ap * cp, -ap * sp))
        _put(W, _ES, p, complex(as_ * cs, -as_ * ss))
    for p in range(nb):      # rare: beyond the reduction's range, libm
        if (abs(W[_NUP + _UB + p] * hj) > _TRIG_ARG_MAX
                or abs(W[_NUS + _UB + p] * hj) > _TRIG_ARG_MAX):
            _put(W, _EP, p, np.exp(-_get(W, _NUP, p) * hj))
            _put(W, _ES, p, np.exp(-_get(W, _NUS, p) * hj))


@njit(**_JIT)
def _block_halfspace(nb: np.uint64, W: np.ndarray) -> None:
    """The half-space's P-SV and SH stiffness for a block (the start of the condensation)."""
    for p in range(nb):
        mu, nus = _get(W, _MU, p), _get(W, _NUS, p)
        K = _psv_halfspace(W[_K + p], _get(W, _NUP, p), nus, mu, _get(W, _KS2, p))
        _put(W, _K11, p, K[0])
        _put(W, _K12, p, K[1])
        _put(W, _K21, p, K[2])
        _put(W, _K22, p, K[3])
        _put(W, _KSH, p, mu * nus)
        _put(W, _PIV, p, 1.0 + 0j)


@njit(**_JIT)
def _block_layer(nb: np.uint64, stiffness: bool, m0: float, W: np.ndarray) -> None:
    """One layer's condensation step of :func:`_point` for a block."""
    for p in range(nb):
        kk = W[_K + p]
        mu, nus, Es = _get(W, _MU, p), _get(W, _NUS, p), _get(W, _ES, p)
        Ktt, Ktb, _, _, _, _, _ = _psv_layer_e(kk, _get(W, _NUP, p), nus, mu, _get(W, _KS2, p),
                                               _get(W, _EP, p), Es)
        Kbt = (Ktb[0], Ktb[2], Ktb[1], Ktb[3])
        Kbb = (Ktt[0], -Ktt[1], -Ktt[2], Ktt[3])
        P = _add(Kbb, (_get(W, _K11, p), _get(W, _K12, p), _get(W, _K21, p), _get(W, _K22, p)))
        if stiffness:
            _put(W, _PIV, p, _get(W, _PIV, p) * ((P[0] * P[3] - P[1] * P[2])
                                                 * (1.0 / (m0 * max(kk, 1e-300)) ** 2)))
        Tj = _neg(_mul(_inv2(P[0], P[1], P[2], P[3]), Kbt))
        K = _add(Ktt, _mul(Ktb, Tj))
        _put(W, _K11, p, K[0])
        _put(W, _K12, p, K[1])
        _put(W, _K21, p, K[2])
        _put(W, _K22, p, K[3])
        # SH: closed-form 2×2 layer matrix  μν/(1−E²)·[[1+E², −2E], [−2E, 1+E²]]
        c = mu * nus * _recip(1 - Es * Es)
        diag, off = c * (1 + Es * Es), -2 * c * Es
        _put(W, _KSH, p, diag - off * off * _recip(diag + _get(W, _KSH, p)))


@njit(**_JIT)
def _block_load(k: np.ndarray, w: np.ndarray, i0: int, nb: np.uint64, cs_max: float,
                W: np.ndarray) -> None:
    """Load the points ``i0 … i0 + nb − 1`` into the block scratch ``W``: k (rad/m), ω (rad/s)
    and the ω² of the wave numbers, with ω raised to the kinematic floor
    ``STATIC_RATIO · k · c_S,max`` in modulus (as :func:`_point`) so that the static limit stays
    well conditioned."""
    for p in range(nb):
        kk = k[i0 + np.int64(p)]
        wc = w[i0 + np.int64(p)]
        floor = STATIC_RATIO * kk * cs_max
        aw = math.sqrt(wc.real * wc.real + wc.imag * wc.imag)
        wk = wc if aw >= floor else (floor * (wc * (1.0 / aw)) if aw > 0 else floor + 0j)
        W[_K + p] = kk
        _put(W, _W, p, wc)
        _put(W, _W2, p, wk * wk)


@njit(**_JIT)
def _block(mode: int, k: np.ndarray, w: np.ndarray, i0: int, n_block: int, h: np.ndarray,
           mu0: np.ndarray, nu: np.ndarray, rho: np.ndarray, eta: np.ndarray, viscous: bool,
           cs_max: float, W: np.ndarray, out: np.ndarray) -> None:
    """The surface modes (FLEXIBILITY, STIFFNESS) of :func:`_point` for the ``n_block ≤ BLOCK``
    points ``i0 …``: the same algebra, stage by stage over the block (see :data:`BLOCK`)."""
    n = h.size
    nb = np.uint64(n_block)
    _block_load(k, w, i0, nb, cs_max, W)
    for j in range(n - 1, -1, -1):
        _block_medium(nb, mu0[j], nu[j], rho[j], eta[j], h[j], j < n - 1, viscous, W)
        if j == n - 1:
            _block_halfspace(nb, W)
        else:
            _block_layer(nb, mode == STIFFNESS, mu0[j], W)
    for p in range(nb):
        i = i0 + np.int64(p)
        K = (_get(W, _K11, p), _get(W, _K12, p), _get(W, _K21, p), _get(W, _K22, p))
        if mode == STIFFNESS:
            out[0, i, 0], out[1, i, 0], out[2, i, 0], out[3, i, 0] = K[0], K[1], K[2], K[3]
            out[4, i, 0] = _get(W, _PIV, p)
        else:
            F11, F12, F21, F22 = _inv2(K[0], K[1], K[2], K[3])
            out[0, i, 0], out[1, i, 0] = F22, F11
            out[2, i, 0] = 0.5 * (F12 + F21)
            out[3, i, 0] = _recip(_get(W, _KSH, p))


@njit(**_JIT)
def _chunk(mode: int, k: np.ndarray, w: np.ndarray, z: np.ndarray, h: np.ndarray,
           mu0: np.ndarray, nu: np.ndarray, rho: np.ndarray, eta: np.ndarray, viscous: bool,
           cs_max: float, start: int, stop: int, out: np.ndarray) -> None:
    """Points ``start … stop − 1`` on the calling thread: the fields at depth point by point
    (:func:`_point`), the surface modes in blocks (:func:`_block`)."""
    n = h.size
    if mode == DEPTH:
        top = np.zeros(n)
        for j in range(1, n):
            top[j] = top[j - 1] + h[j - 1]
        T = np.empty((n, 4), dtype=np.complex128)
        for i in range(start, stop):
            _point(mode, k[i], w[i], z, top, h, mu0, nu, rho, eta, viscous, cs_max, T, out, i)
        return
    W = np.empty(_N_SLOTS * BLOCK)
    for i0 in range(start, stop, BLOCK):
        _block(mode, k, w, i0, min(BLOCK, stop - i0), h, mu0, nu, rho, eta, viscous, cs_max,
               W, out)


@njit(parallel=True, **_JIT)
def _run(mode: int, k: np.ndarray, w: np.ndarray, z: np.ndarray, h: np.ndarray,
         mu0: np.ndarray, nu: np.ndarray, rho: np.ndarray, eta: np.ndarray, viscous: bool,
         cs_max: float, n_chunks: int, out: np.ndarray) -> None:
    """The one compiled driver: :func:`_chunk` over every point, the points split into
    ``n_chunks`` contiguous chunks shared among numba's threads. ``n_chunks = 1`` runs on the
    calling thread without entering the parallel region: with the OpenMP threading layer an idle
    thread spins after a region, which doubled the CPU time of a one-chunk call."""
    n_points = k.size
    if n_chunks == 1:
        _chunk(mode, k, w, z, h, mu0, nu, rho, eta, viscous, cs_max, 0, n_points, out)
        return
    for c in prange(n_chunks):
        _chunk(mode, k, w, z, h, mu0, nu, rho, eta, viscous, cs_max, c * n_points // n_chunks,
               (c + 1) * n_points // n_chunks, out)


@njit(**_JIT)
def _determinants(k: np.ndarray, w: np.ndarray, i0: int, i1: int, h: np.ndarray,
                  mu0: np.ndarray, nu: np.ndarray, rho: np.ndarray, eta: np.ndarray,
                  viscous: bool, cs_max: float, W: np.ndarray, scratch: np.ndarray,
                  det: np.ndarray) -> None:
    """det[i] for the points i0 … i1 − 1 (k > 0 rad/m, Re ω ≥ 0 rad/s): the real part of
    :func:`surface_stiffness_determinant` from the same block-driver stiffness and pivot
    product, det K_top/(μ_hs k)² · Π pivots in the same order (equal to the wrapper's to the
    last bits: NumPy's SIMD complex products may round differently, measured ≤ 2e-14
    relative). For compiled callers (the modal search, :mod:`rail_dyn.soil.modes`): no GIL, no
    Python per call. ``W`` is a block work array
    (:data:`_N_SLOTS` · :data:`BLOCK`), ``scratch`` complex (5, ≥ i1, 1)."""
    mu_hs = mu0[h.size - 1]
    for b0 in range(i0, i1, BLOCK):
        _block(STIFFNESS, k, w, b0, min(BLOCK, i1 - b0), h, mu0, nu, rho, eta, viscous, cs_max,
               W, scratch)
    for i in range(i0, i1):
        d = scratch[0, i, 0] * scratch[3, i, 0] - scratch[1, i, 0] * scratch[2, i, 0]
        sk = mu_hs * k[i]
        scl = 1.0 / (sk * sk)
        re = d.real * scl
        im = d.imag * scl
        p = scratch[4, i, 0]
        det[i] = re * p.real - im * p.imag


def block_work() -> np.ndarray:
    """A work array for :func:`_block` / :func:`_determinants` (one per calling thread)."""
    return np.empty(_N_SLOTS * BLOCK)


# --------------------------------------------------------------------------- Python wrappers
def _layer_arrays(profile: SoilProfile) -> tuple:
    """(h, μ, ν, ρ, η) per layer as float arrays (the half-space's h is 0, unused)."""
    lays = profile.layers
    h = np.array([lay.thickness or 0.0 for lay in lays])
    mu0 = np.array([lay.mu for lay in lays])
    nu = np.array([lay.nu for lay in lays])
    rho = np.array([lay.rho for lay in lays])
    eta = np.array([lay.eta for lay in lays])
    return h, mu0, nu, rho, eta


def as_frequency(omega: ArrayLike) -> np.ndarray:
    """``omega`` (rad/s) as a float array, or a complex one when complex frequencies ω_r − iε are
    given; raises ValueError for Im ω > 0 (the upper half-plane is outside the radiation
    condition / causality region of the exp(+iωt) convention)."""
    w = np.asarray(omega)
    if not np.iscomplexobj(w):
        return w.astype(float)
    w = w.astype(complex)
    if np.any(w.imag > 0):
        raise ValueError("complex frequencies must be omega_r - i*eps with eps >= 0 "
                         "(Im omega <= 0)")
    return w


def positive_half(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ω mapped to Re ω ≥ 0, mask of the mapped points): X(ω) = conj X(−conj ω)."""
    if np.iscomplexobj(w):
        neg = w.real < 0
        return np.where(neg, -np.conj(w), w), neg
    neg = w < 0
    return np.abs(w), neg


def _prepare(profile: SoilProfile, k: ArrayLike, omega: ArrayLike) -> tuple:
    if not isinstance(profile, SoilProfile):
        raise TypeError(f"profile must be a SoilProfile, got {type(profile).__name__}")
    k_arr, w_arr = np.broadcast_arrays(np.asarray(k, dtype=float), as_frequency(omega))
    kf = np.abs(k_arr.ravel())
    wa, neg = positive_half(w_arr.ravel())
    singular = (kf == 0) & (wa == 0)
    # k = ω = 0: the flexibility is infinite; evaluate a harmless point and set inf afterwards
    kf = np.ascontiguousarray(np.where(singular, 1.0, kf))
    return k_arr.shape, kf, np.ascontiguousarray(wa, dtype=complex), neg, singular


def surface_flexibility(profile: SoilProfile, k: ArrayLike,
                        omega: ArrayLike) -> SurfaceFlexibility:
    """Surface flexibilities of a layered half-space at radial wavenumbers ``k`` (rad/m) and
    angular frequencies ``omega`` (rad/s), broadcast together; m³/N.

    ``omega`` may be complex, ω = ω_r − iε with ε ≥ 0 (an exponential window e^{−εt} on the time
    signal, Kausel & Roësset): the moduli take the hysteretic sign from Re ω and continue the
    viscous term analytically (:meth:`Layer.complex_moduli`); the wave basis uses the complex ω
    (ν = sqrt(k² − ω²/c²), principal branch, Re ν ≥ 0), so for Re ω > 0 the result is the analytic
    continuation of the real-frequency flexibility. Re ω < 0 is evaluated as
    conj F(k, −conj ω) (real time signals).

    Returns :class:`SurfaceFlexibility` with ``zz``, ``rr``, ``rz``, ``tt`` of the broadcast shape.
    See the module docstring for conventions (Kausel & Roësset 1981 stiffness-matrix method).
    """
    shape, kf, wa, neg, singular = _prepare(profile, k, omega)
    out = _evaluate(profile, kf, wa)
    out[:, neg] = np.conj(out[:, neg])
    out[:, singular] = np.inf
    zz, rr, rz, tt = (o.reshape(shape) for o in out)
    return SurfaceFlexibility(zz=zz, rr=rr, rz=rz, tt=tt)


def _launch(mode: int, profile: SoilProfile, k: np.ndarray, w: np.ndarray, z: np.ndarray,
            n_rows: int, n_chunks: int | None = None) -> np.ndarray:
    """Run the compiled driver on 1-D k ≥ 0, Re ω ≥ 0 → complex (n_rows, n_points, max(z.size,
    1)). By default fewer than ``PARALLEL_MIN_POINTS`` points run as one chunk (no work for the
    other threads) and more as one chunk per numba thread (``n_chunks`` overrides)."""
    h, mu0, nu, rho, eta = _layer_arrays(profile)
    # writable C arrays always: a read-only one would be a second signature (a second compile)
    kf = np.require(k, float, _ARRAY_FLAGS)
    wf = np.require(np.broadcast_to(w, kf.shape), complex, _ARRAY_FLAGS)
    zf = np.require(z, float, _ARRAY_FLAGS)
    out = np.empty((n_rows, kf.size, max(zf.size, 1)), dtype=complex)
    if n_chunks is None:
        n_chunks = 1 if kf.size < PARALLEL_MIN_POINTS else min(get_num_threads(), kf.size)
    _run(mode, kf, wf, zf, h, mu0, nu, rho, eta, profile.damping == "hysteretic+viscous",
         profile.cs_max, max(n_chunks, 1), out)
    KERNEL_COUNTER.add(kf.size)
    return out


def _evaluate(profile: SoilProfile, k: np.ndarray, w: np.ndarray,
              stiffness: bool = False) -> np.ndarray:
    """1-D arrays k ≥ 0, Re ω ≥ 0 → rows (zz, rr, rz, tt); with ``stiffness`` the condensed P-SV
    surface stiffness (K11, K12, K21, K22) in (i·u_x, u_z) and the pivot product instead."""
    mode, rows = (STIFFNESS, 5) if stiffness else (FLEXIBILITY, 4)
    return _launch(mode, profile, k, w, _NO_DEPTHS, rows)[:, :, 0]


def surface_stiffness_determinant(profile: SoilProfile, k: ArrayLike,
                                  omega: ArrayLike) -> np.ndarray:
    """det of the *assembled* P-SV stiffness of the whole stack, normalised (dimensionless).

    Computed as det(K_top) × Π det(pivot blocks) of the condensation (the Schur-complement
    determinant identity), each block normalised by (μk)². Condensing alone would give det(K_top),
    whose zeros (the Rayleigh modes of an undamped profile) can sit right next to poles — the
    resonances of the clamped sub-stacks, e.g. a mode trapped in a soft buried layer — so that a
    root and a pole cancel inside one scan step. The assembled determinant has no such poles
    (only the rarer clamped resonances of single layers remain). k > 0, ω ≥ 0, broadcast.
    """
    shape, kf, wa, _, _ = _prepare(profile, k, omega)
    K11, K12, K21, K22, piv = _evaluate(profile, kf, wa, stiffness=True)
    scale = (profile.layers[-1].mu * kf) ** 2
    return ((K11 * K22 - K12 * K21) / scale * piv).reshape(shape)


@dataclass(frozen=True)
class SoilDisplacement:
    """Displacements and strains at depth for a unit vertical surface traction (Hankel domain).

    Arrays of shape ``broadcast(k, ω).shape + z.shape``; ``k`` (rad/m), ``omega`` (rad/s) and
    ``z`` (m, downward from the surface) as given. Per unit downward surface traction q̂_z = 1
    (same conventions as :func:`surface_flexibility`; at z = 0, ``uz = zz`` and ``ur = rz``):

    * ``uz`` (m³/N): downward displacement; u_z(r, z) = (1/2π)∫ uz(k, z) J0(kr) k dk.
    * ``ur`` (m³/N): horizontal displacement, û_x = i·ur·q̂_z for a wave vector along x;
      axisymmetric: u_r(r, z) = −(1/2π)∫ ur(k, z) J1(kr) k dk (outward positive).
    * ``ezz`` (m²/N) = ∂uz/∂z: ε_zz(r, z) = (1/2π)∫ ezz J0(kr) k dk.
    * ``ehh`` (m²/N) = −k·ur: the horizontal areal strain ε_rr + ε_θθ = (1/2π)∫ ehh J0(kr) k dk
      (so the volumetric strain is the J0 transform of ezz + ehh).
    * ``grz`` (m²/N) = ∂ur/∂z + k·uz: engineering shear strain γ_rz(r, z) =
      −(1/2π)∫ grz J1(kr) k dk (zero at the free surface under a purely vertical load).
    * the hoop strain ε_θθ = u_r/r from the J1 transform of ``ur``; ε_rr = (ε_rr+ε_θθ) − ε_θθ.

    Stresses follow from Hooke's law with the complex moduli of the layer at z, e.g. the J0
    kernel of σ_zz is λ(ezz + ehh) + 2μ·ezz (= −1 at z = 0: compression under the load).
    """

    k: np.ndarray
    omega: np.ndarray
    z: np.ndarray
    uz: np.ndarray
    ur: np.ndarray
    ezz: np.ndarray
    ehh: np.ndarray
    grz: np.ndarray


def soil_displacement(profile: SoilProfile, k: ArrayLike, omega: ArrayLike,
                      z: ArrayLike) -> SoilDisplacement:
    """Displacement and strains at depths ``z`` (m) due to a unit vertical surface traction, at
    radial wavenumbers ``k`` (rad/m) and angular frequencies ``omega`` (rad/s, complex allowed as
    for :func:`surface_flexibility`), broadcast together → :class:`SoilDisplacement`.

    Stiffness-matrix method (Kausel & Roësset 1981): the bottom-up condensation gives the
    surface displacement; each interface's displacement follows from the one above by the
    condensed layer map U_bot = −(K_bb + K_below)⁻¹ K_bt U_top; inside a layer the down- and
    up-going wave amplitudes are solved from its two interface displacements and the field is
    evaluated from the layer's own wave solution (no interpolation), normalised exponentials
    ≤ 1 as in the surface kernel. At z = 0 it equals :func:`surface_flexibility` (zz, rz).
    """
    shape, kf, wa, neg, singular = _prepare(profile, k, omega)
    z_arr = np.asarray(z, dtype=float)
    zf = z_arr.ravel()
    if zf.size and (not np.all(np.isfinite(zf)) or zf.min() < 0):
        raise ValueError("depths z must be finite and >= 0 m")
    order = np.argsort(zf, kind="stable")
    out = np.empty((4, kf.size, zf.size), dtype=complex)
    if zf.size:
        out[:, :, order] = _launch(DEPTH, profile, kf, wa, zf[order], 4)
    out[:, neg] = np.conj(out[:, neg])
    out[:, singular] = np.inf
    kf = np.where(singular, 0.0, kf)
    ur, uz, dur, duz = out
    kk = kf[:, None]
    full = shape + z_arr.shape
    with np.errstate(invalid="ignore"):
        fields = dict(uz=uz, ur=ur, ezz=duz, ehh=-kk * ur, grz=dur + kk * uz)
    k_arr, w_arr = np.broadcast_arrays(np.asarray(k, dtype=float), as_frequency(omega))
    return SoilDisplacement(k=k_arr, omega=w_arr, z=z_arr,
                            **{n: v.reshape(full) for n, v in fields.items()})


def use_one_kernel_thread() -> None:
    """Run the kernel on the calling thread only, from now on in this thread (numba's thread
    count is thread-local). For workers that already run in parallel — study cases on a thread
    pool or Dask workers: a parallel kernel inside each would oversubscribe the cores, and its
    threads wait at the region's barrier whenever one is descheduled (on a loaded 2-core machine
    a table then took twice the CPU time of the serial loop)."""
    set_num_threads(1)


def warm_up() -> float:
    """Load (or, on a machine's first run, compile and cache) the kernel's one compiled entry
    point (:func:`_run`, one signature for every mode) by one tiny call, the table passes
    of :mod:`rail_dyn.soil.table_ops` and the dispersion map's compiled modal search
    (:mod:`rail_dyn.soil.modes`) and strip sums; returns the seconds it
    took. The JIT cost is paid once per machine (numba's disk cache next to this module); each
    new process then pays only the cache load (~0.5 s). ``panel serve app.py --warm`` calls it
    once at start-up."""
    import time

    from .modes import warm_up as warm_modes
    from .strip_sums import table_strip_sums
    from .table_ops import warm_up as warm_table_ops

    t0 = time.perf_counter()
    p = SoilProfile([Layer(1.0, 1e7, 0.3, 1800.0, 0.05), Layer(None, 1e8, 0.3, 2000.0, 0.05)])
    surface_flexibility(p, np.linspace(0.01, 1.0, 2), 10.0)
    warm_table_ops()  # the table's compiled fill and ray sums (rail_dyn.soil.table_ops)
    # the dispersion map's compiled modal search and strip sums (each ~10 ms to load)
    warm_modes(p)
    row = np.ones((1, 3), dtype=complex)
    table_strip_sums(np.array([0.0, 0.01, 0.02]), np.array([1.0]), np.zeros(1, np.int64),
                     np.array([0.001]), 1.0, row, row, row, row)
    return time.perf_counter() - t0


__all__ = ["KERNEL_COUNTER", "SoilDisplacement", "SurfaceFlexibility", "as_frequency",
           "positive_half", "soil_displacement", "surface_flexibility",
           "surface_stiffness_determinant", "use_one_kernel_thread", "warm_up"]
