"""`smarttire stream` through a real pipe.

That each revolution is out before the next one's samples are in is a
property in signal time, tested in ``test_streaming.py``; a wall-clock version
of it here failed under load on a busy machine, so it went.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from smarttire.simulate import simulate_drive

SMARTTIRE = Path(sys.executable).with_name("smarttire")


def _csv(rows: np.ndarray) -> str:
    return "".join(",".join(repr(float(x)) for x in row) + "\n" for row in rows)


@pytest.fixture(scope="module")
def slow_drive():
    # 40 km/h: a revolution lasts about 0.19 s.
    return simulate_drive("straight", seed=12, duration=3.0, speed=11.1)


def test_bad_lines_are_reported_and_the_stream_goes_on(slow_drive, small_model_file):
    rec = slow_drive
    frames = np.column_stack([rec.time, rec.acc_radial, rec.acc_tangential, rec.acc_lateral,
                              rec.value("pressure")])
    text = ("time,acc_radial,acc_tangential,acc_lateral,pressure\n" + _csv(frames[:10000])
            + "1.0,2.0\nnot,a,number,at,all\n" + _csv(frames[9000:9010])  # back in time
            + "nan,1,2,3,220\n" + _csv(frames[10000:]))
    proc = subprocess.run([str(SMARTTIRE), "stream", "-m", str(small_model_file)],
                          input=text, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0
    assert "line 10002: 2 values" in proc.stderr
    assert "not a frame of numbers" in proc.stderr
    assert "does not increase" in proc.stderr
    assert "non-finite time" in proc.stderr
    assert "Traceback" not in proc.stderr
    rows = [json.loads(line) for line in proc.stdout.splitlines()]
    assert len(rows) >= 12
    assert all(r["load"] is not None for r in rows)


def test_binary_frames_and_a_stream_that_ends_mid_frame(slow_drive, small_model_file):
    rec = slow_drive
    raw = np.column_stack([rec.acc_radial, rec.acc_tangential, rec.acc_lateral])
    data = raw.astype("<f4").tobytes() + b"\x01\x02\x03"
    proc = subprocess.run(
        [str(SMARTTIRE), "stream", "-m", str(small_model_file), "--binary",
         "--sample-rate", str(rec.sample_rate), "--pressure", "220"],
        input=data, capture_output=True, timeout=120,
    )
    assert proc.returncode == 0
    assert b"middle of a frame" in proc.stderr
    rows = [json.loads(line) for line in proc.stdout.splitlines()]
    assert len(rows) >= 12
    assert np.median([r["load"] for r in rows]) == pytest.approx(5000, rel=0.05)


def test_usage_errors_exit_2(small_model_file):
    proc = subprocess.run([str(SMARTTIRE), "stream", "-m", str(small_model_file), "--binary"],
                          input=b"", capture_output=True, timeout=60)
    assert proc.returncode == 2
    proc = subprocess.run([str(SMARTTIRE), "stream", "-m", str(small_model_file)],
                          input="0.0,1,2,3\n0.0001,1,2,3\n", capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2 and "--pressure" in proc.stderr


# -- the frame reader: head, rate, pressure, time grid (smarttire.streaming) ----------


def _frames(n: int, rate: float = 1e4, jitter: float = 0.0, seed: int = 0,
            values: int = 4) -> list[list[float]]:
    rng = np.random.default_rng(seed)
    t = (np.arange(n) + rng.uniform(-jitter, jitter, n)) / rate
    return [[float(x), 900.0, 0.0, 0.0, 220.0][:values + 1] for x in t]


def test_the_reader_infers_the_rate_and_passes_stamps_on_a_grid_unchanged():
    from smarttire.streaming import FrameReader

    frames = _frames(3000)
    reader = FrameReader(frames).start()
    assert reader.sample_rate == 10000.0 and reader.rate_inferred
    assert reader.n_values == 5
    assert reader.pop_messages()[0].startswith("sample_rate inferred: 10000 Hz")
    assert list(reader) == frames  # the same floats, in order
    assert reader.messages == []


def test_the_reader_tells_a_frame_without_pressure():
    from smarttire.streaming import FrameReader

    assert FrameReader(_frames(100, values=3), 1e4).start().n_values == 4


def test_a_declared_rate_off_the_stamps_is_a_warning_and_leaves_them():
    from smarttire.streaming import FrameReader

    frames = _frames(3000, rate=9900.0, jitter=0.3)
    reader = FrameReader(frames, 10000.0).start()
    (message,) = reader.pop_messages()
    assert message.startswith("time stamps run at ")
    assert "1.0 % from the declared 10000 Hz" in message
    assert reader.grid is None and list(reader) == frames


def test_a_declared_rate_within_jitter_is_no_warning():
    from smarttire.streaming import FrameReader

    reader = FrameReader(_frames(3000, jitter=0.4, seed=3), 10000.0).start()
    assert reader.pop_messages() == []


def test_fewer_than_two_frames_is_a_data_error():
    from smarttire import DataError
    from smarttire.streaming import FrameReader

    with pytest.raises(DataError, match="stdin: fewer than two frames"):
        FrameReader(_frames(1)).start()


def test_frames_timed_by_their_index_are_not_regularised():
    from smarttire.streaming import FrameReader

    frames = _frames(500, jitter=0.4)
    reader = FrameReader(frames, 1e4, stamped=False).start()
    assert reader.grid is None and list(reader) == frames


def test_the_grid_snaps_jitter_and_passes_one_bad_stamp_on_as_it_is():
    from smarttire.streaming import GRID_FRAMES, StampGrid

    frames = _frames(1000, jitter=0.4, seed=1)
    frames[500][0] = 700.5 / 1e4  # ahead, half a sample off the grid: passed as it is
    frames[700][0] = frames[699][0]  # one repeated stamp
    grid = StampGrid(1e4)
    out: list[list[float]] = []
    for frame in frames:
        out += grid.push(frame)
    out += grid.flush()
    assert len(out) == len(frames)
    assert [f[1:] for f in out] == [f[1:] for f in frames]
    t = np.array([f[0] for f in out])
    assert t[500] == frames[500][0]  # left as it is
    assert t[700] <= t[699]  # still no later than the one before: dropped downstream
    ok = np.r_[GRID_FRAMES:500, 501:700, 701:1000]
    assert np.abs(t[ok] * 1e4 - ok).max() < 0.1  # on the grid, to 0.1 sample
    assert grid.n_snapped > 800


@pytest.mark.parametrize("declared", [True, False])
def test_a_jittered_stream_gives_the_batch_revolutions(tmp_path, slow_drive, small_model,
                                                       small_model_file, declared):
    """Stamps jittered by ±0.4 sample: the stream puts them back on the grid, as the
    batch readers do, and gives the batch's revolutions (without it: none)."""
    from click.testing import CliRunner

    from smarttire import read, write
    from smarttire.cli import main
    from smarttire.pipeline import estimate

    rec = slow_drive
    rng = np.random.default_rng(1)
    t = rec.time + rng.uniform(-0.4, 0.4, rec.time.size) / rec.sample_rate
    write(rec.with_channels("jitter", time=t), tmp_path / "jittered.parquet")
    batch = estimate(read(tmp_path / "jittered.parquet"), small_model).table
    frames = np.column_stack([t, rec.acc_radial, rec.acc_tangential, rec.acc_lateral,
                              rec.value("pressure")])
    args = ["--sample-rate", str(rec.sample_rate)] if declared else []
    result = CliRunner().invoke(main, ["stream", "-m", str(small_model_file), *args],
                                input=_csv(frames))
    assert result.exit_code == 0, result.output
    assert "time stamps regularised" in result.stderr
    rows = [json.loads(line) for line in result.stdout.splitlines()]
    assert len(rows) == len(batch) >= 12
    assert [r["flags"] for r in rows] == list(batch["flags"])
    # Tolerances: a revolution's time to a tenth of a sample, load to 0.1 %, slip
    # angle to 0.01 deg, contact duration to 0.1 % (measured: 3e-6 s, 0.04 %,
    # 0.0006 deg). Speed, contact length and tread depth are left out: stdin
    # carries no tyre metadata, so they differ from the batch's on clean stamps too.
    assert np.allclose([r["time"] for r in rows], batch["time"], rtol=0, atol=1e-5)
    assert np.allclose([r["load"] for r in rows], batch["load"], rtol=1e-3)
    assert np.allclose([r["slip_angle"] for r in rows], batch["slip_angle"], rtol=0,
                       atol=0.01)
    assert np.allclose([r["contact_duration"] for r in rows], batch["contact_duration"],
                       rtol=1e-3)
