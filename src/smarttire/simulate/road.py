"""Road and driver: load variation from road roughness, and smooth input profiles."""

from __future__ import annotations

import numpy as np
import scipy.signal

__all__ = ["ramp", "roughness", "smooth_steps"]


def roughness(
    time: np.ndarray, rms: float, rng: np.random.Generator, cutoff: float = 3.0
) -> np.ndarray:
    """Relative load variation from road roughness: low-pass Gaussian noise.

    The body and wheel-hop modes of a car filter the road's unevenness into
    a dynamic load that varies from one revolution to the next (a few % rms
    on a good road). Modelled as white noise through a zero-phase 2nd-order
    Butterworth low-pass at ``cutoff`` [Hz], scaled to ``rms`` [-].

    Parameters
    ----------
    time : ndarray
        Uniform sample times [s].
    rms : float
        Relative rms of the variation [-].
    rng : numpy.random.Generator
    cutoff : float
        [Hz].
    """
    n = time.size
    if rms <= 0 or n < 16:
        return np.zeros(n)
    fs = 1.0 / float(time[1] - time[0])
    # generate at a low rate and interpolate: the variation is slow
    step = max(1, int(fs / (20.0 * cutoff)))
    m = n // step + 2
    coarse_fs = fs / step
    sos = scipy.signal.butter(2, min(cutoff, 0.45 * coarse_fs), fs=coarse_fs, output="sos")
    pad = int(4 * coarse_fs / cutoff)
    x = scipy.signal.sosfilt(sos, rng.standard_normal(m + pad))[pad:]
    x = (x - x.mean()) / (np.std(x) + 1e-300) * rms
    return np.interp(np.arange(n), np.arange(m) * step, x)


def smooth_steps(
    time: np.ndarray, times: np.ndarray, values: np.ndarray, rise: float = 0.5
) -> np.ndarray:
    """Piecewise-constant ``values`` (value ``i`` from ``times[i]``), with each step a
    raised-cosine transition of ``rise`` seconds."""
    out = np.full(time.shape, float(values[0]))
    for t0, before, after in zip(times[1:], values[:-1], values[1:], strict=True):
        x = np.clip((time - t0) / rise, 0.0, 1.0)
        out += (after - before) * 0.5 * (1.0 - np.cos(np.pi * x))
    return out


def ramp(time: np.ndarray, knots_t: np.ndarray, knots_v: np.ndarray) -> np.ndarray:
    """Piecewise-linear profile through ``(knots_t, knots_v)``, smoothed at the knots
    (a 1 s moving average), so that accelerations are finite and continuous."""
    y = np.interp(time, knots_t, knots_v)
    if time.size < 3:
        return y
    fs = 1.0 / float(time[1] - time[0])
    w = max(1, int(fs))
    padded = np.concatenate([np.full(w, y[0]), y, np.full(w, y[-1])])
    c = np.concatenate([[0.0], np.cumsum(padded)])
    half = w // 2
    idx = np.arange(y.size) + w
    return (c[idx + w - half] - c[idx - half]) / w
