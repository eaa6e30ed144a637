"""One table of the settings' ranges: the settings classes and the model file's
schema accept the same values and say the same about the others."""

from __future__ import annotations

import math

import pytest

from smarttire.errors import ModelFileError
from smarttire.estimators.schema import FeaturesSchema, WindowSchema
from smarttire.features import FeatureSettings, WindowSettings
from smarttire.ranges import FEATURE_LIMITS, WINDOW_LIMITS, Limits

CASES = [
    (FeatureSettings, FeaturesSchema, FEATURE_LIMITS),
    (WindowSettings, WindowSchema, WINDOW_LIMITS),
]
VALUES = [-1, 0, 1, 8, 9, 63, 64, 512, 65536, 65537, 0.0, 1e-9, 0.25, 0.5, 0.5000001, 1.0,
          1.5, math.nan, math.inf, True, False, "1", None]


@pytest.mark.parametrize(("settings", "schema", "limits"), CASES)
def test_every_setting_has_its_limits(settings, schema, limits) -> None:
    assert set(settings().to_dict()) == set(limits) == set(schema.model_fields)
    # a key a file from before lacks reads as its old behaviour: the schema's
    # default and from_dict's are that, a new object's is the new one
    old = {"anti_alias": 0} if settings is FeatureSettings else {}
    assert schema().model_dump() == {**settings().to_dict(), **old}
    assert settings.from_dict({}).to_dict() == {**settings().to_dict(), **old}


@pytest.mark.parametrize(("settings", "schema", "limits"), CASES)
@pytest.mark.parametrize("value", VALUES, ids=repr)
def test_the_class_and_the_schema_agree(settings, schema, limits, value) -> None:
    from pydantic import ValidationError

    from smarttire.estimators.schema import _first

    for key, limit in limits.items():
        try:
            schema.model_validate({key: value})
            schema_says = None
        except ValidationError as exc:
            schema_says = _first(exc)[0]
        try:
            settings.from_dict({key: value})
            class_says = None
        except ValueError as exc:
            class_says = str(exc)
        assert (schema_says is None) == (class_says is None) == limit.allows(value)
        if class_says is not None:
            assert schema_says == class_says == f"{key} must be {limit.text}, not {value!r}"


def test_the_message_names_the_range() -> None:
    assert Limits(0, 8, integer=True).text == "an integer from 0 to 8"
    assert Limits(0.0, 1.0).text == "a number in [0, 1]"
    with pytest.raises(ValueError, match=r"^n_drop must be an integer from 0 to 8, not 99$"):
        FeatureSettings.from_dict({"n_drop": 99})
    with pytest.raises(ModelFileError, match=r"settings\.features\.n_drop must be an integer "
                                             r"from 0 to 8, not 99"):
        from smarttire.estimators.schema import validate

        validate({"format": "smarttire-model", "version": 2,
                  "settings": {"features": {"n_drop": 99}}})


@pytest.mark.parametrize("value", [v for v in VALUES if not isinstance(v, str | None)],
                         ids=repr)
def test_the_tracker_and_its_schema_agree(value) -> None:
    """Within the file's bound, the tracker settings and the schema accept the same
    numbers; inf (no gate, no CUSUM) is the class's, null its spelling in a file."""
    from pydantic import ValidationError

    from smarttire.estimators.schema import BOUND, TrackerSchema
    from smarttire.estimators.tracking import TrackerSettings
    from smarttire.ranges import TRACKER_LIMITS

    for key, limit in TRACKER_LIMITS.items():
        data = {"process_noise": 1.0, key: value}
        try:
            TrackerSettings(**data)
            class_says = None
        except ValueError as exc:
            class_says = str(exc)
        try:
            TrackerSchema.model_validate(data)
            schema_ok = True
        except ValidationError:
            schema_ok = False
        assert (class_says is None) == limit.allows(value), key
        if isinstance(value, bool) or math.isnan(value) or not math.isinf(value):
            assert schema_ok == (class_says is None) == limit.bounded(BOUND).allows(value), key
        else:
            assert not schema_ok
        if class_says is not None and not isinstance(value, bool) and not math.isnan(value):
            assert class_says == f"{key} must be {limit.text}, not {float(value)}"
