"""MATLAB ``.mat`` recording files: v5 (and v4) through scipy.io, v7.3 through h5py.

A recording is either plain variables (``time``, ``acc_radial``, ...) or the
fields of one struct variable (``rec.time``, ``rec.acc_radial``, ...). Of the
variables (or fields):

- numeric vectors (1×N or N×1) are channels; those of another length than the
  time base (``time``, else ``acc_radial``, else the commonest length) are
  left out, and the processing history names them;
- a numeric scalar ``sample_rate`` or ``fs`` is the sample rate [Hz]; other
  scalars named like a constant of the contract (``pressure`` [kPa],
  ``tread_depth`` [mm], ...) are constants; other scalars and texts are kept
  in ``metadata["mat"]``;
- a struct ``units`` gives a unit text per channel (converted as for MDF);
- a text ``smarttire`` holding the metadata JSON of the contract
  (the recording file contract) makes the file a smarttire recording.

v7.3 files (HDF5 inside) need h5py (extra ``mat``); there, long vectors are
read in slices (:mod:`smarttire.io.chunked`). In a v5 file, the plain
numeric vectors are read in slices too, straight from the file: as stored
(what :func:`write` and MATLAB's ``save -v6`` write), or inflated as they
are read (MATLAB's default ``save -v7`` compresses each variable). A struct
of channels is read whole by scipy, so its memory grows with its length.

Writing gives a v5 file of plain variables for colleagues who stay in
MATLAB: each channel as a column vector, ``units`` and ``smarttire`` as above.
Channel names must be MATLAB identifiers.
"""

from __future__ import annotations

import contextlib
import json
import re
import zlib
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from smarttire.errors import DataError
from smarttire.io._files import atomic_paths, check_not_empty
from smarttire.io.sources import Source, read_source
from smarttire.recording import CONSTANT_CHANNELS, FORMAT_NAME, Recording

__all__ = ["MatSource", "open_source", "read", "write"]

_IDENTIFIER = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,62}$")
#: Variables that name the sample rate [Hz].
_RATE_NAMES = ("sample_rate", "fs")
#: What a v7.3 file's 128-byte text header starts with.
_V73 = b"MATLAB 7.3 MAT-file"


def _h5py() -> Any:
    try:
        import h5py
    except ImportError:
        raise DataError(
            "reading MATLAB v7.3 files needs h5py; install it with: pip install smarttire[mat]"
        ) from None
    return h5py


