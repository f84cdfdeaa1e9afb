"""Modulus-reduction and damping curves G/G_max(γ), ξ(γ) of soils for equivalent-linear analysis.

Strains γ are *engineering* shear strain amplitudes as fractions (not %), the quantity that
resonant-column / cyclic simple-shear tests report and that these curves are indexed by; damping
ξ is the damping *ratio* (–); the loss factor of :class:`~rail_dyn.soil.layers.Layer` is η = 2ξ.

Three models, one interface (``modulus_ratio(γ, mean_stress)``, ``damping(γ, mean_stress)``,
``mean_stress`` in Pa, ignored by the stress-independent models):

* :class:`HyperbolicCurve` — Hardin & Drnevich (1972b), "Shear modulus and damping in soils:
  design equations and curves", J. Soil Mech. Found. Div. ASCE 98(SM7):
  G/G_max = 1/(1 + γ/γ_r) with the reference strain γ_r (G/G_max = ½ at γ = γ_r), and their
  damping rule ξ = ξ_max·(1 − G/G_max) + ξ_min.
* :class:`DarendeliCurve` — Darendeli (2001), "Development of a new family of normalized modulus
  reduction and material damping curves", PhD thesis, U. Texas at Austin, Ch. 8–9:
  γ_r = (φ1 + φ2·PI·OCR^φ3)·(σ'_m/p_a)^φ4 (%), G/G_max = 1/(1 + (γ/γ_r)^a), a = φ5;
  ξ = b·(G/G_max)^0.1·D_Masing + D_min with D_min = (φ6 + φ7·PI·OCR^φ8)(σ'_m/p_a)^φ9(1 + φ10 ln f)
  (%), b = φ11 + φ12 ln N and D_Masing the Masing damping of the modified hyperbola
  (c1·D_{a=1} + c2·D_{a=1}² + c3·D_{a=1}³, Darendeli Eq. 9.3). The constants are the ones
  calibrated on all data (Darendeli 2001, §9.2), typed once in :data:`DARENDELI_PHI`.
* :class:`TableCurve` — a user table (strain, G/G_max, ξ), interpolated linearly in log γ and
  held constant outside its range; G/G_max must be non-increasing in (0, 1], ξ non-decreasing.

Mean effective stress (:func:`mean_effective_stress`): σ'_v(z) = ∫ρg dz − γ_w·max(z − z_w, 0) (+ a
surcharge), σ'_m = σ'_v·(1 + 2K0)/3.

Bad input raises :class:`~rail_dyn.soil.layers.SoilInputError` naming the field (and the layer
when the curve is built from a spec with :func:`curve_from_spec`, as the equivalent-linear model
does).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .layers import SoilInputError, SoilProfile

ATMOSPHERIC_PRESSURE = 101_325.0
"""p_a (Pa): Darendeli normalises σ'_m by one atmosphere."""
GRAVITY = 9.81
"""g (m/s²)."""
WATER_UNIT_WEIGHT = 1000.0 * GRAVITY
"""γ_w (N/m³)."""

DARENDELI_PHI = (0.0352, 0.0010, 0.3246, 0.3483, 0.9190, 0.8005,
                 0.0129, -0.1069, -0.2889, 0.2919, 0.6329, -0.0057)
"""φ1 … φ12 of Darendeli (2001) §9.2 (all data): reference strain (φ1–φ4, %), curvature (φ5),
small-strain damping (φ6–φ10, %), scaling of the Masing damping (φ11, φ12)."""


def _number(value: Any, name: str, layer: int | None) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SoilInputError(f"must be a number, got {value!r}", layer=layer,
                             field=name) from None
    if not math.isfinite(x):
        raise SoilInputError(f"must be finite, got {x!r}", layer=layer, field=name)
    return x


def _strain(gamma: ArrayLike) -> np.ndarray:
    return np.abs(np.asarray(gamma, dtype=float))


STRAIN_SEARCH_RANGE = (1e-9, 1.0)
"""The strains (–) that :meth:`strain_at` (G/G_max → γ) returns: outside them the curves are
flat to the moduli of interest (1e-9: G/G_max ≥ 1 − 1e-5 for γ_r ≥ 1e-4)."""


def _clip_strain(gamma: float) -> float:
    lo, hi = STRAIN_SEARCH_RANGE
    return min(max(float(gamma), lo), hi)


