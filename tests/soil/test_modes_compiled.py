"""The compiled modal search (scan + Chandrupatla in one numba call) against the route it
replaced: the chunked scan with SciPy's vectorised ``find_root`` (kept here as the reference)."""

import numpy as np
import pytest
from scipy.optimize.elementwise import find_root

import rail_dyn as rd
from rail_dyn.soil import kernel, modes
from rail_dyn.soil.modes import SCAN_CHUNK, fundamental_minimum, modal_dispersion, undamped


def _scipy_search(profile, f, n_modes, n_scan=3000, k_max=None, minimum=False):
    """The previous ``modes._search``, verbatim but for names: the scan SCAN_CHUNK points at a
    time for every frequency short of n_modes roots, the sign changes refined together by
    scipy.optimize.elementwise.find_root (xrtol 1e-11), a bracket kept when converged and |det|
    at its root is below both ends."""
    prof = undamped(profile)
    f = np.atleast_1d(np.asarray(f, dtype=float))
    c_hi = prof.layers[-1].cs * (1 - 1e-9)
    c_lo = 0.6 * min(la.cr for la in prof.layers)
    if c_hi <= c_lo:
        return np.full((n_modes, f.size), np.nan)
    c_scan = np.linspace(c_lo, c_hi, n_scan)
    w = 2 * np.pi * f
    out = np.full((n_modes, f.size), np.nan)
    found = np.zeros(f.size, dtype=int)
    active = np.arange(f.size)
    start = 0

    def secular(om, c):
        return kernel.surface_stiffness_determinant(prof, om / np.asarray(c), om).real

    while active.size and start < n_scan - 1:
        stop = min(start + SCAN_CHUNK, n_scan - 1)
        cc = c_scan[start:stop + 1]
        d = secular(w[active, None], cc[None, :])
        jj, ii = np.nonzero(np.sign(d[:, :-1]) * np.sign(d[:, 1:]) < 0)
        if jj.size:
            lo, hi = d[jj, ii], d[jj, ii + 1]
            res = find_root(lambda x, om: secular(om, x), (cc[ii], cc[ii + 1]),
                            args=(w[active[jj]],), tolerances={"xrtol": 1e-11, "xatol": 0.0})
            real = res.success & (np.abs(res.f_x) < np.minimum(np.abs(lo), np.abs(hi)))
            for j, c in zip(jj[real], res.x[real], strict=True):
                col = active[j]
                if found[col] < n_modes:
                    out[found[col], col] = c
                    found[col] += 1
        active = active[found[active] < n_modes]
        start = stop
        if minimum:
            counted = found > 0
            if k_max is not None:
                counted &= w / np.where(counted, out[0], 1.0) <= k_max
            if counted.any():
                break
    return out


def _layers(*rows):
    return rd.SoilProfile([rd.Layer.from_wave_speeds(h, cs, cp, rho, eta)
                           for h, cs, cp, rho, eta in rows])


THREE_LAYER = _layers((2.0, 80, 300, 1700, 0.03), (5.0, 120, 400, 1800, 0.03),
                      (None, 200, 600, 1900, 0.03))
"""Normally dispersive, three media: a fundamental and two higher modes over most of 1–60 Hz."""
INVERSION = _layers((1.5, 150, 500, 1900, 0.03), (4.0, 45, 1400, 1250, 0.02),
                    (6.0, 110, 1450, 1500, 0.04), (None, 180, 1500, 1600, 0.04))
"""Stiff over soft (a crust over a soft buried layer): modes trapped in the soft layer."""
SINGLE_LAYER = _layers((3.0, 60, 200, 1600, 0.03), (None, 160, 500, 1900, 0.03))
"""One layer on a half-space: the clamped layer's resonances are poles of the determinant
(brackets rejected by the |det| test)."""
PROFILES = {"ledsgaard": rd.presets.site("ledsgaard"), "three_layer": THREE_LAYER,
            "inversion": INVERSION, "single_layer": SINGLE_LAYER}


def _assert_same_roots(ours, ref):
    assert np.array_equal(np.isnan(ours), np.isnan(ref)), "a root found by one route only"
    ok = np.isfinite(ref)
    np.testing.assert_allclose(ours[ok], ref[ok], rtol=1e-10, atol=0)


