"""Channel maps: a logger's channel names and units → the recording contract's.

Loggers name their channels as their users wired them (``AccZ``, ``Time_ms``,
``TPMS_P``) and record in the units of their trade (g, psi, lbf, rad, ms). A
channel map is a TOML file that says, for each contract channel
(the recording file contract), which of the file's channels holds it, in what unit, and
whether the sensor's axis was mounted the other way round; plus constants
(pressure, tread depth) and the tyre for what did not vary. Units are converted
with `pint <https://pint.readthedocs.io>`_ (extra ``units``), never with a
hand-written table, so any unit pint knows works.

Schema
------
Every table and key is optional, except ``source`` of a channel::

    sample_rate = 10000.0          # [Hz] overrides what the file says
    keep_unmapped = false          # keep the file's other channels too (as they are)

    [channels.time]                # one table per contract channel
    source = "Time_ms"             # the channel's name in the file
    unit = "ms"                    # its unit (default: the file's, else the contract's)

    [channels.acc_radial]
    source = "AccZ"
    unit = "g"                     # "g" is standard gravity for an acceleration
    invert = true                  # axis mounted the other way round (same as scale = -1)

    [channels.acc_tangential]
    source = "AccX"
    unit = "g"
    scale = 1.0                    # multiplies the raw value (before the unit conversion)
    offset = 0.0                   # added to the scaled raw value, in the source unit

    [channels.acc_lateral]
    source = "AccY"
    unit = "g"
    group = 0                      # MDF data group / TDMS group, when the name repeats

    [channels.load]
    source = "Fz"
    unit = "lbf"

    [channels.slip_angle]
    source = "SA"
    unit = "rad"

    [constants]                    # what did not vary; a number is in the contract's unit
    pressure = { value = 32.0, unit = "psi" }
    tread_depth = 7.5              # mm

    [tire]                         # copied into the metadata's "tire" object
    size = "225/60R16"
    outer_radius = { value = 13.3, unit = "in" }   # stored in m

    [sensor]                       # copied into the metadata's "sensor" object
    model = "ADXL372"
    range = { value = 200.0, unit = "g" }          # stored in g (as features.py reads it)

A channel may also be given as just its source name: ``acc_lateral = "AccY"``
under ``[channels]``. A value becomes ``(raw × scale + offset)`` in the source
unit and is then converted to the contract's unit. Channels of the file that
the map does not name are dropped unless ``keep_unmapped = true``.

Examples
--------
>>> cmap = ChannelMap.from_dict({"channels": {
...     "time": {"source": "t", "unit": "ms"},
...     "acc_radial": {"source": "AccZ", "invert": True}}})
>>> cmap.channels["acc_radial"].scale
-1.0
>>> cmap.channels["time"].unit
'ms'
"""

from __future__ import annotations

import difflib
import errno
import functools
import math
import os
import re
import reprlib
import tokenize
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from smarttire.errors import DataError
from smarttire.io._files import check_settings_text
from smarttire.recording import CHANNEL_UNITS, CONSTANT_CHANNELS, nesting_depth_of

__all__ = [
    "ChannelMap",
    "ChannelSpec",
    "check_unit_text",
    "load_channel_map",
    "unit_conversion",
]

_TOP_KEYS = {"sample_rate", "keep_unmapped", "channels", "constants", "tire", "sensor",
             "description"}
_CHANNEL_KEYS = {"source", "unit", "scale", "invert", "offset", "group"}
#: Deepest nesting of tables and arrays a channel map may have (it needs 3).
MAX_DEPTH = 8
#: Largest magnitude of a number in a channel map (scale, offset, constants).
BOUND = 1e12
#: Longest name of a channel (a target or a source) or a text value.
MAX_NAME = 200
#: Units of the tyre and sensor values that a map may give with a unit.
_TIRE_UNITS = {"outer_radius": "m", "inner_radius": "m", "width": "m"}
_SENSOR_UNITS = {"range": "g_0"}
#: A lone "g" or "G" in a unit: gram and gauss for pint, gravity for a logger.
_GRAVITY = re.compile(r"(?<![A-Za-z_])[gG](?![A-Za-z_0-9])")


