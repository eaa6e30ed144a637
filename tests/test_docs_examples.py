"""Every command example of the README and the guide names commands and options that
exist; the shipped examples (a channel map, a scenario file) work; and the
messages that point to them say what to do next."""

from __future__ import annotations

import csv
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import click
import numpy as np
import pytest
from click.testing import CliRunner

from smarttire.cli import main

ROOT = Path(__file__).parents[1]
EXAMPLES = ROOT / "examples"
CHANNEL_MAP = EXAMPLES / "channel_maps" / "vehicle_logger.toml"
SCENARIO = EXAMPLES / "scenarios" / "motorway.toml"
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs" / "guide").glob("*.rst"))]
G = 9.80665


# -- the examples in the text ------------------------------------------------------------


@dataclass(frozen=True)
class Example:
    """One ``smarttire ...`` command line of a document: from a shell block (a command
    to run) or inline (a synopsis, with placeholders, [optional] parts and a|b)."""

    document: str
    line: int
    text: str
    block: bool

    @property
    def id(self) -> str:
        return f"{self.document}:{self.line}"


_SHELL_BLOCK_MD = re.compile(r"^```(?:sh|bash|console|shell)\n(.*?)^```", re.M | re.S)
_SHELL_BLOCK_RST = re.compile(
    r"^( *)\.\. code-block:: (?:sh|bash|console|shell)\n((?:\1 +.*\n|[ \t]*\n)+)", re.M)
_INLINE_MD = re.compile(r"(?<!`)`(smarttire [^`]+)`(?!`)")
_INLINE_RST = re.compile(r"``(smarttire [^`]+)``")


def _line_of(text: str, position: int) -> int:
    return text.count("\n", 0, position) + 1


def _commands_of_block(body: str) -> list[tuple[int, str]]:
    """``(line offset, command)`` of each ``smarttire`` command of a shell block:
    prompts, comments and continuations handled; ``a && b``, ``a | b``, ``a &``
    split."""
    out = []
    lines = body.splitlines()
    i = 0
    while i < len(lines):
        start = i
        line = lines[i]
        while line.rstrip().endswith("\\") and i + 1 < len(lines):
            i += 1
            line = line.rstrip()[:-1] + " " + lines[i].strip()
        i += 1
        line = line.strip().removeprefix("$ ")
        try:
            words = shlex.split(line, comments=True)
        except ValueError:
            words = line.split()
        command: list[str] = []
        for word in [*words, "&&"]:
            if word in {"&&", "||", "|", "&", ";"}:
                if command and command[0] == "smarttire":
                    out.append((start, shlex.join(command)))
                command = []
            else:
                command.append(word)
    return out


def _examples() -> list[Example]:
    out = []
    for path in DOCUMENTS:
        text = path.read_text(encoding="utf-8")
        name = path.relative_to(ROOT).as_posix()
        md = path.suffix == ".md"
        for match in (_SHELL_BLOCK_MD if md else _SHELL_BLOCK_RST).finditer(text):
            body = match.group(1 if md else 2)
            first = _line_of(text, match.start(1 if md else 2))
            for offset, command in _commands_of_block(body):
                out.append(Example(name, first + offset, command, block=True))
        for match in (_INLINE_MD if md else _INLINE_RST).finditer(text):
            inline = " ".join(match.group(1).split())
            out.append(Example(name, _line_of(text, match.start()), inline, block=False))
    return out


EXAMPLES_IN_TEXT = _examples()
_OPTION = re.compile(r"^(--?[A-Za-z][\w-]*)(=.*)?$")


def _resolve(words: list[str]) -> tuple[click.Command, click.Context, list[str]]:
    """The command that ``smarttire WORDS`` runs, its context, and the words after its
    name. Raises ``click.UsageError`` for an unknown command or global option."""
    global_words = []
    while words and words[0].startswith("-"):
        global_words.append(words.pop(0))
    known = _option_names(main, click.Context(main, info_name="smarttire",
                                              **main.context_settings))
    for word in global_words:
        if word.split("=")[0] not in known:
            raise click.NoSuchOption(word.split("=")[0])
    ctx = main.make_context("smarttire", [*global_words, "--help"] if not words else
                            global_words, resilient_parsing=True)
    command: click.Command = main
    while isinstance(command, click.Group) and words:
        name = words[0]
        if name.isupper() or name in {"...", "…"}:  # smarttire COMMAND --help
            return command, ctx, []
        sub = command.get_command(ctx, name)
        if sub is None:
            raise click.UsageError(f"no command {name!r} under {ctx.command_path!r}")
        words = words[1:]
        command = sub
        ctx = click.Context(sub, info_name=name, parent=ctx)
    return command, ctx, words


def _option_names(command: click.Command, ctx: click.Context) -> set[str]:
    names = set()
    for param in command.get_params(ctx):
        if isinstance(param, click.Option):
            names |= {*param.opts, *param.secondary_opts}
    return names


