"""Figures and the self-contained HTML report.

The package, by what each part does:

========================================  ============================================
:mod:`smarttire.report.analysis`          condition means, Table 3 computed from a
                                          campaign, flag counts; the paper's
                                          reference values (:data:`PAPER_TABLE3`)
:mod:`smarttire.report.figures`           one function per figure of the paper,
                                          of tables, arrays and recordings
:mod:`smarttire.report.html`              :class:`Section`, :func:`render_html`,
                                          :func:`figure_png`: the document
:mod:`smarttire.report.legends`           what each estimate is called (the
                                          method that filled it, its source,
                                          its tracker: from the model) and
                                          the unit of each number shown
:mod:`smarttire.report.interactive`       the per-revolution estimates against
                                          time and distance, interactive
                                          (Plotly): :func:`figure_interactive`,
                                          :func:`write_interactive` (for
                                          ``smarttire plot``)
:mod:`smarttire.report.sections`          the sections of a recording's or a
                                          campaign's report, from results
                                          already computed
``smarttire.report`` (here)               runs the pipeline and reads the files
                                          the report needs: :func:`write_report`,
                                          :func:`evaluate_recording`,
                                          :func:`campaign_recordings`
========================================  ============================================

Only this module imports :mod:`smarttire.pipeline` and reads files; the
modules above take the evaluation, the features and the recordings as
arguments. Every name is re-exported here, so ``from smarttire.report import
figure_rls`` and ``smarttire.report.sensitivity_table`` work as they did.

:func:`write_report` writes one HTML file with every image embedded (base64
PNG) and, for a recording, its estimates as interactive Plotly figures with
plotly.js embedded inline: no network access, it opens offline. It reports a
recording (summary, estimates, errors, flags, the model's fit) or a campaign
(the campaign figures, Table 3 and the model's fit; PNG only, no script).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from smarttire.estimators.model import CalibratedModel
from smarttire.io import read
from smarttire.io._files import atomic_paths
from smarttire.pipeline import (
    EstimateResult,
    Evaluation,
    campaign_features,
    estimate,
    evaluate,
)
from smarttire.recording import Recording
from smarttire.report.analysis import (
    CONDITION_KEYS,
    FACTOR_SCALE,
    FACTOR_UNITS,
    FEATURE_LABELS,
    PAPER_TABLE3,
    PAPER_TABLE3_RANGES,
    condition_means,
    flag_summary,
    sensitivity_table,
    slip_condition_recordings,
)
from smarttire.report.figures import (
    LBF,
    PSI,
    G,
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
from smarttire.report.html import Section, figure_png, html_table, render_html, save_figure
from smarttire.report.interactive import (
    distance_rolled,
    figure_interactive,
    label_columns,
    write_interactive,
)
from smarttire.report.sections import (
    RECORDING_STEPS,
    campaign_sections,
    error_table,
    model_section,
    model_table,
    recording_sections,
    selection_table,
)

__all__ = [
    "CONDITION_KEYS",
    "FACTOR_SCALE",
    "FACTOR_UNITS",
    "FEATURE_LABELS",
    "LBF",
    "PAPER_TABLE3",
    "PAPER_TABLE3_RANGES",
    "PSI",
    "G",
    "Section",
    "campaign_recordings",
    "campaign_sections",
    "condition_means",
    "distance_rolled",
    "error_table",
    "evaluate_recording",
    "figure_contact_length_load",
    "figure_contact_length_tread",
    "figure_deflection_load",
    "figure_estimates",
    "figure_integration",
    "figure_interactive",
    "figure_lateral_features",
    "figure_lateral_profiles",
    "figure_model_surface",
    "figure_png",
    "figure_revolution",
    "figure_rls",
    "figure_sensitivity",
    "flag_summary",
    "html_table",
    "label_columns",
    "model_section",
    "model_table",
    "recording_sections",
    "render_html",
    "report_steps",
    "save_figure",
    "selection_table",
    "sensitivity_table",
    "write_interactive",
    "write_report",
]


def evaluate_recording(recording: Recording,
                       model: CalibratedModel) -> Evaluation | EstimateResult:
    """The recording under ``model``, as its report shows it.

    Its :func:`~smarttire.pipeline.evaluate` when it has a ``load``,
    ``slip_angle`` or ``tread_depth`` label, else its
    :func:`~smarttire.pipeline.estimate`; for :func:`recording_sections`.
    """
    labelled = recording.has("load") or recording.has("slip_angle") or recording.has(
        "tread_depth")
    return evaluate(recording, model) if labelled else estimate(recording, model)


def campaign_recordings(files: Sequence[str], table: pd.DataFrame) -> list[Recording]:
    """The recordings of the campaign's slip conditions at one load (for Figure 12).

    Parameters
    ----------
    files : sequence of str
        The campaign's files, indexed by the ``recording`` column of ``table``
        (:attr:`smarttire.pipeline.CampaignData.files`).
    table : pandas.DataFrame
        Its per-revolution features.

    Returns
    -------
    list of Recording
        Read from ``files``: one per slip angle
        (:func:`~smarttire.report.analysis.slip_condition_recordings`).
    """
    return [read(files[i]) for i in slip_condition_recordings(table)]


def report_steps(*, recording: bool = False, campaign: bool = False) -> list[str]:
    """The steps :func:`write_report` names to ``step``, in order, for a report of
    a recording or a campaign (for :func:`smarttire.progress.stages`)."""
    names = ["front end", "campaign figures"] if campaign else []
    if recording:
        names += ["estimate", *RECORDING_STEPS]
    return [*names, "write"]


def write_report(
    path: str | os.PathLike[str],
    model: CalibratedModel,
    *,
    recording: Recording | None = None,
    campaign: str | os.PathLike[str] | Sequence[str | os.PathLike[str]] | None = None,
    name: str | None = None,
    title: str | None = None,
    sections: Sequence[Section] = (),
    progress: Any = None,
    step: Callable[[str], None] | None = None,
) -> Path:
    """Write the self-contained HTML report of a recording or a campaign.

    Runs what the report needs (the campaign's features and the recordings of
    Figure 12, read from its files; the recording's evaluation or estimate)
    and hands the results to :func:`campaign_sections` and
    :func:`recording_sections`.

    Parameters
    ----------
    path : path
        The HTML file to write.
    model : CalibratedModel
    recording : Recording, optional
        Report its summary, estimates against its labels, errors and flags.
    campaign : path or sequence of paths, optional
        A campaign (folders or files): report Figures 5, 6, 9, 10, 12, 13 and
        Table 3 of its features.
    name : str, optional
        Name of the recording or campaign in the titles.
    title : str, optional
        Title of the page.
    sections : sequence of Section
        Added first (the demo's comparison table, say).
    progress : callable, optional
        ``progress(iterable, total)`` over the campaign's recordings.
    step : callable, optional
        ``step(name)`` called as each step starts, with the names of
        :func:`report_steps` (a progress bar's: :func:`smarttire.progress.stages`).

    Returns
    -------
    pathlib.Path
        ``path``. The file holds every image as a base64 PNG, the
        interactive figures with plotly.js inline, and no reference to
        anything outside it. It is written to a temporary name
        and renamed.
    """
    step = step or (lambda name: None)
    out: list[Section] = list(sections)
    if campaign is not None:
        items = [campaign] if isinstance(campaign, str | os.PathLike) else list(campaign)
        step("front end")
        data = campaign_features(items, model.features, progress)
        step("campaign figures")
        out += campaign_sections(data.table, model, campaign_recordings(data.files, data.table))
    if recording is not None:
        step("estimate")
        evaluation = evaluate_recording(recording, model)
        out += recording_sections(recording, model, name or "recording",
                                  evaluation=evaluation, step=step)
    if campaign is None:
        out.append(model_section(model))
    step("write")
    head = title or f"smarttire report: {name or 'recording'}"
    text = render_html(head, out, "Singh & Taheri's method for tyre load and slip angle from "
                       "an in-tyre tri-axial accelerometer; figures numbered as in the paper.")
    path = Path(path)
    with atomic_paths(path) as (tmp,):
        tmp.write_text(text, encoding="utf-8")
    return path
