"""Per-revolution tables (the contract's per-revolution table): CSV, Parquet or MDF 4.

Each format carries every column's unit and description (:data:`TABLE_COLUMNS`):
Parquet in the field metadata, MDF 4 as each channel's unit and comment, CSV
in a sidecar ``NAME.json`` beside ``NAME.csv`` (:func:`table_sidecar`,
``"format": "smarttire-table"``). A ``NAME.json`` that is not a table's
sidecar (a recording's, a model file, another tool's) is not replaced
unless forced, and the CSV and its sidecar are replaced together.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from smarttire.errors import DataError
from smarttire.io._files import HashingFile, atomic_paths, foreign_files_allowed
from smarttire.io.csv import (
    HASH_KEY,
    TABLE_SIDECAR_FORMAT,
    check_csv_recording,
    check_hash,
    sidecar_path,
)
from smarttire.io.formats import named
from smarttire.io.mdf import MDF_VERSION, _asammdf, _quiet, open_mdf

if TYPE_CHECKING:  # pandas is imported where a DataFrame is read or made: a Parquet
    import pandas as pd  # table written from columns (``smarttire estimate``) needs none

__all__ = [
    "ATTACH_PREFIX",
    "TABLE_COLUMNS",
    "TABLE_EXTENSIONS",
    "TABLE_FORMAT",
    "TableWriter",
    "attach_table",
    "check_attach",
    "check_table_path",
    "is_table_sidecar",
    "read_table",
    "table_sidecar",
    "write_table",
]

TABLE_EXTENSIONS = (".csv", ".parquet", ".mf4")
#: The ``format`` of a CSV table's sidecar ``NAME.json``.
TABLE_FORMAT = TABLE_SIDECAR_FORMAT
#: A JSON file larger than this [bytes] is not taken for a table's sidecar.
_SIDECAR_MAX_BYTES = 16 << 20

#: Unit and meaning of each column of the per-revolution table. Parquet output
#: carries them in each field's metadata (``unit``, ``description``), so a
#: viewer shows them; columns of other names (``true_load`` of ``evaluate``)
#: are described by their prefix.
TABLE_COLUMNS: dict[str, tuple[str, str]] = {
    "revolution": ("", "index of the revolution in the recording, from 0"),
    "time": ("s", "time of the contact patch centre"),
    "period": ("s", "duration of the revolution"),
    "speed": ("m/s", "wheel centre speed"),
    "contact_length": ("m", "contact patch length along the road"),
    "radial_deflection": ("m", "peak radial displacement of the liner"),
    "lateral_deflection": ("m", "peak lateral displacement of the liner (signed)"),
    "lateral_slope": ("m/m", "slope of the initial linear part of the lateral profile"),
    "load": ("N", "tracked quasi-static vertical load"),
    "load_std": ("N", "one standard deviation of load"),
    "load_contact_length": ("N", "load from the contact length (the paper's comparison)"),
    "slip_angle": ("deg", "slip angle"),
    "tread_depth": ("mm", "tracked tread depth"),
    "flags": ("", "comma-separated flags of the revolution; empty when clean"),
    "contact_duration": ("s", "time between the contact edges"),
    "pressure": ("kPa", "inflation pressure (gauge)"),
    "load_revolution": ("N", "this revolution's own load measurement, road included"),
    "speed_from_period": ("m/s", "speed from the period and the rolling circumference"),
    "load_revolution_std": ("N", "one standard deviation of load_revolution"),
    "slip_angle_std": ("deg", "one standard deviation of slip_angle"),
    "tread_depth_std": ("mm", "one standard deviation of tread_depth"),
}


def _describe(name: str) -> tuple[str, str]:
    """Unit and meaning of a table column (``true_X``: the label of X)."""
    if name in TABLE_COLUMNS:
        return TABLE_COLUMNS[name]
    if name.startswith("true_") and name[5:] in TABLE_COLUMNS:
        unit, _ = TABLE_COLUMNS[name[5:]]
        return unit, f"the recording's label of {name[5:]}, averaged over the revolution"
    if name == "true_load_dynamic":
        return "N", "the recording's dynamic load label, averaged over the revolution"
    return "", ""


def table_sidecar(table: pd.DataFrame) -> dict[str, object]:
    """The sidecar of a CSV table: each column's unit and description, in order.

    Returns
    -------
    dict
        ``{"format": "smarttire-table", "version": 1, "n_revolutions": n,
        "columns": {name: {"unit": ..., "description": ...}}}``; a column of
        unknown meaning has both empty.
    """
    columns = {}
    for name in table.columns:
        unit, description = _describe(str(name))
        columns[str(name)] = {"unit": unit, "description": description}
    return {"format": TABLE_FORMAT, "version": 1, "n_revolutions": len(table),
            "columns": columns}


def _json_format(path: Path) -> str | None:
    """The ``format`` of the JSON object in ``path`` ("" when it has none), None if
    ``path`` is not a readable JSON object (a folder, a large or binary file)."""
    try:
        if path.is_dir() or path.stat().st_size > _SIDECAR_MAX_BYTES:
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    kind = data.get("format") if isinstance(data, dict) else None
    return kind if isinstance(kind, str) else ""


def is_table_sidecar(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a JSON file of ``"format": "smarttire-table"``."""
    return _json_format(Path(path)) == TABLE_FORMAT


