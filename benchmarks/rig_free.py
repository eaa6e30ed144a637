"""A tyre without a rig: load error over held-out worlds, rig against size prior against
the prior refined in service.

Run: ``.venv/bin/python benchmarks/rig_free.py [--n 8] [--minutes 10] [--jobs 2] [--out DIR]
[--curve 1,2,5,10] [--cache DIR] [--report DIR/rig_free.csv]``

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

The refinement is the command's (the load method it refines is
:func:`~smarttire.in_service.choose_method`'s; a last row with
``--switch-method``, and the same with the mass known ±0.2 %, as corner-weight
scales give it: the floor the ±2 % mass sets). Beside the tracked error, the
error on the revolutions the load method measured (leaving out those the
tracker held over a dropout of the front end). The error against minutes of
driving (``--curve``): the refinement on the calibration drive's first 1, 2,
5 and 10 minutes, judged on the same evaluation drive, as a table and, with
``--out``, a figure (``rig_free_minutes.png``). The stated expected error of
the refined models is set against the measured one, like with like, per wheel
(:func:`wheel_errors`): the tracked load's error over the judging drive is a
bias (its mean signed error) and the rest (the road's dynamic load, the
tracking); the stated bias σ (``tracking.load_bias``) is set against the
bias (the wheels within 1.96σ), the model file's expected error
(``cv_error_mean``, ``cv_error_p95``) against the mean absolute error and the
share of revolutions within its 95th percentile. (The older row, one per
world, sets the file's expected error against the world's mean error.)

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
#: A mass known as corner-weight scales give it (±0.2 %), for the floor the
#: ±2 % of :data:`MASS_SIGMA` sets: with the weight four wheels' common level
#: is set no better than the mass is known.
SCALES_SIGMA = 0.002
#: The salts of the two draws of a given mass (:func:`given_mass`).
MASS_SALT, SCALES_SALT = 0x3A55, 0x5CA1E


def given_mass(seed: int, mass: float, sigma: float, salt: int = MASS_SALT
               ) -> tuple[float, float]:
    """A vehicle's mass as the user gives it: drawn about the truth with the
    relative σ ``sigma``, and that σ [kg] (each ``salt`` a draw of its own, so
    the ±0.2 % rows leave the ±2 % rows' draws as they were)."""
    rng = np.random.default_rng([seed, salt])
    return mass * (1.0 + sigma * float(rng.standard_normal())), sigma * mass


def _profile_piece(profile: Any, start: float, duration: float) -> Any:
    from smarttire.simulate.vehicle import DriveProfile

    t = profile.time
    sel = (t >= start - 1e-9) & (t < start + duration + 0.02)
    return DriveProfile(t[sel] - start, profile.speed[sel], profile.ax[sel], profile.ay[sel])


#: A folder to keep simulated drives in (``--cache``): a drive's revolutions are
#: a pure function of its world, vehicle, duration and seed and of the front
#: end's settings (all in the key: a drive cached before a change of them is
#: not read back), so a later run reads it back.
CACHE: Path | None = None


def drive_data(world: Any, vehicle: Any, duration: float, seed: int) -> dict[str, Any]:
    """Each wheel's revolutions (features, labels, bus channels) over a drive
    (read back from :data:`CACHE` where it was simulated before)."""
    if CACHE is None:
        return _drive_data(world, vehicle, duration, seed)
    import hashlib
    import pickle

    from smarttire.features import FeatureSettings

    key = repr((world.seed, world.attempt, world.drive, vehicle, float(duration), int(seed),
                FeatureSettings().to_dict()))
    path = CACHE / f"drive_{hashlib.sha1(key.encode()).hexdigest()[:16]}.pkl"
    if path.is_file():
        with path.open("rb") as f:
            cached: dict[str, Any] = pickle.load(f)
        return cached
    data = _drive_data(world, vehicle, duration, seed)
    CACHE.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with tmp.open("wb") as f:
        pickle.dump(data, f)
    tmp.replace(path)
    return data


def _drive_data(world: Any, vehicle: Any, duration: float, seed: int) -> dict[str, Any]:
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
    from smarttire.features import has_flag
    from smarttire.flags import FLAG_FALLBACK
    from smarttire.in_service import BUS_CHANNELS, method_loads

    out = ModelRunner(model).process(data)
    frame = pd.DataFrame({k: out[k] for k in ("time", "speed", "load", "load_revolution")})
    frame["fallback_load"] = has_flag(out["flags"], (FLAG_FALLBACK,))
    for name in (*BUS_CHANNELS, "load_truth"):
        source = "load" if name == "load_truth" else name
        frame[name] = data.column(source)
    for name, values in method_loads(model, data).items():
        frame[f"load_revolution_{name}"] = values
    return frame


def refine_chosen(tabs: dict[str, pd.DataFrame], starts: dict[str, Any], *args: Any,
                  switch: bool = False, weigh: bool = True, **kwargs: Any
                  ) -> tuple[Any, dict[str, Any]]:
    """:func:`~smarttire.in_service.refine` on the method
    :func:`~smarttire.in_service.choose_method` keeps (``switch``: as
    ``calibrate-in-service --switch-method``) and, with a mass,
    :func:`~smarttire.in_service.choose_by_weight` (``weigh`` False: as
    ``--keep-method``); returns the result and the models it refined."""
    from smarttire.in_service import choose_by_weight, choose_method, refine

    tabs, starts, notes = choose_method(tabs, starts, switch)
    if weigh:
        mass = args[0] if args else kwargs.get("mass")
        tabs, starts, weighed = choose_by_weight(tabs, starts, mass,
                                                 drift=kwargs.get("drift", 0.0))
        notes += weighed
    res = refine(tabs, starts, *args, **kwargs)
    res.notes[:0] = notes
    return res, starts


def load_error(models: dict[str, Any], data: dict[str, Any], measured: bool = False) -> float:
    """The four wheels' mean tracked load error [%]; ``measured``: on the revolutions
    the load method measured only (not those the tracker held over a dropout of
    the front end)."""
    errors = []
    for w, m in models.items():
        t = table(m, data[w])
        est, truth = t["load"].to_numpy(), t["load_truth"].to_numpy()
        ok = np.isfinite(est) & np.isfinite(truth) & (np.arange(est.size) >= WARMUP)
        if measured:
            ok &= np.isfinite(t["load_revolution"].to_numpy())
        errors.append(100.0 * float(np.mean(np.abs(est[ok] / truth[ok] - 1.0))))
    return float(np.mean(errors))


def wheel_errors(models: dict[str, Any], data: dict[str, Any]) -> dict[str, dict[str, float]]:
    """Per wheel, its tracked load's relative error over the judging drive (after
    :data:`WARMUP`) split in two: ``bias``, the mean signed error [-] (what a
    calibration's bias σ claims), and ``mae``, the mean absolute error [%] (the
    bias and the rest: the road's dynamic load and the tracking error); with the
    model file's stated expected error ``stated`` (its ``cv_error_mean``) and
    95th percentile ``stated_p95`` [%], ``within95`` the share of revolutions
    whose error is within that 95th percentile, ``sigma`` the stated bias σ
    (``tracking.load_bias``) [-]; ``bias_measured`` the bias on the revolutions
    the load method measured (not those the tracker held over a dropout or
    took from a fallback method: what the refined calibration alone gives)."""
    out = {}
    for w, m in models.items():
        t = table(m, data[w])
        est, truth = t["load"].to_numpy(), t["load_truth"].to_numpy()
        ok = np.isfinite(est) & np.isfinite(truth) & (np.arange(est.size) >= WARMUP)
        e = est[ok] / truth[ok] - 1.0
        own = ok & np.isfinite(t["load_revolution"].to_numpy())
        if "fallback_load" in t:
            own &= ~t["fallback_load"].to_numpy(dtype=bool)
        score = m.selection.get(m.chosen.get("load"), {})
        p95 = float(score.get("cv_error_p95") or np.nan)
        out[w] = {"bias": float(np.mean(e)),
                  "bias_measured": float(np.mean(est[own] / truth[own] - 1.0))
                  if own.any() else float("nan"),
                  "mae": 100.0 * float(np.mean(np.abs(e))),
                  "sigma": float(m.tracking.load_bias),
                  "stated": float(score.get("cv_error_mean") or np.nan), "stated_p95": p95,
                  "within95": float(np.mean(100.0 * np.abs(e) <= p95))}
    return out


def first(tabs: dict[str, pd.DataFrame], seconds: float) -> dict[str, pd.DataFrame]:
    """The tables' first ``seconds`` of the drive."""
    start = min(float(t["time"].min()) for t in tabs.values())
    return {w: t[t["time"] < start + seconds].reset_index(drop=True) for w, t in tabs.items()}


def run_world(seed: int, minutes: float, curve: tuple[float, ...] = (),
              cache: Path | None = None) -> dict[str, Any]:
    global CACHE
    CACHE = cache
    from smarttire.in_service import refined_model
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
    calib = drive_data(world, vehicle, 60.0 * max((minutes, *curve)), seed)
    evaluation = drive_data(world, vehicle, EVAL_DURATION, seed + 7_000_000)

    given = given_mass(seed, vehicle.mass, MASS_SIGMA)
    scales = given_mass(seed, vehicle.mass, SCALES_SIGMA, SCALES_SALT)
    out: dict[str, Any] = {"seed": seed, "size": world.tire.size,
                           "sample_rate": world.sample_rate, "mass": vehicle.mass,
                           "cg_height": vehicle.cg_height, "cg_to_front": vehicle.cg_to_front,
                           "stiffness": world.factors.get("stiffness", float("nan"))}
    out["rig"] = load_error(rig, evaluation)
    for w, stats in wheel_errors(rig, evaluation).items():
        for k, v in stats.items():
            out[f"rig_{w}_{k}"] = v
    out["rig_measured"] = load_error(rig, evaluation, measured=True)
    out["prior"] = load_error(prior, evaluation)
    out["prior_measured"] = load_error(prior, evaluation, measured=True)
    full = {"prior": {w: table(prior[w], calib[w]) for w in WHEELS},
            "rig": {w: table(rig[w], calib[w]) for w in WHEELS}}
    for label, starts, mass, switch in (
            ("prior_mass", prior, given, False), ("prior_nomass", prior, None, False),
            ("rig_mass", rig, given, False), ("prior_mass_switch", prior, given, True),
            ("prior_scales_switch", prior, scales, True)):
        whole = full["rig" if label.startswith("rig") else "prior"]
        for m in curve:
            if label in ("rig_mass", "prior_mass_switch", "prior_scales_switch"):
                break
            try:
                res, used = refine_chosen(first(whole, 60.0 * m), starts, mass,
                                          vehicle.wheelbase)
            except Exception:  # too short a drive: kept as NaN
                out[f"{label}_at_{m:g}"] = float("nan")
                continue
            out[f"{label}_at_{m:g}"] = load_error(
                {w: refined_model(used[w], res.wheels[w]) for w in WHEELS}, evaluation)
        tabs = first(whole, 60.0 * minutes)
        try:
            res, used = refine_chosen(tabs, starts, mass, vehicle.wheelbase, switch=switch)
        except Exception as exc:  # a world the refinement refuses is kept, with why
            out[label] = float("nan")
            out[f"{label}_error"] = str(exc)
            continue
        out[f"{label}_method"] = used["FL"].chosen["load"]
        refined = {w: refined_model(used[w], res.wheels[w]) for w in WHEELS}
        out[label] = load_error(refined, evaluation)
        for w, stats in wheel_errors(refined, evaluation).items():
            for k, v in stats.items():
                out[f"{label}_{w}_{k}"] = v
        out[f"{label}_measured"] = load_error(refined, evaluation, measured=True)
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
        ("rig_mass", "rig + in service, mass known ±2 %", "", ""),
        ("prior_mass_switch", "prior + in service, mass known ±2 %, --switch-method", "", ""),
        ("prior_scales_switch", "prior + in service, mass known ±0.2 % (corner-weight "
                                "scales), --switch-method", "", ""))


