"""The streaming estimator gives the batch table, on any split of the input."""

import json

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.errors import DataError
from smarttire.pipeline import estimate
from smarttire.simulate import simulate_drive
from smarttire.streaming import StreamingEstimator

COMPARED = ("time", "period", "speed", "contact_length", "radial_deflection",
            "lateral_deflection", "lateral_slope", "load", "load_std",
            "load_contact_length", "slip_angle", "tread_depth")


@pytest.fixture(scope="module")
def drive():
    rec = simulate_drive("mixed", seed=21, duration=4.0)
    # A dropout: 30 ms of samples missing in the middle.
    keep = (rec.time < 2.0) | (rec.time > 2.03)
    return rec.take(np.flatnonzero(keep), "dropout")


@pytest.fixture(scope="module")
def batch(drive, small_model):
    return estimate(drive, small_model).table


def _stream(rec, model, sizes):
    se = StreamingEstimator(model, rec.sample_rate, rec.metadata)
    rows, i = [], 0
    channels = rec.channels
    for k in sizes:
        if i >= rec.n_samples:
            break
        rows += se.push({name: column[i : i + k] for name, column in channels.items()})
        i += k
    while i < rec.n_samples:  # the rest in one block
        rows += se.push({name: column[i:] for name, column in channels.items()})
        i = rec.n_samples
    rows += se.flush()
    return pd.DataFrame(rows), se


def _assert_same(stream, batch):
    assert len(stream) == len(batch)
    assert list(stream["revolution"]) == list(range(len(batch)))
    assert (stream["flags"].to_numpy() == batch["flags"].to_numpy()).all()
    for name in COMPARED:
        np.testing.assert_allclose(stream[name], batch[name], rtol=1e-9, atol=1e-12,
                                   err_msg=name)


@given(
    sizes=st.lists(st.integers(1, 6000), min_size=1, max_size=60),
)
@settings(max_examples=12, deadline=None)
def test_any_block_split_gives_the_batch_table(drive, batch, small_model, sizes):
    stream, _ = _stream(drive, small_model, sizes)
    _assert_same(stream, batch)


def test_one_frame_at_a_time_gives_the_batch_table(small_model):
    rec = simulate_drive("load-steps", seed=3, duration=1.2)
    batch = estimate(rec, small_model).table
    stream, _ = _stream(rec, small_model, [1] * rec.n_samples)
    assert len(batch) >= 5
    _assert_same(stream, batch)


def test_the_gap_is_flagged_as_in_batch(drive, batch, small_model):
    stream, _ = _stream(drive, small_model, [777] * 100)
    assert stream["flags"].str.contains("gap").any()
    _assert_same(stream, batch)


def test_memory_is_bounded_by_a_few_revolutions(small_model):
    rec = simulate_drive("straight", seed=4, duration=6.0)
    se = StreamingEstimator(small_model, rec.sample_rate, rec.metadata)
    most = 0
    for i in range(0, rec.n_samples, 500):
        se.push({k: v[i : i + 500] for k, v in rec.channels.items()})
        most = max(most, se.n_buffered)
    # About 1.5 revolutions plus two level blocks and one push: well under 1 s.
    assert most < 0.6 * rec.sample_rate


def test_state_round_trips_and_resumes(drive, batch, small_model):
    channels = drive.channels
    half = drive.n_samples // 2
    first = StreamingEstimator(small_model, drive.sample_rate, drive.metadata)
    rows = first.push({k: v[:half] for k, v in channels.items()})
    state = json.loads(json.dumps(first.get_state()))
    resumed = StreamingEstimator(small_model, drive.sample_rate, drive.metadata)
    resumed.set_state(state)
    rows += resumed.push({k: v[half:] for k, v in channels.items()})
    rows += resumed.flush()
    _assert_same(pd.DataFrame(rows), batch)


def test_a_revolution_comes_about_half_a_revolution_after_its_end(small_model):
    rec = simulate_drive("straight", seed=6, duration=2.0)
    se = StreamingEstimator(small_model, rec.sample_rate, rec.metadata)
    delays = []
    for i in range(rec.n_samples):
        for row in se.push({k: v[i : i + 1] for k, v in rec.channels.items()}):
            end = row["time"] + 0.5 * row["period"]  # the revolution's last sample
            delays.append((rec.time[i] - end) / row["period"])
    assert delays
    assert max(delays) < 0.7  # the next patch, seen whole, and a millisecond


def test_bad_frames_are_dropped_with_a_message_and_the_stream_goes_on(small_model):
    rec = simulate_drive("straight", seed=8, duration=1.5)
    se = StreamingEstimator(small_model, rec.sample_rate, rec.metadata)
    ch = rec.channels
    rows = se.push({k: v[:5000] for k, v in ch.items()})
    back = {k: v[4990:5000] for k, v in ch.items()}  # back in time
    rows += se.push(back)
    nan_time = {k: v[5000:5001].copy() for k, v in ch.items()}
    nan_time["time"][:] = np.nan
    rows += se.push(nan_time)
    nan_acc = {k: v[5001:5050].copy() for k, v in ch.items()}
    nan_acc["acc_radial"][:] = np.nan
    rows += se.push(nan_acc)
    rows += se.push({k: v[5050:] for k, v in ch.items()})
    rows += se.flush()
    messages = se.pop_messages()
    assert any("does not increase" in m for m in messages)
    assert any("non-finite time" in m for m in messages)
    table = pd.DataFrame(rows)
    assert len(table) >= 8
    flagged = table[table["flags"] != ""]
    assert flagged["flags"].str.contains("nan_radial|gap").any()
    assert table["load"].notna().all()


def test_blocks_with_other_channels_are_refused(small_model):
    rec = simulate_drive("straight", seed=8, duration=0.5)
    se = StreamingEstimator(small_model, rec.sample_rate, rec.metadata)
    se.push({k: v[:100] for k, v in rec.channels.items()})
    fewer = {k: v[100:200] for k, v in rec.channels.items() if k != "speed"}
    with pytest.raises(DataError, match="channels"):
        se.push(fewer)


def test_array_frames_in_the_documented_column_order(small_model):
    rec = simulate_drive("straight", seed=9, duration=1.5)
    frames = np.column_stack([rec.time, rec.acc_radial, rec.acc_tangential, rec.acc_lateral,
                              rec.value("pressure")])
    se = StreamingEstimator(small_model, rec.sample_rate, {"pressure": 220.0})
    rows = se.push(frames) + se.flush()
    assert len(rows) >= 8
    with pytest.raises(DataError, match="values"):
        se.push(frames[:, :2])


def test_spikes_and_dropouts_stream_as_in_batch(small_model):
    from smarttire.simulate import SensorParameters

    sensor = SensorParameters(spike_rate=20.0, spike_amplitude=100.0, dropout_rate=0.5)
    rec = simulate_drive("mixed", seed=23, duration=3.0, sensor=sensor)
    batch = estimate(rec, small_model).table
    assert batch["flags"].str.contains("spike").any()
    stream, _ = _stream(rec, small_model, [333] * 200)
    _assert_same(stream, batch)
