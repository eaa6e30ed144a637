"""ASAM MDF recording files (``.mf4``, ``.mdf``) through asammdf (extra ``mdf``).

Reading takes the contract's channels (or, through a channel map, the logger's
own) from whichever data groups hold them. The acceleration channels' group
gives the time base (its master channel); a channel recorded in another group,
on its own time base (a 10 Hz pressure, a CAN wheel speed), is resampled onto
it by linear interpolation, holding its first and last value for at most one
of its own steps beyond its ends (NaN further out), and the processing history
says so. A channel name that occurs in several groups is an error that lists
them; a channel map picks one with ``group = N``.

Units come from the file: a contract channel whose MDF unit differs from the
contract's (``g`` for an acceleration, ``bar`` for pressure) is converted with
pint; a unit pint does not know, or of the wrong kind, is rejected. The
smarttire metadata object (the recording file contract) lives in the header comment
as JSON; a file without it keeps its header fields (author, project, ...)
under ``metadata["mdf"]``.

Writing puts every channel of a recording in one data group, with its unit,
and the metadata JSON in the header comment, so that a round trip gives the
same recording. Long files are read in blocks of records
(:mod:`smarttire.io.chunked`). ``read(path, columns=[...])`` reads only some
channels: asammdf then decodes only theirs.

Samples come from asammdf as numpy arrays (``samples_only=True``), with no
DataFrame in between; asammdf itself imports pandas when first used.
"""

from __future__ import annotations

import contextlib
import json
import logging
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from smarttire.errors import DataError
from smarttire.io._files import atomic_paths, check_not_empty
from smarttire.io.sources import Source, read_source, resample
from smarttire.recording import (
    ACCELERATION_CHANNELS,
    CHANNEL_UNITS,
    FORMAT_NAME,
    REQUIRED_CHANNELS,
    Recording,
)

__all__ = ["MdfSource", "open_source", "read", "write"]

#: What an MDF file starts with (finalised, and a logger's unfinalised file).
_MAGIC = (b"MDF     ", b"UnFinMF ")
#: Version written.
MDF_VERSION = "4.10"


def _asammdf() -> Any:
    try:
        import asammdf
    except ImportError:
        raise DataError(
            "reading and writing MDF files needs asammdf; install it with: "
            "pip install smarttire[mdf]"
        ) from None
    return asammdf


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Silence asammdf's own error log while we turn its errors into ours."""
    logger = logging.getLogger("asammdf")
    level = logger.level
    logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        logger.setLevel(level)


def _disarm(exc: BaseException) -> None:
    """Mark the half-built asammdf object of a failed open as closed.

    Its destructor would otherwise fail on the attributes it never got and
    print "Exception ignored in ..." on stderr, long after our one-line error.
    """
    tb = exc.__traceback__
    while tb is not None:
        obj: Any = tb.tb_frame.f_locals.get("self")
        if obj is not None and type(obj).__name__ in ("MDF3", "MDF4") \
                and not getattr(obj, "_closed", True):
            with contextlib.suppress(Exception):
                obj._tempfile.close()
            obj._closed = True
        tb = tb.tb_next


def open_mdf(path: Path) -> Any:
    """``asammdf.MDF(path)`` with its log silenced and a failed open disarmed.

    Raises
    ------
    DataError
        If asammdf cannot read the file (naming it, asammdf's reason in brackets).
    """
    asammdf = _asammdf()
    try:
        with _quiet():
            return asammdf.MDF(str(path))
    except Exception as exc:  # asammdf raises many kinds on a corrupt file
        _disarm(exc)
        raise DataError(f"not a readable MDF file (truncated or corrupt?): "
                        f"{' '.join(str(exc).split())[:200]}", str(path)) from None


def _header_text(mdf: Any) -> str:
    header = mdf.header
    text = getattr(header, "description", None)
    if text is None:
        text = getattr(header, "comment", "") or ""
    return str(text).strip()


