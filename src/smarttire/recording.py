"""The :class:`Recording`: channels, sample rate and metadata of one in-tyre recording.

A recording is one table (the recording file contract): a ``time`` column, the three
acceleration channels, optional input and label channels, and one JSON object of
metadata. This module holds the object and its validation; reading and writing
files lives in :mod:`smarttire.io`.
"""

from __future__ import annotations

import builtins
import copy
import difflib
import json
import numbers
from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from smarttire.constants import GAP_FACTOR
from smarttire.errors import DataError, MissingInputError
from smarttire.timebase import INFERRED_RATE_RANGE as _RATE_RANGE
from smarttire.timebase import SAMPLE_RATE_INFERRED as _SAMPLE_RATE_INFERRED
from smarttire.timebase import TIME_NOTE as _TIME_NOTE

if TYPE_CHECKING:  # pandas is imported only when a DataFrame is asked for
    import pandas as pd

FORMAT_NAME = "smarttire-recording"
FORMAT_VERSION = 1

#: The contract's channels and their units.
CHANNEL_UNITS: dict[str, str] = {
    "time": "s",
    "acc_radial": "m/s^2",
    "acc_tangential": "m/s^2",
    "acc_lateral": "m/s^2",
    "pressure": "kPa",
    "speed": "m/s",
    "load": "N",
    "load_dynamic": "N",
    "slip_angle": "deg",
    "tread_depth": "mm",
    "temperature": "degC",
    "camber": "deg",
}

#: Channels every recording must have.
REQUIRED_CHANNELS: tuple[str, ...] = ("time", "acc_radial", "acc_tangential")
#: The acceleration channels, in the order radial, tangential, lateral.
ACCELERATION_CHANNELS: tuple[str, ...] = ("acc_radial", "acc_tangential", "acc_lateral")
#: Channels that may instead be given as a constant in the metadata.
CONSTANT_CHANNELS: tuple[str, ...] = (
    "pressure",
    "speed",
    "load",
    "slip_angle",
    "tread_depth",
    "temperature",
    "camber",
)
#: Label channels: the truth used for calibration and evaluation.
LABEL_CHANNELS: tuple[str, ...] = ("load", "load_dynamic", "slip_angle", "tread_depth")

#: Metadata keys with a fixed meaning; other keys are kept as they are.
_RESERVED_KEYS = ("format", "version", "sample_rate")


#: Start of the processing-history entry a reader writes when it had to infer
#: the sample rate from the time column (no metadata said it; smarttire.timebase).
SAMPLE_RATE_INFERRED = _SAMPLE_RATE_INFERRED
#: Start of the history entry of a reader that stopped at the last complete row
#: (a file still being written).
PARTIAL_ROW = "partial last row dropped"
#: History entries a user should see as warnings: what a reader assumed or left out.
NOTICES = (SAMPLE_RATE_INFERRED, _TIME_NOTE, PARTIAL_ROW)


def notices(history: Sequence[str]) -> list[str]:
    """The entries of a processing history that a user should be told (:data:`NOTICES`).

    >>> notices(["despiked", "partial last row dropped: no line end"])
    ['partial last row dropped: no line end']
    """
    return [h for h in history if h.startswith(NOTICES)]


