"""Batch throughput: 1 worker, 2 local processes, a 2-worker Dask LocalCluster.

Run: ``.venv/bin/python benchmarks/bench_batch.py [--recordings 16] [--minutes 5]
[--repeat 2] [--file DRIVE.parquet]``

The fleet is ``--recordings`` copies of one drive (``--file``, or a simulated
``straight`` drive of ``--minutes``, written once into ``--workdir``): copies,
so that every task does the same work and the ratios measure the batch, not
the data. A model is calibrated on the simulator's small campaign. Then
:func:`smarttire.batch.run_batch` runs the fleet with each configuration, the
configurations interleaved ``--repeat`` times (the order alternating), each
run as ``smarttire batch`` would: 1 worker (in this process), ``--workers 2``
(local processes), and a Dask ``LocalCluster`` of 2 single-threaded worker
processes, started once before the runs (its start-up is not timed; a
cluster is started once for many batches).

Printed: the median wall time of each, the real-time factor (seconds of
signal / wall second), the speed-up over 1 worker, and for the local runs the
CPU time [s] of this process and its worker processes together (user +
system, ``getrusage``); for the Dask runs, the CPU time of this process
(which holds the LocalCluster's scheduler) and of each Dask worker process
(asked of the workers themselves, ``client.run``, before and after). On a
machine that other jobs keep busy the wall ratios say little, while the CPU
time shows what a second worker costs (equal CPU time: no overhead, so the
speed-up on free cores is the number of workers, less the serial part; CPU
time above the 1-worker run's: start-up, threads that spin, or work the
scheduler does). No number is asserted: this is a measurement (the load
average is printed before and after).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def prepare(workdir: Path, recordings: int, minutes: float, source: Path | None) -> Path:
    from smarttire.io import write
    from smarttire.pipeline import calibrate
    from smarttire.simulate import simulate_drive, write_campaign

    workdir.mkdir(parents=True, exist_ok=True)
    if not (workdir / "model.json").exists():
        write_campaign(workdir / "campaign", design="small")
        calibrate([workdir / "campaign"]).save(workdir / "model.json")
    if source is None:
        source = workdir / f"drive_{minutes:g}min.parquet"
        if not source.exists():
            write(simulate_drive("straight", seed=200, duration=60 * minutes), source)
    fleet = workdir / "fleet"
    if fleet.exists():
        shutil.rmtree(fleet)
    fleet.mkdir()
    for i in range(recordings):
        shutil.copyfile(source, fleet / f"car{i:03d}{source.suffix}")
    return fleet


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recordings", type=int, default=16)
    parser.add_argument("--minutes", type=float, default=5.0)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--file", type=Path, default=None,
                        help="a drive to copy (default: simulate one)")
    parser.add_argument("--workdir", type=Path, default=HERE / "results" / "batch_data")
    parser.add_argument("--no-dask", action="store_true")
    args = parser.parse_args()

    from smarttire.batch import run_batch
    from smarttire.pipeline import estimate_channels  # noqa: F401  (imported as the CLI does)

    fleet = prepare(args.workdir, args.recordings, args.minutes, args.file)
    model = args.workdir / "model.json"
    import pyarrow.parquet as pq

    first = next(fleet.iterdir())
    meta = pq.ParquetFile(first).schema_arrow.metadata or {}
    import json

    rate = float(json.loads(meta[b"smarttire"])["sample_rate"]) if b"smarttire" in meta else 1e4
    signal = args.recordings * pq.ParquetFile(first).metadata.num_rows / rate
    print(f"{args.recordings} recordings, {signal:.0f} s of signal; load average "
          f"{os.getloadavg()[0]:.2f}", flush=True)
    runs: list[tuple[str, dict[str, object]]] = [("1 worker", {"workers": 1}),
                                                  ("2 local processes", {"workers": 2})]
    cluster = client = None
    if not args.no_dask:
        from dask.distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)  # only to ask the workers their CPU time
        runs.append(("Dask LocalCluster, 2 workers", {"scheduler": cluster.scheduler_address}))
    walls: dict[str, list[float]] = {name: [] for name, _ in runs}
    cpus: dict[str, list[float]] = {name: [] for name, _ in runs}
    try:
        for r in range(args.repeat):
            order = runs if r % 2 == 0 else runs[::-1]
            for name, options in order:
                out = args.workdir / "out"
                shutil.rmtree(out, ignore_errors=True)
                dask = "scheduler" in options
                w0 = _workers_cpu(client) if dask else 0.0
                c0 = _cpu()
                t0 = time.perf_counter()
                result = run_batch([fleet], model, out, **options)  # type: ignore[arg-type]
                walls[name].append(time.perf_counter() - t0)
                # Dask's workers are not our children: they say their own CPU time.
                cpus[name].append(_cpu() - c0 + (_workers_cpu(client) - w0 if dask else 0.0))
                bad = [f for f in result.failed]
                print(f"  {name:<30} {walls[name][-1]:7.2f} s ({result.n_revolutions} "
                      f"revolutions{', FAILED ' + bad[0] if bad else ''})", flush=True)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    base = statistics.median(walls["1 worker"])
    print(f"\nmedian of {args.repeat}, load average after {os.getloadavg()[0]:.2f}:")
    for name, got in walls.items():
        wall = statistics.median(got)
        cpu = f"  CPU {statistics.median(cpus[name]):6.1f} s" if cpus[name] else ""
        print(f"{name:<30} {wall:7.2f} s  {signal / wall:7.0f} x real time  "
              f"{base / wall:5.2f} x 1 worker{cpu}")


def _worker_cpu() -> float:
    """User + system CPU time [s] of the process this runs in (a Dask worker)."""
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF)
    return own.ru_utime + own.ru_stime


def _workers_cpu(client: object) -> float:
    """The CPU time [s] of every Dask worker process of ``client``'s cluster, summed."""
    return float(sum(client.run(_worker_cpu).values()))  # type: ignore[attr-defined]


def _cpu() -> float:
    """User + system CPU time [s] of this process and its ended children."""
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


if __name__ == "__main__":
    main()
