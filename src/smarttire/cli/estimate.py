"""``smarttire estimate`` and ``smarttire evaluate``: a recording through a model file."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import click

from smarttire.cli.common import (
    CHANNELS_OPTION,
    FORCE_TABLE_HELP,
    PRESSURE_ACCURACY_OPTION,
    RECORDING,
    check_outputs,
    load_model,
    reading_recording,
    table,
    warn,
    with_pressure_accuracy,
)
from smarttire.cli.types import PRESSURE
from smarttire.errors import DataError
from smarttire.pressure import PRESSURE_HELP

__all__ = ["estimate", "evaluate", "format_evaluation"]


@click.command(short_help="The per-revolution table of a recording: load with its σ, slip "
                          "angle, tread depth, contact length, speed.")
@click.argument("recording", type=RECORDING)
@click.option("-m", "--model", "model_path", required=True, type=click.Path(path_type=Path),
              metavar="MODEL.json", help="Model file from `smarttire calibrate`.")
@click.option("-o", "--output", "output", required=True,
              type=click.Path(path_type=Path), metavar="TABLE",
              help="Per-revolution table to write (.csv, .parquet or .mf4, with units).")
@click.option("--method", default=None,
              help="A method of the model file to fill its quantity's column instead of "
                   "the cross-validated choice.")
@CHANNELS_OPTION
@click.option("--pressure", type=PRESSURE, default=None, metavar="P",
              help="A constant inflation pressure for a recording without one, "
                   + PRESSURE_HELP + ".")
@PRESSURE_ACCURACY_OPTION
@click.option("--force", is_flag=True, help=FORCE_TABLE_HELP)
@click.option("--attach", is_flag=True,
              help="RECORDING is MDF 4: write -o OUT.mf4 as a copy of it with the estimates "
                   "added as channels smarttire.NAME (units, descriptions) on its time "
                   "base, for an MDF viewer to overlay on the raw signals.")
@click.option("--in-memory", is_flag=True,
              help="Read the whole recording into memory first (the default reads it in "
                   "blocks and writes the table as it goes: the same table, with memory "
                   "that does not grow with the recording's length; but a MATLAB v5 "
                   "file holding its channels in a struct is read whole either way).")
def estimate(recording: Path, model_path: Path, output: Path, method: str | None,
             channel_map: Path | None, pressure_accuracy: str | None, force: bool,
             attach: bool, in_memory: bool, pressure: float | None = None) -> None:
    """Estimate load, slip angle, contact length, tread depth and speed per
    revolution of RECORDING, and write the per-revolution table."""
    from smarttire.io import read
    from smarttire.io.tables import TABLE_EXTENSIONS, attach_table, check_attach, write_table
    from smarttire.pipeline import estimate as run
    from smarttire.pipeline import estimate_channels, with_pressure

    if output.suffix.lower() not in TABLE_EXTENSIONS:
        raise click.BadParameter(
            f"{output}: the table is written as .csv, .parquet or .mf4", param_hint="'-o'"
        )
    if attach:
        check_attach(recording, output)
    check_outputs(output, [("the recording", recording), ("the model file", model_path),
                           ("the channel map", channel_map)], "table", force)
    model = with_pressure_accuracy(load_model(model_path), pressure_accuracy)
    if method is not None and method not in model.methods:
        raise click.BadParameter(
            f"method {method!r} is not in {model_path}; fitted: {', '.join(model.methods)}",
            param_hint="'--method'",
        )
    from smarttire.progress import progress_factory, stages

    if not (in_memory or attach):  # block by block, the table written as it comes
        from smarttire.io.tables import TableWriter
        from smarttire.pipeline import estimate_chunked_result

        try:
            with reading_recording(recording), TableWriter(output, force=force) as table_out:
                result = estimate_chunked_result(recording, model, channels=channel_map,
                                                 method=method, column_sink=table_out.write,
                                                 progress=progress_factory("estimate"),
                                                 pressure=pressure)
        except DataError as exc:
            raise exc.with_source(str(recording)) from None
    else:
        with stages(["read", "estimate", "write"], "estimate") as step:
            step("read")
            with reading_recording(recording):
                rec = read(recording, channel_map, columns=estimate_channels(model, method))
            rec, notes = with_pressure(rec, pressure)
            step("estimate")
            try:
                result = run(rec, model, method)
                result.warnings[:0] = notes
            except DataError as exc:
                raise exc.with_source(str(recording)) from None
            step("write")
            if attach:
                attach_table(result.table, recording, output)
            else:
                write_table(result.table, output, force=force)
    warn(result.warnings, recording)
    click.echo(
        f"wrote {output}: {result.n_revolutions} revolutions, {result.n_flagged} flagged"
    )


def format_evaluation(evaluation: Any) -> str:
    """The error table of ``smarttire evaluate``: revolutions whole, the rest
    to three significant figures (never ``-0.000``)."""
    from smarttire.units import significant

    rows = [["quantity", "metric", "value", "unit"]]
    for quantity, metric, unit, value in evaluation.rows():
        if metric == "n":
            continue
        text = "nan" if not math.isfinite(value) else (
            str(int(value)) if unit == "rev" else significant(value, 3)
        )
        rows.append([quantity, metric, text, unit])
    return "\n".join(table(rows, right={2}))


@click.command(short_help="Errors of the estimates against a recording's labels, in the "
                          "paper's terms.")
@click.argument("recording", type=RECORDING)
@click.option("-m", "--model", "model_path", required=True, type=click.Path(path_type=Path),
              metavar="MODEL.json", help="Model file from `smarttire calibrate`.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@CHANNELS_OPTION
@click.option("--pressure", type=PRESSURE, default=None, metavar="P",
              help="A constant inflation pressure for a recording without one, "
                   + PRESSURE_HELP + ".")
@PRESSURE_ACCURACY_OPTION
def evaluate(recording: Path, model_path: Path, as_json: bool,
             channel_map: Path | None, pressure_accuracy: str | None,
             pressure: float | None = None) -> None:
    """Estimate RECORDING and print the errors against its labels: load error
    [%] and convergence [revolutions] of both load models, slip angle error
    [deg], tread depth error [mm]."""
    from smarttire.io import read
    from smarttire.pipeline import evaluate as run
    from smarttire.pipeline import with_pressure
    from smarttire.progress import stages

    model = with_pressure_accuracy(load_model(model_path), pressure_accuracy)
    with stages(["read", "estimate and evaluate"], "evaluate") as step:
        step("read")
        with reading_recording(recording):
            rec = read(recording, channel_map)
        rec, notes = with_pressure(rec, pressure)
        warn(notes, recording)
        step("estimate and evaluate")
        try:
            evaluation = run(rec, model)
        except DataError as exc:
            raise exc.with_source(str(recording)) from None
    warn(evaluation.warnings, recording)
    if not evaluation.summary:
        raise DataError("the recording has no labels to evaluate against", str(recording))
    if as_json:
        from smarttire.jsonsafe import json_safe

        click.echo(json.dumps(json_safe(evaluation.summary), indent=2, allow_nan=False))
    else:
        click.echo(format_evaluation(evaluation))
