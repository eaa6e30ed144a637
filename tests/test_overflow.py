"""Absurd numbers in a recording (a speed sample of 1e100, an infinity): the
revolution is flagged ``out_of_range`` with NaN estimates, the trackers take
nothing from it, and every command exits 0 with the other revolutions as
they were; the trackers themselves never overflow."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smarttire.cli import main
from smarttire.estimators.multiple_model import MultipleModelTracker, make_tracker
from smarttire.estimators.runner import ModelRunner
from smarttire.features import front_end
from smarttire.flags import FLAG_OUT_OF_RANGE
from smarttire.io import read, write
from smarttire.pipeline import calibrate, estimate
from smarttire.simulate import simulate_drive

#: The per-revolution estimates an absurd revolution gives as NaN.
ESTIMATES = ("load", "load_std", "load_revolution", "load_revolution_std",
             "load_contact_length", "slip_angle", "tread_depth")


def _with_speed(recording, index: int, value: float):
    speed = recording.value("speed").copy()
    speed[index] = value
    return recording.with_channels("one absurd speed sample", speed=speed)


@pytest.fixture(scope="module")
def drives(tmp_path_factory):
    """A drive, and the same drive with one speed sample of 1e100 in its middle."""
    folder = tmp_path_factory.mktemp("overflow")
    rec = simulate_drive("straight", seed=7, duration=2.5, speed=11.1)
    write(rec, folder / "good.parquet")
    write(_with_speed(rec, rec.n_samples // 2, 1e100), folder / "bad.parquet")
    return folder


def _table(path) -> pd.DataFrame:
    return pd.read_csv(path, comment="#", keep_default_na=False, na_values=[""])


def _bad_revolution(good: pd.DataFrame, bad: pd.DataFrame) -> int:
    flagged = [k for k, f in enumerate(bad["flags"]) if FLAG_OUT_OF_RANGE in str(f)]
    assert len(flagged) == 1, bad["flags"].tolist()
    assert not any(FLAG_OUT_OF_RANGE in str(f) for f in good["flags"])
    return flagged[0]


def _check_tables(good: pd.DataFrame, bad: pd.DataFrame) -> None:
    """The flagged revolution has NaN estimates and speed; the others are
    finite: equal before it, within 1 % of the load after it (the tracker
    misses one measurement)."""
    assert len(good) == len(bad) > 5
    k = _bad_revolution(good, bad)
    for name in (*ESTIMATES, "speed", "contact_length"):
        assert math.isnan(bad[name].iloc[k]), name
    others = bad.drop(index=k)
    for name in ("load", "load_std", "slip_angle", "tread_depth", "speed"):
        assert np.isfinite(others[name].to_numpy(float)).all(), name
    before = slice(0, k)
    for name in ("load", "load_std", "slip_angle", "tread_depth"):
        assert np.array_equal(good[name].iloc[before].to_numpy(float),
                              bad[name].iloc[before].to_numpy(float)), name
    after = good.index > k
    np.testing.assert_allclose(bad["load"][after], good["load"][after], rtol=0.01)
    np.testing.assert_array_equal(bad["slip_angle"][after], good["slip_angle"][after])


def test_estimate_flags_the_revolution_and_exits_0(drives, small_model_file):
    for name in ("good", "bad"):
        res = CliRunner().invoke(main, ["estimate", str(drives / f"{name}.parquet"), "-m",
                                        str(small_model_file), "-o",
                                        str(drives / f"{name}.csv")])
        assert res.exit_code == 0, res.output
        assert res.exception is None or isinstance(res.exception, SystemExit)
    _check_tables(_table(drives / "good.csv"), _table(drives / "bad.csv"))


def _estimate(path, model, out, *extra) -> pd.DataFrame:
    res = CliRunner().invoke(main, ["estimate", str(path), "-m", str(model), "-o", str(out),
                                    *extra])
    assert res.exit_code == 0, res.output
    assert res.exception is None or isinstance(res.exception, SystemExit)
    return _table(out)


def test_estimate_in_memory_gives_the_same_table(drives, small_model_file, tmp_path):
    """Read whole (``--in-memory``) or in blocks, the same flagged table."""
    whole = _estimate(drives / "bad.parquet", small_model_file, tmp_path / "whole.csv",
                      "--in-memory")
    blocks = _estimate(drives / "bad.parquet", small_model_file, tmp_path / "blocks.csv")
    good = _estimate(drives / "good.parquet", small_model_file, tmp_path / "good.csv",
                     "--in-memory")
    _check_tables(good, whole)
    pd.testing.assert_frame_equal(whole, blocks)


def test_evaluate_exits_0_with_finite_errors(drives, small_model_file):
    res = CliRunner().invoke(main, ["evaluate", str(drives / "bad.parquet"), "-m",
                                    str(small_model_file), "--json"])
    assert res.exit_code == 0, res.output
    assert "Traceback" not in res.output
    summary = json.loads(res.output[res.output.index("{"):])
    assert math.isfinite(summary["load"]["error_mean"])


def test_report_exits_0_and_writes_the_report(drives, small_model_file, tmp_path):
    out = tmp_path / "report.html"
    res = CliRunner().invoke(main, ["report", str(drives / "bad.parquet"), "-m",
                                    str(small_model_file), "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert res.exception is None or isinstance(res.exception, SystemExit)
    assert out.stat().st_size > 10_000


def test_batch_gives_the_flagged_table_and_no_error_row(drives, small_model_file, tmp_path):
    res = CliRunner().invoke(main, ["batch", str(drives / "good.parquet"),
                                    str(drives / "bad.parquet"), "-m", str(small_model_file),
                                    "-o", str(tmp_path / "out"), "--workers", "1"])
    assert res.exit_code == 0, res.output
    index = pd.read_csv(tmp_path / "out" / "batch.csv")
    assert list(index["status"]) == ["ok", "ok"], index.to_dict("records")
    tables = {name: pd.read_parquet(index["table"].iloc[k])
              for k, name in enumerate(("good", "bad"))}
    _check_tables(tables["good"], tables["bad"])


def test_calibrate_leaves_the_absurd_revolution_out(small_campaign):
    """One speed sample of 1e100 in a campaign file: calibrate fits without it
    (no overflow anywhere: a RuntimeWarning in smarttire fails the test) and the
    model's speed range is the campaign's."""
    files = sorted(small_campaign.glob("*.parquet"))[:6]
    recordings = [read(f) for f in files]
    victim = recordings[2]
    recordings[2] = _with_speed(victim, victim.n_samples // 2, 1e100)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        model = calibrate(recordings, methods="deflection_rls,lateral_mlr")
        clean = calibrate([read(f) for f in files], methods="deflection_rls,lateral_mlr")
    lo, hi = model.campaign["range"]["speed"]
    assert (lo, hi) == tuple(clean.campaign["range"]["speed"])
    assert model.campaign["n_revolutions"] == clean.campaign["n_revolutions"]
    assert model.campaign["n_clean_revolutions"] == clean.campaign["n_clean_revolutions"] - 1
    fit, ref = model.methods["deflection_rls"], clean.methods["deflection_rls"]
    assert fit.residual_std_ == pytest.approx(ref.residual_std_, rel=0.05)


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(value=st.one_of(st.floats(1e7, 1e308), st.sampled_from([math.inf, -math.inf, -1e200])),
       where=st.floats(0.2, 0.8))
def test_any_absurd_speed_is_one_flagged_revolution(small_model, value, where):
    """One sample that makes its revolution's mean speed over any tyre's
    (1000 m/s: one sample of 10⁷ among about 2000), or infinite."""
    rec = simulate_drive("straight", seed=7, duration=1.5, speed=11.1)
    good = estimate(rec, small_model).table
    bad = estimate(_with_speed(rec, int(where * rec.n_samples), value), small_model).table
    k = _bad_revolution(good, bad)
    assert np.isnan(bad[list(ESTIMATES)].iloc[k].to_numpy(float)).all()
    assert np.isfinite(bad["load"].drop(index=k).to_numpy(float)).all()


def test_an_absurd_measurement_updates_no_tracker(small_model, small_campaign):
    """A feature of 1e100 (a measurement that overflows, from inputs that came
    past the front end): the revolution is flagged with NaN estimates, and the
    trackers end as they do when that revolution is unsound (a gap: predicted
    over, nothing taken from it)."""
    rec = simulate_drive("straight", seed=8, duration=2.0, speed=11.1)
    data = front_end(rec, small_model.features, small_model.window,
                     small_model.rolling_circumference)
    k = len(data) // 2
    huge = data.column("radial_deflection").copy()
    huge[k] = 1e100
    flags = data.flags()
    flags[k] = "gap"
    runner, reference = ModelRunner(small_model), ModelRunner(small_model)
    out = runner.process(data.with_columns(radial_deflection=huge))
    ref = reference.process(data.with_columns(flags=flags))
    assert out["flags"][k] == FLAG_OUT_OF_RANGE
    for name in ESTIMATES:
        assert math.isnan(out[name][k]), name
    others = np.arange(len(data)) != k
    assert np.isfinite(out["load"][others]).all()
    np.testing.assert_array_equal(out["load"][others], ref["load"][others])
    assert runner.get_state() == reference.get_state()


@pytest.mark.parametrize("z", [1e200, -1e300, 1.7e308, 1e160])
def test_the_multiple_model_tracker_takes_a_huge_measurement_as_none(small_model, z):
    """A measurement too large for the step's squares is predicted over, as a
    missing one is: the same state, no OverflowError."""
    a, b = make_tracker(small_model.tracking.load), make_tracker(small_model.tracking.load)
    assert isinstance(a, MultipleModelTracker)
    rng = np.random.default_rng(0)
    for v in 5000.0 + 50.0 * rng.standard_normal(30):
        a.update(v, 0.1)
        b.update(v, 0.1)
    step = a.update(z, 0.1)
    reference = b.update(math.nan, 0.1)
    assert step == reference
    assert a.get_state() == b.get_state()


def test_the_multiple_model_tracker_survives_a_long_stop_after_one_model_took_all():
    """A measurement far from the slow models leaves (nearly) all the
    probability on the fastest; a revolution hours later (the chain mixed
    through: stay = 0) divided by a predicted probability that cancelled to
    nothing. Swept over the distance: some leave the slow ones 1e-100."""
    from smarttire.estimators.tracking import TrackerSettings

    for m in (4, 3):  # the unrolled step and the general one
        noises = (25.0, 800.0, 24000.0, 770000.0)[:m]
        for i in range(200):
            tracker = make_tracker(TrackerSettings(process_noise=1e4, process_noises=noises,
                                                   measurement_noise=500.0, gate=math.inf))
            for v in (5000.0, 5010.0, 4990.0, 5005.0, 4995.0, 5000.0):
                tracker.update(v, 0.1)
            tracker.update(5000.0 + 300.0 * 1.02**i, 0.1)
            step = tracker.update(5000.0, 1e4)  # three hours later
            assert math.isfinite(step.value) and math.isfinite(step.std), (m, i)
            assert all(math.isfinite(x) for x in tracker._x), (m, i)


@pytest.mark.parametrize("tracker", ["load", "tread_depth"])
def test_a_model_file_with_an_initial_std_is_refused_in_one_line(small_model_file, tmp_path,
                                                                 tracker):
    """A tracker's ``initial_std`` needs an initial value that no model file
    gives: found by the fuzzer as a ValueError escaping ``estimate``; now the
    model file is refused, by name."""
    model = json.loads(small_model_file.read_text())
    model["settings"]["tracking"][tracker]["initial_std"] = 1.0
    if tracker == "load":  # the single-model tracker (the multiple-model ignores it)
        model["settings"]["tracking"]["load"]["process_noises"] = []
    path = tmp_path / "m.json"
    path.write_text(json.dumps(model))
    rec = tmp_path / "r.parquet"
    write(simulate_drive("straight", seed=9, duration=1.0), rec)
    res = CliRunner().invoke(main, ["estimate", str(rec), "-m", str(path), "-o",
                                    str(tmp_path / "t.csv")])
    assert res.exit_code == 1, res.output
    assert res.output.startswith(f"smarttire: error: {path}: "), res.output
    assert f"{tracker}.initial_std" in res.output and res.output.count("\n") == 1


def test_a_tread_method_range_below_the_trackers_bound_is_no_valueerror(small_model_file,
                                                                        tmp_path):
    """A model file whose tread depth method's range lies below 0 mm (the
    tracker's lower bound) once made the tracker's bounds cross (a ValueError
    from ``estimate``); the tracker now keeps its own bounds."""
    model = json.loads(small_model_file.read_text())
    name = model["chosen"]["tread_depth"]
    model["methods"][name]["fitted"]["range"] = [-5.0, -1.0]
    path = tmp_path / "m.json"
    path.write_text(json.dumps(model))
    rec = tmp_path / "r.parquet"
    write(simulate_drive("straight", seed=9, duration=1.5), rec)
    res = CliRunner().invoke(main, ["estimate", str(rec), "-m", str(path), "-o",
                                    str(tmp_path / "t.csv")])
    assert res.exit_code == 0, res.output
    table = _table(tmp_path / "t.csv")
    assert np.isfinite(table["load"]).all()
    assert (table["tread_depth"].dropna() >= 0.0).all()
