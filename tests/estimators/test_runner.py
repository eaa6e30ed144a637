"""The runner: sensor faults never reach a tracker, tread depth stays in its bounds,
outliers are flagged, and the per-revolution load is what the tracked load follows."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.estimators.runner import ModelRunner
from smarttire.features import front_end
from smarttire.pipeline import estimate
from smarttire.recording import Recording
from smarttire.simulate import simulate_drive


def _with_burst(rec: Recording, t0: float, duration: float = 0.02) -> Recording:
    """A 20 ms burst on the radial and lateral axes, amplified and clipped at the range."""
    limit = float(rec.metadata["sensor"]["range"]) * 9.80665
    sel = (rec.time >= t0) & (rec.time < t0 + duration)
    channels = dict(rec.channels)
    for name in ("acc_radial", "acc_lateral"):
        x = channels[name].copy()
        x[sel] = np.clip(x[sel] * 40.0 + 3000.0 * np.sin(np.arange(sel.sum())), -limit, limit)
        channels[name] = x
    return Recording(channels, rec.sample_rate, rec.metadata)


@pytest.fixture(scope="module")
def drive():
    return simulate_drive("straight", seed=31, duration=12.0)


def test_a_clipped_burst_never_moves_the_trackers(drive, small_model):
    clean = estimate(drive, small_model).table
    burst = estimate(_with_burst(drive, 6.0), small_model).table
    assert len(burst) == len(clean)
    hit = burst["flags"].str.contains("saturation|spike|nan")
    assert hit.any()
    true = clean["load"].to_numpy()
    rel = np.abs(burst["load"].to_numpy() / true - 1.0)
    # No revolution after the fault more than 10 % off (the 65 kN revolution).
    assert np.nanmax(rel[np.flatnonzero(hit.to_numpy())[0]:]) < 0.10
    tread = burst["tread_depth"].to_numpy()
    assert np.nanmin(tread) >= 0.0
    assert np.nanmax(np.abs(tread - clean["tread_depth"].to_numpy())) < 0.5


def test_a_planted_outlier_is_flagged_and_does_not_move_the_load(small_model, drive):
    data = front_end(drive, small_model.features, small_model.window,
                     small_model.rolling_circumference)
    k = len(data) // 2
    defl = data.column("radial_deflection").copy()
    defl[k] *= 1.6  # a revolution 60 % heavier than its neighbours, no fault flagged
    out = ModelRunner(small_model, {"load": "deflection_rls"}).process(
        data.with_columns(radial_deflection=defl))
    assert "outlier_load" in out["flags"][k]
    assert out["load"][k] == pytest.approx(out["load"][k - 1], rel=0.01)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 60), st.sampled_from(
    ["spike_radial", "saturation_radial", "gap", "nan_radial", ""]),
    st.floats(-5.0, 5.0)), max_size=12))
def test_tread_depth_never_leaves_its_bounds(small_model_faults, faults):
    model, data = small_model_faults
    cl = data.column("contact_length").copy()
    flags = data.flags()
    for k, flag, factor in faults:
        if k < len(cl):
            cl[k] *= float(np.exp(factor))
            flags[k] = flag
    out = ModelRunner(model).process(data.with_columns(contact_length=cl, flags=flags))
    tread = np.asarray(out["tread_depth"], dtype=float)
    upper = model.campaign["range"]["tread_depth"][1]
    assert np.all(tread[np.isfinite(tread)] >= 0.0)
    assert np.all(tread[np.isfinite(tread)] <= upper + 1e-9)


@pytest.fixture(scope="module")
def small_model_faults(small_model):
    rec = simulate_drive("straight", seed=32, duration=8.0)
    return small_model, front_end(rec, small_model.features, small_model.window,
                                  small_model.rolling_circumference)


def test_fallbacks_read_none_of_the_axis_they_stand_in_for(small_model):
    from smarttire.estimators.runner import method_axes

    runner = ModelRunner(small_model)
    chosen = small_model.methods[runner.chosen["load"]]
    assert runner.fallbacks, "a campaign with three axes has a load method on each"
    cv = {n: s["cv_error_mean"] for n, s in small_model.selection.items()}
    for axis in method_axes(chosen):
        others = [n for n, m in small_model.methods.items()
                  if m.quantity == "load" and n != runner.chosen["load"]
                  and axis not in method_axes(m) and m.depends_on in (None, "tread_depth")]
        best = min(others, key=cv.__getitem__)
        assert best in runner.fallbacks
        assert axis not in method_axes(small_model.methods[best])


def test_a_clipping_radial_axis_falls_back_instead_of_holding(small_model):
    # A sensor part whose range is below the patch-edge peaks at speed: the
    # radial axis clips in the fast middle of a speed ramp, where braking moves
    # the load. The chosen load method reads the radial axis, so a fallback
    # measures there and the load follows instead of holding.
    rec = simulate_drive("speed-ramp", seed=12, duration=10.0)
    limit = 450.0 * 9.80665
    channels = dict(rec.channels)
    channels["acc_radial"] = np.clip(channels["acc_radial"], -limit, limit)
    meta = {**rec.metadata, "sensor": {**rec.metadata["sensor"], "range": 450.0}}
    table = estimate(Recording(channels, rec.sample_rate, meta), small_model).table
    flags = table["flags"].astype(str)
    clipped = flags.str.contains("saturation_radial").to_numpy()
    assert 10 < clipped.sum() < len(table) - 10
    fell_back = flags.str.contains("fallback_load").to_numpy()
    assert fell_back[clipped].mean() > 0.9 and not fell_back[~clipped].any()
    truth = np.interp(table["time"], rec.time, rec["load"])
    load = table["load"].to_numpy()
    first = int(np.flatnonzero(clipped)[0])
    held = np.abs(load[first - 1] / truth[clipped] - 1.0).mean()
    assert np.abs(load[clipped] / truth[clipped] - 1.0).mean() < held
    # The tread depth, a slow state, learns nothing from the fallback's load.
    tread = table["tread_depth"].to_numpy()
    stretch = slice(first, first + int(clipped[first:].argmin() or clipped[first:].size))
    assert np.allclose(tread[stretch], tread[first], equal_nan=True)


def _clipped_from(data, first):
    """``data`` with the radial axis lost (saturated) from revolution ``first`` on."""
    flags = list(data.flags())
    radial = data.column("radial_deflection").copy()
    for k in range(first, len(flags)):
        flags[k] = "saturation_radial"
        radial[k] = np.nan
    return data.with_columns(flags=flags, radial_deflection=radial)


def test_a_fallback_with_no_learned_offset_carries_its_bias_into_load_std(small_model_faults):
    # Lost from the first revolution, the radial axis leaves the fallback with
    # no revolution to learn its offset on: its cross-validated error, mostly a
    # bias that averaging does not remove, is the load's σ, not the few tenths
    # of a percent the filter's averaging would claim. Once the offset was
    # learned on clean revolutions, the chosen method's bias applies.
    from smarttire.estimators.runner import _MEAN_ABS_TO_STD

    model, data = small_model_faults
    runner = ModelRunner(model)
    fallback = runner.fallbacks[0]
    own = _MEAN_ABS_TO_STD * model.selection[fallback]["cv_error_mean"] / 100.0
    lost = ModelRunner(model).process(_clipped_from(data, 0))
    late = ModelRunner(model).process(_clipped_from(data, 30))
    rel_lost = np.asarray(lost["load_std"][10:]) / np.asarray(lost["load"][10:])
    rel_late = np.asarray(late["load_std"][40:]) / np.asarray(late["load"][40:])
    assert np.all(rel_lost > 0.9 * own) and np.all(rel_lost < 1.5 * own + 0.01)
    assert np.median(rel_late) < 0.5 * own
    # and back on the chosen method, the share of the fallback in the state decays
    back = ModelRunner(model)
    first = back.process(_clipped_from(data.take(np.arange(30)), 0))
    second = back.process(data.take(np.arange(30, len(data))))
    rel_first = np.asarray(first["load_std"])[-1] / np.asarray(first["load"])[-1]
    rel_back = np.asarray(second["load_std"])[-1] / np.asarray(second["load"])[-1]
    assert rel_back < 0.5 * rel_first
    # the share is part of the runner's state: a resumed runner goes on alike
    again = ModelRunner(model)
    again.process(_clipped_from(data.take(np.arange(30)), 0))
    resumed = ModelRunner(model).set_state(again.get_state())
    np.testing.assert_array_equal(resumed.process(data.take(np.arange(30, len(data))))["load_std"],
                                  second["load_std"])
