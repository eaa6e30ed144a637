"""Numbers given on the command line or in the data are finite and in range, or refused
with one line: bad usage (exit 2) for an option, a data error (exit 1) for a file."""

from __future__ import annotations

import math
from pathlib import Path

import click
import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

from smarttire.cli import main
from smarttire.cli.types import SAMPLE_RATE, FiniteFloat

NON_FINITE = ["nan", "NaN", "inf", "-inf", "+inf", "Infinity", "-nan"]


def _run(args: list[str], stdin: bytes | None = None):
    return CliRunner().invoke(main, [str(a) for a in args], input=stdin)


@pytest.mark.parametrize("text", NON_FINITE)
def test_finite_float_refuses_what_is_not_a_finite_number(text):
    with pytest.raises(click.BadParameter, match="is not a finite number"):
        FiniteFloat().convert(text, None, None)


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_finite_float_takes_a_finite_number_in_range(x):
    kind = FiniteFloat(-1e3, 1e3, min_open=True)
    if -1e3 < x <= 1e3:
        assert kind.convert(repr(x), None, None) == x
    else:
        with pytest.raises(click.BadParameter, match="is not in the range -1000<x<=1000"):
            kind.convert(repr(x), None, None)


def test_the_range_is_in_the_help():
    result = _run(["stream", "--help"])
    assert "[1<=x<=1e+06 Hz]" in result.output
    assert SAMPLE_RATE.convert("2000", None, None) == 2000.0


@pytest.mark.parametrize("value", ["nan", "inf", "1e300", "0", "-5"])
def test_stream_sample_rate(tmp_path, small_model_file, value):
    result = _run(["stream", "-m", small_model_file, "--binary", "--sample-rate", value],
                  stdin=b"")
    assert result.exit_code == 2, result.output
    assert "Invalid value for '--sample-rate'" in result.stderr
    assert "Traceback" not in result.output


def test_stream_pressure_nan(small_model_file):
    result = _run(["stream", "-m", small_model_file, "--pressure", "nan"], stdin=b"")
    assert result.exit_code == 2 and "Invalid value for '--pressure'" in result.stderr


@pytest.mark.parametrize("option,value", [
    ("--wheelbase", "nan"), ("--wheelbase", "inf"), ("--wheelbase", "0.1"),
    ("--wheelbase", "1e300"), ("--track", "nan"), ("--track", "-1")])
def test_vehicle_geometry(tmp_path, option, value):
    tables = [x for w in ("fl", "fr", "rl", "rr") for x in (f"--{w}", tmp_path / "t.parquet")]
    args = ["vehicle", *tables, "--wheelbase", "2.7", "--track", "1.6"]
    args[args.index(option) + 1] = value
    result = _run(args)
    assert result.exit_code == 2, result.output
    assert f"Invalid value for '{option}'" in result.stderr


def test_calibrate_in_service_wheelbase(tmp_path):
    result = _run(["calibrate-in-service", *(tmp_path / f"{w}.parquet" for w in "abcd"),
                   "-o", tmp_path / "out", "--wheelbase", "nan"])
    assert result.exit_code == 2 and "Invalid value for '--wheelbase'" in result.stderr


@pytest.mark.parametrize("args", [
    ["--duration", "nan"], ["--duration", "1e9"], ["--duration", "-1"],
    ["--sample-rate", "nan"], ["--sample-rate", "1e300"], ["--load", "nan"],
    ["--pressure", "inf"], ["--speed", "-1"], ["--temperature", "nan"],
    ["--roughness", "inf"], ["--camber", "nan"], ["--sensor-noise", "nan"],
    ["--sensor-range", "0"], ["--tread-depth", "nan"]])
def test_simulate_drive_options(tmp_path, args):
    out = tmp_path / "d.parquet"
    result = _run(["simulate", "drive", out, "--scenario", "straight", *args])
    assert result.exit_code == 2, result.output
    assert f"Invalid value for '{args[0]}'" in result.stderr
    assert "Traceback" not in result.output and not out.exists()


def test_simulate_drive_of_no_sample(tmp_path):
    result = _run(["simulate", "drive", tmp_path / "d.parquet", "--duration", "1e-9"])
    assert result.exit_code == 2
    assert "is 0 sample(s): give a drive of at least 2 samples" in result.stderr


def test_simulate_drive_larger_than_memory(tmp_path):
    """A day at 1 MHz is refused with the size and what fits, not a MemoryError."""
    result = _run(["simulate", "drive", tmp_path / "d.parquet", "--duration", "86400",
                   "--sample-rate", "1e6"])
    assert result.exit_code == 2, result.output
    assert "8.64e+10 samples" in result.stderr and "give at most" in result.stderr
    assert "Traceback" not in result.output


