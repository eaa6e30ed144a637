"""Recording: validation, access, derived recordings, metadata, summary."""

from __future__ import annotations

import json

import numpy as np
import pytest

from smarttire import DataError, Recording
from smarttire.errors import MissingInputError
from smarttire.recording import (
    SAMPLE_RATE_INFERRED,
    check_metadata_header,
    metadata_from_text,
)


def _channels(n: int = 8, rate: float = 1000.0) -> dict[str, np.ndarray]:
    t = np.arange(n) / rate
    return {
        "time": t,
        "acc_radial": np.linspace(0.0, 900.0, n),
        "acc_tangential": np.sin(t),
        "acc_lateral": np.cos(t),
    }


def test_minimal_recording() -> None:
    rec = Recording(_channels(), 1000.0)
    assert rec.n_samples == len(rec) == 8
    assert rec.duration == pytest.approx(0.007)
    assert rec.channel_names == ["time", "acc_radial", "acc_tangential", "acc_lateral"]
    assert rec.unit("acc_radial") == "m/s^2"
    assert rec.unit("unknown") == "-"
    assert rec.acc_lateral is not None
    assert rec.history == []
    assert not rec.sample_rate_inferred


def test_contract_channels_come_first_in_contract_order() -> None:
    ch = _channels()
    rec = Recording({"extra": ch["time"], "load": ch["time"], **ch}, 1000.0)
    assert rec.channel_names == [
        "time", "acc_radial", "acc_tangential", "acc_lateral", "load", "extra"
    ]


def test_missing_column_names_expected_and_found() -> None:
    ch = _channels()
    ch["acc_radail"] = ch.pop("acc_radial")
    with pytest.raises(DataError) as info:
        Recording(ch, 1000.0)
    message = str(info.value)
    assert "missing column acc_radial" in message
    assert "found columns: time, acc_tangential, acc_lateral, acc_radail" in message
    assert "did you mean 'acc_radail'" in message


def test_missing_time() -> None:
    ch = _channels()
    del ch["time"]
    with pytest.raises(DataError, match="missing column time; found columns: acc_radial"):
        Recording(ch, 1000.0)


@pytest.mark.parametrize(
    ("time", "pattern"),
    [
        ([0.0, 0.001, 0.001, 0.003], r"repeats at sample 2"),
        ([0.0, 0.002, 0.001, 0.003], r"goes back at sample 2"),
        ([0.0, np.nan, 0.002, 0.003], r"'time' is not finite at sample 1"),
        ([0.0, 0.001, np.inf, 0.003], r"'time' is not finite at sample 2"),
    ],
)
def test_bad_time(time: list[float], pattern: str) -> None:
    ch = _channels(4)
    ch["time"] = np.array(time)
    with pytest.raises(DataError, match=pattern):
        Recording(ch, 1000.0)


def test_nan_in_acceleration_is_allowed_and_counted() -> None:
    ch = _channels()
    ch["acc_radial"][[1, 4]] = np.nan
    rec = Recording(ch, 1000.0)
    assert rec.nan_counts() == {"acc_radial": 2}
    assert rec.summary()["channels"]["acc_radial"]["n_nan"] == 2


def test_lengths_must_agree() -> None:
    ch = _channels()
    ch["acc_lateral"] = ch["acc_lateral"][:-1]
    with pytest.raises(DataError, match="'acc_lateral' has 7 samples, 'time' has 8"):
        Recording(ch, 1000.0)


def test_empty_and_non_numeric() -> None:
    empty = {name: np.zeros(0) for name in _channels()}
    with pytest.raises(DataError, match="no samples"):
        Recording(empty, 1000.0)
    ch: dict[str, object] = dict(_channels(2))
    ch["acc_radial"] = ["a", "b"]
    with pytest.raises(DataError, match="'acc_radial' is not numeric"):
        Recording(ch, 1000.0)


@pytest.mark.parametrize("rate", [0.0, -1.0, np.nan, np.inf, "fast"])
def test_bad_sample_rate(rate: object) -> None:
    with pytest.raises(DataError, match="sample_rate"):
        Recording(_channels(), rate)  # type: ignore[arg-type]


def test_constants_and_value() -> None:
    rec = Recording(_channels(), 1000.0, {"pressure": np.float32(220.0), "load": 4000})
    assert rec.metadata["pressure"] == 220.0
    assert isinstance(rec.metadata["load"], float)
    assert rec.has("pressure") and not rec.has("speed")
    np.testing.assert_array_equal(rec.value("load"), np.full(8, 4000.0))
    with pytest.raises(MissingInputError, match="'speed' is needed"):
        rec.value("speed")
    with pytest.raises(MissingInputError, match="no channel 'speed'"):
        rec["speed"]


@pytest.mark.parametrize(
    ("metadata", "pattern"),
    [
        ({"pressure": "high"}, "constant 'pressure' must be a number"),
        ({"pressure": True}, "constant 'pressure' must be a number"),
        ({"load": float("nan")}, "constant 'load' must be finite"),
        ({"units": {"acc_radial": "g"}}, "declared in 'g'"),
        ({"tire": "225/60R16"}, "'tire' must be an object"),
        ({"processing": ["x"]}, "'processing' is not metadata"),
        ({"sensor": {"when": object()}}, "cannot be stored as JSON"),
        ({"sensor": {"offset": float("nan")}}, "cannot be stored as JSON"),
    ],
)
def test_bad_metadata(metadata: dict[str, object], pattern: str) -> None:
    with pytest.raises(DataError, match=pattern):
        Recording(_channels(), 1000.0, metadata)


