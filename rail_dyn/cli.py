"""The ``rail-dyn`` command line.

::

    rail-dyn run scenario.toml [--out DIR]                 one simulation per scenario speed
    rail-dyn sweep scenario.toml --speeds 20:300:10        DAF versus speed (km/h)
    rail-dyn study study.toml --out DIR [--scheduler ADDR | --dask-local N] [--threads N]
    rail-dyn presets                                       preset sites, tracks, trains
    rail-dyn reproduce article1|article2 --out DIR [--quick]

Exit codes: 0 ok, 1 failure, 2 bad input (a one-line message on stderr, no traceback).
Speeds on the command line are in km/h; files and tables inside are SI.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from .units import kmh_to_ms, m_to_mm, ms_to_kmh

if TYPE_CHECKING:
    from .results import Result
    from .scenario import Scenario

__all__ = ["main", "parse_speeds", "BadInput"]

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2


class BadInput(ValueError):
    """A user error on the command line."""


MAX_SPEEDS = 10_000
"""Most speeds one ``--speeds`` argument may give (a typo like 1:1e9:1 must not hang)."""


def parse_speeds(text: str) -> list[float]:
    """``START:STOP:STEP`` (inclusive of STOP when it falls on the grid) or ``V1,V2,...``, km/h →
    list of km/h values (finite, > 0, at most :data:`MAX_SPEEDS`).

    >>> parse_speeds("20:60:20")
    [20.0, 40.0, 60.0]
    >>> parse_speeds("nan")
    Traceback (most recent call last):
    ...
    rail_dyn.cli.BadInput: --speeds 'nan': speeds must be finite numbers > 0 km/h
    """
    usage = f"--speeds {text!r:.60}: use START:STOP:STEP or V1,V2,... in km/h"
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise BadInput(usage)
            start, stop, step = parts
            if not all(math.isfinite(x) for x in parts):
                raise BadInput(f"--speeds {text!r:.60}: START, STOP and STEP must be finite")
            if step <= 0 or stop < start:
                raise BadInput(f"--speeds {text!r:.60}: need START <= STOP and STEP > 0")
            n = int(round((stop - start) / step + 1e-9 * max(1.0, stop))) + 1
            if n > MAX_SPEEDS:
                raise BadInput(f"--speeds {text!r:.60}: {n} speeds; at most {MAX_SPEEDS}")
            vals = [start + i * step for i in range(n) if start + i * step <= stop + 1e-9]
        else:
            vals = [float(p) for p in text.split(",") if p.strip()]
    except BadInput:
        raise
    except (ValueError, OverflowError):
        raise BadInput(usage) from None
    if not vals:
        raise BadInput(f"--speeds {text!r:.60}: empty speed list")
    if len(vals) > MAX_SPEEDS:
        raise BadInput(f"--speeds {text!r:.60}: {len(vals)} speeds; at most {MAX_SPEEDS}")
    if not all(math.isfinite(v) and v > 0 for v in vals):
        raise BadInput(f"--speeds {text!r:.60}: speeds must be finite numbers > 0 km/h")
    return vals


class _OneLineErrorParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr (exit 2), like every other bad input:
    the full usage is one ``--help`` away."""

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE (see PROG --help)`` and exit with code 2."""
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    p = _OneLineErrorParser(
        prog="rail-dyn",
        description="Railway track deflection on soft layered ground: simulations, speed sweeps, "
                    "parameter studies and thesis reproduction reports.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    r = sub.add_parser("run", help="simulate a scenario at each of its speeds (CSV + PNG)",
                       description="Simulate the scenario at each of its speeds; write history, "
                                   "snapshot and spectrum CSV files and a PNG per speed.")
    r.add_argument("scenario", help="scenario TOML file")
    r.add_argument("--out", default="rail_dyn_run", help="output directory (default %(default)s)")
    r.add_argument("--method", choices=("moving", "finite"), help="override the scenario solver")
    _soil_model_options(r)

    s = sub.add_parser("sweep", help="peaks and DAF versus speed for a scenario",
                       description="Speed sweep of a scenario: peak up/down, peak-to-peak and DAF "
                                   "(relative to the lowest speed) → sweep.csv and sweep.png.")
    s.add_argument("scenario", help="scenario TOML file")
    s.add_argument("--speeds", required=True,
                   help="km/h: START:STOP:STEP (e.g. 20:300:10) or a list V1,V2,...")
    s.add_argument("--out", default="rail_dyn_sweep", help="output directory")
    s.add_argument("--method", choices=("moving", "finite"), help="override the scenario solver")
    _soil_model_options(s)
    s.add_argument("--refine", action=argparse.BooleanOptionalAction, default=True,
                   help="refine every local DAF maximum to 1 km/h (default: on)")

    st = sub.add_parser("study", help="run a parameter study (resumable)",
                        description="Run every case of a study file. Finished cases are kept in "
                                    "OUT/cases/ and skipped when the command is run again.")
    st.add_argument("study", help="study TOML file")
    st.add_argument("--out", required=True, help="study directory (created; resumable)")
    g = st.add_mutually_exclusive_group()
    g.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address, tcp://host:8786")
    g.add_argument("--dask-local", metavar="N", type=int,
                   help="start a local Dask cluster of N worker processes")
    g.add_argument("--threads", metavar="N", type=int, help="in-process threads (default: CPUs)")
    st.add_argument("--no-progress", action="store_true", help="no progress bar")

    sub.add_parser("presets", help="list the preset sites, tracks and trains",
                   description="List the preset sites, tracks and trains.")

    rp = sub.add_parser("reproduce", help="regenerate the thesis figures as an HTML report",
                        description="Regenerate Article I or II figures: OUT/report.html "
                                    "(self-contained, offline) and OUT/*.png.")
    rp.add_argument("article", choices=("article1", "article2"))
    rp.add_argument("--out", required=True, help="output directory")
    rp.add_argument("--quick", action="store_true",
                    help="fewer speeds and a coarser resolution (a fast smoke run)")

    gr = sub.add_parser("ground", help="ground vibration beside the track at receivers",
                        description="Surface vibration around the train for each scenario "
                                    "speed: receiver table and band spectra (CSV) and a PNG.")
    gr.add_argument("scenario", help="scenario TOML file")
    gr.add_argument("--y", required=True, metavar="D1,D2,...",
                    help="receiver distances from the track's centre line, m (e.g. 0,5,10,20,40)")
    gr.add_argument("--out", default="rail_dyn_ground", help="output directory")
    gr.add_argument("--quantity", choices=("displacement", "velocity", "acceleration"),
                    default="displacement", help="quantity of the field image")
    return p


def _soil_model_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--soil-model", choices=("scenario", "linear", "ledsgaard"),
                   default="scenario",
                   help="soil model: the scenario's [soil_model] (default), linear (ignore it) "
                        "or ledsgaard (the documented strain-compatible Ledsgaard curves)")
    p.add_argument("--strain-ratio", type=float, metavar="R",
                   help="effective/maximum strain of the strain-compatible soil, in (0, 1]")
    p.add_argument("--sublayer", type=float, metavar="M",
                   help="largest sublayer thickness (m, > 0) of the strain-compatible soil")


def _soil_model_scenario(s: Scenario, args: argparse.Namespace) -> Scenario:
    """The scenario with the --soil-model/--strain-ratio/--sublayer overrides applied
    (validated like the file: a bad value names [soil_model] and the key)."""
    import dataclasses

    from . import scenario as sc

    if args.soil_model == "linear":
        if args.strain_ratio is not None or args.sublayer is not None:
            raise ValueError("--strain-ratio/--sublayer need a strain-compatible soil model "
                             "(not --soil-model linear)")
        return dataclasses.replace(s, soil_model=None)
    d = s.to_dict()
    if args.soil_model == "ledsgaard":
        d["soil_model"] = {"model": "equivalent_linear", "preset": "ledsgaard"}
    over = {k: v for k, v in (("strain_ratio", args.strain_ratio),
                              ("sublayer", args.sublayer)) if v is not None}
    if over:
        if "soil_model" not in d:
            raise ValueError("--strain-ratio/--sublayer: the scenario has no [soil_model] "
                             "(add one, or use --soil-model ledsgaard)")
        d["soil_model"].update(over)
    return sc.Scenario.from_dict(d, source=f"{args.scenario} (with the command-line options)")


def _fmt_mm(v: float) -> str:
    return f"{m_to_mm(v):+.2f} mm"


def cmd_run(args: argparse.Namespace) -> int:
    """``rail-dyn run``: one simulation per scenario speed → CSV files and a PNG per speed."""
    import dataclasses

    from . import scenario as sc
    from .solvers import simulate

    s = _soil_model_scenario(sc.load(args.scenario), args)
    if args.method:
        s = dataclasses.replace(s, solver=dataclasses.replace(s.solver, method=args.method))
    soil, track, train = s.build()
    opts = s.solver_kwargs(track)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for v in s.speeds:
        tag = f"{ms_to_kmh(v):.0f}kmh"
        res = simulate(soil, track, train, v, method=s.solver.method, **opts)
        for kind in ("history", "snapshot", "spectrum", "peaks"):
            res.to_csv(out / f"{tag}_{kind}.csv", kind=kind)
        _run_png(res, out / f"{tag}.png")
        print(f"{ms_to_kmh(v):7.1f} km/h  peak up {_fmt_mm(res.peak_up)}  down "
              f"{_fmt_mm(res.peak_down)}  peak-to-peak {m_to_mm(res.peak_to_peak):.2f} mm  "
              f"→ {out / tag}_*.csv")
        sol = res.meta.get("equivalent_linear")
        if sol is not None:
            _soil_csv(sol, out / f"{tag}_soil.csv")
            j = int(sol.peak_strain.argmax())
            print(f"{'':9}strain-compatible soil: {len(sol.iterations)} iterations, largest "
                  f"strain {100 * sol.peak_strain[j]:.3g} % at {sol.depth[j]:.2f} m "
                  f"(G/G_max {sol.modulus_ratio[j]:.2f}) → {out / tag}_soil.csv")
    return EXIT_OK


def _soil_csv(sol: object, path: Path) -> None:
    """The strain-compatible state per sublayer (SI units) as CSV."""
    import csv

    rows = sol.table()
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def _run_png(res: Result, path: Path) -> None:
    from . import plots
    from .reports.render import ensure_backends, save_png

    hv = ensure_backends()
    if res.is_moving:  # the steady-state profile, cropped around the train
        from .reports.common import history_overlay, profile_overlay

        label = f"{ms_to_kmh(res.speed):.0f} km/h"
        panels = [profile_overlay({label: res}, "Deflection along the track (train frame)"),
                  history_overlay({label: res}, "History at a fixed point")]
    else:
        panels = [plots.snapshot_from_result(res, float(res.t[len(res.t) // 2])),
                  plots.history_from_result(res)]
    save_png(hv.Layout(panels).cols(1), path)


def cmd_sweep(args: argparse.Namespace) -> int:
    """``rail-dyn sweep``: peaks and DAF versus speed (refined maxima) → sweep.csv, sweep.png."""
    from . import scenario as sc
    from .sweeps import speed_sweep

    s = _soil_model_scenario(sc.load(args.scenario), args)
    speeds = [kmh_to_ms(v) for v in parse_speeds(args.speeds)]
    method = args.method or s.solver.method
    soil, track, train = s.build()
    tab = speed_sweep(soil, track, train, speeds, method, refine=args.refine,
                      **s.solver_kwargs(track))
    tab.insert(1, "speed_kmh", ms_to_kmh(tab["speed"].to_numpy()))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tab.to_csv(out / "sweep.csv", index=False)
    from . import plots
    from .reports.render import ensure_backends, save_png

    ensure_backends()
    save_png(plots.speed_curves_from_table(tab), out / "sweep.png")
    print(tab.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
    for note in tab.attrs["warnings"]:
        print(f"note: {note}")
    if tab.attrs["maxima"]:
        print("refined DAF maxima: " + ", ".join(
            f"{d:.2f} at {ms_to_kmh(v):.1f} km/h" for v, d in tab.attrs["maxima"]))
    i = int(tab["daf"].idxmax())
    print(f"max DAF {tab['daf'][i]:.2f} at {tab['speed_kmh'][i]:.1f} km/h → {out / 'sweep.csv'}")
    return EXIT_OK


def cmd_study(args: argparse.Namespace) -> int:
    """``rail-dyn study``: run a (resumable) parameter study."""
    from .studies import load_study, run_study

    study = load_study(args.study)
    cluster = client = None
    t0 = time.perf_counter()
    try:
        if args.dask_local is not None:
            if args.dask_local < 1:
                raise BadInput("--dask-local N: N must be >= 1")
            from distributed import Client, LocalCluster

            cluster = LocalCluster(n_workers=args.dask_local, threads_per_worker=1,
                                   processes=True, dashboard_address=None)
            client = Client(cluster)
            executor = client
        elif args.scheduler:
            executor = args.scheduler
        elif args.threads is not None:
            if args.threads < 1:
                raise BadInput("--threads N: N must be >= 1")
            executor = args.threads
        else:
            executor = None
        res = run_study(study, out=args.out, executor=executor, progress=not args.no_progress)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    dt = time.perf_counter() - t0
    print(f"{study.name}: {study.n_cases} cases ({res.n_computed} computed, {res.n_skipped} "
          f"resumed) in {dt:.1f} s → {Path(args.out) / 'results.csv'}")
    return EXIT_OK


def cmd_presets(args: argparse.Namespace) -> int:
    """``rail-dyn presets``: list the preset sites, tracks and trains."""
    from . import presets

    print("sites:")
    for name, desc in presets.sites().items():
        print(f"  {name:26s} {desc}")
    print("tracks:")
    for name, desc in presets.tracks().items():
        print(f"  {name:26s} {desc}")
    print("trains (train.kind):")
    from .scenario import TRAIN_KINDS

    for kind in TRAIN_KINDS:
        print(f"  {kind:26s} X2000 test train, {kind} loads")
    return EXIT_OK


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``rail-dyn reproduce``: regenerate a thesis article's figures."""
    import importlib

    from .reports import REPORTS

    mod = importlib.import_module(REPORTS[args.article])
    t0 = time.perf_counter()
    path = mod.build(Path(args.out), quick=args.quick)
    print(f"{args.article}: report {path} ({time.perf_counter() - t0:.1f} s)")
    return EXIT_OK


def cmd_ground(args: argparse.Namespace) -> int:
    from .ground.cli import run_ground

    run_ground(args.scenario, args.y, args.out, quantity=args.quantity)
    return EXIT_OK


COMMANDS = {"run": cmd_run, "sweep": cmd_sweep, "study": cmd_study, "presets": cmd_presets,
            "reproduce": cmd_reproduce, "ground": cmd_ground}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rail-dyn`` console script; returns the exit code."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        return int(exc.code or 0)
    try:
        return COMMANDS[args.command](args)
    except (ValueError, KeyError, FileNotFoundError) as err:  # user errors: one line, code 2
        msg = str(err.args[0]) if isinstance(err, KeyError) and err.args else str(err)
        line = msg.splitlines()[0] if msg else type(err).__name__
        print(f"rail-dyn {args.command}: error: {line}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # e.g. `rail-dyn presets | head`: the reader went away
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"rail-dyn {args.command}: interrupted", file=sys.stderr)
        return EXIT_FAILURE
    except Exception as err:  # noqa: BLE001 - a failure, not a user error: still one line
        print(f"rail-dyn {args.command}: failed: {type(err).__name__}: {err}", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
