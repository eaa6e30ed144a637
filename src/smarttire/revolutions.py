"""Segmentation of a recording into wheel revolutions, and the contact edges.

Pure functions on arrays. A revolution is cut at a stable event of each wheel
turn, the contact patch (Singh & Taheri, section 4): inside the patch the liner
is flat and the radial reading falls from about v²/R to about 0, a dip deeper
than anything noise, offset or gravity (±1 g) can make at road speeds. Below
them gravity can: it moves the reading by ±1 g over each turn, so a dip it
makes alone reaches 2 g under the level, and a patch is looked for only where
the level exceeds ``2 g / (1 − threshold)`` (:func:`lowest_level`; 4 g at the
default threshold, about 13 km/h on a 0.35 m radius). Slower, no patch is
found and no revolution made: the trackers hold. The
patch centre is the midpoint of the two crossings of half the local level,
interpolated between samples; the level is the median of the radial reading
over the previous 0.1 s block, so it follows speed changes and needs no look
ahead. Revolution ``k`` runs from the
midpoint between patch centres ``k-1`` and ``k`` to the midpoint between ``k``
and ``k+1``: its patch sits in the middle, and the first and last patch of each
contiguous stretch (partial revolutions) are dropped.

Leading and trailing edges come from the tangential acceleration's two
opposite peaks around each patch (section 4.1), located to a fraction of a
sample by fitting a parabola through the peak sample and its neighbours.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, fields

import numpy as np

from smarttire.constants import GAP_FACTOR, G
from smarttire.signal import STEP_CHUNK

__all__ = [
    "Revolutions",
    "contact_edges",
    "contiguous_segments",
    "find_patch_centres",
    "level_horizon",
    "lowest_level",
    "parabolic_peak",
    "radial_sign_note",
    "segment_revolutions",
]

#: Fraction of the local radial level below which a sample is inside the patch.
DIP_THRESHOLD = 0.5
#: Length of the blocks whose median gives the local radial level [s].
LEVEL_BLOCK = 0.1
#: Samples of a block the level's median is taken over.
LEVEL_SAMPLES = 64
#: Shortest dip that is a contact patch [s] (shorter ones are spikes).
MIN_PATCH_DURATION = 0.001
#: Dips closer than this [s] are one patch split by noise.
MERGE_GAP = 0.0005
#: Width of the moving average applied before the dip is searched [s].
SMOOTHING = 0.0005
#: Longest revolution [s]: patches further apart (below about 7 km/h, or
#: across a long gap) make no revolution.
MAX_PERIOD = 1.0


@dataclass(frozen=True)
class Revolutions:
    """Revolutions found in a recording (one entry per revolution).

    Attributes
    ----------
    centre : ndarray
        Time of the contact patch centre [s].
    start, stop : ndarray
        Start and end of the revolution [s]: midpoints to the neighbouring
        patch centres.
    leading, trailing : ndarray
        Times of the leading and trailing edge peaks of the tangential
        acceleration [s] (NaN where they could not be found).
    spans_gap : ndarray of bool
        True where a gap in time lies inside the revolution: its samples are
        not contiguous and it must not be integrated.
    next_end : ndarray
        Time the next patch's dip ends [s]: everything about the revolution is
        known once the data reach past it (the streaming estimator waits so).
    """

    centre: np.ndarray
    start: np.ndarray
    stop: np.ndarray
    leading: np.ndarray
    trailing: np.ndarray
    spans_gap: np.ndarray
    next_end: np.ndarray

    def subset(self, index: np.ndarray | slice) -> Revolutions:
        """The revolutions at ``index`` (a mask, indices or a slice)."""
        return Revolutions(
            *(np.asarray(getattr(self, f.name))[index] for f in fields(self))
        )

    @property
    def n_revolutions(self) -> int:
        """Number of revolutions."""
        return int(self.centre.size)

    @property
    def period(self) -> np.ndarray:
        """Duration of each revolution [s]."""
        return self.stop - self.start

    @property
    def contact_duration(self) -> np.ndarray:
        """Time between the leading and trailing edge peaks [s]."""
        return self.trailing - self.leading


def contiguous_segments(
    time: np.ndarray, sample_rate: float, gap_factor: float = GAP_FACTOR
) -> list[tuple[int, int]]:
    """Index ranges ``[lo, hi)`` of the stretches of ``time`` without gaps.

    Examples
    --------
    >>> import numpy as np
    >>> contiguous_segments(np.array([0.0, 0.1, 0.2, 0.9, 1.0]), 10.0)
    [(0, 3), (3, 5)]
    """
    if time.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(time) > gap_factor / sample_rate) + 1
    edges = [0, *breaks.tolist(), int(time.size)]
    return [(edges[i], edges[i + 1]) for i in range(len(edges) - 1)]


def _steps_over(time: np.ndarray, limit: float) -> np.ndarray:
    """``flatnonzero(diff(time) > limit)``, a chunk of
    :data:`~smarttire.signal.STEP_CHUNK` samples at a time (no step array of
    the length of the recording)."""
    n = time.size - 1
    if n <= STEP_CHUNK:
        return np.flatnonzero(np.diff(time) > limit)
    step_buf = np.empty(STEP_CHUNK)
    mask_buf = np.empty(STEP_CHUNK, dtype=bool)
    found = []
    for lo in range(0, n, STEP_CHUNK):
        k = min(STEP_CHUNK, n - lo)
        step, mask = step_buf[:k], mask_buf[:k]
        np.subtract(time[lo + 1 : lo + 1 + k], time[lo : lo + k], out=step)
        np.greater(step, limit, out=mask)
        where = np.flatnonzero(mask)
        if where.size:
            found.append(where + lo)
    return np.concatenate(found) if found else np.zeros(0, dtype=np.intp)


def _moving_average(x: np.ndarray, width: int) -> np.ndarray:
    if width <= 1:
        return x
    kernel = np.full(width, 1.0 / width)
    # "same" by hand: numpy's gives max(len) samples when x is the shorter.
    lead = (width - 1) // 2
    return np.convolve(x, kernel, mode="full")[lead : lead + x.size]


def _blocks(
    time: np.ndarray, t_ref: float, contiguous: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """First sample index and id of each level block holding samples.

    Block ``j`` covers ``[t_ref + j·LEVEL_BLOCK, t_ref + (j+1)·LEVEL_BLOCK)``;
    it is found by a search over the block edges, not a pass over every sample.
    The edges are searched per stretch between jumps in time longer than
    :data:`MAX_PERIOD` [s], so the work and memory follow the samples and never
    the length of a jump (one time stamp off by 1e9 s would otherwise ask for
    1e10 block edges).
    """
    # ``contiguous``: the caller knows no step exceeds MAX_PERIOD (a stretch
    # without gaps), which saves a pass over the times.
    jumps = np.zeros(0, dtype=np.intp) if contiguous else _steps_over(time, MAX_PERIOD) + 1
    bounds = [0, *jumps.tolist(), int(time.size)]
    starts: list[np.ndarray] = []
    block_ids: list[np.ndarray] = []
    for i in range(len(bounds) - 1):
        lo, hi = bounds[i], bounds[i + 1]
        stretch = time[lo:hi]
        first = math.floor((float(stretch[0]) - t_ref) / LEVEL_BLOCK)
        last = math.floor((float(stretch[-1]) - t_ref) / LEVEL_BLOCK)
        ids = np.arange(first, last + 1)  # at most MAX_PERIOD / LEVEL_BLOCK per sample
        cuts = np.searchsorted(stretch, t_ref + ids[1:] * LEVEL_BLOCK, side="left")
        edges = np.empty(cuts.size + 2, dtype=np.intp)
        edges[0], edges[1:-1], edges[-1] = 0, cuts, stretch.size
        # Block ids[j] holds samples edges[j] .. edges[j+1]-1; keep the non-empty ones.
        keep = edges[1:] > edges[:-1]
        starts.append(edges[:-1][keep] + lo)
        block_ids.append(ids[keep])
    if len(starts) == 1:
        return starts[0], block_ids[0]
    return np.concatenate(starts), np.concatenate(block_ids)


def _block_level(
    time: np.ndarray, x: np.ndarray, t_ref: float, sample_rate: float
) -> np.ndarray:
    """Local radial level per sample (see :func:`_block_levels`)."""
    level, sizes = _block_levels(time, x, t_ref, sample_rate)
    return np.repeat(level, sizes)


def _block_levels(
    time: np.ndarray, x: np.ndarray, t_ref: float, sample_rate: float,
    contiguous: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Local radial level per time block, and the blocks' sizes in samples.

    The level of a block is the median of the previous block. Blocks are
    ``LEVEL_BLOCK`` long and aligned on ``t_ref`` (by default time 0 of the
    recording's clock), so the same sample falls in the same block however
    the data arrive: whole, in chunks from a file, or streamed.
    Each block's level is the median of the block before it (causal: a
    streaming estimator need not wait), or its own where there is no
    complete block before it (the start of a stretch). The median is taken
    over ``LEVEL_SAMPLES`` samples spread evenly over the block: the level is
    smooth, so that is as good as all of them, and much cheaper.
    """
    starts, ids = _blocks(time, t_ref, contiguous)
    sizes = np.empty(starts.size, dtype=np.intp)
    sizes[:-1] = starts[1:] - starts[:-1]
    sizes[-1] = time.size - starts[-1]
    offsets = (np.arange(LEVEL_SAMPLES)[None, :] * sizes[:, None]) // LEVEL_SAMPLES
    values = x[starts[:, None] + offsets]
    finite = np.isfinite(values)
    if finite.all():
        medians = np.median(values, axis=1)
    else:
        medians = np.array([np.median(v[f]) if f.any() else np.nan
                            for v, f in zip(values, finite, strict=True)])
    full = 0.5 * LEVEL_BLOCK * sample_rate
    causal = np.zeros(ids.size, dtype=bool)
    causal[1:] = (ids[1:] == ids[:-1] + 1) & (sizes[:-1] >= full)
    before = np.empty_like(medians)
    before[:1], before[1:] = medians[:1], medians[:-1]
    level = np.where(causal, before, medians)
    return level, sizes


