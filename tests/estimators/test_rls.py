"""RLS: the limits in which it equals plain least squares, and the load tracker."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.estimators import LoadTracker, RecursiveLeastSquares


@given(ys=st.lists(st.floats(-1e4, 1e4), min_size=1, max_size=60))
@settings(max_examples=50, deadline=None)
def test_forgetting_one_is_the_running_mean(ys):
    rls = RecursiveLeastSquares(1, forgetting=1.0, initial_covariance=1e12)
    for k, y in enumerate(ys, start=1):
        rls.partial_fit([1.0], y)
        assert rls.theta_[0] == pytest.approx(np.mean(ys[:k]), rel=1e-6, abs=1e-4)


@given(seed=st.integers(0, 10_000), n_params=st.integers(1, 5))
@settings(max_examples=30, deadline=None)
def test_general_regressor_equals_lstsq(seed, n_params):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(40, n_params))
    y = x @ rng.normal(size=n_params) + 0.1 * rng.normal(size=40)
    rls = RecursiveLeastSquares(n_params, forgetting=1.0, initial_covariance=1e10).fit(x, y)
    expected = np.linalg.lstsq(x, y, rcond=None)[0]
    assert np.allclose(rls.theta_, expected, rtol=1e-5, atol=1e-6)


def test_forgetting_equals_weighted_least_squares():
    rng = np.random.default_rng(5)
    x = rng.normal(size=(30, 2))
    y = rng.normal(size=30)
    lam = 0.9
    rls = RecursiveLeastSquares(2, forgetting=lam, initial_covariance=1e10).fit(x, y)
    w = np.sqrt(lam ** np.arange(29, -1, -1))
    expected = np.linalg.lstsq(x * w[:, None], y * w, rcond=None)[0]
    assert np.allclose(rls.theta_, expected, rtol=1e-5, atol=1e-6)


@given(
    ys=st.lists(st.floats(1000, 9000), min_size=1, max_size=40),
    lam=st.floats(0.5, 1.0),
)
@settings(max_examples=40, deadline=None)
def test_load_tracker_is_the_scalar_rls(ys, lam):
    tracker = LoadTracker(forgetting=lam, min_std_updates=1)
    rls = RecursiveLeastSquares(1, forgetting=lam, initial_covariance=1e9)
    for y in ys:
        load, std = tracker.update(y)
        rls.partial_fit([1.0], y)
        assert load == pytest.approx(rls.theta_[0], rel=1e-9)
        if np.isfinite(std):
            assert std == pytest.approx(rls.std_[0], rel=1e-6)


def test_load_std_matches_the_spread_of_the_estimate():
    """On steady noisy measurements, load_std is the estimate's actual scatter."""
    rng = np.random.default_rng(11)
    lam, sigma = 0.8, 100.0
    finals, stds = [], []
    for _ in range(400):
        load, std = LoadTracker(forgetting=lam).track(5000 + sigma * rng.standard_normal(60))
        finals.append(load[-1])
        stds.append(std[-1])
    assert np.std(finals) == pytest.approx(np.median(stds), rel=0.15)


def test_a_nan_measurement_keeps_the_estimate_and_widens_it():
    tracker = LoadTracker(forgetting=0.8)
    for y in [5000.0, 5100.0, 4900.0, 5000.0]:
        load, std = tracker.update(y)
    load_nan, std_nan = tracker.update(float("nan"))
    assert load_nan == load
    assert std_nan > std


def test_state_round_trips_through_json():
    tracker = LoadTracker(forgetting=0.9)
    tracker.track(np.array([5000.0, 5200.0, 5100.0]))
    state = json.loads(json.dumps(tracker.get_state()))
    again = LoadTracker(forgetting=0.9).set_state(state)
    assert again.update(5050.0) == tracker.update(5050.0)
    rls = RecursiveLeastSquares(2, forgetting=0.95).fit(np.eye(2), [1.0, 2.0])
    copy = RecursiveLeastSquares(2, forgetting=0.95).set_state(
        json.loads(json.dumps(rls.get_state()))
    )
    assert np.array_equal(copy.partial_fit([1, 1], 3.0).theta_, rls.partial_fit([1, 1], 3.0).theta_)


