"""Reading and writing recordings; the format is chosen by the file's extension.

Each format lives in its own module with two functions, ``read(path) ->
Recording`` and ``write(recording, path) -> None``; :data:`FORMATS` maps a file
extension to that module's import name, so the modules (and their optional
dependencies) are only imported when a file of that kind is used. A new format
is one module and one call of :func:`register_format`::

    register_format(".mf4", "smarttire.io.mdf")

Examples
--------
>>> import numpy as np, smarttire
>>> t = np.arange(4) / 1000.0
>>> rec = smarttire.Recording({"time": t, "acc_radial": np.ones(4),
...                            "acc_tangential": np.zeros(4)}, 1000.0)
>>> import tempfile, pathlib
>>> with tempfile.TemporaryDirectory() as tmp:
...     path = smarttire.write(rec, pathlib.Path(tmp) / "run.parquet")
...     smarttire.read(path).equals(rec)
True
"""

from __future__ import annotations

import contextlib
import errno
import importlib
import inspect
import os
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, cast

from smarttire.errors import DataError
from smarttire.recording import REQUIRED_CHANNELS, Recording

if TYPE_CHECKING:
    from smarttire.io.channel_map import ChannelMap

__all__ = ["FORMATS", "read", "register_format", "write"]


class FormatModule(Protocol):
    """What a format module provides."""

    def read(self, path: Path) -> Recording:  # pragma: no cover - protocol
        """Read the recording at ``path`` (which exists)."""
        ...

    def write(self, recording: Recording, path: Path) -> None:  # pragma: no cover
        """Write ``recording`` to ``path``, atomically."""
        ...


#: File extension (lower case, with the dot) -> import name of its format module.
FORMATS: dict[str, str] = {
    ".parquet": "smarttire.io.parquet",
    ".csv": "smarttire.io.csv",
    ".mf4": "smarttire.io.mdf",
    ".mdf": "smarttire.io.mdf",
    ".tdms": "smarttire.io.tdms",
    ".mat": "smarttire.io.mat",
}


def register_format(extension: str, module: str) -> None:
    """Make ``read`` and ``write`` handle files ending in ``extension`` with ``module``.

    Parameters
    ----------
    extension : str
        File extension with its dot, e.g. ``".mf4"``; matched case-insensitively.
    module : str
        Import name of a module with ``read(path)`` and ``write(recording, path)``.
    """
    if not extension.startswith("."):
        raise ValueError(f"extension must start with a dot, not {extension!r}")
    FORMATS[extension.lower()] = module


def format_module(path: str | os.PathLike[str]) -> FormatModule:
    """The format module for ``path``, chosen by its extension.

    Raises
    ------
    DataError
        If no format is registered for the extension (a folder: saying so).
    """
    path = Path(path)
    extension = path.suffix.lower()
    name = FORMATS.get(extension)
    if name is None and path.is_dir():
        raise DataError("is a folder, not a recording file (give one of its files; a "
                        "campaign folder is for calibrate, report or batch)", str(path))
    if name is None:
        known = ", ".join(sorted(FORMATS))
        what = f"unknown file extension {extension!r}" if extension else "no file extension"
        raise DataError(f"{what}; smarttire reads and writes {known}", str(path))
    return cast(FormatModule, importlib.import_module(name))


def readable_format(path: Path) -> FormatModule:
    """The format module for ``path``, once it is known to be a file that exists.

    Raises
    ------
    DataError
        If no format is registered for the extension.
    FileNotFoundError, IsADirectoryError
        If there is no such file, or it is a folder.
    """
    module = format_module(path)
    if not path.exists():
        raise FileNotFoundError(errno.ENOENT, "no such file", str(path))
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a directory, not a recording file", str(path))
    return module


def read(
    path: str | os.PathLike[str],
    channels: ChannelMap | str | os.PathLike[str] | None = None,
    *,
    columns: Iterable[str] | None = None,
) -> Recording:
    """Read a recording file (format by extension: ``.parquet``, ``.csv``, ``.mf4``,
    ``.mdf``, ``.tdms``, ``.mat``).

    Parameters
    ----------
    path : str or path-like
        The file.
    channels : ChannelMap or str or path-like, optional
        A channel map (:mod:`smarttire.io.channel_map`), or the path of its
        TOML file, for a file whose channel names or units are not the
        contract's.
    columns : iterable of str, optional
        Only these channels (the required ones are always read; a name the
        file lacks is skipped). Parquet and MDF4 then decode only those
        columns from the file; other formats read all and keep these.

    Returns
    -------
    Recording

    Raises
    ------
    DataError
        If the extension is unknown or the file is not a valid recording; the
        error names the file.
    FileNotFoundError
        If the file does not exist (other ``OSError`` if it cannot be read).
    """
    path = Path(path)
    module = readable_format(path)
    try:
        if channels is None:
            if columns is None:
                return _checked_time(module.read(path))
            wanted = [*REQUIRED_CHANNELS, *columns]
            if "columns" in inspect.signature(module.read).parameters:
                return _checked_time(module.read(path, columns=wanted))  # type: ignore[call-arg]
            whole = _checked_time(module.read(path))
            if set(whole) <= set(wanted):
                return whole
            return Recording({n: whole[n] for n in whole if n in wanted}, whole.sample_rate,
                             whole.metadata, history=whole.history)
        from smarttire.io.channel_map import as_channel_map
        from smarttire.io.sources import open_source, read_source

        channel_map = as_channel_map(channels)
        with open_source(path) as source:
            return _checked_time(read_source(source, channel_map))
    except DataError as exc:
        named = exc.with_source(str(path))
        if named is exc:
            raise
        raise named from exc


def _checked_time(recording: Recording) -> Recording:
    """The recording with its time column decided by :func:`smarttire.timebase.checked`."""
    from smarttire.timebase import checked

    result: Recording = checked(recording)
    return result


def write(recording: Recording, path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Write a recording (format by extension) and return the path written.

    The file is written under a temporary name in the same folder and renamed
    when complete, so a failure never leaves half a file; a replaced file keeps
    its permissions. Missing parent folders are created.

    Parameters
    ----------
    recording : Recording
    path : str or path-like
        Where to write; ``.parquet`` or ``.csv`` (CSV also writes the sidecar
        ``NAME.json``, and both are replaced together or not at all).
    force : bool
        Replace a ``NAME.json`` beside a CSV that is not a recording's sidecar
        (a model file, say); without it, that is refused.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    DataError
        If the extension is unknown, the recording cannot be written in that
        format, or a CSV's ``NAME.json`` is not a recording's sidecar; the
        error names the file.
    """
    from smarttire.io._files import replacing_foreign_files

    path = Path(path)
    module = format_module(path)
    try:
        with replacing_foreign_files() if force else contextlib.nullcontext():
            module.write(recording, path)
    except DataError as exc:
        named = exc.with_source(str(path))
        if named is exc:
            raise
        raise named from exc
    return path
