"""Strain-compatible ("equivalent-linear") soil moduli under a moving train.

The approach of one-dimensional site-response programs (SHAKE: Schnabel, Lysmer & Seed 1972) as
Madshus & Kaynia (2000) applied it at Ledsgaard: iterate linear solutions, each with moduli
compatible with the strains of the previous one.

Iteration (:meth:`EquivalentLinear.solve`)
-------------------------------------------
1. Every finite layer is split into n = ⌈h/``sublayer``⌉ equal sublayers (≤ ``sublayer`` m); the
   half-space stays one element, represented by the depth ``sublayer``/2 below its top.
2. For the current moduli the moving (steady-state) solution gives the rail deflection ŵ(k_x)
   on the speed line; the soil's strain field on the track centre line (y = 0) at each
   sublayer's mid-depth follows from the contact force and ``rd.soil_displacement``
   (:func:`centreline_strains`). The strain measure is the **maximum shear strain**
   γ_max = ε_1 − ε_3 (engineering; largest minus smallest principal strain, the diameter of
   Mohr's largest circle), maximised over the passage of the train (all x′ in the moving
   frame); ``strain_measure="octahedral"`` uses γ_oct = ⅔·√((ε1−ε2)² + (ε2−ε3)² + (ε3−ε1)²).
3. The effective strain γ_eff = ``strain_ratio`` × max (SHAKE's 0.65 by default) enters the
   layer's curves (:mod:`rail_dyn.soil.strain_curves`): G = G_max·G/G_max(γ_eff) and the damping.
   Choices (stated): c_P is kept (the saturated clays' P-wave speed is carried by the pore water;
   only G falls), so E and ν follow from c_S, c_P; the loss factor is the site's small-strain η
   plus the curves' strain-dependent increase, η = η_site + 2·(ξ(γ_eff) − ξ(0))
   (``damping="increment"``, default: the small-strain limit is the site's linear model exactly)
   or η = 2ξ(γ_eff) (``damping="curves"``).
4. Repeat until every sublayer's G changes by less than ``tolerance`` (1 %) between two
   iterations; at most ``max_iterations`` (15), else :class:`EquivalentLinearError`. The change
   is the substitution step of SHAKE accelerated per sublayer by the secant slope of the last two
   iterations (:meth:`EquivalentLinear._step`; plain substitution creeps when the strains feed
   back strongly near the critical speed, and stops with its 1 % step several per cent away from
   the fixed point). The result is one more linear solution on the last (fixed-point) moduli.

Sweeps: every speed iterates on its own, starting from the moduli the same model converged to for
the previous speed with the same soil, track, train and coupling (a memo inside the
:class:`EquivalentLinear` object). The finite solver takes its moduli from this moving iteration
at the same speed (the steady-state strains), then runs once on that profile.

Contact force and strains at depth
----------------------------------
For Model 1 (the beam lies on the soil) the contact force per unit length is q̂ = ŵ/F_zz, F_zz the
strip flexibility. The strain components at depth z on y = 0 are strip integrals of the kernels of
:func:`rail_dyn.soil.kernel.soil_displacement` (per unit vertical traction, downward z, wave
vector (k_x, k_y), k = |k|, W the coupling weight):

    ε_zz = ∫ ezz·W,  ε_xx = ∫ ehh·(k_x²/k²)·W,  ε_yy = ∫ ehh·(k_y²/k²)·W,
    γ_xz = 2ε_xz = ∫ i·(k_x/k)·grz·W,       ∫ ≡ (1/2π)∫dk_y;   ε_xy = ε_yz = 0 on y = 0,

evaluated with the product-integration weights of :mod:`rail_dyn.soil.green` on the slowness
grid (exact for integrands linear between samples, including the 1/√(s² − σ²) singularity),
on log-spaced rows k_x (``ROW_STEP``) and interpolated to the moving grid as ratios S/F_zz —
the surface-wave poles of S and F cancel in the ratio, which is smooth — so that
ŝ(k_x) = ŵ(k_x)·(S/F)(k_x), and one inverse FFT per component gives the strains along x′.
"""

from __future__ import annotations

import math
import threading
import warnings as _warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .layers import Layer, SoilInputError, SoilProfile
from .strain_curves import (
    HyperbolicCurve,
    StrainCurve,
    TableCurve,
    curve_from_spec,
    mean_effective_stress,
)

