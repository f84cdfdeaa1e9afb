"""Moving-frame solver on layered soil: critical speed at c_R for a half-space (Dieterman &
Metrikine 1996), the Article II reference cases (DATA.md), grid convergence, table reuse
(no kernel evaluation after the first speed) and the supersonic warning."""

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.cache import CACHE
from rail_dyn.soil.green import KERNEL_COUNTER, strip_flexibility, strip_flexibility_on_ray
from rail_dyn.soil.layers import Layer, SoilProfile
from rail_dyn.solvers import SolverInputError, simulate
from rail_dyn.solvers.moving import MovingSolverWarning
from rail_dyn.sweeps import speed_sweep
from rail_dyn.track import EulerBernoulliTrack, Model2Track, Model3Track
from rail_dyn.trains import Train, x2000

MODEL1 = EulerBernoulliTrack()
X2000 = x2000("axle")
UNIT = Train([0.0], [1e5])


def _daf_at(site, ratios, track=MODEL1, train=X2000):
    soil = rd.presets.site(site)
    cr = soil.layers[-1].cr
    frame = speed_sweep(soil, track, train, np.asarray(ratios) * cr)
    return frame.assign(ratio=frame.speed / cr)


def test_halfspace_stiff_light_beam_critical_speed_at_rayleigh_speed():
    # Dieterman & Metrikine: a light beam on a half-space has one critical speed, at c_R. Their
    # beam is coupled to the surface vertically only (smooth contact): EA=None.
    soil = rd.presets.site("homogeneous_clay")
    cr = soil.layers[0].cr
    beam = EulerBernoulliTrack(EI=1e9, mass=1000.0, EA=None)
    ratios = np.r_[0.1, np.linspace(0.6, 1.3, 36)]
    frame = speed_sweep(soil, beam, UNIT, ratios * cr)
    v_crit = frame.speed[frame.daf.idxmax()]
    assert abs(v_crit / cr - 1.0) < 0.05
    daf = dict(zip(np.round(ratios, 2), frame.daf, strict=True))
    assert daf[0.98] > 1.4 * daf[0.8] > 1.4  # steep rise as v → c_R


@pytest.mark.parametrize("site", ["homogeneous_sand", "homogeneous_clay"])
def test_article2_homogeneous_daf_rises_strongly_between_0_7_and_0_9(site):
    f = _daf_at(site, [0.1, 0.3, 0.5, 0.7, 0.9])
    d = f.daf.to_numpy()
    assert np.all(np.diff(d) > 0)
    # gentle below 0.7 c_R, strong between 0.7 and 0.9 (Article II §3, stated in shape only):
    # the rise 0.7 → 0.9 is > 2.5 × the rise 0.5 → 0.7 (thesis Model 1 with EA: sand 4.2 ×,
    # clay 2.9 ×) and > 20 % (sand +42 %, clay +23 %; vertical-only: +48 %, +27 %: the axial DOF
    # stiffens the track on ν = 0.4 and 0.3 soils, tests/track/test_axial.py)
    assert d[3] - d[2] < (d[4] - d[3]) / 2.5
    assert d[4] > 1.2 * d[3]


ARTICLE2_RATIOS = np.linspace(0.1, 1.0, 7)  # Article II: seven speeds 0.1 … 1.0 c_R(bottom)


def test_article2_peat_over_sand_peaks_near_0_5_to_0_6_cr_sand():
    # On the thesis's seven speeds the DAF peaks at 0.55 c_R(sand). (A fine sweep also shows a
    # narrow resonance at ≈ 0.36 c_R(sand) = 57 m/s, the minimum phase velocity of the coupled
    # track–soil system; the seven-speed grid steps over it — see dispersion.critical_speed.)
    f = _daf_at("peat_over_sand", ARTICLE2_RATIOS)
    peak = f.ratio[f.daf.idxmax()]
    assert 0.5 <= peak <= 0.6
    sand = _daf_at("homogeneous_sand", ARTICLE2_RATIOS[:4]).daf.max()
    assert f.daf.max() > 2 * sand  # "about twice the homogeneous-sand DAF" (or more)


