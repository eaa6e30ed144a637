"""The trackers' per-revolution code against its frozen step-by-step copy.

``_reference_imm.py`` holds the multiple-model tracker, the Kalman tracker and
the runner's load and tread depth loop as they were before they were written
out for speed. Over varied settings and inputs (gated outliers, steps that
restart the models, NaN and infinite measurements, invalid own variances,
invalid revolutions, a reset, a resume from JSON state mid-drive, in either
direction between the two codes) both must give the same numbers bit for
bit, and the same state.
"""

from __future__ import annotations

import json
import math
import struct
import sys
from itertools import pairwise

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smarttire.estimators.multiple_model import MultipleModelTracker
from smarttire.estimators.runner import ModelRunner
from smarttire.estimators.tracking import KalmanTracker, TrackerSettings
from smarttire.features import front_end
from smarttire.simulate import simulate_drive
from tests.estimators import _reference_imm as ref

# From Python 3.12, builtins.sum of floats is compensated (Neumaier): the old
# code's sums then round differently from 3.11's, which the new code keeps.
pytestmark = pytest.mark.skipif(
    sys.version_info >= (3, 12),
    reason="builtins.sum of floats is compensated from Python 3.12: the reference's "
           "sums round differently there")

INF = math.inf


def bits(x: object) -> object:
    """A float as its bits (every NaN one value); other things as they are."""
    if isinstance(x, float):
        return "nan" if x != x else struct.pack("<d", x)
    if isinstance(x, (list, tuple)):
        return [bits(v) for v in x]
    if isinstance(x, dict):
        return {k: bits(v) for k, v in x.items()}
    return x


def assert_same(a: object, b: object) -> None:
    assert bits(a) == bits(b)


def json_round_trip(state: dict) -> dict:
    return json.loads(json.dumps(state))


@st.composite
def measurements(draw, own: bool):
    """A drive's measurements: a level that walks and steps, with noise,
    gated outliers, runs of outliers on one side, NaN and infinite values,
    invalid revolutions and (with ``own``) invalid own variances."""
    n = draw(st.integers(1, 90))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    sigma = draw(st.sampled_from([1.0, 30.0, 100.0, 400.0]))
    walk = draw(st.sampled_from([0.0, 5.0, 50.0]))
    level = 5000.0 + np.cumsum(walk * rng.standard_normal(n))
    for k in rng.integers(0, n, size=draw(st.integers(0, 3))):
        level[k:] += rng.choice([-1.0, 1.0]) * draw(st.sampled_from([3.0, 10.0, 60.0])) * sigma
    z = level + sigma * rng.standard_normal(n)
    p_out = draw(st.sampled_from([0.0, 0.05, 0.2]))
    out = rng.random(n) < p_out
    z[out] += (rng.choice([-1.0, 1.0], size=int(out.sum()))
               * draw(st.sampled_from([20.0, 100.0])) * sigma)
    z[rng.random(n) < draw(st.sampled_from([0.0, 0.05, 0.2]))] = np.nan
    if draw(st.booleans()):
        z[rng.integers(0, n)] = rng.choice([np.inf, -np.inf])
    valid = rng.random(n) >= draw(st.sampled_from([0.0, 0.1]))
    fixed = draw(st.booleans())  # one dt throughout (the mixing is kept), or varied
    dt = np.full(n, 0.09) if fixed else rng.uniform(0.02, 0.2, n)
    r: list[float | None] = [None] * n
    if own:
        r = (sigma**2 * rng.uniform(0.2, 3.0, n)).tolist()
        for k in rng.integers(0, n, size=draw(st.integers(0, 2))):
            r[k] = float(rng.choice([np.nan, 0.0, -1.0, np.inf]))
    return list(zip(z.tolist(), dt.tolist(), r, valid.tolist(), strict=True))


#: calibrate's bank for a 5 kN load (its LOAD_BANDWIDTHS), and the docs' example.
BANKS = (tuple((b * 5000.0) ** 2 for b in (0.001, 0.0055, 0.03, 0.17)),
         (5.0**2, 30.0**2, 170.0**2, 1000.0**2))


@st.composite
def bank_settings(draw):
    m = draw(st.sampled_from([2, 3, 4, 4, 4, 5]))
    lower, upper = draw(st.sampled_from([(-INF, INF), (0.0, INF), (4800.0, 5600.0)]))
    qs = tuple(draw(st.lists(st.floats(1e-2, 1e7), min_size=m, max_size=m)))
    if m == 4 and draw(st.booleans()):
        qs = draw(st.sampled_from(BANKS))
    return TrackerSettings(
        process_noise=0.0,
        process_noises=qs,
        measurement_noise=draw(st.one_of(st.none(), st.floats(1.0, 1e6))),
        noise_weight=draw(st.floats(0.5, 100.0)),
        noise_forgetting=draw(st.floats(0.9, 1.0)),
        gate=draw(st.sampled_from([1.5, 3.0, 4.0, INF])),
        lower=lower, upper=upper,
        switch_rate=draw(st.sampled_from([0.05, 0.2, 3.0])),
    )


