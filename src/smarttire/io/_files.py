"""Helpers shared by the format modules: atomic writes, sample-rate inference."""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from smarttire.errors import DataError
from smarttire.recording import SAMPLE_RATE_INFERRED

#: Significant digits kept of an inferred sample rate (1/median step), so that
#: time stamps like ``i * 1e-4`` give 10000.0 Hz and not 9999.99999999971 Hz.
INFERRED_RATE_DIGITS = 9


@contextlib.contextmanager
def atomic_paths(*paths: Path) -> Iterator[list[Path]]:
    """Temporary names beside ``paths``, renamed onto them when the block succeeds.

    The renames happen in the order given, after the block has written every
    file; on any error the temporary files are removed and ``paths`` are left
    as they were.
    """
    for path in paths:
        path.parent.mkdir(parents=True, exist_ok=True)
    tmps = [p.with_name(f".{p.name}.{secrets.token_hex(4)}.tmp") for p in paths]
    try:
        yield tmps
        for tmp, path in zip(tmps, paths, strict=True):
            os.replace(tmp, path)
    finally:
        for tmp in tmps:
            with contextlib.suppress(OSError):
                tmp.unlink(missing_ok=True)


def infer_sample_rate(time: np.ndarray, why: str) -> tuple[float, str]:
    """Sample rate [Hz] from the median step of ``time`` [s], and the history entry.

    Parameters
    ----------
    time : ndarray
        Validated sample times [s] (finite, strictly increasing).
    why : str
        Why the rate had to be inferred, for the history entry (e.g. "no
        sidecar run.json").

    Examples
    --------
    >>> rate, note = infer_sample_rate(np.arange(10) * 1e-4, "no sidecar")
    >>> rate
    10000.0
    >>> note
    'sample_rate inferred: 10000 Hz from the median time step (no sidecar)'
    """
    if time.size < 2:
        raise DataError(
            f"cannot infer the sample rate from {time.size} sample; give it in the metadata"
            f" ({why})"
        )
    step = float(np.median(np.diff(time)))
    rate = float(f"{1.0 / step:.{INFERRED_RATE_DIGITS}g}")
    note = f"{SAMPLE_RATE_INFERRED}: {rate:.{INFERRED_RATE_DIGITS}g} Hz from the median time step"
    return rate, f"{note} ({why})"


def check_not_empty(path: Path) -> None:
    """Raise a DataError if ``path`` is an empty file."""
    if path.stat().st_size == 0:
        raise DataError("the file is empty")


def write_json(path: Path, data: object, indent: int = 2) -> Path:
    """Write ``data`` as JSON (NaN refused) under a temporary name, then rename."""
    import json

    text = json.dumps(data, indent=indent, allow_nan=False)
    with atomic_paths(path) as (tmp,):
        tmp.write_text(text + "\n")
    return path


def read_json(path: Path, what: str) -> object:
    """Parse the JSON file ``path``; a :class:`ModelFileError` naming it otherwise.

    ``what`` names the kind of file in the messages ("model file").
    """
    import json

    from smarttire.errors import ModelFileError

    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ModelFileError(f"no such {what}", str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"cannot read the {what} ({exc})", str(path)) from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelFileError(
            f"not a JSON {what} ({exc.msg} at line {exc.lineno})", str(path)
        ) from None
