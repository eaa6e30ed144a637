"""smarttire.compare and ``smarttire compare``: every method on the same data.

Every method that the campaign supports is calibrated and run on each drive;
a method whose inputs are missing (no shoulder sensors, no pressure) is
skipped with a message naming the input, and the others still run.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from smarttire.compare import calibrate_methods, compare, drive_errors
from smarttire.errors import MissingInputError, ModelFileError
from smarttire.estimators import base
from smarttire.estimators.base import MethodSet, RevolutionData
from tests.estimators._data import campaign, campaign_recordings, drive_recording


@pytest.fixture(scope="module")
def methods():
    return calibrate_methods(campaign())


def test_every_method_calibrated_and_compared(methods):
    assert set(methods.estimators) == set(base.names())
    assert not methods.skipped
    drives = {"cornering": drive_recording("cornering"), "steps": drive_recording("load-steps")}
    result = compare(methods, drives, repeat=1)
    assert len(result.table) == 2 * len(base.names())
    assert set(result.table["drive"]) == {"cornering", "steps"}
    assert list(result.summary["method"]) == list(methods.estimators)
    for col in ("method", "source", "quantity", "error_mean", "error_max", "convergence",
                "cost", "coverage"):
        assert col in result.summary
    assert (result.table["cost"] > 0).all()
    load = result.summary[result.summary["quantity"] == "load"]
    assert np.isfinite(load["convergence"]).all()
    assert (load["unit"] == "%").all()
    text = result.format()
    assert "deflection_rls" in text and "µs/rev" in text
    fig = result.figure()
    assert len(fig.axes) == 2


def test_drive_without_shoulders_skips_only_that_method(methods):
    rec = drive_recording("cornering", shoulders=False)
    result = compare(methods, [rec], repeat=1)
    ran = set(result.table["method"])
    assert "shoulder_contact_us7552628" not in ran
    assert ran == set(methods.estimators) - {"shoulder_contact_us7552628"}
    (name, _, why), = result.missing
    assert name == "shoulder_contact_us7552628"
    assert "acc_radial_shoulder_left" in why


def test_campaign_without_shoulders_or_pressure():
    data = campaign()
    no_shoulders = data.without("acc_radial_shoulder_left").without("acc_radial_shoulder_right")
    fitted = calibrate_methods(no_shoulders)
    assert "shoulder_contact_us7552628" in fitted.skipped
    assert "acc_radial_shoulder_left" in fitted.skipped["shoulder_contact_us7552628"]
    assert len(fitted.estimators) == len(base.names()) - 1
    no_pressure = calibrate_methods(data.without("pressure"))
    for name in ("deflection_rls", "radial_amplitude_us8874386", "ekf_shape_teerhuis2015"):
        assert "'pressure'" in no_pressure.skipped[name]
    assert "lateral_mlr" in no_pressure.estimators  # slip angle methods need no pressure
    result = compare(no_pressure, [drive_recording("cornering")], repeat=1)
    assert set(result.table["quantity"]) == {"slip_angle"}
    assert "skipped deflection_rls" in result.format()


def test_method_set_round_trip_and_estimate(methods, tmp_path):
    path = methods.save(tmp_path / "methods.json")
    again = MethodSet.load(path)
    rec = drive_recording("cornering")
    a, b = methods.estimate(rec), again.estimate(rec)
    pd.testing.assert_frame_equal(a, b)
    assert {"deflection_rls", "ekf_shape_teerhuis2015_std", "lateral_mlr"} <= set(a)
    one = again.estimate(rec, ["ekf_shape_teerhuis2015"])
    assert list(one.columns) == ["revolution", "time", "ekf_shape_teerhuis2015",
                                 "ekf_shape_teerhuis2015_std"]
    # Inside a model file, under "methods" (add, don't change).
    model = tmp_path / "model.json"
    model.write_text(json.dumps({"format": "smarttire-model", "version": 1,
                                 "methods": methods.to_dict()}))
    assert set(MethodSet.load(model).estimators) == set(methods.estimators)
    model.write_text(json.dumps({"format": "smarttire-model", "version": 1}))
    with pytest.raises(ModelFileError, match="no fitted methods"):
        MethodSet.load(model)
    with pytest.raises(ModelFileError, match="no such methods file"):
        MethodSet.load(tmp_path / "nope.json")
    with pytest.raises(MissingInputError, match="not in the fitted set"):
        MethodSet().estimate(RevolutionData(pd.DataFrame()), ["lateral_mlr"])


def test_drive_errors_in_the_papers_terms():
    truth = np.full(30, 5000.0)
    est = truth * 1.02
    est[:3] = 4000.0
    e = drive_errors(est, truth, "load")
    assert e["convergence"] == 3
    assert e["error_mean"] == pytest.approx(2.0)
    s = drive_errors(np.array([1.0, np.nan, 3.5]), np.array([1.5, 2.0, 3.0]), "slip_angle")
    assert s["error_mean"] == pytest.approx(0.5) and s["coverage"] == pytest.approx(2 / 3)


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    from smarttire import io

    root = tmp_path_factory.mktemp("compare")
    camp = root / "campaign"
    camp.mkdir()
    for i, rec in enumerate(campaign_recordings()):
        io.write(rec, camp / f"{i:03d}.parquet")
    drive = root / "drive.parquet"
    io.write(drive_recording("cornering"), drive)
    plain = root / "plain.parquet"
    io.write(drive_recording("cornering", shoulders=False), plain)
    return camp, drive, plain


def test_cli_compare(folders, tmp_path):
    from smarttire.compare_cli import compare as command

    camp, drive, plain = folders
    out = tmp_path / "table.csv"
    saved = tmp_path / "methods.json"
    res = CliRunner().invoke(command, [str(camp), str(drive), str(plain), "-o", str(out),
                                       "--save-methods", str(saved)])
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out)
    assert set(table["drive"]) == {"drive", "plain"}
    assert (tmp_path / "table.png").stat().st_size > 1000
    assert "not run shoulder_contact_us7552628 on plain" in res.output
    assert MethodSet.load(saved).estimators
    res = CliRunner().invoke(command, [str(camp), str(drive), "--methods", "nope"])
    assert res.exit_code == 2 and "unknown method 'nope'" in res.output
    res = CliRunner().invoke(command, [str(camp), str(drive), "-o", str(tmp_path / "t.txt")])
    assert res.exit_code == 2
    res = CliRunner().invoke(command, [str(camp), str(drive), "--methods", "lateral_mlr"])
    assert res.exit_code == 0 and "deflection_rls" not in res.output
