"""`smarttire stream` bends and does not break: malformed and over-long lines,
inputs without a patch, a clock reset, a byte order mark, every channel the
batch estimate reads, and a channel map.

Each test here failed before the fix it guards.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner, Result
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.cli import main

SMARTTIRE = Path(sys.executable).with_name("smarttire")
G = 9.80665
HEADER = "time,acc_radial,acc_tangential,acc_lateral,pressure\n"


@pytest.fixture(scope="module")
def drive():
    from smarttire.simulate import simulate_drive

    # 40 km/h: a revolution lasts about 0.19 s; 3 s is 30 000 frames.
    return simulate_drive("straight", seed=12, duration=3.0, speed=11.1)


@pytest.fixture(scope="module")
def frames(drive) -> np.ndarray:
    return np.column_stack([drive.time, drive.acc_radial, drive.acc_tangential,
                            drive.acc_lateral, drive.value("pressure")])


def _csv(rows: np.ndarray) -> str:
    return "".join(",".join(repr(float(x)) for x in row) + "\n" for row in rows)


def _stream(text: str, model: Path, *args: str) -> tuple[Result, list[dict], list[dict]]:
    """The result, the revolution rows and the status lines."""
    result = CliRunner().invoke(main, ["stream", "-m", str(model), *args], input=text)
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    return (result, [x for x in lines if "status" not in x],
            [x for x in lines if "status" in x])


@pytest.fixture(scope="module")
def clean(frames, small_model_file):
    result, rows, status = _stream(_csv(frames), small_model_file)
    assert result.exit_code == 0, result.output
    assert len(rows) >= 12 and status == []
    return rows


# -- malformed frames: skipped, counted, the stream goes on ---------------------------


def test_one_short_line_in_a_stream_without_header_is_skipped(frames, small_model_file,
                                                               clean):
    text = _csv(frames[:19999]) + "1.0,2.0,3.0,4.0\n" + _csv(frames[19999:])
    result, rows, _ = _stream(text, small_model_file)
    assert result.exit_code == 0, result.output
    assert "Traceback" not in result.output
    assert "line 20000: 4 values, 5 expected" in result.stderr
    assert ("smarttire: warning: stdin: 1 malformed frame(s) skipped (first at line 20000: "
            "4 values, 5 expected)") in result.stderr
    assert [r["revolution"] for r in rows] == [r["revolution"] for r in clean]
    assert np.allclose([r["load"] for r in rows], [r["load"] for r in clean], rtol=1e-3)


def test_malformed_frames_are_counted_and_the_first_of_each_kind_is_said(
        frames, small_model_file):
    text = (HEADER + _csv(frames[:10000]) + "1,2,3\n" + "a,b,c,d,e\n" + _csv(frames[10000:20000])
            + "4,5\n" + _csv(frames[20000:]))
    result, rows, _ = _stream(text, small_model_file)
    assert result.exit_code == 0, result.output
    warnings = result.stderr.splitlines()
    assert sum("values, 5 expected: skipped" in w for w in warnings) == 1  # the first only
    assert sum("not a frame of numbers" in w for w in warnings) == 1
    assert ("3 malformed frame(s) skipped (first at line 10002: 3 values, 5 expected)"
            in warnings[-1])
    assert len(rows) >= 12


def test_a_header_line_of_another_width_later_is_a_malformed_frame(frames, small_model_file):
    text = _csv(frames[:15000]) + HEADER + _csv(frames[15000:])
    result, rows, _ = _stream(text, small_model_file)
    assert result.exit_code == 0, result.output
    assert "not a frame of numbers: 'time,acc_radial" in result.stderr
    assert len(rows) >= 12


def test_a_20_mb_line_is_skipped_without_reading_it_whole(frames, small_model_file,
                                                          tmp_path):
    # The memory of the stream process alone: a child of a fresh interpreter.
    head = _csv(frames[:15000])
    (tmp_path / "in.csv").write_text(head + "1," * 10_000_000 + "1\n" + _csv(frames[15000:]))
    script = textwrap.dedent(f"""
        import resource, subprocess, sys
        with open({str(tmp_path / 'in.csv')!r}, 'rb') as f:
            p = subprocess.run([{str(SMARTTIRE)!r}, 'stream', '-m', {str(small_model_file)!r}],
                               stdin=f, capture_output=True)
        print(p.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
        sys.stdout.write(p.stderr.decode())
        sys.stdout.write(p.stdout.decode())
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=300).stdout.splitlines()
    code, rss_kb = map(int, out[0].split())
    assert code == 0
    assert rss_kb < 400 * 1024  # before: 1.25 GB for this line
    warnings = [line for line in out if line.startswith("smarttire:")]
    assert any("line 15001: longer than 1048576 bytes" in w for w in warnings)
    assert all(len(w) < 300 for w in warnings)  # no message quotes the line
    rows = [json.loads(line) for line in out if line.startswith("{")]
    assert len(rows) >= 12


