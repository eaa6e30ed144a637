"""The ``smarttire`` command line (the contract's commands; the documentation lists them).

The commands only parse arguments, call the library and print; they hold no
logic. One module per command group:

- :mod:`smarttire.cli.io`: ``info``, ``convert``
- :mod:`smarttire.cli.calibrate`: ``calibrate``
- :mod:`smarttire.cli.estimate`: ``estimate``, ``evaluate``
- :mod:`smarttire.cli.stream`: ``stream``
- :mod:`smarttire.cli.batch`: ``batch``
- :mod:`smarttire.cli.vehicle`: ``vehicle``
- :mod:`smarttire.cli.report`: ``report``, ``plot``
- :mod:`smarttire.cli.demo`: ``demo``
- :mod:`smarttire.cli.compare`: ``compare``
- :mod:`smarttire.cli.simulate`: ``simulate campaign``, ``drive``, ``world``

and :mod:`smarttire.cli.common` for what they share (argument types, the
output checks, tables of text, the model file).

Errors are handled once, in :class:`SmarttireGroup`, for every command and
sub-group below it:

- a :class:`~smarttire.errors.DataError` (bad data) or an :class:`OSError` (a
  missing or unreadable file) prints one line, ``smarttire: error: FILE: what
  is wrong (what to do)``, on stderr and exits with status 1;
- bad usage is click's: a message and exit status 2;
- an interrupt (Ctrl-C, SIGINT) exits with status 130: here with ``smarttire:
  interrupted``, before and after the command (the program's start-up and
  end) at once and silently (:mod:`smarttire.interrupt`);
- ``--debug`` (or ``SMARTTIRE_DEBUG=1``) shows the full traceback instead.

No command replaces one of its own inputs (the recording, the model, a
channel map, a CSV input's sidecar), and none replaces a file that smarttire
did not write, or one of another kind (a recording where a model goes),
unless ``--force`` (:mod:`smarttire.io.outputs`): each command calls
:func:`~smarttire.cli.common.check_outputs` before any work, and every write
inside a command checks again (:func:`smarttire.io.outputs.guarding`). An
input that cannot be read (permission denied) is a failure of the data, as a
missing one: exit status 1, naming the file.

Adding a command group is one module and one line here:

1. write ``src/smarttire/cli/NAME.py`` with a ``click.command()`` or a
   ``click.group()`` (not ``@main.command()``: the module does not import
   this one), importing the library inside the function so that start-up
   stays light;
2. register it at the bottom of this file, by name, imported when used::

       main.add_lazy_command("fleet", "smarttire.cli.fleet:fleet")

It gets the error handling for free: raise ``DataError`` with the file as
``source`` (``smarttire.read`` does that already) and let it propagate; end
the message with what to do in parentheses where there is something to do.
tests/test_layers.py already puts every module of this package on the top
floor.
"""

from __future__ import annotations

import contextlib
import errno
import importlib
import warnings
from collections.abc import Iterator
from typing import Any

import click

from smarttire import __version__
from smarttire.cli.common import RECORDING, fail, load_model
from smarttire.errors import DataError
from smarttire.interrupt import EXIT_INTERRUPTED, Terminated, command_running

__all__ = ["EXIT_INTERRUPTED", "RECORDING", "SmarttireGroup", "fail", "main"]

#: The old private name of :func:`smarttire.cli.common.load_model` (benchmarks use it).
_load_model = load_model


@contextlib.contextmanager
def _warnings_as_lines() -> Iterator[None]:
    """Inside, a :class:`~smarttire.io.outputs.LeftoverFileWarning` is printed as
    ``smarttire: warning: FILE: ...``; other warnings as Python shows them."""
    from smarttire.io.outputs import LeftoverFileWarning

    shown = warnings.showwarning

    def show(message: Warning | str, category: type[Warning], *args: Any,
             **kwargs: Any) -> None:
        if issubclass(category, LeftoverFileWarning):
            click.echo(f"smarttire: warning: {message}", err=True)
        else:
            shown(message, category, *args, **kwargs)

    with warnings.catch_warnings():
        warnings.simplefilter("always", LeftoverFileWarning)
        warnings.showwarning = show
        yield


