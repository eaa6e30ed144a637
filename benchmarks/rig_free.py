"""A tyre without a rig: load error over held-out worlds, rig against size prior against
the prior refined in service.

Run: ``.venv/bin/python benchmarks/rig_free.py [--n 8] [--minutes 10] [--jobs 2] [--out DIR]``

For each of the first ``--n`` worlds the size prior was *not* fitted on (its
``held_out_seeds``, :mod:`smarttire.prior`), a vehicle is drawn
(:func:`~smarttire.simulate.vehicle.draw_vehicle`, from the world's seed as
``smarttire simulate vehicle`` does) on four tyres of the world, each with its
own sensor unit, and:

- **rig campaign**: each wheel's model calibrated on its tyre's ``quick`` rig
  campaign with its own unit (the paper's methods: ``deflection_rls``,
  ``deflection_tread``, ``contact_length_rls``, ``contact_length_tread``,
  ``lateral_mlr``; chosen by cross-validation);
- **size prior**: ``prior_model(size, pressure)``, no campaign;
- **prior + in service, mass known ±2 %**: the prior refined on ``--minutes``
  of four-wheel driving (:func:`~smarttire.simulate.vehicle.drive_profile`),
  given a mass drawn about the truth with σ 2 % (and told that σ);
- **prior + in service, mass unknown**; and, for comparison, the rig models
  refined with the mass known ±2 %.

Each model is judged on a separate one-minute drive of the same vehicle
(another profile and road): per wheel, the tracked load's mean absolute
error against the quasi-static truth after the first 10 revolutions; per
world, the mean over the four wheels. The table gives the median and the
95th percentile over worlds (with ``--n 8`` the 95th percentile is about the
worst world). The joint estimate's mass (mass known: its posterior) and CG
height and position (mass unknown) are set against the truth.

The calibration drive is simulated in one-minute pieces (the four wheels'
recordings of ten minutes would not fit in memory at 20 kHz); each piece's
revolutions go on with the clock.
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

WARMUP = 10
RIG_METHODS = "deflection_rls,deflection_tread,contact_length_rls,contact_length_tread,lateral_mlr"
PIECE = 60.0
EVAL_DURATION = 60.0
MASS_SIGMA = 0.02


def _profile_piece(profile: Any, start: float, duration: float) -> Any:
    from smarttire.simulate.vehicle import DriveProfile

    t = profile.time
    sel = (t >= start - 1e-9) & (t < start + duration + 0.02)
    return DriveProfile(t[sel] - start, profile.speed[sel], profile.ax[sel], profile.ay[sel])


def drive_data(world: Any, vehicle: Any, duration: float, seed: int) -> dict[str, Any]:
    """Each wheel's revolutions (features, labels, bus channels) over a drive."""
    from smarttire.features import RevolutionData, front_end
    from smarttire.in_service import bus_per_revolution
    from smarttire.simulate.vehicle import WHEELS, drive_profile, simulate_vehicle

    profile = drive_profile(duration, np.random.default_rng([seed, 0xD1]))
    parts: dict[str, list[Any]] = {w: [] for w in WHEELS}
    k = 0
    while k * PIECE < duration - 1e-9:
        start = k * PIECE
        length = min(PIECE, duration - start)
        recs = simulate_vehicle(world, vehicle, length, seed=seed * 1000 + k,
                                profile=_profile_piece(profile, start, length), start=start)
        for w, rec in recs.items():
            data = front_end(rec, window_channels=())
            bus = bus_per_revolution(rec, data.column("time"), data.column("period"))
            parts[w].append(data.with_columns(**bus))
        del recs
        k += 1
    return {w: RevolutionData.concat(p) for w, p in parts.items()}


def table(model: Any, data: Any) -> pd.DataFrame:
    """What ``estimate`` gives (the runner on the revolutions), with the bus and truth."""
    from smarttire.estimators.runner import ModelRunner
    from smarttire.in_service import BUS_CHANNELS

    out = ModelRunner(model).process(data)
    frame = pd.DataFrame({k: out[k] for k in ("time", "speed", "load", "load_revolution")})
    for name in (*BUS_CHANNELS, "load_truth"):
        source = "load" if name == "load_truth" else name
        frame[name] = data.column(source)
    return frame


def load_error(models: dict[str, Any], data: dict[str, Any]) -> float:
    errors = []
    for w, m in models.items():
        t = table(m, data[w])
        est, truth = t["load"].to_numpy(), t["load_truth"].to_numpy()
        ok = np.isfinite(est) & np.isfinite(truth) & (np.arange(est.size) >= WARMUP)
        errors.append(100.0 * float(np.mean(np.abs(est[ok] / truth[ok] - 1.0))))
    return float(np.mean(errors))


