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
