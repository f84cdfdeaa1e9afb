"""Critical-speed estimate of a layer edit (issue 9, H14a): prints figures, asserts nothing.

Times ``rail_dyn.dashboard.compute.critical(inputs)`` in process — ``rd.critical_speed`` with the
dashboard's options (fine grid, ``fill_tol``), the soil table already built by the edit's first
solve (``compute.run_case``), as on the served page after "soil table ready" — on the edited
Ledsgaard default (c_S of layer 2 changed, a new case each repetition), on every preset site
with Model 1, on Ledsgaard with Models 2 and 3, and on a Winkler bed with Models 1, 2 and 3
(k changed each repetition). Each case: wall time and process CPU time (all threads: the soil's
Rayleigh minimum runs on a side thread), medians over the repetitions, the number of moving
solves and the governing critical speed.

With ``--base DIR`` the same cases run on a second source tree (e.g. /tmp/s14-base) in the same
window, rounds alternating between the trees, and the ratio base/this is printed; the verdicts
(governing critical speed) of both are shown side by side. The trees run in subprocesses (each
its own numba cache and rail_dyn).

Run: ``PYTHONPATH=$PWD .venv/bin/python benchmarks/bench_critical.py [--base /tmp/s14-base]
[--reps 3] [--rounds 2] [--quick]`` (``--quick``: the edited default, Models 2/3 and Model 2
on a Winkler bed only).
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

HERE = Path(__file__).resolve().parent.parent


def _cases(quick: bool) -> list[tuple[str, str, str]]:
    """(label, site preset or 'winkler', track model key)."""
    from rail_dyn import presets

    out = [("ledsgaard edited (default)", "ledsgaard", "model1"),
           ("ledsgaard model2", "ledsgaard", "model2"),
           ("ledsgaard model3", "ledsgaard", "model3"),
           ("winkler model2", "winkler", "model2")]  # lightly damped: ~10⁶ points per sweep
    if not quick:
        out += [(f"{site} model1", site, "model1") for site in presets.sites()
                if site != "ledsgaard"]
        out.append(("winkler model1", "winkler", "model1"))
        out.append(("winkler model3", "winkler", "model3"))
    return out


def worker(reps: int, quick: bool) -> None:
    """Time every case ``reps`` times in this process; print one JSON line."""
    import math
    import warnings

    warnings.simplefilter("ignore")
    from rail_dyn.dashboard import compute
    from rail_dyn.dashboard.state import TRACK_MODELS, DashboardState
    from rail_dyn.soil import kernel

    kernel.warm_up()
    out = {}
    for label, site, model in _cases(quick):
        st = DashboardState()
        if site == "winkler":
            st.site.foundation = "winkler"
        else:
            st.site.preset = site
        st.track.model = next(lab for lab, key in TRACK_MODELS.items() if key == model)

        def edited(i: int, st=st, site=site):
            if site == "winkler":
                st.site.winkler_k = 50e6 * (1.0 + 1e-3 * (i + 1))
            else:
                df = st.site.layers.copy()
                row = min(1, len(df) - 1)
                df.loc[row, "cs"] = float(df.loc[row, "cs"]) * (1.0 + 2e-3 * (i + 1))
                st.site.layers = df
            return st.inputs

        walls, cpus = [], []
        for i in range(reps + 1):  # the first: JIT, imports, caches of the case
            inp = edited(i)
            compute.run_case(inp)  # the edit's soil table, before the estimate (as served)
            c0, t0 = time.process_time(), time.perf_counter()
            crit = compute.critical(inp)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            if i:
                walls.append(wall)
                cpus.append(cpu)
        table = crit.sweep_table if crit is not None else None
        out[label] = {"wall": walls, "cpu": cpus,
                      "n_solves": None if table is None else table.attrs["n_solves"],
                      "critical_kmh": (math.nan if crit is None else crit.sweep * 3.6)}
    print("RESULT " + json.dumps(out))


def _run(tree: Path, reps: int, quick: bool) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--reps", str(reps)]
    if quick:
        cmd.append("--quick")
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=str(tree),
                          check=True)
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
    return json.loads(line[len("RESULT "):])


def _load() -> str:
    return "load avg " + " / ".join(f"{x:.2f}" for x in os.getloadavg())


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, default=None, help="a second source tree to compare")
    ap.add_argument("--reps", type=int, default=3, help="repetitions per case and round")
    ap.add_argument("--rounds", type=int, default=2, help="rounds (trees alternate)")
    ap.add_argument("--quick", action="store_true",
                    help="the default, Models 2/3, Winkler Model 2 only")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(args.reps, args.quick)
        return
    trees = {"this": HERE}
    if args.base is not None:
        trees = {"base": args.base.resolve(), "this": HERE}
    print(f"compute.critical in process; {args.rounds} rounds × {args.reps} reps per tree; "
          f"start {_load()}")
    runs: dict[str, list[dict]] = {name: [] for name in trees}
    for r in range(args.rounds):
        for name, tree in trees.items():
            runs[name].append(_run(tree, args.reps, args.quick))
            print(f"  round {r + 1} {name:4s} done, {_load()}", flush=True)
    labels = list(runs["this"][0])
    head = f"{'case':34s}" + "".join(f"{name + ' wall':>11s}{name + ' cpu':>11s}" for name in trees)
    if "base" in trees:
        head += f"{'cpu ratio':>10s}"
    head += f"{'solves':>8s}  critical km/h"
    print(head)
    for label in labels:
        row = f"{label:34s}"
        med = {}
        for name in trees:
            wall = [w for run in runs[name] for w in run[label]["wall"]]
            cpu = [c for run in runs[name] for c in run[label]["cpu"]]
            med[name] = statistics.median(cpu)
            row += f"{statistics.median(wall):10.3f}s{statistics.median(cpu):10.3f}s"
        if "base" in trees:
            row += f"{med['base'] / med['this']:9.2f}×"
        last = {name: runs[name][-1][label] for name in trees}
        row += f"{last['this']['n_solves']!s:>8s}  " + " / ".join(
            f"{name} {last[name]['critical_kmh']:.2f}" for name in trees)
        print(row)
    up = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    print(f"end {_load()}; uptime: {up}")


if __name__ == "__main__":
    main(sys.argv[1:])
