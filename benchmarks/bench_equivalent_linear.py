"""Equivalent-linear (strain-compatible) soil benchmark (issue 13): prints figures, asserts
nothing.

A speed sweep with the strain-compatible iteration at every speed (each speed starts from the
previous speed's moduli), Ledsgaard site, Model 1, X2000 axles, speeds 20–300 km/h, through
``rd.speed_sweep(..., soil_model=ledsgaard_model(track))`` (with its refinement of the DAF
maxima); target for 50 speeds ≤ 10 s. Each iteration is a new soil (new moduli) used at one
speed: the soil is evaluated on that speed's ray only (``RayReceptance``, the coarse table's
steps inside the iteration; its rows only where the moving grid needs them), the strains on
every fourth log row with a cubic spline, computed beside the moving solve in two threads; the
final solution per speed on the ray at the sweep's ``soil_table`` ("full" by default;
``--final coarse`` for the coarse steps). Prints the sweep, its wall and CPU time
(``time.process_time``, all threads), the iterations, the kernel points, ``uptime`` and the
machine load.

``--check``: also the Ledsgaard figures at 70, 185 and 200 km/h (peaks, ratio 200/70, strain and
G/G_max in the organic clay, the longitudinal contact force) with the default (EA-set) Model 1 and
vertical-only, the time of one speed's iteration through the ray against the site table, and the
effect of the iteration's shortcuts at 70, 185 and 200 km/h — the
strain-compatible peak-to-peak with the coarse steps and the strain rows at every fourth row
(the defaults) against the full steps with strains on every row.

``--vertical``: the sweep with Model 1 vertical only (EA None) instead of the preset's default
(EA = THESIS_EA).

``--compare``: one speed's solve with the lazily evaluated ray rows (the default) against every
log row of the ray (session 9), same run: CPU-s, kernel points, the difference.

Also printed: the iteration history of every solve (the estimated distance to the fixed point
after each iteration, the stopping test) and the CPU-s and kernel points per phase (iteration
rays, strain strips, strain amplitudes, final rays).

``--reference``: the same sweep again in the same run with the session-12 methods switched off
(:data:`REFERENCE_SWITCHES`: the point depth kernel for the strain strips, one FFT per strain
component, every attempt run to 15 iterations): CPU-s and wall of both, their ratios, the
largest difference of the peak-to-peak and whether the flagged speeds agree.

Run: ``.venv/bin/python benchmarks/bench_equivalent_linear.py [n_speeds] [--final coarse]
[--no-refine] [--check] [--vertical] [--compare] [--reference]`` (default 50 speeds, final
"full", refined).
"""

from __future__ import annotations

import os
import sys
import time
import warnings

import numpy as np


def ledsgaard_figures(soil, track, train, label: str) -> None:
    """The strain-compatible peaks at 70, 185 and 200 km/h (the Article I report's speeds), the
    ratio 200/70 of peak-to-peak, the largest effective strain and smallest G/G_max in the
    organic clay (layer 2, the softest), and max|q_x|/max|q_z| of the contact forces."""
    from rail_dyn.soil.equivalent_linear import (
        RayReceptance,
        contact_forces,
        ledsgaard_model,
    )
    from rail_dyn.solvers.grids import transform_profile
    from rail_dyn.solvers.moving import load_spectrum_on_grid
    from rail_dyn.units import kmh_to_ms

    print(f"Ledsgaard strain-compatible, {label} (load {os.getloadavg()[0]:.2f}):")
    p2p = {}
    for v in (70.0, 185.0, 200.0):
        t0 = time.perf_counter()
        res = ledsgaard_model(track).simulate(soil, track, train, kmh_to_ms(v))
        dt = time.perf_counter() - t0
        sol = res.meta["equivalent_linear"]
        clay = np.array([s.layer == 1 for s in sol.sublayers])
        ratio = "q_x not modelled (EA None)"
        if track.EA is not None:
            from rail_dyn.soil.equivalent_linear import ray_moving_solution

            speed = float(kmh_to_ms(v))
            rec = RayReceptance(sol.profile, track, speed, soil_table="full")
            ms, _ = ray_moving_solution(sol.profile, track, train, speed, [], soil_table="full")
            qz, qx = contact_forces(track, ms.grid.k, speed, rec.strip(ms.grid.k),
                                    ms.H * load_spectrum_on_grid(train, ms.grid))
            Qz, Qx = transform_profile(ms.grid, qz), transform_profile(ms.grid, qx)
            ratio = f"max|q_x|/max|q_z| {np.abs(Qx).max() / np.abs(Qz).max():.3f}"
        p2p[v] = res.peak_to_peak
        print(f"  {v:5.0f} km/h: up {res.peak_up * 1e3:+.2f} mm, down {res.peak_down * 1e3:+.2f} "
              f"mm, p2p {res.peak_to_peak * 1e3:.2f} mm; organic clay: max γ_eff "
              f"{sol.effective_strain[clay].max():.2%}, min G/G_max "
              f"{sol.modulus_ratio[clay].min():.3f}; {len(sol.iterations)} iterations, "
              f"{dt:.1f} s; {ratio}")
    print(f"  ratio 200/70 of p2p: ×{p2p[200.0] / p2p[70.0]:.2f} (measured ×3.5)")