STRAIN_MEASURES = ("max_shear", "octahedral")
DAMPING_RULES = ("increment", "curves")
ROW_STEP = 0.03
"""Relative spacing of the k_x rows of the strain integrals (3 %): the ratio S/F is smooth (the
surface-wave poles cancel); the Boussinesq test checks 1 % with it."""
AMPLITUDES = ("peak", "half_range")
RATIO_FLOOR = 1e-3
"""Smallest G/G_max an iteration step may reach (keeps a runaway step from a zero modulus)."""
MAX_PAIR_SAMPLES = 400
"""half_range amplitude: the strain histories are decimated to at most this many samples (in
the part of the window where the strain exceeds 1e-3 of its maximum) before the pairwise
search."""


class EquivalentLinearError(RuntimeError):
    """The strain-compatible iteration did not converge (``history`` holds the iterations)."""

    def __init__(self, message: str, history: Sequence[float] = ()) -> None:
        super().__init__(message)
        self.history = tuple(history)


@dataclass(frozen=True)
class CentrelineStrains:
    """Strains on the track centre line in the moving frame.

    ``x`` (n_x,) m (moving frame, train front at 0); ``depth`` (n_z,) m; ``exx``, ``eyy``,
    ``ezz``, ``gxz`` (n_z, n_x) (–; gxz the engineering shear strain γ_xz; compression negative);
    """

    x: np.ndarray
    depth: np.ndarray
    exx: np.ndarray
    eyy: np.ndarray
    ezz: np.ndarray
    gxz: np.ndarray

    def principal(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Principal strains (ε_1 ≥ ε_2 ≥ ε_3), each (n_z, n_x): ε_yy is principal on y = 0."""
        mean = 0.5 * (self.exx + self.ezz)
        rad = np.hypot(0.5 * (self.exx - self.ezz), 0.5 * self.gxz)
        e = np.sort(np.stack([mean + rad, mean - rad, self.eyy]), axis=0)
        return e[2], e[1], e[0]

    def shear_strain(self, measure: str = "max_shear") -> np.ndarray:
        """γ (n_z, n_x): maximum shear ε_1 − ε_3 or octahedral ⅔√Σ(ε_i − ε_j)²."""
        e1, e2, e3 = self.principal()
        if measure == "max_shear":
            return e1 - e3
        if measure == "octahedral":
            return (2.0 / 3.0) * np.sqrt((e1 - e2) ** 2 + (e2 - e3) ** 2 + (e3 - e1) ** 2)
        raise SoilInputError(f"unknown strain measure {measure!r}; use one of "
                             f"{STRAIN_MEASURES}", field="strain_measure")

    def peak_shear_strain(self, measure: str = "max_shear",
                          amplitude: str = "peak") -> np.ndarray:
        """Shear-strain amplitude per depth (n_z,), –.

        ``amplitude="peak"``: max over x′ of :meth:`shear_strain` (the strain reached from the
        unstrained state ahead of the train). ``"half_range"``: half the largest shear strain of
        a strain *difference*, ½·max over x′₁, x′₂ of γ(ε(x′₁) − ε(x′₂)) — the single amplitude
        of cyclic tests (half the double amplitude), which for a one-sided quasi-static pulse is
        half the peak and for a wave of ± A is A."""
        if amplitude == "peak":
            return self.shear_strain(measure).max(axis=1)
        if amplitude != "half_range":
            raise SoilInputError(f"unknown strain amplitude {amplitude!r}; use one of "
                                 f"{AMPLITUDES}", field="strain_amplitude")
        out = np.empty(self.depth.size)
        comps = np.stack([self.exx, self.eyy, self.ezz, self.gxz])   # (4, n_z, n_x)
        for i in range(self.depth.size):
            c = comps[:, i]
            size = np.abs(c).max(axis=0)
            live = np.flatnonzero(size > 1e-3 * size.max()) if size.max() > 0 else [0]
            c = c[:, live[0]:live[-1] + 1]
            step = max(1, int(math.ceil(c.shape[1] / MAX_PAIR_SAMPLES)))
            c = c[:, ::step]
            d = c[:, :, None] - c[:, None, :]
            diff = CentrelineStrains(self.x[:1], self.depth[:1], d[0], d[1], d[2], d[3])
            out[i] = 0.5 * float(diff.shear_strain(measure).max())
        return out


def _ray_strips(profile: SoilProfile, speed: float, k_rows: np.ndarray, depths: np.ndarray,
                coupling: str, sigma: float) -> dict[str, np.ndarray]:
    """Strip integrals S_c(k_x, ω = k_x·v) (per unit line load, 1/N·m… as strain per N) for
    c = exx, eyy, ezz, gxz, each (n_z, n_rows), and the surface F_zz ("F", (n_rows,), m²/N) on
    the rows ``k_rows`` (> 0), for ω > 0 (the caller maps to the speed line ω = −k_x v)."""
    from . import green
    from .kernel import soil_displacement

    k_max = green.cutoff_wavenumber(coupling, sigma)
    omega = k_rows * speed
    s_min = 1.0 / speed
    s = green.slowness_grid(profile, float(omega.min()), k_max)
    s = s[s >= s[max(int(np.searchsorted(s, s_min)) - 1, 0)]]
    w_zz, w_rr, w_tt, w_rz = green.segment_weights(s, s_min)
    K = omega[:, None] * s[None, :]
    live = K <= k_max
    z = np.concatenate([[0.0], depths])
    disp = soil_displacement(profile, K[live], np.broadcast_to(omega[:, None], K.shape)[live], z)
    wgt = green.coupling_weight(coupling, K[live], sigma)[:, None]
    pre = omega / np.pi * green.coupling_post_factor(coupling, k_rows, sigma)

    def strip(values: np.ndarray, w: np.ndarray) -> np.ndarray:
        g = np.zeros(K.shape + values.shape[-1:], dtype=complex)
        g[live] = values * wgt
        return pre[None, :] * np.einsum("mjz,j->zm", g, w.astype(complex))

    return {"F": strip(disp.uz[:, :1], w_zz)[0],
            "ezz": strip(disp.ezz[:, 1:], w_zz),
            "exx": strip(disp.ehh[:, 1:], w_rr),
            "eyy": strip(disp.ehh[:, 1:], w_tt),
            "gxz": 1j * strip(disp.grz[:, 1:], w_rz)}


def centreline_strains(profile: SoilProfile, speed: float, grid: Any, depths: ArrayLike, *,
                       deflection: np.ndarray | None = None,
                       contact_force: np.ndarray | None = None, coupling: str = "bell",
                       sigma: float = 1.5) -> CentrelineStrains:
    """Strains on the track centre line at ``depths`` (m) under a load moving at ``speed`` (m/s),
    from either the soil-surface ``deflection`` ŵ(k_x) (downward, m²) or the ``contact_force``
    q̂(k_x) (downward, N), on ``grid.k`` of a :class:`~rail_dyn.solvers.grids.MovingGrid` (the
    speed line ω = −k_x·v; positive k_x, conjugate symmetry for the rest).

    With ``deflection`` the strains are ŵ·(S_c/F_zz) (the contact force q̂ = ŵ/F_zz, module
    docstring), with ``contact_force`` q̂·S_c; S_c the strip integrals of the strain kernels.
    """
    from ..solvers.grids import transform_profile
    from . import green

    if (deflection is None) == (contact_force is None):
        raise ValueError("give exactly one of deflection and contact_force")
    depths = np.atleast_1d(np.asarray(depths, dtype=float))
    k_max = green.cutoff_wavenumber(coupling, sigma)
    k = grid.k
    k_top = min(float(k[-1]), k_max)
    n_rows = max(int(math.ceil(math.log(k_top / k[0]) / math.log1p(ROW_STEP))), 1) + 1
    rows = k[0] * (k_top / k[0]) ** (np.arange(n_rows) / (n_rows - 1))
    by_ratio = deflection is not None
    strips = _ray_strips(profile, speed, rows, depths, coupling, sigma)
    F = strips.pop("F")
    spectrum = deflection if by_ratio else contact_force
    lk, lrows = np.log(k), np.log(rows)
    beyond = k > k_max
    out = {}
    for name, S in strips.items():
        R = S / F[None, :] if by_ratio else S
        on = np.array([np.interp(lk, lrows, r.real) + 1j * np.interp(lk, lrows, r.imag)
                       for r in R])
        # speed line ω = −k_x v < 0 for k_x > 0: conjugate; γ_xz is odd in k_x (sign flip)
        on = np.conj(on) * (-1.0 if name == "gxz" else 1.0)
        on[:, beyond] = 0.0
        out[name] = transform_profile(grid, on * np.asarray(spectrum)[None, :])
    return CentrelineStrains(x=grid.x, depth=depths, **out)


def moving_centreline_strains(profile: SoilProfile, track: Any, train: Any, speed: float,
                              depths: ArrayLike, *, coupling: str = "bell",
                              f_max: float | None = None,
                              soil_table: str = "full") -> CentrelineStrains:
    """Strains on the track centre line at ``depths`` (m) under ``train`` at ``speed`` (m/s):
    the moving solution for ``profile`` (cached table of resolution ``soil_table``, "full" or
    "coarse" — see :func:`rail_dyn.solvers.moving.simulate_moving`), then
    :func:`centreline_strains`.

    Model 1 (:class:`~rail_dyn.track.models.EulerBernoulliTrack`) only: there the soil surface
    moves with the beam, so ŵ_soil = ŵ_rail."""
    from ..solvers import SolverInputError
    from ..solvers.moving import Receptance, load_spectrum_on_grid, solve_moving
    from ..track.models import EulerBernoulliTrack

    if not isinstance(track, EulerBernoulliTrack):
        raise SolverInputError("the strain-compatible soil model supports Model 1 "
                               "(EulerBernoulliTrack), whose beam lies on the soil; got "
                               f"{type(track).__name__}", field="track")
    rec = Receptance(profile, track, coupling, f_max, soil_table)
    with _warnings.catch_warnings():
        _warnings.simplefilter("ignore")
        sol = solve_moving(rec, train, speed)
    deflection = sol.H * load_spectrum_on_grid(train, sol.grid)
    return centreline_strains(profile, speed, sol.grid, depths, deflection=deflection,
                              coupling=coupling, sigma=track.bell_sigma)


StrainFunction = Callable[..., CentrelineStrains]


@dataclass(frozen=True)
class Sublayer:
    """One element of the split profile: parent ``layer`` index, ``top``/``bottom`` depth (m;
    bottom = inf for the half-space) and the depth ``mid`` (m) where its strain is taken."""

    layer: int
    top: float
    bottom: float
    mid: float


@dataclass(frozen=True)
class Iteration:
    """One pass: the moduli ratios used (G/G_max per sublayer), the peak and effective strains
    (–) they gave, and the largest relative change of G they call for."""

    modulus_ratio: np.ndarray
    peak_strain: np.ndarray
    effective_strain: np.ndarray
    max_change: float


@dataclass(frozen=True)
class EquivalentLinearSolution:
    """The converged strain-compatible state at one speed.

    ``sublayers``; ``profile`` (the strain-compatible SoilProfile the result was computed with);
    per sublayer: ``depth`` (mid-depth, m), ``peak_strain`` and ``effective_strain`` (γ, –),
    ``modulus_ratio`` (G/G_max), ``G`` and ``G_max`` (Pa), ``damping`` (loss factor η used, –),
    ``mean_stress`` (σ'_m, Pa); ``iterations`` (list of :class:`Iteration`); ``history`` (the
    max relative change of G per iteration); ``speed`` (m/s); ``strain_measure``.
    """

    speed: float
    sublayers: tuple[Sublayer, ...]
    profile: SoilProfile
    depth: np.ndarray
    peak_strain: np.ndarray
    effective_strain: np.ndarray
    modulus_ratio: np.ndarray
    G: np.ndarray
    G_max: np.ndarray
    damping: np.ndarray
    mean_stress: np.ndarray
    iterations: tuple[Iteration, ...]
    strain_measure: str

    @property
    def history(self) -> np.ndarray:
        """Largest relative change of G called for by each iteration (–)."""
        return np.array([it.max_change for it in self.iterations])

    def table(self) -> list[dict[str, float]]:
        """Rows per sublayer (SI units) for reports and exports."""
        return [dict(layer=s.layer, top=s.top, bottom=s.bottom, depth=float(d),
                     peak_strain=float(p), effective_strain=float(e), modulus_ratio=float(r),
                     G=float(g), damping=float(eta))
                for s, d, p, e, r, g, eta in zip(self.sublayers, self.depth, self.peak_strain,
                                                 self.effective_strain, self.modulus_ratio,
                                                 self.G, self.damping, strict=True)]


def _positive(value: Any, name: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SoilInputError(f"must be a number, got {value!r}", field=name) from None
    if not (math.isfinite(x) and x > 0):
        raise SoilInputError(f"must be finite and > 0, got {x}", field=name)
    return x


@dataclass(frozen=True, eq=False)
class EquivalentLinear:
    """Strain-compatible soil model (module docstring); pass as ``rd.simulate(...,
    soil_model=rd.EquivalentLinear(curves))``.

    Parameters
    ----------
    curves : one entry per layer of the profile, surface first (a curve of
        :mod:`rail_dyn.soil.strain_curves`, a spec mapping ``{"model": …}``, or None to keep the
        layer linear); one fewer than the layers keeps the half-space linear.
    strain_ratio : γ_eff/γ_max, in (0, 1] (default 0.65, SHAKE's).
    sublayer : largest sublayer thickness, m (> 0; default 1.0).
    water_table : depth of the water table z_w, m (≥ 0), for the mean effective stress.
    K0 : at-rest earth-pressure coefficient (default 0.5, normally consolidated clay).
    surcharge : uniform vertical stress on the surface, Pa (≥ 0; default 0, the free field).
    strain_measure : "max_shear" (default) or "octahedral".
    strain_amplitude : "peak" (default: the largest strain of the passage) or "half_range"
        (half the largest strain difference: the single amplitude of cyclic tests;
        :meth:`CentrelineStrains.peak_shear_strain`).
    damping : "increment" (default: η = η_site + 2(ξ(γ) − ξ(0))) or "curves" (η = 2ξ(γ)).
    tolerance : convergence threshold on the relative change of every G (default 0.01).
    max_iterations : at most this many linear solutions (default 15).
    iteration_table : soil-table resolution of the moving solutions *inside* the iteration,
        "coarse" (default; ≤ 2 % off the full table's peak-to-peak, a fraction of its cost) or
        "full"; the final result uses the caller's ``soil_table`` option (default "full").
    strain_function : the function giving the centre-line strains for a profile
        (default :func:`moving_centreline_strains`; same signature).
    """

    curves: tuple[StrainCurve | None, ...]
    strain_ratio: float = 0.65
    sublayer: float = 1.0
    water_table: float = 0.0
    K0: float = 0.5
    surcharge: float = 0.0
    strain_measure: str = "max_shear"
    strain_amplitude: str = "peak"
    damping: str = "increment"
    tolerance: float = 0.01
    max_iterations: int = 15
    iteration_table: str = "coarse"
    strain_function: StrainFunction = moving_centreline_strains
    _memo: dict = field(default_factory=dict, repr=False)
    _lock: Any = field(default_factory=threading.Lock, repr=False)

    def __post_init__(self) -> None:
        specs = self.curves
        if isinstance(specs, Mapping) or not isinstance(specs, Sequence):
            raise SoilInputError("curves must be a sequence with one entry per layer",
                                 field="curves")
        object.__setattr__(self, "curves",
                           tuple(curve_from_spec(c, layer=i) for i, c in enumerate(specs)))
        r = _positive(self.strain_ratio, "strain_ratio")
        if r > 1:
            raise SoilInputError(f"must lie in (0, 1], got {r}", field="strain_ratio")
        object.__setattr__(self, "strain_ratio", r)
        object.__setattr__(self, "sublayer", _positive(self.sublayer, "sublayer"))
        tol = _positive(self.tolerance, "tolerance")
        object.__setattr__(self, "tolerance", tol)
        if isinstance(self.max_iterations, bool) or int(self.max_iterations) < 1:
            raise SoilInputError(f"must be an integer >= 1, got {self.max_iterations!r}",
                                 field="max_iterations")
        object.__setattr__(self, "max_iterations", int(self.max_iterations))
        if self.strain_measure not in STRAIN_MEASURES:
            raise SoilInputError(f"unknown strain measure {self.strain_measure!r}; use one of "
                                 f"{STRAIN_MEASURES}", field="strain_measure")
        if self.iteration_table not in ("coarse", "full"):
            raise SoilInputError(f"unknown soil table {self.iteration_table!r}; use 'coarse' or "
                                 "'full'", field="iteration_table")
        if self.strain_amplitude not in AMPLITUDES:
            raise SoilInputError(f"unknown strain amplitude {self.strain_amplitude!r}; use one "
                                 f"of {AMPLITUDES}", field="strain_amplitude")
        if self.damping not in DAMPING_RULES:
            raise SoilInputError(f"unknown damping rule {self.damping!r}; use one of "
                                 f"{DAMPING_RULES}", field="damping")
        # the stress inputs are checked by mean_effective_stress; check them now, not mid-run
        mean_effective_stress(SoilProfile([Layer(None, 1e6, 0.3, 1000.0)]), [0.0],
                              self.water_table, self.K0, self.surcharge)

    SETTINGS = ("strain_ratio", "sublayer", "water_table", "K0", "surcharge", "strain_measure",
                "strain_amplitude", "damping", "tolerance", "max_iterations", "iteration_table")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> EquivalentLinear:
        """From a plain mapping (scenario files, CLI): ``curves`` (list of curve specs
        ``{"model": …}`` or None/empty for a linear layer) and any of :attr:`SETTINGS`.
        Unknown keys raise :class:`SoilInputError` naming the key."""
        d = dict(d)
        unknown = sorted(set(d) - set(cls.SETTINGS) - {"curves"})
        if unknown:
            raise SoilInputError(f"unknown key(s) {unknown}; allowed 'curves' and "
                                 f"{list(cls.SETTINGS)}", field=unknown[0])
        curves = [c or None for c in d.pop("curves", [])]
        return cls(curves, **d)

    def to_dict(self) -> dict[str, Any]:
        """The plain-mapping form read by :meth:`from_dict` (exact round trip)."""
        def spec(c: StrainCurve | None) -> dict[str, Any]:
            if c is None:
                return {}
            if isinstance(c, TableCurve):
                return {"model": "table", "strain": list(c.strain),
                        "modulus_ratio": list(c.modulus_ratio_values),
                        "damping": list(c.damping_values)}
            name = "hyperbolic" if isinstance(c, HyperbolicCurve) else "darendeli"
            out = {"model": name}
            out.update({f.name: getattr(c, f.name) for f in fields(c)
                        if getattr(c, f.name) is not None})
            return out

        d: dict[str, Any] = {"curves": [spec(c) for c in self.curves]}
        d.update({k: getattr(self, k) for k in self.SETTINGS})
        return d

    # ------------------------------------------------------------------ profile handling
    def layer_curves(self, profile: SoilProfile) -> tuple[StrainCurve | None, ...]:
        """The curves matched to ``profile``'s layers (the half-space linear if omitted)."""
        n = profile.n_layers
        if len(self.curves) == n:
            return self.curves
        if len(self.curves) == n - 1:
            return self.curves + (None,)
        raise SoilInputError(f"{len(self.curves)} curves given for a profile of {n} layers "
                             f"(give {n}, or {n - 1} to keep the half-space linear)",
                             field="curves")

    def split(self, profile: SoilProfile) -> tuple[SoilProfile, tuple[Sublayer, ...]]:
        """``profile`` with every finite layer split into sublayers ≤ ``sublayer`` m, and the
        sublayers (the half-space last)."""
        layers, subs = [], []
        top = 0.0
        for i, lay in enumerate(profile.layers):
            if lay.is_halfspace:
                layers.append(lay)
                subs.append(Sublayer(i, top, math.inf, top + 0.5 * self.sublayer))
                continue
            n = max(int(math.ceil(lay.thickness / self.sublayer - 1e-9)), 1)
            h = lay.thickness / n
            for j in range(n):
                layers.append(Layer(h, lay.E, lay.nu, lay.rho, lay.eta))
                subs.append(Sublayer(i, top + j * h, top + (j + 1) * h, top + (j + 0.5) * h))
            top += lay.thickness
        return (SoilProfile(layers, damping=profile.damping, name=profile.name), tuple(subs))

    @staticmethod
    def _with_moduli(base: SoilProfile, ratio: np.ndarray, eta: np.ndarray) -> SoilProfile:
        layers = []
        for lay, r, e in zip(base.layers, ratio, eta, strict=True):
            cs = lay.cs * math.sqrt(float(r))
            layers.append(Layer.from_wave_speeds(lay.thickness, cs, lay.cp, lay.rho, float(e)))
        return SoilProfile(layers, damping=base.damping, name=base.name)

    # ------------------------------------------------------------------ the iteration
    def solve(self, soil: SoilProfile, track: Any, train: Any, speed: float, *,
              coupling: str = "bell", f_max: float | None = None,
              start: Sequence[float] | None = None) -> EquivalentLinearSolution:
        """Iterate strain-compatible moduli for ``train`` at ``speed`` (m/s) → the converged
        :class:`EquivalentLinearSolution` (:class:`EquivalentLinearError` if not converged).

        ``start``: initial G/G_max per sublayer (default: the memo of the previous speed for
        the same soil/track/train/coupling, else 1 — the small-strain moduli)."""
        if not isinstance(soil, SoilProfile):
            raise SoilInputError("the strain-compatible model needs a layered SoilProfile, not "
                                 f"{type(soil).__name__}", field="soil")
        curves = self.layer_curves(soil)
        base, subs = self.split(soil)
        depth = np.array([s.mid for s in subs])
        sub_curves = [curves[s.layer] for s in subs]
        sigma_m = mean_effective_stress(soil, depth, self.water_table, self.K0, self.surcharge)
        eta_site = np.array([lay.eta for lay in base.layers])
        xi0 = np.array([0.0 if c is None else float(c.damping(0.0, sm))
                        for c, sm in zip(sub_curves, sigma_m, strict=True)])
        key = (soil, track, train, coupling, f_max)
        if start is None:
            with self._lock:
                start = self._memo.get(key)
        ratio = np.ones(len(subs)) if start is None else np.asarray(start, dtype=float).copy()
        if ratio.shape != (len(subs),) or np.any(~(ratio > 0)) or np.any(ratio > 1):
            raise SoilInputError(f"start needs {len(subs)} values of G/G_max in (0, 1]",
                                 field="start")

        def update(gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            r = np.ones_like(gamma)
            eta = eta_site.copy()
            for j, c in enumerate(sub_curves):
                if c is None:
                    continue
                r[j] = float(c.modulus_ratio(gamma[j], sigma_m[j]))
                xi = float(c.damping(gamma[j], sigma_m[j]))
                eta[j] = eta_site[j] + 2.0 * (xi - xi0[j]) if self.damping == "increment" \
                    else 2.0 * xi
            return r, eta

        eta = self._eta_for(ratio, sub_curves, sigma_m, eta_site, xi0)
        iterations: list[Iteration] = []
        prev: tuple[np.ndarray, np.ndarray] | None = None
        G_max = np.array([lay.mu for lay in base.layers])
        for _ in range(self.max_iterations):
            profile = self._with_moduli(base, ratio, eta)
            strains = self.strain_function(profile, track, train, speed, depth,
                                           coupling=coupling, f_max=f_max,
                                           soil_table=self.iteration_table)
            peak = strains.peak_shear_strain(self.strain_measure, self.strain_amplitude)
            gamma = self.strain_ratio * peak
            target, _ = update(gamma)
            step = self._step(ratio, target, prev)
            change = float(np.max(np.abs(step) / ratio))
            iterations.append(Iteration(ratio.copy(), peak, gamma, change))
            prev = (ratio, target)
            if change < self.tolerance:
                if change >= 1e-9:   # solve once more on the fixed-point estimate
                    ratio = np.clip(ratio + step, RATIO_FLOOR, 1.0)
                    eta = self._eta_for(ratio, sub_curves, sigma_m, eta_site, xi0)
                    profile = self._with_moduli(base, ratio, eta)
                with self._lock:
                    self._memo[key] = ratio.copy()
                return EquivalentLinearSolution(
                    speed=float(speed), sublayers=subs, profile=profile, depth=depth,
                    peak_strain=peak, effective_strain=gamma, modulus_ratio=ratio.copy(),
                    G=G_max * ratio, G_max=G_max, damping=eta.copy(), mean_stress=sigma_m,
                    iterations=tuple(iterations), strain_measure=self.strain_measure)
            ratio = np.clip(ratio + step, RATIO_FLOOR, 1.0)
            eta = self._eta_for(ratio, sub_curves, sigma_m, eta_site, xi0)
        hist = [it.max_change for it in iterations]
        raise EquivalentLinearError(
            f"strain-compatible moduli did not converge in {self.max_iterations} iterations at "
            f"{speed:.4g} m/s (largest change of G per iteration: "
            + ", ".join(f"{h:.1%}" for h in hist) + f"; tolerance {self.tolerance:.1%}); "
            "raise max_iterations or lower strain_ratio", hist)

    @staticmethod
    def _step(ratio: np.ndarray, target: np.ndarray,
              prev: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
        """Next change of G/G_max: the plain substitution step ``target − ratio`` (SHAKE),
        accelerated per sublayer by the secant slope s of the map ratio → target between the
        last two iterations (Steffensen/Aitken): step = (target − ratio)/(1 − s), s clipped to
        [0, 0.8] (the map is increasing: stiffer soil, smaller strains; at most ×5), and every
        step limited to halving or doubling G (a runaway near the critical speed must not
        overshoot to a vanishing modulus). Near the fixed point the step is the estimated
        distance to it, so "every modulus changes < 1 %" means "within ~1 % of the
        strain-compatible moduli"."""
        resid = target - ratio
        step = resid
        if prev is not None:
            r0, t0 = prev
            dr = ratio - r0
            ok = np.abs(dr) > 1e-12
            slope = np.where(ok, (target - t0) / np.where(ok, dr, 1.0), 0.0)
            step = resid / (1.0 - np.clip(slope, 0.0, 0.8))
        return np.clip(step, -0.5 * ratio, ratio)

    def _eta_for(self, ratio: np.ndarray, sub_curves: Sequence[StrainCurve | None],
                 sigma_m: np.ndarray, eta_site: np.ndarray, xi0: np.ndarray) -> np.ndarray:
        """Loss factors consistent with the starting G/G_max ``ratio`` (the strain each curve
        maps to that ratio, found by bisection in log γ; η_site where the ratio is 1)."""
        eta = eta_site.copy()
        for j, c in enumerate(sub_curves):
            if c is None or ratio[j] >= 1.0:
                continue
            lo, hi = math.log(1e-9), math.log(1.0)
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if float(c.modulus_ratio(math.exp(mid), sigma_m[j])) > ratio[j]:
                    lo = mid
                else:
                    hi = mid
            xi = float(c.damping(math.exp(0.5 * (lo + hi)), sigma_m[j]))
            eta[j] = eta_site[j] + 2.0 * (xi - xi0[j]) if self.damping == "increment" \
                else 2.0 * xi
        return eta

    # ------------------------------------------------------------------ the solver hook
    def simulate(self, soil: SoilProfile, track: Any, train: Any, speed: float,
                 method: str = "moving", **options: Any) -> Any:
        """``rd.simulate`` with strain-compatible moduli → Result whose
        ``meta["equivalent_linear"]`` is the :class:`EquivalentLinearSolution`.

        ``method="moving"``: the moving solution for the converged profile. ``"finite"``: the
        moduli from the moving iteration at this speed, then one finite-track run on them."""
        from ..solvers import solver_for

        coupling = options.get("coupling", "bell")
        f_max = options.get("f_max") if method == "moving" else None
        sol = self.solve(soil, track, train, speed, coupling=coupling, f_max=f_max)
        res = solver_for(method)(sol.profile, track, train, speed, **options)
        res.meta["equivalent_linear"] = sol
        res.meta["soil_model"] = ("equivalent-linear (moduli from the moving iteration)"
                                  if method == "finite" else "equivalent-linear")
        return res


LEDSGAARD_CURVES = (
    {"model": "darendeli", "PI": 30.0, "OCR": 4.0},    # 1 dry crust (desiccated: over-consolidated)
    {"model": "darendeli", "PI": 60.0, "OCR": 1.5},    # 2 organic clay (gyttja)
    {"model": "darendeli", "PI": 30.0, "OCR": 1.2},    # 3 clay
    {"model": "darendeli", "PI": 30.0, "OCR": 1.2},    # 4 clay
    {"model": "darendeli", "PI": 30.0, "OCR": 1.2},    # 5 clay (half-space)
)
"""Darendeli (2001) curves for the five Ledsgaard layers (DATA.md site values), f = 1 Hz, N = 10.

Where the parameters come from: Madshus & Kaynia (2000) and Hall (2003) describe a dry crust over
a soft organic clay (gyttja) of very high water content over soft marine clay, but the material
available here gives no index properties, so PI and OCR are *assumed* from typical West-Swedish
values: PI 60 % for the organic clay, 30 % for the clays and the crust; OCR 4 for the desiccated
crust, 1.5 for the organic clay and 1.2 below. Not fitted to the measurements.

With them the iteration softens the organic clay to G/G_max ≈ 0.26 already at 70 km/h and the
strain-compatible deflections exceed the measured ones at 70, 185 and 200 km/h (the Article I
report's table). Organic clays and peats are markedly more linear than Darendeli's mineral
soils; a curve about 2.5 times more linear for layer 2 (Darendeli with PI = 200, an
extrapolation beyond his data: γ_r ≈ 0.16 % instead of 0.064 % at σ'_m ≈ 25 kPa) brings both
70 and 200 km/h close to the measurements — a sensitivity, not the documented choice."""
LEDSGAARD_WATER_TABLE = 1.1
"""m: assumed at the base of the dry crust (layer 1 of DATA.md)."""


def ledsgaard_model(track: Any = None, **settings: Any) -> EquivalentLinear:
    """The documented Ledsgaard choice: :data:`LEDSGAARD_CURVES`, water table
    :data:`LEDSGAARD_WATER_TABLE`, K0 = 0.5 and the embankment's weight as surcharge under the
    track centre line (``track.mass``·g/``track.width``, 19.9 kPa for Model 1; None: no
    surcharge) and the strain amplitude ``"half_range"``: the line has carried many trains, so
    the soil under it works on unload–reload (Masing) loops from rest to the peak strain, whose
    single amplitude is half the peak (the ``"peak"`` amplitude would be the secant modulus of a
    first, virgin loading). ``settings`` override any other :class:`EquivalentLinear` field."""
    from .strain_curves import GRAVITY

    surcharge = 0.0 if track is None else float(track.mass) * GRAVITY / float(track.width)
    kw: dict[str, Any] = dict(water_table=LEDSGAARD_WATER_TABLE, K0=0.5, surcharge=surcharge,
                              strain_amplitude="half_range")
    kw.update(settings)
    return EquivalentLinear(LEDSGAARD_CURVES, **kw)


__all__ = ["LEDSGAARD_CURVES", "LEDSGAARD_WATER_TABLE", "CentrelineStrains", "EquivalentLinear",
           "EquivalentLinearError", "EquivalentLinearSolution", "Iteration", "Sublayer",
           "centreline_strains", "ledsgaard_model", "moving_centreline_strains"]
