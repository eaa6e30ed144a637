"""The one rule for every file smarttire writes: it never replaces what it did not write.

Every output is checked before any work (:func:`check_output`, which the
command line's :func:`smarttire.cli.common.check_outputs` calls), and each
write inside a command checks again before it writes (:func:`check_replace`,
from :func:`smarttire.io._files.atomic_paths` while :func:`guarding` is in
force). An existing file may be replaced when

- smarttire wrote it: it carries smarttire's mark (:func:`identify`), and
- it is of the kind being written: a model over a model, a table over a
  table, a report over a report; a recording where a model goes, or a
  campaign's index where a table goes, is refused;

or when the user says so (``--force``). A file that is an input of the
command is refused even then (:func:`smarttire.io._files.check_not_an_input`).

The marks:

========================  =====================================================
file                      smarttire's mark
========================  =====================================================
Parquet                   key-value metadata ``smarttire``: a JSON object of
                          ``"format"`` ``smarttire-recording`` or
                          ``smarttire-table``
CSV (``NAME.csv``)        its sidecar ``NAME.json``, a recording's or a table's
JSON                      its ``"format"`` (``smarttire-model``, a sidecar's);
                          a world's ``written`` record, a vehicle's truth
MDF 4, TDMS               the recording's metadata JSON (header comment, root
                          property); a table's channel group comment
MATLAB                    the variable ``smarttire``
HTML                      ``<meta name="generator" content="smarttire">``
PNG                       the text chunk ``Software`` = ``smarttire``
``campaign.csv``          the columns ``simulate campaign`` writes
``batch.csv``, journal    the columns of a batch's index; the journal's format
========================  =====================================================
"""

from __future__ import annotations

import contextlib
import contextvars
import json
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from smarttire.errors import DataError

__all__ = [
    "BATCH_INDEX",
    "CAMPAIGN_INDEX",
    "FIGURE",
    "HTML_MARK",
    "JOURNAL",
    "MODEL",
    "PAGE",
    "PNG_MARK",
    "RECORDING",
    "RECORDING_SIDECAR",
    "TABLE",
    "TABLE_SIDECAR",
    "VEHICLE",
    "WORLD",
    "Found",
    "LeftoverFileWarning",
    "allow_replacing",
    "check_output",
    "check_replace",
    "guarding",
    "identify",
]

#: Kinds of file smarttire writes (what :func:`identify` says a file is).
RECORDING = "recording"
RECORDING_SIDECAR = "recording sidecar"
TABLE = "table"
TABLE_SIDECAR = "table sidecar"
MODEL = "model"
PAGE = "HTML page"
FIGURE = "figure"
CAMPAIGN_INDEX = "campaign index"
BATCH_INDEX = "batch index"
JOURNAL = "batch journal"
WORLD = "world"
VEHICLE = "vehicle truth"

#: What each kind is called in a message ("a model file").
_NAMES = {
    RECORDING: "a recording",
    RECORDING_SIDECAR: "a CSV recording's sidecar",
    TABLE: "a per-revolution table",
    TABLE_SIDECAR: "a per-revolution table's sidecar",
    MODEL: "a model file",
    PAGE: "an HTML page (a report or a plot)",
    FIGURE: "a figure (PNG)",
    CAMPAIGN_INDEX: "a campaign's index (campaign.csv)",
    BATCH_INDEX: "a batch's index (batch.csv, batch.json)",
    JOURNAL: "a batch's journal",
    WORLD: "a simulated world's description (world.json)",
    VEHICLE: "a simulated vehicle's truth (vehicle.json)",
}

#: The mark of an HTML page smarttire wrote (in its head).
HTML_MARK = '<meta name="generator" content="smarttire">'
#: The PNG text chunk of a figure smarttire wrote (matplotlib's ``savefig`` metadata).
PNG_MARK = {"Software": "smarttire"}
#: The first line of the style sheet of smarttire's HTML pages, before they had
#: :data:`HTML_MARK`.
_HTML_STYLE = 'body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;max-width:1100px'
#: Bytes read from each end of a binary file to find its mark.
_SCAN_BYTES = 1 << 20
#: A JSON file larger than this [bytes] is not read to find its ``format``.
_JSON_MAX_BYTES = 16 << 20
#: The columns of a campaign's index (``simulate campaign``), at its start.
_CAMPAIGN_COLUMNS = ("condition", "load", "pressure", "tread_depth", "slip_angle", "speed",
                     "n_revolutions", "seed")