@pytest.mark.parametrize("name", list(PROFILES))
def test_compiled_roots_equal_the_find_root_route(name):
    """Three modes on 0.5–60 Hz: the same NaN positions and every root within 1e-10 relative
    of the find_root route (both iterate Chandrupatla to 1e-11; a root missed, added or of
    another mode differs by ≫ 1e-4)."""
    profile = PROFILES[name]
    f = np.geomspace(0.5, 60.0, 45)
    ours = modal_dispersion(profile, f, n_modes=3)
    ref = _scipy_search(profile, f, 3)
    _assert_same_roots(ours, ref)
    assert np.isfinite(ref[0]).sum() >= 40          # the fundamental is covered
    assert np.isfinite(ref[1:]).sum() >= 20         # and higher modes
    assert np.isnan(ref).any()                      # and the NaN rule (cut-offs)


def test_the_pole_case_rejects_brackets_in_both_routes():
    """The single layer on a half-space has sign changes at poles: both routes reject the
    same brackets (a pole taken for a root would show as an extra root)."""
    prof = undamped(SINGLE_LAYER)
    f = np.geomspace(0.5, 60.0, 45)
    c_scan = np.linspace(0.6 * min(la.cr for la in prof.layers),
                         prof.layers[-1].cs * (1 - 1e-9), 3000)
    w = 2 * np.pi * f
    d = kernel.surface_stiffness_determinant(prof, w[:, None] / c_scan[None, :],
                                             w[:, None]).real
    changes = int((np.sign(d[:, :-1]) * np.sign(d[:, 1:]) < 0).sum())
    ours = modal_dispersion(SINGLE_LAYER, f, n_modes=3000)   # every root of the scan
    assert changes > np.isfinite(ours).sum()                 # some sign changes were poles
    _assert_same_roots(ours[:6], _scipy_search(SINGLE_LAYER, f, 6))


def test_dashboard_map_modes_equal_the_find_root_route():
    """The dashboard's map: the edited Ledsgaard default, 60 frequencies to 30 Hz, 3 modes."""
    from rail_dyn.dashboard.state import DashboardState

    st = DashboardState()
    df = st.site.layers.copy()
    df.loc[1, "cs"] = 44.9
    st.site.layers = df
    f = np.linspace(0.5, 30.0, 60)
    _assert_same_roots(modal_dispersion(st.inputs.soil, f, n_modes=3),
                       _scipy_search(st.inputs.soil, f, 3))


@pytest.mark.parametrize("name", list(PROFILES))
@pytest.mark.parametrize("k_max", [None, 2.0 / 1.5])
def test_fundamental_minimum_equals_the_find_root_route(name, k_max):
    """The early-stopping scan of rd.soil_rayleigh_min: the same roots (and NaNs) per
    frequency as the find_root route with the same stop."""
    profile = PROFILES[name]
    f = np.geomspace(0.5, 60.0, 120)
    ours = modes._search(undamped(profile), f, 1, 3000, k_max=k_max, minimum=True)
    ref = _scipy_search(profile, f, 1, k_max=k_max, minimum=True)
    _assert_same_roots(ours, ref)
    assert np.isfinite(ref).any()
    c = np.where(2 * np.pi * f / ref[0] <= (k_max or np.inf), ref[0], np.nan)
    assert fundamental_minimum(profile, f, k_max=k_max) == np.nanmin(c)


def test_compiled_determinant_equals_the_wrappers():
    """kernel._determinants (the compiled search's secular function) against
    surface_stiffness_determinant on the points of a scan: the same stiffness and pivots from
    the block driver; the last products may round differently (NumPy's SIMD complex multiply),
    so equal to 1e-13 relative — a scan bracket could differ only at a value within that of 0."""
    prof = undamped(rd.presets.site("ledsgaard"))
    w = 2 * np.pi * 17.3
    c = np.linspace(25.0, 120.0, 301)
    k = w / c
    ref = kernel.surface_stiffness_determinant(prof, k, w).real
    h, mu0, nu, rho, eta = kernel._layer_arrays(prof)
    det = np.empty(c.size)
    scratch = np.empty((5, c.size, 1), complex)
    kernel._determinants(k, np.full(c.size, w + 0j), 0, c.size, h, mu0, nu, rho, eta,
                         prof.damping == "hysteretic+viscous", prof.cs_max,
                         kernel.block_work(), scratch, det)
    np.testing.assert_allclose(det, ref, rtol=1e-13, atol=0)
