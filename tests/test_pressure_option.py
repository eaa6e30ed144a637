"""One pressure parser for every command: units, the impossible refused, a bare
number said in the unit it is taken in; and ``--pressure`` on estimate,
evaluate and report for a recording without one.

Each test here failed before the fix it guards.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner, Result
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.cli import main
from smarttire.errors import DataError
from smarttire.pressure import PRESSURE_MAX, parse_pressure, pressure_note


def _invoke(*args: object, input: str | None = None) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args], input=input)


# -- the parser -----------------------------------------------------------------------


@pytest.mark.parametrize("text, kpa", [
    ("2.4bar", 240.0), ("2.4 bar", 240.0), ("2.4 BAR", 240.0), ("35psi", 241.3),
    ("35 psi", 241.3), ("240kPa", 240.0), ("240 kpa", 240.0), ("240", 240.0), ("2.4", 240.0),
    (" 2.2bar ", 220.0), ("1500kPa", 1500.0), ("1e2", 100.0),
])
def test_pressures_with_and_without_units(text, kpa):
    assert parse_pressure(text) == pytest.approx(kpa)


@pytest.mark.parametrize("text, why", [
    ("nan", "not a finite number"), ("inf", "not a finite number"),
    ("-inf", "not a finite number"), ("-5", "not above 0"), ("0", "not above 0"),
    ("-2bar", "not above 0"), ("2000kPa", "outside (0, 1500] kPa"),
    ("16bar", "outside (0, 1500] kPa"), ("25", "give the unit"), ("x", "not a number"),
    ("2.2 atm", "not a number"), ("", "not a number"),
])
def test_impossible_pressures_are_refused_with_the_range(text, why):
    with pytest.raises(DataError, match=f"^pressure .*{why.replace('(', '[(]')}"):
        parse_pressure(text)


@settings(max_examples=60, deadline=None)
@given(st.floats(min_value=100.0, max_value=PRESSURE_MAX))
def test_any_kpa_value_reads_back(kpa):
    assert parse_pressure(f"{kpa!r}kPa") == kpa
    assert parse_pressure(repr(kpa)) == kpa  # a bare number from 100 is kPa
    assert pressure_note(repr(kpa)) is None


@settings(max_examples=60, deadline=None)
@given(st.floats(min_value=0.01, max_value=10.0))
def test_a_bare_number_up_to_10_is_bar_and_said_so(bar):
    assert parse_pressure(repr(bar)) == parse_pressure(f"{bar!r}bar") == round(bar * 100, 1)
    note = pressure_note(repr(bar))
    assert note is not None and "bar" in note and "kPa" in note


@settings(max_examples=60, deadline=None)
@given(st.floats(min_value=10.0, max_value=100.0, exclude_min=True, exclude_max=True))
def test_a_bare_number_that_could_be_psi_needs_its_unit(value):
    with pytest.raises(DataError, match="give the unit"):
        parse_pressure(repr(value))
    assert parse_pressure(f"{value!r}psi") == round(value * 6.894757, 1)


def test_the_prior_keeps_its_plausible_range():
    from smarttire.prior import parse_pressure as prior_pressure

    assert prior_pressure("2.4bar") == 240.0
    with pytest.raises(DataError, match="plausible"):
        prior_pressure("9bar")  # a pressure, but not a passenger tyre's


# -- stream --pressure ----------------------------------------------------------------


@pytest.fixture(scope="module")
def drive():
    from smarttire.simulate import simulate_drive

    return simulate_drive("straight", seed=12, duration=2.0, speed=11.1)


@pytest.fixture(scope="module")
def frames_without_pressure(drive) -> str:
    rows = np.column_stack([drive.time, drive.acc_radial, drive.acc_tangential,
                            drive.acc_lateral])
    return "".join(",".join(repr(float(x)) for x in r) + "\n" for r in rows)


def _rows(result: Result) -> list[dict]:
    return [json.loads(line) for line in result.stdout.splitlines()]


@pytest.mark.parametrize("given_as", ["2.2", "2.2bar", "2.2 bar", "220kPa", "220", "31.9psi"])
def test_stream_pressure_takes_units_and_a_bare_bar(given_as, frames_without_pressure,
                                                    small_model_file):
    result = _invoke("stream", "-m", small_model_file, "--pressure", given_as,
                     input=frames_without_pressure)
    assert result.exit_code == 0, result.output
    rows = _rows(result)
    assert len(rows) >= 6
    assert all(r["pressure"] == pytest.approx(220.0, abs=0.1) for r in rows)
    # the true load is 5 kN (before, "2.2" was 2.2 kPa: about 930 N)
    assert np.median([r["load"] for r in rows]) == pytest.approx(5000.0, rel=0.05)
    told = "taken as 2.2 bar (220 kPa)" in result.stderr
    assert told == (given_as == "2.2")


@pytest.mark.parametrize("given_as, why", [("-5", "not above 0"), ("nan", "finite"),
                                           ("25", "give the unit"), ("5000kPa", "1500")])
def test_stream_refuses_an_impossible_pressure_as_bad_usage(given_as, why,
                                                            frames_without_pressure,
                                                            small_model_file):
    result = _invoke("stream", "-m", small_model_file, "--pressure", given_as,
                     input=frames_without_pressure)
    assert result.exit_code == 2
    assert "Invalid value for '--pressure'" in result.stderr and why in result.stderr
    assert result.stdout == ""


def test_stream_pressure_beside_a_pressure_column_is_said_not_used(drive, small_model_file):
    rows = np.column_stack([drive.time, drive.acc_radial, drive.acc_tangential,
                            drive.acc_lateral, np.full(drive.n_samples, 230.0)])
    text = "".join(",".join(repr(float(x)) for x in r) + "\n" for r in rows)
    result = _invoke("stream", "-m", small_model_file, "--pressure", "3bar", input=text)
    assert result.exit_code == 0, result.output
    assert "--pressure 300 kPa is not used: the frames carry a pressure" in result.stderr
    assert all(r["pressure"] == 230.0 for r in _rows(result))


# -- calibrate --prior --pressure, calibrate-in-service --pressure ---------------------


@pytest.mark.parametrize("given_as", ["2.4 bar", "35psi", "240kPa", "2.4"])
def test_calibrate_prior_pressure_takes_units(tmp_path, given_as):
    result = _invoke("calibrate", "--prior", "225/60R16", "--pressure", given_as,
                     "-o", tmp_path / "m.json")
    assert result.exit_code == 0, result.output
    prior = json.loads((tmp_path / "m.json").read_text())["campaign"]["prior"]
    assert prior["pressure"] == pytest.approx(240.0, abs=1.5)
    assert ("taken as 2.4 bar" in result.stderr) == (given_as == "2.4")


def test_calibrate_in_service_refuses_a_bad_pressure_as_bad_usage(tmp_path):
    paths = [tmp_path / f"{w}.csv" for w in ("FL", "FR", "RL", "RR")]
    result = _invoke("calibrate-in-service", *paths, "-o", tmp_path / "out", "--prior",
                     "225/60R16", "--pressure", "-1bar")
    assert result.exit_code == 2
    assert "Invalid value for '--pressure'" in result.stderr


# -- estimate, evaluate, report --pressure --------------------------------------------


@pytest.fixture(scope="module")
def no_pressure(drive, tmp_path_factory) -> tuple[Path, Path]:
    """The drive without its pressure, and the same drive with it as a constant."""
    from smarttire import Recording, write

    folder = tmp_path_factory.mktemp("no_pressure")
    channels = {k: v for k, v in drive.channels.items() if k != "pressure"}
    metadata = {k: v for k, v in drive.metadata.items() if k != "pressure"}
    without = write(Recording(channels, drive.sample_rate, metadata), folder / "without.csv")
    with_constant = write(Recording(channels, drive.sample_rate,
                                    {**metadata, "pressure": 220.0}), folder / "constant.csv")
    return without, with_constant


@pytest.mark.parametrize("in_memory", [False, True])
def test_estimate_pressure_is_the_constant_a_recording_lacks(tmp_path, no_pressure,
                                                             small_model_file, in_memory):
    from smarttire.io.tables import read_table

    without, with_constant = no_pressure
    extra = ["--in-memory"] if in_memory else []
    result = _invoke("estimate", without, "-m", small_model_file, "-o", tmp_path / "a.csv",
                     *extra)
    assert result.exit_code == 1 and "no 'pressure'" in result.stderr
    result = _invoke("estimate", without, "-m", small_model_file, "-o", tmp_path / "a.csv",
                     "--pressure", "2.2bar", *extra)
    assert result.exit_code == 0, result.output
    assert "warning" not in result.stderr
    result = _invoke("estimate", with_constant, "-m", small_model_file, "-o",
                     tmp_path / "b.csv", *extra)
    assert result.exit_code == 0, result.output
    a, b = read_table(tmp_path / "a.csv"), read_table(tmp_path / "b.csv")
    assert len(a) == len(b) >= 6
    for name in ("load", "load_std", "pressure", "slip_angle", "speed"):
        assert np.array_equal(a[name].to_numpy(float), b[name].to_numpy(float),
                              equal_nan=True), name


def test_estimate_pressure_on_a_recording_with_its_own_is_not_used(tmp_path, no_pressure,
                                                                   small_model_file):
    _, with_constant = no_pressure
    result = _invoke("estimate", with_constant, "-m", small_model_file, "-o",
                     tmp_path / "a.csv", "--pressure", "3bar")
    assert result.exit_code == 0, result.output
    assert ("--pressure 300 kPa is not used: the recording has the pressure constant "
            "220 kPa") in result.stderr


def test_estimate_refuses_an_impossible_pressure_as_bad_usage(tmp_path, no_pressure,
                                                             small_model_file):
    without, _ = no_pressure
    result = _invoke("estimate", without, "-m", small_model_file, "-o", tmp_path / "a.csv",
                     "--pressure", "-5")
    assert result.exit_code == 2 and "not above 0" in result.stderr
    assert not (tmp_path / "a.csv").exists()


def test_evaluate_pressure(no_pressure, small_model_file):
    without, with_constant = no_pressure
    assert _invoke("evaluate", without, "-m", small_model_file, "--json").exit_code == 1
    ours = _invoke("evaluate", without, "-m", small_model_file, "--json", "--pressure",
                   "220kPa")
    assert ours.exit_code == 0, ours.output
    theirs = _invoke("evaluate", with_constant, "-m", small_model_file, "--json")
    assert json.loads(ours.stdout) == json.loads(theirs.stdout)


def test_report_pressure(tmp_path, no_pressure, small_model_file, small_campaign):
    without, _ = no_pressure
    result = _invoke("report", without, "-m", small_model_file, "-o", tmp_path / "r.html")
    assert result.exit_code == 1 and "pressure" in result.stderr
    result = _invoke("report", without, "-m", small_model_file, "-o", tmp_path / "r.html",
                     "--pressure", "32psi")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "r.html").stat().st_size > 10_000
    result = _invoke("report", small_campaign, "-m", small_model_file, "-o",
                     tmp_path / "c.html", "--pressure", "2.2bar")
    assert result.exit_code == 2 and "--pressure" in result.stderr


def test_every_pressure_option_documents_the_one_rule():
    for command in ("stream", "estimate", "evaluate", "report", "calibrate",
                    "calibrate-in-service"):
        result = _invoke(command, "--help")
        text = " ".join(result.output.split())
        assert "a bare number is bar up to 10 and kPa from 100" in text, command
