"""smarttire.read / smarttire.write: choosing the format by extension."""

from __future__ import annotations

import sys
import types
from pathlib import Path

import numpy as np
import pytest

import smarttire
from smarttire import DataError, Recording
from smarttire.io import FORMATS, register_format


def _recording() -> Recording:
    t = np.arange(4) / 100.0
    return Recording({"time": t, "acc_radial": t, "acc_tangential": t}, 100.0)


def test_unknown_extension(tmp_path: Path) -> None:
    from smarttire.io import FORMATS

    known = ", ".join(sorted(FORMATS)).replace(".", r"\.")
    pattern = rf"unknown file extension '\.xyz'; smarttire reads and writes {known}"
    with pytest.raises(DataError, match=pattern) as info:
        smarttire.read(tmp_path / "run.xyz")
    assert info.value.source == str(tmp_path / "run.xyz")
    with pytest.raises(DataError, match="no file extension"):
        smarttire.write(_recording(), tmp_path / "run")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError) as info:
        smarttire.read(tmp_path / "absent.csv")
    assert info.value.filename == str(tmp_path / "absent.csv")


def test_directory(tmp_path: Path) -> None:
    folder = tmp_path / "folder.parquet"
    folder.mkdir()
    with pytest.raises(IsADirectoryError):
        smarttire.read(folder)


def test_extension_is_case_insensitive_and_parents_are_made(tmp_path: Path) -> None:
    path = smarttire.write(_recording(), tmp_path / "a" / "b" / "RUN.PARQUET")
    assert smarttire.read(path).equals(_recording())


def test_register_format(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    module = types.ModuleType("fake_format")
    written: list[Path] = []
    module.read = lambda path: _recording()  # type: ignore[attr-defined]
    module.write = lambda rec, path: written.append(path)  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "fake_format", module)
    monkeypatch.setitem(FORMATS, ".fake", "fake_format")
    (tmp_path / "x.fake").touch()
    assert smarttire.read(tmp_path / "x.fake").equals(_recording())
    assert smarttire.write(_recording(), tmp_path / "y.FAKE") == tmp_path / "y.FAKE"
    assert written == [tmp_path / "y.FAKE"]
    with pytest.raises(ValueError, match="dot"):
        register_format("mf4", "smarttire.io.mdf")
