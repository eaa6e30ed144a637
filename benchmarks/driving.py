"""Driving as people do: stops, hard braking, an ABS-like wheel, a leak, on worlds never seen.

Run: ``.venv/bin/python benchmarks/driving.py [--n 6] [--first-seed 2000] [--jobs 2]
[--out DIR]``

The worlds benchmark (``worlds.py``) drives each world's six scenarios, which
never go below 30 km/h nor brake harder than the speed ramp does. A user's
drive has parking, traffic jams, emergency stops and ABS. For each of ``--n``
randomized worlds (:func:`smarttire.simulate.world.draw_world`: its tyre and
sensor part, at its sample rate) this calibrates on the world's ``quick`` rig
campaign and estimates the drives below, simulated with the world's tyre and
sensor (:func:`smarttire.simulate.engine.simulate_inputs`: no road, so the
error is the front end's and the tracker's, not the road's), at the world's
base load and pressure:

- ``steady 60 km/h`` and ``steady 90 km/h``: the yardsticks (the second where
  the brakings start);
- ``braking 0.3 g`` / ``0.6 g`` / ``0.9 g``: from 90 km/h to 20 km/h, then on;
- ``stop and go``: 55 km/h, 0.6 g down to 5 km/h, 2 s there, 0.3 g back;
- ``crawl 10 km/h``: slower than :func:`smarttire.revolutions.lowest_level`
  allows on any tyre here: no revolution should be made;
- ``ABS-like``: braking at 0.8 g from 70 to 20 km/h with the wheel's speed
  cycling ±10 % at 6 Hz, as an ABS valve makes it: the speed cycles within a
  revolution, which the angle grid (a steady change of speed within a
  revolution) does not follow;
- ``pressure leak``: the pressure falls 30 kPa over the drive (the pressure
  channel follows it);
- ``hot sensor``: the sensor warms by 60 °C over the drive.

Per drive: revolutions, the share with a load, the tracked ``load``'s mean
and largest absolute error after the first 10 revolutions [% of the truth],
and the flags raised. Writes ``driving.csv`` and ``driving.md`` (median and
worst over worlds) to ``--out`` (default ``benchmarks/results/driving``,
git-ignored). No number is asserted.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from smarttire.constants import KMH, G

WARMUP = 10


def _braking(decel_g: float, v0: float = 90 * KMH, v1: float = 20 * KMH
             ) -> Callable[[np.ndarray], np.ndarray]:
    def speed(t: np.ndarray) -> np.ndarray:
        return np.maximum(v0 - decel_g * G * np.clip(t - 3.0, 0.0, None), v1)
    return speed


def _stop_and_go(t: np.ndarray) -> np.ndarray:
    v0, low = 55 * KMH, 5 * KMH
    stop = 3.0 + (v0 - low) / (0.6 * G)
    v = np.where(t < 3.0, v0, np.maximum(v0 - 0.6 * G * (t - 3.0), low))
    return np.where(t > stop + 2.0, np.minimum(low + 0.3 * G * (t - stop - 2.0), v0), v)


def _abs_like(t: np.ndarray) -> np.ndarray:
    v = _braking(0.8, 70 * KMH, 20 * KMH)(t)
    cycling = (t > 3.0) & (v > 20 * KMH)
    return v * (1.0 + 0.1 * np.sin(2 * np.pi * 6.0 * t) * cycling)


#: name: (duration [s], speed profile, extra input profiles as functions of (t, base)).
DRIVES: dict[str, tuple[float, Callable[[np.ndarray], np.ndarray], dict[str, Any]]] = {
    "steady 60 km/h": (10.0, lambda t: np.full(t.size, 60 * KMH), {}),
    "steady 90 km/h": (10.0, lambda t: np.full(t.size, 90 * KMH), {}),
    "braking 0.3 g": (12.0, _braking(0.3), {}),
    "braking 0.6 g": (10.0, _braking(0.6), {}),
    "braking 0.9 g": (10.0, _braking(0.9), {}),
    "stop and go": (16.0, _stop_and_go, {}),
    "crawl 10 km/h": (8.0, lambda t: np.full(t.size, 10 * KMH), {}),
    "ABS-like": (10.0, _abs_like, {}),
    "pressure leak": (10.0, lambda t: np.full(t.size, 60 * KMH),
                      {"pressure": lambda t, base: base["pressure"] - 30.0 * t / t[-1]}),
    "hot sensor": (10.0, lambda t: np.full(t.size, 60 * KMH),
                   {"temperature": lambda t, base: base["temperature"] + 60.0 * t / t[-1]}),
}


def run_world(seed: int) -> list[dict[str, Any]]:
    """Calibrate on world ``seed``'s quick campaign and estimate every drive; never raises."""
    import warnings

    from smarttire.pipeline import calibrate, estimate
    from smarttire.simulate.campaign import write_campaign
    from smarttire.simulate.engine import simulate_inputs
    from smarttire.simulate.world import draw_world

    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    try:
        world = draw_world(seed)
        with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            write_campaign(Path(tmp) / "campaign", seed=world.seeds["campaign"],
                           design="quick", sample_rate=world.sample_rate, tire=world.tire,
                           sensor=world.sensor, progress=False,
                           temperature=world.rig.temperature)
            model = calibrate([Path(tmp) / "campaign"])
    except Exception as exc:  # a world that cannot be calibrated is kept, with why
        return [{"seed": seed, "drive": "(calibration)", "error": f"{type(exc).__name__}: {exc}"}]
    base = {"load": world.drive.load, "pressure": world.drive.pressure,
            "tread_depth": world.drive.tread_depth, "temperature": world.drive.temperature}
    fs = world.sample_rate
    for k, (name, (duration, speed, extra)) in enumerate(DRIVES.items()):
        row: dict[str, Any] = {"seed": seed, "drive": name, "size": world.tire.size,
                               "sample_rate": fs}
        try:
            t = np.arange(int(duration * fs)) / fs
            inputs = {"load": np.full(t.size, base["load"]),
                      "pressure": np.full(t.size, base["pressure"]),
                      "tread_depth": np.full(t.size, base["tread_depth"]),
                      "speed": speed(t), "slip_angle": np.zeros(t.size),
                      "temperature": np.full(t.size, base["temperature"])}
            for key, fn in extra.items():
                inputs[key] = fn(t, base)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                rec = simulate_inputs(t, inputs, sample_rate=fs, tire=world.tire,
                                      sensor=world.sensor,
                                      rng=np.random.default_rng([seed, k]))
                table = estimate(rec, model).table
            row["revolutions"] = len(table)
            if len(table):
                load = table["load"].to_numpy(dtype=float)
                truth = np.interp(table["time"].to_numpy(dtype=float), t, inputs["load"])
                err = 100.0 * np.abs(load / truth - 1.0)[WARMUP:]
                row["with_load"] = float(np.mean(np.isfinite(table["load_revolution"])))
                row["error_mean"] = float(np.nanmean(err)) if np.isfinite(err).any() else math.nan
                row["error_max"] = float(np.nanmax(err)) if np.isfinite(err).any() else math.nan
                flags = table["flags"].fillna("").astype(str)
                counts = flags[flags != ""].str.split(",").explode().value_counts()
                row["flags"] = " ".join(f"{f}:{c}" for f, c in counts.items())
        except Exception as exc:
            row["error"] = f"{type(exc).__name__}: {exc}"
        rows.append(row)
    rows[-1]["seconds"] = time.perf_counter() - t0
    return rows


