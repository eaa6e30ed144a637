"""smarttire batch: many recordings, one model, local processes or a Dask cluster."""

import os
import platform
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from smarttire.batch import LOCAL_CLUSTER_CONFIG, local_cluster, run_batch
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
                                  dashboard_address=":0") as cluster:
        result = run_batch([fleet], small_model_file, tmp_path / "out",
                           scheduler=cluster.scheduler_address)
    _check(result, fleet, small_model)


def _settings() -> dict[str, object]:
    import dask

    return {key: dask.config.get(key) for key in LOCAL_CLUSTER_CONFIG}


def test_a_local_cluster_has_quiet_single_threaded_workers(fleet, small_model,
                                                           small_model_file, tmp_path):
    """local_cluster's workers run without the dashboard's chores, one thread each,
    and give the same tables; the caller's own Dask settings are left as they were."""
    from dask.distributed import Client

    before = _settings()
    with local_cluster(1) as cluster, Client(cluster, set_as_default=False) as client:
        assert list(client.run(_settings).values()) == [LOCAL_CLUSTER_CONFIG]
        assert [w["nthreads"] for w in client.scheduler_info()["workers"].values()] == [1]
        assert client.run(os.getpid).popitem()[1] != os.getpid()  # a process of its own
        result = run_batch([fleet], small_model_file, tmp_path / "out",
                           scheduler=cluster.scheduler_address)
    _check(result, fleet, small_model)
    assert _settings() == before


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


# -- --resume: a killed batch goes on, every recording processed exactly once ----------


class _Killed(BaseException):
    """What stops a batch from outside (not an error of one recording)."""


def _copies(folder, n):
    source = folder / "car0.parquet"
    write(simulate_drive("straight", seed=70, duration=1.0), source)
    for i in range(1, n):
        (folder / f"car{i}.parquet").write_bytes(source.read_bytes())
    return sorted(folder.iterdir())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_resume_after_a_kill_processes_every_file_once(tmp_path, small_model_file, monkeypatch,
                                                       seed):
    import random

    import smarttire.pipeline as pipeline

    files = _copies(tmp_path / "in", 6)
    kill = {"at": random.Random(seed).randrange(len(files))}  # the n-th recording started
    real = pipeline.estimate_chunked_result
    started: list[str] = []
    finished: list[str] = []

    def counted(path, *args, **kwargs):
        started.append(str(path))
        if len(started) == kill["at"] + 1:
            raise _Killed
        result = real(path, *args, **kwargs)
        finished.append(str(path))
        return result

    monkeypatch.setattr(pipeline, "estimate_chunked_result", counted)
    out = tmp_path / "out"
    with pytest.raises(_Killed):
        run_batch([tmp_path / "in"], small_model_file, out, workers=1)
    n_before = kill["at"]
    assert finished == [str(f) for f in files[:n_before]]
    kill["at"] = -1  # no more kills
    result = run_batch([tmp_path / "in"], small_model_file, out, workers=1, resume=True)
    assert sorted(finished) == sorted(map(str, files))  # each one finished exactly once
    assert list(result.index["file"]) == [str(f) for f in files]
    assert list(result.index["status"]) == ["ok"] * len(files)
    said = [n for n in result.notes if "not processed again" in n]
    assert said == ([f"--resume: {n_before} of 6 recording(s) finished by an earlier batch, "
                     "not processed again"] if n_before else [])
    combined = pd.read_parquet(out / "revolutions.parquet")
    assert len(combined) == result.n_revolutions == result.index["n_revolutions"].sum() > 0
    again = run_batch([tmp_path / "in"], small_model_file, out, workers=1, resume=True)
    assert sorted(finished) == sorted(map(str, files))  # nothing processed a second time
    pd.testing.assert_frame_equal(again.index, result.index)


def _stopped_after(k):
    """A progress callable that stops the batch (as Ctrl-C would) after k recordings."""

    def progress(done, total):
        for i, item in enumerate(done):
            if i == k:
                raise _Killed
            yield item

    return progress


