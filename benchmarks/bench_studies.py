"""Benchmark of soil parameter studies and the Article II report (prints figures; no assertions).

1. A 200-case study over the *soil* (2 m peat over sand, Model 1, X2000 axles; the top layer's
   E over 20 factors × its thickness over 10 values; 8 speeds 0.1–1.0 c_R(sand), DAF maxima
   refined, plus speeds at each case's track–soil resonance): every case needs a new soil
   table. A few cases are checked against a 1 km/h scan of the whole curve (target: maxima
   within 1 %). In-process (threads) with the full and with the
   coarse table (``[solver.options] soil_table = "coarse"``), and on a 2-worker Dask
   LocalCluster (processes). Issue 10 target: ≥ 10 cases/s in-process on 2 cores.
2. ``rail-dyn reproduce article2`` (full, not --quick): wall time (target ≤ 15 s).

Beside each in-process figure: CPU-s and system CPU-s per case and the cores kept busy (cpu/wall;
≤ 2); then where a case's CPU time goes (``--phase-cases`` cases once more on one worker thread:
soil table, its slowness grid, resonance seeds, batched ray products, the per-speed solves and
their inverse FFTs).

Then (``--thread-cases``) the parallel efficiency: cases once more on 2 threads, each thread's
wall time split into on-CPU, blocked (the GIL held by the other thread, or a lock) and waiting
for a core (the machine's other load), from /proc/self/task/<tid>/schedstat.

Session 12, H10d: NumPy's ``@`` keeps the GIL when its output has < 500 elements, so each
unprepared speed's four ray sums (one value per table row, ~500 rows) serialised the two
threads; they and the table fill are now compiled GIL-free loops (rail_dyn.soil.table_ops).
Load 4–8, alternating runs of the same 40 cases: blocked 7–23 → 1.5–5 ms per case, CPU per
case on 2 threads 128–130 → 114–120 ms; tables equal to 1e-12 (DAF maxima to 2e-14).

Session 11, H10b (same run as the branch's start 0e8b2e0, load 6–8, so wall is meaningless):
full table 0.179 → 0.131 CPU-s per case, coarse 0.103 → 0.070; 32.2 → 30.1 solves per case;
5 cases within 0.03 % of their 1 km/h scans.

Run: ``.venv/bin/python benchmarks/bench_studies.py [--cases N] [--skip-dask] [--skip-report]
[--scan-cases N] [--phase-cases N] [--thread-cases N]``
(N is rounded to a multiple of 10).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from rail_dyn import scenario as sc
from rail_dyn import studies as st

ROOT = Path(__file__).resolve().parents[1]


def load() -> str:
    return "load avg " + " / ".join(f"{x:.1f}" for x in os.getloadavg())


def study(n_cases: int, soil_table: str = "full") -> st.Study:
    n_h = 10
    n_e = max(n_cases // n_h, 1)
    options = () if soil_table == "full" else (("soil_table", soil_table),)
    base = sc.Scenario(site=sc.SiteSpec(preset="peat_over_sand"),
                       solver=sc.SolverSpec(options=options))
    factors = tuple(float(x) for x in np.geomspace(0.5, 2.0, n_e))
    thick = tuple(float(x) for x in np.linspace(1.0, 4.0, n_h))
    return st.Study(base, (st.Vary("layer 0 E", factors, factors=True),
                           st.Vary("layer 0 thickness", thick)),
                    st.StudySpeeds(fractions=(0.1, 0.25, 0.4, 0.55, 0.7, 0.85, 0.95, 1.0),
                                   relative_to="layer -1"), name=f"bench_{n_cases}_{soil_table}")


def _check_against_scans(s: st.Study, table: pd.DataFrame, n: int) -> None:
    """Issue 10 item 5: each reported DAF maximum within 1 % of a 1 km/h scan of the whole curve
    (0.1–1.0 c_R), on ``n`` cases spread over the study (case0036 of the 60-case study first: the
    narrow resonance that the 8-speed grid steps over)."""
    from rail_dyn.sweeps import speed_sweep
    from rail_dyn.units import kmh_to_ms

    cases = s.cases()
    pick = ["case0036"] if len(cases) == 60 else []
    pick += [c.case_id for c in cases[:: max(len(cases) // max(n, 1), 1)]]
    by_id = {c.case_id: c for c in cases}
    worst = 0.0
    c0 = time.process_time()
    for cid in list(dict.fromkeys(pick))[: max(n, 1)]:
        case = by_id[cid]
        soil, track, train = case.scenario.build()
        scan = speed_sweep(soil, track, train, np.arange(0.1 * case.c_ref, case.c_ref,
                                                         kmh_to_ms(1.0)),
                           **case.scenario.solver.kwargs())
        got = table[table.case_id == cid].daf.max()
        worst = max(worst, abs(got / scan.daf.max() - 1))
        print(f"  {cid}: study max DAF {got:.3f}, 1 km/h scan {scan.daf.max():.3f} "
              f"({got / scan.daf.max() - 1:+.2%}; target within 1 %)")
    print(f"  worst of {min(len(pick), max(n, 1))} cases: {worst:.2%} (target ≤ 1 %; scans "
          f"{time.process_time() - c0:.1f} CPU-s)")


def _system_s() -> float:
    """System CPU seconds of this process so far (all threads)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_stime


