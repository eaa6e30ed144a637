"""The estimator as a vehicle runs it: blocks of samples in, revolutions out.

:class:`StreamingEstimator` takes blocks of any size (one frame to minutes),
keeps what it needs across block boundaries (a revolution may span many
blocks), and returns each revolution's row of the per-revolution table as
soon as it is known. It runs the batch code itself —
:func:`~smarttire.revolutions.segment_revolutions`,
:func:`~smarttire.features.front_end` and
:class:`~smarttire.estimators.runner.ModelRunner` — on a short buffer, and
those decide everything from the samples around a revolution, so a stream
gives the batch table (a test checks this on random block splits).

When is a revolution known? Revolution ``k`` runs from the midpoint between
patch centres ``k-1`` and ``k`` to the midpoint between ``k`` and ``k+1``, so
it is complete once patch ``k+1`` has been seen whole: about half a
revolution after its last sample (60 ms at 60 km/h). The buffer holds from a
little before the last reported patch to now: about one revolution, however
long the stream. Its state (buffer and trackers) is a JSON object, so an ECU
can resume after a restart.

Work is done when it can produce something: a block that holds the end of a
patch (the radial reading climbing back through half its level) triggers the
processing; otherwise a block is only appended. The cost is then a fixed few
hundred microseconds per revolution, whatever the block size.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from smarttire.errors import DataError
from smarttire.estimators.model import CalibratedModel
from smarttire.estimators.runner import ModelRunner
from smarttire.features import PERIOD_HISTORY, WINDOW_CHANNELS, despike_recording, front_end
from smarttire.io.csv import MAX_LINE_BYTES  # the CSV readers' line cap
from smarttire.recording import CHANNEL_UNITS, Recording
from smarttire.revolutions import (
    DIP_THRESHOLD,
    LEVEL_BLOCK,
    LEVEL_SAMPLES,
    MAX_PERIOD,
    SMOOTHING,
    level_horizon,
    radial_sign_note,
    segment_revolutions,
)
from smarttire.signal import median_1d
from smarttire.timebase import (
    INFERRED_RATE_DIGITS,
    JITTER_TOLERANCE,
    ON_GRID,
    REGULARISED,
    SAMPLE_RATE_INFERRED,
    check_inferred_rate,
    rate_from_steps,
    rate_mismatch,
    stamps_rate,
)

__all__ = ["MAX_LINE_BYTES", "STATE_FORMAT", "CsvFrames", "FrameReader", "StampGrid",
           "StreamingEstimator"]

STATE_FORMAT = "smarttire-stream-state"
#: Channels a block may carry, in the order of a plain 2-D array's columns.
FRAME_CHANNELS = ("time", "acc_radial", "acc_tangential", "acc_lateral", "pressure")
#: Process at least this often [s of signal] even without a patch end seen.
FALLBACK_INTERVAL = 0.25
#: Buffer kept when no revolution comes [s]: more than two MAX_PERIODs.
BUFFER_CAP = 3.0 * MAX_PERIOD
#: A step forward in time longer than this [s] (the longest revolution) is a gap
#: after which the segmentation starts anew.
GAP_LIMIT = MAX_PERIOD
#: A radial level below this many times the sample-to-sample noise σ makes no
#: plausible patch: its half-level crossings are the noise's, not a patch's.
PLAUSIBLE_SNR = 4.0
#: While no patch is plausible, a status line is given this often [s of signal].
STATUS_INTERVAL = 1.0
#: Stretch [s] judged at a time where the noise ends and the signal comes back.
NOISE_STEP = LEVEL_BLOCK / 4
#: Signal [s] without a revolution, though a patch looked plausible, after which
#: the ``no_patch`` status lines are given too (each :data:`STATUS_INTERVAL`):
#: longer than the first revolution takes to come at the slowest speed.
QUIET_LIMIT = 3.0 * MAX_PERIOD


def _plausible_level(radial: np.ndarray) -> bool | None:
    """Whether a stretch of radial reading [m/s²] can hold a contact patch: its
    level (median) positive and above :data:`PLAUSIBLE_SNR` times its noise (σ of
    the sample-to-sample steps, from their median absolute deviation), and not
    one value throughout (a stuck or saturated sensor) nor mostly NaN or
    infinite. None when there are too few samples to judge."""
    return _plausible_finite(radial[np.isfinite(radial)], n=radial.size)


def _plausible_finite(finite: np.ndarray, level: float | None = None,
                      n: int | None = None) -> bool | None:
    """:func:`_plausible_level` of the finite readings ``finite`` of ``n`` readings
    (default: as many); ``level`` is their median when the caller has it."""
    if finite.size < LEVEL_SAMPLES:
        # too few to judge, unless the stretch has enough readings that are NaN or inf
        return False if n is not None and n >= LEVEL_SAMPLES else None
    if level is None:
        level = median_1d(finite)
    if not level > 0.0 or finite.min() == finite.max():
        return False
    steps = np.diff(finite)
    sigma = 1.4826 * median_1d(np.abs(steps - median_1d(steps))) / math.sqrt(2)
    return level > PLAUSIBLE_SNR * sigma


def _last_block(time: np.ndarray, radial: np.ndarray) -> tuple[np.ndarray, int]:
    """The finite radial readings of the last :data:`LEVEL_BLOCK` of ``time``
    (increasing), those at or after ``time[-1] - LEVEL_BLOCK``, and how many
    readings that stretch has (the non-finite ones included)."""
    recent = radial[int(np.searchsorted(time, time[-1] - LEVEL_BLOCK, side="left")):]
    finite = np.isfinite(recent)
    return (recent if finite.all() else recent[finite]), int(recent.size)


def _end_of_noise(time: np.ndarray, radial: np.ndarray, since: float) -> float:
    """Where the signal after the last implausible check (at ``since`` [s]) stops
    being noise: the end of the last stretch of :data:`NOISE_STEP` that is not
    plausible, scanning back from the end (O(buffer), once per return from noise)."""
    cut = since
    t = float(time[-1])
    while t - NOISE_STEP >= max(since - LEVEL_BLOCK, time[0]):
        inside = (time > t - NOISE_STEP) & (time <= t)
        if _plausible_level(radial[inside]) is False:
            return t
        t -= NOISE_STEP
    return cut


#: Blocks of up to this many frames are checked in a Python loop (cheaper than
#: the fixed cost of the numpy calls); longer ones with numpy, with the same result.
_SHORT = 32


def _as_column(values: Any) -> np.ndarray:
    """``values`` as a 1-D float64 array (a 1-D float64 array as it is)."""
    if type(values) is np.ndarray and values.dtype == np.float64 and values.ndim == 1:
        return values
    return np.atleast_1d(np.asarray(values, dtype=np.float64))


def _in_order(t: np.ndarray, last: float) -> bool:
    """Whether the times ``t`` are finite and increase from ``last`` without a step
    beyond :data:`GAP_LIMIT` (the first step only counts after a finite ``last``)."""
    if t.size <= _SHORT:
        previous = last
        for x in t.tolist():
            step = x - previous
            if not (step > 0 and math.isfinite(x)):
                return False
            if step > GAP_LIMIT and math.isfinite(previous):
                return False
            previous = x
        return True
    with np.errstate(invalid="ignore"):
        steps = np.diff(t)
        return bool(np.isfinite(t).all() and (steps > 0).all()
                    and not (steps > GAP_LIMIT).any()
                    and t[0] - last > 0
                    and not (math.isfinite(last) and t[0] - last > GAP_LIMIT))


class _Buffer:
    """The buffered samples: one row per channel of a 2-D array, filled in place.

    A block is copied into the free columns after the samples held; dropping
    the oldest samples moves only where the samples start. The array is
    replaced (never written over where samples were) when it is full, so the
    views :meth:`data` gave stay as they were.
    """

    def __init__(self) -> None:
        self.names: tuple[str, ...] = ()
        self._store = np.zeros((0, 0))
        self._lo = 0  # first sample held
        self.size = 0  # samples held

    def __bool__(self) -> bool:
        return bool(self.names)

    def __iter__(self) -> Any:
        return iter(self.names)

    def append(self, names: Sequence[str], columns: Sequence[np.ndarray]) -> None:
        """Add samples of the channels ``names`` (all the same length)."""
        if not self.names:
            self.names = tuple(names)
            index: Sequence[int] = range(len(names))
        else:
            where = {name: i for i, name in enumerate(self.names)}
            index = [where[name] for name in names]
        k = int(columns[0].size) if columns else 0
        end = self._lo + self.size + k
        if end > self._store.shape[1] or self._store.shape[0] != len(self.names):
            store = np.empty((len(self.names), max(2 * (self.size + k), 4096)))
            if self.size:
                store[:, : self.size] = self._store[:, self._lo : self._lo + self.size]
            self._store, self._lo = store, 0
            end = self.size + k
        at = self._lo + self.size
        for i, column in zip(index, columns, strict=True):
            self._store[i, at:end] = column
        self.size += k

    def data(self) -> dict[str, np.ndarray]:
        """Each channel's samples held (views, not to be written to)."""
        hi = self._lo + self.size
        return {name: self._store[i, self._lo : hi] for i, name in enumerate(self.names)}

    def drop(self, i: int) -> None:
        """Forget the first ``i`` samples."""
        i = min(i, self.size)
        self._lo += i
        self.size -= i


