"""`smarttire stream` through a real pipe, at the recording's own pace."""

import json
import subprocess
import sys
import threading
import time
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


def test_each_revolution_arrives_before_the_next_one_has_been_sent(slow_drive,
                                                                  small_model_file):
    rec = slow_drive
    frames = np.column_stack([rec.time, rec.acc_radial, rec.acc_tangential, rec.acc_lateral,
                              rec.value("pressure")])
    proc = subprocess.Popen(
        [str(SMARTTIRE), "stream", "-m", str(small_model_file)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        bufsize=1,
    )
    arrivals: list[tuple[float, dict]] = []

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            arrivals.append((time.monotonic(), json.loads(line)))

    reader = threading.Thread(target=read)
    reader.start()
    assert proc.stdin is not None
    # Let the command start (imports, model) before the clock runs.
    proc.stdin.write(_csv(frames[:50]))
    proc.stdin.flush()
    time.sleep(2.0)
    chunk = int(0.02 * rec.sample_rate)  # 20 ms of frames at a time
    sent_until: list[tuple[float, float]] = []  # (wall time, last sample time sent)
    start = time.monotonic()
    for i in range(50, len(frames), chunk):
        block = frames[i : i + chunk]
        due = start + (block[0, 0] - frames[50, 0])
        pause = due - time.monotonic()
        if pause > 0:
            time.sleep(pause)
        proc.stdin.write(_csv(block))
        proc.stdin.flush()
        sent_until.append((time.monotonic(), float(block[-1, 0])))
    proc.stdin.close()
    reader.join(timeout=30)
    proc.wait(timeout=30)
    assert proc.returncode == 0, proc.stderr.read() if proc.stderr else ""
    assert len(arrivals) >= 10
    wall = np.array([w for w, _ in sent_until])
    signal = np.array([s for _, s in sent_until])
    for arrived, row in arrivals[2:]:
        # Revolution k ends at centre + period/2; the next one at centre + 1.5·period.
        next_end = row["time"] + 1.5 * row["period"]
        if next_end > signal[-1]:
            continue  # the last revolutions come at the end of input
        sent_next = wall[np.searchsorted(signal, next_end)]
        # About 60-90 ms to spare at 40 km/h on an idle machine.
        assert arrived < sent_next, (row["revolution"], arrived - sent_next)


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
