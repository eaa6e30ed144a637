"""CSV recording files with a JSON sidecar: exact round trips, inference, bad files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import smarttire
from smarttire import DataError, Recording
from smarttire.io import csv as csv_format
from smarttire.recording import CONSTANT_CHANNELS
from smarttire.timebase import TIME_NOTE

HEADER = "time,acc_radial,acc_tangential,acc_lateral\n"


def _recording() -> Recording:
    t = np.arange(6) / 1000.0
    radial = np.array([900.1, np.nan, 0.1, 1 / 3, -0.0, 5e-324])
    return Recording(
        {"time": t, "acc_radial": radial, "acc_tangential": -radial, "acc_lateral": t * 2},
        1000.0,
        {"pressure": 220.0, "tire": {"size": "225/60R16"}},
        ["written by hand"],
    )


def _same_bits(a: Recording, b: Recording) -> bool:
    """Equal, and every non-NaN value the same bits (0.0 and -0.0 differ)."""
    # What the reader notes on the time stamps (smarttire.timebase) is not the writer's.
    history = [h for h in a.history if not h.startswith(TIME_NOTE)]
    if not a.equals(b) or history != [h for h in b.history if not h.startswith(TIME_NOTE)]:
        return False
    for name in a:
        x, y = a[name], b[name]
        keep = ~np.isnan(x)
        if x[keep].tobytes() != y[keep].tobytes():
            return False
    return True


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_round_trip_is_exact(tmp_path: Path) -> None:
    rec = _recording()
    path = smarttire.write(rec, tmp_path / "run.csv")
    assert _same_bits(smarttire.read(path), rec)
    lines = path.read_text().splitlines()
    assert lines[0] == HEADER.strip()
    assert lines[2] == "0.001,NaN,NaN,0.002"
    sidecar = json.loads((tmp_path / "run.json").read_text())
    assert sidecar["format"] == "smarttire-recording"
    assert sidecar["sample_rate"] == 1000.0
    assert sidecar["processing"] == ["written by hand"]


def test_without_sidecar_the_sample_rate_is_inferred(tmp_path: Path) -> None:
    t = np.arange(10) * 1e-4
    t[5:] += 0.003  # a gap does not move the median step
    text = HEADER + "".join(f"{x!r},1.0,2.0,3.0\n" for x in t.tolist())
    rec = smarttire.read(_write(tmp_path / "hand.csv", text))
    assert rec.sample_rate == 10000.0
    assert rec.sample_rate_inferred
    assert rec.history == [
        "sample_rate inferred: 10000 Hz from the median time step (no sidecar hand.json)"
    ]
    assert rec.gaps().tolist() == [4]


def test_inferred_rate_is_remembered_after_writing(tmp_path: Path) -> None:
    text = HEADER + "0,1,2,3\n0.5,1,2,3\n1.0,1,2,3\n"
    rec = smarttire.read(_write(tmp_path / "hand.csv", text))
    again = smarttire.read(smarttire.write(rec, tmp_path / "copy.parquet"))
    assert again.sample_rate == 2.0 and again.sample_rate_inferred


def test_one_sample_without_sidecar(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="cannot infer the sample rate from 1 sample"):
        smarttire.read(_write(tmp_path / "one.csv", HEADER + "0,1,2,3\n"))


def test_hand_written_with_spaces(tmp_path: Path) -> None:
    text = "time, acc_radial, acc_tangential\n0.0, 1.5, 2\n0.01, 2.5, NaN\n"
    rec = smarttire.read(_write(tmp_path / "spaces.csv", text))
    assert rec.channel_names == ["time", "acc_radial", "acc_tangential"]
    assert rec.nan_counts() == {"acc_tangential": 1}


def test_no_time_column(tmp_path: Path) -> None:
    path = _write(tmp_path / "notime.csv", "t,acc_radial,acc_tangential\n0,1,2\n1,1,2\n")
    with pytest.raises(DataError) as info:
        smarttire.read(path)
    assert info.value.source == str(path)
    assert "missing column time; found columns: t, acc_radial, acc_tangential" in str(info.value)


def test_misspelled_acceleration_column(tmp_path: Path) -> None:
    path = _write(tmp_path / "typo.csv", "time,acc_radial,acc_tangental\n0,1,2\n1,1,2\n")
    with pytest.raises(DataError) as info:
        smarttire.read(path)
    message = str(info.value)
    assert message.startswith(f"{path}: missing column acc_tangential")
    assert "found columns: time, acc_radial, acc_tangental" in message
    assert "did you mean 'acc_tangental'" in message


@pytest.mark.parametrize(
    ("rows", "pattern"),
    [
        ("0,1,2\n0.2,1,2\n0.1,1,2\n", "strictly increasing; it goes back at sample 2"),
        ("0,1,2\n0.1,1,2\n0.1,1,2\n", "strictly increasing; it repeats at sample 2"),
        ("0,1,2\nNaN,1,2\n0.2,1,2\n", "'time' is not finite at sample 1"),
        ("0,1,2\n,1,2\n0.2,1,2\n", "'time' is not finite at sample 1"),
    ],
)
def test_bad_time(tmp_path: Path, rows: str, pattern: str) -> None:
    path = _write(tmp_path / "time.csv", "time,acc_radial,acc_tangential\n" + rows)
    with pytest.raises(DataError, match=pattern):
        smarttire.read(path)


def test_nan_in_acceleration_is_allowed(tmp_path: Path) -> None:
    text = HEADER + "0,NaN,2,3\n0.1,1,,3\n0.2,NaN,2,nan\n"
    rec = smarttire.read(_write(tmp_path / "nan.csv", text))
    assert rec.nan_counts() == {"acc_radial": 2, "acc_tangential": 1, "acc_lateral": 1}


def test_not_numeric_column(tmp_path: Path) -> None:
    path = _write(tmp_path / "text.csv", HEADER + "0,1,2,high\n0.1,1,2,low\n")
    with pytest.raises(DataError, match="column 'acc_lateral' is not numeric"):
        smarttire.read(path)


def test_ragged_rows(tmp_path: Path) -> None:
    path = _write(tmp_path / "ragged.csv", HEADER + "0,1,2,3\n0.1,1,2,3,4,5\n")
    with pytest.raises(DataError, match="not a valid CSV file"):
        smarttire.read(path)


def test_empty_file_and_header_only(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="the file is empty"):
        smarttire.read(_write(tmp_path / "empty.csv", ""))
    with pytest.raises(DataError, match="no header line"):
        smarttire.read(_write(tmp_path / "blank.csv", "\n\n"))
    with pytest.raises(DataError, match="the recording has no samples"):
        smarttire.read(_write(tmp_path / "header.csv", HEADER))


def test_binary_file(tmp_path: Path) -> None:
    path = tmp_path / "binary.csv"
    path.write_bytes(b"\xff\xfe\x00\x01" * 10)
    with pytest.raises(DataError, match="not a text"):
        smarttire.read(path)


def test_sidecar_not_json(tmp_path: Path) -> None:
    path = _write(tmp_path / "run.csv", HEADER + "0,1,2,3\n0.1,1,2,3\n")
    sidecar = _write(tmp_path / "run.json", '{"format": "smarttire-recording",')
    with pytest.raises(DataError, match=r"not valid JSON .*\(the sidecar of run.csv\)") as info:
        smarttire.read(path)
    assert info.value.source == str(sidecar)


def test_sidecar_wrong_format(tmp_path: Path) -> None:
    path = _write(tmp_path / "run.csv", HEADER + "0,1,2,3\n0.1,1,2,3\n")
    _write(tmp_path / "run.json", json.dumps({"format": "other-tool", "sample_rate": 10}))
    with pytest.raises(DataError, match="'format' is 'other-tool', expected 'smarttire-recording'"):
        smarttire.read(path)


def test_failed_write_leaves_the_old_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _write(tmp_path / "run.csv", "old csv")
    _write(tmp_path / "run.json", "old json")

    def broken(column: np.ndarray) -> list[str]:
        raise OSError("disk full")

    monkeypatch.setattr(csv_format, "_format_column", broken)
    with pytest.raises(OSError, match="disk full"):
        smarttire.write(_recording(), path)
    assert path.read_text() == "old csv"
    assert (tmp_path / "run.json").read_text() == "old json"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.json"]


def test_large_write_in_chunks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(csv_format, "_CHUNK", 7)
    t = np.arange(100) / 50.0
    rec = Recording({"time": t, "acc_radial": np.sqrt(t), "acc_tangential": -t}, 50.0)
    assert _same_bits(smarttire.read(smarttire.write(rec, tmp_path / "big.csv")), rec)


# -- property: Parquet -> Recording -> CSV -> Recording is exact -----------------

_values = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True, width=64)
_finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
_names = st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True).filter(
    lambda name: name not in {"time", "acc_radial", "acc_tangential", "acc_lateral",
                              *CONSTANT_CHANNELS}
)
_json_leaf = st.none() | st.booleans() | st.integers() | _finite | st.text(max_size=12)


@st.composite
def recordings(draw: st.DrawFn) -> Recording:
    n = draw(st.integers(min_value=2, max_value=30))
    rate = draw(st.floats(min_value=1.0, max_value=1e6))
    gaps = st.sampled_from([1.0, 1.0, 1.0, 2.5, 40.0])  # steps in sample periods
    steps = draw(hnp.arrays(np.float64, n - 1, elements=gaps))
    start = draw(st.floats(min_value=-10.0, max_value=1e3))
    time = start + np.concatenate([[0.0], np.cumsum(steps / rate)])
    assume(np.all(np.diff(time) > 0))
    channels: dict[str, np.ndarray] = {"time": time}
    optional = draw(st.sets(st.sampled_from(["acc_lateral", *CONSTANT_CHANNELS])))
    extra = draw(st.lists(_names, max_size=2, unique=True))
    for name in ["acc_radial", "acc_tangential", *sorted(optional), *extra]:
        channels[name] = draw(hnp.arrays(np.float64, n, elements=_values))
    constants = draw(st.dictionaries(st.sampled_from(CONSTANT_CHANNELS), _finite, max_size=3))
    metadata: dict[str, object] = {k: v for k, v in constants.items() if k not in channels}
    if draw(st.booleans()):
        # a radius the front end can compute with (the reader checks it: (0, 10] m)
        metadata["tire"] = {"size": draw(st.text(max_size=10)),
                            "outer_radius": draw(st.floats(0.01, 10.0))}
    sensor_keys = st.text(max_size=6).filter(lambda k: k != "range")  # range: checked
    metadata["sensor"] = draw(st.dictionaries(sensor_keys, _json_leaf, max_size=3))
    history = draw(st.lists(st.text(max_size=20), max_size=3))
    return Recording(channels, rate, metadata, history)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(rec=recordings())
def test_parquet_csv_round_trip_is_exact(tmp_path: Path, rec: Recording) -> None:
    from_parquet = smarttire.read(smarttire.write(rec, tmp_path / "run.parquet"))
    assert _same_bits(from_parquet, rec)
    from_csv = smarttire.read(smarttire.write(from_parquet, tmp_path / "run.csv"))
    assert _same_bits(from_csv, rec)
    assert from_csv.channel_names == rec.channel_names
