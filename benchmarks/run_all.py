"""Run every benchmark in turn (``make bench``), each in its own process.

Run: ``.venv/bin/python benchmarks/run_all.py [--quick]``

``--quick`` shortens the long ones (fewer seeds, revolutions and minutes) for
a look in a few minutes; without it they run as their own defaults, which
take about half an hour on two cores (the 60-minute memory files dominate).
Benchmarks are measurements: nothing here is asserted, and CI does not run
them.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).parent

BENCHMARKS: list[tuple[str, list[str], list[str]]] = [
    # (script, full arguments, quick arguments)
    ("bench_pipeline.py", [], []),
    ("bench_simulate.py", [], []),
    ("bench_streaming.py", [], ["--revolutions", "1000"]),
    ("bench_batch.py", ["--minutes", "5"], ["--recordings", "4"]),
    ("bench_memory.py", [], ["--minutes", "2", "10"]),
    ("accuracy.py", ["--seeds", "3"], ["--seeds", "1"]),
    ("driving.py", [], ["--n", "2"]),
    ("input_errors.py", [], ["--n", "2"]),
    ("slip_regressors.py", [], []),
    ("compare_methods.py", [], []),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs")
    args = parser.parse_args()
    failed = []
    for script, full, quick in BENCHMARKS:
        argv = [sys.executable, str(HERE / script), *(quick if args.quick else full)]
        print(f"\n=== {script} {' '.join(argv[2:])}", flush=True)
        start = time.perf_counter()
        code = subprocess.call(argv)
        print(f"=== {script}: {time.perf_counter() - start:.0f} s"
              + ("" if code == 0 else f", exit status {code}"), flush=True)
        if code:
            failed.append(script)
    if failed:
        sys.exit(f"failed: {', '.join(failed)}")


if __name__ == "__main__":
    main()
