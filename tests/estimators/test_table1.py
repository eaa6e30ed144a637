"""Properties of the Table 1 methods and of the data they read.

Closed forms for the window features, the limits in which a method is plain
least squares, the shoulder sensors of the simulator, and what each method's
physics says it must do (a camber reads as a slip angle to the shoulder
method; the EKF grows more certain as revolutions come in).
"""

from __future__ import annotations

import numpy as np
import pytest

from smarttire.estimators import base
from smarttire.estimators.table1._linear import LinearFit
from smarttire.estimators.table1._windows import edge_peak_span, radial_shape, signed_peak
from smarttire.estimators.table1.load_methods import _inverse_interp
from smarttire.features import RevolutionData, WindowSettings
from smarttire.features import front_end as revolution_data
from smarttire.simulate import SHOULDER_CHANNELS, ShoulderSensors, simulate_condition
from tests.estimators._data import campaign, drive, drive_recording


def test_window_grid_is_centred_on_the_patch():
    s = WindowSettings(n_points=1000, half_width=0.1)
    angle = s.angle()
    assert s.n_window == 200
    assert angle[s.n_window // 2] == 0.0
    assert np.allclose(np.diff(angle), 2 * np.pi / 1000)
    rec = simulate_condition(5000.0, 220.0, n_revolutions=4)
    data = revolution_data(rec, window=s)
    radial = data.windows["acc_radial"]
    assert radial.shape == (len(data), 200)
    # The patch (radial reading about 0) is at the window's centre.
    assert np.all(np.abs(radial[:, 100]) < 0.05 * radial[:, 0])


def test_edge_peak_span_closed_form():
    s = WindowSettings(n_points=1000, half_width=0.1)
    angle = s.angle()
    lead, trail = -0.2003, 0.2507  # rad
    row = np.exp(-(((angle - lead) / 0.02) ** 2)) + np.exp(-(((angle - trail) / 0.02) ** 2))
    span = edge_peak_span(row[None, :], s, fraction=0.06)
    assert span[0] == pytest.approx(trail - lead, abs=2e-4)
    assert np.isnan(edge_peak_span(np.full((1, s.n_window), np.nan), s, 0.06)[0])


def test_radial_shape_removes_offset_and_gain():
    s = WindowSettings()
    rng = np.random.default_rng(0)
    row = rng.random((1, s.n_window)) + 5.0
    a, _ = radial_shape(row, s)
    b, _ = radial_shape(3.0 * row + 40.0, s)
    np.testing.assert_allclose(a, b, rtol=1e-12)


def test_signed_peak_keeps_the_sign():
    x = np.array([[0.0, 1.0, -3.0, 2.0], [0.0, 0.5, 0.1, -0.2]])
    mask = np.array([False, True, True, True])
    np.testing.assert_array_equal(signed_peak(x, mask), [-3.0, 0.5])


def test_inverse_interp_is_linear_and_extrapolates():
    loads = np.array([3000.0, 5000.0, 7000.0])
    ref = np.array([[1.0, 2.0, 4.0]] * 3)
    value = np.array([1.5, 3.0, 5.0])
    np.testing.assert_allclose(_inverse_interp(value, ref, loads), [4000.0, 6000.0, 8000.0])


def test_linear_fit_equals_least_squares():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(50, 3)) * [1.0, 100.0, 1e-3]
    y = 2.0 + x @ [1.0, -0.02, 500.0] + rng.normal(scale=0.01, size=50)
    fit = LinearFit().fit(x, y)
    beta = np.linalg.lstsq(np.column_stack([np.ones(50), x]), y, rcond=None)[0]
    np.testing.assert_allclose([fit.intercept, *fit.coef], beta, rtol=1e-8)
    again = LinearFit.from_dict(fit.to_dict())
    np.testing.assert_array_equal(again.predict(x), fit.predict(x))


def test_shoulder_sensors_leave_the_centreline_unchanged_and_shift_load():
    plain = simulate_condition(5000.0, 220.0, slip_angle=3.0, n_revolutions=3, seed=4)
    with_sh = simulate_condition(5000.0, 220.0, slip_angle=3.0, n_revolutions=3, seed=4,
                                 shoulders=ShoulderSensors())
    for name in plain.channel_names:
        assert np.array_equal(plain[name], with_sh[name]), name
    assert set(SHOULDER_CHANNELS) <= set(with_sh.channel_names)
    assert with_sh.unit(SHOULDER_CHANNELS[0]) == "m/s^2"
    data = revolution_data(with_sh)
    spans = {n: np.nanmean(edge_peak_span(data.windows[n], data.settings, 0.06))
             for n in ("acc_radial", *SHOULDER_CHANNELS)}
    # Positive slip angle moves load to the right shoulder: longer footprint there.
    assert spans["acc_radial_shoulder_right"] > spans["acc_radial_shoulder_left"]
    assert spans["acc_radial_shoulder_left"] < spans["acc_radial"]
    left, right = ShoulderSensors().load_factors(0.0, 0.0)
    assert left == right == pytest.approx(0.85)


