"""Green's functions of the track–soil coupling built on the surface flexibilities (DESIGN §2.2).

Strip flexibility
-----------------
A coupling point loads the soil with a distributed unit load of transform W and its displacement
is read with the same distribution. Along the track (wavenumber k_x) the *strip flexibility* is

    F_zz(k_x, ω) = (1/2π) ∫ G_zz(√(k_x²+k_y²), ω) · W(k_x, k_y) dk_y                      (m²/N)

with ``coupling="bell"``: W = exp(−(k_x²+k_y²)σ²/2) (the seed's Gaussian bell read at its centre)
or ``coupling="width"``: W = exp(−k_y²σ²) (Sheng et al. 1999: Gaussian across the width, averaged
with the same Gaussian). Horizontal (longitudinal) and coupling terms follow from rotating the
P-SV/SH flexibilities of the kernel: G_xx = rr·k_x²/k² + tt·k_y²/k², G_xz = i·rz·k_x/k (û_x per
q̂_z; û_z per q̂_x is −G_xz).

Quadrature (exact for linear interpolation)
--------------------------------------------
With k = ω·s and k_x = ω·σ (slownesses), dk_y = k dk/√(k²−k_x²) and

    F_zz(σ, ω) = (ω/π) ∫_σ^∞ g(s) · s/√(s²−σ²) ds,      g(s) = G_zz(ωs, ω)·W(ωs).

g is sampled on the fixed slowness grid of :mod:`rail_dyn.soil.table_grids` (which resolves every
pole) and integrated by *product integration*: g linear between samples, the weight s/√(s²−σ²) —
with its integrable singularity at s = σ — integrated in closed form. The weights depend on σ
only, so F on the ray σ = 1/v of a train at speed v is one weighted sum over a cached table: a new
speed costs no kernel evaluation.

Nodal flexibility (finite solver)
---------------------------------
G(x, ω) = (1/2π) ∫ F(k_x, ω) e^{i k_x x} dk_x between coupling points a distance x apart. F is
known on the non-uniform points k_x = ω·σ_i; it is integrated exactly (piecewise linear) over the
cells of a fine uniform grid (so sharp peaks keep their area) and transformed by FFT, with the
exact cell integral of the cosine (a sinc factor). For the bell the result equals the seed's
single-axis Hankel transform G(r) = (1/2π)∫ G_zz W J0(kr) k dk (:func:`nodal_flexibility_hankel`,
an independent route used in the tests). For ``width`` the point in x is smeared uniformly over the
node's tributary length dx (load and reading), since a load concentrated on a line has a
logarithmically infinite displacement under it.

Time/space convention of the project: fields ∝ exp(+i(ωt + k_x x)); X(−ω) = conj X(ω).
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import PPoly

from ..cache import CACHE
from .kernel import KERNEL_COUNTER, as_frequency, positive_half, surface_flexibility
from .layers import SoilProfile
from .ray_spline import not_a_knot_spline, strip_values
from .strip_sums import segment_weight_stack, table_strip_sums
from .table_grids import (
    MIDPOINT_TOL,
    cutoff_wavenumber,
    default_rel,
    halve_steps,
    ladder_window,
    moving_frequency_grid,
    slowness_grid,
)
from .table_ops import fill_table, live_ends, live_wavenumbers, row_sums

__all__ = ["StripFlexibility", "NodalFlexibility", "strip_flexibility",
           "strip_flexibility_on_ray", "nodal_flexibility", "nodal_flexibility_hankel",
           "ladder_window", "KERNEL_COUNTER", "V_MAX_TABLE", "segment_weights",
           "coupling_weight", "coupling_post_factor", "RayValues", "ray_values", "ray_values_batch",
           "table_products"]

V_MAX_TABLE = 400.0     # m/s: the moving table reaches the coupling cut-off for speeds up to this
STATIC_OMEGA_FRACTION = 1e-3   # ω used for the ω = 0 (mean) term, as a fraction of 2π/T


@dataclass(frozen=True)
class StripFlexibility:
    """Strip flexibilities on given (k_x, ω) points, m²/N (downward/downward for zz).

    ``zz`` vertical; ``xx`` longitudinal; ``xz`` = û_x per unit q̂_z (û_z per q̂_x is −xz).
    ``k_max`` (rad/m): beyond it the coupling weight is < 1e-12 and the values are 0.
    """

    zz: np.ndarray
    xx: np.ndarray
    xz: np.ndarray
    k_max: float = np.inf


@dataclass(frozen=True)
class NodalFlexibility:
    """Flexibility between coupling points j·dx apart (j = 0..n_nodes−1), m/N.

    ``omega`` (n_omega,) rad/s, ω_m = 2π m/T (m ≥ 0; ω_0 is the mean term). ``zz``, ``xx`` (even in
    the separation) and ``xz`` (odd: u_x at x_i + j·dx per unit F_z at x_i) of shape
    (n_omega, n_nodes).
    """

    omega: np.ndarray
    zz: np.ndarray
    xx: np.ndarray
    xz: np.ndarray
    dx: float
    T: float


def _check(profile: object, coupling: str, sigma: float) -> float:
    if not isinstance(profile, SoilProfile):
        raise TypeError(f"soil must be a SoilProfile, got {type(profile).__name__}")
    if coupling not in ("bell", "width"):
        raise ValueError(f"coupling must be 'bell' or 'width', got {coupling!r}")
    sigma = float(sigma)
    if not np.isfinite(sigma) or sigma <= 0:
        raise ValueError(f"sigma (coupling standard deviation) must be > 0 m, got {sigma}")
    return sigma


# --------------------------------------------------------------------------- product weights
def segment_weights(s: np.ndarray, sigma: float | np.ndarray) -> tuple[np.ndarray, ...]:
    """Product-integration weights on the grid ``s`` for the four strip kernels at slowness σ.

    Returns (w_zz, w_rr, w_tt, w_rz), each (n_s,) — or ``sigma.shape + (n_s,)`` for an array of
    slownesses, evaluated together — such that for g linear between samples
    ∫_σ^∞ g(s)·K(s) ds = Σ_j w_j g_j with K_zz = s/√(s²−σ²), K_rr = σ²/(s√(s²−σ²)),
    K_tt = K_zz − K_rr, K_rz = σ/√(s²−σ²).
    """
    sigma = np.asarray(sigma, dtype=float)
    # compiled (strip_sums.segment_weight_stack: the same closed forms segment by segment;
    # tests/soil/test_green.py checks it against these formulas in NumPy)
    w = segment_weight_stack(s, sigma)
    return tuple(w[c].reshape(sigma.shape + (s.size,)) for c in range(4))


def _weights_matrix(s: np.ndarray, sigmas: np.ndarray) -> np.ndarray:
    """Stacked weights (4, n_sigma, n_s) for many σ (cached per grid by the caller)."""
    return segment_weight_stack(s, np.asarray(sigmas, dtype=float))


# --------------------------------------------------------------------------- kernel tables
def coupling_weight(coupling: str, k: np.ndarray, sigma: float) -> np.ndarray:
    """The coupling's load transform W at radial wavenumber ``k`` (rad/m): exp(−k²σ²/2) for
    ``"bell"``, exp(−k²σ²) for ``"width"`` (its k_x part is :func:`coupling_post_factor`)."""
    if coupling == "bell":
        return np.exp(-0.5 * (k * sigma) ** 2)
    return np.exp(-((k * sigma) ** 2))


def coupling_post_factor(coupling: str, kx: ArrayLike, sigma: float) -> np.ndarray:
    """The k_x part taken out of the `width` weight exp(−k_y²σ²) = exp(−k²σ²)·exp(+k_x²σ²)."""
    if coupling == "bell":
        return np.ones_like(np.asarray(kx, dtype=float))
    return np.exp((np.asarray(kx) * sigma) ** 2)


@dataclass(frozen=True)
class KernelTable:
    """g_c(s_j, ω_m) = G_c(ω_m s_j, ω_m)·W(ω_m s_j) for c = zz, rr, tt, rz; arrays (n_ω, n_s).

    ``ends`` (n_ω,) int: row m is 0 from column ``ends[m]`` on (k = ω_m·s_j > k_max there; the
    live points of a row are a prefix because s increases); None: computed on first use."""

    omega: np.ndarray
    s: np.ndarray
    zz: np.ndarray
    rr: np.ndarray
    tt: np.ndarray
    rz: np.ndarray
    k_max: float
    ends: np.ndarray | None = None

    def live_ends(self) -> np.ndarray:
        """:attr:`ends` (computed from ω, s and k_max, and kept, for a table built without)."""
        if self.ends is None:
            # a derived field (writable like the table's arrays: one compiled signature)
            object.__setattr__(self, "ends", live_ends(self.omega, self.s, self.k_max))
        return self.ends


def kernel_table(profile: SoilProfile, omega: np.ndarray, s: np.ndarray, coupling: str,
                 sigma: float, k_max: float,
                 omega_eval: np.ndarray | None = None) -> KernelTable:
    """The table on k = ω_m·s_j (ω_m real, > 0); the kernel is evaluated at ``omega_eval``
    (default ω_m; complex ω_m − iε for the finite solver's exponential window).

    The live points (k ≤ k_max, a prefix of each row) are gathered and the table is filled by
    the compiled passes of :mod:`rail_dyn.soil.table_ops`: the same values as the NumPy
    boolean-mask form, bit for bit (tests/soil/test_table_ops.py)."""
    omega = np.asarray(omega, dtype=float)
    s = np.asarray(s, dtype=float)
    ends = live_ends(omega, s, k_max)
    kk = live_wavenumbers(omega, s, ends)
    w_at = omega if omega_eval is None else np.asarray(omega_eval)
    ww = np.repeat(w_at, ends)
    f = surface_flexibility(profile, kk, ww)
    wgt = coupling_weight(coupling, kk, sigma)
    comps = [fill_table(getattr(f, name), wgt, ends, s.size) for name in ("zz", "rr", "tt", "rz")]
    return KernelTable(omega, s, *comps, k_max=k_max, ends=ends)


def refine_slowness_grid(profile: SoilProfile, s: np.ndarray, omegas: np.ndarray, coupling: str,
                         sigma: float, k_max: float, tol: float = MIDPOINT_TOL,
                         n_sample: int = 24, max_passes: int = 8) -> np.ndarray:
    """Insert midpoints where the seed's criterion fails (see :mod:`rail_dyn.soil.table_grids`).

    The criterion is checked at ``n_sample`` log-spaced frequencies of ``omegas`` (rad/s, > 0).
    """
    w_pos = np.asarray(omegas, dtype=float)
    w_pos = w_pos[w_pos > 0]
    lo = min(max(w_pos.min(), 2 * np.pi * 0.05), w_pos.max())
    sample = np.unique(np.geomspace(lo, w_pos.max(), n_sample))
    g = _sample_g(profile, sample, s, coupling, sigma, k_max)
    # only intervals created by the last pass are checked again: one that passed keeps passing
    # (the scale max|g| only grows as points are added), so this is the full re-check's grid
    check = np.ones(s.size - 1, dtype=bool)
    for _ in range(max_passes):
        idx = np.flatnonzero(check)
        mid = 0.5 * (s[idx + 1] + s[idx])
        gm = _sample_g(profile, sample, mid, coupling, sigma, k_max)
        scale = np.abs(g).max(axis=1, keepdims=True)
        scale[scale == 0] = 1.0
        err = (np.abs(gm - 0.5 * (g[:, idx + 1] + g[:, idx])) / scale).max(axis=0)
        failed = err > tol
        bad = idx[failed]
        if bad.size == 0:
            break
        s = np.insert(s, bad + 1, mid[failed])
        g = np.insert(g, bad + 1, gm[:, failed], axis=1)
        check = np.zeros(s.size - 1, dtype=bool)
        new_left = bad + np.arange(bad.size)       # index of the left half after insertion
        check[new_left] = True
        check[new_left + 1] = True
    return s


def _sample_g(profile: SoilProfile, omegas: np.ndarray, s: np.ndarray, coupling: str,
              sigma: float, k_max: float) -> np.ndarray:
    K = omegas[:, None] * s[None, :]
    live = K <= k_max
    out = np.zeros(K.shape, complex)
    f = surface_flexibility(profile, K[live], np.broadcast_to(omegas[:, None], K.shape)[live])
    out[live] = f.zz * coupling_weight(coupling, K[live], sigma)
    return out


def _grid(profile: SoilProfile, omegas: np.ndarray, coupling: str, sigma: float,
          k_max: float, rel: float, res: TableResolution | None = None,
          s_min: float = 0.0) -> np.ndarray:
    """The refined slowness grid for a table over ``omegas`` (cached: it costs kernel calls).

    ``s_min`` (s/m): slownesses below it are not needed (the moving solver's rays have
    σ = 1/v ≥ 1/V_MAX_TABLE, and its strip integral runs over s ≥ σ); the grid keeps one point
    at or below ``s_min`` for the segment that straddles it."""
    res = TableResolution() if res is None else res
    w_min = float(np.min(omegas[omegas > 0]))
    steps = (res.body_rel, res.tail_rel, res.far_rel, res.midpoint_tol)
    key = ("sgrid", _profile_key(profile), coupling, sigma, rel, w_min, float(np.max(omegas)),
           steps, float(s_min))

    def build() -> np.ndarray:
        base = slowness_grid(profile, w_min, k_max, rel, res.body_rel, res.tail_rel,
                             res.far_rel)
        base = base[max(int(np.searchsorted(base, s_min, side="right")) - 1, 0):]
        return refine_slowness_grid(profile, base, omegas, coupling, sigma, k_max,
                                    tol=res.midpoint_tol)

    return CACHE.get_or_compute(key, build)


def _profile_key(profile: SoilProfile) -> tuple:
    return ("profile", profile.layers, profile.damping)


@dataclass(frozen=True)
class TableResolution:
    """Steps of the moving solver's soil table (:func:`moving_table`), relative unless noted.

    ``omega_rel`` over 0.2–60 Hz and ``omega_tail_rel`` outside (log-spaced ω, the ray
    interpolation of :func:`strip_flexibility_on_ray`); slowness steps ``body_rel`` (body-wave
    region), ``s_rel`` (surface-wave band; None: η_min/5 clipped to [0.1 %, 0.4 %]),
    ``tail_rel`` (evanescent tail next to the band, growing 5 % per step to ``far_rel``), then
    the seed's midpoint refinement to ``midpoint_tol`` (:mod:`rail_dyn.soil.table_grids`).
    ``halve`` > 0 inserts a midpoint into every step of both
    final grids that many times (the convergence check of the tests).
    """

    omega_rel: float = 7.5e-3
    omega_tail_rel: float = 0.03
    s_rel: float | None = None
    body_rel: float = 0.05
    tail_rel: float = 0.03
    far_rel: float = 0.03
    midpoint_tol: float = MIDPOINT_TOL
    halve: int = 0


TABLE_RESOLUTIONS = {
    "full": TableResolution(omega_rel=0.015, omega_tail_rel=0.06, s_rel=0.008, body_rel=0.1,
                            tail_rel=0.03, far_rel=0.1),
    "coarse": TableResolution(omega_rel=0.04, omega_tail_rel=0.12, s_rel=0.025, body_rel=0.15,
                              tail_rel=0.12, far_rel=0.2, midpoint_tol=0.04),
}
"""Named resolutions of the moving table. ``"full"`` (default): steps chosen so that halving
every step of both grids changes the peak-to-peak by < 0.5 % from 0.5 to 1.5 × the critical speed
(measured ≤ 0.21 % on Ledsgaard and peat over sand, tests/solvers/test_moving_table.py), with the
seed's 1 % midpoint criterion on the slowness grid — about a third of the points of the
``TableResolution()`` defaults (which the finite solver's nodal tables keep). ``"coarse"``: the
progressive first answer, ≤ 2 % off "full" in peak-to-peak (measured ≤ 1.1 %) with about a
quarter of its points."""


def table_resolution(soil_table: str | TableResolution) -> TableResolution:
    """The :class:`TableResolution` named ``soil_table`` ("full" | "coarse"), or itself."""
    if isinstance(soil_table, TableResolution):
        return soil_table
    try:
        return TABLE_RESOLUTIONS[soil_table]
    except (KeyError, TypeError):
        raise ValueError(f"soil_table must be one of {sorted(TABLE_RESOLUTIONS)}, got "
                         f"{soil_table!r}") from None


def _moving_key(profile: SoilProfile, coupling: str, sigma: float, rel: float | None,
                res: TableResolution) -> tuple:
    rel = default_rel(profile) if rel is None and res.s_rel is None else (
        float(rel) if rel is not None else res.s_rel)
    return ("moving_table", _profile_key(profile), coupling, float(sigma), rel, res), rel


def moving_table(profile: SoilProfile, coupling: str = "bell", sigma: float = 1.5,
                 rel: float | None = None,
                 soil_table: str | TableResolution = "full") -> KernelTable:
    """The cached kernel table of the moving solver (log-spaced ω, fixed slowness grid) at the
    resolution ``soil_table`` ("full" | "coarse" | a :class:`TableResolution`); ``rel``
    overrides the slowness step of the surface-wave band. It serves speeds up to
    ``V_MAX_TABLE`` (400 m/s): slownesses below 1/V_MAX_TABLE, which no such ray integrates
    over, are not evaluated (a third of Ledsgaard's points); a faster load would see its strip
    integral start at 1/V_MAX_TABLE (and, as before, a rigid soil beyond the top frequency)."""
    sigma = _check(profile, coupling, sigma)
    res = table_resolution(soil_table)
    k_max = cutoff_wavenumber(coupling, sigma)
    key, rel = _moving_key(profile, coupling, sigma, rel, res)

    def build() -> KernelTable:
        omega = moving_frequency_grid(profile, k_max, V_MAX_TABLE, res.omega_rel,
                                      res.omega_tail_rel)
        s = _grid(profile, omega, coupling, sigma, k_max, rel, res, s_min=1.0 / V_MAX_TABLE)
        omega = halve_steps(omega, res.halve, geometric=True)
        s = halve_steps(s, res.halve)
        return kernel_table(profile, omega, s, coupling, sigma, k_max)

    return CACHE.get_or_compute(key, build)


def moving_table_ready(profile: SoilProfile, coupling: str = "bell", sigma: float = 1.5,
                       soil_table: str | TableResolution = "full") -> bool:
    """True when the moving solver's table for this soil is already cached (a run is then
    arithmetic plus one FFT); no computation. The dashboard asks it to decide whether to show a
    ``soil_table="coarse"`` answer first."""
    sigma = _check(profile, coupling, sigma)
    key, _ = _moving_key(profile, coupling, sigma, None, table_resolution(soil_table))
    return key in CACHE


_BLAS = None
_BLAS_HELD: dict = {"open": 0, "limiter": None}
"""How many :func:`one_blas_thread` contexts are open (BLAS is at one thread while > 0) and
the threadpoolctl limiter that restores the original thread counts."""
_BLAS_LOCK = threading.Lock()


def _controller():
    global _BLAS
    if _BLAS is None:
        from threadpoolctl import ThreadpoolController

        _BLAS = ThreadpoolController()
    return _BLAS


def _single_thread_blas():
    """BLAS on one thread for one product; nothing to do inside :func:`one_blas_thread` (a
    threadpoolctl limit queries and sets every loaded BLAS library: ~0.15 ms a product, a tenth
    of a moving solve)."""
    if _BLAS_HELD["open"]:
        return contextlib.nullcontext()
    return _controller().limit(limits=1, user_api="blas")


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """BLAS on one thread while the context is open (in any thread; nested and concurrent
    contexts share one limit, restored when the last closes): the study executors hold it
    around their cases, whose workers are the parallelism."""
    with _BLAS_LOCK:
        if _BLAS_HELD["open"] == 0:
            _BLAS_HELD["limiter"] = _controller().limit(limits=1, user_api="blas")
        _BLAS_HELD["open"] += 1
    try:
        yield
    finally:
        with _BLAS_LOCK:
            _BLAS_HELD["open"] -= 1
            if _BLAS_HELD["open"] == 0:
                _BLAS_HELD.pop("limiter").restore_original_limits()
                _BLAS_HELD["limiter"] = None


class RayValues:
    """The per-speed part of the strip flexibility on the ray σ = 1/v: the table products with
    the exact product-integration weights at σ and their cubic splines in log k_x, computed per
    component on first use. :meth:`strip` evaluates them on any k_x — the moving solver asks
    for several k grids at one speed (window doubling), which then cost spline evaluations only.
    """

    def __init__(self, table: KernelTable, speed: float, coupling: str, sigma: float,
                 products: dict[str, np.ndarray] | None = None) -> None:
        self.table, self.speed = table, speed
        self.coupling, self.sigma = coupling, sigma
        # the table products Σ_j g_j w_j per kernel component ("zz", "rr", "tt", "rz"), when
        # computed for many speeds at once (:func:`ray_values_batch`)
        self._products = products or {}
        self._rows = int(np.searchsorted(table.omega, table.k_max * speed, side="right")) + 1
        self._col0 = max(int(np.searchsorted(table.s, 1.0 / speed)) - 1, 0)
        self._pre = table.omega / np.pi * coupling_post_factor(coupling, table.omega / speed,
                                                               sigma)
        self.kr = table.omega / speed
        self.lkr = np.log(self.kr)
        self._weights: tuple[np.ndarray, ...] | None = None
        self._splines: dict[str, PPoly] = {}

    def spline(self, name: str) -> tuple[PPoly, float]:
        """(spline of k_x·F in log k_x on the ray points, its last abscissa) of ``name``."""
        if name not in self._splines:
            t = self.table
            # only rows with k_x = ω/v ≤ k_max and columns with s ≥ σ = 1/v contribute
            m, j = self._rows, self._col0
            if self._weights is None:
                # the weights from column j on (every segment below it lies under σ: zero
                # weight, as in table_products); w[k] below is the weight of column j + k
                self._weights = segment_weights(t.s[j:], 1.0 / self.speed)
            w_zz, w_rr, w_tt, w_rz = self._weights

            def dot(tab: np.ndarray, i: int) -> np.ndarray:
                for c in ("zz", "rr", "tt", "rz"):
                    if tab is getattr(t, c) and c in self._products:
                        return self._products[c]
                # a speed not prepared by ray_values_batch: Σ_j g_j w_j row by row, compiled
                # and GIL-free (NumPy's `@` keeps the GIL for an output this short: < 500
                # elements), each row only up to its live prefix (table_ops.row_sums)
                out = np.zeros(t.omega.size, complex)
                rows = min(m, t.omega.size)
                out[:rows] = row_sums(np.ascontiguousarray(tab), t.live_ends(), j,
                                      self._weights[i], rows)
                return out

            if name == "zz":
                vals = self._pre * dot(t.zz, 0)
            elif name == "xx":
                vals = self._pre * (dot(t.rr, 1) + dot(t.tt, 2))
            else:
                vals = 1j * self._pre * dot(t.rz, 3)
            kv = self.kr * vals
            # cubic spline of k_x·F in log k_x (error ∝ step⁴, against step² for linear
            # interpolation): what lets the ω grid of the table be twice as coarse (1.5 %)
            n = min(self._rows + 2, kv.size)
            self._splines[name] = not_a_knot_spline(self.lkr[:n], kv[:n])
        sp = self._splines[name]
        return sp, float(sp.x[-1])

    def strip(self, kx: ArrayLike, f_max: float | None = None) -> _RayStrip:
        """The strip flexibility on ``kx`` (rad/m, any sign); ``f_max`` as in
        :func:`strip_flexibility_on_ray`."""
        return _RayStrip(self, np.asarray(kx, dtype=float), f_max)


class _RayStrip:
    """Strip flexibility on a ray, computed per component on first access (Model 1 and 2 need
    only ``zz``; the longitudinal terms cost three more table products)."""

    def __init__(self, ray: RayValues, kx: np.ndarray, f_max: float | None) -> None:
        self._ray = ray
        ak = np.abs(kx)
        self._ak = np.maximum(ak, ray.kr[0])
        self._lk = np.log(self._ak)
        # beyond the cut-off (weight < 1e-12), or — only for speeds above V_MAX_TABLE — beyond
        # the table's top frequency: the soil is treated as rigid there
        beyond = (ak > ray.table.k_max) | (ak > ray.kr[-1])
        if f_max is not None:
            beyond |= ak * ray.speed > 2 * np.pi * float(f_max)
        self._beyond = beyond
        self._pos = kx > 0
        self.k_max = ray.table.k_max
        self._cache: dict[str, np.ndarray] = {}

    def _get(self, name: str) -> np.ndarray:
        if name not in self._cache:
            spline, _ = self._ray.spline(name)
            # ω = −k_x v: k_x > 0 has ω < 0 → conjugate (X(k_x, −ω) = conj X(−k_x, ω));
            # xz is odd in k_x, which flips its sign on both half-lines.
            self._cache[name] = strip_values(spline, self._lk, self._ak, self._pos,
                                             self._beyond, negate=name == "xz")
        return self._cache[name]

    zz = property(lambda self: self._get("zz"))
    xx = property(lambda self: self._get("xx"))
    xz = property(lambda self: self._get("xz"))


_BATCHED: dict[int, tuple[KernelTable, dict[tuple, RayValues]]] = {}
"""Prepared RayValues per table (id → (table, {(speed, coupling, σ): RayValues})): the last
_BATCHED_TABLES tables (study workers are threads, one table each), up to _BATCHED_KEPT speeds
per table. An entry holds its table, so an id here is never a reused one."""
_BATCHED_TABLES = 4
_BATCHED_KEPT = 512
_BATCHED_LOCK = threading.Lock()


def ray_values(profile: SoilProfile, speed: float, coupling: str = "bell", sigma: float = 1.5,
               soil_table: str | TableResolution = "full") -> RayValues:
    """The :class:`RayValues` of a load at ``speed`` (m/s) on the cached :func:`moving_table`
    (the one :func:`ray_values_batch` prepared, if it did)."""
    speed = float(speed)
    if not np.isfinite(speed) or speed <= 0:
        raise ValueError(f"speed must be finite and > 0 m/s, got {speed}")
    table = moving_table(profile, coupling, sigma, soil_table=soil_table)
    entry = _BATCHED.get(id(table))
    if entry is not None and entry[0] is table:
        ready = entry[1].get((speed, coupling, float(sigma)))
        if ready is not None:
            return ready
    return RayValues(table, speed, coupling, float(sigma))


def table_products(table: KernelTable, speeds: np.ndarray,
                   names: tuple[str, ...] = ("zz", "rr", "tt", "rz")) -> dict[str, np.ndarray]:
    """The ray sums Σ_j g_c(s_j, ω_m) w_c,j(σ = 1/v) of :class:`RayValues` for many speeds at once
    (m/s): per component c, an (n_speeds, n_ω) complex array, zero at the rows beyond the
    speed's coupling cut-off (k_x = ω/v > k_max) as in a one-speed product. One matrix product
    per component reads the table once for all speeds (a matrix-vector product per speed is
    bound by memory traffic)."""
    v = np.asarray(speeds, dtype=float)
    rows = np.searchsorted(table.omega, table.k_max * v, side="right") + 1
    m = min(int(rows.max()), table.omega.size)
    # slownesses below σ = 1/v_max have zero weight on every ray
    j = max(int(np.searchsorted(table.s, 1.0 / v.max())) - 1, 0)
    weights = dict(zip(("zz", "rr", "tt", "rz"), segment_weights(table.s[j:], 1.0 / v),
                       strict=True))
    beyond = np.arange(m)[None, :] >= rows[:, None]
    out = {}
    with _single_thread_blas():
        for c in names:
            # the weights are real: Re and Im of the table times them, two real products (half
            # the flops of the complex product of the table with complex-cast weights)
            re, im = _real_parts(table, c)
            wt = np.ascontiguousarray(weights[c])
            prod = np.zeros((v.size, table.omega.size), complex)
            prod.real[:, :m] = wt @ re[:m, j:].T
            prod.imag[:, :m] = wt @ im[:m, j:].T
            prod[:, :m][beyond] = 0.0
            out[c] = prod
    return out


_REAL_PARTS: dict[int, tuple[KernelTable, dict[str, tuple[np.ndarray, np.ndarray]]]] = {}
"""Per table (id → (table, {component: (Re, Im)})): C-contiguous real and imaginary parts of
its components for :func:`table_products`, for the last _BATCHED_TABLES tables."""


def _real_parts(table: KernelTable, c: str) -> tuple[np.ndarray, np.ndarray]:
    """(Re, Im) of ``table``'s component ``c`` as C-contiguous float arrays (kept)."""
    entry = _REAL_PARTS.get(id(table))
    if entry is None or entry[0] is not table:
        with _BATCHED_LOCK:
            while len(_REAL_PARTS) >= _BATCHED_TABLES:
                _REAL_PARTS.pop(next(iter(_REAL_PARTS)), None)
            entry = _REAL_PARTS[id(table)] = (table, {})
    parts = entry[1].get(c)
    if parts is None:
        tab = getattr(table, c)
        parts = entry[1][c] = (np.ascontiguousarray(tab.real), np.ascontiguousarray(tab.imag))
    return parts


def ray_values_batch(profile: SoilProfile, speeds: ArrayLike, coupling: str = "bell",
                     sigma: float = 1.5, soil_table: str | TableResolution = "full",
                     names: tuple[str, ...] = ("zz", "rr", "tt", "rz")) -> list[RayValues]:
    """:func:`ray_values` for many speeds (m/s) with their table products computed together
    (:func:`table_products`); :func:`ray_values` hands out these objects afterwards (up to
    _BATCHED_KEPT speeds on each of the last tables), so that a sweep that knows its next speeds
    prepares them in one pass."""
    v = np.unique(np.asarray(speeds, dtype=float))
    if v.size == 0:
        return []
    if not (np.all(np.isfinite(v)) and v[0] > 0):
        raise ValueError("speeds must be finite and > 0 m/s")
    table = moving_table(profile, coupling, sigma, soil_table=soil_table)
    prods = table_products(table, v, names)
    out = [RayValues(table, float(vi), coupling, float(sigma),
                     {c: prods[c][i] for c in names}) for i, vi in enumerate(v)]
    with _BATCHED_LOCK:  # study workers are threads
        entry = _BATCHED.pop(id(table), None)
        if entry is None or entry[0] is not table:
            entry = (table, {})
            while len(_BATCHED) >= _BATCHED_TABLES:
                _BATCHED.pop(next(iter(_BATCHED)), None)
        _BATCHED[id(table)] = entry        # the most recent table last
        kept = entry[1]
        for rv in out:
            if len(kept) >= _BATCHED_KEPT:
                kept.pop(next(iter(kept)), None)
            kept[(rv.speed, coupling, float(sigma))] = rv
    return out


class RayStrips:
    """The strip flexibilities of many speeds on the common wavenumbers ``kx`` (rad/m), one row
    per speed: row i equals ``ray_values(profile, speeds[i], ...).strip(kx, f_max)`` (the same
    table products, splines in ln k_x and clipping), each component computed on first access
    for all rows in one compiled call (:func:`rail_dyn.soil.ray_spline.strip_rows`) instead of
    a spline object per speed and component. The products come from :func:`ray_values_batch`
    (speeds not prepared yet are prepared here, together)."""

    def __init__(self, profile: SoilProfile, speeds: ArrayLike, kx: ArrayLike,
                 coupling: str = "bell", sigma: float = 1.5, f_max: float | None = None,
                 soil_table: str | TableResolution = "full") -> None:
        v = np.asarray(speeds, dtype=float)
        self._args = (profile, coupling, float(sigma), soil_table)
        table = moving_table(profile, coupling, sigma, soil_table=soil_table)
        self.table, self.speeds, self.k_max = table, v, table.k_max
        kx = np.asarray(kx, dtype=float)
        ak = np.abs(kx)
        kr = table.omega[None, :] / v[:, None]
        self._kr, self._lkr = kr, np.log(kr)
        self._n = np.minimum(np.searchsorted(table.omega, table.k_max * v, side="right") + 3,
                             table.omega.size)
        self._ak = np.maximum(ak[None, :], kr[:, :1])
        self._lk = np.log(self._ak)
        beyond = (ak[None, :] > table.k_max) | (ak[None, :] > kr[:, -1:])
        if f_max is not None:
            beyond |= ak[None, :] * v[:, None] > 2 * np.pi * float(f_max)
        self._beyond, self._pos = beyond, kx > 0
        self._pre = table.omega / np.pi * coupling_post_factor(coupling, kr, sigma)
        self._products: dict[str, np.ndarray] = {}
        self._cache: dict[str, np.ndarray] = {}
        self._rays: list[RayValues | None] | None = None

    @property
    def splined(self) -> bool:
        """True when every speed's ray has ≥ 4 points (a not-a-knot cubic; fewer: only the
        per-speed :class:`RayValues`, through SciPy's CubicSpline, handles them)."""
        return bool(np.all(self._n >= 4))

    def _product(self, c: str) -> np.ndarray:
        """(n_speeds, n_ω) table products of component ``c`` (prepared, else prepared now)."""
        if c not in self._products:
            profile, coupling, sigma, soil_table = self._args
            if self._rays is None:
                entry = _BATCHED.get(id(self.table))
                kept = entry[1] if entry is not None and entry[0] is self.table else {}
                self._rays = [kept.get((float(s), coupling, sigma)) for s in self.speeds]
            rays = self._rays
            missing = [i for i, r in enumerate(rays) if r is None or c not in r._products]
            if missing:
                names = ("zz", "rr", "tt", "rz") if c != "zz" else ("zz",)
                fresh = ray_values_batch(profile, self.speeds[missing], coupling, sigma,
                                         soil_table, names)
                by_speed = {r.speed: r for r in fresh}
                for i in missing:
                    rays[i] = by_speed[float(self.speeds[i])]
            self._products[c] = np.stack([r._products[c] for r in rays])
        return self._products[c]

    def _get(self, name: str) -> np.ndarray:
        from .ray_spline import strip_rows

        if name not in self._cache:
            if name == "zz":
                vals = self._pre * self._product("zz")
            elif name == "xx":
                vals = self._pre * (self._product("rr") + self._product("tt"))
            else:
                vals = 1j * self._pre * self._product("rz")
            # ω = −k_x v: k_x > 0 has ω < 0 → conjugate; xz is odd in k_x (as _RayStrip)
            self._cache[name] = strip_rows(self._lkr, self._kr * vals, self._n, self._lk,
                                           self._ak, self._pos, self._beyond,
                                           negate=name == "xz")
        return self._cache[name]

    def rows(self, r0: int, r1: int) -> Any:
        """The strips of rows r0 … r1 − 1 (attributes zz, xx, xz, k_max; this object for all)."""
        if r0 == 0 and r1 == self.speeds.size:
            return self
        return _RowsOf(self, r0, r1)

    zz = property(lambda self: self._get("zz"))
    xx = property(lambda self: self._get("xx"))
    xz = property(lambda self: self._get("xz"))


class _RowsOf:
    """Rows r0 … r1 − 1 of a :class:`RayStrips` (components sliced on access)."""

    def __init__(self, strips: RayStrips, r0: int, r1: int) -> None:
        self._strips, self._r = strips, slice(r0, r1)
        self.k_max = strips.k_max

    zz = property(lambda self: self._strips.zz[self._r])
    xx = property(lambda self: self._strips.xx[self._r])
    xz = property(lambda self: self._strips.xz[self._r])


def strip_flexibility_on_ray(profile: SoilProfile, speed: float, kx: ArrayLike,
                             coupling: str = "bell", sigma: float = 1.5,
                             f_max: float | None = None,
                             soil_table: str | TableResolution = "full") -> _RayStrip:
    """Strip flexibility F(k_x, ω = −k_x·v) on the ray of a load moving at ``speed`` (m/s).

    ``kx`` (rad/m) may have any sign (F is even in k_x for zz/xx, odd for xz; negative ω are the
    conjugates). Values come from the cached :func:`moving_table` — no kernel evaluation after the
    first call per site — by the exact product-integration weights at σ = 1/v and linear
    interpolation of k_x·F in log k_x between the table's ray points k_x = ω_m/v (relative spacing
    0.75 %; ``soil_table="coarse"``: the coarse table, see :data:`TABLE_RESOLUTIONS`).
    ``f_max`` (Hz), if given, zeroes the flexibility where |ω| > 2π·f_max (a low-pass
    soil, for comparisons with the finite solver's f_max). Returns an object with the attributes
    of :class:`StripFlexibility` (``zz``, ``xx``, ``xz``, ``k_max``), each computed on first use.
    """
    return ray_values(profile, speed, coupling, sigma, soil_table).strip(kx, f_max)


def strip_flexibility(profile: SoilProfile, kx: ArrayLike, omega: ArrayLike,
                      coupling: str = "bell",
                      sigma: float = 1.5, rel: float | None = None) -> StripFlexibility:
    """Strip flexibility F(k_x, ω) by direct evaluation (kernel calls per distinct ω), m²/N.

    ``kx`` (rad/m) and ``omega`` (rad/s) broadcast together. For checks and dispersion maps; the
    solvers use the cached :func:`strip_flexibility_on_ray` / :func:`nodal_flexibility`.
    """
    sigma = _check(profile, coupling, sigma)
    kx, omega = np.broadcast_arrays(np.asarray(kx, dtype=float), as_frequency(omega))
    shape = kx.shape
    kx, omega = kx.ravel(), omega.ravel()
    k_max = cutoff_wavenumber(coupling, sigma)
    rel = default_rel(profile) if rel is None else rel
    # complex ω = ω_r − iε: slownesses (and k = ω_r·s) from ω_r, the kernel at ω_r − iε
    w_pos, neg = positive_half(omega)
    w_eff = np.maximum(w_pos.real, 1e-6) + 1j * w_pos.imag
    wu, row = np.unique(w_eff, return_inverse=True)
    s = _grid(profile, wu.real, coupling, sigma, k_max, rel)
    tab = kernel_table(profile, wu.real, s, coupling, sigma, k_max,
                        omega_eval=wu if np.iscomplexobj(omega) else None)
    wu = wu.real
    akx = np.abs(kx)
    # every ω's strip sums over the columns that contribute, in one compiled call without the
    # GIL (strip_sums.table_strip_sums: the segment_weights sums without the weight matrices)
    a, b, c, d = table_strip_sums(s, wu, row, akx, k_max, tab.zz, tab.rr, tab.tt, tab.rz)
    pre = wu[row] / np.pi * coupling_post_factor(coupling, akx, sigma)
    zz = pre * a
    xx = pre * (b + c)
    xz = 1j * pre * d * np.where(kx < 0, -1.0, 1.0)
    zz[neg], xx[neg] = np.conj(zz[neg]), np.conj(xx[neg])
    xz[neg] = -np.conj(xz[neg])
    # with ω ↦ −ω and the odd k_x dependence, xz(k_x, −ω) = conj(xz(−k_x, ω)) = −conj(xz(k_x, ω))
    return StripFlexibility(zz.reshape(shape), xx.reshape(shape), xz.reshape(shape), k_max)


# --------------------------------------------------------------------------- nodal flexibility
_FFT_N = 1 << 15


def _cell_integrals(kx_nodes: np.ndarray, F_nodes: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """∫ over each uniform cell [edges_j, edges_j+1] of the piecewise-linear F(kx_nodes)."""
    dk = np.diff(kx_nodes)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (F_nodes[1:] + F_nodes[:-1]) * dk)])
    idx = np.clip(np.searchsorted(kx_nodes, edges, side="right") - 1, 0, kx_nodes.size - 2)
    t = np.clip(edges - kx_nodes[idx], 0.0, None)
    slope = (F_nodes[idx + 1] - F_nodes[idx]) / dk[idx]
    C = cum[idx] + F_nodes[idx] * t + 0.5 * slope * t * t
    C = np.where(edges >= kx_nodes[-1], cum[-1], C)
    return np.diff(C)


