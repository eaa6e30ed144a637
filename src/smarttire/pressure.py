"""The inflation pressure a user types: one parser for every command.

One rule for ``--pressure`` everywhere (``stream``, ``estimate``, ``evaluate``,
``report``, ``calibrate --prior``, ``calibrate-in-service``): a number with a
unit, ``2.4bar``, ``2.4 bar``, ``35psi``, ``240kPa``, or a bare number, read
as bar up to :data:`BAR_UP_TO` and as kPa from :data:`KPA_FROM`; a bare
number between could be psi or bar and must have its unit. A pressure is
gauge (over the atmosphere), in (0, :data:`PRESSURE_MAX`] kPa: nothing else
is a tyre's, inflated or not.

>>> parse_pressure("2.4"), parse_pressure("35psi"), parse_pressure("230 kPa")
(240.0, 241.3, 230.0)
>>> pressure_note("2.2")
"'2.2' is taken as 2.2 bar (220 kPa): a bare number up to 10 is bar; write 2.2bar or 220kPa"
"""

from __future__ import annotations

import math
import re

from smarttire.errors import DataError

__all__ = ["BAR_UP_TO", "KPA_FROM", "PRESSURE_HELP", "PRESSURE_MAX", "PRESSURE_UNITS",
           "parse_pressure", "pressure_note"]

#: kPa per unit of each pressure unit (lower case).
PRESSURE_UNITS = {"bar": 100.0, "psi": 6.894757, "kpa": 1.0}
#: A bare number up to this is bar.
BAR_UP_TO = 10.0
#: A bare number from this is kPa.
KPA_FROM = 100.0
#: The highest gauge pressure taken [kPa] (15 bar: beyond a truck tyre's 9 bar).
PRESSURE_MAX = 1500.0
#: The rule, for an option's help.
PRESSURE_HELP = ("with its unit (2.4bar, 35psi, 240kPa); a bare number is bar up to 10 and "
                 "kPa from 100, and needs its unit between")

_NUMBER = re.compile(r"([-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?|[-+]?(?:nan|inf|infinity))"
                     r"(bar|psi|kpa)?")


def _shown(text: object) -> str:
    """``text`` for a message: quoted, at most 40 characters."""
    s = str(text)
    return repr(s if len(s) <= 40 else s[:37] + "...")


def _split(text: str | float) -> tuple[float, str | None]:
    """The number and the unit (None for a bare number) of ``text``."""
    if isinstance(text, int | float) and not isinstance(text, bool):
        return float(text), None
    s = str(text).strip().lower().replace(" ", "")
    m = _NUMBER.fullmatch(s)
    if m is None:
        raise DataError(f"pressure {_shown(text)} is not a number with an optional unit "
                        "(2.4bar, 35psi, 240kPa)")
    return float(m.group(1)), m.group(2)


def parse_pressure(text: str | float) -> float:
    """An inflation pressure [kPa] from ``2.4bar``, ``35psi``, ``240kPa`` or a bare number.

    A bare number up to :data:`BAR_UP_TO` is read as bar and from
    :data:`KPA_FROM` as kPa; between, it could be psi or bar and the unit
    must be said. A value converted from bar or psi is rounded to 0.1 kPa.

    Raises
    ------
    DataError
        Not a number with a known unit, a bare number that needs its unit,
        or a pressure that is not finite or outside (0, :data:`PRESSURE_MAX`]
        kPa gauge (one line saying which).
    """
    value, unit = _split(text)
    if not math.isfinite(value):
        raise DataError(f"pressure {_shown(text)} is not a finite number")
    if not value > 0.0:
        raise DataError(f"pressure {_shown(text)} is not above 0: a tyre's gauge pressure is "
                        f"in (0, {PRESSURE_MAX:g}] kPa")
    if unit is None:
        if value <= BAR_UP_TO:
            unit = "bar"
        elif value >= KPA_FROM:
            unit = "kpa"
        else:
            raise DataError(
                f"pressure {_shown(text)}: give the unit (bar, psi or kPa): a bare number is "
                f"bar up to {BAR_UP_TO:g} and kPa from {KPA_FROM:g}, and {value:g} could be "
                f"psi ({value * PRESSURE_UNITS['psi']:.0f} kPa)")
    kpa = value * PRESSURE_UNITS[unit]
    if unit != "kpa":
        kpa = round(kpa, 1)
    if not 0.0 < kpa <= PRESSURE_MAX:
        raise DataError(f"pressure {_shown(text)} ({kpa:g} kPa) is outside (0, "
                        f"{PRESSURE_MAX:g}] kPa, the gauge pressure of a tyre")
    return kpa


def pressure_note(text: str | float) -> str | None:
    """What to tell the user of ``text`` as :func:`parse_pressure` reads it: a
    bare number taken as bar (one line), else None."""
    value, unit = _split(text)
    if unit is not None or not (math.isfinite(value) and 0.0 < value <= BAR_UP_TO):
        return None
    kpa = parse_pressure(text)
    return (f"{_shown(text)} is taken as {value:g} bar ({kpa:g} kPa): a bare number up to "
            f"{BAR_UP_TO:g} is bar; write {value:g}bar or {kpa:g}kPa")
