"""``smarttire info`` and ``smarttire convert``: what a file holds, and between formats.

``convert`` writes its output under a temporary name and renames it when
complete, so a failure never leaves half a file.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import click

from smarttire.cli.common import (
    CHANNELS_OPTION,
    FORCE_HELP,
    RECORDING,
    check_outputs,
    format_model,
    is_model_file,
    load_model,
    number,
    reading_recording,
    table,
    warn,
)

__all__ = ["convert", "format_summary", "info", "range_note"]

#: The radial acceleration at the contact patch's edges over the centripetal
#: v²/R: about 3 to 4 on a car tyre.
EDGE_PEAK_FACTORS = (3.0, 4.0)
#: Above this speed [m/s] a speed channel is not a tyre's (1000 km/h is 278 m/s).
MAX_TYRE_SPEED = 300.0


def _tyre_radius(tire: Any) -> float | None:
    """The tyre's outer radius [m] from the metadata: ``outer_radius``, else its size."""
    if not isinstance(tire, dict):
        return None
    radius = tire.get("outer_radius")
    if isinstance(radius, int | float) and math.isfinite(radius) and radius > 0:
        return float(radius)
    if isinstance(tire.get("size"), str):
        from smarttire.errors import DataError
        from smarttire.prior import parse_designation

        try:
            return parse_designation(tire["size"]).outer_radius
        except DataError:
            return None
    return None


def range_note(summary: dict[str, Any]) -> str | None:
    """Why the sensor's declared range looks too small for this recording, or None.

    The range (``metadata["sensor"]["range"]`` [g]) is too small when an
    acceleration channel reaches it, or when the top speed ``v`` on the tyre's
    radius ``R`` puts the patch edges' peak, 3 to 4 times ``v²/R``, above it:
    every revolution past the range is then flagged saturated.

    Examples
    --------
    >>> summary = {"metadata": {"sensor": {"range": 200}, "tire": {"outer_radius": 0.34}},
    ...            "channels": {"acc_radial": {"min": 10.0, "max": 3500.0}},
    ...            "ranges": {"speed": {"unit": "m/s", "max": 16.7}}}
    >>> print(range_note(summary))  # doctest: +NORMALIZE_WHITESPACE
    the sensor's declared range, ±200 g, is below this recording's accelerations:
    acc_radial reaches 357 g; 60 km/h on a 0.340 m tyre puts the contact patch's
    edges at about 251-335 g (3-4 v²/R). Every revolution past the range is flagged
    saturated and loses that axis's features (if the sensor part's range is wider,
    declare it: the channel map's [sensor] range, or sensor.range in the metadata)
    >>> summary["metadata"]["sensor"]["range"] = 2000
    >>> range_note(summary) is None
    True
    """
    from smarttire.constants import G
    from smarttire.recording import ACCELERATION_CHANNELS

    metadata = summary.get("metadata") or {}
    sensor = metadata.get("sensor")
    declared = sensor.get("range") if isinstance(sensor, dict) else None
    if not isinstance(declared, int | float) or not math.isfinite(declared) or declared <= 0:
        return None
    reasons = []
    peaks = {name: max(abs(v) for v in (channel["min"], channel["max"]) if v is not None)
             for name, channel in summary.get("channels", {}).items()
             if name in ACCELERATION_CHANNELS and channel.get("max") is not None}
    if peaks:
        name = max(peaks, key=lambda n: peaks[n])
        if peaks[name] >= 0.99 * declared * G:
            reasons.append(f"{name} reaches {peaks[name] / G:.0f} g")
    speed = summary.get("ranges", {}).get("speed") or {}
    top = speed.get("max") if speed.get("unit") == "m/s" else None
    radius = _tyre_radius(metadata.get("tire"))
    # A speed beyond any tyre's (1e200 m/s in a damaged file) says nothing of the range.
    if isinstance(top, int | float) and 0 < top < MAX_TYRE_SPEED and radius:
        low, high = (f * top * top / radius / G for f in EDGE_PEAK_FACTORS)
        if low > declared:
            reasons.append(f"{top * 3.6:.0f} km/h on a {radius:.3f} m tyre puts the contact "
                           f"patch's edges at about {low:.0f}-{high:.0f} g "
                           f"({EDGE_PEAK_FACTORS[0]:g}-{EDGE_PEAK_FACTORS[1]:g} v²/R)")
    if not reasons:
        return None
    return (f"the sensor's declared range, ±{declared:g} g, is below this recording's "
            f"accelerations: {'; '.join(reasons)}. Every revolution past the range is "
            "flagged saturated and loses that axis's features (if the sensor part's range "
            "is wider, declare it: the channel map's [sensor] range, or sensor.range in "
            "the metadata)")


