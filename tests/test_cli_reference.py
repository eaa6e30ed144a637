"""The command table and the help texts: made from the click commands, so they cannot drift."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from smarttire.cli import main
from smarttire.cli._doc import END, START, command_rows, markdown_table, readme_table

ROOT = Path(__file__).parents[1]
README = ROOT / "README.md"


def _every_command() -> list[tuple[click.Command, click.Context]]:
    out = []

    def walk(group: click.Group, ctx: click.Context) -> None:
        for name in group.list_commands(ctx):
            command = group.get_command(ctx, name)
            assert command is not None, name
            sub = click.Context(command, info_name=name, parent=ctx)
            out.append((command, sub))
            if isinstance(command, click.Group):
                walk(command, sub)

    root = click.Context(main, info_name="smarttire", **main.context_settings)
    out.append((main, root))
    walk(main, root)
    return out


COMMANDS = _every_command()


def test_the_readme_table_is_the_commands_table() -> None:
    text = README.read_text(encoding="utf-8")
    assert START in text and END in text
    assert readme_table(text) == markdown_table(), (
        "README.md's command table differs from the commands': run "
        "python -m smarttire.cli._doc --write-readme")


def test_every_command_is_in_the_table_plot_too() -> None:
    table = readme_table(README.read_text(encoding="utf-8"))
    leaves = [ctx.command_path for command, ctx in COMMANDS
              if not isinstance(command, click.Group)]
    assert "smarttire plot" in leaves and "smarttire simulate drive" in leaves
    for path in leaves:
        assert f"| `{path} " in table, path
    assert len(command_rows()) == len(leaves)


def test_write_readme_regenerates_a_stale_table_and_check_readme_says_so(tmp_path) -> None:
    stale = README.read_text(encoding="utf-8").replace(
        "| `smarttire plot ", "| `smarttire plott ")
    readme = tmp_path / "README.md"
    readme.write_text(stale, encoding="utf-8")
    run = [sys.executable, "-m", "smarttire.cli._doc"]
    check = subprocess.run([*run, "--check-readme", str(readme)], capture_output=True,
                           text=True, cwd=tmp_path)
    assert check.returncode == 1
    assert "--write-readme" in check.stderr
    write = subprocess.run([*run, "--write-readme", str(readme)], capture_output=True,
                           text=True, cwd=tmp_path)
    assert write.returncode == 0, write.stderr
    assert readme.read_text(encoding="utf-8") == README.read_text(encoding="utf-8")
    again = subprocess.run([*run, "--check-readme", str(readme)], capture_output=True,
                           text=True, cwd=tmp_path)
    assert again.returncode == 0, again.stderr


def test_a_pipe_in_a_synopsis_is_escaped_in_the_markdown() -> None:
    table = markdown_table([("smarttire report RECORDING|CAMPAIGN", "a | b")])
    assert table.splitlines()[-1] == "| `smarttire report RECORDING\\|CAMPAIGN` | a \\| b |"


@pytest.mark.parametrize(("command", "ctx"), COMMANDS, ids=[c.command_path for _, c in COMMANDS])
def test_no_help_shows_a_doubled_percent_sign(command: click.Command, ctx: click.Context) -> None:
    # click does not %-format help texts: "%%" would show as "%%"
    assert "%%" not in command.get_help(ctx)


@pytest.mark.parametrize(("command", "ctx"), COMMANDS, ids=[c.command_path for _, c in COMMANDS])
def test_every_command_has_a_whole_short_help(command: click.Command,
                                              ctx: click.Context) -> None:
    if command is main:
        return
    short = command.get_short_help_str(limit=500)
    assert short and short.endswith(".") and not short.endswith("..."), short
    assert len(short) <= 140, short


@pytest.mark.parametrize("args", [["--help"], ["simulate", "--help"]])
def test_the_command_lists_cut_no_short_help(args: list[str]) -> None:
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0
    assert "..." not in result.output.split("Commands:")[1], result.output


def test_calibrate_in_service_help_shows_single_percent_signs() -> None:
    result = CliRunner().invoke(main, ["calibrate-in-service", "--help"])
    assert result.exit_code == 0
    text = " ".join(result.output.split())
    assert "e.g. 2% or 0.02" in text and "fewer than 80 % of a" in text


# -- one spelling of the rig's cambers, the old ones still accepted ---------------------


def _params(args: list[str]) -> dict:
    ctx = main.make_context("smarttire", list(args[:1]))
    group = main.get_command(ctx, "simulate")
    assert isinstance(group, click.Group)
    sub = group.make_context("simulate", list(args[1:2]), parent=ctx)
    command = group.get_command(sub, args[1])
    assert command is not None
    return command.make_context(args[1], list(args[2:]), parent=sub).params


@pytest.mark.parametrize("sub", ["campaign", "world"])
@pytest.mark.parametrize("spelling", ["--rig-cambers=-2,2", "--rig-camber=-2,2",
                                      "--camber=-2,2"])
def test_the_rig_cambers_parse_in_every_spelling(sub: str, spelling: str) -> None:
    assert _params(["simulate", sub, "out", spelling])["cambers"] == (-2.0, 2.0)
    assert _params(["simulate", sub, "out", *spelling.split("=")])["cambers"] == (-2.0, 2.0)


@pytest.mark.parametrize("sub", ["campaign", "world"])
def test_the_help_shows_one_spelling_of_the_rig_cambers(sub: str) -> None:
    result = CliRunner().invoke(main, ["simulate", sub, "--help"])
    assert result.exit_code == 0
    assert "--rig-cambers DEG,DEG" in result.output
    assert "--camber" not in result.output and "--rig-camber " not in result.output
    assert "--rig-camber," not in result.output


def test_simulate_drive_help_names_the_shipped_scenario_file() -> None:
    result = CliRunner().invoke(main, ["simulate", "drive", "--help"])
    assert result.exit_code == 0
    text = " ".join(result.output.split())
    assert "examples/scenarios/motorway.toml" in text
    assert (ROOT / "examples" / "scenarios" / "motorway.toml").is_file()
    # the straight scenario's speed is a ±2 % sine, not a constant
    assert "within ±2" in text and "constant 60" not in text