def test_camber_reads_as_slip_angle_to_the_shoulder_method():
    est = base.create("shoulder_contact_us7552628").fit(campaign())
    level = est.predict(drive("straight"))
    cambered = est.predict(revolution_data(drive_recording("straight", camber=1.0)))
    shift = np.nanmean(cambered - level)
    # κ = 0.10/deg of camber against 0.04/deg of slip: about 2.5°.
    assert 1.5 < shift < 3.5
    # The methods that read the lateral signal do not feel camber in this model.
    lat = base.create("lateral_slope_erdogan2009").fit(campaign())
    assert np.nanmean(np.abs(
        lat.predict(revolution_data(drive_recording("straight", camber=1.0)))
        - lat.predict(drive("straight")))) < 1e-9


def test_uncalibrated_lateral_slope_is_atan():
    est = base.create("lateral_slope_erdogan2009", calibrated=False).fit(campaign())
    d = drive()
    np.testing.assert_allclose(est.predict(d), np.degrees(np.arctan(d.column("lateral_slope"))))
    fitted = est.to_dict()["fitted"]
    assert fitted["n_fit"] == est.n_fit_ and set(fitted) == {"n_fit", "residual_std"}


def test_ekf_measurement_has_its_own_std_and_tracks():
    est = base.create("ekf_shape_teerhuis2015").fit(campaign())
    load, std = est.predict(drive("load-steps")), est.predict_std(drive("load-steps"))
    assert np.all(std[np.isfinite(std)] > 0)
    # A heavier load flattens more of the shape: the information differs per revolution.
    assert np.nanstd(std) > 0
    truth = drive("load-steps").column("load")
    assert np.nanmedian(np.abs(load - truth) / truth) < 0.05


def test_flagged_revolutions_give_nan_or_hold():
    d = drive()
    table = d.table.copy()
    table.loc[3, "flags"] = "gap"
    windows = {k: v.copy() for k, v in d.windows.items()}
    for v in windows.values():
        v[3] = np.nan
    table.loc[3, ["radial_deflection", "lateral_slope"]] = np.nan
    bad = RevolutionData(table, windows, d.settings)
    static = base.create("ridge_slip_angle").fit(campaign()).predict(bad)
    assert np.isnan(static[3]) and np.isfinite(static[4])
    per_revolution = base.create("deflection_rls").fit(campaign()).predict(bad)
    assert np.isnan(per_revolution[3]) and np.isfinite(per_revolution[4])


def test_radial_amplitude_needs_two_loads():
    data = campaign()
    one_load = data.take(np.isclose(data.column("load"), 5150.0))
    with pytest.raises(Exception, match="two or more loads"):
        base.create("radial_amplitude_us8874386").fit(one_load)



@pytest.mark.parametrize(("name", "moved"), [("fused_load", 1e-4), ("contact_length_tread", 0.1)])
def test_the_contact_patch_reads_no_scale_of_the_speed_channel(name, moved):
    """The fused load and the tread depth take the patch as its fraction of the
    revolution: a wheel-speed channel scaled 2 % off (its own nominal
    circumference) moves the contact length, not them; the former length
    design, which a model file from before the option gets, reads it (the
    load by more than ``moved`` relative, the tread depth by more than
    ``moved`` mm)."""
    d = drive()
    scaled = RevolutionData({**d.columns, "contact_length": 1.02 * d.column("contact_length")},
                            d.windows, d.settings)
    est = base.create(name).fit(campaign())
    assert "contact_length" not in est.required_inputs()
    np.testing.assert_array_equal(est.predict(scaled), est.predict(d))
    old = base.create(name, contact="length").fit(campaign())
    assert "contact_length" in old.required_inputs()
    change = old.predict(scaled) - old.predict(d)
    if name == "fused_load":
        change = change / old.predict(d)
    assert np.nanmax(np.abs(change)) > moved
    state = old.to_dict()
    del state["params"]["contact"]
    again = base.from_dict(state)
    assert again.get_params()["contact"] == "length"
    np.testing.assert_array_equal(again.predict(d), old.predict(d))
    with pytest.raises(ValueError, match="contact"):
        base.create(name, contact="width")


def test_the_tread_depth_keeps_the_campaigns_distance_rolled():
    est = base.create("contact_length_tread").fit(campaign())
    rolled = campaign().column("speed") * campaign().column("period")
    assert est.circumference_ == pytest.approx(float(np.nanmedian(rolled)))
    assert base.from_dict(est.to_dict()).circumference_ == est.circumference_