@pytest.mark.parametrize("backend", ["processes", "dask"])
def test_resume_after_a_stop_on_local_processes_and_dask(tmp_path, small_model_file, backend):
    """Stopped after 2 of 5 recordings (the others running or queued on the workers),
    the batch resumes with exactly those 2 skipped: each recording is in the journal
    once, whatever ran on the workers when it stopped."""
    import contextlib
    import json

    files = _copies(tmp_path / "in", 5)
    out = tmp_path / "out"
    with contextlib.ExitStack() as stack:
        if backend == "dask":
            import dask.distributed as distributed

            cluster = stack.enter_context(distributed.LocalCluster(
                n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0"))
            where = {"scheduler": cluster.scheduler_address}
        else:
            where = {"workers": 2}
        with pytest.raises(_Killed):
            run_batch([tmp_path / "in"], small_model_file, out, progress=_stopped_after(2),
                      **where)
        journal = out / "batch-journal.jsonl"
        assert len(journal.read_text().splitlines()) == 2
        result = run_batch([tmp_path / "in"], small_model_file, out, resume=True, **where)
    assert "--resume: 2 of 5 recording(s) finished by an earlier batch, not processed " \
        "again" in result.notes
    assert list(result.index["status"]) == ["ok"] * 5
    assert list(result.index["file"]) == [str(f) for f in files]
    noted = [json.loads(line)["row"]["file"] for line in journal.read_text().splitlines()]
    assert sorted(noted) == sorted(map(str, files))  # each recording once
    combined = pd.read_parquet(out / "revolutions.parquet")
    assert len(combined) == result.n_revolutions == 5 * result.index["n_revolutions"].iloc[0]


def test_resume_processes_a_changed_file_again(tmp_path, small_model_file):
    files = _copies(tmp_path / "in", 2)
    out = tmp_path / "out"
    run_batch([tmp_path / "in"], small_model_file, out, workers=1)
    write(simulate_drive("straight", seed=71, duration=1.5), files[1], force=True)
    result = CliRunner().invoke(main, ["batch", str(tmp_path / "in"), "-m",
                                       str(small_model_file), "-o", str(out), "--resume",
                                       "--workers", "2"])
    assert result.exit_code == 0, result.output
    assert "1 of 2 recording(s) finished by an earlier batch" in result.stderr
    index = pd.read_csv(out / "batch.csv")
    table = pd.read_parquet(index["table"][1])
    assert len(table) == index["n_revolutions"][1] and table["time"].iloc[-1] > 1.0


def test_duplicates_are_processed_once_and_said(tmp_path, small_model_file):
    files = _copies(tmp_path / "in", 2)
    result = CliRunner().invoke(main, ["batch", str(files[0]), str(tmp_path / "in"),
                                       str(files[0]), "-m", str(small_model_file), "-o",
                                       str(tmp_path / "out"), "--workers", "1"])
    assert result.exit_code == 0, result.output
    assert "2 input(s) given more than once, processed once" in result.stderr
    assert len(pd.read_csv(tmp_path / "out" / "batch.csv")) == 2


@pytest.mark.slow
def test_on_a_cluster_started_from_the_command_line(fleet, small_model_file, tmp_path):
    """`dask scheduler` and two `dask worker` processes on 127.0.0.1, as on many machines;
    every wait has a timeout, and the processes are ended by their handles."""
    import socket
    import subprocess
    import sys
    from pathlib import Path

    from dask.distributed import Client

    bin_dir = Path(sys.executable).parent
    dask_cli, smarttire_cli = bin_dir / "dask", bin_dir / "smarttire"
    if not dask_cli.exists():
        pytest.skip("the dask command line is not installed")
    with socket.socket() as s:  # a free port
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    log = open(tmp_path / "cluster.log", "w")
    # the settings of local_cluster, as docs/guide/fleet.rst gives them for a cluster
    # of one's own
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False",
           "DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL": "5s",
           "DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL": "500ms",
           "DASK_DISTRIBUTED__WORKER__MEMORY__MONITOR_INTERVAL": "1s"}
    procs = [subprocess.Popen([str(dask_cli), "scheduler", "--host", "127.0.0.1", "--port",
                               str(port), "--no-dashboard", "--idle-timeout", "600"],
                              stdout=log, stderr=subprocess.STDOUT, env=env)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(dask_cli), "worker", address, "--nworkers", "1", "--nthreads", "1",
                 "--host", "127.0.0.1", "--no-dashboard", "--death-timeout", "120"],
                stdout=log, stderr=subprocess.STDOUT, env=env))
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
            assert len(client.scheduler_info()["workers"]) == 2
            # a lambda goes by value: these workers cannot import this test module
            settings = client.run(lambda keys=tuple(LOCAL_CLUSTER_CONFIG): {
                key: __import__("dask").config.get(key) for key in keys})
            assert list(settings.values()) == [LOCAL_CLUSTER_CONFIG] * 2
        done = subprocess.run([str(smarttire_cli), "batch", str(fleet), "-m",
                               str(small_model_file), "-o", str(tmp_path / "out"),
                               "--scheduler", address], capture_output=True, text=True,
                              timeout=600)
    finally:
        for proc in procs[::-1]:
            proc.terminate()
        for proc in procs[::-1]:
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=30)
        log.close()
    assert done.returncode == 1, done.stdout + done.stderr  # car3 has no pressure
    assert "2 of 3 recordings" in done.stdout and "Traceback" not in done.stderr
    index = pd.read_csv(tmp_path / "out" / "batch.csv")
    local = run_batch([fleet], small_model_file, tmp_path / "local", workers=1).index
    assert list(index["status"]) == list(local["status"]) == ["ok", "ok", "error"]
    assert list(index["n_revolutions"]) == list(local["n_revolutions"])
    for a, b in zip(index["table"][:2], local["table"][:2], strict=True):
        pd.testing.assert_frame_equal(pd.read_parquet(a), pd.read_parquet(b))


