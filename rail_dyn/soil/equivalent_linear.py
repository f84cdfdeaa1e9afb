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
   is the substitution step of SHAKE, Anderson-accelerated in ln G over the last four iterations
   (:meth:`EquivalentLinear._step`; the sublayers are coupled through the one surface wave they
   all soften, and plain substitution creeps when the strains feed back strongly near the
   critical speed, stopping with its 1 % step several per cent away from the fixed point), with
   a restart by a per-sublayer secant step whenever the residual grows. The stopping test is
   the *estimated distance* to the fixed point (the step, or the per-sublayer secant
   extrapolation if larger; after a single iteration, which measures no slope, 5× the step:
   :data:`SECANT_SLOPE_MAX`), so that the accepted moduli are within ``tolerance`` of the
   strain-compatible ones. The result is one more linear solution on the last (fixed-point)
   moduli. An attempt that another start follows (a warm start, a probe of step 5) stops
   early when it creeps — its change of G shrinking by less than 5 % per iteration, too slowly
   to reach the tolerance in the iterations left (:func:`_creeping`; near the fold of the
   states, where the iteration passes the ghost of a vanished state) — as one not converged.
5. Two strain-compatible states can exist at one speed (Ledsgaard, X2000: between about 84.8
   and 88 km/h, a stiff state of ≈ 22 mm and the softened soil's own critical speed, ≈ 103 mm
   peak-to-peak). Near a jump between speeds a warm-started solve is iterated again from the
   small-strain moduli and from either neighbour's state (the neighbours first, then the
   small-strain moduli, continued from a neighbour's probe of them when there is one; until the
   first different state); a different state found is kept in
   :attr:`EquivalentLinearSolution.alternatives` and the speed flagged ``ambiguous``
   (:meth:`EquivalentLinear._check_branch`); which one a sweep reports depends on its order.

Sweeps: every speed iterates on its own, starting from the moduli the same model converged to for
the nearest speed already solved with the same soil, track, train and coupling (a memo inside the
:class:`EquivalentLinear` object). The finite solver takes its moduli from this moving iteration
at the same speed (the steady-state strains), then runs once on that profile.

Cost: each iteration is a new soil used at one speed only, so the soil is evaluated on that
speed's ray alone (:class:`RayReceptance`: the moving table's ω rows k_x = ω/v and slowness
steps, without the site-wide table for all speeds), at the coarse steps inside the iteration
(``iteration_table``) and the caller's ``soil_table`` (default "full") for the final solution;
the ray's rows only where the moving grid needs them (below k_x ≈ Δk/omega_rel the grid's own
wavenumbers, none below its first: 40–50 % of the points of all log rows, the same result to
1e-8); the strain integrals on every fourth log row (:data:`STRAIN_ROW_STRIDE`), carried to
the grid by a cubic spline (:data:`STRAIN_INTERPOLATION`: within 0.3 % of every row in the
strain amplitude on Ledsgaard at 70–200 km/h, where every third row linearly, until session
10, was within 1 %), computed in two threads beside the moving solve
(:data:`PARALLEL_STRAINS`, :data:`STRAIN_THREADS`) by the blocked depth kernel of
:mod:`rail_dyn.soil.depth_block` (:data:`BLOCKED_DEPTH_FIELDS`, since session 12: ×4.5 per point
against the point function of ``soil_displacement``), the strain profiles two per inverse FFT
(:data:`PAIRED_TRANSFORMS`). Measured per
iteration (Ledsgaard, 185 km/h, coarse steps, session 9): the ray ≈ 25 %, the strain strips
≈ 35 %, the strain amplitudes ≈ 20 % (convex hulls; ≈ 3× less with the branch-and-bound over
directions of session 10), the moving solve and the rest ≈ 20 %; the final "full" solve costs
about one iteration (benchmarks/bench_equivalent_linear.py prints the split). Session 12, the
50-speed sweep at load 3.5–5: ×0.57–0.66 CPU-s and ×0.62–0.76 wall against session 11's code
run alternately from a second worktree; ×0.67–0.75 CPU-s against this code with the blocked
strips, the paired transforms and the creep stop switched off in the same process
(``--reference``); 218 iterations instead of 236, the peak-to-peak within 1e-9, the same
speeds flagged with two states.

Contact force and strains at depth
----------------------------------
For Model 1 (the beam lies on the soil) the contact forces per unit length follow from the rail
deflection ŵ by the moving solver's coupling (:func:`contact_forces`): vertical only (EA None)
q̂_z = ŵ/F_zz, F_zz the strip flexibility; with the thesis's axial DOF (EA set, the preset's
default) the beam also moves along x, coupled through the soil's F_xx and F_xz, and both a
vertical q̂_z and a longitudinal q̂_x act on the soil. The strains are those of the **vertical**
contact force, ŝ = S·q̂_z = (S/F_zz)·ŵ_z with ŵ_z = F_zz·q̂_z (:func:`vertical_contact_deflection`;
ŵ_z = ŵ without EA): :func:`rail_dyn.soil.kernel.soil_displacement` gives the field of a
vertical surface traction only, so **the longitudinal contact force's own strains are
neglected**. It is not negligible: on Ledsgaard (X2000, Model 1 with THESIS_EA) max|q_x|/max|q_z|
along the train is 0.05 at 70 km/h, 0.33 at 185 and 0.34 at 200 km/h on the linear soil, and
0.09 / 0.18 / 0.17 on the converged strain-compatible soil (whose critical speed is far lower;
``--check`` of benchmarks/bench_equivalent_linear.py). On the linear soil taking q̂_z instead
of ŵ/F_zz (which would ignore the F_xz·q̂_x part of the surface deflection) changes the peak
strains by 1.4 % at 70 and 16 % at 185–200 km/h. The strain-compatible figures with EA differ
from the vertical-only ones by ≤ 0.4 % in peak-to-peak (:data:`LEDSGAARD_CURVES`). The strain
components at depth z on y = 0 are strip integrals of the kernels of
:func:`rail_dyn.soil.kernel.soil_displacement` (per unit vertical traction, downward z, wave
vector (k_x, k_y), k = |k|, W the coupling weight):

    ε_zz = ∫ ezz·W,  ε_xx = ∫ ehh·(k_x²/k²)·W,  ε_yy = ∫ ehh·(k_y²/k²)·W,
    γ_xz = 2ε_xz = ∫ i·(k_x/k)·grz·W,       ∫ ≡ (1/2π)∫dk_y;   ε_xy = ε_yz = 0 on y = 0,

