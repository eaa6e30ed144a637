"""Calibration in service: four wheels' models refined together on one drive."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from smarttire.errors import DataError
from smarttire.in_service import (
    WHEELS,
    WheelResult,
    calibrate_in_service,
    parse_mass,
    refine,
    refined_model,
    wheel_table,
)
from smarttire.recording import Recording
from smarttire.simulate.vehicle import Vehicle
from tests.rigfree_fixtures import default_drive, rig_models

#: How far each wheel's starting model is from the known one: known = k · start.
OFF = {"FL": 1.06, "FR": 0.95, "RL": 1.04, "RR": 0.97}


def _scaled(model, k, bias):
    start = refined_model(model, WheelResult(1.0 / k, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, bias))
    start.tracking = replace(start.tracking, load_bias=bias)
    return start


@pytest.fixture(scope="module")
def known():
    return rig_models()


@pytest.fixture(scope="module")
def tables(known):
    recs = default_drive()
    starts = {w: _scaled(known[w], OFF[w], 0.06) for w in WHEELS}
    return starts, {w: wheel_table(recs[w], starts[w]) for w in WHEELS}


def test_mass_text():
    assert parse_mass("1650±30") == (1650.0, 30.0)
    assert parse_mass("1650 +- 30 kg") == (1650.0, 30.0)
    assert parse_mass("1650+/-30") == (1650.0, 30.0)
    for bad, why in (("heavy", "kilograms"), ("99999", "plausible"), ("12", "plausible"),
                     ("1650±0", "positive")):
        with pytest.raises(DataError, match=why):
            parse_mass(bad)


def test_it_converges_to_the_known_models(known, tables):
    starts, tabs = tables
    v = Vehicle()
    result = refine(tabs, starts, (v.mass, 0.01 * v.mass), v.wheelbase)
    for w in WHEELS:
        r = result.wheels[w]
        # the refined gain undoes the starting model's error
        assert abs(r.gain / OFF[w] - 1.0) < 3.0 * r.gain_std + 0.01, (w, r)
        assert r.bias_after < 0.06
        ours = refined_model(starts[w], r).methods["deflection_rls"].model_
        theirs = known[w].methods["deflection_rls"].model_
        ratio = float(ours.sensitivity(220.0) / theirs.sensitivity(220.0))
        assert abs(ratio - 1.0) < 3.0 * r.gain_std + 0.01, (w, ratio, r)
        # the expected error is the tracked load's on this drive: the bias on top
        # of the scatter (never below the bias's alone), in the model file
        assert 0.0 < r.scatter < 0.2
        assert math.sqrt(2.0 / math.pi) * r.bias_after < r.error_mean < r.error_p95
        score = refined_model(starts[w], r).selection["deflection_rls"]
        assert score["cv_error_mean"] == pytest.approx(100.0 * r.error_mean)
    assert result.mass_observable and abs(result.mass - v.mass) < 3 * result.mass_std
    assert abs(result.cg_height - v.cg_height) < 3 * result.cg_height_std + 0.03
    assert abs(result.cg_to_front - v.cg_to_front) < 3 * result.cg_to_front_std + 0.03


def test_without_the_mass_it_says_the_mass_is_unobservable(tables):
    starts, tabs = tables
    v = Vehicle()
    result = refine(tabs, starts, None, v.wheelbase)
    assert not result.mass_observable and math.isnan(result.mass)
    assert any("unobservable" in n for n in result.notes)
    # the gains relative to each other and the CG height are ratios: still found
    ratio = result.wheels["FL"].gain / result.wheels["FR"].gain
    assert ratio == pytest.approx(OFF["FL"] / OFF["FR"], abs=0.04)
    assert abs(result.cg_height - v.cg_height) < 3 * result.cg_height_std + 0.03


def _shifted(rec: Recording, dt: float = 0.0, speed: float = 1.0) -> Recording:
    channels = {k: np.asarray(rec[k]) for k in rec.channels}
    channels["time"] = channels["time"] + dt
    channels["speed"] = channels["speed"] * speed
    return Recording(channels, rec.sample_rate, dict(rec.metadata), list(rec.history))


def test_drives_that_do_not_overlap_or_disagree_in_speed_are_refused(known):
    recs = dict(default_drive())
    late = {**recs, "FR": _shifted(recs["FR"], dt=100.0)}
    with pytest.raises(DataError, match=r"overlap.*FR"):
        calibrate_in_service(late, known)
    fast = {**recs, "RL": _shifted(recs["RL"], speed=1.03)}
    with pytest.raises(DataError, match=r"speeds disagree.*RL"):
        calibrate_in_service(fast, known)
    with pytest.raises(DataError, match="plausible"):
        calibrate_in_service(recs, known, (20000.0, 10.0))


def test_the_command(known, tmp_path):
    from click.testing import CliRunner

    from smarttire.cli import main
    from smarttire.estimators.model import CalibratedModel
    from smarttire.io import write

    recs = default_drive()
    files = [str(write(recs[w], tmp_path / f"{w}.parquet")) for w in WHEELS]
    model = tmp_path / "rig_FL.json"
    known["FL"].save(model)
    runner = CliRunner()
    out = tmp_path / "models"
    result = runner.invoke(main, ["calibrate-in-service", *files, "-m", str(model),
                                  "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "unobservable" in result.output and "mass " not in result.output.split("note")[0]
    assert "expected load error" in result.output and "moved" in result.output
    refined = CalibratedModel.load(out / "RR.json")
    assert refined.campaign["in_service"]["wheel"] == "RR"
    v = Vehicle()
    for extra in ([], ["--keep-method"]):
        weighed = runner.invoke(main, ["calibrate-in-service", *files, "-m", str(model),
                                       "-o", str(out), "--mass", f"{v.mass:.0f}±20", "--json",
                                       *extra])
        assert weighed.exit_code == 0, weighed.output
        assert abs(json.loads(weighed.output)["weight_z"]) < 3.0
    write(_shifted(recs["RR"], dt=500.0), tmp_path / "RR.parquet")
    late = runner.invoke(main, ["calibrate-in-service", *files, "-m", str(model),
                                "-o", str(out), "--mass", "1600±20"])
    assert late.exit_code == 1 and "RR.parquet" in late.output
    assert "Traceback" not in late.output and len(late.output.strip().splitlines()) == 1
    heavy = runner.invoke(main, ["calibrate-in-service", *files, "-m", str(model),
                                 "-o", str(out), "--mass", "50000"])
    assert heavy.exit_code == 1 and "plausible" in heavy.output
    assert len(heavy.output.strip().splitlines()) == 1


def _synthetic(gains, offsets, n, seed=0, noise=0.01):
    """Four wheels' tables of a drive whose measured loads are (F - o)/g + noise."""
    import pandas as pd

    from smarttire.simulate.vehicle import drive_profile, wheel_loads

    v = Vehicle(mass=1700.0, cg_height=0.5)
    p = drive_profile(n * 0.5, np.random.default_rng(seed), rate=2.0)
    loads = wheel_loads(v, p.ax, p.ay)
    rng = np.random.default_rng(seed + 1)
    out = {}
    for w in WHEELS:
        measured = (loads[w] - offsets[w]) / gains[w]
        measured = measured * (1.0 + noise * rng.standard_normal(p.time.size))
        out[w] = pd.DataFrame({"time": p.time, "speed": p.speed, "load_revolution": measured,
                               "vehicle_acc_longitudinal": p.ax, "vehicle_acc_lateral": p.ay})
    return v, out


