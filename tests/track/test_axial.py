"""Model 1 with the thesis's axial DOF (EA): the longitudinal motion of the beam coupled to the
soil's longitudinal flexibility (xx) and to the vertical one through xz (Article II's Model 1).

Physics checked: the coupling G_xz of a homogeneous half-space is proportional to (1 − 2ν) in
the static limit (Boussinesq–Cerruti), so EA must hardly matter at ν = 0.49 below the critical
speed, and measurably on Article II's clay (ν = 0.3); on a Winkler bed (no G_xz) it must not
matter at all; the finite and moving solvers agree with and without it.
"""

import warnings

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.soil.winkler import WinklerFoundation
from rail_dyn.track import EulerBernoulliTrack
from rail_dyn.track.models import THESIS_EA

TRAIN = rd.trains.x2000("axle")


def _half_space(nu):
    return rd.SoilProfile([rd.Layer(None, 15e6, nu, 2000.0, 0.045)])


def _change(soil, ratio):
    """p2p(with EA)/p2p(vertical only) − 1 by the moving solver at ratio·c_R."""
    v = ratio * soil.wave_speeds()[-1].cr
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        axial = rd.simulate(soil, EulerBernoulliTrack(EA=THESIS_EA), TRAIN, v)
        vertical = rd.simulate(soil, EulerBernoulliTrack(EA=None), TRAIN, v)
    return axial.peak_to_peak / vertical.peak_to_peak - 1


def test_model1_preset_is_the_thesis_model_with_axial_stiffness():
    assert THESIS_EA == pytest.approx(100e6 * 10.15)
    assert rd.presets.track("model1").EA == THESIS_EA   # the thesis's Model 1 is the default
    assert EulerBernoulliTrack().EA == THESIS_EA
    assert EulerBernoulliTrack(EA=None).EA is None
    from rail_dyn.track.assembly import assemble

    assert assemble(EulerBernoulliTrack(EA=THESIS_EA), 10, 0.67).dofs_per_node == 3
    assert assemble(EulerBernoulliTrack(EA=None), 10, 0.67).dofs_per_node == 2


def test_winkler_bed_decouples_the_axial_dof():
    # a Winkler bed has no xz: the vertical receptance is the vertical-only one, and so is the
    # finite solution (its axial DOF is held by the bed but never loaded)
    kx = np.linspace(-2, 2, 41)
    bed = WinklerFoundation(2e7)
    np.testing.assert_allclose(EulerBernoulliTrack(EA=THESIS_EA).rail_receptance(kx, -30 * kx, bed),
                               EulerBernoulliTrack(EA=None).rail_receptance(kx, -30 * kx, bed))
    from rail_dyn.solvers.finite import simulate_finite

    a = simulate_finite(bed, EulerBernoulliTrack(loss=0.1, EA=THESIS_EA), rd.Train([0.0], [1e5]),
                        30.0, steady_state_check=False)
    b = simulate_finite(bed, EulerBernoulliTrack(loss=0.1, EA=None), rd.Train([0.0], [1e5]), 30.0,
                        steady_state_check=False)
    np.testing.assert_allclose(a.displacement, b.displacement, rtol=0,
                               atol=1e-9 * np.abs(b.displacement).max())


@pytest.mark.parametrize("ratio", [0.3, 0.6, 0.8])
def test_axial_dof_hardly_matters_at_nu_0_49(ratio):
    # measured: −0.01 %, −0.07 %, −0.35 % (at 0.9 c_R, near the critical speed, −1.1 %)
    assert abs(_change(_half_space(0.49), ratio)) < 0.005


def test_axial_dof_stiffens_the_track_on_article_ii_clay():
    # ν = 0.3: the xz coupling lets the beam's axial stiffness carry part of the vertical load.
    # Measured: −0.8 % (0.3 c_R), −1.2 % (0.6 c_R), −2.4 % (0.8 c_R), −4.4 % (0.9 c_R).
    soil = rd.presets.site("homogeneous_clay")
    low, mid, high = (_change(soil, r) for r in (0.3, 0.6, 0.8))
    assert -0.012 < low < -0.004
    assert -0.018 < mid < -0.008
    assert -0.035 < high < -0.015
    assert high < mid < low < 0
