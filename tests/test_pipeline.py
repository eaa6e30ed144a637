"""calibrate → estimate → evaluate on simulated data, and the pipeline's bad input."""

import json

import numpy as np
import pytest

from smarttire.errors import MissingInputError, ModelFileError
from smarttire.estimators.model import CalibratedModel
from smarttire.pipeline import (
    ESTIMATE_COLUMNS,
    calibrate,
    campaign_files,
    estimate,
    evaluate,
    load_error_summary,
)
from smarttire.recording import Recording
from smarttire.simulate import simulate_condition


def test_campaign_folder_lists_recordings_not_the_index(small_campaign):
    files = campaign_files([small_campaign])
    assert len(files) == 15
    assert all(f.stem != "campaign" for f in files)


def test_calibration_fits_equation_one_well(small_model):
    assert small_model.deflection.stats_["r2"] > 0.98
    assert small_model.contact_length is not None
    assert small_model.rolling_circumference == pytest.approx(2.06, rel=0.05)
    rng = small_model.campaign["range"]
    assert rng["load"] == [pytest.approx(3600.0), pytest.approx(6700.0)]
    # Table 3's directions: more load, more deflection; more pressure, less.
    d = small_model.deflection
    at = {"speed": 16.7, "tread_depth": 5.0}
    assert d.predict(6000.0, 220.0, **at) > d.predict(4000.0, 220.0, **at)
    assert d.predict(5000.0, 240.0, **at) < d.predict(5000.0, 200.0, **at)
    # The small campaign spans speeds and tread depths: both terms are fitted
    # (the tread term in deflection_tread), and the contact length, not the
    # deflection, carries the tread depth.
    assert d.speed_term and not d.tread_term
    d = small_model.methods["deflection_tread"].model_
    assert d.speed_term and d.tread_term
    tread = small_model.tread_depth
    assert tread is not None
    cl_per_mm = tread.coef_["pt"] / tread.predict(5000.0, 220.0, 16.7, 5.0)
    defl_per_mm = d.coef_["pt"] / d.predict(5000.0, 220.0, 16.7, 5.0)
    assert cl_per_mm > 0.02 and abs(defl_per_mm) < 0.5 * cl_per_mm


def test_model_file_round_trip(small_model, tmp_path):
    path = small_model.save(tmp_path / "m.json")
    again = CalibratedModel.load(path)
    assert again.to_dict() == json.loads(path.read_text())
    assert again.deflection.coef_ == small_model.deflection.coef_


def test_estimate_on_a_condition_not_in_the_campaign(small_model):
    rec = simulate_condition(4700.0, 228.0, 6.0, 0.0, 20.0, n_revolutions=30, seed=123)
    table = estimate(rec, small_model).table
    assert list(table.columns[: len(ESTIMATE_COLUMNS)]) == list(ESTIMATE_COLUMNS)
    assert len(table) >= 25
    err = np.abs(table["load"] - 4700.0) / 4700.0
    assert np.median(err) < 0.03
    assert table["load_std"].iloc[5:].between(1.0, 500.0).all()
    assert np.allclose(table["speed_from_period"], 20.0, rtol=0.03)


def test_evaluate_reports_the_papers_terms(small_model):
    rec = simulate_condition(5600.0, 210.0, 8.0, 0.0, 16.0, n_revolutions=30, seed=7)
    ev = evaluate(rec, small_model)
    load = ev.summary["load"]
    assert load["convergence"] <= 10
    assert load["error_mean"] < 3.0
    assert set(ev.summary) >= {"load", "load_contact_length", "tread_depth"}


def test_no_pressure_is_a_clear_error(small_model):
    rec = simulate_condition(5000.0, 220.0, n_revolutions=5, seed=1)
    channels = {k: v for k, v in rec.channels.items() if k != "pressure"}
    meta = {k: v for k, v in rec.metadata.items() if k != "pressure"}
    with pytest.raises(MissingInputError, match="pressure"):
        estimate(Recording(channels, rec.sample_rate, meta), small_model)


def test_short_recording_writes_the_columns_and_says_why(small_model):
    rec = simulate_condition(5000.0, 220.0, n_revolutions=20, seed=1).slice(0.0, 0.15)
    result = estimate(rec, small_model)
    assert len(result.table) == 0
    assert list(result.table.columns[: len(ESTIMATE_COLUMNS)]) == list(ESTIMATE_COLUMNS)
    assert any("no complete revolution" in w for w in result.warnings)


def test_no_lateral_channel_gives_no_slip_angle_but_everything_else(small_model):
    rec = simulate_condition(5000.0, 220.0, n_revolutions=10, seed=2)
    channels = {k: v for k, v in rec.channels.items() if k != "acc_lateral"}
    result = estimate(Recording(channels, rec.sample_rate, rec.metadata), small_model)
    assert result.table["slip_angle"].isna().all()
    assert result.table["load"].notna().all()
    assert any("acc_lateral" in w for w in result.warnings)


