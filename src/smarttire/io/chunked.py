"""Recordings longer than memory: read in blocks, estimated revolution by revolution.

:func:`iter_blocks` reads any supported file (Parquet row groups, MDF4 record
blocks, TDMS slices, MATLAB v7.3 slices, CSV row chunks) as consecutive
:class:`~smarttire.recording.Recording` blocks that share the sample rate and
metadata. :func:`estimate_chunked` gives the per-revolution table of
:func:`smarttire.pipeline.estimate` with memory that does not grow with the
file's length.

How the blocks are stitched
---------------------------
Features of a revolution depend only on samples near it: its patch and its
neighbours' (segmentation, Singh & Taheri section 4), the contact edges around
it, the radial level (medians over 0.1 s blocks,
:data:`smarttire.revolutions.LEVEL_BLOCK`, aligned on the recording's first
sample) and the period check over the revolutions before it. So each new block
is appended to the tail carried from the previous one, the pipeline's own
segmentation and feature extraction run on the joined buffer (level blocks
aligned on the file's first sample), and only the revolutions that have
:data:`CONTEXT_REVOLUTIONS` complete revolutions after them inside the part of
the buffer whose level is final are kept; the rest are found again, with
their full context, in the next buffer. The carried tail starts a period
check's history (plus three level blocks) before the first revolution not yet
kept. Revolutions are numbered over the whole file. The load trackers (RLS,
equation 2) and the other model steps then run over the concatenated feature
table, one row per revolution, in order.

The two paths agree to floating-point rounding (the tests hold them to 1e-9
relative). What could make them differ is anything the pipeline computes over
a whole recording rather than locally (a sample rate that has to be inferred
is taken from the first block), and a stretch without any contact patch longer
than a minute (standing still), which is not carried whole.
"""

from __future__ import annotations

import inspect
import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from smarttire.errors import MissingInputError
from smarttire.io.channel_map import ChannelMap, as_channel_map
from smarttire.io.sources import Assembler, named_errors, open_source
from smarttire.recording import Recording

if TYPE_CHECKING:
    from smarttire.features import FeatureSettings
    from smarttire.models.calibrated import CalibratedModel
    from smarttire.pipeline import EstimateResult

__all__ = [
    "CONTEXT_REVOLUTIONS",
    "DEFAULT_BLOCK_SAMPLES",
    "estimate_chunked",
    "estimate_from_features",
    "iter_blocks",
    "iter_features",
]

#: Samples read at a time by default (about 52 s at 10 kHz).
DEFAULT_BLOCK_SAMPLES = 1 << 19
#: Complete revolutions a kept revolution needs after it in the buffer: 1 for
#: its own boundary, the rest to spare (and for a centred period check).
CONTEXT_REVOLUTIONS = 7
#: Longest stretch [s] carried while waiting for enough contact patches.
MAX_CONTEXT = 60.0

MapArg = ChannelMap | str | os.PathLike[str] | None


def iter_blocks(
    path: str | os.PathLike[str],
    block_samples: int = DEFAULT_BLOCK_SAMPLES,
    channels: MapArg = None,
) -> Iterator[Recording]:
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
        assembler = Assembler(source, channel_map)
        for block in source.blocks(int(block_samples)):
            if block and next(iter(block.values())).size:
                yield assembler.recording(block)


