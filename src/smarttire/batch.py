"""Many recordings into one table: local processes or a Dask cluster.

The fleet data engineer's job: thousands of recordings,
one model, one table. Each recording is one task — read block by block and
estimated revolution by revolution (:func:`smarttire.pipeline.estimate_chunked_result`,
so a long file needs no more memory than a short one), its per-revolution
table written to ``OUTDIR/tables/FILE.parquet`` — and the tasks run on local
worker processes (:class:`concurrent.futures.ProcessPoolExecutor`) or on a
Dask cluster (``dask.distributed.Client(address)``; :func:`local_cluster`
starts one on this machine). A recording that fails does not stop the
others: its row in the index says what was wrong.

Outputs in ``OUTDIR``:

- ``tables/FILE.parquet``: the per-revolution table of each recording, named
  after the recording's file name, suffix kept (``drive.mf4.parquet``);
- ``batch.csv``: one row per recording (file, status, revolutions, flagged,
  duration, mean load and slip angle, the error when it failed), numbers to
  6 significant digits, with the sidecar ``batch.json`` giving each column's
  unit (as a CSV table's ``NAME.json``);
- ``revolutions.parquet``: every recording's revolutions in one table, with a
  ``file`` column; its fields carry their units, as the tables' do.

Whatever goes wrong with one recording (bad data, a missing file, a bug, a
worker that ran out of memory or died) is that recording's row, with status
``error``; the tables of the others are always written. When ``OUTDIR`` is
also an input, the batch's own outputs in it are not taken for recordings,
and a file given twice is processed once.
"""

from __future__ import annotations

import json
import os
import re
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from smarttire.errors import DataError
from smarttire.io._files import atomic_paths, check_not_an_input, plain_message
from smarttire.io.outputs import check_replace
from smarttire.jsonsafe import json_safe
from smarttire.recording import PARTIAL_ROW

__all__ = ["LOCAL_CLUSTER_CONFIG", "BatchResult", "batch_files", "exit_with_parent",
           "local_cluster", "parse_scheduler", "run_batch", "worker_count"]

#: Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT = 5

INDEX_COLUMNS = (
    "file", "status", "n_revolutions", "n_flagged", "duration", "load_mean",
    "slip_angle_mean", "seconds", "error", "table",
)
#: Unit and meaning of each column of the index ``batch.csv``, in its sidecar
#: ``batch.json`` (as a CSV table's units are in its ``NAME.json``).
INDEX_UNITS: dict[str, tuple[str, str]] = {
    "file": ("", "the recording, as given"),
    "status": ("", "ok, partial (a file still being written) or error"),
    "n_revolutions": ("", "revolutions in its table"),
    "n_flagged": ("", "revolutions with a flag"),
    "duration": ("s", "from the first revolution's time to the last's"),
    "load_mean": ("N", "mean of the finite loads"),
    "slip_angle_mean": ("deg", "mean of the finite slip angles"),
    "seconds": ("s", "time the recording took to process"),
    "error": ("", "what was wrong, when it failed"),
    "table": ("", "its per-revolution table"),
}
#: The ``format`` of the index's sidecar ``batch.json``.
INDEX_FORMAT = "smarttire-batch-index"
#: Significant digits of the numbers in ``batch.csv``.
INDEX_DIGITS = 6
#: The batch's own files in OUTDIR (the tables go to OUTDIR/tables).
INDEX_NAME = "batch.csv"
INDEX_SIDECAR = "batch.json"
COMBINED_NAME = "revolutions.parquet"
TABLES_FOLDER = "tables"
#: Protocols of a Dask scheduler address ``PROTOCOL://host:port``.
SCHEDULER_PROTOCOLS = ("tcp", "tls", "ws", "wss", "ucx")
_HOST_PORT = re.compile(
    r"(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9._-]*[A-Za-z0-9])?)"
    r":(?P<port>[0-9]{1,5})"
)


def batch_files(inputs: Sequence[str | os.PathLike[str]]) -> list[Path]:
    """Recording files of ``inputs``: files as given, folders expanded (sorted).

    A folder gives every file of a supported format in it (not recursively),
    except a campaign's index ``campaign.*``.
    """
    from smarttire.pipeline import campaign_files

    return campaign_files(inputs)


def _is_our_output(path: Path) -> bool:
    """Whether ``path`` holds what the batch writes: its index or a per-revolution table."""
    try:
        if path.suffix.lower() == ".csv":
            with open(path, encoding="utf-8") as f:
                return f.readline().startswith("file,status,")
        if path.suffix.lower() == ".parquet":
            import pyarrow.parquet as pq

            names = pq.read_schema(path).names
            return names == ["file"] or {"revolution", "flags"} <= set(names)
    except (OSError, UnicodeDecodeError, ValueError, ImportError):
        return False
    return False


