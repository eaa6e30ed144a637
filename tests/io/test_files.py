"""Writing never destroys what the user has: sidecars, pairs, temporary files, modes."""

from __future__ import annotations

import errno
import json
import os
import stat
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

import smarttire
from smarttire import DataError, Recording
from smarttire.cli import main
from smarttire.io import _files
from smarttire.io.tables import write_table

MODEL_JSON = json.dumps({"format": "smarttire-model", "version": 2, "methods": {}})


def _recording(n: int = 50) -> Recording:
    t = np.arange(n) / 1000.0
    return Recording({"time": t, "acc_radial": np.full(n, 900.0),
                      "acc_tangential": np.zeros(n)}, 1000.0, {"pressure": 220.0})


def _leftovers(folder: Path) -> list[str]:
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")
            or p.name.startswith(_files.TEMP_PREFIX)]


def _other_sidecar(tmp_path: Path) -> str:
    """The text of a real recording sidecar (of another recording)."""
    other = tmp_path / "elsewhere"
    smarttire.write(_recording(7), other / "other.csv")
    return (other / "other.json").read_text()


# -- the sidecar NAME.json is replaced only if it is a recording's -------------------


def test_a_model_file_is_not_taken_for_a_sidecar(tmp_path: Path) -> None:
    (tmp_path / "run.json").write_text(MODEL_JSON)
    with pytest.raises(DataError, match="smarttire model file") as info:
        smarttire.write(_recording(), tmp_path / "run.csv")
    assert info.value.source == str(tmp_path / "run.json")
    assert (tmp_path / "run.json").read_text() == MODEL_JSON
    assert not (tmp_path / "run.csv").exists()
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("content", ['{"my": "precious"}', "not json", "[1, 2]"])
def test_other_json_beside_a_csv_is_refused(tmp_path: Path, content: str) -> None:
    (tmp_path / "run.json").write_text(content)
    with pytest.raises(DataError, match="--force"):
        smarttire.write(_recording(), tmp_path / "run.csv")
    assert (tmp_path / "run.json").read_text() == content


def test_force_replaces_it(tmp_path: Path) -> None:
    (tmp_path / "run.json").write_text(MODEL_JSON)
    smarttire.write(_recording(), tmp_path / "run.csv", force=True)
    assert smarttire.read(tmp_path / "run.csv").equals(_recording())


def test_a_recording_sidecar_is_replaced(tmp_path: Path) -> None:
    smarttire.write(_recording(80), tmp_path / "run.csv")
    smarttire.write(_recording(), tmp_path / "run.csv")
    assert smarttire.read(tmp_path / "run.csv").equals(_recording())


def test_a_table_over_a_csv_recording_is_refused(tmp_path: Path) -> None:
    smarttire.write(_recording(), tmp_path / "run.csv")
    before = (tmp_path / "run.csv").read_text()
    with pytest.raises(DataError, match="is a CSV recording"):
        write_table(pd.DataFrame({"revolution": [0]}), tmp_path / "run.csv")
    assert (tmp_path / "run.csv").read_text() == before
    write_table(pd.DataFrame({"revolution": [0]}), tmp_path / "run.csv", force=True)
    assert (tmp_path / "run.csv").read_text() == "revolution\n0\n"


# -- the CSV and its sidecar are replaced together, or not at all -----------------


def test_a_csv_that_cannot_be_renamed_leaves_the_sidecar(tmp_path: Path) -> None:
    (tmp_path / "pair.csv").mkdir()
    old = _other_sidecar(tmp_path)
    (tmp_path / "pair.json").write_text(old)
    with pytest.raises(OSError) as info:
        smarttire.write(_recording(), tmp_path / "pair.csv")
    assert info.value.filename == str(tmp_path / "pair.csv")
    assert (tmp_path / "pair.json").read_text() == old
    assert _leftovers(tmp_path) == []


def test_a_sidecar_that_cannot_be_renamed_puts_the_csv_back(tmp_path: Path) -> None:
    smarttire.write(_recording(80), tmp_path / "pair.csv")
    old = (tmp_path / "pair.csv").read_text()
    (tmp_path / "pair.json").unlink()
    (tmp_path / "pair.json").mkdir()
    with pytest.raises(OSError):
        smarttire.write(_recording(), tmp_path / "pair.csv", force=True)
    assert (tmp_path / "pair.csv").read_text() == old
    assert (tmp_path / "pair.json").is_dir()
    assert _leftovers(tmp_path) == []


def test_convert_onto_a_folder_keeps_the_precious_json(tmp_path: Path) -> None:
    smarttire.write(_recording(), tmp_path / "rec.parquet")
    (tmp_path / "pair.csv").mkdir()
    (tmp_path / "pair.json").write_text('{"my":"precious"}\n')
    result = CliRunner().invoke(main, ["convert", str(tmp_path / "rec.parquet"),
                                       str(tmp_path / "pair.csv")])
    assert result.exit_code == 1, result.output
    assert len(result.stderr.splitlines()) == 1
    assert result.stderr.startswith("smarttire: error: ")
    assert (tmp_path / "pair.json").read_text() == '{"my":"precious"}\n'
    assert (tmp_path / "pair.csv").is_dir()
    assert _leftovers(tmp_path) == []


# -- stale temporary files, permissions, error messages ---------------------------


