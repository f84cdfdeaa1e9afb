"""Ground vibration field (rail_dyn.ground.field): the definition of issue 12 checked against the
moving solver on the centre line, an independent direct 2-D quadrature, the Mach cone of a
homogeneous half-space, the time derivative, symmetry, reuse of the cached soil table and
bad input."""

import math
import warnings

import numpy as np
import pytest
from numpy.polynomial.legendre import leggauss
from scipy.interpolate import CubicSpline
from scipy.signal import hilbert

import rail_dyn as rd
from rail_dyn.ground import GroundInputError, ground_response
from rail_dyn.soil.kernel import KERNEL_COUNTER, surface_flexibility
from rail_dyn.solvers import SolverInputError
from rail_dyn.solvers.moving import MovingSolverWarning
from rail_dyn.track.models import THESIS_EA

CLAY = rd.presets.site("homogeneous_clay")
C_R = CLAY.wave_speeds()[0].cr
MODEL1 = rd.presets.track("model1")
X2000 = rd.trains.x2000("axle")
POINT = rd.Train([0.0], [1e5])


def _quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingSolverWarning)
        return fn(*args, **kwargs)


@pytest.mark.parametrize("ratio", [0.4, 0.9, 1.0, 1.5])
def test_centre_line_with_bell_equals_moving_track_displacement(ratio):
    """Issue 12: at y = 0 with the bell the field is the track's displacement (Model 1), ≤ 0.5 %
    of the peak everywhere on the train and its surroundings."""
    v = ratio * C_R
    res = _quiet(rd.simulate, CLAY, MODEL1, X2000, v)
    keep = (res.profile_x > -400) & (res.profile_x < 100)
    g = _quiet(ground_response, CLAY, MODEL1, X2000, v, x=res.profile_x[keep], y=[0.0])
    w = res.profile[keep]
    assert np.max(np.abs(g.values[0] - w)) <= 5e-3 * np.max(np.abs(w))


def test_model2_centre_line_is_the_soil_dof_displacement():
    """Models 2/3 carry vertical *and* longitudinal contact forces; at y = 0 (bell) the field
    must be the displacement of the embankment's soil DOF, solved here directly from the
    track's dynamic stiffness (S·u = e₀) — the contact force K·u and the longitudinal lateral
    transform G_zx are both exercised."""
    from rail_dyn.soil import green
    from rail_dyn.solvers.grids import transform_profile
    from rail_dyn.solvers.moving import load_spectrum_on_grid

    track = rd.presets.track("model2")
    v = 0.8 * C_R
    g = _quiet(ground_response, CLAY, track, X2000, v, x=np.linspace(-300, 50, 301), y=[0.0])
    assert g.meta["longitudinal_contact"]
    grid = g._pieces.grid
    k = grid.k
    flex = green.strip_flexibility_on_ray(CLAY, v, k, sigma=track.bell_sigma)
    live = flex.zz != 0                                    # F = 0: rigid soil, no motion
    sub = type("Flex", (), {c: getattr(flex, c)[live] for c in ("zz", "xx", "xz")})()
    S = track.dynamic_stiffness(k[live], -k[live] * v, sub)
    rhs = np.zeros(S.shape[:-1] + (1,), complex)
    rhs[..., 0, 0] = 1.0
    u_soil = np.zeros(k.size, complex)
    u_soil[live] = np.linalg.solve(S, rhs)[..., -2, 0]    # downward, per unit rail force
    w = transform_profile(grid, -u_soil * load_spectrum_on_grid(X2000, grid))
    ref = np.interp(g.x, grid.x, w)
    assert np.max(np.abs(g.values[0] - ref)) <= 5e-3 * np.max(np.abs(ref))


def test_field_is_symmetric_in_y():
    y = np.array([-30.0, -10.0, -2.0, 0.0, 2.0, 10.0, 30.0])
    g = _quiet(ground_response, CLAY, MODEL1, X2000, 0.9 * C_R, y=y)
    scale = np.abs(g.values).max()
    assert np.max(np.abs(g.values - g.values[::-1])) <= 1e-10 * scale
    assert g.values.shape == (y.size, 256)


