"""The seed's finite-track solver (Article I §3; DESIGN §2.4).

A finite track of ``n_elements`` × ``dx`` (default 500 × 0.67 m = 335 m) carries a train at
speed v that enters at the left end (``start="entering"``: leading axle at x = 0 at t = 0; or
``start="on_track"``: the whole train on the first 109 m at t = 0, Article II) and runs until its
last axle has left the model. Procedure:

1. **Loads.** Time step dt ≤ dx/(4v) (the train crosses one element in at least four steps; dt is
   chosen as T/n_fft with n_fft a power of two, so that also f_max stays below Nyquist). Each
   axle load P is distributed to the rail DOFs of its element by the cubic Hermite shape
   functions (nodal forces and moments P·N(ξ)). **Smooth entry and exit**: within ``ramp`` m of
   either end (default DEVELOPMENT_LENGTH = 60 m, the distance the observation range keeps from
   the ends) the load rises as P·sin²(πd/2·ramp). A load appearing abruptly at the free end
   excites free waves near the track's cut-off frequency which, on a lightly damped foundation,
   run far along the track: on a Winkler bed with beam loss 0.001 they raise the peak at
   201–235 m by 6 % (0.3 v_cr) and the peak-to-peak by 30 %; with the ramp both agree with the
   steady state to < 0.1 %. The steady state inside the observation range is unchanged.
2. **Window.** T = :func:`finite_window` (duration + ``tail``): the smallest rung of the ladder
   2^k ∪ 3·2^k s (…, 8, 12, 16, 24, 32 s) ≥ the passage time (session 11; until then powers of
   two only, :func:`rail_dyn.soil.green.ladder_window`: at 200 km/h 16 s instead of 12 s, a
   third more frequencies). Its frequencies ω_m = 2π m/T (m = 0..⌊f_max·T⌋) lie on a fixed
   ladder, so runs at different speeds share one cached soil table. **Exponential
   window** (Kausel & Roësset 1992): the FFT makes every history periodic in T, so what has not
   died out by T wraps around into the start of the window. The system is therefore solved at
   the complex frequencies ω_m − iε — the transform of the histories multiplied by e^{−εt} —
   and the inverse transform is multiplied by e^{+εt}; the n-th periodic image is then scaled
   by e^{−nεT}. **Default policy** (``decay=None``): on a Winkler bed ε = ln(201)/T
   (:func:`window_decay`), which keeps the images below 0.5 % of the peak even for an undamped
   free oscillation, so no tail is needed (``tail`` default 0; the closed-form beam tests need
   it: beam loss 0.001 at 0.3/0.5/0.8 v_cr within 2 %). On a layered soil the mild window
   ε = ln(SOIL_WINDOW_GAIN)/T = ln 3/T (on the 3·2^k rungs ln(SHORT_RUNG_GAIN)/T = ln 6/T:
   :func:`soil_window_gain`) with a DEFAULT_TAIL = 2 s tail, and the image check: if
   the window residual (what is left over the last 1/16 of the window × e^{−εT}) exceeds
   IMAGE_TOL = 0.5 %, the run is repeated once on the next power-of-two window (2T, or 4T/3
   from a 3·2^k rung). Why: the soil's hysteretic
   loss (1 + iη sign Re ω) has no causal continuation to ω − iε, and the window's e^{εt}
   amplifies that non-causal error late in the window — up to ×201 with the strong window,
   ×3 with the mild one; a soil radiates, so its free response decays and a tail (not a
   strong ε) removes the wrap-around. Measured (X2000, Model 1 preset, default 335 m mesh,
   f_max 30 Hz; finite p2p / moving p2p − 1; load ≈ 6 on 2 cores):

   ========================  ======================  ======================  ================
   case                      strong, tail 0           e^{εT} = 11, tail 0      mild (default)
   ========================  ======================  ======================  ================
   Ledsgaard 70 km/h         +3.6 % (uplift 0.15 mm,  +0.72 %                 +0.36 % (0.0125
                             moving 0.011; growth                             mm), T = 32 s
                             warning), T = 32 s
   Ledsgaard 200 km/h        −1.7 %, residual 0.15 %  residual 2.8 %:         −1.6 %, residual
                             T = 8 s                  WrapAroundWarning       0.24 %, T = 16 s
   clay 0.3 c_R              trough +1.0 %            trough +1.2 % (2 s      +0.87 %, trough
                                                      tail)                   +0.92 %, T = 32 s
   ========================  ======================  ======================  ================

   (200 km/h: −1.6 % is the 335 m model's run-in, the same for every window.) e^{εT} = 3 with
   a tail to T = 64 s on the clay is worse (+1.16 %: the amplified error grows ×7.6 over the
   late segments), so the second pass is kept for a window that ends while the track still
   rings (200 km/h with ``tail=0``: residual 10 % → T = 16 s), not made the default. Cost
   (warm soil table, same run, load ≈ 3–6 on 2 cores): the 2 s tail doubles T where the
   passage fills its power-of-two window — 200 km/h: T 8 → 16 s, 241 → 481 frequencies,
   3.8 → 10.6 s wall (2.0 → 5.6 s CPU); elsewhere it is free — 70 km/h: 22.8 + 2 s → 32 s
   either way, 13.6 s vs 13.4 s. A second pass adds the doubled window's run to the first.
   ``decay=0`` gives the plain FFT with a DEFAULT_TAIL s tail (the direct coupling solver:
   the clay run above was not done after 150 s, against 27 s with the mild window). A layered
   soil's nodal flexibility is evaluated at ω − iε too
   (:func:`rail_dyn.soil.green.nodal_flexibility` ``decay``; the hysteretic sign from Re ω).
   Runs with the same window T share one soil table.
3. **Per frequency.** The structure's dynamic stiffness K_b = K + i·sign(Re ω)·K_loss − ω²M
   (hysteretic loss K(1 + iα), banded, :mod:`rail_dyn.track.assembly`) is coupled to the soil
   flexibility G between the coupling points (Toeplitz, G_ij = zz[|i−j|], and for Models 2/3 the
   longitudinal xx and the odd xz; :func:`rail_dyn.soil.green.nodal_flexibility`) through the
   interface forces q on the soil (downward positive)::

       K_b u = f − B q,   Bᵀu = G q   ⇒   (G + Bᵀ K_b⁻¹ B) q = Bᵀ K_b⁻¹ f,   u = K_b⁻¹(f − B q)

   never a dense inverse of the global matrix. Default (``solver="iterative"``): GMRES on the
   interface forces q with the soil's Toeplitz product by FFT, the structure's by one banded LU
   solve, preconditioned by the infinite uniform track's circulant inverse
   (:mod:`rail_dyn.solvers.toeplitz_coupling`; 8–25 iterations per frequency on Ledsgaard,
   O(N log N) each). Per frequency (Ledsgaard 200 km/h, T = 16 s, 481 frequencies): Model 3
   is its banded LU and ~17 banded solves (zgbtrf/zgbtrs at 6513 DOFs, half-bandwidth 16);
   Models 1 and 2 are the FFT products and small banded solves, bound by memory traffic.
   ``solver="direct"`` (the reference, and the route on the real axis):
   K_b⁻¹f by one banded solve (scipy.linalg.solve_banded); the structure's flexibility
   Bᵀ K_b⁻¹ B between the coupling points (and to the rail) from the block-tridiagonal selected
   inverse of :mod:`rail_dyn.solvers.block_selected_inverse` (O(N²) per frequency, batched over
   blocks of frequencies; :func:`coupled_solve` is the equivalent many-right-hand-side banded
   route); then one dense solve of the size of the coupling DOFs. On the real axis
   (decay 0) the free structure is singular at ω = 0 (rigid-body modes), so there a small
   reference spring K_r is moved from the soil to the structure (Woodbury identity; exact):
   ((I − G K_r)⁻¹G + Bᵀ(K_b + B K_r Bᵀ)⁻¹B) q = Bᵀ(K_b + B K_r Bᵀ)⁻¹ f. At −iε it is not.
   A :class:`~rail_dyn.soil.winkler.WinklerFoundation` instead adds its spring matrix to K_b.
4. **Back to time.** Inverse real FFT (numpy.fft.irfft; conjugate symmetry holds at ω − iε
   too: X(−ω − iε) = conj X(ω − iε)), times e^{εt}, to the rail displacement history at every
   node; bins above f_max are zero.
5. **Self-check** (``res.diagnostics``, :class:`rail_dyn.results.FiniteDiagnostics`): the window
   residual (the periodic image of what is left at the window's end) and the difference of the
   observed peak-to-peak from the moving solver's steady state; a :class:`FiniteTrackWarning`
   subclass naming the cause when either exceeds 2 %; and (:class:`WindowGrowthWarning`,
   ``meta["late_growth"]``) growth of the response after the train has passed (the known
   limit of the exponential window on soil, step 2: with the strong window and an 8 s tail on
   the Article II clay at 0.3 c_R, T = 64 s, a spurious late uplift of 18 % of the peak).
   ``meta["window_passes"]`` (1 or 2) and ``meta["window_image"]`` record the window policy.

Signs: inside, z and loads point down (the soil's convention); the :class:`Result` reports the
rail displacement **upward positive** (one sign flip here). Peaks (Article II): the average over
the nodes inside ``observation`` (default 201–235 m) of each node's max and min.
"""