def _file_key(path: Path) -> tuple[Any, ...]:
    """What tells one file from another: device and inode, or the real path if none."""
    try:
        st = os.stat(path)
    except OSError:
        return ("path", os.path.normcase(os.path.realpath(path)))
    return ("inode", st.st_dev, st.st_ino)


def _select_inputs(files: list[Path], outdir: Path) -> tuple[list[Path], list[str]]:
    """``files`` without duplicates and without the batch's own outputs in ``outdir``.

    Returns the files to process and notes saying what was left out.

    Raises
    ------
    DataError
        If an input that is not the batch's own output lies where the batch
        writes (``OUTDIR/batch.csv``, say): it would be replaced.
    """
    kept: list[Path] = []
    seen: set[tuple[Any, ...]] = set()
    duplicates: list[str] = []
    own: list[str] = []
    outputs = {_file_key(outdir / INDEX_NAME), _file_key(outdir / COMBINED_NAME)}
    tables = _file_key(outdir / TABLES_FOLDER) if (outdir / TABLES_FOLDER).is_dir() else None
    for path in files:
        key = _file_key(path)
        if key in seen:
            duplicates.append(str(path))
            continue
        seen.add(key)
        at_output = key in outputs
        if at_output or (tables is not None and _file_key(path.parent) == tables):
            if _is_our_output(path):
                own.append(str(path))
                continue
            if at_output:
                raise DataError(
                    f"is an input, and the batch writes its {path.name} there; it would "
                    "be replaced: choose another output folder",
                    str(path),
                )
        kept.append(path)
    notes = []
    if duplicates:
        notes.append(f"{len(duplicates)} input(s) given more than once, processed once: "
                     + ", ".join(duplicates))
    if own:
        notes.append(f"{len(own)} file(s) of the batch's own output ignored: " + ", ".join(own))
    if not kept:
        raise DataError("no recordings to process (only the batch's own output files)")
    return kept, notes


def _table_name(path: Path, taken: set[str], folder: Path | None = None,
                inputs: set[tuple[Any, ...]] | None = None) -> str:
    """The name (without ``.parquet``) of the table of ``path``: the recording's file
    name, suffix kept (``drive.mf4``: ``drive.mf4.parquet``), so that the tables of
    ``drive.mf4`` and ``drive.parquet`` say which is which. A name taken already, or
    that of an input (``_file_key``) in ``folder``, gets ``_2``, ``_3``, ... after
    the stem (``drive_2.mf4``)."""
    name, k = path.name, 1
    while name in taken or (
        folder is not None and inputs and _file_key(folder / f"{name}.parquet") in inputs
    ):
        k += 1
        name = f"{path.stem}_{k}{path.suffix}"
    taken.add(name)
    return name


def _error_row(path: str, exc: BaseException, seconds: float = float("nan")) -> dict[str, Any]:
    """The index row of a recording that failed with ``exc``."""
    text = str(exc)
    if not isinstance(exc, DataError | OSError):
        text = f"{type(exc).__name__}: {text}" if text else type(exc).__name__
    return {"file": path, "status": "error", "error": plain_message(" ".join(text.split())),
            "table": "", "n_revolutions": 0, "n_flagged": 0, "duration": np.nan,
            "load_mean": np.nan, "slip_angle_mean": np.nan, "seconds": seconds}


def process_one(
    path: str, model: dict[str, Any], out: str, channels: str | None = None
) -> dict[str, Any]:
    """One task: estimate ``path`` with the model (its JSON dict), write the table.

    Runs in a worker; returns the recording's row of the index. Any failure
    (of the data, of the file, or a bug such as a MemoryError) is caught and
    reported in the row, never raised.
    """
    from smarttire.estimators.model import CalibratedModel
    from smarttire.io.tables import TableWriter
    from smarttire.pipeline import estimate_chunked_result

    start = time.perf_counter()
    row: dict[str, Any] = {"file": path, "status": "ok", "error": "", "table": out}
    try:
        with TableWriter(out) as table_out:  # block by block: flat memory for any length
            result = estimate_chunked_result(path, CalibratedModel.from_dict(model),
                                             channels=channels,
                                             column_sink=table_out.write)
        summary = result.table_summary
        assert summary is not None
        partial = [w for w in result.warnings if w.startswith(PARTIAL_ROW)]
        if partial:  # a file still being written is never 'ok'
            row.update(status="partial", error=partial[0])
        row.update(
            n_revolutions=summary.n_revolutions,
            n_flagged=summary.n_flagged,
            duration=summary.duration if summary.n_revolutions else 0.0,
            load_mean=summary.mean("load"),
            slip_angle_mean=summary.mean("slip_angle"),
        )
    except Exception as exc:  # one recording's failure, whatever it is, is its row
        return _error_row(path, exc, time.perf_counter() - start)
    row["seconds"] = time.perf_counter() - start
    return row