def test_on_exact_models_it_converges_as_the_drive_grows():
    from smarttire.estimators.model import CalibratedModel, TrackingSettings

    gains = {"FL": 1.05, "FR": 0.96, "RL": 1.02, "RR": 0.93}
    offsets = {"FL": 40.0, "FR": -30.0, "RL": 0.0, "RR": 20.0}
    start = CalibratedModel(tracking=TrackingSettings(load_bias=0.06))
    models = {w: start for w in WHEELS}
    spread, relative = [], []
    for n in (120, 1200):
        v, tabs = _synthetic(gains, offsets, n)
        result = refine(tabs, models, (v.mass, 0.005 * v.mass), v.wheelbase, step=0.5)
        for w in WHEELS:
            r = result.wheels[w]
            assert abs(r.gain - gains[w]) < 3.0 * r.gain_std, (n, w, r)
        spread.append(max(r.gain_std for r in result.wheels.values()))
        g = {w: result.wheels[w].gain for w in WHEELS}
        relative.append(max(abs(g[w] / g["FL"] / (gains[w] / gains["FL"]) - 1.0)
                            for w in WHEELS))
        assert abs(result.cg_height - v.cg_height) < 3 * result.cg_height_std
    # ten times the drive: a narrower estimate, and the wheels' gains relative to
    # each other (what the load transfer says) to within a few tenths of a per cent
    assert spread[1] < spread[0]
    assert relative[1] < 0.01


