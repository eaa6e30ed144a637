"""The command line: --version, info, and the one-line errors of the contract."""

from __future__ import annotations

import json
import subprocess
import sys
import types
from pathlib import Path

import click
import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner, Result

import smarttire
from smarttire import DataError, Recording, read
from smarttire.cli import SmarttireGroup, main

#: A recording written by hand in the contract's columns: 1 kHz with one gap
#: of 3 ms, a NaN in acc_lateral, load and pressure columns, no sidecar.
HAND_CSV = """\
time,acc_radial,acc_tangential,acc_lateral,pressure,load
0.000,900.5,0.1,0.0,220,4000
0.001,901.0,-0.2,NaN,221,4100
0.002,899.0,0.3,0.1,222,4200
0.005,0.5,5.0,0.2,223,4300
0.006,880.0,-7.5,0.3,224,4400
"""


def _info(*args: str | Path) -> Result:
    return CliRunner().invoke(main, ["info", *map(str, args)])


def _assert_one_line_error(result: Result, path: Path, *fragments: str) -> None:
    assert result.exit_code == 1, result.output
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"smarttire: error: {path}: ")
    for fragment in fragments:
        assert fragment in lines[0]
    assert "Traceback" not in result.output


def test_version() -> None:
    result = CliRunner().invoke(main, ["--version"])
    assert result.exit_code == 0
    assert result.output.strip() == f"smarttire, version {smarttire.__version__}"


def test_info_on_a_hand_written_csv(tmp_path: Path) -> None:
    path = tmp_path / "hand.csv"
    path.write_text(HAND_CSV)
    result = _info(path)
    assert result.exit_code == 0, result.output
    lines = [" ".join(line.split()) for line in result.stdout.splitlines()]
    assert "n_samples 5" in lines
    assert "duration 0.006 s" in lines
    assert "sample_rate 1000 Hz (inferred from the median time step)" in lines
    assert "gaps 1, longest 0.003 s" in lines
    assert "acc_radial m/s^2 0 0.5 901" in lines
    assert "acc_tangential m/s^2 0 -7.5 5" in lines
    assert "acc_lateral m/s^2 1 0 0.3" in lines
    assert "pressure kPa column 220 224" in lines
    assert "load N column 4000 4400" in lines
    assert any("no sidecar hand.json" in line for line in lines)


def test_info_json_numbers(tmp_path: Path) -> None:
    path = tmp_path / "hand.csv"
    path.write_text(HAND_CSV)
    summary = json.loads(CliRunner().invoke(main, ["info", "--json", str(path)]).stdout)
    assert summary["file"] == str(path)
    assert summary["n_samples"] == 5
    assert summary["duration"] == pytest.approx(0.006)
    assert summary["sample_rate"] == 1000.0 and summary["sample_rate_inferred"]
    assert summary["n_gaps"] == 1
    assert summary["longest_gap"] == pytest.approx(0.003)
    assert summary["channels"]["acc_lateral"]["n_nan"] == 1
    assert summary["ranges"]["load"] == {"unit": "N", "source": "column",
                                         "min": 4000.0, "max": 4400.0}


def test_info_shows_constants_metadata_and_history(tmp_path: Path) -> None:
    t = np.arange(100) / 2000.0
    rec = Recording(
        {"time": t, "acc_radial": np.full(100, 250.0), "acc_tangential": np.zeros(100)},
        2000.0,
        {"pressure": 230.0, "tread_depth": 6.5, "tire": {"size": "225/60R16"}},
        ["simulated (seed 3)"],
    )
    result = _info(smarttire.write(rec, tmp_path / "sim.parquet"))
    assert result.exit_code == 0, result.output
    lines = [" ".join(line.split()) for line in result.stdout.splitlines()]
    assert "sample_rate 2000 Hz" in lines
    assert "gaps 0" in lines
    assert "pressure kPa constant 230 230" in lines
    assert "tread_depth mm constant 6.5 6.5" in lines
    assert 'tire: {"size": "225/60R16"}' in lines
    assert "1. simulated (seed 3)" in lines


def test_info_counts_nan_in_acceleration(tmp_path: Path) -> None:
    path = tmp_path / "nan.csv"
    path.write_text("time,acc_radial,acc_tangential\n0,NaN,1\n0.1,NaN,1\n0.2,3,NaN\n")
    result = CliRunner().invoke(main, ["info", "--json", str(path)])
    assert result.exit_code == 0
    channels = json.loads(result.stdout)["channels"]
    assert channels["acc_radial"]["n_nan"] == 2
    assert channels["acc_tangential"]["n_nan"] == 1


BAD_CSV = {
    "no_time": ("t,acc_radial,acc_tangential\n0,1,2\n1,1,2\n",
                ["missing column time", "found columns: t, acc_radial, acc_tangential"]),
    "misspelled": ("time,acc_radial,acc_tangental\n0,1,2\n1,1,2\n",
                   ["missing column acc_tangential", "found columns: time, acc_radial, "
                    "acc_tangental"]),
    "goes_back": ("time,acc_radial,acc_tangential\n0,1,2\n0.2,1,2\n0.1,1,2\n",
                  ["strictly increasing", "goes back at sample 2"]),
    "duplicated": ("time,acc_radial,acc_tangential\n0,1,2\n0.1,1,2\n0.1,1,2\n",
                   ["strictly increasing", "repeats at sample 2"]),
    "nan_time": ("time,acc_radial,acc_tangential\n0,1,2\nNaN,1,2\n0.2,1,2\n",
                 ["'time' is not finite at sample 1"]),
    "empty": ("", ["the file is empty"]),
}