class MatSource(Source):
    """A MATLAB file's variables as channels (v7.3 vectors read in slices)."""

    format = "mat"

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        check_not_empty(path)
        with open(path, "rb") as fh:
            head = fh.read(128)
        self._h5: Any = None
        if head.startswith(_V73):
            variables = self._open_v73(path)
        else:
            variables = self._open_v5(path)
        self._vectors: dict[str, Any] = {}
        scalars: dict[str, Any] = {}
        units: dict[str, str] = {}
        for name, value in variables.items():
            if name == "units" and isinstance(value, dict):
                units = {str(k): t for k, v in value.items() if (t := _text(v)) is not None}
                continue
            if isinstance(value, bool | int | float | np.generic):
                value = np.asarray(value)
            text = _text(value)
            if text is not None:
                scalars[name] = text
                continue
            shape = getattr(value, "shape", None)
            kind = getattr(getattr(value, "dtype", None), "kind", "")
            if shape is None or kind not in "fiub":
                continue
            size = int(np.prod(shape)) if shape else 1
            if size == 1:
                scalars[name] = float(np.asarray(value[()]).reshape(-1)[0])
            elif len([d for d in shape if d != 1]) == 1:
                self._vectors[name] = value
        if not self._vectors:
            raise DataError("the MATLAB file holds no numeric vectors (no channels)")
        lengths = {n: _length(v) for n, v in self._vectors.items()}
        for key in ("time", "acc_radial"):
            if key in lengths:
                self._n = lengths[key]
                break
        else:
            self._n = Counter(lengths.values()).most_common(1)[0][0]
        others = [f"{n} ({m})" for n, m in lengths.items() if m != self._n]
        self._lengths = lengths
        self.available = self.columns = [n for n, m in lengths.items() if m == self._n]
        if others:
            self.history.append(
                f"left out variables of another length than the {self._n} samples of the time "
                f"base: {', '.join(others)}"
            )
        self.available = self.available + [n for n in lengths if n not in self.available]
        self.units = {k: v for k, v in units.items() if k in self._vectors}
        self.declares_units = bool(units)
        self.n_samples = self._n
        text = scalars.pop("smarttire", None)
        meta = None
        if isinstance(text, str):
            with contextlib.suppress(json.JSONDecodeError):
                meta = json.loads(text)
        if isinstance(meta, dict) and meta.get("format") == FORMAT_NAME:
            self.metadata = meta
        for key in _RATE_NAMES:
            value = scalars.pop(key, None)
            if isinstance(value, float) and value > 0:
                self.sample_rate = value
        for key in CONSTANT_CHANNELS:
            if isinstance(scalars.get(key), float):
                self.constants[key] = scalars.pop(key)
        self.properties = scalars

    def _open_v5(self, path: Path) -> dict[str, Any]:
        import scipy.io

        vectors = _v5_vectors(path)
        try:
            if vectors is not None:
                # The plain numeric vectors stay in the file (read by slices); scipy
                # reads the rest, skipping over those vectors' data.
                rest = [name for name, value in vectors.items() if value is None]
                data = (scipy.io.loadmat(path, simplify_cells=True, variable_names=rest)
                        if rest else {})
                variables = {name: data[name] if value is None else value
                             for name, value in vectors.items()
                             if value is not None or name in data}
                return _unwrap_struct(variables)
            data = scipy.io.loadmat(path, simplify_cells=True)
        except (ValueError, TypeError, OSError, NotImplementedError, EOFError,
                AssertionError) as exc:
            raise DataError(f"not a readable MATLAB file (truncated or corrupt?): {exc}") from None
        except Exception as exc:  # scipy's MatReadError and struct errors
            raise DataError(f"not a readable MATLAB file (truncated or corrupt?): {exc}") from None
        variables = {k: v for k, v in data.items() if not k.startswith("__")}
        return _unwrap_struct(variables)

    def _open_v73(self, path: Path) -> dict[str, Any]:
        h5py = _h5py()
        try:
            self._h5 = h5py.File(path, "r")
        except OSError as exc:
            raise DataError(
                f"not a readable MATLAB v7.3 file (truncated or corrupt?): {exc}"
            ) from None
        variables: dict[str, Any] = {}
        for name, item in self._h5.items():
            if name.startswith("#"):
                continue
            variables[name] = _h5_item(item)
        return _unwrap_struct(variables)

    def close(self) -> None:
        if self._h5 is not None:
            with contextlib.suppress(Exception):
                self._h5.close()

    def _select(self, names: list[str], primary: list[str],
                groups: dict[str, int | str | None]) -> None:
        for name in names:
            if name not in self._vectors:
                raise self.missing(name, "variable")
            if self._lengths[name] != self._n:
                raise DataError(
                    f"variable {name!r} has {self._lengths[name]} samples, the time base "
                    f"{self._n}"
                )

    def blocks(self, block_samples: int | None) -> Iterator[dict[str, np.ndarray]]:
        step = self._n if block_samples is None else int(block_samples)
        for offset in range(0, self._n, max(step, 1)):
            stop = min(offset + step, self._n)
            try:
                yield {n: _slice(self._vectors[n], offset, stop) for n in self.selected}
            except OSError as exc:
                raise DataError(f"cannot read the data (truncated or corrupt?): {exc}") from None


#: MAT v5 data types of numeric data (the type of an element's tag) as numpy types.
_MI_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 9: "f8",
             12: "i8", 13: "u8"}
#: The data types of a variable (an array) and of a compressed variable.
_MI_MATRIX, _MI_COMPRESSED = 14, 15
#: MATLAB's numeric array classes (mxDOUBLE_CLASS to mxUINT64_CLASS).
_NUMERIC_CLASSES = range(6, 16)
#: Array flags: complex and logical.
_COMPLEX, _LOGICAL = 0x800, 0x200


class _FileVector:
    """A real numeric vector of a MAT v5 file, read from the file by slices."""

    def __init__(self, path: Path, offset: int, dtype: np.dtype, size: int,
                 logical: bool) -> None:
        self.path, self.offset, self.stored, self.logical = path, offset, dtype, logical
        self.shape = (size,)
        self.dtype = np.dtype(bool) if logical else dtype

    def read(self, start: int, stop: int) -> np.ndarray:
        """Samples ``start:stop``."""
        count = max(stop - start, 0)
        with open(self.path, "rb") as f:
            f.seek(self.offset + start * self.stored.itemsize)
            data = np.fromfile(f, dtype=self.stored, count=count)
        if data.size != count:
            raise DataError("cannot read the data (the file is truncated)")
        return data.astype(bool) if self.logical else data

    def __getitem__(self, index: Any) -> np.ndarray:
        return self.read(0, self.shape[0])[index]