def test_a_refined_prior_moves_every_load_axis_alike():
    from smarttire.prior import prior_model

    start = prior_model("225/60R16", 230.0)
    g, o = 1.08, 60.0
    new = refined_model(start, WheelResult(g, 0.01, o, 10.0, 8.0, 5000.0, 0.09, 0.02),
                        wheel_name="FL")
    old_d = start.methods["deflection_rls"].model_
    new_d = new.methods["deflection_rls"].model_
    feature = old_d.predict(5000.0, 230.0, 20.0)
    assert float(new_d.invert(feature, 230.0, 20.0)) == pytest.approx(g * 5000.0 + o)
    old_t = start.methods["contact_length_tread"].model_
    new_t = new.methods["contact_length_tread"].model_
    # the tread depth model sees the true load where the prior's saw (F - o)/g
    assert float(new_t.predict(5400.0, 230.0, 20.0, 5.0)) == pytest.approx(
        float(old_t.predict((5400.0 - o) / g, 230.0, 20.0, 5.0)))
    assert new.tracking.load_bias == pytest.approx(0.02)
    assert new.campaign["in_service"]["gain"] == g
    # without a measured scatter the expected error is the bias's alone; with
    # one, the model file states the refinement's (bias on top of the scatter)
    score = new.selection["deflection_rls"]
    assert score["cv_error_mean"] == pytest.approx(100.0 * math.sqrt(2.0 / math.pi) * 0.02)
    noisy = refined_model(start, WheelResult(g, 0.01, o, 10.0, 8.0, 5000.0, 0.09, 0.02,
                                             scatter=0.03, error_mean=0.029, error_p95=0.07))
    score = noisy.selection["deflection_rls"]
    assert (score["cv_error_mean"], score["cv_error_p95"]) == pytest.approx((2.9, 7.0))
    assert noisy.campaign["in_service"]["load_error_after"] == pytest.approx(2.9)
    # a rig model's other methods were fitted on their own: they stay
    rig = rig_models(("FL",))["FL"]
    moved = refined_model(rig, WheelResult(g, 0.01, o, 10.0, 8.0, 5000.0, 0.01, 0.01))
    assert moved.methods["contact_length_rls"].model_.coef_ == \
        rig.methods["contact_length_rls"].model_.coef_


def test_a_wheel_whose_sensor_feels_the_cornering_is_trusted_less():
    from smarttire.estimators.model import CalibratedModel, TrackingSettings

    gains = {"FL": 1.05, "FR": 0.96, "RL": 1.02, "RR": 0.93}
    offsets = {w: 0.0 for w in WHEELS}
    v, tabs = _synthetic(gains, offsets, 1200)
    # RR's sensor reads 60 N more per m/s² of lateral acceleration than its load:
    # what the rigid-body transfer cannot say (some 12 % of its slope)
    tabs["RR"] = tabs["RR"].assign(
        load_revolution=tabs["RR"]["load_revolution"] + 60.0 * tabs["RR"]["vehicle_acc_lateral"])
    start = CalibratedModel(tracking=TrackingSettings(load_bias=0.03))
    models = {w: start for w in WHEELS}
    mass = (v.mass, 0.005 * v.mass)
    trusted = refine(tabs, models, mass, v.wheelbase, model_errors=(0.0,))
    chosen = refine(tabs, models, mass, v.wheelbase)
    assert trusted.slope_model_error == 0.0 and chosen.slope_model_error > 0.0

    def worst(result):
        return max(abs(result.wheels[w].gain / gains[w] - 1.0) for w in WHEELS)

    # the drive's own scatter about the transfer model widens the slopes' σ: the
    # contaminated slope pulls the gains less, and the stated σ covers the error
    assert worst(chosen) < worst(trusted)
    for w in WHEELS:
        r = chosen.wheels[w]
        assert abs(r.gain - gains[w]) < 3.0 * r.gain_std + 0.005, (w, r)


