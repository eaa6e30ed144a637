"""Fit the size prior on many worlds' rig campaigns, measure it on held-out worlds.

Run: ``.venv/bin/python benchmarks/fit_size_prior.py [--jobs 2] [--fit 80] [--held-out 30]``

Writes ``src/smarttire/size_prior.json`` (the package data
:func:`smarttire.prior.load_prior` reads) and prints what it measured.

- The worlds fitted on are :data:`FIT_SEEDS` (``draw_world(seed)`` for seeds
  0 to ``--fit`` - 1), those held out :data:`HELD_OUT_SEEDS` (from 10 000),
  disjoint by construction. Each world's ``quick`` rig campaign (18 load ×
  pressure × tread conditions and 5 slip angles, 8 revolutions each, the
  world's tyre, sensor part and sample rate) is simulated in memory and run
  through the front end; each recording gives one row: its conditions and
  the median of each feature over its clean revolutions.
- :func:`smarttire.prior.fit_prior` fits the predictor on the fitted worlds' rows.
- Coefficient σ: on each fitted world, the prior's model (at 220 kPa, the
  campaign's middle pressure) against the world's own rig fit of each
  polynomial method (``fit_methods``, speed term on): the RMS difference of
  each coefficient of equation (1), and of two well-conditioned ones, the
  feature at 5150 N, 220 kPa, 60 km/h (``at_nominal``) and its slope in load
  there (``slope_at_nominal``).
- Held-out error: on each held-out world, the prior's model runs on the
  world's campaign recording by recording through the runner, as
  ``calibrate``'s cross-validation scores a method (the tracked load's mean
  absolute error after the warm-up); per world, the mean over recordings.
  The model file's expected error is the mean and the 95th percentile of that
  over the held-out worlds; its ``load_bias`` the RMS over worlds of the
  relative mean error; the tracker's noise prior the per-revolution scatter
  about each recording's mean (pooled); and the error's split into a gain and
  an offset (per world, the truth's recording means against the prior's over
  the world's loads, ``F = g·P + o``: RMS of ``g − 1``, of ``o`` and their
  correlation), which calibration in service takes as its prior.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "src" / "smarttire" / "size_prior.json"
FIT_START, HELD_OUT_START = 0, 10_000
TERMS = ("p00", "p10", "p01", "p11", "p02", "pv2")
NOMINAL = (5150.0, 220.0, 60.0 / 3.6)
POLYNOMIAL = ("deflection_rls", "contact_length_rls")


def campaign(seed: int, wheel: str | None = None) -> tuple[Any, list[Any]]:
    """The world of ``seed`` and the front end of each recording of its quick campaign
    (with the world's sensor unit, or ``wheel``'s own unit on a car)."""
    from smarttire.features import front_end
    from smarttire.simulate.campaign import campaign_design
    from smarttire.simulate.conditions import simulate_condition
    from smarttire.simulate.vehicle import wheel_sensor
    from smarttire.simulate.world import draw_world

    world = draw_world(seed)
    design = campaign_design("quick", world.seeds["campaign"])
    sensor = world.sensor if wheel is None else wheel_sensor(world, wheel)
    parts = []
    for k, row in enumerate(design.to_dict("records")):
        rec = simulate_condition(
            row["load"], row["pressure"], row["tread_depth"], row["slip_angle"], row["speed"],
            int(row["n_revolutions"]), sample_rate=world.sample_rate, tire=world.tire,
            sensor=sensor, seed=int(row["seed"]), temperature=world.rig.temperature)
        data = front_end(rec, window_channels=())
        parts.append(data.with_columns(recording=np.full(len(data), k)))
    return world, parts


def world_rows(seed: int) -> dict[str, Any]:
    """One world: its rows for the fit, its rig coefficients, its campaign revolutions."""
    from smarttire.estimators.selection import fit_methods
    from smarttire.features import RevolutionData
    from smarttire.prior import FEATURES

    world, parts = campaign(seed)
    rows = []
    for data in parts:
        clean = data.clean()
        row = {"seed": seed, "size": world.tire.size}
        for name in ("load", "pressure", "speed", "tread_depth", "slip_angle"):
            row[name] = float(np.nanmean(data.column(name)))
        for name in FEATURES:
            v = data.column(name)[clean]
            v = v[np.isfinite(v)]
            row[name] = float(np.median(v)) if v.size else float("nan")
        rows.append(row)
    joined = RevolutionData.concat(parts)
    fitted, _ = fit_methods(joined, POLYNOMIAL, {n: {"speed_term": True} for n in POLYNOMIAL})
    rig = {name: {t: float(est.model_.coef_.get(t, 0.0)) for t in TERMS}  # type: ignore
           for name, est in fitted.items()}
    for name, est in fitted.items():
        m = est.model_  # type: ignore[attr-defined]
        rig[name]["at_nominal"] = float(m.predict(NOMINAL[0], NOMINAL[1], NOMINAL[2]))
        rig[name]["slope_at_nominal"] = float(m.sensitivity(NOMINAL[1]))
    return {"seed": seed, "size": world.tire.size, "rows": rows, "rig": rig}


def prior_coefficients(model: Any) -> dict[str, dict[str, float]]:
    out = {}
    for name in POLYNOMIAL:
        m = model.methods[name].model_
        out[name] = {t: float(m.coef_.get(t, 0.0)) for t in TERMS}
        out[name]["at_nominal"] = float(m.predict(NOMINAL[0], NOMINAL[1], NOMINAL[2]))
        out[name]["slope_at_nominal"] = float(m.sensitivity(NOMINAL[1]))
    return out


def held_out_score(seed: int, prior_dict: dict[str, Any]) -> dict[str, Any]:
    """The prior's model on a held-out world's campaign, scored as the cross-validation does."""
    from smarttire.estimators.runner import ModelRunner
    from smarttire.estimators.selection import WARMUP, _recording_errors
    from smarttire.prior import SizePrior, prior_model

    world, parts = campaign(seed)
    model = prior_model(world.tire.size, 220.0, SizePrior.from_dict(prior_dict))
    runner = ModelRunner(model)
    errors, biases, scatter, levels = [], [], [], []
    for data in parts:
        if abs(float(np.nanmean(data.column("slip_angle")))) > 0.25:
            continue
        runner.reset()
        out = runner.process(data)
        truth = data.column("load")
        errors.append(_recording_errors(truth, np.asarray(out["load"]), "load"))
        meas = np.asarray(out["load_revolution"])
        ok = np.isfinite(meas) & np.isfinite(truth)
        ok &= np.arange(ok.size) >= min(WARMUP, max(ok.sum() - 4, 0))
        if ok.sum() >= 2:
            rel = (meas[ok] - truth[ok]) / truth[ok]
            biases.append(float(np.mean(rel)))
            scatter.append(meas[ok] - np.mean(meas[ok]))
            levels.append((float(np.mean(meas[ok])), float(np.mean(truth[ok]))))
    err = np.array([e for e in errors if np.isfinite(e)])
    # the prior's error as a gain and an offset over this world's loads: F = g·P + o
    lv = np.array(levels)
    g, o = np.polyfit(lv[:, 0], lv[:, 1], 1)
    pooled = np.concatenate(scatter) if scatter else np.zeros(0)
    return {"seed": seed, "size": world.tire.size, "error": float(np.mean(err)),
            "bias": float(np.mean(biases)), "scatter_ss": float(np.sum(pooled**2)),
            "scatter_n": int(pooled.size), "gain": float(g), "offset": float(o)}


def unit_levels(seed: int, prior_dict: dict[str, Any]) -> list[dict[str, Any]]:
    """A fitted world's four wheel sensor units (a car's): per unit, the prior's
    level and slope against the truth on the unit's zero-slip campaign recordings.

    ``level``: the truth over the prior's load at the campaign's middle load,
    ``slope``: the truth's slope in the prior's load (``F = slope·P + …``),
    from the recording means. The within-world spread of these (one tyre,
    four units) is what calibration in service takes as the four wheels'
    prior: the tyre's part of the error is common, the unit's is not.
    """
    from smarttire.estimators.runner import ModelRunner
    from smarttire.prior import SizePrior, prior_model
    from smarttire.simulate.vehicle import WHEELS

    out = []
    for wheel in WHEELS:
        world, parts = campaign(seed, wheel)
        model = prior_model(world.tire.size, 220.0, SizePrior.from_dict(prior_dict))
        runner = ModelRunner(model)
        levels = []
        for data in parts:
            if abs(float(np.nanmean(data.column("slip_angle")))) > 0.25:
                continue
            runner.reset()
            meas = np.asarray(runner.process(data)["load_revolution"])
            truth = data.column("load")
            ok = np.isfinite(meas) & np.isfinite(truth)
            if ok.sum() >= 2:
                levels.append((float(np.mean(meas[ok])), float(np.mean(truth[ok]))))
        lv = np.array(levels)
        slope, intercept = np.polyfit(lv[:, 0], lv[:, 1], 1)
        mid = float(np.median(lv[:, 1]))
        p_mid = (mid - intercept) / slope
        out.append({"seed": seed, "wheel": wheel, "level": mid / p_mid, "slope": float(slope)})
    return out


def unit_spread(units: list[dict[str, Any]]) -> dict[str, float]:
    """Within-world spread of the four units' level and slope (:func:`unit_levels`).

    ``unit_level_std``: RMS of each unit's level about its world's mean;
    ``unit_slope_level_std``: the same of its slope minus its level (a unit
    that reads high reads high in level and slope alike: what differs is
    small); ``slope_level_std``: RMS over worlds of the world's mean slope
    minus its mean level (the tyre's line off in slope, common to its four
    units). Deviations from a mean of four are scaled by 4/3.
    """
    frame = pd.DataFrame(units)
    dev_level, dev_diff, common = [], [], []
    for _, w in frame.groupby("seed"):
        lv, sl = w["level"].to_numpy(), w["slope"].to_numpy()
        dev_level += list(lv - lv.mean())
        dev_diff += list((sl - lv) - (sl - lv).mean())
        common.append(sl.mean() - lv.mean())
    k = 4.0 / 3.0  # deviations from a mean of four
    return {"unit_level_std": float(np.sqrt(k * np.mean(np.square(dev_level)))),
            "unit_slope_level_std": float(np.sqrt(k * np.mean(np.square(dev_diff)))),
            "slope_level_std": float(np.sqrt(np.mean(np.square(common)))),
            "n_unit_worlds": float(frame["seed"].nunique())}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fit", type=int, default=80, help="Worlds fitted on (seeds 0..N-1).")
    parser.add_argument("--held-out", type=int, default=30,
                        help="Worlds held out (seeds 10000..).")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--units", type=int, default=16,
                        help="Fitted worlds whose four wheel units measure the within-world "
                             "spread (seeds 0..N-1).")
    parser.add_argument("--units-only", action="store_true",
                        help="Keep the fitted prior in --out; measure the units' spread only.")
    args = parser.parse_args(argv)
    if args.units_only:
        return _units_only(args)
    from smarttire.prior import SizePrior, fit_prior, prior_model

    fit_seeds = list(range(FIT_START, FIT_START + args.fit))
    held_seeds = list(range(HELD_OUT_START, HELD_OUT_START + args.held_out))
    start = time.time()
    with ProcessPoolExecutor(args.jobs) as pool:
        fitted_worlds = list(pool.map(world_rows, fit_seeds))
    rows = pd.DataFrame([r for w in fitted_worlds for r in w["rows"]])
    prior = fit_prior(rows)
    prior.fit_seeds, prior.held_out_seeds = fit_seeds, held_seeds
    print(f"fitted on {len(fit_seeds)} worlds ({len(rows)} conditions) in "
          f"{time.time() - start:.0f} s; log residual σ: "
          + ", ".join(f"{k} {v:.4f}" for k, v in prior.residual_std.items()))

    diffs: dict[str, dict[str, list[float]]] = {n: {} for n in POLYNOMIAL}
    for w in fitted_worlds:
        coef = prior_coefficients(prior_model(w["size"], 220.0, prior))
        for name in POLYNOMIAL:
            if name not in w["rig"]:
                continue
            for t, value in coef[name].items():
                diffs[name].setdefault(t, []).append(value - w["rig"][name][t])
    prior.coefficient_std = {n: {t: float(np.sqrt(np.mean(np.square(v)))) for t, v in d.items()}
                             for n, d in diffs.items()}

    with ProcessPoolExecutor(args.jobs) as pool:
        scores = list(pool.map(held_out_score, held_seeds, [prior.to_dict()] * len(held_seeds)))
    err = np.array([s["error"] for s in scores])
    bias = np.array([s["bias"] for s in scores])
    ss = sum(s["scatter_ss"] for s in scores)
    n = sum(s["scatter_n"] for s in scores)
    prior.held_out = {
        "load_error_mean": float(np.mean(err)), "load_error_median": float(np.median(err)),
        "load_error_p95": float(np.percentile(err, 95)), "load_bias": float(np.sqrt(np.mean(
            bias**2))), "n_worlds": float(len(scores)),
        "residual_std_deflection_rls": float(np.sqrt(ss / max(n, 1))),
    }
    gains = np.array([s["gain"] for s in scores])
    offsets = np.array([s["offset"] for s in scores])
    prior.held_out["gain_std"] = float(np.sqrt(np.mean((gains - 1.0) ** 2)))
    prior.held_out["offset_std"] = float(np.sqrt(np.mean(offsets**2)))
    prior.held_out["gain_offset_correlation"] = float(
        np.mean((gains - 1.0) * offsets) / (prior.held_out["gain_std"]
                                            * prior.held_out["offset_std"]))
    unit_seeds = fit_seeds[:args.units]
    with ProcessPoolExecutor(args.jobs) as pool:
        units = [u for us in pool.map(unit_levels, unit_seeds, [prior.to_dict()] * len(
            unit_seeds)) for u in us]
    prior.held_out.update(unit_spread(units))
    data = prior.to_dict()
    SizePrior.from_dict(data)  # it reads back
    args.out.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
    print(f"held-out worlds {held_seeds[0]}..{held_seeds[-1]}: load error mean "
          f"{np.mean(err):.2f} %, median {np.median(err):.2f} %, 95th percentile "
          f"{np.percentile(err, 95):.2f} %, worst {np.max(err):.2f} %; bias RMS "
          f"{100 * prior.held_out['load_bias']:.2f} %")
    for name, c in prior.coefficient_std.items():
        print(f"  {name} coefficient σ: " + ", ".join(f"{t} {v:.3g}" for t, v in c.items()))
    print(f"wrote {args.out} in {time.time() - start:.0f} s")
    return 0


def _units_only(args: argparse.Namespace) -> int:
    """``--units-only``: the units' spread on the fitted worlds, into the prior in ``--out``."""
    from smarttire.prior import SizePrior

    prior = SizePrior.from_dict(json.loads(args.out.read_text()))
    seeds = prior.fit_seeds[:args.units]
    start = time.time()
    with ProcessPoolExecutor(args.jobs) as pool:
        units = [u for us in pool.map(unit_levels, seeds, [prior.to_dict()] * len(seeds))
                 for u in us]
    spread = unit_spread(units)
    prior.held_out.update(spread)
    data = prior.to_dict()
    SizePrior.from_dict(data)
    args.out.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
    print(f"{len(seeds)} fitted worlds' four units: " + ", ".join(
        f"{k} {v:.4f}" for k, v in spread.items()))
    print(pd.DataFrame(units).round(4).to_string())
    print(f"wrote {args.out} in {time.time() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
