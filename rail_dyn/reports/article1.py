"""Reproduction of Article I (*Modelling of dynamic amplification …*): the Ledsgaard case.

Ledsgaard site (DATA.md site values), the three track models (Article I Table 2), X2000 axle and
bogie loads and a single bogie, moving-frame (steady-state) solver. Sections: the wave-speed
table (Table 3), snapshots along the track (Fig. 7), histories and spectra at 70 and 200 km/h
(Figs. 8–9) against the Ledsgaard measurements, the table of computed (linear and
strain-compatible, :mod:`rail_dyn.soil.equivalent_linear`) against measured peaks at 70, 185 and
200 km/h (full report only: one equivalent-linear iteration per speed), DAF versus speed
(Fig. 10) and the dispersion diagram with the 180 km/h line (Fig. 11). Every number is computed
at run time.
"""

from __future__ import annotations

import math
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .. import plots
from ..presets import site as preset_site
from ..presets import track as preset_track
from ..units import kmh_to_ms, m_to_mm, ms_to_kmh
from .common import (
    curves,
    dim,
    history_overlay,
    mm,
    profile_overlay,
    spectrum_overlay,
    verdict,
)
from .render import HtmlReport, Section, ensure_backends, save_png

SNAP_KMH = (70.0, 120.0, 180.0, 200.0, 280.0)
QUICK_SNAP_KMH = (70.0, 200.0, 280.0)
THESIS_CS_KMH = (259, 148, 234, 313, 360)  # Article I Table 3
THESIS_CR_KMH = (247, 141, 223, 299, 344)
MEASURED = {70: (0.0, -6e-3), 200: (6e-3, -15e-3)}  # thesis: Ledsgaard track displacement, m
DIGITISED_185 = (6.5e-3, -10.9e-3)  # Madshus & Kaynia 2000 trace extremes (DATA.md), m
DIGITISED_70 = (0.05e-3, -6.4e-3)
STRAIN_KMH = (70.0, 185.0, 200.0)
MEASURED_TABLE = {70.0: (DIGITISED_70, "digitised trace (Madshus & Kaynia 2000)"),
                  185.0: (DIGITISED_185, "digitised trace (Madshus & Kaynia 2000)"),
                  200.0: (MEASURED[200], "thesis: +6 to −15 mm")}


def _sim(soil: Any, track: Any, train: Any, v_kmh: float) -> Any:
    import rail_dyn as rd

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return rd.simulate(soil, track, train, kmh_to_ms(v_kmh))


def _wave_speeds(report: HtmlReport, soil: Any) -> None:
    hv = ensure_backends()
    rows, devs = [], []
    for i, w in enumerate(soil.wave_speeds()):
        rows.append((i + 1, round(ms_to_kmh(w.cs), 1), THESIS_CS_KMH[i], round(ms_to_kmh(w.cr), 1),
                     THESIS_CR_KMH[i], round(ms_to_kmh(w.cp), 1)))
        devs.append(abs(ms_to_kmh(w.cr) / THESIS_CR_KMH[i] - 1))
    table = hv.Table(rows, ["layer"], ["c_S km/h", "c_S thesis", "c_R km/h", "c_R thesis",
                                       "c_P km/h"]).opts(title="Table 3: wave speeds")
    report.add(Section(
        "Table 3 — wave speeds of the Ledsgaard layers", table,
        thesis=("c_S = 259, 148, 234, 313, 360 km/h; c_R = 247, 141, 223, 299, 344 km/h; the "
                "critical speed (~180 km/h) is hard to identify from this table."),
        measured=[f"c_R computed from the exact Rayleigh root with the site's ν: largest "
                  f"difference to the printed c_R {max(devs):.1%} (the thesis used ν = 0.49 "
                  "for every layer)",
                  f"lowest c_R (layer 2): {ms_to_kmh(soil.layers[1].cr):.0f} km/h"]))


