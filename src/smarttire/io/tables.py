"""Per-revolution tables (DESIGN.md section 5): CSV or Parquet by extension."""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from smarttire.errors import DataError
from smarttire.io._files import atomic_paths

__all__ = ["TABLE_EXTENSIONS", "read_table", "write_table"]

TABLE_EXTENSIONS = (".csv", ".parquet")


def _check(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in TABLE_EXTENSIONS:
        raise DataError(
            f"a per-revolution table is written as {' or '.join(TABLE_EXTENSIONS)}, "
            f"not {suffix or 'a file without extension'!r}",
            str(path),
        )
    return suffix


def write_table(table: pd.DataFrame, path: str | os.PathLike[str]) -> Path:
    """Write a per-revolution table atomically (CSV keeps 17 significant digits)."""
    path = Path(path)
    suffix = _check(path)
    with atomic_paths(path) as (tmp,):
        if suffix == ".csv":
            table.to_csv(tmp, index=False, float_format="%.17g")
        else:
            table.to_parquet(tmp, index=False)
    return path


def read_table(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a per-revolution table written by :func:`write_table`."""
    path = Path(path)
    suffix = _check(path)
    if suffix == ".csv":
        table = pd.read_csv(path, converters={"flags": str})
        if "flags" in table:  # an empty field is no flag, not a missing value
            table["flags"] = table["flags"].astype(str)
        return table
    return pd.read_parquet(path)
