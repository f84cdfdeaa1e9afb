"""Track models: validation, presets, and the wavenumber form (rail receptance)."""

import math

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.soil.winkler import WinklerFoundation
from rail_dyn.track import EulerBernoulliTrack, Model2Track, Model3Track, TrackInputError
from rail_dyn.track.models import THESIS_EA


def test_presets_hold_data_md_values():
    m1 = rd.presets.track("model1")
    assert (m1.EI, m1.mass, m1.width, m1.loss) == (80e6, 18270.0, 9.0, 0.01)
    assert m1.bell_sigma == pytest.approx(1.5)
    m2 = rd.presets.track("model2")
    assert m2.rail_EI == 6.38e6 and m2.sleeper_kv == 63e9 and m2.spring_kv == 0.38e9
    m3 = rd.presets.track("model3")
    assert (m3.height, m3.top_width, m3.bottom_width) == (1.4, 5.5, 9.0)
    assert m3.emb_area == pytest.approx(10.15)  # the Model 1/2 embankment area
    assert {"model1", "model2", "model3"} <= set(rd.presets.tracks())
    for t in (m1, m2, m3):
        hash(t)


@pytest.mark.parametrize("cls, kwargs, field", [
    (EulerBernoulliTrack, {"EI": -1.0}, "EI"),
    (EulerBernoulliTrack, {"mass": math.nan}, "mass"),
    (EulerBernoulliTrack, {"loss": -0.1}, "loss"),
    (Model2Track, {"sleeper_kv": -5.0}, "sleeper_kv"),
    (Model2Track, {"emb_rho": 0.0}, "emb_rho"),
    (Model3Track, {"bottom_width": 4.0}, "bottom_width"),
    (Model3Track, {"n_layers": 0}, "n_layers"),
    (Model3Track, {"emb_nu": 0.5}, "emb_nu"),
])
def test_bad_tracks_name_the_field(cls, kwargs, field):
    with pytest.raises(TrackInputError) as err:
        cls(**kwargs)
    assert err.value.field == field and field in str(err.value)


def _inverse_ft(H, dk):
    """u(x=0) = (1/2π)∫ H dk on a uniform symmetric grid (H decays fast)."""
    return float(np.real(np.sum(H)) * dk / (2 * np.pi))


def test_model1_static_winkler_point_load_matches_closed_form():
    # Infinite EB beam on Winkler springs under a static point load: w(0) = Pβ/(2k),
    # β = (k/4EI)^{1/4} (DATA.md closed form at α = 0). Numeric inverse FT of H(kx, ω=0).
    EI, k, m = 1e8, 1e7, 1e4
    beam = EulerBernoulliTrack(EI=EI, mass=m, width=3.0)
    kx = np.linspace(-20, 20, 400001)
    H = beam.rail_receptance(kx, 0.0 * kx, WinklerFoundation(k))
    beta = (k / (4 * EI)) ** 0.25
    assert _inverse_ft(H, kx[1] - kx[0]) == pytest.approx(beta / (2 * k), rel=1e-6)


def test_model1_moving_winkler_matches_closed_form():
    # Moving load: ω = −kx·v; deflection under the load Pβ/(2k√(1−α²)) (undamped).
    EI, k, m = 1e8, 1e7, 1e4
    beam = EulerBernoulliTrack(EI=EI, mass=m, width=3.0, loss=0.0)
    kx = np.linspace(-20, 20, 400001)
    v = 50.0
    H = beam.rail_receptance(kx, -kx * v, WinklerFoundation(k))
    assert _inverse_ft(H, kx[1] - kx[0]) == pytest.approx(2.55670e-8, rel=1e-4)


