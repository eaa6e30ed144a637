"""Pure signal functions: filtering, resampling to the angle domain, integration.

Every function takes arrays and the sample rate (or the revolution's period) as
arguments; none keeps state. Units are SI: accelerations in m/s², times in s,
displacements in m.

The paper's radial and lateral deflections come from integrating an
acceleration twice "in conjunction with" a high-pass filter, per wheel turn
(Singh & Taheri, section 4.1, Figures 7–8). A wheel turn is periodic, so the
exact form of that operation is in the angle domain: resample the revolution
to a fixed number of points, take its discrete Fourier series, drop the lowest
harmonics (the mean is the sensor's offset and the centripetal term; the first
harmonic is gravity and offset drift), and divide each remaining harmonic by
``-(k·2π/period)²``. :func:`double_integrate_periodic` does that;
:func:`double_integrate_highpass` is the time-domain filter-and-integrate
chain of the paper's Figure 7, kept for comparison and for Figure 8.

Only the time-domain filter (:func:`highpass`, and through it
:func:`double_integrate_highpass`) needs :mod:`scipy.signal`, and it is not
on the estimation path (Figure 8 of :mod:`smarttire.report` is its one
user); it imports scipy.signal when first called, so that importing this
module, and everything that estimates, stays free of its second or so of
start-up.
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = [
    "despike",
    "double_integrate_highpass",
    "double_integrate_periodic",
    "highpass",
    "highpass_periodic",
    "median_1d",
    "resample_uniform",
    "row_median",
]


def highpass(x: np.ndarray, sample_rate: float, cutoff: float, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth high-pass filter.

    Parameters
    ----------
    x : ndarray
        Signal, sampled uniformly.
    sample_rate : float
        Samples per second [Hz].
    cutoff : float
        -3 dB frequency of each pass [Hz]; must be below the Nyquist frequency.
    order : int
        Filter order of each pass (forward and backward: the effective order is
        twice this).

    Returns
    -------
    ndarray
        The filtered signal, same shape as ``x``.
    """
    return _filtfilt(x, sample_rate, cutoff, order, "highpass")


def _filtfilt(
    x: np.ndarray, sample_rate: float, cutoff: float, order: int, btype: str
) -> np.ndarray:
    """Forward-backward second-order-section filtering (:func:`scipy.signal.sosfiltfilt`)."""
    _check_cutoff(cutoff, sample_rate)
    import scipy.signal  # lazy: about 1 s to import, and off the estimation path

    # A copy of the shared read-only design: scipy's filter wants a writable one.
    sos = _butter_sos(order, float(cutoff), btype, float(sample_rate)).copy()
    return np.asarray(scipy.signal.sosfiltfilt(sos, x))


@functools.lru_cache(maxsize=32)
def _butter_sos(order: int, cutoff: float, btype: str, sample_rate: float) -> np.ndarray:
    """Butterworth second-order sections, designed once per set of arguments.

    :func:`double_integrate_highpass` filters three times with the same
    design. The array returned is shared: it is made read-only.
    """
    import scipy.signal

    sos = np.asarray(
        scipy.signal.butter(order, cutoff, btype=btype, fs=sample_rate, output="sos")
    )
    sos.flags.writeable = False
    return sos


def _check_cutoff(cutoff: float, sample_rate: float) -> None:
    if not 0 < cutoff < sample_rate / 2:
        raise ValueError(
            f"cutoff {cutoff} Hz must lie between 0 and the Nyquist frequency "
            f"{sample_rate / 2} Hz"
        )


def resample_uniform(
    time: np.ndarray, x: np.ndarray, start: float, stop: float, n_points: int
) -> np.ndarray:
    """Linear interpolation of ``x(time)`` onto ``n_points`` uniform points in [start, stop).

    Used to put one revolution on a fixed grid of angles: with the revolution
    cut from one contact patch centre to the next, point ``j`` lies at the
    fraction ``j / n_points`` of the revolution.

    Parameters
    ----------
    time : ndarray
        Sample times [s], increasing.
    x : ndarray
        Samples, same length as ``time``.
    start, stop : float
        The interval to resample [s]; ``stop`` itself is excluded, since a
        periodic grid's last point is its first.
    n_points : int
        Number of output points.
    """
    grid = start + (stop - start) * np.arange(n_points) / n_points
    return np.interp(grid, time, x)


