"""Accuracy over randomized worlds: calibrate on each world's rig campaign, judge its drives.

Run: ``.venv/bin/python benchmarks/worlds.py [--n 30] [--quick] [--jobs 2] [--out DIR]``

Every other accuracy figure is measured on the one tyre, sensor part and road
the estimators were tuned on. Here each world (:func:`smarttire.simulate.world.draw_world`)
draws its own tyre size and stiffnesses, sensor part (noise, range,
resolution, misalignment, gain errors, mounting resonance, sample rate), road
(dynamic load, hub vibration, texture) and vehicle (load transfer, wheel-speed
error). For each world this writes the world into a temporary folder
(:func:`~smarttire.simulate.world.write_world`), calibrates on its campaign
(``smarttire.pipeline.calibrate``), evaluates every drive
(``smarttire.pipeline.evaluate``) and collects:

- load error: the summary's ``error_mean`` (the paper's terms) and, from the
  table itself, the tracked ``load`` against the true quasi-static load and
  the per-revolution ``load_revolution`` against the true dynamic load (the
  recording's label channels averaged over each revolution, ``time ±
  period/2``); convergence [rev] (the first revolution after which the error
  stays within 5 % until the first manoeuvre: the truth leaving the 5 % band
  about its start value, by a step or a ramp such as a braking);
  σ coverage (share of revolutions within
  ``load_std`` and ``2·load_std`` of the truth: 68 % and 95 % for an honest σ);
- slip angle error (RMS and max), tread depth error (RMS) and the tread
  depth's σ coverage (share within ``tread_depth_std``; both over each drive's
  second half);
- the paper's Table 3 sensitivities of the radial deflection feature on the
  campaign (load range at the middle pressure, pressure range at the middle
  load; the paper: 80–90 % and 10–15 %).

Writes ``worlds.csv`` (per world: metrics and drawn parameters), ``drives.csv``
(per world and drive), ``worlds.md`` (median, 95th percentile and worst over
worlds; the spread of each parameter; the three parameters each error
follows most, by Spearman rank correlation) and ``worlds.png`` (error
distributions, the paper's 2.6 % load and ±0.2° slip marked).

Only ``calibrate``, ``evaluate``, ``Evaluation.table`` and
``Evaluation.summary`` of the pipeline are used, and missing columns or keys
give NaN rather than an error: the pipeline is being rewritten. A world
whose calibration or evaluation fails is kept, with its error message.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
import traceback
from collections.abc import Mapping
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

PAPER_LOAD = 2.6  # % (Singh & Taheri, section 4.1)
PAPER_SLIP = 0.2  # deg
SETTLE = 10  # revolutions left out of the table-based errors (the tracker's start)
BAND = 0.05  # convergence band (the paper's "within 5 %")

#: Per-world metrics in the markdown table: (column, label, unit).
METRICS = (
    ("load_error", "load error, summary error_mean (mean over drives)", "%"),
    ("load_error_worst_drive", "load error, summary error_mean (worst drive)", "%"),
    ("load_error_table", "load error, tracked load vs quasi-static truth", "%"),
    ("load_error_table_p95", "load error, tracked, 95th percentile of revolutions", "%"),
    ("load_revolution_error", "per-revolution load vs dynamic truth", "%"),
    ("load_revolution_vs_static", "per-revolution load vs quasi-static truth", "%"),
    ("convergence", "convergence (median over drives)", "rev"),
    ("convergence_worst", "convergence (worst drive)", "rev"),
    ("coverage_1sigma", "σ coverage, |error| ≤ load_std (68 % if honest)", "-"),
    ("coverage_2sigma", "σ coverage, |error| ≤ 2·load_std (95 % if honest)", "-"),
    ("slip_rms", "slip angle error, RMS", "deg"),
    ("slip_max", "slip angle error, max", "deg"),
    ("slip_rms_no_camber", "slip angle error, RMS, the drive's camber not given", "deg"),
    ("tread_rms", "tread depth error, RMS", "mm"),
    ("tread_coverage_1sigma", "tread depth within tread_depth_std (68 % if honest)", "-"),
    ("flagged", "revolutions flagged", "-"),
    ("gated", "revolutions refused by the load gate", "-"),
    ("load_chosen_error", "load, chosen method, mean over drives (compare's error_mean)",
     "%"),
    ("load_paper_error", "load, the paper's deflection_rls, same drives", "%"),
    ("load_best_error", "load, the best method of each drive (oracle)", "%"),
    ("load_cv_error", "load, chosen method's cross-validated error on the campaign", "%"),
    ("slip_angle_chosen_error", "slip angle, chosen method, mean abs. error", "deg"),
    ("slip_angle_paper_error", "slip angle, the paper's lateral_mlr, mean abs. error", "deg"),
    ("slip_angle_cv_error", "slip angle, chosen method's cross-validated RMS", "deg"),
    ("table3_load", "Table 3: radial deflection over the load range (80–90)", "%"),
    ("table3_pressure", "Table 3: radial deflection over the pressure range (10–15)", "%"),
    ("seconds", "time per world (one process)", "s"),
)


# -- per world (runs in a worker process) -------------------------------------------


def _get(mapping: Any, *keys: str) -> float:
    """``mapping[k1][k2]...`` as a float, NaN when anything is missing."""
    value = mapping
    for key in keys:
        if not isinstance(value, Mapping) or key not in value:
            return math.nan
        value = value[key]
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _column(table: pd.DataFrame, name: str) -> np.ndarray:
    if name not in table:
        return np.full(len(table), np.nan)
    return pd.to_numeric(table[name], errors="coerce").to_numpy(dtype=np.float64)


def revolution_means(rec: Any, name: str, centre: np.ndarray, period: np.ndarray) -> np.ndarray:
    """Mean of the recording's channel ``name`` over each revolution ``centre ± period/2``."""
    out = np.full(centre.size, np.nan)
    if name not in rec:
        return out
    t = np.asarray(rec.time, dtype=np.float64)
    x = np.asarray(rec[name], dtype=np.float64)
    c = np.concatenate([[0.0], np.cumsum(x)])
    ok = np.isfinite(centre) & np.isfinite(period) & (period > 0)
    lo = np.searchsorted(t, centre[ok] - period[ok] / 2)
    hi = np.searchsorted(t, centre[ok] + period[ok] / 2)
    n = hi - lo
    with np.errstate(invalid="ignore", divide="ignore"):
        out[ok] = np.where(n > 0, (c[hi] - c[lo]) / n, np.nan)
    return out


