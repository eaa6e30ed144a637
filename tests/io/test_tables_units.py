"""Per-revolution tables carry each column's unit and meaning."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner

from smarttire.cli import main
from smarttire.errors import DataError
from smarttire.estimators.runner import ESTIMATE_COLUMNS, EXTRA_COLUMNS
from smarttire.io.tables import TABLE_COLUMNS, is_table_sidecar, read_table, write_table


def test_every_column_of_the_table_is_described():
    assert set(TABLE_COLUMNS) == set(ESTIMATE_COLUMNS) | set(EXTRA_COLUMNS)
    for name in ("contact_length", "radial_deflection"):
        assert TABLE_COLUMNS[name][0] == "m"
    assert TABLE_COLUMNS["tread_depth"][0] == "mm"
    assert TABLE_COLUMNS["slip_angle"][0] == "deg"


def test_parquet_fields_carry_unit_and_description(tmp_path):
    table = pd.DataFrame({"revolution": [0, 1], "time": [0.1, 0.2], "load": [5000.0, 5010.0],
                          "true_load": [5001.0, 5002.0], "flags": ["", "gap"],
                          "other": [1.0, np.nan]})
    path = write_table(table, tmp_path / "t.parquet")
    schema = pq.read_schema(path)
    assert schema.field("load").metadata[b"unit"] == b"N"
    assert b"quasi-static" in schema.field("load").metadata[b"description"]
    assert schema.field("true_load").metadata[b"unit"] == b"N"
    assert schema.field("other").metadata is None or b"unit" not in schema.field("other").metadata
    back = read_table(path)
    pd.testing.assert_frame_equal(back, table)


def test_mdf4_table_has_units_and_comments_on_the_revolutions_time(tmp_path):
    import asammdf

    table = pd.DataFrame({"revolution": [0, 1, 2], "time": [0.1, 0.2, 0.3],
                          "load": [5000.0, 5010.0, np.nan], "flags": ["", "gap", ""],
                          "tread_depth": [5.0, 5.1, 5.2]})
    path = write_table(table, tmp_path / "t.mf4")
    mdf = asammdf.MDF(str(path))
    try:
        load = mdf.get("load")
        assert load.unit == "N" and "quasi-static" in load.comment
        np.testing.assert_allclose(load.timestamps, [0.1, 0.2, 0.3])
        assert mdf.get("tread_depth").unit == "mm"
    finally:
        mdf.close()
    back = read_table(path)
    assert list(back["flags"]) == ["", "gap", ""]
    np.testing.assert_allclose(back["load"], table["load"])
    np.testing.assert_allclose(back["time"], table["time"])


def small_table() -> pd.DataFrame:
    return pd.DataFrame({"revolution": [0, 1], "time": [0.1, 0.2],
                         "contact_length": [0.12, 0.121], "tread_depth": [7.9, np.nan],
                         "true_load": [5000.0, 5001.0], "flags": ["", "gap"],
                         "other": [1.0, 2.0]})


def test_csv_table_has_a_sidecar_with_every_columns_unit(tmp_path):
    table = small_table()
    path = write_table(table, tmp_path / "t.csv")
    meta = json.loads((tmp_path / "t.json").read_text())
    assert meta["format"] == "smarttire-table" and meta["n_revolutions"] == 2
    assert list(meta["columns"]) == list(table.columns)  # in the table's order
    for name in table.columns:  # the same source as the Parquet field metadata
        if name in TABLE_COLUMNS:
            unit, description = TABLE_COLUMNS[name]
            assert meta["columns"][name] == {"unit": unit, "description": description}
    assert meta["columns"]["contact_length"]["unit"] == "m"
    assert meta["columns"]["tread_depth"]["unit"] == "mm"
    assert meta["columns"]["true_load"]["unit"] == "N"
    assert meta["columns"]["other"] == {"unit": "", "description": ""}
    assert is_table_sidecar(tmp_path / "t.json")
    pd.testing.assert_frame_equal(read_table(path), table, check_dtype=False)  # 5000 -> int
    write_table(table.iloc[:1], path)  # a table's own sidecar is replaced with it
    assert json.loads((tmp_path / "t.json").read_text())["n_revolutions"] == 1


@pytest.mark.parametrize("foreign", ['{"format": "smarttire-model", "version": 2}',
                                     '{"format": "smarttire-recording", "version": 1}',
                                     '{"anything": 1}', "not json"])
def test_csv_table_refuses_a_foreign_sidecar_unless_forced(tmp_path, foreign):
    sidecar = tmp_path / "t.json"
    sidecar.write_text(foreign)
    with pytest.raises(DataError, match=r"t\.json: exists and is .*--force"):
        write_table(small_table(), tmp_path / "t.csv")
    assert sidecar.read_text() == foreign and not (tmp_path / "t.csv").exists()
    write_table(small_table(), tmp_path / "t.csv", force=True)
    assert is_table_sidecar(sidecar)


def test_estimate_to_csv_writes_the_sidecar_and_keeps_a_model_beside_it(
        tmp_path, small_model_file):
    from smarttire.io import write
    from smarttire.simulate import simulate_drive

    drive = tmp_path / "drive.parquet"
    write(simulate_drive("straight", seed=3, duration=2.0), drive)
    model = tmp_path / "m.json"
    model.write_text(small_model_file.read_text())
    runner = CliRunner()
    res = runner.invoke(main, ["estimate", str(drive), "-m", str(model), "-o",
                               str(tmp_path / "m.csv")])
    assert res.exit_code == 1, res.output  # m.json is the model: an input
    assert "m.json" in res.output and res.output.count("\n") == 1
    assert json.loads(model.read_text())["format"] == "smarttire-model"
    res = runner.invoke(main, ["estimate", str(drive), "-m", str(model), "-o",
                               str(tmp_path / "table.csv")])
    assert res.exit_code == 0, res.output
    meta = json.loads((tmp_path / "table.json").read_text())
    assert meta["columns"]["load"]["unit"] == "N"
    # a model is not written over a table's sidecar
    res = runner.invoke(main, ["calibrate", str(tmp_path / "nowhere"), "-o",
                               str(tmp_path / "table.json")])
    assert res.exit_code == 1 and "table.json" in res.output, res.output
    assert is_table_sidecar(tmp_path / "table.json")
