"""Element matrices against textbook matrices, rigid-body modes, patch test and closed-form
eigenfrequencies."""

import numpy as np
import pytest
from scipy.linalg import eigh

from rail_dyn.track import elements as el


def _sym_psd(K):
    np.testing.assert_allclose(K, K.T, atol=1e-9 * np.abs(K).max())
    assert np.linalg.eigvalsh(K).min() > -1e-9 * np.abs(K).max()


def test_euler_bernoulli_textbook_and_rigid_modes():
    K, M = el.euler_bernoulli_beam(2.0, 3.0, 1.0)
    assert K[0, 0] == 24.0 and K[1, 1] == 8.0 and K[1, 3] == 4.0
    assert M[0, 0] == pytest.approx(3 * 156 / 420) and M[0, 3] == pytest.approx(-3 * 13 / 420)
    L = 0.7
    K, M = el.euler_bernoulli_beam(5e6, 60.0, L)
    for mode in (np.array([1, 0, 1, 0.0]), np.array([0, 1, L, 1.0])):  # translation, rotation
        assert np.linalg.norm(K @ mode) < 1e-9 * np.abs(K).max()
    _sym_psd(K)
    _sym_psd(M)
    # total mass: a unit translation carries m·L of kinetic "mass"
    t = np.array([1, 0, 1, 0.0])
    assert t @ M @ t == pytest.approx(60.0 * L)


def test_timoshenko_reduces_to_euler_bernoulli_and_is_exact_statically():
    L, EI = 0.67, 8e7
    Kt, Mt = el.timoshenko_beam(EI, 1e16, 18270.0, 0.0, L)
    Ke, Me = el.euler_bernoulli_beam(EI, 18270.0, L)
    np.testing.assert_allclose(Kt, Ke, rtol=1e-6)
    np.testing.assert_allclose(Mt, Me, rtol=1e-6, atol=1e-9)
    # cantilever tip deflection under a tip load, one element: PL³/3EI + PL/GAs (exact)
    GAs = 3e8
    K, _ = el.timoshenko_beam(EI, GAs, 1.0, 0.0, 5.0)
    tip = np.linalg.solve(K[2:, 2:], [1.0, 0.0])[0]
    assert tip == pytest.approx(5.0**3 / (3 * EI) + 5.0 / GAs, rel=1e-12)
    for mode in (np.array([1, 0, 1, 0.0]), np.array([0, 1, 5.0, 1.0])):
        assert np.linalg.norm(K @ mode) < 1e-9 * np.abs(K).max()
    _sym_psd(K)


def test_bar_and_spring():
    K, M = el.bar(2.0, 3.0, 0.5)
    np.testing.assert_allclose(K, [[4, -4], [-4, 4]])
    np.testing.assert_allclose(M, 3 * 0.5 / 6 * np.array([[2, 1], [1, 2]]))
    np.testing.assert_allclose(el.spring(5.0) @ [1, 1], [0, 0])


def _assemble_beam(n, L, elem):
    Kg = np.zeros((2 * n + 2, 2 * n + 2))
    Mg = np.zeros_like(Kg)
    K, M = elem(L / n)
    for e in range(n):
        s = slice(2 * e, 2 * e + 4)
        Kg[s, s] += K
        Mg[s, s] += M
    return Kg, Mg


def test_cantilever_eigenfrequencies_euler_bernoulli():
    # ω_n = (β_n L)² √(EI/(m L⁴)), β₁L = 1.875104, β₂L = 4.694091 (clamped–free).
    EI, m, L = 2e6, 50.0, 10.0
    Kg, Mg = _assemble_beam(20, L, lambda h: el.euler_bernoulli_beam(EI, m, h))
    w = np.sqrt(eigh(Kg[2:, 2:], Mg[2:, 2:], eigvals_only=True)[:2])
    ref = np.array([1.875104, 4.694091]) ** 2 * np.sqrt(EI / (m * L**4))
    np.testing.assert_allclose(w, ref, rtol=1e-5)


def _ss_timoshenko_frequencies(n_el, EI, GAs, rhoA, rhoI, L):
    Kg, Mg = _assemble_beam(n_el, L, lambda h: el.timoshenko_beam(EI, GAs, rhoA, rhoI, h))
    free = [i for i in range(2 * n_el + 2) if i not in (0, 2 * n_el)]  # w = 0 at both ends
    return np.sqrt(eigh(Kg[np.ix_(free, free)], Mg[np.ix_(free, free)], eigvals_only=True)[:3])


