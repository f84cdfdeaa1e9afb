"""``rail-dyn ground scenario.toml --y 0,5,10,20,40 [--out DIR] [--quantity Q]``: for each
speed of the scenario, the receiver table (CSV: PPV, MTVV, peaks, loudest band), the
one-third-octave band spectra (CSV, long format) and a summary PNG of the surface field.

Files (SI units in the column names): ``OUT/<v>kmh_receivers.csv``, ``OUT/<v>kmh_bands.csv``,
``OUT/<v>kmh_ground.png``. The field is the moving (steady-state) solution whatever the
scenario's solver; its ``coupling``, ``f_max`` and the moving grid options are used.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from .field import DEFAULT_AHEAD, DEFAULT_BEHIND, GroundInputError, ground_response
from .figures import save_summary_png
from .receivers import receiver_spectra, receiver_table

GRID_OPTIONS = ("n_k", "window", "dx")
IMAGE_NX, IMAGE_NY = 256, 64


def parse_distances(text: str) -> list[float]:
    """``"0,5,10,20,40"`` → receiver distances in m (≥ 0, finite); GroundInputError('--y')."""
    try:
        vals = [float(p) for p in str(text).split(",") if p.strip()]
    except ValueError:
        raise GroundInputError(f"{text!r}: use D1,D2,... in m", field="--y") from None
    if not vals:
        raise GroundInputError(f"{text!r}: no distance given", field="--y")
    bad = [v for v in vals if not math.isfinite(v) or v < 0]
    if bad:
        raise GroundInputError(f"{text!r}: distances must be finite and >= 0 m, got {bad[0]:g}",
                               field="--y")
    return vals


def run_ground(scenario_path: str | Path, distances_text: str, out: str | Path,
               quantity: str = "displacement") -> list[Path]:
    """Run the command (module docstring); returns the files written, prints one line a speed."""
    from .. import scenario as sc
    from ..units import ms_to_kmh

    distances = parse_distances(distances_text)
    s = sc.load(scenario_path)
    soil, track, train = s.build()
    kw = s.solver.kwargs()
    options = {"coupling": kw.get("coupling", "bell"), "f_max": kw.get("f_max")}
    options.update({k: kw[k] for k in GRID_OPTIONS if k in kw})
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    y_max = max(max(distances), 10.0)
    x = np.linspace(-train.length - DEFAULT_BEHIND, DEFAULT_AHEAD, IMAGE_NX)
    y = np.linspace(0.0, y_max, IMAGE_NY)
    written = []
    for v in s.speeds:
        tag = f"{ms_to_kmh(v):.0f}kmh"
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            g = ground_response(soil, track, train, v, x=x, y=y, quantity=quantity, **options)
        table = receiver_table(g, distances)
        bands = receiver_spectra(g, distances)
        table.insert(0, "speed_km_h", ms_to_kmh(v))
        paths = [out / f"{tag}_receivers.csv", out / f"{tag}_bands.csv", out / f"{tag}_ground.png"]
        table.to_csv(paths[0], index=False)
        bands.to_csv(paths[1], index=False)
        save_summary_png(g, soil, table, distances, paths[2])
        written.extend(paths)
        ppv = ", ".join(f"{d:g} m: {p * 1e3:.3g}" for d, p in zip(table["y_m"], table["ppv_m_s"],
                                                                   strict=True))
        print(f"{ms_to_kmh(v):7.1f} km/h  PPV (mm/s) {ppv}  → {out / tag}_*")
        for w in caught:
            print(f"    warning: {w.message}")
    return written


__all__ = ["parse_distances", "run_ground"]
