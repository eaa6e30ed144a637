"""Every command's error path: one line, `smarttire: error: FILE: what is wrong`,
exit status 1; a folder where a file is expected says so."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from smarttire.cli import main


@pytest.fixture(scope="module")
def files(tmp_path_factory, small_model_file):
    from smarttire.io import write
    from smarttire.simulate import simulate_drive

    folder = tmp_path_factory.mktemp("errors")
    write(simulate_drive("straight", seed=9, duration=2.0), folder / "drive.parquet")
    (folder / "dir.parquet").mkdir()
    (folder / "dir.json").mkdir()
    (folder / "dir.csv").mkdir()
    return {"model": str(small_model_file), "drive": str(folder / "drive.parquet"),
            "folder": folder, "out": folder / "out"}


#: name -> (arguments with {drive}, {model}, {bad}, {out}; what {bad} is given as)
CASES = {
    "info": ["info", "{bad}"],
    "estimate": ["estimate", "{bad}", "-m", "{model}", "-o", "{out}.parquet"],
    "estimate-model": ["estimate", "{drive}", "-m", "{badjson}", "-o", "{out}.parquet"],
    "evaluate": ["evaluate", "{bad}", "-m", "{model}"],
    "report": ["report", "{drive}", "-m", "{badjson}", "-o", "{out}.html"],
    "plot": ["plot", "{bad}", "-o", "{out}.html"],
    "convert": ["convert", "{bad}", "{out}.csv"],
    "stream": ["stream", "-m", "{badjson}"],
    "vehicle": ["vehicle", "--fl", "{bad}", "--fr", "{bad}", "--rl", "{bad}", "--rr",
                "{bad}", "--wheelbase", "2.7", "--track", "1.6"],
}


def run(files, case, bad, badjson):
    args = [a.format(drive=files["drive"], model=files["model"], bad=bad, badjson=badjson,
                     out=files["out"]) for a in CASES[case]]
    return CliRunner().invoke(main, args, input="")


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_missing_file_is_named_in_one_line(files, case):
    bad = str(files["folder"] / "missing.parquet")
    badjson = str(files["folder"] / "missing.json")
    res = run(files, case, bad, badjson)
    named = badjson if "{badjson}" in CASES[case] else bad
    assert res.exit_code == 1, res.output
    assert res.output.startswith(f"smarttire: error: {named}: "), res.output
    assert res.output.count("\n") == 1, res.output
    assert "no such" in res.output.lower(), res.output


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_folder_where_a_file_is_expected_says_so(files, case):
    bad = str(files["folder"] / "dir.parquet")
    badjson = str(files["folder"] / "dir.json")
    res = run(files, case, bad, badjson)
    named = badjson if "{badjson}" in CASES[case] else bad
    assert res.exit_code == 1, res.output
    assert res.output.startswith(f"smarttire: error: {named}: "), res.output
    assert res.output.count("\n") == 1, res.output
    assert "folder" in res.output or "directory" in res.output.lower(), res.output


@pytest.mark.parametrize("case", ["info", "estimate", "evaluate", "convert", "plot",
                                  "estimate-model", "stream"])
def test_a_folder_without_extension_is_called_a_folder(files, case):
    bad = badjson = str(files["folder"])
    res = run(files, case, bad, badjson)
    assert res.exit_code == 1, res.output
    assert res.output.startswith(f"smarttire: error: {bad}: is a folder"), res.output
    assert res.output.count("\n") == 1, res.output
