"""The pressure channel's accuracy in ``load_std`` (``tracking.pressure_std``).

A pressure read high is a stiffer tyre, and every load method that reads the
pressure reads the load high by its sensitivity to it. With the channel's σ
given, the runner adds that share to ``load_std``; without it, nothing changes.
"""

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from smarttire.cli import main
from smarttire.estimators.model import CalibratedModel
from smarttire.estimators.runner import ModelRunner
from smarttire.features import front_end
from smarttire.pipeline import estimate
from smarttire.simulate import simulate_drive
from smarttire.streaming import StreamingEstimator

SIGMA = 0.04


@pytest.fixture(scope="module")
def drive():
    return simulate_drive("straight", seed=41, duration=6.0)


@pytest.fixture(scope="module")
def tables(drive, small_model):
    return (estimate(drive, small_model).table,
            estimate(drive, small_model.with_pressure_accuracy(SIGMA)).table)


def test_the_chosen_method_reads_the_pressure(small_model):
    assert "load" in ModelRunner(small_model).pressure_outputs


def test_without_a_sigma_nothing_changes(drive, small_model, tables):
    plain, _ = tables
    # a model file from before the setting: the key absent
    data = small_model.to_dict()
    del data["settings"]["tracking"]["pressure_std"]
    old = CalibratedModel.from_dict(json.loads(json.dumps(data)))
    for model in (old, small_model.with_pressure_accuracy(0.0)):
        again = estimate(drive, model).table
        for name in ("load", "load_std", "tread_depth", "tread_depth_std"):
            np.testing.assert_array_equal(again[name], plain[name], err_msg=name)


def test_the_added_share_is_what_a_biased_channel_does_to_the_load(drive, small_model, tables):
    # The share the runner adds is the method's own sensitivity: reading the
    # drive with its pressure channel 4 % high moves the tracked load by it.
    plain, widened = tables
    added = np.sqrt(widened["load_std"] ** 2 - plain["load_std"] ** 2) / widened["load"]
    biased = drive.with_channels("pressure +4 %", pressure=(1.0 + SIGMA) * drive["pressure"])
    shift = estimate(biased, small_model).table["load"] / plain["load"] - 1.0
    after = np.arange(len(plain)) >= 10
    assert 0.3 * SIGMA < np.median(added[after]) < 1.2 * SIGMA  # a load method's 0.5-1
    np.testing.assert_allclose(np.median(added[after]), np.median(np.abs(shift[after])),
                               rtol=0.05)
    np.testing.assert_array_equal(widened["load"], plain["load"])  # the value is not touched


def test_a_biased_channel_is_covered_only_with_its_sigma(drive, small_model):
    biased = drive.with_channels("pressure +4 %", pressure=(1.0 + SIGMA) * drive["pressure"])
    plain = estimate(biased, small_model).table
    widened = estimate(biased, small_model.with_pressure_accuracy(SIGMA)).table
    centre = plain["time"].to_numpy()
    truth = np.interp(centre, drive.time, drive["load"])
    after = slice(10, None)
    z_plain = np.abs(plain["load"] - truth)[after] / plain["load_std"][after]
    z_wide = np.abs(widened["load"] - truth)[after] / widened["load_std"][after]
    assert np.mean(z_plain < 1.0) < 0.5  # the bias is outside what the σ said
    assert np.mean(z_wide < 2.0) > 0.95


def test_a_stream_gives_the_batch_table_and_resumes(drive, small_model, tables):
    _, widened = tables
    model = small_model.with_pressure_accuracy(SIGMA)
    channels, half = drive.channels, drive.n_samples // 2
    first = StreamingEstimator(model, drive.sample_rate, drive.metadata)
    rows = first.push({k: v[:half] for k, v in channels.items()})
    resumed = StreamingEstimator(model, drive.sample_rate, drive.metadata)
    resumed.set_state(json.loads(json.dumps(first.get_state())))
    rows += resumed.push({k: v[half:] for k, v in channels.items()})
    rows += resumed.flush()
    stream = pd.DataFrame(rows)
    assert len(stream) == len(widened)
    np.testing.assert_allclose(stream["load_std"], widened["load_std"], rtol=1e-9)


