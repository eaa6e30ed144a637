"""What a new user reads: true reasons, a prior described as a prior, progress, numbers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from smarttire import progress as P
from smarttire.cli import main
from smarttire.cli.common import format_model
from smarttire.compare import Comparison
from smarttire.estimators.model import CalibratedModel
from smarttire.pipeline import model_origin, origin_lines, world_lines
from smarttire.prior import prior_model


@pytest.fixture(scope="module")
def one_drive(tmp_path_factory):
    """One recording at one condition: a campaign cross-validation cannot split."""
    from smarttire.io import write
    from smarttire.simulate import simulate_drive

    folder = tmp_path_factory.mktemp("one")
    write(simulate_drive("straight", seed=3, duration=4.0), folder / "one.parquet")
    write(simulate_drive("load-steps", seed=4, duration=3.0), folder / "drive.parquet")
    return folder


@pytest.fixture(scope="module")
def prior():
    return prior_model("225/60R16", 240.0)


# -- the one-condition reason ----------------------------------------------------------


def test_a_one_condition_model_says_why_it_has_no_noise_prior(one_drive, tmp_path):
    model = tmp_path / "dm.json"
    made = CliRunner().invoke(main, ["calibrate", str(one_drive / "one.parquet"), "-o",
                                     str(model)])
    assert made.exit_code == 0, made.output
    assert "cross-validation: not run" in made.stdout
    assert "1 recording," in made.stdout  # not "1 recordings"
    done = CliRunner().invoke(main, ["evaluate", str(one_drive / "drive.parquet"), "-m",
                                     str(model)])
    assert done.exit_code == 0, done.output
    assert "fewer than two distinct conditions" in done.stderr
    assert "could not cross-validate" in done.stderr
    assert "calibrated before" not in done.stderr
    assert "rebuild it" not in done.stderr


def test_an_old_model_without_a_noise_prior_is_told_to_rebuild(small_model):
    tracking = small_model.tracking
    old = replace(small_model, tracking=replace(
        tracking, load=replace(tracking.load, measurement_noise=None)))
    lines = world_lines(10000.0, {}, old, {})
    assert any("calibrated before the cross-validation set one" in line for line in lines)


# -- a prior is a prior --------------------------------------------------------------


def test_info_describes_a_prior_as_a_prior(prior):
    assert model_origin(prior) == "prior"
    text = format_model(prior)
    assert "campaign: 0 recordings" not in text
    assert "held-out campaign conditions" not in text
    assert "size prior for 225/60R16 at 240 kPa: no campaign of this tyre" in text
    assert "held-out worlds" in text
    assert "predicted grid: n counts its points" in text
    assert "speed: 11.1–27.8 m/s" in text
    assert "load: 3600–6700 N" in text


def test_a_prior_drive_out_of_range_is_told_of_the_priors_grid(prior):
    lines = world_lines(10000.0, {}, prior, {"speed": (5.0, 40.0)})
    speed = next(line for line in lines if line.startswith("speed"))
    assert "campaign's" not in speed
    assert "size prior's grid" in speed and "11.1–27.8 m/s" in speed and "5–40 m/s" in speed


def test_a_campaign_drive_out_of_range_reads_in_units(small_model):
    lines = world_lines(10000.0, {}, small_model, {"speed": (5.0, 40.0)})
    speed = next(line for line in lines if line.startswith("speed"))
    assert speed == "speed 5–40 m/s leaves the campaign's 11.1–27.8 m/s"


def test_an_in_service_model_says_it_was_refined(prior):
    refined = CalibratedModel.from_dict(prior.to_dict())
    refined.campaign = {**refined.campaign, "in_service": {
        "wheel": "FL", "gain": 1.03, "gain_std": 0.01, "offset": -40.0, "offset_std": 5.0,
        "moved": 2.0, "load_error_before": 8.5, "load_error_after": 2.1,
        "load_bias_before": 0.09, "load_bias_after": 0.02, "duration": 600.0}}
    lines = origin_lines(refined)
    assert lines[0].startswith("size prior for 225/60R16")
    assert "refined in service (calibrate-in-service) on wheel FL over 600 s" in lines[1]
    assert "8.50 % before, 2.10 % after" in lines[1]
    assert "refined in service" in format_model(refined)


def test_the_report_of_a_prior_model_describes_the_prior(prior):
    from smarttire.report import model_section, render_html

    html = render_html("t", [model_section(prior)])
    assert "no campaign of this tyre" in html
    assert "campaign: 0 recordings" not in html
    assert "size prior&#x27;s grid" in html or "size prior's grid" in html


# -- progress ------------------------------------------------------------------------


def test_calibrate_shows_each_stage_on_a_terminal(tmp_path, monkeypatch, small_campaign):
    args = ["calibrate", str(small_campaign), "-o", str(tmp_path / "m.json")]
    piped = CliRunner().invoke(main, args)
    assert piped.exit_code == 0, piped.output
    assert "|" not in piped.stderr and "\r" not in piped.stderr
    monkeypatch.setattr(P, "on_terminal", lambda: True)
    shown = CliRunner().invoke(main, args)
    assert shown.exit_code == 0, shown.output
    for stage in ("front end", "fitting", "cross-validation"):
        assert f"calibrate ({stage})" in shown.stderr
    # every fold of the cross-validation counted (tqdm may clear before drawing 5/5)
    assert "/5 [" in shown.stderr


def test_report_shows_its_steps_on_a_terminal(tmp_path, monkeypatch, one_drive,
                                              small_model_file):
    args = ["report", str(one_drive / "drive.parquet"), "-m", str(small_model_file), "-o",
            str(tmp_path / "r.html")]
    piped = CliRunner().invoke(main, args)
    assert piped.exit_code == 0, piped.output
    assert "|" not in piped.stderr
    monkeypatch.setattr(P, "on_terminal", lambda: True)
    shown = CliRunner().invoke(main, args)
    assert shown.exit_code == 0, shown.output
    for step in ("estimate", "Figure 4", "Figure 11", "write"):
        assert f"report ({step})" in shown.stderr
    assert (tmp_path / "r.html").stat().st_size > 0


def test_staged_names_the_step_of_the_projects_bars_only():
    bar = P.progress_factory("calibrate", enabled=False)
    assert list(P.staged(bar, "fitting")([1, 2], 2)) == [1, 2]

    def plain(items, total):
        return items

    assert P.staged(plain, "fitting") is plain
    assert P.staged(None, "fitting") is None


# -- numbers -------------------------------------------------------------------------


def test_evaluate_never_prints_minus_zero(one_drive, small_model_file):
    from smarttire.cli.estimate import format_evaluation
    from smarttire.pipeline import Evaluation

    small = Evaluation({"slip_angle": {"error_rms": 0.0123, "error_max": 0.0301,
                                       "error_mean": -0.0001, "n": 50}}, pd.DataFrame())
    text = format_evaluation(small)
    assert "-0.000 " not in text and "-0.000100" in text
    assert "0.0123" in text and "0.0301" in text  # three significant figures each
    done = CliRunner().invoke(main, ["evaluate", str(one_drive / "drive.parquet"), "-m",
                                     str(small_model_file)])
    assert done.exit_code == 0, done.output
    cells = [line.split()[2] for line in done.stdout.splitlines()[1:] if line.strip()]
    assert not [c for c in cells if c.startswith("-") and not c.strip("-0.")]


def test_compare_shows_a_cost_below_a_microsecond():
    summary = pd.DataFrame([{"method": "m", "source": "s", "quantity": "load", "unit": "%",
                             "error_mean": 20.0, "error_max": 8.514, "convergence": 3.0,
                             "coverage": 1.0, "cv_error": np.nan, "chosen": True,
                             "cost": 0.21}])
    text = Comparison(pd.DataFrame(), summary).format()
    row = text.splitlines()[1]
    assert "0.21" in row and " 0 " not in row
    assert "20.0 %" in row and "8.51 %" in row  # the same significant figures


def test_campaign_ranges_read_with_units_and_plurals(small_model):
    text = format_model(small_model)
    assert "speed: 11.1–27.8 m/s" in text and "11.1111" not in text
    assert "campaign: 15 recordings" in text
    one = CalibratedModel.from_dict(small_model.to_dict())
    one.campaign = {**one.campaign, "n_recordings": 1}
    assert "campaign: 1 recording," in format_model(one)


def test_out_of_range_flags_under_a_prior_name_its_grid(prior, small_model):
    from smarttire.pipeline import flag_line

    counts = {"out_of_range": 9}
    under_prior = flag_line(counts, 10, {}, lambda: 0.0, prior)
    assert under_prior is not None and "size prior's grid" in under_prior
    assert "campaign" not in under_prior
    under_campaign = flag_line(counts, 10, {}, lambda: 0.0, small_model)
    assert under_campaign is not None and "what the campaign saw" in under_campaign