def report(frame: pd.DataFrame, minutes: float) -> list[str]:
    lines = [f"{len(frame)} held-out worlds (seeds {', '.join(map(str, frame['seed']))}), "
             f"{minutes:g} min of calibration driving, judged on a separate "
             f"{EVAL_DURATION:g} s drive", "",
             "| model | load error median [%] | 95th percentile [%] | worst [%] | target "
             "| on measured revolutions: median / 95th / worst [%] |",
             "|---|---|---|---|---|---|"]
    for key, label, t_med, t_p95 in ROWS:
        x = frame[key].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        target = f"{t_med} / {t_p95}" if t_med else ""
        measured = ""
        if f"{key}_measured" in frame:
            y = frame[f"{key}_measured"].to_numpy(dtype=float)
            y = y[np.isfinite(y)]
            if y.size:
                measured = (f"{np.median(y):.2f} / {np.percentile(y, 95):.2f} / "
                            f"{y.max():.2f}")
        if x.size:
            lines.append(f"| {label} | {np.median(x):.2f} | {np.percentile(x, 95):.2f} | "
                         f"{x.max():.2f} | {target} | {measured} |")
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
    lines += ["", "| refined | stated expected error [%] (median over worlds): from the bias "
              "σ alone / the model file's | measured median [%] | worlds within the stated "
              "95th percentile: bias σ alone / file's |", "|---|---|---|---|"]
    from smarttire.simulate.vehicle import WHEELS

    for key in ("prior_mass", "prior_nomass", "rig_mass"):
        if f"{key}_bias_after" not in frame:
            continue
        sigma = 100.0 * frame[f"{key}_bias_after"].to_numpy(dtype=float)
        measured = frame[key].to_numpy(dtype=float)
        ok = np.isfinite(sigma) & np.isfinite(measured)
        if ok.any():
            # from the bias σ alone (what the model file stated before): mean
            # √(2/π)·σ, 95th percentile 1.96·σ; the file's: the four wheels' mean
            within = int(np.sum(measured[ok] <= 1.96 * sigma[ok]))
            file_mean = file_within = ""
            if f"{key}_FL_stated" in frame:
                stated = np.mean([frame[f"{key}_{w}_stated"].to_numpy(dtype=float)
                                  for w in WHEELS], axis=0)
                p95 = np.mean([frame[f"{key}_{w}_stated_p95"].to_numpy(dtype=float)
                               for w in WHEELS], axis=0)
                file_mean = f" / {np.median(stated[ok]):.2f}"
                file_within = f" / {int(np.sum(measured[ok] <= p95[ok]))} of {int(ok.sum())}"
            lines.append(f"| {key} | {np.median(np.sqrt(2 / np.pi) * sigma[ok]):.2f}"
                         f"{file_mean} | {np.median(measured[ok]):.2f} | {within} of "
                         f"{int(ok.sum())}{file_within} |")
    lines += split_table(frame)
    curve = sorted({float(c.rsplit("_", 1)[1]) for c in frame.columns if "_at_" in c})
    if curve:
        lines += ["", "| minutes of driving | " + " | ".join(f"{m:g}" for m in curve) + " |",
                  "|---|" + "---|" * len(curve)]
        for key in ("prior_mass", "prior_nomass"):
            cells = []
            for m in curve:
                x = frame[f"{key}_at_{m:g}"].to_numpy(dtype=float)
                x = x[np.isfinite(x)]
                cells.append(f"{np.median(x):.2f} / {np.percentile(x, 95):.2f}" if x.size
                             else "")
            lines.append(f"| {key}: median / 95th [%] | " + " | ".join(cells) + " |")
    if "prior_nomass_mass_observable" in frame:
        n = int((~frame["prior_nomass_mass_observable"].astype(bool)).sum())
        lines.append("")
        lines.append(f"mass unknown: reported unobservable in {n} of {len(frame)} worlds")
    return lines