class RevolutionStream:
    """Revolutions from a stream of samples: the buffering and segmentation.

    What is done with each complete revolution is :meth:`_emit`'s:
    :class:`StreamingEstimator` turns it into a row of estimates,
    :class:`smarttire.packet.SensorNode` into a radio packet.

    Parameters
    ----------
    sample_rate : float
        [Hz] of the acceleration channels.
    metadata : mapping, optional
        As a recording's: ``tire``, ``sensor`` (its ``range`` [g] for the
        saturation flag), constants such as ``pressure`` [kPa] when the
        frames carry none.
    lateral : bool
        Whether frames carry ``acc_lateral`` (without it, no slip angle).

    Attributes
    ----------
    messages : list of str
        What was wrong with the input since the last :meth:`pop_messages`
        (frames back in time, NaN time stamps): the frame is dropped, the
        stream goes on, and the revolution around it is flagged (a dropped
        frame leaves a gap). A step forward in time beyond
        :data:`GAP_LIMIT` is a gap: the revolutions before it are reported
        and the segmentation starts anew after it; so is a step back beyond
        it followed by frames that go on from there (a clock reset, also
        given as a ``clock_reset`` status line). A single frame whose time
        jumps ahead or back (one bad time stamp) is dropped: the frame after
        a jump decides which it was.
    n_revolutions : int
        Revolutions reported so far.
    """

    def __init__(
        self,
        sample_rate: float,
        metadata: Mapping[str, Any] | None = None,
        lateral: bool = True,
    ) -> None:
        if not (isinstance(sample_rate, int | float) and sample_rate > 0):
            raise ValueError(f"sample_rate must be a positive number, not {sample_rate!r}")
        self.sample_rate = float(sample_rate)
        self.metadata = dict(metadata or {})
        self.lateral = lateral
        self.channels = ["time", "acc_radial", "acc_tangential"]
        if lateral:
            self.channels.append("acc_lateral")
        self.reset()

    # -- state ------------------------------------------------------------------
    def reset(self) -> RevolutionStream:
        """Forget everything: an empty buffer (and, in subclasses, fresh trackers)."""
        self._buffer = _Buffer()
        # The metadata as given and as checked; None: the next buffer is
        # checked whole (see _recording).
        self._checked_metadata: tuple[dict[str, Any], dict[str, Any]] | None = None
        self._frames: list[tuple[float, ...]] = []  # push_frame's, not yet in _buffer
        self._frame_names: tuple[str, ...] = ()
        self._last_time = -math.inf
        self._last_centre = -math.inf
        self._periods: list[float] = []
        self._next_check = -math.inf
        self._last_processed = -math.inf
        self._level = math.nan
        self._prev_radial = math.nan
        self._held: dict[str, np.ndarray] | None = None  # the frame after a jump
        self.n_revolutions = 0
        self.messages: list[str] = []
        #: Status lines (``{"status": "no_patch", ...}``) since the last :meth:`pop_status`.
        self.status: list[dict[str, Any]] = []
        self._no_patch_since = math.nan
        self._next_status = math.nan
        self._last_noise = -math.inf
        self._quiet_since = math.nan  # the last revolution reported, or the segment's start
        self._next_quiet = -math.inf
        #: Whether a radial axis read the other way round was said (once a
        #: stream, not kept in the state: a resumed stream may say it again).
        self._sign_told = False
        #: Work done (counted, for the bound on it): samples segmented, and
        #: checks that found no plausible patch.
        self.n_segmented = 0
        self.n_implausible = 0
        return self

    def pop_status(self) -> list[dict[str, Any]]:
        """The status lines since the last call (each a JSON-ready dict)."""
        out, self.status = self.status, []
        return out

    def _plausible(self, time: np.ndarray, recent: np.ndarray,
                   level: float | None = None, n: int | None = None) -> bool:
        """Can the last level block hold a contact patch? (O(block), no segmentation.)

        A patch is the radial reading dipping from its level ``v²/R`` to about
        0; when the level (the median) is not above :data:`PLAUSIBLE_SNR`
        times the noise (σ of the sample-to-sample steps, from their median
        absolute deviation), the half-level crossings are noise, so there is
        nothing to segment. While so, a ``no_patch`` status line is given
        each :data:`STATUS_INTERVAL` of signal. A reading that is one value
        throughout (stuck, saturated) or mostly NaN or infinite holds no patch
        either. ``recent`` holds the finite radial readings of the last block
        (:func:`_last_block`), ``level`` their median, ``n`` the block's
        readings.
        """
        if _plausible_finite(recent, level, n) is not False:
            return True
        now = float(time[-1])
        self._last_noise = self._quiet_since = now
        if not math.isfinite(self._no_patch_since):
            self._no_patch_since, self._next_status = now, now + STATUS_INTERVAL
        if now >= self._next_status:
            if level is None:
                level = float(np.median(recent)) if recent.size else math.nan
            self.status.append({"status": "no_patch", "time": now,
                                "seconds": round(now - self._no_patch_since, 6),
                                "revolutions": self.n_revolutions,
                                "radial_level": level if math.isfinite(level) else None})
            self._next_status = now + STATUS_INTERVAL
            note = radial_sign_note(level)
            if note and not self._sign_told:
                self._sign_told = True
                self.messages.append("no contact patch: the radial level is below 0" + note)
        self.n_implausible += 1
        return False

    def get_state(self) -> dict[str, Any]:
        """The whole state as a JSON-ready object (buffer, trackers, counters)."""
        data = self._data()

        def num(x: float) -> float | None:
            return None if not math.isfinite(x) else x

        return {
            "format": STATE_FORMAT,
            "version": 1,
            "sample_rate": self.sample_rate,
            "buffer": {k: [None if not np.isfinite(v) else float(v) for v in data[k]]
                       for k in data},
            "last_time": num(self._last_time),
            "last_centre": num(self._last_centre),
            "periods": [num(p) for p in self._periods],
            "next_check": num(self._next_check),
            "last_processed": num(self._last_processed),
            "level": num(self._level),
            "no_patch_since": num(self._no_patch_since),
            "next_status": num(self._next_status),
            "last_noise": num(self._last_noise),
            "quiet_since": num(self._quiet_since),
            "next_quiet": num(self._next_quiet),
            "prev_radial": num(self._prev_radial),
            "held": None if self._held is None else {
                k: [None if not np.isfinite(v) else float(v) for v in values]
                for k, values in self._held.items()},
            "n_revolutions": self.n_revolutions,
        }

    def set_state(self, state: Mapping[str, Any]) -> RevolutionStream:
        """Resume from :meth:`get_state` (of an estimator with the same model)."""
        if state.get("format") != STATE_FORMAT or state.get("version") != 1:
            raise DataError("not a smarttire stream state (format or version)")
        if float(state["sample_rate"]) != self.sample_rate:
            raise DataError(
                f"the state is of a {state['sample_rate']} Hz stream, this one is "
                f"{self.sample_rate} Hz"
            )

        def num(x: Any, default: float) -> float:
            return default if x is None else float(x)

        self.reset()
        buffer = state["buffer"]
        if buffer and len(buffer.get("time", [])):
            self._buffer.append(
                list(buffer),
                [np.array([np.nan if v is None else v for v in values], dtype=np.float64)
                 for values in buffer.values()],
            )
        self._last_time = num(state["last_time"], -math.inf)
        self._last_centre = num(state["last_centre"], -math.inf)
        self._periods = [num(p, math.nan) for p in state["periods"]]
        self._next_check = num(state["next_check"], -math.inf)
        self._last_processed = num(state["last_processed"], -math.inf)
        self._level = num(state["level"], math.nan)
        self._no_patch_since = num(state.get("no_patch_since"), math.nan)
        self._next_status = num(state.get("next_status"), math.nan)
        self._last_noise = num(state.get("last_noise"), -math.inf)
        self._quiet_since = num(state.get("quiet_since"), math.nan)
        self._next_quiet = num(state.get("next_quiet"), -math.inf)
        self._prev_radial = num(state["prev_radial"], math.nan)
        held = state.get("held")  # the frame after a jump, if one waits (not in older states)
        if held:
            self._held = {k: np.array([np.nan if v is None else v for v in values],
                                      dtype=np.float64) for k, values in held.items()}
        self.n_revolutions = int(state["n_revolutions"])
        return self

    def pop_messages(self) -> list[str]:
        """The input problems noted since the last call (and forget them)."""
        out, self.messages = self.messages, []
        return out

    # -- input ------------------------------------------------------------------
    def _as_columns(self, block: Any) -> dict[str, np.ndarray]:
        if isinstance(block, Recording):
            block = block.channels
        if isinstance(block, Mapping):
            cols = {str(k): _as_column(v) for k, v in block.items()}
        else:
            arr = np.asarray(block, dtype=np.float64)
            if arr.ndim == 1:
                arr = arr[None, :]
            if arr.ndim != 2 or arr.shape[1] > len(FRAME_CHANNELS):
                raise DataError(
                    f"a block is a mapping of channels or an array of frames with up to "
                    f"{len(FRAME_CHANNELS)} columns ({', '.join(FRAME_CHANNELS)})"
                )
            names = list(self.channels)
            if arr.shape[1] > len(names):
                names.append("pressure")
            if arr.shape[1] != len(names):
                raise DataError(
                    f"a frame has {arr.shape[1]} values; this stream expects "
                    f"{', '.join(self.channels)} (and optionally pressure)"
                )
            cols = {name: arr[:, i] for i, name in enumerate(names)}
        missing = [c for c in self.channels if c not in cols]
        if missing:
            raise DataError(f"a block lacks {', '.join(missing)}")
        n = cols["time"].size
        for name, col in cols.items():
            if name not in CHANNEL_UNITS and name not in WINDOW_CHANNELS:
                raise DataError(f"unknown channel {name!r} in a block")
            if col.size != n:
                raise DataError(f"channel {name!r} has {col.size} values, time has {n}")
        if "pressure" not in cols and "pressure" not in self.metadata:
            raise DataError("no pressure: give it in the frames or as metadata constant")
        return cols

    def _accept(
        self, cols: dict[str, np.ndarray]
    ) -> list[tuple[dict[str, np.ndarray], bool]]:
        """The frames to keep, in pieces, each with whether a gap comes before it.

        Drops frames whose time is NaN or not after the last one, and a single
        frame whose time jumps away and comes back; says so in
        :attr:`messages`. A frame after a jump beyond :data:`GAP_LIMIT`, ahead
        or back, is held until the next frame tells whether the jump is a gap
        or a clock reset (time goes on from it) or one bad time stamp (time
        goes on from before it).
        """
        t = cols["time"]
        last = self._last_time
        if _in_order(t, last):
            return [(cols, False)]
        n = t.size
        keep = np.zeros(n, dtype=bool)
        gap = np.zeros(n, dtype=bool)
        n_nan = n_back = 0
        first_back: tuple[float, float] | None = None
        bad_jumps: list[float] = []  # a frame ahead, then time from before it
        bad_backs: list[float] = []  # a frame back, then time from after the last
        held: int | None = None
        for i, ti in enumerate(t.tolist()):
            if not math.isfinite(ti):
                n_nan += 1
                continue
            if held is not None:
                th = float(t[held])
                if th < ti <= th + GAP_LIMIT:  # time goes on after the jump: a gap
                    keep[held] = gap[held] = True
                    last, held = th, None
                elif ti > th or ti > last:  # the held frame was alone: one bad time stamp
                    (bad_jumps if th > last else bad_backs).append(th)
                    held = None
                # else: back in time from both; dropped below, the frame stays held
            if math.isfinite(last) and abs(ti - last) > GAP_LIMIT:
                held = i  # a gap ahead, a clock reset back, or one bad time stamp
                continue
            if ti <= last:
                n_back += 1
                if first_back is None:
                    first_back = (ti, last)
                continue
            keep[i] = True
            last = ti
        if held is not None:
            self._held = {k: v[held : held + 1] for k, v in cols.items()}
        if n_nan:
            self.messages.append(f"dropped {n_nan} frame(s) with a non-finite time")
        if first_back is not None:
            at, after = first_back
            self.messages.append(
                f"dropped {n_back} frame(s) whose time does not increase "
                f"(first at t={at:.6g} s, after t={after:.6g} s)"
            )
        if bad_jumps:
            self.messages.append(
                f"dropped {len(bad_jumps)} frame(s) whose time jumps ahead and back "
                f"(first at t={bad_jumps[0]:.6g} s): a bad time stamp"
            )
        if bad_backs:
            self.messages.append(
                f"dropped {len(bad_backs)} frame(s) whose time jumps back and ahead "
                f"(first at t={bad_backs[0]:.6g} s): a bad time stamp"
            )
        kept = np.flatnonzero(keep)
        if kept.size == 0:
            return []
        cuts = np.flatnonzero(gap[kept])
        bounds = [0, *[int(c) for c in cuts if c > 0], int(kept.size)]
        pieces = []
        for j in range(len(bounds) - 1):
            index = kept[bounds[j] : bounds[j + 1]]
            pieces.append(({k: v[index] for k, v in cols.items()}, bool(gap[index[0]])))
        return pieces

    def _restart_after_gap(self, t_next: float) -> list[dict[str, Any]]:
        """A gap (or a clock reset) before ``t_next`` [s]: report what the buffer
        completes, start anew.

        A clock reset (time going back by more than :data:`GAP_LIMIT` and on
        from there) is said in :attr:`messages` and as a status line
        ``{"status": "clock_reset", "time": t_next, "after": last time, ...}``;
        the time trackers start again on the new clock.
        """
        rows = self._process(final=True)
        if t_next < self._last_time:
            self.messages.append(
                f"clock reset: time goes back by {self._last_time - t_next:.6g} s (from "
                f"t={self._last_time:.6g} s to t={t_next:.6g} s); a new segment starts, "
                "the revolutions start anew after it"
            )
            self.status.append({"status": "clock_reset", "time": t_next,
                                "after": self._last_time, "revolutions": self.n_revolutions})
            self._last_centre = -math.inf
            self._no_patch_since = self._next_status = math.nan
            self._last_noise = -math.inf
            self._next_quiet = -math.inf
        else:
            self.messages.append(
                f"gap: time jumps forward by {t_next - self._last_time:.6g} s (from "
                f"t={self._last_time:.6g} s to t={t_next:.6g} s); the revolutions start anew "
                "after it"
            )
        self._quiet_since = math.nan
        self.reset_buffer()
        self._next_check = -math.inf
        self._last_processed = -math.inf
        self._level = math.nan
        self._prev_radial = math.nan
        return rows

    def push(self, block: Any) -> list[dict[str, Any]]:
        """Add a block of frames; return the revolutions it completed (maybe none).

        Parameters
        ----------
        block : mapping, array or Recording
            ``{"time": …, "acc_radial": …, "acc_tangential": …,
            "acc_lateral": …, "pressure": …}`` (arrays or scalars for one
            frame; any other channel of the contract, such as ``speed``, may
            come too, in every block alike), or an (n, k) array of frames in
            the order time, acc_radial, acc_tangential[, acc_lateral][,
            pressure], or a :class:`~smarttire.recording.Recording`.

        Returns
        -------
        list of dict
            One per completed revolution: the per-revolution table's columns.
        """
        self._move_frames()
        cols = self._as_columns(block)
        if self._held is not None:
            held, self._held = self._held, None
            if set(held) != set(cols):
                raise DataError(
                    f"a block has channels {', '.join(sorted(cols))}; the stream so far had "
                    f"{', '.join(sorted(held))}"
                )
            cols = {k: np.concatenate([held[k], v]) for k, v in cols.items()}
        rows: list[Any] = []
        for piece, after_gap in self._accept(cols):
            if after_gap:
                rows += self._restart_after_gap(float(piece["time"][0]))
            rows += self._push_accepted(piece)
        return rows

    def _push_accepted(self, cols: dict[str, np.ndarray]) -> list[Any]:
        """:meth:`push` for frames known to be in order and without a long gap."""
        n = cols["time"].size
        if n == 0:
            return []
        if self._buffer and set(cols) != set(self._buffer):
            raise DataError(
                f"a block has channels {', '.join(sorted(cols))}; the stream so far had "
                f"{', '.join(sorted(self._buffer))}"
            )
        self._buffer.append(list(cols), list(cols.values()))
        self._last_time = float(cols["time"][-1])
        if self._patch_end_in(cols["acc_radial"], cols["time"]):
            self._next_check = min(self._next_check, self._last_time + 2 * SMOOTHING)
        due = self._last_time >= self._next_check or (
            self._last_time - self._last_processed >= FALLBACK_INTERVAL
        )
        return self._process(final=False) if due else []

    def push_frame(self, values: Any, names: tuple[str, ...] | None = None) -> list[dict[str, Any]]:
        """One frame, the cheap way: what :meth:`push` does, without numpy per frame.

        Parameters
        ----------
        values : sequence of float
            One frame in the order ``names`` (default: time, acc_radial,
            acc_tangential[, acc_lateral][, pressure], as for an array block).
        names : tuple of str, optional
            The channel of each value.
        """
        if names is None:
            names = tuple(self.channels)
            if len(values) == len(names) + 1:
                names = (*names, "pressure")
        if len(values) != len(names):
            raise DataError(
                f"a frame has {len(values)} values; this stream expects "
                f"{', '.join(self.channels)} (and optionally pressure)"
            )
        if self._frames and names != self._frame_names:
            self._move_frames()
        t = float(values[0])
        if self._held is not None or (
            math.isfinite(t) and math.isfinite(self._last_time)
            and abs(t - self._last_time) > GAP_LIMIT
        ):  # a jump ahead or back: the block path decides (rare, so its cost does not matter)
            return self.push({name: [float(v)] for name, v in zip(names, values, strict=True)})
        if not math.isfinite(t):
            self.messages.append("dropped 1 frame(s) with a non-finite time")
            return []
        if t <= self._last_time:
            self.messages.append(
                f"dropped 1 frame(s) whose time does not increase "
                f"(first at t={t:.6g} s, after t={self._last_time:.6g} s)"
            )
            return []
        self._frame_names = names
        self._frames.append(tuple(float(v) for v in values))
        self._last_time = t
        radial = float(values[1])
        if math.isfinite(self._level):
            threshold = DIP_THRESHOLD * self._level
            if self._prev_radial < threshold <= radial:
                self._next_check = min(self._next_check, t + 2 * SMOOTHING)
        self._prev_radial = radial
        due = t >= self._next_check or t - self._last_processed >= FALLBACK_INTERVAL
        return self._process(final=False) if due else []

    def _move_frames(self) -> None:
        """Put the frames of :meth:`push_frame` into the buffer as arrays."""
        if not self._frames:
            return
        names = self._frame_names
        if self._buffer and set(names) != set(self._buffer):
            self._frames = []
            raise DataError(
                f"frames have channels {', '.join(sorted(names))}; the stream so far had "
                f"{', '.join(sorted(self._buffer))}"
            )
        if "pressure" not in names and "pressure" not in self.metadata:
            self._frames = []
            raise DataError("no pressure: give it in the frames or as metadata constant")
        columns = np.array(self._frames, dtype=np.float64).T
        self._buffer.append(names, list(columns))
        self._frames = []

    def flush(self) -> list[dict[str, Any]]:
        """End of input: report every revolution the buffered samples complete."""
        rows: list[Any] = []
        if self._held is not None:  # a jump at the very end: the last frame is after a gap
            held, self._held = self._held, None
            self._move_frames()
            rows += self._restart_after_gap(float(held["time"][0]))
            rows += self._push_accepted(held)
        return rows + self._process(final=True)

    def _patch_end_in(self, radial: np.ndarray, time: np.ndarray) -> bool:
        """Does this block hold the radial reading climbing back through half its level?"""
        if not math.isfinite(self._level):
            return False
        threshold = DIP_THRESHOLD * self._level
        previous, self._prev_radial = self._prev_radial, float(radial[-1])
        if radial.size <= _SHORT:  # a few frames: a loop costs less than numpy's calls
            for x in radial.tolist():
                if previous < threshold <= x:
                    return True
                previous = x
            return False
        if previous < threshold <= radial[0]:
            return True
        with np.errstate(invalid="ignore"):
            return bool(np.any((radial[:-1] < threshold) & (radial[1:] >= threshold)))

    # -- processing -------------------------------------------------------------
    def _data(self) -> dict[str, np.ndarray]:
        self._move_frames()
        return self._buffer.data()

    def _process(self, final: bool) -> list[dict[str, Any]]:
        data = self._data()
        if not data or data["time"].size < 3:
            return []
        time = data["time"]
        self._last_processed = self._last_time
        self._next_check = math.inf
        # The radial level of the last block: for the plausibility check, and
        # for the next trigger.
        recent, n_recent = _last_block(time, data["acc_radial"])
        level = median_1d(recent) if recent.size else math.nan
        if not self._plausible(time, recent, level if recent.size else None, n_recent):
            # Bounded cost on noise: no segmentation, no trigger until the next
            # fallback check (the level is unknown), the buffer trimmed.
            self._level = math.nan
            self._trim(time)
            if final:
                self.reset_buffer()
            return []
        if math.isfinite(self._no_patch_since):
            # Plausible again after noise: the noise before is nothing to segment.
            self._trim_before(_end_of_noise(time, data["acc_radial"], self._last_noise))
            data = self._data()
            time = data["time"]
            self._no_patch_since = math.nan
            if time.size < 3:
                return []
            recent, n_recent = _last_block(time, data["acc_radial"])
            level = median_1d(recent) if recent.size else math.nan
        self.n_segmented += time.size
        despiked = despike_recording(self._recording(data))
        recording, spikes = despiked.recording, despiked.spikes
        revs = segment_revolutions(
            time, recording.acc_radial, recording.acc_tangential, self.sample_rate
        )
        horizon = math.inf if final else level_horizon(time, self.sample_rate)
        new = (revs.centre > self._last_centre + 0.5 / self.sample_rate) & (
            revs.next_end < horizon
        )
        # A revolution seen but not complete yet: come back the moment it is.
        pending = (revs.centre > self._last_centre + 0.5 / self.sample_rate) & ~new
        if pending.any():
            self._next_check = float(revs.next_end[pending].min()) + 2 * SMOOTHING + (
                1.0 / self.sample_rate
            )
        rows: list[Any] = []
        if new.any():
            chosen = revs.subset(new)
            history = np.array(self._periods[-PERIOD_HISTORY:], dtype=np.float64)
            rows = self._emit(recording, chosen, history, spikes)
            self.n_revolutions += chosen.n_revolutions
            self._periods.extend(
                float(p) for p in np.where(chosen.spans_gap, np.nan, chosen.period)
            )
            del self._periods[:-PERIOD_HISTORY]
            self._last_centre = float(chosen.centre[-1])
        self._quiet(time, rows, level)
        # The radial level for the next trigger: the median of the last block.
        if recent.size:
            self._level = level
        self._trim(time)
        if final:
            self.reset_buffer()
        return rows

    def _quiet(self, time: np.ndarray, rows: list[Any], level: float) -> None:
        """The ``no_patch`` status of a signal that looked as if it could hold a
        patch: each :data:`STATUS_INTERVAL` once :data:`QUIET_LIMIT` of it has
        passed without a revolution (since the last one, or the start)."""
        now = float(time[-1])
        if rows or not math.isfinite(self._quiet_since):
            self._quiet_since = now if rows else float(time[0])
            return
        if now - self._quiet_since >= QUIET_LIMIT and now >= self._next_quiet:
            self.status.append({"status": "no_patch", "time": now,
                                "seconds": round(now - self._quiet_since, 6),
                                "revolutions": self.n_revolutions,
                                "radial_level": level if math.isfinite(level) else None})
            self._next_quiet = now + STATUS_INTERVAL

    def _recording(self, data: dict[str, np.ndarray]) -> Recording:
        """The buffer as a :class:`Recording`, without checking it again.

        The frames were checked on the way in (times finite and increasing,
        one length); the columns are put in the contract's order, as the
        constructor does, and the metadata is checked (and normalised) as
        the constructor does, once: again only when it has changed.
        """
        if self._checked_metadata is None or self.metadata != self._checked_metadata[0]:
            checked = Recording(data, self.sample_rate, self.metadata).metadata
            self._checked_metadata = (copy.deepcopy(self.metadata), checked)
        order = [n for n in CHANNEL_UNITS if n in data] + [
            n for n in data if n not in CHANNEL_UNITS]
        return Recording._validated({n: data[n] for n in order}, self.sample_rate,
                                    self._checked_metadata[1])

    def _emit(
        self,
        recording: Recording,
        revs: Any,
        period_history: np.ndarray,
        spikes: Mapping[str, np.ndarray],
    ) -> list[Any]:
        """What to give for the complete revolutions ``revs`` of the (despiked) buffer."""
        raise NotImplementedError

    def reset_buffer(self) -> None:
        """Empty the buffer (after the end of input, or a gap), keeping the trackers."""
        self._buffer = _Buffer()
        self._frames = []

    def _trim_before(self, t: float) -> None:
        """Drop the buffered samples before time ``t`` [s]."""
        data = self._data()
        i = int(np.searchsorted(data["time"], t, side="left")) if data else 0
        if i > 0:
            self._buffer.drop(i)

    def _trim(self, time: np.ndarray) -> None:
        """Keep two level blocks before the last reported patch, at most BUFFER_CAP."""
        keep_from = -math.inf
        if math.isfinite(self._last_centre):
            keep_from = (math.floor((self._last_centre - LEVEL_BLOCK) / LEVEL_BLOCK) - 1) * (
                LEVEL_BLOCK
            )
        cap = (math.floor((time[-1] - BUFFER_CAP) / LEVEL_BLOCK)) * LEVEL_BLOCK
        keep_from = max(keep_from, cap)
        # Cut on a level block boundary (the blocks are aligned on time 0).
        i = int(np.searchsorted(time, keep_from, side="left"))
        if i > 0:
            self._buffer.drop(i)

    @property
    def n_buffered(self) -> int:
        """Samples held in the buffer now."""
        return self._buffer.size + len(self._frames)


