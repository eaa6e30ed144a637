"""``smarttire compare CAMPAIGN DRIVE... [-o TABLE]``: every Table 1 method on the same data.

Registered in :mod:`smarttire.cli` as a lazy command (imported when used); the
logic is :func:`smarttire.compare.compare`.
"""

from __future__ import annotations

from pathlib import Path

import click

from smarttire.cli.common import FORCE_HELP

__all__ = ["compare"]


@click.command("compare", short_help="Every method on the same campaign and drives, "
                                     "in one table.")
@click.argument("campaign", type=click.Path(path_type=Path))
@click.argument("drives", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("-o", "--output", type=click.Path(path_type=Path), default=None,
              help="Table to write, a row per method and drive (.csv or .parquet).")
@click.option("--figure", "figure", type=click.Path(path_type=Path), default=None,
              help="PNG of the errors (default: beside the table, same name, .png).")
@click.option("--methods", default="all", show_default=True,
              help="Comma-separated method names, or 'all'.")
@click.option("--save-model", type=click.Path(path_type=Path), default=None,
              help="Also write the calibrated model (a model file: `estimate -m FILE "
                   "--method NAME` runs any of its methods).")
@click.option("--force", is_flag=True, help=FORCE_HELP)
def compare(
    campaign: Path,
    drives: tuple[Path, ...],
    output: Path | None,
    figure: Path | None,
    methods: str,
    save_model: Path | None,
    force: bool = False,
) -> None:
    """Calibrate every method that CAMPAIGN supports, run each on every DRIVE
    (recordings with labels, not in the campaign), and print one table: error
    (load %, slip angle deg, tread depth mm; mean and worst), convergence
    [revolutions], the calibration's cross-validated error and choice, and
    cost [µs per revolution]. Methods the data cannot support are listed with
    the input they lack."""
    from smarttire.cli.common import check_inputs_exist, check_outputs
    from smarttire.compare import compare as run
    from smarttire.estimators import base
    from smarttire.io.tables import TABLE_EXTENSIONS, write_table

    check_inputs_exist([campaign], "give the campaign folder")
    check_inputs_exist(list(drives), "give recordings with labels, not in the campaign")
    if output is not None and output.suffix.lower() not in TABLE_EXTENSIONS:
        raise click.BadParameter(
            f"{output}: the table is written as .csv, .parquet or .mf4", param_hint="'-o'"
        )
    inputs: list[tuple[str, Path | None]] = [("the drive", d) for d in drives]
    if output is not None:
        check_outputs(output, inputs, "table", force)
    if figure is not None or output is not None:
        check_outputs(figure or output.with_suffix(".png"),  # type: ignore[union-attr]
                      inputs, "png", force)
    if save_model is not None:
        check_outputs(save_model, inputs, "model", force)
    try:
        names = base.parse_methods(methods)
    except KeyError as exc:
        raise click.BadParameter(str(exc.args[0]), param_hint="'--methods'") from None
    from smarttire.progress import progress_factory

    result = run([campaign], list(drives), names, progress=progress_factory("compare"))
    click.echo(result.format())
    if save_model is not None:
        result.model.save(save_model)
        click.echo(f"wrote {save_model}")
    if output is not None:
        write_table(result.table, output, force=force)
        click.echo(f"wrote {output}")
        figure = figure or output.with_suffix(".png")
    if figure is not None and len(result.table):
        result.save_figure(figure)
        click.echo(f"wrote {figure}")
