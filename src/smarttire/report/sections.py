"""The report's sections: what the HTML report of a recording or a campaign says.

Functions of results already computed: a recording with its evaluation (or
estimate) under a model, a campaign's per-revolution features, the model.
They draw the figures (:mod:`smarttire.report.figures`), compute the tables
(:mod:`smarttire.report.analysis`) and return :class:`~smarttire.report.html.
Section` lists for :func:`~smarttire.report.html.render_html`; they run no
estimation and read no file (:func:`smarttire.report.write_report` does).
"""

from __future__ import annotations

import html
import itertools
import json
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Protocol

import numpy as np
import pandas as pd

from smarttire.estimators.model import CalibratedModel
from smarttire.pipeline import model_origin, origin_lines, ranges_heading, selection_heading
from smarttire.recording import Recording
from smarttire.report.analysis import (
    FEATURE_LABELS,
    PAPER_TABLE3_RANGES,
    flag_summary,
    sensitivity_table,
)
from smarttire.report.figures import (
    figure_contact_length_load,
    figure_contact_length_tread,
    figure_deflection_load,
    figure_estimates,
    figure_integration,
    figure_lateral_features,
    figure_lateral_profiles,
    figure_model_surface,
    figure_revolution,
    figure_rls,
    figure_sensitivity,
)
from smarttire.report.html import Section, figure_png
from smarttire.report.interactive import figure_interactive
from smarttire.report.legends import COEFFICIENT_UNITS, error_unit, estimate_legends
from smarttire.units import QUANTITY_UNITS, count, interval, significant

#: The steps of :func:`recording_sections`, in order, for a progress bar.
RECORDING_STEPS = ("Figure 4", "Figure 8", "estimates", "interactive figures", "Figure 11")

#: Numbers the interactive figures, so their elements' ids are unique in a document.
_FIGURE_IDS = itertools.count()

__all__ = [
    "RECORDING_STEPS",
    "RecordingResult",
    "campaign_sections",
    "error_table",
    "model_notes",
    "model_section",
    "model_table",
    "recording_sections",
    "selection_table",
]


class RecordingResult(Protocol):
    """What :func:`recording_sections` reads of a recording's result: the
    per-revolution ``table`` and the ``warnings`` of
    :class:`smarttire.pipeline.Evaluation` or :class:`smarttire.pipeline.
    EstimateResult` (and the evaluation's ``summary`` of errors, when it has
    one)."""

    table: pd.DataFrame
    warnings: list[str]


def model_table(model: CalibratedModel) -> pd.DataFrame:
    """Fit statistics of every sub-model: R² (no unit), RMSE (in ``unit``, the
    target's), n (revolutions fitted), as text to fixed significant figures."""
    parts = [
        ("deflection (equation 1)", "radial_deflection", model.deflection, "mm", 1e3),
        ("contact length (equation 1 form)", "contact_length", model.contact_length, "mm", 1e3),
        ("slip angle (MLR, section 4.2)", "slip_angle", model.slip_angle, "deg", 1.0),
        ("tread depth (contact length + tread term)", "contact_length", model.tread_depth,
         "mm", 1e3),
    ]
    rows = []
    for name, target, sub, unit, scale in parts:
        if sub is None:
            rows.append({"model": name, "target": target, "R²": np.nan, "RMSE": np.nan,
                         "unit": unit, "n": "not fitted"})
            continue
        stats = sub.stats_
        rows.append({"model": name, "target": target,
                     "R²": significant(float(stats.get("r2", np.nan)), 4),
                     "RMSE": significant(float(stats.get("rmse", np.nan)) * scale, 3),
                     "unit": unit, "n": str(stats.get("n", ""))})
    return pd.DataFrame(rows)


def model_notes(model: CalibratedModel) -> list[str]:
    """One line per method whose fit left out a term the campaign cannot
    identify (one pressure: the pressure terms; :func:`smarttire.models.load.
    unidentified_terms`), naming the method, the terms and why."""
    out = []
    for name, est in model.methods.items():
        fitted = getattr(est, "model_", None)
        notes = getattr(fitted, "notes", None)
        if callable(notes):
            out += [f"method {name}: {note}" for note in notes()]
    return out


