"""Inputs that are not finished: a campaign left incomplete, a CSV still being written.

Before, a campaign folder with 23 of its 78 files and no manifest calibrated
without a word, and a CSV whose last row was partial was a short recording
with status ``ok``.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from smarttire.cli import main
from smarttire.io import read, write
from smarttire.pipeline import MANIFEST, campaign_notes


@pytest.fixture
def campaign_copy(small_campaign: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "campaign"
    shutil.copytree(small_campaign, folder)
    return folder


def test_a_complete_campaign_has_no_note(campaign_copy: Path) -> None:
    assert campaign_notes([campaign_copy]) == []


def test_missing_listed_files_are_named(campaign_copy: Path, tmp_path: Path,
                                        ) -> None:
    listed = pd.read_csv(campaign_copy / MANIFEST)["file"].tolist()
    for name in listed[:3]:
        (campaign_copy / name).unlink()
    [(folder, note)] = campaign_notes([campaign_copy])
    assert folder == campaign_copy
    assert f"3 of {len(listed)} recordings that campaign.csv lists are missing" in note
    assert listed[0] in note
    result = CliRunner().invoke(main, ["calibrate", str(campaign_copy), "-o",
                                       str(tmp_path / "m.json")])
    assert result.exit_code == 0, result.output
    assert "incomplete campaign: 3 of" in result.stderr


def test_a_campaign_without_manifest_is_named(campaign_copy: Path) -> None:
    (campaign_copy / MANIFEST).unlink()
    [(_, note)] = campaign_notes([campaign_copy])
    assert "no campaign.csv lists the campaign's recordings" in note


def _growing(tmp_path: Path, cut: int) -> Path:
    from smarttire.simulate import simulate_drive

    path = write(simulate_drive("straight", seed=5, duration=2.0), tmp_path / "grow.csv")
    text = path.read_text()
    path.write_text(text[: len(text) - cut])
    # a logger's sidecar: without the hash of a finished CSV (smarttire's own would refuse it)
    sidecar = path.with_suffix(".json")
    meta = json.loads(sidecar.read_text())
    del meta["csv_sha256"]
    sidecar.write_text(json.dumps(meta))
    return path


@pytest.mark.parametrize("cut", [1, 9, 30])
def test_a_csv_still_being_written_is_read_to_its_last_complete_row(tmp_path, cut) -> None:
    path = _growing(tmp_path, cut)
    rec = read(path)
    assert rec.n_samples == 19999
    assert rec.history[-1].startswith("partial last row dropped")
    assert not pd.isna(rec.channels["acc_lateral"][-1])


def test_a_growing_csv_is_a_warning_and_never_ok_in_batch(tmp_path, small_model_file) -> None:
    path = _growing(tmp_path, 9)
    result = CliRunner().invoke(main, ["estimate", str(path), "-m", str(small_model_file),
                                       "-o", str(tmp_path / "t.parquet")])
    assert result.exit_code == 0, result.output
    assert "partial last row dropped" in result.stderr
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["batch", str(path), "-m", str(small_model_file),
                                       "-o", str(out)])
    assert result.exit_code == 0, result.output
    index = pd.read_csv(out / "batch.csv")
    assert index["status"].tolist() == ["partial"]
    assert "last complete row" in index["error"][0]
    assert "partial last row dropped" in result.stderr