class StreamingEstimator(RevolutionStream):
    """Per-revolution estimates from a stream of samples.

    Parameters
    ----------
    model : CalibratedModel
    sample_rate : float
        [Hz] of the acceleration channels.
    metadata : mapping, optional
        As a recording's: ``tire``, ``sensor`` (its ``range`` [g] for the
        saturation flag), constants such as ``pressure`` [kPa] when the
        frames carry none.
    lateral : bool
        Whether frames carry ``acc_lateral`` (without it, no slip angle).

    Examples
    --------
    ``rows = estimator.push(block)`` as blocks arrive, ``estimator.flush()``
    at the end; each row has the per-revolution table's columns.
    """

    def __init__(
        self,
        model: CalibratedModel,
        sample_rate: float,
        metadata: Mapping[str, Any] | None = None,
        lateral: bool = True,
    ) -> None:
        self.model = model
        self._estimator = ModelRunner(model)
        super().__init__(sample_rate, metadata, lateral)

    def reset(self) -> StreamingEstimator:
        """Forget everything: an empty buffer and fresh trackers."""
        self._estimator.reset()
        super().reset()
        return self

    def input_warnings(self) -> list[str]:
        """Inputs missing so far where a chosen method needs them
        (:meth:`ModelRunner.input_warnings`)."""
        return self._estimator.input_warnings()

    def get_state(self) -> dict[str, Any]:
        """The whole state as a JSON-ready object (buffer, trackers, counters)."""
        return {**super().get_state(), "estimator": self._estimator.get_state()}

    def set_state(self, state: Mapping[str, Any]) -> StreamingEstimator:
        """Resume from :meth:`get_state` (of an estimator with the same model)."""
        super().set_state(state)
        self._estimator.set_state(state["estimator"])
        return self

    def _emit(
        self,
        recording: Recording,
        revs: Any,
        period_history: np.ndarray,
        spikes: Mapping[str, np.ndarray],
    ) -> list[dict[str, Any]]:
        data = front_end(
            recording, self.model.features, self.model.window, self.model.rolling_circumference,
            revs=revs, period_history=period_history, spikes=spikes,
            window_channels=self._estimator.window_channels,
        )
        had_pressure = self._estimator.n_no_pressure == 0
        columns = self._estimator.process(data, self.lateral)
        if had_pressure and self._estimator.n_no_pressure:  # once: the flag says the rest
            self.messages += self._estimator.input_warnings()
        columns["revolution"] = np.arange(self.n_revolutions,
                                          self.n_revolutions + revs.n_revolutions)
        return _rows(columns)