def test_subcritical_amplitude_decreases_monotonically_beyond_the_bell():
    """Homogeneous half-space, v = 0.5 c_R: the quasi-static bowl spreads and decays with the
    distance from the track; beyond the bell (y > 3σ) max|u| must fall strictly with y."""
    y = np.linspace(3 * MODEL1.bell_sigma, 60.0, 40)
    g = _quiet(ground_response, CLAY, MODEL1, X2000, 0.5 * C_R, y=y)
    amp = np.abs(g.values).max(axis=1)
    assert np.all(np.diff(amp) < 0)
    assert amp[-1] < 0.5 * amp[0]


@pytest.mark.parametrize("mach", [1.5, 2.0])
def test_mach_cone_angle_on_homogeneous_half_space(mach):
    """Supersonic load on a homogeneous half-space: the Rayleigh wavefront trails the load at
    the Mach angle θ = arcsin(c_R/v) to the track. Measured from the computed field: the
    position of the envelope maximum (|Hilbert transform| along x) at each y from 10 to 60 m,
    a straight-line fit x_front(y), θ = arctan(1/|dx/dy|); within 2°."""
    v = mach * C_R
    x = np.linspace(-200.0, 20.0, 1101)
    y = np.linspace(10.0, 60.0, 26)
    g = _quiet(ground_response, CLAY, MODEL1, POINT, v, x=x, y=y)
    front = np.array([x[np.argmax(np.abs(hilbert(row)))] for row in g.values])
    slope = np.polyfit(y, front, 1)[0]
    assert slope < 0  # behind the load
    measured = math.degrees(math.atan(1.0 / abs(slope)))
    assert measured == pytest.approx(math.degrees(math.asin(1.0 / mach)), abs=2.0)


def _panels(edges, n=6):
    xg, wg = leggauss(n)
    a, b = edges[:-1, None], edges[1:, None]
    return ((b - a) / 2 * xg + (a + b) / 2).ravel(), ((b - a) / 2 * wg).ravel()


@pytest.mark.parametrize("EA", [THESIS_EA, None], ids=["axial", "vertical"])
def test_field_matches_direct_two_dimensional_quadrature(EA):
    """Independent route: the definition u = −(1/4π²)∫∫ (G_zz q̂_z − G_xz q̂_x) B e^{i(k_x x +
    k_y y)} evaluated by composite Gauss–Legendre in k_x and k_y with the soil kernel called
    directly (no table, no Filon rule, no FFT). Model 1's contact force from its own equations:
    D u + q = P e_z and u = F q at y = 0, so q = (D F + I)⁻¹ P e_z, D = diag(EI(1+iα)k_x⁴ − mω²,
    EA(1+iα)k_x² − mω²) on (w, u) (the vertical-only beam: D and F the zz entries alone), F the
    same quadrature at y = 0 of G_zz, G_xx = rr k_x²/k² + tt k_y²/k², G_xz = i rz k_x/k (the
    rotation of the kernel's P-SV/SH flexibilities). Subcritical (0.8 c_R: no pole on the ray),
    one point load; a long window (8 km) so that the anti-periodic images of the FFT route's
    1/|x| static tail are negligible. Three points within 1 %."""
    track = rd.EulerBernoulliTrack(EA=EA)
    v, P, sigma = 0.8 * C_R, 1e5, track.bell_sigma
    points = [(0.0, 5.0), (-10.0, 10.0), (-30.0, 20.0)]
    k_max = math.sqrt(2 * math.log(1e12)) / sigma
    kx, wx = _panels(np.concatenate([np.geomspace(1e-6, 0.05, 25), np.arange(0.07, k_max, 0.02)]))
    KX, KY, WY, ROW = [], [], [], []
    for i, k in enumerate(kx):
        ky_max = math.sqrt(max(k_max**2 - k * k, 0.0))
        e = np.unique(np.concatenate([[0.0], k * np.geomspace(1e-3, 1, 10),
                                      np.arange(0.0, ky_max, 0.04), [ky_max]]))
        ky, wy = _panels(e[e <= ky_max])
        KX.append(np.full(ky.size, k))
        KY.append(ky)
        WY.append(wy)
        ROW.append(np.full(ky.size, i))
    KX, KY, WY, ROW = (np.concatenate(a) for a in (KX, KY, WY, ROW))
    K = np.hypot(KX, KY)
    flex = surface_flexibility(CLAY, K, -KX * v)
    bell = np.exp(-0.5 * (K * sigma) ** 2)
    G = {"zz": flex.zz * bell, "xx": (flex.rr * KX**2 + flex.tt * KY**2) / K**2 * bell,
         "xz": 1j * flex.rz * KX / K * bell}

    def lateral(c, y):
        c = G[c] * WY * np.cos(KY * y)
        return (np.bincount(ROW, c.real, kx.size) + 1j * np.bincount(ROW, c.imag, kx.size)) / np.pi

    om = -kx * v
    f = 1 + 1j * track.loss * np.sign(om)
    Dw = track.EI * f * kx**4 - track.mass * om**2
    if EA is None:
        q_z, q_x = P / (Dw * lateral("zz", 0.0) + 1.0), 0.0
    else:
        Du = track.EA * f * kx**2 - track.mass * om**2
        zz, xx, xz = lateral("zz", 0.0), lateral("xx", 0.0), lateral("xz", 0.0)
        A = np.empty(kx.shape + (2, 2), dtype=complex)   # D F + I, F = [[zz, −xz], [xz, xx]]
        A[:, 0, 0], A[:, 0, 1] = Dw * zz + 1.0, -Dw * xz
        A[:, 1, 0], A[:, 1, 1] = Du * xz, Du * xx + 1.0
        rhs = np.zeros(kx.shape + (2, 1), dtype=complex)
        rhs[:, 0, 0] = P
        q = np.linalg.solve(A, rhs)[..., 0]
        q_z, q_x = q[:, 0], q[:, 1]
    ys = sorted({p[1] for p in points})
    xs = [p[0] for p in points]
    g = _quiet(ground_response, CLAY, track, rd.Train([0.0], [P]), v, x=xs, y=ys,
               window=8000.0)
    for x, y in points:
        uz = q_z * lateral("zz", y) - q_x * lateral("xz", y)
        direct = -np.real(np.sum(wx * np.exp(1j * kx * x) * uz)) / np.pi
        ours = g.values[ys.index(y), xs.index(x)]
        assert ours == pytest.approx(direct, rel=0.01), (x, y)