def time_routes(soil, track, train) -> None:
    """One speed's iteration through the ray (the default) against the site-table strains."""
    from rail_dyn.soil.equivalent_linear import ledsgaard_model, site_table_centreline_strains
    from rail_dyn.units import kmh_to_ms

    v = kmh_to_ms(185.0)
    t0 = time.perf_counter()
    a = ledsgaard_model(track).solve(soil, track, train, v)
    t1 = time.perf_counter()
    b = ledsgaard_model(track, strain_function=site_table_centreline_strains).solve(
        soil, track, train, v)
    t2 = time.perf_counter()
    print(f"185 km/h iteration, EA={track.EA}: ray {t1 - t0:.1f} s ({len(a.iterations)} "
          f"iterations), site table {t2 - t1:.1f} s ({len(b.iterations)}); max |ΔG/G| "
          f"{np.max(np.abs(a.modulus_ratio / b.modulus_ratio - 1)):.2%} "
          f"(load {os.getloadavg()[0]:.2f})")


def check(soil, track, train) -> None:
    import rail_dyn as rd
    import rail_dyn.soil.equivalent_linear as el
    from rail_dyn.soil.equivalent_linear import ledsgaard_model
    from rail_dyn.units import kmh_to_ms

    ledsgaard_figures(soil, track, train, f"default Model 1 (EA = {track.EA:.4g} N)")
    ledsgaard_figures(soil, rd.EulerBernoulliTrack(EA=None), train, "Model 1 vertical only "
                      "(EA None)")
    time_routes(soil, track, train)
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


class Phases:
    """CPU seconds of the calling thread (``time.thread_time``: the strain strips run in a
    second thread beside the moving solve, so process time would count them twice; numba's
    own worker thread of the ≥ 16k-point full rays is not counted) and kernel points per phase
    of the strain-compatible solves: the iteration's rays (coarse steps), its strain strips,
    its strain amplitudes, and the final solution's ray — by wrapping the module's functions
    for the run (instrumentation of this benchmark only)."""

    def __init__(self) -> None:
        import rail_dyn.soil.equivalent_linear as el
        from rail_dyn.soil.green import KERNEL_COUNTER

        self.el, self.counter = el, KERNEL_COUNTER
        self.cpu: dict[str, float] = {}
        self.points: dict[str, int] = {}
        self.calls: dict[str, int] = {}
        self.saved = (el.RayReceptance._add_rows, el._ray_strips,
                      el.CentrelineStrains.peak_shear_strain)
        self.solutions: dict[float, object] = {}

        def timed(name_of, f):
            def g(*a, **k):
                p0, c0 = self.counter.value, time.thread_time()
                try:
                    return f(*a, **k)
                finally:
                    name = name_of(a)
                    self.cpu[name] = self.cpu.get(name, 0.0) + time.thread_time() - c0
                    # approximate: the other thread's kernel points may fall into this window
                    self.points[name] = self.points.get(name, 0) + self.counter.value - p0
                    self.calls[name] = self.calls.get(name, 0) + 1
            return g

        from rail_dyn.soil.green import TABLE_RESOLUTIONS

        names = {res: name for name, res in TABLE_RESOLUTIONS.items()}
        el.RayReceptance._add_rows = timed(lambda a: f"ray rows ({names[a[0].resolution]})",
                                           self.saved[0])
        el._ray_strips = timed(lambda a: "strain strips", self.saved[1])
        el.CentrelineStrains.peak_shear_strain = timed(lambda a: "strain amplitude",
                                                      self.saved[2])

    def restore(self) -> None:
        el = self.el
        (el.RayReceptance._add_rows, el._ray_strips,
         el.CentrelineStrains.peak_shear_strain) = self.saved

    def report(self, total: float) -> None:
        for name in sorted(self.cpu):
            print(f"    {name:22s} {self.cpu[name]:6.1f} CPU-s ({self.cpu[name] / total:4.0%}), "
                  f"{self.points[name]:>10,} kernel points in {self.calls[name]} calls")
        rest = total - sum(self.cpu.values())
        print(f"    {'rest':22s} {rest:6.1f} CPU-s ({rest / total:4.0%}) (moving solves, FFTs, "
              "curves, grid rule, numba's worker thread); kernel points per phase are "
              "approximate (the two threads' calls overlap)")