def check_example(example: Example) -> None:
    """Raise ``click.UsageError`` where the example names a command or an option that
    does not exist (or, for a shell block's command, where click cannot parse it)."""
    if example.block:
        words = shlex.split(example.text)[1:]
    else:
        words = re.split(r"[\s\[\]]+", example.text.replace("\\|", "|"))[1:]
        words = [piece for word in words if word for piece in word.split("|") if piece]
    command, ctx, rest = _resolve(list(words))
    known = _option_names(command, ctx)
    for word in rest:
        match = _OPTION.match(word)
        if match and match.group(1) not in known:
            raise click.NoSuchOption(match.group(1), ctx=ctx)
    if example.block and not isinstance(command, click.Group) and "--help" not in rest:
        # a command to run gives every required option
        given = {m.group(1) for m in map(_OPTION.match, rest) if m}
        for param in command.get_params(ctx):
            if isinstance(param, click.Option) and param.required and not given & {
                    *param.opts, *param.secondary_opts}:
                raise click.MissingParameter(ctx=ctx, param=param)
        # and click parses it as it would run it (values and files are left to the run)
        command.make_context(ctx.info_name, list(rest), parent=ctx.parent,
                             resilient_parsing=True)


def test_the_documents_have_examples_to_check() -> None:
    docs = {e.document for e in EXAMPLES_IN_TEXT}
    assert "README.md" in docs and "docs/guide/estimating.rst" in docs
    assert sum(e.block for e in EXAMPLES_IN_TEXT) >= 10
    assert sum(not e.block for e in EXAMPLES_IN_TEXT) >= 10


@pytest.mark.parametrize("example", EXAMPLES_IN_TEXT, ids=[e.id for e in EXAMPLES_IN_TEXT])
def test_every_example_names_commands_and_options_that_exist(example: Example) -> None:
    try:
        check_example(example)
    except click.UsageError as exc:
        pytest.fail(f"{example.id}: `{example.text}`: {exc.format_message()}")


@pytest.mark.parametrize(("text", "block"), [
    ("smarttire simulate world OUTDIR --seed 0 --rig-cambers=-2,2", False),
    ("smarttire simulate world out/ --rig-cambers=-2,2", True),
])
def test_the_spelling_that_works_passes(text: str, block: bool) -> None:
    check_example(Example("x", 1, text, block))


@pytest.mark.parametrize(("text", "block"), [
    ("smarttire simulate world OUTDIR --seed 0 --rig-camberz=-2,2", False),
    ("smarttire simulate campaign out/ --cambers -2,2", True),
    ("smarttire estimate RECORDING -m MODEL.json [--metod NAME]", False),
    ("smarttire simulate drives out.parquet", True),
    ("smarttire plot table.parquet", True),  # -o is required
    ("smarttire --degug info x.parquet", True),
])
def test_a_wrong_example_fails(text: str, block: bool) -> None:
    with pytest.raises(click.UsageError):
        check_example(Example("x", 1, text, block))


def test_shell_blocks_are_split_into_commands() -> None:
    body = ("   $ smarttire info a.csv | head\n"
            "   smarttire calibrate-in-service a b c \\\n       d -o out/  # four\n"
            "   dask scheduler & smarttire batch f/ -m m.json -o o/\n")
    assert [c for _, c in _commands_of_block(body)] == [
        "smarttire info a.csv", "smarttire calibrate-in-service a b c d -o out/",
        "smarttire batch f/ -m m.json -o o/"]


# -- the scenario file that `simulate drive --help` points to --------------------------


def test_the_shipped_scenario_file_runs(tmp_path: Path) -> None:
    out = tmp_path / "motorway.parquet"
    result = CliRunner().invoke(main, ["simulate", "drive", str(out), "--scenario-file",
                                       str(SCENARIO), "--duration", "1"])
    assert result.exit_code == 0, result.output
    assert "straight" in result.output
    import smarttire

    rec = smarttire.read(out)
    assert rec.duration == pytest.approx(1.0, abs=1e-3)
    assert rec.constant("camber") == -1.0 and rec.metadata["tire"]["size"] == "205/55R16"
    assert float(np.median(rec["speed"])) == pytest.approx(33.3, rel=0.03)
    assert float(np.median(rec["tread_depth"])) == 4.0


# -- the example channel map, and the range `info` checks ---------------------------------


def _logger_csv(path: Path) -> Path:
    """The sample drive (60 km/h) in the example channel map's names and units."""
    from smarttire import sample_data

    rec = sample_data.drive()
    columns = {"Time_ms": rec["time"] * 1000.0, "AccZ": -rec["acc_radial"] / G,
               "AccX": rec["acc_tangential"] / G, "AccY": rec["acc_lateral"] / G,
               "WheelSpeed": rec["speed"] * 3.6, "Fz_wheel": rec["load"] / 4.4482216152605,
               "SlipAngle": np.radians(rec["slip_angle"])}
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(columns)
        writer.writerows(zip(*columns.values(), strict=True))
    return path


def _with_range(tmp_path: Path, g: float) -> Path:
    text = CHANNEL_MAP.read_text(encoding="utf-8")
    changed = re.sub(r"(?m)^range = .*$", f"range = {g}", text)
    assert changed != text
    path = tmp_path / f"map_{g:g}.toml"
    path.write_text(changed, encoding="utf-8")
    return path