def level_horizon(time: np.ndarray, sample_rate: float, t_ref: float = 0.0) -> float:
    """Time up to which :func:`find_patch_centres` on ``time`` is final.

    The last block's level is final once it starts (it is the median of the
    block before), unless it is the first of a stretch: then its own median,
    which changes until the block is complete. Detection also looks
    ``SMOOTHING`` ahead.
    """
    if time.size == 0:
        return -np.inf
    starts, ids = _blocks(time, t_ref)
    first_of_last = int(starts[-1])
    contiguous = first_of_last > 0 and (
        time[first_of_last] - time[first_of_last - 1] <= GAP_FACTOR / sample_rate
    )
    previous_size = int(starts[-1] - starts[-2]) if starts.size > 1 else 0
    causal = (
        contiguous
        and starts.size > 1
        and ids[-2] == ids[-1] - 1
        and previous_size >= 0.5 * LEVEL_BLOCK * sample_rate
    )
    # Look-ahead: the smoothing, and the spike filter's few samples.
    end = float(time[-1]) - max(2.0 * SMOOTHING, 4.0 / sample_rate)
    return end if causal else min(end, float(time[first_of_last]))


def lowest_level(threshold: float = DIP_THRESHOLD) -> float:
    """Lowest radial level [m/s²] at which patches are looked for.

    Gravity turns with the sensor and moves the radial reading between
    ``level − g`` and ``level + g`` over a revolution; a block whose level
    was taken near ``level + g`` then sees the reading fall 2 g under it
    without any patch. The mark ``threshold·level`` is below that only when
    ``level − 2 g > threshold·level``, so at ``2 g / (1 − threshold)``.
    """
    return 2.0 * G / (1.0 - threshold) if threshold < 1.0 else math.inf


