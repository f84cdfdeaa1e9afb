"""Track–embankment models (seed Article I Fig. 2, Table 2; DESIGN §2.2) and their wavenumber form.

Three frozen (hashable) dataclasses, all SI:

- :class:`EulerBernoulliTrack` (Model 1): one Euler–Bernoulli beam for rail + embankment.
- :class:`Model2Track`: rail (EB beam) — sleeper springs — Timoshenko embankment beam —
  springs to the soil.
- :class:`Model3Track`: rail (EB beam) — sleeper springs — plane-stress continuum embankment
  whose thickness varies linearly from ``bottom_width`` (bottom) to ``top_width`` (top).

Every track has ``bottom_width`` (m, the width of the contact with the soil) and ``bell_sigma =
bottom_width/6`` (m; the seed's Gaussian bell holds 99.7 % of the load inside the width).

Wavenumber form (the moving solver's seam, docs/ARCHITECTURE.md): ``rail_receptance(kx, omega,
soil)`` is the rail's downward displacement per unit downward force in the wavenumber domain,
û_rail(k_x) = H(k_x, ω)·P̂(k_x), for fields ∝ exp(+i(ωt + k_x x)) (so d/dx → i k_x).

Conventions inside this module: z points **down** (as in the soil modules), x forward; a
downward displacement/force is positive. Hysteretic loss is K(1 + iα·sign ω), so that every
receptance satisfies H(−k_x, −ω) = conj H(k_x, ω).

Soil in ``rail_receptance``: a :class:`~rail_dyn.soil.winkler.WinklerFoundation` (stiffness k
N/m² per metre of track), a plain float (the same k), or an object with attributes ``zz``, ``xx``,
``xz`` (arrays on the kx points, soil displacement per unit force on the strip, m²/N, downward z).
The 2×2 soil flexibility acting on (F_z, F_x) is::

    [û_z]   [ zz   −xz ] [F̂_z]
    [û_x] = [ xz    xx ] [F̂_x]

with ``xz`` = û_x due to a unit F_z (the lead's `xz`: u_x at the positive separation due to F_z,
odd in x); u_z due to F_x is −xz by reciprocity (G_zx(x) = G_xz(−x) = −G_xz(x)). For a Winkler
bed Models 2 and 3 use k in both directions (a documented simplification: Winkler has no
longitudinal stiffness of its own, but the track must be held longitudinally).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from .fields import POSITIVE, field_info, track_field

THESIS_EA = 100e6 * 10.15
"""N: E·A of the thesis's Model 1 beam (DATA.md: E = 100e6 Pa, A = 10.15 m²)."""

__all__ = ["THESIS_EA", "TrackInputError", "EulerBernoulliTrack", "Model2Track", "Model3Track",
           "soil_stiffness_matrix", "soil_vertical_stiffness", "hysteretic_factor",
           "StiffnessTerms"]


class TrackInputError(ValueError):
    """Invalid track input; ``field`` names the offending field."""

    def __init__(self, message: str, *, field: str):
        super().__init__(f"track field '{field}': {message}")
        self.field = field
        self.reason = message


def _check_fields(obj: Any) -> None:
    """Coerce every field to its declared type and check it against the bounds of its
    :class:`~rail_dyn.track.fields.FieldInfo` (raises TrackInputError naming the field)."""
    for name, info in field_info(obj).items():
        try:
            value = info.coerce(getattr(obj, name))
        except ValueError as err:
            raise TrackInputError(str(err), field=name) from None
        object.__setattr__(obj, name, value)


def hysteretic_factor(alpha: float, omega: ArrayLike) -> np.ndarray:
    """1 + iα·sign(ω): the hysteretic (frequency-independent) loss factor on a stiffness."""
    return 1.0 + 1j * alpha * np.sign(np.asarray(omega, dtype=float))


@njit(cache=True, nogil=True, inline="always")
def _div(a: complex, b: complex) -> complex:
    """a/b, NaN for b = 0 (NumPy gives inf/NaN there, numba raises; callers map non-finite H
    to 0: a rigid soil)."""
    if b.real == 0.0 and b.imag == 0.0:
        return complex(np.nan, np.nan)
    return a / b


@njit(cache=True, nogil=True)
def _beam_strip_receptance(kx: np.ndarray, omega: np.ndarray, zz: np.ndarray, xx: np.ndarray,
                           xz: np.ndarray, EI: float, EA: float, mass: float, loss: float,
                           axial: bool, out: np.ndarray) -> None:
    """Model 1 on a strip flexibility, per point (m/N per metre): S₀₀ = EI(1 + iα sign ω)k_x⁴ −
    mω² + xx/det, S₁₁ = EA(1 + iα sign ω)k_x² − mω² + zz/det, S₀₁ = −S₁₀ = xz/det with det =
    zz·xx + xz² (:func:`soil_stiffness_matrix`), H = S₁₁/(S₀₀S₁₁ − S₀₁S₁₀); vertical only
    (``axial`` False): H = 1/(EI(1 + iα sign ω)k_x⁴ − mω² + 1/zz). A zero divisor gives NaN
    (NumPy: inf/NaN; the callers map non-finite H to 0)."""
    one = complex(1.0, 0.0)
    for i in range(kx.size):
        k2 = kx[i] * kx[i]
        w = omega[i]
        sgn = 1.0 if w > 0 else (-1.0 if w < 0 else 0.0)
        inertia = mass * w * w
        bend = EI * k2 * k2
        s00 = complex(bend - inertia, bend * loss * sgn)
        if not axial:
            out[i] = _div(one, s00 + _div(one, zz[i]))
            continue
        det = zz[i] * xx[i] + xz[i] * xz[i]
        s00 += _div(xx[i], det)
        stretch = EA * k2
        s11 = complex(stretch - inertia, stretch * loss * sgn) + _div(zz[i], det)
        c = _div(xz[i], det)
        out[i] = _div(s11, s00 * s11 + c * c)


