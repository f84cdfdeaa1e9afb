"""PNG summary of a ground-vibration run, drawn with matplotlib (the CLI's figures).

One fixed-size figure (12 × 9 in, 100 dpi): the surface field in the train frame mirrored to
−y … y (diverging colour map symmetric about 0, axles as markers, the Mach lines arcsin(c/v) of
:func:`rail_dyn.ground.field.mach_angles`), the vertical velocity histories at the receivers,
and PPV versus distance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from .field import GroundResponse, mach_angles

FIGSIZE = (12.0, 9.0)
DPI = 100


def mirrored(response: GroundResponse) -> tuple[np.ndarray, np.ndarray]:
    """(y, values) extended to negative y by the field's symmetry (y ≥ 0 rows mirrored)."""
    y = np.asarray(response.y)
    keep = y >= 0
    yp, vp = y[keep], response.values[keep]
    order = np.argsort(yp)
    yp, vp = yp[order], vp[order]
    neg = yp > 0
    return (np.concatenate([-yp[neg][::-1], yp]),
            np.concatenate([vp[neg][::-1], vp], axis=0))


def save_summary_png(response: GroundResponse, soil: object, table: pd.DataFrame,
                     distances: Sequence[float], path: str | Path) -> Path:
    """Write the summary figure of ``response`` (field), ``table`` (receiver_table) to ``path``."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    from ..units import ms_to_kmh

    path = Path(path)
    fig = plt.figure(figsize=FIGSIZE, dpi=DPI)
    grid = fig.add_gridspec(2, 2, height_ratios=(1.1, 1.0))
    ax = fig.add_subplot(grid[0, :])
    y, vals = mirrored(response)
    scale = float(np.abs(vals).max()) or 1.0
    im = ax.pcolormesh(response.x, y, vals, cmap="RdBu_r", vmin=-scale, vmax=scale,
                       shading="auto")
    fig.colorbar(im, ax=ax, label=f"{response.quantity} ({response.unit}, upward +)")
    axles = -np.asarray(response.train.positions, dtype=float)
    ax.plot(axles, np.zeros_like(axles), "k.", markersize=4, label="axles")
    y_max = float(np.abs(y).max())
    for label, c, theta in mach_angles(soil, response.speed):
        xs = -y_max / math.tan(theta)
        ax.plot([0.0, xs], [0.0, y_max], "--", lw=1, label=f"{label}: arcsin({c:.0f}/v) = "
                f"{math.degrees(theta):.1f}°")
        ax.plot([0.0, xs], [0.0, -y_max], "--", lw=1, color=ax.lines[-1].get_color())
    ax.set_xlim(response.x.min(), response.x.max())
    ax.set_ylim(-y_max, y_max)
    ax.set_xlabel("x in the train frame (m; leading axle at 0, moving towards +x)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"Surface field at {ms_to_kmh(response.speed):.0f} km/h")
    ax.legend(loc="lower left", fontsize=8)
    axh = fig.add_subplot(grid[1, 0])
    for d in distances:
        h = response.history(float(d), quantity="velocity")
        axh.plot(h.t, h.values * 1e3, lw=0.8, label=f"y = {d:g} m")
    axh.set_xlim(-2.0, response.train.length / response.speed + 4.0)
    axh.set_xlabel("t (s; leading axle at t = 0)")
    axh.set_ylabel("vertical velocity (mm/s)")
    axh.legend(fontsize=8)
    axp = fig.add_subplot(grid[1, 1])
    axp.semilogy(table["y_m"], table["ppv_m_s"] * 1e3, "o-", label="PPV")
    axp.semilogy(table["y_m"], table["mtvv_m_s"] * 1e3, "s--", label="max 1 s running RMS")
    axp.set_xlabel("distance from the centre line (m)")
    axp.set_ylabel("vertical velocity (mm/s)")
    axp.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


__all__ = ["DPI", "FIGSIZE", "mirrored", "save_summary_png"]
