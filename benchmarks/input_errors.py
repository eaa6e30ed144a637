"""What the vehicle's channels cost: the estimates with the speed and pressure off by a scale.

Run: ``.venv/bin/python benchmarks/input_errors.py [--n 8] [--first-seed 3000] [--jobs 2]
[--out DIR]``

A rig knows its speed (the drum's) and its pressure (a reference gauge). A
vehicle reads both from channels of its own: the wheel speed from the ABS
sensor through a nominal rolling circumference (1–3 % off for a given tyre
is common), the pressure from a TPMS (its accuracy some ±1.5 psi, about
±4 % at 240 kPa). For each of ``--n`` randomized worlds (seeds from
``--first-seed``, not the sets the README's worlds table uses), each world
calibrated on its own rig campaign (full design, two camber conditions, as
``worlds.py --rig-cambers=-2,2``), every drive is estimated as recorded and
again with one channel scaled: the speed by 0.97 and 1.03, the pressure by
0.98 and 1.02. Per world and perturbation, over its six drives:

- the tracked load's mean relative shift against the drive as recorded [%]
  (the sensitivity itself; a method that read the speed channel's scale as
  load would shift it about one for one);
- the tracked load's mean absolute error against the true quasi-static load
  [%], as ``worlds.py`` counts it (after the first 10 revolutions);
- the tracked tread depth's mean shift [mm] (second half of each drive, as
  ``worlds.py``'s tread error).

The table gives the median and the largest absolute value over worlds. The
perturbed channels are the only change: the signals, the model and the
truth are the drive's own. A second table gives, per perturbation, the
share of revolutions whose true load lies within 1 and 2 ``load_std``, as
estimated and, for the pressure, with the channel's σ given as the size of
its error (``estimate --pressure-accuracy 2%``: the model's
``tracking.pressure_std``), so that ``load_std`` carries the pressure's share.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))

#: The perturbations: (label, channel, scale).
PERTURBATIONS = (("speed ×0.97", "speed", 0.97), ("speed ×1.03", "speed", 1.03),
                 ("pressure ×0.98", "pressure", 0.98), ("pressure ×1.02", "pressure", 1.02))
WARMUP = 10


def _coverage(table: pd.DataFrame, static: np.ndarray) -> tuple[float, float]:
    """Shares of revolutions within 1 and 2 ``load_std`` of the truth."""
    from smarttire.pipeline import coverage

    c = coverage(table["load"].to_numpy(dtype=np.float64),
                 table["load_std"].to_numpy(dtype=np.float64), static, warmup=WARMUP)
    return c["coverage_1sigma"], c["coverage_2sigma"]


def _measure(table: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """The tracked load and tread depth of an estimate's table."""
    return (table["load"].to_numpy(dtype=np.float64),
            table["tread_depth"].to_numpy(dtype=np.float64))


def run_world(seed: int) -> list[dict[str, Any]]:
    """One world: calibrate, then every drive as recorded and perturbed."""
    import worlds
    from smarttire import io
    from smarttire.pipeline import calibrate, estimate
    from smarttire.simulate.world import draw_world, write_world

    warnings.simplefilter("ignore")
    world = draw_world(seed)
    rows = []
    with tempfile.TemporaryDirectory(prefix=f"inputs{seed}-") as tmp:
        paths = write_world(tmp, seed, quick=False, world=world, rig_cambers=(-2.0, 2.0))
        model = calibrate([paths["campaign"]])
        for name, path in paths.items():
            if name in ("world", "campaign"):
                continue
            rec = io.read(path)
            base = estimate(rec, model).table
            centre = base["time"].to_numpy(dtype=np.float64)
            period = base["period"].to_numpy(dtype=np.float64)
            static = worlds.revolution_means(rec, "load", centre, period)
            load0, tread0 = _measure(base)
            after = np.arange(load0.size) >= WARMUP
            half = np.arange(load0.size) >= load0.size // 2
            for label, channel, scale in (("as recorded", "", 1.0), *PERTURBATIONS):
                stated = (math.nan, math.nan)
                if channel:
                    perturbed = rec.with_channels(f"{channel} ×{scale:g}", **{
                        channel: scale * rec[channel]})
                    table = estimate(perturbed, model).table
                    if len(table) != len(base):  # the segmentation does not read these
                        raise RuntimeError(f"world {seed} {name}: {label} changed the "
                                           "revolutions")
                    load, tread = _measure(table)
                    if channel == "pressure":
                        stated = _coverage(estimate(perturbed, model.with_pressure_accuracy(
                            abs(scale - 1.0))).table, static)
                else:
                    table = base
                    load, tread = load0, tread0
                covered = _coverage(table, static)
                with np.errstate(invalid="ignore", divide="ignore"):
                    ok = after & np.isfinite(load) & np.isfinite(load0) & np.isfinite(static)
                    okt = half & np.isfinite(tread) & np.isfinite(tread0)
                    rows.append({
                        "seed": seed, "drive": name, "perturbation": label,
                        "load_shift": 100.0 * float(np.mean(load[ok] / load0[ok] - 1.0)),
                        "load_error": 100.0 * float(np.mean(np.abs(load[ok] / static[ok]
                                                                   - 1.0))),
                        "tread_shift": float(np.mean(tread[okt] - tread0[okt]))
                        if okt.any() else float("nan"),
                        "coverage_1sigma": covered[0], "coverage_2sigma": covered[1],
                        "coverage_1sigma_stated": stated[0],
                        "coverage_2sigma_stated": stated[1],
                        "speed_error": float(world.parameters()["speed_error"]),
                        "chosen": str(model.chosen.get("load")),
                    })
    return rows