@dataclass(frozen=True)
class ChannelSpec:
    """Where one contract channel comes from.

    Attributes
    ----------
    source : str
        The channel's name in the file.
    unit : str or None
        Unit of the raw values (None: the file's declared unit, else the
        contract's).
    scale : float
        Factor on the raw values; -1 flips an axis mounted the other way round.
    offset : float
        Added to the scaled raw values, in the source unit.
    group : int or str or None
        The MDF data group (int) or TDMS group (name) when the name repeats.
    """

    source: str
    unit: str | None = None
    scale: float = 1.0
    offset: float = 0.0
    group: int | str | None = None


@dataclass(frozen=True)
class ChannelMap:
    """A parsed channel map (see the module docstring for the TOML schema).

    Attributes
    ----------
    channels : dict of str to ChannelSpec
        Contract (or other) channel name → where it comes from.
    constants : dict of str to float
        Metadata constants in the contract's units (``pressure`` [kPa], ...).
    tire, sensor : dict
        Merged into the metadata's ``tire`` and ``sensor`` objects.
    sample_rate : float or None
        [Hz], overriding what the file says.
    keep_unmapped : bool
        Keep the file's channels that the map does not name.
    name : str
        Where the map came from (its file name), for the processing history.
    """

    channels: dict[str, ChannelSpec] = field(default_factory=dict)
    constants: dict[str, float] = field(default_factory=dict)
    tire: dict[str, Any] = field(default_factory=dict)
    sensor: dict[str, Any] = field(default_factory=dict)
    sample_rate: float | None = None
    keep_unmapped: bool = False
    name: str = "(inline)"

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], name: str = "(inline)") -> ChannelMap:
        """A channel map from the parsed TOML object.

        Raises
        ------
        DataError
            On an unknown key (a typo is never ignored), a value of the wrong
            type, or a unit pint does not know.
        """
        if nesting_depth_of(data, MAX_DEPTH) > MAX_DEPTH:
            raise DataError(f"the channel map is nested more than {MAX_DEPTH} levels deep")
        _check_keys(data, _TOP_KEYS, "the channel map")
        channels: dict[str, ChannelSpec] = {}
        raw_channels = data.get("channels", {})
        if not isinstance(raw_channels, Mapping):
            raise DataError("[channels] must be a table")
        for target, entry in raw_channels.items():
            _check_name(target, f"[channels] names {_short(target)}")
            channels[str(target)] = _channel_spec(str(target), entry)
        constants: dict[str, float] = {}
        raw_constants = data.get("constants", {})
        if not isinstance(raw_constants, Mapping):
            raise DataError("[constants] must be a table")
        for key, value in raw_constants.items():
            if key not in CONSTANT_CHANNELS:
                hint = _did_you_mean(key, CONSTANT_CHANNELS)
                raise DataError(
                    f"unknown constant {key!r} in [constants]{hint}; "
                    f"known: {', '.join(CONSTANT_CHANNELS)}"
                )
            constants[key] = _quantity(value, CHANNEL_UNITS[key], f"constants.{key}")
        tire = _object(data.get("tire", {}), "tire", _TIRE_UNITS)
        sensor = _object(data.get("sensor", {}), "sensor", _SENSOR_UNITS)
        rate = data.get("sample_rate")
        if rate is not None:
            rate = _number(rate, "sample_rate")
            if not rate > 0:
                raise DataError(f"sample_rate must be positive, not {_short(rate)}")
        keep = data.get("keep_unmapped", False)
        if not isinstance(keep, bool):
            raise DataError(f"keep_unmapped must be true or false, not {keep!r}")
        return cls(channels, constants, tire, sensor, rate, keep, name)

    def sources(self) -> list[str]:
        """The file's channel names the map reads."""
        return [spec.source for spec in self.channels.values()]

    def metadata(self) -> dict[str, Any]:
        """What the map adds to a recording's metadata (constants, tire, sensor)."""
        out: dict[str, Any] = dict(self.constants)
        if self.tire:
            out["tire"] = dict(self.tire)
        if self.sensor:
            out["sensor"] = dict(self.sensor)
        return out


