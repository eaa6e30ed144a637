"""``smarttire report`` and ``smarttire plot``: a self-contained HTML report, an
interactive plot of a per-revolution table."""

from __future__ import annotations

from pathlib import Path

import click

from smarttire.cli.common import (
    CHANNELS_OPTION,
    FORCE_PAGE_HELP,
    PRESSURE_ACCURACY_OPTION,
    RECORDING,
    check_outputs,
    load_model,
    reading_recording,
    with_pressure_accuracy,
)
from smarttire.cli.types import PRESSURE
from smarttire.errors import DataError
from smarttire.pressure import PRESSURE_HELP

__all__ = ["plot", "report"]


@click.command(short_help="Figures and tables of a recording or a campaign in one "
                          "self-contained HTML file.")
@click.argument("source", metavar="RECORDING|CAMPAIGN", type=click.Path(path_type=Path))
@click.option("-m", "--model", "model_path", required=True, type=click.Path(path_type=Path),
              metavar="MODEL.json", help="Model file from `smarttire calibrate`.")
@click.option("-o", "--output", "output", required=True,
              type=click.Path(path_type=Path), metavar="REPORT.html",
              help="HTML file to write (self-contained: images embedded, no network).")
@click.option("--pressure", type=PRESSURE, default=None, metavar="P",
              help="A constant inflation pressure for a RECORDING without one, "
                   + PRESSURE_HELP + ".")
@PRESSURE_ACCURACY_OPTION
@click.option("--force", is_flag=True, help=FORCE_PAGE_HELP)
def report(source: Path, model_path: Path, output: Path, pressure_accuracy: str | None,
           force: bool = False, pressure: float | None = None) -> None:
    """Write one self-contained HTML report of RECORDING (summary, estimates
    against labels, errors, flags, the model's fit) or of CAMPAIGN, a folder
    (the paper's Figures 5, 6, 9, 10, 12, 13, Table 3 and the model's fit)."""
    from smarttire.progress import progress_factory, stages
    from smarttire.report import report_steps, write_report

    if output.suffix.lower() not in (".html", ".htm"):
        raise click.BadParameter(f"{output}: the report is written as .html",
                                 param_hint="'-o'")
    check_outputs(output, [("the recording", None if source.is_dir() else source),
                           ("the model file", model_path)], "html", force)
    if pressure is not None and source.is_dir():
        raise click.BadParameter("--pressure is for a RECORDING without one; a campaign's "
                                 "recordings have their own", param_hint="'--pressure'")
    model = with_pressure_accuracy(load_model(model_path), pressure_accuracy)
    if source.is_dir():
        with stages(report_steps(campaign=True), "report") as step:
            write_report(output, model, campaign=source, name=source.name,
                         progress=progress_factory("report (front end)"), step=step)
    else:
        from smarttire.cli.common import warn
        from smarttire.io import read
        from smarttire.pipeline import with_pressure

        with reading_recording(source):
            rec = read(source)
        rec, notes = with_pressure(rec, pressure)
        warn(notes, source)
        try:
            with stages(report_steps(recording=True), "report") as step:
                write_report(output, model, recording=rec, name=source.name, step=step)
        except DataError as exc:
            raise exc.with_source(str(source)) from None
    click.echo(f"wrote {output}")


@click.command(short_help="An interactive HTML page of a per-revolution table against "
                          "time and distance.")
@click.argument("table", type=click.Path(path_type=Path))
@click.argument("recording", required=False, default=None, type=RECORDING)
@click.option("-o", "--output", "output", required=True, type=click.Path(path_type=Path),
              metavar="PLOT.html", help="HTML file to write (plotly.js embedded: opens offline).")
@CHANNELS_OPTION
@click.option("--force", is_flag=True, help=FORCE_PAGE_HELP)
def plot(table: Path, recording: Path | None, output: Path,
         channel_map: Path | None, force: bool = False) -> None:
    """Draw the per-revolution TABLE of `smarttire estimate` as an interactive
    HTML page: every estimate against time and against the distance rolled,
    with its ±2σ band, the flagged revolutions marked, and zoom and hover.
    With RECORDING (the drive the table came from), its labels are overlaid."""
    from smarttire.io.tables import read_table
    from smarttire.report.interactive import label_columns, write_interactive

    if output.suffix.lower() not in (".html", ".htm"):
        raise click.BadParameter(f"{output}: the plot is written as .html", param_hint="'-o'")
    check_outputs(output, [("the table", table), ("the recording", recording),
                           ("the channel map", channel_map)], "html", force)
    frame = read_table(table)
    labels = None
    if recording is not None:
        from smarttire.io import read

        with reading_recording(recording):
            labels = label_columns(read(recording, channel_map), frame)
        if labels.empty:
            click.echo(f"smarttire: warning: {recording}: no labels (load, slip_angle, "
                       "tread_depth) to overlay", err=True)
    write_interactive(output, frame, table.name, labels)
    click.echo(f"wrote {output}")
