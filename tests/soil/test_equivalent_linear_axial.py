"""Strain-compatible soil under Model 1 with the thesis's axial DOF (EA set, the preset default):
the fast single-speed ray path against the site-table path, the contact forces against the beam's
equations of motion, and the vertical-only limit."""

import warnings

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.soil.equivalent_linear import (
    RayReceptance,
    contact_forces,
    ledsgaard_model,
    ray_moving_solution,
    site_table_centreline_strains,
    vertical_contact_deflection,
)
from rail_dyn.solvers.grids import transform_profile
from rail_dyn.solvers.moving import load_spectrum_on_grid
from rail_dyn.track.models import THESIS_EA, hysteretic_factor
from rail_dyn.units import kmh_to_ms

SOIL = rd.presets.site("ledsgaard")
TRACK = rd.presets.track("model1")
TRAIN = rd.trains.x2000("axle")


def test_preset_track_has_the_axial_dof():
    assert TRACK.EA == THESIS_EA


def test_contact_forces_satisfy_the_beam_equations():
    """Ledsgaard at 185 km/h on the speed's ray: the vertical and longitudinal contact forces of
    :func:`contact_forces` satisfy the beam's two equations of motion, written here directly —
    vertical (EI k⁴(1 + iα) − mω²)ŵ + q̂_z = P̂, axial (EA k²(1 + iα) − mω²)û + q̂_x = 0, with û
    the soil's surface displacement F_xz q̂_z + F_xx q̂_x — and the soil's vertical flexibility
    ŵ = F_zz q̂_z − F_xz q̂_x; q_x is not small there (> 20 % of q_z). With F_xz = 0 the
    directions decouple: q̂_z = ŵ/F_zz, q̂_x = 0 (the vertical-only contact force)."""
    v = float(kmh_to_ms(185.0))
    rec = RayReceptance(SOIL, TRACK, v, soil_table="full")
    sol, _ = ray_moving_solution(SOIL, TRACK, TRAIN, v, [], soil_table="full")
    k = sol.grid.k
    flex = rec.strip(k)
    P = load_spectrum_on_grid(TRAIN, sol.grid)
    w = sol.H * P
    qz, qx = contact_forces(TRACK, k, v, flex, w)
    live = np.abs(flex.zz) > 0
    omega = -k * v
    f = hysteretic_factor(TRACK.loss, omega)
    u = flex.xz * qz + flex.xx * qx
    vertical = (TRACK.EI * f * k**4 - TRACK.mass * omega**2) * w + qz
    axial = (TRACK.EA * f * k**2 - TRACK.mass * omega**2) * u + qx
    np.testing.assert_allclose(vertical[live], P[live], rtol=0, atol=1e-9 * np.abs(P).max())
    assert np.abs(axial[live]).max() < 1e-9 * np.abs(qx).max()
    np.testing.assert_allclose((flex.zz * qz - flex.xz * qx)[live], w[live], rtol=0,
                               atol=1e-9 * np.abs(w).max())
    Qz, Qx = transform_profile(sol.grid, qz), transform_profile(sol.grid, qx)
    assert np.abs(Qx).max() > 0.2 * np.abs(Qz).max()
    # ŵ_z = F_zz q̂_z, the input of the strain integrals, differs from the rail deflection
    w_z = vertical_contact_deflection(TRACK, k, v, flex, w)
    assert np.abs(w_z - w).max() > 0.05 * np.abs(w).max()

    class NoCoupling:
        zz, xx, xz, k_max = flex.zz, flex.xx, np.zeros_like(flex.zz), flex.k_max

    qz0, qx0 = contact_forces(TRACK, k, v, NoCoupling, w)
    np.testing.assert_allclose(qz0[live], w[live] / flex.zz[live], rtol=1e-12)
    assert np.all(qx0 == 0)


@pytest.mark.parametrize("EA", [None, THESIS_EA])
def test_ray_receptance_matches_the_site_table_with_and_without_ea(EA):
    """The ray's coupled receptance (zz, and xx/xz with EA) against the moving solver's site
    table: peak-to-peak within 0.5 % ("full" steps: the two tables' slowness grids differ by the
    midpoint refinement only) at 70 and 185 km/h."""
    track = rd.EulerBernoulliTrack(EA=EA)
    for kmh in (70.0, 185.0):
        v = float(kmh_to_ms(kmh))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = rd.simulate(SOIL, track, TRAIN, v).peak_to_peak
        sol, _ = ray_moving_solution(SOIL, track, TRAIN, v, [], soil_table="full")
        assert sol.profile.max() - sol.profile.min() == pytest.approx(ref, rel=0.005), kmh


@pytest.mark.parametrize("kmh", [70.0, 200.0])
def test_ea_ray_path_equals_the_site_table_path(kmh):
    """Ledsgaard, X2000, the default (EA-set) Model 1 and the documented curves: the
    strain-compatible state through the speed's ray (the default, what rd.simulate returns)
    against the same iteration with the strains from the site table
    (:func:`site_table_centreline_strains`) and the final solution by the moving solver.

    Tolerances: each iteration stops within ≈ 1 % of its own fixed point (the stopping test)
    and the two routes' strains differ by ≈ 0.1 % (the slowness grids, the strain rows), so the
    moduli agree within 2 %; the peaks within 1 % (≤ 0.5 % between ray and table at the "full"
    steps, plus the moduli's effect). Measured: moduli 0.3 % / 0.4 %, peaks ≤ 0.15 %."""
    v = float(kmh_to_ms(kmh))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ray = ledsgaard_model(TRACK).simulate(SOIL, TRACK, TRAIN, v)
        b = ledsgaard_model(TRACK, strain_function=site_table_centreline_strains).solve(
            SOIL, TRACK, TRAIN, v)
        table = rd.simulate(b.profile, TRACK, TRAIN, v)
    a = ray.meta["equivalent_linear"]
    assert "RayReceptance" in ray.meta["soil_ray"]
    assert a.modulus_ratio.min() < 0.5          # strongly non-linear: the test means something
    np.testing.assert_allclose(a.modulus_ratio, b.modulus_ratio, rtol=0.02)
    for name in ("peak_up", "peak_down", "peak_to_peak"):
        assert getattr(ray, name) == pytest.approx(getattr(table, name), rel=0.01), name


def test_vertical_only_ray_path_equals_the_site_table_path():
    """EA = None (the vertical-only limit): the contact force is ŵ/F_zz (the strain input is
    the rail deflection itself) and the ray path's strain-compatible state equals the
    site-table route's within the tolerances above (70 km/h)."""
    track = rd.EulerBernoulliTrack(EA=None)
    v = float(kmh_to_ms(70.0))
    w = np.array([1.0 + 2.0j, 3.0])
    np.testing.assert_array_equal(
        vertical_contact_deflection(track, np.array([0.1, 0.2]), v, None, w), w)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ray = ledsgaard_model(track).simulate(SOIL, track, TRAIN, v)
        b = ledsgaard_model(track, strain_function=site_table_centreline_strains).solve(
            SOIL, track, TRAIN, v)
        table = rd.simulate(b.profile, track, TRAIN, v)
    a = ray.meta["equivalent_linear"]
    np.testing.assert_allclose(a.modulus_ratio, b.modulus_ratio, rtol=0.02)
    assert ray.peak_to_peak == pytest.approx(table.peak_to_peak, rel=0.01)
