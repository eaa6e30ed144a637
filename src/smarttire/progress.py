"""Progress bars: tqdm on a terminal, nothing when stderr is piped."""

from __future__ import annotations

import sys
from collections.abc import Iterable
from typing import Any, TypeVar

T = TypeVar("T")


def progress(iterable: Iterable[T], total: int | None = None, desc: str | None = None,
             enabled: bool | None = None) -> Iterable[T]:
    """Wrap ``iterable`` in a tqdm bar when stderr is a terminal.

    Parameters
    ----------
    iterable : iterable
    total : int, optional
        Number of items, when ``iterable`` has no length.
    desc : str, optional
        Label in front of the bar.
    enabled : bool, optional
        Force the bar on or off; by default it is shown only on a terminal.
    """
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return iterable
    from tqdm import tqdm

    return tqdm(iterable, total=total, desc=desc, leave=False, file=sys.stderr)


def progress_factory(desc: str, enabled: bool | None = None) -> Any:
    """A ``progress(iterable, total)`` callable with a fixed label, for the pipeline."""

    def make(iterable: Iterable[T], total: int) -> Iterable[T]:
        return progress(iterable, total, desc, enabled)

    return make
