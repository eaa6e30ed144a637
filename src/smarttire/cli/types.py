"""Click parameter types of the command line: numbers that are finite and in range.

Click's own ``FloatRange`` lets ``nan`` through (every comparison with NaN is
false) and takes ``inf`` where there is no bound; a value that is no number
at all then fails deep inside the work, with a traceback. The types here
refuse it at the option, as bad usage (exit status 2, click's
``Invalid value for '--sample-rate': ...``).
"""

from __future__ import annotations

import math
from typing import Any

import click

__all__ = [
    "DURATION",
    "PRESSURE",
    "SAMPLE_RATE",
    "TRACK",
    "WHEELBASE",
    "FiniteFloat",
    "PressureType",
]


def _g(value: float | None) -> str:
    """A bound as the user would type it: ``1``, ``1e+06``, ``0.5``."""
    return f"{value:g}" if value is not None else ""


class FiniteFloat(click.FloatRange):
    """A finite float, optionally within ``min`` .. ``max`` (open or closed ends).

    Refuses ``nan``, ``inf`` and ``-inf`` whatever the range, and a value out of
    the range, with click's usual message (exit status 2).

    Parameters
    ----------
    min, max : float, optional
        The bounds (None: none on that side).
    min_open, max_open : bool
        Whether the bound itself is refused.
    unit : str
        The unit of the value, said in the message of a value out of range.

    Examples
    --------
    >>> FiniteFloat(1.0, 1e6).convert("2000", None, None)
    2000.0
    >>> FiniteFloat(1.0, 1e6).convert("nan", None, None)
    Traceback (most recent call last):
    ...
    click.exceptions.BadParameter: 'nan' is not a finite number.
    """

    name = "float"

    def __init__(self, min: float | None = None, max: float | None = None,
                 min_open: bool = False, max_open: bool = False, unit: str = "") -> None:
        super().__init__(min, max, min_open=min_open, max_open=max_open, clamp=False)
        self.unit = unit

    def convert(self, value: Any, param: click.Parameter | None,
                ctx: click.Context | None) -> Any:
        number = click.FLOAT.convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number.", param, ctx)
        return super().convert(number, param, ctx)

    def _describe_range(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        low, high = self.min, self.max
        if low is None and high is None:
            return ""  # no range in the help: any finite number
        if low is None:
            return f"x{'<' if self.max_open else '<='}{_g(high)}{unit}"
        if high is None:
            return f"x{'>' if self.min_open else '>='}{_g(low)}{unit}"
        return (f"{_g(low)}{'<' if self.min_open else '<='}x"
                f"{'<' if self.max_open else '<='}{_g(high)}{unit}")

    def __repr__(self) -> str:
        return f"FiniteFloat({self._describe_range()})"


#: A sample rate [Hz]: from 1 Hz to 1 MHz.
SAMPLE_RATE = FiniteFloat(1.0, 1e6, unit="Hz")
#: A vehicle's wheelbase or track [m]: from 0.5 to 10 m.
WHEELBASE = FiniteFloat(0.5, 10.0, unit="m")
#: A vehicle's track width [m]: from 0.5 to 5 m.
TRACK = FiniteFloat(0.5, 5.0, unit="m")
#: A simulated duration [s]: more than 0, at most a day.
DURATION = FiniteFloat(0.0, 86400.0, min_open=True, unit="s")


class PressureType(click.ParamType):
    """An inflation pressure with its unit, to kPa (:func:`smarttire.pressure.parse_pressure`).

    ``2.4bar``, ``35psi``, ``240kPa``, or a bare number (bar up to 10, kPa
    from 100). A value that does not parse, or is not in (0, 1500] kPa, is
    bad usage (exit status 2); a bare number taken as bar is said on
    standard error.

    Examples
    --------
    >>> PressureType().convert("35psi", None, None)
    241.3
    """

    name = "pressure"

    def convert(self, value: Any, param: click.Parameter | None,
                ctx: click.Context | None) -> Any:
        from smarttire.errors import DataError
        from smarttire.pressure import parse_pressure, pressure_note

        if isinstance(value, float):
            return value
        try:
            kpa = parse_pressure(value)
        except DataError as exc:
            self.fail(exc.message, param, ctx)
        note = pressure_note(value)
        if note:
            opts = getattr(param, "opts", None)
            name = opts[0] if opts else "pressure"
            click.echo(f"smarttire: warning: {name}: {note}", err=True)
        return kpa


#: An inflation pressure [kPa] from text with its unit.
PRESSURE = PressureType()