def highpass_periodic(x: np.ndarray, n_drop: int = 1) -> np.ndarray:
    """Remove harmonics 0..``n_drop`` of a signal that is one period long.

    Parameters
    ----------
    x : ndarray
        One period of a periodic signal on a uniform grid (last axis).
    n_drop : int
        Highest harmonic removed: 0 removes the mean only, 1 also the
        once-per-revolution sinusoid.

    Examples
    --------
    >>> import numpy as np
    >>> phi = 2 * np.pi * np.arange(64) / 64
    >>> y = highpass_periodic(3.0 + 2.0 * np.cos(phi) + np.cos(5 * phi), n_drop=1)
    >>> bool(np.allclose(y, np.cos(5 * phi)))
    True
    """
    spectrum = np.fft.rfft(x, axis=-1)
    spectrum[..., : n_drop + 1] = 0.0
    return np.fft.irfft(spectrum, n=x.shape[-1], axis=-1)


def double_integrate_periodic(
    acc: np.ndarray, period: float | np.ndarray, n_drop: int = 1
) -> np.ndarray:
    """Displacement whose second time derivative is ``acc``, for one revolution.

    The revolution is taken as periodic and run at constant speed: ``acc`` is
    one period on a uniform grid of ``n`` points spanning ``period`` seconds.
    A wheel whose speed changes within the revolution is brought to this by
    the caller: a grid uniform in angle, and the acceleration scaled by
    (ω̄/ω)² with ω̄ = 2π/period (:class:`smarttire.features.AngleGrid`).
    Harmonic ``k`` of the result is harmonic ``k`` of ``acc`` divided by
    ``-(2πk/period)²``; harmonics 0..``n_drop`` are set to zero (they hold the
    sensor's offset, the centripetal term, gravity and offset drift, none of
    which is deflection, and an integral of a constant is unbounded). This is
    the high-pass-then-integrate-twice chain of Singh & Taheri, section 4.1,
    Figure 7, done exactly in the frequency domain.

    Parameters
    ----------
    acc : ndarray
        Acceleration over one revolution on a uniform grid [m/s²] (last axis;
        a 2-D array holds one revolution per row).
    period : float or ndarray
        Duration of the revolution [s] (one per row for a 2-D ``acc``).
    n_drop : int
        Highest harmonic removed (default 1).

    Returns
    -------
    ndarray
        Displacement [m] with zero mean, same shape as ``acc``.

    Examples
    --------
    A displacement ``d(t) = D cos(2π·3t/T)`` has ``d'' = -(2π·3/T)² d``:

    >>> import numpy as np
    >>> T, n = 0.1, 256
    >>> t = T * np.arange(n) / n
    >>> d = 0.002 * np.cos(2 * np.pi * 3 * t / T)
    >>> acc = -(2 * np.pi * 3 / T) ** 2 * d
    >>> bool(np.allclose(double_integrate_periodic(acc, T), d))
    True
    """
    acc = np.asarray(acc, dtype=np.float64)
    n = acc.shape[-1]
    if n_drop < 0:
        raise ValueError("n_drop must be 0 or more")
    spectrum = np.fft.rfft(acc, axis=-1)
    period_arr = np.asarray(period, dtype=np.float64)
    if period_arr.ndim:
        period_arr = period_arr[..., np.newaxis]
    per_harmonic = _per_harmonic(spectrum.shape[-1], n_drop)
    with np.errstate(invalid="ignore"):
        spectrum *= period_arr**2 * per_harmonic
    return np.fft.irfft(spectrum, n=n, axis=-1)


@functools.lru_cache(maxsize=16)
def _per_harmonic(n_harmonics: int, n_drop: int) -> np.ndarray:
    """-1/(2πk)² for harmonics k above ``n_drop``, 0 for the others (read-only).

    Times a revolution's period² it is -1/ω², the factor that integrates
    harmonic k twice; it depends only on the grid, so it is made once.
    """
    k = np.arange(n_harmonics, dtype=np.float64)
    # -1/ω² = -(period / 2πk)²: the harmonic's factor times the row's period².
    with np.errstate(divide="ignore"):
        per_harmonic = np.where(k > n_drop, -1.0 / (2.0 * np.pi * k) ** 2, 0.0)
    per_harmonic.flags.writeable = False
    return per_harmonic


