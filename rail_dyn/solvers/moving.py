"""Steady-state response in the frame of the train (Sheng et al. 1999; Kaynia et al. 2000;
DESIGN §2.4 ``moving``).

An infinite, uniform track over horizontally layered ground is invariant along x, so with fields
∝ exp(+i(ωt + k_x x)) (docs/ARCHITECTURE.md) a load moving at +v excites only ω = −k_x·v. With
the axles at moving-frame positions x′_i = −d_i (``Train.positions`` d_i, the leading axle at
x′ = 0) and downward loads P_i,

    P̂(k) = Σ_i P_i e^{−i k x′_i},      ŵ_down(k) = H(k, ω = −k v)·P̂(k),

H = ``track.rail_receptance(k, ω, soil_flex)`` — Model 1: H = 1/(EI(1+iα)k⁴ − mω² + 1/F_zz);
Models 2/3 via their wavenumber-domain stiffness — and ``soil_flex`` the soil's strip flexibility
on the speed line from the cached table, ``rail_dyn.soil.green.strip_flexibility_on_ray``
(no kernel evaluation once the site's table exists), or a ``WinklerFoundation``. One inverse FFT
over k gives the profile w(x′) (upward positive in the :class:`~rail_dyn.results.Result`);
the history at a fixed point is u(0, t) = w(−v t). The wavenumber grid and its error are
described in :mod:`rail_dyn.solvers.grids`.

Many speeds at once (:func:`solve_moving_many`, :func:`simulate_moving_peaks`; what a speed sweep
uses): the grid rule is applied per speed, but the receptance of all speeds that share a window
is one (n_speeds × n_k) evaluation (the ray splines of all speeds in one compiled call,
:class:`rail_dyn.soil.green.RayStrips`), each distinct grid one batched inverse FFT, and the
peaks the Result's rule on the stacked profiles; every speed's result equals its own solve.

Bad input: speed ≤ 0 or not finite (SolverInputError, field 'speed'); an undamped system (soil
η = 0 everywhere and every track loss = 0) at or above its critical speed, where the steady state
is singular (SolverInputError suggesting a loss factor > 0). Warnings (``Result.warnings`` and
:class:`MovingSolverWarning`): speed at or above the lowest P-wave speed (the steady state then
relies on soil damping); a user-forced grid too coarse for the speed (points per wavelength).
"""

from __future__ import annotations

import contextlib
import math
import threading
import warnings as _warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..results import Result
from ..soil.layers import SoilProfile
from ..soil.winkler import WinklerFoundation
from ..trains import Train
from . import SolverInputError, check_speed
from .grids import (
    DX_MIN,
    MAX_DOUBLINGS,
    MAX_WINDOW,
    MIN_MARGIN_SOIL,
    MIN_MARGIN_WINKLER,
    N_DECAY,
    PPW_AUTO,
    PPW_MIN,
    TAIL_TOL,
    MovingGrid,
    centred_grid,
    power_of_two_at_least,
    relevant_wavelength,
    relevant_wavelengths,
    resonance_widths,
    tail_cutoffs,
    transform_profile,
    window_wavenumbers,
)

COUPLINGS = ("bell", "width")
TRACK_BLOCK = 8192
"""Most wavenumber points per call of a track's receptance in a batched solve
(:meth:`Receptance.many`)."""
SOIL_TABLES = ("full", "coarse")
SINGULAR_TOL = 1e-3
_RAYS_KEPT = 4
"""Undamped system: min|1/H| below this fraction of |1/H(k→0)| counts as the critical speed."""


class MovingSolverWarning(UserWarning):
    """A physically or numerically doubtful moving-solver run (also in ``Result.warnings``)."""


def _check_soil(soil: object) -> SoilProfile | WinklerFoundation:
    if isinstance(soil, WinklerFoundation | SoilProfile):
        return soil
    raise SolverInputError(f"must be a SoilProfile or a WinklerFoundation, got "
                           f"{type(soil).__name__}", field="soil")


def track_is_undamped(track: object) -> bool:
    """True when the track has loss factors and every one of them is 0 (fields whose
    :class:`~rail_dyn.track.fields.FieldInfo` says ``loss_factor``; False for a track object
    that is not a registered dataclass, which cannot say)."""
    from dataclasses import is_dataclass

    from ..track.fields import field_info

    if not is_dataclass(track):
        return False
    losses = [getattr(track, name) for name, info in field_info(track).items()
              if info.loss_factor]
    return bool(losses) and all(float(v) == 0.0 for v in losses)


class _RigidStrip:
    """The strip flexibility beyond the coupling cut-off: zz = xx = xz = 0 (what
    :meth:`rail_dyn.soil.green.RayValues.strip` returns there), without evaluating splines."""

    def __init__(self, kx: np.ndarray, k_max: float) -> None:
        self.zz = self.xx = self.xz = np.zeros(kx.shape, dtype=complex)
        self.k_max = k_max