def test_a_long_bad_line_is_quoted_short(frames, small_model_file):
    text = HEADER + _csv(frames[:100]) + "x" * 100_000 + "\n" + _csv(frames[100:])
    result, _, _ = _stream(text, small_model_file)
    assert result.exit_code == 0, result.output
    assert max(len(line) for line in result.stderr.splitlines()) < 300
    assert "(100000 characters)" in result.stderr


_BAD_LINES = st.sampled_from(["1,2,3\n", "1,2,3,4,5,6\n", "a,b,c,d,e\n", "1,,3,4,5\n",
                               "\xff\xfe,1,2,3,4\n", "1;2;3;4;5\n", "nan\n"])


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.booleans(), _BAD_LINES), min_size=1, max_size=60),
       st.booleans())
def test_csv_frames_yield_every_good_frame_and_count_every_bad_one(lines, binary):
    import io

    from smarttire.streaming import CsvFrames

    text, good = [HEADER], []
    for i, (ok, bad) in enumerate(lines):
        if ok:
            good.append([i / 1e4, 900.0, 1.0, 2.0, 220.0])
            text.append(",".join(map(repr, good[-1])) + "\n")
        else:
            text.append(bad)
    source = io.BytesIO("".join(text).encode()) if binary else text
    messages: list[str] = []
    frames = CsvFrames(source, (4, 5), messages, ["time", "acc_radial", "acc_tangential",
                                                  "acc_lateral", "pressure"])
    assert list(frames) == good
    assert frames.n_malformed == len(lines) - len(good)
    assert len(frames.summary()) == (1 if frames.n_malformed else 0)
    assert len(messages) <= 3 and all(len(m) < 200 for m in messages)


def test_csv_frames_skip_a_line_over_the_cap_in_chunks():
    import io

    from smarttire.streaming import MAX_LINE_BYTES, CsvFrames

    long = b"1," * MAX_LINE_BYTES + b"1\n"
    data = b"0,1,2,3,4\n" + long + b"1,1,2,3,4\n" + b"9" * MAX_LINE_BYTES + b"\n2,1,2,3,4\n"

    class Reads(io.BytesIO):
        """Standard input that records the largest read asked for."""
        largest = 0

        def readline(self, size: int | None = -1) -> bytes:  # type: ignore[override]
            Reads.largest = max(Reads.largest, size or 0)
            return super().readline(size)

    messages: list[str] = []
    frames = CsvFrames(Reads(data), (5,), messages, ["time", "acc_radial", "acc_tangential",
                                                     "acc_lateral", "pressure"])
    assert [f[0] for f in frames] == [0.0, 1.0, 2.0]
    assert frames.n_malformed == 2  # the long line, and one of exactly the cap (one value)
    assert Reads.largest == MAX_LINE_BYTES + 1
    assert frames.summary() == [f"2 malformed frame(s) skipped (first at line 2: longer than "
                                f"{MAX_LINE_BYTES} bytes)"]


