"""Raw channel sources: a file's channels as the file names them, read in blocks.

A format module that reads foreign files (MDF4, TDMS, MATLAB) opens the file as
a :class:`Source`: the names and declared units of its channels, the
smarttire metadata if the file carries it, the file's own properties, and an
iterator over blocks of samples. An :class:`Assembler` turns each block into a
:class:`~smarttire.recording.Recording` of the contract, through a
:class:`~smarttire.io.channel_map.ChannelMap` when one is given: renaming,
unit conversion (pint), sign flips, constants. Reading a whole file and reading
it block by block (:mod:`smarttire.io.chunked`) run the same code, so they give
the same numbers.

Every format is read through its source, a whole file as one block
(:func:`read_source`); a format without one is read whole and cut
(:class:`RecordingSource`, the fallback of :func:`open_source`).
"""

from __future__ import annotations

import contextlib
import copy
import difflib
import json
import os
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from smarttire.errors import DataError
from smarttire.io._files import INFERRED_RATE_DIGITS, infer_sample_rate
from smarttire.io.channel_map import ChannelMap, unit_conversion
from smarttire.io.formats import readable_format
from smarttire.recording import (
    ACCELERATION_CHANNELS,
    CHANNEL_UNITS,
    REQUIRED_CHANNELS,
    Recording,
    check_metadata_header,
    name_list,
    quoted_value,
    validated_sample_rate,
)

__all__ = ["Assembler", "Source", "open_source", "read_source", "resample", "round_rate"]

#: The name under which a source yields its implicit time base (MDF master,
#: TDMS waveform time).
TIME = "time"
#: Units that mean "no unit given".
_NO_UNIT = {"", "-", "none", "None"}


def round_rate(rate: float) -> float:
    """A sample rate [Hz] rounded to the digits an inferred rate keeps.

    >>> round_rate(1 / 1e-4)
    10000.0
    """
    return float(f"{rate:.{INFERRED_RATE_DIGITS}g}")