from __future__ import annotations

import contextlib
import math
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.fft
import scipy.linalg as sla
import scipy.sparse as sp

from ..results import FiniteDiagnostics, Result
from ..soil.green import NodalFlexibility
from ..soil.layers import SoilProfile
from ..soil.winkler import WinklerFoundation
from ..track.assembly import FiniteStructure, assemble, to_banded, winkler_matrix
from ..track.elements import hermite_shape_functions
from ..track.models import EulerBernoulliTrack, Model2Track, Model3Track
from ..trains import Train
from . import SolverInputError, check_speed

__all__ = ["simulate_finite", "FiniteTrackWarning", "TrackLengthWarning",
           "MeshResolutionWarning", "WrapAroundWarning", "SteadyStateWarning",
           "WindowGrowthWarning", "SOIL_WINDOW_GAIN", "SHORT_RUNG_GAIN", "soil_window_gain",
           "IMAGE_TOL",
           "DEVELOPMENT_LENGTH", "MIN_NODES_PER_WAVELENGTH", "FrequencyPlan", "frequency_plan",
           "window_decay", "finite_window", "coupled_solve", "load_spectrum", "shortest_wavelength",
           "START_CONDITIONS"]

DEVELOPMENT_LENGTH = 60.0
"""m: the observation range should be at least this far from both ends of the finite track for
the response to be fully developed (the seed observes 201–235 m of 335 m: ≥ 100 m from either
end; 60 m is a few decay lengths of the entry/exit transients on the Ledsgaard site)."""

MIN_NODES_PER_WAVELENGTH = 6
"""The shortest free bending wave of the track at f_max must span at least this many nodes
(λ/dx + 1 ≥ 6, i.e. five elements)."""

REGULARISATION = 1e-3
"""ω = 0 on the real axis (decay 0): reference spring K_r = REGULARISATION / G_ii moved from the
soil to the structure."""

IMAGE_TOL = 0.005
"""Bound on the periodic image of the response relative to its peak that fixes the default
exponential-window decay (:func:`window_decay`)."""

SOIL_WINDOW_GAIN = 3.0
"""e^{εT} of the default exponential window on a layered soil (ε = ln 3/T; on a Winkler bed and
with an explicit ``decay`` the strong window of :func:`window_decay`, e^{εT} = 201). Together
with the DEFAULT_TAIL and the image check (:func:`_window_image`; one second pass on the
doubled window if it fails) this keeps the periodic image < IMAGE_TOL while the non-causal
error of the soil's hysteretic loss at ω − iε is amplified at most ×3 (module docstring,
step 2, for the measured figures)."""

SHORT_RUNG_GAIN = 6.0
"""e^{εT} of the soil's mild window on the 3·2^k rungs of :func:`finite_window` (12 s, 24 s, …).
Such a window is 3/4 of the power-of-two one it replaces, so less of the free oscillation has
died out at its end: Ledsgaard, Model 1 preset, T = 12 s, the window residual with e^{εT} = 3 is
0.69 % at 200 km/h and 0.79 % at 180 km/h (each would take a second pass); with 5 it is 0.41 %
and 0.48 %, but 0.50 % at 190 km/h (the edge); with 6: 180 km/h 0.40 %, 190 km/h 0.41 %,
200 km/h 0.34 %, 165 km/h 0.16 %. The late-time amplification of the soil's non-causal error
(step 2) stays below the ×11 the module docstring's table found still acceptable. Measured
against the 16 s window (same run, e^{εT} = 6 on 12 s; peak-to-peak / trough / uplift relative
differences): 165 km/h 2.6e-5 / 7.2e-4 / 2.5e-3 (uplift 23 % of the p2p), 180 km/h 1.3e-4 /
2.1e-4 / 6.2e-4, 190 km/h 1.5e-4 / 2.3e-4 / 7.1e-4, 200 km/h 8.0e-5 / 3.4e-4 / 7.5e-4. With 5
(measured first): 250 km/h residual 0.34 %, 3e-5 / 2.8e-4 / 3.2e-4; 90 and 110 km/h (24 vs
32 s) 0.06 % and 0.11 %, p2p and trough within 1.1e-3, the uplift (there < 0.1 % of the p2p,
i.e. noise) by 30 % and 11 % of itself — 23 % and 18 % with e^{εT} = 3 on the 24 s window: so
tiny an uplift depends on the window either way. A speed whose 12 s residual still exceeds
IMAGE_TOL takes a second pass on 16 s (361 + 481 frequencies instead of the former 481).
200 km/h is tested in tests/solvers/test_finite_window.py."""

DEFAULT_TAIL = 2.0
"""s of padding after the passage on a layered soil at default settings (the mild window,
SOIL_WINDOW_GAIN) and when the exponential window is off (``decay=0``)."""

WINDOW_TOL = 0.02
"""FiniteTrackWarning when the window residual (the periodic image) exceeds this fraction."""

STEADY_TOL = 0.02
"""FiniteTrackWarning when the observed peak-to-peak differs from the moving solver's steady
state by more than this fraction."""

START_CONDITIONS = ("entering", "on_track")
ON_TRACK_LENGTH = 109.0
"""m: Article II places the whole X2000 train (108 m) on the first 109 m of track at t = 0."""

TAIL_FRACTION = 1.0 / 16.0
"""The window residual is measured over the last TAIL_FRACTION of the window."""


class FiniteTrackWarning(UserWarning):
    """Base class of the finite solver's warnings (each names its cause)."""


class TrackLengthWarning(FiniteTrackWarning):
    """The track is too short for the train or for a steady state at the observation range."""


class MeshResolutionWarning(FiniteTrackWarning):
    """f_max asks for waves the mesh does not resolve."""


class WrapAroundWarning(FiniteTrackWarning):
    """What is left at the end of the time window wraps around into the histories (> 2 %)."""


class SteadyStateWarning(FiniteTrackWarning):
    """The observed peak-to-peak differs from the moving solver's steady state by > 2 %."""


class WindowGrowthWarning(FiniteTrackWarning):
    """The exponentially windowed response grows after the train has passed (> 2 % of the peak
    and more than GROWTH_FACTOR × its late minimum): an error amplified by e^{εt}."""