def test_receptance_accepts_strip_flexibility_like_soil():
    class Strip:  # K_soil = 1/zz
        def __init__(self, n):
            self.zz = np.full(n, 1e-7 + 0j)
            self.xx = np.full(n, 2e-7 + 0j)
            self.xz = np.full(n, 0.3e-7j)

    kx = np.linspace(-1, 1, 11)
    beam = EulerBernoulliTrack(EA=None)           # vertical only: K_soil = 1/zz
    np.testing.assert_allclose(beam.rail_receptance(kx, kx * 0, Strip(11)),
                               beam.rail_receptance(kx, kx * 0, WinklerFoundation(1e7)))
    # with the axial DOF the vertical response feels the soil's xz coupling; without it
    # (xz = 0) the two directions decouple and the vertical-only receptance is recovered
    axial = EulerBernoulliTrack(EA=THESIS_EA)
    strip = Strip(11)
    H = axial.rail_receptance(kx, kx * 0, strip)
    assert not np.allclose(H, beam.rail_receptance(kx, kx * 0, strip), rtol=1e-3, atol=0)
    strip.xz = np.zeros(11, complex)
    np.testing.assert_allclose(axial.rail_receptance(kx, kx * 0, strip),
                               beam.rail_receptance(kx, kx * 0, strip), rtol=1e-12)
    for t in (Model2Track(), Model3Track()):
        H = t.rail_receptance(kx, -30 * kx, Strip(11))
        assert np.all(np.isfinite(H)) and H.shape == kx.shape


def test_conjugate_symmetry():
    kx = np.linspace(0.05, 2, 7)
    w = -40 * kx
    for t in (EulerBernoulliTrack(), Model2Track(), Model3Track()):
        Hp = t.rail_receptance(kx, w, WinklerFoundation(2e7))
        Hm = t.rail_receptance(-kx, -w, WinklerFoundation(2e7))
        np.testing.assert_allclose(Hm, np.conj(Hp), rtol=1e-10)


def test_model2_stiff_links_approach_model1_with_summed_mass():
    # Rigid vertical sleepers and ground springs, negligible horizontal ones (so no composite
    # action through the eccentric links): rail + embankment move together vertically and
    # Model 2 = Model 1 with EI_rail + EI_emb and the summed mass (shear made stiff, k_s → ∞).
    m2 = Model2Track(sleeper_kv=1e16, sleeper_kh=1e-3, spring_kv=1e16, spring_kh=1e-3,
                     emb_ks=1e6)
    m1 = EulerBernoulliTrack(EI=m2.rail_EI + m2.emb_EI, mass=m2.rail_mass + m2.emb_mass,
                             loss=0.01)
    kx = np.linspace(-0.3, 0.3, 61)
    for v in (0.0, 30.0):
        soil = WinklerFoundation(3e7)
        np.testing.assert_allclose(m2.rail_receptance(kx, -kx * v, soil),
                                   m1.rail_receptance(kx, -kx * v, soil), rtol=2e-3)


class _VerticalOnlySoil:
    """Strip-flexibility-like soil: vertical stiffness k, (practically) no longitudinal one."""

    def __init__(self, k, n):
        self.zz = np.full(n, 1.0 / k + 0j)
        self.xx = np.full(n, 1e3 + 0j)
        self.xz = np.zeros(n, dtype=complex)


def test_model3_rigid_light_embankment_is_rail_on_soil_at_long_wavelength():
    # A very stiff, light embankment rigidly tied to the rail: at long wavelengths the section
    # moves rigidly (w uniform in depth) and the rail sees the soil spring directly; what the
    # embankment adds is its beam bending stiffness E·I of the trapezoid (ν = 0 so that plane
    # stress is uniaxial) — the semi-analytical continuum must reproduce that beam.
    a, b, h = 5.5, 9.0, 1.4
    E = 1e10
    inertia = h**3 * (a * a + 4 * a * b + b * b) / (36 * (a + b))
    m3 = Model3Track(emb_E=E, emb_nu=0.0, emb_rho=1e-6, sleeper_kv=1e16, sleeper_kh=1e-3,
                     emb_loss=0.0, rail_loss=0.0)
    beam = EulerBernoulliTrack(EI=m3.rail_EI + E * inertia, mass=m3.rail_mass, loss=0.0)
    kx = np.linspace(-0.05, 0.05, 21)
    soil = _VerticalOnlySoil(3e7, kx.size)
    for v in (0.0, 30.0):
        np.testing.assert_allclose(m3.rail_receptance(kx, -kx * v, soil),
                                   beam.rail_receptance(kx, -kx * v, soil), rtol=5e-3)


