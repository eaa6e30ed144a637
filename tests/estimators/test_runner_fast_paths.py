"""The runner's short cuts for a stream's one-revolution blocks, against the
general computation they stand in for (bit for bit)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.estimators.multiple_model import make_tracker
from smarttire.estimators.runner import ModelRunner, _add_flag, _tracked_values
from smarttire.estimators.tracking import KalmanTracker, TrackerSettings

times = st.one_of(st.floats(-1e3, 1e3), st.just(math.nan), st.just(math.inf))


def _general_dt(last: float, time: np.ndarray, period: np.ndarray) -> np.ndarray:
    """The runner's ``_dt`` as written for any number of revolutions."""
    prev = np.r_[last, time[:-1]]
    with np.errstate(invalid="ignore"):
        dt = time - prev
    fallback = np.where(np.isfinite(period), period, 0.1)
    return np.where(np.isfinite(dt) & (dt > 0), dt, fallback)


class _Clock:
    """Just what ``ModelRunner._dt`` reads."""

    _dt = ModelRunner._dt

    def __init__(self, last: float) -> None:
        self._last_time = last


@settings(max_examples=300, deadline=None)
@given(last=times, time=st.lists(times, min_size=1, max_size=4),
       period=st.lists(st.one_of(st.floats(-1.0, 1.0), st.just(math.nan)), min_size=4,
                       max_size=4))
def test_dt_matches_the_general_computation(last, time, period):
    t = np.array(time)
    p = np.array(period[: t.size])
    with np.errstate(invalid="ignore"):
        got = _Clock(last)._dt(t, p)
    want = _general_dt(last, t, p)
    assert got.dtype == want.dtype and got.shape == want.shape
    assert np.array_equal(got, want, equal_nan=True)


values = st.one_of(st.floats(3000.0, 8000.0), st.just(math.nan))


@settings(max_examples=100, deadline=None)
@given(z=st.lists(values, min_size=1, max_size=6),
       dt=st.lists(st.floats(0.01, 0.2), min_size=6, max_size=6),
       valid=st.lists(st.booleans(), min_size=6, max_size=6),
       multiple=st.booleans())
def test_tracked_values_match_run(z, dt, valid, multiple):
    bank = {"process_noises": (10.0, 1000.0, 1e5)} if multiple else {}
    s = TrackerSettings(process_noise=1000.0, **bank)
    a, b = make_tracker(s), make_tracker(s)
    zs, dts, ok = np.array(z), np.array(dt[: len(z)]), np.array(valid[: len(z)])
    for _ in range(2):  # and continuing the state
        got = _tracked_values(a, zs, dts, ok)
        want = b.run(zs, dts, None, ok).value
        assert np.array_equal(got, want, equal_nan=True)
    assert a.get_state() == b.get_state()


def test_tracked_values_refuse_a_bad_dt_as_run_does():
    tracker = KalmanTracker(TrackerSettings(process_noise=1000.0))
    try:
        _tracked_values(tracker, np.array([5000.0]), np.array([0.0]), np.array([True]))
    except ValueError as exc:
        assert "dt" in str(exc)
    else:
        raise AssertionError("no ValueError")


@given(flag=st.sampled_from(["", "gap", "spike_radial,nan_lateral"]), on=st.booleans())
def test_add_flag_on_one_revolution(flag, on):
    one, general = [flag], [flag, ""]
    _add_flag(one, np.array([on]), "out_of_range")
    _add_flag(general, np.array([on, False]), "out_of_range")
    assert one == general[:1]