class _StackedStrip:
    """The strip flexibilities of several speeds on common wavenumbers, one row per speed:
    the ``zz``/``xx``/``xz`` of each speed's ``_RayStrip`` stacked on first access (Model 1
    without EA reads ``zz`` only)."""

    def __init__(self, strips: list, k_max: float) -> None:
        self._strips, self.k_max = strips, k_max
        self._cache: dict[str, np.ndarray] = {}

    def _get(self, name: str) -> np.ndarray:
        if name not in self._cache:
            self._cache[name] = np.stack([getattr(s, name) for s in self._strips])
        return self._cache[name]

    def rows(self, r0: int, r1: int) -> _StackedStrip:
        """The strips of rows r0 … r1 − 1 (this object for all rows)."""
        if r0 == 0 and r1 == len(self._strips):
            return self
        return _StackedStrip(self._strips[r0:r1], self.k_max)

    zz = property(lambda self: self._get("zz"))
    xx = property(lambda self: self._get("xx"))
    xz = property(lambda self: self._get("xz"))


@dataclass(frozen=True)
class Receptance:
    """H(k; v) = rail receptance on the speed line ω = −k v for one soil/track/coupling.

    ``soil`` is a SoilProfile (strip flexibility from the cached table) or a WinklerFoundation.
    """

    soil: SoilProfile | WinklerFoundation
    track: object
    coupling: str = "bell"
    f_max: float | None = None
    soil_table: str = "full"
    _rays: dict = field(default_factory=dict, compare=False, repr=False)
    """The last speeds' :class:`~rail_dyn.soil.green.RayValues` (a solve asks for several k grids
    at one speed)."""
    _held: dict = field(default_factory=dict, compare=False, repr=False)
    """Memo of :attr:`held_by_rigid_soil`."""

    def __call__(self, k: np.ndarray, speed: float) -> np.ndarray:
        """H(k, −k·v) (m per N per unit wavenumber, downward per downward), complex."""
        omega = -k * speed
        # (the `width` coupling's factor exp(k_x²σ²) overflows far beyond the cut-off, where the
        # table zeroes the flexibility anyway)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if isinstance(self.soil, WinklerFoundation):
                flex = self.soil
            else:
                ray = self._ray(speed)
                inside = np.abs(k) <= ray.table.k_max
                if not inside.all() and self.held_by_rigid_soil:
                    # beyond the cut-off the soil is rigid and holds every DOF of this track:
                    # H = 0 there exactly (the evaluation below gives 1/∞ or NaN → 0)
                    H = np.zeros(k.shape, dtype=complex)
                    k_in = k[inside]
                    H[inside] = self.track.rail_receptance(k_in, -k_in * speed,
                                                           ray.strip(k_in, self.f_max))
                    return np.where(np.isfinite(H), H, 0.0)
                if not inside.all():
                    # beyond the coupling cut-off the strip flexibility is exactly 0 (rigid
                    # soil): evaluate the track there on zeros, without the soil splines (the
                    # first window's probe reaches π/DX_MIN, ~6× the bell's cut-off)
                    H = np.empty(k.shape, dtype=complex)
                    k_in, k_out = k[inside], k[~inside]
                    H[inside] = self.track.rail_receptance(k_in, -k_in * speed,
                                                           ray.strip(k_in, self.f_max))
                    H[~inside] = self.track.rail_receptance(k_out, -k_out * speed,
                                                            _RigidStrip(k_out, ray.table.k_max))
                    return np.where(np.isfinite(H), H, 0.0)
                flex = ray.strip(k, self.f_max)
            H = np.asarray(self.track.rail_receptance(k, omega, flex), dtype=complex)
        # Beyond the coupling cut-off (or f_max) the soil table returns F = 0, i.e. an infinitely
        # stiff soil under the bell: the rail cannot move there, H = 0 (1/∞ or ∞/∞ → NaN).
        return np.where(np.isfinite(H), H, 0.0)

    def many(self, k: np.ndarray, speeds: np.ndarray) -> np.ndarray:
        """H(k, −k·v) for every speed v of ``speeds`` (m/s) on the common wavenumbers ``k``:
        shape (n_speeds, k.size), row i equal to ``self(k, speeds[i])`` (the same elementwise
        evaluation, the track called on many rows at once; the strip flexibility per speed from
        its own ray splines)."""
        v = np.asarray(speeds, dtype=float)
        K = np.broadcast_to(k, (v.size, k.size))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if isinstance(self.soil, WinklerFoundation):
                H = self._track_rows(K, -K * v[:, None], lambda r0, r1: self.soil)
                return np.where(np.isfinite(H), H, 0.0)
            k_max = self._table().k_max
            inside = np.abs(k) <= k_max
            if inside.all():
                strip = self._strips(v, k)
                H = self._track_rows(K, -K * v[:, None], strip.rows)
                return np.where(np.isfinite(H), H, 0.0)
            # as in __call__: the splines inside the cut-off, a rigid soil beyond it
            k_in = k[inside]
            strip = self._strips(v, k_in)
            held = self.held_by_rigid_soil
            n_in = k_in.size
            if held and inside[:n_in].all():
                # (the usual case: k ascending, the inside a prefix) H = 0 beyond it exactly:
                # evaluate and clean only the prefix
                H = np.zeros(K.shape, dtype=complex)
                K_in = K[:, :n_in]
                H_in = self._track_rows(K_in, -K_in * v[:, None], strip.rows)
                H[:, :n_in] = np.where(np.isfinite(H_in), H_in, 0.0)
                return H
            omega = -K * v[:, None]
            H = np.zeros(K.shape, dtype=complex) if held else np.empty(K.shape, dtype=complex)
            H[:, inside] = self._track_rows(K[:, inside], omega[:, inside], strip.rows)
            if not held:
                K_out = np.ascontiguousarray(K[:, ~inside])
                H[:, ~inside] = self._track_rows(K_out, omega[:, ~inside],
                                                 lambda r0, r1: _RigidStrip(K_out[r0:r1], k_max))
        return np.where(np.isfinite(H), H, 0.0)

    def _table(self) -> Any:
        from ..soil import green

        return green.moving_table(self.soil, self.coupling, self.track.bell_sigma,
                                  soil_table=self.soil_table)

    def _strips(self, v: np.ndarray, k: np.ndarray) -> Any:
        """The strip flexibilities of the speeds ``v`` on ``k``, one row per speed:
        :class:`~rail_dyn.soil.green.RayStrips` (all speeds' splines in one compiled call), or
        one RayValues strip per speed where a ray is too short for the cubic."""
        from ..soil import green

        strips = green.RayStrips(self.soil, v, k, self.coupling, self.track.bell_sigma,
                                 self.f_max, self.soil_table)
        if strips.splined:
            return strips
        rays = [self._ray(float(s), keep=max(_RAYS_KEPT, v.size)) for s in v]
        return _StackedStrip([ray.strip(k, self.f_max) for ray in rays], strips.k_max)

    def _track_rows(self, K: np.ndarray, omega: np.ndarray,
                    soil_rows: Callable[[int, int], Any]) -> np.ndarray:
        """``track.rail_receptance`` on the rows of (K, ω), complex, shape of K; ``soil_rows(r0,
        r1)`` is the soil of rows r0…r1−1. Evaluated in blocks of rows of at most
        TRACK_BLOCK points: Models 2 and 3 build an n×n matrix per point (7×7 and more), and
        one stack for tens of speeds × thousands of wavenumbers (hundreds of MB) runs several
        times slower than blocks that stay in cache."""
        n_rows, n_k = K.shape
        step = max(1, TRACK_BLOCK // max(n_k, 1))
        if step >= n_rows:
            return np.asarray(self.track.rail_receptance(K, omega, soil_rows(0, n_rows)),
                              dtype=complex)
        out = np.empty(K.shape, dtype=complex)
        for r0 in range(0, n_rows, step):
            r1 = min(r0 + step, n_rows)
            out[r0:r1] = self.track.rail_receptance(K[r0:r1], omega[r0:r1], soil_rows(r0, r1))
        return out

    def _ray(self, speed: float, keep: int = _RAYS_KEPT) -> Any:
        """The :class:`~rail_dyn.soil.green.RayValues` of ``speed`` (the last ``keep`` kept:
        a solve asks for several k grids at one speed)."""
        from ..soil import green

        ray = self._rays.get(speed)
        if ray is None:
            while len(self._rays) >= keep:
                self._rays.pop(next(iter(self._rays)))
            ray = self._rays[speed] = green.ray_values(
                self.soil, speed, coupling=self.coupling, sigma=self.track.bell_sigma,
                soil_table=self.soil_table)
        return ray

    @property
    def held_by_rigid_soil(self) -> bool:
        """True when every degree of freedom of the track is one of its soil directions (Model 1:
        the beam rests on the soil): a rigid soil then holds the rail, H = 0. Models 2/3 keep
        their rail and sleepers free above it (pads, ballast)."""
        held = self._held.get("held")
        if held is None:
            try:  # per track (a sweep makes a Receptance per speed)
                held = _HELD_BY_RIGID_SOIL.get(self.track)
            except TypeError:  # an unhashable track
                held = None
            if held is None:
                n = getattr(self.track, "soil_directions", None)
                try:
                    dofs = self.track.dynamic_stiffness(np.ones(1), np.ones(1)).shape[-1]
                except (AttributeError, TypeError):
                    dofs = None
                held = n is not None and dofs == n
                with contextlib.suppress(TypeError):
                    if len(_HELD_BY_RIGID_SOIL) >= 64:
                        _HELD_BY_RIGID_SOIL.clear()
                    _HELD_BY_RIGID_SOIL[self.track] = held
            self._held["held"] = held
        return held

    @property
    def undamped(self) -> bool:
        soil_undamped = (isinstance(self.soil, WinklerFoundation) or self.soil.is_undamped)
        return soil_undamped and track_is_undamped(self.track)


_HELD_BY_RIGID_SOIL: dict = {}
"""Receptance.held_by_rigid_soil per (hashable, frozen) track."""

RESONANCE_STEP = 1.03
"""Geometric step of the candidate speeds of :func:`resonance_speed` (the coarse pass; a second
pass at 0.5 % steps covers ± two coarse steps around its minimum)."""
RESONANCE_RELEVANCE = 0.05
"""A point of the coupled dispersion curve counts only where the quasi-static |H(k)| is ≥ this
fraction of its maximum (as :data:`rail_dyn.dispersion.RELEVANCE`)."""


def ray_receptance(soil: SoilProfile, track: Any, speeds: np.ndarray, *, coupling: str = "bell",
                   soil_table: str = "full") -> tuple[np.ndarray, np.ndarray]:
    """|H(k_x, ω = k_x·v)| on the moving table's ray points k_x = ω_m/v for many speeds at once.

    Returns (k, A), both (n_speeds, n_ω): k_x (rad/m) and |H| (m/N), with A = 0 beyond the
    coupling cut-off. The strip flexibilities on all rays are one matrix product of the cached
    table with the stacked product-integration weights (the same sums a solve forms one speed at
    a time, :class:`rail_dyn.soil.green.RayValues`), so a new speed costs no solve: this is the
    cheap resonance indicator behind :func:`resonance_speed`.
    """
    from ..soil import green

    v = np.asarray(speeds, dtype=float)
    table = green.moving_table(soil, coupling, track.bell_sigma, soil_table=soil_table)
    prod = green.table_products(table, v)
    omega = table.omega
    pre = omega / np.pi * green.coupling_post_factor(coupling, omega[None, :] / v[:, None],
                                                     track.bell_sigma)
    k = omega[None, :] / v[:, None]
    live = k <= table.k_max
    strip = _PointStrip(zz=(pre * prod["zz"])[live], xx=(pre * (prod["rr"] + prod["tt"]))[live],
                        xz=(-1j * pre * prod["rz"])[live], k_max=table.k_max)
    A = np.zeros(k.shape)
    # k_x < 0 with ω > 0 is the ray of a load moving at +v (ω = −k_x v); the table's values
    # there need no conjugation
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        H = np.abs(track.rail_receptance(-k[live], np.broadcast_to(omega, k.shape)[live],
                                         strip))
    A[live] = np.where(np.isfinite(H), H, 0.0)
    return k, A


@dataclass(frozen=True)
class _PointStrip:
    """Strip flexibility components on given points (the attributes of StripFlexibility)."""

    zz: np.ndarray
    xx: np.ndarray
    xz: np.ndarray
    k_max: float


def _dispersion_minimum(v: np.ndarray, k: np.ndarray, A: np.ndarray, k_static: np.ndarray,
                        a_static: np.ndarray) -> float:
    """min over the rays' frequencies of c(ω), the speed maximising |H| at that frequency
    (parabola in ln v), counting only points whose wavenumber ω/c the track responds to
    (``a_static``: the |H| of the slowest ray on its wavenumbers ``k_static``, ≥
    RESONANCE_RELEVANCE of its maximum); NaN if the maximum is at an end of ``v`` for every
    frequency."""
    jmax = np.argmax(A, axis=0)
    cols = np.flatnonzero((jmax > 0) & (jmax < v.size - 1))
    if cols.size == 0:
        return math.nan
    jj = jmax[cols]
    a, b, d = A[jj - 1, cols], A[jj, cols], A[jj + 1, cols]
    den = a - 2 * b + d
    shift = np.clip(np.where(den != 0, 0.5 * (a - d) / np.where(den != 0, den, 1.0), 0.0),
                    -0.5, 0.5)
    lv = np.log(v)
    c = np.exp(lv[jj] + shift * (lv[jj + 1] - lv[jj - 1]) / 2)
    pos = a_static > 0
    if not pos.any():
        return math.nan
    at = np.interp(np.log(k[jj, cols] * v[jj] / c), np.log(k_static[pos]), a_static[pos])
    keep = at >= RESONANCE_RELEVANCE * a_static.max()
    return float(c[keep].min()) if keep.any() else math.nan


def resonance_speed(soil: SoilProfile, track: Any, v_lo: float, v_hi: float, *,
                    coupling: str = "bell", soil_table: str = "full") -> float:
    """The lowest phase velocity (m/s) of the coupled track–soil dispersion curve within
    [v_lo, v_hi] — the speed at which the ray ω = k·v first touches the resonance locus of the
    rail receptance, where a lightly damped system has its critical-speed peak — from
    :func:`ray_receptance` (no solve). NaN when the locus has no minimum inside the range.

    Two passes: candidate speeds in geometric steps of RESONANCE_STEP over the range, then 0.5 %
    steps over ± two coarse steps around the first pass's minimum.
    """
    n = max(int(math.log(v_hi / v_lo) / math.log(RESONANCE_STEP)) + 2, 4)
    v = np.geomspace(v_lo, v_hi, n)
    k, A = ray_receptance(soil, track, v, coupling=coupling, soil_table=soil_table)
    static = (k[0], A[0])
    c = _dispersion_minimum(v, k, A, *static)
    if not math.isfinite(c):
        return c
    lo, hi = max(c / RESONANCE_STEP**2, v_lo), min(c * RESONANCE_STEP**2, v_hi)
    fine = np.geomspace(lo, hi, max(int(math.log(hi / lo) / math.log(1.005)) + 2, 4))
    # the slowest ray of the first pass stays the quasi-static reference of the relevance test
    k, A = ray_receptance(soil, track, fine, coupling=coupling, soil_table=soil_table)
    c_fine = _dispersion_minimum(fine, k, A, *static)
    return c_fine if math.isfinite(c_fine) else c


def load_spectrum(train: Train, k: np.ndarray) -> np.ndarray:
    """P̂(k) = Σ_i P_i e^{−i k x′_i} with x′_i = −positions_i (N), complex, shape of ``k``."""
    d = np.asarray(train.positions, dtype=float)
    P = np.asarray(train.loads, dtype=float)
    phase = np.multiply.outer(k, d)
    # real cos/sin and a plain reduction: no complex exp, no BLAS call (whose thread pool is
    # slow when the machine is oversubscribed)
    return (np.cos(phase) * P).sum(axis=-1) + 1j * (np.sin(phase) * P).sum(axis=-1)


_SPECTRA: dict[tuple, np.ndarray] = {}
_SPECTRA_KEPT = 16
_SPECTRA_LOCK = threading.Lock()


def load_spectrum_on_grid(train: Train, grid: MovingGrid) -> np.ndarray:
    """:func:`load_spectrum` on ``grid.k`` = (n+½)Δk by the recurrence e^{ik_{n+1}d} =
    e^{ik_n d}·e^{iΔk d} (cumulative product; relative round-off ≈ n·1e-16)."""
    d = np.asarray(train.positions, dtype=float)
    P = np.asarray(train.loads, dtype=float)
    n = grid.n // 2
    # P̂ depends on the train and Δk only, not on the speed: the speeds of a sweep share
    # windows (Δk), and a grid of N points on a window uses the first N/2 values of any longer
    # grid's — keep the longest per (train, Δk) and hand out prefixes (bit-identical)
    key = (d.tobytes(), P.tobytes(), float(grid.dk))
    cached = _SPECTRA.get(key)
    if cached is not None and cached.size >= n:
        return cached[:n]
    step = np.exp(1j * grid.dk * d)
    z = np.empty((n, d.size), dtype=complex)
    z[0] = np.exp(0.5j * grid.dk * d)
    z[1:] = step
    np.cumprod(z, axis=0, out=z)
    out = (z * P).sum(axis=-1)
    out.setflags(write=False)
    with _SPECTRA_LOCK:  # study workers are threads
        if len(_SPECTRA) >= _SPECTRA_KEPT:
            _SPECTRA.pop(next(iter(_SPECTRA)), None)
        _SPECTRA[key] = out
    return out


@dataclass(frozen=True)
class MovingSolution:
    """Raw moving-frame solution: grid, receptance on grid.k, profile w(x′) upward (m), notes."""

    grid: MovingGrid
    H: np.ndarray
    profile: np.ndarray
    decay_length: float
    warnings: tuple[str, ...]


def _check_not_singular(rec: Receptance, speed: float, H: np.ndarray) -> None:
    """Undamped system: the dynamic stiffness 1/H must stay positive and away from 0 on the
    speed line; a zero (or sign change) means the speed is at/above the critical speed."""
    D = 1.0 / H[H != 0]  # H = 0 where the bell holds the rail (no singularity there)
    if D.size == 0:
        return
    scale = abs(D[0])
    if np.any(D.real <= 0) or np.min(np.abs(D)) < SINGULAR_TOL * scale:
        raise SolverInputError(
            f"the undamped system (soil and track loss factors all 0) is singular at or "
            f"above its critical speed; {speed:.4g} m/s is there. Give the soil a loss "
            f"factor eta > 0 (or the track a loss > 0) to get a finite steady state",
            field="speed")


def _receptance_rows(rec: Any, k: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """H on ``k`` for every speed, shape (n_speeds, k.size): ``rec.many`` where the receptance
    has it (:class:`Receptance`), else one ``rec(k, v)`` per speed (e.g. the strain-compatible
    soil's receptance of :mod:`rail_dyn.soil.equivalent_linear`)."""
    if hasattr(rec, "many"):
        return rec.many(k, speeds)
    return np.stack([np.asarray(rec(k, float(v)), dtype=complex) for v in speeds])


def _check_grid_overrides(train_length: float, n_k: Any, window: Any,
                          dx: Any) -> tuple[int | None, float | None, float | None]:
    if window is not None:
        window = float(window)
        if not (math.isfinite(window) and window > train_length):
            raise SolverInputError(f"must exceed the train length {train_length:g} m, got "
                                   f"{window:g} m", field="window")
    if dx is not None:
        dx = float(dx)
        if not (math.isfinite(dx) and dx > 0):
            raise SolverInputError(f"must be finite and > 0 m, got {dx}", field="dx")
    if n_k is not None:
        if isinstance(n_k, bool) or int(n_k) != n_k or int(n_k) < 8:
            raise SolverInputError(f"must be an integer >= 8, got {n_k!r}", field="n_k")
        n_k = int(n_k)
    return n_k, window, dx


def _resolve_grids(rec: Any, speeds: Any, train_length: float, *,
                   n_k: int | None = None, window: float | None = None,
                   dx: float | None = None) -> list[tuple[MovingGrid, np.ndarray, float,
                                                          list[str]]]:
    """Apply the grid rule of :mod:`rail_dyn.solvers.grids` (or the user's overrides) to every
    speed of ``speeds`` (m/s): per speed (grid, H on grid.k, decay length m, notes).

    The rule is the one-speed rule applied per speed; only the evaluation is shared. Every speed
    starts on the same window, so the first receptance evaluation is one (n_speeds × n_k) call;
    each later attempt (a longer window) evaluates together the speeds that need the same
    window and the same wavenumber cap (the same k), and the grid quantities (tail cut-off,
    relevant wavelength, resonance width) are computed row by row on those arrays
    (:func:`~rail_dyn.solvers.grids.tail_cutoffs` and its siblings, which the one-speed
    functions call too), so each speed's grid and H are those of a solve on its own."""
    v = [float(s) for s in speeds]
    min_margin = MIN_MARGIN_WINKLER if isinstance(rec.soil, WinklerFoundation) else MIN_MARGIN_SOIL
    n_k, window, dx = _check_grid_overrides(train_length, n_k, window, dx)
    auto = n_k is None and dx is None
    length = [window if window is not None else train_length + 2.0 * min_margin] * len(v)
    k_cap = [math.pi / DX_MIN] * len(v)
    # per speed: (grid, H, k_peak, fwhm) of its latest attempt
    state: list[tuple[MovingGrid, np.ndarray, float, float] | None] = [None] * len(v)
    undamped = rec.undamped
    todo = list(range(len(v)))
    for attempt in range(MAX_DOUBLINGS + 1):
        if not todo:
            break
        groups: dict[tuple[float, float], list[int]] = {}
        for j in todo:
            groups.setdefault((length[j], k_cap[j]), []).append(j)
        todo = []
        for (L, cap), idx in groups.items():
            sp = np.array([v[j] for j in idx])
            if auto:
                k_all = window_wavenumbers(L, cap)
                H_all = _receptance_rows(rec, k_all, sp)
                a = np.abs(H_all)
                dx_rule = np.minimum(math.pi / tail_cutoffs(k_all, a, TAIL_TOL),
                                     relevant_wavelengths(k_all, a) / PPW_AUTO)
                ns = [min(power_of_two_at_least(L / float(d)), 2 * k_all.size) for d in dx_rule]
                rows_H = [H_all[r, : n // 2] for r, n in enumerate(ns)]
            else:
                n = n_k if n_k is not None else power_of_two_at_least(L / dx)
                ns = [n] * len(idx)
                H_all = _receptance_rows(rec, centred_grid(train_length, L, n).k, sp)
                rows_H = list(H_all)
            if attempt == 0 and undamped:
                for j, H in zip(idx, rows_H, strict=True):
                    _check_not_singular(rec, v[j], H)
            by_n: dict[int, list[int]] = {}
            for r, n in enumerate(ns):
                by_n.setdefault(n, []).append(r)
            for n, rows in by_n.items():
                grid = centred_grid(train_length, L, n)
                A = (np.abs(H_all[rows, : n // 2]) if auto else np.abs(H_all[rows]))
                k_pks, fwhms = resonance_widths(grid.k, A)
                for r, k_pk, fwhm in zip(rows, k_pks.tolist(), fwhms.tolist(), strict=True):
                    j = idx[r]
                    state[j] = (grid, rows_H[r], k_pk, fwhm)
                    if auto:  # a longer window keeps this spacing: evaluate no further
                        k_cap[j] = 1.01 * grid.k_max
                    if window is not None or L >= MAX_WINDOW:
                        continue
                    need = max(min_margin, N_DECAY * 2.0 / fwhm)
                    resolved = fwhm >= 4.0 * grid.dk
                    if resolved and L >= train_length + 2.0 * need - 1e-9:
                        continue
                    length[j] = min(max(train_length + 2.0 * need,
                                        2.0 * L if not resolved else 0.0), MAX_WINDOW)
                    todo.append(j)
    out = []
    for speed, st in zip(v, state, strict=True):
        grid, H, k_pk, fwhm = st
        decay = 2.0 / fwhm
        notes: list[str] = []
        lam = relevant_wavelength(grid.k, np.abs(H))
        ppw = lam / grid.dx
        if ppw < PPW_MIN:
            notes.append(f"wavenumber grid too coarse for {speed:.4g} m/s: {ppw:.1f} points per "
                         f"wavelength (λ = {lam:.3g} m, Δx = {grid.dx:.3g} m); use a smaller dx "
                         f"or a larger n_k")
        if fwhm < 4.0 * grid.dk:
            notes.append(f"wavenumber step too coarse for {speed:.4g} m/s: the response peak at "
                         f"k = {k_pk:.3g} rad/m is {fwhm / grid.dk:.1f} steps wide (Δk = "
                         f"{grid.dk:.3g} rad/m); decay length ≈ {decay:.3g} m exceeds the "
                         f"window {grid.length:.4g} m — enlarge the window")
        out.append((grid, H, decay, notes))
    return out


def _solve_groups(rec: Any, train: Train, speeds: Any, *, n_k: int | None = None,
                  window: float | None = None, dx: float | None = None
                  ) -> tuple[list[tuple[MovingGrid, np.ndarray, float, list[str]]],
                             dict[MovingGrid, tuple[list[int], np.ndarray]]]:
    """The grids of :func:`_resolve_grids` and, per distinct grid, (the speeds' indices, their
    upward profiles w(x′) as rows, m): one load spectrum, one product and one batched inverse
    FFT per grid."""
    length = float(max(train.positions) - min(train.positions))
    resolved = _resolve_grids(rec, speeds, length, n_k=n_k, window=window, dx=dx)
    by_grid: dict[MovingGrid, list[int]] = {}
    for j, (grid, *_rest) in enumerate(resolved):
        by_grid.setdefault(grid, []).append(j)
    profiles = {}
    for grid, idx in by_grid.items():
        H = np.stack([resolved[j][1] for j in idx])
        Y = -H * load_spectrum_on_grid(train, grid)  # upward displacement
        profiles[grid] = (idx, transform_profile(grid, Y))
    return resolved, profiles


def solve_moving_many(rec: Any, train: Train, speeds: Any, *, n_k: int | None = None,
                      window: float | None = None,
                      dx: float | None = None) -> list[MovingSolution]:
    """:func:`solve_moving` for every speed of ``speeds`` (m/s), solved together: the same grid
    rule per speed (:func:`_resolve_grids`), the receptance of all speeds on a common window as
    one array, one inverse FFT per distinct grid. Solution i equals ``solve_moving(rec, train,
    speeds[i])`` (tests/solvers/test_moving_batch.py)."""
    resolved, profiles = _solve_groups(rec, train, speeds, n_k=n_k, window=window, dx=dx)
    out: list[MovingSolution | None] = [None] * len(resolved)
    for idx, w in profiles.values():
        for r, j in enumerate(idx):
            grid, H, decay, notes = resolved[j]
            out[j] = MovingSolution(grid=grid, H=H, profile=w[r], decay_length=decay,
                                    warnings=tuple(notes))
    return out


def solve_moving(rec: Receptance, train: Train, speed: float, *, n_k: int | None = None,
                 window: float | None = None, dx: float | None = None) -> MovingSolution:
    """The moving-frame profile of ``train`` at ``speed`` (m/s) for the receptance ``rec``."""
    return solve_moving_many(rec, train, [speed], n_k=n_k, window=window, dx=dx)[0]


def _check_moving_options(soil: Any, coupling: str, f_max: float | None,
                          soil_table: str) -> None:
    _check_soil(soil)
    if coupling not in COUPLINGS:
        raise SolverInputError(f"unknown coupling {coupling!r}; use one of {COUPLINGS}",
                               field="coupling")
    if f_max is not None and not (math.isfinite(float(f_max)) and float(f_max) > 0):
        raise SolverInputError(f"must be finite and > 0 Hz, got {f_max}", field="f_max")
    if soil_table not in SOIL_TABLES:
        raise SolverInputError(f"unknown soil table resolution {soil_table!r}; use one of "
                               f"{SOIL_TABLES}", field="soil_table")


def _supersonic_note(soil: Any, v: float) -> list[str]:
    if isinstance(soil, SoilProfile) and v >= soil.cp_min:
        return [f"supersonic: {v:.4g} m/s is at or above the lowest P-wave speed "
                f"{soil.cp_min:.4g} m/s; the steady-state solution exists only thanks to "
                f"soil damping (loss factor eta)"]
    return []


@dataclass(frozen=True)
class MovingPeaks:
    """Peaks of many moving-solver runs (:func:`simulate_moving_peaks`), one entry per speed:
    ``speed`` (m/s), ``peak_up``, ``peak_down``, ``peak_to_peak`` (m, upward positive, as
    :class:`~rail_dyn.results.Result`), ``warnings`` (per speed, the Result's messages)."""

    speed: np.ndarray
    peak_up: np.ndarray
    peak_down: np.ndarray
    peak_to_peak: np.ndarray
    warnings: tuple[tuple[str, ...], ...]


def simulate_moving_peaks(soil: SoilProfile | WinklerFoundation, track: Any, train: Train,
                          speeds: Any, *, coupling: str = "bell", f_max: float | None = None,
                          n_k: int | None = None, window: float | None = None,
                          dx: float | None = None, soil_table: str = "full") -> MovingPeaks:
    """The peaks of :func:`simulate_moving` at every speed of ``speeds`` (m/s) from one batched
    solve (:func:`solve_moving_many`) and the peak rule of the Result
    (:func:`rail_dyn.results.refined_extremes`), without a Result per speed: what a speed sweep
    needs. Entry i equals ``simulate_moving(soil, track, train, speeds[i], ...)``'s peak_up,
    peak_down, peak_to_peak and warnings (tests/solvers/test_moving_batch.py); the same inputs
    are checked and the same MovingSolverWarnings issued."""
    from ..results import refined_extremes

    v = np.array([check_speed(s) for s in np.atleast_1d(np.asarray(speeds, dtype=float))])
    _check_moving_options(soil, coupling, f_max, soil_table)
    rec = Receptance(soil, track, coupling, None if f_max is None else float(f_max), soil_table)
    resolved, profiles = _solve_groups(rec, train, v, n_k=n_k, window=window, dx=dx)
    up, down = np.empty(v.size), np.empty(v.size)
    for idx, w in profiles.values():
        up[idx] = refined_extremes(w, +1)
        down[idx] = refined_extremes(w, -1)
    notes = tuple(tuple(_supersonic_note(soil, float(s)) + res[3])
                  for s, res in zip(v, resolved, strict=True))
    for speed_notes in notes:
        for note in speed_notes:
            _warnings.warn(note, MovingSolverWarning, stacklevel=2)
    return MovingPeaks(speed=v, peak_up=up, peak_down=down, peak_to_peak=up - down,
                       warnings=notes)


def simulate_moving(soil: SoilProfile | WinklerFoundation, track: Any, train: Train,
                    speed: float, *, coupling: str = "bell",
                    f_max: float | None = None, n_k: int | None = None,
                    window: float | None = None, dx: float | None = None,
                    soil_table: str = "full",
                    progress: Callable[[int, int], None] | None = None) -> Result:
    """Steady-state moving-frame response (module docstring) → :class:`Result` (method "moving").

    Parameters
    ----------
    soil : SoilProfile or WinklerFoundation.
    track : a track model with ``rail_receptance`` and ``bell_sigma`` (rail_dyn.track).
    train : rail_dyn.trains.Train.
    speed : m/s, > 0.
    coupling : "bell" (default) or "width" (DESIGN §2.2).
    f_max : Hz, passed to the soil table (None: the table's default).
    n_k, window, dx : grid overrides — number of samples N (power of two), window L (m), spacing
        Δx (m). Default: the rule of :mod:`rail_dyn.solvers.grids`.
    soil_table : "full" (default) or "coarse": the resolution of the soil table
        (:data:`rail_dyn.soil.green.TABLE_RESOLUTIONS`). "coarse" is the progressive first
        answer for a new soil — a fraction of the kernel points, peak-to-peak within 2 % of
        "full" (tests/solvers/test_moving_table.py); ask
        :func:`rail_dyn.soil.green.moving_table_ready` whether the full table is cached.
    progress : callable(done, total) or None.
    """
    v = check_speed(speed)
    _check_moving_options(soil, coupling, f_max, soil_table)
    if progress:
        progress(0, 1)
    rec = Receptance(soil, track, coupling, None if f_max is None else float(f_max), soil_table)
    notes = _supersonic_note(soil, v)
    sol = solve_moving(rec, train, v, n_k=n_k, window=window, dx=dx)
    notes.extend(sol.warnings)
    for note in notes:
        _warnings.warn(note, MovingSolverWarning, stacklevel=2)
    g = sol.grid
    meta = {"solver": "moving", "coupling": coupling, "f_max": f_max, "soil_table": soil_table,
            "soil": type(soil).__name__, "n_k": g.n, "dx": g.dx, "window": g.length,
            "dk": g.dk, "k_max": g.k_max, "x0": g.x0, "decay_length": sol.decay_length,
            "tail_tol": TAIL_TOL, "grid": "override" if (n_k or window or dx) else "auto"}
    res = Result.from_moving_profile(speed=v, train=train, x_prime=g.x, profile=sol.profile,
                                     warnings=notes, meta=meta)
    if progress:
        progress(1, 1)
    return res


__all__ = ["MovingPeaks", "MovingSolverWarning", "MovingSolution", "Receptance",
           "load_spectrum", "load_spectrum_on_grid", "ray_receptance", "resonance_speed",
           "simulate_moving", "simulate_moving_peaks", "solve_moving", "solve_moving_many",
           "track_is_undamped"]
