"""Reliability: never destroy what the user has, and no crash on one bad value.

Each test here failed before the fix it guards.
"""

from __future__ import annotations

import json
import os
import tracemalloc
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner, Result

from smarttire import Recording
from smarttire.cli import main
from smarttire.io import write
from smarttire.revolutions import level_horizon, segment_revolutions

# -- one time jump sizes no array ------------------------------------------------------


@pytest.mark.parametrize("jump", [1e5, 1e9])
def test_a_time_jump_sizes_no_array_by_its_length(jump: float) -> None:
    rate = 10000.0
    t = np.arange(4000) / rate
    t[2000:] += jump
    radial = np.full(t.size, 2000.0)
    tangential = np.zeros(t.size)
    segment_revolutions(t[:2000], radial[:2000], tangential[:2000], rate)  # warm caches
    tracemalloc.start()
    try:
        horizon = level_horizon(t, rate)
        revs = segment_revolutions(t, radial, tangential, rate)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert horizon <= t[-1]
    assert revs.n_revolutions == 0
    # 4000 samples are 32 kB a channel; the jump's 1e6 (or 1e10) level blocks are not.
    assert peak < 1_000_000


# -- report: a file name is no mathtext ---------------------------------------------


NASTY_NAME = "m$\\frac$.parquet"


def test_figure_titles_from_names_escape_the_dollar() -> None:
    from smarttire.report import figure_estimates, figure_png, figure_revolution, figure_rls
    from smarttire.simulate import simulate_drive

    rec = simulate_drive("straight", seed=5, duration=0.5)
    table = pd.DataFrame({"revolution": [0, 1, 2], "load": [4000.0, 4100.0, 4050.0],
                          "flags": ["", "", ""]})
    for fig in (figure_revolution(rec, title=NASTY_NAME), figure_rls(table, title=NASTY_NAME),
                figure_estimates(table, title=NASTY_NAME)):
        assert figure_png(fig)[:4] == b"\x89PNG"
        assert NASTY_NAME in fig.get_suptitle().replace("\\$", "$")


def test_report_on_a_file_named_like_mathtext(tmp_path: Path, small_model_file: Path) -> None:
    from smarttire.simulate import simulate_drive

    path = write(simulate_drive("straight", seed=5, duration=1.0), tmp_path / NASTY_NAME)
    result = CliRunner().invoke(main, ["report", str(path), "-m", str(small_model_file),
                                       "-o", str(tmp_path / "r.html")])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "r.html").stat().st_size > 0


# -- the stream: time stamps that jump, repeat or go back ----------------------------


STREAM_COMPARED = ("time", "period", "speed", "contact_length", "radial_deflection", "load",
                   "slip_angle")


def _jumped(seconds: float, at: float = 1.5, duration: float = 3.0):
    from smarttire.simulate import simulate_drive

    rec = simulate_drive("straight", seed=31, duration=duration)
    t = rec.time.copy()
    t[t >= at] += seconds
    return Recording({**rec.channels, "time": t}, rec.sample_rate, rec.metadata)


def _streamed(rec, model, block: int | None):
    from smarttire.streaming import StreamingEstimator

    se = StreamingEstimator(model, rec.sample_rate, rec.metadata)
    rows: list = []
    names = tuple(rec.channels)
    if block is None:
        frames = np.column_stack(list(rec.channels.values())).tolist()
        for values in frames:
            rows += se.push_frame(values, names)
    else:
        for i in range(0, rec.n_samples, block):
            rows += se.push({k: v[i : i + block] for k, v in rec.channels.items()})
    rows += se.flush()
    return pd.DataFrame(rows), se.pop_messages()


def _same_table(stream: pd.DataFrame, batch: pd.DataFrame) -> None:
    assert len(stream) == len(batch)
    assert list(stream["flags"]) == list(batch["flags"])
    for name in STREAM_COMPARED:
        np.testing.assert_allclose(stream[name], batch[name], rtol=1e-9, atol=1e-12,
                                   err_msg=name)


@pytest.mark.parametrize("block", [None, 1, 997, 100_000])
def test_a_forward_jump_restarts_the_segmentation_as_batch_does(small_model, block) -> None:
    from smarttire.pipeline import estimate

    rec = _jumped(1000.0)
    batch = estimate(rec, small_model).table
    stream, messages = _streamed(rec, small_model, block)
    _same_table(stream, batch)
    assert (stream["time"] > 1000).sum() >= 5  # it recovered after the gap
    assert sum("gap: time jumps forward by 1000 s" in m for m in messages) == 1