@pytest.mark.parametrize("lam", [0.0, 1.5, -1])
def test_bad_forgetting_is_rejected(lam):
    with pytest.raises(ValueError, match="forgetting"):
        RecursiveLeastSquares(1, forgetting=lam)
    with pytest.raises(ValueError, match="forgetting"):
        LoadTracker(forgetting=lam)


def test_tread_aware_estimator_recovers_load_and_tread_from_exact_features():
    from smarttire.estimators import TreadAwareLoadEstimator
    from smarttire.models import DeflectionLoadModel, TreadDepthModel

    rng = np.random.default_rng(2)
    L, P = rng.uniform(3600, 6700, 300), rng.uniform(200, 241, 300)
    V, T = rng.uniform(11, 28, 300), rng.uniform(2, 8, 300)
    d = 0.004 + 3e-6 * L - 2e-5 * P + 2e-8 * P**2 - 3e-7 * V**2 - 3e-5 * T
    c = 0.05 + 1.5e-5 * L - 1e-4 * P - 2e-6 * V**2 + 3e-3 * T
    defl = DeflectionLoadModel(speed_term=True, tread_term=True).fit(L, P, d, V, T)
    tread = TreadDepthModel(speed_term=True).fit(L, P, c, V, T)
    # A worn tyre at a steady load: the tread estimate corrects the deflection.
    n = 80
    load, p, v, t = np.full(n, 5200.0), np.full(n, 225.0), np.full(n, 20.0), np.full(n, 3.0)
    est = TreadAwareLoadEstimator(defl, tread, initial_tread=5.0).run(
        defl.predict(load, p, v, t), tread.predict(load, p, v, t), p, v
    )
    # The slow tread tracker (λ = 0.98) still remembers its first, prior-biased
    # revolutions a little after 80 of them.
    assert est["tread_depth"][-1] == pytest.approx(3.0, abs=2e-3)
    assert est["load"][-1] == pytest.approx(5200.0, rel=1e-4)
    # Without the tread model, the prior 5 mm leaves a bias.
    biased = TreadAwareLoadEstimator(defl, None, initial_tread=5.0).run(
        defl.predict(load, p, v, t), tread.predict(load, p, v, t), p, v
    )
    assert abs(biased["load"][-1] - 5200.0) > 1.0
    assert np.isnan(biased["tread_depth"]).all()


def test_tread_aware_update_one_at_a_time_equals_run():
    from smarttire.estimators import TreadAwareLoadEstimator
    from smarttire.models import DeflectionLoadModel, TreadDepthModel

    rng = np.random.default_rng(9)
    L, P = rng.uniform(3600, 6700, 200), rng.uniform(200, 241, 200)
    V, T = rng.uniform(11, 28, 200), rng.uniform(2, 8, 200)
    d = 0.004 + 3e-6 * L - 2e-5 * P - 3e-7 * V**2 - 3e-5 * T + 1e-5 * rng.normal(size=200)
    c = 0.05 + 1.5e-5 * L - 1e-4 * P + 3e-3 * T + 1e-4 * rng.normal(size=200)
    defl = DeflectionLoadModel(speed_term=True, tread_term=True).fit(L, P, d, V, T)
    tread = TreadDepthModel(speed_term=True).fit(L, P, c, V, T)
    args = (d[:50], c[:50], P[:50], V[:50])
    whole = TreadAwareLoadEstimator(defl, tread, initial_tread=5.0).run(*args)
    one = TreadAwareLoadEstimator(defl, tread, initial_tread=5.0)
    rows = np.array([one.update(*map(float, x)) for x in zip(*args, strict=True)])
    np.testing.assert_allclose(rows[:, 0], whole["load"], rtol=1e-12)
    np.testing.assert_allclose(rows[:, 2], whole["tread_depth"], rtol=1e-12)