class MdfSource(Source):
    """An MDF file's channels, by data group, read in blocks of records."""

    format = "mdf"

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        asammdf = _asammdf()
        check_not_empty(path)
        with open(path, "rb") as fh:
            magic = fh.read(8)
        if magic not in _MAGIC:
            raise DataError(f"not an MDF file (it starts with {magic[:8]!r}, not b'MDF     ')")
        # A file object, not the path: asammdf then reads with seeks instead of
        # memory-mapping the file (whose pages would count as the process's
        # memory), and a failed open does not trip its own destructor.
        self._fh = open(path, "rb")
        try:
            with _quiet():
                self._mdf = asammdf.MDF(self._fh)
        except Exception as exc:  # asammdf raises many kinds on a corrupt file
            _disarm(exc)
            self._fh.close()
            raise DataError(
                f"not a readable MDF file (truncated or corrupt?): {exc}"
            ) from None
        self.declares_units = True
        groups = self._mdf.groups
        self._where: dict[str, list[tuple[int, int]]] = {}
        self._group_names: list[str] = []
        masters = self._mdf.masters_db
        for g, group in enumerate(groups):
            acq = getattr(group.channel_group, "acq_name", "") or ""
            comment = getattr(group.channel_group, "comment", "") or ""
            self._group_names.append(str(acq or comment).strip())
            for i, channel in enumerate(group.channels):
                if masters.get(g) == i:
                    self.implicit_time.add(channel.name)
                    continue
                self._where.setdefault(channel.name, []).append((g, i))
        if not self._where:
            raise DataError("the MDF file holds no channels")
        self.implicit_time.add("time")
        self.available = list(self._where)
        for name, places in self._where.items():
            g, i = places[0]
            unit = groups[g].channels[i].unit
            if unit:
                self.units[name] = str(unit)
        # Master units (usually s): the first master's unit stands for all.
        for g in masters:
            unit = groups[g].channels[masters[g]].unit
            if unit:
                for name in self.implicit_time:
                    self.units.setdefault(name, str(unit))
                break
        text = _header_text(self._mdf)
        meta = None
        if text.startswith("{"):
            with contextlib.suppress(json.JSONDecodeError):
                meta = json.loads(text)
        if isinstance(meta, dict) and meta.get("format") == FORMAT_NAME:
            self.metadata = meta
        else:
            header = self._mdf.header
            for key in ("author", "department", "project", "subject"):
                value = getattr(header, key, "")
                if value:
                    self.properties[key] = str(value)
            if text:
                self.properties["comment"] = text
            start = getattr(header, "start_time", None)
            if start is not None:
                self.properties["start_time"] = str(start)
        # Without a map: the contract's channels wherever they are, and every
        # other channel of the accelerations' group.
        home = self._where.get("acc_radial", [(0, 0)])[0][0]
        self.columns = [
            name for name, places in self._where.items()
            if name in CHANNEL_UNITS or any(g == home for g, _ in places)
        ]

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._mdf.close()
        self._fh.close()

    def _describe_group(self, g: int) -> str:
        name = self._group_names[g]
        n = self._mdf.groups[g].channel_group.cycles_nr
        return f"{g} ({name!r}, {n} samples)" if name else f"{g} ({n} samples)"

    def _locate(self, name: str, group: int | str | None) -> tuple[int, int]:
        places = self._where.get(name)
        if not places:
            raise self.missing(name, "channel")
        if group is not None:
            chosen = [
                (g, i) for g, i in places
                if g == group or (isinstance(group, str) and self._group_names[g] == group)
            ]
            if not chosen:
                raise DataError(
                    f"channel {name!r} is not in group {group!r}; it is in group"
                    f"{'s' if len(places) > 1 else ''} "
                    f"{', '.join(self._describe_group(g) for g, _ in places)}"
                )
            places = chosen
        if len(places) > 1:
            raise DataError(
                f"channel {name!r} occurs in {len(places)} groups: "
                f"{', '.join(self._describe_group(g) for g, _ in places)}; "
                "say which in a channel map (group = N)"
            )
        return places[0]

    def _select(self, names: list[str], primary: list[str],
                groups: dict[str, int | str | None]) -> None:
        self._place = {name: self._locate(name, groups.get(name)) for name in names}
        lead = primary[0] if primary else (names[0] if names else None)
        if lead is None:
            raise DataError("no channel to read")
        self._group = self._place[lead][0]
        self._n = int(self._mdf.groups[self._group].channel_group.cycles_nr)
        self.n_samples = self._n
        self._other: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for name in names:
            g, i = self._place[name]
            if g == self._group:
                continue
            with _quiet():
                signal = self._read(g, i, 0, None, name)
                time = np.asarray(self._mdf.get_master(g), dtype=np.float64)
            if time.size != signal.size or time.size == 0:
                raise DataError(f"channel {name!r}: group {g} holds no complete samples")
            self._other[name] = (time, signal)
            rate = (time.size - 1) / (time[-1] - time[0]) if time.size > 1 else float("nan")
            self.history.append(
                f"resampled {name} from its own time base (group {g}, {time.size} samples, "
                f"about {rate:.6g} Hz) onto the acceleration channels' (group {self._group}) "
                "by linear interpolation"
            )

    def _read(self, g: int, i: int, offset: int, count: int | None, name: str) -> np.ndarray:
        try:
            samples, _ = self._mdf.get(group=g, index=i, record_offset=offset,
                                       record_count=count, samples_only=True)
        except Exception as exc:  # a corrupt data block surfaces as anything
            raise DataError(
                f"cannot read channel {name!r} (truncated or corrupt file?): {exc}"
            ) from None
        samples = np.asarray(samples)
        if samples.dtype.kind not in "fiub":
            raise DataError(f"channel {name!r} is not numeric (it holds {samples.dtype})")
        # A copy only when needed: a float64 channel asammdf has already made
        # contiguous is kept as it is.
        return np.ascontiguousarray(samples, dtype=np.float64)

    def _read_group(self, names: list[str], offset: int, count: int) -> dict[str, np.ndarray]:
        """The channels ``names`` of the time base's group, from one pass over its records.

        ``MDF.get`` loads the group's whole records for each channel, so a
        recording of ten channels was read ten times; ``MDF.select`` loads
        them once for all (twice as fast on a 5-minute 10 kHz file).
        """
        if not names:
            return {}
        wanted = [(None, self._group, self._place[name][1]) for name in names]
        try:
            signals = self._mdf.select(wanted, record_offset=offset, record_count=count,
                                       copy_master=False)
        except Exception as exc:  # a corrupt data block surfaces as anything
            raise DataError(
                f"cannot read channels {', '.join(map(repr, names))} (truncated or corrupt "
                f"file?): {exc}"
            ) from None
        out = {}
        for name, signal in zip(names, signals, strict=True):
            samples = np.asarray(signal.samples)
            if samples.dtype.kind not in "fiub":
                raise DataError(f"channel {name!r} is not numeric (it holds {samples.dtype})")
            out[name] = np.ascontiguousarray(samples, dtype=np.float64)
        return out

    def blocks(self, block_samples: int | None) -> Iterator[dict[str, np.ndarray]]:
        step = self._n if block_samples is None else int(block_samples)
        for offset in range(0, self._n, max(step, 1)):
            count = min(step, self._n - offset)
            with _quiet():
                try:
                    time = np.asarray(
                        self._mdf.get_master(self._group, record_offset=offset,
                                             record_count=count), dtype=np.float64)
                except Exception as exc:
                    raise DataError(
                        f"cannot read the time base (truncated or corrupt file?): {exc}"
                    ) from None
                block = {"time": time}
                here = [n for n in self.selected if self._place[n][0] == self._group]
                block.update(self._read_group(here, offset, count))
                for name in self.selected:
                    if name not in block:
                        block[name] = resample(time, *self._other[name])
            for name, values in block.items():
                if values.size != count:
                    raise DataError(
                        f"the file is truncated: group {self._group} declares {self._n} "
                        f"samples, but {name!r} has only {offset + values.size}"
                    )
            yield block