def _v5_vectors(path: Path) -> dict[str, _FileVector | None] | None:
    """The variables of a MAT v5 file in order: each plain (uncompressed) real numeric
    vector as a :class:`_FileVector`, the others as None (for scipy to read).

    Only the tags and headers of the variables are read. None when the file
    is not one whose vectors can be found this way (compressed, v4, or
    anything unexpected): scipy then reads it whole.
    """
    try:
        with open(path, "rb") as f:
            header = f.read(128)
            order = {b"IM": "<", b"MI": ">"}.get(header[126:128])
            if len(header) < 128 or order is None:
                return None
            f.seek(0, 2)
            size = f.tell()
            out: dict[str, _FileVector | None] = {}
            pos = 128
            while pos + 8 <= size:
                f.seek(pos)
                kind, nbytes = np.frombuffer(f.read(8), dtype=f"{order}u4").tolist()
                end = pos + 8 + nbytes
                if kind not in (_MI_MATRIX, _MI_COMPRESSED) or end > size:
                    return None  # not what this reader knows: scipy says what is wrong
                if kind == _MI_COMPRESSED:
                    # One variable, deflated: its tag and headers are the first bytes.
                    inflated = _inflate_head(f, nbytes, _HEAD_BYTES + 8)
                    inner, _ = np.frombuffer(inflated[:8], dtype=f"{order}u4").tolist()
                    if inner != _MI_MATRIX:
                        return None
                    head = inflated[8:]
                else:
                    head = f.read(min(nbytes, _HEAD_BYTES))
                found = _v5_matrix(head, order)
                if found is None:
                    return None
                name, vector = found
                out[name] = None
                if vector is not None:
                    offset, dtype, count, logical = vector
                    out[name] = (
                        _FileVector(path, pos + 8 + offset, dtype, count, logical)
                        if kind == _MI_MATRIX else
                        _DeflatedVector(path, (pos + 8, end), 8 + offset, dtype, count,
                                        logical))
                pos = end if kind == _MI_COMPRESSED else end + (-end % 8)
            return out
    except (OSError, ValueError, IndexError, KeyError, zlib.error):
        return None


#: Bytes of a variable's start read for its headers (flags, dimensions, name).
_HEAD_BYTES = 4096
#: Bytes read from the file, and inflated, at a time.
_INFLATE_BLOCK = 1 << 20


def _inflate_head(f: Any, nbytes: int, want: int) -> bytes:
    """The first ``want`` inflated bytes of the ``nbytes`` deflated ones at ``f``'s position."""
    inflate = zlib.decompressobj()
    out = b""
    left = nbytes
    while len(out) < want and left > 0:
        chunk = f.read(min(left, 1 << 16))
        if not chunk:
            break
        left -= len(chunk)
        out += inflate.decompress(chunk, want - len(out))
    return out


class _DeflatedVector(_FileVector):
    """A real numeric vector of a compressed MAT v5 variable, inflated as it is read.

    Reading goes forward through the deflated stream, :data:`_INFLATE_BLOCK`
    bytes at a time, so consecutive slices (blocks) cost one pass and a
    megabyte or so of memory; a slice before the last one read starts over.
    """

    def __init__(self, path: Path, span: tuple[int, int], offset: int, dtype: np.dtype,
                 size: int, logical: bool) -> None:
        super().__init__(path, offset, dtype, size, logical)
        self.span = span
        self._restart()

    def _restart(self) -> None:
        self._inflate = zlib.decompressobj()
        self._raw = self.span[0]  # next deflated byte to read from the file
        self._at = 0  # inflated bytes taken so far
        self._buffer = b""

    def _take(self, n: int) -> bytes:
        """The next ``n`` inflated bytes."""
        parts = []
        while n > 0:
            if not self._buffer:
                data = self._inflate.unconsumed_tail
                if not data and self._raw < self.span[1]:
                    with open(self.path, "rb") as f:
                        f.seek(self._raw)
                        data = f.read(min(_INFLATE_BLOCK, self.span[1] - self._raw))
                    self._raw += len(data)
                if not data:
                    raise DataError("cannot read the data (the file is truncated)")
                try:
                    self._buffer = self._inflate.decompress(data, _INFLATE_BLOCK)
                except zlib.error as exc:
                    raise DataError(f"cannot read the data (corrupt?): {exc}") from None
                continue
            piece = self._buffer[:n]
            self._buffer = self._buffer[n:]
            parts.append(piece)
            n -= len(piece)
            self._at += len(piece)
        return b"".join(parts)

    def read(self, start: int, stop: int) -> np.ndarray:
        count = max(stop - start, 0)
        target = self.offset + start * self.stored.itemsize
        if target < self._at:
            self._restart()
        while self._at < target:
            self._take(min(target - self._at, _INFLATE_BLOCK))
        data = np.frombuffer(self._take(count * self.stored.itemsize), dtype=self.stored)
        return data.astype(bool) if self.logical else data


