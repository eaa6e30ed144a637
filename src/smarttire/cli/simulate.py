"""``smarttire simulate``: campaigns, drives and worlds from the command line (thin layer).

Registered in :mod:`smarttire.cli` as a lazy command: ``smarttire info`` does
not import the simulator.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from smarttire.cli.common import (
    FORCE_FOLDER_HELP,
    FORCE_HELP,
    check_folder_output,
    check_outputs,
    check_planned_outputs,
)
from smarttire.cli.types import DURATION, SAMPLE_RATE, FiniteFloat
from smarttire.errors import DataError
from smarttire.simulate.campaign import DESIGNS, FORMATS, write_campaign
from smarttire.simulate.scenarios import DEFAULT_DURATIONS, SCENARIOS, simulate_drive

__all__ = ["simulate"]


def _cambers(ctx: click.Context, param: click.Parameter, value: str | None) -> tuple[float, ...]:
    """``-2,2`` -> (-2.0, 2.0): cambers [deg] of conditions added to a rig campaign."""
    if not value:
        return ()
    try:
        out = tuple(float(v) for v in value.split(",") if v.strip())
    except ValueError:
        raise click.BadParameter(f"{value!r}: expected degrees separated by commas, "
                                 "e.g. -2,2") from None
    if any(not -10.0 <= c <= 10.0 for c in out):
        raise click.BadParameter("cambers must lie within -10..10 deg")
    return out


CAMBER_HELP = ("Add rig conditions at these cambers [deg], comma-separated (e.g. -2,2), "
               "at the middle load, 220 kPa, 8 mm and zero slip, as a flat-track rig tilts "
               "the wheel: calibration then measures camber's share of the slip angle.")


class _QuietAliases(click.Option):
    """An option whose help shows its first spelling only; the others still parse."""

    def get_help_record(self, ctx: click.Context) -> tuple[str, str] | None:
        spellings = self.opts
        self.opts = spellings[:1]
        try:
            return super().get_help_record(ctx)
        finally:
            self.opts = spellings


#: ``--rig-cambers`` on ``simulate campaign`` and ``simulate world`` (``--camber`` and
#: ``--rig-camber`` are accepted too, unlisted).
rig_cambers_option = click.option(
    "--rig-cambers", "--rig-camber", "--camber", "cambers", cls=_QuietAliases, default=None,
    metavar="DEG,DEG", callback=_cambers, help=CAMBER_HELP)


@click.group(short_help="Simulated recordings with known truth: a rig campaign, a drive, a "
                        "vehicle's four wheels, a randomized world.")
def simulate() -> None:
    """Simulate in-tyre accelerometer recordings with known truth."""


@simulate.command(short_help="A rig campaign of steady conditions with the truth as labels "
                             "(--rig-cambers: camber conditions too).")
@click.argument("outdir", type=click.Path(path_type=Path))
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of every draw.")
@click.option("--format", "fmt", type=click.Choice(list(FORMATS)), default="parquet",
              show_default=True, help="File format of the recordings.")
@click.option("--design", type=click.Choice(list(DESIGNS)), default="default",
              show_default=True, help="Design of experiments.")
@click.option("--sample-rate", type=SAMPLE_RATE, default=10000.0, show_default=True,
              help="Samples per second [Hz].")
@rig_cambers_option
@click.option("--force", is_flag=True, help=FORCE_FOLDER_HELP)
def campaign(outdir: Path, seed: int, fmt: str, design: str, sample_rate: float,
             cambers: tuple[float, ...], force: bool = False) -> None:
    """Write a campaign of steady conditions to OUTDIR (and OUTDIR/campaign.csv)."""
    from smarttire.simulate.campaign import campaign_outputs

    check_folder_output(outdir, "the campaign")
    check_planned_outputs(campaign_outputs(outdir, seed=seed, fmt=fmt, design=design,
                                           cambers=cambers), [], force)
    paths = write_campaign(outdir, seed=seed, fmt=fmt, design=design, sample_rate=sample_rate,
                           cambers=cambers)
    click.echo(f"wrote {len(paths)} recordings and campaign.csv to {outdir}")


#: Inputs of `simulate drive` beyond the scenario: option name -> (type, help).
DRIVE_INPUTS: dict[str, tuple[Any, str]] = {
    "load": (FiniteFloat(0.0, 1e5, unit="N"), "base load [N] (5000)"),
    "pressure": (FiniteFloat(0.0, 2000.0, unit="kPa"), "inflation pressure [kPa] (220)"),
    "speed": (FiniteFloat(0.0, 150.0, unit="m/s"),
              "speed [m/s] where the scenario has no speed profile (16.7)"),
    "tread_depth": (FiniteFloat(0.0, 30.0, unit="mm"), "tread depth [mm] (8)"),
    "roughness": (FiniteFloat(0.0, 1.0),
                  "road roughness: relative rms of the dynamic load (0.03)"),
    "temperature": (FiniteFloat(-60.0, 150.0, unit="°C"), "sensor temperature [°C] (25)"),
    "camber": (FiniteFloat(-10.0, 10.0, unit="deg"), "camber [deg] (0)"),
    "tire_size": (str, "tyre size, e.g. 205/55R16 (default 225/60R16)"),
    "sensor_noise": (FiniteFloat(0.0, unit="g"),
                     "white noise of the sensor part, rms [g] (0.2)"),
    "sensor_range": (FiniteFloat(0.0, min_open=True, unit="g"),
                     "range of the sensor part, ± [g] (2000)"),
    "sensor_unit": (int, "which unit of the sensor part: the seed of its static errors "
                         "(offset, sensitivity, cross-axis; default 0, the campaign's)"),
}


def _scenario_file(path: Path | None) -> dict[str, Any]:
    """The inputs of a TOML scenario file (keys as the options, with _ or -)."""
    if path is None:
        return {}
    import tomllib

    hint = "(give a TOML file of the options of `smarttire simulate drive`: load = 4500, say)"
    if path.is_dir():
        raise DataError(f"is a folder, not a scenario file {hint}", str(path))
    if not path.exists():
        raise DataError(f"no such file {hint}", str(path))
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DataError(f"not a TOML scenario file: {exc} {hint}", str(path)) from None
    out = {str(k).replace("-", "_"): v for k, v in data.items()}
    known = {*DRIVE_INPUTS, "scenario", "seed", "duration", "sample_rate", "shoulders"}
    unknown = sorted(set(out) - known)
    if unknown:
        raise click.BadParameter(
            f"{path}: unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}",
            param_hint="'--scenario-file'")
    numbers = {"duration": DURATION, "sample_rate": SAMPLE_RATE,
               **{k: kind for k, (kind, _) in DRIVE_INPUTS.items()
                  if isinstance(kind, FiniteFloat)}}
    for key, kind in numbers.items():  # the checks of the options, for the file's values
        if key in out:
            try:
                out[key] = kind.convert(out[key], None, None)
            except click.BadParameter as exc:
                raise click.BadParameter(f"{path}: {key}: {exc.message}",
                                         param_hint="'--scenario-file'") from None
    return out


#: Peak memory of :func:`~smarttire.simulate.scenarios.simulate_drive` per sample
#: [bytes] (400 to 660 measured with tracemalloc on 5 and 20 s drives), with room
#: for writing the file.
SIMULATION_BYTES_PER_SAMPLE = 800


def _memory_bytes() -> int | None:
    """This machine's physical memory [bytes] (None where it cannot be asked)."""
    import os

    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def check_drive_size(duration: float, sample_rate: float) -> None:
    """Refuse, as bad usage, a drive of no samples or of more than this machine can hold.

    Raises
    ------
    click.BadParameter
        Saying how many samples that is, and the longest drive that fits.
    """
    n = round(duration * sample_rate)
    what = f"{duration:g} s at {sample_rate:g} Hz"
    if n < 2:
        raise click.BadParameter(f"{what} is {n} sample(s): give a drive of at least 2 samples",
                                 param_hint="'--duration'")
    memory = _memory_bytes()
    if memory is not None and n * SIMULATION_BYTES_PER_SAMPLE > memory:
        longest = memory / SIMULATION_BYTES_PER_SAMPLE / sample_rate
        raise click.BadParameter(
            f"{what} is {n:.3g} samples, about {n * SIMULATION_BYTES_PER_SAMPLE / 1e9:.3g} GB "
            f"to simulate, and this machine has {memory / 1e9:.3g} GB: give at most "
            f"{longest:.3g} s at {sample_rate:g} Hz (or simulate several drives)",
            param_hint="'--duration'")


