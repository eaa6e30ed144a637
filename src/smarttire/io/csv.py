"""CSV recording files with a JSON sidecar.

``NAME.csv`` holds one header line of channel names and one line per sample;
``NAME.json`` beside it holds the metadata object of the contract
(the recording file contract). Floats are written as their shortest round-trip text
(Python's ``repr``), so reading a file smarttire wrote gives back the same bits;
NaN is written ``NaN``. Without a sidecar (a file written by hand or by another
tool) the sample rate is inferred from the median time step, and the
processing history says so.

Writing ``NAME.csv`` replaces an existing ``NAME.json`` only if that is a
recording's sidecar; a model file or another tool's JSON there is refused
(:func:`check_sidecar`), unless forced.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from smarttire.errors import DataError
from smarttire.io._files import (
    HashingFile,
    atomic_paths,
    check_not_empty,
    foreign_files_allowed,
    sha256_file,
)
from smarttire.io.sources import Source, read_source
from smarttire.recording import (
    FORMAT_NAME,
    PARTIAL_ROW,
    Recording,
    metadata_from_text,
    quoted_value,
)

if TYPE_CHECKING:  # pandas is imported when a CSV is read: writing a table needs none
    import pandas as pd

__all__ = [
    "HASH_KEY",
    "CsvSource",
    "check_csv_recording",
    "check_hash",
    "check_not_a_sidecar",
    "check_sidecar",
    "is_recording_sidecar",
    "open_source",
    "read",
    "sidecar_path",
    "write",
]

#: The ``format`` of a per-revolution table's sidecar (written by
#: :func:`smarttire.io.tables.write_table`), which a model must not replace.
TABLE_SIDECAR_FORMAT = "smarttire-table"
#: Rows formatted and written at a time.
_CHUNK = 65536
#: A JSON file larger than this [bytes] is not taken for a recording's sidecar.
_SIDECAR_MAX_BYTES = 16 << 20
#: How every CSV is parsed (whole or in chunks): spaces after a comma skipped;
#: exact floats (pandas before 3.0 parses them exactly only when asked to).
def _read_options() -> dict[str, Any]:
    import pandas as pd

    return {"skipinitialspace": True,
            **({"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 3
               else {})}


def sidecar_path(path: Path) -> Path:
    """The metadata sidecar of ``path``: ``NAME.json`` beside ``NAME.csv``."""
    return path.with_suffix(".json")


def _format_column(column: np.ndarray) -> list[str]:
    text = list(map(repr, column.tolist()))
    for i in np.flatnonzero(np.isnan(column)).tolist():
        text[i] = "NaN"
    return text


def _sidecar_kind(path: Path) -> str | None:
    """What the file ``path`` is, if it is not a smarttire recording's sidecar; else None."""
    if path.is_dir():
        return "a folder"
    try:
        if path.stat().st_size > _SIDECAR_MAX_BYTES:
            return "a large file, not a recording's sidecar"
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return "not a JSON file"
    kind = data.get("format") if isinstance(data, dict) else None
    if kind == FORMAT_NAME:
        return None
    if kind == "smarttire-model":
        return "a smarttire model file"
    if isinstance(kind, str):
        return f"a {kind!r} file"
    return "JSON that is not a smarttire recording's sidecar"


def is_recording_sidecar(path: Path) -> bool:
    """Whether ``path`` is an existing JSON file of ``"format": "smarttire-recording"``."""
    return path.is_file() and _sidecar_kind(path) is None


def check_sidecar(path: Path, force: bool | None = None) -> None:
    """Refuse to replace the sidecar of the CSV ``path`` unless it is a recording's.

    An existing ``NAME.json`` is replaced by a CSV recording's metadata only
    if it is a smarttire recording sidecar (``"format":
    "smarttire-recording"``); anything else (a model file, another tool's
    JSON, a folder) is the user's.

    Parameters
    ----------
    path : Path
        The CSV file to be written.
    force : bool, optional
        Replace it anyway (``--force``); by default, whether
        :func:`~smarttire.io._files.replacing_foreign_files` is in force.

    Raises
    ------
    DataError
        Naming the sidecar, if it would be replaced and must not be.
    """
    if force or (force is None and foreign_files_allowed()):
        return
    sidecar = sidecar_path(path)
    if not os.path.lexists(sidecar):
        return
    kind = _sidecar_kind(sidecar)
    if kind is not None:
        raise DataError(
            f"exists and is {kind}; writing {path.name} would replace it with that "
            "recording's sidecar (move it away, or give --force)",
            str(sidecar),
        )


