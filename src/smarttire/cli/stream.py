"""``smarttire stream``: frames on standard input, one JSON line per revolution out."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import click

from smarttire.cli.common import PRESSURE_ACCURACY_OPTION, load_model, with_pressure_accuracy

__all__ = ["CappedWarnings", "stream"]


@click.command()
@click.option("-m", "--model", "model_path", required=True, type=click.Path(path_type=Path),
              help="Model file from `smarttire calibrate`.")
@click.option("--binary", is_flag=True,
              help="Raw little-endian float32 frames (accelerations [, pressure]) "
                   "instead of CSV lines; time is frame index / --sample-rate.")
@click.option("--sample-rate", type=click.FloatRange(0.0, min_open=True), default=None,
              help="Sample rate [Hz]; needed with --binary, else inferred from the "
                   "first frames' time stamps.")
@click.option("--pressure", type=float, default=None,
              help="Inflation pressure [kPa] when the frames carry none.")
@click.option("--no-lateral", is_flag=True, help="Frames have no acc_lateral.")
@click.option("--with-pressure", is_flag=True,
              help="With --binary: each frame ends with the pressure [kPa].")
@PRESSURE_ACCURACY_OPTION
def stream(model_path: Path, binary: bool, sample_rate: float | None, pressure: float | None,
           no_lateral: bool, with_pressure: bool, pressure_accuracy: str | None) -> None:
    """Blocks in, revolutions out: read frames from standard input and write one
    JSON line per revolution to standard output the moment it is complete.

    CSV lines are ``time,acc_radial,acc_tangential,acc_lateral[,pressure]``
    (SI units, kPa), or any columns named by a header line (a CSV written by
    `smarttire convert` pipes in as it is). Bad lines and frames (time back,
    NaN) are reported on standard error and skipped, at most 10 of a kind
    and then counted; a jump forward in time of more than a second is a gap
    after which the revolutions start anew. The stream goes on. While no
    contact patch is plausible (noise, a parked car), nothing is segmented
    and a line ``{"status": "no_patch", ...}`` is written each second of
    signal, so a consumer knows the stream is alive. Time stamps that
    jitter by up to ±0.45 sample are put back on their grid and a declared
    --sample-rate is checked against them, as the batch readers do.
    """
    import sys

    from smarttire.streaming import (
        FrameReader,
        StreamingEstimator,
        binary_frames,
        csv_frames,
        json_line,
    )

    if binary and sample_rate is None:
        raise click.UsageError("--binary needs --sample-rate")
    model = with_pressure_accuracy(load_model(model_path), pressure_accuracy)
    n_acc = 2 if no_lateral else 3
    metadata = {} if pressure is None else {"pressure": pressure}
    messages: list[str] = []
    if binary:
        assert sample_rate is not None
        frames = binary_frames(sys.stdin.buffer, n_acc + (1 if with_pressure else 0),
                               sample_rate, messages)
    else:
        channels = ["time", "acc_radial", "acc_tangential", "acc_lateral", "pressure"]
        if no_lateral:
            channels.remove("acc_lateral")
        frames = csv_frames(sys.stdin, (1 + n_acc, 2 + n_acc), messages, channels)
    out = sys.stdout
    warn = CappedWarnings("stdin")

    def emit(rows: list[dict[str, Any]]) -> None:
        for row in rows:
            out.write(json_line(row) + "\n")
        if rows:
            out.flush()

    try:
        # The first frames tell the sample rate (unless given) and whether the
        # frames carry the pressure.
        reader = FrameReader(frames, sample_rate, stamped=not binary).start()
        warn(reader.pop_messages())
        if pressure is None and reader.n_values != 2 + n_acc:
            raise click.UsageError(
                "the frames carry no pressure: give --pressure KPA"
                + (" or --with-pressure" if binary else "")
            )
        estimator = StreamingEstimator(model, reader.sample_rate, metadata,
                                       lateral=not no_lateral)
        for values in reader:
            emit(estimator.push_frame(values))
            if estimator.status:  # alive without a patch: one status line a second
                emit(estimator.pop_status())
            if messages or estimator.messages or reader.messages:
                warn([*messages, *reader.pop_messages(), *estimator.pop_messages()])
                messages.clear()
        emit(estimator.flush())
        warn([*messages, *reader.pop_messages(), *estimator.pop_messages()])
        messages.clear()
    finally:
        warn(messages)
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
