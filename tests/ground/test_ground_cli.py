"""``rail-dyn ground``: receiver CSV, band CSV and PNG per scenario speed (subprocess, as a user
runs it), and the bad-input paths (exit code 2, one line naming the argument)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from rail_dyn import cli
from rail_dyn.ground import GroundInputError
from rail_dyn.ground.cli import parse_distances

ROOT = Path(__file__).resolve().parents[2]

CLAY = """
speeds_kmh = [108.0, 270.0]
[site]
preset = "homogeneous_clay"
[track]
preset = "model1"
[train]
kind = "axle"
"""


@pytest.fixture
def scenario_file(tmp_path):
    p = tmp_path / "clay.toml"
    p.write_text(CLAY)
    return p


def test_ground_writes_receiver_table_bands_and_png(scenario_file, tmp_path):
    out = tmp_path / "ground"
    proc = subprocess.run([sys.executable, "-m", "rail_dyn.cli", "ground", str(scenario_file),
                           "--y", "0,5,10,20,40", "--out", str(out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    for tag in ("108kmh", "270kmh"):
        table = pd.read_csv(out / f"{tag}_receivers.csv")
        assert list(table["y_m"]) == [0, 5, 10, 20, 40]
        assert {"ppv_m_s", "mtvv_m_s", "peak_displacement_m", "peak_acceleration_m_s2",
                "max_band_hz", "speed_km_h"} <= set(table.columns)
        assert (table["ppv_m_s"] > 0).all() and table["ppv_m_s"].is_monotonic_decreasing
        bands = pd.read_csv(out / f"{tag}_bands.csv")
        assert set(bands["y_m"]) == {0, 5, 10, 20, 40}
        png = (out / f"{tag}_ground.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        # fixed figure size: 12 × 9 in at 100 dpi
        assert int.from_bytes(png[16:20], "big") == 1200
        assert int.from_bytes(png[20:24], "big") == 900
    assert "PPV" in proc.stdout


@pytest.mark.parametrize("text", ["0,-5", "a,b", "", "5,nan"])
def test_bad_distances_name_the_option(text):
    with pytest.raises(GroundInputError) as err:
        parse_distances(text)
    assert err.value.field == "--y"


def test_bad_distances_exit_code_2(scenario_file, tmp_path, capsys):
    code = cli.main(["ground", str(scenario_file), "--y", "0,-5", "--out", str(tmp_path / "x")])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--y" in err[0]
    assert not (tmp_path / "x").exists()