def _temp_file(folder: Path, pid: int, age: float, name: str = "run.parquet") -> Path:
    path = folder / f"{_files.TEMP_PREFIX}{pid}-0123abcd-{name}.tmp"
    path.write_text("half a file")
    when = _files.PROCESS_START - age
    os.utime(path, (when, when))
    return path


def test_leftover_temporary_files_are_kept_and_named_once(tmp_path: Path) -> None:
    from smarttire.io.outputs import LeftoverFileWarning

    dead = 999_999_999  # above any pid_max: no such process
    stale = _temp_file(tmp_path, dead, age=3600.0)
    recent = _temp_file(tmp_path, dead, age=-3600.0, name="b.csv")  # after our start
    ours = _temp_file(tmp_path, os.getpid(), age=3600.0, name="c.csv")
    other = tmp_path / ".run.parquet.0123abcd.tmp"  # not our prefix: not ours
    other.write_text("someone's")
    os.utime(other, (0, 0))
    with pytest.warns(LeftoverFileWarning) as caught:
        write_table(pd.DataFrame({"revolution": [0]}), tmp_path / "t.parquet")
    assert [str(w.message).split(": ")[0] for w in caught] == [str(stale)]
    # kept: it may be the only copy of a file an interrupted write was replacing
    assert stale.read_text() == "half a file"
    assert recent.exists() and ours.exists() and other.exists()
    import warnings

    with warnings.catch_warnings():  # once per folder and process
        warnings.simplefilter("error", LeftoverFileWarning)
        write_table(pd.DataFrame({"revolution": [1]}), tmp_path / "t.parquet")
    assert stale.exists()


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_a_replaced_file_keeps_its_permissions(tmp_path: Path) -> None:
    table = pd.DataFrame({"revolution": [0]})
    fresh = write_table(table, tmp_path / "fresh.parquet")
    wanted = 0o600 if _mode(fresh) != 0o600 else 0o640
    for name in ("t.parquet", "t.csv"):
        path = write_table(table, tmp_path / name)
        path.chmod(wanted)
        write_table(table, path)
        assert _mode(path) == wanted, name
    rec = smarttire.write(_recording(), tmp_path / "r.csv")
    rec.chmod(wanted)
    (tmp_path / "r.json").chmod(wanted)
    smarttire.write(_recording(), rec)
    assert _mode(rec) == wanted and _mode(tmp_path / "r.json") == wanted


def test_errors_name_the_requested_path_not_a_temporary_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import pyarrow.parquet as pq

    def full(table: object, where: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, f"No space left writing {where}", str(where))

    # The table's Parquet writer (pyarrow, with each column's unit) fails.
    monkeypatch.setattr(pq, "write_table", full)
    target = tmp_path / "t.parquet"
    with pytest.raises(OSError) as info:
        write_table(pd.DataFrame({"revolution": [0]}), target)
    assert info.value.filename == str(target)
    assert ".tmp" not in str(info.value) and _files.TEMP_PREFIX not in str(info.value)
    assert str(target) in str(info.value)


def test_convert_onto_a_folder_names_the_folder(tmp_path: Path) -> None:
    smarttire.write(_recording(), tmp_path / "rec.parquet")
    (tmp_path / "out.parquet").mkdir()
    result = CliRunner().invoke(main, ["convert", str(tmp_path / "rec.parquet"),
                                       str(tmp_path / "out.parquet")])
    assert result.exit_code == 1
    assert result.stderr.startswith(f"smarttire: error: {tmp_path / 'out.parquet'}: ")
    assert ".tmp" not in result.stderr


def test_a_model_is_not_written_where_a_csv_recording_wants_its_sidecar(tmp_path: Path):
    from smarttire.io.csv import check_not_a_sidecar

    smarttire.write(_recording(), tmp_path / "rec.csv")
    (tmp_path / "hand.csv").write_text("time,acc_radial,acc_tangential\n0,1,2\n0.1,1,2\n")
    write_table(pd.DataFrame({"revolution": [0], "flags": [""]}), tmp_path / "table.csv")
    (tmp_path / "old.csv").write_text("time,acc_radial,acc_tangential\n0,1,2\n0.1,1,2\n")
    (tmp_path / "old.json").write_text(MODEL_JSON)  # already a model: replaced as usual
    for name in ("rec.json", "hand.json", "table.json"):  # table.json: the table's units
        with pytest.raises(DataError, match="sidecar") as info:
            check_not_a_sidecar(tmp_path / name)
        assert info.value.source == str(tmp_path / name)
        check_not_a_sidecar(tmp_path / name, force=True)
    for name in ("old.json", "free.json", "rec.toml"):
        check_not_a_sidecar(tmp_path / name)


def test_without_hard_links_the_csv_is_moved_aside_and_put_back(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_links(*args: object, **kwargs: object) -> None:
        raise OSError(errno.EPERM, "hard links not supported")

    monkeypatch.setattr(_files.os, "link", no_links)
    smarttire.write(_recording(80), tmp_path / "pair.csv")
    old = (tmp_path / "pair.csv").read_text()
    (tmp_path / "pair.json").unlink()
    (tmp_path / "pair.json").mkdir()
    with pytest.raises(OSError):
        smarttire.write(_recording(), tmp_path / "pair.csv", force=True)
    assert (tmp_path / "pair.csv").read_text() == old
    (tmp_path / "pair.json").rmdir()
    smarttire.write(_recording(), tmp_path / "pair.csv")
    assert smarttire.read(tmp_path / "pair.csv").equals(_recording())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pair.csv", "pair.json"]
