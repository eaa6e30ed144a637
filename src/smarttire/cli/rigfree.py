"""Calibration without a rig, from the command line (thin layer).

- ``smarttire calibrate --prior 225/60R16 --pressure 2.4 -o MODEL.json``: the
  model from the size prior (:mod:`smarttire.prior`), no campaign;
- ``smarttire calibrate-in-service FL FR RL RR -o MODELS/``: four wheels'
  models refined together on four recordings of one drive
  (:mod:`smarttire.in_service`).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

from smarttire.cli.common import FORCE_MODEL_HELP, check_outputs
from smarttire.cli.types import PRESSURE, WHEELBASE
from smarttire.pressure import PRESSURE_HELP

if TYPE_CHECKING:
    from smarttire.estimators.model import CalibratedModel

__all__ = ["calibrate_in_service", "calibrate_prior"]


def calibrate_prior(campaign: tuple[Path, ...], output: Path, designation: str | None,
                    pressure: float | None, force: bool) -> None:
    """``calibrate --prior SIZE --pressure P``: write the size prior's model."""
    from smarttire.prior import parse_designation, prior_model, prior_summary

    if designation is None and pressure is None:
        raise click.UsageError("Missing argument 'CAMPAIGN...' (or give --prior SIZE "
                               "--pressure P for a model without a campaign).")
    if campaign:
        raise click.UsageError("give a CAMPAIGN or --prior SIZE --pressure P, not both")
    if designation is None or pressure is None:
        raise click.UsageError("--prior SIZE and --pressure P go together")
    d = parse_designation(designation)
    p = float(pressure)  # kPa (PRESSURE); prior_model checks it is a tyre's
    check_outputs(output, [], "model", force)
    model = prior_model(d, p)
    model.save(output)
    for line in prior_summary(model):
        click.echo(line)
    click.echo(f"wrote {output}")


def _starting_models(model: Path | None, designation: str | None, pressure: float | None,
                     recordings: dict[str, Path]) -> dict[str, CalibratedModel]:
    """The four starting models: one file for all, a folder of FL.json ..., or the prior."""
    from smarttire.errors import DataError
    from smarttire.estimators.model import CalibratedModel
    from smarttire.in_service import WHEELS
    from smarttire.prior import parse_designation, prior_model

    if (model is None) == (designation is None):
        raise click.UsageError("give the starting models: --model MODEL.json (or a folder of "
                               "FL.json ... RR.json) or --prior SIZE, one of the two")
    if model is not None:
        if pressure is not None:
            raise click.UsageError("--pressure goes with --prior")
        if model.is_dir():
            paths = {w: model / f"{w}.json" for w in WHEELS}
            missing = [str(p) for p in paths.values() if not p.is_file()]
            if missing:
                raise DataError(f"the model folder lacks {', '.join(missing)}", str(model))
            return {w: CalibratedModel.load(p) for w, p in paths.items()}
        one = CalibratedModel.load(model)
        return {w: one for w in WHEELS}
    assert designation is not None
    d = parse_designation(designation)
    if pressure is not None:
        kpa = float(pressure)
        return {w: prior_model(d, kpa) for w in WHEELS}
    import numpy as np

    from smarttire.io import read

    out = {}
    for w, path in recordings.items():
        rec = read(path, columns=["pressure"])  # the drive itself is read by the refinement
        if not rec.has("pressure"):
            raise DataError("no pressure channel or constant: give --pressure", str(path))
        p = np.asarray(rec["pressure"], dtype=float) if "pressure" in rec.channels else \
            np.array([float(rec.metadata["pressure"])])
        out[w] = prior_model(d, float(np.nanmedian(p)))
    return out


def _parse_drift(text: str) -> float:
    """A relative σ from ``2%`` or ``0.02``."""
    from smarttire.cli.common import relative_sigma
    from smarttire.errors import DataError

    try:
        return relative_sigma(text)
    except ValueError as exc:
        raise DataError(f"--drift {exc}") from None


@click.command("calibrate-in-service", short_help="Refine four wheels' models together from "
                                                  "one drive: their loads carry the vehicle's "
                                                  "weight and follow the load transfer.")
@click.argument("fl", type=click.Path(path_type=Path))
@click.argument("fr", type=click.Path(path_type=Path))
@click.argument("rl", type=click.Path(path_type=Path))
@click.argument("rr", type=click.Path(path_type=Path))
@click.option("-o", "--output", "outdir", required=True, metavar="OUTDIR",
              type=click.Path(file_okay=False, path_type=Path),
              help="Folder for the four refined models (FL.json ... RR.json).")