def selection_table(model: CalibratedModel) -> pd.DataFrame:
    """Every method's cross-validated error on held-out campaign conditions, and the choice."""
    chosen_by = {name: output for output, name in model.chosen.items()}
    rows = []
    for name, score in model.selection.items():
        rows.append({"quantity": score.get("quantity", ""), "method": name,
                     "CV error mean": float(score.get("cv_error_mean") or np.nan),
                     "CV error p95": float(score.get("cv_error_p95") or np.nan),
                     "unit": score.get("unit", ""), "held out": score.get("n_held_out", 0),
                     "chosen for": chosen_by.get(name, "")})
    table = pd.DataFrame(rows)
    if len(table):
        table = table.sort_values(["quantity", "CV error mean"]).reset_index(drop=True)
    return table


def _shown_selection(model: CalibratedModel) -> pd.DataFrame:
    """:func:`selection_table` with its errors as text, three significant figures
    each (a column reads alike: ``20.0`` beside ``8.51``)."""
    table = selection_table(model)
    for column in ("CV error mean", "CV error p95"):
        table[column] = [significant(v, 3) for v in table[column]]
    return table


def model_section(model: CalibratedModel, title: str = "Model fit statistics") -> Section:
    """The model's choice of methods, fit statistics, coefficients and the campaign it saw."""
    sec = Section(title)
    prior = model_origin(model) == "prior"
    if model.selection:
        caption = selection_heading(model) + (
            "" if prior else ", grouped (whole conditions held out); the lowest mean is "
            "chosen for each quantity")
        sec.add_table(_shown_selection(model), caption=caption)
    else:
        sec.add_text(selection_heading(model), "note")
    sec.add_table(model_table(model),
                  caption="fitted on the size prior's predicted grid: n counts its points, "
                  "not measured revolutions" if prior else None)
    for note in model_notes(model):
        sec.add_text(f"note: {note}", "warn")
    if model.deflection is not None:
        coef = pd.DataFrame([{"term": k, "value": f"{v:.6e}",
                              "unit": COEFFICIENT_UNITS.get(k, "")}
                             for k, v in model.deflection.coef_.items()])
        sec.add_table(coef, caption="equation (1) on the peak radial deflection [m]; "
                      "load in N, pressure in kPa")
    campaign = model.campaign
    lines = origin_lines(model)
    if model.rolling_circumference:
        lines[0] += f"; rolling circumference {model.rolling_circumference * 1e3:.1f} mm"
    for line in lines:
        sec.add_text(line)
    ranges = campaign.get("range", {})
    if ranges:
        sec.add_table(pd.DataFrame([{"quantity": k, "range": interval(v[0], v[1]),
                                     "unit": QUANTITY_UNITS.get(k, "")}
                                    for k, v in ranges.items()]),
                      caption=ranges_heading(model))
    return sec


def _summary_section(recording: Recording, name: str) -> Section:
    s = recording.summary()
    sec = Section(f"Recording: {name}")
    rate = f"{s['sample_rate']:g} Hz" + (" (inferred)" if s["sample_rate_inferred"] else "")
    sec.add_table(pd.DataFrame([
        {"": "n_samples", "value": str(s["n_samples"])},
        {"": "duration", "value": f"{s['duration']:.4g} s"},
        {"": "sample_rate", "value": rate},
        {"": "gaps", "value": f"{s['n_gaps']}"
         + (f", longest {s['longest_gap']:.4g} s" if s["n_gaps"] else "")},
    ]))
    sec.add_table(pd.DataFrame([{"channel": k, **v} for k, v in s["channels"].items()],
                               columns=["channel", "unit", "n_nan", "min", "max"]),
                  caption="channels")
    if s["ranges"]:
        sec.add_table(pd.DataFrame([{"input or label": k, **v} for k, v in s["ranges"].items()],
                                   columns=["input or label", "unit", "source", "min", "max"]),
                      caption="inputs and labels")
    if s["processing"]:
        sec.parts.append("<p>processing:</p><ol>" + "".join(
            f"<li>{html.escape(p)}</li>" for p in s["processing"]) + "</ol>")
    if s["metadata"]:
        text = json.dumps(s["metadata"], indent=1, default=str)
        sec.parts.append(f"<details><summary>metadata</summary><pre>{html.escape(text)}</pre>"
                         "</details>")
    return sec