def test_simply_supported_timoshenko_eigenfrequencies():
    # Thick beam, simply supported: mode n with k = nπ/L solves (Timoshenko 1921)
    # (ρI·ρA/GAs)ω⁴ − (ρA + ρI k² + EI ρA k²/GAs)ω² + EI k⁴ = 0 (lower root).
    # Fine IIE elements are shear-dominated (Φ ≫ 1) and converge at O(h²): measure the rate.
    EI, GAs, rhoA, rhoI, L = 8e7, 1e8, 18270.0, 1800.0 * 0.8, 6.0
    ref = []
    for n in (1, 2, 3):
        k = n * np.pi / L
        a, b, c = rhoI * rhoA / GAs, -(rhoA + rhoI * k**2 + EI * rhoA * k**2 / GAs), EI * k**4
        ref.append(np.sqrt((-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)))
        # shear deformation matters here (an EB element could not pass)
        assert ref[-1] < 0.97 * np.sqrt(EI * k**4 / rhoA)
    ref = np.array(ref)
    e20 = np.abs(_ss_timoshenko_frequencies(20, EI, GAs, rhoA, rhoI, L) / ref - 1)
    e40 = np.abs(_ss_timoshenko_frequencies(40, EI, GAs, rhoA, rhoI, L) / ref - 1)
    assert np.all(e40 < 2e-3)
    rate = np.log2(e20 / e40)
    assert np.all(rate > 1.8), rate


def _quad():
    x = np.array([0.0, 0.8, 0.9, -0.1])
    z = np.array([0.0, 0.1, 0.7, 0.6])
    return x, z


def test_quad_rigid_body_modes_and_psd():
    x, z = _quad()
    K, M = el.plane_stress_quad(x, z, [9.0, 9.0, 8.0, 8.0], 1e8, 0.3, 1800.0)
    rigid = [np.tile([1.0, 0.0], 4), np.tile([0.0, 1.0], 4),
             np.ravel(np.column_stack([-z, x]))]  # rotation: u = −z, w = x
    for r in rigid:
        assert np.linalg.norm(K @ r) < 1e-8 * np.abs(K).max()
    assert np.sum(np.abs(np.linalg.eigvalsh(K)) < 1e-8 * np.abs(K).max()) == 3
    _sym_psd(K)
    _sym_psd(M)
    # mass: ∫ρ t dA with t bilinear
    ones = np.tile([1.0, 0.0], 4)
    area_t = ones @ M @ ones / 1800.0
    Kr, Mr = el.plane_stress_quad([0, 1, 1, 0], [0, 0, 2, 2], [9, 9, 5, 5], 1.0, 0.0, 1.0)
    assert np.tile([1.0, 0.0], 4) @ Mr @ np.tile([1.0, 0.0], 4) == pytest.approx(14.0)
    assert area_t > 0


def test_quad_patch_test_constant_strain():
    # Patch of 4 distorted quads in a unit square, constant thickness; impose the boundary
    # displacements of a linear field: the interior node must reproduce it exactly.
    pts = np.array([[0, 0], [0.5, 0], [1, 0], [0, 0.5], [0.55, 0.4], [1, 0.5],
                    [0, 1], [0.5, 1], [1, 1.0]])
    quads = [(0, 1, 4, 3), (1, 2, 5, 4), (3, 4, 7, 6), (4, 5, 8, 7)]
    K = np.zeros((18, 18))
    for q in quads:
        ke, _ = el.plane_stress_quad(pts[list(q), 0], pts[list(q), 1], 0.3, 2e8, 0.25, 1.0)
        dofs = np.ravel([[2 * i, 2 * i + 1] for i in q])
        K[np.ix_(dofs, dofs)] += ke
    u_exact = np.ravel(np.column_stack([1e-3 * pts[:, 0] + 2e-3 * pts[:, 1],
                                        -5e-4 * pts[:, 0] + 3e-3 * pts[:, 1]]))
    free = [8, 9]
    fixed = [i for i in range(18) if i not in free]
    u = u_exact.copy()
    u[free] = np.linalg.solve(K[np.ix_(free, free)], -K[np.ix_(free, fixed)] @ u_exact[fixed])
    np.testing.assert_allclose(u, u_exact, rtol=1e-10, atol=1e-14)


def test_depth_element_matches_quad_for_long_waves():
    # The k_x depth element is the continuum with exact harmonic x-variation: at k_x = 0 it
    # must equal the quad mesh's response to x-uniform fields (column sums of the quad).
    K0, M0 = el.plane_stress_layer_kx(0.0, 0.35, 5.5, 6.4, 1e8, 0.3, 1800.0)
    dx = 0.67
    Kq, Mq = el.plane_stress_quad([0, dx, dx, 0], [0, 0, 0.35, 0.35], [5.5, 5.5, 6.4, 6.4],
                                  1e8, 0.3, 1800.0)
    # quad nodes 0, 1 are the top row (z = 0), 2, 3 the bottom; an x-uniform field has the same
    # u, w at both nodes of a row. Map depth DOFs (w_top, u_top, w_bot, u_bot) → quad DOFs.
    T = np.zeros((8, 4))
    for node, row in ((0, 0), (1, 0), (2, 1), (3, 1)):
        T[2 * node + 1, 2 * row] = 1.0   # w
        T[2 * node, 2 * row + 1] = 1.0   # u
    np.testing.assert_allclose(T.T @ Kq @ T / dx, K0.real, rtol=1e-10, atol=1e-6)
    np.testing.assert_allclose(T.T @ Mq @ T / dx, M0, rtol=1e-10)
    K1, _ = el.plane_stress_layer_kx(np.array([0.3]), 0.35, 5.5, 6.4, 1e8, 0.3, 1800.0)
    np.testing.assert_allclose(K1[0], K1[0].conj().T)
    assert np.linalg.eigvalsh(K1[0]).min() > 0


