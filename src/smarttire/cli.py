"""The ``smarttire`` command line (the contract's commands; the documentation lists them).

The commands only parse arguments, call the library and print; they hold no
logic. Errors are handled once, in :class:`SmarttireGroup`, for every command
and sub-group below it:

- a :class:`~smarttire.errors.DataError` (bad data) or an :class:`OSError` (a
  missing or unreadable file) prints one line, ``smarttire: error: <file>:
  <what is wrong>``, on stderr and exits with status 1;
- bad usage is click's: a message and exit status 2;
- an interrupt (Ctrl-C, SIGINT) exits with status 130;
- ``--debug`` (or ``SMARTTIRE_DEBUG=1``) shows the full traceback instead.

No command replaces one of its own inputs (the recording, the model, a
channel map, a CSV input's sidecar), and none replaces a ``NAME.json`` that is
not a recording's sidecar unless ``--force``: the checks run before any work,
also for the commands of other modules (``convert``, ``simulate drive``).

Adding a command is one of::

    @main.command()
    @click.argument("recording", type=RECORDING)
    def estimate(recording: Path) -> None: ...

    main.add_command(other_group)                          # imported now
    main.add_lazy_command("simulate", "smarttire.simulate.cli:simulate")  # on use

and it gets the error handling for free: raise ``DataError`` with the file as
``source`` (``smarttire.read`` does that already) and let it propagate.
"""

from __future__ import annotations

import copy
import errno
import functools
import importlib
import json
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

import click
import numpy as np

from smarttire import __version__
from smarttire.errors import DataError

__all__ = ["RECORDING", "SmarttireGroup", "fail", "main"]

#: The click type of a recording argument. Existence is checked by the reader,
#: so that a missing file is a failure of the data (exit 1), as the contract says.
RECORDING = click.Path(path_type=Path)


#: Exit status after an interrupt (SIGINT): 128 + its number, as shells report it.
EXIT_INTERRUPTED = 130


def fail(message: str) -> NoReturn:
    """Print ``smarttire: error: <message>`` (one line) on stderr and exit with status 1."""
    from smarttire.io._files import plain_message

    click.echo(f"smarttire: error: {plain_message(' '.join(message.split()))}", err=True)
    raise click.exceptions.Exit(1)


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
            command = _with_output_checks(cmd_name, command)
            self.add_command(command, cmd_name)
        return command

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            if ctx.params.get("debug"):
                raise
            click.echo("", err=True)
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


# -- outputs never replace what the user has ------------------------------------------

FORCE_HELP = ("With a .csv output: replace a NAME.json beside it even if it is not a "
              "recording's sidecar (a model file, say).")
FORCE_TABLE_HELP = ("Write the table even over a CSV recording (a NAME.csv whose NAME.json is "
                    "a recording's sidecar).")


def _force_option() -> click.Option:
    return click.Option(["--force"], is_flag=True, help=FORCE_HELP)


def check_outputs(
    output: Path,
    inputs: list[tuple[str, Path | None]],
    kind: str,
    force: bool,
) -> None:
    """Refuse, before any work, an output that would replace what the user has.

    Parameters
    ----------
    output : Path
        The file the command writes.
    inputs : list of (str, Path or None)
        What each input is and its path (a CSV's sidecar counts too).
    kind : str
        What is written: ``"recording"`` (a CSV also writes its sidecar),
        ``"table"`` (a per-revolution table), ``"model"`` (JSON) or another
        word (``"html"``: only the inputs are protected).
    force : bool
        ``--force``: replace a foreign sidecar, a CSV recording by a table,
        a recording's sidecar by a model. Never an input.

    Raises
    ------
    DataError
        Naming the output (or the sidecar it would replace).
    """
    from smarttire.io import csv as csv_format
    from smarttire.io._files import check_not_an_input
    from smarttire.io.tables import check_table_path

    outputs = [output]
    csv_output = output.suffix.lower() == ".csv"
    if kind in ("recording", "table") and csv_output:  # a CSV table has a sidecar too
        outputs.append(csv_format.sidecar_path(output))
    check_not_an_input(outputs, inputs)
    if kind == "recording" and csv_output:
        csv_format.check_sidecar(output, force)
    elif kind == "table":
        check_table_path(output, force)
    elif kind == "model":
        csv_format.check_not_a_sidecar(output, force)


#: Commands of other modules whose output the group checks before they run:
#: name -> (sub-command or "", output parameter, {input parameter: what it is}).
CHECKED_COMMANDS: dict[str, tuple[str, str, dict[str, str]]] = {
    "convert": ("", "destination", {"source": "the recording", "channel_map": "the channel map"}),
    "simulate": ("drive", "outfile", {}),
}