_FAULTS = """
import resource, sys
import numpy as np
from smarttire.batch import set_malloc_thresholds
if sys.argv[1] == "set":
    assert set_malloc_thresholds()
np.ones(1 << 17)  # 1 MiB, once: the heap grows to hold it
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(200):
    a = np.ones(1 << 17)
    del a
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="glibc's mallopt")
def test_a_worker_reuses_freed_arrays_under_dasks_malloc_setting() -> None:
    """A Dask nanny's MALLOC_TRIM_THRESHOLD_ makes every freed 1 MiB array go
    back to the kernel, so each new one page-faults afresh; a batch worker's
    fixed thresholds keep them in the heap (page faults counted, not timed)."""
    env = {**os.environ, "MALLOC_TRIM_THRESHOLD_": "65536"}

    def faults(mode: str) -> int:
        done = subprocess.run([sys.executable, "-c", _FAULTS, mode], env=env,
                              capture_output=True, text=True, check=True)
        return int(done.stdout.strip())

    assert faults("plain") > 200 * 100  # about 256 pages a MiB, every time
    assert faults("set") < 200 * 10


def test_a_worker_that_joins_later_is_set_up_as_a_batch_worker(fleet, small_model_file,
                                                               tmp_path):
    """The batch's worker plugin reaches a worker started after the batch began."""
    import sys

    from dask.distributed import Client

    def imported() -> bool:
        return "smarttire.pipeline" in sys.modules

    with local_cluster(1) as cluster, Client(cluster, set_as_default=False) as client:
        run_batch([fleet], small_model_file, tmp_path / "out",
                  scheduler=cluster.scheduler_address)
        cluster.scale(2)
        client.wait_for_workers(2, timeout=60)
        assert list(client.run(imported).values()) == [True, True]