def load_channel_map(path: str | os.PathLike[str]) -> ChannelMap:
    """Read a channel map TOML file.

    Parameters
    ----------
    path : str or path-like
        The ``.toml`` file.

    Raises
    ------
    DataError
        If the file is not valid TOML or not a valid channel map (names the file).
    FileNotFoundError
        If it does not exist.

    The file is untrusted input: at most 10 MB and :data:`MAX_DEPTH` levels of
    tables and arrays deep, checked before it is parsed.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(errno.ENOENT, "no such channel map", str(path))
    # Untrusted input: size and nesting are checked on the text, before the parser
    # (tomllib recurses on nested inline tables and arrays).
    text = check_settings_text(path, "channel map", max_depth=MAX_DEPTH, error=DataError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DataError(f"the channel map is not valid TOML: {exc}", str(path)) from None
    except RecursionError:
        raise DataError(f"the channel map is nested too deep; at most {MAX_DEPTH} levels "
                        "are read", str(path)) from None
    try:
        return ChannelMap.from_dict(data, name=path.name)
    except DataError as exc:
        raise exc.with_source(str(path)) from None


def as_channel_map(channels: ChannelMap | str | os.PathLike[str] | None) -> ChannelMap | None:
    """``channels`` as a :class:`ChannelMap`: loaded from a path, or as given."""
    if channels is None or isinstance(channels, ChannelMap):
        return channels
    if isinstance(channels, Mapping):
        return ChannelMap.from_dict(channels)
    return load_channel_map(channels)


# -- units --------------------------------------------------------------------------


@functools.cache
def _registry() -> Any:
    try:
        import pint
    except ImportError:
        raise DataError(
            "converting units needs pint; install it with: pip install smarttire[units]"
        ) from None
    return pint.UnitRegistry()


def unit_conversion(from_unit: str, to_unit: str, what: str = "a value") -> tuple[float, float]:
    """``(a, b)`` such that a value ``x`` in ``from_unit`` is ``a * x + b`` in ``to_unit``.

    Conversion through pint (affine units such as °F included). A lone ``g`` or
    ``G`` is standard gravity (9.80665 m/s²) when the target is an acceleration,
    as on every accelerometer's data sheet, not gram or gauss.

    Parameters
    ----------
    from_unit, to_unit : str
        Unit texts pint can parse (``"psi"``, ``"m/s^2"``, ``"degC"``).
    what : str
        What is converted, for the error message.

    Raises
    ------
    DataError
        If pint does not know a unit or the two are not of one kind.

    Examples
    --------
    >>> a, b = unit_conversion("g", "m/s^2")
    >>> a, b
    (9.80665, 0.0)
    >>> round(unit_conversion("psi", "kPa")[0], 6)
    6.894757
    """
    if from_unit == to_unit:
        return 1.0, 0.0
    ureg = _registry()
    import pint

    target = _parse(ureg, to_unit, what)
    source = _parse(ureg, from_unit, what)
    acceleration = ureg.parse_units("m/s^2").dimensionality
    if (
        source.dimensionality != target.dimensionality
        and target.dimensionality == acceleration
        and _GRAVITY.search(from_unit)
    ):
        source = _parse(ureg, _GRAVITY.sub("g_0", from_unit), what)
    try:
        one = ureg.Quantity(1.0, source).to(target).magnitude
        zero = ureg.Quantity(0.0, source).to(target).magnitude
    except (pint.DimensionalityError, pint.errors.OffsetUnitCalculusError, KeyError):
        raise DataError(
            f"{what}: cannot convert {from_unit!r} to {to_unit!r} "
            f"({source.dimensionality} is not {target.dimensionality})"
        ) from None
    return float(one - zero), float(zero)


#: Longest unit text read (``"kilogram * meter / second ** 2"`` has 30 characters).
MAX_UNIT_LENGTH = 100
#: Largest magnitude of an exponent in a unit (``s^-4`` in a capacitance).
MAX_UNIT_EXPONENT = 4
#: Deepest nesting of parentheses in a unit.
MAX_UNIT_NESTING = 2
#: What a unit text may hold: names (letters, digits, ``_``, ``°``, ``µ``,
#: ``Ω``, ``%``, superscript powers), blanks, ``*``, ``/``, ``·``, ``^``,
#: ``**``, parentheses, and numbers in exponents.
_UNIT_CHARACTERS = re.compile(r"[\w °%µΩ·*/^().+\-⁰¹²³⁴⁵⁶⁷⁸⁹⁻⁺]*")
#: An exponent: ``**`` or ``^`` and what follows it, or a run of superscripts.
_EXPONENT = re.compile(r"(?:\*\*|\^)\s*(?P<power>[^\s*/^()·]*)|(?P<super>[⁻⁺]?[⁰¹²³⁴⁵⁶⁷⁸⁹]+)")
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)")
_SUPERSCRIPTS = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻⁺", "0123456789-+")


def check_unit_text(unit: str, what: str) -> None:
    """Refuse a unit text that is not a plain product of units with small powers.

    pint parses a unit by evaluating it as an expression with Python numbers,
    so ``"m/s^2 * 10**10**10"`` would compute a number of ten billion digits
    and ``"m/s^2*"`` repeated 20,000 times would exhaust the recursion limit.
    A unit is therefore at most :data:`MAX_UNIT_LENGTH` characters of names,
    ``*``, ``/``, blanks and parentheses (nested at most
    :data:`MAX_UNIT_NESTING` deep), with each exponent a number of magnitude
    at most :data:`MAX_UNIT_EXPONENT`, never itself raised to a power.

    Parameters
    ----------
    unit : str
        The unit text.
    what : str
        Whose unit it is, for the message (``"channels.acc_radial"``).

    Raises
    ------
    DataError
        ``"unit 'm/s^2 ** 99999999' of channels.acc_radial: exponent out of range ..."``.

    Examples
    --------
    >>> check_unit_text("m/s^2", "channels.acc_radial")
    >>> check_unit_text("m/s^2 ** 99999999", "channels.acc_radial")
    Traceback (most recent call last):
    ...
    smarttire.errors.DataError: unit 'm/s^2 ** 99999999' of channels.acc_radial: exponent \