#: Environment variables that cap the threads of numpy's BLAS and OpenMP.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


#: glibc's ``mallopt`` parameters, and the values a batch worker sets: blocks
#: up to 32 MiB come from the heap and are reused, and up to 64 MiB of freed
#: heap stay with the process (what glibc's own adaptive thresholds reach
#: after the first few large frees).
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
MMAP_THRESHOLD = 32 << 20
TRIM_THRESHOLD = 64 << 20


def set_malloc_thresholds() -> bool:
    """Fixed glibc malloc thresholds for a worker process; whether they were set.

    A Dask nanny starts its workers with ``MALLOC_TRIM_THRESHOLD_=65536``
    (its ``distributed.nanny.pre-spawn-environ``), which turns off glibc's
    adaptive mmap threshold: every array over 128 kB that numpy allocates is
    then mapped fresh from the kernel and unmapped when freed. A recording's
    estimate allocates thousands of those, so a task took six times the page
    faults and about a third more CPU time than in a plain process, and two
    Dask workers did not scale like two local processes. With
    :data:`MMAP_THRESHOLD` and :data:`TRIM_THRESHOLD` the heap keeps and
    reuses them, in any worker. False (nothing done) where the C library is
    not glibc.
    """
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(
        mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))


def init_worker() -> None:
    """Make this process a batch worker: one thread each for BLAS, OpenMP and Arrow,
    fixed malloc thresholds (:func:`set_malloc_thresholds`), and the pipeline
    imported before the first task.

    Several worker processes share the cores: a BLAS or Arrow pool of one
    thread per core in each of them would have more threads than cores
    fighting over them (one recording is one single-threaded task). Run at
    the start of each local worker process and on each Dask worker.
    """
    for name in THREAD_VARIABLES:  # for libraries loaded from here on
        os.environ[name] = "1"
    set_malloc_thresholds()
    try:  # and for those already loaded (a forked worker has numpy's)
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:  # pragma: no cover - scikit-learn brings threadpoolctl
        pass
    import pyarrow as pa

    pa.set_cpu_count(1)
    import smarttire.io.tables
    import smarttire.pipeline  # noqa: F401  (the first task then pays no import)


#: Linux's ``prctl`` option that has the kernel send a signal when the parent dies.
_PR_SET_PDEATHSIG = 1
#: Seconds between two looks at the parent where the kernel cannot be asked (not Linux).
PARENT_POLL = 0.5


def _set_parent_death_signal() -> bool:
    """Have the kernel send SIGTERM to this process when its parent dies (Linux
    ``prctl(PR_SET_PDEATHSIG)``); whether that was set (False on other systems)."""
    import sys

    if not sys.platform.startswith("linux"):
        return False
    import ctypes
    import signal

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return bool(libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) == 0)
    except (OSError, AttributeError):  # pragma: no cover - a libc without prctl
        return False


def _watch_parent(parent_pid: int) -> None:
    """Exit this process as soon as the one that started it is gone (a daemon thread's loop).

    On POSIX an orphan is handed to another process (init, a subreaper): its
    parent pid changes. On Windows the parent's pid stays; the wait is on the
    parent's handle that multiprocessing gives each child.
    """
    import multiprocessing

    parent = multiprocessing.parent_process()
    while True:
        if os.name == "nt" and parent is not None:
            parent.join(PARENT_POLL)  # returns at once when the parent is gone
            if not parent.is_alive():
                os._exit(1)
        else:
            time.sleep(PARENT_POLL)
            if os.getppid() != parent_pid:
                os._exit(1)


def exit_with_parent(parent_pid: int, direct: bool = True) -> None:
    """Make this worker process end when the batch process ``parent_pid`` ends.

    A worker whose batch was killed (``kill -9``, an out-of-memory kill, a
    closed terminal) would otherwise run on for good, holding its memory
    and the batch's standard output. On Linux the kernel sends it SIGTERM
    when its parent dies (``PR_SET_PDEATHSIG``); elsewhere a daemon thread
    looks at the parent every :data:`PARENT_POLL` seconds. A worker whose
    parent is gone already when it starts (``direct``: the batch is its
    parent, not a fork server) exits at once.
    """
    import threading

    kernel = _set_parent_death_signal()
    ppid = os.getppid()
    if direct and ppid != parent_pid:  # gone before the signal was set
        os._exit(1)
    if kernel:
        return
    threading.Thread(target=_watch_parent, args=(ppid,), daemon=True,
                     name="smarttire-parent-watch").start()


