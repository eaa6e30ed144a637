"""``smarttire demo``: the whole story on built-in data.

:func:`run_demo` simulates a campaign with the default tyre, calibrates the
model on it, simulates drives it never saw (other seeds, other load and speed
sequences), estimates and evaluates each, and sets the result beside Singh &
Taheri's (section 4.1–4.2: load error 2.6 % with the deflection model and
RLS, 5.3 % with the contact length model, convergence within 20 revolutions,
slip angle within ±0.2°) in a table, the counterparts of the paper's figures
and one self-contained HTML report.

Every number of the table is computed in the run; the only constants are the
paper's values (:data:`PAPER`) and the project's targets (:data:`TARGETS`,
from the estimator issue), both labelled as such.

Output folder::

    OUTDIR/campaign/       the simulated campaign (recordings, campaign.csv)
    OUTDIR/model.json      the calibrated model
    OUTDIR/tables/         per-revolution tables of each drive, comparison.csv,
                           sensitivity.csv (Table 3)
    OUTDIR/figures/        fig04 … fig13, table3, estimates of each drive (PNG)
    OUTDIR/report.html     everything above in one file
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from smarttire.constants import KMH
from smarttire.errors import DataError
from smarttire.io._files import atomic_paths
from smarttire.io.tables import write_table
from smarttire.pipeline import calibrate, campaign_data, evaluate
from smarttire.progress import progress as bar
from smarttire.progress import progress_factory
from smarttire.report import (
    Section,
    campaign_recordings,
    campaign_sections,
    figure_estimates,
    figure_integration,
    figure_png,
    figure_revolution,
    figure_rls,
    recording_sections,
    render_html,
    sensitivity_table,
)
from smarttire.simulate import simulate_condition, simulate_drive, write_campaign

__all__ = ["DRIVES", "PAPER", "TARGETS", "DemoResult", "DriveSpec", "run_demo"]



@dataclass(frozen=True)
class DriveSpec:
    """A held-out drive of the demo.

    Attributes
    ----------
    name : str
        Column name in the table.
    scenario : str
        One of :data:`smarttire.simulate.SCENARIOS`.
    overrides : dict
        Base values passed to :func:`~smarttire.simulate.simulate_drive`
        (``tread_depth`` [mm], ...).
    description : str
    """

    name: str
    scenario: str
    overrides: dict[str, float] = field(default_factory=dict)
    description: str = ""

    @property
    def slug(self) -> str:
        """The name as a file name."""
        return "".join(c if c.isalnum() else "_" for c in self.name).strip("_")


#: The drives: straight with load steps, a speed ramp, a slip sweep, a worn tyre.
DRIVES: tuple[DriveSpec, ...] = (
    DriveSpec("load steps", "load-steps", {},
              "60 km/h, load steps of ±20–30 % (passengers, cargo), road roughness"),
    DriveSpec("speed ramp", "speed-ramp", {},
              "30 → 100 km/h, braking to 40 km/h, with longitudinal load transfer"),
    DriveSpec("slip sweep", "slip-sweep", {},
              "slow triangle sweep of the slip angle over ±6°"),
    DriveSpec("worn tread 3 mm", "straight", {"tread_depth": 3.0},
              "straight at 60 km/h on a tyre worn to 3 mm"),
)

#: The paper's values (Singh & Taheri, section 4): metric -> (value, text).
PAPER: dict[str, tuple[float, str]] = {
    "load_error": (2.6, "2.6"),
    "load_error_paper": (2.6, "2.6"),
    "slip_angle_rms_paper": (0.2, "±0.2"),
    "load_error_contact_length": (5.3, "5.3"),
    "convergence": (20.0, "20"),
    "slip_angle_rms": (0.2, "±0.2"),
    "slip_angle_max": (0.2, "±0.2"),
}

#: The project's targets (the estimator issue): metric -> (bound, text).
TARGETS: dict[str, tuple[float, str]] = {
    "load_error": (1.5, "< 1.5"),
    "convergence": (10.0, "≤ 10"),
    "slip_angle_rms": (0.03, "< 0.03"),
    "slip_angle_max": (0.3, "< 0.3"),
}

#: Rows of the table: key, label, unit, (summary quantity, metric).
METRICS: tuple[tuple[str, str, str, tuple[str, str]], ...] = (
    ("load_error", "load error, chosen method (after warm-up)", "%",
     ("load", "error_after_warmup")),
    ("load_error_paper", "load error, the paper's deflection_rls (after warm-up)", "%",
     ("load_paper", "error_after_warmup")),
    ("load_error_steady", "load error, chosen, without manoeuvre transients", "%",
     ("load", "error_steady")),
    ("load_error_contact_length", "load error, contact length (after warm-up)", "%",
     ("load_contact_length", "error_after_warmup")),
    ("load_revolution_error", "per-revolution load against the dynamic load", "%",
     ("load_revolution", "error_after_warmup")),
    ("convergence", "convergence, chosen method", "rev", ("load", "convergence")),
    ("recovery", "recovery after a manoeuvre, chosen method", "rev", ("load", "recovery")),
    ("coverage_1sigma", "share within 1 load_std (68 % if calibrated)", "-",
     ("load", "coverage_1sigma")),
    ("slip_angle_rms", "slip angle error, RMS, chosen method", "deg",
     ("slip_angle", "error_rms")),
    ("slip_angle_rms_paper", "slip angle error, RMS, the paper's lateral_mlr", "deg",
     ("slip_angle_paper", "error_rms")),
    ("slip_angle_max", "slip angle error, max, chosen method", "deg",
     ("slip_angle", "error_max")),
    ("tread_depth_rms", "tread depth error, RMS", "mm", ("tread_depth", "error_rms")),
)


@dataclass
class DemoResult:
    """What :func:`run_demo` made.

    Attributes
    ----------
    outdir : pathlib.Path
    campaign : pathlib.Path
        Folder of the simulated campaign.
    model_path : pathlib.Path
    report : pathlib.Path
        The HTML report.
    figures : dict of str to pathlib.Path
        PNG files by name (``fig04_revolution``, ...).
    tables : dict of str to pathlib.Path
        CSV files by name.
    comparison : pandas.DataFrame
        "paper vs smarttire": one row per metric (``metric`` key, ``label``,
        ``unit``), one column per drive, ``paper`` (NaN where the paper gives
        no number) and ``target``.
    summaries : dict
        The evaluation summary of each drive
        (:attr:`smarttire.pipeline.Evaluation.summary`).
    sensitivity : pandas.DataFrame
        Table 3 computed from the campaign (:func:`smarttire.report.
        sensitivity_table`).
    timings : dict of str to float
        Wall time of each step [s], and ``total``.
    """

    outdir: Path
    campaign: Path
    model_path: Path
    report: Path
    figures: dict[str, Path]
    tables: dict[str, Path]
    comparison: pd.DataFrame
    summaries: dict[str, dict[str, dict[str, float]]]
    sensitivity: pd.DataFrame
    timings: dict[str, float]

    @property
    def drives(self) -> list[str]:
        """Names of the drive columns of :attr:`comparison`."""
        return [c for c in self.comparison.columns
                if c not in ("metric", "label", "unit", "paper", "target")]

    def format_table(self) -> str:
        """The comparison as fixed-width text (what ``smarttire demo`` prints)."""
        return format_comparison(self.comparison)


def _value_text(value: float, unit: str) -> str:
    if not math.isfinite(value):
        return "–"
    if unit == "rev":
        return f"{value:.0f}"
    return f"{value:.2f}" if unit in ("%", "mm") else f"{value:.3f}"


def format_comparison(comparison: pd.DataFrame) -> str:
    """Fixed-width text of a comparison table (see :class:`DemoResult`)."""
    drives = [c for c in comparison.columns
              if c not in ("metric", "label", "unit", "paper", "target")]
    header = ["metric", "unit", *drives, "paper", "target"]
    rows = [header]
    for rec in comparison.to_dict("records"):
        key = str(rec["metric"])
        paper = PAPER.get(key, (math.nan, "–"))[1]
        target = TARGETS.get(key, (math.nan, "–"))[1]
        rows.append([str(rec["label"]), str(rec["unit"]),
                     *[_value_text(float(rec[d]), str(rec["unit"])) for d in drives],
                     paper, target])
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = []
    for j, r in enumerate(rows):
        cells = [r[0].ljust(widths[0]), r[1].ljust(widths[1])]
        cells += [c.rjust(w) for c, w in zip(r[2:], widths[2:], strict=True)]
        lines.append("  ".join(cells).rstrip())
        if j == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def comparison_table(summaries: dict[str, dict[str, dict[str, float]]]) -> pd.DataFrame:
    """The "paper vs smarttire" table from the evaluation summaries of the drives.

    Parameters
    ----------
    summaries : dict
        Drive name -> :attr:`smarttire.pipeline.Evaluation.summary`.

    Returns
    -------
    pandas.DataFrame
        See :attr:`DemoResult.comparison`.
    """
    rows = []
    for key, label, unit, (quantity, metric) in METRICS:
        row: dict[str, Any] = {"metric": key, "label": label, "unit": unit}
        for drive, summary in summaries.items():
            row[drive] = float(summary.get(quantity, {}).get(metric, math.nan))
        row["paper"] = PAPER.get(key, (math.nan, ""))[0]
        row["target"] = TARGETS.get(key, (math.nan, ""))[0]
        rows.append(row)
    return pd.DataFrame(rows)


def _clear_campaign(folder: Path) -> None:
    """Remove the recordings of an earlier demo campaign in ``folder``.

    Only the files that folder's ``campaign.csv`` lists (and the index) are
    removed; a non-empty folder without an index is not ours and is an error.
    """
    if not folder.exists():
        return
    index = folder / "campaign.csv"
    if not index.exists():
        if any(folder.iterdir()):
            raise DataError("the folder exists and is not a smarttire campaign; choose "
                            "another output folder", str(folder))
        return
    try:
        files = pd.read_csv(index)["file"].astype(str).tolist()
    except (KeyError, ValueError, OSError) as exc:
        raise DataError(f"cannot read the earlier campaign's index ({exc})", str(index)) from None
    from smarttire.io.outputs import check_replace

    check_replace(index)
    for name in files:
        check_replace(folder / os.path.basename(name))  # within a command: ours only
    for name in files:
        (folder / os.path.basename(name)).unlink(missing_ok=True)
    index.unlink()


Progress = Callable[[Iterable[Any], int], Iterable[Any]]


def run_demo(
    outdir: str | os.PathLike[str],
    *,
    quick: bool = False,
    seed: int = 0,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
    drives: Sequence[DriveSpec] = DRIVES,
) -> DemoResult:
    """Simulate, calibrate, estimate, evaluate, and write the figures and the report.

    Parameters
    ----------
    outdir : path
        Output folder (created; an earlier demo's files in it are replaced).
    quick : bool
        The reduced setting for tests: the same campaign and drives (so the
        same numbers in the table), but the report leaves out the sections of
        each drive (summary, errors, flags), which saves about a quarter of
        the time. A smaller campaign or shorter drives would measure the
        setting rather than the estimator: on the simulator's ``small``
        design (slip angles ±4° at one load) the ±6° slip sweep extrapolates
        (max error 0.35°), and 8 s drives put five load steps into 70
        revolutions, so the step transients weigh twice as much in the load
        error.
    seed : int
        Seed of the campaign; drive ``i`` uses ``seed + 1000 + i`` and the
        signal figures ``seed + 2000``, so no drive shares a seed with the
        campaign.
    progress : bool
        Show progress bars when stderr is a terminal (never when piped).
    log : callable, optional
        Called with one line of text after each step.
    drives : sequence of DriveSpec
        The held-out drives (default :data:`DRIVES`).

    Returns
    -------
    DemoResult
    """
    say = log or (lambda _line: None)
    enabled = None if progress else False
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    out = Path(outdir)
    campaign_dir = out / "campaign"
    fig_dir, table_dir = out / "figures", out / "tables"
    for folder in (out, fig_dir, table_dir):
        folder.mkdir(parents=True, exist_ok=True)

    # 1. campaign
    t = time.perf_counter()
    _clear_campaign(campaign_dir)
    design = "default"
    files = write_campaign(campaign_dir, seed=seed, design=design, progress=enabled)
    timings["campaign"] = time.perf_counter() - t
    say(f"campaign: {len(files)} recordings ({design} design, seed {seed}) -> "
        f"{campaign_dir} [{timings['campaign']:.1f} s]")

    # 2. calibration
    t = time.perf_counter()
    features = campaign_data(files, progress=progress_factory("campaign", enabled))
    model = calibrate(files, data=features, progress=progress_factory("calibrate", enabled))
    model_path = model.save(out / "model.json")
    timings["calibrate"] = time.perf_counter() - t
    stats = model.deflection.stats_
    say(f"calibrated: deflection model R² {stats['r2']:.4f}, "
        f"{model.campaign.get('n_clean_revolutions', '?')} clean revolutions; chosen by "
        "cross-validation: " + ", ".join(f"{k} {v}" for k, v in model.chosen.items())
        + f" -> {model_path} [{timings['calibrate']:.1f} s]")

    # 3. held-out drives
    t = time.perf_counter()
    summaries: dict[str, dict[str, dict[str, float]]] = {}
    tables: dict[str, Path] = {}
    drive_sections: list[Section] = []
    drive_figures: dict[str, dict[str, bytes]] = {}
    for i, spec in enumerate(bar(drives, len(drives), "drives", enabled)):
        overrides: dict[str, Any] = dict(spec.overrides)
        rec = simulate_drive(spec.scenario, seed=seed + 1000 + i, **overrides)
        ev = evaluate(rec, model)
        summaries[spec.name] = dict(ev.summary)
        # The paper's own methods on the same drive, beside the chosen ones.
        for quantity, paper_method in (("load", "deflection_rls"),
                                       ("slip_angle", "lateral_mlr")):
            if paper_method in model.methods and quantity in ev.summary:
                paper_ev = evaluate(rec, model, method=paper_method)
                summaries[spec.name][f"{quantity}_paper"] = paper_ev.summary[quantity]
        tables[f"estimate_{spec.slug}"] = write_table(
            ev.table, table_dir / f"estimate_{spec.slug}.csv")
        figs: dict[str, bytes] = {}
        if quick:
            figs["estimates"] = figure_png(figure_estimates(ev.table, spec.name, model=model))
            figs["rls"] = figure_png(figure_rls(ev.table, spec.name, model=model))
        else:
            head = Section(f"Drive: {spec.name}")
            head.add_text(f"{spec.description}; scenario {spec.scenario!r}, seed "
                          f"{seed + 1000 + i}, {rec.duration:.0f} s, {len(ev.table)} "
                          "revolutions.")
            drive_sections.append(head)
            drive_sections += recording_sections(rec, model, spec.name, figs, level=3,
                                                 evaluation=ev, signal=False)
        drive_figures[spec.name] = figs
    timings["drives"] = time.perf_counter() - t
    say(f"drives: {len(drives)} simulated, estimated and evaluated "
        f"[{timings['drives']:.1f} s]")

    # 4. the comparison, Table 3, the figures
    t = time.perf_counter()
    comparison = comparison_table(summaries)
    comparison.to_csv(table_dir / "comparison.csv", index=False)
    tables["comparison"] = table_dir / "comparison.csv"
    sensitivity = sensitivity_table(features.table)
    sensitivity.to_csv(table_dir / "sensitivity.csv", index=False)
    tables["sensitivity"] = table_dir / "sensitivity.csv"
    figures: dict[str, bytes] = {}
    slip_recordings = campaign_recordings(features.files, features.table)
    campaign_part = campaign_sections(features.table, model, slip_recordings, figures)
    condition = simulate_condition(5000.0, 220.0, 8.0, 2.0, 60.0 * KMH, 8,
                                   seed=seed + 2000)
    figures["fig04_revolution"] = figure_png(figure_revolution(
        condition, title="5 kN, 220 kPa, 8 mm, 2° slip, 60 km/h"))
    figures["fig08_integration"] = figure_png(figure_integration(condition,
                                                                 settings=model.features))
    load_drive = next((d.name for d in drives if d.scenario == "load-steps"), drives[0].name)
    figures["fig11_rls_load"] = drive_figures[load_drive]["rls"]
    for spec in drives:
        figures[f"estimates_{spec.slug}"] = drive_figures[spec.name]["estimates"]
    fig_paths: dict[str, Path] = {}
    for name in sorted(figures):
        path = fig_dir / f"{name}.png"
        with atomic_paths(path) as (tmp,):
            tmp.write_bytes(figures[name])
        fig_paths[name] = path
    signal = Section("The signal and its integration (Figures 4 and 8)")
    signal.add_text("A held-out steady condition: 5 kN, 220 kPa, 8 mm tread, 2° slip, "
                    "60 km/h.")
    signal.add_figure(figures["fig04_revolution"], "Figure 4")
    signal.add_figure(figures["fig08_integration"], "Figure 8")
    rls = Section(f"Load tracking (Figure 11): {load_drive}")
    rls.add_figure(figures["fig11_rls_load"], "Figure 11")
    if quick:
        brief = Section("Drives: estimates against the labels")
        for spec in drives:
            brief.add_text(f"{spec.name}: {spec.description}.")
            brief.add_figure(figures[f"estimates_{spec.slug}"], f"estimates, {spec.name}")
        drive_sections = [brief]
    timings["figures"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t_start

    table_sec = Section("Paper vs smarttire")
    shown = comparison.drop(columns=["metric"]).assign(
        paper=[PAPER.get(k, (0.0, "–"))[1] for k in comparison["metric"]],
        target=[TARGETS.get(k, (0.0, "–"))[1] for k in comparison["metric"]],
    )
    table_sec.add_table(shown, "{:.3g}")
    table_sec.add_text(
        "Calibrated on the simulated campaign, evaluated on drives the model never saw. "
        "The chosen methods are those the calibration's grouped cross-validation picked "
        f"({', '.join(f'{k}: {v}' for k, v in model.chosen.items())}); the paper's own "
        "methods (deflection_rls, lateral_mlr) run on the same drives beside them. "
        "Load error: mean absolute error of the tracked load against the quasi-static "
        "load over every revolution after the first 10, in % of the true load (the "
        "'without manoeuvre transients' row leaves out the revolutions after each manoeuvre "
        "until the error is back within 5 %); the per-revolution load is set against the "
        "dynamic load (road included); convergence: the first revolution after which the "
        "error stays within 5 % until the first manoeuvre (the true load leaving the 5 % "
        "band about its last level: a step or a ramp); recovery: the longest such time "
        "after a manoeuvre. "
        "'paper': Singh & Taheri, section 4 (– where the paper gives no number); "
        "'target': this project's.", "note")
    table_sec.add_text(
        f"campaign: {len(files)} recordings ({design} design); wall time "
        + ", ".join(f"{k} {v:.1f} s" for k, v in timings.items()), "note")
    sections = [table_sec, *campaign_part, signal, rls, *drive_sections]
    text = render_html("smarttire demo: Singh & Taheri's method on simulated data", sections,
                       "Everything on this page was computed in one run of `smarttire demo` "
                       f"(seed {seed}{', quick setting' if quick else ''}); figures numbered "
                       "as in the paper.")
    report_path = out / "report.html"
    with atomic_paths(report_path) as (tmp,):
        tmp.write_text(text, encoding="utf-8")
    say(f"figures: {len(fig_paths)} -> {fig_dir}; report -> {report_path} "
        f"[{timings['figures']:.1f} s]")
    return DemoResult(
        outdir=out, campaign=campaign_dir, model_path=model_path, report=report_path,
        figures=fig_paths, tables=tables, comparison=comparison, summaries=summaries,
        sensitivity=sensitivity, timings=timings,
    )