def test_four_prior_models_share_their_level_and_differ_by_the_units():
    from smarttire.in_service import _prior_cov
    from smarttire.prior import prior_model, unit_spreads

    spreads = unit_spreads()
    assert spreads is not None and 0.0 < spreads["unit_level_std"] < 0.05
    model = prior_model("225/60R16", 230.0)
    alpha = np.array([5200.0, 5100.0, 4300.0, 4200.0])
    cov = _prior_cov({w: model for w in WHEELS}, alpha)
    # levels r = g + o/α: common with the prior's bias, apart by the units' spread
    lever = np.zeros((4, 8))
    for k in range(4):
        lever[k, k], lever[k, 4 + k] = 1.0, 1.0 / alpha[k]
    c_r = lever @ cov @ lever.T
    assert np.sqrt(c_r[0, 0]) == pytest.approx(np.hypot(model.tracking.load_bias,
                                                        spreads["unit_level_std"]), rel=1e-6)
    diff = np.array([1.0, -1.0, 0.0, 0.0])
    assert np.sqrt(diff @ c_r @ diff) == pytest.approx(np.sqrt(2.0) * spreads["unit_level_std"],
                                                       rel=1e-6)
    # rig models: each wheel on its own
    rig = prior_model("225/60R16", 230.0)
    rig.campaign = {k: v for k, v in rig.campaign.items() if k != "prior"}
    independent = _prior_cov({w: rig for w in WHEELS}, alpha)
    assert np.allclose(independent[:4, :4], np.diag(np.diag(independent[:4, :4])))


def test_the_drive_says_nothing_of_the_common_scale():
    from smarttire.estimators.model import CalibratedModel, TrackingSettings

    gains = {"FL": 1.05, "FR": 0.96, "RL": 1.02, "RR": 0.93}
    v, tabs = _synthetic(gains, {w: 0.0 for w in WHEELS}, 600)
    models = {w: CalibratedModel(tracking=TrackingSettings(load_bias=0.06)) for w in WHEELS}
    # every gain, offset, transfer and the mass ×s read the same: the drive's
    # Fisher information along that direction is nil, given mass or not
    for mass in (None, (v.mass, 0.01 * v.mass)):
        result = refine(tabs, models, mass, v.wheelbase)
        assert abs(result.scale_information) < 1e-9


def test_a_stated_drift_lets_the_mass_move_the_four_together():
    from smarttire.estimators.model import CalibratedModel, TrackingSettings

    # four tyres worn alike since their (good) models: all 4 % low together
    gains = {w: 1.04 for w in WHEELS}
    v, tabs = _synthetic(gains, {w: 0.0 for w in WHEELS}, 600)
    models = {w: CalibratedModel(tracking=TrackingSettings(load_bias=0.01)) for w in WHEELS}
    mass = (v.mass, 0.01 * v.mass)
    kept = refine(tabs, models, mass, v.wheelbase)
    moved = refine(tabs, models, mass, v.wheelbase, drift=0.03)
    # with the mass given, the weight says how far they moved (the most likely drift)
    found = refine(tabs, models, mass, v.wheelbase, fit_drift=True)
    assert kept.drift == 0.0 and moved.drift == 0.03 and found.drift > 0.0
    assert any("drift" in n for n in found.notes)
    for w in WHEELS:
        assert abs(moved.wheels[w].gain - 1.04) < abs(kept.wheels[w].gain - 1.04)
        assert abs(moved.wheels[w].gain - 1.04) < 0.015
        assert abs(found.wheels[w].gain - 1.04) < 0.015
    # without a mass nothing tells the common level: the stated drift only
    assert refine(tabs, models, None, v.wheelbase, fit_drift=True).drift == 0.0
    with pytest.raises(DataError, match="drift"):
        refine(tabs, models, mass, v.wheelbase, drift=-0.1)