def split_table(frame: pd.DataFrame) -> list[str]:
    """Like against like, per wheel over the worlds (:func:`wheel_errors`): the
    stated bias σ against the measured bias (the mean signed error over the
    judging drive), and the model file's stated expected error against the
    measured mean absolute error (bias and the rest)."""
    from smarttire.simulate.vehicle import WHEELS

    lines = ["", "| per wheel | stated bias σ [%] | measured bias, median abs [%] | wheels "
             "with abs bias ≤ 1.96σ | the same on the revolutions the method measured | "
             "stated expected error [%] | measured error [%] | measured / stated | "
             "revolutions within the stated 95th percentile |",
             "|---|---|---|---|---|---|---|---|---|"]
    for key in ("rig", "prior_mass", "prior_nomass", "rig_mass"):
        if f"{key}_FL_bias" not in frame:
            continue

        def col(name: str, key: str = key) -> np.ndarray:
            return np.concatenate([frame[f"{key}_{w}_{name}"].to_numpy(dtype=float)
                                   for w in WHEELS])

        sigma, bias = 100.0 * col("sigma"), 100.0 * col("bias")
        stated, mae, within = col("stated"), col("mae"), col("within95")
        ok = np.isfinite(sigma) & np.isfinite(bias)
        if not ok.any():
            continue
        covered = int(np.sum(np.abs(bias[ok]) <= 1.96 * sigma[ok]))
        own = 100.0 * col("bias_measured") if f"{key}_FL_bias_measured" in frame \
            else np.full(bias.size, np.nan)
        oko = ok & np.isfinite(own)
        covered_own = (f"{int(np.sum(np.abs(own[oko]) <= 1.96 * sigma[oko]))} of "
                       f"{int(oko.sum())}" if oko.any() else "")
        okt = ok & np.isfinite(stated) & (stated > 0)
        ratio = np.median(mae[okt] / stated[okt]) if okt.any() else np.nan
        lines.append(f"| {key} | {np.median(sigma[ok]):.2f} | "
                     f"{np.median(np.abs(bias[ok])):.2f} | {covered} of {int(ok.sum())} | "
                     f"{covered_own} | "
                     f"{np.nanmedian(stated[ok]):.2f} | {np.median(mae[ok]):.2f} | "
                     f"{ratio:.2f} | {100 * np.nanmedian(within[ok]):.0f} % |")
    return lines


