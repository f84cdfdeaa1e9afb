"""Equivalent-linear (strain-compatible) soil benchmark (issue 13): prints figures, asserts
nothing.

A speed sweep with the strain-compatible iteration at every speed (each speed starts from the
previous speed's moduli), Ledsgaard site, Model 1, X2000 axles, speeds 20–300 km/h; target for
50 speeds ≤ 10 s. Each iteration is a new soil (new moduli), hence a new soil table ("coarse"
inside the iteration) plus the strain integrals at the sublayer depths; the final solution per
speed uses the full table. Prints the sweep, its time, the kernel points and the machine load.

Run: ``.venv/bin/python benchmarks/bench_equivalent_linear.py [n_speeds]`` (default 50).
"""

from __future__ import annotations

import os
import sys
import time
import warnings

import numpy as np


def main(argv: list[str]) -> None:
    import rail_dyn as rd
    from rail_dyn.soil.equivalent_linear import ledsgaard_model
    from rail_dyn.soil.green import KERNEL_COUNTER
    from rail_dyn.units import kmh_to_ms, ms_to_kmh

    warnings.simplefilter("ignore")
    n = int(argv[0]) if argv else 50
    soil = rd.presets.site("ledsgaard")
    track = rd.presets.track("model1")
    train = rd.trains.x2000("axle")
    model = ledsgaard_model(track)
    speeds = kmh_to_ms(np.linspace(20.0, 300.0, n))
    print(f"load before: {os.getloadavg()}")
    points0 = KERNEL_COUNTER.value
    t0 = time.perf_counter()
    table = rd.speed_sweep(soil, track, train, speeds, soil_model=model)
    total = time.perf_counter() - t0
    for row in table.itertuples():
        print(f"  {ms_to_kmh(row.speed):6.1f} km/h: p2p {row.peak_to_peak * 1e3:7.2f} mm, "
              f"DAF {row.daf:5.2f}")
    print(f"{n}-speed strain-compatible sweep (rd.speed_sweep, soil_model=ledsgaard_model): "
          f"{total:.1f} s (target ≤ 10 s for 50), {total / n:.2f} s per speed, "
          f"{KERNEL_COUNTER.value - points0:,} kernel points")
    print(f"load after: {os.getloadavg()}")


if __name__ == "__main__":
    main(sys.argv[1:])
