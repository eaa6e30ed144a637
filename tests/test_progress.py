"""Progress bars: shown on a terminal, quiet when standard error is piped."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from smarttire import progress as P
from smarttire.cli import main


def test_stages_name_each_step_on_a_terminal(capsys):
    with P.stages(["read", "estimate", "write"], "estimate", enabled=True) as step:
        for name in ("read", "estimate", "write"):
            step(name)
    err = capsys.readouterr().err
    assert "estimate (read)" in err and "estimate (write): step 2/3" in err
    with P.stages(["read"], "estimate", enabled=False) as step:
        step("read")
    assert capsys.readouterr().err == ""


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    from smarttire.io import write
    from smarttire.simulate import simulate_drive

    path = tmp_path_factory.mktemp("progress") / "drive.parquet"
    write(simulate_drive("load-steps", seed=6, duration=2.5), path)
    return path


def commands(drive, model, campaign, out):
    return {
        "estimate": ["estimate", str(drive), "-m", str(model), "-o", str(out / "t.parquet")],
        "evaluate": ["evaluate", str(drive), "-m", str(model)],
        "convert": ["convert", str(drive), str(out / "d.csv")],
        "compare": ["compare", str(campaign), str(drive), "--methods",
                    "deflection_rls,lateral_mlr"],
    }


@pytest.mark.parametrize("command", ["estimate", "evaluate", "convert", "compare"])
def test_commands_show_progress_on_a_terminal_only(tmp_path, monkeypatch, drive,
                                                   small_model_file, small_campaign, command):
    args = commands(drive, small_model_file, small_campaign, tmp_path)[command]
    piped = CliRunner().invoke(main, args)  # CliRunner's stderr is no terminal
    assert piped.exit_code == 0, piped.output
    assert "|" not in piped.stderr and "\r" not in piped.stderr
    monkeypatch.setattr(P, "on_terminal", lambda: True)
    shown = CliRunner().invoke(main, args)
    assert shown.exit_code == 0, shown.output
    assert f"{command}" in shown.stderr and "|" in shown.stderr  # a tqdm bar
    assert "\r" not in shown.stdout and "|█" not in shown.stdout  # the bar: stderr only