class Recording:
    """One recording of an in-tyre tri-axial accelerometer.

    Parameters
    ----------
    channels : mapping of str to array_like
        Columns of equal length. Must hold ``time`` [s], ``acc_radial`` and
        ``acc_tangential`` [m/s²]; may hold ``acc_lateral`` [m/s²],
        ``pressure`` [kPa], ``speed`` [m/s], ``load`` [N], ``slip_angle``
        [deg], ``tread_depth`` [mm], ``temperature`` [°C], and other channels
        whose unit is named in ``metadata["units"]``.
    sample_rate : float
        Samples per second of the acceleration channels [Hz].
    metadata : mapping, optional
        ``tire``, ``sensor``, constants for inputs and labels that do not vary
        (``{"pressure": 220.0}``), and anything else the user wants to keep.
    history : sequence of str, optional
        What has been done to the data so far, oldest first.

    Raises
    ------
    DataError
        If a required channel is missing, lengths differ, ``time`` is not
        finite and strictly increasing, a constant is not a number, or a
        channel declares a unit other than the contract's.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(5) / 1000.0
    >>> rec = Recording({"time": t, "acc_radial": np.zeros(5),
    ...                  "acc_tangential": np.zeros(5)}, sample_rate=1000.0,
    ...                 metadata={"pressure": 220.0})
    >>> rec.n_samples, rec.duration
    (5, 0.004)
    >>> float(rec.value("pressure")[0])
    220.0
    """

    def __init__(
        self,
        channels: Mapping[str, Any],
        sample_rate: float,
        metadata: Mapping[str, Any] | None = None,
        history: Sequence[str] = (),
    ) -> None:
        self._channels = _validate_channels(channels)
        self.sample_rate = validated_sample_rate(sample_rate)
        self.metadata = _validate_metadata(metadata or {})
        self.history: list[str] = list(history)

    @classmethod
    def _validated(
        cls,
        channels: dict[str, np.ndarray],
        sample_rate: float,
        metadata: dict[str, Any],
        history: Sequence[str] = (),
    ) -> Recording:
        """A recording of parts that have passed the checks already (a stream's
        buffer: float64 columns of one length in the contract's order, times
        finite and increasing, ``metadata`` as :func:`_validate_metadata`
        returns it), taken as they are: no check, no copy."""
        rec = cls.__new__(cls)
        rec._channels = channels
        rec.sample_rate = sample_rate
        rec.metadata = metadata
        rec.history = list(history)
        return rec

    # -- access ---------------------------------------------------------------
    @property
    def channels(self) -> dict[str, np.ndarray]:
        """The columns, by name (a shallow copy of the mapping)."""
        return dict(self._channels)

    @property
    def channel_names(self) -> list[str]:
        """Names of the columns, contract channels first."""
        return list(self._channels)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._channels[name]
        except KeyError:
            raise MissingInputError(
                f"no channel {name!r}; the recording has {', '.join(self._channels)}"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self._channels

    def __iter__(self) -> Iterator[str]:
        return iter(self._channels)

    def __len__(self) -> int:
        return self.n_samples

    def __repr__(self) -> str:
        return (
            f"Recording(n_samples={self.n_samples}, sample_rate={self.sample_rate:g}, "
            f"duration={self.duration:.3f}, channels={self.channel_names})"
        )

    @property
    def time(self) -> np.ndarray:
        """Sample time [s]."""
        return self._channels["time"]

    @property
    def acc_radial(self) -> np.ndarray:
        """Radial specific force [m/s²], positive toward the wheel axis."""
        return self._channels["acc_radial"]

    @property
    def acc_tangential(self) -> np.ndarray:
        """Tangential specific force [m/s²], positive in the direction of travel."""
        return self._channels["acc_tangential"]

    @property
    def acc_lateral(self) -> np.ndarray | None:
        """Lateral specific force [m/s²] (ISO 8855 y), or None when absent."""
        return self._channels.get("acc_lateral")

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.time.size)

    @property
    def duration(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.time[-1] - self.time[0]) if self.n_samples else 0.0

    def unit(self, name: str) -> str:
        """Unit of channel ``name`` ("-" when none is known)."""
        if name in CHANNEL_UNITS:
            return CHANNEL_UNITS[name]
        return str(self.metadata.get("units", {}).get(name, "-"))

    def constant(self, name: str) -> float | None:
        """The metadata constant ``name`` (e.g. ``pressure``), or None."""
        value = self.metadata.get(name)
        return None if value is None else float(value)

    def has(self, name: str) -> bool:
        """True when ``name`` is a channel or a constant of the metadata."""
        return name in self._channels or self.constant(name) is not None

    def value(self, name: str) -> np.ndarray:
        """Channel ``name`` per sample, from its column or its constant.

        Raises
        ------
        MissingInputError
            If ``name`` is neither a column nor a metadata constant.
        """
        if name in self._channels:
            return self._channels[name]
        constant = self.constant(name)
        if constant is None:
            raise MissingInputError(
                f"{name!r} is needed but is neither a column nor a metadata constant"
            )
        return np.full(self.n_samples, constant)

    # -- gaps -----------------------------------------------------------------
    def gaps(self, factor: float = GAP_FACTOR) -> np.ndarray:
        """Indices ``i`` where the step ``time[i+1] - time[i]`` is a gap.

        A gap is a step longer than ``factor`` sample periods.
        """
        if self.n_samples < 2:
            return np.zeros(0, dtype=np.int64)
        dt = np.diff(self.time)
        return np.flatnonzero(dt > factor / self.sample_rate)

    def nan_counts(self) -> dict[str, int]:
        """Number of NaN samples in each channel that has any."""
        counts = {}
        for name, column in self._channels.items():
            n = int(np.count_nonzero(np.isnan(column)))
            if n:
                counts[name] = n
        return counts

    @property
    def sample_rate_inferred(self) -> bool:
        """True when a reader inferred :attr:`sample_rate` from the time column.

        Readers say so in the processing history (an entry starting with
        :data:`SAMPLE_RATE_INFERRED`), so it survives being written and read again.
        """
        return any(step.startswith(SAMPLE_RATE_INFERRED) for step in self.history)

    def summary(self) -> dict[str, Any]:
        """What ``smarttire info`` shows, as plain Python values.

        Returns
        -------
        dict
            ``n_samples``; ``duration`` [s]; ``sample_rate`` [Hz];
            ``sample_rate_inferred``; ``n_gaps`` and ``longest_gap`` [s] (the
            longest step between samples that is a gap, 0.0 when there is none);
            ``channels``: per channel its ``unit``, ``n_nan``, ``min`` and
            ``max`` (None when all NaN); ``ranges``: per input or label that the
            recording has (``pressure``, ``speed``, ``load``, ``slip_angle``,
            ``tread_depth``, ``temperature``) its ``unit``, ``source``
            ("column" or "constant"), ``min`` and ``max``; ``metadata``;
            ``processing`` (the history).

        Examples
        --------
        >>> import numpy as np
        >>> t = np.array([0.0, 0.001, 0.002, 0.005])
        >>> rec = Recording({"time": t, "acc_radial": [1.0, np.nan, 3.0, 4.0],
        ...                  "acc_tangential": np.zeros(4)}, 1000.0, {"load": 4000.0})
        >>> s = rec.summary()
        >>> s["n_gaps"], round(s["longest_gap"], 6), s["channels"]["acc_radial"]["n_nan"]
        (1, 0.003, 1)
        >>> s["ranges"]["load"]["source"], s["ranges"]["load"]["min"]
        ('constant', 4000.0)
        """
        gaps = self.gaps()
        steps = np.diff(self.time)
        channels: dict[str, dict[str, Any]] = {}
        for name, column in self._channels.items():
            finite = column[~np.isnan(column)]
            channels[name] = {
                "unit": self.unit(name),
                "n_nan": int(column.size - finite.size),
                "min": float(finite.min()) if finite.size else None,
                "max": float(finite.max()) if finite.size else None,
            }
        ranges: dict[str, dict[str, Any]] = {}
        for name in CONSTANT_CHANNELS:
            if name in self._channels:
                ranges[name] = {"unit": self.unit(name), "source": "column",
                                "min": channels[name]["min"], "max": channels[name]["max"]}
            elif self.constant(name) is not None:
                ranges[name] = {"unit": self.unit(name), "source": "constant",
                                "min": self.constant(name), "max": self.constant(name)}
        return {
            "n_samples": self.n_samples,
            "duration": self.duration,
            "sample_rate": self.sample_rate,
            "sample_rate_inferred": self.sample_rate_inferred,
            "n_gaps": int(gaps.size),
            "longest_gap": float(steps[gaps].max()) if gaps.size else 0.0,
            "channels": channels,
            "ranges": ranges,
            "metadata": copy.deepcopy(self.metadata),
            "processing": list(self.history),
        }

    # -- derived recordings ---------------------------------------------------
    def slice(self, start: float | None = None, stop: float | None = None) -> Recording:
        """The samples with ``start <= time < stop`` [s], as a new recording."""
        lo = 0 if start is None else int(np.searchsorted(self.time, start, side="left"))
        hi = self.n_samples if stop is None else int(np.searchsorted(self.time, stop, "left"))
        return self.take(slice(lo, hi), f"slice(start={start}, stop={stop})")

    def take(self, index: builtins.slice | np.ndarray, step: str | None = None) -> Recording:
        """A new recording of the samples at ``index`` (a slice or an index array)."""
        columns = {name: column[index] for name, column in self._channels.items()}
        history = [*self.history, step or "take"]
        return Recording(columns, self.sample_rate, copy.deepcopy(self.metadata), history)

    def with_history(self, step: str) -> Recording:
        """The same recording with ``step`` appended to its processing history."""
        return Recording(
            self._channels, self.sample_rate, copy.deepcopy(self.metadata), [*self.history, step]
        )

    def with_channels(self, step: str, **channels: Any) -> Recording:
        """A new recording with ``channels`` added or replaced, and ``step`` recorded."""
        merged = {**self._channels, **channels}
        return Recording(merged, self.sample_rate, copy.deepcopy(self.metadata),
                         [*self.history, step])

    # -- tables and metadata --------------------------------------------------
    def to_dataframe(self) -> pd.DataFrame:
        """The columns as a :class:`pandas.DataFrame` (metadata in ``df.attrs``)."""
        import pandas as pd

        df = pd.DataFrame(self._channels)
        df.attrs["smarttire"] = self.metadata_json()
        return df

    @classmethod
    def from_dataframe(
        cls,
        df: pd.DataFrame,
        sample_rate: float,
        metadata: Mapping[str, Any] | None = None,
        history: Sequence[str] = (),
    ) -> Recording:
        """Build a recording from a DataFrame whose columns are channel names."""
        columns = {str(name): df[name].to_numpy() for name in df.columns}
        return cls(columns, sample_rate, metadata, history)

    def metadata_json(self) -> dict[str, Any]:
        """The metadata object of the file contract (format, version, sample_rate, ...)."""
        out: dict[str, Any] = {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "sample_rate": self.sample_rate,
        }
        out.update(copy.deepcopy(self.metadata))
        if self.history:
            out["processing"] = list(self.history)
        return out

    @classmethod
    def from_metadata_json(
        cls, channels: Mapping[str, Any], meta: Mapping[str, Any], history: Sequence[str] = ()
    ) -> Recording:
        """Build a recording from columns and a metadata object of the contract."""
        meta = dict(meta)
        check_metadata_header(meta)
        sample_rate = meta.pop("sample_rate")
        meta.pop("format")
        meta.pop("version")
        processing = meta.pop("processing", [])
        if not isinstance(processing, list):
            raise DataError("metadata 'processing' must be a list of strings")
        return cls(channels, sample_rate, meta, [*map(str, processing), *history])

    def equals(self, other: Recording) -> bool:
        """True when both hold the same columns (bit for bit, NaN equal to NaN),
        sample rate and metadata."""
        if self.channel_names != other.channel_names:
            return False
        if self.sample_rate != other.sample_rate or self.metadata != other.metadata:
            return False
        return all(
            np.array_equal(self._channels[k], other._channels[k], equal_nan=True)
            for k in self._channels
        )


