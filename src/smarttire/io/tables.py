"""Per-revolution tables (the contract's per-revolution table): CSV or Parquet by extension."""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from smarttire.errors import DataError
from smarttire.io._files import atomic_paths

__all__ = ["TABLE_COLUMNS", "TABLE_EXTENSIONS", "check_table_path", "read_table",
           "write_table"]

TABLE_EXTENSIONS = (".csv", ".parquet", ".mf4")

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


def _mdf_with_units(table: pd.DataFrame, path: Path) -> None:
    """The table as MDF 4 channels on its ``time`` column (the patch centres [s]),
    each with its unit and its description as the comment; ``flags`` as text."""
    import numpy as np

    from smarttire.io.mdf import MDF_VERSION, _asammdf, _quiet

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
        signals.append(asammdf.Signal(values, time, name=str(name), unit=unit,
                                      comment=description, **extra))
    mdf = asammdf.MDF(version=MDF_VERSION)
    try:
        with _quiet():
            mdf.append(signals, acq_name="smarttire", comment="smarttire per-revolution table",
                       common_timebase=True)
        with open(path, "wb") as out, _quiet():
            mdf.save(out, overwrite=True)
    finally:
        mdf.close()


def _parquet_with_units(table: pd.DataFrame, path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrow = pa.Table.from_pandas(table, preserve_index=False)
    fields = []
    for field in arrow.schema:
        unit, description = _describe(field.name)
        meta = dict(field.metadata or {})
        if unit or description:
            meta.update({b"unit": unit.encode(), b"description": description.encode()})
        fields.append(field.with_metadata(meta))
    schema = pa.schema(fields, metadata=arrow.schema.metadata)
    pq.write_table(arrow.cast(schema), path)


def _check(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in TABLE_EXTENSIONS:
        raise DataError(
            f"a per-revolution table is written as {' or '.join(TABLE_EXTENSIONS)}, "
            f"not {suffix or 'a file without extension'!r}",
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
        from smarttire.io.csv import check_csv_recording

        check_csv_recording(path, force)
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
        renamed (a replaced file keeps its permissions). Parquet fields carry
        each column's ``unit`` and ``description`` (:data:`TABLE_COLUMNS`);
        MDF 4 (asammdf) writes each column as a channel with its unit and its
        description as the comment, on the revolutions' ``time`` [s], so an
        MDF viewer overlays the estimates on the raw signals of the same
        drive.
    force : bool, optional
        Replace a CSV recording at ``path`` (see :func:`check_table_path`).

    Returns
    -------
    pathlib.Path
    """
    path = check_table_path(path, force)
    with atomic_paths(path) as (tmp,):
        suffix = path.suffix.lower()
        if suffix == ".csv":
            table.to_csv(tmp, index=False, float_format="%.17g")
        elif suffix == ".mf4":
            _mdf_with_units(table, tmp)
        else:
            _parquet_with_units(table, tmp)
    return path


def read_table(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a per-revolution table written by :func:`write_table`.

    Raises
    ------
    DataError
        Naming ``path``: missing, a folder, empty, unreadable in its format,
        or without the ``revolution`` and ``time`` columns of a table.
    """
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
            table = pd.read_csv(path, converters={"flags": str})
        else:
            table = pd.read_parquet(path)
    except DataError:
        raise
    except Exception as exc:  # each reader's own error: the file is not a table
        detail = " ".join(str(exc).split())[:200]
        raise DataError(f"cannot be read as a {suffix[1:]} per-revolution table ({detail})",
                        str(path)) from None
    missing = [c for c in ("revolution", "time") if c not in table]
    if missing:
        raise DataError(
            f"has no {' or '.join(repr(c) for c in missing)} column: not a per-revolution "
            "table of `smarttire estimate` (a recording? run `smarttire estimate` on it "
            "first)", str(path))
    if "flags" in table:  # an empty field is no flag, not a missing value
        table["flags"] = table["flags"].fillna("").astype(str)
    return table


def _read_mdf_table(path: Path) -> pd.DataFrame:
    """A table written by :func:`write_table` as MDF 4."""
    from smarttire.io.mdf import _asammdf, _quiet

    asammdf = _asammdf()
    with _quiet():
        mdf = asammdf.MDF(str(path))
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