@click.option("-m", "--model", "model", type=click.Path(path_type=Path), default=None,
              help="Start from this model for all four wheels, or from a folder of "
                   "FL.json ... RR.json (an old rig calibration).")
@click.option("--prior", "designation", default=None, metavar="SIZE",
              help="Start from the size prior of this designation (225/60R16).")
@click.option("--pressure", type=PRESSURE, default=None, metavar="P",
              help="With --prior: the inflation pressure, " + PRESSURE_HELP + "; default: "
                   "each recording's pressure channel.")
@click.option("--mass", default=None, metavar="KG[±SIGMA]",
              help="The vehicle's mass, e.g. 1650±30 (σ 1 % if not given); without it the "
                   "mass is a state and its scale is not observable.")
@click.option("--wheelbase", type=WHEELBASE, default=None,
              help="Wheelbase [m]: then the centre of gravity's height and position too.")
@click.option("--drift", default=None, metavar="SIGMA",
              help="How far the four tyres may have moved together since the starting "
                   "models were made (wear, ageing), e.g. 2% or 0.02: their bias σ widened "
                   "by it, common to the four; 'auto' (with --mass): the most likely, from "
                   "the weight.")
@click.option("--switch-method", is_flag=True,
              help="Where the chosen load method measures fewer than 80 % of a wheel's "
                   "revolutions (a channel saturating at speed), refine and choose the one "
                   "that measures more (the contact length drifts with wear: refine again).")
@click.option("--keep-method", is_flag=True,
              help="With --mass: keep the starting models' load method even where their "
                   "static loads are more than 3σ off the weight and another method's "
                   "agree (by default that one is refined and chosen: a worn tyre's "
                   "contact length).")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@click.option("--force", is_flag=True, help=FORCE_MODEL_HELP)
def calibrate_in_service(fl: Path, fr: Path, rl: Path, rr: Path, outdir: Path,
                         model: Path | None, designation: str | None, pressure: float | None,
                         mass: str | None, wheelbase: float | None, drift: str | None,
                         switch_method: bool, keep_method: bool, as_json: bool,
                         force: bool = False) -> None:
    """Refine four wheels' models together from their recordings FL FR RL RR of one
    drive: the four quasi-static loads carry the vehicle's weight (--mass, when known),
    and move between the wheels as the bus's accelerations say. Writes
    OUTPUT/FL.json ... RR.json and says how much each model moved and how far its
    expected error fell."""
    import json

    from smarttire.errors import DataError
    from smarttire.in_service import WHEELS, parse_mass, summary_lines
    from smarttire.in_service import calibrate_in_service as run

    recordings = dict(zip(WHEELS, (fl, fr, rl, rr), strict=True))
    known = parse_mass(mass) if mass is not None else None
    auto = drift is not None and drift.strip().lower() == "auto"
    spread = _parse_drift(drift) if drift is not None and not auto else 0.0
    models = _starting_models(model, designation, pressure, recordings)
    inputs: list[tuple[str, Path | None]] = [
        (f"the {w} recording", p) for w, p in recordings.items()]
    if model is not None:
        inputs += ([(f"the {w} starting model", model / f"{w}.json") for w in WHEELS]
                   if model.is_dir() else [("the starting model", model)])
    paths = [outdir / f"{w}.json" for w in WHEELS]
    for path in paths:  # before any work: never over an input
        check_outputs(path, inputs, "model", force)
    result, refined = run(recordings, models, known, wheelbase, drift=spread,
                          switch_method=switch_method, fit_drift=auto,
                          weigh_method=not keep_method)
    try:
        outdir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DataError(f"cannot create the folder: {exc.strerror}", str(outdir)) from None
    written = []
    for w, path in zip(WHEELS, paths, strict=True):
        refined[w].save(path)
        written.append(path)
    if as_json:
        from smarttire.jsonsafe import json_safe

        click.echo(json.dumps(json_safe({**result.as_dict(), "files": [str(p) for p in written]}),
                              indent=2, allow_nan=False))
        return
    for line in summary_lines(result):
        click.echo(line)
    for w, path in zip(WHEELS, written, strict=True):
        info = refined[w].campaign["in_service"]
        before, after = info.get("load_error_before"), info.get("load_error_after")
        fell = (f"expected load error {before:.1f} % -> {after:.1f} %" if before is not None
                else f"expected load error -> {after:.1f} %")
        click.echo(f"wrote {path} (moved {result.wheels[w].moved:+.2f} %, {fell})")