def check_metadata_header(meta: Mapping[str, Any]) -> None:
    """Check the ``format``, ``version`` and ``sample_rate`` of a metadata object."""
    if not isinstance(meta, Mapping):
        raise DataError("metadata must be a JSON object")
    if meta.get("format") != FORMAT_NAME:
        raise DataError(
            f"metadata 'format' is {meta.get('format')!r}, expected {FORMAT_NAME!r}"
        )
    version = meta.get("version")
    if isinstance(version, bool) or version != FORMAT_VERSION:  # True == 1 in Python
        raise DataError(
            f"metadata 'version' is {meta.get('version')!r}; this smarttire reads "
            f"version {FORMAT_VERSION}"
        )
    if "sample_rate" not in meta:
        raise DataError("metadata has no 'sample_rate'")


def metadata_from_text(text: str) -> dict[str, Any]:
    """Parse a metadata JSON text, with a clear error when it is not JSON.

    The text may come from anywhere (a sidecar, a file header): nesting deeper
    than :data:`MAX_METADATA_DEPTH` and integers of thousands of digits are
    refused in one line, never a ``RecursionError``.
    """
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataError(f"metadata is not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except RecursionError:
        raise DataError(f"metadata is nested more than {MAX_METADATA_DEPTH} levels deep") \
            from None
    except ValueError as exc:  # an integer too long to convert
        raise DataError(f"metadata is not valid JSON ({str(exc)[:80]})") from None
    if not isinstance(meta, dict):
        raise DataError("metadata must be a JSON object")
    if nesting_depth_of(meta) > MAX_METADATA_DEPTH:
        raise DataError(f"metadata is nested more than {MAX_METADATA_DEPTH} levels deep")
    check_metadata_header(meta)
    return meta


#: Deepest nesting of objects and arrays in a recording's metadata.
MAX_METADATA_DEPTH = 32


def nesting_depth_of(data: Any, limit: int = MAX_METADATA_DEPTH) -> int:
    """Nesting depth of mappings and lists (iterative: a 5000-deep table is no
    recursion), counted no further than one level past ``limit``."""
    deepest, todo = 0, [(data, 1)]
    while todo:
        node, level = todo.pop()
        if isinstance(node, Mapping | list):
            deepest = max(deepest, level)
            if deepest > limit:
                break
            todo.extend((v, level + 1) for v in (node.values() if isinstance(node, Mapping)
                                                  else node))
    return deepest


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} {value!r} is not JSON serialisable")


