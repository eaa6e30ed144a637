"""Calibration in service follows wear: a tyre's life compressed into a few drives.

Run: ``.venv/bin/python benchmarks/rig_free_drift.py [--n 3] [--minutes 2] [--jobs 2]``,
or ``… --wear [--n 8] [--minutes 10]`` for the rig model of the new tyre on the worn one.

For each of ``--n`` held-out worlds (the size prior's ``held_out_seeds``,
from the 11th on, so not the worlds of ``rig_free.py``'s default run), a
vehicle on four tyres of the world drives :data:`TREADS` — the tread depth
falling from new to the legal limit, one drive of ``--minutes`` at each (the
wear of some 50 000 km compressed into a few drives). Three ways to keep the
models:

- **frozen**: the size prior refined in service (mass known ±2 %) on the
  first drive, then kept;
- **followed**: refined again on every drive, each time from the previous
  drive's refined models, their ``load_bias`` widened by :data:`DRIFT` per
  drive (the process noise of a Kalman filter over the calibration: wear
  moves the tyre between drives), with the same mass;
- **prior**: the size prior alone.

Each is judged, after each drive, on a separate one-minute drive at that
tread depth: the tracked load's mean absolute error [%] over the four wheels,
and the tracked tread depth's error [mm] (``contact_length_tread``).

``--wear``: for each of the first ``--n`` held-out worlds, each wheel's tyre
is calibrated on a rig twice, new (:data:`NEW` mm of tread, every condition of
the ``quick`` design at that depth) and worn (:data:`WORN` mm), each wheel
with its own sensor unit (``deflection_rls``, ``contact_length_rls``,
``lateral_mlr``: one tread depth fits no tread term). The vehicle then
drives on the worn tyres: the new tyre's rig models, refined in service on
``--minutes`` of that driving (mass known ±2 %, and unknown; and mass known
with the models' stated drift :data:`WEAR_DRIFT`, the wear's, which a rig
model of the new tyre does not know it has; and that drift with the mass known
±0.2 %, :data:`SCALES_SIGMA`, as corner-weight scales give it), against a
fresh rig model of the worn tyre, all judged on a separate one-minute drive
on the worn tyres (as ``rig_free.py``). The gap is the refined model's load
error minus the fresh rig model's, in percentage points, per world.
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

#: Tread depth of each drive [mm].
TREADS = (8.0, 6.5, 5.0, 3.5, 2.0)
#: Widening of a refined model's relative load bias σ from one drive to the next [-].
DRIFT = 0.01
MASS_SIGMA = 0.02
WARMUP = 10
#: Tread depth of the new and of the worn tyre in ``--wear`` [mm].
NEW, WORN = 8.0, 3.0
#: ``--wear``'s stated drift of the new tyre's models (``refine(drift=…)``): the
#: peak deflection's sensitivity to the tread over a tyre's life, about 2 % from
#: new to the limit (:class:`~smarttire.estimators.paper.DeflectionTread`).
WEAR_DRIFT = 0.02
#: ``--wear``'s mass known as corner-weight scales give it (±0.2 %), beside the ±2 %.
SCALES_SIGMA = 0.002
WEAR_METHODS = "deflection_rls,contact_length_rls,lateral_mlr"


def _errors(models: dict[str, Any], data: dict[str, Any]) -> tuple[float, float]:
    from rig_free import table
    from smarttire.estimators.runner import ModelRunner

    load, tread = [], []
    for w, m in models.items():
        t = table(m, data[w])
        est, truth = t["load"].to_numpy(), t["load_truth"].to_numpy()
        ok = np.isfinite(est) & np.isfinite(truth) & (np.arange(est.size) >= WARMUP)
        load.append(100.0 * float(np.mean(np.abs(est[ok] / truth[ok] - 1.0))))
        out = ModelRunner(m).process(data[w])
        td, tt = np.asarray(out["tread_depth"]), data[w].column("tread_depth")
        ok = np.isfinite(td) & np.isfinite(tt) & (np.arange(td.size) >= WARMUP)
        tread.append(float(np.sqrt(np.mean((td[ok] - tt[ok]) ** 2))) if ok.any() else np.nan)
    return float(np.mean(load)), float(np.nanmean(tread))


def run_world(seed: int, minutes: float) -> list[dict[str, Any]]:
    import rig_free
    from smarttire.in_service import refined_model
    from smarttire.prior import prior_model
    from smarttire.simulate.vehicle import WHEELS, draw_vehicle
    from smarttire.simulate.world import draw_world

    world = draw_world(seed)
    vehicle = draw_vehicle(np.random.default_rng([int(seed), 0xCA2]))
    mass = rig_free.given_mass(seed, vehicle.mass, MASS_SIGMA)
    prior = {w: prior_model(world.tire.size, world.drive.pressure) for w in WHEELS}
    frozen: dict[str, Any] | None = None
    followed = prior
    rows = []
    for k, tread in enumerate(TREADS):
        worn = replace(world, drive=replace(world.drive, tread_depth=tread))
        calib = rig_free.drive_data(worn, vehicle, 60.0 * minutes, seed * 10 + k)
        evaluation = rig_free.drive_data(worn, vehicle, 60.0, seed * 10 + k + 5_000_000)
        starts = followed if k == 0 else {
            w: _widened(m, DRIFT) for w, m in followed.items()}
        res, used = rig_free.refine_chosen(
            {w: rig_free.table(starts[w], calib[w]) for w in WHEELS}, starts, mass,
            vehicle.wheelbase)
        followed = {w: refined_model(used[w], res.wheels[w]) for w in WHEELS}
        if frozen is None:
            frozen = followed
        row: dict[str, Any] = {"seed": seed, "size": world.tire.size, "drive": k + 1,
                               "tread_depth": tread}
        for label, models in (("prior", prior), ("frozen", frozen), ("followed", followed)):
            row[f"{label}_load"], row[f"{label}_tread"] = _errors(models, evaluation)
        row["followed_gain"] = float(np.mean([r.gain for r in res.wheels.values()]))
        rows.append(row)
    return rows


def rig_at(world: Any, tread: float, salt: int) -> dict[str, Any]:
    """Each wheel's rig model of the world's tyre at one tread depth, with its own unit."""
    from smarttire.pipeline import calibrate
    from smarttire.simulate.campaign import campaign_design
    from smarttire.simulate.conditions import simulate_condition
    from smarttire.simulate.vehicle import WHEELS, wheel_sensor

    design = campaign_design("quick", world.seeds["campaign"] + salt)
    out = {}
    for k, w in enumerate(WHEELS):
        sensor = wheel_sensor(world, w)
        recs = [simulate_condition(
            r["load"], r["pressure"], tread, r["slip_angle"], r["speed"],
            int(r["n_revolutions"]), sample_rate=world.sample_rate, tire=world.tire,
            sensor=sensor, seed=int(r["seed"]) + k, temperature=world.rig.temperature)
            for r in design.to_dict("records")]
        out[w] = calibrate(recs, methods=WEAR_METHODS)
    return out


def run_wear(seed: int, minutes: float, cache: Any = None) -> dict[str, Any]:
    """One world of ``--wear`` (module docstring)."""
    import rig_free

    rig_free.CACHE = cache
    from smarttire.in_service import refined_model
    from smarttire.simulate.vehicle import WHEELS, draw_vehicle
    from smarttire.simulate.world import draw_world

    world = draw_world(seed)
    vehicle = draw_vehicle(np.random.default_rng([int(seed), 0xCA2]))
    mass = rig_free.given_mass(seed, vehicle.mass, MASS_SIGMA)
    scales = rig_free.given_mass(seed, vehicle.mass, SCALES_SIGMA, rig_free.SCALES_SALT)
    new = rig_at(world, NEW, 0)
    fresh = rig_at(world, WORN, 7)
    worn = replace(world, drive=replace(world.drive, tread_depth=WORN))
    calib = rig_free.drive_data(worn, vehicle, 60.0 * minutes, seed)
    evaluation = rig_free.drive_data(worn, vehicle, 60.0, seed + 7_000_000)
    row: dict[str, Any] = {"seed": seed, "size": world.tire.size,
                           "sample_rate": world.sample_rate}
    row["new_rig"] = rig_free.load_error(new, evaluation)
    row["fresh_rig"] = rig_free.load_error(fresh, evaluation)
    tabs = {w: rig_free.table(new[w], calib[w]) for w in WHEELS}
    for label, given, drift, fit in (("refined_mass", mass, 0.0, False),
                                     ("refined_nomass", None, 0.0, False),
                                     ("refined_drift", mass, WEAR_DRIFT, False),
                                     ("refined_auto", mass, 0.0, True),
                                     ("refined_scales_drift", scales, WEAR_DRIFT, False)):
        res, used = rig_free.refine_chosen(tabs, new, given, vehicle.wheelbase, drift=drift,
                                           fit_drift=fit)
        row[label] = rig_free.load_error(
            {w: refined_model(used[w], res.wheels[w]) for w in WHEELS}, evaluation)
        row[f"{label}_gap"] = row[label] - row["fresh_rig"]
    row["new_rig_gap"] = row["new_rig"] - row["fresh_rig"]
    return row


def wear_report(frame: pd.DataFrame, minutes: float) -> list[str]:
    lines = [f"{len(frame)} held-out worlds (seeds {', '.join(map(str, frame['seed']))}): "
             f"rig models of the new tyre ({NEW:g} mm) on the tyre worn to {WORN:g} mm, "
             f"refined on {minutes:g} min in service, against a fresh rig model of the worn "
             "tyre; judged on a separate 60 s drive", "",
             "| model on the worn tyre | load error median / 95th / worst [%] | gap to the "
             "fresh rig model median / 95th / worst [points] |", "|---|---|---|"]

    def cell(col: str) -> str:
        x = frame[col].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        return (f"{np.median(x):.2f} / {np.percentile(x, 95):.2f} / {x.max():.2f}"
                if x.size else "")

    for key, label in (("fresh_rig", "fresh rig model of the worn tyre"),
                       ("new_rig", "rig model of the new tyre, as it was"),
                       ("refined_mass", f"new rig model + {minutes:g} min in service, mass ±2 %"),
                       ("refined_nomass", f"new rig model + {minutes:g} min in service, "
                                          "mass unknown"),
                       ("refined_drift", f"new rig model + {minutes:g} min in service, mass "
                                         f"±2 %, stated drift {100 * WEAR_DRIFT:g} %"),
                       ("refined_auto", f"new rig model + {minutes:g} min in service, mass "
                                        "±2 %, drift from the weight (--drift auto)"),
                       ("refined_scales_drift", f"new rig model + {minutes:g} min in service, "
                                                "mass ±0.2 % (corner-weight scales), stated "
                                                f"drift {100 * WEAR_DRIFT:g} %")):
        gap = cell(f"{key}_gap") if f"{key}_gap" in frame else ""
        lines.append(f"| {label} | {cell(key)} | {gap} |")
    return lines


def _widened(model: Any, drift: float) -> Any:
    from copy import deepcopy

    from smarttire.estimators.model import CalibratedModel

    new = CalibratedModel.from_dict(deepcopy(model.to_dict()))
    bias = float(np.hypot(new.tracking.load_bias, drift))
    new.tracking = replace(new.tracking, load_bias=min(bias, 1.0))
    return new


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=3)
    parser.add_argument("--minutes", type=float, default=2.0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--cache", type=Path, default=None,
                        help="As rig_free.py's: keep the simulated drives for a later run.")
    parser.add_argument("--wear", action="store_true",
                        help="The new tyre's rig model on the worn tyre, refined in service, "
                             "against a fresh rig model (the first --n held-out worlds).")
    args = parser.parse_args(argv)
    from smarttire.prior import load_prior

    if args.wear:
        wear_seeds = load_prior().held_out_seeds[:args.n]
        t0 = time.time()
        with ProcessPoolExecutor(args.jobs) as pool:
            rows = list(pool.map(run_wear, wear_seeds, [args.minutes] * len(wear_seeds),
                                 [args.cache] * len(wear_seeds)))
        frame = pd.DataFrame(rows)
        print("\n".join(wear_report(frame, args.minutes)))
        print(frame.round(3).to_string(index=False))
        print(f"ran {time.time() - t0:.0f} s")
        return 0

    seeds = load_prior().held_out_seeds[10:10 + args.n]
    start = time.time()
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(pool.map(run_world, seeds, [args.minutes] * len(seeds)))
    frame = pd.DataFrame([r for rows in results for r in rows])
    mean = frame.groupby("drive").agg({c: "mean" for c in frame.columns
                                       if c not in ("seed", "size", "drive")})
    print(f"{len(seeds)} held-out worlds (seeds {', '.join(map(str, seeds))}), "
          f"{args.minutes:g} min per drive; mean over worlds")
    print("| drive | tread [mm] | load error prior / frozen / followed [%] | "
          "tread error prior / frozen / followed [mm] | followed mean gain |")
    print("|---|---|---|---|---|")
    for drive, r in mean.iterrows():
        print(f"| {drive} | {r['tread_depth']:.1f} | {r['prior_load']:.2f} / "
              f"{r['frozen_load']:.2f} / {r['followed_load']:.2f} | {r['prior_tread']:.2f} / "
              f"{r['frozen_tread']:.2f} / {r['followed_tread']:.2f} | "
              f"{r['followed_gain']:.4f} |")
    print(f"ran {time.time() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, __import__("os").path.dirname(__file__))
    sys.exit(main())
