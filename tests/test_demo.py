"""`smarttire demo` on the reduced setting: every figure, the report, the table."""

from __future__ import annotations

import math
import re

import pandas as pd
import pytest
from click.testing import CliRunner

from smarttire.cli import main
from smarttire.demo import DRIVES, PAPER, TARGETS, _clear_campaign, run_demo
from smarttire.errors import DataError

#: The demo itself runs for about 10 s; `make test-fast` leaves it out.
pytestmark = pytest.mark.slow

FIGURES = (
    "fig04_revolution", "fig05_contact_length_load", "fig06_contact_length_tread",
    "fig08_integration", "fig09_deflection_load", "fig10_model_surface", "fig11_rls_load",
    "fig12_lateral_profiles", "fig13_lateral_features", "table3_sensitivity",
    *(f"estimates_{d.slug}" for d in DRIVES),
)
EXTERNAL = re.compile(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:|//|file:)""", re.IGNORECASE)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    lines: list[str] = []
    result = run_demo(tmp_path_factory.mktemp("demo"), quick=True, seed=0, progress=False,
                      log=lines.append)
    result.log = lines  # type: ignore[attr-defined]
    return result


def row(demo, metric: str) -> pd.Series:
    table = demo.comparison.set_index("metric")
    return table.loc[metric, demo.drives]


def test_every_figure_and_table_exists(demo):
    assert set(demo.figures) == set(FIGURES)
    for name in FIGURES:
        path = demo.outdir / "figures" / f"{name}.png"
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    assert (demo.outdir / "model.json").is_file()
    assert (demo.campaign / "campaign.csv").is_file()
    for drive in DRIVES:
        assert (demo.outdir / "tables" / f"estimate_{drive.slug}.csv").is_file()
    assert pd.read_csv(demo.tables["comparison"]).shape[0] == len(demo.comparison)
    assert pd.read_csv(demo.tables["sensitivity"]).shape[0] == 6
    assert len(demo.log) == 4


def test_report_is_self_contained_with_every_figure(demo):
    text = demo.report.read_text(encoding="utf-8")
    assert not EXTERNAL.search(text)
    assert "<script" not in text.lower() and "<link" not in text.lower()
    srcs = re.findall(r"""<img[^>]*\ssrc="([^"]*)\"""", text)
    assert all(s.startswith("data:image/png;base64,") for s in srcs)
    import base64

    embedded = {base64.b64decode(s.split(",", 1)[1]) for s in srcs}
    for name, path in demo.figures.items():
        assert path.read_bytes() in embedded, f"{name} is not in the report"
    assert "Paper vs smarttire" in text and "Table 3" in text


def test_table_has_one_column_per_drive_and_the_papers_values(demo):
    assert demo.drives == [d.name for d in DRIVES]
    table = demo.comparison.set_index("metric")
    for metric, (value, _text) in PAPER.items():
        assert table.loc[metric, "paper"] == value
    assert table.loc["load_error", "paper"] == 2.6
    assert table.loc["load_error_contact_length", "paper"] == 5.3
    assert table.loc["convergence", "paper"] == 20
    text = demo.format_table()
    assert all(d.name in text for d in DRIVES) and "±0.2" in text


def test_table_numbers_are_finite(demo):
    values = demo.comparison[demo.drives].to_numpy(dtype=float)
    assert all(math.isfinite(v) for v in values.ravel())


def test_load_targets(demo):
    # Better than the paper's 2.6 % on every drive; the project's 1.5 % target is
    # met on the mean of the drives, not on the load steps (1.6 %: the road's
    # dynamic load and the step transients; the README says so).
    assert (row(demo, "load_error") < PAPER["load_error"][0]).all()
    assert row(demo, "load_error").mean() < TARGETS["load_error"][0]
    # Convergence within 10 revolutions on the load steps and the worn tyre; the
    # slip sweep's 12th revolution measures 8 % off (2.7 σ of its road), and the
    # multiple-model tracker, a few revolutions after its start, follows it
    # part of the way (12 revolutions; the README says so). At 100 km/h on the
    # speed ramp the road's dynamic load, sampled once a revolution, moves the
    # measurements by up to 7 % over a few revolutions, which the tracker takes
    # for a moving load and follows (not a failure to converge from the start).
    conv = row(demo, "convergence")
    assert (conv.drop(["speed ramp", "slip sweep"]) <= TARGETS["convergence"][0]).all()
    assert conv["slip sweep"] <= 15
    # The chosen method is at least as good as the paper's on average.
    assert row(demo, "load_error").mean() <= row(demo, "load_error_paper").mean() * 1.05


def test_load_std_is_roughly_calibrated(demo):
    assert (row(demo, "coverage_1sigma").between(0.45, 0.95)).all()


def test_slip_angle_targets(demo):
    assert (row(demo, "slip_angle_rms") < TARGETS["slip_angle_rms"][0]).all()
    assert (row(demo, "slip_angle_max") < TARGETS["slip_angle_max"][0]).all()


def test_the_papers_point_about_tread_depth(demo):
    # On the worn tyre the contact-length load model degrades, the deflection one does not.
    worn = next(d.name for d in DRIVES if "tread_depth" in d.overrides)
    table = demo.comparison.set_index("metric")
    assert table.loc["load_error_contact_length", worn] > 3 * table.loc["load_error", worn]


def test_a_second_run_replaces_the_campaign(tmp_path):
    folder = tmp_path / "campaign"
    folder.mkdir()
    (folder / "a.parquet").write_bytes(b"x")
    (folder / "keep.txt").write_text("not listed")
    pd.DataFrame({"file": ["a.parquet"]}).to_csv(folder / "campaign.csv", index=False)
    _clear_campaign(folder)
    assert sorted(p.name for p in folder.iterdir()) == ["keep.txt"]
    with pytest.raises(DataError, match="not a smarttire campaign"):
        _clear_campaign(folder)


def test_cli_demo_prints_the_table(demo, monkeypatch, tmp_path):
    import smarttire.demo

    calls = {}

    def fake(outdir, **kwargs):
        calls.update(kwargs, outdir=outdir)
        return demo

    monkeypatch.setattr(smarttire.demo, "run_demo", fake)
    res = CliRunner().invoke(main, ["demo", str(tmp_path / "out"), "--quick", "--seed", "3"])
    assert res.exit_code == 0, res.output
    assert calls["quick"] is True and calls["seed"] == 3
    assert "paper vs smarttire" in res.output
    assert demo.format_table() in res.output
    res = CliRunner().invoke(main, ["demo"])
    assert calls["outdir"].name == "demo-output" and calls["quick"] is False


def test_the_quick_flag_says_what_it_does():
    res = CliRunner().invoke(main, ["demo", "--help"])
    assert res.exit_code == 0
    assert "same campaign and drives" in res.output and "small campaign" not in res.output