def test_the_example_channel_map_reads_a_60_kmh_drive_unsaturated(tmp_path: Path) -> None:
    from smarttire import sample_data

    run = _logger_csv(tmp_path / "logger_run.csv")
    model = tmp_path / "model.json"
    sample_data.model().save(model)
    info = CliRunner().invoke(main, ["info", str(run), "--channels", str(CHANNEL_MAP)])
    assert info.exit_code == 0, info.output
    assert "declared range" not in info.output
    table = tmp_path / "table.csv"
    result = CliRunner().invoke(main, ["estimate", str(run), "--channels", str(CHANNEL_MAP),
                                       "-m", str(model), "-o", str(table)])
    assert result.exit_code == 0, result.output
    with table.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) > 30
    assert not [r for r in rows if "saturation" in r["flags"]]


def test_info_says_when_the_declared_range_is_below_the_drive(tmp_path: Path) -> None:
    run = _logger_csv(tmp_path / "logger_run.csv")
    result = CliRunner().invoke(main, ["info", str(run), "--channels",
                                       str(_with_range(tmp_path, 200))])
    assert result.exit_code == 0
    warning = " ".join(result.stderr.split())
    assert f"smarttire: warning: {run}: the sensor's declared range, ±200 g" in warning
    assert "acc_radial reaches 341 g" in warning
    assert "61 km/h on a 0.338 m tyre" in warning and "3-4 v²/R" in warning
    assert "[sensor] range" in warning
    # and in --json too (on stderr: the JSON stays one object)
    as_json = CliRunner().invoke(main, ["info", str(run), "--json", "--channels",
                                        str(_with_range(tmp_path, 200))])
    assert "declared range" in as_json.stderr and "declared range" not in as_json.stdout


def test_the_speed_alone_says_the_range_is_too_small(tmp_path: Path) -> None:
    """A recording whose peaks clip below the range (a logger that stores clipped
    values) still gets the note: the top speed implies more than the range."""
    from smarttire.cli.io import range_note

    summary = {"metadata": {"sensor": {"range": 300.0}, "tire": {"size": "225/60R16"}},
               "channels": {"acc_radial": {"min": 0.0, "max": 250.0 * G}},
               "ranges": {"speed": {"unit": "m/s", "max": 30.0}}}
    note = range_note(summary)
    assert note is not None and "108 km/h on a 0.338 m tyre" in note
    assert "reaches" not in note
    summary["ranges"]["speed"]["max"] = 10.0
    assert range_note(summary) is None
    summary["ranges"]["speed"]["max"] = 1e200  # a damaged file: no overflow, no note
    assert range_note(summary) is None
    del summary["metadata"]["sensor"]
    assert range_note(summary) is None


def test_info_prints_the_duration_to_the_millisecond(tmp_path: Path) -> None:
    run = _logger_csv(tmp_path / "logger_run.csv")  # 30000 samples at 5 kHz: 5.9998 s
    result = CliRunner().invoke(main, ["info", str(run), "--channels", str(CHANNEL_MAP)])
    assert re.search(r"(?m)^duration +6 s$", result.output), result.output


# -- messages that say what to do next ----------------------------------------------------


def test_foreign_column_names_point_to_a_channel_map(tmp_path: Path) -> None:
    run = _logger_csv(tmp_path / "logger_run.csv")
    result = CliRunner().invoke(main, ["info", str(run)])
    assert result.exit_code == 1
    message = " ".join(result.stderr.split())
    assert message.startswith(f"smarttire: error: {run}: missing columns")
    assert "--channels MAP.toml" in message
    assert "examples/channel_maps/vehicle_logger.toml" in message
    assert message.count("\n") == 0


def test_a_recording_without_pressure_says_how_to_give_one(tmp_path: Path) -> None:
    from smarttire import io, sample_data

    rec = sample_data.drive()
    channels = {n: rec[n] for n in rec.channel_names if n != "pressure"}
    from smarttire.recording import Recording

    path = io.write(Recording(channels, rec.sample_rate, {"tire": rec.metadata["tire"]}),
                    tmp_path / "run.csv")
    model = tmp_path / "model.json"
    sample_data.model().save(model)
    result = CliRunner().invoke(main, ["estimate", str(path), "-m", str(model),
                                       "-o", str(tmp_path / "t.csv")])
    assert result.exit_code == 1
    message = " ".join(result.stderr.split())
    assert "give --pressure 2.2bar, a pressure column, or a `pressure` constant in the " \
           "sidecar" in message, message


# -- `make test` prints no stray lines ---------------------------------------------------------


def test_numexpr_is_configured_and_says_nothing() -> None:
    code = ("import logging; logging.basicConfig(level=logging.INFO); import numexpr")
    pytest.importorskip("numexpr")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=dict(os.environ), timeout=120)
    assert done.returncode == 0, done.stderr
    assert "NumExpr" not in done.stderr, done.stderr


def test_local_cluster_leaves_port_8787_alone() -> None:
    pytest.importorskip("dask.distributed")
    from smarttire.batch import local_cluster

    with local_cluster(1) as cluster:
        assert cluster.scheduler.http_server.port != 8787
