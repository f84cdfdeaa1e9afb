"""Ground-vibration benchmark (issue 12): prints figures, asserts nothing.

With the soil table cached (Ledsgaard, bell, Model 1, X2000 axle loads):
1. a 256 × 128 (x × y) surface field for one speed (target ≤ 0.5 s), at a subcritical,
   a near-critical and a supersonic speed;
2. one receiver history at full resolution (target ≤ 50 ms);
3. a five-receiver table (PPV, MTVV, band spectra) for one speed.

Kernel points are counted to show that nothing after the table touches the soil kernel.
Run: ``.venv/bin/python benchmarks/bench_ground.py`` (report ``uptime`` beside the figures).
"""

from __future__ import annotations

import os
import statistics
import time
import warnings
from collections.abc import Callable

import numpy as np


def _best(fn: Callable[[], object], repeat: int = 5) -> tuple[float, float]:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def main() -> None:
    import rail_dyn as rd
    from rail_dyn.ground.receivers import receiver_table
    from rail_dyn.soil.green import KERNEL_COUNTER, moving_table
    from rail_dyn.units import kmh_to_ms

    warnings.simplefilter("ignore")
    print(f"load average: {os.getloadavg()}")
    soil = rd.presets.site("ledsgaard")
    track = rd.presets.track("model1")
    train = rd.trains.x2000("axle")
    t0 = time.perf_counter()
    moving_table(soil, "bell", track.bell_sigma)
    print(f"soil table (cold, once per site):         {time.perf_counter() - t0:8.3f} s")
    x = np.linspace(-350.0, 50.0, 256)
    y = np.linspace(0.0, 60.0, 128)
    rd.ground_response(soil, track, train, kmh_to_ms(150.0), x=x[:4], y=y[:2])  # JIT warm-up
    points = KERNEL_COUNTER.value
    for kmh in (150.0, 200.0, 300.0):
        v = kmh_to_ms(kmh)
        best, med = _best(lambda v=v: rd.ground_response(soil, track, train, v, x=x, y=y))
        g = rd.ground_response(soil, track, train, v, x=x, y=y)
        print(f"256 × 128 field, {kmh:5.0f} km/h:             {best:8.3f} s best, {med:.3f} s "
              f"median (target ≤ 0.5 s; grid N = {g.meta['n_k']})")
    g = rd.ground_response(soil, track, train, kmh_to_ms(200.0), x=x[:4], y=y[:2])
    best, med = _best(lambda: g.history(20.0, quantity="velocity"), repeat=9)
    print(f"one receiver history (20 m, velocity):  {best * 1e3:8.2f} ms best, {med * 1e3:.2f} ms "
          f"median (target ≤ 50 ms; {g.meta['n_k']} samples)")
    best, med = _best(lambda: receiver_table(g, [0.0, 5.0, 10.0, 20.0, 40.0]), repeat=3)
    print(f"receiver table, 5 distances:              {best:8.3f} s best, {med:.3f} s median")
    print(f"kernel points after the table:            {KERNEL_COUNTER.value - points}")
    print(f"load average: {os.getloadavg()}")


if __name__ == "__main__":
    main()
