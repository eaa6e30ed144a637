"""Strict JSON for other programs: NaN and infinities as ``null``.

Python's :func:`json.dumps` writes ``NaN``, ``Infinity`` and ``-Infinity``,
which are not JSON: a strict parser (``jq``, a browser's ``JSON.parse``,
Go's ``encoding/json``) rejects the whole document. Everything smarttire
prints or writes as JSON for others goes through :func:`json_safe` and then
``json.dumps(..., allow_nan=False)`` (:func:`dumps`): a value that is not a
finite number is ``null``, "no value".
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

__all__ = ["dumps", "json_safe"]


def json_safe(obj: Any) -> Any:
    """``obj`` with every non-finite number (NaN, ±inf) replaced by None, recursively.

    Mappings become dicts, lists, tuples and numpy
    arrays become lists, numpy scalars become Python numbers; anything else
    is returned as it is.

    Examples
    --------
    >>> json_safe({"a": float("nan"), "b": [1.0, float("inf")], "c": "x"})
    {'a': None, 'b': [1.0, None], 'c': 'x'}
    """
    if isinstance(obj, bool) or obj is None or isinstance(obj, str | int):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    tolist = getattr(obj, "tolist", None)  # a numpy array or scalar
    if callable(tolist) and type(obj).__module__ == "numpy":
        return json_safe(tolist())
    return obj


def dumps(obj: Any, indent: int | None = None) -> str:
    """``json.dumps`` of :func:`json_safe` (``obj``): strict JSON, NaN and ±inf as null.

    Examples
    --------
    >>> dumps({"load": float("nan"), "n": 3})
    '{"load": null, "n": 3}'
    """
    return json.dumps(json_safe(obj), allow_nan=False, indent=indent)
