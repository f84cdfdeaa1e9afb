"""The result of one simulation (one train, one speed), shared by both solvers.

Coordinates and signs (docs/ARCHITECTURE.md):

- ``x`` is the fixed position along the track (m), the train runs in +x at ``speed`` (m/s);
- displacements are **upward positive** (m): the quasi-static trough under the train is
  negative, so ``peak_down < 0 < peak_up`` in general;
- the train's axle ``i`` sits at ``front(t) − train.positions[i]`` with
  ``front(t) = front_position + speed·t`` (the leading axle has ``positions = 0``).

Two storage layouts behind one interface:

``Result.from_histories`` (finite solver)
    node histories ``displacement`` (n_t, n_x) are the primary data. Peaks follow Article II
    §2 / DESIGN §2.5: for every node inside ``observation`` (an x-range, m; default 201–235 m,
    the fully developed part of the 335 m model) take that node's max and min over time, then
    average over the nodes.

``Result.from_moving_profile`` (moving solver)
    the steady-state profile ``w(x′)`` in the frame of the train, ``x′ = x − front(t)``, is the
    primary data (``profile_x``, ``profile``). Every fixed point sees the same history,
    ``u(x, t) = w(x − front(t))``; the observation point is ``x = 0`` and the train's front
    passes it at ``t = 0`` (``front_position = 0``), so the history is ``u(0, t) = w(−v·t)``,
    i.e. ``t = −x′/v``. ``displacement`` is built on demand on a decimated (t, x) grid.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pandas is imported on use (export only)
    import pandas as pd

FINITE_OBSERVATION = (201.0, 235.0)
"""Article II: the nodes between 201 m and 235 m of the 335 m finite model are fully developed."""

MAX_GRID = 400
"""Moving solver: largest number of x (and t) samples of the on-demand ``displacement`` grid."""


@dataclass(frozen=True)
class FiniteDiagnostics:
    """The finite solver's self-check of one result (:mod:`rail_dyn.solvers.finite`).

    Attributes
    ----------
    window_residual : the periodic image of the response relative to its peak at the observation
        range, –: what is left over the last 1/16 of the time window (``window_remainder``)
        times e^{−εT}, the factor with which it re-enters the histories. A FiniteTrackWarning
        fires above 2 %.
    window_remainder : what is left at the end of the window relative to the peak, –, before
        the exponential window's attenuation.
    decay : ε, 1/s, of the exponential window (0: plain FFT).
    window : T, s.
    steady_state_difference : p2p(finite)/p2p(moving) − 1 at the observation range, –, or None
        where the moving solver's steady state does not apply (``steady_state_note`` says why).
        A FiniteTrackWarning fires above 2 % in magnitude.
    steady_state_peak_to_peak : the moving solver's peak-to-peak, m, or None.
    steady_state_note : how (or why not) the steady state was compared.
    """

    window_residual: float
    window_remainder: float
    decay: float
    window: float
    steady_state_difference: float | None = None
    steady_state_peak_to_peak: float | None = None
    steady_state_note: str = ""


class ResultInputError(ValueError):
    """Inconsistent arrays handed to a :class:`Result` constructor; ``field`` names the input."""

    def __init__(self, message: str, *, field: str):
        super().__init__(f"result field '{field}': {message}")
        self.field = field


def _as_1d(a: Sequence[float] | np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 1 or arr.size < 2:
        raise ResultInputError(f"must be a 1-D array of at least 2 samples, got shape {arr.shape}",
                               field=name)
    if not np.all(np.isfinite(arr)):
        raise ResultInputError("must be finite", field=name)
    return arr


def _amplitude_spectrum(t: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|ũ(f)| of a uniformly sampled history: ũ(ω) = ∫ u(t) e^{−iωt} dt ≈ Δt·FFT(u).

    Returns f (Hz, ≥ 0) and the amplitude density |ũ| (m·s = m/Hz)."""
    dt = float(t[1] - t[0])
    amp = np.abs(np.fft.rfft(u)) * dt
    return np.fft.rfftfreq(u.size, dt), amp


