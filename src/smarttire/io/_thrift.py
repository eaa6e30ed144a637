"""A Parquet footer read in Python: the Thrift compact protocol, decoding only.

pyarrow checks a footer's column chunks only when it builds their metadata,
and from its Python accessor (``FileMetaData.row_group(g).column(c)``) a
damaged chunk (a level histogram of the wrong size) ends the process with
``std::terminate`` instead of an exception. :func:`smarttire.io.parquet.check_footer`
reads the sizes it needs from here, so that a damaged footer is an error
naming the file, never an abort. The same file read by pyarrow's readers
raises an ``OSError`` of its own.

A value is decoded as the Thrift compact protocol writes it: a struct as a
list of ``[field id, type, value]``, a list or set as ``(element type,
items)``, a map as ``(key type, value type, pairs)``, binary as bytes.
Decoding is bounded: a list claims at most as many items as bytes remain,
and structs nest at most :data:`MAX_DEPTH` deep.

References
----------
Apache Thrift, *Thrift Compact Protocol Encoding*
(``doc/specs/thrift-compact-protocol.md``); Apache Parquet, ``parquet.thrift``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

__all__ = ["LIST", "STRUCT", "field", "parquet_footer", "read_struct"]

#: The compact protocol's types.
BOOL_TRUE, BOOL_FALSE, BYTE, I16, I32, I64, DOUBLE, BINARY, LIST, SET, MAP, STRUCT = \
    range(1, 13)
#: Deepest nesting of structs and containers decoded (Parquet's footer needs 6).
MAX_DEPTH = 32


def _varint(data: bytes, i: int) -> tuple[int, int]:
    out = shift = 0
    while True:
        b = data[i]
        i += 1
        out |= (b & 0x7F) << shift
        shift += 7
        if not b & 0x80:
            return out, i
        if shift > 70:
            raise ValueError("thrift: a varint of more than 10 bytes")


def _zigzag(n: int) -> int:
    return (n >> 1) ^ -(n & 1)


def _value(data: bytes, i: int, kind: int, depth: int) -> tuple[Any, int]:
    if depth > MAX_DEPTH:
        raise ValueError("thrift: nested too deep")
    if kind in (BOOL_TRUE, BOOL_FALSE):  # in a container: one byte each
        return data[i] == BOOL_TRUE, i + 1
    if kind == BYTE:
        return data[i], i + 1
    if kind in (I16, I32, I64):
        n, i = _varint(data, i)
        return _zigzag(n), i
    if kind == DOUBLE:
        if i + 8 > len(data):
            raise ValueError("thrift: a double past the end")
        return data[i:i + 8], i + 8
    if kind == BINARY:
        n, i = _varint(data, i)
        if i + n > len(data):
            raise ValueError("thrift: a string past the end")
        return data[i:i + n], i + n
    if kind in (LIST, SET):
        head = data[i]
        i += 1
        size, elem = head >> 4, head & 0x0F
        if size == 15:
            size, i = _varint(data, i)
        if size > len(data) - i:
            raise ValueError("thrift: a list longer than the bytes left")
        items = []
        for _ in range(size):
            v, i = _value(data, i, elem, depth + 1)
            items.append(v)
        return (elem, items), i
    if kind == MAP:
        size, i = _varint(data, i)
        if not size:
            return (0, 0, []), i
        if size > len(data) - i:
            raise ValueError("thrift: a map longer than the bytes left")
        kv = data[i]
        i += 1
        pairs = []
        for _ in range(size):
            k, i = _value(data, i, kv >> 4, depth + 1)
            v, i = _value(data, i, kv & 0x0F, depth + 1)
            pairs.append((k, v))
        return (kv >> 4, kv & 0x0F, pairs), i
    if kind == STRUCT:
        return read_struct(data, i, depth + 1)
    raise ValueError(f"thrift: unknown type {kind}")


def read_struct(data: bytes, i: int = 0, depth: int = 0) -> tuple[list[list[Any]], int]:
    """The struct at ``data[i:]`` as ``[field id, type, value]`` lists, and the offset after it.

    Raises
    ------
    ValueError
        The bytes are not a struct of the compact protocol (also where they end early).
    """
    fields: list[list[Any]] = []
    last = 0
    try:
        while True:
            head = data[i]
            i += 1
            if head == 0:
                return fields, i
            delta, kind = head >> 4, head & 0x0F
            if delta:
                fid = last + delta
            else:
                n, i = _varint(data, i)
                fid = _zigzag(n)
            if kind in (BOOL_TRUE, BOOL_FALSE):
                value: Any = kind == BOOL_TRUE
            else:
                value, i = _value(data, i, kind, depth)
            fields.append([fid, kind, value])
            last = fid
    except IndexError:
        raise ValueError("thrift: the bytes end inside a struct") from None


def field(fields: list[list[Any]], fid: int, default: Any = None) -> Any:
    """The value of field ``fid`` of a decoded struct (``default`` when it is absent)."""
    return next((f[2] for f in fields if f[0] == fid), default)


def parquet_footer(path: str | os.PathLike[str]) -> list[list[Any]]:
    """The FileMetaData of the Parquet file ``path``, decoded from its last bytes.

    Raises
    ------
    ValueError
        The file does not end as Parquet does, or its footer is not a struct.
    """
    with open(Path(path), "rb") as f:
        f.seek(0, os.SEEK_END)
        size = f.tell()
        if size < 12:
            raise ValueError("too short for a Parquet footer")
        f.seek(size - 8)
        tail = f.read(8)
        if tail[4:] != b"PAR1":
            raise ValueError("no Parquet footer")
        length = int.from_bytes(tail[:4], "little")
        if length > size - 12:
            raise ValueError("the footer's length is larger than the file")
        f.seek(size - 8 - length)
        data = f.read(length)
    return read_struct(data)[0]
