"""The lateral transform of the soil's surface Green's function: from the track's centre line
to a receiver at distance y, reusing the cached moving-solver table (no kernel evaluation).

A line load q̂(k_x) moving at speed v, spread across the track with the coupling's load profile
B(k_x, k_y), gives the vertical surface displacement (downward, m, per unit wavenumber in x)

    û_z(k_x, y) = U(k_x, y)·q̂(k_x),
    U(k_x, y) = (1/2π) ∫ G_zz(√(k_x²+k_y²), ω) B(k_x, k_y) e^{i k_y y} dk_y
              = (1/π) ∫_0^∞ G_zz B cos(k_y y) dk_y,              ω = −k_x v,            (m²/N)

with B = exp(−(k_x²+k_y²)σ²/2) for ``bell`` and exp(−k_y²σ²/2) for ``width`` (DESIGN §2.2,
issue 12). At y = 0 with the bell, U is the moving solver's strip flexibility F_zz.

Slowness form. With k = ω·s, k_x = ω·σ_v (σ_v = 1/v, the ray's slowness) and the lateral
slowness p = √(s² − σ_v²) (k_y = ω·p, dk_y = ω dp):

    U(k_x, y) = (ω/π) ∫_0^∞ g(ω, s(p)) cos(ω y p) dp,      g = G_zz(ωs, ω)·B.

g is what :func:`rail_dyn.soil.green.moving_table` caches on its fixed slowness grid s_j
(for ``width`` the table holds G·e^{−k²σ²}; the factor e^{k²σ²/2}·e^{k_x²σ²/2} turns it into
G·B). For every wavenumber of the moving solver's grid, ω·g is interpolated linearly in log ω
between the table's frequency rows at fixed s (at fixed slowness the poles do not move, so this
is smooth — the same premise as the table's own ray interpolation), the nodes are mapped to
p_j = √(s_j² − σ_v²) (plus p = 0, g interpolated at s = σ_v), and the p-integral is done by
**Filon's product rule**: g linear between nodes, the cosine integrated exactly
(∫ (linear)·cos(a p) dp in closed form, a Taylor series for |a Δp| < 0.2), so any y·k_y is
exact for piecewise-linear g and the cost does not grow with y. The node phases e^{i a p_j} for
successive equally spaced y are advanced by one complex multiplication (a recurrence), so a grid
of receivers costs about one multiply–add per table entry and receiver.

Time/space convention: fields ∝ exp(+i(ωt + k_x x + k_y y)); X(−k_x, −ω) = conj X(k_x, ω): the
table holds ω > 0 (k_x < 0 on the ray); the solver's grid k_x > 0 takes the conjugate.

Written by hand (numba) because no library provides a Filon rule on non-uniform nodes for
many frequencies at once; ``nogil`` and serial so that dashboard threads can call it together.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..soil.green import KernelTable

SERIES_THETA = 0.2
"""|a·Δp| below which Filon's weights are summed from their Taylor series (no cancellation)."""
_N_SERIES = 10
_Y_STEP_TOL = 1e-12
_MAX_SUB = 8