def _validate_channels(channels: Mapping[str, Any]) -> dict[str, np.ndarray]:
    missing = [name for name in REQUIRED_CHANNELS if name not in channels]
    if missing:
        found = name_list(map(str, channels)) or "none"
        hints = []
        for name in missing:
            close = difflib.get_close_matches(name, [str(c) for c in channels], n=1)
            if close:
                hints.append(f"{close[0]!r} for {name!r}?")
        mapped = ("a file in its own names and units needs --channels MAP.toml, a channel "
                  "map such as the source's examples/channel_maps/vehicle_logger.toml")
        hint = f" (did you mean {' '.join(hints)} {mapped})" if hints else f" ({mapped})"
        raise DataError(
            f"missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)}; "
            f"found columns: {found}{hint}"
        )
    out: dict[str, np.ndarray] = {}
    # Contract channels first, in the contract's order, then the others as given.
    order = [n for n in CHANNEL_UNITS if n in channels] + [
        n for n in channels if n not in CHANNEL_UNITS
    ]
    n = None
    for name in order:
        try:
            column = np.asarray(channels[name], dtype=np.float64)
        except (TypeError, ValueError):
            raise DataError(f"column {name!r} is not numeric") from None
        if column.ndim != 1:
            raise DataError(f"column {name!r} must be one-dimensional")
        if n is None:
            n = column.size
        elif column.size != n:
            raise DataError(
                f"column {name!r} has {column.size} samples, 'time' has {n}"
            )
        out[name] = column
    time = out["time"]
    if time.size == 0:
        raise DataError("the recording has no samples")
    if not np.all(np.isfinite(time)):
        bad = int(np.flatnonzero(~np.isfinite(time))[0])
        raise DataError(f"'time' is not finite at sample {bad}")
    steps = np.diff(time)
    if np.any(steps <= 0):
        bad = int(np.flatnonzero(steps <= 0)[0])
        what = "repeats" if steps[bad] == 0 else "goes back"
        raise DataError(
            f"'time' must be strictly increasing; it {what} at sample {bad + 1} "
            f"({time[bad]!r} -> {time[bad + 1]!r})"
        )
    return out