def _check_table_sidecar(path: Path, force: bool | None) -> None:
    """Refuse to replace the ``NAME.json`` beside the CSV table ``path`` unless it
    is a table's sidecar (or ``force``)."""
    if force or (force is None and foreign_files_allowed()):
        return
    sidecar = sidecar_path(path)
    if not os.path.lexists(sidecar):
        return
    kind = _json_format(sidecar)
    if kind == TABLE_FORMAT:
        return
    what = ("a folder" if sidecar.is_dir() else "not a JSON file" if kind is None
            else "a smarttire model file" if kind == "smarttire-model"
            else "a CSV recording's sidecar" if kind == "smarttire-recording"
            else f"a {kind!r} file" if kind else "JSON that is not a table's sidecar")
    raise DataError(
        f"exists and is {what}; writing the table {path.name} would replace it with the "
        "table's column units (choose another name, move it away, or give --force)",
        str(sidecar),
    )


def _table_signals(table: pd.DataFrame, prefix: str = "") -> list[object]:
    """The table's columns as asammdf signals on its ``time`` column (the patch
    centres [s]), each with its unit and its description as the comment;
    ``flags`` as text; names prefixed with ``prefix``."""
    asammdf = _asammdf()
    time = table["time"].to_numpy(dtype=np.float64)
    ok = np.isfinite(time)
    time = time[ok]
    signals = []
    for name in table.columns:
        if name == "time":
            continue
        unit, description = _describe(str(name))
        values = table[name].to_numpy()[ok]
        extra: dict[str, str] = {}
        if name == "flags" or values.dtype == object:
            values = np.array([str(v).encode() for v in values], dtype="S")
            extra["encoding"] = "utf-8"
        else:
            values = values.astype(np.float64)
        signals.append(asammdf.Signal(values, time, name=f"{prefix}{name}", unit=unit,
                                      comment=description, **extra))
    return signals


def _mdf_with_units(table: pd.DataFrame, path: Path) -> None:
    """The table as MDF 4 channels (:func:`_table_signals`)."""
    asammdf = _asammdf()
    mdf = asammdf.MDF(version=MDF_VERSION)
    try:
        with _quiet():
            mdf.append(_table_signals(table), acq_name="smarttire",
                       comment="smarttire per-revolution table", common_timebase=True)
        with open(path, "wb") as out, _quiet():
            mdf.save(out, overwrite=True)
    finally:
        mdf.close()