def error_table(summary: dict[str, dict[str, float]]) -> pd.DataFrame:
    """The error summary of :func:`smarttire.pipeline.evaluate` as rows.

    ``value`` as text: revolutions whole, the rest to three significant
    figures (never ``-0``); ``unit`` per metric
    (:func:`~smarttire.report.legends.error_unit`: ``%`` of the true load,
    ``rev``, ``–`` for the coverages, which are shares, deg, mm, m/s).
    """
    rows = []
    for quantity, metrics in summary.items():
        for metric, value in metrics.items():
            if metric == "n":
                continue
            unit = error_unit(quantity, metric)
            v = float(value)
            text = "–" if not math.isfinite(v) else (
                f"{v:.0f}" if unit == "rev" else significant(v, 3))
            rows.append({"quantity": quantity, "metric": metric, "value": text, "unit": unit})
    return pd.DataFrame(rows, columns=["quantity", "metric", "value", "unit"])


def recording_sections(
    recording: Recording,
    model: CalibratedModel,
    name: str = "recording",
    figures: dict[str, bytes] | None = None,
    level: int = 2,
    *,
    evaluation: RecordingResult,
    signal: bool = True,
    chosen: Mapping[str, str] | None = None,
    step: Callable[[str], None] | None = None,
) -> list[Section]:
    """The report of one recording under ``model``.

    Its summary; Figure 4 and Figure 8 of its signal; every per-revolution
    estimate (against its label, where it has one) against time and against
    distance, interactive (Plotly: zoom, hover, ±2σ bands, flags marked;
    ``figures["estimates"]`` gets the PNG counterpart); Figure 11 when it has a
    load label; the error
    table (when labelled); the flags raised (counts and where); the warnings.

    Parameters
    ----------
    recording : Recording
    model : CalibratedModel
    name : str
        Shown in the titles.
    figures : dict, optional
        Filled with the PNG bytes of each figure drawn, by name.
    level : int
        Heading level of the sections.
    evaluation : smarttire.pipeline.Evaluation or smarttire.pipeline.EstimateResult
        The recording's result under ``model``
        (:func:`smarttire.report.evaluate_recording`: its evaluation when
        labelled, else its estimate); the error table is drawn from an
        evaluation's ``summary``.
    signal : bool
        Draw Figures 4 and 8 of the recording's signal.
    chosen : mapping, optional
        Output → method that overrode the model's choice in ``evaluation``
        (``method`` of :func:`smarttire.pipeline.evaluate`): the legends name
        the methods that ran (:func:`~smarttire.report.legends.estimate_legends`).
    step : callable, optional
        ``step(name)`` called as each figure is started, with the names of
        :data:`RECORDING_STEPS` (a progress bar's, :func:`smarttire.progress.stages`).
    """
    step = step or (lambda name: None)
    figures = {} if figures is None else figures
    sections = [_summary_section(recording, name)]
    sections[0].level = level
    table, warnings = evaluation.table, evaluation.warnings
    summary: dict[str, dict[str, float]] = getattr(evaluation, "summary", None) or {}
    if signal:
        sig = Section(f"Signal: {name}", level=level)
        step("Figure 4")
        figures["revolution"] = figure_png(figure_revolution(recording, title=name))
        sig.add_figure(figures["revolution"], "Figure 4: one revolution")
        step("Figure 8")
        figures["integration"] = figure_png(figure_integration(recording,
                                                               settings=model.features))
        sig.add_figure(figures["integration"], "Figure 8: integration")
        sections.append(sig)
    est = Section(f"Estimates: {name}", level=level)
    est.add_text(f"{count(len(table), 'revolution')}; "
                 f"{int((table['flags'] != '').sum()) if len(table) else 0} flagged.")
    step("estimates")
    figures["estimates"] = figure_png(figure_estimates(table, name, model=model,
                                                       chosen=chosen))
    legends = estimate_legends(model, chosen)
    n = next(_FIGURE_IDS)
    step("interactive figures")
    for x in ("time", "distance"):
        try:
            fig = figure_interactive(table, x, name, legends=legends)
        except ValueError as exc:  # no speed: no distance
            est.add_text(f"not drawn against {x}: {exc}", "note")
        else:
            est.add_plotly(fig, f"estimates-{x}-{n}")
    if "load" in table and len(table):
        step("Figure 11")
        figures["rls"] = figure_png(figure_rls(table, name, model=model, chosen=chosen))
        est.add_figure(figures["rls"], f"Figure 11: {legends.get('load', 'tracked load')}")
    sections.append(est)
    if summary:
        err = Section(f"Errors against the labels: {name}", level=level)
        err.add_table(error_table(summary))
        err.add_text("load errors in % of the true load (mean and max over the revolutions "
                     "after convergence; steady: without the transients after load steps); "
                     "convergence and recovery in revolutions (error within 5 %); "
                     "coverage_1sigma and coverage_2sigma: the share of revolutions whose "
                     "true load is within 1σ and 2σ of the estimate (a fraction, 0.68 and "
                     "0.95 when load_std is calibrated).", "note")
        sections.append(err)
    flags = Section(f"Flags raised: {name}", level=level)
    fs = flag_summary(table)
    if fs.empty:
        flags.add_text("no revolution flagged.")
    else:
        flags.add_table(fs.rename(columns={"n_revolutions": "n [rev]",
                                           "first_time": "first [s]",
                                           "last_time": "last [s]"}), "{:.3f}")
    for w in warnings:
        flags.add_text(f"warning: {w}", "warn")
    sections.append(flags)
    return sections


