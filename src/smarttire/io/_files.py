"""Helpers shared by the format modules: atomic writes, sample-rate inference,
and the checks that an output never replaces what the user has.

A write (:func:`atomic_paths`) goes to temporary files beside its targets,
which are flushed to the disk (``fsync``) and then renamed onto the targets
in order, the folder flushed last: after a crash or a power cut each target
is the old file or the new one, whole. A CSV and its sidecar are two renames;
the sidecar, renamed last, holds the CSV's hash (``csv_sha256``), so that a
crash between the two leaves a pair the reader refuses instead of a new CSV
read with the old sidecar's sample rate (:func:`smarttire.io.csv.read`).
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import hashlib
import json
import os
import re
import secrets
import signal
import stat
import threading
import time
import warnings
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from smarttire.errors import DataError, ModelFileError
from smarttire.io.formats import sidecars
from smarttire.io.outputs import LeftoverFileWarning

# The sample rate inferred from the time column is decided in one place (smarttire.timebase).
from smarttire.timebase import INFERRED_RATE_DIGITS as INFERRED_RATE_DIGITS
from smarttire.timebase import infer_sample_rate as infer_sample_rate

#: Every temporary file smarttire writes is named ``.smarttire-tmp-PID-TOKEN-NAME.tmp``
#: beside its target. One that is older than the start of the running process
#: and whose process is gone (a crash, a power cut, ``kill -9``) is a leftover:
#: the next write into its folder names it in a warning
#: (:class:`LeftoverFileWarning`) and keeps it, since it may be the only copy
#: of a file that was being replaced. A write that fails, or is interrupted
#: (SIGINT, SIGTERM), removes its own.
TEMP_PREFIX = ".smarttire-tmp-"
#: Name of a file moved aside while it is replaced, where hard links are not supported.
BACKUP_PREFIX = ".smarttire-backup-"
_TEMP_NAME = re.compile(re.escape(TEMP_PREFIX) + r"(\d+)-[0-9a-f]+-")
_BACKUP_NAME = re.compile(re.escape(BACKUP_PREFIX) + r"(\d+)-[0-9a-f]+-")
#: Longest part of the target's name kept in a temporary name (a file name has 255 bytes).
_TEMP_NAME_KEEP = 120
#: Folders already looked at for leftover temporary files by this process.
_CLEANED: set[str] = set()



_replace_foreign = contextvars.ContextVar("smarttire_replace_foreign", default=False)


def _process_start() -> float:
    """Start of this process [s since the epoch]; the import of this module if unknown.

    The start in clock ticks since boot (``/proc/self/stat``) is counted back
    from the boot-time clock read now, rounded up to the next tick: never
    before the true start. (The boot time of ``/proc/stat`` is in whole
    seconds and would put the start up to 1 s early, so that a temporary file
    of a process killed just before this one started would not be a leftover.)
    """
    try:
        with open("/proc/self/stat", encoding="ascii") as f:
            ticks = int(f.read().rpartition(")")[2].split()[19])
        since = time.clock_gettime(time.CLOCK_BOOTTIME) - (ticks + 1) / os.sysconf("SC_CLK_TCK")
        return time.time() - max(since, 0.0)
    except (OSError, ValueError, IndexError, AttributeError):
        return time.time()


PROCESS_START = _process_start()


def temp_path(path: Path) -> Path:
    """A fresh temporary name beside ``path`` (``TEMP_PREFIX``, this process's id)."""
    name = path.name[:_TEMP_NAME_KEEP]
    return path.with_name(f"{TEMP_PREFIX}{os.getpid()}-{secrets.token_hex(4)}-{name}.tmp")


def _process_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    if os.name == "nt":  # os.kill(pid, 0) would end it there: trust the age alone
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process, say
        return True
    return True


def leftover_temps(folder: Path) -> list[Path]:
    """smarttire's leftover temporary files in ``folder``, which are kept.

    A temporary file (see :data:`TEMP_PREFIX`), or a file moved aside while
    it was replaced (:data:`BACKUP_PREFIX`), is a leftover when it was last
    written before this process started and the process that made it no
    longer runs. Nothing is removed: the file may be the only copy of what
    an interrupted write was replacing. Each folder is looked at once per
    process (later calls return an empty list).
    """
    key = os.path.realpath(folder)
    if key in _CLEANED:
        return []
    _CLEANED.add(key)
    found: list[Path] = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return found
    for entry in entries:
        match = _TEMP_NAME.match(entry.name) or _BACKUP_NAME.match(entry.name)
        if match is None:
            continue
        try:
            if not entry.is_file(follow_symlinks=False):
                continue
            if entry.stat(follow_symlinks=False).st_mtime >= PROCESS_START:
                continue
            if _process_alive(int(match.group(1))):
                continue
        except OSError:
            continue
        found.append(Path(entry.path))
    return sorted(found)


def warn_leftovers(folder: Path) -> list[Path]:
    """Warn (:class:`LeftoverFileWarning`) once for each leftover in ``folder``
    (:func:`leftover_temps`); return them."""
    found = leftover_temps(folder)
    for path in found:
        warnings.warn(LeftoverFileWarning(
            f"{path}: a temporary file left by an earlier write that was interrupted "
            "(kept: it may hold the only copy of a file being replaced; delete it once "
            "you no longer need it)"), stacklevel=3)
    return found


def _keep_mode(tmp: Path, path: Path) -> None:
    """Give ``tmp`` the permission bits of the file it replaces."""
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        return
    with contextlib.suppress(OSError):
        os.chmod(tmp, mode)


def _backup(path: Path) -> Path | None:
    """Keep the file at ``path`` under another name while it is replaced.

    A hard link (``TEMP_PREFIX``: the file stays at ``path`` meanwhile, so a
    leftover is only a second name). Where there are no hard links the file
    is moved aside under :data:`BACKUP_PREFIX`, which is never removed
    automatically: after a crash at that moment it is the only copy.
    """
    if not os.path.lexists(path) or os.path.isdir(path):
        return None
    backup = temp_path(path)
    try:
        os.link(path, backup, follow_symlinks=False)
    except (OSError, NotImplementedError):
        backup = path.with_name(
            f"{BACKUP_PREFIX}{os.getpid()}-{secrets.token_hex(4)}-{path.name[:_TEMP_NAME_KEEP]}"
        )
        os.replace(path, backup)
    return backup


def _fsync_file(path: Path) -> None:
    """Flush the file ``path`` (written and closed by whatever wrote it) to the disk."""
    # Windows flushes only a handle open for writing; POSIX any descriptor of the file.
    fd = os.open(path, os.O_RDWR if os.name == "nt" else os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_folder(folder: Path) -> None:
    """Flush the folder's entries (a rename) to the disk, where the system allows it."""
    if os.name == "nt":  # no fsync of a folder there; NTFS journals the rename itself
        return
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # a file system that does not sync folders (some network mounts)
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def _interrupts_held() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM wait; each arrives, to the handler
    it had, when the block ends.

    Python runs signal handlers in the main thread only: in another thread
    the block holds nothing (an interrupt goes to the main thread anyway).
    An ignored signal stays ignored.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []

    def hold(signum: int, frame: object) -> None:
        caught.append(signum)

    saved: dict[int, Any] = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(sig) not in (signal.SIG_IGN, None):
            saved[sig] = signal.signal(sig, hold)
    try:
        yield
    finally:
        for number, handler in saved.items():
            signal.signal(number, handler)
        for number in dict.fromkeys(caught):
            signal.raise_signal(number)


def _commit(tmps: list[Path], paths: list[Path]) -> None:
    """Rename each temporary file onto its path, in order; all or none.

    Each temporary file is flushed to the disk first, and the folders after
    the renames. Every file but the last is kept under a temporary name
    before it is replaced, so that a failed rename puts back the files
    already replaced. From the first rename to the removal of those names,
    an interrupt (SIGINT, SIGTERM) waits: it arrives once every path is new
    and nothing temporary is left, never between two renames.
    """
    for tmp in tmps:
        _fsync_file(tmp)
    with _interrupts_held():
        done: list[tuple[Path, Path | None]] = []
        try:
            for i, (tmp, path) in enumerate(zip(tmps, paths, strict=True)):
                _keep_mode(tmp, path)
                backup = _backup(path) if i < len(paths) - 1 else None
                try:
                    os.replace(tmp, path)
                except BaseException:
                    if backup is not None:
                        with contextlib.suppress(OSError):
                            if os.path.lexists(path):
                                backup.unlink()  # a hard link: the file is still there
                            else:
                                os.replace(backup, path)
                    raise
                done.append((path, backup))
        except BaseException:
            for path, backup in reversed(done):
                with contextlib.suppress(OSError):  # a backup not put back is left for the user
                    if backup is None:
                        path.unlink()
                    else:
                        os.replace(backup, path)
            raise
        for folder in dict.fromkeys(path.parent for path in paths):
            _fsync_folder(folder)
        for _, backup in done:
            if backup is not None:
                with contextlib.suppress(OSError):
                    backup.unlink(missing_ok=True)


#: Errors of a write that say nothing of a file (the disk is full): they are of the
#: file being written. Any other error without a file may be of an input read meanwhile.
_WRITE_ERRORS = tuple(code for code in (getattr(errno, name, None) for name in (
    "ENOSPC", "EDQUOT", "EFBIG", "EROFS")) if code is not None)


def _is_write_error(exc: OSError) -> bool:
    if exc.errno is not None:
        return exc.errno in _WRITE_ERRORS
    text = str(exc)
    return any(os.strerror(code) in text for code in _WRITE_ERRORS)


def _name_requested(exc: BaseException, tmps: list[Path], paths: list[Path]) -> None:
    """Make ``exc`` name the requested paths wherever it names a temporary file."""

    def fix(value: object) -> object:
        if not isinstance(value, str | os.PathLike):
            return value
        text = os.fspath(value)
        if not isinstance(text, str):
            return value
        for tmp, path in zip(tmps, paths, strict=True):
            text = text.replace(str(tmp), str(path)).replace(tmp.name, path.name)
        return text

    if isinstance(exc, OSError):
        if getattr(exc, "filename", None) is None and _is_write_error(exc):
            with contextlib.suppress(AttributeError, TypeError):
                exc.filename = str(paths[0]) if len(paths) == 1 else ", ".join(
                    map(str, paths))
            if exc.strerror is None:  # OSError("text") (pyarrow): the text is what happened
                exc.strerror = " ".join(str(exc.args[0] if exc.args else exc).split())
        for attr in ("filename", "filename2"):
            value = getattr(exc, attr, None)
            if value is not None:
                with contextlib.suppress(AttributeError, TypeError):
                    setattr(exc, attr, fix(value))
        if exc.strerror is not None:
            exc.strerror = str(fix(exc.strerror))
    if isinstance(exc, DataError):
        exc.message = str(fix(exc.message))
        if exc.source is not None:
            exc.source = str(fix(exc.source))
    with contextlib.suppress(AttributeError, TypeError):
        exc.args = tuple(fix(a) for a in exc.args)


@contextlib.contextmanager
def atomic_paths(*paths: Path) -> Iterator[list[Path]]:
    """Temporary names beside ``paths``, renamed onto them when the block succeeds.

    The renames happen in the order given, after the block has written every
    file and each is flushed to the disk: put the file that tells the others
    apart (a sidecar) last. If a rename fails, the files already renamed are
    put back, so ``paths`` are either all new or all as they were; the
    temporary files are removed on any error and on an interrupt (SIGINT,
    SIGTERM while a command runs: :mod:`smarttire.interrupt`). A replaced
    file's permission bits are kept. Errors name the requested paths, never a
    temporary name. Leftover temporary files of an earlier process in the
    folders written to are named in a :class:`LeftoverFileWarning` and kept.
    Inside :func:`smarttire.io.outputs.guarding` (a command), a path that
    smarttire did not write is refused before anything is written.
    """
    from smarttire.io.outputs import check_replace

    for path in paths:
        check_replace(path)
    for path in paths:
        path.parent.mkdir(parents=True, exist_ok=True)
    for folder in dict.fromkeys(path.parent for path in paths):
        warn_leftovers(folder)
    tmps = [temp_path(p) for p in paths]
    try:
        yield tmps
        _commit(tmps, list(paths))
    except BaseException as exc:
        _name_requested(exc, tmps, list(paths))
        raise
    finally:
        for tmp in tmps:
            with contextlib.suppress(OSError):
                tmp.unlink(missing_ok=True)


class HashingFile:
    """A binary file written through, and the SHA-256 of what was written.

    Text written (:meth:`write` of ``str``) is encoded as UTF-8, so that
    ``pandas.DataFrame.to_csv`` and :mod:`csv` can write into it.

    Examples
    --------
    >>> import io
    >>> out = HashingFile(io.BytesIO())
    >>> out.write("a,b\\n")
    4
    >>> out.hexdigest() == hashlib.sha256(b"a,b\\n").hexdigest()
    True
    """

    def __init__(self, raw: IO[bytes]) -> None:
        self.raw = raw
        self._hash = hashlib.sha256()

    def write(self, data: str | bytes) -> int:
        """Write ``data`` (text as UTF-8) and add it to the hash."""
        chunk = data.encode("utf-8") if isinstance(data, str) else bytes(data)
        self._hash.update(chunk)
        self.raw.write(chunk)
        return len(data)

    def flush(self) -> None:
        """Flush the file."""
        self.raw.flush()

    def close(self) -> None:
        """Close the file."""
        self.raw.close()

    def hexdigest(self) -> str:
        """The SHA-256 of everything written, as 64 hexadecimal digits."""
        return self._hash.hexdigest()


#: Bytes read at a time to hash a file.
_HASH_BLOCK = 1 << 20


def sha256_file(path: Path) -> str:
    """The SHA-256 of the file ``path``, as 64 hexadecimal digits."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(_HASH_BLOCK), b""):
            digest.update(block)
    return digest.hexdigest()


@contextlib.contextmanager
def replacing_foreign_files(allowed: bool = True) -> Iterator[None]:
    """Within the block, writers may replace files they would refuse (``--force``).

    For instance a ``NAME.json`` beside a CSV recording ``NAME.csv`` that is
    not a recording's sidecar (:func:`smarttire.io.csv.check_sidecar`).
    """
    token = _replace_foreign.set(allowed)
    try:
        yield
    finally:
        _replace_foreign.reset(token)


def foreign_files_allowed() -> bool:
    """Whether :func:`replacing_foreign_files` is in force."""
    return _replace_foreign.get()


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Whether ``a`` and ``b`` are one file: the same real path, or (both existing)
    the same file by :func:`os.path.samefile` (hard links, case-insensitive names)."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def check_not_an_input(
    outputs: Iterable[str | os.PathLike[str]],
    inputs: Iterable[tuple[str, str | os.PathLike[str] | None]],
) -> None:
    """Refuse an output that is one of the inputs, before any work is done.

    Parameters
    ----------
    outputs : iterable of path
        Files the command will write.
    inputs : iterable of (str, path or None)
        What each input is (``"the recording"``, ``"the model file"``) and
        its path; ``None`` is skipped. An input's sidecar (a CSV's
        ``NAME.json``, :func:`smarttire.io.formats.sidecars`) counts as an
        input too.

    Raises
    ------
    DataError
        Naming the output path and the input it would replace.
    """
    named: list[tuple[str, Path]] = []
    for what, path in inputs:
        if path is None:
            continue
        path = Path(path)
        named.append((what, path))
        for sidecar in sidecars(path):
            named.append((f"the sidecar of {what.removeprefix('the ')} {path.name}", sidecar))
    for output in outputs:
        for what, path in named:
            if same_file(output, path):
                raise DataError(
                    f"is {what} ({path}), an input of this command; writing there would "
                    "replace it: choose another output file",
                    str(output),
                )


_NUMPY_SCALAR = re.compile(
    r"\bnp\.(?:float|int|uint|complex|str|bytes|longdouble)_?\d*\(([^()]*)\)"
)
_NUMPY_BOOL = re.compile(r"\bnp\.(True|False)_")


def plain_message(text: str) -> str:
    """``text`` with numpy's scalar reprs written as plain values, for a message.

    Examples
    --------
    >>> plain_message("goes back (np.float64(1000000001.5) -> np.float64(1.5)), np.True_")
    'goes back (1000000001.5 -> 1.5), True'
    """
    return _NUMPY_BOOL.sub(r"\1", _NUMPY_SCALAR.sub(r"\1", text))


def check_not_empty(path: Path) -> None:
    """Raise a DataError if ``path`` is an empty file."""
    if path.stat().st_size == 0:
        raise DataError("the file is empty")


def write_json(path: Path, data: object, indent: int = 2) -> Path:
    """Write ``data`` as JSON (NaN refused) under a temporary name, then rename."""
    text = json.dumps(data, indent=indent, allow_nan=False)
    with atomic_paths(path) as (tmp,):
        tmp.write_text(text + "\n")
    return path


#: Largest JSON or TOML file of settings read (a model file, a channel map) [bytes].
MAX_SETTINGS_BYTES = 10 * 1024 * 1024
#: Deepest nesting of objects and arrays (tables) such a file may have.
MAX_SETTINGS_DEPTH = 32
#: Most digits of an integer in such a file (more are read as a float: out of any range).
_MAX_INT_DIGITS = 40

_STRING = re.compile(r'"(?:[^"\\]|\\.)*"' + r"|'[^'\n]*'")


def nesting_depth(text: str, opening: str = "[{", closing: str = "]}") -> int:
    """Deepest nesting of brackets in JSON or TOML ``text``, strings aside.

    Linear in the text and without recursion, so it can run before a parser
    that would recurse (``json.loads`` on 100,000 nested arrays raises
    ``RecursionError``).

    >>> nesting_depth('{"a": [1, {"b": "[[["}]}')
    3
    """
    bare = _STRING.sub('""', text).encode("utf-8", "replace")
    codes = np.frombuffer(bare, dtype=np.uint8)
    step = np.zeros(codes.size, dtype=np.int64)
    for ch in opening:
        step[codes == ord(ch)] = 1
    for ch in closing:
        step[codes == ord(ch)] = -1
    return int(np.cumsum(step).max(initial=0))


def check_settings_text(path: Path, what: str, *, max_bytes: int = MAX_SETTINGS_BYTES,
                        max_depth: int = MAX_SETTINGS_DEPTH,
                        error: type[DataError] | None = None) -> str:
    """The text of a settings file (model file, channel map): untrusted input.

    Refused with ``error`` (default :class:`ModelFileError`) naming ``path``:
    a missing file, one over ``max_bytes``, one that is not UTF-8 text, and
    one nested deeper than ``max_depth``, before any parser sees it.
    """
    if error is None:
        error = ModelFileError
    try:
        size = path.stat().st_size
        if size > max_bytes:
            raise error(f"the {what} is {size / 2**20:.1f} MB; at most "
                        f"{max_bytes / 2**20:g} MB is read", str(path))
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"no such {what}", str(path)) from None
    except IsADirectoryError:
        raise error(f"is a folder, not a {what}", str(path)) from None
    except UnicodeDecodeError:
        raise error(f"the {what} is not UTF-8 text", str(path)) from None
    except OSError as exc:
        raise error(f"cannot read the {what} ({exc.strerror or exc})", str(path)) from None
    depth = nesting_depth(text)
    if depth > max_depth:
        raise error(f"the {what} is nested {depth} deep; at most {max_depth} "
                    "levels are read", str(path))
    return text


def _parse_int(digits: str) -> int | float:
    # Python refuses to convert integers of more than 4300 digits (ValueError);
    # a number that long is out of every range anyway, and the schema says so.
    return int(digits) if len(digits) <= _MAX_INT_DIGITS else float(digits)


def read_json(path: Path, what: str, *, max_bytes: int = MAX_SETTINGS_BYTES,
              max_depth: int = MAX_SETTINGS_DEPTH) -> object:
    """Parse the JSON file ``path``; a :class:`ModelFileError` naming it otherwise.

    ``what`` names the kind of file in the messages ("model file"). Size and
    nesting are checked first (:func:`check_settings_text`); ``NaN`` and
    ``Infinity`` are read as floats, for the schema to refuse by key.
    """
    text = check_settings_text(path, what, max_bytes=max_bytes, max_depth=max_depth)
    try:
        return json.loads(text, parse_int=_parse_int)
    except json.JSONDecodeError as exc:
        raise ModelFileError(
            f"not a JSON {what} ({exc.msg} at line {exc.lineno})", str(path)
        ) from None
    except (RecursionError, ValueError) as exc:
        raise ModelFileError(f"not a JSON {what} ({type(exc).__name__})", str(path)) from None
