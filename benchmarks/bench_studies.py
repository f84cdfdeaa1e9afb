"""Benchmark of parameter studies and the Article II report (prints figures; no assertions).

1. A 200-case study (2 m peat over sand, Model 1, X2000 axles; the embankment EI varied over 200
   values; 8 speeds from 0.1 to 1.0 c_R(sand)) in-process (threads) and on a 2-worker Dask
   LocalCluster (processes): cases per second, and whether the tables are identical.
2. ``rail-dyn reproduce article2`` (full, not --quick): wall time (target ≤ 60 s).

Run: ``.venv/bin/python benchmarks/bench_studies.py [--cases N] [--skip-report]``.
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


def study(n_cases: int) -> st.Study:
    base = sc.Scenario(site=sc.SiteSpec(preset="peat_over_sand"))
    ei = tuple(float(x) for x in np.geomspace(20e6, 320e6, n_cases))
    return st.Study(base, (st.Vary("track EI", ei),),
                    st.StudySpeeds(fractions=(0.1, 0.25, 0.4, 0.55, 0.7, 0.85, 0.95, 1.0),
                                   relative_to="layer -1"), name=f"bench_{n_cases}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--skip-report", action="store_true")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    s = study(args.cases)
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")

    t0 = time.perf_counter()
    local = st.run_study(s).table
    dt_local = time.perf_counter() - t0
    print(f"in-process threads: {args.cases} cases in {dt_local:.1f} s → "
          f"{args.cases / dt_local:.1f} cases/s (includes one soil-table build)")

    from distributed import Client, LocalCluster

    t0 = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        t1 = time.perf_counter()
        remote = st.run_study(s, executor=client).table
        dt_dask = time.perf_counter() - t1
    dt_total = time.perf_counter() - t0
    print(f"Dask LocalCluster (2 processes): {args.cases} cases in {dt_dask:.1f} s → "
          f"{args.cases / dt_dask:.1f} cases/s (each worker builds its own soil table; "
          f"{dt_total:.1f} s with cluster start/stop)")
    same = local.equals(remote)
    print(f"tables identical: {same}")
    if not same:
        pd.testing.assert_frame_equal(local, remote)

    if not args.skip_report:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            proc = subprocess.run([sys.executable, "-W", "ignore", "-m", "rail_dyn.cli",
                                   "reproduce", "article2", "--out", tmp], cwd=ROOT,
                                  capture_output=True, text=True)
            dt = time.perf_counter() - t0
        status = "ok" if proc.returncode == 0 else f"FAILED: {proc.stderr.strip()[-300:]}"
        print(f"rail-dyn reproduce article2 (full): {dt:.1f} s wall (target ≤ 60 s) — {status}")


if __name__ == "__main__":
    main()