def _nodal_from_strip(kx_nodes: np.ndarray, F: np.ndarray, n_nodes: int, dx: float,
                      odd: bool) -> np.ndarray:
    """G(j·dx) = (1/2π)∫F e^{ikx}dk for F even (cos) or odd-imaginary (F = i·h, h odd: sin)."""
    M = _FFT_N
    dk = 2 * np.pi / (M * dx)
    n_cells = int(np.ceil(kx_nodes[-1] / dk))
    # cells beyond M/2 alias exactly onto the integer nodes; M only has to hold them all
    while n_cells > M:
        M *= 2
        dk = 2 * np.pi / (M * dx)
        n_cells = int(np.ceil(kx_nodes[-1] / dk))
    edges = dk * np.arange(n_cells + 1)
    cells = _cell_integrals(kx_nodes, F, edges)          # ≈ F̄_j·dk
    x = dx * np.arange(n_nodes)
    # Σ_j c_j e^{i(j+½)dk·x_n}, x_n = n·dx ⇒ phase 2π(j+½)n/M
    padded = np.zeros(M, complex)
    padded[:n_cells] = cells
    S_pos = np.fft.ifft(padded)[:n_nodes] * M * np.exp(1j * np.pi * np.arange(n_nodes) / M)
    S_neg = np.fft.fft(padded)[:n_nodes] * np.exp(-1j * np.pi * np.arange(n_nodes) / M)
    sinc = np.sinc(x * dk / (2 * np.pi))                 # exact cell integral of cos/sin
    if not odd:
        return (S_pos + S_neg) / 2 * sinc / np.pi         # (1/π)∫_0^∞ F cos(kx) dk
    # F = i·h, h odd:  G = −(1/π)∫_0^∞ h sin(kx) dk, with Σ c sin = (S_pos − S_neg)/(2i), c = i·h
    return -(S_pos - S_neg) / (2j) * sinc / np.pi / 1j


