"""Modal dispersion against the independent package disba (Herrmann's surf96, Dunkin)."""

import numpy as np
import pytest
from disba import PhaseDispersion

import rail_dyn as rd
from rail_dyn.soil.modes import modal_dispersion


def _disba(profile, f, mode):
    lay = profile.layers
    # disba: km, km/s, g/cm³; the half-space thickness is ignored
    vel = np.array([[(la.thickness or 10.0) / 1e3, la.cp / 1e3, la.cs / 1e3, la.rho / 1e3]
                    for la in lay]).T
    pd = PhaseDispersion(*vel, algorithm="dunkin", dc=0.0005)
    out = pd(np.sort(1 / f), mode=mode, wave="rayleigh")
    return 1 / out.period[::-1], out.velocity[::-1] * 1e3


NORMAL = rd.SoilProfile([rd.Layer.from_wave_speeds(2.0, 80, 300, 1700, 0.03),
                         rd.Layer.from_wave_speeds(5.0, 120, 400, 1800, 0.03),
                         rd.Layer.from_wave_speeds(None, 200, 600, 1900, 0.03)])


@pytest.mark.parametrize("profile", [rd.presets.site("ledsgaard"), NORMAL],
                         ids=["ledsgaard", "normally_dispersive"])
def test_fundamental_and_first_higher_mode_agree_with_disba(profile):
    # 2–40 Hz: above ~20 Hz the Ledsgaard fundamental mode is trapped in the soft buried layer,
    # where a secular function built on the condensed surface stiffness loses the root
    f = np.linspace(2.0, 40.0, 20)
    ours = modal_dispersion(profile, f, n_modes=2)
    for mode in (0, 1):
        fd, cd = _disba(profile, f, mode)
        sel = np.isin(np.round(f, 6), np.round(fd, 6))
        np.testing.assert_allclose(ours[mode, sel], cd, rtol=0.01)
        assert np.all(np.isnan(ours[mode, ~sel]))      # no mode where disba has none


def test_ledsgaard_minimum_phase_velocity_matches_data_md():
    c = modal_dispersion(rd.presets.site("ledsgaard"), np.linspace(2, 20, 37))
    assert 44.0 <= np.nanmin(c) <= 47.5          # DATA.md: about 45–47 m/s


def test_homogeneous_halfspace_mode_is_rayleigh_speed():
    p = rd.SoilProfile.homogeneous(1e8, 0.3, 2000.0, 0.05)
    np.testing.assert_allclose(modal_dispersion(p, [1.0, 10.0, 40.0]), p.layers[0].cr, rtol=1e-8)


def test_bad_frequencies():
    with pytest.raises(ValueError):
        modal_dispersion(NORMAL, [0.0, 1.0])


def _scan_then_brent(profile, f, n_modes, n_scan=3000):
    """The previous search, kept as the reference: per frequency a full scan of n_scan phase
    velocities, each sign change refined by scipy's brentq in increasing c, a bracket kept when
    |det| at its root is below both ends, stopping at n_modes roots."""
    from scipy.optimize import brentq

    from rail_dyn.soil.kernel import surface_stiffness_determinant
    from rail_dyn.soil.modes import undamped

    prof = undamped(profile)
    c_scan = np.linspace(0.6 * min(la.cr for la in prof.layers),
                         prof.layers[-1].cs * (1 - 1e-9), n_scan)
    out = np.full((n_modes, f.size), np.nan)
    for j, fj in enumerate(f):
        w = 2 * np.pi * fj

        def sec(c, w=w):
            return surface_stiffness_determinant(prof, w / np.atleast_1d(c), w).real

        d = sec(c_scan)
        roots = []
        for i in np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0):
            c = brentq(lambda x: float(sec(x)[0]), c_scan[i], c_scan[i + 1],
                       xtol=1e-10 * c_scan[i + 1], rtol=1e-12)
            if abs(float(sec(c)[0])) < min(abs(d[i]), abs(d[i + 1])):
                roots.append(c)
            if len(roots) == n_modes:
                break
        out[: len(roots), j] = roots
    return out


@pytest.mark.parametrize("site", ["ledsgaard", "peat_over_sand", "normal"])
def test_chunked_vectorised_search_finds_the_roots_of_the_full_scan(site):
    """The chunked scan with early stop and the vectorised bracket refinement find the same
    modes as a full scan + Brent per frequency: the same NaN pattern, roots within 1e-9
    relative (both refine to ~1e-10; a missed, extra or swapped root differs by ≫ 1e-3)."""
    profile = NORMAL if site == "normal" else rd.presets.site(site)
    f = np.geomspace(0.5, 60.0, 40)
    ours = modal_dispersion(profile, f, n_modes=3)
    ref = _scan_then_brent(profile, f, 3)
    assert np.array_equal(np.isnan(ours), np.isnan(ref))
    assert np.isfinite(ref).sum() > 40      # the comparison covers the higher modes too
    np.testing.assert_allclose(ours, ref, rtol=1e-9)


@pytest.mark.parametrize("site", ["ledsgaard", "peat_over_sand", "peat_over_clay", "normal"])
@pytest.mark.parametrize("k_max", [None, 2.0 / 1.5, 0.5])
def test_fundamental_minimum_equals_the_minimum_of_the_whole_curve(site, k_max):
    """The scan that stops at the first counted root gives the minimum of the whole fundamental
    curve with the same wavenumber filter (rd.soil_rayleigh_min's estimate), to 1e-12."""
    from rail_dyn.soil.modes import fundamental_minimum

    profile = NORMAL if site == "normal" else rd.presets.site(site)
    f = np.geomspace(0.5, 60.0, 120)
    c = modal_dispersion(profile, f)
    if k_max is not None:
        c = np.where(2 * np.pi * f / c <= k_max, c, np.nan)
    assert np.isfinite(c).any()
    assert fundamental_minimum(profile, f, k_max=k_max) == pytest.approx(np.nanmin(c), rel=1e-12)