def campaign_sections(
    features: pd.DataFrame,
    model: CalibratedModel,
    recordings: Sequence[Recording] = (),
    figures: dict[str, bytes] | None = None,
) -> list[Section]:
    """The report of a campaign: Figures 5, 6, 9, 10, 12, 13, Table 3, the fit.

    Parameters
    ----------
    features : pandas.DataFrame
        Per-revolution features of the campaign
        (:func:`smarttire.pipeline.campaign_features`).
    model : CalibratedModel
    recordings : sequence of Recording
        Steady conditions at several slip angles, for Figure 12 (optional;
        :func:`smarttire.report.campaign_recordings` reads them).
    figures : dict, optional
        Filled with the PNG bytes of each figure drawn, by name.
    """
    figures = {} if figures is None else figures
    n_rec = int(features["recording"].nunique()) if "recording" in features else None
    sec = Section("Campaign")
    sec.add_text(f"{count(n_rec, 'recording') if n_rec is not None else '? recordings'}, "
                 f"{count(len(features), 'revolution')} "
                 f"({int((features['flags'] == '').sum())} clean).")
    draw = [
        ("fig05_contact_length_load", lambda: figure_contact_length_load(features)),
        ("fig06_contact_length_tread", lambda: figure_contact_length_tread(features)),
        ("fig09_deflection_load", lambda: figure_deflection_load(features)),
        ("fig10_model_surface", lambda: figure_model_surface(features, model)),
    ]
    if recordings:
        draw.append(("fig12_lateral_profiles",
                     lambda: figure_lateral_profiles(recordings, model.features)))
    draw.append(("fig13_lateral_features", lambda: figure_lateral_features(features)))
    for key, make in draw:
        figures[key] = figure_png(make())
        sec.add_figure(figures[key], key)
    sens = sensitivity_table(features)
    t3 = Section("Table 3 — sensitivity summary")
    shown = sens.assign(
        feature=sens["feature"].map(FEATURE_LABELS),
        factor=sens["factor"].str.replace("_", " "),
    )[["feature", "factor", "range", "sensitivity", "sensitivity_min", "sensitivity_max",
       "paper"]].rename(columns={"range": "range tested", "sensitivity": "smarttire [%]",
                                 "sensitivity_min": "min [%]", "sensitivity_max": "max [%]",
                                 "paper": "paper"})
    t3.add_table(shown, "{:.1f}")
    t3.add_text("percent change of the condition mean from one end of the range to the "
                "other, |f(hi) − f(lo)| / min × 100, at every level of the other factors "
                "(mean, min and max over them), zero slip. The paper's ranges: "
                f"{PAPER_TABLE3_RANGES}.", "note")
    figures["table3_sensitivity"] = figure_png(figure_sensitivity(sens))
    t3.add_figure(figures["table3_sensitivity"], "Table 3")
    return [sec, t3, model_section(model)]