@njit(cache=True, nogil=True)
def _beam_winkler_receptance(kx: np.ndarray, omega: np.ndarray, k_w: float, EI: float,
                             EA: float, mass: float, loss: float, axial: bool,
                             out: np.ndarray) -> None:
    """Model 1 on a Winkler bed k_w, per point (m/N per metre): S₀₀ = EI(1 + iα sign ω)k_x⁴ −
    mω² + k_w, S₁₁ = EA(1 + iα sign ω)k_x² − mω² + k_w, S₀₁ = S₁₀ = 0, H = S₁₁/(S₀₀S₁₁)
    (``axial``), else H = 1/S₀₀; a zero divisor gives NaN (the callers map it to 0)."""
    one = complex(1.0, 0.0)
    for i in range(kx.size):
        k2 = kx[i] * kx[i]
        w = omega[i]
        sgn = 1.0 if w > 0 else (-1.0 if w < 0 else 0.0)
        f = complex(1.0, loss * sgn)
        inertia = mass * (w * w)
        s00 = EI * f * (k2 * k2) - inertia + k_w
        if not axial:
            out[i] = _div(one, s00)
            continue
        s11 = EA * f * k2 - inertia + k_w
        out[i] = _div(s11, s00 * s11)


# ----------------------------------------------------------------------------- soil helpers
def _is_winkler(soil: object) -> bool:
    return not hasattr(soil, "zz")


def _winkler_k(soil: object) -> float:
    return float(getattr(soil, "k", soil))


def soil_vertical_stiffness(soil: object) -> np.ndarray | float:
    """K_soil = 1/zz (N/m² per metre of track) of a strip flexibility, or k of a Winkler bed."""
    if _is_winkler(soil):
        return _winkler_k(soil)
    return 1.0 / np.asarray(soil.zz)


def soil_stiffness_matrix(soil: object, shape: tuple[int, ...],
                          directions: int = 2) -> np.ndarray:
    """The soil dynamic stiffness on (u_z, u_x), shape ``shape + (n, n)``, N/m² per metre,
    n = ``directions``.

    ``directions=2``: strip flexibility: the inverse of [[zz, −xz], [xz, xx]] (module
    docstring); Winkler: k·I. ``directions=1`` (vertical only): [[1/zz]], or [[k]].
    """
    out = np.zeros(shape + (directions, directions), dtype=complex)
    if _is_winkler(soil):
        k = _winkler_k(soil)
        for i in range(directions):
            out[..., i, i] = k
        return out
    zz = np.broadcast_to(np.asarray(soil.zz, dtype=complex), shape)
    if directions == 1:
        out[..., 0, 0] = 1.0 / zz
        return out
    xx = np.broadcast_to(np.asarray(soil.xx, dtype=complex), shape)
    xz = np.broadcast_to(np.asarray(soil.xz, dtype=complex), shape)
    det = zz * xx + xz * xz
    out[..., 0, 0] = xx / det
    out[..., 0, 1] = xz / det
    out[..., 1, 0] = -xz / det
    out[..., 1, 1] = zz / det
    return out


