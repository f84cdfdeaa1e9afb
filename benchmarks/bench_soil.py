"""Soil-engine benchmark: kernel throughput, cold strip table, nodal (line) Green's function.

Run: .venv/bin/python benchmarks/bench_soil.py   (prints figures; no assertions)
"""

from __future__ import annotations

import time

import numpy as np

import rail_dyn as rd
from rail_dyn.cache import CACHE
from rail_dyn.soil import green
from rail_dyn.soil.kernel import KERNEL_COUNTER, surface_flexibility


def _time(fn, repeat=1):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> None:
    p = rd.presets.site("ledsgaard")
    rng = np.random.default_rng(0)
    k, w = rng.uniform(0, 4, 200_000), rng.uniform(0, 300, 200_000)
    t, _ = _time(lambda: surface_flexibility(p, k, w), repeat=3)
    print(f"kernel (Ledsgaard, 5 layers): {k.size / t / 1e3:.0f} k evaluations/s")
    h = rd.SoilProfile.homogeneous(1e8, 0.3, 2000, 0.05)
    t, _ = _time(lambda: surface_flexibility(h, k, w), repeat=3)
    print(f"kernel (homogeneous half-space): {k.size / t / 1e3:.0f} k evaluations/s")

    CACHE.clear()
    n0 = KERNEL_COUNTER.value
    t, tab = _time(lambda: green.moving_table(p))
    print(f"cold strip table, Ledsgaard, bell σ=1.5 m: {t:.2f} s "
          f"({tab.omega.size} frequencies 1e-3…{tab.omega[-1]:.0f} rad/s × {tab.s.size} "
          f"slownesses; {KERNEL_COUNTER.value - n0} kernel points)")
    kx = (np.arange(-2048, 2048) + 0.5) * 2 * np.pi / 2000.0
    t, _ = _time(lambda: green.strip_flexibility_on_ray(p, 50.0, kx), repeat=5)
    print(f"strip flexibility on one speed's ray (4096 k_x, cached table): {t * 1e3:.1f} ms")

    CACHE.clear()
    t, nf = _time(lambda: green.nodal_flexibility(p, 501, 0.67, 8.0, 30.0))
    print(f"nodal flexibility, 501 points, T = 8 s, f ≤ 30 Hz ({nf.omega.size} frequencies): "
          f"{t:.2f} s  → {t / nf.omega.size * 1e3:.1f} ms per frequency")
    t, _ = _time(lambda: green.nodal_flexibility_hankel(p, np.arange(501) * 0.67, 2 * np.pi * 10))
    print(f"line Green's function by the Hankel route, 501 points at one frequency: {t:.2f} s")
    print("cache:", CACHE.stats())


if __name__ == "__main__":
    main()