def convergence(estimate: np.ndarray, truth: np.ndarray, band: float = BAND) -> float:
    """First revolution after which ``|estimate/truth - 1| <= band`` until the first
    manoeuvre (the truth leaving the band about its start value: a step or a ramp),
    as :func:`smarttire.pipeline.load_error_summary` counts it."""
    from smarttire.pipeline import load_error_summary

    return float(load_error_summary(estimate, truth, band)["convergence"])


def drive_metrics(ev: Any, rec: Any) -> dict[str, float]:
    """Metrics of one evaluated drive, from ``Evaluation.summary`` and ``.table``."""
    s = getattr(ev, "summary", {}) or {}
    table = getattr(ev, "table", pd.DataFrame())
    centre, period = _column(table, "time"), _column(table, "period")
    static = revolution_means(rec, "load", centre, period)
    # The dynamic load as the liner feels it: over the patch, not the revolution.
    duration = _column(table, "contact_duration")
    patch = np.where(np.isfinite(duration) & (duration > 0), duration, 0.06 * period)
    dynamic = revolution_means(rec, "load_dynamic", centre, patch)
    slip_true = revolution_means(rec, "slip_angle", centre, period)
    tread_true = revolution_means(rec, "tread_depth", centre, period)
    load, std = _column(table, "load"), _column(table, "load_std")
    per_rev = _column(table, "load_revolution")
    after = np.arange(len(table)) >= SETTLE
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = 100.0 * np.abs(load / static - 1.0)
        sel = after & np.isfinite(rel)
        dyn = 100.0 * np.abs(per_rev / dynamic - 1.0)
        vs_static = 100.0 * np.abs(per_rev / static - 1.0)
        err = np.abs(load - static)
        cover = after & np.isfinite(err) & np.isfinite(std)
        slip_err = _column(table, "slip_angle") - slip_true
        tread_err = _column(table, "tread_depth") - tread_true
        tread_std = _column(table, "tread_depth_std")
    slip_ok = np.isfinite(slip_err)
    tread_sel = np.isfinite(tread_err) & (np.arange(len(table)) >= len(table) // 2)
    flags = table["flags"].astype(str) if "flags" in table else pd.Series([], dtype=str)

    def mean(x: np.ndarray, m: np.ndarray) -> float:
        return float(np.mean(x[m])) if m.any() else math.nan

    return {
        "n_revolutions": float(len(table)),
        "load_error": _get(s, "load", "error_mean"),
        "load_error_max": _get(s, "load", "error_max"),
        "load_convergence_summary": _get(s, "load", "convergence"),
        "load_error_table": mean(rel, sel),
        "load_error_table_p95": float(np.percentile(rel[sel], 95)) if sel.any() else math.nan,
        "load_revolution_error": mean(dyn, after & np.isfinite(dyn)),
        "load_revolution_vs_static": mean(vs_static, after & np.isfinite(vs_static)),
        "convergence": convergence(load, static),
        "coverage_1sigma": mean((err <= std).astype(float), cover),
        "coverage_2sigma": mean((err <= 2.0 * std).astype(float), cover),
        "slip_rms": float(np.sqrt(np.mean(slip_err[slip_ok] ** 2))) if slip_ok.any() else math.nan,
        "slip_max": float(np.max(np.abs(slip_err[slip_ok]))) if slip_ok.any() else math.nan,
        "slip_rms_summary": _get(s, "slip_angle", "error_rms"),
        "tread_rms": (float(np.sqrt(np.mean(tread_err[tread_sel] ** 2)))
                      if tread_sel.any() else math.nan),
        "tread_coverage_1sigma": mean((np.abs(tread_err) <= tread_std).astype(float),
                                      tread_sel & np.isfinite(tread_std)),
        "flagged": float((flags != "").mean()) if len(flags) else math.nan,
        "gated": float(flags.str.contains("outlier").mean()) if len(flags) else math.nan,
    }


def table3(campaign_dir: Path) -> dict[str, float]:
    """Table 3's sensitivities of the mean ``radial_deflection`` on the campaign [%]."""
    from smarttire.pipeline import campaign_features

    table = campaign_features([campaign_dir]).table
    need = {"load", "pressure", "radial_deflection"}
    if not need <= set(table.columns):
        return {"table3_load": math.nan, "table3_pressure": math.nan}
    t = table[np.isfinite(table["radial_deflection"].to_numpy(dtype=float))]
    if "flags" in t:
        t = t[t["flags"].astype(str) == ""]
    loads = np.sort(t["load"].unique())
    pressures = np.sort(t["pressure"].unique())

    def pct(a: float, b: float) -> float:
        return abs(b - a) / min(abs(a), abs(b)) * 100.0 if a and b else math.nan

    def mean(**where: float) -> float:
        sel = np.ones(len(t), dtype=bool)
        for name, value in where.items():
            sel &= np.isclose(t[name].to_numpy(dtype=float), value)
        return float(t["radial_deflection"][sel].mean()) if sel.any() else math.nan

    out = {"table3_load": math.nan, "table3_pressure": math.nan}
    if loads.size >= 2 and pressures.size >= 1:
        p_mid = pressures[pressures.size // 2]
        out["table3_load"] = pct(mean(load=loads[0], pressure=p_mid),
                                 mean(load=loads[-1], pressure=p_mid))
    if pressures.size >= 2 and loads.size >= 1:
        f_mid = loads[loads.size // 2]
        out["table3_pressure"] = pct(mean(load=f_mid, pressure=pressures[-1]),
                                     mean(load=f_mid, pressure=pressures[0]))
    return out


def method_metrics(model: Any, name: str, rec: Any) -> dict[str, Any]:
    """Every fitted method on one drive (``smarttire.compare``: the same runner as
    ``estimate --method``): its error, the paper's, the chosen one's, the best, and
    the chosen method's cross-validated error on the campaign."""
    from smarttire.compare import compare

    out: dict[str, Any] = {}
    table = compare(model, {name: rec}, repeat=1).table
    if table.empty:
        return out
    for row in table.itertuples():
        out[f"m_{row.method}"] = float(row.error_mean)  # type: ignore[arg-type]
    for quantity, paper in (("load", "deflection_rls"), ("slip_angle", "lateral_mlr")):
        part = table[table["quantity"] == quantity]
        if part.empty:
            continue
        errors = part.set_index("method")["error_mean"].astype(float)
        chosen = model.chosen.get(quantity)
        out[f"{quantity}_chosen"] = chosen
        out[f"{quantity}_chosen_error"] = float(errors.get(chosen, math.nan))
        out[f"{quantity}_paper_error"] = float(errors.get(paper, math.nan))
        out[f"{quantity}_best_error"] = float(errors.min())
        out[f"{quantity}_best"] = str(errors.idxmin())
        out[f"{quantity}_cv_error"] = float(
            model.selection.get(chosen, {}).get("cv_error_mean", math.nan))
    return out


def _slip_rms_without_camber(rec: Any, model: Any) -> float:
    """Slip angle RMS error [deg] of ``rec`` when it does not give its camber."""
    from smarttire.pipeline import evaluate
    from smarttire.recording import Recording

    if rec.constant("camber") is None or not model.camber:
        return math.nan
    meta = {k: v for k, v in rec.metadata.items() if k != "camber"}
    bare = Recording({n: rec[n] for n in rec.channel_names}, rec.sample_rate, meta)
    return drive_metrics(evaluate(bare, model), bare)["slip_rms"]


def run_world(seed: int, quick: bool, load_walk: float | None = None,
              bandwidths: tuple[float, ...] | None = None,
              rig_cambers: tuple[float, ...] = ()) -> dict[str, Any]:
    """Write, calibrate and evaluate one world; never raises."""
    import warnings

    from smarttire import io
    from smarttire.pipeline import calibrate, evaluate
    from smarttire.simulate.world import draw_world, write_world

    t0 = time.perf_counter()
    world = draw_world(seed)
    row: dict[str, Any] = {"seed": seed, **{f"p_{k}": v for k, v in world.parameters().items()}}
    drives: list[dict[str, Any]] = []
    try:
        with tempfile.TemporaryDirectory(prefix=f"world{seed}-") as tmp, \
                warnings.catch_warnings():
            warnings.simplefilter("ignore")
            paths = write_world(tmp, seed, quick=quick, world=world, rig_cambers=rig_cambers)
            t_write = time.perf_counter() - t0
            model = calibrate([paths["campaign"]], **(
                {} if load_walk is None else {"load_walk": load_walk}),
                **({} if bandwidths is None else {"load_bandwidths": bandwidths}))
            row.update(table3(paths["campaign"]))
            for name, path in paths.items():
                if name in ("world", "campaign"):
                    continue
                rec = io.read(path)
                try:
                    metrics = drive_metrics(evaluate(rec, model), rec)
                    metrics.update(method_metrics(model, name, rec))
                    metrics["slip_rms_no_camber"] = _slip_rms_without_camber(rec, model)
                    drives.append({"seed": seed, "scenario": name, **metrics})
                except Exception as exc:
                    drives.append({"seed": seed, "scenario": name, "error": repr(exc)})
        row["write_seconds"] = t_write
    except Exception as exc:
        row["error"] = f"{exc!r} | {traceback.format_exc(limit=3)}"
    frame = pd.DataFrame(drives)

    def agg(name: str, how: str) -> float:
        if name not in frame or frame[name].isna().all():
            return math.nan
        col = frame[name].astype(float)
        return float(col.mean() if how == "mean" else col.max())

    for name in ("load_error", "load_error_table", "load_error_table_p95",
                 "load_revolution_error", "load_revolution_vs_static", "coverage_1sigma",
                 "coverage_2sigma", "slip_rms", "slip_rms_no_camber", "tread_rms",
                 "tread_coverage_1sigma", "flagged",
                 "gated"):
        row[name] = agg(name, "mean")
    for name in ("load_chosen_error", "load_paper_error", "load_best_error", "load_cv_error",
                 "slip_angle_chosen_error", "slip_angle_paper_error",
                 "slip_angle_best_error", "slip_angle_cv_error"):
        row[name] = agg(name, "mean")
    if "load_chosen" in frame and frame["load_chosen"].notna().any():
        row["load_chosen"] = str(frame["load_chosen"].dropna().iloc[0])
        row["slip_chosen"] = str(frame["slip_angle_chosen"].dropna().iloc[0]) \
            if "slip_angle_chosen" in frame and frame["slip_angle_chosen"].notna().any() else ""
    row["load_error_worst_drive"] = agg("load_error", "max")
    row["convergence"] = (float(frame["convergence"].median())
                          if "convergence" in frame and frame["convergence"].notna().any()
                          else math.nan)
    row["convergence_worst"] = agg("convergence", "max")
    row["slip_max"] = agg("slip_max", "max")
    row["drive_errors"] = int(frame["error"].notna().sum()) if "error" in frame else 0
    row["seconds"] = time.perf_counter() - t0
    return {"world": row, "drives": drives}


# -- over worlds ----------------------------------------------------------------------


def _fmt(x: float) -> str:
    if not np.isfinite(x):
        return "–"
    return f"{x:.3g}" if abs(x) < 1000 else f"{x:.0f}"


def summary_table(worlds: pd.DataFrame) -> list[str]:
    """Markdown rows: median, 95th percentile and worst over worlds of each metric."""
    lines = ["| metric | unit | median | 95th pct | worst | paper |", "|---|---|---|---|---|---|"]
    best_low = {"coverage_1sigma", "coverage_2sigma", "tread_coverage_1sigma"}  # worst: lowest
    paper = {"load_error": "2.6", "load_error_table": "2.6", "convergence": "20",
             "convergence_worst": "20",
             "slip_rms": "±0.2", "slip_max": "±0.2", "table3_load": "80–90",
             "table3_pressure": "10–15"}
    for name, label, unit in METRICS:
        x = worlds[name].astype(float).to_numpy() if name in worlds else np.array([np.nan])
        x = x[np.isfinite(x)]
        if x.size == 0:
            med = p95 = worst = math.nan
        else:
            med = float(np.median(x))
            p95 = float(np.percentile(x, 5 if name in best_low else 95))
            worst = float(x.min() if name in best_low else x.max())
        lines.append(f"| {label} | {unit} | {_fmt(med)} | {_fmt(p95)} | {_fmt(worst)} "
                     f"| {paper.get(name, '')} |")
    return lines


def parameter_spread(worlds: pd.DataFrame) -> list[str]:
    """Markdown rows: min, median and max over worlds of each drawn parameter."""
    lines = ["| parameter | min | median | max |", "|---|---|---|---|"]
    for col in [c for c in worlds.columns if c.startswith("p_")]:
        x = pd.to_numeric(worlds[col], errors="coerce")
        if x.notna().any():
            lines.append(f"| {col[2:]} | {_fmt(x.min())} | {_fmt(x.median())} "
                         f"| {_fmt(x.max())} |")
        else:
            values = sorted(set(worlds[col].astype(str)))
            lines.append(f"| {col[2:]} | {len(values)} values: {', '.join(values[:6])}"
                         f"{' …' if len(values) > 6 else ''} | | |")
    return lines


def drivers(worlds: pd.DataFrame, metric: str, k: int = 3) -> list[tuple[str, float, float]]:
    """The ``k`` drawn parameters with the largest |Spearman ρ| against ``metric``."""
    from scipy.stats import spearmanr

    if metric not in worlds:
        return []
    y = pd.to_numeric(worlds[metric], errors="coerce")
    out = []
    for col in [c for c in worlds.columns if c.startswith("p_")]:
        x = pd.to_numeric(worlds[col], errors="coerce")
        ok = x.notna() & y.notna() & np.isfinite(x) & np.isfinite(y)
        if ok.sum() < 5 or x[ok].nunique() < 3 or y[ok].nunique() < 3:
            continue
        rho, p = spearmanr(x[ok], y[ok])
        if np.isfinite(rho):
            out.append((col[2:], float(rho), float(p)))
    return sorted(out, key=lambda r: -abs(r[1]))[:k]


def _sorted(frame: pd.DataFrame, name: str) -> np.ndarray:
    """The column's finite values, sorted (empty when it is missing)."""
    if name not in frame:
        return np.empty(0)
    x = pd.to_numeric(frame[name], errors="coerce").to_numpy(dtype=np.float64)
    return np.sort(x[np.isfinite(x)])


def _ecdf(ax: Any, x: np.ndarray, **kwargs: Any) -> Any:
    """Empirical distribution of ``x`` (sorted) as a step from 0 to 1."""
    return ax.step(np.r_[x[0], x], np.r_[0.0, np.arange(1, x.size + 1) / x.size],
                   where="post", **kwargs)


def figure(worlds: pd.DataFrame, drives: pd.DataFrame, path: Path) -> None:
    """Error distributions over worlds, the paper's figures marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    ax = axes[0, 0]
    for name, label in (("load_error", "summary error_mean"),
                        ("load_error_table", "tracked vs quasi-static"),
                        ("load_revolution_error", "per revolution vs dynamic")):
        x = _sorted(worlds, name)
        if len(x):
            _ecdf(ax, x, label=label)
    ax.axvline(PAPER_LOAD, color="k", ls="--", label=f"paper {PAPER_LOAD} %")
    ax.set(xlabel="load error per world, mean over drives [%]", ylabel="share of worlds",
           title="Load error over worlds")
    ax.legend(fontsize=8)

    ax = axes[0, 1]
    if "load_error" in drives and "scenario" in drives:
        groups = [(s, g["load_error"].dropna().to_numpy(dtype=float))
                  for s, g in drives.groupby("scenario", sort=False)]
        groups = [(s, x) for s, x in groups if x.size]
        if groups:
            ax.boxplot([x for _, x in groups])
            ax.set_xticks(range(1, len(groups) + 1), [s for s, _ in groups])
    ax.axhline(PAPER_LOAD, color="k", ls="--")
    ax.set(ylabel="load error, summary error_mean [%]", title="Load error by drive")
    ax.tick_params(axis="x", labelrotation=30, labelsize=8)

    ax = axes[1, 0]
    for name, label in (("slip_rms", "RMS"), ("slip_max", "max")):
        x = _sorted(worlds, name)
        if len(x):
            _ecdf(ax, x, label=label)
    ax.axvline(PAPER_SLIP, color="k", ls="--", label=f"paper ±{PAPER_SLIP}°")
    ax.set(xlabel="slip angle error per world [deg]", ylabel="share of worlds",
           title="Slip angle error over worlds")
    ax.legend(fontsize=8)

    ax = axes[1, 1]
    for name, ref, label in (("coverage_1sigma", 0.683, "within 1σ"),
                             ("coverage_2sigma", 0.954, "within 2σ")):
        x = _sorted(worlds, name)
        if len(x):
            line = _ecdf(ax, x, label=label)
            ax.axvline(ref, color=line[0].get_color(), ls=":")
    ax.set(xlabel="share of revolutions (dotted: a Gaussian's)", ylabel="share of worlds",
           title="σ coverage of the load estimate", xlim=(0, 1))
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def selection_lines(worlds: pd.DataFrame, drives: pd.DataFrame) -> list[str]:
    """How the cross-validated choice did: against the best method of each drive, the
    paper's, and how well the campaign's CV error predicted the drives' error."""
    out = ["## The cross-validated choice", ""]
    for quantity, unit in (("load", "%"), ("slip_angle", "deg")):
        need = [f"{quantity}_{k}_error" for k in ("chosen", "best", "paper")]
        if not all(c in drives for c in need):
            continue
        d = drives.dropna(subset=need)
        if d.empty:
            continue
        chosen, best, paper = (d[c].astype(float).to_numpy() for c in need)
        near = np.mean(chosen <= 1.1 * best + 1e-12)
        beats = np.mean(chosen <= paper + 1e-12)
        out.append(f"- {quantity}: chosen within 10 % of the best method on "
                   f"{100 * near:.0f} % of {len(d)} drives; at least as good as the paper's "
                   f"on {100 * beats:.0f} %; median chosen {np.median(chosen):.3g} {unit}, "
                   f"paper {np.median(paper):.3g} {unit}, best {np.median(best):.3g} {unit}.")
        cv = f"{quantity}_cv_error"
        if cv in worlds and f"{quantity}_chosen_error" in worlds:
            w = worlds[[cv, f"{quantity}_chosen_error"]].astype(float).dropna()
            if len(w):
                ratio = (w[f"{quantity}_chosen_error"] / w[cv]).to_numpy()
                out.append(f"  held-out error / CV error of the chosen method over worlds: "
                           f"median {np.median(ratio):.2f}, 95th percentile "
                           f"{np.percentile(ratio, 95):.2f}; within a factor 1.5 in "
                           f"{100 * np.mean((ratio <= 1.5) & (ratio >= 1 / 1.5)):.0f} % of "
                           "worlds.")
        picks = worlds.get(f"{'slip' if quantity == 'slip_angle' else quantity}_chosen")
        if picks is not None:
            counts = picks.dropna().astype(str).value_counts()
            out.append("  chosen: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    return [*out, ""]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=None, help="worlds (default 30, 5 with --quick)")
    parser.add_argument("--quick", action="store_true",
                        help="5 worlds, quick campaigns and short drives")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--first-seed", type=int, default=0, help="seed of the first world")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/worlds"))
    parser.add_argument("--load-walk", type=float, default=None,
                        help="the load tracker's random walk [fraction of the load per √s] "
                             "(default: the pipeline's LOAD_WALK), for the bandwidth trade-off; "
                             "used by the single-model tracker (--bandwidths '')")
    parser.add_argument("--bandwidths", default=None,
                        help="the multiple-model load tracker's random walks, comma-separated "
                             "[fractions of the load per √s] (default: the pipeline's "
                             "LOAD_BANDWIDTHS); '' for the single random walk --load-walk")
    parser.add_argument("--rig-cambers", default="",
                        help="cambers [deg] of conditions added to each world's rig campaign, "
                             "comma-separated (default none: a rig that does not tilt the "
                             "wheel); the slip angle then loses camber's share where a drive "
                             "gives its camber")
    args = parser.parse_args(argv)
    n = args.n if args.n is not None else (5 if args.quick else 30)
    seeds = list(range(args.first_seed, args.first_seed + n))
    args.out.mkdir(parents=True, exist_ok=True)

    from tqdm import tqdm

    t0 = time.perf_counter()
    results: list[dict[str, Any]] = []
    show = sys.stderr.isatty()
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool, \
            tqdm(total=n, disable=not show, desc="worlds", unit="world") as bar:
        bandwidths = None if args.bandwidths is None else tuple(
            float(b) for b in args.bandwidths.split(",") if b.strip())
        rig_cambers = tuple(float(c) for c in args.rig_cambers.split(",") if c.strip())
        futures = [pool.submit(run_world, s, args.quick, args.load_walk, bandwidths,
                               rig_cambers) for s in seeds]
        for fut in as_completed(futures):
            results.append(fut.result())
            bar.update()
    wall = time.perf_counter() - t0

    worlds = pd.DataFrame([r["world"] for r in results]).sort_values("seed")
    drives = pd.DataFrame([d for r in results for d in r["drives"]])
    if len(drives):
        drives = drives.sort_values(["seed", "scenario"])
    worlds.to_csv(args.out / "worlds.csv", index=False)
    drives.to_csv(args.out / "drives.csv", index=False)
    figure(worlds, drives, args.out / "worlds.png")

    lines = [f"# Accuracy over {n} randomized worlds", "",
             f"Seeds {seeds[0]}–{seeds[-1]}, {'quick' if args.quick else 'full'} campaigns "
             f"and drives, {args.jobs} processes: {wall:.0f} s wall time, "
             f"{worlds['seconds'].median():.1f} s per world (median, one process)"
             + (f"; rig campaigns with camber conditions at {args.rig_cambers} deg"
                if args.rig_cambers.strip() else "; rig campaigns at zero camber") + ".", ""]
    failed = worlds[worlds.get("error", pd.Series(index=worlds.index, dtype=object)).notna()]
    if len(failed):
        lines += [f"{len(failed)} world(s) failed: "
                  + "; ".join(f"seed {r.seed}: {str(r.error).split(' | ')[0]}"
                              for r in failed.itertuples()), ""]
    lines += [*summary_table(worlds), ""]
    lines += selection_lines(worlds, drives)
    for metric, label in (("load_error", "load error"), ("slip_rms", "slip angle error (RMS)")):
        top = drivers(worlds, metric)
        lines.append(f"What the {label} follows most (Spearman ρ over worlds): "
                     + (", ".join(f"{name} ρ = {rho:+.2f} (p = {p:.2g})" for name, rho, p in top)
                        if top else "too few worlds"))
        lines.append("")
    if n < 10:
        lines += [f"(With {n} worlds a rank correlation is noise: among some 50 parameters, "
                  "|ρ| = 1 turns up by chance. Read it at 30 worlds.)", ""]
    lines += ["## Spread of the drawn parameters", "", *parameter_spread(worlds), ""]
    text = "\n".join(lines) + "\n"
    (args.out / "worlds.md").write_text(text)
    print(text)
    print(f"wrote {args.out / 'worlds.csv'}, {args.out / 'drives.csv'}, "
          f"{args.out / 'worlds.md'}, {args.out / 'worlds.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