def _phases(s: st.Study, n: int) -> None:
    """Where a case's CPU time goes: ``n`` cases of ``s`` on one thread, CPU-s per phase (the
    table build, the resonance seeds, the batched ray products, the per-speed solves without
    the table build; the FFT inside them). Timers wrap the module functions for this run only
    (a phase nested in another is not subtracted: the solves include their FFTs)."""
    import functools
    import threading

    import numba

    from rail_dyn import sweeps
    from rail_dyn.cache import CACHE
    from rail_dyn.executors import small_pages
    from rail_dyn.soil import green
    from rail_dyn.solvers import moving

    spent: dict[str, float] = {}
    wrapped = [(green, "kernel_table", "soil table (kernel_table)"),
               (green, "refine_slowness_grid", "soil table's slowness grid"),
               (sweeps, "_resonance_seeds", "resonance seeds"),
               (green, "ray_values_batch", "ray products, batched"),
               (moving, "solve_moving", "per-speed solves (incl. first-speed table)"),
               (moving, "transform_profile", "  of which inverse FFT")]
    saved = [(mod, name, getattr(mod, name)) for mod, name, _ in wrapped]

    def timed(fn, label):
        @functools.wraps(fn)
        def run(*a, **k):
            c0 = time.process_time()
            try:
                return fn(*a, **k)
            finally:
                spent[label] = spent.get(label, 0.0) + time.process_time() - c0
        return run

    for mod, name, label in wrapped:
        setattr(mod, name, timed(getattr(mod, name), label))
    cases = s.cases()[:: max(s.n_cases // n, 1)][:n]
    CACHE.clear()  # the study above cached these cases' sweeps and tables
    took: list[float] = []

    def one_worker() -> None:  # a worker thread, as in the study (its own malloc arena)
        numba.set_num_threads(1)
        c0, s0 = time.process_time(), _system_s()
        for case in cases:
            st.compute_case(case)
        took.extend((time.process_time() - c0, _system_s() - s0))

    try:
        with small_pages():
            worker = threading.Thread(target=one_worker)
            worker.start()
            worker.join()
        total, sys_s = took
    finally:
        for mod, name, fn in saved:
            setattr(mod, name, fn)
    table = spent.get("soil table (kernel_table)", 0.0) + spent.get("soil table's slowness grid",
                                                                     0.0)
    spent["per-speed solves, without the table"] = (
        spent.pop("per-speed solves (incl. first-speed table)", 0.0) - table)
    print(f"  phases, {len(cases)} cases on one thread: {1e3 * total / len(cases):.0f} ms CPU "
          f"per case ({1e3 * sys_s / len(cases):.0f} ms system)")
    for label in ("soil table (kernel_table)", "soil table's slowness grid", "resonance seeds",
                  "ray products, batched", "per-speed solves, without the table",
                  "  of which inverse FFT"):
        print(f"    {label:38s} {1e3 * spent.get(label, 0.0) / len(cases):6.1f} ms per case")


def _schedstat() -> tuple[float, float] | None:
    """(seconds on a CPU, seconds runnable but waiting for one) of the calling thread (Linux
    /proc/self/task/<tid>/schedstat), or None where the kernel does not provide it."""
    import threading

    try:
        with open(f"/proc/self/task/{threading.get_native_id()}/schedstat") as f:
            run_ns, wait_ns, _ = (int(x) for x in f.read().split())
    except (OSError, ValueError):
        return None
    return run_ns / 1e9, wait_ns / 1e9


def _thread_split(s: st.Study, n: int, n_threads: int = 2) -> None:
    """What keeps ``n_threads`` study threads from both computing: ``n`` cases of ``s`` on that
    many threads set up as the ThreadExecutor sets them up, and per thread its wall time split
    into on-CPU, runnable-but-waiting (the machine's other load) and *blocked* (sleeping: the
    GIL held by the other thread, or a lock) — per case."""
    import threading

    from rail_dyn.cache import CACHE
    from rail_dyn.executors import small_pages
    from rail_dyn.soil.green import one_blas_thread
    from rail_dyn.soil.kernel import use_one_kernel_thread

    if _schedstat() is None:
        print("  thread split: no /proc/self/task/<tid>/schedstat here")
        return
    cases = list(s.cases()[::max(s.n_cases // n, 1)][:n])
    CACHE.clear()
    lock = threading.Lock()
    rows: list[tuple[int, float, float, float]] = []

    def worker() -> None:
        use_one_kernel_thread()
        done = 0
        t0, (r0, q0) = time.perf_counter(), _schedstat()
        while True:
            with lock:
                if not cases:
                    break
                case = cases.pop()
            st.compute_case(case)
            done += 1
        wall, (r1, q1) = time.perf_counter() - t0, _schedstat()
        rows.append((done, wall, r1 - r0, q1 - q0))

    with small_pages(), one_blas_thread():
        threads = [threading.Thread(target=worker) for _ in range(n_threads)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    print(f"  thread split, {n} cases on {n_threads} threads (ms per case: on-CPU / blocked on "
          f"the GIL or a lock / runnable, waiting for a core)  [{load()}]")
    for i, (done, wall, run, queued) in enumerate(rows):
        blocked = max(wall - run - queued, 0.0)
        k = max(done, 1)
        print(f"    thread {i}: {done} cases, {1e3 * run / k:.1f} / {1e3 * blocked / k:.1f} / "
              f"{1e3 * queued / k:.1f}; blocked {blocked / wall:.0%} of its wall time")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--skip-dask", action="store_true")
    ap.add_argument("--skip-report", action="store_true")
    ap.add_argument("--scan-cases", type=int, default=3,
                    help="cases checked against a 1 km/h scan (~2 CPU-s each)")
    ap.add_argument("--phase-cases", type=int, default=20,
                    help="cases run once more on one thread with per-phase timers (0: none)")
    ap.add_argument("--thread-cases", type=int, default=40,
                    help="cases run once more on 2 threads with a per-thread wall-time split "
                         "(0: none)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    from rail_dyn.cache import CACHE
    from rail_dyn.soil.kernel import warm_up

    t_jit = warm_up()
    # every compiled kernel a case uses (ray spline, weights, strip values, the Model 1
    # receptance) loaded, or on a fresh checkout compiled, outside the timing: one case, then
    # the cache cleared so that the study below computes all of its cases
    t0 = time.perf_counter()
    st.compute_case(study(10).cases()[0])
    CACHE.clear()
    print(f"machine: {os.cpu_count()} CPUs; {load()}; JIT warm-up {t_jit:.2f} s + one case "
          f"{time.perf_counter() - t0:.2f} s")
    tables = {}
    for table in ("full", "coarse"):
        s = study(args.cases, table)
        t0, c0, s0 = time.perf_counter(), time.process_time(), _system_s()
        tables[table] = st.run_study(s).table
        dt, cpu = time.perf_counter() - t0, time.process_time() - c0
        print(f"in-process threads, soil_table={table!r}: {s.n_cases} soil cases in {dt:.1f} s → "
              f"{s.n_cases / dt:.1f} cases/s (target ≥ 10; every case builds its own soil "
              f"table); {cpu / s.n_cases:.3f} CPU-s per case (system "
              f"{(_system_s() - s0) / s.n_cases:.3f}) → "
              f"{os.cpu_count() * s.n_cases / cpu:.1f} cases/s on {os.cpu_count()} idle cores; "
              f"{cpu / dt:.2f} cores busy  [{load()}]")
    f, c = (tables[t].groupby("case_id")["daf"].max() for t in ("full", "coarse"))
    print(f"  coarse vs full: max DAF of each case differs by ≤ {np.abs(c / f - 1).max():.2%}")
    n_rows = tables["full"].groupby("case_id").size()
    print(f"  speeds solved per case (grid + resonance seeds + refinement): mean "
          f"{n_rows.mean():.1f}, max {n_rows.max()}")
    _check_against_scans(study(args.cases, "full"), tables["full"], args.scan_cases)
    if args.phase_cases:
        _phases(study(args.cases, "full"), args.phase_cases)
    if args.thread_cases:
        _thread_split(study(args.cases, "full"), args.thread_cases)

    if not args.skip_dask:
        from distributed import Client, LocalCluster

        s = study(args.cases, "full")
        t0 = time.perf_counter()
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            t1 = time.perf_counter()
            remote = st.run_study(s, executor=client).table
            dt_dask = time.perf_counter() - t1
        dt_total = time.perf_counter() - t0
        print(f"Dask LocalCluster (2 processes), full table: {s.n_cases} cases in {dt_dask:.1f} s"
              f" → {s.n_cases / dt_dask:.1f} cases/s ({dt_total:.1f} s with cluster start/stop)"
              f"  [{load()}]")
        same = tables["full"].equals(remote)
        print(f"tables identical to the in-process run: {same}")
        if not same:
            pd.testing.assert_frame_equal(tables["full"], remote)

    if not args.skip_report:
        import resource

        with tempfile.TemporaryDirectory() as tmp:
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            proc = subprocess.run([sys.executable, "-W", "ignore", "-m", "rail_dyn.cli",
                                   "reproduce", "article2", "--out", tmp], cwd=ROOT,
                                  capture_output=True, text=True,
                                  env={**os.environ, "PYTHONPATH": str(ROOT)})
            dt = time.perf_counter() - t0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        status = "ok" if proc.returncode == 0 else f"FAILED: {proc.stderr.strip()[-300:]}"
        print(f"rail-dyn reproduce article2 (full): {dt:.1f} s wall (target ≤ 15 s), {cpu:.1f} "
              f"CPU-s — {status}"
              f"  [{load()}]")


if __name__ == "__main__":
    main()