def markdown(frame: pd.DataFrame) -> str:
    worlds = sorted(frame["seed"].unique())
    lines = [f"# Driving as people do: {len(worlds)} worlds (seeds "
             f"{', '.join(str(s) for s in worlds)})", "",
             "Tracked load against the truth after the first 10 revolutions; "
             "median and worst over worlds.", "",
             "| drive | revolutions (median) | share with a load (median) | mean error [%] "
             "median / worst | largest error [%] median / worst | flags raised (all worlds) |",
             "|---|---:|---:|---:|---:|---|"]
    for name in DRIVES:
        d = frame[frame["drive"] == name]
        if d.empty:
            continue

        def med_worst(col: str, frame: pd.DataFrame = d) -> str:
            x = pd.to_numeric(frame.get(col), errors="coerce").dropna()
            return f"{x.median():.2f} / {x.max():.2f}" if len(x) else "–"

        revs = pd.to_numeric(d.get("revolutions"), errors="coerce")
        share = pd.to_numeric(d.get("with_load"), errors="coerce")
        flags: dict[str, int] = {}
        for text in d.get("flags", pd.Series(dtype=str)).dropna():
            for item in str(text).split():
                f, c = item.rsplit(":", 1)
                flags[f] = flags.get(f, 0) + int(c)
        errors = d.get("error", pd.Series(dtype=str)).dropna()
        note = f"; {len(errors)} failed: {errors.iloc[0][:60]}" if len(errors) else ""
        lines.append(f"| {name} | {revs.median():.0f} | "
                     f"{share.median():.2f} | {med_worst('error_mean')} | "
                     f"{med_worst('error_max')} | "
                     f"{', '.join(f'{k} {v}' for k, v in flags.items()) or '–'}{note} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=6, help="worlds")
    parser.add_argument("--first-seed", type=int, default=2000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/driving"))
    args = parser.parse_args()
    seeds = list(range(args.first_seed, args.first_seed + args.n))
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for got in pool.map(run_world, seeds):
            rows.extend(got)
            print(f"world {got[0]['seed']} done", file=sys.stderr, flush=True)
    frame = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(args.out / "driving.csv", index=False)
    text = markdown(frame)
    (args.out / "driving.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