# -- no patch: a status line each second, whatever the input --------------------------


def _no_patch_frames(kind: str, seconds: float, rate: float = 10_000.0) -> np.ndarray:
    n = int(seconds * rate)
    t = np.arange(n) / rate
    rng = np.random.default_rng(4)
    if kind == "constant":
        radial = np.full(n, 800 * G)
    elif kind == "nan":
        radial = np.full(n, np.nan)
    elif kind == "inf":
        radial = np.full(n, np.inf)
    elif kind == "saturated":  # a ±2000 g sensor stuck at full scale
        radial = np.full(n, 2000 * G)
    elif kind == "saturated_flicker":  # at full scale, flickering by one step
        radial = 2000 * G - 0.6 * (np.arange(n) % 2)
    elif kind == "level_without_patches":  # 800 g with a little noise, no dip ever
        radial = 800 * G + rng.normal(0.0, 2.0, n)
    else:
        raise ValueError(kind)
    other = np.full(n, np.nan) if kind in ("nan", "inf") else rng.normal(0.0, 1.0, n)
    return np.column_stack([t, radial, other, other, np.full(n, 220.0)])


@pytest.mark.parametrize("kind", ["constant", "nan", "inf", "saturated"])
@pytest.mark.parametrize("block", [None, 1000])
def test_input_without_a_patch_says_no_patch_each_second(small_model, kind, block):
    from smarttire.streaming import StreamingEstimator

    frames = _no_patch_frames(kind, 6.0)
    se = StreamingEstimator(small_model, 10_000.0)
    rows: list = []
    status: list = []
    if block is None:
        for values in frames.tolist():
            rows += se.push_frame(values)
            status += se.pop_status()
    else:
        for i in range(0, len(frames), block):
            rows += se.push(frames[i: i + block])
            status += se.pop_status()
    rows += se.flush()
    status += se.pop_status()
    assert rows == []
    assert [s["status"] for s in status] == ["no_patch"] * len(status)
    assert len(status) in (5, 6)  # one each second of signal
    assert np.all(np.diff([s["time"] for s in status]) >= 1.0 - 1e-9)
    assert se.n_segmented <= 1000  # judged without segmenting, as noise is


@pytest.mark.parametrize("kind", ["saturated_flicker", "level_without_patches"])
def test_a_plausible_level_without_patches_says_no_patch_too(small_model, kind):
    from smarttire.streaming import QUIET_LIMIT, StreamingEstimator

    frames = _no_patch_frames(kind, 10.0)
    se = StreamingEstimator(small_model, 10_000.0)
    status: list = []
    rows: list = []
    for i in range(0, len(frames), 500):
        rows += se.push(frames[i: i + 500])
        status += se.pop_status()
    assert rows == []
    times = [s["time"] for s in status]
    assert [s["status"] for s in status] == ["no_patch"] * len(status)
    assert times[0] <= QUIET_LIMIT + 0.5 and times[-1] >= 9.0
    assert np.all(np.diff(times) >= 1.0 - 1e-9) and np.all(np.diff(times) <= 1.5)


def test_a_drive_gives_no_no_patch_line(frames, small_model):
    from smarttire.streaming import StreamingEstimator

    se = StreamingEstimator(small_model, 10_000.0)
    for i in range(0, len(frames), 700):
        se.push(frames[i: i + 700])
    se.flush()
    assert se.pop_status() == []


def test_the_cli_says_no_patch_for_a_constant_reading(small_model_file):
    result, rows, status = _stream(_csv(_no_patch_frames("constant", 4.0)), small_model_file)
    assert result.exit_code == 0, result.output
    assert rows == [] and len(status) == 3
    assert all(s["status"] == "no_patch" for s in status)


# -- a clock reset: a new segment, not the end ----------------------------------------


