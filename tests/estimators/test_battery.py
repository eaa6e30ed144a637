"""One mechanical battery for every registered estimator (the scikit-learn way).

Each registered method goes through the same checks: the class attributes
of the interface, fit/predict shapes, a loose accuracy on a drive it was not
fitted on, the JSON round trip giving equal predictions, a clear
:class:`~smarttire.errors.MissingInputError` naming each missing input, unknown
constructor options rejected, every option documented, and for recursive
methods, a drive fed in pieces giving what ``predict`` gives on the whole.
"""

from __future__ import annotations

import inspect
import json

import numpy as np
import pytest

from smarttire.errors import MissingInputError, ModelFileError
from smarttire.estimators import base
from tests.estimators._data import campaign, drive

NAMES = base.names()
#: Loose accuracy on a short cornering drive (median error within): load [%], slip
#: [deg]. A sanity check that each method learned something; the contact length
#: model without wear correction, fitted on 2 and 8 mm treads, is ~12 % off on
#: a new tyre here.
TOLERANCE = {"load": 20.0, "slip_angle": 1.0}


@pytest.fixture(scope="module")
def fitted():
    data = campaign()
    return {name: base.create(name).fit(data) for name in NAMES}


def test_registry_has_every_table1_method():
    expected = {
        "deflection_rls", "contact_length_rls", "lateral_mlr",
        "contact_length_us7404317", "contact_length_wear_us7404317",
        "radial_amplitude_us8874386", "ekf_shape_teerhuis2015", "pca_krier2014",
        "shoulder_contact_us7552628", "lateral_acceleration_us8024087",
        "lateral_slope_erdogan2009", "ridge_load", "ridge_slip_angle",
    }
    assert expected <= set(NAMES)
    assert set(base.names("load")) | set(base.names("slip_angle")) == set(NAMES)
    assert base.parse_methods("all") == NAMES
    assert base.parse_methods("lateral_mlr, deflection_rls") == ["lateral_mlr", "deflection_rls"]
    with pytest.raises(KeyError, match=r"unknown method 'nope'.*deflection_rls"):
        base.get("nope")


@pytest.mark.parametrize("name", NAMES)
def test_class_attributes(name):
    cls = base.get(name)
    assert cls.name == name
    assert cls.quantity in base.QUANTITIES
    assert cls.source and cls.summary
    assert cls.inputs and all(isinstance(i, str) for i in cls.inputs)


@pytest.mark.parametrize("name", NAMES)
def test_options_are_keywords_documented_and_checked(name):
    cls = base.get(name)
    est = cls()
    params = est.get_params()
    doc = inspect.getdoc(cls) or ""
    for p in params:
        assert p in doc, f"{name}: option {p!r} is not documented"
    assert repr(cls(**params)) == repr(est)
    with pytest.raises(TypeError):
        cls(no_such_option=1)
    with pytest.raises(TypeError):
        base.create(name, no_such_option=1)
    with pytest.raises(TypeError):
        est.set_params(no_such_option=1)
    if params:
        with pytest.raises(TypeError):
            cls(*params.values())  # keyword-only


@pytest.mark.parametrize("name", NAMES)
def test_fit_returns_self_and_predicts_one_value_per_revolution(name, fitted):
    est = base.create(name)
    with pytest.raises(base.NotFittedError):
        est.predict(drive())
    assert est.fit(campaign()) is est
    d = drive()
    pred = fitted[name].predict(d)
    assert pred.shape == (len(d),)
    est_std = fitted[name].predict(d, return_std=True)
    assert est_std[0].shape == est_std[1].shape == (len(d),)
    assert np.isfinite(pred).mean() > 0.9
    truth = d.column(est.quantity)
    err = np.abs(pred - truth)
    if est.quantity == "load":
        err = 100 * err / truth
    assert np.nanmedian(err) < TOLERANCE[est.quantity]
    assert fitted[name].predict(d.take(np.arange(0))).shape == (0,)


@pytest.mark.parametrize("name", NAMES)
def test_json_round_trip_gives_equal_predictions(name, fitted):
    est = fitted[name]
    text = json.dumps(est.to_dict(), allow_nan=False)
    again = base.from_dict(json.loads(text))
    assert type(again) is type(est)
    assert again.get_params() == json.loads(json.dumps(base._json_ready(est.get_params())))
    np.testing.assert_array_equal(again.predict(drive()), est.predict(drive()))
    with pytest.raises(ModelFileError):
        base.from_dict({"name": name})
    with pytest.raises(ModelFileError):
        base.from_dict({**est.to_dict(), "params": {"no_such_option": 1}})


@pytest.mark.parametrize("name", NAMES)
def test_missing_inputs_are_named(name, fitted):
    est = fitted[name]
    for missing in est.required_inputs():
        data = campaign().without(missing)
        with pytest.raises(MissingInputError, match=repr(missing)):
            base.create(name).fit(data)
        with pytest.raises(MissingInputError, match=repr(missing)):
            est.predict(drive().without(missing))
    with pytest.raises(MissingInputError, match=repr(est.quantity)):
        base.create(name).fit(campaign().without(est.quantity))


@pytest.mark.parametrize("name", NAMES)
def test_recursive_methods_stream_as_they_batch(name, fitted):
    est = fitted[name]
    d = drive()
    if not est.recursive:
        with pytest.raises(TypeError):
            est.partial_fit(d)
        return
    whole, whole_std = est.predict(d, return_std=True)
    est.reset()
    half = len(d) // 2
    est.partial_fit(d.take(np.arange(half)))
    # The tracker's state survives JSON between the pieces.
    est = base.from_dict(json.loads(json.dumps(est.to_dict())))
    est.partial_fit(d.take(np.arange(half, len(d))))
    assert est.current_ == pytest.approx(whole[-1], rel=1e-12)
    assert np.isnan(est.current_std_) == np.isnan(whole_std[-1])
    est.reset()
    assert not hasattr(est, "state_")


def test_predict_restarts_per_recording(fitted):
    est = fitted["deflection_rls"]
    d = drive()
    joined = base.RevolutionData.concat([d, d])
    out = est.predict(joined)
    np.testing.assert_array_equal(out[: len(d)], out[len(d):])
