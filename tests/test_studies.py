"""Parameter studies: case generation, validation, executors (threads / real Dask cluster),
resumable output, and the Article II shapes (DATA.md) reproduced through the study layer."""

from __future__ import annotations

import json
import math
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import rail_dyn as rd
from rail_dyn import scenario as sc
from rail_dyn import studies as st
from rail_dyn.executors import SchedulerUnreachable
from rail_dyn.solvers.moving import resonance_speed

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


def winkler_study(**kw) -> st.Study:
    """Cheap study: beam on springs (no soil Green's function), 3 EI × 2 trains, 4 speeds."""
    base = sc.Scenario(site=sc.SiteSpec(winkler_k=1e7))
    return st.Study(base, (st.Vary("track EI", (4e7, 8e7, 16e7)),
                           st.Vary("train kind", ("axle", "single"))),
                    st.StudySpeeds(speeds=(10.0, 30.0, 50.0, 70.0)), name="winkler", **kw)


# --------------------------------------------------------------------------- definition
def test_cases_are_the_cartesian_product_in_order():
    cases = winkler_study().cases()
    assert [c.case_id for c in cases] == [f"case{i:04d}" for i in range(6)]
    assert [dict(c.values)["track EI"] for c in cases] == [4e7, 4e7, 8e7, 8e7, 16e7, 16e7]
    assert [dict(c.values)["train kind"] for c in cases] == ["axle", "single"] * 3
    eng = [c.scenario.build() for c in cases]
    assert [t.EI for _, t, _ in eng] == [4e7, 4e7, 8e7, 8e7, 16e7, 16e7]
    assert [tr.n_axles for _, _, tr in eng] == [20, 1] * 3


def test_relative_speeds_follow_each_cases_own_rayleigh_speed():
    base = sc.Scenario(site=sc.SiteSpec(preset="peat_over_sand"))
    study = st.Study(base, (st.Vary("site", ("homogeneous_clay", "peat_over_sand")),
                            st.Vary("layer -1 E", (0.5, 2.0), factors=True)),
                     st.StudySpeeds(fractions=(0.1, 0.9), relative_to="layer -1"))
    for c in study.cases():
        bottom = c.scenario.site.build().layers[-1]
        v = dict(c.values)
        site = rd.presets.site(v["site"])
        assert v["layer -1 E"] == pytest.approx(site.layers[-1].E * v["layer -1 E factor"])
        # independent: the exact Rayleigh root of the bottom layer's c_S and ν
        cr = rd.rayleigh_speed(math.sqrt(bottom.E / (2 * (1 + bottom.nu)) / bottom.rho),
                               bottom.nu)
        assert c.c_ref == pytest.approx(cr, rel=1e-12)
        assert c.scenario.speeds == pytest.approx((0.1 * cr, 0.9 * cr), rel=1e-12)


@pytest.mark.parametrize("vary,speeds,needle", [
    (("track stiffness", (1.0,)), st.StudySpeeds(speeds=(1.0,)), "has no field 'stiffness'"),
    (("layer 3 E", (1e6,)), st.StudySpeeds(speeds=(1.0,)), "no layer 3"),
    (("layer 1 thickness", (1.0,)), st.StudySpeeds(speeds=(1.0,)), "half-space"),
    (("layer 0 colour", (1.0,)), st.StudySpeeds(speeds=(1.0,)), "no field 'colour'"),
    (("layer 0 nu", (0.7,)), st.StudySpeeds(speeds=(1.0,)), "nu"),
    (("humidity", (1.0,)), st.StudySpeeds(speeds=(1.0,)), "unknown parameter"),
    (("track EI", ()), st.StudySpeeds(speeds=(1.0,)), "empty list"),
    (("track EI", (1e8,)), st.StudySpeeds(speeds=()), "empty speed list"),
    (("track EI", (1e8,)), st.StudySpeeds(fractions=(), relative_to="layer -1"), "empty"),
    (("track EI", (1e8,)), st.StudySpeeds(fractions=(0.5,), relative_to="layer 7"), "layer 7"),
])
def test_bad_study_definitions(vary, speeds, needle):
    base = sc.Scenario(site=sc.SiteSpec(preset="peat_over_sand"))
    with pytest.raises(st.StudyError, match=None) as info:
        st.Study(base, (st.Vary(*vary),), speeds)
    assert needle in str(info.value)