def _v5_matrix(head: bytes, order: str) -> tuple[str, tuple[int, np.dtype, int, bool] | None] \
        | None:
    """Name of the array whose element's data starts ``head``, and where its real data
    is (offset in the element, stored type, count, logical) if it is a numeric vector."""

    def element(pos: int) -> tuple[int, int, int, int]:
        """Type, size, data offset and next offset of the sub-element at ``pos``."""
        kind, nbytes = np.frombuffer(head[pos:pos + 8], dtype=f"{order}u4").tolist()
        if kind >> 16:  # a small element: size and type in one word, data in the next
            return kind & 0xFFFF, kind >> 16, pos + 4, pos + 8
        return kind, nbytes, pos + 8, pos + 8 + nbytes + (-nbytes % 8)

    kind, nbytes, data, pos = element(0)
    if kind != 6 or nbytes != 8:
        return None
    flags = int(np.frombuffer(head[data:data + 4], dtype=f"{order}u4")[0])
    kind, nbytes, data, pos = element(pos)
    if kind != 5 or nbytes % 4:
        return None
    dims = np.frombuffer(head[data:data + nbytes], dtype=f"{order}i4").tolist()
    kind, nbytes, data, pos = element(pos)
    if kind not in (1, 2) or data + nbytes > len(head):
        return None
    name = head[data:data + nbytes].decode("ascii")
    count = int(np.prod(dims)) if dims else 0
    if ((flags & 0xFF) not in _NUMERIC_CLASSES or flags & _COMPLEX or len(dims) != 2
            or min(dims) != 1 or count <= 1 or pos + 8 > len(head)):
        return name, None
    kind, nbytes, data, _ = element(pos)
    stored = _MI_TYPES.get(kind)
    if stored is None or nbytes != count * np.dtype(stored).itemsize or data != pos + 8:
        return name, None
    return name, (data, np.dtype(order + stored), count, bool(flags & _LOGICAL))


def _unwrap_struct(variables: dict[str, Any]) -> dict[str, Any]:
    """The fields of the one struct variable, if that is all there is."""
    if len(variables) == 1:
        (value,) = variables.values()
        if isinstance(value, dict):
            return dict(value)
    return variables


def _text(value: Any) -> str | None:
    if isinstance(value, str):
        return value
    if isinstance(value, _H5Text):
        return value.text
    return None


class _H5Text:
    def __init__(self, text: str) -> None:
        self.text = text


def _h5_item(item: Any) -> Any:
    """A v7.3 variable: a dataset (read lazily), a text, or a struct (dict)."""
    import h5py

    cls = item.attrs.get("MATLAB_class", b"")
    cls = cls.decode() if isinstance(cls, bytes) else str(cls)
    if isinstance(item, h5py.Group):
        return {k: _h5_item(v) for k, v in item.items() if not k.startswith("#")}
    if cls == "char":
        codes = np.asarray(item[()]).reshape(-1, order="F")
        return _H5Text("".join(map(chr, codes.astype(np.uint32))))
    return item


def _length(value: Any) -> int:
    return int(max(value.shape))


def _slice(value: Any, start: int, stop: int) -> np.ndarray:
    """Samples ``start:stop`` of a vector of any orientation (numpy, h5py or a v5 file's)."""
    if isinstance(value, _FileVector):
        return np.asarray(value.read(start, stop), dtype=np.float64)
    shape = value.shape
    axis = int(np.argmax(shape))
    index = tuple(slice(start, stop) if i == axis else 0 for i in range(len(shape)))
    return np.asarray(value[index], dtype=np.float64).reshape(-1)


def open_source(path: Path) -> MatSource:
    """Open the MATLAB file ``path`` as a :class:`~smarttire.io.sources.Source`."""
    return MatSource(path)


def read(path: Path) -> Recording:
    """Read the MATLAB recording file ``path`` (see the module docstring)."""
    with open_source(path) as source:
        return read_source(source)


def write(recording: Recording, path: Path) -> None:
    """Write ``recording`` to ``path`` as a MATLAB v5 file of plain variables (atomically)."""
    import scipy.io

    for name in recording.channel_names:
        if not _IDENTIFIER.match(name) or name in ("units", "smarttire"):
            raise DataError(f"channel {name!r} cannot be a MATLAB variable name")
    variables: dict[str, Any] = {n: recording[n] for n in recording.channel_names}
    variables["units"] = {
        n: recording.unit(n) for n in recording.channel_names if recording.unit(n) != "-"
    }
    variables["smarttire"] = json.dumps(recording.metadata_json(), allow_nan=False)
    with atomic_paths(path) as (tmp,), open(tmp, "wb") as out:
        scipy.io.savemat(out, variables, oned_as="column", do_compression=False)