@pytest.mark.parametrize("EA", [THESIS_EA, None])
def test_model1_strip_receptance_equals_the_inverse_of_its_dynamic_stiffness(EA):
    """The compiled Model 1 receptance on a strip flexibility equals (S⁻¹)₀₀ of
    dynamic_stiffness + soil_stiffness_matrix (numpy.linalg.inv) to 1e-12 relative, for ω of
    both signs and 0; a zero flexibility (rigid soil) gives a non-finite H as NumPy did."""
    from types import SimpleNamespace

    rng = np.random.default_rng(7)
    n = 3000
    kx = rng.uniform(-5.0, 5.0, n)
    omega = -kx * rng.uniform(10.0, 120.0, n)
    omega[:10] = 0.0
    flex = SimpleNamespace(zz=(rng.uniform(1, 2, n) + 1j * rng.uniform(-1, 0, n)) * 1e-8,
                           xx=(rng.uniform(1, 2, n) + 1j * rng.uniform(-1, 0, n)) * 1e-8,
                           xz=(rng.normal(size=n) + 1j * rng.normal(size=n)) * 1e-9)
    beam = EulerBernoulliTrack(EA=EA)
    ref = np.linalg.inv(beam.dynamic_stiffness(kx, omega, flex))[..., 0, 0]
    got = beam.rail_receptance(kx, omega, flex)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=0)
    rigid = SimpleNamespace(zz=np.zeros(4, complex), xx=np.zeros(4, complex),
                            xz=np.zeros(4, complex))
    with np.errstate(all="ignore"):
        assert not np.isfinite(beam.rail_receptance(kx[:4], omega[:4], rigid)).any()


@pytest.mark.parametrize("track", [Model2Track(sleeper_loss=0.1, spring_loss=0.05,
                                                emb_loss=0.04),
                                    Model3Track(sleeper_loss=0.1, emb_loss=0.04, n_layers=3)],
                         ids=["model2", "model3"])
def test_compiled_receptance_equals_its_dynamic_stiffness_solved(track):
    """Models 2 and 3: the compiled receptance (each matrix built from the track's stiffness
    terms) equals (S⁻¹)₀₀ of the NumPy dynamic_stiffness stacks by numpy.linalg.solve
    (LAPACK), on a random strip flexibility and a Winkler bed, for ω of both signs and 0, and
    keeps a 2-D grid's shape. The stacks' condition numbers reach ~1e9 at the longest waves,
    where two elimination orders agree to ~1e-11 (rtol 1e-9). With no soil the track floats
    (k_x = ω = 0 is singular), so there it is compared away from that point. A rigid strip
    (zero flexibility, beyond the coupling cut-off) is NaN in both routes."""
    from types import SimpleNamespace

    rng = np.random.default_rng(11)
    n = 2000
    kx = np.concatenate([rng.uniform(-5.0, 5.0, n - 3), [0.0, 1e-4, -1e-3]])
    omega = -kx * rng.uniform(10.0, 120.0, n)
    omega[:10] = 0.0
    flex = SimpleNamespace(zz=(rng.uniform(1, 2, n) + 1j * rng.uniform(-1, 0, n)) * 1e-8,
                           xx=(rng.uniform(1, 2, n) + 1j * rng.uniform(-1, 0, n)) * 1e-8,
                           xz=(rng.normal(size=n) + 1j * rng.normal(size=n)) * 1e-9)
    away = np.abs(kx) > 0.05
    for soil, where in ((flex, slice(None)), (WinklerFoundation(4e7), slice(None)),
                        (None, away)):
        name = type(soil).__name__
        S = track.dynamic_stiffness(kx[where], omega[where], soil)
        rhs = np.zeros(S.shape[:-1] + (1,), dtype=complex)
        rhs[..., 0, 0] = 1.0
        want = np.linalg.solve(S, rhs)[..., 0, 0]
        got = track.rail_receptance(kx[where], omega[where], soil)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=0, err_msg=name)
    grid = np.broadcast_to(kx[:6], (2, 6))  # a 2-D (speed, kx) grid keeps its shape
    got = track.rail_receptance(grid, -grid * 30.0, WinklerFoundation(4e7))
    assert got.shape == (2, 6)
    np.testing.assert_array_equal(got[1], got[0])
    rigid = SimpleNamespace(zz=np.zeros(4, complex), xx=np.zeros(4, complex),
                            xz=np.zeros(4, complex))
    with np.errstate(all="ignore"):
        assert np.isnan(track.rail_receptance(kx[:4], omega[:4], rigid)).all()