def open_source(path: Path) -> MdfSource:
    """Open the MDF file ``path`` as a :class:`~smarttire.io.sources.Source`."""
    return MdfSource(path)


def read(path: Path, columns: Iterable[str] | None = None) -> Recording:
    """Read the MDF recording file ``path`` (see the module docstring).

    Parameters
    ----------
    path : pathlib.Path
        The file (which exists).
    columns : iterable of str, optional
        Channels to read (default: the contract's, wherever they are, and
        every other channel of the accelerations' group). The required
        channels are always read; a name the file does not hold is skipped.

    Returns
    -------
    Recording
    """
    with open_source(path) as source:
        if columns is not None:
            asked = {*REQUIRED_CHANNELS, *columns}
            source.columns = [name for name in source.columns if name in asked]
        return read_source(source)


def write(recording: Recording, path: Path) -> None:
    """Write ``recording`` to ``path`` as MDF 4.10 (atomically).

    One data group with the ``time`` master [s] and every other channel with
    its unit; the metadata JSON in the header comment.
    """
    asammdf = _asammdf()
    time = recording.time
    signals = []
    order = [n for n in ACCELERATION_CHANNELS if n in recording]
    order += [n for n in recording.channel_names if n not in order and n != "time"]
    for name in order:
        unit = recording.unit(name)
        signals.append(asammdf.Signal(recording[name], time, name=name,
                                      unit="" if unit == "-" else unit))
    mdf = asammdf.MDF(version=MDF_VERSION)
    try:
        with _quiet():
            mdf.append(signals, acq_name="smarttire", comment="smarttire recording",
                       common_timebase=True)
        mdf.header.comment = json.dumps(recording.metadata_json(), allow_nan=False)
        with atomic_paths(path) as (tmp,), open(tmp, "wb") as out, _quiet():
            mdf.save(out, overwrite=True)
    finally:
        mdf.close()