#: The columns of a batch's index (``batch.csv``).
_BATCH_COLUMNS = ("file", "status", "n_revolutions", "n_flagged", "duration", "load_mean",
                  "slip_angle_mean", "seconds", "error", "table")

_guard: contextvars.ContextVar[bool | None] = contextvars.ContextVar(
    "smarttire_output_guard", default=None)


class LeftoverFileWarning(UserWarning):
    """A temporary file of an earlier, interrupted write lies where a file is written
    (:func:`smarttire.io._files.leftover_temps`); it is kept. The command line
    prints it as ``smarttire: warning: FILE: ...``."""


@dataclass(frozen=True)
class Found:
    """What an existing file is.

    Attributes
    ----------
    kind : str or None
        One of the kinds smarttire writes (:data:`RECORDING`, ...), or None
        when smarttire did not write it (or it is a folder).
    what : str
        What it is, for a message: ``"a recording (Parquet)"``.
    """

    kind: str | None
    what: str


def _json_object(path: Path) -> dict[str, object] | None:
    """The JSON object in ``path``; None if it is not one (large, not UTF-8, not JSON)."""
    try:
        if path.stat().st_size > _JSON_MAX_BYTES:
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return None
    return data if isinstance(data, dict) else None


def _format_of(data: dict[str, object] | None) -> str | None:
    kind = None if data is None else data.get("format")
    return kind if isinstance(kind, str) else None


def _identify_json(path: Path) -> Found:
    data = _json_object(path)
    kind = _format_of(data)
    csv_name = path.with_suffix(".csv").name
    if kind == "smarttire-model":
        return Found(MODEL, "a model file")
    if kind == "smarttire-recording":
        return Found(RECORDING_SIDECAR, f"the sidecar (metadata) of the CSV recording {csv_name}")
    if kind == "smarttire-table":
        return Found(TABLE_SIDECAR, f"the sidecar (column units) of the table {csv_name}")
    if kind == "smarttire-batch-index":
        return Found(BATCH_INDEX, f"the sidecar (column units) of the batch's index {csv_name}")
    if data is not None and isinstance(data.get("written"), dict) \
            and "smarttire_version" in data["written"]:  # type: ignore[operator]
        return Found(WORLD, _NAMES[WORLD])
    if data is not None and {"vehicle", "world_seed", "files"} <= set(data):
        return Found(VEHICLE, _NAMES[VEHICLE])
    if kind is not None and kind.startswith("smarttire-"):  # another file of ours (a state)
        return Found(kind, f"a smarttire file of format {kind!r}")
    if kind is not None:
        return Found(None, f"a {kind!r} JSON file that smarttire did not write")
    return Found(None, "a file that smarttire did not write")


def _csv_header(path: Path) -> list[str]:
    import csv

    try:
        with open(path, encoding="utf-8", newline="") as f:
            return [name.strip() for name in next(csv.reader([f.readline()]), [])]
    except (OSError, UnicodeDecodeError, csv.Error):
        return []


def _identify_csv(path: Path) -> Found:
    sidecar = path.with_suffix(".json")
    if sidecar.is_file():
        kind = _format_of(_json_object(sidecar))
        if kind == "smarttire-recording":
            return Found(RECORDING, f"a recording (CSV, its sidecar is {sidecar.name})")
        if kind == "smarttire-table":
            return Found(TABLE, f"a per-revolution table (CSV, its sidecar is {sidecar.name})")
        if kind == "smarttire-batch-index":
            return Found(BATCH_INDEX, _NAMES[BATCH_INDEX])
    header = _csv_header(path)
    if tuple(header[:len(_CAMPAIGN_COLUMNS)]) == _CAMPAIGN_COLUMNS and "file" in header:
        return Found(CAMPAIGN_INDEX, _NAMES[CAMPAIGN_INDEX])
    if tuple(header) == _BATCH_COLUMNS:
        return Found(BATCH_INDEX, _NAMES[BATCH_INDEX])
    return Found(None, "a CSV file that smarttire did not write (it has no smarttire sidecar)")


def _identify_parquet(path: Path) -> Found:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        schema = pq.read_schema(path)
    except (pa.ArrowException, OSError):
        return Found(None, "a file that smarttire did not write (not Parquet)")
    raw = (schema.metadata or {}).get(b"smarttire")
    if raw is not None:
        try:
            data = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):
            data = None
        kind = _format_of(data if isinstance(data, dict) else None)
        if kind == "smarttire-recording":
            return Found(RECORDING, "a recording (Parquet)")
        if kind == "smarttire-table":
            return Found(TABLE, "a per-revolution table (Parquet)")
    if {"revolution", "flags"} <= set(schema.names):  # a table of an earlier smarttire
        return Found(TABLE, "a per-revolution table (Parquet)")
    return Found(None, "a Parquet file that smarttire did not write")