def _rows(columns: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Columns as a list of row dicts of plain Python values (NaN stays NaN)."""
    names = list(columns)
    values: list[list[Any]] = []
    for name in names:
        col = columns[name]
        if name == "revolution":
            values.append([int(v) for v in col])
        elif name == "flags":
            values.append([str(v) for v in col])
        else:
            values.append(np.asarray(col, dtype=np.float64).tolist())
    return [dict(zip(names, row, strict=True)) for row in zip(*values, strict=True)]


# -- the `smarttire stream` loop ---------------------------------------------------


#: Characters of a bad line quoted in a message.
QUOTE_CHARS = 60
#: Bytes of an over-long line read at a time while it is skipped.
_SKIP_CHUNK = 1 << 16


def _quote(text: str) -> str:
    """``text`` for a message: at most :data:`QUOTE_CHARS` characters of it, quoted."""
    if len(text) <= QUOTE_CHARS:
        return repr(text)
    return repr(text[:QUOTE_CHARS]) + f"... ({len(text)} characters)"


class CsvFrames:
    """Frames from CSV text: ``time,acc_radial,acc_tangential[,acc_lateral][,pressure]``.

    A first line that is not numbers is a header: its names choose the
    columns of ``channels``, in any order, the others being left out (a CSV
    written by ``smarttire convert`` or ``smarttire simulate`` pipes in as it
    is, and every channel of ``channels`` it has is read). Without a header
    the values are taken in the order of ``channels``, their number being
    one of ``n_values``. A UTF-8 byte order mark before the first line is
    ignored, as the batch CSV reader ignores it.

    A line that does not parse, has another number of values than the
    header (or the first frame), or is longer than :data:`MAX_LINE_BYTES`
    (skipped in chunks, never read whole) is a malformed frame: it is
    skipped and counted, the first of each kind is said in ``messages``, and
    :meth:`summary` gives the count; the stream goes on.

    Parameters
    ----------
    source : binary stream or iterable of str
        Bytes read line by line with a bounded ``readline`` (standard
        input's ``buffer``), or lines of text.
    n_values : tuple of int
        Values a frame without a header may have (time included).
    messages : list of str
        Where the warnings go.
    channels : sequence of str
        The channel of each value, in the order wanted.
    optional : collection of str
        Channels of ``channels`` a header may lack.
    channel_map : ChannelMap, optional
        Which column holds each channel (its ``source``, a header's name or,
        without a header, the channel's own), in what unit, scaled and
        offset, as :mod:`smarttire.io.channel_map` says for a file; the
        channels it does not name are taken by their own names only with
        ``keep_unmapped``.

    Attributes
    ----------
    names : tuple of str
        The channel of each value of the frames yielded (known once the
        header or the first frame is read).
    n_malformed : int
        Malformed frames skipped so far.

    Examples
    --------
    >>> messages = []
    >>> lines = ["time,acc_radial,acc_tangential,speed\\n", "0,1,2,3\\n", "1,2\\n", "2,3,4,5\\n"]
    >>> frames = CsvFrames(lines, (4,), messages, ["time", "acc_radial", "acc_tangential",
    ...                                            "speed"], optional=("speed",))
    >>> list(frames), frames.names, frames.summary()
    ([[0.0, 1.0, 2.0, 3.0], [2.0, 3.0, 4.0, 5.0]], ('time', 'acc_radial', 'acc_tangential', \
'speed'), ['1 malformed frame(s) skipped (first at line 3: 2 values, 4 expected)'])
    """

    def __init__(self, source: Any, n_values: tuple[int, ...], messages: list[str],
                 channels: Sequence[str], optional: Sequence[str] = ("pressure",),
                 channel_map: Any = None) -> None:
        self.source = source
        self.channel_map = channel_map
        # (gain, offset) of each value yielded, from the channel map's scale,
        # offset and unit; None: the values as they are
        self._linear: list[tuple[float, float]] | None = None
        self._linear_of: dict[str, tuple[float, float]] = {}
        self.n_values = n_values
        self.messages = messages
        self.channels = tuple(channels)
        self.optional = tuple(optional)
        self.names: tuple[str, ...] = ()
        self.n_malformed = 0
        self._first: str | None = None
        self._kinds: set[str] = set()

    def _lines(self) -> Any:
        """(line number, text) of each line; text None for a line over the cap."""
        binary = hasattr(self.source, "readline") and isinstance(self.source.read(0), bytes)
        if not binary:
            for number, line in enumerate(self.source, start=1):
                text = line.decode("utf-8", "replace") if isinstance(line, bytes) else line
                yield number, (None if len(text) > MAX_LINE_BYTES else text)
            return
        read = self.source.readline
        number = 0
        while True:
            line = read(MAX_LINE_BYTES + 1)
            if not line:
                return
            number += 1
            if len(line) > MAX_LINE_BYTES and not line.endswith(b"\n"):
                while True:  # the rest of the line, a chunk at a time, unkept
                    rest = read(_SKIP_CHUNK)
                    if not rest or rest.endswith(b"\n"):
                        break
                yield number, None
                continue
            yield number, line.decode("utf-8", "replace")

    def _malformed(self, number: int, kind: str, what: str) -> None:
        self.n_malformed += 1
        if self._first is None:
            self._first = f"line {number}: {what}"
        if kind not in self._kinds:  # the first of each kind is said as it comes
            self._kinds.add(kind)
            self.messages.append(f"line {number}: {what}: skipped (malformed frames are "
                                 "counted; the count is given at the end)")

    def summary(self) -> list[str]:
        """One line: how many malformed frames were skipped (none if none were)."""
        if not self.n_malformed:
            return []
        return [f"{self.n_malformed} malformed frame(s) skipped (first at {self._first})"]

    def __iter__(self) -> Any:
        columns: list[int] | None = None
        width = 0
        first = True
        for number, line in self._lines():
            if line is None:
                self._malformed(number, "long", f"longer than {MAX_LINE_BYTES} bytes")
                continue
            if number == 1 and line.startswith("\ufeff"):
                line = line[1:]
            text = line.strip()
            if not text or text.startswith("#"):
                continue
            parts = text.split(",")
            try:
                values = [float(p) for p in parts]
            except ValueError:
                if first:
                    first = False
                    columns, width = self._header(parts), len(parts)
                    continue
                self._malformed(number, "text", f"not a frame of numbers: {_quote(text)}")
                continue
            if first:
                first = False
                if len(values) not in self.n_values:
                    self._malformed(number, "count", f"{len(values)} values, "
                                    f"{' or '.join(map(str, self.n_values))} expected")
                    first = True  # the width is the first good frame's
                    continue
                width = len(values)
                self.names = self.channels[:width]
                if self.channel_map is not None:  # the map's sources are the channels' names
                    columns = self._header(list(self.names))
            if len(values) != width:
                self._malformed(number, "count", f"{len(values)} values, {width} expected")
                continue
            if columns is None:
                yield values
            elif self._linear is None:
                yield [values[i] for i in columns]
            else:
                yield [values[i] * a + b
                       for i, (a, b) in zip(columns, self._linear, strict=True)]

    def _header(self, names: list[str]) -> list[int]:
        """Index in a header line of each of :attr:`channels` it has (the optional
        ones may be absent); sets :attr:`names`."""
        header = [name.strip().strip('"').strip() for name in names]
        where = {name: i for i, name in reversed(list(enumerate(header)))}
        if self.channel_map is not None:
            where = self._mapped(where, header)
        missing = [c for c in self.channels if c not in where and c not in self.optional]
        if missing:
            hint = (" (give --no-lateral for frames without it)"
                    if missing == ["acc_lateral"] else "")
            raise DataError(
                f"the header line has no {', '.join(missing)}{hint}; it names "
                f"{_quote(', '.join(header))}",
                "stdin",
            )
        self.names = tuple(c for c in self.channels if c in where)
        if self._linear is not None:
            self._linear = [self._linear_of[c] for c in self.names]
        return [where[c] for c in self.names]

    def _mapped(self, where: dict[str, int], header: list[str]) -> dict[str, int]:
        """The column of each channel under :attr:`channel_map`, and its (gain,
        offset) in :attr:`_linear_of`."""
        from smarttire.io.channel_map import unit_conversion

        cmap = self.channel_map
        out: dict[str, int] = {}
        self._linear_of = {}
        for target, spec in cmap.channels.items():
            if spec.source not in where:
                raise DataError(f"channel map {cmap.name}: channel {target!r} is "
                                f"{spec.source!r}, which the header line does not name; it "
                                f"names {_quote(', '.join(header))}", "stdin")
            a, b = 1.0, 0.0
            if spec.unit and target in CHANNEL_UNITS:
                a, b = unit_conversion(spec.unit, CHANNEL_UNITS[target],
                                       f"channel {target!r} ({spec.source})")
            out[target] = where[spec.source]
            self._linear_of[target] = (a * spec.scale, a * spec.offset + b)
        if cmap.keep_unmapped:
            sources = {spec.source for spec in cmap.channels.values()}
            for name, i in where.items():
                if name not in out and name not in sources:
                    out[name] = i
                    self._linear_of[name] = (1.0, 0.0)
        self._linear = []  # filled once the names are known
        return out


def csv_frames(
    lines: Any,
    n_values: tuple[int, ...],
    messages: list[str],
    channels: Sequence[str] | None = None,
) -> CsvFrames:
    """:class:`CsvFrames` of ``lines`` (``channels`` by default time, the
    accelerations and pressure, as many as ``n_values`` allows)."""
    if channels is None:
        channels = FRAME_CHANNELS[: max(n_values)]
    return CsvFrames(lines, n_values, messages, channels)


def binary_frames(
    stream: Any, n_values: int, sample_rate: float, messages: list[str]
) -> Any:
    """Frames from raw little-endian float32 values, ``n_values`` per frame.

    The values are the accelerations (radial, tangential[, lateral]) and
    optionally pressure, without time: frame ``i`` is at ``i / sample_rate``
    (a sensor's sample counter). A stream that ends mid-frame is reported in
    ``messages`` and the partial frame dropped.

    Yields
    ------
    list of float
        time, then the values.
    """
    size = 4 * n_values
    index = 0
    pending = b""
    dt = 1.0 / sample_rate
    while True:
        chunk = stream.read1(65536) if hasattr(stream, "read1") else stream.read(65536)
        if not chunk:
            break
        data = pending + chunk
        n = len(data) // size
        frames = np.frombuffer(data[: n * size], dtype="<f4").reshape(n, n_values)
        pending = data[n * size :]
        with np.errstate(invalid="ignore"):  # a signalling NaN's bits (a flipped bit)
            rows = frames.astype(np.float64).tolist()
        for row in rows:
            yield [index * dt, *row]
            index += 1
    if pending:
        messages.append(
            f"the input ended in the middle of a frame ({len(pending)} of {size} bytes): "
            "dropped"
        )


def json_line(row: Mapping[str, Any]) -> str:
    """One revolution as a JSON line: strict JSON, NaN and ±inf as null (numpy values too)."""
    import json

    from smarttire.jsonsafe import json_safe

    return json.dumps(json_safe(row), separators=(",", ":"), allow_nan=False)


# -- frames in: the head, the sample rate, the time grid (`smarttire stream`) ----------
#
# What the command line used to do itself before the first frame reached the
# estimator: read ahead to learn the sample rate and whether the frames carry
# the pressure, and, since the batch readers put jittered time stamps back on
# their grid (smarttire.timebase), do the same one frame at a time.

#: Steps between the first frames' time stamps that give the sample rate (and
#: check a declared one): with ±0.4 sample of jitter, the rate over 512 steps is
#: good to 0.2 % (over 31 it was off by up to 3 %, beyond the 0.5 % tolerance).
HEAD_STEPS = 512
#: Frames read at most for them.
HEAD_FRAMES = 4096
#: Frames in a row on one line that make a time grid: with ±0.4 sample of jitter
#: its slope is then good to about 0.002 sample per sample (the batch readers'
#: shortest stretch, 17 frames, gives 0.01: off the grid within 50 frames).
GRID_FRAMES = 64
#: Largest relative difference of such a line's rate and the stream's: the
#: stream's rate is checked on the first frames; this only keeps a line that
#: is no grid (a few stamps of another clock) from being taken for one.
GRID_RATE_TOLERANCE = 0.02


class StampGrid:
    """Time stamps put back on their grid one frame at a time: the batch rules of
    :func:`smarttire.timebase.regularise` for a stream.

    A stamp within :data:`~smarttire.timebase.JITTER_TOLERANCE` (±0.45 sample)
    of the grid is put on it; within :data:`~smarttire.timebase.ON_GRID`
    (float rounding) it is left as it is, so stamps on a grid pass unchanged.
    The grid is the least-squares line of the stamps against their sample
    number since it was found, as the batch readers fit a line to a stretch
    (a line is only taken when its rate is within
    :data:`GRID_RATE_TOLERANCE` of ``sample_rate``; :class:`FrameReader`
    checks the stream's rate on its first frames).

    A grid is found on :data:`GRID_FRAMES` frames in a row that all lie on
    one, so the first frames, and those after a stamp off the grid, are held
    that long (6.4 ms at 10 kHz). Unlike the batch readers, which leave a
    whole stretch as it is when one stamp is off its line by more than the
    tolerance, only that stamp is left as it is here (a stream cannot take
    back what it gave). A stamp off the grid is held too, until the next ones
    tell what it was: the grid goes on (one bad stamp: it is passed on as it
    is, for the estimator to drop or take as a gap) or a new grid starts
    there (a gap, a clock restart); so is one more than :data:`GRID_FRAMES`
    samples ahead of the last. Non-finite stamps pass as they are, and
    a stamp at or before the last one's grid point is passed on no later
    than the last stamp given, so the estimator drops it as it did before.

    Parameters
    ----------
    sample_rate : float
        The declared (or inferred) rate [Hz].

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> grid = StampGrid(1e4)
    >>> out = []
    >>> for i in range(1000):
    ...     out += grid.push([(i + rng.uniform(-0.4, 0.4)) / 1e4, 1.0])
    >>> out += grid.flush()
    >>> off = np.array([frame[0] for frame in out]) * 1e4 - np.arange(1000)  # [samples]
    >>> round(float(np.abs(off[200:]).max()), 2), grid.n_snapped > 950
    (0.06, True)
    """

    def __init__(self, sample_rate: float) -> None:
        if not (math.isfinite(sample_rate) and sample_rate > 0):
            raise ValueError(f"sample_rate must be positive, not {sample_rate!r}")
        self.sample_rate = float(sample_rate)
        self.tolerance = JITTER_TOLERANCE
        self._on_grid = ON_GRID
        self._rate_tolerance = GRID_RATE_TOLERANCE
        self._window = GRID_FRAMES
        self._pending: list[list[float]] = []
        self._locked = False
        # the line t = t0 + a + b·k, k the sample number since t0 (running sums)
        self._t0 = self._a = self._b = math.nan
        self._n = 0
        self._mean_k = self._mean_u = self._ckk = self._cku = 0.0
        self._k_last = 0
        self._last_out = -math.inf
        #: Stamps put on the grid so far.
        self.n_snapped = 0
        #: Finite stamps passed on as they are because they were off the grid.
        self.n_off_grid = 0
        #: Largest distance of a stamp put on the grid from it [samples].
        self.max_scatter = 0.0

    # the running least-squares line
    def _add(self, k: float, u: float) -> None:
        self._n += 1
        dk = k - self._mean_k
        self._mean_k += dk / self._n
        du = u - self._mean_u
        self._mean_u += du / self._n
        self._ckk += dk * (k - self._mean_k)
        self._cku += dk * (u - self._mean_u)
        if self._ckk > 0:
            self._b = self._cku / self._ckk
            self._a = self._mean_u - self._b * self._mean_k

    def _residual(self, t: float) -> tuple[int, float]:
        """The grid point of ``t`` and its distance from it [samples]."""
        x = (t - self._t0 - self._a) / self._b
        k = round(x)
        return k, x - k

    def _emit(self, frame: list[float], k: int, residual: float,
              add: bool = True) -> list[float]:
        """``frame`` on the grid at sample ``k`` (and, with ``add``, in the line)."""
        t = frame[0]
        if add:
            self._add(float(k), t - self._t0)
        self._k_last = k
        if -self._on_grid <= residual <= self._on_grid:
            self._last_out = max(self._last_out, t)
            return frame
        snapped = self._t0 + self._a + self._b * k
        if not snapped > self._last_out:
            self._last_out = max(self._last_out, t)
            return frame
        self._last_out = snapped
        self.n_snapped += 1
        self.max_scatter = max(self.max_scatter, abs(residual))
        return [snapped, *frame[1:]]

    def _raw(self, frames: list[list[float]]) -> list[list[float]]:
        """``frames`` passed on as they are (held off the grid, or no grid found)."""
        self.n_off_grid += sum(1 for frame in frames if math.isfinite(frame[0]))
        return frames

    def _lock(self) -> list[list[float]] | None:
        """A grid on the last frames held, and those frames on it; None if they lie on none."""
        frames = self._pending[-self._window:]
        t = np.array([f[0] for f in frames], dtype=np.float64)
        if not np.isfinite(t).all():
            return None
        k = np.round((t - t[0]) * self.sample_rate)
        if not (np.diff(k) > 0).all():
            return None
        kc = k - k.mean()
        b = float(np.dot(kc, t - t.mean()) / np.dot(kc, kc))
        if not (b > 0 and abs(1.0 / (b * self.sample_rate) - 1.0) <= self._rate_tolerance):
            return None
        a = float(t.mean() - t[0] - b * k.mean())
        if float(np.max(np.abs(t - t[0] - a - b * k))) / b > self.tolerance:
            return None
        out = self._raw(self._pending[: -self._window])
        self._pending = []
        self._locked = True
        if t[0] < self._last_out - GAP_LIMIT:  # a clock reset: a grid on the new clock
            self._last_out = -math.inf
        self._t0 = float(t[0])
        self._n = 0
        self._mean_k = self._mean_u = self._ckk = self._cku = 0.0
        for kj, tj in zip(k.tolist(), t.tolist(), strict=True):
            self._add(kj, tj - self._t0)
        for frame, kj in zip(frames, k.tolist(), strict=True):
            residual = (frame[0] - self._t0 - self._a - self._b * kj) / self._b
            out.append(self._emit(frame, int(kj), residual, add=False))
        return out

    def push(self, frame: list[float]) -> list[list[float]]:
        """Take one frame (time first); return the frames now known, in order."""
        t = frame[0]
        if self._locked:
            if not math.isfinite(t):
                if not self._pending:
                    return [frame]
            else:
                k, residual = self._residual(t)
                step = k - self._k_last
                if -self.tolerance <= residual <= self.tolerance:
                    if 0 < step <= self._window:  # on the grid, after the last frame
                        out = self._raw(self._pending)
                        self._pending = []
                        return [*out, self._emit(frame, k, residual)]
                    if -self._window <= step <= 0 and not self._pending:  # at or before the last
                        return [frame if t <= self._last_out else [self._last_out, *frame[1:]]]
                    # far ahead or back: held until the next frames tell a gap or a
                    # clock reset from a bad stamp
                elif -0.5 < residual < 0.5 and step == 1:
                    # its grid point is plain, but it is further from it than the
                    # tolerance: left as it is, and in the line (leaving it out of
                    # the line would bias the line away from it)
                    out = self._raw([*self._pending, frame])
                    self._pending = []
                    self._add(float(k), t - self._t0)
                    self._k_last = k
                    self._last_out = max(self._last_out, t)
                    return out
        self._pending.append(frame)
        if len(self._pending) >= self._window:
            locked = self._lock()
            if locked is not None:
                return locked
            return self._raw([self._pending.pop(0)])
        return []

    def flush(self) -> list[list[float]]:
        """End of input: the frames still held, as they are."""
        out, self._pending = self._pending, []
        return self._raw(out)


class FrameReader:
    """The frames of ``smarttire stream``, ready for :meth:`StreamingEstimator.push_frame`.

    :meth:`start` reads the first frames ahead (up to :data:`HEAD_STEPS`
    usable time steps or :data:`HEAD_FRAMES` frames): they tell the sample
    rate when none is declared (:func:`smarttire.timebase.rate_from_steps`),
    check a declared one against the stamps (a warning beyond
    :data:`~smarttire.timebase.RATE_TOLERANCE`, 0.5 %), and tell how many
    values a frame has (:attr:`n_values`: whether the frames carry the
    pressure). Iterating then gives every frame, the first ones included,
    with jittered time stamps put back on their grid (:class:`StampGrid`,
    the batch readers' rules) unless ``stamped`` is false (frames whose time
    is their index over the rate, as binary frames are) or the stamps run at
    another rate than the declared one.

    Parameters
    ----------
    frames : iterable of list of float
        Frames, time first (e.g. :func:`csv_frames`, :func:`binary_frames`).
    sample_rate : float, optional
        The declared rate [Hz]; inferred from the first frames without it.
    stamped : bool
        Whether the time stamps are the logger's (checked and regularised).
    source : str
        What the frames are, for the errors.

    Attributes
    ----------
    sample_rate : float
        The declared or inferred rate [Hz] (after :meth:`start`).
    rate_inferred : bool
        Whether it was inferred.
    messages : list of str
        Warnings for the user (inferred rate, a rate mismatch, stamps left off
        the grid); :meth:`pop_messages` takes them.
    grid : StampGrid or None
        What puts the stamps on the grid (None when they are left as they are).

    Examples
    --------
    >>> frames = [[i / 1000.0, 900.0, 0.0, 0.0] for i in range(100)]
    >>> reader = FrameReader(frames).start()
    >>> reader.sample_rate, reader.n_values, len(list(reader))
    (1000.0, 4, 100)
    """

    def __init__(self, frames: Any, sample_rate: float | None = None, *,
                 stamped: bool = True, source: str = "stdin") -> None:
        self._frames = iter(frames)
        self.declared_rate = sample_rate
        self.stamped = stamped
        self.source = source
        self.sample_rate = math.nan if sample_rate is None else float(sample_rate)
        self.rate_inferred = False
        self.messages: list[str] = []
        self.head: list[list[float]] = []
        self.steps: list[float] = []
        self._stamps: list[float] = []  # the head's finite stamps that increase
        self.grid: StampGrid | None = None
        self._started = False

    def start(self) -> FrameReader:
        """Read the first frames; decide the sample rate and the time grid.

        Raises
        ------
        DataError
            Fewer than two frames, or no rate from time stamps that do not
            increase (naming :attr:`source`).
        """
        self._started = True
        self._read_head()
        if len(self.head) < 2:
            raise DataError("fewer than two frames on standard input (pipe the frames in: "
                            "`smarttire stream --help` shows their format)", self.source)
        mismatch = None
        if self.declared_rate is None:
            self.sample_rate = self._rate_from_steps()
            self.rate_inferred = True
            self.messages.append(
                f"{SAMPLE_RATE_INFERRED}: {self.sample_rate:.6g} Hz from the time steps of the "
                f"first {len(self.head)} frames (give --sample-rate to declare it)")
        elif self.stamped and (mismatch := self._head_mismatch()):
            self.messages.append(mismatch)
        if self.stamped and mismatch is None:
            self.grid = StampGrid(self.sample_rate)
        return self

    @property
    def n_values(self) -> int:
        """Values in the first frame, time included."""
        return len(self.head[0]) if self.head else 0

    def pop_messages(self) -> list[str]:
        """The warnings noted since the last call (and forget them)."""
        out, self.messages = self.messages, []
        return out

    def __iter__(self) -> Any:
        if not self._started:
            self.start()
        head, self.head = self.head, []
        grid = self.grid
        if grid is None:
            yield from head
            yield from self._frames
            return
        told = False
        for frames in (head, self._frames):
            for values in frames:
                yield from grid.push(values)
                if grid.n_snapped and not told:  # once, as the batch readers' history does
                    told = True
                    self.messages.append(
                        f"{REGULARISED}: they scatter around a {self.sample_rate:.6g} Hz grid "
                        f"(within {grid.tolerance} samples) and are put back on it, as the "
                        "batch readers do")
        yield from grid.flush()

    def _read_head(self) -> None:
        """The first frames, and the steps [s] between their time stamps that count.

        A step counts when both time stamps are finite and it is positive and
        no longer than the gap limit (:data:`GAP_LIMIT`): repeated, backward,
        NaN and jumping time stamps give no rate.
        """
        for values in self._frames:
            t = float(values[0])
            if self.head:
                step = t - float(self.head[-1][0])
                if math.isfinite(step) and 0.0 < step <= GAP_LIMIT:
                    self.steps.append(step)
            if math.isfinite(t) and (not self._stamps or t > self._stamps[-1]):
                self._stamps.append(t)
            self.head.append(values)
            if len(self.steps) >= HEAD_STEPS or len(self.head) >= HEAD_FRAMES:
                break

    def _head_mismatch(self) -> str | None:
        """One line when the first frames' stamps disagree with the declared rate
        (:func:`smarttire.timebase.rate_mismatch`: jitter cancels in its spans)."""
        return rate_mismatch(np.asarray(self._stamps), self.sample_rate)

    def _rate_from_steps(self) -> float:
        """The rate [Hz] of the first frames' steps (:func:`smarttire.timebase.rate_from_steps`),
        refined on their stamps' spans (:func:`smarttire.timebase.stamps_rate`) as the
        batch readers infer a rate."""
        rate = rate_from_steps(np.asarray(self.steps)) if self.steps else math.nan
        if not (math.isfinite(rate) and rate > 0):
            raise DataError(
                f"cannot infer the sample rate: the time stamps of the first {len(self.head)} "
                "frames do not increase (give --sample-rate)",
                self.source,
            )
        refined = stamps_rate(np.asarray(self._stamps), rate)
        if math.isfinite(refined) and abs(refined / rate - 1.0) < GRID_RATE_TOLERANCE:
            rate = float(f"{refined:.{INFERRED_RATE_DIGITS}g}")
        try:
            check_inferred_rate(rate, float(np.median(self.steps)), "give --sample-rate")
        except DataError as exc:
            raise exc.with_source(self.source) from None
        return rate
