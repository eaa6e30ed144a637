"""Per-revolution features: contact patch, radial and lateral deflection, speed.

One row per revolution (Singh & Taheri, section 4: the contact patch, the
radial and the lateral deflection):

- ``contact_duration`` [s] between the tangential edge peaks, and
  ``contact_length`` [m] = duration × speed;
- ``radial_deflection`` [m]: the radial acceleration of the revolution,
  resampled to ``n_points`` equal steps of angle and integrated twice in the
  frequency domain with harmonics 0..``n_drop`` removed
  (:func:`smarttire.signal.double_integrate_periodic`), then the profile's peak.
  Removing harmonic 0 drops the sensor offset and the centripetal term v²/R;
  removing harmonic 1 drops gravity (±1 g once per turn) and the ring's rigid
  translation, which a sensor cannot tell from gravity. The patch, 5–8 % of
  the circumference, lives in harmonics 5 to 50, far above the cutoff, so its
  shape passes untouched. This is the paper's high-pass-then-double-integrate
  (Singh & Taheri, section 4.1, Figures 7–8) done exactly for a periodic
  signal: the cutoff sits between the first and second harmonic of the wheel
  speed, so it follows the speed by construction;
- ``lateral_deflection`` [m] and ``lateral_slope`` [m/m] from the lateral
  acceleration integrated the same way (section 4.2, Figure 12): the signed
  value of the profile's largest excursion in and around the patch, and the
  least-squares slope of the profile against rolled distance over the initial
  part of the patch (``slope_fraction`` of its length from the leading edge);
- ``period``, ``speed``, the per-revolution means of inputs and labels, and
  ``flags`` (text, empty when clean).

The computation is vectorised over revolutions: one call handles one
revolution or a million, so streaming and batch share it.
"""

from __future__ import annotations

import functools
import itertools
import math
import sys
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from smarttire.constants import G

# The flags and the sets of them that make a revolution bad live in smarttire.flags.
from smarttire.flags import FAULT_FLAGS as FAULT_FLAGS
from smarttire.flags import FLAG_GAP as FLAG_GAP
from smarttire.flags import FLAG_NAN as FLAG_NAN
from smarttire.flags import FLAG_NO_EDGES as FLAG_NO_EDGES
from smarttire.flags import FLAG_PERIOD as FLAG_PERIOD
from smarttire.flags import FLAG_SATURATION as FLAG_SATURATION
from smarttire.flags import FLAG_SPIKE as FLAG_SPIKE
from smarttire.flags import UNSOUND_FLAGS as UNSOUND_FLAGS
from smarttire.ranges import FEATURE_LIMITS, WINDOW_LIMITS, checked_settings
from smarttire.recording import ACCELERATION_CHANNELS, Recording
from smarttire.revolutions import Revolutions, parabolic_peak, segment_revolutions
from smarttire.signal import despike, double_integrate_periodic

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "FAULT_FLAGS",
    "UNSOUND_FLAGS",
    "WINDOW_CHANNELS",
    "AngleGrid",
    "Despiked",
    "FeatureSettings",
    "RevolutionData",
    "RevolutionFlags",
    "WindowSettings",
    "compute_features",
    "compute_flags",
    "despike_recording",
    "extract_features",
    "faulty_revolutions",
    "feature_columns",
    "front_end",
    "has_flag",
    "is_dataframe",
    "period_flags",
    "profiles",
    "sample_index",
    "signal_windows",
    "sound_revolutions",
]

#: Channels averaged over each revolution and carried into the table.
CARRIED_CHANNELS = (
    "pressure", "load", "load_dynamic", "slip_angle", "tread_depth", "temperature", "camber",
)

#: The largest magnitude of a channel's mean over a revolution on any tyre
#: (speed [m/s], pressure [kPa], load [N], angles [deg], tread depth [mm],
#: temperature [°C]). A mean beyond it, or infinite, is a logger's absurd
#: number (a sample of 1e100): it is NaN in the features and the revolution
#: is unsound in the ``sound`` column, so no fit, no campaign range and no
#: tracker takes it (the runner flags it ``out_of_range``). Its flags text
#: does not say so: the runner's flag does.
PLAUSIBLE_LIMITS = {
    "speed": 1000.0, "pressure": 1e4, "load": 1e7, "load_dynamic": 1e7, "slip_angle": 90.0,
    "camber": 90.0, "tread_depth": 1000.0, "temperature": 1000.0,
}

#: Previous periods the period check compares with.
PERIOD_HISTORY = 8

#: Half-width of the windows whose means give the drift over a revolution,
#: as a fraction of the period (see :func:`profiles`).
DRIFT_WINDOW = 0.02


