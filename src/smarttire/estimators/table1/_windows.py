"""Features that the Table 1 methods read off the windows of signal.

Pure functions of :class:`~smarttire.estimators.base.RevolutionData` windows
(``(n_revolutions, n_window)`` arrays on an angle grid centred on the patch).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from smarttire.estimators.base import WindowSettings
from smarttire.revolutions import parabolic_peak
from smarttire.signal import row_median

#: Half-width of the window ends whose mean is the out-of-contact level,
#: as a fraction of the revolution.
OUTSIDE = 0.02
#: Half-width of the central part of the patch whose median is the in-patch
#: level, as a fraction of the revolution.
INSIDE = 0.01


@lru_cache(maxsize=64)
def _mask(settings: WindowSettings, fraction: float, ends: bool) -> np.ndarray:
    # A mask depends on the settings only, and a stream asks for it on every
    # revolution: made once, read-only.
    angle = np.abs(settings.angle())
    if ends:
        mask = angle >= 2.0 * np.pi * (settings.half_width - OUTSIDE)
    else:
        mask = angle <= 2.0 * np.pi * fraction + 1e-12
    mask.flags.writeable = False
    return mask


@lru_cache(maxsize=64)
def region_points(settings: WindowSettings, fraction: float, stride: int) -> np.ndarray:
    """Positions of every ``stride``-th point of :func:`region` (read-only):
    ``x[:, region_points(...)]`` is ``x[:, region(...)][:, ::stride]``."""
    index = np.flatnonzero(region(settings, fraction))[::stride]
    index.flags.writeable = False
    return index


def region(settings: WindowSettings, fraction: float) -> np.ndarray:
    """Mask of window points within ``fraction`` of a revolution of the centre
    (read-only)."""
    return _mask(settings, fraction, False)


def outside_level(window: np.ndarray, settings: WindowSettings) -> np.ndarray:
    """Mean of each row over both ends of the window [unit of ``window``]."""
    ends = window[:, _mask(settings, 0.0, True)]
    if ends.dtype != np.float64 or ends.ndim != 2 or ends.shape[1] == 0:
        return np.asarray(ends.mean(axis=1))
    # ndarray.mean is this sum over the count; called directly, without its
    # checks (a few µs on a stream's one-row window).
    return np.add.reduce(ends, axis=1) / ends.shape[1]


def radial_shape(radial: np.ndarray, settings: WindowSettings) -> tuple[np.ndarray, np.ndarray]:
    """The radial window scaled to 0 in the patch and 1 outside it [-].

    ``(a - a_in) / (a_out - a_in)``, with ``a_in`` the median over the
    centre of the patch (the liner is flat there: true reading 0) and
    ``a_out`` the mean over the window's ends (about ω²R). The sensor's offset,
    gain and the ±1 g of gravity (nearly constant over the window) cancel, and
    so does the speed's ω² scale. Returns the shape and the scale
    ``a_out - a_in`` [m/s²].
    """
    centre = region(settings, INSIDE)
    a_in = row_median(radial[:, centre])
    scale = outside_level(radial, settings) - a_in
    with np.errstate(invalid="ignore", divide="ignore"):
        shape = (radial - a_in[:, None]) / scale[:, None]
    return shape, scale


def signed_peak(x: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Value of each row's largest absolute excursion within ``mask`` (NaN rows stay NaN)."""
    sub = x[:, mask]
    out = np.full(x.shape[0], np.nan)
    ok = np.isfinite(sub).all(axis=1)
    if ok.any():
        i = np.argmax(np.abs(sub[ok]), axis=1)
        out[ok] = sub[ok][np.arange(i.size), i]
    return out


def edge_peak_span(radial: np.ndarray, settings: WindowSettings, fraction: float) -> np.ndarray:
    """Angle between the radial acceleration's two edge peaks [rad].

    The footprint as the radial signal shows it: the largest reading before
    and after the patch centre within ``fraction`` of a revolution, each
    located to a fraction of a grid step by a parabola through the peak and
    its neighbours.
    """
    n_rev, m = radial.shape
    out = np.full(n_rev, np.nan)
    ok = np.isfinite(radial).all(axis=1)
    if not ok.any():
        return out
    x = radial[ok]
    c = m // 2
    half = max(2, round(fraction * settings.n_points))
    lo = max(c - half, 1)
    hi = min(c + half, m - 2)
    i_lead = lo + np.argmax(x[:, lo:c], axis=1)
    i_trail = c + 1 + np.argmax(x[:, c + 1 : hi + 1], axis=1)
    i_lead = np.clip(i_lead, 1, m - 2)
    i_trail = np.clip(i_trail, 1, m - 2)
    span = (i_trail + parabolic_peak(x, i_trail)) - (i_lead + parabolic_peak(x, i_lead))
    out[ok] = 2.0 * np.pi * span / settings.n_points
    return out
