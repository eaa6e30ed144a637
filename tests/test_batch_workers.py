"""A batch's local workers end with the batch, however it ends; their number is capped."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from smarttire.batch import worker_count
from smarttire.io import write
from smarttire.simulate import simulate_drive

psutil = pytest.importorskip("psutil")

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="POSIX process handling")

#: Longest wait for a process to appear or to be gone [s] (a poll, not a sleep).
DEADLINE = 30.0


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie waiting to be reaped has ended)."""
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _kill(pids: list[int]) -> None:
    """End what a test started and found still running."""
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def _wait_gone(pids: list[int], deadline: float = DEADLINE) -> bool:
    """Whether every process of ``pids`` ends within ``deadline`` [s]: woken by each
    one's pidfd as it ends (no polling); the deadline only bounds a failure."""
    for pid in pids:
        try:
            fd = os.pidfd_open(pid)
        except ProcessLookupError:
            continue
        try:
            if not select.select([fd], [], [], deadline)[0]:
                return False
        finally:
            os.close(fd)
    return True


def _wait_until(condition, deadline: float = DEADLINE) -> bool:
    end = time.monotonic() + deadline
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


def _fleet(folder: Path, n: int) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    source = folder / "car00.parquet"
    write(simulate_drive("straight", seed=70, duration=2.0), source)
    for i in range(1, n):
        (folder / f"car{i:02d}.parquet").write_bytes(source.read_bytes())
    return folder


def _start_batch(tmp_path: Path, model: Path, n_files: int = 40) -> tuple[subprocess.Popen,
                                                                          list[int]]:
    """A batch of ``n_files`` recordings on 2 workers, and its workers' pids once they run."""
    fleet = _fleet(tmp_path / "fleet", n_files)
    log = open(tmp_path / "log.txt", "wb")  # not a pipe: an orphan would hold it open
    proc = subprocess.Popen(
        [sys.executable, "-m", "smarttire", "batch", str(fleet), "-m", str(model),
         "-o", str(tmp_path / "out"), "--workers", "2"],
        stdout=log, stderr=subprocess.STDOUT, cwd=tmp_path)
    log.close()
    parent = psutil.Process(proc.pid)
    workers: list[int] = []

    tables = tmp_path / "out" / "tables"

    def running() -> bool:  # both workers there, and a recording being written
        workers[:] = [c.pid for c in parent.children(recursive=True) if _alive(c.pid)]
        return len(workers) >= 2 and tables.is_dir() and any(tables.iterdir())

    assert _wait_until(running, 120.0), (tmp_path / "log.txt").read_text()
    return proc, workers


two_cores = pytest.mark.skipif((os.cpu_count() or 1) < 2,
                               reason="one core: a batch runs in its own process")


@two_cores
def test_workers_die_when_the_batch_is_killed(tmp_path, small_model_file):
    """kill -9 of the batch mid-run: no worker runs on (as an orphan of init)."""
    proc, workers = _start_batch(tmp_path, small_model_file)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=DEADLINE)
    gone = _wait_gone(workers)
    survivors = [pid for pid in workers if _alive(pid)]
    _kill(survivors)
    assert gone, f"workers {survivors} outlived their batch"


@two_cores
def test_workers_end_with_a_terminated_batch(tmp_path, small_model_file):
    """kill (SIGTERM) of the batch: it stops at once, without waiting for the queued
    recordings, with status 143 and no traceback, and takes its workers with it."""
    proc, workers = _start_batch(tmp_path, small_model_file)
    proc.send_signal(signal.SIGTERM)
    try:
        status = proc.wait(timeout=DEADLINE)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        pytest.fail("the batch did not stop within 30 s of SIGTERM")
    gone = _wait_gone(workers)
    survivors = [pid for pid in workers if _alive(pid)]
    _kill(survivors)
    assert gone, f"workers {survivors} outlived their batch"
    log = (tmp_path / "log.txt").read_text()
    assert status == 143, log
    assert "Traceback" not in log
    done = list((tmp_path / "out" / "tables").glob("*.parquet"))
    assert len(done) < 40  # the queued recordings were dropped, not run to the end


