"""``smarttire simulate vehicle``: one drive of a four-wheel vehicle (thin layer)."""

from __future__ import annotations

from pathlib import Path

import click

from smarttire.cli.common import FORCE_FOLDER_HELP
from smarttire.cli.types import FiniteFloat
from smarttire.simulate.campaign import FORMATS

__all__ = ["vehicle"]


@click.command(short_help="Four wheels of one drive (FL, FR, RL, RR) with load transfer and "
                          "the bus's accelerations, and vehicle.json, the truth.")
@click.argument("outdir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the world (tyre, road, sensor part type), the vehicle and the drive.")
@click.option("--quick", is_flag=True, help="A 20 s drive (and quick rig campaigns).")
@click.option("--duration", type=FiniteFloat(1.0, 3600.0, unit="s"), default=None,
              help="Drive duration [s] (default 60, 20 with --quick).")
@click.option("--campaigns", is_flag=True,
              help="Also write each tyre's rig campaign with its own sensor unit "
                   "(OUTDIR/campaign_FL/ ...).")
@click.option("--format", "fmt", type=click.Choice(list(FORMATS)), default="parquet",
              show_default=True, help="File format of the recordings.")
@click.option("--force", is_flag=True, help=FORCE_FOLDER_HELP)
def vehicle(outdir: Path, seed: int, quick: bool, duration: float | None, campaigns: bool,
            fmt: str, force: bool = False) -> None:
    """Write one drive of a four-wheel vehicle to OUTDIR: FL, FR, RL and RR
    recordings (each with the vehicle's bus channels vehicle_acc_longitudinal,
    vehicle_acc_lateral and steering_angle beside its own speed) and
    vehicle.json (the vehicle's mass, centre of gravity and geometry: the truth).

    The loads carry the quasi-static load transfer of braking, accelerating and
    cornering; the four quasi-static loads sum to the vehicle's weight.
    """
    from smarttire.cli.common import check_planned_outputs
    from smarttire.simulate.vehicle import WHEELS, write_vehicle

    check_planned_outputs([*((outdir / f"{w}.{fmt}", "recording") for w in WHEELS),
                           (outdir / "vehicle.json", "vehicle truth")], [], force)

    write_vehicle(outdir, seed, quick=quick, fmt=fmt, campaigns=campaigns, echo=click.echo,
                  duration=duration)
