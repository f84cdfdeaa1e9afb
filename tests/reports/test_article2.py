"""Article II report: its DAF maxima are the refined ones (within 1 % of a 1 km/h scan) and its
verdicts use DATA.md's bounds and say "DIFFERS" where the computation differs."""

import warnings

import numpy as np
import pandas as pd
import pytest

import rail_dyn as rd
from rail_dyn.presets import site
from rail_dyn.reports import article2
from rail_dyn.units import kmh_to_ms


@pytest.fixture(scope="module")
def reference():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return article2.reference_table(("homogeneous_sand", "peat_over_sand"),
                                        article2.REFERENCE_FRACTIONS)


@pytest.mark.parametrize("name", ["homogeneous_sand", "peat_over_sand"])
def test_reported_daf_maximum_within_one_percent_of_a_1kmh_scan(reference, name):
    soil = site(name)
    c_ref = soil.layers[-1].cr
    r_max, d_max = article2.daf_maxima(reference, name)[0]
    track, train = rd.EulerBernoulliTrack(), rd.trains.x2000("axle")
    v_peak = r_max * c_ref
    scan = v_peak + kmh_to_ms(np.arange(-6.0, 6.5, 1.0))
    scan = scan[scan <= c_ref * max(article2.REFERENCE_FRACTIONS) + 1e-9]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = rd.simulate(soil, track, train, 0.1 * c_ref).peak_to_peak
        daf = np.array([rd.simulate(soil, track, train, v).peak_to_peak for v in scan]) / ref
    assert abs(d_max / daf.max() - 1) < 0.01, (d_max, daf.max(), scan[daf.argmax()])
    # …and it is the global maximum: no speed of a 0.01 c_R scan of the whole curve beats it
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        wide = rd.speed_sweep(soil, track, train, c_ref * np.linspace(0.1, 1.0, 91))
    assert wide.daf.max() <= 1.01 * d_max


def _table(peak_at: float, peak: float, sand_peak: float) -> pd.DataFrame:
    r = np.round(np.arange(0.1, 1.001, 0.01), 3)
    pos = 1 + (peak - 1) * np.exp(-(((r - peak_at) / 0.02) ** 2))
    sand = 1 + (sand_peak - 1) * r**8
    rows = [dict(site="peat_over_sand", **{"v/c_R": x, "daf": y, "refined": False})
            for x, y in zip(r, pos, strict=True)]
    rows += [dict(site="homogeneous_sand", **{"v/c_R": x, "daf": y, "refined": False})
             for x, y in zip(r, sand, strict=True)]
    return pd.DataFrame(rows)


def test_verdicts_use_the_data_md_bounds_and_say_differs():
    ok, summary = article2.peat_over_sand_lines(_table(0.55, 6.0, 3.0))
    assert summary["peat_over_sand_peak"] == pytest.approx(0.55)
    assert "DIFFERS" not in " ".join(ok)
    low, _ = article2.peat_over_sand_lines(_table(0.36, 6.0, 3.0))
    assert "DIFFERS" in low[1] and "DIFFERS" not in low[2]        # place differs, ratio fine
    big, _ = article2.peat_over_sand_lines(_table(0.55, 12.0, 3.0))
    assert "DIFFERS" not in big[1] and "DIFFERS" in big[2]        # place fine, 4× is not twice


def test_computed_peat_over_sand_verdict_is_honest(reference):
    lines, summary = article2.peat_over_sand_lines(reference)
    lo, hi = article2.PEAT_OVER_SAND_PEAK
    inside = lo - article2.NEAR <= summary["peat_over_sand_peak"] <= hi + article2.NEAR
    assert ("DIFFERS" in lines[1]) == (not inside)