def test_bad_study_files_name_file_and_key(tmp_path):
    p = tmp_path / "bad_study.toml"
    p.write_text("[study]\nbase='nope.toml'\n[[study.vary]]\nparameter='track EI'\n"
                 "values=[1e8]\n")
    with pytest.raises(sc.ScenarioError, match="nope.toml"):
        st.load_study(p)
    p.write_text("[study]\nname='x'\nspeedz=[1]\n[[study.vary]]\nparameter='track EI'\n"
                 "values=[1e8]\n[site]\nwinkler_k=1e7\n[track]\nmodel='model1'\nEI=1e8\n"
                 "[train]\nkind='axle'\n")
    with pytest.raises(sc.ScenarioError) as info:
        st.load_study(p)
    assert "bad_study.toml" in str(info.value) and "'speedz'" in str(info.value)
    p.write_text("[study]\n[[study.vary]]\nparameter='track EI'\nvalues=[1e8]\n"
                 "[study.speeds]\nspeeds_kmh=[]\n[site]\nwinkler_k=1e7\n[track]\nmodel='model1'"
                 "\nEI=1e8\n[train]\nkind='axle'\n")
    with pytest.raises(sc.ScenarioError, match="empty"):
        st.load_study(p)
    p.write_text("[study]\n[[study.vary]]\nparameter='layer 0 E'\nvalues=[1e8]\n"
                 "[study.speeds]\nfractions=[0.5]\nrelative_to='layer -1'\n[site]\n"
                 "winkler_k=1e7\n[track]\nmodel='model1'\nEI=1e8\n[train]\nkind='axle'\n")
    with pytest.raises(st.StudyError, match="bad_study.toml.*Winkler"):
        st.load_study(p)


def test_example_study_files_load():
    files = [f for f in sorted(EXAMPLES.glob("*.toml")) if "[study]" in f.read_text()]
    assert len(files) >= 6
    for f in files:
        s = st.load_study(f)
        assert s.n_cases == len(s.cases()) >= 2
        # save → load keeps the definition (and the hash that guards a study directory)
        assert st.Study.from_dict(s.to_dict()).digest() == s.digest()


# --------------------------------------------------------------------------- running
def test_table_layout_and_peaks_against_the_winkler_closed_form():
    res = st.run_study(winkler_study(), executor=2)
    tab = res.table
    assert list(tab.columns) == ["case_id", "track EI", "train kind", *st.COLUMNS]
    grid = tab[~tab["refined"]]
    assert len(grid) == 6 * 4 and set(grid["speed"]) == {10.0, 30.0, 50.0, 70.0}
    # refinement (moving solver default): extra speeds strictly inside the grid, near maxima
    extra = tab[tab["refined"]]
    assert len(extra) > 0 and extra["speed"].between(10.0, 70.0, inclusive="neither").all()
    assert tab["v/c_R"].isna().all()  # a Winkler bed has no Rayleigh speed
    np.testing.assert_allclose(tab["speed_kmh"], tab["speed"] * 3.6, rtol=1e-12)
    # Independent check of the numbers (not of the column arithmetic): one axle load P on a
    # beam on a Winkler bed below the critical speed (Frýba 1972): peak_down = −w0 and
    # peak_up = w0·exp(−πa/b), w0 = Pβ/(2k√(1−α²)), a = β√(1−α²), b = β√(1+α²), α = v/v_cr.
    # The beam's loss factor 0.01 shifts w0 by < 1e-4 at α ≤ 0.65 (measured 4e-5): rtol 1e-3; it
    # makes the small rear/front lobes unequal (measured 1.2 % on a lobe of 4 % of w0): 3e-2.
    P, k = rd.trains.x2000("single").loads[0], 1e7
    single = tab[(tab["train kind"] == "single") & ~tab["refined"] & (tab["speed"] <= 30.0)]
    assert len(single) == 6
    for _, row in single.iterrows():
        EI, m = row["track EI"], rd.EulerBernoulliTrack().mass
        beta, alpha = (k / (4 * EI)) ** 0.25, row["speed"] / (4 * k * EI / m**2) ** 0.25
        w0 = P * beta / (2 * k * math.sqrt(1 - alpha**2))
        up = w0 * math.exp(-math.pi * math.sqrt((1 - alpha**2) / (1 + alpha**2)))
        assert row["peak_down"] == pytest.approx(-w0, rel=1e-3)
        assert row["peak_up"] == pytest.approx(up, rel=3e-2)
        if row["speed"] == 30.0:  # DAF relative to 10 m/s, both from the closed form
            a10 = 10.0 / (4 * k * EI / m**2) ** 0.25
            w10 = P * beta / (2 * k * math.sqrt(1 - a10**2))
            u10 = w10 * math.exp(-math.pi * math.sqrt((1 - a10**2) / (1 + a10**2)))
            assert row["daf"] == pytest.approx((w0 + up) / (w10 + u10), rel=2e-3)
    # the study layer adds nothing to the physics: one case equals a direct simulation
    row = tab[(tab["track EI"] == 8e7) & (tab["train kind"] == "single")
              & (tab["speed"] == 50.0)].iloc[0]
    direct = rd.simulate(rd.WinklerFoundation(1e7), rd.EulerBernoulliTrack(EI=8e7),
                         rd.trains.x2000("single"), 50.0)
    assert row["peak_down"] == pytest.approx(direct.peak_down, rel=1e-12)
    assert set(res.curves) == {f"case{i:04d}" for i in range(6)}


