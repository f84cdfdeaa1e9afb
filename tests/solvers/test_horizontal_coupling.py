"""Independent check of the longitudinal soil coupling of the finite solver.

Second route (reference implementation here; the solver's route is the strip flexibility
integrated over k_y and inverse-FFT'd over k_x, :func:`rail_dyn.soil.green.nodal_flexibility`):
the single-axis Hankel transforms of the kernel's horizontal flexibilities for the seed's
Gaussian bell W(k) = exp(−k²σ²/2), read at a point (x, 0) on the track line. With
û_x = (rr cos²φ + tt sin²φ) q̂_x and û_x = i·rz·cos φ·q̂_z for a wave vector at angle φ to the
track (kernel conventions, :mod:`rail_dyn.soil.kernel`), the angular integrals
∫cos²φ e^{ikx cos φ} dφ = π(J0 − J2), ∫sin²φ e^{ikx cos φ} dφ = π(J0 + J2),
∫cos φ e^{ikx cos φ} dφ = 2πi·J1 give

    G_xx(x) = (1/2π) ∫ W k [rr (J0(kx) − J2(kx)) + tt (J0(kx) + J2(kx))]/2 dk,
    G_xz(x) = −(1/2π) ∫ W k rz J1(kx) dk                       (u_x at +x per unit F_z at 0).
"""

import numpy as np
import pytest
from scipy.special import jv

import rail_dyn as rd
from rail_dyn.soil.table_grids import cutoff_wavenumber

SIGMA = 1.5


def hankel_horizontal(profile, x, omega, sigma=SIGMA, n_k=20001):
    """G_xx(x), G_xz(x) (m/N) by the single-axis Hankel route (module docstring); trapezoidal
    rule on a uniform k grid fine enough for the damped surface-wave poles and for J_n(kx)."""
    k_max = cutoff_wavenumber("bell", sigma)
    k = np.linspace(0.0, k_max, n_k)
    f = rd.surface_flexibility(profile, k[1:], np.full(k.size - 1, omega))
    rr, tt, rz = (np.concatenate([[0.0], getattr(f, c)]) for c in ("rr", "tt", "rz"))
    W = np.exp(-0.5 * (k * sigma) ** 2) * k
    kx = k[None, :] * np.asarray(x)[:, None]
    j0, j1, j2 = jv(0, kx), jv(1, kx), jv(2, kx)
    gxx = np.trapezoid(W * (rr * (j0 - j2) + tt * (j0 + j2)) / 2, k, axis=1) / (2 * np.pi)
    gxz = -np.trapezoid(W * rz * j1, k, axis=1) / (2 * np.pi)
    return gxx, gxz


@pytest.mark.parametrize("site", ["homogeneous_clay", "ledsgaard"])
def test_nodal_xx_and_xz_agree_with_the_hankel_route(site):
    # Frequencies 2, 4 Hz of a T = 0.5 s ladder at the exponential window's decay for that
    # window (the finite solver's own table), coupling points up to 40 m apart.
    from rail_dyn.soil.green import nodal_flexibility
    from rail_dyn.solvers.finite import window_decay

    profile = rd.presets.site(site)
    T, f_max, dx, n = 0.5, 4.0, 0.67, 61
    eps = window_decay(T)
    nodal = nodal_flexibility(profile, n, dx, T, f_max, coupling="bell", sigma=SIGMA, decay=eps)
    x = dx * np.arange(n)
    for m in (1, 2):
        gxx, gxz = hankel_horizontal(profile, x, nodal.omega[m] - 1j * eps)
        scale_xx = np.abs(gxx).max()
        assert np.abs(nodal.xx[m] - gxx).max() < 0.005 * scale_xx
        assert np.abs(nodal.xz[m] - gxz).max() < 0.005 * np.abs(gxz).max()
        # and the coupling is not negligible against the vertical term on this soil
        assert np.abs(gxz).max() > 0.02 * np.abs(nodal.zz[m]).max()
