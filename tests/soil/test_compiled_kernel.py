"""The compiled (numba) kernel against the plain-NumPy reference it replaced
(tests/soil/reference_kernel.py)."""

import numpy as np
import pytest
import reference_kernel as ref

import rail_dyn as rd
from rail_dyn.soil.kernel import KERNEL_COUNTER, PARALLEL_MIN_POINTS, surface_flexibility


def _compare(profile, k, w):
    K, W = np.meshgrid(k, w)
    a, b = surface_flexibility(profile, K, W), ref.surface_flexibility(profile, K, W)
    return K, W, a, b


def _profiles():
    top = rd.Layer(30.0, 2e7, 0.3, 1800.0, 0.0)
    base = rd.Layer(None, 2e8, 0.3, 2000.0, 0.02)
    return {"ledsgaard": rd.presets.site("ledsgaard"), "30 m layer": rd.SoilProfile([top, base])}


@pytest.mark.parametrize("name", ["ledsgaard", "30 m layer"])
def test_equals_the_numpy_reference(name):
    """1e-10 relative where the wave basis is well conditioned (|ω| ≥ 0.3·k·c_S,max: every
    pole and branch point of the profile, c ≥ 0.85 c_S,min, lies there); in the quasi-static band
    both kernels lose ~(k c/ω)²·eps to the near-degenerate P/S basis, so there they agree to the
    kernel's documented static-limit accuracy (1e-6)."""
    p = _profiles()[name]
    w = 2 * np.pi * (np.array([100.0, 60.0, 30.0]) if name != "ledsgaard"
                     else np.geomspace(0.05, 100.0, 30))
    K, W, a, b = _compare(p, np.linspace(0.0, 20.0, 1201), w)
    good = np.abs(W) >= 0.3 * K * p.cs_max
    fin = np.isfinite(b.zz)
    # the P-SV flexibility is one 2×2 matrix: its entries' errors relative to its norm (rz, far
    # smaller than zz at long waves and crossing zero, has no meaningful own relative error)
    psv = np.maximum.reduce([np.abs(b.zz), np.abs(b.rr), np.abs(b.rz)])
    for c in ("zz", "rr", "rz", "tt"):
        x, y = getattr(a, c), getattr(b, c)
        assert np.array_equal(np.isfinite(x), np.isfinite(y))
        norm = np.abs(y) if c == "tt" else psv
        rel = (np.abs(x - y)[fin] / norm[fin])
        assert rel[good[fin]].max() < 1e-10, (c, rel[good[fin]].max())
        assert rel.max() < 1e-6, (c, rel.max())


def test_complex_frequency_and_negative_frequency_match_the_reference():
    p = rd.presets.site("peat_over_sand")
    k = np.linspace(0.01, 4.0, 300)
    for w in (25.0 - 0.8j, -60.0 - 2.0j, -40.0):
        a, b = surface_flexibility(p, k, w), ref.surface_flexibility(p, k, w)
        np.testing.assert_allclose(a.zz, b.zz, rtol=1e-10)
        np.testing.assert_allclose(a.tt, b.tt, rtol=1e-10)


def test_counter_counts_points_once_per_call():
    p = rd.presets.site("ledsgaard")
    before, calls = KERNEL_COUNTER.value, KERNEL_COUNTER.calls
    n = PARALLEL_MIN_POINTS + 1
    surface_flexibility(p, np.linspace(0.1, 1, n), 20.0)           # parallel chunks
    surface_flexibility(p, np.linspace(0.1, 1, 10), 20.0)          # one chunk
    assert KERNEL_COUNTER.value - before == n + 10
    assert KERNEL_COUNTER.calls - calls == 2


def test_concurrent_calls_from_threads_agree():
    from concurrent.futures import ThreadPoolExecutor

    p = rd.presets.site("ledsgaard")
    k = np.linspace(0.01, 3.0, 5000)
    expect = surface_flexibility(p, k, 30.0).zz
    with ThreadPoolExecutor(4) as ex:
        got = list(ex.map(lambda _: surface_flexibility(p, k, 30.0).zz, range(8)))
    for g in got:
        np.testing.assert_array_equal(g, expect)


def test_one_compiled_entry_point_serves_every_output_and_size():
    """Flexibilities (one thread and parallel), the stiffness determinant and the fields at depth
    all run through the one driver with one signature: a warm-up compiles everything, and no
    input (read-only, broadcast, tiny or large) triggers a second compilation."""
    from rail_dyn.soil import kernel

    calls = KERNEL_COUNTER.calls
    assert kernel.warm_up() >= 0.0
    assert KERNEL_COUNTER.calls - calls == 1
    p = rd.presets.site("ledsgaard")
    k = np.linspace(0.01, 3.0, 2 * kernel.PARALLEL_MIN_POINTS)
    k.flags.writeable = False
    surface_flexibility(p, k, 30.0)
    surface_flexibility(p, k[:3], np.array([30.0 - 0.5j]))
    rd.soil_displacement(p, k[:5], 30.0, [0.0, 1.0, 9.0])
    kernel.surface_stiffness_determinant(p, k[:4], 30.0)
    assert len(kernel._run.signatures) == 1


def test_one_chunk_and_many_chunks_agree_bitwise():
    """The chunking (one thread below PARALLEL_MIN_POINTS) does not change any value."""
    from rail_dyn.soil import kernel

    p = rd.presets.site("ledsgaard")
    k = np.linspace(0.01, 3.0, kernel.PARALLEL_MIN_POINTS + 1001)
    many = surface_flexibility(p, k, 40.0)
    one = [surface_flexibility(p, k[i:i + 997], 40.0) for i in range(0, k.size, 997)]
    for c in ("zz", "rr", "rz", "tt"):
        np.testing.assert_array_equal(np.concatenate([getattr(o, c) for o in one]),
                                      getattr(many, c))


def test_blocked_exponentials_at_extreme_arguments_match_the_reference():
    """The blocked driver's own exp/cos/sin: phases |Im ν·h| beyond the Cody–Waite range (a
    10 km layer at 100 Hz: libm fallback), decays Re ν·h far beyond the underflow (k h ~ 1e5),
    and a tiny phase, against the NumPy reference (np.exp): 1e-10 where the wave basis is well
    conditioned and the documented 1e-6 in the quasi-static band (as above; the point kernel
    showed the same 7e-10 and 6e-7 there); every point in one block with the ordinary ones."""
    soft = rd.Layer(1.0e4, 2e5, 0.3, 1800.0, 0.02)      # c_S ≈ 6.5 m/s
    thin = rd.Layer(0.05, 2e7, 0.3, 1800.0, 0.05)
    base = rd.Layer(None, 2e8, 0.3, 2000.0, 0.02)
    p = rd.SoilProfile([thin, soft, base])
    k = np.concatenate([np.linspace(1e-4, 1.0, 40), np.geomspace(1.0, 30.0, 40)])
    for w in (2 * np.pi * 100.0, 2 * np.pi * 3.0, 0.5):
        a, b = surface_flexibility(p, k, w), ref.surface_flexibility(p, k, w)
        good = w >= 0.3 * k * p.cs_max
        for c in ("zz", "rr", "tt"):
            x, y = getattr(a, c), getattr(b, c)
            np.testing.assert_allclose(x[good], y[good], rtol=1e-10)
            np.testing.assert_allclose(x, y, rtol=1e-6)
