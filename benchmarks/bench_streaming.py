"""Streaming estimator: per-revolution latency and memory (issue 7).

Run: ``.venv/bin/python benchmarks/bench_streaming.py [--revolutions 10000]``

- **Latency.** A simulated 60 km/h drive is fed in 1 ms blocks (10 frames at
  10 kHz), as a vehicle's acquisition would hand them over. For each
  revolution: the compute time of the ``push`` that returned it (wall clock,
  one core), and the signal time from the revolution's last sample to the end
  of that block (inherent: the next patch must be seen whole). p50 and p99
  over at least ``--revolutions`` revolutions; the compute time also as the
  thread's CPU time, which another load on the machine disturbs less. The drive is a 60 s simulated
  recording repeated with its time shifted, so memory for the input stays
  small.
- **Memory.** Peak memory allocated by the estimator (tracemalloc, the input
  blocks excluded) over a stream of 10⁵ frames and of 10⁶ frames: it must not
  grow with the stream.
- **Frames.** ``push_frame`` (one frame per call, as ``smarttire stream``
  does) in µs per frame.
- **Start-up.** ``smarttire stream -m MODEL`` started on two seconds of CSV
  frames waiting on its standard input: the wall time from starting the
  process to its first line on standard output (interpreter, imports, the
  model loaded, the first revolution complete), median of ``--startup-runs``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from smarttire.pipeline import calibrate
from smarttire.simulate import simulate_condition, simulate_drive
from smarttire.streaming import StreamingEstimator

CHANNELS = ("time", "acc_radial", "acc_tangential", "acc_lateral", "pressure")


def model():
    campaign = [
        simulate_condition(load, pressure, 8.0, slip, 16.7, n_revolutions=10, seed=i)
        for i, (load, pressure, slip) in enumerate(
            (ld, p, a) for ld in (3600.0, 5000.0, 6700.0) for p in (200.0, 241.0)
            for a in (-3.0, 0.0, 3.0)
        )
    ]
    return calibrate(campaign)


def blocks(rec, block: int, repeats: int):
    """The recording ``repeats`` times end to end, in blocks of ``block`` frames."""
    cols = {c: rec.value(c) for c in CHANNELS}
    span = rec.time[-1] - rec.time[0] + 1.0 / rec.sample_rate
    for r in range(repeats):
        for i in range(0, rec.n_samples, block):
            out = {c: v[i : i + block] for c, v in cols.items()}
            out["time"] = out["time"] + r * span
            yield out


def latency(m, rec, n_rev: int, block: int) -> dict[str, float]:
    per_rev = rec.duration / (2 * np.pi * 0.331 / 16.7)
    repeats = int(np.ceil(n_rev / per_rev)) + 1
    se = StreamingEstimator(m, rec.sample_rate, {"sensor": rec.metadata["sensor"]})
    compute, cpu, delay = [], [], []
    for b in blocks(rec, block, repeats):
        t0, c0 = time.perf_counter(), time.thread_time()
        rows = se.push(b)
        dt, dc = time.perf_counter() - t0, time.thread_time() - c0
        for row in rows:
            compute.append(dt)
            cpu.append(dc)
            delay.append(b["time"][-1] - (row["time"] + 0.5 * row["period"]))
        if len(compute) >= n_rev:
            break
    c, d, u = np.array(compute) * 1e6, np.array(delay) * 1e3, np.array(cpu) * 1e6
    return {"n": len(c), "compute_p50_us": float(np.percentile(c, 50)),
            "compute_p99_us": float(np.percentile(c, 99)),
            "cpu_p50_us": float(np.percentile(u, 50)),
            "cpu_p99_us": float(np.percentile(u, 99)),
            "delay_p50_ms": float(np.percentile(d, 50)),
            "delay_p99_ms": float(np.percentile(d, 99))}


def peak_memory(m, rec, n_frames: int, block: int) -> tuple[float, int]:
    se = StreamingEstimator(m, rec.sample_rate, {"sensor": rec.metadata["sensor"]})
    repeats = int(np.ceil(n_frames / rec.n_samples))
    n_rows = 0
    tracemalloc.start()
    tracemalloc.reset_peak()
    sent = 0
    for b in blocks(rec, block, repeats):
        n_rows += len(se.push(b))
        sent += b["time"].size
        if sent >= n_frames:
            break
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 1e6, n_rows


def per_frame(m, rec, n: int) -> float:
    se = StreamingEstimator(m, rec.sample_rate, {"sensor": rec.metadata["sensor"]})
    frames = np.column_stack([rec.value(c) for c in CHANNELS])[:n].tolist()
    t0 = time.perf_counter()
    for f in frames:
        se.push_frame(f)
    return (time.perf_counter() - t0) / len(frames) * 1e6


def startup(m, rec, runs: int) -> list[float]:
    """Seconds from starting ``smarttire stream`` to its first line (see the docstring)."""
    exe = Path(sys.executable).with_name("smarttire")
    command = [str(exe)] if exe.exists() else [sys.executable, "-m", "smarttire"]
    n = int(2.0 * rec.sample_rate)
    frames = np.column_stack([rec.value(c)[:n] for c in CHANNELS])
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        model_path, frames_path = Path(tmp) / "model.json", Path(tmp) / "frames.csv"
        m.save(model_path)
        np.savetxt(frames_path, frames, delimiter=",", fmt="%.9g")
        for _ in range(runs):
            with open(frames_path, "rb") as stdin:
                t0 = time.perf_counter()
                child = subprocess.Popen([*command, "stream", "-m", str(model_path)],
                                         stdin=stdin, stdout=subprocess.PIPE,
                                         stderr=subprocess.DEVNULL)
                assert child.stdout is not None
                line = child.stdout.readline()
                walls.append(time.perf_counter() - t0)
                child.kill()
                child.wait()
            if not line:
                raise SystemExit("smarttire stream wrote no line")
    return walls


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--revolutions", type=int, default=10_000)
    parser.add_argument("--block", type=int, default=10, help="frames per push")
    parser.add_argument("--startup-runs", type=int, default=5)
    parser.add_argument("--latency-only", action="store_true",
                        help="only the latency (no memory, frames or start-up)")
    args = parser.parse_args()
    m = model()
    rec = simulate_drive("straight", seed=1, duration=60.0)
    lat = latency(m, rec, args.revolutions, args.block)
    print(f"latency over {lat['n']} revolutions, blocks of {args.block} frames "
          f"({args.block / rec.sample_rate * 1e3:g} ms):")
    print(f"  compute time of the push that returns a revolution: "
          f"p50 {lat['compute_p50_us']:.0f} us, p99 {lat['compute_p99_us']:.0f} us "
          f"(wall clock); CPU time of the thread p50 {lat['cpu_p50_us']:.0f} us, "
          f"p99 {lat['cpu_p99_us']:.0f} us (less sensitive to a busy machine)")
    if args.latency_only:
        return
    print(f"  signal time from a revolution's last sample to its result: "
          f"p50 {lat['delay_p50_ms']:.1f} ms, p99 {lat['delay_p99_ms']:.1f} ms")
    for n in (100_000, 1_000_000):
        peak, rows = peak_memory(m, rec, n, 100)
        print(f"peak memory over {n:>9,} frames: {peak:6.2f} MB ({rows} revolutions)")
    print(f"push_frame: {per_frame(m, rec, 100_000):.1f} us per frame "
          f"(real time at 10 kHz is 100 us)")
    if args.startup_runs:
        walls = startup(m, rec, args.startup_runs)
        print(f"smarttire stream, start to first line: median {statistics.median(walls):.2f} s "
              f"of {len(walls)} ({', '.join(f'{w:.2f}' for w in walls)})")


if __name__ == "__main__":
    main()
