"""Figures, Table 3 and the HTML report (smarttire.report) and `smarttire report`."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from matplotlib.figure import Figure

from smarttire import report as R
from smarttire.cli import main
from smarttire.pipeline import campaign_features, evaluate
from smarttire.simulate import simulate_condition, simulate_drive

#: An attribute that loads something from outside the file.
EXTERNAL = re.compile(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:|//|file:)""", re.IGNORECASE)


#: A script element with its content (plotly.js and the figures' calls, inline).
SCRIPT = re.compile(r"<script\b([^>]*)>.*?</script>", re.IGNORECASE | re.DOTALL)


def assert_self_contained(text: str, scripts: bool = False) -> None:
    """No reference outside the file; scripts only inline, and only when ``scripts``
    (the interactive figures: plotly.js is embedded, not fetched)."""
    attributes = SCRIPT.findall(text)
    assert bool(attributes) == scripts
    assert not any("src" in a.lower() for a in attributes)
    outside = SCRIPT.sub("", text)
    assert not EXTERNAL.search(outside)
    assert "<script" not in outside.lower()
    assert "<link" not in outside.lower()
    srcs = re.findall(r"""<img[^>]*\ssrc="([^"]*)\"""", text)
    assert srcs, "no image"
    assert all(s.startswith("data:image/png;base64,") for s in srcs)


@pytest.fixture(scope="module")
def features(small_campaign):
    return campaign_features([small_campaign]).table


@pytest.fixture(scope="module")
def drive():
    return simulate_drive("load-steps", seed=11, duration=6.0)


@pytest.fixture(scope="module")
def drive_evaluation(drive, small_model):
    return evaluate(drive, small_model)


def suptitle(fig: Figure) -> str:
    assert fig._suptitle is not None
    return fig._suptitle.get_text()


# -- Table 3 --------------------------------------------------------------------------


def test_sensitivity_closed_form():
    # deflection = 1 mm per kN, + 0.1 mm at the high pressure; contact length
    # moves with tread only. Two levels each.
    rows = []
    for load in (4000.0, 6000.0):
        for pressure in (200.0, 240.0):
            for tread in (2.0, 8.0):
                rows.append({"load": load, "pressure": pressure, "tread_depth": tread,
                             "slip_angle": 0.0, "flags": "",
                             "radial_deflection": load * 1e-6 + (pressure == 240.0) * 1e-4,
                             "contact_length": 0.1 + 0.001 * tread})
    sens = R.sensitivity_table(pd.DataFrame(rows)).set_index(["feature", "factor"])
    s = sens["sensitivity"]
    # 4 -> 6 mm and 4.1 -> 6.1 mm: 50 % and 48.78 %, mean over the two pressures
    assert s["radial_deflection", "load"] == pytest.approx((50.0 + 2.0 / 4.1 * 100) / 2)
    assert s["contact_length", "load"] == pytest.approx(0.0)
    assert s["contact_length", "tread_depth"] == pytest.approx(0.006 / 0.102 * 100)
    assert sens.loc[("radial_deflection", "load"), "n_pairs"] == 4
    assert sens.loc[("radial_deflection", "load"), "range"] == "4–6 kN"


def test_sensitivity_table_of_a_campaign_has_the_papers_columns(features):
    sens = R.sensitivity_table(features)
    assert len(sens) == 6
    for row in sens.to_dict("records"):
        text, lo, hi = R.PAPER_TABLE3[row["feature"], row["factor"]]
        assert (row["paper"], row["paper_low"], row["paper_high"]) == (text, lo, hi)
        assert np.isfinite(row["sensitivity"])
    s = sens.set_index(["feature", "factor"])["sensitivity"]
    # Table 3's ordering: load moves the deflection most, the contact length
    # moves with tread much more than the deflection does.
    assert s["radial_deflection", "load"] > s["contact_length", "load"]
    assert s["contact_length", "tread_depth"] > 3 * s["radial_deflection", "tread_depth"]


def test_sensitivity_of_a_factor_the_campaign_does_not_span_is_nan(features):
    one_tread = features[features["tread_depth"] == features["tread_depth"].max()]
    sens = R.sensitivity_table(one_tread).set_index(["feature", "factor"])
    assert np.isnan(sens.loc[("contact_length", "tread_depth"), "sensitivity"])
    assert np.isfinite(sens.loc[("contact_length", "load"), "sensitivity"])