def test_a_drive_outside_the_campaign_is_estimated_and_flagged(small_model):
    rec = simulate_condition(8000.0, 260.0, n_revolutions=10, seed=3)
    table = estimate(rec, small_model).table
    assert table["load"].notna().all()
    assert table["flags"].str.contains("out_of_range").all()


@pytest.mark.parametrize(
    "text, message",
    [
        ("not json", "not a JSON model file"),
        ('{"format": "other"}', "expected 'smarttire-model'"),
        ('{"format": "smarttire-model", "version": 9}', "version"),
        ('{"format": "smarttire-model", "version": 1, "models": {}}',
         r"version 1; this smarttire reads version 2 \(rebuild it: smarttire calibrate"),
    ],
)
def test_bad_model_files(tmp_path, text, message):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(ModelFileError, match=message) as info:
        CalibratedModel.load(path)
    assert str(path) in str(info.value)


def test_model_file_missing_a_coefficient(small_model, tmp_path):
    data = small_model.to_dict()
    del data["methods"]["deflection_rls"]["fitted"]["model"]["coefficients"]["p11"]
    path = tmp_path / "m.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match="p11"):
        CalibratedModel.load(path)


def test_campaign_without_load_cannot_calibrate():
    rec = simulate_condition(5000.0, 220.0, n_revolutions=8, seed=1)
    channels = {k: v for k, v in rec.channels.items() if k != "load"}
    with pytest.raises(MissingInputError, match="load"):
        calibrate([Recording(channels, rec.sample_rate, rec.metadata)])


# -- the paper's error terms, on sequences with a known answer -------------------


def test_convergence_is_the_first_revolution_after_which_the_error_stays_small():
    true = np.full(30, 5000.0)
    est = true.copy()
    est[:4] = [1000.0, 3000.0, 5400.0, 4600.0]  # 80 %, 40 %, 8 %, 8 % off
    summary = load_error_summary(est, true)
    assert summary["convergence"] == 4
    assert summary["error_mean"] == pytest.approx(0.0)


def test_recovery_after_a_load_step():
    true = np.r_[np.full(20, 4000.0), np.full(20, 6000.0)]
    est = true.copy()
    est[20:26] = 4000.0 + 2000.0 * (1 - 0.5 ** np.arange(1, 7))  # lagging
    summary = load_error_summary(est, true)
    assert summary["convergence"] == 0
    # 5000 (17 % off), 5500 (8 %), 5750 (4 %): within 5 % from the third revolution on.
    assert summary["recovery"] == 2
    # Steady: all but the two transient revolutions (22..25 still lag a little).
    lag = 100 * 2000 * 0.5 ** np.arange(3, 7) / 6000
    assert summary["error_steady"] == pytest.approx(lag.sum() / 38)



def test_a_ramp_is_a_manoeuvre_as_a_step_is():
    # 10 % down over ten revolutions, as a braking moves a front wheel's load:
    # never 5 % within three revolutions, yet the tracker's lag there is a
    # recovery, not a failure to converge
    true = np.r_[np.full(40, 5000.0), np.linspace(5000.0, 5500.0, 11)[1:], np.full(30, 5500.0)]
    est = np.r_[true[:40], np.full(4, 5000.0), true[44:]]  # holds a stale load
    summary = load_error_summary(est, true)
    assert summary["convergence"] == 0
    # the truth leaves the 5 % band at revolution 45 (5300 N); the stale
    # estimate is within 5 % until then, and right from there on
    assert summary["recovery"] == 0
    est[46:49] = 5000.0  # now 6.5-8.3 % behind there: back at 49, 4 after the manoeuvre
    assert load_error_summary(est, true)["recovery"] == 4
    assert load_error_summary(est, true)["convergence"] == 0


def test_mostly_refused_revolutions_warn_with_the_innovation_statistics(small_model,
                                                                        monkeypatch):
    # Whatever the drive, a runner that refused most revolutions must say so, with
    # the innovation statistics; the counts are planted (the tracker itself learns
    # its noise, so real drives rarely stay refused).
    from smarttire.estimators import runner as runner_module

    original = runner_module.ModelRunner.process

    def process(self, data, has_lateral=True):
        out = original(self, data, has_lateral)
        self.n_outliers = self.n_processed
        return out

    monkeypatch.setattr(runner_module.ModelRunner, "process", process)
    rec = simulate_condition(5000.0, 220.0, n_revolutions=20, seed=4)
    text = " ".join(estimate(rec, small_model).warnings)
    assert "refused by the load tracker's gate" in text
    assert "normalised innovation" in text and "per-revolution σ" in text


def test_a_drive_from_another_world_is_named(small_model):
    rec = simulate_condition(5000.0, 220.0, n_revolutions=12, seed=5)
    meta = {**rec.metadata, "tire": {**(rec.metadata.get("tire") or {}), "size": "205/55R16"}}
    text = " ".join(estimate(Recording(rec.channels, rec.sample_rate, meta),
                             small_model).warnings)
    assert "calibrated on a" in text and "205/55R16" in text
    slow = simulate_condition(5000.0, 220.0, n_revolutions=12, seed=5, sample_rate=4000.0)
    text = " ".join(estimate(slow, small_model).warnings)
    assert "more than 2x away" in text