def _bcast(kx: ArrayLike, omega: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    kx = np.asarray(kx, dtype=float)
    omega = np.asarray(omega, dtype=float)
    return np.broadcast_arrays(kx, omega)


class _SoilContact:
    """The coupling geometry every track shares (DESIGN §2.2)."""

    @property
    def bell_sigma(self) -> float:
        """Standard deviation of the seed's Gaussian load bell, bottom_width/6 (m)."""
        return self.bottom_width / 6.0


@dataclass(frozen=True)
class _RailOnSleepers(_SoilContact):
    """Models 2 and 3: a rail beam on discrete sleepers (fields shared by both, Table 2)."""

    rail_E: float = track_field(210e9, unit="Pa", label="rail E (Pa)", **POSITIVE,
                                softbounds=(1e9, 1e12), doc="Young's modulus of the rail.")
    rail_A: float = track_field(7.67e-3, unit="m²", label="rail A (m²)", **POSITIVE,
                                softbounds=(1e-4, 0.05), doc="Cross-section area of the rail.")
    rail_EI: float = track_field(6.38e6, unit="N·m²", label="rail EI (N·m²)", **POSITIVE,
                                 softbounds=(1e5, 1e8), doc="Bending stiffness of the rail.")
    rail_rho: float = track_field(7850.0, unit="kg/m³", label="rail ρ (kg/m³)", **POSITIVE,
                                  softbounds=(1e3, 2e4), doc="Density of the rail steel.")
    rail_loss: float = track_field(0.01, unit="–", label="rail loss factor (–)",
                                   loss_factor=True, softbounds=(0.0, 0.5),
                                   doc="Hysteretic loss factor of the rail.")
    sleeper_spacing: float = track_field(0.67, unit="m", label="sleeper spacing (m)", **POSITIVE,
                                         softbounds=(0.1, 5.0), doc="Distance between sleepers.")
    sleeper_kv: float = track_field(63.00e9, unit="N/m", label="sleeper kv (N/m)", **POSITIVE,
                                    softbounds=(1e4, 1e13),
                                    doc="Vertical stiffness of one sleeper support.")
    sleeper_kh: float = track_field(18.75e9, unit="N/m", label="sleeper kh (N/m)", **POSITIVE,
                                    softbounds=(1e4, 1e13),
                                    doc="Longitudinal stiffness of one sleeper support.")
    sleeper_loss: float = track_field(0.01, unit="–", label="sleeper loss factor (–)",
                                      loss_factor=True, softbounds=(0.0, 0.5),
                                      doc="Hysteretic loss factor of the sleeper supports.")

    soil_directions = 2
    """Models 2 and 3 are coupled to the soil vertically and longitudinally (the last two DOFs of
    ``dynamic_stiffness``)."""

    @property
    def rail_mass(self) -> float:
        """Rail mass per unit length, kg/m."""
        return self.rail_rho * self.rail_A

    def rail_receptance(self, kx: ArrayLike, omega: ArrayLike, soil: object) -> np.ndarray:
        """Rail downward displacement per unit downward rail force (wavenumber domain):
        (S⁻¹)₀₀ of :meth:`dynamic_stiffness`, each matrix built from the track's
        :class:`StiffnessTerms` and solved point by point in one compiled loop (equal to the
        NumPy stacks of :meth:`dynamic_stiffness` solved by LAPACK to round-off, tests/track).
        Why by hand: on a lightly damped Winkler bed a critical-speed sweep evaluates ~10⁶
        points, and building the (…, n, n) stacks with NumPy (einsum, fancy-index adds, a
        complex temporary per term) was 80 % of the sweep (Model 2: 13 of 16 s; Model 3:
        1.95 of 2.6 s on Ledsgaard)."""
        return _terms_of(self).receptance(kx, omega, soil)

    def stiffness_terms(self) -> StiffnessTerms:
        """:meth:`dynamic_stiffness` as a :class:`StiffnessTerms` (without the soil)."""
        raise NotImplementedError

    def _rail_terms(self, terms: StiffnessTerms) -> None:
        """The rail (DOFs 0 w, 1 u): EI f_r k⁴ − m ω² and EA f_r k² − m ω²."""
        rail = terms.group(self.rail_loss)
        terms.add(0, 0, rail, K4, self.rail_EI)
        terms.add(1, 1, rail, K2, self.rail_E * self.rail_A)
        terms.add(0, 0, INERTIA, W2, self.rail_mass)
        terms.add(1, 1, INERTIA, W2, self.rail_mass)


# ----------------------------------------------------------------------------- Model 1
@dataclass(frozen=True)
class EulerBernoulliTrack(_SoilContact):
    """Model 1: rail + embankment as one Euler–Bernoulli beam (Article I Table 2).

    Parameters
    ----------
    EI : bending stiffness, N·m² (default 80e6).
    mass : mass per unit length, kg/m (default 18 270 = 1800 kg/m³ × 10.15 m²).
    width : bottom width in contact with the soil, m (default 9).
    loss : hysteretic loss factor α of the beam, – (K̃ = K(1 + iα) − ω²M; default 0.01).
    EA : axial stiffness, N, or None. Default THESIS_EA = E·A = 100e6 Pa × 10.15 m² = 1.015e9 N
        (DATA.md Model 1): the thesis's Model 1 (Article II), which moves vertically *and*
        longitudinally, its axis coupled to the soil's longitudinal flexibility (xx, and xz
        between the directions) at every coupling point. ``EA=None``: vertical only (w, θ), the
        soil entering through zz alone. The longitudinal motion carries the same mass per length.
        On a soil with ν → 0.5 the coupling G_xz vanishes and EA changes nothing; on Article
        II's sand (ν = 0.4) and clay (ν = 0.3) it stiffens the track (tests/track/test_axial.py).
    """

    EI: float = track_field(80e6, unit="N·m²", label="EI (N·m²)", **POSITIVE,
                            softbounds=(1e5, 1e11),
                            doc="Bending stiffness of the track–embankment beam.")
    mass: float = track_field(18270.0, unit="kg/m", label="mass (kg/m)", **POSITIVE,
                              softbounds=(10.0, 1e5), doc="Mass per metre of track.")
    width: float = track_field(9.0, unit="m", label="bottom width (m)", **POSITIVE,
                               softbounds=(0.5, 30.0),
                               doc="Bottom width in contact with the soil (bell σ = width/6).")
    loss: float = track_field(0.01, unit="–", label="loss factor α (–)", loss_factor=True,
                              softbounds=(0.0, 0.5), doc="Hysteretic loss factor of the beam.")
    EA: float | None = track_field(THESIS_EA, unit="N", label="EA (N)", **POSITIVE, optional=True,
                                   softbounds=(1e6, 1e12),
                                   doc="Axial stiffness of the beam (None: vertical only).")

    def __post_init__(self) -> None:
        _check_fields(self)

    model = 1

    @property
    def bottom_width(self) -> float:
        """Width of the contact with the soil, m."""
        return self.width

    def critical_speed_winkler(self, k: float) -> float:
        """v_cr = (4kEI/m²)^{1/4} (m/s) of this beam on a Winkler bed k (N/m²) (DATA.md)."""
        return (4.0 * k * self.EI / self.mass**2) ** 0.25

    @property
    def soil_directions(self) -> int:
        """Directions in which the track is coupled to the soil: 2 (z, x) with EA, 1 (z) without.
        The soil DOFs are the last ``soil_directions`` of :meth:`dynamic_stiffness`."""
        return 1 if self.EA is None else 2

    def rail_receptance(self, kx: ArrayLike, omega: ArrayLike, soil: object) -> np.ndarray:
        """H(k_x, ω) = (S⁻¹)₀₀ of :meth:`dynamic_stiffness` (m/N per metre of track).

        Vertical only (EA None): H = 1 / (EI(1 + iα sign ω) k_x⁴ − m ω² + K_soil), K_soil = 1/zz
        (strip flexibility) or k (WinklerFoundation / float). With EA the 2×2 inverse, closed form
        H = S₁₁ / (S₀₀S₁₁ − S₀₁S₁₀). Downward displacement per unit downward force.
        """
        if soil is not None and not _is_winkler(soil):
            return self._strip_receptance(kx, omega, soil)
        if soil is not None:
            return self._winkler_receptance(kx, omega, _winkler_k(soil))
        S = self.dynamic_stiffness(kx, omega, soil)
        if S.shape[-1] == 1:
            return 1.0 / S[..., 0, 0]
        return S[..., 1, 1] / (S[..., 0, 0] * S[..., 1, 1] - S[..., 0, 1] * S[..., 1, 0])

    def _strip_receptance(self, kx: ArrayLike, omega: ArrayLike, soil: object) -> np.ndarray:
        """:meth:`rail_receptance` on a strip flexibility, the closed forms of the docstring
        evaluated point by point in one compiled loop (:func:`_beam_strip_receptance`; equal to
        the (..., n, n) stacks of :meth:`dynamic_stiffness` to round-off, tests/track). Why by
        hand: the moving solver calls this ~70 times per sweep on ~5000 points, and the NumPy
        form (about twenty passes over complex temporaries, each a GIL round trip) was half of
        a solve; the loop releases the GIL, so study threads run it in parallel."""
        kx, omega = _bcast(kx, omega)
        shape = kx.shape

        def flat(x: Any, dtype: type) -> np.ndarray:
            return np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=dtype), shape)
                                        ).ravel()

        zz = flat(soil.zz, complex)
        axial = self.soil_directions == 2
        xx = flat(soil.xx, complex) if axial else zz
        xz = flat(soil.xz, complex) if axial else zz
        out = np.empty(zz.size, dtype=complex)
        _beam_strip_receptance(flat(kx, float), flat(omega, float), zz, xx, xz,
                               float(self.EI), float(self.EA) if axial else 0.0,
                               float(self.mass), float(self.loss), axial, out)
        return out.reshape(shape)

    def _winkler_receptance(self, kx: ArrayLike, omega: ArrayLike, k_w: float) -> np.ndarray:
        """:meth:`rail_receptance` on a Winkler bed k_w (N/m²): the closed form of the
        docstring (S₀₁ = 0: H = S₁₁/(S₀₀S₁₁)) point by point in one compiled loop
        (:func:`_beam_winkler_receptance`; equal to the :meth:`dynamic_stiffness` stacks to
        round-off, tests/solvers/test_moving_batch.py). Why by hand: a Winkler bed's lightly
        damped resonance makes the moving solver's windows long (10⁵–10⁶ points per
        critical-speed sweep), where the 2×2 NumPy stacks were half of its time."""
        kx, omega = _bcast(kx, omega)
        shape = kx.shape
        axial = self.soil_directions == 2
        out = np.empty(kx.size, dtype=complex)
        _beam_winkler_receptance(np.ascontiguousarray(kx, dtype=float).ravel(),
                                 np.ascontiguousarray(omega, dtype=float).ravel(), float(k_w),
                                 float(self.EI), float(self.EA) if axial else 0.0,
                                 float(self.mass), float(self.loss), axial, out)
        return out.reshape(shape)

    def dynamic_stiffness(self, kx: ArrayLike, omega: ArrayLike,
                          soil: object | None = None) -> np.ndarray:
        """Wavenumber-domain dynamic stiffness, N/m² per metre of track: with EA on (w, u),
        shape (..., 2, 2), diag(EI k_x⁴, EA k_x²)(1 + iα sign ω) − m ω²; without EA on (w)
        alone, shape (..., 1, 1). ``soil`` (optional) adds its stiffness in the
        :attr:`soil_directions` (:func:`soil_stiffness_matrix`; a Winkler bed's k holds the axial
        motion too, uncoupled from the vertical)."""
        kx, omega = _bcast(kx, omega)
        f = hysteretic_factor(self.loss, omega)
        n = self.soil_directions
        S = np.zeros(kx.shape + (n, n), dtype=complex)
        S[..., 0, 0] = self.EI * f * kx**4 - self.mass * omega**2
        if n == 2:
            S[..., 1, 1] = self.EA * f * kx**2 - self.mass * omega**2
        if soil is not None:
            S += soil_stiffness_matrix(soil, kx.shape, n)
        return S


