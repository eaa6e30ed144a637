"""NI TDMS recording files through npTDMS (extra ``tdms``).

A TDMS file holds groups of channels. Time comes from an explicit ``time``
channel [s] when the file has one, else from the acceleration channel's
waveform properties: sample ``i`` is at ``wf_start_offset + i ·
wf_increment`` [s], and ``1 / wf_increment`` is the sample rate. A channel
with neither is an error that says how to name a time channel in a channel
map. A channel of another length (another group, another rate) is placed in
time by its own waveform properties and resampled onto the accelerations' by
linear interpolation, which the processing history records.

Units come from each channel's ``unit_string`` property. The file's, the
groups' and the channels' properties are kept in ``metadata["tdms"]`` (unless
the file carries smarttire metadata, as the ``smarttire`` file property, JSON).
A file whose last segment is shorter than its header declares (a logger that
stopped mid-write) is rejected as truncated rather than read with a guessed end.

Writing puts a recording in one group ``smarttire``: an explicit ``time``
channel and one channel per column with its ``unit_string``, waveform
properties when the recording has no gaps, and the metadata JSON as the
``smarttire`` file property.
"""

from __future__ import annotations

import contextlib
import json
import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from smarttire.errors import DataError
from smarttire.io._files import atomic_paths, check_not_empty
from smarttire.io.sources import Source, read_source, resample
from smarttire.recording import CHANNEL_UNITS, FORMAT_NAME, Recording

__all__ = ["GROUP", "TdmsSource", "open_source", "read", "write"]

#: Group written by :func:`write`.
GROUP = "smarttire"
#: File property that holds the smarttire metadata JSON.
METADATA_PROPERTY = "smarttire"
#: Samples written per TDMS segment.
_SEGMENT = 1 << 20


def _nptdms() -> Any:
    try:
        import nptdms
    except ImportError:
        raise DataError(
            "reading and writing TDMS files needs npTDMS; install it with: "
            "pip install smarttire[tdms]"
        ) from None
    return nptdms