@pytest.mark.parametrize("line", ["duration = nan", "sample_rate = inf", "load = -inf",
                                  "duration = 1e9", "temperature = 'nan'"])
def test_a_scenario_file_is_checked_as_the_options(tmp_path, line):
    scenario = tmp_path / "s.toml"
    scenario.write_text(line + "\n")
    result = _run(["simulate", "drive", tmp_path / "d.parquet", "--scenario-file", scenario])
    assert result.exit_code == 2, result.output
    assert "Invalid value for '--scenario-file'" in result.stderr
    assert f"{scenario}: {line.split()[0]}:" in result.stderr


@pytest.mark.parametrize("args", [["--sample-rate", "nan"], ["--sample-rate", "0"]])
def test_simulate_campaign_sample_rate(tmp_path, args):
    result = _run(["simulate", "campaign", tmp_path / "c", *args])
    assert result.exit_code == 2 and "Invalid value for '--sample-rate'" in result.stderr


@pytest.mark.parametrize("value", ["nan", "0.5", "1e9"])
def test_simulate_vehicle_duration(tmp_path, value):
    result = _run(["simulate", "vehicle", tmp_path / "v", "--duration", value])
    assert result.exit_code == 2 and "Invalid value for '--duration'" in result.stderr


def _csv(path: Path, step: float, n: int = 2000) -> Path:
    t = np.arange(n) * step
    data = np.c_[t, np.ones(n), np.zeros(n), np.zeros(n)]
    np.savetxt(path, data, delimiter=",", fmt="%.17g", comments="",
               header="time,acc_radial,acc_tangential,acc_lateral")
    return path


@pytest.mark.parametrize("step", [1e-300, 1e-12, 1e4])
def test_a_csv_whose_time_steps_are_not_physical(tmp_path, step):
    path = _csv(tmp_path / "r.csv", step)
    result = _run(["info", path])
    assert result.exit_code == 1, result.output
    line = result.stderr.strip()
    assert line.startswith(f"smarttire: error: {path}: the time steps")
    assert "outside 1 Hz .. 1e+06 Hz" in line and "\n" not in line


def test_a_csv_at_a_physical_rate_is_read(tmp_path):
    result = _run(["info", _csv(tmp_path / "r.csv", 1e-4)])
    assert result.exit_code == 0, result.output
    assert "10000 Hz" in result.output


def _tables(tmp_path: Path, load: float) -> list[str]:
    t = np.arange(0.0, 30.0, 0.1)
    args = []
    for wheel in ("fl", "fr", "rl", "rr"):
        table = pd.DataFrame({"revolution": np.arange(t.size), "time": t,
                              "load": np.full(t.size, load), "speed": 25.0,
                              "flags": ""})
        path = tmp_path / f"{wheel}.parquet"
        table.to_parquet(path)
        args += [f"--{wheel}", str(path)]
    return args


def test_vehicle_on_tables_of_no_finite_load(tmp_path):
    result = _run(["vehicle", *_tables(tmp_path, math.nan), "--wheelbase", "2.7",
                   "--track", "1.6"])
    assert result.exit_code == 1, result.output
    assert result.stderr.strip() == (
        f"smarttire: error: {tmp_path / 'fl.parquet'}: no finite load in the table "
        "(every revolution's load is NaN)")


def test_estimate_vehicle_on_no_finite_load():
    from smarttire.errors import DataError
    from smarttire.vehicle import VehicleGeometry, estimate_vehicle

    t = np.arange(0.0, 30.0, 0.1)
    tables = {w: pd.DataFrame({"time": t, "load": 4000.0, "speed": 25.0})
              for w in ("FL", "FR", "RL", "RR")}
    tables["RL"]["load"] = np.nan
    with pytest.raises(DataError, match="wheel RL: no finite load"):
        estimate_vehicle(tables, VehicleGeometry(wheelbase=2.7, track=1.6))


@pytest.mark.parametrize("step", [1e-300, 1e-12])
def test_a_stream_whose_time_steps_are_not_physical(small_model_file, step):
    lines = "".join(f"{i * step!r},1,0,0,220\n" for i in range(3000))
    result = _run(["stream", "-m", small_model_file], stdin=lines.encode())
    assert result.exit_code == 1, result.output
    assert result.stderr.strip().splitlines()[-1].startswith(
        "smarttire: error: stdin: the time steps (median ")
    assert "Traceback" not in result.output
