"""Wavenumber / moving-frame grids of the moving solver, and the rule that chooses them.

The moving solver evaluates the steady-state profile (Sheng et al. 1999)

    w(x′) = (1/2π) ∫ H(k) P̂(k) e^{i k x′} dk  =  (1/π) Re ∫₀^∞ H(k) P̂(k) e^{i k x′} dk

(conjugate symmetry H(−k, −ω) = conj H(k, ω), P̂ the transform of real loads) by the discrete
sum over the **half-cell shifted** wavenumbers k_n = (n + ½)·Δk, n = 0 … N/2 − 1, Δk = 2π/L, on
the moving-frame samples x′_j = x₀ + j·Δx, Δx = L/N:

    w(x′_j) ≈ (2/Δx)·Re[ e^{iπj/N} · IFFT_N(Z)_j ],   Z_n = H(k_n) P̂(k_n) e^{i k_n x₀}.

Why the half-cell shift: a beam on a half-space has F_zz(k) ~ ln(1/|k|) as k → 0 (the 3-D
half-space under a line of finite length: a 1/|x| tail in x), so k = 0 must not be a grid point.
The shifted grid makes the discrete solution the *anti-periodic* continuation
w_L(x) = Σ_m (−1)^m w(x + mL): the images alternate in sign, the sum converges even for 1/|x| tails,
and the leading error at the train is ≈ −2·w(L) (a near-uniform offset: it cancels to first order
in the peak-to-peak value; Winkler and damped waves decay exponentially, so it is exponentially
small there).

The rule (:func:`choose_grid`), from the receptance itself so it works for every track model:

1. **k_max** (hence Δx = π/k_max): the smallest k beyond which the neglected tail of the
   inverse transform is below ``TAIL_TOL`` (1e-4) of the response. Beyond the soil's band H
   falls like 1/(EI k⁴), and ∫_{k_c}^∞|H|dk ≈ |H(k_c)|·k_c/3; k_c is the smallest probe
   wavenumber with |H(k)|·k/3 ≤ TAIL_TOL·∫₀^∞|H|dk for all larger k. H is evaluated once per
   window on its wavenumbers (n+½)·2π/L up to π/``DX_MIN``; every power-of-two grid on that
   window uses a prefix of them, so choosing Δx costs no second soil evaluation.
   Δx is also at most λ_rel/``PPW_AUTO`` (12 points on the shortest wavelength 2π/k_rel at which
   |H| is still 1 % of its maximum), which keeps the sampled extremes accurate (parabolic
   refinement in :class:`~rail_dyn.results.Result`) when H falls off faster than 1/k⁴ (the bell
   coupling cuts the soil off beyond ~5/σ rad/m, where the rail is held and H → 0).
2. **window L** = train length + margins in front and behind. The margin is
   max(``min_margin``, ``N_DECAY``·ℓ_d): ``min_margin`` = 25 m on a Winkler bed (exponential decay)
   and 600 m on a soil profile (1/|x| static tail, error ≈ 2·w(L)); ℓ_d = 2/FWHM is the decay
   length of the sharpest resonance of |H(k)| on the speed line (a Lorentzian peak of full width
   at half power FWHM decays as exp(−FWHM·|x|/2)); ``N_DECAY`` = 8 keeps the wrap-around below
   e^{−8} ≈ 3e-4 of the wave amplitude. The window is doubled (≤ ``MAX_DOUBLINGS`` times, up to
   ``MAX_WINDOW``) while the resonance is narrower than 4 Δk (unresolved); a longer window keeps
   the spacing chosen on the first one.
3. N = the next power of two ≥ L/Δx_rule, Δx = L/N; the train sits in the middle of the window
   and x₀ is a multiple of Δx so the leading axle (x′ = 0) is a grid point.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

TAIL_TOL = 1e-4
DX_MIN = 0.1
"""Finest spacing the rule may choose, m (k ≤ π/DX_MIN ≈ 31 rad/m is evaluated once per window)."""
N_DECAY = 8.0
MIN_MARGIN_WINKLER = 25.0
MIN_MARGIN_SOIL = 600.0
MAX_DOUBLINGS = 6
MAX_WINDOW = 20000.0
"""Longest window the rule grows to, m (beyond it the solver warns that Δk is too coarse)."""
MAX_N = 2**18
PPW_MIN = 6.0
"""Fewest grid points per relevant wavelength before the solver warns."""
PPW_AUTO = 12.0
"""Points per relevant wavelength (2π/k at which |H| falls to 1 % of its maximum) of the rule."""


@dataclass(frozen=True)
class MovingGrid:
    """Moving-frame sampling: ``n`` points (power of two), spacing ``dx`` (m), first sample ``x0``
    (m, a multiple of dx; the train occupies x′ ∈ [−train length, 0])."""

    n: int
    dx: float
    x0: float

    @property
    def length(self) -> float:
        """Window L = n·dx, m (the period of the anti-periodic continuation is 2L)."""
        return self.n * self.dx

    @property
    def dk(self) -> float:
        """Wavenumber step 2π/L, rad/m."""
        return 2.0 * math.pi / self.length

    @property
    def k(self) -> np.ndarray:
        """Positive half-cell-shifted wavenumbers (n+½)Δk, n = 0 … N/2−1, rad/m."""
        return (np.arange(self.n // 2) + 0.5) * self.dk

    @property
    def x(self) -> np.ndarray:
        """Moving-frame positions x₀ + jΔx, m."""
        return self.x0 + np.arange(self.n) * self.dx

    @property
    def k_max(self) -> float:
        return self.k[-1]


def centred_grid(train_length: float, length: float, n: int) -> MovingGrid:
    """``n`` samples over a window of ``length`` m (Δx = length/n) with the train
    (x′ ∈ [−train_length, 0]) in the middle; x₀ is a multiple of Δx."""
    dx = float(length) / int(n)
    back = math.ceil((0.5 * train_length + 0.5 * length) / dx)
    return MovingGrid(n=int(n), dx=dx, x0=-back * dx)


def window_wavenumbers(length: float, k_cap: float) -> np.ndarray:
    """(n+½)·2π/length for every n with k ≤ ``k_cap`` (rad/m): the positive wavenumbers of
    every grid on this window — a grid of N points uses the first N/2 of them."""
    dk = 2.0 * math.pi / float(length)
    return (np.arange(max(int(k_cap / dk), 4)) + 0.5) * dk


def power_of_two_at_least(x: float) -> int:
    """Smallest power of two ≥ x (at least 8, at most MAX_N)."""
    return min(1 << max(3, math.ceil(math.log2(max(x, 8.0)))), MAX_N)


def transform_profile(grid: MovingGrid, Y: np.ndarray) -> np.ndarray:
    """w(x′_j) from Y(k_n) = H·P̂ on ``grid.k`` (last axis), by one inverse FFT (module docstring).

    ``Y`` may be batched: shape (..., N/2) → (..., N)."""
    n = grid.n
    shift, half_cell = _phase_factors(grid)
    Z = np.zeros(Y.shape[:-1] + (n,), dtype=complex)
    Z[..., : n // 2] = Y * shift
    out = np.fft.ifft(Z, axis=-1) * half_cell
    return (2.0 * n / grid.length) * out.real


@functools.lru_cache(maxsize=16)
def _phase_factors(grid: MovingGrid) -> tuple[np.ndarray, np.ndarray]:
    """exp(i k x₀) on ``grid.k`` and exp(iπj/N) of :func:`transform_profile` (read-only): the
    speeds of a sweep share a few grids, and these two complex exponentials of N/2 and N
    points cost more than the FFT between them."""
    shift = np.exp(1j * grid.k * grid.x0)
    half_cell = np.exp(1j * np.pi * np.arange(grid.n) / grid.n)
    shift.setflags(write=False)
    half_cell.setflags(write=False)
    return shift, half_cell


def tail_cutoff(k: np.ndarray, H_abs: np.ndarray, tol: float = TAIL_TOL) -> float:
    """Smallest k_c (rad/m) of the log-spaced probe ``k`` beyond which
    |H(k)|·k/3 ≤ tol·∫₀^∞|H|dk everywhere (rule 1 of the module docstring)."""
    return float(tail_cutoffs(k, np.asarray(H_abs)[None, :], tol)[0])


def tail_cutoffs(k: np.ndarray, H_abs: np.ndarray, tol: float = TAIL_TOL) -> np.ndarray:
    """:func:`tail_cutoff` of every row of ``H_abs`` (n_rows, k.size) on the common ``k``, rad/m
    (a batched moving solve: one speed per row)."""
    total = np.trapezoid(H_abs, k, axis=-1) + H_abs[:, 0] * k[0]  # [0, k0] with H ≈ H(k0)
    bad = H_abs * k / 3.0 > tol * total[:, None]
    last = k.size - 1 - np.argmax(bad[:, ::-1], axis=1)
    i = np.minimum(last + 1, k.size - 1)
    return np.where(bad.any(axis=1), k[i], k[0])


def resonance_width(k: np.ndarray, H_abs: np.ndarray) -> tuple[float, float]:
    """(k_peak, FWHM) of the largest peak of |H(k)| on the uniform grid ``k`` (rad/m): the full
    width at half power, |H| ≥ max/√2. A peak at the first sample (quasi-static response) is
    treated as an even function of k (width = 2 × the right half-width)."""
    k_pk, width = resonance_widths(k, np.asarray(H_abs)[None, :])
    return float(k_pk[0]), float(width[0])


def resonance_widths(k: np.ndarray, H_abs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`resonance_width` of every row of ``H_abs`` (n_rows, k.size): arrays (k_peak,
    FWHM), rad/m. The half-power run is the contiguous run of samples ≥ max/√2 around the
    maximum (it ends at the first sample below the level on either side)."""
    n = k.size
    i = np.argmax(H_abs, axis=1)
    level = H_abs[np.arange(H_abs.shape[0]), i] / math.sqrt(2.0)
    below = H_abs < level[:, None]
    cols = np.arange(n)[None, :]
    after = below & (cols > i[:, None])
    right = np.where(after.any(axis=1), np.argmax(after, axis=1) - 1, n - 1)
    before = below & (cols < i[:, None])
    left = np.where(before.any(axis=1), n - np.argmax(before[:, ::-1], axis=1), 0)
    dk = k[1] - k[0]
    width = np.where((left == 0) & (i <= 1), 2.0 * (k[right] - 0.0 + 0.5 * dk),
                     (right - left + 1) * dk)
    return k[i], width


def relevant_wavelength(k: np.ndarray, H_abs: np.ndarray, level: float = 0.01) -> float:
    """2π/k_rel, m: k_rel is the largest k at which |H| is still ≥ ``level``·max|H| — the
    shortest wavelength carrying a noticeable part of the response."""
    return float(relevant_wavelengths(k, np.asarray(H_abs)[None, :], level)[0])


def relevant_wavelengths(k: np.ndarray, H_abs: np.ndarray, level: float = 0.01) -> np.ndarray:
    """:func:`relevant_wavelength` of every row of ``H_abs`` (n_rows, k.size), m."""
    above = H_abs >= level * H_abs.max(axis=1, keepdims=True)
    last = k.size - 1 - np.argmax(above[:, ::-1], axis=1)
    return 2.0 * math.pi / k[last]