def _is_table_csv(path: Path) -> bool:
    """Whether the CSV ``path`` is a per-revolution table (its header has revolution, flags)."""
    try:
        with open(path, encoding="utf-8") as f:
            names = next(csv.reader([f.readline()]), [])
    except (OSError, UnicodeDecodeError):
        return False
    return {"revolution", "flags"} <= {name.strip() for name in names}


def check_not_a_sidecar(path: Path, force: bool | None = None) -> None:
    """Refuse to write a JSON file (a model) over a CSV recording's or table's sidecar.

    ``NAME.json`` is the sidecar of ``NAME.csv``. It is refused, unless
    ``force``, when it is a recording's or a per-revolution table's sidecar,
    or when it does not exist yet and a ``NAME.csv`` that is not a
    per-revolution table lies beside it (the recording would then be read
    with a model for its metadata).

    Raises
    ------
    DataError
        Naming ``path``.
    """
    if force or (force is None and foreign_files_allowed()):
        return
    if path.suffix.lower() != ".json":
        return
    csv_file = path.with_suffix(".csv")
    if is_recording_sidecar(path):
        what = f"the CSV recording {csv_file.name}" if os.path.lexists(csv_file) else (
            "a CSV recording")
    elif os.path.lexists(path) and _sidecar_kind(path) == f"a {TABLE_SIDECAR_FORMAT!r} file":
        what = f"the per-revolution table {csv_file.name} (its column units)"
    elif not os.path.lexists(path) and csv_file.is_file() and not _is_table_csv(csv_file):
        what = f"the CSV recording {csv_file.name} (it would be)"
    else:
        return
    raise DataError(
        f"is the sidecar (metadata) of {what}; writing there would replace it "
        "(choose another name, or give --force)",
        str(path),
    )


def check_csv_recording(path: Path, force: bool | None = None) -> None:
    """Refuse to replace the CSV recording ``path`` (it has a recording sidecar) by
    another kind of file, such as a per-revolution table, unless ``force``.

    Raises
    ------
    DataError
        Naming ``path``.
    """
    if force or (force is None and foreign_files_allowed()):
        return
    sidecar = sidecar_path(path)
    if os.path.lexists(path) and is_recording_sidecar(sidecar):
        raise DataError(
            f"is a CSV recording (its sidecar is {sidecar.name}); writing a table there "
            "would replace it (choose another name, or give --force)",
            str(path),
        )


def write(recording: Recording, path: Path, force: bool | None = None) -> None:
    """Write ``recording`` to ``path`` and its metadata to the sidecar ``NAME.json``.

    Both are written under temporary names, flushed to the disk and renamed
    when complete, the CSV first and the sidecar last; if either rename
    fails, both files are as they were. The sidecar holds the CSV's SHA-256
    (:data:`HASH_KEY`), so that after a crash between the two renames the
    new CSV is not read with the old sidecar (:func:`check_hash`). An
    existing sidecar that is not a recording's is refused
    (:func:`check_sidecar`, ``force`` to replace it).
    """
    meta = recording.metadata_json()
    columns = list(recording.channels.values())
    header = io.StringIO()
    csv.writer(header, lineterminator="\n").writerow(recording.channel_names)
    sidecar = sidecar_path(path)
    with atomic_paths(path, sidecar) as (tmp_csv, tmp_meta):
        with open(tmp_csv, "wb") as raw:
            out = HashingFile(raw)
            out.write(header.getvalue())
            for start in range(0, recording.n_samples, _CHUNK):
                block = [_format_column(c[start : start + _CHUNK]) for c in columns]
                out.write("\n".join(map(",".join, zip(*block, strict=True))))
                out.write("\n")
        meta[HASH_KEY] = out.hexdigest()
        tmp_meta.write_text(json.dumps(meta, indent=2, allow_nan=False) + "\n",
                            encoding="utf-8")
        check_sidecar(path, force)  # just before the renames: what is there now


