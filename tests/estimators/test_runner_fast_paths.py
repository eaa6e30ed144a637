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


@settings(max_examples=50, deadline=None)
@given(n_points=st.sampled_from([256, 512, 1024]), half_width=st.sampled_from([0.08, 0.1]),
       fraction=st.floats(0.0, 0.08), seed=st.integers(0, 2**16))
def test_window_masks_match_the_angle_formula(n_points, half_width, fraction, seed):
    from smarttire.estimators.table1._windows import OUTSIDE, outside_level, region
    from smarttire.features import WindowSettings

    ws = WindowSettings(n_points=n_points, half_width=half_width)
    angle = np.abs(ws.angle())
    assert np.array_equal(region(ws, fraction), angle <= 2.0 * np.pi * fraction + 1e-12)
    w = np.random.default_rng(seed).normal(size=(3, ws.n_window))
    ends = angle >= 2.0 * np.pi * (ws.half_width - OUTSIDE)
    assert np.array_equal(outside_level(w, ws), w[:, ends].mean(axis=1))


@settings(max_examples=100, deadline=None)
@given(value=st.lists(st.floats(-10.0, 10.0), min_size=1, max_size=5),
       k=st.integers(2, 5))
def test_inverse_interp_index_matches_clip(value, k):
    from smarttire.estimators.table1.load_methods import _inverse_interp

    v = np.array(value)
    ref = np.sort(np.random.default_rng(k).normal(size=(v.size, k)), axis=1)
    loads = np.linspace(3000.0, 7000.0, k)
    j = np.clip((ref < v[:, None]).sum(axis=1), 1, k - 1)
    rows = np.arange(v.size)
    a0, a1 = ref[rows, j - 1], ref[rows, j]
    want = loads[j - 1] + (v - a0) * (loads[j] - loads[j - 1]) / (a1 - a0)
    assert np.array_equal(_inverse_interp(v, ref, loads), want, equal_nan=True)


def test_radial_amplitude_curves_follow_a_new_fitted_state():
    from smarttire.estimators.table1.load_methods import RadialAmplitudeLoad

    def curves(shift: float) -> list[dict]:
        return [{"pressure": p, "loads": [3000.0, 7000.0],
                 "coefficients": [[0.0, 0.0, 100.0 + shift], [0.0, 0.0, 300.0 + shift]]}
                for p in (200.0, 240.0)]

    est = RadialAmplitudeLoad()
    est.curves_ = curves(0.0)
    first = est._set_loads(np.array([200.0]), np.array([50.0]))
    est.curves_ = curves(100.0)
    second = est._set_loads(np.array([200.0]), np.array([50.0]))
    assert first[0][0] == 5000.0 and second[0][0] == 3000.0


@settings(max_examples=300, deadline=None)
@given(rows=st.integers(1, 4), k=st.integers(1, 24), seed=st.integers(0, 2**16),
       special=st.lists(st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0]),
                        max_size=4))
def test_row_median_matches_numpy(rows, k, seed, special):
    from smarttire.estimators.table1._windows import row_median

    rng = np.random.default_rng(seed)
    x = rng.normal(size=(rows, k)) * 10.0 ** rng.integers(-3, 4)
    x[rng.integers(0, rows, len(special)), rng.integers(0, k, len(special))] = special
    with np.errstate(invalid="ignore"):
        want = np.median(x, axis=1)
        got = row_median(x)
    assert got.dtype == want.dtype and got.shape == want.shape
    assert np.array_equal(got, want, equal_nan=True)
    assert np.array_equal(np.signbit(got), np.signbit(want))


def test_measure_given_is_measure_for_every_method(small_model):
    """The runner's shared input check gives each method's own measure(),
    including the refusal of a block without an input."""
    from smarttire.errors import MissingInputError
    from tests.estimators._data import drive

    data = drive("cornering")
    blocks = [data.take(np.arange(k, k + 1)) for k in range(0, len(data), max(1, len(data) // 5))]
    blocks.append(data.take(np.arange(min(40, len(data)))))
    lacking = data.take(np.arange(3))
    lacking = type(lacking)({k: v for k, v in lacking.columns.items() if k != "pressure"},
                            {k: v for k, v in lacking.windows.items() if k != "acc_tangential"},
                            lacking.settings)
    for block in [*blocks, lacking]:
        present: dict[str, bool] = {}
        for method in small_model.methods.values():
            try:
                want = method.measure(block)
            except MissingInputError as exc:
                try:
                    method._measure_given(block, present)
                except MissingInputError as got:
                    assert str(got) == str(exc)
                else:
                    raise AssertionError(f"{method.name}: no MissingInputError") from None
                continue
            got = method._measure_given(block, present)
            for field in ("value", "slope", "std"):
                a, b = getattr(got, field), getattr(want, field)
                assert np.array_equal(a, b, equal_nan=True), (method.name, field)
        assert all(present[name] == block.has(name) for name in present)


@settings(max_examples=200, deadline=None)
@given(rows=st.integers(0, 4), seed=st.integers(0, 2**16),
       special=st.lists(st.sampled_from([math.nan, math.inf, -math.inf, -0.0]), max_size=3))
def test_outside_level_is_the_mean_of_the_ends(rows, seed, special):
    from smarttire.estimators.table1._windows import OUTSIDE, outside_level
    from smarttire.features import WindowSettings

    ws = WindowSettings()
    rng = np.random.default_rng(seed)
    w = rng.normal(size=(rows, ws.n_window)) * 10.0 ** rng.integers(-3, 4)
    if rows:
        w[rng.integers(0, rows, len(special)), rng.integers(0, ws.n_window, len(special))] = special
    ends = np.abs(ws.angle()) >= 2.0 * np.pi * (ws.half_width - OUTSIDE)
    with np.errstate(invalid="ignore"):
        want = w[:, ends].mean(axis=1)
        got = outside_level(w, ws)
    assert got.dtype == want.dtype and got.shape == want.shape
    assert np.array_equal(got, want, equal_nan=True)
    assert np.array_equal(np.signbit(got), np.signbit(want))


@given(v=st.one_of(st.floats(allow_nan=True, allow_infinity=True)),
       lo=st.floats(-1e4, 1e4), width=st.floats(0.0, 1e4))
def test_outside_on_one_value_matches_the_array_comparison(v, lo, width):
    from smarttire.estimators.runner import _outside

    limits = (lo, lo + width)
    values = np.array([v, v])
    assert _outside(values[:1], limits).tolist() == _outside(values, limits).tolist()[:1]
    assert _outside(values[:1], limits).dtype == np.bool_


@given(fraction=st.floats(0.0, 0.1), stride=st.integers(1, 5))
def test_region_points_are_the_strided_region(fraction, stride):
    from smarttire.estimators.table1._windows import region, region_points
    from smarttire.features import WindowSettings

    ws = WindowSettings()
    x = np.arange(3 * ws.n_window, dtype=np.float64).reshape(3, ws.n_window)
    assert np.array_equal(x[:, region_points(ws, fraction, stride)],
                          x[:, region(ws, fraction)][:, ::stride])