def run_world(seed: int, minutes: float) -> dict[str, Any]:
    from smarttire.in_service import refine, refined_model
    from smarttire.pipeline import calibrate
    from smarttire.prior import prior_model
    from smarttire.simulate.campaign import campaign_design
    from smarttire.simulate.conditions import simulate_condition
    from smarttire.simulate.vehicle import WHEELS, draw_vehicle, wheel_sensor
    from smarttire.simulate.world import draw_world

    start = time.time()
    world = draw_world(seed)
    vehicle = draw_vehicle(np.random.default_rng([int(seed), 0xCA2]))
    design = campaign_design("quick", world.seeds["campaign"])
    rig = {}
    for k, w in enumerate(WHEELS):
        sensor = wheel_sensor(world, w)
        recs = [simulate_condition(
            r["load"], r["pressure"], r["tread_depth"], r["slip_angle"], r["speed"],
            int(r["n_revolutions"]), sample_rate=world.sample_rate, tire=world.tire,
            sensor=sensor, seed=int(r["seed"]) + k, temperature=world.rig.temperature)
            for r in design.to_dict("records")]
        rig[w] = calibrate(recs, methods=RIG_METHODS)
    prior = {w: prior_model(world.tire.size, world.drive.pressure) for w in WHEELS}
    calib = drive_data(world, vehicle, 60.0 * minutes, seed)
    evaluation = drive_data(world, vehicle, EVAL_DURATION, seed + 7_000_000)

    rng = np.random.default_rng([seed, 0x3A55])
    given = (vehicle.mass * (1.0 + MASS_SIGMA * float(rng.standard_normal())),
             MASS_SIGMA * vehicle.mass)
    out: dict[str, Any] = {"seed": seed, "size": world.tire.size,
                           "sample_rate": world.sample_rate, "mass": vehicle.mass,
                           "cg_height": vehicle.cg_height, "cg_to_front": vehicle.cg_to_front,
                           "stiffness": world.factors.get("stiffness", float("nan"))}
    out["rig"] = load_error(rig, evaluation)
    out["prior"] = load_error(prior, evaluation)
    for label, starts, mass in (("prior_mass", prior, given), ("prior_nomass", prior, None),
                                ("rig_mass", rig, given)):
        tabs = {w: table(starts[w], calib[w]) for w in WHEELS}
        try:
            res = refine(tabs, starts, mass, vehicle.wheelbase)
        except Exception as exc:  # a world the refinement refuses is kept, with why
            out[label] = float("nan")
            out[f"{label}_error"] = str(exc)
            continue
        refined = {w: refined_model(starts[w], res.wheels[w]) for w in WHEELS}
        out[label] = load_error(refined, evaluation)
        out[f"{label}_mass"] = res.mass
        out[f"{label}_mass_observable"] = res.mass_observable
        out[f"{label}_cg_height"] = res.cg_height
        out[f"{label}_cg_to_front"] = res.cg_to_front
        out[f"{label}_bias_after"] = float(np.mean([r.bias_after for r in res.wheels.values()]))
    out["given_mass"] = given[0]
    out["seconds"] = time.time() - start
    return out


ROWS = (("rig", "rig campaign (quick design, each wheel's own unit)", "", ""),
        ("prior", "size prior only", "≤ 5", "≤ 8"),
        ("prior_mass", "prior + in service, mass known ±2 %", "≤ 2", "≤ 3"),
        ("prior_nomass", "prior + in service, mass unknown", "≤ 3", "≤ 5"),
        ("rig_mass", "rig + in service, mass known ±2 %", "", ""))


def report(frame: pd.DataFrame, minutes: float) -> list[str]:
    lines = [f"{len(frame)} held-out worlds (seeds {', '.join(map(str, frame['seed']))}), "
             f"{minutes:g} min of calibration driving, judged on a separate "
             f"{EVAL_DURATION:g} s drive", "",
             "| model | load error median [%] | 95th percentile [%] | worst [%] | target |",
             "|---|---|---|---|---|"]
    for key, label, t_med, t_p95 in ROWS:
        x = frame[key].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        target = f"{t_med} / {t_p95}" if t_med else ""
        if x.size:
            lines.append(f"| {label} | {np.median(x):.2f} | {np.percentile(x, 95):.2f} | "
                         f"{x.max():.2f} | {target} |")
    lines += ["", "| joint estimate | median abs error | 95th percentile | n |",
              "|---|---|---|---|"]

    def err(col: str, truth: str, rel: bool) -> None:
        if col not in frame:
            return
        e = frame[col].to_numpy(dtype=float) - frame[truth].to_numpy(dtype=float)
        if rel:
            e = 100.0 * e / frame[truth].to_numpy(dtype=float)
        e = np.abs(e[np.isfinite(e)])
        unit = "%" if rel else "m"
        if e.size:
            lines.append(f"| {col} vs {truth} | {np.median(e):.3g} {unit} | "
                         f"{np.percentile(e, 95):.3g} {unit} | {e.size} |")

    err("given_mass", "mass", True)
    err("prior_mass_mass", "mass", True)
    err("prior_nomass_cg_height", "cg_height", False)
    err("prior_mass_cg_height", "cg_height", False)
    err("prior_nomass_cg_to_front", "cg_to_front", False)
    if "prior_nomass_mass_observable" in frame:
        n = int((~frame["prior_nomass_mass_observable"].astype(bool)).sum())
        lines.append("")
        lines.append(f"mass unknown: reported unobservable in {n} of {len(frame)} worlds")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=8, help="Held-out worlds.")
    parser.add_argument("--minutes", type=float, default=10.0,
                        help="Calibration driving per world [min].")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None, help="Folder for rig_free.csv/.md.")
    args = parser.parse_args(argv)
    from smarttire.prior import load_prior

    seeds = load_prior().held_out_seeds[:args.n]
    start = time.time()
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(pool.map(run_world, seeds, [args.minutes] * len(seeds)))
    frame = pd.DataFrame(results)
    lines = report(frame, args.minutes)
    lines.append(f"\nran {time.time() - start:.0f} s ({args.jobs} processes)")
    print("\n".join(lines))
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        frame.to_csv(args.out / "rig_free.csv", index=False)
        (args.out / "rig_free.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
