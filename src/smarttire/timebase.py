"""What the time column means: one place that decides, for every reader and the stream.

A logger's time stamps can lie in three ways, and each is decided here:

- **No declared sample rate**: it is inferred from the median time step, and
  the processing history says so in one line (:func:`infer_sample_rate`).
- **Declared rate against the stamps**: when the median step differs from
  the declared rate by more than :data:`RATE_TOLERANCE` (0.5 %), a warning
  says by how much (:func:`rate_mismatch`); a clock 1 % slow raises the load
  error several-fold, a sidecar declaring twice the rate finds no revolution.
- **Jitter**: stamps that scatter around a regular grid by up to
  :data:`JITTER_TOLERANCE` (±0.45 sample) are put back on the grid
  (:func:`regularise`): the samples were taken on the grid, only their
  stamps scatter. Without that, a step of 1.6 samples is a gap to the
  segmentation and most revolutions are lost. Stamps that scatter more are
  left as they are, with a warning.

Jumps forward beyond the gap limit, and stamps that go back or are NaN, are
the segmentation's and the stream's to handle (a new segment; the frame
dropped with a warning).

The history entries that a user should see start with
:data:`SAMPLE_RATE_INFERRED` or :data:`TIME_NOTE`; :func:`time_warnings`
picks them out.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from smarttire.errors import DataError

__all__ = [
    "INFERRED_RATE_DIGITS",
    "INFERRED_RATE_RANGE",
    "JITTER_TOLERANCE",
    "RATE_TOLERANCE",
    "REGULARISED",
    "SAMPLE_RATE_INFERRED",
    "TIME_NOTE",
    "TimeCheck",
    "check_inferred_rate",
    "check_time",
    "infer_sample_rate",
    "median_rate",
    "rate_from_steps",
    "rate_mismatch",
    "regularise",
    "stamps_rate",
    "time_warnings",
]

#: Start of the processing-history entry of an inferred sample rate.
SAMPLE_RATE_INFERRED = "sample_rate inferred"
#: Start of the processing-history entries on what the time stamps did.
TIME_NOTE = "time stamps"
#: Significant digits of an inferred sample rate.
INFERRED_RATE_DIGITS = 9
#: Start of the history entry of stamps put back on the grid.
REGULARISED = f"{TIME_NOTE} regularised"
#: Largest relative difference of the declared rate and the stamps' median step.
RATE_TOLERANCE = 0.005
#: Largest scatter of a stamp around the grid that is put back on it [samples].
JITTER_TOLERANCE = 0.45
#: Scatter below which stamps are taken as on the grid (float rounding) [samples].
ON_GRID = 0.01
#: Steps of 0.5 to this many periods are regular (not a gap), for the stamps' rate.
GAP_STEPS = 1.5
#: Fewest time steps on which the stamps are judged (rate and jitter).
MIN_STEPS = 16
#: The sample rates [Hz] a recording's time steps may give (an in-tyre
#: accelerometer samples at kHz): outside, the time column is not in seconds.
INFERRED_RATE_RANGE = (1.0, 1e6)


def median_rate(time: np.ndarray) -> float:
    """1 / the median step of ``time`` [Hz] (NaN with fewer than two samples).

    >>> median_rate(np.arange(5) * 1e-4)
    10000.0
    """
    if time.size < 2:
        return float("nan")
    return float(1.0 / np.median(np.diff(time)))


def infer_sample_rate(time: np.ndarray, why: str) -> tuple[float, str]:
    """The sample rate [Hz] from the median time step, and the history note.

    Parameters
    ----------
    time : ndarray
        Validated sample times [s] (finite, strictly increasing).
    why : str
        Why the rate had to be inferred, for the history entry (e.g. "no
        sidecar run.json").

    Raises
    ------
    DataError
        With fewer than two samples, or when the rate is outside
        :data:`INFERRED_RATE_RANGE` (time steps of 1e-300 s, say).

    Examples
    --------
    >>> rate, note = infer_sample_rate(np.arange(10) * 1e-4, "no sidecar")
    >>> rate
    10000.0
    >>> note
    'sample_rate inferred: 10000 Hz from the median time step (no sidecar)'
    """
    if time.size < 2:
        raise DataError(
            f"cannot infer the sample rate from {time.size} sample; give it in the metadata"
            f" ({why})"
        )
    rate = median_rate(time)
    refined = stamps_rate(time, rate)  # the median step is fooled by jitter; the mean is not
    rate = float(f"{refined if np.isfinite(refined) else rate:.{INFERRED_RATE_DIGITS}g}")
    check_inferred_rate(rate, float(np.median(np.diff(time))),
                        f"give the sample rate in the metadata: {why}")
    note = f"{SAMPLE_RATE_INFERRED}: {rate:.{INFERRED_RATE_DIGITS}g} Hz from the median time step"
    return rate, f"{note} ({why})"


def check_inferred_rate(rate: float, step: float, hint: str) -> None:
    """Refuse a rate inferred from time steps outside :data:`INFERRED_RATE_RANGE`.

    Parameters
    ----------
    rate : float
        The inferred rate [Hz].
    step : float
        The median time step it came from [s], for the message.
    hint : str
        What to do instead, in parentheses at the end of the message.

    Raises
    ------
    DataError
        Saying the step, the rate and the range (time steps of 1e-300 s: a
        time column not in seconds, or not time at all).

    >>> check_inferred_rate(1e4, 1e-4, "give --sample-rate")
    >>> check_inferred_rate(1e300, 1e-300, "give --sample-rate")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    smarttire.errors.DataError: the time steps (median 1e-300 s) give ... Hz: is 'time' ...
    """
    low, high = INFERRED_RATE_RANGE
    if not low <= rate <= high:  # NaN too
        raise DataError(
            f"the time steps (median {step:.3g} s) give a sample rate of {rate:.3g} Hz, "
            f"outside {low:g} Hz .. {high:g} Hz: is 'time' in seconds? ({hint})")


def stamps_rate(time: np.ndarray, sample_rate: float,
                steps: np.ndarray | None = None) -> float:
    """The rate [Hz] the stamps run at, judged against ``sample_rate``.

    The stamps are cut at steps longer than a jittered step can be (1 + 2 ×
    :data:`JITTER_TOLERANCE` periods of ``sample_rate``); when the stretches
    hold at least half of all steps, the rate is their steps over their
    spans (jitter cancels in a span, not in a median: the median of steps
    alternating 0.7 and 1.3 periods is 1.3); else 1 / the median of all
    steps. NaN with fewer than :data:`MIN_STEPS` steps (too few to judge).
    ``steps`` is ``np.diff(time)`` when the caller has it already.

    >>> round(stamps_rate(np.r_[np.arange(40), 100 + np.arange(40)] / 9900.0, 1e4), 3)
    9900.0
    """
    steps = np.diff(time) if steps is None else steps
    if steps.size < MIN_STEPS or not sample_rate > 0:
        return float("nan")
    inside = steps <= (1.0 + 2.0 * JITTER_TOLERANCE) / sample_rate
    n_inside = int(np.count_nonzero(inside))
    if n_inside >= steps.size / 2:
        total = float(np.sum(steps)) if n_inside == steps.size else float(steps[inside].sum())
        return float(n_inside / total)
    return float(1.0 / np.median(steps))

def rate_from_steps(steps: np.ndarray) -> float:
    """Sample rate [Hz] from time steps [s]: 1 / the median step, refined by the
    mean of the steps within 0.5 to 1.5 of it (jitter cancels in the mean).
    NaN when no step is positive and finite.

    >>> rate_from_steps(np.array([0.7, 1.3] * 8) * 1e-4)
    10000.0
    """
    steps = np.asarray(steps, dtype=np.float64)
    steps = steps[np.isfinite(steps) & (steps > 0)]
    if steps.size == 0:
        return float("nan")
    median = float(np.median(steps))
    near = steps[(steps > 0.5 * median) & (steps <= GAP_STEPS * median)]
    return float(f"{1.0 / float(np.mean(near)):.{INFERRED_RATE_DIGITS}g}")


def rate_mismatch(time: np.ndarray, sample_rate: float,
                  tolerance: float = RATE_TOLERANCE, steps: np.ndarray | None = None,
                  ) -> str | None:
    """One line when the stamps' rate (:func:`stamps_rate`) is more than
    ``tolerance`` from ``sample_rate``, else None (``steps``: ``np.diff(time)``,
    when the caller has it).

    >>> rate_mismatch(np.arange(100) / 9900.0, 10000.0)[:60]
    'time stamps run at 9900 Hz, 1.0 % from the declared 10000 Hz'
    >>> rate_mismatch(np.arange(100) / 10000.0, 10000.0) is None
    True
    """
    stamps = stamps_rate(time, sample_rate, steps)
    if not np.isfinite(stamps):
        return None
    off = stamps / sample_rate - 1.0
    if abs(off) <= tolerance:
        return None
    percent = abs(off) * 100  # 1e+300 % from a declared rate of 1e-300 Hz, not 300 digits
    shown = f"{percent:.1f}" if percent < 1e6 else f"{percent:.2g}"
    return (f"{TIME_NOTE} run at {stamps:.6g} Hz, {shown} % from "
            f"the declared {sample_rate:.6g} Hz: check the logger clock or the declared "
            "sample_rate")


def _centred_index(n: int) -> np.ndarray:
    """The sample numbers 0 … n - 1 about their mean (exact: half-integers)."""
    kc = np.arange(n, dtype=np.float64)
    kc -= 0.5 * (n - 1)
    return kc


def _line_scatter(stretch: np.ndarray) -> tuple[float, float, float]:
    """Least-squares ``stretch ≈ mean + b·(k - k̄)`` against the sample number k,
    and the largest distance of a stamp from that line [s]: ``(mean, b,
    distance)``, with few full-length temporaries (the check runs on every
    block of every recording)."""
    n = stretch.size
    kc = _centred_index(n)
    mean = float(stretch.mean())
    centred = stretch - mean
    # Σ(k - k̄)(t - t̄) as a numpy sum, not np.dot: BLAS would wake its
    # threads for it, which costs milliseconds on a busy machine. Σ(k - k̄)²
    # in closed form: n(n² - 1)/12.
    residual = np.multiply(kc, centred)
    b = float(residual.sum()) / (n * (n * n - 1.0) / 12.0)
    np.multiply(kc, b, out=residual)
    np.subtract(centred, residual, out=residual)
    distance = max(float(residual.max()), -float(residual.min()))
    return mean, b, distance


def regularise(time: np.ndarray, sample_rate: float,
               tolerance: float = JITTER_TOLERANCE) -> tuple[np.ndarray, float]:
    """Stamps that scatter around a regular grid, put back on it.

    The stamps are cut into stretches at steps longer than a jittered step
    can be (1 + 2·``tolerance`` samples: a gap, after which the grid may
    restart at another phase). Each stretch of more than :data:`MIN_STEPS`
    steps is fitted by a least-squares line against its sample number;
    when no stamp is further than ``tolerance`` samples from its line, the
    stamps are replaced by the lines. Otherwise the time is returned as it
    is: a stamp is never moved by more than ``tolerance``, and a dropped
    frame that the jitter hides leaves its stretch as it is. Stamps whose
    rate is not the declared one (:func:`rate_mismatch`) have no grid to be
    put on, and are left as they are.

    Parameters
    ----------
    time : ndarray
        Strictly increasing sample times [s].
    sample_rate : float
        The declared rate [Hz].

    Returns
    -------
    time : ndarray
        On the grid, or ``time`` itself when it was on it already, or when it
        scatters beyond ``tolerance``.
    scatter : float
        The largest distance of a stamp from its line [samples].

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> t = (np.arange(1000) + rng.uniform(-0.4, 0.4, 1000)) / 1e4
    >>> fixed, scatter = regularise(t, 1e4)
    >>> bool(np.allclose(np.diff(fixed), 1e-4, rtol=1e-3)), round(scatter, 1)
    (True, 0.4)
    """
    return _regularise(time, sample_rate, np.diff(time), tolerance)


def _regularise(time: np.ndarray, sample_rate: float, steps: np.ndarray,
                tolerance: float = JITTER_TOLERANCE) -> tuple[np.ndarray, float]:
    """:func:`regularise` with ``steps = np.diff(time)`` given."""
    if time.size <= MIN_STEPS or not sample_rate > 0:
        return time, 0.0
    rate = stamps_rate(time, sample_rate, steps)
    if not (np.isfinite(rate) and abs(rate / sample_rate - 1.0) <= RATE_TOLERANCE):
        return time, 0.0  # no grid to put them on: rate_mismatch says so
    edges = np.flatnonzero(steps > (1.0 + 2.0 * tolerance) / rate) + 1
    lines: list[tuple[int, int, float, float]] = []
    scatter = 0.0
    for lo, hi in zip(np.r_[0, edges], np.r_[edges, time.size], strict=True):
        if hi - lo <= MIN_STEPS:
            continue
        mean, b, distance = _line_scatter(time[lo:hi])
        if not b > 0:
            return time, float("inf")
        scatter = max(scatter, distance / b)
        lines.append((int(lo), int(hi), mean, b))
    if scatter <= ON_GRID or scatter > tolerance:
        return time, scatter
    out = time.copy()
    for lo, hi, mean, b in lines:
        np.multiply(_centred_index(hi - lo), b, out=out[lo:hi])
        out[lo:hi] += mean
    if np.any(np.diff(out) <= 0):
        return time, scatter
    return out, scatter


@dataclass(frozen=True)
class TimeCheck:
    """What :func:`check_time` decided.

    Attributes
    ----------
    time : ndarray
        The time column to use [s] (regularised when it jittered).
    notes : list of str
        Processing-history entries, each one line (start with :data:`TIME_NOTE`).
    """

    time: np.ndarray
    notes: list[str] = field(default_factory=list)


def check_time(time: np.ndarray, sample_rate: float) -> TimeCheck:
    """Decide what ``time`` means at the declared (or inferred) ``sample_rate``.

    The declared rate is checked against the median step
    (:func:`rate_mismatch`), and jitter up to :data:`JITTER_TOLERANCE`
    samples is put back on the grid (:func:`regularise`); each is one note.

    >>> t = np.arange(2000) / 1e4
    >>> t[1::2] += 0.3e-4
    >>> check = check_time(t, 1e4)
    >>> check.notes
    ['time stamps regularised: they scattered by up to 0.15 samples around a 10000 Hz grid']
    """
    notes = []
    steps = np.diff(time)  # once, for both checks
    mismatch = rate_mismatch(time, sample_rate, steps=steps)
    if mismatch:
        notes.append(mismatch)
    fixed, scatter = _regularise(time, sample_rate, steps)
    if fixed is not time:
        rate = median_rate(fixed)
        notes.append(f"{REGULARISED}: they scattered by up to {scatter:.2g} samples "
                     f"around a {rate:.6g} Hz grid")
    elif scatter > JITTER_TOLERANCE and np.isfinite(scatter):
        notes.append(f"{TIME_NOTE} scatter by up to {scatter:.2g} samples, more than "
                     f"{JITTER_TOLERANCE} from a regular grid: left as they are (revolutions "
                     "over a step of more than 1.5 samples are flagged gap)")
    return TimeCheck(fixed, notes)


def checked(recording: Any) -> Any:
    """``recording`` (a :class:`~smarttire.recording.Recording`, or a block of
    one) with its time column decided by :func:`check_time`: the declared rate
    checked against the stamps, jitter put back on the grid; each is a line of
    the processing history. Every reader and the block reader use it."""
    check = check_time(recording.time, recording.sample_rate)
    for note in check.notes:
        if note in recording.history:  # written by us before, and read again
            continue
        if check.time is not recording.time and note.startswith(REGULARISED):
            recording = recording.with_channels(note, time=check.time)
        else:
            recording = recording.with_history(note)
    return recording


def time_warnings(history: list[str]) -> list[str]:
    """The history entries a user should see as warnings (inferred rate, time notes).

    >>> time_warnings(["despiked", "sample_rate inferred: 1 Hz from the median time step"])
    ['sample_rate inferred: 1 Hz from the median time step']
    """
    return [h for h in history if h.startswith((SAMPLE_RATE_INFERRED, TIME_NOTE))]
