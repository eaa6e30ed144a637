"""``smarttire convert IN OUT [--channels MAP.toml]``: between any two supported formats.

Registered on the ``smarttire`` group as a lazy command; errors (bad data,
missing files) become one line on stderr and exit status 1 there. The output
is written under a temporary name and renamed when complete, so a failure
never leaves half a file.
"""

from __future__ import annotations

from pathlib import Path

import click

__all__ = ["convert"]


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
def convert(source: Path, destination: Path, channel_map: Path | None) -> None:
    """Convert the recording IN to OUT; the formats follow the extensions
    (.parquet, .csv, .mf4, .mdf, .tdms, .mat)."""
    from smarttire.io import format_module, read, write
    from smarttire.progress import stages

    format_module(destination)  # an unknown output extension fails before reading
    with stages(["read", "write"], "convert") as step:
        step("read")
        recording = read(source, channels=channel_map)
        step("write")
        write(recording, destination)
    click.echo(
        f"{destination}: {recording.n_samples} samples, "
        f"{len(recording.channel_names)} channels ({', '.join(recording.channel_names)})"
    )
