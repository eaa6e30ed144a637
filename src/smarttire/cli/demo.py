"""``smarttire demo``: the whole story on built-in data."""

from __future__ import annotations

from pathlib import Path

import click

__all__ = ["demo"]


@click.command(short_help="The whole story on built-in data: simulate, calibrate, estimate, "
                          "evaluate and report.")
@click.argument("outdir", required=False, default=Path("demo-output"),
                type=click.Path(path_type=Path))
@click.option("--quick", is_flag=True,
              help="A shorter report: the same campaign and drives (so the same table), "
                   "without each drive's own sections.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the campaign.")
@click.option("--force", is_flag=True,
              help="Replace files in OUTDIR that smarttire did not write, or of another kind.")
def demo(outdir: Path, quick: bool, seed: int, force: bool = False) -> None:
    """The whole story on built-in data: simulate a campaign, calibrate, estimate
    and evaluate drives the model never saw, print the table "paper vs
    smarttire", and write the figures and report.html to OUTDIR (default
    demo-output)."""
    from smarttire.cli.common import check_folder_output, check_planned_outputs
    from smarttire.demo import run_demo

    check_folder_output(outdir, "the demo's report, figures and tables")
    check_planned_outputs([(outdir / "report.html", "html"), (outdir / "model.json", "model"),
                           (outdir / "campaign" / "campaign.csv", "campaign index")], [], force)
    result = run_demo(outdir, quick=quick, seed=seed, progress=True, log=click.echo)
    click.echo("")
    click.echo("paper vs smarttire (drives the model never saw)")
    click.echo(result.format_table())
    click.echo("")
    click.echo(f"report: {result.report}")
    click.echo(f"figures: {result.outdir / 'figures'}  tables: {result.outdir / 'tables'}")
    click.echo(f"wall time: {result.timings['total']:.1f} s")
