"""The cheap paths of the front end and the stream against what they replace.

Each kernel below gives, for inputs small or large, exactly what the plain
numpy computation it stands in for gives (the same floats, the same flags):
a stream runs them on one revolution at a time, batch on thousands.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from smarttire.features import PERIOD_HISTORY, period_flags
from smarttire.signal import _jump_pairs, despike, median_1d
from smarttire.streaming import GAP_LIMIT, _Buffer, _in_order

finite = st.floats(-1e6, 1e6, allow_nan=False)
anything = st.floats(allow_nan=True, allow_infinity=True)


def _median_plain(x):
    return float(np.median(x))


@settings(deadline=None)  # a busy machine: no time limit per example
@given(arrays(np.float64, st.integers(1, 300), elements=finite))
def test_median_1d_is_numpys_median(x):
    assert median_1d(x) == _median_plain(x)


def _period_flags_plain(period, tolerance, history):
    """period_flags one sliding window of the history per revolution: the
    median of the known previous 1 / period², moved along the median of their
    successive slopes from the median of their positions to this one's."""
    past = np.zeros(0) if history is None else np.asarray(history, dtype=np.float64)
    h = PERIOD_HISTORY
    past = past[-h:]
    allp = np.concatenate([np.full(h - past.size, np.nan), past, period])
    windows = np.lib.stride_tricks.sliding_window_view(allp[:-1], h)
    reference = np.full(period.size, np.nan)
    short = np.zeros(period.size, dtype=bool)
    with np.errstate(all="ignore"):
        for k in range(period.size):
            w = windows[k]
            rate = 1.0 / (w * w)
            ok = (w > 0) & np.isfinite(w) & np.isfinite(rate)
            q = np.flatnonzero(ok).astype(np.float64)
            known = rate[ok]
            if known.size >= 3:
                slope = np.median(np.diff(known) / np.diff(q))
                predicted = np.median(known) + slope * (h - np.median(q))
                if predicted > 0:
                    reference[k] = 1.0 / np.sqrt(predicted)
                elif predicted <= 0:  # stopping: only a period too short is a fault
                    last = np.median(w[ok][-3:])
                    short[k] = period[k] / last - 1.0 < -tolerance
        return (np.abs(period / reference - 1.0) > tolerance) | short


period_values = st.one_of(st.floats(0.05, 0.3), st.just(math.nan), st.floats(0.0, 1.0))


@settings(deadline=None)  # a busy machine: no time limit per example
@given(
    period=st.lists(period_values, min_size=1, max_size=40),
    history=st.one_of(st.none(), st.lists(period_values, max_size=12)),
    tolerance=st.floats(0.05, 0.5),
)
def test_period_flags_few_and_many_equal_the_sliding_window(period, history, tolerance):
    p = np.array(period)
    expected = _period_flags_plain(p, tolerance, history)
    np.testing.assert_array_equal(period_flags(p, tolerance, history), expected)
    # one revolution at a time, the history growing: the stream's way
    past = list(history or [])
    for k in range(p.size):
        got = period_flags(p[k : k + 1], tolerance, np.array(past))
        assert bool(got[0]) == bool(expected[k])
        past.append(period[k])


def _jump_pairs_plain(x, floor):
    with np.errstate(invalid="ignore"):  # inf - inf
        step = np.diff(x)
        up, down = step > floor, step < -floor
    return np.flatnonzero((up[:-1] & down[1:]) | (down[:-1] & up[1:])) + 1


spiky = st.one_of(st.floats(-200.0, 200.0), st.sampled_from([0.0, 49.0, -49.0, 1e3, -1e3]),
                  anything)


@settings(deadline=None)  # a busy machine: no time limit per example
@given(arrays(np.float64, st.integers(0, 200), elements=spiky),
       st.sampled_from([0.0, 5.0 * 9.80665, 100.0, -1.0]))
def test_jump_pairs_equal_the_up_and_down_masks(x, floor):
    np.testing.assert_array_equal(_jump_pairs(x, floor), _jump_pairs_plain(x, floor))


def _despike_plain(x, half_window=3, n_sigmas=6.0, floor=5.0 * 9.80665):
    """despike as it was, with the up and down masks."""
    n = x.size
    spikes = np.zeros(n, dtype=bool)
    if n < 2 * half_window + 1:
        return x, spikes
    candidates = _jump_pairs_plain(x, floor)
    candidates = candidates[(candidates >= half_window) & (candidates < n - half_window)]
    if candidates.size == 0:
        return x, spikes
    offsets = np.r_[np.arange(-half_window, 0), np.arange(1, half_window + 1)]
    around = x[candidates[:, None] + offsets[None, :]]
    with np.errstate(invalid="ignore"):
        median = np.nanmedian(around, axis=1) if np.isnan(around).any() else np.median(
            around, axis=1)
        mad = np.median(np.abs(around - median[:, None]), axis=1)
        deviation = np.abs(x[candidates] - median)
        hit = (deviation > n_sigmas * 1.4826 * mad) & (deviation > floor)
    cleaned = x.copy()
    cleaned[candidates[hit]] = median[hit]
    spikes[candidates[hit]] = True
    return cleaned, spikes


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, st.integers(0, 400), elements=spiky))
def test_despike_marks_and_repairs_as_before(x):
    with np.errstate(all="ignore"):  # all-NaN neighbourhoods warn in both
        clean, where = despike(x)
        clean_plain, where_plain = _despike_plain(x)
    np.testing.assert_array_equal(where, where_plain)
    np.testing.assert_array_equal(clean, clean_plain)


