"""Every registered format, by being registered: written, read back equal (within
the format's precision), and read in blocks that join to the whole read.

A new format needs no test of its own here: registering it in
:mod:`smarttire.io.formats` puts it through these (an ObsPy-style round trip).
"""

from __future__ import annotations

import sys
import types
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import smarttire
from smarttire import Recording
from smarttire.io import formats as registry
from smarttire.io.chunked import iter_blocks
from smarttire.io.formats import Format, formats
from smarttire.io.sources import RecordingSource, open_source

FORMATS = formats()
IDS = [fmt.name for fmt in FORMATS]


def _recording() -> Recording:
    """Integral floats, a NaN, a channel outside the contract, metadata and history."""
    n = 1000
    t = np.arange(n) / 1000.0
    rng = np.random.default_rng(7)
    lateral = rng.normal(size=n)
    lateral[17] = np.nan
    return Recording(
        {"time": t, "acc_radial": np.round(100.0 * np.sin(7 * t)),  # integral values
         "acc_tangential": rng.normal(size=n) * 1e-3, "acc_lateral": lateral,
         "load": np.full(n, 4000.0), "strain": np.linspace(-1.0, 1.0, n)},
        1000.0,
        {"pressure": 220.0, "tire": {"size": "205/55R16", "outer_radius": 0.3165},
         "units": {"strain": "um/m"}},
        ["simulated", "a second step"],
    )


def _same(a: Recording, b: Recording, rtol: float) -> None:
    assert a.channel_names == b.channel_names
    assert a.sample_rate == b.sample_rate and a.metadata == b.metadata
    assert a.history == b.history
    for name in a.channel_names:
        assert b[name].dtype == np.float64, name
        np.testing.assert_allclose(b[name], a[name], rtol=rtol, atol=0.0, equal_nan=True,
                                   err_msg=name)


@pytest.mark.parametrize("fmt", FORMATS, ids=IDS)
def test_write_read_is_the_recording(tmp_path: Path, fmt: Format) -> None:
    rec = _recording()
    for extension in fmt.extensions:
        path = smarttire.write(rec, tmp_path / f"run{extension}")
        back = smarttire.read(path)
        _same(rec, back, fmt.rtol)
        if fmt.rtol == 0.0:
            assert back.equals(rec)


@pytest.mark.parametrize("fmt", FORMATS, ids=IDS)
@pytest.mark.parametrize("block_samples", [1, 97, 1000, 5000])
def test_blocks_join_to_the_whole_read(tmp_path: Path, fmt: Format, block_samples: int) -> None:
    path = smarttire.write(_recording(), tmp_path / f"run{fmt.extensions[0]}")
    whole = smarttire.read(path)
    blocks = list(iter_blocks(path, block_samples=block_samples))
    assert all(0 < b.n_samples <= block_samples for b in blocks)
    joined = Recording({n: np.concatenate([b[n] for b in blocks]) for n in whole},
                       blocks[0].sample_rate, blocks[0].metadata, blocks[0].history)
    _same(whole, joined, 0.0)
    assert all(b.history == whole.history for b in blocks)


@pytest.mark.parametrize("fmt", FORMATS, ids=IDS)
def test_only_some_columns(tmp_path: Path, fmt: Format) -> None:
    path = smarttire.write(_recording(), tmp_path / f"run{fmt.extensions[0]}")
    some = smarttire.read(path, columns=["load", "no_such_channel"])
    assert some.channel_names == ["time", "acc_radial", "acc_tangential", "load"]
    block = next(iter_blocks(path, 100, columns=["load"]))
    assert block.channel_names == some.channel_names


@pytest.mark.parametrize("fmt", FORMATS, ids=IDS)
def test_the_registry_knows_every_extension(fmt: Format) -> None:
    for extension in fmt.extensions:
        assert registry.format_for(f"drive{extension.upper()}") == fmt
        assert extension in registry.FORMATS and extension in registry.extensions()
    assert fmt.label and fmt.metadata


def test_a_format_without_a_block_reader_is_read_whole_and_cut(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The documented fallback of open_source: the format's read, cut into blocks."""
    rec = _recording()
    module = types.ModuleType("whole_only_format")
    module.read = lambda path: rec  # type: ignore[attr-defined]
    module.write = lambda recording, path: Path(path).write_text("x")  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "whole_only_format", module)
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    registry.register(Format("whole", (".whole",), "whole_only_format"))
    path = smarttire.write(rec, tmp_path / "run.whole")
    with open_source(path) as source:
        assert isinstance(source, RecordingSource)
    blocks = list(iter_blocks(path, block_samples=300))
    assert [b.n_samples for b in blocks] == [300, 300, 300, 100]
    np.testing.assert_array_equal(np.concatenate([b["strain"] for b in blocks]), rec["strain"])


def test_csv_numbers_read_as_float64(tmp_path: Path) -> None:
    """Integral values in a CSV written by another tool are floats too, as from the
    other formats: a recording's channels and a table's numeric columns."""
    from smarttire.io.tables import read_table, write_table

    (tmp_path / "hand.csv").write_text("time,acc_radial,acc_tangential,load\n"
                                       "0,1,2,4000\n1,1,2,4000\n2,1,2,4000\n")
    rec = smarttire.read(tmp_path / "hand.csv")
    assert {rec[n].dtype for n in rec} == {np.dtype(np.float64)}
    table = pd.DataFrame({"revolution": [0, 1], "time": [1.0, 2.0], "load": [4000.0, 4100.0],
                          "flags": ["", "gap"]})
    backs = {}
    for suffix in (".csv", ".parquet"):
        back = backs[suffix] = read_table(write_table(table, tmp_path / f"t{suffix}"))
        assert back["load"].dtype == back["time"].dtype == np.float64, suffix
        assert back["revolution"].dtype == np.int64, suffix
    pd.testing.assert_frame_equal(backs[".csv"], backs[".parquet"])


def test_a_table_without_any_flag_reads_without_a_pandas_warning(tmp_path: Path) -> None:
    """A Parquet table whose flags column is all missing (float NaN to pandas)."""
    pd.DataFrame({"time": [1.0, 2.0], "flags": [np.nan, np.nan]}).to_parquet(
        tmp_path / "t.parquet")
    from smarttire.io.tables import read_table

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        table = read_table(tmp_path / "t.parquet")
    assert list(table["flags"]) == ["", ""]


@pytest.mark.parametrize("rate", ["abc", None, -5.0])
def test_a_bad_sample_rate_in_the_metadata_is_one_error_whole_and_in_blocks(
        tmp_path: Path, rate: object) -> None:
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    from smarttire import DataError

    t = np.arange(100) / 100.0
    meta = {"format": "smarttire-recording", "version": 1, "sample_rate": rate}
    table = pa.table({"time": t, "acc_radial": t, "acc_tangential": t})
    path = tmp_path / "bad.parquet"
    pq.write_table(table.replace_schema_metadata({b"smarttire": json.dumps(meta).encode()}),
                   path)
    messages = []
    for attempt in (lambda: smarttire.read(path), lambda: list(iter_blocks(path, 10))):
        with pytest.raises(DataError, match="sample_rate must be") as info:
            attempt()
        messages.append(str(info.value))
    assert messages[0] == messages[1]
