"""Every Table 1 method held to its own error on drives it was not calibrated on.

The simulator's small campaign (with shoulder sensors, so every method fits)
calibrates every method through :func:`smarttire.compare.compare`, which runs
each as ``estimate --method NAME`` would on two held-out drives with speed
changes. Each method's error and cross-validated error must stay within
:data:`BOUNDS`: what the method gave when the bounds were recorded, times
:data:`MARGIN`, plus a floor per quantity. A method that silently breaks
(several times worse) fails here, whatever the other methods do.

Two defects these guard, each with a test of its own below: the wear-corrected
contact-length load and the contact-length tread depth fed each other's
tracked value (one feature, two unknowns: both drifted to the tread depth's
bound), and the radial amplitude's fixed region, which on a tyre whose patch
is long against it cuts the patch's edges off (amplitudes that fall with the
load; cross-validated errors of hundreds of per cent).
"""

from __future__ import annotations

import numpy as np
import pytest

from smarttire.compare import compare
from smarttire.estimators import base
from smarttire.estimators.model import CalibratedModel
from smarttire.estimators.runner import ModelRunner
from smarttire.features import RevolutionData
from smarttire.pipeline import CampaignData, calibrate
from smarttire.simulate import ShoulderSensors, simulate_drive
from tests.estimators._data import campaign, campaign_recordings

#: The held-out drives: scenario and seed (not the campaign's), 8 s each.
DRIVES = ("speed-ramp", "mixed")
DRIVE_SEED = 11
DRIVE_SECONDS = 8.0

#: Per method, (worst drive's mean error, cross-validated error) as measured
#: on this data when the bounds were recorded (load [%], slip angle [deg]).
MEASURED = {
    "contact_length_us7404317": (8.38, 26.7),
    "contact_length_wear_us7404317": (2.45, 6.07),
    "radial_amplitude_us8874386": (2.65, 1.99),
    "ekf_shape_teerhuis2015": (2.41, 1.70),
    "pca_krier2014": (6.04, 2.12),
    "ridge_load": (2.29, 6.53),
    "ridge_load_tangential": (14.7, 30.3),
    "fused_load": (2.22, 2.67),
    "shoulder_contact_us7552628": (0.024, 0.0051),
    "lateral_acceleration_us8024087": (0.064, 0.018),
    "lateral_slope_erdogan2009": (0.0090, 0.0070),
    "ridge_slip_angle": (0.229, 0.0034),
    "fused_slip_angle": (0.241, 0.0033),
}
#: Allowed error over the measured one, as a factor, plus a floor per quantity
#: (load [%], slip angle [deg]).
MARGIN = 1.5
FLOOR = {"load": 1.0, "slip_angle": 0.02}


def _bound(name: str, which: int) -> float:
    return MEASURED[name][which] * MARGIN + FLOOR[base.get(name).quantity]


def table1_methods() -> list[str]:
    """The registered methods of :mod:`smarttire.estimators.table1`."""
    return [n for n in base.names()
            if base.get(n).__module__.startswith("smarttire.estimators.table1.")]


@pytest.fixture(scope="module")
def comparison():
    drives = {s: simulate_drive(s, seed=DRIVE_SEED, duration=DRIVE_SECONDS,
                                shoulders=ShoulderSensors()) for s in DRIVES}
    return compare(list(campaign_recordings()), drives, repeat=1)


def test_every_table1_method_has_a_bound():
    assert sorted(table1_methods()) == sorted(MEASURED)


@pytest.mark.parametrize("name", sorted(MEASURED))
def test_held_out_error_within_the_recorded_bound(comparison, name):
    assert name not in comparison.skipped, comparison.skipped.get(name)
    rows = comparison.table[comparison.table["method"] == name]
    assert sorted(rows["drive"]) == sorted(DRIVES)
    worst = float(rows["error_mean"].max())
    assert np.isfinite(worst)
    assert worst <= _bound(name, 0), (name, worst)
    cv = float(rows["cv_error"].iloc[0])
    assert np.isfinite(cv)
    assert cv <= _bound(name, 1), (name, cv)


def test_wear_load_tread_depth_is_fed_by_another_feature(comparison):
    """The wear-corrected load reads the contact length; so does the tread
    depth method: the tread depth is fed by the deflection's load, and stays
    near the truth instead of running to its bound."""
    model = comparison.model
    runner = ModelRunner(model, {"load": "contact_length_wear_us7404317"})
    assert runner.feeder == "deflection_rls"
    # The deflection's own tread term reads another feature: the two close
    # their loop with each other's tracked value.
    assert ModelRunner(model, {"load": "deflection_tread"}).feeder is None
    from smarttire.features import front_end

    rec = simulate_drive("speed-ramp", seed=DRIVE_SEED, duration=DRIVE_SECONDS)
    data = front_end(rec, model.features, model.window, model.rolling_circumference)
    out = runner.process(data)
    truth = data.column("tread_depth")
    tread = np.asarray(out["tread_depth"])[10:]
    assert np.nanmax(np.abs(tread - truth[10:])) < 1.5