def _checked_callback(
    callback: Callable[..., Any], output: str, inputs: dict[str, str]
) -> Callable[..., Any]:
    @functools.wraps(callback)
    def checked(*args: Any, force: bool = False, **kwargs: Any) -> Any:
        from smarttire.io._files import replacing_foreign_files

        if kwargs.get(output) is not None:
            check_outputs(Path(kwargs[output]),
                          [(what, kwargs.get(name)) for name, what in inputs.items()],
                          "recording", force)
        with replacing_foreign_files(force):
            return callback(*args, **kwargs)

    return checked


def _with_output_checks(name: str, command: click.Command) -> click.Command:
    """``command`` (of another module) with the output checks and ``--force``.

    A copy is returned: the other module's command object is left as it is.
    """
    if name not in CHECKED_COMMANDS:
        return command
    sub, output, inputs = CHECKED_COMMANDS[name]
    target = command
    if sub:
        if not isinstance(command, click.Group) or sub not in command.commands:
            return command
        target = command.commands[sub]
    if target.callback is None:
        return command
    checked = copy.copy(target)
    checked.params = [*target.params, _force_option()]
    checked.callback = _checked_callback(target.callback, output, inputs)
    if not sub:
        return checked
    assert isinstance(command, click.Group)
    group = copy.copy(command)
    group.commands = {**command.commands, sub: checked}
    return group


# -- info ------------------------------------------------------------------------


def _number(value: float | None) -> str:
    if value is None:
        return "all NaN"
    if math.isfinite(value) and value == int(value) and abs(value) < 1e15:
        return str(int(value))
    return f"{value:.6g}"


def _table(rows: list[list[str]], right: set[int]) -> list[str]:
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return [
        "  ".join(
            cell.rjust(w) if i in right else cell.ljust(w)
            for i, (cell, w) in enumerate(zip(row, widths, strict=True))
        ).rstrip()
        for row in rows
    ]


def format_summary(path: Path, summary: dict[str, Any]) -> str:
    """The text ``smarttire info`` prints for :meth:`Recording.summary`."""
    rate = f"{_number(summary['sample_rate'])} Hz"
    if summary["sample_rate_inferred"]:
        rate += " (inferred from the median time step)"
    gaps = str(summary["n_gaps"])
    if summary["n_gaps"]:
        gaps += f", longest {_number(summary['longest_gap'])} s"
    lines = _table(
        [
            ["file", f"{path} ({path.suffix.lstrip('.').lower()})"],
            ["n_samples", str(summary["n_samples"])],
            ["duration", f"{_number(summary['duration'])} s"],
            ["sample_rate", rate],
            ["gaps", gaps],
        ],
        right=set(),
    )
    lines += ["", "channels"]
    rows = [["  name", "unit", "NaN", "min", "max"]]
    for name, channel in summary["channels"].items():
        rows.append(
            [f"  {name}", channel["unit"], str(channel["n_nan"]),
             _number(channel["min"]), _number(channel["max"])]
        )
    lines += _table(rows, right={2, 3, 4})
    lines += ["", "inputs and labels"]
    if summary["ranges"]:
        rows = [["  name", "unit", "from", "min", "max"]]
        for name, rng in summary["ranges"].items():
            rows.append(
                [f"  {name}", rng["unit"], rng["source"], _number(rng["min"]),
                 _number(rng["max"])]
            )
        lines += _table(rows, right={3, 4})
    else:
        lines.append("  none")
    lines += ["", "metadata"]
    metadata = summary["metadata"]
    lines += [f"  {key}: {json.dumps(value)}" for key, value in metadata.items()] or ["  none"]
    lines += ["", "processing"]
    steps = summary["processing"]
    lines += [f"  {i}. {step}" for i, step in enumerate(steps, 1)] or ["  none"]
    return "\n".join(lines)


CHANNELS_OPTION = click.option(
    "--channels", "channel_map", type=click.Path(path_type=Path), default=None,
    help="Channel map (TOML) for a logger's own channel names and units.",
)


@main.command()
@click.argument("recording", type=RECORDING)
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
@CHANNELS_OPTION
def info(recording: Path, as_json: bool, channel_map: Path | None) -> None:
    """Summarise RECORDING: channels with units, NaN counts, duration, sample
    rate, gaps, ranges of the inputs and labels, metadata and processing history."""
    from smarttire.io import read

    if recording.suffix.lower() == ".json" and _is_model_file(recording):
        model = _load_model(recording)
        if as_json:
            click.echo(json.dumps({"file": str(recording), "chosen": model.chosen,
                                   "selection": model.selection}, indent=2))
        else:
            click.echo(format_model(model))
        return
    summary = read(recording, channel_map).summary()
    if as_json:
        click.echo(json.dumps({"file": str(recording), **summary}, indent=2))
    else:
        click.echo(format_summary(recording, summary))


# -- calibrate, estimate, evaluate -------------------------------------------------


def _load_model(path: Path) -> Any:
    from smarttire.estimators.model import CalibratedModel

    return CalibratedModel.load(path)


def _is_model_file(path: Path) -> bool:
    try:
        with open(path, encoding="utf-8", errors="replace") as f:  # bytes from anywhere
            head = f.read(4096)
    except OSError:
        return False
    return '"smarttire-model"' in head