@pytest.mark.parametrize("case", sorted(BAD_CSV))
def test_bad_csv(tmp_path: Path, case: str) -> None:
    text, fragments = BAD_CSV[case]
    path = tmp_path / f"{case}.csv"
    path.write_text(text)
    _assert_one_line_error(_info(path), path, *fragments)


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "absent.csv"
    _assert_one_line_error(_info(path), path, "no such file")


def test_unknown_extension(tmp_path: Path) -> None:
    path = tmp_path / "run.txt"
    path.write_text(HAND_CSV)
    _assert_one_line_error(_info(path), path, "unknown file extension '.txt'")


@pytest.mark.parametrize(
    ("sidecar", "fragment"),
    [
        ('{"format": "smarttire-recording", "version": 1,', "not valid JSON"),
        ('{"format": "other", "version": 1, "sample_rate": 10}', "'format' is 'other'"),
    ],
)
def test_bad_sidecar(tmp_path: Path, sidecar: str, fragment: str) -> None:
    path = tmp_path / "run.csv"
    path.write_text(HAND_CSV)
    (tmp_path / "run.json").write_text(sidecar)
    _assert_one_line_error(_info(path), tmp_path / "run.json", fragment, "sidecar of run.csv")


def _parquet(tmp_path: Path) -> Path:
    t = np.arange(1000) / 1000.0
    rec = Recording({"time": t, "acc_radial": t, "acc_tangential": t}, 1000.0)
    return smarttire.write(rec, tmp_path / "run.parquet")


def test_truncated_parquet(tmp_path: Path) -> None:
    path = _parquet(tmp_path)
    path.write_bytes(path.read_bytes()[:-100])
    _assert_one_line_error(_info(path), path, "a Parquet file without its footer")


def test_empty_parquet(tmp_path: Path) -> None:
    path = tmp_path / "empty.parquet"
    path.touch()
    _assert_one_line_error(_info(path), path, "the file is empty")


def test_bad_usage_is_exit_2() -> None:
    assert CliRunner().invoke(main, ["info"]).exit_code == 2
    assert CliRunner().invoke(main, ["no-such-command"]).exit_code == 2
    assert CliRunner().invoke(main, ["info", "--no-such-option", "x.csv"]).exit_code == 2


def test_debug_shows_the_exception(tmp_path: Path) -> None:
    result = CliRunner().invoke(main, ["--debug", "info", str(tmp_path / "absent.csv")])
    assert isinstance(result.exception, FileNotFoundError)


def _group_with_failing_commands() -> click.Group:
    @click.group(cls=SmarttireGroup)
    def cli() -> None:
        pass

    @cli.command()
    def broken() -> None:
        raise DataError("the load column is in lbf", "campaign/run1.csv")

    @click.group()
    def sub() -> None:
        pass

    @sub.command()
    def deeper() -> None:
        raise PermissionError(13, "Permission denied", "out/model.json")

    cli.add_command(sub)
    return cli


@pytest.mark.parametrize(
    ("args", "line"),
    [
        (["broken"], "smarttire: error: campaign/run1.csv: the load column is in lbf"),
        (["sub", "deeper"], "smarttire: error: out/model.json: Permission denied"),
    ],
)
def test_new_commands_get_the_error_handling(args: list[str], line: str) -> None:
    result = CliRunner().invoke(_group_with_failing_commands(), args)
    assert result.exit_code == 1
    assert result.stderr == line + "\n"


def test_lazy_command(monkeypatch: pytest.MonkeyPatch) -> None:
    @click.command()
    def hello() -> None:
        click.echo("hello from a lazy command")

    module = types.ModuleType("fake_commands")
    module.hello = hello  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "fake_commands", module)
    cli = _group_with_failing_commands()
    assert isinstance(cli, SmarttireGroup)
    cli.add_lazy_command("greet", "fake_commands:hello")
    assert "greet" in CliRunner().invoke(cli, ["--help"]).output
    result = CliRunner().invoke(cli, ["greet"])
    assert result.exit_code == 0 and result.output == "hello from a lazy command\n"


def test_installed_command(tmp_path: Path) -> None:
    executable = Path(sys.executable).parent / "smarttire"
    assert executable.exists(), f"the smarttire command is not installed beside {sys.executable}"
    good = tmp_path / "hand.csv"
    good.write_text(HAND_CSV)
    ok = subprocess.run([executable, "info", good], capture_output=True, text=True, timeout=60)
    assert ok.returncode == 0, ok.stderr
    assert "n_samples    5" in ok.stdout
    bad = subprocess.run([executable, "info", tmp_path / "absent.parquet"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 1
    assert bad.stderr == f"smarttire: error: {tmp_path / 'absent.parquet'}: no such file\n"


def test_simulate_campaign_adds_camber_conditions(tmp_path: Path) -> None:
    out = tmp_path / "campaign"
    result = CliRunner().invoke(main, ["simulate", "campaign", str(out), "--design", "small",
                                       "--sample-rate", "2000", "--camber", "-2,2"])
    assert result.exit_code == 0, result.output
    index = pd.read_csv(out / "campaign.csv")
    assert len(index) == 17 and index["camber"].tolist()[-2:] == [-2.0, 2.0]
    rec = read(out / index["file"].iloc[-1])
    assert rec.constant("camber") == 2.0
    assert read(out / index["file"].iloc[0]).constant("camber") == 0.0
    bad = CliRunner().invoke(main, ["simulate", "campaign", str(tmp_path / "x"), "--camber",
                                    "two"])
    assert bad.exit_code == 2 and "expected degrees" in bad.output