def main(argv: list[str]) -> None:
    import rail_dyn as rd
    import rail_dyn.soil.equivalent_linear as el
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
    if "--vertical" in argv:
        track = rd.EulerBernoulliTrack(EA=None)
    train = rd.trains.x2000("axle")
    model = ledsgaard_model(track)
    speeds = kmh_to_ms(np.linspace(20.0, 300.0, n))
    print(f"track: Model 1 preset, EA = {track.EA} N; load before: {os.getloadavg()}; "
          f"{os.popen('uptime').read().strip()}")
    # every iteration, with its estimated distance to the fixed point (the stopping test)
    runs: list[tuple[float, object]] = []
    solve_from = el.EquivalentLinear._solve_from

    def logged(self, *a, **k):
        try:
            sol = solve_from(self, *a, **k)
        except el.EquivalentLinearError as err:
            runs.append((float(a[3]), err))
            raise
        runs.append((float(a[3]), sol))
        return sol

    el.EquivalentLinear._solve_from = logged
    # numba's compile (or cache load) of the compiled half range outside the timing, as the
    # kernel's (a new checkout compiles once, then the cache serves)
    compiled = getattr(el, "_max_shear_half_ranges", None)
    if compiled is not None:
        compiled(np.zeros((3, 1, 4)), el.HALF_RANGE_RTOL, el.HALF_RANGE_START)
    # the blocked depth kernel of the strain strips (session 12; absent in older code, which
    # this benchmark also times: the same-run base comparison)
    import importlib
    import importlib.util

    if importlib.util.find_spec("rail_dyn.soil.depth_block") is not None:
        warm = importlib.import_module("rail_dyn.soil.depth_block").warm_up
        print(f"depth kernel load/compile outside the timing: {warm():.2f} s")
    phases = Phases()
    points0 = KERNEL_COUNTER.value
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        table = rd.speed_sweep(soil, track, train, speeds, soil_model=model, soil_table=final,
                               refine=refine)
    finally:
        phases.restore()
        el.EquivalentLinear._solve_from = solve_from
    total, cpu = time.perf_counter() - t0, time.process_time() - c0
    for row in table.itertuples():
        print(f"  {ms_to_kmh(row.speed):6.1f} km/h: p2p {row.peak_to_peak * 1e3:7.2f} mm, "
              f"DAF {row.daf:5.2f}{'  (refined)' if row.refined else ''}")
    print("iteration history (per attempt: speed, iterations, estimated distance to the fixed "
          "point after each; FAILED = not converged from that start, the next start follows):")
    n_it = 0
    for v, r in runs:
        if isinstance(r, el.EquivalentLinearError):
            n_it += len(r.history)
            print(f"  {ms_to_kmh(v):6.1f} km/h: FAILED after {len(r.history)} (largest change "
                  "of G called for: " + " ".join(f"{x:.0%}" for x in r.history) + ")")
            continue
        d = [it.distance for it in r.iterations]
        n_it += len(d)
        print(f"  {ms_to_kmh(v):6.1f} km/h: {len(d):2d} — " + " ".join(f"{x:.2%}" for x in d))
    print(f"{n}-speed strain-compatible sweep (rd.speed_sweep, soil_model=ledsgaard_model, "
          f"final soil_table={final!r}, refine={refine}): {total:.1f} s wall, {cpu:.1f} s CPU "
          f"(target ≤ 10 s for 50), {len(table)} solves, {n_it} iterations "
          f"({n_it / len(table):.1f} per solve), {cpu / len(table):.2f} CPU-s per solve, "
          f"{KERNEL_COUNTER.value - points0:,} kernel points")
    phases.report(cpu)
    flagged = sorted(v for speeds_ in model._ambiguous.values() for v in speeds_)
    print("speeds with two strain-compatible states (the warm-started one in the table, "
          "another from a neighbour's state or the small-strain moduli): "
          + (", ".join(f"{ms_to_kmh(v):.1f}" for v in flagged) or "none") + " km/h")
    print(f"load after: {os.getloadavg()}")
    if "--reference" in argv:
        reference_sweep(soil, track, train, speeds, final, refine, table, total, cpu,
                        sorted(flagged))
    if "--compare" in argv:
        compare_rays(soil, track, train)
    if "--check" in argv:
        check(soil, track, train)