def run_both(old, new, steps, resume_at: int, reset_at: int):
    """Feed both trackers ``steps``; at ``resume_at`` each continues as a new
    tracker from the other's state through JSON; at ``reset_at`` both reset."""
    for k, (z, dt, r, valid) in enumerate(steps):
        if k == resume_at:
            s_old = json_round_trip(old.get_state())
            s_new = json_round_trip(new.get_state())
            assert_same(s_old, s_new)
            # An old state resumes in the new code, and the other way round.
            old, new = type(old)(old.settings).set_state(s_new), type(new)(
                new.settings).set_state(s_old)
        if k == reset_at:
            old.reset()
            new.reset()
        a = old.update(z, dt, r, valid)
        b = new.update(z, dt, r, valid)
        assert_same(a, b)
        assert_same((old.value, old.std, old.measurement_std),
                    (new.value, new.std, new.measurement_std))
    assert_same(old.get_state(), new.get_state())
    return old, new


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(bank_settings(), st.data())
def test_the_multiple_model_tracker_equals_the_reference(s, data):
    own = data.draw(st.booleans())
    steps = data.draw(measurements(own))
    resume_at = data.draw(st.integers(0, len(steps)))
    reset_at = data.draw(st.sampled_from([-1, -1, data.draw(st.integers(0, len(steps)))]))
    old, new = run_both(ref.MultipleModelTracker(s), MultipleModelTracker(s), steps,
                        resume_at, reset_at)
    assert (old.n_updates, old.n_gated, old.n_steps) == (new.n_updates, new.n_gated,
                                                         new.n_steps)
    assert old.mode_probabilities == new.mode_probabilities


@pytest.mark.parametrize("own", [False, True])
@pytest.mark.parametrize("bank", BANKS)
def test_outliers_steps_and_gaps_of_a_four_model_bank_equal_the_reference(bank, own):
    # Planted: refused outliers, steps that restart the models, NaN
    # measurements, invalid revolutions, a resume from JSON state mid-drive.
    rng = np.random.default_rng(5)
    n = 400
    z = np.where(np.arange(n) < 150, 5000.0, 6500.0) + 100.0 * rng.standard_normal(n)
    z[250:] -= 2500.0
    z[[60, 61, 90, 200, 300]] += np.array([5e4, -5e4, 4e4, -4e4, 6e4])
    z[rng.integers(0, n, 20)] = np.nan
    valid = rng.random(n) > 0.05
    r = (100.0**2 * rng.uniform(0.5, 2.0, n)).tolist() if own else [None] * n
    dt = rng.uniform(0.07, 0.12, n).tolist()
    steps = list(zip(z.tolist(), dt, r, valid.tolist(), strict=True))
    s = TrackerSettings(process_noise=0.0, process_noises=bank,
                        measurement_noise=None if own else 100.0**2)
    old, new = run_both(ref.MultipleModelTracker(s), MultipleModelTracker(s), steps, 220, -1)
    assert new.n_gated >= 5 and new.n_steps >= 1
    assert (old.n_updates, old.n_gated, old.n_steps) == (new.n_updates, new.n_gated,
                                                         new.n_steps)


@settings(max_examples=40, deadline=None)
@given(bank_settings(), st.data())
def test_the_multiple_model_run_equals_the_reference(s, data):
    steps = data.draw(measurements(False))
    z, dt, _, valid = (list(c) for c in zip(*steps, strict=True))
    a = ref.MultipleModelTracker(s).run(z, dt, None, valid)
    b = MultipleModelTracker(s).run(z, dt, None, valid)
    for name in ("value", "std", "measurement_std", "innovation", "gated", "step"):
        assert_same(getattr(a, name).tolist(), getattr(b, name).tolist())


