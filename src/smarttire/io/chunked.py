"""Recordings longer than memory: read in blocks.

:func:`iter_blocks` reads any supported file (Parquet row groups, MDF4 record
blocks, TDMS slices, MATLAB v7.3 slices, CSV row chunks) as consecutive
:class:`~smarttire.recording.Recording` blocks that share the sample rate and
metadata. :func:`smarttire.pipeline.estimate_chunked` feeds those blocks to the
streaming estimator, which holds about one revolution of samples: the table of
:func:`smarttire.pipeline.estimate` on the whole file, with memory that does
not grow with the file's length.
"""

from __future__ import annotations

import os
from collections.abc import Generator, Iterable
from pathlib import Path

from smarttire.io.channel_map import ChannelMap, as_channel_map
from smarttire.io.sources import Assembler, named_errors, open_source
from smarttire.recording import Recording
from smarttire.timebase import checked

__all__ = ["DEFAULT_BLOCK_SAMPLES", "MapArg", "iter_blocks"]

#: Samples read at a time by default (about 52 s at 10 kHz).
DEFAULT_BLOCK_SAMPLES = 1 << 19
MapArg = ChannelMap | str | os.PathLike[str] | None


def iter_blocks(
    path: str | os.PathLike[str],
    block_samples: int = DEFAULT_BLOCK_SAMPLES,
    channels: MapArg = None,
    *,
    columns: Iterable[str] | None = None,
    sizes: list[int] | None = None,
) -> Generator[Recording, None, None]:
    """The recording in ``path`` as consecutive blocks of at most ``block_samples``.

    Parameters
    ----------
    path : str or path-like
        Any supported recording file.
    block_samples : int
        Largest number of samples per block (a format may give smaller ones,
        e.g. at a Parquet row group's end).
    channels : ChannelMap or str or path-like, optional
        A channel map or its TOML file (see :func:`smarttire.io.read`).
    columns : iterable of str, optional
        Only these channels (the required ones are always read; a name the
        file lacks is skipped), as ``smarttire.io.read(path, columns=...)``:
        the others are not read from the file.
    sizes : list, optional
        When given, the number of samples in the file is appended to it once
        the file is open, if the format knows it without reading the data
        (Parquet, MDF 4): for a progress bar.

    Yields
    ------
    Recording
        Contiguous, non-overlapping blocks, each with the sample rate,
        metadata and processing history of the whole recording.

    Raises
    ------
    DataError
        As :func:`smarttire.io.read` (naming the file), also when time goes
        back from one block to the next or a block is truncated.
    """
    if int(block_samples) < 1:
        raise ValueError(f"block_samples must be at least 1, not {block_samples}")
    path = Path(path)
    channel_map = as_channel_map(channels)
    source = open_source(path)
    with source, named_errors(path):
        assembler = Assembler(source, channel_map, columns)
        if sizes is not None and source.n_samples is not None:
            sizes.append(int(source.n_samples))
        for block in source.blocks(int(block_samples)):
            if block and next(iter(block.values())).size:
                yield checked(assembler.recording(block))