@pytest.mark.parametrize("ratio", [0.7, 1.3])
def test_velocity_is_minus_v_times_x_derivative_of_displacement(ratio):
    """Steady state in the train frame: ∂u/∂t at a fixed point = −v ∂u/∂x′. The velocity field
    (spectral derivative) against central differences of the displacement field on a fine x
    grid (Δx = 0.05 m: O(Δx²) error ≪ 1 %); likewise acceleration from velocity."""
    v = ratio * C_R
    x = np.arange(-150.0, 30.0, 0.05)
    y = [0.0, 8.0, 25.0]
    u = _quiet(ground_response, CLAY, MODEL1, X2000, v, x=x, y=y)
    vel = _quiet(ground_response, CLAY, MODEL1, X2000, v, x=x, y=y, quantity="velocity")
    acc = _quiet(ground_response, CLAY, MODEL1, X2000, v, x=x, y=y, quantity="acceleration")
    assert vel.unit == "m/s" and acc.unit == "m/s²"
    for du, f in ((u.values, vel.values), (vel.values, acc.values)):
        fd = -v * np.gradient(du, x, axis=1)
        inner = slice(2, -2)
        err = np.abs(fd[:, inner] - f[:, inner]).max(axis=1)
        assert np.all(err <= 1e-2 * np.abs(f).max(axis=1))


def test_history_at_a_receiver_is_the_field_seen_at_t_equals_minus_x_over_v():
    v = 0.9 * C_R
    g = _quiet(ground_response, CLAY, MODEL1, X2000, v, x=np.linspace(-250, 40, 581),
               y=[12.0], quantity="velocity")
    h = g.history(12.0)
    assert h.quantity == "velocity" and h.unit == "m/s" and np.all(np.diff(h.t) > 0)
    # u(x′ = −v t): the field row at x′ is the history at t = −x′/v
    back = CubicSpline(h.t, h.values)(-g.x / v)
    assert np.max(np.abs(back - g.values[0])) <= 1e-3 * np.abs(g.values[0]).max()
    # PPV of the response = max |history| (full resolution)
    assert g.ppv[0] == pytest.approx(np.abs(h.values).max(), rel=1e-3)
    d = g.history(12.0, quantity="displacement")
    assert d.unit == "m" and np.abs(d.values).max() > 0