def format_summary(path: Path, summary: dict[str, Any]) -> str:
    """The text ``smarttire info`` prints for :meth:`Recording.summary`."""
    rate = f"{number(summary['sample_rate'])} Hz"
    if summary["sample_rate_inferred"]:
        rate += " (inferred from the median time step)"
    gaps = str(summary["n_gaps"])
    if summary["n_gaps"]:
        gaps += f", longest {number(summary['longest_gap'])} s"
    lines = table(
        [
            ["file", f"{path} ({path.suffix.lstrip('.').lower()})"],
            ["n_samples", str(summary["n_samples"])],
            # to the millisecond: first to last sample, 59.9999 s at 10 kHz, reads 60 s
            ["duration", f"{number(round(summary['duration'], 3))} s"],
            ["sample_rate", rate],
            ["gaps", gaps],
        ],
        right=set(),
    )
    lines += ["", "channels"]
    rows = [["  name", "unit", "NaN", "min", "max"]]
    for name, channel in summary["channels"].items():
        rows.append(
            [f"  {name}", channel["unit"], str(channel["n_nan"]),
             number(channel["min"]), number(channel["max"])]
        )
    lines += table(rows, right={2, 3, 4})
    lines += ["", "inputs and labels"]
    if summary["ranges"]:
        rows = [["  name", "unit", "from", "min", "max"]]
        for name, rng in summary["ranges"].items():
            rows.append(
                [f"  {name}", rng["unit"], rng["source"], number(rng["min"]),
                 number(rng["max"])]
            )
        lines += table(rows, right={3, 4})
    else:
        lines.append("  none")
    lines += ["", "metadata"]
    metadata = summary["metadata"]
    lines += [f"  {key}: {json.dumps(value)}" for key, value in metadata.items()] or ["  none"]
    lines += ["", "processing"]
    steps = summary["processing"]
    lines += [f"  {i}. {step}" for i, step in enumerate(steps, 1)] or ["  none"]
    return "\n".join(lines)


@click.command(short_help="What a recording holds (channels, units, gaps, NaN, ranges, "
                          "metadata), or a model file's chosen methods.")
@click.argument("recording", type=RECORDING)
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
@CHANNELS_OPTION
def info(recording: Path, as_json: bool, channel_map: Path | None) -> None:
    """Summarise RECORDING: channels with units, NaN counts, duration, sample
    rate, gaps, ranges of the inputs and labels, metadata and processing history."""
    from smarttire.io import read
    from smarttire.jsonsafe import json_safe

    if recording.suffix.lower() == ".json" and is_model_file(recording):
        model = load_model(recording)
        if as_json:
            click.echo(json.dumps(json_safe({"file": str(recording), "chosen": model.chosen,
                                             "selection": model.selection}),
                                  indent=2, allow_nan=False))
        else:
            click.echo(format_model(model))
        return
    with reading_recording(recording):
        summary = read(recording, channel_map).summary()
    note = range_note(summary)
    if note:
        warn([note], recording)
    if as_json:
        click.echo(json.dumps(json_safe({"file": str(recording), **summary}), indent=2,
                              allow_nan=False))
    else:
        click.echo(format_summary(recording, summary))


@click.command(short_help="Convert a recording between any two formats (channel map and units "
                          "included).")
@click.argument("source", metavar="IN", type=click.Path(path_type=Path))
@click.argument("destination", metavar="OUT", type=click.Path(path_type=Path))
@click.option(
    "--channels",
    "channel_map",
    metavar="MAP.toml",
    type=click.Path(path_type=Path),
    help="Channel map: the file's channel names and units → the contract's.",
)
@click.option("--force", is_flag=True, help=FORCE_HELP)
def convert(source: Path, destination: Path, channel_map: Path | None, force: bool) -> None:
    """Convert the recording IN to OUT; the formats follow the extensions
    (.parquet, .csv, .mf4, .mdf, .tdms, .mat)."""
    from smarttire.io import format_module, read, write
    from smarttire.io._files import replacing_foreign_files
    from smarttire.progress import stages

    check_outputs(destination, [("the recording", source), ("the channel map", channel_map)],
                  "recording", force)
    with replacing_foreign_files(force):
        format_module(destination)  # an unknown output extension fails before reading
        with stages(["read", "write"], "convert") as step:
            step("read")
            with reading_recording(source):
                recording = read(source, channels=channel_map)
            step("write")
            write(recording, destination)
    click.echo(
        f"{destination}: {recording.n_samples} samples, "
        f"{len(recording.channel_names)} channels ({', '.join(recording.channel_names)})"
    )
