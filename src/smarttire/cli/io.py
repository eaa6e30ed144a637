"""``smarttire info`` and ``smarttire convert``: what a file holds, and between formats.

``convert`` writes its output under a temporary name and renames it when
complete, so a failure never leaves half a file.
"""

from __future__ import annotations

import json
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
)

__all__ = ["convert", "format_summary", "info"]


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
            ["duration", f"{number(summary['duration'])} s"],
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


@click.command()
@click.argument("recording", type=RECORDING)
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
@CHANNELS_OPTION
def info(recording: Path, as_json: bool, channel_map: Path | None) -> None:
    """Summarise RECORDING: channels with units, NaN counts, duration, sample
    rate, gaps, ranges of the inputs and labels, metadata and processing history."""
    from smarttire.io import read

    if recording.suffix.lower() == ".json" and is_model_file(recording):
        model = load_model(recording)
        if as_json:
            click.echo(json.dumps({"file": str(recording), "chosen": model.chosen,
                                   "selection": model.selection}, indent=2))
        else:
            click.echo(format_model(model))
        return
    with reading_recording(recording):
        summary = read(recording, channel_map).summary()
    if as_json:
        click.echo(json.dumps({"file": str(recording), **summary}, indent=2))
    else:
        click.echo(format_summary(recording, summary))


@click.command()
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
