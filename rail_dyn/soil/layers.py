"""Soil layers, layered profiles and their wave speeds.

A :class:`Layer` is linear viscoelastic: Young's modulus ``E`` (Pa), Poisson's ratio ``nu``
(0 ≤ ν < 0.5), density ``rho`` (kg/m³), loss factor ``eta`` (–) and thickness ``thickness`` (m;
``None`` for the half-space at the bottom of a :class:`SoilProfile`).

Complex Lamé constants (seed, both articles; DESIGN §2.1), time convention ``exp(+iωt)``::

    μ(ω) = E·(1 + i·(η·sign ω + η·ω/(2π·100 Hz))) / (2(1+ν))      (damping="hysteretic+viscous")
    μ(ω) = E·(1 + i·η·sign ω) / (2(1+ν))                           (damping="hysteretic")
    λ(ω) = 2μ(ω)·ν/(1−2ν)

Hysteretic and linear viscous damping are equal at 100 Hz in the default model. Both forms are
conjugate-symmetric, μ(−ω) = conj μ(ω), so time histories come out real.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

VISCOUS_REFERENCE_HZ = 100.0
DAMPING_MODELS = ("hysteretic+viscous", "hysteretic")


class SoilInputError(ValueError):
    """Invalid soil input. ``layer`` is the 0-based layer index (or None), ``field`` the name."""

    def __init__(self, message: str, *, layer: int | None = None, field: str | None = None):
        where = f"layer {layer}" if layer is not None else "soil profile"
        if field:
            where += f", field '{field}'"
        super().__init__(f"{where}: {message}")
        self.layer = layer
        self.field = field
        self.reason = message


MAGNITUDE_RANGE = (1e-100, 1e100)
"""Positive magnitudes a layer's E (Pa), ρ (kg/m³), thickness (m) and wave speeds (m/s, their
square root: 1e-50 … 1e50) may take. The kernel squares moduli and multiplies them by ρω²: inside
this range nothing overflows or underflows to zero, so a result is never inf/nan by accident of
the float range (real soils are 1e3–1e12 Pa, 1–1e4 kg/m³)."""
MAX_LOSS_FACTOR = 1e10


def _finite(value: object, name: str, layer: int | None) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SoilInputError(f"must be a number, got {value!r}", layer=layer, field=name) from None
    except OverflowError:       # an int beyond the float range
        raise SoilInputError(f"must be finite, got an integer of {len(str(abs(value)))} digits "
                             "(beyond the float range)", layer=layer, field=name) from None
    if not math.isfinite(x):
        raise SoilInputError(f"must be finite, got {x!r}", layer=layer, field=name)
    return x


def _in_range(x: float, name: str, unit: str, layer: int | None, power: float = 1.0) -> None:
    """``x`` > 0 within MAGNITUDE_RANGE**power (else SoilInputError naming ``name``)."""
    lo, hi = (m**power for m in MAGNITUDE_RANGE)
    if not lo <= x <= hi:
        raise SoilInputError(f"must lie in {lo:g} … {hi:g} {unit} (the float range the kernel "
                             f"computes in), got {x!r}", layer=layer, field=name)


def rayleigh_ratio(nu: float) -> float:
    """c_R/c_S of an elastic half-space: the root in (0, 1) of the Rayleigh equation.

    ξ = (c_R/c_S)² solves ξ³ − 8ξ² + 8ξ(3 − 2q²) − 16(1 − q²) = 0 with q = c_S/c_P
    (DATA.md "Closed-form checks"); exactly one root lies in (0, 1) for 0 ≤ ν < 0.5.
    """
    if not (0.0 <= nu < 0.5):
        raise SoilInputError(f"Poisson's ratio must satisfy 0 <= nu < 0.5, got {nu}", field="nu")
    q2 = (1.0 - 2.0 * nu) / (2.0 * (1.0 - nu))
    roots = np.roots([1.0, -8.0, 8.0 * (3.0 - 2.0 * q2), -16.0 * (1.0 - q2)])
    real = [r.real for r in roots if abs(r.imag) < 1e-10 and 0.0 < r.real < 1.0]
    # Newton polish of the bracketed root for full double precision.
    xi = min(real)
    for _ in range(3):
        f = xi**3 - 8 * xi**2 + 8 * xi * (3 - 2 * q2) - 16 * (1 - q2)
        df = 3 * xi**2 - 16 * xi + 8 * (3 - 2 * q2)
        xi -= f / df
    return math.sqrt(xi)


def rayleigh_speed(cs: float, nu: float) -> float:
    """Exact Rayleigh-wave speed (m/s) of a half-space with shear speed ``cs`` (m/s) and ``nu``."""
    cs = _finite(cs, "cs", None)
    if cs <= 0:
        raise SoilInputError(f"shear-wave speed must be > 0, got {cs}", field="cs")
    return cs * rayleigh_ratio(_finite(nu, "nu", None))


def rayleigh_speed_approx(cs: float, nu: float) -> float:
    """Viktorov's approximation c_R ≈ (0.87 + 1.12ν)/(1 + ν)·c_S (m/s), shown beside the exact
    root."""
    return (0.87 + 1.12 * nu) / (1.0 + nu) * cs


@dataclass(frozen=True)
class Layer:
    """One horizontal soil layer (``thickness=None``: the half-space at the bottom).

    Parameters
    ----------
    thickness : m, > 0, or None for the half-space.
    E : Young's modulus, Pa, > 0.
    nu : Poisson's ratio, 0 ≤ ν < 0.5.
    rho : density, kg/m³, > 0.
    eta : loss factor (hysteretic), ≥ 0.
    """

    thickness: float | None
    E: float
    nu: float
    rho: float
    eta: float = 0.0

    def __post_init__(self) -> None:
        self._validated(None)

    def _validated(self, index: int | None) -> Layer:
        if self.thickness is not None:
            h = _finite(self.thickness, "thickness", index)
            if h <= 0:
                raise SoilInputError(f"thickness must be > 0 m, got {h}", layer=index,
                                     field="thickness")
            object.__setattr__(self, "thickness", h)
        E = _finite(self.E, "E", index)
        nu = _finite(self.nu, "nu", index)
        rho = _finite(self.rho, "rho", index)
        eta = _finite(self.eta, "eta", index)
        if E <= 0:
            raise SoilInputError(f"Young's modulus must be > 0 Pa, got {E}", layer=index, field="E")
        if not (0.0 <= nu < 0.5):
            raise SoilInputError(
                f"Poisson's ratio must satisfy 0 <= nu < 0.5, got {nu}"
                + (" (0.5 is incompressible: c_P would be infinite)" if nu == 0.5 else ""),
                layer=index, field="nu")
        if rho <= 0:
            raise SoilInputError(f"density must be > 0 kg/m³, got {rho}", layer=index, field="rho")
        if eta < 0:
            raise SoilInputError(f"loss factor must be >= 0, got {eta}", layer=index, field="eta")
        if self.thickness is not None:
            _in_range(self.thickness, "thickness", "m", index)
        _in_range(E, "E", "Pa", index)
        _in_range(rho, "rho", "kg/m³", index)
        if eta > MAX_LOSS_FACTOR:
            raise SoilInputError(f"loss factor must be <= {MAX_LOSS_FACTOR:g} (|μ(ω)|² must stay "
                                 f"in the float range), got {eta!r}", layer=index, field="eta")
        # c_S² = E/(2(1+ν)ρ) must stay representable: E and ρ each in range can still overflow
        # or vanish in the ratio (E = 1e100 Pa over ρ = 1e-100 kg/m³); blame the extreme one
        cs2 = E / (2 * (1 + nu)) / rho
        if not MAGNITUDE_RANGE[0] <= cs2 <= MAGNITUDE_RANGE[1]:
            blame = "rho" if abs(math.log10(rho)) > abs(math.log10(E)) else "E"
            raise SoilInputError(
                f"E = {E!r} Pa with rho = {rho!r} kg/m³ gives c_S = sqrt(E/(2(1+nu)rho)) = "
                f"{math.sqrt(cs2):.3g} m/s, outside 1e-50 … 1e50 m/s (the float range the "
                "kernel computes in)", layer=index, field=blame)
        for name, value in (("E", E), ("nu", nu), ("rho", rho), ("eta", eta)):
            object.__setattr__(self, name, value)
        return self

    @classmethod
    def from_wave_speeds(cls, thickness: float | None, cs: float, cp: float, rho: float,
                         eta: float = 0.0) -> Layer:
        """Layer from shear and compression wave speeds (m/s), density and loss factor.

        ν = (c_P² − 2c_S²) / (2(c_P² − c_S²)), E = 2ρc_S²(1+ν). Requires c_P > √2·c_S (ν ≥ 0).
        """
        cs = _finite(cs, "cs", None)
        cp = _finite(cp, "cp", None)
        rho_f = _finite(rho, "rho", None)
        if cs <= 0:
            raise SoilInputError(f"shear-wave speed must be > 0 m/s, got {cs}", field="cs")
        if cp <= math.sqrt(2.0) * cs:
            raise SoilInputError(
                f"c_P must exceed sqrt(2)*c_S = {math.sqrt(2) * cs:.1f} m/s (nu >= 0), got {cp}",
                field="cp")
        if rho_f <= 0:
            raise SoilInputError(f"density must be > 0 kg/m³, got {rho_f}", field="rho")
        _in_range(cs, "cs", "m/s", None, power=0.5)
        _in_range(cp, "cp", "m/s", None, power=0.5)
        _in_range(rho_f, "rho", "kg/m³", None)
        # in the ratio q = c_S/c_P (no c_P² to overflow): ν = (1 − 2q²)/(2(1 − q²))
        q2 = (cs / cp) ** 2
        nu = (1 - 2 * q2) / (2 * (1 - q2))
        E = 2 * rho_f * cs**2 * (1 + nu)
        try:
            return cls(thickness, E, nu, rho_f, eta)
        except SoilInputError as err:
            if err.field != "E":
                raise
            raise SoilInputError(f"with rho = {rho_f!r} kg/m³ gives E = 2·rho·c_S²(1+nu) = {E!r} "
                                 f"Pa: {err.reason}", field="cs") from None

    @property
    def is_halfspace(self) -> bool:
        return self.thickness is None

    @property
    def mu(self) -> float:
        """Real shear modulus, Pa."""
        return self.E / (2 * (1 + self.nu))

    @property
    def lam(self) -> float:
        """Real Lamé λ, Pa."""
        return 2 * self.mu * self.nu / (1 - 2 * self.nu)

    @property
    def cs(self) -> float:
        """Shear-wave speed √(μ/ρ), m/s (real modulus)."""
        return math.sqrt(self.mu / self.rho)

    @property
    def cp(self) -> float:
        """Compression-wave speed √((λ+2μ)/ρ), m/s (real moduli)."""
        return math.sqrt((self.lam + 2 * self.mu) / self.rho)

    @property
    def cr(self) -> float:
        """Exact Rayleigh-wave speed of a half-space of this material, m/s."""
        return self.cs * rayleigh_ratio(self.nu)

    @property
    def cr_approx(self) -> float:
        """Approximate Rayleigh speed (0.87+1.12ν)/(1+ν)·c_S, m/s."""
        return rayleigh_speed_approx(self.cs, self.nu)

    def complex_moduli(self, omega: ArrayLike,
                       damping: str = "hysteretic+viscous") -> tuple[np.ndarray, np.ndarray]:
        """Complex (μ(ω), λ(ω)) in Pa for angular frequencies ``omega`` (rad/s), DESIGN §2.1.

        ``omega`` may be complex, ω = ω_r − iε (the exponential window of the finite solver,
        Kausel & Roësset): the hysteretic term takes its sign from Re ω, η·sign(Re ω), and the
        viscous term η·ω/(2π·100 Hz) is analytically continued (complex), so that μ(ω) is
        analytic in each half-plane Re ω ≷ 0 and μ(−conj ω) = conj μ(ω) still holds.
        """
        omega = np.asarray(omega)
        omega = omega if np.iscomplexobj(omega) else omega.astype(float)
        sign = np.sign(omega.real)
        if damping == "hysteretic+viscous":
            loss = self.eta * (sign + omega / (2 * np.pi * VISCOUS_REFERENCE_HZ))
        elif damping == "hysteretic":
            loss = self.eta * sign
        else:
            raise SoilInputError(f"unknown damping model {damping!r}; use one of {DAMPING_MODELS}",
                                 field="damping")
        mu = self.mu * (1 + 1j * loss)
        return mu, 2 * mu * self.nu / (1 - 2 * self.nu)


@dataclass(frozen=True)
class WaveSpeeds:
    """Wave speeds of one layer, m/s."""

    cp: float
    cs: float
    cr: float
    cr_approx: float


@dataclass(frozen=True)
class SoilProfile:
    """Ordered horizontal layers from the surface down; the last one is the half-space.

    ``damping`` selects the complex-modulus model of DESIGN §2.1: ``"hysteretic+viscous"``
    (default, the seed's) or ``"hysteretic"``.
    """

    layers: tuple[Layer, ...]
    damping: str = "hysteretic+viscous"
    name: str = field(default="", compare=False)

    def __init__(self, layers: Iterable[Layer] | Sequence[Layer],
                 damping: str = "hysteretic+viscous", name: str = ""):
        layers = tuple(layers)
        if not layers:
            raise SoilInputError("needs at least one layer (the half-space)")
        for i, layer in enumerate(layers):
            if not isinstance(layer, Layer):
                raise SoilInputError(f"expected a Layer, got {type(layer).__name__}", layer=i)
            layer._validated(i)
            if layer.is_halfspace and i != len(layers) - 1:
                raise SoilInputError("the half-space (thickness None) must be the last layer",
                                     layer=i, field="thickness")
        if not layers[-1].is_halfspace:
            raise SoilInputError("the last layer must be the half-space (thickness None)",
                                 layer=len(layers) - 1, field="thickness")
        if damping not in DAMPING_MODELS:
            raise SoilInputError(f"unknown damping model {damping!r}; use one of {DAMPING_MODELS}",
                                 field="damping")
        object.__setattr__(self, "layers", layers)
        object.__setattr__(self, "damping", damping)
        object.__setattr__(self, "name", name)

    @classmethod
    def from_rows(cls, rows: Iterable[dict], **kw) -> SoilProfile:
        """Profile from table rows (dicts). Each row gives ``thickness`` (None/NaN/'' for the
        half-space) and either ``E, nu`` or ``cs, cp``, plus ``rho`` and ``eta``. Errors name the
        row index and the field."""
        layers = []
        for i, row in enumerate(rows):
            h = row.get("thickness")
            if h is None or h == "" or (isinstance(h, float) and math.isnan(h)):
                h = None
            try:
                if row.get("E") is not None and row.get("nu") is not None:
                    layers.append(Layer(h, row["E"], row["nu"], row.get("rho"),
                                        row.get("eta", 0.0)))
                else:
                    layers.append(Layer.from_wave_speeds(h, row.get("cs"), row.get("cp"),
                                                         row.get("rho"), row.get("eta", 0.0)))
            except SoilInputError as err:
                raise SoilInputError(err.reason, layer=i, field=err.field) from None
        return cls(layers, **kw)

    @classmethod
    def homogeneous(cls, E: float, nu: float, rho: float, eta: float = 0.0, **kw) -> SoilProfile:
        """A homogeneous half-space."""
        return cls([Layer(None, E, nu, rho, eta)], **kw)

    def with_damping(self, damping: str) -> SoilProfile:
        return SoilProfile(self.layers, damping=damping, name=self.name)

    def replace_layer(self, index: int, **changes) -> SoilProfile:
        """A copy with one layer's fields changed (``thickness``, ``E``, ``nu``, ``rho``,
        ``eta``)."""
        layers = list(self.layers)
        old = layers[index]
        fields = dict(thickness=old.thickness, E=old.E, nu=old.nu, rho=old.rho, eta=old.eta)
        fields.update(changes)
        try:
            layers[index] = Layer(**fields)
        except SoilInputError as err:
            raise SoilInputError(err.reason, layer=index, field=err.field) from None
        return SoilProfile(layers, damping=self.damping, name=self.name)

    @property
    def n_layers(self) -> int:
        return len(self.layers)

    @property
    def depths(self) -> np.ndarray:
        """Depth of the top of each layer, m."""
        h = [lay.thickness for lay in self.layers[:-1]]
        return np.concatenate([[0.0], np.cumsum(h)])

    def wave_speeds(self) -> list[WaveSpeeds]:
        """Per layer: c_P, c_S, exact c_R and approximate c_R (m/s), surface first."""
        return [WaveSpeeds(lay.cp, lay.cs, lay.cr, lay.cr_approx) for lay in self.layers]

    @property
    def cs_min(self) -> float:
        return min(lay.cs for lay in self.layers)

    @property
    def cs_max(self) -> float:
        return max(lay.cs for lay in self.layers)

    @property
    def cp_min(self) -> float:
        return min(lay.cp for lay in self.layers)

    @property
    def is_undamped(self) -> bool:
        return all(lay.eta == 0 for lay in self.layers)
