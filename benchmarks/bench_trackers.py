"""Speed of the per-revolution trackers: the package's code against its frozen reference.

Run: ``.venv/bin/python benchmarks/bench_trackers.py [--minutes 2] [--repeat 9]
[--block 100] [--drive FILE --model FILE]``

The runner's tracking loop is what runs once per revolution in Python: the
multiple-model tracker of the load and the runner's loop around it (fallback
offsets, innovation correlation, the coupled tread depth Kalman tracker), in
``ModelRunner._track_load_tread``, and the contact length's multiple-model
tracker (``contact_tracker.run``). ``tests/estimators/_reference_imm.py`` keeps
that code as it was before it was written out for speed; this times both on
the same inputs in the same run:

- the inputs: a drive simulated with ``--scenario`` for ``--minutes`` (or the
  recording ``--drive``), through the front end and the chosen methods of a
  model calibrated on the simulator's small campaign (or ``--model``), cut
  into blocks of ``--block`` revolutions as a stream or ``smarttire
  estimate`` would give them;
- **loop**: both trackers and the runner's loop over every block, from a
  fresh runner (reference: ``ReferenceRunner``; new: ``ModelRunner``);
- **load / contact / tread**: each tracker alone, replaying the calls it got
  in the loop.

Each figure is the median over ``--repeat`` runs of the CPU time
(``time.process_time``) per revolution, old and new interleaved and
alternating which goes first (the machine may be shared: CPU time, and a
ratio in one run, are what compare). The two must agree bit for bit: the
largest relative difference of the loop's columns is printed and must be 0.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from smarttire.estimators.model import CalibratedModel
from smarttire.estimators.multiple_model import make_tracker
from smarttire.estimators.runner import ModelRunner
from smarttire.estimators.tracking import KalmanTracker
from smarttire.features import front_end, has_flag, sound_revolutions
from smarttire.flags import FLAG_SPIKE

ROOT = Path(__file__).resolve().parents[1]


def reference() -> Any:
    """The frozen copy of the old code (``tests/estimators/_reference_imm.py``)."""
    sys.path.insert(0, str(ROOT))
    return importlib.import_module("tests.estimators._reference_imm")


def model_and_data(args: argparse.Namespace) -> tuple[CalibratedModel, Any]:
    if args.model:
        model = CalibratedModel.load(args.model)
    else:
        from smarttire.pipeline import calibrate
        from smarttire.simulate import write_campaign

        with tempfile.TemporaryDirectory() as folder:
            write_campaign(folder, seed=0, design="small")
            model = calibrate([folder])
    if args.drive:
        from smarttire.io import read

        rec = read(args.drive)
    else:
        from smarttire.simulate import simulate_drive

        rec = simulate_drive(args.scenario, seed=args.seed, duration=60.0 * args.minutes)
    return model, front_end(rec, model.features, model.window, model.rolling_circumference)


def block_inputs(model: CalibratedModel, data: Any, block: int) -> list[tuple[Any, ...]]:
    """Per block, what ``ModelRunner.process`` hands the trackers."""
    scratch = ModelRunner(model)
    out = []
    for lo in range(0, len(data), block):
        part = data.take(np.arange(lo, min(lo + block, len(data))))
        flags = part.flags()
        time_ = part.column("time")
        dt = scratch._dt(time_, part.column("period"))
        if np.isfinite(time_[-1]):
            scratch._last_time = float(time_[-1])
        valid = sound_revolutions(flags) & ~has_flag(flags, (FLAG_SPIKE,))
        load_m = scratch._measure("load", part)
        fallbacks = scratch._fallback_measurements(part) if load_m is not None else []
        contact = scratch._measure("load_contact_length", part)
        out.append((load_m, scratch._measure("tread_depth", part), dt, valid, fallbacks,
                    None if contact is None else contact.value))
    return out


def loop(runner: ModelRunner, blocks: list[tuple[Any, ...]]) -> list[Any]:
    results = []
    for load_m, tread_m, dt, valid, fallbacks, contact in blocks:
        tracked = runner._track_load_tread(load_m, tread_m, dt, valid, fallbacks)
        run = None
        if contact is not None:
            run = runner.contact_tracker.run(contact, dt, None, valid & np.isfinite(contact))
        results.append((tracked, run))
    return results


def largest_difference(old: list[Any], new: list[Any]) -> float:
    """Largest relative difference of the loop's numbers (inf where NaN differs)."""
    worst = 0.0
    for (t_old, c_old), (t_new, c_new) in zip(old, new, strict=True):
        pairs = [(t_old["columns"][k], t_new["columns"][k]) for k in t_old["columns"]]
        pairs += [(t_old[k], t_new[k]) for k in ("gated", "fallback")]
        if c_old is not None:
            pairs += [(getattr(c_old, k), getattr(c_new, k))
                      for k in ("value", "std", "measurement_std", "innovation", "gated", "step")]
        for a, b in pairs:
            a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
            if not np.array_equal(np.isnan(a), np.isnan(b)):
                return np.inf
            ok = ~np.isnan(a)
            scale = np.maximum(np.abs(a[ok]), np.finfo(float).tiny)
            worst = max(worst, float(np.max(np.abs(a[ok] - b[ok]) / scale, initial=0.0)))
    return worst