def init_local_worker(parent_pid: int, direct: bool = True) -> None:
    """Make this process a local batch worker of the batch process ``parent_pid``:
    one that ends with it (:func:`exit_with_parent`), then :func:`init_worker`."""
    exit_with_parent(parent_pid, direct)
    init_worker()


def worker_count(requested: int | None, n_files: int) -> tuple[int, str | None]:
    """Local worker processes for ``n_files`` recordings: ``requested`` (default the
    CPU count) capped to the files and the cores, and a note when it was capped.

    More processes than files would wait for nothing, and more than cores would
    fight over them, each holding a worker's memory.

    Examples
    --------
    >>> n, note = worker_count(1000, 2)
    >>> n
    2
    """
    cores = os.cpu_count() or 1
    n = max(1, min(requested or cores, n_files, cores))
    if requested is None or n == requested:
        return n, None
    return n, (f"--workers {requested} capped to {n} ({n_files} file"
               f"{'' if n_files == 1 else 's'}, {cores} core{'' if cores == 1 else 's'})")


@dataclass
class BatchResult:
    """What :func:`run_batch` did: the index (one row per recording) and where."""

    index: pd.DataFrame
    outdir: Path
    failed: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def n_revolutions(self) -> int:
        """Revolutions estimated over all recordings."""
        return int(self.index["n_revolutions"].sum())


