"""The vectorised front end against a straightforward per-revolution computation.

The front end resamples, integrates and measures a block of revolutions as
2-D arrays (:class:`smarttire.features.AngleGrid`, column windows around the
patch). Here each revolution is done on its own, the plain way (its angle
grid from the quadratic θ(t) through the three patches solved as a 2×2
system, ``np.interp`` onto it, the scale (ω̄/ω)², its own FFT, a loop over
the columns in the patch), on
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


def _rotation(start, centre, stop):
    """θ(τ) = ω·τ + α·τ²/2 (τ from the patch centre) through the neighbouring
    patches at −2π and 2π, which lie at centre − 2·(centre − start) and
    centre + 2·(stop − centre): ω and α from the 2×2 system."""
    a, b = centre - start, stop - centre
    omega, alpha = np.linalg.solve([[-2 * a, 2 * a * a], [2 * b, 2 * b * b]],
                                   [-2 * np.pi, 2 * np.pi])
    return omega, alpha


def _when(centre, omega, alpha, theta):
    """Time the wheel is at angle ``theta`` from the patch (the root of the quadratic)."""
    return centre + 2 * theta / (omega + np.sqrt(omega * omega + 2 * alpha * theta))


def _scaled_mean_in(time, x, lo, hi, centre, omega, alpha, omega_bar):
    inside = (time >= lo) & (time < hi)
    if not inside.any():
        return np.nan
    speed = omega + alpha * (time[inside] - centre)
    return (x[inside] * (omega_bar / speed) ** 2).mean()


def _grid_one(start, centre, stop, n):
    omega, alpha = _rotation(start, centre, stop)
    theta = 2 * np.pi * np.arange(n) / n - np.pi
    return _when(centre, omega, alpha, theta), omega, alpha, theta


def _cell_means_one(t, time, acc):
    """Each grid point's cell (between the midpoints to its neighbours, the ends
    half a step outward): the trapezoid integral of the linearly interpolated
    signal through the samples inside and the two ends, over its length."""
    edges = np.concatenate([[1.5 * t[0] - 0.5 * t[1]], 0.5 * (t[1:] + t[:-1]),
                            [1.5 * t[-1] - 0.5 * t[-2]]])
    out = np.empty(t.size)
    for j in range(t.size):
        lo, hi = edges[j], edges[j + 1]
        points = np.concatenate([[lo], time[(time > lo) & (time < hi)], [hi]])
        out[j] = np.trapezoid(np.interp(points, time, acc), points) / (hi - lo)
    return out


def _profile_one(time, acc, start, centre, stop, n, n_drop, cells=False):
    """One revolution: interpolate at the angle grid's times (``cells``: the
    mean over each point's cell), scale by (ω̄/ω)², remove the drift measured
    on the scaled signal at the grid's ends (±π), integrate by its own FFT."""
    period = stop - start
    t, omega, alpha, _ = _grid_one(start, centre, stop, n)
    omega_bar = 2 * np.pi / period
    scale = (omega_bar / (omega + alpha * (t - centre))) ** 2
    on_grid = _cell_means_one(t, time, acc) if cells else np.interp(t, time, acc)
    grid = on_grid * scale
    w = DRIFT_WINDOW * period
    first, last = t[0], _when(centre, omega, alpha, np.pi)
    a = _scaled_mean_in(time, acc, first - w, first + w, centre, omega, alpha, omega_bar)
    b = _scaled_mean_in(time, acc, last - w, last + w, centre, omega, alpha, omega_bar)
    slope = (b - a) / period if np.isfinite(b - a) else 0.0
    grid = grid - slope * period * np.arange(n) / n
    spectrum = np.fft.rfft(grid)
    for k in range(spectrum.size):
        spectrum[k] = 0.0 if k <= n_drop else spectrum[k] * -((period / (2 * np.pi * k)) ** 2)
    return np.fft.irfft(spectrum, n=n)


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000), jitter=st.booleans(), n_points=st.sampled_from([128, 512]),
       cells=st.booleans())
