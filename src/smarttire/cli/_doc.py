"""The command table of the README and of the documentation, made from the click commands.

One row per command (``smarttire simulate drive`` and the other sub-commands
each have theirs): its synopsis, from its arguments and required options,
and what it does, its short help (what ``smarttire --help`` lists). The
documentation's build (``docs/_ext/smarttire_docs.py``) calls
:func:`command_rows` directly; the README, static markdown, holds the table
between two markers, and a test compares it with :func:`markdown_table`.

``python -m smarttire.cli._doc`` prints the markdown table;
``python -m smarttire.cli._doc --write-readme [README.md]`` writes it between
the markers (``<!-- commands:start -->`` and ``<!-- commands:end -->``);
``--check-readme`` exits with status 1 where the README's table differs.

>>> rows = dict(command_rows())
>>> rows["smarttire convert IN OUT [OPTIONS]"]
'Convert a recording between any two formats (channel map and units included).'
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import click

__all__ = ["END", "START", "command_rows", "markdown_table", "readme_table", "replace_table",
           "synopsis"]

#: The markers around the README's command table.
START = "<!-- commands:start -->"
END = "<!-- commands:end -->"


def synopsis(command: click.Command, ctx: click.Context) -> str:
    """``smarttire estimate RECORDING -m MODEL -o OUTPUT [OPTIONS]``: the command's
    path, its arguments, its required options (with their value's name) and
    ``[OPTIONS]`` where it has others."""
    words = [ctx.command_path]
    required: list[str] = []
    others = False
    for param in command.get_params(ctx):
        if isinstance(param, click.Argument):
            words.append(param.make_metavar(ctx))
        elif isinstance(param, click.Option) and not param.hidden:
            if param.required:
                flag = min(param.opts, key=len)
                value = param.metavar or (max(param.opts, key=len).lstrip("-").upper()
                                          .replace("-", "_"))
                required.append(flag if param.is_flag else f"{flag} {value}")
            elif "--help" not in param.opts:
                others = True
    words += required
    if others:
        words.append("[OPTIONS]")
    return " ".join(words)


def command_rows(group: click.Group | None = None,
                 ctx: click.Context | None = None) -> list[tuple[str, str]]:
    """``(synopsis, short help)`` of every visible command below ``group`` (default
    ``smarttire``), depth first in the order ``--help`` lists them."""
    if group is None:
        from smarttire.cli import main

        group = main
    if ctx is None:
        ctx = click.Context(group, info_name="smarttire", **group.context_settings)
    rows: list[tuple[str, str]] = []
    for name in group.list_commands(ctx):
        command = group.get_command(ctx, name)
        if command is None or command.hidden:
            continue
        sub = click.Context(command, info_name=name, parent=ctx)
        if isinstance(command, click.Group):
            rows += command_rows(command, sub)
        else:
            rows.append((synopsis(command, sub), command.get_short_help_str(limit=500)))
    return rows


def markdown_table(rows: list[tuple[str, str]] | None = None) -> str:
    """The rows as a markdown table (``|`` inside a cell escaped)."""
    rows = command_rows() if rows is None else rows
    lines = ["| command | what |", "|---|---|"]
    for usage, what in rows:
        cell, text = usage.replace("|", "\\|"), what.replace("|", "\\|")
        lines.append(f"| `{cell}` | {text} |")
    return "\n".join(lines)


def _span(text: str) -> tuple[int, int]:
    start, end = text.find(START), text.find(END)
    if start < 0 or end < start:
        raise ValueError(f"the README has no {START} ... {END} markers around its command table")
    return start + len(START), end


def readme_table(text: str) -> str:
    """The README's command table: what stands between the markers, stripped."""
    start, end = _span(text)
    return text[start:end].strip()


def replace_table(text: str, table: str | None = None) -> str:
    """``text`` with the table between the markers replaced by ``table`` (default the
    generated one)."""
    start, end = _span(text)
    table = markdown_table() if table is None else table
    return f"{text[:start]}\n{table}\n{text[end:]}"


def _main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m smarttire.cli._doc",
                                     description="The command table, from the click commands.")
    action = parser.add_mutually_exclusive_group()
    action.add_argument("--write-readme", metavar="README", nargs="?", const="README.md",
                        help="write the table between the markers of README (README.md)")
    action.add_argument("--check-readme", metavar="README", nargs="?", const="README.md",
                        help="exit 1 where the table of README (README.md) differs")
    args = parser.parse_args(argv)
    table = markdown_table()
    if args.write_readme:
        path = Path(args.write_readme)
        path.write_text(replace_table(path.read_text(encoding="utf-8"), table), encoding="utf-8")
        print(f"wrote the command table ({table.count(chr(10)) - 1} commands) to {path}")
    elif args.check_readme:
        path = Path(args.check_readme)
        if readme_table(path.read_text(encoding="utf-8")) != table:
            print(f"{path}: the command table differs from the commands' (run python -m "
                  f"smarttire.cli._doc --write-readme {path})", file=sys.stderr)
            return 1
        print(f"{path}: the command table is the commands'")
    else:
        print(table)
    return 0


if __name__ == "__main__":
    sys.exit(_main())