def _snapshots(report: HtmlReport, out: Path, soil: Any, speeds: tuple[float, ...]) -> dict:
    import rail_dyn as rd

    hv = ensure_backends()
    panels, peaks = [], {}
    for model in ("model1", "model2", "model3"):
        track = preset_track(model)
        for kind in ("axle", "bogie"):
            train = rd.trains.x2000(kind)
            res = {f"{v:.0f} km/h": _sim(soil, track, train, v) for v in speeds}
            peaks[(model, kind)] = {v: r for v, r in zip(speeds, res.values(), strict=True)}
            panels.append(profile_overlay(res, f"{model}, {kind} loads"))
    fig = hv.Layout(panels).cols(2).opts(title="Fig. 7: snapshots along the track")
    png = save_png(fig, out / "article1_fig07.png").name
    hi = max(speeds)
    p = {m: peaks[(m, "axle")] for m in ("model1", "model2", "model3")}
    r21 = p["model2"][200.0].peak_to_peak / p["model1"][200.0].peak_to_peak
    r31 = p["model3"][200.0].peak_to_peak / p["model1"][200.0].peak_to_peak
    rb = peaks[("model1", "bogie")][200.0].peak_to_peak / p["model1"][200.0].peak_to_peak
    dyn3 = p["model3"][200.0].peak_to_peak / p["model3"][70.0].peak_to_peak
    dyn1 = p["model1"][200.0].peak_to_peak / p["model1"][70.0].peak_to_peak
    lines = [f"peak-to-peak at 200 km/h (axles): model 1 {p['model1'][200.0].peak_to_peak*1e3:.2f}"
             f" mm, model 2 {p['model2'][200.0].peak_to_peak*1e3:.2f} mm, model 3 "
             f"{p['model3'][200.0].peak_to_peak*1e3:.2f} mm",
             f"model 2 / model 1 = {r21:.2f} (thesis: identical) — {verdict(abs(r21 - 1) < 0.1)}",
             f"model 3 / model 1 = {r31:.2f} (thesis: model 3 underestimates) — "
             f"{verdict(r31 < 0.9)}",
             f"bogie / axle loads (model 1, 200 km/h) = {rb:.2f}: same pattern, different "
             "amplitude",
             f"200/70 km/h peak-to-peak: model 1 ×{dyn1:.2f}, model 3 ×{dyn3:.2f} (thesis: model 3 "
             f"static except at 280 km/h) — {verdict(dyn3 < dyn1)}",
             f"highest speed shown: {hi:.0f} km/h"]
    report.add(Section("Fig. 7 — snapshots of the train along the track", fig,
                       thesis=("Models 1 and 2 give identical responses; bogie and axle loads "
                               "differ only in amplitude; model 3 underestimates and stays "
                               "static except at 280 km/h; models 1–2 become dynamic above "
                               "120 km/h with a tail of free oscillations 50–100 m behind the "
                               "train."),
                       measured=lines, png=png))
    return peaks


