"""``smarttire report`` and ``smarttire plot``: a self-contained HTML report, an
interactive plot of a per-revolution table."""

from __future__ import annotations

from pathlib import Path

import click

from smarttire.cli.common import (
    CHANNELS_OPTION,
    PRESSURE_ACCURACY_OPTION,
    RECORDING,
    check_outputs,
    load_model,
    reading_recording,
    with_pressure_accuracy,
)
from smarttire.errors import DataError

__all__ = ["plot", "report"]


@click.command()
@click.argument("source", metavar="RECORDING|CAMPAIGN", type=click.Path(path_type=Path))
@click.option("-m", "--model", "model_path", required=True, type=click.Path(path_type=Path),
              help="Model file from `smarttire calibrate`.")
@click.option("-o", "--output", "output", required=True, type=click.Path(path_type=Path),
              help="HTML file to write (self-contained: images embedded, no network).")
@PRESSURE_ACCURACY_OPTION
def report(source: Path, model_path: Path, output: Path, pressure_accuracy: str | None) -> None:
    """Write one self-contained HTML report of RECORDING (summary, estimates
    against labels, errors, flags, the model's fit) or of CAMPAIGN, a folder
    (the paper's Figures 5, 6, 9, 10, 12, 13, Table 3 and the model's fit)."""
    from smarttire.progress import progress_factory
    from smarttire.report import write_report

    if output.suffix.lower() not in (".html", ".htm"):
        raise click.BadParameter(f"{output}: the report is written as .html",
                                 param_hint="'-o'")
    model = with_pressure_accuracy(load_model(model_path), pressure_accuracy)
    if source.is_dir():
        write_report(output, model, campaign=source, name=source.name,
                     progress=progress_factory("report"))
    else:
        from smarttire.io import read

        with reading_recording(source):
            rec = read(source)
        try:
            write_report(output, model, recording=rec, name=source.name)
        except DataError as exc:
            raise exc.with_source(str(source)) from None
    click.echo(f"wrote {output}")


@click.command()
@click.argument("table", type=click.Path(path_type=Path))
@click.argument("recording", required=False, default=None, type=RECORDING)
@click.option("-o", "--output", "output", required=True, type=click.Path(path_type=Path),
              help="HTML file to write (plotly.js embedded: opens offline).")
@CHANNELS_OPTION
def plot(table: Path, recording: Path | None, output: Path,
         channel_map: Path | None) -> None:
    """Draw the per-revolution TABLE of `smarttire estimate` as an interactive
    HTML page: every estimate against time and against the distance rolled,
    with its ±2σ band, the flagged revolutions marked, and zoom and hover.
    With RECORDING (the drive the table came from), its labels are overlaid."""
    from smarttire.io.tables import read_table
    from smarttire.report.interactive import label_columns, write_interactive

    if output.suffix.lower() not in (".html", ".htm"):
        raise click.BadParameter(f"{output}: the plot is written as .html", param_hint="'-o'")
    check_outputs(output, [("the table", table), ("the recording", recording),
                           ("the channel map", channel_map)], "html", False)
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
