"""Uploaded measurement CSV: train-frame conversion and errors that name the line and column."""

from __future__ import annotations

import numpy as np
import pytest

from rail_dyn.dashboard.measurements import (
    MAX_BYTES,
    MeasurementFileError,
    parse_measured_trace,
)
from rail_dyn.plots import ledsgaard_trace


def test_distance_file_in_train_frame_sorted_and_in_mm():
    tr = parse_measured_trace(b"# my site\nx_m,w_mm\n0,-1.5\n-3.0,-2.5\n-1.0,0.5\n", name="a.csv")
    np.testing.assert_array_equal(tr.x_prime, [-3.0, -1.0, 0.0])
    np.testing.assert_array_equal(tr.w_mm, [-2.5, 0.5, -1.5])
    metres = parse_measured_trace("distance;displacement_m\n0;-0.0015\n1;0.001\n")
    np.testing.assert_allclose(metres.w_mm, [-1.5, 1.0])


def test_behind_positive_distances_flip_like_the_ledsgaard_files():
    df = ledsgaard_trace(185)
    text = "x,w_mm\n" + "\n".join(f"{x!r},{w!r}" for x, w in zip(df["x"], df["w_mm"], strict=True))
    tr = parse_measured_trace(text, distance_sign="behind_positive")
    np.testing.assert_allclose(np.sort(tr.x_prime), np.sort(-df["x"].to_numpy()))
    assert tr.w_mm.min() == pytest.approx(-10.9, abs=0.05)


def test_time_file_becomes_distance_behind_the_leading_axle():
    v = 50.0  # m/s
    tr = parse_measured_trace("t_s\tu_mm\n0.0\t-1\n0.5\t-2\n1.0\t-3\n", speed=v)
    # a point at time t is v·t behind the leading axle: x′ = −v·t
    np.testing.assert_allclose(tr.x_prime, [-50.0, -25.0, 0.0])
    np.testing.assert_allclose(tr.w_mm, [-3.0, -2.0, -1.0])
    assert "180 km/h" in tr.label
    with pytest.raises(MeasurementFileError, match="line speed"):
        parse_measured_trace("t,w\n0,1\n1,2\n")


@pytest.mark.parametrize("text, where", [
    ("x,w_mm\n0,1\n1,abc\n", "line 3, column 2 (w_mm): 'abc' is not a number"),
    ("# c\n\nx,w_mm\n0,1\n1,2,3\n", "line 5: expected 2 values, got 3"),
    ("depth,w_mm\n0,1\n", "line 1, column 1: unknown name 'depth'"),
    ("x,force\n0,1\n", "line 1, column 2: unknown name 'force'"),
    ("x,w,extra\n0,1,2\n", "line 1: the header needs 2 columns"),
    ("x,w\n1e999,1\n2,3\n", "line 2, column 1 (x): '1e999' is not a finite number"),
    ("x,w\n0,1\n", "need at least 2 rows"),
    ("", "empty"),
])
def test_malformed_files_name_line_and_column(text, where):
    with pytest.raises(MeasurementFileError) as err:
        parse_measured_trace(text)
    assert where in str(err.value)


def test_not_utf8_and_too_large_are_refused():
    with pytest.raises(MeasurementFileError, match="line 2: not UTF-8"):
        parse_measured_trace(b"x,w\n\xff\xfe,1\n")
    big = b"x,w\n" + b"0,1\n" * (MAX_BYTES // 4 + 1)
    with pytest.raises(MeasurementFileError, match="limit is 1 MB"):
        parse_measured_trace(big)