def radial_sign_note(mean_radial: float) -> str:
    """What to say of a recording without revolutions whose radial reading
    averages ``mean_radial`` [m/s²]: '' unless that is below −2 g.

    Away from the patch a radial axis reads the centripetal acceleration
    +v²/R (outward positive), over 4 g wherever patches are looked for
    (:func:`lowest_level`), and gravity averages out over
    a turn; standing, it reads about ±1 g. A mean below −2 g is an axis read
    the other way round (a logger's inward-positive convention, or a sensor
    mounted upside down), which no dip of the segmentation can find.
    """
    if not mean_radial < -0.5 * lowest_level():
        return ""
    return (f". acc_radial averages {mean_radial / G:+.1f} g: a turning wheel's radial axis "
            "reads about +v²/R (outward positive), so this one reads the other way round. "
            "Invert it with a channel map, --channels MAP.toml: keep_unmapped = true, and "
            "under [channels.acc_radial] its source and invert = true")


def find_patch_centres(
    time: np.ndarray,
    acc_radial: np.ndarray,
    sample_rate: float,
    threshold: float = DIP_THRESHOLD,
    t_ref: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Contact patch centres in one contiguous stretch of radial acceleration.

    Every decision is local in time (the level of the previous block, a dip's
    own width, the gap to its neighbour), so the result for a patch depends on
    the samples around it and not on where a recording or a block starts:
    the streaming estimator relies on this.

    Parameters
    ----------
    time : ndarray
        Sample times [s], contiguous (no gaps).
    acc_radial : ndarray
        Radial specific force [m/s²], positive toward the wheel axis.
    sample_rate : float
        [Hz].
    threshold : float
        Fraction of the local level that marks the patch (default 0.5).
    t_ref : float
        Time the level blocks are aligned on [s] (default 0: the recording's
        clock, so that chunks and streams of it agree).

    Returns
    -------
    centres : ndarray
        Patch centre times [s].
    widths : ndarray
        Time between the two threshold crossings of each patch [s].
    """
    return _find_patch_centres(time, acc_radial, sample_rate, threshold, t_ref)


def _find_patch_centres(
    time: np.ndarray,
    acc_radial: np.ndarray,
    sample_rate: float,
    threshold: float,
    t_ref: float,
    contiguous: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`find_patch_centres`; ``contiguous``: no step of ``time`` is longer
    than :data:`MAX_PERIOD` (the caller has checked), which saves a pass."""
    x = np.asarray(acc_radial, dtype=np.float64)
    if x.size < 3:
        return np.zeros(0), np.zeros(0)
    block_level, sizes = _block_levels(time, x, t_ref, sample_rate, contiguous)
    # NaN samples (dropouts marked as NaN) are never inside a dip.
    finite = np.isfinite(x)
    if not finite.all():
        x = np.where(finite, x, 1e30)
    smooth = _moving_average(x, round(SMOOTHING * sample_rate))
    # A level that gravity's dips could cross is no level to find patches by.
    # The mark (threshold × level) is made per block, then spread to the samples.
    marks = threshold * np.where(block_level > lowest_level(threshold), block_level, np.inf)
    # rel = smooth - mark < 0 exactly when smooth < mark (IEEE subtraction is
    # 0 only for equal values), so rel is needed only at the crossings.
    below = _below_marks(smooth, marks, sizes)
    edges = np.flatnonzero(below[1:] != below[:-1])
    entering = below[edges + 1]
    downs = edges[entering]  # rel[i] >= 0, rel[i+1] < 0
    ups = edges[~entering]  # rel[i] < 0, rel[i+1] >= 0
    # Crossings alternate; drop an up before the first down and a down after
    # the last up, so that each dip is one (down, up) pair.
    if ups.size and downs.size and ups[0] < downs[0]:
        ups = ups[1:]
    downs = downs[: ups.size]
    if downs.size == 0:
        return np.zeros(0), np.zeros(0)
    # The mark at each crossing's two samples: that of the block each is in.
    ends = np.cumsum(sizes)
    t_down = _crossing_time(time, smooth, marks, ends, downs)
    t_up = _crossing_time(time, smooth, marks, ends, ups)
    # Merge dips split by noise: a short bump above threshold inside a patch.
    split = np.flatnonzero(t_down[1:] - t_up[:-1] < MERGE_GAP)
    if split.size:
        t_up = np.delete(t_up, split)
        t_down = np.delete(t_down, split + 1)
    # Drop dips too short to be a patch (spikes): a patch lasts 2 ms or more
    # up to 200 km/h, a spike after the smoothing well under 1 ms.
    real = t_up - t_down >= MIN_PATCH_DURATION
    t_down, t_up = t_down[real], t_up[real]
    return 0.5 * (t_down + t_up), t_up - t_down


def _below_marks(smooth: np.ndarray, marks: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """``smooth < repeat(marks, sizes)``: each sample below its block's mark.

    A chunk of :data:`~smarttire.signal.STEP_CHUNK` samples at a time, so the
    marks spread to the samples are never a second array of the length of
    the recording.
    """
    n = smooth.size
    if n <= STEP_CHUNK:
        return smooth < np.repeat(marks, sizes)
    below = np.empty(n, dtype=bool)
    ends = np.cumsum(sizes)
    starts = ends - sizes
    for lo in range(0, n, STEP_CHUNK):
        hi = min(lo + STEP_CHUNK, n)
        b0 = int(np.searchsorted(ends, lo, side="right"))  # the block of sample lo
        b1 = int(np.searchsorted(ends, hi - 1, side="right")) + 1  # past that of hi - 1
        counts = np.minimum(ends[b0:b1], hi) - np.maximum(starts[b0:b1], lo)
        np.less(smooth[lo:hi], np.repeat(marks[b0:b1], counts), out=below[lo:hi])
    return below


def _crossing_time(
    time: np.ndarray, smooth: np.ndarray, marks: np.ndarray, ends: np.ndarray,
    i: np.ndarray,
) -> np.ndarray:
    """Time where ``smooth - mark`` crosses zero between samples ``i`` and ``i + 1``
    (the mark of a sample is ``marks[b]`` of its block ``b``, which ends before
    sample ``ends[b]``)."""
    r0 = smooth[i] - marks[np.searchsorted(ends, i, side="right")]
    r1 = smooth[i + 1] - marks[np.searchsorted(ends, i + 1, side="right")]
    span = r0 - r1
    # r0 == r1 (both 0, as in flat or clipped noise): the crossing is at the first
    # sample; infinite readings (a corrupt frame) give NaN, and no warning
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.minimum(np.maximum(
            np.divide(r0, span, out=np.zeros_like(r0), where=span != 0), 0.0), 1.0)
    return time[i] + frac * (time[i + 1] - time[i])


def parabolic_peak(y: np.ndarray, i: np.ndarray) -> np.ndarray:
    """Sub-sample offset of the extremum of a parabola through ``y[i-1:i+2]``.

    Parameters
    ----------
    y : ndarray
        Samples, 1-D or 2-D (then ``i`` holds one index per row).
    i : ndarray
        Index of the peak sample (per row), not at either end.

    Returns
    -------
    ndarray
        Offset in samples, between -0.5 and 0.5.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.arange(10.0)
    >>> y = -(x - 4.3) ** 2
    >>> float(np.round(parabolic_peak(y, np.array([4]))[0], 6))
    0.3
    """
    i = np.asarray(i)
    if y.ndim == 1:
        ym, y0, yp = y[i - 1], y[i], y[i + 1]
    else:
        rows = np.arange(y.shape[0])
        ym, y0, yp = y[rows, i - 1], y[rows, i], y[rows, i + 1]
    denom = ym - 2.0 * y0 + yp
    with np.errstate(divide="ignore", invalid="ignore"):
        offset = np.where(denom != 0, 0.5 * (ym - yp) / denom, 0.0)
    return np.minimum(np.maximum(offset, -0.5), 0.5)


def contact_edges(
    time: np.ndarray,
    acc_tangential: np.ndarray,
    centres: np.ndarray,
    half_window: np.ndarray | float,
    sample_rate: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Leading and trailing edge times from the tangential acceleration's peaks.

    Around each patch centre, within ``±half_window``, the tangential reading
    has one strong positive and one strong negative peak; the earlier of the two
    is the leading edge. Each is refined by :func:`parabolic_peak`.

    Parameters
    ----------
    time : ndarray
        Sample times [s], uniformly sampled around each centre.
    acc_tangential : ndarray
        Tangential specific force [m/s²].
    centres : ndarray
        Patch centre times [s].
    half_window : float or ndarray
        Half-width of the search window [s] (per centre or one for all).
    sample_rate : float, optional
        [Hz]; by default from the median step of ``time``.

    Returns
    -------
    leading, trailing : ndarray
        Edge times [s]; NaN where the window leaves the data.
    """
    n_c = centres.size
    if n_c == 0:
        return np.zeros(0), np.zeros(0)
    half = np.asarray(half_window, dtype=np.float64)
    if half.shape != (n_c,):
        half = np.broadcast_to(half, (n_c,))
    if sample_rate is not None:
        dt = 1.0 / sample_rate
    else:
        dt = float(np.median(np.diff(time))) if time.size > 1 else 1.0
    m = max(3, math.ceil(float(half.max()) / dt))
    mid = np.searchsorted(time, centres)
    offsets = np.arange(-m, m + 1)
    idx = mid[:, None] + offsets[None, :]
    inside = (idx >= 0) & (idx < time.size)
    idx_c = np.minimum(np.maximum(idx, 0), time.size - 1)
    window = acc_tangential[idx_c]
    # The finite samples within the half-width of the centre (the others are
    # left out: 0 for the refinement, never a peak).
    usable = inside & (np.abs(time[idx_c] - centres[:, None]) <= half[:, None])
    usable &= np.isfinite(window)
    ok = np.count_nonzero(usable, axis=1) >= 3
    safe = np.where(usable, window, 0.0)
    hi_val = np.where(usable, window, -np.inf)
    lo_val = np.where(usable, window, np.inf)
    i_max = np.minimum(np.maximum(np.argmax(hi_val, axis=1), 1), 2 * m - 1)
    i_min = np.minimum(np.maximum(np.argmin(lo_val, axis=1), 1), 2 * m - 1)
    t_max = _refined_time(time, idx_c, safe, i_max, dt)
    t_min = _refined_time(time, idx_c, safe, i_min, dt)
    leading = np.where(ok, np.minimum(t_max, t_min), np.nan)
    trailing = np.where(ok, np.maximum(t_max, t_min), np.nan)
    return leading, trailing


def _refined_time(
    time: np.ndarray, idx: np.ndarray, window: np.ndarray, i: np.ndarray, dt: float
) -> np.ndarray:
    rows = np.arange(idx.shape[0])
    return time[idx[rows, i]] + parabolic_peak(window, i) * dt


def segment_revolutions(
    time: np.ndarray,
    acc_radial: np.ndarray,
    acc_tangential: np.ndarray,
    sample_rate: float,
    threshold: float = DIP_THRESHOLD,
    gap_factor: float = GAP_FACTOR,
    t_ref: float = 0.0,
) -> Revolutions:
    """Cut a recording into revolutions centred on their contact patches.

    Patch centres are found in each contiguous stretch of samples; a
    revolution whose neighbouring centres lie on either side of a gap is kept
    and marked ``spans_gap`` (its samples must not be integrated), so a gap
    never silently joins two stretches.

    Parameters
    ----------
    time : ndarray
        Sample times [s], increasing; gaps allowed.
    acc_radial, acc_tangential : ndarray
        Specific force [m/s²].
    sample_rate : float
        [Hz].
    threshold : float
        See :func:`find_patch_centres`.
    gap_factor : float
        A time step longer than this many sample periods is a gap.
    t_ref : float
        Time the level blocks are aligned on [s] (default 0).

    Returns
    -------
    Revolutions
    """
    centres_list, widths_list = [], []
    # The gaps, found once: they cut the stretches and mark the revolutions.
    gap_after = _steps_over(time, gap_factor / sample_rate)
    edges = [0, *(gap_after + 1).tolist(), int(time.size)] if time.size else [0]
    # Inside a stretch no step is longer than a gap, so none than MAX_PERIOD
    # when a gap is shorter than that.
    contiguous = gap_factor / sample_rate <= MAX_PERIOD
    for lo, hi in itertools.pairwise(edges):
        c, w = _find_patch_centres(
            time[lo:hi], acc_radial[lo:hi], sample_rate, threshold, t_ref, contiguous
        )
        centres_list.append(c)
        widths_list.append(w)
    centres = np.concatenate(centres_list) if centres_list else np.zeros(0)
    widths = np.concatenate(widths_list) if widths_list else np.zeros(0)
    # A revolution needs a patch on either side no more than MAX_PERIOD away:
    # below walking pace there are no revolutions (and a stream need not keep
    # more than a few seconds to find the same ones as batch).
    k = np.arange(1, centres.size - 1)
    ok = (centres[k] - centres[k - 1] <= MAX_PERIOD) & (centres[k + 1] - centres[k] <= MAX_PERIOD)
    k = k[ok]
    if k.size == 0:
        empty = np.zeros(0)
        return Revolutions(empty, empty, empty, empty, empty, np.zeros(0, dtype=bool), empty)
    start = 0.5 * (centres[k - 1] + centres[k])
    stop = 0.5 * (centres[k] + centres[k + 1])
    inner = centres[k]
    gap_times = time[gap_after]
    # A revolution spans a gap when a gap starts between its outer patch centres.
    lo_i = np.searchsorted(gap_times, centres[k - 1], side="left")
    hi_i = np.searchsorted(gap_times, centres[k + 1], side="left")
    spans_gap = hi_i > lo_i
    leading, trailing = contact_edges(time, acc_tangential, inner, 1.0 * widths[k], sample_rate)
    next_end = centres[k + 1] + 0.5 * widths[k + 1]
    return Revolutions(inner, start, stop, leading, trailing, spans_gap, next_end)