@pytest.mark.parametrize("block", [None, 997])
def test_one_time_stamp_far_ahead_is_dropped_and_the_stream_goes_on(small_model, block):
    from smarttire.pipeline import estimate
    from smarttire.simulate import simulate_drive

    rec = simulate_drive("straight", seed=31, duration=3.0)
    i = rec.n_samples // 2
    t = rec.time.copy()
    t[i] += 1e9
    bad = {**rec.channels, "time": t}
    without = rec.take(np.flatnonzero(np.arange(rec.n_samples) != i), "dropped")
    batch = estimate(without, small_model).table
    frames = SimpleNamespace(channels=bad, sample_rate=rec.sample_rate,
                             metadata=rec.metadata, n_samples=rec.n_samples)
    stream, messages = _streamed(frames, small_model, block)
    _same_table(stream, batch)
    assert any("jumps ahead and back" in m for m in messages)
    assert not any("does not increase" in m for m in messages)


# -- an output is never an input; foreign sidecars are refused --------------------------


def _invoke(*args: object) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args])


def _one_error(result: Result, path: Path, *fragments: str) -> None:
    assert result.exit_code == 1, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"smarttire: error: {path}: "), lines[0]
    for fragment in fragments:
        assert fragment in lines[0]
    assert "Traceback" not in result.output


@pytest.fixture
def drive_files(tmp_path: Path) -> Path:
    from smarttire.simulate import simulate_drive

    rec = simulate_drive("straight", seed=7, duration=1.0)
    write(rec, tmp_path / "a.parquet")
    write(rec, tmp_path / "c.csv")
    (tmp_path / "broken.json").write_text("{not a model")
    return tmp_path


def test_estimate_refuses_to_write_over_its_recording_before_any_work(drive_files: Path):
    a = drive_files / "a.parquet"
    before = a.read_bytes()
    # The model is broken: an error about it would mean work began before the check.
    for output in (a, drive_files / "sub" / ".." / "a.parquet"):
        _one_error(_invoke("estimate", a, "-m", drive_files / "broken.json", "-o", output),
                   output, "is the recording", "input")
    (drive_files / "link.parquet").symlink_to(a)
    _one_error(_invoke("estimate", a, "-m", drive_files / "broken.json", "-o",
                       drive_files / "link.parquet", "--force"),
               drive_files / "link.parquet", "is the recording")
    assert a.read_bytes() == before


def test_estimate_refuses_the_model_and_a_csv_input(drive_files: Path, small_model_file):
    model = drive_files / "m.csv"
    model.write_bytes(small_model_file.read_bytes())
    _one_error(_invoke("estimate", drive_files / "a.parquet", "-m", model, "-o", model),
               model, "is the model file")
    assert model.read_bytes() == small_model_file.read_bytes()
    c = drive_files / "c.csv"
    before = c.read_bytes()
    _one_error(_invoke("estimate", c, "-m", small_model_file, "-o", c), c, "is the recording")
    assert c.read_bytes() == before


def test_convert_refuses_its_own_input(drive_files: Path) -> None:
    a = drive_files / "a.parquet"
    before = a.read_bytes()
    _one_error(_invoke("convert", a, a), a, "is the recording")
    _one_error(_invoke("convert", a, a, "--force"), a, "is the recording")
    assert a.read_bytes() == before


def test_calibrate_refuses_a_campaign_recording_its_sidecar_and_the_channel_map(
    drive_files: Path,
) -> None:
    for output, what in ((drive_files / "c.json", "is the sidecar of recording c.csv"),
                         (drive_files / "a.parquet", "is the recording")):
        before = output.read_bytes()
        _one_error(_invoke("calibrate", drive_files, "-o", output, "--force"), output, what)
        assert output.read_bytes() == before
    channel_map = drive_files / "map.toml"
    channel_map.write_text('[channels]\nacc_radial = "acc_radial"\n')
    _one_error(_invoke("calibrate", drive_files / "a.parquet", "--channels", channel_map,
                       "-o", channel_map), channel_map, "is the channel map")


def test_a_model_file_beside_a_csv_is_not_replaced_by_its_sidecar(drive_files: Path,
                                                                   small_model_file: Path):
    model = drive_files / "m.json"
    model.write_bytes(small_model_file.read_bytes())
    for args in (["convert", drive_files / "a.parquet", drive_files / "m.csv"],
                 ["simulate", "drive", drive_files / "m.csv", "--duration", "0.3"]):
        _one_error(_invoke(*args), model, "smarttire model file", "--force")
        assert model.read_bytes() == small_model_file.read_bytes()
        assert not (drive_files / "m.csv").exists()
    result = _invoke("convert", drive_files / "a.parquet", drive_files / "m.csv", "--force")
    assert result.exit_code == 0, result.output
    assert json.loads(model.read_text())["format"] == "smarttire-recording"


def test_estimate_refuses_to_replace_a_csv_recording_by_a_table(drive_files: Path,
                                                                 small_model_file: Path):
    from smarttire.simulate import simulate_drive

    other = write(simulate_drive("straight", seed=8, duration=0.5), drive_files / "o.csv")
    before = other.read_bytes()
    _one_error(_invoke("estimate", drive_files / "a.parquet", "-m", small_model_file,
                       "-o", other), other, "is a CSV recording", "--force")
    assert other.read_bytes() == before
    result = _invoke("estimate", drive_files / "a.parquet", "-m", small_model_file,
                     "-o", other, "--force")
    assert result.exit_code == 0, result.output