def _refined_extreme(w: np.ndarray, sign: int) -> float:
    """Max (sign=+1) or min (sign=−1) of a sampled profile, refined by the parabola through the
    extreme sample and its neighbours (error O(Δx³) for a smooth extremum; a parabola never
    overshoots a cusp by more than the sample spacing allows)."""
    return float(refined_extremes(np.asarray(w)[None, :], sign)[0])


def refined_extremes(profiles: np.ndarray, sign: int) -> np.ndarray:
    """The refined extreme of :func:`_refined_extreme` of every row of ``profiles`` (n_rows,
    n ≥ 3), m: the peaks of a batched moving solve (one speed per row) by the rule of
    :attr:`Result.peak_up` / :attr:`Result.peak_down`, without a Result per speed."""
    n = profiles.shape[1]
    i = np.argmax(sign * profiles, axis=1)
    rows = np.arange(profiles.shape[0])
    j = np.clip(i, 1, n - 2)
    a, b, c = profiles[rows, j - 1], profiles[rows, i], profiles[rows, j + 1]
    den = a - 2 * b + c
    # the end samples and a flat top keep the sample itself
    use = (i > 0) & (i < n - 1) & (den != 0)
    out = b.copy()
    out[use] = b[use] - 0.125 * (c[use] - a[use]) ** 2 / den[use]
    return out