def median_1d(x: np.ndarray) -> float:
    """``float(numpy.median(x))`` of a 1-D array without NaN, at a fraction of
    its fixed cost (one partition; the same two middle values and the same
    mean of them, so the same float).

    >>> median_1d(np.array([3.0, 1.0, 2.0, 10.0]))
    2.5
    """
    n = x.size
    if n == 0:
        return float("nan")
    h = n // 2
    if n % 2:
        return float(np.partition(x, h)[h])
    part = np.partition(x, (h - 1, h))
    return float((part[h - 1] + part[h]) / 2.0)


def double_integrate_highpass(
    acc: np.ndarray, sample_rate: float, cutoff: float | None, order: int = 2
) -> np.ndarray:
    """Time-domain double integration, with or without high-pass filtering.

    The chain of Singh & Taheri, Figure 7: high-pass the acceleration, integrate
    (trapezoid) to velocity, high-pass, integrate to displacement, high-pass.
    With ``cutoff=None`` no filter is applied, which shows the drift of
    Figure 8a: a bias ``b`` grows into ``b·t²/2``.

    Parameters
    ----------
    acc : ndarray
        Acceleration [m/s²], uniformly sampled.
    sample_rate : float
        [Hz].
    cutoff : float or None
        High-pass cutoff [Hz]; below the revolution frequency so the contact
        patch's shape passes, above the drift.
    order : int
        Butterworth order of each high-pass.

    Returns
    -------
    ndarray
        Displacement [m].
    """
    dt = 1.0 / sample_rate

    def integrate(y: np.ndarray) -> np.ndarray:
        out = np.empty_like(y)
        out[0] = 0.0
        out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1])) * dt
        return out

    def filt(y: np.ndarray) -> np.ndarray:
        return y if cutoff is None else highpass(y, sample_rate, cutoff, order)

    acc = np.asarray(acc, dtype=np.float64)
    return filt(integrate(filt(integrate(filt(acc)))))


def _jump_pairs(x: np.ndarray, floor: float) -> np.ndarray:
    """Samples ``i`` with a jump of more than ``floor`` into them and one of the
    opposite sign back out (``|x[i] - x[i-1]| > floor``, ``|x[i+1] - x[i]| > floor``).

    The steps larger than ``floor`` are found in one pass (their absolute
    value, in place); the sign is looked at only for those few.
    """
    if not floor >= 0:  # a negative floor: every step is "up" or "down", both
        with np.errstate(invalid="ignore"):  # inf - inf is NaN: no step
            step = np.diff(x)
            up, down = step > floor, step < -floor
        return np.flatnonzero((up[:-1] & down[1:]) | (down[:-1] & up[1:])) + 1
    big = _large_steps(x, floor)
    if big.size < 2:
        return np.zeros(0, dtype=np.intp)
    j = big[:-1][big[1:] == big[:-1] + 1]  # steps j and j + 1 both large
    rising_in = x[j + 1] - x[j] > 0
    rising_out = x[j + 2] - x[j + 1] > 0
    return j[rising_in != rising_out] + 1


