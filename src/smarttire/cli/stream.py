"""``smarttire stream``: frames on standard input, one JSON line per revolution out."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import click

from smarttire.cli.common import (
    CHANNELS_OPTION,
    PRESSURE_ACCURACY_OPTION,
    load_model,
    with_pressure_accuracy,
)
from smarttire.cli.types import PRESSURE, SAMPLE_RATE
from smarttire.pressure import PRESSURE_HELP

__all__ = ["CappedWarnings", "stream"]


@click.command(short_help="Frames on stdin, one JSON line per revolution on stdout.")
@click.option("-m", "--model", "model_path", required=True, type=click.Path(path_type=Path),
              metavar="MODEL.json", help="Model file from `smarttire calibrate`.")
@click.option("--binary", is_flag=True,
              help="Raw little-endian float32 frames (accelerations [, pressure]) "
                   "instead of CSV lines; time is frame index / --sample-rate.")
@click.option("--sample-rate", type=SAMPLE_RATE, default=None,
              help="Sample rate [Hz]; needed with --binary, else inferred from the "
                   "first frames' time stamps.")
@click.option("--pressure", type=PRESSURE, default=None, metavar="P",
              help="Inflation pressure when the frames carry none, " + PRESSURE_HELP + ".")
@click.option("--no-lateral", is_flag=True, help="Frames have no acc_lateral.")
@click.option("--with-pressure", is_flag=True,
              help="With --binary: each frame ends with the pressure [kPa].")
@CHANNELS_OPTION
@PRESSURE_ACCURACY_OPTION
def stream(model_path: Path, binary: bool, sample_rate: float | None, pressure: float | None,
           no_lateral: bool, with_pressure: bool, pressure_accuracy: str | None,
           channel_map: Path | None = None) -> None:
    """Blocks in, revolutions out: read frames from standard input and write one
    JSON line per revolution to standard output the moment it is complete.

    CSV lines are ``time,acc_radial,acc_tangential,acc_lateral[,pressure]``
    (SI units, kPa), or any columns named by a header line (a CSV written by
    `smarttire convert` or `smarttire simulate` pipes in as it is, and every
    input channel `smarttire estimate` reads from it, speed, temperature,
    camber, is read here too, so the numbers are the same), or a logger's
    own names and units through --channels MAP.toml. A malformed line (a
    value missing or not a number, a line over 1 MiB) is skipped and
    counted, the first of each kind said on standard error and the count at
    the end; frames back in time or with a NaN time are reported and
    skipped, at most 10 of a kind and then counted. A jump forward in time
    of more than a second is a gap after which the revolutions start anew;
    so is a clock reset (time back by more than a second, going on from
    there), also written as a line ``{"status": "clock_reset", ...}``. The
    stream goes on. While no contact patch is found (noise, a parked car, a
    constant, NaN or saturated reading), a line ``{"status": "no_patch",
    ...}`` is written each second of signal, so a consumer knows the stream
    is alive. Time stamps that jitter by up to ±0.45 sample are put back on
    their grid and a declared --sample-rate is checked against them, as the
    batch readers do.
    """
    import sys

    from smarttire.errors import DataError
    from smarttire.features import WINDOW_CHANNELS
    from smarttire.pipeline import estimate_channels
    from smarttire.recording import ACCELERATION_CHANNELS, CHANNEL_UNITS
    from smarttire.streaming import (
        CsvFrames,
        FrameReader,
        StreamingEstimator,
        binary_frames,
        json_line,
    )

    if binary and channel_map is not None:
        raise click.UsageError("--channels names the columns of CSV frames, not --binary ones")
    cmap = None
    if channel_map is not None:
        from smarttire.io.channel_map import load_channel_map

        cmap = load_channel_map(channel_map)
        if sample_rate is None:
            sample_rate = cmap.sample_rate
    if binary and sample_rate is None:
        raise click.UsageError("--binary needs --sample-rate")
    model = with_pressure_accuracy(load_model(model_path), pressure_accuracy)
    n_acc = 2 if no_lateral else 3
    metadata: dict[str, Any] = {} if cmap is None else cmap.metadata()
    if pressure is not None:
        metadata["pressure"] = pressure
    messages: list[str] = []
    accelerations = ["acc_radial", "acc_tangential"] + ([] if no_lateral else ["acc_lateral"])
    csv: CsvFrames | None = None
    if binary:
        assert sample_rate is not None
        frames: Any = binary_frames(sys.stdin.buffer, n_acc + (1 if with_pressure else 0),
                                    sample_rate, messages)
        names = ("time", *accelerations, *(["pressure"] if with_pressure else []))
    else:
        # every input channel the batch estimate reads, where a header names it;
        # without a header, pressure may follow the accelerations
        inputs = ["pressure", *(c for c in estimate_channels(model)
                                if (c in CHANNEL_UNITS or c in WINDOW_CHANNELS)
                                and c not in ("time", "pressure", *ACCELERATION_CHANNELS))]
        csv = frames = CsvFrames(getattr(sys.stdin, "buffer", sys.stdin), (1 + n_acc, 2 + n_acc),
                                 messages, ["time", *accelerations, *inputs], optional=inputs,
                                 channel_map=cmap)
    out = sys.stdout
    warn = CappedWarnings("stdin")

    def emit(rows: list[dict[str, Any]]) -> None:
        for row in rows:
            out.write(json_line(row) + "\n")
        if rows:
            out.flush()

    try:
        # The first frames tell the sample rate (unless given) and which
        # channels the frames carry.
        reader = FrameReader(frames, sample_rate, stamped=not binary).start()
        warn(reader.pop_messages())
        if csv is not None:
            names = csv.names
        if pressure is not None and "pressure" in names:
            warn([f"--pressure {pressure:g} kPa is not used: the frames carry a pressure"])
        if pressure is None and "pressure" not in names:
            raise click.UsageError(
                "the frames carry no pressure: give --pressure P (2.2bar, 32psi, 220kPa)"
                + (" or --with-pressure" if binary else "")
            )
        estimator = StreamingEstimator(model, reader.sample_rate, metadata,
                                       lateral=not no_lateral)
        for values in reader:
            emit(estimator.push_frame(values, names))
            if estimator.status:  # alive without a patch: one status line a second
                emit(estimator.pop_status())
            if messages or estimator.messages or reader.messages:
                warn([*messages, *reader.pop_messages(), *estimator.pop_messages()])
                messages.clear()
        emit(estimator.flush())
        emit(estimator.pop_status())
        warn([*messages, *reader.pop_messages(), *estimator.pop_messages()])
        messages.clear()
    except DataError as exc:
        raise exc.with_source("stdin") from None
    finally:
        warn(messages)
        if csv is not None:
            warn(csv.summary())
        warn.summary()


#: Warnings of one kind shown before the others are only counted.
WARNING_LIMIT = 10


def _warning_kind(message: str) -> str:
    """``message`` without its numbers and quoted text: what kind of warning it is."""
    text = re.sub(r"'[^']*'|\"[^\"]*\"", "''", message)
    return re.sub(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?|\bnan\b|\binf\b", "#", text,
                  flags=re.IGNORECASE)


class CappedWarnings:
    """Print warnings about ``source`` on stderr: the first :data:`WARNING_LIMIT` of
    each kind, then only count them; :meth:`summary` says how many were not shown."""

    def __init__(self, source: str, limit: int = WARNING_LIMIT) -> None:
        self.source = source
        self.limit = limit
        self.seen: dict[str, int] = {}
        self.hidden = 0

    def __call__(self, messages: list[str]) -> None:
        from smarttire.io._files import plain_message

        for message in messages:
            kind = _warning_kind(message)
            self.seen[kind] = self.seen.get(kind, 0) + 1
            if self.seen[kind] <= self.limit:
                click.echo(f"smarttire: warning: {self.source}: {plain_message(message)}",
                           err=True)
            else:
                self.hidden += 1

    def summary(self) -> None:
        """One line: how many warnings were counted and not shown (if any)."""
        if self.hidden:
            click.echo(
                f"smarttire: warning: {self.source}: {self.hidden} more warning(s) not shown "
                f"(only the first {self.limit} of each kind are)",
                err=True,
            )
            self.hidden = 0
