"""The interactive figures (smarttire.report.interactive) and `smarttire plot`.

The browser test (tests/test_report_browser.py) opens the pages; these check
what goes into them.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.cli import main
from smarttire.recording import Recording
from smarttire.report.interactive import (
    distance_rolled,
    figure_interactive,
    has_labels,
    interactive_html,
    label_columns,
)


def table_of(n: int = 20, speed: float = 10.0, **extra) -> pd.DataFrame:
    time = np.arange(n) * 0.2 + 0.1
    table = pd.DataFrame({
        "revolution": np.arange(n), "time": time, "period": np.full(n, 0.2),
        "speed": np.full(n, speed), "load": np.linspace(4000.0, 6000.0, n),
        "load_std": np.full(n, 50.0), "slip_angle": np.zeros(n),
        "tread_depth": np.full(n, np.nan), "contact_length": np.full(n, 0.12),
        "flags": [""] * n,
    })
    for name, values in extra.items():
        table[name] = values
    return table


def test_distance_at_constant_speed_is_speed_times_time():
    table = table_of(speed=12.5)
    np.testing.assert_allclose(distance_rolled(table), 12.5 * (table["time"] - 0.1),
                               atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 80.0), min_size=2, max_size=60))
def test_distance_is_the_trapezoid_of_the_speed(speeds):
    v = np.array(speeds)
    table = table_of(len(v), speed=0.0).assign(speed=v)
    t = table["time"].to_numpy()
    expected = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    np.testing.assert_allclose(distance_rolled(table), expected, rtol=1e-12, atol=1e-12)
    assert np.all(np.diff(distance_rolled(table)) >= 0)


def test_distance_falls_back_on_the_period_speed_and_needs_one():
    table = table_of(speed=np.nan).assign(speed_from_period=8.0)
    np.testing.assert_allclose(distance_rolled(table)[-1], 8.0 * 0.2 * 19)
    bare = table_of(speed=np.nan)
    assert distance_rolled(bare) is None
    with pytest.raises(ValueError, match="no speed"):
        figure_interactive(bare, "distance")
    with pytest.raises(ValueError, match="'time' or 'distance'"):
        figure_interactive(bare, "revolution")


def test_label_columns_are_the_means_over_each_revolution():
    rate = 1000.0
    time = np.arange(0, 4.0, 1 / rate)
    rec = Recording({"time": time, "acc_radial": np.zeros_like(time),
                     "acc_tangential": np.zeros_like(time), "load": 1000.0 * time},
                    rate, {"tread_depth": 7.5})
    table = table_of(18)
    labels = label_columns(rec, table)
    assert list(labels.columns) == ["true_load", "true_tread_depth"]
    # a ramp's mean over [t - T/2, t + T/2] is its value at t (samples at both ends)
    np.testing.assert_allclose(labels["true_load"], 1000.0 * table["time"], atol=0.6)
    np.testing.assert_allclose(labels["true_tread_depth"], 7.5)
    late = table.assign(time=table["time"] + 100.0)  # no sample in the revolution
    assert label_columns(rec, late)["true_load"].isna().all()


def test_figure_draws_bands_flags_and_labels_only_when_there():
    flags = [""] * 20
    flags[3] = "outlier_load"
    table = table_of(flags=flags)
    fig = figure_interactive(table, "time", "drive")
    names = [trace.name for trace in fig.data]
    assert "load (tracked) ±2σ" in names and "flagged" in names
    assert "load label" not in names
    assert "against the labels" not in fig.layout.title.text
    band = next(t for t in fig.data if t.name == "load (tracked) ±2σ")
    np.testing.assert_allclose(band.y, (table["load"] - 100.0) * 1e-3)  # 2σ, in kN
    marks = [t for t in fig.data if t.name == "flagged"]
    assert all(list(m.customdata[:, 1]) == ["outlier_load"] for m in marks)
    assert not has_labels(table)
    labelled = table.assign(true_load=5000.0)
    fig = figure_interactive(labelled, "distance", "drive")
    assert "against the labels, against distance" in fig.layout.title.text
    assert "load label" in [trace.name for trace in fig.data]
    # a table without estimates (every column NaN) says so, not an empty page
    empty = table.assign(load=np.nan, load_std=np.nan, slip_angle=np.nan, speed=np.nan,
                         contact_length=np.nan)
    fig = figure_interactive(empty, "time")
    assert "no estimate" in fig.layout.annotations[0].text


def test_page_embeds_plotly_once_and_names_what_it_cannot_draw():
    text = interactive_html(table_of(speed=np.nan), "<b>x")
    assert text.count("<script") >= 2 and "src=" not in text.split("<body>")[1][:2000]
    assert text.count("Plotly.newPlot") == 1  # against time; no speed, no distance
    assert "no speed" in text
    assert "<b>x" not in text


# -- the command ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def drive_and_table(tmp_path_factory, small_model_file):
    from smarttire.io import write
    from smarttire.simulate import simulate_drive

    folder = tmp_path_factory.mktemp("plot")
    drive = folder / "drive.parquet"
    write(simulate_drive("straight", seed=4, duration=3.0), drive)
    table = folder / "table.csv"
    res = CliRunner().invoke(main, ["estimate", str(drive), "-m", str(small_model_file),
                                    "-o", str(table)])
    assert res.exit_code == 0, res.output
    return drive, table


def test_cli_plot_with_and_without_the_recording(tmp_path, drive_and_table):
    drive, table = drive_and_table
    runner = CliRunner()
    out = tmp_path / "p.html"
    res = runner.invoke(main, ["plot", str(table), str(drive), "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert res.output == f"wrote {out}\n"
    text = out.read_text(encoding="utf-8")
    assert "against the labels, against time" in text and "load label" in text
    res = runner.invoke(main, ["plot", str(table), "-o", str(out)])
    assert res.exit_code == 0, res.output
    text = out.read_text(encoding="utf-8")
    assert "against the labels" not in text and "Estimates per revolution, against" in text


@pytest.mark.parametrize("case", ["folder", "missing", "recording", "empty", "garbage"])
def test_cli_plot_bad_table_is_one_line(tmp_path, drive_and_table, case):
    drive, _ = drive_and_table
    path = {"folder": tmp_path, "missing": tmp_path / "none.parquet", "recording": drive,
            "empty": tmp_path / "empty.csv", "garbage": tmp_path / "g.parquet"}[case]
    (tmp_path / "empty.csv").write_text("")
    (tmp_path / "g.parquet").write_text("not parquet")
    res = CliRunner().invoke(main, ["plot", str(path), "-o", str(tmp_path / "p.html")])
    assert res.exit_code == 1, res.output
    assert res.output.startswith(f"smarttire: error: {path}: ")
    assert res.output.count("\n") == 1
    assert {"folder": "is a folder", "missing": "no such file",
            "recording": "is a recording", "empty": "empty",
            "garbage": "cannot be read"}[case] in res.output
    assert not (tmp_path / "p.html").exists()


def test_cli_plot_refuses_another_extension(tmp_path, drive_and_table):
    _, table = drive_and_table
    res = CliRunner().invoke(main, ["plot", str(table), "-o", str(tmp_path / "p.png")])
    assert res.exit_code == 2 and ".html" in res.output