def validated_sample_rate(sample_rate: Any) -> float:
    """``sample_rate`` as a finite float within 1 Hz .. 1 MHz, or a DataError saying what it is."""
    try:
        rate = float(sample_rate)
    except OverflowError:  # an integer of hundreds of digits
        raise DataError(f"sample_rate {quoted_value(sample_rate)} out of range") from None
    except (TypeError, ValueError):
        raise DataError(f"sample_rate must be a number, not {quoted_value(sample_rate)}") \
            from None
    if not np.isfinite(rate) or rate <= 0:
        raise DataError(f"sample_rate must be positive and finite, not "
                        f"{quoted_value(sample_rate)}")
    low, high = _RATE_RANGE
    if not low <= rate <= high:
        raise DataError(f"sample_rate {rate:g} Hz is outside {low:g} Hz .. {high:g} Hz "
                        "(an in-tyre accelerometer samples at kHz: is it in Hz?)")
    return rate


#: Longest quotation of a value in a message [characters].
QUOTE_LIMIT = 80


def name_list(names: Iterable[str], limit: int = 20) -> str:
    """``names`` joined by commas for a message: the first ``limit``, each cut to
    about 40 characters, and how many there are in all if more.

    >>> name_list(["time", "acc_radial"])
    'time, acc_radial'
    >>> name_list([f"c{i}" for i in range(1000)], limit=3)
    'c0, c1, c2, … (1000 in all)'
    """
    names = list(names)
    shown = [n if len(n) <= 40 else n[:39] + "…" for n in names[:limit]]
    more = f", … ({len(names)} in all)" if len(names) > limit else ""
    return ", ".join(shown) + more