#: Key of a sidecar (a recording's or a table's) that holds the SHA-256 of its CSV.
HASH_KEY = "csv_sha256"


def check_hash(path: Path, sidecar: Path, expected: object) -> None:
    """Refuse the CSV ``path`` if its SHA-256 is not ``expected`` (its sidecar's
    :data:`HASH_KEY`): the sidecar describes another CSV. A sidecar without the
    key (written by hand, or by an earlier smarttire) is not checked.

    The file is read once more to hash it (about 1 s per GB).

    Raises
    ------
    DataError
        Naming the sidecar.
    """
    if expected is None:
        return
    if not isinstance(expected, str) or sha256_file(path) != expected.lower():
        raise DataError(
            f"the sidecar {sidecar.name} does not belong to {path.name} (the CSV changed "
            f"after it was written, or a write was interrupted: its {HASH_KEY} is not the "
            f"CSV's; if the CSV was changed on purpose, delete the {HASH_KEY!r} line of "
            f"{sidecar.name})", str(sidecar))


def complete_rows(path: Path) -> tuple[int | None, str | None]:
    """Data rows of ``path`` up to its last line end, and the history note, when
    its last line has no end (a file still being written); ``(None, None)``
    when every line is complete.

    A writer ends every row with a line end; a row without one is the part a
    logger has written so far. It is left out, never read as a short row.
    """
    with open(path, "rb") as f:
        f.seek(0, os.SEEK_END)
        size = f.tell()
        f.seek(max(0, size - 1))
        if size == 0 or f.read(1) == b"\n":
            return None, None
        f.seek(0)
        newlines = sum(chunk.count(b"\n") for chunk in iter(lambda: f.read(1 << 20), b""))
    if newlines == 0:
        return None, None  # the header alone, or one line: the reader says what is wrong
    n = newlines - 1
    return n, (f"{PARTIAL_ROW}: the file's last line has no line end (still being "
               f"written?); read to its last complete row, {n} rows")


#: Longest line (header or row) of a CSV file read [bytes]: a row of a recording
#: is a few hundred bytes, and a longer line is not a recording's.
MAX_LINE_BYTES = 1 << 20


def check_line_lengths(path: Path, limit: int = MAX_LINE_BYTES) -> None:
    """Refuse a file with a line (or a field) longer than ``limit`` bytes.

    One pass over the file by blocks of ``limit`` bytes, looking only for the
    first and last line end of each (a line within one block is shorter than
    the limit), so it costs about as much as reading the file.

    Raises
    ------
    DataError
        Naming the line and the limit.
    """
    with open(path, "rb") as f:
        start = 0  # offset of the current line's first byte
        line = 1
        offset = 0
        for block in iter(lambda: f.read(limit), b""):
            first = block.find(b"\n")
            end = offset + (first if first >= 0 else len(block))
            if end - start > limit:
                raise DataError(
                    f"line {line} is longer than {limit // 2**20} MiB (at least "
                    f"{end - start} bytes): not a recording's CSV (a row of one is a few "
                    "hundred bytes)")
            if first >= 0:
                line += block.count(b"\n")
                start = offset + block.rfind(b"\n") + 1
            offset += len(block)