def figure(frame: pd.DataFrame, path: Path) -> Path | None:
    """The load error against minutes of driving (median and 95th percentile over
    worlds; the rig and the prior alone for reference), as a PNG."""
    curve = sorted({float(c.rsplit("_", 1)[1]) for c in frame.columns if "_at_" in c})
    if not curve:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    fig, ax = plt.subplots(figsize=(6.4, 5.0))
    for key, label, colour in (("prior_mass", "prior + in service, mass known ±2 %", "C0"),
                               ("prior_nomass", "prior + in service, mass unknown", "C1")):
        values = np.array([frame[f"{key}_at_{m:g}"].to_numpy(dtype=float) for m in curve])
        med = np.nanmedian(values, axis=1)
        p95 = np.nanpercentile(values, 95, axis=1)
        ax.plot(curve, med, "o-", color=colour, label=f"{label}: median")
        ax.plot(curve, p95, "s--", color=colour, alpha=0.7, label="95th percentile")
    for key, label, style in (("rig", "rig campaign (median)", "k:"),
                              ("prior", "size prior only (median)", "C3:")):
        ax.axhline(float(np.nanmedian(frame[key])), linestyle=style[-1], color=style[:-1],
                   label=label)
    ax.set_xscale("log")
    ax.set_xticks(curve)
    ax.set_xticklabels([f"{m:g}" for m in curve])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("minutes of four-wheel driving")
    ax.set_ylabel("load error over the four wheels [%]")
    ax.set_title(f"{len(frame)} held-out worlds")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=8, help="Held-out worlds.")
    parser.add_argument("--minutes", type=float, default=10.0,
                        help="Calibration driving per world [min].")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--curve", default="1,2,5,10",
                        help="Minutes of driving for the error-against-minutes figure (the "
                             "calibration drive's first minutes; empty for none).")
    parser.add_argument("--out", type=Path, default=None,
                        help="Folder for rig_free.csv/.md and rig_free_minutes.png.")
    parser.add_argument("--cache", type=Path, default=None,
                        help="Keep the simulated drives in this folder and read them back on "
                             "a later run (the same worlds, vehicles and seeds).")
    parser.add_argument("--report", type=Path, default=None,
                        help="Render the tables and figure of an earlier run's rig_free.csv "
                             "(into --out, or beside it) instead of running.")
    args = parser.parse_args(argv)
    if args.report is not None:
        frame = pd.read_csv(args.report)
        out = args.out or args.report.parent
        lines = report(frame, args.minutes)
        print("\n".join(lines))
        (out / "rig_free.md").write_text("\n".join(lines) + "\n")
        png = figure(frame, out / "rig_free_minutes.png")
        if png is not None:
            print(f"wrote {png}")
        return 0
    curve = tuple(float(x) for x in args.curve.split(",") if x.strip())
    from smarttire.prior import load_prior

    seeds = load_prior().held_out_seeds[:args.n]
    start = time.time()
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(pool.map(run_world, seeds, [args.minutes] * len(seeds),
                                [curve] * len(seeds), [args.cache] * len(seeds)))
    frame = pd.DataFrame(results)
    lines = report(frame, args.minutes)
    lines.append(f"\nran {time.time() - start:.0f} s ({args.jobs} processes)")
    print("\n".join(lines))
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        frame.to_csv(args.out / "rig_free.csv", index=False)
        (args.out / "rig_free.md").write_text("\n".join(lines) + "\n")
        png = figure(frame, args.out / "rig_free_minutes.png")
        if png is not None:
            print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