def test_a_worker_whose_batch_is_gone_already_exits():
    """The batch died between the worker's fork and its set-up: it exits at once."""
    code = "from smarttire.batch import exit_with_parent as e; import os, sys; " \
           "e(int(sys.argv[1])); print('alive')"
    gone = subprocess.run([sys.executable, "-c", code, str(2 ** 22 + 1)], capture_output=True,
                          text=True, timeout=60)
    assert gone.returncode == 1 and "alive" not in gone.stdout
    ours = subprocess.run([sys.executable, "-c", code, str(os.getpid())], capture_output=True,
                          text=True, timeout=60)
    assert ours.returncode == 0 and "alive" in ours.stdout, ours.stderr


def test_without_the_kernel_a_thread_watches_the_parent(tmp_path):
    """Where the kernel cannot be asked (not Linux), the worker's thread sees its
    parent gone and ends it."""
    worker = textwrap.dedent("""
        import os, threading
        import smarttire.batch as b
        b._set_parent_death_signal = lambda: False
        b.exit_with_parent(os.getppid())
        print(os.getpid(), flush=True)
        threading.Event().wait()  # until the watcher ends the process
    """)
    parent = textwrap.dedent(f"""
        import subprocess, sys
        child = subprocess.Popen([sys.executable, "-c", {worker!r}], stdout=subprocess.PIPE,
                                 text=True)
        print(child.stdout.readline().strip(), flush=True)
    """)  # and ends, leaving the worker an orphan
    done = subprocess.run([sys.executable, "-c", parent], capture_output=True, text=True,
                          timeout=120)
    pid = int(done.stdout.strip())
    gone = _wait_gone([pid])
    if not gone:
        _kill([pid])
    assert gone


@given(requested=st.one_of(st.none(), st.integers(1, 10_000)), n_files=st.integers(1, 5000))
def test_worker_count_is_capped_to_the_files_and_the_cores(requested, n_files):
    cores = os.cpu_count() or 1
    n, note = worker_count(requested, n_files)
    assert 1 <= n <= min(n_files, cores)
    assert n == min(requested or cores, n_files, cores)
    if requested is None or requested == n:
        assert note is None
    else:
        assert note == (f"--workers {requested} capped to {n} ({n_files} "
                        f"file{'' if n_files == 1 else 's'}, {cores} "
                        f"core{'' if cores == 1 else 's'})")


def test_the_cap_is_said_on_stderr(tmp_path, small_model_file):
    from click.testing import CliRunner

    from smarttire.cli import main

    fleet = _fleet(tmp_path / "fleet", 2)
    result = CliRunner().invoke(main, ["batch", str(fleet), "-m", str(small_model_file),
                                       "-o", str(tmp_path / "out"), "--workers", "1000"])
    assert result.exit_code == 0, result.output
    cores = os.cpu_count() or 1
    n = min(2, cores)
    assert (f"smarttire: note: --workers 1000 capped to {n} (2 files, {cores} core"
            in result.stderr)
    assert "2 of 2 recordings" in result.stdout


def test_a_local_cluster_ends_with_the_process_that_started_it(tmp_path):
    """local_cluster's worker processes end with a client killed outright (distributed
    watches its parent; the batch adds nothing there)."""
    pytest.importorskip("distributed")
    script = tmp_path / "cluster.py"
    script.write_text(textwrap.dedent("""
        import os, threading, psutil
        if __name__ == "__main__":
            from smarttire.batch import local_cluster
            cluster = local_cluster(2)
            kids = [p.pid for p in psutil.Process().children(recursive=True)]
            print(" ".join(map(str, kids)), flush=True)
            threading.Event().wait()  # until the test kills this process
    """))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True, cwd=tmp_path)
    assert proc.stdout is not None
    kids = [int(pid) for pid in proc.stdout.readline().split()]
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=DEADLINE)
    proc.stdout.close()
    assert kids
    gone = _wait_gone(kids)
    _kill([pid for pid in kids if _alive(pid)])
    assert gone