out of range (a unit's powers are numbers from -4 to 4)
    """
    def refuse(why: str) -> DataError:
        return DataError(f"unit {_short_unit(unit)} of {what}: {why}")

    if len(unit) > MAX_UNIT_LENGTH:
        raise refuse(f"longer than {MAX_UNIT_LENGTH} characters")
    if not _UNIT_CHARACTERS.fullmatch(unit):
        bad = next(ch for ch in unit if not _UNIT_CHARACTERS.fullmatch(ch))
        raise refuse(f"{bad!r} is not a character of a unit (names, *, /, ^ and "
                     "parentheses)")
    depth = deepest = 0
    for ch in unit:
        depth += (ch == "(") - (ch == ")")
        deepest = max(deepest, depth)
    if deepest > MAX_UNIT_NESTING:
        raise refuse(f"parentheses nested {deepest} deep (at most {MAX_UNIT_NESTING})")
    exponents = list(_EXPONENT.finditer(unit))
    for match in exponents:
        power = match.group("power")
        power = (match.group("super").translate(_SUPERSCRIPTS) if power is None
                 else power)
        if not _NUMBER.fullmatch(power) or len(power) > 8 \
                or abs(float(power)) > MAX_UNIT_EXPONENT:
            raise refuse(f"exponent out of range (a unit's powers are numbers from "
                         f"-{MAX_UNIT_EXPONENT} to {MAX_UNIT_EXPONENT})")
    for match in exponents:
        rest = unit[match.end():].lstrip()
        if rest.startswith(("**", "^", *"⁰¹²³⁴⁵⁶⁷⁸⁹⁻⁺")):
            raise refuse("a power of a power (write one exponent)")


def _short_unit(unit: str) -> str:
    quoted = repr(unit)
    return quoted if len(quoted) <= 80 else quoted[:79] + "…"


def _parse(ureg: Any, unit: str, what: str) -> Any:
    import pint

    check_unit_text(unit, what)
    try:
        return ureg.parse_units(unit)
    except (pint.UndefinedUnitError, pint.errors.DefinitionSyntaxError, AttributeError,
            TypeError, ValueError, AssertionError, ArithmeticError, RecursionError,
            KeyError, tokenize.TokenError) as exc:
        detail = (f" ({str(exc)[:120]})" if not isinstance(exc, pint.UndefinedUnitError)
                  else "")
        raise DataError(f"{what}: unit {unit!r} is not a unit pint knows{detail}") from None


# -- parsing helpers ------------------------------------------------------------------


def _did_you_mean(name: str, known: Any) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _check_keys(data: Mapping[str, Any], known: set[str], where: str) -> None:
    if not isinstance(data, Mapping):
        raise DataError(f"{where} must be a table")
    for key in data:
        if key not in known:
            raise DataError(
                f"unknown key {key!r} in {where}{_did_you_mean(key, known)}; "
                f"known: {', '.join(sorted(known))}"
            )


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother, _REPR.maxdict, _REPR.maxlist = 2, 40, 40, 3, 3


def _short(value: Any) -> str:
    return _REPR.repr(value)


def _check_name(name: Any, where: str) -> None:
    """A channel's name: non-empty text without control characters or edge blanks."""
    if (not isinstance(name, str) or not name or name != name.strip()
            or len(name) > MAX_NAME or not name.isprintable()):
        raise DataError(f"{where}: a channel name is 1 to {MAX_NAME} printable characters "
                        "without blanks at either end")


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DataError(f"{where} must be a number, not {_short(value)}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number) or abs(number) > BOUND:
        raise DataError(f"{where} must be a finite number of magnitude at most {BOUND:g}, "
                        f"not {_short(value)}")
    return number


def _quantity(value: Any, unit: str, where: str) -> float:
    """A number in ``unit``, from a number (already in ``unit``) or ``{value, unit}``."""
    if isinstance(value, Mapping):
        _check_keys(value, {"value", "unit"}, where)
        if "value" not in value:
            raise DataError(f"{where} needs a 'value'")
        number = _number(value["value"], f"{where}.value")
        given = value.get("unit", unit)
        if not isinstance(given, str):
            raise DataError(f"{where}.unit must be a text, not {given!r}")
        a, b = unit_conversion(given, unit, where)
        return a * number + b
    return _number(value, where)


def _object(data: Any, where: str, units: dict[str, str]) -> dict[str, Any]:
    if not isinstance(data, Mapping):
        raise DataError(f"[{where}] must be a table")
    out: dict[str, Any] = {}
    for key, value in data.items():
        if key in units:
            out[key] = _quantity(value, units[key], f"{where}.{key}")
        elif isinstance(value, Mapping) and set(value) <= {"value", "unit"} and "value" in value:
            raise DataError(
                f"{where}.{key}: smarttire has no unit for {key!r}; give it as a plain value"
            )
        else:
            out[key] = _plain_value(value, f"{where}.{key}")
    return out


def _plain_value(value: Any, where: str, *, item: bool = False) -> Any:
    """A [tire] or [sensor] value: a number, text, boolean, or an array of them."""
    if isinstance(value, list) and not item:
        if len(value) > 1000:
            raise DataError(f"{where} must have at most 1000 items")
        return [_plain_value(v, f"{where}[{i}]", item=True) for i, v in enumerate(value)]
    if isinstance(value, bool):
        return value
    if isinstance(value, int | float):
        return _number(value, where)
    if isinstance(value, str) and len(value) <= 10 * MAX_NAME:
        return value
    raise DataError(f"{where} must be a number, a text, true or false"
                    f"{'' if item else ', or an array of them'}; not {_short(value)}")


def _channel_spec(target: str, entry: Any) -> ChannelSpec:
    where = f"channels.{target}"
    if isinstance(entry, str):
        if not entry or len(entry) > MAX_NAME:
            raise DataError(f"{where} must be the channel's name in the file "
                            f"(1 to {MAX_NAME} characters), not {_short(entry)}")
        return ChannelSpec(entry)
    if not isinstance(entry, Mapping):
        raise DataError(f"{where} must be a channel name or a table with 'source'")
    _check_keys(entry, _CHANNEL_KEYS, where)
    source = entry.get("source")
    if not isinstance(source, str) or not source:
        raise DataError(f"{where} needs a 'source': the channel's name in the file")
    if len(source) > MAX_NAME:
        raise DataError(f"{where}.source must be at most {MAX_NAME} characters")
    unit = entry.get("unit")
    if unit is not None and not isinstance(unit, str):
        raise DataError(f"{where}.unit must be a text, not {unit!r}")
    scale = _number(entry.get("scale", 1.0), f"{where}.scale")
    invert = entry.get("invert", False)
    if not isinstance(invert, bool):
        raise DataError(f"{where}.invert must be true or false, not {invert!r}")
    if invert:
        scale = -scale
    offset = _number(entry.get("offset", 0.0), f"{where}.offset")
    group = entry.get("group")
    if group is not None and (isinstance(group, bool) or not isinstance(group, int | str)):
        raise DataError(f"{where}.group must be a group number or name, not {group!r}")
    if unit is not None and target in CHANNEL_UNITS:
        # Fail on an unknown unit when the map is read, not after reading the data.
        unit_conversion(unit, CHANNEL_UNITS[target], where)
    return ChannelSpec(source, unit, scale, offset, group)