evaluated with the product-integration weights of :mod:`rail_dyn.soil.green` on the slowness
grid (exact for integrands linear between samples, including the 1/√(s² − σ²) singularity),
on log-spaced rows k_x (``ROW_STEP``, or the ray's rows) and interpolated to the moving grid as
ratios S/F_zz —
the surface-wave poles of S and F cancel in the ratio, which is smooth — so that
ŝ(k_x) = ŵ(k_x)·(S/F)(k_x), and one inverse FFT per component gives the strains along x′.
"""

from __future__ import annotations

import math
import threading
import warnings as _warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from numba import njit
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
ANDERSON_MEMORY = 4
"""Iterations remembered by the Anderson-accelerated step (:meth:`EquivalentLinear._step`)."""
JUMP_LOG = 0.3
"""|Δ ln G| (≈ 35 %) between a warm start and its result, or between two neighbouring speeds,
above which a speed is checked for a second strain-compatible state
(:meth:`EquivalentLinear._check_branch`)."""
PROBE_UNTIL_FOUND = True
"""The probes of :meth:`EquivalentLinear._check_branch` stop at the first state found that
differs from the warm-started one (two states show the ambiguity; False: every probe runs, as
until session 10)."""
PROBE_CONTINUATION = True
"""The probe from the small-strain moduli starts from the state that probe reached at a
neighbouring speed, when there is one (:meth:`EquivalentLinear._probe`; False: always from the
small-strain moduli, as until session 10)."""
BRANCH_LOG = 0.1
"""|Δ ln G| (≈ 10 %, ten times the tolerance) above which two converged states are different
strain-compatible states."""
SECANT_SLOPE_MAX = 0.8
"""Largest slope of the map G → G(strains) per sublayer that the secant step and the stopping
test assume (a step Δ is ≤ Δ/(1 − 0.8) = 5Δ from the fixed point): after the first iteration,
which measures no slope, the estimated distance is 5× the step."""
MAX_STEP_FACTOR = 3.0
"""Largest factor by which one iteration step may change a modulus."""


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

    def _coordinates(self) -> np.ndarray:
        """(a, b, c) = (½(ε_xx − ε_zz), ½γ_xz, ε_yy − ½(ε_xx + ε_zz)), shape (3, n_z, n_x): the
        in-plane principal strains are m ± r with r = √(a² + b²), the third is m + c, so
        ε_1 − ε_3 = r + max(r, |c|) and γ_oct = ⅔√(6r² + 2c²) (no sorting needed)."""
        return np.stack([0.5 * (self.exx - self.ezz), 0.5 * self.gxz,
                         self.eyy - 0.5 * (self.exx + self.ezz)])

    def shear_strain(self, measure: str = "max_shear") -> np.ndarray:
        """γ (n_z, n_x): maximum shear ε_1 − ε_3 or octahedral ⅔√Σ(ε_i − ε_j)²."""
        a, b, c = self._coordinates()
        r = np.hypot(a, b)
        if measure == "max_shear":
            return r + np.maximum(r, np.abs(c))
        if measure == "octahedral":
            return (2.0 / 3.0) * np.sqrt(6.0 * r * r + 2.0 * c * c)
        raise SoilInputError(f"unknown strain measure {measure!r}; use one of "
                             f"{STRAIN_MEASURES}", field="strain_measure")

    def peak_shear_strain(self, measure: str = "max_shear",
                          amplitude: str = "peak") -> np.ndarray:
        """Shear-strain amplitude per depth (n_z,), –.

        ``amplitude="peak"``: max over x′ of :meth:`shear_strain` (the strain reached from the
        unstrained state ahead of the train). ``"half_range"``: half the largest shear strain of
        a strain *difference*, ½·max over x′₁, x′₂ of γ(ε(x′₁) − ε(x′₂)) — the single amplitude
        of cyclic tests (half the double amplitude), which for a one-sided quasi-static pulse is
        half the peak and for a wave of ± A is A.

        The half range is computed without the pairs: γ is a seminorm of the strain, the
        largest of a family of linear functionals of (a, b, c) (:meth:`_coordinates`) —
        maximum shear: 2(a cos θ + b sin θ) and a cos θ + b sin θ + c; octahedral: ⅔√6 times
        the unit vectors u of (a, b, c/√3) — so max over pairs of γ(ε₁ − ε₂) is the largest
        width (max − min over x′) of these functionals. Maximum shear
        (:func:`_max_shear_half_range`): a branch-and-bound over θ, every sublayer's width
        certified to relative error ≤ :data:`HALF_RANGE_RTOL` (a lower bound). Octahedral: the
        vertices of the convex hull of the (a, b, c) samples against
        :data:`HALF_RANGE_DIRECTIONS`·8 unit vectors (relative error ≈ 2e-3)."""
        if amplitude == "peak":
            return self.shear_strain(measure).max(axis=1)
        if amplitude != "half_range":
            raise SoilInputError(f"unknown strain amplitude {amplitude!r}; use one of "
                                 f"{AMPLITUDES}", field="strain_amplitude")
        if measure not in STRAIN_MEASURES:
            raise SoilInputError(f"unknown strain measure {measure!r}; use one of "
                                 f"{STRAIN_MEASURES}", field="strain_measure")
        q = self._coordinates()                                   # (3, n_z, n_x)
        if measure == "max_shear":
            return _max_shear_half_ranges(np.ascontiguousarray(q, dtype=float),
                                          HALF_RANGE_RTOL, HALF_RANGE_START)
        from scipy.spatial import ConvexHull, QhullError

        A = _half_range_functionals(measure)                      # (3, n_f)
        out = np.empty(self.depth.size)
        for i in range(self.depth.size):
            pts = q[:, i].T                                       # (n_x, 3)
            # ahead of and far behind the train the strain is < 1e-4 of its largest: those
            # points change the widths by less than that, leave them to one stand-in (0)
            size = np.abs(pts).max(axis=1)
            big = size >= 1e-4 * size.max()
            if 0 < big.sum() < big.size:
                pts = np.vstack([pts[big], np.zeros((1, 3))])
            # a linear functional is largest on a vertex of the convex hull of the points:
            # only those (tens to hundreds of the thousands of x′) need the functionals
            try:
                pts = pts[ConvexHull(pts).vertices]
            except (QhullError, ValueError):    # degenerate (flat, too few): all points
                pass
            vals = pts @ A                                        # (n_vertices, n_f)
            out[i] = 0.5 * float((vals.max(axis=0) - vals.min(axis=0)).max())
        return out


HALF_RANGE_RTOL = 1e-6
"""Relative error bound of the maximum-shear half range (:func:`_max_shear_half_range`)."""

HALF_RANGE_START = 12
"""Directions θ per family at the first level of :func:`_max_shear_half_range` (15° apart for
the in-plane family over [0, π), 30° for the other over [0, 2π))."""


def _max_shear_half_range(pts: np.ndarray, rtol: float | None = None) -> float:
    """½·max over pairs x′₁, x′₂ of γ_max(ε(x′₁) − ε(x′₂)) for the samples ``pts`` (n, 3) of
    (a, b, c) (:meth:`CentrelineStrains._coordinates`), to relative error ≤ ``rtol`` (default
    :data:`HALF_RANGE_RTOL`), never above the true value: :func:`_max_shear_half_ranges` on one
    depth."""
    q = np.ascontiguousarray(np.asarray(pts, dtype=float).T[:, None, :])
    rtol = HALF_RANGE_RTOL if rtol is None else float(rtol)
    return float(_max_shear_half_ranges(q, rtol, HALF_RANGE_START)[0])


@njit(cache=True, nogil=True)
def _max_shear_half_ranges(q: np.ndarray, rtol: float, n0: int) -> np.ndarray:
    """Per depth i of ``q`` (3, n_z, n) of (a, b, c): ½·max over pairs of samples of γ_max of
    their difference, to relative error ≤ ``rtol``, never above the true value (compiled:
    the loops over directions and samples of the branch-and-bound below, without numpy's
    temporaries and a Python call per depth and level).

    With p = (a, b): γ_max(Δ) = max(2|Δp|, |Δp| + |Δc|), so the quantity is ½·max over θ of the
    widths w(θ) (max − min over the samples) of f₁ = 2 p·u_θ (θ ∈ [0, π)) and f₂ = p·u_θ + c
    (θ ∈ [0, 2π)), u_θ = (cos θ, sin θ); ``n0`` directions per family at the first level.
    Bound: if the best pair's Δp points within δ of θ_j (ordered so that Δc ≥ 0), w(θ_j) ≥
    |Δp| cos δ + Δc ≥ cos δ·(its value); so a direction interval of half-width δ whose centre
    has w(θ_j) < cos δ·(the best width found) cannot hold the maximum and is dropped, the others
    are split in four, until 1 − cos δ ≤ ``rtol``. The samples are pruned per level (exactly):
    within the interval f_θ − f_θj = p·(u_θ − u_θj) is at most s·R·2 sin(δ/2) in size (R the
    largest |p| about the mean, s = 2 or 1), so only samples within twice that of an extreme of
    f_θj can be an extreme of f_θ."""
    n_z, n = q.shape[1], q.shape[2]
    out = np.zeros(n_z)
    for iz in range(n_z):
        p = np.empty((3, n))
        for c in range(3):
            mean = 0.0
            for j in range(n):
                mean += q[c, iz, j]
            mean /= n
            for j in range(n):
                p[c, j] = q[c, iz, j] - mean       # widths do not depend on the origin
        R2 = 0.0
        nonzero = False
        for j in range(n):
            R2 = max(R2, p[0, j] ** 2 + p[1, j] ** 2)
            nonzero = nonzero or p[0, j] != 0.0 or p[1, j] != 0.0 or p[2, j] != 0.0
        if not nonzero:
            continue
        R = math.sqrt(R2)
        nd = 2 * n0
        theta, scale, half = np.empty(nd), np.empty(nd), np.empty(nd)
        for d in range(n0):
            theta[d], scale[d], half[d] = np.pi * (d + 0.5) / n0, 2.0, 0.5 * np.pi / n0
            theta[n0 + d], scale[n0 + d], half[n0 + d] = 2 * np.pi * (d + 0.5) / n0, 1.0, \
                np.pi / n0
        act = np.arange(n)
        best = 0.0
        # the active samples' coordinates, contiguous (the first level reads every sample for
        # every direction; the values are recomputed in the pruning pass below, the same
        # arithmetic, rather than stored: a (directions × samples) array leaves the cache)
        a0, a1, a2 = p[0].copy(), p[1].copy(), p[2].copy()
        while True:
            na = act.size
            hi, lo = np.empty(nd), np.empty(nd)
            for d in range(nd):
                cx, sy = scale[d] * math.cos(theta[d]), scale[d] * math.sin(theta[d])
                t = 1.0 if scale[d] == 1.0 else 0.0
                # four independent running extremes (max/min are exact in any order): the
                # loop is not bound by the latency of one compare chain
                h0 = h1 = h2 = h3 = -np.inf
                l0 = l1 = l2 = l3 = np.inf
                m = 0
                while m + 4 <= na:
                    v0 = cx * a0[m] + sy * a1[m] + t * a2[m]
                    v1 = cx * a0[m + 1] + sy * a1[m + 1] + t * a2[m + 1]
                    v2 = cx * a0[m + 2] + sy * a1[m + 2] + t * a2[m + 2]
                    v3 = cx * a0[m + 3] + sy * a1[m + 3] + t * a2[m + 3]
                    h0, l0 = max(h0, v0), min(l0, v0)
                    h1, l1 = max(h1, v1), min(l1, v1)
                    h2, l2 = max(h2, v2), min(l2, v2)
                    h3, l3 = max(h3, v3), min(l3, v3)
                    m += 4
                while m < na:
                    v0 = cx * a0[m] + sy * a1[m] + t * a2[m]
                    h0, l0 = max(h0, v0), min(l0, v0)
                    m += 1
                h, lw = max(max(h0, h1), max(h2, h3)), min(min(l0, l1), min(l2, l3))
                hi[d], lo[d] = h, lw
                best = max(best, h - lw)
            keep = np.zeros(nd, dtype=np.bool_)
            done = True
            nk = 0
            for d in range(nd):
                if hi[d] - lo[d] >= math.cos(half[d]) * best:
                    keep[d] = True
                    nk += 1
                    done = done and 1.0 - math.cos(half[d]) <= rtol
            if done:
                out[iz] = 0.5 * best
                break
            near = np.zeros(na, dtype=np.bool_)
            for d in range(nd):
                if keep[d]:
                    margin = 2.0 * scale[d] * R * 2.0 * math.sin(0.5 * half[d])
                    cx, sy = scale[d] * math.cos(theta[d]), scale[d] * math.sin(theta[d])
                    t = 1.0 if scale[d] == 1.0 else 0.0
                    top, bottom = hi[d] - margin, lo[d] + margin
                    for m in range(na):
                        v = cx * a0[m] + sy * a1[m] + t * a2[m]
                        near[m] = near[m] | (v >= top) | (v <= bottom)    # branch-free
            act = act[near]
            a0, a1, a2 = a0[near], a1[near], a2[near]
            # split every interval kept into four of half the quarter width
            nt, ns, nh = np.empty(4 * nk), np.empty(4 * nk), np.empty(4 * nk)
            i = 0
            for d in range(nd):
                if keep[d]:
                    for off in (-1.5, -0.5, 0.5, 1.5):
                        nt[i], ns[i], nh[i] = theta[d] + off * 0.5 * half[d], scale[d], \
                            0.25 * half[d]
                        i += 1
            theta, scale, half, nd = nt, ns, nh, 4 * nk
    return out


HALF_RANGE_DIRECTIONS = 180
"""The octahedral half range uses 8·180 unit vectors of a Fibonacci sphere (≈ 2e-3); the
maximum-shear functionals at 2° (1 − cos 1° = 1.5e-4) are :func:`_half_range_functionals`'
reference form (the half range itself comes from :func:`_max_shear_half_range`)."""


def _half_range_functionals(measure: str) -> np.ndarray:
    """The linear functionals (3, n_f) of (a, b, c) whose largest value is the strain measure
    (:meth:`CentrelineStrains.peak_shear_strain`)."""
    if measure == "max_shear":
        th = 2.0 * np.pi * np.arange(HALF_RANGE_DIRECTIONS) / HALF_RANGE_DIRECTIONS
        c, s = np.cos(th), np.sin(th)
        return np.hstack([np.stack([2 * c, 2 * s, 0 * c]), np.stack([c, s, np.ones_like(c)])])
    n = 8 * HALF_RANGE_DIRECTIONS
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = np.pi * (1.0 + 5.0 ** 0.5) * i
    rho = np.sqrt(1.0 - z * z)
    u = np.stack([rho * np.cos(phi), rho * np.sin(phi), z])
    u[2] /= math.sqrt(3.0)
    return (2.0 / 3.0) * math.sqrt(6.0) * u


def _ray_strips(profile: SoilProfile, speed: float, k_rows: np.ndarray, depths: np.ndarray,
                coupling: str, sigma: float,
                resolution: Any = None) -> dict[str, np.ndarray]:
    """Strip integrals S_c(k_x, ω = k_x·v) (per unit line load, 1/N·m… as strain per N) for
    c = exx, eyy, ezz, gxz, each (n_z, n_rows), and the surface F_zz ("F", (n_rows,), m²/N) on
    the rows ``k_rows`` (> 0), for ω > 0 (the caller maps to the speed line ω = −k_x v).

    ``resolution``: None (the slowness grid of :func:`rail_dyn.soil.table_grids.slowness_grid`
    at its default steps) or a :class:`rail_dyn.soil.green.TableResolution` whose slowness steps
    are used (the moving table's "full" or "coarse" steps, without the midpoint refinement).
    With no ``depths`` only F is computed (by the surface kernel)."""
    from . import green
    from .depth_block import depth_fields
    from .kernel import soil_displacement, surface_flexibility

    k_max = green.cutoff_wavenumber(coupling, sigma)
    omega = k_rows * speed
    s_min = 1.0 / speed
    if resolution is None:
        s = green.slowness_grid(profile, float(omega.min()), k_max)
    else:
        rel = green.default_rel(profile) if resolution.s_rel is None else resolution.s_rel
        s = green.slowness_grid(profile, float(omega.min()), k_max, rel, resolution.body_rel,
                                resolution.tail_rel, resolution.far_rel)
    s = s[s >= s[max(int(np.searchsorted(s, s_min)) - 1, 0)]]
    w_zz, w_rr, w_tt, w_rz = green.segment_weights(s, s_min)
    K = omega[:, None] * s[None, :]
    live = K <= k_max
    z = np.concatenate([[0.0], depths])
    w_live = np.broadcast_to(omega[:, None], K.shape)[live]
    wgt = green.coupling_weight(coupling, K[live], sigma)[:, None]
    pre = omega / np.pi * green.coupling_post_factor(coupling, k_rows, sigma)

    # the live points in the order of K[live]: row by row, each row's points contiguous
    row_of, col_of = np.nonzero(live)
    counts = live.sum(axis=1)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    rows_live = counts > 0
    wgt_live = wgt[:, 0]

    def strip(values: np.ndarray, w: np.ndarray) -> np.ndarray:
        # Σ_j w_j g(ω_m s_j) per row m of the live values (n_z, n_live): one sum over each
        # row's contiguous points (np.add.reduceat), no dense (n_rows, n_s, n_z) array
        out = np.zeros(values.shape[:-1] + (K.shape[0],), dtype=complex)
        if row_of.size:
            out[..., rows_live] = np.add.reduceat(values * (w[col_of] * wgt_live),
                                                  starts[rows_live], axis=-1)
        return pre * out

    if depths.size == 0:
        surface = surface_flexibility(profile, K[live], w_live).zz[None, :]
        return {"F": strip(surface, w_zz)[0]}
    if BLOCKED_DEPTH_FIELDS:
        # the fields of soil_displacement by the blocked evaluation (depth_block), (n_z, n_live)
        uz, ezz, ehh, grz = depth_fields(profile, K[live], w_live, z)
    else:
        disp = soil_displacement(profile, K[live], w_live, z)
        uz, ezz, ehh, grz = disp.uz.T, disp.ezz.T, disp.ehh.T, disp.grz.T
    return {"F": strip(uz[:1], w_zz)[0],
            "ezz": strip(ezz[1:], w_zz),
            "exx": strip(ehh[1:], w_rr),
            "eyy": strip(ehh[1:], w_tt),
            "gxz": 1j * strip(grz[1:], w_rz)}


def centreline_strains(profile: SoilProfile, speed: float, grid: Any, depths: ArrayLike, *,
                       deflection: np.ndarray | None = None,
                       contact_force: np.ndarray | None = None, coupling: str = "bell",
                       sigma: float = 1.5, row_step: float = ROW_STEP,
                       resolution: Any = None) -> CentrelineStrains:
    """Strains on the track centre line at ``depths`` (m) under a load moving at ``speed`` (m/s),
    from either the soil-surface ``deflection`` ŵ(k_x) (downward, m²) or the ``contact_force``
    q̂(k_x) (downward, N), on ``grid.k`` of a :class:`~rail_dyn.solvers.grids.MovingGrid` (the
    speed line ω = −k_x·v; positive k_x, conjugate symmetry for the rest).

    With ``deflection`` the strains are ŵ·(S_c/F_zz) (the contact force q̂ = ŵ/F_zz, module
    docstring), with ``contact_force`` q̂·S_c; S_c the strip integrals of the strain kernels on
    log-spaced rows k_x of relative step ``row_step``, with the slowness steps of
    ``resolution`` (see :func:`_ray_strips`).
    """
    from . import green

    if (deflection is None) == (contact_force is None):
        raise ValueError("give exactly one of deflection and contact_force")
    depths = np.atleast_1d(np.asarray(depths, dtype=float))
    k_max = green.cutoff_wavenumber(coupling, sigma)
    k = grid.k
    k_top = min(float(k[-1]), k_max)
    n_rows = max(int(math.ceil(math.log(k_top / k[0]) / math.log1p(row_step))), 1) + 1
    rows = k[0] * (k_top / k[0]) ** (np.arange(n_rows) / (n_rows - 1))
    by_ratio = deflection is not None
    strips = _ray_strips(profile, speed, rows, depths, coupling, sigma, resolution)
    spectrum = deflection if by_ratio else contact_force
    return _strains_on_grid(grid, rows, strips, np.asarray(spectrum), by_ratio, k_max, depths)


def _strains_on_grid(grid: Any, rows: np.ndarray, strips: dict[str, np.ndarray],
                     spectrum: np.ndarray, by_ratio: bool, k_max: float,
                     depths: np.ndarray) -> CentrelineStrains:
    """The row values of :func:`_ray_strips` interpolated onto ``grid.k`` (a cubic spline in
    log k_x, :data:`STRAIN_INTERPOLATION`; the ratios S/F are smooth), times ``spectrum`` (ŵ
    if ``by_ratio``, else q̂), and one inverse FFT per component."""
    from scipy.interpolate import CubicSpline

    from ..solvers.grids import transform_profile

    strips = dict(strips)
    F = strips.pop("F")
    names = list(strips)
    S = np.stack([strips[c] for c in names])                      # (n_c, n_z, n_rows)
    if by_ratio:
        with np.errstate(divide="ignore", invalid="ignore"):
            S = np.where(F != 0, S / F, 0.0)
    # beyond the coupling cut-off the strains are zero: the spline and the products on the
    # wavenumbers up to it only (half of the moving grid's), zero-padded for the FFT
    k_all = grid.k
    n_live = int(np.searchsorted(k_all, k_max, side="right"))
    k = k_all[:n_live]
    lk, lrows = np.log(np.clip(k, rows[0], rows[-1])), np.log(rows)
    if STRAIN_INTERPOLATION == "cubic" and rows.size >= 4:
        # not-a-knot cubic spline through the rows, all components at once (complex values)
        on = CubicSpline(lrows, S, axis=-1)(lk)
    else:
        # linear in log k_x: the weights of np.interp, computed once for every component
        j = np.clip(np.searchsorted(lrows, lk, side="right") - 1, 0, max(rows.size - 2, 0))
        if rows.size > 1:
            t = (lk - lrows[j]) / (lrows[j + 1] - lrows[j])
            on = S[..., j] * (1.0 - t) + S[..., np.minimum(j + 1, rows.size - 1)] * t
        else:
            on = np.broadcast_to(S[..., :1], S.shape[:-1] + lk.shape)
    # speed line ω = −k_x v < 0 for k_x > 0: conjugate; γ_xz is odd in k_x (sign flip)
    sign = np.array([-1.0 if c == "gxz" else 1.0 for c in names])[:, None, None]
    on = np.conj(on) * sign
    Y = on * np.asarray(spectrum)[..., :n_live]
    if PAIRED_TRANSFORMS:
        return CentrelineStrains(x=grid.x, depth=depths,
                                 **dict(zip(names, _transform_pairs(grid, Y), strict=True)))
    full = np.zeros(on.shape[1:-1] + k_all.shape, dtype=complex)

    def transform(values: np.ndarray) -> np.ndarray:
        full[..., :n_live] = values
        return transform_profile(grid, full)

    # one inverse FFT per component (all depths): one batch of all four is slower (its
    # (4, n_z, n) work arrays fall out of the cache)
    return CentrelineStrains(x=grid.x, depth=depths,
                             **{c: transform(Y[i]) for i, c in enumerate(names)})


PAIRED_TRANSFORMS = True
""":func:`_strains_on_grid` transforms the strain components two at a time, one complex inverse
FFT for two real profiles (:func:`_transform_pairs`); False: one FFT per component
(:func:`rail_dyn.solvers.grids.transform_profile`, until session 11)."""


def _transform_pairs(grid: Any, Y: np.ndarray) -> list[np.ndarray]:
    """:func:`rail_dyn.solvers.grids.transform_profile` of each ``Y[c]`` ((n_c, …, n_live) on
    the first n_live ≤ N/2 wavenumbers of ``grid.k``, zero above), two components per complex
    inverse FFT: the profile is r_j = (2N/L)·Re(h_j·ifft(Z)_j), Z = Y·e^{ik x₀} on the first N/2
    bins, h_j = e^{iπj/N}; its bins k_m = (m + ½)Δk and −k_m are the FFT's bins m and N−1−m of
    the same half-cell shift, so that X_m = ½(Z1_m + i·Z2_m), X_{N−1−m} = ½(Z̄1_m + i·Z̄2_m)
    gives h·ifft(X)·(2N/L) = r1 + i·r2 (the two real profiles; a standard FFT identity, exact
    to rounding: tests/soil/test_equivalent_linear.py::test_paired_transforms_equal_one_each)."""
    from ..solvers.grids import _phase_factors, transform_profile

    n = grid.n
    shift, half_cell = _phase_factors(grid)
    n_live = Y.shape[-1]
    Z = Y * shift[:n_live]
    scale = half_cell * (2.0 * n / grid.length)
    out: list[np.ndarray] = []
    for i in range(0, Y.shape[0] - 1, 2):
        X = np.zeros(Y.shape[1:-1] + (n,), dtype=complex)
        X[..., :n_live] = 0.5 * (Z[i] + 1j * Z[i + 1])
        X[..., n - n_live:] = (0.5 * (np.conj(Z[i]) + 1j * np.conj(Z[i + 1])))[..., ::-1]
        r = np.fft.ifft(X, axis=-1) * scale
        out += [r.real, r.imag]
    if Y.shape[0] % 2:
        last = np.zeros(Y.shape[1:-1] + (n // 2,), dtype=complex)
        last[..., :n_live] = Y[-1]
        out.append(transform_profile(grid, last))
    return out


STRAIN_INTERPOLATION = "cubic"
"""How :func:`_strains_on_grid` carries the strain strips' ratios S/F from their rows to the
moving grid: ``"cubic"`` (SciPy's not-a-knot ``CubicSpline`` in log k_x, the default since
session 11) or ``"linear"`` (in log k_x, sessions 8–10). The ratio is smooth, so the cubic
spline is the more accurate on the same rows: on Ledsgaard's strain-compatible profiles
(coarse steps; the peak shear-strain amplitude against every row) every fourth row with the
spline is within 0.01 / 0.11 / 0.26 % at 70 / 185 / 200 km/h, where every third row linearly
was within 0.11 / 0.99 / 0.57 % (tests/soil/test_equivalent_linear.py::
test_cubic_strain_rows_match_every_row)."""


BLOCKED_DEPTH_FIELDS = True
""":func:`_ray_strips` evaluates the fields at depth by the blocked kernel of
:mod:`rail_dyn.soil.depth_block` (×4.5 faster per point on Ledsgaard's split profile, the same
fields to rounding); False: by :func:`rail_dyn.soil.kernel.soil_displacement` (the point
function, until session 11; the test's and the benchmark's reference)."""


RAY_MARGIN_ROWS = 6
"""Rows of a :class:`RayReceptance` evaluated below the smallest |k_x| asked for: the spline of
k_x·F (not-a-knot ends) is then the one on all rows to ≤ 1e-5 of the peak-to-peak
(tests/soil/test_equivalent_linear.py::test_ray_rows_from_the_grid_equal_all_rows)."""

PARALLEL_STRAINS = True
""":func:`ray_moving_solution` computes the strain strips in :data:`STRAIN_THREADS` threads
beside the moving solve (the kernel is compiled with ``nogil``): wall time, not CPU time; False:
one after the other."""

STRAIN_THREADS = 2
"""Batches of strain-strip rows, each on its own thread beside the moving solve (the machine's
two cores: the strips cost about twice the moving solve, so one thread left the main thread
waiting for them); the batches are the same without threads (the same strips, to the bit)."""

RAY_ROWS_FROM_GRID = True
""":func:`ray_moving_solution` evaluates its ray lazily (:meth:`RayReceptance._cover`); False:
all log rows from the lowest frequency, as in session 9 (the benchmark's same-run comparison)."""

ROW_MERGE_REL = 1e-3
"""A requested row within this relative distance of a row already evaluated is not added."""

STRAIN_ROW_STRIDE = 4
"""The strain integrals of :func:`ray_moving_solution` are evaluated on every fourth row of the
F ray (a relative step of ≈ 16 % for the coarse resolution, 6 % for the full one) and carried to
the grid by a cubic spline (:data:`STRAIN_INTERPOLATION`): the ratios S/F are smooth. (Every
third row with linear interpolation until session 10.) Its effect on the strain-compatible
result is measured in benchmarks/bench_equivalent_linear.py (``--check``)."""


class RayReceptance:
    """Model 1 rail receptance H(k; v) on the speed line ω = −k·v of one speed, from the strip
    flexibility evaluated on that speed's ray only (no site table).

    The moving solver's table (:func:`rail_dyn.soil.green.moving_table`) tabulates the kernel on
    (ω_m, s_j) for every speed up to 400 m/s: right for a linear soil that many speeds reuse, but
    each strain-compatible iteration is a new soil used at one speed. Here the table holds only
    the rows ω_m = k_x·v up to the coupling cut-off (``soil_table`` "full" or "coarse": the
    steps of :data:`rail_dyn.soil.green.TABLE_RESOLUTIONS`) and the slownesses s ≥ 1/v of the
    same steps without the midpoint refinement; the strip flexibility on it is the moving
    solver's own :class:`rail_dyn.soil.green.RayValues` (the same product-integration weights,
    the same cubic spline of k_x·F in log k_x, the same signs), so that ``zz`` and — for Model 1
    with the axial DOF (EA set) — ``xx`` and ``xz`` are those the moving solver uses, and the
    coupled receptance is the track's own ``rail_receptance`` (the 2×2 inverse with EA).

    The rows are evaluated on first use, for the wavenumbers asked for (:meth:`_cover`): where
    the log rows would be denser than the moving grid (below k_x ≈ Δk/omega_rel) the grid's own
    wavenumbers are the rows (the spline passes through the kernel there), above it the log
    rows, and below the smallest wavenumber asked for nothing but a margin. On Ledsgaard's
    strain-compatible profile at 185 km/h: 44 k kernel points instead of 107 k ("full"), 7.8 k
    instead of 16 k ("coarse"), the peak-to-peak equal to 1e-8. ``k_min`` (rad/m) instead
    evaluates every log row from ``k_min`` up front, and only those (the reference form: 0 gives
    the ray of all log rows).
    """

    def __init__(self, profile: SoilProfile, track: Any, speed: float, coupling: str = "bell",
                 f_max: float | None = None, soil_table: str = "coarse",
                 k_min: float | None = None) -> None:
        from . import green

        self.soil, self.track, self.coupling, self.f_max = profile, track, coupling, f_max
        self.speed = float(speed)
        self.resolution = res = green.table_resolution(soil_table)
        self.sigma = float(track.bell_sigma)
        self.k_max = green.cutoff_wavenumber(coupling, self.sigma)
        omega = green.moving_frequency_grid(profile, self.k_max, self.speed, res.omega_rel,
                                            res.omega_tail_rel)
        kr = omega / self.speed
        m = min(int(np.searchsorted(kr, self.k_max, side="right")) + 2, kr.size)
        self._omega, self._kr = omega[:m], kr[:m]
        rel = green.default_rel(profile) if res.s_rel is None else res.s_rel
        s = green.slowness_grid(profile, float(omega[0]), self.k_max, rel, res.body_rel,
                                res.tail_rel, res.far_rel)
        self._s = s[max(int(np.searchsorted(s, 1.0 / self.speed)) - 1, 0):]
        # the log rows ω_m/v: the first log row evaluated so far (m: none yet), the smallest
        # request spacing served, and the rows evaluated (sorted ω and their kernel rows)
        self._first = m
        self._dk = math.inf
        self._w_rows = np.empty(0)
        self._parts: list[np.ndarray] = []
        self._table: Any = None
        self.ray: Any = None
        self.rows = self._kr[:0]
        self._strip_depths: np.ndarray | None = None
        self._strip_rows: dict[int, dict[str, np.ndarray]] = {}
        self._fixed = k_min is not None
        if self._fixed:
            self._first = max(int(np.searchsorted(self._kr, float(k_min), side="right")) - 1
                              - RAY_MARGIN_ROWS, 0)
            self._add_rows(self._omega[self._first:])

    def _add_rows(self, omega: np.ndarray) -> None:
        """Evaluate the kernel on the rows ``omega`` (rad/s, not yet evaluated) and rebuild the
        ray's splines on all rows evaluated so far."""
        from . import green

        # rows closer than 0.1 % (relative) to one already there add nothing but an
        # ill-conditioned knot pair to the spline
        omega = np.unique(np.asarray(omega, dtype=float))
        have = np.concatenate([self._w_rows, [math.inf]])
        # the distance of each to the nearest row there (vectorised), then the greedy pass
        # over the sorted candidates (a loop only where two of them are that close)
        j = np.searchsorted(have, omega)
        below = np.where(j > 0, omega - have[np.maximum(j - 1, 0)], math.inf)
        far = np.minimum(np.abs(have[j] - omega), below) > ROW_MERGE_REL * omega
        cand = omega[far]
        if np.all(np.diff(cand) > ROW_MERGE_REL * cand[1:]):
            omega = cand
        else:
            keep: list[float] = []
            for w in cand:
                if not (keep and w - keep[-1] <= ROW_MERGE_REL * w):
                    keep.append(float(w))
            omega = np.array(keep)
        if omega.size == 0 and self.ray is not None:
            return
        t = green.kernel_table(self.soil, omega, self._s, self.coupling, self.sigma, self.k_max)
        w = np.concatenate([self._w_rows, omega])
        parts = [np.vstack([old, getattr(t, c)]) for old, c in
                 zip(self._parts, ("zz", "rr", "tt", "rz"), strict=True)] if self._parts else \
            [t.zz, t.rr, t.tt, t.rz]
        if np.all(np.diff(w) > 0):       # new rows above the old ones: already in order
            self._w_rows, self._parts = w, parts
        else:
            order = np.argsort(w)
            self._w_rows, self._parts = w[order], [c[order] for c in parts]
        self._table = green.KernelTable(self._w_rows, self._s, *self._parts, k_max=self.k_max)
        self.ray = green.RayValues(self._table, self.speed, self.coupling, self.sigma)
        self.rows = self._w_rows / self.speed

    def _cover(self, k: np.ndarray) -> None:
        """Make the ray's rows serve the wavenumbers ``k`` (rad/m, > 0) asked for.

        The log rows ω_m/v (:data:`rail_dyn.soil.green.TABLE_RESOLUTIONS` steps) are finer
        than the moving grid's spacing Δk = 2π/L below k_x = Δk/omega_rel (0.3 rad/m for the
        "full" steps on a 1.4 km window) — and those low rows hold most of the slowness
        points (s up to k_max/ω). There the requested wavenumbers themselves become rows, so
        the spline passes through the kernel at every grid point instead of interpolating it;
        above, the log rows are evaluated as before (from the lowest one that is sparser than
        the request). A later request (a doubled window) adds its own rows."""
        if self._fixed:
            return
        kr = self._kr
        k = np.unique(k[(k > 0) & (k <= self.k_max)])
        if k.size == 0:
            k = kr[-1:]
        self._dk = min(self._dk, float(np.diff(k).min()) if k.size > 1 else math.inf)
        # the log rows at least as far apart as the finest request so far are needed …
        sparse = np.flatnonzero(np.diff(kr, append=math.inf) >= self._dk)
        first = int(sparse[0]) if sparse.size else kr.size - 1
        # … and below the smallest request only a margin for the spline's end
        first = max(first, int(np.searchsorted(kr, k[0], side="right")) - 1 - RAY_MARGIN_ROWS)
        new = [k[k < kr[first]] * self.speed]
        if first < self._first:
            new.append(self._omega[first:self._first])
            self._first = first
        add = np.concatenate(new)
        if add.size or self.ray is None:
            self._add_rows(add)

    def strip(self, k: np.ndarray) -> Any:
        """The strip flexibility (``zz``, ``xx``, ``xz``, ``k_max``; m²/N, each computed on first
        use) on signed ``k`` (rad/m), ω = −k·v: :meth:`rail_dyn.soil.green.RayValues.strip` on
        the rows that serve ``k`` (:meth:`_cover`)."""
        k = np.asarray(k, dtype=float)
        self._cover(np.abs(k).ravel())
        return self.ray.strip(k, self.f_max)

    def flexibility(self, k: np.ndarray) -> np.ndarray:
        """F_zz(k_x, ω = −k_x·v) (m²/N) on signed ``k``."""
        return self.strip(k).zz

    def __call__(self, k: np.ndarray, speed: float) -> np.ndarray:
        """H(k, −k·v) as :class:`rail_dyn.solvers.moving.Receptance` (only at this speed)."""
        if float(speed) != self.speed:
            raise ValueError(f"this receptance is for {self.speed} m/s, asked for {speed}")
        k = np.asarray(k, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            H = np.asarray(self.track.rail_receptance(k, -k * self.speed, self.strip(k)),
                           dtype=complex)
        return np.where(np.isfinite(H), H, 0.0)

    @property
    def undamped(self) -> bool:
        from ..solvers.moving import track_is_undamped

        return self.soil.is_undamped and track_is_undamped(self.track)

    def strain_rows(self, k_first: float, stride: int | None = None) -> np.ndarray:
        """Indices into the log rows ω_m/v of the strain strips: every ``stride``-th row
        (default :data:`STRAIN_ROW_STRIDE`, read at call time) and the last one with F ≠ 0,
        from the last of them at or below ``k_first`` (rad/m, the grid's first wavenumber:
        the linear interpolation in log k_x never uses a row below it)."""
        stride = STRAIN_ROW_STRIDE if stride is None else int(stride)
        kr = self._kr
        n = int(np.searchsorted(kr, self.k_max, side="right"))   # F ≠ 0 on these
        lo = int(np.searchsorted(kr, float(k_first), side="right")) - 1
        idx = np.unique(np.r_[np.arange(0, n, stride), n - 1])
        return idx[idx >= idx[max(int(np.searchsorted(idx, lo, side="right")) - 1, 0)]]

    def strain_strips(self, idx: np.ndarray, depths: np.ndarray) -> dict[str, np.ndarray]:
        """The strips of :func:`_ray_strips` (``F`` (n,), ``exx``… (n_z, n)) on the log rows
        ``idx`` at ``depths``; rows computed before for the same depths are reused (the
        prefetch of :func:`ray_moving_solution`), the others computed now, in the batches of
        :meth:`_missing_parts`."""
        for part in self._missing_parts(idx, depths):
            self._compute_strips(part, depths)
        cols = [self._strip_rows[int(i)] for i in idx]
        return {c: np.stack([col[c] for col in cols], axis=-1) for c in cols[0]}

    def _missing_parts(self, idx: np.ndarray, depths: np.ndarray) -> list[np.ndarray]:
        """The rows of ``idx`` not computed yet for ``depths``, dealt into
        :data:`STRAIN_THREADS` batches (every n-th row: the low rows, which hold the most
        slowness points, spread evenly). The batches do not depend on whether they run in
        threads, so that the strips are the same either way."""
        depths = np.asarray(depths, dtype=float)
        if self._strip_depths is None or not np.array_equal(self._strip_depths, depths):
            self._strip_depths, self._strip_rows = depths.copy(), {}
        missing = np.array([i for i in idx if int(i) not in self._strip_rows], dtype=int)
        n = max(int(STRAIN_THREADS), 1)
        return [part for part in (missing[i::n] for i in range(n)) if part.size]

    def _compute_strips(self, rows: np.ndarray, depths: np.ndarray,
                        worker: bool = False) -> None:
        """:func:`_ray_strips` on the log rows ``rows`` (one batch), stored per row. On a
        ``worker`` thread of the prefetch the kernel runs on that thread alone (the workers are
        the parallelism)."""
        if worker:
            from .kernel import use_one_kernel_thread

            use_one_kernel_thread()
        got = _ray_strips(self.soil, self.speed, self._kr[rows], np.asarray(depths, dtype=float),
                          self.coupling, self.sigma, self.resolution)
        for j, i in enumerate(rows):
            self._strip_rows[int(i)] = {c: v[..., j] for c, v in got.items()}

    def prefetch_strains(self, depths: np.ndarray, k_first: float,
                         pool: ThreadPoolExecutor | None = None) -> list[Any]:
        """Compute the strain strips for a grid whose first wavenumber is ``k_first`` ahead of
        :meth:`strains` (they do not depend on the deflection: run beside the moving solve):
        with a ``pool``, its futures (one per batch of rows), else computed now."""
        idx = self.strain_rows(k_first)
        parts = self._missing_parts(idx, depths)
        if pool is None:
            for part in parts:
                self._compute_strips(part, depths)
            return []
        return [pool.submit(self._compute_strips, part, depths, True) for part in parts]

    def strains(self, deflection: np.ndarray, grid: Any, depths: np.ndarray,
                stride: int | None = None) -> CentrelineStrains:
        """Centre-line strains at ``depths`` for the vertical contact force's surface deflection
        ŵ_z = F_zz·q̂_z (:func:`vertical_contact_deflection`) on ``grid.k``: the strain strips on
        the rows of :meth:`strain_rows` (the strips have their own kernel call), as ratios
        S/F."""
        idx = self.strain_rows(float(np.min(grid.k[grid.k > 0])), stride)
        strips = self.strain_strips(idx, np.asarray(depths, dtype=float))
        return _strains_on_grid(grid, self._kr[idx], strips, deflection, True, self.k_max,
                                np.asarray(depths, dtype=float))


def contact_forces(track: Any, k: np.ndarray, speed: float, flex: Any,
                   deflection: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Contact forces (q̂_z, q̂_x) per unit length (N, downward z / forward x, on ``k`` rad/m,
    ω = −k·v) between a Model 1 beam and the soil, for the rail deflection ``deflection`` ŵ
    (downward, = H·P̂) and the strip flexibility ``flex`` (``zz``, ``xx``, ``xz``).

    With the axial DOF (EA set) the beam's axial motion û follows from its second equation,
    û = −(S₁₀/S₁₁)·ŵ, S the track's
    :meth:`~rail_dyn.track.models.EulerBernoulliTrack.dynamic_stiffness` with the soil (no
    load acts axially), and the forces on the soil are the soil stiffness
    (:func:`rail_dyn.track.models.soil_stiffness_matrix`, the inverse of [[zz, −xz], [xz, xx]])
    times (ŵ, û) — the moving solver's coupling, not a second formula. Without EA:
    q̂_z = ŵ/F_zz, q̂_x = 0. Zero beyond the coupling cut-off (F = 0, the rail held there)."""
    from ..track.models import soil_stiffness_matrix

    k = np.asarray(k, dtype=float)
    w = np.asarray(deflection, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if getattr(track, "EA", None) is None:
            qz, qx = w / np.asarray(flex.zz), np.zeros_like(w)
        else:
            S = track.dynamic_stiffness(k, -k * float(speed), flex)
            u = -S[..., 1, 0] / S[..., 1, 1] * w
            K = soil_stiffness_matrix(flex, k.shape, 2)
            qz = K[..., 0, 0] * w + K[..., 0, 1] * u
            qx = K[..., 1, 0] * w + K[..., 1, 1] * u
    ok = np.isfinite(qz) & np.isfinite(qx)
    return np.where(ok, qz, 0.0), np.where(ok, qx, 0.0)


def vertical_contact_deflection(track: Any, k: np.ndarray, speed: float, flex: Any,
                                deflection: np.ndarray) -> np.ndarray:
    """ŵ_z = F_zz·q̂_z (m², downward, on ``k``): the part of the soil-surface deflection that the
    vertical contact force q̂_z of :func:`contact_forces` causes — the input of the strain
    integrals, which are per unit *vertical* load (:func:`rail_dyn.soil.kernel.soil_displacement`
    gives the field of a vertical surface traction only). Without EA it is the rail deflection
    ŵ itself; with EA it is ŵ + F_xz·q̂_x (ŵ = F_zz q̂_z − F_xz q̂_x). The longitudinal contact
    force's own strains are neglected: on Ledsgaard (X2000, Model 1 with THESIS_EA) max |q_x| is
    0.05 of max |q_z| along the train at 70 km/h and 0.33–0.34 at 185–200 km/h on the linear
    soil, 0.09–0.18 on the strain-compatible one (module docstring)."""
    if getattr(track, "EA", None) is None:
        return np.asarray(deflection, dtype=complex)
    qz, _ = contact_forces(track, k, speed, flex, deflection)
    return np.asarray(flex.zz) * qz


def _check_model1(track: Any) -> None:
    from ..solvers import SolverInputError
    from ..track.models import EulerBernoulliTrack

    if not isinstance(track, EulerBernoulliTrack):
        raise SolverInputError("the strain-compatible soil model supports Model 1 "
                               "(EulerBernoulliTrack), whose beam lies on the soil; got "
                               f"{type(track).__name__}", field="track")


def ray_moving_solution(profile: SoilProfile, track: Any, train: Any, speed: float,
                        depths: ArrayLike, *, coupling: str = "bell",
                        f_max: float | None = None,
                        soil_table: str = "coarse") -> tuple[Any, CentrelineStrains | None]:
    """The moving solution (:class:`rail_dyn.solvers.moving.MovingSolution`, the grid rule of
    :mod:`rail_dyn.solvers.grids`) of ``train`` at ``speed`` on ``profile`` through a
    :class:`RayReceptance`, and the centre-line strains at ``depths`` (None if no depths).
    Model 1, vertical only (EA None) or with the axial DOF (EA set, the soil's xx/xz on the
    ray): the soil surface moves with the beam; the strains are those of the vertical contact
    force (:func:`vertical_contact_deflection`)."""
    from ..solvers.moving import load_spectrum_on_grid, solve_moving

    _check_model1(track)
    rec = RayReceptance(profile, track, speed, coupling, f_max, soil_table,
                        k_min=None if RAY_ROWS_FROM_GRID else 0.0)
    depths = np.atleast_1d(np.asarray(depths, dtype=float))
    prefetch = None
    if depths.size and PARALLEL_STRAINS:
        # the strain strips depend on the profile only: compute them beside the moving solve
        # (the compiled kernel releases the GIL), for the grid rule's first window (a longer
        # one asks for its few lower rows in rec.strains)
        from ..solvers.grids import MIN_MARGIN_SOIL

        length = float(max(train.positions) - min(train.positions))
        pool = ThreadPoolExecutor(max_workers=max(int(STRAIN_THREADS), 1))
        prefetch = rec.prefetch_strains(depths, math.pi / (length + 2.0 * MIN_MARGIN_SOIL),
                                        pool)
        pool.shutdown(wait=False)
    try:
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore")
            sol = solve_moving(rec, train, speed)
    finally:
        if prefetch:
            wait(prefetch)        # never leave a worker running; its error is raised below
    for f in prefetch or ():
        f.result()
    if depths.size == 0:
        return sol, None
    k = sol.grid.k
    w_z = vertical_contact_deflection(track, k, speed, rec.strip(k),
                                      sol.H * load_spectrum_on_grid(train, sol.grid))
    return sol, rec.strains(w_z, sol.grid, depths)


def moving_centreline_strains(profile: SoilProfile, track: Any, train: Any, speed: float,
                              depths: ArrayLike, *, coupling: str = "bell",
                              f_max: float | None = None,
                              soil_table: str = "full") -> CentrelineStrains:
    """Strains on the track centre line at ``depths`` (m) under ``train`` at ``speed`` (m/s):
    :func:`ray_moving_solution` (the soil on this speed's ray at the steps of ``soil_table``;
    Model 1 with or without EA)."""
    return ray_moving_solution(profile, track, train, speed, depths, coupling=coupling,
                               f_max=f_max, soil_table=soil_table)[1]


def site_table_centreline_strains(profile: SoilProfile, track: Any, train: Any, speed: float,
                                  depths: ArrayLike, *, coupling: str = "bell",
                                  f_max: float | None = None,
                                  soil_table: str = "full") -> CentrelineStrains:
    """The same strains as :func:`moving_centreline_strains` by the independent route: the
    moving solution from the cached site table (:class:`rail_dyn.solvers.moving.Receptance`),
    the flexibility from :func:`rail_dyn.soil.green.strip_flexibility_on_ray`, then
    :func:`centreline_strains` on log-spaced rows (``ROW_STEP``) with the vertical contact
    force's deflection. Several times slower for a new soil (the table for all speeds); the
    tests' reference for the ray path (``strain_function=`` of :class:`EquivalentLinear`)."""
    from ..solvers.moving import Receptance, load_spectrum_on_grid, solve_moving
    from . import green

    _check_model1(track)
    rec = Receptance(profile, track, coupling, f_max, soil_table)
    with _warnings.catch_warnings():
        _warnings.simplefilter("ignore")
        sol = solve_moving(rec, train, speed)
    k = sol.grid.k
    flex = green.strip_flexibility_on_ray(profile, speed, k, coupling, track.bell_sigma, f_max,
                                          soil_table)
    w_z = vertical_contact_deflection(track, k, speed, flex,
                                      sol.H * load_spectrum_on_grid(train, sol.grid))
    return centreline_strains(profile, speed, sol.grid, depths, deflection=w_z,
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
    (–) they gave, the largest relative change of G they call for (``max_change``: the curves'
    G at these strains against the G used, SHAKE's change between iterations) and the
    estimated largest relative distance to the strain-compatible G (``distance``, the
    stopping test)."""

    modulus_ratio: np.ndarray
    peak_strain: np.ndarray
    effective_strain: np.ndarray
    max_change: float
    distance: float = math.nan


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
    alternatives: tuple[EquivalentLinearSolution, ...] = ()

    @property
    def ambiguous(self) -> bool:
        """Two strain-compatible states at this speed: an iteration from a neighbouring
        speed's state or from the small-strain moduli converged to another state
        (``alternatives``) than this one, warm-started (:meth:`EquivalentLinear.solve`). The
        result then depends on the order of a sweep; both are strain-compatible."""
        return bool(self.alternatives)

    @property
    def history(self) -> np.ndarray:
        """Largest relative change of G called for by each iteration (–)."""
        return np.array([it.max_change for it in self.iterations])

    @property
    def distance_history(self) -> np.ndarray:
        """The estimated largest relative distance of G to the strain-compatible G after each
        iteration (–; :attr:`Iteration.distance`, the stopping test): the last entry is the
        result's own statement of its accuracy (< ``tolerance``; the final solution is on the
        moduli one step further, closer still)."""
        return np.array([it.distance for it in self.iterations])

    def table(self) -> list[dict[str, float]]:
        """Rows per sublayer (SI units) for reports and exports."""
        return [dict(layer=s.layer, top=s.top, bottom=s.bottom, depth=float(d),
                     peak_strain=float(p), effective_strain=float(e), modulus_ratio=float(r),
                     G=float(g), damping=float(eta))
                for s, d, p, e, r, g, eta in zip(self.sublayers, self.depth, self.peak_strain,
                                                 self.effective_strain, self.modulus_ratio,
                                                 self.G, self.damping, strict=True)]


CREEP_STOP = True
"""An attempt that another start follows (a warm start, a probe of
:meth:`EquivalentLinear._check_branch`) stops when it creeps (:func:`_creeping`); False: every
attempt runs to ``max_iterations`` (until session 11)."""
CREEP_MIN_ITERATIONS = 5
CREEP_RATIO = 0.95
""":func:`_creeping`: after at least :data:`CREEP_MIN_ITERATIONS`, the change of G called for
shrank by less than 5 % in each of the last two iterations."""


def _creeping(changes: Sequence[float], max_iterations: int, tolerance: float) -> bool:
    """The iteration creeps: at least :data:`CREEP_MIN_ITERATIONS` done, the largest change of G
    called for (SHAKE's change, :attr:`Iteration.max_change`) shrank in each of the last two
    iterations, but by less than 5 % (a factor in [:data:`CREEP_RATIO`, 1]), and at the slower
    of those two rates it would still exceed ``tolerance`` after the iterations left. Near the
    fold of the strain-compatible states (Ledsgaard, X2000, 88.6 km/h: the stiff state just
    vanished) an iteration from the stiff side creeps at 1–3 % per step past its ghost
    (5.5, 4.8, 3.7, 3.6, 3.5 % …) and did not converge in 15 iterations, nor did the probe from
    the small-strain moduli (… 5.2, 5.0, 4.8 %); the next start converged in 10."""
    n = len(changes)
    if n < max(CREEP_MIN_ITERATIONS, 3):
        return False
    c0, c1, c2 = changes[-3], changes[-2], changes[-1]
    if not (c0 > 0 and c1 > 0):
        return False
    # shrinking, but slowly (a growing change is the accelerated step's overshoot, which the
    # secant restart of _solve_from handles: Ledsgaard 88.6 km/h 3.6 → 12 → 24 % → converged)
    rates = (c1 / c0, c2 / c1)
    if not all(CREEP_RATIO <= r <= 1.0 for r in rates):
        return False
    return c2 * max(rates) ** (max_iterations - n) > tolerance


def _predicted_start(solved: Mapping[float, np.ndarray], speed: float) -> np.ndarray | None:
    """Starting G/G_max at ``speed`` from the converged moduli of the speeds already solved:
    linear in speed (in ln G/G_max) through the two nearest, when they bracket ``speed`` or it
    lies at most their spacing beyond them and their states differ by at most :data:`JUMP_LOG`
    (ln G); else the nearest one's (a refinement goes back to speeds between far ones); None
    when nothing was solved."""
    if not solved:
        return None
    near = sorted(solved, key=lambda s: abs(s - speed))[:2]
    if len(near) < 2:
        return solved[near[0]]
    s1, s2 = near
    if abs(speed - s1) > abs(s1 - s2) or s1 == s2:
        return solved[s1]
    if np.max(np.abs(np.log(solved[s1] / solved[s2]))) > JUMP_LOG:
        # a jump of the state between them: a blend of two branches is a start on neither
        # (Ledsgaard 85.6 km/h between 82.9 and 87.2: 15 iterations without converging, then
        # 3 from the nearest)
        return solved[s1]
    w = (speed - s1) / (s2 - s1)
    x = (1 - w) * np.log(solved[s1]) + w * np.log(solved[s2])
    return np.clip(np.exp(x), RATIO_FLOOR, 1.0)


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

    def __post_init__(self) -> None:
        # the warm-start memo and its lock are state, not settings: plain attributes, so that
        # the fields (and any fingerprint made of them) stay those of the settings
        object.__setattr__(self, "_memo", {})
        object.__setattr__(self, "_ambiguous", {})
        object.__setattr__(self, "_cold", {})
        object.__setattr__(self, "_lock", threading.Lock())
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

        ``start``: initial G/G_max per sublayer. Default: predicted from the converged moduli
        of the nearest speeds already solved for the same soil/track/train/coupling
        (:func:`_predicted_start`), then — should that iteration not converge, as near a jump of
        the strain-compatible state between speeds — the nearest solved speed's moduli, then 1
        (the small-strain moduli); the error is raised only when all of them fail."""
        if not isinstance(soil, SoilProfile):
            raise SoilInputError("the strain-compatible model needs a layered SoilProfile, not "
                                 f"{type(soil).__name__}", field="soil")
        kw = dict(coupling=coupling, f_max=f_max)
        if start is not None:
            return self._solve_from(soil, track, train, speed, start=start, **kw)
        with self._lock:
            solved = dict(self._memo.get((soil, track, train, coupling, f_max), {}))
        starts = []
        if solved:
            starts.append(_predicted_start(solved, float(speed)))
            nearest = solved[min(solved, key=lambda s: abs(s - float(speed)))]
            if not np.array_equal(nearest, starts[0]):
                starts.append(nearest)
        for s in starts:
            try:
                # another start follows (the small-strain moduli): a creeping attempt gives up
                sol = self._solve_from(soil, track, train, speed, start=s, give_up=True, **kw)
            except EquivalentLinearError:
                continue
            return self._check_branch(sol, s, solved, soil, track, train, speed, kw)
        return self._solve_from(soil, track, train, speed, start=None, **kw)

    def _check_branch(self, sol: EquivalentLinearSolution, start: np.ndarray,
                      solved: Mapping[float, np.ndarray], soil: SoilProfile, track: Any,
                      train: Any, speed: float,
                      kw: Mapping[str, Any]) -> EquivalentLinearSolution:
        """A warm-started ``sol`` near a jump of the strain-compatible state between speeds —
        its converged moduli differ from its start, or its two solved neighbours differ from
        each other, by more than :data:`JUMP_LOG` in ln G somewhere, or a neighbour was
        ambiguous — is iterated again from either neighbour's state (unless within
        :data:`BRANCH_LOG` of the start or the result) and from the small-strain moduli
        (:meth:`_probe`: continued from a neighbour's probe when there is one), in that order
        (until session 10 the small-strain moduli first), until a state is
        found that differs (ln G by more than :data:`BRANCH_LOG`) from the warm-started one
        (:data:`PROBE_UNTIL_FOUND`); it goes to ``alternatives`` (``ambiguous``); the result
        and the memo keep the warm-started state. Ledsgaard (X2000) has two states between
        about 84.8 and 88 km/h."""
        v = float(speed)
        key = (soil, track, train, kw["coupling"], kw["f_max"])
        lo = [u for u in solved if u < v]
        hi = [u for u in solved if u > v]
        x = np.log(sol.modulus_ratio)
        near = False
        if np.max(np.abs(x - np.log(start))) > JUMP_LOG:
            near = True
        if lo and hi:
            a, b = solved[max(lo)], solved[min(hi)]
            near = near or np.max(np.abs(np.log(a / b))) > JUMP_LOG
        with self._lock:
            flagged = self._ambiguous.get(key, set())
            near = near or bool({max(lo, default=None), min(hi, default=None)} & flagged)
        if not near:
            return sol
        # every start that can lead to another state: the small-strain moduli (from above:
        # the stiffest state) and the states of the neighbours on either side
        neighbours = [u for u in (max(lo, default=None), min(hi, default=None)) if u is not None]
        with self._lock:
            cold = dict(self._cold.get(key, {}))
        # the neighbours first: one on the other branch converges to its state in a few
        # iterations, the small-strain moduli need many (and often reach the result's state)
        starts: list[np.ndarray | None] = [solved[u] for u in neighbours] + [None]
        found: list[EquivalentLinearSolution] = []
        for st in starts:
            # a neighbour's state on the branch of the result (or the start itself) only
            # leads back to it
            if st is not None and min(np.max(np.abs(np.log(st) - y)) for y in
                                      (x, np.log(start))) < BRANCH_LOG:
                continue
            try:
                other = self._probe(soil, track, train, speed, st, neighbours, cold,
                                    (x, np.log(start)), kw)
            except EquivalentLinearError:
                continue
            xs = [x] + [np.log(f.modulus_ratio) for f in found]
            if all(np.max(np.abs(np.log(other.modulus_ratio) - y)) > BRANCH_LOG for y in xs):
                found.append(other)
                if PROBE_UNTIL_FOUND:
                    break     # two states at this speed: the ambiguity is shown
        with self._lock:   # the memo keeps the warm-started state (the sweep's continuity)
            self._memo.setdefault(key, {})[v] = sol.modulus_ratio.copy()
            if found:
                self._ambiguous.setdefault(key, set()).add(v)
                return replace(sol, alternatives=tuple(found))
            self._ambiguous.get(key, set()).discard(v)
        return sol

    def _probe(self, soil: SoilProfile, track: Any, train: Any, speed: float,
               start: np.ndarray | None, neighbours: Sequence[float],
               cold: Mapping[float, np.ndarray], avoid: Sequence[np.ndarray],
               kw: Mapping[str, Any]) -> EquivalentLinearSolution:
        """One probe of :meth:`_check_branch` from ``start``. The probe from the small-strain
        moduli (``start`` None) starts instead from the state such a probe converged to at the
        nearer of the ``neighbours`` (the branch reached from the small-strain moduli,
        continued in speed: ``cold``, :data:`PROBE_CONTINUATION`), and from the small-strain
        moduli themselves when there is none, when it lies within :data:`BRANCH_LOG` of a
        state in ``avoid`` (ln G: the result and its start, to which it would lead back) or
        when it does not converge; the state it converges to is remembered for the next
        probe."""
        key = (soil, track, train, kw["coupling"], kw["f_max"])
        # a probe only looks for another state: a creeping one gives up (as one not converged)
        if start is not None:
            return self._solve_from(soil, track, train, speed, start=start, give_up=True, **kw)
        v = float(speed)
        near = sorted((u for u in neighbours if u in cold and min(
            np.max(np.abs(np.log(cold[u]) - y)) for y in avoid) >= BRANCH_LOG),
            key=lambda u: abs(u - v))
        other = None
        if near and PROBE_CONTINUATION:
            try:
                other = self._solve_from(soil, track, train, speed, start=cold[near[0]],
                                         give_up=True, **kw)
            except EquivalentLinearError:
                other = None
        if other is None:
            other = self._solve_from(soil, track, train, speed, start=None, give_up=True, **kw)
        with self._lock:
            self._cold.setdefault(key, {})[v] = other.modulus_ratio.copy()
        return other

    def _solve_from(self, soil: SoilProfile, track: Any, train: Any, speed: float, *,
                    coupling: str, f_max: float | None,
                    start: Sequence[float] | None,
                    give_up: bool = False) -> EquivalentLinearSolution:
        """One iteration from ``start`` (None: the small-strain moduli). With ``give_up`` (an
        attempt that another start follows, or a probe) a creeping iteration stops early
        (:func:`_creeping`), raising :class:`EquivalentLinearError` as one not converged."""
        curves = self.layer_curves(soil)
        base, subs = self.split(soil)
        depth = np.array([s.mid for s in subs])
        sub_curves = [curves[s.layer] for s in subs]
        sigma_m = mean_effective_stress(soil, depth, self.water_table, self.K0, self.surcharge)
        eta_site = np.array([lay.eta for lay in base.layers])
        xi0 = np.array([0.0 if c is None else float(c.damping(0.0, sm))
                        for c, sm in zip(sub_curves, sigma_m, strict=True)])
        key = (soil, track, train, coupling, f_max)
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
        memory: list[tuple[np.ndarray, np.ndarray]] = []
        prev: tuple[np.ndarray, np.ndarray] | None = None
        last_resid = math.inf
        G_max = np.array([lay.mu for lay in base.layers])
        for _ in range(self.max_iterations):
            profile = self._with_moduli(base, ratio, eta)
            strains = self.strain_function(profile, track, train, speed, depth,
                                           coupling=coupling, f_max=f_max,
                                           soil_table=self.iteration_table)
            peak = strains.peak_shear_strain(self.strain_measure, self.strain_amplitude)
            gamma = self.strain_ratio * peak
            target, _ = update(gamma)
            resid = float(np.max(np.abs(np.log(np.maximum(target, RATIO_FLOOR) / ratio))))
            if memory and resid > last_resid:
                # the accelerated step made things worse (strongly non-linear near the
                # critical speed): restart the memory with the per-sublayer secant step
                step = self._secant_step(ratio, target, memory[-1])
                memory.clear()
            else:
                step = self._step(ratio, target, memory)
                memory.append((ratio, target))
            last_resid = resid
            # the distance to the fixed point: the larger of the step and the per-sublayer
            # secant estimate from the last two iterations (Anderson's extrapolation from far
            # iterates can understate it)
            distance = np.abs(step)
            if prev is None:
                # one iteration measures no slope: the step understates the distance by
                # 1/(1 − s) for the map's slope s (Ledsgaard 160 km/h: 0.67 % asked for, 2.0 %
                # true): take the largest slope the secant step admits, SECANT_SLOPE_MAX
                distance = distance / (1.0 - SECANT_SLOPE_MAX)
            else:
                distance = np.maximum(distance, np.abs(self._secant_step(
                    ratio, target, prev, limit=False)))
            prev = (ratio, target)
            change = float(np.max(distance / ratio))
            called = float(np.max(np.abs(target - ratio) / ratio))
            iterations.append(Iteration(ratio.copy(), peak, gamma, called, change))
            if change < self.tolerance:
                if change >= 1e-9:   # solve once more on the fixed-point estimate
                    ratio = np.clip(ratio + step, RATIO_FLOOR, 1.0)
                    eta = self._eta_for(ratio, sub_curves, sigma_m, eta_site, xi0)
                    profile = self._with_moduli(base, ratio, eta)
                with self._lock:
                    self._memo.setdefault(key, {})[float(speed)] = ratio.copy()
                return EquivalentLinearSolution(
                    speed=float(speed), sublayers=subs, profile=profile, depth=depth,
                    peak_strain=peak, effective_strain=gamma, modulus_ratio=ratio.copy(),
                    G=G_max * ratio, G_max=G_max, damping=eta.copy(), mean_stress=sigma_m,
                    iterations=tuple(iterations), strain_measure=self.strain_measure)
            if give_up and CREEP_STOP and _creeping([it.max_change for it in iterations],
                                                    self.max_iterations, self.tolerance):
                hist = [it.max_change for it in iterations]
                raise EquivalentLinearError(
                    f"strain-compatible iteration creeping at {speed:.4g} m/s after "
                    f"{len(hist)} iterations (largest change of G per iteration: "
                    + ", ".join(f"{h:.1%}" for h in hist) + "): stopped, the next start "
                    "follows", hist)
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
              memory: Sequence[tuple[np.ndarray, np.ndarray]] = ()) -> np.ndarray:
        """Next change of G/G_max. Plain substitution (SHAKE) would step to ``target``; the
        sublayers are strongly coupled near the critical speed (all of them soften the same
        surface wave), so the step is Anderson-accelerated (Anderson 1965; Walker & Ni 2011)
        over the last :data:`ANDERSON_MEMORY` iterations ``memory`` (pairs ratio, target,
        oldest first), in x = ln(G/G_max) with the map g(x) = ln(target): with the residuals
        f = g − x, x_new = g_k − ΔG·γ, γ the least-squares solution of ΔF·γ = f_k (ΔF, ΔG the
        differences of successive f and g). Safeguards: every step at most a factor
        :data:`MAX_STEP_FACTOR` on G (a runaway near the critical speed must not overshoot to a
        vanishing modulus), G/G_max in [RATIO_FLOOR, 1]; when the largest residual grows, the
        memory restarts with :meth:`_secant_step` (:meth:`solve`). Near the fixed point the
        step is the estimated distance to it, so "every modulus changes < 1 %" means "within
        ~1 % of the strain-compatible moduli"."""
        x = np.log(ratio)
        g = np.log(np.maximum(target, RATIO_FLOOR))
        x_new = g
        pairs = list(memory)[-ANDERSON_MEMORY:]
        if pairs:
            xs = [np.log(r) for r, _ in pairs] + [x]
            gs = [np.log(np.maximum(tg, RATIO_FLOOR)) for _, tg in pairs] + [g]
            fs = [gi - xi for gi, xi in zip(gs, xs, strict=True)]
            dF = np.stack([fs[i + 1] - fs[i] for i in range(len(fs) - 1)], axis=1)
            dG = np.stack([gs[i + 1] - gs[i] for i in range(len(gs) - 1)], axis=1)
            if np.any(dF != 0):
                gamma = np.linalg.lstsq(dF, fs[-1], rcond=1e-10)[0]
                x_new = g - dG @ gamma
        lim = math.log(MAX_STEP_FACTOR)
        x_new = np.clip(np.clip(x_new, x - lim, x + lim), math.log(RATIO_FLOOR), 0.0)
        return np.exp(x_new) - ratio

    @staticmethod
    def _secant_step(ratio: np.ndarray, target: np.ndarray,
                     prev: tuple[np.ndarray, np.ndarray], limit: bool = True) -> np.ndarray:
        """The fallback step (and the distance estimate of the stopping test): substitution
        ``target − ratio`` accelerated per sublayer by the secant slope s of the map
        ratio → target between ``prev`` and now (Steffensen): step = (target − ratio)/(1 − s),
        s clipped to [0, :data:`SECANT_SLOPE_MAX`]; with ``limit`` the step is limited to
        halving or doubling G."""
        resid = target - ratio
        r0, t0 = prev
        dr = ratio - r0
        ok = np.abs(dr) > 1e-12
        slope = np.where(ok, (target - t0) / np.where(ok, dr, 1.0), 0.0)
        step = resid / (1.0 - np.clip(slope, 0.0, SECANT_SLOPE_MAX))
        return np.clip(step, -0.5 * ratio, ratio) if limit else step

    def _eta_for(self, ratio: np.ndarray, sub_curves: Sequence[StrainCurve | None],
                 sigma_m: np.ndarray, eta_site: np.ndarray, xi0: np.ndarray) -> np.ndarray:
        """Loss factors consistent with the starting G/G_max ``ratio`` (the strain each curve
        maps to that ratio, the curve's ``strain_at``: the closed-form inverse of the hyperbolic
        and Darendeli curves, bisection in log γ for a table; η_site where the ratio is 1)."""
        eta = eta_site.copy()
        for j, c in enumerate(sub_curves):
            if c is None or ratio[j] >= 1.0:
                continue
            xi = float(c.damping(c.strain_at(float(ratio[j]), sigma_m[j]), sigma_m[j]))
            eta[j] = eta_site[j] + 2.0 * (xi - xi0[j]) if self.damping == "increment" \
                else 2.0 * xi
        return eta

    # ------------------------------------------------------------------ the solver hook
    def simulate(self, soil: SoilProfile, track: Any, train: Any, speed: float,
                 method: str = "moving", **options: Any) -> Any:
        """``rd.simulate`` with strain-compatible moduli → Result whose
        ``meta["equivalent_linear"]`` is the :class:`EquivalentLinearSolution`.

        ``method="moving"``: the moving solution for the converged profile — on the speed's
        own ray (:func:`ray_moving_solution`, the ``soil_table`` option's steps, default
        "full") for Model 1 (with or without EA) and the automatic grid; otherwise (grid
        overrides, a progress callback) by :func:`rail_dyn.solvers.moving.simulate_moving`
        with its cached site table. ``"finite"``: the moduli from the moving iteration at this
        speed, then one finite-track run on them."""
        from ..solvers import solver_for

        coupling = options.get("coupling", "bell")
        f_max = options.get("f_max") if method == "moving" else None
        sol = self.solve(soil, track, train, speed, coupling=coupling, f_max=f_max)
        if method == "moving" and _ray_applies(track, options):
            res = _ray_result(sol.profile, track, train, speed, options)
        else:
            res = solver_for(method)(sol.profile, track, train, speed, **options)
        res.meta["equivalent_linear"] = sol
        res.meta["soil_model"] = ("equivalent-linear (moduli from the moving iteration)"
                                  if method == "finite" else "equivalent-linear")
        return res


def _ray_applies(track: Any, options: Mapping[str, Any]) -> bool:
    """The final moving solution can come from the speed's ray (Model 1 with or without EA, no
    grid overrides or progress callback)."""
    from ..track.models import EulerBernoulliTrack

    return (isinstance(track, EulerBernoulliTrack)
            and set(options) <= {"coupling", "f_max", "soil_table"})


def _ray_result(profile: SoilProfile, track: Any, train: Any, speed: float,
                options: Mapping[str, Any]) -> Any:
    """The :class:`~rail_dyn.results.Result` of :func:`ray_moving_solution` (the checks and the
    meta of :func:`rail_dyn.solvers.moving.simulate_moving`)."""
    from ..results import Result
    from ..solvers import SolverInputError, check_speed
    from ..solvers.grids import TAIL_TOL
    from ..solvers.moving import COUPLINGS, SOIL_TABLES, MovingSolverWarning

    v = check_speed(speed)
    coupling = options.get("coupling", "bell")
    soil_table = options.get("soil_table", "full")
    f_max = options.get("f_max")
    if coupling not in COUPLINGS:
        raise SolverInputError(f"unknown coupling {coupling!r}; use one of {COUPLINGS}",
                               field="coupling")
    if soil_table not in SOIL_TABLES:
        raise SolverInputError(f"unknown soil table resolution {soil_table!r}; use one of "
                               f"{SOIL_TABLES}", field="soil_table")
    if f_max is not None and not (math.isfinite(float(f_max)) and float(f_max) > 0):
        raise SolverInputError(f"must be finite and > 0 Hz, got {f_max}", field="f_max")
    sol, _ = ray_moving_solution(profile, track, train, v, [], coupling=coupling,
                                 f_max=f_max, soil_table=soil_table)
    notes = list(sol.warnings)
    if v >= profile.cp_min:
        notes.insert(0, f"supersonic: {v:.4g} m/s is at or above the lowest P-wave speed "
                        f"{profile.cp_min:.4g} m/s; the steady-state solution exists only "
                        "thanks to soil damping (loss factor eta)")
    for note in notes:
        _warnings.warn(note, MovingSolverWarning, stacklevel=3)
    g = sol.grid
    meta = {"solver": "moving", "coupling": coupling, "f_max": f_max,
            "soil_table": soil_table, "soil_ray": "single-speed ray (RayReceptance)",
            "soil": type(profile).__name__, "n_k": g.n, "dx": g.dx, "window": g.length,
            "dk": g.dk, "k_max": g.k_max, "x0": g.x0, "decay_length": sol.decay_length,
            "tail_tol": TAIL_TOL, "grid": "auto"}
    return Result.from_moving_profile(speed=v, train=train, x_prime=g.x, profile=sol.profile,
                                      warnings=notes, meta=meta)


def strain_compatible_sweep(soil: SoilProfile, track: Any, train: Any, speeds: ArrayLike,
                            model: EquivalentLinear, *, check: Callable[[], None] | None = None,
                            **options: Any) -> Any:
    """Peaks of the strain-compatible solution at every speed of ``speeds`` (m/s, ascending:
    each starts from the nearest solved speed's moduli) → pandas DataFrame with the columns of
    ``rd.speed_sweep`` (speed, peak_up, peak_down, peak_to_peak m, daf –) plus ``converged``
    (bool), ``max_strain``/``min_modulus_ratio`` (the largest effective strain and the
    smallest G/G_max over the sublayers) and ``ambiguous`` (bool: a second strain-compatible
    state exists at that speed, :attr:`EquivalentLinearSolution.ambiguous`, named in
    ``attrs["warnings"]``). A speed whose iteration does not converge gives NaN
    peaks (and its message in ``attrs["warnings"]``) instead of failing the whole sweep; the
    DAF is relative to the first converged speed. ``check()``, if given, is called before
    each speed (a caller's cancellation raises there). ``options`` go to ``rd.simulate``."""
    import pandas as pd

    from ..solvers import simulate

    rows, notes = [], []
    for v in np.sort(np.asarray(speeds, dtype=float)):
        if check is not None:
            check()
        try:
            with _warnings.catch_warnings():
                _warnings.simplefilter("ignore")
                res = simulate(soil, track, train, float(v), soil_model=model, **options)
        except EquivalentLinearError as err:
            notes.append(str(err))
            rows.append((v, math.nan, math.nan, math.nan, False, math.nan, math.nan, False))
            continue
        sol = res.meta["equivalent_linear"]
        if sol.ambiguous:
            other = sol.alternatives[0]
            notes.append(f"two strain-compatible states at {v:.4g} m/s: this sweep's (warm "
                         f"start, min G/G_max {sol.modulus_ratio.min():.3f}) and another, from "
                         f"a neighbour's state or the small-strain moduli (min G/G_max "
                         f"{other.modulus_ratio.min():.3f})"
                         "; the result depends on the sweep's order")
        rows.append((v, res.peak_up, res.peak_down, res.peak_to_peak, True,
                     float(sol.effective_strain.max()), float(sol.modulus_ratio.min()),
                     sol.ambiguous))
    frame = pd.DataFrame(rows, columns=["speed", "peak_up", "peak_down", "peak_to_peak",
                                        "converged", "max_strain", "min_modulus_ratio",
                                        "ambiguous"])
    ok = frame["peak_to_peak"].to_numpy()
    ref = next((p for p in ok if math.isfinite(p) and p > 0), math.nan)
    frame.insert(4, "daf", ok / ref)
    frame.attrs["warnings"] = tuple(notes)
    return frame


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

With them (X2000 axles, Model 1 vertical only, EA None; measured in session 8) the organic clay
softens to G/G_max = 0.25 already at 70 km/h (strain amplitude 0.33 %) and 0.13 at 200 km/h
(0.81 %); the strain-compatible peak-to-peak is 13.0 / 32.1 / 29.6 mm at 70 / 185 / 200 km/h
(measured 6.45 / 17.4 / 21 mm; linear 4.83 / 21.2 / 21.35 mm), the ratio 200/70 ×2.27 (measured
×3.5). With the preset's default Model 1 (EA = THESIS_EA, session 9): up/down/p2p +2.14/−10.84/
12.99, +9.81/−22.23/32.04, +8.14/−21.48/29.62 mm, ratio ×2.28; organic clay G/G_max 0.245 /
0.110 / 0.123 at γ_eff = 0.22 / 0.62 / 0.54 % (γ_eff = 0.65 × the half-range amplitude) — the
axial DOF changes the strain-compatible result by ≤ 0.4 % (vertical only, same run: 13.03 /
32.08 / 29.64 mm). Both sweeps show a jump of the strain-compatible state just above 84 km/h:
the softened soil's critical speed, p2p ≈ 103 mm (EA) / 108 mm (EA None) at 85 km/h
(benchmarks/bench_equivalent_linear.py).
Sensitivities, one change at a time (ratio 200/70, p2p at 200 km/h): the maximum-shear "peak"
amplitude ×1.17, 46 mm; octahedral strain ×2.50, 26.8 mm; crust kept linear ×2.62, 22.1 mm;
η = 2ξ(γ) ×2.22, 29.0 mm; strain ratio 0.5 ×2.84, 25.8 mm; no surcharge ×1.20, 35.7 mm; organic
clay PI 100 / 150 / 200 ×2.75 / 3.05 / 3.04, 25.6 / 23.9 / 22.2 mm. Organic clays and peats are
markedly more linear than Darendeli's mineral soils; a curve 2.5–3 times more linear for layer 2
(Darendeli with PI = 150–200, an extrapolation beyond his data: γ_r ≈ 0.13–0.16 % instead of
0.064 % at σ'_m ≈ 25 kPa) brings 200 km/h within 15 % of the measurement, the ratio still
≈ 13 % short of ×3.5 — sensitivities, not the documented choice."""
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
           "RayReceptance", "centreline_strains", "contact_forces", "ledsgaard_model",
           "moving_centreline_strains", "ray_moving_solution", "site_table_centreline_strains",
           "strain_compatible_sweep", "vertical_contact_deflection"]