def test_metadata_is_normalised_through_json() -> None:
    meta = {"tire": {"size": "225/60R16", "radii": (0.31, 0.338)}, "sensor": {"n": np.int64(3)}}
    rec = Recording(_channels(), 1000.0, meta)
    assert rec.metadata == {"tire": {"size": "225/60R16", "radii": [0.31, 0.338]},
                            "sensor": {"n": 3}}
    meta["tire"]["size"] = "changed"  # type: ignore[index]
    assert rec.metadata["tire"]["size"] == "225/60R16"


def test_slice_take_history() -> None:
    rec = Recording(_channels(10), 1000.0, {"pressure": 220.0}, ["simulated"])
    part = rec.slice(0.002, 0.005)
    np.testing.assert_array_equal(part.time, rec.time[2:5])
    assert part.history == ["simulated", "slice(start=0.002, stop=0.005)"]
    assert part.metadata == rec.metadata
    assert rec.history == ["simulated"]
    assert rec.with_history("filtered").history == ["simulated", "filtered"]
    doubled = rec.with_channels("doubled radial", acc_radial=2 * rec.acc_radial)
    np.testing.assert_array_equal(doubled.acc_radial, 2 * rec.acc_radial)
    assert doubled.history[-1] == "doubled radial"


def test_dataframe_round_trip() -> None:
    rec = Recording(_channels(), 1000.0, {"pressure": 220.0})
    df = rec.to_dataframe()
    assert list(df.columns) == rec.channel_names
    assert df.attrs["smarttire"]["pressure"] == 220.0
    again = Recording.from_dataframe(df, 1000.0, {"pressure": 220.0})
    assert again.equals(rec)


def test_metadata_json_round_trip() -> None:
    rec = Recording(_channels(), 1234.5, {"pressure": 220.0, "tire": {"size": "x"}}, ["a"])
    meta = json.loads(json.dumps(rec.metadata_json()))
    assert meta["format"] == "smarttire-recording" and meta["version"] == 1
    again = Recording.from_metadata_json(rec.channels, meta)
    assert again.equals(rec)
    assert again.history == ["a"]


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "must be a JSON object"),
        ('{"format": "other", "version": 1, "sample_rate": 1}', "'format' is 'other'"),
        ('{"format": "smarttire-recording", "version": 9, "sample_rate": 1}', "'version' is 9"),
        ('{"format": "smarttire-recording", "version": 1}', "no 'sample_rate'"),
    ],
)
def test_metadata_from_text_errors(text: str, pattern: str) -> None:
    with pytest.raises(DataError, match=pattern):
        metadata_from_text(text)


def test_check_metadata_header_needs_a_mapping() -> None:
    with pytest.raises(DataError, match="JSON object"):
        check_metadata_header([])  # type: ignore[arg-type]


def test_gaps_and_summary() -> None:
    t = np.array([0.0, 0.001, 0.002, 0.010, 0.011, 0.031])
    ch = {"time": t, "acc_radial": np.array([1.0, 2.0, np.nan, 4.0, 5.0, 6.0]),
          "acc_tangential": np.zeros(6), "load": np.array([4000.0, 4100, 4200, 4300, 4400,
                                                           4500])}
    rec = Recording(ch, 1000.0, {"pressure": 210.0, "tire": {"size": "225/60R16"}},
                    [f"{SAMPLE_RATE_INFERRED}: 1000 Hz"])
    np.testing.assert_array_equal(rec.gaps(), [2, 4])
    s = rec.summary()
    assert s["n_samples"] == 6
    assert s["duration"] == pytest.approx(0.031)
    assert s["sample_rate_inferred"] is True
    assert s["n_gaps"] == 2
    assert s["longest_gap"] == pytest.approx(0.020)
    assert s["channels"]["acc_radial"] == {"unit": "m/s^2", "n_nan": 1, "min": 1.0, "max": 6.0}
    assert s["ranges"] == {
        "pressure": {"unit": "kPa", "source": "constant", "min": 210.0, "max": 210.0},
        "load": {"unit": "N", "source": "column", "min": 4000.0, "max": 4500.0},
    }
    assert s["metadata"]["tire"] == {"size": "225/60R16"}


def test_equals() -> None:
    rec = Recording(_channels(), 1000.0)
    other = rec.with_channels("x", acc_radial=rec.acc_radial + 1)
    assert rec.equals(rec.with_history("anything"))
    assert not rec.equals(other)
    assert not rec.equals(Recording(_channels(), 2000.0))


def test_a_version_of_true_is_not_version_1():
    from smarttire.recording import check_metadata_header

    with pytest.raises(DataError, match="version"):
        check_metadata_header({"format": "smarttire-recording", "version": True,
                               "sample_rate": 100.0})


@pytest.mark.parametrize("rate", [1e-300, 0.5, 2e6, 1e300])
def test_a_declared_sample_rate_outside_what_a_sensor_samples_is_refused(rate):
    from smarttire.recording import validated_sample_rate

    with pytest.raises(DataError, match="outside 1 Hz"):
        validated_sample_rate(rate)
    assert validated_sample_rate(10000) == 10000.0
