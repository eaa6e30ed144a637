"""`estimate --attach`: the estimates written into a copy of the source MDF 4."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from smarttire.cli import main
from smarttire.io import read, write
from smarttire.io.tables import ATTACH_PREFIX, read_table
from smarttire.simulate import simulate_drive


@pytest.fixture(scope="module")
def drives(tmp_path_factory):
    folder = tmp_path_factory.mktemp("attach")
    rec = simulate_drive("straight", seed=5, duration=2.0)
    write(rec, folder / "drive.mf4")
    write(rec, folder / "drive.parquet")
    return folder


def test_attach_copies_the_source_and_adds_the_estimates(tmp_path, drives, small_model_file):
    import asammdf

    source = drives / "drive.mf4"
    before = source.read_bytes()
    runner = CliRunner()
    copy, table = tmp_path / "copy.mf4", tmp_path / "t.parquet"
    for args in (["-o", str(copy), "--attach"], ["-o", str(table)]):
        res = runner.invoke(main, ["estimate", str(source), "-m", str(small_model_file),
                                   *args])
        assert res.exit_code == 0, res.output
    assert source.read_bytes() == before
    original, attached = read(source), read(copy)  # the recording reads as it was
    assert attached.channel_names == original.channel_names
    for name in original.channel_names:
        np.testing.assert_array_equal(attached[name], original[name])
    expected = read_table(table)
    mdf = asammdf.MDF(str(copy))
    try:
        load = mdf.get(f"{ATTACH_PREFIX}load")
        assert load.unit == "N" and "quasi-static" in load.comment
        np.testing.assert_allclose(load.timestamps, expected["time"])  # the source's time
        np.testing.assert_allclose(load.samples, expected["load"])
        assert mdf.get(f"{ATTACH_PREFIX}tread_depth").unit == "mm"
        flags = [v.decode() for v in mdf.get(f"{ATTACH_PREFIX}flags").samples]
        assert flags == list(expected["flags"])
        assert mdf.get("acc_radial").samples.size == original.n_samples  # the raw signal
    finally:
        mdf.close()


@pytest.mark.parametrize(("source", "output", "message"), [
    ("drive.parquet", "copy.mf4", "drive.parquet: --attach writes the estimates into a copy "
                                  "of an MDF 4 recording"),
    ("drive.mf4", "copy.csv", "copy.csv: with --attach the output is the copy"),
])
def test_attach_refuses_what_is_not_mdf(tmp_path, drives, small_model_file, source, output,
                                        message):
    res = CliRunner().invoke(main, ["estimate", str(drives / source), "-m",
                                    str(small_model_file), "-o", str(tmp_path / output),
                                    "--attach"])
    assert res.exit_code == 1
    assert res.output.startswith("smarttire: error: ") and message in res.output
    assert res.output.count("\n") == 1
    assert not (tmp_path / output).exists()


def test_attach_never_replaces_the_source(drives, small_model_file):
    source = drives / "drive.mf4"
    before = source.read_bytes()
    res = CliRunner().invoke(main, ["estimate", str(source), "-m", str(small_model_file),
                                    "-o", str(source), "--attach"])
    assert res.exit_code == 1 and "drive.mf4" in res.output, res.output
    assert source.read_bytes() == before