def _warn(messages: list[str], source: Path) -> None:
    from smarttire.io._files import plain_message

    for message in messages:
        click.echo(f"smarttire: warning: {source}: {plain_message(message)}", err=True)


def format_selection(model: Any) -> str:
    """Per method: its quantity, cross-validated error (mean, 95th percentile), chosen."""
    rows = [["quantity", "method", "CV error mean", "CV p95", "unit", "held out", "chosen"]]
    chosen_by = {name: out for out, name in model.chosen.items()}
    order = {"load": 0, "tread_depth": 1, "slip_angle": 2}
    scored = sorted(model.selection.items(),
                    key=lambda kv: (order.get(kv[1].get("quantity", ""), 9),
                                    _sort_key(kv[1].get("cv_error_mean"))))
    for name, score in scored:
        rows.append([
            str(score.get("quantity", "")), name, _fmt(score.get("cv_error_mean")),
            _fmt(score.get("cv_error_p95")), str(score.get("unit", "")),
            str(score.get("n_held_out", "")), chosen_by.get(name, ""),
        ])
    for name in model.methods:
        if name not in model.selection:
            rows.append([model.methods[name].quantity, name, "-", "-", "", "0",
                         chosen_by.get(name, "")])
    lines = _table(rows, right={2, 3, 5})
    for name, why in model.skipped.items():
        lines.append(f"not fitted: {name}: {why}")
    return "\n".join(lines)


def _sort_key(value: Any) -> float:
    return float(value) if isinstance(value, int | float) and math.isfinite(value) else math.inf


def _fmt(value: Any) -> str:
    if not isinstance(value, int | float) or not math.isfinite(value):
        return "-"
    return f"{value:.3g}"


def model_notes(model: Any) -> list[str]:
    """What each fitted method's calibration could not identify (terms left out)."""
    from smarttire.report.sections import model_notes as notes

    return notes(model)


def format_model(model: Any) -> str:
    """What a model file holds: per output its method and expected error, the
    cross-validation table, the paper's fits, and the campaign."""
    rows = [["output", "method", "expected error (CV mean)", "95th percentile"]]
    for output in ("load", "tread_depth", "slip_angle", "load_contact_length"):
        name = model.chosen.get(output)
        if name is None:
            rows.append([output, "-", "not available", ""])
            continue
        score = model.selection.get(name, {})
        unit = score.get("unit", "")
        mean = _fmt(score.get("cv_error_mean"))
        rows.append([output, name, f"{mean} {unit}".strip() if mean != "-" else "not scored",
                     f"{_fmt(score.get('cv_error_p95'))} {unit}".strip()])
    lines = _table(rows, right=set())
    lines += ["", "cross-validation on held-out campaign conditions:"]
    lines += ["  " + line for line in format_selection(model).splitlines()]
    fits = [["paper's fit", "target", "R²", "RMSE", "unit", "n"]]
    parts = [
        ("deflection (eq. 1)", "radial_deflection", model.deflection, "mm", 1e3),
        ("contact_length", "contact_length", model.contact_length, "mm", 1e3),
        ("slip_angle (MLR)", "slip_angle", model.slip_angle, "deg", 1.0),
        ("tread_depth", "contact_length", model.tread_depth, "mm", 1e3),
    ]
    for name, target, sub, unit, scale in parts:
        if sub is None:
            fits.append([name, target, "-", "-", "-", "not fitted"])
            continue
        stats = sub.stats_
        r2, rmse, n = stats.get("r2"), stats.get("rmse"), stats.get("n")
        fits.append([name, target,
                     f"{r2:.4f}" if isinstance(r2, int | float) else "-",
                     f"{rmse * scale:.4g}" if isinstance(rmse, int | float) else "-",
                     unit, str(n) if isinstance(n, int) else _fmt(n)])
    lines += ["", *_table(fits, right={2, 3, 5})]
    lines += [f"note: {note}" for note in model_notes(model)]
    campaign = model.campaign
    lines.append("")
    lines.append(
        f"campaign: {campaign.get('n_recordings', '?')} recordings, "
        f"{campaign.get('n_clean_revolutions', '?')} clean revolutions of "
        f"{campaign.get('n_revolutions', '?')}"
    )
    for name, (lo, hi) in campaign.get("range", {}).items():
        lines.append(f"  {name}: {_number(lo)} .. {_number(hi)}")
    if model.rolling_circumference:
        lines.append(f"rolling circumference: {model.rolling_circumference * 1e3:.1f} mm")
    return "\n".join(lines)


def _parse_use(text: str | None) -> dict[str, str]:
    if not text:
        return {}
    out = {}
    for item in text.split(","):
        output, sep, name = item.partition("=")
        if not sep or not output.strip() or not name.strip():
            raise click.BadParameter(f"{item!r}: expected OUTPUT=METHOD", param_hint="'--use'")
        out[output.strip()] = name.strip()
    return out