GROWTH_FACTOR = 2.0
"""WindowGrowthWarning when the last 1/16 of the window holds more than this multiple of the
smallest 1/16-segment maximum after the train has passed the observed nodes. A physical response
decays there (the soil radiates, the track is damped; an undamped free oscillation keeps its
amplitude, which the exponential window reproduces exactly); growth like e^{εt} is the signature
of a spectrum the exponential window does not undo exactly. Measured: Article II clay, Model 1,
0.3 c_R, ``tail=8`` (T = 64 s): the late segments grow 0.011 → 0.21 of the peak and the uplift is
+1.2 mm instead of ≈ 0 (the plain FFT, ``decay=0``, gives the moving solver's value). The soil's
hysteretic loss (1 + iη·sign Re ω) has no causal continuation to ω − iε, so the long-wavelength
quasi-static part of a soft soil's response is the one the window amplifies."""


# ----------------------------------------------------------------------------- planning
def shortest_wavelength(track: EulerBernoulliTrack | Model2Track | Model3Track,
                        f_max: float) -> float:
    """Shortest free bending wavelength (m) of the track's beams at f_max (Hz):
    λ = 2π (EI/(m ω²))^{1/4}. For Model 3 the rail and the embankment as a beam of the trapezoid
    (E·I, ρA). Soil waves shorter than the coupling bell are filtered by the coupling weight
    (exp(−k²σ²/2)), so the structure's own waves set the mesh requirement."""
    w = 2 * math.pi * f_max
    if isinstance(track, EulerBernoulliTrack):
        beams = [(track.EI, track.mass)]
    elif isinstance(track, Model2Track):
        beams = [(track.rail_EI, track.rail_mass), (track.emb_EI, track.emb_mass)]
    else:
        a, b, h = track.top_width, track.bottom_width, track.height
        inertia = h**3 * (a * a + 4 * a * b + b * b) / (36 * (a + b))
        beams = [(track.rail_EI, track.rail_mass),
                 (track.emb_E * inertia, track.emb_rho * track.emb_area)]
    return min(2 * math.pi * (EI / (m * w * w)) ** 0.25 for EI, m in beams)


@dataclass(frozen=True)
class FrequencyPlan:
    """Time window and frequency grid of one finite run (module docstring, steps 1–2).

    ``duration`` s: the time from t = 0 until the last axle has left the track; ``T`` s: the FFT
    window (on the ladder of :func:`rail_dyn.soil.green.ladder_window`); ``n_fft`` samples of
    ``dt`` = T/n_fft s; ``m_max``: the highest frequency index (ω_m = 2π m/T ≤ 2π f_max);
    ``omega`` (m_max+1,) rad/s; ``decay`` ε (1/s) of the exponential window (0: off);
    ``front0`` m: x of the leading axle at t = 0.
    """

    duration: float
    T: float
    n_fft: int
    dt: float
    m_max: int
    omega: np.ndarray
    decay: float
    front0: float

    @property
    def complex_omega(self) -> np.ndarray:
        """ω_m − iε (rad/s): the frequencies the system is solved at (exponential window)."""
        return self.omega - 1j * self.decay


def window_decay(T: float) -> float:
    """Default ε (1/s) of the exponential window for a window of T s: ε = ln(1 + 1/IMAGE_TOL)/T.

    The FFT makes the response periodic in T; with the history multiplied by e^{−εt} before the
    transform (i.e. solving at ω − iε) and by e^{+εt} after it, the n-th periodic image enters
    scaled by e^{−nεT}. For a response that has not decayed at all the images sum to
    Σ e^{−nεT} = 1/(e^{εT} − 1) = IMAGE_TOL = 0.5 % of the peak (Kausel & Roësset 1992,
    "Frequency domain analysis of undamped systems", J. Eng. Mech. 118(4)). A larger ε would
    suppress the image further but amplifies, by e^{εt}, whatever the spectrum truncation at f_max
    leaves at late times; εT = ln 201 ≈ 5.3 (×200 at the window's end) is the usual compromise
    (Kausel recommends εT between ln 10 and ln 1000)."""
    return math.log1p(1.0 / IMAGE_TOL) / T


def frequency_plan(length: float, train: Train, speed: float, *, dx: float, f_max: float,
                   tail: float, decay: float | None = None,
                   start: str = "entering", gain: float | None = None) -> FrequencyPlan:
    """Time window and grids for a ``length`` m track, ``train`` at ``speed`` m/s.

    ``start="entering"``: the leading axle at x = 0 at t = 0; ``"on_track"``: the whole train on
    the first max(ON_TRACK_LENGTH, train length) m at t = 0 (Article II). ``tail`` s of padding
    after the last axle has left; ``decay`` ε (1/s; None: :func:`window_decay` of the window,
    or with ``gain`` given ε = ln(gain)/T, e.g. SOIL_WINDOW_GAIN).
    The sampling dt ≤ dx/(4v) (four steps per element) and 2·f_max below Nyquist."""
    front0 = _front0(train, start)
    duration = (length - front0 + train.positions[-1]) / speed
    T = finite_window(max(duration + tail, 1e-9))
    m_max = int(math.floor(f_max * T + 1e-9))
    n_fft = 2 ** max(1, math.ceil(math.log2(max(T / (dx / (4 * speed)), 2 * (m_max + 1)))))
    if decay is not None:
        eps = float(decay)
    else:
        eps = window_decay(T) if gain is None else math.log(gain) / T
    return FrequencyPlan(duration=duration, T=T, n_fft=n_fft, dt=T / n_fft, m_max=m_max,
                         omega=2 * math.pi * np.arange(m_max + 1) / T, decay=eps, front0=front0)


def finite_window(duration: float) -> float:
    """FFT window T (s) of the finite solver: the smallest T ≥ ``duration`` on the ladder
    2^k ∪ 3·2^k s (1, 1.5, 2, 3, 4, 6, 8, 12, 16, 24, 32, … s; at least 1 s).

    Why not :func:`rail_dyn.soil.green.ladder_window` (powers of two only): the rounding up wastes
    up to half the window, and the cost of a run is proportional to its frequencies (T·f_max).
    At 200 km/h on the default 335 m model the passage and the 2 s tail take 10.0 s: T = 12 s
    (361 frequencies) instead of 16 s (481). The rungs within a factor of two of each other
    still share soil tables (nodal_flexibility serves a window from a cached one 2, 4, … times
    longer with the same decay), and every rung's frequencies ω_m = 2π m/T lie on the next
    rung's but one (2T)."""
    duration = float(duration)
    if not math.isfinite(duration) or duration <= 0:
        raise ValueError(f"duration must be finite and > 0 s, got {duration}")
    k = max(0, math.ceil(math.log2(duration) - 1e-12))
    T = float(2.0 ** k)
    if k >= 1 and 0.75 * T >= duration * (1 - 1e-12):
        T *= 0.75
    return T


def soil_window_gain(T: float) -> float:
    """e^{εT} of the mild window on a layered soil for the window T (s) of :func:`finite_window`:
    SOIL_WINDOW_GAIN on the power-of-two rungs, SHORT_RUNG_GAIN on the 3·2^k ones."""
    k = math.log2(T)
    return SOIL_WINDOW_GAIN if abs(k - round(k)) < 1e-9 else SHORT_RUNG_GAIN


def _front0(train: Train, start: str) -> float:
    """x (m) of the leading axle at t = 0 for the start condition ``start``."""
    if start == "entering":
        return 0.0
    return max(ON_TRACK_LENGTH, float(train.positions[-1]))


