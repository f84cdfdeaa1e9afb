"""Benchmark of the finite-track solver: Ledsgaard site, X2000 axles, 200 km/h, default settings.

For Models 1–3 (Model 1 with the thesis's axial DOF — the default — and vertical-only) each
case runs in its own Python process (so that the peak memory, ru_maxrss, is that case's alone):
one cold run (soil table computed), then the timed warm run (table cached). Printed beside the
figures of the issue ("today": Model 1 5.4 s warm, Models 2/3 48 s / 61 s on a quiet machine)
and — with ``--baseline DIR``, a checkout of the code before issue 11 (e.g.
``git archive e57aca2 | tar -x -C DIR``) — the baseline timed in the same run, so that the ratio
is measured under the same machine load. Targets (2-core machine): Model 1 warm ≤ 3 s, Models 2
and 3 ≤ 10 s per speed and ≤ 1 GiB.

    .venv/bin/python benchmarks/bench_finite.py [--baseline DIR] [--only model2]

Prints the machine load (``os.getloadavg``) before and after: on a shared machine compare the
ratios, not the absolute seconds. "CPU s" is the warm run's process CPU time (all threads): on a
loaded machine the wall time is that divided by the share of the cores the run gets; "sys s" the
system part of it (threads spinning or contending for the GIL show up there).

Measured 2026-12-16 on the shared 2-core machine at load average 15–20 (7 helpers), warm s per
speed, baseline = e57aca2 in the same run: Model 1 (with EA) 10.2 s vs 72.4 s (7.1×), Model 1
vertical-only 7.7 s vs 67.4 s (8.8×), Model 2 12.4 s vs 820 s (66×; the old dense route with two
worker threads degrades worst under load), Model 3 158 s (baseline not finished); peak RSS
306–369 MiB; 241 frequencies (T = 8 s) instead of 481 (T = 16 s).

Measured 2026-12-16 11:02 UTC (session 9) at load average 6.6–8.6, warm wall s / CPU s: Model 1
(EA default) 2.92 / 1.96, vertical-only 4.25 / 1.47, Model 2 6.60 / 2.87, Model 3 28.1 / 9.97;
cold 7.4–33.5 s; peak RSS 309–346 MiB.

Measured 2026-12-16 13:49–14:06 UTC (session 10, with a batched GMRES that was then not kept;
baseline = main 73d92af in the same run) at load average 8.5 → 13.4, warm wall s / CPU s
(baseline CPU s): Model 1 (EA) 26.0 / 4.38 (4.69), vertical-only 8.8 / 2.61 (2.41), Model 2
36.5 / 8.07 (8.73), Model 3 154.6 / 22.5 (22.0); T = 16 s, 481 frequencies; first progress
report 2.4–7.8 s wall (at this load); peak RSS 415–465 MiB. At this load the wall times say
nothing about the targets, and CPU s vary by ±15 % between identical runs.

Measured 2026-12-16 16:59–17:12 UTC (session 11; baseline = main 7dbdfe7 in the same run,
``--baseline /work/main``) at load average 9.6 → 14.2 (four helpers), warm wall s / CPU s
(baseline wall s / CPU s): Model 1 (EA) 19.2 / 3.54 (19.5 / 4.37, 1.24×), vertical-only
2.84 / 1.26 (8.30 / 2.15, 1.70×), Model 2 15.0 / 4.08 (28.6 / 6.82, 1.67×), Model 3 77.0 / 13.4
(74.5 / 22.3, 1.66×); T = 12 s, 361 frequencies (main: 16 s, 481); peak RSS 313–315 MiB (main
368–423 MiB quiet); first progress report 0.2–2.9 s wall at this load. The baseline's two
worker threads show less CPU under load than on the quiet machine (main quiet: Model 1 8.77 CPU s
for 7.47 s wall, two threads contending for the GIL), so these ratios understate the quiet one.
(That run used e^{εT} = 5 on the 12 s window; the final 6 changes no cost.)

Measured 17:26–17:31 UTC (session 11, final code, e^{εT} = 6 on the 12 s window; baseline = main
7dbdfe7 in the same run) at load average 5.9 → 5.0, warm wall s / CPU s / system s (baseline
wall s / CPU s): Model 1 (EA) 3.31 / 2.48 / 0.19 (7.25 / 3.44, 1.38×), vertical-only
1.15 / 1.14 / 0.01 (4.00 / 2.01, 1.76×), Model 2 6.82 / 3.97 / 0.15 (8.25 / 6.30, 1.59×),
Model 3 15.0 / 10.15 / 0.12 (31.9 / 17.8, 1.75×); peak RSS 313–316 MiB; first progress report
0.08–0.87 s; p2p unchanged to 0.01 mm (20.98, 21.23, 21.65, 6.39 mm).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

TODAY = {"model1": 5.4, "model1-vertical": 5.4, "model2": 48.0, "model3": 61.0}
"""Warm seconds per speed before issue 11 (issue text, quiet 2-core machine)."""

CASES = {
    "model1": "rd.presets.track('model1')",
    "model1-vertical": "rd.EulerBernoulliTrack(EA=None) if 'EA' in "
                       "rd.EulerBernoulliTrack.__dataclass_fields__ else rd.EulerBernoulliTrack()",
    "model2": "rd.presets.track('model2')",
    "model3": "rd.presets.track('model3')",
}

MAIN_S11 = {"model1": (7.47, 8.77), "model1-vertical": (3.94, 4.53), "model2": (8.42, 10.07),
            "model3": (16.88, 21.05)}
"""Warm wall s and CPU s per speed of main 7dbdfe7 on the quiet machine at the start of session 11
(load 1.5, /work/coord/s11/bench_fin_el_quiet.txt): the column 's11 main'. The same-run ratio
needs ``--baseline`` (a checkout of main)."""

TARGET_S = {"model1": 3.0, "model1-vertical": 3.0, "model2": 10.0, "model3": 10.0}
"""Issue 11 item 6: warm seconds per speed on the 2-core machine (Model 1 ≤ 3 s, Models 2/3
≤ 10 s); peak memory ≤ 1 GiB for every model."""

TARGET_MIB = 1024.0

CHILD = """
import json, os, resource, time, warnings
import rail_dyn as rd
from rail_dyn.solvers.finite import simulate_finite
warnings.simplefilter('ignore')
soil = rd.presets.site('ledsgaard')
train = rd.trains.x2000('axle')
track = {track}
v = {kmh} / 3.6
t0 = time.perf_counter()
simulate_finite(soil, track, train, v)
cold = time.perf_counter() - t0
first = []
def progress(done, total):
    if done > 0 and not first:
        first.append(time.perf_counter())