def nodal_flexibility(profile: SoilProfile, n_nodes: int, dx: float, T: float, f_max: float,
                      coupling: str = "bell", sigma: float = 1.5,
                      rel: float | None = None, decay: float = 0.0,
                      progress: Callable[[int, int], None] | None = None) -> NodalFlexibility:
    """Flexibility between coupling points of the finite solver, cached (see module docstring).

    Frequencies ω_m = 2π m/T for m = 0..floor(f_max·T) (T from :func:`ladder_window`); the
    ω = 0 term is evaluated at 1e-3·2π/T (quasi-static). A table for a longer window of the same
    site serves shorter windows by taking every (T'/T)-th frequency.

    ``decay`` ε (1/s, ≥ 0): the flexibility at the complex frequencies ω_m − iε — the transfer
    function of the exponentially windowed signal u(t)·e^{−εt} (Kausel & Roësset's complex
    frequency method against wrap-around). ``omega`` stays the real ω_m; the moduli take the
    hysteretic sign of ω_m and the analytically continued viscous term (see
    :func:`rail_dyn.soil.kernel.surface_flexibility`). The slowness grid is the real-frequency
    one (a decay only widens the poles it resolves). Cached per decay; ``decay=0`` is today's
    real-frequency table. ``progress(done, total)``: called while a table is built (kernel
    evaluation = 1 step, then one per frequency; not called when the table is cached).
    """
    sigma = _check(profile, coupling, sigma)
    n_nodes, dx, T, f_max = int(n_nodes), float(dx), float(T), float(f_max)
    if n_nodes < 1 or dx <= 0 or T <= 0 or f_max <= 0:
        raise ValueError("n_nodes, dx, T and f_max must be positive")
    decay = float(decay)
    if not np.isfinite(decay) or decay < 0:
        raise ValueError(f"decay must be finite and >= 0 1/s, got {decay}")
    rel = default_rel(profile) if rel is None else float(rel)
    m_max = int(np.floor(f_max * T + 1e-9))
    base = ("nodal", _profile_key(profile), coupling, sigma, rel, n_nodes, dx, f_max, decay)
    # a longer window of the same site already cached? slice it (no kernel evaluation)
    for factor in (2, 4, 8, 16):
        longer = CACHE.peek(base + (T * factor,))
        if longer is not None:
            sl = slice(0, None, factor)
            return NodalFlexibility(longer.omega[sl], longer.zz[sl], longer.xx[sl],
                                    longer.xz[sl], dx, T)

    def build() -> NodalFlexibility:
        omega = 2 * np.pi * np.arange(m_max + 1) / T
        w_eval = omega.copy()
        w_eval[0] = STATIC_OMEGA_FRACTION * 2 * np.pi / T
        n_steps = omega.size + 1
        if progress is not None:
            progress(0, n_steps)
        k_max = cutoff_wavenumber(coupling, sigma)
        s = _grid(profile, w_eval, coupling, sigma, k_max, rel)
        tab = kernel_table(profile, w_eval, s, coupling, sigma, k_max,
                            omega_eval=w_eval - 1j * decay if decay > 0 else None)
        if progress is not None:
            progress(1, n_steps)
        Wm = CACHE.get_or_compute(("weights", s.tobytes()), lambda: _weights_matrix(s, s))
        zz_s = tab.zz @ Wm[0].T
        xx_s = tab.rr @ Wm[1].T + tab.tt @ Wm[2].T
        xz_s = tab.rz @ Wm[3].T
        out = np.zeros((3, omega.size, n_nodes), complex)
        for m, w in enumerate(w_eval):
            kxn = w * s
            keep = kxn <= k_max * 1.0000001
            kxn = kxn[keep]
            pre = w / np.pi * coupling_post_factor(coupling, kxn, sigma)
            if coupling == "width":
                pre = pre * np.sinc(kxn * dx / (2 * np.pi)) ** 2   # tributary length dx
            out[0, m] = _nodal_from_strip(kxn, pre * zz_s[m, keep], n_nodes, dx, odd=False)
            out[1, m] = _nodal_from_strip(kxn, pre * xx_s[m, keep], n_nodes, dx, odd=False)
            out[2, m] = _nodal_from_strip(kxn, 1j * pre * xz_s[m, keep], n_nodes, dx, odd=True)
            if progress is not None and (m % 8 == 7 or m + 2 == n_steps):
                progress(m + 2, n_steps)
        return NodalFlexibility(omega, out[0], out[1], out[2], dx, T)

    return CACHE.get_or_compute(base + (T,), build)