def load_spectrum(train: Train, speed: float, *, n_nodes: int, dx: float, n_fft: int,
                  dt: float, m_max: int, decay: float = 0.0, front0: float = 0.0,
                  ramp: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Spectra (m_max+1, n_nodes) of the rail nodal forces (N·s) and moments (N·m·s).

    Time samples t_n = n·dt; axle i at x = front0 + v t − positions[i], on the track while
    0 ≤ x < L; within ``ramp`` m of either end its load is P·sin²(π d/(2·ramp)) (d the distance
    to that end: a smooth entry and exit, module docstring); Hermite distribution P·N(ξ) to the
    nodes of its element; the exponential window e^{−εt} (ε = ``decay``) applied before
    ũ(ω_m − iε) ≈ dt·rfft.
    """
    L = (n_nodes - 1) * dx
    t = dt * np.arange(n_fft)
    x = front0 + speed * t[:, None] - np.asarray(train.positions)[None, :]
    P = np.broadcast_to(np.asarray(train.loads)[None, :], x.shape)
    on = (x >= 0) & (x < L)
    x, P = x[on], P[on]
    n_t = np.broadcast_to(np.arange(n_fft)[:, None], on.shape)[on]
    if ramp > 0:
        P = P * np.sin(0.5 * np.pi * np.clip(np.minimum(x, L - x) / ramp, 0.0, 1.0)) ** 2
    P = P * np.exp(-decay * t[n_t])
    e = np.minimum((x / dx).astype(int), n_nodes - 2)
    N = hermite_shape_functions(x / dx - e, dx) * P[:, None]
    # scatter-add by bincount on the flat (node, time) index (np.add.at is ~10× slower);
    # node-major, so that the transforms run along contiguous memory
    size = n_fft * n_nodes
    left, right = e * n_fft + n_t, (e + 1) * n_fft + n_t
    Fw = (np.bincount(left, N[:, 0], size) + np.bincount(right, N[:, 2], size)).reshape(
        n_nodes, n_fft)
    Fm = (np.bincount(left, N[:, 1], size) + np.bincount(right, N[:, 3], size)).reshape(
        n_nodes, n_fft)
    Sw = dt * scipy.fft.rfft(Fw, axis=-1)[:, : m_max + 1].T
    Sm = dt * scipy.fft.rfft(Fm, axis=-1)[:, : m_max + 1].T
    return Sw, Sm


# ----------------------------------------------------------------------------- soil matrices
def _toeplitz_sym(c: np.ndarray) -> np.ndarray:
    """Symmetric (not Hermitian) Toeplitz matrix T_ij = c[|i−j|]."""
    return sla.toeplitz(c, c)


def soil_flexibility_matrix(structure: FiniteStructure, nodal: NodalFlexibility,
                            m: int) -> np.ndarray:
    """Soil flexibility between the coupling columns of ``structure`` at frequency index m.

    zz[|i−j|] (and for z/x coupling: xx[|i−j|], G_xz[i, j] = sign(i−j)·xz[|i−j|] = u_x at
    x_i per unit F_z at x_j, G_zx = G_xzᵀ), m/N; plus the series springs' flexibility."""
    zz = _toeplitz_sym(nodal.zz[m])
    if structure.coupling_dir.size == structure.n_nodes:
        G = zz
    else:
        n = structure.n_nodes
        j = np.arange(n)
        sep = j[:, None] - j[None, :]
        gxz = np.sign(sep) * nodal.xz[m][np.abs(sep)]
        G = np.empty((2 * n, 2 * n), dtype=complex)
        G[0::2, 0::2] = zz
        G[1::2, 1::2] = _toeplitz_sym(nodal.xx[m])
        G[1::2, 0::2] = gxz
        G[0::2, 1::2] = gxz.T
    return G


def coupled_solve(ab: np.ndarray, bw: int, B: sp.spmatrix | None, f: np.ndarray,
                  G: np.ndarray | None,
                  K_r: np.ndarray | None = None, rows: np.ndarray | None = None,
                  B_dense: np.ndarray | None = None) -> np.ndarray:
    """Displacements u (n_dof, n_rhs) of the structure (band storage ``ab``, half-bandwidth ``bw``)
    coupled to a soil of flexibility G at the columns of ``B`` (sparse n_dof × n_c), for loads f
    (n_dof, n_rhs), by the flexibility (Schur-complement) formulation of the module docstring.

    ``K_r`` (n_c,): reference springs already added to ``ab`` as B·diag(K_r)·Bᵀ (ω = 0
    regularisation); the soil flexibility is corrected to (I − G K_r)⁻¹G (Woodbury, exact).
    ``G`` None: no soil (``ab`` holds everything). ``rows``: return only these DOFs;
    ``B_dense``: B as a dense array (reused across frequencies)."""
    if G is None:
        u = sla.solve_banded((bw, bw), ab, f, check_finite=False)
        return u if rows is None else u[rows]
    nc = B.shape[1]
    Bd = B.toarray() if B_dense is None else B_dense
    rhs = np.concatenate([Bd, f], axis=1).astype(complex)
    Y = sla.solve_banded((bw, bw), ab, rhs, overwrite_b=True, check_finite=False)
    BtY = B.T @ Y                      # sparse selection: (n_c, n_c + n_rhs)
    C = BtY[:, :nc]
    r = BtY[:, nc:]
    if K_r is not None:
        G = np.linalg.solve(np.eye(nc) - G * K_r[None, :], G)
    q = np.linalg.solve(G + C, r)
    if rows is not None:
        Y = Y[rows]
    return Y[:, nc:] - Y[:, :nc] @ q


# ----------------------------------------------------------------------------- checks
def _check_options(n_elements: object, dx: object, f_max: object, coupling: object,
                   observation: object, tail: object, decay: object,
                   start: object) -> tuple[int, float, float, tuple[float, float], float | None,
                                           float | None]:
    """Validated (n_elements, dx, f_max, observation, tail, decay); SolverInputError naming the
    field otherwise."""
    try:
        n = int(n_elements)
    except (TypeError, ValueError):
        raise SolverInputError(f"must be an integer, got {n_elements!r}",
                               field="n_elements") from None
    if n != n_elements or n < 2:
        raise SolverInputError(f"must be an integer >= 2, got {n_elements!r}", field="n_elements")
    vals: dict[str, float | None] = {}
    for name, val in (("dx", dx), ("f_max", f_max), ("tail", tail), ("decay", decay)):
        if val is None and name in ("tail", "decay"):
            vals[name] = None
            continue
        try:
            v = float(val)
        except (TypeError, ValueError):
            raise SolverInputError(f"must be a number, got {val!r}", field=name) from None
        nonneg = name in ("tail", "decay")
        if not math.isfinite(v) or (v < 0 if nonneg else v <= 0):
            raise SolverInputError(f"must be finite and {'>= 0' if nonneg else '> 0'}, "
                                   f"got {v}", field=name)
        vals[name] = v
    if coupling not in ("bell", "width"):
        raise SolverInputError(f"must be 'bell' or 'width', got {coupling!r}", field="coupling")
    if start not in START_CONDITIONS:
        raise SolverInputError(f"must be one of {START_CONDITIONS}, got {start!r}", field="start")
    try:
        lo, hi = (float(v) for v in observation)
    except (TypeError, ValueError):
        raise SolverInputError(f"must be (x_min, x_max) in m, got {observation!r}",
                               field="observation") from None
    L = n * vals["dx"]
    if not (0 <= lo <= hi <= L):
        raise SolverInputError(f"must satisfy 0 <= x_min <= x_max <= track length {L:g} m, got "
                               f"{observation!r}", field="observation")
    return n, vals["dx"], vals["f_max"], (lo, hi), vals["tail"], vals["decay"]


def _warn(msgs: list[str], cls: type[Warning], text: str) -> None:
    """Record ``text`` for Result.warnings and emit it as a warning of class ``cls``."""
    msgs.append(text)
    warnings.warn(text, cls, stacklevel=3)


# ----------------------------------------------------------------------------- the solver
def simulate_finite(soil: SoilProfile | WinklerFoundation,
                    track: EulerBernoulliTrack | Model2Track | Model3Track, train: Train,
                    speed: float, *, n_elements: int = 500, dx: float = 0.67,
                    f_max: float = 30.0, coupling: str = "bell",
                    observation: tuple[float, float] = (201.0, 235.0),
                    tail: float | None = None, decay: float | None = None,
                    start: str = "entering", ramp: float | None = None,
                    steady_state_check: bool = True,
                    progress: Callable[[int, int], None] | None = None,
                    **options: object) -> Result:
    """Rail deflection of a finite ``track`` on ``soil`` under ``train`` at ``speed`` (m/s).

    Parameters
    ----------
    soil : SoilProfile or WinklerFoundation.
    track : EulerBernoulliTrack, Model2Track or Model3Track.
    train : rail_dyn.trains.Train (positions m, loads N downward).
    speed : m/s, finite and > 0 (else SolverInputError naming 'speed').
    n_elements, dx : mesh, default 500 × 0.67 m (the seed's 335 m).
    f_max : highest frequency, Hz (default 30).
    coupling : "bell" (default) or "width" (DESIGN §2.2); σ = track.bell_sigma.
    observation : x-range (m) whose nodes' peaks are averaged (default 201–235 m, Article II).
    tail : s of padding after the last axle has left, before the window is rounded up to the
        ladder. None (default): DEFAULT_TAIL s on a layered soil at the default decay and with
        the plain FFT (``decay=0``); 0 s on a Winkler bed or with an explicit decay > 0.
    decay : ε (1/s) of the exponential window (module docstring, step 2); None (default): on a
        Winkler bed :func:`window_decay` (periodic image ≤ 0.5 % of the peak), on a layered
        soil ln(SOIL_WINDOW_GAIN)/T with one second pass on the doubled window if the window
        residual exceeds IMAGE_TOL; 0: off (plain FFT).
    start : "entering" (default: the leading axle enters at x = 0 at t = 0) or "on_track"
        (Article II: the whole train stands on the first 109 m at t = 0).
    ramp : m over which each axle load rises smoothly (sin²) after entering and falls before
        leaving the track. None (default): DEVELOPMENT_LENGTH for ``start="entering"`` (or less,
        so that it stops short of the observation range), 0 for ``"on_track"`` (the thesis's
        sudden start).
    steady_state_check : compare the peak-to-peak at the observation range with the moving
        solver's steady state (``res.diagnostics.steady_state_difference``), default True.
    progress : callable(done, total), called with (0, total) before the first frequency and after
        every block of frequencies, or None. A second window pass (``decay`` below) continues
        the count: its steps are added to the total, ``done`` never goes back.
    options : ``block`` (frequencies per batch, default 16); ``threads`` (BLAS threads
        in the frequency loop, default 1: the many small dense solves run fastest
        single-threaded, and a shared machine is not oversubscribed; None: leave as is);
        ``workers`` (threads working on different frequencies of the soil-coupled loop;
        default: 1 for the iterative route — its GMRES iterations are short calls that hold
        the GIL, and two threads cost more CPU than they save wall time (session 11, quiet
        2-core machine, Ledsgaard 200 km/h: Model 1 with two workers 7.5 s wall for 8.8 CPU-s,
        one worker about 3.7 CPU-s) — and min(2, CPU count) for the direct route's batched
        blocks); ``solver`` ("iterative", default, or "direct": the coupling
        solve of the module docstring, step 3); ``rel`` forwarded to the soil table; unknown
        options raise SolverInputError.

    Returns a :class:`rail_dyn.results.Result` (``from_histories``): x (n_nodes,) m, t (n_fft,) s
    over the whole window T, displacement (n_t, n_nodes) m of the rail, upward positive;
    ``diagnostics`` (:class:`rail_dyn.results.FiniteDiagnostics`) its self-check; ``meta`` holds
    the grids (T, dt, n_frequencies, f_max, dx, n_elements, coupling, decay, start).
    """
    v = check_speed(speed)
    n_el, dx, f_max, obs, tail, decay = _check_options(n_elements, dx, f_max, coupling,
                                                       observation, tail, decay, start)
    block = int(options.pop("block", 16))
    threads = options.pop("threads", 1)
    workers = options.pop("workers", None)
    workers = None if workers is None else int(workers)
    rel = options.pop("rel", None)
    solver = options.pop("solver", "iterative")
    if solver not in ("iterative", "direct"):
        raise SolverInputError(f"must be 'iterative' or 'direct', got {solver!r}", field="solver")
    if options:
        raise SolverInputError(f"unknown option(s) {sorted(options)}", field=sorted(options)[0])
    if not isinstance(track, EulerBernoulliTrack | Model2Track | Model3Track):
        raise SolverInputError(f"unknown track type {type(track).__name__}", field="track")
    winkler = isinstance(soil, WinklerFoundation)
    if not winkler and not isinstance(soil, SoilProfile):
        raise SolverInputError(f"must be a SoilProfile or a WinklerFoundation, got "
                               f"{type(soil).__name__}", field="soil")
    if tail is None:   # the soil's mild window (decay None) and the plain FFT take a tail
        tail = DEFAULT_TAIL if (decay is None and not winkler) or decay == 0 else 0.0
    if ramp is None:   # never into the observation range
        ramp = (min(DEVELOPMENT_LENGTH, obs[0], n_el * dx - obs[1]) if start == "entering"
                else 0.0)
    try:
        ramp = float(ramp)
    except (TypeError, ValueError):
        raise SolverInputError(f"must be a length in m, got {ramp!r}", field="ramp") from None
    if not (math.isfinite(ramp) and 0 <= ramp <= 0.5 * n_el * dx):
        raise SolverInputError(f"must be between 0 and half the track length, got {ramp}",
                               field="ramp")
    L = n_el * dx
    msgs: list[str] = []
    if train.length > L:
        _warn(msgs, TrackLengthWarning, f"train length {train.length:g} m exceeds the track "
                                        f"length {L:g} m: the whole train is never on the track")
    if obs[0] < DEVELOPMENT_LENGTH or obs[1] > L - DEVELOPMENT_LENGTH:
        _warn(msgs, TrackLengthWarning,
              f"observation range {obs[0]:g}–{obs[1]:g} m is closer than {DEVELOPMENT_LENGTH:g} "
              f"m to an end of the {L:g} m track: the response may not be fully developed")
    lam = shortest_wavelength(track, f_max)
    if lam / dx + 1 < MIN_NODES_PER_WAVELENGTH:
        _warn(msgs, MeshResolutionWarning,
              f"f_max = {f_max:g} Hz: the shortest bending wavelength {lam:.3g} m spans "
              f"{lam / dx + 1:.1f} nodes of dx = {dx:g} m (< {MIN_NODES_PER_WAVELENGTH}); "
              f"lower f_max or refine dx")

    # Window policy (module docstring, step 2): on a soil the mild window with a tail and, if its
    # image check fails, one second pass on the doubled window; elsewhere the strong window.
    soil_window = decay is None and not winkler
    passes = 0
    report = _Progress(progress)
    while True:
        plan = frequency_plan(L, train, v, dx=dx, f_max=f_max, tail=tail, decay=decay,
                              start=start, gain=SOIL_WINDOW_GAIN if soil_window else None)
        if soil_window and soil_window_gain(plan.T) != SOIL_WINDOW_GAIN:
            plan = frequency_plan(L, train, v, dx=dx, f_max=f_max, tail=tail, decay=decay,
                                  start=start, gain=soil_window_gain(plan.T))
        res = _solve_window(plan, soil, track, train, v, n_el, dx, f_max, coupling, obs, msgs,
                            winkler, start, ramp, rel, report, block, threads, workers, solver)
        passes += 1
        image = _window_image(res, plan, obs)
        if not soil_window or passes == 2 or image <= IMAGE_TOL:
            break
        # the next power of two above T: 2T from a power-of-two window, 4T/3 from a 3·2^k one
        tail = 2.0 ** (math.floor(math.log2(plan.T) + 1e-9) + 1) - plan.duration
    res.meta.update(window_passes=passes, window_image=image)
    diag, found = _diagnostics(res, plan, soil, track, train, v, obs, L, coupling, f_max,
                               steady_state_check)
    for cls, text in found:
        warnings.warn(text, cls, stacklevel=2)
    res.warnings = tuple(res.warnings) + tuple(text for _, text in found)
    res.diagnostics = diag
    return res


def _solve_window(plan: FrequencyPlan, soil: SoilProfile | WinklerFoundation,
                  track: EulerBernoulliTrack | Model2Track | Model3Track, train: Train,
                  v: float, n_el: int, dx: float, f_max: float, coupling: str,
                  obs: tuple[float, float], msgs: list[str], winkler: bool, start: str,
                  ramp: float, rel: float | None, report: _Progress,
                  block: int, threads: int | None, workers: int | None, solver: str) -> Result:
    """One finite run on the window ``plan`` (module docstring, steps 1–4), before the
    self-check."""
    n_w = plan.omega.size
    report.start(n_w)
    structure = assemble(track, n_el, dx)
    n_nodes = structure.n_nodes
    Sw, Sm = load_spectrum(train, v, n_nodes=n_nodes, dx=dx, n_fft=plan.n_fft, dt=plan.dt,
                           m_max=plan.m_max, decay=plan.decay, front0=plan.front0, ramp=ramp)
    nodal = None
    if not winkler:
        from ..soil.green import nodal_flexibility

        kw: dict[str, object] = {} if rel is None else {"rel": rel}
        nodal = nodal_flexibility(soil, n_nodes, dx, plan.T, f_max, coupling=coupling,
                                  sigma=track.bell_sigma, decay=plan.decay,
                                  progress=report.table if report.progress else None, **kw)
        if nodal.omega.size != n_w or not np.allclose(np.real(nodal.omega), plan.omega):
            raise RuntimeError("soil table frequencies do not match the finite solver's ladder")

    stats: dict = {}
    with _blas_threads(threads):
        U = _frequency_loop(structure, plan, Sw, Sm, soil if winkler else None, track, nodal,
                            progress=report.solve if report.progress else None, block=block,
                            workers=workers, solver=solver, stats=stats)
    res = _result(U, plan, structure, v, train, obs, list(msgs), f_max, dx, n_el, coupling,
                  winkler, track, start)
    res.meta.update(ramp=ramp, solver=solver if stats else "direct", **stats)
    return res


def _observed(res: Result, obs: tuple[float, float]) -> np.ndarray:
    """Histories (n_t, n_obs) of the nodes inside ``obs`` (or the node nearest its middle)."""
    x = res.x
    inside = (x >= obs[0]) & (x <= obs[1])
    if not inside.any():
        inside = np.abs(x - 0.5 * (obs[0] + obs[1])) == np.abs(x - 0.5 * (obs[0] + obs[1])).min()
    return res.displacement[:, inside]


def _window_image(res: Result, plan: FrequencyPlan, obs: tuple[float, float]) -> float:
    """The periodic image relative to the peak at the observed nodes: what is left over the last
    TAIL_FRACTION of the window (relative to the peak) times e^{−εT} (the window residual of
    :func:`_diagnostics`). At the time of the peak the first image is u(t_peak + T)·e^{−εT},
    below this bound because a soil's free response decays after the window's end (it radiates);
    the further images are smaller by e^{−εT} = 1/3 each and by that decay."""
    u = _observed(res, obs)
    peak = float(np.abs(u).max()) or 1.0
    n_tail = max(1, int(round(plan.n_fft * TAIL_FRACTION)))
    left = float(np.abs(u[-n_tail:]).max()) / peak
    return left * math.exp(-plan.decay * plan.T)


class _Progress:
    """One progress count over every window pass: per pass a cold soil table's build (its
    kernel step and one step per frequency, :func:`rail_dyn.soil.green.nodal_flexibility`)
    followed by the frequency loop (one step per solved frequency); with the table cached only
    the loop is counted. A second pass continues the count: the steps of the first stay done
    and the total grows by the second's, so ``done`` never goes back."""

    def __init__(self, progress: Callable[[int, int], None] | None) -> None:
        self.progress = progress
        self.offset = 0
        self.n_solve = 0
        self.n_table = 0

    def start(self, n_solve: int) -> None:
        """A new pass of ``n_solve`` frequencies (after the earlier passes' steps)."""
        self.offset += self.n_table + self.n_solve
        self.n_solve, self.n_table = n_solve, 0
        self.solve(0, n_solve)

    def table(self, done: int, total: int) -> None:
        self.n_table = total
        if self.progress is not None:
            self.progress(self.offset + done, self.offset + total + self.n_solve)

    def solve(self, done: int, total: int) -> None:
        if self.progress is not None:
            self.progress(self.offset + self.n_table + done, self.offset + self.n_table + total)


def _blas_threads(threads: int | None) -> contextlib.AbstractContextManager:
    """Context limiting the BLAS thread pool (threadpoolctl, a dependency of scipy's stack)."""
    if threads is None:
        return contextlib.nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=int(threads), user_api="blas")


