"""The allowed range of each processing setting a model file holds, written once.

The settings classes (:class:`smarttire.features.FeatureSettings`,
:class:`smarttire.features.WindowSettings`) check a dict with
:func:`checked_settings`; the model file's schema
(:mod:`smarttire.estimators.schema`) builds its fields from the same
:class:`Limits`, so a range and its message cannot differ between the two.

>>> FEATURE_LIMITS["n_drop"].text
'an integer from 0 to 8'
>>> WINDOW_LIMITS["half_width"].text
'a number in (0, 0.5]'
>>> checked_settings({"half_width": 0.2}, WINDOW_LIMITS, {"n_points": 1024, "half_width": 0.1})
{'n_points': 1024, 'half_width': 0.2}
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["FEATURE_LIMITS", "WINDOW_LIMITS", "Limits", "checked_settings", "shown"]


def shown(value: Any) -> str:
    """``value`` for a message: text quoted, at most 40 characters.

    >>> shown("512"), shown(10**50)
    ("'512'", '1000000000000000000000000000000000000...')
    """
    text = repr(value) if isinstance(value, str) else str(value)
    return text if len(text) <= 40 else text[:37] + "..."


@dataclass(frozen=True)
class Limits:
    """What one setting may be: an integer in [lo, hi], or a finite number in
    [lo, hi] ((lo, hi] when ``open_lo``). Never a boolean, never text."""

    lo: float
    hi: float
    integer: bool = False
    open_lo: bool = False

    @property
    def text(self) -> str:
        """What is allowed, for a message: ``"an integer from 0 to 8"``."""
        if self.integer:
            return f"an integer from {int(self.lo)} to {int(self.hi)}"
        return f"a number in {'(' if self.open_lo else '['}{self.lo:g}, {self.hi:g}]"

    def allows(self, value: Any) -> bool:
        """Whether ``value`` is of the right kind and inside the range."""
        if isinstance(value, bool):
            return False
        if self.integer:
            return isinstance(value, int) and self.lo <= value <= self.hi
        if not isinstance(value, int | float) or not math.isfinite(value):
            return False
        return (self.lo < value if self.open_lo else self.lo <= value) and value <= self.hi

    def check(self, key: str, value: Any) -> int | float:
        """``value`` as an int or a float, or ``ValueError`` naming ``key`` and the range."""
        if not self.allows(value):
            raise ValueError(f"{key} must be {self.text}, not {shown(value)}")
        return int(value) if self.integer else float(value)


#: :class:`smarttire.features.FeatureSettings`.
FEATURE_LIMITS: dict[str, Limits] = {
    "n_points": Limits(64, 65536, integer=True),
    "n_drop": Limits(0, 8, integer=True),
    "slope_fraction": Limits(0.0, 1.0, open_lo=True),
    "period_tolerance": Limits(0.0, 1.0, open_lo=True),
}
#: :class:`smarttire.features.WindowSettings`.
WINDOW_LIMITS: dict[str, Limits] = {
    "n_points": Limits(64, 65536, integer=True),
    "half_width": Limits(0.0, 0.5, open_lo=True),
}


def checked_settings(data: Mapping[str, Any], limits: Mapping[str, Limits],
                     defaults: Mapping[str, Any]) -> dict[str, Any]:
    """Each setting of ``limits`` from ``data`` (``defaults`` where missing), checked.

    Raises
    ------
    ValueError
        Naming the first key whose value is of the wrong kind or out of range.
    """
    return {key: limit.check(key, data.get(key, defaults[key])) for key, limit in limits.items()}