def test_refine_false_keeps_the_grid_and_changes_the_digest():
    plain = winkler_study(refine=False)
    assert plain.digest() != winkler_study().digest()
    tab = st.run_study(plain, executor=1).table
    assert len(tab) == 24 and not tab["refined"].any()
    with pytest.raises(st.StudyError, match="refine"):
        winkler_study(refine="yes")


def test_dask_local_cluster_gives_the_same_table_as_threads(tmp_path):
    distributed = pytest.importorskip("distributed")
    study = winkler_study()
    local = st.run_study(study, executor=2).table
    t0 = time.perf_counter()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = st.run_study(study, out=tmp_path / "dask", executor=client)
        # the work really ran in two other processes
        assert len(client.scheduler_info()["workers"]) == 2
    print(f"\nDask LocalCluster study ({study.n_cases} cases): {time.perf_counter() - t0:.1f} s")
    pd.testing.assert_frame_equal(remote.table, local)
    assert sorted(p.name for p in (tmp_path / "dask" / "cases").iterdir()) == \
        [f"case{i:04d}.csv" for i in range(6)]


class Failure(RuntimeError):
    pass


def test_interrupted_study_resumes_without_recomputing(tmp_path):
    study = winkler_study()
    reference = st.run_study(study, executor=1).table

    computed: list[str] = []
    lock = threading.Lock()

    def fail_on_fourth(case_id: str) -> None:
        with lock:
            if len(computed) == 3:
                raise Failure("simulated crash")
            computed.append(case_id)

    out = tmp_path / "run"
    with pytest.raises(Failure):
        st.run_study(study, out=out, executor=1, hook=fail_on_fourth)
    done = sorted(p.stem for p in (out / "cases").glob("*.csv"))
    assert done == sorted(computed) and len(done) == 3
    assert not list((out / "cases").glob(".*tmp"))  # nothing half-written
    assert not (out / "results.csv").exists()

    def record(case_id: str) -> None:
        with lock:
            computed.append(case_id)

    res = st.run_study(study, out=out, executor=2, hook=record)
    assert res.n_skipped == 3 and res.n_computed == 3
    assert sorted(computed) == sorted(c.case_id for c in study.cases())  # each exactly once
    pd.testing.assert_frame_equal(res.table, reference)
    pd.testing.assert_frame_equal(pd.read_csv(out / "results.csv"), reference)
    # a third run computes nothing
    again = st.run_study(study, out=out, hook=record)
    assert again.n_computed == 0 and len(computed) == 6


def test_refuses_to_resume_into_a_different_study(tmp_path):
    out = tmp_path / "run"
    st.run_study(winkler_study(), out=out)
    other = winkler_study(description="different")
    other = st.Study(other.base, (st.Vary("track EI", (4e7, 8e7)),), other.speeds)
    before = sorted(p.name for p in (out / "cases").iterdir())
    with pytest.raises(st.StudyError, match="different study"):
        st.run_study(other, out=out)
    assert sorted(p.name for p in (out / "cases").iterdir()) == before
    meta = json.loads((out / "study.json").read_text())
    assert meta["hash"] == winkler_study().digest()


