"""The per-revolution table written from columns (no pandas) equals the DataFrame's.

``smarttire estimate FILE -o TABLE.parquet`` hands :class:`TableWriter` each
block of rows as a mapping of columns, so that pandas is never imported. The
file must hold what :func:`write_table` writes of the same rows as a DataFrame:
the same values, NaN as null, ``flags`` as text, ``revolution`` as integers,
on any split into blocks.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.io.tables import TableWriter, read_table, write_table
from smarttire.pipeline import EstimateResult, TableSummary, columns_of, estimate_chunked_result


def _rows(n: int, seed: int) -> list[dict[str, object]]:
    rng = np.random.default_rng(seed)
    load = rng.normal(4000.0, 300.0, n)
    load[rng.random(n) < 0.2] = np.nan
    flags = rng.choice(["", "gap", "saturation,fallback_load", "é"], n)
    return [{"revolution": i, "time": 0.1 * i, "load": float(load[i]), "flags": str(flags[i])}
            for i in range(n)]


@settings(max_examples=25, deadline=None)
@given(n=st.integers(0, 60), cuts=st.lists(st.integers(0, 60), max_size=4),
       seed=st.integers(0, 2**16))
def test_columns_write_as_the_dataframe_does(tmp_path_factory, n, cuts, seed) -> None:
    folder = tmp_path_factory.mktemp("columns")
    rows = _rows(n, seed)
    names = ["revolution", "time", "load", "flags"]
    frame = pd.DataFrame(rows, columns=names)
    write_table(frame, folder / "frame.parquet")
    bounds = sorted({0, n, *[c for c in cuts if c <= n]})
    with TableWriter(folder / "columns.parquet") as out:
        for lo, hi in itertools.pairwise(bounds):
            out.write(columns_of(rows[lo:hi], names))
        if n == 0:
            out.write(columns_of([], names))
    a, b = read_table(folder / "frame.parquet"), read_table(folder / "columns.parquet")
    if n:
        pd.testing.assert_frame_equal(a, b)
        arrow_a, arrow_b = (pq.read_table(folder / f) for f in ("frame.parquet",
                                                              "columns.parquet"))
        assert arrow_a.column("load").null_count == arrow_b.column("load").null_count
        assert arrow_a.schema.types == arrow_b.schema.types
    else:
        assert len(b) == 0 and list(b.columns) == names


def test_columns_and_dataframes_mix_in_one_table(tmp_path: Path) -> None:
    rows = _rows(30, 1)
    names = ["revolution", "time", "load", "flags"]
    with TableWriter(tmp_path / "t.parquet") as out:
        out.write(columns_of(rows[:10], names))
        out.write(pd.DataFrame(rows[10:], columns=names))
    whole = pd.DataFrame(rows, columns=names)
    pd.testing.assert_frame_equal(read_table(tmp_path / "t.parquet"), whole)


@pytest.mark.parametrize("suffix", [".csv", ".mf4"])
def test_columns_to_csv_and_mdf(tmp_path: Path, suffix: str) -> None:
    rows = _rows(12, 2)
    names = ["revolution", "time", "load", "flags"]
    with TableWriter(tmp_path / f"t{suffix}") as out:
        out.write(columns_of(rows[:5], names))
        out.write(columns_of(rows[5:], names))
    write_table(pd.DataFrame(rows, columns=names), tmp_path / f"f{suffix}")
    pd.testing.assert_frame_equal(read_table(tmp_path / f"t{suffix}"),
                                  read_table(tmp_path / f"f{suffix}"))


def test_summary_of_columns_equals_that_of_the_dataframe() -> None:
    rows = _rows(40, 3)
    for row in rows:
        row.update(slip_angle=0.1, pressure=250.0, speed=20.0)
    names = list(rows[0])
    columns = columns_of(rows, names)
    a, b = TableSummary.of(columns), TableSummary.of(pd.DataFrame(rows, columns=names))
    assert (a.n_revolutions, a.n_flagged, a.flag_counts, a.ranges) == \
        (b.n_revolutions, b.n_flagged, b.flag_counts, b.ranges)
    assert a.mean("load") == b.mean("load")
    result = EstimateResult(columns)
    pd.testing.assert_frame_equal(result.table, pd.DataFrame(rows, columns=names))


def test_column_sink_gives_the_rows_of_the_sink(tmp_path: Path, small_model) -> None:
    import smarttire
    from smarttire.simulate import simulate_drive

    path = smarttire.write(simulate_drive("mixed", seed=4, duration=6.0),
                           tmp_path / "drive.parquet")
    frames: list[pd.DataFrame] = []
    blocks: list[dict[str, object]] = []
    a = estimate_chunked_result(path, small_model, block_samples=12_000, sink=frames.append)
    b = estimate_chunked_result(path, small_model, block_samples=12_000,
                                column_sink=blocks.append)
    assert len(frames) == len(blocks) > 2
    joined = pd.concat([pd.DataFrame(block) for block in blocks], ignore_index=True)
    pd.testing.assert_frame_equal(pd.concat(frames, ignore_index=True), joined)
    assert a.warnings == b.warnings and a.n_revolutions == b.n_revolutions
    with pytest.raises(ValueError, match="not both"):
        estimate_chunked_result(path, small_model, sink=frames.append,
                                column_sink=blocks.append)


def test_a_column_a_row_lacks_is_nan_as_in_a_dataframe() -> None:
    rows: list[dict[str, object]] = [{"revolution": 0, "time": 0.1, "flags": ""},
                                     {"revolution": 1, "flags": "gap"}]
    names = ["revolution", "time", "flags"]
    pd.testing.assert_frame_equal(pd.DataFrame(columns_of(rows, names)),
                                  pd.DataFrame(rows, columns=names))


def test_numbers_given_as_lists_stay_numbers(tmp_path: Path) -> None:
    with TableWriter(tmp_path / "t.parquet") as out:
        out.write({"time": [0.1, 0.2], "load": [4000.0, float("nan")], "flags": ["", "x"]})
    table = pq.read_table(tmp_path / "t.parquet")
    assert [str(t) for t in table.schema.types] == ["double", "double", "large_string"]
    assert table.column("load").null_count == 1
