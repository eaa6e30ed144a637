"""``smarttire calibrate``: fit every method a campaign supports and write the model file."""

from __future__ import annotations

from pathlib import Path

import click

from smarttire.cli.common import (
    CHANNELS_OPTION,
    FORCE_MODEL_HELP,
    check_inputs_exist,
    check_outputs,
    format_model,
    warn,
)
from smarttire.cli.types import PRESSURE
from smarttire.errors import DataError
from smarttire.pressure import PRESSURE_HELP

__all__ = ["calibrate"]


def _parse_use(text: str | None) -> dict[str, str]:
    if not text:
        return {}
    out = {}
    for item in text.split(","):
        output, sep, name = item.partition("=")
        if not sep or not output.strip() or not name.strip():
            raise click.BadParameter(f"{item!r}: expected OUTPUT=METHOD", param_hint="'--use'")
        out[output.strip()] = name.strip()
    return out


@click.command(short_help="Fit every method on a rig campaign and choose by cross-validation; "
                          "with --prior, a model from the tyre's size alone.")
@click.argument("campaign", nargs=-1, required=False, type=click.Path(path_type=Path))
@click.option("-o", "--output", "output", required=True, type=click.Path(path_type=Path),
              metavar="MODEL.json", help="Model file to write (JSON).")
@click.option("--prior", default=None, metavar="SIZE",
              help="No campaign: the model from the tyre's designation (225/60R16) and "
                   "--pressure (2.4 bar, 35psi, 240kPa), by the size prior.")
@click.option("--pressure", "prior_pressure", type=PRESSURE, default=None, metavar="P",
              help="With --prior: the inflation pressure, " + PRESSURE_HELP + ".")
@click.option("--methods", default="all", show_default=True,
              help="Candidate methods (comma-separated names, or 'all'; see `smarttire "
                   "compare`). Each is fitted and cross-validated.")
@click.option("--use", default=None, metavar="OUTPUT=METHOD,...",
              help="Override the cross-validated choice, e.g. "
                   "'load=deflection_rls,slip_angle=lateral_mlr'.")
@CHANNELS_OPTION
@click.option("--force", is_flag=True, help=FORCE_MODEL_HELP)
def calibrate(campaign: tuple[Path, ...], output: Path, methods: str, use: str | None,
              channel_map: Path | None, force: bool, prior: str | None,
              prior_pressure: float | None) -> None:
    """Fit every method CAMPAIGN (folders or recording files) supports, choose
    per quantity by grouped cross-validation, and write MODEL.json."""
    if prior is not None or prior_pressure is not None or not campaign:
        from smarttire.cli.rigfree import calibrate_prior

        return calibrate_prior(campaign, output, prior, prior_pressure, force)
    from smarttire.pipeline import calibrate as run
    from smarttire.pipeline import campaign_files, campaign_notes
    from smarttire.progress import progress_factory

    choice = _parse_use(use)
    try:
        files = campaign_files(list(campaign))
    except DataError:
        files = []  # the calibration below says what is wrong with the campaign
    check_outputs(output, [("the channel map", channel_map),
                           *(("the recording", f) for f in files),
                           *(("the campaign's index", folder / "campaign.csv")
                             for folder in campaign if (folder / "campaign.csv").is_file())],
                  "model", force)
    check_inputs_exist(list(campaign), "give the campaign folder, or its recordings")
    for folder, note in campaign_notes(list(campaign)):
        warn([note], folder)
    try:
        model = run(list(campaign), methods=methods, use=choice,
                    progress=progress_factory("calibrate"), channels=channel_map)
    except KeyError as exc:
        raise click.BadParameter(str(exc.args[0]),
                                 param_hint="'--use'" if use else "'--methods'") from None
    except DataError as exc:  # about the campaign as a whole: name what was given
        raise exc.with_source(", ".join(map(str, campaign))) from None
    model.save(output)
    click.echo(format_model(model))
    click.echo(f"wrote {output}")
