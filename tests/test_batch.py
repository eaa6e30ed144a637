"""smarttire batch: many recordings, one model, local processes or a Dask cluster."""

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from smarttire.batch import run_batch
from smarttire.cli import main
from smarttire.io import read, write
from smarttire.pipeline import estimate
from smarttire.recording import Recording
from smarttire.simulate import simulate_drive


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fleet")
    write(simulate_drive("straight", seed=51, duration=3.0), folder / "car1.parquet")
    write(simulate_drive("load-steps", seed=52, duration=3.0), folder / "car2.csv")
    rec = simulate_drive("straight", seed=53, duration=2.0)
    no_pressure = {k: v for k, v in rec.channels.items() if k != "pressure"}
    meta = {k: v for k, v in rec.metadata.items() if k != "pressure"}
    write(Recording(no_pressure, rec.sample_rate, meta), folder / "car3.parquet")
    return folder


def _check(result, fleet, model):
    index = result.index
    assert list(index["file"]) == [str(fleet / n) for n in
                                   ("car1.parquet", "car2.csv", "car3.parquet")]
    assert list(index["status"]) == ["ok", "ok", "error"]
    assert "pressure" in index["error"].iloc[2]
    for name in ("car1.parquet", "car2.csv"):
        row = index[index["file"] == str(fleet / name)].iloc[0]
        table = pd.read_parquet(row["table"])
        expected = estimate(read(fleet / name), model).table
        pd.testing.assert_frame_equal(table, expected, check_exact=False, rtol=1e-9)
        assert row["n_revolutions"] == len(expected)
    combined = pd.read_parquet(result.outdir / "revolutions.parquet")
    assert len(combined) == result.n_revolutions == index["n_revolutions"].sum()
    assert set(combined["file"]) == {str(fleet / "car1.parquet"), str(fleet / "car2.csv")}
    assert (result.outdir / "batch.csv").exists()


def test_local_processes(fleet, small_model, small_model_file, tmp_path):
    result = run_batch([fleet], small_model_file, tmp_path / "out", workers=2)
    _check(result, fleet, small_model)
    assert len(result.failed) == 1


def test_in_this_process_gives_the_same(fleet, small_model, small_model_file, tmp_path):
    result = run_batch([fleet], small_model_file, tmp_path / "out", workers=1)
    _check(result, fleet, small_model)


def test_on_a_dask_cluster(fleet, small_model, small_model_file, tmp_path):
    import dask.distributed as distributed
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        result = run_batch([fleet], small_model_file, tmp_path / "out",
                           scheduler=cluster.scheduler_address)
    _check(result, fleet, small_model)


def test_cli_lists_the_failed_recording_and_exits_1(fleet, small_model_file, tmp_path):
    result = CliRunner().invoke(main, ["batch", str(fleet), "-m", str(small_model_file),
                                       "-o", str(tmp_path / "out"), "--workers", "1"])
    assert result.exit_code == 1
    assert "2 of 3 recordings" in result.output
    assert "car3.parquet" in result.output and "pressure" in result.output
    assert np.isfinite(pd.read_csv(tmp_path / "out" / "batch.csv")["load_mean"].iloc[0])


def test_an_unreachable_scheduler_is_a_clear_error(fleet, small_model_file, tmp_path,
                                                    monkeypatch):
    monkeypatch.setattr("smarttire.batch.CONNECT_TIMEOUT", 1)
    result = CliRunner().invoke(main, ["batch", str(fleet), "-m", str(small_model_file),
                                       "-o", str(tmp_path / "out"),
                                       "--scheduler", "tcp://127.0.0.1:1"])
    assert result.exit_code == 1
    assert "scheduler" in result.output
