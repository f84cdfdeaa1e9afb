"""Benchmark: the dashboard's dispersion map after a layer edit, alone and beside the
critical-speed estimate (issue 9's layer-edit target).

After a layer edit the dashboard's store builds the soil table, then computes the dispersion
map (``compute.dispersion``: ``rd.dispersion_map`` on 60 f × 100 k with three modal curves) on
``compute.SIDE_EXECUTOR`` while its own thread computes the critical-speed estimate
(``compute.critical``: the GIL-bound refined sweep) — store.Computation.run. Whatever the map
holds the GIL for, the sweep waits, and the map waits for the sweep each time it takes the GIL
back. So this prints, per rail_dyn tree, medians over edits of the edited Ledsgaard default
(layer 2's c_S changed, a new soil each time: no cache hits):

- the map alone in process: wall and CPU seconds (``time.process_time``: every thread of the
  process — the map's own, its modal-search worker, numba's kernel threads);
- the critical-speed estimate alone (wall);
- both beside each other as the store runs them: the estimate's wall, the map's wall, and the
  estimate's slowdown beside the map (beside − alone: the map's GIL-held share, as the sweep
  feels it);
- the process CPU seconds of the pair.

Each tree runs in its own process (its numba cache warmed first); trees alternate ``--rounds``
times in the same window, and ``uptime``'s load is printed before and after.

    PYTHONPATH=$PWD python benchmarks/bench_map.py [--base /tmp/s14-base] [--rounds 3] [--edits 5]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

TARGET_MAP_S = 0.06


def _worker(edits: int) -> dict:
    """Figures of the rail_dyn on sys.path (run in a fresh process)."""
    from rail_dyn.dashboard import compute
    from rail_dyn.dashboard.state import DashboardState
    from rail_dyn.soil import kernel

    kernel.warm_up()
    st = DashboardState()
    counter = iter(range(10_000))

    def edited():
        # a new c_S of the soft layer each call: every product is computed afresh
        df = st.site.layers.copy()
        df.loc[1, "cs"] = 43.0 + 0.013 * next(counter)
        st.site.layers = df
        inp = st.inputs
        compute.run_case(inp)             # the soil table, as the store builds it first
        return inp

    def timed(fn):
        t, c = time.perf_counter(), time.process_time()
        fn()
        return time.perf_counter() - t, time.process_time() - c

    first = edited()                      # loads every compiled function once
    compute.critical(first)
    compute._dispersion(first)
    rows: dict[str, list[float]] = {k: [] for k in (
        "map_wall", "map_cpu", "critical_alone", "critical_beside", "map_beside",
        "pair_cpu")}
    for _ in range(edits):
        inp = edited()
        wall, cpu = timed(lambda inp=inp: compute._dispersion(inp))
        rows["map_wall"].append(wall)
        rows["map_cpu"].append(cpu)
        inp = edited()
        rows["critical_alone"].append(timed(lambda inp=inp: compute.critical(inp))[0])
        inp = edited()

        def side(inp=inp) -> float:
            t = time.perf_counter()
            compute.dispersion(inp)
            return time.perf_counter() - t

        c0 = time.process_time()
        fut = compute.SIDE_EXECUTOR.submit(side)
        rows["critical_beside"].append(timed(lambda inp=inp: compute.critical(inp))[0])
        rows["map_beside"].append(fut.result())
        rows["pair_cpu"].append(time.process_time() - c0)
    return rows


def _run_tree(tree: str, edits: int) -> dict:
    env = dict(os.environ, PYTHONPATH=tree)
    out = subprocess.run([sys.executable, __file__, "--worker", "--edits", str(edits)],
                         env=env, cwd=tree, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", default=None, help="a second rail_dyn tree (e.g. /tmp/s14-base)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--edits", type=int, default=5)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(_worker(args.edits)))
        return
    here = str(Path(__file__).resolve().parents[1])
    trees = {"this tree": here} | ({"base": args.base} if args.base else {})
    print(f"start: {_load()}; {args.rounds} rounds × {args.edits} edits per tree")
    rows: dict[str, dict[str, list[float]]] = {name: {} for name in trees}
    for r in range(args.rounds):
        for name, tree in (trees.items() if r % 2 == 0 else reversed(trees.items())):
            for k, v in _run_tree(tree, args.edits).items():
                rows[name].setdefault(k, []).extend(v)
    print(f"end:   {_load()}")
    print(f"medians (s) over {args.rounds * args.edits} edits each; target: map ≤ "
          f"{TARGET_MAP_S} s wall in process")
    head = ("map wall", "map CPU", "crit alone", "crit beside", "slowdown", "map beside",
            "pair CPU")
    print(f"{'tree':<10}" + "".join(f"{h:>13}" for h in head))
    for name, d in rows.items():
        med = {k: statistics.median(v) for k, v in d.items()}
        vals = (med["map_wall"], med["map_cpu"], med["critical_alone"], med["critical_beside"],
                med["critical_beside"] - med["critical_alone"], med["map_beside"],
                med["pair_cpu"])
        print(f"{name:<10}" + "".join(f"{v:13.3f}" for v in vals))


if __name__ == "__main__":
    main()
