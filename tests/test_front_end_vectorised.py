"""The vectorised front end against a straightforward per-revolution computation.

The front end resamples, integrates and measures a block of revolutions as
2-D arrays (:class:`smarttire.features.AngleGrid`, column windows around the
patch). Here each revolution is done on its own, the plain way (``np.interp``
onto its angle grid, its own FFT, a loop over the columns in the patch), on
random signals with jittered time stamps, and the two must agree to float
rounding (relative 1e-9; the index search is exact, so any larger difference
is a bug, not rounding).
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.features import (
    DRIFT_WINDOW,
    AngleGrid,
    FeatureSettings,
    WindowSettings,
    front_end,
    profiles,
)
from smarttire.recording import Recording
from smarttire.revolutions import parabolic_peak, segment_revolutions
from tests.toy_signal import toy_recording

RTOL = 1e-9


def _recording(seed: int, jitter: bool):
    rec, _ = toy_recording(duration=1.2, speed=(14.0, 22.0), noise=3.0, seed=seed,
                           lateral_gain=0.05)
    if not jitter:
        return rec
    rng = np.random.default_rng(seed)
    # Time stamps off the uniform grid by up to 20 % of a step: the index
    # guess from the mean step is then often wrong and must be corrected.
    time = rec.time + rng.uniform(-0.2, 0.2, rec.time.size) / rec.sample_rate
    time.sort()
    return Recording({**rec.channels, "time": time}, rec.sample_rate, rec.metadata)


def _mean_in(time, x, lo, hi):
    inside = (time >= lo) & (time < hi)
    return x[inside].mean() if inside.any() else np.nan


def _profile_one(time, acc, start, period, n, n_drop):
    """One revolution: interpolate, remove the drift, integrate by its own FFT."""
    t = start + period * np.arange(n) / n
    grid = np.interp(t, time, acc)
    w = DRIFT_WINDOW * period
    a = _mean_in(time, acc, start - w, start + w)
    b = _mean_in(time, acc, start + period - w, start + period + w)
    slope = (b - a) / period if np.isfinite(b - a) else 0.0
    grid = grid - slope * (t - start)
    spectrum = np.fft.rfft(grid)
    for k in range(spectrum.size):
        spectrum[k] = 0.0 if k <= n_drop else spectrum[k] * -((period / (2 * np.pi * k)) ** 2)
    return np.fft.irfft(spectrum, n=n)


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000), jitter=st.booleans(), n_points=st.sampled_from([128, 512]))
def test_profiles_equal_a_per_revolution_interp_and_fft(seed, jitter, n_points):
    rec = _recording(seed, jitter)
    revs = segment_revolutions(rec.time, rec.acc_radial, rec.acc_tangential, rec.sample_rate)
    assert revs.n_revolutions >= 3
    got = profiles(rec.time, rec.acc_radial, revs, n_points, 1)
    for k in range(revs.n_revolutions):
        want = _profile_one(rec.time, rec.acc_radial, revs.start[k], revs.period[k],
                            n_points, 1)
        scale = np.abs(want).max()
        np.testing.assert_allclose(got[k], want, rtol=0, atol=RTOL * scale)


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000), jitter=st.booleans())
def test_resampling_equals_numpy_interp_per_revolution(seed, jitter):
    rec = _recording(seed, jitter)
    revs = segment_revolutions(rec.time, rec.acc_radial, rec.acc_tangential, rec.sample_rate)
    grid = AngleGrid(rec.time, revs, 300)
    got = grid.resample(rec.acc_lateral)
    for k in range(revs.n_revolutions):
        t = revs.start[k] + revs.period[k] * (np.arange(300) / 300)
        want = np.interp(t, rec.time, rec.acc_lateral)
        np.testing.assert_allclose(got[k], want, rtol=RTOL, atol=1e-12)
        np.testing.assert_array_equal(grid.t[k], t)


@settings(max_examples=5, deadline=None)
@given(seed=st.integers(0, 10_000), jitter=st.booleans())
def test_features_and_windows_equal_a_per_revolution_computation(seed, jitter):
    rec = _recording(seed, jitter)
    fs = FeatureSettings(n_points=256)
    window = WindowSettings(n_points=512, half_width=0.1)
    data = front_end(rec, fs, window, rolling_circumference=2 * np.pi * 0.31)
    revs = segment_revolutions(rec.time, rec.acc_radial, rec.acc_tangential, rec.sample_rate)
    n = fs.n_points
    duration = data.column("contact_duration")
    speed = data.column("speed")
    radial = data.column("radial_deflection")
    lateral = data.column("lateral_deflection")
    slope = data.column("lateral_slope")
    m = window.n_window
    for k in range(revs.n_revolutions):
        start, period = revs.start[k], revs.period[k]
        if not np.isfinite(duration[k]):
            continue
        centre_col = np.round((revs.centre[k] - start) / period * n)
        half = duration[k] / period * n
        lo = np.clip(centre_col - half, 1, n - 2)
        hi = np.clip(centre_col + half, 1, n - 2)
        cols = [j for j in range(n) if lo <= j <= hi]
        for name, channel, signed, value in (("radial", rec.acc_radial, False, radial[k]),
                                             ("lateral", rec.acc_lateral, True, lateral[k])):
            prof = _profile_one(rec.time, channel, start, period, n, fs.n_drop)
            key = [abs(prof[j]) if signed else prof[j] for j in cols]
            i = int(np.clip(cols[int(np.argmax(key))], 1, n - 2))
            off = float(parabolic_peak(prof, np.array([i]))[0])
            want = prof[i] + 0.25 * (prof[i + 1] - prof[i - 1]) * off
            scale = np.abs(prof).max()
            assert abs(value - want) <= RTOL * scale, (name, k)
        # The initial lateral slope: ordinary least squares over the points
        # from the leading edge to slope_fraction of the patch.
        prof = _profile_one(rec.time, rec.acc_lateral, start, period, n, fs.n_drop)
        t = start + period * (np.arange(n) / n)
        t0 = revs.leading[k]
        pick = (t >= t0) & (t <= t0 + fs.slope_fraction * duration[k])
        if pick.sum() >= 3:
            x = (t[pick] - start) * speed[k]
            want = np.polyfit(x, prof[pick], 1)[0]
            assert abs(slope[k] - want) <= 1e-6 * max(abs(want), 1e-9), k
        # The window around the patch centre, linearly interpolated.
        if data.clean()[k]:
            hw = m / (2.0 * window.n_points)
            w0 = revs.centre[k] - hw * period
            tw = w0 + (2 * hw * period) * np.arange(m) / m
            want_w = np.interp(tw, rec.time, rec.acc_tangential)
            np.testing.assert_allclose(data.windows["acc_tangential"][k], want_w,
                                       rtol=RTOL, atol=1e-9)
