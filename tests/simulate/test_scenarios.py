"""Scenarios, reproducibility by seed, campaigns and the command line."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from smarttire.cli.simulate import simulate
from smarttire.simulate import (
    SCENARIOS,
    campaign_design,
    simulate_condition,
    simulate_drive,
    write_campaign,
)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_every_scenario_makes_a_labelled_recording(scenario):
    rec = simulate_drive(scenario, duration=3.0, sample_rate=5000.0, seed=1)
    for name in ("load", "slip_angle", "tread_depth", "pressure", "speed", "acc_lateral"):
        assert name in rec and np.all(np.isfinite(rec[name]))
    assert rec.metadata["scenario"] == scenario and rec.metadata["seed"] == 1
    assert rec.metadata["tire"]["size"] == "225/60R16"
    assert "sensor" in rec.metadata


def test_scenarios_vary_what_they_say():
    assert np.ptp(simulate_drive("load-steps", duration=10, sample_rate=2000)["load"]) > 1500
    assert np.ptp(simulate_drive("speed-ramp", duration=10, sample_rate=2000)["speed"]) > 15
    assert np.ptp(simulate_drive("slip-sweep", duration=10, sample_rate=2000)["slip_angle"]) > 11


def test_same_seed_same_data_other_seed_other_noise():
    a = simulate_drive("straight", duration=2.0, seed=5)
    b = simulate_drive("straight", duration=2.0, seed=5)
    c = simulate_drive("straight", duration=2.0, seed=6)
    assert a.equals(b)
    assert not np.array_equal(a["acc_radial"], c["acc_radial"])
    x = simulate_condition(5000, 220, seed=1, n_revolutions=3)
    y = simulate_condition(5000, 220, seed=2, n_revolutions=3)
    assert np.array_equal(x.time, y.time) and not np.array_equal(x.acc_radial, y.acc_radial)


def test_overrides_and_bad_arguments():
    rec = simulate_drive("straight", duration=1.0, pressure=200.0, tread_depth=3.0, load=4000.0)
    assert np.all(rec["pressure"] == 200.0) and np.all(rec["tread_depth"] == 3.0)
    assert abs(np.mean(rec["load"]) - 4000.0) < 400
    with pytest.raises(ValueError, match="unknown scenario"):
        simulate_drive("moon")
    with pytest.raises(TypeError, match="unknown override"):
        simulate_drive("straight", pressur=200.0)


def test_campaign_design_default_and_small():
    df = campaign_design()
    assert len(df) == 5 * 3 * 3 + 11 * 3
    assert set(df["pressure"]) == {200.0, 220.0, 241.0}
    assert df["load"].min() == 3600 and df["load"].max() == 6700
    assert df["speed"].between(40 / 3.6 - 1e-6, 100 / 3.6 + 1e-6).all()
    assert len(campaign_design("small")) < 20
    with pytest.raises(ValueError):
        campaign_design("huge")


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_write_campaign_and_read_it_back(tmp_path, fmt):
    from smarttire import io

    paths = write_campaign(tmp_path, design="small", fmt=fmt, sample_rate=5000.0)
    index = pd.read_csv(tmp_path / "campaign.csv")
    assert len(index) == len(paths) == len(campaign_design("small"))
    rec = io.read(paths[0])
    row = index.iloc[0]
    assert rec["load"][0] == pytest.approx(row["load"])
    assert rec["pressure"][0] == pytest.approx(row["pressure"])
    assert paths[0].name == row["file"]


def test_cli(tmp_path):
    from smarttire import io

    runner = CliRunner()
    out = tmp_path / "d.parquet"
    res = runner.invoke(simulate, ["drive", str(out), "--scenario", "cornering",
                                   "--duration", "2", "--seed", "3"])
    assert res.exit_code == 0, res.output
    assert io.read(out).metadata["scenario"] == "cornering"
    res = runner.invoke(simulate, ["campaign", str(tmp_path / "c"), "--design", "small",
                                   "--format", "csv", "--sample-rate", "4000"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "c" / "campaign.csv").exists()
    assert runner.invoke(simulate, ["drive", str(out), "--duration", "-1"]).exit_code == 2
    assert runner.invoke(simulate, ["drive", str(out), "--scenario", "moon"]).exit_code == 2
    assert runner.invoke(simulate, ["drive", str(tmp_path / "x.txt")]).exit_code == 2


def test_simulate_drive_takes_every_input_as_an_option_or_a_toml_file(tmp_path):
    from click.testing import CliRunner

    from smarttire import io
    from smarttire.cli import main

    out = tmp_path / "d.parquet"
    res = CliRunner().invoke(main, [
        "simulate", "drive", str(out), "--scenario", "straight", "--duration", "1",
        "--tire-size", "205/55R16", "--sensor-range", "800", "--shoulders", "--load", "4200",
        "--tread-depth", "3"])
    assert res.exit_code == 0, res.output
    rec = io.read(out)
    assert rec.metadata["tire"]["size"] == "205/55R16"
    assert rec.metadata["sensor"]["range"] == 800.0
    assert "acc_radial_shoulder_left" in rec
    assert abs(float(rec["load"].mean()) - 4200.0) < 1.0
    toml = tmp_path / "s.toml"
    toml.write_text('scenario = "straight"\nduration = 1.0\nsensor-noise = 0.5\n')
    res = CliRunner().invoke(main, ["simulate", "drive", str(tmp_path / "e.parquet"),
                                    "--scenario-file", str(toml)])
    assert res.exit_code == 0, res.output
    assert io.read(tmp_path / "e.parquet").metadata["sensor"]["white_noise"] == 0.5
    toml.write_text("nope = 1\n")
    res = CliRunner().invoke(main, ["simulate", "drive", str(tmp_path / "f.parquet"),
                                    "--scenario-file", str(toml)])
    assert res.exit_code == 2 and "unknown key(s) nope" in res.output