def _cantilever_tip(n_len: int, n_depth: int, aspect: float, incompatible: bool) -> float:
    """Tip deflection / Euler–Bernoulli PL³/(3EI) of a plane-stress cantilever (L = aspect·h),
    clamped at x = 0 (u = w = 0 on the whole root section), tip load P shared by the tip nodes
    as the consistent (linear-element) resultant of a uniform shear traction."""
    E, nu, h, th, P = 2e8, 0.3, 1.0, 0.5, 1e3
    L = aspect * h
    xs = np.linspace(0, L, n_len + 1)
    zs = np.linspace(0, h, n_depth + 1)
    nid = lambda i, j: i * (n_depth + 1) + j  # noqa: E731
    n = 2 * (n_len + 1) * (n_depth + 1)
    K = np.zeros((n, n))
    for i in range(n_len):
        for j in range(n_depth):
            c = [nid(i, j), nid(i + 1, j), nid(i + 1, j + 1), nid(i, j + 1)]
            ke, _ = el.plane_stress_quad(xs[[i, i + 1, i + 1, i]], zs[[j, j, j + 1, j + 1]], th,
                                         E, nu, 1.0, incompatible_modes=incompatible)
            dofs = np.ravel([[2 * k, 2 * k + 1] for k in c])
            K[np.ix_(dofs, dofs)] += ke
    f = np.zeros(n)
    share = np.full(n_depth + 1, 1.0 / n_depth)
    share[[0, -1]] *= 0.5
    for j in range(n_depth + 1):
        f[2 * nid(n_len, j) + 1] = P * share[j]
    fixed = np.ravel([[2 * nid(0, j), 2 * nid(0, j) + 1] for j in range(n_depth + 1)])
    free = np.setdiff1d(np.arange(n), fixed)
    u = np.zeros(n)
    u[free] = np.linalg.solve(K[np.ix_(free, free)], f[free])
    tip = u[[2 * nid(n_len, j) + 1 for j in range(n_depth + 1)]].mean()
    inertia = th * h**3 / 12
    return tip / (P * L**3 / (3 * E * inertia))


def test_slender_cantilever_in_plane_stress_converges_to_euler_bernoulli():
    # Aspect ratio 20, 2 elements through the depth. Euler–Bernoulli PL³/(3EI); Timoshenko's
    # shear deflection adds 3EI/(k_s G A L²) = 0.2 % at this slenderness, the clamped root
    # section (no warping) takes a little away. Incompatible modes (Q6): within 2 % with
    # square elements and with elements 4 times longer than deep; the bilinear element locks.
    for n_len in (40, 10):
        assert _cantilever_tip(n_len, 2, 20.0, True) == pytest.approx(1.0, abs=0.02)
    # convergence: refining along the length only moves the answer within the 2 %
    fine, coarse = _cantilever_tip(80, 2, 20.0, True), _cantilever_tip(20, 2, 20.0, True)
    assert abs(fine - coarse) < 0.01
    # the bilinear element (shear locking): far too stiff with elongated elements
    assert _cantilever_tip(10, 2, 20.0, False) < 0.45      # measured 0.39
    assert _cantilever_tip(40, 2, 20.0, False) < 0.9       # measured 0.89


def test_incompatible_modes_leave_constant_strain_untouched_with_tapered_thickness():
    # The patch test above (constant thickness) runs with the incompatible modes (the default).
    # With a thickness varying in z (the embankment's trapezoid) constant stress needs body
    # forces, so the check is element-wise: the modes are orthogonal to constant stress
    # (∫ B_i t dA = 0), hence a linear displacement field excites none of them and Q6 and the
    # bilinear element give the same nodal forces for it; for bending they differ.
    x, z = _quad()
    t = 5.5 + 3.5 * z
    q6, _ = el.plane_stress_quad(x, z, t, 2e8, 0.25, 1.0)
    q4, _ = el.plane_stress_quad(x, z, t, 2e8, 0.25, 1.0, incompatible_modes=False)
    lin = np.ravel(np.column_stack([1e-3 * x + 2e-3 * z, -5e-4 * x + 3e-3 * z]))
    np.testing.assert_allclose(q6 @ lin, q4 @ lin, rtol=1e-10, atol=1e-10 * np.abs(q4 @ lin).max())
    bend = np.ravel(np.column_stack([-(z - z.mean()) * x, 0.5 * x**2]))
    assert bend @ q6 @ bend < 0.9 * (bend @ q4 @ bend)
