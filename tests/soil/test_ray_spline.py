"""The ray spline of RayValues against scipy's CubicSpline (the same not-a-knot spline)."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

import rail_dyn as rd
from rail_dyn.soil import green
from rail_dyn.soil.ray_spline import not_a_knot_spline


@pytest.mark.parametrize("n", [4, 5, 17, 513])
def test_equals_scipy_cubic_spline_on_uneven_complex_data(n):
    rng = np.random.default_rng(n)
    x = np.cumsum(rng.uniform(0.2, 1.0, n))
    y = rng.normal(size=n) + 1j * rng.normal(size=n)
    ref = CubicSpline(x, y, extrapolate=True)
    got = not_a_knot_spline(x, y)
    xe = np.linspace(x[0] - 0.5, x[-1] + 0.5, 2001)     # inside and extrapolated
    np.testing.assert_allclose(got(xe), ref(xe), rtol=0, atol=1e-11 * np.abs(y).max())
    np.testing.assert_allclose(got(x), y, rtol=1e-12)


def test_ray_values_strip_matches_a_scipy_fit_of_the_same_values():
    p = rd.presets.site("peat_over_sand")
    ray = green.ray_values(p, 60.0)
    sp, x_end = ray.spline("zz")
    ref = CubicSpline(sp.x, sp(sp.x), extrapolate=True)
    xe = np.linspace(sp.x[0], x_end, 5000)
    np.testing.assert_allclose(sp(xe), ref(xe), rtol=1e-9, atol=1e-12 * np.abs(ref(xe)).max())



@pytest.mark.parametrize("n, negate", [(3, False), (4, True), (513, False), (513, True)])
def test_strip_values_equal_the_ppoly_evaluation(n, negate):
    """The compiled per-component step of _RayStrip (PPoly at min(ln|k|, x_end), / |k|,
    conjugated for k > 0, negated for xz, zero beyond the cut-off) equals scipy's PPoly and the
    NumPy steps it replaced, to 1e-14 of the largest value; below and beyond the breakpoints."""
    from rail_dyn.soil.ray_spline import strip_values

    rng = np.random.default_rng(n)
    x = np.sort(rng.uniform(-3.0, 2.0, n))
    y = rng.normal(size=n) + 1j * rng.normal(size=n)
    spline = not_a_knot_spline(x, y)
    kx = rng.uniform(-12.0, 12.0, 4001)
    ak = np.maximum(np.abs(kx), np.exp(x[0]))
    lk = np.log(ak)
    pos, beyond = kx > 0, np.abs(kx) > 9.0
    ref = CubicSpline(x, y, extrapolate=True)(np.minimum(lk, x[-1])) / ak
    ref = np.where(pos, np.conj(ref), ref) * (-1 if negate else 1)
    ref[beyond] = 0.0
    got = strip_values(spline, lk, ak, pos, beyond, negate)
    assert got.shape == kx.shape and np.all(got[beyond] == 0)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-14 * np.abs(ref).max())
