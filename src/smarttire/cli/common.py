"""What the command modules share: argument types, the output checks, tables of text,
the model file, and the one-line messages.

Nothing here does work on data: it parses, checks paths before any work, and
formats what the library returns.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

import click

from smarttire.errors import DataError

__all__ = [
    "CHANNELS_OPTION",
    "FORCE_FOLDER_HELP",
    "FORCE_HELP",
    "FORCE_MODEL_HELP",
    "FORCE_PAGE_HELP",
    "FORCE_TABLE_HELP",
    "MODEL_HINT",
    "PRESSURE_ACCURACY_OPTION",
    "RECORDING",
    "check_folder_output",
    "check_inputs_exist",
    "check_outputs",
    "check_planned_outputs",
    "fail",
    "fmt",
    "format_model",
    "format_selection",
    "is_model_file",
    "load_model",
    "model_notes",
    "number",
    "reading_recording",
    "relative_sigma",
    "table",
    "warn",
    "with_pressure_accuracy",
]

#: The click type of a recording argument. Existence is checked by the reader,
#: so that a missing file is a failure of the data (exit 1), as the contract says.
RECORDING = click.Path(path_type=Path)

CHANNELS_OPTION = click.option(
    "--channels", "channel_map", type=click.Path(path_type=Path), default=None,
    help="Channel map (TOML) for a logger's own channel names and units.",
)

PRESSURE_ACCURACY_OPTION = click.option(
    "--pressure-accuracy", "pressure_accuracy", default=None, metavar="SIGMA",
    help="The pressure channel's relative σ (a TPMS's accuracy: 4% or 0.04). A pressure "
         "read high reads the load high, by the load method's sensitivity to it (about "
         "0.8); that share is added to load_std. Default: the channel taken as exact.",
)

FORCE_HELP = ("Replace an existing output that smarttire did not write, or one of another "
              "kind (a model where a recording goes; with a .csv output, a NAME.json beside "
              "it that is not a recording's sidecar). Never an input.")
FORCE_TABLE_HELP = ("Write the table even over a file smarttire did not write, or over one of "
                    "another kind (a recording, a CSV recording's sidecar NAME.json). Never "
                    "an input.")
FORCE_MODEL_HELP = ("Write the model file even over a file smarttire did not write, or over "
                    "one of another kind (a recording, a CSV recording's sidecar NAME.json). "
                    "Never an input.")
FORCE_PAGE_HELP = ("Write the HTML file even over one smarttire did not write, or over a file "
                   "of another kind. Never an input.")
FORCE_FOLDER_HELP = ("Replace files in the output folder that smarttire did not write, or of "
                     "another kind. Never an input.")


def fail(message: str) -> NoReturn:
    """Print ``smarttire: error: <message>`` (one line) on stderr and exit with status 1."""
    from smarttire.io._files import plain_message

    click.echo(f"smarttire: error: {plain_message(' '.join(message.split()))}", err=True)
    raise click.exceptions.Exit(1)


def warn(messages: list[str], source: Path | str) -> None:
    """Print each of ``messages`` as ``smarttire: warning: SOURCE: message`` on stderr."""
    from smarttire.io._files import plain_message

    for message in messages:
        click.echo(f"smarttire: warning: {source}: {plain_message(message)}", err=True)


# -- inputs: named, and what they are when they are not what was asked for ------------


def check_inputs_exist(paths: list[Path], hint: str) -> None:
    """A path of ``paths`` that does not exist is an error naming it, ending in ``hint``."""
    for path in paths:
        if not path.exists():
            raise DataError(f"no such file or folder ({hint})", str(path))


def check_folder_output(path: Path, what: str) -> None:
    """An output folder ``path`` that is a file is an error saying so (``what``: what goes in)."""
    if path.exists() and not path.is_dir():
        raise DataError(f"is a file, not a folder (give a folder to write {what} into)",
                        str(path))


def is_estimate_table(path: Path) -> bool:
    """Whether ``path`` is a per-revolution table of ``smarttire estimate`` (it has a
    ``revolution`` column and no accelerations; read only on an error path)."""
    from smarttire.io.tables import read_table

    if not path.is_file():
        return False
    try:
        return "revolution" in read_table(path).columns
    except (DataError, OSError, ValueError):
        return False


@contextmanager
def reading_recording(path: Path | None) -> Iterator[None]:
    """Inside, an error reading the recording ``path`` that is an estimate's table
    says so (the reader would say a column or the sidecar is wrong)."""
    try:
        yield
    except DataError:
        if path is not None and is_estimate_table(path):
            raise DataError(
                "is a per-revolution table of `smarttire estimate`, not a recording (give the "
                f"recording it was estimated from; `smarttire plot {path} -o PLOT.html` draws "
                "the table)", str(path)) from None
        raise


# -- outputs never replace what the user has ------------------------------------------


#: The kinds of :func:`check_outputs` as :mod:`smarttire.io.outputs` names them.
_OUTPUT_KINDS = {"html": "HTML page", "png": "figure"}


def check_outputs(
    output: Path,
    inputs: list[tuple[str, Path | None]],
    kind: str,
    force: bool,
) -> None:
    """Refuse, before any work, an output that would replace what the user has.

    The rule is :func:`smarttire.io.outputs.check_output`'s: an existing file
    is replaced only if smarttire wrote it and it is of the kind written, or
    with ``--force``; an input never.

    Parameters
    ----------
    output : Path
        The file the command writes.
    inputs : list of (str, Path or None)
        What each input is and its path (a CSV's sidecar counts too).
    kind : str
        What is written: ``"recording"`` (a CSV also writes its sidecar),
        ``"table"`` (a per-revolution table, a CSV with its sidecar),
        ``"model"`` (JSON), ``"html"`` (a report or a plot), ``"png"`` (a
        figure), or a kind of :mod:`smarttire.io.outputs`.
    force : bool
        ``--force``: replace any file but an input, here and in every write
        of the command (:func:`smarttire.io.outputs.allow_replacing`).

    Raises
    ------
    DataError
        Naming the output (or the sidecar it would replace).
    """
    from smarttire.io import csv as csv_format
    from smarttire.io import outputs as rule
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
    rule.check_output(output, _OUTPUT_KINDS.get(kind, kind), force)
    if force:
        rule.allow_replacing()


def check_planned_outputs(
    planned: list[tuple[Path, str]],
    inputs: list[tuple[str, Path | None]],
    force: bool,
) -> None:
    """:func:`check_outputs` for each file a command writes into a folder.

    ``planned`` lists each file and its kind, as :func:`check_outputs` takes
    them (a CSV recording's sidecar is checked with it).
    """
    for path, kind in planned:
        check_outputs(path, inputs, kind, force)


# -- tables of text -------------------------------------------------------------------


def number(value: float | None) -> str:
    """A value for a table: an integer without decimals, else 6 significant digits."""
    if value is None:
        return "all NaN"
    if math.isfinite(value) and value == int(value) and abs(value) < 1e15:
        return str(int(value))
    return f"{value:.6g}"


def table(rows: list[list[str]], right: set[int]) -> list[str]:
    """``rows`` as aligned text lines; the columns in ``right`` aligned right."""
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return [
        "  ".join(
            cell.rjust(w) if i in right else cell.ljust(w)
            for i, (cell, w) in enumerate(zip(row, widths, strict=True))
        ).rstrip()
        for row in rows
    ]


def fmt(value: Any) -> str:
    """A score for a table: 3 significant digits (trailing zeros kept, so a
    column reads alike: ``20.0`` beside ``8.51``), ``-`` when there is none."""
    if not isinstance(value, int | float) or not math.isfinite(value):
        return "-"
    from smarttire.units import significant

    return significant(value, 3)


def _sort_key(value: Any) -> float:
    return float(value) if isinstance(value, int | float) and math.isfinite(value) else math.inf


def relative_sigma(text: str) -> float:
    """A relative σ in [0, 1) from ``4%`` or ``0.04``; ``ValueError`` says what is wrong."""
    t = text.strip()
    try:
        value = float(t[:-1]) / 100.0 if t.endswith("%") else float(t)
    except ValueError:
        raise ValueError(f"{text!r} is not a relative σ (4% or 0.04)") from None
    if not 0.0 <= value < 1.0:
        raise ValueError(f"{text!r}: a relative σ in [0, 1) (4% or 0.04)")
    return value


# -- the model file -------------------------------------------------------------------


#: What to do about a file given as the model that is not one.
MODEL_HINT = "-m takes the MODEL.json that `smarttire calibrate` writes"


def load_model(path: Path) -> Any:
    """The :class:`~smarttire.estimators.model.CalibratedModel` in ``path``; an error
    about the file ends in what to give instead."""
    from smarttire.estimators.model import CalibratedModel

    try:
        return CalibratedModel.load(path)
    except DataError as exc:
        if "smarttire calibrate" in exc.message:
            raise
        message = exc.message
        if path.suffix.lower() in (".parquet", ".csv", ".mf4", ".mdf", ".tdms", ".mat"):
            message = "is a recording or a table, not a model file"
        raise type(exc)(f"{message} ({MODEL_HINT})", exc.source or str(path)) from None


def with_pressure_accuracy(model: Any, text: str | None) -> Any:
    """``model`` with ``--pressure-accuracy`` set (``model`` itself without one)."""
    if text is None:
        return model
    try:
        sigma = relative_sigma(text)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="'--pressure-accuracy'") from None
    return model.with_pressure_accuracy(sigma)


def is_model_file(path: Path) -> bool:
    """Whether ``path`` is a model file of ``smarttire calibrate`` (by its first bytes)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:  # bytes from anywhere
            head = f.read(4096)
    except OSError:
        return False
    return '"smarttire-model"' in head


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
            str(score.get("quantity", "")), name, fmt(score.get("cv_error_mean")),
            fmt(score.get("cv_error_p95")), str(score.get("unit", "")),
            str(score.get("n_held_out", "")), chosen_by.get(name, ""),
        ])
    for name in model.methods:
        if name not in model.selection:
            rows.append([model.methods[name].quantity, name, "-", "-", "", "0",
                         chosen_by.get(name, "")])
    lines = table(rows, right={2, 3, 5})
    for name, why in model.skipped.items():
        lines.append(f"not fitted: {name}: {why}")
    return "\n".join(lines)