def run_batch(
    inputs: Sequence[str | os.PathLike[str]],
    model_path: str | os.PathLike[str],
    outdir: str | os.PathLike[str],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    channels: str | os.PathLike[str] | None = None,
    progress: Callable[[Iterable[Any], int], Iterable[Any]] | None = None,
    resume: bool = False,
    pressure_std: float = 0.0,
    on_note: Callable[[str], None] | None = None,
) -> BatchResult:
    """Estimate every recording of ``inputs`` with one model.

    Parameters
    ----------
    inputs : sequence of files or folders
    model_path : path
        Model file from ``smarttire calibrate``.
    outdir : path
        Where the tables and the index go (created).
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``): the tasks run on
        its cluster (needs the ``dask`` extra). Without it, local processes.
    workers : int, optional
        Local worker processes (default: the CPU count; 1 runs in this
        process), at most one per recording and per core
        (:func:`worker_count`). Each ends when this process ends, however it
        ends (:func:`exit_with_parent`).
    channels : path, optional
        A channel map for every recording.
    progress : callable, optional
        ``progress(iterable, total)`` over the completed tasks.
    resume : bool
        Skip the recordings that an earlier batch into ``outdir`` finished
        (listed in its journal :data:`JOURNAL_NAME` with the same model file,
        channel map, file size and modification time, and whose table is
        there): the batch that was killed goes on where it stopped. Without
        it, every recording is processed and the journal starts anew.
    pressure_std : float
        The pressure channels' relative σ (a TPMS's accuracy), whose share of
        the load goes into ``load_std``
        (:meth:`~smarttire.estimators.model.CalibratedModel.with_pressure_accuracy`);
        0: taken as exact. A resumed batch reuses only tables made with the same.
    on_note : callable, optional
        ``on_note(text)`` is called, before any work, with what the batch
        changed of what was asked (``--workers 1000 capped to 2 ...``).

    Returns
    -------
    BatchResult

    Examples
    --------
    >>> import tempfile
    >>> from smarttire import sample_data, write
    >>> folder = tempfile.TemporaryDirectory()
    >>> fleet = Path(folder.name)
    >>> _ = write(sample_data.drive(), fleet / "car1_fl.parquet")
    >>> _ = write(sample_data.drive("load-steps", 4.0), fleet / "car1_fr.parquet")
    >>> _ = sample_data.model().save(fleet / "model.json")
    >>> done = run_batch([fleet], fleet / "model.json", fleet / "out", workers=1)
    >>> done.index["status"].tolist(), done.failed
    (['ok', 'ok'], [])
    >>> sorted(p.name for p in (fleet / "out").iterdir())
    ['batch-journal.jsonl', 'batch.csv', 'batch.json', 'revolutions.parquet', 'tables']
    >>> sorted(p.name for p in (fleet / "out" / "tables").iterdir())
    ['car1_fl.parquet.parquet', 'car1_fr.parquet.parquet']
    >>> folder.cleanup()
    """
    from smarttire.estimators.model import CalibratedModel

    outdir = Path(outdir)
    target = None if not scheduler else parse_scheduler(scheduler)
    check_not_an_input([outdir / INDEX_NAME, outdir / INDEX_SIDECAR, outdir / COMBINED_NAME],
                       [("the model file", model_path), ("the channel map", channels)])
    check_replace(outdir / INDEX_SIDECAR)  # before any work: not over another tool's file
    model = CalibratedModel.load(model_path).with_pressure_accuracy(pressure_std).to_dict()
    files, notes = _select_inputs(batch_files(inputs), outdir)
    tables = outdir / TABLES_FOLDER
    tables.mkdir(parents=True, exist_ok=True)
    taken: set[str] = set()
    keys = {_file_key(f) for f in files}
    jobs = [(str(f), str(tables / f"{_table_name(f, taken, tables, keys)}.parquet"))
            for f in files]
    chan = None if channels is None else str(channels)
    journal = Journal(outdir / JOURNAL_NAME, model_path, channels, pressure_std)
    rows = journal.finished(jobs) if resume else []
    if rows:
        notes.append(f"--resume: {len(rows)} of {len(jobs)} recording(s) finished by an "
                     "earlier batch, not processed again")
    journal.start(keep=resume)
    finished = {r["file"] for r in rows}
    todo = [(path, out) for path, out in jobs if path not in finished]
    if not todo:
        completed: Iterable[dict[str, Any]] = []
    elif target is not None:
        completed = _on_dask(target, todo, model, chan, progress)
    else:
        n_workers, capped = worker_count(workers, len(todo))
        if capped is not None and on_note is not None:
            on_note(capped)
        if n_workers == 1:
            completed = _in_this_process(todo, model, chan, progress)
        else:
            completed = _on_processes(todo, model, chan, n_workers, progress)
    for row in completed:  # each one in the journal as soon as it is done
        journal.add(row)
        rows.append(row)
    order = {path: i for i, (path, _) in enumerate(jobs)}
    rows.sort(key=lambda r: order[r["file"]])
    combined = _combine(rows)
    index = pd.DataFrame(rows, columns=list(INDEX_COLUMNS))
    with atomic_paths(outdir / INDEX_NAME, outdir / INDEX_SIDECAR) as (tmp, tmp_meta):
        index.to_csv(tmp, index=False, float_format=f"%.{INDEX_DIGITS}g")
        tmp_meta.write_text(json.dumps(index_sidecar(index), indent=2) + "\n",
                            encoding="utf-8")
    with atomic_paths(outdir / COMBINED_NAME) as (tmp,):
        _write_combined(combined, tmp)
    failed = [f"{r['file']}: {r['error']}" for r in rows if r["status"] == "error"]
    notes = [*notes, *(f"{r['file']}: {r['error']}" for r in rows if r["status"] == "partial")]
    return BatchResult(index, outdir, failed, notes)


def _in_this_process(jobs: list[tuple[str, str]], model: dict[str, Any], chan: str | None,
                     progress: Callable[[Iterable[Any], int], Iterable[Any]] | None,
                     ) -> Iterator[dict[str, Any]]:
    iterator: Iterable[tuple[str, str]] = jobs
    if progress is not None:
        iterator = progress(jobs, len(jobs))
    for path, out in iterator:
        yield process_one(path, model, out, chan)