def _drive_options(fn: Any) -> Any:
    for name, (kind, text) in reversed(DRIVE_INPUTS.items()):
        fn = click.option(f"--{name.replace('_', '-')}", name, type=kind, default=None,
                          help=text)(fn)
    return fn


@simulate.command(short_help="One drive: a named scenario, every input an option or a key of "
                             "a TOML scenario file.")
@click.argument("outfile", type=click.Path(path_type=Path))
@click.option("--scenario", type=click.Choice(list(SCENARIOS)), default=None,
              help="Named drive (default mixed); straight holds the speed within "
                   "±2\N{NO-BREAK SPACE}% on one slow sine.")
@click.option("--seed", type=int, default=None, help="Seed of every draw (default 0).")
@click.option("--duration", type=DURATION, default=None,
              help="Duration [s] (default: the scenario's).")
@click.option("--sample-rate", type=SAMPLE_RATE, default=None,
              help="Samples per second [Hz] (default 10000).")
@click.option("--shoulders", is_flag=True, default=None,
              help="Add radial sensors on both shoulders.")
@click.option("--scenario-file", type=click.Path(path_type=Path), metavar="FILE",
              default=None, help="A TOML file of these inputs (the options override it).")
@_drive_options
@click.option("--force", is_flag=True, help=FORCE_HELP)
def drive(outfile: Path, scenario: str | None, seed: int | None, duration: float | None,
          sample_rate: float | None, shoulders: bool | None, scenario_file: Path | None,
          force: bool, **inputs: Any) -> None:
    """Write one simulated drive to OUTFILE (.parquet, .csv, .mf4, .tdms or .mat).

    Every input of the Python API is an option or a key of a TOML scenario
    file (--scenario-file; the source's examples/scenarios/motorway.toml is
    one: copy it and edit it): load, pressure, speed, tread depth, road
    roughness, temperature, camber, tyre size, the sensor part's noise, range
    and static errors, shoulder sensors.
    """
    from smarttire.io._files import replacing_foreign_files

    if outfile.is_dir():
        raise DataError("is a folder, not a file to write (give a file name ending in "
                        f"{', '.join('.' + f for f in FORMATS)})", str(outfile))
    check_outputs(outfile, [("the scenario file", scenario_file)], "recording", force)
    with replacing_foreign_files(force):
        _drive(outfile, scenario, seed, duration, sample_rate, shoulders, scenario_file, inputs)