@dataclass(eq=False)
class Result:
    """One train passage at one speed.

    Attributes
    ----------
    method : "finite" or "moving".
    speed : train speed v, m/s.
    train : the :class:`rail_dyn.trains.Train` (positions m from the leading axle, loads N down).
    observation : (x_min, x_max), m — the x-range over which peaks are taken (finite: averaged
        over its nodes; moving: a single point, every point is equivalent in the steady state).
    front_position : x of the leading axle at t = 0, m.
    warnings : messages the solver wants the user to see (supersonic speed, coarse grid, …).
    meta : solver settings, coupling, grids (free-form, JSON-friendly where possible).
    diagnostics : the finite solver's :class:`FiniteDiagnostics` (None for the moving solver).

    Derived (properties): ``x`` (n_x,) m, ``t`` (n_t,) s, ``displacement`` (n_t, n_x) m
    (u(x_j, t_i), upward positive), ``history`` (n_t,) m at the observation point, ``peak_up``,
    ``peak_down``, ``peak_to_peak`` (m), and the methods :meth:`spectrum`, :meth:`snapshot`,
    :meth:`axle_positions`, :meth:`to_frame`, :meth:`to_csv`.
    """

    method: str
    speed: float
    train: Any
    observation: tuple[float, float]
    front_position: float = 0.0
    warnings: tuple[str, ...] = ()
    meta: dict = field(default_factory=dict)
    diagnostics: FiniteDiagnostics | None = None
    # finite layout
    _x: np.ndarray | None = field(default=None, repr=False)
    _t: np.ndarray | None = field(default=None, repr=False)
    _u: np.ndarray | None = field(default=None, repr=False)
    # moving layout
    profile_x: np.ndarray | None = field(default=None, repr=False)
    profile: np.ndarray | None = field(default=None, repr=False)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_histories(cls, *, speed: float, train: Any, x: Sequence[float], t: Sequence[float],
                       displacement: np.ndarray, front_position: float,
                       observation: tuple[float, float] = FINITE_OBSERVATION,
                       warnings: Sequence[str] = (), meta: dict | None = None,
                       method: str = "finite") -> Result:
        """Finite-solver result: node positions ``x`` (n_x,) m, times ``t`` (n_t,) s (uniform),
        ``displacement`` (n_t, n_x) m upward positive; ``front_position`` = x of the leading
        axle at t = 0 (m)."""
        x = _as_1d(x, "x")
        t = _as_1d(t, "t")
        u = np.asarray(displacement, dtype=float)
        if u.shape != (t.size, x.size):
            raise ResultInputError(f"must have shape (n_t, n_x) = ({t.size}, {x.size}), "
                                   f"got {u.shape}", field="displacement")
        lo, hi = (float(v) for v in observation)
        if not lo <= hi:
            raise ResultInputError(f"needs x_min <= x_max, got {observation}", field="observation")
        inside = (x >= lo) & (x <= hi)
        warn = list(warnings)
        if not inside.any():
            warn.append(f"no node inside the observation range {lo:g}–{hi:g} m; peaks are taken "
                        f"at the nearest node")
        return cls(method=method, speed=float(speed), train=train, observation=(lo, hi),
                   front_position=float(front_position), warnings=tuple(warn),
                   meta=dict(meta or {}), _x=x, _t=t, _u=u)

    @classmethod
    def from_moving_profile(cls, *, speed: float, train: Any, x_prime: Sequence[float],
                            profile: Sequence[float], warnings: Sequence[str] = (),
                            meta: dict | None = None) -> Result:
        """Moving-solver result: the steady-state profile ``profile`` = w(x′) (m, upward
        positive) on the uniform moving-frame grid ``x_prime`` (m, x′ = x − front(t); the
        leading axle at x′ = 0, the train at x′ ≤ 0). Observation point x = 0, front passes
        it at t = 0."""
        xp = _as_1d(x_prime, "x_prime")
        w = np.asarray(profile, dtype=float)
        if w.shape != xp.shape:
            raise ResultInputError(f"must have the shape of x_prime {xp.shape}, got {w.shape}",
                                   field="profile")
        if not float(speed) > 0:
            raise ResultInputError(f"must be > 0 m/s, got {speed}", field="speed")
        return cls(method="moving", speed=float(speed), train=train, observation=(0.0, 0.0),
                   front_position=0.0, warnings=tuple(warnings), meta=dict(meta or {}),
                   profile_x=xp, profile=w)

    @property
    def is_moving(self) -> bool:
        return self.profile is not None

    # ------------------------------------------------------------------ grids
    @cached_property
    def _moving_grid(self) -> tuple[np.ndarray, np.ndarray]:
        """Decimated (x, t) grid of the moving result: x covers the profile window at t = 0,
        t the time the window takes to pass x = 0 (t = −x′/v)."""
        xp = self.profile_x
        step = max(1, math.ceil(xp.size / MAX_GRID))
        x = xp[::step].copy()
        t = (-xp[::-1] / self.speed)[::step].copy()
        return x, t

    @property
    def x(self) -> np.ndarray:
        """Positions along the track, m, shape (n_x,)."""
        return self._moving_grid[0] if self.is_moving else self._x

    @property
    def t(self) -> np.ndarray:
        """Times, s, shape (n_t,)."""
        return self._moving_grid[1] if self.is_moving else self._t

    def _profile_at(self, xp: np.ndarray | float) -> np.ndarray:
        """w(x′) by linear interpolation (0 outside the computed window), m."""
        return np.interp(xp, self.profile_x, self.profile, left=0.0, right=0.0)

    @cached_property
    def _moving_displacement(self) -> np.ndarray:
        x, t = self._moving_grid
        return self._profile_at(x[None, :] - self.speed * t[:, None])

    @property
    def displacement(self) -> np.ndarray:
        """u(x_j, t_i), m, upward positive, shape (n_t, n_x). For the moving solver this is
        built on demand on a decimated grid (≤ MAX_GRID × MAX_GRID) from the profile."""
        return self._moving_displacement if self.is_moving else self._u

    # ------------------------------------------------------------------ observation
    @cached_property
    def _observed_nodes(self) -> np.ndarray:
        lo, hi = self.observation
        inside = np.flatnonzero((self._x >= lo) & (self._x <= hi))
        if inside.size == 0:
            inside = np.array([int(np.argmin(np.abs(self._x - 0.5 * (lo + hi))))])
        return inside

    @property
    def observation_x(self) -> float:
        """The point whose history is :attr:`history`, m (finite: the observed node nearest to
        the centre of the observation range)."""
        if self.is_moving:
            return 0.0
        nodes = self._observed_nodes
        centre = 0.5 * sum(self.observation)
        return float(self._x[nodes[np.argmin(np.abs(self._x[nodes] - centre))]])

    @property
    def history_t(self) -> np.ndarray:
        """Times of :attr:`history`, s (moving: full resolution, t = −x′/v)."""
        return -self.profile_x[::-1] / self.speed if self.is_moving else self._t

    @property
    def history(self) -> np.ndarray:
        """u(observation_x, t), m, upward positive, on :attr:`history_t`."""
        if self.is_moving:
            return self.profile[::-1].copy()
        j = int(np.argmin(np.abs(self._x - self.observation_x)))
        return self._u[:, j]

    @cached_property
    def _peaks(self) -> tuple[float, float]:
        if self.is_moving:
            return _refined_extreme(self.profile, +1), _refined_extreme(self.profile, -1)
        u = self._u[:, self._observed_nodes]
        return float(u.max(axis=0).mean()), float(u.min(axis=0).mean())

    @property
    def peak_up(self) -> float:
        """Peak upward displacement, m (finite: mean over the observed nodes of each node's max)."""
        return self._peaks[0]

    @property
    def peak_down(self) -> float:
        """Peak downward displacement, m, upward positive (so normally negative)."""
        return self._peaks[1]

    @property
    def peak_to_peak(self) -> float:
        """peak_up − peak_down, m (≥ 0)."""
        return self._peaks[0] - self._peaks[1]

    # ------------------------------------------------------------------ derived views
    def spectrum(self, x: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Amplitude spectrum of the history at ``x`` (m; None: the observation point).

        Returns (f in Hz, |ũ(f)| in m·s), ũ(ω) = ∫ u(t) e^{−iωt} dt (ARCHITECTURE convention),
        evaluated as Δt·|FFT|. Moving solver: every x has the same amplitude spectrum.
        Finite solver: the node nearest to ``x``."""
        if self.is_moving or x is None:
            return _amplitude_spectrum(self.history_t, self.history)
        j = int(np.argmin(np.abs(self._x - float(x))))
        return _amplitude_spectrum(self._t, self._u[:, j])

    def snapshot(self, t: float) -> np.ndarray:
        """u(x, t) along :attr:`x` at time ``t`` (s), m, shape (n_x,). Finite solver: the stored
        time step nearest to ``t``; moving solver: exact (interpolated) at any t."""
        if self.is_moving:
            return self._profile_at(self.x - self.speed * float(t))
        i = int(np.argmin(np.abs(self._t - float(t))))
        return self._u[i]

    def axle_positions(self, t: float) -> np.ndarray:
        """x of every axle at time ``t`` (s), m: front_position + v·t − train.positions."""
        return self.front_position + self.speed * float(t) - np.asarray(self.train.positions,
                                                                         dtype=float)

    # ------------------------------------------------------------------ export
    def to_frame(self, kind: str = "history") -> pd.DataFrame:
        """A pandas DataFrame of one dataset.

        kind = "history": columns t (s), displacement (m) at the observation point;
        "profile": x_prime (m, moving frame) and displacement (m) — moving solver only;
        "snapshot": x (m) and displacement (m) at t = 0;
        "spectrum": f (Hz) and amplitude (m·s);
        "peaks": one row speed, peak_up, peak_down, peak_to_peak.
        """
        import pandas as pd

        if kind == "history":
            return pd.DataFrame({"t": self.history_t, "displacement": self.history})
        if kind == "profile":
            if not self.is_moving:
                raise ResultInputError("only the moving solver has a moving-frame profile",
                                       field="kind")
            return pd.DataFrame({"x_prime": self.profile_x, "displacement": self.profile})
        if kind == "snapshot":
            return pd.DataFrame({"x": self.x, "displacement": self.snapshot(0.0)})
        if kind == "spectrum":
            f, a = self.spectrum()
            return pd.DataFrame({"f": f, "amplitude": a})
        if kind == "peaks":
            return pd.DataFrame({"speed": [self.speed], "peak_up": [self.peak_up],
                                 "peak_down": [self.peak_down],
                                 "peak_to_peak": [self.peak_to_peak]})
        raise ResultInputError(f"unknown kind {kind!r}; use history, profile, snapshot, "
                               f"spectrum or peaks", field="kind")

    def to_csv(self, path: str | Path, kind: str = "history") -> Path:
        """Write :meth:`to_frame` (``kind``) to ``path`` as CSV (SI units in the header)."""
        path = Path(path)
        frame = self.to_frame(kind)
        units = {"t": "t_s", "x": "x_m", "x_prime": "x_prime_m", "displacement": "displacement_m",
                 "f": "f_Hz", "amplitude": "amplitude_m_s", "speed": "speed_m_s",
                 "peak_up": "peak_up_m", "peak_down": "peak_down_m",
                 "peak_to_peak": "peak_to_peak_m"}
        frame.rename(columns=units).to_csv(path, index=False)
        return path