def test_profiles_equal_a_per_revolution_interp_and_fft(seed, jitter, n_points, cells):
    rec = _recording(seed, jitter)
    revs = segment_revolutions(rec.time, rec.acc_radial, rec.acc_tangential, rec.sample_rate)
    assert revs.n_revolutions >= 3
    got = profiles(rec.time, rec.acc_radial, revs, n_points, 1, anti_alias=cells)
    for k in range(revs.n_revolutions):
        want = _profile_one(rec.time, rec.acc_radial, revs.start[k], revs.centre[k],
                            revs.stop[k], n_points, 1, cells)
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
        t = _grid_one(revs.start[k], revs.centre[k], revs.stop[k], 300)[0]
        np.testing.assert_allclose(grid.t[k], t, rtol=0, atol=1e-12)
        want = np.interp(grid.t[k], rec.time, rec.acc_lateral)
        np.testing.assert_allclose(got[k], want, rtol=RTOL, atol=1e-12)


@settings(max_examples=5, deadline=None)
@given(seed=st.integers(0, 10_000), jitter=st.booleans(), cells=st.booleans())
def test_features_and_windows_equal_a_per_revolution_computation(seed, jitter, cells):
    rec = _recording(seed, jitter)
    fs = FeatureSettings(n_points=256, anti_alias=int(cells))
    window = WindowSettings(n_points=512, half_width=0.1)
    data = front_end(rec, fs, window, rolling_circumference=2 * np.pi * 0.31)
    revs = segment_revolutions(rec.time, rec.acc_radial, rec.acc_tangential, rec.sample_rate)
    n = fs.n_points
    duration = data.column("contact_duration")
    speed = data.column("speed")
    radial = data.column("radial_deflection")
    lateral = data.column("lateral_deflection")
    slope = data.column("lateral_slope")
    for k in range(revs.n_revolutions):
        start, centre, stop = revs.start[k], revs.centre[k], revs.stop[k]
        period = stop - start
        if not np.isfinite(duration[k]):
            continue
        t, omega, _, _ = _grid_one(start, centre, stop, n)
        # The patch at angle 0 (column n/2), its columns at the wheel's speed there.
        centre_col = n // 2
        half = duration[k] * omega / (2 * np.pi) * n
        lo = np.clip(centre_col - half, 1, n - 2)
        hi = np.clip(centre_col + half, 1, n - 2)
        cols = [j for j in range(n) if lo <= j <= hi]
        for name, channel, signed, value in (("radial", rec.acc_radial, False, radial[k]),
                                             ("lateral", rec.acc_lateral, True, lateral[k])):
            prof = _profile_one(rec.time, channel, start, centre, stop, n, fs.n_drop, cells)
            key = [abs(prof[j]) if signed else prof[j] for j in cols]
            i = int(np.clip(cols[int(np.argmax(key))], 1, n - 2))
            off = float(parabolic_peak(prof, np.array([i]))[0])
            want = prof[i] + 0.25 * (prof[i + 1] - prof[i - 1]) * off
            scale = np.abs(prof).max()
            assert abs(value - want) <= RTOL * scale, (name, k)
        # The initial lateral slope: ordinary least squares over the points
        # from the leading edge to slope_fraction of the patch, against the
        # distance rolled (the speed times the angle's share of the period).
        prof = _profile_one(rec.time, rec.acc_lateral, start, centre, stop, n, fs.n_drop,
                            cells)
        t0 = revs.leading[k]
        pick = (t >= t0) & (t <= t0 + fs.slope_fraction * duration[k])
        if pick.sum() >= 3:
            x = (period * np.arange(n) / n)[pick] * speed[k]
            want = np.polyfit(x, prof[pick], 1)[0]
            assert abs(slope[k] - want) <= 1e-6 * max(abs(want), 1e-9), k
        # The window around the patch centre, linearly interpolated at the
        # times the wheel passes its angles.
        if data.clean()[k]:
            omega, alpha = _rotation(start, centre, stop)
            tw = _when(centre, omega, alpha, window.angle())
            want_w = np.interp(tw, rec.time, rec.acc_tangential)
            np.testing.assert_allclose(data.windows["acc_tangential"][k], want_w,
                                       rtol=RTOL, atol=1e-9)