#: Prefix of the estimates' channel names in a copy of the source MDF
#: (:func:`attach_table`), so that ``smarttire.load`` lies beside a ``load`` label.
ATTACH_PREFIX = "smarttire."
#: Extensions of an MDF source that :func:`attach_table` can copy (the registry's).
MDF_EXTENSIONS = named("mdf").extensions


def check_attach(source: str | os.PathLike[str], path: str | os.PathLike[str]) -> None:
    """Refuse an ``--attach`` whose source is not MDF 4 or whose output is not ``.mf4``.

    Raises
    ------
    DataError
        Naming the source (or the output).
    """
    source, path = Path(source), Path(path)
    if source.suffix.lower() not in MDF_EXTENSIONS:
        raise DataError(
            f"--attach writes the estimates into a copy of an MDF 4 recording, and this is "
            f"{source.suffix or 'a file without extension'!r} (drop --attach, or give "
            "-o TABLE.mf4 for the estimates alone)", str(source))
    if path.suffix.lower() != ".mf4":
        raise DataError("with --attach the output is the copy of the MDF recording: name "
                        "it .mf4", str(path))


def attach_table(table: pd.DataFrame, source: str | os.PathLike[str],
                 path: str | os.PathLike[str]) -> Path:
    """Write a copy of the MDF 4 recording ``source`` with the table in it.

    The copy holds every group of ``source`` as it was, and one more group,
    ``smarttire estimates``: each column of ``table`` as a channel named
    ``smarttire.NAME`` (:data:`ATTACH_PREFIX`) with its unit and description,
    on the revolutions' ``time`` [s], the source's own time base. An MDF
    viewer (asammdf's GUI, say) then overlays the estimates on the raw
    signals; :func:`smarttire.read` of the copy reads the same recording as
    of the source.

    Parameters
    ----------
    table : pandas.DataFrame
        The per-revolution table of ``source``.
    source : path
        The MDF 4 recording (``.mf4``) it was estimated from; not changed.
    path : path
        The copy (``.mf4``), written under a temporary name and renamed.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    DataError
        If ``source`` is not MDF (:func:`check_attach`) or cannot be read.
    """
    check_attach(source, path)
    source, path = Path(source), Path(path)
    mdf = open_mdf(source)
    try:
        with _quiet():
            mdf.append(_table_signals(table, ATTACH_PREFIX), acq_name="smarttire estimates",
                       comment="smarttire per-revolution estimates", common_timebase=True)
        with atomic_paths(path) as (tmp,), open(tmp, "wb") as out, _quiet():
            mdf.save(out, overwrite=True)
    finally:
        mdf.close()
    return path


def _parquet_with_units(table: pd.DataFrame, path: Path) -> None:
    arrow = pa.Table.from_pandas(table, preserve_index=False)
    pq.write_table(arrow.cast(_with_units(arrow.schema)), path)


#: The key-value metadata ``smarttire`` of a Parquet table: what it is
#: (:func:`smarttire.io.outputs.identify`).
PARQUET_MARK = json.dumps({"format": TABLE_FORMAT, "version": 1}).encode()


