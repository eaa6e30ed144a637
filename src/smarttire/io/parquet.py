"""Parquet recording files.

One table, one column per channel (float64), and the metadata object of the
contract (:meth:`Recording.metadata_json`) as JSON in the Arrow schema metadata
under the key ``smarttire`` (DESIGN.md section 5). Each column also carries its
unit in its field metadata under ``unit``, for other tools; smarttire reads
units from the contract and ``metadata["units"]`` only.

A Parquet file without ``smarttire`` metadata (e.g. written by
``pandas.DataFrame.to_parquet``) is read with the sample rate inferred from the
median time step, which the processing history records.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from smarttire.errors import DataError
from smarttire.io._files import atomic_paths, check_not_empty, infer_sample_rate
from smarttire.recording import Recording, metadata_from_text

__all__ = ["METADATA_KEY", "read", "write"]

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


def read(path: Path) -> Recording:
    """Read the Parquet recording file ``path``."""
    check_not_empty(path)
    try:
        table = pq.read_table(path)
    except pa.ArrowException as exc:
        reason = str(exc).replace(f"'{path}': ", "").replace(f"{path}: ", "")
        raise DataError(f"not a readable Parquet file (truncated or corrupt?): {reason}") from None
    names = [str(n) for n in table.column_names]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise DataError(f"duplicated column {', '.join(duplicates)}")
    columns: dict[str, Any] = {}
    for name, column in zip(names, table.columns, strict=True):
        kind = column.type
        if not (pa.types.is_floating(kind) or pa.types.is_integer(kind)):
            raise DataError(f"column {name!r} is not numeric (it holds {kind})")
        columns[name] = np.asarray(column.to_numpy(), dtype=np.float64)
    schema_meta = table.schema.metadata or {}
    if METADATA_KEY in schema_meta:
        try:
            text = schema_meta[METADATA_KEY].decode("utf-8")
        except UnicodeDecodeError:
            raise DataError("the 'smarttire' schema metadata is not UTF-8 text") from None
        return Recording.from_metadata_json(columns, metadata_from_text(text))
    provisional = Recording(columns, 1.0)
    rate, note = infer_sample_rate(provisional.time, "no 'smarttire' metadata in the file")
    return Recording(provisional.channels, rate, history=[note])
