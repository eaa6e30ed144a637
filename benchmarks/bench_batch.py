"""Batch throughput: seconds of signal per second, by number of workers.

Run: ``.venv/bin/python benchmarks/bench_batch.py [--recordings 8] [--minutes 1]``

Writes ``--recordings`` simulated drives of ``--minutes`` each (Parquet) and a
model, then runs :func:`smarttire.batch.run_batch` with 1 worker (in this
process), 2 local processes, and a local Dask cluster of 2 worker processes,
printing the wall time and the real-time factor of each. No number is
asserted: this is a measurement.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from smarttire.batch import run_batch
from smarttire.io import write
from smarttire.pipeline import calibrate
from smarttire.simulate import simulate_drive, write_campaign


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recordings", type=int, default=8)
    parser.add_argument("--minutes", type=float, default=1.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        write_campaign(root / "campaign", design="small")
        calibrate([root / "campaign"]).save(root / "model.json")
        signal = 0.0
        for i in range(args.recordings):
            rec = simulate_drive("mixed", seed=200 + i, duration=60 * args.minutes)
            write(rec, root / "fleet" / f"car{i:03d}.parquet")
            signal += rec.duration
        print(f"{args.recordings} recordings, {signal:.0f} s of 10 kHz signal")
        runs = [("1 worker (this process)", {"workers": 1}),
                ("2 local processes", {"workers": 2})]
        try:
            from dask.distributed import LocalCluster

            cluster = LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None)
            runs.append(("Dask, 2 worker processes", {"scheduler": cluster.scheduler_address}))
        except ImportError:  # pragma: no cover - the dask extra is not installed
            cluster = None
        for name, options in runs:
            t0 = time.perf_counter()
            result = run_batch([root / "fleet"], root / "model.json", root / "out", **options)
            dt = time.perf_counter() - t0
            print(f"{name:<26} {dt:7.2f} s  {signal / dt:8.0f} x real time  "
                  f"({result.n_revolutions} revolutions)")
        if cluster is not None:
            cluster.close()


if __name__ == "__main__":
    main()