def _dynamic_stiffness_banded(abK: np.ndarray, abL: np.ndarray, abM: np.ndarray, m: int,
                              w: complex) -> np.ndarray:
    """K + i·sign(Re ω)·K_loss − ω²M in band storage at the (complex) frequency ``w`` of index
    ``m`` (hysteretic sign from Re ω: 0 for the mean term m = 0)."""
    sgn = 1.0 if m > 0 else 0.0
    return abK + 1j * sgn * abL - w * w * abM


def _frequency_loop(structure: FiniteStructure, plan: FrequencyPlan, Sw: np.ndarray,
                    Sm: np.ndarray, winkler: WinklerFoundation | None,
                    track: EulerBernoulliTrack | Model2Track | Model3Track,
                    nodal: NodalFlexibility | None, *, progress: Callable[[int, int], None] | None,
                    block: int, workers: int | None = None, solver: str = "iterative",
                    stats: dict | None = None) -> np.ndarray:
    """Rail displacement spectra U (n_omega, n_nodes) at ω_m − iε, m·s, downward positive;
    ``stats`` (dict, optional) receives the coupling solver's figures."""
    n_w = plan.omega.size
    bw = structure.bandwidth
    abK = to_banded(structure.K, bw)
    abL = to_banded(structure.K_loss, bw)
    abM = to_banded(structure.M, bw)
    wc = plan.complex_omega

    def load(m: int) -> np.ndarray:
        f = np.zeros((structure.n_dof, 1), dtype=complex)
        f[structure.rail_w, 0] = Sw[m]
        f[structure.rail_theta, 0] = Sm[m]
        return f

    if winkler is not None:
        abK = abK + to_banded(winkler_matrix(structure, winkler.k, track), bw)
        U = np.zeros((n_w, structure.n_nodes), dtype=complex)
        for m in range(n_w):
            ab = _dynamic_stiffness_banded(abK, abL, abM, m, wc[m])
            U[m] = coupled_solve(ab, bw, None, load(m), None, rows=structure.rail_w)[:, 0]
            if progress is not None and ((m + 1) % block == 0 or m + 1 == n_w):
                progress(m + 1, n_w)
        return U
    if solver == "iterative" and plan.decay > 0:
        workers = 1 if workers is None else workers
        return _iterative_loop(structure, bw, abK, abL, abM, load, wc, nodal,
                               progress=progress, block=block, workers=workers, stats=stats)
    if workers is None:
        workers = min(2, os.cpu_count() or 1)
    return _coupled_loop(structure, bw, abK, abL, abM, load, wc, nodal, progress=progress,
                         block=block, workers=workers, regularise=plan.decay == 0)


