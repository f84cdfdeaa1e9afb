"""The strain fields at depth of :func:`rail_dyn.soil.kernel.soil_displacement`, over blocks of
points (compiled, numba): the strain strips' kernel (:func:`rail_dyn.soil.equivalent_linear.
_ray_strips`).

:func:`rail_dyn.soil.kernel.soil_displacement` evaluates the fields at depth point by point
(``kernel._point``, DEPTH mode): per layer it computes the wave exponentials three times (the
condensation, the recovery of the wave amplitudes, then at each depth) with libm's complex
``exp``, which a loop over points cannot vectorise. Measured on Ledsgaard's 17-sublayer profile
at 18 depths: 6.9 µs per point against 0.8 µs for the surface flexibility of the blocked driver
(``kernel._block``), so that the strain strips of the strain-compatible iteration cost more than
its rays and moving solves together.

Here the same algebra (Kausel & Roësset 1981: bottom-up condensation by Schur complements, the
condensed layer maps U_bot = T·U_top, each layer's down- and up-going wave amplitudes from its
two interface displacements, the field from the layer's own wave solution with normalised
exponentials ≤ 1) runs stage by stage over blocks of :data:`rail_dyn.soil.kernel.BLOCK` points,
as the kernel's surface modes do, with the kernel's own compiled pieces (``_block_medium``,
``_block_halfspace``, ``_psv_layer_e``, the branch-free ``_exp_neg``/``_cos_sin``): each layer's
media quantities (μ, k_s², ν_p, ν_s, E_p, E_s) and its map T are computed once, in the
condensation, and kept per block for the recovery; the exponentials at depth use the branch-free
series (libm's ``cexp`` beyond their range, as the kernel). Written by hand because it is the
kernel's own physics in another loop order — no library evaluates layered-soil fields. The
result equals ``soil_displacement``'s to rounding (tests/soil/test_equivalent_linear.py::
test_blocked_depth_fields_equal_the_kernel, 1e-11 relative).

Output: only what the strain strips use, per unit downward vertical surface traction (the
fields of :class:`rail_dyn.soil.kernel.SoilDisplacement`): ``uz``, ``ezz`` = ∂u_z/∂z,
``ehh`` = −k·u_r and ``grz`` = ∂u_r/∂z + k·u_z.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .kernel import (
    _ARRAY_FLAGS,
    _EP,
    _ES,
    _K,
    _K11,
    _K12,
    _K21,
    _K22,
    _KS2,
    _MU,
    _N_SLOTS,
    _NUP,
    _NUS,
    _TRIG_ARG_MAX,
    _UB,
    BLOCK,
    KERNEL_COUNTER,
    _add,
    _basis,
    _block_halfspace,
    _block_load,
    _block_medium,
    _coldiag,
    _cos_sin,
    _exp_neg,
    _get,
    _inv2,
    _layer_arrays,
    _mul,
    _neg,
    _psv_layer_e,
    _put,
)
from .layers import SoilProfile

_JIT = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")

# per layer and block: the media slots of the kernel's work array (μ, k_s², ν_p, ν_s, E_p, E_s:
# contiguous from _MU, 12 real slots) and the condensed map T (4 complex: 8 real slots)
_MEDIA = np.uint64(12 * BLOCK)
_T = _MEDIA
_LAYER = np.uint64(20 * BLOCK)
_S_MU, _S_KS2, _S_NUP, _S_NUS, _S_EP, _S_ES = (np.uint64(2 * s * BLOCK) for s in range(6))
_T0, _T1, _T2, _T3 = (np.uint64(12 * BLOCK + 2 * s * BLOCK) for s in range(4))
# per block: the surface-down displacement (u0, u1) and the layer's wave amplitudes a, b
_U0, _U1 = (np.uint64(2 * s * BLOCK) for s in range(2))
_A0, _A1, _B0, _B1 = (np.uint64(2 * s * BLOCK) for s in range(4))


@njit(**_JIT)
def _condense_layer(nb: np.uint64, W: np.ndarray, S: np.ndarray, s0: np.uint64) -> None:
    """One layer's condensation step for a block (``kernel._block_layer`` without the SH and
    pivot parts), keeping its map T_j = −(K_bb + K_below)⁻¹K_bt at ``S[s0 + _T…]``."""
    for p in range(nb):
        kk = W[_K + p]
        Ktt, Ktb, _, _, _, _, _ = _psv_layer_e(kk, _get(W, _NUP, p), _get(W, _NUS, p),
                                               _get(W, _MU, p), _get(W, _KS2, p),
                                               _get(W, _EP, p), _get(W, _ES, p))
        Kbt = (Ktb[0], Ktb[2], Ktb[1], Ktb[3])
        Kbb = (Ktt[0], -Ktt[1], -Ktt[2], Ktt[3])
        P = _add(Kbb, (_get(W, _K11, p), _get(W, _K12, p), _get(W, _K21, p), _get(W, _K22, p)))
        Tj = _neg(_mul(_inv2(P[0], P[1], P[2], P[3]), Kbt))
        K = _add(Ktt, _mul(Ktb, Tj))
        _put(W, _K11, p, K[0])
        _put(W, _K12, p, K[1])
        _put(W, _K21, p, K[2])
        _put(W, _K22, p, K[3])
        _put(S, s0 + _T0, p, Tj[0])
        _put(S, s0 + _T1, p, Tj[1])
        _put(S, s0 + _T2, p, Tj[2])
        _put(S, s0 + _T3, p, Tj[3])


@njit(**_JIT)
def _amplitudes(nb: np.uint64, last: bool, W: np.ndarray, S: np.ndarray, s0: np.uint64,
                U: np.ndarray, AB: np.ndarray) -> None:
    """A layer's wave amplitudes for a block from its top displacement U (then U ← its bottom
    displacement): b = C⁻¹(U_bot − G·U_top), a = A⁻¹(U_top − B·E·b) as in ``kernel._point``;
    the half-space: a = A⁻¹U_top, b = 0."""
    for p in range(nb):
        kk = W[_K + p]
        nup, nus = _get(S, s0 + _S_NUP, p), _get(S, s0 + _S_NUS, p)
        u0, u1 = _get(U, _U0, p), _get(U, _U1, p)
        A, B = _basis(kk, nup, nus)
        Ainv = _inv2(A[0], A[1], A[2], A[3])
        if last:
            a0 = Ainv[0] * u0 + Ainv[1] * u1
            a1 = Ainv[2] * u0 + Ainv[3] * u1
            b0 = 0j
            b1 = 0j
        else:
            Ep, Es = _get(S, s0 + _S_EP, p), _get(S, s0 + _S_ES, p)
            BE = _coldiag(B, Ep, Es)
            G = _mul(_coldiag(A, Ep, Es), Ainv)
            C = _add(B, _neg(_mul(G, BE)))
            Cinv = _inv2(C[0], C[1], C[2], C[3])
            t0, t1 = _get(S, s0 + _T0, p), _get(S, s0 + _T1, p)
            t2, t3 = _get(S, s0 + _T2, p), _get(S, s0 + _T3, p)
            v0, v1 = t0 * u0 + t1 * u1, t2 * u0 + t3 * u1
            r0 = v0 - (G[0] * u0 + G[1] * u1)
            r1 = v1 - (G[2] * u0 + G[3] * u1)
            b0 = Cinv[0] * r0 + Cinv[1] * r1
            b1 = Cinv[2] * r0 + Cinv[3] * r1
            e0 = BE[0] * b0 + BE[1] * b1
            e1 = BE[2] * b0 + BE[3] * b1
            a0 = Ainv[0] * (u0 - e0) + Ainv[1] * (u1 - e1)
            a1 = Ainv[2] * (u0 - e0) + Ainv[3] * (u1 - e1)
            _put(U, _U0, p, v0)
            _put(U, _U1, p, v1)
        _put(AB, _A0, p, a0)
        _put(AB, _A1, p, a1)
        _put(AB, _B0, p, b0)
        _put(AB, _B1, p, b1)


@njit(**_JIT)
def _decay(nu_re: float, nu_im: float, x: float) -> complex:
    """exp(−ν·x) for ν = ``nu_re`` + i ``nu_im`` (1/m) and x ≥ 0 (m), by the kernel's
    branch-free exponential and cos/sin series (valid while |ν_im·x| ≤ ``_TRIG_ARG_MAX``)."""
    m = _exp_neg(nu_re * x)
    c, s = _cos_sin(nu_im * x)
    return complex(m * c, -m * s)


@njit(**_JIT)
def _fields_at(nb: np.uint64, last: bool, zeta: float, rest: float, W: np.ndarray,
               S: np.ndarray, s0: np.uint64, AB: np.ndarray, E: np.ndarray) -> None:
    """The fields (uz, ezz, ehh, grz) at ``zeta`` m below the layer's top (``rest`` = h − ζ
    above its bottom) for a block, into ``E`` (4 complex slots)."""
    for p in range(nb):
        nur, nui = S[s0 + _S_NUP + p], S[s0 + _S_NUP + _UB + p]
        nsr, nsi = S[s0 + _S_NUS + p], S[s0 + _S_NUS + _UB + p]
        dp = _decay(nur, nui, zeta) * _get(AB, _A0, p)
        ds = _decay(nsr, nsi, zeta) * _get(AB, _A1, p)
        if last:
            up = 0j
            us = 0j
        else:
            up = _decay(nur, nui, rest) * _get(AB, _B0, p)
            us = _decay(nsr, nsi, rest) * _get(AB, _B1, p)
        _put(E, np.uint64(0), p, dp)
        _put(E, np.uint64(2 * BLOCK), p, ds)
        _put(E, np.uint64(4 * BLOCK), p, up)
        _put(E, np.uint64(6 * BLOCK), p, us)
    for p in range(nb):      # rare: beyond the series' range, libm (as the kernel)
        nup, nus = _get(S, s0 + _S_NUP, p), _get(S, s0 + _S_NUS, p)
        if abs(nup.imag * zeta) > _TRIG_ARG_MAX or abs(nus.imag * zeta) > _TRIG_ARG_MAX or (
                not last and (abs(nup.imag * rest) > _TRIG_ARG_MAX
                              or abs(nus.imag * rest) > _TRIG_ARG_MAX)):
            _put(E, np.uint64(0), p, np.exp(-nup * zeta) * _get(AB, _A0, p))
            _put(E, np.uint64(2 * BLOCK), p, np.exp(-nus * zeta) * _get(AB, _A1, p))
            if not last:
                _put(E, np.uint64(4 * BLOCK), p, np.exp(-nup * rest) * _get(AB, _B0, p))
                _put(E, np.uint64(6 * BLOCK), p, np.exp(-nus * rest) * _get(AB, _B1, p))


@njit(**_JIT)
def _write_fields(nb: np.uint64, i0: int, iz: int, W: np.ndarray, S: np.ndarray,
                  s0: np.uint64, E: np.ndarray, out: np.ndarray) -> None:
    """(uz, ezz, ehh, grz) from the four wave terms ``E`` of :func:`_fields_at` into
    ``out[:, iz, i0 + p]`` (``kernel._point``'s DEPTH expressions)."""
    for p in range(nb):
        kk = W[_K + p]
        nup, nus = _get(S, s0 + _S_NUP, p), _get(S, s0 + _S_NUS, p)
        A, B = _basis(kk, nup, nus)
        dp, ds = _get(E, np.uint64(0), p), _get(E, np.uint64(2 * BLOCK), p)
        up, us = _get(E, np.uint64(4 * BLOCK), p), _get(E, np.uint64(6 * BLOCK), p)
        x = A[0] * dp + A[1] * ds + B[0] * up + B[1] * us
        uz = A[2] * dp + A[3] * ds + B[2] * up + B[3] * us
        dx = -nup * (A[0] * dp - B[0] * up) - nus * (A[1] * ds - B[1] * us)
        duz = -nup * (A[2] * dp - B[2] * up) - nus * (A[3] * ds - B[3] * us)
        i = i0 + np.int64(p)
        out[0, iz, i] = uz
        out[1, iz, i] = duz
        out[2, iz, i] = -kk * x
        out[3, iz, i] = dx + kk * uz


@njit(**_JIT)
def _depth_fields(k: np.ndarray, w: np.ndarray, z: np.ndarray, layer_of: np.ndarray,
                  h: np.ndarray, mu0: np.ndarray, nu: np.ndarray, rho: np.ndarray,
                  eta: np.ndarray, viscous: bool, cs_max: float, out: np.ndarray) -> None:
    """(uz, ezz, ehh, grz) at the depths ``z`` (``layer_of``: each depth's layer index) for the
    points (``k`` > 0, Re ``w`` ≥ 0) into ``out`` (4, n_z, n_points), block by block."""
    n = h.size
    n_points = k.size
    top = np.zeros(n)
    for j in range(1, n):
        top[j] = top[j - 1] + h[j - 1]
    W = np.empty(_N_SLOTS * BLOCK)
    S = np.empty(n * 20 * BLOCK)
    U = np.empty(4 * BLOCK)
    AB = np.empty(8 * BLOCK)
    E = np.empty(8 * BLOCK)
    for i0 in range(0, n_points, BLOCK):
        nb = np.uint64(min(BLOCK, n_points - i0))
        _block_load(k, w, i0, nb, cs_max, W)
        for j in range(n - 1, -1, -1):
            _block_medium(nb, mu0[j], nu[j], rho[j], eta[j], h[j], j < n - 1, viscous, W)
            s0 = np.uint64(j) * _LAYER
            for q in range(_MEDIA):
                S[s0 + q] = W[_MU + q]
            if j == n - 1:
                _block_halfspace(nb, W)
            else:
                _condense_layer(nb, W, S, s0)
        for p in range(nb):          # the surface displacements for the unit vertical force
            F11, F12, F21, F22 = _inv2(_get(W, _K11, p), _get(W, _K12, p), _get(W, _K21, p),
                                       _get(W, _K22, p))
            _put(U, _U0, p, F12)
            _put(U, _U1, p, F22)
        iz = 0
        for j in range(n):
            last = j == n - 1
            s0 = np.uint64(j) * _LAYER
            _amplitudes(nb, last, W, S, s0, U, AB)
            while iz < z.size and layer_of[iz] == j:
                zeta = z[iz] - top[j]
                _fields_at(nb, last, zeta, h[j] - zeta, W, S, s0, AB, E)
                _write_fields(nb, i0, iz, W, S, s0, E, out)
                iz += 1


def depth_fields(profile: SoilProfile, k: np.ndarray, omega: np.ndarray,
                 z: np.ndarray) -> np.ndarray:
    """(uz, ezz, ehh, grz) (complex (4, n_z, n_points); m³/N, m²/N, m²/N, m²/N per unit downward
    vertical surface traction) at the depths ``z`` (m, ≥ 0, any order) for the 1-D points
    ``k`` (rad/m, > 0) and ``omega`` (rad/s, Re ω ≥ 0): the fields of
    :func:`rail_dyn.soil.kernel.soil_displacement` (``uz``, ``ezz``, ``ehh``, ``grz``) by the
    blocked evaluation of this module, counted in ``KERNEL_COUNTER``."""
    k = np.require(np.asarray(k, dtype=float).ravel(), float, _ARRAY_FLAGS)
    w = np.require(np.broadcast_to(np.asarray(omega, dtype=complex).ravel(), k.shape), complex,
                   _ARRAY_FLAGS)
    z = np.require(np.asarray(z, dtype=float).ravel(), float, _ARRAY_FLAGS)
    if k.size and not (np.all(k > 0) and np.all(w.real >= 0)):
        raise ValueError("depth_fields needs k > 0 and Re omega >= 0")
    if z.size and (not np.all(np.isfinite(z)) or z.min() < 0):
        raise ValueError("depths z must be finite and >= 0 m")
    h, mu0, nu, rho, eta = _layer_arrays(profile)
    order = np.argsort(z, kind="stable")
    zs = np.ascontiguousarray(z[order])
    # a depth on an interface belongs to the layer above (as kernel._point)
    bottoms = np.cumsum(h[:-1])
    layer_of = np.searchsorted(bottoms, zs, side="left").astype(np.int64)
    out = np.empty((4, z.size, k.size), dtype=complex)
    if z.size and k.size:
        _depth_fields(k, w, zs, layer_of, h, mu0, nu, rho, eta,
                      profile.damping == "hysteretic+viscous", profile.cs_max, out)
        if np.any(np.diff(order) != 1):
            out[:, order] = out.copy()
    KERNEL_COUNTER.add(k.size)
    return out


def warm_up() -> float:
    """Load (or, on a checkout's first run, compile and cache: ~5–10 s) the compiled driver by
    one tiny call, as :func:`rail_dyn.soil.kernel.warm_up`; returns the seconds it took."""
    import time

    from .layers import Layer

    t0 = time.perf_counter()
    p = SoilProfile([Layer(1.0, 1e7, 0.3, 1800.0, 0.05), Layer(None, 1e8, 0.3, 2000.0, 0.05)])
    depth_fields(p, np.array([0.1, 0.2]), np.array([10.0, 20.0]), np.array([0.0, 1.5]))
    return time.perf_counter() - t0


__all__ = ["depth_fields", "warm_up"]