@dataclass(frozen=True)
class FeatureSettings:
    """Processing settings of the feature extraction (stored in the model file).

    Attributes
    ----------
    n_points : int
        Points per revolution on the angle grid.
    n_drop : int
        Highest harmonic removed before integration (radial and lateral).
    slope_fraction : float
        Part of the patch, from the leading edge, over which ``lateral_slope``
        is fitted.
    period_tolerance : float
        A period that differs by more than this fraction from the one the
        previous periods predict (their median, moved along their trend) is
        flagged (a missed or a false patch).
    anti_alias : int
        1: each point of the angle grid is the mean of the signal over its
        cell (:class:`_CellMeans`), the decimation's anti-alias filter; 0: the
        signal at the point, linearly interpolated (as model files from
        before the setting were made, which read as 0). A revolution holds
        more samples than the grid has points (3000 against 512 at 40 km/h and
        16 kHz), and vibration above the grid's rate (a road's texture on the
        lateral axis, at 0.3-3 kHz) folds onto its lowest harmonics, which the
        double integration amplifies most.
    """

    n_points: int = 512
    n_drop: int = 1
    slope_fraction: float = 0.4
    period_tolerance: float = 0.25
    anti_alias: int = 1

    def to_dict(self) -> dict[str, Any]:
        """The settings as a JSON-ready dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FeatureSettings:
        """Settings from a dict (a model file's: untrusted).

        Unknown keys, a value of the wrong type, or one outside its range
        raise ``ValueError`` naming the key and what is allowed (so a file
        asking for 10⁹ angle points is refused before any memory is taken).
        """
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown feature settings: {', '.join(sorted(unknown))}")
        # a file from before anti_alias was made with the points interpolated
        defaults = {**asdict(cls()), "anti_alias": 0}
        return cls(**checked_settings(data, FEATURE_LIMITS, defaults))


def _window_sums(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Sum of ``x[lo[k]:hi[k]]`` for each k (0 for an empty window).

    Windows that are sorted and do not overlap (revolutions, the drift
    windows) take one :func:`numpy.add.reduceat` pass; others a cumulative sum.
    """
    n = x.size
    if lo.size == 0:
        return np.zeros(0)
    sorted_ok = bool(np.all(hi[:-1] <= lo[1:])) and int(hi[-1]) < n
    if sorted_ok:
        idx = np.empty(2 * lo.size, dtype=np.int64)
        idx[0::2], idx[1::2] = lo, hi
        sums = np.add.reduceat(x, idx)[0::2]
        return np.where(hi > lo, sums, 0.0)
    cs = np.concatenate([[0.0], np.cumsum(x)])
    return cs[hi] - cs[lo]


def sample_index(time: np.ndarray, query: np.ndarray, side: str = "left") -> np.ndarray:
    """``numpy.searchsorted(time, query, side)``, fast for uniform sampling.

    For a uniformly sampled ``time`` the index follows from the first sample
    and the median step; it is then checked against ``time`` itself, and any
    query where the guess is off (after a gap, say) falls back to a binary
    search. The result is always that of :func:`numpy.searchsorted`.
    """
    n = time.size
    if n < 2 or query.size < 64:
        return np.searchsorted(time, query, side=side)  # type: ignore[call-overload]
    step = (time[-1] - time[0]) / (n - 1)
    guess = np.clip(np.ceil((query - time[0]) / step).astype(np.int64), 0, n)
    # searchsorted 'left': time[i-1] < q <= time[i]; 'right': time[i-1] <= q < time[i].
    before = time[np.clip(guess - 1, 0, n - 1)]
    after = time[np.clip(guess, 0, n - 1)]
    if side == "left":
        ok = ((guess == 0) | (before < query)) & ((guess == n) | (query <= after))
    else:
        ok = ((guess == 0) | (before <= query)) & ((guess == n) | (query < after))
    if not ok.all():
        bad = ~ok
        guess[bad] = np.searchsorted(time, query[bad], side=side)  # type: ignore[call-overload]
    return guess


def _window_index(time: np.ndarray, start: np.ndarray, stop: np.ndarray):
    return sample_index(time, start), sample_index(time, stop)


def _window_means(time: np.ndarray, x: np.ndarray, start: np.ndarray, stop: np.ndarray):
    """Mean of ``x`` over the samples in each ``[start, stop)`` [s] (NaN where
    empty, or where the window holds a NaN)."""
    return _means_at(x, *_window_index(time, start, stop))


def _means_at(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Mean of ``x[lo[k]:hi[k]]`` for each k (NaN where empty).

    Short windows that cover a small part of ``x`` (the drift windows, a
    patch) are gathered into one 2-D block instead of a pass over all of ``x``.
    """
    n = hi - lo
    width = int(n.max()) if n.size else 0
    if 0 < width and n.size * width <= x.size // 4:
        offsets = np.arange(width)
        inside = offsets[None, :] < n[:, None]
        idx = np.minimum(lo[:, None] + offsets[None, :], max(x.size - 1, 0))
        sums = np.where(inside, np.take(x, idx), 0.0).sum(axis=1)
    else:
        sums = _window_sums(x, lo, hi)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, sums / n, np.nan)


def _finite_or_zero(a: np.ndarray) -> np.ndarray:
    """``a`` with NaN and ±inf as 0 (no copy when all are finite)."""
    finite = np.isfinite(a)
    return a if finite.all() else np.where(finite, a, 0.0)


def _window_counts(time: np.ndarray, mask: np.ndarray, start: np.ndarray, stop: np.ndarray):
    """Number of True samples of ``mask`` in each ``[start, stop)`` [s]."""
    if not mask.any():
        return np.zeros(start.size, dtype=np.int64)
    lo, hi = _window_index(time, start, stop)
    return np.round(_window_sums(mask.astype(np.float64), lo, hi)).astype(np.int64)


def _saturation_counts(
    time: np.ndarray, x: np.ndarray, limit: float | None, start: np.ndarray, stop: np.ndarray
) -> np.ndarray:
    """Samples at the sensor's range in each revolution ``[start, stop)``.

    At ``limit`` [m/s²] when the metadata gives the sensor's range. Without
    it, a clipped top is flat where a peak is not: the samples in runs of
    three or more equal values at the revolution's own largest or smallest
    value (a constant revolution is a dead channel, not a clipped one). Both
    rules look only at the revolution itself, so batch and streaming agree.
    """
    zeros = np.zeros(start.size, dtype=np.int64)
    if x.size < 3 or start.size == 0:
        return zeros
    if limit is not None:
        hi, lo = x.max(), x.min()  # NaN when there is one: then leave the NaNs out
        if hi != hi or lo != lo:
            hi, lo = np.nanmax(x), np.nanmin(x)
        if not np.isfinite(hi) or max(hi, -lo) < 0.999 * limit:
            return zeros  # the common case: nothing near the range
        return _window_counts(time, np.abs(x) >= 0.999 * limit, start, stop)
    same = x[1:] == x[:-1]
    run3 = same[:-1] & same[1:]  # x[i] == x[i+1] == x[i+2]
    if not run3.any():
        return zeros
    flat = np.zeros(x.size, dtype=bool)
    flat[:-2] |= run3
    flat[1:-1] |= run3
    flat[2:] |= run3
    lo_i, hi_i = _window_index(time, start, stop)
    out = zeros.copy()
    n_flat = _window_counts(time, flat, start, stop)
    for k in np.flatnonzero(n_flat):  # few revolutions: a loop is fine
        seg = x[lo_i[k] : hi_i[k]]
        top, bottom = np.nanmax(seg), np.nanmin(seg)
        if top == bottom:
            continue
        f = flat[lo_i[k] : hi_i[k]]
        out[k] = int(np.count_nonzero(f & ((seg == top) | (seg == bottom))))
    return out


def period_flags(
    period: np.ndarray, tolerance: float, history: np.ndarray | None = None
) -> np.ndarray:
    """Revolutions whose period is off the one the previous periods predict.

    A missed patch doubles a period, an invented one halves two; either is
    more than ``tolerance`` (a fraction) away from the period the previous
    ``PERIOD_HISTORY`` predict (NaN ones, across gaps, are left out; fewer
    than three known: no flag). The prediction follows the wheel's
    acceleration, so hard braking is not taken for a missed patch: under a
    steady acceleration the speed squared changes by the same amount each
    revolution (it is linear in distance), and so does ``1 / period²``. The
    prediction is the median of the previous ``1 / period²``, moved along the
    median of their successive slopes from the median of their positions to
    this revolution's (medians, so that one or two faults among the previous
    periods do not move it). A wheel braking so hard that the trend predicts
    it stopped may take any longer period, so there only a period shorter by
    more than ``tolerance`` than the median of the last three known is
    flagged (an invented patch: a braking wheel cannot speed up). Causal, so
    a streaming estimator can give the flag at once; ``history`` holds the
    periods before ``period[0]`` [s].
    """
    past = np.zeros(0) if history is None else np.asarray(history, dtype=np.float64)
    h = PERIOD_HISTORY
    if period.size == 0:
        return np.zeros(0, dtype=bool)
    past = past[-h:]
    if period.size <= _FEW:
        return _period_flags_few(period, tolerance, past)
    allp = np.concatenate([np.full(h - past.size, np.nan), past, period])
    with np.errstate(all="ignore"):  # numpy's float rules (1 / 0 is inf, not an error)
        rate = 1.0 / (allp[:-1] * allp[:-1])  # 1 / period² [1/s²]
        rate[~((allp[:-1] > 0) & np.isfinite(allp[:-1]) & np.isfinite(rate))] = np.nan
        windows = np.lib.stride_tricks.sliding_window_view(rate, h)  # row k: before k
        finite = np.isfinite(windows)
        predicted = np.full(period.size, np.nan)
        whole = finite.all(axis=1)
        if whole.any():
            rows = windows[whole]
            # positions 0..h-1, the median one (h - 1) / 2: this revolution is
            # (h + 1) / 2 after it
            slope = np.median(np.diff(rows, axis=1), axis=1)
            predicted[whole] = np.median(rows, axis=1) + slope * (h - (h - 1) / 2)
        for k in np.flatnonzero(~whole & (finite.sum(axis=1) >= 3)):
            predicted[k] = _predicted_rate(windows[k].tolist())
        reference = np.where(predicted > 0, 1.0 / np.sqrt(predicted), np.nan)
        flags = np.abs(period / reference - 1.0) > tolerance
        stopping = np.flatnonzero(predicted <= 0)
        if stopping.size:
            before = np.lib.stride_tricks.sliding_window_view(allp[:-1], h)
            for k in stopping:
                last = _last_known(before[k].tolist(), windows[k].tolist())
                flags[k] = period[k] / last - 1.0 < -tolerance
        return flags


def _last_known(periods: list[float], rates: list[float]) -> float:
    """The median of the last three ``periods`` whose rate is known (finite)."""
    known = [p for p, r in zip(periods, rates, strict=True) if math.isfinite(r)]
    return _middle(known[-3:])


def _middle(values: list[float]) -> float:
    """The median of ``values`` (not empty) as :func:`numpy.median` takes it:
    the middle one, or the mean of the two middle ones."""
    s = sorted(values)
    half = len(s) // 2
    return s[half] if len(s) % 2 else (s[half - 1] + s[half]) / 2.0


def _rate(period: float) -> float:
    """``1 / period²`` [1/s²], NaN where the period is not positive and finite
    or its square under- or overflows (as :func:`period_flags` takes it)."""
    if not (math.isfinite(period) and period > 0):
        return math.nan
    square = period * period
    rate = 1.0 / square if square != 0.0 else math.inf
    return rate if math.isfinite(rate) else math.nan


def _predicted_rate(window: list[float]) -> float:
    """The ``1 / period²`` :func:`period_flags` predicts after ``window`` (the
    ``PERIOD_HISTORY`` previous ones, NaN where unknown, three or more known)."""
    known = [(float(j), v) for j, v in enumerate(window) if math.isfinite(v)]
    slopes = [(b - a) / (j - i) for (i, a), (j, b) in itertools.pairwise(known)]
    center = _middle([j for j, _ in known])
    return _middle([v for _, v in known]) + _middle(slopes) * (len(window) - center)


#: Up to this many revolutions, :func:`period_flags` runs as a loop over plain
#: floats (a stream's one or two revolutions): numpy's fixed cost per call is
#: then most of the work. The loop gives the same predictions, so the same flags.
_FEW = 16


def _period_flags_few(period: np.ndarray, tolerance: float, past: np.ndarray) -> np.ndarray:
    """:func:`period_flags` one revolution at a time (``past``: at most
    ``PERIOD_HISTORY`` periods before)."""
    h = PERIOD_HISTORY
    periods = [math.nan] * (h - past.size) + past.tolist()
    before = [_rate(v) for v in periods]
    out = np.zeros(period.size, dtype=bool)
    with np.errstate(all="ignore"):  # numpy's float rules (p / 0 is inf, not an error)
        for k, p in enumerate(period):
            window = before[-h:]
            if sum(math.isfinite(v) for v in window) >= 3:
                predicted = _predicted_rate(window)
                if predicted > 0:
                    reference = np.float64(1.0) / np.sqrt(np.float64(predicted))
                    out[k] = abs(p / reference - 1.0) > tolerance
                elif predicted <= 0:  # stopping (NaN: neither)
                    last = np.float64(_last_known(periods[-h:], window))
                    out[k] = p / last - 1.0 < -tolerance
            before.append(_rate(float(p)))
            periods.append(float(p))
    return out


class _Rotation:
    """The wheel's rotation within each revolution, from its three patches.

    Patch ``k-1``, ``k`` and ``k+1`` are one turn apart: the wheel angle θ
    (0 at patch ``k``) is taken as the quadratic in time through −2π, 0 and
    2π at their centres, so the angular speed ω(t) is linear within the
    revolution and equals the mean angular speeds 2π/(t_k − t_{k-1}) and
    2π/(t_{k+1} − t_k) at the revolution's start and stop (the midpoints,
    where a linear ω takes its means). With ``A = centre − start`` and
    ``B = stop − centre`` (half of each interval), ``D = A − B``,
    ``S = A + B`` and ω̄ = 2π/S:

    - ω(θ)²/ω̄² = (1 + κ)² + λ·θ, with κ = D²/(2AB) and λ = D·S/(2π·AB);
    - θ(τ)/2π = (1 + κ)·τ/S + λπτ²/(2S²), τ = t − centre.

    Every correction below is a product with ``D``: a revolution whose two
    intervals are equal (``D == 0``) gets exactly the steady grid's numbers.
    """

    def __init__(self, revs: Revolutions) -> None:
        a = revs.centre - revs.start
        b = revs.stop - revs.centre
        d = a - b
        self.d = d
        self.s = a + b
        with np.errstate(invalid="ignore", divide="ignore"):
            prod = a * b
            self.kappa = _finite_or_zero(d * d / (2.0 * prod))
            self.lam = _finite_or_zero(d * self.s / (2.0 * np.pi * prod))
        #: True when every revolution is steady (no correction to make).
        self.steady = not bool(np.any(d))

    def _rows(self, rows: slice | np.ndarray | None) -> tuple[np.ndarray, ...]:
        sel = slice(None) if rows is None else rows
        return (self.d[sel][:, None], self.s[sel][:, None], self.kappa[sel][:, None],
                self.lam[sel][:, None])

    def delay(self, theta: np.ndarray, rows: Any = None) -> np.ndarray:
        """τ(θ) − S·θ/2π [s]: when each angle θ [rad] (from the patch, one row
        per revolution or broadcast) is passed, less when a steady wheel
        would pass it; 0 where ``D`` is."""
        return self._delay_and_square(theta, rows)[0]

    def delay_and_scale(self, theta: np.ndarray, rows: Any = None
                        ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`delay` and :meth:`scale` at once (they share ω(θ)²)."""
        out, square = self._delay_and_square(theta, rows)
        with np.errstate(invalid="ignore", divide="ignore"):
            np.divide(1.0, square, out=square)
        return out, square

    def _delay_and_square(self, theta: np.ndarray, rows: Any
                          ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`delay` and ω(θ)²/ω̄² (the scale's reciprocal)."""
        _, s, kappa, lam = self._rows(rows)
        one = 1.0 + kappa
        with np.errstate(invalid="ignore", divide="ignore"):
            square = lam * theta  # ω²/ω̄² = (1 + κ)² + λθ
            square += one * one
            y = np.sqrt(square)
            y += one
            np.divide(theta, y, out=y)  # θ / (1 + κ + ω/ω̄)
            out = lam * y
            out += 2.0 * kappa
            out *= y
            out *= -s / (2.0 * np.pi)
        return out, square

    def scale(self, theta: np.ndarray, rows: Any = None) -> np.ndarray:
        """(ω̄/ω)² at each angle θ [rad]: 1 where ``D`` is 0."""
        _, _, kappa, lam = self._rows(rows)
        one = 1.0 + kappa
        with np.errstate(invalid="ignore", divide="ignore"):
            return 1.0 / (one * one + lam * theta)

    def turn(self, tau: np.ndarray, rows: Any = None) -> np.ndarray:
        """θ(τ)/2π + 1/2 − (τ + A)/S: the part of a turn the wheel is ahead of
        the steady grid's fraction ``(t − start)/period`` at τ [s] from the
        patch centre (0 where ``D`` is)."""
        d, s, kappa, lam = self._rows(rows)
        return (-0.5 * d + kappa * tau + lam * np.pi * tau * tau / (2.0 * s)) / s

    def angle(self, tau: np.ndarray, rows: Any = None) -> np.ndarray:
        """θ(τ) [rad] at τ [s] from the patch centre."""
        _, s, kappa, lam = self._rows(rows)
        x = tau / s
        return 2.0 * np.pi * x * ((1.0 + kappa) + 0.5 * np.pi * lam * x)

    def column(self, t: np.ndarray, revs: Revolutions, n: int) -> np.ndarray:
        """Fractional column of the ``n``-point revolution grid at times ``t``
        [s] (one per revolution): the steady grid's ``(t − start)/period·n``,
        moved to the column of the angle the wheel has turned."""
        with np.errstate(invalid="ignore", divide="ignore"):
            steady = (t - revs.start) / revs.period
            if self.steady:
                return steady * n
            return (steady + self.turn((t - revs.centre)[:, None])[:, 0]) * n

    def subset(self, rows: slice) -> _Rotation:
        """The rotation of the revolutions at ``rows``."""
        out = object.__new__(_Rotation)
        out.d, out.s = self.d[rows], self.s[rows]
        out.kappa, out.lam = self.kappa[rows], self.lam[rows]
        out.steady = not bool(np.any(out.d))
        return out

    def speed_ratio(self) -> np.ndarray:
        """ω at the patch centre over ω̄ (1 + κ)."""
        return 1.0 + self.kappa


class _DriftWindows:
    """The drift windows of revolutions (see :func:`profiles`) and the drift
    slope of a channel over each, found once for every channel integrated
    (for all revolutions at once where their grid is made block by block)."""

    def __init__(self, time: np.ndarray, revs: Revolutions,
                 rotation: _Rotation | None = None) -> None:
        self.time = time
        self.revs = revs
        self.rotation = _Rotation(revs) if rotation is None else rotation
        self._drift: tuple[tuple[np.ndarray, np.ndarray], ...] | None = None
        self._ends: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def ends(self) -> tuple[np.ndarray, np.ndarray]:
        """Times the wheel is half a turn before and after the patch [s]: the
        grid's first point and the one a turn after it (the start and stop of
        a steady revolution)."""
        if self._ends is None:
            revs, rot = self.revs, self.rotation
            if rot.steady:
                self._ends = (revs.start, revs.stop)
            else:
                half = 0.5 * rot.d
                shift = rot.delay(np.array([-np.pi, np.pi])[None, :])
                self._ends = (revs.start + (half + shift[:, 0]), revs.stop + (half + shift[:, 1]))
        return self._ends

    @property
    def _drift_windows(self) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """The drift windows around each end (see :func:`profiles`), found
        once for every channel integrated (and not for a grid that is only
        resampled)."""
        if self._drift is None:
            revs, time = self.revs, self.time
            dw = DRIFT_WINDOW * revs.period
            first, last = self.ends
            self._drift = (
                _window_index(time, first - dw, first + dw),
                _window_index(time, last - dw, last + dw),
            )
        return self._drift

    def drift(self, acc: np.ndarray) -> np.ndarray:
        """Slope of the linear drift of ``acc`` over each revolution [m/s³]:
        the mean over a short window at its end less that at its start, over
        the period (0 where either is unknown). The means are those of the
        acceleration scaled as :meth:`AngleGrid.displacement` scales it."""
        return self.drifts([acc])[0]

    def drifts(self, accs: list[np.ndarray]) -> list[np.ndarray]:
        """:meth:`drift` of each channel of ``accs`` (the scale of the drift
        windows' samples found once for all)."""
        (lo0, hi0), (lo1, hi1) = self._drift_windows
        at_start = self._scaled_means(accs, lo0, hi0)
        at_stop = self._scaled_means(accs, lo1, hi1)
        return [_finite_or_zero((b - a) / self.revs.period)
                for a, b in zip(at_start, at_stop, strict=True)]

    def _scaled_means(self, accs: list[np.ndarray], lo: np.ndarray, hi: np.ndarray
                      ) -> list[np.ndarray]:
        """Mean of ``acc·(ω̄/ω)²`` over ``acc[lo:hi]`` per revolution, for each
        channel: the plain mean plus that of ``acc·((ω̄/ω)² − 1)``, which is 0
        on a steady one."""
        means = [_means_at(acc, lo, hi) for acc in accs]
        rot = self.rotation
        if rot.steady or lo.size == 0:
            return means
        n = hi - lo
        width = max(int(n.max()), 1)
        offsets = np.arange(width)
        extra = [np.zeros(lo.size) for _ in accs]
        last = max(self.time.size - 1, 0)
        for first in range(0, lo.size, _SCALED_BLOCK):  # bounded memory on a long drive
            rows = slice(first, first + _SCALED_BLOCK)
            inside = offsets[None, :] < n[rows, None]
            idx = np.minimum(lo[rows, None] + offsets[None, :], last)
            tau = np.take(self.time, idx) - self.revs.centre[rows, None]
            excess = rot.scale(rot.angle(tau, rows), rows) - 1.0
            for acc, out in zip(accs, extra, strict=True):
                out[rows] = np.where(inside, np.take(acc, idx) * excess, 0.0).sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return [mean + np.where(n > 0, e / n, 0.0)
                    for mean, e in zip(means, extra, strict=True)]


#: Revolutions whose drift windows are scaled at a time (:meth:`_DriftWindows.drift`).
_SCALED_BLOCK = 4096


class _Samples:
    """Where a set of times falls among the samples: the sample before each
    and its interpolation weight (:func:`_bracket`), shared by every channel
    resampled there, each then costing two gathers and one multiply-add."""

    def __init__(self, time: np.ndarray, query: np.ndarray, shape: tuple[int, int]) -> None:
        i, w = _bracket(time, query.ravel())
        self._shape = shape
        self._i = i
        self._i1 = i + 1 if time.size > 1 else i
        self._w = w

    def resample(self, x: np.ndarray) -> np.ndarray:
        """``x`` linearly interpolated at the times, one row per revolution."""
        x0 = np.take(x, self._i)
        out = np.take(x, self._i1)
        out -= x0
        out *= self._w
        out += x0
        return out.reshape(self._shape)


class _CellMeans:
    """Where a grid's cells fall among the samples: the mean of the signal over
    each cell, the decimation's anti-alias filter (a box one cell wide, whose
    nulls sit on the multiples of the grid's rate: what would fold onto the
    lowest harmonics is taken out most).

    Cell ``j`` of a row runs between the midpoints to the grid points either
    side (the first and last half a step outward); its mean is the exact
    integral of the linearly interpolated signal over it, over its length.
    The integral is the sum of the whole sample intervals inside (one
    :func:`numpy.add.reduceat` pass, a few terms each, no running total: a
    stream's buffer and a whole recording give the same sums) and the two
    partial intervals at its ends. A cell shorter than a sample interval is
    the interpolated value at its middle, as near as makes no difference.
    A cell that touches a NaN sample is NaN.
    """

    def __init__(self, time: np.ndarray, t: np.ndarray) -> None:
        n_rev, n = t.shape
        edges = np.empty((n_rev, n + 1))
        edges[:, 1:-1] = t[:, 1:]
        edges[:, 1:-1] += t[:, :-1]
        edges[:, 1:-1] *= 0.5
        edges[:, 0] = 1.5 * t[:, 0] - 0.5 * t[:, 1]
        edges[:, -1] = 1.5 * t[:, -1] - 0.5 * t[:, -2]
        self._length = np.diff(edges, axis=1)
        self._shape = (n_rev, n)
        i, w = _bracket(time, edges.ravel())  # consumes ``edges``
        # only the samples the cells cover are read (a block of a long drive)
        lo = int(i.min()) if i.size else 0
        hi = min(int(i.max()) + 2, time.size) if i.size else time.size
        self._span = slice(lo, hi)
        i -= lo
        self._i, self._w = i, w
        self._i1 = i + 1 if hi - lo > 1 else i
        local = time[lo:hi]
        self._dt = np.diff(local) if local.size > 1 else np.zeros(1)
        # the whole intervals of each cell: i[j] .. i[j+1] - 1 (none when equal)
        rows_i = i.reshape(n_rev, n + 1)
        self._inner = rows_i[:, 1:] > rows_i[:, :-1]
        self._starts = np.minimum(i, self._dt.size - 1)

    def resample(self, x: np.ndarray) -> np.ndarray:
        """The mean of ``x`` over each cell, one row per revolution."""
        n_rev, n = self._shape
        x = x[self._span]
        bad = ~np.isfinite(x)
        any_bad = bool(bad.any())
        x0 = np.where(bad, 0.0, x) if any_bad else x
        dt = self._dt
        area = x0[:-1] + x0[1:] if x0.size > 1 else np.zeros(1)
        area *= 0.5
        area *= dt
        # sums over [i_j, i_(j+1)) for consecutive edges; the last edge of a row
        # pairs with the next row's first, which is dropped
        whole = np.add.reduceat(area, self._starts).reshape(n_rev, n + 1)[:, :-1]
        whole = np.where(self._inner, whole, 0.0)
        # the integral from sample i to each edge: dt·(x_i·w + (x_(i+1) − x_i)·w²/2)
        xi = np.take(x0, self._i)
        part = np.take(x0, self._i1)
        part -= xi
        part *= 0.5 * self._w
        part += xi
        part *= self._w
        part *= np.take(dt, self._starts)
        part = part.reshape(n_rev, n + 1)
        out = whole - part[:, :-1]
        out += part[:, 1:]
        with np.errstate(invalid="ignore", divide="ignore"):
            out /= self._length
        if any_bad:
            pair = (bad[:-1] | bad[1:]) if x.size > 1 else bad
            hit = np.add.reduceat(pair.astype(np.int64), self._starts)
            touched = np.where(self._inner, hit.reshape(n_rev, n + 1)[:, :-1], 0)
            ends = (np.take(bad, self._i) | np.take(bad, self._i1)).reshape(n_rev, n + 1)
            out[(touched > 0) | ends[:, :-1] | ends[:, 1:]] = np.nan
        return out


class AngleGrid(_DriftWindows):
    """Where each revolution's angle grid falls among the samples.

    Point ``j`` of revolution ``k`` lies where the wheel is ``2π·j/n − π``
    from patch ``k`` (:class:`_Rotation`: the rotation speeding up or slowing
    down within the revolution as the patches either side say); on a steady
    wheel that is ``start[k] + period[k]·j/n``. It is found once and shared
    by every channel resampled on it. The sample before each point is guessed
    from the mean sample step and checked against ``time`` itself; only the
    points where the guess is off (after a gap, say) take a binary search, so
    the result is that of ``numpy.searchsorted`` (and of
    :func:`numpy.interp`) exactly.
    """

    def __init__(self, time: np.ndarray, revs: Revolutions, n_points: int,
                 rotation: _Rotation | None = None, anti_alias: bool = False) -> None:
        super().__init__(time, revs, rotation)
        self.n_points = n_points
        self._frac = _grid_fractions(n_points)
        self._t: np.ndarray | None = None
        self._shape = (revs.n_revolutions, n_points)
        times, self._scale = self._times()  # the scale (ω̄/ω)²: None when steady
        #: The cells' means where the displacement is made (``anti_alias``); the
        #: points where :meth:`resample` is asked for them (made when first asked
        #: where the cells are made: the displacement does not read them).
        self._cells: _CellMeans | None = None
        self._samples: _Samples | None = None
        if anti_alias and n_points > 1:
            self._cells = _CellMeans(time, times)
        else:
            self._samples = _Samples(time, times, self._shape)  # consumes ``times``

    def _theta(self) -> np.ndarray:
        """Angle of each grid column from the patch [rad]."""
        return 2.0 * np.pi * self._frac - np.pi

    def _steady_times(self) -> np.ndarray:
        """``start + period·j/n``: the grid of a steady wheel [s]."""
        return self.revs.start[:, None] + self.revs.period[:, None] * self._frac[None, :]

    def _times(self) -> tuple[np.ndarray, np.ndarray | None]:
        """Time of every grid point [s], and (ω̄/ω)² there (None when every
        revolution is steady)."""
        t = self._steady_times()
        rot = self.rotation
        if rot.steady:
            return t, None
        delay, scale = rot.delay_and_scale(self._theta()[None, :])
        delay += 0.5 * rot.d[:, None]
        t += delay
        return t, scale

    @property
    def t(self) -> np.ndarray:
        """Time of every grid point [s], one row per revolution."""
        if self._t is None:
            self._t = self._times()[0]
        return self._t

    def resample(self, x: np.ndarray) -> np.ndarray:
        """``x`` linearly interpolated onto the grid, one row per revolution."""
        if self._samples is None:
            self._samples = _Samples(self.time, self._times()[0], self._shape)
        return self._samples.resample(x)

    def displacement(
        self, acc: np.ndarray, n_drop: int, drift: np.ndarray | None = None
    ) -> np.ndarray:
        """Displacement profile [m] of every revolution (see :func:`profiles`);
        ``drift``: the drift slope of each revolution [m/s³], when the caller
        has it (:meth:`drift`)."""
        revs = self.revs
        period = revs.period
        acc_grid = self.resample(acc) if self._cells is None else self._cells.resample(acc)
        if self._scale is not None:
            acc_grid *= self._scale
        slope = self.drift(acc) if drift is None else drift
        acc_grid -= (slope * period)[:, None] * self._frac[None, :]
        return double_integrate_periodic(acc_grid, period, n_drop)


@functools.lru_cache(maxsize=16)
def _grid_fractions(n_points: int) -> np.ndarray:
    """``arange(n_points) / n_points``: where each grid point lies in its
    revolution (made once per grid; read-only)."""
    frac = np.arange(n_points) / n_points
    frac.flags.writeable = False
    return frac


def _bracket(time: np.ndarray, query: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sample index ``i`` before each query time and its interpolation weight.

    ``i = clip(searchsorted(time, query, 'right') - 1, 0, n - 2)`` and
    ``w = clip((query - time[i]) / (time[i + 1] - time[i]), 0, 1)``, exactly:
    the index is guessed from the mean step and checked against ``time``; a
    binary search is run only where the guess is off. ``query`` is consumed
    (its buffer becomes ``w``).
    """
    n = time.size
    if n < 2:
        return np.zeros(query.size, dtype=np.intp), np.zeros(query.size)
    step = (time[-1] - time[0]) / (n - 1)
    with np.errstate(invalid="ignore", over="ignore"):
        scaled = (query - time[0]) * (1.0 / step) if step > 0 else np.zeros(query.size)
        np.clip(scaled, 0.0, n - 2.0, out=scaled)  # NaN stays NaN: checked below
        guess = scaled.astype(np.intp)
    np.clip(guess, 0, n - 2, out=guess)
    t0 = np.take(time, guess)
    t1 = np.take(time, guess + 1)
    with np.errstate(invalid="ignore"):
        ok = (t0 <= query) & (query < t1)
    if not ok.all():
        bad = np.flatnonzero(~ok)
        fixed = np.clip(np.searchsorted(time, query[bad], side="right") - 1, 0, n - 2)
        guess[bad] = fixed
        t0[bad] = time[fixed]
        t1[bad] = time[fixed + 1]
    query -= t0
    t1 -= t0
    with np.errstate(invalid="ignore", divide="ignore"):
        query /= t1
    np.clip(query, 0.0, 1.0, out=query)
    return guess, query


def profiles(
    time: np.ndarray,
    acc: np.ndarray,
    revs: Revolutions,
    n_points: int,
    n_drop: int,
    anti_alias: bool = False,
) -> np.ndarray:
    """Displacement profile of every revolution on the angle grid [m].

    Row ``k`` is revolution ``k`` resampled to ``n_points`` equal steps of
    angle, from half a turn before its patch to half a turn after (the wheel's
    rotation within the revolution from the three patches, :class:`_Rotation`;
    on a steady wheel, equal steps of time from its start), scaled by
    (ω̄/ω)² so that the profile is d²w/dθ² = a/ω² at the mean speed, and
    integrated twice (:func:`double_integrate_periodic`).

    Before integrating, a linear drift of the acceleration over the revolution
    is removed. A periodic signal takes the same values one turn apart, so
    the mean over a short window around the grid's first point and the mean
    over the same window a turn later differ only by drift (and noise): their
    difference divided by the period is the drift's slope (both taken on the
    scaled signal). Without this a drift would reach the profile as a
    sawtooth, whose harmonics fall only as 1/k.

    Under acceleration the grid removes the bias of a grid uniform in time
    (0.55·u² high, u the relative speed change within the revolution) but
    for what does not grow with ω² and is scaled with the rest: gravity and
    the sensor's offset leak past harmonic 1 and read a little low (about
    0.1 % at u = 12 %, up to 0.65 % at 25 % on the closed-form toy at 20 km/h).

    ``anti_alias``: each grid point the mean of ``acc`` over its cell
    (:class:`_CellMeans`) instead of its value at the point.
    """
    if revs.n_revolutions == 0:
        return np.zeros((0, n_points))
    return AngleGrid(time, revs, n_points, anti_alias=anti_alias).displacement(acc, n_drop)


def _column_windows(
    n: int, lo: np.ndarray, hi: np.ndarray, width: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Columns ``first[k] + m`` for ``m < width``, covering [lo[k], hi[k]] of each row.

    Returns ``cols`` (n_rows, width), clipped to the row, and ``valid``: which
    entries lie in [lo, hi] (a NaN bound gives an empty window). A row's
    feature then needs only these few columns, not the whole revolution.
    ``width``: the number of columns (by default the widest window's).
    """
    with np.errstate(invalid="ignore"):
        known = np.isfinite(lo) & np.isfinite(hi)
        first = np.where(known, np.ceil(np.where(known, lo, 0.0)), 0.0).astype(np.intp)
        last = np.where(known, np.floor(np.where(known, hi, -1.0)), -1.0).astype(np.intp)
    first = np.minimum(np.maximum(first, 0), n)
    last = np.minimum(np.maximum(last, -1), n - 1)
    count = np.maximum(last - first + 1, 0)
    if width is None:  # else the caller's, at least as wide (a block of a longer table)
        width = max(int(count.max()) if count.size else 0, 1)
    offsets = np.arange(width)
    cols = np.minimum(first[:, None] + offsets[None, :], n - 1)
    return cols, offsets[None, :] < count[:, None]


def _peak_value(profile: np.ndarray, lo: np.ndarray, hi: np.ndarray, signed: bool,
                windows: tuple[np.ndarray, np.ndarray] | None = None):
    """Value of each row's largest (or largest absolute) point in columns [lo, hi]
    (``windows``: their :func:`_column_windows`, when the caller has them)."""
    n_rev, n = profile.shape
    rows = np.arange(n_rev)
    cols, valid = _column_windows(n, lo, hi) if windows is None else windows
    inside = profile[rows[:, None], cols]
    key = np.abs(inside) if signed else inside
    key = np.where(valid, key, -np.inf)
    # The first largest in the window, as argmax over the masked row gives.
    pick = np.argmax(key, axis=1)
    i = np.where(valid[:, 0], cols[rows, pick], 0)
    i = np.minimum(np.maximum(i, 1), n - 2)
    # Parabolic refinement of the peak's value.
    off = parabolic_peak(profile, i)
    ym, y0, yp = profile[rows, i - 1], profile[rows, i], profile[rows, i + 1]
    return y0 + 0.25 * (yp - ym) * off


@dataclass(frozen=True)
class RevolutionFlags:
    """What :func:`compute_flags` found in each revolution.

    Attributes
    ----------
    flags : list of str
        Comma-separated flags per revolution (empty when clean).
    bad : dict of str to ndarray of bool
        Per acceleration channel: True where that axis's features must not be
        used (a gap, NaN or clipped samples on it, or an odd period).
    """

    flags: list[str]
    bad: dict[str, np.ndarray]


def compute_flags(
    recording: Recording,
    revs: Revolutions,
    settings: FeatureSettings,
    period_history: np.ndarray | None = None,
    spikes: Mapping[str, np.ndarray] | None = None,
) -> RevolutionFlags:
    """The flags of each revolution, and which axes' features it loses
    (:class:`RevolutionFlags`)."""
    flags, bad, _, _ = _flags(recording, revs, settings, period_history, spikes)
    return RevolutionFlags(flags, bad)


@dataclass(frozen=True)
class Despiked:
    """What :func:`despike_recording` gives.

    Attributes
    ----------
    recording : Recording
        With the repaired channels (the same object when there were none).
    spikes : dict of str to ndarray of bool
        Where the spikes were, per acceleration channel that had any.
    """

    recording: Recording
    spikes: dict[str, np.ndarray]


def despike_recording(recording: Recording) -> Despiked:
    """The recording with single-sample spikes repaired on every acceleration axis.

    :func:`smarttire.signal.despike` on each axis; a spike of 100 g moves a
    revolution's deflection by about 2 % and a tangential one can take the
    place of a contact edge, so they are repaired before segmentation and
    integration, and counted for the ``spike_<axis>`` flags.

    Returns
    -------
    Despiked
        The recording with the repaired channels (the same object when there
        were none), and where the spikes were, per acceleration channel that
        had any.
    """
    repaired: dict[str, np.ndarray] = {}
    spikes: dict[str, np.ndarray] = {}
    for name in ACCELERATION_CHANNELS:
        if name in recording:
            clean, where = despike(recording[name])
            if where.any():
                repaired[name], spikes[name] = clean, where
    if not repaired:
        return Despiked(recording, spikes)
    step = f"despike: {sum(int(m.sum()) for m in spikes.values())} samples repaired"
    return Despiked(recording.with_channels(step, **repaired), spikes)


def _flags(
    recording: Recording,
    revs: Revolutions,
    settings: FeatureSettings,
    period_history: np.ndarray | None,
    spikes: Mapping[str, np.ndarray] | None = None,
) -> tuple[list[str], dict[str, np.ndarray], np.ndarray, np.ndarray]:
    time = recording.time
    n_rev = revs.n_revolutions
    period = revs.period
    raised: list[tuple[str, np.ndarray]] = []  # (flag, mask), in the order written

    def flag(mask: np.ndarray, name: str) -> None:
        if mask.any():
            raised.append((name, np.asarray(mask, dtype=bool)))

    flag(revs.spans_gap, FLAG_GAP)
    sensor = recording.metadata.get("sensor", {}) or {}
    # A datasheet (and the simulator) gives the range in g.
    range_g = sensor.get("range")
    limit = float(range_g) * G if range_g else None
    # A revolution with NaN or clipped samples on a channel loses the features
    # that come from that channel (and says so in its flags); the others stand.
    bad: dict[str, np.ndarray] = {}
    for name in ACCELERATION_CHANNELS:
        if name not in recording:
            continue
        x = recording[name]
        axis = name.removeprefix("acc_")
        finite = np.isfinite(x)
        n_nan = (np.zeros(n_rev, dtype=np.int64) if finite.all() else
                 _window_counts(time, ~finite, revs.start, revs.stop))
        flag(n_nan > 0, f"{FLAG_NAN}_{axis}")
        sat = _saturation_counts(time, x, limit, revs.start, revs.stop)
        flag(sat > 0, f"{FLAG_SATURATION}_{axis}")
        if spikes and name in spikes:  # repaired, so the features stand
            n_spikes = _window_counts(time, spikes[name], revs.start, revs.stop)
            flag(n_spikes > 0, f"{FLAG_SPIKE}_{axis}")
        bad[name] = revs.spans_gap | (n_nan > 0) | (sat > 0)
    # A patch missed or invented: the revolution's window is wrong, so is
    # every feature from it.
    clean_period = np.where(revs.spans_gap, np.nan, period)
    odd_period = period_flags(clean_period, settings.period_tolerance, period_history)
    flag(odd_period, FLAG_PERIOD)
    for name in bad:
        bad[name] = bad[name] | odd_period
    duration = revs.contact_duration
    with np.errstate(invalid="ignore"):
        no_edges = ~np.isfinite(duration) | (duration <= 0) | (duration > 0.5 * period)
    flag(no_edges, FLAG_NO_EDGES)
    sound = ~(revs.spans_gap | odd_period | no_edges)
    text = [""] * n_rev
    if raised:
        masks = np.stack([m for _, m in raised])
        for k in np.flatnonzero(masks.any(axis=0)).tolist():
            names = [raised[j][0] for j in np.flatnonzero(masks[:, k]).tolist()]
            text[k] = ",".join(dict.fromkeys(names))
    return text, bad, no_edges, sound


def compute_features(
    recording: Recording,
    revs: Revolutions,
    settings: FeatureSettings,
    rolling_circumference: float | None = None,
    period_history: np.ndarray | None = None,
    spikes: Mapping[str, np.ndarray] | None = None,
) -> pd.DataFrame:
    """Per-revolution features of ``recording`` for the revolutions ``revs``.

    Parameters
    ----------
    recording : Recording
        The recording the revolutions were found in.
    revs : Revolutions
        From :func:`smarttire.revolutions.segment_revolutions`.
    settings : FeatureSettings
        Processing settings.
    rolling_circumference : float, optional
        Distance rolled per revolution [m], to get speed from the period when
        the recording has no ``speed`` channel. Without it (and without a
        channel), the tyre's ``outer_radius`` from the metadata is used, and
        failing that speed and contact length are NaN.
    period_history : ndarray, optional
        Periods of the revolutions before ``revs`` [s] (streaming), for the
        period check (:func:`period_flags`).
    spikes : mapping, optional
        Where :func:`despike_recording` repaired spikes, for the flags.

    Returns
    -------
    pandas.DataFrame
        One row per revolution (see the module docstring for the columns).
    """
    import pandas as pd  # a table for the user: the estimate path has plain columns

    return pd.DataFrame(
        feature_columns(recording, revs, settings, rolling_circumference, period_history,
                        spikes)
    )


def feature_columns(
    recording: Recording,
    revs: Revolutions,
    settings: FeatureSettings,
    rolling_circumference: float | None = None,
    period_history: np.ndarray | None = None,
    spikes: Mapping[str, np.ndarray] | None = None,
) -> dict[str, Any]:
    """:func:`compute_features` as plain columns (name → array), no DataFrame."""
    return _feature_columns(recording, revs, settings, rolling_circumference, period_history,
                            spikes)[0]


def _feature_columns(
    recording: Recording,
    revs: Revolutions,
    settings: FeatureSettings,
    rolling_circumference: float | None,
    period_history: np.ndarray | None,
    spikes: Mapping[str, np.ndarray] | None,
) -> tuple[dict[str, Any], dict[str, np.ndarray], np.ndarray]:
    """The feature columns, the per-axis bad masks and the sound mask."""
    time = recording.time
    n_rev = revs.n_revolutions
    period = revs.period
    flag_text, bad, no_edges, sound = _flags(recording, revs, settings, period_history, spikes)
    duration = revs.contact_duration
    duration = np.where(no_edges | bad["acc_tangential"], np.nan, duration)

    # Speed: the wheel speed channel when there is one, else circumference / period.
    implausible = np.zeros(n_rev, dtype=bool)
    if "speed" in recording:
        speed = _window_means(time, recording["speed"], revs.start, revs.stop)
        speed = _plausible(speed, "speed", implausible)
    else:
        if rolling_circumference is None:
            radius = (recording.metadata.get("tire", {}) or {}).get("outer_radius")
            rolling_circumference = 2 * np.pi * float(radius) if radius else None
        speed = (
            rolling_circumference / period
            if rolling_circumference is not None
            else np.full(n_rev, np.nan)
        )

    n = settings.n_points
    rotation = _Rotation(revs)
    with np.errstate(invalid="ignore"):
        # The patch centre's column, and the patch's columns at the wheel's
        # speed there (on a steady wheel: (centre − start)/period·n, and
        # duration/period·n).
        centre_col = np.round(rotation.column(revs.centre, revs, n))
        half = np.where(np.isfinite(duration), duration, 0.1 * period) / period * n
        if not rotation.steady:
            half *= rotation.speed_ratio()
    lo = np.minimum(np.maximum(centre_col - 1.0 * half, 1), n - 2)
    hi = np.minimum(np.maximum(centre_col + 1.0 * half, 1), n - 2)
    radial_deflection, lateral_deflection, lateral_slope = _profile_features(
        recording, revs, settings, lo, hi, duration, speed, rotation)

    radial_deflection = np.where(bad["acc_radial"], np.nan, radial_deflection)
    if "acc_lateral" in bad:
        lateral_deflection = np.where(bad["acc_lateral"], np.nan, lateral_deflection)
        lateral_slope = np.where(bad["acc_lateral"], np.nan, lateral_slope)
    speed = np.where(revs.spans_gap, np.nan, speed)
    period_out = np.where(revs.spans_gap, np.nan, period)

    table: dict[str, Any] = {
        "revolution": np.arange(n_rev),
        "time": revs.centre,
        "period": period_out,
        "speed": speed,
        "contact_duration": duration,
        "contact_fraction": duration / period,
        "contact_length": duration * speed,
        "radial_deflection": radial_deflection,
        "lateral_deflection": lateral_deflection,
        "lateral_slope": lateral_slope,
    }
    # The dynamic load is felt by the liner as it passes the patch: averaged
    # over the patch (edge to edge), not over the revolution, since a road's
    # dynamic load moves at up to 15 Hz, within one revolution.
    with np.errstate(invalid="ignore"):
        edges = np.isfinite(revs.leading) & np.isfinite(revs.trailing) & (
            revs.trailing > revs.leading)
    patch_lo = np.where(edges, revs.leading, revs.centre - 0.03 * period)
    patch_hi = np.where(edges, revs.trailing, revs.centre + 0.03 * period)
    for name in CARRIED_CHANNELS:
        if name == "load_dynamic" and name in recording:
            table[name] = _window_means(time, recording[name], patch_lo, patch_hi)
        elif name in recording:
            table[name] = _window_means(time, recording[name], revs.start, revs.stop)
        elif recording.constant(name) is not None:
            table[name] = np.full(n_rev, recording.constant(name))
        else:
            continue
        table[name] = _plausible(table[name], name, implausible)
    if "speed" in recording:
        table["speed_channel"] = speed
    table["flags"] = flag_text
    if implausible.any():
        sound = sound & ~implausible
    return table, bad, sound


def _plausible(values: np.ndarray, name: str, implausible: np.ndarray) -> np.ndarray:
    """``values`` (channel ``name``'s revolution means) with NaN where their
    magnitude is over :data:`PLAUSIBLE_LIMITS` or infinite; those revolutions
    are set in ``implausible``."""
    with np.errstate(invalid="ignore"):
        beyond = np.abs(values) > PLAUSIBLE_LIMITS[name]
    if not beyond.any():
        return values
    implausible |= beyond
    return np.where(beyond, np.nan, values)


def _slope_bounds(
    revs: Revolutions, duration: np.ndarray, settings: FeatureSettings, n: int,
    rotation: _Rotation,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The times and the grid columns (with a margin of two) of the stretch
    :func:`_initial_slope` fits: ``t0, t1, lo, hi``."""
    t0 = revs.leading
    t1 = t0 + settings.slope_fraction * duration
    with np.errstate(invalid="ignore", divide="ignore"):
        lo = np.floor(rotation.column(t0, revs, n)) - 2.0
        hi = np.ceil(rotation.column(t1, revs, n)) + 2.0
    return t0, t1, lo, hi


def _column_width(n: int, lo: np.ndarray, hi: np.ndarray) -> int:
    """The width :func:`_column_windows` gives the windows [lo, hi]."""
    return int(_column_windows(n, lo, hi)[0].shape[1])


#: Revolutions resampled, integrated and measured at a time: the arrays of a
#: block (256 × 512 points, 1 MB) stay in the cache between the steps, where
#: those of a whole drive (10⁵ revolutions and more) would go through memory
#: at each. Each revolution's numbers are the same whatever the block.
REVOLUTION_BLOCK = 256


def _profile_features(
    recording: Recording,
    revs: Revolutions,
    settings: FeatureSettings,
    lo: np.ndarray,
    hi: np.ndarray,
    duration: np.ndarray,
    speed: np.ndarray,
    rotation: _Rotation | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``radial_deflection``, ``lateral_deflection`` and ``lateral_slope`` of
    every revolution (NaN without a lateral channel), from the profiles on the
    angle grid, :data:`REVOLUTION_BLOCK` revolutions at a time.

    What spans the revolutions is found once for all of them: the drift
    slopes (as :meth:`AngleGrid.displacement` takes them) and the width of the
    slope's columns (so each row's sums run over the same columns as they
    would for the whole table at once).
    """
    n_rev = revs.n_revolutions
    n = settings.n_points
    radial = np.full(n_rev, np.nan)
    lateral = np.full(n_rev, np.nan)
    slope = np.full(n_rev, np.nan)
    if n_rev == 0:
        return radial, lateral, slope
    time = recording.time
    acc_lateral = recording.acc_lateral
    rotation = _Rotation(revs) if rotation is None else rotation
    cells = bool(settings.anti_alias)
    whole = AngleGrid(time, revs, n, rotation, cells) if n_rev <= REVOLUTION_BLOCK else None
    drift_grid = whole if whole is not None else _DriftWindows(time, revs, rotation)
    if acc_lateral is not None:
        radial_drift, lateral_drift = drift_grid.drifts([recording.acc_radial, acc_lateral])
    else:
        radial_drift, lateral_drift = drift_grid.drift(recording.acc_radial), None
    slope_width = None
    if acc_lateral is not None and whole is None:
        slope_width = _column_width(
            n, *_slope_bounds(revs, duration, settings, n, rotation)[2:])
    for first in range(0, n_rev, REVOLUTION_BLOCK):
        rows = slice(first, first + REVOLUTION_BLOCK)
        block = revs if whole is not None else revs.subset(rows)
        turning = rotation if whole is not None else rotation.subset(rows)
        grid = whole if whole is not None else AngleGrid(time, block, n, turning, cells)
        patch = _column_windows(n, lo[rows], hi[rows])
        profile = grid.displacement(recording.acc_radial, settings.n_drop, radial_drift[rows])
        radial[rows] = _peak_value(_finite_or_zero(profile), lo[rows], hi[rows], signed=False,
                                   windows=patch)
        if acc_lateral is not None and lateral_drift is not None:
            lat = _finite_or_zero(
                grid.displacement(acc_lateral, settings.n_drop, lateral_drift[rows]))
            lateral[rows] = _peak_value(lat, lo[rows], hi[rows], signed=True, windows=patch)
            slope[rows] = _initial_slope(lat, block, duration[rows], speed[rows], settings,
                                         slope_width, turning)
    return radial, lateral, slope


def _initial_slope(
    lat: np.ndarray,
    revs: Revolutions,
    duration: np.ndarray,
    speed: np.ndarray,
    settings: FeatureSettings,
    width: int | None = None,
    rotation: _Rotation | None = None,
) -> np.ndarray:
    """Least-squares slope of the lateral profile against rolled distance [m/m].

    Over the grid points whose time lies from the leading edge to
    ``slope_fraction`` of the patch after it; only the columns around that
    stretch are touched (a margin of two each side, then the exact test on
    each point's time). ``width``: the columns per row (by default the
    widest stretch's; a block of a longer table is given the table's, so
    that its sums run over the same columns). The rolled distance is that
    of the angle: the speed times the steady grid's time.
    """
    n = lat.shape[1]
    frac = _grid_fractions(n)
    start, period = revs.start, revs.period
    rotation = _Rotation(revs) if rotation is None else rotation
    t0, t1, lo, hi = _slope_bounds(revs, duration, settings, n, rotation)
    cols, valid = _column_windows(n, lo, hi, width)
    rows = np.arange(lat.shape[0])[:, None]
    steady = start[:, None] + period[:, None] * frac[cols]
    t = steady
    if not rotation.steady:  # when the wheel is at each column's angle
        t = steady + (0.5 * rotation.d[:, None]
                      + rotation.delay(2.0 * np.pi * frac[cols] - np.pi))
    with np.errstate(invalid="ignore"):
        mask = valid & (t >= t0[:, None]) & (t <= t1[:, None])
    # Distance rolled from the leading edge; the speed cancels out of the
    # slope's sign but sets its unit (m of deflection per m rolled).
    v = np.where(np.isfinite(speed), speed, np.nan)[:, None]
    x = (steady - start[:, None]) * v
    y = lat[rows, cols]
    w = mask.astype(np.float64)
    nw = w.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        x = _finite_or_zero(x)
        xm = (w * x).sum(axis=1) / nw
        ym = (w * y).sum(axis=1) / nw
        dx = x - xm[:, None]
        dy = y - ym[:, None]
        slope = (w * dx * dy).sum(axis=1) / (w * dx * dx).sum(axis=1)
    return np.where((nw >= 3) & np.isfinite(v[:, 0]), slope, np.nan)


def extract_features(
    recording: Recording,
    settings: FeatureSettings | None = None,
    rolling_circumference: float | None = None,
) -> pd.DataFrame:
    """Segment ``recording`` into revolutions and compute their features.

    Convenience for :func:`despike_recording`, :func:`segment_revolutions`
    and :func:`compute_features`.
    """
    settings = settings or FeatureSettings()
    recording, spikes, revs = _despiked_revolutions(recording)
    return compute_features(recording, revs, settings, rolling_circumference, spikes=spikes)


def _despiked_revolutions(
    recording: Recording,
) -> tuple[Recording, dict[str, np.ndarray], Revolutions]:
    """The recording with its spikes repaired, where they were, and its revolutions."""
    despiked = despike_recording(recording)
    recording, spikes = despiked.recording, despiked.spikes
    revs = segment_revolutions(recording.time, recording.acc_radial,
                               recording.acc_tangential, recording.sample_rate)
    return recording, spikes, revs


# -- the one front end: features and windows of signal, per revolution ---------------

#: Acceleration channels that are resampled around the patch when present.
WINDOW_CHANNELS = (
    "acc_radial",
    "acc_tangential",
    "acc_lateral",
    "acc_radial_shoulder_left",
    "acc_radial_shoulder_right",
)


def has_flag(flags: Any, names: tuple[str, ...]) -> np.ndarray:
    """True per revolution whose comma-separated ``flags`` hold one of ``names``
    (``nan`` matches ``nan_radial``: a flag name is matched up to its axis).

    >>> has_flag(["", "spike_radial", "gap,out_of_range"], ("spike",)).tolist()
    [False, True, False]
    """
    out = np.zeros(len(flags), dtype=bool)
    for k, text in enumerate(flags):
        if text:
            for item in str(text).split(","):
                if item in names or item.split("_", 1)[0] in names:
                    out[k] = True
                    break
    return out


def sound_revolutions(flags: Any) -> np.ndarray:
    """True per revolution without a gap, period or edge flag (:data:`UNSOUND_FLAGS`).

    The one definition of a clean revolution for fitting: its window of
    signal is right, so every feature that is finite can be used.

    >>> sound_revolutions(["", "spike_radial", "gap", "no_edges,nan_lateral"]).tolist()
    [True, True, False, False]
    """
    return ~has_flag(flags, UNSOUND_FLAGS)


def faulty_revolutions(flags: Any) -> np.ndarray:
    """True per revolution with a sensor fault (:data:`FAULT_FLAGS`). An
    unsound or spiked one never updates a tracker; a NaN or saturated axis
    withholds the measurements read from it.

    >>> faulty_revolutions(["", "spike_radial", "out_of_range"]).tolist()
    [False, True, False]
    """
    return has_flag(flags, FAULT_FLAGS)


@dataclass(frozen=True)
class WindowSettings:
    """Where the signal is resampled around each contact patch.

    Attributes
    ----------
    n_points : int
        Points per revolution of the angle grid (the window's spacing is one
        revolution over ``n_points``).
    half_width : float
        Half-width of the window around the patch centre, as a fraction of
        the revolution (0.1: ±36°, about three patch lengths each side).
    """

    n_points: int = 1024
    half_width: float = 0.1

    @property
    def n_window(self) -> int:
        """Points in the window (the centre is point ``n_window // 2``)."""
        return 2 * round(self.half_width * self.n_points)

    def angle(self) -> np.ndarray:
        """Angle of each window point from the patch centre [rad]."""
        return _window_angle(self.n_window, self.n_points).copy()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> WindowSettings:
        """From :meth:`to_dict`; unknown keys raise ``ValueError``."""
        unknown = set(data) - {f.name for f in fields(cls)}
        if unknown:
            raise ValueError(f"unknown window settings: {', '.join(sorted(unknown))}")
        return cls(**checked_settings(data, WINDOW_LIMITS, asdict(cls())))


@functools.lru_cache(maxsize=16)
def _window_angle(m: int, n_points: int) -> np.ndarray:
    """:meth:`WindowSettings.angle`, made once per window (the methods ask for
    it several times a revolution)."""
    return 2.0 * np.pi * (np.arange(m) - m // 2) / n_points


def is_dataframe(value: Any) -> bool:
    """Whether ``value`` is a :class:`pandas.DataFrame`, without importing pandas
    (not imported yet: then it is not one)."""
    pandas = sys.modules.get("pandas")
    return pandas is not None and isinstance(value, pandas.DataFrame)


class RevolutionData:
    """Revolutions as every estimator sees them: features and windows of signal.

    Parameters
    ----------
    columns : mapping of str to array, or pandas.DataFrame
        One value per revolution: the columns of :func:`compute_features`
        (``period`` [s], ``speed`` [m/s], ``contact_length`` [m],
        ``radial_deflection`` [m], ``pressure`` [kPa], the label means,
        ``flags``, ...), ``omega`` (2π/period [rad/s]) and, for a campaign,
        ``recording``.
    windows : dict of str to ndarray, optional
        Per acceleration channel present (:data:`WINDOW_CHANNELS`), shape
        ``(n_revolutions, settings.n_window)``: the channel [m/s²] linearly
        interpolated on the angle grid centred on the patch centre. Rows of
        revolutions that are unsound, or flagged NaN or saturated on that
        axis, are NaN.
    settings : WindowSettings, optional

    Columns are plain arrays (no DataFrame is made unless :attr:`table` is
    asked for), so a stream of a few revolutions at a time stays cheap.
    """

    def __init__(
        self,
        columns: Any = None,
        windows: Mapping[str, np.ndarray] | None = None,
        settings: WindowSettings | None = None,
    ) -> None:
        if columns is None:
            columns = {}
        if is_dataframe(columns):
            columns = {str(k): columns[k].to_numpy() for k in columns.columns}
        self.columns: dict[str, Any] = dict(columns)
        self.windows: dict[str, np.ndarray] = dict(windows or {})
        self.settings = settings or WindowSettings()
        lengths = {len(v) for v in self.columns.values()}
        if len(lengths) > 1:
            raise ValueError(f"columns of different lengths: {sorted(lengths)}")
        self._n = lengths.pop() if lengths else 0

    def __len__(self) -> int:
        return self._n

    @property
    def n_revolutions(self) -> int:
        """Number of revolutions."""
        return self._n

    @property
    def table(self) -> pd.DataFrame:
        """The columns as a DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.columns)

    def __contains__(self, name: str) -> bool:
        return name in self.columns or name in self.windows

    def has(self, name: str) -> bool:
        """True when ``name`` is a window, or a column with a finite value
        (with no revolutions: when the window or column exists)."""
        if self._n == 0:
            return name in self
        if name in self.windows:
            return bool(np.isfinite(self.windows[name]).any())
        if name in self.columns:
            try:
                values = np.asarray(self.columns[name], dtype=np.float64)
            except (TypeError, ValueError):
                return True
            return bool(np.isfinite(values).any())
        return False

    def column(self, name: str) -> np.ndarray:
        """Column ``name`` as floats (NaN where it is absent)."""
        if name not in self.columns:
            return np.full(self._n, np.nan)
        return np.asarray(self.columns[name], dtype=np.float64)

    def flags(self) -> list[str]:
        """The ``flags`` text per revolution (empty strings without a column)."""
        if "flags" not in self.columns:
            return [""] * self._n
        return [str(f) for f in self.columns["flags"]]

    def clean(self) -> np.ndarray:
        """True for sound revolutions (:func:`sound_revolutions`)."""
        if "sound" in self.columns:
            return np.asarray(self.columns["sound"], dtype=bool)
        return sound_revolutions(self.flags())

    def faulty(self) -> np.ndarray:
        """True for revolutions with a sensor fault (:func:`faulty_revolutions`)."""
        return faulty_revolutions(self.flags())

    def with_columns(self, **columns: Any) -> RevolutionData:
        """A copy with ``columns`` added or replaced (windows shared)."""
        return RevolutionData({**self.columns, **columns}, self.windows, self.settings)

    def take(self, index: Any) -> RevolutionData:
        """The revolutions at ``index`` (a boolean mask or integer positions)."""
        idx = np.arange(self._n)[np.asarray(index)]
        cols = {}
        for k, v in self.columns.items():
            cols[k] = [v[i] for i in idx] if isinstance(v, list) else np.asarray(v)[idx]
        return RevolutionData(cols, {k: v[idx] for k, v in self.windows.items()},
                              self.settings)

    def groups(self) -> Any:
        """Positions of each recording's revolutions, in order (one group
        when there is no ``recording`` column)."""
        if "recording" not in self.columns or self._n == 0:
            yield np.arange(self._n)
            return
        rec = np.asarray(self.columns["recording"])
        starts = np.flatnonzero(np.r_[True, rec[1:] != rec[:-1]])
        stops = np.r_[starts[1:], rec.size]
        for lo, hi in zip(starts, stops, strict=True):
            yield np.arange(lo, hi)

    @classmethod
    def concat(cls, parts: Any) -> RevolutionData:
        """Join several recordings' data; ``recording`` numbers them from 0."""
        parts = list(parts)
        if not parts:
            return cls()
        settings = parts[0].settings
        if any(p.settings != settings for p in parts):
            raise ValueError("RevolutionData of different window settings cannot be joined")
        names = list(dict.fromkeys(k for p in parts for k in p.columns if k != "recording"))
        columns: dict[str, Any] = {}
        for name in names:
            pieces = []
            for p in parts:
                if name in p.columns:
                    v = p.columns[name]
                    pieces.append(np.asarray(v, dtype=object) if name == "flags" else
                                  np.asarray(v))
                else:
                    pieces.append(np.full(len(p), np.nan))
            joined = np.concatenate(pieces) if pieces else np.zeros(0)
            columns[name] = [str(x) for x in joined] if name == "flags" else joined
        columns["recording"] = np.concatenate(
            [np.full(len(p), i, dtype=np.int64) for i, p in enumerate(parts)]
        )
        common = set.intersection(*(set(p.windows) for p in parts))
        windows = {k: np.concatenate([p.windows[k] for p in parts]) for k in sorted(common)}
        return cls(columns, windows, settings)


def signal_windows(
    recording: Recording,
    revs: Revolutions,
    window: WindowSettings,
    bad: Mapping[str, np.ndarray],
    sound: np.ndarray,
    channels: Any = None,
) -> dict[str, np.ndarray]:
    """Each acceleration channel resampled on the angle grid around each patch centre.

    Returns ``{channel: (n_revolutions, window.n_window)}`` [m/s²] for the
    channels of :data:`WINDOW_CHANNELS` present (of ``channels``, when
    given); rows of unsound revolutions, of revolutions whose axis is bad
    (NaN, saturated), or with a non-finite sample, are NaN.
    """
    m = window.n_window
    wanted = WINDOW_CHANNELS if channels is None else tuple(channels)
    present = [name for name in WINDOW_CHANNELS if name in recording and name in wanted]
    if not present:
        return {}
    if revs.n_revolutions == 0:
        return {name: np.zeros((0, m)) for name in present}
    hw = m / (2.0 * window.n_points)
    period = revs.period
    # A steady wheel's window: centre ± hw·period, in equal steps of time;
    # then each point moved to when the wheel is at its angle (_Rotation).
    first_t, last_t = revs.centre - hw * period, revs.centre + hw * period
    span_t = last_t - first_t
    frac = _grid_fractions(m)
    theta = _window_angle(m, window.n_points)
    rotation = _Rotation(revs)
    n_rev = revs.n_revolutions

    def samples(rows: slice) -> _Samples:
        t = first_t[rows, None] + span_t[rows, None] * frac[None, :]
        if not rotation.steady:
            t += rotation.delay(theta[None, :], rows)
        return _Samples(recording.time, t, t.shape)

    if n_rev <= REVOLUTION_BLOCK:
        grid = samples(slice(None))
        out = {name: grid.resample(recording[name]) for name in present}
    else:  # block by block (see REVOLUTION_BLOCK): the grid's indices stay in the cache
        out = {name: np.empty((n_rev, m)) for name in present}
        for first in range(0, n_rev, REVOLUTION_BLOCK):
            rows = slice(first, first + REVOLUTION_BLOCK)
            grid = samples(rows)
            for name in present:
                out[name][rows] = grid.resample(recording[name])
    for name in present:
        values = out[name]
        rows_bad = ~sound | ~np.isfinite(values).all(axis=1)
        if name in bad:
            rows_bad |= bad[name]
        values[rows_bad] = np.nan
    return out


def front_end(
    recording: Recording,
    settings: FeatureSettings | None = None,
    window: WindowSettings | None = None,
    rolling_circumference: float | None = None,
    *,
    revs: Revolutions | None = None,
    period_history: np.ndarray | None = None,
    spikes: Mapping[str, np.ndarray] | None = None,
    window_channels: Any = None,
) -> RevolutionData:
    """The one front end: revolutions, their features and windows of signal.

    Every estimation path (calibrate, estimate, stream, batch, compare, the
    report) calls this, so every method sees the same despiked signal, the
    same segmentation, the same features and one definition of a sound
    revolution.

    Parameters
    ----------
    recording : Recording
    settings : FeatureSettings, optional
    window : WindowSettings, optional
    rolling_circumference : float, optional
        Distance rolled per revolution [m], for speed from the period.
    revs : Revolutions, optional
        Revolutions already found in ``recording`` (a stream's buffer); then
        ``recording`` must be despiked already and ``spikes`` given.
    period_history : ndarray, optional
        Periods before ``revs`` [s] (streaming).
    spikes : mapping, optional
        Where spikes were repaired (with ``revs``).
    window_channels : iterable of str, optional
        The channels to resample around each patch (default: every one
        present); a model whose methods read no window asks for none, which
        saves most of the cost.

    Returns
    -------
    RevolutionData
        Columns of :func:`compute_features`, ``omega`` [rad/s] and ``sound``.
    """
    settings = settings or FeatureSettings()
    window = window or WindowSettings()
    if revs is None:
        recording, spikes, revs = _despiked_revolutions(recording)
    columns, bad, sound = _feature_columns(recording, revs, settings, rolling_circumference,
                                           period_history, spikes)
    with np.errstate(divide="ignore", invalid="ignore"):
        columns["omega"] = 2.0 * np.pi / np.asarray(columns["period"], dtype=np.float64)
    columns["sound"] = sound
    windows = signal_windows(recording, revs, window, bad, sound, window_channels)
    return RevolutionData(columns, windows, window)