def _on_processes(jobs: list[tuple[str, str]], model: dict[str, Any], chan: str | None,
                  workers: int,
                  progress: Callable[[Iterable[Any], int], Iterable[Any]] | None,
                  ) -> Iterator[dict[str, Any]]:
    import multiprocessing

    context = multiprocessing.get_context()
    direct = context.get_start_method() != "forkserver"  # a fork server's child is not ours
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context,
                               initializer=init_local_worker, initargs=(os.getpid(), direct))
    try:
        futures: dict[Future[dict[str, Any]], str] = {
            pool.submit(process_one, path, model, out, chan): path for path, out in jobs
        }
        done: Iterable[Future[dict[str, Any]]] = as_completed(futures)
        if progress is not None:
            done = progress(done, len(futures))
        for f in done:
            yield _result(f, futures[f])
    except BaseException:
        _stop_pool(pool)
        raise
    pool.shutdown(wait=True)


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a batch's workers now: the queued recordings dropped, the running ones
    ended (SIGTERM), never waited for (a stopped batch: Ctrl-C, SIGTERM, an error).

    Waiting would hold the stopped batch until every running recording is
    done, and at the interpreter's exit too (it joins the pool's threads).
    """
    workers = dict(getattr(pool, "_processes", None) or {})
    pool.shutdown(wait=False, cancel_futures=True)
    for process in workers.values():
        try:
            process.terminate()
        except (OSError, AttributeError, ValueError):  # gone already
            pass
    for process in workers.values():
        try:
            process.join(5.0)
        except (OSError, AssertionError, ValueError):
            pass


#: The batch's journal in OUTDIR: one JSON line per recording finished, written
#: as each one finishes (after its table is in place), for ``--resume``.
JOURNAL_NAME = "batch-journal.jsonl"
JOURNAL_FORMAT = "smarttire-batch-journal"


def _digest(path: str | os.PathLike[str] | None) -> str | None:
    """SHA-256 of a file's bytes (None for no file)."""
    if path is None:
        return None
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _stamp(path: str) -> list[int] | None:
    """Size and modification time [ns] of a recording (None if it cannot be read)."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns]


class Journal:
    """Which recordings a batch into one folder has finished, for ``--resume``.

    A line per finished recording: its path (real path), size and modification
    time, the model file's and channel map's SHA-256, and its row of the
    index. A line is appended and flushed to disk once the recording's table
    is in place, so after a kill the journal lists exactly the recordings
    whose tables are complete (a line cut short by the kill is ignored).
    """

    def __init__(self, path: Path, model_path: str | os.PathLike[str],
                 channels: str | os.PathLike[str] | None, pressure_std: float = 0.0) -> None:
        self.path = path
        self.run: dict[str, Any] = {"model": _digest(model_path),
                                    "channels": _digest(channels)}
        if pressure_std:  # (a journal from before has no such key: the same as 0)
            self.run["pressure_std"] = pressure_std

    def finished(self, jobs: list[tuple[str, str]]) -> list[dict[str, Any]]:
        """The index rows of the ``(recording, table)`` jobs already finished."""
        try:
            lines = self.path.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError):
            return []
        done: dict[str, dict[str, Any]] = {}
        for line in lines:
            try:
                entry = json.loads(line)
            except ValueError:
                continue  # cut short by a kill
            if isinstance(entry, dict) and entry.get("format") == JOURNAL_FORMAT and \
                    entry.get("run") == self.run and isinstance(entry.get("row"), dict):
                done[str(entry.get("real"))] = entry
        rows = []
        for path, out in jobs:
            entry = done.get(os.path.realpath(path))
            if entry is None or entry.get("stamp") != _stamp(path):
                continue
            row = {k: (np.nan if v is None else v) for k, v in entry["row"].items()}
            if row.get("status") == "error" or os.path.realpath(str(row.get("table"))) != \
                    os.path.realpath(out) or not os.path.isfile(out):
                continue
            row["file"] = path
            rows.append(row)
        return rows

    def start(self, keep: bool) -> None:
        """Begin the journal anew, unless ``keep`` (a resumed batch adds to it)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if not keep or not self.path.exists():
            self.path.write_text("", encoding="utf-8")

    def add(self, row: dict[str, Any]) -> None:
        """Note a finished recording (an error row is not: it is tried again)."""
        if row.get("status") == "error":
            return
        entry = {"format": JOURNAL_FORMAT, "real": os.path.realpath(row["file"]),
                 "stamp": _stamp(row["file"]), "run": self.run, "row": row}
        with open(self.path, "a", encoding="utf-8") as f:  # NaN and inf as null
            f.write(json.dumps(json_safe(entry), allow_nan=False) + "\n")
            f.flush()
            os.fsync(f.fileno())


def _result(future: Any, path: str) -> dict[str, Any]:
    """A task's row; an error row if the task itself failed (a worker died, say)."""
    try:
        row: dict[str, Any] = future.result()
        return row
    except Exception as exc:
        return _error_row(path, exc)