def test_new_speed_and_receiver_reuse_the_cached_soil_table():
    """No kernel evaluation for a new speed or receiver once the site's table exists."""
    _quiet(ground_response, CLAY, MODEL1, X2000, 0.6 * C_R, y=[0.0, 10.0])
    before = KERNEL_COUNTER.value
    g = _quiet(ground_response, CLAY, MODEL1, X2000, 1.2 * C_R, y=[3.0, 17.0, 45.0],
               quantity="acceleration")
    g.history(33.0)
    _ = g.ppv
    assert KERNEL_COUNTER.value == before


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs, field", [
    ({"y": [5.0, float("nan")]}, "y"),
    ({"y": []}, "y"),
    ({"x": []}, "x"),
    ({"x": [0.0, float("inf")]}, "x"),
    ({"x": [-1e6, 0.0]}, "x"),
    ({"quantity": "jerk"}, "quantity"),
    ({"coupling": "glue"}, "coupling"),
])
def test_bad_input_names_the_argument(kwargs, field):
    with pytest.raises(GroundInputError) as err:
        ground_response(CLAY, MODEL1, X2000, 30.0, **kwargs)
    assert err.value.field == field and f"'{field}'" in str(err.value)


def test_negative_or_nan_receiver_distance_is_refused():
    g = ground_response(CLAY, MODEL1, X2000, 30.0, y=[0.0])
    for bad in (-5.0, float("nan")):
        with pytest.raises(GroundInputError) as err:
            g.history(bad)
        assert err.value.field == "y"


def test_winkler_bed_and_bad_speed_are_refused():
    with pytest.raises(GroundInputError) as err:
        ground_response(rd.WinklerFoundation(1e7), MODEL1, X2000, 30.0)
    assert err.value.field == "soil"
    with pytest.raises(SolverInputError) as err:
        ground_response(CLAY, MODEL1, X2000, -3.0)
    assert err.value.field == "speed"


def test_undamped_resonance_is_refused_like_the_moving_solver():
    """Undamped soil and track at the Rayleigh speed: the moving solver refuses (singular steady
    state); ground_response raises the same error."""
    undamped = rd.SoilProfile([rd.Layer.from_wave_speeds(None, cs=60.0, cp=200.0, rho=1800.0,
                                                         eta=0.0)])
    track = rd.EulerBernoulliTrack(loss=0.0)
    v = undamped.layers[0].cr
    with pytest.raises(SolverInputError) as ref:
        rd.simulate(undamped, track, POINT, v)
    with pytest.raises(SolverInputError) as err:
        ground_response(undamped, track, POINT, v)
    assert err.value.field == ref.value.field == "speed"
    assert err.value.reason == ref.value.reason


def test_width_load_profile_agrees_between_the_two_soil_tables():
    """The `width` load profile exp(−k_y²σ²/2) equals the bell's exp(−(k_x²+k_y²)σ²/2) times
    exp(+k_x²σ²/2), so U_width(k_x, y) = e^{k_x²σ²/2}·U_bell(k_x, y). The two come from two
    independently built tables (the width table holds G·e^{−k²σ²}); they must agree (0.5 %)
    where both tables are far from their cut-offs."""
    from rail_dyn.ground.lateral import lateral_transfer
    from rail_dyn.soil import green

    sigma, v = MODEL1.bell_sigma, 0.9 * C_R
    kx = np.linspace(0.01, 2.0, 200)
    y = np.array([0.0, 4.0, 15.0])
    bell = lateral_transfer(green.moving_table(CLAY, "bell", sigma), v, kx, y, coupling="bell",
                            sigma=sigma)
    width = lateral_transfer(green.moving_table(CLAY, "width", sigma), v, kx, y,
                             coupling="width", sigma=sigma)
    expected = bell * np.exp(0.5 * (kx * sigma) ** 2)[:, None]
    scale = np.abs(expected).max(axis=0)
    assert np.all(np.abs(width - expected).max(axis=0) <= 5e-3 * scale)


def test_centre_line_on_layered_ledsgaard_equals_moving_track_displacement():
    """The same identity on the five-layer Ledsgaard site near its critical speed (200 km/h)."""
    site = rd.presets.site("ledsgaard")
    v = rd.units.kmh_to_ms(200.0)
    res = _quiet(rd.simulate, site, MODEL1, X2000, v)
    keep = (res.profile_x > -400) & (res.profile_x < 100)
    g = _quiet(ground_response, site, MODEL1, X2000, v, x=res.profile_x[keep], y=[0.0, 15.0])
    w = res.profile[keep]
    assert np.max(np.abs(g.values[0] - w)) <= 5e-3 * np.max(np.abs(w))
    assert np.abs(g.values[1]).max() < 0.5 * np.abs(w).max()