def _check(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in TABLE_EXTENSIONS:
        raise DataError(
            f"a per-revolution table is {' or '.join(TABLE_EXTENSIONS)}, not "
            f"{suffix or 'a file without extension'!r} (name it with one of those)",
            str(path),
        )
    return suffix


def check_table_path(path: str | os.PathLike[str], force: bool | None = None) -> Path:
    """Refuse a table path of the wrong extension, or a CSV recording's (unless ``force``).

    A per-revolution table written as ``NAME.csv`` over a CSV recording
    (one whose ``NAME.json`` is a recording's sidecar) would replace the
    recording and leave its sidecar describing a table.

    Raises
    ------
    DataError
        Naming ``path``.
    """
    path = Path(path)
    if _check(path) == ".csv":
        check_csv_recording(path, force)
        _check_table_sidecar(path, force)
    return path


def write_table(
    table: pd.DataFrame, path: str | os.PathLike[str], force: bool | None = None
) -> Path:
    """Write a per-revolution table atomically (CSV keeps 17 significant digits).

    Parameters
    ----------
    table : pandas.DataFrame
    path : str or path-like
        ``.csv``, ``.parquet`` or ``.mf4``; written under a temporary name and
        renamed (a replaced file keeps its permissions). A CSV gets the
        sidecar ``NAME.json`` with each column's unit and description
        (:func:`table_sidecar`), renamed together with it. Parquet fields carry
        each column's ``unit`` and ``description`` (:data:`TABLE_COLUMNS`);
        MDF 4 (asammdf) writes each column as a channel with its unit and its
        description as the comment, on the revolutions' ``time`` [s], so an
        MDF viewer overlays the estimates on the raw signals of the same
        drive.
    force : bool, optional
        Replace a CSV recording at ``path``, or a ``NAME.json`` beside it
        that is not a table's sidecar (see :func:`check_table_path`).

    Returns
    -------
    pathlib.Path
    """
    path = check_table_path(path, force)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        with atomic_paths(path, sidecar_path(path)) as (tmp, tmp_meta):
            with open(tmp, "wb") as raw:
                out = HashingFile(raw)
                out.write(table.to_csv(index=False, float_format="%.17g"))
            sidecar = {**table_sidecar(table), HASH_KEY: out.hexdigest()}
            tmp_meta.write_text(json.dumps(sidecar, indent=2) + "\n", encoding="utf-8")
            check_table_path(path, force)  # just before the renames: what is there now
        return path
    with atomic_paths(path) as (tmp,):
        if suffix == ".mf4":
            _mdf_with_units(table, tmp)
        else:
            _parquet_with_units(table, tmp)
    return path


class TableWriter:
    """A per-revolution table written as its rows come, committed at the end.

    What :func:`write_table` writes, for a table that never has to be whole in
    memory: Parquet gets one row group per :data:`ROW_GROUP_ROWS` rows, a CSV
    its lines appended, each into a temporary file beside ``path``; on
    :meth:`close` the file (and a CSV's sidecar, whose ``n_revolutions`` is
    then known) is renamed into place as :func:`write_table` does, so a
    reader never sees half a table and a failure leaves what was there. MDF 4
    (``.mf4``) keeps the rows and writes them at the end (asammdf writes a
    file whole). The table read back equals :func:`write_table`'s of the
    rows joined.

    Parameters
    ----------
    path : str or path-like
        ``.csv``, ``.parquet`` or ``.mf4`` (checked as by :func:`check_table_path`).
    force : bool, optional
        As for :func:`write_table`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import pandas as pd
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = pathlib.Path(tmp) / "t.parquet"
    ...     with TableWriter(path) as out:
    ...         out.write(pd.DataFrame({"time": [0.1, 0.2], "flags": ["", "gap"]}))
    ...         out.write(pd.DataFrame({"time": [0.3], "flags": [""]}))
    ...     len(read_table(path))
    3

    A block may also be a mapping of column names to values (numbers as
    arrays, ``flags`` as str), written to Parquet without pandas:

    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = pathlib.Path(tmp) / "t.parquet"
    ...     with TableWriter(path) as out:
    ...         out.write({"time": np.array([0.1, 0.2]), "flags": ["", "gap"]})
    ...     read_table(path)["flags"].tolist()
    ['', 'gap']
    """

    def __init__(self, path: str | os.PathLike[str], force: bool | None = None) -> None:
        self.path = check_table_path(path, force)
        self.force = force
        self.suffix = self.path.suffix.lower()
        self.n_rows = 0
        self._pending: list[pd.DataFrame | Mapping[str, Any]] = []
        self._n_pending = 0
        self._columns: list[str] | None = None
        self._stack: contextlib.ExitStack | None = None
        self._tmps: list[Path] = []
        self._writer: Any = None
        self._schema: Any = None
        self._empty: pd.DataFrame | Mapping[str, Any] | None = None

    def __enter__(self) -> TableWriter:
        self._open()
        return self

    def __exit__(self, kind: object, exc: BaseException | None, tb: object) -> None:
        if exc is None:
            self.close()
        else:
            self._finish(exc)

    def _open(self) -> None:
        if self._stack is not None:
            return
        paths = [self.path, sidecar_path(self.path)] if self.suffix == ".csv" else [self.path]
        stack = contextlib.ExitStack()
        self._tmps = list(stack.enter_context(atomic_paths(*paths)))
        self._stack = stack

    def write(self, table: pd.DataFrame | Mapping[str, Any]) -> None:
        """Add rows (the same columns every time): a DataFrame, or a mapping of
        column names to values (numbers as arrays, ``flags`` as str)."""
        names = [str(c) for c in (table.keys() if isinstance(table, Mapping)
                                  else table.columns)]
        if self._columns is None:
            self._columns = names
        elif names != self._columns:
            raise ValueError(f"a block has columns {names}; the table has {self._columns}")
        n = _n_rows(table)
        if n == 0:
            if self._empty is None:
                self._empty = table  # the columns' types, for a table of no rows
            return
        self._open()
        self._pending.append(table)
        self._n_pending += n
        self.n_rows += n
        if self.suffix != ".mf4" and self._n_pending >= ROW_GROUP_ROWS:
            self._flush()

    def _joined(self) -> pd.DataFrame:
        import pandas as pd

        parts, self._pending, self._n_pending = self._pending, [], 0
        frames = [pd.DataFrame(dict(p)) if isinstance(p, Mapping) else p for p in parts]
        return frames[0] if len(frames) == 1 else pd.concat(frames, ignore_index=True)

    def _flush(self) -> None:
        if not self._pending:
            return
        tmp = self._tmps[0]
        if self.suffix == ".csv":
            table = self._joined()
            first = self._writer is None
            if first:
                self._writer = HashingFile(open(tmp, "wb"))
            self._writer.write(table.to_csv(index=False, header=first, float_format="%.17g"))
            return
        parts, self._pending, self._n_pending = self._pending, [], 0
        arrow = [_arrow(part) for part in parts]
        if self._writer is None:
            self._schema = _with_units(arrow[0].schema)
            self._writer = pq.ParquetWriter(tmp, self._schema)
        joined = arrow[0] if len(arrow) == 1 else pa.concat_tables(
            [a.cast(arrow[0].schema) for a in arrow])
        self._writer.write_table(joined.cast(self._schema),
                                 row_group_size=max(joined.num_rows, 1))

    def close(self) -> Path:
        """Write what is left and put the table (and a CSV's sidecar) in place."""
        self._finish(None)
        return self.path

    def _finish(self, exc: BaseException | None) -> None:
        stack, self._stack = self._stack, None
        if stack is None:
            if exc is None:  # nothing written yet, nothing opened: an empty table
                write_table(_no_rows(self._columns or []), self.path, self.force)
            return
        try:
            if exc is None:
                self._write_rest()
            self._close_writer()  # a Parquet footer is written here: the disk may be full
        except BaseException as error:
            self._close_writer()
            if not stack.__exit__(type(error), error, error.__traceback__):
                raise
            return
        if exc is None:
            stack.close()
        else:
            stack.__exit__(type(exc), exc, exc.__traceback__)

    def _write_rest(self) -> None:
        columns = self._columns or []
        if self.suffix == ".mf4":
            _mdf_with_units(self._joined() if self._pending else _no_rows(columns),
                            self._tmps[0])
            return
        if self._pending:
            self._flush()
        if self._writer is None:  # no rows at all: the table of no revolutions
            if self.suffix == ".csv":
                self._writer = HashingFile(open(self._tmps[0], "wb"))
                self._writer.write(_no_rows(columns).to_csv(index=False))
            elif isinstance(self._empty, Mapping):  # typed columns, and no pandas
                arrow = _arrow(self._empty)
                pq.write_table(arrow.cast(_with_units(arrow.schema)), self._tmps[0])
            else:
                _parquet_with_units(_no_rows(columns), self._tmps[0])
        if self.suffix == ".csv":
            assert isinstance(self._writer, HashingFile)
            digest = self._writer.hexdigest()
            self._close_writer()
            sidecar = table_sidecar(_no_rows(columns))
            sidecar["n_revolutions"] = self.n_rows
            sidecar[HASH_KEY] = digest
            self._tmps[1].write_text(json.dumps(sidecar, indent=2) + "\n", encoding="utf-8")
            check_table_path(self.path, self.force)  # just before the renames

    def _close_writer(self) -> None:
        writer, self._writer = self._writer, None
        if writer is not None:
            writer.close()


#: Rows of a per-revolution table written at a time by :class:`TableWriter`
#: (a Parquet row group): about 20 minutes of driving at 60 km/h, under 2 MB.
ROW_GROUP_ROWS = 1 << 13


def _no_rows(columns: list[str]) -> pd.DataFrame:
    """A table of these columns and no rows."""
    import pandas as pd

    return pd.DataFrame(columns=columns)


def _n_rows(table: pd.DataFrame | Mapping[str, Any]) -> int:
    """Rows of a DataFrame or of a mapping of columns."""
    if isinstance(table, Mapping):
        return len(next(iter(table.values()))) if table else 0
    return len(table)


def _arrow(table: pd.DataFrame | Mapping[str, Any]) -> Any:
    """A block of the table as a :class:`pyarrow.Table`.

    A DataFrame goes through pyarrow's own conversion. A mapping of columns is
    built from its buffers (:func:`_arrow_column`): ``pyarrow.array`` would
    import pandas (about a quarter of a second) to ask whether its input is a
    pandas object, and the result is the same: numbers with NaN as null, text
    (``flags``) as ``large_string``.
    """
    if not isinstance(table, Mapping):
        return pa.Table.from_pandas(table, preserve_index=False)
    return pa.Table.from_arrays([_arrow_column(name, values) for name, values in table.items()],
                                names=[str(name) for name in table])


def _arrow_column(name: str, values: Any) -> Any:
    """One column as a pyarrow array, as ``pyarrow.Table.from_pandas`` makes it."""
    array = values if isinstance(values, np.ndarray) else np.asarray(values)
    if name == "flags" or array.dtype.kind not in "fiub":
        encoded = [str(v).encode() for v in values]
        offsets = np.zeros(len(encoded) + 1, dtype=np.int64)
        np.cumsum([len(e) for e in encoded], out=offsets[1:])
        return pa.Array.from_buffers(pa.large_string(), len(encoded),
                                     [None, pa.py_buffer(offsets), pa.py_buffer(b"".join(encoded))])
    if array.dtype.kind == "b":
        array = array.astype(np.float64)  # not in the table; kept numeric all the same
    array = np.ascontiguousarray(array, dtype=np.float64 if array.dtype.kind == "f"
                                 else np.int64)
    kind = pa.float64() if array.dtype.kind == "f" else pa.int64()
    missing = np.isnan(array) if array.dtype.kind == "f" else None
    if missing is None or not missing.any():
        return pa.Array.from_buffers(kind, array.size, [None, pa.py_buffer(array)])
    valid = np.packbits(~missing, bitorder="little")
    return pa.Array.from_buffers(kind, array.size, [pa.py_buffer(valid), pa.py_buffer(array)],
                                 null_count=int(missing.sum()))


def _with_units(schema: Any) -> Any:
    """``schema`` with each known column's unit and description in its field metadata."""
    fields = []
    for field in schema:
        unit, description = _describe(field.name)
        meta = dict(field.metadata or {})
        if unit or description:
            meta.update({b"unit": unit.encode(), b"description": description.encode()})
        fields.append(field.with_metadata(meta))
    return pa.schema(fields, metadata={**(schema.metadata or {}), b"smarttire": PARQUET_MARK})


def read_table(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a per-revolution table written by :func:`write_table`.

    Raises
    ------
    DataError
        Naming ``path``: missing, a folder, empty, unreadable in its format,
        a recording (acceleration channels), or without a ``time`` column.
    """
    import pandas as pd

    path = Path(path)
    if path.is_dir():
        raise DataError("is a folder, not a per-revolution table (give the table file "
                        "that smarttire estimate wrote)", str(path))
    suffix = _check(path)
    if not path.exists():
        raise DataError("no such file", str(path))
    if path.stat().st_size == 0:
        raise DataError("the file is empty (not a per-revolution table)", str(path))
    try:
        if suffix == ".mf4":
            table = _read_mdf_table(path)
        elif suffix == ".csv":
            from smarttire.io.csv import check_line_lengths

            check_line_lengths(path)
            _check_table_hash(path)
            table = _float_columns(pd.read_csv(path, converters={"flags": str}))
        else:
            from smarttire.io.parquet import check_footer

            check_footer(path, pq.ParquetFile(path).metadata)  # before pandas allocates
            table = pd.read_parquet(path)
    except DataError as exc:
        raise exc.with_source(str(path)) from None
    except Exception as exc:  # each reader's own error: the file is not a table
        detail = " ".join(str(exc).split())[:200]
        raise DataError(f"cannot be read as a {suffix[1:]} per-revolution table ({detail})",
                        str(path)) from None
    if "acc_radial" in table or "acc_tangential" in table:
        raise DataError(
            "is a recording (it has acceleration channels), not a per-revolution table "
            "of `smarttire estimate` (run `smarttire estimate` on it first)", str(path))
    if "time" not in table:
        raise DataError(
            "has no 'time' column: not a per-revolution table of `smarttire estimate`",
            str(path))
    if "flags" in table:  # an empty field is no flag, not a missing value
        # (a column of no flags at all may come back as float NaN: cast before filling)
        flags = table["flags"].astype(object)
        table["flags"] = flags.where(flags.notna(), "").astype(str)
    return table


def _check_table_hash(path: Path) -> None:
    """Refuse a CSV table whose sidecar holds the hash of another CSV
    (:func:`smarttire.io.csv.check_hash`)."""
    sidecar = sidecar_path(path)
    if _json_format(sidecar) != TABLE_FORMAT:
        return
    meta = json.loads(sidecar.read_text(encoding="utf-8"))
    check_hash(path, sidecar, meta.get(HASH_KEY))


#: Columns of a per-revolution table that hold integers (every other number is a float).
INTEGER_COLUMNS = ("revolution",)


def _float_columns(table: pd.DataFrame) -> pd.DataFrame:
    """``table`` with each numeric column float64 but :data:`INTEGER_COLUMNS`: CSV
    text does not say ``4000`` is a float, and pandas would read an integer,
    where the table written (and Parquet and MDF 4 read back) has float64."""
    import pandas as pd

    for name in table.columns:
        if name not in INTEGER_COLUMNS and pd.api.types.is_numeric_dtype(table[name]) \
                and not pd.api.types.is_bool_dtype(table[name]):
            table[name] = table[name].astype("float64")
    return table


def _read_mdf_table(path: Path) -> pd.DataFrame:
    """A table written by :func:`write_table` as MDF 4."""
    import pandas as pd

    mdf = open_mdf(path)
    try:
        columns: dict[str, object] = {}
        names = [ch.name for group in mdf.groups for ch in group.channels]
        for name in names:
            if name in columns or name == "time":  # "time" is the master channel
                continue
            with _quiet():
                sig = mdf.get(name)
            if "time" not in columns:
                columns["time"] = sig.timestamps
            values = sig.samples
            if values.dtype.kind == "S":
                values = [v.decode() for v in values]
            columns[name] = values
    finally:
        mdf.close()
    return pd.DataFrame(columns)
