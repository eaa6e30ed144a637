"""TDMS: files written by npTDMS read by smarttire (waveform time, explicit time
channels, properties, groups), round trips, and bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from nptdms import ChannelObject, GroupObject, RootObject, TdmsFile, TdmsWriter

import smarttire
from smarttire import DataError, Recording

N = 3000
INC = 2e-4

MAP = {
    "channels": {
        "acc_radial": {"source": "AccZ", "invert": True},
        "acc_tangential": "AccX",
        "pressure": "P",
    },
    "constants": {"tread_depth": 6.0},
}


def _waveform(path: Path, props: bool = True, slow: bool = True) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(2)
    data = {"AccZ": rng.normal(10, 1, N), "AccX": rng.normal(0, 1, N)}
    wf = {"wf_increment": INC, "wf_start_offset": 1.5, "unit_string": "g"} if props else {}
    with TdmsWriter(path) as writer:
        objects = [RootObject(properties={"operator": "rig team"}),
                   GroupObject("Sensor", properties={"position": "FL"})]
        objects += [ChannelObject("Sensor", k, v[: N // 2], properties=wf) for k, v in
                    data.items()]
        writer.write_segment(objects)
        writer.write_segment([ChannelObject("Sensor", k, v[N // 2 :]) for k, v in data.items()])
        if slow:
            p = np.linspace(30.0, 31.0, 7)
            writer.write_segment([ChannelObject("TPMS", "P", p, properties={
                "wf_increment": 0.1, "wf_start_offset": 1.5, "unit_string": "psi"})])
    return data


def test_waveform_channels_properties_and_resampling(tmp_path: Path) -> None:
    data = _waveform(tmp_path / "run.tdms")
    rec = smarttire.read(tmp_path / "run.tdms", channels=MAP)
    np.testing.assert_allclose(rec.time, 1.5 + INC * np.arange(N), rtol=1e-15)
    assert rec.sample_rate == 5000.0
    assert not rec.sample_rate_inferred
    np.testing.assert_allclose(rec.acc_radial, -data["AccZ"] * 9.80665, rtol=1e-15)
    np.testing.assert_allclose(rec.acc_tangential, data["AccX"] * 9.80665, rtol=1e-15)
    # P: 30 → 31 psi over 0.6 s, linear, so its interpolation is exact.
    expected = (30.0 + (rec.time - 1.5) / 0.6) * 6.894757293168361
    np.testing.assert_allclose(rec["pressure"], expected, rtol=1e-12)
    assert rec.constant("tread_depth") == 6.0
    assert rec.metadata["tdms"]["file"] == {"operator": "rig team"}
    assert rec.metadata["tdms"]["groups"]["Sensor"] == {"position": "FL"}
    assert rec.metadata["tdms"]["channels"]["AccZ"]["unit_string"] == "g"
    assert any("resampled P from its own time base (group 'TPMS', 7 samples at 10 Hz)" in h
               for h in rec.history)


def test_explicit_time_channel(tmp_path: Path) -> None:
    t = np.cumsum(np.full(100, 0.001))
    with TdmsWriter(tmp_path / "run.tdms") as writer:
        writer.write_segment([
            ChannelObject("g", "time", t, properties={"unit_string": "s"}),
            ChannelObject("g", "acc_radial", t * 2, properties={"unit_string": "m/s^2"}),
            ChannelObject("g", "acc_tangential", t * 3),
        ])
    rec = smarttire.read(tmp_path / "run.tdms")
    np.testing.assert_array_equal(rec.time, t)
    np.testing.assert_array_equal(rec.acc_tangential, t * 3)
    assert rec.sample_rate_inferred
    assert "no unit in the file for acc_tangential: taken as the contract's" in rec.history


def test_no_waveform_properties_and_no_time_channel(tmp_path: Path) -> None:
    _waveform(tmp_path / "run.tdms", props=False, slow=False)
    cmap = {"channels": {"acc_radial": "AccZ", "acc_tangential": "AccX"}}
    with pytest.raises(DataError, match=r"run\.tdms: TDMS channel 'AccZ' \(group 'Sensor'\) has "
                       r"no waveform properties \(wf_increment\) and the file has no 'time' "
                       r"channel; name the time channel in a channel map"):
        smarttire.read(tmp_path / "run.tdms", channels=cmap)


def test_channel_in_two_groups(tmp_path: Path) -> None:
    with TdmsWriter(tmp_path / "run.tdms") as writer:
        writer.write_segment([ChannelObject("A", "AccZ", np.ones(5)),
                              ChannelObject("B", "AccZ", np.ones(5))])
    cmap = {"channels": {"acc_radial": "AccZ", "acc_tangential": "A/AccZ"}}
    with pytest.raises(DataError, match="channel 'AccZ' occurs in the groups 'A', 'B'"):
        smarttire.read(tmp_path / "run.tdms", channels=cmap)


def _ours() -> Recording:
    t = np.arange(2000) / 1000.0
    return Recording({"time": t, "acc_radial": np.sin(t), "acc_tangential": np.cos(t),
                      "speed": np.full(t.size, 20.0), "x_extra": t},
                     1000.0, {"pressure": 230.0, "units": {"x_extra": "V"}}, ["made up"])


def test_round_trip(tmp_path: Path) -> None:
    rec = _ours()
    path = smarttire.write(rec, tmp_path / "run.tdms")
    back = smarttire.read(path)
    assert back.equals(rec) and back.history == rec.history
    with TdmsFile.read(path) as f:  # npTDMS reads what we wrote
        channel = f["smarttire"]["acc_radial"]
        np.testing.assert_array_equal(channel[:], rec.acc_radial)
        assert channel.properties["unit_string"] == "m/s^2"
        np.testing.assert_allclose(channel.time_track(), rec.time, atol=1e-12)


def test_wrong_content(tmp_path: Path) -> None:
    (tmp_path / "run.tdms").write_bytes(b"PAR1" + bytes(100))
    with pytest.raises(DataError, match=r"run\.tdms: not a readable TDMS file"):
        smarttire.read(tmp_path / "run.tdms")


def test_truncated(tmp_path: Path) -> None:
    path = smarttire.write(_ours(), tmp_path / "run.tdms")
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * 0.7)])
    with pytest.raises(DataError, match=r"run\.tdms: the file is truncated"):
        smarttire.read(path)
