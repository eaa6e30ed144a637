"""Simulator throughput: samples per second on one core (run on demand).

    .venv/bin/python benchmarks/bench_simulate.py
"""

from __future__ import annotations

import time

from smarttire.simulate import simulate_condition, simulate_drive


def _rate(fn) -> tuple[float, int]:  # type: ignore[no-untyped-def]
    fn()  # warm up
    best = 0.0
    n = 0
    for _ in range(3):
        t0 = time.perf_counter()
        rec = fn()
        dt = time.perf_counter() - t0
        n = rec.n_samples
        best = max(best, n / dt)
    return best, n


def main() -> None:
    cases = {
        "condition 60 km/h, 200 rev": lambda: simulate_condition(5000, 220, speed=16.7,
                                                                 n_revolutions=200),
        "condition 100 km/h, 200 rev": lambda: simulate_condition(5000, 220, speed=27.8,
                                                                  n_revolutions=200),
        **{f"drive {s}, 60 s": (lambda s=s: simulate_drive(s, duration=60.0))
           for s in ("straight", "load-steps", "slip-sweep", "mixed")},
    }
    for name, fn in cases.items():
        rate, n = _rate(fn)
        print(f"{name:32s} {n:>9d} samples  {rate / 1e6:6.2f} M samples/s")


if __name__ == "__main__":
    main()
