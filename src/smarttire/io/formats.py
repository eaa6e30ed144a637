"""The recording formats: one registry that every dispatch reads.

Each format is a :class:`Format` record: its extensions, the module that
reads and writes it, and what the documentation says of it (where it keeps
the metadata, which extra it needs). :func:`smarttire.read`,
:func:`smarttire.write`, block reading (:func:`smarttire.io.sources.open_source`,
:mod:`smarttire.io.chunked`), the campaign folders' globbing, the sidecar
checks and the documentation's format table all look formats up here, so a
new format is one module (``read``, ``write`` and, for block reading,
``open_source``) and one :func:`register` call below; the test suite then
writes, reads back and block-reads it with every other
(``tests/io/test_formats.py``, ``tests/io/test_convert.py``).

A format module is imported only when a file of its kind is used, so its
optional dependencies (asammdf, npTDMS, h5py) cost nothing otherwise. A
module without ``open_source`` is read in blocks by reading it whole and
cutting the recording (:class:`smarttire.io.sources.RecordingSource`).

>>> [fmt.name for fmt in formats()]
['parquet', 'csv', 'mdf', 'tdms', 'mat']
>>> format_for("drive.MF4").name
'mdf'
"""

from __future__ import annotations

import errno
import importlib
import inspect
import os
from collections.abc import Callable, Iterable, Iterator, MutableMapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol, cast

from smarttire.errors import DataError
from smarttire.recording import REQUIRED_CHANNELS, Recording

__all__ = [
    "FORMATS",
    "Format",
    "FormatModule",
    "extensions",
    "format_for",
    "formats",
    "named",
    "readable_format",
    "register",
    "sidecars",
]


class FormatModule(Protocol):
    """What a format module provides (``open_source(path)`` too, if it reads in blocks)."""

    def read(self, path: Path) -> Recording:  # pragma: no cover - protocol
        """Read the recording at ``path`` (which exists)."""
        ...

    def write(self, recording: Recording, path: Path) -> None:  # pragma: no cover
        """Write ``recording`` to ``path``, atomically."""
        ...


@dataclass(frozen=True)
class Format:
    """One recording format.

    Attributes
    ----------
    name : str
        Short name (``"mdf"``).
    extensions : tuple of str
        File extensions, lower case with the dot; the first is the one written
        by default.
    module : str
        Import name of the module with ``read(path[, columns])``,
        ``write(recording, path)`` and, if it reads in blocks,
        ``open_source(path)``.
    label : str
        The format's name for people (``"ASAM MDF4"``).
    metadata : str
        Where a file keeps the recording's metadata (reStructuredText, for
        the documentation's table).
    extra : str or None
        The ``pip install smarttire[EXTRA]`` its module needs, if any.
    sidecars : tuple of str
        Extensions of files that belong to ``NAME.ext`` (CSV: ``NAME.json``,
        its metadata): an input's sidecar is an input too.
    rtol : float
        Relative precision of a write and read back (0: bit for bit).
    """

    name: str
    extensions: tuple[str, ...]
    module: str
    label: str = ""
    metadata: str = ""
    extra: str | None = None
    sidecars: tuple[str, ...] = ()
    rtol: float = 0.0

    def load(self) -> FormatModule:
        """The format's module (imported on first use)."""
        return cast(FormatModule, importlib.import_module(self.module))

    def read(self, path: Path, columns: Iterable[str] | None = None) -> Recording:
        """Read the recording file ``path`` (which exists).

        ``columns``: only these channels (the required ones always); a module
        whose ``read`` takes ``columns`` decodes only those, another reads
        all and keeps these.
        """
        module = self.load()
        if columns is None:
            return module.read(path)
        wanted = [*REQUIRED_CHANNELS, *columns]
        if "columns" in inspect.signature(module.read).parameters:
            return module.read(path, columns=wanted)  # type: ignore[call-arg]
        whole = module.read(path)
        if set(whole) <= set(wanted):
            return whole
        return Recording({n: whole[n] for n in whole if n in wanted}, whole.sample_rate,
                         whole.metadata, history=whole.history)

    def write(self, recording: Recording, path: Path) -> None:
        """Write ``recording`` to ``path`` (atomically)."""
        self.load().write(recording, path)

    def block_reader(self) -> Callable[[Path], Any] | None:
        """The module's ``open_source(path)``, which reads the file in blocks; None
        if it has none (then :func:`smarttire.io.sources.open_source` reads the
        file whole and cuts it)."""
        opener = getattr(self.load(), "open_source", None)
        return cast(Callable[[Path], Any], opener) if callable(opener) else None


#: Extension (lower case, with the dot) -> its format, in the order registered.
_REGISTRY: dict[str, Format] = {}