def row_median(x: np.ndarray) -> np.ndarray:
    """``np.median(x, axis=1)``, the same numbers at a fraction of its overhead
    on a few rows: the middle of each sorted row (the mean of the middle two
    for an even count), NaN for a row with a NaN (sorted last, as np.median
    finds it)."""
    k = x.shape[1]
    if x.ndim != 2 or k == 0:
        return np.asarray(np.median(x, axis=1))
    s = np.sort(x, axis=1)
    lo = k // 2 - (1 - k % 2)
    # The mean of the middle one or two as np.median takes it (its sum, as
    # np.mean's, gives +0 for a lone -0).
    med = np.add.reduce(s[:, lo : k // 2 + 1], axis=1) / (k // 2 + 1 - lo)
    med[np.isnan(s[:, -1])] = np.nan
    return med


#: Samples whose steps are looked at in one go by :func:`_large_steps`: its
#: working arrays (a step and a mask per sample) then stay in the cache.
STEP_CHUNK = 1 << 16


def _large_steps(x: np.ndarray, limit: float) -> np.ndarray:
    """``flatnonzero(abs(diff(x)) > limit)``, a chunk of :data:`STEP_CHUNK`
    samples at a time into two reused buffers (a long recording's steps are
    never all in memory at once)."""
    n = x.size - 1
    if n <= STEP_CHUNK:
        with np.errstate(invalid="ignore"):  # inf - inf is NaN: no step
            step = np.diff(x)
            np.abs(step, out=step)
            return np.flatnonzero(step > limit)
    step_buf = np.empty(STEP_CHUNK)
    mask_buf = np.empty(STEP_CHUNK, dtype=bool)
    found = []
    with np.errstate(invalid="ignore"):
        for lo in range(0, n, STEP_CHUNK):
            k = min(STEP_CHUNK, n - lo)
            step, mask = step_buf[:k], mask_buf[:k]
            np.subtract(x[lo + 1 : lo + 1 + k], x[lo : lo + k], out=step)
            np.abs(step, out=step)
            np.greater(step, limit, out=mask)
            where = np.flatnonzero(mask)
            if where.size:
                found.append(where + lo)
    return np.concatenate(found) if found else np.zeros(0, dtype=np.intp)


@functools.lru_cache(maxsize=8)
def _neighbour_offsets(half_window: int) -> np.ndarray:
    """Offsets of the ``half_window`` samples on each side (read-only)."""
    offsets = np.concatenate([np.arange(-half_window, 0), np.arange(1, half_window + 1)])
    offsets.flags.writeable = False
    return offsets


def despike(
    x: np.ndarray,
    half_window: int = 3,
    n_sigmas: float = 6.0,
    floor: float = 5.0 * 9.80665,
) -> tuple[np.ndarray, np.ndarray]:
    """Replace single-sample spikes by the median of their neighbourhood (Hampel filter).

    A sample is a spike when it is further from the median of the
    ``2·half_window + 1`` samples around it than ``n_sigmas`` robust standard
    deviations of that window (1.4826 × its median absolute deviation), and
    further than ``floor``. On the smooth stretches of a revolution the window
    is quiet and a spike of a few g stands out; at the contact patch edges the
    signal itself moves fast, the window's spread is large, and the edges are
    left alone. Only samples with a jump of more than ``floor`` in and one
    back out are examined, so the cost is two passes over the signal and a
    little more.

    Parameters
    ----------
    x : ndarray
        Samples [m/s²] (NaN allowed: never a spike, never used as a median).
    half_window : int
        Samples on each side.
    n_sigmas : float
        Threshold in robust standard deviations.
    floor : float
        Smallest deviation that is a spike [m/s²] (default 5 g: a smaller one moves
        the deflection by under 0.1 %).

    Returns
    -------
    cleaned : ndarray
        ``x`` with spikes replaced (a copy when any were found, else ``x``).
    spikes : ndarray of bool
        Where the spikes were.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.sin(np.arange(100) / 10.0)
    >>> x[40] += 50.0
    >>> clean, spikes = despike(x)
    >>> np.flatnonzero(spikes).tolist(), bool(abs(clean[40] - np.sin(4.0)) < 0.05)
    ([40], True)
    """
    x = np.asarray(x, dtype=np.float64)
    n = x.size
    spikes = np.zeros(n, dtype=bool)
    if n < 2 * half_window + 1:
        return x, spikes
    # Candidates: a jump of more than ``floor`` into the sample and one back out
    # of it, the shape of a one-sample spike (two cheap passes over the signal).
    candidates = _jump_pairs(x, floor)
    candidates = candidates[(candidates >= half_window) & (candidates < n - half_window)]
    if candidates.size == 0:
        return x, spikes
    offsets = _neighbour_offsets(half_window)
    around = x[candidates[:, None] + offsets[None, :]]  # the neighbours, not the sample
    with np.errstate(invalid="ignore"):
        if np.isnan(around).any():
            median = np.nanmedian(around, axis=1)
            mad = np.median(np.abs(around - median[:, None]), axis=1)
        else:
            median = row_median(around)
            mad = row_median(np.abs(around - median[:, None]))
        deviation = np.abs(x[candidates] - median)
        hit = (deviation > n_sigmas * 1.4826 * mad) & (deviation > floor)
    if not hit.any():
        return x, spikes
    cleaned = x.copy()
    cleaned[candidates[hit]] = median[hit]
    spikes[candidates[hit]] = True
    return cleaned, spikes