def _inputs_read_by_readers(command: click.Command) -> None:
    """Let the readers find an unreadable input: click's own check of a path's
    readability is a usage error (exit 2), where an input that cannot be read
    is a failure of the data, like a missing one (exit 1, naming the file)."""
    for param in command.params:
        if isinstance(param.type, click.Path):
            param.type.readable = False
    if isinstance(command, click.Group):
        for sub in command.commands.values():
            _inputs_read_by_readers(sub)


def _describe_os_error(exc: OSError) -> str:
    what = exc.strerror or str(exc)
    return f"{exc.filename}: {what}" if exc.filename else what


class SmarttireGroup(click.Group):
    """A click group that turns bad data into one line on stderr and exit status 1.

    It also loads sub-commands registered with :meth:`add_lazy_command` only
    when they are used, so ``smarttire info`` does not import the simulator.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.lazy_commands: dict[str, str] = {}

    def add_lazy_command(self, name: str, import_path: str) -> None:
        """Register ``module:attribute`` as the command ``name``, imported on first use."""
        self.lazy_commands[name] = import_path

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*super().list_commands(ctx), *self.lazy_commands})

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        command = super().get_command(ctx, cmd_name)
        if command is None and cmd_name in self.lazy_commands:
            module_name, _, attribute = self.lazy_commands[cmd_name].partition(":")
            command = getattr(importlib.import_module(module_name), attribute)
            if not isinstance(command, click.Command):
                raise TypeError(f"{self.lazy_commands[cmd_name]} is not a click command")
            _inputs_read_by_readers(command)
            self.add_command(command, cmd_name)
        return command

    def invoke(self, ctx: click.Context) -> Any:
        from smarttire.io.outputs import guarding

        try:
            # a SIGINT (SIGTERM) is a KeyboardInterrupt here, so cleanups run; no write
            # replaces a file smarttire did not write, unless the command's --force
            with command_running(), guarding(), _warnings_as_lines():
                return super().invoke(ctx)
        except KeyboardInterrupt as exc:
            if ctx.params.get("debug"):
                raise
            click.echo("", err=True)
            if isinstance(exc, Terminated):
                click.echo("smarttire: terminated", err=True)
                raise click.exceptions.Exit(exc.status) from None
            click.echo("smarttire: interrupted", err=True)
            raise click.exceptions.Exit(EXIT_INTERRUPTED) from None
        except DataError as exc:
            if ctx.params.get("debug"):
                raise
            fail(str(exc))
        except OSError as exc:
            if exc.errno == errno.EPIPE or ctx.params.get("debug"):
                raise  # click handles a closed pipe (``smarttire info x | head``)
            fail(_describe_os_error(exc))


@click.group(cls=SmarttireGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "-V", "--version", prog_name="smarttire")
@click.option(
    "--debug",
    is_flag=True,
    envvar="SMARTTIRE_DEBUG",
    help="Show the full traceback of an error instead of one line.",
)
def main(debug: bool) -> None:
    """Tyre load, slip angle, contact patch length, tread depth and speed
    from an in-tyre tri-axial accelerometer (Singh & Taheri)."""


# -- the command groups: one module each, imported when used --------------------------

main.add_lazy_command("batch", "smarttire.cli.batch:batch")
main.add_lazy_command("calibrate", "smarttire.cli.calibrate:calibrate")
main.add_lazy_command("calibrate-in-service", "smarttire.cli.rigfree:calibrate_in_service")
main.add_lazy_command("compare", "smarttire.cli.compare:compare")
main.add_lazy_command("convert", "smarttire.cli.io:convert")
main.add_lazy_command("demo", "smarttire.cli.demo:demo")
main.add_lazy_command("estimate", "smarttire.cli.estimate:estimate")
main.add_lazy_command("evaluate", "smarttire.cli.estimate:evaluate")
main.add_lazy_command("info", "smarttire.cli.io:info")
main.add_lazy_command("plot", "smarttire.cli.report:plot")
main.add_lazy_command("report", "smarttire.cli.report:report")
main.add_lazy_command("simulate", "smarttire.cli.simulate:simulate")
main.add_lazy_command("stream", "smarttire.cli.stream:stream")
main.add_lazy_command("vehicle", "smarttire.cli.vehicle:vehicle")
