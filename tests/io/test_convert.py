"""``smarttire convert IN OUT [--channels MAP.toml]``: every format pair, channel
maps, and bad input (exit 1, one line, nothing left at the output path)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner, Result

import smarttire
from smarttire import Recording
from smarttire.cli import main
from smarttire.io.formats import formats

#: Every registered format (its first extension): a new one is converted to and from
#: every other by being registered.
FORMATS = [fmt.extensions[0] for fmt in formats()]


@pytest.fixture(autouse=True)
def _registered() -> None:
    # What the lead's cli.py does with one line; idempotent.
    main.add_lazy_command("convert", "smarttire.cli.io:convert")


def _convert(*args: object) -> Result:
    return CliRunner().invoke(main, ["convert", *map(str, args)])


def _recording() -> Recording:
    t = np.arange(400) / 1000.0
    return Recording({"time": t, "acc_radial": np.sin(t), "acc_tangential": np.cos(t),
                      "load": np.full(t.size, 4500.0)}, 1000.0,
                     {"pressure": 210.0, "tire": {"size": "205/55R16"}}, ["simulated"])


def _one_error_line(result: Result, *fragments: str) -> None:
    assert result.exit_code == 1, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("smarttire: error: ")
    for fragment in fragments:
        assert fragment in lines[0]


@pytest.mark.parametrize("source", FORMATS)
@pytest.mark.parametrize("target", FORMATS)
def test_every_pair(tmp_path: Path, source: str, target: str) -> None:
    rec = _recording()
    a = smarttire.write(rec, tmp_path / f"a{source}")
    result = _convert(a, tmp_path / f"b{target}")
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith(f"{tmp_path / f'b{target}'}: 400 samples")
    back = smarttire.read(tmp_path / f"b{target}")
    assert back.equals(rec) and back.history == rec.history


def test_through_a_channel_map(tmp_path: Path) -> None:
    pd.DataFrame({"t_ms": np.arange(50.0), "z": np.arange(50.0) + 50, "x": np.ones(50)}).to_csv(
        tmp_path / "logger.csv", index=False)
    (tmp_path / "map.toml").write_text(
        '[channels.time]\nsource = "t_ms"\nunit = "ms"\n'
        '[channels.acc_radial]\nsource = "z"\nunit = "g"\n'
        '[channels.acc_tangential]\nsource = "x"\nunit = "g"\ninvert = true\n'
        '[constants]\npressure = { value = 32, unit = "psi" }\n')
    result = _convert(tmp_path / "logger.csv", tmp_path / "run.mf4", "--channels",
                      tmp_path / "map.toml")
    assert result.exit_code == 0, result.output
    rec = smarttire.read(tmp_path / "run.mf4")
    assert rec.equals(smarttire.read(tmp_path / "logger.csv", channels=tmp_path / "map.toml"))
    np.testing.assert_allclose(rec.acc_tangential, -9.80665)
    assert rec.constant("pressure") == pytest.approx(220.632233)


def _no_output(tmp_path: Path, name: str) -> None:
    assert not (tmp_path / name).exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.parametrize("suffix", [".mf4", ".tdms", ".mat", ".parquet"])
def test_wrong_content(tmp_path: Path, suffix: str) -> None:
    (tmp_path / f"in{suffix}").write_text("time,acc_radial,acc_tangential\n0,1,2\n" * 30)
    result = _convert(tmp_path / f"in{suffix}", tmp_path / "out.parquet")
    _one_error_line(result, f"in{suffix}: ")
    _no_output(tmp_path, "out.parquet")


@pytest.mark.parametrize("suffix", [".mf4", ".tdms", ".mat", ".parquet"])
def test_truncated(tmp_path: Path, suffix: str) -> None:
    path = smarttire.write(_recording(), tmp_path / f"in{suffix}")
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * 0.6)])
    result = _convert(path, tmp_path / "out.csv")
    _one_error_line(result, f"in{suffix}: ")
    _no_output(tmp_path, "out.csv")
    _no_output(tmp_path, "out.json")


def test_map_names_a_channel_the_file_lacks(tmp_path: Path) -> None:
    smarttire.write(_recording(), tmp_path / "in.mf4")
    (tmp_path / "map.toml").write_text('[channels]\nacc_radial = "AccZ"\n')
    result = _convert(tmp_path / "in.mf4", tmp_path / "out.mat", "--channels",
                      tmp_path / "map.toml")
    _one_error_line(result, "in.mf4: ", "'AccZ' is not in the file",
                    "the file has: acc_radial, acc_tangential, load")
    _no_output(tmp_path, "out.mat")


def test_unit_pint_does_not_know(tmp_path: Path) -> None:
    smarttire.write(_recording(), tmp_path / "in.parquet")
    (tmp_path / "map.toml").write_text('[channels.load]\nsource = "load"\nunit = "kilopond2"\n')
    result = _convert(tmp_path / "in.parquet", tmp_path / "out.mf4", "--channels",
                      tmp_path / "map.toml")
    _one_error_line(result, "map.toml: ", "unit 'kilopond2' is not a unit pint knows")
    _no_output(tmp_path, "out.mf4")


def test_write_fails_half_way(tmp_path: Path) -> None:
    rec = _recording().with_channels("x", **{"bad name": np.zeros(400)})
    smarttire.write(rec, tmp_path / "in.parquet")
    result = _convert(tmp_path / "in.parquet", tmp_path / "out.mat")
    _one_error_line(result, "out.mat: ", "'bad name' cannot be a MATLAB variable name")
    _no_output(tmp_path, "out.mat")


def test_unknown_output_extension(tmp_path: Path) -> None:
    result = _convert(tmp_path / "missing.mf4", tmp_path / "out.xlsx")
    _one_error_line(result, "out.xlsx: unknown file extension '.xlsx'")