def test_unreachable_scheduler_fails_fast_and_writes_nothing(tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "never"
    t0 = time.perf_counter()
    with pytest.raises(SchedulerUnreachable, match="did not answer"):
        st.run_study(winkler_study(), out=out, executor="tcp://127.0.0.1:9")
    assert time.perf_counter() - t0 < 8.0
    assert not out.exists()


# --------------------------------------------------------------------------- Article II shapes
@pytest.fixture(scope="module")
def reference_table():
    return st.run_study(st.load_study(EXAMPLES / "article2_reference.toml")).table


def _daf(tab, site):
    g = tab[tab["site"] == site].sort_values("v/c_R")
    return g["v/c_R"].to_numpy(), g["daf"].to_numpy()


@pytest.mark.parametrize("site", ["homogeneous_sand", "homogeneous_clay"])
def test_homogeneous_daf_rises_late(reference_table, site):
    """Article II Fig. 7c: on a half-space the DAF stays near 1 up to ~0.7 c_R and rises
    strongly after. Inequalities: the rise over [0.7, 1.0] c_R is more than three times the rise
    over [0.1, 0.7] c_R, the DAF at 0.7 c_R is still below 1.3, and it rises monotonically up to
    its maximum, which lies at ≥ 0.9 c_R (the refinement searches the last interval too: with the
    thesis's axial DOF the sand maximum is at ≈ 0.97 c_R, inside [0.9, 1.0])."""
    r, d = _daf(reference_table, site)
    at = dict(zip(np.round(r, 2), d, strict=True))
    assert at[0.7] < 1.3
    assert at[1.0] - at[0.7] > 3 * (at[0.7] - at[0.1])
    top = int(np.argmax(d))
    assert r[top] >= 0.9
    assert np.all(np.diff(d[: top + 1]) > 0)


def test_peat_over_sand_peaks_at_the_track_soil_resonance(reference_table):
    """Article II Fig. 7d shows 2 m peat over sand peaking near 0.5–0.6 c_R(sand) at about twice
    the homogeneous-sand DAF. Our model has a local maximum there, but its highest maximum is a
    narrow resonance just above the lowest phase velocity of the coupled track–soil dispersion
    curve, ≈ 0.36 c_R(sand), which a coarse speed grid steps over (issue 10; the Article II
    report says DIFFERS). Inequalities: the highest refined maximum lies in [0.3, 0.4] c_R(sand)
    and within 3 % above :func:`resonance_speed`; a lower local maximum lies in the thesis's
    band [0.45, 0.65] c_R(sand) at 1.3–3 × the homogeneous-sand maximum; the highest is
    1.5–4 × the sand maximum."""
    from rail_dyn.sweeps import local_maxima

    r, d = _daf(reference_table, "peat_over_sand")
    _, d_sand = _daf(reference_table, "homogeneous_sand")
    soil = rd.presets.site("peat_over_sand")
    c_r = soil.layers[-1].cr
    top = int(np.argmax(d))
    assert 0.3 <= r[top] <= 0.4
    c_res = resonance_speed(soil, rd.presets.track("model1"), 0.1 * c_r, c_r) / c_r
    assert c_res <= r[top] <= 1.03 * c_res
    band = [i for i in local_maxima(d) if 0.45 <= r[i] <= 0.65]
    assert band and 1.3 < max(d[i] for i in band) / d_sand.max() < 3.0
    assert 1.5 < d.max() / d_sand.max() < 4.0


def test_study_finds_a_resonance_between_grid_speeds_that_a_grid_maximum_elsewhere_hides():
    """The 60-case benchmark study's case0036 (peat E × 1.149, 3 m thick, over sand): a narrow
    DAF peak of ≈ 9.7 at 0.318 c_R(sand) lies between the grid speeds 0.25 and 0.4 c_R, and the
    grid's only interior maxima are at 0.55 (DAF 4.5) and 0.95 c_R, so refining the grid's maxima
    alone reports 5.65 (the old code). The study's reported maximum must be within 1 % of the
    maximum of a 1 km/h scan of the whole curve, at a speed within 1 km/h of it."""
    base = sc.Scenario(site=sc.SiteSpec(preset="peat_over_sand"))
    fractions = (0.1, 0.25, 0.4, 0.55, 0.7, 0.85, 0.95, 1.0)
    study = st.Study(base, (st.Vary("layer 0 E", (1.148698354997035,), factors=True),
                            st.Vary("layer 0 thickness", (3.0,))),
                     st.StudySpeeds(fractions=fractions, relative_to="layer -1"))
    tab = st.run_study(study).table
    case = study.cases()[0]
    soil, track, train = case.scenario.build()
    scan = rd.speed_sweep(soil, track, train,
                          np.arange(0.1 * case.c_ref, 1.0 * case.c_ref, rd.units.kmh_to_ms(1.0)))
    i = int(scan.daf.idxmax())
    j = int(tab.daf.idxmax())
    assert 9.0 < scan.daf[i] < 10.5 and 0.3 < scan.speed[i] / case.c_ref < 0.34
    assert abs(tab.daf[j] / scan.daf[i] - 1) < 0.01, (tab.daf[j], scan.daf[i])
    assert abs(tab.speed[j] - scan.speed[i]) <= rd.units.kmh_to_ms(1.0)
    assert tab.refined[j]


def _family(parameter, values, sites, factors=False):
    base = sc.Scenario(site=sc.SiteSpec(preset="peat_over_sand"))
    fr = (0.1, 0.4, 0.55, 0.7, 0.85, 1.0)
    study = st.Study(base, (st.Vary("site", sites), st.Vary(parameter, values, factors)),
                     st.StudySpeeds(fractions=fr, relative_to="layer -1"))
    return st.run_study(study).table


def _onset(r, d, level=1.3):
    """First v/c_R at which the DAF exceeds ``level`` (linear interpolation)."""
    i = int(np.argmax(d > level))
    return r[i - 1] + (level - d[i - 1]) * (r[i] - r[i - 1]) / (d[i] - d[i - 1])


def test_nu_and_eta_move_the_onset_little():
    """Article II Figs. 9–10: ν and η of the soil hardly move the speed where amplification
    starts (relative to c_R). Inequality: on homogeneous clay the onset (DAF = 1.3) moves by
    less than 0.1 c_R across ν ∈ {0.3, 0.4, 0.48} and across η ∈ {0.02, 0.08}."""
    for param, values in (("layer 0 nu", (0.3, 0.4, 0.48)), ("layer 0 eta", (0.02, 0.08))):
        tab = _family(param, values, ("homogeneous_clay",))
        onsets = [_onset(*(g.sort_values("v/c_R")[["v/c_R", "daf"]].to_numpy().T))
                  for _, g in tab.groupby(param)]
        assert max(onsets) - min(onsets) < 0.1, (param, onsets)


def test_larger_ei_lowers_the_amplification():
    """Article II Fig. 12: a stiffer embankment lowers the amplification on a half-space, the
    more so the closer the speed is to c_R. Inequality: on homogeneous sand and clay the DAF at
    0.85 and 0.95 c_R falls monotonically with EI ∈ {40, 80, 160}e6 N·m², and the relative drop
    from 40e6 to 160e6 is larger at 0.95 than at 0.85 c_R. (On 2 m peat over sand the moving
    solver finds the peak *shifting* with EI rather than falling — the thesis also says EI
    "moves the point where the dynamic amplification increases" there; the report shows it.)"""
    base = sc.Scenario(site=sc.SiteSpec(preset="homogeneous_sand"))
    study = st.Study(base, (st.Vary("site", ("homogeneous_sand", "homogeneous_clay")),
                            st.Vary("track EI", (40e6, 80e6, 160e6))),
                     st.StudySpeeds(fractions=(0.1, 0.85, 0.95), relative_to="layer -1"))
    tab = st.run_study(study).table
    for site, g in tab.groupby("site"):
        drops = []
        for r in (0.85, 0.95):
            d = g[np.isclose(g["v/c_R"], r)].sort_values("track EI")["daf"].to_numpy()
            assert np.all(np.diff(d) < 0), (site, r, d)
            drops.append((d[0] - d[-1]) / d[0])
        assert drops[1] > drops[0], (site, drops)


def test_cases_on_one_soil_share_its_cached_table():
    """Varying only the track or the train re-evaluates no Green's function: the second study
    on the same soil does no kernel evaluation at all (rail_dyn.soil.kernel.KERNEL_COUNTER)."""
    from rail_dyn.soil.kernel import KERNEL_COUNTER

    layers = (sc.LayerSpec(None, 1900.0, 0.05, E=123.4e6, nu=0.35),)  # a soil no other test uses
    base = sc.Scenario(site=sc.SiteSpec(layers=layers))
    speeds = st.StudySpeeds(fractions=(0.2, 0.6, 0.9), relative_to="layer 0")
    first = st.Study(base, (st.Vary("track EI", (4e7, 16e7)), st.Vary("train kind",
                                                                      ("axle", "single"))),
                     speeds)
    p0 = KERNEL_COUNTER.value
    st.run_study(first, executor=2)
    p1 = KERNEL_COUNTER.value
    second = st.Study(base, (st.Vary("track mass", (9000.0, 27000.0)),), speeds)
    st.run_study(second, executor=2)
    assert p1 > p0
    assert KERNEL_COUNTER.value == p1


def test_finite_solver_on_request_with_solver_options(tmp_path):
    """``method = "finite"`` in [study] runs the finite-track solver with the scenario's
    [solver.options] (lists become tuples); the rows equal direct rd.simulate calls."""
    text = """
[study]
name = "finite"
method = "finite"
[study.speeds]
speeds = [20.0, 40.0]
[[study.vary]]
parameter = "track EI"
values = [8e7]
[site]
winkler_k = 1e7
[track]
model = "model1"
EI = 8e7
mass = 18270.0
width = 9.0
[train]
kind = "single"
[solver]
f_max = 10.0
[solver.options]
n_elements = 150
observation = [50.0, 60.0]
"""
    p = tmp_path / "finite.toml"
    p.write_text(text)
    study = st.load_study(p)
    assert study.cases()[0].method == "finite"
    tab = st.run_study(study).table
    for _, row in tab.iterrows():
        r = rd.simulate(rd.WinklerFoundation(1e7), rd.EulerBernoulliTrack(EI=8e7),
                        rd.trains.x2000("single"), row["speed"], method="finite", f_max=10.0,
                        n_elements=150, observation=(50.0, 60.0))
        assert row["peak_down"] == pytest.approx(r.peak_down, rel=1e-12)
        assert row["peak_up"] == pytest.approx(r.peak_up, rel=1e-12)
    # the options survive a save → load round trip exactly
    again = tmp_path / "again.toml"
    st.save_study(study, again)
    assert st.load_study(again).digest() == study.digest()


def test_parallel_study_workers_run_the_soil_kernel_on_their_own_thread():
    """The thread pool's workers are the parallelism: each runs numba's kernel on one thread
    (numba's thread count is thread-local), the calling thread keeps all of them."""
    import numba

    from rail_dyn.executors import ThreadExecutor

    seen: dict[int, int] = {}
    main_threads = numba.get_num_threads()
    ThreadExecutor(2).run(lambda i: numba.get_num_threads(), [0, 1, 2, 3],
                          lambda i, n: seen.__setitem__(i, n))
    assert seen == {0: 1, 1: 1, 2: 1, 3: 1}
    assert numba.get_num_threads() == main_threads


def test_study_cases_run_without_numpy_hugepage_advice_and_restore_it():
    """While a study's cases run, NumPy does not madvise huge pages on new arrays (the THP
    compaction cost, rail_dyn.executors.small_pages); afterwards the setting is what it was,
    also after a failing case."""
    from rail_dyn.executors import ThreadExecutor, small_pages

    core = getattr(np, "_core", None) or np.core
    setter = core.multiarray._set_madvise_hugepage
    before = setter(True)
    try:
        seen: dict[int, bool] = {}

        def probe(i: int) -> bool:
            return setter(False)  # the current value (and leave it off)

        ThreadExecutor(2).run(probe, [0, 1, 2], lambda i, v: seen.__setitem__(i, v))
        assert seen == {0: False, 1: False, 2: False}
        assert setter(True) is True  # restored to on
        with pytest.raises(RuntimeError), small_pages():
            raise RuntimeError("case failed")
        assert setter(True) is True
    finally:
        setter(before)


_BLAS_LIMIT_CHECK = """
import json, threading
from threadpoolctl import threadpool_info
from rail_dyn.soil.green import one_blas_thread

def blas_threads():
    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]

before = blas_threads()
inside = []
with one_blas_thread():
    inside.append(blas_threads())
    worker = threading.Thread(target=lambda: inside.append(blas_threads()))
    with one_blas_thread():  # nested (a second executor in the same process)
        worker.start()
        worker.join()
    inside.append(blas_threads())
print(json.dumps({"before": before, "inside": inside, "after": blas_threads()}))
"""


def test_one_blas_thread_holds_one_limit_across_threads_and_restores_it():
    """The executors' BLAS limit (rail_dyn.soil.green.one_blas_thread): one thread while any
    context is open, in every thread; the original count once the last one closes.

    In a process of its own: the limit is process-wide and shared by every open context, so a
    study still running on a worker thread of an earlier test (its context open there) would
    decide what this test sees (seen once in CI: [[2, 2], [2, 2], [2, 2]])."""
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-c", _BLAS_LIMIT_CHECK], capture_output=True,
                         text=True, timeout=120, check=True)
    seen = json.loads(run.stdout.strip().splitlines()[-1])
    assert seen["inside"] and all(n == 1 for counts in seen["inside"] for n in counts), seen
    assert seen["after"] == seen["before"], seen