# -- figures --------------------------------------------------------------------------


def test_campaign_figures_carry_the_papers_numbers(features, small_model):
    figs = {
        "Figure 5": R.figure_contact_length_load(features),
        "Figure 6": R.figure_contact_length_tread(features),
        "Figure 9": R.figure_deflection_load(features),
        "Figure 10": R.figure_model_surface(features, small_model),
        "Figure 13": R.figure_lateral_features(features),
        "Table 3": R.figure_sensitivity(R.sensitivity_table(features)),
    }
    for number, fig in figs.items():
        assert isinstance(fig, Figure)
        assert suptitle(fig).startswith(number)
        assert R.figure_png(fig).startswith(b"\x89PNG")
    # Figure 5: one line per pressure of the campaign.
    ax = figs["Figure 5"].axes[0]
    assert len(ax.get_legend().get_texts()) == features["pressure"].nunique()


def test_figures_without_the_data_say_so():
    empty = pd.DataFrame({"load": [5000.0], "flags": [""]})
    for make in (R.figure_contact_length_load, R.figure_contact_length_tread,
                 R.figure_deflection_load, R.figure_lateral_features):
        fig = make(empty)
        assert "lacks" in " ".join(t.get_text() for t in fig.axes[0].texts)


def test_figure_revolution_spans_one_period():
    rec = simulate_condition(5000.0, 220.0, 8.0, 2.0, 16.7, 5, seed=3)
    fig = R.figure_revolution(rec)
    assert suptitle(fig).startswith("Figure 4")
    assert len(fig.axes) == 3
    t_ms = fig.axes[0].lines[0].get_xdata()
    period_ms = 2 * np.pi * 0.31 / 16.7 * 1e3  # about one turn
    assert 0.8 * period_ms < np.ptp(t_ms) < 1.2 * period_ms
    assert abs(np.mean(t_ms)) < 0.1 * period_ms  # centred on the patch
    with pytest.raises(ValueError, match="revolution"):
        R.figure_revolution(rec, revolution=99)


def test_figure_integration_unfiltered_drifts_filtered_does_not():
    rec = simulate_condition(5000.0, 220.0, 8.0, 0.0, 16.7, 8, seed=4)
    fig = R.figure_integration(rec)
    ax_a, ax_b = fig.axes
    raw = ax_a.lines[0].get_ydata()
    filtered_mm = ax_b.lines[0].get_ydata()
    assert raw[-1] > 1.0  # metres: the mean grows as t²/2
    assert np.max(np.abs(filtered_mm)) < 20.0  # millimetres: bounded
    # smarttire's own profiles peak at the deflection (a few mm)
    peaks = [line.get_ydata().max() for line in ax_b.lines[1:] if len(line.get_ydata()) > 1]
    assert all(3.0 < p < 15.0 for p in peaks)


def test_figure_lateral_profiles_order_with_slip():
    recs = [simulate_condition(5000.0, 220.0, 8.0, a, 16.7, 4, seed=5) for a in (-3, 0, 3)]
    fig = R.figure_lateral_profiles(recs)
    assert suptitle(fig).startswith("Figure 12")
    lines = fig.axes[0].lines[:3]
    assert [ln.get_label() for ln in lines] == ["-3.0°", "+0.0°", "+3.0°"]
    extremes = [ln.get_ydata()[np.argmax(np.abs(ln.get_ydata()))] for ln in lines]
    assert extremes[0] < 0 < extremes[2]
    assert abs(extremes[1]) < 0.2 * abs(extremes[2])


def test_figure_rls_and_estimates(drive_evaluation):
    table = drive_evaluation.table
    fig = R.figure_rls(table, "load steps")
    assert suptitle(fig).startswith("Figure 11")
    labels = [ln.get_label() for ln in fig.axes[0].lines]
    assert "truth" in labels and "load, tracked" in labels  # no model: no method named
    est = R.figure_estimates(table, "x")
    assert "against the labels" in suptitle(est)
    bare = table.drop(columns=[c for c in table if c.startswith("true_")])
    assert "against the labels" not in suptitle(R.figure_estimates(bare, "x"))
    names = [ax.get_ylabel() for ax in est.axes]
    assert names[:2] == ["load [kN]", "slip angle [deg]"]
    assert "contact length [mm]" in names


