"""The :class:`Recording`: channels, sample rate and metadata of one in-tyre recording.

A recording is one table (DESIGN.md section 5): a ``time`` column, the three
acceleration channels, optional input and label channels, and one JSON object of
metadata. This module holds the object and its validation; reading and writing
files lives in :mod:`smarttire.io`.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from smarttire.errors import DataError, MissingInputError

FORMAT_NAME = "smarttire-recording"
FORMAT_VERSION = 1

#: The contract's channels and their units (DESIGN.md section 5).
CHANNEL_UNITS: dict[str, str] = {
    "time": "s",
    "acc_radial": "m/s^2",
    "acc_tangential": "m/s^2",
    "acc_lateral": "m/s^2",
    "pressure": "kPa",
    "speed": "m/s",
    "load": "N",
    "slip_angle": "deg",
    "tread_depth": "mm",
    "temperature": "degC",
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
)
#: Label channels: the truth used for calibration and evaluation.
LABEL_CHANNELS: tuple[str, ...] = ("load", "slip_angle", "tread_depth")

#: Metadata keys with a fixed meaning; other keys are kept as they are.
_RESERVED_KEYS = ("format", "version", "sample_rate")

#: A step in time longer than this many sample periods is a gap.
GAP_FACTOR = 1.5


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
        self.sample_rate = _validate_sample_rate(sample_rate)
        self.metadata = _validate_metadata(metadata or {}, self._channels)
        self.history: list[str] = list(history)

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

    # -- derived recordings ---------------------------------------------------
    def slice(self, start: float | None = None, stop: float | None = None) -> Recording:
        """The samples with ``start <= time < stop`` [s], as a new recording."""
        lo = 0 if start is None else int(np.searchsorted(self.time, start, side="left"))
        hi = self.n_samples if stop is None else int(np.searchsorted(self.time, stop, "left"))
        return self.take(slice(lo, hi), f"slice(start={start}, stop={stop})")

    def take(self, index: slice | np.ndarray, step: str | None = None) -> Recording:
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
    if meta.get("version") != FORMAT_VERSION:
        raise DataError(
            f"metadata 'version' is {meta.get('version')!r}; this smarttire reads "
            f"version {FORMAT_VERSION}"
        )
    if "sample_rate" not in meta:
        raise DataError("metadata has no 'sample_rate'")


def metadata_from_text(text: str) -> dict[str, Any]:
    """Parse a metadata JSON text, with a clear error when it is not JSON."""
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataError(f"metadata is not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(meta, dict):
        raise DataError("metadata must be a JSON object")
    check_metadata_header(meta)
    return meta


def _validate_channels(channels: Mapping[str, Any]) -> dict[str, np.ndarray]:
    missing = [name for name in REQUIRED_CHANNELS if name not in channels]
    if missing:
        found = ", ".join(map(str, channels)) or "none"
        raise DataError(
            f"missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)}; "
            f"found columns: {found}"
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


def _validate_sample_rate(sample_rate: Any) -> float:
    try:
        rate = float(sample_rate)
    except (TypeError, ValueError):
        raise DataError(f"sample_rate must be a number, not {sample_rate!r}") from None
    if not np.isfinite(rate) or rate <= 0:
        raise DataError(f"sample_rate must be positive and finite, not {sample_rate!r}")
    return rate


def _validate_metadata(
    metadata: Mapping[str, Any], channels: Mapping[str, np.ndarray]
) -> dict[str, Any]:
    meta = copy.deepcopy(dict(metadata))
    for key in _RESERVED_KEYS:
        meta.pop(key, None)
    for name in CONSTANT_CHANNELS:
        if name in meta:
            value = meta[name]
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise DataError(f"metadata constant {name!r} must be a number, not {value!r}")
            if not np.isfinite(value):
                raise DataError(f"metadata constant {name!r} must be finite")
            meta[name] = float(value)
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
    return meta