class CsvSource(Source):
    """A CSV file and its sidecar ``NAME.json``, read in chunks of rows (pandas), or whole.

    A last line without a line end (a file still being written) is left out,
    and the history says so (:func:`complete_rows`).

    Raises
    ------
    DataError
        If the file is empty, has no header line, is not UTF-8 text or not
        CSV, has a line longer than :data:`MAX_LINE_BYTES`, a header of one
        column holding ``;`` or tabs (another dialect), a column without a
        name, or its sidecar is not a recording's (naming the sidecar);
        (:meth:`blocks`) if a column read is not numeric (naming the row and
        the value).
    """

    format = "csv"

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        check_not_empty(path)
        check_line_lengths(path)
        import pandas as pd

        with _csv_errors():
            header = pd.read_csv(path, nrows=0, **_read_options())
        for i, name in enumerate(header.columns):
            if str(name).startswith("Unnamed: "):
                raise DataError(f"a column has no name (column {i + 1})")
        _check_separator([str(c) for c in header.columns])
        self.available = self.columns = [str(c) for c in header.columns]
        sidecar = sidecar_path(path)
        if sidecar.exists():
            try:
                self.metadata = metadata_from_text(sidecar.read_text(encoding="utf-8"))
            except (DataError, UnicodeDecodeError) as exc:
                message = exc.message if isinstance(exc, DataError) else "not UTF-8 text"
                raise DataError(f"{message} (the sidecar of {path.name})", str(sidecar)) \
                    from None
            check_hash(path, sidecar, self.metadata.pop(HASH_KEY, None))
        self.no_rate_reason = f"no sidecar {sidecar.name}"
        # A file still being written: read to its last complete row, and say so last.
        self.nrows, partial = complete_rows(path)
        if partial:
            self.late_history.append(partial)

    def blocks(self, block_samples: int | None) -> Iterator[dict[str, np.ndarray]]:
        # Every column read: pandas then also refuses a row with more fields than
        # the header (with usecols it would drop them without a word).
        import pandas as pd

        usecols = None if self.selected == self.columns else self.selected
        with _csv_errors():
            chunks: Iterator[pd.DataFrame] | list[pd.DataFrame]
            if block_samples is None:
                chunks = [pd.read_csv(self.path, usecols=usecols, nrows=self.nrows,
                                      **_read_options())]
            else:
                chunks = pd.read_csv(self.path, usecols=usecols, chunksize=block_samples,
                                     nrows=self.nrows, **_read_options())
            for df in chunks:
                yield {name: _float_column(df[name], name) for name in self.selected}


@contextlib.contextmanager
def _csv_errors() -> Iterator[None]:
    """pandas' errors on a file that is not CSV as one DataError line."""
    import pandas as pd

    try:
        yield
    except pd.errors.EmptyDataError:
        raise DataError("the file has no header line") from None
    except pd.errors.ParserError as exc:
        raise DataError(f"not a valid CSV file: {str(exc).strip()[:200]}") from None
    except UnicodeDecodeError:
        raise DataError("not a text (UTF-8) CSV file") from None


#: Separators of other CSV dialects, which a one-column header betrays.
_OTHER_SEPARATORS = {";": "';'", "\t": "tabs", "|": "'|'"}


def _check_separator(names: list[str]) -> None:
    """Refuse a header of one column that holds another dialect's separator."""
    if len(names) != 1:
        return
    for sep, what in _OTHER_SEPARATORS.items():
        if sep in names[0]:
            raise DataError(
                f"the header has one column {quoted_value(names[0])}: is the file separated "
                f"by {what}? smarttire reads comma-separated CSV (convert it, e.g. with "
                f"pandas.read_csv(path, sep={sep!r}).to_csv(out, index=False))")


def _float_column(column: pd.Series, name: str) -> np.ndarray:
    """A numeric column as float64 (empty fields NaN), or a DataError naming the first
    value that is not a number and its row (1 is the row after the header)."""
    import pandas as pd

    if len(column) and not pd.api.types.is_numeric_dtype(column):
        numbers = pd.to_numeric(column, errors="coerce")
        bad = np.flatnonzero((numbers.isna() & column.notna()).to_numpy())
        first = int(bad[0]) if bad.size else int(np.argmax(column.notna().to_numpy()))
        row = column.index[first]
        where = f"row {row + 1} holds" if isinstance(row, int | np.integer) else "it holds"
        raise DataError(f"column {quoted_value(name)} is not numeric: {where} "
                        f"{quoted_value(column.iloc[first])}")
    return column.to_numpy(dtype=np.float64, na_value=np.nan)


def open_source(path: Path) -> CsvSource:
    """Open the CSV file ``path`` as a :class:`~smarttire.io.sources.Source`."""
    return CsvSource(path)


def read(path: Path) -> Recording:
    """Read the CSV recording ``path`` and, if present, its sidecar ``NAME.json``
    (:class:`CsvSource`, whole)."""
    with open_source(path) as source:
        return read_source(source)
