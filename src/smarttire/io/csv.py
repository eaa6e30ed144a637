"""CSV recording files with a JSON sidecar.

``NAME.csv`` holds one header line of channel names and one line per sample;
``NAME.json`` beside it holds the metadata object of the contract
(DESIGN.md section 5). Floats are written as their shortest round-trip text
(Python's ``repr``), so reading a file smarttire wrote gives back the same bits;
NaN is written ``NaN``. Without a sidecar (a file written by hand or by another
tool) the sample rate is inferred from the median time step, and the
processing history says so.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from smarttire.errors import DataError
from smarttire.io._files import atomic_paths, check_not_empty, infer_sample_rate
from smarttire.recording import Recording, metadata_from_text

__all__ = ["read", "sidecar_path", "write"]

#: Rows formatted and written at a time.
_CHUNK = 65536
#: pandas before 3.0 parses floats exactly only when asked to.
_READ_OPTIONS: dict[str, Any] = (
    {"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 3 else {}
)


def sidecar_path(path: Path) -> Path:
    """The metadata sidecar of ``path``: ``NAME.json`` beside ``NAME.csv``."""
    return path.with_suffix(".json")


def _format_column(column: np.ndarray) -> list[str]:
    text = list(map(repr, column.tolist()))
    for i in np.flatnonzero(np.isnan(column)).tolist():
        text[i] = "NaN"
    return text


def write(recording: Recording, path: Path) -> None:
    """Write ``recording`` to ``path`` and its metadata to the sidecar (atomically)."""
    meta = json.dumps(recording.metadata_json(), indent=2, allow_nan=False) + "\n"
    columns = list(recording.channels.values())
    header = io.StringIO()
    csv.writer(header, lineterminator="\n").writerow(recording.channel_names)
    with atomic_paths(sidecar_path(path), path) as (tmp_meta, tmp_csv):
        tmp_meta.write_text(meta, encoding="utf-8")
        with open(tmp_csv, "w", encoding="utf-8", newline="") as out:
            out.write(header.getvalue())
            for start in range(0, recording.n_samples, _CHUNK):
                block = [_format_column(c[start : start + _CHUNK]) for c in columns]
                out.write("\n".join(map(",".join, zip(*block, strict=True))))
                out.write("\n")


def read(path: Path) -> Recording:
    """Read the CSV recording ``path`` and, if present, its sidecar ``NAME.json``."""
    check_not_empty(path)
    try:
        df = pd.read_csv(path, skipinitialspace=True, **_READ_OPTIONS)
    except pd.errors.EmptyDataError:
        raise DataError("the file has no header line") from None
    except pd.errors.ParserError as exc:
        raise DataError(f"not a valid CSV file: {str(exc).strip()}") from None
    except UnicodeDecodeError:
        raise DataError("not a text (UTF-8) CSV file") from None
    columns: dict[str, Any] = {}
    for name in df.columns:
        if str(name).startswith("Unnamed: "):
            raise DataError(f"a column has no name (column {df.columns.get_loc(name) + 1})")
        column = df[name]
        if len(column) and not pd.api.types.is_numeric_dtype(column):
            sample = column.dropna().iloc[0] if column.notna().any() else ""
            raise DataError(f"column {name!r} is not numeric (it holds {sample!r})")
        columns[str(name)] = column.to_numpy(dtype=np.float64, na_value=np.nan)
    sidecar = sidecar_path(path)
    if sidecar.exists():
        try:
            meta = metadata_from_text(sidecar.read_text(encoding="utf-8"))
        except (DataError, UnicodeDecodeError) as exc:
            message = exc.message if isinstance(exc, DataError) else "not UTF-8 text"
            raise DataError(f"{message} (the sidecar of {path.name})", str(sidecar)) from None
        return Recording.from_metadata_json(columns, meta)
    provisional = Recording(columns, 1.0)
    rate, note = infer_sample_rate(provisional.time, f"no sidecar {sidecar.name}")
    return Recording(provisional.channels, rate, history=[note])
