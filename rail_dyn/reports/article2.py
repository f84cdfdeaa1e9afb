"""Reproduction of Article II (*Parameter study of dynamic amplification …*), Figs. 3–12.

Model 1 (Article II Table 1: EI = 80e6 N·m², 18 270 kg/m, 9 m wide, α = 0.01) on the Article II
soils (DATA.md), X2000 axle loads, speeds as fractions of the Rayleigh speed of the bottom layer.
Everything is computed with the moving-frame (steady-state) solver: it gives the fully developed
response that the thesis reads off its finite model at the nodes 201–235 m. The parameter
families (Figs. 8–12) are the study files ``examples/article2_fig*.toml``; the varied values are
this project's choice (the thesis's figures were lost in the text conversion, their captions and
conclusions survive) — the reference value and one below / one above.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd

from .. import scenario as sc
from .. import studies as st
from ..presets import site as preset_site
from ..sweeps import local_maxima
from .common import curves, dim, history_overlay, kmh, mm, onset, profile_overlay, verdict
from .render import HtmlReport, Section, save_png

FRACTIONS = (0.1, 0.25, 0.4, 0.5, 0.55, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 1.0)
"""Speeds of the report (× c_R of the bottom layer): the thesis's seven are 0.1, 0.25, …, 1.0;
these add points where the curves bend (around the layered peak and just below c_R)."""
QUICK_FRACTIONS = (0.1, 0.25, 0.4, 0.55, 0.7, 0.85, 0.95, 1.0)
REFERENCE_FRACTIONS = tuple(round(0.1 + 0.05 * i, 2) for i in range(19))
"""The reference curves (Fig. 7, five soils) are cheap: every 0.05 c_R from 0.1 to 1.0, and every
local maximum refined to 1 km/h (the narrow peat-over-sand peak is ~0.02 c_R wide)."""
SNAP_FRACTIONS = (0.1, 0.4, 0.7, 1.0)
ALL_SITES = ("homogeneous_sand", "homogeneous_clay", "peat_over_sand", "peat_over_clay")
LAYERED = ("peat_over_sand", "peat_over_clay")
# --quick: one or two sites and two values per family, chosen so that most cases reuse a soil
# table already built (the reference value), since each new soil costs a table build.
QUICK = {8: (("peat_over_sand",), (0.5, 1.0)), 9: (("homogeneous_clay",), (0.30, 0.48)),
         10: (("peat_over_sand",), (0.02, 0.05)), 11: (("peat_over_sand",), (2.0, 4.0)),
         12: (("homogeneous_sand", "peat_over_sand"), (40e6, 160e6))}
LEVEL = 1.3  # DAF level that marks the onset of amplification in the measurements below

# (figure, title, parameter, values or factors, is_factor, sites, thesis statement)
FAMILIES = [
    (8, "Young's modulus of the top soil", "layer 0 E", (0.5, 1.0, 2.0), True, ALL_SITES,
     "Homogeneous half-space: the strong increase is between 0.7 and 0.9 c_R more or less "
     "independently of E; a larger E gives a larger amplification. Layered: a low E of the peat "
     "strongly lowers the speed at which the amplification increases."),
    (9, "Poisson's ratio of the top soil", "layer 0 nu", (0.30, 0.40, 0.48), False, ALL_SITES,
     "Poisson's ratio does not influence when the amplification occurs; for the layered sites a "
     "lower ν of the peat gives a larger amplification."),
    (10, "loss factor of the top soil", "layer 0 eta", (0.02, 0.05, 0.08), False, ALL_SITES,
     "The loss factor does not influence when the strong increase occurs; a low loss factor gives "
     "a larger amplification (homogeneous); no major influence for the layered sites."),
    (11, "depth of the peat layer (m)", "layer 0 thickness", (1.0, 2.0, 4.0), False, LAYERED,
     "A thicker soft top layer lowers the train speed at which the dynamic amplification "
     "occurs (the surface-wave speed tends to the peat's Rayleigh speed)."),
    (12, "bending stiffness of the embankment (N·m²)", "track EI", (40e6, 80e6, 160e6), False,
     ALL_SITES,
     "A larger bending stiffness reduces the dynamic amplification, the more so as the speed "
     "approaches c_R; for the layered sites it moves the point where the amplification rises "
     "(maxima at 0.6 c_R for peat over sand, at c_R for peat over clay)."),
]


def _base() -> sc.Scenario:
    return sc.Scenario(site=sc.SiteSpec(preset="peat_over_sand"), name="article2")


def _study(name: str, vary: tuple, fractions: tuple[float, ...]) -> st.Study:
    return st.Study(_base(), vary, st.StudySpeeds(fractions=tuple(fractions),
                                                  relative_to="layer -1"), name=name)


def _snapshots(report: HtmlReport, out: Path, fractions: tuple[float, ...]) -> None:
    import rail_dyn as rd

    cr_sand = preset_site("homogeneous_sand").layers[-1].cr
    track, train = rd.EulerBernoulliTrack(), rd.trains.x2000("axle")
    for site, fsnap, fhist, what in (("homogeneous_sand", 3, 5, "homogeneous half-space of sand"),
                                     ("peat_over_sand", 4, 6, "2 m peat over sand")):
        soil = preset_site(site)
        res = {f"{f:g} c_R": rd.simulate(soil, track, train, f * cr_sand) for f in fractions}
        lines = [f"{lab} ({kmh(r.speed)}): peak up {mm(r.peak_up)}, down {mm(r.peak_down)}"
                 for lab, r in res.items()]
        top = res[f"{fractions[-1]:g} c_R"]
        x, u = np.asarray(top.profile_x), np.asarray(top.profile)
        behind = x < -(train.length + 5.0)
        tail = float(np.max(np.abs(u[behind]))) if behind.any() else 0.0
        lines.append(f"free oscillation behind the train at {fractions[-1]:g} c_R: up to "
                     f"{tail * 1e3:.2f} mm ({tail / abs(top.peak_down):.0%} of the peak "
                     "downward displacement)")
        lines.append("The steady-state (moving-frame) solution is the fully developed response "
                     "of the thesis's panel (c); the development along a finite model "
                     "(panels a–b, front axle at 1/3 and 2/3 of the track) is not modelled.")
        fig = profile_overlay(res, f"Fig. {fsnap}: deflection along the track, {what}")
        png = save_png(fig, out / f"article2_fig{fsnap:02d}.png").name
        report.add(Section(f"Fig. {fsnap} — response along the track, {what}", fig,
                           thesis=("Low speeds: a quasi-static trough with the axles easy to "
                                   "identify; high speeds: a tail of free oscillations behind "
                                   "the train, earlier and much longer on the layered site; "
                                   "the 2 m peat layer strongly increases the amplitude."),
                           measured=lines, png=png))
        fig = history_overlay(res, f"Fig. {fhist}: history at a point, {what}")
        png = save_png(fig, out / f"article2_fig{fhist:02d}.png").name
        report.add(Section(f"Fig. {fhist} — history at a point, {what}", fig,
                           thesis=("Nodes at 201, 235 and 302 m show identical patterns (fully "
                                   "developed); the node at 134 m slightly less."),
                           measured=["In the steady state every point sees the same history "
                                     "(t = −x′/v), i.e. the thesis's fully developed nodes."]
                           + lines[:len(fractions)], png=png))


PEAT_OVER_SAND_PEAK = (0.5, 0.6)
"""DATA.md: peat over sand has its DAF peak "near 0.5–0.6 c_R(sand)"; "near" is read as ±0.05."""
NEAR = 0.05
TWICE = (1.5, 2.5)
"""DATA.md: "about twice the homogeneous-sand DAF", read as a ratio between 1.5 and 2.5."""


def reference_table(names: tuple[str, ...], fractions: tuple[float, ...]) -> pd.DataFrame:
    """The reference study (one DAF curve per site over ``fractions`` × c_R of the bottom layer),
    every local DAF maximum refined to 1 km/h by :func:`rail_dyn.speed_sweep` (``refine``, the
    study default for the moving solver); refined rows have ``refined`` true."""
    return st.run_study(_study("article2_reference", (st.Vary("site", names),), fractions)).table


def daf_maxima(tab: pd.DataFrame, site: str) -> list[tuple[float, float]]:
    """Local maxima (v/c_R, DAF) of one site's refined DAF curve, highest first (a rise to the
    last speed counts as a maximum at that speed)."""
    g = tab[tab["site"] == site].sort_values("v/c_R")
    r, d = g["v/c_R"].to_numpy(), g["daf"].to_numpy()
    idx = list(local_maxima(d))
    if d.size > 1 and d[-1] > d[-2]:
        idx.append(d.size - 1)
    if not idx:
        idx = [int(np.argmax(d))]
    return sorted(((float(r[i]), float(d[i])) for i in idx), key=lambda m: -m[1])


def peat_over_sand_lines(tab: pd.DataFrame) -> tuple[list[str], dict]:
    """The Article II verdicts on peat over sand against DATA.md's bounds (peak near 0.5–0.6
    c_R(sand), about twice the homogeneous-sand DAF), from the refined maxima."""
    cr_sand = preset_site("homogeneous_sand").layers[-1].cr
    maxima = daf_maxima(tab, "peat_over_sand")
    sand = daf_maxima(tab, "homogeneous_sand")
    (r_max, d_max), d_sand = maxima[0], sand[0][1]
    lo, hi = PEAT_OVER_SAND_PEAK
    near = lo - NEAR <= r_max <= hi + NEAR
    ratio = d_max / d_sand
    lines = [f"peat over sand: highest DAF maximum {d_max:.2f} at {r_max:.3f} c_R(sand) = "
             f"{kmh(r_max * cr_sand)}; homogeneous sand {d_sand:.2f} at {sand[0][0]:.3f} c_R "
             "(maxima refined to 1 km/h)",
             f"   peak near {lo:g}–{hi:g} c_R(sand): {verdict(near)}",
             f"   about twice the homogeneous-sand DAF ({ratio:.1f}×): "
             f"{verdict(TWICE[0] <= ratio <= TWICE[1])}"]
    others = [m for m in maxima[1:] if lo - NEAR <= m[0] <= hi + NEAR]
    if others:
        r2, d2 = others[0]
        lines.append(f"   a lower local maximum lies in the thesis's band: DAF {d2:.2f} at "
                     f"{r2:.3f} c_R(sand) ({d2 / d_sand:.1f}× homogeneous sand)")
    return lines, {"peat_over_sand_peak": r_max, "peat_over_sand_daf": d_max,
                   "homogeneous_sand_daf": d_sand, "ratio_to_sand": ratio, "maxima": maxima}


def _reference(report: HtmlReport, out: Path, fractions: tuple[float, ...],
               quick: bool) -> dict:
    names = ("homogeneous_sand", "homogeneous_clay", "homogeneous_peat", "peat_over_sand",
             "peat_over_clay")
    if quick:
        names = ("homogeneous_sand", "homogeneous_clay", "peat_over_sand")
    tab = reference_table(names, REFERENCE_FRACTIONS)
    tab.to_csv(out / "article2_fig07.csv", index=False)
    peaks = {}
    dafs = {}
    for s in names:
        g = tab[tab["site"] == s].sort_values("v/c_R")
        peaks[f"{s} up"] = (g["speed_kmh"], g["peak_up"] * 1e3)
        peaks[f"{s} |down|"] = (g["speed_kmh"], -g["peak_down"] * 1e3)
        dafs[s] = (g["v/c_R"], g["daf"])
    ratio = dim("v_ratio", "v / c_R (bottom layer)")
    from .. import plots

    fig_a = curves(peaks, plots.V, dim("u_abs", "|peak displacement|", "mm"),
                   "Fig. 7a-b: peak up / |down| versus speed", points=False)
    fig_b = curves(dafs, ratio, plots.DAF, "Fig. 7c-d: DAF versus v/c_R")
    import holoviews as hv

    fig = hv.Layout([fig_a, fig_b]).cols(1)
    png = save_png(fig, out / "article2_fig07.png").name

    def at(site: str, r: float) -> float:
        g = tab[(tab["site"] == site) & ~tab["refined"].astype(bool)]
        return float(g.loc[np.isclose(g["v/c_R"], r), "daf"].iloc[0])

    lines = []
    ok_h = True
    for s in ("homogeneous_sand", "homogeneous_clay"):
        rise_low = at(s, 0.7) - at(s, 0.1)
        rise_high = at(s, 1.0) - at(s, 0.7)
        ok_h &= rise_high > 3 * rise_low
        lines.append(f"{s}: DAF {at(s, 0.7):.2f} at 0.7 c_R, {at(s, 0.85):.2f} at 0.85, "
                     f"{at(s, 1.0):.2f} at 1.0 (rise above 0.7 c_R is {rise_high / rise_low:.0f}× "
                     "the rise below)")
    lines.append(f"homogeneous half-spaces — late, strong rise: {verdict(ok_h)}")
    pos_lines, summary = peat_over_sand_lines(tab)
    lines.extend(pos_lines)
    g = tab[tab["site"] == "peat_over_clay"]
    if len(g):
        r_pc, d_pc = daf_maxima(tab, "peat_over_clay")[0]
        d_clay = daf_maxima(tab, "homogeneous_clay")[0][1]
        lines.append(f"peat over clay: maximum DAF {d_pc:.2f} at {r_pc:.3f} c_R(clay); "
                     f"homogeneous clay {d_clay:.2f} — higher on the layered site: "
                     f"{verdict(d_pc > d_clay)}")
    report.add(Section("Fig. 7 — the reference cases", fig,
                       thesis=("Homogeneous half-spaces: strong DAF increase between 0.7 and 0.9 "
                               "c_R. Peat over clay follows homogeneous clay with a higher DAF; "
                               "peat over sand almost doubles the homogeneous-sand DAF with a "
                               "peak around 0.5–0.6 c_R(sand)."),
                       measured=lines, png=png))
    return summary


def _family(report: HtmlReport, out: Path, fig_no: int, title: str, param: str,
            values: tuple[float, ...], factors: bool, sites: tuple[str, ...], thesis: str,
            fractions: tuple[float, ...], quick: bool) -> None:
    import holoviews as hv

    from .. import plots

    if quick:  # every new soil costs a strip-table build (seconds): keep few
        sites, values = QUICK[fig_no]
    res = st.run_study(_study(f"article2_fig{fig_no:02d}",
                              (st.Vary("site", sites), st.Vary(param, values, factors)),
                              fractions))
    tab = res.table
    tab.to_csv(out / f"article2_fig{fig_no:02d}.csv", index=False)
    col = f"{param} factor" if factors else param
    ratio = dim("v_ratio", "v / c_R (bottom layer)")
    panels, lines = [], []
    for s in sites:
        g = tab[tab["site"] == s]
        fam, metrics = {}, []
        for val, h in g.groupby(col, sort=True):
            h = h.sort_values("v/c_R")
            lab = f"{param} ×{val:g}" if factors else f"{param} = {val:g}"
            fam[lab] = (h["v/c_R"], h["daf"])
            metrics.append(_metrics(h["v/c_R"].to_numpy(), h["daf"].to_numpy()))
        panels.append(curves(fam, ratio, plots.DAF, f"{s}"))
        vals = sorted(g[col].unique())
        lines.append(f"{s}, {col} = " + ", ".join(f"{v:g}" for v in vals) + ": "
                     + _describe(metrics))
        lines.append(f"   → {_judge(fig_no, s, metrics)}")
    fig = hv.Layout(panels, label=f"Fig. {fig_no}: {title}").cols(2)
    png = save_png(fig, out / f"article2_fig{fig_no:02d}.png").name
    report.add(Section(f"Fig. {fig_no} — {title}", fig, thesis=thesis, measured=lines, png=png))


def _metrics(r: np.ndarray, d: np.ndarray) -> dict:
    """Measures of one DAF curve: ``onset`` (v/c_R where DAF reaches 1.3), ``mid`` (where it
    reaches half-way to its maximum: the speed of the rise), ``peak`` (v/c_R of the maximum) and
    ``max`` (the maximum DAF)."""
    i = int(np.argmax(d))
    return {"onset": onset(r, d, LEVEL), "mid": onset(r, d, 1 + 0.5 * (d[i] - 1)),
            "peak": float(r[i]), "max": float(d[i])}


def _fmt(xs: Iterable[float]) -> str:
    return ", ".join(f"{x:.2f}" if math.isfinite(x) else "—" for x in xs)


def _describe(m: list[dict]) -> str:
    return (f"onset (DAF ≥ {LEVEL}) at {_fmt(x['onset'] for x in m)} c_R; half-rise at "
            f"{_fmt(x['mid'] for x in m)} c_R; maximum DAF {_fmt(x['max'] for x in m)} at "
            f"{_fmt(x['peak'] for x in m)} c_R")


def _spread(xs: Iterable[float]) -> float:
    xs = [x for x in xs if math.isfinite(x)]
    return max(xs) - min(xs) if len(xs) > 1 else math.nan


def _mono(xs: list[float], sign: int) -> bool:
    return all(sign * (b - a) > 0 for a, b in zip(xs, xs[1:], strict=False))


def _judge(fig_no: int, site: str, m: list[dict]) -> str:
    """The thesis's claim for this figure and site, checked on the computed measures (curves in
    ascending order of the varied value). The speed of the rise is the onset (DAF = 1.3) on a
    half-space and the half-rise speed on a layered site (where DAF passes 1.3 almost at once)."""
    homogeneous = site.startswith("homogeneous")
    rise = [x["onset"] if homogeneous else x["mid"] for x in m]
    maxima = [x["max"] for x in m]
    spread = _spread(rise)
    name = "onset" if homogeneous else "half-rise speed"
    if fig_no == 8:
        if homogeneous:
            return (f"{name} spread {spread:.2f} c_R (claim: independent of E) — "
                    f"{verdict(spread < 0.1)}; larger E → larger DAF — {verdict(_mono(maxima, 1))}")
        return (f"lower E → lower {name} — {verdict(_mono(rise, 1))}")
    if fig_no == 9:
        txt = f"{name} spread {spread:.2f} c_R (claim: no influence) — {verdict(spread < 0.1)}"
        if not homogeneous:
            txt += f"; lower ν → larger DAF — {verdict(_mono(maxima, -1))}"
        return txt
    if fig_no == 10:
        txt = f"{name} spread {spread:.2f} c_R (claim: no influence) — {verdict(spread < 0.1)}"
        if homogeneous:
            txt += f"; lower η → larger DAF — {verdict(_mono(maxima, -1))}"
        else:
            rel = (max(maxima) - min(maxima)) / max(maxima)
            txt += f"; maximum DAF varies by {rel:.0%} (claim: no major influence)"
        return txt
    if fig_no == 11:
        return f"thicker peat → lower {name} — {verdict(_mono(rise, -1))}"
    if homogeneous:
        return f"larger EI → smaller maximum DAF — {verdict(_mono(maxima, -1))}"
    peaks = [x["peak"] for x in m]
    return (f"larger EI → smaller maximum DAF — {verdict(_mono(maxima, -1))}; the peak moves "
            f"over {_fmt(peaks)} c_R (thesis: EI moves the point where the amplification rises)")


def build(out: Path, quick: bool = False) -> Path:
    """Compute every figure, write ``out/article2_figNN.png``, ``.csv`` and ``out/report.html``
    (``article2.html``); returns the HTML path. ``quick``: fewer speeds and values."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    fractions = QUICK_FRACTIONS if quick else FRACTIONS
    report = HtmlReport(
        "rail_dyn — reproduction of Article II (parameter study)",
        intro=("Model 1 beam on the Article II soils, X2000 axle loads, moving-frame steady-state "
               "solver. Speeds are fractions of the Rayleigh speed of the bottom layer. Every "
               "number below is computed when this report is generated; the comparisons with "
               "the thesis's statements are made on those numbers."
               + (" QUICK MODE: fewer speeds and only the extreme parameter values." if quick
                  else "")))
    _snapshots(report, out, SNAP_FRACTIONS[:1] + SNAP_FRACTIONS[2:] if quick else SNAP_FRACTIONS)
    _reference(report, out, fractions, quick)
    for fam in FAMILIES:
        _family(report, out, *fam, fractions=fractions, quick=quick)
    report.intro += f" Generated in {time.perf_counter() - t0:.1f} s."
    return report.write(out / "article2.html")