def test_most_revolutions_saturated_end_with_the_likely_cause(small_model):
    rec = simulate_condition(5000.0, 220.0, n_revolutions=12, seed=6)
    peak = float(np.max(np.abs(rec.acc_radial))) / 9.80665
    meta = {**rec.metadata, "sensor": {**(rec.metadata.get("sensor") or {}),
                                       "range": round(0.6 * peak)}}
    channels = dict(rec.channels)
    limit = 0.6 * peak * 9.80665
    channels["acc_radial"] = np.clip(channels["acc_radial"], -limit, limit)
    out = estimate(Recording(channels, rec.sample_rate, meta), small_model)
    text = " ".join(out.warnings)
    assert "flagged saturation" in text and "check [sensor] range" in text
    assert out.table["tread_depth"].isna().all()  # never a start value


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"features": {"n_points": 10**9}}, "n_points must be an integer from 64 to 65536"),
        ({"features": {"n_points": "512"}}, "n_points must be an integer"),
        ({"features": {"n_points": 0}}, "n_points must be an integer"),
        ({"features": {"slope_fraction": float("nan")}}, "slope_fraction must be a number"),
        ({"features": {"n_drop": True}}, "n_drop must be an integer"),
        ({"window": {"half_width": 5}}, r"window.half_width must be a number in \(0, 0.5\]"),
    ],
)
def test_model_file_settings_are_checked_like_untrusted_input(small_model, tmp_path,
                                                             settings, message):
    data = small_model.to_dict()
    for part, values in settings.items():
        data["settings"][part] = {**data["settings"][part], **values}
    path = tmp_path / "m.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match=message):
        CalibratedModel.load(path)


def test_a_model_without_a_noise_prior_says_so_once(small_model):
    from dataclasses import replace

    tracking = small_model.tracking
    old = replace(small_model, tracking=replace(
        tracking, load=replace(tracking.load, measurement_noise=None)))
    rec = simulate_condition(5000.0, 220.0, n_revolutions=20, seed=9)
    out = estimate(rec, old)
    said = [w for w in out.warnings if "no noise prior" in w]
    assert len(said) == 1
    assert np.isfinite(out.table["load"].to_numpy()[3:]).all()
    assert not any("no noise prior" in w for w in estimate(rec, small_model).warnings)


@pytest.mark.parametrize("seed", [3, 17])
def test_load_std_covers_the_quasi_static_load_on_a_rough_road(small_model, seed):
    # A road moving the load by 2 % rms at 1-15 Hz, which the rig never saw:
    # the calibration's noise prior is far too small for it, and the tracker
    # must learn the noise and widen its σ. Tolerances wide enough for any seed.
    from smarttire.pipeline import evaluate
    from smarttire.simulate import simulate_drive
    from smarttire.simulate.road import RoadParameters

    road = RoadParameters(roughness=0.02, roughness_band=(1.0, 15.0))
    rec = simulate_drive("mixed", seed=seed, duration=20.0, road=road)
    summary = evaluate(rec, small_model).summary["load"]
    assert 0.45 <= summary["coverage_1sigma"] <= 0.95
    assert 0.80 <= summary["coverage_2sigma"] <= 1.0


def test_estimate_channels_cover_the_load_fallbacks(small_model) -> None:
    from smarttire.estimators.runner import ModelRunner
    from smarttire.pipeline import estimate_channels

    channels = set(estimate_channels(small_model))
    fallbacks = ModelRunner(small_model).fallbacks
    for name in fallbacks:
        method = small_model.methods[name]
        assert {i for i in method.required_inputs() if i != method.depends_on} <= channels


def test_the_tread_depth_std_carries_its_calibration_bias(small_model):
    """A tracker cannot see its method's bias: the cross-validated one is added
    to ``tread_depth_std`` in quadrature, as ``load_bias`` is to ``load_std``;
    a model file without it (written before) gives the tracker's σ alone."""
    bias = small_model.tracking.tread_bias
    assert 0.0 < bias < 5.0
    rec = simulate_condition(4700.0, 228.0, 6.0, 0.0, 20.0, n_revolutions=30, seed=123)
    with_bias = estimate(rec, small_model).table["tread_depth_std"].to_numpy()
    data = small_model.to_dict()
    del data["settings"]["tracking"]["tread_bias"]
    old = CalibratedModel.from_dict(data)
    assert old.tracking.tread_bias == 0.0
    alone = estimate(rec, old).table["tread_depth_std"].to_numpy()
    ok = np.isfinite(alone)
    assert ok.sum() >= 20
    np.testing.assert_allclose(with_bias[ok], np.sqrt(alone[ok] ** 2 + bias**2), rtol=1e-12)
