"""Progress bars: tqdm on a terminal, nothing when stderr is piped.

:func:`progress` wraps a loop (the recordings of a campaign, the drives of a
comparison); :func:`stages` counts the steps of one command (read, estimate,
write) and names the one running, for the commands whose work is one call.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any, TypeVar

T = TypeVar("T")


def on_terminal() -> bool:
    """Whether standard error is a terminal (where the bars are shown by default)."""
    return sys.stderr.isatty()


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
        enabled = on_terminal()
    if not enabled:
        return iterable
    from tqdm import tqdm

    return tqdm(iterable, total=total, desc=desc, leave=False, file=sys.stderr)


def progress_factory(desc: str, enabled: bool | None = None) -> Any:
    """A ``progress(iterable, total)`` callable with a fixed label, for the pipeline.

    Its attribute ``stage(name)`` gives the same with the label ``desc (name)``:
    a command whose work runs in several loops (``calibrate``: the recordings'
    front end, fitting the methods, the cross-validation's folds) names each
    (:func:`staged`).
    """

    def make(iterable: Iterable[T], total: int) -> Iterable[T]:
        return progress(iterable, total, desc, enabled)

    make.stage = lambda name: progress_factory(f"{desc} ({name})", enabled)  # type: ignore[attr-defined]
    return make


def staged(factory: Any, name: str) -> Any:
    """``factory`` with the step ``name`` in its label, where it names steps
    (:func:`progress_factory`'s); any other ``progress(iterable, total)``
    callable as it is, and None as None."""
    stage = getattr(factory, "stage", None)
    return stage(name) if callable(stage) else factory


@contextlib.contextmanager
def stages(names: Sequence[str], desc: str | None = None,
           enabled: bool | None = None) -> Iterator[Callable[[str], None]]:
    """A bar over the steps ``names`` of one command; yields ``step(name)``.

    Call ``step(name)`` as each step starts: the bar shows ``name`` and how
    many steps are done. The bar is closed (and erased) when the block ends.

    Parameters
    ----------
    names : sequence of str
        The steps, in order.
    desc : str, optional
        Label in front of the bar (the command).
    enabled : bool, optional
        Force the bar on or off; by default it is shown only on a terminal.

    Examples
    --------
    >>> with stages(["read", "estimate", "write"], "estimate", enabled=False) as step:
    ...     step("read")
    ...     step("estimate")
    ...     step("write")
    """
    if enabled is None:
        enabled = on_terminal()
    if not enabled:
        yield lambda name: None
        return
    from tqdm import tqdm

    bar = tqdm(total=len(names), desc=desc, leave=False, file=sys.stderr,
               bar_format="{desc}: step {n_fmt}/{total_fmt} |{bar}| [{elapsed}]")
    started = [False]

    def step(name: str) -> None:
        if started[0]:
            bar.update(1)
        started[0] = True
        bar.set_description_str(f"{desc} ({name})" if desc else name)

    try:
        yield step
        if started[0]:
            bar.update(1)
    finally:
        bar.close()
