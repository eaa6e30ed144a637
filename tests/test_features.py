"""Per-revolution features on the toy signal: drift, bias, NaN and gaps."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.features import FeatureSettings, extract_features, period_flags, sample_index
from tests.toy_signal import RADIUS, toy_recording


def test_constant_bias_and_linear_drift_do_not_change_the_deflection():
    rec, _ = toy_recording(duration=2.0, speed=16.0)
    clean = extract_features(rec)
    drifting = rec.with_channels(
        "bias and drift", acc_radial=rec.acc_radial + 3 * 9.81 + 20.0 * rec.time
    )
    polluted = extract_features(drifting)
    assert np.allclose(polluted.radial_deflection, clean.radial_deflection, rtol=1e-5)


def test_the_deflection_holds_while_the_speed_changes_within_a_revolution():
    # The toy's deflection does not depend on speed (the dip is a shape in
    # angle and the level is v²/R), so a braking toy must read the steady one's.
    # The grid follows the rotation within the revolution (angle uniform, θ(t)
    # quadratic through the three patches, the acceleration scaled by (ω̄/ω)²),
    # where a grid uniform in time read 0.55·u² high (u = a·T/v, the relative
    # speed change within a revolution: 0.5 % at 10 %, 2 % at 18 %, 3.4 % at
    # 25 %). What is left reads low, about 0.1 % at u = 12 %, 0.4 % at 18 %,
    # up to 0.65 % at 25 %: the toy's gravity (±1 g), which does not grow with
    # ω², is scaled with the rest and leaks past harmonic 1 (without it, ±0.06 %).
    steady = extract_features(toy_recording(duration=3.0, speed=8.0)[0])
    d0 = np.median(steady.radial_deflection)
    n_small = n_large = 0
    for v0, v1, duration in ((12.0, 4.0, 3.0), (20.0, 6.0, 2.0), (6.0, 12.0, 1.0),
                             (12.0, 2.0, 2.5), (10.0, 2.0, 1.6), (3.0, 10.0, 1.0)):
        feats = extract_features(toy_recording(duration=duration, speed=(v0, v1))[0])
        u = np.abs((v1 - v0) / duration * feats.period / feats.speed).to_numpy()
        bias = (feats.radial_deflection / d0 - 1.0).to_numpy()
        assert np.all(np.isfinite(bias)) and np.all(u < 0.26)
        small = u < 0.12
        n_small += int(small.sum())
        n_large += int((u > 0.15).sum())
        assert np.all(np.abs(bias[small]) < 0.001)
        assert np.all(np.abs(bias) < 0.007)
        assert np.all(bias < 0.0005)  # what is left reads low, not high
        big = u > 0.1  # at least four times closer than the time grid's 0.55·u²
        assert np.all(np.abs(bias[big]) < 0.25 * 0.55 * u[big] ** 2)
    assert n_small >= 20 and n_large >= 6


def test_a_steady_revolution_keeps_the_time_grid_bit_for_bit():
    # Equal halves (centre midway between start and stop): no correction at
    # all, so the profile is exactly the one the grid uniform in time gave
    # (the same steps as before the angle grid: resample at start + period·j/n,
    # the drift from the plain means around start and stop, integrate).
    from smarttire.features import (
        DRIFT_WINDOW,
        AngleGrid,
        _bracket,
        _finite_or_zero,
        _means_at,
        _window_index,
    )
    from smarttire.revolutions import Revolutions
    from smarttire.signal import double_integrate_periodic

    rec, _ = toy_recording(duration=1.0, speed=(12.0, 16.0), noise=2.0)
    start = np.array([0.25, 0.5, 0.625])
    period = np.array([0.125, 0.125, 0.0625])  # exact in binary: centre - start == stop - centre
    nan = np.full(3, np.nan)
    revs = Revolutions(start + period / 2, start, start + period, nan, nan,
                       np.zeros(3, dtype=bool), start + period)
    grid = AngleGrid(rec.time, revs, 256)
    assert grid.rotation.steady
    frac = np.arange(256) / 256
    t = revs.start[:, None] + revs.period[:, None] * frac[None, :]
    np.testing.assert_array_equal(grid.t, t)
    i, w = _bracket(rec.time, t.ravel())
    x = rec.acc_radial
    acc = (x[i] + w * (x[i + 1] - x[i])).reshape(t.shape)
    dw = DRIFT_WINDOW * revs.period
    at_start = _means_at(x, *_window_index(rec.time, revs.start - dw, revs.start + dw))
    at_stop = _means_at(x, *_window_index(rec.time, revs.stop - dw, revs.stop + dw))
    slope = _finite_or_zero((at_stop - at_start) / revs.period)
    acc -= (slope * revs.period)[:, None] * frac[None, :]
    np.testing.assert_array_equal(grid.displacement(x, 1),
                                  double_integrate_periodic(acc, revs.period, 1))


def test_speed_from_the_tyre_radius_and_contact_length():
    rec, _ = toy_recording(duration=1.5, speed=20.0)
    feats = extract_features(rec)
    assert np.allclose(feats.speed, 20.0, rtol=2e-3)
    assert np.allclose(feats.contact_length, 0.12, rtol=2e-2)
    assert np.allclose(feats.contact_fraction, 0.12 / (2 * np.pi * RADIUS), rtol=2e-2)
    assert (feats["flags"] == "").all()


def test_nan_samples_flag_the_revolution_and_blank_its_deflection():
    rec, _ = toy_recording(duration=1.5, speed=20.0)
    acc = rec.acc_radial.copy()
    acc[(rec.time > 0.70) & (rec.time < 0.701)] = np.nan
    feats = extract_features(rec.with_channels("nan", acc_radial=acc))
    hit = feats["flags"].str.contains("nan")
    assert hit.sum() == 1
    assert feats.radial_deflection[hit].isna().all()
    assert feats.radial_deflection[~hit].notna().all()


def test_a_gap_is_flagged():
    rec, _ = toy_recording(duration=2.0, speed=16.0)
    gapped = rec.take(np.flatnonzero((rec.time < 0.9) | (rec.time > 1.05)))
    feats = extract_features(gapped)
    hit = feats["flags"].str.contains("gap")
    assert hit.any()
    assert feats.radial_deflection[hit].isna().all()


def test_saturation_is_flagged():
    rec, _ = toy_recording(duration=1.5, speed=20.0)
    limit = 0.9 * np.max(rec.acc_radial)
    clipped = np.clip(rec.acc_radial, -limit, limit)
    feats = extract_features(rec.with_channels("clip", acc_radial=clipped))
    assert feats["flags"].str.contains("saturation").all()


def test_settings_round_trip_and_reject_unknown_keys():
    settings = FeatureSettings(n_points=256)
    assert FeatureSettings.from_dict(settings.to_dict()) == settings
    try:
        FeatureSettings.from_dict({"n_point": 256})
    except ValueError as exc:
        assert "n_point" in str(exc)
    else:  # pragma: no cover
        raise AssertionError("an unknown key must raise")


def test_lateral_features_follow_the_lateral_signal_sign():
    pos = extract_features(toy_recording(duration=1.0, speed=16.0, lateral_gain=0.02)[0])
    neg = extract_features(toy_recording(duration=1.0, speed=16.0, lateral_gain=-0.02)[0])
    assert np.allclose(pos.lateral_deflection, -neg.lateral_deflection, rtol=1e-6)
    assert np.allclose(pos.lateral_slope, -neg.lateral_slope, rtol=1e-6)
    assert np.all(pos.lateral_deflection != 0)


@given(
    n=st.integers(2, 3000),
    gaps=st.lists(st.integers(1, 2999), max_size=3),
    side=st.sampled_from(["left", "right"]),
    seed=st.integers(0, 100),
)
@settings(max_examples=60, deadline=None)
def test_sample_index_equals_searchsorted(n, gaps, side, seed):
    rng = np.random.default_rng(seed)
    time = np.arange(n) / 1000.0
    for g in gaps:
        time[g % n:] += 0.05  # a gap
    query = np.sort(rng.uniform(time[0] - 0.01, time[-1] + 0.01, 200))
    query[:10] = time[rng.integers(0, n, 10)]  # exact hits
    query = np.sort(query)
    assert np.array_equal(sample_index(time, query, side), np.searchsorted(time, query, side))


def test_period_flags_catch_a_missed_and_an_invented_patch():
    period = np.full(30, 0.1)
    period[10] = 0.2  # a missed patch
    period[20:22] = 0.05  # an invented one
    flags = period_flags(period, 0.25)
    assert np.flatnonzero(flags).tolist() == [10, 20, 21]


def test_period_flags_follow_hard_braking_and_still_catch_a_missed_patch():
    # 0.8 g from 25 to 4 m/s on a 2 m circumference: the revolution's duration
    # grows by up to 25 % a revolution at the end, beyond the tolerance, and none
    # of it is a fault; a patch missed during the braking still is
    circumference, decel, v0 = 2.0, 0.8 * 9.81, 25.0
    distance = np.arange(0.0, (v0**2 - 4.0**2) / (2 * decel), circumference)
    start = (v0 - np.sqrt(v0**2 - 2 * decel * distance)) / decel  # each revolution's
    period = np.diff(start)
    assert np.max(period[1:] / period[:-1]) > 1.25
    assert not period_flags(period, 0.25).any()
    for k in range(3, period.size - 1):
        missed = period_flags(np.r_[period[:k], period[k] + period[k + 1], period[k + 2 :]], 0.25)
        invented = period_flags(np.r_[period[:k], 0.4 * period[k], 0.6 * period[k],
                                      period[k + 1 :]], 0.25)
        assert missed[k] and not missed[:k].any()
        assert invented[k] and invented[k + 1] and not invented[:k].any()
        # near the stop (the last revolutions grow by 19 and 32 %) a fault
        # among the previous eight can cost one more revolution, never more
        assert missed.sum() <= 2 and invented.sum() <= 3
    # speeding up as hard
    assert not period_flags(period[::-1].copy(), 0.25).any()


def test_a_wheel_braking_to_a_stop_may_take_longer_but_not_shorter_periods():
    # Braking ever harder: 1 / period² falls 100, 83, 59, 35, 15, 4 [1/s²], and
    # its trend predicts the wheel stopped before the next revolution. Any
    # longer period may come next; a much shorter one is an invented patch (a
    # braking wheel cannot speed up), as when a causal level lags the falling
    # speed at a crawl and a false dip is cut.
    history = np.array([0.10, 0.10, 0.11, 0.13, 0.17, 0.26, 0.5])
    for longer in (0.6, 1.5, 5.0):
        assert not period_flags(np.array([longer]), 0.25, history)[0]
    assert not period_flags(np.array([0.45]), 0.25, history)[0]  # within the tolerance
    for shorter in (0.15, 0.08, 0.003):  # the median of the last three is 0.26
        assert period_flags(np.array([shorter]), 0.25, history)[0]
    # the same on the vectorised path (more than a stream's few revolutions)
    many = np.r_[history, 0.9, 0.08, np.full(20, 0.9)]
    assert period_flags(many, 0.25)[8]


def test_period_flags_with_history_equal_the_whole_run():
    rng = np.random.default_rng(0)
    period = 0.1 + 0.002 * rng.standard_normal(40)
    period[[7, 25]] = [0.2, 0.04]
    period[15] = np.nan  # across a gap
    whole = period_flags(period, 0.25)
    for split in (1, 5, 13, 30):
        tail = period_flags(period[split:], 0.25, history=period[:split])
        assert np.array_equal(tail, whole[split:])


def test_spikes_are_repaired_flagged_and_do_not_move_the_features():
    from smarttire.features import despike_recording
    from smarttire.simulate import SensorParameters, simulate_drive

    clean = simulate_drive("cornering", seed=5, duration=3.0)
    spiky = simulate_drive("cornering", seed=5, duration=3.0,
                           sensor=SensorParameters(spike_rate=30.0, spike_amplitude=100.0))
    despiked = despike_recording(spiky)
    repaired, spikes = despiked.recording, despiked.spikes
    assert "despike" in repaired.history[-1]
    injected = {name: np.abs(spiky[name] - clean[name]) > 9.81 for name in spikes}
    for name, where in spikes.items():
        caught = (where & injected[name]).sum() / injected[name].sum()
        # Radial spikes on the edge peaks hide in the signal's own swing (about
        # one in seven); elsewhere almost every one is caught.
        assert caught > (0.8 if name == "acc_radial" else 0.95), (name, caught)
        assert not (where & ~injected[name]).any(), name  # no clean sample touched
    assert despike_recording(clean).spikes == {}
    a, b = extract_features(clean), extract_features(spiky)
    assert len(a) == len(b)
    assert b["flags"].str.contains("spike").sum() > len(b) // 2
    rel = np.abs(b["radial_deflection"] - a["radial_deflection"]) / a["radial_deflection"]
    assert np.median(rel) < 1e-3
    assert np.nanmax(np.abs(b["lateral_slope"] - a["lateral_slope"])) < 0.01
