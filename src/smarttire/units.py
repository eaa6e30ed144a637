"""Numbers in the words a user reads: significant figures, ranges with their
unit, counts with their noun.

>>> significant(20, 3), significant(8.514, 3)
('20.0', '8.51')
>>> span(11.1111, 27.7778, "m/s"), span(3.0, 3.0, "s")
('11.1–27.8 m/s', '3.00 s')
>>> count(1, "world"), count(16, "world")
('1 world', '16 worlds')
"""

from __future__ import annotations

import math

__all__ = ["QUANTITY_UNITS", "count", "interval", "significant", "span"]

#: The unit of each quantity a campaign's ranges are kept in (SI, kPa, deg, mm).
QUANTITY_UNITS: dict[str, str] = {
    "load": "N",
    "load_dynamic": "N",
    "pressure": "kPa",
    "speed": "m/s",
    "slip_angle": "deg",
    "camber": "deg",
    "tread_depth": "mm",
    "temperature": "degC",
}


def significant(value: float, digits: int = 3) -> str:
    """``value`` with ``digits`` significant figures, trailing zeros kept (so a
    column reads alike: ``20.0`` beside ``8.51``); an integer part longer than
    ``digits`` is kept whole. ``-`` for a value that is not finite."""
    x = float(value)
    if not math.isfinite(x):
        return "-"
    if x == 0.0:
        return f"{0.0:.{max(digits - 1, 0)}f}"
    decimals = max(digits - 1 - math.floor(math.log10(abs(x))), 0)
    text = f"{x:.{decimals}f}"
    # rounding may carry into a new digit (9.996 -> 10.00): one decimal fewer
    if decimals and len(text.lstrip("-").replace(".", "").lstrip("0")) > digits:
        text = f"{x:.{decimals - 1}f}"
    return text


def span(lo: float, hi: float, unit: str = "", digits: int = 3) -> str:
    """The range ``lo``–``hi`` with ``digits`` significant figures and its unit
    (one value when both are the same)."""
    a, b = significant(lo, digits), significant(hi, digits)
    text = a if a == b else f"{a}–{b}"
    return f"{text} {unit}" if unit else text


def interval(lo: float, hi: float, unit: str = "", digits: int = 3) -> str:
    """A range for a sentence or a list: both ends with the decimals that give
    the larger ``digits`` significant figures, less the trailing zeros both
    share; ``to`` instead of the dash when it starts below zero.

    >>> interval(2, 8, "mm"), interval(16.33, 17.0, "m/s"), interval(-4, 4, "deg")
    ('2–8 mm', '16.3–17.0 m/s', '-4 to 4 deg')
    >>> interval(11.1111, 27.7778, "m/s"), interval(5000, 5000, "N")
    ('11.1–27.8 m/s', '5000 N')
    """
    ends = [float(lo), float(hi)]
    if not all(math.isfinite(v) for v in ends):
        return span(lo, hi, unit, digits)
    top = float(f"{max(abs(v) for v in ends):.{max(digits - 1, 0)}e}")
    places = max(digits - 1 - math.floor(math.log10(top)), 0) if top else 0
    a, b = (f"{v:.{places}f}" for v in ends)
    while places and a.endswith("0") and b.endswith("0"):
        a, b, places = a[:-1], b[:-1], places - 1
    a, b = (t[:-1] if t.endswith(".") else t for t in (a, b))
    a, b = ("0" if float(t) == 0 else t for t in (a, b))  # never -0
    text = a if a == b else (f"{a} to {b}" if ends[0] < 0 else f"{a}–{b}")
    return f"{text} {unit}" if unit else text


def count(n: int, noun: str) -> str:
    """``n`` and ``noun``, plural unless ``n`` is 1 (``1 world``, ``16 worlds``)."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"
