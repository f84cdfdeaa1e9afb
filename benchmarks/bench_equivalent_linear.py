"""Equivalent-linear (strain-compatible) soil benchmark (issue 13): prints figures, asserts
nothing.

A speed sweep with the strain-compatible iteration at every speed (each speed starts from the
previous speed's moduli), Ledsgaard site, Model 1, X2000 axles, speeds 20–300 km/h, through
``rd.speed_sweep(..., soil_model=ledsgaard_model(track))`` (with its refinement of the DAF
maxima); target for 50 speeds ≤ 10 s. Each iteration is a new soil (new moduli) used at one
speed: the soil is evaluated on that speed's ray only (``RayReceptance``, the coarse table's
steps inside the iteration), the strains on every third row of it; the final solution per speed
on the ray at the sweep's ``soil_table`` ("full" by default; ``--final coarse`` for the coarse
steps). Prints the sweep, its wall and CPU time, the kernel points and the machine load.

``--check``: also the effect of the iteration's shortcuts at 70, 185 and 200 km/h — the
strain-compatible peak-to-peak with the coarse steps and the strain rows at every third row
(the defaults) against the full steps with strains on every row.

Run: ``.venv/bin/python benchmarks/bench_equivalent_linear.py [n_speeds] [--final coarse]
[--no-refine] [--check]`` (default 50 speeds, final "full", refined).
"""

from __future__ import annotations

import os
import sys
import time
import warnings

import numpy as np


def check(soil, track, train) -> None:
    import rail_dyn.soil.equivalent_linear as el
    from rail_dyn.soil.equivalent_linear import ledsgaard_model
    from rail_dyn.units import kmh_to_ms

    for v in (70.0, 185.0, 200.0):
        fast = ledsgaard_model(track).simulate(soil, track, train, kmh_to_ms(v))
        stride = el.STRAIN_ROW_STRIDE
        el.STRAIN_ROW_STRIDE = 1
        try:
            fine = ledsgaard_model(track, iteration_table="full").simulate(
                soil, track, train, kmh_to_ms(v))
        finally:
            el.STRAIN_ROW_STRIDE = stride
        a, b = fast.meta["equivalent_linear"], fine.meta["equivalent_linear"]
        print(f"  {v:5.0f} km/h: p2p {fast.peak_to_peak * 1e3:.3f} mm (coarse iteration, "
              f"strains every {stride} rows) vs {fine.peak_to_peak * 1e3:.3f} mm (full, every "
              f"row): {fast.peak_to_peak / fine.peak_to_peak - 1:+.2%}; max |ΔG/G| "
              f"{np.max(np.abs(a.modulus_ratio / b.modulus_ratio - 1)):.2%}")


def main(argv: list[str]) -> None:
    import rail_dyn as rd
    from rail_dyn.soil.equivalent_linear import ledsgaard_model
    from rail_dyn.soil.green import KERNEL_COUNTER
    from rail_dyn.units import kmh_to_ms, ms_to_kmh

    warnings.simplefilter("ignore")
    args = [a for a in argv if not a.startswith("--")]
    n = int(args[0]) if args else 50
    final = "coarse" if "--final" in argv and "coarse" in argv else "full"
    refine = "--no-refine" not in argv
    soil = rd.presets.site("ledsgaard")
    track = rd.presets.track("model1")
    train = rd.trains.x2000("axle")
    model = ledsgaard_model(track)
    speeds = kmh_to_ms(np.linspace(20.0, 300.0, n))
    print(f"load before: {os.getloadavg()}")
    points0 = KERNEL_COUNTER.value
    t0, c0 = time.perf_counter(), time.process_time()
    table = rd.speed_sweep(soil, track, train, speeds, soil_model=model, soil_table=final,
                           refine=refine)
    total, cpu = time.perf_counter() - t0, time.process_time() - c0
    for row in table.itertuples():
        print(f"  {ms_to_kmh(row.speed):6.1f} km/h: p2p {row.peak_to_peak * 1e3:7.2f} mm, "
              f"DAF {row.daf:5.2f}{'  (refined)' if row.refined else ''}")
    print(f"{n}-speed strain-compatible sweep (rd.speed_sweep, soil_model=ledsgaard_model, "
          f"final soil_table={final!r}, refine={refine}): {total:.1f} s wall, {cpu:.1f} s CPU "
          f"(target ≤ 10 s for 50), {len(table)} solves, {total / len(table):.2f} s per solve, "
          f"{KERNEL_COUNTER.value - points0:,} kernel points")
    print(f"load after: {os.getloadavg()}")
    if "--check" in argv:
        check(soil, track, train)


if __name__ == "__main__":
    main(sys.argv[1:])