def _ends(path: Path) -> bytes:
    """The first and the last :data:`_SCAN_BYTES` of ``path``."""
    with open(path, "rb") as f:
        head = f.read(_SCAN_BYTES)
        f.seek(0, os.SEEK_END)
        size = f.tell()
        if size <= _SCAN_BYTES:
            return head
        f.seek(max(_SCAN_BYTES, size - _SCAN_BYTES))
        return head + f.read()


def _identify_binary(path: Path, name: str) -> Found:
    try:
        text = _ends(path)
    except OSError:
        return Found(None, f"a file that smarttire did not write ({name}, unreadable)")
    if b"smarttire per-revolution" in text or b"smarttire estimates" in text:
        return Found(TABLE, f"a per-revolution table ({name})")
    if b'"smarttire-recording"' in text or b"&quot;smarttire-recording&quot;" in text:
        return Found(RECORDING, f"a recording ({name})")
    return Found(None, f"a {name} file that smarttire did not write")


def _identify_mat(path: Path) -> Found:
    try:
        import scipy.io

        names = [entry[0] for entry in scipy.io.whosmat(str(path))]
    except Exception:  # any reader error: not a MATLAB v5 file smarttire wrote
        return Found(None, "a file that smarttire did not write (not a MATLAB v5 file)")
    if "smarttire" in names:
        return Found(RECORDING, "a recording (MATLAB)")
    return Found(None, "a MATLAB file that smarttire did not write")


def _identify_html(path: Path) -> Found:
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            head = f.read(8192)
    except OSError:
        return Found(None, "an HTML file that smarttire did not write (unreadable)")
    if HTML_MARK in head or _HTML_STYLE in head:
        return Found(PAGE, _NAMES[PAGE])
    return Found(None, "an HTML file that smarttire did not write")


def png_text(path: Path) -> dict[str, str]:
    """The ``tEXt`` chunks of the PNG file ``path`` (before its image data)."""
    out: dict[str, str] = {}
    try:
        with open(path, "rb") as f:
            if f.read(8) != b"\x89PNG\r\n\x1a\n":
                return out
            while True:
                head = f.read(8)
                if len(head) < 8:
                    return out
                length, kind = struct.unpack(">I4s", head)
                if kind in (b"IDAT", b"IEND"):
                    return out
                data = f.read(length)
                f.seek(4, os.SEEK_CUR)
                if kind == b"tEXt" and b"\0" in data:
                    key, _, value = data.partition(b"\0")
                    out[key.decode("latin-1")] = value.decode("latin-1")
    except (OSError, struct.error):
        return out


def _identify_png(path: Path) -> Found:
    text = png_text(path)
    if all(text.get(k) == v for k, v in PNG_MARK.items()):
        return Found(FIGURE, _NAMES[FIGURE])
    return Found(None, "a PNG file that smarttire did not write")


def _identify_journal(path: Path) -> Found:
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            first = f.readline(65536)
    except OSError:
        return Found(None, "a file that smarttire did not write (unreadable)")
    if first == "" or '"smarttire-batch-journal"' in first:
        return Found(JOURNAL, _NAMES[JOURNAL])
    return Found(None, "a file that smarttire did not write")


def identify(path: str | os.PathLike[str]) -> Found | None:
    """What the existing file ``path`` is, by smarttire's mark; None if nothing is there.

    Reads as little as it can: a Parquet file's footer, a JSON file, a CSV's
    header line and sidecar, the first and last megabyte of an MDF 4 or TDMS
    file.

    Examples
    --------
    >>> import tempfile
    >>> from smarttire import sample_data
    >>> folder = tempfile.TemporaryDirectory()
    >>> path = Path(folder.name) / "m.json"
    >>> identify(path) is None
    True
    >>> _ = sample_data.model().save(path)
    >>> identify(path)
    Found(kind='model', what='a model file')
    >>> _ = path.write_text("my notes")
    >>> identify(path).kind is None
    True
    >>> folder.cleanup()
    """
    path = Path(path)
    if not os.path.lexists(path):
        return None
    if path.is_dir():
        return Found(None, "a folder")
    if not path.exists():
        return Found(None, "a broken symbolic link")
    suffix = path.suffix.lower()
    if suffix == ".json":
        return _identify_json(path)
    if suffix == ".csv":
        return _identify_csv(path)
    if suffix == ".parquet":
        return _identify_parquet(path)
    if suffix in (".mf4", ".mdf"):
        return _identify_binary(path, "MDF")
    if suffix == ".tdms":
        return _identify_binary(path, "TDMS")
    if suffix == ".mat":
        return _identify_mat(path)
    if suffix in (".html", ".htm"):
        return _identify_html(path)
    if suffix == ".png":
        return _identify_png(path)
    if suffix == ".jsonl":
        return _identify_journal(path)
    return Found(None, "a file that smarttire did not write")