def parse_scheduler(text: str) -> tuple[str, str]:
    """Where the Dask scheduler is: ``("address", "tcp://host:port")`` or ``("file", path)``.

    Parameters
    ----------
    text : str
        ``PROTOCOL://host:port`` (tcp, tls, ws, wss, ucx), ``host:port``
        (tcp), ``inproc://...`` (a cluster in this process), or the path of a
        scheduler file (JSON with its ``address``, as ``dask scheduler
        --scheduler-file`` writes).

    Raises
    ------
    DataError
        If it is none of those (naming what was given).

    Examples
    --------
    >>> parse_scheduler("10.0.0.5:8786")
    ('address', 'tcp://10.0.0.5:8786')
    >>> parse_scheduler("tls://scheduler.example:8786")
    ('address', 'tls://scheduler.example:8786')
    """
    text = text.strip()
    expected = "expected tcp://host:port, host:port or a scheduler file"
    protocol, sep, rest = text.partition("://")
    if sep and protocol == "inproc" and rest:
        return "address", text
    if sep and protocol not in SCHEDULER_PROTOCOLS:
        raise DataError(f"unknown protocol {protocol!r} of a Dask scheduler address ({expected})",
                        text)
    match = _HOST_PORT.fullmatch(rest if sep else text)
    if match:
        port = int(match.group("port"))
        if not 0 < port < 65536:
            raise DataError(f"port {port} is not between 1 and 65535", text)
        return "address", f"{protocol if sep else 'tcp'}://{match.group(0)}"
    path = Path(text)
    if path.is_file():
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError):
            data = None
        if not (isinstance(data, dict) and isinstance(data.get("address"), str)):
            raise DataError("not a Dask scheduler file (JSON with the scheduler's "
                            "\"address\")", text)
        return "file", str(path)
    if sep or path.suffix or os.sep in text or "/" in text:
        raise DataError(f"no such scheduler file, nor a scheduler address ({expected})", text)
    raise DataError(f"not a Dask scheduler address ({expected})", text)


