"""The allowed range of each processing setting a model file holds, written once.

The settings classes (:class:`smarttire.features.FeatureSettings`,
:class:`smarttire.features.WindowSettings` with :func:`checked_settings`,
:class:`smarttire.estimators.tracking.TrackerSettings` with
:meth:`Limits.check`) check with these; the model file's schema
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
from dataclasses import dataclass, replace
from typing import Any

__all__ = ["FEATURE_LIMITS", "TRACKER_LIMITS", "WINDOW_LIMITS", "Limits", "checked_settings",
           "shown"]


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
    [lo, hi] ((lo, hi] when ``open_lo``). Never a boolean, never text.

    ``hi`` may be infinite: any finite number above ``lo``; with ``infinite``,
    infinity itself too (a gate of infinity: never refuse). ``unit`` is said
    in the message.
    """

    lo: float
    hi: float
    integer: bool = False
    open_lo: bool = False
    infinite: bool = False
    unit: str = ""

    @property
    def text(self) -> str:
        """What is allowed, for a message: ``"an integer from 0 to 8"``."""
        if self.integer:
            text = f"an integer from {int(self.lo)} to {int(self.hi)}"
        elif math.isinf(self.hi):
            finite = "" if self.infinite else "finite "
            text = f"a {finite}number {'>' if self.open_lo else '>='} {self.lo:g}"
        else:
            text = f"a number in {'(' if self.open_lo else '['}{self.lo:g}, {self.hi:g}]"
        if self.unit:
            text += f" [{self.unit}]"
        return text + (" (inf: none)" if self.infinite else "")

    def allows(self, value: Any) -> bool:
        """Whether ``value`` is of the right kind and inside the range."""
        if isinstance(value, bool):
            return False
        if self.integer:
            return isinstance(value, int) and self.lo <= value <= self.hi
        if not isinstance(value, int | float) or math.isnan(value):
            return False
        if math.isinf(value):
            return self.infinite and value > 0
        return (self.lo < value if self.open_lo else self.lo <= value) and value <= self.hi

    def bounded(self, bound: float) -> Limits:
        """The same limits with ``hi`` at most ``bound`` and no infinity (what a
        model file, whose every number is finite and bounded, may hold)."""
        return replace(self, hi=min(self.hi, bound), infinite=False, unit="")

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
    "anti_alias": Limits(0, 1, integer=True),
}
#: :class:`smarttire.features.WindowSettings`.
WINDOW_LIMITS: dict[str, Limits] = {
    "n_points": Limits(64, 65536, integer=True),
    "half_width": Limits(0.0, 0.5, open_lo=True),
}


#: :class:`smarttire.estimators.tracking.TrackerSettings`' numbers (its flag
#: ``rate``, its list ``process_noises`` and the order of ``lower`` and
#: ``upper`` are checked there).
TRACKER_LIMITS: dict[str, Limits] = {
    "process_noise": Limits(0.0, math.inf, unit="unit²/s"),
    "measurement_noise": Limits(0.0, math.inf, open_lo=True, unit="unit²"),
    "noise_weight": Limits(0.0, math.inf, open_lo=True, unit="revolutions"),
    "noise_forgetting": Limits(0.0, 1.0, open_lo=True),
    "gate": Limits(0.0, math.inf, open_lo=True, infinite=True, unit="σ"),
    "step_threshold": Limits(0.0, math.inf, open_lo=True, infinite=True, unit="σ"),
    "step_drift": Limits(0.0, math.inf, unit="σ"),
    "initial_std": Limits(0.0, math.inf, unit="unit"),
    "switch_rate": Limits(0.0, math.inf, open_lo=True, unit="1/s"),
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
