"""REFERENCE (tests only): the plain-NumPy stiffness-matrix kernel the compiled kernel replaced.

Kept verbatim (as of the commit that added complex frequencies) so that the numba kernel of
:mod:`rail_dyn.soil.kernel` is checked against an independent, vectorised implementation and the
benchmarks can print both side by side. Not part of the package: no fallback path.

Surface flexibilities of a layered viscoelastic half-space: the stiffness-matrix method.

Kausel & Roësset (1981), "Stiffness matrices for layered soils", BSSA 71(6). Each layer gets its
exact dynamic stiffness matrix (P-SV: 4×4, SH: 2×2) relating the displacements at its top and
bottom interfaces to the external forces there; the half-space gets a 2×2 (P-SV) / 1×1 (SH)
element. Assembly is done by static condensation from the bottom up (a Schur complement per
interface), which is the same as solving the assembled banded system for a surface load but needs
only explicit 2×2 algebra — vectorised over any number of (k, ω) points.

Conventions
-----------
* Time dependence ``exp(+iωt)``; z points **down** into the soil; the flexibilities relate the
  surface displacement to the surface traction *in the same direction* (downward/downward for zz).
* Wave basis normalised at the interface a wave leaves, e.g. ``exp(−ν(z − z_top))`` for a
  down-going and ``exp(−ν(z_bot − z))`` for an up-going wave, with ``Re ν ≥ 0``. Every
  exponential therefore has modulus ≤ 1: no overflow and no loss of precision at large ω·h
  (unlike the Thomson–Haskell propagator product).
* Radiation condition: ``ν = sqrt(k² − ω²/c²)`` on the principal branch for ω ≥ 0 (outgoing /
  decaying with ``exp(+iωt)``); negative ω are evaluated as ``conj(F(k, |ω|))``, which is exact
  because the complex moduli are conjugate-symmetric.
* Output (per radial wavenumber k ≥ 0 and ω): ``zz`` vertical, ``rr`` radial (in-plane
  horizontal), ``tt`` transverse (SH) flexibility and ``rz`` the P-SV coupling, all in m³/N
  (2-D wavenumber domain). In the Cartesian convention of the project (fields
  ∝ ``exp(+i(ωt + k x))`` with the wave vector along x):
  ``û_x = rr·q̂_x + i·rz·q̂_z`` and ``û_z = −i·rz·q̂_x + zz·q̂_z``. The P-SV flexibility matrix in the
  variables (i·u_x, u_z) is real-symmetric for an elastic soil; reciprocity is ``rz = zr``.
* Static limit: at ω = 0 the P and S solutions of the wave basis coincide (the matrix degenerates).
  Below |ω| < 1e-3·k·max(c_S) the kinematics are evaluated at ω = 1e-3·k·max(c_S) with the
  moduli of the true ω: the flexibility is analytic in ω² there, so this changes it by
  O(1e-6) relative, while the conditioning loss is ~1e6·eps ≈ 1e-10. At k = ω = 0 the
  flexibility is infinite and returned as ``inf``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from rail_dyn.soil.layers import SoilProfile

STATIC_RATIO = 1e-3
_CHUNK = 1 << 12


@dataclass(frozen=True)
class SurfaceFlexibility:
    """Surface flexibilities (m³/N) on the input (k, ω) points; see the module docstring."""

    zz: np.ndarray
    rr: np.ndarray
    rz: np.ndarray
    tt: np.ndarray




def _inv2(a, b, c, d):
    det = a * d - b * c
    return d / det, -b / det, -c / det, a / det


def _mul(X, Y):
    a, b, c, d = X
    e, f, g, h = Y
    return (a * e + b * g, a * f + b * h, c * e + d * g, c * f + d * h)


def _coldiag(X, e1, e2):
    """X · diag(e1, e2)."""
    return (X[0] * e1, X[1] * e2, X[2] * e1, X[3] * e2)


def _add(X, Y):
    return tuple(x + y for x, y in zip(X, Y, strict=True))


def _psv_layer_stiffness(k, nup, nus, mu, ks2, h):
    """Exact P-SV stiffness of a layer of thickness h (Kausel & Roësset 1981), acting on
    (i·u_x, u_z) at the top and bottom interfaces → external forces in the same variables.

    Returns the 2×2 blocks (K_tt, K_tb, K_bt, K_bb), each a 4-tuple of arrays. Built from the
    normalised wave basis by block elimination with explicit 2×2 algebra (much faster than a
    batched 4×4 LAPACK solve, and equally stable because every exponential is ≤ 1 in modulus).
    Displacements: U_top = A·a + B·E·b, U_bot = A·E·a + B·b with a, b the down/up amplitudes.
    """
    Ep = np.exp(-nup * h)
    Es = np.exp(-nus * h)
    beta = mu * (2 * k * k - ks2)
    sp = 2 * mu * k * nup
    ss = 2 * mu * k * nus
    A = (k, nus, -nup, -k)
    B = (k, -nus, nup, -k)
    Ainv = _inv2(*A)
    BE = _coldiag(B, Ep, Es)
    G = _mul(_coldiag(A, Ep, Es), Ainv)           # A·E·A⁻¹
    Cinv = _inv2(*_add(B, tuple(-x for x in _mul(G, BE))))  # (B − A E A⁻¹ B E)⁻¹
    b_t = tuple(-x for x in _mul(Cinv, G))         # up amplitudes for unit top displacements
    one, zero = np.ones_like(k), np.zeros_like(k)
    a_t = _mul(Ainv, _add((one, zero, zero, one), tuple(-x for x in _mul(BE, b_t))))
    b_b = Cinv                                     # … for unit bottom displacements
    a_b = tuple(-x for x in _mul(Ainv, _mul(BE, b_b)))
    Sa = (sp, beta, -beta, -ss)                    # forces on top from down-going waves
    SbE = _coldiag((-sp, beta, -beta, ss), Ep, Es)  # … from up-going waves
    Ktt = _add(_mul(Sa, a_t), _mul(SbE, b_t))
    Ktb = _add(_mul(Sa, a_b), _mul(SbE, b_b))
    # Reciprocity (K_bt = K_tbᵀ) and the layer's mirror symmetry z → h − z, which flips u_z
    # (K_bb = R K_tt R, R = diag(1, −1)), give the other two blocks for free.
    Kbt = (Ktb[0], Ktb[2], Ktb[1], Ktb[3])
    Kbb = (Ktt[0], -Ktt[1], -Ktt[2], Ktt[3])
    return Ktt, Ktb, Kbt, Kbb


def _psv_halfspace_stiffness(k, nup, nus, mu, ks2):
    """2×2 P-SV stiffness of the half-space (down-going waves only), as four arrays."""
    beta = mu * (2 * k * k - ks2)
    # D = [[k, nus], [-nup, -k]];  S = [[2μkν_p, β], [−β, −2μkν_s]]
    d11, d12, d21, d22 = _inv2(k, nus, -nup, -k)
    s11, s12, s21, s22 = 2 * mu * k * nup, beta, -beta, -2 * mu * k * nus
    return (s11 * d11 + s12 * d21, s11 * d12 + s12 * d22,
            s21 * d11 + s22 * d21, s21 * d12 + s22 * d22)


def _nu(k2, kc2):
    """Vertical wavenumber sqrt(k² − k_c²) on the radiating branch (Re ≥ 0) for ω ≥ 0."""
    # principal branch: Re ν ≥ 0; "+ 0j" turns a −0.0 imaginary part into +0.0 so that an
    # undamped propagating wave gets ν = +i·|k_z| (outgoing with exp(+iωt)), not −i·|k_z|
    return np.sqrt(k2 - kc2 + 0j)


def _kinematic_frequency(k: np.ndarray, w: np.ndarray, cs_max: float) -> np.ndarray:
    """ω used in the wave basis: ω itself, or — below the static threshold |ω| < 1e-3·k·c_S,max —
    the threshold modulus with the phase of ω (real ω ≥ 0: max(ω, threshold))."""
    floor = STATIC_RATIO * k * cs_max
    aw = np.abs(w)
    if not np.iscomplexobj(w):
        return np.maximum(w, floor)
    with np.errstate(divide="ignore", invalid="ignore"):
        phase = np.where(aw > 0, w / np.where(aw > 0, aw, 1.0), 1.0)
    return np.where(aw >= floor, w, floor * phase)


def _evaluate(profile: SoilProfile, k: np.ndarray, w: np.ndarray, stiffness: bool = False):
    """Flexibilities for 1-D arrays k ≥ 0, w ≥ 0; with ``stiffness`` the condensed P-SV surface
    stiffness blocks (K11, K12, K21, K22) instead."""
    layers = profile.layers
    n = k.shape[0]
    k2 = k * k
    cs_max = profile.cs_max
    w_kin = _kinematic_frequency(k, w, cs_max)
    w2 = w_kin * w_kin
    # Half-space first, then condense upward layer by layer.
    hs = layers[-1]
    mu, lam = hs.complex_moduli(w, profile.damping)
    ks2 = hs.rho * w2 / mu
    kp2 = hs.rho * w2 / (lam + 2 * mu)
    nup, nus = _nu(k2, kp2), _nu(k2, ks2)
    K11, K12, K21, K22 = _psv_halfspace_stiffness(k, nup, nus, mu, ks2)
    Ksh = mu * nus
    pivots = np.ones(n, dtype=complex)     # Π det(K_bb + K_below)/(μk)²: det K_global / det K_top
    for lay in reversed(layers[:-1]):
        mu, lam = lay.complex_moduli(w, profile.damping)
        ks2 = lay.rho * w2 / mu
        kp2 = lay.rho * w2 / (lam + 2 * mu)
        nup, nus = _nu(k2, kp2), _nu(k2, ks2)
        Ktt, Ktb, Kbt, Kbb = _psv_layer_stiffness(k, nup, nus, mu, ks2, lay.thickness)
        # Schur complement onto the top interface: K_tt − K_tb (K_bb + K_below)⁻¹ K_bt
        P = _add(Kbb, (K11, K12, K21, K22))
        if stiffness:
            pivots = pivots * (P[0] * P[3] - P[1] * P[2]) / (lay.mu * np.maximum(k, 1e-300)) ** 2
        Binv = _inv2(*P)
        K11, K12, K21, K22 = _add(Ktt, tuple(-x for x in _mul(_mul(Ktb, Binv), Kbt)))
        # SH: closed-form 2×2 layer matrix  μν/(1−E²)·[[1+E², −2E], [−2E, 1+E²]]
        Es = np.exp(-nus * lay.thickness)
        c = mu * nus / (1 - Es * Es)
        diag, off = c * (1 + Es * Es), -2 * c * Es
        Ksh = diag - off * off / (diag + Ksh)
    if stiffness:
        return K11, K12, K21, K22, pivots
    F11, F12, F21, F22 = _inv2(K11, K12, K21, K22)
    return F22, F11, 0.5 * (F12 + F21), 1.0 / Ksh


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


def _positive_half(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ω mapped to Re ω ≥ 0, mask of the mapped points): X(ω) = conj X(−conj ω)."""
    if np.iscomplexobj(w):
        neg = w.real < 0
        return np.where(neg, -np.conj(w), w), neg
    neg = w < 0
    return np.abs(w), neg