# ----------------------------------------------------------------------------- Model 2
@dataclass(frozen=True)
class Model2Track(_RailOnSleepers):
    """Model 2 (Article I Table 2): rail (EB) — sleepers — Timoshenko embankment — springs — soil.

    Rail: ``rail_E`` (Pa), ``rail_A`` (m²), ``rail_EI`` (N·m²), ``rail_rho`` (kg/m³), ``rail_loss``.
    Sleepers, one every ``sleeper_spacing`` (m): vertical ``sleeper_kv`` and horizontal
    ``sleeper_kh`` (N/m per sleeper), loss ``sleeper_loss``.
    Embankment (Timoshenko beam): ``emb_E`` (Pa), ``emb_A`` (m²), ``emb_EI`` (N·m²), ``emb_nu``,
    ``emb_ks`` (shear factor), ``emb_rho`` (kg/m³), ``emb_loss``.
    All springs connect the beam axes node to node (the seed's beam model): the longitudinal
    links couple the axial motions only, with no composite bending action.
    Ground springs (per ``spring_spacing`` m of track): ``spring_kv``, ``spring_kh`` (N/m),
    ``spring_loss``. ``width``: bottom width in contact with the soil (m).
    Defaults: DATA.md Table 2 (rail EI 6.38e6 N·m² with the printed sign typo corrected).
    """

    emb_E: float = track_field(100e6, unit="Pa", label="embankment E (Pa)", **POSITIVE,
                               softbounds=(1e6, 1e10), doc="Young's modulus of the embankment.")
    emb_A: float = track_field(10.15, unit="m²", label="embankment A (m²)", **POSITIVE,
                               softbounds=(0.1, 100.0), doc="Cross-section area of the embankment.")
    emb_EI: float = track_field(80e6, unit="N·m²", label="embankment EI (N·m²)", **POSITIVE,
                                softbounds=(1e5, 1e11), doc="Bending stiffness of the embankment.")
    emb_nu: float = track_field(0.3, unit="–", label="embankment ν (–)", bounds=(0.0, 0.5),
                                inclusive_bounds=(True, False), softbounds=(0.0, 0.499),
                                doc="Poisson's ratio of the embankment.")
    emb_ks: float = track_field(0.85, unit="–", label="shear factor k_s (–)", **POSITIVE,
                                softbounds=(0.1, 1.0), doc="Timoshenko shear correction factor.")
    emb_rho: float = track_field(1800.0, unit="kg/m³", label="embankment ρ (kg/m³)", **POSITIVE,
                                 softbounds=(100.0, 5000.0), doc="Density of the embankment.")
    emb_loss: float = track_field(0.01, unit="–", label="embankment loss factor (–)",
                                  loss_factor=True, softbounds=(0.0, 0.5),
                                  doc="Hysteretic loss factor of the embankment.")
    spring_spacing: float = track_field(0.67, unit="m", label="ground spring spacing (m)",
                                        **POSITIVE, softbounds=(0.1, 5.0),
                                        doc="Track length per ground spring.")
    spring_kv: float = track_field(0.38e9, unit="N/m", label="ground spring kv (N/m)", **POSITIVE,
                                   softbounds=(1e4, 1e13),
                                   doc="Vertical stiffness of one ground spring.")
    spring_kh: float = track_field(0.46e9, unit="N/m", label="ground spring kh (N/m)", **POSITIVE,
                                   softbounds=(1e4, 1e13),
                                   doc="Longitudinal stiffness of one ground spring.")
    spring_loss: float = track_field(0.01, unit="–", label="ground spring loss factor (–)",
                                     loss_factor=True, softbounds=(0.0, 0.5),
                                     doc="Hysteretic loss factor of the ground springs.")
    width: float = track_field(9.0, unit="m", label="bottom width (m)", **POSITIVE,
                               softbounds=(0.5, 30.0), doc="Bottom width in contact with the soil.")

    model = 2

    def __post_init__(self) -> None:
        _check_fields(self)

    @property
    def bottom_width(self) -> float:
        return self.width

    @property
    def emb_mass(self) -> float:
        """Embankment mass per unit length, kg/m."""
        return self.emb_rho * self.emb_A

    @property
    def emb_G(self) -> float:
        """Embankment shear modulus E/(2(1+ν)), Pa."""
        return self.emb_E / (2.0 * (1.0 + self.emb_nu))

    @property
    def emb_rotary_inertia(self) -> float:
        """ρI of the embankment (kg·m), I = EI/E."""
        return self.emb_rho * self.emb_EI / self.emb_E

    def dynamic_stiffness(self, kx: ArrayLike, omega: ArrayLike,
                          soil: object | None = None) -> np.ndarray:
        """Wavenumber-domain dynamic stiffness, shape (..., 7, 7), DOFs
        (w_rail, u_rail, w_emb, ψ_emb, u_emb, w_soil, u_soil), per metre of track.

        Sleepers and ground springs are smeared (k/spacing, N/m²). Timoshenko embankment: strains
        (ψ', w' − ψ, u₀') with D = [[0, ik, 0], [ik, −1, 0], [0, 0, ik]] on (w, ψ, u₀),
        K = Dᴴ diag(EI, k_s G A, EA) D. Springs act between the beam axes.
        ``soil`` (optional) adds its 2×2 stiffness on (w_soil, u_soil).
        """
        kx, omega = _bcast(kx, omega)
        shp = kx.shape
        S = np.zeros(shp + (7, 7), dtype=complex)
        w2 = omega**2
        ik = 1j * kx
        # rail: EB bending on w, bar on u
        fr = hysteretic_factor(self.rail_loss, omega)
        S[..., 0, 0] += self.rail_EI * fr * kx**4 - self.rail_mass * w2
        S[..., 1, 1] += self.rail_E * self.rail_A * fr * kx**2 - self.rail_mass * w2
        # embankment Timoshenko (w, psi, u0) = DOFs 2, 3, 4
        fe = hysteretic_factor(self.emb_loss, omega)
        D = np.zeros(shp + (3, 3), dtype=complex)
        D[..., 0, 1] = ik
        D[..., 1, 0] = ik
        D[..., 1, 1] = -1.0
        D[..., 2, 2] = ik
        C = np.array([self.emb_EI, self.emb_ks * self.emb_G * self.emb_A, self.emb_E * self.emb_A])
        Ke = np.einsum("...ji,j,...jk->...ik", D.conj(), C, D) * fe[..., None, None]
        Me = np.diag([self.emb_mass, self.emb_rotary_inertia, self.emb_mass])
        S[..., 2:5, 2:5] += Ke - w2[..., None, None] * Me
        # sleepers: vertical w_rail − w_emb, horizontal u_rail − u_emb
        fs = hysteretic_factor(self.sleeper_loss, omega)
        _add_spring(S, (0, 2), (1.0, -1.0), self.sleeper_kv / self.sleeper_spacing * fs)
        _add_spring(S, (1, 4), (1.0, -1.0), self.sleeper_kh / self.sleeper_spacing * fs)
        # ground springs: w_emb − w_soil, u_emb − u_soil
        fg = hysteretic_factor(self.spring_loss, omega)
        _add_spring(S, (2, 5), (1.0, -1.0), self.spring_kv / self.spring_spacing * fg)
        _add_spring(S, (4, 6), (1.0, -1.0), self.spring_kh / self.spring_spacing * fg)
        if soil is not None:
            S[..., 5:7, 5:7] += soil_stiffness_matrix(soil, shp)
        return S

    def stiffness_terms(self) -> StiffnessTerms:
        """:meth:`dynamic_stiffness` term by term (DOFs w_rail, u_rail, w_emb, ψ_emb, u_emb,
        w_soil, u_soil): the Timoshenko block [[k_sGA k², i k k_sGA, 0], [−i k k_sGA,
        EI k² + k_sGA, 0], [0, 0, EA k²]] f_e − ω² diag(m, ρI, m) on (2, 3, 4), the sleepers
        (0–2, 1–4) and the ground springs (2–5, 4–6)."""
        terms = StiffnessTerms(7)
        self._rail_terms(terms)
        emb = terms.group(self.emb_loss)
        GA = self.emb_ks * self.emb_G * self.emb_A
        terms.add(2, 2, emb, K2, GA)
        terms.add(2, 3, emb, IK, GA)
        terms.add(3, 2, emb, IK, -GA)
        terms.add(3, 3, emb, K2, self.emb_EI)
        terms.add(3, 3, emb, ONE, GA)
        terms.add(4, 4, emb, K2, self.emb_E * self.emb_A)
        for dof, mass in ((2, self.emb_mass), (3, self.emb_rotary_inertia), (4, self.emb_mass)):
            terms.add(dof, dof, INERTIA, W2, mass)
        sleepers = terms.group(self.sleeper_loss)
        terms.add_spring(0, 2, sleepers, self.sleeper_kv / self.sleeper_spacing)
        terms.add_spring(1, 4, sleepers, self.sleeper_kh / self.sleeper_spacing)
        springs = terms.group(self.spring_loss)
        terms.add_spring(2, 5, springs, self.spring_kv / self.spring_spacing)
        terms.add_spring(4, 6, springs, self.spring_kh / self.spring_spacing)
        return terms