REFERENCE_SWITCHES = {"BLOCKED_DEPTH_FIELDS": False, "PAIRED_TRANSFORMS": False,
                      "CREEP_STOP": False}
"""The session-12 methods that ``--reference`` switches off (rail_dyn.soil.equivalent_linear):
the blocked depth kernel of the strain strips, the strain profiles two per FFT, the stop of
creeping attempts."""


def reference_sweep(soil, track, train, speeds, final, refine, table, total, cpu,
                    flagged) -> None:
    """Same run: the sweep again with :data:`REFERENCE_SWITCHES` (the point depth kernel, one
    FFT per strain component, every attempt to 15 iterations) — wall, CPU, their ratios and the
    largest difference of the peak-to-peak and the flagged speeds between the two tables."""
    import rail_dyn as rd
    import rail_dyn.soil.equivalent_linear as el
    from rail_dyn.soil.equivalent_linear import ledsgaard_model
    from rail_dyn.units import ms_to_kmh

    saved = {name: getattr(el, name) for name in REFERENCE_SWITCHES}
    for name, value in REFERENCE_SWITCHES.items():
        setattr(el, name, value)
    try:
        model = ledsgaard_model(track)
        t0, c0 = time.perf_counter(), time.process_time()
        ref = rd.speed_sweep(soil, track, train, speeds, soil_model=model, soil_table=final,
                             refine=refine)
        wall, used = time.perf_counter() - t0, time.process_time() - c0
    finally:
        for name, value in saved.items():
            setattr(el, name, value)
    flagged_ref = sorted(v for speeds_ in model._ambiguous.values() for v in speeds_)
    same_flagged = len(flagged) == len(flagged_ref) and np.allclose(flagged, flagged_ref)
    same_speeds = len(ref) == len(table) and np.allclose(ref.speed, table.speed, rtol=1e-12)
    diff = (float(np.max(np.abs(table.peak_to_peak.to_numpy() / ref.peak_to_peak.to_numpy()
                                - 1))) if same_speeds else float("nan"))
    print(f"same run, reference ({', '.join(f'{k}={v}' for k, v in REFERENCE_SWITCHES.items())}"
          f"; load {os.getloadavg()[0]:.2f}): {wall:.1f} s wall, {used:.1f} CPU-s, {len(ref)} "
          f"solves; this code ×{cpu / used:.2f} CPU, ×{total / wall:.2f} wall; "
          f"{'same speeds' if same_speeds else 'DIFFERENT speeds'}, max |Δp2p|/p2p "
          f"{diff:.1e}; flagged speeds {'the same' if same_flagged else 'DIFFER'} "
          f"({', '.join(f'{ms_to_kmh(v):.1f}' for v in flagged_ref)} km/h)")


def compare_rays(soil, track, train) -> None:
    """Same run: one speed's strain-compatible solve (iteration + final) with the lazily
    evaluated ray against every log row of the ray (session 9's ray), CPU-s and kernel points,
    and the difference of the results."""
    import rail_dyn.soil.equivalent_linear as el
    from rail_dyn.soil.equivalent_linear import ledsgaard_model
    from rail_dyn.soil.green import KERNEL_COUNTER
    from rail_dyn.units import kmh_to_ms

    out = {}
    for lazy in (True, False):
        el.RAY_ROWS_FROM_GRID = lazy
        try:
            p0, c0 = KERNEL_COUNTER.value, time.process_time()
            res = ledsgaard_model(track).simulate(soil, track, train, kmh_to_ms(185.0))
            out[lazy] = (time.process_time() - c0, KERNEL_COUNTER.value - p0, res)
        finally:
            el.RAY_ROWS_FROM_GRID = True
    (ca, pa, ra), (cb, pb, rb) = out[True], out[False]
    a, b = ra.meta["equivalent_linear"], rb.meta["equivalent_linear"]
    print(f"185 km/h solve, lazy ray rows vs all log rows (same run, load "
          f"{os.getloadavg()[0]:.2f}): {ca:.2f} vs {cb:.2f} CPU-s (×{cb / ca:.2f}), {pa:,} vs "
          f"{pb:,} kernel points; p2p {ra.peak_to_peak * 1e3:.3f} vs {rb.peak_to_peak * 1e3:.3f} "
          f"mm, max |ΔG/G| {np.max(np.abs(a.modulus_ratio / b.modulus_ratio - 1)):.1e}")


if __name__ == "__main__":
    main(sys.argv[1:])
