"""Does ``smarttire stream --binary`` keep up with real time when fed only noise?

Feeds SECONDS of float32 frames of white noise (radial, tangential, lateral
[m/s²], pressure [kPa]) at 10 kHz on standard input of the real command, on
one core (``taskset -c 0`` when there is one), and reports wall time against
signal time, the ``no_patch`` status lines and any revolution rows (noise
should give none). Then the same through :class:`StreamingEstimator` in
process, with its work counters (samples segmented, implausible checks).

Run: ``.venv/bin/python benchmarks/bench_stream_noise.py [--seconds 60] [--model M.json]``
(without ``--model`` a small campaign is simulated and calibrated first).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RATE = 10_000.0


def _model(path: str | None, tmp: Path) -> Path:
    if path:
        return Path(path)
    from smarttire.pipeline import calibrate
    from smarttire.simulate import write_campaign

    write_campaign(tmp / "campaign", seed=0, design="small")
    model = tmp / "model.json"
    calibrate([tmp / "campaign"]).save(model)
    return model


def _noise(seconds: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = int(seconds * RATE)
    return np.column_stack([rng.normal(0, 200, n), rng.normal(0, 200, n),
                            rng.normal(0, 50, n), np.full(n, 220.0)]).astype("<f4")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="signal to feed [s]")
    parser.add_argument("--model", default=None, help="model file (default: calibrate one)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        model = _model(args.model, Path(tmp))
        frames = _noise(args.seconds)
        exe = Path(sys.executable).with_name("smarttire")
        command = [str(exe), "stream", "-m", str(model), "--binary", "--with-pressure",
                   "--sample-rate", str(RATE)]
        if shutil.which("taskset"):
            command = ["taskset", "-c", "0", *command]
        start = time.perf_counter()
        done = subprocess.run(command, input=frames.tobytes(), capture_output=True, check=False)
        wall = time.perf_counter() - start
        lines = [json.loads(line) for line in done.stdout.splitlines() if line.strip()]
        status = [x for x in lines if x.get("status") == "no_patch"]
        rows = [x for x in lines if "status" not in x]
        print(f"stream --binary, {args.seconds:g} s of noise at {RATE:g} Hz on one core: "
              f"{wall:.2f} s wall ({args.seconds / wall:.1f}x real time, start-up included), "
              f"exit {done.returncode}, {len(status)} no_patch lines, {len(rows)} revolution rows")

        from smarttire.estimators.model import CalibratedModel
        from smarttire.streaming import StreamingEstimator

        estimator = StreamingEstimator(CalibratedModel.load(model), RATE)
        stamped = np.column_stack([np.arange(len(frames)) / RATE, frames.astype(np.float64)])
        start = time.perf_counter()
        n_rows = 0
        for values in stamped.tolist():
            n_rows += len(estimator.push_frame(values))
        n_rows += len(estimator.flush())
        wall = time.perf_counter() - start
        print(f"StreamingEstimator.push_frame: {wall:.2f} s for {args.seconds:g} s "
              f"({args.seconds / wall:.1f}x real time), {n_rows} rows, "
              f"{estimator.n_segmented} samples segmented, "
              f"{estimator.n_implausible} implausible checks")


if __name__ == "__main__":
    main()