def _concat(a: dict[str, np.ndarray] | None, b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    if a is None:
        return b
    return {k: np.concatenate([a[k], b[k]]) for k in b}


def iter_features(
    path: str | os.PathLike[str],
    settings: FeatureSettings | None = None,
    rolling_circumference: float | None = None,
    block_samples: int = DEFAULT_BLOCK_SAMPLES,
    channels: MapArg = None,
) -> Iterator[tuple[pd.DataFrame, Recording]]:
    """Per-revolution features of a long recording, block by block.

    The features are those of :func:`smarttire.features.extract_features` on
    the whole recording (see the module docstring for how blocks are joined).

    Yields
    ------
    features : pandas.DataFrame
        The next revolutions, ``revolution`` numbered over the whole file.
    block : Recording
        The last block read (its metadata, sample rate and channels).
    """
    from smarttire import features as features_module
    from smarttire.features import FeatureSettings, compute_features
    from smarttire.revolutions import (
        GAP_FACTOR,
        LEVEL_BLOCK,
        contiguous_segments,
        segment_revolutions,
    )

    settings = settings or FeatureSettings()
    # Context carried before the first revolution not yet kept: the period
    # check's history (causal, PERIOD_HISTORY revolutions) and the revolution's
    # own start, or the older centred check of four either side.
    before = int(getattr(features_module, "PERIOD_HISTORY", 4)) + 3
    aligned = "t_ref" in inspect.signature(segment_revolutions).parameters
    t_ref: float | None = None
    carry: dict[str, np.ndarray] | None = None
    last_centre = -np.inf
    n_done = 0
    blocks = iter_blocks(path, block_samples, channels)
    block = next(blocks, None)
    while block is not None:
        following = next(blocks, None)
        final = following is None
        buffer = _concat(carry, block.channels)
        rec = Recording(buffer, block.sample_rate, block.metadata, block.history)
        if t_ref is None:
            t_ref = float(rec.time[0])
        # What extract_features does, with the level blocks aligned on the
        # recording's first sample rather than the buffer's.
        extra = {"t_ref": t_ref} if aligned else {}
        revs = segment_revolutions(rec.time, rec.acc_radial, rec.acc_tangential,
                                   rec.sample_rate, **extra)
        feats = compute_features(rec, revs, settings, rolling_circumference)
        centres = feats["time"].to_numpy(dtype=np.float64)
        spacing = float(np.median(np.diff(centres))) if centres.size > 1 else 0.0
        new = centres > last_centre + 0.5 * spacing
        time = rec.time
        level = max(3, round(LEVEL_BLOCK * rec.sample_rate))
        segments = contiguous_segments(time, rec.sample_rate, GAP_FACTOR)
        if final:
            keep = new
        else:
            seg_lo = segments[-1][0]
            n_whole = (time.size - seg_lo) // level
            exact_end = (
                time[seg_lo + (n_whole - 1) * level + level // 2] if n_whole >= 2
                else time[seg_lo]
            )
            ahead = np.full(centres.size, np.inf)
            k = CONTEXT_REVOLUTIONS
            if centres.size > k:
                ahead[: centres.size - k] = centres[k:]
            keep = new & (ahead < exact_end)
        out = feats[keep].copy()
        if len(out):
            out["revolution"] = np.arange(n_done, n_done + len(out))
            n_done += len(out)
            last_centre = float(centres[keep][-1])
            yield out.reset_index(drop=True), block
        elif final:
            yield out.reset_index(drop=True), block
        if final:
            return
        # The tail to carry: from CONTEXT_REVOLUTIONS revolutions before the first
        # one not kept, back to a level-block boundary of its stretch.
        pending = np.flatnonzero(centres > last_centre + 0.5 * spacing)
        first = int(pending[0]) if pending.size else centres.size
        if first - before - 1 >= 0:
            cut = int(np.searchsorted(time, centres[first - before - 1])) - 3 * level
        elif time.size > max(4 * int(block_samples), int(MAX_CONTEXT * rec.sample_rate)):
            # No patches to keep context for (standing still): stay bounded.
            cut = time.size - max(int(block_samples), 2 * level)
        else:
            cut = 0
        cut = max(cut, 0)
        seg_lo = max(lo for lo, _ in segments if lo <= cut)
        cut = seg_lo + ((cut - seg_lo) // level) * level
        carry = {k: v[cut:].copy() for k, v in buffer.items()}
        block = following


def estimate_from_features(
    features: pd.DataFrame, model: CalibratedModel, like: Recording
) -> EstimateResult:
    """The per-revolution table from a feature table: the steps of
    :func:`smarttire.pipeline.estimate` after its feature extraction.

    Parameters
    ----------
    features : pandas.DataFrame
        From :func:`smarttire.features.extract_features` (or
        :func:`iter_features`, concatenated), all revolutions in order.
    model : CalibratedModel
    like : Recording
        A block of the recording the features came from (its channels say
        whether there is ``acc_lateral``; its metadata gives the constants).

    Returns
    -------
    EstimateResult

    Notes
    -----
    Uses ``smarttire.pipeline.estimate_from_features(features, model, like)``
    when the pipeline provides it. Until then it runs the pipeline's own
    :func:`~smarttire.pipeline.estimate` code (not a copy) on a two-sample
    stand-in of ``like``, with the feature extraction answered by ``features``
    (the function is rebuilt with other globals; the module is not touched).
    """
    import types

    from smarttire import pipeline

    hook = getattr(pipeline, "estimate_from_features", None)
    if hook is not None:
        return hook(features, model, like)
    called = []

    def _features(*args: object, **kwargs: object) -> pd.DataFrame:
        called.append(True)
        return features

    run = pipeline.estimate
    rebuilt = types.FunctionType(
        run.__code__, {**run.__globals__, "extract_features": _features}, run.__name__,
        run.__defaults__, run.__closure__,
    )
    names = ["time", "acc_radial", "acc_tangential", "acc_lateral", "pressure"]
    stub = Recording({n: like[n][:2] for n in names if n in like}, like.sample_rate,
                     like.metadata, like.history)
    result: EstimateResult = rebuilt(stub, model)
    if not called:  # pragma: no cover - guards against a change of the pipeline
        raise RuntimeError(
            "smarttire.pipeline.estimate no longer calls extract_features; the chunked "
            "path needs pipeline.estimate_from_features(features, model, like)"
        )
    return result


def estimate_chunked(
    path: str | os.PathLike[str],
    model: CalibratedModel,
    block_samples: int = DEFAULT_BLOCK_SAMPLES,
    channels: MapArg = None,
) -> pd.DataFrame:
    """The per-revolution table of a recording file, read block by block.

    Gives the table of ``smarttire.pipeline.estimate(smarttire.read(path),
    model).table`` (see the module docstring for the rare differences), with
    peak memory set by ``block_samples``, not by the file's length.

    Parameters
    ----------
    path : str or path-like
        Any supported recording file.
    model : CalibratedModel
    block_samples : int
        Samples read at a time.
    channels : ChannelMap or str or path-like, optional
        A channel map or its TOML file.

    Returns
    -------
    pandas.DataFrame
        The contract's per-revolution table (:data:`smarttire.pipeline.ESTIMATE_COLUMNS`
        and the extra columns).

    Raises
    ------
    MissingInputError
        If the recording has no pressure (column or constant).
    DataError
        If the file cannot be read (naming it).
    """
    return estimate_chunked_result(path, model, block_samples, channels).table


def estimate_chunked_result(
    path: str | os.PathLike[str],
    model: CalibratedModel,
    block_samples: int = DEFAULT_BLOCK_SAMPLES,
    channels: MapArg = None,
) -> EstimateResult:
    """:func:`estimate_chunked` with the warnings and features (an ``EstimateResult``)."""
    tables: list[pd.DataFrame] = []
    like: Recording | None = None
    for feats, block in iter_features(path, model.features, model.rolling_circumference,
                                      block_samples, channels):
        if like is None:
            if not block.has("pressure"):
                raise MissingInputError(
                    "no 'pressure' (neither a column nor a metadata constant): the load "
                    "models need the inflation pressure [kPa]", str(path)
                )
            like = block
        tables.append(feats)
    if like is None:  # pragma: no cover - iter_blocks yields at least one block or raises
        raise MissingInputError("the file holds no samples", str(path))
    features = pd.concat(tables, ignore_index=True)
    return estimate_from_features(features, model, like)
