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


# -- every command: `smarttire: error: FILE: what is wrong (what to do)` ----------------


@pytest.fixture(scope="module")
def style_files(files):
    folder = files["folder"]
    for name in ("table.csv", "table.parquet"):
        done = CliRunner().invoke(main, ["estimate", files["drive"], "-m", files["model"],
                                         "-o", str(folder / name)])
        assert done.exit_code == 0, done.output
    (folder / "junk.toml").write_text("not = [toml\n")
    (folder / "a-file").write_text("a file, not a folder\n")
    return {**files, "table": str(folder / "table.csv"), "ptable": str(folder / "table.parquet"),
            "missing": str(folder / "nowhere"), "junk": str(folder / "junk.toml"),
            "file": str(folder / "a-file"), "dir": str(folder / "dir.parquet")}


#: name -> (arguments, the file the message names, words it has); each is data at
#: fault: exit 1, one line, the requested path, a hint in parentheses at the end.
STYLE_CASES = {
    "info-table": (["info", "{table}"], "{table}", "per-revolution table"),
    "info-parquet-table": (["info", "{ptable}"], "{ptable}", "per-revolution table"),
    "estimate-table": (["estimate", "{table}", "-m", "{model}", "-o", "{out}.parquet"],
                       "{table}", "not a recording"),
    "evaluate-table": (["evaluate", "{ptable}", "-m", "{model}"], "{ptable}", "not a recording"),
    "convert-table": (["convert", "{table}", "{out}.parquet"], "{table}", "not a recording"),
    "report-table": (["report", "{table}", "-m", "{model}", "-o", "{out}.html"], "{table}",
                     "not a recording"),
    "plot-recording-table": (["plot", "{table}", "{ptable}", "-o", "{out}.html"], "{ptable}",
                             "not a recording"),
    "estimate-model-recording": (["estimate", "{drive}", "-m", "{drive}", "-o",
                                  "{out}.parquet"], "{drive}", "not a model file"),
    "stream-model-table": (["stream", "-m", "{table}"], "{table}", "not a model file"),
    "batch-missing": (["batch", "{missing}", "-m", "{model}", "-o", "{out}-batch"],
                      "{missing}", "no such file or folder"),
    "calibrate-missing": (["calibrate", "{missing}", "-o", "{out}.json"], "{missing}",
                          "no such file or folder"),
    "compare-missing-campaign": (["compare", "{missing}", "{drive}"], "{missing}",
                                 "no such file or folder"),
    "compare-missing-drive": (["compare", "{folder}", "{missing}"], "{missing}",
                              "no such file or folder"),
    "simulate-drive-folder": (["simulate", "drive", "{dir}"], "{dir}", "is a folder"),
    "simulate-campaign-file": (["simulate", "campaign", "{file}"], "{file}", "not a folder"),
    "simulate-scenario-file": (["simulate", "drive", "{out}.parquet", "--scenario-file",
                                "{junk}"], "{junk}", "not a TOML scenario file"),
    "simulate-scenario-missing": (["simulate", "drive", "{out}.parquet", "--scenario-file",
                                   "{missing}"], "{missing}", "no such file"),
    "vehicle-recording": (["vehicle", "--fl", "{drive}", "--fr", "{table}", "--rl", "{table}",
                           "--rr", "{table}", "--wheelbase", "2.7", "--track", "1.6"],
                          "{drive}", "is a recording"),
    "demo-file": (["demo", "{file}"], "{file}", "not a folder"),
    "stream-no-frames": (["stream", "-m", "{model}"], "stdin", "fewer than two frames"),
}


@pytest.mark.parametrize("case", sorted(STYLE_CASES))
def test_each_bad_input_is_one_line_naming_the_file_with_what_to_do(style_files, case):
    args, named, words = STYLE_CASES[case]
    values = {k: v for k, v in style_files.items() if isinstance(v, str)}
    values.update(folder=str(style_files["folder"]), out=str(style_files["out"]))
    result = CliRunner().invoke(main, [a.format(**values) for a in args], input="")
    assert result.exit_code == 1, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert "Traceback" not in result.output and ".smarttire-tmp" not in result.output
    assert result.stdout == ""
    (line,) = result.stderr.splitlines()
    assert line.startswith(f"smarttire: error: {named.format(**values)}: "), line
    assert words in line, line
    assert line.endswith(")") and " (" in line, line  # what to do, in parentheses


@pytest.mark.parametrize("command", ["info", "convert"])
def test_a_truncated_mdf_file_is_one_line_in_a_real_process(tmp_path, command) -> None:
    """asammdf's half-built object of a failed open prints "Exception ignored in"
    when collected, after the command's message: only a real process shows it."""
    import subprocess
    import sys
    from pathlib import Path

    from smarttire.io import write
    from smarttire.simulate import simulate_drive

    path = write(simulate_drive("straight", seed=2, duration=0.5, sample_rate=2000.0),
                 tmp_path / "drive.mf4")
    path.write_bytes(path.read_bytes()[:40000])
    smarttire = Path(sys.executable).with_name("smarttire")
    args = [str(smarttire), command, str(path)] + (
        [str(tmp_path / "out.parquet")] if command == "convert" else [])
    done = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1
    assert done.stderr.count("\n") == 1, done.stderr
    assert "drive.mf4: not a readable MDF file" in done.stderr