def model_notes(model: Any) -> list[str]:
    """What each fitted method's calibration could not identify (terms left out)."""
    from smarttire.report.sections import model_notes as notes

    return notes(model)


def format_model(model: Any) -> str:
    """What a model file holds: per output its method and expected error, the
    cross-validation table, the paper's fits, and what it was calibrated on (a
    campaign, or the size prior's grid; a refinement in service)."""
    from smarttire.pipeline import model_origin, origin_lines, ranges_heading, selection_heading
    from smarttire.units import QUANTITY_UNITS, interval

    mean_of = "held-out worlds' mean" if model_origin(model) == "prior" else "CV mean"
    rows = [["output", "method", f"expected error ({mean_of})", "95th percentile"]]
    for output in ("load", "tread_depth", "slip_angle", "load_contact_length"):
        name = model.chosen.get(output)
        if name is None:
            rows.append([output, "-", "not available", ""])
            continue
        score = model.selection.get(name, {})
        unit = score.get("unit", "")
        mean = fmt(score.get("cv_error_mean"))
        rows.append([output, name, f"{mean} {unit}".strip() if mean != "-" else "not scored",
                     f"{fmt(score.get('cv_error_p95'))} {unit}".strip()])
    lines = table(rows, right=set())
    lines += ["", f"{selection_heading(model)}:"]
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
                     unit, str(n) if isinstance(n, int) else fmt(n)])
    lines += ["", *table(fits, right={2, 3, 5})]
    if model_origin(model) == "prior":
        lines.append("  (fitted on the size prior's predicted grid: n counts its points, "
                     "not measured revolutions)")
    lines += [f"note: {note}" for note in model_notes(model)]
    campaign = model.campaign
    lines.append("")
    lines += origin_lines(model)
    if campaign.get("range"):
        lines.append(f"{ranges_heading(model)}:")
    for name, (lo, hi) in campaign.get("range", {}).items():
        lines.append(f"  {name}: {interval(lo, hi, QUANTITY_UNITS.get(name, ''))}")
    if model.rolling_circumference:
        lines.append(f"rolling circumference: {model.rolling_circumference * 1e3:.1f} mm")
    return "\n".join(lines)
