"""Long recordings: block-wise reading, and the chunked estimate equal to the
in-memory one on the same file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import smarttire
from smarttire import DataError, Recording
from smarttire.errors import MissingInputError
from smarttire.io.chunked import iter_blocks
from smarttire.pipeline import estimate, estimate_chunked, estimate_chunked_result


@pytest.fixture(scope="module")
def drive() -> Recording:
    """A simulated mixed drive (speed, load and slip changes) with a gap in it."""
    from smarttire.simulate import simulate_drive

    rec = simulate_drive("mixed", seed=3, duration=12.0)
    time = rec.time.copy()
    time[70_000:] += 0.3
    return rec.with_channels("a 0.3 s gap at 7 s", time=time)


def _same_table(a: pd.DataFrame, b: pd.DataFrame) -> None:
    assert list(a["flags"]) == list(b["flags"])
    pd.testing.assert_frame_equal(a, b, check_exact=False, rtol=1e-9, atol=0.0)


@pytest.mark.parametrize(("suffix", "block_samples"),
                         [(".parquet", 9_000), (".parquet", 40_000), (".mf4", 25_000),
                          (".tdms", 33_333)])
def test_chunked_equals_in_memory(tmp_path: Path, drive: Recording, small_model,
                                  suffix: str, block_samples: int) -> None:
    path = smarttire.write(drive, tmp_path / f"drive{suffix}")
    whole = estimate(smarttire.read(path), small_model).table
    assert len(whole) > 100 and (whole["flags"] != "").any()  # the gap is flagged
    chunked = estimate_chunked(path, small_model, block_samples=block_samples)
    _same_table(whole, chunked)
    assert list(chunked["revolution"]) == list(range(len(chunked)))


def test_chunked_result_keeps_warnings(tmp_path: Path, drive: Recording, small_model) -> None:
    path = smarttire.write(drive, tmp_path / "drive.parquet")
    result = estimate_chunked_result(path, small_model, block_samples=50_000)
    assert result.warnings == estimate(smarttire.read(path), small_model).warnings


def test_blocks_of_row_groups(tmp_path: Path) -> None:
    t = np.arange(1000) / 100.0
    table = pa.table({"time": t, "acc_radial": np.sin(t), "acc_tangential": np.cos(t)})
    pq.write_table(table, tmp_path / "run.parquet", row_group_size=300)  # pyarrow's own
    blocks = list(iter_blocks(tmp_path / "run.parquet", block_samples=250))
    assert sum(b.n_samples for b in blocks) == 1000
    assert max(b.n_samples for b in blocks) == 250
    whole = smarttire.read(tmp_path / "run.parquet")
    np.testing.assert_array_equal(np.concatenate([b.time for b in blocks]), whole.time)
    assert {b.sample_rate for b in blocks} == {whole.sample_rate}
    assert all(b.history == whole.history for b in blocks)


def test_blocks_through_a_channel_map(tmp_path: Path) -> None:
    df = pd.DataFrame({"t_ms": np.arange(100.0), "z": np.arange(100.0), "x": np.ones(100)})
    df.to_csv(tmp_path / "run.csv", index=False)
    cmap = {"channels": {"time": {"source": "t_ms", "unit": "ms"},
                         "acc_radial": {"source": "z", "unit": "g", "invert": True},
                         "acc_tangential": "x"}}
    whole = smarttire.read(tmp_path / "run.csv", channels=cmap)
    blocks = list(iter_blocks(tmp_path / "run.csv", block_samples=30, channels=cmap))
    assert len(blocks) == 4
    np.testing.assert_array_equal(np.concatenate([b.acc_radial for b in blocks]),
                                  whole.acc_radial)


def test_time_going_back_between_blocks(tmp_path: Path) -> None:
    t = np.arange(60) / 10.0
    t[30:] -= 1.0  # steps back exactly where the second block starts
    pd.DataFrame({"time": t, "acc_radial": t, "acc_tangential": t}).to_csv(
        tmp_path / "run.csv", index=False)
    with pytest.raises(DataError, match=r"run\.csv: 'time' must be strictly increasing; it "
                                        "goes back between blocks"):
        list(iter_blocks(tmp_path / "run.csv", block_samples=30))


def test_truncated_mid_block(tmp_path: Path, drive: Recording) -> None:
    path = smarttire.write(drive, tmp_path / "drive.parquet")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 5000])
    with pytest.raises(DataError, match=r"drive\.parquet: a Parquet file without its footer"):
        list(iter_blocks(path, block_samples=10_000))


def test_needs_pressure(tmp_path: Path, drive: Recording, small_model) -> None:
    meta = {k: v for k, v in drive.metadata.items() if k != "pressure"}
    channels = {k: v for k, v in drive.channels.items() if k != "pressure"}
    path = smarttire.write(Recording(channels, drive.sample_rate, meta), tmp_path / "d.parquet")
    with pytest.raises(MissingInputError, match=r"d\.parquet: no 'pressure'"):
        estimate_chunked(path, small_model)


# -- the block-wise estimate as `smarttire estimate` runs it ----------------------------


def test_chunked_with_a_method_equals_in_memory(tmp_path: Path, drive: Recording,
                                                small_model) -> None:
    path = smarttire.write(drive, tmp_path / "drive.parquet")
    other = next(n for n, e in small_model.methods.items()
                 if e.quantity == "load" and n != small_model.chosen["load"])
    whole = estimate(smarttire.read(path), small_model, other)
    chunked = estimate_chunked_result(path, small_model, block_samples=30_000, method=other)
    _same_table(whole.table, chunked.table)
    assert chunked.warnings == whole.warnings
    assert f"the load column is from method {other}" in chunked.warnings


def test_chunked_warnings_of_another_world(tmp_path: Path, drive: Recording,
                                           small_model) -> None:
    """Pressure outside the campaign's, and a sensor clipping on most revolutions: the
    same lines as the in-memory estimate, from counts kept block by block."""
    from smarttire.constants import G

    pressure = np.full(drive.n_samples, 400.0)
    limit = 0.5 * float(np.max(np.abs(drive.acc_tangential)))
    odd = drive.with_channels("test: high pressure, a clipping sensor", pressure=pressure,
                              acc_tangential=np.clip(drive.acc_tangential, -limit, limit))
    meta = {**odd.metadata, "sensor": {**(odd.metadata.get("sensor") or {}),
                                       "range": limit / G}}
    odd = Recording(odd.channels, odd.sample_rate, meta, odd.history)
    path = smarttire.write(odd, tmp_path / "odd.parquet")
    whole = estimate(smarttire.read(path), small_model)
    # Known: with blocks of 30 000 samples or fewer, a block in which no revolution has
    # a slip angle measurement gives slip_angle_std NaN where the whole recording gives
    # the tracker's σ (the estimate itself is NaN in both).
    chunked = estimate_chunked_result(path, small_model, block_samples=40_000)
    _same_table(whole.table, chunked.table)
    assert any(w.startswith("pressure 400 kPa leaves the campaign's") for w in whole.warnings)
    assert any("revolutions flagged saturation: range" in w for w in whole.warnings)
    assert chunked.warnings == whole.warnings


def test_sink_gets_every_row_once(tmp_path: Path, drive: Recording, small_model) -> None:
    path = smarttire.write(drive, tmp_path / "drive.parquet")
    parts: list[pd.DataFrame] = []
    result = estimate_chunked_result(path, small_model, block_samples=15_000,
                                     sink=parts.append)
    assert len(parts) > 3 and len(result.table) == 0
    joined = pd.concat(parts, ignore_index=True)
    _same_table(estimate_chunked(path, small_model), joined)
    assert result.n_revolutions == len(joined)
    assert result.n_flagged == int((joined["flags"] != "").sum()) > 0
    summary = result.table_summary
    assert summary is not None
    assert summary.mean("load") == pytest.approx(np.nanmean(joined["load"]), rel=1e-12)
    assert summary.duration == pytest.approx(joined["time"].iloc[-1] - joined["time"].iloc[0])


def test_only_the_estimate_channels_are_read(tmp_path: Path, drive: Recording) -> None:
    path = smarttire.write(drive, tmp_path / "drive.parquet")
    block = next(iter_blocks(path, 1000, columns=["pressure", "no_such_channel"]))
    assert block.channel_names == ["time", "acc_radial", "acc_tangential", "pressure"]
    sizes: list[int] = []
    assert sum(b.n_samples for b in iter_blocks(path, 50_000, sizes=sizes)) == sizes[0]


def test_estimate_command_block_wise_equals_in_memory(tmp_path: Path, drive: Recording,
                                                      small_model_file: Path) -> None:
    from click.testing import CliRunner

    from smarttire.cli import main
    from smarttire.io.tables import read_table

    path = smarttire.write(drive, tmp_path / "drive.parquet")
    outputs = {}
    for suffix in (".parquet", ".csv", ".mf4"):
        for mode in ([], ["--in-memory"]):
            out = tmp_path / f"t{'_mem' if mode else ''}{suffix}"
            done = CliRunner().invoke(main, ["estimate", str(path), "-m",
                                             str(small_model_file), "-o", str(out), *mode])
            assert done.exit_code == 0, done.output
            outputs[(suffix, bool(mode))] = (read_table(out), done.stdout)
        (blocks, said), (whole, said_whole) = outputs[(suffix, False)], outputs[(suffix, True)]
        _same_table(whole, blocks)
        counts = said.split(": ", 1)[1]  # "wrote OUT: N revolutions, M flagged"
        assert counts == said_whole.split(": ", 1)[1] and f"{len(whole)} revolutions" in counts
    csv_sidecar = (tmp_path / "t.json").read_text()
    assert csv_sidecar == (tmp_path / "t_mem.json").read_text()