def test_a_clock_reset_starts_a_new_segment(frames, small_model_file, clean):
    later = frames.copy()
    later[:, 0] += 100.0
    result, rows, status = _stream(_csv(later) + _csv(frames), small_model_file)
    assert result.exit_code == 0, result.output
    assert "clock reset: time goes back by 103 s" in result.stderr
    assert [s["status"] for s in status] == ["clock_reset"]
    assert status[0]["time"] == 0.0 and status[0]["after"] == pytest.approx(103.0, abs=1e-3)
    assert len(rows) == 2 * len(clean)  # before: only the first segment's
    second = rows[len(clean):]
    assert np.allclose([r["time"] for r in second], [r["time"] for r in clean], atol=1e-9)
    # the trackers go on across the reset: the same loads once the first segment's
    # warm-up is past
    assert np.allclose([r["load"] for r in second[3:]], [r["load"] for r in clean[3:]],
                       rtol=0.02)


def test_one_frame_back_in_time_by_more_than_a_second_is_a_bad_stamp(frames,
                                                                      small_model_file):
    bad = frames.copy()
    bad[15000, 0] = 0.2
    result, rows, status = _stream(_csv(bad), small_model_file)
    assert result.exit_code == 0, result.output
    assert status == []
    assert "jumps back and ahead" in result.stderr
    assert len(rows) >= 12


def test_a_clock_reset_through_the_api_keeps_its_state_json(frames, small_model):
    from smarttire.streaming import StreamingEstimator

    se = StreamingEstimator(small_model, 10_000.0)
    later = frames.copy()
    later[:, 0] += 50.0
    rows = se.push(later) + se.push(frames[:15000])
    resumed = StreamingEstimator(small_model, 10_000.0).set_state(
        json.loads(json.dumps(se.get_state())))
    rows_a = rows + se.push(frames[15000:]) + se.flush()
    rows_b = rows + resumed.push(frames[15000:]) + resumed.flush()
    assert len(rows_a) == len(rows_b) >= 24
    assert [r["time"] for r in rows_a] == [r["time"] for r in rows_b]


# -- a byte order mark, as the batch CSV reader takes it ------------------------------


def test_a_utf8_bom_before_the_header_is_ignored(frames, small_model_file, clean):
    result, rows, _ = _stream("\ufeff" + HEADER + _csv(frames), small_model_file)
    assert result.exit_code == 0, result.output
    assert [r["load"] for r in rows] == [r["load"] for r in clean]


# -- stream = estimate: every channel the batch reads --------------------------------


def test_stream_and_estimate_give_the_same_table_with_every_input_channel(
        tmp_path, drive, small_model_file):
    from smarttire import Recording, write
    from smarttire.io.tables import read_table
    from smarttire.pipeline import ESTIMATE_INPUT_CHANNELS

    n = drive.n_samples
    channels = {**drive.channels,
                "camber": np.linspace(-0.5, 0.5, n),
                "temperature": np.linspace(20.0, 30.0, n)}
    rec = Recording(channels, drive.sample_rate,
                    {k: v for k, v in drive.metadata.items() if k not in ("tire", "sensor")})
    for name in ESTIMATE_INPUT_CHANNELS:
        assert name in rec.channels or name.startswith("acc_radial_shoulder"), name
    path = write(rec, tmp_path / "drive.csv")
    result = CliRunner().invoke(main, ["estimate", str(path), "-m", str(small_model_file),
                                       "-o", str(tmp_path / "table.csv")])
    assert result.exit_code == 0, result.output
    batch = read_table(tmp_path / "table.csv")
    streamed, rows, _ = _stream(path.read_text(), small_model_file)
    assert streamed.exit_code == 0, streamed.output
    assert len(rows) == len(batch) >= 12
    assert [r["flags"] for r in rows] == list(batch["flags"].fillna(""))
    # the same numbers, to the CSV table's 17 digits (before: speed 0.6 % apart)
    for name in ("time", "speed", "load", "load_std", "slip_angle", "contact_length",
                 "pressure"):
        ours = np.array([np.nan if r[name] is None else r[name] for r in rows], dtype=float)
        assert np.allclose(ours, batch[name].to_numpy(float), rtol=1e-9, atol=0,
                           equal_nan=True), name