def bisect_strain(curve: Any, ratio: float, mean_stress: float | None = None) -> float:
    """The strain γ (–) where ``curve``'s G/G_max falls through ``ratio``, by 60 bisections in
    log γ over :data:`STRAIN_SEARCH_RANGE` (for any non-increasing curve; the reference of the
    closed-form inverses)."""
    lo, hi = (math.log(x) for x in STRAIN_SEARCH_RANGE)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if float(curve.modulus_ratio(math.exp(mid), mean_stress)) > ratio:
            lo = mid
        else:
            hi = mid
    return math.exp(0.5 * (lo + hi))


@dataclass(frozen=True)
class HyperbolicCurve:
    """Hardin–Drnevich hyperbola G/G_max = 1/(1 + γ/γ_r), ξ = ξ_max(1 − G/G_max) + ξ_min.

    Parameters
    ----------
    reference_strain : γ_r (–, > 0), the strain where G/G_max = ½ (e.g. 1e-3 = 0.1 % for a
        plastic clay).
    damping_max : ξ_max (–, ≥ 0), the damping ratio approached at large strain (Hardin &
        Drnevich 1972b: 0.2–0.3 for clays).
    damping_min : ξ_min (–, ≥ 0), the small-strain damping ratio.
    """

    reference_strain: float
    damping_max: float = 0.25
    damping_min: float = 0.0

    def __post_init__(self) -> None:
        self.check(None)

    def check(self, layer: int | None) -> None:
        """Raise :class:`SoilInputError` (naming ``layer`` and the field) if invalid."""
        if _number(self.reference_strain, "reference_strain", layer) <= 0:
            raise SoilInputError(f"reference strain gamma_r must be > 0, got "
                                 f"{self.reference_strain}", layer=layer,
                                 field="reference_strain")
        for name in ("damping_max", "damping_min"):
            x = _number(getattr(self, name), name, layer)
            if not 0.0 <= x < 1.0:
                raise SoilInputError(f"damping ratio must be in [0, 1), got {x}", layer=layer,
                                     field=name)

    def modulus_ratio(self, gamma: ArrayLike, mean_stress: float | None = None) -> np.ndarray:
        """G/G_max (–) at engineering shear strain ``gamma`` (–)."""
        return 1.0 / (1.0 + _strain(gamma) / self.reference_strain)

    def damping(self, gamma: ArrayLike, mean_stress: float | None = None) -> np.ndarray:
        """ξ (–) at ``gamma`` (–): Hardin & Drnevich's ξ_max(1 − G/G_max) + ξ_min."""
        return self.damping_max * (1.0 - self.modulus_ratio(gamma)) + self.damping_min

    def strain_at(self, ratio: float, mean_stress: float | None = None) -> float:
        """The strain γ (–) where G/G_max = ``ratio`` (in (0, 1)): γ_r·(1/ratio − 1), the
        hyperbola inverted, clipped to :data:`STRAIN_SEARCH_RANGE`."""
        return _clip_strain(self.reference_strain * (1.0 / float(ratio) - 1.0))


def masing_damping_hyperbolic(ratio: ArrayLike) -> np.ndarray:
    """Masing damping ratio (–) of the hyperbola (a = 1) at γ/γ_r = ``ratio``.

    D = (1/π)·[4(γ − γ_r ln((γ + γ_r)/γ_r))/(γ²/(γ + γ_r)) − 2] (Darendeli 2001 Eq. 9.3a, in
    fractions). Series form for small ratios, where the closed form cancels catastrophically:
    D = (1/π)·(2x/3 − x²/3 + x³/5 − …), x = γ/γ_r."""
    x = np.asarray(ratio, dtype=float)
    small = x < 1e-3
    xs = np.where(small, 1.0, x)
    closed = (4.0 * (xs - np.log1p(xs)) * (xs + 1.0) / xs**2 - 2.0) / math.pi
    series = (2.0 * x / 3.0 - x**2 / 3.0 + x**3 / 5.0) / math.pi
    return np.where(small, series, closed)