def test_the_drift_option_reads_percent_or_fraction():
    from smarttire.cli.rigfree import _parse_drift

    assert _parse_drift("2%") == pytest.approx(0.02) and _parse_drift("0.03") == 0.03
    for bad in ("x", "150%"):
        with pytest.raises(DataError, match="drift"):
            _parse_drift(bad)


def test_a_load_method_that_misses_most_of_the_drive_is_replaced():
    from smarttire.in_service import MIN_AVAILABLE, choose_method
    from smarttire.prior import prior_model

    model = prior_model("225/60R16", 230.0)
    models = {w: model for w in WHEELS}
    _, tabs = _synthetic({w: 1.0 for w in WHEELS}, {w: 0.0 for w in WHEELS}, 200)
    tabs = {w: t.assign(load_revolution_contact_length_rls=t["load_revolution"] * 1.1)
            for w, t in tabs.items()}
    _, same, notes = choose_method(tabs, models)
    assert notes == [] and same["FL"].chosen["load"] == "deflection_rls"
    # the deflection saturates on 60 % of one wheel's revolutions
    gappy = dict(tabs)
    values = gappy["RL"]["load_revolution"].to_numpy().copy()
    values[: int(0.6 * values.size)] = np.nan
    gappy["RL"] = gappy["RL"].assign(load_revolution=values)
    assert np.isfinite(values).mean() < MIN_AVAILABLE
    kept, same, notes = choose_method(gappy, models, switch=False)
    assert same["RL"].chosen["load"] == "deflection_rls" and kept["RL"] is not None
    assert len(notes) == 1 and "--switch-method" in notes[0]
    moved, switched, notes = choose_method(gappy, models)
    assert all(switched[w].chosen["load"] == "contact_length_rls" for w in WHEELS)
    assert model.chosen["load"] == "deflection_rls"  # the starting models are left alone
    assert np.allclose(moved["RL"]["load_revolution"], tabs["RL"]["load_revolution"] * 1.1)
    assert len(notes) == 1 and "contact_length_rls" in notes[0]
    refined = refined_model(switched["RL"], WheelResult(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1,
                                                        0.02))
    assert refined.chosen["load"] == "contact_length_rls"


def test_the_expected_error_is_the_bias_on_top_of_the_scatter():
    from smarttire.in_service import expected_error

    # Gaussian scatter s under a Gaussian bias σ: |N(0, s² + σ²)|, in closed form
    e = 0.02 * np.random.default_rng(3).standard_normal(200_000)
    mean, p95 = expected_error(e, 0.01)
    total = math.hypot(0.02, 0.01)
    assert mean == pytest.approx(math.sqrt(2.0 / math.pi) * total, rel=0.01)
    assert p95 == pytest.approx(1.959964 * total, rel=0.01)
    # no scatter: the bias alone (what the model file stated before)
    mean, p95 = expected_error(np.array([]), 0.01)
    assert mean == pytest.approx(math.sqrt(2.0 / math.pi) * 0.01)
    assert p95 == pytest.approx(0.01959964, rel=1e-5)
    # a residual far beyond the bias: the error is the residual's
    assert expected_error(np.array([0.05, -0.05]), 1e-4)[0] == pytest.approx(0.05, rel=1e-4)


