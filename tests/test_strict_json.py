"""JSON written for other programs is strict JSON: no NaN, no Infinity (null instead)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

from smarttire.cli import main
from smarttire.jsonsafe import dumps, json_safe


def strict(text: str) -> Any:
    """``text`` parsed as a strict parser does: NaN, Infinity and -Infinity refused."""
    def refuse(constant: str) -> None:
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


numbers = st.floats(allow_nan=True, allow_infinity=True)
trees = st.recursive(
    st.one_of(numbers, st.integers(), st.text(max_size=5), st.none(), st.booleans()),
    lambda children: st.one_of(st.lists(children, max_size=4),
                               st.dictionaries(st.text(max_size=5), children, max_size=4)),
    max_leaves=20)


def _same(original: Any, parsed: Any) -> bool:
    if isinstance(original, float):
        return parsed is None if not math.isfinite(original) else parsed == original
    if isinstance(original, dict):
        return original.keys() == parsed.keys() and all(
            _same(v, parsed[k]) for k, v in original.items())
    if isinstance(original, list | tuple):
        return len(original) == len(parsed) and all(
            _same(a, b) for a, b in zip(original, parsed, strict=True))
    return bool(original == parsed)


@given(trees)
def test_json_safe_writes_strict_json_with_null_for_non_finite(tree):
    text = dumps(tree)
    assert _same(tree, strict(text))


def test_json_safe_takes_numpy():
    data = {"a": np.float32("nan"), "b": np.array([1.0, np.inf]), "c": np.int64(3),
            "d": (np.float64(2.5), -np.inf)}
    assert json_safe(data) == {"a": None, "b": [1.0, None], "c": 3, "d": [2.5, None]}
    assert strict(dumps(data)) == {"a": None, "b": [1.0, None], "c": 3, "d": [2.5, None]}


def test_info_json_of_a_recording_with_inf(tmp_path):
    from smarttire.io import write
    from smarttire.recording import Recording
    from smarttire.simulate import simulate_drive

    rec = simulate_drive("straight", seed=1, duration=0.5)
    channels = dict(rec.channels)
    speed = channels["speed"].copy()
    speed[5] = np.inf
    channels["speed"] = speed
    path = write(Recording(channels, rec.sample_rate, rec.metadata), tmp_path / "inf.parquet")
    result = CliRunner().invoke(main, ["info", str(path), "--json"])
    assert result.exit_code == 0, result.output
    summary = strict(result.stdout)
    assert summary["ranges"]["speed"]["max"] is None
    assert "Infinity" not in result.stdout


def test_info_json_of_a_model(small_model_file):
    result = CliRunner().invoke(main, ["info", str(small_model_file), "--json"])
    assert result.exit_code == 0, result.output
    assert strict(result.stdout)["chosen"]


def test_evaluate_json_writes_null_for_nan(tmp_path, small_model_file, monkeypatch):
    """The summary's NaN and infinities (a quantity with no error to give) are null."""
    import smarttire.pipeline
    from smarttire.io import write
    from smarttire.simulate import simulate_drive

    real = smarttire.pipeline.evaluate

    def with_nan(*args: Any, **kwargs: Any) -> Any:
        evaluation = real(*args, **kwargs)
        evaluation.summary["load_error_pct"] = math.nan
        evaluation.summary["nested"] = {"convergence": [math.inf, 1.0, -math.inf]}
        return evaluation

    monkeypatch.setattr(smarttire.pipeline, "evaluate", with_nan)
    path = write(simulate_drive("straight", seed=3, duration=2.0), tmp_path / "d.parquet")
    result = CliRunner().invoke(main, ["evaluate", str(path), "-m", str(small_model_file),
                                       "--json"])
    assert result.exit_code == 0, result.output
    summary = strict(result.stdout)
    assert summary["load_error_pct"] is None
    assert summary["nested"] == {"convergence": [None, 1.0, None]}


def test_vehicle_json_writes_null_for_a_height_it_cannot_tell(tmp_path):
    t = np.arange(0.0, 30.0, 0.1)
    args = []
    for wheel in ("fl", "fr", "rl", "rr"):  # no braking: the cg height is not identifiable
        path = tmp_path / f"{wheel}.parquet"
        pd.DataFrame({"revolution": np.arange(t.size), "time": t, "load": 4000.0,
                      "speed": 25.0, "flags": ""}).to_parquet(path)
        args += [f"--{wheel}", str(path)]
    result = CliRunner().invoke(main, ["vehicle", *args, "--wheelbase", "2.7", "--track",
                                       "1.6", "--json"])
    assert result.exit_code == 0, result.output
    estimate = strict(result.stdout)
    assert estimate["h_cg"] is None and estimate["h_cg_std"] is None
    assert estimate["mass"] > 0


def test_the_batch_journal_is_strict_json(tmp_path):
    from smarttire.batch import JOURNAL_NAME, Journal

    model = tmp_path / "model.json"
    model.write_text("{}")
    recording = tmp_path / "r.parquet"
    recording.write_bytes(b"x")
    journal = Journal(tmp_path / JOURNAL_NAME, model, None)
    journal.start(keep=False)
    journal.add({"file": str(recording), "status": "ok", "error": "", "table": "t.parquet",
                 "n_revolutions": 0, "n_flagged": 0, "duration": math.nan,
                 "load_mean": math.inf, "slip_angle_mean": -math.inf, "seconds": 0.5})
    (line,) = (tmp_path / JOURNAL_NAME).read_text().splitlines()
    row = strict(line)["row"]
    assert row["duration"] is None and row["load_mean"] is None
    assert row["slip_angle_mean"] is None and row["seconds"] == 0.5


def test_a_stream_line_is_strict_json():
    from smarttire.streaming import json_line

    line = json_line({"revolution": 3, "load": math.nan, "speed": math.inf, "flags": ""})
    assert strict(line) == {"revolution": 3, "load": None, "speed": None, "flags": ""}


def test_the_docs_say_what_null_means():
    text = (Path(__file__).resolve().parents[1] / "docs" / "reference" / "cli.rst").read_text(
        encoding="utf-8")
    assert "``null``" in text and "NaN" in text
