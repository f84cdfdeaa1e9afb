"""Lessons step through their scenario; the texts' numbers agree with the engine."""

from __future__ import annotations

import pytest

import rail_dyn as rd
from rail_dyn.dashboard.lessons import LESSONS, rayleigh_kmh
from rail_dyn.units import ms_to_kmh


def test_every_step_builds_and_its_speed_matches_the_scenario():
    for lesson in LESSONS.values():
        assert len(lesson.steps) >= 2, lesson.key  # a lesson steps through its scenario
        for st in lesson.steps:
            soil, track, train = st.scenario.build()
            assert ms_to_kmh(st.scenario.speeds[0]) == pytest.approx(st.speed_kmh, rel=1e-12)
            assert st.text and st.title


def test_steps_change_inputs_and_step_clamps():
    clay = LESSONS["clay"]
    speeds = [st.speed_kmh for st in clay.steps]
    assert speeds == sorted(speeds) and len(set(speeds)) == len(speeds)
    assert clay.step(-1) is clay.steps[0] and clay.step(99) is clay.steps[-1]
    emb = LESSONS["embankment"]
    assert [st.scenario.track.build().EI for st in emb.steps] == [80e6, 800e6]
    win = LESSONS["winkler"]
    assert isinstance(win.steps[0].scenario.site.build(), rd.WinklerFoundation)
    assert isinstance(win.steps[1].scenario.site.build(), rd.SoilProfile)


def test_clay_lesson_shows_clay_not_ledsgaard():
    for st in LESSONS["clay"].steps:
        assert st.site_preset == "homogeneous_clay"
        assert not st.shows_ledsgaard_measurements
    assert all(st.shows_ledsgaard_measurements for st in LESSONS["ledsgaard"].steps)


def test_quoted_speeds_match_the_engine():
    cr = rayleigh_kmh("homogeneous_clay")
    assert f"{cr:.0f} km/h" in LESSONS["clay"].summary
    assert ms_to_kmh(rd.rayleigh_speed(rd.presets.site("homogeneous_clay").layers[0].cs,
                                       rd.presets.site("homogeneous_clay").layers[0].nu)) \
        == pytest.approx(cr)
    # clay step speeds are the quoted fractions of c_R
    assert [st.speed_kmh for st in LESSONS["clay"].steps] == [round(f * cr) for f in
                                                              (0.3, 0.7, 0.9, 1.0)]
    # Winkler: beam on springs v_cr = (4 k EI / m²)^¼ ≈ 300 km/h for Model 1 (quoted)
    track = LESSONS["winkler"].steps[0].scenario.track.build()
    k = LESSONS["winkler"].steps[0].scenario.site.winkler_k
    v_cr = (4 * k * track.EI / track.mass ** 2) ** 0.25
    assert ms_to_kmh(v_cr) == pytest.approx(300, abs=5)
    assert "300 km/h" in LESSONS["winkler"].steps[0].text