def test_flag_summary_counts_and_ranges():
    table = pd.DataFrame({
        "revolution": range(10),
        "time": np.arange(10) * 0.1,
        "flags": ["", "", "", "gap", "gap,out_of_range", "gap", "", "", "", "out_of_range"],
    })
    fs = R.flag_summary(table).set_index("flag")
    assert fs.loc["gap", "n_revolutions"] == 3
    assert fs.loc["gap", "revolutions"] == "3–5"
    assert fs.loc["out_of_range", "revolutions"] == "4, 9"
    assert fs.loc["out_of_range", "last_time"] == pytest.approx(0.9)
    assert R.flag_summary(table.assign(flags="")).empty


# -- the HTML report ------------------------------------------------------------------


def test_report_of_a_recording_is_self_contained(tmp_path, drive, small_model):
    path = R.write_report(tmp_path / "r.html", small_model, recording=drive, name="steps")
    text = path.read_text(encoding="utf-8")
    assert_self_contained(text, scripts=True)
    for heading in ("Recording: steps", "Estimates: steps", "Errors against the labels",
                    "Flags raised", "Model fit statistics"):
        assert heading in text
    assert "error_mean" in text and "acc_radial" in text
    assert len(re.findall(r"<img ", text)) == 3  # Figures 4, 8, 11; the estimates are Plotly
    assert 'id="estimates-time-' in text and 'id="estimates-distance-' in text
    assert "Estimates per revolution against the labels, against time" in text
    assert not list(tmp_path.glob(".*.tmp"))


def test_report_of_an_unlabelled_recording_has_no_error_table(tmp_path, drive, small_model):
    channels = {k: v for k, v in drive.channels.items()
                if k not in ("load", "slip_angle", "tread_depth")}
    from smarttire.recording import Recording

    bare = Recording(channels, drive.sample_rate, {"pressure": 220.0})
    text = R.write_report(tmp_path / "r.html", small_model, recording=bare).read_text()
    assert "Errors against the labels" not in text
    assert "Estimates: recording" in text
    assert "against the labels" not in text
    assert "Estimates per revolution, against time" in text
    assert_self_contained(text, scripts=True)


def test_report_of_a_campaign(tmp_path, small_campaign, small_model):
    text = R.write_report(tmp_path / "c.html", small_model, campaign=small_campaign,
                          name="small").read_text()
    assert_self_contained(text)
    for key in ("fig05", "fig06", "fig09", "fig10", "fig12", "fig13", "Table 3"):
        assert key in text
    assert "80–90 %" in text and "negligible" in text


def test_html_escapes_names(tmp_path, drive, small_model):
    text = R.write_report(tmp_path / "r.html", small_model, recording=drive,
                          name="<b>&x").read_text()
    assert "<b>&x" not in text and "&lt;b&gt;&amp;x" in text


# -- the command ----------------------------------------------------------------------


def test_cli_report_recording_and_campaign(tmp_path, small_campaign, small_model_file):
    from smarttire.io import write

    rec_path = tmp_path / "drive.parquet"
    write(simulate_drive("straight", seed=2, duration=4.0), rec_path)
    runner = CliRunner()
    out = tmp_path / "drive.html"
    res = runner.invoke(main, ["report", str(rec_path), "-m", str(small_model_file),
                               "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert f"wrote {out}" in res.output
    assert_self_contained(out.read_text(), scripts=True)
    out = tmp_path / "campaign.html"
    res = runner.invoke(main, ["report", str(small_campaign), "-m", str(small_model_file),
                               "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert "Table 3" in out.read_text()


def test_cli_report_bad_input(tmp_path, small_model_file):
    runner = CliRunner()
    res = runner.invoke(main, ["report", str(tmp_path / "none.csv"), "-m",
                               str(small_model_file), "-o", str(tmp_path / "r.html")])
    assert res.exit_code == 1
    assert res.output.startswith("smarttire: error:") and res.output.count("\n") == 1
    res = runner.invoke(main, ["report", str(tmp_path), "-m", str(tmp_path / "no.json"),
                               "-o", str(tmp_path / "r.html")])
    assert res.exit_code == 1 and "no such model file" in res.output
    res = runner.invoke(main, ["report", str(tmp_path), "-m", str(small_model_file),
                               "-o", str(tmp_path / "r.txt")])
    assert res.exit_code == 2
    assert not (tmp_path / "r.html").exists()
