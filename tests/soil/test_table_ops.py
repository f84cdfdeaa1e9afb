"""The compiled passes over a kernel table (rail_dyn.soil.table_ops) against their NumPy forms:
the boolean-mask table build (bit for bit) and the per-speed matrix-vector product (round-off)."""

import numpy as np
import pytest

from rail_dyn import presets
from rail_dyn.soil import green
from rail_dyn.soil.kernel import surface_flexibility
from rail_dyn.soil.table_ops import live_ends, live_wavenumbers, row_sums
from rail_dyn.track.models import EulerBernoulliTrack

SIGMA = EulerBernoulliTrack().bell_sigma


def _numpy_table(profile, omega, s, coupling, sigma, k_max, omega_eval=None):
    """kernel_table as it was built before table_ops (a boolean mask of the live points)."""
    K = omega[:, None] * s[None, :]
    live = K <= k_max
    w_at = omega if omega_eval is None else omega_eval
    f = surface_flexibility(profile, K[live], np.broadcast_to(w_at[:, None], K.shape)[live])
    wgt = green.coupling_weight(coupling, K[live], sigma)
    out = []
    for name in ("zz", "rr", "tt", "rz"):
        arr = np.zeros(K.shape, dtype=complex)
        arr[live] = getattr(f, name) * wgt
        out.append(arr)
    return out, live


@pytest.mark.parametrize("site, coupling", [("peat_over_sand", "bell"), ("ledsgaard", "width")])
def test_kernel_table_equals_the_boolean_mask_form_bit_for_bit(site, coupling):
    soil = presets.site(site)
    t = green.moving_table(soil, coupling, SIGMA)
    ref, live = _numpy_table(soil, t.omega, t.s, coupling, SIGMA, t.k_max)
    for name, arr in zip(("zz", "rr", "tt", "rz"), ref, strict=True):
        got = getattr(t, name)
        assert got.shape == arr.shape
        assert np.array_equal(got.view(float), arr.view(float)), name
    # the live points are a prefix of every row, of the recorded length
    np.testing.assert_array_equal(t.ends, live.sum(axis=1))
    np.testing.assert_array_equal(live, np.arange(t.s.size)[None, :] < t.ends[:, None])


def test_kernel_table_at_complex_frequencies_equals_the_mask_form():
    """The finite solver's exponential window: the kernel at ω_m − iε on the same points."""
    soil = presets.site("ledsgaard")
    omega = np.geomspace(2 * np.pi * 0.5, 2 * np.pi * 40, 30)
    s = np.geomspace(2e-3, 0.2, 80)
    w_eval = omega - 0.3j
    k_max = 4.0
    t = green.kernel_table(soil, omega, s, "bell", SIGMA, k_max, omega_eval=w_eval)
    ref, _ = _numpy_table(soil, omega, s, "bell", SIGMA, k_max, omega_eval=w_eval)
    for name, arr in zip(("zz", "rr", "tt", "rz"), ref, strict=True):
        assert np.array_equal(getattr(t, name).view(float), arr.view(float)), name


def test_live_prefix_helpers_follow_the_mask():
    omega = np.array([0.5, 1.0, 10.0, 100.0])
    s = np.geomspace(1e-3, 1.0, 50)
    ends = live_ends(omega, s, 3.0)
    np.testing.assert_array_equal(ends, (omega[:, None] * s[None, :] <= 3.0).sum(axis=1))
    K = omega[:, None] * s[None, :]
    np.testing.assert_array_equal(live_wavenumbers(omega, s, ends), K[K <= 3.0])


@pytest.mark.parametrize("speed", [30.0, 80.0, 200.0])
def test_row_sums_equal_the_matrix_vector_product(speed):
    """A speed's ray sums Σ_j g_j w_j (compiled, stopping at each row's live prefix) equal the
    NumPy complex matrix-vector product over all columns to 1e-13 of the largest sum."""
    soil = presets.site("peat_over_sand")
    t = green.moving_table(soil, "bell", SIGMA)
    rv = green.RayValues(t, speed, "bell", SIGMA)
    m, j = min(rv._rows, t.omega.size), rv._col0
    weights = green.segment_weights(t.s[j:], 1.0 / speed)
    for c, w in zip(("zz", "rr", "tt", "rz"), weights, strict=True):
        tab = getattr(t, c)
        ref = tab[:m, j:] @ w.astype(complex)
        got = row_sums(tab, t.live_ends(), j, w, m)
        assert np.abs(got - ref).max() <= 1e-13 * np.abs(ref).max(), c


def test_unprepared_and_batched_ray_values_agree():
    """A speed's strip flexibility from its own ray sums (row_sums) equals the one from the
    batched BLAS products of ray_values_batch to round-off."""
    soil = presets.site("peat_over_sand")
    t = green.moving_table(soil, "bell", SIGMA)
    speed = 57.3
    own = green.RayValues(t, speed, "bell", SIGMA)
    batched = green.RayValues(t, speed, "bell", SIGMA,
                              {c: v[0] for c, v in green.table_products(t, [speed]).items()})
    kx = np.linspace(-3.0, 3.0, 401)
    a, b = own.strip(kx), batched.strip(kx)
    for name in ("zz", "xx", "xz"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.abs(x - y).max() <= 1e-12 * np.abs(y).max(), name
