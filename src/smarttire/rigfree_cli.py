"""Calibration without a rig, from the command line (thin layer).

- ``smarttire calibrate --prior 225/60R16 --pressure 2.4 -o MODEL.json``: the
  model from the size prior (:mod:`smarttire.prior`), no campaign;
- ``smarttire calibrate-in-service FL FR RL RR -o MODELS/``: four wheels'
  models refined together on four recordings of one drive
  (:mod:`smarttire.in_service`).
"""

from __future__ import annotations

from pathlib import Path

import click

__all__ = ["calibrate_prior"]


def _check_model_output(output: Path, force: bool) -> None:
    from smarttire.io import csv as csv_format

    csv_format.check_not_a_sidecar(output, force)


def calibrate_prior(campaign: tuple[Path, ...], output: Path, designation: str | None,
                    pressure: str | None, force: bool) -> None:
    """``calibrate --prior SIZE --pressure P``: write the size prior's model."""
    from smarttire.prior import parse_designation, parse_pressure, prior_model, prior_summary

    if designation is None and pressure is None:
        raise click.UsageError("Missing argument 'CAMPAIGN...' (or give --prior SIZE "
                               "--pressure P for a model without a campaign).")
    if campaign:
        raise click.UsageError("give a CAMPAIGN or --prior SIZE --pressure P, not both")
    if designation is None or pressure is None:
        raise click.UsageError("--prior SIZE and --pressure P go together")
    d = parse_designation(designation)
    p = parse_pressure(pressure)
    _check_model_output(output, force)
    model = prior_model(d, p)
    model.save(output)
    for line in prior_summary(model):
        click.echo(line)
    click.echo(f"wrote {output}")
