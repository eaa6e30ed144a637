"""Calibration by grouped cross-validation: no leak, the planted best wins, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from smarttire.errors import DataError
from smarttire.estimators import base
from smarttire.estimators.model import TrackingSettings
from smarttire.estimators.selection import _folds, condition_groups, cross_validate
from smarttire.features import RevolutionData
from smarttire.pipeline import CampaignData, calibrate
from tests.estimators._data import campaign


def _campaign_data(data: RevolutionData) -> CampaignData:
    n = int(np.max(data.column("recording"))) + 1
    return CampaignData(data, [f"r{i}" for i in range(n)], [{}] * n, [10000.0] * n)


def _duplicated(data: RevolutionData, k: int) -> RevolutionData:
    """The campaign with recording ``k`` appended again (one file under two names)."""
    parts = [data.take(idx) for idx in data.groups()]
    return RevolutionData.concat([*parts, parts[k]])


def test_a_duplicated_recording_never_sits_on_both_sides_of_a_fold():
    data = campaign()
    n = len(list(data.groups()))
    twice = _duplicated(data, 3)
    groups = condition_groups(twice)
    rec = twice.column("recording")
    assert set(groups[rec == 3]) == set(groups[rec == n])
    for held in _folds(groups, 5):
        assert held[rec == 3].all() == held[rec == n].all()
        assert held[rec == 3].any() == held[rec == n].any()
    # Distinct conditions get distinct groups.
    assert len(set(condition_groups(data))) == n


class _Planted(base.Estimator):
    """Reads the load label with 0.05 % noise: the best a method can be."""

    name = "planted_oracle_load"
    quantity = "load"
    summary = "test only"
    source = "test"
    inputs = ("radial_deflection",)

    def __init__(self) -> None:
        pass

    def _fit(self, data, y):
        self.scale_ = 1.0

    def _predict(self, data):
        load = data.column("load")
        rng = np.random.default_rng(len(load))
        return load * (1 + 5e-4 * rng.standard_normal(load.size))

    def _fitted_state(self):
        return {"scale": self.scale_}

    def _set_fitted_state(self, state):
        self.scale_ = float(state["scale"])


@pytest.fixture
def planted():
    base._load_builtin()
    base.register(_Planted)
    yield _Planted.name
    del base._REGISTRY[_Planted.name]


def test_selection_picks_a_planted_best_method(planted):
    data = campaign()
    names = ["deflection_rls", "contact_length_rls", planted]
    selection = cross_validate(data, names, TrackingSettings())
    assert selection.chosen["load"] == planted
    scores = selection.scores
    assert scores[planted]["cv_error_mean"] < scores["deflection_rls"]["cv_error_mean"]
    assert scores["deflection_rls"]["cv_error_mean"] < scores["contact_length_rls"][
        "cv_error_mean"]
    for name in names:
        assert scores[name]["n_held_out"] == len(list(data.groups()))


def test_calibrate_stores_the_choice_and_the_scores():
    model = calibrate([], data=_campaign_data(campaign()),
                      methods="deflection_rls,contact_length_rls,lateral_mlr,ridge_slip_angle")
    assert model.chosen["load"] == "deflection_rls"  # the contact length is far worse
    assert model.chosen["load_contact_length"] == "contact_length_rls"
    assert model.chosen["slip_angle"] in ("lateral_mlr", "ridge_slip_angle")
    for name, score in model.selection.items():
        assert score["chosen"] == (name in model.chosen.values())
        assert np.isfinite(score["cv_error_mean"]) and score["cv_error_p95"] >= 0
    assert model.tracking.load.measurement_noise > 0  # the noise prior from CV residuals
    assert 0 <= model.tracking.load_bias < 0.05


def test_use_overrides_and_names_what_was_fitted():
    data = _campaign_data(campaign())
    model = calibrate([], data=data, methods="deflection_rls,contact_length_rls",
                      use={"load": "contact_length_rls"})
    assert model.chosen["load"] == "contact_length_rls"
    with pytest.raises(DataError, match=r"ridge_load was not fitted.*deflection_rls"):
        calibrate([], data=data, methods="deflection_rls", use={"load": "ridge_load"})
    with pytest.raises(DataError, match="estimates slip_angle, not load"):
        calibrate([], data=data, methods="deflection_rls,lateral_mlr",
                  use={"load": "lateral_mlr"})
    with pytest.raises(KeyError, match="unknown output"):
        calibrate([], data=data, methods="deflection_rls", use={"speed": "deflection_rls"})


def test_a_campaign_at_one_pressure_without_load_labels_lists_what_each_lacks():
    data = campaign()
    cols = {k: v for k, v in data.columns.items() if k != "load"}
    no_load = RevolutionData(cols, data.windows, data.settings)
    with pytest.raises(Exception) as info:
        calibrate([], data=_campaign_data(no_load))
    text = str(info.value)
    assert "no load method can be fitted" in text
    for name in ("deflection_rls", "ridge_load", "pca_krier2014"):
        assert f"{name}: " in text


def test_a_method_that_fails_while_fitting_is_skipped_and_the_others_run():
    data = campaign()
    one_load = data.take(np.isclose(data.column("load"), 5150.0))
    model = calibrate([], data=_campaign_data(one_load),
                      methods="deflection_rls,radial_amplitude_us8874386,lateral_mlr",
                      require_load=False)
    assert "radial_amplitude_us8874386" in model.skipped
    assert "two or more loads" in model.skipped["radial_amplitude_us8874386"]
    # equation (1) cannot identify its load term at one load: refused, not fitted blind
    assert "one load" in model.skipped["deflection_rls"]
    assert "lateral_mlr" in model.methods


def test_an_overridden_choice_brings_its_own_noise_prior():
    data = _campaign_data(campaign())
    methods = "deflection_rls,contact_length_rls"
    chosen = calibrate([], data=data, methods=methods)
    forced = calibrate([], data=data, methods=methods, use={"load": "contact_length_rls"})
    # The contact length's load is far noisier: its tracker must not be told
    # the deflection's residual.
    assert forced.tracking.load.measurement_noise > 4 * chosen.tracking.load.measurement_noise
