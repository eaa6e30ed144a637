"""The model file's one schema: every violation is one line naming the key and the range.

The malformed files are the ones a probe found to give a traceback, to be
silently accepted, or to take 8 GB before failing.
"""

from __future__ import annotations

import copy
import inspect
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from smarttire.cli import main
from smarttire.errors import ModelFileError
from smarttire.estimators import base, schema
from smarttire.estimators.model import CalibratedModel


@pytest.fixture(scope="module")
def model_dict(small_model) -> dict[str, Any]:
    return json.loads(json.dumps(small_model.to_dict()))


def test_a_calibrated_model_is_valid_and_round_trips(model_dict, tmp_path: Path) -> None:
    schema.validate(model_dict)
    path = tmp_path / "m.json"
    path.write_text(json.dumps(model_dict))
    assert CalibratedModel.load(path).to_dict()["methods"] == model_dict["methods"]


def test_every_registered_method_has_a_fitted_schema_and_its_options_are_known() -> None:
    for name in base.names():
        assert name in schema.FITTED, f"{name}: add its fitted state to schema.FITTED"
        for option in base.get(name)._param_names():
            assert option in schema.PARAMS, f"{name}.{option}: add it to schema.PARAMS"
    assert set(schema.FITTED) <= set(base.names())


def _set(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def mutate(data: dict[str, Any]) -> None:
        *parents, last = path.split(".")
        node: Any = data
        for part in parents:
            node = node[int(part)] if isinstance(node, list) else node[part]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return mutate


COEF = "methods.deflection_rls.fitted.model"
CASES = [
    # (key path, a value it must not have)
    ("settings", []),
    ("campaign", "abc"),
    ("campaign.range", [1, 2]),
    ("campaign.range.load", [6700.0, 3600.0]),
    ("settings.tracking.load.noise_forgetting", float("nan")),
    ("settings.tracking.load.noise_forgetting", 5),
    ("settings.tracking.load.noise_forgetting", 0),
    ("settings.features.n_points", 0),
    ("settings.features.n_points", "512"),
    ("settings.features.n_points", 10**9),
    ("settings.features.slope_fraction", float("nan")),
    ("settings.tracking.range_margin", float("inf")),
    (f"{COEF}.speed_term", "false"),
    (f"{COEF}.coefficients.p00", 1e308),
    (f"{COEF}.coefficients.p00", None),
    (f"{COEF}.stats", [1, 2]),
    ("methods.ridge_load.fitted.coef.3", float("nan")),
    ("methods.ridge_load.params.alphas", "0.1"),
    ("methods.ridge_load.params.stride", 0),
    ("methods.ridge_load.params.bogus", 1),
    ("methods.ridge_load.quantity", "slip_angle"),
    ("methods.pca_krier2014.fitted.explained_variance", 2.0),
    ("methods.lateral_mlr.fitted.n_fit", -1),
    ("rolling_circumference", -2.0),
    ("chosen.load", "not_a_method"),
    ("chosen.speed", "deflection_rls"),
    ("extra_key", 1),
]


@pytest.mark.parametrize(("where", "value"), CASES)
def test_each_violation_is_one_line_naming_the_key(model_dict, where: str, value: Any) -> None:
    data = copy.deepcopy(model_dict)
    _set(where, value)(data)
    with pytest.raises(ModelFileError) as info:
        CalibratedModel.from_dict(data)
    message = str(info.value)
    assert "\n" not in message
    named = where.rsplit(".", 1)[0] if where.endswith(".3") else where
    assert named.split(".")[-1] in message, message


def test_a_range_is_named_in_the_message(model_dict) -> None:
    data = copy.deepcopy(model_dict)
    data["settings"]["tracking"]["tread_depth"]["noise_forgetting"] = 5
    with pytest.raises(ModelFileError, match=r"settings\.tracking\.tread_depth\."
                                             r"noise_forgetting must be a number in \(0, 1\]"):
        CalibratedModel.from_dict(data)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "model.json"
    path.write_text(text)
    return path


def _info(path: Path) -> Any:
    return CliRunner().invoke(main, ["info", str(path)])


def test_deep_nesting_is_one_line_before_any_parser_recurses(model_dict, tmp_path) -> None:
    data = copy.deepcopy(model_dict)
    text = json.dumps(data)
    text = text.replace('"skipped": {', '"skipped": {"deep": ' + "[" * 100_000 + "]" * 100_000
                        + ", ", 1)
    result = _info(_write(tmp_path, text))
    assert result.exit_code == 1
    assert "nested 100002 deep; at most 32" in result.output
    assert "Traceback" not in result.output and result.exception.__class__ is SystemExit


def test_a_5000_digit_integer_is_refused_by_its_key(model_dict, tmp_path) -> None:
    text = json.dumps(model_dict).replace('"n_drop": 1', '"n_drop": ' + "9" * 5000, 1)
    result = _info(_write(tmp_path, text))
    assert result.exit_code == 1, result.output
    assert "settings.features.n_drop must be an integer from 0 to 8" in result.output


def test_a_file_over_10_mb_is_refused_unread(model_dict, tmp_path) -> None:
    text = json.dumps(model_dict)
    path = _write(tmp_path, text[:-1] + ', "pad": "' + "x" * (11 * 2**20) + '"}')
    result = _info(path)
    assert result.exit_code == 1
    assert "at most 10 MB is read" in result.output


def test_nan_written_in_the_file_is_refused_by_its_key(model_dict, tmp_path) -> None:
    text = json.dumps(model_dict).replace('"slope_fraction": 0.4', '"slope_fraction": NaN', 1)
    result = _info(_write(tmp_path, text))
    assert result.exit_code == 1
    line = result.output.strip()
    assert line.count("\n") == 0
    assert "settings.features.slope_fraction must be a number in (0, 1], not nan" in line


def test_schema_module_sits_on_the_estimators_floor() -> None:
    source = inspect.getsource(schema)
    for upper in ("smarttire.pipeline", "smarttire.streaming", "smarttire.cli"):
        assert upper not in source