def _histories(report: HtmlReport, out: Path, soil: Any, peaks: dict, finite: bool) -> None:
    import rail_dyn as rd

    hv = ensure_backends()
    track1 = preset_track("model1")
    train = rd.trains.x2000("axle")
    r185 = _sim(soil, track1, train, 185.0)
    for fig_no, v in ((8, 70.0), (9, 200.0)):
        res = {f"{m}": peaks[(m, "axle")][v] for m in ("model1", "model2", "model3")}
        res["model1 bogie"] = peaks[("model1", "bogie")][v]
        h = history_overlay(res, f"history at a point, {v:.0f} km/h")
        s = spectrum_overlay(res, f"spectrum, {v:.0f} km/h", f_max=30.0)
        fig = hv.Layout([h, s, plots.measured_traces()]).cols(1).opts(
            title=f"Fig. {fig_no}: response at a point, {v:.0f} km/h")
        png = save_png(fig, out / f"article1_fig{fig_no:02d}.png").name
        m1 = res["model1"]
        up_m, down_m = MEASURED[int(v)]
        f, a = m1.spectrum()
        keep = (f > 0.2) & (f <= 30)
        f_peak = float(f[keep][np.argmax(a[keep])])
        lines = [f"model 1 (axles): {mm(m1.peak_up)} / {mm(m1.peak_down)}; measured at "
                 f"Ledsgaard {up_m * 1e3:+.0f} / {down_m * 1e3:+.0f} mm",
                 f"model 2: {mm(res['model2'].peak_up)} / {mm(res['model2'].peak_down)}; "
                 f"model 3: {mm(res['model3'].peak_up)} / {mm(res['model3'].peak_down)}",
                 f"model 1 spectrum peak at {f_peak:.2f} Hz"]
        if finite:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                fr = rd.simulate(soil, track1, train, kmh_to_ms(v), method="finite")
            lines.append(f"thesis method (finite track, 500 × 0.67 m, nodes 201–235 m): "
                         f"{mm(fr.peak_up)} / {mm(fr.peak_down)}; peak-to-peak finite/moving = "
                         f"{fr.peak_to_peak / m1.peak_to_peak:.3f}")
        if v == 200.0:
            ratio = m1.peak_to_peak / peaks[("model1", "axle")][70.0].peak_to_peak
            lines.append(f"peak-to-peak 200/70 km/h: ×{ratio:.2f} (measured ×3.5) — "
                         f"{verdict(ratio > 2)} (thesis: the models overestimate at 200 km/h)")
            lines.append(f"at 185 km/h model 1 gives {mm(r185.peak_up)} / {mm(r185.peak_down)}; "
                         f"the digitised trace {DIGITISED_185[0] * 1e3:+.1f} / "
                         f"{DIGITISED_185[1] * 1e3:+.1f} mm")
        report.add(Section(f"Fig. {fig_no} — response at a point, {v:.0f} km/h", fig,
                           thesis=("Ledsgaard measurements: 0 to −6 mm at 70 km/h, +6 to −15 mm "
                                   "at 200 km/h (peak-to-peak ×3.5); models 1–2 agree in pattern, "
                                   "amplitudes agree at low speed and are overestimated at high "
                                   "speed; the response concentrates at low frequency (2–4 Hz "
                                   "at 180 km/h)."),
                           measured=lines, png=png))


def strain_compatible_rows(soil: Any, speeds_kmh: tuple[float, ...] = STRAIN_KMH,
                           **settings: Any) -> tuple[list[dict[str, Any]], dict[float, Any]]:
    """Model 1, X2000 axles: linear and strain-compatible (the documented Ledsgaard curves,
    :func:`rail_dyn.soil.equivalent_linear.ledsgaard_model`) peaks against the measurements.

    Returns one row per speed (mm; the soft-clay maximum strain in % and its G/G_max) and the
    :class:`~rail_dyn.soil.equivalent_linear.EquivalentLinearSolution` per speed (None where
    the iteration failed; the row then says why)."""
    import rail_dyn as rd

    from ..soil.equivalent_linear import EquivalentLinearError, ledsgaard_model

    track = preset_track("model1")
    train = rd.trains.x2000("axle")
    model = ledsgaard_model(track, **settings)
    rows, solutions = [], {}
    for v in speeds_kmh:
        (up_m, down_m), source = MEASURED_TABLE[v]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            lin = rd.simulate(soil, track, train, kmh_to_ms(v))
            try:
                res = rd.simulate(soil, track, train, kmh_to_ms(v), soil_model=model)
                sol = res.meta["equivalent_linear"]
                err = ""
            except EquivalentLinearError as exc:
                res, sol, err = None, None, str(exc)
        solutions[v] = sol
        row = {"speed km/h": v, "measured up": m_to_mm(up_m), "measured down": m_to_mm(down_m),
               "measured p2p": m_to_mm(up_m - down_m), "source": source,
               "linear up": m_to_mm(lin.peak_up), "linear down": m_to_mm(lin.peak_down),
               "linear p2p": m_to_mm(lin.peak_to_peak)}
        if sol is not None:
            clay = [j for j, s in enumerate(sol.sublayers) if s.layer == 1]   # organic clay
            j = clay[int(np.argmax(sol.peak_strain[clay]))]
            row.update({"strain-compatible up": m_to_mm(res.peak_up),
                        "strain-compatible down": m_to_mm(res.peak_down),
                        "strain-compatible p2p": m_to_mm(res.peak_to_peak),
                        "soft clay max strain %": 100.0 * float(sol.peak_strain[j]),
                        "soft clay G/G_max": float(sol.modulus_ratio[j]),
                        "iterations": len(sol.iterations)})
        else:
            row["error"] = err
        rows.append(row)
    return rows, solutions