def _sidecar_kind(kind: str) -> str | None:
    return {RECORDING: RECORDING_SIDECAR, TABLE: TABLE_SIDECAR, BATCH_INDEX: BATCH_INDEX}.get(kind)


def _is_table_csv(path: Path) -> bool:
    return {"revolution", "flags"} <= set(_csv_header(path))


def check_output(path: str | os.PathLike[str], kind: str, force: bool = False) -> None:
    """Refuse to write ``kind`` at ``path`` over a file that must not be replaced.

    Parameters
    ----------
    path : path
        The file to write.
    kind : str
        What is written there (:data:`RECORDING`, :data:`TABLE`,
        :data:`MODEL`, :data:`PAGE`, :data:`FIGURE`, ...). A CSV recording or
        table (``NAME.csv``) also writes its sidecar ``NAME.json``, which is
        checked too; a model ``NAME.json`` beside a CSV recording ``NAME.csv``
        would become that recording's sidecar, and is refused.
    force : bool
        ``--force``: replace anything (an input is refused elsewhere, even then).

    Raises
    ------
    DataError
        Naming the file that would be replaced, what it is, and ``--force``.
    """
    if force:
        return
    path = Path(path)
    targets = [(path, kind)]
    sidecar_kind = _sidecar_kind(kind)
    if sidecar_kind is not None and path.suffix.lower() == ".csv":
        targets.append((path.with_suffix(".json"), sidecar_kind))
    for target, expected in targets:
        _check_one(target, expected, path)
    if kind == MODEL and path.suffix.lower() == ".json" and not os.path.lexists(path):
        recording = path.with_suffix(".csv")
        if recording.is_file() and not _is_table_csv(recording):
            raise DataError(
                f"would become the sidecar (metadata) of the CSV recording {recording.name} "
                "beside it, which would then be read with a model for its metadata "
                "(choose another name, or give --force)", str(path))


def _check_one(target: Path, expected: str, requested: Path) -> None:
    found = identify(target)
    if found is None or found.kind == expected:
        return
    role = "" if target == requested else f" beside {requested.name}"
    if found.kind is None:
        reason = f"exists{role} and is {found.what}" if found.what != (
            "a file that smarttire did not write") else (
            f"exists{role} and was not written by smarttire")
        raise DataError(
            f"{reason}; writing {_NAMES.get(expected, expected)} there would replace it "
            "(choose another name, move it away, or give --force to replace it)",
            str(target))
    raise DataError(
        f"is {found.what}, not {_NAMES.get(expected, expected)}; writing there would "
        "replace it (choose another name, or give --force to replace it)", str(target))


@contextlib.contextmanager
def guarding(force: bool = False) -> Iterator[None]:
    """Within the block, every write refuses to replace a file smarttire did not write.

    :func:`smarttire.io._files.atomic_paths` calls :func:`check_replace` on
    each of its paths before anything is written. With ``force`` (or after
    :func:`allow_replacing`), nothing is refused. The command line runs each
    command inside one; it is what protects the files of a command that
    writes a folder (a campaign, a world, a batch) beyond those it checks
    before any work.
    """
    token = _guard.set(bool(force))
    try:
        yield
    finally:
        _guard.reset(token)


def allow_replacing() -> None:
    """``--force``: for the rest of the :func:`guarding` block, replace any file."""
    if _guard.get() is not None:
        _guard.set(True)


def check_replace(path: str | os.PathLike[str]) -> None:
    """Within :func:`guarding`: refuse to replace ``path`` unless smarttire wrote it.

    Outside :func:`guarding` (a library caller), or with ``force``, nothing
    is refused.

    Raises
    ------
    DataError
        Naming ``path``.
    """
    if _guard.get() is not False:
        return
    found = identify(path)
    if found is None or found.kind is not None:
        return
    raise DataError(f"exists and is {found.what}; writing there would replace it "
                    "(choose another folder, move it away, or give --force to replace it)",
                    str(path))
