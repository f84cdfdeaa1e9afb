"""Ground vibration off the track: the vertical surface field around a moving train (issue 12).

Definition (checkable). The soil carries the track's contact force per unit length q(x′) of the
moving solution (:mod:`rail_dyn.ground.contact`), spread across the track with the coupling's
own load profile B — ``bell``: Gaussian bells of standard deviation σ on the coupling line,
B = exp(−(k_x²+k_y²)σ²/2); ``width``: the transverse Gaussian B = exp(−k_y²σ²/2) — and the field
is the vertical surface displacement at (x′, y), not averaged:

    u(x′, y) = −(1/4π²) ∫∫ [G_zz(k, ω) q̂_z(k_x) + G_zx(k_x, k_y, ω) q̂_x(k_x)] B
                          e^{i(k_x x′ + k_y y)} dk_x dk_y,        k = √(k_x²+k_y²), ω = −k_x v,

upward positive (the minus sign: the soil modules' z points down). At y = 0 with ``bell`` the
lateral integral is the moving solver's strip flexibility, so u(x′, 0) is the displacement of
the soil under the track — for Model 1 the track's own displacement. The k_y integral is
:func:`rail_dyn.ground.lateral.lateral_transfer` (Filon's rule on the cached soil table), the
k_x integral the moving solver's inverse FFT (:func:`rail_dyn.solvers.grids.transform_profile`)
on its own grid, then a cubic spline to the requested x′.

Frames and signs as in :class:`rail_dyn.results.Result`: x′ = x − front(t) (m) in the frame of
the train, the leading axle at x′ = 0, the train at x′ ≤ 0 moving towards +x. A fixed receiver at
distance y sees u(x′ = −v t, y): t = −x′/v. Velocity and acceleration at a fixed point follow
from ∂/∂t = −v ∂/∂x′ (steady state), applied exactly in the wavenumber domain (factor −i k_x v).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

from ..soil import green
from ..soil.layers import SoilProfile
from ..solvers import SolverInputError
from ..solvers.grids import MovingGrid, transform_profile
from ..solvers.moving import COUPLINGS, load_spectrum_on_grid, simulate_moving
from .contact import contact_transfer
from .lateral import lateral_transfer
from .measures import peak_abs

QUANTITIES = ("displacement", "velocity", "acceleration")
UNITS = {"displacement": "m", "velocity": "m/s", "acceleration": "m/s²"}
DEFAULT_NX = 256
DEFAULT_NY = 128
DEFAULT_Y_MAX = 50.0
"""Default receivers: 128 distances 0–50 m from the centre line."""
DEFAULT_AHEAD = 50.0
DEFAULT_BEHIND = 150.0
"""Default x′: 50 m ahead of the leading axle to 150 m behind the last one, 256 points."""


class GroundInputError(SolverInputError):
    """Invalid input to the ground-vibration functions; ``field`` names the argument."""

    def __init__(self, message: str, *, field: str) -> None:
        ValueError.__init__(self, f"ground input '{field}': {message}")
        self.field = field
        self.reason = message


def check_quantity(quantity: Any) -> str:
    """``quantity`` if it is one of :data:`QUANTITIES`, else :class:`GroundInputError`."""
    if quantity not in QUANTITIES:
        raise GroundInputError(f"unknown quantity {quantity!r}; use one of {QUANTITIES}",
                               field="quantity")
    return str(quantity)


def check_positions(values: Any, name: str, *, distances: bool = False) -> np.ndarray:
    """A non-empty 1-D float array of finite positions (m); ``distances``: also ≥ 0."""
    try:
        arr = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        raise GroundInputError(f"must be numbers in m, got {values!r}", field=name) from None
    if arr.ndim != 1 or arr.size == 0:
        raise GroundInputError(f"must be a non-empty 1-D array of positions in m, got shape "
                               f"{arr.shape}", field=name)
    if not np.all(np.isfinite(arr)):
        raise GroundInputError("must be finite (no NaN or inf)", field=name)
    if distances and np.any(arr < 0):
        raise GroundInputError(f"distances from the track's centre line must be >= 0 m, got "
                               f"{arr[arr < 0][0]:g}", field=name)
    return arr


def _derivative_factor(quantity: str, k: np.ndarray, speed: float) -> np.ndarray | float:
    """∂/∂t at a fixed point = −v ∂/∂x′ → factor (−i k v)^n on fields ∝ e^{i k x′}."""
    if quantity == "displacement":
        return 1.0
    d = -1j * k * speed
    return d if quantity == "velocity" else d * d


@dataclass(frozen=True)
class ReceiverHistory:
    """Time history at a fixed receiver at distance ``y`` (m) from the centre line.

    ``t`` (s, ascending, t = −x′/v: the leading axle passes the receiver's abscissa at t = 0),
    ``values`` in ``unit`` (upward positive), ``quantity``.
    """

    y: float
    t: np.ndarray
    values: np.ndarray
    quantity: str

    @property
    def unit(self) -> str:
        return UNITS[self.quantity]


@dataclass(frozen=True)
class _Pieces:
    """Everything a new receiver distance needs: grid, contact-force spectra, cached table."""

    grid: MovingGrid
    speed: float
    qz: np.ndarray          # q̂_z(k) = T_z·P̂ on grid.k (N per unit wavenumber, downward)
    qx: np.ndarray | None   # q̂_x, or None when the track has no longitudinal contact force
    table: Any
    coupling: str
    sigma: float

    def spectra(self, y_abs: np.ndarray, quantity: str) -> np.ndarray:
        """Upward field spectra on grid.k, shape (len(y_abs), N/2); ``y_abs`` sorted, ≥ 0."""
        k = self.grid.k
        U = lateral_transfer(self.table, self.speed, k, y_abs, coupling=self.coupling,
                             sigma=self.sigma, component="zz")
        Y = U * self.qz[:, None]
        if self.qx is not None:
            Ux = lateral_transfer(self.table, self.speed, k, y_abs, coupling=self.coupling,
                                  sigma=self.sigma, component="zx")
            Y += Ux * self.qx[:, None]
        factor = _derivative_factor(quantity, k, self.speed)
        return (-Y * np.reshape(factor, (-1, 1))).T

    def profiles(self, y: np.ndarray, quantity: str) -> np.ndarray:
        """The field on the grid's x′ at lateral positions ``y`` (any sign), (len(y), N)."""
        y_abs, inverse = np.unique(np.abs(y), return_inverse=True)  # the field is even in y
        w = transform_profile(self.grid, self.spectra(y_abs, quantity))
        return w[inverse.ravel()]


@dataclass(eq=False)
class GroundResponse:
    """The vertical surface field around a train at one speed (module docstring).

    Attributes
    ----------
    x : (n_x,) m, train frame (leading axle at 0, train at x ≤ 0 moving towards +x).
    y : (n_y,) m, lateral position from the track's centre line (the field is even in y).
    values : (n_y, n_x) in ``unit`` (m, m/s or m/s²), upward positive.
    quantity : "displacement", "velocity" or "acceleration".
    speed : m/s. train : the Train. track_result : the moving solver's :class:`Result`.
    meta : coupling, σ, grid.

    Methods: :meth:`history` (receiver time history at a distance), ``ppv`` (peak particle
    velocity per y, m/s, from the full-resolution history).
    """

    x: np.ndarray
    y: np.ndarray
    values: np.ndarray
    quantity: str
    speed: float
    train: Any
    track_result: Any
    meta: dict = field(default_factory=dict)
    _pieces: _Pieces | None = field(default=None, repr=False)

    @property
    def unit(self) -> str:
        return UNITS[self.quantity]

    @property
    def warnings(self) -> tuple[str, ...]:
        """The moving solver's warnings for this run (supersonic, coarse grid, …)."""
        return tuple(self.track_result.warnings)

    def history(self, y: float, quantity: str | None = None) -> ReceiverHistory:
        """Time history at a fixed receiver at distance ``y`` (m, ≥ 0) on the moving solver's
        full-resolution grid: t = −x′/v (s, ascending), values in the unit of ``quantity``
        (default: this response's)."""
        q = self.quantity if quantity is None else check_quantity(quantity)
        yy = check_positions(y, "y", distances=True)
        if yy.size != 1:
            raise GroundInputError(f"one receiver distance at a time, got {yy.size}", field="y")
        g = self._pieces.grid
        w = self._pieces.profiles(yy, q)[0]
        return ReceiverHistory(y=float(yy[0]), t=-g.x[::-1] / self.speed, values=w[::-1].copy(),
                               quantity=q)

    @cached_property
    def ppv(self) -> np.ndarray:
        """Peak particle velocity max_t |v_z(t)| (m/s) of the vertical velocity at each y
        (:func:`rail_dyn.ground.measures.peak_abs` on the full-resolution history)."""
        v = self._pieces.profiles(self.y, "velocity")
        return np.array([peak_abs(row) for row in v])


def ground_response(soil: SoilProfile, track: Any, train: Any, speed: float, *,
                    x: Any = None, y: Any = None, quantity: str = "displacement",
                    coupling: str = "bell", f_max: float | None = None, n_k: int | None = None,
                    window: float | None = None, dx: float | None = None) -> GroundResponse:
    """The vertical surface field around ``train`` on ``track`` over ``soil`` at ``speed``.

    Parameters
    ----------
    soil : SoilProfile (a Winkler bed has no surface field: GroundInputError 'soil').
    track, train : as for :func:`rail_dyn.simulate`.
    speed : m/s, > 0. Speeds the moving solver refuses (e.g. undamped resonance) are refused
        here with the same error.
    x : positions x′ in the train frame, m (default 256 points from 150 m behind the last axle
        to 50 m ahead of the leading one). Must lie inside the moving solver's window.
    y : lateral positions from the centre line, m (default 128 distances 0–50 m). The field is
        even in y; negative values give the mirror image.
    quantity : "displacement" (m), "velocity" (m/s) or "acceleration" (m/s²) at a fixed point.
    coupling : "bell" (default) or "width" — the load profile across the track (module doc).
    f_max : Hz, as for the moving solver (the soil is rigid above it).
    n_k, window, dx : the moving solver's grid overrides.

    Returns a :class:`GroundResponse`; ``values`` has shape (len(y), len(x)). Uses the cached
    soil table: after the first call for a site and coupling, a new speed or receiver costs no
    kernel evaluation.
    """
    q = check_quantity(quantity)
    if not isinstance(soil, SoilProfile):
        raise GroundInputError(f"must be a layered SoilProfile (a {type(soil).__name__} has no "
                               f"surface field beside the track)", field="soil")
    if coupling not in COUPLINGS:
        raise GroundInputError(f"unknown coupling {coupling!r}; use one of {COUPLINGS}",
                               field="coupling")
    yy = (np.linspace(0.0, DEFAULT_Y_MAX, DEFAULT_NY) if y is None
          else check_positions(y, "y"))
    length = float(max(train.positions) - min(train.positions))
    xx = (np.linspace(-length - DEFAULT_BEHIND, DEFAULT_AHEAD, DEFAULT_NX) if x is None
          else check_positions(x, "x"))
    res = simulate_moving(soil, track, train, speed, coupling=coupling, f_max=f_max, n_k=n_k,
                          window=window, dx=dx)
    v = res.speed
    meta = res.meta
    grid = MovingGrid(n=int(meta["n_k"]), dx=float(meta["dx"]), x0=float(meta["x0"]))
    gx = grid.x
    if xx.min() < gx[0] or xx.max() > gx[-1]:
        raise GroundInputError(f"must lie inside the moving solver's window {gx[0]:.4g} … "
                               f"{gx[-1]:.4g} m, got {xx.min():.4g} … {xx.max():.4g} m",
                               field="x")
    sigma = track.bell_sigma
    k = grid.k
    flex = green.strip_flexibility_on_ray(soil, v, k, coupling=coupling, sigma=sigma,
                                          f_max=f_max)
    Tz, Tx = contact_transfer(track, k, -k * v, flex)
    P = load_spectrum_on_grid(train, grid)
    table = green.moving_table(soil, coupling, sigma)
    pieces = _Pieces(grid=grid, speed=v, qz=Tz * P, qx=Tx * P if np.any(Tx != 0) else None,
                     table=table, coupling=coupling, sigma=float(sigma))
    # only the grid samples around the requested x′ are splined (3 on each side)
    lo = max(int(np.searchsorted(gx, xx.min())) - 3, 0)
    hi = min(int(np.searchsorted(gx, xx.max())) + 4, gx.size)
    w = pieces.profiles(yy, q)[:, lo:hi]
    values = CubicSpline(gx[lo:hi], w, axis=1)(xx)
    info = {"coupling": coupling, "sigma": float(sigma), "f_max": f_max, "n_k": grid.n,
            "dx": grid.dx, "window": grid.length, "x0": grid.x0,
            "longitudinal_contact": pieces.qx is not None}
    return GroundResponse(x=xx, y=yy, values=values, quantity=q, speed=v, train=train,
                          track_result=res, meta=info, _pieces=pieces)


def mach_angle(wave_speed: float, speed: float) -> float | None:
    """Half-angle of the Mach cone arcsin(c/v) (rad) for a wave speed c < v, else None."""
    c, v = float(wave_speed), float(speed)
    return math.asin(c / v) if 0 < c < v else None


def mach_angles(soil: SoilProfile, speed: float) -> list[tuple[str, float, float]]:
    """Mach cones of the soil's slowest wave speeds that ``speed`` (m/s) exceeds:
    (label, c m/s, θ rad) with sin θ = c/v, for the lowest Rayleigh, shear and pressure speeds
    over the layers (the surface waves of a layered soil are dispersive; these are the guides
    the field is compared with)."""
    rows = soil.wave_speeds()
    out = []
    for label, c in (("R", min(r.cr for r in rows)), ("S", min(r.cs for r in rows)),
                     ("P", min(r.cp for r in rows))):
        theta = mach_angle(c, speed)
        if theta is not None:
            out.append((label, float(c), theta))
    return out


__all__ = ["GroundInputError", "GroundResponse", "QUANTITIES", "ReceiverHistory", "UNITS",
           "check_positions", "check_quantity", "ground_response", "mach_angle", "mach_angles"]
