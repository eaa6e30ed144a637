"""Batch throughput: 1 worker, 2 local processes, a 2-worker Dask LocalCluster.

Run: ``.venv/bin/python benchmarks/bench_batch.py [--recordings 16] [--minutes 5]
[--repeat 2] [--file DRIVE.parquet] [--dask-defaults]``

The fleet is ``--recordings`` copies of one drive (``--file``, or a simulated
``straight`` drive of ``--minutes``, written once into ``--workdir``): copies,
so that every task does the same work and the ratios measure the batch, not
the data. A model is calibrated on the simulator's small campaign. Then
:func:`smarttire.batch.run_batch` runs the fleet with each configuration, the
configurations interleaved ``--repeat`` times (the order alternating), each
run as ``smarttire batch`` would: 1 worker (in this process), ``--workers 2``
(local processes), and a Dask cluster of 2 single-threaded worker processes
from :func:`smarttire.batch.local_cluster`; with ``--dask-defaults`` also a
``LocalCluster`` of 2 single-threaded workers with Dask's own settings (what
``local_cluster``'s :data:`~smarttire.batch.LOCAL_CLUSTER_CONFIG` saves).
Each cluster is started before its run and has run a one-recording batch
(its workers have imported the pipeline, as in a cluster that serves many
batches); neither is timed, and it is closed after the run, so that no
cluster's chores run during the other runs.

Printed: the median wall time of each, the real-time factor (seconds of
signal / wall second), the speed-up over 1 worker, and the CPU time [s]
(user + system) of all the run's processes: for the local runs this process
and its worker processes (``getrusage``); for the Dask runs this process
(which holds the cluster's scheduler and nannies, and the client) and each
Dask worker process (asked of the workers themselves, ``client.run``, before
and after), and in brackets the part beside the tasks: this process's
(the batch's own work: the index, the combined table; and a cluster's
scheduler and nannies) and the Dask workers' beside their task threads (read
in /proc); a local worker's start-up is in its tasks' part. On a machine
that other jobs keep busy the wall ratios say little, while the CPU time
shows what a second worker costs (equal CPU time: no overhead, so the
speed-up on free cores is the number of workers, less the serial part; CPU
time above the 1-worker run's: start-up, imports, chores of the cluster, or
threads that spin). No number is asserted: this is a measurement (the load
average is printed before and after).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import statistics
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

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
    parser.add_argument("--dask-defaults", action="store_true",
                        help="also a LocalCluster with Dask's own settings")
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
    if not args.no_dask:
        runs.append(("Dask local_cluster, 2 workers", {"cluster": "smarttire"}))
        if args.dask_defaults:
            runs.append(("Dask defaults, 2 workers", {"cluster": "defaults"}))
    walls: dict[str, list[float]] = {name: [] for name, _ in runs}
    cpus: dict[str, list[float]] = {name: [] for name, _ in runs}
    own: dict[str, list[float]] = {name: [] for name, _ in runs}
    for r in range(args.repeat):
        order = runs if r % 2 == 0 else runs[::-1]
        for name, options in order:
            out = args.workdir / "out"
            shutil.rmtree(out, ignore_errors=True)
            with _cluster(options.get("cluster"), first, model, args.workdir) as (client, where):
                kwargs = dict(options) if client is None else {"scheduler": where}
                w0 = _workers_cpu(client) if client is not None else (0.0, 0.0)
                c0, s0 = _cpu(), _cpu(children=False)
                t0 = time.perf_counter()
                result = run_batch([fleet], model, out, **kwargs)  # type: ignore[arg-type]
                walls[name].append(time.perf_counter() - t0)
                here, alone = _cpu() - c0, _cpu(children=False) - s0
                # Dask's workers are not our children: they say their own CPU time.
                w1 = _workers_cpu(client) if client is not None else (0.0, 0.0)
            cpus[name].append(here + w1[0] - w0[0])
            # beside the tasks: this process's CPU time (the batch's own work, and a
            # cluster's scheduler and nannies), and the Dask workers' beside their tasks
            own[name].append(alone + (w1[0] - w0[0]) - (w1[1] - w0[1]))
            bad = [f for f in result.failed]
            beside = (f", beside the tasks {own[name][-1]:.2f} s"
                      if name != "1 worker" else "")
            print(f"  {name:<30} {walls[name][-1]:7.2f} s  CPU {cpus[name][-1]:6.2f} s{beside} "
                  f"({result.n_revolutions} revolutions{', FAILED ' + bad[0] if bad else ''})",
                  flush=True)
    base = statistics.median(walls["1 worker"])
    print(f"\nmedian of {args.repeat}, load average after {os.getloadavg()[0]:.2f}:")
    for name, got in walls.items():
        wall = statistics.median(got)
        part = (f" (beside the tasks {statistics.median(own[name]):5.2f} s)"
                if name != "1 worker" else "")
        print(f"{name:<30} {wall:7.2f} s  {signal / wall:7.0f} x real time  "
              f"{base / wall:5.2f} x 1 worker  CPU {statistics.median(cpus[name]):6.2f} s{part}")


@contextlib.contextmanager
def _cluster(kind: object, first: Path, model: Path,
             workdir: Path) -> Iterator[tuple[Any, str]]:
    """A client of a new 2-worker cluster (``kind`` "smarttire" or "defaults") that has
    run a one-recording batch, and its scheduler's address, closed on exit;
    ``(None, "")`` for no cluster."""
    if kind is None:
        yield None, ""
        return
    from dask.distributed import Client, LocalCluster

    from smarttire.batch import local_cluster, run_batch

    if kind == "smarttire":
        cluster = local_cluster(2)
    else:
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=None)
    try:
        with Client(cluster) as client:  # to ask the workers their CPU time
            warm = workdir / "warm-up"
            run_batch([first], model, warm, scheduler=cluster.scheduler_address)
            shutil.rmtree(warm, ignore_errors=True)
            yield client, cluster.scheduler_address
    finally:
        cluster.close()


def _worker_cpu() -> tuple[float, float]:
    """User + system CPU time [s] of the process this runs in (a Dask worker), and of
    its task threads (Dask's executor threads; NaN where /proc does not say)."""
    import resource
    import threading

    own = resource.getrusage(resource.RUSAGE_SELF)
    tasks = 0.0
    try:
        tick = os.sysconf("SC_CLK_TCK")
        for thread in threading.enumerate():
            if "Dask-Default-Threads" in thread.name and thread.native_id is not None:
                with open(f"/proc/self/task/{thread.native_id}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                tasks += (int(fields[11]) + int(fields[12])) / tick  # utime, stime
    except (OSError, ValueError, AttributeError):
        tasks = float("nan")
    return own.ru_utime + own.ru_stime, tasks


def _workers_cpu(client: Any) -> tuple[float, float]:
    """The CPU time [s] of every Dask worker process of ``client``'s cluster, and of
    their task threads, summed."""
    got = client.run(_worker_cpu).values()
    return float(sum(g[0] for g in got)), float(sum(g[1] for g in got))


def _cpu(children: bool = True) -> float:
    """User + system CPU time [s] of this process and (``children``) its ended children."""
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF)
    total = own.ru_utime + own.ru_stime
    if children:
        ended = resource.getrusage(resource.RUSAGE_CHILDREN)
        total += ended.ru_utime + ended.ru_stime
    return total


if __name__ == "__main__":
    main()