class _Collect(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


@contextlib.contextmanager
def _captured() -> Iterator[_Collect]:
    """npTDMS's warnings, caught instead of printed."""
    logger = logging.getLogger("nptdms")
    handler = _Collect()
    propagate = logger.propagate
    handlers = logger.handlers[:]
    logger.handlers = [handler]
    logger.propagate = False
    try:
        yield handler
    finally:
        logger.handlers = handlers
        logger.propagate = propagate


def _float(props: dict[str, Any], key: str) -> float | None:
    value = props.get(key)
    if value is None:
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


class TdmsSource(Source):
    """A TDMS file's channels, read in blocks (``read_data(offset, length)``)."""

    format = "tdms"

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        nptdms = _nptdms()
        check_not_empty(path)
        with _captured() as log:
            try:
                self._file = nptdms.TdmsFile.open(path)
            except Exception as exc:  # npTDMS raises ValueError, KeyError, struct.error ...
                raise DataError(f"not a readable TDMS file: {exc}") from None
        truncated = [m for m in log.messages if "less data than expected" in m]
        if truncated:
            self.close()
            raise DataError(
                "the file is truncated: its last segment holds less data than its header "
                "declares"
            )
        self.declares_units = True
        self._channels: dict[str, Any] = {}
        by_name: dict[str, list[Any]] = {}
        for group in self._file.groups():
            for channel in group.channels():
                by_name.setdefault(channel.name, []).append(channel)
        for name, channels in by_name.items():
            if len(channels) == 1:
                self._channels[name] = channels[0]
            for channel in channels:
                self._channels[f"{channel.group_name}/{name}"] = channel
        self._duplicated = {n: c for n, c in by_name.items() if len(c) > 1}
        if not self._channels:
            raise DataError("the TDMS file holds no channels")
        self.available = [n for n in self._channels if n in by_name and n not in self._duplicated]
        self.available += [n for n in self._channels if n not in self.available
                           and n.split("/", 1)[1] in self._duplicated]
        for name, channel in self._channels.items():
            unit = channel.properties.get("unit_string")
            if unit:
                self.units[name] = str(unit)
        if "time" not in self._channels:
            self.implicit_time = {"time"}
            self.units["time"] = "s"
        props = dict(self._file.properties)
        text = props.pop(METADATA_PROPERTY, None)
        meta = None
        if isinstance(text, str):
            with contextlib.suppress(json.JSONDecodeError):
                meta = json.loads(text)
        if isinstance(meta, dict) and meta.get("format") == FORMAT_NAME:
            self.metadata = meta
        self.properties = {
            "file": props,
            "groups": {g.name: dict(g.properties) for g in self._file.groups() if g.properties},
            "channels": {
                n: dict(c.properties) for n, c in self._channels.items()
                if c.properties and n in self.available
            },
        }
        self.properties = {k: v for k, v in self.properties.items() if v}
        home = self._channels.get("acc_radial")
        self.columns = [
            n for n in self.available
            if (home is not None and self._channels[n].group_name == home.group_name)
            or n in CHANNEL_UNITS
        ] if home is not None else [n for n in self.available if n in CHANNEL_UNITS]

    def has(self, name: str) -> bool:
        return name in self._channels or name in self._duplicated

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._file.close()

    def _channel(self, name: str, group: int | str | None) -> Any:
        if group is not None and "/" not in name:
            name = f"{group}/{name}"
        if name in self._duplicated:
            groups = ", ".join(repr(c.group_name) for c in self._duplicated[name])
            raise DataError(
                f"channel {name!r} occurs in the groups {groups}; say which in a channel map "
                f"(source = \"GROUP/{name}\" or group = \"GROUP\")"
            )
        if name not in self._channels:
            raise self.missing(name, "channel")
        return self._channels[name]

    def _waveform(self, name: str, channel: Any) -> tuple[float, float]:
        inc = _float(channel.properties, "wf_increment")
        start = _float(channel.properties, "wf_start_offset") or 0.0
        if inc is None or not inc > 0:
            raise DataError(
                f"TDMS channel {name!r} (group {channel.group_name!r}) has no waveform "
                "properties (wf_increment) and the file has no 'time' channel; name the "
                "time channel in a channel map ([channels.time] source = \"...\")"
            )
        return start, inc

    def _select(self, names: list[str], primary: list[str],
                groups: dict[str, int | str | None]) -> None:
        self._sel = {name: self._channel(name, groups.get(name)) for name in names}
        lead_name = primary[0] if primary else (names[0] if names else None)
        if lead_name is None:
            raise DataError("no channel to read")
        lead = self._sel[lead_name]
        self._n = len(lead)
        self.n_samples = self._n
        self._time: tuple[float, float] | None = None
        if self.implicit_time:
            self._time = self._waveform(lead_name, lead)
            self.sample_rate = 1.0 / self._time[1]
        self._other: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for name, channel in self._sel.items():
            if len(channel) == self._n and channel.group_name == lead.group_name:
                continue
            if self._time is None:
                raise DataError(
                    f"channel {name!r} is not on the time base of {lead_name!r} (group "
                    f"{channel.group_name!r}, {len(channel)} samples, not {self._n}); "
                    "resampling it needs the waveform properties of both"
                )
            start, inc = self._waveform(name, channel)
            time = start + inc * np.arange(len(channel), dtype=np.float64)
            values = self._data(name, channel, 0, len(channel))
            self._other[name] = (time, values)
            self.history.append(
                f"resampled {name} from its own time base (group {channel.group_name!r}, "
                f"{len(channel)} samples at {1 / inc:.6g} Hz) onto the acceleration "
                f"channels' by linear interpolation"
            )

    def _data(self, name: str, channel: Any, offset: int, count: int) -> np.ndarray:
        try:
            values = np.asarray(channel.read_data(offset=offset, length=count))
        except Exception as exc:
            raise DataError(f"cannot read channel {name!r} (corrupt file?): {exc}") from None
        if values.dtype.kind not in "fiub":
            raise DataError(f"channel {name!r} is not numeric (it holds {values.dtype})")
        if values.size != count:
            raise DataError(
                f"the file is truncated: channel {name!r} has {offset + values.size} samples,"
                f" not {offset + count}"
            )
        return values.astype(np.float64)

    def blocks(self, block_samples: int | None) -> Iterator[dict[str, np.ndarray]]:
        step = self._n if block_samples is None else int(block_samples)
        for offset in range(0, self._n, max(step, 1)):
            count = min(step, self._n - offset)
            block: dict[str, np.ndarray] = {}
            if self._time is not None:
                start, inc = self._time
                block["time"] = start + inc * np.arange(offset, offset + count,
                                                        dtype=np.float64)
            for name, channel in self._sel.items():
                if name in self._other:
                    continue
                block[name] = self._data(name, channel, offset, count)
            time = block.get("time")
            for name, (t, v) in self._other.items():
                if time is None:  # pragma: no cover - checked in _select
                    raise DataError("no time base")
                block[name] = resample(time, t, v)
            yield block


def open_source(path: Path) -> TdmsSource:
    """Open the TDMS file ``path`` as a :class:`~smarttire.io.sources.Source`."""
    return TdmsSource(path)


def read(path: Path) -> Recording:
    """Read the TDMS recording file ``path`` (see the module docstring)."""
    with open_source(path) as source:
        return read_source(source)


def write(recording: Recording, path: Path) -> None:
    """Write ``recording`` to ``path`` as TDMS (atomically); see the module docstring."""
    nptdms = _nptdms()
    meta = json.dumps(recording.metadata_json(), allow_nan=False)
    gapless = recording.gaps().size == 0
    props: dict[str, dict[str, Any]] = {}
    for name in recording.channel_names:
        unit = recording.unit(name)
        p: dict[str, Any] = {"unit_string": "" if unit == "-" else unit}
        if gapless and name != "time":
            p["wf_increment"] = 1.0 / recording.sample_rate
            p["wf_start_offset"] = float(recording.time[0])
        props[name] = p
    with atomic_paths(path) as (tmp,), open(tmp, "wb") as out:
        with nptdms.TdmsWriter(out) as writer:
            n = recording.n_samples
            for start in range(0, n, _SEGMENT):
                objects: list[Any] = []
                if start == 0:
                    objects.append(nptdms.RootObject(properties={METADATA_PROPERTY: meta}))
                    objects.append(nptdms.GroupObject(GROUP))
                for name in recording.channel_names:
                    objects.append(nptdms.ChannelObject(
                        GROUP, name, recording[name][start : start + _SEGMENT],
                        properties=props[name] if start == 0 else None))
                writer.write_segment(objects)
