"""smarttire.flags: the one list of flags, and the old names still importable."""

from __future__ import annotations

from smarttire import flags


def test_every_flag_constant_is_listed_once() -> None:
    constants = {v for k, v in vars(flags).items() if k.startswith("FLAG_")}
    names = [flag.name for flag in flags.FLAGS]
    assert sorted(names) == sorted(constants)
    assert len(set(names)) == len(names)
    for flag in flags.FLAGS:
        assert flag.written.startswith(flag.name) and flag.meaning
        assert flag.by in ("front end", "runner")


def test_bad_revolution_sets() -> None:
    assert set(flags.UNSOUND_FLAGS) < set(flags.FAULT_FLAGS)
    assert {f.name for f in flags.FLAGS if f.by == "front end"} == set(flags.FAULT_FLAGS)


def test_old_homes_re_export_the_same_names() -> None:
    from smarttire import features
    from smarttire.estimators import runner

    for name in ("FLAG_GAP", "FLAG_NAN", "FLAG_SATURATION", "FLAG_SPIKE", "FLAG_NO_EDGES",
                 "FLAG_PERIOD", "UNSOUND_FLAGS", "FAULT_FLAGS"):
        assert getattr(features, name) == getattr(flags, name)
    for name in ("FLAG_OUTLIER", "FLAG_OUT_OF_RANGE", "FLAG_FALLBACK", "FLAG_NO_PRESSURE"):
        assert getattr(runner, name) == getattr(flags, name)


def test_the_packet_carries_every_sensor_fault_on_every_axis() -> None:
    from smarttire.packet import FLAG_BITS

    expected = {*flags.UNSOUND_FLAGS,
                *(f"{name}_{axis}" for name in (flags.FLAG_NAN, flags.FLAG_SATURATION,
                                                 flags.FLAG_SPIKE) for axis in flags.AXES)}
    assert set(FLAG_BITS) == expected