def test_the_sensitivity_carries_over_revolutions_the_method_does_not_measure(small_model):
    # The radial axis lost: the fallback stands in, and the pressure's share
    # stays the one the chosen method last measured (not dropped to nothing).
    rec = simulate_drive("straight", seed=42, duration=4.0)
    model = small_model.with_pressure_accuracy(SIGMA)
    data = front_end(rec, model.features, model.window, model.rolling_circumference)
    flags, radial = list(data.flags()), data.column("radial_deflection").copy()
    for k in range(20, len(flags)):
        flags[k], radial[k] = "saturation_radial", np.nan
    lost = data.with_columns(flags=flags, radial_deflection=radial)
    wide = ModelRunner(model).process(lost)
    plain = ModelRunner(small_model).process(lost)
    added = np.sqrt(np.asarray(wide["load_std"]) ** 2 - np.asarray(plain["load_std"]) ** 2)
    rel = added / np.asarray(wide["load"])
    np.testing.assert_allclose(rel[21:], rel[19], rtol=0.02)


def test_a_sigma_outside_zero_to_one_is_refused(small_model):
    with pytest.raises(ValueError, match="relative σ"):
        small_model.with_pressure_accuracy(1.5)
    data = small_model.to_dict()
    data["settings"]["tracking"]["pressure_std"] = 2.0
    with pytest.raises(ValueError, match="pressure_std"):
        CalibratedModel.from_dict(data)


def test_the_commands_take_it(tmp_path, drive, small_model_file):
    from smarttire import io

    path = tmp_path / "drive.parquet"
    io.write(drive, path)
    runner = CliRunner()
    outs = []
    for extra in ([], ["--pressure-accuracy", "4%"]):
        out = tmp_path / f"table{len(extra)}.csv"
        result = runner.invoke(main, ["estimate", str(path), "-m", str(small_model_file),
                                      "-o", str(out), *extra])
        assert result.exit_code == 0, result.output
        outs.append(pd.read_csv(out))
    assert (outs[1]["load_std"].iloc[10:] > outs[0]["load_std"].iloc[10:]).all()
    bad = runner.invoke(main, ["estimate", str(path), "-m", str(small_model_file),
                               "-o", str(tmp_path / "t.csv"), "--pressure-accuracy", "4x"])
    assert bad.exit_code == 2
    assert "--pressure-accuracy" in bad.output and "relative σ" in bad.output
    ev = runner.invoke(main, ["evaluate", str(path), "-m", str(small_model_file), "--json",
                              "--pressure-accuracy", "0.04"])
    assert ev.exit_code == 0, ev.output


def test_a_batch_takes_it_and_resumes_only_alike(tmp_path, drive, small_model_file):
    from smarttire import io

    fleet = tmp_path / "fleet"
    fleet.mkdir()
    io.write(drive, fleet / "car_fl.parquet")
    runner = CliRunner()
    args = ["batch", str(fleet), "-m", str(small_model_file), "-o", str(tmp_path / "out"),
            "--workers", "1"]
    plain = runner.invoke(main, args)
    assert plain.exit_code == 0, plain.output
    table = tmp_path / "out" / "revolutions.parquet"
    before = pd.read_parquet(table)["load_std"].to_numpy()
    # a resume with a σ does not reuse the table made without one
    wide = runner.invoke(main, [*args, "--resume", "--pressure-accuracy", "4%"])
    assert wide.exit_code == 0, wide.output
    assert "finished by an earlier batch" not in wide.output
    after = pd.read_parquet(table)["load_std"].to_numpy()
    assert (after[10:] > before[10:]).all()
    again = runner.invoke(main, [*args, "--resume", "--pressure-accuracy", "0.04"])
    assert again.exit_code == 0
    assert "finished by an earlier batch" in again.output


def test_the_stream_command_takes_it(small_model_file):
    rec = simulate_drive("straight", seed=43, duration=2.0)
    frames = np.column_stack([rec.time, rec.acc_radial, rec.acc_tangential, rec.acc_lateral,
                              rec.value("pressure")])
    text = "time,acc_radial,acc_tangential,acc_lateral,pressure\n" + "".join(
        ",".join(repr(float(x)) for x in row) + "\n" for row in frames)
    runner = CliRunner()
    stds = []
    for extra in ([], ["--pressure-accuracy", "4%"]):
        result = runner.invoke(main, ["stream", "-m", str(small_model_file), *extra],
                               input=text)
        assert result.exit_code == 0, result.output
        rows = [json.loads(line) for line in result.stdout.splitlines()
                if line.startswith("{") and '"revolution"' in line]
        stds.append(np.array([r["load_std"] for r in rows], dtype=float))
    assert stds[0].size >= 10 and stds[0].size == stds[1].size
    assert (stds[1][5:] > stds[0][5:]).all()
