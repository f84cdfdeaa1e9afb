"""The strip sums of a whole kernel table in one compiled call (strip_flexibility's route)
against the per-row calls it replaced and against the weight matrices they stand for."""

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.soil import green
from rail_dyn.soil.strip_sums import segment_weight_stack, strip_sums, table_strip_sums


def _table(profile, coupling="bell", sigma=1.5):
    f = np.linspace(0.5, 30.0, 60)
    wu = 2 * np.pi * f
    k_max = green.cutoff_wavenumber(coupling, sigma)
    s = green._grid(profile, wu, coupling, sigma, k_max, green.default_rel(profile))
    return wu, s, k_max, green.kernel_table(profile, wu, s, coupling, sigma, k_max)


def _per_row(s, wu, row, akx, k_max, tab):
    """strip_flexibility's previous loop: per row the points' sums on its live columns."""
    out = np.zeros((4, akx.size), complex)
    order = np.argsort(row, kind="stable")
    bounds = np.searchsorted(row[order], np.arange(wu.size + 1))
    for m in range(wu.size):
        idx = order[bounds[m]:bounds[m + 1]]
        if idx.size == 0:
            continue
        j0 = max(int(np.searchsorted(s, akx[idx].min() / wu[m], side="right")) - 1, 0)
        j1 = min(int(np.searchsorted(s, k_max / wu[m], side="right")) + 1, s.size)
        cols = slice(j0, j1)
        out[:, idx] = strip_sums(s[cols], akx[idx] / wu[m], tab.zz[m, cols], tab.rr[m, cols],
                                 tab.tt[m, cols], tab.rz[m, cols])
    return out


@pytest.mark.parametrize("site", ["ledsgaard", "peat_over_sand"])
def test_one_call_equals_the_per_row_calls_bit_for_bit(site):
    wu, s, k_max, tab = _table(rd.presets.site(site))
    k = np.linspace(0.04, 4.0, 100)
    K, W = np.meshgrid(k, wu)
    row = np.repeat(np.arange(wu.size), k.size)[::-1].copy()    # rows out of order
    akx = K.ravel()[::-1].copy()
    got = table_strip_sums(s, wu, row, akx, k_max, tab.zz, tab.rr, tab.tt, tab.rz)
    ref = _per_row(s, wu, row, akx, k_max, tab)
    assert np.abs(ref).min() > 0
    assert np.array_equal(got, ref)


def test_strip_sums_equal_the_weight_matrices():
    """Σ_j w_c,j g_c,j with the weight stack (the closed forms, tests/soil/test_green.py)
    and the table rows: the compiled sums written on real and imaginary parts agree to 1e-12
    of the largest term."""
    wu, s, k_max, tab = _table(rd.presets.site("ledsgaard"))
    m = 23
    sig = np.linspace(0.05, 3.9, 40) / wu[m]
    got = strip_sums(s, sig, tab.zz[m], tab.rr[m], tab.tt[m], tab.rz[m])
    w = segment_weight_stack(s, sig)
    for c, g in enumerate((tab.zz[m], tab.rr[m], tab.tt[m], tab.rz[m])):
        ref = w[c] @ g
        scale = (np.abs(w[c]) * np.abs(g)).sum(axis=1)
        assert np.all(np.abs(got[c] - ref) <= 1e-12 * scale)


def test_dispersion_map_equals_its_parts_computed_in_turn():
    """rd.dispersion_map (modes on a worker thread beside the one-call strip sums) against
    its parts called one after the other on this thread: the same magnitude and modal curves,
    bit for bit, on the dashboard's grid and Model 1 (EA: zz, xx and xz all enter |H|)."""
    from rail_dyn.soil.modes import modal_dispersion

    soil = rd.presets.site("ledsgaard")
    track = rd.EulerBernoulliTrack()
    k = np.linspace(0.04, 4.0, 100)
    f = np.linspace(0.5, 30.0, 60)
    m = rd.dispersion_map(soil, track, k=k, f=f)
    K, W = np.meshgrid(k, 2 * np.pi * f)
    flex = green.strip_flexibility(soil, K, W, sigma=track.bell_sigma)
    with np.errstate(divide="ignore", invalid="ignore"):
        H = track.rail_receptance(K, W, flex)
    assert np.array_equal(m.magnitude, np.abs(np.where(np.isfinite(H), H, 0.0)))
    ref_modes = modal_dispersion(soil, np.linspace(0.5, 30.0, 60), n_modes=3)
    assert np.array_equal(m.mode_c, ref_modes, equal_nan=True)
    assert np.isfinite(ref_modes).sum() > 100


def test_the_maps_compiled_calls_release_the_gil():
    """The map's compiled entry points are nogil (the dashboard computes the map beside the
    GIL-bound sweep: a call that kept the GIL would stall it for the call's whole length)."""
    from rail_dyn.soil import kernel, modes, strip_sums

    for fn in (strip_sums._table_strip_sums, modes._search_compiled, kernel._run):
        assert fn.targetoptions.get("nogil") is True, fn