@main.command()
@click.argument("campaign", nargs=-1, required=False, type=click.Path(path_type=Path))
@click.option("-o", "--output", "output", required=True, type=click.Path(path_type=Path),
              help="Model file to write (JSON).")
@click.option("--prior", default=None, metavar="SIZE",
              help="No campaign: the model from the tyre's designation (225/60R16) and "
                   "--pressure (2.4 bar, 35psi, 240kPa), by the size prior.")
@click.option("--pressure", "prior_pressure", default=None, help="Pressure, with --prior.")
@click.option("--methods", default="all", show_default=True,
              help="Candidate methods (comma-separated names, or 'all'; see `smarttire "
                   "compare`). Each is fitted and cross-validated.")
@click.option("--use", default=None, metavar="OUTPUT=METHOD,...",
              help="Override the cross-validated choice, e.g. "
                   "'load=deflection_rls,slip_angle=lateral_mlr'.")
@CHANNELS_OPTION
@click.option("--force", is_flag=True,
              help="Write the model file even where a CSV recording's sidecar NAME.json is "
                   "(beside NAME.csv).")
def calibrate(campaign: tuple[Path, ...], output: Path, methods: str, use: str | None,
              channel_map: Path | None, force: bool, prior: str | None,
              prior_pressure: str | None) -> None:
    """Fit every method CAMPAIGN (folders or recording files) supports, choose
    per quantity by grouped cross-validation, and write MODEL.json."""
    if prior is not None or prior_pressure is not None or not campaign:
        from smarttire.rigfree_cli import calibrate_prior

        return calibrate_prior(campaign, output, prior, prior_pressure, force)
    from smarttire.pipeline import calibrate as run
    from smarttire.pipeline import campaign_files, campaign_notes
    from smarttire.progress import progress_factory

    choice = _parse_use(use)
    try:
        files = campaign_files(list(campaign))
    except DataError:
        files = []  # the calibration below says what is wrong with the campaign
    check_outputs(output, [("the channel map", channel_map),
                           *(("the recording", f) for f in files)], "model", force)
    for folder, note in campaign_notes(list(campaign)):
        _warn([note], folder)
    try:
        model = run(list(campaign), methods=methods, use=choice,
                    progress=progress_factory("calibrate"), channels=channel_map)
    except KeyError as exc:
        raise click.BadParameter(str(exc.args[0]),
                                 param_hint="'--use'" if use else "'--methods'") from None
    model.save(output)
    click.echo(format_model(model))
    click.echo(f"wrote {output}")


@main.command()
@click.argument("recording", type=RECORDING)
@click.option("-m", "--model", "model_path", required=True, type=click.Path(path_type=Path),
              help="Model file from `smarttire calibrate`.")
@click.option("-o", "--output", "output", required=True, type=click.Path(path_type=Path),
              help="Per-revolution table to write (.csv, .parquet or .mf4, with units).")
@click.option("--method", default=None,
              help="A method of the model file to fill its quantity's column instead of "
                   "the cross-validated choice.")
@CHANNELS_OPTION
@click.option("--force", is_flag=True, help=FORCE_TABLE_HELP)
@click.option("--attach", is_flag=True,
              help="RECORDING is MDF 4: write -o OUT.mf4 as a copy of it with the estimates "
                   "added as channels smarttire.NAME (units, descriptions) on its time "
                   "base, for an MDF viewer to overlay on the raw signals.")
@click.option("--in-memory", is_flag=True,
              help="Read the whole recording into memory first (the default reads it in "
                   "blocks and writes the table as it goes: the same table, with memory "
                   "that does not grow with the recording's length).")
def estimate(recording: Path, model_path: Path, output: Path, method: str | None,
             channel_map: Path | None, force: bool, attach: bool, in_memory: bool) -> None:
    """Estimate load, slip angle, contact length, tread depth and speed per
    revolution of RECORDING, and write the per-revolution table."""
    from smarttire.io import read
    from smarttire.io.tables import TABLE_EXTENSIONS, attach_table, check_attach, write_table
    from smarttire.pipeline import estimate as run
    from smarttire.pipeline import estimate_channels

    if output.suffix.lower() not in TABLE_EXTENSIONS:
        raise click.BadParameter(
            f"{output}: the table is written as .csv, .parquet or .mf4", param_hint="'-o'"
        )
    if attach:
        check_attach(recording, output)
    check_outputs(output, [("the recording", recording), ("the model file", model_path),
                           ("the channel map", channel_map)], "table", force)
    model = _load_model(model_path)
    if method is not None and method not in model.methods:
        raise click.BadParameter(
            f"method {method!r} is not in {model_path}; fitted: {', '.join(model.methods)}",
            param_hint="'--method'",
        )
    from smarttire.progress import progress_factory, stages

    if not (in_memory or attach):  # block by block, the table written as it comes
        from smarttire.io.tables import TableWriter
        from smarttire.pipeline import estimate_chunked_result

        try:
            with TableWriter(output, force=force) as table_out:
                result = estimate_chunked_result(recording, model, channels=channel_map,
                                                 method=method, sink=table_out.write,
                                                 progress=progress_factory("estimate"))
        except DataError as exc:
            raise exc.with_source(str(recording)) from None
    else:
        with stages(["read", "estimate", "write"], "estimate") as step:
            step("read")
            rec = read(recording, channel_map, columns=estimate_channels(model, method))
            step("estimate")
            try:
                result = run(rec, model, method)
            except DataError as exc:
                raise exc.with_source(str(recording)) from None
            step("write")
            if attach:
                attach_table(result.table, recording, output)
            else:
                write_table(result.table, output, force=force)
    _warn(result.warnings, recording)
    click.echo(
        f"wrote {output}: {result.n_revolutions} revolutions, {result.n_flagged} flagged"
    )