@dataclass(frozen=True)
class DarendeliCurve:
    """Darendeli (2001) curves from plasticity index, OCR, frequency and number of cycles.

    Parameters
    ----------
    PI : plasticity index (%, ≥ 0).
    OCR : over-consolidation ratio (–, ≥ 1).
    frequency : loading frequency f (Hz, > 0; default 1 Hz, Darendeli's reference).
    n_cycles : number of loading cycles N (≥ 1; default 10).
    mean_stress : σ'_m (Pa, > 0) fixed for this curve, or None (default) to take it from the
        depth (:func:`mean_effective_stress`), which the equivalent-linear model supplies.
    """

    PI: float
    OCR: float = 1.0
    frequency: float = 1.0
    n_cycles: float = 10.0
    mean_stress: float | None = None

    def __post_init__(self) -> None:
        self.check(None)

    def check(self, layer: int | None) -> None:
        """Raise :class:`SoilInputError` (naming ``layer`` and the field) if invalid."""
        if _number(self.PI, "PI", layer) < 0:
            raise SoilInputError(f"plasticity index must be >= 0 %, got {self.PI}", layer=layer,
                                 field="PI")
        if _number(self.OCR, "OCR", layer) < 1:
            raise SoilInputError(f"over-consolidation ratio must be >= 1, got {self.OCR}",
                                 layer=layer, field="OCR")
        if _number(self.frequency, "frequency", layer) <= 0:
            raise SoilInputError(f"must be > 0 Hz, got {self.frequency}", layer=layer,
                                 field="frequency")
        if _number(self.n_cycles, "n_cycles", layer) < 1:
            raise SoilInputError(f"must be >= 1, got {self.n_cycles}", layer=layer,
                                 field="n_cycles")
        if self.mean_stress is not None and _number(self.mean_stress, "mean_stress", layer) <= 0:
            raise SoilInputError(f"must be > 0 Pa, got {self.mean_stress}", layer=layer,
                                 field="mean_stress")

    def _stress(self, mean_stress: float | None) -> float:
        s = self.mean_stress if self.mean_stress is not None else mean_stress
        if s is None or not s > 0:
            raise SoilInputError(f"Darendeli curves need a mean effective stress > 0 Pa, got "
                                 f"{s}", field="mean_stress")
        return float(s)

    def reference_strain(self, mean_stress: float | None = None) -> float:
        """γ_r (–) = (φ1 + φ2·PI·OCR^φ3)·(σ'_m/p_a)^φ4 / 100."""
        p = DARENDELI_PHI
        s = self._stress(mean_stress) / ATMOSPHERIC_PRESSURE
        return (p[0] + p[1] * self.PI * self.OCR ** p[2]) * s ** p[3] / 100.0

    def modulus_ratio(self, gamma: ArrayLike, mean_stress: float | None = None) -> np.ndarray:
        """G/G_max (–) = 1/(1 + (γ/γ_r)^a), a = φ5."""
        return 1.0 / (1.0 + (_strain(gamma) / self.reference_strain(mean_stress))
                      ** DARENDELI_PHI[4])

    def strain_at(self, ratio: float, mean_stress: float | None = None) -> float:
        """The strain γ (–) where G/G_max = ``ratio`` (in (0, 1)): γ_r·(1/ratio − 1)^(1/a),
        the curve inverted, clipped to :data:`STRAIN_SEARCH_RANGE`."""
        x = 1.0 / float(ratio) - 1.0
        return _clip_strain(self.reference_strain(mean_stress) * x ** (1.0 / DARENDELI_PHI[4])
                            if x > 0 else 0.0)

    def damping_min(self, mean_stress: float | None = None) -> float:
        """D_min (–) = (φ6 + φ7·PI·OCR^φ8)·(σ'_m/p_a)^φ9·(1 + φ10·ln f) / 100."""
        p = DARENDELI_PHI
        s = self._stress(mean_stress) / ATMOSPHERIC_PRESSURE
        return ((p[5] + p[6] * self.PI * self.OCR ** p[7]) * s ** p[8]
                * (1.0 + p[9] * math.log(self.frequency)) / 100.0)

    def damping(self, gamma: ArrayLike, mean_stress: float | None = None) -> np.ndarray:
        """ξ (–) = b·(G/G_max)^0.1·D_Masing + D_min (Darendeli 2001 Eq. 9.3)."""
        p = DARENDELI_PHI
        a = p[4]
        d1 = 100.0 * masing_damping_hyperbolic(_strain(gamma)
                                               / self.reference_strain(mean_stress))  # %
        c1 = -1.1143 * a * a + 1.8618 * a + 0.2523
        c2 = 0.0805 * a * a - 0.0710 * a - 0.0095
        c3 = -0.0005 * a * a + 0.0002 * a + 0.0003
        d_masing = (c1 * d1 + c2 * d1**2 + c3 * d1**3) / 100.0
        b = p[10] + p[11] * math.log(self.n_cycles)
        return (b * self.modulus_ratio(gamma, mean_stress) ** 0.1 * d_masing
                + self.damping_min(mean_stress))


