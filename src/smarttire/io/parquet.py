"""Parquet recording files.

One table, one column per channel (float64), and the metadata object of the
contract (:meth:`Recording.metadata_json`) as JSON in the Arrow schema metadata
under the key ``smarttire`` (the recording file contract). Each column also carries its
unit in its field metadata under ``unit``, for other tools; smarttire reads
a unit from the field metadata too: a contract channel whose declared unit
differs from the contract's is converted (pint), as for MDF.

A Parquet file without ``smarttire`` metadata (e.g. written by
``pandas.DataFrame.to_parquet``) is read with the sample rate inferred from the
median time step, which the processing history records.

The footer is checked against the file's size before anything is read
(:func:`check_footer`): a row count the file's bytes cannot hold is refused
as a damaged file, never allocated.

Reading goes from the file's column chunks straight to float64 numpy arrays
that share the Arrow buffers (:func:`column_to_float64`): neither
:func:`pyarrow.parquet.read_table` (which imports ``pyarrow.dataset`` and with it
pandas) nor ``to_numpy`` (which imports pandas for its conversion) is on the
common path, so reading a recording costs no pandas import and no copy.
``read(path, columns=[...])`` reads only some of the channels. Whole or in
blocks of row groups (:mod:`smarttire.io.chunked`), the file is read by one
reader, :class:`ParquetSource`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from smarttire.errors import DataError
from smarttire.io import _thrift
from smarttire.io._files import atomic_paths, check_not_empty
from smarttire.io.sources import Source, read_source
from smarttire.recording import REQUIRED_CHANNELS, Recording, metadata_from_text

__all__ = ["METADATA_KEY", "ParquetSource", "check_footer", "column_to_float64", "open_source",
           "read", "write"]

#: Key of the schema metadata that holds the recording's metadata JSON.
METADATA_KEY = b"smarttire"


def write(recording: Recording, path: Path) -> None:
    """Write ``recording`` to the Parquet file ``path`` (atomically)."""
    meta = json.dumps(recording.metadata_json(), allow_nan=False)
    fields = []
    arrays = []
    for name, column in recording.channels.items():
        unit = recording.unit(name)
        fields.append(pa.field(name, pa.float64(), metadata={b"unit": unit.encode()}))
        arrays.append(pa.array(column, type=pa.float64()))
    schema = pa.schema(fields, metadata={METADATA_KEY: meta.encode()})
    table = pa.Table.from_arrays(arrays, schema=schema)
    with atomic_paths(path) as (tmp,):
        pq.write_table(table, tmp)


class ParquetSource(Source):
    """A Parquet file read one row group at a time (pyarrow), or whole.

    Raises
    ------
    DataError
        If the file is not Parquet (empty, truncated, corrupt), its footer
        claims more rows than its bytes can hold (:func:`check_footer`), a
        column name is not UTF-8 or is duplicated, its ``smarttire`` metadata
        is not a recording's, or (:meth:`select`) a column read is not numeric.
    """

    format = "parquet"

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        check_not_empty(path)
        try:
            self._file = pq.ParquetFile(path)
        except UnicodeDecodeError as exc:
            raise DataError(_not_utf8(exc)) from None
        except pa.ArrowException as exc:
            if _footer_missing(path):
                raise DataError(
                    "a Parquet file without its footer: a logger still writing it, or a "
                    "copy cut short (Parquet lists its row groups only in the footer, "
                    "written when the file is closed: read it once its writer has "
                    "closed it, or have the logger write one file per block)") from None
            reason = str(exc).replace(f"'{path}': ", "").replace(f"{path}: ", "")
            raise DataError(
                f"not a readable Parquet file (truncated or corrupt?): {reason} (check that "
                "it is the file the logger wrote, whole; `smarttire info` opens any "
                "supported file)") from None
        check_footer(path, self._file.metadata)
        try:
            schema = self._file.schema_arrow
        except UnicodeDecodeError as exc:
            raise DataError(_not_utf8(exc)) from None
        names = [str(n) for n in schema.names]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise DataError(f"duplicated column {', '.join(duplicates)}")
        self.available = self.columns = names
        self._non_numeric: dict[str, str] = {}
        for f in schema:
            unit = (f.metadata or {}).get(b"unit")
            if unit:
                self.units[f.name] = unit.decode("utf-8", "replace")
            if not (pa.types.is_floating(f.type) or pa.types.is_integer(f.type)):
                self._non_numeric[f.name] = str(f.type)
        meta = (schema.metadata or {}).get(METADATA_KEY)
        if meta is not None:
            try:
                text = meta.decode("utf-8")
            except UnicodeDecodeError:
                raise DataError("the 'smarttire' schema metadata is not UTF-8 text") from None
            self.metadata = metadata_from_text(text)
        self.n_samples = self._file.metadata.num_rows
        self.no_rate_reason = "no 'smarttire' metadata in the file"

    def _select(self, names: list[str], primary: list[str],
                groups: dict[str, int | str | None]) -> None:
        super()._select(names, primary, groups)
        for name in names:
            if name in self._non_numeric:
                raise DataError(
                    f"column {name!r} is not numeric (it holds {self._non_numeric[name]})")

    def blocks(self, block_samples: int | None) -> Iterator[dict[str, np.ndarray]]:
        try:
            if block_samples is None:
                table = self._file.read(columns=self.selected)
                yield {n: column_to_float64(table.column(n)) for n in self.selected}
                return
            # Record batches of block_samples rows, decoded one at a time: the
            # file's column chunks are read through a small buffer (no
            # pre-buffering), so memory is about one row group's decoded
            # columns however long the file.
            batches = pq.ParquetFile(self.path, pre_buffer=False, buffer_size=_READ_BUFFER)
            for batch in batches.iter_batches(
                batch_size=block_samples, columns=self.selected, use_threads=False
            ):
                yield {n: column_to_float64(batch.column(n)) for n in self.selected}
        except (pa.ArrowException, OSError) as exc:
            raise DataError(f"cannot read the data (truncated or corrupt?): {exc}") from None


#: Most rows a column chunk is taken to encode per byte of its decoded pages. The
#: densest encodings (a constant column as a dictionary and RLE runs, or an
#: all-null column) reach a few hundred rows per byte with pyarrow's page of
#: 20,000 rows; this bound leaves a hundredfold margin above that.
MAX_ROWS_PER_BYTE = 1 << 16
#: Largest ratio of a column chunk's decoded size to its size in the file
#: (zstd on a constant column reaches about 1,600).
MAX_COMPRESSION_RATIO = 1 << 16


def check_footer(path: Path, metadata: pq.FileMetaData) -> None:
    """Refuse a Parquet footer whose row counts the file's bytes cannot hold.

    The footer says how many rows each row group has, and the readers
    allocate by it: a damaged or forged count (10**12 rows in a file of a
    few hundred kilobytes) would take all the memory before a byte is
    decoded. Checked from the footer alone, before anything is read: every
    column chunk lies within the file; a row group has at most
    :data:`MAX_ROWS_PER_BYTE` rows per decoded byte of each of its column
    chunks, a decoded byte counted for at most :data:`MAX_COMPRESSION_RATIO`
    per byte in the file; a flat column chunk holds a value (or null) for
    each row; and the file's row count is the sum of its row groups'. A
    footer forged consistently in every one of these fields still passes;
    pyarrow then fails on the pages, as on any corrupt file.

    Parameters
    ----------
    path : pathlib.Path
        The file (for its size).
    metadata : pyarrow.parquet.FileMetaData
        Its footer.

    Raises
    ------
    DataError
        ``"the file's footer claims N rows in M bytes: the file is damaged"``.
    """
    size = path.stat().st_size
    flat = [metadata.schema.column(i).max_repetition_level == 0
            for i in range(metadata.num_columns)]
    try:  # the chunks from our own decoding: pyarrow's accessor may abort on a bad one
        footer = _thrift.parquet_footer(path)
    except (OSError, ValueError):
        raise DataError("the file's footer cannot be decoded: the file is damaged") from None
    groups = _items(_thrift.field(footer, 4))
    file_rows = _integer(_thrift.field(footer, 3))
    total = 0
    for g, group_fields in enumerate(groups):
        if not isinstance(group_fields, list):
            raise DataError(_damaged(file_rows, size))
        rows = _integer(_thrift.field(group_fields, 3))
        for c, chunk_fields in enumerate(_items(_thrift.field(group_fields, 1))):
            meta = _thrift.field(chunk_fields, 3) if isinstance(chunk_fields, list) else None
            if not isinstance(meta, list):
                raise DataError(_damaged(rows, size))
            stored, decoded = _integer(_thrift.field(meta, 7)), _integer(_thrift.field(meta, 6))
            offsets = [o for o in (_thrift.field(meta, 11), _thrift.field(meta, 9))
                       if isinstance(o, int)]
            start = min(offsets, default=0)
            if stored < 0 or decoded < 0 or start < 0 or start + stored > size:
                name = ".".join(p.decode("utf-8", "replace") for p in
                                _items(_thrift.field(meta, 3)) if isinstance(p, bytes))
                raise DataError(
                    f"the file's footer puts column {_short(name)} of row "
                    f"group {g} at bytes {start} to {start + stored} of a file of {size} "
                    "bytes: the file is damaged")
            capacity = min(decoded, stored * MAX_COMPRESSION_RATIO) * MAX_ROWS_PER_BYTE
            values = _integer(_thrift.field(meta, 5))
            if rows > capacity or (c < len(flat) and flat[c] and values < rows):
                raise DataError(_damaged(rows, size))
        if rows < 0:
            raise DataError(_damaged(rows, size))
        total += rows
    if file_rows != total or metadata.num_rows != total:
        raise DataError(_damaged(metadata.num_rows, size))


def _items(value: object) -> list[object]:
    """The items of a decoded Thrift list (none when ``value`` is not one)."""
    if isinstance(value, tuple) and len(value) == 2 and isinstance(value[1], list):
        return value[1]
    return []


def _integer(value: object) -> int:
    """A decoded Thrift integer; -1 (damaged) when the field is absent or not one."""
    return value if isinstance(value, int) and not isinstance(value, bool) else -1


def _damaged(rows: int, size: int) -> str:
    return f"the file's footer claims {rows} rows in {size} bytes: the file is damaged"


def _short(text: object, limit: int = 80) -> str:
    """``repr(text)``, cut to about ``limit`` characters for a message."""
    quoted = repr(text)
    return quoted if len(quoted) <= limit else quoted[: limit - 1] + "…"


def _not_utf8(exc: UnicodeDecodeError) -> str:
    """The message for a name in the footer that is not UTF-8 (``exc.object``: its bytes)."""
    return (f"column name {_short(bytes(exc.object))} is not UTF-8: the file is damaged, "
            "or its writer did not encode its names as Parquet requires")


def _footer_missing(path: Path) -> bool:
    """Whether ``path`` starts as Parquet (``PAR1``) and does not end as it."""
    try:
        with open(path, "rb") as f:
            head = f.read(4)
            f.seek(-4, os.SEEK_END)
            return head == b"PAR1" and f.read(4) != b"PAR1"
    except OSError:
        return False


#: Bytes read from a Parquet file at a time by the block-wise reader.
_READ_BUFFER = 1 << 20


def open_source(path: Path) -> ParquetSource:
    """Open the Parquet file ``path`` as a :class:`~smarttire.io.sources.Source`."""
    return ParquetSource(path)


def read(path: Path, columns: Iterable[str] | None = None) -> Recording:
    """Read the Parquet recording file ``path`` (:class:`ParquetSource`, whole).

    Parameters
    ----------
    path : pathlib.Path
        The file (which exists).
    columns : iterable of str, optional
        Channels to read (default: all). The required channels (``time``,
        ``acc_radial``, ``acc_tangential``) are always read; a name the file
        does not hold is skipped (an input may be a metadata constant instead
        of a column). Only the columns read are decoded from the file.

    Returns
    -------
    Recording

    Raises
    ------
    DataError
        If the file is not Parquet (empty, truncated, corrupt), a column name
        is duplicated, a column read is not numeric, or the columns and
        metadata do not make a valid recording.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> t = np.arange(4) / 1000.0
    >>> rec = Recording({"time": t, "acc_radial": np.ones(4), "acc_tangential": np.zeros(4),
    ...                  "acc_lateral": np.zeros(4), "load": np.full(4, 4000.0)}, 1000.0)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write(rec, pathlib.Path(tmp) / "run.parquet")
    ...     read(pathlib.Path(tmp) / "run.parquet", columns=["acc_lateral"]).channel_names
    ['time', 'acc_radial', 'acc_tangential', 'acc_lateral']
    """
    with open_source(path) as source:
        if columns is not None:
            asked = {*REQUIRED_CHANNELS, *columns}
            source.columns = [name for name in source.columns if name in asked]
        return read_source(source)


def column_to_float64(column: pa.ChunkedArray | pa.Array) -> np.ndarray:
    """A numeric Arrow column as a float64 numpy array, without pandas.

    A float64 chunk without nulls (what :func:`write` stores, and most
    loggers) is viewed in place: one chunk gives a read-only view of the Arrow
    buffer, as ``to_numpy`` does; several are copied once into one array.
    Other chunks (integers, float32, nulls) go through ``to_numpy``, whose
    nulls become NaN.

    Parameters
    ----------
    column : pyarrow.ChunkedArray or pyarrow.Array
        Integer or floating point values.

    Returns
    -------
    ndarray of float64

    Examples
    --------
    >>> import pyarrow as pa
    >>> column_to_float64(pa.chunked_array([[0.5, 1.5], [2.5]])).tolist()
    [0.5, 1.5, 2.5]
    """
    chunks = column.chunks if isinstance(column, pa.ChunkedArray) else [column]
    parts = [_chunk_to_float64(chunk) for chunk in chunks if len(chunk)]
    if not parts:
        return np.zeros(0)
    if len(parts) == 1:
        return parts[0]
    return np.concatenate(parts)


def _chunk_to_float64(chunk: pa.Array) -> np.ndarray:
    if pa.types.is_float64(chunk.type) and chunk.null_count == 0:
        data = chunk.buffers()[1]
        view = np.frombuffer(data, dtype=np.float64, count=len(chunk), offset=8 * chunk.offset)
        view.flags.writeable = False  # the Arrow buffer is shared, and immutable to Arrow
        return view
    # Rare: ``to_numpy`` imports pandas (a few hundred ms) for the conversion.
    return np.asarray(chunk.to_numpy(zero_copy_only=False), dtype=np.float64)