def test_window_and_spacing_convergence_on_ledsgaard():
    soil = rd.presets.site("ledsgaard")
    for v in (70 / 3.6, 200 / 3.6):
        auto = simulate(soil, MODEL1, X2000, v)
        fine = simulate(soil, MODEL1, X2000, v, dx=0.1, window=8000.0)
        assert abs(auto.peak_to_peak / fine.peak_to_peak - 1) < 2e-3
        # the 1/|x| static tail leaves a small uniform offset in the single peaks (grids.py)
        assert abs(auto.peak_down / fine.peak_down - 1) < 5e-3


def test_reuse_no_kernel_evaluation_after_first_speed():
    soil = rd.presets.site("ledsgaard")
    simulate(soil, MODEL1, X2000, 50.0)
    points, computations = KERNEL_COUNTER.value, CACHE.stats()["computations"]
    simulate(soil, MODEL1, X2000, 41.0)                                   # new speed
    simulate(soil, EulerBernoulliTrack(EI=160e6), X2000, 50.0)           # new beam stiffness
    simulate(soil, MODEL1, x2000("bogie"), 50.0)                          # new train
    simulate(soil, Model2Track(), X2000, 50.0)                            # new model (x terms)
    simulate(soil, Model3Track(), X2000, 50.0)
    speed_sweep(soil, MODEL1, X2000, np.linspace(10.0, 80.0, 8))
    assert KERNEL_COUNTER.value == points
    assert CACHE.stats()["computations"] == computations


def test_supersonic_speed_warns_and_records_it():
    soil = SoilProfile([Layer.from_wave_speeds(None, cs=60.0, cp=130.0, rho=1800.0, eta=0.05)])
    with pytest.warns(MovingSolverWarning, match="supersonic"):
        res = simulate(soil, MODEL1, UNIT, 140.0)
    assert any("supersonic" in w for w in res.warnings)
    assert np.isfinite(res.peak_to_peak) and res.peak_to_peak > 0


def test_undamped_soil_at_rayleigh_speed_raises():
    soil = SoilProfile([Layer.from_wave_speeds(None, cs=60.0, cp=200.0, rho=1800.0, eta=0.0)])
    track = EulerBernoulliTrack(loss=0.0)
    slow = simulate(soil, track, UNIT, 0.5 * soil.layers[0].cr)  # subcritical: fine
    assert np.isfinite(slow.peak_to_peak) and slow.peak_to_peak > 0
    with pytest.raises(SolverInputError, match="loss factor") as err:
        simulate(soil, track, UNIT, soil.layers[0].cr)
    assert err.value.field == "speed"


def test_cached_ray_matches_direct_strip_flexibility():
    # the moving solver reads F on the speed line from the cached table (exact product
    # integration at σ = 1/v, linear in log k between the table's ray points); measured against
    # the direct evaluation (kernel calls) around the Ledsgaard critical speed
    soil = rd.presets.site("ledsgaard")
    v = 50.0
    k = np.array([0.05, 0.2, 0.4, 0.5, 0.55, 0.6, 0.8, 1.2, 2.0])
    cached = strip_flexibility_on_ray(soil, v, k, sigma=1.5).zz
    direct = strip_flexibility(soil, k, -k * v, sigma=1.5).zz
    np.testing.assert_allclose(cached, direct, rtol=5e-3)


def test_model2_close_to_model1_and_amplifies_near_critical_speed():
    # Article I: Models 1 and 2 give nearly the same track response at Ledsgaard (the rail and
    # sleepers add little flexibility to the embankment on soft soil)
    soil = rd.presets.site("ledsgaard")
    m1 = speed_sweep(soil, MODEL1, X2000, [70 / 3.6, 175 / 3.6])
    m2 = speed_sweep(soil, Model2Track(), X2000, [70 / 3.6, 175 / 3.6])
    assert m2.peak_to_peak[0] == pytest.approx(m1.peak_to_peak[0], rel=0.05)
    assert m2.daf[1] > 3 and m1.daf[1] > 3
