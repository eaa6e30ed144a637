"""Parquet recording files: exact round trips, metadata in the schema, bad files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import smarttire
from smarttire import DataError, Recording
from smarttire.io import parquet


def _recording() -> Recording:
    rng = np.random.default_rng(1)
    n = 50
    t = np.arange(n) / 5000.0
    t[30:] += 0.01  # a gap
    acc = rng.normal(scale=100.0, size=(3, n))
    acc[0, [3, 7]] = np.nan
    return Recording(
        {"time": t, "acc_radial": acc[0], "acc_tangential": acc[1], "acc_lateral": acc[2],
         "load": np.linspace(3600.0, 6700.0, n)},
        5000.0,
        {"pressure": 220.0, "tread_depth": 8.0,
         "tire": {"size": "225/60R16", "outer_radius": 0.338}, "sensor": {"id": "S1"}},
        ["simulated (seed 1)"],
    )


def test_round_trip_is_exact(tmp_path: Path) -> None:
    rec = _recording()
    path = smarttire.write(rec, tmp_path / "run.parquet")
    assert path == tmp_path / "run.parquet"
    again = smarttire.read(path)
    assert again.equals(rec)
    assert again.history == rec.history
    for name in rec:
        assert again[name].tobytes() == rec[name].tobytes()


def test_metadata_and_units_in_the_schema(tmp_path: Path) -> None:
    path = smarttire.write(_recording(), tmp_path / "run.parquet")
    schema = pq.read_schema(path)
    meta = json.loads(schema.metadata[b"smarttire"])
    assert meta["format"] == "smarttire-recording"
    assert meta["version"] == 1
    assert meta["sample_rate"] == 5000.0
    assert meta["pressure"] == 220.0
    assert meta["processing"] == ["simulated (seed 1)"]
    assert schema.field("acc_radial").metadata[b"unit"] == b"m/s^2"
    assert schema.field("load").type == pa.float64()


def test_foreign_parquet_infers_the_sample_rate(tmp_path: Path) -> None:
    path = tmp_path / "foreign.parquet"
    t = np.arange(20) * 1e-4
    pq.write_table(pa.table({"time": t, "acc_radial": np.ones(20),
                             "acc_tangential": np.zeros(20).astype(np.int32)}), path)
    rec = smarttire.read(path)
    assert rec.sample_rate == 10000.0
    assert rec.sample_rate_inferred
    assert "no 'smarttire' metadata" in rec.history[0]


def test_truncated_file(tmp_path: Path) -> None:
    path = smarttire.write(_recording(), tmp_path / "run.parquet")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError, match="a Parquet file without its footer: a logger still "
                                        "writing it, or a copy cut short") as info:
        smarttire.read(path)
    assert info.value.source == str(path)


def test_a_file_that_is_not_parquet_at_all(tmp_path: Path) -> None:
    path = tmp_path / "run.parquet"
    path.write_bytes(b"not parquet, not at all")
    with pytest.raises(DataError, match="not a readable Parquet file"):
        smarttire.read(path)


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.parquet"
    path.touch()
    with pytest.raises(DataError, match="the file is empty"):
        smarttire.read(path)


def test_not_numeric_column(tmp_path: Path) -> None:
    path = tmp_path / "text.parquet"
    pq.write_table(pa.table({"time": [0.0, 1.0], "acc_radial": ["a", "b"],
                             "acc_tangential": [0.0, 0.0]}), path)
    with pytest.raises(DataError, match="column 'acc_radial' is not numeric"):
        smarttire.read(path)


def test_bad_schema_metadata(tmp_path: Path) -> None:
    path = tmp_path / "bad.parquet"
    table = pa.table({"time": [0.0, 1.0], "acc_radial": [0.0, 0.0], "acc_tangential": [0.0, 0.0]})
    pq.write_table(table.replace_schema_metadata({b"smarttire": b"{oops"}), path)
    with pytest.raises(DataError, match="metadata is not valid JSON"):
        smarttire.read(path)
    other = json.dumps({"format": "something-else", "version": 1, "sample_rate": 1.0})
    pq.write_table(table.replace_schema_metadata({b"smarttire": other.encode()}), path)
    with pytest.raises(DataError, match="'format' is 'something-else'"):
        smarttire.read(path)


def test_missing_column_in_parquet(tmp_path: Path) -> None:
    path = tmp_path / "cols.parquet"
    pq.write_table(pa.table({"time": [0.0, 1.0], "acc_radial": [0.0, 0.0]}), path)
    with pytest.raises(DataError, match="missing column acc_tangential; found columns: time"):
        smarttire.read(path)


def test_failed_write_leaves_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "run.parquet"
    path.write_bytes(b"old")

    def broken(table: pa.Table, where: Path) -> None:
        Path(where).write_bytes(b"PAR1 half a file")
        raise OSError("disk full")

    monkeypatch.setattr(parquet.pq, "write_table", broken)
    with pytest.raises(OSError, match="disk full"):
        smarttire.write(_recording(), path)
    assert path.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.parquet"]


def test_read_only_the_columns_asked_for(tmp_path: Path) -> None:
    rec = _recording()
    path = smarttire.write(rec, tmp_path / "run.parquet")
    some = parquet.read(path, columns=["load", "pressure", "no_such_channel"])
    # The required channels always; "pressure" is a metadata constant here.
    assert some.channel_names == ["time", "acc_radial", "acc_tangential", "load"]
    for name in some:
        assert some[name].tobytes() == rec[name].tobytes()
    assert some.metadata == rec.metadata
    assert parquet.read(path, columns=[]).channel_names == [
        "time", "acc_radial", "acc_tangential"
    ]


def test_a_text_column_not_asked_for_is_not_read(tmp_path: Path) -> None:
    path = tmp_path / "text.parquet"
    pq.write_table(pa.table({"time": [0.0, 1.0], "acc_radial": [0.0, 0.0],
                             "acc_tangential": [0.0, 0.0], "note": ["a", "b"]}), path)
    assert "note" not in parquet.read(path, columns=[])
    with pytest.raises(DataError, match="column 'note' is not numeric"):
        parquet.read(path)


def test_row_groups_integers_and_nulls_become_float64(tmp_path: Path) -> None:
    path = tmp_path / "groups.parquet"
    n = 1000
    t = np.arange(n) / 1000.0
    radial = np.sin(t)
    tangential = pa.array(np.arange(n, dtype=np.int32))
    lateral = pa.array([None if i % 7 == 0 else float(i) for i in range(n)])
    pq.write_table(pa.table({"time": t, "acc_radial": radial, "acc_tangential": tangential,
                             "acc_lateral": lateral}), path, row_group_size=128)
    assert pq.ParquetFile(path).num_row_groups == 8
    rec = smarttire.read(path)
    assert rec.time.tobytes() == t.tobytes()
    assert rec.acc_radial.tobytes() == radial.tobytes()
    assert rec.acc_tangential.dtype == np.float64
    assert np.array_equal(rec.acc_tangential, np.arange(n))
    expected = np.where(np.arange(n) % 7 == 0, np.nan, np.arange(n, dtype=np.float64))
    assert rec.acc_lateral is not None
    assert np.array_equal(rec.acc_lateral, expected, equal_nan=True)


def test_column_to_float64_views_one_float64_chunk_in_place() -> None:
    values = np.linspace(0.0, 1.0, 11)
    array = pa.array(values)
    view = parquet.column_to_float64(array)
    assert view.tobytes() == values.tobytes()
    assert not view.flags.writeable  # shared with Arrow, as to_numpy gives it
    sliced = parquet.column_to_float64(array.slice(3, 4))
    assert sliced.tolist() == values[3:7].tolist()
    assert parquet.column_to_float64(pa.chunked_array([], type=pa.float64())).size == 0


def test_reading_does_not_import_pandas(tmp_path: Path) -> None:
    """pandas costs a few hundred ms of start-up; reading float64 columns needs none."""
    path = smarttire.write(_recording(), tmp_path / "run.parquet")
    code = (
        "import sys, smarttire\n"
        f"rec = smarttire.read({str(path)!r})\n"
        "print(rec.n_samples, 'pandas' in sys.modules, 'pyarrow.dataset' in sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["50", "False", "False"]