# -- a channel map: a logger's own names and units ------------------------------------


def test_stream_takes_a_channel_map_for_names_and_units(tmp_path, drive, small_model_file):
    logger = np.column_stack([drive.time * 1e3, drive.acc_radial / G, drive.acc_tangential / G,
                              drive.acc_lateral / G, drive.value("pressure") / 6.894757,
                              drive.value("speed") * 3.6])
    (tmp_path / "map.toml").write_text(textwrap.dedent("""
        [channels]
        time = {source = "t_ms", unit = "ms"}
        acc_radial = {source = "AccZ", unit = "g"}
        acc_tangential = {source = "AccX", unit = "g"}
        acc_lateral = {source = "AccY", unit = "g"}
        pressure = {source = "P", unit = "psi"}
        speed = {source = "v", unit = "km/h"}
    """))
    si = np.column_stack([drive.time, drive.acc_radial, drive.acc_tangential, drive.acc_lateral,
                          drive.value("pressure"), drive.value("speed")])
    _, want, _ = _stream(HEADER.strip() + ",speed\n" + _csv(si), small_model_file)
    result, rows, _ = _stream("t_ms,AccZ,AccX,AccY,P,v\n" + _csv(logger), small_model_file,
                              "--channels", str(tmp_path / "map.toml"))
    assert result.exit_code == 0, result.output
    assert len(rows) == len(want) >= 12
    for name in ("time", "speed", "load"):
        assert np.allclose([r[name] for r in rows], [r[name] for r in want], rtol=1e-6), name
    assert np.allclose([r["slip_angle"] for r in rows], [r["slip_angle"] for r in want],
                       rtol=0, atol=1e-3)


def test_the_inverted_axis_hint_names_an_option_stream_has(tmp_path, frames, small_model_file):
    inverted = frames.copy()
    inverted[:, 1] *= -1
    result, rows, _ = _stream(_csv(inverted), small_model_file)
    assert result.exit_code == 0 and rows == []
    assert "--channels MAP.toml" in result.stderr
    (tmp_path / "invert.toml").write_text(
        'keep_unmapped = true\n[channels.acc_radial]\nsource = "acc_radial"\ninvert = true\n')
    result, rows, _ = _stream(HEADER + _csv(inverted), small_model_file,
                              "--channels", str(tmp_path / "invert.toml"))
    assert result.exit_code == 0, result.output
    assert len(rows) >= 12


def test_a_channel_map_naming_a_column_the_header_lacks_is_one_line(tmp_path, frames,
                                                                    small_model_file):
    (tmp_path / "map.toml").write_text('[channels]\nacc_radial = "AccZ"\n')
    result, _, _ = _stream(HEADER + _csv(frames[:2000]), small_model_file,
                           "--channels", str(tmp_path / "map.toml"))
    assert result.exit_code == 1
    assert result.stderr.startswith("smarttire: error: stdin: channel map")
    assert len(result.stderr.splitlines()) == 1 and "Traceback" not in result.output


def test_channels_with_binary_is_bad_usage(tmp_path, small_model_file):
    (tmp_path / "map.toml").write_text('[channels]\nacc_radial = "AccZ"\n')
    result = CliRunner().invoke(main, ["stream", "-m", str(small_model_file), "--binary",
                                       "--sample-rate", "10000", "--channels",
                                       str(tmp_path / "map.toml")], input=b"")
    assert result.exit_code == 2
    assert "--channels names the columns of CSV frames, not --binary ones" in result.stderr
