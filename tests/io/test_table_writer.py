"""TableWriter: a per-revolution table written block by block, committed at the end."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from smarttire.io.tables import TableWriter, read_table, write_table


def _table(n: int, start: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(start)
    load = rng.normal(4000.0, 50.0, n)
    load[::7] = np.nan
    return pd.DataFrame({"revolution": np.arange(start, start + n), "time": 0.1 * np.arange(
        start, start + n), "load": load, "flags": ["gap" if i % 5 == 0 else "" for i in
                                                    range(n)]})


@pytest.mark.parametrize("suffix", [".parquet", ".csv", ".mf4"])
def test_written_in_blocks_equals_written_whole(tmp_path: Path, suffix: str,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    import smarttire.io.tables as tables

    monkeypatch.setattr(tables, "ROW_GROUP_ROWS", 10)  # several row groups
    parts = [_table(7, 0), _table(0, 7), _table(12, 7), _table(5, 19)]
    whole = pd.concat(parts, ignore_index=True)
    write_table(whole, tmp_path / f"whole{suffix}")
    with TableWriter(tmp_path / f"blocks{suffix}") as out:
        for part in parts:
            out.write(part)
        assert not (tmp_path / f"blocks{suffix}").exists()  # committed only at the end
    a, b = read_table(tmp_path / f"whole{suffix}"), read_table(tmp_path / f"blocks{suffix}")
    pd.testing.assert_frame_equal(a, b)
    if suffix == ".csv":
        assert (tmp_path / "blocks.json").read_text() == (tmp_path / "whole.json").read_text()
    if suffix == ".parquet":
        import pyarrow.parquet as pq

        assert pq.ParquetFile(tmp_path / "blocks.parquet").num_row_groups == 2  # 19 + 5
        assert pq.read_schema(tmp_path / "blocks.parquet").field("load").metadata[
            b"unit"] == b"N"


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_a_failure_leaves_what_was_there(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"t{suffix}"
    write_table(_table(3), path)
    before = path.read_bytes()
    with pytest.raises(RuntimeError, match="half way"), TableWriter(path) as out:
        out.write(_table(4))
        raise RuntimeError("half way")
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [path.name, *(["t.json"] if suffix == ".csv" else [])])  # no temporary file left


def test_no_rows_is_an_empty_table(tmp_path: Path) -> None:
    with TableWriter(tmp_path / "t.parquet") as out:
        out.write(_table(0))
    assert list(read_table(tmp_path / "t.parquet").columns) == list(_table(0).columns)


def test_columns_must_not_change(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="a block has columns"), \
            TableWriter(tmp_path / "t.parquet") as out:
        out.write(_table(2))
        out.write(_table(2).drop(columns="load"))
    assert not (tmp_path / "t.parquet").exists()