def _series_coefficients(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Taylor coefficients of φ0(θ) = ∫_0^1 (1−t)e^{iθt}dt and φ1(θ) = ∫_0^1 t e^{iθt}dt in
    powers of (iθ): 1/(k!(k+1)(k+2)) and 1/(k!(k+2))."""
    k = np.arange(n)
    fact = np.array([math.factorial(int(i)) for i in k], dtype=float)
    return 1.0 / (fact * (k + 1) * (k + 2)), 1.0 / (fact * (k + 2))


_C0, _C1 = _series_coefficients(_N_SERIES)


@numba.njit(cache=True, nogil=True)
def _n_sub(pa: float, pb: float) -> int:  # pragma: no cover - compiled
    """Pieces for the segment [pa, pb] of p: 8 from p = 0, else ⌈4Δp/pa⌉ (≤ 8)."""
    if pa <= 0.0:
        return _MAX_SUB
    return min(_MAX_SUB, max(1, int(math.ceil(4.0 * (pb - pa) / pa))))


@numba.njit(cache=True, nogil=True)
def _filon_rows(omega: np.ndarray, m_idx: np.ndarray, t_w: np.ndarray, j_end: np.ndarray,
                tab: np.ndarray, tab_omega: np.ndarray, s: np.ndarray, j0: int, frac0: float,
                p: np.ndarray, sig_v: float, y: np.ndarray, width_sigma: float, c0: np.ndarray,
                c1: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out[n, i] = (1/π)∫_0^∞ ω_n g_n(p) cos(ω_n y_i p) dp for each grid row n (module doc).

    omega (n_rows,) rad/s > 0; row n interpolates the table rows m_idx[n], m_idx[n]+1 with
    weight t_w[n] (linear in log ω); nodes j0 … j_end[n]−1 of the slowness grid plus p = 0
    (g at s = σ_v: the fraction frac0 between s[j0−1] and s[j0]); y sorted ascending, ≥ 0.
    Filon weights of segment [p_q, p_q+1] (h = Δp, θ = a h, z = e^{iap}):
    w1 = h·Re(z_q φ1(θ)), w0 = h·Re(z_q φ0(θ)); closed form
    w1 = h(Im z_q+1 + (Re z_q+1 − Re z_q)/θ)/θ, w0 = h(Im z_q+1 − Im z_q)/θ − w1.
    """
    n_rows = omega.size
    ny = y.size
    ns = c0.size
    scale = 0.0
    for i in range(ny):
        scale = max(scale, abs(y[i]))
    for n in range(n_rows):
        w = omega[n]
        m = m_idx[n]
        t = t_w[n]
        L = j_end[n] - j0 + 1
        if L < 2:
            for i in range(ny):
                out[n, i] = 0.0
            continue
        wa = tab_omega[m]
        wb = tab_omega[m + 1]
        gr0 = np.empty(L)
        gi0 = np.empty(L)
        p0 = np.empty(L)
        s0 = np.empty(L)
        for q in range(L):
            j = j0 + q - 1          # q = 0 uses j0 − 1 (the point below σ_v) for the interpolation
            fa = (1.0 - t) * wa
            fb = t * wb
            if width_sigma > 0.0:
                fa *= math.exp(0.5 * (wa * s[j] * width_sigma) ** 2)
                fb *= math.exp(0.5 * (wb * s[j] * width_sigma) ** 2)
            val = fa * tab[m, j] + fb * tab[m + 1, j]
            gr0[q] = val.real
            gi0[q] = val.imag
            p0[q] = p[j] if q > 0 else 0.0
            s0[q] = s[j] if q > 0 else sig_v
        gr0[0] += frac0 * (gr0[1] - gr0[0])
        gi0[0] += frac0 * (gi0[1] - gi0[0])
        # g is linear in s between the table's nodes, but s(p) = √(p² + σ_v²) is far from
        # linear where p ≲ Δp (the first segments above s = σ_v, where a pole sits at v ≈ c_R):
        # split those segments (relative curvature error ≈ Δp/(8p) ≤ 1/32 per piece)
        total = 1
        for q in range(L - 1):
            total += _n_sub(p0[q], p0[q + 1])
        gr = np.empty(total)
        gi = np.empty(total)
        pn = np.empty(total)
        c = 0
        for q in range(L - 1):
            ns_q = _n_sub(p0[q], p0[q + 1])
            for r in range(ns_q):
                pp = p0[q] + (p0[q + 1] - p0[q]) * r / ns_q
                f = 0.0
                if r > 0:
                    f = (math.sqrt(pp * pp + sig_v * sig_v) - s0[q]) / (s0[q + 1] - s0[q])
                gr[c] = gr0[q] + f * (gr0[q + 1] - gr0[q])
                gi[c] = gi0[q] + f * (gi0[q + 1] - gi0[q])
                pn[c] = pp
                c += 1
        gr[c] = gr0[L - 1]
        gi[c] = gi0[L - 1]
        pn[c] = p0[L - 1]
        L = total
        zr = np.empty(L)
        zi = np.empty(L)
        sr = np.empty(L)
        si = np.empty(L)
        dy_prev = -1.0
        for i in range(ny):
            a = w * y[i]
            if i == 0:
                for q in range(L):
                    zr[q] = math.cos(a * pn[q])
                    zi[q] = math.sin(a * pn[q])
            else:
                dy = y[i] - y[i - 1]
                if abs(dy - dy_prev) > _Y_STEP_TOL * scale:
                    for q in range(L):
                        sr[q] = math.cos(w * dy * pn[q])
                        si[q] = math.sin(w * dy * pn[q])
                    dy_prev = dy
                for q in range(L):
                    r = zr[q] * sr[q] - zi[q] * si[q]
                    zi[q] = zr[q] * si[q] + zi[q] * sr[q]
                    zr[q] = r
            acc_r = 0.0
            acc_i = 0.0
            for q in range(L - 1):
                h = pn[q + 1] - pn[q]
                th = a * h
                if th < SERIES_THETA:
                    # Horner in x = −θ² on the even (real) and odd (imaginary) powers of iθ
                    x = -th * th
                    f0r = 0.0
                    f0i = 0.0
                    f1r = 0.0
                    f1i = 0.0
                    for k in range(ns - 2 + (ns % 2), -1, -2):
                        f0r = f0r * x + c0[k]
                        f1r = f1r * x + c1[k]
                    for k in range(ns - 1 - (ns % 2), 0, -2):
                        f0i = f0i * x + c0[k]
                        f1i = f1i * x + c1[k]
                    f0i *= th
                    f1i *= th
                    w0 = h * (zr[q] * f0r - zi[q] * f0i)
                    w1 = h * (zr[q] * f1r - zi[q] * f1i)
                else:
                    inv = 1.0 / th
                    w1 = h * (zi[q + 1] + (zr[q + 1] - zr[q]) * inv) * inv
                    w0 = h * (zi[q + 1] - zi[q]) * inv - w1
                acc_r += gr[q] * w0 + gr[q + 1] * w1
                acc_i += gi[q] * w0 + gi[q + 1] * w1
            out[n, i] = complex(acc_r, acc_i) / math.pi


def lateral_transfer(table: KernelTable, speed: float, kx: np.ndarray, y: np.ndarray, *,
                     coupling: str, sigma: float, component: str = "zz") -> np.ndarray:
    """U(k_x, y) on the solver's wavenumbers ``kx`` (> 0, rad/m) for distances ``y`` (≥ 0, m,
    sorted ascending), from the cached moving ``table`` (:class:`~rail_dyn.soil.green.KernelTable`).

    ``component="zz"``: vertical displacement per unit vertical line load (m²/N, downward per
    downward). ``"zx"``: vertical displacement per unit longitudinal line load,
    G_zx = −i·G_rz·k_x/k (green.py conventions). Returns complex (len(kx), len(y)); 0 where
    |k_x| exceeds the table's coupling cut-off. No kernel evaluation.
    """
    kx = np.asarray(kx, dtype=float)
    y = np.ascontiguousarray(y, dtype=float)
    v = float(speed)
    sig_v = 1.0 / v
    s = table.s
    omega = kx * v                                       # |ω| on the ray
    live = (kx <= table.k_max) & (omega <= table.omega[-1])
    out = np.zeros((kx.size, y.size), dtype=complex)
    rows = np.flatnonzero(live)
    if rows.size == 0 or y.size == 0:
        return out
    w_rows = np.maximum(omega[rows], table.omega[0])
    lw = np.log(table.omega)
    m_idx = np.clip(np.searchsorted(lw, np.log(w_rows), side="right") - 1, 0, lw.size - 2)
    t_w = (np.log(w_rows) - lw[m_idx]) / (lw[m_idx + 1] - lw[m_idx])
    j0 = int(np.searchsorted(s, sig_v, side="right"))     # first node with s > σ_v
    if j0 >= s.size:
        return out
    frac0 = (sig_v - s[j0 - 1]) / (s[j0] - s[j0 - 1])
    p = np.sqrt(np.maximum(s * s - sig_v * sig_v, 0.0))
    # row m (the lower frequency) has the longer live range: k = ω_m s ≤ k_max
    j_end = np.minimum(np.searchsorted(s, table.k_max / table.omega[m_idx], side="right") + 1,
                       s.size).astype(np.int64)
    if component == "zz":
        tab = table.zz
    elif component == "zx":
        # on the table's ray (ω > 0, k_x = −ω/v < 0): G_zx = −i rz k_x/k = +i rz σ_v/s
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(s > 0, sig_v / np.where(s > 0, s, 1.0), 0.0)
        tab = 1j * table.rz * ratio[None, :]
    else:
        raise ValueError(f"component must be 'zz' or 'zx', got {component!r}")
    width_sigma = float(sigma) if coupling == "width" else 0.0
    res = np.empty((rows.size, y.size), dtype=complex)
    _filon_rows(w_rows, m_idx.astype(np.int64), t_w, j_end, np.ascontiguousarray(tab),
                table.omega, s, j0, float(frac0), p, sig_v, y, width_sigma, _C0, _C1, res)
    if coupling == "width":
        res *= np.exp(0.5 * (kx[rows] * sigma) ** 2)[:, None]   # B's e^{+k_x²σ²/2}
    # grid k_x > 0 ⇒ ω = −k_x v < 0: the conjugate of the table's (ω > 0) value
    out[rows] = np.conj(res)
    return out


__all__ = ["SERIES_THETA", "lateral_transfer"]