def test_the_stated_errors_cover_the_truth_at_their_claimed_rate():
    """Four wheels off their models by gains and offsets drawn from the models'
    own stated bias, measured with a known extra noise per revolution: over
    drives of 40 such cars, the refined models' stated bias σ covers each
    wheel's bias on another drive at about 95 % (1.96σ), and the model file's
    expected error is the mean absolute error on it, its 95th percentile that
    of the revolutions."""
    from smarttire.estimators.model import CalibratedModel, TrackingSettings
    from smarttire.in_service import OFFSET_SHARE
    from smarttire.simulate.vehicle import drive_profile, wheel_loads

    bias, noise, n = 0.03, 0.03, 240
    models = {w: CalibratedModel(tracking=TrackingSettings(load_bias=bias)) for w in WHEELS}
    z, within, ratio, scatter = [], [], [], []
    for car in range(40):
        rng = np.random.default_rng([car, 7])
        gains = {w: 1.0 + bias * math.sqrt(1.0 - OFFSET_SHARE**2) * rng.standard_normal()
                 for w in WHEELS}
        # the offset's σ is a share of the bias at the wheel's load (some 4 kN here)
        offsets = {w: OFFSET_SHARE * bias * 4200.0 * rng.standard_normal() for w in WHEELS}
        v, tabs = _synthetic(gains, offsets, n, seed=10 * car, noise=noise)
        mass = (v.mass * (1.0 + 0.01 * rng.standard_normal()), 0.01 * v.mass)
        result = refine(tabs, models, mass, v.wheelbase)
        _, judge = _synthetic(gains, offsets, n, seed=10 * car + 5, noise=noise)
        p = drive_profile(n * 0.5, np.random.default_rng(10 * car + 5), rate=2.0)
        truth = wheel_loads(v, p.ax, p.ay)
        for w in WHEELS:
            r = result.wheels[w]
            measured = judge[w]["load_revolution"].to_numpy()
            e = (r.gain * measured + r.offset) / truth[w] - 1.0
            z.append(float(np.mean(e)) / r.bias_after)
            within.append(float(np.mean(np.abs(e) <= r.error_p95)))
            ratio.append(float(np.mean(np.abs(e))) / r.error_mean)
            scatter.append(r.scatter)
    z_arr = np.abs(np.array(z))
    # 160 wheels (four to a car, sharing its mass): ~95 % within 1.96σ
    assert 0.9 <= float(np.mean(z_arr <= 1.96)) <= 1.0
    assert 0.7 < float(np.sqrt(np.mean(z_arr**2))) < 1.2
    # the drive's own scatter is the noise put in (and a little of the transfer's fit)
    assert float(np.median(scatter)) == pytest.approx(noise, rel=0.1)
    assert 0.93 <= float(np.mean(within)) <= 0.985
    assert 0.8 < float(np.median(ratio)) < 1.1


def test_the_weight_chooses_the_load_method_when_the_chosen_one_moved():
    from smarttire.in_service import WEIGHT_Z, choose_by_weight
    from smarttire.prior import prior_model

    model = prior_model("225/60R16", 230.0)
    model.tracking = replace(model.tracking, load_bias=0.01)
    models = {w: model for w in WHEELS}
    v, tabs = _synthetic({w: 1.0 for w in WHEELS}, {w: 0.0 for w in WHEELS}, 300)
    mass = (v.mass, 0.02 * v.mass)
    # the chosen method reads 20 % low on every wheel (a worn tyre's contact
    # length), the other one carries the weight
    worn = {w: t.assign(load_revolution=0.8 * t["load_revolution"],
                        load_revolution_contact_length_rls=t["load_revolution"])
            for w, t in tabs.items()}
    assert abs(refine(worn, models, mass).weight_z) > WEIGHT_Z
    moved, switched, notes = choose_by_weight(worn, models, mass)
    assert all(switched[w].chosen["load"] == "contact_length_rls" for w in WHEELS)
    assert model.chosen["load"] == "deflection_rls"  # the starting models are left alone
    assert np.allclose(moved["FL"]["load_revolution"], tabs["FL"]["load_revolution"])
    assert len(notes) == 1 and "contact_length_rls is refined and chosen" in notes[0]
    assert abs(refine(moved, switched, mass).weight_z) < 2.0
    # good models stay, whatever the other method reads
    good = {w: t.assign(load_revolution_contact_length_rls=0.8 * t["load_revolution"])
            for w, t in tabs.items()}
    kept, same, notes = choose_by_weight(good, models, mass)
    assert notes == [] and same["RR"].chosen["load"] == "deflection_rls"
    assert kept["RR"] is good["RR"]
    # no mass: nothing to weigh; and no method that agrees better: said, kept
    assert choose_by_weight(worn, models, None)[2] == []
    both = {w: t.assign(load_revolution_contact_length_rls=0.7 * t["load_revolution"])
            for w, t in worn.items()}
    _, same, notes = choose_by_weight(both, models, mass)
    assert same["FL"].chosen["load"] == "deflection_rls"
    assert len(notes) == 1 and "no other refinable method agrees better" in notes[0]
    assert math.isnan(refine(worn, models, None).weight_z)
