"""Reading and writing recordings; the format is chosen by the file's extension.

Each format lives in its own module with ``read(path) -> Recording``,
``write(recording, path) -> None`` and, if it reads long files in blocks,
``open_source(path)``; the registry :mod:`smarttire.io.formats` holds one
:class:`~smarttire.io.formats.Format` record per format (its extensions, its
module, where it keeps the metadata), and every dispatch reads it. The
modules (and their optional dependencies) are only imported when a file of
that kind is used. A new format is one module and one call of
:func:`register_format`::

    register_format(Format("mdf", (".mf4", ".mdf"), "smarttire.io.mdf"))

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
import os
from collections.abc import Iterable
from pathlib import Path

from smarttire.errors import DataError
from smarttire.io._files import replacing_foreign_files
from smarttire.io.channel_map import ChannelMap, as_channel_map
from smarttire.io.formats import (
    FORMATS,
    Format,
    FormatModule,
    format_for,
    readable_format,
    register,
)
from smarttire.io.sources import open_source, read_source
from smarttire.recording import Recording
from smarttire.timebase import checked

__all__ = ["FORMATS", "read", "register_format", "write"]


def register_format(fmt: Format | str, module: str | None = None) -> None:
    """Make ``read``, ``write`` and block reading handle a format.

    Parameters
    ----------
    fmt : Format or str
        The format's record (:class:`~smarttire.io.formats.Format`); or,
        with ``module``, a file extension with its dot, e.g. ``".mf4"``,
        matched case-insensitively.
    module : str, optional
        With an extension: the import name of a module with ``read(path)``
        and ``write(recording, path)``.
    """
    if isinstance(fmt, Format):
        register(fmt)
        return
    if module is None:
        raise TypeError("register_format(extension, module) needs the module's name")
    if not fmt.startswith("."):
        raise ValueError(f"extension must start with a dot, not {fmt!r}")
    FORMATS[fmt.lower()] = module


def format_module(path: str | os.PathLike[str]) -> FormatModule:
    """The format module for ``path``, chosen by its extension (see
    :func:`smarttire.io.formats.format_for`, which raises the DataError)."""
    return format_for(path).load()


def read(
    path: str | os.PathLike[str],
    channels: ChannelMap | str | os.PathLike[str] | None = None,
    *,
    columns: Iterable[str] | None = None,
) -> Recording:
    """Read a recording file (format by extension, one of
    :func:`smarttire.io.formats.extensions`).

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

    Examples
    --------
    >>> import tempfile
    >>> from smarttire.simulate import simulate_condition
    >>> folder = tempfile.TemporaryDirectory()
    >>> path = write(simulate_condition(5000.0, 220.0, n_revolutions=2, sample_rate=2000.0),
    ...              Path(folder.name) / "run.parquet")
    >>> rec = read(path, columns=["acc_lateral"])
    >>> rec.channel_names, rec.sample_rate
    (['time', 'acc_radial', 'acc_tangential', 'acc_lateral'], 2000.0)
    >>> folder.cleanup()
    """
    path = Path(path)
    fmt = readable_format(path)
    try:
        if channels is None:
            return checked(fmt.read(path, columns))
        channel_map = as_channel_map(channels)
        with open_source(path) as source:
            return checked(read_source(source, channel_map))
    except DataError as exc:
        named = exc.with_source(str(path))
        if named is exc:
            raise
        raise named from exc


def write(recording: Recording, path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Write a recording (format by extension) and return the path written.

    The file is written under a temporary name in the same folder and renamed
    when complete, so a failure never leaves half a file; a replaced file keeps
    its permissions. Missing parent folders are created.

    Parameters
    ----------
    recording : Recording
    path : str or path-like
        Where to write, in any format of :mod:`smarttire.io.formats` (CSV also
        writes the sidecar ``NAME.json``, and both are replaced together or
        not at all).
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

    Examples
    --------
    >>> import tempfile
    >>> from smarttire.simulate import simulate_condition
    >>> rec = simulate_condition(5000.0, 220.0, n_revolutions=2, sample_rate=2000.0)
    >>> folder = tempfile.TemporaryDirectory()
    >>> path = write(rec, Path(folder.name) / "run.csv")
    >>> sorted(p.name for p in Path(folder.name).iterdir())   # the CSV and its sidecar
    ['run.csv', 'run.json']
    >>> read(path).equals(rec)
    True
    >>> folder.cleanup()
    """
    path = Path(path)
    fmt = format_for(path)
    try:
        with replacing_foreign_files() if force else contextlib.nullcontext():
            fmt.write(recording, path)
    except DataError as exc:
        named = exc.with_source(str(path))
        if named is exc:
            raise
        raise named from exc
    return path