def quoted_value(value: Any, limit: int = QUOTE_LIMIT) -> str:
    """``repr(value)`` for a message: an integer too long to read as ``1e+400``,
    anything else cut to about ``limit`` characters with "…".

    Examples
    --------
    >>> quoted_value(10 ** 400)
    '1e+400'
    >>> quoted_value("x" * 200)[-5:]
    'xxxx…'
    """
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10 ** 20:
        digits = str(abs(value)) if abs(value).bit_length() < 13000 else None
        if digits is None:
            return "an integer of thousands of digits"
        return f"{'-' if value < 0 else ''}{digits[0]}e+{len(digits) - 1}"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _validate_metadata(metadata: Mapping[str, Any]) -> dict[str, Any]:
    if not isinstance(metadata, Mapping):
        raise DataError("metadata must be a mapping (a JSON object)")
    if "processing" in metadata:
        raise DataError(
            "'processing' is not metadata; pass the processing history as 'history'"
        )
    for name in CONSTANT_CHANNELS:
        if name in metadata:
            value = metadata[name]
            if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
                raise DataError(f"metadata constant {name!r} must be a number, not "
                                f"{quoted_value(value)}")
            try:
                finite = bool(np.isfinite(float(value)))
            except OverflowError:  # an integer of hundreds of digits
                finite = False
            if not finite:
                raise DataError(f"metadata constant {name!r} must be finite, not "
                                f"{quoted_value(value)}")
    # Metadata is stored as JSON in every format; normalise it through JSON here
    # (tuples become lists, numpy scalars plain numbers) so a round trip through
    # a file gives back an equal object, and so what cannot be stored fails now.
    try:
        meta = json.loads(json.dumps(dict(metadata), allow_nan=False, default=_json_default))
    except (TypeError, ValueError) as exc:
        raise DataError(f"metadata cannot be stored as JSON: {exc}") from None
    for key in _RESERVED_KEYS:
        meta.pop(key, None)
    for name in CONSTANT_CHANNELS:
        if name in meta:
            meta[name] = float(meta[name])
    units = meta.get("units", {})
    if not isinstance(units, Mapping):
        raise DataError("metadata 'units' must be an object of channel name to unit")
    for name, unit in units.items():
        expected = CHANNEL_UNITS.get(name)
        if expected is not None and unit != expected:
            raise DataError(
                f"channel {name!r} is declared in {unit!r}; the contract's unit is "
                f"{expected!r} (convert it, or read the file through a channel map)"
            )
    for key in ("tire", "sensor"):
        if key in meta and not isinstance(meta[key], Mapping):
            raise DataError(f"metadata {key!r} must be an object")
    # The values the front end computes with: checked here, once, for any reader.
    for (group, key), (lo, hi, unit) in _METADATA_RANGES.items():
        value = (meta.get(group) or {}).get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)
                                  or not lo < value <= hi):
            raise DataError(f"metadata {group}.{key} must be a number above {lo:g} and at "
                            f"most {hi:g} [{unit}], not {str(value)[:40]}")
    return meta


#: Metadata values that are computed with, and their ranges (low exclusive).
_METADATA_RANGES = {
    ("tire", "outer_radius"): (0.0, 10.0, "m"),
    ("sensor", "range"): (0.0, 1e6, "g"),
}
