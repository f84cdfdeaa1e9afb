"""Property: scenario/study TOML files and train CSV files — binary junk, random text, random
tables with wrong types, 10 MB files — load or raise the package's input error; through the
CLI every rejected file gives exit code 2 and exactly one line on stderr, no traceback."""

import contextlib
import io
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from fuzz_settings import CHEAP, FILES
from hypothesis import assume, given
from hypothesis import strategies as st
from test_fuzz_inputs import scenario_dict, study_dict

import rail_dyn as rd
from rail_dyn import cli, studies
from rail_dyn import scenario as sc
from rail_dyn.trains import TrainInputError

pytestmark = pytest.mark.fuzz
ROOT = Path(__file__).resolve().parents[2]

toml_like = st.one_of(
    st.binary(max_size=300),
    st.text(max_size=300),
    st.lists(st.sampled_from(["[site]", "[[site.layers]]", "[track]", "[train]", "[study]",
                              "[[study.vary]]", "preset = \"ledsgaard\"", "speeds = [1.0]",
                              "kind = \"axle\"", "model = \"model1\"", "EI = -1",
                              "cs = nan", "rho = 1e999", "thickness = inf", "x = ", "= 3",
                              "winkler_k = 1e7", "parameter = \"track EI\"", "values = [1e8]",
                              "speeds_kmh = [\"a\"]", "\x00", "\ufeff", "eta = 0.1"]),
             max_size=14).map(lambda lines: "\n".join(lines)),
)


def _write(tmp: Path, name: str, content: str | bytes) -> Path:
    p = tmp / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content, encoding="utf-8", errors="surrogatepass")
    return p


def _cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


def _assert_one_line_error(code: int, err: str) -> None:
    assert code == 2, err
    lines = err.strip("\n").split("\n")
    assert len(lines) == 1 and lines[0].startswith("rail-dyn "), err
    assert "Traceback" not in err


@FILES
@given(content=toml_like)
def test_scenario_files_load_or_fail_with_one_line(content):
    with tempfile.TemporaryDirectory() as d:
        path = _write(Path(d), "s.toml", content)
        try:
            s = sc.load(path)
        except sc.ScenarioError as err:
            assert str(path) in str(err)
            code, _, stderr = _cli("run", path, "--out", Path(d) / "out")
            _assert_one_line_error(code, stderr)
            return
        assert s.speeds


@FILES
@given(content=toml_like)
def test_study_files_load_or_fail_with_one_line(content):
    with tempfile.TemporaryDirectory() as d:
        path = _write(Path(d), "st.toml", content)
        try:
            studies.load_study(path)
        except (sc.ScenarioError, studies.StudyError) as err:
            assert str(path) in str(err) or "[study" in str(err)
            code, _, stderr = _cli("study", path, "--out", Path(d) / "out", "--no-progress")
            _assert_one_line_error(code, stderr)
            assert not (Path(d) / "out" / "cases").exists() or not any(
                (Path(d) / "out" / "cases").iterdir())
            return


def _as_toml(d: dict) -> str | None:
    try:
        return sc.dumps_dict(d)
    except (TypeError, AttributeError, ValueError):
        return None  # a value TOML cannot hold (None, mixed arrays): not a file case


@CHEAP
@given(d=scenario_dict())
def test_random_scenario_tables_written_as_toml_load_or_name_the_key(d):
    text = _as_toml(d)
    assume(text is not None)
    try:
        s = sc.loads(text, "fuzz.toml")
    except sc.ScenarioError as err:
        assert err.source == "fuzz.toml"
        assert err.key is not None or err.table or "TOML" in err.reason
        return
    assert sc.loads(sc.dumps(s)) == s


@CHEAP
@given(d=study_dict())
def test_random_study_tables_written_as_toml_load_or_raise(d):
    text = _as_toml(d)
    assume(text is not None)
    with tempfile.TemporaryDirectory() as tmp:
        path = _write(Path(tmp), "study.toml", text)
        try:
            study = studies.load_study(path)
        except (sc.ScenarioError, studies.StudyError):
            return
        assert studies.Study.from_dict(study.to_dict()).digest() == study.digest()


csv_like = st.one_of(
    st.binary(max_size=200),
    st.text(max_size=200),
    st.lists(st.lists(st.one_of(st.sampled_from(["position_m", "load_kN", "0", "2.9", "-1",
                                                  "nan", "1e999", "181", "", "x", "\x00",
                                                  "1e-320", "3" * 400]),
                                st.floats(allow_nan=True).map(repr)),
                      min_size=1, max_size=3), max_size=6).map(
        lambda rows: "\n".join(",".join(r) for r in rows)),
)


@FILES
@given(content=csv_like)
def test_train_csv_files_load_or_name_the_field(content):
    with tempfile.TemporaryDirectory() as d:
        path = _write(Path(d), "train.csv", content)
        try:
            train = rd.Train.from_csv(path)
        except TrainInputError as err:
            assert err.field in ("columns", "position_m", "load_kN", "positions", "loads",
                                 "file")
            assert str(path) in str(err)
            return
        assert train.n_axles >= 1 and min(train.loads) > 0


@FILES
@given(speeds=st.text(max_size=20))
def test_cli_speed_argument_is_parsed_or_rejected_in_one_line(speeds):
    try:
        vals = cli.parse_speeds(speeds)
    except cli.BadInput:
        with tempfile.TemporaryDirectory() as d:
            scen = ROOT / "examples" / "winkler.toml"
            code, _, stderr = _cli("sweep", scen, "--speeds", speeds, "--out", Path(d) / "o")
        _assert_one_line_error(code, stderr)
        return
    assert vals and all(v > 0 for v in vals)


# ------------------------------------------------------------------ 10 MB files (explicit cases)
MB10 = 10 * 1024 * 1024


def test_ten_megabyte_binary_and_text_files_are_rejected_cleanly(tmp_path):
    junk = _write(tmp_path, "junk.toml", os.urandom(MB10))
    with pytest.raises(sc.ScenarioError):
        sc.load(junk)
    code, _, stderr = _cli("run", junk, "--out", tmp_path / "o")
    _assert_one_line_error(code, stderr)
    assert len(stderr) < 500  # one readable line, not the file echoed back
    csv = _write(tmp_path, "junk.csv", os.urandom(MB10))
    with pytest.raises(TrainInputError):
        rd.Train.from_csv(csv)
    # 10 MB of a valid-looking table: a huge speed list with one bad entry at the end
    big = "speeds = [" + "10.0, " * (MB10 // 6) + "-1.0]\n[site]\nwinkler_k = 1e7\n" \
          "[track]\npreset = \"model1\"\n[train]\nkind = \"single\"\n"
    path = _write(tmp_path, "big.toml", big)
    with pytest.raises(sc.ScenarioError) as err:
        sc.load(path)
    assert err.value.key == "speeds" and len(str(err.value)) < 300


def test_real_process_prints_one_line_and_no_traceback(tmp_path):
    """One run of the installed entry point (a real process, not main() in-process)."""
    bad = _write(tmp_path, "bad.toml", b"\xff\xfe\x00[site\n")
    proc = subprocess.run([sys.executable, "-m", "rail_dyn.cli", "run", str(bad), "--out",
                           str(tmp_path / "o")], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    _assert_one_line_error(proc.returncode, proc.stderr)