def _in_order_plain(t, last):
    if t.size == 0:  # nothing out of order (the plain check indexed a step that is not there)
        return True
    with np.errstate(invalid="ignore"):
        steps = np.diff(np.concatenate([[last], t]))
        return bool(np.isfinite(t).all() and (steps > 0).all()
                    and not (steps[1:] > GAP_LIMIT).any()
                    and not (math.isfinite(last) and steps[0] > GAP_LIMIT))


times = st.one_of(st.floats(0.0, 10.0), st.sampled_from([math.nan, math.inf, -math.inf]))


@settings(deadline=None)  # a busy machine: no time limit per example
@given(st.lists(st.one_of(st.floats(-0.1, 2.5), st.sampled_from([math.nan, math.inf])),
                max_size=80),
       st.one_of(st.just(-math.inf), times))
def test_in_order_short_and_long_blocks_agree_with_the_steps(steps, last):
    start = 0.0 if not math.isfinite(last) else last
    t = start + np.cumsum(np.array(steps, dtype=np.float64)) if steps else np.zeros(0)
    assert _in_order(t, last) == _in_order_plain(t, last)


@settings(deadline=None)  # a busy machine: no time limit per example
@given(st.lists(st.tuples(st.integers(0, 3000), st.integers(0, 4000)), max_size=20))
def test_buffer_holds_what_was_appended_and_not_dropped(ops):
    buf = _Buffer()
    held = np.zeros((2, 0))
    n = 0
    views = []
    for add, drop in ops:
        block = np.arange(n, n + add, dtype=np.float64)
        buf.append(("time", "x"), [block, -block])
        held = np.concatenate([held, np.stack([block, -block])], axis=1)
        n += add
        data = buf.data()
        np.testing.assert_array_equal(data["time"], held[0])
        np.testing.assert_array_equal(data["x"], held[1])
        views.append((data["time"], held[0].copy()))
        buf.drop(drop)
        held = held[:, drop:]
        assert buf.size == held.shape[1]
    for view, was in views:  # what was given out never changes
        np.testing.assert_array_equal(view, was)


@settings(deadline=None)  # a busy machine: no time limit per example
@given(arrays(np.float64, st.tuples(st.integers(0, 30), st.integers(1, 9)), elements=finite))
def test_row_medians_are_numpys(a):
    from smarttire.signal import row_median

    np.testing.assert_array_equal(row_median(a), np.median(a, axis=1))


@pytest.mark.parametrize("block", [1, 3, 4])
def test_features_block_by_block_equal_the_whole_table(monkeypatch, block):
    from smarttire import features
    from tests.toy_signal import toy_recording

    rec, _ = toy_recording(duration=1.5, speed=(14.0, 22.0), noise=3.0, seed=4,
                           lateral_gain=0.05)
    whole = features.front_end(rec)
    monkeypatch.setattr(features, "REVOLUTION_BLOCK", block)
    blocks = features.front_end(rec)
    assert len(whole) > block
    for name, column in whole.columns.items():
        if name == "flags":
            assert list(blocks.columns[name]) == list(column)
        else:
            np.testing.assert_array_equal(blocks.columns[name], column, err_msg=name)
    for name, values in whole.windows.items():
        np.testing.assert_array_equal(blocks.windows[name], values, err_msg=name)


@settings(deadline=None)  # a busy machine: no time limit per example
@given(arrays(np.float64, st.integers(0, 600), elements=spiky), st.floats(0.0, 300.0),
       st.sampled_from([7, 64, 1 << 16]))
def test_large_steps_chunk_by_chunk_equal_one_pass(x, limit, chunk):
    import smarttire.signal as signal

    with np.errstate(invalid="ignore"):  # inf - inf
        step = np.abs(np.diff(x))
        expected = np.flatnonzero(step > limit)
    old = signal.STEP_CHUNK
    signal.STEP_CHUNK = chunk
    try:
        np.testing.assert_array_equal(signal._large_steps(x, limit), expected)
    finally:
        signal.STEP_CHUNK = old


@settings(deadline=None)  # a busy machine: no time limit per example
@given(arrays(np.float64, st.integers(0, 600), elements=st.floats(-1.0, 1.0)),
       st.floats(0.0, 1.5), st.sampled_from([5, 64]))
def test_steps_over_chunk_by_chunk_equal_one_pass(x, limit, chunk):
    import smarttire.revolutions as revolutions

    time = np.cumsum(np.abs(x))
    expected = np.flatnonzero(np.diff(time) > limit)
    old = revolutions.STEP_CHUNK
    revolutions.STEP_CHUNK = chunk
    try:
        np.testing.assert_array_equal(revolutions._steps_over(time, limit), expected)
    finally:
        revolutions.STEP_CHUNK = old


@settings(deadline=None)  # a busy machine: no time limit per example
@given(st.lists(st.integers(1, 40), min_size=1, max_size=30), st.integers(0, 2**31),
       st.sampled_from([3, 16, 1 << 16]))
def test_below_marks_chunk_by_chunk_equal_the_marks_spread(sizes, seed, chunk):
    import smarttire.revolutions as revolutions

    sizes_arr = np.array(sizes)
    rng = np.random.default_rng(seed)
    marks = rng.normal(size=sizes_arr.size)
    marks[rng.random(marks.size) < 0.2] = np.inf
    smooth = rng.normal(size=int(sizes_arr.sum()))
    expected = smooth < np.repeat(marks, sizes_arr)
    old = revolutions.STEP_CHUNK
    revolutions.STEP_CHUNK = chunk
    try:
        np.testing.assert_array_equal(revolutions._below_marks(smooth, marks, sizes_arr),
                                      expected)
    finally:
        revolutions.STEP_CHUNK = old
