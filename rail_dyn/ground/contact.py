"""The track–soil contact force of the moving solution, per unit rail force (wavenumber domain).

For a track on the soil's strip flexibility F (rail_dyn.soil.green, downward z), the force per
unit length that the track puts on the soil is q̂(k_x) = T(k_x)·P̂(k_x), P̂ the train's load
spectrum (:func:`rail_dyn.solvers.moving.load_spectrum_on_grid`). The transfer T comes from the
same wavenumber-domain track as the moving solver (docs/ARCHITECTURE.md, track seam):

- Model 1 (one beam on the soil, only ``rail_receptance``): the soil under the beam moves with
  the beam, û = H·P̂, so the soil reaction is q̂_z = û/F_zz: T_z = H/F_zz, T_x = 0.
- Models 2 and 3 (``dynamic_stiffness(kx, omega, soil)``, the soil's 2×2 stiffness acting on the
  last two DOFs (w_soil, u_soil)): solve S·u = e₀ (unit downward rail force) and
  (q̂_z, q̂_x) = K_soil·(û_z, û_x)_soil, K_soil the inverse of [[zz, −xz], [xz, xx]].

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
    # Model 1 without its axial DOF (EA None) has no 2×2 form: the vertical route
    if not hasattr(track, "dynamic_stiffness") or getattr(track, "EA", 0.0) is None:
        # (F = 0 where the soil is rigid: 1/F overflows there, and those points are not used)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            H = np.asarray(track.rail_receptance(kx, omega, flex), dtype=complex)
        Tz[live] = H[live] / zz[live]
        return Tz, Tx
    sub = _Subset(flex, live)
    S = track.dynamic_stiffness(kx[live], omega[live], sub)
    rhs = np.zeros(S.shape[:-1] + (1,), dtype=complex)
    rhs[..., 0, 0] = 1.0
    u = np.linalg.solve(S, rhs)[..., 0]
    K = soil_stiffness_matrix(sub, (int(live.sum()),))
    q = np.einsum("...ij,...j->...i", K, u[..., -2:])
    Tz[live] = q[..., 0]
    Tx[live] = q[..., 1]
    return Tz, Tx


class _Subset:
    """A strip flexibility restricted to the points where it is not rigid."""

    def __init__(self, flex: object, mask: np.ndarray) -> None:
        self.zz = np.asarray(flex.zz)[mask]
        self.xx = np.asarray(flex.xx)[mask]
        self.xz = np.asarray(flex.xz)[mask]


__all__ = ["contact_transfer"]
