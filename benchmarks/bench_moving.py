"""Moving-solver benchmark (issue 4): prints figures, asserts nothing.

1. cold strip-stiffness (moving table) build for the Ledsgaard profile, full and coarse (issue
   10 targets: full ≤ 0.3 s with the JIT warm; the first progressive result after a layer edit,
   coarse table, ≤ 0.1 s);
2. with the soil cached: one X2000 speed evaluation, Model 1 (target ≤ 20 ms per speed);
3. a 50-speed sweep 20–300 km/h (target ≤ 1 s);
4. the dashboard's dispersion products on Ledsgaard with a cold soil cache, in CPU-s (issue 10
   target: ``rd.critical_speed`` and the dashboard's dispersion-map data each well under 1 s
   CPU), with the split of ``critical_speed`` into its dispersion estimates and its sweep;
5. the ratio to the finite solver's time at the same speed (``--finite``; minutes).

Run: ``.venv/bin/python benchmarks/bench_moving.py [--finite]``.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
import warnings

import numpy as np


def load() -> str:
    return "load avg " + " / ".join(f"{x:.1f}" for x in os.getloadavg())


def _best(fn, repeat: int = 7) -> tuple[float, float]:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def main(argv: list[str]) -> None:
    import rail_dyn as rd
    from rail_dyn.cache import CACHE
    from rail_dyn.soil.green import KERNEL_COUNTER, moving_table
    from rail_dyn.solvers import simulate
    from rail_dyn.sweeps import speed_sweep
    from rail_dyn.track import EulerBernoulliTrack
    from rail_dyn.trains import x2000

    warnings.simplefilter("ignore")
    soil = rd.presets.site("ledsgaard")
    track = EulerBernoulliTrack()
    train = x2000("axle")

    from rail_dyn.soil.kernel import warm_up

    print(f"machine: {os.cpu_count()} CPUs; {load()}")
    print(f"JIT warm-up (disk-cache load): {warm_up():.2f} s")
    for table in ("full", "coarse"):
        colds, cpus = [], []
        for _ in range(3):
            CACHE.clear()
            n0 = KERNEL_COUNTER.value
            t0, c0 = time.perf_counter(), time.process_time()
            moving_table(soil, "bell", track.bell_sigma, soil_table=table)
            colds.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        print(f"cold moving table '{table}', Ledsgaard (warm JIT): {min(colds):8.3f} s best of 3, "
              f"{statistics.median(colds):.3f} s median, {min(cpus):.3f} CPU-s "
              f"({KERNEL_COUNTER.value - n0} kernel points; target full ≤ 0.3 s)  [{load()}]")

    # progressive answer for a layer edit: a soil the cache has never seen
    edited = soil.replace_layer(0, E=soil.layers[0].E * 1.1)
    v0 = 200 / 3.6
    t0, c0 = time.perf_counter(), time.process_time()
    first = simulate(edited, track, train, v0, soil_table="coarse")
    t_first, c_first = time.perf_counter() - t0, time.process_time() - c0
    t0 = time.perf_counter()
    final = simulate(edited, track, train, v0)
    t_full = time.perf_counter() - t0
    print(f"layer edit (E of layer 1 ×1.1) at 200 km/h: first result (coarse table) "
          f"{t_first:.3f} s, {c_first:.3f} CPU-s (target ≤ 0.1 s), full table {t_full:.3f} s more; "
          f"coarse/full − 1 = {first.peak_to_peak / final.peak_to_peak - 1:+.2%}  [{load()}]")

    v = 200 / 3.6
    simulate(soil, track, train, v)  # warm
    points = KERNEL_COUNTER.value
    best, med = _best(lambda: simulate(soil, track, train, v))
    res = simulate(soil, track, train, v)
    print(f"one X2000 speed (200 km/h), cached:     {best * 1e3:8.2f} ms best, {med * 1e3:.2f} ms "
          f"median (target ≤ 20 ms; grid N = {res.meta['n_k']}, dx = {res.meta['dx']:.3f} m, "
          f"window = {res.meta['window']:.0f} m)")

    speeds = np.linspace(20, 300, 50) / 3.6
    best, med = _best(lambda: speed_sweep(soil, track, train, speeds), repeat=3)
    print(f"50-speed sweep 20–300 km/h, cached:     {best:8.3f} s best, {med:.3f} s median "
          f"(target ≤ 1 s)")
    print(f"kernel evaluations after the cold build: {KERNEL_COUNTER.value - points}")

    frame = speed_sweep(soil, track, train, np.arange(20, 301, 5) / 3.6)
    i = int(frame.daf.idxmax())
    d200 = float(np.interp(200 / 3.6, frame.speed, frame.daf))
    print(f"Ledsgaard sweep 20–300 km/h (5 km/h steps): DAF max {frame.daf[i]:.2f} at "
          f"{frame.speed[i] * 3.6:.0f} km/h; DAF(200 km/h) = {d200:.2f} "
          f"(thesis: critical ≈ 180 km/h; measured p2p ×3.5 at 200 km/h)")
    local = [j for j in range(1, len(frame) - 1)
             if frame.daf[j] > frame.daf[j - 1] and frame.daf[j] > frame.daf[j + 1]]
    print("  local DAF maxima: " + ", ".join(f"{frame.speed[j] * 3.6:.0f} km/h ({frame.daf[j]:.2f})"
                                             for j in local))

    _dispersion(rd, CACHE, KERNEL_COUNTER)
    if "--finite" in argv:
        for kmh in (70, 150, 200):
            v = kmh / 3.6
            t0 = time.perf_counter()
            fin = simulate(soil, track, train, v, method="finite")
            tf = time.perf_counter() - t0
            t0 = time.perf_counter()
            fin2 = simulate(soil, track, train, v, method="finite")
            tf2 = time.perf_counter() - t0
            t0 = time.perf_counter()
            mov = simulate(soil, track, train, v, f_max=30.0)
            tm = time.perf_counter() - t0
            print(f"finite vs moving at {kmh} km/h: p2p {fin.peak_to_peak * 1e3:.3f} / "
                  f"{mov.peak_to_peak * 1e3:.3f} mm (moving/finite − 1 = "
                  f"{mov.peak_to_peak / fin2.peak_to_peak - 1:+.2%}); time finite "
                  f"{tf:.1f} s cold, {tf2:.2f} s cached, moving {tm * 1e3:.1f} ms "
                  f"(ratio cached {tf2 / tm:.0f}×)")


def _dispersion(rd, CACHE, KERNEL_COUNTER) -> None:
    """Section 4: CPU-s of the dashboard's dispersion products, cold soil cache each."""
    from rail_dyn import dispersion as D

    soil, track = rd.presets.site("ledsgaard"), rd.presets.track("model1")
    train = rd.trains.x2000()
    f_max = 30.0   # the dashboard's grid (rail_dyn/dashboard/compute.py: _dispersion)
    f = np.linspace(f_max / 60, f_max, 60)
    k_max = min(2 * np.pi * f_max / (0.8 * soil.cs_min), 4.0)
    k = np.linspace(k_max / 100, k_max, 100)
    rd.dispersion_map(soil, track, k=k[:3], f=f[:3])        # imports, outside the timing
    runs = (("soil_rayleigh_min (k ≤ 2/σ)",
             lambda: D.soil_rayleigh_min(soil, k_max=2.0 / track.bell_sigma)),
            ("track–soil dispersion minimum (incl. the cold table)",
             lambda: D.track_soil_dispersion_curve(soil, track)),
            ("dispersion map, dashboard grid 60 f × 100 k",
             lambda: rd.dispersion_map(soil, track, k=k, f=f)),
            ("rd.critical_speed (all three estimates, refined sweep)",
             lambda: rd.critical_speed(soil, track, train)))
    for name, fn in runs:
        CACHE.clear()
        n0, c0 = KERNEL_COUNTER.value, KERNEL_COUNTER.calls
        t0, cpu0 = time.perf_counter(), time.process_time()
        fn()
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - t0
        print(f"{name}: {cpu:.2f} CPU-s, {wall:.2f} s wall ({KERNEL_COUNTER.value - n0} kernel "
              f"points in {KERNEL_COUNTER.calls - c0} calls; target well under 1 CPU-s for "
              f"critical_speed and the map)  [{load()}]")


if __name__ == "__main__":
    main(sys.argv[1:])
