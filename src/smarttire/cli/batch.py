"""``smarttire batch``: every recording of a fleet through one model."""

from __future__ import annotations

from pathlib import Path

import click

from smarttire.cli.common import (
    CHANNELS_OPTION,
    FORCE_FOLDER_HELP,
    PRESSURE_ACCURACY_OPTION,
    check_folder_output,
    check_inputs_exist,
    check_planned_outputs,
    load_model,
    with_pressure_accuracy,
)
from smarttire.errors import DataError

__all__ = ["batch"]


def _check_scheduler(ctx: click.Context, param: click.Parameter, value: str | None) -> str | None:
    """A ``--scheduler`` that is an address or a scheduler file, else a usage error."""
    if value is None:
        return None
    from smarttire.batch import parse_scheduler

    try:
        parse_scheduler(value)
    except DataError as exc:
        raise click.BadParameter(f"{value!r}: {exc.message}") from None
    return value


def _named_once(line: str) -> str:
    """``FILE: FILE: what`` (the index's file, then its error naming it) as ``FILE: what``."""
    name, _, rest = line.partition(": ")
    return rest if rest.startswith(f"{name}: ") else line


@click.command(short_help="A fleet: every recording's per-revolution table and an index, on "
                          "local processes or a Dask cluster.")
@click.argument("inputs", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("-m", "--model", "model_path", required=True, type=click.Path(path_type=Path),
              metavar="MODEL.json", help="Model file from `smarttire calibrate`.")
@click.option("-o", "--output", "outdir", required=True,
              type=click.Path(path_type=Path), metavar="OUTDIR",
              help="Folder for the tables, the index batch.csv and revolutions.parquet.")
@click.option("--scheduler", default=None, metavar="ADDRESS", callback=_check_scheduler,
              help="Dask scheduler to run on: tcp://host:port, host:port or a scheduler "
                   "file; default: local processes.")
@click.option("--workers", type=click.IntRange(1), default=None,
              help="Local worker processes (default: the CPU count; at most one per "
                   "recording and per core).")
@CHANNELS_OPTION
@PRESSURE_ACCURACY_OPTION
@click.option("--resume", is_flag=True,
              help="Go on with a batch into OUTDIR that was stopped: skip the recordings it "
                   "finished (same model, channel map and file), process the others.")
@click.option("--force", is_flag=True, help=FORCE_FOLDER_HELP)
def batch(inputs: tuple[Path, ...], model_path: Path, outdir: Path, scheduler: str | None,
          workers: int | None, channel_map: Path | None, pressure_accuracy: str | None,
          resume: bool, force: bool = False) -> None:
    """Estimate every recording in INPUTS (files or folders) with one model:
    a per-revolution table each, an index and one table of all revolutions.
    A recording that fails is listed with its error; the others go on."""
    from smarttire.batch import run_batch
    from smarttire.progress import progress_factory

    check_inputs_exist(list(inputs), "give recordings, or folders of them")
    check_folder_output(outdir, "the batch's tables and index")
    check_planned_outputs([(outdir / "batch.csv", "batch index"),
                           (outdir / "revolutions.parquet", "table"),
                           (outdir / "batch-journal.jsonl", "batch journal")],
                          [("the model file", model_path), ("the channel map", channel_map)],
                          force)
    # a bad model file or σ fails before any work
    model = with_pressure_accuracy(load_model(model_path), pressure_accuracy)
    result = run_batch(list(inputs), model_path, outdir, scheduler=scheduler,
                       workers=workers, channels=channel_map,
                       progress=progress_factory("batch"), resume=resume,
                       pressure_std=model.tracking.pressure_std,
                       on_note=lambda text: click.echo(f"smarttire: note: {text}", err=True))
    index = result.index
    ok = int((index["status"] == "ok").sum())
    click.echo(
        f"{ok} of {len(index)} recordings, {result.n_revolutions} revolutions -> "
        f"{outdir}/batch.csv, {outdir}/revolutions.parquet"
    )
    for note in result.notes:
        click.echo(f"smarttire: warning: {note}", err=True)
    for line in result.failed:
        click.echo(f"smarttire: error: {_named_once(line)}", err=True)
    if result.failed:
        raise click.exceptions.Exit(1)