t0, c0, o0 = time.perf_counter(), time.process_time(), os.times()
try:
    res = simulate_finite(soil, track, train, v, progress=progress)
except TypeError:
    res = simulate_finite(soil, track, train, v)
warm, cpu = time.perf_counter() - t0, time.process_time() - c0
o1 = os.times()
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
diag = getattr(res, 'diagnostics', None)
print(json.dumps({{'cold': cold, 'warm': warm, 'cpu': cpu, 'rss': rss, 'p2p': res.peak_to_peak,
                  'n': res.meta['n_frequencies'], 'T': res.meta['T'],
                  'first': (first[0] - t0) if first else None,
                  'ss': None if diag is None else diag.steady_state_difference,
                  'sys': o1.system - o0.system}}))
"""


def run_case(tree: Path, key: str, kmh: float) -> dict:
    """Run one case in a fresh interpreter with ``tree`` first on the path; its JSON line."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-c", CHILD.format(track=CASES[key], kmh=kmh)],
                         env=env, capture_output=True, text=True, check=True, cwd=tree)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    args = sys.argv[1:]
    baseline = Path(args[args.index("--baseline") + 1]) if "--baseline" in args else None
    only = args[args.index("--only") + 1].split(",") if "--only" in args else list(CASES)
    speeds = ([float(s) for s in args[args.index("--speed") + 1].split(",")]
              if "--speed" in args else [200.0])
    print(f"load average before: {os.getloadavg()}")
    print(f"{'case':<16s} {'km/h':>5s} {'target':>7s} {'today':>7s} {'baseline':>9s} "
          f"{'s11 main':>8s} {'now':>7s} {'ratio':>6s} {'CPU s':>6s} {'base CPU':>8s} "
          f"{'1st prog':>8s} "
          f"{'cold':>7s} {'peak RSS':>9s} {'T s':>4s} {'freqs':>6s} {'p2p mm':>7s} "
          f"{'vs moving':>9s} {'sys s':>6s}", flush=True)
    for kmh in speeds:
        for key in only:
            base = run_case(baseline, key, kmh) if baseline is not None else None
            new = run_case(ROOT, key, kmh)
            b = f"{base['warm']:8.2f}s" if base else f"{'–':>9s}"
            bc = f"{base['cpu']:8.2f}" if base else f"{'–':>8s}"
            ratio = f"{base['cpu'] / new['cpu']:5.2f}×" if base else f"{'–':>6s}"
            ss = "–" if new["ss"] is None else f"{100 * new['ss']:+.2f} %"
            first = "–" if new["first"] is None else f"{new['first']:7.2f}s"
            print(f"{key:<16s} {kmh:5.0f} {TARGET_S[key]:6.1f}s {TODAY[key]:6.1f}s {b} "
                  f"{MAIN_S11[key][0]:7.2f}s {new['warm']:6.2f}s {ratio} {new['cpu']:6.2f} {bc} "
                  f"{first:>8s} "
                  f"{new['cold']:6.1f}s {new['rss']:5.0f} MiB {new['T']:4.0f} {new['n']:6d} "
                  f"{1e3 * new['p2p']:7.2f} {ss:>9s} {new['sys']:6.2f}", flush=True)
    print(f"load average after: {os.getloadavg()}")
    print(f"targets: Model 1 <= {TARGET_S['model1']:g} s, Models 2/3 <= {TARGET_S['model2']:g} s "
          f"per speed (warm wall, 2-core machine), peak RSS <= {TARGET_MIB:.0f} MiB; 'ratio' is "
          f"baseline CPU s / now CPU s in the same run; 's11 main' is main's quiet warm wall s "
          f"at the start of session 11 (200 km/h)")


if __name__ == "__main__":
    main()