@dataclass(frozen=True)
class TableCurve:
    """A user table: strains (–, > 0, strictly increasing), G/G_max (in (0, 1], non-increasing)
    and ξ (–, in [0, 1), non-decreasing). Linear interpolation in log γ; constant outside."""

    strain: tuple[float, ...]
    modulus_ratio_values: tuple[float, ...]
    damping_values: tuple[float, ...]

    def __init__(self, strain: ArrayLike, modulus_ratio: ArrayLike, damping: ArrayLike) -> None:
        object.__setattr__(self, "strain", tuple(float(x) for x in np.ravel(strain)))
        object.__setattr__(self, "modulus_ratio_values",
                           tuple(float(x) for x in np.ravel(modulus_ratio)))
        object.__setattr__(self, "damping_values", tuple(float(x) for x in np.ravel(damping)))
        self.check(None)

    def check(self, layer: int | None) -> None:
        """Raise :class:`SoilInputError` (naming ``layer`` and the field) if invalid."""
        g = np.asarray(self.strain)
        r = np.asarray(self.modulus_ratio_values)
        d = np.asarray(self.damping_values)
        if g.size < 2:
            raise SoilInputError("needs at least two strains", layer=layer, field="strain")
        if r.size != g.size or d.size != g.size:
            raise SoilInputError(f"strain, modulus_ratio and damping need the same length, got "
                                 f"{g.size}, {r.size}, {d.size}", layer=layer,
                                 field="modulus_ratio" if r.size != g.size else "damping")
        for name, arr in (("strain", g), ("modulus_ratio", r), ("damping", d)):
            if not np.all(np.isfinite(arr)):
                raise SoilInputError("must be finite", layer=layer, field=name)
        if np.any(g <= 0) or np.any(np.diff(g) <= 0):
            raise SoilInputError("strains must be > 0 and strictly increasing", layer=layer,
                                 field="strain")
        if np.any(r <= 0) or np.any(r > 1):
            raise SoilInputError("G/G_max must lie in (0, 1]", layer=layer,
                                 field="modulus_ratio")
        if np.any(np.diff(r) > 0):
            i = int(np.flatnonzero(np.diff(r) > 0)[0])
            raise SoilInputError(f"G/G_max must not increase with strain (rises from {r[i]} to "
                                 f"{r[i + 1]} at strain {g[i + 1]})", layer=layer,
                                 field="modulus_ratio")
        if np.any(d < 0) or np.any(d >= 1):
            raise SoilInputError("damping ratios must lie in [0, 1)", layer=layer,
                                 field="damping")
        if np.any(np.diff(d) < 0):
            i = int(np.flatnonzero(np.diff(d) < 0)[0])
            raise SoilInputError(f"damping must not decrease with strain (falls from {d[i]} to "
                                 f"{d[i + 1]} at strain {g[i + 1]})", layer=layer,
                                 field="damping")

    def _interp(self, gamma: ArrayLike, values: tuple[float, ...]) -> np.ndarray:
        lg = np.log(np.maximum(_strain(gamma), 1e-300))
        return np.interp(lg, np.log(self.strain), values)

    def modulus_ratio(self, gamma: ArrayLike, mean_stress: float | None = None) -> np.ndarray:
        """G/G_max (–) interpolated at ``gamma`` (–)."""
        return self._interp(gamma, self.modulus_ratio_values)

    def damping(self, gamma: ArrayLike, mean_stress: float | None = None) -> np.ndarray:
        """ξ (–) interpolated at ``gamma`` (–)."""
        return self._interp(gamma, self.damping_values)

    def strain_at(self, ratio: float, mean_stress: float | None = None) -> float:
        """A strain γ (–) where G/G_max = ``ratio``: bisection in log γ over
        :data:`STRAIN_SEARCH_RANGE` (a table may be flat, so γ need not be unique)."""
        return bisect_strain(self, ratio, mean_stress)