def report(frame: pd.DataFrame) -> list[str]:
    per_world = frame.groupby(["perturbation", "seed"]).agg(
        load_shift=("load_shift", "mean"), load_error=("load_error", "mean"),
        tread_shift=("tread_shift", "mean")).reset_index()
    lines = [f"{frame['seed'].nunique()} worlds (seeds {frame['seed'].min()}–"
             f"{frame['seed'].max()}), six drives each; per world the mean over its drives, "
             "then the median and the largest absolute value over worlds", "",
             "| channel | load shift [%] median / largest | load error [%] median / worst | "
             "tread depth shift [mm] median / largest |", "|---|---|---|---|"]

    def cell(x: np.ndarray, digits: int) -> str:
        x = x[np.isfinite(x)]
        if x.size == 0:
            return "–"
        big = x[np.argmax(np.abs(x))]
        return f"{np.median(x):+.{digits}f} / {big:+.{digits}f}"

    for label in ("as recorded", *(p[0] for p in PERTURBATIONS)):
        w = per_world[per_world["perturbation"] == label]
        err = w["load_error"].to_numpy()
        shift = "–" if label == "as recorded" else cell(w["load_shift"].to_numpy(), 2)
        tread = "–" if label == "as recorded" else cell(w["tread_shift"].to_numpy(), 2)
        lines.append(f"| {label} | {shift} | {np.median(err):.2f} / {np.max(err):.2f} | "
                     f"{tread} |")
    cov = frame.groupby(["perturbation", "seed"]).agg(
        {c: "mean" for c in ("coverage_1sigma", "coverage_2sigma", "coverage_1sigma_stated",
                             "coverage_2sigma_stated")}).reset_index()
    lines += ["", "| channel | within 1 / 2 load_std, median over worlds (lowest) | the same "
              "with the channel's σ given (--pressure-accuracy) |", "|---|---|---|"]

    def share(w: pd.DataFrame, col: str) -> str:
        x = w[col].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        return f"{np.median(x):.2f} ({x.min():.2f})" if x.size else "–"

    for label in ("as recorded", *(p[0] for p in PERTURBATIONS)):
        w = cov[cov["perturbation"] == label]
        given = (f"{share(w, 'coverage_1sigma_stated')} / {share(w, 'coverage_2sigma_stated')}"
                 if np.isfinite(w["coverage_1sigma_stated"].to_numpy(dtype=float)).any()
                 else "–")
        lines.append(f"| {label} | {share(w, 'coverage_1sigma')} / "
                     f"{share(w, 'coverage_2sigma')} | {given} |")
    chosen = frame.drop_duplicates("seed")["chosen"].value_counts().to_dict()
    lines += ["", "load method chosen: " + ", ".join(f"{k} {v}" for k, v in chosen.items())]
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=8, help="worlds")
    parser.add_argument("--first-seed", type=int, default=3000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/input_errors"))
    args = parser.parse_args(argv)
    start = time.time()
    seeds = list(range(args.first_seed, args.first_seed + args.n))
    with ProcessPoolExecutor(args.jobs) as pool:
        frame = pd.DataFrame([r for rows in pool.map(run_world, seeds) for r in rows])
    lines = [*report(frame), "", f"ran {time.time() - start:.0f} s ({args.jobs} processes)"]
    print("\n".join(lines))
    args.out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(args.out / "input_errors.csv", index=False)
    (args.out / "input_errors.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
