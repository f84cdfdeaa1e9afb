"""The ``rail-dyn`` command line, through ``python -m rail_dyn.cli`` subprocesses (as a user runs
it) and through ``main([...])`` for the cheap error paths: exit codes 0 / 1 / 2, one-line error
messages, no tracebacks for user errors."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from rail_dyn import cli

ROOT = Path(__file__).resolve().parents[1]

WINKLER = """
speeds_kmh = [72.0, 180.0]
[site]
winkler_k = 1e7
[track]
model = "model1"
EI = 80e6
mass = 18270.0
width = 9.0
[train]
kind = "bogie"
"""

STUDY = """
[study]
name = "cli_winkler"
[study.speeds]
speeds_kmh = [36.0, 108.0, 180.0]
[[study.vary]]
parameter = "track EI"
values = [40e6, 160e6]
[site]
winkler_k = 1e7
[track]
model = "model1"
EI = 80e6
mass = 18270.0
width = 9.0
[train]
kind = "single"
"""


def rail_dyn(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "rail_dyn.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def one_line_error(proc) -> str:
    err = proc.stderr.strip().splitlines()
    assert "Traceback" not in proc.stderr, proc.stderr
    assert len(err) == 1, proc.stderr
    return err[0]


@pytest.fixture
def scenario_file(tmp_path):
    p = tmp_path / "winkler.toml"
    p.write_text(WINKLER)
    return p


def test_help_everywhere():
    proc = rail_dyn("--help")
    assert proc.returncode == 0
    for cmd in ("run", "sweep", "study", "presets", "reproduce"):
        assert cmd in proc.stdout
    for cmd in ("run", "sweep", "study", "presets", "reproduce"):
        assert cli.main([cmd, "--help"]) == 0


def test_presets_lists_every_site():
    import rail_dyn as rd

    proc = rail_dyn("presets")
    assert proc.returncode == 0, proc.stderr
    for name in [*rd.presets.sites(), *rd.presets.tracks(), "axle", "bogie", "single"]:
        assert name in proc.stdout


def test_run_writes_csv_and_png(scenario_file, tmp_path):
    out = tmp_path / "run"
    proc = rail_dyn("run", scenario_file, "--out", out)
    assert proc.returncode == 0, proc.stderr
    for tag in ("72kmh", "180kmh"):
        assert (out / f"{tag}.png").stat().st_size > 1000
        hist = pd.read_csv(out / f"{tag}_history.csv")
        assert list(hist.columns) == ["t_s", "displacement_m"]
        peaks = pd.read_csv(out / f"{tag}_peaks.csv")
        # the peaks file is the history's extremes (the observation point's record)
        assert peaks["peak_down_m"][0] == pytest.approx(hist["displacement_m"].min(), rel=2e-2)
    assert "72.0 km/h" in proc.stdout and "peak-to-peak" in proc.stdout


def test_sweep_speed_grid_and_table(scenario_file, tmp_path):
    out = tmp_path / "sweep"
    proc = rail_dyn("sweep", scenario_file, "--speeds", "20:300:40", "--out", out)
    assert proc.returncode == 0, proc.stderr
    tab = pd.read_csv(out / "sweep.csv")
    grid = tab[~tab["refined"]]
    assert grid["speed_kmh"].round(6).tolist() == [20, 60, 100, 140, 180, 220, 260, 300]
    assert tab["speed"].is_monotonic_increasing
    # the refined speeds narrow the DAF maximum the 40 km/h grid brackets to ≤ 1 km/h
    i = int(tab["daf"].idxmax())
    assert tab["refined"][i]
    assert min(tab["speed_kmh"][i] - tab["speed_kmh"][i - 1],
               tab["speed_kmh"][i + 1] - tab["speed_kmh"][i]) <= 1.0
    assert tab["daf"][i] > grid["daf"].max()
    assert (out / "sweep.png").exists() and "refined DAF maxima" in proc.stdout
    plain = tmp_path / "plain"
    proc = rail_dyn("sweep", scenario_file, "--speeds", "20:300:40", "--out", plain,
                    "--no-refine")
    assert proc.returncode == 0, proc.stderr
    assert len(pd.read_csv(plain / "sweep.csv")) == 8


def test_parse_speeds():
    assert cli.parse_speeds("20:300:10")[-1] == 300 and len(cli.parse_speeds("20:300:10")) == 29
    assert cli.parse_speeds("50,70.5") == [50.0, 70.5]
    # found by fuzzing: NaN/inf were accepted, and 1:1e12:1e-3 tried to build 1e15 speeds
    for bad in ("300:20:10", "20:300:0", "a:b:c", "1:2", "", "-5,10", "nan", "inf,10",
                "1:inf:1", "1:1e12:1e-3", "1:2:nan"):
        with pytest.raises(cli.BadInput):
            cli.parse_speeds(bad)


def test_study_runs_resumes_and_refuses_other_study(tmp_path):
    spec = tmp_path / "study.toml"
    spec.write_text(STUDY)
    out = tmp_path / "study_out"
    proc = rail_dyn("study", spec, "--out", out, "--threads", "2", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    tab = pd.read_csv(out / "results.csv")
    # 3 grid speeds per case, plus at most the one probe of an end interval (a rise to the last
    # speed: rd.speed_sweep's refinement)
    grid = tab[~tab["refined"]]
    assert len(grid) == 2 * 3 and set(tab["track EI"]) == {40e6, 160e6}
    assert (tab.groupby("case_id")["refined"].sum() <= 1).all()
    assert "2 computed, 0 resumed" in proc.stdout
    assert cli.main(["study", str(spec), "--out", str(out), "--no-progress"]) == 0
    spec.write_text(STUDY.replace("160e6", "320e6"))
    proc = rail_dyn("study", spec, "--out", out)
    assert proc.returncode == 2
    assert "different study" in one_line_error(proc)


def test_study_on_a_local_dask_cluster(tmp_path):
    pytest.importorskip("distributed")
    spec = tmp_path / "study.toml"
    spec.write_text(STUDY)
    threads = tmp_path / "threads"
    dask = tmp_path / "dask"
    assert cli.main(["study", str(spec), "--out", str(threads), "--no-progress"]) == 0
    proc = rail_dyn("study", spec, "--out", dask, "--dask-local", "2", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    pd.testing.assert_frame_equal(pd.read_csv(dask / "results.csv"),
                                  pd.read_csv(threads / "results.csv"))


def test_unreachable_scheduler_is_bad_input_and_fast(tmp_path):
    pytest.importorskip("distributed")
    spec = tmp_path / "study.toml"
    spec.write_text(STUDY)
    out = tmp_path / "never"
    t0 = time.perf_counter()
    proc = rail_dyn("study", spec, "--out", out, "--scheduler", "tcp://127.0.0.1:9")
    assert time.perf_counter() - t0 < 30  # includes interpreter start-up on a busy machine
    assert proc.returncode == 2
    assert "did not answer" in one_line_error(proc)
    assert not out.exists()


@pytest.mark.parametrize("args,needle", [
    (["run", "{missing}"], "cannot read file"),
    (["run", "{bad_key}"], "'colour'"),
    (["sweep", "{good}", "--speeds", "300:20:10"], "--speeds"),
    (["study", "{good}", "--out", "{tmp}/x"], "key 'study': missing"),
    (["study", "{bad_study}", "--out", "{tmp}/y"], "no field 'stiffness'"),
])
def test_bad_input_exit_code_2_one_line(tmp_path, scenario_file, args, needle):
    bad_key = tmp_path / "bad.toml"
    bad_key.write_text(WINKLER.replace("[train]", "colour = 'red'\n[train]"))
    bad_study = tmp_path / "bad_study.toml"
    bad_study.write_text(STUDY.replace('"track EI"', '"track stiffness"'))
    subs = {"{missing}": str(tmp_path / "missing.toml"), "{bad_key}": str(bad_key),
            "{good}": str(scenario_file), "{tmp}": str(tmp_path), "{bad_study}": str(bad_study)}
    argv = []
    for a in args:
        for k, v in subs.items():
            a = a.replace(k, v)
        argv.append(a)
    proc = rail_dyn(*argv)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    line = one_line_error(proc)
    assert line.startswith(f"rail-dyn {argv[0]}: error:") and needle in line, line


def test_usage_errors_are_exit_code_2(capsys):
    assert cli.main([]) == 2
    assert cli.main(["frobnicate"]) == 2
    assert cli.main(["reproduce", "article3", "--out", "x"]) == 2
    assert cli.main(["study", "s.toml"]) == 2  # --out is required
    assert cli.main(["study", "s.toml", "--out", "o", "--scheduler", "a", "--dask-local",
                     "2"]) == 2  # mutually exclusive
    # every usage error is ONE line on stderr (found by fuzzing: `--speeds -INFINITY` looks
    # like an option and argparse printed its three-line usage block)
    capsys.readouterr()
    assert cli.main(["sweep", "s.toml", "--speeds", "-INFINITY"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rail-dyn sweep: error:") and "--help" in err[0]


def test_a_failure_is_exit_code_1(scenario_file, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    proc = rail_dyn("run", scenario_file, "--out", blocker)
    assert proc.returncode == 1
    assert one_line_error(proc).startswith("rail-dyn run: failed:")


def test_console_script_is_installed():
    """`make test` installs the package (pip install -e), which creates the `rail-dyn` script
    declared in pyproject.toml."""
    script = Path(sys.executable).parent / "rail-dyn"
    assert script.exists(), "run `pip install -e .` (make test does)"
    proc = subprocess.run([str(script), "--help"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "reproduce" in proc.stdout
