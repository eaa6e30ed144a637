"""The multiple-model tracker: closed forms, outliers, steps, noise, bounds, state."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.estimators.multiple_model import (
    START_MEASUREMENTS,
    MultipleModelTracker,
    make_tracker,
)
from smarttire.estimators.tracking import KalmanTracker, TrackerSettings

BANK = (5.0**2, 30.0**2, 170.0**2, 1000.0**2)  # N²/s, for a load near 5 kN


def bank(**kwargs):
    return TrackerSettings(process_noise=0.0, process_noises=BANK, **kwargs)


def test_equal_models_reduce_to_the_riccati_gain():
    # Every model the same random walk and R pinned: a scalar Kalman filter,
    # whose variance converges to the steady state of the Riccati equation.
    q, r, dt = 400.0, 100.0**2, 0.1
    s = TrackerSettings(process_noise=0.0, process_noises=(q, q, q), measurement_noise=r,
                        noise_weight=1e12, noise_forgetting=1.0, gate=math.inf)
    rng = np.random.default_rng(0)
    out = MultipleModelTracker(s).run(5000.0 + 100.0 * rng.standard_normal(300), dt)
    qd = q * dt
    prior = (qd + math.sqrt(qd * qd + 4.0 * qd * r)) / 2.0
    posterior = prior * r / (prior + r)
    assert out.std[-1] ** 2 == pytest.approx(posterior, rel=1e-9)
    assert out.measurement_std[-1] == pytest.approx(100.0, rel=1e-6)


def test_a_planted_outlier_is_refused_and_the_state_does_not_move():
    rng = np.random.default_rng(1)
    z = 5000.0 + 100.0 * rng.standard_normal(200)
    z[150] = 50_000.0
    out = MultipleModelTracker(bank(measurement_noise=100.0**2)).run(z, 0.1)
    assert out.gated[150] and out.gated.sum() <= 2
    assert out.value[150] == pytest.approx(out.value[149], rel=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_a_load_step_is_followed_within_five_revolutions(seed):
    rng = np.random.default_rng(seed)
    truth = np.where(np.arange(300) < 200, 5000.0, 6000.0)  # 1 kN
    z = truth + 100.0 * rng.standard_normal(300)
    out = MultipleModelTracker(bank(measurement_noise=100.0**2)).run(z, 0.1)
    assert np.all(np.abs(out.value[205:] - 6000.0) < 300.0)


def test_the_bandwidth_follows_the_data():
    # A constant load: the slowest model wins and the estimate is far smoother
    # than a mid-bandwidth random walk's. A fast-moving load: a fast model wins.
    rng = np.random.default_rng(2)
    n, dt = 600, 0.1
    z = 5000.0 + 100.0 * rng.standard_normal(n)
    imm = MultipleModelTracker(bank(measurement_noise=100.0**2))
    out = imm.run(z, dt)
    assert sum(imm.mode_probabilities[:2]) > 0.6
    single = KalmanTracker(TrackerSettings(process_noise=170.0**2,
                                           measurement_noise=100.0**2)).run(z, dt)
    assert np.std(out.value[200:] - 5000.0) < 0.6 * np.std(single.value[200:] - 5000.0)
    t = np.arange(n) * dt
    moving = 5000.0 + 600.0 * np.sin(2 * np.pi * 0.5 * t) + 100.0 * rng.standard_normal(n)
    fast = MultipleModelTracker(bank(measurement_noise=100.0**2))
    fast.run(moving, dt)
    assert sum(fast.mode_probabilities[2:]) > 0.5


@pytest.mark.parametrize("prior", [None, 10.0**2, 100.0**2, 1000.0**2])
def test_the_noise_is_learned_from_any_prior(prior):
    rng = np.random.default_rng(3)
    n = 1500
    walk = 5000.0 + np.cumsum(20.0 * rng.standard_normal(n))
    z = walk + 150.0 * rng.standard_normal(n)
    out = MultipleModelTracker(bank(measurement_noise=prior)).run(z, 0.1)
    assert out.measurement_std[-1] == pytest.approx(150.0, rel=0.25)


def test_own_variances_add_to_the_learned_noise():
    # Revolutions with a larger own variance are weighted less; the learned
    # part is what the data add (here nothing).
    rng = np.random.default_rng(4)
    n = 1000
    sigma = np.where(rng.random(n) < 0.5, 50.0, 200.0)
    z = 5000.0 + sigma * rng.standard_normal(n)
    out = MultipleModelTracker(bank()).run(z, 0.1, r=sigma**2)
    assert np.median(out.measurement_std[sigma == 50.0]) < 70.0
    assert np.median(out.measurement_std[sigma == 200.0]) > 190.0


@pytest.mark.parametrize("seed", range(4))
def test_sigma_coverage_on_a_drive_with_steps(seed):
    # Rare steps, a wandering load and a rig prior 3x too small. The mixture's
    # σ is conservative on constant stretches (the faster models' spread is
    # in it), so the upper tolerance is wide; a σ half as large as it should
    # be would give a 1σ coverage near 0.38 and fail.
    rng = np.random.default_rng(seed)
    n = 2000
    jumps = np.where(rng.random(n) < 0.01, 0.2 * rng.standard_normal(n), 0.0)
    level = 5000.0 * np.exp(np.cumsum(jumps + 0.002 * rng.standard_normal(n)))
    z = level + 0.02 * level * rng.standard_normal(n)
    out = MultipleModelTracker(bank(measurement_noise=30.0**2)).run(z, 0.1)
    err = np.abs(out.value - level)[20:]
    std = out.std[20:]
    assert 0.55 <= np.mean(err <= std) <= 0.92
    assert 0.85 <= np.mean(err <= 2 * std) <= 0.995


def test_faulty_revolutions_only_predict():
    z = np.full(50, 5000.0)
    z[20:30] = 9000.0
    valid = np.ones(50, dtype=bool)
    valid[20:30] = False
    out = MultipleModelTracker(bank(measurement_noise=100.0**2)).run(z, 0.1, valid=valid)
    assert np.allclose(out.value[19:31], out.value[19])


def test_the_first_measurements_start_it_at_their_mean():
    z = np.array([5000.0, 5100.0, 4900.0, 5000.0, 5200.0, 5000.0, 5000.0])
    out = MultipleModelTracker(bank()).run(z, 0.1)
    # Without a prior, R is known from the third measurement (one difference).
    assert np.isnan(out.std[:2]).all() and np.isfinite(out.std[2:]).all()
    assert out.value[1] == pytest.approx(5050.0)
    assert out.value[START_MEASUREMENTS - 1] == pytest.approx(z[:START_MEASUREMENTS].mean())
    with_prior = MultipleModelTracker(bank(measurement_noise=100.0**2)).run(z, 0.1)
    assert np.isfinite(with_prior.std).all()
    assert with_prior.std[0] == pytest.approx(100.0)


def test_resume_from_json_state_is_bit_for_bit():
    rng = np.random.default_rng(5)
    z = 5000.0 + 100.0 * rng.standard_normal(300)
    z[100] = 40_000.0
    z[200:] += 1000.0
    valid = rng.random(300) > 0.05
    s = bank(measurement_noise=80.0**2, lower=0.0)
    whole = MultipleModelTracker(s).run(z, 0.1, valid=valid)
    first = MultipleModelTracker(s)
    a = first.run(z[:137], 0.1, valid=valid[:137])
    state = json.loads(json.dumps(first.get_state(), allow_nan=False))
    b = MultipleModelTracker(s).set_state(state).run(z[137:], 0.1, valid=valid[137:])
    assert np.array_equal(np.r_[a.value, b.value], whole.value)
    assert np.array_equal(np.r_[a.std, b.std], whole.std)


def test_a_state_of_another_tracker_is_refused():
    kalman = KalmanTracker(TrackerSettings(process_noise=1.0))
    with pytest.raises(ValueError, match="multiple-model"):
        MultipleModelTracker(bank()).set_state(kalman.get_state())


@settings(max_examples=40, deadline=None)
@given(st.lists(st.one_of(st.floats(-1e4, 1e4), st.just(float("nan"))), min_size=1,
                max_size=80),
       st.lists(st.booleans(), min_size=80, max_size=80))
def test_bounds_hold_under_any_pattern(values, valid):
    s = TrackerSettings(process_noise=0.0, process_noises=(1e-4, 1e-2, 1.0), lower=0.0,
                        upper=8.0, measurement_noise=0.1)
    out = MultipleModelTracker(s).run(np.array(values), 0.1, valid=np.array(valid[:len(values)]))
    finite = out.value[np.isfinite(out.value)]
    assert np.all((finite >= 0.0) & (finite <= 8.0))


def test_settings_round_trip_and_factory():
    s = bank(measurement_noise=4.0)
    assert TrackerSettings.from_dict(json.loads(json.dumps(s.to_dict()))) == s
    assert isinstance(make_tracker(s), MultipleModelTracker)
    assert isinstance(make_tracker(TrackerSettings(process_noise=1.0)), KalmanTracker)
    for bad in ((1.0,), (1.0, -1.0), (1.0, float("inf")), ("a", 1.0)):
        with pytest.raises(ValueError, match="process_noises"):
            TrackerSettings(process_noise=0.0, process_noises=bad)
    with pytest.raises(ValueError, match="switch_rate"):
        TrackerSettings(process_noise=0.0, switch_rate=0.0)