def nodal_flexibility_hankel(profile: SoilProfile, r: ArrayLike, omega: complex,
                             sigma: float = 1.5,
                             refine: int = 4) -> np.ndarray:
    """Bell coupling: G(r, ω) = (1/2π) ∫_0^∞ G_zz(k, ω) e^{−k²σ²/2} J0(kr) k dk (m/N).

    The seed's single-axis Hankel route, evaluated independently of the strip/FFT route: the
    kernel is sampled on the slowness grid refined ``refine`` times and integrated by the
    trapezoidal rule together with J0 (the grid is fine enough for J0(kr) at the requested r).
    """
    from scipy.special import j0

    _check(profile, "bell", sigma)
    r = np.atleast_1d(np.asarray(r, dtype=float))
    w_c = complex(omega)
    if w_c.imag > 0:
        raise ValueError("complex frequencies must be omega_r - i*eps with eps >= 0")
    negative = w_c.real < 0
    w_c = -w_c.conjugate() if negative else w_c      # X(ω) = conj X(−conj ω)
    w = max(w_c.real, 1e-6)
    w_at = w if w_c.imag == 0 else complex(w, w_c.imag)
    k_max = cutoff_wavenumber("bell", sigma)
    s = slowness_grid(profile, w, k_max)
    s = s[s * w <= k_max]
    k = np.interp(np.arange((s.size - 1) * refine + 1) / refine, np.arange(s.size), s) * w
    # also bound the step by the J0 oscillation at the largest r
    dk_max = 2 * np.pi / (16 * max(r.max(), 1e-9))
    k = np.unique(np.concatenate([k, np.arange(0.0, k_max, dk_max)]))
    g = surface_flexibility(profile, k, w_at).zz * np.exp(-0.5 * (k * sigma) ** 2)
    integrand = g[None, :] * j0(k[None, :] * r[:, None]) * k[None, :]
    G = np.trapezoid(integrand, k, axis=1) / (2 * np.pi)
    return np.conj(G) if negative else G


def midpoint_error(profile: SoilProfile, omegas: ArrayLike, coupling: str = "bell",
                   sigma: float = 1.5, rel: float | None = None) -> float:
    """The seed's error criterion on the refined slowness grid of a table over ``omegas``: max
    over ω and grid intervals of |g(mid) − (g_j + g_j+1)/2| / max|g|, g = G_zz·W."""
    sigma = _check(profile, coupling, sigma)
    k_max = cutoff_wavenumber(coupling, sigma)
    worst = 0.0
    omegas = np.atleast_1d(np.asarray(omegas, dtype=float))
    rel = default_rel(profile) if rel is None else rel
    s_all = _grid(profile, omegas, coupling, sigma, k_max, rel)
    for w in omegas:
        s = s_all[s_all * w <= k_max]
        mid = 0.5 * (s[1:] + s[:-1])
        g = surface_flexibility(profile, w * s, w).zz * coupling_weight(coupling, w * s, sigma)
        gm = surface_flexibility(profile, w * mid, w).zz * coupling_weight(coupling, w * mid, sigma)
        err = np.abs(gm - 0.5 * (g[1:] + g[:-1])) / np.abs(g).max()
        worst = max(worst, float(err.max()))
    return worst
