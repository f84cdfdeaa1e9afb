"""Benchmark: the dashboard's two engine calls after a layer edit (issue 9's target).

After a layer edit the dashboard builds the soil table, then computes ``rd.critical_speed``
(its three estimates and the refined 149-speed sweep) and ``rd.dispersion_map`` (60 f × 100 k
and three modal curves) on two threads beside each other. Issue 9 wants every pane within 0.5 s
of the table, so these two together must take well under 0.5 s wall on the 2-core machine.

For the default site (Ledsgaard, Model 1 preset, X2000 axles, bell coupling, f_max 30 Hz) and
edited variants (top-layer E, a layer's thickness, a removed layer) this prints, per case, the
wall and CPU seconds (``time.process_time``, all threads) of the table, of each call alone, and
of the two run beside each other on two threads as the dashboard's store does. Every case is a
new soil (no cache hits). With ``--compare PATH`` the same script runs a second time on the
rail_dyn found under PATH (e.g. /work/main) and both are printed.

    PYTHONPATH=$PWD python benchmarks/bench_dispersion.py [--compare /work/main]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time

TARGET_S = 0.5


def _cases():
    import rail_dyn as rd

    base = rd.presets.site("ledsgaard")
    lay = list(base.layers)
    out = {"Ledsgaard (default)": base}
    out["top-layer E x1.5"] = rd.SoilProfile(
        [rd.Layer(lay[0].thickness, 1.5 * lay[0].E, lay[0].nu, lay[0].rho, lay[0].eta)]
        + lay[1:], damping=base.damping)
    out["clay layer 3.0 -> 4.0 m"] = rd.SoilProfile(
        lay[:1] + [rd.Layer(4.0, lay[1].E, lay[1].nu, lay[1].rho, lay[1].eta)] + lay[2:],
        damping=base.damping)
    out["third layer removed"] = rd.SoilProfile(lay[:2] + lay[3:], damping=base.damping)
    return out


def _timed(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def run_here() -> list[dict]:
    """Time every case with the rail_dyn on sys.path (one process, warm JIT, cold soil)."""
    import dataclasses

    import rail_dyn as rd
    import rail_dyn.plots  # noqa: F401  (the dashboard has it imported: not part of the figure)
    from rail_dyn.dashboard import compute
    from rail_dyn.dashboard.state import DashboardState
    from rail_dyn.soil.kernel import warm_up

    warm_up()
    inputs0 = DashboardState().inputs
    # warm the Python paths once on a soil no case uses
    lay = list(inputs0.soil.layers)
    warm = rd.SoilProfile([rd.Layer(lay[0].thickness, 1.01 * lay[0].E, lay[0].nu, lay[0].rho,
                                    lay[0].eta)] + lay[1:], damping=inputs0.soil.damping)
    w_in = dataclasses.replace(inputs0, soil=warm)
    compute.run_case(w_in, method="moving")
    compute.critical(w_in)
    compute._dispersion(w_in)
    rows = []
    for name, soil in _cases().items():
        row = {"case": name}
        for mode in ("alone", "beside"):
            # a fresh copy of the soil each time: equal profiles share cached tables, so vary
            # the density by 1e-12 relative (no physical change, a new cache key)
            lay = list(soil.layers)
            eps = 1.0 + (1e-12 if mode == "beside" else 0.0)
            s = rd.SoilProfile([rd.Layer(la.thickness, la.E, la.nu, la.rho * eps, la.eta)
                                for la in lay], damping=soil.damping)
            inp = dataclasses.replace(inputs0, soil=s)
            _, w, c = _timed(lambda inp=inp: compute.run_case(inp, method="moving"))
            row[f"table_{mode}"] = (w, c)
            if mode == "alone":
                crit, w, c = _timed(lambda inp=inp: compute.critical(inp))
                row["critical"] = (w, c)
                row["result"] = (crit.sweep * 3.6, crit.sweep_daf, crit.track_soil_dispersion,
                                 crit.soil_rayleigh_min)
                _, w, c = _timed(lambda inp=inp: compute._dispersion(inp))
                row["dispersion"] = (w, c)
            else:
                def both(inp=inp):
                    t = threading.Thread(target=compute._dispersion, args=(inp,))
                    t.start()
                    compute.critical(inp)
                    t.join()
                _, w, c = _timed(both)
                row["beside"] = (w, c)
        rows.append(row)
    return rows


def _print(label: str, rows: list[dict], load: tuple) -> None:
    print(f"\n{label}   (load before: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f})")
    print(f"{'case':26s} {'table':>13s} {'critical':>13s} {'dispersion':>13s} "
          f"{'both beside':>13s}   (wall s / CPU-s; target: both beside ≤ {TARGET_S} s wall)")
    for r in rows:
        cells = [f"{r[k][0]:5.3f}/{r[k][1]:5.3f}" for k in ("table_alone", "critical",
                                                             "dispersion", "beside")]
        print(f"{r['case']:26s} " + " ".join(f"{c:>13s}" for c in cells))
    for r in rows:
        v, daf, cd, cr = r["result"]
        print(f"  {r['case']:24s} critical {v:7.2f} km/h, DAF {daf:.4f}, "
              f"track-soil {cd:6.2f} m/s, soil Rayleigh min {cr:6.2f} m/s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compare", help="also run on the rail_dyn under this path (e.g. /work/main)")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.json:
        print(json.dumps(run_here()))
        return
    import rail_dyn

    runs = [("this tree: " + os.path.dirname(os.path.dirname(rail_dyn.__file__)), None)]
    if args.compare:
        runs.append((f"compare: {args.compare}", args.compare))
    print(f"cores: {os.cpu_count()}")
    for label, path in runs:
        load = os.getloadavg()
        if path is None:
            rows = run_here()
        else:
            env = dict(os.environ, PYTHONPATH=path)
            out = subprocess.run([sys.executable, __file__, "--json"], env=env, check=True,
                                 capture_output=True, text=True).stdout
            rows = json.loads(out.strip().splitlines()[-1])
        _print(label, rows, load)
    print(f"\nload after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