# ----------------------------------------------------------------------------- Model 3
@dataclass(frozen=True)
class Model3Track(_RailOnSleepers):
    """Model 3 (Article I Table 2): rail (EB) — sleepers — plane-stress continuum embankment.

    Rail and sleepers as :class:`Model2Track` (same field names and defaults). Embankment:
    ``emb_E`` (Pa), ``emb_nu``, ``emb_rho`` (kg/m³), ``emb_loss``, ``height`` (m), ``top_width``
    and ``bottom_width`` (m; the plane-stress thickness varies linearly between them).
    ``n_layers``: number of element rows over the height (discretisation; default 4).
    The bottom nodes couple directly to the soil (vertical and longitudinal).
    """

    emb_E: float = track_field(100e6, unit="Pa", label="embankment E (Pa)", **POSITIVE,
                               softbounds=(1e6, 1e10), doc="Young's modulus of the embankment.")
    emb_nu: float = track_field(0.3, unit="–", label="embankment ν (–)", bounds=(0.0, 0.5),
                                inclusive_bounds=(True, False), softbounds=(0.0, 0.499),
                                doc="Poisson's ratio of the embankment.")
    emb_rho: float = track_field(1800.0, unit="kg/m³", label="embankment ρ (kg/m³)", **POSITIVE,
                                 softbounds=(100.0, 5000.0), doc="Density of the embankment.")
    emb_loss: float = track_field(0.01, unit="–", label="embankment loss factor (–)",
                                  loss_factor=True, softbounds=(0.0, 0.5),
                                  doc="Hysteretic loss factor of the embankment.")
    height: float = track_field(1.4, unit="m", label="height (m)", **POSITIVE,
                                softbounds=(0.1, 10.0), doc="Height of the embankment.")
    top_width: float = track_field(5.5, unit="m", label="top width (m)", **POSITIVE,
                                   softbounds=(0.5, 30.0), doc="Width of the embankment top.")
    bottom_width: float = track_field(9.0, unit="m", label="bottom width (m)", **POSITIVE,
                                      softbounds=(0.5, 30.0),
                                      doc="Bottom width in contact with the soil.")
    n_layers: int = track_field(4, unit="–", label="element rows (–)", bounds=(1, 200),
                                integer=True, softbounds=(1, 20),
                                doc="Element rows over the embankment height (discretisation; "
                                    "≤ 200: beyond, the rows are thinner than 1 cm).")

    model = 3

    def __post_init__(self) -> None:
        _check_fields(self)
        if self.bottom_width < self.top_width:
            raise TrackInputError(f"bottom width {self.bottom_width} m must be >= the top width "
                                  f"{self.top_width} m", field="bottom_width")

    @property
    def emb_area(self) -> float:
        """Cross-section area of the trapezoidal embankment, m²."""
        return 0.5 * (self.top_width + self.bottom_width) * self.height

    def node_depths(self) -> np.ndarray:
        """Depths of the embankment node rows below its top, m (0 … height), shape (n_layers+1,)."""
        return np.linspace(0.0, self.height, self.n_layers + 1)

    def thickness(self, depth: ArrayLike) -> np.ndarray:
        """Plane-stress thickness t(z) at depth z below the top (m): linear top → bottom width."""
        frac = np.asarray(depth) / self.height
        return self.top_width + (self.bottom_width - self.top_width) * frac

    def dynamic_stiffness(self, kx: ArrayLike, omega: ArrayLike,
                          soil: object | None = None) -> np.ndarray:
        """Wavenumber-domain dynamic stiffness, shape (..., n, n), n = 2 + 2(n_layers+1).

        DOFs: (w_rail, u_rail, then (w_j, u_j) for each node row j from top to bottom).
        The cross-section is discretised in depth by 2-node elements with fields ∝ exp(i k_x x)
        (:func:`rail_dyn.track.elements.plane_stress_layer_kx`); rail on top through smeared
        sleepers; ``soil`` (optional) adds its 2×2 stiffness at the bottom row.
        """
        from .elements import plane_stress_layer_kx

        kx, omega = _bcast(kx, omega)
        shp = kx.shape
        nr = self.n_layers + 1
        n = 2 + 2 * nr
        S = np.zeros(shp + (n, n), dtype=complex)
        w2 = omega**2
        fr = hysteretic_factor(self.rail_loss, omega)
        S[..., 0, 0] += self.rail_EI * fr * kx**4 - self.rail_mass * w2
        S[..., 1, 1] += self.rail_E * self.rail_A * fr * kx**2 - self.rail_mass * w2
        fe = hysteretic_factor(self.emb_loss, omega)[..., None, None]
        z = self.node_depths()
        t = self.thickness(z)
        for j in range(self.n_layers):
            Kl, Ml = plane_stress_layer_kx(kx, z[j + 1] - z[j], t[j], t[j + 1], self.emb_E,
                                           self.emb_nu, self.emb_rho)
            sl = slice(2 + 2 * j, 6 + 2 * j)
            S[..., sl, sl] += Kl * fe - w2[..., None, None] * Ml
        fs = hysteretic_factor(self.sleeper_loss, omega)
        _add_spring(S, (0, 2), (1.0, -1.0), self.sleeper_kv / self.sleeper_spacing * fs)
        _add_spring(S, (1, 3), (1.0, -1.0), self.sleeper_kh / self.sleeper_spacing * fs)
        if soil is not None:
            S[..., n - 2:, n - 2:] += soil_stiffness_matrix(soil, shp)
        return S

    def stiffness_terms(self) -> StiffnessTerms:
        """:meth:`dynamic_stiffness` term by term: the rail, each depth element's A₀ + i k A₁ +
        k² A₂ (f_e) and −ω² M (:func:`~rail_dyn.track.elements.plane_stress_layer_coefficients`)
        and the sleepers (0–2, 1–3)."""
        from .elements import plane_stress_layer_coefficients

        nr = self.n_layers + 1
        terms = StiffnessTerms(2 + 2 * nr)
        self._rail_terms(terms)
        emb = terms.group(self.emb_loss)
        z = self.node_depths()
        t = self.thickness(z)
        for j in range(self.n_layers):
            A0, A1, A2, M = plane_stress_layer_coefficients(z[j + 1] - z[j], t[j], t[j + 1],
                                                            self.emb_E, self.emb_nu,
                                                            self.emb_rho)
            at = 2 + 2 * j
            terms.add_block(at, A0, emb, ONE)
            terms.add_block(at, A1, emb, IK)
            terms.add_block(at, A2, emb, K2)
            terms.add_block(at, M, INERTIA, W2)
        sleepers = terms.group(self.sleeper_loss)
        terms.add_spring(0, 2, sleepers, self.sleeper_kv / self.sleeper_spacing)
        terms.add_spring(1, 3, sleepers, self.sleeper_kh / self.sleeper_spacing)
        return terms


