"""Units of a channel map (and of a file's channels) are parsed as units, never
evaluated as Python arithmetic: a text that would hang or crash pint is refused
in one line naming the map and the channel."""

from __future__ import annotations

import json
import subprocess
import sys

import pint
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.cli import main
from smarttire.errors import DataError
from smarttire.io import channel_map, write
from smarttire.io.channel_map import load_channel_map, unit_conversion


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    from smarttire.simulate import simulate_drive

    path = tmp_path_factory.mktemp("units") / "rec.parquet"
    write(simulate_drive("straight", seed=2, duration=0.5), path)
    return path


def _map(tmp_path, unit: str):
    path = tmp_path / "it.toml"
    text = f'[channels.acc_radial]\nsource = "acc_radial"\nunit = {json.dumps(unit)}\n'
    path.write_text(text, encoding="utf-8")
    return path


#: unit text -> what the one line says about it
REFUSED = {
    "m/s^2 * 10**10**10": "exponent out of range",
    "m/s^2 ** 99999999": "exponent out of range",
    "m/s^2 ^ 5": "exponent out of range",
    "10⁹⁹⁹⁹⁹⁹⁹⁹": "exponent out of range",
    "m/s^(2)": "exponent out of range",
    "m/s^2 ** 2 ** 2": "a power of a power",
    "(((((m)))))/s^2": "parentheses nested 5 deep",
    "(" * 5000 + "m" + ")" * 5000: "longer than 100 characters",
    "m/s^2*" * 20000: "longer than 100 characters",
    "m/s^2; import os": "';' is not a character of a unit",
}


@pytest.mark.parametrize("unit", sorted(REFUSED))
def test_a_unit_that_pint_would_evaluate_is_refused_in_one_line(tmp_path, recording, unit):
    cmap = _map(tmp_path, unit)
    res = CliRunner().invoke(main, ["info", str(recording), "--channels", str(cmap)])
    assert res.exit_code == 1, res.output[:500]
    assert res.output.count("\n") == 1 and len(res.output) < 400, res.output[:500]
    assert res.output.startswith(f"smarttire: error: {cmap}: unit '"), res.output
    assert f" of channels.acc_radial: {REFUSED[unit]}" in res.output, res.output


def test_ten_to_the_ten_to_the_ten_does_not_hang(tmp_path, recording):
    # In a subprocess with a timeout, so that a regression fails instead of hanging.
    cmap = _map(tmp_path, "m/s^2 * 10**10**10")
    done = subprocess.run([sys.executable, "-m", "smarttire", "info", str(recording),
                           "--channels", str(cmap)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 1
    assert done.stderr == (f"smarttire: error: {cmap}: unit 'm/s^2 * 10**10**10' of "
                           "channels.acc_radial: exponent out of range (a unit's powers are "
                           "numbers from -4 to 4)\n")
    assert channel_map.MAX_UNIT_EXPONENT == 4


@pytest.mark.parametrize(("unit", "factor"), [
    ("g", 9.80665), ("m/s^2", 1.0), ("m/s²", 1.0), ("m*s^-2", 1.0), ("m s^-2", 1.0),
    ("mm/s**2", 1e-3), ("(m/s^2)", 1.0), ("ft/s^2", 0.3048), ("µm/s^2", 1e-6),
    ("m/s^2.0", 1.0), ("km/h/s", 1 / 3.6), ("G", 9.80665),
])
def test_ordinary_units_still_convert(unit, factor):
    a, b = unit_conversion(unit, "m/s^2", "channels.acc_radial")
    assert a == pytest.approx(factor) and b == 0.0


def test_a_unit_with_a_scale_factor_is_still_refused_as_before():
    # pint's parse_units takes no numbers: the scale goes in `scale`.
    for unit in ("g/1000", "0.01 m/s^2", "m/s^2 * 10"):
        with pytest.raises(DataError, match="cannot have a scaling factor"):
            unit_conversion(unit, "m/s^2", "channels.acc_radial")


def test_affine_and_other_kinds_still_convert():
    a, b = unit_conversion("degF", "degC", "channels.temperature")
    assert (a, b) == pytest.approx((5 / 9, -160 / 9))
    assert unit_conversion("psi", "kPa")[0] == pytest.approx(6.894757, rel=1e-6)
    assert unit_conversion("lbf", "N")[0] == pytest.approx(4.448222, rel=1e-6)


def test_a_units_in_the_constants_table_is_checked_too(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[constants]\npressure = { value = 2.2, unit = "bar ** 99999999" }\n')
    with pytest.raises(DataError, match=r"unit 'bar \*\* 99999999' of constants.pressure: "
                       "exponent out of range"):
        load_channel_map(path)


def test_a_files_declared_unit_is_checked_too(tmp_path):
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    from smarttire.io import read

    n = 1000
    unit = {b"unit": b"m/s^2 * 10**10**10"}
    schema = pa.schema([pa.field("time", pa.float64()),
                        pa.field("acc_radial", pa.float64(), metadata=unit),
                        pa.field("acc_tangential", pa.float64())])
    path = tmp_path / "declared.parquet"
    pq.write_table(pa.table([np.arange(n) / 1e3, np.ones(n), np.zeros(n)], schema=schema), path)
    with pytest.raises(DataError, match="exponent out of range"):
        read(path)


_NAMES = st.sampled_from(["m", "s", "g", "N", "kPa", "psi", "rad", "deg", "mm", "ms", "lbf",
                          "kg", "degC", "Hz", "km", "h", "min"])
_POWERS = st.sampled_from(["", "^2", "**-1", "^3", " ** 2", "²", "³", "^-4", "^0.5"])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(_NAMES, _POWERS, st.sampled_from(["*", "/", " "])),
                min_size=1, max_size=5))
def test_products_of_units_parse_as_pint_parses_them(terms):
    text = "".join(name + power + op for name, power, op in terms)[:-1].strip()
    if len(text) > 100:
        return
    channel_map.check_unit_text(text, "a unit")  # a product of units with small powers passes
    from smarttire.io.channel_map import _parse, _registry

    ureg = _registry()
    try:
        expected = ureg.parse_units(text)
    except (pint.errors.PintError, ValueError):
        return
    assert _parse(ureg, text, "a unit") == expected


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="m/s^*()0123456789 .-²⁹g", max_size=60))
def test_any_unit_text_is_a_unit_or_one_data_error(text):
    try:
        unit_conversion(text or "m", "m/s^2", "channels.acc_radial")
    except DataError as exc:
        assert len(str(exc)) < 400