def _drive(outfile: Path, scenario: str | None, seed: int | None, duration: float | None,
           sample_rate: float | None, shoulders: bool | None, scenario_file: Path | None,
           inputs: dict[str, Any]) -> None:
    from smarttire import io
    from smarttire.simulate.sensor import SensorParameters
    from smarttire.simulate.shoulders import ShoulderSensors
    from smarttire.simulate.world import tire_for_size

    if outfile.suffix.lower().lstrip(".") not in FORMATS:
        raise click.BadParameter(
            f"OUTFILE must end in {', '.join('.' + f for f in FORMATS)}", param_hint="OUTFILE"
        )
    given = _scenario_file(scenario_file)
    given.update({k: v for k, v in {"scenario": scenario, "seed": seed, "duration": duration,
                                    "sample_rate": sample_rate, "shoulders": shoulders,
                                    **inputs}.items() if v is not None})
    name = str(given.pop("scenario", "mixed"))
    if name not in SCENARIOS:
        raise click.BadParameter(f"unknown scenario {name!r}", param_hint="'--scenario'")
    check_drive_size(float(given.get("duration", DEFAULT_DURATIONS[name])),
                     float(given.get("sample_rate", 10000.0)))
    names = ("load", "pressure", "speed", "tread_depth", "roughness", "temperature")
    overrides: dict[str, Any] = {k: float(given.pop(k)) for k in names if k in given}
    sensor = SensorParameters()
    changes: dict[str, Any] = {}
    if "sensor_noise" in given:
        changes["white_noise"] = float(given.pop("sensor_noise"))
    if "sensor_range" in given:
        changes["range"] = float(given.pop("sensor_range"))
    if "sensor_unit" in given:
        changes["unit_seed"] = int(given.pop("sensor_unit"))
    if changes:
        import dataclasses

        sensor = dataclasses.replace(sensor, **changes)
    tire = None
    if "tire_size" in given:
        try:
            tire = tire_for_size(str(given.pop("tire_size")))
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="'--tire-size'") from None
    try:
        rec = simulate_drive(
            name, seed=int(given.pop("seed", 0)),
            duration=given.pop("duration", None),
            sample_rate=float(given.pop("sample_rate", 10000.0)),
            tire=tire, sensor=sensor,
            shoulders=ShoulderSensors() if given.pop("shoulders", False) else None,
            camber=float(given.pop("camber", 0.0)),
            **overrides,
        )
    except (TypeError, ValueError) as exc:
        raise click.BadParameter(str(exc)) from None
    path = io.write(rec, outfile)
    click.echo(f"wrote {rec.n_samples} samples ({rec.duration:.1f} s, {name}) to {path}")


@simulate.command(short_help="A randomized world (tyre, sensor part, road, vehicle): its rig "
                             "campaign, its six drives and world.json.")
@click.argument("outdir", type=click.Path(path_type=Path))
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the world (tyre, sensor part, road, vehicle, rig) and its drives.")
@click.option("--quick", is_flag=True,
              help="A small campaign design and short drives (a world in seconds).")
@click.option("--format", "fmt", type=click.Choice(list(FORMATS)), default="parquet",
              show_default=True, help="File format of the recordings.")
@rig_cambers_option
@click.option("--force", is_flag=True, help=FORCE_FOLDER_HELP)
def world(outdir: Path, seed: int, quick: bool, fmt: str, cambers: tuple[float, ...],
          force: bool = False) -> None:
    """Write a randomized world to OUTDIR: world.json, its rig campaign in
    OUTDIR/campaign/ and every scenario's drive in OUTDIR/drives/.

    The same seed writes the same files, bit for bit.
    """
    from smarttire.simulate.world import write_world

    check_folder_output(outdir, "the world")
    check_planned_outputs([(outdir / "world.json", "world"),
                           (outdir / "campaign" / "campaign.csv", "campaign index"),
                           *((outdir / "drives" / f"{s}.{fmt}", "recording") for s in SCENARIOS)],
                          [], force)
    write_world(outdir, seed, quick=quick, fmt=fmt, echo=click.echo, rig_cambers=cambers)


from smarttire.cli.simulate_vehicle import vehicle as _vehicle  # noqa: E402

simulate.add_command(_vehicle)
