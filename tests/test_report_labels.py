"""What the report's tables and figures say: a unit on every number, legends from the model."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import pytest
from hypothesis import given
from hypothesis import strategies as st
from matplotlib.figure import Figure

from smarttire import report as R
from smarttire.pipeline import evaluate
from smarttire.report.legends import (
    COEFFICIENT_UNITS,
    error_unit,
    estimate_legends,
    short_source,
)
from smarttire.simulate import simulate_drive
from smarttire.units import interval, significant

#: A legend text the report drew before its legends came from the model.
FIXED_TEXTS = ("RLS", "MLR", "deflection + RLS", "contact length + RLS", "estimate (MLR)")


@pytest.fixture(scope="module")
def drive():
    return simulate_drive("load-steps", seed=11, duration=6.0)


@pytest.fixture(scope="module")
def evaluation(drive, small_model):
    return evaluate(drive, small_model)


def legend_texts(fig: Figure) -> list[str]:
    out = []
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is not None:
            out += [t.get_text() for t in legend.get_texts()]
    return out


def tables(html: str) -> list[tuple[list[str], list[list[str]]]]:
    """(header, rows) of every table of an HTML document, cells as text."""
    out = []
    for body in re.findall(r"<table>(.*?)</table>", html, flags=re.S):
        head = re.findall(r"<th>(.*?)</th>", body)
        rows = [re.findall(r"<td>(.*?)</td>", row) for row in
                re.findall(r"<tr>(.*?)</tr>", body.split("</thead>")[-1])]
        out.append((head, rows))
    return out


# -- units ---------------------------------------------------------------------------


def test_error_table_gives_each_metric_its_unit(evaluation):
    table = R.error_table(evaluation.summary)
    units = {(q, m): u for q, m, u in table[["quantity", "metric", "unit"]].itertuples(
        index=False)}
    # the coverages are shares of revolutions: a fraction, not a percentage
    assert units[("load", "coverage_1sigma")] == "–"
    assert units[("load", "coverage_2sigma")] == "–"
    assert units[("load", "error_mean")] == "%"
    assert units[("load", "convergence")] == "rev"
    assert units[("slip_angle", "error_rms")] == "deg"
    assert units[("tread_depth", "error_rms")] == "mm"
    # the same units as `smarttire evaluate` prints (which writes a share as "-")
    for quantity, metric, unit, _ in evaluation.rows():
        if metric != "n":
            assert units[(quantity, metric)] == ("–" if unit == "-" else unit)


def test_error_values_never_read_minus_zero(evaluation):
    summary = {"slip_angle": {"error_mean": -1e-5, "error_rms": -0.0, "n": 3}}
    values = list(R.error_table(summary)["value"])
    assert all(not re.fullmatch(r"-0(\.0*)?", v) for v in values), values
    assert values[0] == "-1.00e-05" or float(values[0]) == pytest.approx(-1e-5)


def test_every_number_of_the_recording_report_has_its_unit(evaluation, drive, small_model,
                                                            tmp_path):
    sections = R.recording_sections(drive, small_model, "drive", evaluation=evaluation)
    sections.append(R.model_section(small_model))
    html = R.render_html("t", sections)
    found = {tuple(head): rows for head, rows in tables(html)}
    errors = found[("quantity", "metric", "value", "unit")]
    assert not [r for r in errors if r[1].startswith("coverage") and r[3] == "%"]
    assert all(r[3] for r in errors)
    ranges = found[("quantity", "range", "unit")]
    unit_of = {r[0]: r[2] for r in ranges}
    assert unit_of["load"] == "N" and unit_of["pressure"] == "kPa"
    assert unit_of["speed"] == "m/s" and unit_of["slip_angle"] == "deg"
    assert all(r[2] for r in ranges)
    coefficients = found[("term", "value", "unit")]
    assert {r[0]: r[2] for r in coefficients}["p10"] == "m/N"
    assert all(r[2] == COEFFICIENT_UNITS[r[0]] for r in coefficients)
    flags_heads = [h for h in found if h and h[0] == "flag"]
    for head in flags_heads:
        assert "first [s]" in head and "last [s]" in head
    selection = found[("quantity", "method", "CV error mean", "CV error p95", "unit",
                       "held out", "chosen for")]
    assert all(r[4] in ("%", "deg", "mm") for r in selection)


def test_selection_errors_read_with_the_same_significant_figures(small_model):
    html = R.render_html("t", [R.model_section(small_model)])
    _, rows = next(t for t in tables(html) if "CV error mean" in t[0])
    for row in rows:
        for cell in row[2:4]:
            if cell != "–":
                digits = cell.lstrip("-").replace(".", "").lstrip("0")
                assert len(digits) >= 3 or "." not in cell, cell


# -- legends -------------------------------------------------------------------------


def other_load_method(model) -> str:
    chosen = model.chosen["load"]
    return next(n for n, m in model.methods.items()
                if m.quantity == "load" and n != chosen and m.depends_on is None)


def test_legends_follow_the_models_choice(evaluation, small_model):
    other = other_load_method(small_model)
    second = replace(small_model, chosen={**small_model.chosen, "load": other})
    a = legend_texts(R.figure_estimates(evaluation.table, "x", model=small_model))
    b = legend_texts(R.figure_estimates(evaluation.table, "x", model=second))
    assert a != b
    load_a = next(t for t in a if t.startswith(small_model.chosen["load"]))
    load_b = next(t for t in b if t.startswith(other))
    source = short_source(small_model.methods[other].source)
    assert source and source in load_b
    assert "multiple-model Kalman filter" in load_a  # calibrate's load tracker
    slip = small_model.chosen["slip_angle"]
    assert any(t.startswith(slip) for t in a)
    for text in a + b:
        assert text not in FIXED_TEXTS and "RLS" not in text and "(MLR)" not in text


def test_figure_11_names_the_method_that_ran_and_its_tracker(evaluation, small_model):
    other = other_load_method(small_model)
    fig = R.figure_rls(evaluation.table, "x", model=small_model)
    texts = legend_texts(fig)
    assert any(t.startswith(f"{small_model.chosen['load']}, tracked") for t in texts)
    assert "multiple-model Kalman filter" in fig.axes[0].get_title()
    overridden = R.figure_rls(evaluation.table, "x", model=small_model,
                              chosen={"load": other})
    assert any(t.startswith(f"{other}, tracked") for t in legend_texts(overridden))
    assert other in overridden.axes[0].get_title()
    assert not any("RLS" in t for t in texts + legend_texts(overridden))


def test_without_a_model_the_legends_name_no_method(evaluation, small_model):
    texts = legend_texts(R.figure_estimates(evaluation.table, "x"))
    texts += legend_texts(R.figure_rls(evaluation.table, "x"))
    for name in small_model.methods:
        assert not any(name in t for t in texts)
    assert "load, tracked" in texts


def test_the_single_tracker_is_named_for_a_model_without_the_bank(small_model):
    single = replace(small_model, tracking=replace(
        small_model.tracking, load=replace(small_model.tracking.load, process_noises=())))
    assert "adaptive Kalman filter" in estimate_legends(single)["load"]
    assert "multiple-model" not in estimate_legends(single)["load"]


def test_the_reports_interactive_figures_name_the_methods(evaluation, drive, small_model):
    sections = R.recording_sections(drive, small_model, "drive", evaluation=evaluation,
                                    signal=False)
    html = R.render_html("t", sections)
    assert small_model.chosen["load"] + " (" in html
    assert "Figure 11: " + small_model.chosen["load"] in html


# -- numbers -------------------------------------------------------------------------


def test_error_unit_of_each_metric():
    assert error_unit("load_contact_length", "error_mean") == "%"
    assert error_unit("load", "coverage_2sigma") == "–"
    assert error_unit("speed_from_period", "error_rms") == "m/s"


@given(st.floats(min_value=-1e6, max_value=1e6, allow_nan=False))
def test_significant_is_the_value_to_three_figures(value):
    text = significant(value, 3)
    assert not re.fullmatch(r"-0(\.0*)?", text)
    if abs(value) >= 1e-3:
        assert float(text) == pytest.approx(value, rel=6e-3, abs=1e-9)


@given(st.floats(min_value=-1e5, max_value=1e5, allow_nan=False),
       st.floats(min_value=0.0, max_value=1e5, allow_nan=False))
def test_interval_reads_both_ends(lo, width):
    hi = lo + width
    text = interval(lo, hi, "N")
    assert text.endswith(" N")
    numbers = re.findall(r"-?\d+(?:\.\d+)?", text)
    assert 1 <= len(numbers) <= 2
    assert not any(re.fullmatch(r"-0(\.0*)?", n) for n in numbers)
    scale = max(abs(lo), abs(hi), 1e-9)
    assert float(numbers[0]) == pytest.approx(lo, abs=0.006 * scale)
    assert float(numbers[-1]) == pytest.approx(hi, abs=0.006 * scale)
    assert math.isfinite(float(numbers[-1]))


def test_a_model_without_equation_1_is_reported(small_model, small_campaign):
    from smarttire.pipeline import campaign_features

    without = replace(small_model, methods={n: m for n, m in small_model.methods.items()
                                            if n != "deflection_rls"})
    assert without.deflection is None
    html = R.render_html("t", [R.model_section(without)])
    assert ("term", "value", "unit") not in {tuple(h) for h, _ in tables(html)}
    features = campaign_features([small_campaign]).table
    fig = R.figure_model_surface(features, without)
    assert any("deflection_rls not fitted" in t.get_text() for ax in fig.axes
               for t in ax.texts)