def jsonable(value: Any) -> Any:
    """``value`` made storable as JSON (numpy scalars, dates and bytes as text)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist()) if value.size <= 64 else f"<array {value.shape}>"
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool | int | str) or value is None:
        return value
    if isinstance(value, float):
        return value if np.isfinite(value) else str(value)
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return str(value)


class Source:
    """A file's channels, by the file's names, read in blocks.

    Subclasses set the attributes in ``__init__`` and implement
    :meth:`_select` and :meth:`blocks`.

    Attributes
    ----------
    path : pathlib.Path
    format : str
        Short name of the format (``"mdf"``, ``"tdms"``, ...), the metadata key
        of the file's own properties.
    columns : list of str
        What is read when no channel map says otherwise.
    available : list of str
        Every channel name the file offers (for messages).
    units : dict of str to str
        Declared unit of each channel that has one.
    declares_units : bool
        True for formats whose channels carry units (then a channel without
        one is noted in the history).
    implicit_time : set of str
        Names of an implicit time base (MDF master, TDMS waveform), which
        :meth:`blocks` yields as ``"time"``; empty when time is a column.
    metadata : dict or None
        The smarttire metadata object the file carries, if any.
    properties : dict
        The file's own metadata (JSON-ready), kept under ``metadata[format]``.
    sample_rate : float or None
        A nominal rate the file states [Hz] (e.g. 1 / wf_increment).
    history : list of str
        What reading did (resampling, ...), for the processing history.
    late_history : list of str
        What reading did that the history lists last, after an inferred
        sample rate (a CSV's partial last row, left out).
    n_samples : int or None
        Samples in the file, when known without reading it.
    constants : dict of str to float
        Constants of the contract the file states (a MATLAB scalar
        ``pressure``), used when the file carries no smarttire metadata.
    """

    format = "raw"

    def __init__(self, path: Path) -> None:
        self.path = path
        self.columns: list[str] = []
        self.available: list[str] = []
        self.units: dict[str, str] = {}
        self.declares_units = False
        self.implicit_time: set[str] = set()
        self.metadata: dict[str, Any] | None = None
        self.properties: dict[str, Any] = {}
        self.sample_rate: float | None = None
        self.history: list[str] = []
        self.late_history: list[str] = []
        self.n_samples: int | None = None
        self.constants: dict[str, float] = {}
        self.no_rate_reason = "the file gives no sample rate"
        self.selected: list[str] = []

    def __enter__(self) -> Source:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Release the file."""

    def has(self, name: str) -> bool:
        """Whether the file has a channel ``name`` (perhaps more than one)."""
        return name in self.available

    def missing(self, name: str, what: str) -> DataError:
        """The error for a channel ``name`` that the file lacks."""
        names = [n for n in self.available if n not in self.implicit_time] or ["none"]
        close = difflib.get_close_matches(name, self.available, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        return DataError(
            f"{what} {quoted_value(name)} is not in the file{hint}; the file has: "
            f"{name_list(names)}"
        )

    def select(self, names: Sequence[str], primary: Sequence[str],
               groups: dict[str, int | str | None] | None = None) -> None:
        """Choose the channels :meth:`blocks` yields (implicit time comes on its own).

        Parameters
        ----------
        names : sequence of str
            The file's channel names to read.
        primary : sequence of str
            Those whose time base is the recording's (the accelerations); other
            channels with another time base are resampled onto it.
        groups : dict, optional
            Name → group, where the map gives one.
        """
        self.selected = [n for n in dict.fromkeys(names) if n not in self.implicit_time]
        self._select(self.selected, [p for p in primary if p not in self.implicit_time],
                     groups or {})

    def _select(self, names: list[str], primary: list[str],
                groups: dict[str, int | str | None]) -> None:
        for name in names:
            if name not in self.available:
                raise self.missing(name, "channel")

    def blocks(self, block_samples: int | None) -> Iterator[dict[str, np.ndarray]]:
        """The selected channels in consecutive blocks of at most ``block_samples``
        samples (all of them in one block when None)."""
        raise NotImplementedError  # pragma: no cover


def resample(time: np.ndarray, source_time: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` at ``time`` by linear interpolation; held for one step beyond the ends
    (NaN further out): a channel on another time base, onto the recording's (MDF, TDMS)."""
    out = np.interp(time, source_time, values)
    if source_time.size > 1:
        before = source_time[0] - (source_time[1] - source_time[0])
        after = source_time[-1] + (source_time[-1] - source_time[-2])
        out[(time < before) | (time > after)] = np.nan
    return out


# -- channel maps → recordings ----------------------------------------------------


@dataclass
class _Step:
    target: str
    key: str
    scale: float
    offset: float
    a: float
    b: float

    def apply(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if self.scale != 1.0 or self.offset != 0.0:
            x = x * self.scale + self.offset
        if self.a != 1.0 or self.b != 0.0:
            x = self.a * x + self.b
        return x


def _describe(spec_unit: str | None, target_unit: str | None, scale: float, offset: float) -> str:
    parts = []
    if spec_unit and target_unit and spec_unit != target_unit:
        parts.append(f"{spec_unit} → {target_unit}")
    if scale != 1.0:
        parts.append(f"×{scale:g}")
    if offset != 0.0:
        parts.append(f"{offset:+g}")
    return f" [{', '.join(parts)}]" if parts else ""


class Assembler:
    """Turns a source's blocks into recordings of the contract.

    Parameters
    ----------
    source : Source
    channel_map : ChannelMap, optional
        Without one, the file's channels are taken by their names; a channel
        of the contract whose declared unit differs from the contract's is
        converted with pint (or rejected when pint cannot).
    columns : iterable of str, optional
        Only these channels of the recording (by the contract's names; the
        required ones are always kept): the others are not read from the
        file at all. A name the file does not hold is skipped.

    Raises
    ------
    DataError
        If a mapped channel is not in the file (the message lists what is), a
        unit is unknown or of the wrong kind, or the metadata is invalid.
    """

    def __init__(self, source: Source, channel_map: ChannelMap | None = None,
                 columns: Iterable[str] | None = None) -> None:
        self.source = source
        self.channel_map = channel_map
        self.steps: list[_Step] = []
        notes: list[str] = []
        undeclared: list[str] = []
        mapped = channel_map.channels if channel_map else {}
        used: set[str] = set()
        for target, spec in mapped.items():
            key = TIME if spec.source in source.implicit_time else spec.source
            if key != TIME and not source.has(spec.source):
                raise source.missing(spec.source, f"channel map {channel_map.name}: channel"
                                     if channel_map else "channel")
            unit = spec.unit or self._declared(spec.source)
            contract = CHANNEL_UNITS.get(target)
            a, b = 1.0, 0.0
            if contract is not None:
                if unit is None:
                    undeclared.append(target)
                else:
                    a, b = unit_conversion(unit, contract, f"channel {target!r} ({spec.source})")
            self.steps.append(_Step(target, key, spec.scale, spec.offset, a, b))
            used.add(spec.source)
            notes.append(f"{target} ← {spec.source}"
                         f"{_describe(unit, contract, spec.scale, spec.offset)}")
        keep = channel_map is None or channel_map.keep_unmapped
        self.extra_units: dict[str, str] = {}
        if keep:
            for name in source.columns:
                if name in used or name in mapped:
                    continue
                unit = self._declared(name)
                contract = CHANNEL_UNITS.get(name)
                a, b = 1.0, 0.0
                if contract is not None and unit is not None and unit != contract:
                    a, b = unit_conversion(unit, contract, f"channel {name!r}")
                    notes.append(f"{name} converted from {unit!r} to {contract!r} (the file's "
                                 "unit)")
                elif contract is None and unit is not None:
                    self.extra_units[name] = unit
                elif contract is not None and unit is None:
                    undeclared.append(name)
                key = TIME if name in source.implicit_time else name
                self.steps.append(_Step(name, key, 1.0, 0.0, a, b))
        if columns is not None:
            wanted = {*REQUIRED_CHANNELS, *columns}
            self.steps = [s for s in self.steps if s.target in wanted]
        targets = [s.target for s in self.steps]
        if TIME not in targets and source.implicit_time:
            self.steps.append(_Step(TIME, TIME, 1.0, 0.0, *self._time_conversion()))
        primary = [s.key for s in self.steps if s.target in ACCELERATION_CHANNELS]
        groups: dict[str, int | str | None] = {
            spec.source: spec.group for spec in mapped.values() if spec.group is not None
        }
        source.select([s.key for s in self.steps], primary, groups)
        self.history: list[str] = []
        self.metadata: dict[str, Any] = {}
        self._rate: float | None = None
        meta = copy.deepcopy(source.metadata) if source.metadata is not None else None
        if meta is not None:
            check_metadata_header(meta)
            processing = meta.pop("processing", [])
            if not isinstance(processing, list):
                raise DataError("metadata 'processing' must be a list of strings")
            self.history.extend(map(str, processing))
            self._rate = validated_sample_rate(meta.pop("sample_rate"))
            meta.pop("format")
            meta.pop("version")
            self.metadata = meta
        else:
            self.metadata.update(source.constants)
            if source.properties:
                self.metadata[source.format] = jsonable(source.properties)
        if self.extra_units:
            self.metadata.setdefault("units", {}).update(self.extra_units)
        self.history.extend(source.history)
        if channel_map is not None:
            self.history.append(f"channel map {channel_map.name}: {'; '.join(notes)}")
            extra = channel_map.metadata()
            for key in ("tire", "sensor"):
                if key in extra:
                    merged = dict(self.metadata.get(key) or {})
                    merged.update(extra.pop(key))
                    self.metadata[key] = merged
            self.metadata.update(extra)
            if channel_map.sample_rate is not None:
                self._rate = channel_map.sample_rate
        elif notes:
            self.history.append("; ".join(notes))
        if undeclared and source.declares_units:
            self.history.append(
                f"no unit in the file for {', '.join(undeclared)}: taken as the contract's"
            )
        if self._rate is None and source.sample_rate is not None:
            self._rate = round_rate(source.sample_rate)
        self.history.extend(source.late_history)
        self._n_late = len(source.late_history)
        self._last_time: float | None = None

    def _declared(self, name: str) -> str | None:
        unit = self.source.units.get(name)
        return None if unit is None or unit.strip() in _NO_UNIT else unit.strip()

    def _time_conversion(self) -> tuple[float, float]:
        name = next(iter(self.source.implicit_time))
        unit = self._declared(name)
        return unit_conversion(unit, "s", "the time base") if unit else (1.0, 0.0)

    def recording(self, block: dict[str, np.ndarray]) -> Recording:
        """The recording of one block (the first block fixes an inferred sample rate).

        Raises
        ------
        DataError
            If time goes back from the previous block to this one, or the
            block is not a valid recording.
        """
        channels = {step.target: step.apply(block[step.key]) for step in self.steps}
        history = self.history
        if self._rate is None:
            provisional = Recording(channels, 1.0)
            self._rate, note = infer_sample_rate(provisional.time, self.source.no_rate_reason)
            cut = len(self.history) - self._n_late
            self.history = history = [*self.history[:cut], note, *self.history[cut:]]
        time = channels.get(TIME)
        if time is not None and len(time) and self._last_time is not None:
            if not time[0] > self._last_time:
                raise DataError(
                    f"'time' must be strictly increasing; it goes back between blocks "
                    f"({self._last_time!r} -> {time[0]!r})"
                )
        rec = Recording(channels, self._rate, self.metadata, history)
        self._last_time = float(rec.time[-1])
        return rec


def read_source(source: Source, channel_map: ChannelMap | None = None) -> Recording:
    """The whole of ``source`` as one recording."""
    assembler = Assembler(source, channel_map)
    blocks = list(source.blocks(None))
    if not blocks:
        raise DataError("the file holds no samples")
    if len(blocks) == 1:
        return assembler.recording(blocks[0])
    keys = blocks[0].keys()
    return assembler.recording({k: np.concatenate([b[k] for b in blocks]) for k in keys})


# -- formats without a block reader ----------------------------------------------------


class RecordingSource(Source):
    """A recording already read by its format module (formats without a source)."""

    format = "recording"

    def __init__(self, path: Path, recording: Recording) -> None:
        super().__init__(path)
        self._recording = recording
        self.available = self.columns = recording.channel_names
        self.units = {n: recording.unit(n) for n in recording.channel_names}
        meta = recording.metadata_json()
        self.metadata = json.loads(json.dumps(meta))
        self.n_samples = recording.n_samples

    def blocks(self, block_samples: int | None) -> Iterator[dict[str, np.ndarray]]:
        n = self._recording.n_samples
        step = n if block_samples is None else block_samples
        for start in range(0, n, max(step, 1)):
            yield {k: self._recording[k][start : start + step] for k in self.selected}


def open_source(path: str | os.PathLike[str]) -> Source:
    """Open ``path`` as a :class:`Source` (format by extension).

    The format's block reader (its module's ``open_source``) when it has one;
    otherwise the file is read whole by its format's ``read`` and cut into
    blocks (:class:`RecordingSource`): the same recording, without the memory
    saving.

    Raises
    ------
    DataError
        If the extension is unknown or the file cannot be read; names the file.
    FileNotFoundError
        If it does not exist.
    """
    path = Path(path)
    fmt = readable_format(path)
    try:
        opener = fmt.block_reader()
        if opener is not None:
            source: Source = opener(path)
            return source
        return RecordingSource(path, fmt.read(path))
    except DataError as exc:
        raise exc.with_source(str(path)) from None


@contextlib.contextmanager
def named_errors(path: Path) -> Iterator[None]:
    """Put ``path`` in front of any DataError raised inside the block."""
    try:
        yield
    except DataError as exc:
        named = exc.with_source(str(path))
        if named is exc:
            raise
        raise named from None