StrainCurve = HyperbolicCurve | DarendeliCurve | TableCurve
CURVE_MODELS: dict[str, type] = {"hyperbolic": HyperbolicCurve, "darendeli": DarendeliCurve,
                                 "table": TableCurve}


def curve_from_spec(spec: StrainCurve | Mapping[str, Any] | None,
                    layer: int | None = None) -> StrainCurve | None:
    """A curve from a curve object or a spec ``{"model": "hyperbolic" | "darendeli" | "table",
    …fields}`` (scenario files, CLI); ``None`` keeps the layer linear. Errors name ``layer``."""
    if spec is None:
        return None
    if isinstance(spec, HyperbolicCurve | DarendeliCurve | TableCurve):
        spec.check(layer)
        return spec
    if not isinstance(spec, Mapping):
        raise SoilInputError(f"expected a curve or a mapping with a 'model' key, got "
                             f"{type(spec).__name__}", layer=layer, field="curve")
    spec = dict(spec)
    model = spec.pop("model", None)
    if model not in CURVE_MODELS:
        raise SoilInputError(f"unknown curve model {model!r}; use one of {sorted(CURVE_MODELS)}",
                             layer=layer, field="model")
    cls = CURVE_MODELS[model]
    allowed = ({"strain", "modulus_ratio", "damping"} if cls is TableCurve
               else {f.name for f in fields(cls)})
    unknown = sorted(set(spec) - allowed)
    if unknown:
        raise SoilInputError(f"unknown key(s) {unknown} for the {model} model; allowed "
                             f"{sorted(allowed)}", layer=layer, field=unknown[0])
    try:
        return cls(**spec)
    except SoilInputError as err:
        raise SoilInputError(err.reason, layer=layer, field=err.field) from None
    except TypeError as err:
        raise SoilInputError(str(err), layer=layer, field="model") from None


def mean_effective_stress(profile: SoilProfile, depth: ArrayLike, water_table: float,
                          K0: float = 0.5, surcharge: float = 0.0) -> np.ndarray:
    """σ'_m (Pa) at ``depth`` (m, ≥ 0) of ``profile``: σ'_v = ∫₀^z ρ g dz' + surcharge −
    γ_w·max(z − z_w, 0), σ'_m = σ'_v·(1 + 2·K0)/3 (K0 the at-rest earth-pressure coefficient).

    ``water_table`` z_w (m, ≥ 0); ``surcharge`` (Pa, ≥ 0) a uniform vertical load on the surface
    (e.g. an embankment's weight under its centre). The densities ρ are the layers' total
    densities (below the water table: saturated)."""
    z_w = _number(water_table, "water_table", None)
    if z_w < 0:
        raise SoilInputError(f"must be >= 0 m, got {z_w}", field="water_table")
    k0 = _number(K0, "K0", None)
    if k0 <= 0:
        raise SoilInputError(f"must be > 0, got {k0}", field="K0")
    q = _number(surcharge, "surcharge", None)
    if q < 0:
        raise SoilInputError(f"must be >= 0 Pa, got {q}", field="surcharge")
    z = np.asarray(depth, dtype=float)
    if np.any(z < 0):
        raise SoilInputError("depths must be >= 0 m", field="depth")
    tops = profile.depths
    total = np.full(z.shape, q)
    for i, lay in enumerate(profile.layers):
        bottom = tops[i + 1] if i + 1 < tops.size else np.inf
        total += lay.rho * GRAVITY * np.clip(z - tops[i], 0.0, bottom - tops[i])
    sigma_v = total - WATER_UNIT_WEIGHT * np.maximum(z - z_w, 0.0)
    return sigma_v * (1.0 + 2.0 * k0) / 3.0


__all__ = ["ATMOSPHERIC_PRESSURE", "CURVE_MODELS", "DARENDELI_PHI", "DarendeliCurve",
           "HyperbolicCurve", "StrainCurve", "TableCurve", "curve_from_spec",
           "masing_damping_hyperbolic", "mean_effective_stress"]
