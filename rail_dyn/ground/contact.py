"""The track–soil contact force of the moving solution, per unit rail force (wavenumber domain).

For a track on the soil's strip flexibility F (rail_dyn.soil.green, downward z), the force per
unit length that the track puts on the soil is q̂(k_x) = T(k_x)·P̂(k_x), P̂ the train's load
spectrum (:func:`rail_dyn.solvers.moving.load_spectrum_on_grid`). The transfer T comes from the
same wavenumber-domain track as the moving solver (docs/ARCHITECTURE.md, track seam):

Every track model gives ``dynamic_stiffness(kx, omega, soil)`` with the soil's stiffness acting
on its last ``track.soil_directions`` DOFs (2: (w_soil, u_soil); 1: w_soil alone, Model 1 with
``EA=None``): solve S·u = e₀ (unit downward rail force) and q̂ = K_soil·û_soil, K_soil the inverse
of [[zz, −xz], [xz, xx]] (or 1/zz vertically only); T_x = 0 without the longitudinal direction.
For Model 1 the soil DOFs are the beam's own (w, u): T_z = H/F_zz in the vertical-only case.

Where the table treats the soil as rigid (beyond the coupling cut-off or f_max: F = 0) the soil
surface does not move and T is returned as 0 (the ground field gets no contribution there).
"""

from __future__ import annotations

import numpy as np

from ..track.models import soil_stiffness_matrix


def contact_transfer(track: object, kx: np.ndarray, omega: np.ndarray,
                     flex: object) -> tuple[np.ndarray, np.ndarray]:
    """(T_z, T_x): vertical and longitudinal soil contact force per unit downward rail force on
    the points (``kx`` rad/m, ``omega`` rad/s), complex, dimensionless; ``flex`` a strip
    flexibility on the same points (attributes ``zz``, ``xx``, ``xz``, m²/N)."""
    kx = np.asarray(kx, dtype=float)
    omega = np.asarray(omega, dtype=float)
    zz = np.asarray(flex.zz, dtype=complex)
    live = zz != 0
    Tz = np.zeros(kx.shape, dtype=complex)
    Tx = np.zeros(kx.shape, dtype=complex)
    if not live.any():
        return Tz, Tx
    sub = _Subset(flex, live)
    S = track.dynamic_stiffness(kx[live], omega[live], sub)
    rhs = np.zeros(S.shape[:-1] + (1,), dtype=complex)
    rhs[..., 0, 0] = 1.0
    u = np.linalg.solve(S, rhs)[..., 0]
    n = track.soil_directions
    K = soil_stiffness_matrix(sub, (int(live.sum()),), n)
    q = np.einsum("...ij,...j->...i", K, u[..., -n:])
    Tz[live] = q[..., 0]
    if n == 2:
        Tx[live] = q[..., 1]
    return Tz, Tx


class _Subset:
    """A strip flexibility restricted to the points where it is not rigid."""

    def __init__(self, flex: object, mask: np.ndarray) -> None:
        self.zz = np.asarray(flex.zz)[mask]
        self.xx = np.asarray(flex.xx)[mask]
        self.xz = np.asarray(flex.xz)[mask]


__all__ = ["contact_transfer"]