def _strain_compatible(report: HtmlReport, soil: Any) -> None:
    hv = ensure_backends()
    rows, sols = strain_compatible_rows(soil)
    cols = ["speed km/h", "measured up", "measured down", "measured p2p", "linear up",
            "linear down", "linear p2p", "strain-compatible up", "strain-compatible down",
            "strain-compatible p2p", "soft clay max strain %", "soft clay G/G_max"]
    data = [tuple(round(float(r.get(c, math.nan)), 3) for c in cols) for r in rows]
    table = hv.Table(data, cols[:1], cols[1:]).opts(
        title="Ledsgaard, model 1, X2000 axles: computed against measured (mm)")
    by = {r["speed km/h"]: r for r in rows}
    lines = []
    for r in rows:
        if "error" in r:
            lines.append(f"{r['speed km/h']:.0f} km/h: strain-compatible iteration failed: "
                         f"{r['error']}")
            continue
        lines.append(f"{r['speed km/h']:.0f} km/h: measured {r['measured up']:+.1f} / "
                     f"{r['measured down']:+.1f} mm ({r['source']}); linear "
                     f"{r['linear up']:+.2f} / {r['linear down']:+.2f} mm; strain-compatible "
                     f"{r['strain-compatible up']:+.2f} / {r['strain-compatible down']:+.2f} mm "
                     f"after {r['iterations']} iterations; organic clay: max shear strain "
                     f"{r['soft clay max strain %']:.3f} %, G/G_max "
                     f"{r['soft clay G/G_max']:.2f}")
    lo, hi = by.get(70.0), by.get(200.0)
    if lo and hi:
        meas = hi["measured p2p"] / lo["measured p2p"]
        lin = hi["linear p2p"] / lo["linear p2p"]
        text = f"peak-to-peak 200/70 km/h: measured ×{meas:.2f}, linear ×{lin:.2f}"
        if "error" not in lo and "error" not in hi:
            ratio = hi["strain-compatible p2p"] / lo["strain-compatible p2p"]
            text += f", strain-compatible ×{ratio:.2f} ({ratio / 3.5 - 1:+.0%} from ×3.5)"
        lines.append(text)
        if "error" not in hi:
            dev = hi["strain-compatible p2p"] / 21.0 - 1.0
            lines.append(f"strain-compatible 200 km/h peak-to-peak {dev:+.0%} from the measured "
                         f"21 mm (target ±15 %) — {'within' if abs(dev) <= 0.15 else 'DIFFERS'}")
    lines.append("curves: Darendeli (2001) with assumed PI/OCR (rail_dyn.soil.equivalent_linear."
                 "LEDSGAARD_CURVES), water table 1.1 m, K0 = 0.5, the embankment's weight as "
                 "surcharge; strain = maximum shear strain on the track centre line, its "
                 "amplitude half the largest strain range of the passage (unload–reload loops "
                 "under a line in service), effective = 0.65 × amplitude; no parameter fitted "
                 "to the measurements. The soft-clay strain column is that amplitude.")
    report.add(Section("Strain-compatible soil — computed (linear and equivalent-linear) "
                       "against measured", table,
                       thesis=("The thesis computes with small-strain moduli and over-predicts "
                               "the growth of the response with speed at Ledsgaard (measured "
                               "×3.5 from 70 to 200 km/h)."),
                       measured=lines))