def format_evaluation(evaluation: Any) -> str:
    """The error table of ``smarttire evaluate``."""
    rows = [["quantity", "metric", "value", "unit"]]
    for quantity, metric, unit, value in evaluation.rows():
        if metric == "n":
            continue
        text = "nan" if not math.isfinite(value) else (
            str(int(value)) if unit == "rev" else f"{value:.3f}"
        )
        rows.append([quantity, metric, text, unit])
    return "\n".join(_table(rows, right={2}))


@main.command()
@click.argument("recording", type=RECORDING)
@click.option("-m", "--model", "model_path", required=True, type=click.Path(path_type=Path),
              help="Model file from `smarttire calibrate`.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@CHANNELS_OPTION
def evaluate(recording: Path, model_path: Path, as_json: bool,
             channel_map: Path | None) -> None:
    """Estimate RECORDING and print the errors against its labels: load error
    [%] and convergence [revolutions] of both load models, slip angle error
    [deg], tread depth error [mm]."""
    from smarttire.io import read
    from smarttire.pipeline import evaluate as run
    from smarttire.progress import stages

    model = _load_model(model_path)
    with stages(["read", "estimate and evaluate"], "evaluate") as step:
        step("read")
        rec = read(recording, channel_map)
        step("estimate and evaluate")
        try:
            evaluation = run(rec, model)
        except DataError as exc:
            raise exc.with_source(str(recording)) from None
    _warn(evaluation.warnings, recording)
    if not evaluation.summary:
        raise DataError("the recording has no labels to evaluate against", str(recording))
    if as_json:
        click.echo(json.dumps(evaluation.summary, indent=2))
    else:
        click.echo(format_evaluation(evaluation))


main.add_lazy_command("simulate", "smarttire.simulate.cli:simulate")
main.add_lazy_command("convert", "smarttire.io.cli:convert")
main.add_lazy_command("compare", "smarttire.compare_cli:compare")
main.add_lazy_command("calibrate-in-service", "smarttire.rigfree_cli:calibrate_in_service")


# -- report, demo -------------------------------------------------------------------


@main.command()
@click.argument("source", metavar="RECORDING|CAMPAIGN", type=click.Path(path_type=Path))
@click.option("-m", "--model", "model_path", required=True, type=click.Path(path_type=Path),
              help="Model file from `smarttire calibrate`.")
@click.option("-o", "--output", "output", required=True, type=click.Path(path_type=Path),
              help="HTML file to write (self-contained: images embedded, no network).")
def report(source: Path, model_path: Path, output: Path) -> None:
    """Write one self-contained HTML report of RECORDING (summary, estimates
    against labels, errors, flags, the model's fit) or of CAMPAIGN, a folder
    (the paper's Figures 5, 6, 9, 10, 12, 13, Table 3 and the model's fit)."""
    from smarttire.progress import progress_factory
    from smarttire.report import write_report

    if output.suffix.lower() not in (".html", ".htm"):
        raise click.BadParameter(f"{output}: the report is written as .html",
                                 param_hint="'-o'")
    model = _load_model(model_path)
    if source.is_dir():
        write_report(output, model, campaign=source, name=source.name,
                     progress=progress_factory("report"))
    else:
        from smarttire.io import read

        rec = read(source)
        try:
            write_report(output, model, recording=rec, name=source.name)
        except DataError as exc:
            raise exc.with_source(str(source)) from None
    click.echo(f"wrote {output}")


@main.command()
@click.argument("table", type=click.Path(path_type=Path))
@click.argument("recording", required=False, default=None, type=RECORDING)
@click.option("-o", "--output", "output", required=True, type=click.Path(path_type=Path),
              help="HTML file to write (plotly.js embedded: opens offline).")
@CHANNELS_OPTION
def plot(table: Path, recording: Path | None, output: Path,
         channel_map: Path | None) -> None:
    """Draw the per-revolution TABLE of `smarttire estimate` as an interactive
    HTML page: every estimate against time and against the distance rolled,
    with its ±2σ band, the flagged revolutions marked, and zoom and hover.
    With RECORDING (the drive the table came from), its labels are overlaid."""
    from smarttire.io.tables import read_table
    from smarttire.report.interactive import label_columns, write_interactive

    if output.suffix.lower() not in (".html", ".htm"):
        raise click.BadParameter(f"{output}: the plot is written as .html", param_hint="'-o'")
    check_outputs(output, [("the table", table), ("the recording", recording),
                           ("the channel map", channel_map)], "html", False)
    frame = read_table(table)
    labels = None
    if recording is not None:
        from smarttire.io import read

        labels = label_columns(read(recording, channel_map), frame)
        if labels.empty:
            click.echo(f"smarttire: warning: {recording}: no labels (load, slip_angle, "
                       "tread_depth) to overlay", err=True)
    write_interactive(output, frame, table.name, labels)
    click.echo(f"wrote {output}")


@main.command()
@click.argument("outdir", required=False, default=Path("demo-output"),
                type=click.Path(file_okay=False, path_type=Path))
@click.option("--quick", is_flag=True,
              help="A shorter report: the same campaign and drives (so the same table), "
                   "without each drive's own sections.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the campaign.")
def demo(outdir: Path, quick: bool, seed: int) -> None:
    """The whole story on built-in data: simulate a campaign, calibrate, estimate
    and evaluate drives the model never saw, print the table "paper vs
    smarttire", and write the figures and report.html to OUTDIR (default
    demo-output)."""
    from smarttire.demo import run_demo

    result = run_demo(outdir, quick=quick, seed=seed, progress=True, log=click.echo)
    click.echo("")
    click.echo("paper vs smarttire (drives the model never saw)")
    click.echo(result.format_table())
    click.echo("")
    click.echo(f"report: {result.report}")
    click.echo(f"figures: {result.outdir / 'figures'}  tables: {result.outdir / 'tables'}")
    click.echo(f"wall time: {result.timings['total']:.1f} s")


# -- stream --------------------------------------------------------------------------


@main.command()
@click.option("-m", "--model", "model_path", required=True, type=click.Path(path_type=Path),
              help="Model file from `smarttire calibrate`.")
@click.option("--binary", is_flag=True,
              help="Raw little-endian float32 frames (accelerations [, pressure]) "
                   "instead of CSV lines; time is frame index / --sample-rate.")
@click.option("--sample-rate", type=click.FloatRange(0.0, min_open=True), default=None,
              help="Sample rate [Hz]; needed with --binary, else inferred from the "
                   "first frames' time stamps.")
@click.option("--pressure", type=float, default=None,
              help="Inflation pressure [kPa] when the frames carry none.")
@click.option("--no-lateral", is_flag=True, help="Frames have no acc_lateral.")
@click.option("--with-pressure", is_flag=True,
              help="With --binary: each frame ends with the pressure [kPa].")
def stream(model_path: Path, binary: bool, sample_rate: float | None, pressure: float | None,
           no_lateral: bool, with_pressure: bool) -> None:
    """Blocks in, revolutions out: read frames from standard input and write one
    JSON line per revolution to standard output the moment it is complete.

    CSV lines are ``time,acc_radial,acc_tangential,acc_lateral[,pressure]``
    (SI units, kPa), or any columns named by a header line (a CSV written by
    `smarttire convert` pipes in as it is). Bad lines and frames (time back,
    NaN) are reported on standard error and skipped, at most 10 of a kind
    and then counted; a jump forward in time of more than a second is a gap
    after which the revolutions start anew. The stream goes on. While no
    contact patch is plausible (noise, a parked car), nothing is segmented
    and a line ``{"status": "no_patch", ...}`` is written each second of
    signal, so a consumer knows the stream is alive.
    """
    import itertools
    import sys

    from smarttire.streaming import StreamingEstimator, binary_frames, csv_frames, json_line
    from smarttire.timebase import SAMPLE_RATE_INFERRED

    if binary and sample_rate is None:
        raise click.UsageError("--binary needs --sample-rate")
    model = _load_model(model_path)
    n_acc = 2 if no_lateral else 3
    metadata = {} if pressure is None else {"pressure": pressure}
    messages: list[str] = []
    if binary:
        assert sample_rate is not None
        frames = binary_frames(sys.stdin.buffer, n_acc + (1 if with_pressure else 0),
                               sample_rate, messages)
    else:
        channels = ["time", "acc_radial", "acc_tangential", "acc_lateral", "pressure"]
        if no_lateral:
            channels.remove("acc_lateral")
        frames = csv_frames(sys.stdin, (1 + n_acc, 2 + n_acc), messages, channels)
    out = sys.stdout
    warn = CappedWarnings("stdin")

    def emit(rows: list[dict[str, Any]]) -> None:
        for row in rows:
            out.write(json_line(row) + "\n")
        if rows:
            out.flush()

    try:
        # The first frames: they tell the sample rate (unless given) and whether
        # the frames carry the pressure.
        head, steps = stream_head(frames)
        if len(head) < 2:
            raise DataError("fewer than two frames on standard input", "stdin")
        if sample_rate is None:
            sample_rate = _rate_from_steps(steps, len(head))
            warn([f"{SAMPLE_RATE_INFERRED}: {sample_rate:.6g} Hz from the time steps of the "
                  f"first {len(head)} frames (give --sample-rate to declare it)"])
        elif not binary and (mismatch := _head_mismatch(steps, sample_rate)):
            warn([mismatch])
        if pressure is None and len(head[0]) != 2 + n_acc:
            raise click.UsageError(
                "the frames carry no pressure: give --pressure KPA"
                + (" or --with-pressure" if binary else "")
            )
        estimator = StreamingEstimator(model, sample_rate, metadata, lateral=not no_lateral)
        for values in itertools.chain(head, frames):
            emit(estimator.push_frame(values))
            if estimator.status:  # alive without a patch: one status line a second
                emit(estimator.pop_status())
            if messages or estimator.messages:
                warn([*messages, *estimator.pop_messages()])
                messages.clear()
        emit(estimator.flush())
        warn([*messages, *estimator.pop_messages()])
        messages.clear()
    finally:
        warn(messages)
        warn.summary()


#: Steps between the first frames' time stamps that give the sample rate.
HEAD_STEPS = 31
#: Frames read at most for them.
HEAD_FRAMES = 4096
#: Warnings of one kind shown before the others are only counted.
WARNING_LIMIT = 10


def stream_head(frames: Any) -> tuple[list[list[float]], list[float]]:
    """The first frames, and the steps [s] between their time stamps that count.

    A step counts when both time stamps are finite and it is positive and no
    longer than the gap limit (:data:`smarttire.streaming.GAP_LIMIT`):
    repeated, backward, NaN and jumping time stamps give no rate. Reads
    until :data:`HEAD_STEPS` steps, :data:`HEAD_FRAMES` frames or the end.
    """
    from smarttire.streaming import GAP_LIMIT

    head: list[list[float]] = []
    steps: list[float] = []
    for values in frames:
        if head:
            step = float(values[0]) - float(head[-1][0])
            if math.isfinite(step) and 0.0 < step <= GAP_LIMIT:
                steps.append(step)
        head.append(values)
        if len(steps) >= HEAD_STEPS or len(head) >= HEAD_FRAMES:
            break
    return head, steps


def _head_mismatch(steps: list[float], sample_rate: float) -> str | None:
    """One line when the first frames' steps disagree with the declared rate."""
    from smarttire.timebase import MIN_STEPS, rate_from_steps, rate_mismatch

    if len(steps) < MIN_STEPS:
        return None
    rate = rate_from_steps(np.asarray(steps))
    return rate_mismatch(np.arange(len(steps) + 1) / rate, sample_rate) if rate > 0 else None


def _rate_from_steps(steps: list[float], n_frames: int) -> float:
    """Sample rate [Hz] from the time steps [s] of the first frames
    (:func:`smarttire.timebase.rate_from_steps`)."""
    from smarttire.timebase import rate_from_steps

    rate = rate_from_steps(np.asarray(steps)) if steps else math.nan
    if not (math.isfinite(rate) and rate > 0):
        raise DataError(
            f"cannot infer the sample rate: the time stamps of the first {n_frames} frames "
            "do not increase (give --sample-rate)",
            "stdin",
        )
    return rate


def _warning_kind(message: str) -> str:
    """``message`` without its numbers and quoted text: what kind of warning it is."""
    text = re.sub(r"'[^']*'|\"[^\"]*\"", "''", message)
    return re.sub(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?|\bnan\b|\binf\b", "#", text,
                  flags=re.IGNORECASE)


class CappedWarnings:
    """Print warnings about ``source`` on stderr: the first :data:`WARNING_LIMIT` of
    each kind, then only count them; :meth:`summary` says how many were not shown."""

    def __init__(self, source: str, limit: int = WARNING_LIMIT) -> None:
        self.source = source
        self.limit = limit
        self.seen: dict[str, int] = {}
        self.hidden = 0

    def __call__(self, messages: list[str]) -> None:
        from smarttire.io._files import plain_message

        for message in messages:
            kind = _warning_kind(message)
            self.seen[kind] = self.seen.get(kind, 0) + 1
            if self.seen[kind] <= self.limit:
                click.echo(f"smarttire: warning: {self.source}: {plain_message(message)}",
                           err=True)
            else:
                self.hidden += 1

    def summary(self) -> None:
        """One line: how many warnings were counted and not shown (if any)."""
        if self.hidden:
            click.echo(
                f"smarttire: warning: {self.source}: {self.hidden} more warning(s) not shown "
                f"(only the first {self.limit} of each kind are)",
                err=True,
            )
            self.hidden = 0


# -- batch ---------------------------------------------------------------------------


def _check_scheduler(ctx: click.Context, param: click.Parameter, value: str | None) -> str | None:
    """A ``--scheduler`` that is an address or a scheduler file, else a usage error."""
    if value is None:
        return None
    from smarttire.batch import parse_scheduler

    try:
        parse_scheduler(value)
    except DataError as exc:
        raise click.BadParameter(f"{value!r}: {exc.message}") from None
    return value


@main.command()
@click.argument("inputs", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("-m", "--model", "model_path", required=True, type=click.Path(path_type=Path),
              help="Model file from `smarttire calibrate`.")
@click.option("-o", "--output", "outdir", required=True, type=click.Path(path_type=Path),
              help="Folder for the tables, the index batch.csv and revolutions.parquet.")
@click.option("--scheduler", default=None, metavar="ADDRESS", callback=_check_scheduler,
              help="Dask scheduler to run on: tcp://host:port, host:port or a scheduler "
                   "file; default: local processes.")
@click.option("--workers", type=click.IntRange(1), default=None,
              help="Local worker processes (default: the CPU count).")
@CHANNELS_OPTION
@click.option("--resume", is_flag=True,
              help="Go on with a batch into OUTDIR that was stopped: skip the recordings it "
                   "finished (same model, channel map and file), process the others.")
def batch(inputs: tuple[Path, ...], model_path: Path, outdir: Path, scheduler: str | None,
          workers: int | None, channel_map: Path | None, resume: bool) -> None:
    """Estimate every recording in INPUTS (files or folders) with one model:
    a per-revolution table each, an index and one table of all revolutions.
    A recording that fails is listed with its error; the others go on."""
    from smarttire.batch import run_batch
    from smarttire.progress import progress_factory

    _load_model(model_path)  # a bad model file fails before any work
    result = run_batch(list(inputs), model_path, outdir, scheduler=scheduler,
                       workers=workers, channels=channel_map,
                       progress=progress_factory("batch"), resume=resume)
    index = result.index
    ok = int((index["status"] == "ok").sum())
    click.echo(
        f"{ok} of {len(index)} recordings, {result.n_revolutions} revolutions -> "
        f"{outdir}/batch.csv, {outdir}/revolutions.parquet"
    )
    for note in result.notes:
        click.echo(f"smarttire: warning: {note}", err=True)
    for line in result.failed:
        click.echo(f"smarttire: error: {line}", err=True)
    if result.failed:
        raise click.exceptions.Exit(1)


# -- vehicle -------------------------------------------------------------------------


@main.command()
@click.option("--fl", type=click.Path(path_type=Path), required=True,
              help="Per-revolution table (smarttire estimate) of the front left wheel.")
@click.option("--fr", type=click.Path(path_type=Path), required=True, help="Front right.")
@click.option("--rl", type=click.Path(path_type=Path), required=True, help="Rear left.")
@click.option("--rr", type=click.Path(path_type=Path), required=True, help="Rear right.")
@click.option("--wheelbase", type=click.FloatRange(0.0, min_open=True), required=True,
              help="Wheelbase [m].")
@click.option("--track", type=click.FloatRange(0.0, min_open=True), required=True,
              help="Track width [m].")
@click.option("--json", "as_json", is_flag=True, help="Print the estimate as JSON.")
def vehicle(fl: Path, fr: Path, rl: Path, rr: Path, wheelbase: float, track: float,
            as_json: bool) -> None:
    """Vehicle mass and centre of gravity (behind the front axle, left of the
    centreline, height) from the four wheels' per-revolution loads of one
    drive on level road."""
    from smarttire.io.tables import read_table
    from smarttire.vehicle import VehicleGeometry, estimate_vehicle

    tables = {}
    for wheel, path in (("FL", fl), ("FR", fr), ("RL", rl), ("RR", rr)):
        try:
            tables[wheel] = read_table(path)
        except DataError:
            raise
        except (ValueError, KeyError) as exc:
            raise DataError(f"not a per-revolution table ({exc})", str(path)) from None
        if "acc_radial" in tables[wheel]:  # its load column would be the label
            raise DataError(
                "not a per-revolution table of `smarttire estimate` (a recording? run "
                "`smarttire estimate` on it first)", str(path))
    est = estimate_vehicle(tables, VehicleGeometry(wheelbase, track))
    if as_json:
        click.echo(json.dumps(est.as_dict(), indent=2))
        return
    rows = [["quantity", "value", "± std", "unit"],
            ["mass", f"{est.mass:.1f}", f"{est.mass_std:.1f}", "kg"],
            ["cg behind front axle", f"{est.x_cg:.3f}", f"{est.x_cg_std:.3f}", "m"],
            ["cg left of centreline", f"{est.y_cg:.3f}", f"{est.y_cg_std:.3f}", "m"],
            ["cg height", f"{est.h_cg:.3f}", f"{est.h_cg_std:.3f}", "m"]]
    click.echo("\n".join(_table(rows, right={1, 2})))
    for note in est.notes:
        click.echo(f"note: {note}")
