"""Train validation, CSV round trip and the X2000 presets (DATA.md "Train")."""

import math

import numpy as np
import pytest

import rail_dyn as rd
from rail_dyn.trains import Train, TrainInputError, x2000


def test_x2000_axles_match_data_md():
    tr = x2000("axle")
    assert tr.n_axles == 20
    assert tr.total_load == pytest.approx(2740e3)
    assert tr.length == pytest.approx(108.0)
    assert tr.positions[:4] == (0.0, 2.9, 9.5, 12.4)


def test_x2000_bogies_are_pair_sums_at_midpoints():
    ax, bo = x2000("axle"), x2000("bogie")
    assert bo.n_axles == 10
    assert bo.total_load == pytest.approx(ax.total_load)
    # moment of the loads about the first axle is preserved by summing at the midpoint
    assert np.dot(bo.positions_array, bo.loads_array) == pytest.approx(
        np.dot(ax.positions_array, ax.loads_array))
    assert bo.positions[0] == pytest.approx(1.45)
    assert bo.loads[0] == pytest.approx(362e3)


def test_x2000_single_is_leading_bogie():
    s = x2000("single")
    assert s.n_axles == 1 and s.loads == (362e3,) and s.length == 0.0


def test_x2000_unknown_kind():
    with pytest.raises(TrainInputError, match="kind"):
        x2000("tram")


def test_train_is_hashable_and_exported():
    a = rd.Train([0, 2.5], [1e5, 1e5])
    b = Train((0.0, 2.5), (1e5, 1e5))
    assert a == b and hash(a) == hash(b)
    assert isinstance(a.positions, tuple)


@pytest.mark.parametrize("positions, loads, field", [
    ([], [], "positions"),
    ([0, math.nan], [1, 1], "positions"),
    ([-1, 0], [1, 1], "positions"),
    ([0, 3, 2], [1, 1, 1], "positions"),
    ([0, 1], [1, 0], "loads"),
    ([0, 1], [1, -5], "loads"),
    ([0, 1], [1], "loads"),
])
def test_bad_trains_name_the_field(positions, loads, field):
    with pytest.raises(TrainInputError) as err:
        Train(positions, loads)
    assert err.value.field == field
    assert field in str(err.value)


def test_csv_round_trip(tmp_path):
    tr = x2000("axle")
    path = tr.to_csv(tmp_path / "x.csv")
    back = Train.from_csv(path)
    np.testing.assert_allclose(back.positions_array, tr.positions_array)
    np.testing.assert_allclose(back.loads_array, tr.loads_array)


def test_csv_bad_line_names_file_and_line(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("position_m,load_kN\n0,100\n2.5,abc\n")
    with pytest.raises(TrainInputError, match=r"bad\.csv: line 3"):
        Train.from_csv(p)
    q = tmp_path / "cols.csv"
    q.write_text("x,P\n0,1\n")
    with pytest.raises(TrainInputError, match="position_m"):
        Train.from_csv(q)
    r = tmp_path / "unsorted.csv"
    r.write_text("position_m,load_kN\n3,100\n1,100\n")
    with pytest.raises(TrainInputError, match="unsorted.csv"):
        Train.from_csv(r)