def test_wear_load_without_a_feeder_does_not_measure_the_tread_depth(comparison):
    """With no load method on another feature the tread depth is not measured
    (NaN), and the load takes the initial tread depth."""
    model = comparison.model
    methods = {n: m for n, m in model.methods.items()
               if n in ("contact_length_wear_us7404317", "contact_length_tread")}
    alone = CalibratedModel(methods=methods, chosen={
        "load": "contact_length_wear_us7404317", "tread_depth": "contact_length_tread"},
        tracking=model.tracking, features=model.features, window=model.window)
    runner = ModelRunner(alone)
    assert runner.feeder is None and runner.tread_unobservable
    from smarttire.features import front_end

    rec = simulate_drive("straight", seed=DRIVE_SEED, duration=4.0)
    out = runner.process(front_end(rec, model.features, model.window))
    assert np.isnan(np.asarray(out["tread_depth"])).all()
    assert np.isfinite(np.asarray(out["load"])[5:]).all()


def _long_patch(data: RevolutionData, factor: float = 2.0) -> RevolutionData:
    """``data`` with every window stretched ``factor`` times about the patch
    centre: the signal of a tyre whose patch is ``factor`` times as long a
    share of the revolution."""
    angle = data.settings.angle()
    windows = {}
    for name, w in data.windows.items():
        rows = [np.interp(angle / factor, angle, row) for row in w]
        windows[name] = np.array(rows).reshape(w.shape)
    return RevolutionData(data.columns, windows, data.settings)


@pytest.mark.parametrize("factor", [1.6, 2.0])
def test_radial_amplitude_region_follows_a_long_patch(factor):
    """A region inside a long patch gives cross-validated errors of hundreds
    of per cent; the region chosen by cross-validation holds the patch's edges
    and keeps the error of the unstretched campaign."""
    name = "radial_amplitude_us8874386"
    data = _long_patch(campaign(), factor)

    def cv(**params):
        model = calibrate([], methods=["deflection_rls", name], params={name: params},
                          data=CampaignData(data), require_load=False)
        return model.selection[name]["cv_error_mean"], model.methods[name]

    fixed, _ = cv(region=0.06)
    chosen, est = cv()
    assert fixed > 50.0
    assert est.region_ > 0.06
    assert chosen <= _bound(name, 1)


def test_radial_amplitude_model_file_without_a_region_keeps_its_params():
    """A model file from before the choice has no fitted region: its params'
    region (0.06 then) is the one its curves were made with."""
    est = base.create("radial_amplitude_us8874386").fit(campaign())
    saved = est.to_dict()
    assert saved["params"]["region"] is None and saved["fitted"]["region"] == est.region_
    before = base.create("radial_amplitude_us8874386", region=0.06).fit(campaign()).to_dict()
    old = {**before, "fitted": {k: v for k, v in before["fitted"].items() if k != "region"}}
    again = base.from_dict(old)
    assert again.region_ == 0.06
    np.testing.assert_array_equal(again.predict(campaign()),
                                  base.from_dict(before).predict(campaign()))
    with pytest.raises(Exception, match="region"):
        base.from_dict({**saved, "fitted": {k: v for k, v in saved["fitted"].items()
                                            if k != "region"}})


@pytest.mark.parametrize("name", ["contact_length_us7404317", "contact_length_wear_us7404317"])
def test_contact_length_load_does_not_read_the_speed_channel_scale(name):
    """A vehicle's wheel-speed channel reads a few per cent off; the patch's
    fraction of the revolution times the rig's distance rolled does not see
    it. The length design (duration × speed channel, old model files) does."""
    from smarttire.features import front_end

    rec = simulate_drive("speed-ramp", seed=DRIVE_SEED, duration=4.0)
    scaled = rec.with_channels("speed x1.03", speed=1.03 * rec["speed"])
    as_recorded, off = front_end(rec), front_end(scaled)
    tread = as_recorded.column("tread_depth")

    def shift(contact):
        est = base.create(name, contact=contact).fit(campaign())
        a, b = est.measure(as_recorded).at(tread), est.measure(off).at(tread)
        return float(np.nanmean(np.abs(b / a - 1.0)))

    assert shift("fraction") < 1e-3
    assert shift("length") > 0.01


def test_contact_length_load_model_file_without_contact_keeps_the_length():
    """A model file from before the option (no ``contact`` in its params) is
    the length design, and gives what it gave."""
    name = "contact_length_wear_us7404317"
    before = base.create(name, contact="length").fit(campaign()).to_dict()
    old = {**before, "params": {k: v for k, v in before["params"].items() if k != "contact"}}
    again = base.from_dict(old)
    assert again.contact == "length"
    data = campaign()
    np.testing.assert_array_equal(again.predict(data), base.from_dict(before).predict(data))
    assert "circumference" in base.create(name).fit(data).to_dict()["fitted"]


def test_a_model_file_region_may_be_null_only_where_it_is_chosen(tmp_path):
    """The radial amplitude's region may be null (chosen by cross-validation);
    the shape methods' may not (they have no choice to make)."""
    import json

    from smarttire.errors import ModelFileError

    model = calibrate(list(campaign_recordings()),
                      methods="deflection_rls,radial_amplitude_us8874386,ekf_shape_teerhuis2015",
                      require_load=False)
    path = tmp_path / "model.json"
    model.save(path)
    again = CalibratedModel.load(path)
    assert again.methods["radial_amplitude_us8874386"].region is None
    assert again.methods["radial_amplitude_us8874386"].region_ == \
        model.methods["radial_amplitude_us8874386"].region_
    data = json.loads(path.read_text())
    data["methods"]["ekf_shape_teerhuis2015"]["params"]["region"] = None
    path.write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match=r"ekf_shape_teerhuis2015\.params\.region"):
        CalibratedModel.load(path)