def register(fmt: Format) -> Format:
    """Make every dispatch handle ``fmt``'s extensions (case-insensitively); returns it.

    Raises
    ------
    ValueError
        If an extension does not start with a dot.
    """
    for extension in fmt.extensions:
        if not extension.startswith("."):
            raise ValueError(f"extension must start with a dot, not {extension!r}")
    fmt = replace(fmt, extensions=tuple(dict.fromkeys(e.lower() for e in fmt.extensions)))
    for extension in fmt.extensions:
        old = _REGISTRY.get(extension)
        if old is not None and old is not fmt:  # the old format keeps its other extensions
            shrunk = replace(old, extensions=tuple(
                e for e in old.extensions if e not in fmt.extensions))
            for other in shrunk.extensions:
                _REGISTRY[other] = shrunk
        _REGISTRY[extension] = fmt
    return fmt


def formats() -> list[Format]:
    """Every registered format, once each, in the order registered."""
    return list({id(fmt): fmt for fmt in _REGISTRY.values()}.values())


def named(name: str) -> Format:
    """The registered format called ``name`` (``"mdf"``); ``KeyError`` if none is."""
    for fmt in formats():
        if fmt.name == name:
            return fmt
    raise KeyError(name)


def extensions() -> tuple[str, ...]:
    """Every registered extension (lower case, with the dot)."""
    return tuple(_REGISTRY)


def format_for(path: str | os.PathLike[str]) -> Format:
    """The format of ``path``, chosen by its extension.

    Raises
    ------
    DataError
        If no format is registered for the extension (a folder: saying so).
    """
    path = Path(path)
    extension = path.suffix.lower()
    fmt = _REGISTRY.get(extension)
    if fmt is None and path.is_dir():
        raise DataError("is a folder, not a recording file (give one of its files; a "
                        "campaign folder is for calibrate, report or batch)", str(path))
    if fmt is None:
        known = ", ".join(sorted(_REGISTRY))
        what = f"unknown file extension {extension!r}" if extension else "no file extension"
        raise DataError(f"{what}; smarttire reads and writes {known}", str(path))
    return fmt


def readable_format(path: Path) -> Format:
    """The format of ``path``, once it is known to be a file that exists.

    Raises
    ------
    DataError
        If no format is registered for the extension.
    FileNotFoundError, IsADirectoryError, PermissionError
        If there is no such file, it is a folder, or it cannot be read
        (each naming ``path``, whatever the format's reader would say).
    """
    fmt = format_for(path)
    if not path.exists():
        raise FileNotFoundError(errno.ENOENT, "no such file", str(path))
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a directory, not a recording file", str(path))
    with open(path, "rb"):  # permission denied: the system's error, naming the file
        pass
    return fmt


def sidecars(path: str | os.PathLike[str]) -> list[Path]:
    """The files that belong to ``path`` by its format (a CSV's ``NAME.json``)."""
    path = Path(path)
    fmt = _REGISTRY.get(path.suffix.lower())
    return [path.with_suffix(suffix) for suffix in fmt.sidecars] if fmt else []


class _ModuleNames(MutableMapping[str, str]):
    """The registry seen as extension -> module name (what ``FORMATS`` was):
    setting an item registers that module for the extension."""

    def __getitem__(self, extension: str) -> str:
        return _REGISTRY[extension].module

    def __setitem__(self, extension: str, module: str) -> None:
        known = next((f for f in formats() if f.module == module), None)
        if known is not None:
            register(replace(known, extensions=(*known.extensions, extension)))
        else:
            register(Format(module.rsplit(".", 1)[-1], (extension,), module))

    def __delitem__(self, extension: str) -> None:
        fmt = _REGISTRY.pop(extension)
        rest = tuple(e for e in fmt.extensions if e != extension)
        if rest:
            register(replace(fmt, extensions=rest))

    def __iter__(self) -> Iterator[str]:
        return iter(list(_REGISTRY))

    def __len__(self) -> int:
        return len(_REGISTRY)

    def __repr__(self) -> str:
        return repr(dict(self))


#: File extension (lower case, with the dot) -> import name of its format module:
#: the registry as a mapping (``FORMATS[".csv"] = "my.module"`` registers it).
FORMATS: MutableMapping[str, str] = _ModuleNames()

# -- the formats ------------------------------------------------------------------------

register(Format(
    "parquet", (".parquet",), "smarttire.io.parquet", label="Parquet",
    metadata="JSON in the Arrow schema metadata under the key ``smarttire``; each column "
             "also carries its unit in its field metadata (``unit``)"))
register(Format(
    "csv", (".csv",), "smarttire.io.csv", label="CSV",
    metadata="a sidecar ``NAME.json`` beside ``NAME.csv``", sidecars=(".json",)))
register(Format(
    "mdf", (".mf4", ".mdf"), "smarttire.io.mdf", label="ASAM MDF4",
    metadata="JSON in the header comment", extra="mdf"))
register(Format(
    "tdms", (".tdms",), "smarttire.io.tdms", label="NI TDMS",
    metadata="the ``smarttire`` file property, JSON", extra="tdms"))
register(Format(
    "mat", (".mat",), "smarttire.io.mat", label="MATLAB",
    metadata="a text variable ``smarttire`` holding the JSON; v5 through scipy, v7.3 "
             "through h5py", extra="mat"))