def timed(pairs: list[tuple[Callable[[], Any], Callable[[], Any]]], repeat: int) -> list[tuple[
        float, float]]:
    """Median CPU seconds of each (old, new) pair, interleaved, alternating the order."""
    times: list[tuple[list[float], list[float]]] = [([], []) for _ in pairs]
    for i in range(repeat):
        for (old, new), (t_old, t_new) in zip(pairs, times, strict=True):
            order = ((old, t_old), (new, t_new)) if i % 2 == 0 else ((new, t_new), (old, t_old))
            for f, acc in order:
                t0 = time.process_time()
                f()
                acc.append(time.process_time() - t0)
    return [(statistics.median(a), statistics.median(b)) for a, b in times]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=2.0)
    parser.add_argument("--scenario", default="mixed")
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=9)
    parser.add_argument("--block", type=int, default=100, help="revolutions per block")
    parser.add_argument("--drive", help="a recording instead of a simulated drive")
    parser.add_argument("--model", help="a model file instead of the small campaign's")
    args = parser.parse_args(argv)
    ref = reference()

    model, data = model_and_data(args)
    blocks = block_inputs(model, data, args.block)
    n = len(data)

    # The calls each tracker gets in the reference loop, to replay them alone.
    calls: dict[str, list[tuple[Any, ...]]] = {"load": [], "contact": [], "tread": []}
    recorder = ref.ReferenceRunner(model)
    for name in calls:
        tracker = getattr(recorder, f"{name}_tracker")

        def record(z: Any, dt: Any, r: Any, valid: Any, _step: Any = tracker._update,
                   _calls: list[tuple[Any, ...]] = calls[name]) -> Any:
            _calls.append((z, dt, r, valid))
            return _step(z, dt, r, valid)

        tracker._update = record
    old_results = loop(recorder, blocks)
    difference = largest_difference(old_results, loop(ModelRunner(model), blocks))

    load_s = model.tracking.load
    contact_s = replace(load_s, measurement_noise=None)
    tread_s = ModelRunner(model)._tread_settings
    makers = {
        "load": (lambda: ref.make_tracker(load_s), lambda: make_tracker(load_s)),
        "contact": (lambda: ref.make_tracker(contact_s), lambda: make_tracker(contact_s)),
        "tread": (lambda: ref.KalmanTracker(tread_s), lambda: KalmanTracker(tread_s)),
    }

    def replay(make: Callable[[], Any], name: str) -> Callable[[], Any]:
        def run() -> None:
            step = make()._update
            for c in calls[name]:
                step(*c)
        return run

    pairs = [(lambda: loop(ref.ReferenceRunner(model), blocks),
              lambda: loop(ModelRunner(model), blocks))]
    pairs += [(replay(old, name), replay(new, name)) for name, (old, new) in makers.items()]
    results = timed(pairs, args.repeat)

    print(f"{n} revolutions in {len(blocks)} blocks; {args.repeat} repeats, median CPU time"
          " (time.process_time), old and new interleaved")
    print(f"{'':>22} {'old µs/rev':>11} {'new µs/rev':>11} {'old/new':>8}")
    labels = ["loop (all trackers)", "load tracker", "contact tracker", "tread tracker"]
    counts = [n, *(len(calls[name]) for name in makers)]
    for label, count, (t_old, t_new) in zip(labels, counts, results, strict=True):
        if count:
            print(f"{label:>22} {t_old / count * 1e6:11.1f} {t_new / count * 1e6:11.1f} "
                  f"{t_old / t_new:8.2f}")
    print(f"largest relative difference of the loop's numbers: {difference:.3g}")


if __name__ == "__main__":
    main()