def surface_flexibility(profile: SoilProfile, k: ArrayLike, omega: ArrayLike) -> SurfaceFlexibility:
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
    if not isinstance(profile, SoilProfile):
        raise TypeError(f"profile must be a SoilProfile, got {type(profile).__name__}")
    k_arr, w_arr = np.broadcast_arrays(np.asarray(k, dtype=float), as_frequency(omega))
    shape = k_arr.shape
    kf = np.abs(k_arr.ravel())
    wa, neg = _positive_half(w_arr.ravel())
    out = [np.empty(kf.shape, dtype=complex) for _ in range(4)]
    for start in range(0, kf.size, _CHUNK):
        sl = slice(start, start + _CHUNK)
        with np.errstate(divide="ignore", invalid="ignore"):   # only at k = ω = 0, set below
            res = _evaluate(profile, kf[sl], wa[sl])
        for o, r in zip(out, res, strict=True):
            o[sl] = r
    singular = (kf == 0) & (wa == 0)
    for o in out:
        o[neg] = np.conj(o[neg])
        o[singular] = np.inf
    zz, rr, rz, tt = (o.reshape(shape) for o in out)
    return SurfaceFlexibility(zz=zz, rr=rr, rz=rz, tt=tt)


def surface_stiffness_determinant(profile: SoilProfile, k, omega) -> np.ndarray:
    """det of the *assembled* P-SV stiffness of the whole stack, normalised (dimensionless).

    Computed as det(K_top) × Π det(pivot blocks) of the condensation (the Schur-complement
    determinant identity), each block normalised by (μk)². Condensing alone would give det(K_top),
    whose zeros (the Rayleigh modes of an undamped profile) can sit right next to poles — the
    resonances of the clamped sub-stacks, e.g. a mode trapped in a soft buried layer — so that a
    root and a pole cancel inside one scan step. The assembled determinant has no such poles
    (only the rarer clamped resonances of single layers remain). k > 0, ω ≥ 0, broadcast.
    """
    k_arr, w_arr = np.broadcast_arrays(np.asarray(k, dtype=float), np.asarray(omega, dtype=float))
    K11, K12, K21, K22, piv = _evaluate(profile, k_arr.ravel(), np.abs(w_arr.ravel()),
                                        stiffness=True)
    scale = (profile.layers[-1].mu * k_arr.ravel()) ** 2
    return ((K11 * K22 - K12 * K21) / scale * piv).reshape(k_arr.shape)