def test_batch_outputs_carry_their_units(fleet, small_model_file, tmp_path):
    """revolutions.parquet's fields carry the tables' units; batch.csv has its units in
    the sidecar batch.json and 6 significant digits."""
    import json

    import pyarrow.parquet as pq

    out = tmp_path / "out"
    run_batch([fleet], small_model_file, out, workers=1)
    schema = pq.read_schema(out / "revolutions.parquet")
    assert schema.field("load").metadata[b"unit"] == b"N"
    assert schema.field("slip_angle").metadata[b"unit"] == b"deg"
    assert schema.field("time").metadata[b"unit"] == b"s"
    assert b"recording" in schema.field("file").metadata[b"description"]
    table = pq.read_schema(pd.read_csv(out / "batch.csv")["table"][0])
    assert table.field("load").metadata == schema.field("load").metadata
    sidecar = json.loads((out / "batch.json").read_text())
    assert sidecar["format"] == "smarttire-batch-index"
    assert sidecar["n_recordings"] == 3
    units = {name: c["unit"] for name, c in sidecar["columns"].items()}
    assert units["duration"] == "s" and units["seconds"] == "s"
    assert units["load_mean"] == "N" and units["slip_angle_mean"] == "deg"
    assert list(sidecar["columns"]) == list(pd.read_csv(out / "batch.csv").columns)
    for line in (out / "batch.csv").read_text().splitlines()[1:]:
        for field in line.split(","):
            try:
                float(field)
            except ValueError:
                continue
            digits = field.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
            assert len(digits) <= 6, line


def test_table_names_keep_the_input_suffix(tmp_path, small_model_file):
    """drive.mf4 and drive.parquet in one fleet: each table says which it came from;
    --resume finds them again."""
    folder = tmp_path / "in"
    rec = simulate_drive("straight", seed=80, duration=1.0)
    write(rec, folder / "drive.parquet")
    write(rec, folder / "drive.csv")
    write(rec, folder / "sub" / "drive.csv")
    out = tmp_path / "out"
    first = run_batch([folder, folder / "sub"], small_model_file, out, workers=1)
    assert [os.path.basename(t) for t in first.index["table"]] == [
        "drive.csv.parquet", "drive.parquet.parquet", "drive_2.csv.parquet"]
    assert sorted(p.name for p in (out / "tables").iterdir()) == [
        "drive.csv.parquet", "drive.parquet.parquet", "drive_2.csv.parquet"]
    again = run_batch([folder, folder / "sub"], small_model_file, out, workers=1, resume=True)
    assert any("3 of 3 recording(s) finished by an earlier batch" in n for n in again.notes)
    assert list(again.index["table"]) == list(first.index["table"])


def test_a_foreign_batch_json_is_not_replaced(fleet, small_model_file, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "batch.json").write_text('{"mine": 1}')
    result = CliRunner().invoke(main, ["batch", str(fleet), "-m", str(small_model_file),
                                       "-o", str(out), "--workers", "1"])
    assert result.exit_code == 1
    assert f"smarttire: error: {out / 'batch.json'}: exists" in result.stderr
    assert (out / "batch.json").read_text() == '{"mine": 1}'
    assert not (out / "batch.csv").exists()


def test_a_resumed_table_whose_footer_claims_1e12_rows_becomes_an_error_row(
        tmp_path, small_model_file):
    # A table of an earlier run is read back like any file: its footer is checked
    # before pandas allocates by it.
    from tests.fuzz.harness import claim_rows

    _copies(tmp_path / "in", 2)
    out = tmp_path / "out"
    run_batch([tmp_path / "in"], small_model_file, out, workers=1)
    forged = pd.read_csv(out / "batch.csv")["table"][0]
    with open(forged, "r+b") as f:
        data = claim_rows(f.read(), 10**12)
        f.seek(0)
        f.write(data)
        f.truncate()
    result = CliRunner().invoke(main, ["batch", str(tmp_path / "in"), "-m",
                                       str(small_model_file), "-o", str(out), "--resume",
                                       "--workers", "1"])
    index = pd.read_csv(out / "batch.csv", keep_default_na=False)
    assert list(index["status"]) == ["error", "ok"], result.output
    assert "footer claims 1000000000000 rows" in index["error"][0]
