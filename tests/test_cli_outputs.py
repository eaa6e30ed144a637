"""No command replaces a file it did not write, or one of another kind, unless --force.

Each case: refused with exit status 1 and one line naming the file, the file
unchanged byte for byte; with ``--force`` replaced; our own file of the same
kind replaced without it. An input stays refused even with ``--force``.
"""

from __future__ import annotations

import errno
import json
import os
import sys
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner, Result

import smarttire
from smarttire import sample_data
from smarttire.cli import main
from smarttire.io.outputs import identify

PRIOR = ["calibrate", "--prior", "225/60R16", "--pressure", "2.2bar", "-o"]


def _run(*args: object) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args])


def _refused(result: Result, path: Path) -> None:
    assert result.exit_code == 1, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"smarttire: error: {path}: "), lines[0]
    assert "--force" in lines[0]
    assert "Traceback" not in result.output


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A recording in Parquet and in CSV, a model file, a table."""
    folder = tmp_path_factory.mktemp("outputs")
    drive = sample_data.drive()
    out = {"parquet": smarttire.write(drive, folder / "drive.parquet"),
           "csv": smarttire.write(drive, folder / "drive.csv"),
           "model": sample_data.model().save(folder / "model.json")}
    result = _run("estimate", out["parquet"], "-m", out["model"], "-o", folder / "t.parquet")
    assert result.exit_code == 0, result.output
    out["table"] = folder / "t.parquet"
    return out


def _copy(src: Path, folder: Path, *extra: str) -> Path:
    """``src`` (and a CSV's sidecar) copied into ``folder``."""
    dest = folder / src.name
    dest.write_bytes(src.read_bytes())
    for suffix in extra:
        sidecar = src.with_suffix(suffix)
        (folder / sidecar.name).write_bytes(sidecar.read_bytes())
    return dest


# -- a model where a recording, a table or the user's notes are ------------------------


@pytest.mark.parametrize("what", ["parquet", "csv", "table", "notes"])
def test_calibrate_prior_never_replaces_what_is_not_a_model(
        files: dict[str, Path], tmp_path: Path, what: str) -> None:
    if what == "notes":
        target = tmp_path / "notes.txt"
        target.write_text("my notes\n")
    elif what == "csv":
        target = _copy(files["csv"], tmp_path, ".json")
    else:
        target = _copy(files[what], tmp_path)
    before = target.read_bytes()
    result = _run(*PRIOR, target)
    _refused(result, target)
    assert target.read_bytes() == before
    if what == "csv":
        assert (tmp_path / "drive.json").read_bytes() == files["csv"].with_suffix(
            ".json").read_bytes()
    forced = _run(*PRIOR, target, "--force")
    assert forced.exit_code == 0, forced.output
    assert json.loads(target.read_text())["format"] == "smarttire-model"


def test_a_model_replaces_an_old_model(tmp_path: Path) -> None:
    target = tmp_path / "m.json"
    assert _run(*PRIOR, target).exit_code == 0
    old = target.read_bytes()
    again = _run("calibrate", "--prior", "225/60R16", "--pressure", "2.6bar", "-o", target)
    assert again.exit_code == 0, again.output
    assert target.read_bytes() != old


def test_the_message_says_what_the_file_is(files: dict[str, Path], tmp_path: Path) -> None:
    target = _copy(files["parquet"], tmp_path)
    result = _run(*PRIOR, target)
    assert "is a recording (Parquet), not a model file" in result.stderr
    notes = tmp_path / "notes.txt"
    notes.write_text("x")
    assert "exists and was not written by smarttire" in _run(*PRIOR, notes).stderr


def _campaign(folder: Path) -> Path:
    """A campaign folder: two recordings and the index `simulate campaign` writes."""
    folder.mkdir()
    rec = sample_data.drive()
    rows = []
    for i in range(2):
        smarttire.write(rec, folder / f"c{i}.parquet")
        rows.append({"condition": i, "load": 5000.0, "pressure": 220.0, "tread_depth": 8.0,
                     "slip_angle": 0.0, "speed": 16.7, "n_revolutions": 10, "seed": i,
                     "file": f"c{i}.parquet"})
    pd.DataFrame(rows).to_csv(folder / "campaign.csv", index=False)
    return folder


def test_calibrate_never_replaces_the_campaigns_index(tmp_path: Path) -> None:
    camp = _campaign(tmp_path / "CAMP")
    index = camp / "campaign.csv"
    assert identify(index).kind == "campaign index"  # type: ignore[union-attr]
    before = index.read_bytes()
    for force in ([], ["--force"]):  # an input of the command: never, even with --force
        result = _run("calibrate", camp, "-o", index, *force)
        assert result.exit_code == 1, result.output
        assert result.stderr.startswith(f"smarttire: error: {index}: is the campaign's index")
        assert "an input of this command" in result.stderr
        assert index.read_bytes() == before
    model = camp / "copy.csv"  # a copy, which is no input: refused by its kind
    model.write_bytes(before)
    result = _run(*PRIOR, model)
    _refused(result, model)
    assert "is a campaign's index (campaign.csv), not a model file" in result.stderr
    assert model.read_bytes() == before


# -- a table where another recording is ------------------------------------------------


def test_estimate_never_replaces_another_parquet_recording(
        files: dict[str, Path], tmp_path: Path) -> None:
    target = _copy(files["parquet"], tmp_path)
    before = target.read_bytes()
    result = _run("estimate", files["csv"], "-m", files["model"], "-o", target)
    _refused(result, target)
    assert target.read_bytes() == before
    forced = _run("estimate", files["csv"], "-m", files["model"], "-o", target, "--force")
    assert forced.exit_code == 0, forced.output
    assert identify(target).kind == "table"  # type: ignore[union-attr]


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_a_table_replaces_an_old_table(files: dict[str, Path], tmp_path: Path,
                                       suffix: str) -> None:
    target = tmp_path / f"t{suffix}"
    for _ in range(2):
        result = _run("estimate", files["parquet"], "-m", files["model"], "-o", target)
        assert result.exit_code == 0, result.output
    assert identify(target).kind == "table"  # type: ignore[union-attr]


def test_a_table_is_not_written_over_a_csv_without_sidecar(
        files: dict[str, Path], tmp_path: Path) -> None:
    target = tmp_path / "mine.csv"
    target.write_text("a,b\n1,2\n")
    result = _run("estimate", files["parquet"], "-m", files["model"], "-o", target)
    _refused(result, target)
    assert target.read_text() == "a,b\n1,2\n"


# -- pages and figures -----------------------------------------------------------------


def test_plot_replaces_its_own_page_but_not_the_users(files: dict[str, Path],
                                                      tmp_path: Path) -> None:
    page = tmp_path / "plot.html"
    page.write_text("<html>my page</html>")
    result = _run("plot", files["table"], "-o", page)
    _refused(result, page)
    assert page.read_text() == "<html>my page</html>"
    assert _run("plot", files["table"], "-o", page, "--force").exit_code == 0
    assert identify(page).kind == "HTML page"  # type: ignore[union-attr]
    again = _run("plot", files["table"], "-o", page)
    assert again.exit_code == 0, again.output


def test_convert_never_replaces_a_model(files: dict[str, Path], tmp_path: Path) -> None:
    target = tmp_path / "m.parquet"
    target.write_bytes(b"PAR1 not ours")
    result = _run("convert", files["csv"], target)
    _refused(result, target)
    assert target.read_bytes() == b"PAR1 not ours"


# -- folders ---------------------------------------------------------------------------


def test_simulate_campaign_never_replaces_the_users_files(tmp_path: Path) -> None:
    out = tmp_path / "camp"
    out.mkdir()
    index = out / "campaign.csv"
    index.write_text("my,own\n1,2\n")
    result = _run("simulate", "campaign", out, "--design", "quick", "--sample-rate", "2000")
    _refused(result, index)
    assert index.read_text() == "my,own\n1,2\n"
    assert sorted(p.name for p in out.iterdir()) == ["campaign.csv"]  # before any work


def test_calibrate_in_service_checks_its_four_models(files: dict[str, Path],
                                                     tmp_path: Path) -> None:
    out = tmp_path / "models"
    out.mkdir()
    (out / "RL.json").write_text('{"mine": 1}')
    drive = files["parquet"]
    result = _run("calibrate-in-service", drive, drive, drive, drive, "-o", out,
                  "--prior", "225/60R16", "--pressure", "2.2bar")
    _refused(result, out / "RL.json")
    assert (out / "RL.json").read_text() == '{"mine": 1}'


# -- a failed write names the file; an unreadable input is exit 1 ----------------------


def test_disk_full_names_the_requested_file(files: dict[str, Path], tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    from smarttire.io import _files

    def full(self: object, data: object) -> int:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(_files.HashingFile, "write", full)
    target = tmp_path / "out.csv"
    result = _run("convert", files["parquet"], target)
    assert result.exit_code == 1
    assert result.stderr == (f"smarttire: error: {target}, {target.with_suffix('.json')}: "
                             "No space left on device\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_disk_full_writing_a_model_names_it(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    real = Path.write_text

    def full(self: Path, *args: object, **kwargs: object) -> int:
        if self.name.endswith(".tmp"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(Path, "write_text", full)
    target = tmp_path / "m.json"
    result = _run(*PRIOR, target)
    assert result.exit_code == 1
    assert result.stderr == f"smarttire: error: {target}: No space left on device\n"
    assert list(tmp_path.iterdir()) == []


def test_an_unreadable_input_is_exit_1_naming_it(files: dict[str, Path], tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """As the system says it of a file of mode 000 (here simulated: the tests may run
    as root, whom no mode denies)."""
    from smarttire.io import formats

    target = _copy(files["parquet"], tmp_path)
    real_access, real_format = os.access, formats.readable_format

    def access(path: object, mode: int, **kwargs: object) -> bool:
        return False if Path(str(path)) == target else real_access(path, mode)  # type: ignore

    def readable(path: Path) -> object:
        if path == target:
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real_format(path)

    monkeypatch.setattr(os, "access", access)
    # click's own check (os.access) is no longer a usage error (exit 2): the reader reads
    result = _run("estimate", target, "-m", files["model"], "-o", tmp_path / "t.parquet")
    assert result.exit_code == 0, result.output
    # and when the system refuses the reader, that is exit 1 naming the file
    monkeypatch.setattr(formats, "readable_format", readable)
    monkeypatch.setattr("smarttire.io.readable_format", readable)
    result = _run("info", target)
    assert result.exit_code == 1, result.output
    assert result.stderr == f"smarttire: error: {target}: Permission denied\n"


@pytest.mark.skipif(sys.platform == "win32" or os.geteuid() == 0,
                    reason="root reads a file of mode 000 (the test above simulates it)")
def test_a_file_of_mode_000_is_exit_1(files: dict[str, Path], tmp_path: Path) -> None:
    target = _copy(files["parquet"], tmp_path)
    target.chmod(0)
    try:
        result = _run("info", target)
    finally:
        target.chmod(0o644)
    assert result.exit_code == 1
    assert result.stderr.startswith(f"smarttire: error: {target}: ")


def test_force_is_offered_by_every_command_that_writes() -> None:
    for command in (["calibrate"], ["calibrate-in-service"], ["estimate"], ["convert"],
                    ["report"], ["plot"], ["batch"], ["compare"], ["demo"],
                    ["simulate", "drive"], ["simulate", "campaign"], ["simulate", "world"],
                    ["simulate", "vehicle"]):
        result = _run(*command, "--help")
        assert result.exit_code == 0, command
        assert "--force" in result.output, command


def test_a_model_json_is_valid_after_a_forced_write(files: dict[str, Path],
                                                    tmp_path: Path) -> None:
    target = _copy(files["table"], tmp_path)
    assert _run(*PRIOR, target, "--force").exit_code == 0
    assert json.loads(target.read_text())["format"] == "smarttire-model"