def _iterative_loop(structure: FiniteStructure, bw: int, abK: np.ndarray, abL: np.ndarray,
                    abM: np.ndarray, load: Callable[[int], np.ndarray], wc: np.ndarray,
                    nodal: NodalFlexibility, *, progress: Callable[[int, int], None] | None,
                    block: int, workers: int = 1,
                    stats: dict | None = None) -> np.ndarray:
    """Soil-coupled frequency loop by preconditioned GMRES (:mod:`rail_dyn.solvers.toeplitz_
    coupling`): O(N log N) per iteration instead of the dense O(N³) Schur complement.
    (Tried in session 10 and not kept: one GMRES over batches of 8 frequencies, its FFTs and
    preconditioner set-up on stacked arrays. cProfile put 80 % of Model 1's loop in scipy's
    gmres and the per-frequency calls, but that was the profiler's own per-call cost: without
    it, Ledsgaard 200 km/h, Model 1, min of 6 interleaved runs: 3.41 vs 3.55 CPU s with two
    workers, 2.93 vs 3.04 with one; within the machine's noise, not worth a hand-written
    Krylov solver.) ``stats`` (dict) receives the median and largest GMRES iteration counts
    and the number of frequencies that fell back to the direct dense solve."""
    stats = {} if stats is None else stats
    from .block_selected_inverse import node_blocks
    from .toeplitz_coupling import CouplingSystem, circulant_symbols, soil_columns

    d = structure.dofs_per_node
    N = structure.n_nodes
    Bc = structure.B.tocsc()
    c_dof = Bc.indices[Bc.indptr[:-1]]
    c = c_dof.size // N
    c_local = c_dof[:c] % d
    M = 1 << int(math.ceil(math.log2(2 * N)))
    DK, UK = node_blocks(structure.K, d)
    DL, UL = node_blocks(structure.K_loss, d)
    DM, UM = node_blocks(structure.M, d)
    mid = N // 2
    n_w = wc.size
    U = np.zeros((n_w, N), dtype=complex)
    iterations = np.zeros(n_w, dtype=int)
    converged = np.ones(n_w, dtype=bool)
    # LAPACK gbtrf band layout: bw workspace rows on top of the (2bw+1)-row band
    lab_K, lab_L, lab_M = (np.concatenate([np.zeros((bw, a.shape[1])), a]) for a in
                           (abK, abL, abM))
    lab_KL = lab_K + 1j * lab_L        # K + i·K_loss once, not per frequency (Model 3: 49 × 6513)

    def one(m: int) -> None:
        sgn = 1.0 if m > 0 else 0.0
        w2 = wc[m] ** 2
        lab = lab_M * (-w2)
        lab += lab_KL if sgn else lab_K
        series = None
        if structure.series_k is not None:
            series = 1.0 / (structure.series_k * (1 + 1j * sgn * structure.series_loss))
        cols = soil_columns(nodal.zz[m], nodal.xx[m] if c == 2 else None,
                            nodal.xz[m] if c == 2 else None)
        system = CouplingSystem(
            lab=lab, bw=bw, c_dof=c_dof, G_hat=circulant_symbols(cols, N, c, M), series=series,
            D=DK[mid] + 1j * sgn * DL[mid] - w2 * DM[mid],
            U=UK[mid] + 1j * sgn * UL[mid] - w2 * UM[mid], c_local=c_local)

        def dense() -> np.ndarray:
            G = soil_flexibility_matrix(structure, nodal, m)
            return G if series is None else G + np.diag(series)

        u, converged[m] = system.solve(load(m)[:, 0], G_dense=dense)
        iterations[m] = system.iterations
        U[m] = u[structure.rail_w]

    done = 0
    every = max(1, block // 4)   # a report every few frequencies, from the first ones on
    if workers > 1:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=workers) as pool:
            for _ in pool.map(one, range(n_w)):
                done += 1
                if progress is not None and (done % every == 0 or done == n_w):
                    progress(done, n_w)
    else:
        for m in range(n_w):
            one(m)
            if progress is not None and ((m + 1) % every == 0 or m + 1 == n_w):
                progress(m + 1, n_w)
    stats["gmres_iterations_median"] = float(np.median(iterations))
    stats["gmres_iterations_max"] = int(iterations.max())
    stats["gmres_fallbacks"] = int((~converged).sum())
    return U