@st.composite
def kalman_settings(draw):
    lower, upper = draw(st.sampled_from([(-INF, INF), (0.0, INF), (4800.0, 5600.0)]))
    initial = draw(st.booleans())
    return TrackerSettings(
        process_noise=draw(st.floats(0.0, 1e6)),
        rate=draw(st.booleans()),
        measurement_noise=draw(st.one_of(st.none(), st.floats(1.0, 1e6))),
        noise_weight=draw(st.floats(0.5, 100.0)),
        noise_forgetting=draw(st.floats(0.9, 1.0)),
        gate=draw(st.sampled_from([1.5, 3.0, 4.0, INF])),
        step_threshold=draw(st.sampled_from([2.0, 5.0, INF])),
        step_drift=draw(st.sampled_from([0.0, 0.5, 2.0])),
        lower=lower, upper=upper,
        initial_std=draw(st.floats(1.0, 1e3)) if initial else None,
    )


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kalman_settings(), st.data())
def test_the_kalman_tracker_equals_the_reference(s, data):
    own = data.draw(st.booleans())
    steps = data.draw(measurements(own))
    initial = None
    if s.initial_std is not None:
        initial = min(max(5000.0, s.lower), s.upper)
    resume_at = data.draw(st.integers(0, len(steps)))
    reset_at = data.draw(st.sampled_from([-1, -1, data.draw(st.integers(0, len(steps)))]))
    old, new = ref.KalmanTracker(s, initial), KalmanTracker(s, initial)
    for k, (z, dt, r, valid) in enumerate(steps):
        if k == resume_at:
            s_old = json_round_trip(old.get_state())
            s_new = json_round_trip(new.get_state())
            assert_same(s_old, s_new)
            old = ref.KalmanTracker(s, initial).set_state(s_new)
            new = KalmanTracker(s, initial).set_state(s_old)
        if k == reset_at:
            old.reset()
            new.reset()
        assert_same(old.update(z, dt, r, valid), new.update(z, dt, r, valid))
        assert_same((old.value, old.std, old.rate, old.measurement_std),
                    (new.value, new.std, new.rate, new.measurement_std))
    assert_same(old.get_state(), new.get_state())


# -- the runner ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def drive_data(small_model):
    rec = simulate_drive("mixed", seed=41, duration=8.0)
    return front_end(rec, small_model.features, small_model.window,
                     small_model.rolling_circumference)


def _faulty(model, data, faults):
    """``data`` with planted faults: flagged revolutions, scaled contact
    lengths (outliers of the tread depth and contact length load) and the
    chosen load method's own inputs lost (NaN: a fallback stands in) or scaled
    (gated load outliers)."""
    runner = ModelRunner(model)
    shared = {i for name in runner.fallbacks for i in model.methods[name].required_inputs()}
    inputs = [i for i in model.methods[runner.chosen["load"]].required_inputs()
              if i in data.columns and i not in shared]
    assert inputs, "the chosen load method reads a feature its fallbacks do not"
    columns = {name: data.column(name).copy() for name in ("contact_length", *inputs)}
    flags = data.flags()
    for k, kind, factor in faults:
        if k >= len(data):
            continue
        if kind == "lost":
            for name in inputs:
                columns[name][k] = np.nan
        elif kind == "scale":
            for name in inputs:
                columns[name][k] *= float(np.exp(factor))
        elif kind == "contact":
            columns["contact_length"][k] *= float(np.exp(factor))
        else:
            flags[k] = kind
    return data.with_columns(flags=flags, **columns)


def _compare(a: dict, b: dict) -> None:
    assert list(a) == list(b)
    for name in a:
        if name == "flags":
            assert list(a[name]) == list(b[name])
        else:
            assert_same(np.asarray(a[name]).tolist(), np.asarray(b[name]).tolist())


@settings(max_examples=20, deadline=None, suppress_health_check=[
    HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(faults=st.lists(st.tuples(st.integers(0, 70), st.sampled_from(
    ["lost", "lost", "scale", "contact", "spike_radial", "saturation_radial", "nan_radial"]),
    st.floats(-3.0, 3.0)), max_size=15),
    cuts=st.lists(st.integers(1, 69), max_size=4, unique=True),
    resume=st.integers(0, 4), pressure=st.sampled_from([0.0, 0.04]))
def test_the_runner_equals_the_reference(small_model, drive_data, faults, cuts, resume,
                                         pressure):
    # pressure: the pressure channel's σ (tracking.pressure_std), 0 or a TPMS's
    small_model = small_model.with_pressure_accuracy(pressure)
    data = _faulty(small_model, drive_data, faults)
    edges = [0, *sorted(c for c in cuts if c < len(data)), len(data)]
    old, new = ref.ReferenceRunner(small_model), ModelRunner(small_model)
    assert isinstance(old.load_tracker, ref.MultipleModelTracker)
    for i, (lo, hi) in enumerate(pairwise(edges)):
        if i == resume:  # each continues from the other's state, through JSON
            s_old = json_round_trip(old.get_state())
            s_new = json_round_trip(new.get_state())
            assert_same(s_old, s_new)
            old = ref.ReferenceRunner(small_model).set_state(s_new)
            new = ModelRunner(small_model).set_state(s_old)
        block = data.take(np.arange(lo, hi))
        _compare(old.process(block), new.process(block))
        assert old.n_outliers == new.n_outliers
    assert_same(old.get_state(), new.get_state())


def test_the_runner_falls_back_and_gates_in_the_compared_drives(small_model, drive_data):
    # The faults above reach the paths compared: a fallback's load and a refused one.
    data = _faulty(small_model, drive_data, [(k, "lost", 0.0) for k in range(20, 26)]
                   + [(40, "scale", 1.0)])
    out = ModelRunner(small_model).process(data)
    assert any("fallback_load" in f for f in out["flags"][20:26])
    assert "outlier_load" in out["flags"][40]
    _compare(ref.ReferenceRunner(small_model).process(data), out)