def test_calibrate_beside_a_csv_recording_needs_force(drive_files: Path,
                                                       small_campaign: Path) -> None:
    sidecar = drive_files / "c.json"  # of c.csv, which is not an input here
    before = sidecar.read_bytes()
    _one_error(_invoke("calibrate", small_campaign, "-o", sidecar), sidecar,
               "sidecar", "c.csv", "--force")
    assert sidecar.read_bytes() == before
    result = _invoke("calibrate", small_campaign, "-o", sidecar, "--force")
    assert result.exit_code == 0, result.output
    assert json.loads(sidecar.read_text())["format"] == "smarttire-model"


# -- interrupts, bad options, numpy in messages -----------------------------------------


def test_an_interrupt_exits_130(drive_files: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr("smarttire.io.read", interrupted)
    result = _invoke("info", drive_files / "a.parquet")
    assert result.exit_code == 130
    assert "Traceback" not in result.output


@pytest.mark.parametrize("address", ["garbage", "tcp://", "host:port", "tcp://h:99999",
                                     "ftp://h:1", "missing/scheduler.json", "sched.json"])
def test_a_bad_scheduler_is_a_clear_usage_error(drive_files: Path, small_model_file: Path,
                                                address: str, tmp_path: Path) -> None:
    (tmp_path / "sched.json").write_text("{not json")
    value = str(tmp_path / address) if address == "sched.json" else address
    result = _invoke("batch", drive_files / "a.parquet", "-m", small_model_file,
                     "-o", tmp_path / "out", "--scheduler", value)
    assert result.exit_code == 2, result.output
    assert "--scheduler" in result.stderr
    assert "Traceback" not in result.output
    assert not (tmp_path / "out").exists()


def test_scheduler_addresses() -> None:
    from smarttire.batch import parse_scheduler

    assert parse_scheduler("10.0.0.5:8786") == ("address", "tcp://10.0.0.5:8786")
    assert parse_scheduler("tcp://[::1]:8786") == ("address", "tcp://[::1]:8786")
    assert parse_scheduler("inproc://10.0.0.5/123/1") == ("address", "inproc://10.0.0.5/123/1")


def test_messages_show_no_numpy_reprs(tmp_path: Path) -> None:
    path = tmp_path / "back.csv"
    path.write_text("time,acc_radial,acc_tangential\n0.0,1,2\n0.5,1,2\n0.25,1,2\n")
    result = _invoke("info", path)
    assert result.exit_code == 1
    assert "np." not in result.stderr and "0.5 -> 0.25" in result.stderr


# -- `smarttire stream`: bad time stamps, warnings, headers ---------------------------


@pytest.fixture(scope="module")
def stream_frames() -> np.ndarray:
    from smarttire.simulate import simulate_drive

    rec = simulate_drive("straight", seed=12, duration=1.5, speed=11.1)
    return np.column_stack([rec.time, rec.acc_radial, rec.acc_tangential, rec.acc_lateral,
                            rec.value("pressure")])


def _lines(frames: np.ndarray) -> str:
    return "".join(",".join(repr(float(x)) for x in row) + "\n" for row in frames)


def _stream(text: str, model: Path, *args: str) -> tuple[Result, list[dict]]:
    result = CliRunner().invoke(main, ["stream", "-m", str(model), *args], input=text)
    rows = [json.loads(line) for line in result.stdout.splitlines()]
    return result, rows


def _warnings(result: Result) -> list[str]:
    return [line for line in result.stderr.splitlines() if "warning" in line]


@pytest.mark.parametrize("case", ["repeated", "back", "nan", "jump"])
def test_bad_first_time_stamps_neither_crash_nor_stall(stream_frames: np.ndarray,
                                                       small_model_file: Path, case: str):
    frames = stream_frames.copy()
    if case == "repeated":
        frames[1:20, 0] = frames[0, 0]  # most of the first 32 frames at one time
    elif case == "back":
        frames[5:25, 0] -= 1.0
    elif case == "nan":
        frames[:20, 0] = np.nan
    else:
        frames[3:, 0] += 1000.0
    result, rows = _stream(_lines(frames), small_model_file)
    assert result.exit_code == 0, result.output
    assert "Traceback" not in result.output
    assert len(rows) >= 6
    assert all(r["load"] is not None for r in rows)
    assert all(r["period"] == pytest.approx(rows[0]["period"], rel=0.1) for r in rows)


def test_a_jump_mid_stream_is_a_gap_and_the_stream_recovers(stream_frames: np.ndarray,
                                                            small_model_file: Path):
    frames = stream_frames.copy()
    frames[len(frames) // 2 :, 0] += 1000.0
    result, rows = _stream(_lines(frames), small_model_file)
    assert result.exit_code == 0, result.output
    assert sum("gap: time jumps forward by 1000 s" in w for w in _warnings(result)) == 1
    times = np.array([r["time"] for r in rows])
    assert (times < 1000).sum() >= 2 and (times > 1000).sum() >= 2


def test_no_rate_from_the_time_stamps_is_a_clear_error(small_model_file: Path) -> None:
    text = "".join(f"0.0,{900 + i},0,0,220\n" for i in range(100))
    result, _ = _stream(text, small_model_file)
    assert result.exit_code == 1
    assert result.stderr.splitlines()[-1].startswith(
        "smarttire: error: stdin: cannot infer the sample rate")
    assert "--sample-rate" in result.stderr and "Traceback" not in result.output


def test_repeated_warnings_are_capped(stream_frames: np.ndarray, small_model_file: Path):
    frames = stream_frames
    parts = [_lines(frames[:3000])]
    for k in range(25):  # 25 frames back in time, one at a time
        parts.append(_lines(frames[3000 + 10 * k - 5 : 3000 + 10 * k - 4]))
        parts.append(_lines(frames[3000 + 10 * k : 3000 + 10 * (k + 1)]))
    parts.append("x,y\n" * 3)  # another kind: 3 of them, all shown
    parts.append(_lines(frames[3250:]))
    result, rows = _stream("".join(parts), small_model_file)
    assert result.exit_code == 0, result.output
    warnings = _warnings(result)
    assert sum("does not increase" in w for w in warnings) == 10
    # malformed frames: the first said as it comes, then the count at the end
    assert sum("not a frame of numbers" in w for w in warnings) == 2
    assert "3 malformed frame(s) skipped (first at line" in warnings[-2]
    assert warnings[-1].endswith("15 more warning(s) not shown (only the first 10 of each "
                                 "kind are)")
    assert "sample_rate inferred: 10000 Hz from the time steps of the first" in warnings[0]
    assert len(warnings) == 14
    assert len(rows) >= 6


def test_a_csv_written_by_convert_pipes_into_stream(tmp_path: Path, small_model_file: Path):
    from smarttire.simulate import simulate_drive

    rec = simulate_drive("straight", seed=12, duration=1.5, speed=11.1)
    write(rec, tmp_path / "a.parquet")
    result = _invoke("convert", tmp_path / "a.parquet", tmp_path / "a.csv")
    assert result.exit_code == 0, result.output
    text = (tmp_path / "a.csv").read_text()
    assert not text.startswith("time,acc_radial,acc_tangential,acc_lateral,pressure\n")
    piped, rows = _stream(text, small_model_file)
    assert piped.exit_code == 0, piped.output
    # the one note: the rate is inferred (stdin has no metadata)
    assert [w.split(": ")[3] for w in _warnings(piped)] == ["sample_rate inferred"]
    assert len(rows) >= 6
    plain = np.column_stack([rec.time, rec.acc_radial, rec.acc_tangential, rec.acc_lateral,
                             rec.value("pressure")])
    # every input channel the CSV has is read, as `smarttire estimate` reads it
    inputs = np.column_stack([plain, rec.value("speed"), rec.value("temperature")])
    _, expected = _stream("time,acc_radial,acc_tangential,acc_lateral,pressure,speed,"
                          "temperature\n" + _lines(inputs), small_model_file)
    assert [r["load"] for r in rows] == [r["load"] for r in expected]
    # Columns in any order; a header without acc_lateral asks for --no-lateral.
    shuffled = "acc_tangential,pressure,time,acc_radial\n" + "".join(
        f"{r[2]!r},{r[4]!r},{r[0]!r},{r[1]!r}\n" for r in plain.tolist())
    result, rows = _stream(shuffled, small_model_file)
    assert result.exit_code == 1 and "--no-lateral" in result.stderr
    result, rows = _stream(shuffled, small_model_file, "--no-lateral")
    assert result.exit_code == 0, result.output
    assert len(rows) >= 6


# -- batch: one recording's failure is its row; its own outputs are no inputs ----------


@pytest.fixture
def fleet(tmp_path: Path) -> Path:
    from smarttire.simulate import simulate_drive

    folder = tmp_path / "fleet"
    for k, name in enumerate(("a.parquet", "b.parquet", "c.csv")):
        write(simulate_drive("straight", seed=60 + k, duration=1.0), folder / name)
    return folder


def _batch(*args: object) -> Result:
    return _invoke("batch", *args, "--workers", "1")


def test_batch_survives_any_exception_of_one_recording(fleet: Path, small_model_file: Path,
                                                       monkeypatch: pytest.MonkeyPatch):
    import smarttire.pipeline as chunked

    real = chunked.estimate_chunked_result

    def flaky(path, *args, **kwargs):
        if Path(path).name == "a.parquet":
            raise MemoryError("Unable to allocate 74.5 GiB for an array")
        if Path(path).name == "c.csv":
            raise RuntimeError(f"a bug at {np.float64(0.5)}")
        return real(path, *args, **kwargs)

    monkeypatch.setattr(chunked, "estimate_chunked_result", flaky)
    out = fleet.parent / "out"
    result = _batch(fleet, "-m", small_model_file, "-o", out)
    assert result.exit_code == 1
    index = pd.read_csv(out / "batch.csv", keep_default_na=False)
    assert list(index["status"]) == ["error", "ok", "error"]
    assert index["error"][0] == "MemoryError: Unable to allocate 74.5 GiB for an array"
    assert index["error"][2] == "RuntimeError: a bug at 0.5"
    assert (out / "tables" / "b.parquet.parquet").exists()
    combined = pd.read_parquet(out / "revolutions.parquet")
    assert set(combined["file"]) == {str(fleet / "b.parquet")}
    assert "Traceback" not in result.output


def test_batch_on_a_recording_with_a_time_jump_of_1e9_s(tmp_path: Path,
                                                         small_model_file: Path) -> None:
    write(_jumped(1e9, at=1.0, duration=2.0), tmp_path / "in" / "jump.parquet")
    result = _batch(tmp_path / "in", "-m", small_model_file, "-o", tmp_path / "out")
    assert result.exit_code == 0, result.output
    index = pd.read_csv(tmp_path / "out" / "batch.csv")
    assert list(index["status"]) == ["ok"] and index["n_revolutions"][0] >= 6


def test_batch_ignores_its_own_outputs_and_duplicates(fleet: Path, small_model_file: Path):
    first = _batch(fleet, "-m", small_model_file, "-o", fleet)
    assert first.exit_code == 0, first.output
    again = _batch(fleet, fleet / "a.parquet", fleet / "tables" / ".." / "b.parquet",
                   fleet / "tables", "-m", small_model_file, "-o", fleet)
    assert again.exit_code == 0, again.output
    index = pd.read_csv(fleet / "batch.csv")
    assert list(index["file"]) == [str(fleet / n) for n in ("a.parquet", "b.parquet", "c.csv")]
    assert "3 of 3 recordings" in again.stdout
    assert "2 input(s) given more than once, processed once" in again.stderr
    assert "of the batch's own output ignored" in again.stderr
    assert sorted(p.name for p in (fleet / "tables").iterdir()) == [
        "a.parquet.parquet", "b.parquet.parquet", "c.csv.parquet"]


def test_batch_refuses_to_replace_a_recording_named_like_its_index(fleet: Path,
                                                                    small_model_file: Path):
    from smarttire.simulate import simulate_drive

    index = write(simulate_drive("straight", seed=9, duration=0.5), fleet / "batch.csv")
    before = index.read_bytes()
    _one_error(_batch(fleet, "-m", small_model_file, "-o", fleet), index, "choose another")
    assert index.read_bytes() == before


def test_a_task_that_fails_in_the_pool_is_its_row() -> None:
    from concurrent.futures import Future

    from smarttire.batch import _result

    future: Future = Future()
    future.set_exception(RuntimeError("worker died"))
    row = _result(future, "x.parquet")
    assert row["status"] == "error" and row["error"] == "RuntimeError: worker died"


def test_a_held_frame_survives_a_state_round_trip(small_model) -> None:
    from smarttire.pipeline import estimate
    from smarttire.streaming import StreamingEstimator

    rec = _jumped(1000.0)
    i = int(np.searchsorted(rec.time, 1000.0)) + 1  # the block ends on the first frame after
    first = StreamingEstimator(small_model, rec.sample_rate, rec.metadata)
    rows = first.push({k: v[:i] for k, v in rec.channels.items()})
    state = json.loads(json.dumps(first.get_state()))
    assert state["held"] is not None
    resumed = StreamingEstimator(small_model, rec.sample_rate, rec.metadata).set_state(state)
    rows += resumed.push({k: v[i:] for k, v in rec.channels.items()}) + resumed.flush()
    _same_table(pd.DataFrame(rows), estimate(rec, small_model).table)


def test_a_real_sigint_exits_130(stream_frames: np.ndarray, small_model_file: Path) -> None:
    import signal
    import subprocess
    import sys

    smarttire = Path(sys.executable).with_name("smarttire")
    def default_sigint() -> None:
        # A test run started in the background by a non-interactive shell (as a
        # CI script may be) inherits SIGINT ignored, and Python then installs no
        # handler for it: the child must start with the default disposition.
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    proc = subprocess.Popen([str(smarttire), "stream", "-m", str(small_model_file)],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, bufsize=1,
                            preexec_fn=default_sigint)
    try:
        assert proc.stdin is not None and proc.stdout is not None
        proc.stdin.write(_lines(stream_frames[:6000]))
        proc.stdin.flush()
        assert proc.stdout.readline().startswith('{"revolution":0')  # it is running
        proc.send_signal(signal.SIGINT)
        # Wait with stdin still open: closing it (as communicate does) could end
        # the stream at end of input, status 0, before the signal is handled.
        proc.wait(timeout=60)
        assert proc.stderr is not None
        err = proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "smarttire: interrupted" in err


def test_batch_on_a_dask_cluster_given_by_its_scheduler_file(fleet: Path, small_model_file,
                                                             tmp_path: Path) -> None:
    import dask.distributed as distributed

    from smarttire.batch import run_batch

    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster:
        scheduler = tmp_path / "scheduler.json"
        scheduler.write_text(json.dumps({"address": cluster.scheduler_address}))
        result = run_batch([fleet], small_model_file, tmp_path / "out",
                           scheduler=str(scheduler))
    assert list(result.index["status"]) == ["ok", "ok", "ok"]


# -- an all-NaN input needed for a quantity: one warning and a flag -----------------------


def _without_pressure(seed: int = 5, nan_from: float = 0.0) -> Recording:
    from smarttire.simulate import simulate_drive

    rec = simulate_drive("straight", seed=seed, duration=2.0)
    pressure = rec.channels["pressure"].copy()
    pressure[rec.time >= nan_from] = np.nan
    meta = {k: v for k, v in rec.metadata.items() if k != "pressure"}
    return Recording({**rec.channels, "pressure": pressure}, rec.sample_rate, meta)


def test_an_all_nan_pressure_is_one_warning_and_a_flag_on_every_revolution(
        small_model, tmp_path: Path, small_model_file: Path) -> None:
    from smarttire.pipeline import estimate

    rec = _without_pressure()
    out = estimate(rec, small_model)
    assert len(out.table) >= 10
    assert all("no_pressure" in f.split(",") for f in out.table["flags"])
    assert out.table["load"].isna().all()
    assert sum("no_pressure" in w for w in out.warnings) == 1
    path = write(rec, tmp_path / "nan_pressure.parquet")
    result = _invoke("estimate", path, "-m", small_model_file, "-o", tmp_path / "t.csv")
    assert result.exit_code == 0, result.output
    lines = [w for w in result.stderr.splitlines() if "no_pressure" in w]
    assert len(lines) == 1 and "need a 'pressure' column or metadata constant" in lines[0]


def test_only_the_revolutions_without_pressure_are_flagged(small_model) -> None:
    from smarttire.pipeline import estimate

    out = estimate(_without_pressure(nan_from=1.0), small_model).table
    flagged = np.array(["no_pressure" in f.split(",") for f in out["flags"]])
    assert flagged.any() and not flagged.all()
    assert np.all(out["time"][flagged] > 0.9)
    assert out["load"][~flagged].notna().sum() >= 3


def test_a_stream_without_pressure_warns_once_and_flags_every_row(
        stream_frames: np.ndarray, small_model_file: Path) -> None:
    frames = stream_frames.copy()
    frames[:, 4] = np.nan
    result, rows = _stream(_lines(frames), small_model_file)
    assert result.exit_code == 0, result.output
    assert len(rows) >= 6
    assert all("no_pressure" in r["flags"].split(",") for r in rows)
    assert sum("no_pressure" in w for w in _warnings(result)) == 1


# -- bounded cost per frame: noise is not segmented ------------------------------------


def _noise_frames(seconds: float, rate: float = 10_000.0) -> np.ndarray:
    rng = np.random.default_rng(3)
    n = int(seconds * rate)
    return np.column_stack([np.arange(n) / rate, rng.normal(0, 200, n), rng.normal(0, 200, n),
                            rng.normal(0, 50, n), np.full(n, 220.0)])


@pytest.mark.parametrize("block", [None, 1000])
def test_noise_costs_no_segmentation_and_says_no_patch_each_second(small_model, block) -> None:
    from smarttire.streaming import FALLBACK_INTERVAL, StreamingEstimator

    frames = _noise_frames(5.0)
    se = StreamingEstimator(small_model, 10_000.0)
    rows: list = []
    status: list = []
    if block is None:
        for values in frames.tolist():
            rows += se.push_frame(values)
            status += se.pop_status()
    else:
        for i in range(0, len(frames), block):
            rows += se.push(frames[i : i + block])
            status += se.pop_status()
    rows += se.flush()
    status += se.pop_status()
    # the work, counted: nothing segmented past the first level block (too short to
    # judge), one cheap check per fallback interval
    assert se.n_segmented <= 1000
    assert se.n_implausible <= 5.0 / FALLBACK_INTERVAL + 2
    assert rows == []
    assert [s["status"] for s in status] == ["no_patch"] * len(status)
    assert len(status) in (4, 5)
    times = [s["time"] for s in status]
    assert np.all(np.diff(times) >= 1.0 - 1e-9)


def test_a_drive_after_noise_is_found_again(small_model) -> None:
    from smarttire.simulate import simulate_drive
    from smarttire.streaming import StreamingEstimator

    rec = simulate_drive("straight", seed=12, duration=2.0, speed=11.1)
    noise = _noise_frames(2.0)
    drive = np.column_stack([rec.time + 2.0, rec.acc_radial, rec.acc_tangential,
                             rec.acc_lateral, rec.value("pressure")])
    se = StreamingEstimator(small_model, 10_000.0)
    rows: list = []
    for i, part in enumerate((noise, drive)):
        for k in range(0, len(part), 500):
            rows += se.push(part[k : k + 500])
        if i == 0:
            assert rows == [] and se.n_segmented <= 1000
    rows += se.flush()
    assert len(rows) >= 5
    assert all(r["time"] > 2.0 for r in rows)


def test_stream_binary_noise_writes_status_lines_and_no_rows(small_model_file) -> None:
    frames = _noise_frames(3.0)[:, 1:].astype("<f4")
    result = CliRunner().invoke(main, ["stream", "-m", str(small_model_file), "--binary",
                                       "--with-pressure", "--sample-rate", "10000"],
                                input=frames.tobytes())
    assert result.exit_code == 0, result.output
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    assert len(lines) >= 2 and all(x["status"] == "no_patch" for x in lines)
    assert "Traceback" not in result.output and "RuntimeWarning" not in result.output


# -- a sidecar from elsewhere: deep nesting is one line (found by tests/fuzz) -----------


@pytest.mark.parametrize("text", ['{"sensor": ' + "[" * 100_000 + "]" * 100_000 + "}",
                                  '{"sensor": ' + "[" * 200 + "]" * 200 + "}",
                                  '{"sensor": {"n": ' + "9" * 5000 + "}}"])
def test_a_sidecar_nested_deep_or_with_a_huge_integer_is_one_line(tmp_path: Path, text: str):
    from smarttire.simulate import simulate_drive

    path = write(simulate_drive("straight", seed=7, duration=0.3), tmp_path / "d.csv")
    (tmp_path / "d.json").write_text(text)
    result = _invoke("info", path)
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output and len(result.stderr.splitlines()) == 1
    assert "metadata" in result.stderr


def test_info_on_a_model_file_with_bytes_that_are_not_utf8(tmp_path, small_model_file):
    data = bytearray(small_model_file.read_bytes())
    data[70] = 0xBA  # found by tests/fuzz: a UnicodeDecodeError traceback
    (tmp_path / "m.json").write_bytes(bytes(data))
    result = _invoke("info", tmp_path / "m.json")
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output and len(result.stderr.splitlines()) == 1


def test_info_on_a_model_file_without_fit_statistics(tmp_path, small_model_file) -> None:
    data = json.loads(small_model_file.read_text())
    for method in data["methods"].values():
        model = method["fitted"].get("model")
        if isinstance(model, dict):
            model["stats"] = {}  # found by tests/fuzz: a KeyError traceback
    (tmp_path / "m.json").write_text(json.dumps(data))
    result = _invoke("info", tmp_path / "m.json")
    assert result.exit_code == 0, result.output
    assert "deflection (eq. 1)" in result.stdout


@pytest.mark.parametrize(("key", "value"), [("tire.outer_radius", "x"),
                                            ("tire.outer_radius", [1, 2]),
                                            ("tire.outer_radius", 1e200),
                                            ("sensor.range", "x"), ("sensor.range", [1, 2])])
def test_metadata_values_computed_with_are_checked(tmp_path, small_model_file, key, value):
    # found by make fuzz: ValueError, TypeError and OverflowError tracebacks in estimate
    from smarttire.simulate import simulate_drive

    path = write(simulate_drive("straight", seed=7, duration=0.5), tmp_path / "d.csv")
    meta = json.loads((tmp_path / "d.json").read_text())
    group, name = key.split(".")
    meta[group][name] = value
    (tmp_path / "d.json").write_text(json.dumps(meta))
    result = _invoke("estimate", path, "-m", small_model_file, "-o", tmp_path / "t.csv")
    _one_error(result, path, f"metadata {key} must be a number above 0")


# -- SIGINT at any moment of the program, start-up included -----------------------------

#: Installed in the child as sitecustomize (before the ``smarttire`` script runs):
#: counts the imports and file opens after the program installed its SIGINT handling,
#: and sends SIGINT to itself at event number SIGINT_AT (or, without it, prints the
#: count at the end). So the interrupt lands at a chosen moment, without a clock.
_SITECUSTOMIZE = """
import os, signal, sys

_at = int(os.environ.get("SIGINT_AT", "-1"))
_count = 0


def _hook(event, args):
    global _count
    if event not in ("import", "open"):
        return
    handling = sys.modules.get("smarttire.interrupt")
    handler = getattr(handling, "_on_sigint", None)
    if handler is None or signal.getsignal(signal.SIGINT) is not handler:
        return  # before the program's first line: Python's, and not tested
    if _count == _at:
        os.kill(os.getpid(), signal.SIGINT)
    _count += 1


sys.addaudithook(_hook)
if _at < 0:
    import atexit
    atexit.register(lambda: sys.stderr.write(f"events: {_count}\\n"))
"""


@pytest.mark.slow  # nine runs of the program: about 15 s
def test_sigint_at_any_moment_after_the_first_line_exits_130_silently(tmp_path: Path):
    import random
    import signal
    import subprocess
    import sys

    from smarttire.simulate import simulate_drive

    smarttire = Path(sys.executable).with_name("smarttire")
    (tmp_path / "site").mkdir()
    (tmp_path / "site" / "sitecustomize.py").write_text(_SITECUSTOMIZE)
    write(simulate_drive("straight", seed=3, duration=0.3), tmp_path / "a.parquet")
    write(simulate_drive("straight", seed=4, duration=0.2), tmp_path / "old.csv")
    old = ((tmp_path / "old.csv").read_bytes(), (tmp_path / "old.json").read_bytes())

    def default_sigint() -> None:  # see test_a_real_sigint_exits_130
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    def convert(at: int) -> subprocess.CompletedProcess[str]:
        (tmp_path / "out.csv").write_bytes(old[0])
        (tmp_path / "out.json").write_bytes(old[1])
        env = {**os.environ, "PYTHONPATH": str(tmp_path / "site"), "SIGINT_AT": str(at)}
        return subprocess.run([str(smarttire), "convert", "a.parquet", "out.csv"],
                              cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=120, preexec_fn=default_sigint)

    reference = convert(-1)
    assert reference.returncode == 0, reference.stderr
    new = ((tmp_path / "out.csv").read_bytes(), (tmp_path / "out.json").read_bytes())
    n_events = int(reference.stderr.rsplit("events: ", 1)[1])
    assert n_events > 100  # the imports of click, numpy, pandas, pyarrow, ...
    moments = sorted({0, 1, n_events - 1, *random.Random(17).sample(range(n_events), 6)})
    for at in moments:
        done = convert(at)
        assert done.returncode == 130, (at, done.returncode, done.stderr)
        assert done.stderr in ("", "\nsmarttire: interrupted\n"), (at, done.stderr)
        pair = ((tmp_path / "out.csv").read_bytes(), (tmp_path / "out.json").read_bytes())
        assert pair in (old, new), at
        assert not [p for p in tmp_path.iterdir() if p.name.startswith(".smarttire-")], at


def test_the_program_s_first_line_runs_before_numpy_and_click_are_imported() -> None:
    import subprocess
    import sys

    code = ("import sys; import smarttire.__main__; "
            "print(sorted(m for m in ('numpy', 'click', 'pandas') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, check=True)
    assert done.stdout.strip() == "[]"


# -- driving as people do: a hard braking, a stop, and off again -------------------------


def _drive(speed: np.ndarray, sample_rate: float = 10_000.0) -> Recording:
    from smarttire.simulate.engine import simulate_inputs

    n = speed.size
    inputs = {"load": np.full(n, 5000.0), "pressure": np.full(n, 220.0),
              "tread_depth": np.full(n, 8.0), "speed": speed, "slip_angle": np.zeros(n),
              "temperature": np.full(n, 25.0)}
    return simulate_inputs(np.arange(n) / sample_rate, inputs, sample_rate=sample_rate,
                           rng=np.random.default_rng(1))


def test_a_stop_and_go_keeps_the_load_and_makes_no_revolution_at_a_crawl(small_model) -> None:
    # 15 m/s, braking at 0.6 g to 1.5 m/s (5 km/h), 2 s there, 0.3 g back to 15 m/s.
    # Before: the crawl's revolutions were cut at gravity's dips (loads off by up
    # to 100 %, ten revolutions flagged a missed patch in the braking) and the
    # tracker carried the error well past the stop.
    from smarttire.pipeline import estimate
    from smarttire.revolutions import lowest_level

    fs = 10_000.0
    t = np.arange(int(20.0 * fs)) / fs
    stop = 3.0 + (15.0 - 1.5) / (0.6 * 9.81)
    v = np.where(t < 3.0, 15.0, np.maximum(15.0 - 0.6 * 9.81 * (t - 3.0), 1.5))
    v = np.where(t > stop + 2.0, np.minimum(1.5 + 0.3 * 9.81 * (t - stop - 2.0), 15.0), v)
    table = estimate(_drive(v), small_model).table
    radius = small_model.rolling_circumference / (2 * np.pi)
    speed_at = np.interp(table["time"], t, v)
    assert (speed_at**2 / radius > 0.8 * lowest_level()).all()  # none at a crawl
    err = np.abs(table["load"].to_numpy() / 5000.0 - 1.0)[10:]
    assert np.nanmean(err) < 0.02 and np.nanmax(err) < 0.08
    flagged = table["flags"].fillna("").astype(str).str.contains("period")
    assert flagged.sum() <= 3