# ----------------------------------------------------------------------------- helpers
def _add_spring(S: np.ndarray, dofs: tuple[int, ...], coef: tuple[float, ...],
                k: ArrayLike) -> None:
    """Add k·aᵀa for the relative displacement Δ = Σ coef_i q_{dofs_i} (k may be an array)."""
    a = np.asarray(coef, dtype=float)
    kk = np.asarray(k)[..., None, None] * np.outer(a, a)
    idx = np.asarray(dofs)
    S[..., idx[:, None], idx[None, :]] += kk


ONE, IK, K2, K4, W2 = range(5)
"""Powers of a :class:`StiffnessTerms` term: 1, i k_x, k_x², k_x⁴, −ω²."""
INERTIA = 0
"""The group of the inertia terms (no loss)."""


class StiffnessTerms:
    """A track's dynamic stiffness S(k_x, ω) on ``n`` DOFs as a sum of sparse real terms,
    S[i, j] = Σ c · f_g(ω) · p(k_x, ω), with p one of 1, i k_x, k_x², k_x⁴, −ω² and
    f_g = 1 + iα_g sign ω the hysteretic factor of the term's group g (group 0: inertia, no
    loss); the soil's 2×2 stiffness acts on the last two DOFs.

    Models 2 and 3 describe themselves with it, and :meth:`receptance` builds and solves
    every point's matrix in one compiled loop (:func:`_terms_receptance`) instead of NumPy
    stacks; :meth:`~Model2Track.dynamic_stiffness` stays the independent NumPy route the
    tests compare with."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.losses: list[float] = [0.0]
        self._terms: list[tuple[int, int, int, int, float]] = []
        self._packed: tuple[np.ndarray, ...] | None = None

    def group(self, loss: float) -> int:
        """A new group with loss factor ``loss``; returns its index."""
        self.losses.append(float(loss))
        self._packed = None
        return len(self.losses) - 1

    def add(self, i: int, j: int, group: int, power: int, coef: float) -> None:
        """S[i, j] += coef · f_group · p_power."""
        self._terms.append((i, j, group, power, float(coef)))
        self._packed = None

    def add_block(self, at: int, block: np.ndarray, group: int, power: int) -> None:
        """S[at:at+m, at:at+m] += block · f_group · p_power (its nonzero entries)."""
        for (i, j), coef in np.ndenumerate(block):
            if coef != 0.0:
                self.add(at + i, at + j, group, power, coef)

    def add_spring(self, i: int, j: int, group: int, k: float) -> None:
        """A spring k (N/m²) on the relative displacement q_i − q_j."""
        for a, b, sign in ((i, i, 1.0), (j, j, 1.0), (i, j, -1.0), (j, i, -1.0)):
            self.add(a, b, group, ONE, sign * k)

    def receptance(self, kx: ArrayLike, omega: ArrayLike, soil: object) -> np.ndarray:
        """(S⁻¹)₀₀ at every (k_x, ω) with the soil's stiffness (:func:`soil_stiffness_matrix`,
        a Winkler bed or a strip flexibility; None: no soil). Raises
        ``np.linalg.LinAlgError`` for an exactly singular matrix, as NumPy does."""
        kx, omega = _bcast(kx, omega)
        shape = kx.shape
        n = kx.size
        if soil is None or _is_winkler(soil):  # one 2×2 for every point
            ground = np.zeros((1, 2, 2), dtype=complex)
            if soil is not None:
                ground[0, 0, 0] = ground[0, 1, 1] = _winkler_k(soil)
        else:
            ground = np.ascontiguousarray(soil_stiffness_matrix(soil, shape)).reshape(n, 2, 2)
        if self._packed is None:  # the kernel's arrays, once per set of terms
            self._packed = (np.array([t[:2] for t in self._terms], dtype=np.int64),
                            np.array([5 * t[2] + t[3] for t in self._terms], dtype=np.int64),
                            np.array([t[4] for t in self._terms], dtype=float),
                            np.array(self.losses, dtype=float))
        ij, factor, coef, losses = self._packed
        out = np.empty(n, dtype=complex)
        if not _terms_receptance(np.ascontiguousarray(kx, dtype=float).ravel(),
                                 np.ascontiguousarray(omega, dtype=float).ravel(), self.n, ij,
                                 factor, coef, losses, ground, out):
            raise np.linalg.LinAlgError("Singular matrix")
        return out.reshape(shape)


@functools.lru_cache(maxsize=32)
def _terms_of(track: _RailOnSleepers) -> StiffnessTerms:
    """The stiffness terms of a (frozen, hashable) track, built once: Model 3's element
    matrices cost ~0.6 ms per build, and a sweep asks ~1,100 times."""
    return track.stiffness_terms()


@njit(cache=True, nogil=True)
def _terms_receptance(kx: np.ndarray, omega: np.ndarray, n: int, ij: np.ndarray,
                      factor: np.ndarray, coef: np.ndarray, losses: np.ndarray,
                      ground: np.ndarray, out: np.ndarray) -> bool:
    """out[p] = (S⁻¹)₀₀ of :class:`StiffnessTerms`' matrix at (kx[p], omega[p]): ``ij`` (T, 2)
    the entries, ``factor`` (T,) group · 5 + power, ``coef`` (T,), ``losses`` (G,),
    ``ground`` (P or 1, 2, 2) the soil on the last two DOFs. False if a matrix is singular.
    Each point first tabulates the G × 5 products f_g · p (so a term is one real × complex
    product), then the terms in order."""
    A = np.empty((n, n), dtype=np.complex128)
    b = np.empty(n, dtype=np.complex128)
    last = np.empty(n, dtype=np.int64)
    n_groups = losses.size
    table = np.empty(5 * n_groups, dtype=np.complex128)
    per_point = ground.shape[0] > 1
    for p in range(kx.size):
        k = kx[p]
        w = omega[p]
        sgn = 1.0 if w > 0 else (-1.0 if w < 0 else 0.0)
        k2 = k * k
        for g in range(n_groups):
            f = complex(1.0, losses[g] * sgn)
            table[5 * g] = f
            table[5 * g + 1] = f * complex(0.0, k)
            table[5 * g + 2] = f * k2
            table[5 * g + 3] = f * (k2 * k2)
            table[5 * g + 4] = f * (-w * w)
        A[:, :] = 0.0
        for t in range(coef.size):
            A[ij[t, 0], ij[t, 1]] += coef[t] * table[factor[t]]
        q = p if per_point else 0
        for i in range(2):
            for j in range(2):
                A[n - 2 + i, n - 2 + j] += ground[q, i, j]
        if not _solve_e0(A, b, last):
            return False
        out[p] = b[0]
    return True


@njit(cache=True, nogil=True, inline="always")
def _solve_e0(A: np.ndarray, b: np.ndarray, last: np.ndarray) -> bool:
    """Solve A x = e₀ in place (x in ``b``, A overwritten) by Gaussian elimination with
    partial pivoting on |Re| + |Im|, as LAPACK's izamax; False if a pivot is exactly zero.

    ``last`` (n,) int work space: each row's last nonzero column, so that a row update and
    the back substitution stop there. The tracks' matrices are banded (half-bandwidth 3 for
    Models 2 and 3), and this makes the elimination ~n·b² instead of n³/3 operations; the
    skipped products are exact zeros, so the result is that of the dense loop (a NaN entry
    is nonzero: it is never skipped)."""
    n = A.shape[0]
    for r in range(n):
        last[r] = 0
        for c in range(n - 1, -1, -1):
            if A[r, c] != 0 or A[r, c] != A[r, c]:
                last[r] = c
                break
    b[:] = 0.0
    b[0] = 1.0
    for col in range(n):
        piv = col
        best = abs(A[col, col].real) + abs(A[col, col].imag)
        for r in range(col + 1, n):
            mag = abs(A[r, col].real) + abs(A[r, col].imag)
            if mag > best:
                piv, best = r, mag
        if best == 0.0:
            return False
        if piv != col:
            for c in range(col, max(last[col], last[piv]) + 1):
                A[col, c], A[piv, c] = A[piv, c], A[col, c]
            b[col], b[piv] = b[piv], b[col]
            last[col], last[piv] = last[piv], last[col]
        inv = 1.0 / A[col, col]
        end = last[col] + 1
        for r in range(col + 1, n):
            f = A[r, col] * inv
            if f != 0:
                for c in range(col + 1, end):
                    A[r, c] -= f * A[col, c]
                b[r] -= f * b[col]
                if last[r] < last[col]:
                    last[r] = last[col]
    # back substitution (x overwrites b)
    for r in range(n - 1, -1, -1):
        acc = b[r]
        for c in range(r + 1, last[r] + 1):
            acc -= A[r, c] * b[c]
        b[r] = acc / A[r, r]
    return True
