"""The output rule's marks, and a CSV and its sidecar that survive a crash.

A crash between the two renames of a CSV recording (the CSV first, the
sidecar last) is made real: a child process that dies (``os._exit``) right
after the first rename, as under ``kill -9``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import smarttire
from smarttire import DataError, Recording
from smarttire.io import _files
from smarttire.io.outputs import LeftoverFileWarning, guarding, identify
from smarttire.io.tables import read_table, write_table

#: The sidecar's key of its CSV's SHA-256 (:data:`smarttire.io.csv.HASH_KEY`).
HASH_KEY = "csv_sha256"


def _recording(rate: float, n: int = 400, tyre: str = "A") -> Recording:
    t = np.arange(n) / rate
    return Recording({"time": t, "acc_radial": np.full(n, 900.0),
                      "acc_tangential": np.zeros(n)}, rate, {"label": tyre})


def _in_child(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, check=False, timeout=120)


# -- every format carries smarttire's mark ---------------------------------------------


@pytest.mark.parametrize("suffix", [".parquet", ".csv", ".mf4", ".tdms", ".mat"])
def test_a_recording_smarttire_wrote_is_known_as_one(tmp_path: Path, suffix: str) -> None:
    path = smarttire.write(_recording(1000.0), tmp_path / f"r{suffix}")
    found = identify(path)
    assert found is not None and found.kind == "recording", found


@pytest.mark.parametrize("suffix", [".parquet", ".csv", ".mf4"])
def test_a_table_smarttire_wrote_is_known_as_one(tmp_path: Path, suffix: str) -> None:
    table = pd.DataFrame({"time": [0.1, 0.2], "revolution": [0, 1], "flags": ["", "gap"]})
    path = write_table(table, tmp_path / f"t{suffix}")
    found = identify(path)
    assert found is not None and found.kind == "table", found


@pytest.mark.parametrize(("name", "content"), [
    ("r.parquet", b"PAR1 but not really"), ("notes.txt", b"my notes"),
    ("m.json", b'{"format": "someone-else"}'), ("p.html", b"<html>mine</html>"),
    ("f.png", b"\x89PNG\r\n\x1a\n"), ("r.mf4", b"MDF     4.10"), ("r.mat", b"MATLAB 5.0"),
    ("t.csv", b"a,b\n1,2\n"),
])
def test_anything_else_is_not_ours(tmp_path: Path, name: str, content: bytes) -> None:
    path = tmp_path / name
    path.write_bytes(content)
    found = identify(path)
    assert found is not None and found.kind is None, found


def test_a_figure_and_a_page_carry_the_mark(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from smarttire.report.html import Section, render_html, save_figure

    fig = plt.figure()
    try:
        png = save_figure(fig, tmp_path / "f.png")
        fig.savefig(tmp_path / "plain.png")
    finally:
        plt.close(fig)
    assert identify(png).kind == "figure"  # type: ignore[union-attr]
    assert identify(tmp_path / "plain.png").kind is None  # type: ignore[union-attr]
    page = tmp_path / "p.html"
    page.write_text(render_html("t", [Section("s")]))
    assert identify(page).kind == "HTML page"  # type: ignore[union-attr]


def test_within_a_command_no_write_replaces_a_file_we_did_not_write(tmp_path: Path) -> None:
    mine = tmp_path / "r.parquet"
    mine.write_bytes(b"mine")
    with guarding(), pytest.raises(DataError, match="--force") as info:
        smarttire.write(_recording(1000.0), mine)
    assert info.value.source == str(mine)
    assert mine.read_bytes() == b"mine"
    with guarding(force=True):
        smarttire.write(_recording(1000.0), mine)
    assert identify(mine).kind == "recording"  # type: ignore[union-attr]


# -- a CSV and its sidecar: together, or refused ---------------------------------------


def test_the_sidecar_holds_the_hash_of_its_csv(tmp_path: Path) -> None:
    import hashlib

    path = smarttire.write(_recording(1000.0), tmp_path / "r.csv")
    sidecar = json.loads((tmp_path / "r.json").read_text())
    assert sidecar[HASH_KEY] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert HASH_KEY not in smarttire.read(path).metadata  # not the recording's metadata
    table = write_table(pd.DataFrame({"time": [0.1], "revolution": [0], "flags": [""]}),
                        tmp_path / "t.csv")
    meta = json.loads((tmp_path / "t.json").read_text())
    assert meta[HASH_KEY] == hashlib.sha256(table.read_bytes()).hexdigest()


def test_a_csv_changed_after_it_was_written_is_refused(tmp_path: Path) -> None:
    path = smarttire.write(_recording(1000.0), tmp_path / "r.csv")
    with open(path, "a", encoding="utf-8") as f:
        f.write("0.4,900.0,0.0\n")
    with pytest.raises(DataError, match=r"does not belong to r\.csv") as info:
        smarttire.read(path)
    assert info.value.source == str(tmp_path / "r.json")
    # a sidecar without the hash (by hand, or an earlier smarttire) is read as before
    meta = json.loads((tmp_path / "r.json").read_text())
    del meta[HASH_KEY]
    (tmp_path / "r.json").write_text(json.dumps(meta))
    assert smarttire.read(path).n_samples == 401


def test_a_crash_between_the_renames_leaves_a_pair_the_reader_refuses(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "drive.csv"
    smarttire.write(_recording(5000.0, tyre="old tyre"), path)
    old_csv = path.read_bytes()
    done = _in_child(f"""
        import os
        import numpy as np
        import smarttire
        calls = []
        real = os.replace
        def replace(src, dst):
            real(src, dst)
            calls.append(dst)
            if len(calls) == 1:  # the CSV is in place, the sidecar not yet: die
                os._exit(9)
        os.replace = replace
        n = 400
        rec = smarttire.Recording({{"time": np.arange(n) / 10000.0,
                                    "acc_radial": np.full(n, 700.0),
                                    "acc_tangential": np.zeros(n)}}, 10000.0, {{"label": "new"}})
        smarttire.write(rec, {str(path)!r})
    """)
    assert done.returncode == 9, done.stderr
    assert json.loads((tmp_path / "drive.json").read_text())["sample_rate"] == 5000.0
    assert path.read_bytes() != old_csv  # the new CSV beside the old sidecar
    with pytest.raises(DataError, match=r"does not belong to drive\.csv"):
        smarttire.read(path)  # never the new samples read at the old 5000 Hz
    # The old CSV survives under a temporary name (and the new sidecar under another):
    # each named at the next write into the folder, and kept.
    kept = sorted(p for p in tmp_path.iterdir() if p.name.startswith(_files.TEMP_PREFIX))
    assert old_csv in [p.read_bytes() for p in kept] and len(kept) == 2
    stamp = _files.PROCESS_START - 60.0
    for p in kept:  # made before this process started (this test runs in it)
        os.utime(p, (stamp, stamp))
    monkeypatch.setattr(_files, "_CLEANED", set())  # as the next process: not looked at yet
    with pytest.warns(LeftoverFileWarning) as caught:
        smarttire.write(_recording(1000.0), tmp_path / "other.csv")
    assert sorted(str(w.message).split(": ")[0] for w in caught) == [str(p) for p in kept]
    assert old_csv in [p.read_bytes() for p in kept]


def test_the_command_line_names_a_leftover_as_a_warning(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from smarttire.cli import main

    src = smarttire.write(_recording(1000.0), tmp_path / "in.parquet")
    out = tmp_path / "out"
    out.mkdir()
    left = out / f"{_files.TEMP_PREFIX}999999999-0123abcd-x.csv.tmp"
    left.write_text("half")
    stamp = _files.PROCESS_START - 60.0
    os.utime(left, (stamp, stamp))
    result = CliRunner().invoke(main, ["convert", str(src), str(out / "x.csv")])
    assert result.exit_code == 0, result.output
    assert result.stderr.splitlines() == [
        f"smarttire: warning: {left}: a temporary file left by an earlier write that was "
        "interrupted (kept: it may hold the only copy of a file being replaced; delete it "
        "once you no longer need it)"]
    assert left.read_text() == "half"


def test_a_write_flushes_its_files_and_the_folder(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    synced: list[str] = []
    real = os.fsync

    def fsync(fd: int) -> None:
        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        real(fd)

    if not os.path.isdir("/proc/self/fd"):
        pytest.skip("needs /proc to name the file descriptors")
    monkeypatch.setattr(os, "fsync", fsync)
    smarttire.write(_recording(1000.0), tmp_path / "r.csv")
    names = [Path(p).name for p in synced]
    assert len(names) == 3 and all(n.startswith(_files.TEMP_PREFIX) for n in names[:2])
    assert names[0].endswith("r.csv.tmp") and names[1].endswith("r.json.tmp")
    assert synced[2] == str(tmp_path)  # after the renames


# -- SIGTERM removes our temporary files ---------------------------------------------


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_sigterm_during_a_write_removes_its_temporary_file(tmp_path: Path) -> None:
    out = tmp_path / "drive.parquet"
    done = _in_child(f"""
        import os, signal, sys
        from smarttire import interrupt
        interrupt.install()
        import pyarrow.parquet as pq
        real = pq.write_table
        def write_then_term(table, where, **kwargs):
            real(table, where, **kwargs)
            assert os.path.exists(where)  # the temporary file, half-way
            os.kill(os.getpid(), signal.SIGTERM)
        pq.write_table = write_then_term
        sys.argv = ["smarttire", "simulate", "drive", {str(out)!r}, "--duration", "1",
                    "--sample-rate", "2000"]
        from smarttire.cli import main
        main()
    """)
    assert done.returncode == 128 + signal.SIGTERM, done.stderr
    assert done.stderr.strip() == "smarttire: terminated"
    assert list(tmp_path.iterdir()) == []


def test_read_back_a_table_written_in_blocks_with_its_hash(tmp_path: Path) -> None:
    from smarttire.io.tables import TableWriter

    path = tmp_path / "t.csv"
    with TableWriter(path) as out:
        out.write(pd.DataFrame({"time": [0.1], "revolution": [0], "flags": [""]}))
        out.write(pd.DataFrame({"time": [0.2], "revolution": [1], "flags": ["gap"]}))
    import hashlib

    meta = json.loads((tmp_path / "t.json").read_text())
    assert meta[HASH_KEY] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert read_table(path)["flags"].tolist() == ["", "gap"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with TableWriter(path) as out:  # its own table: replaced, no warning
            out.write(pd.DataFrame({"time": [0.3], "revolution": [0], "flags": [""]}))
    assert len(read_table(path)) == 1


def test_a_full_disk_is_named_as_the_file_written_but_a_read_error_is_not(
        tmp_path: Path) -> None:
    import errno

    target = tmp_path / "t.parquet"
    with pytest.raises(OSError) as info, _files.atomic_paths(target):
        raise OSError(errno.ENOSPC, "No space left on device")
    assert info.value.filename == str(target)
    with pytest.raises(OSError) as info, _files.atomic_paths(target):
        raise OSError("IOError: No space left on device")  # pyarrow's, without errno
    assert info.value.filename == str(target)
    assert info.value.strerror == "IOError: No space left on device"
    # an input that fails to open meanwhile (pyarrow's text) is not the output's error
    with pytest.raises(OSError) as info, _files.atomic_paths(target):
        raise OSError("Failed to open local file 'in.parquet'. Detail: [errno 13] "
                      "Permission denied")
    assert info.value.filename is None
    assert list(tmp_path.iterdir()) == []


def test_a_csv_table_changed_after_it_was_written_is_refused(tmp_path: Path) -> None:
    path = write_table(pd.DataFrame({"time": [0.1], "revolution": [0], "flags": [""]}),
                       tmp_path / "t.csv")
    path.write_text(path.read_text() + "0.2,1,\n")
    with pytest.raises(DataError, match=r"t\.json does not belong to t\.csv"):
        read_table(path)


def test_a_temp_file_of_a_process_killed_just_before_is_named(tmp_path: Path) -> None:
    # a process makes its temporary file and dies (as under kill -9) ...
    done = _in_child(f"""
        import os
        name = ".smarttire-tmp-%d-0123abcd-x.csv.tmp" % os.getpid()
        with open(os.path.join({str(tmp_path)!r}, name), "w") as f:
            f.write("half")
        os._exit(9)
    """)
    assert done.returncode == 9, done.stderr
    # ... and the next process, started at once, finds it: its start is not put up to
    # a second early (the boot time of /proc/stat is in whole seconds)
    done = _in_child(f"""
        from pathlib import Path
        from smarttire.io import _files
        print(*(p.name for p in _files.leftover_temps(Path({str(tmp_path)!r}))))
    """)
    assert done.returncode == 0, done.stderr
    left = [p.name for p in tmp_path.iterdir()]
    assert done.stdout.split() == left and len(left) == 1


def test_a_parquet_table_whose_footer_finds_the_disk_full_names_it(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import errno

    import pyarrow.parquet as pq

    from smarttire.io.tables import TableWriter

    path = tmp_path / "t.parquet"
    with TableWriter(path) as out:
        out.write(pd.DataFrame({"time": [0.1], "revolution": [0], "flags": [""]}))
    old = path.read_bytes()
    real_close = pq.ParquetWriter.close

    def close(self: pq.ParquetWriter) -> None:
        real_close(self)
        raise OSError(errno.ENOSPC, "Error writing bytes to file. Detail: [errno 28] "
                      "No space left on device")  # pyarrow's, as the footer is written

    monkeypatch.setattr(pq.ParquetWriter, "close", close)
    writer = TableWriter(path)
    with pytest.raises(OSError) as info, writer as out:
        out.write(pd.DataFrame({"time": [0.2], "revolution": [1], "flags": [""]}))
    assert info.value.filename == str(path)
    assert path.read_bytes() == old
    assert [p.name for p in tmp_path.iterdir()] == ["t.parquet"]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_an_interrupt_after_the_renames_leaves_the_new_pair_and_no_temp_file(
        tmp_path: Path, sig: signal.Signals) -> None:
    out = tmp_path / "drive.csv"
    old = smarttire.write(_recording(1000.0), out).read_bytes()
    done = _in_child(f"""
        import os, signal, sys
        signal.signal(signal.SIGINT, signal.SIG_DFL)  # as from a terminal, even in a job
        from smarttire import interrupt
        interrupt.install()
        from smarttire.io import _files
        real = _files._fsync_folder
        def interrupted_fsync(folder):  # the signal comes after both renames
            os.kill(os.getpid(), {int(sig)})
            real(folder)
        _files._fsync_folder = interrupted_fsync
        sys.argv = ["smarttire", "simulate", "drive", {str(out)!r}, "--duration", "1",
                    "--sample-rate", "2000"]
        from smarttire.cli import main
        main()
    """)
    assert done.returncode == 128 + sig, done.stderr
    assert done.stderr.strip() == ("smarttire: terminated" if sig == signal.SIGTERM
                                   else "smarttire: interrupted")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drive.csv", "drive.json"]
    assert out.read_bytes() != old
    assert smarttire.read(out).sample_rate == 2000.0  # the new pair, whole