def _daf(report: HtmlReport, out: Path, soil: Any, step: float) -> float:
    import rail_dyn as rd

    hv = ensure_backends()
    speeds_kmh = np.arange(20.0, 300.0 + 1e-9, step)
    cr2 = soil.layers[1].cr
    groups, ups, lines = {}, {}, []
    crit = math.nan
    for model, kind in (("model1", "axle"), ("model1", "bogie"), ("model2", "axle"),
                        ("model2", "bogie"), ("model1", "single")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tab = rd.speed_sweep(soil, preset_track(model), rd.trains.x2000(kind),
                                 kmh_to_ms(speeds_kmh))
        v = tab["speed"].to_numpy()
        groups[f"{model} {kind}"] = (v / cr2, tab["daf"])
        if (model, kind) == ("model1", "axle"):
            ups["up"] = (ms_to_kmh(v), m_to_mm(tab["peak_up"]))
            ups["|down|"] = (ms_to_kmh(v), -m_to_mm(tab["peak_down"]))
        d = tab["daf"].to_numpy()
        i = int(np.argmax(d))
        if (model, kind) == ("model1", "axle"):
            crit = float(v[i])
        local = [j for j in range(1, d.size - 1) if d[j] > d[j - 1] and d[j] >= d[j + 1]]
        lines.append(f"{model} {kind}: maximum DAF {d[i]:.2f} at {ms_to_kmh(v[i]):.0f} km/h "
                     f"({v[i] / cr2:.2f} c_R of layer 2); local maxima at "
                     + ", ".join(f"{ms_to_kmh(v[j]):.0f} km/h (DAF {d[j]:.2f})" for j in local))
    if step <= 20:  # full report only: the estimates cost a minute on this machine
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cs = rd.critical_speed(soil, preset_track("model1"), rd.trains.x2000("axle"),
                                   speed_range=(kmh_to_ms(20.0), kmh_to_ms(300.0)))
        lines.append(f"rd.critical_speed (model 1, axles, refined sweep 20–300 km/h): "
                     f"{ms_to_kmh(cs.sweep):.0f} km/h (DAF {cs.sweep_daf:.2f}); lowest phase "
                     f"velocity of the coupled track–soil system "
                     f"{ms_to_kmh(cs.track_soil_dispersion):.0f} "
                     f"km/h; soil's first-mode minimum {ms_to_kmh(cs.soil_rayleigh_min):.0f} km/h")
    lines.append(f"critical speed (model 1, axles, {step:.0f} km/h steps): "
                 f"{ms_to_kmh(crit):.0f} km/h; "
                 f"thesis ≈ 180 km/h — {verdict(abs(ms_to_kmh(crit) - 180) <= max(20, step))}")
    fa = curves(ups, plots.V, dim("u_abs", "|peak displacement|", "mm"),
                "Fig. 10a: peak up / |down| (model 1, axles)")
    fb = curves(groups, dim("v_ratio", "v / c_R (layer 2)"), plots.DAF, "Fig. 10b: DAF",
                points=False)
    fig = hv.Layout([fa, fb]).cols(1)
    png = save_png(fig, out / "article1_fig10.png").name
    report.add(Section("Fig. 10 — dynamic amplification versus speed", fig,
                       thesis=("The upward amplitude grows dramatically with speed; models 1–2 "
                               "with bogie or axle loads give closely related DAF curves, also "
                               "reproduced by a single load; the critical speed is around "
                               "180 km/h."),
                       measured=lines, png=png))
    return crit


def _dispersion(report: HtmlReport, out: Path, soil: Any, crit: float, quick: bool) -> None:
    import rail_dyn as rd

    hv = ensure_backends()
    n_k, n_f = (60, 45) if quick else (160, 120)
    dm = rd.dispersion_map(soil, k=np.linspace(0.01, 2.0, n_k), f=np.linspace(0.25, 30.0, n_f),
                           n_modes=1 if quick else 2)
    modes = [(dm.mode_f, dm.mode_c[i], f"Rayleigh mode {i + 1}") for i in range(dm.mode_c.shape[0])]
    fig = plots.dispersion_diagram(dm.k, dm.f, dm.magnitude, speed=kmh_to_ms(180.0), modes=modes,
                                   wave_speeds=plots.wave_speed_guides(soil))
    fig = fig.opts(hv.opts.Image(logz=True, backend="matplotlib"))
    png = save_png(fig, out / "article1_fig11.png").name
    c1 = dm.mode_c[0]
    band = (dm.mode_f >= 2.0) & (dm.mode_f <= 20.0) & np.isfinite(c1)
    c_min = float(np.min(c1[band]))
    f_min = float(dm.mode_f[band][int(np.argmin(c1[band]))])
    lines = [f"lowest phase velocity of the first Rayleigh mode over 2–20 Hz: {c_min:.1f} m/s = "
             f"{ms_to_kmh(c_min):.0f} km/h at {f_min:.1f} Hz (DATA.md: about 45–47 m/s); at "
             f"{dm.mode_f[-1]:.0f} Hz it is {c1[-1]:.1f} m/s",
             f"critical speed of the model-1 sweep: {ms_to_kmh(crit):.0f} km/h"]
    ok = np.isfinite(c1) & (dm.mode_f <= 20.0)  # modal curves verified up to 20 Hz
    diff = c1[ok] - kmh_to_ms(180.0)
    cross = np.flatnonzero(np.sign(diff[:-1]) * np.sign(diff[1:]) < 0)
    if cross.size:
        fc = dm.mode_f[ok][cross]
        lines.append("the 180 km/h line (c = 50 m/s) crosses the first Rayleigh mode at "
                     + ", ".join(f"{x:.1f} Hz" for x in fc)
                     + f" (thesis: near 5 Hz) — {verdict(bool(np.any(np.abs(fc - 5) < 2.5)))}")
    else:
        lines.append("the 180 km/h line (c = 50 m/s) does not cross the first Rayleigh mode "
                     f"between {dm.mode_f[0]:.1f} and 20 Hz — DIFFERS from the "
                     "thesis")
    report.add(Section("Fig. 11 — dispersion diagram with the 180 km/h line", fig,
                       thesis=("The 180 km/h line crosses and then follows the high-amplitude "
                               "curve of the ground; the peak amplitude fades out around 10 Hz "
                               "and the crossing is near 5 Hz."),
                       measured=lines, png=png))


def build(out: Path, quick: bool = False) -> Path:
    """Compute every section, write ``out/article1_*.png`` and ``out/article1.html``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    soil = preset_site("ledsgaard")
    report = HtmlReport(
        "rail_dyn — reproduction of Article I (Ledsgaard)",
        intro=("Ledsgaard site values (DATA.md), track models 1–3 (Article I Table 2), X2000 "
               "loads, moving-frame steady-state solver (the fully developed response; the full "
               "report also runs the thesis's finite-track method at 70 and 200 km/h). All "
               "numbers are computed when this report is generated."
               + (" QUICK MODE: fewer speeds, coarser maps." if quick else "")))
    _wave_speeds(report, soil)
    speeds = QUICK_SNAP_KMH if quick else SNAP_KMH
    peaks = _snapshots(report, out, soil, speeds)
    _histories(report, out, soil, peaks, finite=not quick)
    _strain_compatible(report, soil)   # ~7–20 s loaded: an iteration per speed (3 speeds)
    crit = _daf(report, out, soil, step=40.0 if quick else 10.0)
    _dispersion(report, out, soil, crit, quick)
    report.intro += f" Generated in {time.perf_counter() - t0:.1f} s."
    return report.write(out / "article1.html")
