"""Benchmark of the finite-track solver (issue 3): Ledsgaard site, X2000 axles, 200 km/h.

Runs one 500-element Model 1 simulation cold (soil table computed) and warm (cached), then
Model 2 and Model 3 (warm soil table), and prints wall-clock seconds and peak memory
(ru_maxrss: the process's peak resident set so far — monotonic over the runs; with ``--trace``
also tracemalloc's peak of the run's allocations, which slows the run down, so timings are
taken without it by default). Targets on the 2-core reference machine: warm Model 1 ≤ 10 s,
peak memory ≤ 2 GiB.

    .venv/bin/python benchmarks/bench_finite.py [--quick] [--trace]

``--quick`` runs Models 2 and 3 at f_max = 15 Hz (half the frequencies) to save time.
"""

from __future__ import annotations

import resource
import sys
import time
import tracemalloc

import rail_dyn as rd
from rail_dyn.solvers.finite import simulate_finite

TRACE = "--trace" in sys.argv


def run(label: str, soil, track, train, speed: float, **options) -> None:
    if TRACE:
        tracemalloc.start()
    t0 = time.perf_counter()
    res = simulate_finite(soil, track, train, speed, **options)
    dt = time.perf_counter() - t0
    traced = ""
    if TRACE:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        traced = f"   peak traced {peak / 2**20:8.1f} MiB"
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB → MiB (Linux)
    print(f"{label:<28s} {dt:8.2f} s{traced}   max RSS "
          f"{rss:8.1f} MiB   down {res.peak_down * 1e3:7.2f} mm  up {res.peak_up * 1e3:6.2f} mm  "
          f"p-p {res.peak_to_peak * 1e3:6.2f} mm  ({res.meta['n_frequencies']} frequencies)",
          flush=True)


def main() -> None:
    quick = "--quick" in sys.argv
    soil = rd.presets.site("ledsgaard")
    train = rd.trains.x2000("axle")
    v = 200 / 3.6
    m1 = rd.presets.track("model1")
    run("model 1, cold soil table", soil, m1, train, v)
    run("model 1, warm", soil, m1, train, v)
    f = 15.0 if quick else 30.0
    run(f"model 2, warm (f_max {f:g} Hz)", soil, rd.presets.track("model2"), train, v, f_max=f)
    run(f"model 3, warm (f_max {f:g} Hz)", soil, rd.presets.track("model3"), train, v, f_max=f)


if __name__ == "__main__":
    main()
