"""Soil-engine benchmark (issue 10): compiled kernel vs the NumPy reference in the same run,
JIT/cache costs, cold tables, nodal (line) Green's function. Prints figures; asserts nothing.

Targets: kernel ≥ 10× the NumPy reference on 2 cores. The machine load (``uptime``) is printed
beside every figure: on a shared machine the absolute numbers are noisy, the ratios measured in
the same run less so.

Run: .venv/bin/python benchmarks/bench_soil.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import get_num_threads

import rail_dyn as rd
from rail_dyn.cache import CACHE
from rail_dyn.soil import green
from rail_dyn.soil.kernel import KERNEL_COUNTER, surface_flexibility, warm_up

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "soil"))
import reference_kernel  # noqa: E402  (the NumPy kernel the compiled one replaced; tests only)


def load() -> str:
    return "load avg " + " / ".join(f"{x:.1f}" for x in os.getloadavg())


def _best(fn, repeat: int = 3) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def _cpu(fn, repeat: int = 3) -> float:
    """Best CPU time (process_time, s) of ``fn()``: less sensitive to a loaded machine."""
    best = np.inf
    for _ in range(repeat):
        c = time.process_time()
        fn()
        best = min(best, time.process_time() - c)
    return best


def _serial(p: rd.SoilProfile, k: np.ndarray, w: np.ndarray) -> None:
    """The compiled kernel's driver as one chunk (one thread: its CPU time is not inflated by
    the parallel runtime's waiting threads)."""
    from rail_dyn.soil import kernel

    kernel._launch(kernel.FLEXIBILITY, p, k, w.astype(complex), kernel._NO_DEPTHS, 4, n_chunks=1)


def fresh_process_first_call(cache_dir: str | None = None) -> tuple[float, float]:
    """(wall s, CPU s) of import + warm_up in a new process: a numba disk-cache load, or with
    ``cache_dir`` an empty cache directory, the first-ever JIT compile."""
    code = ("import time; t=time.perf_counter(); c=time.process_time(); import numpy as np, "
            "rail_dyn as rd; from rail_dyn.soil.kernel import warm_up; warm_up(); "
            "print(time.perf_counter()-t, time.process_time()-c)")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         env=env)
    wall, cpu = out.stdout.strip().splitlines()[-1].split()
    return float(wall), float(cpu)


def main() -> None:
    print(f"machine: {os.cpu_count()} CPUs; {load()}")
    t = warm_up()
    print(f"warm_up in this process (cache load or first-ever compile): {t:.2f} s")
    wall, cpu = fresh_process_first_call()
    print(f"new process: import + warm_up from the disk cache: {wall:.2f} s ({cpu:.2f} CPU-s)"
          f"  [{load()}]")
    with tempfile.TemporaryDirectory() as empty:
        wall, cpu = fresh_process_first_call(empty)
    print(f"new process, empty numba cache (first-ever JIT compile of the one driver): "
          f"{wall:.1f} s ({cpu:.1f} CPU-s)  [{load()}]")
    rng = np.random.default_rng(0)
    n = 100_000
    k, w = rng.uniform(0, 4, n), rng.uniform(0, 300, n)
    for name, p in (("Ledsgaard, 5 layers", rd.presets.site("ledsgaard")),
                    ("peat over sand, 2 layers", rd.presets.site("peat_over_sand")),
                    ("homogeneous half-space", rd.SoilProfile.homogeneous(1e8, 0.3, 2000, 0.05))):
        tc, _ = _best(lambda p=p: surface_flexibility(p, k, w), repeat=5)
        tr, _ = _best(lambda p=p: reference_kernel.surface_flexibility(p, k, w), repeat=3)
        print(f"kernel {name}: compiled (parallel, {get_num_threads()} threads) "
              f"{tc / n * 1e6:.3f} µs/point, NumPy reference {tr / n * 1e6:.3f} µs/point → "
              f"×{tr / tc:.1f} wall (target ≥ ×10 on 2 cores)  [{load()}]")
        cc = _cpu(lambda p=p: _serial(p, k, w))
        cr = _cpu(lambda p=p: reference_kernel.surface_flexibility(p, k, w))
        print(f"   CPU time per point on one core: compiled {cc / n * 1e6:.3f} µs, reference "
              f"{cr / n * 1e6:.3f} µs → ×{cr / cc:.1f} per core; × {os.cpu_count()} cores = "
              f"×{os.cpu_count() * cr / cc:.1f} if the parallel kernel gets them  [{load()}]")

    p = rd.presets.site("ledsgaard")
    for table in ("full", "coarse"):
        CACHE.clear()
        n0 = KERNEL_COUNTER.value
        t, tab = _best(lambda table=table: (CACHE.clear(), green.moving_table(
            p, soil_table=table))[1], repeat=3)
        print(f"cold moving table '{table}', Ledsgaard, bell σ=1.5 m: {t:.3f} s best of 3 "
              f"({tab.omega.size} ω × {tab.s.size} s; "
              f"{(KERNEL_COUNTER.value - n0) // 3} kernel points per build)  [{load()}]")
    kx = (np.arange(-2048, 2048) + 0.5) * 2 * np.pi / 2000.0
    t, _ = _best(lambda: green.strip_flexibility_on_ray(p, 50.0, kx).zz, repeat=5)
    print(f"strip flexibility on one speed's ray (4096 k_x, cached table): {t * 1e3:.1f} ms")

    CACHE.clear()
    t, nf = _best(lambda: green.nodal_flexibility(p, 501, 0.67, 8.0, 30.0), repeat=1)
    print(f"nodal flexibility, 501 points, T = 8 s, f ≤ 30 Hz ({nf.omega.size} frequencies): "
          f"{t:.2f} s → {t / nf.omega.size * 1e3:.1f} ms per frequency  [{load()}]")
    t, _ = _best(lambda: green.nodal_flexibility(p, 501, 0.67, 8.0, 30.0, decay=0.5), repeat=1)
    print(f"  the same at ω − 0.5i (finite solver's exponential window): {t:.2f} s")
    z = np.linspace(0.0, 20.0, 41)
    kk = np.linspace(0.01, 3.0, 2000)
    t, _ = _best(lambda: rd.soil_displacement(p, kk, 2 * np.pi * 10, z), repeat=3)
    print(f"soil_displacement, 2000 k × 41 depths: {t * 1e3:.1f} ms  [{load()}]")


if __name__ == "__main__":
    main()