def _on_dask(
    target: tuple[str, str],
    jobs: list[tuple[str, str]],
    model: dict[str, Any],
    channels: str | None,
    progress: Callable[[Iterable[Any], int], Iterable[Any]] | None,
) -> Iterator[dict[str, Any]]:
    kind, where = target
    try:
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise DataError(
            "--scheduler needs dask.distributed: pip install 'smarttire[dask]'"
        ) from None
    try:
        if kind == "file":
            client = Client(scheduler_file=where, timeout=CONNECT_TIMEOUT)
        else:
            client = Client(where, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as exc:
        raise DataError(
            f"cannot reach the Dask scheduler at {where} ({plain_message(str(exc))})"
        ) from None
    with client:
        # Every worker, those there now and those that join during the batch (a
        # nanny caps their BLAS threads too): one thread each, the pipeline imported.
        # Not a cluster inside this process: its threads are ours.
        client.register_plugin(_worker_plugin(os.getpid()), name=WORKER_PLUGIN)
        future_model = client.scatter(model, broadcast=True)
        futures = {client.submit(process_one, path, future_model, out, channels, pure=False): path
                   for path, out in jobs}
        done: Iterable[Any] = dask_completed(list(futures))
        if progress is not None:
            done = progress(done, len(futures))
        for f in done:
            yield _result(f, futures[f])


#: The Dask settings of the cluster :func:`local_cluster` starts, for its
#: scheduler, nannies and workers only (never the user's defaults). Each is a
#: chore that wakes a worker's event loop many times a second, takes the GIL
#: from the running task and spends CPU time on the cores the tasks need, for
#: a dashboard this cluster does not have: on two cores, 16 five-minute
#: recordings took 14.8 s of CPU on two workers with Dask's settings (1.9 s
#: beside the tasks), 12.6 s with these (0.5 s), 12.2 s on two local processes.
LOCAL_CLUSTER_CONFIG: dict[str, Any] = {
    # The statistical profiler: the running task's stack sampled every 10 ms
    # (and a wake-up every 10 ms when idle), for the dashboard's profile page.
    "distributed.worker.profile.enabled": False,
    # psutil's CPU, memory, network and disk counters, for the dashboard's
    # plots: every 5 s instead of 500 ms.
    "distributed.admin.system-monitor.interval": "5s",
    # The event-loop health check (a warning when a loop is blocked for 3 s):
    # every 500 ms instead of 20 ms, as in distributed's own test suite.
    "distributed.admin.tick.interval": "500ms",
    # The workers' and nannies' memory checks (to spill, pause, or restart a
    # worker near its memory limit): every second instead of 100 ms.
    "distributed.worker.memory.monitor-interval": "1s",
}


def local_cluster(n_workers: int | None = None) -> Any:
    """A Dask ``LocalCluster`` on this machine for :func:`run_batch`: ``n_workers``
    single-threaded worker processes (default: the CPU count), no dashboard.

    With :data:`LOCAL_CLUSTER_CONFIG`, set for this cluster only, its workers
    spend their CPU time on the recordings: two of them ran a fleet with
    about as much CPU time as two local processes
    (``benchmarks/bench_batch.py``); for other options, start a
    ``LocalCluster`` inside ``dask.config.set(LOCAL_CLUSTER_CONFIG)``. Close
    it (``with local_cluster(2) as cluster:``) when done; pass
    ``cluster.scheduler_address`` as ``scheduler``. On one machine
    ``workers=N`` is as fast; a cluster serves many batches, or a notebook.

    Raises
    ------
    DataError
        If dask.distributed is not installed.

    Examples
    --------
    >>> with local_cluster(2) as cluster:  # doctest: +SKIP
    ...     done = run_batch(["fleet/"], "model.json", "fleet-out/",
    ...                      scheduler=cluster.scheduler_address)
    """
    try:
        import dask
        from dask.distributed import LocalCluster
    except ImportError:
        raise DataError("a Dask cluster needs dask.distributed: pip install "
                        "'smarttire[dask]'") from None
    with dask.config.set(LOCAL_CLUSTER_CONFIG):  # the nannies pass it to their workers
        # No dashboard, and the scheduler's HTTP server (which starts without a
        # dashboard too) on a free port, not 8787, which another cluster may hold.
        return LocalCluster(n_workers=n_workers or os.cpu_count() or 1, threads_per_worker=1,
                            processes=True, dashboard_address=":0",
                            scheduler_kwargs={"dashboard": False})


def _init_dask_worker(client_pid: int) -> None:
    if os.getpid() != client_pid:
        init_worker()


#: The name under which a batch registers its worker plugin (:func:`_worker_plugin`):
#: the same every batch, so a second batch on a cluster replaces the first's.
WORKER_PLUGIN = "smarttire-batch-worker"


def _worker_plugin(client_pid: int) -> Any:
    """A Dask worker plugin that makes each worker a batch worker (:func:`init_worker`)
    when it starts, or when the plugin is registered with it running: a worker that
    joins the cluster during a batch is set up as those there at its start were."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class BatchWorker(WorkerPlugin):
        def __init__(self, pid: int) -> None:
            self.client_pid = pid

        def setup(self, worker: Any) -> None:
            _init_dask_worker(self.client_pid)

    return BatchWorker(client_pid)


def index_sidecar(index: pd.DataFrame) -> dict[str, Any]:
    """The sidecar ``batch.json`` of the index: each column's unit and meaning.

    Returns
    -------
    dict
        ``{"format": "smarttire-batch-index", "version": 1, "n_recordings": n,
        "columns": {name: {"unit": ..., "description": ...}}}``, as a CSV
        table's sidecar (:func:`smarttire.io.tables.table_sidecar`).
    """
    columns = {}
    for name in index.columns:
        unit, description = INDEX_UNITS.get(str(name), ("", ""))
        columns[str(name)] = {"unit": unit, "description": description}
    return {"format": INDEX_FORMAT, "version": 1, "n_recordings": len(index),
            "columns": columns}


#: Meaning of the ``file`` column of ``revolutions.parquet`` (its other columns are
#: the per-revolution table's, with their units).
FILE_COLUMN = "the recording the revolution is of, as given"


def _write_combined(combined: pd.DataFrame, path: Path) -> None:
    """Write ``revolutions.parquet``: each field with its unit and description, as in
    the per-recording tables (:func:`smarttire.io.tables.write_table`)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from smarttire.io.tables import _with_units

    arrow = pa.Table.from_pandas(combined, preserve_index=False)
    schema = _with_units(arrow.schema)
    i = schema.get_field_index("file")
    if i >= 0:
        field = schema.field(i)
        schema = schema.set(i, field.with_metadata({**(field.metadata or {}), b"unit": b"",
                                                    b"description": FILE_COLUMN.encode()}))
    pq.write_table(arrow.cast(schema), path)


def _combine(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """All recordings' revolutions in one table, with a ``file`` column.

    A table that cannot be read back turns its row into an error.
    """
    import pyarrow.parquet as pq

    from smarttire.io.parquet import check_footer

    parts = []
    for row in rows:
        if row["status"] in ("ok", "partial") and row["table"]:
            try:  # a table of an earlier run (--resume) is a file like any other
                path = Path(row["table"])
                check_footer(path, pq.ParquetFile(path).metadata)
                table = pd.read_parquet(path)
            except Exception as exc:
                row.update(_error_row(row["file"], exc, row.get("seconds", np.nan)))
                continue
            table.insert(0, "file", str(row["file"]))
            parts.append(table)
    if parts:
        return pd.concat(parts, ignore_index=True)
    return pd.DataFrame({"file": pd.Series(dtype=str)})
