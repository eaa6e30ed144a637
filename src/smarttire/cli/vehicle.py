"""``smarttire vehicle``: mass and centre of gravity from the four wheels' tables."""

from __future__ import annotations

import json
from pathlib import Path

import click

from smarttire.cli.common import table
from smarttire.cli.types import TRACK, WHEELBASE
from smarttire.errors import DataError

__all__ = ["vehicle"]


@click.command(short_help="Vehicle mass and centre of gravity from the four wheels' per-"
                          "revolution load tables.")
@click.option("--fl", type=click.Path(path_type=Path), required=True,
              help="Per-revolution table (smarttire estimate) of the front left wheel.")
@click.option("--fr", type=click.Path(path_type=Path), required=True, help="Front right.")
@click.option("--rl", type=click.Path(path_type=Path), required=True, help="Rear left.")
@click.option("--rr", type=click.Path(path_type=Path), required=True, help="Rear right.")
@click.option("--wheelbase", type=WHEELBASE, required=True,
              help="Wheelbase [m].")
@click.option("--track", type=TRACK, required=True,
              help="Track width [m].")
@click.option("--json", "as_json", is_flag=True, help="Print the estimate as JSON.")
def vehicle(fl: Path, fr: Path, rl: Path, rr: Path, wheelbase: float, track: float,
            as_json: bool) -> None:
    """Vehicle mass and centre of gravity (behind the front axle, left of the
    centreline, height) from the four wheels' per-revolution loads of one
    drive on level road."""
    import numpy as np

    from smarttire.io.tables import read_table
    from smarttire.vehicle import VehicleGeometry, estimate_vehicle

    tables = {}
    for wheel, path in (("FL", fl), ("FR", fr), ("RL", rl), ("RR", rr)):
        try:
            tables[wheel] = read_table(path)
        except DataError:
            raise
        except (ValueError, KeyError) as exc:
            raise DataError(f"not a per-revolution table ({exc})", str(path)) from None
        if "acc_radial" in tables[wheel]:  # its load column would be the label
            raise DataError(
                "not a per-revolution table of `smarttire estimate` (a recording? run "
                "`smarttire estimate` on it first)", str(path))
        if "load" in tables[wheel] and not np.isfinite(
                tables[wheel]["load"].to_numpy(dtype=np.float64)).any():
            raise DataError("no finite load in the table (every revolution's load is NaN)",
                            str(path))
    est = estimate_vehicle(tables, VehicleGeometry(wheelbase, track))
    if as_json:
        from smarttire.jsonsafe import json_safe

        click.echo(json.dumps(json_safe(est.as_dict()), indent=2, allow_nan=False))
        return
    rows = [["quantity", "value", "± std", "unit"],
            ["mass", f"{est.mass:.1f}", f"{est.mass_std:.1f}", "kg"],
            ["cg behind front axle", f"{est.x_cg:.3f}", f"{est.x_cg_std:.3f}", "m"],
            ["cg left of centreline", f"{est.y_cg:.3f}", f"{est.y_cg_std:.3f}", "m"],
            ["cg height", f"{est.h_cg:.3f}", f"{est.h_cg_std:.3f}", "m"]]
    click.echo("\n".join(table(rows, right={1, 2})))
    for note in est.notes:
        click.echo(f"note: {note}")
