"""Channel maps: names, every unit conversion of the issue (via pint), sign flips,
constants, and the errors for what is wrong in a map or missing in a file."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import smarttire
from smarttire import DataError
from smarttire.io.channel_map import ChannelMap, load_channel_map, unit_conversion

EXAMPLE = Path(__file__).parents[2] / "examples" / "channel_maps" / "vehicle_logger.toml"

MAP = """
sample_rate = 1000.0

[channels.time]
source = "Time_ms"
unit = "ms"

[channels.acc_radial]
source = "AccZ"
unit = "g"
invert = true

[channels.acc_tangential]
source = "AccX"
unit = "g"
scale = 2.0
offset = 0.5

[channels.acc_lateral]
source = "AccY"
unit = "G"

[channels.pressure]
source = "P"
unit = "psi"

[channels.load]
source = "Fz"
unit = "lbf"

[channels.slip_angle]
source = "SA"
unit = "rad"

[channels.tread_depth]
source = "Tread"
unit = "in"

[channels.temperature]
source = "T"
unit = "degF"

[channels.speed]
source = "V"
unit = "km/h"

[constants]

[tire]
size = "225/60R16"
outer_radius = { value = 13.3, unit = "in" }
"""


def _logger_csv(path: Path, n: int = 50) -> pd.DataFrame:
    rng = np.random.default_rng(1)
    df = pd.DataFrame({
        "Time_ms": np.arange(n) * 1.0,
        "AccZ": rng.normal(50, 5, n),
        "AccX": rng.normal(0, 5, n),
        "AccY": rng.normal(0, 1, n),
        "P": np.full(n, 32.0),
        "Fz": rng.uniform(800, 1500, n),
        "SA": rng.normal(0, 0.02, n),
        "Tread": np.full(n, 0.3),
        "T": np.full(n, 77.0),
        "V": np.full(n, 90.0),
        "Unused": np.zeros(n),
    })
    df.to_csv(path, index=False)  # written by pandas, not by smarttire
    return df


def test_every_unit_conversion(tmp_path: Path) -> None:
    raw = _logger_csv(tmp_path / "run.csv")
    (tmp_path / "map.toml").write_text(MAP)
    rec = smarttire.read(tmp_path / "run.csv", channels=tmp_path / "map.toml")
    g = 9.80665
    np.testing.assert_allclose(rec.time, raw["Time_ms"] / 1000.0, rtol=1e-15)
    np.testing.assert_allclose(rec.acc_radial, -raw["AccZ"] * g, rtol=1e-15)
    np.testing.assert_allclose(rec.acc_tangential, (2.0 * raw["AccX"] + 0.5) * g, rtol=1e-15)
    np.testing.assert_allclose(rec["acc_lateral"], raw["AccY"] * g, rtol=1e-15)
    np.testing.assert_allclose(rec["pressure"], raw["P"] * 6.894757293168361, rtol=1e-12)
    np.testing.assert_allclose(rec["load"], raw["Fz"] * 4.4482216152605, rtol=1e-12)
    np.testing.assert_allclose(rec["slip_angle"], np.degrees(raw["SA"]), rtol=1e-12)
    np.testing.assert_allclose(rec["tread_depth"], raw["Tread"] * 25.4, rtol=1e-12)
    np.testing.assert_allclose(rec["temperature"], 25.0, rtol=1e-12)
    np.testing.assert_allclose(rec["speed"], 25.0, rtol=1e-12)
    assert "Unused" not in rec
    assert rec.sample_rate == 1000.0
    assert rec.metadata["tire"] == {"size": "225/60R16", "outer_radius": pytest.approx(0.33782)}
    assert "channel map map.toml: time ← Time_ms [ms → s]" in rec.history[-1]
    assert "acc_radial ← AccZ [g → m/s^2, ×-1]" in rec.history[-1]


def test_invert_is_scale_minus_one() -> None:
    a = ChannelMap.from_dict({"channels": {"acc_radial": {"source": "z", "invert": True}}})
    b = ChannelMap.from_dict({"channels": {"acc_radial": {"source": "z", "scale": -1}}})
    assert a.channels == b.channels


def test_constants_with_units_and_keep_unmapped(tmp_path: Path) -> None:
    raw = _logger_csv(tmp_path / "run.csv")
    cmap = ChannelMap.from_dict({
        "keep_unmapped": True,
        "channels": {"time": {"source": "Time_ms", "unit": "ms"},
                     "acc_radial": "AccZ", "acc_tangential": "AccX"},
        "constants": {"pressure": {"value": 2.2, "unit": "bar"}, "tread_depth": 7.0},
        "sensor": {"range": {"value": 1961.33, "unit": "m/s^2"}},
    })
    rec = smarttire.read(tmp_path / "run.csv", channels=cmap)
    assert rec.constant("pressure") == pytest.approx(220.0)
    assert rec.constant("tread_depth") == 7.0
    assert rec.metadata["sensor"]["range"] == pytest.approx(200.0)  # in g
    np.testing.assert_array_equal(rec["Unused"], raw["Unused"])
    np.testing.assert_array_equal(rec.acc_radial, raw["AccZ"])  # no unit: the contract's


def test_example_map_parses() -> None:
    cmap = load_channel_map(EXAMPLE)
    assert cmap.channels["acc_radial"].scale == -1.0
    assert cmap.constants["pressure"] == pytest.approx(32 * 6.894757293168361)
    assert cmap.tire["outer_radius"] == pytest.approx(13.3 * 0.0254)


def test_map_channel_missing_from_file_lists_what_it_has(tmp_path: Path) -> None:
    _logger_csv(tmp_path / "run.csv")
    (tmp_path / "map.toml").write_text('[channels]\nacc_radial = "AccZZ"\n')
    with pytest.raises(DataError) as info:
        smarttire.read(tmp_path / "run.csv", channels=tmp_path / "map.toml")
    message = str(info.value)
    assert message.startswith(str(tmp_path / "run.csv"))
    assert "'AccZZ' is not in the file (did you mean 'AccZ'?)" in message
    assert "the file has: Time_ms, AccZ, AccX" in message


def test_unit_pint_does_not_know(tmp_path: Path) -> None:
    (tmp_path / "map.toml").write_text('[channels.acc_radial]\nsource = "AccZ"\nunit = "gee"\n')
    with pytest.raises(DataError, match=r"map\.toml: channels\.acc_radial: unit 'gee' is not a "
                                        "unit pint knows"):
        load_channel_map(tmp_path / "map.toml")


def test_unit_of_the_wrong_kind(tmp_path: Path) -> None:
    with pytest.raises(DataError, match=r"cannot convert 'psi' to 'm/s\^2'"):
        ChannelMap.from_dict({"channels": {"acc_radial": {"source": "z", "unit": "psi"}}})


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[channel.acc_radial]\nsource = "z"\n', "unknown key 'channel' in the channel map "
                                                 r"\(did you mean 'channels'\?\)"),
        ('[channels.acc_radial]\nsorce = "z"\n', "unknown key 'sorce' in channels.acc_radial"),
        ("[channels.acc_radial]\nunit = 'g'\n", "channels.acc_radial needs a 'source'"),
        ("[constants]\npresure = 220\n", "unknown constant 'presure'"),
        ("[channels.acc_radial\n", "not valid TOML"),
        ('[channels.acc_radial]\nsource = "z"\ninvert = "yes"\n', "invert must be true or false"),
    ],
)
def test_bad_maps(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "map.toml").write_text(text)
    with pytest.raises(DataError, match=message) as info:
        load_channel_map(tmp_path / "map.toml")
    assert info.value.source == str(tmp_path / "map.toml")


def test_unit_conversion_affine_and_gravity() -> None:
    a, b = unit_conversion("degF", "degC")
    assert a * 212.0 + b == pytest.approx(100.0)
    assert unit_conversion("g", "m/s^2") == (9.80665, 0.0)
    assert unit_conversion("mm", "mm") == (1.0, 0.0)
    assert unit_conversion("rad", "deg")[0] == pytest.approx(180 / math.pi)


# -- a channel map is untrusted input ------------------------------------------------


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("x = " + "{a = " * 5000 + "1" + "}" * 5000, "nested 5000 deep; at most 8"),
        ("[tire]\nx = " + "[" * 5000 + "]" * 5000, "nested 5000 deep; at most 8"),
        ("[tire]\n" + ".".join(["a"] * 5000) + " = 1", "nested more than 8 levels deep"),
        ('[channels]\n"" = "AccZ"\n', r"\[channels\] names '': a channel name is 1 to 200"),
        ('[channels]\n" acc_radial" = "AccZ"\n', "without blanks at either end"),
        ('[channels]\nacc_radial = ""\n', "must be the channel's name in the file"),
        ('[channels.acc_radial]\nsource = "z"\nscale = 1e300\n',
         r"channels\.acc_radial\.scale must be a finite number of magnitude at most 1e\+12"),
        ('[channels.acc_radial]\nsource = "z"\noffset = nan\n', "offset must be a finite"),
        ("sample_rate = inf\n", "sample_rate must be a finite number"),
        ('[tire]\nsize = "x"\n[tire.deep]\na = 1\n', r"tire\.deep must be a number, a text"),
    ],
)
def test_untrusted_maps_are_one_line_errors(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "map.toml").write_text(text)
    with pytest.raises(DataError, match=message) as info:
        load_channel_map(tmp_path / "map.toml")
    assert "\n" not in str(info.value)


def test_a_map_over_10_mb_is_refused_unread(tmp_path: Path) -> None:
    (tmp_path / "map.toml").write_text('description = "' + "x" * (11 * 2**20) + '"\n')
    with pytest.raises(DataError, match="at most 10 MB is read"):
        load_channel_map(tmp_path / "map.toml")