def _coupled_loop(structure: FiniteStructure, bw: int, abK: np.ndarray, abL: np.ndarray,
                  abM: np.ndarray, load: Callable[[int], np.ndarray], wc: np.ndarray,
                  nodal: NodalFlexibility, *, progress: Callable[[int, int], None] | None,
                  block: int, workers: int, regularise: bool) -> np.ndarray:
    """Soil-coupled frequency loop at the complex frequencies ``wc`` (rad/s): the structure's
    flexibility at the coupling and rail DOFs from the batched block-tridiagonal selected inverse
    (:mod:`rail_dyn.solvers.block_selected_inverse`), K_b⁻¹f from one banded solve, then the
    Schur-complement solve on the coupling DOFs. ``regularise``: the ω = 0 Woodbury spring
    (needed only on the real axis: at −iε the free structure is not singular)."""
    from .block_selected_inverse import node_blocks, selected_inverse

    d = structure.dofs_per_node
    N = structure.n_nodes
    Bc = structure.B.tocsc()
    c_dof = Bc.indices[Bc.indptr[:-1]]             # unit columns: the DOF of each coupling point
    if not (np.all(np.diff(Bc.indptr) == 1) and np.allclose(Bc.data, 1.0)):
        raise ValueError("coupling columns must select single DOFs")
    sel = np.unique(np.concatenate([c_dof % d, structure.rail_w % d]))
    ns = sel.size
    pos = {int(loc): k for k, loc in enumerate(sel)}
    c_pos = (c_dof // d) * ns + np.array([pos[int(loc)] for loc in c_dof % d])
    r_pos = (structure.rail_w // d) * ns + pos[int(structure.rail_w[0] % d)]
    DK, UK = node_blocks(structure.K, d)
    DL, UL = node_blocks(structure.K_loss, d)
    DM, UM = node_blocks(structure.M, d)
    n_w = wc.size
    same = np.array_equal(c_pos, np.arange(N * ns)) and np.array_equal(r_pos, c_pos)
    nb = int(max(1, min(block, 2.5e8 // (16 * (N * ns) ** 2))))
    U = np.zeros((n_w, N), dtype=complex)
    nc = c_dof.size

    def batch(m0: int) -> tuple[np.ndarray, np.ndarray]:
        ms = np.arange(m0, min(m0 + nb, n_w))
        w = wc[ms][:, None, None, None]
        sg = (ms > 0).astype(float)[:, None, None, None]
        D = DK[None] + 1j * sg * DL[None] - w**2 * DM[None]
        Ub = UK[None] + 1j * sg * UL[None] - w**2 * UM[None]
        Gs = np.empty((ms.size, nc, nc), dtype=complex)
        rhs = np.empty((ms.size, nc), dtype=complex)
        yr = np.empty((ms.size, N), dtype=complex)
        for b, m in enumerate(ms):
            G = soil_flexibility_matrix(structure, nodal, m)
            sgn = 1.0 if m > 0 else 0.0
            if structure.series_k is not None:
                ks = structure.series_k * (1 + 1j * sgn * structure.series_loss)
                G = G + np.diag(1.0 / ks)
            ab = _dynamic_stiffness_banded(abK, abL, abM, m, wc[m])
            if m == 0 and regularise:
                K_r = REGULARISATION / np.real(np.diag(G))
                np.add.at(D[b], (c_dof // d, c_dof % d, c_dof % d), K_r)
                ab = ab + to_banded(structure.B @ _diag_sparse(K_r) @ structure.B.T, bw)
                G = np.linalg.solve(np.eye(nc) - G * K_r[None, :], G)
            y = sla.solve_banded((bw, bw), ab, load(m), check_finite=False)[:, 0]
            Gs[b] = G
            rhs[b] = y[c_dof]
            yr[b] = y[structure.rail_w]
        X = selected_inverse(D, Ub, sel)
        if same:
            # Model 1: coupling = rail DOFs, so X q = rhs − G q and X can be overwritten
            X += Gs
            q = np.linalg.solve(X, rhs[..., None])
        else:
            Xrc = X[:, r_pos[:, None], c_pos[None, :]]
            A = X[:, c_pos[:, None], c_pos[None, :]]
            A += Gs
            q = np.linalg.solve(A, rhs[..., None])
            return ms, yr - (Xrc @ q)[..., 0]
        return ms, yr - rhs + (Gs @ q)[..., 0]

    starts = range(0, n_w, nb)
    if workers > 1:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=workers) as pool:
            done = 0
            for ms, ub in pool.map(batch, starts):
                U[ms] = ub
                done += ms.size
                if progress is not None:
                    progress(done, n_w)
    else:
        for m0 in starts:
            ms, ub = batch(m0)
            U[ms] = ub
            if progress is not None:
                progress(int(ms[-1]) + 1, n_w)
    return U


def _result(U: np.ndarray, plan: FrequencyPlan, structure: FiniteStructure, v: float,
            train: Train, obs: tuple[float, float], msgs: list[str], f_max: float, dx: float,
            n_el: int, coupling: str, winkler: bool,
            track: EulerBernoulliTrack | Model2Track | Model3Track, start: str) -> Result:
    """Inverse FFT of the spectra U (at ω − iε), undo the exponential window → Result."""
    n_nodes = structure.n_nodes
    n_w = U.shape[0]
    n_fft, dt = plan.n_fft, plan.dt
    # node-major, so that every transform runs along contiguous memory (10× faster than along
    # axis 0 at 8192 × 501); the histories are returned as the transposed view (n_t, n_nodes)
    full = np.zeros((n_nodes, n_fft // 2 + 1), dtype=complex)
    full[:, :n_w] = U.T * (-1.0 / dt)                   # upward positive
    t = dt * np.arange(n_fft)
    hist = scipy.fft.irfft(full, n=n_fft, axis=-1)
    if plan.decay:
        hist *= np.exp(plan.decay * t)
    hist = hist.T
    x = dx * np.arange(n_nodes)
    meta = {"T": plan.T, "dt": dt, "n_fft": n_fft, "n_frequencies": n_w, "f_max": f_max,
            "dx": dx, "n_elements": n_el, "coupling": coupling, "duration": plan.duration,
            "decay": plan.decay, "start": start,
            "soil": "winkler" if winkler else "layered", "track_model": type(track).__name__,
            "peaks": f"average over the nodes in {obs[0]:g}–{obs[1]:g} m of each node's max/min"}
    return Result.from_histories(speed=v, train=train, x=x, t=t, displacement=hist,
                                 front_position=plan.front0, observation=obs, warnings=msgs,
                                 meta=meta, method="finite")


def _diag_sparse(v: np.ndarray) -> sp.spmatrix:
    """diag(v) as a sparse matrix."""
    return sp.diags(v)


# ----------------------------------------------------------------------------- self-check
def _late_growth(res: Result, u: np.ndarray, plan: FrequencyPlan, train: Train, v: float,
                 obs: tuple[float, float], peak: float) -> tuple[float, float] | None:
    """(growth, last): the largest |u| of the observed nodes ``u`` (n_t, n_obs) in the last
    1/16 of the window relative to the smallest such 1/16-segment maximum after the last axle
    has passed obs[1], and that last maximum relative to ``peak``. None without the exponential
    window or with fewer than three segments after the passage."""
    if not plan.decay:
        return None
    n = u.shape[0]
    seg = n // 16
    passed = (obs[1] - plan.front0 + float(train.positions[-1])) / v
    first = int(math.ceil(passed / (seg * plan.dt))) if seg else 16
    if seg == 0 or 16 - first < 3:
        return None
    late = np.array([np.abs(u[i * seg:(i + 1) * seg]).max() for i in range(first, 16)])
    last = late[-1]
    low = late[:-1].min()
    return (float(last / low) if low > 0 else math.inf, float(last / peak))


def _diagnostics(res: Result, plan: FrequencyPlan, soil: SoilProfile | WinklerFoundation,
                 track: EulerBernoulliTrack | Model2Track | Model3Track, train: Train,
                 v: float, obs: tuple[float, float], L: float, coupling: str, f_max: float,
                 check: bool) -> tuple[FiniteDiagnostics, list[tuple[type[Warning], str]]]:
    """The self-check of a finite result and the warnings it raises.

    Window residual: the largest |u| at the observed nodes over the last TAIL_FRACTION of the
    window, relative to their largest |u| over the window, times e^{−εT}: the size at which that
    remainder re-enters the histories as the periodic image (with the exponential window the
    image of u(t + T) is u(t + T)·e^{−εT}). Steady-state difference: p2p(finite)/p2p(moving) − 1
    at the observation range, the moving solver run with the same coupling and f_max; None where
    it does not apply (train longer than the track, observation range within DEVELOPMENT_LENGTH
    of an end, start/finish transients by design, or the moving solver refuses the case)."""
    u = _observed(res, obs)
    peak = float(np.abs(u).max()) or 1.0
    n_tail = max(1, int(round(plan.n_fft * TAIL_FRACTION)))
    left = float(np.abs(u[-n_tail:]).max()) / peak
    residual = left * math.exp(-plan.decay * plan.T)
    diff, mov_p2p, note = None, None, ""
    if not check:
        note = "not requested"
    elif train.length > L or obs[0] < DEVELOPMENT_LENGTH or obs[1] > L - DEVELOPMENT_LENGTH:
        note = "observation range not fully developed (track too short)"
    else:
        from .moving import MovingSolverWarning, simulate_moving

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", MovingSolverWarning)
                mov = simulate_moving(soil, track, train, v, coupling=coupling,
                                      f_max=None if isinstance(soil, WinklerFoundation)
                                      else f_max)
        except SolverInputError as err:
            note = f"moving solver does not apply: {err.reason}"
        else:
            mov_p2p = mov.peak_to_peak
            diff = res.peak_to_peak / mov_p2p - 1.0
            note = "moving solver, same coupling and f_max"
    growth = _late_growth(res, u, plan, train, v, obs, peak)
    res.meta["late_growth"] = growth
    diag = FiniteDiagnostics(window_residual=residual, window_remainder=left, decay=plan.decay,
                             window=plan.T, steady_state_difference=diff,
                             steady_state_peak_to_peak=mov_p2p, steady_state_note=note)
    found: list[tuple[type[Warning], str]] = []
    if residual > WINDOW_TOL:
        found.append((WrapAroundWarning,
                      f"Wrap-around: the response left at the end of the {plan.T:g} s time "
                      f"window re-enters the histories at {100 * residual:.1f} % of the peak "
                      f"(increase tail, or leave decay at its default)."))
    if growth is not None and growth[0] > GROWTH_FACTOR and growth[1] > WINDOW_TOL:
        found.append((WindowGrowthWarning,
                      f"Window growth: after the train has passed, the response at "
                      f"{obs[0]:g}–{obs[1]:g} m grows to {100 * growth[1]:.1f} % of the peak "
                      f"(×{growth[0]:.1f} over its late minimum) at the end of the {plan.T:g} s "
                      f"window: the exponential window amplifies an error of the spectrum "
                      f"(use decay=0 with a tail, or no tail)."))
    if diff is not None and abs(diff) > STEADY_TOL:
        found.append((SteadyStateWarning,
                      f"Not steady: the peak-to-peak at {obs[0]:g}–{obs[1]:g} m differs by "
                      f"{100 * diff:+.1f} % from the moving solver's steady state (lengthen the "
                      f"track, move the observation range or refine dx and f_max)."))
    return diag, found
